//! The one interface every engine implements: a compiled program run over columns.
//!
//! An engine is made once from a verified program and its facts, then runs any number of
//! times on columns of canonical raw values (one per input, as [`crate::interp`] takes
//! them) with one raw value per parameter, and returns the output columns. The
//! interpreter is an engine too, so renderers, benchmarks and differential tests choose
//! engines by name and compare any two alike.

use crate::interp::{self, InterpError, Outputs};
use crate::verify::Verified;

/// Why an engine could not run a program on the given columns.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The columns or parameters do not fit the program (the interpreter's own checks).
    #[error(transparent)]
    Columns(#[from] InterpError),
    /// The engine's machinery failed (a device lost, a buffer refused).
    #[error("{engine}: {message}")]
    Engine { engine: &'static str, message: String },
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
