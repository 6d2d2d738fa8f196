//! Tiered kernels: the quick tier runs at once, the optimized one takes over when it is
//! ready, and every run gives the interpreter's bits whichever tier ran it.

use backend_native::{Kernel, TieredKernel};
use tcir::random::{self, Rng, Shape};
use tcir::Analyzed;

fn shape(insts: usize) -> Shape {
    Shape { inputs: 3, params: 2, insts, outputs: 3 }
}

#[test]
fn kernels_can_be_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<Kernel>();
    shared::<TieredKernel>();
}

#[test]
fn both_tiers_give_the_interpreters_bits_before_and_after_tiering_up() {
    for seed in 0..40u64 {
        let mut rng = Rng::new(seed ^ 0x713e);
        let p = random::program(&mut rng, shape(30 + seed as usize % 60));
        let len = [1usize, 7, 64, 1000][seed as usize % 4];
        let cols = random::inputs(&mut rng, &p, len);
        let params = random::params(&mut rng, &p);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&p, &params, &refs, len).expect("interpreter runs");

        let tiered =
            TieredKernel::compile(&Analyzed::optimized(&p)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        // Whatever tier is current now (usually the quick one).
        let early = tiered.current().run_canonical(&params, &refs, len).expect("runs");
        assert_eq!(early, want, "seed {seed}: before tiering up");
        let quick = tiered.quick().run_canonical_parallel(&params, &refs, len).expect("runs");
        assert_eq!(quick, want, "seed {seed}: quick tier");

        let best = tiered.wait();
        assert!(tiered.is_optimized(), "seed {seed}: {:?}", tiered.tier_up_error());
        assert!(std::ptr::eq(best, tiered.current()), "seed {seed}: `current` is the optimized kernel");
        assert!(!std::ptr::eq(best, tiered.quick()), "seed {seed}: the optimized kernel is another");
        let late = best.run_canonical_parallel(&params, &refs, len).expect("runs");
        assert_eq!(late, want, "seed {seed}: after tiering up");
    }
}

#[test]
fn a_program_that_does_not_verify_fails_at_once() {
    // A kernel compiles only a `Verified` program, and such a program is rejected where it
    // would become one, before any backend sees it.
    let mut rng = Rng::new(5);
    let mut p = random::program(&mut rng, shape(10)).into_program();
    // An output naming a value past the program's end.
    p.outputs[0].value = tcir::Value::from_u32(p.insts.len() as u32 + 7);
    let errors = tcir::Verified::new(p).expect_err("rejected");
    assert!(
        errors.iter().any(|e| matches!(e, tcir::verify::VerifyError::NoSuchValue { output: 0, .. })),
        "{errors:?}"
    );
}

#[test]
fn a_kernel_dropped_while_it_tiers_up_leaves_the_compiler_to_finish() {
    // Dropped straight away, while the optimized tier is still being compiled: the
    // compiling thread keeps its result to itself and frees it when done. Kernels of the
    // same programs built meanwhile are unaffected.
    let programs: Vec<_> =
        (0..8u64).map(|seed| random::program(&mut Rng::new(seed ^ 0xd509), shape(200))).collect();
    for p in &programs {
        drop(TieredKernel::compile(&Analyzed::optimized(p)).expect("compiles"));
    }
    for (seed, p) in programs.iter().enumerate() {
        let mut rng = Rng::new(seed as u64);
        let cols = random::inputs(&mut rng, p, 33);
        let params = random::params(&mut rng, p);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(p, &params, &refs, 33).expect("interpreter runs");
        let tiered = TieredKernel::compile(&Analyzed::optimized(p)).expect("compiles");
        assert_eq!(tiered.wait().run_canonical(&params, &refs, 33).expect("runs"), want);
    }
}
