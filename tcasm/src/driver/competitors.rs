//! Hand-written Rust versions of three stdlib textures: what a user would write instead of
//! T-code. Each computes exactly the bits of its T-code program (tested against the
//! interpreter), in plain idiomatic Rust over `i32` raw s15.16 values and `i64`
//! intermediates, so a benchmark against them is fair.

const ONE: i32 = 1 << 16;

fn mul(a: i32, b: i32) -> i32 {
    ((a as i64 * b as i64) >> 16).clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

fn mul_wrap(a: i32, b: i32) -> i32 {
    ((a as i64 * b as i64) >> 16) as i32
}

fn div(a: i32, b: i32) -> i32 {
    if b == 0 {
        return match a.signum() {
            1 => i32::MAX,
            -1 => i32::MIN,
            _ => 0,
        };
    }
    let (n, d) = ((a as i64) << 16, b as i64);
    let q = n / d - ((n % d != 0) && ((n < 0) != (d < 0))) as i64;
    q.clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

fn abs(a: i32) -> i32 {
    a.checked_abs().unwrap_or(i32::MAX)
}

fn neg(a: i32) -> i32 {
    a.checked_neg().unwrap_or(i32::MAX)
}

fn lerp(a: i32, b: i32, t: i32) -> i32 {
    a.saturating_add(mul(b.saturating_sub(a), t))
}

/// The antialiased square wave, as `tcir::library::Builder::swave` defines it.
pub fn swave(x: i32, width: i32, phase: i32, freq: i32, duty: i32) -> i32 {
    let duty = duty.clamp(0, ONE);
    let t = mul(x, freq).saturating_add(phase);
    let w = abs(mul(width, freq)).min(1024 * ONE);
    let a = t.wrapping_sub(w >> 1);
    let b = a.wrapping_add(w);
    let integral = |x: i32| mul_wrap(x & !(ONE - 1), duty).wrapping_add((x & (ONE - 1)).min(duty));
    if w == 0 {
        return if (t & (ONE - 1)) < duty { ONE } else { 0 };
    }
    div(integral(b).wrapping_sub(integral(a)), w).clamp(0, ONE)
}

/// The uniforms of `checker.tc`: phase, frequency, duty.
#[derive(Clone, Copy, Debug)]
pub struct CheckerParams {
    pub phase: i32,
    pub freq: i32,
    pub duty: i32,
}

/// `checker.tc`: one grey value per pixel.
pub fn checker(u: &[i32], v: &[i32], d: &[i32], p: CheckerParams, out: &mut [i32]) {
    for (((o, &u), &v), &d) in out.iter_mut().zip(u).zip(v).zip(d) {
        let r = swave(u, d, p.phase, p.freq, p.duty);
        let s = swave(v, d, p.phase, p.freq, p.duty);
        let t = mul(r, s);
        *o = r.saturating_add(s).saturating_sub(t).saturating_sub(t);
    }
}

/// The uniforms of `stripes.tc`: phase, frequency, duty, and the two colours.
#[derive(Clone, Copy, Debug)]
pub struct StripesParams {
    pub phase: i32,
    pub freq: i32,
    pub duty: i32,
    pub dark: [i32; 3],
    pub light: [i32; 3],
}

/// `stripes.tc`: three colour channels per pixel.
pub fn stripes(u: &[i32], d: &[i32], p: StripesParams, out: [&mut [i32]; 3]) {
    let [red, green, blue] = out;
    for ((((r, g), b), &u), &d) in red.iter_mut().zip(green.iter_mut()).zip(blue.iter_mut()).zip(u).zip(d) {
        let s = swave(u, d, p.phase, p.freq, p.duty);
        *r = lerp(p.dark[0], p.light[0], s);
        *g = lerp(p.dark[1], p.light[1], s);
        *b = lerp(p.dark[2], p.light[2], s);
    }
}

fn real(v: f64) -> i32 {
    (v * ONE as f64).round() as i32
}

fn mix(h: i32) -> i32 {
    let h = (h ^ (h >> 15)).wrapping_mul(0x297a_2d39);
    h ^ (h >> 13)
}

fn hash(x: i32, y: i32) -> i32 {
    mix(mix(x.wrapping_mul(0x27d4_eb2d)) ^ y.wrapping_mul(0x1656_67b1))
}

fn fade(t: i32) -> i32 {
    let a = mul(mul(t, 6 * ONE).saturating_sub(15 * ONE), t).saturating_add(10 * ONE);
    mul(mul(mul(t, t), t), a)
}

/// `a × s` for `s` with 14 fraction bits, to `a`'s 16.
fn mul14(a: i32, s: i32) -> i32 {
    ((a as i64 * s as i64) >> 14).clamp(i32::MIN as i64, i32::MAX as i64) as i32
}

fn grad(h: i32, dx: i32, dy: i32) -> i32 {
    // √½ in s1.14, as the library holds it.
    let s = (std::f64::consts::FRAC_1_SQRT_2 * 16384.0).round() as i32;
    let diagonal = h & 1 != 0;
    let straight = if diagonal { mul14(dx.saturating_add(dy), s) } else { dx };
    let turned = if diagonal { mul14(dy.saturating_sub(dx), s) } else { dy };
    let d = if h & 2 != 0 { turned } else { straight };
    if h & 4 != 0 {
        neg(d)
    } else {
        d
    }
}

/// 2D gradient noise, as `tcir::library::Builder::noise2` defines it.
pub fn noise2(x: i32, y: i32) -> i32 {
    let (xi, yi) = (x >> 16, y >> 16);
    let (fx, fy) = (x & (ONE - 1), y & (ONE - 1));
    let (gx, gy) = (fx.saturating_sub(ONE), fy.saturating_sub(ONE));
    let n00 = grad(hash(xi, yi), fx, fy);
    let n10 = grad(hash(xi.wrapping_add(1), yi), gx, fy);
    let n01 = grad(hash(xi, yi.wrapping_add(1)), fx, gy);
    let n11 = grad(hash(xi.wrapping_add(1), yi.wrapping_add(1)), gx, gy);
    let (wx, wy) = (fade(fx), fade(fy));
    let n = lerp(lerp(n00, n10, wx), lerp(n01, n11, wx), wy);
    mul(n, real(std::f64::consts::SQRT_2)).clamp(-ONE, ONE)
}

fn rolloff(width: i32, freq: i32) -> i32 {
    (2 * ONE).saturating_sub(mul(abs(mul(width, freq)), 2 * ONE)).clamp(0, ONE)
}

/// Fractal noise with roll-off, as `tcir::library::Builder::fnoise` defines it (2D).
pub fn fnoise(x: i32, y: i32, width: i32, octaves: u32, freq: i32, gain: i32) -> i32 {
    let (mut sum, mut amp, mut f) = (0i32, ONE, freq);
    for o in 0..octaves {
        let sx = mul(x, f).saturating_add(real(19.19 * o as f64));
        let sy = mul(y, f).saturating_add(real(7.73 * o as f64));
        let n = noise2(sx, sy);
        sum = sum.saturating_add(mul(n, mul(amp, rolloff(width, f))));
        amp = mul(amp, gain);
        f = mul(f, 2 * ONE);
    }
    sum
}

/// `noise.tc`: one grey value per pixel.
pub fn noise(u: &[i32], v: &[i32], d: &[i32], out: &mut [i32]) {
    for (((o, &u), &v), &d) in out.iter_mut().zip(u).zip(v).zip(d) {
        let n = fnoise(u, v, d, 4, 4 * ONE, ONE / 2);
        *o = mul(n, ONE / 2).saturating_add(ONE / 2);
    }
}
