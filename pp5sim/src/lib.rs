//! `pp5sim`: a model of the Pixel-Planes 5 Renderer and a fast simulator of it.
//!
//! - [`command`]: IGC commands (arithmetic on fields of pixel memory), their listing, and
//!   their expansion into micro-instructions.
//! - [`isa`]: the micro-instruction set at bit level, its timing model, and the textual
//!   listing format (parse and print round-trip).
//! - [`sim`]: the bit-sliced simulator, one renderer or a whole frame of them.
//! - [`reference`](mod@reference): a per-processor simulator, obviously correct, for differential tests.
//! - [`routines`]: bit-serial arithmetic (add, multiply, divide, square root, compare,
//!   table lookup, nested conditionals) as instruction sequences, with their costs.
//!
//! `docs/pp5.md` states what is documented about the machine and what is inferred.

pub mod command;
mod dispatch;
pub mod isa;
pub mod reference;
pub mod routines;
pub mod sim;

pub use isa::{Dst, Instr, Line, Listing, Src, Timing};
