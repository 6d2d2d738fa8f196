//! Every stdlib texture through the native backend gives the interpreter's bits, on random
//! inputs (U, V, D, time, normals, colours), default and random parameters and odd buffer
//! lengths, on one core and on all, at both tiers and without the optimizer.

use backend_native::Cores;
use tcir::engine::Engine;
use tcir::random::Rng;
use tcir::EntityRef;

#[test]
fn stdlib_textures_are_bit_exact_on_random_inputs() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let kernel = tcasm_tests::native(&p, backend_native::Options::default());
        let quick = tcasm_tests::native(
            &p,
            backend_native::Options { tier: backend_native::Tier::Quick, ..Default::default() },
        );
        let plain = tcasm_tests::native_as_written(&p, backend_native::Options::default());
        for (seed, len) in [(1u64, 1usize), (2, 3), (3, 1000), (4, 16 * 1024 + 5), (5, 77)] {
            let mut rng = Rng::new(seed * 7919 + name.len() as u64);
            let cols = tcasm_tests::texture_inputs(&mut rng, &p, len);
            // The last seed sets every parameter at random: kernels assume nothing of them.
            let params = if seed == 5 { tcir::random::params(&mut rng, &p) } else { p.default_params() };
            // Optimized on one core and on all (shared however small the frame, and where
            // large enough), the quick tier, and the program as written.
            let engines: [&dyn Engine; 5] = [
                &kernel.on(Cores::One),
                &kernel.on(Cores::All),
                &kernel.on(Cores::Shared),
                &quick.on(Cores::One),
                &plain.on(Cores::One),
            ];
            tcasm_tests::agree_with_interp(&name, &p, &engines, &params, &cols);
        }
    }
}

/// On the frames `tcasm render` draws, V repeats along each row and D (and Time) over the
/// whole frame, so the kernels go past what they computed from those inputs in the last
/// iteration. Widths that end rows in the middle of an iteration, and a frame of one row,
/// at both tiers, serial and parallel: the interpreter's bits.
#[test]
fn stdlib_textures_reusing_values_along_rows_are_bit_exact() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let kernel = tcasm_tests::native(&p, backend_native::Options::default());
        let quick = tcasm_tests::native(
            &p,
            backend_native::Options { tier: backend_native::Tier::Quick, ..Default::default() },
        );
        assert!(kernel.reuses() > 0 && quick.reuses() > 0, "{name} reuses nothing");
        for (width, height, time) in [(100, 37, 0), (256, 9, 3 << 15), (61, 1, -(5 << 16))] {
            let surface = tcasm::render::Surface { width, height, scale: 4 << 16, time };
            let cols = tcasm::render::surface_inputs(&p, &surface);
            let params = p.default_params();
            let engines: [&dyn Engine; 4] = [
                &kernel.on(Cores::One),
                &kernel.on(Cores::All),
                &quick.on(Cores::One),
                &quick.on(Cores::Shared),
            ];
            tcasm_tests::agree_with_interp(
                &format!("{name}, {width}×{height}"),
                &p,
                &engines,
                &params,
                &cols,
            );
        }
    }
}

/// The optimized kernels also carry code for parameters near the program's values (each
/// from 0 to twice it): at the ends of those bounds and just past them (where the code for
/// any value runs), every stdlib texture gives the interpreter's bits.
#[test]
fn stdlib_textures_are_bit_exact_at_and_past_their_parameters_bounds() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let kernel = tcasm_tests::native(&p, backend_native::Options::default());
        let bounds =
            kernel.param_bounds().unwrap_or_else(|| panic!("{name}: no code for its values")).to_vec();
        let surface = tcasm::render::Surface { width: 67, height: 13, scale: 4 << 16, time: 1 << 15 };
        let cols = tcasm::render::surface_inputs(&p, &surface);
        let len = cols[0].len();
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let types: Vec<tcir::Type> = p.params.values().map(|q| tcir::Type::Fixed(q.ty)).collect();
        let lows: Vec<i64> = bounds.iter().map(|b| b.0).collect();
        let highs: Vec<i64> = bounds.iter().map(|b| b.1).collect();
        let above: Vec<i64> = bounds.iter().zip(&types).map(|(b, t)| (b.1 + 1).min(t.max_raw())).collect();
        let below: Vec<i64> = bounds.iter().zip(&types).map(|(b, t)| (b.0 - 1).max(t.min_raw())).collect();
        for (params, what) in
            [(&lows, "low ends"), (&highs, "high ends"), (&above, "above"), (&below, "below")]
        {
            let want = tcir::interp::run(&p, params, &refs, len).expect("interpreter runs");
            let got = kernel.run_canonical(params, &refs, len).expect("kernel runs");
            assert_eq!(got, want, "{name}, parameters at the bounds' {what}");
        }
    }
}

#[test]
fn uniforms_change_without_recompiling() {
    let p = tcasm_tests::compile_stdlib("stripes.tc");
    let kernel = tcasm_tests::native(&p, backend_native::Options::default());
    let duty = p.param_id("duty").expect("a duty parameter").index();
    let u: Vec<i64> = (0..64).map(|i| i * 4096).collect();
    let d = vec![0i64; 64];
    let cols: Vec<&[i64]> =
        p.inputs.values().map(|i| if i.name == "U" { u.as_slice() } else { d.as_slice() }).collect();
    for value in [0, 1 << 14, 1 << 15, 3 << 14, 1 << 16] {
        let mut params = p.default_params();
        params[duty] = value;
        let want = tcir::interp::run(&p, &params, &cols, 64).expect("runs");
        assert_eq!(kernel.run_canonical(&params, &cols, 64).expect("runs"), want);
    }
}

/// A conditional whose test holds alike on runs of pixels (here, halves of the frame) lets
/// the kernel jump over the branch no pixel of an iteration runs; the bits stay the
/// interpreter's, on the frame and on random inputs where the test varies pixel by pixel.
#[test]
fn conditionals_jump_over_branches_no_pixel_runs() {
    let source = "include \"macros.tc\"\n\
                  if_lt U; 2\n\
                  fnoise R, U, V, D; 4, 6, 0.5\n\
                  else\n\
                  noise R, U, V\n\
                  mul R, R, R\n\
                  sqrt R, R\n\
                  endif\n\
                  copy D_Red, R\ncopy D_Green, R\ncopy D_Blue, R\n";
    let macros = std::fs::read_to_string(tcasm_tests::root().join("stdlib/macros.tc")).expect("macros");
    let c = tcasm::compile_str("branches.tc", source, &[("macros.tc", &macros)]);
    let p = c.program.clone().unwrap_or_else(|| panic!("{}", c.rendered()));
    let surface = tcasm::render::Surface { width: 96, height: 40, scale: 4 << 16, time: 0 };
    let frame = tcasm::render::surface_inputs(&p, &surface);
    let mut rng = Rng::new(5);
    let len = frame[0].len();
    let random: Vec<Vec<i64>> =
        p.inputs.values().map(|_| (0..len).map(|_| rng.range(-4 << 16, 4 << 16)).collect()).collect();
    for tier in [backend_native::Tier::Optimized, backend_native::Tier::Quick] {
        let kernel = tcasm_tests::native(&p, backend_native::Options { tier, ..Default::default() });
        // One jump over each branch.
        assert_eq!(kernel.jumps(), 2, "{tier:?}");
        for cols in [&frame, &random] {
            let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
            let params = p.default_params();
            let want = tcir::interp::run(&p, &params, &refs, len).expect("runs");
            assert_eq!(kernel.run_canonical(&params, &refs, len).expect("runs"), want, "{tier:?}");
        }
    }
}

/// An antialiased colour table falls back to plain lookups where its window has no width;
/// where every window of an iteration has width, the kernel jumps over all three lookups
/// (what the jump skips is carried as any value, since only the selects the condition
/// decides against read it). The bits stay the interpreter's where D is nowhere zero (the
/// jump taken), zero everywhere (never taken), and zero on scattered pixels or runs.
#[test]
fn antialiased_tables_jump_over_their_plain_lookups() {
    for name in ["marble.tc", "wood.tc"] {
        let p = tcasm_tests::compile_stdlib(name);
        let surface = tcasm::render::Surface { width: 64, height: 24, scale: 4 << 16, time: 0 };
        let frame = tcasm::render::surface_inputs(&p, &surface);
        let len = frame[0].len();
        let d = p.input_id("D").expect("a D input").index();
        let mut rng = Rng::new(11);
        let with_d = |f: &dyn Fn(usize) -> Option<i64>| -> Vec<Vec<i64>> {
            let mut cols = frame.clone();
            for (i, v) in cols[d].iter_mut().enumerate() {
                if let Some(x) = f(i) {
                    *v = x;
                }
            }
            cols
        };
        let scattered: Vec<bool> = (0..len).map(|_| rng.chance(10)).collect();
        let cases = [
            with_d(&|_| None),
            with_d(&|_| Some(0)),
            with_d(&|i| scattered[i].then_some(0)),
            with_d(&|i| (i / 40 % 2 == 0).then_some(0)),
        ];
        for tier in [backend_native::Tier::Optimized, backend_native::Tier::Quick] {
            let kernel = tcasm_tests::native(&p, backend_native::Options { tier, ..Default::default() });
            assert_eq!(kernel.jumps(), 1, "{name}, {tier:?}");
            for cols in &cases {
                let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
                let params = p.default_params();
                let want = tcir::interp::run(&p, &params, &refs, len).expect("runs");
                assert_eq!(
                    kernel.run_canonical(&params, &refs, len).expect("runs"),
                    want,
                    "{name}, {tier:?}"
                );
            }
        }
    }
}
