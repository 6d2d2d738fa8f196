//! The shader's 32-bit algorithms against tcir's semantics, through wgpu: every primitive
//! on every pair of values of small formats (exhaustively), and on the edge values of the
//! 32-bit formats, where the products, quotients and roots need more than one word.

use backend_wgsl::Kernel;
use tcir::cases::{every_op, pairs, values};
use tcir::engine::Interp;
use tcir::harness;
use tcir::{Analyzed, BinaryOp, Type, Verified};

fn t(s: &str) -> Type {
    Type::parse(s).expect("a type").expect("not empty")
}

/// Runs `program` on every pair of `values` through wgpu and the interpreter.
fn check(program: &Verified) {
    let (ta, tb) = (program.inputs.as_slice()[0].ty, program.inputs.as_slice()[1].ty);
    let (a, b) = pairs(&values(ta), &values(tb));
    let kernel = Kernel::compile(&Analyzed::new(program.clone())).unwrap_or_else(|e| panic!("{e}"));
    let result = harness::agree(&Interp::new(program), &kernel, &[], &[&a, &b], a.len());
    if let Err(e) = result {
        panic!("{e}\n{}", kernel.shader().source);
    }
}

const SMALL: &[&str] = &["u1.0", "u0.3", "u2.1", "s0.0", "s1.1", "s0.3", "s2.2", "u4.0", "s3.0", "u0.5"];

#[test]
fn every_primitive_on_every_pair_of_small_values() {
    let small: Vec<Type> = SMALL.iter().map(|s| t(s)).collect();
    let results: Vec<Type> = ["u0.3", "s1.2", "u3.0", "s0.4", "u2.3"].iter().map(|s| t(s)).collect();
    let programs: Vec<Verified> = small
        .iter()
        .flat_map(|&ta| small.iter().map(move |&tb| (ta, tb)))
        .map(|(ta, tb)| every_op(ta, tb, &results))
        .collect();
    for p in &programs {
        check(p);
    }
}

const WIDE: &[&str] = &["s15.16", "s31.0", "u32.0", "u16.16", "s0.31", "u0.32", "s7.8"];

#[test]
fn every_primitive_on_the_edges_of_wide_formats() {
    let wide: Vec<Type> = WIDE.iter().map(|s| t(s)).collect();
    let results: Vec<Type> =
        ["s15.16", "u32.0", "s31.0", "u0.32", "s0.31", "u0.8", "s7.24"].iter().map(|s| t(s)).collect();
    for &ta in &wide {
        for &tb in &wide {
            check(&every_op(ta, tb, &results));
        }
    }
}

#[test]
fn an_empty_run_and_a_program_without_inputs() {
    let program = every_op(t("s15.16"), t("s15.16"), &[t("u0.8")]);
    let kernel = Kernel::compile(&Analyzed::new(program.clone())).unwrap_or_else(|e| panic!("{e}"));
    let out = tcir::engine::Engine::run(&kernel, &[], &[&[], &[]], 0).expect("an empty run");
    assert!(out.columns.iter().all(|c| c.is_empty()));
    let mut b = tcir::Builder::new("constant");
    let k = b.constant(Type::DEFAULT, 3 << 16);
    b.output("out", k);
    let constant = Verified::new(b.finish()).expect("verifies");
    let kernel = Kernel::compile(&Analyzed::new(constant.clone())).unwrap_or_else(|e| panic!("{e}"));
    let out = tcir::engine::Engine::run(&kernel, &[], &[], 1000).expect("runs");
    assert_eq!(out.columns, vec![vec![3 << 16; 1000]]);
}

/// A program of the operations with multi-word algorithms only (products, quotients and
/// roots into several formats), on `a: ta` and `b: tb`.
fn wide_ops(ta: Type, tb: Type) -> Verified {
    let mut b = tcir::Builder::new(format!("wide ops on {ta} and {tb}"));
    let (ia, ib) = (b.declare_input("a", ta), b.declare_input("b", tb));
    let (a, x) = (b.input(ia), b.input(ib));
    for r in ["s15.16", "u32.0", "s0.31", "u8.24", "s31.0"] {
        let r = t(r);
        for (name, op) in [("mul", BinaryOp::Mul), ("mulw", BinaryOp::MulWrap), ("div", BinaryOp::Div)] {
            let v = b.binary_to(op, a, x, r);
            b.output(&format!("{name} {r}"), v);
        }
        let v = b.sqrt(a, r);
        b.output(&format!("sqrt {r}"), v);
    }
    Verified::new(b.finish()).unwrap_or_else(|e| panic!("{e:?}"))
}

/// Random 32-bit operands (edge-heavy, and uniform over all bits), many of them: the
/// correction steps of the division and the root are taken only on rare operands.
#[test]
fn multi_word_algorithms_on_random_32_bit_operands() {
    let mut rng = tcir::random::Rng::new(99);
    let len = 1 << 17;
    for (ta, tb) in [("u32.0", "u32.0"), ("s15.16", "s15.16"), ("u0.32", "s31.0"), ("s31.0", "u16.16")] {
        let program = wide_ops(t(ta), t(tb));
        let column = |rng: &mut tcir::random::Rng, ty: Type| -> Vec<i64> {
            let f = ty.fixed().expect("fixed");
            (0..len)
                .map(|i| {
                    if i % 2 == 0 {
                        tcir::random::raw(rng, ty)
                    } else {
                        f.wrap(rng.next_u64() as i128 >> (i % 7 * 4))
                    }
                })
                .collect()
        };
        let (a, b) = (column(&mut rng, t(ta)), column(&mut rng, t(tb)));
        let kernel = Kernel::compile(&Analyzed::new(program.clone())).unwrap_or_else(|e| panic!("{e}"));
        if let Err(e) = harness::agree(&Interp::new(&program), &kernel, &[], &[&a, &b], len) {
            panic!("{e}");
        }
    }
}
