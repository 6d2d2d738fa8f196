//! Rich operations, each defined once as a sequence of primitive instructions.
//!
//! Front ends call these to lower their generators and operators; backends see only the
//! primitives, so every backend agrees with the interpreter by construction. Each function's
//! exact result is the primitives' result; `docs/semantics.md` gives the formulas.

use crate::ir::{BinaryOp, Builder, CmpOp, ShiftOp, Value};
use crate::types::{Fixed, Type};

/// The largest filter width, in periods, that [`Builder::swave`] integrates over. Past it the
/// filtered wave is within `1 / SWAVE_MAX_PERIODS` of its mean; the cap keeps the running
/// integral's difference far from overflow.
pub const SWAVE_MAX_PERIODS: i64 = 1024;

impl Builder {
    fn fixed_of(&self, v: Value) -> Fixed {
        self.ty(v).fixed().expect("a library operation takes fixed-point values")
    }

    /// `min(max(x, lo), hi)`.
    pub fn clamp(&mut self, x: Value, lo: Value, hi: Value) -> Value {
        let m = self.binary(BinaryOp::Max, x, lo);
        self.binary(BinaryOp::Min, m, hi)
    }

    /// `a + (b - a) * t`, each step saturating in `a`'s type.
    pub fn lerp(&mut self, a: Value, b: Value, t: Value) -> Value {
        let ty = self.ty(a);
        let d = self.binary(BinaryOp::Sub, b, a);
        let p = self.binary_to(BinaryOp::Mul, d, t, ty);
        self.binary(BinaryOp::Add, a, p)
    }

    /// `x * k + offset`, saturating.
    pub fn scale(&mut self, x: Value, k: Value, offset: Value) -> Value {
        let ty = self.ty(x);
        let p = self.binary_to(BinaryOp::Mul, x, k, ty);
        self.binary(BinaryOp::Add, p, offset)
    }

    /// The integral of the unit square wave of duty cycle `duty` (in [0, 1]) from 0 to `t`:
    /// `floor(t) * duty + min(frac(t), duty)`, computed wrapping. Differences of it are exact
    /// while they fit, even where the integral itself has wrapped.
    fn square_integral(&mut self, t: Value, duty: Value) -> Value {
        let f = self.fixed_of(t);
        let ty = Type::Fixed(f);
        let frac_mask = self.constant(ty, f.wrap((1i128 << f.frac_bits) - 1));
        let int_mask = self.constant(ty, f.wrap(!((1i128 << f.frac_bits) - 1)));
        let whole = self.binary(BinaryOp::And, t, int_mask);
        let frac = self.binary(BinaryOp::And, t, frac_mask);
        let periods = self.binary_to(BinaryOp::MulWrap, whole, duty, ty);
        let partial = self.binary(BinaryOp::Min, frac, duty);
        self.binary(BinaryOp::AddWrap, periods, partial)
    }

    /// The antialiased square wave: a wave of frequency `freq`, phase `phase` (in periods)
    /// and duty cycle `duty`, high (one) for the first `duty` of each period, filtered by a box
    /// of width `width` in `x`'s units. The result is the wave's mean over the box, in [0, 1];
    /// a zero width point-samples it.
    pub fn swave(&mut self, x: Value, width: Value, phase: Value, freq: Value, duty: Value) -> Value {
        let f = self.fixed_of(x);
        let ty = Type::Fixed(f);
        let zero = self.constant(ty, 0);
        let one = self.int_const(f, 1);
        let duty = self.clamp(duty, zero, one);
        // Position and filter width, both in periods.
        let xf = self.binary_to(BinaryOp::Mul, x, freq, ty);
        let t = self.binary(BinaryOp::Add, xf, phase);
        let wf = self.binary_to(BinaryOp::Mul, width, freq, ty);
        let w_abs = self.unary(crate::ir::UnaryOp::Abs, wf);
        let cap = self.int_const(f, SWAVE_MAX_PERIODS);
        let w = self.binary(BinaryOp::Min, w_abs, cap);
        // The box [a, a + w] centred on t, its ends wrapping together so b - a = w exactly.
        let half = self.shift(ShiftOp::Shr, w, 1);
        let a = self.binary(BinaryOp::SubWrap, t, half);
        let b = self.binary(BinaryOp::AddWrap, a, w);
        let ia = self.square_integral(a, duty);
        let ib = self.square_integral(b, duty);
        let area = self.binary(BinaryOp::SubWrap, ib, ia);
        let mean = self.binary_to(BinaryOp::Div, area, w, ty);
        let filtered = self.clamp(mean, zero, one);
        // Point sample where the box has no width.
        let frac_mask = self.constant(ty, f.wrap((1i128 << f.frac_bits) - 1));
        let frac = self.binary(BinaryOp::And, t, frac_mask);
        let high = self.cmp(CmpOp::Lt, frac, duty);
        let sample = self.select(high, one, zero);
        let no_width = self.cmp(CmpOp::Eq, w, zero);
        self.select(no_width, sample, filtered)
    }
}

/// The octaves of fractal noise: how many, the first one's frequency, and the amplitude
/// ratio from one octave to the next (each doubles the frequency).
#[derive(Clone, Copy, Debug)]
pub struct Octaves {
    pub count: u32,
    pub freq: Value,
    pub gain: Value,
}

/// Constants of the generators, in one place so `docs/semantics.md` can name them.
pub mod consts {
    /// Multipliers of the lattice hash (odd 32-bit constants with well-mixed bits).
    pub const HASH_X: i64 = 0x27d4_eb2d;
    pub const HASH_Y: i64 = 0x1656_67b1;
    pub const HASH_Z: i64 = 0x2c1b_3c6d;
    pub const HASH_MIX: i64 = 0x297a_2d39;
    /// Taylor coefficients of sin(2πx) in x (turns), odd powers 1 to 9.
    pub const SIN_COEFFS: [f64; 5] = [
        std::f64::consts::TAU,
        -41.341_702_240_399_76,
        81.605_249_276_075_05,
        -76.705_859_753_061_39,
        42.058_693_944_897_66,
    ];
}

fn fx(signed: bool, int_bits: u8, frac_bits: u8) -> Type {
    Type::Fixed(Fixed { signed, int_bits, frac_bits })
}

/// The lattice hash's integer type.
const INT: Type = Type::Fixed(Fixed { signed: true, int_bits: 31, frac_bits: 0 });

impl Builder {
    fn c(&mut self, ty: Type, raw: i64) -> Value {
        self.constant(ty, raw)
    }

    /// The constant `v` (a rational given as a float, rounded to nearest) in `ty`. Only
    /// used at compile time, for coefficients: no floating point reaches a program.
    fn real(&mut self, ty: Type, v: f64) -> Value {
        let f = ty.fixed().expect("fixed");
        let raw = (v * (1u64 << f.frac_bits) as f64).round() as i128;
        self.constant(ty, f.saturate(raw))
    }

    /// `floor(x)` as a value of the lattice's integer type `s31.0`.
    pub fn lattice(&mut self, x: Value) -> Value {
        let i = self.convert(x, fx(true, 15, 0));
        self.convert(i, INT)
    }

    /// `x - floor(x)`, in `x`'s type: [0, 1).
    pub fn frac(&mut self, x: Value) -> Value {
        let f = self.fixed_of(x);
        let mask = self.c(Type::Fixed(f), f.wrap((1i128 << f.frac_bits) - 1));
        self.binary(BinaryOp::And, x, mask)
    }

    /// `floor(x)`, in `x`'s type.
    pub fn floor(&mut self, x: Value) -> Value {
        let f = self.fixed_of(x);
        let mask = self.c(Type::Fixed(f), f.wrap(!((1i128 << f.frac_bits) - 1)));
        self.binary(BinaryOp::And, x, mask)
    }

    /// Mixes the bits of a lattice hash (`s31.0`, wrapping).
    fn mix(&mut self, h: Value) -> Value {
        let s = self.shift(ShiftOp::Shr, h, 15);
        let h = self.binary(BinaryOp::Xor, h, s);
        let k = self.c(INT, consts::HASH_MIX);
        let h = self.binary(BinaryOp::MulWrap, h, k);
        let s = self.shift(ShiftOp::Shr, h, 13);
        self.binary(BinaryOp::Xor, h, s)
    }

    /// The hash of a lattice point: integer coordinates (`s31.0`) to well-mixed 32 bits.
    pub fn hash(&mut self, coords: &[Value]) -> Value {
        let keys = [consts::HASH_X, consts::HASH_Y, consts::HASH_Z];
        let mut h: Option<Value> = None;
        for (&c, &k) in coords.iter().zip(&keys) {
            let kv = self.c(INT, Fixed { signed: true, int_bits: 31, frac_bits: 0 }.wrap(k as i128));
            let t = self.binary(BinaryOp::MulWrap, c, kv);
            h = Some(match h {
                None => t,
                Some(h) => {
                    let m = self.mix(h);
                    self.binary(BinaryOp::Xor, m, t)
                }
            });
        }
        let h = h.expect("at least one coordinate");
        self.mix(h)
    }

    /// Whether bit `n` of a hash is set.
    fn hash_bit(&mut self, h: Value, n: u32) -> Value {
        let m = self.c(INT, 1 << n);
        let b = self.binary(BinaryOp::And, h, m);
        let zero = self.c(INT, 0);
        self.cmp(CmpOp::Ne, b, zero)
    }

    /// Perlin's fade curve 6t⁵ − 15t⁴ + 10t³ on [0, 1].
    fn fade(&mut self, t: Value) -> Value {
        let ty = self.ty(t);
        let f = self.fixed_of(t);
        let six = self.int_const(f, 6);
        let fifteen = self.int_const(f, 15);
        let ten = self.int_const(f, 10);
        let a = self.binary_to(BinaryOp::Mul, t, six, ty);
        let a = self.binary(BinaryOp::Sub, a, fifteen);
        let a = self.binary_to(BinaryOp::Mul, a, t, ty);
        let a = self.binary(BinaryOp::Add, a, ten);
        let t2 = self.binary_to(BinaryOp::Mul, t, t, ty);
        let t3 = self.binary_to(BinaryOp::Mul, t2, t, ty);
        self.binary_to(BinaryOp::Mul, t3, a, ty)
    }

    /// The gradient dot product of 2D noise: one of eight unit gradients at 45° steps,
    /// chosen by three hash bits, dotted with the offset (dx, dy). The diagonals' √½ is
    /// held to 14 fraction bits (`s1.14`, 2·10⁻⁵ short of √½): ample for a direction, and
    /// its products with an offset sum of up to 2 in magnitude stay within 32 bits, one
    /// multiply on a SIMD machine (a 16-bit √½ needs a 64-bit product), and one signed
    /// digit fewer to multiply by on Pixel-Planes.
    fn grad2(&mut self, h: Value, dx: Value, dy: Value) -> Value {
        let ty = self.ty(dx);
        let s = self.real(fx(true, 1, 14), std::f64::consts::FRAC_1_SQRT_2);
        let (diag, rot, neg) = (self.hash_bit(h, 0), self.hash_bit(h, 1), self.hash_bit(h, 2));
        let sum = self.binary(BinaryOp::Add, dx, dy);
        let diff = self.binary(BinaryOp::Sub, dy, dx);
        let sum = self.binary_to(BinaryOp::Mul, sum, s, ty);
        let diff = self.binary_to(BinaryOp::Mul, diff, s, ty);
        // (1, 0) or (s, s); rotated by 90°: (0, 1) or (−s, s).
        let straight = self.select(diag, sum, dx);
        let turned = self.select(diag, diff, dy);
        let d = self.select(rot, turned, straight);
        let nd = self.unary(crate::ir::UnaryOp::Neg, d);
        self.select(neg, nd, d)
    }

    /// The gradient dot product of 3D noise: Perlin's twelve cube-edge gradients (his
    /// "improved noise", 2002), chosen by the hash's low four bits.
    fn grad3(&mut self, h: Value, dx: Value, dy: Value, dz: Value) -> Value {
        let m = self.c(INT, 15);
        let h4 = self.binary(BinaryOp::And, h, m);
        let (c4, c8, c12, c14) = (self.c(INT, 4), self.c(INT, 8), self.c(INT, 12), self.c(INT, 14));
        let lt8 = self.cmp(CmpOp::Lt, h4, c8);
        let u = self.select(lt8, dx, dy);
        let lt4 = self.cmp(CmpOp::Lt, h4, c4);
        let e12 = self.cmp(CmpOp::Eq, h4, c12);
        let e14 = self.cmp(CmpOp::Eq, h4, c14);
        let xs = self.binary(BinaryOp::Or, e12, e14);
        let vz = self.select(xs, dx, dz);
        let v = self.select(lt4, dy, vz);
        let (b0, b1) = (self.hash_bit(h, 0), self.hash_bit(h, 1));
        let nu = self.unary(crate::ir::UnaryOp::Neg, u);
        let nv = self.unary(crate::ir::UnaryOp::Neg, v);
        let u = self.select(b0, nu, u);
        let v = self.select(b1, nv, v);
        self.binary(BinaryOp::Add, u, v)
    }

    /// 2D gradient noise (Perlin 1985) with unit lattice spacing, in [−1, 1], mean 0, zero
    /// at lattice points.
    pub fn noise2(&mut self, x: Value, y: Value) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let one = self.int_const(f, 1);
        let one_i = self.c(INT, 1);
        let (xi, yi) = (self.lattice(x), self.lattice(y));
        let (xi1, yi1) =
            (self.binary(BinaryOp::AddWrap, xi, one_i), self.binary(BinaryOp::AddWrap, yi, one_i));
        let (fx0, fy0) = (self.frac(x), self.frac(y));
        let (fx1, fy1) = (self.binary(BinaryOp::Sub, fx0, one), self.binary(BinaryOp::Sub, fy0, one));
        let corner = |b: &mut Builder, cx: Value, cy: Value, dx: Value, dy: Value| {
            let h = b.hash(&[cx, cy]);
            b.grad2(h, dx, dy)
        };
        let n00 = corner(self, xi, yi, fx0, fy0);
        let n10 = corner(self, xi1, yi, fx1, fy0);
        let n01 = corner(self, xi, yi1, fx0, fy1);
        let n11 = corner(self, xi1, yi1, fx1, fy1);
        let (wx, wy) = (self.fade(fx0), self.fade(fy0));
        let a = self.lerp(n00, n10, wx);
        let b = self.lerp(n01, n11, wx);
        let n = self.lerp(a, b, wy);
        // Unit gradients give at most √½; scale to [−1, 1].
        let k = self.real(ty, std::f64::consts::SQRT_2);
        let n = self.binary_to(BinaryOp::Mul, n, k, ty);
        let (lo, hi) = (self.int_const(f, -1), one);
        self.clamp(n, lo, hi)
    }

    /// 3D gradient noise with unit lattice spacing, in [−1, 1], mean 0. The third
    /// coordinate is typically time, which animates the texture.
    pub fn noise3(&mut self, x: Value, y: Value, z: Value) -> Value {
        let f = self.fixed_of(x);
        let one = self.int_const(f, 1);
        let one_i = self.c(INT, 1);
        let ints: Vec<Value> = [x, y, z].iter().map(|&v| self.lattice(v)).collect();
        let ints1: Vec<Value> = ints.iter().map(|&i| self.binary(BinaryOp::AddWrap, i, one_i)).collect();
        let fr0: Vec<Value> = [x, y, z].iter().map(|&v| self.frac(v)).collect();
        let fr1: Vec<Value> = fr0.iter().map(|&v| self.binary(BinaryOp::Sub, v, one)).collect();
        let mut n = [Value::from_u32(0); 8];
        for (corner, slot) in n.iter_mut().enumerate() {
            let pick = |k: usize| corner >> k & 1 != 0;
            let c: Vec<Value> = (0..3).map(|k| if pick(k) { ints1[k] } else { ints[k] }).collect();
            let d: Vec<Value> = (0..3).map(|k| if pick(k) { fr1[k] } else { fr0[k] }).collect();
            let h = self.hash(&c);
            *slot = self.grad3(h, d[0], d[1], d[2]);
        }
        let w: Vec<Value> = fr0.iter().map(|&v| self.fade(v)).collect();
        let x00 = self.lerp(n[0], n[1], w[0]);
        let x10 = self.lerp(n[2], n[3], w[0]);
        let x01 = self.lerp(n[4], n[5], w[0]);
        let x11 = self.lerp(n[6], n[7], w[0]);
        let y0 = self.lerp(x00, x10, w[1]);
        let y1 = self.lerp(x01, x11, w[1]);
        let r = self.lerp(y0, y1, w[2]);
        let lo = self.int_const(f, -1);
        self.clamp(r, lo, one)
    }

    /// The roll-off of a noise octave of frequency `freq` for a filter `width` wide:
    /// `clamp(2 − 2·width·freq, 0, 1)`. Full while a lattice cell spans two or more filter
    /// widths, falling linearly to 0 where it spans one, so the octave fades to its mean
    /// about as a box filter of that width would attenuate it, and before it can alias.
    pub fn rolloff(&mut self, width: Value, freq: Value) -> Value {
        let ty = self.ty(width);
        let f = self.fixed_of(width);
        let wf = self.binary_to(BinaryOp::Mul, width, freq, ty);
        let wf = self.unary(crate::ir::UnaryOp::Abs, wf);
        let two = self.int_const(f, 2);
        let t = self.binary_to(BinaryOp::Mul, wf, two, ty);
        let r = self.binary(BinaryOp::Sub, two, t);
        let (zero, one) = (self.c(ty, 0), self.int_const(f, 1));
        self.clamp(r, zero, one)
    }

    /// Band-limited fractal noise: `octaves` octaves of 2D (or, with `z`, 3D) noise at
    /// frequencies `freq · 2^i` and amplitudes `gain^i`, each scaled by its [`Builder::rolloff`]
    /// for a filter `width` wide. Each octave is offset in space so that octaves do not share
    /// lattice points.
    pub fn fnoise(&mut self, x: Value, y: Value, z: Option<Value>, width: Value, octaves: Octaves) -> Value {
        let Octaves { count: octaves, freq, gain } = octaves;
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let mut sum = self.c(ty, 0);
        let mut amp = self.int_const(f, 1);
        let mut fr = freq;
        for o in 0..octaves {
            let (ox, oy) = (self.real(ty, 19.19 * o as f64), self.real(ty, 7.73 * o as f64));
            let sx = self.binary_to(BinaryOp::Mul, x, fr, ty);
            let sx = self.binary(BinaryOp::Add, sx, ox);
            let sy = self.binary_to(BinaryOp::Mul, y, fr, ty);
            let sy = self.binary(BinaryOp::Add, sy, oy);
            let n = match z {
                Some(z) => {
                    let sz = self.binary_to(BinaryOp::Mul, z, fr, ty);
                    self.noise3(sx, sy, sz)
                }
                None => self.noise2(sx, sy),
            };
            let r = self.rolloff(width, fr);
            let a = self.binary_to(BinaryOp::Mul, amp, r, ty);
            let term = self.binary_to(BinaryOp::Mul, n, a, ty);
            sum = self.binary(BinaryOp::Add, sum, term);
            amp = self.binary_to(BinaryOp::Mul, amp, gain, ty);
            let two = self.int_const(f, 2);
            fr = self.binary_to(BinaryOp::Mul, fr, two, ty);
        }
        sum
    }

    /// The phase of `x` (in turns) folded into [−¼, ¼] with the same sine: with p = frac(x),
    /// p below a quarter turn, ½ − p below three quarters, p − 1 after. Computed as
    /// ¼ − |frac(x + ¼) − ½|: five operations and no select (the wrapping sum keeps the
    /// fraction bits). `x`'s format is signed, with at least two fraction bits.
    pub fn quarter_wave(&mut self, x: Value) -> Value {
        let ty = self.ty(x);
        let quarter = self.real(ty, 0.25);
        let half = self.real(ty, 0.5);
        let turned = self.binary(BinaryOp::AddWrap, x, quarter);
        let q = self.frac(turned);
        let d = self.binary(BinaryOp::Sub, q, half);
        let a = self.unary(crate::ir::UnaryOp::Abs, d);
        self.binary(BinaryOp::Sub, quarter, a)
    }

    /// sin(2πx) for x in turns, within 2⁻¹⁵ of the true value (see docs/semantics.md).
    pub fn sin_turns(&mut self, x: Value) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let one = self.int_const(f, 1);
        let u = self.quarter_wave(x);
        // Horner in u² with 30 fraction bits for u and 24 for the partial sums.
        let (tu, tp) = (fx(true, 1, 30), fx(true, 7, 24));
        let u = self.convert(u, tu);
        let u2 = self.binary_to(BinaryOp::Mul, u, u, tu);
        let mut acc = self.real(tp, consts::SIN_COEFFS[4]);
        for &c in consts::SIN_COEFFS[..4].iter().rev() {
            let m = self.binary_to(BinaryOp::Mul, acc, u2, tp);
            let k = self.real(tp, c);
            acc = self.binary(BinaryOp::Add, m, k);
        }
        let s = self.binary_to(BinaryOp::Mul, acc, u, tp);
        let s = self.convert(s, ty);
        let lo = self.int_const(f, -1);
        self.clamp(s, lo, one)
    }

    /// Gardner's sum of sines (1984): the product of two sums of `terms` sine waves, one along
    /// x and one along y, at frequencies `freq · 2^i` and amplitudes `gain^i`, each wave's phase
    /// shifted by a quarter turn times a sine of the other coordinate at half its frequency.
    /// Normalized to [0, 1].
    pub fn sines(&mut self, x: Value, y: Value, terms: u32, freq: Value, gain: Value) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let one = self.int_const(f, 1);
        let (quarter, half) = (self.real(ty, 0.25), self.real(ty, 0.5));
        let mut sx = self.c(ty, 0);
        let mut sy = self.c(ty, 0);
        let mut total = self.c(ty, 0);
        let mut amp = one;
        let mut fr = freq;
        for _ in 0..terms {
            let hf = self.binary_to(BinaryOp::Mul, fr, half, ty);
            let wave = |b: &mut Builder, along: Value, across: Value| {
                let a = b.binary_to(BinaryOp::Mul, across, hf, ty);
                let shift = b.sin_turns(a);
                let shift = b.binary_to(BinaryOp::Mul, shift, quarter, ty);
                let t = b.binary_to(BinaryOp::Mul, along, fr, ty);
                let t = b.binary(BinaryOp::Add, t, shift);
                let s = b.sin_turns(t);
                let s = b.binary(BinaryOp::Add, s, one);
                b.binary_to(BinaryOp::Mul, s, amp, ty)
            };
            let wx = wave(self, x, y);
            let wy = wave(self, y, x);
            sx = self.binary(BinaryOp::Add, sx, wx);
            sy = self.binary(BinaryOp::Add, sy, wy);
            total = self.binary(BinaryOp::Add, total, amp);
            amp = self.binary_to(BinaryOp::Mul, amp, gain, ty);
            let two = self.int_const(f, 2);
            fr = self.binary_to(BinaryOp::Mul, fr, two, ty);
        }
        // Each sum lies in [0, 2·total].
        let two = self.int_const(f, 2);
        let span = self.binary_to(BinaryOp::Mul, total, two, ty);
        let nx = self.binary_to(BinaryOp::Div, sx, span, ty);
        let ny = self.binary_to(BinaryOp::Div, sy, span, ty);
        let r = self.binary_to(BinaryOp::Mul, nx, ny, ty);
        let zero = self.c(ty, 0);
        self.clamp(r, zero, one)
    }

    /// The Julia set of z² + c: the fraction of `iterations` steps that z, starting at
    /// (x, y), stays inside the circle of radius 2. Unrolled: T-code has no loops. An escaped
    /// point's z is frozen, so nothing overflows.
    pub fn julia(&mut self, x: Value, y: Value, cr: Value, ci: Value, iterations: u32) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let one = self.int_const(f, 1);
        let zero = self.c(ty, 0);
        let four = self.int_const(f, 4);
        let (mut zr, mut zi) = (x, y);
        let mut count = zero;
        let mut alive: Option<Value> = None;
        for _ in 0..iterations {
            let zr2 = self.binary_to(BinaryOp::Mul, zr, zr, ty);
            let zi2 = self.binary_to(BinaryOp::Mul, zi, zi, ty);
            let mag = self.binary(BinaryOp::Add, zr2, zi2);
            let inside = self.cmp(CmpOp::Lt, mag, four);
            let a = match alive {
                Some(a) => self.binary(BinaryOp::And, a, inside),
                None => inside,
            };
            alive = Some(a);
            let re = self.binary(BinaryOp::Sub, zr2, zi2);
            let re = self.binary(BinaryOp::Add, re, cr);
            let p = self.binary_to(BinaryOp::Mul, zr, zi, ty);
            let im = self.binary(BinaryOp::Add, p, p);
            let im = self.binary(BinaryOp::Add, im, ci);
            zr = self.select(a, re, zr);
            zi = self.select(a, im, zi);
            let step = self.select(a, one, zero);
            count = self.binary(BinaryOp::Add, count, step);
        }
        let n = self.int_const(f, iterations.max(1) as i64);
        self.binary_to(BinaryOp::Div, count, n, ty)
    }

    /// Cellular noise (Worley 1996): the distance from (x, y) to the nearest of the feature
    /// points, one at a hashed position in each unit cell, clamped to [0, 1].
    pub fn cells(&mut self, x: Value, y: Value) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let (xi, yi) = (self.lattice(x), self.lattice(y));
        let (fx0, fy0) = (self.frac(x), self.frac(y));
        let low = self.c(INT, 0xffff);
        let step = self.c(ty, 1); // 2^-16: turns a 16-bit integer into a fraction
        let mut best = self.int_const(f, 4);
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (cdx, cdy) = (self.c(INT, dx), self.c(INT, dy));
                let cx = self.binary(BinaryOp::AddWrap, xi, cdx);
                let cy = self.binary(BinaryOp::AddWrap, yi, cdy);
                let h = self.hash(&[cx, cy]);
                let hx = self.binary(BinaryOp::And, h, low);
                let hs = self.shift(ShiftOp::Shr, h, 16);
                let hy = self.binary(BinaryOp::And, hs, low);
                let px = self.binary_to(BinaryOp::Mul, hx, step, ty);
                let py = self.binary_to(BinaryOp::Mul, hy, step, ty);
                let (ox, oy) = (self.int_const(f, dx), self.int_const(f, dy));
                let px = self.binary(BinaryOp::Add, px, ox);
                let py = self.binary(BinaryOp::Add, py, oy);
                let ddx = self.binary(BinaryOp::Sub, px, fx0);
                let ddy = self.binary(BinaryOp::Sub, py, fy0);
                let d2x = self.binary_to(BinaryOp::Mul, ddx, ddx, ty);
                let d2y = self.binary_to(BinaryOp::Mul, ddy, ddy, ty);
                let d2 = self.binary(BinaryOp::Add, d2x, d2y);
                best = self.binary(BinaryOp::Min, best, d2);
            }
        }
        let d = self.sqrt(best, ty);
        let (zero, one) = (self.c(ty, 0), self.int_const(f, 1));
        self.clamp(d, zero, one)
    }

    /// The segment a position falls in, by comparison with each boundary: the segment's
    /// index as a value, and for each boundary whether the position has passed it. The
    /// position is clamped to [0, `segments`].
    fn segment(&mut self, pos: Value, segments: usize) -> (Value, Vec<Value>) {
        let f = self.fixed_of(pos);
        let mut index = self.int_const(f, 0);
        let mut passed = Vec::new();
        for s in 1..segments {
            let k = self.int_const(f, s as i64);
            let c = self.cmp(CmpOp::Ge, pos, k);
            index = self.select(c, k, index);
            passed.push(c);
        }
        (index, passed)
    }

    /// Where x (clamped to [0, 1]) falls among `spans` equal segments: the fraction of its
    /// segment it has covered, and the boundaries it has passed (for [`Builder::pick`]).
    fn unit_segment(&mut self, x: Value, spans: usize) -> (Value, Vec<Value>) {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let (zero, one) = (self.c(ty, 0), self.int_const(f, 1));
        let x = self.clamp(x, zero, one);
        let n = self.int_const(f, spans as i64);
        let pos = self.binary_to(BinaryOp::Mul, x, n, ty);
        let (index, passed) = self.segment(pos, spans);
        (self.binary(BinaryOp::Sub, pos, index), passed)
    }

    /// Picks `values[i + offset]` for the segment i that `passed` describes.
    fn pick(&mut self, passed: &[Value], values: &[Value], offset: usize) -> Value {
        let mut v = values[offset];
        for (s, &c) in passed.iter().enumerate() {
            v = self.select(c, values[s + 1 + offset], v);
        }
        v
    }

    /// A Catmull-Rom spline through `knots` (at least four) spaced evenly over x in [0, 1],
    /// as in Perlin's and RenderMan's `spline`: the first and last knots only shape the ends.
    pub fn spline(&mut self, x: Value, knots: &[Value]) -> Value {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let (t, passed) = self.unit_segment(x, knots.len() - 3);
        let p: Vec<Value> = (0..4).map(|k| self.pick(&passed, knots, k)).collect();
        // 2·p(t) = 2p1 + (p2 − p0)t + (2p0 − 5p1 + 4p2 − p3)t² + (3p1 − p0 − 3p2 + p3)t³.
        let k = |b: &mut Builder, n: i64| b.int_const(f, n);
        let lin = |b: &mut Builder, terms: &[(i64, Value)]| {
            let mut acc = b.c(ty, 0);
            for &(c, v) in terms {
                let cv = k(b, c);
                let m = b.binary_to(BinaryOp::Mul, v, cv, ty);
                acc = b.binary(BinaryOp::Add, acc, m);
            }
            acc
        };
        let a0 = lin(self, &[(2, p[1])]);
        let a1 = lin(self, &[(-1, p[0]), (1, p[2])]);
        let a2 = lin(self, &[(2, p[0]), (-5, p[1]), (4, p[2]), (-1, p[3])]);
        let a3 = lin(self, &[(-1, p[0]), (3, p[1]), (-3, p[2]), (1, p[3])]);
        let h = self.binary_to(BinaryOp::Mul, a3, t, ty);
        let h = self.binary(BinaryOp::Add, h, a2);
        let h = self.binary_to(BinaryOp::Mul, h, t, ty);
        let h = self.binary(BinaryOp::Add, h, a1);
        let h = self.binary_to(BinaryOp::Mul, h, t, ty);
        let h = self.binary(BinaryOp::Add, h, a0);
        let half = self.real(ty, 0.5);
        self.binary_to(BinaryOp::Mul, h, half, ty)
    }

    /// A piecewise-linear table lookup: `entries` (at least two) spaced evenly over x in
    /// [0, 1], x clamped to that range.
    pub fn table(&mut self, x: Value, entries: &[Value]) -> Value {
        let (t, passed) = self.unit_segment(x, entries.len() - 1);
        let a = self.pick(&passed, entries, 0);
        let b = self.pick(&passed, entries, 1);
        self.lerp(a, b, t)
    }

    /// The running integral of the piecewise-linear table, in units of the knot spacing,
    /// at `pos` (a position in knot units, any value): constant extension past either end.
    fn table_integral(&mut self, pos: Value, entries: &[Value], prefix: &[Value]) -> Value {
        let ty = self.ty(pos);
        let f = self.fixed_of(pos);
        let spans = entries.len() - 1;
        let zero = self.c(ty, 0);
        let end = self.int_const(f, spans as i64);
        let p = self.clamp(pos, zero, end);
        let (index, passed) = self.segment(p, spans);
        let t = self.binary(BinaryOp::Sub, p, index);
        let e0 = self.pick(&passed, entries, 0);
        let e1 = self.pick(&passed, entries, 1);
        let base = self.pick(&passed, prefix, 0);
        // ∫ over the segment's first t: e0·t + (e1 − e0)·t²/2.
        let d = self.binary(BinaryOp::Sub, e1, e0);
        let t2 = self.binary_to(BinaryOp::Mul, t, t, ty);
        let half = self.real(ty, 0.5);
        let q = self.binary_to(BinaryOp::Mul, t2, half, ty);
        let q = self.binary_to(BinaryOp::Mul, d, q, ty);
        let l = self.binary_to(BinaryOp::Mul, e0, t, ty);
        let inside = self.binary(BinaryOp::Add, base, l);
        let inside = self.binary(BinaryOp::Add, inside, q);
        // Past the ends the table is constant.
        let below = self.binary(BinaryOp::Min, pos, zero);
        let below = self.binary_to(BinaryOp::Mul, entries[0], below, ty);
        let over = self.binary(BinaryOp::Sub, pos, end);
        let over = self.binary(BinaryOp::Max, over, zero);
        let over = self.binary_to(BinaryOp::Mul, entries[spans], over, ty);
        let r = self.binary(BinaryOp::Add, inside, below);
        self.binary(BinaryOp::Add, r, over)
    }

    /// The antialiased table lookup: the mean of the piecewise-linear table over
    /// [x − w/2, x + w/2] clipped to the table's domain [0, 1], from the table's integral (a
    /// piecewise quadratic) at the window's ends; a window of no width inside the domain is
    /// the plain lookup.
    pub fn table_filtered(&mut self, x: Value, w: Value, entries: &[Value]) -> Value {
        self.tables_filtered(x, w, &[entries])[0]
    }

    /// [`Builder::table_filtered`] of several tables (a colour's channels) at one `x` and
    /// `w`. The window's test comes after every table's mean and before the plain lookups
    /// it falls back to, so that where no pixel of a group has a window of no width, a
    /// backend can jump over all of the lookups at once (`passes::skips`).
    pub fn tables_filtered(&mut self, x: Value, w: Value, tables: &[&[Value]]) -> Vec<Value> {
        let ty = self.ty(x);
        let f = self.fixed_of(x);
        let w = self.unary(crate::ir::UnaryOp::Abs, w);
        let half = self.real(ty, 0.5);
        let zero = self.c(ty, 0);
        // Each table's mean over the window, and the window's width in its knot units.
        let mut means = Vec::with_capacity(tables.len());
        for entries in tables {
            let spans = entries.len() - 1;
            let n = self.int_const(f, spans as i64);
            // Prefix sums: the integral from 0 to each knot, in knot units.
            let mut prefix = vec![self.c(ty, 0)];
            for i in 0..spans {
                let s = self.binary(BinaryOp::Add, entries[i], entries[i + 1]);
                let s = self.binary_to(BinaryOp::Mul, s, half, ty);
                let next = self.binary(BinaryOp::Add, prefix[i], s);
                prefix.push(next);
            }
            let wn = self.binary_to(BinaryOp::Mul, w, n, ty);
            let xn = self.binary_to(BinaryOp::Mul, x, n, ty);
            let hw = self.shift(ShiftOp::Shr, wn, 1);
            let a = self.binary(BinaryOp::Sub, xn, hw);
            let b = self.binary(BinaryOp::Add, a, wn);
            // The input of a table lies in its domain, so the window is clipped to it.
            let a = self.binary(BinaryOp::Max, a, zero);
            let b = self.binary(BinaryOp::Min, b, n);
            let ia = self.table_integral(a, entries, &prefix);
            let ib = self.table_integral(b, entries, &prefix);
            let area = self.binary(BinaryOp::Sub, ib, ia);
            let width = self.binary(BinaryOp::Sub, b, a);
            means.push((self.binary_to(BinaryOp::Div, area, width, ty), width));
        }
        let nones: Vec<Value> = means.iter().map(|&(_, width)| self.cmp(CmpOp::Le, width, zero)).collect();
        let points: Vec<Value> = tables.iter().map(|entries| self.table(x, entries)).collect();
        means
            .iter()
            .zip(nones)
            .zip(points)
            .map(|((&(mean, _), none), point)| self.select(none, point, mean))
            .collect()
    }
}
