//! Engines by name: each backend the build has, behind one interface
//! ([`tcir::engine::Engine`]).

use tcir::engine::{Engine, Interp};
use tcir::Verified;

/// An engine a user can choose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// The reference interpreter, running the program as written.
    Interp,
    /// The native backend: Cranelift kernels over all cores, the quick tier until the
    /// optimized one is compiled (both give the interpreter's bits).
    #[cfg(feature = "native")]
    Native,
}

impl Kind {
    /// Every engine this build has.
    pub const ALL: &'static [Kind] = &[
        Kind::Interp,
        #[cfg(feature = "native")]
        Kind::Native,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Interp => "interp",
            #[cfg(feature = "native")]
            Kind::Native => "native",
        }
    }

    /// The engine named `name`, where this build has it.
    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// The fastest engine this build has.
    pub fn best() -> Kind {
        *Kind::ALL.last().expect("the interpreter is always built")
    }
}

/// Why an engine could not be built for a program.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[cfg(feature = "native")]
    #[error(transparent)]
    Native(#[from] backend_native::CompileError),
}

/// Compiles `program` for the engine `kind`. Backends compile its optimized form, with
/// the facts computed once; the interpreter runs it as written.
pub fn build(kind: Kind, program: &Verified) -> Result<Box<dyn Engine>, EngineError> {
    Ok(match kind {
        Kind::Interp => Box::new(Interp::new(program)),
        #[cfg(feature = "native")]
        Kind::Native => {
            let analyzed = tcir::Analyzed::optimized(program);
            Box::new(backend_native::TieredKernel::compile(&analyzed)?)
        }
    })
}
