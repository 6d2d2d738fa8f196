//! `tcasm difftest`: random programs on any engines against the interpreter, failures
//! shrunk to a few instructions and printed as IR text, a regression case as it stands.

use super::engines::{self, Kind};
use super::{parse_engine, Error, Result};
use crate::say;
use std::time::Instant;
use tcir::engine::Interp;
use tcir::harness::{self, Case};
use tcir::random::{self, Rng, Shape};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Random programs to run.
    #[arg(long, default_value = "10000")]
    pub programs: u64,
    /// The engines to compare with the interpreter.
    #[arg(long, value_delimiter = ',', value_parser = parse_engine, default_values = ["native-quick", "native-optimized"])]
    pub engines: Vec<Kind>,
    /// The first seed (each program is its seed's: a failure reproduces from it).
    #[arg(long, default_value = "0")]
    pub seed: u64,
    /// Pixels per program.
    #[arg(long, default_value = "64")]
    pub pixels: usize,
    /// Instructions per program, at most (each program draws its own count up to this).
    #[arg(long, default_value = "60")]
    pub insts: usize,
    /// Write each shrunk mismatch into this folder as a regression case
    /// (`seed-N-ENGINE.ir`: its IR text, parameters and inputs); `tests/corpus/` runs every
    /// case it holds in every test run.
    #[arg(long, value_name = "DIR")]
    pub save: Option<std::path::PathBuf>,
}

/// One seed's case: a random program with random inputs and parameters.
pub fn case(seed: u64, args: &Args) -> Case {
    let mut rng = Rng::new(seed);
    let shape = Shape {
        inputs: 1 + (seed as usize % 4),
        params: seed as usize % 3,
        insts: 1 + (seed as usize * 7 % args.insts.max(1)),
        outputs: 1 + (seed as usize % 3),
    };
    // Every other seed also draws on the T-code library (noise, waves, Julia, tables...).
    let program = if seed % 2 == 1 {
        random::texture_program(&mut rng, shape)
    } else {
        random::program(&mut rng, shape)
    };
    let inputs = random::inputs(&mut rng, &program, args.pixels.max(1));
    let params = random::params(&mut rng, &program);
    Case { program, params, inputs }
}

/// Whether `kind` gives other bits than the interpreter on `case` (an engine that fails to
/// build or run counts as a mismatch).
fn fails(kind: Kind, case: &Case) -> bool {
    // Irrefutable in a build without backends, where no engine can fail to build.
    #[allow(irrefutable_let_patterns)]
    let Ok(engine) = engines::build(kind, &case.program) else {
        return true;
    };
    let reference = Interp::new(&case.program);
    !matches!(
        harness::compare(&reference, engine.as_ref(), &case.params, &case.columns(), case.len()),
        Ok(None)
    )
}

/// Runs the programs; prints each mismatch shrunk, then a summary line. Returns whether
/// every engine agreed on every program.
pub fn run(args: &Args) -> Result<bool> {
    if args.engines.is_empty() {
        return Err(Error::Argument("--engines: name at least one engine".into()));
    }
    let start = Instant::now();
    let bar = indicatif::ProgressBar::new(args.programs);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed} [{bar:40}] {pos}/{len} programs, {eta} left")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let (mut mismatches, mut pixels) = (0u64, 0u64);
    for seed in args.seed..args.seed + args.programs {
        let c = case(seed, args);
        pixels += c.len() as u64;
        for &kind in &args.engines {
            if fails(kind, &c) {
                mismatches += 1;
                let small = harness::shrink(c.clone(), &|c| fails(kind, c));
                let text = small.to_text();
                bar.suspend(|| -> Result<()> {
                    say!("seed {seed}: {} differs from the interpreter; shrunk:", kind.name());
                    say!("{text}");
                    Ok(())
                })?;
                if let Some(dir) = &args.save {
                    let path = dir.join(format!("seed-{seed}-{}.ir", kind.name()));
                    std::fs::create_dir_all(dir)
                        .and_then(|()| std::fs::write(&path, &text))
                        .map_err(|e| Error::Write { path, message: e.to_string() })?;
                }
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let names: Vec<&str> = args.engines.iter().map(|k| k.name()).collect();
    say!(
        "{} programs, {} pixels, engines {}: {} mismatches in {:.1} s",
        args.programs,
        pixels,
        names.join(", "),
        mismatches,
        start.elapsed().as_secs_f64()
    );
    Ok(mismatches == 0)
}
