//! A structured program (built from the fuzzer's bytes by `tcir::random`, with or without
//! the T-code library) on one native kernel the bytes choose (optimized or as written, quick
//! or optimized tier, one core or all), which must give the interpreter's bits. One kernel
//! an input, not four: Cranelift's compile is most of an execution, and the fuzzer's
//! mutations reach every choice.
#![no_main]

use backend_native::{Cores, Options, Tier};
use libfuzzer_sys::fuzz_target;
use tcasm_fuzz::Case;
use tcir::engine::Interp;
use tcir::Analyzed;

fuzz_target!(|data: &[u8]| {
    let case = Case::new(data, 80, 70);
    let (seed, program, params, len) = (case.seed, &case.program, &case.params, case.len);
    let cols = case.columns();
    let reference = Interp::new(program);
    let analyzed =
        if seed >> 32 & 1 == 0 { Analyzed::optimized(program) } else { Analyzed::new(program.clone()) };
    let tier = if seed >> 33 & 1 == 0 { Tier::Quick } else { Tier::Optimized };
    let cores = if seed >> 34 & 1 == 0 { Cores::One } else { Cores::Shared };
    let kernel = backend_native::compile_with(&analyzed, Options { tier, ..Default::default() })
        .expect("every verified program compiles");
    if let Err(e) = tcir::harness::agree(&reference, &kernel.on(cores), params, &cols, len) {
        panic!("seed {seed}, {tier:?} tier, {cores:?}: {e}");
    }
});
