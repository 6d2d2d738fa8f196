//! The bit-sliced simulator.
//!
//! Pixel memory is held as bit planes: word `w` of plane `p` holds bit `p` of 64 processors.
//! An ALU instruction is then a handful of word operations per 64 processors. Processors
//! never read each other's memory, so the whole instruction stream runs over one *strip* of
//! processors at a time (loop interchange): the strip's planes (26 KB) stay in the L1 cache
//! while every instruction passes over them, instead of every instruction streaming the whole
//! renderer's 416 KB through the cache. Strips run in parallel over cores.

use crate::isa::{
    tables as t, Dst, Instr, Listing, Qee, Src, Timing, BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS, QEE_BITS,
};
use rayon::prelude::*;

/// Processors on a side of a renderer.
pub const SIDE: usize = 128;
/// Processors in a renderer.
pub const PES: usize = SIDE * SIDE;
/// Words in one strip: 1024 processors.
pub const S: usize = 32;
/// Processors in one strip.
pub const STRIP_PES: usize = S * 64;
/// Strips in a renderer.
pub const STRIPS: usize = PES / STRIP_PES;
const BS_PLANES: usize = BS_BLOCKS * BS_BLOCK_BITS;

type Words = [u64; S];

/// The word-parallel function an ALU instruction computes: the result and the new carry.
/// Common table pairs get loops of their own; the rest use the generic minterm form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    Add,
    Sub,
    /// Result by table, carry unchanged.
    Logic(Logic),
    /// Only the carry changes, to a constant or to `a`.
    SetCarry(CarryTo),
    /// A compare step's top bit: the carry of `!a + b + c`.
    SignedTop,
    Generic(u8, u8),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Logic {
    A,
    NotA,
    And,
    AndNot,
    Or,
    Xor,
    MuxC,
    AAndC,
    AAndNotC,
    C,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CarryTo {
    Zero,
    One,
    A,
}

fn kernel(f: u8, g: u8) -> Kernel {
    let logic = match f {
        t::A => Some(Logic::A),
        t::NOT_A => Some(Logic::NotA),
        t::AND => Some(Logic::And),
        t::AND_NOT => Some(Logic::AndNot),
        t::OR => Some(Logic::Or),
        t::XOR => Some(Logic::Xor),
        t::MUX_C => Some(Logic::MuxC),
        t::A_AND_C => Some(Logic::AAndC),
        t::A_AND_NOT_C => Some(Logic::AAndNotC),
        t::C => Some(Logic::C),
        _ => None,
    };
    match (f, g, logic) {
        (t::SUM, t::MAJ, _) => Kernel::Add,
        (t::DIFF, t::MAJ_NOT_B, _) => Kernel::Sub,
        (t::C, t::ZERO, _) => Kernel::SetCarry(CarryTo::Zero),
        (t::C, t::ONE, _) => Kernel::SetCarry(CarryTo::One),
        (t::C, t::A, _) => Kernel::SetCarry(CarryTo::A),
        (t::C, t::MAJ_NOT_A, _) => Kernel::SignedTop,
        (_, t::C, Some(l)) => Kernel::Logic(l),
        _ => Kernel::Generic(f, g),
    }
}

/// Applies a truth table to whole words: the OR of the minterms it selects.
#[inline(always)]
fn table_words(table: u8, a: u64, b: u64, c: u64) -> u64 {
    let mut r = 0;
    for i in 0..8 {
        if table >> i & 1 != 0 {
            let x = if i & 4 != 0 { a } else { !a };
            let y = if i & 2 != 0 { b } else { !b };
            let z = if i & 1 != 0 { c } else { !c };
            r |= x & y & z;
        }
    }
    r
}

/// Planes of a strip beyond pixel memory: every operand is then a plane index, so an
/// instruction decodes to one kernel and three indices, with no operand kinds to dispatch on.
const ZERO_PLANE: usize = MEM_BITS;
const ONES_PLANE: usize = MEM_BITS + 1;
const ENABLE_PLANE: usize = MEM_BITS + 2;
/// Where results of instructions that write nowhere go.
const SINK_PLANE: usize = MEM_BITS + 3;
/// The evaluator's bit planes, made by [`Op::QeePlane`] before their first use.
const QEE_PLANE: usize = MEM_BITS + 4;
/// Planes in one strip.
const PLANES: usize = QEE_PLANE + QEE_BITS as usize;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Op {
    /// `n` instructions of one kernel: step `i` computes `dst + i·sd := kernel(a + i·sa,
    /// b + i·sb, carry)`, strides 0 or 1, so a carry chain over consecutive bits is one op.
    /// A masked write keeps disabled processors' bits. Only a single step (`n` = 1) may write
    /// the enable plane.
    Alu {
        k: Kernel,
        masked: bool,
        dst: u16,
        a: u16,
        b: u16,
        n: u16,
        sd: u16,
        sa: u16,
        sb: u16,
    },
    /// Loads the evaluator's coefficients (its values, for the strip's processors).
    Qee(Qee),
    /// Makes evaluator plane `n` from the loaded values.
    QeePlane(u8),
    Store {
        block: usize,
        mem: usize,
    },
    Load {
        mem: usize,
        block: usize,
    },
}

fn plane_of(s: Src) -> u16 {
    (match s {
        Src::Mem(i) => i as usize,
        Src::Enable => ENABLE_PLANE,
        Src::Qee(n) => QEE_PLANE + n as usize,
        Src::Const(false) => ZERO_PLANE,
        Src::Const(true) => ONES_PLANE,
    }) as u16
}

/// Appends an op, extending the last one into a run where this ALU op continues it: the same
/// kernel and masking, every index advancing by a fixed stride of 0 or 1.
fn push_fused(ops: &mut Vec<Op>, op: Op) {
    let Op::Alu { k, masked, dst, a, b, .. } = op else {
        return ops.push(op);
    };
    if let Some(Op::Alu { k: k0, masked: m0, dst: d0, a: a0, b: b0, n, sd, sa, sb }) = ops.last_mut() {
        let stride = |start: u16, next: u16, s: u16, n: u16| -> Option<u16> {
            let delta = next.checked_sub(start)?;
            match n {
                1 if delta <= 1 => Some(delta),
                1 => None,
                _ if delta == s * n => Some(s),
                _ => None,
            }
        };
        let enable = ENABLE_PLANE as u16;
        if *k0 == k && *m0 == masked && dst != enable && *d0 != enable && *n < u16::MAX {
            let strides = (stride(*d0, dst, *sd, *n), stride(*a0, a, *sa, *n), stride(*b0, b, *sb, *n));
            if let (Some(nd), Some(na), Some(nb)) = strides {
                (*sd, *sa, *sb) = (nd, na, nb);
                *n += 1;
                return;
            }
        }
    }
    ops.push(op);
}

/// A listing decoded for the simulator, with its cycle count (which depends on the listing
/// alone: no data-dependent control flow exists in SIMD).
#[derive(Clone, Debug)]
pub struct Program {
    ops: Vec<Op>,
    /// Machine cycles to run the listing once on a renderer.
    pub cycles: u64,
    /// ALU instructions: each is one bit operation in every processor.
    pub alu_ops: u64,
}

impl Program {
    pub fn new(listing: &Listing, timing: &Timing) -> Program {
        let mut ops = Vec::new();
        // Evaluator planes made since the last load; the evaluator starts at zero, so its
        // planes start made (the strip's state is zero).
        let mut made: u64 = !0;
        for i in listing.instrs() {
            match *i {
                Instr::Alu { dst, a, b, f, g } => {
                    for s in [a, b] {
                        if let Src::Qee(n) = s {
                            if made >> n & 1 == 0 {
                                ops.push(Op::QeePlane(n));
                                made |= 1 << n;
                            }
                        }
                    }
                    let (masked, dst) = match dst {
                        Dst::Mem(m) => (true, m as usize),
                        Dst::Enable => (false, ENABLE_PLANE),
                        Dst::None => (false, SINK_PLANE),
                    };
                    let (k, dst, a, b) = (kernel(f, g), dst as u16, plane_of(a), plane_of(b));
                    push_fused(&mut ops, Op::Alu { k, masked, dst, a, b, n: 1, sd: 0, sa: 0, sb: 0 });
                }
                Instr::Qee(q) => {
                    ops.push(Op::Qee(q));
                    made = 0;
                }
                Instr::Store { block, mem } => {
                    ops.push(Op::Store { block: block as usize, mem: mem as usize })
                }
                Instr::Load { mem, block } => ops.push(Op::Load { mem: mem as usize, block: block as usize }),
            }
        }
        let alu_ops = listing.instrs().filter(|o| matches!(o, Instr::Alu { .. })).count() as u64;
        Program { ops, cycles: cycles(listing, timing), alu_ops }
    }
}

/// The cycle count of a listing under `timing`. Instructions issue one after another; a
/// backing-store transfer keeps the port busy for `bs_block` cycles while later instructions
/// go on, but a second transfer waits for the port, and an instruction that touches the
/// pixel-memory bits of a transfer still in flight waits for it to finish.
pub fn cycles(listing: &Listing, timing: &Timing) -> u64 {
    let mut clock = Clock::new(timing);
    for i in listing.instrs() {
        clock.issue(i);
    }
    clock.total()
}

/// The machine's time as instructions issue, for [`cycles`] and for tools that attribute
/// cycles to the commands that spend them (the stalls to the instruction that waits).
#[derive(Clone, Debug)]
pub struct Clock<'t> {
    timing: &'t Timing,
    /// The cycle the next instruction issues at.
    now: u64,
    port_free: u64,
    /// The memory bits of the transfer in flight and when it completes.
    in_flight: Option<(usize, u64)>,
}

impl<'t> Clock<'t> {
    pub fn new(timing: &'t Timing) -> Clock<'t> {
        Clock { timing, now: 0, port_free: 0, in_flight: None }
    }

    /// Issues `i`, waiting first where it must.
    pub fn issue(&mut self, i: &Instr) {
        let in_flight = self.in_flight;
        let touches = |bit: usize| matches!(in_flight, Some((m, _)) if (m..m + BS_BLOCK_BITS).contains(&bit));
        match *i {
            Instr::Alu { dst, a, b, .. } => {
                let d = match dst {
                    Dst::Mem(m) => Some(m as usize),
                    _ => None,
                };
                let src = |s: Src| match s {
                    Src::Mem(m) => Some(m as usize),
                    _ => None,
                };
                if in_flight.is_some() && [d, src(a), src(b)].into_iter().flatten().any(touches) {
                    self.now = self.now.max(in_flight.map(|(_, done)| done).unwrap_or(0));
                    self.in_flight = None;
                }
            }
            Instr::Store { mem, .. } | Instr::Load { mem, .. } => {
                self.now = self.now.max(self.port_free);
                let done = self.now + self.timing.bs_block;
                self.port_free = done;
                self.in_flight = Some((mem as usize, done));
            }
            Instr::Qee(_) => {}
        }
        self.now += i.issue_cycles(self.timing);
    }

    /// The cycle the next instruction would issue at.
    pub fn now(&self) -> u64 {
        self.now
    }

    /// The cycles until everything issued so far has finished, transfers included.
    pub fn total(&self) -> u64 {
        self.now.max(self.port_free)
    }
}

/// One strip's processors: its planes (pixel memory and the extra planes), carry, backing
/// store, and the evaluator's values.
pub(crate) struct Strip<'a> {
    mem: &'a mut [u64],
    carry: &'a mut [u64],
    bs: &'a mut [u64],
    qee: &'a mut [i64],
}

/// Runs `ops` over one strip. Always inlined into each of the instruction-set variants in
/// [`crate::dispatch`], so the word loops are compiled for the widest vectors the processor
/// has.
#[inline(always)]
pub(crate) fn exec(st: &mut Strip<'_>, ops: &[Op], origin: (i64, i64), strip: usize) {
    let mem = &mut *st.mem;
    assert_eq!(mem.len(), PLANES * S);
    let mut carry: Words = (*st.carry).try_into().expect("S words");
    for op in ops {
        match *op {
            Op::Alu { k, masked, dst, a, b, n, sd, sa, sb } => {
                let (mut d, mut a, mut b) = (dst as usize * S, a as usize * S, b as usize * S);
                let (sd, sa, sb) = (sd as usize * S, sa as usize * S, sb as usize * S);
                // No step of a run writes the enable plane, so it is read once.
                let en: Words = mem[ENABLE_PLANE * S..ENABLE_PLANE * S + S].try_into().expect("S words");
                macro_rules! each {
                    (|$x:ident, $y:ident, $z:ident| $r:expr, $nc:expr) => {
                        for _ in 0..n {
                            // Operands are copied out first: the compiler then knows the
                            // result cannot overwrite them, and keeps the loops vectorized.
                            let av: Words = mem[a..a + S].try_into().expect("S words");
                            let bv: Words = mem[b..b + S].try_into().expect("S words");
                            let mut r: Words = [0; S];
                            for w in 0..S {
                                let ($x, $y, $z) = (av[w], bv[w], carry[w]);
                                r[w] = $r;
                                carry[w] = $nc;
                            }
                            let out = &mut mem[d..d + S];
                            if masked {
                                for w in 0..S {
                                    out[w] = (out[w] & !en[w]) | (r[w] & en[w]);
                                }
                            } else {
                                out.copy_from_slice(&r);
                            }
                            (d, a, b) = (d + sd, a + sa, b + sb);
                        }
                    };
                }
                match k {
                    Kernel::Add => each!(|x, y, z| x ^ y ^ z, (x & y) | (z & (x ^ y))),
                    Kernel::Sub => each!(|x, y, z| x ^ !y ^ z, (x & !y) | (z & (x ^ !y))),
                    Kernel::SetCarry(CarryTo::Zero) => each!(|_x, _y, z| z, 0),
                    Kernel::SetCarry(CarryTo::One) => each!(|_x, _y, z| z, !0),
                    Kernel::SetCarry(CarryTo::A) => each!(|x, _y, z| z, x),
                    Kernel::SignedTop => each!(|x, y, z| z, (!x & y) | (z & (!x ^ y))),
                    Kernel::Logic(Logic::A) => each!(|x, _y, z| x, z),
                    Kernel::Logic(Logic::NotA) => each!(|x, _y, z| !x, z),
                    Kernel::Logic(Logic::And) => each!(|x, y, z| x & y, z),
                    Kernel::Logic(Logic::AndNot) => each!(|x, y, z| x & !y, z),
                    Kernel::Logic(Logic::Or) => each!(|x, y, z| x | y, z),
                    Kernel::Logic(Logic::Xor) => each!(|x, y, z| x ^ y, z),
                    Kernel::Logic(Logic::MuxC) => each!(|x, y, z| (x & !z) | (y & z), z),
                    Kernel::Logic(Logic::AAndC) => each!(|x, _y, z| x & z, z),
                    Kernel::Logic(Logic::AAndNotC) => each!(|x, _y, z| x & !z, z),
                    Kernel::Logic(Logic::C) => each!(|_x, _y, z| z, z),
                    Kernel::Generic(f, g) => {
                        each!(|x, y, z| table_words(f, x, y, z), table_words(g, x, y, z))
                    }
                }
            }
            Op::Qee(q) => {
                for (k, v) in st.qee.iter_mut().enumerate() {
                    let pe = strip * STRIP_PES + k;
                    *v = q.eval(origin.0 + (pe % SIDE) as i64, origin.1 + (pe / SIDE) as i64);
                }
            }
            Op::QeePlane(n) => {
                let p = (QEE_PLANE + n as usize) * S;
                for w in 0..S {
                    let mut bits = 0u64;
                    for (k, v) in st.qee[w * 64..w * 64 + 64].iter().enumerate() {
                        bits |= ((*v >> n) as u64 & 1) << k;
                    }
                    mem[p + w] = bits;
                }
            }
            Op::Store { block, mem: m } => {
                let dst = block * BS_BLOCK_BITS * S;
                st.bs[dst..dst + BS_BLOCK_BITS * S].copy_from_slice(&mem[m * S..(m + BS_BLOCK_BITS) * S]);
            }
            Op::Load { mem: m, block } => {
                let src = block * BS_BLOCK_BITS * S;
                mem[m * S..(m + BS_BLOCK_BITS) * S].copy_from_slice(&st.bs[src..src + BS_BLOCK_BITS * S]);
            }
        }
    }
    st.carry.copy_from_slice(&carry);
}

/// The evaluator's state when a program starts: every value (and so every plane) zero.
fn start(qee: &mut [i64], mem: &mut [u64]) {
    qee.fill(0);
    mem[QEE_PLANE * S..].fill(0);
}

/// One renderer: 128×128 processors covering the screen region whose top-left pixel is
/// `origin`.
#[derive(Clone, Debug)]
pub struct Renderer {
    pub origin: (i64, i64),
    /// Strip-major: strip, then plane (pixel memory, then the extra planes), then word.
    mem: Vec<u64>,
    carry: Vec<u64>,
    bs: Vec<u64>,
    qee: Vec<i64>,
    /// Cycles run so far.
    pub cycles: u64,
}

impl Renderer {
    /// A renderer with all memory, backing store and carries zero, and every processor
    /// enabled.
    pub fn new(origin: (i64, i64)) -> Renderer {
        let mut mem = vec![0; STRIPS * PLANES * S];
        for strip in mem.chunks_mut(PLANES * S) {
            strip[ONES_PLANE * S..ONES_PLANE * S + S].fill(!0);
            strip[ENABLE_PLANE * S..ENABLE_PLANE * S + S].fill(!0);
        }
        Renderer {
            origin,
            mem,
            carry: vec![0; STRIPS * S],
            bs: vec![0; STRIPS * BS_PLANES * S],
            qee: vec![0; STRIPS * STRIP_PES],
            cycles: 0,
        }
    }

    fn strips(&mut self) -> impl Iterator<Item = Strip<'_>> {
        self.mem
            .chunks_mut(PLANES * S)
            .zip(self.carry.chunks_mut(S))
            .zip(self.bs.chunks_mut(BS_PLANES * S))
            .zip(self.qee.chunks_mut(STRIP_PES))
            .map(|(((mem, carry), bs), qee)| Strip { mem, carry, bs, qee })
    }

    /// Runs a program on every processor, strips in parallel.
    pub fn run(&mut self, program: &Program) {
        self.run_first(program, PES);
    }

    /// [`Renderer::run`] on the processors below `pes` only (rounded up to whole strips of
    /// [`STRIP_PES`]): the others keep their state. Every processor computes on its own, so
    /// the ones run compute what `run` gives them; for a pass over fewer pixels than a
    /// region, whose other processors' results nobody reads. The cycles counted are the
    /// machine's, whole.
    pub fn run_first(&mut self, program: &Program, pes: usize) {
        let strips = pes.div_ceil(STRIP_PES).min(STRIPS);
        let origin = self.origin;
        self.mem
            .par_chunks_mut(PLANES * S)
            .zip(self.carry.par_chunks_mut(S))
            .zip(self.bs.par_chunks_mut(BS_PLANES * S))
            .zip(self.qee.par_chunks_mut(STRIP_PES))
            .take(strips)
            .enumerate()
            .for_each(|(strip, (((mem, carry), bs), qee))| {
                start(qee, mem);
                crate::dispatch::exec(&mut Strip { mem, carry, bs, qee }, &program.ops, origin, strip);
            });
        self.cycles += program.cycles;
    }

    /// Runs a program strip after strip on the calling thread (for a frame, whose renderers
    /// already run in parallel).
    pub fn run_serial(&mut self, program: &Program) {
        let origin = self.origin;
        for (strip, mut st) in self.strips().enumerate() {
            start(st.qee, st.mem);
            crate::dispatch::exec(&mut st, &program.ops, origin, strip);
        }
        self.cycles += program.cycles;
    }

    fn locate(pe: usize) -> (usize, usize, u32) {
        (pe / STRIP_PES, (pe % STRIP_PES) / 64, (pe % 64) as u32)
    }

    pub fn bit(&self, pe: usize, plane: usize) -> bool {
        let (s, w, k) = Self::locate(pe);
        self.mem[(s * PLANES + plane) * S + w] >> k & 1 != 0
    }

    pub fn set_bit(&mut self, pe: usize, plane: usize, v: bool) {
        let (s, w, k) = Self::locate(pe);
        let word = &mut self.mem[(s * PLANES + plane) * S + w];
        *word = (*word & !(1 << k)) | ((v as u64) << k);
    }

    pub fn carry(&self, pe: usize) -> bool {
        let (s, w, k) = Self::locate(pe);
        self.carry[s * S + w] >> k & 1 != 0
    }

    pub fn set_carry(&mut self, pe: usize, v: bool) {
        let (s, w, k) = Self::locate(pe);
        let word = &mut self.carry[s * S + w];
        *word = (*word & !(1 << k)) | ((v as u64) << k);
    }

    pub fn enable(&self, pe: usize) -> bool {
        let (s, w, k) = Self::locate(pe);
        self.mem[(s * PLANES + ENABLE_PLANE) * S + w] >> k & 1 != 0
    }

    pub fn set_enable(&mut self, pe: usize, v: bool) {
        let (s, w, k) = Self::locate(pe);
        let word = &mut self.mem[(s * PLANES + ENABLE_PLANE) * S + w];
        *word = (*word & !(1 << k)) | ((v as u64) << k);
    }

    /// Backing-store block `block` of processor `pe`, bit `i` of the block as bit `i`.
    pub fn block(&self, pe: usize, block: usize) -> u32 {
        let (s, w, k) = Self::locate(pe);
        (0..BS_BLOCK_BITS).fold(0, |acc, i| {
            let plane = block * BS_BLOCK_BITS + i;
            acc | ((self.bs[(s * BS_PLANES + plane) * S + w] >> k & 1) as u32) << i
        })
    }

    pub fn set_block(&mut self, pe: usize, block: usize, v: u32) {
        let (s, w, k) = Self::locate(pe);
        for i in 0..BS_BLOCK_BITS {
            let word = &mut self.bs[(s * BS_PLANES + block * BS_BLOCK_BITS + i) * S + w];
            *word = (*word & !(1 << k)) | (((v >> i) & 1) as u64) << k;
        }
    }

    /// The `width`-bit field at memory bit `offset` of processor `pe`, least significant bit
    /// first, sign-extended when `signed`.
    pub fn field(&self, pe: usize, offset: usize, width: usize, signed: bool) -> i64 {
        let raw = (0..width).fold(0u64, |acc, i| acc | (self.bit(pe, offset + i) as u64) << i);
        if signed && width > 0 && width < 64 && raw >> (width - 1) & 1 != 0 {
            (raw | !0u64 << width) as i64
        } else {
            raw as i64
        }
    }

    /// Writes a field (the low `width` bits of `value`).
    pub fn set_field(&mut self, pe: usize, offset: usize, width: usize, value: i64) {
        for i in 0..width {
            self.set_bit(pe, offset + i, value >> i & 1 != 0);
        }
    }

    /// A field of every processor, in processor order (row by row).
    pub fn field_image(&self, offset: usize, width: usize, signed: bool) -> Vec<i64> {
        (0..PES).map(|pe| self.field(pe, offset, width, signed)).collect()
    }
}

/// A frame covered by renderers: one 128×128 region each, row by row. A machine with fewer
/// Renderers than regions runs the texture program on each of its Renderers once per region
/// it is assigned; the simulation runs every region, in parallel over cores.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: usize,
    pub height: usize,
    pub regions: Vec<Renderer>,
}

impl Frame {
    pub fn new(width: usize, height: usize) -> Frame {
        let mut regions = Vec::new();
        for ry in 0..height.div_ceil(SIDE) {
            for rx in 0..width.div_ceil(SIDE) {
                regions.push(Renderer::new(((rx * SIDE) as i64, (ry * SIDE) as i64)));
            }
        }
        Frame { width, height, regions }
    }

    /// Runs a program on every region, regions in parallel.
    pub fn run(&mut self, program: &Program) {
        self.regions.par_iter_mut().for_each(|r| r.run_serial(program));
    }

    /// Machine time to run `program` once over the frame with `renderers` Renderers, in
    /// seconds: each Renderer runs it once per region it covers.
    pub fn seconds(&self, program: &Program, renderers: usize, timing: &Timing) -> f64 {
        let passes = self.regions.len().div_ceil(renderers.max(1)) as f64;
        program.cycles as f64 * passes / timing.clock_hz as f64
    }

    fn locate(&self, x: usize, y: usize) -> (usize, usize) {
        let per_row = self.width.div_ceil(SIDE);
        ((y / SIDE) * per_row + x / SIDE, (y % SIDE) * SIDE + x % SIDE)
    }

    /// Backing-store block `block` at screen pixel (x, y).
    pub fn block(&self, x: usize, y: usize, block: usize) -> u32 {
        let (r, pe) = self.locate(x, y);
        self.regions[r].block(pe, block)
    }

    pub fn set_block(&mut self, x: usize, y: usize, block: usize, v: u32) {
        let (r, pe) = self.locate(x, y);
        self.regions[r].set_block(pe, block, v);
    }

    /// A field at screen pixel (x, y).
    pub fn field(&self, x: usize, y: usize, offset: usize, width: usize, signed: bool) -> i64 {
        let (r, pe) = self.locate(x, y);
        self.regions[r].field(pe, offset, width, signed)
    }

    /// A field over the whole frame, row by row.
    pub fn field_image(&self, offset: usize, width: usize, signed: bool) -> Vec<i64> {
        let mut out = Vec::with_capacity(self.width * self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                out.push(self.field(x, y, offset, width, signed));
            }
        }
        out
    }
}

/// The vector instruction set the simulator runs with on this processor.
pub fn vector_isa() -> &'static str {
    crate::dispatch::isa_name()
}

/// The simulated machine's own figure of merit: bit operations a renderer does per second,
/// 16384 processors × the clock.
pub fn real_renderer_rate(timing: &Timing) -> f64 {
    PES as f64 * timing.clock_hz as f64
}

// The decoded kernels must agree with the truth tables they stand for.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::{self, Line};

    #[test]
    fn kernels_match_their_tables() {
        let mut pairs: Vec<(u8, u8)> =
            (0..=255u8).flat_map(|f| [(f, t::C), (f, t::MAJ), (f, t::ZERO), (f, t::A)]).collect();
        pairs.extend([(t::SUM, t::MAJ), (t::DIFF, t::MAJ_NOT_B), (t::C, t::MAJ_NOT_A), (t::C, t::ONE)]);
        // Processors 0-7 hold every (a, b, c); processor 8+i is processor i, disabled.
        let mut r = Renderer::new((0, 0));
        for pe in 0..16 {
            let i = pe % 8;
            r.set_bit(pe, 0, i & 4 != 0);
            r.set_bit(pe, 1, i & 2 != 0);
            r.set_carry(pe, i & 1 != 0);
            r.set_bit(pe, 2, pe >= 8);
            r.set_enable(pe, pe < 8);
        }
        for (f, g) in pairs {
            for dst in [Dst::Mem(2), Dst::Enable, Dst::None] {
                let mut run = r.clone();
                let listing = Listing {
                    lines: vec![Line::Instr(Instr::alu(dst, Src::Mem(0), Src::Mem(1), f, g), None)],
                };
                run.run(&Program::new(&listing, &Timing::default()));
                for pe in 0..16 {
                    let i = pe % 8;
                    let (x, y, z) = (i & 4 != 0, i & 2 != 0, i & 1 != 0);
                    let (res, car) = (isa::apply(f, x, y, z), isa::apply(g, x, y, z));
                    assert_eq!(run.carry(pe), car, "carry of {f:02x}/{g:02x} at {pe}");
                    match dst {
                        Dst::Mem(m) => {
                            let want = if pe < 8 { res } else { pe >= 8 };
                            assert_eq!(run.bit(pe, m as usize), want, "{f:02x}/{g:02x} at {pe}");
                        }
                        Dst::Enable => assert_eq!(run.enable(pe), res, "{f:02x}/{g:02x} at {pe}"),
                        Dst::None => assert_eq!(run.bit(pe, 2), pe >= 8),
                    }
                }
            }
        }
    }
}
