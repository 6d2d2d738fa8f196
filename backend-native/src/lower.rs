//! IR → Cranelift: one function whose loop runs the program over groups of four pixels,
//! branching past what a condition uniform across an iteration leaves unchanged.
//!
//! Every value lives in an `i32x4`: lane `k` holds pixel `k`'s raw value in canonical form
//! (sign-extended when signed, zero-extended when unsigned; a `u?.?` of 32 bits as its bit
//! pattern). A `bool` is a lane mask, all ones or all zeros, so `select` is `bitselect`.
//! Each primitive is lowered to vector instructions computing exactly the bits
//! `tcir::semantics` defines, chosen by the operands' ranges (`tcir::passes::ranges`):
//! the narrowest arithmetic that is exact, and no check of a bound that cannot be passed.
//! The few results that need more than 64-bit integers or 53-bit floats (a product of two
//! 32-bit unsigned values, divisions and roots of huge scaled operands) call that
//! definition itself, lane by lane.

use cranelift_codegen::cursor::{Cursor, FuncCursor};
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{
    types, AbiParam, Block, BlockArg, ConstantData, Endianness, FuncRef, Function, Inst, InstBuilder,
    MemFlagsData, Signature, StackSlotData, StackSlotKind, Type as ClType, Value as ClValue,
};
use cranelift_codegen::isa::{CallConv, TargetFrontendConfig};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use std::collections::{BTreeMap, HashMap};
use tcir::passes::ranges::{self, Range, Ranges};
use tcir::passes::skips;
use tcir::passes::Shaped;
use tcir::Facts;
use tcir::{BinaryOp, CmpOp, Fixed, Op, Program, ShiftOp, Type, UnaryOp, Value};

const V: ClType = types::I32X4;

const W: ClType = types::I64X2;

/// The fewest varying instructions a jump must pass over to be worth its check (a test and
/// a branch per iteration, about four machine instructions).
const MIN_SKIP: usize = 16;

/// The least weight (see [`weight`]) a stretch of values of some of the inputs must have,
/// beyond three for each value it keeps, for its reuse to be worth a test of its inputs each
/// iteration (a compare per input and group, and a branch) and the stores and loads of the
/// values it keeps.
const MIN_REUSE: usize = 4;

/// A rough cost of computing an instruction for four pixels, in machine instructions:
/// products, quotients and roots take several (widening, narrowing, saturation checks),
/// selects and compares two, the rest one.
fn weight(op: &Op) -> usize {
    match op {
        Op::Binary(BinaryOp::Mul | BinaryOp::Div, ..) | Op::Unary(UnaryOp::Sqrt, _) => 8,
        Op::Select(..) | Op::Cmp(..) | Op::Convert(_) => 2,
        Op::Input(_) | Op::Param(_) | Op::Const(_) => 0,
        _ => 1,
    }
}

/// The host functions a kernel may call: each takes raw operands, the packed types, and
/// returns the raw result (see [`helpers`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Helpers {
    pub binary: FuncRef,
    pub unary: FuncRef,
}

/// Packs a type for the helpers: `signed << 16 | int_bits << 8 | frac_bits`; `bool` is
/// 0xffff_ffff.
pub(crate) fn pack(t: Type) -> i64 {
    match t {
        Type::Bool => 0xffff_ffff,
        Type::Fixed(f) => ((f.signed as i64) << 16) | ((f.int_bits as i64) << 8) | f.frac_bits as i64,
    }
}

/// The kernel's signature: `(inputs: *const *const i32, outputs: *const *mut i32,
/// params: *const i32, count: i64)`, `count` a multiple of the pixels per iteration.
pub(crate) fn signature(ptr: ClType, call_conv: CallConv) -> Signature {
    let mut sig = Signature::new(call_conv);
    for _ in 0..3 {
        sig.params.push(AbiParam::new(ptr));
    }
    sig.params.push(AbiParam::new(types::I64));
    sig
}

struct Lowering<'a, 'b> {
    b: FunctionBuilder<'b>,
    program: &'a Program,
    /// Every value's range (where it shows a bound cannot be passed, no code checks it),
    /// known-zero low bits, and whether it varies per pixel (the others are uniform,
    /// computed before the loop).
    facts: &'a Facts,
    helpers: Helpers,
    /// Splatted constants, made once.
    splats: HashMap<i32, ClValue>,
    splats64: HashMap<i64, ClValue>,
    splats_f64: HashMap<u64, ClValue>,
    /// Values shifted left, by value and shift, made once per block: factors raised for a
    /// product's high halves (a sine's `x²` takes part in four products), hash bits moved
    /// to the top for the selects that test them.
    raised: HashMap<(ClValue, i64), ClValue>,
    /// The clamp bounds a uniform operand sets in a saturating sum or difference, by operand
    /// and case, made once (the hoisting pass moves them before the loop): every group and
    /// every use shares them, instead of each holding copies in registers.
    bounds: HashMap<(ClValue, u8), (Option<ClValue>, Option<ClValue>)>,
    /// Divisions in `f64` whose quotient only a clamp to constant bounds reads (an
    /// antialiased wave's ramp, clamped to [0, 1]), and the bounds: the clamp is done on
    /// the `f64` quotient, and its minimum and maximum pass their operand on.
    clamped_divs: HashMap<Value, ClampedDiv>,
    /// The minima and maxima whose clamp a division does (see `clamped_divs`).
    clamps_done: Vec<bool>,
    /// The entry block's jump into the loop: code that depends only on uniforms and cannot
    /// be hoisted (it divides) is inserted before it.
    entry_jump: Option<Inst>,
    /// The overflow thresholds of products by a uniform factor (see `by_uniform`), by
    /// factor, its shift, the product's shift and the result's bounds, made once.
    thresholds: HashMap<(Value, i64, i64, i64, i64), Thresholds>,
    /// The divisor of the `f64` division being lowered, already as its two halves, where a
    /// reused stretch keeps it so (its conversion done where the stretch is computed).
    prepared_divisor: Option<[ClValue; 2]>,
}

/// Where a saturating product `floor(x·c / 2^k)` by a uniform `c` leaves the result's
/// range: above `above.0` (if checked) it is `above.1`, below `below.0` it is `below.1`;
/// all four splatted `i32`s.
#[derive(Clone, Copy, Debug)]
struct Thresholds {
    above: Option<(ClValue, ClValue)>,
    below: Option<(ClValue, ClValue)>,
}

/// The bounds a division's quotient is clamped to: raw, within the result type's, `lo` at
/// most `hi`.
#[derive(Clone, Copy, Debug)]
struct ClampedDiv {
    lo: i128,
    hi: i128,
}

fn fixed(t: Type) -> Fixed {
    t.fixed().expect("a verified program gives fixed-point operands here")
}

impl Lowering<'_, '_> {
    /// Group `g`'s pixels of an input of type `ty` whose iteration starts at `addr`.
    fn read_input(&mut self, addr: ClValue, g: usize, ty: Type) -> ClValue {
        let v = self.b.ins().load(V, MemFlagsData::new(), addr, (16 * g) as i32);
        if ty == Type::Bool {
            // Raw 0 or 1 becomes a lane mask.
            let z = self.splat(0);
            self.b.ins().isub(z, v)
        } else {
            v
        }
    }

    /// A splatted `i32` constant, built once (the hoisting pass moves it before the loop).
    fn splat(&mut self, v: i64) -> ClValue {
        let v = v as i32;
        if let Some(&s) = self.splats.get(&v) {
            return s;
        }
        let c = self.b.ins().iconst(types::I32, v as i64);
        let s = self.b.ins().splat(V, c);
        self.splats.insert(v, s);
        s
    }

    fn splat64(&mut self, v: i64) -> ClValue {
        if let Some(&s) = self.splats64.get(&v) {
            return s;
        }
        let c = self.b.ins().iconst(types::I64, v);
        let s = self.b.ins().splat(W, c);
        self.splats64.insert(v, s);
        s
    }

    /// Wraps a value (exact in an `i32`) to the low `width` bits of `t`.
    fn wrap(&mut self, v: ClValue, t: Fixed) -> ClValue {
        let w = t.width();
        if w >= 32 {
            return v;
        }
        if t.signed {
            let s = self.b.ins().ishl_imm_u(v, (32 - w) as i64);
            self.b.ins().sshr_imm_u(s, (32 - w) as i64)
        } else {
            let m = self.splat(((1u64 << w) - 1) as i64);
            self.b.ins().band(v, m)
        }
    }

    /// `v << s`, made once per value, shift and block.
    fn shifted_left(&mut self, v: ClValue, s: i64) -> ClValue {
        if s == 0 {
            return v;
        }
        if let Some(&r) = self.raised.get(&(v, s)) {
            return r;
        }
        let r = self.b.ins().ishl_imm_u(v, s);
        self.raised.insert((v, s), r);
        r
    }

    /// Where `c` tests one bit of a value, `(x & 2^b) != 0` (or `== 0`, with `true` for
    /// "inverted"), that value, `b` and whether the test is inverted.
    fn bit_test(&self, c: Value, vals: &[Option<ClValue>]) -> Option<(ClValue, i64, bool)> {
        let insts = &self.program.insts;
        let Op::Cmp(op @ (CmpOp::Ne | CmpOp::Eq), p, q) = insts[c.index()].op else { return None };
        let zero = |v: Value| insts[v.index()].op == Op::Const(0);
        let masked = if zero(q) {
            p
        } else if zero(p) {
            q
        } else {
            return None;
        };
        let Op::Binary(BinaryOp::And, x, y) = insts[masked.index()].op else { return None };
        let power = |v: Value| match insts[v.index()].op {
            Op::Const(k) if k > 0 && k & (k - 1) == 0 && k <= 1 << 31 => Some(k.trailing_zeros() as i64),
            _ => None,
        };
        let (value, bit) = match (power(x), power(y)) {
            (_, Some(b)) => (x, b),
            (Some(b), None) => (y, b),
            (None, None) => return None,
        };
        Some((vals[value.index()]?, bit, op == CmpOp::Eq))
    }

    /// Clamps a canonical value of `from` to [lo, hi] (given as exact integers), skipping
    /// the bounds `from` cannot pass.
    fn clamp(&mut self, v: ClValue, from: Fixed, lo: i128, hi: i128) -> ClValue {
        let known = Range::new(from.min_raw() as i128, from.max_raw() as i128);
        self.clamp_known(v, known, lo, hi)
    }

    /// Clamps a lane value known to lie in `known` (a range of `i32`s, or of `u32`s read as
    /// their bit patterns) to [lo, hi], checking only the bounds it can pass.
    fn clamp_known(&mut self, v: ClValue, known: Range, lo: i128, hi: i128) -> ClValue {
        let (fmin, fmax) = (known.lo, known.hi);
        let unsigned32 = fmax > i32::MAX as i128;
        let mut v = v;
        if lo > fmin {
            let c = self.splat(lo as i64);
            v = if unsigned32 { self.b.ins().umax(v, c) } else { self.b.ins().smax(v, c) };
        }
        if hi < fmax {
            let c = self.splat(hi as i64);
            v = if unsigned32 { self.b.ins().umin(v, c) } else { self.b.ins().smin(v, c) };
        }
        v
    }

    /// `shifted` is `v << k` where `v` (known to lie in `known`) lies in [lo, hi]; outside
    /// it, the result type's minimum or maximum.
    fn saturate_shifted(
        &mut self,
        v: ClValue,
        shifted: ClValue,
        known: Range,
        lo: i128,
        hi: i128,
        r: Fixed,
    ) -> ClValue {
        let (fmin, fmax) = (known.lo, known.hi);
        let unsigned32 = fmax > i32::MAX as i128;
        let mut out = shifted;
        if hi < fmax {
            let h = self.splat(hi as i64);
            let cc = if unsigned32 { IntCC::UnsignedGreaterThan } else { IntCC::SignedGreaterThan };
            let over = self.b.ins().icmp(cc, v, h);
            let max = self.splat(r.max_raw());
            out = self.b.ins().bitselect(over, max, out);
        }
        if lo > fmin {
            let l = self.splat(lo as i64);
            let cc = if unsigned32 { IntCC::UnsignedLessThan } else { IntCC::SignedLessThan };
            let under = self.b.ins().icmp(cc, v, l);
            let min = self.splat(r.min_raw());
            out = self.b.ins().bitselect(under, min, out);
        }
        out
    }

    /// `add`, `sub` and their wrapping forms. A saturating 32-bit signed sum needs an
    /// overflow test and a blend in general (seven instructions); where one operand is
    /// uniform or never changes sign, the other is clamped first to where the exact result
    /// fits, and the plain sum or difference is then exact or the saturated value (three).
    fn add_sub(
        &mut self,
        op: BinaryOp,
        operands: [ClValue; 2],
        t: Fixed,
        ranges: [Range; 2],
        uniform: [bool; 2],
        fits: bool,
    ) -> ClValue {
        let [a, b] = operands;
        let [ra, rb] = ranges;
        let add = matches!(op, BinaryOp::Add | BinaryOp::AddWrap);
        let plain = |l: &mut Self, a: ClValue, b: ClValue| l.sum_or_difference(add, a, b);
        if fits {
            // The exact result is in range: nothing to saturate or wrap.
            return plain(self, a, b);
        }
        if matches!(op, BinaryOp::AddWrap | BinaryOp::SubWrap) {
            let r = plain(self, a, b);
            return self.wrap(r, t);
        }
        if t.signed && t.width() == 32 && !(add && ra.lo >= 0 && rb.lo >= 0) {
            if let Some(r) = self.add_sub_clamped(add, operands, ranges, uniform) {
                return r;
            }
        }
        let r = plain(self, a, b);
        let w = t.width();
        match (t.signed, w) {
            (true, 32) if add && ra.lo >= 0 && rb.lo >= 0 => {
                // Both nonnegative: the sum is exact as a u32, and only the maximum can bind.
                let max = self.splat(i32::MAX as i64);
                self.b.ins().umin(r, max)
            }
            (true, 32) => {
                // Overflow where the operands' signs make it possible and the result's sign
                // is wrong; the saturated value has the first operand's sign.
                let x1 = self.b.ins().bxor(a, r);
                // A doubling overflows exactly where the sign changes.
                let both = if add && a == b {
                    x1
                } else {
                    let x2 = if add { self.b.ins().bxor(b, r) } else { self.b.ins().bxor(a, b) };
                    self.b.ins().band(x1, x2)
                };
                // Overflow is the top bit of `both`, which is what `blendvps` reads.
                let sign = self.b.ins().sshr_imm_u(a, 31);
                let max = self.splat(i32::MAX as i64);
                let sat = self.b.ins().bxor(sign, max);
                self.b.ins().blendv(both, sat, r)
            }
            (true, _) => self.clamp(r, Fixed::DEFAULT, t.min_raw() as i128, t.max_raw() as i128),
            (false, 32) => {
                if add {
                    let carry = self.b.ins().icmp(IntCC::UnsignedLessThan, r, a);
                    self.b.ins().bor(r, carry)
                } else {
                    let borrow = self.b.ins().icmp(IntCC::UnsignedLessThan, a, b);
                    self.b.ins().band_not(r, borrow)
                }
            }
            (false, _) => {
                if add {
                    let m = self.splat(t.max_raw());
                    self.b.ins().umin(r, m)
                } else {
                    let z = self.splat(0);
                    self.b.ins().smax(r, z)
                }
            }
        }
    }

    /// A saturating `i32` sum or difference `a ± b` as a clamp and a plain `iadd` or `isub`,
    /// where the bounds for the clamp are uniform or one instruction away: the operand
    /// clamped is the one the other bounds. With `MIN`/`MAX` the `i32` limits:
    /// - `a + b`, `b` uniform: `a` into [MIN − min(b, 0), MAX − max(b, 0)] (both bounds
    ///   computed before the loop); `b ≥ 0`: `a ≤ MAX − b`; `b ≤ 0`: `a ≥ MIN − b`;
    ///   and the same with the operands' roles exchanged;
    /// - `a − b`, `b` uniform: `a` into [MIN + max(b, 0), MAX + min(b, 0)]; `b ≥ 0`:
    ///   `a ≥ MIN + b`; `b ≤ 0`: `a ≤ MAX + b`;
    /// - `a − b`, `a` uniform: `b` into [max(a, −1) − MAX, min(a, −1) − MIN]; `a ≥ 0`:
    ///   `b ≥ a − MAX`; `a ≤ −1`: `b ≤ a − MIN`.
    ///
    /// None of the bounds overflows, and at a bound the result is exactly the limit it
    /// saturates to, so the clamped operation gives the saturated result everywhere.
    fn add_sub_clamped(
        &mut self,
        add: bool,
        operands: [ClValue; 2],
        ranges: [Range; 2],
        uniform: [bool; 2],
    ) -> Option<ClValue> {
        let (min, max) = (i32::MIN as i64, i32::MAX as i64);
        // Which operand to clamp (0 or 1), and by what the other operand (`o`) allows.
        enum Bound {
            /// Both bounds, from a uniform `o`.
            Uniform,
            /// One bound, `o` never negative or never positive.
            Signed(bool),
        }
        let sign = |r: Range| {
            if r.lo >= 0 {
                Some(true)
            } else if r.hi <= 0 {
                Some(false)
            } else {
                None
            }
        };
        let by = |k: usize| {
            if uniform[k] {
                Some(Bound::Uniform)
            } else {
                sign(ranges[k]).map(Bound::Signed)
            }
        };
        // In a sum either operand may bound the other; in a difference the subtrahend bounds
        // the minuend, or the minuend the subtrahend.
        let (clamped, bound) = match (by(1), by(0)) {
            (Some(b), _) => (0, b),
            (None, Some(b)) => (1, b),
            (None, None) => return None,
        };
        let (x, o) = (operands[clamped], operands[1 - clamped]);
        let case = u8::from(add) * 2 + clamped as u8;
        let cached = matches!(bound, Bound::Uniform).then(|| self.bounds.get(&(o, case)).copied()).flatten();
        let zero = self.splat(0);
        let (lo, hi) = if let Some(bounds) = cached {
            bounds
        } else if add || clamped == 0 {
            // x + o (either order) or x − o: each limit moved against the part of o that
            // pushes the result towards it.
            let apply = |l: &mut Self, limit: ClValue, part: ClValue| l.sum_or_difference(!add, limit, part);
            match bound {
                Bound::Uniform => {
                    let (neg, pos) = (self.b.ins().smin(o, zero), self.b.ins().smax(o, zero));
                    let (mn, mx) = (self.splat(min), self.splat(max));
                    let (towards_min, towards_max) = if add { (neg, pos) } else { (pos, neg) };
                    (Some(apply(self, mn, towards_min)), Some(apply(self, mx, towards_max)))
                }
                // Adding a nonnegative o or subtracting a nonpositive one: only MAX binds.
                Bound::Signed(nonnegative) if nonnegative == add => {
                    let mx = self.splat(max);
                    (None, Some(apply(self, mx, o)))
                }
                Bound::Signed(_) => {
                    let mn = self.splat(min);
                    (Some(apply(self, mn, o)), None)
                }
            }
        } else {
            // o − x.
            let minus_one = self.splat(-1);
            match bound {
                Bound::Uniform => {
                    let (mn, mx) = (self.splat(min), self.splat(max));
                    let up = self.b.ins().smax(o, minus_one);
                    let down = self.b.ins().smin(o, minus_one);
                    (Some(self.b.ins().isub(up, mx)), Some(self.b.ins().isub(down, mn)))
                }
                Bound::Signed(true) => {
                    let mx = self.splat(max);
                    (Some(self.b.ins().isub(o, mx)), None)
                }
                // o ≤ −1: o − x never exceeds MAX (o = 0 would, for x = MIN).
                Bound::Signed(false) if ranges[0].hi <= -1 => {
                    let mn = self.splat(min);
                    (None, Some(self.b.ins().isub(o, mn)))
                }
                Bound::Signed(false) => return None,
            }
        };
        if matches!(bound, Bound::Uniform) {
            self.bounds.insert((o, case), (lo, hi));
        }
        let mut x = x;
        if let Some(lo) = lo {
            x = self.b.ins().smax(x, lo);
        }
        if let Some(hi) = hi {
            x = self.b.ins().smin(x, hi);
        }
        let (a, b) = if clamped == 0 { (x, o) } else { (o, x) };
        Some(self.sum_or_difference(add, a, b))
    }

    /// `a + b` or `a − b`, wrapping.
    fn sum_or_difference(&mut self, add: bool, a: ClValue, b: ClValue) -> ClValue {
        if add {
            self.b.ins().iadd(a, b)
        } else {
            self.b.ins().isub(a, b)
        }
    }

    /// A 64-bit lane vector from two lanes of `v`: signed or zero extension by `t`.
    fn widen(&mut self, v: ClValue, t: Fixed, high: bool) -> ClValue {
        match (t.signed, high) {
            (true, false) => self.b.ins().swiden_low(v),
            (true, true) => self.b.ins().swiden_high(v),
            (false, false) => self.b.ins().uwiden_low(v),
            (false, true) => self.b.ins().uwiden_high(v),
        }
    }

    /// The exact 64-bit products of the low and the high pairs of lanes of `x` and `y`.
    fn products64(&mut self, x: ClValue, y: ClValue, ta: Fixed, tb: Fixed) -> [ClValue; 2] {
        [false, true].map(|high| {
            let (x, y) = (self.widen(x, ta, high), self.widen(y, tb, high));
            self.b.ins().imul(x, y)
        })
    }

    /// Joins the low halves of the 64-bit lanes of `lo` and `hi` into one `i32x4`.
    fn narrow(&mut self, lo: ClValue, hi: ClValue) -> ClValue {
        self.join(lo, hi, 0)
    }

    /// Joins the 32-bit halves at byte `at` (0: low, 4: high) of the 64-bit lanes of `lo`
    /// and `hi` into one `i32x4` (one `shufps`).
    fn join(&mut self, lo: ClValue, hi: ClValue, at: u8) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let a = self.b.ins().bitcast(types::I8X16, flags, lo);
        let c = self.b.ins().bitcast(types::I8X16, flags, hi);
        let mut mask = Vec::with_capacity(16);
        for base in [0u8, 8, 16, 24] {
            mask.extend(base + at..base + at + 4);
        }
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let s = self.b.ins().shuffle(a, c, imm);
        self.b.ins().bitcast(V, flags, s)
    }

    /// A product, rounded down to the result's fraction bits (`k` of them dropped, or `-k`
    /// added), saturated or wrapped. The operands' ranges choose the machine arithmetic:
    /// a product that fits 32 bits is one `pmulld`; otherwise each pair of lanes is
    /// multiplied exactly in 64 bits (`pmuldq`), and only the bounds the product can pass
    /// are checked.
    fn mul(
        &mut self,
        v: Value,
        a: Value,
        b: Value,
        x: ClValue,
        y: ClValue,
        vals: &[Option<ClValue>],
    ) -> ClValue {
        let Op::Binary(op, ..) = self.program.insts[v.index()].op else { unreachable!("a product") };
        let (ta, tb, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(b)), fixed(self.program.ty(v)));
        let mut k = ta.frac_bits as i64 + tb.frac_bits as i64 - tr.frac_bits as i64;
        let (mut ra, mut rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let fits = ranges::fits(
            self.program,
            &self.facts.ranges,
            &self.program.insts[v.index()].op,
            Type::Fixed(tr),
        );
        let wrap = op == BinaryOp::MulWrap;
        // A factor that is a constant power of two, 2^m: the product, rounded, is the other
        // factor shifted by m − k (a scale by 2 or 4, a halving).
        let power = |v: Value| match self.program.insts[v.index()].op {
            Op::Const(c) if c > 0 && c & (c - 1) == 0 => Some(c.trailing_zeros() as i64),
            _ => None,
        };
        let scaled = power(b).map(|m| (m, x, ta, ra)).or_else(|| power(a).map(|m| (m, y, tb, rb)));
        if let Some((m, other, t, r)) = scaled {
            let s = m - k;
            if (0..32).contains(&s) {
                let shifted = self.b.ins().ishl_imm_u(other, s);
                return if fits {
                    shifted
                } else if wrap {
                    self.wrap(shifted, tr)
                } else {
                    // Values past [lo, hi] overflow the shift: they saturate.
                    let lo = -((-(tr.min_raw() as i128)) >> s);
                    let hi = (tr.max_raw() as i128) >> s;
                    self.saturate_shifted(other, shifted, r, lo, hi, tr)
                };
            }
            if (1..32).contains(&-s) {
                let q = if t.signed {
                    self.b.ins().sshr_imm_u(other, -s)
                } else {
                    self.b.ins().ushr_imm_u(other, -s)
                };
                return self.finish_product(q, r.shifted_right(-s as u32), tr, fits, wrap);
            }
        }
        let (mut x, mut y) = (x, y);
        // An operand that is a multiple of 2^n (a floor, a shifted value) is divided by it
        // first, exactly, and the product needs n fewer bits: `floor(x) * d` becomes one
        // 32-bit multiply.
        let (mut shift_a, mut shift_b) = (0i64, 0i64);
        if k > 0 {
            for (operand, v, t, r, z, shift) in [
                (a, &mut x, ta, &mut ra, self.facts.low_zeros[a], &mut shift_a),
                (b, &mut y, tb, &mut rb, self.facts.low_zeros[b], &mut shift_b),
            ] {
                let n = (z as i64).min(k).min(31);
                *shift = n;
                if n > 0 {
                    *v = match self.scaled_up(operand, vals) {
                        // A conversion that only appended the n zero bits: its operand.
                        Some((src, d)) if d == n => src,
                        _ if t.signed => self.b.ins().sshr_imm_u(*v, n),
                        _ => self.b.ins().ushr_imm_u(*v, n),
                    };
                    *r = r.shifted_right(n as u32);
                    k -= n;
                }
            }
            // A square's factor divided once.
            if a == b && shift_a == shift_b {
                y = x;
            }
        }
        // A square stays a square only if both factors were divided alike.
        let product = ranges::product(ra, rb, a == b && shift_a == shift_b);
        let (tmin, tmax) = (tr.min_raw() as i128, tr.max_raw() as i128);

        // The low 32 bits of the product are the product modulo 2^32, whatever the operands.
        if k == 0 && (wrap || fits) {
            let p = self.b.ins().imul(x, y);
            return if fits { p } else { self.wrap(p, tr) };
        }
        if (0..=31).contains(&k) {
            let signed = product.within(Range::new(i32::MIN as i128, i32::MAX as i128));
            let unsigned = k > 0 && product.within(Range::new(0, u32::MAX as i128));
            if signed || unsigned {
                let p = self.b.ins().imul(x, y);
                let q = if signed { self.b.ins().sshr_imm_u(p, k) } else { self.b.ins().ushr_imm_u(p, k) };
                return self.finish_product(q, product.shifted_right(k as u32), tr, fits, wrap);
            }
        }

        // A weight in [0, 1] (x ≤ 2^k) times any 32-bit y: with y = yh·2^k + yl,
        // floor(x·y / 2^k) = x·yh + floor(x·yl / 2^k), both products exact in 32 bits
        // (|x·yh| ≤ 2^31, 0 ≤ x·yl < 2^32), and so is the sum, which lies between 0 and y.
        // Where y is uniform its halves are computed before the loop.
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        if (1..=16).contains(&k) {
            let weight = |r: Range| r.within(Range::new(0, 1i128 << k));
            let split = if weight(ra) && rb.within(i32s) {
                Some((x, y))
            } else if weight(rb) && ra.within(i32s) {
                Some((y, x))
            } else {
                None
            };
            if let Some((w, other)) = split {
                let yh = self.b.ins().sshr_imm_u(other, k);
                let mask = self.splat((1i64 << k) - 1);
                let yl = self.b.ins().band(other, mask);
                let hi = self.b.ins().imul(w, yh);
                let lo = self.b.ins().imul(w, yl);
                let lo = self.b.ins().ushr_imm_u(lo, k);
                let q = self.b.ins().iadd(hi, lo);
                return self.finish_product(q, product.shifted_right(k as u32), tr, fits, wrap);
            }
        }

        // Only the low 32 bits of floor(p / 2^k) wanted, and a factor with 32 − k bits to
        // spare: shifted left by 32 − k, the product's high halves are the result, picked
        // by one `shufps` instead of two 64-bit shifts and a `shufps`. A factor used in
        // several such products (a sine's x², in each step of its polynomial) is shifted
        // once.
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        if (wrap || fits) && (1..=32).contains(&k) {
            // The raised factor fits an i32 and the other 32 bits, so |p| < 2^63 still.
            let s = 32 - k;
            let room = |r: Range| Range::new(r.lo << s, r.hi << s).within(i32s);
            let raise = if room(ra) && ta.signed {
                Some((true, x))
            } else if room(rb) && tb.signed {
                Some((false, y))
            } else {
                None
            };
            if let Some((first, f)) = raise {
                let raised = self.shifted_left(f, s);
                let (x, y) = if first { (raised, y) } else { (x, raised) };
                let ps = self.products64(x, y, ta, tb);
                let r = self.join(ps[0], ps[1], 4);
                return if fits { r } else { self.wrap(r, tr) };
            }
        }

        // Each pair of lanes multiplied exactly in 64 bits: at most one operand is a 32-bit
        // unsigned value, so |p| < 2^63.
        if !wrap && !fits && (1..=31).contains(&k) {
            let factors = [(a, x, ta, ra, shift_a), (b, y, tb, rb, shift_b)];
            if let Some(r) = self.by_uniform(factors, k, tr, product, vals) {
                return r;
            }
        }
        let ps = self.products64(x, y, ta, tb);
        if (1..=31).contains(&k) && !wrap && !fits && tr.signed && tr.width() == 32 {
            // Saturated to the i32 range on all four lanes at once: floor(p / 2^k) fits
            // exactly when p >> (31 + k), that is h >> (k − 1) for the products' high
            // halves h, is 0 or −1; past it the result has the product's sign. Two 32-bit
            // compares and one blend, instead of two 64-bit compares and blends per bound.
            let qs: Vec<ClValue> = ps.iter().map(|&p| self.b.ins().ushr_imm_u(p, k)).collect();
            let q = self.narrow(qs[0], qs[1]);
            let h = self.join(ps[0], ps[1], 4);
            let bound = 1i64 << (k - 1);
            return if product.lo >= 0 {
                // h ≥ 0: h >> (k − 1) is 0 below 2^(k−1).
                let c = self.splat(bound - 1);
                let over = self.b.ins().icmp(IntCC::SignedGreaterThan, h, c);
                let max = self.splat(i32::MAX as i64);
                self.b.ins().bitselect(over, max, q)
            } else if product.hi <= 0 {
                // h ≤ 0: h >> (k − 1) is −1 (or 0, for p = 0) from −2^(k−1) on.
                let c = self.splat(-bound);
                let under = self.b.ins().icmp(IntCC::SignedLessThan, h, c);
                let min = self.splat(i32::MIN as i64);
                self.b.ins().bitselect(under, min, q)
            } else {
                let t = self.b.ins().sshr_imm_u(h, k - 1);
                let sign = self.b.ins().sshr_imm_u(h, 31);
                let ok = self.b.ins().icmp(IntCC::Equal, t, sign);
                let max = self.splat(i32::MAX as i64);
                let sat = self.b.ins().bxor(sign, max);
                self.b.ins().bitselect(ok, q, sat)
            };
        }
        let halves: Vec<ClValue> = ps
            .into_iter()
            .map(|p| {
                if k >= 0 {
                    // Bits k.. of the product: a logical shift gives the low 32 of them
                    // exactly, and the bounds are compared on the product itself.
                    let q = if k <= 32 {
                        self.b.ins().ushr_imm_u(p, k)
                    } else {
                        self.b.ins().sshr_imm_u(p, k.min(63))
                    };
                    if wrap || fits {
                        return q;
                    }
                    // floor(p / 2^k) > max exactly when p > max·2^k + 2^k − 1.
                    let above = (tmax << k) + (1i128 << k) - 1;
                    let below = (tmin << k) - 1;
                    self.saturate64(p, q, product, below, above, tmin, tmax)
                } else {
                    let s = -k;
                    let shifted = self.b.ins().ishl_imm_u(p, s);
                    if wrap || fits {
                        return shifted;
                    }
                    // Products past [lo, hi] overflow the shift: they saturate.
                    let lo = -((-tmin) >> s);
                    let hi = tmax >> s;
                    self.saturate64(p, shifted, product, lo - 1, hi, tmin, tmax)
                }
            })
            .collect();
        let r = self.narrow(halves[0], halves[1]);
        if wrap && !fits {
            self.wrap(r, tr)
        } else {
            r
        }
    }

    /// A saturating product `floor(x·c / 2^k)`, `1 ≤ k ≤ 31`, of a varying `x` by a uniform
    /// `c`: the low 32 bits of the exact product, and the saturation decided on `x` itself
    /// by two thresholds that depend on `c` alone (computed once per call), one compare and
    /// one blend each, instead of the product's high halves gathered, shifted and compared
    /// (six instructions, one of them a shuffle). Each factor is given as (value, lowered
    /// factor, type, range, how far it was shifted right); `product` is their product's
    /// range. With the result's bounds `[min, max]`, `P = (max + 1)·2^k`, `N = −min·2^k`
    /// and `a = |c|`: for `c > 0` the result is `max` exactly where `x > ⌊(P − 1)/a⌋` and
    /// `min` where `x < −⌊N/a⌋`; for `c < 0`, `min` where `x > ⌊N/a⌋` and `max` where
    /// `x < −⌊(P − 1)/a⌋`; for `c = 0` it never saturates.
    fn by_uniform(
        &mut self,
        factors: [(Value, ClValue, Fixed, Range, i64); 2],
        k: i64,
        tr: Fixed,
        product: Range,
        vals: &[Option<ClValue>],
    ) -> Option<ClValue> {
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        let (tmin, tmax) = (tr.min_raw() as i128, tr.max_raw() as i128);
        if !Range::new(tmin, tmax).within(i32s) {
            return None;
        }
        let uniform = |v: Value| !self.facts.varying[v];
        let (c, x) = match (uniform(factors[0].0), uniform(factors[1].0)) {
            (true, false) => (factors[0], factors[1]),
            (false, true) => (factors[1], factors[0]),
            _ => return None,
        };
        let (cv, _, ct, rc, shift) = c;
        let (_, xl, _, rx, _) = x;
        if !rx.within(i32s) {
            return None;
        }
        let (p1, n) = (((tmax + 1) << k) - 1, (-tmin) << k);
        // Which checks the ranges leave: `x > above` needs a positive x, `x < below` a
        // negative one; where c's sign is known, each is one bound of the product.
        let (mut check_above, mut check_below) = (rx.hi > 0, rx.lo < 0);
        let (high, low) = (product.hi > p1, product.lo < -n);
        if rc.lo >= 0 {
            check_above &= high;
            check_below &= low;
        } else if rc.hi <= 0 {
            check_above &= low;
            check_below &= high;
        }
        let key = (cv, shift, k, tmin as i64, tmax as i64);
        let t = match self.thresholds.get(&key) {
            Some(&t) => t,
            None => {
                let t = match self.program.insts[cv.index()].op {
                    Op::Const(raw) => self.thresholds_of_constant((raw as i128) >> shift, p1, n, tmin, tmax),
                    _ => {
                        let orig = vals[cv.index()].expect("a uniform is lowered before the loop");
                        self.thresholds_at_entry(orig, ct.signed, shift, p1, n, tmin, tmax)
                    }
                };
                self.thresholds.insert(key, t);
                t
            }
        };
        let ps = self.products64(factors[0].1, factors[1].1, factors[0].2, factors[1].2);
        let qs: Vec<ClValue> = ps.iter().map(|&p| self.b.ins().ushr_imm_u(p, k)).collect();
        let mut out = self.narrow(qs[0], qs[1]);
        if let (true, Some((limit, value))) = (check_above, t.above) {
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, xl, limit);
            out = self.b.ins().bitselect(over, value, out);
        }
        if let (true, Some((limit, value))) = (check_below, t.below) {
            let under = self.b.ins().icmp(IntCC::SignedLessThan, xl, limit);
            out = self.b.ins().bitselect(under, value, out);
        }
        Some(out)
    }

    /// [`Thresholds`] for a constant factor `c` (shifted as the product uses it).
    fn thresholds_of_constant(&mut self, c: i128, p1: i128, n: i128, tmin: i128, tmax: i128) -> Thresholds {
        let (lo, hi) = (i32::MIN as i128, i32::MAX as i128);
        let a = c.abs();
        let pair = |l: &mut Self, limit: i128, value: i128| {
            (limit.clamp(lo, hi) == limit).then(|| (l.splat(limit as i64), l.splat(value as i64)))
        };
        match c.signum() {
            1 => {
                let above = pair(self, p1 / a, tmax);
                let below = pair(self, -(n / a), tmin);
                Thresholds { above, below }
            }
            -1 => {
                let above = pair(self, n / a, tmin);
                let below = pair(self, -(p1 / a), tmax);
                Thresholds { above, below }
            }
            _ => Thresholds { above: None, below: None },
        }
    }

    /// [`Thresholds`] for a uniform factor computed at run time: scalar code on its first
    /// lane, inserted at the end of the entry block (it divides, which the hoisting pass
    /// leaves in place), once per call.
    #[allow(clippy::too_many_arguments)]
    fn thresholds_at_entry(
        &mut self,
        c: ClValue,
        signed: bool,
        shift: i64,
        p1: i128,
        n: i128,
        tmin: i128,
        tmax: i128,
    ) -> Thresholds {
        let jump = self.entry_jump.expect("products by uniforms are lowered in the loop");
        let mut cur = FuncCursor::new(self.b.func).at_inst(jump);
        let i64t = types::I64;
        let lane = cur.ins().extractlane(c, 0);
        let c = if signed { cur.ins().sextend(i64t, lane) } else { cur.ins().uextend(i64t, lane) };
        let c = match (shift, signed) {
            (0, _) => c,
            (s, true) => cur.ins().sshr_imm_u(c, s),
            (s, false) => cur.ins().ushr_imm_u(c, s),
        };
        let minus = cur.ins().ineg(c);
        let a = cur.ins().smax(c, minus);
        let one = cur.ins().iconst(i64t, 1);
        // A zero factor never saturates; 1 in its place keeps the divisions defined.
        let a = cur.ins().umax(a, one);
        let quotient = |cur: &mut FuncCursor, dividend: i128| {
            let d = cur.ins().iconst(i64t, dividend as i64);
            cur.ins().udiv(d, a)
        };
        let (qp, qn) = (quotient(&mut cur, p1), quotient(&mut cur, n));
        let zero = cur.ins().iconst(i64t, 0);
        let positive = cur.ins().icmp(IntCC::SignedGreaterThan, c, zero);
        let negative = cur.ins().icmp(IntCC::SignedLessThan, c, zero);
        let (lo, hi) = (cur.ins().iconst(i64t, i32::MIN as i64), cur.ins().iconst(i64t, i32::MAX as i64));
        // Past the i32 range a threshold is never crossed: at MAX (x > MAX) or MIN (x < MIN).
        let above = {
            let t = cur.ins().select(negative, qn, hi);
            let t = cur.ins().select(positive, qp, t);
            cur.ins().smin(t, hi)
        };
        let below = {
            let (nqn, nqp) = (cur.ins().ineg(qn), cur.ins().ineg(qp));
            let t = cur.ins().select(negative, nqp, lo);
            let t = cur.ins().select(positive, nqn, t);
            cur.ins().smax(t, lo)
        };
        let (vmin, vmax) = (cur.ins().iconst(i64t, tmin as i64), cur.ins().iconst(i64t, tmax as i64));
        let above_value = cur.ins().select(positive, vmax, vmin);
        let below_value = cur.ins().select(positive, vmin, vmax);
        let splat = |cur: &mut FuncCursor, v: ClValue| {
            let v = cur.ins().ireduce(types::I32, v);
            cur.ins().splat(V, v)
        };
        let above = Some((splat(&mut cur, above), splat(&mut cur, above_value)));
        let below = Some((splat(&mut cur, below), splat(&mut cur, below_value)));
        Thresholds { above, below }
    }

    /// Where `v` is a conversion that appends `d` zero bits to a value without saturating
    /// (`s15.16` to `s1.30`), that value, lowered, and `d`: `v` shifted right by `d`.
    fn scaled_up(&self, v: Value, vals: &[Option<ClValue>]) -> Option<(ClValue, i64)> {
        let op = &self.program.insts[v.index()].op;
        let Op::Convert(src) = *op else { return None };
        let (Type::Fixed(f), Type::Fixed(r)) = (self.program.ty(src), self.program.ty(v)) else {
            return None;
        };
        let d = r.frac_bits as i64 - f.frac_bits as i64;
        let fits = ranges::fits(self.program, &self.facts.ranges, op, Type::Fixed(r));
        (d > 0 && fits).then_some(())?;
        vals[src.index()].map(|s| (s, d))
    }

    /// A rounded product `q`, exact in 32 bits and known to lie in `known`, into `tr`: as is
    /// where it fits, else wrapped or saturated.
    fn finish_product(&mut self, q: ClValue, known: Range, tr: Fixed, fits: bool, wrap: bool) -> ClValue {
        if fits {
            q
        } else if wrap {
            self.wrap(q, tr)
        } else {
            self.clamp_known(q, known, tr.min_raw() as i128, tr.max_raw() as i128)
        }
    }

    /// `q` where `below < p <= above`, else `max` (above) or `min` (at or below): 64-bit
    /// lanes, only the bounds the product's range can pass checked.
    #[allow(clippy::too_many_arguments)]
    fn saturate64(
        &mut self,
        p: ClValue,
        q: ClValue,
        product: Range,
        below: i128,
        above: i128,
        min: i128,
        max: i128,
    ) -> ClValue {
        let mut out = q;
        if product.hi > above {
            let h = self.splat64(above as i64);
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, p, h);
            let m = self.splat64(max as i64);
            out = self.b.ins().bitselect(over, m, out);
        }
        if product.lo <= below {
            let l = self.splat64(below as i64 + 1);
            let under = self.b.ins().icmp(IntCC::SignedLessThan, p, l);
            let m = self.splat64(min as i64);
            out = self.b.ins().bitselect(under, m, out);
        }
        out
    }

    /// `div`: floor((a << e) / b), saturated, with the definition's results for a zero
    /// divisor. Only the division itself runs lane by lane (`idiv`); the rounding, the
    /// saturation and the zero divisor are vector code. Rounding down is a truncating
    /// division of an adjusted dividend: where the signs differ, floor(n / d) is
    /// trunc((n + sgn(d) − d) / d).
    fn div_inline(&mut self, v: Value, a: Value, b: Value, x: ClValue, y: ClValue, e: i64) -> ClValue {
        let (ta, tb, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(b)), fixed(self.program.ty(v)));
        let (ra, rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let maybe_zero = rb.contains(0);
        let (zero, one) = (self.splat64(0), self.splat64(1));
        let halves: Vec<ClValue> = [false, true]
            .iter()
            .map(|&high| {
                let n = self.widen(x, ta, high);
                let n = if e > 0 { self.b.ins().ishl_imm_u(n, e) } else { n };
                // A zero divisor divides by 1 instead: where the range allows zero, its
                // result is the definition's (`by_zero`, below); where it does not, a lane
                // whose value a jump left unspecified (`skips::Known::Any`) may still hold
                // zero, and `idiv` must not trap on it.
                let d = self.widen(y, tb, high);
                let dz = self.b.ins().icmp(IntCC::Equal, d, zero);
                let d = self.b.ins().bitselect(dz, one, d);
                let negative = self.b.ins().icmp(IntCC::SignedLessThan, d, zero);
                let sign = self.b.ins().bor(negative, one);
                let adjust = self.b.ins().isub(sign, d);
                let signs = self.b.ins().bxor(n, d);
                let differ = self.b.ins().icmp(IntCC::SignedLessThan, signs, zero);
                let adjust = self.b.ins().band(differ, adjust);
                let n = self.b.ins().iadd(n, adjust);
                let mut q = zero;
                for lane in 0..2u8 {
                    let nl = self.b.ins().extractlane(n, lane);
                    let dl = self.b.ins().extractlane(d, lane);
                    let ql = self.b.ins().sdiv(nl, dl);
                    q = self.b.ins().insertlane(q, ql, lane);
                }
                let (min, max) = (tr.min_raw() as i128, tr.max_raw() as i128);
                let whole = Range::new(i64::MIN as i128 + 1, i64::MAX as i128);
                self.saturate64(q, q, whole, min - 1, max, min, max)
            })
            .collect();
        let q = self.narrow(halves[0], halves[1]);
        if maybe_zero {
            self.by_zero(q, x, y, ta, ra, tr)
        } else {
            q
        }
    }

    /// The four lanes of `v` (each within `i32`) as two `f64x2` halves: exact.
    fn lanes_as_f64(&mut self, v: ClValue) -> [ClValue; 2] {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let low = self.b.ins().swiden_low(v);
        let low = self.b.ins().fcvt_from_sint(types::F64X2, low);
        let bytes = self.b.ins().bitcast(types::I8X16, flags, v);
        let mask: Vec<u8> = (8..16).chain(8..16).collect();
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let s = self.b.ins().shuffle(bytes, bytes, imm);
        let s = self.b.ins().bitcast(V, flags, s);
        let high = self.b.ins().swiden_low(s);
        let high = self.b.ins().fcvt_from_sint(types::F64X2, high);
        [low, high]
    }

    /// Two `f64x2` halves of integral values within `i32` as one `i32x4` (lanes of a NaN
    /// half are the caller's to replace).
    fn f64_as_lanes(&mut self, halves: [ClValue; 2]) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let zero_bytes = self.b.func.dfg.constants.insert(ConstantData::from(vec![0u8; 16]));
        let [lo, hi] = halves.map(|h| {
            let t = self.b.ins().x86_cvtt2dq(types::I64X2, h);
            let z = self.b.ins().vconst(types::I64X2, zero_bytes);
            let n = self.b.ins().snarrow(t, z);
            self.b.ins().bitcast(types::I8X16, flags, n)
        });
        // Lanes 0–1 of each half: punpcklqdq.
        let mask: Vec<u8> = (0..8).chain(16..24).collect();
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let q = self.b.ins().shuffle(lo, hi, imm);
        self.b.ins().bitcast(V, flags, q)
    }

    /// A splatted `f64` constant, built once, as [`Lowering::splat`] builds an `i32` one.
    fn f64_splat(&mut self, c: f64) -> ClValue {
        if let Some(&s) = self.splats_f64.get(&c.to_bits()) {
            return s;
        }
        let k = self.b.ins().f64const(c);
        let s = self.b.ins().splat(types::F64X2, k);
        self.splats_f64.insert(c.to_bits(), s);
        s
    }

    /// The larger of `q` and `bound` (not NaN) in each lane: one `maxpd`.
    fn max_f64(&mut self, q: ClValue, bound: ClValue) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let under = self.b.ins().fcmp(FloatCC::LessThan, q, bound);
        let under = self.b.ins().bitcast(types::F64X2, flags, under);
        self.b.ins().bitselect(under, bound, q)
    }

    /// `q` where `q <= max` (and `q >= min`, where given), else the bound: lanes of `f64`.
    /// Each bound is one `minpd` or `maxpd` (the pattern Cranelift matches: `x < y ? x : y`
    /// with the comparison's operands in that order); a NaN lane (a zero divisor's, which
    /// the caller replaces) stays NaN.
    fn clamp_f64(&mut self, q: ClValue, min: Option<f64>, max: f64) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let max = self.f64_splat(max);
        let over = self.b.ins().fcmp(FloatCC::LessThan, max, q);
        let over = self.b.ins().bitcast(types::F64X2, flags, over);
        let mut q = self.b.ins().bitselect(over, max, q);
        if let Some(min) = min {
            let min = self.f64_splat(min);
            q = self.max_f64(q, min);
        }
        q
    }

    /// `div` in vector `f64` arithmetic, exact where the scaled dividend `n = a·2^e` and the
    /// divisor are integers below 2^53 in magnitude (the caller checks the ranges): both
    /// convert exactly, and the correctly rounded quotient never crosses an integer, so
    /// its floor is floor(n / d). (Were fl(n/d) to round up to the next integer m + 1, the
    /// gap 1 − frac(n/d) ≥ 1/|d| would be at most half an ulp, |n/d|·2^−53, so |n| ≥ 2^53;
    /// likewise downwards.) Round-to-nearest is the mode Rust code runs in.
    /// An `f64` division's divisor `b` (lowered `y`) as two `f64x2` halves. A divisor that
    /// may be zero but never negative is raised to at least 2^−64: a zero one then gives
    /// n·2^64, past either bound for any nonzero n, and 0 for n = 0, which is the
    /// definition's result for it once saturated; other divisors are integers, unchanged
    /// (one `maxpd`).
    fn divisor_f64(&mut self, b: Value, y: ClValue) -> [ClValue; 2] {
        let rb = self.facts.ranges[b];
        let d = self.lanes_as_f64(y);
        if rb.contains(0) && rb.lo >= 0 {
            let t = self.f64_splat(f64::powi(2.0, -64));
            [self.max_f64(d[0], t), self.max_f64(d[1], t)]
        } else {
            d
        }
    }

    fn div_f64(&mut self, v: Value, a: Value, b: Value, x: ClValue, y: ClValue, e: i64) -> ClValue {
        let (ta, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(v)));
        let (ra, rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let scale = self.f64_splat((1u64 << e) as f64);
        let n = self.lanes_as_f64(x);
        let d = match self.prepared_divisor.take() {
            Some(d) => d,
            None => self.divisor_f64(b, y),
        };
        let tiny = rb.contains(0) && rb.lo >= 0;
        let clamp = self.clamped_divs.get(&v).copied();
        let halves = [0, 1].map(|h| {
            let n = if e > 0 { self.b.ins().fmul(n[h], scale) } else { n[h] };
            let q = self.b.ins().fdiv(n, d[h]);
            match clamp {
                // Clamped first and then rounded, the same integer (the bounds are
                // integers and the floor is monotonic); from 0 up, the conversion's
                // truncation is the floor.
                Some(c) => {
                    let q = self.clamp_f64(q, Some(c.lo as f64), c.hi as f64);
                    if c.lo >= 0 {
                        q
                    } else {
                        self.b.ins().floor(q)
                    }
                }
                None => {
                    let q = self.b.ins().floor(q);
                    // Saturate (a zero divisor's infinities and NaNs are replaced below).
                    self.clamp_f64(q, Some(tr.min_raw() as f64), tr.max_raw() as f64)
                }
            }
        });
        let q = self.f64_as_lanes(halves);
        if rb.contains(0) && !tiny {
            self.by_zero(q, x, y, ta, ra, tr)
        } else {
            q
        }
    }

    /// `sqrt` in vector `f64` arithmetic, exact where the scaled radicand `n = a·2^e` is
    /// below 2^52 (the caller checks): `n` converts exactly, and the correctly rounded
    /// root of an integer below 2^52 never rounds up to the next integer m (the gap
    /// m − √(m² − 1) > 1/(2m) > 2^−27 exceeds half an ulp of m < 2^26), nor down past one
    /// (m² is exact), so its floor is isqrt(n).
    fn sqrt_f64(&mut self, x: ClValue, tr: Fixed, e: i64) -> ClValue {
        let z = self.splat(0);
        let x = self.b.ins().smax(x, z);
        let scale = self.f64_splat((1u64 << e) as f64);
        let n = self.lanes_as_f64(x);
        let halves = [0, 1].map(|h| {
            let n = if e > 0 { self.b.ins().fmul(n[h], scale) } else { n[h] };
            let r = self.b.ins().sqrt(n);
            // Never negative, so the conversion's truncation is the floor (and the bound
            // is an integer, so clamping first gives the same one).
            self.clamp_f64(r, None, tr.max_raw() as f64)
        });
        self.f64_as_lanes(halves)
    }

    /// `q` where the divisor `y` is nonzero; where it is zero, the definition's result for
    /// `x / 0`: the maximum for x > 0, the minimum for x < 0, 0 for 0.
    fn by_zero(&mut self, q: ClValue, x: ClValue, y: ClValue, ta: Fixed, ra: Range, tr: Fixed) -> ClValue {
        let z = self.splat(0);
        let dz = self.b.ins().icmp(IntCC::Equal, y, z);
        let max = self.splat(tr.max_raw());
        let by_zero = if ta.signed && ra.lo < 0 {
            let neg = self.b.ins().icmp(IntCC::SignedLessThan, x, z);
            let min = self.splat(tr.min_raw());
            self.b.ins().bitselect(neg, min, z)
        } else {
            z
        };
        let pos = if ta.signed {
            self.b.ins().icmp(IntCC::SignedGreaterThan, x, z)
        } else {
            self.b.ins().icmp(IntCC::NotEqual, x, z)
        };
        let by_zero = self.b.ins().bitselect(pos, max, by_zero);
        self.b.ins().bitselect(dz, by_zero, q)
    }

    /// `sqrt` lane by lane in scalar code: isqrt(a << e), saturated; 0 where a ≤ 0. The root
    /// of an integer below 2^52 is taken in f64 (correctly rounded, so within one of the
    /// integer root) and then made exact by integer comparison: the bits are the
    /// definition's, and no call spills the vector registers.
    fn sqrt_inline(&mut self, x: ClValue, ta: Fixed, tr: Fixed, e: i64) -> ClValue {
        let mut out = self.splat(0);
        for lane in 0..4u8 {
            let l = self.b.ins().extractlane(x, lane);
            let a = if ta.signed {
                self.b.ins().sextend(types::I64, l)
            } else {
                self.b.ins().uextend(types::I64, l)
            };
            let zero = self.b.ins().iconst(types::I64, 0);
            let positive = self.b.ins().icmp(IntCC::SignedGreaterThan, a, zero);
            let a = self.b.ins().select(positive, a, zero);
            let n = self.b.ins().ishl_imm_u(a, e);
            let nf = self.b.ins().fcvt_from_sint(types::F64, n);
            let rf = self.b.ins().sqrt(nf);
            let r = self.b.ins().fcvt_to_sint_sat(types::I64, rf);
            // r is within one of isqrt(n): step down if r² > n, up if (r + 1)² ≤ n.
            let rr = self.b.ins().imul(r, r);
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, rr, n);
            let down = self.b.ins().uextend(types::I64, over);
            let r = self.b.ins().isub(r, down);
            let r1 = self.b.ins().iadd_imm_u(r, 1);
            let rr1 = self.b.ins().imul(r1, r1);
            let under = self.b.ins().icmp(IntCC::SignedLessThanOrEqual, rr1, n);
            let r = self.b.ins().select(under, r1, r);
            let max = self.b.ins().iconst(types::I64, tr.max_raw());
            let r = self.b.ins().smin(r, max);
            let r = self.b.ins().ireduce(types::I32, r);
            out = self.b.ins().insertlane(out, r, lane);
        }
        out
    }

    /// Calls a helper lane by lane: `f(a, b, ta, tb, tr, op)` or `f(a, ta, tr, op)`.
    fn per_lane(&mut self, f: FuncRef, args: &[(ClValue, Type)], tr: Type, op: i64) -> ClValue {
        let mut out = self.splat(0);
        for lane in 0..4u8 {
            let mut call_args = Vec::new();
            for &(v, t) in args {
                let x = self.b.ins().extractlane(v, lane);
                let wide = match t {
                    Type::Fixed(f) if !f.signed => self.b.ins().uextend(types::I64, x),
                    _ => self.b.ins().sextend(types::I64, x),
                };
                call_args.push(wide);
            }
            for &(_, t) in args {
                call_args.push(self.b.ins().iconst(types::I64, pack(t)));
            }
            call_args.push(self.b.ins().iconst(types::I64, pack(tr)));
            call_args.push(self.b.ins().iconst(types::I64, op));
            let call = self.b.ins().call(f, &call_args);
            let r = self.b.inst_results(call)[0];
            let r = self.b.ins().ireduce(types::I32, r);
            out = self.b.ins().insertlane(out, r, lane);
        }
        out
    }

    /// A conversion of `a` (in range `ra`); `fits` where no value can saturate.
    fn convert(&mut self, a: ClValue, ta: Type, tr: Type, ra: Range, fits: bool) -> ClValue {
        match (ta, tr) {
            (_, Type::Bool) => {
                let z = self.splat(0);
                self.b.ins().icmp(IntCC::NotEqual, a, z)
            }
            (Type::Bool, Type::Fixed(r)) => {
                let one = self.splat(r.one_raw());
                self.b.ins().band(a, one)
            }
            (Type::Fixed(f), Type::Fixed(r)) => {
                let k = r.frac_bits as i64 - f.frac_bits as i64;
                if k >= 0 {
                    // Values past [lo, hi] overflow the shift: they saturate to the ends.
                    let lo = -((-(r.min_raw() as i128)) >> k);
                    let hi = (r.max_raw() as i128) >> k;
                    if k == 0 {
                        return if fits { a } else { self.clamp_known(a, ra, lo, hi) };
                    }
                    let shifted = if k >= 32 { self.splat(0) } else { self.b.ins().ishl_imm_u(a, k) };
                    if fits {
                        return shifted;
                    }
                    self.saturate_shifted(a, shifted, ra, lo, hi, r)
                } else {
                    let s = -k;
                    let shifted = if s >= 32 {
                        if f.signed {
                            self.b.ins().sshr_imm_u(a, 31)
                        } else {
                            self.splat(0)
                        }
                    } else if f.signed {
                        self.b.ins().sshr_imm_u(a, s)
                    } else {
                        self.b.ins().ushr_imm_u(a, s)
                    };
                    if fits {
                        return shifted;
                    }
                    // The shifted value fits a signed i32 whatever `f` was.
                    let lo = (r.min_raw() as i128).max(i32::MIN as i128);
                    let hi = (r.max_raw() as i128).min(i32::MAX as i128);
                    self.clamp_known(shifted, ra.shifted_right(s as u32), lo, hi)
                }
            }
        }
    }

    fn inst(
        &mut self,
        v: Value,
        vals: &[Option<ClValue>],
        inputs: &[ClValue],
        params: &[ClValue],
    ) -> ClValue {
        let inst = &self.program.insts[v.index()];
        let ty = inst.ty;
        let arg = |x: Value| vals[x.index()].expect("operands are lowered first");
        let tyof = |x: Value| self.program.ty(x);
        match inst.op {
            Op::Input(id) => inputs[id.0 as usize],
            Op::Param(id) => params[id.0 as usize],
            Op::Const(raw) => {
                let raw = if ty == Type::Bool { -raw } else { raw };
                self.splat(raw)
            }
            Op::Unary(op, a) => {
                let x = arg(a);
                match (op, ty) {
                    (UnaryOp::Not, Type::Bool) => self.b.ins().bnot(x),
                    (UnaryOp::Not, Type::Fixed(f)) => {
                        let n = self.b.ins().bnot(x);
                        self.wrap(n, f)
                    }
                    (UnaryOp::Neg | UnaryOp::Abs, Type::Fixed(f)) if !f.signed => {
                        if op == UnaryOp::Neg {
                            self.splat(0)
                        } else {
                            x
                        }
                    }
                    (UnaryOp::Neg | UnaryOp::Abs, Type::Fixed(f)) => {
                        let neg = op == UnaryOp::Neg;
                        if ranges::fits(self.program, &self.facts.ranges, &inst.op, ty) {
                            if neg {
                                self.b.ins().ineg(x)
                            } else {
                                self.b.ins().iabs(x)
                            }
                        } else if f.width() == 32 {
                            // Only the minimum overflows: −x saturates once MIN is raised to
                            // MIN + 1, and |MIN| is 2^31 as a u32, which an unsigned minimum
                            // brings down to MAX.
                            if neg {
                                let above_min = self.splat(i32::MIN as i64 + 1);
                                let x = self.b.ins().smax(x, above_min);
                                self.b.ins().ineg(x)
                            } else {
                                let r = self.b.ins().iabs(x);
                                let max = self.splat(i32::MAX as i64);
                                self.b.ins().umin(r, max)
                            }
                        } else {
                            let r = if neg { self.b.ins().ineg(x) } else { self.b.ins().iabs(x) };
                            let max = self.splat(f.max_raw());
                            self.b.ins().smin(r, max)
                        }
                    }
                    (UnaryOp::Sqrt, _) => {
                        let (ta, tr) = (fixed(tyof(a)), fixed(ty));
                        let e = 2 * tr.frac_bits as i64 - ta.frac_bits as i64;
                        // Inline where the scaled radicand stays below 2^52; else the definition.
                        let ra = self.facts.ranges[a];
                        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
                        let vector = ra.within(i32s) && Range::of_type(ty).within(i32s);
                        if (0..=31).contains(&e) && ra.hi.max(0) << e < 1i128 << 52 && vector {
                            self.sqrt_f64(x, tr, e)
                        } else if (0..=31).contains(&e) && ta.width() as i64 + e <= 52 {
                            self.sqrt_inline(x, ta, tr, e)
                        } else {
                            self.per_lane(self.helpers.unary, &[(x, tyof(a))], ty, 0)
                        }
                    }
                    (_, Type::Bool) => unreachable!("verified: only not takes a bool"),
                }
            }
            Op::Binary(op, a, b) => {
                let (x, y) = (arg(a), arg(b));
                match op {
                    BinaryOp::Add | BinaryOp::Sub | BinaryOp::AddWrap | BinaryOp::SubWrap => {
                        let fits = ranges::fits(self.program, &self.facts.ranges, &inst.op, ty);
                        let operands = [self.facts.ranges[a], self.facts.ranges[b]];
                        let uniform = [!self.facts.varying[a], !self.facts.varying[b]];
                        self.add_sub(op, [x, y], fixed(ty), operands, uniform, fits)
                    }
                    BinaryOp::Mul | BinaryOp::MulWrap => {
                        let (ta, tb) = (fixed(tyof(a)), fixed(tyof(b)));
                        let wide_unsigned = |t: Fixed| !t.signed && t.width() == 32;
                        if wide_unsigned(ta) && wide_unsigned(tb) {
                            self.per_lane(
                                self.helpers.binary,
                                &[(x, tyof(a)), (y, tyof(b))],
                                ty,
                                crate::helpers::op_code(op),
                            )
                        } else {
                            self.mul(v, a, b, x, y, vals)
                        }
                    }
                    BinaryOp::Div => {
                        let (ta, tb, tr) = (fixed(tyof(a)), fixed(tyof(b)), fixed(ty));
                        let e = tb.frac_bits as i64 + tr.frac_bits as i64 - ta.frac_bits as i64;
                        // Inline where the scaled dividend fits 63 bits; else the definition.
                        if divides_in_f64(self.program, &self.facts.ranges, v) {
                            self.div_f64(v, a, b, x, y, e)
                        } else if (0..=31).contains(&e) && ta.width() as i64 + e <= 62 {
                            self.div_inline(v, a, b, x, y, e)
                        } else {
                            let args = [(x, tyof(a)), (y, tyof(b))];
                            self.per_lane(self.helpers.binary, &args, ty, crate::helpers::op_code(op))
                        }
                    }
                    // A clamp its division did: the operand that is not the bound.
                    BinaryOp::Min | BinaryOp::Max if self.clamps_done[v.index()] => {
                        if matches!(self.program.insts[a.index()].op, Op::Const(_)) {
                            y
                        } else {
                            x
                        }
                    }
                    BinaryOp::Min | BinaryOp::Max => {
                        let f = fixed(ty);
                        match (op, f.signed) {
                            (BinaryOp::Min, true) => self.b.ins().smin(x, y),
                            (BinaryOp::Min, false) => self.b.ins().umin(x, y),
                            (_, true) => self.b.ins().smax(x, y),
                            (_, false) => self.b.ins().umax(x, y),
                        }
                    }
                    BinaryOp::And => self.b.ins().band(x, y),
                    BinaryOp::Or => self.b.ins().bor(x, y),
                    BinaryOp::Xor => self.b.ins().bxor(x, y),
                }
            }
            Op::Shift(op, a, n) => {
                let x = arg(a);
                let f = fixed(ty);
                match op {
                    ShiftOp::Shl => {
                        let s = self.b.ins().ishl_imm_u(x, n as i64);
                        self.wrap(s, f)
                    }
                    ShiftOp::Shr if f.signed => self.b.ins().sshr_imm_u(x, n as i64),
                    ShiftOp::Shr => self.b.ins().ushr_imm_u(x, n as i64),
                }
            }
            Op::Cmp(op, a, b) => {
                let signed = fixed(tyof(a)).signed;
                let cc = match (op, signed) {
                    (CmpOp::Eq, _) => IntCC::Equal,
                    (CmpOp::Ne, _) => IntCC::NotEqual,
                    (CmpOp::Lt, true) => IntCC::SignedLessThan,
                    (CmpOp::Le, true) => IntCC::SignedLessThanOrEqual,
                    (CmpOp::Gt, true) => IntCC::SignedGreaterThan,
                    (CmpOp::Ge, true) => IntCC::SignedGreaterThanOrEqual,
                    (CmpOp::Lt, false) => IntCC::UnsignedLessThan,
                    (CmpOp::Le, false) => IntCC::UnsignedLessThanOrEqual,
                    (CmpOp::Gt, false) => IntCC::UnsignedGreaterThan,
                    (CmpOp::Ge, false) => IntCC::UnsignedGreaterThanOrEqual,
                };
                self.b.ins().icmp(cc, arg(a), arg(b))
            }
            Op::Select(c, a, b) => {
                let zero = |v: Value| self.program.insts[v.index()].op == Op::Const(0);
                // A select on one bit of a value (a hash's bits choosing a gradient): the bit
                // shifted to each lane's top, which is all `blendvps` reads, instead of a
                // mask, a compare and a blend.
                if let Some((x, bit, inverted)) = self.bit_test(c, vals).filter(|_| !zero(a) && !zero(b)) {
                    let top = self.shifted_left(x, 31 - bit);
                    let (yes, no) = if inverted { (b, a) } else { (a, b) };
                    return self.b.ins().blendv(top, arg(yes), arg(no));
                }
                let (mask, yes, no) = match self.program.insts[c.index()].op {
                    // x86 compares for equality in one instruction and needs a second to
                    // negate it: select on `p == q` with the arms swapped instead. (The `ne`
                    // itself is then dead unless something else reads it.)
                    Op::Cmp(CmpOp::Ne, p, q) if vals[p.index()].is_some() && vals[q.index()].is_some() => {
                        (self.b.ins().icmp(IntCC::Equal, arg(p), arg(q)), b, a)
                    }
                    _ => (arg(c), a, b),
                };
                // An arm that is zero makes the select a mask: one `pand` or `pandn`.
                if zero(no) {
                    self.b.ins().band(mask, arg(yes))
                } else if zero(yes) {
                    self.b.ins().band_not(arg(no), mask)
                } else {
                    self.b.ins().bitselect(mask, arg(yes), arg(no))
                }
            }
            Op::Convert(a) => {
                let fits = ranges::fits(self.program, &self.facts.ranges, &inst.op, ty);
                self.convert(arg(a), tyof(a), ty, self.facts.ranges[a], fits)
            }
        }
    }
}

/// Whether `div` `v` runs in vector `f64` arithmetic: where its operands and the scaled
/// dividend (below 2^53) make that exact (see `Lowering::div_f64`).
fn divides_in_f64(program: &Program, ranges: &Ranges, v: Value) -> bool {
    let Op::Binary(BinaryOp::Div, a, b) = program.insts[v.index()].op else { return false };
    let (ta, tb, tr) = (fixed(program.ty(a)), fixed(program.ty(b)), fixed(program.ty(v)));
    let e = tb.frac_bits as i64 + tr.frac_bits as i64 - ta.frac_bits as i64;
    let (ra, rb) = (ranges[a], ranges[b]);
    let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
    let magnitude = ra.lo.abs().max(ra.hi.abs());
    (0..=31).contains(&e)
        && ra.within(i32s)
        && rb.within(i32s)
        && Range::of_type(program.ty(v)).within(i32s)
        && magnitude << e < 1i128 << 53
}

/// The `f64` divisions whose quotient only a clamp to constant bounds reads, a minimum and
/// a maximum in either order (an antialiased wave's ramp, clamped to [0, 1]), and those
/// minima and maxima. Clamped before it is rounded and converted, the quotient needs no
/// floor where the lower bound is at least 0 (truncation is the floor there), and no
/// clamps to the type's bounds and then to the constants. Not where a zero divisor's
/// results are patched in after the conversion, nor where a jump lands between the
/// division and its clamp (the values arriving there are the unclamped ones).
fn clamped_divisions(
    program: &Program,
    ranges: &Ranges,
    landings: &[usize],
) -> (HashMap<Value, ClampedDiv>, Vec<bool>) {
    let n = program.insts.len();
    // Each value's only reader, where it has exactly one (an output counts as a reader).
    let mut readers = vec![0u32; n];
    let mut reader = vec![None; n];
    for (k, inst) in program.insts.iter().enumerate() {
        for a in inst.op.args() {
            readers[a.index()] += 1;
            reader[a.index()] = Some(k);
        }
    }
    for o in &program.outputs {
        readers[o.value.index()] += 2;
    }
    let sole = |v: usize| (readers[v] == 1).then(|| reader[v]).flatten();
    // `k` as a bound applied to `v`: the minimum or maximum and its constant.
    let bound = |k: usize, v: usize| match program.insts[k].op {
        Op::Binary(op @ (BinaryOp::Min | BinaryOp::Max), a, b) if program.ty(a) == program.ty(b) => {
            let other = if a.index() == v { b } else { a };
            match program.insts[other.index()].op {
                Op::Const(c) if other.index() != v => Some((op, c as i128)),
                _ => None,
            }
        }
        _ => None,
    };
    let mut divs = HashMap::new();
    let mut done = vec![false; n];
    for (v, inst) in program.insts.iter().enumerate() {
        let Op::Binary(BinaryOp::Div, _, b) = inst.op else { continue };
        if !divides_in_f64(program, ranges, Value(v as u32)) {
            continue;
        }
        let rb = ranges[b];
        if rb.contains(0) && rb.lo < 0 {
            continue;
        }
        let Some(first) = sole(v) else { continue };
        let Some((op1, c1)) = bound(first, v) else { continue };
        let Some(second) = sole(first) else { continue };
        let Some((op2, c2)) = bound(second, first) else { continue };
        let (lo, hi) = match (op1, op2) {
            (BinaryOp::Max, BinaryOp::Min) => (c1, c2),
            (BinaryOp::Min, BinaryOp::Max) => (c2, c1),
            _ => continue,
        };
        let tr = fixed(inst.ty);
        let (lo, hi) = (lo.max(tr.min_raw() as i128), hi.min(tr.max_raw() as i128));
        if lo > hi || landings.iter().any(|&q| v < q && q <= second) {
            continue;
        }
        divs.insert(Value(v as u32), ClampedDiv { lo, hi });
        done[first] = true;
        done[second] = true;
    }
    (divs, done)
}

/// What a kernel's loop tests to go past part of its program (see [`build`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Shortcuts {
    /// Conditional jumps over the parts a condition uniform across an iteration leaves
    /// unchanged.
    pub jumps: usize,
    /// Stretches of values of some of the inputs, reused where those inputs repeat.
    pub reuses: usize,
}

/// What a kernel's loop pays for an instruction, for [`tcir::passes::shape`]: a rough
/// count of machine instructions for four pixels. Products, quotients and roots take
/// several (widening, narrowing, saturation checks), selects and compares two, the rest one.
pub(crate) const COSTS: tcir::passes::Costs<'static> =
    tcir::passes::Costs { op: &weight, min_skip: MIN_SKIP, min_reuse: MIN_REUSE, per_kept: 3 };

/// Builds the kernel function of a shaped program; each iteration of its loop computes
/// `groups` groups of four pixels (`count` is a multiple of `4 * groups`). Returns what its
/// loop tests to go past parts of the program.
pub(crate) fn build(
    func: &mut Function,
    shaped: &Shaped,
    groups: usize,
    helpers: Helpers,
    config: TargetFrontendConfig,
) -> Shortcuts {
    // The values of some of the inputs first, a stretch for each set of inputs, where
    // `shape` found one worth it: each iteration tests whether its inputs are what they
    // were in the last one (pixels arrive in raster order: along a row V repeats, across a
    // frame Time), and where they are on every pixel of the iteration, goes past the
    // stretch and reloads the values kept from that iteration. A stretch keeps its values
    // in a stack slot of its own, which every iteration that computes them writes. Jumps
    // stay within one reused stretch or outside them all.
    let (reused, all_jumps) = (&shaped.reused, &shaped.jumps);
    let program: &Program = &shaped.program;
    let ptr = config.pointer_type();
    let mut fbc = FunctionBuilderContext::new();
    let mut b = FunctionBuilder::new(func, &mut fbc);
    let entry = b.create_block();
    let header = b.create_block();
    let body = b.create_block();
    let exit = b.create_block();
    b.append_block_params_for_function_params(entry);
    b.append_block_param(header, types::I64);
    b.switch_to_block(entry);
    let [ins_ptr, outs_ptr, params_ptr, count] = b.block_params(entry)[..] else {
        unreachable!("the signature has four parameters")
    };
    let flags = MemFlagsData::new();
    let input_bases: Vec<ClValue> =
        (0..program.inputs.len()).map(|i| b.ins().load(ptr, flags, ins_ptr, (i * 8) as i32)).collect();
    let output_bases: Vec<ClValue> =
        (0..program.outputs.len()).map(|i| b.ins().load(ptr, flags, outs_ptr, (i * 8) as i32)).collect();
    let params: Vec<ClValue> = (0..program.params.len())
        .map(|i| {
            let raw = b.ins().load(types::I32, flags, params_ptr, (i * 4) as i32);
            b.ins().splat(V, raw)
        })
        .collect();
    let facts = &shaped.facts;
    let analysis = skips::Analysis::new(program);
    // The jumps (chosen above) pass over the parts of the program that a condition, where
    // it holds alike on every pixel of the iteration, makes compute nothing new (an escaped
    // Julia orbit's remaining iterations): after the condition, a test of all lanes of all
    // groups and a branch to the jump's landing block, whose parameters receive the values
    // still read there: the ones the jump passes over as the analysis found them (an
    // earlier value, a constant), the others as computed before the condition.
    let resumes: Vec<usize> =
        all_jumps.iter().map(|j| j.resume).chain(reused.iter().flat_map(|s| [s.start, s.end])).collect();
    let (clamped_divs, clamps_done) = clamped_divisions(program, &facts.ranges, &resumes);
    let mut l = Lowering {
        b,
        program,
        facts,
        helpers,
        splats: HashMap::new(),
        splats64: HashMap::new(),
        splats_f64: HashMap::new(),
        raised: HashMap::new(),
        bounds: HashMap::new(),
        clamped_divs,
        clamps_done,
        entry_jump: None,
        thresholds: HashMap::new(),
        prepared_divisor: None,
    };
    // Values that depend on no input are the same for every pixel: computed once per call,
    // before the loop (a fractal noise's octave frequencies and gains, a clamped duty cycle).
    let varying = facts.varying.as_slice();
    let mut vals: Vec<Option<ClValue>> = vec![None; program.insts.len()];
    for k in 0..program.insts.len() {
        if !varying[k] {
            let v = l.inst(Value(k as u32), &vals, &[], &params);
            vals[k] = Some(v);
        }
    }
    let zero = l.b.ins().iconst(types::I64, 0);
    l.entry_jump = Some(l.b.ins().jump(header, &[zero.into()]));

    l.b.switch_to_block(header);
    let i = l.b.block_params(header)[0];
    let more = l.b.ins().icmp(IntCC::SignedLessThan, i, count);
    l.b.ins().brif(more, body, &[], exit, &[]);

    l.b.switch_to_block(body);
    let mut loop_blocks = vec![body];
    let offset = l.b.ins().imul_imm_u(i, 4);
    let offset = if ptr == types::I64 { offset } else { l.b.ins().ireduce(ptr, offset) };
    let input_addrs: Vec<ClValue> = input_bases.iter().map(|&base| l.b.ins().iadd(base, offset)).collect();
    // Independent groups of four pixels per iteration, their instructions interleaved: the
    // out-of-order core overlaps one group's long chains (a division, a multiply's widening
    // and narrowing) with the others'. Group g reads and writes 16·g bytes further on.
    // Each instruction that reads an input loads it (the load may become its memory operand):
    // no input occupies a register or a spill slot through the iteration, and an input read
    // only where a reused stretch is computed is not read where it is gone past.
    let mut lanes: Vec<(Vec<Option<ClValue>>, Vec<ClValue>)> =
        (0..groups).map(|_| (vals.clone(), Vec::new())).collect();
    // Where each input a reused stretch depends on held the last iteration's pixels (in the
    // first iteration, this one's own: there the stretch is computed whatever they hold).
    let later = l.b.ins().icmp_imm_s(IntCC::NotEqual, i, 0);
    let mut last_addrs: HashMap<usize, ClValue> = HashMap::new();
    for s in reused {
        for &x in &s.inputs {
            if let std::collections::hash_map::Entry::Vacant(e) = last_addrs.entry(x) {
                let back = l.b.ins().iadd_imm_s(input_addrs[x], -16 * groups as i64);
                e.insert(l.b.ins().select(later, back, input_addrs[x]));
            }
        }
    }
    // For each, where it starts: its index, the block where both paths meet, and its stack
    // slot.
    // The kept values that divide in `f64` after their stretch (a wave's filter width):
    // kept also as the division's two `f64` halves, converted where the stretch computes.
    let divisors: Vec<Vec<Value>> = reused
        .iter()
        .map(|s| {
            s.carried
                .iter()
                .copied()
                .filter(|&d| {
                    (s.end..program.insts.len()).any(|k| {
                        matches!(program.insts[k].op, Op::Binary(BinaryOp::Div, _, b) if b == d)
                            && divides_in_f64(program, &l.facts.ranges, Value(k as u32))
                    })
                })
                .collect()
        })
        .collect();
    let stride = |r: usize| reused[r].carried.len() + 2 * divisors[r].len();
    let reused_at: BTreeMap<usize, (usize, Block, cranelift_codegen::ir::StackSlot)> = reused
        .iter()
        .enumerate()
        .map(|(r, s)| {
            let size = (16 * groups * stride(r)) as u32;
            let slot = l.b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, size, 4));
            (s.start, (r, l.b.create_block(), slot))
        })
        .collect();
    let reuse_ends: BTreeMap<usize, usize> = reused.iter().enumerate().map(|(r, s)| (s.end, r)).collect();
    // Past its stretch, where a kept value lies in its slot: group g's at 16 × (g × `n` + `j`),
    // by value. Each read of it loads it there, so that it occupies no register in between
    // (and the load may become the reading instruction's memory operand).
    let mut kept: HashMap<usize, (cranelift_codegen::ir::StackSlot, usize, usize)> = HashMap::new();
    // Where a kept divisor's `f64` halves lie, likewise (the first of the two).
    let mut kept_f64: HashMap<usize, (cranelift_codegen::ir::StackSlot, usize, usize)> = HashMap::new();
    let kept_at = |g: usize, j: usize, n: usize| (16 * (g * n + j)) as i32;
    // Every value still read at a landing is one of its parameters, so that whichever
    // path arrives (the main one, or a jump from before an earlier landing) defines it.
    let landings: BTreeMap<usize, (Vec<Value>, Block)> = all_jumps
        .iter()
        .map(|j| j.resume)
        .collect::<std::collections::BTreeSet<usize>>()
        .into_iter()
        .map(|q| {
            // A reused stretch's kept values are read from its slot on every path.
            let mut live = analysis.live_across(q);
            live.retain(|v| !reused.iter().any(|s| s.end < q && s.carried.contains(v)));
            let block = l.b.create_block();
            for _ in 0..live.len() * groups {
                l.b.append_block_param(block, V);
            }
            (q, (live, block))
        })
        .collect();
    let mut jumps = all_jumps.iter().peekable();
    let mut before_stretch: Vec<Vec<Option<ClValue>>> = Vec::new();
    for k in 0..=program.insts.len() {
        if let Some((live, block)) = landings.get(&k) {
            let args: Vec<BlockArg> = lanes
                .iter()
                .flat_map(|(vals, _)| live.iter().map(|v| vals[v.index()].expect("computed").into()))
                .collect();
            l.b.ins().jump(*block, &args);
            l.b.switch_to_block(*block);
            loop_blocks.push(*block);
            // Values shifted on the way here are not defined on the jumps' paths.
            l.raised.clear();
            let params = l.b.block_params(*block).to_vec();
            // Values computed before here and not read from here on no longer have a
            // definition on every path: forget them, so that no lowering looks through an
            // operand to one (a select on `ne`).
            for (g, (vals, _)) in lanes.iter_mut().enumerate() {
                for (v, inst) in program.insts[..k].iter().enumerate() {
                    if varying[v] && !matches!(inst.op, Op::Input(_)) {
                        vals[v] = None;
                    }
                }
                for (j, v) in live.iter().enumerate() {
                    vals[v.index()] = Some(params[g * live.len() + j]);
                }
            }
        }
        // The end of a reused stretch: where it was computed, its values are kept for the
        // iterations after; where it was gone past, they are read back. Both paths meet here.
        if let Some(&r) = reuse_ends.get(&k) {
            let s = &reused[r];
            let (_, landing, slot) = reused_at[&s.start];
            let n = stride(r);
            let base = s.carried.len();
            for (g, (vals, _)) in lanes.iter().enumerate() {
                for (j, v) in s.carried.iter().enumerate() {
                    let x = vals[v.index()].expect("computed in the stretch");
                    l.b.ins().stack_store(ptr, x, slot, kept_at(g, j, n));
                }
                for (i, d) in divisors[r].iter().enumerate() {
                    let y = vals[d.index()].expect("computed in the stretch");
                    let halves = l.divisor_f64(*d, y);
                    for (h, half) in halves.into_iter().enumerate() {
                        l.b.ins().stack_store(ptr, half, slot, kept_at(g, base + 2 * i + h, n));
                    }
                }
            }
            l.b.ins().jump(landing, &[]);
            l.b.switch_to_block(landing);
            loop_blocks.push(landing);
            l.raised.clear();
            // The values from before the stretch as they were where it began (a jump within
            // it lands where they are parameters of a block only its computing path runs).
            for ((vals, _), before) in lanes.iter_mut().zip(&before_stretch) {
                vals[..s.start].copy_from_slice(&before[..s.start]);
                for v in &mut vals[s.start..s.end] {
                    *v = None;
                }
            }
            for (j, v) in s.carried.iter().enumerate() {
                kept.insert(v.index(), (slot, j, n));
            }
            for (i, d) in divisors[r].iter().enumerate() {
                kept_f64.insert(d.index(), (slot, base + 2 * i, n));
            }
        }
        // The jump whose condition was computed just before here.
        if let Some(jump) = jumps.next_if(|j| j.cond.index() + 1 == k) {
            let c = jump.cond.index();
            let masks: Vec<ClValue> = (0..groups)
                .map(|g| match program.insts[c].op {
                    Op::Input(id) => l.read_input(input_addrs[id.0 as usize], g, Type::Bool),
                    _ => lanes[g].0[c].expect("computed"),
                })
                .collect();
            let all = masks[1..].iter().fold(masks[0], |acc, &m| {
                if jump.when {
                    l.b.ins().band(acc, m)
                } else {
                    l.b.ins().bor(acc, m)
                }
            });
            let (skip, stay) = (l.b.create_block(), l.b.create_block());
            if jump.when {
                let holds = l.b.ins().vall_true(all);
                l.b.ins().brif(holds, skip, &[], stay, &[]);
            } else {
                let some = l.b.ins().vany_true(all);
                l.b.ins().brif(some, stay, &[], skip, &[]);
            }
            l.b.switch_to_block(skip);
            loop_blocks.push(skip);
            let (live, block) = &landings[&jump.resume];
            let mut args: Vec<BlockArg> = Vec::with_capacity(live.len() * groups);
            for (g, (vals, _)) in lanes.iter().enumerate() {
                for &v in live {
                    let known = jump.carried.iter().find(|c| c.0 == v).map(|c| c.1);
                    let value = match known {
                        // Defined before this condition.
                        None => vals[v.index()].expect("computed before the condition"),
                        Some(skips::Known::Value(x)) if kept.contains_key(&x.index()) => {
                            let (slot, j, n) = kept[&x.index()];
                            l.b.ins().stack_load(ptr, V, slot, kept_at(g, j, n))
                        }
                        Some(skips::Known::Value(x)) => match program.insts[x.index()].op {
                            Op::Input(id) => l.read_input(input_addrs[id.0 as usize], g, program.ty(x)),
                            _ => vals[x.index()].expect("computed before the condition"),
                        },
                        Some(skips::Known::Const(raw)) => {
                            let raw = if program.ty(v) == Type::Bool { -raw } else { raw };
                            l.splat(raw)
                        }
                        // Nothing past the landing depends on it here: zero will do.
                        Some(skips::Known::Any) => l.splat(0),
                    };
                    args.push(value.into());
                }
            }
            l.b.ins().jump(*block, &args);
            l.b.switch_to_block(stay);
            loop_blocks.push(stay);
        }
        if k == program.insts.len() {
            break;
        }
        // The start of a reused stretch: where its inputs repeat, straight to its end.
        // The test compares the first group's pixels first: where an input changes along the
        // row (U), it fails there, after a few instructions.
        if let Some(&(r, landing, _)) = reused_at.get(&k) {
            before_stretch = lanes.iter().map(|(vals, _)| vals.clone()).collect();
            let compute = l.b.create_block();
            let mut tested = 0;
            while tested < groups {
                let upto = if tested == 0 { 1 } else { groups };
                let mut same: Option<ClValue> = None;
                for g in tested..upto {
                    for &x in &reused[r].inputs {
                        let now = l.b.ins().load(V, flags, input_addrs[x], (16 * g) as i32);
                        let before = l.b.ins().load(V, flags, last_addrs[&x], (16 * g) as i32);
                        let eq = l.b.ins().icmp(IntCC::Equal, now, before);
                        same = Some(match same {
                            Some(acc) => l.b.ins().band(acc, eq),
                            None => eq,
                        });
                    }
                }
                let mut go_on = l.b.ins().vall_true(same.expect("an input"));
                if tested == 0 {
                    go_on = l.b.ins().band(go_on, later);
                }
                tested = upto;
                let next = if tested == groups { landing } else { l.b.create_block() };
                l.b.ins().brif(go_on, next, &[], compute, &[]);
                if next != landing {
                    l.b.switch_to_block(next);
                    loop_blocks.push(next);
                }
            }
            l.b.switch_to_block(compute);
            loop_blocks.push(compute);
        }
        if varying[k] {
            if matches!(program.insts[k].op, Op::Input(_)) {
                continue;
            }
            for (g, (vals, inputs)) in lanes.iter_mut().enumerate() {
                // Inputs and kept values are loaded for the instruction that reads them, and
                // only for it (a load made here may not be on every path to a later reader).
                let args = program.insts[k].op.args();
                for a in &args {
                    if let Some(&(slot, j, n)) = kept.get(&a.index()) {
                        vals[a.index()] = Some(l.b.ins().stack_load(ptr, V, slot, kept_at(g, j, n)));
                    } else if let Op::Input(id) = program.insts[a.index()].op {
                        vals[a.index()] = Some(l.read_input(input_addrs[id.0 as usize], g, program.ty(*a)));
                    }
                }
                if let Op::Binary(BinaryOp::Div, _, d) = program.insts[k].op {
                    if let Some(&(slot, j, n)) = kept_f64.get(&d.index()) {
                        if divides_in_f64(program, &l.facts.ranges, Value(k as u32)) {
                            let halves = [0, 1]
                                .map(|h| l.b.ins().stack_load(ptr, types::F64X2, slot, kept_at(g, j + h, n)));
                            l.prepared_divisor = Some(halves);
                        }
                    }
                }
                let v = l.inst(Value(k as u32), vals, inputs, &params);
                l.prepared_divisor = None;
                for a in &args {
                    if kept.contains_key(&a.index()) || matches!(program.insts[a.index()].op, Op::Input(_)) {
                        vals[a.index()] = None;
                    }
                }
                vals[k] = Some(v);
            }
        }
    }
    let output_addrs: Vec<ClValue> = output_bases.iter().map(|&base| l.b.ins().iadd(base, offset)).collect();
    for (g, (vals, _)) in lanes.iter().enumerate() {
        for (o, &addr) in program.outputs.iter().zip(&output_addrs) {
            let mut v = match (kept.get(&o.value.index()), &program.insts[o.value.index()].op) {
                (Some(&(slot, j, n)), _) => l.b.ins().stack_load(ptr, V, slot, kept_at(g, j, n)),
                (None, Op::Input(id)) => l.read_input(input_addrs[id.0 as usize], g, program.ty(o.value)),
                (None, _) => vals[o.value.index()].expect("every value lowered"),
            };
            if program.ty(o.value) == Type::Bool {
                let one = l.splat(1);
                v = l.b.ins().band(v, one);
            }
            l.b.ins().store(flags, v, addr, (16 * g) as i32);
        }
    }
    let next = l.b.ins().iadd_imm_u(i, 4 * groups as i64);
    l.b.ins().jump(header, &[next.into()]);

    l.b.switch_to_block(exit);
    l.b.ins().return_(&[]);
    l.b.seal_all_blocks();
    l.b.finalize(config);
    hoist_invariants(func, entry, &loop_blocks);
    Shortcuts { jumps: all_jumps.len(), reuses: reused.len() }
}

/// Loop-invariant code motion over the lowered function: every pure instruction of the
/// loop body whose operands are all defined before the loop moves to the end of the entry
/// block, in order (so an instruction hoisted first can feed a later one). The lowering
/// builds each operation's bounds, masks and saturation values next to their use; where
/// those derive from uniforms they are computed once per call instead of once per four
/// pixels. (Cranelift's own optimizer, which would do this, is off: see `jit`.)
fn hoist_invariants(func: &mut Function, entry: Block, loop_blocks: &[Block]) {
    use cranelift_codegen::ir::ValueDef;
    let jump = func.layout.last_inst(entry).expect("the entry block ends in its jump");
    let insts: Vec<_> = loop_blocks.iter().flat_map(|&b| func.layout.block_insts(b)).collect();
    for inst in insts {
        let opcode = func.dfg.insts[inst].opcode();
        if opcode.can_load()
            || opcode.can_store()
            || opcode.is_call()
            || opcode.is_branch()
            || opcode.is_terminator()
            || opcode.can_trap()
            || opcode.other_side_effects()
        {
            continue;
        }
        let outside = func.dfg.inst_values(inst).all(|v| match func.dfg.value_def(v) {
            ValueDef::Result(def, _) => func.layout.inst_block(def) == Some(entry),
            ValueDef::Param(block, _) => block == entry,
            _ => false,
        });
        if outside {
            func.layout.remove_inst(inst);
            func.layout.insert_inst(inst, jump);
        }
    }
}
