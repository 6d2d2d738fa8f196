//! `tcasm diverge`: where two engines part on a texture, named by its source line.

use super::engines::{self, Kind};
use super::gallery::viewed_surface;
use super::render::{params_with, parse_engine, surface_inputs};
use super::{compile_file_with_sources, read, Error, Result, Source};
use crate::say;
use tcir::harness::{first_divergence, DivergeError};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: Source,
    /// The two engines to compare, `A,B` (for example `interp,native`).
    #[arg(long, value_delimiter = ',', value_parser = parse_engine, default_values = ["interp", "native"])]
    pub engines: Vec<Kind>,
    /// Pixels on a side of the frame (the texture's own view, as `tcasm render` draws it).
    #[arg(long, default_value = "256")]
    pub size: u32,
    /// Set a uniform parameter: `NAME=VALUE`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}

/// Runs both engines with every value of the program exposed, and reports the first value
/// that differs; agreeing engines end with success.
pub fn run(args: &Args) -> Result<bool> {
    let [a, b] = args.engines[..] else {
        return Err(Error::Argument("--engines: name two engines, A,B".into()));
    };
    let (program, files) = compile_file_with_sources(&args.source.file, &args.source.include)?;
    let params = params_with(&program, &args.set)?;
    let surface = viewed_surface(&read(&args.source.file)?, args.size)?;
    let columns = surface_inputs(&program, &surface);
    let cols: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
    let len = (args.size * args.size) as usize;
    let build = |kind: Kind| move |p: &tcir::Verified| engines::build(kind, p);
    let found =
        first_divergence(&program, &build(a), &build(b), &params, &cols, len).map_err(|e| match e {
            DivergeError::Build(e) => Error::Engine(e),
            DivergeError::Run(e) => Error::Run(e),
        })?;
    let Some(d) = found else {
        say!(
            "{} and {} agree on every value at every pixel of the {}x{} frame",
            a.name(),
            b.name(),
            args.size,
            args.size
        );
        return Ok(true);
    };
    let listing = program.to_string();
    let prefix = format!("{}: ", d.value);
    let line = listing.lines().map(str::trim).find(|l| l.starts_with(&prefix)).unwrap_or_default();
    let ty = program.ty(d.value);
    let show = |raw: i64| match ty.fixed() {
        Some(f) => format!("{raw} raw, {}", tcir::types::format_raw(raw, f.frac_bits)),
        None => format!("{}", raw != 0),
    };
    let (x, y) = (d.pixel as u32 % args.size, d.pixel as u32 / args.size);
    say!("{} and {} part at {}", a.name(), b.name(), line);
    say!("  from {}", super::ir::origin(&program, &files, d.value));
    say!("  at pixel ({x}, {y}), where");
    for (input, col) in program.inputs.iter().zip(&columns) {
        let f = input.ty.fixed().map_or(0, |f| f.frac_bits);
        say!("    {} = {}", input.name, tcir::types::format_raw(col[d.pixel], f));
    }
    say!("  {}: {}", a.name(), show(d.a));
    say!("  {}: {}", b.name(), show(d.b));
    Ok(false)
}
