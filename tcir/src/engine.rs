//! The one interface every engine implements: a compiled program run over columns.
//!
//! An engine is made once from a verified program and its facts, then runs any number of
//! times on columns of canonical raw values (one per input, as [`crate::interp`] takes
//! them) with one raw value per parameter, and returns the output columns. The
//! interpreter is an engine too, so renderers, benchmarks and differential tests choose
//! engines by name and compare any two alike.
//!
//! A renderer that keeps its columns as the 32-bit words engines compute in
//! ([`Engine::run_words`]) skips the conversions to and from canonical values: an engine
//! whose buffers are words runs on them in place.

use crate::interp::{self, InterpError, Outputs};
use crate::ir::Program;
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

/// Whether every 32-bit word is a value of `ty` (as [`from_word`] reads it): true of the
/// 32-bit-wide types, whose columns need no range check.
pub fn every_word_fits(ty: Type) -> bool {
    ty.max_raw() - ty.min_raw() == i64::from(u32::MAX)
}

/// Checks the word columns of a run ([`Engine::run_words`]): one column of `len` words per
/// input, each a value of its input's type, one column of `len` per output, and the
/// parameters as [`interp::check_params`] does.
pub fn check_words(
    program: &Program,
    params: &[i64],
    inputs: &[&[u32]],
    outputs: &[&mut [u32]],
    len: usize,
) -> Result<(), InterpError> {
    // A word of a 32-bit-wide type is always one of its values: no pass over its column.
    interp::check_inputs(program, inputs, len, |w, ty| (!every_word_fits(ty)).then(|| from_word(w, ty)))?;
    if outputs.len() != program.outputs.len() {
        return Err(InterpError::OutputCount { expected: program.outputs.len(), given: outputs.len() });
    }
    for (output, column) in program.outputs.iter().zip(outputs) {
        if column.len() != len {
            return Err(InterpError::OutputLength {
                name: output.name.clone(),
                expected: len,
                given: column.len(),
            });
        }
    }
    interp::check_params(program, params)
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

    /// [`Engine::run`] on 32-bit words ([`to_word`]) into caller-owned columns: `inputs`
    /// one column of `len` words per input, `outputs` one of `len` per output, in the
    /// program's order; checked as [`check_words`] does. The same bits as `run`. This
    /// default converts the columns and calls `run`; engines whose buffers hold words
    /// override it to run on them in place.
    fn run_words(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        len: usize,
    ) -> Result<(), RunError> {
        let program: &Program = self.program();
        check_words(program, params, inputs, outputs, len)?;
        let columns: Vec<Vec<i64>> = program
            .inputs
            .values()
            .zip(inputs)
            .map(|(input, c)| c.iter().map(|&w| from_word(w, input.ty)).collect())
            .collect();
        let refs: Vec<&[i64]> = columns.iter().map(Vec::as_slice).collect();
        let out = self.run(params, &refs, len)?;
        for (column, words) in out.columns.iter().zip(outputs.iter_mut()) {
            for (w, &raw) in words.iter_mut().zip(column) {
                *w = to_word(raw);
            }
        }
        Ok(())
    }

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
