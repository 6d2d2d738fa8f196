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
use tcir::{BinaryOp, CmpOp, EntityRef, Fixed, Op, Program, SecondaryMap, ShiftOp, Type, UnaryOp, Value};

/// The Cranelift value of each IR value lowered so far (in one group of lanes).
type Vals = SecondaryMap<Value, Option<ClValue>>;

mod arith;
mod body;
mod divide;
mod hoist;
mod select;

pub(crate) use body::{build, Shortcuts, COSTS};
use divide::{clamped_divisions, divides_in_f64};
use hoist::hoist_invariants;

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
    clamps_done: SecondaryMap<Value, bool>,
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
    fn bit_test(&self, c: Value, vals: &Vals) -> Option<(ClValue, i64, bool)> {
        let insts = &self.program.insts;
        let Op::Cmp(op @ (CmpOp::Ne | CmpOp::Eq), p, q) = insts[c].op else { return None };
        let zero = |v: Value| insts[v].op == Op::Const(0);
        let masked = if zero(q) {
            p
        } else if zero(p) {
            q
        } else {
            return None;
        };
        let Op::Binary(BinaryOp::And, x, y) = insts[masked].op else { return None };
        let power = |v: Value| match insts[v].op {
            Op::Const(k) if k > 0 && k & (k - 1) == 0 && k <= 1 << 31 => Some(k.trailing_zeros() as i64),
            _ => None,
        };
        let (value, bit) = match (power(x), power(y)) {
            (_, Some(b)) => (x, b),
            (Some(b), None) => (y, b),
            (None, None) => return None,
        };
        Some((vals[value]?, bit, op == CmpOp::Eq))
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
}
