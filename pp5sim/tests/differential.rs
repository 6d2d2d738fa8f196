//! The bit-sliced simulator against the reference: random programs from random states give
//! identical pixel memory, carry, enable and backing store.

mod common;

use common::{assert_same, listing, random_state, Rng};
use pp5sim::sim::Program;
use pp5sim::Timing;

#[test]
fn random_programs_agree_with_the_reference() {
    let timing = Timing::default();
    for seed in 0..12 {
        let mut rng = Rng(seed);
        let origin = [(0, 0), (128, 256), (1152, 896)][seed as usize % 3];
        let (mut r, mut m) = random_state(&mut rng, origin);
        let l = listing(&mut rng, 150, if seed % 2 == 0 { 12 } else { 208 });
        let p = Program::new(&l, &timing);
        if seed % 4 == 0 {
            r.run_serial(&p);
        } else {
            r.run(&p);
        }
        m.run(&l);
        assert_same(&r, &m, &format!("seed {seed}"));
    }
}

#[test]
fn routine_listings_agree_with_the_reference() {
    // Routines are long carry chains, which the simulator fuses into runs; random listings
    // seldom are. Run them from random states (random enables included) on both simulators.
    use pp5sim::routines::{Asm, Cond, Field, Sign};
    let f = Field::new;
    let mut asm = Asm::new();
    asm.mul(f(64, 32), f(0, 16), f(16, 16), Sign::Signed, 200);
    asm.add(f(96, 16), f(96, 16), f(64, 16), Sign::Unsigned);
    asm.push(201);
    asm.compare(Cond::Le, f(0, 16), f(16, 16), Sign::Signed);
    asm.min(f(100, 20), f(0, 16), f(16, 16), Sign::Signed);
    asm.else_(201);
    asm.mul_const(f(120, 24), f(0, 16), -12345, Sign::Signed);
    asm.pop(201);
    asm.div(f(150, 8), f(158, 8), f(0, 8), f(16, 8), f(166, 17), f(184, 9));
    asm.shl(f(32, 16), f(32, 16), 3);
    asm.shr(f(40, 16), f(40, 16), 2, Sign::Signed);
    let mut rng = Rng(77);
    let (mut r, mut m) = random_state(&mut rng, (0, 0));
    // The enable stack's slots start cleared in every processor, as the routines require.
    for pe in 0..pp5sim::sim::PES {
        for slot in [200, 201] {
            r.set_bit(pe, slot, false);
            m.pes[pe].mem[slot] = false;
        }
    }
    r.run(&Program::new(&asm.listing, &Timing::default()));
    m.run(&asm.listing);
    assert_same(&r, &m, "routines");
}
