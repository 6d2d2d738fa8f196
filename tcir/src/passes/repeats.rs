//! Values that depend on only some of a program's inputs, gathered so that a backend can
//! reuse them where those inputs repeat.
//!
//! A frame's pixels arrive in raster order, and many inputs repeat from one pixel to the
//! next: along a row of a flat, screen-aligned surface V and D stay the same, and Time is one
//! value for the whole frame. A value that depends on nothing but inputs which have not
//! changed since the pixels a kernel computed last is what it was then. [`arrange`] orders a
//! program so that the values depending on exactly the same proper subset of its inputs form
//! one contiguous stretch, the stretches before everything else: a backend that keeps each
//! stretch's results from one iteration of its loop to the next can test whether the
//! stretch's inputs repeat and, where they do, go past it.

use crate::entity::{self, EntityRef, SecondaryMap};
use crate::ir::{InputId, Op, Value};
use crate::verify::Verified;

/// A stretch of an arranged program: the values that depend on exactly `inputs`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Stretch {
    /// The inputs its values depend on, in order: all of them, and no others. Never every
    /// input the program reads.
    pub inputs: Vec<InputId>,
    /// Its instructions: the positions `start..end` of the arranged program.
    pub start: usize,
    pub end: usize,
    /// Its values read after it, by an instruction or as an output, in order: what a
    /// backend keeps to reuse.
    pub carried: Vec<Value>,
}

/// A program in the order [`arrange`] gives it, and its stretches in that order.
#[derive(Clone, Debug)]
pub struct Arranged {
    pub program: Verified,
    pub stretches: Vec<Stretch>,
    /// Where each instruction of `program` was in the program arranged: `from[new]` is its
    /// old value.
    pub from: SecondaryMap<Value, Value>,
}

/// `program` (verified), reordered: first the values computed once for all pixels and the
/// input reads, then one stretch for each proper subset of the inputs that some values
/// depend on exactly, fewest inputs first, then the values that depend on every input the
/// program reads. Within each part the instructions keep their order, so every operand is
/// still defined before its use (a value depends on the inputs of its operands, a subset of
/// its own). The outputs are the same values, renumbered.
///
/// A program that reads one input, or more than 64, has no stretches and keeps its order.
pub fn arrange(program: &Verified) -> Arranged {
    let n = program.insts.len();
    let unchanged = || Arranged::as_written(program);
    if program.inputs.len() > 64 {
        return unchanged();
    }
    // Each value's inputs, as a bit set.
    let mut deps: SecondaryMap<Value, u64> = SecondaryMap::with_default(0);
    for (k, inst) in program.insts.iter() {
        deps[k] = match inst.op {
            Op::Input(id) => 1 << id.index(),
            _ => inst.op.args().iter().fold(0, |acc, &a| acc | deps[a]),
        };
    }
    let all = deps.values().fold(0, |acc, &d| acc | d);
    // Where each value goes: 0 for the uniform values and the input reads (available to
    // every pixel from the start), then the subsets (fewest inputs first), then `u64::MAX`
    // for the values of every input.
    let class = |k: Value| -> u64 {
        let d = deps[k];
        if d == 0 || matches!(program.insts[k].op, Op::Input(_)) {
            0
        } else if d == all {
            u64::MAX
        } else {
            (u64::from(d.count_ones()) << 56) | d
        }
    };
    // `order[new]` is the old value that goes to `new`.
    let mut order: Vec<Value> = program.insts.keys().collect();
    order.sort_by_key(|&k| class(k));
    if !order.iter().any(|&k| class(k) != 0 && class(k) != u64::MAX) {
        return unchanged();
    }
    let from: SecondaryMap<Value, Value> = SecondaryMap::from_vec(order, Value::from_u32(0));
    let mut renumbered: SecondaryMap<Value, Value> = SecondaryMap::with_default(Value::from_u32(0));
    for (new, &old) in from.iter() {
        renumbered[old] = new;
    }
    let mut arranged = program.program().clone();
    arranged.debug = program.debug.carried(from.values().map(|&old| (old, renumbered[old])));
    arranged.insts = from
        .values()
        .map(|&old| {
            let mut inst = program.insts[old].clone();
            inst.op.map_args(|a| renumbered[a]);
            inst
        })
        .collect();
    for o in &mut arranged.outputs {
        o.value = renumbered[o.value];
    }
    // The stretches, and what is read after each.
    let mut last_read: SecondaryMap<Value, usize> = SecondaryMap::with_default(0);
    for (k, inst) in arranged.insts.iter() {
        for a in inst.op.args() {
            last_read[a] = k.index();
        }
    }
    for o in &arranged.outputs {
        last_read[o.value] = n;
    }
    let order = from.as_slice();
    let mut stretches: Vec<Stretch> = Vec::new();
    let mut k = 0;
    while k < n {
        let c = class(order[k]);
        let end = (k..n).find(|&q| class(order[q]) != c).unwrap_or(n);
        if c != 0 && c != u64::MAX {
            let d = deps[order[k]];
            stretches.push(Stretch {
                inputs: program.inputs.keys().filter(|i| d >> i.index() & 1 == 1).collect(),
                start: k,
                end,
                carried: entity::range(Value::new(k), Value::new(end))
                    .filter(|&q| last_read[q] >= end)
                    .collect(),
            });
        }
        k = end;
    }
    Arranged { program: Verified::by_pass(arranged), stretches, from }
}

impl Arranged {
    /// `program` in its own order, with no stretches.
    pub fn as_written(program: &Verified) -> Arranged {
        let from = SecondaryMap::from_vec(program.insts.keys().collect(), Value::from_u32(0));
        Arranged { program: program.clone(), stretches: Vec::new(), from }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arranged_random_programs_compute_the_same_outputs() {
        use crate::random::{self, Rng, Shape};
        let mut with_stretches = 0;
        for seed in 0..400 {
            let mut rng = Rng::new(seed);
            let p = random::program(&mut rng, Shape { inputs: 3, params: 1, insts: 40, outputs: 3 });
            let a = arrange(&p);
            crate::verify::verify(&a.program).unwrap_or_else(|e| panic!("seed {seed}: {e:?}\n{}", a.program));
            if !a.stretches.is_empty() {
                with_stretches += 1;
            }
            for s in &a.stretches {
                assert!(s.start < s.end && s.end <= a.program.insts.len(), "seed {seed}");
                assert!(!s.inputs.is_empty() && s.inputs.len() < p.inputs.len(), "seed {seed}");
            }
            let len = 9;
            let cols = random::inputs(&mut rng, &p, len);
            let params = random::params(&mut rng, &p);
            let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
            let want = crate::interp::run(&p, &params, &refs, len).expect("runs");
            let got = crate::interp::run(&a.program, &params, &refs, len).expect("runs");
            assert_eq!(got, want, "seed {seed}");
        }
        assert!(with_stretches > 200, "{with_stretches}");
    }
}
