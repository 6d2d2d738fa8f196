//! The regression corpus (`tests/corpus/*.tc`): hostile programs — the largest literals,
//! x ÷ 0, √ of negatives, saturation at every bound, 64 nested conditionals, the longest
//! generators — on every engine, at inputs on their range's edges, give the interpreter's
//! bits.

use backend_native::Cores;
use tcir::engine::Engine;
use tcir::random::Rng;

/// Columns for `p`'s inputs: each pixel a mix of the format's edges and random values.
fn edge_columns(p: &tcir::Program, rng: &mut Rng, len: usize) -> Vec<Vec<i64>> {
    p.inputs
        .values()
        .map(|input| {
            let t = input.ty;
            let one = t.fixed().map_or(1, |f| 1i64 << f.frac_bits);
            let edges = [t.min_raw(), t.max_raw(), 0, 1, -1, one, -one, t.min_raw() + 1, t.max_raw() - 1];
            (0..len)
                .map(|i| match i % 3 {
                    0 => edges[(i / 3) % edges.len()].clamp(t.min_raw(), t.max_raw()),
                    _ => tcir::random::raw(rng, t),
                })
                .collect()
        })
        .collect()
}

#[test]
fn the_hostile_corpus_agrees_on_every_engine() {
    let dir = tcasm_tests::root().join("tests/corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/corpus exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "tc" || e == "ir"))
        .collect();
    files.sort();
    assert!(files.len() >= 7, "the corpus has its cases");
    for path in files {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        // A T-code file, or a case `tcasm difftest --save` wrote: IR text with its own
        // parameters and inputs, run on them first.
        let (p, own) = if name.ends_with(".ir") {
            let text = std::fs::read_to_string(&path).expect("readable");
            let case = tcir::harness::Case::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            (case.program.clone(), Some(case))
        } else {
            let mut loader = tcasm::expand::FsLoader::default();
            let c = tcasm::compile(&mut loader, &path.to_string_lossy());
            (c.program.clone().unwrap_or_else(|| panic!("{name} does not compile:\n{}", c.rendered())), None)
        };
        let kernel = tcasm_tests::native(&p, backend_native::Options::default());
        let quick = tcasm_tests::native(
            &p,
            backend_native::Options { tier: backend_native::Tier::Quick, ..Default::default() },
        );
        let plain = tcasm_tests::native_as_written(&p, backend_native::Options::default());
        let by_name: Vec<Box<dyn Engine>> = tcasm::driver::engines::Kind::ALL
            .iter()
            .map(|k| tcasm::driver::engines::build(*k, &p).expect("builds"))
            .collect();
        let mut engines: Vec<&dyn Engine> = by_name.iter().map(|e| e.as_ref()).collect();
        let (k1, kn, q1, p1) =
            (kernel.on(Cores::One), kernel.on(Cores::Shared), quick.on(Cores::One), plain.on(Cores::One));
        engines.extend([&k1 as &dyn Engine, &kn, &q1, &p1]);
        if let Some(case) = &own {
            tcasm_tests::agree_with_interp(&name, &p, &engines, &case.params, &case.inputs);
        }
        let mut rng = Rng::new(name.len() as u64 * 31);
        for len in [1, 7, 300] {
            let cols = edge_columns(&p, &mut rng, len);
            for params in [p.default_params(), tcir::random::params(&mut rng, &p)] {
                tcasm_tests::agree_with_interp(&name, &p, &engines, &params, &cols);
            }
        }
    }
}
