//! `backend-igc`: T-code programs compiled for Pixel-Planes 5.
//!
//! [`compile`] turns a verified program and its facts into IGC commands
//! ([`pp5sim::command`]): instruction selection over virtual registers ([`lower`]), then the
//! bit-level allocator ([`alloc`]) that fits them into the pixel processors' 208 bits of
//! memory and moves what does not fit to the 4096-bit backing store. An independent checker
//! ([`check`]) verifies every allocation in tests and debug builds. The result runs on
//! pp5sim ([`Pp5`] is a [`tcir::engine::Engine`]) with exactly the interpreter's bits.
//!
//! The G-buffer (docs/pp5.md): input `k` of the program is backing-store block `k` of every
//! processor, its canonical raw value as 32 bits; output `k` is written to block
//! `inputs + k` the same way. Parameters and everything computed from them alone are
//! literals of the commands, listed in a relocation table: [`Compiled::patch`] writes new
//! values without compiling again.

pub mod alloc;
pub mod check;
pub mod lower;

use pp5sim::command::{Script, ScriptLine};
use pp5sim::isa::{Listing, Timing, MEM_BITS};
use pp5sim::sim::{Program, Renderer, PES};
use tcir::engine::{to_word, Capacity, Engine, Report, RunError};
use tcir::interp::Outputs;
use tcir::ir::Value;
use tcir::{Analyzed, Verified};

/// How much the compiler does.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Level {
    /// Each T-code alone: every instruction of the program as written at its type's full
    /// width, every value in a home in the backing store (stored when written, loaded for
    /// each use). A baseline for the optimizer, not the 1992 method: the paper's memory
    /// manager moved and swapped variables to make scratch space.
    O0,
    /// Fields as wide as the facts say, values kept in pixel memory while they fit.
    #[default]
    O2,
}

/// How to compile.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Bits of pixel memory the allocator may use (the machine has 208; fewer makes it swap).
    pub memory_bits: usize,
    /// Run the allocation checker.
    pub check: bool,
    pub level: Level,
}

impl Default for Options {
    fn default() -> Options {
        Options { memory_bits: MEM_BITS, check: cfg!(debug_assertions), level: Level::O2 }
    }
}

/// `a` with every range widened to its type's: what `-O0` compiles, knowing nothing.
fn unnarrowed(a: &Analyzed) -> Analyzed {
    let p: &tcir::Program = &a.program;
    let mut facts = a.facts.clone();
    for (v, inst) in p.insts.iter() {
        let r = facts.ranges[v];
        // Constants keep their one value; everything else may be anything of its type.
        if r.lo != r.hi || !matches!(inst.op, tcir::Op::Const(_)) {
            facts.ranges[v] = tcir::passes::ranges::Range::of_type(inst.ty);
        }
        facts.low_zeros[v] = 0;
    }
    Analyzed { program: a.program.clone(), facts, optimized: a.optimized }
}

/// Why a program cannot run on the machine.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CompileError {
    /// One instruction needs more pixel memory at once than the allocator was given:
    /// `need` bits live at once there, `have` given, and `fits` the least memory the whole
    /// program allocates into (`None`: not even the machine's 208 bits).
    #[error("{need} bits of pixel memory are live at once here, more than the {have} given; {}", fits.map_or_else(|| "the program does not fit the machine's 208 bits".to_string(), |f| format!("the least it fits is {f} bits")))]
    TooBig { at: Option<Value>, need: usize, have: usize, fits: Option<usize> },
    #[error("the backing store (4096 bits) is full here")]
    BackingFull { at: Option<Value> },
    #[error("a program has at most {max} inputs and outputs together on this machine; this one has {has}")]
    TooManyColumns { has: usize, max: usize },
    /// The checker found the allocation wrong: a compiler bug.
    #[error("internal error: {0}")]
    Check(#[from] check::CheckError),
}

impl CompileError {
    /// The instruction where it happens, for a diagnostic.
    pub fn at(&self) -> Option<Value> {
        match *self {
            CompileError::TooBig { at, .. } | CompileError::BackingFull { at } => at,
            _ => None,
        }
    }
}

/// What an allocation costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Machine cycles of one run on a Renderer (micro-instructions and backing-store stalls).
    pub cycles: u64,
    pub pixel_bits: usize,
    pub backing_bits: usize,
    pub transfers: usize,
    /// Registers moved within pixel memory to make room (copies, no transfer).
    pub moves: usize,
    pub commands: usize,
    /// A lower bound on the transfers of any allocation ([`alloc::transfer_lower_bound`]).
    pub transfers_bound: usize,
}

/// A lower bound on a pass's cycles for `code` however it is allocated: each selected
/// command's own micro-instructions at its widths (they do not depend on where its fields
/// lie), the copies that put outputs into 32-bit registers left out (a store could take a
/// value where it lies), and no transfer (transfers overlap the commands). What the
/// allocation adds beyond it is its moves, its transfers' stalls and those copies.
pub fn cycles_lower_bound(code: &lower::VCode) -> u64 {
    let mut listing = pp5sim::isa::Listing::default();
    for (k, c) in code.cmds.iter().enumerate() {
        if code.output_copies.contains(&k) {
            continue;
        }
        // The command's registers side by side from bit 0; a register keeps one place.
        let mut base: Vec<(lower::Reg, usize)> = Vec::new();
        let mut next = 0;
        for v in c.uses().into_iter().chain(c.defs()) {
            if !base.iter().any(|(r, _)| *r == v.reg) {
                base.push((v.reg, next));
                next += code.regs[v.reg] as usize;
            }
        }
        let placed = c.map(|v| {
            let at = base.iter().find(|(r, _)| *r == v.reg).map_or(0, |&(_, b)| b);
            pp5sim::command::Loc::new((at + v.from as usize).min(255) as u8, v.width, v.signed)
        });
        placed.expand(&mut listing);
    }
    pp5sim::sim::cycles(&listing, &Timing::default())
}

/// A program compiled for the machine.
#[derive(Clone, Debug)]
pub struct Compiled {
    pub script: Script,
    /// The IR instruction each command of `script` came from, where one did.
    pub source: Vec<Option<Value>>,
    /// Literals to rewrite when parameters change: (command, literal, uniform value).
    pub relocs: Vec<(usize, usize, Value)>,
    /// The allocation's figures (cycles are counted by [`Compiled::stats`]).
    alloc: Stats,
    analyzed: Analyzed,
    /// The selected commands, before allocation.
    code: lower::VCode,
}

/// Compiles `a` for the machine, every input from its G-buffer block.
pub fn compile(a: &Analyzed, options: &Options) -> Result<Compiled, CompileError> {
    compile_with(a, options, &[])
}

/// Compiles `a` for the machine with input `k` from `sources[k]` (the G-buffer where
/// `sources` is shorter): for a flat surface, U and V from the expression evaluator and the
/// inputs that are one value for the whole surface broadcast.
pub fn compile_with(
    a: &Analyzed,
    options: &Options,
    sources: &[lower::Source],
) -> Result<Compiled, CompileError> {
    let p: &tcir::Program = &a.program;
    let columns = p.inputs.len() + p.outputs.len();
    if columns > pp5sim::isa::BS_BLOCKS {
        return Err(CompileError::TooManyColumns { has: columns, max: pp5sim::isa::BS_BLOCKS });
    }
    let wide;
    let a = if options.level == Level::O0 {
        wide = unnarrowed(a);
        &wide
    } else {
        a
    };
    let mut all = sources.to_vec();
    all.resize(p.inputs.len(), lower::Source::GBuffer);
    let code = lower::lower_with(a, &all);
    let homes = options.level == Level::O0;
    let alloc = alloc::allocate(&code, options.memory_bits, homes).map_err(|e| match e {
        alloc::AllocError::Pixels { cmd, need, have } => {
            // Memory that fits one command alone need not fit the program (a register
            // loaded back takes whole blocks): the least that does, by trying.
            let fits = (have + 1..=MEM_BITS).find(|&m| alloc::allocate(&code, m, homes).is_ok());
            CompileError::TooBig { at: code.source.get(cmd).copied().flatten(), need, have, fits }
        }
        alloc::AllocError::Backing { cmd } => {
            CompileError::BackingFull { at: code.source.get(cmd).copied().flatten() }
        }
    })?;
    if options.check {
        check::check(&code, &alloc.cmds, &alloc.at, options.memory_bits)?;
    }
    let mut source = vec![None; alloc.cmds.len()];
    for (k, &p) in alloc.at.iter().enumerate() {
        source[p] = code.source[k];
    }
    let relocs = code.relocs.iter().map(|r| (alloc.at[r.cmd], r.lit, r.value)).collect();
    let script = Script { lines: alloc.cmds.iter().map(|&c| ScriptLine::Command(c, None)).collect() };
    let stats = Stats {
        cycles: 0,
        pixel_bits: alloc.pixel_bits,
        backing_bits: alloc.backing_bits,
        transfers: alloc.transfers,
        moves: alloc.moves,
        commands: alloc.cmds.len(),
        transfers_bound: alloc::transfer_lower_bound(&code, options.memory_bits),
    };
    Ok(Compiled { script, source, relocs, alloc: stats, analyzed: a.clone(), code })
}

impl Compiled {
    /// What it costs: the allocation's figures, and the cycles of one pass on a Renderer
    /// (counted on the expansion, with the backing store's stalls).
    pub fn stats(&self) -> Stats {
        Stats { cycles: pp5sim::sim::cycles(&self.expand(), &Timing::default()), ..self.alloc }
    }

    /// A lower bound on the cycles of one pass for the selected commands however they are
    /// allocated ([`cycles_lower_bound`]), beside [`Stats::cycles`].
    pub fn cycles_bound(&self) -> u64 {
        cycles_lower_bound(&self.code)
    }

    /// The cycles of one pass spent by each command of `script`, in order: its own
    /// micro-instructions and the stalls it waits on (a read of a field a transfer is still
    /// filling). They sum to [`Stats::cycles`]; the last command also carries the wait for
    /// the last transfer to finish.
    pub fn cycles_by_command(&self) -> Vec<u64> {
        let timing = Timing::default();
        let mut clock = pp5sim::sim::Clock::new(&timing);
        let mut out = Vec::with_capacity(self.source.len());
        let mut one = pp5sim::isa::Listing::default();
        let mut before = 0;
        for c in self.script.commands() {
            one.lines.clear();
            c.expand(&mut one);
            for i in one.instrs() {
                clock.issue(i);
            }
            out.push(clock.now() - before);
            before = clock.now();
        }
        if let Some(last) = out.last_mut() {
            *last += clock.total() - clock.now();
        }
        out
    }

    /// Writes the literals that depend on parameters for these parameter values.
    pub fn patch(&mut self, params: &[i64]) {
        let uniform = lower::uniforms(&self.analyzed, params);
        let mut commands: Vec<&mut pp5sim::command::Command> = self.script.commands_mut().collect();
        for &(cmd, lit, value) in &self.relocs {
            if let (Some(c), Some(k)) = (commands.get_mut(cmd), uniform[value]) {
                if let Some(slot) = c.lits_mut().into_iter().nth(lit) {
                    *slot = k;
                }
            }
        }
    }

    /// The listing, each command annotated by `note` of the instruction it came from, with a
    /// comment line where the instruction changes.
    pub fn listing(&self, note: impl Fn(Value) -> Option<String>) -> Script {
        let mut out = Script::default();
        let mut last = None;
        for (c, &src) in self.script.commands().zip(&self.source) {
            if src.is_some() && src != last {
                if let Some(text) = src.and_then(&note) {
                    out.lines.push(ScriptLine::Comment(text));
                }
                last = src;
            }
            out.lines.push(ScriptLine::Command(*c, None));
        }
        out
    }

    /// The micro-instructions.
    pub fn expand(&self) -> Listing {
        self.script.expand()
    }

    /// Runs over a `width`×`height` frame of simulated Renderers (one per 128×128 region,
    /// each at its screen position, so the expression evaluator sees screen coordinates),
    /// with G-buffer inputs from `gbuffer` (one column per program input, pixels row by
    /// row; the columns of inputs compiled from another source are not read). Returns the
    /// output columns, pixels row by row.
    pub fn run_frame(
        &self,
        params: &[i64],
        gbuffer: &[&[i64]],
        width: usize,
        height: usize,
    ) -> Vec<Vec<i64>> {
        let mut c = self.clone();
        c.patch(params);
        let program = Program::new(&c.expand(), &Timing::default());
        let mut frame = pp5sim::sim::Frame::new(width, height);
        let p: &tcir::Program = &self.analyzed.program;
        for (k, column) in gbuffer.iter().enumerate() {
            for (i, &raw) in column.iter().enumerate().take(width * height) {
                frame.set_block(i % width, i / width, k, to_word(raw));
            }
        }
        frame.run(&program);
        let pixels = width * height;
        let (frame, inputs) = (&frame, p.inputs.len());
        Outputs::from_words(p, |k| (0..pixels).map(move |i| frame.block(i % width, i / width, inputs + k)))
            .columns
    }
}

/// How many outputs a program compiled for pp5sim can have beside `program`'s own: the
/// input and output columns live in the backing store's blocks, which also take its
/// swapped registers, and a quarter of the blocks left go to outputs.
pub fn room_for_outputs(program: &tcir::Program) -> usize {
    (pp5sim::isa::BS_BLOCKS.saturating_sub(program.inputs.len() + program.outputs.len()) / 4).max(1)
}

/// A program compiled for pp5sim, as an engine: each run patches the parameters, expands
/// the commands and runs them on simulated Renderers, 16384 pixels at a time, inputs and
/// outputs through the G-buffer blocks.
#[derive(Debug)]
pub struct Pp5 {
    compiled: Compiled,
    program: Verified,
}

impl Pp5 {
    pub fn compile(a: &Analyzed, options: &Options) -> Result<Pp5, CompileError> {
        Ok(Pp5 { compiled: compile(a, options)?, program: a.program.clone() })
    }

    pub fn compiled(&self) -> &Compiled {
        &self.compiled
    }
}

impl Engine for Pp5 {
    fn name(&self) -> &'static str {
        "pp5"
    }

    fn program(&self) -> &Verified {
        &self.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, RunError> {
        let p: &tcir::Program = &self.program;
        tcir::interp::check(p, params, inputs, len)?;
        let mut compiled = self.compiled.clone();
        compiled.patch(params);
        let program = Program::new(&compiled.expand(), &Timing::default());
        let mut out = Outputs::empty(p, len);
        let mut start = 0;
        while start < len {
            let n = PES.min(len - start);
            let mut r = Renderer::new((0, 0));
            for (k, column) in inputs.iter().enumerate() {
                for (pe, &raw) in column[start..start + n].iter().enumerate() {
                    r.set_block(pe, k, to_word(raw));
                }
            }
            // A pass over fewer pixels than a region simulates only the processors used.
            r.run_first(&program, n);
            for k in 0..p.outputs.len() {
                out.extend_words(p, k, (0..n).map(|pe| r.block(pe, inputs.len() + k)));
            }
            start += n;
        }
        Ok(out)
    }

    fn capacity(&self) -> Capacity {
        Capacity { extra_outputs: room_for_outputs(&self.program), pixels_per_pass: PES }
    }

    /// Cycles of one pass on a Renderer, from the commands already compiled.
    fn report(&self) -> Report {
        Report {
            cycles_per_pass: Some(self.compiled.stats().cycles),
            clock_hz: Some(Timing::default().clock_hz),
        }
    }
}
