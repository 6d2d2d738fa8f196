//! Host functions that kernels call, lane by lane, for the operations whose exact result
//! needs wider intermediates than 64-bit lanes give: division, square root, and the product
//! of two 32-bit unsigned values. They are the interpreter's own definition
//! (`tcir::semantics`), so these lanes agree with it by construction.

use tcir::{BinaryOp, Fixed, Type, UnaryOp};

/// The operation code a kernel passes to [`binary`].
pub(crate) fn op_code(op: BinaryOp) -> i64 {
    match op {
        BinaryOp::Mul => 0,
        BinaryOp::MulWrap => 1,
        _ => 2,
    }
}

/// Unpacks a type packed by [`crate::lower::pack`].
fn unpack(t: i64) -> Type {
    if t == 0xffff_ffff {
        return Type::Bool;
    }
    Type::Fixed(Fixed { signed: t >> 16 & 1 != 0, int_bits: (t >> 8) as u8, frac_bits: t as u8 })
}

/// The raw result, as the low 32 bits a kernel lane holds.
fn lane(raw: i64) -> i64 {
    raw as i32 as i64
}

/// `mul`, `mul.wrap` or `div` of raw `a: ta` and `b: tb`, giving `tr`.
pub(crate) extern "C" fn binary(a: i64, b: i64, ta: i64, tb: i64, tr: i64, op: i64) -> i64 {
    let op = match op {
        0 => BinaryOp::Mul,
        1 => BinaryOp::MulWrap,
        _ => BinaryOp::Div,
    };
    lane(tcir::semantics::binary(op, a, b, unpack(ta), unpack(tb), unpack(tr)))
}

/// `sqrt` of raw `a: ta`, giving `tr`.
pub(crate) extern "C" fn unary(a: i64, ta: i64, tr: i64, _op: i64) -> i64 {
    lane(tcir::semantics::unary(UnaryOp::Sqrt, a, unpack(ta), unpack(tr)))
}
