//! The bit-level allocator under pressure: a structured program (built from the fuzzer's
//! bytes by `tcir::random`, with or without the T-code library) compiled for Pixel-Planes 5
//! with the allocation checker on, in as little pixel memory as it fits (the bytes draw a
//! size; where the program needs more, the least that fits, which the error names), so that
//! values are swapped to the backing store and moved within pixel memory. The commands run
//! on the simulated machine must give the interpreter's bits.
#![no_main]

use backend_igc::{CompileError, Level, Options, Pp5};
use libfuzzer_sys::fuzz_target;
use tcasm_fuzz::Case;
use tcir::engine::Interp;
use tcir::Analyzed;

fuzz_target!(|data: &[u8]| {
    let case = Case::new(data, 60, 40);
    let (seed, program, params, len) = (case.seed, &case.program, &case.params, case.len);
    let cols = case.columns();
    let analyzed =
        if seed >> 32 & 1 == 0 { Analyzed::optimized(program) } else { Analyzed::new(program.clone()) };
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
        Err(
            CompileError::TooBig { fits: None, .. }
            | CompileError::BackingFull { .. }
            | CompileError::TooManyColumns { .. },
        ) => return,
        // The checker found the allocation wrong.
        Err(e @ CompileError::Check(_)) => panic!("seed {seed}, {memory_bits} bits, {level:?}: {e}"),
    };
    if let Err(e) = tcir::harness::agree(&Interp::new(program), &engine, params, &cols, len) {
        panic!("seed {seed}, {} bits, {level:?}: {e}", engine.compiled().stats().pixel_bits);
    }
});
