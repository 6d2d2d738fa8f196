//! An independent checker of allocations: it shares no code with the allocator and trusts
//! nothing it says beyond the commands themselves (regalloc2's checker is the model).
//!
//! It follows every bit of pixel memory and backing store through the physical commands
//! (the program's, and the allocator's transfers and moves, which carry tags along),
//! tagging each with the virtual register bit it holds, and checks that every command of the
//! program appears in order, the same command over fields of the same shapes; that every
//! field it reads holds exactly the bits of the virtual field it stands for; that no write
//! (a command's or a transfer's) destroys the last copy of a bit still needed; that fields
//! lie in the memory given; and that each output ends in its G-buffer block. Pixels that a
//! command writes are disjoint from those it reads, or the same field (the commands'
//! convention).

use crate::lower::{Reg, VCode, V};
use pp5sim::command::{Command, Loc, Operand};
use pp5sim::isa::{BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS};
use std::collections::HashMap;
use std::fmt;
use tcir::SecondaryMap;

/// One bit of a virtual register: what a bit of memory holds, where it holds anything.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RegBit {
    pub reg: Reg,
    pub bit: u8,
}

impl fmt::Display for RegBit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} bit {}", self.reg, self.bit)
    }
}

/// Which kind of physical command wrote over a bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Writer {
    /// A store to the backing store or a load from it.
    Transfer,
    /// A move the allocator made within pixel memory.
    Move,
    /// One of the program's commands.
    Command,
}

impl fmt::Display for Writer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Writer::Transfer => "transfer",
            Writer::Move => "move",
            Writer::Command => "command",
        })
    }
}

/// What is wrong with an allocation, and where: `at` is the index of the physical command
/// (the command count for what is wrong at the end).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CheckError {
    /// The placement does not name one physical command per virtual command.
    #[error("allocation error: {virtual_cmds} virtual commands, {placed} placed")]
    Placement { virtual_cmds: usize, placed: usize },
    /// A transfer names a block or a field outside the machine, or a command a field past
    /// the memory given (`end` is one past its last bit).
    #[error("allocation error at command {at}: `{command}` reaches bit {end}, past the {limit} bits")]
    OutOfBounds { at: usize, command: String, end: usize, limit: usize },
    /// A physical command that is neither a transfer, nor a move, nor the program's next
    /// command `cmd` over fields of its shapes.
    #[error("allocation error at command {at}: `{command}` is not the program's command {cmd}")]
    WrongCommand { at: usize, command: String, cmd: usize },
    /// A move changes a field's width.
    #[error("allocation error at command {at}: move `{command}` changes width")]
    MoveWidth { at: usize, command: String },
    /// A command reads a field that holds something else than its operand's bit, while that
    /// bit is still held elsewhere.
    #[error("allocation error at command {at}: `{command}` reads {field}, which does not hold {want} (it holds {})", held.map_or("nothing".to_string(), |t| t.to_string()))]
    WrongField { at: usize, command: String, field: Loc, want: RegBit, held: Option<RegBit> },
    /// A command reads an operand's bit that nothing holds any more.
    #[error("allocation error at command {at}: `{command}` reads {want}, which no memory holds")]
    LostBit { at: usize, command: String, want: RegBit },
    /// A write destroys the last copy of a bit still needed.
    #[error("allocation error at command {at}: the {by} destroys {lost}, still needed")]
    ClobberedLastCopy { at: usize, by: Writer, lost: RegBit },
    /// A command writes a field that overlaps, but is not, a field it reads.
    #[error("allocation error at command {at}: `{command}` writes {written}, which overlaps {read}, which it reads")]
    Overlap { at: usize, command: String, written: Loc, read: Loc },
    /// The physical commands end before the program's last command.
    #[error("allocation error at command {at}: only {placed} of {total} commands were placed")]
    Unplaced { at: usize, placed: usize, total: usize },
    /// An output's block does not hold its register at the end.
    #[error("allocation error at the end: output block b{block} does not hold {want}")]
    OutputMissing { block: u8, want: RegBit },
}

/// Checks `cmds` (with `at`, the index of each virtual command in it) against `code` in
/// `memory_bits` bits of pixel memory.
pub fn check(code: &VCode, cmds: &[Command], at: &[usize], memory_bits: usize) -> Result<(), CheckError> {
    if at.len() != code.cmds.len() {
        return Err(CheckError::Placement { virtual_cmds: code.cmds.len(), placed: at.len() });
    }
    let mut checker = Checker::new(code, at, memory_bits);
    for (p, c) in cmds.iter().enumerate() {
        match *c {
            Command::Store { block, mem } => checker.transfer(p, c, true, block, mem)?,
            Command::Load { mem, block } => checker.transfer(p, c, false, block, mem)?,
            Command::Copy { d, a: Operand::Field(l) } if at.get(checker.next) != Some(&p) => {
                checker.move_field(p, c, d, l)?
            }
            _ => checker.command(p, c)?,
        }
    }
    checker.finish(cmds.len())
}

/// What every bit of the machine holds, and how many copies of each register bit exist.
struct Checker<'a> {
    code: &'a VCode,
    at: &'a [usize],
    memory_bits: usize,
    mem: Vec<Option<RegBit>>,
    bs: Vec<Option<RegBit>>,
    copies: HashMap<RegBit, usize>,
    /// The last virtual command that reads each register (outputs: the end).
    needed: SecondaryMap<Reg, usize>,
    /// The next virtual command.
    next: usize,
}

impl<'a> Checker<'a> {
    fn new(code: &'a VCode, at: &'a [usize], memory_bits: usize) -> Checker<'a> {
        let mut needed = SecondaryMap::with_default(0);
        for (k, c) in code.cmds.iter().enumerate() {
            for v in c.uses() {
                needed[v.reg] = k;
            }
        }
        for &(r, _) in &code.outputs {
            needed[r] = usize::MAX;
        }
        let mut checker = Checker {
            code,
            at,
            memory_bits,
            mem: vec![None; MEM_BITS],
            bs: vec![None; BS_BLOCKS * BS_BLOCK_BITS],
            copies: HashMap::new(),
            needed,
            next: 0,
        };
        for &(reg, b) in &code.inputs {
            for bit in 0..code.regs[reg] {
                checker.set(b as usize * BS_BLOCK_BITS + bit as usize, true, Some(RegBit { reg, bit }));
            }
        }
        checker
    }

    /// Writes `tag` to one bit of pixel memory or the backing store; returns what it held.
    fn set(&mut self, slot: usize, in_bs: bool, tag: Option<RegBit>) -> Option<RegBit> {
        let cell = if in_bs { &mut self.bs[slot] } else { &mut self.mem[slot] };
        let old = std::mem::replace(cell, tag);
        if let Some(t) = old {
            *self.copies.get_mut(&t).expect("a held bit is counted") -= 1;
        }
        if let Some(t) = tag {
            *self.copies.entry(t).or_default() += 1;
        }
        old
    }

    /// Writes `tag` where `set` does, failing where that destroys the last copy of a bit
    /// still needed at virtual command `k`.
    fn write(
        &mut self,
        slot: usize,
        in_bs: bool,
        tag: Option<RegBit>,
        k: usize,
        at: usize,
        by: Writer,
    ) -> Result<(), CheckError> {
        match self.set(slot, in_bs, tag) {
            Some(lost) if self.copies.get(&lost).copied().unwrap_or(0) == 0 && self.needed[lost.reg] >= k => {
                Err(CheckError::ClobberedLastCopy { at, by, lost })
            }
            _ => Ok(()),
        }
    }

    /// A store (pixel memory to the backing store) or a load (the reverse) of one block.
    fn transfer(
        &mut self,
        at: usize,
        c: &Command,
        store: bool,
        block: u8,
        mem: u8,
    ) -> Result<(), CheckError> {
        let end = mem as usize + BS_BLOCK_BITS;
        let out_of_bounds =
            |end: usize, limit: usize| CheckError::OutOfBounds { at, command: c.to_string(), end, limit };
        if block as usize >= BS_BLOCKS {
            return Err(out_of_bounds(block as usize + 1, BS_BLOCKS));
        }
        if end > MEM_BITS || (!store && end > self.memory_bits) {
            return Err(out_of_bounds(end, if store { MEM_BITS } else { self.memory_bits }));
        }
        for i in 0..BS_BLOCK_BITS {
            let (m, b) = (mem as usize + i, block as usize * BS_BLOCK_BITS + i);
            let (from, to) = if store { (self.mem[m], b) } else { (self.bs[b], m) };
            self.write(to, store, from, self.next, at, Writer::Transfer)?;
        }
        Ok(())
    }

    /// A move the allocator made: the bits go along, low first.
    fn move_field(&mut self, at: usize, c: &Command, d: Loc, l: Loc) -> Result<(), CheckError> {
        if d.width != l.width {
            return Err(CheckError::MoveWidth { at, command: c.to_string() });
        }
        let end = (d.offset as usize).max(l.offset as usize) + d.width as usize;
        if end > self.memory_bits.min(MEM_BITS) {
            return Err(CheckError::OutOfBounds { at, command: c.to_string(), end, limit: self.memory_bits });
        }
        for i in 0..d.width as usize {
            let from = self.mem[l.offset as usize + i];
            self.write(d.offset as usize + i, false, from, self.next, at, Writer::Move)?;
        }
        Ok(())
    }

    /// The program's next command, over physical fields.
    fn command(&mut self, at: usize, c: &Command) -> Result<(), CheckError> {
        let k = self.next;
        let wrong = || CheckError::WrongCommand { at, command: c.to_string(), cmd: k };
        if self.at.get(k) != Some(&at) {
            return Err(wrong());
        }
        let v = &self.code.cmds[k];
        // Pair the fields in the order `map` visits them.
        let mut phys: Vec<Loc> = Vec::new();
        c.map(|l| phys.push(l));
        let mut virt: Vec<V> = Vec::new();
        v.map(|x| virt.push(x));
        let mut it = phys.iter();
        let rebuilt = v.map(|_| *it.next().unwrap_or(&Loc::new(0, 0, false)));
        if phys.len() != virt.len() || rebuilt != *c {
            return Err(wrong());
        }
        if let Some(end) =
            phys.iter().map(|l| l.bits().end).max().filter(|&e| e > self.memory_bits.min(MEM_BITS))
        {
            return Err(CheckError::OutOfBounds { at, command: c.to_string(), end, limit: self.memory_bits });
        }
        // Uses and defs pair by position: the commands have one shape.
        let reads: Vec<(V, Loc)> = v.uses().into_iter().zip(c.uses()).collect();
        for &(x, field) in &reads {
            for i in 0..x.width {
                let want = RegBit { reg: x.reg, bit: x.from + i };
                let held = self.mem[field.offset as usize + i as usize];
                if held != Some(want) {
                    return Err(if self.copies.get(&want).copied().unwrap_or(0) == 0 {
                        CheckError::LostBit { at, command: c.to_string(), want }
                    } else {
                        CheckError::WrongField { at, command: c.to_string(), field, want, held }
                    });
                }
            }
        }
        for (x, written) in v.defs().into_iter().zip(c.defs()) {
            if let Some(&(_, read)) = reads.iter().find(|&&(_, r)| {
                let (w, rb) = (written.bits(), r.bits());
                w.start < rb.end && rb.start < w.end && (written.offset, written.width) != (r.offset, r.width)
            }) {
                return Err(CheckError::Overlap { at, command: c.to_string(), written, read });
            }
            for i in 0..x.width {
                let tag = Some(RegBit { reg: x.reg, bit: x.from + i });
                // An operand whose last use this is may be overwritten: it was read.
                self.write(written.offset as usize + i as usize, false, tag, k + 1, at, Writer::Command)?;
            }
        }
        self.next += 1;
        Ok(())
    }

    /// After the last physical command: every program command placed, every output in its
    /// block.
    fn finish(self, end: usize) -> Result<(), CheckError> {
        if self.next != self.code.cmds.len() {
            return Err(CheckError::Unplaced { at: end, placed: self.next, total: self.code.cmds.len() });
        }
        for &(reg, block) in &self.code.outputs {
            for bit in 0..BS_BLOCK_BITS as u8 {
                let want = RegBit { reg, bit };
                if self.bs[block as usize * BS_BLOCK_BITS + bit as usize] != Some(want) {
                    return Err(CheckError::OutputMissing { block, want });
                }
            }
        }
        Ok(())
    }
}
