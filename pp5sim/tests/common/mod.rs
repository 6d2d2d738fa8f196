//! Shared test helpers: a seeded generator, random listings and random machine states.
#![allow(dead_code)]

use pp5sim::isa::{Dst, Instr, Listing, Qee, Src, BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS};
use pp5sim::reference::{Machine, Pe};
use pp5sim::sim::{Renderer, PES};

/// SplitMix64: reproducible streams from a seed.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    pub fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
}

pub fn src(rng: &mut Rng, mem_bits: u64) -> Src {
    match rng.below(10) {
        0 => Src::Enable,
        1 => Src::Qee(rng.below(40) as u8),
        2 => Src::Const(rng.chance(50)),
        _ => Src::Mem(rng.below(mem_bits) as u8),
    }
}

/// A random listing: ALU instructions with random tables and operands, enable writes,
/// expression loads and backing-store transfers. `mem_bits` limits the memory bits used, so
/// that values meet often.
pub fn listing(rng: &mut Rng, len: usize, mem_bits: u64) -> Listing {
    let mut l = Listing::default();
    for _ in 0..len {
        let i = match rng.below(20) {
            0 => Instr::Qee(Qee {
                a: rng.below(2001) as i32 - 1000,
                b: rng.below(2001) as i32 - 1000,
                c: rng.next() as i32,
                d: if rng.chance(30) { rng.below(21) as i32 - 10 } else { 0 },
                e: if rng.chance(30) { rng.below(21) as i32 - 10 } else { 0 },
                f: if rng.chance(30) { rng.below(21) as i32 - 10 } else { 0 },
            }),
            1 => Instr::Store {
                block: rng.below(BS_BLOCKS as u64) as u8,
                mem: rng.below((MEM_BITS - BS_BLOCK_BITS + 1) as u64) as u8,
            },
            2 => Instr::Load {
                mem: rng.below((MEM_BITS - BS_BLOCK_BITS + 1) as u64) as u8,
                block: rng.below(BS_BLOCKS as u64) as u8,
            },
            _ => {
                let dst = match rng.below(10) {
                    0 => Dst::Enable,
                    1 => Dst::None,
                    _ => Dst::Mem(rng.below(mem_bits) as u8),
                };
                Instr::Alu {
                    dst,
                    a: src(rng, mem_bits),
                    b: src(rng, mem_bits),
                    f: rng.next() as u8,
                    g: rng.next() as u8,
                }
            }
        };
        if rng.chance(10) {
            l.comment(format!("step {}", rng.below(100)));
        }
        l.push(i);
    }
    l
}

/// A random machine state, the same in both simulators.
pub fn random_state(rng: &mut Rng, origin: (i64, i64)) -> (Renderer, Machine) {
    let mut r = Renderer::new(origin);
    let mut m = Machine::new(origin);
    for pe in 0..PES {
        let mut p = Pe::default();
        for bit in 0..MEM_BITS {
            p.mem[bit] = rng.chance(50);
            r.set_bit(pe, bit, p.mem[bit]);
        }
        p.carry = rng.chance(50);
        p.enable = rng.chance(70);
        r.set_carry(pe, p.carry);
        r.set_enable(pe, p.enable);
        for b in [0usize, 1, 7, 127] {
            p.bs[b] = rng.next() as u32;
            r.set_block(pe, b, p.bs[b]);
        }
        m.pes[pe] = p;
    }
    (r, m)
}

/// Asserts the two simulators hold the same state everywhere.
pub fn assert_same(r: &Renderer, m: &Machine, context: &str) {
    for (pe, p) in m.pes.iter().enumerate() {
        for bit in 0..MEM_BITS {
            assert_eq!(r.bit(pe, bit), p.mem[bit], "{context}: pe {pe} bit {bit}");
        }
        assert_eq!(r.carry(pe), p.carry, "{context}: pe {pe} carry");
        assert_eq!(r.enable(pe), p.enable, "{context}: pe {pe} enable");
        for b in 0..BS_BLOCKS {
            assert_eq!(r.block(pe, b), p.bs[b], "{context}: pe {pe} block {b}");
        }
    }
}
