//! IR filetests: each `tcir/tests/filetests/*.ir` is a program in the IR's text form with a
//! header of `; test: KIND [OPTION=VALUE…]` lines naming what it tests, then comment lines
//! saying why. The runner applies each kind to the program and writes what it made, one
//! section a kind, as the file's reviewed snapshot; every kind that rewrites the program
//! also checks that the rewrite computes the interpreter's bits on random inputs.
//!
//! Kinds: `verify` (the verifier's verdict), `optimize`, `ranges` (each value's range and
//! known-zero low bits), `skips` (the jumps chosen; `min=` instructions, `spacing=`),
//! `arrange` (the stretches of values that depend on the same inputs), `specialize` (the
//! parameters made constants at their defaults), and `igc` (lowering to IGC commands, as
//! written: the listing and its figures; `level=0`, `memory-bits=`).

use std::fmt::Write;
use std::path::Path;
use tcir::engine::{Engine, Interp};
use tcir::passes::{optimize, ranges, repeats, skips, specialize};
use tcir::random::{self, Rng};
use tcir::{text, verify, Analyzed, Program, Verified};

#[test]
fn filetests() {
    insta::glob!("../../tcir/tests/filetests", "*.ir", |path| {
        let source = std::fs::read_to_string(path).expect("readable");
        insta::assert_snapshot!(run_file(path, &source));
    });
}

/// One `; test:` line: its kind and options.
struct Test<'a> {
    kind: &'a str,
    options: Vec<(&'a str, &'a str)>,
}

impl Test<'_> {
    fn option(&self, name: &str, default: usize) -> usize {
        self.options
            .iter()
            .find(|(k, _)| *k == name)
            .map_or(default, |(_, v)| v.parse().unwrap_or_else(|_| panic!("`{name}={v}` is not a number")))
    }
}

fn header(source: &str) -> Vec<Test<'_>> {
    let tests: Vec<Test<'_>> = source
        .lines()
        .filter_map(|l| l.trim().strip_prefix("; test:"))
        .map(|rest| {
            let mut words = rest.split_whitespace();
            let kind = words.next().expect("a kind after `; test:`");
            let options = words.map(|w| w.split_once('=').expect("OPTION=VALUE")).collect();
            Test { kind, options }
        })
        .collect();
    assert!(!tests.is_empty(), "no `; test:` line");
    tests
}

fn run_file(path: &Path, source: &str) -> String {
    let name = path.file_name().expect("a file").to_string_lossy().into_owned();
    let program = text::parse(source).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut out = String::new();
    for test in header(source) {
        let options: Vec<String> = test.options.iter().map(|(k, v)| format!(" {k}={v}")).collect();
        let _ = writeln!(out, "; {}{}", test.kind, options.concat());
        let verified = || Verified::new(program.clone()).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        let section = match test.kind {
            "verify" => match verify::verify(&program) {
                Ok(()) => "ok\n".to_string(),
                Err(errors) => errors.iter().map(|e| format!("{e}\n")).collect(),
            },
            "optimize" => rewritten(&name, &verified(), optimize(&verified())),
            "specialize" => rewritten(&name, &verified(), specialize(&verified(), None)),
            "ranges" => show_ranges(&program),
            "skips" => show_skips(&program, test.option("min", 4), test.option("spacing", 1)),
            "arrange" => show_arranged(&name, &verified()),
            "igc" => show_igc(&name, &verified(), &test),
            other => panic!("{name}: no test kind `{other}`"),
        };
        out.push_str(&section);
    }
    out
}

/// Runs both programs on random inputs and parameters (the same for both) and asserts the
/// same outputs. Where `b` has lost `a`'s parameters (specialized at their values), `a`
/// runs with its defaults and `b` with none.
fn same_bits(name: &str, a: &dyn Engine, b: &dyn Engine) {
    let mut rng = Rng::new(0xf11e);
    let specialized = b.program().params.len() < a.program().params.len();
    for _ in 0..20 {
        let len = 33;
        let cols = random::inputs(&mut rng, a.program(), len);
        let (params, b_params) = if specialized {
            (a.program().default_params(), Vec::new())
        } else {
            let params = random::params(&mut rng, a.program());
            (params.clone(), params)
        };
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = a.run(&params, &refs, len).expect("runs");
        assert_eq!(b.run(&b_params, &refs, len).expect("runs"), want, "{name}: the outputs differ");
    }
}

fn rewritten(name: &str, before: &Verified, after: Verified) -> String {
    same_bits(name, &Interp::new(before), &Interp::new(&after));
    text::print(&after)
}

fn show_ranges(p: &Program) -> String {
    let rs = ranges::ranges(p);
    let zs = ranges::low_zeros(p, &rs);
    let mut out = String::new();
    for v in p.insts.keys() {
        let frac = p.ty(v).fixed().map_or(0, |f| f.frac_bits);
        let show = |raw: i128| tcir::types::format_raw(raw as i64, frac);
        let _ = writeln!(out, "{v} in [{}, {}], low zero bits {}", show(rs[v].lo), show(rs[v].hi), zs[v]);
    }
    out
}

fn show_skips(p: &Program, min: usize, spacing: usize) -> String {
    let mut out = String::new();
    for s in skips::skips(p, min, spacing) {
        let carried: Vec<String> = s
            .carried
            .iter()
            .map(|(v, k)| match k {
                skips::Known::Value(w) => format!("{v} = {w}"),
                skips::Known::Const(c) => format!("{v} = const {c}"),
                skips::Known::Any => format!("{v} = any"),
            })
            .collect();
        let _ = writeln!(
            out,
            "where {} is {} on a group: resume at {} over {} instructions, carrying [{}]",
            s.cond,
            s.when,
            s.resume,
            s.skipped,
            carried.join(", ")
        );
    }
    if out.is_empty() {
        out.push_str("no jumps\n");
    }
    out
}

fn show_arranged(name: &str, p: &Verified) -> String {
    let a = repeats::arrange(p);
    let mut out = rewritten(name, p, a.program.clone());
    for s in &a.stretches {
        let inputs: Vec<&str> = s.inputs.iter().map(|&i| a.program.inputs[i].name.as_str()).collect();
        let carried: Vec<String> = s.carried.iter().map(|v| v.to_string()).collect();
        let _ = writeln!(
            out,
            "stretch of {{{}}}: instructions {}..{}, carrying [{}]",
            inputs.join(", "),
            s.start,
            s.end,
            carried.join(", ")
        );
    }
    out
}

fn show_igc(name: &str, p: &Verified, test: &Test<'_>) -> String {
    use backend_igc::{Level, Options, Pp5};
    let level = if test.option("level", 2) == 0 { Level::O0 } else { Level::O2 };
    let memory_bits = test.option("memory-bits", Options::default().memory_bits);
    let options = Options { memory_bits, level, check: true };
    let analyzed = Analyzed::new(p.clone());
    let engine = Pp5::compile(&analyzed, &options).unwrap_or_else(|e| panic!("{name}: {e}"));
    same_bits(name, &Interp::new(p), &engine);
    let compiled = engine.compiled();
    let s = compiled.stats();
    let mut out = compiled.listing(|v| Some(v.to_string())).to_string();
    let _ = writeln!(
        out,
        "cycles {}, pixel bits {}, backing bits {}, transfers {}, moves {}, commands {}",
        s.cycles, s.pixel_bits, s.backing_bits, s.transfers, s.moves, s.commands
    );
    out
}
