//! The WGSL backend: every shader validates (naga, no device), and every program runs
//! through wgpu (lavapipe on a machine without a GPU) with the interpreter's bits: the
//! stdlib textures on random inputs, and thousands of random programs, many to a shader.

use backend_wgsl::Kernel;
use tcir::engine::{Engine, Interp};
use tcir::random::{self, Rng, Shape};
use tcir::{Analyzed, Verified};

fn kernel(analyzed: &Analyzed) -> Kernel {
    Kernel::compile(analyzed).unwrap_or_else(|e| panic!("{}: {e}", analyzed.program.name))
}

#[test]
fn stdlib_shaders_validate_and_match_their_snapshots() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_stem().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&format!("{name}.tc"));
        let shader = backend_wgsl::emit(&Analyzed::optimized(&p)).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The text naga writes is WGSL that naga reads back and validates.
        backend_wgsl::validate(&shader.source).unwrap_or_else(|e| panic!("{name}: {e}"));
        insta::assert_snapshot!(format!("wgsl_{name}"), shader.source);
    }
}

#[test]
fn stdlib_textures_are_bit_exact_through_wgpu() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let optimized = kernel(&Analyzed::optimized(&p));
        let plain = kernel(&Analyzed::new(p.clone()));
        // The shader's WGSL text, read back by naga, runs as the module does.
        let text = Kernel::compile_text(&Analyzed::optimized(&p)).unwrap_or_else(|e| panic!("{name}: {e}"));
        for (seed, len) in [(1u64, 1usize), (2, 1000), (3, 16 * 1024 + 5)] {
            let mut rng = Rng::new(seed * 7919 + name.len() as u64);
            let cols = tcasm_tests::texture_inputs(&mut rng, &p, len);
            let params = if seed == 3 { random::params(&mut rng, &p) } else { p.default_params() };
            let engines: [&dyn Engine; 3] = [&optimized, &plain, &text];
            tcasm_tests::agree_with_interp(&name, &p, &engines, &params, &cols);
        }
    }
}

/// `count` random programs from `seed`, many to a shader (up to 1,500 instructions, which
/// a CPU driver compiles in about a second), checked against the interpreter: every other
/// shader optimized, the others as written (which isolates the backend), every third run
/// from its WGSL text; every tenth program built of the library's generators and operators
/// as well as primitives.
fn random_programs_agree(seed: u64, count: usize, len: usize) {
    let mut rng = Rng::new(seed);
    let mut programs: Vec<Verified> = Vec::new();
    let mut shaders = 0;
    for k in 0..count {
        programs.push(if k % 10 == 9 {
            random::texture_program(&mut rng, Shape::default())
        } else {
            random::program(&mut rng, Shape::default())
        });
        let insts: usize = programs.iter().map(|p| p.insts.len()).sum();
        if insts < 1500 && programs.len() < 50 && k + 1 < count {
            continue;
        }
        let batch = tcir::harness::batch(&std::mem::take(&mut programs));
        let analyzed =
            if shaders % 2 == 0 { Analyzed::optimized(&batch) } else { Analyzed::new(batch.clone()) };
        shaders += 1;
        // Every third shader runs from its WGSL text as naga reads it back.
        let engine = if shaders % 3 == 0 {
            Kernel::compile_text(&analyzed).unwrap_or_else(|e| panic!("seed {seed}, shader {shaders}: {e}"))
        } else {
            kernel(&analyzed)
        };
        let cols = random::inputs(&mut rng, &batch, len);
        let params = random::params(&mut rng, &batch);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        if let Err(e) = tcir::harness::agree(&Interp::new(&batch), &engine, &params, &refs, len) {
            // The output's name, `p{k}.…`, says which program of the shader.
            panic!("seed {seed}, shader {shaders}: {e}");
        }
    }
}

/// How many random programs each of the two tests below runs (1,000 unless
/// `WGSL_DIFF_PROGRAMS` says otherwise): two tests, so that two cores compile at once.
fn programs_per_test() -> usize {
    std::env::var("WGSL_DIFF_PROGRAMS").ok().and_then(|s| s.parse().ok()).unwrap_or(2000) / 2
}

#[test]
fn random_programs_are_bit_exact_through_wgpu_first_half() {
    random_programs_agree(0x5eed, programs_per_test(), 257);
}

#[test]
fn random_programs_are_bit_exact_through_wgpu_second_half() {
    random_programs_agree(0x5eed_0002, programs_per_test(), 257);
}

#[test]
fn random_shaders_validate_without_a_device() {
    let mut rng = Rng::new(11);
    for n in 0..2000 {
        let p = if n % 3 == 0 {
            random::texture_program(&mut rng, Shape::default())
        } else {
            random::program(&mut rng, Shape::default())
        };
        for analyzed in [Analyzed::optimized(&p), Analyzed::new(p.clone())] {
            let shader = backend_wgsl::emit(&analyzed)
                .unwrap_or_else(|e| panic!("program {n}: {e}\n{}", analyzed.program));
            if let Err(e) = backend_wgsl::validate(&shader.source) {
                panic!("program {n}: {e}\n{}\n{}", analyzed.program, shader.source);
            }
        }
    }
}

#[test]
fn parameters_change_without_a_new_shader() {
    let p = tcasm_tests::compile_stdlib("stripes.tc");
    let engine = kernel(&Analyzed::optimized(&p));
    let len = 513;
    let mut rng = Rng::new(3);
    let cols: Vec<Vec<i64>> =
        p.inputs.values().map(|_| (0..len).map(|_| rng.range(-4 << 16, 4 << 16)).collect()).collect();
    for _ in 0..5 {
        let params = random::params(&mut rng, &p);
        tcasm_tests::agree_with_interp("stripes", &p, &[&engine], &params, &cols);
    }
}

/// A left shift of constants whose set bits leave the word, on a path a select discards:
/// naga's WGSL reader evaluates such an expression as it reads and rejects it, so the text
/// must not hold one (the module takes the count from a variable there).
#[test]
fn the_text_holds_no_constant_shift_that_overflows() {
    let text = "program shifts
    input x: s15.16
    v0: s15.16 = input x
    v1: u14.18 = const 635.82479095458984375
    v2: s8.23 = convert v1
    v3: s15.16 = convert v2
    v4: s15.16 = add v0, v3
    output D_Red = v4
end
";
    let program = Verified::new(tcir::text::parse(text).expect("IR text")).expect("a valid program");
    let analyzed = Analyzed::new(program.clone());
    let shader = backend_wgsl::emit(&analyzed).expect("the module validates");
    backend_wgsl::validate(&shader.source).unwrap_or_else(|e| panic!("{e}\n{}", shader.source));
    let from_text = Kernel::compile_text(&analyzed).unwrap_or_else(|e| panic!("{e}"));
    let x: Vec<i64> = vec![i32::MIN as i64, -1, 0, 1, 65536, i32::MAX as i64];
    let engines: [&dyn Engine; 1] = [&from_text];
    tcasm_tests::agree_with_interp("shifts", &program, &engines, &program.default_params(), &[x]);
}
