//! The generators and operators of `tcir::library`: exact bits at their edges, the sine's
//! error bound over every phase, and the statistics of the noises (mean, range, no lattice
//! artefact, continuity).

use tcir::library::Octaves;
use tcir::{interp, Builder, Type, Value};

const ONE: i64 = 1 << 16;
const TY: Type = Type::DEFAULT;

/// Builds a program of `n` inputs with `f`, runs it on the given columns, returns the
/// output column.
fn eval(n: usize, columns: &[Vec<i64>], f: impl FnOnce(&mut Builder, &[Value]) -> Value) -> Vec<i64> {
    let mut b = Builder::new("t");
    let ins: Vec<Value> = (0..n)
        .map(|i| {
            let id = b.declare_input(&format!("x{i}"), TY);
            b.input(id)
        })
        .collect();
    let out = f(&mut b, &ins);
    b.output("y", out);
    let p = b.finish();
    tcir::verify::verify(&p).expect("the library builds verified programs");
    let refs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
    let len = columns[0].len();
    interp::run(&p, &p.default_params(), &refs, len).expect("runs").columns.remove(0)
}

fn k(b: &mut Builder, v: f64) -> Value {
    b.constant(TY, (v * ONE as f64).round() as i64)
}

fn real(raw: i64) -> f64 {
    raw as f64 / ONE as f64
}

/// A deterministic spread of sample points: a Weyl sequence over a large square.
fn points(n: usize, span: f64) -> (Vec<i64>, Vec<i64>) {
    let (a, b) = (0.754_877_666_2, 0.569_840_290_9);
    (0..n)
        .map(|i| {
            let (x, y) = ((i as f64 * a).fract() * span, (i as f64 * b).fract() * span);
            ((x * ONE as f64) as i64, (y * ONE as f64) as i64)
        })
        .unzip()
}

#[test]
fn sine_is_within_its_bound_at_every_phase() {
    let xs: Vec<i64> = (0..ONE).chain([-ONE / 3, 5 * ONE + 123, -7 * ONE - 1]).collect();
    let s = eval(1, std::slice::from_ref(&xs), |b, v| b.sin_turns(v[0]));
    let mut worst = 0f64;
    for (&x, &y) in xs.iter().zip(&s) {
        let want = (std::f64::consts::TAU * real(x)).sin();
        worst = worst.max((real(y) - want).abs());
    }
    assert!(worst <= 1.0 / 32768.0, "max error {worst:e} exceeds 2^-15");
    // Exact at the quarter turns, and periodic bit for bit.
    let at = |t: i64| eval(1, &[vec![t]], |b, v| b.sin_turns(v[0]))[0];
    assert_eq!((at(0), at(ONE / 2)), (0, 0));
    assert!((at(ONE / 4) - ONE).abs() <= 1 && (at(3 * ONE / 4) + ONE).abs() <= 1);
    for x in [1, 1000, 40000, 65535] {
        assert_eq!(at(x), at(x + 3 * ONE));
        assert_eq!(at(x), at(x - 2 * ONE));
    }
}

/// The sine's phase folding, ¼ − |frac(x + ¼) − ½|, is the piecewise definition
/// docs/semantics.md gives (p, ½ − p or p − 1 by quarter of the turn), bit for bit: at
/// every phase of s15.16 and of smaller formats, and at the ends of each format's range.
#[test]
fn quarter_wave_is_the_piecewise_folding_bit_for_bit() {
    use tcir::{CmpOp, Fixed};
    let formats = [(15, 16), (7, 24), (3, 4), (1, 2), (1, 30), (20, 11)];
    for (int_bits, frac_bits) in formats {
        let f = Fixed { signed: true, int_bits, frac_bits };
        let ty = Type::Fixed(f);
        let one = 1i64 << frac_bits;
        // Every phase where a turn has at most 2^16 steps, else a spread of them; whole
        // turns away, and the range's ends.
        let step = (one >> 16).max(1);
        let mut xs: Vec<i64> = (0..one).step_by(step as usize).collect();
        for k in [-3, -1, 1, 2] {
            xs.extend(
                (0..one)
                    .step_by((one / 97).max(1) as usize)
                    .map(|x| f.saturate(x as i128 + (k * one) as i128)),
            );
        }
        xs.extend([f.min_raw(), f.min_raw() + 1, f.max_raw(), f.max_raw() - 1, 0, -1, 1]);
        let run = |build: &dyn Fn(&mut Builder, Value) -> Value| {
            let mut b = Builder::new("t");
            let id = b.declare_input("x", ty);
            let x = b.input(id);
            let out = build(&mut b, x);
            b.output("y", out);
            let p = b.finish();
            tcir::verify::verify(&p).expect("verifies");
            interp::run(&p, &[], &[&xs], xs.len()).expect("runs").columns.remove(0)
        };
        let folded = run(&|b, x| b.quarter_wave(x));
        let piecewise = run(&|b, x| {
            let c = |b: &mut Builder, v: f64| b.constant(ty, (v * one as f64) as i64);
            let p = b.frac(x);
            let (quarter, three_q, half) = (c(b, 0.25), c(b, 0.75), c(b, 0.5));
            let one = b.int_const(f, 1);
            let u1 = b.binary(tcir::BinaryOp::Sub, half, p);
            let u2 = b.binary(tcir::BinaryOp::Sub, p, one);
            let lt1 = b.cmp(CmpOp::Lt, p, quarter);
            let lt3 = b.cmp(CmpOp::Lt, p, three_q);
            let mid = b.select(lt3, u1, u2);
            b.select(lt1, p, mid)
        });
        assert_eq!(folded, piecewise, "s{int_bits}.{frac_bits}");
    }
}

fn noise2(xs: &[i64], ys: &[i64]) -> Vec<i64> {
    eval(2, &[xs.to_vec(), ys.to_vec()], |b, v| b.noise2(v[0], v[1]))
}

fn noise3(xs: &[i64], ys: &[i64], zs: &[i64]) -> Vec<i64> {
    eval(3, &[xs.to_vec(), ys.to_vec(), zs.to_vec()], |b, v| b.noise3(v[0], v[1], v[2]))
}

/// Mean, RMS, and the coherent component at the lattice frequency along x relative to RMS.
fn stats(xs: &[i64], n: &[i64]) -> (f64, f64, f64) {
    let len = n.len() as f64;
    let mean = n.iter().map(|&v| real(v)).sum::<f64>() / len;
    let rms = (n.iter().map(|&v| real(v).powi(2)).sum::<f64>() / len).sqrt();
    let (mut c, mut s) = (0.0, 0.0);
    for (&x, &v) in xs.iter().zip(n) {
        let phase = std::f64::consts::TAU * real(x);
        c += real(v) * phase.cos();
        s += real(v) * phase.sin();
    }
    (mean, rms, (c * c + s * s).sqrt() / len / rms)
}

#[test]
fn noise_statistics() {
    let (xs, ys) = points(60_000, 200.0);
    let zs: Vec<i64> = ys.iter().map(|y| y / 3 + 12345).collect();
    for (name, n) in [("noise2", noise2(&xs, &ys)), ("noise3", noise3(&xs, &ys, &zs))] {
        assert!(n.iter().all(|&v| (-ONE..=ONE).contains(&v)), "{name} leaves [-1, 1]");
        let (mean, rms, lattice) = stats(&xs, &n);
        assert!(mean.abs() < 0.01, "{name}: mean {mean}");
        assert!(rms > 0.12 && rms < 0.5, "{name}: rms {rms}");
        assert!(lattice < 0.02, "{name}: lattice-frequency component {lattice} of the rms");
        let (_, _, lattice_y) = stats(&ys, &n);
        assert!(lattice_y < 0.02, "{name}: lattice-frequency component along y {lattice_y}");
    }
}

#[test]
fn noise_is_zero_at_lattice_points_and_continuous() {
    let pts: Vec<i64> = (-5..5).map(|i| i * ONE).collect();
    assert!(noise2(&pts, &pts.iter().rev().copied().collect::<Vec<_>>()).iter().all(|&v| v == 0));
    assert!(noise3(&pts, &pts, &pts).iter().all(|&v| v == 0));
    // Steps of 1/1024 change the noise by little: no jumps at cell edges.
    let xs: Vec<i64> = (0..20_000).map(|i| i * 64 - 300_000).collect();
    let ys = vec![ONE * 7 / 3; xs.len()];
    let n = noise2(&xs, &ys);
    let jump = n.windows(2).map(|w| (w[1] - w[0]).abs()).max().unwrap_or(0);
    assert!(real(jump) < 0.01, "largest step {}", real(jump));
    let n = noise3(&xs, &ys, &ys);
    let jump = n.windows(2).map(|w| (w[1] - w[0]).abs()).max().unwrap_or(0);
    assert!(real(jump) < 0.01, "largest step {}", real(jump));
}

#[test]
fn noise_bits_are_stable() {
    // The exact values at a few points: any change to the hash, gradients or arithmetic
    // shows here (and must be a deliberate, documented change).
    let xs = [ONE / 2, 3 * ONE + 12345, -ONE * 17 / 5];
    let ys = [ONE / 2, 99999, 123456];
    assert_eq!(noise2(&xs, &ys), [NOISE2_PINNED[0], NOISE2_PINNED[1], NOISE2_PINNED[2]]);
    assert_eq!(noise3(&xs, &ys, &xs), [NOISE3_PINNED[0], NOISE3_PINNED[1], NOISE3_PINNED[2]]);
}

const NOISE2_PINNED: [i64; 3] = [-4799, -18255, -10688];
const NOISE3_PINNED: [i64; 3] = [0, 3315, 5610];

#[test]
fn rolloff_fades_octaves_before_they_alias() {
    let ws: Vec<i64> =
        [0.0, 0.5, 0.625, 0.75, 1.0, 3.0, -0.75].iter().map(|w| (w * ONE as f64) as i64).collect();
    let r = eval(1, &[ws], |b, v| {
        let f = k(b, 1.0);
        b.rolloff(v[0], f)
    });
    assert_eq!(r, [ONE, ONE, 3 * ONE / 4, ONE / 2, 0, 0, ONE / 2]);
    // Fractal noise: a width past every octave's limit gives exactly the mean, 0.
    let (xs, ys) = points(200, 50.0);
    let wide = vec![ONE; xs.len()];
    let fractal = |w: Vec<i64>| {
        eval(3, &[xs.clone(), ys.clone(), w], |b, v| {
            let (freq, gain) = (k(b, 1.0), k(b, 0.5));
            b.fnoise(v[0], v[1], None, v[2], Octaves { count: 4, freq, gain })
        })
    };
    assert!(fractal(wide).iter().all(|&v| v == 0));
    // At zero width every octave counts: the sum spreads wider than one octave.
    let sharp = fractal(vec![0; xs.len()]);
    assert!(sharp.iter().any(|&v| v != 0));
    assert!(sharp.iter().all(|&v| v.abs() <= 2 * ONE));
}

#[test]
fn sum_of_sines_range_and_mean() {
    let (xs, ys) = points(20_000, 30.0);
    let s = eval(2, &[xs, ys], |b, v| {
        let (freq, gain) = (k(b, 0.6), k(b, 0.65));
        b.sines(v[0], v[1], 4, freq, gain)
    });
    assert!(s.iter().all(|&v| (0..=ONE).contains(&v)));
    let mean = s.iter().map(|&v| real(v)).sum::<f64>() / s.len() as f64;
    // The product of two independent sums of means 1/2.
    assert!((mean - 0.25).abs() < 0.03, "mean {mean}");
}

#[test]
fn julia_counts_iterations() {
    let xs = vec![0, 10 * ONE, ONE / 10, 2 * ONE];
    let ys = vec![0, 10 * ONE, ONE / 10, 2 * ONE];
    let j = |cr: f64, ci: f64, n: u32| {
        eval(2, &[xs.clone(), ys.clone()], |b, v| {
            let (cr, ci) = (k(b, cr), k(b, ci));
            b.julia(v[0], v[1], cr, ci, n)
        })
    };
    // c = 0: |z| < 1 stays forever, |z| > 2 escapes at once; |z|² = 8 escapes before the
    // first step.
    assert_eq!(j(0.0, 0.0, 16), [ONE, 0, ONE, 0]);
    let some = j(-0.8, 0.156, 32);
    assert!(some.iter().all(|&v| (0..=ONE).contains(&v)));
}

#[test]
fn cells_are_distances_in_range() {
    let (xs, ys) = points(20_000, 40.0);
    let c = eval(2, &[xs, ys], |b, v| b.cells(v[0], v[1]));
    assert!(c.iter().all(|&v| (0..=ONE).contains(&v)));
    let mean = c.iter().map(|&v| real(v)).sum::<f64>() / c.len() as f64;
    // The mean distance to the nearest of one random point per unit cell is about 0.39.
    assert!(mean > 0.3 && mean < 0.5, "mean {mean}");
}

#[test]
fn spline_passes_through_its_inner_knots() {
    let knots = [0.3, -1.0, 2.5, 0.25, 4.0, 1.0];
    let spans = knots.len() - 3;
    let xs: Vec<i64> = (0..=spans as i64).map(|j| j * ONE / spans as i64).chain([-ONE, 5 * ONE]).collect();
    // x = j/spans for j = 1, 2 is not exact in 16 fraction bits; use the knot positions the
    // raw values stand for.
    let out = eval(1, std::slice::from_ref(&xs), |b, v| {
        let ks: Vec<Value> = knots.iter().map(|&c| k(b, c)).collect();
        b.spline(v[0], &ks)
    });
    assert_eq!(out[0], (knots[1] * ONE as f64) as i64);
    assert_eq!(out[spans], (knots[spans + 1] * ONE as f64) as i64);
    assert_eq!(out[spans + 1], out[0], "clamped below");
    assert_eq!(out[spans + 2], out[spans], "clamped above");
    for (j, &v) in out.iter().enumerate().take(spans).skip(1) {
        assert!((real(v) - knots[j + 1]).abs() < 1e-3, "knot {j}: {}", real(v));
    }
}

#[test]
fn tables_interpolate_and_filter() {
    let entries = [0.0, 1.0, 0.5, 0.75];
    let xs: Vec<i64> = vec![0, ONE / 3, ONE / 6, ONE, -ONE, 2 * ONE, ONE / 2];
    let plain = eval(1, std::slice::from_ref(&xs), |b, v| {
        let es: Vec<Value> = entries.iter().map(|&c| k(b, c)).collect();
        b.table(v[0], &es)
    });
    assert_eq!(plain[0], 0);
    assert!((real(plain[1]) - 1.0).abs() < 1e-4);
    assert!((real(plain[2]) - 0.5).abs() < 1e-4);
    assert_eq!(plain[3], 3 * ONE / 4);
    assert_eq!((plain[4], plain[5]), (0, 3 * ONE / 4));
    // Zero width: the plain lookup, bit for bit.
    let filtered = |w: i64| {
        eval(2, &[xs.clone(), vec![w; xs.len()]], |b, v| {
            let es: Vec<Value> = entries.iter().map(|&c| k(b, c)).collect();
            b.table_filtered(v[0], v[1], &es)
        })
    };
    assert_eq!(filtered(0), plain);
    // A window inside one linear piece averages to its centre's value.
    let f = filtered(ONE / 20);
    assert!((real(f[2]) - 0.5).abs() < 1e-3, "{}", real(f[2]));
    // Past the ends the table is constant: far below, the mean is entry 0.
    assert!(real(f[4]).abs() < 1e-3);
    // A window over a peak is lower than the peak.
    let g = filtered(ONE / 3);
    assert!(real(g[1]) < 0.9 && real(g[1]) > 0.6, "{}", real(g[1]));
}
