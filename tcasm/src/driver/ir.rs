//! `tcasm ir`: a program's IR in its text form, optionally annotated.

use super::{load, origin, to_stdout, Result};
use tcir::{Program, Value};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: super::Source,
    /// Replace the uniform parameters by constants of their current values.
    #[arg(long)]
    pub specialize: bool,
    /// Print the program as the optimizer leaves it (after `--specialize`, if given):
    /// what the backends compile.
    #[arg(long, short = 'O')]
    pub optimize: bool,
    /// Follow each instruction with the range of values it can take, as a comment.
    #[arg(long)]
    pub ranges: bool,
    /// Follow each instruction with the source line and T-code it came from (through
    /// macros: the macro's line, then each call), as a comment.
    #[arg(long)]
    pub spans: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let super::Loaded { program: p, files, .. } = load(&args.source.file, &args.source.include)?;
    let p = if args.specialize { tcir::passes::specialize(&p, None) } else { p };
    let p = if args.optimize { tcir::passes::optimize(&p) } else { p };
    let ranges = args.ranges.then(|| tcir::passes::ranges::ranges(&p));
    let text = annotate(&p, |v| {
        let mut notes = Vec::new();
        if let Some(rs) = &ranges {
            let r = rs[v];
            let frac = p.ty(v).fixed().map_or(0, |f| f.frac_bits);
            let show = |raw: i128| tcir::types::format_raw(raw as i64, frac);
            notes.push(format!("in [{}, {}]", show(r.lo), show(r.hi)));
        }
        if args.spans {
            notes.push(origin(&p, &files, v));
        }
        notes
    });
    to_stdout(format_args!("{text}"))
}

/// The program's text with the notes `notes(v)` gives each instruction after it, as a
/// comment.
pub fn annotate(p: &Program, mut notes: impl FnMut(Value) -> Vec<String>) -> String {
    let text = p.to_string();
    let mut values = p.insts.keys();
    let mut out = String::with_capacity(text.len() * 2);
    for line in text.lines() {
        out.push_str(line);
        let is_inst = line.trim_start().strip_prefix('v').is_some_and(|rest| rest.contains(": "));
        if let Some(v) = is_inst.then(|| values.next()).flatten() {
            let n = notes(v);
            if !n.is_empty() {
                out.push_str("  ; ");
                out.push_str(&n.join("; "));
            }
        }
        out.push('\n');
    }
    out
}
