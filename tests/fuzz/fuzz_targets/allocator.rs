//! The bit-level allocator under pressure: a structured program (built from the fuzzer's
//! bytes by `tcir::random`, with or without the T-code library) compiled for Pixel-Planes 5
//! with the allocation checker on, in as little pixel memory as it fits (the bytes draw a
//! size; where the program needs more, the least that fits, which the error names), so that
//! values are swapped to the backing store and moved within pixel memory. The commands run
//! on the simulated machine must give the interpreter's bits.
#![no_main]

use backend_igc::{CompileError, Level, Options, Pp5};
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
        insts: 1 + data.len() % 60,
        outputs: 1 + (seed >> 16) as usize % 3,
    };
    let program =
        if seed >> 20 & 1 == 0 { random::program(&mut rng, shape) } else { random::texture_program(&mut rng, shape) };
    let len = 1 + (seed >> 24) as usize % 40;
    let inputs = random::inputs(&mut rng, &program, len);
    let params = random::params(&mut rng, &program);
    let cols: Vec<&[i64]> = inputs.iter().map(|c| c.as_slice()).collect();
    let analyzed = if seed >> 32 & 1 == 0 { Analyzed::optimized(&program) } else { Analyzed::new(program.clone()) };
    let level = if seed >> 33 & 3 == 0 { Level::O0 } else { Level::O2 };
    let memory_bits = 16 + (seed >> 40) as usize % 193;
    let options = Options { memory_bits, level, check: true };
    let engine = match Pp5::compile(&analyzed, &options) {
        Ok(engine) => engine,
        // The tightest memory the program fits: compiled there.
        Err(CompileError::TooBig { fits: Some(fits), .. }) => {
            match Pp5::compile(&analyzed, &Options { memory_bits: fits, ..options }) {
                Ok(engine) => engine,
                Err(e) => panic!("seed {seed}: the named {fits} bits do not fit: {e}"),
            }
        }
        // Beyond the machine (208 bits, 4096 of backing store, its columns): not the
        // allocator's to fix.
        Err(CompileError::TooBig { fits: None, .. } | CompileError::BackingFull { .. } | CompileError::TooManyColumns { .. }) => return,
        // The checker found the allocation wrong.
        Err(e @ CompileError::Check(_)) => panic!("seed {seed}, {memory_bits} bits, {level:?}: {e}"),
    };
    if let Err(e) = tcir::harness::agree(&Interp::new(&program), &engine, &params, &cols, len) {
        panic!("seed {seed}, {} bits, {level:?}: {e}", engine.compiled().stats().pixel_bits);
    }
});
