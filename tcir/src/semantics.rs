//! The exact result of every operation on one pixel's raw values.
//!
//! This module is the definition `docs/semantics.md` describes. Raw values are held as
//! `i64` in canonical form (sign-extended when signed, zero-extended when not); intermediate
//! results are computed exactly in `i128` and then rounded down and saturated (or wrapped)
//! into the result type. No intermediate is observable: a backend may compute the same bits
//! any way it likes, for example 32-bit halves where it has no 64-bit integers.

use crate::entity::EntityRef;
use crate::ir::{BinaryOp, CmpOp, Op, Program, ShiftOp, UnaryOp, Value};
use crate::types::{Fixed, Type};

/// Rescales an exact raw value from `from` fraction bits to `to`, rounding down.
pub fn rescale(raw: i128, from: u32, to: u32) -> i128 {
    if to >= from {
        raw << (to - from)
    } else {
        raw >> (from - to)
    }
}

/// Floor division of exact integers; `d` is nonzero.
fn div_floor(n: i128, d: i128) -> i128 {
    let q = n / d;
    if (n % d != 0) && ((n < 0) != (d < 0)) {
        q - 1
    } else {
        q
    }
}

/// The integer square root: the largest `r` with `r * r <= n`.
pub fn isqrt(n: u128) -> u128 {
    if n < 2 {
        return n;
    }
    // Bit-by-bit, as a bit-serial machine does it: no floating point.
    let mut rem = n;
    let mut root: u128 = 0;
    let mut bit: u128 = 1 << ((127 - n.leading_zeros()) & !1);
    while bit != 0 {
        if rem >= root + bit {
            rem -= root + bit;
            root = (root >> 1) + bit;
        } else {
            root >>= 1;
        }
        bit >>= 2;
    }
    root
}

fn fixed(ty: Type) -> Fixed {
    match ty {
        Type::Fixed(f) => f,
        // Verified programs never ask for this; a bool reads as the integer 0 or 1.
        Type::Bool => Fixed { signed: false, int_bits: 1, frac_bits: 0 },
    }
}

/// The raw value instruction `v` of `program` computes on one pixel, from its operands' raw
/// values (`arg`), the pixel's inputs and the parameters: the definition one instruction at
/// a time, for evaluators that go pixel by pixel.
pub fn eval(program: &Program, v: Value, arg: impl Fn(Value) -> i64, inputs: &[i64], params: &[i64]) -> i64 {
    let inst = &program.insts[v];
    let t = |x: Value| program.ty(x);
    match inst.op {
        Op::Input(id) => inputs[id.index()],
        Op::Param(id) => params[id.index()],
        Op::Const(raw) => raw,
        Op::Unary(op, a) => unary(op, arg(a), t(a), inst.ty),
        Op::Binary(op, a, b) => binary(op, arg(a), arg(b), t(a), t(b), inst.ty),
        Op::Shift(op, a, n) => shift(op, arg(a), n, inst.ty),
        Op::Cmp(op, a, b) => cmp(op, arg(a), arg(b)),
        Op::Select(c, a, b) => {
            if arg(c) != 0 {
                arg(a)
            } else {
                arg(b)
            }
        }
        Op::Convert(a) => convert(arg(a), t(a), inst.ty),
    }
}

/// A unary operation on `a` of type `ta`, giving type `tr`.
pub fn unary(op: UnaryOp, a: i64, ta: Type, tr: Type) -> i64 {
    match (op, tr) {
        (UnaryOp::Not, Type::Bool) => 1 - a,
        (UnaryOp::Not, Type::Fixed(f)) => f.wrap(!(a as i128)),
        (UnaryOp::Neg, _) => fixed(tr).saturate(-(a as i128)),
        (UnaryOp::Abs, _) => fixed(tr).saturate((a as i128).abs()),
        (UnaryOp::Sqrt, _) => {
            let (fa, fr) = (fixed(ta), fixed(tr));
            if a <= 0 {
                return 0;
            }
            // floor(sqrt(a / 2^Fa) * 2^Fr) = isqrt(floor(a * 2^(2 Fr - Fa))).
            let scaled = rescale(a as i128, fa.frac_bits as u32, 2 * fr.frac_bits as u32);
            fr.saturate(isqrt(scaled as u128) as i128)
        }
    }
}

/// A binary operation on `a: ta` and `b: tb`, giving type `tr`.
pub fn binary(op: BinaryOp, a: i64, b: i64, ta: Type, tb: Type, tr: Type) -> i64 {
    let (a, b) = (a as i128, b as i128);
    if tr == Type::Bool {
        return match op {
            BinaryOp::And => (a & b) as i64,
            BinaryOp::Or => (a | b) as i64,
            BinaryOp::Xor => (a ^ b) as i64,
            BinaryOp::Min => a.min(b) as i64,
            BinaryOp::Max => a.max(b) as i64,
            _ => 0,
        };
    }
    let r = fixed(tr);
    match op {
        BinaryOp::Add => r.saturate(a + b),
        BinaryOp::Sub => r.saturate(a - b),
        BinaryOp::AddWrap => r.wrap(a + b),
        BinaryOp::SubWrap => r.wrap(a - b),
        BinaryOp::Mul | BinaryOp::MulWrap => {
            let f = fixed(ta).frac_bits as u32 + fixed(tb).frac_bits as u32;
            let p = rescale(a * b, f, r.frac_bits as u32);
            if op == BinaryOp::Mul {
                r.saturate(p)
            } else {
                r.wrap(p)
            }
        }
        BinaryOp::Div => {
            if b == 0 {
                return match a.signum() {
                    1 => r.max_raw(),
                    -1 => r.min_raw(),
                    _ => 0,
                };
            }
            // floor((a / 2^Fa) / (b / 2^Fb) * 2^Fr) = floor(a * 2^(Fb + Fr - Fa) / b).
            let e = fixed(tb).frac_bits as i32 + r.frac_bits as i32 - fixed(ta).frac_bits as i32;
            let q = if e >= 0 { div_floor(a << e, b) } else { div_floor(a, b << -e) };
            r.saturate(q)
        }
        BinaryOp::Min => a.min(b) as i64,
        BinaryOp::Max => a.max(b) as i64,
        BinaryOp::And => r.wrap(a & b),
        BinaryOp::Or => r.wrap(a | b),
        BinaryOp::Xor => r.wrap(a ^ b),
    }
}

/// A shift of `a` by a constant `n` within type `ty`.
pub fn shift(op: ShiftOp, a: i64, n: u8, ty: Type) -> i64 {
    match op {
        ShiftOp::Shl => fixed(ty).wrap((a as i128) << n),
        ShiftOp::Shr => a >> n,
    }
}

/// A comparison of two raw values of one type.
pub fn cmp(op: CmpOp, a: i64, b: i64) -> i64 {
    let r = match op {
        CmpOp::Lt => a < b,
        CmpOp::Le => a <= b,
        CmpOp::Gt => a > b,
        CmpOp::Ge => a >= b,
        CmpOp::Eq => a == b,
        CmpOp::Ne => a != b,
    };
    r as i64
}

/// A change of format from `ta` to `tr`: round down, then saturate.
pub fn convert(a: i64, ta: Type, tr: Type) -> i64 {
    match (ta, tr) {
        (_, Type::Bool) => (a != 0) as i64,
        (Type::Bool, Type::Fixed(r)) => {
            if a != 0 {
                r.one_raw()
            } else {
                0
            }
        }
        (Type::Fixed(f), Type::Fixed(r)) => {
            r.saturate(rescale(a as i128, f.frac_bits as u32, r.frac_bits as u32))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Fixed;

    const S16: Type = Type::DEFAULT;
    const ONE: i64 = 1 << 16;
    const MAX: i64 = i32::MAX as i64;
    const MIN: i64 = i32::MIN as i64;

    fn t(s: &str) -> Type {
        Type::parse(s).unwrap().unwrap()
    }

    fn bin(op: BinaryOp, a: i64, b: i64) -> i64 {
        binary(op, a, b, S16, S16, S16)
    }

    #[test]
    fn add_sub_saturate_and_wrap() {
        assert_eq!(bin(BinaryOp::Add, 0, 0), 0);
        assert_eq!(bin(BinaryOp::Add, ONE, -ONE), 0);
        assert_eq!(bin(BinaryOp::Add, MAX, 1), MAX);
        assert_eq!(bin(BinaryOp::Add, MIN, -1), MIN);
        assert_eq!(bin(BinaryOp::Sub, MIN, 1), MIN);
        assert_eq!(bin(BinaryOp::Sub, 0, MIN), MAX);
        assert_eq!(bin(BinaryOp::AddWrap, MAX, 1), MIN);
        assert_eq!(bin(BinaryOp::SubWrap, MIN, 1), MAX);
        let u8t = t("u8.0");
        assert_eq!(binary(BinaryOp::Sub, 3, 5, u8t, u8t, u8t), 0);
        assert_eq!(binary(BinaryOp::SubWrap, 3, 5, u8t, u8t, u8t), 254);
    }

    #[test]
    fn mul_rounds_down_and_saturates() {
        assert_eq!(bin(BinaryOp::Mul, ONE / 2, ONE / 2), ONE / 4);
        assert_eq!(bin(BinaryOp::Mul, 1, 1), 0); // 2^-32 rounds down to 0
        assert_eq!(bin(BinaryOp::Mul, -1, 1), -1); // -2^-32 rounds down to -2^-16
        assert_eq!(bin(BinaryOp::Mul, MAX, MAX), MAX);
        assert_eq!(bin(BinaryOp::Mul, MIN, MAX), MIN);
        assert_eq!(bin(BinaryOp::Mul, MIN, MIN), MAX);
        assert_eq!(bin(BinaryOp::Mul, -3 * ONE, 2 * ONE), -6 * ONE);
        // Wrapping keeps the low 32 bits of the rounded product.
        assert_eq!(bin(BinaryOp::MulWrap, 20000 * ONE, 4 * ONE), (80000 - 65536) * ONE);
        assert_eq!(bin(BinaryOp::MulWrap, 20000 * ONE, 2 * ONE), (40000 - 65536) * ONE);
        // Mixed formats: u0.8 * s15.16 -> u0.8.
        assert_eq!(binary(BinaryOp::Mul, 128, ONE / 2, t("u0.8"), S16, t("u0.8")), 64);
    }

    #[test]
    fn div_rounds_down_and_handles_zero() {
        assert_eq!(bin(BinaryOp::Div, ONE, 2 * ONE), ONE / 2);
        assert_eq!(bin(BinaryOp::Div, ONE, 3 * ONE), 21845);
        assert_eq!(bin(BinaryOp::Div, -ONE, 3 * ONE), -21846);
        assert_eq!(bin(BinaryOp::Div, 5, 0), MAX);
        assert_eq!(bin(BinaryOp::Div, -5, 0), MIN);
        assert_eq!(bin(BinaryOp::Div, 0, 0), 0);
        assert_eq!(bin(BinaryOp::Div, MAX, 1), MAX);
        assert_eq!(bin(BinaryOp::Div, MIN, -ONE), MAX);
        assert_eq!(binary(BinaryOp::Div, 3, 4, t("u8.0"), t("u8.0"), t("u0.8")), 192);
        assert_eq!(binary(BinaryOp::Div, 200, 1, t("u0.8"), t("u8.0"), t("u0.4")), 12);
    }

    #[test]
    fn unary_edges() {
        assert_eq!(unary(UnaryOp::Neg, MIN, S16, S16), MAX);
        assert_eq!(unary(UnaryOp::Abs, MIN, S16, S16), MAX);
        assert_eq!(unary(UnaryOp::Abs, -ONE, S16, S16), ONE);
        assert_eq!(unary(UnaryOp::Neg, 5, t("u4.4"), t("u4.4")), 0);
        assert_eq!(unary(UnaryOp::Not, 0, S16, S16), -1);
        assert_eq!(unary(UnaryOp::Not, 0, t("u4.4"), t("u4.4")), 255);
        assert_eq!(unary(UnaryOp::Not, 1, Type::Bool, Type::Bool), 0);
    }

    #[test]
    fn sqrt_exact() {
        assert_eq!(unary(UnaryOp::Sqrt, 4 * ONE, S16, S16), 2 * ONE);
        assert_eq!(unary(UnaryOp::Sqrt, ONE / 4, S16, S16), ONE / 2);
        assert_eq!(unary(UnaryOp::Sqrt, 2 * ONE, S16, S16), 92681); // sqrt 2 = 1.41421...
        assert_eq!(unary(UnaryOp::Sqrt, -ONE, S16, S16), 0);
        assert_eq!(unary(UnaryOp::Sqrt, 0, S16, S16), 0);
        assert_eq!(unary(UnaryOp::Sqrt, MAX, S16, S16), 11863283); // 181.0193...
        assert_eq!(unary(UnaryOp::Sqrt, 1, S16, S16), 256); // sqrt(2^-16) = 2^-8
        assert_eq!(unary(UnaryOp::Sqrt, 255, t("u0.8"), t("u0.8")), 255);
        assert_eq!(unary(UnaryOp::Sqrt, 2 * ONE, S16, t("u0.8")), 255); // saturates
        for n in 0..5000u128 {
            let r = isqrt(n);
            assert!(r * r <= n && (r + 1) * (r + 1) > n);
        }
        assert_eq!(isqrt(u128::MAX), u64::MAX as u128);
    }

    #[test]
    fn shifts_and_converts() {
        assert_eq!(shift(ShiftOp::Shr, -1, 4, S16), -1);
        assert_eq!(shift(ShiftOp::Shr, -ONE, 16, S16), -1);
        assert_eq!(shift(ShiftOp::Shl, MAX, 1, S16), -2);
        assert_eq!(shift(ShiftOp::Shl, 0x80, 1, t("u8.0")), 0);
        assert_eq!(convert(-1, S16, t("s7.8")), -1);
        assert_eq!(convert(ONE * 1000, S16, t("s7.8")), 32767);
        assert_eq!(convert(-ONE, S16, t("u0.8")), 0);
        assert_eq!(convert(ONE, S16, t("u0.8")), 255);
        assert_eq!(convert(255, t("u0.8"), S16), 255 << 8);
        assert_eq!(convert(1, Type::Bool, S16), ONE);
        assert_eq!(convert(1, Type::Bool, t("u0.8")), 255);
        assert_eq!(convert(ONE, S16, Type::Bool), 1);
        assert_eq!(Fixed::DEFAULT.one_raw(), ONE);
    }

    #[test]
    fn comparisons() {
        assert_eq!(cmp(CmpOp::Lt, -1, 0), 1);
        assert_eq!(cmp(CmpOp::Le, 0, 0), 1);
        assert_eq!(cmp(CmpOp::Gt, MIN, MAX), 0);
        assert_eq!(cmp(CmpOp::Ge, MAX, MAX), 1);
        assert_eq!(cmp(CmpOp::Eq, 3, 3), 1);
        assert_eq!(cmp(CmpOp::Ne, 3, 3), 0);
    }
}
