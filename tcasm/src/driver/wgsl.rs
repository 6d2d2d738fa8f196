//! `tcasm wgsl`: the compute shader the WGSL backend generates for a file.

use super::{compile_file, to_stdout, Result, Source};
use tcir::Analyzed;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    /// Compile the program as written, without the optimizer.
    #[arg(long)]
    pub no_optimize: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let program = compile_file(&args.source.file, &args.source.include)?;
    let analyzed = if args.no_optimize { Analyzed::new(program) } else { Analyzed::optimized(&program) };
    let shader = backend_wgsl::emit(&analyzed)
        .map_err(|e| super::engines::EngineError::from(backend_wgsl::GpuError::from(e)))?;
    to_stdout(format_args!("{}", shader.source))
}
