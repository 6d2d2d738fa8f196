//! Every bit-serial routine against integer arithmetic: exhaustively over all operand pairs
//! up to 8 bits, and on random operands at 16 and 32 bits. In every run some processors
//! start disabled: their memory must come out unchanged, and their enable bit off.

mod common;

use common::Rng;
use pp5sim::isa::{Qee, Timing, MEM_BITS};
use pp5sim::routines::{Asm, Cond, Field, Sign};
use pp5sim::sim::{Program, Renderer, PES, SIDE};

const A: Field = Field::new(0, 32);
const B: Field = Field::new(32, 32);

fn value(raw: u64, n: usize, sign: Sign) -> i64 {
    let raw = raw & mask(n);
    match sign {
        Sign::Signed if n < 64 && raw >> (n - 1) & 1 != 0 => raw as i64 - (1i64 << n),
        _ => raw as i64,
    }
}

fn mask(n: usize) -> u64 {
    if n >= 64 {
        !0
    } else {
        (1u64 << n) - 1
    }
}

/// What a routine should leave, for operands (a, b): expected fields and, where the routine
/// changes it, the enable bit of a processor that started enabled.
struct Want {
    fields: Vec<(Field, i64)>,
    enable: Option<bool>,
}

/// Runs `asm` on operand pairs (a in A's low n bits, b in B's) and checks each processor.
fn check(n: usize, sign: Sign, asm: &Asm, pairs: &[(u64, u64)], want: &dyn Fn(i64, i64) -> Want) {
    let program = Program::new(&asm.listing, &Timing::default());
    let mut rng = Rng(n as u64 * 7919 + pairs.len() as u64);
    for chunk in pairs.chunks(PES) {
        let mut r = Renderer::new((0, 0));
        let mut enabled = vec![true; chunk.len()];
        for (pe, &(a, b)) in chunk.iter().enumerate() {
            r.set_field(pe, A.offset as usize, n, a as i64);
            r.set_field(pe, B.offset as usize, n, b as i64);
            enabled[pe] = rng.chance(80);
            r.set_enable(pe, enabled[pe]);
        }
        let before: Vec<Vec<bool>> =
            (0..chunk.len()).map(|pe| (0..MEM_BITS).map(|bit| r.bit(pe, bit)).collect()).collect();
        r.run(&program);
        for (pe, &(a, b)) in chunk.iter().enumerate() {
            let (av, bv) = (value(a, n, sign), value(b, n, sign));
            if !enabled[pe] {
                let after: Vec<bool> = (0..MEM_BITS).map(|bit| r.bit(pe, bit)).collect();
                assert_eq!(after, before[pe], "a disabled processor's memory changed (a={av}, b={bv})");
                assert!(!r.enable(pe), "a disabled processor was enabled (a={av}, b={bv})");
                continue;
            }
            let w = want(av, bv);
            for (f, expect) in &w.fields {
                let got = r.field(pe, f.offset as usize, f.width as usize, false) as u64;
                assert_eq!(got, *expect as u64 & mask(f.width as usize), "a={av}, b={bv}, field {f:?}");
            }
            assert_eq!(r.enable(pe), w.enable.unwrap_or(true), "enable, a={av}, b={bv}");
        }
    }
}

fn exhaustive(n: usize) -> Vec<(u64, u64)> {
    (0..1u64 << n).flat_map(|a| (0..1u64 << n).map(move |b| (a, b))).collect()
}

fn random_pairs(n: usize, count: usize, seed: u64) -> Vec<(u64, u64)> {
    let mut rng = Rng(seed);
    let edges = [0u64, 1, mask(n), mask(n) >> 1, (mask(n) >> 1) + 1, 2];
    (0..count)
        .map(|i| {
            let pick = |rng: &mut Rng, k: usize| {
                if k % 5 == 0 {
                    edges[rng.below(6) as usize]
                } else {
                    rng.next() & mask(n)
                }
            };
            (pick(&mut rng, i), pick(&mut rng, i / 3))
        })
        .collect()
}

/// The operand sets every routine is tested on: all pairs at 1 to 8 bits, random at 16, 32.
fn widths() -> Vec<(usize, Vec<(u64, u64)>)> {
    let mut v: Vec<(usize, Vec<(u64, u64)>)> = (1..=8).map(|n| (n, exhaustive(n))).collect();
    v.push((16, random_pairs(16, PES, 16)));
    v.push((32, random_pairs(32, PES, 32)));
    v
}

fn fields(xs: Vec<(Field, i64)>) -> Want {
    Want { fields: xs, enable: None }
}

#[test]
fn add_sub_neg() {
    for (n, pairs) in widths() {
        let (a, b, d) = (A.sub(0, n), B.sub(0, n), Field::new(64, n as u8));
        for sign in [Sign::Unsigned, Sign::Signed] {
            let mut asm = Asm::new();
            asm.add(d, a, b, sign);
            check(n, sign, &asm, &pairs, &|x, y| fields(vec![(d, x.wrapping_add(y))]));
            let mut asm = Asm::new();
            asm.sub(d, a, b, sign);
            check(n, sign, &asm, &pairs, &|x, y| fields(vec![(d, x.wrapping_sub(y))]));
            let mut asm = Asm::new();
            asm.neg(d, a, sign);
            check(n, sign, &asm, &pairs, &|x, _| fields(vec![(d, x.wrapping_neg())]));
        }
        // In place: a := a + b.
        let mut asm = Asm::new();
        asm.add(a, a, b, Sign::Unsigned);
        check(n, Sign::Unsigned, &asm, &pairs, &|x, y| fields(vec![(a, x.wrapping_add(y))]));
        // Add a constant.
        let k = 0x5a5a_5a5a_i64 & mask(n) as i64;
        let mut asm = Asm::new();
        asm.add_const(d, a, k, Sign::Unsigned);
        check(n, Sign::Unsigned, &asm, &pairs, &|x, _| fields(vec![(d, x + k)]));
    }
}

#[test]
fn shifts_by_copying() {
    for (n, pairs) in widths() {
        let (a, d) = (A.sub(0, n), Field::new(64, n as u8));
        for s in [0, 1, n / 2, n - 1] {
            let mut asm = Asm::new();
            asm.shl(d, a, s);
            check(n, Sign::Unsigned, &asm, &pairs, &|x, _| fields(vec![(d, ((x as u64) << s) as i64)]));
            for sign in [Sign::Unsigned, Sign::Signed] {
                let mut asm = Asm::new();
                asm.shr(d, a, s, sign);
                check(n, sign, &asm, &pairs, &|x, _| fields(vec![(d, x >> s)]));
                // In place.
                let mut asm = Asm::new();
                asm.shr(a, a, s, sign);
                check(n, sign, &asm, &pairs, &|x, _| fields(vec![(a, x >> s)]));
            }
            let mut asm = Asm::new();
            asm.shl(a, a, s);
            check(n, Sign::Unsigned, &asm, &pairs, &|x, _| fields(vec![(a, ((x as u64) << s) as i64)]));
        }
    }
}

#[test]
fn compares_set_enable() {
    for (n, pairs) in widths() {
        let (a, b) = (A.sub(0, n), B.sub(0, n));
        for sign in [Sign::Unsigned, Sign::Signed] {
            for cond in [Cond::Lt, Cond::Le, Cond::Gt, Cond::Ge, Cond::Eq, Cond::Ne] {
                let mut asm = Asm::new();
                asm.compare(cond, a, b, sign);
                check(n, sign, &asm, &pairs, &|x, y| {
                    let holds = match cond {
                        Cond::Lt => x < y,
                        Cond::Le => x <= y,
                        Cond::Gt => x > y,
                        Cond::Ge => x >= y,
                        Cond::Eq => x == y,
                        Cond::Ne => x != y,
                    };
                    Want { fields: vec![], enable: Some(holds) }
                });
            }
        }
    }
}

#[test]
fn min_max_by_compare_and_select() {
    for (n, pairs) in widths() {
        let (a, b, d) = (A.sub(0, n), B.sub(0, n), Field::new(64, n as u8));
        for sign in [Sign::Unsigned, Sign::Signed] {
            let mut asm = Asm::new();
            asm.min(d, a, b, sign);
            check(n, sign, &asm, &pairs, &|x, y| fields(vec![(d, x.min(y))]));
            let mut asm = Asm::new();
            asm.max(b, a, b, sign);
            check(n, sign, &asm, &pairs, &|x, y| fields(vec![(b, x.max(y))]));
        }
    }
}

#[test]
fn multiply_varying_by_varying() {
    for (n, pairs) in widths().into_iter().filter(|(n, _)| *n <= 16) {
        let (a, b, d) = (A.sub(0, n), B.sub(0, n), Field::new(64, 2 * n as u8));
        for sign in [Sign::Unsigned, Sign::Signed] {
            let mut asm = Asm::new();
            asm.mul(d, a, b, sign, 200);
            check(n, sign, &asm, &pairs, &|x, y| fields(vec![(d, x * y)]));
        }
    }
    // 32 × 32 → 64 bits.
    let pairs = random_pairs(32, 4096, 99);
    let d = Field::new(64, 64);
    for sign in [Sign::Unsigned, Sign::Signed] {
        let mut asm = Asm::new();
        asm.mul(d, A, B, sign, 200);
        check(32, sign, &asm, &pairs, &|x, y| fields(vec![(d, (x as i128 * y as i128) as i64)]));
    }
}

#[test]
fn multiply_by_broadcast_constant() {
    for (n, pairs) in widths() {
        let a = A.sub(0, n);
        let d = Field::new(64, 32);
        for k in [0i64, 1, 3, -1, 7, 0x55, -100, 12345, i32::MAX as i64] {
            for sign in [Sign::Unsigned, Sign::Signed] {
                let mut asm = Asm::new();
                asm.mul_const(d, a, k, sign);
                check(n, sign, &asm, &pairs, &|x, _| fields(vec![(d, x.wrapping_mul(k))]));
            }
        }
    }
    // The cost follows the signed digits: 0x7fff_ffff = 2^31 - 1 has two.
    let mut asm = Asm::new();
    asm.mul_const(Field::new(64, 32), A, i32::MAX as i64, Sign::Signed);
    assert_eq!(asm.cycles(), 32 + (32 + 1) + (1 + 1));
}

#[test]
fn divide_and_square_root() {
    for (n, pairs) in widths().into_iter().filter(|(n, _)| *n <= 16) {
        let (a, b) = (A.sub(0, n), B.sub(0, n));
        let (q, r) = (Field::new(64, n as u8), Field::new(80, n as u8));
        let mut asm = Asm::new();
        asm.div(q, r, a, b, Field::new(100, 2 * n as u8 + 1), Field::new(140, n as u8 + 1));
        check(n, Sign::Unsigned, &asm, &pairs, &|x, y| {
            if y == 0 {
                fields(vec![(q, -1), (r, x)])
            } else {
                fields(vec![(q, x / y), (r, x % y)])
            }
        });
    }
    // 32 bits: the memory holds a, b, q, work and trial only if the remainder reuses a's
    // field, which the routine allows (it copies a out first).
    let pairs = random_pairs(32, PES, 3232);
    let (q, r) = (Field::new(64, 32), A);
    let mut asm = Asm::new();
    asm.div(q, r, A, B, Field::new(96, 65), Field::new(161, 33));
    check(32, Sign::Unsigned, &asm, &pairs, &|x, y| {
        if y == 0 {
            fields(vec![(q, -1), (r, x)])
        } else {
            fields(vec![(q, x / y), (r, x % y)])
        }
    });
    for (n, pairs) in widths().into_iter().filter(|(n, _)| n % 2 == 0) {
        let m = n / 2;
        let root = Field::new(64, m as u8);
        let mut asm = Asm::new();
        asm.sqrt(root, A.sub(0, n), Field::new(100, n as u8 + 2), Field::new(140, n as u8 + 2));
        check(n, Sign::Unsigned, &asm, &pairs, &|x, _| {
            fields(vec![(root, (x as f64).sqrt().floor() as i64)])
        });
    }
}

#[test]
fn table_lookup_by_broadcast_and_compare() {
    for (n, pairs) in widths().into_iter().filter(|(n, _)| *n <= 8) {
        let index = A.sub(0, n);
        let d = Field::new(64, 16);
        // A table shorter than the index range: the rest read as 0.
        let table: Vec<i64> =
            (0..(1usize << n).saturating_sub(1).max(1)).map(|i| (i as i64 * 2654435761) & 0xffff).collect();
        let mut asm = Asm::new();
        asm.lookup(d, index, &table, 200);
        check(n, Sign::Unsigned, &asm, &pairs, &|x, _| {
            fields(vec![(d, table.get(x as usize).copied().unwrap_or(0))])
        });
    }
}

#[test]
fn nested_conditionals_through_the_enable_stack() {
    // if a < b { d := 1; if a == 0 { d := 2 } else { d := 3 } } else { d := 4 }
    for (n, pairs) in widths().into_iter().filter(|(n, _)| *n <= 6) {
        let (a, b, d) = (A.sub(0, n), B.sub(0, n), Field::new(64, 4));
        let zero = Field::new(80, n as u8);
        let mut asm = Asm::new();
        asm.clear_slots(&[200, 201]);
        asm.set(zero, 0);
        asm.push(200);
        asm.compare(Cond::Lt, a, b, Sign::Unsigned);
        asm.set(d, 1);
        asm.push(201);
        asm.compare(Cond::Eq, a, zero, Sign::Unsigned);
        asm.set(d, 2);
        asm.else_(201);
        asm.set(d, 3);
        asm.pop(201);
        asm.else_(200);
        asm.set(d, 4);
        asm.pop(200);
        let want = |x: i64, y: i64| {
            let v = if x < y {
                if x == 0 {
                    2
                } else {
                    3
                }
            } else {
                4
            };
            fields(vec![(d, v), (Field::new(200, 2), 0)])
        };
        check(n, Sign::Unsigned, &asm, &pairs, &want);
    }
}

#[test]
fn expression_evaluator_delivers_positions() {
    // Load 3x + 5y - 7 into a 20-bit field of every processor of a renderer off the origin.
    let mut asm = Asm::new();
    let f = Field::new(10, 20);
    asm.load_expression(f, Qee { a: 3, b: 5, c: -7, ..Qee::default() });
    let mut r = Renderer::new((256, 384));
    r.run(&Program::new(&asm.listing, &Timing::default()));
    for pe in [0, 1, 127, 128, 16383, 5000] {
        let (x, y) = (256 + (pe % SIDE) as i64, 384 + (pe / SIDE) as i64);
        assert_eq!(r.field(pe, 10, 20, true), 3 * x + 5 * y - 7);
    }
    // A quadratic expression: x² + y².
    let mut asm = Asm::new();
    asm.load_expression(Field::new(0, 24), Qee { d: 1, f: 1, ..Qee::default() });
    let mut r = Renderer::new((0, 0));
    r.run(&Program::new(&asm.listing, &Timing::default()));
    assert_eq!(r.field(127 * 128 + 100, 0, 24, false), 100 * 100 + 127 * 127);
}
