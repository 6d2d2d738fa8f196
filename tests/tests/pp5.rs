//! The Pixel-Planes 5 backend: every stdlib texture compiles into the machine's 208 bits
//! of pixel memory (its allocation checked) and runs on pp5sim with the interpreter's bits,
//! on random inputs written into the G-buffer and on a flat surface's frame (U and V from
//! the expression evaluator); also in a pixel memory of 176 bits, where most swap more.

use backend_igc::lower::Source;
use backend_igc::{Level, Options, Pp5};
use pp5sim::isa::Qee;
use tcir::engine::Engine;
use tcir::random::{self, Rng};
use tcir::Analyzed;

#[test]
fn stdlib_textures_are_bit_exact_on_pp5sim() {
    let mut swapped_more = 0;
    let textures = tcasm_tests::stdlib_textures();
    for path in &textures {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let analyzed = Analyzed::optimized(&p);
        let full = Pp5::compile(&analyzed, &Options { memory_bits: 208, check: true, ..Options::default() })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let half = Pp5::compile(&analyzed, &Options { memory_bits: 176, check: true, ..Options::default() })
            .unwrap_or_else(|e| panic!("{name} in 176 bits: {e}"));
        let (more, less) = (half.compiled().stats().transfers, full.compiled().stats().transfers);
        // What an editor shows per line adds up to the pass's cycles.
        for c in [full.compiled(), half.compiled()] {
            let by_command = c.cycles_by_command();
            assert_eq!(by_command.len(), c.source.len(), "{name}");
            assert_eq!(by_command.iter().sum::<u64>(), c.stats().cycles, "{name}");
        }
        swapped_more += (more > less) as usize;
        for (seed, len) in [(1u64, 1usize), (2, 16 * 1024 + 5)] {
            let mut rng = Rng::new(seed * 7919 + name.len() as u64);
            let cols = tcasm_tests::texture_inputs(&mut rng, &p, len);
            let params = if seed == 2 { random::params(&mut rng, &p) } else { p.default_params() };
            let engines: [&dyn Engine; 2] = [&full, &half];
            tcasm_tests::agree_with_interp(&name, &p, &engines, &params, &cols);
        }
    }
    assert!(swapped_more * 2 > textures.len(), "only {swapped_more} textures swapped more in 176 bits");
}

/// One small program per T-code, a conditional, and a program that must swap: their IGC
/// listings, reviewed as snapshots.
const PROGRAMS: &[(&str, &str, usize)] = &[
    ("copy", "copy D_Red, U", 208),
    ("set", "set D_Red; 0.25", 208),
    ("add", "add D_Red, U, V", 208),
    ("add_literal", "add D_Red, U; 0.5", 208),
    ("sub", "sub D_Red, U, V", 208),
    ("mul", "mul D_Red, U, V", 208),
    ("mul_literal", "mul D_Red, U; 3", 208),
    ("div", "div D_Red, U, V", 208),
    ("min", "min D_Red, U, V", 208),
    ("max", "max D_Red, U; 1", 208),
    ("scale", "scale D_Red, U; 2, 0.5", 208),
    ("abs", "abs D_Red, U", 208),
    ("neg", "neg D_Red, U", 208),
    ("sqrt", "sqrt D_Red, U", 208),
    ("clamp", "clamp D_Red, U; 0, 1", 208),
    ("lerp", "clamp Tmp, U; 0, 1\nlerp D_Red, Tmp; 0.25, 0.75", 208),
    ("lt", "lt D_Red, U, V", 208),
    ("eq", "eq D_Red, U; 1", 208),
    ("if_else", "if_lt U; 0.5\n  set D_Red; 1\nelse\n  copy D_Red, V\nendif", 208),
    ("swave", "swave D_Red, U, D; 0, 1, 0.5", 208),
    ("floor", "floor D_Red, U", 208),
    ("frac", "frac D_Red, U", 208),
    ("sin", "sin D_Red, U", 208),
    ("noise", "noise D_Red, U, V", 208),
    ("julia", "julia D_Red, U, V; -0.8, 0.156, 2", 208),
    ("cells", "cells D_Red, U, V", 208),
    ("spline", "frac Tmp, U\nspline D_Red, Tmp; 0, 1, 0.5, 0", 208),
    ("ctable", "frac Tmp, U\nctable D_Red, D_Green, D_Blue, Tmp; 0, 0, 0, 1, 1, 1", 208),
    (
        "swapping",
        "mul A, U, V\nmul B, U, U\nmul C, V, V\nadd D_Red, A, B\nadd D_Green, B, C\nadd D_Blue, C, A",
        160,
    ),
];

#[test]
fn listings_of_small_programs_match_their_snapshots() {
    for &(name, src, memory_bits) in PROGRAMS {
        let c = tcasm::compile_str("test.tc", src, &[]);
        let Some(p) = c.program else { panic!("{name} does not compile:\n{}", c.rendered()) };
        let analyzed = Analyzed::optimized(&p);
        let options = Options { memory_bits, check: true, ..Options::default() };
        let compiled = backend_igc::compile(&analyzed, &options).unwrap_or_else(|e| panic!("{name}: {e}"));
        if name == "swapping" {
            assert!(compiled.stats().transfers > 2, "{name} does not swap");
        }
        let listing = tcasm::driver::igc::listing(&analyzed, &c.files, &compiled);
        let text = listing.to_string();
        assert_eq!(pp5sim::command::parse(&text).expect("the listing parses").to_string(), text);
        let s = compiled.stats();
        let head = format!(
            "{src}\n\ncycles: {}\npixel_bits: {}\nbacking_bits: {}\ntransfers: {}\ncommands: {}\n\n",
            s.cycles, s.pixel_bits, s.backing_bits, s.transfers, s.commands
        );
        insta::assert_snapshot!(format!("igc_{name}"), head + &text);
    }
}

/// Each stdlib texture's costs at -O0 and -O2, and at -O2 the commands and cycles of each
/// T-code (in order of first appearance): a full listing is too long to review.
#[test]
fn stdlib_costs_match_their_snapshots() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_stem().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&format!("{name}.tc"));
        let fast = Options { check: false, ..Options::default() };
        let o0 = backend_igc::compile(&Analyzed::new(p.clone()), &Options { level: Level::O0, ..fast })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let analyzed = Analyzed::optimized(&p);
        let o2 = backend_igc::compile(&analyzed, &fast).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = o2.stats();
        let mut text = format!(
            "-O0 cycles: {}\n-O2 cycles: {}\npixel_bits: {}\nbacking_bits: {}\ntransfers: {}\ncommands: {}\n\n",
            o0.stats().cycles, s.cycles, s.pixel_bits, s.backing_bits, s.transfers, s.commands
        );
        let mut per: Vec<(String, usize, usize)> = Vec::new();
        let program: &tcir::Program = &analyzed.program;
        for (c, src) in o2.script.commands().zip(&o2.source) {
            let tcode = src
                .and_then(|v| program.debug.origin(v))
                .map_or("(transfers)".to_string(), |o| o.tcode.clone());
            let mut l = pp5sim::isa::Listing::default();
            c.expand(&mut l);
            let cycles = l.instrs().count();
            match per.iter_mut().find(|e| e.0 == tcode) {
                Some(e) => {
                    e.1 += 1;
                    e.2 += cycles;
                }
                None => per.push((tcode, 1, cycles)),
            }
        }
        for (tcode, commands, cycles) in per {
            text.push_str(&format!("{tcode:<12} {commands:>5} commands {cycles:>8} cycles\n"));
        }
        insta::assert_snapshot!(format!("igc_costs_{name}"), text);
    }
}

/// Where each input of a flat, screen-aligned surface comes from on the machine: U and V
/// from the expression evaluator where they are exactly linear in the screen position, the
/// inputs that are one value for the surface broadcast, the rest from the G-buffer.
fn flat_sources(p: &tcir::Verified, s: &tcasm::render::Surface) -> Vec<Source> {
    let columns = tcasm::render::surface_inputs(p, s);
    let w = s.width as i64;
    let linear = |x: bool| {
        let a = s.scale / w;
        let exact = s.scale % w == 0 && a * (w.max(s.height as i64) - 1) + a / 2 <= i32::MAX as i64;
        let (a32, c) = (a as i32, (a / 2) as i32);
        exact.then(|| {
            Source::Linear(if x {
                Qee { a: a32, c, ..Qee::default() }
            } else {
                Qee { b: a32, c, ..Qee::default() }
            })
        })
    };
    p.inputs
        .values()
        .zip(&columns)
        .map(|(input, column)| match input.name.as_str() {
            "U" => linear(true).unwrap_or(Source::GBuffer),
            "V" => linear(false).unwrap_or(Source::GBuffer),
            _ if column.iter().all(|&v| v == column[0]) => Source::Broadcast(column[0]),
            _ => Source::GBuffer,
        })
        .collect()
}

#[test]
fn stdlib_textures_on_the_flat_surface_frame_are_bit_exact() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let text = std::fs::read_to_string(&path).expect("readable");
        let (view, errors) = tcasm::render::View::parse(&text);
        assert!(errors.is_empty(), "{name}: {errors:?}");
        let surface = view.surface(256, 256);
        let sources = flat_sources(&p, &surface);
        assert!(
            sources.iter().any(|s| matches!(s, Source::Linear(_))),
            "{name}: no input from the evaluator"
        );
        let analyzed = Analyzed::optimized(&p);
        let options = Options { check: true, ..Options::default() };
        let compiled = backend_igc::compile_with(&analyzed, &options, &sources)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let columns = tcasm::render::surface_inputs(&p, &surface);
        let refs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
        let (w, h) = (surface.width as usize, surface.height as usize);
        let params = p.default_params();
        let want = tcir::interp::run(&p, &params, &refs, w * h).expect("the interpreter runs");
        let got = compiled.run_frame(&params, &refs, w, h);
        for (k, (g, e)) in got.iter().zip(&want.columns).enumerate() {
            if let Some(i) = (0..w * h).find(|&i| g[i] != e[i]) {
                panic!(
                    "{name}: output {} at pixel ({}, {}): {} where {} was expected",
                    want.names[k],
                    i % w,
                    i / w,
                    g[i],
                    e[i]
                );
            }
        }
    }
}

/// The whole listing of the two smallest stdlib textures, each command under its IR
/// instruction and source line.
#[test]
fn listings_of_the_smallest_stdlib_textures_match_their_snapshots() {
    for name in ["checker", "stripes"] {
        let mut loader = tcasm::expand::FsLoader::default();
        let c = tcasm::compile(&mut loader, &format!("../stdlib/{name}.tc"));
        let Some(p) = c.program else { panic!("{name} does not compile:\n{}", c.rendered()) };
        let analyzed = Analyzed::optimized(&p);
        let options = Options { check: true, ..Options::default() };
        let compiled = backend_igc::compile(&analyzed, &options).unwrap_or_else(|e| panic!("{name}: {e}"));
        let listing = tcasm::driver::igc::listing(&analyzed, &c.files, &compiled).to_string();
        assert_eq!(pp5sim::command::parse(&listing).expect("the listing parses").to_string(), listing);
        // Paths from the repository's root, wherever it is.
        let root = std::fs::canonicalize("..").expect("the repository");
        let listing = listing.replace(&format!("{}/", root.display()), "").replace("../", "");
        insta::assert_snapshot!(format!("igc_stdlib_{name}"), listing);
    }
}

/// A heavy texture whose inputs come in any mix from the G-buffer, the expression
/// evaluator and broadcasts: the checker passes every allocation. (Spills once went into
/// the blocks just above the G-buffer's inputs, counted as if every input were there, and
/// so into outputs' homes, where storing an output destroyed a spilled value.)
#[test]
fn inputs_from_the_evaluator_leave_the_outputs_blocks_to_the_outputs() {
    let p = tcasm_tests::compile_stdlib("pond.tc");
    let text = std::fs::read_to_string(tcasm_tests::root().join("stdlib/pond.tc")).unwrap();
    let (view, _) = tcasm::render::View::parse(&text);
    let full = flat_sources(&p, &view.surface(256, 256));
    assert!(full.iter().filter(|s| !matches!(s, Source::GBuffer)).count() >= 4, "{full:?}");
    let analyzed = Analyzed::optimized(&p);
    let options = Options { check: true, ..Options::default() };
    for mask in 0..(1u32 << full.len()) {
        let sources: Vec<Source> = full
            .iter()
            .enumerate()
            .map(|(i, s)| if mask & (1 << i) != 0 { *s } else { Source::GBuffer })
            .collect();
        if let Err(e) = backend_igc::compile_with(&analyzed, &options, &sources) {
            panic!("sources {sources:?}: {e}");
        }
    }
}
