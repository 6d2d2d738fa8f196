//! Setup: what Pixel-Planes 5's Graphics Processors did for each polygon. Its vertices are
//! transformed to eye space, clipped, projected, snapped to the sub-pixel grid, and the
//! polygon is reduced to integer linear expressions `A·x + B·y + C` over the pixel grid
//! (docs/pipeline.md defines every one): three edges, and the fields the rasterizer
//! writes. Setup computes in `f64` (the GPs were floating-point i860s); from its integer
//! output on, every step is exact.

use super::mesh::{cross, dot, normalize, sub, Vec3};

/// Sub-pixel steps per pixel of a snapped vertex position.
pub const SUBPIXEL: i64 = 16;
/// Fraction bits of a linear expression's coefficients: a field's value at a pixel is
/// `(A·dx + B·dy + C) >> LINEAR_FRAC`.
pub const LINEAR_FRAC: u32 = 8;
/// Fraction bits of the depth field `Q` (`q = near / w`, 1 at the near plane).
pub const Q_FRAC: u32 = 24;
/// Fraction bits of the fields `u·q`, `v·q` and the texture-scale constant: `Q_FRAC` plus
/// the registers' 16, so that their quotient by `Q` is an s15.16 register value.
pub const UQ_FRAC: u32 = Q_FRAC + 16;
/// Pixels beyond each side of the image that clipping keeps (a guard band), so that few
/// polygons are cut by the image's sides.
pub const GUARD: f64 = 64.0;
/// The largest texture coordinate setup passes on (in texture units); beyond it u and v are
/// clamped, where the s15.16 registers and the fields' coefficients still hold them.
pub const UV_LIMIT: f64 = 16_000.0;

/// A linear expression over the pixel grid, relative to an origin pixel: its value at
/// pixel `(x, y)` is `(a·(x - ox) + b·(y - oy) + c) >> shift`, evaluated exactly (in
/// `i128`), rounded down.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Linear {
    pub a: i64,
    pub b: i64,
    pub c: i64,
}

impl Linear {
    /// The raw value at a pixel's offset `(dx, dy)` from the origin, before the shift.
    #[inline]
    pub fn raw(&self, dx: i64, dy: i64) -> i128 {
        self.a as i128 * dx as i128 + self.b as i128 * dy as i128 + self.c as i128
    }

    /// The field's value at offset `(dx, dy)`: the raw value shifted down by
    /// [`LINEAR_FRAC`], clamped to an `i64`.
    #[inline]
    pub fn at(&self, dx: i64, dy: i64) -> i64 {
        (self.raw(dx, dy) >> LINEAR_FRAC).clamp(i64::MIN as i128, i64::MAX as i128) as i64
    }
}

/// One triangle, set up: what the rasterizer needs and nothing else.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Triangle {
    /// The texture-id its pixels get (1 and up; 0 is the background).
    pub id: u16,
    /// The origin pixel of every expression below.
    pub origin: (i64, i64),
    /// The pixels it may cover: `[x0, x1) × [y0, y1)`, inside the image.
    pub bounds: [i64; 4],
    /// Its edges: a pixel is inside where all three are at least zero (the tie rule is in
    /// their constants). Unshifted: the edges are exact integers.
    pub edges: [Linear; 3],
    /// `q = near / w`, [`Q_FRAC`] fraction bits.
    pub q: Linear,
    /// `u·q` and `v·q`, [`UQ_FRAC`] fraction bits.
    pub uq: Linear,
    pub vq: Linear,
    /// The paper's texture scale constant `max(|u_x z| + |u_y z|, |v_x z| + |v_y z|)`, one
    /// value for the polygon, [`UQ_FRAC`] fraction bits: D is it divided by q.
    pub scale: i64,
    /// The normal (eye space) and the intrinsic colour, s15.16.
    pub normal: [Linear; 3],
    pub colour: [Linear; 3],
}

/// The camera of one frame: where it is, where it looks, and the image it makes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    /// The vertical field of view, in degrees.
    pub fov: f64,
    pub width: u32,
    pub height: u32,
    /// The near plane's distance, in scene units.
    pub near: f64,
}

/// The eye's frame: the camera's axes in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eye {
    pub camera: Camera,
    /// Right, up and backwards (eye space's x, y and z) in world space.
    pub axes: [Vec3; 3],
    /// Focal length in pixels: `(height / 2) / tan(fov / 2)`.
    pub focal: f64,
}

impl Eye {
    pub fn new(camera: Camera) -> Eye {
        let forward = normalize(sub(camera.target, camera.position));
        let mut right = cross(forward, [0.0, 1.0, 0.0]);
        if dot(right, right) < 1e-12 {
            right = cross(forward, [0.0, 0.0, -1.0]);
        }
        let right = normalize(right);
        let up = cross(right, forward);
        let fov = camera.fov.clamp(1.0, 170.0).to_radians();
        let focal = f64::from(camera.height) / 2.0 / (fov / 2.0).tan();
        Eye { camera, axes: [right, up, [-forward[0], -forward[1], -forward[2]]], focal }
    }

    /// A world-space point in eye space (looking down -z).
    pub fn point(&self, p: Vec3) -> Vec3 {
        let d = sub(p, self.camera.position);
        self.axes.map(|a| dot(d, a))
    }

    /// A world-space direction in eye space.
    pub fn direction(&self, v: Vec3) -> Vec3 {
        self.axes.map(|a| dot(v, a))
    }

    /// The screen position (pixels, y down) of an eye-space point in front of the eye.
    pub fn project(&self, p: Vec3) -> [f64; 2] {
        let w = -p[2];
        let c = &self.camera;
        [f64::from(c.width) / 2.0 + self.focal * p[0] / w, f64::from(c.height) / 2.0 - self.focal * p[1] / w]
    }

    /// The eye-space clipping planes (`dot(plane, [x, y, z, 1]) >= 0` inside): near, then
    /// the image's sides widened by the guard band.
    fn planes(&self) -> [[f64; 4]; 5] {
        let c = &self.camera;
        let (hw, hh, f) = (f64::from(c.width) / 2.0 + GUARD, f64::from(c.height) / 2.0 + GUARD, self.focal);
        // With w = -z: x_s >= -GUARD  <=>  f·x + hw·w >= 0, and so on.
        [
            [0.0, 0.0, -1.0, -c.near],
            [f, 0.0, -hw, 0.0],
            [-f, 0.0, -hw, 0.0],
            [0.0, f, -hh, 0.0],
            [0.0, -f, -hh, 0.0],
        ]
    }
}

/// A polygon's vertex in eye space, with what is interpolated across it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    pub normal: Vec3,
    pub uv: [f64; 2],
    pub colour: Vec3,
}

impl Vertex {
    fn lerp(&self, o: &Vertex, t: f64) -> Vertex {
        let l3 = |a: Vec3, b: Vec3| [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t);
        Vertex {
            position: l3(self.position, o.position),
            normal: l3(self.normal, o.normal),
            uv: [0, 1].map(|i| self.uv[i] + (o.uv[i] - self.uv[i]) * t),
            colour: l3(self.colour, o.colour),
        }
    }

    fn finite(&self) -> bool {
        self.position.iter().chain(&self.normal).chain(&self.uv).chain(&self.colour).all(|v| v.is_finite())
    }
}

/// What became of a polygon in setup.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetupStats {
    pub polygons: u64,
    /// Polygons facing away from the eye, not drawn.
    pub culled: u64,
    /// Polygons wholly outside the view (or behind the eye).
    pub clipped: u64,
    /// Polygons with a coordinate that is not a finite number, not drawn.
    pub non_finite: u64,
    pub triangles: u64,
}

/// Sets up one convex polygon (eye space): clips it, snaps it and emits its triangles
/// (a fan from its first vertex) to `out`.
pub fn polygon(
    eye: &Eye,
    id: u16,
    two_sided: bool,
    vs: &[Vertex],
    stats: &mut SetupStats,
    out: &mut Vec<Triangle>,
) {
    stats.polygons += 1;
    if !vs.iter().all(Vertex::finite) || vs.len() < 3 {
        stats.non_finite += u64::from(!vs.iter().all(Vertex::finite));
        return;
    }
    if !two_sided {
        // Facing away where the eye is behind the polygon's plane.
        let n = (1..vs.len() - 1).fold([0.0; 3], |acc, i| {
            let c = cross(sub(vs[i].position, vs[0].position), sub(vs[i + 1].position, vs[0].position));
            [acc[0] + c[0], acc[1] + c[1], acc[2] + c[2]]
        });
        if dot(n, vs[0].position) >= 0.0 {
            stats.culled += 1;
            return;
        }
    }
    let planes = eye.planes();
    let side = |plane: &[f64; 4], v: &Vertex| dot([plane[0], plane[1], plane[2]], v.position) + plane[3];
    // Most polygons are wholly inside every plane, or wholly outside one: no clipping.
    if planes.iter().any(|pl| vs.iter().all(|v| side(pl, v) < 0.0)) {
        stats.clipped += 1;
        return;
    }
    let inside = planes.iter().all(|pl| vs.iter().all(|v| side(pl, v) >= 0.0));
    let mut poly: Vec<Vertex> = vs.to_vec();
    for plane in planes.iter().filter(|_| !inside) {
        let d = |v: &Vertex| dot([plane[0], plane[1], plane[2]], v.position) + plane[3];
        let mut next = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let (a, b) = (&poly[i], &poly[(i + 1) % poly.len()]);
            let (da, db) = (d(a), d(b));
            if da >= 0.0 {
                next.push(*a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                next.push(a.lerp(b, da / (da - db)));
            }
        }
        poly = next;
        if poly.len() < 3 {
            stats.clipped += 1;
            return;
        }
    }
    let screen: Vec<[i64; 2]> =
        poly.iter().map(|v| eye.project(v.position).map(|c| (c * SUBPIXEL as f64).round() as i64)).collect();
    // The paper's "middle of the polygon", for the texture scale factor.
    let mid = screen.iter().fold([0.0; 2], |m, s| [m[0] + s[0] as f64, m[1] + s[1] as f64]);
    let mid = mid.map(|c| c / screen.len() as f64 / SUBPIXEL as f64);
    for i in 1..poly.len() - 1 {
        if let Some(t) =
            triangle(eye, id, [&poly[0], &poly[i], &poly[i + 1]], [screen[0], screen[i], screen[i + 1]], mid)
        {
            out.push(t);
            stats.triangles += 1;
        }
    }
}

/// One triangle of a polygon's fan (its vertices and their snapped positions), with `mid`
/// the polygon's middle: `None` where it covers no pixel centre of the image.
fn triangle(eye: &Eye, id: u16, v: [&Vertex; 3], s: [[i64; 2]; 3], mid: [f64; 2]) -> Option<Triangle> {
    let near = eye.camera.near;
    let (w, h) = (i64::from(eye.camera.width), i64::from(eye.camera.height));
    let area = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
    if area == 0 {
        return None;
    }
    // Positive area: each edge's inside is where its expression is positive.
    let (v, s) = if area > 0 { (v, s) } else { ([v[0], v[2], v[1]], [s[0], s[2], s[1]]) };
    let sub_lo = |c: i64| c.div_euclid(SUBPIXEL);
    let bounds = [
        sub_lo(s.iter().map(|p| p[0]).min().unwrap_or(0)).clamp(0, w),
        sub_lo(s.iter().map(|p| p[1]).min().unwrap_or(0)).clamp(0, h),
        (sub_lo(s.iter().map(|p| p[0]).max().unwrap_or(0)) + 1).clamp(0, w),
        (sub_lo(s.iter().map(|p| p[1]).max().unwrap_or(0)) + 1).clamp(0, h),
    ];
    // No pixel centre (at 16·i + 8) within the triangle's extent: it covers nothing.
    let centre_within = |lo: i64, hi: i64| {
        (hi - SUBPIXEL / 2).div_euclid(SUBPIXEL) >= (lo - SUBPIXEL / 2 + SUBPIXEL - 1).div_euclid(SUBPIXEL)
    };
    let (xs, ys) = (s.map(|p| p[0]), s.map(|p| p[1]));
    let extent = |v: [i64; 3]| (v.iter().copied().min().unwrap_or(0), v.iter().copied().max().unwrap_or(0));
    let ((x_lo, x_hi), (y_lo, y_hi)) = (extent(xs), extent(ys));
    if bounds[0] >= bounds[2]
        || bounds[1] >= bounds[3]
        || !centre_within(x_lo, x_hi)
        || !centre_within(y_lo, y_hi)
    {
        return None;
    }
    let origin = (sub_lo(s[0][0]), sub_lo(s[0][1]));
    let edges = [0, 1, 2].map(|e| edge(s[e], s[(e + 1) % 3], origin));
    let pos = s.map(|p| [p[0] as f64 / SUBPIXEL as f64, p[1] as f64 / SUBPIXEL as f64]);
    let plane = Plane::new(pos, origin);
    let qs = v.map(|v| near / (-v.position[2]).max(near));
    let uv = |c: usize| v.map(|v| v.uv[c].clamp(-UV_LIMIT, UV_LIMIT));
    let (us, vvs) = (uv(0), uv(1));
    let uqs = [0, 1, 2].map(|j| us[j] * qs[j]);
    let vqs = [0, 1, 2].map(|j| vvs[j] * qs[j]);
    // The texture scale factor, as the paper computes it: derivatives of u·z at the
    // polygon's middle, with u taken there.
    let (gq, guq, gvq) = (plane.gradient(qs), plane.gradient(uqs), plane.gradient(vqs));
    let q_mid = plane.value(qs, mid).max(f64::MIN_POSITIVE);
    let (u_mid, v_mid) = (plane.value(uqs, mid) / q_mid, plane.value(vqs, mid) / q_mid);
    let t_u = (guq[0] - u_mid * gq[0]).abs() + (guq[1] - u_mid * gq[1]).abs();
    let t_v = (gvq[0] - v_mid * gq[0]).abs() + (gvq[1] - v_mid * gq[1]).abs();
    let scale = (t_u.max(t_v) * (1u64 << UQ_FRAC) as f64).round() as i64;
    let attr = |f: [f64; 3], frac: u32| plane.linear(f, frac);
    Some(Triangle {
        id,
        origin,
        bounds,
        edges,
        q: attr(qs, Q_FRAC),
        uq: attr(uqs, UQ_FRAC),
        vq: attr(vqs, UQ_FRAC),
        scale,
        normal: [0, 1, 2].map(|c| attr(v.map(|v| v.normal[c]), 16)),
        colour: [0, 1, 2].map(|c| attr(v.map(|v| v.colour[c]), 16)),
    })
}

/// The edge from `a` to `b` (sub-pixel positions) as an expression over pixel centres,
/// positive on its left in the y-down image (the inside of a positive-area triangle). The
/// tie rule: a pixel centre exactly on the edge belongs to the triangle whose edge has
/// `A > 0`, or `A = 0` and `B > 0`; the triangle on the other side has exactly the negated
/// expression, so a shared edge's pixels are drawn once.
fn edge(a: [i64; 2], b: [i64; 2], origin: (i64, i64)) -> Linear {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    // E(p) = dx·(p.y - a.y) - dy·(p.x - a.x) at the centre p = 16·pixel + 8.
    let (ax, ay) = (a[0] - SUBPIXEL * origin.0, a[1] - SUBPIXEL * origin.1);
    let (ea, eb) = (-SUBPIXEL * dy, SUBPIXEL * dx);
    let c = dx * (SUBPIXEL / 2 - ay) - dy * (SUBPIXEL / 2 - ax);
    let owns = ea > 0 || (ea == 0 && eb > 0);
    Linear { a: ea, b: eb, c: if owns { c } else { c - 1 } }
}

/// The plane through a triangle's three screen positions, for fields linear in screen
/// space.
struct Plane {
    pos: [[f64; 2]; 3],
    det: f64,
    origin: (i64, i64),
}

impl Plane {
    fn new(pos: [[f64; 2]; 3], origin: (i64, i64)) -> Plane {
        let det = (pos[1][0] - pos[0][0]) * (pos[2][1] - pos[0][1])
            - (pos[2][0] - pos[0][0]) * (pos[1][1] - pos[0][1]);
        Plane { pos, det, origin }
    }

    /// The field's derivatives along x and y.
    fn gradient(&self, f: [f64; 3]) -> [f64; 2] {
        let p = &self.pos;
        let (df1, df2) = (f[1] - f[0], f[2] - f[0]);
        [
            (df1 * (p[2][1] - p[0][1]) - df2 * (p[1][1] - p[0][1])) / self.det,
            (df2 * (p[1][0] - p[0][0]) - df1 * (p[2][0] - p[0][0])) / self.det,
        ]
    }

    /// The field's value at a screen position.
    fn value(&self, f: [f64; 3], at: [f64; 2]) -> f64 {
        let g = self.gradient(f);
        f[0] + g[0] * (at[0] - self.pos[0][0]) + g[1] * (at[1] - self.pos[0][1])
    }

    /// The field as a linear expression over pixel centres from the origin pixel, with
    /// `frac` fraction bits in its value.
    fn linear(&self, f: [f64; 3], frac: u32) -> Linear {
        let g = self.gradient(f);
        let centre = [self.origin.0 as f64 + 0.5, self.origin.1 as f64 + 0.5];
        let k = (1u128 << (frac + LINEAR_FRAC)) as f64;
        // `as` saturates: a sliver's enormous gradient is clamped, deterministically.
        Linear {
            a: (g[0] * k).round() as i64,
            b: (g[1] * k).round() as i64,
            c: (self.value(f, centre) * k).round() as i64,
        }
    }
}
