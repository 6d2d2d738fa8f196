//! Programs that exercise every primitive, and the values to run them on: shared by the
//! backends' exhaustive tests, so each holds its arithmetic to the same cases.

use crate::ir::{Input, Inst, Output};
use crate::{BinaryOp, CmpOp, Op, Program, ShiftOp, Type, UnaryOp, Verified};

/// The operand pairs of two value lists, as two columns: every `a` with every `b`.
pub fn pairs(va: &[i64], vb: &[i64]) -> (Vec<i64>, Vec<i64>) {
    let a = va.iter().flat_map(|&x| vb.iter().map(move |_| x)).collect();
    let b = va.iter().flat_map(|_| vb.iter().copied()).collect();
    (a, b)
}

/// A program of inputs `a: ta` and `b: tb` with one output for every primitive that
/// takes them, into each of `results` where the primitive changes format.
pub fn every_op(ta: Type, tb: Type, results: &[Type]) -> Verified {
    let mut p = Program::new(format!("ops on {ta} and {tb}"));
    let ia = p.inputs.push(Input { name: "a".into(), ty: ta });
    let ib = p.inputs.push(Input { name: "b".into(), ty: tb });
    let push = |p: &mut Program, op: Op, ty: Type| {
        let v = p.insts.push(Inst { op, ty });
        p.outputs.push(Output { name: format!("o{}", v.as_u32()), value: v });
        v
    };
    let (a, b) = (push(&mut p, Op::Input(ia), ta), push(&mut p, Op::Input(ib), tb));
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
    Verified::new(p).expect("every_op builds a valid program")
}

/// Every value of a type (for small ones) or its edges and a few between (for wide ones).
pub fn values(ty: Type) -> Vec<i64> {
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
