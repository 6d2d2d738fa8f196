//! Every IGC command against exact integer arithmetic: random fields (offsets, widths,
//! signs) and random values in every processor, the expansion run on the simulator, the
//! destination read back and compared with the exact result modulo its width. Edge values
//! (zero, ±1, the extremes of each field) are mixed in. The listing round-trips.

mod common;

use common::Rng;
use pp5sim::command::{parse, BinOp, Command, Cond, Loc, Operand, Script, ScriptLine};
use pp5sim::isa::{Listing, Qee, Timing};
use pp5sim::sim::{Program, Renderer, PES, SIDE};

fn wrap(v: i128, loc: Loc) -> i64 {
    let w = loc.width as u32;
    let low = v & ((1i128 << w) - 1);
    if loc.signed && low >> (w - 1) & 1 == 1 {
        (low - (1i128 << w)) as i64
    } else {
        low as i64
    }
}

fn range(loc: Loc) -> (i128, i128) {
    let w = loc.width as u32;
    if loc.signed {
        (-(1i128 << (w - 1)), (1i128 << (w - 1)) - 1)
    } else {
        (0, (1i128 << w) - 1)
    }
}

/// A value of the field: mostly random, sometimes an edge.
fn value(rng: &mut Rng, loc: Loc) -> i64 {
    let (lo, hi) = range(loc);
    let v = match rng.below(8) {
        0 => lo,
        1 => hi,
        2 => 0,
        3 => 1,
        4 => -1,
        _ => rng.next() as i128,
    };
    wrap(v, loc)
}

/// Lays out fields of the given shapes one after another from a random start.
fn layout(rng: &mut Rng, shapes: &[(u8, bool)]) -> Vec<Loc> {
    let total: usize = shapes.iter().map(|s| s.0 as usize).sum();
    assert!(total <= 208, "shapes too big: {total}");
    let mut at = rng.below((208 - total) as u64 + 1) as u8;
    shapes
        .iter()
        .map(|&(w, s)| {
            let l = Loc::new(at, w, s);
            at += w;
            l
        })
        .collect()
}

fn width(rng: &mut Rng, max: u64) -> u8 {
    match rng.below(4) {
        0 => 1 + rng.below(4) as u8,
        1 => max as u8,
        _ => 1 + rng.below(max) as u8,
    }
}

/// Runs `cmd` on `PES` processors whose `inputs` fields hold values from `gen`, and checks
/// `out` against `want` of the inputs' values.
fn run(cmd: &Command, inputs: &[Loc], out: Loc, rng: &mut Rng, want: &dyn Fn(&[i64]) -> i128) {
    cmd.check().unwrap_or_else(|e| panic!("{cmd}: {e}"));
    let mut listing = Listing::default();
    cmd.expand(&mut listing);
    let program = Program::new(&listing, &Timing::default());
    let mut r = Renderer::new((0, 0));
    let mut values = Vec::with_capacity(PES);
    for pe in 0..PES {
        let v: Vec<i64> = inputs.iter().map(|&l| value(rng, l)).collect();
        for (&l, &x) in inputs.iter().zip(&v) {
            r.set_field(pe, l.offset as usize, l.width as usize, x);
        }
        values.push(v);
    }
    r.run(&program);
    for (pe, v) in values.iter().enumerate() {
        let got = r.field(pe, out.offset as usize, out.width as usize, out.signed);
        let expect = wrap(want(v), out);
        assert_eq!(got, expect, "{cmd} on {v:?} at processor {pe}");
        assert!(r.enable(pe), "{cmd} left processor {pe} disabled");
    }
}

fn operand(rng: &mut Rng, loc: Loc) -> (Operand, Option<i64>) {
    if rng.chance(30) {
        let k = value(rng, loc);
        (Operand::Lit(k), Some(k))
    } else {
        (Operand::Field(loc), None)
    }
}

#[test]
fn arithmetic_and_bitwise_commands_are_exact() {
    let mut rng = Rng(1);
    for trial in 0..400 {
        let op = BinOp::ALL[trial % BinOp::ALL.len()];
        let max = if op == BinOp::Mul { 24 } else { 40 };
        let (wa, wb) = (width(&mut rng, max), width(&mut rng, max));
        let wd = width(&mut rng, if op == BinOp::Mul { 64 } else { 48 });
        let s = [rng.chance(50), rng.chance(50), rng.chance(50)];
        let l = layout(&mut rng, &[(wa, s[0]), (wb, s[1]), (wd, s[2])]);
        let (a, ka) = if op == BinOp::Mul { (Operand::Field(l[0]), None) } else { operand(&mut rng, l[0]) };
        let (b, kb) = operand(&mut rng, l[1]);
        // A square, sometimes.
        let square = op == BinOp::Mul && rng.chance(30);
        let (b, kb) = if square { (a, None) } else { (b, kb) };
        // In place, for the bitwise commands, sometimes.
        let d = if op != BinOp::Mul && ka.is_none() && rng.chance(20) { l[0] } else { l[2] };
        let cmd = Command::Bin { op, d, a, b };
        let inputs = [l[0], l[1]];
        run(&cmd, &inputs, d, &mut rng, &|v| {
            let y = if square { v[0] } else { kb.unwrap_or(v[1]) };
            op.eval(ka.unwrap_or(v[0]) as i128, y as i128)
        });
    }
}

#[test]
fn comparisons_copies_and_selects_are_exact() {
    let mut rng = Rng(2);
    for trial in 0..300 {
        let (wa, wb) = (width(&mut rng, 40), width(&mut rng, 40));
        let wd = width(&mut rng, 40);
        let s = [rng.chance(50), rng.chance(50), rng.chance(50)];
        let l = layout(&mut rng, &[(wa, s[0]), (wb, s[1]), (1, false), (wd, s[2])]);
        let (a, ka) = operand(&mut rng, l[0]);
        let (b, kb) = operand(&mut rng, l[1]);
        let inputs = [l[0], l[1], l[2]];
        let pick = move |v: &[i64]| (ka.unwrap_or(v[0]) as i128, kb.unwrap_or(v[1]) as i128);
        match trial % 4 {
            0 => {
                let cond = Cond::ALL[trial / 4 % 6];
                let d = Loc::new(l[3].offset, 1 + (trial as u8 % 3), false);
                run(&Command::Cmp { cond, d, a, b }, &inputs, d, &mut rng, &|v| {
                    let (x, y) = pick(v);
                    cond.holds(x, y) as i128
                });
            }
            1 => run(&Command::Copy { d: l[3], a }, &inputs, l[3], &mut rng, &|v| pick(v).0),
            2 => run(&Command::Not { d: l[3], a: l[0] }, &inputs, l[3], &mut rng, &|v| !(v[0] as i128)),
            _ => {
                let c = Operand::Field(l[2]);
                run(&Command::Mux { d: l[3], c, a, b }, &inputs, l[3], &mut rng, &|v| {
                    let (x, y) = pick(v);
                    if v[2] != 0 {
                        x
                    } else {
                        y
                    }
                });
            }
        }
    }
}

fn isqrt(n: u128) -> u128 {
    let mut r = (n as f64).sqrt() as u128;
    while r * r > n {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= n {
        r += 1;
    }
    r
}

#[test]
fn division_saturates_its_quotient() {
    let mut rng = Rng(3);
    for _ in 0..200 {
        let (wn, wd, wq) = (width(&mut rng, 34), width(&mut rng, 33), width(&mut rng, 34));
        let top = if rng.chance(50) { 3 } else { 34 };
        let shift = rng.below(top) as u8;
        let work = Command::div_work_bits(wq as usize, wd as usize) as u8;
        // A signed dividend flipped by its own sign bit (the compiler's floor division),
        // or a natural one flipped by nothing.
        let signed = rng.chance(50);
        let l = layout(&mut rng, &[(wn, signed), (wd, false), (wq, false), (work, false)]);
        let n = l[0];
        let flip =
            if signed { Operand::Field(Loc::new(n.offset + n.width - 1, 1, false)) } else { Operand::Lit(0) };
        let cmd = Command::Div { q: l[2], n, shift, flip, d: l[1], work: l[3] };
        let max = (1i128 << wq) - 1;
        run(&cmd, &[l[0], l[1]], l[2], &mut rng, &|v| {
            let x = (v[0] as i128) << shift;
            let (n, d) = (if x < 0 { !x } else { x }, v[1] as i128);
            if d == 0 {
                max
            } else {
                (n / d).min(max)
            }
        });
    }
}

#[test]
fn square_root_saturates_its_root() {
    let mut rng = Rng(4);
    for _ in 0..150 {
        let (wa, wr) = (width(&mut rng, 33), width(&mut rng, 33));
        let top = if rng.chance(50) { 3 } else { 33 };
        let shift = rng.below(top) as u8;
        let work = Command::sqrt_work_bits(wr as usize) as u8;
        let l = layout(&mut rng, &[(wa, false), (wr, false), (work, false)]);
        let cmd = Command::Sqrt { r: l[1], a: l[0], shift, work: l[2] };
        let max = (1u128 << wr) - 1;
        run(&cmd, &[l[0]], l[1], &mut rng, &|v| isqrt((v[0] as u128) << shift).min(max) as i128);
    }
}

#[test]
fn the_evaluator_lands_in_a_field() {
    let mut rng = Rng(5);
    let q = Qee { a: 3, b: -70000, c: 12345, ..Qee::default() };
    let d = Loc::new(40, 40, true);
    let cmd = Command::Eval { d, q };
    let mut listing = Listing::default();
    cmd.expand(&mut listing);
    let mut r = Renderer::new((256, 128));
    r.run(&Program::new(&listing, &Timing::default()));
    for pe in (0..PES).step_by(97) {
        let (x, y) = (256 + (pe % SIDE) as i64, 128 + (pe / SIDE) as i64);
        assert_eq!(r.field(pe, 40, 40, true), q.eval(x, y));
    }
    let _ = rng.next();
}

#[test]
fn listings_round_trip() {
    let mut rng = Rng(6);
    let mut script = Script::default();
    script.lines.push(ScriptLine::Comment("every form".into()));
    let l = |o, w, s| Loc::new(o, w, s);
    let cmds = [
        Command::Copy { d: l(0, 8, true), a: Operand::Lit(-3) },
        Command::Not { d: l(8, 8, false), a: l(0, 8, true) },
        Command::Bin {
            op: BinOp::Mul,
            d: l(16, 40, true),
            a: Operand::Field(l(0, 8, true)),
            b: Operand::Lit(77),
        },
        Command::Cmp {
            cond: Cond::Le,
            d: l(60, 1, false),
            a: Operand::Field(l(0, 8, true)),
            b: Operand::Lit(5),
        },
        Command::Mux {
            d: l(61, 8, false),
            c: Operand::Field(l(60, 1, false)),
            a: Operand::Lit(1),
            b: Operand::Field(l(8, 8, false)),
        },
        Command::Div {
            q: l(0, 8, false),
            n: l(8, 8, false),
            shift: 4,
            flip: Operand::Field(l(60, 1, false)),
            d: l(16, 8, false),
            work: l(30, 18, false),
        },
        Command::Sqrt { r: l(0, 8, false), a: l(8, 16, false), shift: 0, work: l(40, 19, false) },
        Command::Eval { d: l(0, 20, true), q: Qee { a: 1, b: 2, c: 3, ..Qee::default() } },
        Command::Store { block: 7, mem: 176 },
        Command::Load { mem: 0, block: 127 },
    ];
    for c in cmds {
        let note = rng.chance(50).then(|| "from somewhere".to_string());
        script.lines.push(ScriptLine::Command(c, note));
    }
    let text = script.to_string();
    assert_eq!(parse(&text).unwrap(), script, "{text}");
    assert_eq!(parse(&text).unwrap().to_string(), text);
}

#[test]
fn malformed_listings_get_a_line_and_column() {
    for (text, line, col, what) in [
        ("    add m0:8s, m8:8s\n", 1, 21, "expected `,`"),
        ("\n    frob m0:8s\n", 2, 5, "unknown command"),
        ("    copy m200:9s, #1\n", 1, 10, "outside"),
        ("    copy m0:8x, #1\n", 1, 10, "expected a field"),
        ("    div m0:8u, m8:8u, #0, #0, m16:8u, m24:8u\n", 1, 5, "work bits"),
        ("    store b128, m0\n", 1, 11, "block"),
        ("    copy m0:8s, #1 extra\n", 1, 20, "unexpected text"),
    ] {
        let e = parse(text).unwrap_err();
        assert_eq!((e.line, e.col), (line, col), "{text:?}: {e}");
        assert!(e.message.contains(what), "{text:?}: {e}");
    }
}

/// The multiply command against exact products, at more widths and signs than the mixed
/// test reaches: each row adds only the multiplicand's width, so the carry out, the signed
/// top row and the correction for a signed multiplicand are each exercised.
#[test]
fn multiplies_are_exact_at_every_width_and_sign() {
    let mut rng = Rng(7);
    for trial in 0..240 {
        let (wa, wb) = (width(&mut rng, 20), width(&mut rng, 20));
        let wd = if trial % 3 == 0 { width(&mut rng, 44) } else { (wa + wb).min(64) };
        let s = [trial % 2 == 0, trial / 2 % 2 == 0, rng.chance(50)];
        let l = layout(&mut rng, &[(wa, s[0]), (wb, s[1]), (wd, s[2])]);
        let cmd = Command::Bin { op: BinOp::Mul, d: l[2], a: Operand::Field(l[0]), b: Operand::Field(l[1]) };
        run(&cmd, &[l[0], l[1]], l[2], &mut rng, &|v| v[0] as i128 * v[1] as i128);
    }
}

/// A compiled n×n → 2n multiply costs no more than the routine library's shift and add
/// (docs/pp5.md's table), unsigned and signed.
#[test]
fn a_compiled_multiply_costs_no_more_than_the_routine() {
    use pp5sim::routines::{Asm, Field, Sign};
    for n in [8u8, 16] {
        for signed in [false, true] {
            let cmd = Command::Bin {
                op: BinOp::Mul,
                d: Loc::new(100, 2 * n, signed),
                a: Operand::Field(Loc::new(0, n, signed)),
                b: Operand::Field(Loc::new(64, n, signed)),
            };
            let mut listing = Listing::default();
            cmd.expand(&mut listing);
            let mut routine = Asm::new();
            let sign = if signed { Sign::Signed } else { Sign::Unsigned };
            routine.mul(Field::new(100, 2 * n), Field::new(0, n), Field::new(64, n), sign, 200);
            let (compiled, table) = (listing.instrs().count(), routine.cycles());
            assert!(compiled <= table, "{n}×{n} signed={signed}: {compiled} cycles, the routine {table}");
        }
    }
}

/// Running only the first processors (a pass over fewer pixels than a region) gives them
/// the bits a whole run does, the expression evaluator's screen position included, and
/// counts the machine's cycles whole.
#[test]
fn a_run_of_the_first_processors_computes_what_a_whole_run_does() {
    let mut rng = Rng(77);
    let (a, b, d) = (Loc::new(0, 24, true), Loc::new(24, 24, true), Loc::new(48, 24, true));
    let e = Loc::new(72, 32, true);
    let mut listing = Listing::default();
    Command::Bin { op: BinOp::Mul, d, a: Operand::Field(a), b: Operand::Field(b) }.expand(&mut listing);
    Command::Eval { d: e, q: Qee { a: 3, b: -5, c: 11, ..Qee::default() } }.expand(&mut listing);
    let program = Program::new(&listing, &Timing::default());
    for pes in [1, 100, 2048, 2049, 5000, PES] {
        let (mut whole, mut first) = (Renderer::new((128, 256)), Renderer::new((128, 256)));
        for pe in 0..PES {
            let (x, y) = (value(&mut rng, a), value(&mut rng, b));
            for r in [&mut whole, &mut first] {
                r.set_field(pe, a.offset as usize, a.width as usize, x);
                r.set_field(pe, b.offset as usize, b.width as usize, y);
            }
        }
        whole.run(&program);
        first.run_first(&program, pes);
        assert_eq!(whole.cycles, first.cycles);
        for pe in 0..pes {
            for l in [d, e] {
                let (w, f) = (
                    whole.field(pe, l.offset as usize, l.width as usize, true),
                    first.field(pe, l.offset as usize, l.width as usize, true),
                );
                assert_eq!(w, f, "{pes} processors: processor {pe}, {l}");
            }
        }
    }
}
