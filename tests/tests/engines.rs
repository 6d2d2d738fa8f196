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
