//! An independent checker of allocations: it shares no code with the allocator and trusts
//! nothing it says beyond the commands themselves.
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

type Tag = Option<(Reg, u8)>;

/// What is wrong with an allocation: the physical command and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("allocation error at command {at}: {message}")]
pub struct CheckError {
    pub at: usize,
    pub message: String,
}

struct Tags {
    mem: Vec<Tag>,
    bs: Vec<Tag>,
    count: HashMap<(Reg, u8), usize>,
}

impl Tags {
    fn set(&mut self, slot: usize, in_bs: bool, tag: Tag) -> Tag {
        let cell = if in_bs { &mut self.bs[slot] } else { &mut self.mem[slot] };
        let old = std::mem::replace(cell, tag);
        if let Some(t) = old {
            *self.count.get_mut(&t).expect("counted") -= 1;
        }
        if let Some(t) = tag {
            *self.count.entry(t).or_default() += 1;
        }
        old
    }
}

/// Checks `cmds` (with `at`, the index of each virtual command in it) against `code` in
/// `memory_bits` bits of pixel memory.
pub fn check(code: &VCode, cmds: &[Command], at: &[usize], memory_bits: usize) -> Result<(), CheckError> {
    let err = |at: usize, message: String| Err(CheckError { at, message });
    if at.len() != code.cmds.len() {
        return err(0, format!("{} virtual commands, {} placed", code.cmds.len(), at.len()));
    }
    // The last virtual command that needs each register (outputs: the end).
    let mut needed = vec![0usize; code.regs.len()];
    for (k, c) in code.cmds.iter().enumerate() {
        for v in c.uses() {
            needed[v.reg.0 as usize] = k;
        }
    }
    for &(r, _) in &code.outputs {
        needed[r.0 as usize] = usize::MAX;
    }
    let mut tags =
        Tags { mem: vec![None; MEM_BITS], bs: vec![None; BS_BLOCKS * BS_BLOCK_BITS], count: HashMap::new() };
    for &(r, b) in &code.inputs {
        for i in 0..code.regs[r.0 as usize] {
            tags.set(b as usize * BS_BLOCK_BITS + i as usize, true, Some((r, i)));
        }
    }
    let mut k = 0; // the next virtual command
                   // Whether overwriting `old` at virtual point `k` loses a bit still needed.
    let lost = |tags: &Tags, old: Tag, k: usize| match old {
        Some(t) => tags.count.get(&t).copied().unwrap_or(0) == 0 && needed[t.0 .0 as usize] >= k,
        None => false,
    };
    for (p, c) in cmds.iter().enumerate() {
        match *c {
            Command::Store { block, mem } | Command::Load { mem, block } => {
                let store = matches!(c, Command::Store { .. });
                if block as usize >= BS_BLOCKS || mem as usize + BS_BLOCK_BITS > MEM_BITS {
                    return err(p, format!("transfer b{block}, m{mem} out of range"));
                }
                if !store && mem as usize + BS_BLOCK_BITS > memory_bits {
                    return err(p, format!("load into m{mem} passes the {memory_bits} bits"));
                }
                for i in 0..BS_BLOCK_BITS {
                    let (m, b) = (mem as usize + i, block as usize * BS_BLOCK_BITS + i);
                    let (from, to) = if store { (tags.mem[m], b) } else { (tags.bs[b], m) };
                    let old = tags.set(to, store, from);
                    if lost(&tags, old, k) {
                        let (r, bit) = old.expect("lost bits have tags");
                        return err(
                            p,
                            format!("the transfer destroys bit {bit} of r{} while it is needed", r.0),
                        );
                    }
                }
            }
            Command::Copy { d, a: Operand::Field(l) } if at.get(k) != Some(&p) => {
                // A move the allocator made: the bits go along, low first.
                if d.width != l.width || d.offset as usize + d.width as usize > memory_bits {
                    return err(p, format!("move `{c}` changes width or leaves memory"));
                }
                for i in 0..d.width as usize {
                    let from = tags.mem[l.offset as usize + i];
                    let old = tags.set(d.offset as usize + i, false, from);
                    if lost(&tags, old, k) {
                        let (r, bit) = old.expect("lost bits have tags");
                        return err(p, format!("the move destroys bit {bit} of r{} while it is needed", r.0));
                    }
                }
            }
            _ => {
                if at.get(k) != Some(&p) {
                    return err(p, format!("command `{c}` is not the program's command {k}"));
                }
                let v = &code.cmds[k];
                // Pair the fields in the order `map` visits them.
                let mut phys: Vec<Loc> = Vec::new();
                c.map(|l| phys.push(l));
                let mut virt: Vec<V> = Vec::new();
                v.map(|x| virt.push(x));
                let mut it = phys.iter();
                let rebuilt = v.map(|_| *it.next().unwrap_or(&Loc::new(0, 0, false)));
                if phys.len() != virt.len() || rebuilt != *c {
                    return err(p, format!("`{c}` is not the program's command {k}"));
                }
                // Uses and defs pair by position: the commands have one shape.
                let reads: Vec<(V, Loc)> = v.uses().into_iter().zip(c.uses()).collect();
                for &(x, l) in &reads {
                    for i in 0..x.width {
                        if tags.mem[l.offset as usize + i as usize] != Some((x.reg, x.from + i)) {
                            return err(
                                p,
                                format!(
                                    "`{c}` reads {l}, which does not hold r{} bit {}",
                                    x.reg.0,
                                    x.from + i
                                ),
                            );
                        }
                    }
                }
                for (x, l) in v.defs().into_iter().zip(c.defs()) {
                    for (_, r) in &reads {
                        let overlap = l.bits().start < r.bits().end && r.bits().start < l.bits().end;
                        if overlap && (l.offset, l.width) != (r.offset, r.width) {
                            return err(p, format!("`{c}` writes {l}, which overlaps what it reads"));
                        }
                    }
                    for i in 0..x.width {
                        let old = tags.set(l.offset as usize + i as usize, false, Some((x.reg, x.from + i)));
                        // An operand whose last use this is may be overwritten: it was read.
                        if lost(&tags, old, k + 1) {
                            let (r, bit) = old.expect("lost bits have tags");
                            return err(p, format!("`{c}` destroys bit {bit} of r{}, still needed", r.0));
                        }
                    }
                }
                k += 1;
            }
        }
    }
    if k != code.cmds.len() {
        return err(cmds.len(), format!("only {k} of {} commands were placed", code.cmds.len()));
    }
    for &(r, b) in &code.outputs {
        for i in 0..BS_BLOCK_BITS {
            if tags.bs[b as usize * BS_BLOCK_BITS + i] != Some((r, i as u8)) {
                return err(cmds.len(), format!("output block b{b} does not hold r{} bit {i}", r.0));
            }
        }
    }
    Ok(())
}
