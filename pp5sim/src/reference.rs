//! The reference simulator: one processor at a time, each instruction applied by looking up
//! its truth tables. Plain and obviously correct, and independent of the bit-sliced one; the
//! differential tests hold the two to the same results.

use crate::isa::{apply, Dst, Instr, Listing, Src, BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS};
use crate::sim::{PES, SIDE};

/// One pixel processor.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pe {
    pub mem: [bool; MEM_BITS],
    pub carry: bool,
    pub enable: bool,
    pub bs: [u32; BS_BLOCKS],
}

impl Default for Pe {
    fn default() -> Pe {
        Pe { mem: [false; MEM_BITS], carry: false, enable: true, bs: [0; BS_BLOCKS] }
    }
}

/// A renderer's processors, row by row, covering the region whose top-left pixel is
/// `origin`.
#[derive(Clone, Debug)]
pub struct Machine {
    pub origin: (i64, i64),
    pub pes: Vec<Pe>,
}

impl Machine {
    pub fn new(origin: (i64, i64)) -> Machine {
        Machine { origin, pes: vec![Pe::default(); PES] }
    }

    /// Runs every instruction on every processor, one processor at a time.
    pub fn run(&mut self, listing: &Listing) {
        for (i, pe) in self.pes.iter_mut().enumerate() {
            let (x, y) = (self.origin.0 + (i % SIDE) as i64, self.origin.1 + (i / SIDE) as i64);
            let mut qee = 0i64;
            for instr in listing.instrs() {
                match *instr {
                    Instr::Alu { dst, a, b, f, g } => {
                        let read = |s: Src| match s {
                            Src::Mem(m) => pe.mem[m as usize],
                            Src::Enable => pe.enable,
                            Src::Qee(n) => (qee >> n) & 1 == 1,
                            Src::Const(v) => v,
                        };
                        let (av, bv, c) = (read(a), read(b), pe.carry);
                        let result = apply(f, av, bv, c);
                        pe.carry = apply(g, av, bv, c);
                        match dst {
                            Dst::Mem(m) if pe.enable => pe.mem[m as usize] = result,
                            Dst::Mem(_) => {}
                            Dst::Enable => pe.enable = result,
                            Dst::None => {}
                        }
                    }
                    Instr::Qee(q) => qee = q.eval(x, y),
                    Instr::Store { block, mem } => {
                        let mut v = 0u32;
                        for k in 0..BS_BLOCK_BITS {
                            v |= (pe.mem[mem as usize + k] as u32) << k;
                        }
                        pe.bs[block as usize] = v;
                    }
                    Instr::Load { mem, block } => {
                        for k in 0..BS_BLOCK_BITS {
                            pe.mem[mem as usize + k] = pe.bs[block as usize] >> k & 1 == 1;
                        }
                    }
                }
            }
        }
    }
}
