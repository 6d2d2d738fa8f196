//! What the analyses know of a program, computed once and shared by every backend.
//!
//! [`Facts::of`] runs each analysis once over a verified program; backends read the tables
//! instead of re-deriving them, so the interpreter's tests of the analyses (every range
//! and known-zero bit checked against computed values on random programs) vouch for what
//! every backend relies on.

use crate::entity::SecondaryMap;
use crate::ir::Value;
use crate::passes::ranges::{self, Range, Ranges};
use crate::passes::skips;
use crate::verify::Verified;

/// The facts of one program, each a table keyed by [`Value`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Facts {
    /// Each value's interval of raw values, over every input and parameter.
    pub ranges: Ranges,
    /// How many of each value's low bits are always zero.
    pub low_zeros: SecondaryMap<Value, u32>,
    /// Whether each value depends on an input (is computed per pixel); the others are the
    /// same for every pixel of a call.
    pub varying: SecondaryMap<Value, bool>,
}

impl Facts {
    /// Runs every analysis over `program`.
    pub fn of(program: &Verified) -> Facts {
        let ranges = ranges::ranges(program);
        let low_zeros = ranges::low_zeros(program, &ranges);
        let varying = skips::varying(program);
        Facts { ranges, low_zeros, varying }
    }

    /// The facts of a program whose instructions are these, renumbered: `map` gives each
    /// old value's new number. Every analysis reads a value's operands, never its
    /// position, so a reordering keeps each value's facts.
    pub fn renumbered(&self, map: impl IntoIterator<Item = (Value, Value)>) -> Facts {
        let mut f = Facts {
            ranges: Ranges::with_default(Range::point(0)),
            low_zeros: SecondaryMap::default(),
            varying: SecondaryMap::default(),
        };
        for (old, new) in map {
            f.ranges[new] = self.ranges[old];
            f.low_zeros[new] = self.low_zeros[old];
            f.varying[new] = self.varying[old];
        }
        f
    }
}

/// A verified program with its facts: what every backend compiles.
#[derive(Clone, Debug)]
pub struct Analyzed {
    pub program: Verified,
    pub facts: Facts,
    /// Whether `program` is the optimizer's output: a backend that derives a variant of
    /// it (parameters bounded) prepares the variant the same way, so a program compiled as
    /// written, to isolate a backend in a test, stays as written.
    pub optimized: bool,
}

impl Analyzed {
    /// `program` as written, analysed.
    pub fn new(program: Verified) -> Analyzed {
        let facts = Facts::of(&program);
        Analyzed { program, facts, optimized: false }
    }

    /// `program` optimized ([`crate::passes::optimize`]), analysed: what a backend compiles
    /// by default.
    pub fn optimized(program: &Verified) -> Analyzed {
        Analyzed { optimized: true, ..Analyzed::new(crate::passes::optimize(program)) }
    }

    /// A program derived from this one (by a pass), prepared the same way.
    pub fn derived(&self, program: Verified) -> Analyzed {
        if self.optimized {
            Analyzed::optimized(&program)
        } else {
            Analyzed::new(program)
        }
    }
}
