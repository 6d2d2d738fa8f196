//! `backend-native`: T-code programs compiled by Cranelift into SIMD kernels.
//!
//! A kernel runs a program over structure-of-arrays buffers, four pixels to a 128-bit
//! vector, and computes exactly the bits `tcir::interp` does. Uniform parameters are passed
//! at call time, so changing a literal needs no recompilation. [`Kernel::run_parallel`]
//! splits a frame into tiles over all cores. A [`TieredKernel`] runs a few milliseconds
//! after it is asked for, on the quick tier, and switches to the optimized tier when a
//! background thread has compiled it: what a texture being edited needs.
//!
//! Pixels are best given in raster order: a kernel reuses, from one iteration of its loop
//! to the next, what it computed from inputs that repeat there (V along a row, D and Time
//! across a frame; [`Kernel::reuses`]). The optimized tier also carries code for
//! parameters near the values it was compiled with ([`Options::bound_params`]). Neither
//! changes a bit of the output.
//!
//! Buffers hold each pixel's raw value as the engines' 32-bit word
//! ([`tcir::engine::to_word`]): its low 32 bits, so a signed value's two's complement, an
//! unsigned one's bits, and 0 or 1 for `bool`. A renderer that keeps its columns as words
//! ([`tcir::engine::Engine::run_words`]) hands them to the kernel as they are.

mod helpers;
mod jit;
mod lower;
mod tiered;
mod tuning;

pub use tiered::TieredKernel;
pub use tuning::Tuning;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tcir::interp::Outputs;
use tcir::{Analyzed, Program, Verified};

/// Why a program cannot be compiled.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CompileError {
    #[error("code generation failed: {0}")]
    Cranelift(String),
}

/// Why a kernel cannot run on the given buffers.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RunError {
    #[error("the program has {expected} inputs, {given} columns were given")]
    InputCount { expected: usize, given: usize },
    #[error("input `{name}` has {given} pixels, expected {expected}")]
    InputLength { name: String, expected: usize, given: usize },
    #[error("the program has {expected} outputs, {given} columns were given")]
    OutputCount { expected: usize, given: usize },
    #[error("output `{name}` has {given} pixels, expected {expected}")]
    OutputLength { name: String, expected: usize, given: usize },
    /// Parameters of the wrong count or range, as the interpreter reports them.
    #[error(transparent)]
    Params(#[from] tcir::interp::InterpError),
}

/// A compiled program.
#[derive(Debug)]
pub struct Kernel {
    /// The code for every parameter value.
    code: jit::Code,
    /// Where the optimized tier compiles a program with parameters, code compiled assuming
    /// that each lies within its bounds (`tcir::passes::param_bounds` of the values the
    /// program was compiled with: from 0 to twice the value), run by the calls whose
    /// parameters all do (see [`Options::bound_params`]).
    bounded: Option<(jit::Code, Vec<(i64, i64)>)>,
    program: Verified,
    disassembly: Option<String>,
    /// How long compilation took (the optimizer's passes included).
    pub compile_time: Duration,
}

/// Pixels a tile of [`Kernel::run_parallel`] covers: small, so that the calling thread
/// starts at once and the pool's threads take what is left when they wake (a wake costs
/// tens of microseconds, a whole 256×256 frame a few hundred), and a multiple of every
/// iteration's step (up to 8 groups of 4 pixels), so that only a frame's last tile has a
/// padded tail.
const TILE: usize = 2048;

/// How long the rest of a frame must take, judged by its first tile, for
/// [`Kernel::run_parallel`] to wake other cores to share it. A wake costs tens of
/// microseconds on a quiet machine and far more on a virtual one whose other core is
/// descheduled (two cores ran a 0.23 ms frame in 0.32 ms there), so a frame shorter than
/// this runs on the calling thread alone: at most this much is lost where waking is cheap.
const SHARE_ABOVE: Duration = Duration::from_micros(500);

/// How a program is compiled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// Keep a listing of the generated machine code ([`Kernel::disassembly`]).
    pub disassemble: bool,
    /// How much compile time to spend on the kernel's speed.
    pub tier: Tier,
    /// Groups of four pixels each iteration of the loop computes, interleaved (1 to 8).
    /// `None`, the default, lets the tier choose; a fixed count is for measuring and
    /// testing the choice.
    pub groups: Option<usize>,
    /// At the optimized tier, also compile the program for parameters near the values it
    /// was compiled with (each from 0 to twice its value), where the range analysis can
    /// drop checks that parameters outside would need (a product by a factor of at most 6
    /// needs no saturation test); calls whose parameters lie there run that code, others
    /// the code for any value. The default; off, one kernel is compiled, in half the time.
    pub bound_params: bool,
}

impl Default for Options {
    fn default() -> Options {
        Options { disassemble: false, tier: Tier::Optimized, groups: None, bound_params: true }
    }
}

/// How much compile time to spend on a kernel's speed. The bits are the same either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tier {
    /// The fastest kernel: as many groups of four pixels interleaved in each iteration of
    /// the loop as fit the processor's machine-code budget (up to four or eight, by
    /// processor; see docs/perf.md), and Cranelift's backtracking register allocator.
    /// [`TieredKernel`] hides its compile time behind the quick tier.
    Optimized,
    /// The quickest compile, for a texture while it is being edited: one group of four
    /// pixels, and the single-pass register allocator (more spills, and a fraction of
    /// the optimized tier's speed; see docs/perf.md).
    Quick,
}

impl Tier {
    /// The first guess at the groups of four pixels per loop iteration for `program` (as
    /// compiled): for the optimized tier, as many as the code budget is likely to hold.
    fn groups(self, program: &Program) -> usize {
        match self {
            Tier::Quick => 1,
            Tier::Optimized => {
                let t = tuning::Tuning::host();
                (t.code_budget / (BYTES_PER_INST * program.insts.len().max(1))).clamp(1, t.max_groups)
            }
        }
    }
}

/// Bytes of loop code an IR instruction takes in one group, at the high end of what the
/// stdlib's kernels take: the first guess at the groups, which the code's size then
/// corrects. Guessing high makes the second compilation, where one is needed, one of more
/// groups rather than of fewer after an oversized first.
const BYTES_PER_INST: usize = 26;

/// Compiles a program with the default [`Options`].
pub fn compile(program: &Analyzed) -> Result<Kernel, CompileError> {
    compile_with(program, Options::default())
}

/// Compiles a verified program as it is given (optimized, or as written to isolate the
/// backend in differential tests), reading its facts.
pub fn compile_with(program: &Analyzed, options: Options) -> Result<Kernel, CompileError> {
    let start = Instant::now();
    let groups = options.groups.map(|g| g.clamp(1, 8));
    let p = &program.program;
    let bounded = if options.bound_params && options.tier == Tier::Optimized && !p.params.is_empty() {
        // A program of its own: the parameters clamped where read, prepared as the
        // program was and analysed with the bounds known.
        let bounds = tcir::passes::param_bounds(p, &p.default_params());
        let within = program.derived(tcir::passes::bound_params(p, &bounds));
        Some((jit::compile(&within, options.tier, groups, options.disassemble)?, bounds))
    } else {
        None
    };
    let (code, disassembly) =
        jit::compile(program, options.tier, groups, options.disassemble && bounded.is_none())?;
    // The listing shows the code the program's own values run.
    let (bounded, disassembly) = match bounded {
        Some(((code, listing), bounds)) => (Some((code, bounds)), listing),
        None => (None, disassembly),
    };
    Ok(Kernel { code, bounded, program: p.clone(), disassembly, compile_time: start.elapsed() })
}

impl Kernel {
    pub fn program(&self) -> &Verified {
        &self.program
    }

    /// The code a call with these parameters (checked) runs.
    fn entry(&self, params: &[i64]) -> jit::Entry {
        match &self.bounded {
            Some((code, bounds)) if params.iter().zip(bounds).all(|(p, (lo, hi))| (lo..=hi).contains(&p)) => {
                code.entry
            }
            _ => self.code.entry,
        }
    }

    /// The code the program's own parameter values run (the kernel's figures describe it).
    fn own(&self) -> &jit::Code {
        self.bounded.as_ref().map_or(&self.code, |(code, _)| code)
    }

    /// Whether the kernel also has code for parameters near the program's values (see
    /// [`Options::bound_params`]), and their bounds.
    pub fn param_bounds(&self) -> Option<&[(i64, i64)]> {
        self.bounded.as_ref().map(|(_, b)| b.as_slice())
    }

    /// How many places the kernel's loop tests a condition on all the pixels of an
    /// iteration at once, and where it holds alike on all of them jumps over the part of
    /// the program that then changes nothing (`tcir::passes::skips`): an escaped Julia
    /// orbit's remaining iterations.
    pub fn jumps(&self) -> usize {
        self.own().shortcuts.jumps
    }

    /// How many stretches of values that depend on only some of the inputs the kernel's
    /// loop reuses from its last iteration where those inputs repeat on every pixel of the
    /// iteration (`tcir::passes::repeats`): along a row of a flat surface, the values of V
    /// and D.
    pub fn reuses(&self) -> usize {
        self.own().shortcuts.reuses
    }

    /// Pixels one iteration of the kernel's loop computes: four per group.
    pub fn pixels_per_iteration(&self) -> usize {
        self.own().entry.step
    }

    /// The generated code as Cranelift's listing of it (x86-64 instructions, virtual
    /// register names resolved), where compiled with [`Options::disassemble`].
    pub fn disassembly(&self) -> Option<&str> {
        self.disassembly.as_deref()
    }

    /// Checks a run's buffers and parameters before any code touches them: one column per
    /// program input and output, all of one length (the outputs', or the inputs' where the
    /// program has no output), parameters in range. Returns the length and the parameters as
    /// lanes.
    fn check(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &[&mut [u32]],
    ) -> Result<(usize, Vec<u32>), RunError> {
        let p = &self.program;
        if inputs.len() != p.inputs.len() {
            return Err(RunError::InputCount { expected: p.inputs.len(), given: inputs.len() });
        }
        if outputs.len() != p.outputs.len() {
            return Err(RunError::OutputCount { expected: p.outputs.len(), given: outputs.len() });
        }
        let len = outputs.first().map(|c| c.len()).or_else(|| inputs.first().map(|c| c.len())).unwrap_or(0);
        for (input, c) in p.inputs.values().zip(inputs) {
            if c.len() != len {
                return Err(RunError::InputLength {
                    name: input.name.clone(),
                    expected: len,
                    given: c.len(),
                });
            }
        }
        for (o, c) in p.outputs.iter().zip(outputs) {
            if c.len() != len {
                return Err(RunError::OutputLength { name: o.name.clone(), expected: len, given: c.len() });
            }
        }
        tcir::interp::check_params(p, params)?;
        Ok((len, params.iter().map(|&r| tcir::engine::to_word(r)).collect()))
    }

    /// Runs over `len` pixels on the calling thread. Returns one column per output.
    pub fn run(&self, params: &[i64], inputs: &[&[u32]], len: usize) -> Result<Vec<Vec<u32>>, RunError> {
        self.with_new_columns(len, |outputs| self.run_into(params, inputs, outputs))
    }

    /// Runs `f` on fresh output columns of `len` pixels and returns them.
    fn with_new_columns(
        &self,
        len: usize,
        f: impl FnOnce(&mut [&mut [u32]]) -> Result<(), RunError>,
    ) -> Result<Vec<Vec<u32>>, RunError> {
        let mut outs: Vec<Vec<u32>> = self.program.outputs.iter().map(|_| vec![0; len]).collect();
        let mut views: Vec<&mut [u32]> = outs.iter_mut().map(|c| c.as_mut_slice()).collect();
        f(&mut views)?;
        Ok(outs)
    }

    /// Runs on the calling thread into caller-owned output columns (one per output, each as
    /// long as the inputs): a renderer reuses its buffers from frame to frame.
    pub fn run_into(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
    ) -> Result<(), RunError> {
        let entry = self.entry(params);
        let (len, params) = self.check(params, inputs, outputs)?;
        run_span(entry, inputs, outputs, &params, len);
        Ok(())
    }

    /// Runs over `len` pixels, tiles spread over all cores.
    pub fn run_parallel(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        len: usize,
    ) -> Result<Vec<Vec<u32>>, RunError> {
        self.with_new_columns(len, |outputs| self.run_parallel_into(params, inputs, outputs))
    }

    /// [`Kernel::run_into`], tiles spread over all cores.
    pub fn run_parallel_into(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
    ) -> Result<(), RunError> {
        self.run_tiles(params, inputs, outputs, SHARE_ABOVE)
    }

    /// The first tile on the calling thread, timed; then the rest: on the calling thread
    /// too, in one span, where it would take less than `share_above` at that rate, else in
    /// tiles that the calling thread and the pool's threads each take in turn.
    fn run_tiles(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        share_above: Duration,
    ) -> Result<(), RunError> {
        let entry = self.entry(params);
        let (len, params) = self.check(params, inputs, outputs)?;
        let span = |outputs: &mut [&mut [u32]], start: usize, end: usize| {
            if start == end {
                return;
            }
            let ins: Vec<&[u32]> = inputs.iter().map(|c| &c[start..end]).collect();
            let mut outs: Vec<&mut [u32]> = outputs.iter_mut().map(|c| &mut c[start..end]).collect();
            run_span(entry, &ins, &mut outs, &params, end - start);
        };
        let first = TILE.min(len);
        let started = Instant::now();
        span(outputs, 0, first);
        let rest = len - first;
        let tiles_left = rest.div_ceil(TILE);
        let helpers = rayon::current_num_threads().min(tiles_left + 1).saturating_sub(1);
        let estimate = started.elapsed().as_secs_f64() * rest as f64 / first.max(1) as f64;
        if helpers == 0 || estimate < share_above.as_secs_f64() {
            span(outputs, first, len);
            return Ok(());
        }
        // Split the rest of every output column into tiles; tile t of all columns runs
        // together, taken from an atomic counter.
        let mut tiles: Vec<Vec<&mut [u32]>> = (0..tiles_left).map(|_| Vec::new()).collect();
        for column in outputs.iter_mut() {
            for (t, chunk) in column[first..].chunks_mut(TILE).enumerate() {
                tiles[t].push(chunk);
            }
        }
        let tiles: Vec<Mutex<Vec<&mut [u32]>>> = tiles.into_iter().map(Mutex::new).collect();
        let next = AtomicUsize::new(0);
        let work = || loop {
            let t = next.fetch_add(1, Ordering::Relaxed);
            let Some(tile) = tiles.get(t) else { break };
            let mut outs = tile.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            let (start, end) = (first + t * TILE, (first + (t + 1) * TILE).min(len));
            let ins: Vec<&[u32]> = inputs.iter().map(|c| &c[start..end]).collect();
            run_span(entry, &ins, &mut outs, &params, end - start);
        };
        rayon::in_place_scope(|scope| {
            for _ in 0..helpers {
                scope.spawn(|_| work());
            }
            work();
        });
        Ok(())
    }

    /// Runs on interpreter-style buffers (canonical `i64` columns) and returns its outputs:
    /// the form differential tests compare.
    pub fn run_canonical(
        &self,
        params: &[i64],
        inputs: &[&[i64]],
        len: usize,
    ) -> Result<tcir::interp::Outputs, RunError> {
        self.canonical(inputs, |cols| self.run(params, cols, len))
    }

    /// [`Kernel::run_canonical`], tiles spread over all cores.
    pub fn run_canonical_parallel(
        &self,
        params: &[i64],
        inputs: &[&[i64]],
        len: usize,
    ) -> Result<tcir::interp::Outputs, RunError> {
        self.canonical(inputs, |cols| self.run_parallel(params, cols, len))
    }

    /// Converts canonical input columns to lanes, runs `run` on them, and converts its
    /// output columns back.
    fn canonical(
        &self,
        inputs: &[&[i64]],
        run: impl FnOnce(&[&[u32]]) -> Result<Vec<Vec<u32>>, RunError>,
    ) -> Result<tcir::interp::Outputs, RunError> {
        let cols: Vec<Vec<u32>> =
            inputs.iter().map(|c| c.iter().map(|&r| tcir::engine::to_word(r)).collect()).collect();
        let refs: Vec<&[u32]> = cols.iter().map(|c| c.as_slice()).collect();
        let outs = run(&refs)?;
        Ok(tcir::interp::Outputs::from_words(&self.program, |k| outs[k].iter().copied()))
    }
}

/// Runs the kernel over the whole iterations of a span, then its last pixels (fewer than
/// one iteration's) through padded copies.
fn run_span(entry: jit::Entry, inputs: &[&[u32]], outputs: &mut [&mut [u32]], params: &[u32], len: usize) {
    let step = entry.step;
    let body = len / step * step;
    if body > 0 {
        let ins: Vec<&[u32]> = inputs.iter().map(|c| &c[..body]).collect();
        let mut outs: Vec<&mut [u32]> = outputs.iter_mut().map(|c| &mut c[..body]).collect();
        jit::call(entry, &ins, &mut outs, params, body);
    }
    if body < len {
        let pad = |c: &[u32]| {
            let mut v = vec![0u32; step];
            v[..len - body].copy_from_slice(&c[body..len]);
            v
        };
        let ins: Vec<Vec<u32>> = inputs.iter().map(|c| pad(c)).collect();
        let in_refs: Vec<&[u32]> = ins.iter().map(|c| c.as_slice()).collect();
        let mut tail: Vec<Vec<u32>> = outputs.iter().map(|_| vec![0; step]).collect();
        let mut tail_refs: Vec<&mut [u32]> = tail.iter_mut().map(|c| c.as_mut_slice()).collect();
        jit::call(entry, &in_refs, &mut tail_refs, params, step);
        for (o, t) in outputs.iter_mut().zip(&tail) {
            o[body..len].copy_from_slice(&t[..len - body]);
        }
    }
}

impl From<RunError> for tcir::engine::RunError {
    fn from(e: RunError) -> tcir::engine::RunError {
        match e {
            RunError::Params(e) => tcir::engine::RunError::Columns(e),
            other => tcir::engine::RunError::engine("native", other),
        }
    }
}

/// A kernel as an engine: tiles over all cores where the frame is large enough to gain.
impl tcir::engine::Engine for Kernel {
    fn name(&self) -> &'static str {
        "native"
    }

    fn program(&self) -> &Verified {
        &self.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, tcir::engine::RunError> {
        // Columns that do not fit the program are the interpreter's errors, as on every
        // engine; what the kernel's own checks find after that is its own.
        tcir::interp::check(&self.program, params, inputs, len)?;
        Ok(self.run_canonical_parallel(params, inputs, len)?)
    }

    fn run_words(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        len: usize,
    ) -> Result<(), tcir::engine::RunError> {
        tcir::engine::Engine::run_words(&self.on(Cores::All), params, inputs, outputs, len)
    }
}

/// How many cores a kernel runs on as an engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cores {
    /// The calling thread alone ([`Kernel::run_canonical`]).
    One,
    /// Tiles over all cores ([`Kernel::run_canonical_parallel`]), where the frame is large
    /// enough to share.
    All,
    /// Tiles over all cores however small the frame: for testing the sharing itself.
    Shared,
}

/// A kernel as an engine on a chosen number of cores (see [`Kernel::on`]).
#[derive(Clone, Copy, Debug)]
pub struct OnCores<'k> {
    kernel: &'k Kernel,
    cores: Cores,
}

impl Kernel {
    /// This kernel as an engine that runs on `cores`.
    pub fn on(&self, cores: Cores) -> OnCores<'_> {
        OnCores { kernel: self, cores }
    }
}

impl tcir::engine::Engine for OnCores<'_> {
    fn name(&self) -> &'static str {
        match self.cores {
            Cores::One => "native on one core",
            Cores::All => "native on all cores",
            Cores::Shared => "native shared over all cores",
        }
    }

    fn program(&self) -> &Verified {
        &self.kernel.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, tcir::engine::RunError> {
        tcir::interp::check(&self.kernel.program, params, inputs, len)?;
        Ok(match self.cores {
            Cores::One => self.kernel.run_canonical(params, inputs, len)?,
            Cores::All => self.kernel.run_canonical_parallel(params, inputs, len)?,
            Cores::Shared => self.kernel.canonical(inputs, |cols| {
                self.kernel.with_new_columns(len, |outputs| {
                    self.kernel.run_tiles(params, cols, outputs, Duration::ZERO)
                })
            })?,
        })
    }

    fn run_words(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        len: usize,
    ) -> Result<(), tcir::engine::RunError> {
        tcir::engine::check_words(&self.kernel.program, params, inputs, outputs, len)?;
        Ok(match self.cores {
            Cores::One => self.kernel.run_into(params, inputs, outputs),
            Cores::All => self.kernel.run_tiles(params, inputs, outputs, SHARE_ABOVE),
            Cores::Shared => self.kernel.run_tiles(params, inputs, outputs, Duration::ZERO),
        }?)
    }
}

/// A tiered kernel as an engine: each run on the fastest tier compiled by then.
impl tcir::engine::Engine for TieredKernel {
    fn name(&self) -> &'static str {
        "native"
    }

    fn program(&self) -> &Verified {
        self.quick().program()
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, tcir::engine::RunError> {
        tcir::engine::Engine::run(self.current(), params, inputs, len)
    }

    fn run_words(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        len: usize,
    ) -> Result<(), tcir::engine::RunError> {
        tcir::engine::Engine::run_words(self.current(), params, inputs, outputs, len)
    }
}
