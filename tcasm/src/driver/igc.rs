//! `tcasm igc`: the IGC command listing the Pixel-Planes 5 backend generates for a file,
//! and what it costs on the machine.

use super::{load, origin, to_stdout, Error, Result};
use crate::diag::Files;
use backend_igc::{CompileError, Level, Options};
use codespan_reporting::diagnostic::{Diagnostic, Label};
use tcir::{Analyzed, Program, Value};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: super::Source,
    /// Print the costs instead, one `name: value` line each: cycles of one pass on a
    /// Renderer, peak pixel-memory and backing-store bits, blocks transferred, registers
    /// moved within pixel memory, commands.
    #[arg(long)]
    pub stats: bool,
    /// Bits of pixel memory to allocate into (the machine has 208; fewer makes it swap).
    #[arg(long, default_value_t = 208, value_parser = clap::value_parser!(u16).range(32..=208))]
    pub memory_bits: u16,
    /// `-O0`: each T-code alone, every instruction of the program as written at its type's
    /// full width, every value homed in the backing store (a baseline, not the 1992 method,
    /// whose memory manager moved and swapped variables to make scratch space); `-O2` (the
    /// default): the optimized program, fields as narrow as the facts allow, the allocator.
    #[arg(short = 'O', default_value = "2", value_parser = ["0", "2"])]
    pub opt: String,
}

pub fn run(args: &Args) -> Result<()> {
    let super::Loaded { program, files, .. } = load(&args.source.file, &args.source.include)?;
    let (analyzed, level) = match args.opt.as_str() {
        "0" => (Analyzed::new(program), Level::O0),
        _ => (Analyzed::optimized(&program), Level::O2),
    };
    let options = Options { memory_bits: args.memory_bits as usize, level, ..Options::default() };
    let compiled =
        backend_igc::compile(&analyzed, &options).map_err(|e| diagnose(&analyzed.program, &files, e))?;
    if args.stats {
        let s = compiled.stats();
        return to_stdout(format_args!(
            "cycles: {}\npixel_bits: {}\nbacking_bits: {}\ntransfers: {}\nmoves: {}\ncommands: {}\n",
            s.cycles, s.pixel_bits, s.backing_bits, s.transfers, s.moves, s.commands
        ));
    }
    to_stdout(format_args!("{}", listing(&analyzed, &files, &compiled)))
}

/// The command listing, each group of commands under its instruction's IR text and source
/// line (through macros).
pub fn listing(
    analyzed: &Analyzed,
    files: &Files,
    compiled: &backend_igc::Compiled,
) -> pp5sim::command::Script {
    let p: &tcir::Program = &analyzed.program;
    let lines = inst_lines(p);
    compiled.listing(|v| {
        let text = lines[v].as_str();
        Some(format!("{text}  ({})", origin(p, files, v)))
    })
}

/// Each instruction's own line of IR text, by value.
fn inst_lines(p: &Program) -> tcir::SecondaryMap<Value, String> {
    let mut out = tcir::SecondaryMap::default();
    let text = p.to_string();
    let lines = text.lines().map(str::trim).filter(|l| l.strip_prefix('v').is_some_and(|r| r.contains(": ")));
    for (v, line) in p.insts.keys().zip(lines) {
        out[v] = line.to_string();
    }
    out
}

/// Shows an allocation failure at the T-code where it happens.
fn diagnose(p: &Program, files: &Files, e: CompileError) -> Error {
    let Some(origin) = e.at().and_then(|v| p.debug.origin(v)) else {
        return Error::Engine(e.into());
    };
    let file = origin.span.file as usize;
    let mut d = Diagnostic::error()
        .with_message(format!("this texture does not fit the pixel memory given: {e}"))
        .with_labels(vec![Label::primary(file, origin.span.start as usize..origin.span.end as usize)
            .with_message(format!("`{}` needs this much at once", origin.tcode))]);
    if let CompileError::TooBig { fits: Some(fits), .. } = e {
        d = d.with_notes(vec![format!("`--memory-bits {fits}` compiles it")]);
    }
    crate::diag::emit_stderr(files, &[d]);
    Error::Diagnosed
}
