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
