//! `tcasm igc`: the IGC command listing the Pixel-Planes 5 backend generates for a file,
//! and what it costs on the machine.

use super::{compile_file_with_sources, to_stdout, Error, Result};
use crate::diag::Files;
use backend_igc::{CompileError, Options};
use codespan_reporting::diagnostic::{Diagnostic, Label};
use tcir::{Analyzed, Program};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: super::Source,
    /// Print the costs instead, one `name: value` line each: cycles of one pass on a
    /// Renderer, peak pixel-memory and backing-store bits, blocks transferred, commands.
    #[arg(long)]
    pub stats: bool,
    /// Bits of pixel memory to allocate into (the machine has 208; fewer makes it swap).
    #[arg(long, default_value_t = 208, value_parser = clap::value_parser!(u16).range(32..=208))]
    pub memory_bits: u16,
    /// Compile the program as written, without the optimizer.
    #[arg(long)]
    pub no_optimize: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let (program, files) = compile_file_with_sources(&args.source.file, &args.source.include)?;
    let analyzed = if args.no_optimize { Analyzed::new(program) } else { Analyzed::optimized(&program) };
    let options = Options { memory_bits: args.memory_bits as usize, ..Options::default() };
    let compiled = backend_igc::compile(&analyzed, &options)
        .map_err(|e| diagnose(analyzed.program.program(), &files, e))?;
    if args.stats {
        let s = compiled.stats;
        return to_stdout(format_args!(
            "cycles: {}\npixel_bits: {}\nbacking_bits: {}\ntransfers: {}\ncommands: {}\n",
            s.cycles, s.pixel_bits, s.backing_bits, s.transfers, s.commands
        ));
    }
    let p = analyzed.program.program();
    let lines = inst_lines(p);
    let listing = compiled.listing(|v| {
        let text = lines.get(v.index()).map_or("", String::as_str);
        Some(format!("{text}  ({})", super::ir::origin(p, &files, v)))
    });
    to_stdout(format_args!("{listing}"))
}

/// Each instruction's own line of IR text, by value.
fn inst_lines(p: &Program) -> Vec<String> {
    let mut out = vec![String::new(); p.insts.len()];
    for line in p.to_string().lines().map(str::trim) {
        let n = line
            .strip_prefix('v')
            .and_then(|r| r.split_once(": "))
            .and_then(|(n, _)| n.parse::<usize>().ok());
        if let Some(slot) = n.and_then(|n| out.get_mut(n)) {
            *slot = line.to_string();
        }
    }
    out
}

/// Shows an allocation failure at the T-code where it happens.
fn diagnose(p: &Program, files: &Files, e: CompileError) -> Error {
    let Some(origin) = e.at().and_then(|v| p.debug.origin(v)) else {
        return Error::Engine(e.into());
    };
    let file = origin.span.file as usize;
    let d = Diagnostic::error()
        .with_message(format!("this texture does not fit Pixel-Planes 5: {e}"))
        .with_labels(vec![Label::primary(file, origin.span.start as usize..origin.span.end as usize)
            .with_message(format!("`{}` needs this much at once", origin.tcode))]);
    crate::diag::emit_stderr(files, &[d]);
    Error::Diagnosed
}
