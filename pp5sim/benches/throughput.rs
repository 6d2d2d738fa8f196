//! Simulator throughput, in simulated processor-bit-operations per second, against the real
//! machine's 16384 processors × 40 MHz = 6.55e11 per Renderer.
//!
//! `cargo bench -p pp5sim`. Figures are medians of repeated runs; docs/perf.md records them.

use pp5sim::isa::{Listing, Timing};
use pp5sim::reference::Machine;
use pp5sim::routines::{Asm, Cond, Field, Sign};
use pp5sim::sim::{real_renderer_rate, Frame, Program, Renderer, PES};
use std::time::Instant;

/// A texture-like mix: multiplies, adds, compares under conditionals, a table lookup.
fn workload() -> Listing {
    let f = Field::new;
    let mut a = Asm::new();
    a.clear_slots(&[200, 201]);
    for round in 0..4u8 {
        let o = round * 8;
        a.mul(f(64, 32), f(o, 16), f(o + 16, 16), Sign::Signed, 200);
        a.add(f(96, 32), f(96, 32), f(64, 32), Sign::Signed);
        a.push(201);
        a.compare(Cond::Lt, f(96, 16), f(o, 16), Sign::Signed);
        a.sub(f(128, 32), f(96, 32), f(64, 32), Sign::Signed);
        a.else_(201);
        a.min(f(128, 32), f(96, 32), f(64, 32), Sign::Signed);
        a.pop(201);
        a.mul_const(f(160, 32), f(128, 32), 0x1234_5678, Sign::Signed);
    }
    let table: Vec<i64> = (0..64).map(|i| i * 1021).collect();
    a.lookup(f(64, 16), f(0, 6), &table, 200);
    a.listing
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// The median and the minimum of `runs` timed calls, after one to warm up. On a shared
/// machine the minimum is the least disturbed run; both are reported.
fn times(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let xs: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    (median(xs), min)
}

fn main() {
    let timing = Timing::default();
    let listing = workload();
    let program = Program::new(&listing, &timing);
    let real = real_renderer_rate(&timing);
    let bit_ops = program.alu_ops as f64 * PES as f64;
    println!("simulator vector instructions: {}", pp5sim::sim::vector_isa());
    println!(
        "workload: {} instructions, {} ALU ops, {} cycles",
        listing.instrs().count(),
        program.alu_ops,
        program.cycles
    );
    println!("real Renderer: {real:.3e} processor-bit-ops/s");

    let report = |what: &str, ops: f64, (median, min): (f64, f64)| {
        println!(
            "{what:<40} median {:.3e} /s = {:.3}x real; best {:.3}x; {:.2} ms",
            ops / median,
            ops / median / real,
            ops / min / real,
            median * 1e3
        );
        ops / median
    };
    let mut r = Renderer::new((0, 0));
    let rate = report("bit-sliced, one Renderer, all cores", bit_ops, times(41, || r.run(&program)));
    let rate_serial =
        report("bit-sliced, one Renderer, one core", bit_ops, times(21, || r.run_serial(&program)));
    for (w, h) in [(640, 512), (1280, 1024)] {
        let mut frame = Frame::new(w, h);
        let n = frame.regions.len() as f64;
        report(
            &format!("bit-sliced, {w}x{h} frame ({n} regions)"),
            bit_ops * n,
            times(9, || frame.run(&program)),
        );
    }

    // The reference simulator, on a short prefix of the workload (it is slow).
    let mut short = Listing::default();
    for i in listing.instrs().take(400) {
        short.push(*i);
    }
    let short_ops =
        short.instrs().filter(|i| matches!(i, pp5sim::Instr::Alu { .. })).count() as f64 * PES as f64;
    let mut m = Machine::new((0, 0));
    let ref_rate = short_ops / times(3, || m.run(&short)).0;
    println!("reference, one Renderer, one core:    {ref_rate:.3e} /s");
    println!(
        "speedup of bit-sliced over reference: {:.0}x (one core), {:.0}x (all cores)",
        rate_serial / ref_rate,
        rate / ref_rate
    );
}
