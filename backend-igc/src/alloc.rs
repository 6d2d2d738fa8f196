//! The bit-level allocator: virtual registers → fields of pixel memory, with backing-store
//! transfers where the live bits do not fit.
//!
//! One pass over the commands. A register takes a run of bits when first written and gives
//! it back after its last use; every register is contiguous. Where no run is free, registers
//! are evicted: the window chosen is the one whose registers are next needed latest
//! (Belady's rule), preferring registers whose backing-store copy is still good (dropping
//! those costs nothing). An evicted register is stored in 32-bit blocks and loaded again
//! before its next use, into a run rounded up to whole blocks (a load writes 32 bits).
//! Inputs start in their G-buffer blocks; an output is evicted into, and finally stored to,
//! its own block.

use crate::lower::{Reg, VCode, V};
use pp5sim::command::{Command, Loc, Operand};
use pp5sim::isa::{BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS};
use tcir::SecondaryMap;

/// The allocation: the commands over pixel memory, transfers included.
#[derive(Clone, Debug)]
pub struct Allocation {
    pub cmds: Vec<Command>,
    /// For each virtual command, its index in `cmds`.
    pub at: Vec<usize>,
    /// Peak pixel-memory bits in use.
    pub pixel_bits: usize,
    /// Peak backing-store bits in use, the G-buffer's included.
    pub backing_bits: usize,
    /// Blocks moved between pixel memory and the backing store.
    pub transfers: usize,
    /// Registers moved within pixel memory to make room.
    pub moves: usize,
}

/// Why a program does not fit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AllocError {
    /// Command `cmd` alone needs `need` bits at once.
    Pixels { cmd: usize, need: usize, have: usize },
    /// The backing store is full at command `cmd`.
    Backing { cmd: usize },
}

const BLOCK: usize = BS_BLOCK_BITS;

/// Where each block of a `w`-bit register starts within it: every 32 bits, the last block
/// ending with the register (it overlaps the one before where `w` is not a multiple of
/// 32, and the overlap carries the same bits both ways), so transfers stay inside it.
fn block_offsets(w: usize) -> impl Iterator<Item = usize> {
    let n = w.div_ceil(BLOCK).max(1);
    (0..n).map(move |j| (j * BLOCK).min(w.saturating_sub(BLOCK)))
}

struct State<'a> {
    code: &'a VCode,
    limit: usize,
    /// Each bit's register.
    owner: Vec<Option<Reg>>,
    /// Where each register is in pixel memory, if it is there.
    at: SecondaryMap<Reg, Option<usize>>,
    /// The blocks holding a good copy of each register.
    copy: SecondaryMap<Reg, Option<Vec<u8>>>,
    /// The register's own block (inputs and outputs), never freed.
    home: SecondaryMap<Reg, Option<u8>>,
    written: SecondaryMap<Reg, bool>,
    free_blocks: Vec<u8>,
    blocks_used: usize,
    /// The commands that read each register, in order.
    uses: SecondaryMap<Reg, Vec<usize>>,
    /// The last command that reads or writes each register (the command count for an
    /// output).
    last: SecondaryMap<Reg, usize>,
    out: Vec<Command>,
    pixel_bits: usize,
    backing_bits: usize,
    transfers: usize,
    /// Bits of pixel memory held now.
    used: usize,
    moves: usize,
}

fn regs_of(c: &Command<V>) -> (Vec<V>, Vec<V>) {
    (c.uses(), c.defs())
}

/// Allocates `code` into `memory_bits` bits of pixel memory (at most [`MEM_BITS`]). With
/// `homes`, every register that outlives the command writing it is stored to the backing
/// store at once and loaded for each use (`-O0`: every value homed).
pub fn allocate(code: &VCode, memory_bits: usize, homes: bool) -> Result<Allocation, AllocError> {
    let limit = memory_bits.min(MEM_BITS);
    let end = code.cmds.len();
    let mut uses: SecondaryMap<Reg, Vec<usize>> = SecondaryMap::default();
    let mut last: SecondaryMap<Reg, usize> = SecondaryMap::default();
    for (k, c) in code.cmds.iter().enumerate() {
        let (u, d) = regs_of(c);
        for v in u.iter().chain(&d) {
            last[v.reg] = k;
        }
        for v in u {
            uses[v.reg].push(k);
        }
    }
    let mut home = SecondaryMap::default();
    let mut copy = SecondaryMap::default();
    // The G-buffer's blocks: every input's and output's, numbered by the program's inputs
    // then outputs. Inputs that come from elsewhere (the expression evaluator, a broadcast)
    // are not in `code.inputs`, but their blocks still precede the outputs': spills go
    // above all of them, never into an output's home.
    let gbuffer = code.inputs.iter().chain(&code.outputs).map(|&(_, b)| b as usize + 1).max().unwrap_or(0);
    for &(r, b) in &code.inputs {
        home[r] = Some(b);
        copy[r] = Some(vec![b]);
    }
    for &(r, b) in &code.outputs {
        home[r] = Some(b);
        last[r] = end;
    }
    let mut s = State {
        code,
        limit,
        owner: vec![None; limit],
        at: SecondaryMap::default(),
        copy,
        home,
        written: SecondaryMap::default(),
        free_blocks: (gbuffer..BS_BLOCKS).rev().map(|b| b as u8).collect(),
        blocks_used: gbuffer,
        uses,
        last,
        out: Vec::new(),
        pixel_bits: 0,
        backing_bits: gbuffer * BLOCK,
        transfers: 0,
        used: 0,
        moves: 0,
    };
    let mut dying = vec![Vec::new(); end];
    for r in code.regs.keys() {
        let l = s.last[r];
        if l < end {
            dying[l].push(r);
        }
    }
    let mut at = Vec::with_capacity(end);
    for k in 0..end {
        if k > 0 {
            s.free_dead(&dying[k - 1]);
        }
        let c = &code.cmds[k];
        let (u, d) = regs_of(c);
        let mut pinned: Vec<Reg> = u.iter().chain(&d).map(|v| v.reg).collect();
        pinned.sort();
        pinned.dedup();
        let need: usize = pinned.iter().map(|r| s.width(*r)).sum();
        if need > limit {
            return Err(AllocError::Pixels { cmd: k, need, have: limit });
        }
        // Registers read, and registers written again after holding a value, must be
        // present; the others just need room. Where the registers already present split
        // memory so that no run is left for the rest, they move down together (copies
        // within pixel memory, no transfer) and the rest is placed above them, loads first.
        if s.place_all(&pinned, &pinned, k, false).is_err() {
            for &r in &pinned {
                if s.at[r].is_some() && s.copy[r].is_none() && !s.written[r] {
                    s.drop_bits(r);
                }
            }
            s.compact(&pinned, k)?;
            let mut order: Vec<Reg> = pinned.iter().copied().filter(|&r| s.at[r].is_none()).collect();
            order.sort_by_key(|&r| (s.copy[r].is_none(), std::cmp::Reverse(s.width(r))));
            s.place_all(&order, &pinned, k, true)?;
        }
        for v in &d {
            s.written[v.reg] = true;
            // A good copy elsewhere is stale once written (an output's home is written last).
            if let Some(blocks) = s.copy[v.reg].take() {
                s.release_blocks(v.reg, blocks);
            }
        }
        let phys = c.map(|v| {
            let base = s.at[v.reg].expect("pinned registers are placed");
            Loc::new((base + v.from as usize) as u8, v.width, v.signed)
        });
        at.push(s.out.len());
        s.out.push(phys);
        if homes {
            let mut done: Vec<Reg> = Vec::new();
            for v in &d {
                let r = v.reg;
                if s.last[r] > k && !done.contains(&r) && s.at[r].is_some() {
                    s.evict(r, k)?;
                    done.push(r);
                }
            }
        }
        s.pixel_bits = s.pixel_bits.max(s.used);
    }
    for &(r, b) in &code.outputs {
        if let Some(off) = s.at[r] {
            s.out.push(Command::Store { block: b, mem: off as u8 });
            s.transfers += 1;
        }
    }
    Ok(Allocation {
        cmds: s.out,
        at,
        pixel_bits: s.pixel_bits,
        backing_bits: s.backing_bits,
        transfers: s.transfers,
        moves: s.moves,
    })
}

impl State<'_> {
    /// Moves the present registers of `pinned` to the bottom of memory, lowest first, each
    /// into the bits just above the last (a downward copy may overlap its source), evicting
    /// what else is there.
    fn compact(&mut self, pinned: &[Reg], k: usize) -> Result<(), AllocError> {
        let mut present: Vec<(usize, Reg)> =
            pinned.iter().filter_map(|&r| self.at[r].map(|off| (off, r))).collect();
        present.sort();
        let mut next = 0;
        for (off, r) in present {
            let w = self.width(r);
            if next < off {
                let mut victims: Vec<Reg> = self.owner[next..off.min(next + w)]
                    .iter()
                    .flatten()
                    .copied()
                    .filter(|&o| o != r)
                    .collect();
                victims.dedup();
                for v in victims {
                    self.evict(v, k)?;
                }
                self.drop_bits(r);
                self.out.push(Command::Copy {
                    d: Loc::new(next as u8, w as u8, false),
                    a: Operand::Field(Loc::new(off as u8, w as u8, false)),
                });
                self.moves += 1;
                for bit in &mut self.owner[next..next + w] {
                    *bit = Some(r);
                }
                self.used += w;
                self.at[r] = Some(next);
            }
            next += w;
        }
        Ok(())
    }

    fn place_all(
        &mut self,
        regs: &[Reg],
        pinned: &[Reg],
        k: usize,
        last_try: bool,
    ) -> Result<(), AllocError> {
        for &r in regs {
            if self.at[r].is_none() {
                let has_value = self.copy[r].is_some();
                match self.place(r, k, pinned, has_value, last_try) {
                    Ok(()) => {}
                    Err(AllocError::Pixels { .. }) if !last_try => {
                        return Err(AllocError::Pixels { cmd: k, need: 0, have: 0 })
                    }
                    Err(AllocError::Pixels { .. }) => {
                        let need = pinned.iter().map(|&p| self.width(p)).sum::<usize>();
                        return Err(AllocError::Pixels { cmd: k, need, have: self.limit });
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        Ok(())
    }

    fn width(&self, r: Reg) -> usize {
        self.code.regs[r] as usize
    }

    /// Frees the registers whose last use was command `k`.
    fn free_dead(&mut self, dying: &[Reg]) {
        for &reg in dying {
            self.drop_bits(reg);
            if let Some(blocks) = self.copy[reg].take() {
                self.release_blocks(reg, blocks);
            }
        }
    }

    fn release_blocks(&mut self, r: Reg, blocks: Vec<u8>) {
        if self.home[r].is_some() {
            return;
        }
        for b in blocks {
            self.free_blocks.push(b);
            self.blocks_used -= 1;
        }
    }

    fn drop_bits(&mut self, r: Reg) {
        if let Some(off) = self.at[r].take() {
            let w = self.width(r);
            for bit in &mut self.owner[off..off + w] {
                *bit = None;
            }
            self.used -= w;
        }
    }

    fn next_use(&self, r: Reg, k: usize) -> usize {
        let u = &self.uses[r];
        let i = u.partition_point(|&x| x < k);
        u.get(i).copied().unwrap_or(if self.last[r] >= self.code.cmds.len() {
            usize::MAX - 1
        } else {
            usize::MAX
        })
    }

    /// Gives `r` a run of bits before command `k`, loading its value when `load`.
    /// With `pack`, it takes the lowest run clear of `pinned`, whatever it holds.
    fn place(&mut self, r: Reg, k: usize, pinned: &[Reg], load: bool, pack: bool) -> Result<(), AllocError> {
        let w = self.width(r);
        // A load writes 32 bits; a register narrower than a block that outlives this
        // command may be stored later, which reads 32.
        let len = if load { w.max(BLOCK) } else { w };
        let lives_on = self.last[r] > k;
        let top = if !load && lives_on && w < BLOCK { MEM_BITS - BLOCK + w } else { MEM_BITS };
        let top = top.min(self.limit);
        if len > top {
            return Err(AllocError::Pixels { cmd: k, need: len, have: top });
        }
        let off = self.window(len, top, k, pinned, pack, !lives_on).ok_or(AllocError::Pixels {
            cmd: k,
            need: pinned.iter().map(|&p| self.width(p)).sum::<usize>() + len - w,
            have: self.limit,
        })?;
        // Evict what is there.
        let mut victims: Vec<Reg> = self.owner[off..off + len].iter().flatten().copied().collect();
        victims.dedup();
        for v in victims {
            self.evict(v, k)?;
        }
        if load {
            let blocks = self.copy[r].clone().expect("a register to load has a copy");
            for (&b, at) in blocks.iter().zip(block_offsets(w)) {
                self.out.push(Command::Load { mem: (off + at) as u8, block: b });
                self.transfers += 1;
            }
        }
        for bit in &mut self.owner[off..off + w] {
            *bit = Some(r);
        }
        self.used += w;
        self.at[r] = Some(off);
        Ok(())
    }

    /// The best run of `len` bits below `top`: a free one if any, else the one whose
    /// registers are needed latest, then the one with fewest bits to store.
    fn window(
        &self,
        len: usize,
        top: usize,
        k: usize,
        pinned: &[Reg],
        pack: bool,
        high: bool,
    ) -> Option<usize> {
        // A free run, first fit: from the top for scratch that dies with this command, from
        // the bottom for the rest, so that scratch leaves no holes between values.
        let mut run = 0;
        if !pack {
            for i in 0..top {
                let bit = if high { top - 1 - i } else { i };
                run = if self.owner[bit].is_none() { run + 1 } else { 0 };
                if run == len {
                    return Some(if high { bit } else { bit + 1 - len });
                }
            }
        }
        // Otherwise the runs that start at the bottom or where a register starts or ends
        // (the best run can be moved to one of these): the one whose registers are needed
        // latest, then the one with fewest blocks to store, then the lowest.
        let mut starts: Vec<usize> = vec![0];
        let mut bit = 0;
        while bit < top {
            match self.owner[bit] {
                Some(o) => {
                    let end = bit + self.width(o);
                    starts.push(bit);
                    starts.push(end);
                    if end >= len {
                        starts.push(end - len);
                    }
                    bit = end;
                }
                None => bit += 1,
            }
        }
        starts.sort_unstable();
        starts.dedup();
        let mut best: Option<(usize, usize, usize)> = None;
        for start in starts {
            if start + len > top {
                continue;
            }
            let mut soonest = usize::MAX;
            let mut cost = 0usize;
            let mut ok = true;
            let mut bit = start;
            while bit < start + len {
                match self.owner[bit] {
                    Some(o) if pinned.contains(&o) => {
                        ok = false;
                        break;
                    }
                    Some(o) => {
                        soonest = soonest.min(self.next_use(o, k));
                        if self.copy[o].is_none() && self.written[o] {
                            cost += self.width(o).div_ceil(BLOCK);
                        }
                        bit = self.at[o].expect("an owner is placed") + self.width(o);
                    }
                    None => bit += 1,
                }
            }
            if !ok {
                continue;
            }
            if pack {
                return Some(start);
            }
            let better = match best {
                None => true,
                Some((s, c, _)) => soonest > s || (soonest == s && cost < c),
            };
            if better {
                best = Some((soonest, cost, start));
            }
        }
        best.map(|b| b.2)
    }

    /// Moves `r` out of pixel memory, storing it unless a good copy exists.
    fn evict(&mut self, r: Reg, k: usize) -> Result<(), AllocError> {
        let i = r;
        let off = self.at[i].expect("an evicted register is present");
        // A register not yet written holds nothing to keep.
        if self.copy[i].is_none() && self.written[i] {
            let n = self.width(r).div_ceil(BLOCK);
            let blocks: Vec<u8> = match self.home[i] {
                Some(b) => vec![b],
                None => {
                    if self.free_blocks.len() < n {
                        return Err(AllocError::Backing { cmd: k });
                    }
                    let bs: Vec<u8> = (0..n).map(|_| self.free_blocks.pop().expect("counted")).collect();
                    self.blocks_used += n;
                    self.backing_bits = self.backing_bits.max(self.blocks_used * BLOCK);
                    bs
                }
            };
            for (&b, at) in blocks.iter().zip(block_offsets(self.width(r))) {
                self.out.push(Command::Store { block: b, mem: (off + at) as u8 });
                self.transfers += 1;
            }
            self.copy[i] = Some(blocks);
        }
        self.drop_bits(r);
        Ok(())
    }
}

/// A lower bound on the blocks any allocation of `code` into `memory_bits` bits transfers:
/// each input read is loaded once and each output stored once; and where the values that
/// are defined before a command and needed after it exceed what memory holds beside that
/// command's own fields, the excess has been stored, a block per 32 bits at least.
pub fn transfer_lower_bound(code: &VCode, memory_bits: usize) -> usize {
    let mut first_def: SecondaryMap<Reg, usize> = SecondaryMap::with_default(usize::MAX);
    let mut last_use: SecondaryMap<Reg, usize> = SecondaryMap::with_default(0);
    let mut used: SecondaryMap<Reg, bool> = SecondaryMap::with_default(false);
    for (k, c) in code.cmds.iter().enumerate() {
        for v in c.defs() {
            first_def[v.reg] = first_def[v.reg].min(k);
        }
        for v in c.uses() {
            last_use[v.reg] = k;
            used[v.reg] = true;
        }
    }
    let mandatory = code.inputs.iter().filter(|&&(r, _)| used[r]).count() + code.outputs.len();
    // The bits waiting across each command: registers with first_def < k < last_use, summed
    // by a difference array.
    let m = code.cmds.len();
    let mut delta = vec![0isize; m + 1];
    for (i, &width) in code.regs.iter() {
        if first_def[i] != usize::MAX && first_def[i] + 1 < last_use[i] {
            delta[first_def[i] + 1] += width as isize;
            delta[last_use[i]] -= width as isize;
        }
    }
    let mut excess = 0;
    let mut waiting = 0isize;
    for (k, c) in code.cmds.iter().enumerate() {
        waiting += delta[k];
        let (u, d) = regs_of(c);
        let mut own: Vec<Reg> = u.iter().chain(&d).map(|v| v.reg).collect();
        own.sort();
        own.dedup();
        let own_bits: usize = own.iter().map(|&r| code.regs[r] as usize).sum();
        let own_waiting: isize = own
            .iter()
            .filter(|&&i| first_def[i] < k && last_use[i] > k)
            .map(|&i| code.regs[i] as isize)
            .sum();
        let room = memory_bits.min(MEM_BITS).saturating_sub(own_bits);
        excess = excess.max(((waiting - own_waiting).max(0) as usize).saturating_sub(room).div_ceil(BLOCK));
    }
    mandatory + excess
}

/// The fewest bits of pixel memory in which each command's own fields fit at once, each
/// rounded up to whole blocks (as loading it may need): below this nothing can allocate.
pub fn least_memory(code: &VCode) -> usize {
    code.cmds
        .iter()
        .map(|c| {
            let (u, d) = regs_of(c);
            let mut regs: Vec<Reg> = u.iter().chain(&d).map(|v| v.reg).collect();
            regs.sort();
            regs.dedup();
            regs.iter().map(|&r| (code.regs[r] as usize).div_ceil(BLOCK) * BLOCK).sum::<usize>()
        })
        .max()
        .unwrap_or(BLOCK)
}
