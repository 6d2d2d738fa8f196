//! `tcasm diverge`: where two engines part on a texture, named by its source line.

use super::engines::{self, Kind};
use super::{load, origin, params_with, parse_engine, Error, Loaded, Result, Source};
use crate::diag::Files;
use crate::render::{surface_inputs, Surface};
use crate::say;
use tcir::harness::Build;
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
    let Loaded { program, files, view } = load(&args.source.file, &args.source.include)?;
    let params = params_with(&program, &args.set)?;
    let surface = view.surface(args.size, args.size);
    let build = |kind: Kind| move |p: &tcir::Verified| engines::build(kind, p);
    // Each engine says how many of the program's values it takes as outputs at once.
    let room = build(a)(&program)?.capacity().extra_outputs.min(build(b)(&program)?.capacity().extra_outputs);
    let frame =
        Frame { program: &program, files: &files, surface: &surface, size: args.size, params: &params, room };
    let (agree, text) = frame.report((a.name(), &build(a)), (b.name(), &build(b)))?;
    say!("{text}");
    Ok(agree)
}

/// A texture on the frame `tcasm diverge` compares.
#[derive(Debug)]
pub struct Frame<'a> {
    pub program: &'a tcir::Verified,
    pub files: &'a Files,
    pub surface: &'a Surface,
    /// Pixels on a side.
    pub size: u32,
    pub params: &'a [i64],
    /// How many of the program's values the engines can take as outputs at once.
    pub room: usize,
}

impl Frame<'_> {
    /// Runs the two engines (each named, and built from the program with every value
    /// exposed) and reports where they part: whether they agree, and the report's text.
    pub fn report<E: Into<Error> + std::fmt::Debug>(
        &self,
        (a, build_a): (&str, Build<'_, E>),
        (b, build_b): (&str, Build<'_, E>),
    ) -> Result<(bool, String)> {
        let (program, size) = (self.program, self.size);
        let columns = surface_inputs(program, self.surface);
        let cols: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
        let len = (size * size) as usize;
        let found =
            first_divergence(program, build_a, build_b, self.params, &cols, len, self.room).map_err(|e| {
                match e {
                    DivergeError::Build(e) => e.into(),
                    DivergeError::Run(e) => Error::Run(e),
                }
            })?;
        let Some(d) = found else {
            return Ok((
                true,
                format!("{a} and {b} agree on every value at every pixel of the {size}x{size} frame"),
            ));
        };
        let listing = program.to_string();
        let prefix = format!("{}: ", d.value);
        let line = listing.lines().map(str::trim).find(|l| l.starts_with(&prefix)).unwrap_or_default();
        let ty = program.ty(d.value);
        let show = |raw: i64| match ty.fixed() {
            Some(f) => format!("{raw} raw, {}", tcir::types::format_raw(raw, f.frac_bits)),
            None => format!("{}", raw != 0),
        };
        let (x, y) = (d.pixel as u32 % size, d.pixel as u32 / size);
        let mut out = format!("{a} and {b} part at {line}\n");
        out += &format!("  from {}\n", origin(program, self.files, d.value));
        out += &format!("  at pixel ({x}, {y}), where\n");
        for (input, col) in program.inputs.values().zip(&columns) {
            let f = input.ty.fixed().map_or(0, |f| f.frac_bits);
            out += &format!("    {} = {}\n", input.name, tcir::types::format_raw(col[d.pixel], f));
        }
        out += &format!("  {a}: {}\n", show(d.a));
        out += &format!("  {b}: {}", show(d.b));
        Ok((false, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tcir::engine::{Engine, Interp};
    use tcir::harness::MinAsMax;
    use tcir::Verified;

    /// The report names the `min`, its source line through the macro that holds it, the
    /// first pixel where the two differ, and both values there.
    #[test]
    fn a_wrong_engine_is_named_at_its_instruction_and_pixel() {
        let lib = "macro darker dst, a, b\n    min dst, a, b\nendmacro\n";
        let text = "include \"lib.tc\"\nmul X, U; 2\ndarker D_Red, X, V\ncopy D_Green, X\n";
        let c = crate::compile_str("t.tc", text, &[("lib.tc", lib)]);
        let program = c.program.expect("compiles");
        let surface = c.view.surface(16, 16);
        let params = program.default_params();
        let frame = Frame {
            program: &program,
            files: &c.files,
            surface: &surface,
            size: 16,
            params: &params,
            room: 3,
        };
        let interp =
            |p: &Verified| -> std::result::Result<Box<dyn Engine>, Error> { Ok(Box::new(Interp::new(p))) };
        let wrong =
            |p: &Verified| -> std::result::Result<Box<dyn Engine>, Error> { Ok(Box::new(MinAsMax::new(p))) };
        let (agree, report) = frame.report(("interp", &interp), ("min-as-max", &wrong)).expect("runs");
        assert!(!agree);
        let lines: Vec<&str> = report.lines().collect();
        assert!(
            lines[0].starts_with("interp and min-as-max part at v") && lines[0].contains("min"),
            "{report}"
        );
        assert!(lines[1].contains("lib.tc:2") && lines[1].contains("t.tc:3"), "{report}");
        // The first pixel, in row order, where min(2U, V) differs from max(2U, V).
        let cols = surface_inputs(&program, &surface);
        let (u, v) = (
            program.inputs.values().position(|i| i.name == "U").unwrap(),
            program.inputs.values().position(|i| i.name == "V").unwrap(),
        );
        let first = (0..256)
            .find(|&p| (cols[u][p] * 2).clamp(i32::MIN as i64, i32::MAX as i64) != cols[v][p])
            .expect("a pixel");
        assert!(lines[2].contains(&format!("({}, {})", first % 16, first / 16)), "{report}");
        let (mine, theirs) = (lines[lines.len() - 2], lines[lines.len() - 1]);
        assert!(
            mine.starts_with("  interp: ")
                && theirs.starts_with("  min-as-max: ")
                && mine[10..] != theirs[14..],
            "{report}"
        );
        let (same, text) = frame.report(("interp", &interp), ("interp", &interp)).expect("runs");
        assert!(same && text.contains("agree"), "{text}");
    }
}
