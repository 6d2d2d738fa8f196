//! `tcasm asm`: the x86-64 code the native backend generates for a file.

use super::{compile_file, to_stdout, Result, Source};
use tcir::Analyzed;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    /// Compile the program as written, without the optimizer.
    #[arg(long)]
    pub no_optimize: bool,
    /// Groups of four pixels per iteration (1 to 8), instead of as many as fit the code
    /// budget: to read one group's code, or to see what another choice generates.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
    pub groups: Option<u8>,
}

pub fn run(args: &Args) -> Result<()> {
    let program = compile_file(&args.source.file, &args.source.include)?;
    let analyzed = if args.no_optimize { Analyzed::new(program) } else { Analyzed::optimized(&program) };
    let options = backend_native::Options {
        disassemble: true,
        groups: args.groups.map(usize::from),
        ..Default::default()
    };
    let kernel =
        backend_native::compile_with(&analyzed, options).map_err(super::engines::EngineError::from)?;
    let groups = kernel.pixels_per_iteration() / 4;
    to_stdout(format_args!(
        "; {} pixels per iteration ({groups} group{} of four); {} jumps over regions a uniform condition leaves unchanged; {} stretches of values reused where their inputs repeat\n{}",
        kernel.pixels_per_iteration(),
        if groups == 1 { "" } else { "s" },
        kernel.jumps(),
        kernel.reuses(),
        kernel.disassembly().unwrap_or_default()
    ))
}
