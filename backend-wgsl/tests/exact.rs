//! The shader's 32-bit algorithms against tcir's semantics, through wgpu: every primitive
//! on every pair of values of small formats (exhaustively), and on the edge values of the
//! 32-bit formats, where the products, quotients and roots need more than one word.

use backend_wgsl::Kernel;
use tcir::engine::Interp;
use tcir::harness;
use tcir::ir::{Input, Inst, Output};
use tcir::{Analyzed, BinaryOp, CmpOp, Op, Program, ShiftOp, Type, UnaryOp, Value, Verified};

fn t(s: &str) -> Type {
    Type::parse(s).expect("a type").expect("not empty")
}

/// A program of inputs `a: ta` and `b: tb` with one output for every primitive that
/// takes them, into each of `results` where the primitive changes format.
fn every_op(ta: Type, tb: Type, results: &[Type]) -> Verified {
    let mut p = Program::new(format!("ops on {ta} and {tb}"));
    p.inputs = vec![Input { name: "a".into(), ty: ta }, Input { name: "b".into(), ty: tb }];
    let push = |p: &mut Program, op: Op, ty: Type| {
        p.insts.push(Inst { op, ty });
        let v = Value(p.insts.len() as u32 - 1);
        p.outputs.push(Output { name: format!("o{}", v.0), value: v });
        v
    };
    let (a, b) = (
        push(&mut p, Op::Input(tcir::ir::InputId(0)), ta),
        push(&mut p, Op::Input(tcir::ir::InputId(1)), tb),
    );
    for &r in results {
        for op in [BinaryOp::Mul, BinaryOp::MulWrap, BinaryOp::Div] {
            push(&mut p, Op::Binary(op, a, b), r);
            push(&mut p, Op::Binary(op, b, a), r);
        }
        push(&mut p, Op::Unary(UnaryOp::Sqrt, a), r);
        push(&mut p, Op::Convert(a), r);
        push(&mut p, Op::Convert(b), r);
    }
    let flag = push(&mut p, Op::Convert(a), Type::Bool);
    for &r in results {
        push(&mut p, Op::Convert(flag), r);
    }
    if ta == tb {
        use BinaryOp::*;
        for op in [Add, Sub, AddWrap, SubWrap, Min, Max, And, Or, Xor] {
            push(&mut p, Op::Binary(op, a, b), ta);
        }
        for op in [UnaryOp::Neg, UnaryOp::Abs, UnaryOp::Not] {
            push(&mut p, Op::Unary(op, a), ta);
        }
        for n in (0..ta.width() as u8).step_by(3).chain([ta.width() as u8 - 1]) {
            push(&mut p, Op::Shift(ShiftOp::Shl, a, n), ta);
            push(&mut p, Op::Shift(ShiftOp::Shr, a, n), ta);
        }
        let mut lt = a;
        for op in [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge, CmpOp::Eq, CmpOp::Ne] {
            lt = push(&mut p, Op::Cmp(op, a, b), Type::Bool);
        }
        let c = push(&mut p, Op::Cmp(CmpOp::Lt, a, b), Type::Bool);
        push(&mut p, Op::Binary(BinaryOp::Xor, c, lt), Type::Bool);
        push(&mut p, Op::Binary(BinaryOp::And, c, flag), Type::Bool);
        push(&mut p, Op::Binary(BinaryOp::Or, c, flag), Type::Bool);
        push(&mut p, Op::Unary(UnaryOp::Not, c), Type::Bool);
        push(&mut p, Op::Select(c, a, b), ta);
    }
    Verified::new(p).unwrap_or_else(|e| panic!("{e:?}"))
}

/// Every value of a type (for small ones) or its edges and a few between (for wide ones).
fn values(ty: Type) -> Vec<i64> {
    let f = ty.fixed().expect("fixed");
    if f.width() <= 5 {
        return (f.min_raw()..=f.max_raw()).collect();
    }
    let (lo, hi) = (f.min_raw(), f.max_raw());
    let mut v =
        vec![lo, lo + 1, lo + 2, -2, -1, 0, 1, 2, 3, hi / 2, hi / 2 + 1, hi - 1, hi, 1 << f.frac_bits];
    v.extend([0x1234_5678, 0x7654_3210, 0xffff, 0x10000, 0x10001, 46341, 65535 * 65535, 0x8000_0001]);
    v.retain(|&x| f.contains(x));
    v.sort();
    v.dedup();
    v
}

/// Runs `program` on every pair of `values` through wgpu and the interpreter.
fn check(program: &Verified) {
    let (ta, tb) = (program.inputs[0].ty, program.inputs[1].ty);
    let (va, vb) = (values(ta), values(tb));
    let a: Vec<i64> = va.iter().flat_map(|&x| vb.iter().map(move |_| x)).collect();
    let b: Vec<i64> = va.iter().flat_map(|_| vb.iter().copied()).collect();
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
