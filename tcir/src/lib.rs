//! `tcir`: the intermediate representation of T-code texture programs.
//!
//! A [`Program`] is one straight-line block of SSA values. T-code has no loops, and its
//! conditionals disable pixels rather than branch, so control flow is predication: a
//! conditional write is a [`Op::Select`]. Each instruction defines exactly one value,
//! named by its position ([`Value`], printed `v3`).
//!
//! Invariants of a program that passed [`verify::verify`]:
//! - every operand refers to an earlier instruction;
//! - every value has a [`Type`]: `bool`, or a fixed-point format of 1 to 32 bits;
//! - `add`, `sub`, `min`, `max`, `and`, `or`, `xor` (and their wrapping forms), `neg`,
//!   `abs`, `not`, shifts and `select` arms keep one type; `mul`, `div`, `sqrt` and
//!   `convert` may change it; comparisons take two values of one fixed-point type;
//! - constants and parameter defaults lie in their types' ranges, shift amounts below the
//!   width; names of inputs, parameters and outputs are unique.
//!
//! The exact bits of every operation are defined in [`semantics`]; [`interp`] applies that
//! definition to buffers of pixels and is the golden model every backend is compared with.
//! No operation's meaning needs floating point or integers wider than 32 bits.

pub mod cases;
pub mod debug;
pub mod engine;
pub mod entity;
pub mod facts;
pub mod harness;
pub mod interp;
pub mod ir;
pub mod library;
pub mod passes;
pub mod random;
pub mod semantics;
pub mod text;
pub mod types;
pub mod verify;

pub use entity::{EntityRef, PrimaryMap, SecondaryMap};
pub use facts::{Analyzed, Facts};
pub use ir::{BinaryOp, Builder, CmpOp, Inst, Op, Program, ShiftOp, UnaryOp, Value};
pub use types::{Fixed, Type};
pub use verify::Verified;
