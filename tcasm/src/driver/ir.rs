//! `tcasm ir`: a program's IR in its text form, optionally annotated.

use super::{compile_file_with_sources, to_stdout, Result};
use crate::diag::Files;
use codespan_reporting::files::Files as _;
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
    let (p, files) = compile_file_with_sources(&args.source.file, &args.source.include)?;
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

/// Where value `v` came from, as `file:line: tcode`, each macro call after it.
pub fn origin(p: &Program, files: &Files, v: Value) -> String {
    let Some(o) = p.debug.origin(v) else { return "(no source)".into() };
    let at = |s: &tcir::debug::SourceSpan| {
        let name = p.debug.files.get(s.file as usize).map_or("?", String::as_str);
        let line = files.line_index(s.file as usize, s.start as usize).map_or(0, |l| l + 1);
        format!("{name}:{line}")
    };
    let mut text = format!("{}: {}", at(&o.span), o.tcode);
    for (name, call) in o.expansion.iter().rev() {
        text.push_str(&format!(", in `{name}` called at {}", at(call)));
    }
    text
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
