//! Tiered compilation: a kernel that runs at once and gets faster while it runs.

use crate::{compile_with, CompileError, Kernel, Options, Tier};
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;
use tcir::Analyzed;

/// A program compiled twice: the quick tier before [`TieredKernel::compile`] returns (a few
/// milliseconds), the optimized tier on a background thread. [`TieredKernel::current`] is
/// the optimized kernel from the moment it is ready and the quick one until then; both
/// compute the same bits, so a renderer may switch between frames, or between the passes
/// of one frame, and an edited texture shows as soon as the quick tier is built.
#[derive(Debug)]
pub struct TieredKernel {
    quick: Kernel,
    optimized: Arc<OnceLock<Result<Kernel, CompileError>>>,
    /// The thread compiling the optimized tier, until it is joined. Dropping the kernel
    /// does not wait for it: a texture being edited is replaced by a new kernel at each
    /// change, and the old one's background compilation finishes (and frees its code) on
    /// its own.
    worker: Mutex<Option<JoinHandle<()>>>,
}

impl TieredKernel {
    /// Compiles the quick tier, and starts compiling the optimized one in the background.
    /// Errors are the quick tier's.
    pub fn compile(program: &Analyzed) -> Result<TieredKernel, CompileError> {
        let quick = compile_with(program, Options { tier: Tier::Quick, ..Options::default() })?;
        let optimized = Arc::new(OnceLock::new());
        let slot = Arc::clone(&optimized);
        let owned = program.clone();
        let spawned = std::thread::Builder::new().name("tier-up".into()).spawn(move || {
            let _ = slot.set(compile_with(&owned, Options::default()));
        });
        let worker = match spawned {
            Ok(handle) => Some(handle),
            Err(_) => {
                // No thread to be had: compile the optimized tier here instead.
                let _ = optimized.set(compile_with(program, Options::default()));
                None
            }
        };
        Ok(TieredKernel { quick, optimized, worker: Mutex::new(worker) })
    }

    /// The fastest kernel compiled so far.
    pub fn current(&self) -> &Kernel {
        match self.optimized.get() {
            Some(Ok(k)) => k,
            _ => &self.quick,
        }
    }

    /// The quick tier's kernel.
    pub fn quick(&self) -> &Kernel {
        &self.quick
    }

    /// Whether the optimized tier is ready (and [`TieredKernel::current`] returns it).
    pub fn is_optimized(&self) -> bool {
        matches!(self.optimized.get(), Some(Ok(_)))
    }

    /// Waits for the background compilation to end, then returns the fastest kernel: the
    /// optimized one, or the quick one where the optimized tier failed to compile (see
    /// [`TieredKernel::tier_up_error`]).
    pub fn wait(&self) -> &Kernel {
        self.join();
        self.current()
    }

    /// Why the optimized tier could not be compiled, once it has ended that way. The quick
    /// tier then stays in use; its bits are the same.
    pub fn tier_up_error(&self) -> Option<&CompileError> {
        match self.optimized.get() {
            Some(Err(e)) => Some(e),
            _ => None,
        }
    }

    /// Joins the compiling thread, holding the lock meanwhile so that every caller returns
    /// only once the optimized tier has ended.
    fn join(&self) {
        let mut worker = self.worker.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(handle) = worker.take() {
            if handle.join().is_err() {
                // The compiler panicked on the optimized tier: keep the quick one.
                let _ = self
                    .optimized
                    .set(Err(CompileError::Cranelift("the optimized tier's compilation panicked".into())));
            }
        }
    }
}
