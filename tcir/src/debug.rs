//! Where a program came from: each instruction's source T-code, each parameter's literals.
//!
//! The front end fills these tables; passes carry them to the values they produce, so a
//! backend's listing, a divergence report or an editor's hover can name the source line of
//! any value. Locations are byte ranges in files the table names; turning them into lines
//! is the front end's business (it holds the texts).

use crate::entity::SecondaryMap;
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

/// An index into [`DebugInfo::origins`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OriginId(pub u32);

/// A program's source tables. Empty for a program built without a source (the text form,
/// random programs): every lookup then answers `None`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct DebugInfo {
    /// The source files' names, as diagnostics show them.
    pub files: Vec<String>,
    pub origins: Vec<Origin>,
    /// Each instruction's origin.
    pub insts: SecondaryMap<Value, Option<OriginId>>,
    /// Each parameter's literals: every place in the source that writes its value.
    pub params: SecondaryMap<ParamId, Vec<SourceSpan>>,
}

impl DebugInfo {
    /// The origin of instruction `v`, where known.
    pub fn origin(&self, v: Value) -> Option<&Origin> {
        self.insts[v].map(|id| &self.origins[id.0 as usize])
    }

    /// Records an origin and returns its id.
    pub fn add_origin(&mut self, origin: Origin) -> OriginId {
        self.origins.push(origin);
        OriginId(self.origins.len() as u32 - 1)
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

    /// Gives instructions `range` of a program being rebuilt (those made while rebuilding
    /// one old instruction, whose origin is `from`) that origin, where they have none yet.
    pub fn inherit(&mut self, from: Option<OriginId>, range: std::ops::Range<usize>) {
        if from.is_none() {
            return;
        }
        for i in range {
            let v = Value(i as u32);
            if self.insts[v].is_none() {
                self.insts[v] = from;
            }
        }
    }
}
