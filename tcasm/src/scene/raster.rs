//! The G-buffer and its golden model, the reference rasterizer: each pixel keeps the
//! fields of its front-most triangle, evaluated exactly from the triangle's integer
//! expressions. Then the z-divide: the texture programs' inputs, derived per pixel in
//! integers. docs/pipeline.md defines every field.

use super::setup::{Triangle, Q_FRAC};
use rayon::prelude::*;

/// What a pixel holds after rasterization: its front-most triangle's fields.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GBuffer {
    pub width: u32,
    pub height: u32,
    /// The texture-id; 0 where no triangle covers the pixel.
    pub id: Vec<u16>,
    /// `q = near / w` ([`Q_FRAC`] fraction bits), at least 1 where covered, 0 elsewhere.
    pub q: Vec<i64>,
    pub uq: Vec<i64>,
    pub vq: Vec<i64>,
    /// The triangle's texture scale constant.
    pub scale: Vec<i64>,
    pub normal: [Vec<i32>; 3],
    pub colour: [Vec<i32>; 3],
}

impl GBuffer {
    pub fn new(width: u32, height: u32) -> GBuffer {
        let n = width as usize * height as usize;
        GBuffer {
            width,
            height,
            id: vec![0; n],
            q: vec![0; n],
            uq: vec![0; n],
            vq: vec![0; n],
            scale: vec![0; n],
            normal: [vec![0; n], vec![0; n], vec![0; n]],
            colour: [vec![0; n], vec![0; n], vec![0; n]],
        }
    }

    /// This G-buffer made empty at `width`×`height`, as [`GBuffer::new`] makes one, in the
    /// memory it holds already where that is enough.
    pub fn reset(&mut self, width: u32, height: u32) {
        let n = width as usize * height as usize;
        (self.width, self.height) = (width, height);
        let clear = |v: &mut Vec<i64>| {
            v.clear();
            v.resize(n, 0);
        };
        self.id.clear();
        self.id.resize(n, 0);
        for v in [&mut self.q, &mut self.uq, &mut self.vq, &mut self.scale] {
            clear(v);
        }
        for v in self.normal.iter_mut().chain(&mut self.colour) {
            v.clear();
            v.resize(n, 0);
        }
    }

    /// Every field's rows, to be written.
    fn rows(&mut self) -> Rows<'_> {
        let [n0, n1, n2] = &mut self.normal;
        let [c0, c1, c2] = &mut self.colour;
        Rows {
            id: &mut self.id,
            q: &mut self.q,
            uq: &mut self.uq,
            vq: &mut self.vq,
            scale: &mut self.scale,
            normal: [n0, n1, n2],
            colour: [c0, c1, c2],
        }
    }

    /// Pixels covered.
    pub fn covered(&self) -> usize {
        self.id.iter().filter(|&&i| i != 0).count()
    }
}

/// Whether pixel `(x, y)`'s centre is inside triangle `t`: all three edge expressions at
/// least zero (their constants carry the tie rule).
pub fn covers(t: &Triangle, x: i64, y: i64) -> bool {
    let d = (x - t.origin.0, y - t.origin.1);
    t.edges.iter().all(|e| e.raw(d.0, d.1) >= 0)
}

/// The reference rasterizer: each triangle in order, each pixel of its bounds; a pixel
/// inside all three edges takes the triangle where its depth is in front of what the pixel
/// holds (a larger q; on a tie the earlier triangle stays) and, given `behind`, in front
/// of that too (a transparent layer is drawn in front of the opaque frame's depth).
pub fn rasterize(tris: &[Triangle], g: &mut GBuffer, behind: Option<&[i64]>) {
    let w = g.width as usize;
    let mut out = g.rows();
    for t in tris {
        let [x0, y0, x1, y1] = t.bounds;
        for y in y0..y1 {
            for x in x0..x1 {
                if covers(t, x, y) {
                    let d = (x - t.origin.0, y - t.origin.1);
                    let p = y as usize * w + x as usize;
                    let q = t.q.at(d.0, d.1).max(1);
                    if q > out.q[p] && behind.is_none_or(|b| q > b[p]) {
                        out.write(p, t, q, d);
                    }
                }
            }
        }
    }
}

/// Rows of pixels a band of the fast rasterizer owns.
const BAND: usize = 16;

/// The fast rasterizer: the same G-buffer as [`rasterize`], bit for bit (the tests hold
/// it to that), with the image cut into bands of rows shared among cores, and each row's
/// run of covered pixels found from the edges' values at its start (each edge is monotone
/// along a row) instead of by testing every pixel.
pub fn rasterize_fast(tris: &[Triangle], g: &mut GBuffer, behind: Option<&[i64]>) {
    let (w, h) = (g.width as usize, g.height as usize);
    if w == 0 || h == 0 {
        return;
    }
    let bands = h.div_ceil(BAND);
    // Bin triangles by band, in order, so that each band sees its triangles in the
    // reference's order.
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (k, t) in tris.iter().enumerate() {
        let (b0, b1) = (t.bounds[1] as usize / BAND, (t.bounds[3] as usize).div_ceil(BAND));
        for bin in &mut bins[b0..b1.min(bands)] {
            bin.push(k as u32);
        }
    }
    // Each band's rows of every field, to be written by one core.
    let n = BAND * w;
    let mut rows: Vec<Rows> = Vec::with_capacity(bands);
    {
        let [n0, n1, n2] = &mut g.normal;
        let [c0, c1, c2] = &mut g.colour;
        let mut id = g.id.chunks_mut(n);
        let mut q = g.q.chunks_mut(n);
        let mut uq = g.uq.chunks_mut(n);
        let mut vq = g.vq.chunks_mut(n);
        let mut scale = g.scale.chunks_mut(n);
        let mut nm = [n0.chunks_mut(n), n1.chunks_mut(n), n2.chunks_mut(n)];
        let mut cl = [c0.chunks_mut(n), c1.chunks_mut(n), c2.chunks_mut(n)];
        while let (Some(id), Some(q), Some(uq), Some(vq), Some(scale)) =
            (id.next(), q.next(), uq.next(), vq.next(), scale.next())
        {
            let normal = nm.each_mut().map(|c| c.next().unwrap_or_default());
            let colour = cl.each_mut().map(|c| c.next().unwrap_or_default());
            rows.push(Rows { id, q, uq, vq, scale, normal, colour });
        }
    }
    rows.into_par_iter().enumerate().for_each(|(b, mut out)| {
        if bins[b].is_empty() {
            return;
        }
        let rows = (b * BAND)..((b + 1) * BAND).min(h);
        let n = rows.len() * w;
        // Visibility first: each pixel's depth and front-most triangle; then the fields of
        // that triangle alone, so that overdrawn pixels cost no field evaluations.
        let (mut q, mut front) = (vec![0i64; n], vec![u32::MAX; n]);
        let behind = behind.map(|s| &s[rows.start * w..rows.end * w]);
        for &k in &bins[b] {
            band(&tris[k as usize], k, &mut q, &mut front, w, rows.start, rows.len(), behind);
        }
        for (i, &k) in front.iter().enumerate() {
            if k != u32::MAX {
                let t = &tris[k as usize];
                let (x, y) = ((i % w) as i64, (rows.start + i / w) as i64);
                out.write(i, t, q[i], (x - t.origin.0, y - t.origin.1));
            }
        }
    });
}

/// One band's rows of each G-buffer field.
struct Rows<'a> {
    id: &'a mut [u16],
    q: &'a mut [i64],
    uq: &'a mut [i64],
    vq: &'a mut [i64],
    scale: &'a mut [i64],
    normal: [&'a mut [i32]; 3],
    colour: [&'a mut [i32]; 3],
}

impl Rows<'_> {
    fn write(&mut self, p: usize, t: &Triangle, q: i64, (dx, dy): (i64, i64)) {
        let f = Fields::of(t, dx, dy);
        self.id[p] = t.id;
        self.q[p] = q;
        self.uq[p] = f.uq;
        self.vq[p] = f.vq;
        self.scale[p] = t.scale;
        for c in 0..3 {
            self.normal[c][p] = f.normal[c];
            self.colour[c][p] = f.colour[c];
        }
    }
}

/// A triangle's fields at a pixel (all but q, which the depth test has).
struct Fields {
    uq: i64,
    vq: i64,
    normal: [i32; 3],
    colour: [i32; 3],
}

impl Fields {
    fn of(t: &Triangle, dx: i64, dy: i64) -> Fields {
        let c32 = |v: i64| v.clamp(i32::MIN as i64, i32::MAX as i64) as i32;
        Fields {
            uq: t.uq.at(dx, dy),
            vq: t.vq.at(dx, dy),
            normal: [0, 1, 2].map(|c| c32(t.normal[c].at(dx, dy))),
            colour: [0, 1, 2].map(|c| c32(t.colour[c].at(dx, dy))),
        }
    }
}

/// One triangle (number `k`) over the rows of a band starting at image row `top`: where
/// it covers a pixel in front of what the pixel holds, its depth and number.
#[allow(clippy::too_many_arguments)]
fn band(
    t: &Triangle,
    k: u32,
    q: &mut [i64],
    front: &mut [u32],
    w: usize,
    top: usize,
    rows: usize,
    behind: Option<&[i64]>,
) {
    let [x0, y0, x1, y1] = t.bounds;
    let (r0, r1) = ((y0 as usize).max(top), (y1 as usize).min(top + rows));
    for y in r0..r1 {
        let dy = y as i64 - t.origin.1;
        let dx0 = x0 - t.origin.0;
        // Edge values at the row's first pixel; each is exact in i64 (sub-pixel positions
        // are bounded by the guard band, so |A·x + B·y + C| < 2^40).
        let e = t.edges.map(|e| e.a * dx0 + e.b * dy + e.c);
        let step = t.edges.map(|e| e.a);
        // The span of x where all edges are non-negative, found without a per-pixel test:
        // each edge is monotone along the row.
        let (mut lo, mut hi) = (x0, x1);
        for k in 0..3 {
            let (v, a) = (e[k], step[k]);
            if a == 0 {
                if v < 0 {
                    hi = lo;
                }
            } else if a > 0 {
                // v + a·i >= 0  <=>  i >= ceil(-v / a)
                if v < 0 {
                    lo = lo.max(x0 + (-v + a - 1) / a);
                }
            } else if v < 0 {
                hi = lo;
            } else {
                // v + a·i >= 0  <=>  i <= v / (-a)
                hi = hi.min(x0 + v / (-a) + 1);
            }
        }
        if lo >= hi {
            continue;
        }
        let row = (y - top) * w;
        // q along the row, stepped exactly: the raw value at lo, then plus a per pixel.
        let mut raw = t.q.raw(lo - t.origin.0, dy);
        let a = t.q.a as i128;
        for x in lo..hi {
            let depth =
                ((raw >> super::setup::LINEAR_FRAC).clamp(i64::MIN as i128, i64::MAX as i128) as i64).max(1);
            raw += a;
            let p = row + x as usize;
            if depth > q[p] && behind.is_none_or(|b| depth > b[p]) {
                q[p] = depth;
                front[p] = k;
            }
        }
    }
}

/// What a frame's z-divide needs beyond the G-buffer: constants of the camera and time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Divide {
    /// The Time register, raw s15.16.
    pub time: i64,
    /// The near plane's distance, raw s15.16.
    pub near: i64,
    /// Twice the focal length in pixels, 8 fraction bits: the eye vector's z in the units
    /// its x and y are counted in.
    pub focal2: i64,
}

impl Divide {
    /// The z-divide's constants of a frame seen by `eye` at Time `time` (raw s15.16).
    pub fn new(eye: &super::setup::Eye, time: i64) -> Divide {
        Divide {
            time,
            near: (eye.camera.near * 65536.0).round().clamp(1.0, i32::MAX as f64) as i64,
            focal2: (eye.focal * 2.0 * 256.0).round() as i64,
        }
    }
}

/// A pixel input a program may read, as the z-divide derives it from the G-buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    U,
    V,
    D,
    Time,
    Normal(usize),
    Colour(usize),
    Eye(usize),
    Dist,
}

impl Field {
    /// The field an input register names; `None` for a name that is not a pixel input.
    pub fn from_name(name: &str) -> Option<Field> {
        Some(match name {
            "U" => Field::U,
            "V" => Field::V,
            "D" => Field::D,
            "Time" => Field::Time,
            "N_X" => Field::Normal(0),
            "N_Y" => Field::Normal(1),
            "N_Z" => Field::Normal(2),
            "I_Red" => Field::Colour(0),
            "I_Green" => Field::Colour(1),
            "I_Blue" => Field::Colour(2),
            "E_X" => Field::Eye(0),
            "E_Y" => Field::Eye(1),
            "E_Z" => Field::Eye(2),
            "Dist" => Field::Dist,
            _ => return None,
        })
    }

    /// The register's value at pixel `p`: U, V and D are the stored products divided by q,
    /// rounded down (the z-divide); the eye vector is the pixel centre's direction,
    /// normalized in integers; the distance is `w·|e|/e_z` with `w = near / q`. All clamped
    /// to the registers' 32 bits.
    pub fn at(self, g: &GBuffer, d: &Divide, p: usize) -> i64 {
        let c32 = |v: i128| v.clamp(i32::MIN as i128, i32::MAX as i128) as i64;
        let q = g.q[p].max(1) as i128;
        let eye = || {
            let (e, len) = eye(g, d, p);
            (e, len as i128)
        };
        match self {
            Field::U => c32((g.uq[p] as i128).div_euclid(q)),
            Field::V => c32((g.vq[p] as i128).div_euclid(q)),
            Field::D => c32((g.scale[p] as i128).div_euclid(q)).max(0),
            Field::Time => d.time,
            Field::Normal(c) => i64::from(g.normal[c][p]),
            Field::Colour(c) => i64::from(g.colour[c][p]),
            Field::Eye(c) => {
                let (e, len) = eye();
                c32((e[c] as i128 * (1 << 16)).div_euclid(len))
            }
            Field::Dist => {
                let (_, len) = eye();
                c32((d.near as i128 * (1 << Q_FRAC) * len).div_euclid(q * d.focal2.max(1) as i128))
            }
        }
    }
}

/// The input columns `names` (pixel input registers; another name gives zeros) for the
/// pixels `pixels`, in that order, as 32-bit words (see [`gather`]).
pub fn columns(g: &GBuffer, d: &Divide, pixels: &[u32], names: &[&str]) -> Vec<Vec<u32>> {
    let fields: Vec<Option<Field>> = names.iter().map(|n| Field::from_name(n)).collect();
    let mut cols: Vec<Vec<u32>> = fields.iter().map(|_| vec![0; pixels.len()]).collect();
    let mut views: Vec<&mut [u32]> = cols.iter_mut().map(Vec::as_mut_slice).collect();
    gather(g, d, pixels, &fields, &mut views);
    cols
}

/// Pixels a gather computes on one core; longer ones are shared among cores in pieces of
/// this many.
const GATHER_PIECE: usize = 4096;

/// Writes into `out[k]` field `fields[k]` (zeros for `None`) of each of `pixels`, in that
/// order: what [`Field::at`] gives, as the 32-bit word an engine reads
/// ([`tcir::engine::to_word`]; every field is clamped to the registers' 32 bits), computed
/// a column at a time. A run longer than one piece is shared among cores.
pub fn gather(g: &GBuffer, d: &Divide, pixels: &[u32], fields: &[Option<Field>], out: &mut [&mut [u32]]) {
    gather_with(g, d, None, pixels, fields, out)
}

/// Each pixel's eye vector as `E_X`, `E_Y` and `E_Z` read it, and its length: what depends
/// only on the pixel's place, the image's size and the focal length, so one table serves a
/// run of frames (the camera may move: the vector is in eye space).
#[derive(Clone, Debug, Default)]
pub struct Eyes {
    key: (u32, u32, i64),
    words: [Vec<u32>; 3],
    len: Vec<i64>,
}

impl Eyes {
    /// The table for `g`'s size and `d`'s focal length, computed anew only where they
    /// changed.
    pub fn update(&mut self, g: &GBuffer, d: &Divide) {
        let key = (g.width, g.height, d.focal2);
        if key == self.key && self.len.len() == g.id.len() {
            return;
        }
        let all: Vec<([i64; 3], i64)> = (0..g.id.len()).into_par_iter().map(|p| eye(g, d, p)).collect();
        for (c, words) in self.words.iter_mut().enumerate() {
            *words = all.par_iter().map(|(e, len)| div32_64(e[c] << 16, *len) as i32 as u32).collect();
        }
        self.len = all.iter().map(|&(_, len)| len).collect();
        self.key = key;
    }
}

/// [`gather`], reading the eye vectors from `eyes` where given (made for `g` and `d`).
pub fn gather_with(
    g: &GBuffer,
    d: &Divide,
    eyes: Option<&Eyes>,
    pixels: &[u32],
    fields: &[Option<Field>],
    out: &mut [&mut [u32]],
) {
    if pixels.len() > 2 * GATHER_PIECE {
        let mut pieces: Vec<Vec<&mut [u32]>> =
            (0..pixels.len().div_ceil(GATHER_PIECE)).map(|_| Vec::new()).collect();
        for column in out.iter_mut() {
            for (k, chunk) in column.chunks_mut(GATHER_PIECE).enumerate() {
                pieces[k].push(chunk);
            }
        }
        pieces.into_par_iter().enumerate().for_each(|(k, mut piece)| {
            let end = ((k + 1) * GATHER_PIECE).min(pixels.len());
            gather_with(g, d, eyes, &pixels[k * GATHER_PIECE..end], fields, &mut piece);
        });
        return;
    }
    // The eye vector and its length, once a pixel, where any column needs them and no
    // table has them.
    let needs_eye = eyes.is_none() && fields.iter().any(|f| matches!(f, Some(Field::Eye(_) | Field::Dist)));
    let own: Vec<([i64; 3], i64)> =
        if needs_eye { pixels.iter().map(|&p| eye(g, d, p as usize)).collect() } else { Vec::new() };
    for (f, column) in fields.iter().zip(out.iter_mut()) {
        let column = &mut **column;
        match f {
            None => column.fill(0),
            Some(Field::U) => each(column, pixels, |_, p| div32_64(g.uq[p], g.q[p].max(1))),
            Some(Field::V) => each(column, pixels, |_, p| div32_64(g.vq[p], g.q[p].max(1))),
            Some(Field::D) => each(column, pixels, |_, p| div32_64(g.scale[p], g.q[p].max(1)).max(0)),
            Some(Field::Time) => column.fill(d.time as i32 as u32),
            Some(Field::Normal(c)) => each(column, pixels, |_, p| i64::from(g.normal[*c][p])),
            Some(Field::Colour(c)) => each(column, pixels, |_, p| i64::from(g.colour[*c][p])),
            Some(Field::Eye(c)) => match eyes {
                Some(t) => {
                    for (w, &p) in column.iter_mut().zip(pixels) {
                        *w = t.words[*c][p as usize];
                    }
                }
                None => each(column, pixels, |i, _| {
                    let (e, len) = own[i];
                    div32_64(e[*c] << 16, len)
                }),
            },
            Some(Field::Dist) => each(column, pixels, |i, p| {
                let len = eyes.map_or_else(|| own[i].1, |t| t.len[p]);
                let num = d.near as i128 * (1 << Q_FRAC) * len as i128;
                div32(num, g.q[p].max(1) as i128 * d.focal2.max(1) as i128)
            }),
        }
    }
}

/// `column[i]` = `f(i, pixels[i])` for each pixel, as a word (the value is within 32 bits).
fn each(column: &mut [u32], pixels: &[u32], f: impl Fn(usize, usize) -> i64) {
    for (i, (w, &p)) in column.iter_mut().zip(pixels).enumerate() {
        *w = f(i, p as usize) as i32 as u32;
    }
}

/// [`div32`] in i64 arithmetic, for `0 < d < 2^31` (q, an eye vector's length): then
/// `d·2^31`, and the quotient times `d` within the clamp, fit an i64.
fn div32_64(n: i64, d: i64) -> i64 {
    let (lo, hi) = (i32::MIN as i64, i32::MAX as i64);
    if n.unsigned_abs() < 1 << 53 && d < 1 << 53 {
        // Both exact as doubles, the rounded quotient lies in [k, k + 1] for k = floor(n / d),
        // and it is k + 1 only where n / d is: were it not, n / d would be at least 1/d below
        // k + 1, while rounding moves it at most |n / d|·2^-53 < 1/d. So truncation gives k,
        // or k + 1 for a negative quotient that is not an integer, which one product tells.
        let t = (n as f64 / d as f64) as i64;
        let k = if t * d > n { t - 1 } else { t };
        return k.clamp(lo, hi);
    }
    if d >= 1 << 31 {
        return div32(n as i128, d as i128);
    }
    if n >= d * (hi + 1) {
        return hi;
    }
    if n < d * lo {
        return lo;
    }
    let mut q = (n as f64 / d as f64) as i64;
    while q * d > n {
        q -= 1;
    }
    while (q + 1) * d <= n {
        q += 1;
    }
    q
}

/// `floor(n / d)` for `d > 0`, clamped to the registers' 32 bits: exactly what
/// `n.div_euclid(d)` then a clamp give, from a floating-point quotient corrected by a step
/// or two (the clamp bounds the quotient, so the estimate is within 2 of it), since a
/// 128-bit division is slow.
fn div32(n: i128, d: i128) -> i64 {
    let (lo, hi) = (i32::MIN as i128, i32::MAX as i128);
    if n >= d * (hi + 1) {
        return hi as i64;
    }
    if n < d * lo {
        return lo as i64;
    }
    // The estimate in hardware conversions: a 128-bit integer's own is a slow library
    // call, its halves' are instructions (and as close: a few units in the last place).
    let double = |v: i128| match i64::try_from(v) {
        Ok(v) => v as f64,
        Err(_) => (v >> 64) as i64 as f64 * 18_446_744_073_709_551_616.0 + v as u64 as f64,
    };
    let estimate = double(n) / double(d);
    let mut q = estimate as i64 as i128;
    while q * d > n {
        q -= 1;
    }
    while (q + 1) * d <= n {
        q += 1;
    }
    q as i64
}

/// The eye vector of pixel `p` (unnormalized: x and y in half pixels, 8 fraction bits)
/// and its length, rounded down.
fn eye(g: &GBuffer, d: &Divide, p: usize) -> ([i64; 3], i64) {
    let (x, y) = ((p % g.width as usize) as i64, (p / g.width as usize) as i64);
    let e = [(i64::from(g.width) - 2 * x - 1) << 8, (2 * y + 1 - i64::from(g.height)) << 8, d.focal2];
    // Each component is under 2^29 (a focal length under 2^20 pixels), so the sum of
    // squares fits a u64.
    let sum = e.iter().map(|&c| (c * c) as u64).sum::<u64>();
    (e, isqrt(sum).max(1) as i64)
}

/// The square root of `v`, rounded down: from the floating-point root, corrected to the
/// exact integer (what `u64::isqrt` gives, faster).
fn isqrt(v: u64) -> u64 {
    if v < 1 << 52 {
        // The correctly rounded root of an exact double is exact when truncated: a root
        // that is not an integer k + 1 lies at least 1/(2(k + 1)) below it, more than the
        // rounding's (k + 1)·2^-53 for (k + 1)^2 <= 2^52.
        return (v as f64).sqrt() as u64;
    }
    let mut r = (v as f64).sqrt() as u64;
    while r.checked_mul(r).is_none_or(|s| s > v) {
        r -= 1;
    }
    while (r + 1).checked_mul(r + 1).is_some_and(|s| s <= v) {
        r += 1;
    }
    r
}

#[cfg(test)]
mod tests {
    #[test]
    fn div32_is_the_clamped_floor() {
        let mut x = 7u64;
        for k in 0..200_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let n = ((x as i64 >> (k % 40)) as i128) << (k % 50);
            let d = ((x >> (k % 60 + 3)) as i128).max(1);
            let want = n.div_euclid(d).clamp(i32::MIN as i128, i32::MAX as i128) as i64;
            assert_eq!(super::div32(n, d), want, "{n} / {d}");
            if let (Ok(n), Ok(d)) = (i64::try_from(n), i64::try_from(d)) {
                assert_eq!(super::div32_64(n, d), want, "{n} / {d} in i64");
            }
            // Next to multiples of the divisor, where a rounded quotient would go wrong,
            // around the largest numerators of the floating-point path.
            let d = (x >> (k % 40 + 24)).max(1) as i64;
            let q = (x as i64 >> (k % 64)) % ((1 << 53) / d).max(1);
            for e in [-1, 0, 1] {
                let n = q * d + e;
                let want = n.div_euclid(d).clamp(i32::MIN as i64, i32::MAX as i64);
                assert_eq!(super::div32_64(n, d), want, "{n} / {d} next to a multiple");
            }
        }
    }

    #[test]
    fn isqrt_is_the_exact_root() {
        let mut x = 1u64;
        for k in 0..20_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            for v in [k, x >> (k % 64), (x >> 34).pow(2), (x >> 34).pow(2).saturating_sub(1), u64::MAX - k] {
                assert_eq!(super::isqrt(v), v.isqrt(), "{v}");
            }
        }
    }
}
