//! The optimizer: one forward pass of folding, simplification by ranges and value
//! numbering, then dead-code elimination.
//!
//! Every rewrite keeps each output's bits for every input and parameter value (tested
//! against the interpreter on random programs and on the stdlib):
//! - operations on constants are computed now, by [`crate::semantics`] itself;
//! - identities: `x + 0`, `x * 1` (same format), `x | 0`, `x & -1`, `min(x, x)`, a select
//!   whose arms agree or whose condition is constant, a shift by zero, a conversion to the
//!   same type;
//! - by [`ranges`](super::ranges): a saturating `add`, `sub` or `mul` whose exact result
//!   always fits becomes its wrapping form (the same bits, and cheaper on every machine);
//!   a `min`/`max` that cannot bind, an `abs` of a nonnegative value and a comparison
//!   the ranges decide disappear;
//! - value numbering: an operation already computed on the same operands (commutative
//!   operands in a canonical order) is that value. The T-code library's generators repeat
//!   lattice hashes and masks between corners and octaves, so this removes a large share;
//! - finally only what an output needs is kept.
//!
//! Inputs and parameters are kept as declared, so a program's interface does not change.

use super::ranges::{self, Range, Ranges};
use crate::entity::{self, PrimaryMap, SecondaryMap};
use crate::ir::{BinaryOp, CmpOp, Inst, Op, Output, Program, UnaryOp, Value};
use crate::semantics;
use crate::types::Type;
use crate::verify::Verified;
use std::collections::HashMap;

/// The optimized form of `program`, with the same outputs bit for bit. Each instruction
/// keeps the origin of the first source instruction it computes.
pub fn optimize(program: &Verified) -> Verified {
    let mut o = Optimizer {
        out: Program {
            name: program.name.clone(),
            inputs: program.inputs.clone(),
            params: program.params.clone(),
            insts: PrimaryMap::with_capacity(program.insts.len()),
            outputs: Vec::new(),
            debug: Default::default(),
        },
        ranges: Ranges::with_default(Range::point(0)),
        seen: HashMap::new(),
    };
    let mut debug = program.debug.carried([]);
    let mut map: SecondaryMap<Value, Value> = SecondaryMap::with_default(Value::from_u32(u32::MAX));
    for (k, inst) in program.insts.iter() {
        let mut op = inst.op.clone();
        op.map_args(|v| map[v]);
        let before = o.out.insts.next_key();
        let v = match o.simplify(op, inst.ty) {
            Ok(v) => v,
            Err(op) => o.intern(op, inst.ty),
        };
        // What this instruction made (its value, and any it needed on the way) is its own.
        debug.inherit(program.debug.insts[k], entity::range(before, o.out.insts.next_key()));
        map[k] = v;
    }
    o.out.outputs =
        program.outputs.iter().map(|out| Output { name: out.name.clone(), value: map[out.value] }).collect();
    o.out.debug = debug;
    Verified::by_pass(dead_code(o.out))
}

struct Optimizer {
    out: Program,
    ranges: Ranges,
    seen: HashMap<Inst, Value>,
}

fn commutative(op: BinaryOp) -> bool {
    // Every operation named, so that a new one is a compile error here, not a silent
    // swap of its operands.
    match op {
        BinaryOp::Add
        | BinaryOp::AddWrap
        | BinaryOp::Mul
        | BinaryOp::MulWrap
        | BinaryOp::Min
        | BinaryOp::Max
        | BinaryOp::And
        | BinaryOp::Or
        | BinaryOp::Xor => true,
        BinaryOp::Sub | BinaryOp::SubWrap | BinaryOp::Div => false,
    }
}

impl Optimizer {
    /// The value `op` (of type `ty`) computes, with its ranges, defined once.
    fn intern(&mut self, op: Op, ty: Type) -> Value {
        let inst = Inst { op, ty };
        if let Some(&v) = self.seen.get(&inst) {
            return v;
        }
        let r = ranges::range_of(&self.out, &self.ranges, &inst.op, ty);
        let v = self.out.insts.push(inst.clone());
        self.ranges.push(r);
        self.seen.insert(inst, v);
        v
    }

    fn constant(&mut self, ty: Type, raw: i64) -> Value {
        self.intern(Op::Const(raw), ty)
    }

    fn ty(&self, v: Value) -> Type {
        self.out.ty(v)
    }

    fn range(&self, v: Value) -> Range {
        self.ranges[v]
    }

    fn const_of(&self, v: Value) -> Option<i64> {
        match self.out.insts[v].op {
            Op::Const(raw) => Some(raw),
            _ => None,
        }
    }

    fn is_const(&self, v: Value, raw: i64) -> bool {
        self.const_of(v) == Some(raw)
    }

    /// An existing value equal to `op`, or the operation to define (possibly rewritten).
    fn simplify(&mut self, op: Op, ty: Type) -> Result<Value, Op> {
        if let Some(raw) = self.fold(&op, ty) {
            return Ok(self.constant(ty, raw));
        }
        // A value its operands' ranges pin to one raw value is that constant (a product by
        // a zero weight, a sum of a value and its opposite bound).
        if !matches!(op, Op::Input(_) | Op::Param(_) | Op::Const(_)) {
            let r = ranges::range_of(&self.out, &self.ranges, &op, ty);
            if r.lo == r.hi {
                return Ok(self.constant(ty, r.lo as i64));
            }
        }
        let r = |v: Value| self.ranges[v];
        match op {
            Op::Select(c, a, b) => {
                if a == b {
                    return Ok(a);
                }
                if let Some(k) = self.const_of(c) {
                    return Ok(if k != 0 { a } else { b });
                }
                if ty == Type::Bool && self.is_const(a, 1) && self.is_const(b, 0) {
                    return Ok(c);
                }
                Err(op)
            }
            Op::Convert(a) if self.ty(a) == ty => Ok(a),
            Op::Shift(_, a, 0) => Ok(a),
            Op::Unary(UnaryOp::Abs, a) if r(a).lo >= 0 => Ok(a),
            Op::Cmp(cmp, a, b) => match decide(cmp, r(a), r(b)) {
                Some(k) => Ok(self.constant(Type::Bool, k as i64)),
                None if matches!(cmp, CmpOp::Eq | CmpOp::Ne) && a > b => Err(Op::Cmp(cmp, b, a)),
                None => Err(op),
            },
            Op::Binary(bop, a, b) => self.binary(bop, a, b, ty),
            _ => Err(op),
        }
    }

    fn binary(&mut self, op: BinaryOp, a: Value, b: Value, ty: Type) -> Result<Value, Op> {
        let (ra, rb) = (self.range(a), self.range(b));
        let zero = |s: &Self, v: Value| s.is_const(v, 0);
        match op {
            BinaryOp::Add | BinaryOp::AddWrap | BinaryOp::Or | BinaryOp::Xor if zero(self, b) => {
                return Ok(a)
            }
            BinaryOp::Add | BinaryOp::AddWrap | BinaryOp::Or | BinaryOp::Xor if zero(self, a) => {
                return Ok(b)
            }
            BinaryOp::Sub | BinaryOp::SubWrap if zero(self, b) => return Ok(a),
            BinaryOp::Min | BinaryOp::Max | BinaryOp::And | BinaryOp::Or if a == b => return Ok(a),
            BinaryOp::Min if ra.hi <= rb.lo => return Ok(a),
            BinaryOp::Min if rb.hi <= ra.lo => return Ok(b),
            BinaryOp::Max if ra.lo >= rb.hi => return Ok(a),
            BinaryOp::Max if rb.lo >= ra.hi => return Ok(b),
            BinaryOp::And if covers(rb, ra) => return Ok(a),
            BinaryOp::And if covers(ra, rb) => return Ok(b),
            BinaryOp::Mul | BinaryOp::MulWrap => {
                if let Some(v) = self.times_one(a, b, ty).or_else(|| self.times_one(b, a, ty)) {
                    return Ok(v);
                }
            }
            _ => {}
        }
        let op = if ranges::fits(&self.out, &self.ranges, &Op::Binary(op, a, b), ty) {
            match op {
                BinaryOp::Add => BinaryOp::AddWrap,
                BinaryOp::Sub => BinaryOp::SubWrap,
                BinaryOp::Mul => BinaryOp::MulWrap,
                other => other,
            }
        } else {
            op
        };
        let (a, b) = if commutative(op) && a > b { (b, a) } else { (a, b) };
        Err(Op::Binary(op, a, b))
    }

    /// `x` where `x * one` is exactly `x`: the constant is one in its format and the
    /// result keeps `x`'s format.
    fn times_one(&self, x: Value, one: Value, ty: Type) -> Option<Value> {
        let f = self.ty(one).fixed()?;
        (self.ty(x) == ty && f.frac_bits < 32 && self.is_const(one, 1i64 << f.frac_bits)).then_some(x)
    }

    /// The raw result of `op` where every operand is a constant.
    fn fold(&self, op: &Op, ty: Type) -> Option<i64> {
        let k = |v: Value| self.const_of(v);
        let t = |v: Value| self.ty(v);
        Some(match *op {
            Op::Input(_) | Op::Param(_) | Op::Const(_) => return None,
            Op::Unary(u, a) => semantics::unary(u, k(a)?, t(a), ty),
            Op::Binary(b, x, y) => semantics::binary(b, k(x)?, k(y)?, t(x), t(y), ty),
            Op::Shift(s, a, n) => semantics::shift(s, k(a)?, n, ty),
            Op::Cmp(c, a, b) => semantics::cmp(c, k(a)?, k(b)?),
            Op::Select(c, a, b) => {
                if k(c)? != 0 {
                    k(a)?
                } else {
                    k(b)?
                }
            }
            Op::Convert(a) => semantics::convert(k(a)?, t(a), ty),
        })
    }
}

/// Whether `mask & x` is `x` for every `x` in `values`: the mask is a constant holding
/// every bit a value of the range can have set.
fn covers(mask: Range, values: Range) -> bool {
    if mask.lo != mask.hi {
        return false;
    }
    let m = mask.lo;
    if m == -1 {
        return true;
    }
    values.lo >= 0 && {
        let bits = 128 - values.hi.leading_zeros();
        let low = if bits >= 127 { -1 } else { (1i128 << bits) - 1 };
        m & low == low
    }
}

/// A comparison the ranges of its operands decide.
fn decide(op: CmpOp, a: Range, b: Range) -> Option<bool> {
    let lt = if a.hi < b.lo {
        Some(true)
    } else if a.lo >= b.hi {
        Some(false)
    } else {
        None
    };
    let gt = if a.lo > b.hi {
        Some(true)
    } else if a.hi <= b.lo {
        Some(false)
    } else {
        None
    };
    let disjoint = a.hi < b.lo || b.hi < a.lo;
    let same_point = a.lo == a.hi && a == b;
    let eq = if disjoint {
        Some(false)
    } else if same_point {
        Some(true)
    } else {
        None
    };
    match op {
        CmpOp::Lt => lt,
        CmpOp::Ge => lt.map(|x| !x),
        CmpOp::Gt => gt,
        CmpOp::Le => gt.map(|x| !x),
        CmpOp::Eq => eq,
        CmpOp::Ne => eq.map(|x| !x),
    }
}

/// Keeps only the instructions some output needs, renumbered in order (inputs and
/// parameters stay declared, so the program's interface is unchanged).
pub(crate) fn dead_code(mut p: Program) -> Program {
    let mut live: SecondaryMap<Value, bool> = SecondaryMap::with_default(false);
    for o in &p.outputs {
        live[o.value] = true;
    }
    for (v, inst) in p.insts.iter().rev() {
        if live[v] {
            for a in inst.op.args() {
                live[a] = true;
            }
        }
    }
    let mut new_index: SecondaryMap<Value, Value> = SecondaryMap::with_default(Value::from_u32(u32::MAX));
    let mut insts = PrimaryMap::with_capacity(p.insts.len());
    let mut kept = Vec::with_capacity(p.insts.len());
    for (v, mut inst) in std::mem::take(&mut p.insts).into_iter() {
        if live[v] {
            inst.op.map_args(|a| new_index[a]);
            new_index[v] = insts.push(inst);
            kept.push((v, new_index[v]));
        }
    }
    p.debug = p.debug.carried(kept);
    p.insts = insts;
    for o in &mut p.outputs {
        o.value = new_index[o.value];
    }
    p
}
