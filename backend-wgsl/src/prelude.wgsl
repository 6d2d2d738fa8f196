// The exact 32-bit algorithms behind the operations whose exact result can need more than
// 32 bits before it is rounded and saturated (docs/semantics.md): WGSL has no 64-bit
// integers. Only the functions a shader calls are emitted with it.

// A 64-bit two's-complement integer, hi * 2^32 + lo.
struct W { hi: i32, lo: u32 }

fn w_i(a: i32) -> W {
    return W(a >> 31u, bitcast<u32>(a));
}

fn w_u(a: u32) -> W {
    return W(0i, a);
}

fn w_add(a: W, b: W) -> W {
    let lo = a.lo + b.lo;
    return W(a.hi + b.hi + select(0i, 1i, lo < a.lo), lo);
}

fn w_sub(a: W, b: W) -> W {
    return W(a.hi - b.hi - select(0i, 1i, a.lo < b.lo), a.lo - b.lo);
}

fn w_lt(a: W, b: W) -> bool {
    return (a.hi < b.hi) | ((a.hi == b.hi) & (a.lo < b.lo));
}

// The full product of two unsigned words, from 16-bit halves: (low word, high word).
fn mul_uu(a: u32, b: u32) -> vec2<u32> {
    let a0 = a & 0xffffu;
    let a1 = a >> 16u;
    let b0 = b & 0xffffu;
    let b1 = b >> 16u;
    let p00 = a0 * b0;
    let p01 = a0 * b1;
    let p10 = a1 * b0;
    let mid = (p00 >> 16u) + (p01 & 0xffffu) + (p10 & 0xffffu);
    let lo = (mid << 16u) | (p00 & 0xffffu);
    let hi = a1 * b1 + (p01 >> 16u) + (p10 >> 16u) + (mid >> 16u);
    return vec2<u32>(lo, hi);
}

// Signed products: the unsigned product of the bit patterns, its high word corrected for
// each negative factor.
fn w_mul_ii(a: i32, b: i32) -> W {
    let p = mul_uu(bitcast<u32>(a), bitcast<u32>(b));
    let hi = p.y - select(0u, bitcast<u32>(b), a < 0i) - select(0u, bitcast<u32>(a), b < 0i);
    return W(bitcast<i32>(hi), p.x);
}

fn w_mul_iu(a: i32, b: u32) -> W {
    let p = mul_uu(bitcast<u32>(a), b);
    return W(bitcast<i32>(p.y - select(0u, b, a < 0i)), p.x);
}

// An unsigned product can reach 2^64, past W: halved (rounding down) it fits.
fn w_mul_uu_half(a: u32, b: u32) -> W {
    let p = mul_uu(a, b);
    return W(bitcast<i32>(p.y >> 1u), (p.x >> 1u) | (p.y << 31u));
}

// An unsigned product, limited to 2^63 - 1: for a saturating result every product at or
// past that saturates alike.
fn w_mul_uu_sat(a: u32, b: u32) -> W {
    let p = mul_uu(a, b);
    let big = p.y >= 0x80000000u;
    return W(select(bitcast<i32>(p.y), 0x7fffffffi, big), select(p.x, 0xffffffffu, big));
}

// An unsigned product's low 64 bits (for a wrapping result, which keeps only low bits).
fn w_mul_uu_bits(a: u32, b: u32) -> W {
    let p = mul_uu(a, b);
    return W(bitcast<i32>(p.y), p.x);
}

// floor(a / 2^s), for a constant s.
fn w_shr(a: W, s: u32) -> W {
    if s == 0u {
        return a;
    }
    if s < 32u {
        return W(a.hi >> s, (a.lo >> s) | (bitcast<u32>(a.hi) << (32u - s)));
    }
    return W(a.hi >> 31u, bitcast<u32>(a.hi >> min(s - 32u, 31u)));
}

// a saturated into [lo, hi]: the result's 32 bits.
fn w_clamp(a: W, lo: W, hi: W) -> u32 {
    return select(select(a.lo, hi.lo, w_lt(hi, a)), lo.lo, w_lt(a, lo));
}

// a + b and a - b saturated into i32 (the commonest sums, of full-width signed values,
// in one call): the words wrap, and a sum overflowed where both operands' signs differ
// from its sign, a difference where the operands' signs differ and its sign is not a's.
// Either saturates towards a's sign.
fn add_sat(a: i32, b: i32) -> i32 {
    let s = a + b;
    return select(s, select(0x7fffffffi, bitcast<i32>(0x80000000u), a < 0i), ((a ^ s) & (b ^ s)) < 0i);
}

fn sub_sat(a: i32, b: i32) -> i32 {
    let s = a - b;
    return select(s, select(0x7fffffffi, bitcast<i32>(0x80000000u), a < 0i), ((a ^ b) & (a ^ s)) < 0i);
}

// floor(a * b / 2^s) of two signed words saturated into i32, for a constant s (the
// commonest product, of full-width signed values, in one call).
fn mul_sat(a: i32, b: i32, s: u32) -> i32 {
    return bitcast<i32>(w_clamp(w_shr(w_mul_ii(a, b), s), W(-1i, 0x80000000u), W(0i, 0x7fffffffu)));
}

// a * 2^k saturated into a type: lo and hi bound a before the shift (the type's bounds
// divided by 2^k, rounded inwards), min and max are the type's bounds as bits.
fn w_shl_sat(a: W, k: u32, lo: W, hi: W, min: u32, max: u32) -> u32 {
    return select(select(a.lo << k, max, w_lt(hi, a)), min, w_lt(a, lo));
}

// (u1 * 2^32 + u0) / v for u1 < v: (quotient, remainder). Two 16-bit quotient digits,
// each estimated by a 32-bit division and corrected at most twice (Knuth's algorithm D,
// as Hacker's Delight writes it for 32-bit words).
fn divlu(u1: u32, u0: u32, v0: u32) -> vec2<u32> {
    let s = countLeadingZeros(v0);
    let v = v0 << s;
    let vn1 = v >> 16u;
    let vn0 = v & 0xffffu;
    let un32 = (u1 << s) | select(0u, u0 >> (32u - s), s != 0u);
    let un10 = u0 << s;
    let un1 = un10 >> 16u;
    let un0 = un10 & 0xffffu;
    var q1 = un32 / vn1;
    var rhat = un32 - q1 * vn1;
    let a1 = (q1 >= 0x10000u) | (q1 * vn0 > ((rhat << 16u) | un1));
    q1 -= select(0u, 1u, a1);
    rhat += select(0u, vn1, a1);
    q1 -= select(0u, 1u, a1 & (rhat < 0x10000u) & ((q1 >= 0x10000u) | (q1 * vn0 > ((rhat << 16u) | un1))));
    let un21 = (un32 << 16u) + un1 - q1 * v;
    var q0 = un21 / vn1;
    rhat = un21 - q0 * vn1;
    let a0 = (q0 >= 0x10000u) | (q0 * vn0 > ((rhat << 16u) | un0));
    q0 -= select(0u, 1u, a0);
    rhat += select(0u, vn1, a0);
    q0 -= select(0u, 1u, a0 & (rhat < 0x10000u) & ((q0 >= 0x10000u) | (q0 * vn0 > ((rhat << 16u) | un0))));
    return vec2<u32>((q1 << 16u) + q0, ((un21 << 16u) + un0 - q0 * v) >> s);
}

// floor(±n * 2^e / (d * 2^k)) saturated into [-min_mag, max], for magnitudes n and d > 0
// and constants e and k (one of them zero). The bits.
fn div_sat(neg: bool, n: u32, d: u32, e: u32, k: u32, min_mag: u32, max: u32) -> u32 {
    // The dividend, n * 2^e as (hi, lo) or floor(n / 2^k) (nested floors are one floor),
    // and whether it lost one bits or is 2^64 or more.
    let el = min(e, 31u);
    var hi = select(0u, n >> (32u - el), el != 0u);
    var lo = n << el;
    var over = false;
    if e >= 64u {
        over = n != 0u;
    } else if e > 32u {
        over = (n >> (64u - e)) != 0u;
        hi = n << (e - 32u);
        lo = 0u;
    } else if e == 32u {
        hi = n;
        lo = 0u;
    }
    var lost = false;
    if k >= 32u {
        lo = 0u;
        lost = n != 0u;
    } else if k > 0u {
        lo = n >> k;
        lost = (n & ((1u << k) - 1u)) != 0u;
    }
    // A quotient of 2^32 or more saturates every result.
    let big = over | (hi >= d);
    let qr = divlu(select(hi, 0u, big), lo, d);
    let q = qr.x;
    let inexact = lost | (qr.y != 0u);
    let positive = select(q, max, big | (q > max));
    let negative = select(0u - (q + select(0u, 1u, inexact)), 0u - min_mag, big | (q > min_mag) | ((q == min_mag) & inexact));
    return select(positive, negative, neg);
}

// Whether the 64-bit product p (low word, high word) exceeds hi * 2^32 + lo.
fn u64_gt(p: vec2<u32>, hi: u32, lo: u32) -> bool {
    return (p.y > hi) | ((p.y == hi) & (p.x > lo));
}

// The integer square root of hi * 2^32 + lo: an f32 estimate (within 2^-18 of the root,
// allowing every f32 operation four ulps), refined once from its residual to within one,
// then made exact by comparing squares. The float only guesses; the integers decide.
fn isqrt64(hi: u32, lo: u32) -> u32 {
    let r0 = u32(min(sqrt(f32(hi) * 4294967296.0 + f32(lo)), 4294967040.0));
    let res = w_sub(W(bitcast<i32>(hi), lo), w_mul_uu_bits(r0, r0));
    let below = res.hi < 0i;
    let flip = w_sub(W(0i, 0u), res);
    let m = f32(select(res.hi, flip.hi, below)) * 4294967296.0 + f32(select(res.lo, flip.lo, below));
    let off = u32(round(select(0.0, m / (2.0 * f32(max(r0, 1u))), r0 != 0u)));
    var r = select(r0 + off, r0 - off, below);
    r = select(r, 0xffffffffu, !below & (r < r0));
    r -= select(0u, 1u, u64_gt(mul_uu(r, r), hi, lo));
    r -= select(0u, 1u, u64_gt(mul_uu(r, r), hi, lo));
    r += select(0u, 1u, (r < 0xffffffffu) & !u64_gt(mul_uu(r + 1u, r + 1u), hi, lo));
    r += select(0u, 1u, (r < 0xffffffffu) & !u64_gt(mul_uu(r + 1u, r + 1u), hi, lo));
    return r;
}

// min(isqrt(floor(a * 2^up / 2^down)), max) for a > 0 and constants up and down (one of
// them zero).
fn sqrt_sat(a: u32, up: u32, down: u32, max: u32) -> u32 {
    var hi = 0u;
    var lo = a;
    var over = false;
    if down >= 32u {
        lo = 0u;
    } else if down > 0u {
        lo = a >> down;
    } else if up >= 64u {
        over = true;
    } else if up > 32u {
        over = (a >> (64u - up)) != 0u;
        hi = a << (up - 32u);
        lo = 0u;
    } else if up == 32u {
        hi = a;
        lo = 0u;
    } else if up > 0u {
        hi = a >> (32u - up);
        lo = a << up;
    }
    return select(min(isqrt64(hi, lo), max), max, over);
}
