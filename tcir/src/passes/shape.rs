//! Shaping: the order a backend's loop computes a program in, and what it may go past.
//!
//! Two things make a loop over pixels skip work without changing a bit: values of inputs
//! that repeat from one iteration to the next ([`repeats`]: V along a row) can be reused,
//! and parts of the program that a condition holding alike on every pixel of an iteration
//! leaves unchanged ([`skips`]: an escaped Julia orbit) can be jumped over. Gathering the
//! values of some inputs into stretches moves values out of the parts a condition chooses
//! between, so the two compete; [`shape`] weighs them with the backend's own cost of each
//! operation and returns the order and the shortcuts every backend with such a loop shares.

use super::repeats::{self, Arranged, Stretch};
use super::skips::{self, Skip};
use crate::entity::EntityRef;
use crate::facts::Facts;
use crate::ir::Op;
use crate::verify::Verified;

/// What a backend's loop pays, in its own units.
#[derive(Clone, Copy)]
pub struct Costs<'a> {
    /// The cost of computing one instruction (for one step of the loop).
    pub op: &'a dyn Fn(&Op) -> usize,
    /// The fewest computed instructions a jump must pass over to be worth its test.
    pub min_skip: usize,
    /// The least cost a reused stretch must have, beyond `per_kept` for each value it
    /// keeps, to be worth the test of its inputs and the stores and loads of what it keeps.
    pub min_reuse: usize,
    pub per_kept: usize,
}

impl std::fmt::Debug for Costs<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Costs")
            .field("min_skip", &self.min_skip)
            .field("min_reuse", &self.min_reuse)
            .field("per_kept", &self.per_kept)
            .finish_non_exhaustive()
    }
}

/// A program shaped for a loop: its order, its facts in that order, the stretches worth
/// reusing and the jumps worth taking.
#[derive(Clone, Debug)]
pub struct Shaped {
    pub program: Verified,
    pub facts: Facts,
    /// Stretches of values of some of the inputs to reuse where those repeat.
    pub reused: Vec<Stretch>,
    /// Jumps over what a uniform condition leaves unchanged; none crosses a reused stretch.
    pub jumps: Vec<Skip>,
}

/// Shapes `program` (whose facts are `facts`). A jump stays within one reused stretch or
/// outside them all (a stretch's values are defined where it ends, on both its paths), so a
/// jump that would cross one is left out; where the program as written has jumps that pass
/// over more than those left, or where no stretch is worth its test, the program keeps its
/// own order and no stretch is reused.
pub fn shape(program: &Verified, facts: &Facts, costs: Costs<'_>) -> Shaped {
    let spacing = program.insts.len() / 16;
    let crosses = |j: &Skip, s: &Stretch| {
        let (a, b) = (j.cond.index(), j.resume);
        (a < s.start && s.start < b) || (a < s.end && s.end < b)
    };
    let worth = |a: &Arranged| -> Vec<Stretch> {
        a.stretches
            .iter()
            .filter(|s| {
                let w: usize =
                    a.program.insts.as_slice()[s.start..s.end].iter().map(|i| (costs.op)(&i.op)).sum();
                w >= costs.min_reuse + costs.per_kept * s.carried.len()
            })
            .cloned()
            .collect()
    };
    let mut arranged = repeats::arrange(program);
    let mut reused = worth(&arranged);
    let mut jumps: Vec<Skip> = skips::Analysis::new(&arranged.program)
        .choose(costs.min_skip, spacing)
        .into_iter()
        .filter(|j| !reused.iter().any(|s| crosses(j, s)))
        .collect();
    if !arranged.stretches.is_empty() {
        let as_written = skips::Analysis::new(program).choose(costs.min_skip, spacing);
        let skipped = |js: &[Skip]| js.iter().map(|j| j.skipped).sum::<usize>();
        if reused.is_empty() || skipped(&jumps) < skipped(&as_written) {
            arranged = Arranged::as_written(program);
            reused = Vec::new();
            jumps = as_written;
        }
    }
    let facts = facts.renumbered(arranged.from.iter().map(|(new, &old)| (old, new)));
    Shaped { program: arranged.program, facts, reused, jumps }
}
