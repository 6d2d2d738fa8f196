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
    /// The native backend's quick tier alone (all cores).
    #[cfg(feature = "native")]
    NativeQuick,
    /// The native backend's optimized tier alone (all cores).
    #[cfg(feature = "native")]
    NativeOptimized,
    /// The WGSL backend: a compute shader run through wgpu on the first adapter found (a
    /// GPU, or Mesa's lavapipe on the CPU).
    #[cfg(feature = "wgsl")]
    Wgsl,
    /// The Pixel-Planes 5 backend: IGC commands run on pp5sim, the simulated machine.
    #[cfg(feature = "pp5")]
    Pp5,
}

impl Kind {
    /// Every engine this build has.
    pub const ALL: &'static [Kind] = &[
        Kind::Interp,
        #[cfg(feature = "native")]
        Kind::Native,
        #[cfg(feature = "native")]
        Kind::NativeQuick,
        #[cfg(feature = "native")]
        Kind::NativeOptimized,
        #[cfg(feature = "wgsl")]
        Kind::Wgsl,
        #[cfg(feature = "pp5")]
        Kind::Pp5,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Interp => "interp",
            #[cfg(feature = "native")]
            Kind::Native => "native",
            #[cfg(feature = "native")]
            Kind::NativeQuick => "native-quick",
            #[cfg(feature = "native")]
            Kind::NativeOptimized => "native-optimized",
            #[cfg(feature = "wgsl")]
            Kind::Wgsl => "wgsl",
            #[cfg(feature = "pp5")]
            Kind::Pp5 => "pp5",
        }
    }

    /// The engine named `name`, where this build has it.
    pub fn from_name(name: &str) -> Option<Kind> {
        Kind::ALL.iter().copied().find(|k| k.name() == name)
    }

    /// The engine a render uses by default: the native backend where built.
    pub fn best() -> Kind {
        #[cfg(feature = "native")]
        return Kind::Native;
        #[cfg(not(feature = "native"))]
        Kind::Interp
    }
}

/// Why an engine could not be built for a program.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[cfg(feature = "native")]
    #[error(transparent)]
    Native(#[from] backend_native::CompileError),
    #[cfg(feature = "wgsl")]
    #[error(transparent)]
    Wgsl(#[from] backend_wgsl::GpuError),
    #[cfg(feature = "pp5")]
    #[error(transparent)]
    Pp5(#[from] backend_igc::CompileError),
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
        #[cfg(feature = "native")]
        Kind::NativeQuick | Kind::NativeOptimized => {
            let tier = if kind == Kind::NativeQuick {
                backend_native::Tier::Quick
            } else {
                backend_native::Tier::Optimized
            };
            let analyzed = tcir::Analyzed::optimized(program);
            Box::new(backend_native::compile_with(
                &analyzed,
                backend_native::Options { tier, ..Default::default() },
            )?)
        }
        #[cfg(feature = "wgsl")]
        Kind::Wgsl => Box::new(backend_wgsl::Kernel::compile(&tcir::Analyzed::optimized(program))?),
        #[cfg(feature = "pp5")]
        Kind::Pp5 => {
            let analyzed = tcir::Analyzed::optimized(program);
            Box::new(backend_igc::Pp5::compile(&analyzed, &backend_igc::Options::default())?)
        }
    })
}
