//! Skippable regions: what a condition that holds alike on a whole group of pixels lets a
//! backend jump over.
//!
//! A program is one straight-line block, and its conditionals are selects on per-pixel
//! masks, so every pixel executes every instruction. A machine that runs pixels in groups
//! (the lanes of a SIMD vector, a GPU subgroup) can do better where a mask is the same
//! across its group: once every orbit of a group has escaped, the remaining iterations of
//! a Julia set change nothing. For a `bool` value `cond` and a polarity `when`,
//! [`Analysis::skip`] finds how far past `cond` execution may jump when `cond` is `when`
//! on every pixel of the group, and what each value still read after the jump equals
//! there: a value computed before `cond`, or a constant.
//!
//! The reasoning is substitution forward from `cond`, assuming `cond = when`: `and(false,
//! x)` is false, `select(false, a, b)` is `b`, `x + 0` is `x`, operations on constants
//! are computed by [`crate::semantics`]. Each rewrite is an identity wherever the
//! assumption holds, so a value so reduced has, on every pixel of the group, exactly the
//! bits it would have had; the jump lands at the first instruction from which every value
//! still needed is known that way. A value nothing needs under the assumption (the arm of
//! a select that the condition decides against, and what only it reads) is known to be
//! [`Known::Any`]: the jump may carry any value of its type for it, since whatever reads it
//! from the landing on computes the same result whatever it holds. A backend must then
//! compute safely on arbitrary values there (no trap on a zero divisor that the ranges
//! ruled out). Values that depend on no input (uniform ones) are
//! computed once, before any pixel, and inputs are read wherever they are needed, so
//! neither is ever skipped: both count as known before any condition.

use crate::entity::{self, EntityRef, SecondaryMap};
use crate::ir::{BinaryOp, CmpOp, Op, Program, Value};
use crate::semantics;
use crate::types::Type;

/// What a skipped value equals where the condition holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Known {
    /// This value, computed before the condition (or uniform).
    Value(Value),
    /// This raw value of the skipped value's type.
    Const(i64),
    /// Any value of its type: where the condition holds, nothing the jump lands on reads it
    /// in a way that matters (the arm of a select the condition decides against).
    Any,
}

/// A jump over part of a program, taken where `cond` is `when` on every pixel of a group.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Skip {
    pub cond: Value,
    pub when: bool,
    /// The index of the first instruction executed after the jump (the instruction count:
    /// straight to the outputs). Those between `cond` and it are skipped.
    pub resume: usize,
    /// Every value computed per pixel between `cond` and `resume` and read from `resume` on
    /// (by an instruction or as an output), with what it equals there, in program order.
    pub carried: Vec<(Value, Known)>,
    /// The instructions computed per pixel that the jump passes over.
    pub skipped: usize,
}

/// Which values depend on some input (are computed per pixel); the others are uniform.
pub fn varying(program: &Program) -> SecondaryMap<Value, bool> {
    let mut v: SecondaryMap<Value, bool> = SecondaryMap::default();
    for inst in program.insts.values() {
        let per_pixel = matches!(inst.op, Op::Input(_)) || inst.op.args().iter().any(|&a| v[a]);
        v.push(per_pixel);
    }
    v
}

/// The facts [`Analysis::skip`] needs about a program, computed once.
#[derive(Debug)]
pub struct Analysis<'a> {
    program: &'a Program,
    varying: SecondaryMap<Value, bool>,
    /// The index of each value's last reader: the instruction count for an output, zero for
    /// a value nothing reads (no instruction at index 0 reads anything).
    last_use: SecondaryMap<Value, usize>,
}

impl<'a> Analysis<'a> {
    /// The analysis of `program` (verified).
    pub fn new(program: &'a Program) -> Analysis<'a> {
        let n = program.insts.len();
        let mut last_use = SecondaryMap::with_default(0);
        for (k, inst) in program.insts.iter() {
            for a in inst.op.args() {
                last_use[a] = k.index();
            }
        }
        for o in &program.outputs {
            last_use[o.value] = n;
        }
        Analysis { program, varying: varying(program), last_use }
    }

    pub fn varying(&self) -> &SecondaryMap<Value, bool> {
        &self.varying
    }

    /// Whether `v` is computed per pixel (neither uniform nor an input read).
    fn computed(&self, v: Value) -> bool {
        self.varying[v] && !matches!(self.program.insts[v].op, Op::Input(_))
    }

    /// The longest jump from just after `cond` (a `bool`) where it is `when` on every pixel.
    pub fn skip(&self, cond: Value, when: bool) -> Skip {
        let n = self.program.insts.len();
        let c = cond.index();
        let mut known: SecondaryMap<Value, Option<Known>> = SecondaryMap::with_default(None);
        for q in self.program.insts.keys().skip(c + 1) {
            if self.computed(q) {
                known[q] = self.reduce(&known, cond, when, q);
            }
        }
        let needed = self.needed(&known, cond, when);
        let mut resume = c + 1;
        // The last reader of any value past `cond` that must still be computed: a jump may
        // land only beyond it. A value nothing needs there blocks nothing: the jump carries
        // it as any value.
        let mut blocked = 0;
        for q in c + 1..=n {
            if blocked < q {
                resume = q;
            }
            if q == n || blocked >= n {
                break;
            }
            let q = Value::new(q);
            if self.computed(q) && known[q].is_none() {
                if needed[q] {
                    blocked = blocked.max(self.last_use[q]);
                } else {
                    known[q] = Some(Known::Any);
                }
            }
        }
        let passed = || entity::range(Value::new(c + 1), Value::new(resume));
        let carried = passed()
            .filter(|&v| self.computed(v) && self.last_use[v] >= resume)
            .map(|v| (v, known[v].expect("a jump lands where every read value is known")))
            .collect();
        let skipped = passed().filter(|&v| self.computed(v)).count();
        Skip { cond, when, resume, carried, skipped }
    }

    /// Which values past `cond` the outputs need where it is `when`: an output needs its
    /// value, a needed instruction that must be computed needs its operands, and a select
    /// whose condition the assumption decides needs only the arm it picks. A value `known`
    /// is needed by nothing through it: whatever its operands hold, it computes what it
    /// is known to equal (each reduction is an identity whatever the unknown operands are).
    fn needed(
        &self,
        known: &SecondaryMap<Value, Option<Known>>,
        cond: Value,
        when: bool,
    ) -> SecondaryMap<Value, bool> {
        let p = self.program;
        let mut needed = SecondaryMap::with_default(false);
        for o in &p.outputs {
            needed[o.value] = true;
        }
        let decided = |x: Value| -> Option<bool> {
            if x == cond {
                Some(when)
            } else if let Op::Const(raw) = p.insts[x].op {
                Some(raw != 0)
            } else {
                match known[x] {
                    Some(Known::Const(raw)) if x > cond => Some(raw != 0),
                    _ => None,
                }
            }
        };
        for q in p.insts.keys().skip(cond.index() + 1).rev() {
            if !needed[q] || !self.computed(q) || known[q].is_some() {
                continue;
            }
            let op = &p.insts[q].op;
            let picked = match *op {
                Op::Select(s, a, b) => decided(s).map(|picks_a| if picks_a { a } else { b }),
                _ => None,
            };
            match picked {
                Some(arm) => needed[arm] = true,
                None => op.args().iter().for_each(|&a| needed[a] = true),
            }
        }
        needed
    }

    /// What instruction `q` equals under the assumption, if that is known.
    fn reduce(
        &self,
        known: &SecondaryMap<Value, Option<Known>>,
        cond: Value,
        when: bool,
        q: Value,
    ) -> Option<Known> {
        let p = self.program;
        let k = |x: Value| -> Option<Known> {
            if let Op::Const(raw) = p.insts[x].op {
                Some(Known::Const(raw))
            } else if x == cond {
                Some(Known::Const(when as i64))
            } else if x < cond || !self.computed(x) {
                Some(Known::Value(x))
            } else {
                known[x]
            }
        };
        let konst = |x: Value| match k(x) {
            Some(Known::Const(raw)) => Some(raw),
            _ => None,
        };
        // Two operands known to be the same value.
        let same = |a: Value, b: Value| k(a).filter(|&x| k(b) == Some(x));
        let ty = p.insts[q].ty;
        let t = |x: Value| p.ty(x);
        let op = &p.insts[q].op;
        if matches!(op, Op::Input(_) | Op::Param(_) | Op::Const(_)) {
            unreachable!("not computed per pixel");
        }
        // An operation on constants is computed now, by the definition itself.
        if op.args().iter().all(|&x| konst(x).is_some()) {
            let raw = semantics::eval(p, q, |x| konst(x).expect("a constant"), &[], &[]);
            return Some(Known::Const(raw));
        }
        match *op {
            Op::Select(s, a, b) => match konst(s) {
                Some(r) => k(if r != 0 { a } else { b }),
                None => same(a, b),
            },
            Op::Binary(op, a, b) => {
                let zero = |x: Value| konst(x) == Some(0);
                // `x` in the result's type: the operation's identity gives `x` itself.
                let itself = |x: Value| if t(x) == ty { k(x) } else { None };
                match op {
                    BinaryOp::And if zero(a) || zero(b) => Some(Known::Const(0)),
                    BinaryOp::And | BinaryOp::Or if ty == Type::Bool => {
                        let (absorbing, neutral) = if op == BinaryOp::And { (0, 1) } else { (1, 0) };
                        let (x, y) = (konst(a), konst(b));
                        if x == Some(absorbing) || y == Some(absorbing) {
                            Some(Known::Const(absorbing))
                        } else if x == Some(neutral) {
                            k(b)
                        } else if y == Some(neutral) {
                            k(a)
                        } else {
                            same(a, b)
                        }
                    }
                    BinaryOp::Add | BinaryOp::AddWrap | BinaryOp::Or | BinaryOp::Xor if zero(a) => itself(b),
                    BinaryOp::Add
                    | BinaryOp::AddWrap
                    | BinaryOp::Sub
                    | BinaryOp::SubWrap
                    | BinaryOp::Or
                    | BinaryOp::Xor
                        if zero(b) =>
                    {
                        itself(a)
                    }
                    BinaryOp::Min | BinaryOp::Max | BinaryOp::And | BinaryOp::Or => {
                        same(a, b).and_then(|_| itself(a))
                    }
                    _ => None,
                }
            }
            Op::Cmp(op, a, b) => {
                same(a, b).map(|_| Known::Const(matches!(op, CmpOp::Eq | CmpOp::Le | CmpOp::Ge) as i64))
            }
            Op::Convert(a) if t(a) == ty => k(a),
            _ => None,
        }
    }
}

/// The jumps worth making in `program` (see [`Analysis::choose`]).
pub fn skips(program: &Program, min_skip: usize, spacing: usize) -> Vec<Skip> {
    Analysis::new(program).choose(min_skip, spacing)
}

impl Analysis<'_> {
    /// The jumps worth making, in program order: for conditions a select reads, the longer
    /// of the jumps each allows, kept where it passes over at least `min_skip` instructions
    /// computed per pixel. A condition is tried only where the select that reads it picks,
    /// under it, a value already known before it (what lets anything after it be known),
    /// and only `spacing` instructions or more after the last one tried: each check costs
    /// a test and a branch, and each try a pass over the rest of the program.
    pub fn choose(&self, min_skip: usize, spacing: usize) -> Vec<Skip> {
        let before = |x: Value, c: Value| x < c || !self.computed(x);
        // (condition, polarity) pairs, in program order.
        let mut tries: Vec<(Value, bool)> = self
            .program
            .insts
            .values()
            .filter_map(|inst| match inst.op {
                Op::Select(c, a, b) if self.varying[c] => Some([(c, a), (c, b)]),
                _ => None,
            })
            .flat_map(|[(c, a), (_, b)]| [(before(b, c), (c, false)), (before(a, c), (c, true))])
            .filter_map(|(plausible, t)| plausible.then_some(t))
            .collect();
        tries.sort();
        tries.dedup();
        let mut chosen: Vec<Skip> = Vec::new();
        let mut last: Option<Value> = None;
        let mut i = 0;
        while i < tries.len() {
            let cond = tries[i].0;
            let polarities: Vec<bool> = tries[i..].iter().take_while(|t| t.0 == cond).map(|t| t.1).collect();
            i += polarities.len();
            if last.is_some_and(|l| cond.index() < l.index() + spacing.max(1)) {
                continue;
            }
            last = Some(cond);
            let best = polarities.into_iter().map(|when| self.skip(cond, when)).max_by_key(|s| s.skipped);
            if let Some(best) = best.filter(|s| s.skipped >= min_skip.max(1)) {
                chosen.push(best);
            }
        }
        chosen
    }

    /// The values computed per pixel before instruction `q` and read from `q` on (by an
    /// instruction or as an output), in program order: what must reach a landing at `q`
    /// by every path.
    pub fn live_across(&self, q: usize) -> Vec<Value> {
        self.program.insts.keys().take(q).filter(|&v| self.computed(v) && self.last_use[v] >= q).collect()
    }
}
