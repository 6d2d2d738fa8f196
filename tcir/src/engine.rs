//! The one interface every engine implements: a compiled program run over columns.
//!
//! An engine is made once from a verified program and its facts, then runs any number of
//! times on columns of canonical raw values (one per input, as [`crate::interp`] takes
//! them) with one raw value per parameter, and returns the output columns. The
//! interpreter is an engine too, so renderers, benchmarks and differential tests choose
//! engines by name and compare any two alike.

use crate::interp::{self, InterpError, Outputs};
use crate::types::Type;
use crate::verify::Verified;

/// A canonical raw value as the 32-bit word every engine's buffers hold: its low 32 bits.
/// Every type is at most 32 bits wide, so nothing is lost.
pub fn to_word(raw: i64) -> u32 {
    raw as u32
}

/// The canonical raw value of `ty` (as [`crate::interp`] holds it) that a 32-bit word
/// holds: sign-extended where `ty` is signed, else zero-extended (a `bool` is 0 or 1).
pub fn from_word(word: u32, ty: Type) -> i64 {
    match ty {
        Type::Fixed(f) if f.signed => word as i32 as i64,
        _ => word as i64,
    }
}

/// Why an engine could not run a program on the given columns.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The columns or parameters do not fit the program (the interpreter's own checks).
    #[error(transparent)]
    Columns(#[from] InterpError),
    /// The engine's machinery failed (a device lost, a buffer refused): the engine's own
    /// error, which a caller may downcast.
    #[error("{engine}: {source}")]
    Engine { engine: &'static str, source: Box<dyn std::error::Error + Send + Sync> },
}

impl RunError {
    /// Engine `engine`'s own failure.
    pub fn engine(engine: &'static str, source: impl std::error::Error + Send + Sync + 'static) -> RunError {
        RunError::Engine { engine, source: Box::new(source) }
    }
}

/// What an engine holds at once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capacity {
    /// How many outputs may be added to the engine's program beside its own (what a
    /// divergence search exposes at a time).
    pub extra_outputs: usize,
    /// Pixels one pass of the machine computes; longer runs are split into passes.
    pub pixels_per_pass: usize,
}

impl Capacity {
    /// An engine with no limit of its own.
    pub const UNLIMITED: Capacity = Capacity { extra_outputs: usize::MAX, pixels_per_pass: usize::MAX };
}

/// What compiling for an engine produced that a user may want to read, so that no caller
/// compiles a second time to learn it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Report {
    /// Machine cycles of one pass, and the clock they run at, on an engine that simulates
    /// a machine.
    pub cycles_per_pass: Option<u64>,
    pub clock_hz: Option<u64>,
}

/// A program compiled for one engine.
pub trait Engine: Send + Sync + std::fmt::Debug {
    /// The engine's name, as users choose it (`interp`, `native`).
    fn name(&self) -> &'static str;

    /// The program it runs.
    fn program(&self) -> &Verified;

    /// Runs over `len` pixels: `inputs` holds one column per program input, `params` one
    /// raw value per parameter. Returns one column per output, in the program's order.
    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, RunError>;

    /// What the engine holds at once.
    fn capacity(&self) -> Capacity {
        Capacity::UNLIMITED
    }

    /// What compiling produced that a user may read.
    fn report(&self) -> Report {
        Report::default()
    }
}

/// The reference interpreter as an engine.
#[derive(Clone, Debug)]
pub struct Interp {
    program: Verified,
}

impl Interp {
    pub fn new(program: &Verified) -> Interp {
        Interp { program: program.clone() }
    }
}

impl Engine for Interp {
    fn name(&self) -> &'static str {
        "interp"
    }

    fn program(&self) -> &Verified {
        &self.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, RunError> {
        Ok(interp::run(&self.program, params, inputs, len)?)
    }
}
