//! The timing model, and frames of several renderers.

use pp5sim::isa::{parse, Timing};
use pp5sim::routines::{Asm, Field};
use pp5sim::sim::{cycles, Frame, Program};

fn cycles_of(text: &str) -> u64 {
    cycles(&parse(text).expect("parses"), &Timing::default())
}

#[test]
fn alu_and_evaluator_costs() {
    assert_eq!(cycles_of("    add    m0, m1, m2\n    add    m3, m1, m2\n    clc    _\n"), 3);
    assert_eq!(cycles_of("    qee    1, 2, 3\n"), 4);
    assert_eq!(cycles_of("    qee    1, 2, 3, 0, 1, 0\n"), 8);
}

#[test]
fn backing_store_transfers_overlap_other_work() {
    let t = Timing::default().bs_block;
    // A store, then work on other bits: the transfer hides behind the work.
    let mut text = String::from("    store  b0, m0\n");
    for _ in 0..10 {
        text.push_str("    add    m40, m41, m42\n");
    }
    assert_eq!(cycles_of(&text), t.max(11));
    // Work touching the stored bits waits for the transfer.
    assert_eq!(cycles_of("    store  b0, m0\n    copy   m5, 1\n"), t + 1);
    assert_eq!(cycles_of("    store  b0, m0\n    copy   m40, m31\n"), t + 1);
    assert_eq!(cycles_of("    store  b0, m0\n    copy   m40, m32\n"), t.max(2));
    // Transfers wait for the port.
    assert_eq!(cycles_of("    store  b0, m0\n    load   m64, b1\n"), 2 * t);
}

#[test]
fn frames_cover_the_screen_in_regions() {
    let mut asm = Asm::new();
    asm.load_expression(Field::new(0, 16), pp5sim::isa::Qee { a: 1, b: 1000, ..Default::default() });
    let program = Program::new(&asm.listing, &Timing::default());
    for (w, h, regions) in [(640, 512, 20), (1280, 1024, 80), (200, 100, 2)] {
        let mut frame = Frame::new(w, h);
        assert_eq!(frame.regions.len(), regions);
        frame.run(&program);
        let img = frame.field_image(0, 16, false);
        assert_eq!(img.len(), w * h);
        for (i, &v) in img.iter().enumerate().step_by(97) {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            assert_eq!(v, (x + 1000 * y) & 0xffff, "({x}, {y})");
        }
    }
    // 20 regions on 16 renderers take two passes; on 20, one.
    let frame = Frame::new(640, 512);
    let timing = Timing::default();
    let one = program.cycles as f64 / timing.clock_hz as f64;
    assert_eq!(frame.seconds(&program, 16, &timing), 2.0 * one);
    assert_eq!(frame.seconds(&program, 20, &timing), one);
}
