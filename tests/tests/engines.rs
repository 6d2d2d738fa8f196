//! Every engine the build has, chosen by name through the one engine interface, gives the
//! interpreter's bits on every stdlib texture, on its own view and on random inputs.

use tcasm::driver::engines::{self, Kind};
use tcir::random::Rng;

#[test]
fn every_engine_by_name_agrees_with_the_interpreter() {
    assert!(Kind::ALL.len() >= 2, "the interpreter and at least one backend");
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let view = tcasm::render::Surface { width: 37, height: 11, scale: 4 << 16, time: 3 << 15 };
        let mut rng = Rng::new(name.len() as u64);
        let len = 333;
        let random: Vec<Vec<i64>> =
            p.inputs.values().map(|_| (0..len).map(|_| rng.range(-8 << 16, 8 << 16)).collect()).collect();
        let columns = [tcasm::render::surface_inputs(&p, &view), random];
        let reference = engines::build(Kind::Interp, &p).expect("the interpreter");
        for kind in Kind::ALL {
            let engine = engines::build(*kind, &p).unwrap_or_else(|e| panic!("{name}: {}: {e}", kind.name()));
            if *kind == Kind::Interp || *kind == Kind::best() {
                assert_eq!(engine.name(), kind.name());
            }
            assert_eq!(Kind::from_name(kind.name()), Some(*kind));
            for cols in &columns {
                let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
                let n = cols[0].len();
                let params = p.default_params();
                let want = reference.run(&params, &refs, n).expect("the interpreter runs");
                let got = engine.run(&params, &refs, n).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(got, want, "{name} on {}", kind.name());
            }
        }
    }
}

#[test]
fn an_engine_reports_bad_columns_as_errors() {
    let p = tcasm_tests::compile_stdlib("checker.tc");
    for kind in Kind::ALL {
        let engine = engines::build(*kind, &p).expect("builds");
        let short = vec![0i64; 3];
        let refs: Vec<&[i64]> = p.inputs.values().map(|_| short.as_slice()).collect();
        assert!(engine.run(&p.default_params(), &refs, 4).is_err(), "{}", kind.name());
        assert!(engine.run(&[], &refs, 3).is_err(), "{}: parameters missing", kind.name());
    }
}

/// Every engine's word-column form gives the words of its canonical results, on random
/// programs of every type (narrow, unsigned, bool inputs and outputs), and refuses a word
/// that is no value of its input's type, as the canonical form refuses the value.
#[test]
fn every_engine_runs_on_words_as_on_canonical_columns() {
    use tcir::engine::{from_word, to_word};
    let mut rng = Rng::new(29);
    let mut refusals = 0;
    for round in 0..40 {
        let shape = tcir::random::Shape { inputs: 4, params: 2, insts: 30, outputs: 4 };
        let p = tcir::random::program(&mut rng, shape);
        let len = 1 + rng.below(700) as usize;
        let cols = tcir::random::inputs(&mut rng, &p, len);
        let params = tcir::random::params(&mut rng, &p);
        let refs: Vec<&[i64]> = cols.iter().map(Vec::as_slice).collect();
        let words: Vec<Vec<u32>> = cols.iter().map(|c| c.iter().map(|&r| to_word(r)).collect()).collect();
        let word_refs: Vec<&[u32]> = words.iter().map(Vec::as_slice).collect();
        for kind in Kind::ALL {
            let engine = engines::build(*kind, &p).expect("builds");
            let want = engine.run(&params, &refs, len).expect("runs");
            let mut out: Vec<Vec<u32>> = p.outputs.iter().map(|_| vec![0; len]).collect();
            let mut views: Vec<&mut [u32]> = out.iter_mut().map(Vec::as_mut_slice).collect();
            engine.run_words(&params, &word_refs, &mut views, len).expect("runs on words");
            for (k, o) in p.outputs.iter().enumerate() {
                let ty = p.ty(o.value);
                let got: Vec<i64> = out[k].iter().map(|&w| from_word(w, ty)).collect();
                assert_eq!(got, want.columns[k], "round {round}: {} output {}", kind.name(), o.name);
            }
            // A word outside a narrow input's type, where there is one, is refused.
            if let Some((i, input)) =
                p.inputs.values().enumerate().find(|(_, i)| !tcir::engine::every_word_fits(i.ty))
            {
                let mut bad = words.clone();
                bad[i][len / 2] = to_word(input.ty.max_raw() + 1);
                let bad_refs: Vec<&[u32]> = bad.iter().map(Vec::as_slice).collect();
                let mut views: Vec<&mut [u32]> = out.iter_mut().map(Vec::as_mut_slice).collect();
                let e = engine.run_words(&params, &bad_refs, &mut views, len);
                assert!(e.is_err(), "round {round}: {} took a word outside {}", kind.name(), input.ty);
                refusals += 1;
            }
            // Output columns of the wrong length are refused.
            let mut short: Vec<Vec<u32>> = p.outputs.iter().map(|_| vec![0; len - 1]).collect();
            let mut views: Vec<&mut [u32]> = short.iter_mut().map(Vec::as_mut_slice).collect();
            assert!(engine.run_words(&params, &word_refs, &mut views, len).is_err(), "{}", kind.name());
        }
    }
    assert!(refusals >= 40, "narrow inputs were tried: {refusals}");
}
