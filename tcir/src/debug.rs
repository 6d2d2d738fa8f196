//! Where a program came from: each instruction's source T-code, each parameter's literals.
//!
//! The front end fills these tables; passes carry them to the values they produce, so a
//! backend's listing, a divergence report or an editor's hover can name the source line of
//! any value. Locations are byte ranges in files the table names; turning them into lines
//! is the front end's business (it holds the texts).

use crate::entity::{PrimaryMap, SecondaryMap};
use crate::entity_impl;
use crate::ir::{ParamId, Value};

/// A byte range `start..end` of file `file` (an index into [`DebugInfo::files`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SourceSpan {
    pub file: u32,
    pub start: u32,
    pub end: u32,
}

/// The T-code statement an instruction was lowered from.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Origin {
    /// The T-code's name (`swave`, `add`, `if`).
    pub tcode: String,
    /// The statement itself: in a macro's body where a macro call produced it.
    pub span: SourceSpan,
    /// The macro calls that produced the statement, outermost first: each macro's name and
    /// the call's span.
    pub expansion: Vec<(String, SourceSpan)>,
}

/// A key of [`DebugInfo::origins`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OriginId(u32);
entity_impl!(OriginId);

/// A program's source tables. Empty for a program built without a source (the text form,
/// random programs): every lookup then answers `None`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct DebugInfo {
    /// The source files' names, as diagnostics show them.
    pub files: Vec<String>,
    pub origins: PrimaryMap<OriginId, Origin>,
    /// Each instruction's origin.
    pub insts: SecondaryMap<Value, Option<OriginId>>,
    /// Each parameter's literals: every place in the source that writes its value.
    pub params: SecondaryMap<ParamId, Vec<SourceSpan>>,
}

impl DebugInfo {
    /// The origin of instruction `v`, where known.
    pub fn origin(&self, v: Value) -> Option<&Origin> {
        self.insts[v].map(|id| &self.origins[id])
    }

    /// Records an origin and returns its id.
    pub fn add_origin(&mut self, origin: Origin) -> OriginId {
        self.origins.push(origin)
    }

    /// The tables of a program rebuilt from this one: `map` gives, for each old value, the
    /// new value that computes it (if any). A new value takes the origin of the first old
    /// value mapped to it; parameters keep theirs.
    pub fn carried(&self, map: impl IntoIterator<Item = (Value, Value)>) -> DebugInfo {
        let mut insts: SecondaryMap<Value, Option<OriginId>> = SecondaryMap::default();
        if !self.origins.is_empty() {
            for (old, new) in map {
                if insts[new].is_none() {
                    insts[new] = self.insts[old];
                }
            }
        }
        DebugInfo {
            files: self.files.clone(),
            origins: self.origins.clone(),
            insts,
            params: self.params.clone(),
        }
    }

    /// Gives the instructions `new` of a program being rebuilt (those made while
    /// rebuilding one old instruction, whose origin is `from`) that origin, where they have
    /// none yet.
    pub fn inherit(&mut self, from: Option<OriginId>, new: impl Iterator<Item = Value>) {
        if from.is_none() {
            return;
        }
        for v in new {
            if self.insts[v].is_none() {
                self.insts[v] = from;
            }
        }
    }
}
