//! The optimizer keeps every output's bits, and the analyses are sound: random programs
//! agree with their optimized forms on random inputs and parameters (edges included), and
//! no value the interpreter computes falls outside the range the analysis gave it or has a
//! low bit set that the analysis said was zero.

use tcir::interp;
use tcir::ir::Output;
use tcir::passes::{optimize, ranges};
use tcir::random::{self, Rng, Shape};
use tcir::{verify, Program, Value, Verified};

fn run(p: &Program, params: &[i64], cols: &[Vec<i64>], len: usize) -> interp::Outputs {
    let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
    interp::run(p, params, &refs, len).expect("valid buffers")
}

#[test]
fn optimized_programs_compute_the_same_bits() {
    let mut removed = 0;
    let mut total = 0;
    for seed in 0..3000 {
        let mut rng = Rng::new(seed);
        let insts = [12, 30, 80][seed as usize % 3];
        let p = random::program(&mut rng, Shape { insts, ..Shape::default() });
        let o = optimize(&p);
        verify::verify(&o).unwrap_or_else(|e| panic!("seed {seed}: {e:?}\n{p}\n{o}"));
        assert_eq!((&o.inputs, &o.params), (&p.inputs, &p.params), "the interface is kept");
        assert!(o.insts.len() <= p.insts.len());
        removed += p.insts.len() - o.insts.len();
        total += p.insts.len();
        for _ in 0..3 {
            let len = 67;
            let cols = random::inputs(&mut rng, &p, len);
            let params = random::params(&mut rng, &p);
            assert_eq!(run(&o, &params, &cols, len), run(&p, &params, &cols, len), "seed {seed}\n{p}\n{o}");
        }
        // Optimizing twice changes nothing more that matters, and still verifies.
        let twice = optimize(&o);
        verify::verify(&twice).unwrap();
        assert!(twice.insts.len() <= o.insts.len());
    }
    // The generator's programs have dead values, repeated operations and constants to
    // fold, so a working optimizer removes a good share of them.
    assert!(removed * 10 > total, "removed only {removed} of {total} instructions");
}

/// Every value of `p` made an output, so the interpreter shows all of them.
fn expose_all(p: &Program) -> Program {
    let mut q = p.clone();
    q.outputs = (0..p.insts.len())
        .map(|i| Output { name: format!("v{i}"), value: Value::from_u32(i as u32) })
        .collect();
    q
}

#[test]
fn ranges_and_low_zeros_hold_every_value_the_interpreter_computes() {
    for seed in 0..2000 {
        let mut rng = Rng::new(seed ^ 0x5eed);
        let p = random::program(&mut rng, Shape { insts: 40, ..Shape::default() });
        // The optimized form has tighter operations (wrapping forms, folded constants), so
        // check the analysis on both.
        for q in [p.clone(), optimize(&p)] {
            let q = q.into_program();
            let rs = ranges::ranges(&q);
            let zs = ranges::low_zeros(&q, &rs);
            let all = expose_all(&q);
            for _ in 0..3 {
                let len = 50;
                let cols = random::inputs(&mut rng, &q, len);
                let params = random::params(&mut rng, &q);
                let out = run(&all, &params, &cols, len);
                for (i, col) in out.columns.iter().enumerate() {
                    let r = rs[Value::from_u32(i as u32)];
                    if let Some(x) = col.iter().find(|&&x| !r.contains(x as i128)) {
                        panic!("seed {seed}: v{i} = {x} is outside {r:?}\n{q}");
                    }
                    let low = (1i128 << zs[Value::from_u32(i as u32)]) - 1;
                    if let Some(x) = col.iter().find(|&&x| x as i128 & low != 0) {
                        panic!(
                            "seed {seed}: v{i} = {x} is not a multiple of 2^{}\n{q}",
                            zs[Value::from_u32(i as u32)]
                        );
                    }
                }
            }
        }
    }
}

/// Checks that every value of `p` (inputs `x` and `y` of format `f`) lies in its range,
/// with `x` at and next to each of `bounds` and at random values, `y` random.
fn ranges_hold_near(case: usize, p: &tcir::Program, bounds: &[i64], f: tcir::Fixed, rng: &mut Rng) {
    let ty = tcir::Type::Fixed(f);
    let mut xs: Vec<i64> =
        bounds.iter().flat_map(|&k| (-2..=2).map(move |d| k + d)).filter(|&v| f.contains(v)).collect();
    xs.extend((0..20).map(|_| random::raw(rng, ty)));
    let ys: Vec<i64> = xs.iter().map(|_| random::raw(rng, ty)).collect();
    let len = xs.len();
    ranges_hold(case, p, &[xs, ys], len);
}

/// Checks that every value of `p` lies in its range on the input columns `cols`.
fn ranges_hold(case: usize, p: &tcir::Program, cols: &[Vec<i64>], len: usize) {
    let rs = ranges::ranges(p);
    let out = run(&expose_all(p), &[], cols, len);
    for (i, col) in out.columns.iter().enumerate() {
        if let Some(v) = col.iter().find(|&&v| !rs[Value::from_u32(i as u32)].contains(v as i128)) {
            panic!("case {case}: v{i} = {v} is outside {:?}\n{p}", rs[Value::from_u32(i as u32)]);
        }
    }
}

/// A select's arms are bounded by its condition: on values at and next to the compared
/// bound, for every comparison and both operand orders, each arm's range (and what is
/// computed from a selected value) still holds every value the interpreter computes.
#[test]
fn ranges_under_a_select_condition_hold_at_its_edges() {
    use tcir::ir::Builder;
    use tcir::{BinaryOp, CmpOp, Type};
    let mut rng = Rng::new(0xed9e);
    for case in 0..3000 {
        let f = random::fixed(&mut rng);
        let ty = Type::Fixed(f);
        let k = random::raw(&mut rng, ty);
        let op = [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge, CmpOp::Eq, CmpOp::Ne][case % 6];
        let mut b = Builder::new("t");
        let (ix, iy) = (b.declare_input("x", ty), b.declare_input("y", ty));
        let (x, y) = (b.input(ix), b.input(iy));
        let kc = b.constant(ty, k);
        let c = if case % 12 < 6 { b.cmp(op, x, kc) } else { b.cmp(op, kc, x) };
        let c = if case % 5 == 0 { b.unary(tcir::UnaryOp::Not, c) } else { c };
        let yes = b.select(c, x, y);
        let no = b.select(c, y, x);
        let diff = b.binary(BinaryOp::SubWrap, x, kc);
        let arm = b.select(c, diff, kc);
        let both = b.binary(BinaryOp::AddWrap, yes, no);
        let nested = b.select(c, arm, both);
        for (name, v) in [("yes", yes), ("no", no), ("arm", arm), ("nested", nested)] {
            b.output(name, v);
        }
        ranges_hold_near(case, &b.finish(), &[k], f, &mut rng);
    }
}

/// A binary operation of a value and a chain of selects on comparisons of that value (a
/// table's segment index, subtracted from the position) is bounded case by case: on
/// random chains, random comparisons and arms, every operation in either order, values at
/// and next to each compared bound stay within the ranges; and a table's position within
/// its segment is exactly [0, 1].
#[test]
fn ranges_split_on_selects_of_the_other_operand_hold() {
    use tcir::ir::Builder;
    use tcir::{BinaryOp, CmpOp, Type};
    let mut rng = Rng::new(0x5b1e);
    let ops = [
        BinaryOp::Sub,
        BinaryOp::SubWrap,
        BinaryOp::Add,
        BinaryOp::Mul,
        BinaryOp::MulWrap,
        BinaryOp::Min,
        BinaryOp::Max,
    ];
    let cmps = [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge, CmpOp::Eq, CmpOp::Ne];
    for case in 0..3000 {
        let f = random::fixed(&mut rng);
        let ty = Type::Fixed(f);
        let mut b = Builder::new("t");
        let (ix, iy) = (b.declare_input("x", ty), b.declare_input("y", ty));
        let (x, y) = (b.input(ix), b.input(iy));
        let mut bounds = Vec::new();
        let base = random::raw(&mut rng, ty);
        let mut chain = b.constant(ty, base);
        for _ in 0..rng.range(1, 4) {
            let k = random::raw(&mut rng, ty);
            bounds.push(k);
            let kc = b.constant(ty, k);
            let op = cmps[rng.below(6) as usize];
            let c = if rng.chance(50) { b.cmp(op, x, kc) } else { b.cmp(op, kc, x) };
            let arm = match rng.below(3) {
                0 => kc,
                1 => y,
                _ => b.binary(BinaryOp::SubWrap, x, kc),
            };
            chain = if rng.chance(70) { b.select(c, arm, chain) } else { b.select(c, chain, arm) };
        }
        let op = ops[case % ops.len()];
        let r = if case % 2 == 0 { b.binary(op, x, chain) } else { b.binary(op, chain, x) };
        b.output("r", r);
        ranges_hold_near(case, &b.finish(), &bounds, f, &mut rng);
    }
    // A four-entry table's position within its segment, in s15.16.
    let mut b = Builder::new("table");
    let ty = Type::Fixed(tcir::Fixed::DEFAULT);
    let ix = b.declare_input("x", ty);
    let x = b.input(ix);
    let entries: Vec<_> = (0..4).map(|i| b.constant(ty, i << 16)).collect();
    let v = b.table(x, &entries);
    b.output("v", v);
    let p = b.finish();
    let rs = ranges::ranges(&p);
    let t = p
        .insts
        .iter()
        .find(|(_, inst)| matches!(inst.op, tcir::ir::Op::Binary(BinaryOp::Sub, ..)))
        .map(|(v, _)| v)
        .expect("the position minus the segment's index");
    assert_eq!(rs[t], ranges::Range::new(0, 1 << 16), "{p}");
}

/// A linear interpolation `a + t·(b − a)` with a weight `t` in [0, 1] lies between `a` and
/// `b` even where `b − a` saturates, so its sum cannot overflow: on random formats, every
/// form of the difference, product and sum (saturating or wrapping, either operand order)
/// and end values at the type's limits, the ranges hold, and the optimized program (which
/// wraps the sum) computes the same bits.
#[test]
fn interpolations_between_two_values_stay_between_them() {
    use tcir::ir::Builder;
    use tcir::{BinaryOp, Type};
    let mut rng = Rng::new(0x1e49);
    let mut wrapped = 0;
    for case in 0..3000 {
        let f = random::fixed(&mut rng);
        let ft = random::fixed(&mut rng);
        let (ty, tt) = (Type::Fixed(f), Type::Fixed(ft));
        let mut b = Builder::new("lerp");
        let (ia, ib, it) = (b.declare_input("a", ty), b.declare_input("b", ty), b.declare_input("t", tt));
        let (a, e, t) = (b.input(ia), b.input(ib), b.input(it));
        // t clamped to [0, 1] where 1 is representable, else all of a fraction's range; in
        // every sixth case to [0, 2], where the sum can overflow and must saturate.
        let one = if case % 6 == 5 { 2 * ft.one_raw() } else { ft.one_raw() }.min(ft.max_raw());
        let (zero_t, one_t) = (b.constant(tt, 0.max(ft.min_raw())), b.constant(tt, one));
        let t = b.binary(BinaryOp::Max, t, zero_t);
        let t = b.binary(BinaryOp::Min, t, one_t);
        let sub = if case % 3 == 0 { BinaryOp::SubWrap } else { BinaryOp::Sub };
        let d = b.binary(sub, e, a);
        let mul = if case % 2 == 0 { BinaryOp::MulWrap } else { BinaryOp::Mul };
        let p = if case % 4 < 2 { b.binary_to(mul, d, t, ty) } else { b.binary_to(mul, t, d, ty) };
        let add = if case % 5 == 0 { BinaryOp::AddWrap } else { BinaryOp::Add };
        let s = if case % 7 < 4 { b.binary(add, a, p) } else { b.binary(add, p, a) };
        b.output("s", s);
        let prog = Verified::new(b.finish()).expect("verifies");
        let o = optimize(&prog);
        if o.to_string().contains("add.wrap") && add == BinaryOp::Add {
            wrapped += 1;
        }
        let edge = |rng: &mut Rng, ty: Type| match rng.below(4) {
            0 => ty.min_raw(),
            1 => ty.max_raw(),
            _ => random::raw(rng, ty),
        };
        let len = 40;
        let cols: Vec<Vec<i64>> = vec![
            (0..len).map(|_| edge(&mut rng, ty)).collect(),
            (0..len).map(|_| edge(&mut rng, ty)).collect(),
            (0..len).map(|_| edge(&mut rng, tt)).collect(),
        ];
        assert_eq!(run(&o, &[], &cols, len), run(&prog, &[], &cols, len), "case {case}\n{prog}\n{o}");
        ranges_hold(case, &prog, &cols, len);
    }
    // The rule applies in most cases (it needs the difference exact or saturating).
    assert!(wrapped > 1000, "{wrapped} of the saturating sums wrapped");
}
