//! Bit-exactness: kernels against the interpreter on random programs (every primitive,
//! random formats from 1 to 32 bits, edge-heavy values, odd lengths).

use backend_native::Kernel;
use tcir::random::{self, Rng, Shape};
use tcir::{Analyzed, Program, Verified};

/// The options a seed compiles with: every third seed at the quick tier (the single-pass
/// register allocator); with and without the optimizer (the first isolates the backend, the
/// second tests the optimizer and the range-driven lowering it enables); and one, two,
/// three, five or eight groups of four pixels per iteration, or as many as the tier
/// chooses. The seed's digits in a mixed radix pick each, so every combination occurs
/// within 36 consecutive seeds.
fn options(seed: u64) -> Options {
    let tier = if seed % 3 == 0 { backend_native::Tier::Quick } else { backend_native::Tier::Optimized };
    let optimize = seed / 3 % 2 == 0;
    let groups = [None, Some(1), Some(2), Some(3), Some(5), Some(8)][(seed / 6 % 6) as usize];
    Options { optimize, native: backend_native::Options { tier, groups, ..Default::default() } }
}

/// How a test compiles a program: optimized first, as the toolchain does, or as written
/// (which isolates the backend), then with the backend's options.
#[derive(Clone, Copy, Debug, Default)]
struct Options {
    optimize: bool,
    native: backend_native::Options,
}

fn compile_with(p: &Program, options: Options) -> Result<Kernel, backend_native::CompileError> {
    let p = verified(p);
    let analyzed = if options.optimize { Analyzed::optimized(&p) } else { Analyzed::new(p) };
    backend_native::compile_with(&analyzed, options.native)
}

/// A test's program, verified.
fn verified(p: &Program) -> Verified {
    Verified::new(p.clone()).unwrap_or_else(|e| panic!("{e:?}\n{p}"))
}

/// Compiles as the toolchain does by default: optimized, default options.
fn compile(p: &Program) -> Result<Kernel, backend_native::CompileError> {
    compile_with(p, Options { optimize: true, native: Default::default() })
}

/// `len` random raw values (edge-heavy) for each of `prog`'s inputs.
fn raw_columns(rng: &mut Rng, prog: &tcir::Program, len: usize) -> Vec<Vec<i64>> {
    prog.inputs.values().map(|i| (0..len).map(|_| random::raw(rng, i.ty)).collect()).collect()
}

/// Compiles a random program with the seed's [`options`] and checks its kernel against the
/// interpreter.
fn agree(seed: u64, shape: Shape, len: usize) {
    let mut rng = Rng::new(seed);
    let p = random::program(&mut rng, shape);
    let options = options(seed);
    let kernel = compile_with(&p, options).unwrap_or_else(|e| panic!("seed {seed}: {e}\n{p}"));
    let cols = random::inputs(&mut rng, &p, len);
    let params = random::params(&mut rng, &p);
    for params in &param_sets(&kernel, &p, params) {
        agree_on(seed, &p, &kernel, params, &cols, len);
    }
}

/// Random parameters (mostly outside the bounds of a kernel's code for parameters near the
/// program's values), and, where it has such code, the values themselves and the bounds'
/// ends, which run it.
fn param_sets(kernel: &backend_native::Kernel, p: &tcir::Program, random: Vec<i64>) -> Vec<Vec<i64>> {
    let mut sets = vec![random];
    if let Some(bounds) = kernel.param_bounds() {
        sets.push(p.default_params());
        sets.push(bounds.iter().map(|b| b.0).collect());
        sets.push(bounds.iter().map(|b| b.1).collect());
    }
    sets
}

/// Checks `kernel` against the interpreter on one set of parameters and inputs, through the
/// comparison every differential test shares (`tcir::harness::agree`).
fn agree_on(
    seed: u64,
    p: &tcir::Program,
    kernel: &backend_native::Kernel,
    params: &[i64],
    cols: &[Vec<i64>],
    len: usize,
) {
    let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
    let reference = tcir::engine::Interp::new(&verified(p));
    tcir::harness::agree(&reference, &kernel.on(backend_native::Cores::One), params, &refs, len)
        .unwrap_or_else(|e| panic!("seed {seed}: {e}\nas written:\n{p}"));
}

#[test]
fn ten_thousand_random_programs_agree_with_the_interpreter() {
    // NATIVE_DIFF_PROGRAMS raises the count for a longer run.
    let count: u64 =
        std::env::var("NATIVE_DIFF_PROGRAMS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    for seed in 0..count {
        let shape = Shape {
            inputs: 1 + (seed as usize % 4),
            params: seed as usize % 3,
            insts: 1 + (seed as usize % 40),
            outputs: 1 + (seed as usize % 4),
        };
        agree(seed, shape, [1, 2, 3, 4, 5, 7, 17, 64, 130, 15, 33][seed as usize % 11]);
    }
}

/// Random programs that also use the T-code library's generators and operators (noise,
/// waves, sines, Julia, cells, splines, tables), as the front end lowers them.
#[test]
fn random_texture_programs_agree_with_the_interpreter() {
    let count: u64 = std::env::var("NATIVE_DIFF_TEXTURES").ok().and_then(|v| v.parse().ok()).unwrap_or(600);
    for seed in 0..count {
        let mut rng = Rng::new(seed ^ 0x7e47);
        let shape = Shape {
            inputs: 1 + (seed as usize % 4),
            params: seed as usize % 3,
            insts: 8 + (seed as usize % 24),
            outputs: 2,
        };
        let p = random::texture_program(&mut rng, shape);
        let kernel = compile_with(&p, options(seed)).unwrap_or_else(|e| panic!("seed {seed}: {e}\n{p}"));
        let len = [1, 5, 37, 130][seed as usize % 4];
        let cols = random::inputs(&mut rng, &p, len);
        let params = random::params(&mut rng, &p);
        for params in &param_sets(&kernel, &p, params) {
            agree_on(seed, &p, &kernel, params, &cols, len);
        }
    }
}

/// Inputs that repeat each value over runs of 16 pixels (an iteration of four groups), in
/// every other run, make every condition hold alike across those iterations: the kernels'
/// jumps over skippable regions are taken there, and must give the same bits.
#[test]
fn programs_taking_their_jumps_agree_with_the_interpreter() {
    // NATIVE_DIFF_JUMPS raises the count for a longer run.
    let count: u64 = std::env::var("NATIVE_DIFF_JUMPS").ok().and_then(|v| v.parse().ok()).unwrap_or(600);
    let (mut compiled, mut with_jumps) = (0, 0);
    for seed in 0..count {
        let mut rng = Rng::new(seed ^ 0x0ddba11);
        // Up to 300 instructions: long enough for several jumps, landings and jumps past
        // landings.
        let shape = Shape { inputs: 2, params: 2, insts: 60 + (seed as usize % 9) * 30, outputs: 3 };
        let p = random::program(&mut rng, shape);
        let kernel = compile_with(&p, options(seed)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        compiled += 1;
        if kernel.jumps() == 0 {
            continue;
        }
        with_jumps += 1;
        let len = 16 * 12 + 5;
        let mut cols = random::inputs(&mut rng, &p, len);
        for c in cols.iter_mut() {
            for run in (0..len).step_by(32) {
                let v = c[run];
                c[run..(run + 16).min(len)].fill(v);
            }
        }
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        for params in param_sets(&kernel, &p, random::params(&mut rng, &p)) {
            let want = tcir::interp::run(&p, &params, &refs, len).expect("interpreter runs");
            let got = kernel.run_canonical(&params, &refs, len).expect("kernel runs");
            assert_eq!(
                got,
                want,
                "seed {seed}, params {params:?}\n{p}\noptimized:\n{}",
                tcir::passes::optimize(&p)
            );
        }
    }
    // The generator's selects give a good share of programs something to jump over (fewer
    // where a jump would leave a reused stretch of values of some of the inputs).
    assert!(with_jumps * 6 > compiled, "only {with_jumps} of {compiled} kernels have jumps");
}

/// Inputs that repeat from one iteration to the next, as V and D do along a row: kernels
/// reuse what they computed from them, and must give the same bits. Each input column is
/// chosen from four patterns: random pixels; runs of a random length (from 1 to 80 pixels,
/// so that a run ends anywhere in an iteration of any groups); one value throughout but for
/// single pixels changed here and there (one lane of one group differs); one value
/// throughout.
#[test]
fn programs_reusing_values_of_repeating_inputs_agree_with_the_interpreter() {
    // NATIVE_DIFF_REPEATS raises the count for a longer run.
    let count: u64 = std::env::var("NATIVE_DIFF_REPEATS").ok().and_then(|v| v.parse().ok()).unwrap_or(600);
    let (mut compiled, mut reusing) = (0, 0);
    for seed in 0..count {
        let mut rng = Rng::new(seed ^ 0x5eed_cafe);
        let shape = Shape {
            inputs: 2 + seed as usize % 3,
            params: 2,
            insts: 30 + (seed as usize % 8) * 30,
            outputs: 3,
        };
        let p = random::program(&mut rng, shape);
        let kernel = compile_with(&p, options(seed)).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        compiled += 1;
        if kernel.reuses() == 0 {
            continue;
        }
        reusing += 1;
        let len = 32 * 9 + 7;
        let mut cols = random::inputs(&mut rng, &p, len);
        for (c, input) in cols.iter_mut().zip(p.inputs.values()) {
            match rng.below(4) {
                0 => {}
                1 => {
                    let mut at = 0;
                    while at < len {
                        let run = 1 + rng.below(80) as usize;
                        let v = c[at];
                        c[at..(at + run).min(len)].fill(v);
                        at += run;
                    }
                }
                2 => {
                    let v = c[0];
                    c.fill(v);
                    for _ in 0..4 {
                        let at = rng.below(len as u64) as usize;
                        c[at] = random::raw(&mut rng, input.ty);
                    }
                }
                _ => {
                    let v = c[0];
                    c.fill(v);
                }
            }
        }
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        for params in param_sets(&kernel, &p, random::params(&mut rng, &p)) {
            let want = tcir::interp::run(&p, &params, &refs, len).expect("interpreter runs");
            let got = kernel.run_canonical(&params, &refs, len).expect("kernel runs");
            assert_eq!(
                got,
                want,
                "seed {seed}, params {params:?}\n{p}\noptimized:\n{}",
                tcir::passes::optimize(&p)
            );
        }
    }
    // Random programs have many selects, and often jumps that would pass over more where
    // written than gathered, so a share of them keeps its order (and reuses nothing).
    assert!(reusing * 5 > compiled, "only {reusing} of {compiled} kernels reuse values");
}

#[test]
fn long_programs_agree_with_the_interpreter() {
    // NATIVE_DIFF_LONG raises the count for a longer run.
    let count: u64 = std::env::var("NATIVE_DIFF_LONG").ok().and_then(|v| v.parse().ok()).unwrap_or(100);
    for seed in 0..count {
        // 300 or 400 instructions, compiled with the seed's options.
        let insts = 300 + 100 * (seed as usize / 2 % 2);
        agree(1_000_000 + seed, Shape { inputs: 4, params: 3, insts, outputs: 4 }, 37);
    }
}

/// A kernel whose four groups would take more machine code than the budget is compiled
/// with fewer, and still gives the interpreter's bits: a sum of 24 pairs of sine waves,
/// larger than any stdlib texture, every value live.
#[test]
fn kernels_over_the_code_budget_interleave_fewer_groups() {
    use tcir::{Builder, Fixed, Type};
    let s15_16 = Fixed::DEFAULT;
    let mut b = Builder::new("waves");
    let (iu, iv) = (b.declare_input("U", Type::Fixed(s15_16)), b.declare_input("V", Type::Fixed(s15_16)));
    let (pf, pg) = (b.declare_param("freq", s15_16, 1 << 16), b.declare_param("gain", s15_16, 1 << 15));
    let (u, v, freq, gain) = (b.input(iu), b.input(iv), b.param(pf), b.param(pg));
    let s = b.sines(u, v, 24, freq, gain);
    b.output("s", s);
    let p = b.finish();
    let kernel = compile(&p).expect("compiles");
    let groups = kernel.pixels_per_iteration() / 4;
    assert!((1..4).contains(&groups), "{} instructions, {groups} groups", p.insts.len());
    let mut rng = Rng::new(4242);
    let len = 4 * 12 + 3;
    let cols = random::inputs(&mut rng, &p, len);
    let params = random::params(&mut rng, &p);
    let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
    let want = tcir::interp::run(&p, &params, &refs, len).expect("interpreter runs");
    assert_eq!(kernel.run_canonical(&params, &refs, len).expect("kernel runs"), want);
}

/// `sqrt` and `div` between many formats, on values at the range edges and around perfect
/// squares, where the inline code's fix-ups matter.
#[test]
fn sqrt_and_div_agree_across_formats() {
    use tcir::{BinaryOp, Builder, Type};
    let mut rng = Rng::new(77);
    for case in 0..600 {
        let (ta, tb, tr) = (random::fixed(&mut rng), random::fixed(&mut rng), random::fixed(&mut rng));
        let mut b = Builder::new("t");
        let (ia, ib) = (b.declare_input("a", Type::Fixed(ta)), b.declare_input("b", Type::Fixed(tb)));
        let (a, d) = (b.input(ia), b.input(ib));
        let s = b.sqrt(a, Type::Fixed(tr));
        let q = b.binary_to(BinaryOp::Div, a, d, Type::Fixed(tr));
        b.output("s", s);
        b.output("q", q);
        let p = b.finish();
        let kernel = compile(&p).expect("compiles");
        let mut xs: Vec<i64> = (0..40).map(|_| random::raw(&mut rng, Type::Fixed(ta))).collect();
        for k in [1i64, 2, 3, 1 << 10, 46340, 65535, 3037000499] {
            for v in [k * k - 1, k * k, k * k + 1] {
                if ta.contains(v) {
                    xs.push(v);
                }
            }
        }
        let ds: Vec<i64> = (0..xs.len()).map(|_| random::raw(&mut rng, Type::Fixed(tb))).collect();
        let cols: [&[i64]; 2] = [&xs, &ds];
        let want = tcir::interp::run(&p, &[], &cols, xs.len()).expect("runs");
        assert_eq!(
            kernel.run_canonical(&[], &cols, xs.len()).expect("runs"),
            want,
            "case {case}: {ta} / {tb} -> {tr}"
        );
    }
}

/// Products whose rounded value lands just inside and just outside the 32-bit result's
/// range, for every shift k from 1 to 31: squares (only the maximum can bind), products of
/// a nonpositive and a nonnegative factor (only the minimum), and of any signs.
#[test]
fn products_at_the_edges_of_a_32_bit_result_saturate_exactly() {
    use tcir::{BinaryOp, Builder, Fixed, Type};
    let mut rng = Rng::new(31);
    for k in 1u8..=31 {
        // s(31−fa).fa × s31.0 → s(31−fr).fr with fa − fr = k; factors of any size.
        let fa = k.clamp(16, 31);
        let (ta, tb) =
            (Fixed { signed: true, int_bits: 31 - fa, frac_bits: fa }, Fixed::new(true, 31, 0).unwrap());
        let tr = Fixed { signed: true, int_bits: 31 - (fa - k), frac_bits: fa - k };
        let mut b = Builder::new("t");
        let (ia, ib) = (b.declare_input("a", Type::Fixed(ta)), b.declare_input("b", Type::Fixed(tb)));
        let (x, y) = (b.input(ia), b.input(ib));
        let any = b.binary_to(BinaryOp::Mul, x, y, Type::Fixed(tr));
        // x² drops 2·fa − fr2 = k bits too.
        let fr2 = 2 * fa - k;
        let tsq = Fixed { signed: true, int_bits: 31 - fr2, frac_bits: fr2 };
        let square = b.binary_to(BinaryOp::Mul, x, x, Type::Fixed(tsq));
        let (zero_a, zero_b) = (b.constant(Type::Fixed(ta), 0), b.constant(Type::Fixed(tb), 0));
        let neg = b.binary(BinaryOp::Min, x, zero_a);
        let pos = b.binary(BinaryOp::Max, y, zero_b);
        let nonpositive = b.binary_to(BinaryOp::Mul, neg, pos, Type::Fixed(tr));
        b.output("any", any);
        b.output("square", square);
        b.output("nonpositive", nonpositive);
        let p = b.finish();
        let kernel = compile(&p).expect("compiles");
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        // The bounds of the exact product: ±2^(31+k).
        let edge = 1i128 << (31 + k);
        for _ in 0..800 {
            let a = rng.range(1, i32::MAX as i64) >> rng.below(31);
            let a = a.max(1) * if rng.chance(50) { -1 } else { 1 };
            for target in [edge, -edge] {
                let y = (target / a as i128) as i64;
                for dy in -2..=2 {
                    xs.push(a);
                    ys.push((y + dy).clamp(i32::MIN as i64, i32::MAX as i64));
                }
            }
            // Squares at the edge: a near 2^((31+k)/2).
            let r = (edge as f64).sqrt() as i64;
            let j = (r + rng.range(-3, 3)).clamp(i32::MIN as i64, i32::MAX as i64);
            xs.push(j);
            ys.push(j);
            xs.push(-j);
            ys.push(j);
        }
        let cols: [&[i64]; 2] = [&xs, &ys];
        let want = tcir::interp::run(&p, &[], &cols, xs.len()).expect("runs");
        assert_eq!(kernel.run_canonical(&[], &cols, xs.len()).expect("runs"), want, "k = {k}");
    }
}

/// Quotients just below, at and just above integers, with dividends up to the 2^53 limit of
/// the `f64` division: where a rounding error would show if the argument for its
/// exactness were wrong.
#[test]
fn division_near_integer_quotients_is_exact() {
    use tcir::{BinaryOp, Builder, Fixed, Type};
    let mut rng = Rng::new(5);
    // e = Fb + Fr − Fa from 0 to 21: s31.0 / s31.0 → s(31−e).e scales a by 2^e, so |a|·2^e
    // reaches 2^52.
    for e in 0u8..=21 {
        let t = Fixed { signed: true, int_bits: 31, frac_bits: 0 };
        let tr = Fixed { signed: true, int_bits: 31 - e, frac_bits: e };
        let mut b = Builder::new("t");
        let (ia, ib) = (b.declare_input("a", Type::Fixed(t)), b.declare_input("b", Type::Fixed(t)));
        let (x, d) = (b.input(ia), b.input(ib));
        let q = b.binary_to(BinaryOp::Div, x, d, Type::Fixed(tr));
        b.output("q", q);
        let p = b.finish();
        let kernel = compile(&p).expect("compiles");
        let (mut xs, mut ds) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            let d = match rng.below(3) {
                0 => rng.range(1, 1000),
                1 => rng.range(1, i32::MAX as i64),
                _ => -rng.range(1, 1 << 20),
            };
            // a·2^e = m·d + r with r in {-1, 0, 1} (mod d): quotients at an integer's edge.
            let m = rng.range(-(1i64 << (30 + e)), 1i64 << (30 + e)) / d;
            let n = m * d + rng.range(-1, 1);
            let a = (n >> e).clamp(i32::MIN as i64, i32::MAX as i64);
            for a in [a - 1, a, a + 1] {
                xs.push(a.clamp(i32::MIN as i64, i32::MAX as i64));
                ds.push(d);
            }
        }
        let cols: [&[i64]; 2] = [&xs, &ds];
        let want = tcir::interp::run(&p, &[], &cols, xs.len()).expect("runs");
        assert_eq!(kernel.run_canonical(&[], &cols, xs.len()).expect("runs"), want, "e = {e}");
    }
}

/// Square roots of values next to perfect squares, with scaled radicands up to the 2^52
/// limit of the `f64` root.
#[test]
fn square_roots_next_to_perfect_squares_are_exact() {
    use tcir::{Builder, Fixed, Type};
    let mut rng = Rng::new(9);
    for fa in 0u8..=1 {
        for fr in 0u8..=10 {
            let ta = Fixed { signed: true, int_bits: 31 - fa, frac_bits: fa };
            let tr = Fixed { signed: true, int_bits: 31 - fr, frac_bits: fr };
            let mut b = Builder::new("t");
            let ia = b.declare_input("a", Type::Fixed(ta));
            let x = b.input(ia);
            let r = b.sqrt(x, Type::Fixed(tr));
            b.output("r", r);
            let p = b.finish();
            let kernel = compile(&p).expect("compiles");
            let mut xs = vec![i32::MAX as i64, i32::MIN as i64, 0, 1, 2, 3, 4];
            for _ in 0..3000 {
                let j = rng.range(1, 46340);
                xs.extend([j * j - 1, j * j, j * j + 1]);
                xs.push(rng.range(0, i32::MAX as i64));
            }
            let cols: [&[i64]; 1] = [&xs];
            let want = tcir::interp::run(&p, &[], &cols, xs.len()).expect("runs");
            assert_eq!(kernel.run_canonical(&[], &cols, xs.len()).expect("runs"), want, "{ta} -> {tr}");
        }
    }
}

/// A square whose factor is a multiple of 2^30: the kernel divides the two factors by
/// different powers of two before multiplying, so the product is no longer a square and
/// its saturation must still be checked (found by a run of a million random programs).
#[test]
fn a_square_of_a_shifted_value_saturates() {
    let p = tcir::text::parse(
        "program p
    input x: s8.23
    v0: s8.23 = input x
    v1: s8.23 = shl v0, 30
    v2: u9.2 = mul v1, v1
    output y = v2
end
",
    )
    .expect("parses");
    let kernel = compile(&p).expect("compiles");
    let xs: Vec<i64> = vec![i32::MAX as i64, i32::MIN as i64, 1, -1, 0, 3, 1 << 20, -(1 << 20)];
    let cols: [&[i64]; 1] = [&xs];
    let want = tcir::interp::run(&p, &[], &cols, xs.len()).expect("runs");
    assert_eq!(kernel.run_canonical(&[], &cols, xs.len()).expect("runs"), want);
}

/// Products of a value converted to more fraction bits (`s15.16` to `s1.30`, as the sines
/// do): the kernels multiply the value before the conversion where the conversion only
/// appended zero bits, and must still saturate and round like the interpreter, also for
/// squares and where the conversion itself saturates.
#[test]
fn products_of_widened_conversions_agree() {
    use tcir::{BinaryOp, Builder, Fixed, Type};
    let mut rng = Rng::new(0xc0de);
    let (mut compiled, mut narrow_inputs) = (0, 0);
    for case in 0..1500 {
        let ta = random::fixed(&mut rng);
        // More fraction bits than the input's, in a random width.
        let extra = 1 + rng.below(16) as u8;
        let frac = (ta.frac_bits + extra).min(31);
        let signed = rng.chance(80);
        let int = rng.below(u64::from(32 - frac - u8::from(signed)) + 1) as u8;
        let tc = Fixed { signed, int_bits: int, frac_bits: frac };
        if tc.width() == 0 || tc.width() > 32 || tc.frac_bits <= ta.frac_bits {
            continue;
        }
        let (tb, tr, ts) = (random::fixed(&mut rng), random::fixed(&mut rng), random::fixed(&mut rng));
        let mut b = Builder::new("t");
        let (ia, ib) = (b.declare_input("a", Type::Fixed(ta)), b.declare_input("b", Type::Fixed(tb)));
        let (a, y) = (b.input(ia), b.input(ib));
        // Narrowed first on some cases, so that the conversion cannot saturate.
        let a = if rng.chance(50) {
            narrow_inputs += 1;
            let k = b.constant(Type::Fixed(ta), ta.one_raw().min(ta.max_raw()) >> rng.below(4));
            b.binary(BinaryOp::Min, a, k)
        } else {
            a
        };
        let c = b.convert(a, Type::Fixed(tc));
        let op = if rng.chance(50) { BinaryOp::Mul } else { BinaryOp::MulWrap };
        let p = b.binary_to(op, c, y, Type::Fixed(tr));
        let sq = b.binary_to(op, c, c, Type::Fixed(ts));
        b.output("p", p);
        b.output("sq", sq);
        let prog = b.finish();
        let kernel = compile(&prog).unwrap_or_else(|e| panic!("case {case}: {e}\n{prog}"));
        compiled += 1;
        let len = 64;
        let cols = raw_columns(&mut rng, &prog, len);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&prog, &[], &refs, len).expect("runs");
        let got = kernel.run_canonical(&[], &refs, len).expect("runs");
        assert_eq!(got, want, "case {case}\n{prog}");
    }
    assert!(compiled > 1000 && narrow_inputs > 400, "{compiled} programs, {narrow_inputs} narrowed");
}

/// Wrapping and fitting products whose one factor has bits to spare, the case where the
/// kernels shift that factor up and take the products' high halves: clamped factors of
/// random formats, several products sharing one factor (as a polynomial's steps share x²),
/// squares, and results of every format, so that the rounding shift runs from 1 to 32.
#[test]
fn products_read_from_their_high_halves_agree() {
    use tcir::{BinaryOp, Builder, Type};
    let mut rng = Rng::new(0x41617);
    let mut compiled = 0;
    for case in 0..1500 {
        let ta = random::fixed(&mut rng);
        let mut b = Builder::new("t");
        let ids: Vec<_> = (0..3).map(|i| b.declare_input(&format!("in{i}"), Type::Fixed(ta))).collect();
        let ins: Vec<_> = ids.iter().map(|&id| b.input(id)).collect();
        // The shared factor, clamped to a random part of its range.
        let lo = random::raw(&mut rng, Type::Fixed(ta)) >> rng.below(20);
        let hi = random::raw(&mut rng, Type::Fixed(ta)) >> rng.below(20);
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let (lo, hi) = (b.constant(Type::Fixed(ta), lo), b.constant(Type::Fixed(ta), hi));
        let x = b.binary(BinaryOp::Max, ins[0], lo);
        let x = b.binary(BinaryOp::Min, x, hi);
        for (k, &other) in ins[1..].iter().chain([&x]).enumerate() {
            let tr = random::fixed(&mut rng);
            let op = if rng.chance(70) { BinaryOp::MulWrap } else { BinaryOp::Mul };
            let p = b.binary_to(op, x, other, Type::Fixed(tr));
            b.output(&format!("p{k}"), p);
        }
        // A chain, as a polynomial: x · (x · other + other).
        let t = b.binary_to(BinaryOp::MulWrap, x, ins[1], Type::Fixed(ta));
        let t = b.binary(BinaryOp::AddWrap, t, ins[2]);
        let t = b.binary_to(BinaryOp::MulWrap, t, x, Type::Fixed(ta));
        b.output("chain", t);
        let prog = b.finish();
        compiled += 1;
        let len = 67;
        let cols = raw_columns(&mut rng, &prog, len);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&prog, &[], &refs, len).expect("runs");
        for tier in [backend_native::Tier::Optimized, backend_native::Tier::Quick] {
            let kernel = compile_with(
                &prog,
                Options { optimize: true, native: backend_native::Options { tier, ..Default::default() } },
            )
            .unwrap_or_else(|e| panic!("case {case}: {e}\n{prog}"));
            let got = kernel.run_canonical(&[], &refs, len).expect("runs");
            assert_eq!(got, want, "case {case}, {tier:?}\n{prog}");
        }
    }
    assert_eq!(compiled, 1500);
}

/// Saturating 32-bit sums and differences where one operand is uniform or never changes
/// sign, the cases the kernels compute as a clamp and a plain add: every position of the
/// bounding operand, parameters at the limits, and operands clamped to one side of zero
/// (at most −1 or 0, at least 0 or 1).
#[test]
fn saturating_sums_with_a_bounding_operand_agree() {
    use tcir::{BinaryOp, Builder, Fixed, Type};
    let t = Type::Fixed(Fixed::DEFAULT);
    let mut rng = Rng::new(0x5a7);
    let mut b = Builder::new("sums");
    let (ia, ib) = (b.declare_input("a", t), b.declare_input("b", t));
    let ip = b.declare_param("p", Fixed::DEFAULT, 0);
    let (a, x, p) = (b.input(ia), b.input(ib), b.param(ip));
    let (zero, one, minus_one) = (b.constant(t, 0), b.constant(t, 1), b.constant(t, -1));
    let at_least_0 = b.binary(BinaryOp::Max, x, zero);
    let at_least_1 = b.binary(BinaryOp::Max, x, one);
    let at_most_0 = b.binary(BinaryOp::Min, x, zero);
    let at_most_minus_1 = b.binary(BinaryOp::Min, x, minus_one);
    let mut k = 0;
    for bound in [p, at_least_0, at_least_1, at_most_0, at_most_minus_1] {
        for op in [BinaryOp::Add, BinaryOp::Sub] {
            for (l, r) in [(a, bound), (bound, a)] {
                let v = b.binary(op, l, r);
                b.output(&format!("o{k}"), v);
                k += 1;
            }
        }
    }
    let prog = b.finish();
    let len = 301;
    let edges = [i32::MIN as i64, i32::MIN as i64 + 1, -1, 0, 1, i32::MAX as i64 - 1, i32::MAX as i64];
    let kernels: Vec<_> = [backend_native::Tier::Optimized, backend_native::Tier::Quick]
        .into_iter()
        .flat_map(|tier| {
            [true, false].map(|optimize| Options {
                optimize,
                native: backend_native::Options { tier, ..Default::default() },
            })
        })
        .map(|options| (options, compile_with(&prog, options).expect("compiles")))
        .collect();
    for round in 0..200 {
        let mut cols = random::inputs(&mut rng, &prog, len);
        for (i, c) in cols.iter_mut().enumerate() {
            for (j, v) in c.iter_mut().enumerate().filter(|(j, _)| j % 3 == i) {
                *v = edges[(j + round) % edges.len()];
            }
        }
        let params = [if round < 7 { edges[round] } else { random::raw(&mut rng, t) }];
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&prog, &params, &refs, len).expect("runs");
        for (options, kernel) in &kernels {
            let got = kernel.run_canonical(&params, &refs, len).expect("runs");
            assert_eq!(got, want, "round {round}, {options:?}, p = {}", params[0]);
        }
    }
}

/// Selects on one bit of a value, `(x & 2^b) != 0` or `== 0` with the operands either way
/// round, which the kernels compute by shifting the bit to the top of each lane: every bit
/// of random formats, arms of other formats, and a bit tested by several selects.
#[test]
fn selects_on_one_bit_agree() {
    use tcir::{BinaryOp, Builder, CmpOp, Type};
    let mut rng = Rng::new(0xb175);
    for case in 0..300 {
        let tx = random::fixed(&mut rng);
        let tr = random::fixed(&mut rng);
        let mut b = Builder::new("bits");
        let ix = b.declare_input("x", Type::Fixed(tx));
        let (ia, ib) = (b.declare_input("a", Type::Fixed(tr)), b.declare_input("b", Type::Fixed(tr)));
        let (x, ya, yb) = (b.input(ix), b.input(ia), b.input(ib));
        let zero = b.constant(Type::Fixed(tx), 0);
        let mut k = 0;
        for bit in 0..32 {
            let raw = 1i64 << bit;
            if !tx.contains(raw) {
                continue;
            }
            let m = b.constant(Type::Fixed(tx), raw);
            let masked =
                if bit % 2 == 0 { b.binary(BinaryOp::And, x, m) } else { b.binary(BinaryOp::And, m, x) };
            let op = if bit % 3 == 0 { CmpOp::Eq } else { CmpOp::Ne };
            let c = if bit % 4 < 2 { b.cmp(op, masked, zero) } else { b.cmp(op, zero, masked) };
            for (yes, no) in [(ya, yb), (yb, ya)] {
                let v = b.select(c, yes, no);
                b.output(&format!("s{k}"), v);
                k += 1;
            }
        }
        if k == 0 {
            // A one-bit signed format holds no power of two.
            continue;
        }
        let prog = b.finish();
        let len = 45;
        let cols = raw_columns(&mut rng, &prog, len);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&prog, &[], &refs, len).expect("runs");
        for optimize in [true, false] {
            let options = Options { optimize, native: Default::default() };
            let kernel = compile_with(&prog, options).unwrap_or_else(|e| panic!("case {case}: {e}"));
            let got = kernel.run_canonical(&[], &refs, len).expect("runs");
            assert_eq!(got, want, "case {case}, optimized {optimize}\n{prog}");
        }
    }
}

/// Quotients clamped to constant bounds (a wave's ramp, clamped to [0, 1]): the kernels
/// clamp the `f64` quotient before rounding it, and from a lower bound of 0 up skip the
/// floor. Random formats and bounds, both orders of the minimum and the maximum and of
/// their operands, bounds that cross, divisors that may be zero, and dividends whose
/// quotients land next to either bound.
#[test]
fn divisions_clamped_to_constants_agree() {
    use tcir::{BinaryOp, Builder, Type, UnaryOp};
    let mut rng = Rng::new(0xc1a3);
    let (mut in_f64, mut fused) = (0, 0);
    for case in 0..400 {
        let (ta, tb, tr) = (random::fixed(&mut rng), random::fixed(&mut rng), random::fixed(&mut rng));
        let (ta, tb, tr) = (Type::Fixed(ta), Type::Fixed(tb), Type::Fixed(tr));
        let f = tr.fixed().expect("fixed");
        let mut b = Builder::new("clamped");
        let (ia, ib) = (b.declare_input("a", ta), b.declare_input("b", tb));
        let (a, d) = (b.input(ia), b.input(ib));
        // Half the divisors never negative (the zero divisor then needs no fix-up).
        let d = if case % 2 == 0 { b.unary(UnaryOp::Abs, d) } else { d };
        let q = b.binary_to(BinaryOp::Div, a, d, tr);
        let bound = |rng: &mut Rng| match rng.below(4) {
            0 => 0,
            1 => (1i64 << f.frac_bits).min(f.max_raw()),
            _ => random::raw(rng, tr),
        };
        let (lo, hi) = (bound(&mut rng), bound(&mut rng));
        let (lo, hi) = if rng.below(8) == 0 { (lo, hi) } else { (lo.min(hi), lo.max(hi)) };
        let (clo, chi) = (b.constant(tr, lo), b.constant(tr, hi));
        let (first, second) =
            if case % 3 == 0 { (BinaryOp::Min, BinaryOp::Max) } else { (BinaryOp::Max, BinaryOp::Min) };
        let (c1, c2) = if first == BinaryOp::Max { (clo, chi) } else { (chi, clo) };
        let m = if case % 5 < 2 { b.binary(first, q, c1) } else { b.binary(first, c1, q) };
        let m = if case % 7 < 3 { b.binary(second, m, c2) } else { b.binary(second, c2, m) };
        b.output("clamped", m);
        let prog = b.finish();
        let len = 301;
        let mut cols = raw_columns(&mut rng, &prog, len);
        // Dividends whose quotients lie at the bounds: a ≈ bound·d / 2^e.
        let (fa, fb) = (ta.fixed().expect("fixed"), tb.fixed().expect("fixed"));
        let e = fb.frac_bits as i32 + f.frac_bits as i32 - fa.frac_bits as i32;
        let (dividends, divisors) = cols.split_at_mut(1);
        for (i, (a, &dv)) in dividends[0].iter_mut().zip(&divisors[0]).take(len / 2).enumerate() {
            let target = if i % 2 == 0 { lo } else { hi } as i128 + rng.range(-1, 1) as i128;
            let n = target * (dv as i128).abs();
            let near = if e >= 0 { n >> e } else { n << -e } + rng.range(-1, 1) as i128;
            *a = near.clamp(fa.min_raw() as i128, fa.max_raw() as i128) as i64;
        }
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let want = tcir::interp::run(&prog, &[], &refs, len).expect("runs");
        for optimize in [true, false] {
            let options = Options {
                optimize,
                native: backend_native::Options { disassemble: true, ..Default::default() },
            };
            let kernel = compile_with(&prog, options).unwrap_or_else(|e| panic!("case {case}: {e}"));
            let got = kernel.run_canonical(&[], &refs, len).expect("runs");
            assert_eq!(got, want, "case {case}, optimized {optimize}: clamp to [{lo}, {hi}]\n{prog}");
            let listing = kernel.disassembly().unwrap_or_default();
            if listing.contains("divpd") {
                in_f64 += 1;
                if !listing.contains("roundpd") {
                    fused += 1;
                }
            }
        }
    }
    // The floor is skipped often enough for these cases to test it.
    assert!(fused > 50, "{fused} of {in_f64} kernels dividing in f64 clamped before rounding");
}

/// Saturating products by a uniform factor (a parameter, changed between calls, or a
/// constant) decide the saturation on the other factor by thresholds computed from the
/// uniform: checked on random formats with factors just below, at and just past each
/// threshold, the factor in either position, and varying factors of one sign (one
/// threshold checked) as well as of both.
#[test]
fn products_by_a_uniform_saturate_at_their_thresholds() {
    use tcir::{BinaryOp, Builder, Type};
    let mut rng = Rng::new(0x7e5a);
    let mut thresholds = 0;
    for case in 0..300 {
        let (tx, tc, tr) = (random::fixed(&mut rng), random::fixed(&mut rng), random::fixed(&mut rng));
        let mut b = Builder::new("by_uniform");
        let ix = b.declare_input("x", Type::Fixed(tx));
        let pc = b.declare_param("c", tc, 0);
        let (x, c) = (b.input(ix), b.param(pc));
        let zero = b.constant(Type::Fixed(tx), 0);
        let (neg, pos) = (b.binary(BinaryOp::Min, x, zero), b.binary(BinaryOp::Max, x, zero));
        let konst = random::raw(&mut rng, Type::Fixed(tc));
        let k = b.constant(Type::Fixed(tc), konst);
        let mut outputs = Vec::new();
        for (i, factor) in [x, neg, pos].into_iter().enumerate() {
            let (by_param, by_const) = if case % 2 == 0 {
                (
                    b.binary_to(BinaryOp::Mul, factor, c, Type::Fixed(tr)),
                    b.binary_to(BinaryOp::Mul, k, factor, Type::Fixed(tr)),
                )
            } else {
                (
                    b.binary_to(BinaryOp::Mul, c, factor, Type::Fixed(tr)),
                    b.binary_to(BinaryOp::Mul, factor, k, Type::Fixed(tr)),
                )
            };
            outputs.push((format!("p{i}"), by_param));
            outputs.push((format!("k{i}"), by_const));
        }
        for (name, v) in outputs {
            b.output(&name, v);
        }
        let prog = b.finish();
        // The code for any value of `c` (the listing would show the code for c near its
        // value, 0, which has no thresholds to compute).
        let kernel = compile_with(
            &prog,
            Options {
                optimize: true,
                native: backend_native::Options {
                    disassemble: true,
                    bound_params: false,
                    ..Default::default()
                },
            },
        )
        .unwrap_or_else(|e| panic!("case {case}: {e}"));
        if kernel.disassembly().unwrap_or_default().contains("div") {
            thresholds += 1;
        }
        // Where x·c crosses the result's bounds: x ≈ bound·2^k / c.
        let shift = tx.frac_bits as i32 + tc.frac_bits as i32 - tr.frac_bits as i32;
        let scaled = |v: i128| if shift >= 0 { v << shift } else { v >> -shift };
        for round in 0..6 {
            let cv = match round {
                0 => konst,
                1 => 0.clamp(tc.min_raw(), tc.max_raw()),
                _ => random::raw(&mut rng, Type::Fixed(tc)),
            };
            let len = 203;
            let xs: Vec<i64> = (0..len)
                .map(|i| {
                    let cc = if i % 2 == 0 { cv } else { konst } as i128;
                    if i % 3 == 0 || cc == 0 {
                        return random::raw(&mut rng, Type::Fixed(tx));
                    }
                    let bound = if rng.chance(50) { tr.max_raw() as i128 + 1 } else { tr.min_raw() as i128 };
                    let target = scaled(bound) / cc + rng.range(-2, 2) as i128;
                    target.clamp(tx.min_raw() as i128, tx.max_raw() as i128) as i64
                })
                .collect();
            let cols: [&[i64]; 1] = [&xs];
            let want = tcir::interp::run(&prog, &[cv], &cols, len).expect("runs");
            let got = kernel.run_canonical(&[cv], &cols, len).expect("runs");
            assert_eq!(got, want, "case {case}: c = {cv}, constant {konst}\n{prog}");
        }
    }
    // Enough of the cases take the thresholds' path for these to test it.
    assert!(thresholds > 60, "{thresholds} of 300 kernels computed thresholds");
}
