//! A structured program (built from the fuzzer's bytes by `tcir::random`, with or without
//! the T-code library) on one native kernel the bytes choose (optimized or as written, quick
//! or optimized tier, one core or all), which must give the interpreter's bits. One kernel
//! an input, not four: Cranelift's compile is most of an execution, and the fuzzer's
//! mutations reach every choice.
#![no_main]

use backend_native::{Cores, Options, Tier};
use libfuzzer_sys::fuzz_target;
use tcir::engine::Interp;
use tcir::random::{self, Rng, Shape};
use tcir::Analyzed;

fuzz_target!(|data: &[u8]| {
    let mut seed = [0u8; 8];
    for (i, b) in data.iter().enumerate() {
        seed[i % 8] ^= b.rotate_left(i as u32 / 8);
    }
    let seed = u64::from_le_bytes(seed);
    let mut rng = Rng::new(seed);
    let shape = Shape {
        inputs: 1 + (seed as usize % 4),
        params: (seed >> 8) as usize % 3,
        insts: 1 + data.len() % 80,
        outputs: 1 + (seed >> 16) as usize % 3,
    };
    let program = if seed % 2 == 0 { random::program(&mut rng, shape) } else { random::texture_program(&mut rng, shape) };
    let len = 1 + (seed >> 24) as usize % 70;
    let inputs = random::inputs(&mut rng, &program, len);
    let params = random::params(&mut rng, &program);
    let cols: Vec<&[i64]> = inputs.iter().map(|c| c.as_slice()).collect();
    let reference = Interp::new(&program);
    let analyzed = if seed >> 32 & 1 == 0 { Analyzed::optimized(&program) } else { Analyzed::new(program.clone()) };
    let tier = if seed >> 33 & 1 == 0 { Tier::Quick } else { Tier::Optimized };
    let cores = if seed >> 34 & 1 == 0 { Cores::One } else { Cores::Shared };
    let kernel = backend_native::compile_with(&analyzed, Options { tier, ..Default::default() })
        .expect("every verified program compiles");
    if let Err(e) = tcir::harness::agree(&reference, &kernel.on(cores), &params, &cols, len) {
        panic!("seed {seed}, {tier:?} tier, {cores:?}: {e}");
    }
});
