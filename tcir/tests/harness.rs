//! The differential harness finds a wrong engine, shrinks its failure to a few
//! instructions, and names the instruction where it parts from the interpreter.

use tcir::engine::{Engine, Interp};
use tcir::harness::{self, Case, MinAsMax};
use tcir::random::{self, Rng, Shape};
use tcir::{BinaryOp, Op, Verified};

fn fails(case: &Case) -> bool {
    let cols = case.columns();
    let reference = Interp::new(&case.program);
    let faulty = MinAsMax::new(&case.program);
    matches!(harness::compare(&reference, &faulty, &case.params, &cols, case.len()), Ok(Some(_)))
}

#[test]
fn a_wrong_engine_is_found_shrunk_and_its_instruction_named() {
    let mut found = 0;
    for seed in 0..400u64 {
        let mut rng = Rng::new(seed ^ 0xd1ff);
        let program = random::program(&mut rng, Shape { insts: 40, ..Shape::default() });
        let len = 64;
        let case = Case {
            params: random::params(&mut rng, &program),
            inputs: random::inputs(&mut rng, &program, len),
            program,
        };
        if !fails(&case) {
            continue;
        }
        found += 1;
        let small = harness::shrink(case.clone(), &fails);
        assert!(fails(&small), "seed {seed}: the shrunk case still fails");
        assert_eq!(small.len(), 1, "seed {seed}: one pixel");
        // What is left computes: the constants a chain of operations needs do not count.
        let computed = small
            .program
            .insts
            .values()
            .filter(|i| !matches!(i.op, Op::Input(_) | Op::Param(_) | Op::Const(_)))
            .count();
        assert!(computed <= 6, "seed {seed}: {computed} instructions left\n{}", small.program);
        assert!(
            small.program.insts.values().any(|i| matches!(i.op, Op::Binary(BinaryOp::Min, ..))),
            "seed {seed}: the min is kept\n{}",
            small.program
        );
        // The first divergence, on the original case, is a min, at a pixel where the
        // engines differ there.
        let interp = |p: &Verified| -> Result<Box<dyn Engine>, ()> { Ok(Box::new(Interp::new(p))) };
        let faulty = |p: &Verified| -> Result<Box<dyn Engine>, ()> { Ok(Box::new(MinAsMax::new(p))) };
        let cols = case.columns();
        let d =
            harness::first_divergence(&case.program, &interp, &faulty, &case.params, &cols, case.len(), 7)
                .expect("runs")
                .expect("a divergence");
        assert!(matches!(case.program.insts[d.value].op, Op::Binary(BinaryOp::Min, ..)), "seed {seed}");
        assert_ne!(d.a, d.b);
        if found == 20 {
            break;
        }
    }
    assert!(found >= 20, "only {found} programs where the fault shows");
}

#[test]
fn agreeing_engines_have_no_divergence() {
    let mut rng = Rng::new(7);
    let program = random::program(&mut rng, Shape { insts: 30, ..Shape::default() });
    let inputs = random::inputs(&mut rng, &program, 50);
    let params = random::params(&mut rng, &program);
    let cols: Vec<&[i64]> = inputs.iter().map(|c| c.as_slice()).collect();
    let interp = |p: &Verified| -> Result<Box<dyn Engine>, ()> { Ok(Box::new(Interp::new(p))) };
    let d =
        harness::first_divergence(&program, &interp, &interp, &params, &cols, 50, usize::MAX).expect("runs");
    assert_eq!(d, None);
    let e = Interp::new(&program);
    assert_eq!(harness::compare(&e, &e, &params, &cols, 50).expect("runs"), None);
}

#[test]
fn a_batch_verifies_and_computes_each_program() {
    let mut rng = Rng::new(7);
    let programs: Vec<Verified> = (0..20).map(|_| random::program(&mut rng, Shape::default())).collect();
    let batch = harness::batch(&programs);
    Verified::new(batch.program().clone()).expect("a batch of verified programs verifies");
    let len = 37;
    let mut columns = Vec::new();
    let mut params = Vec::new();
    for p in &programs {
        columns.extend(random::inputs(&mut rng, p, len));
        params.extend(random::params(&mut rng, p));
    }
    let refs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
    let all = Interp::new(&batch).run(&params, &refs, len).expect("the batch runs");
    let (mut inputs, mut first_param) = (0, 0);
    for (k, p) in programs.iter().enumerate() {
        let own = &refs[inputs..inputs + p.inputs.len()];
        let own_params = &params[first_param..first_param + p.params.len()];
        let alone = Interp::new(p).run(own_params, own, len).expect("the program runs");
        for (name, column) in alone.names.iter().zip(&alone.columns) {
            assert_eq!(
                all.get(&format!("p{k}.{name}")),
                Some(column.as_slice()),
                "program {k}, output {name}"
            );
        }
        inputs += p.inputs.len();
        first_param += p.params.len();
    }
}

/// A case written as a regression file reads back as the same case.
#[test]
fn cases_round_trip_through_their_text() {
    for seed in 0..50u64 {
        let mut rng = Rng::new(seed);
        let program = random::program(&mut rng, Shape { insts: 12, ..Shape::default() });
        let case = Case {
            params: random::params(&mut rng, &program),
            inputs: random::inputs(&mut rng, &program, 1 + seed as usize % 5),
            program,
        };
        let text = case.to_text();
        assert_eq!(Case::parse(&text).as_ref(), Ok(&case), "seed {seed}:\n{text}");
    }
    assert!(Case::parse("; params 1\nprogram p\nend\n").is_err(), "a parameter too many");
    assert!(Case::parse("; input U x\nprogram p\n    input U: s15.16\nend\n").is_err());
}
