//! Range analysis: for every value, an interval its raw value always lies in, whatever the
//! inputs and parameters.
//!
//! Inputs and parameters may hold anything their types allow (a parameter can change
//! between frames without recompiling), so only constants, the operations themselves and
//! the conditions of selects narrow a range. Every interval is sound: the interpreter never produces a raw value
//! outside it (tested on random programs). The optimizer uses the intervals to replace
//! saturating operations that cannot saturate by their cheaper wrapping forms and to drop
//! clamps that cannot bind; backends use them to pick narrower machine arithmetic.

use crate::entity::SecondaryMap;
use crate::ir::{BinaryOp, CmpOp, Op, Program, ShiftOp, UnaryOp, Value};
use crate::semantics::{isqrt, rescale};
use crate::types::{Fixed, Type};

/// A closed interval of raw values, `lo <= hi`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Range {
    pub lo: i128,
    pub hi: i128,
}

impl Range {
    pub fn new(lo: i128, hi: i128) -> Range {
        debug_assert!(lo <= hi, "an empty range [{lo}, {hi}]");
        Range { lo, hi }
    }

    pub fn point(v: i128) -> Range {
        Range { lo: v, hi: v }
    }

    /// Every raw value of `ty`.
    pub fn of_type(ty: Type) -> Range {
        match ty {
            Type::Bool => Range::new(0, 1),
            Type::Fixed(f) => Range::new(f.min_raw() as i128, f.max_raw() as i128),
        }
    }

    /// Whether every value of `self` lies in `other`.
    pub fn within(self, other: Range) -> bool {
        other.lo <= self.lo && self.hi <= other.hi
    }

    pub fn contains(self, v: i128) -> bool {
        self.lo <= v && v <= self.hi
    }

    fn intersect(self, other: Range) -> Range {
        Range::new(self.lo.max(other.lo), self.hi.min(other.hi))
    }

    /// The common part, if any.
    fn meet(self, other: Range) -> Option<Range> {
        let (lo, hi) = (self.lo.max(other.lo), self.hi.min(other.hi));
        (lo <= hi).then_some(Range { lo, hi })
    }

    fn union(self, other: Range) -> Range {
        Range::new(self.lo.min(other.lo), self.hi.max(other.hi))
    }

    /// Both ends clamped into `ty`: the range of the saturated value.
    fn saturate(self, ty: Type) -> Range {
        let t = Range::of_type(ty);
        Range::new(self.lo.clamp(t.lo, t.hi), self.hi.clamp(t.lo, t.hi))
    }

    /// The range of the wrapped value: exact where nothing wraps, else the whole type.
    fn wrap(self, ty: Type) -> Range {
        if self.within(Range::of_type(ty)) {
            self
        } else {
            Range::of_type(ty)
        }
    }

    /// The range of `x >> k` (rounding down) for `x` in `self`.
    pub fn shifted_right(self, k: u32) -> Range {
        self.map(|x| x >> k)
    }

    /// The image of a monotone (non-decreasing) function.
    fn map(self, f: impl Fn(i128) -> i128) -> Range {
        Range::new(f(self.lo), f(self.hi))
    }
}

/// One range per value.
pub type Ranges = SecondaryMap<Value, Range>;

/// The interval of every value of `program`.
pub fn ranges(program: &Program) -> Ranges {
    let mut out = Ranges::with_default(Range::point(0));
    for inst in program.insts.values() {
        let r = range_of(program, &out, &inst.op, inst.ty);
        out.push(r);
    }
    out
}

/// The range of the exact result of `op` before it is saturated or wrapped into `ty`, for
/// the operations that round down and then saturate or wrap (`add`, `sub`, `mul` and their
/// wrapping forms, `shl`, `neg`, `abs`, `convert`); `None` for the others. Where it lies
/// within `ty`, saturating and wrapping both leave the exact result unchanged.
pub fn exact(program: &Program, ranges: &Ranges, op: &Op, ty: Type) -> Option<Range> {
    exact_with(program, &|v| ranges[v], op, ty)
}

/// [`exact`], with the operands' ranges from `r`.
fn exact_with(program: &Program, r: &dyn Fn(Value) -> Range, op: &Op, ty: Type) -> Option<Range> {
    let frac = |v: Value| program.ty(v).fixed().map_or(0, |f| f.frac_bits as u32);
    let tr = ty.fixed()?;
    Some(match *op {
        Op::Binary(BinaryOp::Add | BinaryOp::AddWrap, a, b) => {
            let sum = Range::new(r(a).lo + r(b).lo, r(a).hi + r(b).hi);
            match lerp_end(program, r, a, b).or_else(|| lerp_end(program, r, b, a)) {
                Some(end) => sum.meet(r(a).union(r(end))).unwrap_or(sum),
                None => sum,
            }
        }
        Op::Binary(BinaryOp::Sub | BinaryOp::SubWrap, a, b) => {
            Range::new(r(a).lo - r(b).hi, r(a).hi - r(b).lo)
        }
        Op::Binary(BinaryOp::Mul | BinaryOp::MulWrap, a, b) => {
            product(r(a), r(b), a == b).map(|p| rescale(p, frac(a) + frac(b), tr.frac_bits as u32))
        }
        Op::Shift(ShiftOp::Shl, a, n) => r(a).map(|x| x << n),
        Op::Unary(UnaryOp::Neg, a) => Range::new(-r(a).hi, -r(a).lo),
        Op::Unary(UnaryOp::Abs, a) => abs(r(a)),
        Op::Convert(a) if program.ty(a) != Type::Bool => {
            r(a).map(|x| rescale(x, frac(a), tr.frac_bits as u32))
        }
        _ => return None,
    })
}

/// Where `a + p` is a linear interpolation `a + t·(b − a)`, `b`: with `p` the product of
/// `d = b − a` (saturating, or wrapping where it fits) by a weight `t` in [0, 1] rounded
/// to `d`'s format, all in one type. Then `p` lies between 0 and `d`, and the sum between
/// `a` and `a + d`, which is `b`, or nearer `a` where `d` saturated: between `a` and `b`.
fn lerp_end(program: &Program, r: &dyn Fn(Value) -> Range, a: Value, p: Value) -> Option<Value> {
    let ty = program.ty(a);
    let Op::Binary(BinaryOp::Mul | BinaryOp::MulWrap, x, y) = program.insts[p].op else {
        return None;
    };
    let weight = |t: Value| {
        let f = program.ty(t).fixed()?;
        r(t).within(Range::new(0, f.one_raw() as i128)).then_some(())
    };
    let (d, t) = if weight(y).is_some() { (x, y) } else { (y, x) };
    weight(t)?;
    let Op::Binary(sub @ (BinaryOp::Sub | BinaryOp::SubWrap), b, a2) = program.insts[d].op else {
        return None;
    };
    let exact_d = sub == BinaryOp::Sub
        || r(b).lo - r(a2).hi >= Range::of_type(ty).lo && r(b).hi - r(a2).lo <= Range::of_type(ty).hi;
    (a2 == a && exact_d && [b, d, p].iter().all(|&v| program.ty(v) == ty)).then_some(b)
}

/// Whether the exact result of `op` always lies in `ty` (see [`exact`]): then saturation
/// and wrapping are both no-ops.
pub fn fits(program: &Program, ranges: &Ranges, op: &Op, ty: Type) -> bool {
    exact(program, ranges, op, ty).is_some_and(|e| e.within(Range::of_type(ty)))
}

/// The range of `x * y` for `x` and `y` in their ranges; `same` where they are one value
/// (a square is never negative).
pub fn product(x: Range, y: Range, same: bool) -> Range {
    if same {
        let a = abs(x);
        return Range::new(a.lo * a.lo, a.hi * a.hi);
    }
    let corners = [x.lo * y.lo, x.lo * y.hi, x.hi * y.lo, x.hi * y.hi];
    Range::new(*corners.iter().min().expect("four corners"), *corners.iter().max().expect("four corners"))
}

fn abs(x: Range) -> Range {
    if x.lo >= 0 {
        x
    } else if x.hi <= 0 {
        Range::new(-x.hi, -x.lo)
    } else {
        Range::new(0, x.hi.max(-x.lo))
    }
}

/// The smallest `2^n - 1` at or above `v >= 0`: a bound on `or` and `xor` of values up to `v`.
fn ones_above(v: i128) -> i128 {
    if v <= 0 {
        0
    } else {
        (1i128 << (128 - v.leading_zeros())) - 1
    }
}

/// The range of the result of `op` of type `ty`, given the ranges of earlier values. A
/// select's arms are analysed again under what its condition says where each is taken
/// (by `select_range`).
pub fn range_of(program: &Program, ranges: &Ranges, op: &Op, ty: Type) -> Range {
    if let Op::Select(c, a, b) = *op {
        return select_range(program, ranges, c, a, b, &[], ARM_DEPTH);
    }
    let r = range_with(program, &|v| ranges[v], op, ty);
    match split_range(program, ranges, op, ty) {
        Some(cases) => r.meet(cases).unwrap_or(r),
        None => r,
    }
}

/// How many selects [`split_range`] splits on at most, in all: a chain of 16 (a table of
/// 17 entries), or fewer where arms branch again.
const SPLITS: u32 = 16;

/// The range of a binary operation one of whose operands is a select on a comparison of the
/// other, `x − select(x ≥ 3, 3, select(x ≥ 2, 2, …))` (the position within a table's
/// segment): the union, over the cases the selects' conditions make, of the operation's
/// range where each case holds. Operand by operand, intervals lose that the select follows
/// `x` (that difference would lie in [−3, 4], not [0, 1]). `None` where no operand is such
/// a select.
fn split_range(program: &Program, ranges: &Ranges, op: &Op, ty: Type) -> Option<Range> {
    let Op::Binary(_, a, b) = *op else { return None };
    let on = |c: Value, x: Value| matches!(program.insts[c].op, Op::Cmp(_, p, q) if p == x || q == x);
    let (sel, other) = [(b, a), (a, b)]
        .into_iter()
        .find(|&(s, o)| s != o && matches!(program.insts[s].op, Op::Select(c, ..) if on(c, o)))?;
    let mut splits = SPLITS;
    split_cases(program, ranges, op, ty, (sel, other), sel, &[], &mut splits)
}

/// [`split_range`] for the case `facts` describe, where the select operand `pair.0` has
/// the value of `arm` there, splitting on at most `splits` more selects; `None` where the
/// case is impossible.
#[allow(clippy::too_many_arguments)]
fn split_cases(
    program: &Program,
    ranges: &Ranges,
    op: &Op,
    ty: Type,
    pair: (Value, Value),
    arm: Value,
    facts: &[(Value, Range)],
    splits: &mut u32,
) -> Option<Range> {
    let (sel, other) = pair;
    let on = |c: Value| matches!(program.insts[c].op, Op::Cmp(_, p, q) if p == other || q == other);
    match program.insts[arm].op {
        Op::Select(c, t, f) if *splits > 0 && on(c) => {
            *splits -= 1;
            let mut out: Option<Range> = None;
            for (next, holds) in [(t, true), (f, false)] {
                let mut known = facts.to_vec();
                facts_of(program, ranges, c, holds, ARM_DEPTH, &mut known);
                if !feasible(ranges, &known) {
                    continue;
                }
                if let Some(r) = split_cases(program, ranges, op, ty, pair, next, &known, splits) {
                    out = Some(out.map_or(r, |o| o.union(r)));
                }
            }
            out
        }
        _ => {
            let (ro, ra) = (
                under(program, ranges, other, facts, ARM_DEPTH),
                under(program, ranges, arm, facts, ARM_DEPTH),
            );
            Some(range_with(
                program,
                &|v| {
                    if v == sel {
                        ra
                    } else if v == other {
                        ro
                    } else {
                        ranges[v]
                    }
                },
                op,
                ty,
            ))
        }
    }
}

/// Whether the facts can all hold: each meets its value's range and the other facts about
/// that value.
fn feasible(ranges: &Ranges, facts: &[(Value, Range)]) -> bool {
    facts.iter().enumerate().all(|(i, &(v, r))| {
        r.meet(ranges[v]).is_some() && facts[..i].iter().all(|&(w, q)| w != v || r.meet(q).is_some())
    })
}

/// How many operands deep a select's arms are analysed again under its condition.
const ARM_DEPTH: u32 = 2;

/// The range of `select(c, a, b)` where `facts` hold: `a`'s range where `c` holds and the
/// facts do, joined with `b`'s where it does not. In `sin`'s range reduction, `select(p <
/// 1/4, p, …)` is below a quarter, not the whole fraction.
fn select_range(
    program: &Program,
    ranges: &Ranges,
    c: Value,
    a: Value,
    b: Value,
    facts: &[(Value, Range)],
    depth: u32,
) -> Range {
    let arm = |v: Value, holds: bool| {
        let mut known = facts.to_vec();
        facts_of(program, ranges, c, holds, ARM_DEPTH, &mut known);
        under(program, ranges, v, &known, depth)
    };
    arm(a, true).union(arm(b, false))
}

/// The range of `v` on the pixels where every fact (a value lying in a range) holds: its
/// own range met with the facts about it, and, `depth` operands deep, recomputed from its
/// operands' ranges there.
fn under(program: &Program, ranges: &Ranges, v: Value, facts: &[(Value, Range)], depth: u32) -> Range {
    let mut r = ranges[v];
    for &(x, f) in facts {
        // Facts that contradict the range leave it as it is (the arm is never taken; any
        // range is sound for it).
        if x == v {
            r = r.meet(f).unwrap_or(r);
        }
    }
    if depth == 0 || facts.is_empty() {
        return r;
    }
    let inst = &program.insts[v];
    let again = match inst.op {
        Op::Input(_) | Op::Param(_) | Op::Const(_) => return r,
        Op::Select(c, a, b) => select_range(program, ranges, c, a, b, facts, depth - 1),
        _ => range_with(program, &|x| under(program, ranges, x, facts, depth - 1), &inst.op, inst.ty),
    };
    again.meet(r).unwrap_or(r)
}

/// What `c` (a `bool`) being `holds` says about values: a comparison bounds each side by
/// the other's range, `and` holding (or `or` failing) says both, `not` the opposite; down
/// to `depth` such combinations (a Julia orbit's `alive` is a chain of 32 `and`s).
fn facts_of(
    program: &Program,
    ranges: &Ranges,
    c: Value,
    holds: bool,
    depth: u32,
    out: &mut Vec<(Value, Range)>,
) {
    out.push((c, Range::point(holds as i128)));
    if depth == 0 {
        return;
    }
    let r = |v: Value| ranges[v];
    match program.insts[c].op {
        Op::Cmp(op, x, y) => {
            let op = if holds {
                op
            } else {
                match op {
                    CmpOp::Lt => CmpOp::Ge,
                    CmpOp::Le => CmpOp::Gt,
                    CmpOp::Gt => CmpOp::Le,
                    CmpOp::Ge => CmpOp::Lt,
                    CmpOp::Eq => CmpOp::Ne,
                    CmpOp::Ne => CmpOp::Eq,
                }
            };
            let (rx, ry) = (r(x), r(y));
            // x below (or at) y's top, y above (or at) x's bottom, and so on.
            let (x_range, y_range) = match op {
                CmpOp::Lt => ((rx.lo, ry.hi - 1), (rx.lo + 1, ry.hi)),
                CmpOp::Le => ((rx.lo, ry.hi), (rx.lo, ry.hi)),
                CmpOp::Gt => ((ry.lo + 1, rx.hi), (ry.lo, rx.hi - 1)),
                CmpOp::Ge => ((ry.lo, rx.hi), (ry.lo, rx.hi)),
                CmpOp::Eq => ((ry.lo, ry.hi), (rx.lo, rx.hi)),
                CmpOp::Ne => return,
            };
            for (v, (lo, hi)) in [(x, x_range), (y, y_range)] {
                if lo <= hi {
                    out.push((v, Range::new(lo, hi)));
                }
            }
        }
        Op::Binary(BinaryOp::And, p, q) if holds => {
            facts_of(program, ranges, p, true, depth - 1, out);
            facts_of(program, ranges, q, true, depth - 1, out);
        }
        Op::Binary(BinaryOp::Or, p, q) if !holds && program.ty(c) == Type::Bool => {
            facts_of(program, ranges, p, false, depth - 1, out);
            facts_of(program, ranges, q, false, depth - 1, out);
        }
        Op::Unary(UnaryOp::Not, p) if program.ty(c) == Type::Bool => {
            facts_of(program, ranges, p, !holds, depth - 1, out)
        }
        _ => {}
    }
}

/// [`range_of`] for operations other than selects' refinement, with the operands' ranges
/// from `r`.
fn range_with(program: &Program, r: &dyn Fn(Value) -> Range, op: &Op, ty: Type) -> Range {
    let whole = Range::of_type(ty);
    let result = match *op {
        Op::Input(_) | Op::Param(_) => whole,
        Op::Const(raw) => Range::point(raw as i128),
        Op::Cmp(..) => Range::new(0, 1),
        Op::Select(_, a, b) => r(a).union(r(b)),
        Op::Convert(a) if ty == Type::Bool => {
            if r(a).contains(0) {
                if r(a) == Range::point(0) {
                    Range::point(0)
                } else {
                    Range::new(0, 1)
                }
            } else {
                Range::point(1)
            }
        }
        Op::Convert(a) if program.ty(a) == Type::Bool => {
            let one = ty.fixed().map_or(1, |f| f.one_raw() as i128);
            Range::new(0, 1).map(|x| x * one)
        }
        Op::Unary(UnaryOp::Not, a) => match ty {
            Type::Bool => Range::new(1 - r(a).hi, 1 - r(a).lo),
            // Within the width, the complement is -x - 1 (signed) or max - x (unsigned).
            Type::Fixed(f) if f.signed => Range::new(-r(a).hi - 1, -r(a).lo - 1),
            Type::Fixed(f) => Range::new(f.max_raw() as i128 - r(a).hi, f.max_raw() as i128 - r(a).lo),
        },
        Op::Unary(UnaryOp::Sqrt, a) => {
            let (fa, fr) = (fixed(program.ty(a)), fixed(ty));
            let root = |x: i128| {
                if x <= 0 {
                    0
                } else {
                    isqrt(rescale(x, fa.frac_bits as u32, 2 * fr.frac_bits as u32) as u128) as i128
                }
            };
            r(a).map(root).saturate(ty)
        }
        Op::Binary(BinaryOp::Div, ..) => whole,
        Op::Binary(BinaryOp::Min, a, b) => Range::new(r(a).lo.min(r(b).lo), r(a).hi.min(r(b).hi)),
        Op::Binary(BinaryOp::Max, a, b) => Range::new(r(a).lo.max(r(b).lo), r(a).hi.max(r(b).hi)),
        Op::Binary(BinaryOp::And, a, b) => and(r(a), r(b)).map_or(whole, |x| x.intersect(whole)),
        Op::Binary(BinaryOp::Or | BinaryOp::Xor, a, b) if r(a).lo >= 0 && r(b).lo >= 0 => {
            let lo = if matches!(op, Op::Binary(BinaryOp::Or, ..)) { r(a).lo.max(r(b).lo) } else { 0 };
            Range::new(lo, ones_above(r(a).hi.max(r(b).hi)))
        }
        Op::Binary(BinaryOp::Or | BinaryOp::Xor, ..) => whole,
        Op::Shift(ShiftOp::Shr, a, n) => r(a).map(|x| x >> n),
        Op::Binary(BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul, ..)
        | Op::Unary(UnaryOp::Neg | UnaryOp::Abs, _)
        | Op::Convert(_) => exact_with(program, r, op, ty).expect("an exact range").saturate(ty),
        Op::Binary(BinaryOp::AddWrap | BinaryOp::SubWrap | BinaryOp::MulWrap, ..)
        | Op::Shift(ShiftOp::Shl, ..) => exact_with(program, r, op, ty).expect("an exact range").wrap(ty),
    };
    debug_assert!(result.within(whole), "{op:?} gives {result:?}, outside {ty}");
    result
}

fn fixed(ty: Type) -> Fixed {
    ty.fixed().unwrap_or(Fixed { signed: false, int_bits: 1, frac_bits: 0 })
}

/// `x & y`: nonnegative where either is, and never above a nonnegative operand; a
/// negative constant mask only clears bits below the sign, so it lowers a value by at most
/// its complement.
fn and(x: Range, y: Range) -> Option<Range> {
    match (x.lo >= 0, y.lo >= 0) {
        (true, true) => Some(Range::new(0, x.hi.min(y.hi))),
        (true, false) => Some(Range::new(0, x.hi)),
        (false, true) => Some(Range::new(0, y.hi)),
        (false, false) => {
            let mask =
                |m: Range, v: Range| (m.lo == m.hi && m.hi < 0).then(|| Range::new(v.lo - !m.lo, v.hi));
            mask(y, x).or_else(|| mask(x, y))
        }
    }
}

/// For every value, how many of its low bits are known to be zero (up to its width): a
/// multiple of `2^n` whatever the inputs. A product of such a value needs fewer bits, and
/// dividing it by `2^n` is exact.
pub fn low_zeros(program: &Program, ranges: &Ranges) -> SecondaryMap<Value, u32> {
    let mut out: SecondaryMap<Value, u32> = SecondaryMap::default();
    for inst in program.insts.values() {
        let width = inst.ty.width();
        let z = |v: Value| out[v];
        let n = match inst.op {
            Op::Const(raw) => {
                if raw == 0 {
                    width
                } else {
                    raw.trailing_zeros().min(width)
                }
            }
            Op::Binary(BinaryOp::And, a, b) => z(a).max(z(b)),
            Op::Binary(BinaryOp::Or | BinaryOp::Xor | BinaryOp::Min | BinaryOp::Max, a, b) => z(a).min(z(b)),
            Op::Binary(BinaryOp::AddWrap | BinaryOp::SubWrap, a, b) => z(a).min(z(b)),
            Op::Binary(BinaryOp::Add | BinaryOp::Sub, a, b) if fits(program, ranges, &inst.op, inst.ty) => {
                z(a).min(z(b))
            }
            Op::Select(_, a, b) => z(a).min(z(b)),
            Op::Shift(ShiftOp::Shl, a, k) => (z(a) + k as u32).min(width),
            Op::Shift(ShiftOp::Shr, a, k) => z(a).saturating_sub(k as u32),
            // A conversion that cannot saturate moves the binary point: a shift.
            Op::Convert(a) if program.ty(a) != Type::Bool && fits(program, ranges, &inst.op, inst.ty) => {
                let (fa, fr) = (fixed(program.ty(a)).frac_bits as u32, fixed(inst.ty).frac_bits as u32);
                if fr >= fa {
                    (z(a) + (fr - fa)).min(width)
                } else {
                    z(a).saturating_sub(fa - fr)
                }
            }
            _ => 0,
        };
        out.push(if inst.ty == Type::Bool { 0 } else { n });
    }
    out
}
