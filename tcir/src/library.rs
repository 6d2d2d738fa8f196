//! Rich operations, each defined once as a sequence of primitive instructions.
//!
//! Front ends call these to lower their generators and operators; backends see only the
//! primitives, so every backend agrees with the interpreter by construction. Each function's
//! exact result is the primitives' result; `docs/semantics.md` gives the formulas.

use crate::ir::{BinaryOp, Builder, CmpOp, ShiftOp, Value};
use crate::types::{Fixed, Type};

/// The largest filter width, in periods, that [`swave`] integrates over. Past it the
/// filtered wave is within `1 / SWAVE_MAX_PERIODS` of its mean; the cap keeps the running
/// integral's difference far from overflow.
pub const SWAVE_MAX_PERIODS: i64 = 1024;

impl Builder {
    fn fixed_of(&self, v: Value) -> Fixed {
        self.ty(v)
            .fixed()
            .expect("a library operation takes fixed-point values")
    }

    /// `min(max(x, lo), hi)`.
    pub fn clamp(&mut self, x: Value, lo: Value, hi: Value) -> Value {
        let m = self.binary(BinaryOp::Max, x, lo);
        self.binary(BinaryOp::Min, m, hi)
    }

    /// `a + (b - a) * t`, each step saturating in `a`'s type.
    pub fn lerp(&mut self, a: Value, b: Value, t: Value) -> Value {
        let ty = self.ty(a);
        let d = self.binary(BinaryOp::Sub, b, a);
        let p = self.binary_to(BinaryOp::Mul, d, t, ty);
        self.binary(BinaryOp::Add, a, p)
    }

    /// `x * k + offset`, saturating.
    pub fn scale(&mut self, x: Value, k: Value, offset: Value) -> Value {
        let ty = self.ty(x);
        let p = self.binary_to(BinaryOp::Mul, x, k, ty);
        self.binary(BinaryOp::Add, p, offset)
    }

    /// The integral of the unit square wave of duty cycle `duty` (in [0, 1]) from 0 to `t`:
    /// `floor(t) * duty + min(frac(t), duty)`, computed wrapping. Differences of it are exact
    /// while they fit, even where the integral itself has wrapped.
    fn square_integral(&mut self, t: Value, duty: Value) -> Value {
        let f = self.fixed_of(t);
        let ty = Type::Fixed(f);
        let frac_mask = self.constant(ty, f.wrap((1i128 << f.frac_bits) - 1));
        let int_mask = self.constant(ty, f.wrap(!((1i128 << f.frac_bits) - 1)));
        let whole = self.binary(BinaryOp::And, t, int_mask);
        let frac = self.binary(BinaryOp::And, t, frac_mask);
        let periods = self.binary_to(BinaryOp::MulWrap, whole, duty, ty);
        let partial = self.binary(BinaryOp::Min, frac, duty);
        self.binary(BinaryOp::AddWrap, periods, partial)
    }

    /// The antialiased square wave: a wave of frequency `freq`, phase `phase` (in periods)
    /// and duty cycle `duty`, high (one) for the first `duty` of each period, filtered by a box
    /// of width `width` in `x`'s units. The result is the wave's mean over the box, in [0, 1];
    /// a zero width point-samples it.
    pub fn swave(
        &mut self,
        x: Value,
        width: Value,
        phase: Value,
        freq: Value,
        duty: Value,
    ) -> Value {
        let f = self.fixed_of(x);
        let ty = Type::Fixed(f);
        let zero = self.constant(ty, 0);
        let one = self.int_const(f, 1);
        let duty = self.clamp(duty, zero, one);
        // Position and filter width, both in periods.
        let xf = self.binary_to(BinaryOp::Mul, x, freq, ty);
        let t = self.binary(BinaryOp::Add, xf, phase);
        let wf = self.binary_to(BinaryOp::Mul, width, freq, ty);
        let w_abs = self.unary(crate::ir::UnaryOp::Abs, wf);
        let cap = self.int_const(f, SWAVE_MAX_PERIODS);
        let w = self.binary(BinaryOp::Min, w_abs, cap);
        // The box [a, a + w] centred on t, its ends wrapping together so b - a = w exactly.
        let half = self.shift(ShiftOp::Shr, w, 1);
        let a = self.binary(BinaryOp::SubWrap, t, half);
        let b = self.binary(BinaryOp::AddWrap, a, w);
        let ia = self.square_integral(a, duty);
        let ib = self.square_integral(b, duty);
        let area = self.binary(BinaryOp::SubWrap, ib, ia);
        let mean = self.binary_to(BinaryOp::Div, area, w, ty);
        let filtered = self.clamp(mean, zero, one);
        // Point sample where the box has no width.
        let frac_mask = self.constant(ty, f.wrap((1i128 << f.frac_bits) - 1));
        let frac = self.binary(BinaryOp::And, t, frac_mask);
        let high = self.cmp(CmpOp::Lt, frac, duty);
        let sample = self.select(high, one, zero);
        let no_width = self.cmp(CmpOp::Eq, w, zero);
        self.select(no_width, sample, filtered)
    }
}
