//! Scenes: the reference rasterizer against an independent floating-point one, the fast
//! rasterizer against the reference, and whole frames — G-buffers and bytes — the same on
//! every engine, for random scenes and the stdlib's.

use tcasm::driver::engines::Kind;
use tcasm::scene::mesh::{self, Vec3};
use tcasm::scene::raster::{self, covers, Divide, Field, GBuffer};
use tcasm::scene::setup::{self, Camera, Eye, SetupStats, Triangle, Vertex, SUBPIXEL};
use tcasm::scene::{self as sc, Rasterizer};
use tcasm_tests::scenes::{engines, programs, random_scene};
use tcir::engine::Engine;
use tcir::random::Rng;

fn eye(width: u32, height: u32) -> Eye {
    Eye::new(Camera { position: [0.0; 3], target: [0.0, 0.0, -1.0], fov: 60.0, width, height, near: 0.1 })
}

fn rnd(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * (rng.below(1 << 24) as f64 / (1u64 << 24) as f64)
}

fn vertex(p: Vec3, uv: [f64; 2]) -> Vertex {
    Vertex { position: p, normal: [0.0, 0.0, 1.0], uv, colour: [1.0; 3] }
}

/// Sets up polygons (eye space) into triangles, each with texture-id `id`.
fn tris(e: &Eye, polys: &[(u16, Vec<Vertex>)]) -> Vec<Triangle> {
    let mut out = Vec::new();
    let mut stats = SetupStats::default();
    for (id, vs) in polys {
        setup::polygon(e, *id, true, vs, &mut stats, &mut out);
    }
    out
}

/// An independent rasterizer in floating point, from the unsnapped projected vertices:
/// for a pixel centre, the barycentric coordinates of each triangle of each polygon, the
/// front-most by interpolated 1/w, and its perspective-correct u and v.
struct Float {
    tris: Vec<FloatTriangle>,
}

/// A triangle's id, screen positions, and 1/w, u/w and v/w at its vertices.
type FloatTriangle = (u16, [[f64; 2]; 3], [f64; 3], [f64; 3], [f64; 3]);

impl Float {
    fn new(e: &Eye, polys: &[(u16, Vec<Vertex>)]) -> Float {
        Float::with(e, polys, false)
    }

    /// With `snap`, from the vertices at the sub-pixel positions setup snaps them to: the
    /// triangle the G-buffer actually interpolates over.
    fn with(e: &Eye, polys: &[(u16, Vec<Vertex>)], snap: bool) -> Float {
        let grid = SUBPIXEL as f64;
        let place = |p: [f64; 2]| if snap { p.map(|c| (c * grid).round() / grid) } else { p };
        let mut tris = Vec::new();
        for (id, vs) in polys {
            for i in 1..vs.len() - 1 {
                let k = [0, i, i + 1];
                let s = k.map(|j| place(e.project(vs[j].position)));
                let iw = k.map(|j| 1.0 / -vs[j].position[2]);
                let uw = [0, 1, 2].map(|n| vs[k[n]].uv[0] * iw[n]);
                let vw = [0, 1, 2].map(|n| vs[k[n]].uv[1] * iw[n]);
                tris.push((*id, s, iw, uw, vw));
            }
        }
        Float { tris }
    }

    fn bary(s: &[[f64; 2]; 3], p: [f64; 2]) -> Option<([f64; 3], f64)> {
        let area = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[2][0] - s[0][0]) * (s[1][1] - s[0][1]);
        if area.abs() < 1e-12 {
            return None;
        }
        let w =
            |a: [f64; 2], b: [f64; 2]| ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])) / area;
        let l = [w(s[1], s[2]), w(s[2], s[0]), w(s[0], s[1])];
        // The distance in pixels from p to the nearest edge.
        let dist = [(1, 2), (2, 0), (0, 1)]
            .iter()
            .map(|&(a, b)| {
                let (dx, dy) = (s[b][0] - s[a][0], s[b][1] - s[a][1]);
                ((dx * (p[1] - s[a][1]) - dy * (p[0] - s[a][0])) / (dx * dx + dy * dy).sqrt()).abs()
            })
            .fold(f64::INFINITY, f64::min);
        Some((l, dist))
    }

    /// Polygon `id`'s (1/w, u, v) at a screen point, where one of its triangles covers it.
    fn at_point(&self, id: u16, p: [f64; 2]) -> (Option<(u16, f64, f64, f64)>, ()) {
        for (i, s, iw, uw, vw) in &self.tris {
            if *i != id {
                continue;
            }
            if let Some((l, _)) = Float::bary(s, p) {
                if l.iter().all(|&c| c >= -1e-3) {
                    let dot = |f: &[f64; 3]| l[0] * f[0] + l[1] * f[1] + l[2] * f[2];
                    let q = dot(iw);
                    return (Some((id, q, dot(uw) / q, dot(vw) / q)), ());
                }
            }
        }
        (None, ())
    }

    /// At pixel (x, y): the front-most triangle's (id, 1/w, u, v), and how far the centre is
    /// from the nearest edge of any triangle covering or almost covering it.
    fn at(&self, x: u32, y: u32) -> (Option<(u16, f64, f64, f64)>, f64) {
        let p = [f64::from(x) + 0.5, f64::from(y) + 0.5];
        let mut best: Option<(u16, f64, f64, f64)> = None;
        let mut near_edge = f64::INFINITY;
        for (id, s, iw, uw, vw) in &self.tris {
            let Some((l, dist)) = Float::bary(s, p) else { continue };
            let inside = l.iter().all(|&c| c >= 0.0);
            if inside || l.iter().all(|&c| c >= -0.5) {
                near_edge = near_edge.min(dist);
            }
            if inside {
                let dot = |f: &[f64; 3]| l[0] * f[0] + l[1] * f[1] + l[2] * f[2];
                let q = dot(iw);
                if best.is_none_or(|b| q > b.1) {
                    best = Some((*id, q, dot(uw) / q, dot(vw) / q));
                }
            }
        }
        (best, near_edge)
    }
}

/// Random polygons in front of the eye: triangles, and planar parallelograms whose
/// texture coordinates are affine over them (so that any triangulation, which clipping may
/// change, gives the same coordinates).
fn random_polys(rng: &mut Rng, n: usize) -> Vec<(u16, Vec<Vertex>)> {
    (0..n)
        .map(|k| {
            let c = [rnd(rng, -2.0, 2.0), rnd(rng, -1.5, 1.5), rnd(rng, -9.0, -1.5)];
            let mut ps: Vec<Vertex> = (0..3)
                .map(|_| {
                    let p =
                        [c[0] + rnd(rng, -1.5, 1.5), c[1] + rnd(rng, -1.5, 1.5), c[2] + rnd(rng, -0.8, 0.8)];
                    vertex(p, [rnd(rng, -4.0, 4.0), rnd(rng, -4.0, 4.0)])
                })
                .collect();
            if rng.chance(40) {
                let (a, b, c) = (ps[0], ps[1], ps[2]);
                let p = [0, 1, 2].map(|i| a.position[i] + c.position[i] - b.position[i]);
                let uv = [0, 1].map(|i| a.uv[i] + c.uv[i] - b.uv[i]);
                ps.push(vertex(p, uv));
            }
            (k as u16 + 1, ps)
        })
        .collect()
}

/// Whether a quad (or triangle) is convex in the image, as setup needs a polygon to be.
fn convex(e: &Eye, vs: &[Vertex]) -> bool {
    let s: Vec<[f64; 2]> = vs.iter().map(|v| e.project(v.position)).collect();
    let n = s.len();
    let signs: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b, c) = (s[i], s[(i + 1) % n], s[(i + 2) % n]);
            (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        })
        .collect();
    signs.iter().all(|&x| x > 1e-6) || signs.iter().all(|&x| x < -1e-6)
}

/// Coverage, depth order and perspective-correct texture coordinates, against the float
/// rasterizer. Tolerances: a pixel centre within 1/8 pixel of an edge may differ (vertices
/// are snapped to 1/16 pixel); u and v agree within 2^-10 texture units plus their gradient
/// times 1/8 pixel; depth order is checked where the two nearest surfaces' 1/w differ by 1%.
#[test]
fn the_reference_rasterizer_agrees_with_a_floating_point_one() {
    let (w, h) = (96, 80);
    let e = eye(w, h);
    let div = Divide::new(&e, 0);
    let mut checked = 0;
    for seed in 0..60 {
        let mut rng = Rng::new(seed);
        let polys: Vec<(u16, Vec<Vertex>)> =
            random_polys(&mut rng, 6).into_iter().filter(|(_, vs)| convex(&e, vs)).collect();
        let t = tris(&e, &polys);
        let mut g = GBuffer::new(w, h);
        raster::rasterize(&t, &mut g, None);
        let float = Float::new(&e, &polys);
        for y in 0..h {
            for x in 0..w {
                let (want, near_edge) = float.at(x, y);
                if near_edge < 0.125 {
                    continue;
                }
                let p = (y * w + x) as usize;
                match want {
                    None => assert_eq!(g.id[p], 0, "seed {seed}: ({x}, {y}) covered where no polygon is"),
                    Some((id, q, u, v)) => {
                        // Where another surface is within 1% of depth, the order is not checked.
                        let second = float
                            .tris
                            .iter()
                            .filter(|t| t.0 != id)
                            .filter_map(|(_, s, iw, ..)| {
                                Float::bary(s, [f64::from(x) + 0.5, f64::from(y) + 0.5])
                                    .filter(|(l, _)| l.iter().all(|&c| c >= 0.0))
                                    .map(|(l, _)| l[0] * iw[0] + l[1] * iw[1] + l[2] * iw[2])
                            })
                            .fold(0.0, f64::max);
                        if second > q * 0.99 {
                            continue;
                        }
                        assert_eq!(g.id[p], id, "seed {seed}: ({x}, {y}) has the wrong front polygon");
                        let got_u = Field::U.at(&g, &div, p) as f64 / 65536.0;
                        let got_v = Field::V.at(&g, &div, p) as f64 / 65536.0;
                        // Snapping moves a vertex by up to 1/32 pixel: the coordinates may
                        // move by their gradient times that (taken as 1/8), plus 2^-10.
                        let grad = |k: usize| {
                            let at = |dx: f64, dy: f64| {
                                let (b, _) =
                                    float.at_point(id, [f64::from(x) + 0.5 + dx, f64::from(y) + 0.5 + dy]);
                                b.map_or(0.0, |b| if k == 0 { b.2 } else { b.3 })
                            };
                            let c = at(0.0, 0.0);
                            ((at(0.01, 0.0) - c) / 0.01).abs() + ((at(0.0, 0.01) - c) / 0.01).abs()
                        };
                        let tol = |k: usize| 1.0 / 1024.0 + grad(k) / 8.0;
                        assert!((got_u - u).abs() <= tol(0), "seed {seed}: ({x}, {y}) u {got_u} against {u}");
                        assert!((got_v - v).abs() <= tol(1), "seed {seed}: ({x}, {y}) v {got_v} against {v}");
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 20_000, "only {checked} pixels compared");
}

/// A closed sheet of triangles (a jittered grid, each quad split along a random diagonal,
/// every edge shared exactly): each pixel centre inside it is covered exactly once.
#[test]
fn shared_edges_are_covered_exactly_once() {
    let (w, h) = (120, 90);
    let e = eye(w, h);
    for seed in 0..40 {
        let mut rng = Rng::new(1000 + seed);
        let n = rng.below(12) as usize + 2;
        // Laid out on the image (the border straight, so that the outline is the grid's
        // rectangle; inner points moved by at most a fifth of a cell, so that no triangle
        // folds over), then each point pushed to a random depth along its ray.
        let grid: Vec<Vec<Vec3>> = (0..=n)
            .map(|j| {
                (0..=n)
                    .map(|i| {
                        let inner = i > 0 && j > 0 && i < n && j < n;
                        let (cw, ch) = (100.0 / n as f64, 70.0 / n as f64);
                        let jit =
                            |rng: &mut Rng, c: f64| if inner { rnd(rng, -0.2 * c, 0.2 * c) } else { 0.0 };
                        let sx = 10.0 + cw * i as f64 + jit(&mut rng, cw);
                        let sy = 10.0 + ch * j as f64 + jit(&mut rng, ch);
                        let depth = rnd(&mut rng, 2.0, 6.0);
                        let ray =
                            [(sx - f64::from(w) / 2.0) / e.focal, -(sy - f64::from(h) / 2.0) / e.focal, -1.0];
                        ray.map(|c| c * depth)
                    })
                    .collect()
            })
            .collect();
        let mut polys = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (a, b, c, d) = (grid[j][i], grid[j][i + 1], grid[j + 1][i + 1], grid[j + 1][i]);
                let (t1, t2) = if rng.chance(50) { ([a, b, c], [a, c, d]) } else { ([a, b, d], [b, c, d]) };
                for t in [t1, t2] {
                    polys.push((1, t.iter().map(|&p| vertex(p, [0.0; 2])).collect::<Vec<_>>()));
                }
            }
        }
        let t = tris(&e, &polys);
        let outline = [e.project(grid[0][0]), e.project(grid[n][n])];
        let (x_lo, x_hi) = (outline[0][0].min(outline[1][0]), outline[0][0].max(outline[1][0]));
        let (y_lo, y_hi) = (outline[0][1].min(outline[1][1]), outline[0][1].max(outline[1][1]));
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
                // The outline's edges are not shared: leave a pixel's margin there.
                if cx < x_lo + 1.0 || cx > x_hi - 1.0 || cy < y_lo + 1.0 || cy > y_hi - 1.0 {
                    continue;
                }
                let hits = t
                    .iter()
                    .filter(|t| {
                        x >= t.bounds[0]
                            && x < t.bounds[2]
                            && y >= t.bounds[1]
                            && y < t.bounds[3]
                            && covers(t, x, y)
                    })
                    .count();
                assert_eq!(hits, 1, "seed {seed}: pixel ({x}, {y}) covered {hits} times");
            }
        }
    }
}

/// Pixels at a sub-pixel vertex shared by a fan: the tie rule gives each to one triangle.
#[test]
fn a_vertex_on_a_pixel_centre_belongs_to_one_triangle_of_its_fan() {
    let (w, h) = (32, 32);
    let e = eye(w, h);
    // The centre of pixel (16, 16) in eye space at depth 2: screen (16.5, 16.5).
    let z = -2.0;
    let at = |sx: f64, sy: f64| [(sx - 16.0) * 2.0 / e.focal, -(sy - 16.0) * 2.0 / e.focal, z];
    let c = at(16.5, 16.5);
    let ring: Vec<Vec3> = (0..7)
        .map(|k| {
            let a = k as f64 / 7.0 * std::f64::consts::TAU;
            at(16.5 + 9.0 * a.cos(), 16.5 + 9.0 * a.sin())
        })
        .collect();
    let polys: Vec<(u16, Vec<Vertex>)> = (0..7)
        .map(|k| {
            (1, vec![vertex(c, [0.0; 2]), vertex(ring[k], [0.0; 2]), vertex(ring[(k + 1) % 7], [0.0; 2])])
        })
        .collect();
    let t = tris(&e, &polys);
    for (x, y) in [(16, 16), (15, 16), (16, 15), (17, 16), (16, 17)] {
        assert_eq!(t.iter().filter(|t| covers(t, x, y)).count(), 1, "pixel ({x}, {y})");
    }
}

/// The paper's texture scale factor, max(|u_x z| + |u_y z|, |v_x z| + |v_y z|) / z with u
/// taken at the polygon's middle, against the MIP-map scale max(|∇u|, |∇v|) from exact
/// derivatives (of the triangle as snapped) at the middle: at least it, and within the
/// paper's factor of 1.42.
#[test]
fn the_texture_scale_factor_is_within_the_papers_factor_of_the_mip_map_scale() {
    let (w, h) = (128, 96);
    let e = eye(w, h);
    let div = Divide::new(&e, 0);
    let mut checked = 0;
    for seed in 0..600 {
        let mut rng = Rng::new(5000 + seed);
        let polys: Vec<(u16, Vec<Vertex>)> =
            random_polys(&mut rng, 1).into_iter().filter(|(_, vs)| vs.len() == 3).collect();
        let t = tris(&e, &polys);
        if t.len() != 1 {
            continue;
        }
        let mut g = GBuffer::new(w, h);
        raster::rasterize(&t, &mut g, None);
        let float = Float::with(&e, &polys, true);
        let s = float.tris[0].1;
        // Clipping would move the polygon's middle: only triangles wholly in the image.
        if !s.iter().all(|p| p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= f64::from(w) && p[1] <= f64::from(h)) {
            continue;
        }
        let mid = [(s[0][0] + s[1][0] + s[2][0]) / 3.0, (s[0][1] + s[1][1] + s[2][1]) / 3.0];
        let (x, y) = (mid[0].floor(), mid[1].floor());
        if x < 1.0 || y < 1.0 || x >= f64::from(w - 1) || y >= f64::from(h - 1) {
            continue;
        }
        let p = (y as u32 * w + x as u32) as usize;
        if g.id[p] == 0 {
            continue;
        }
        // Exact derivatives of perspective-correct u and v at the pixel centre.
        let uv = |px: f64, py: f64| {
            let (tri, ..) = (&float.tris[0],);
            let (l, _) = Float::bary(&tri.1, [px, py]).expect("not degenerate");
            let dot = |f: &[f64; 3]| l[0] * f[0] + l[1] * f[1] + l[2] * f[2];
            let q = dot(&tri.2);
            (dot(&tri.3) / q, dot(&tri.4) / q)
        };
        let mip_at = |cx: f64, cy: f64| {
            let d = 1e-3;
            let (u0, v0) = uv(cx, cy);
            let (ux, vx) = uv(cx + d, cy);
            let (uy, vy) = uv(cx, cy + d);
            let (ux, vx, uy, vy) = ((ux - u0) / d, (vx - v0) / d, (uy - u0) / d, (vy - v0) / d);
            (ux * ux + uy * uy).sqrt().max((vx * vx + vy * vy).sqrt())
        };
        // At the middle itself, where the paper's u_mid is exact: the factor is between 1
        // and the square root of 2 (|a| + |b| against the length of (a, b)).
        let mip = mip_at(mid[0], mid[1]);
        if mip < 0.01 {
            continue;
        }
        let l = Float::bary(&s, mid).expect("not degenerate").0;
        let q_mid = (l[0] * float.tris[0].2[0] + l[1] * float.tris[0].2[1] + l[2] * float.tris[0].2[2]) * 0.1;
        let exact = t[0].scale as f64 / (1u64 << setup::UQ_FRAC) as f64 / q_mid;
        let ratio = exact / mip;
        assert!(
            (0.995..=1.4143 * 1.005).contains(&ratio),
            "seed {seed}: D at the middle {exact} against {mip}: {ratio}"
        );
        // At the middle pixel's centre, from the G-buffer through the z-divide: up to half a
        // pixel from the middle, where u differs from u_mid; within 10% more.
        let got = Field::D.at(&g, &div, p) as f64 / 65536.0;
        let ratio = got / mip_at(x + 0.5, y + 0.5);
        assert!((0.9..=1.42 * 1.1).contains(&ratio), "seed {seed}: D {got} at the middle pixel: {ratio}");
        checked += 1;
    }
    assert!(checked > 100, "only {checked} polygons compared");
}

/// The fast rasterizer gives the reference's G-buffer, bit for bit.
#[test]
fn the_fast_rasterizer_equals_the_reference() {
    let progs = programs();
    for seed in 0..300 {
        let mut rng = Rng::new(seed);
        let scene =
            random_scene(&mut rng, &progs, [61 + (seed % 7) as u32 * 13, 45 + (seed % 5) as u32 * 11]);
        let shot = scene.shot(0);
        let e = scene.eye(&shot);
        let (layers, _) = sc::setup_scene(&scene, &e);
        for (_, t) in &layers {
            let (mut a, mut b) =
                (GBuffer::new(shot.size[0], shot.size[1]), GBuffer::new(shot.size[0], shot.size[1]));
            raster::rasterize(t, &mut a, None);
            raster::rasterize_fast(t, &mut b, None);
            assert!(a == b, "seed {seed}: the fast rasterizer differs");
            // The z-divide a column at a time gives each pixel's `Field::at`, as its word.
            let div = Divide::new(&e, 77);
            let pixels: Vec<u32> = (0..a.id.len() as u32).filter(|&p| a.id[p as usize] != 0).collect();
            let names = [
                "U", "V", "D", "Time", "N_X", "N_Y", "N_Z", "I_Red", "I_Green", "I_Blue", "E_X", "E_Y",
                "E_Z", "Dist",
            ];
            let cols = raster::columns(&a, &div, &pixels, &names);
            // The same from a table of the eye vectors, as a run of frames reads them.
            let mut eyes = raster::Eyes::default();
            eyes.update(&a, &div);
            let fields: Vec<Option<Field>> = names.iter().map(|n| Field::from_name(n)).collect();
            let mut tabled: Vec<Vec<u32>> = names.iter().map(|_| vec![0; pixels.len()]).collect();
            let mut views: Vec<&mut [u32]> = tabled.iter_mut().map(Vec::as_mut_slice).collect();
            raster::gather_with(&a, &div, Some(&eyes), &pixels, &fields, &mut views);
            assert!(tabled == cols, "seed {seed}: the eye table's columns differ");
            for (name, col) in names.iter().zip(&cols) {
                let f = Field::from_name(name).expect("an input");
                for (&p, &v) in pixels.iter().zip(col) {
                    let want = tcir::engine::to_word(f.at(&a, &div, p as usize));
                    assert_eq!(v, want, "seed {seed}: {name} at pixel {p}");
                }
            }
        }
    }
}

/// Frames of random scenes on every engine: the interpreter with the reference
/// rasterizer against each backend with the fast one, G-buffers and bytes; the simulated
/// Pixel-Planes 5 (a third of a second a scene) on one scene in 7, of every size.
/// `SCENE_DIFF_SCENES=N` runs N scenes (default 1,000).
#[test]
fn random_scenes_are_bit_exact_on_every_engine() {
    let count: u64 = std::env::var("SCENE_DIFF_SCENES").ok().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let progs = programs();
    let reference = engines(Kind::Interp, &progs);
    let reference: Vec<&dyn Engine> = reference.iter().map(|e| e.as_ref()).collect();
    let kinds: Vec<Kind> =
        Kind::ALL.iter().copied().filter(|k| matches!(k.name(), "native" | "wgsl" | "pp5")).collect();
    assert!(!kinds.is_empty());
    let built: Vec<(Kind, Vec<Box<dyn Engine>>)> = kinds.iter().map(|&k| (k, engines(k, &progs))).collect();
    let mut covered = 0usize;
    // Each backend renders every scene in the memory the scene before gave back (other
    // sizes, other layers), the reference each in fresh memory.
    let mut buffers: Vec<sc::Buffers> = built.iter().map(|_| sc::Buffers::default()).collect();
    for seed in 0..count {
        let mut rng = Rng::new(seed ^ 0x5ce7e);
        let scene = random_scene(&mut rng, &progs, [24 + (seed % 5) as u32 * 8, 20 + (seed % 3) as u32 * 6]);
        let shot = scene.shot(rng.below(3) as u32);
        let want =
            sc::render(&scene, &reference, &shot, Rasterizer::Reference).expect("the interpreter runs");
        covered += want.gbuffers[0].covered();
        for ((kind, engines), buffers) in built.iter().zip(&mut buffers) {
            if kind.name() == "pp5" && seed % 7 != 1 {
                continue;
            }
            let e: Vec<&dyn Engine> = engines.iter().map(|e| e.as_ref()).collect();
            // Small batches on the CPU, so that the batches' seams are crossed.
            let batch = (kind.name() == "native").then_some(7 + seed as usize % 50);
            let options = sc::Options { rasterizer: Rasterizer::Fast, batch };
            let got = sc::render_in(&scene, &e, &shot, &options, buffers)
                .unwrap_or_else(|err| panic!("seed {seed}: {err}"));
            assert!(got.gbuffers == want.gbuffers, "seed {seed}: {} G-buffer differs", kind.name());
            assert!(got.rgb == want.rgb, "seed {seed}: {} frame differs", kind.name());
            buffers.recycle(got);
        }
    }
    assert!(covered as u64 > count * 50, "the scenes cover too little: {covered} pixels");
}

#[test]
fn polygons_behind_the_eye_or_not_finite_draw_nothing_and_are_counted() {
    let e = eye(32, 32);
    let mut stats = SetupStats::default();
    let mut out = Vec::new();
    let behind = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 2.0]].map(|p| vertex(p, [0.0; 2]));
    setup::polygon(&e, 1, true, &behind, &mut stats, &mut out);
    let nan = [[0.0, 0.0, -1.0], [f64::NAN, 0.0, -1.0], [0.0, 1.0, -2.0]].map(|p| vertex(p, [0.0; 2]));
    setup::polygon(&e, 1, true, &nan, &mut stats, &mut out);
    let huge = [[-1e9, -1e9, -1.0], [1e9, -1e9, -1.0], [0.0, 1e9, -1.0]].map(|p| vertex(p, [0.0; 2]));
    setup::polygon(&e, 1, true, &huge, &mut stats, &mut out);
    assert_eq!((stats.polygons, stats.clipped, stats.non_finite), (3, 1, 1));
    // The huge triangle covers the whole image, clipped to the guard band.
    let mut g = GBuffer::new(32, 32);
    raster::rasterize(&out, &mut g, None);
    assert_eq!(g.covered(), 32 * 32);
    // Near the limits of f64 clipping loses its precision, but setup still ends in
    // triangles inside the guard band.
    let vast =
        [[-1e300, -1e300, -1.0], [1e300, -1e300, -1.0], [0.0, 1e300, -1.0]].map(|p| vertex(p, [0.0; 2]));
    out.clear();
    setup::polygon(&e, 1, true, &vast, &mut stats, &mut out);
    for t in &out {
        assert!(t.bounds[0] >= 0 && t.bounds[2] <= 32 && t.bounds[1] >= 0 && t.bounds[3] <= 32);
    }
    let _ = mesh::normalize([0.0; 3]);
    let _ = SUBPIXEL;
}

/// The stdlib's scene files.
fn stdlib_scenes() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(tcasm_tests::root().join("stdlib/scenes"))
        .expect("stdlib/scenes")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn load(path: &std::path::Path) -> sc::Scene {
    let loaded = sc::load(path, &[]);
    match loaded.scene {
        Some(s) => s,
        None => panic!("{}: {}", path.display(), tcasm::diag::render(&loaded.files, &loaded.diagnostics)),
    }
}

/// Every stdlib scene, a still and two later frames of its animation, at an eighth of its
/// size: the same G-buffers and bytes on every engine as on the interpreter.
#[test]
fn stdlib_scenes_are_bit_exact_on_every_engine() {
    let scenes = stdlib_scenes();
    assert!(scenes.len() >= 5, "the room, fireplace, environment map, water and terrain");
    for path in scenes {
        let scene = load(&path);
        let size = scene.camera.size.map(|c| (c / 8).max(8));
        let reference = engines(Kind::Interp, &scene.programs);
        let reference: Vec<&dyn Engine> = reference.iter().map(|e| e.as_ref()).collect();
        let kinds: Vec<Kind> =
            Kind::ALL.iter().copied().filter(|k| matches!(k.name(), "native" | "wgsl" | "pp5")).collect();
        assert!(kinds.len() >= 2);
        let built: Vec<Vec<Box<dyn Engine>>> = kinds.iter().map(|k| engines(*k, &scene.programs)).collect();
        for k in [0, 5, 17] {
            let shot = sc::Shot { size, ..scene.shot(k) };
            let want =
                sc::render(&scene, &reference, &shot, Rasterizer::Reference).expect("the interpreter runs");
            assert!(want.gbuffers[0].covered() > 0, "{}: nothing in view", path.display());
            for (kind, built) in kinds.iter().zip(&built) {
                let e: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
                let got =
                    sc::render_with(&scene, &e, &shot, &tcasm::driver::scene::options(*kind)).expect("runs");
                assert!(
                    got.gbuffers == want.gbuffers,
                    "{} frame {k}: {} G-buffer differs",
                    path.display(),
                    kind.name()
                );
                assert!(got.rgb == want.rgb, "{} frame {k}: {} frame differs", path.display(), kind.name());
            }
        }
    }
}

/// Each stdlib scene's G-buffer at 160 pixels across: the pixels of each material and the
/// depth range, for review when setup or a scene changes.
#[test]
fn stdlib_scene_gbuffer_statistics() {
    for path in stdlib_scenes() {
        let scene = load(&path);
        let [w, h] = scene.camera.size;
        let size = [160, 160 * h / w];
        let progs = engines(Kind::Interp, &scene.programs);
        let e: Vec<&dyn Engine> = progs.iter().map(|e| e.as_ref()).collect();
        // Texture passes are not needed for the G-buffer: render with the reference rasterizer
        // and keep only the G-buffers.
        let frame =
            sc::render(&scene, &e, &sc::Shot { size, ..scene.shot(0) }, Rasterizer::Reference).expect("runs");
        let mut text = format!(
            "{} at {}x{}: {} polygons, {} triangles drawn\n",
            path.file_name().unwrap().to_string_lossy(),
            size[0],
            size[1],
            frame.stats.polygons,
            frame.stats.triangles
        );
        for (layer, g) in frame.gbuffers.iter().enumerate() {
            text.push_str(&format!("layer {layer}: {} of {} pixels covered\n", g.covered(), g.id.len()));
            for (m, mat) in scene.materials.iter().enumerate() {
                let n = g.id.iter().filter(|&&i| i as usize == m + 1).count();
                if n > 0 {
                    let qs: Vec<i64> =
                        (0..g.id.len()).filter(|&p| g.id[p] as usize == m + 1).map(|p| g.q[p]).collect();
                    let (lo, hi) = (qs.iter().min().unwrap(), qs.iter().max().unwrap());
                    // w = near / q: the nearest and farthest eye distances along the view axis.
                    let w = |q: i64| scene.camera.near * f64::from(1u32 << setup::Q_FRAC) / q as f64;
                    text.push_str(&format!(
                        "  {:<12} {n:>6} pixels, depth {:.2} to {:.2}\n",
                        mat.name,
                        w(*hi),
                        w(*lo)
                    ));
                }
            }
        }
        insta::assert_snapshot!(path.file_stem().unwrap().to_string_lossy().into_owned(), text);
    }
}

/// A unit sphere at the origin seen from `position` with a `size` frame, under `lights`,
/// its material program 1 of `progs` (program 0 the lighting) with `params`, lit or not.
fn sphere_scene(
    progs: &[sc::SceneProgram],
    params: Vec<i64>,
    lit: bool,
    colour: Vec3,
    lights: Vec<sc::Light>,
    (position, size, segments): (Vec3, [u32; 2], [u32; 2]),
) -> sc::Scene {
    sc::Scene {
        camera: sc::Camera {
            position,
            target: [0.0; 3],
            fov: 40.0,
            size,
            near: 0.1,
            time: 0.0,
            fps: 12,
            path: vec![],
        },
        background: [0.0; 3],
        lights,
        lighting: 0,
        programs: progs.to_vec(),
        materials: vec![sc::Material {
            name: "sphere".into(),
            program: 1,
            params,
            layer: 0,
            two_sided: false,
            lit,
            colour,
            mapping: sc::Mapping::Mesh,
            uv_scale: [1.0; 2],
            uv_offset: [0.0; 2],
        }],
        objects: vec![sc::Object {
            mesh: 0,
            position: [0.0; 3],
            rotate: [0.0; 3],
            scale: [1.0; 3],
            material: 0,
            two_sided: false,
            shade: [1.0; 2],
            y_range: [-1.0, 1.0],
        }],
        meshes: vec![mesh::sphere(1.0, segments)],
    }
}

/// A sphere under ambient, directional and point light, its texture a plain grey with a
/// white highlight: every pixel's colour against Phong in floating point (the same model:
/// Blinn's half vector, Schlick's power, the normal interpolated and normalized), within
/// 3/255.
#[test]
fn lighting_agrees_with_phong_in_floating_point() {
    let texture = "set D_Red; 0.6\nset D_Green; 0.5\nset D_Blue; 0.4\nset S_Red; 1\nset S_Green; 1\nset S_Blue; 1\nset Sharpness; 20\n";
    let c = tcasm::compile_str("grey.tc", texture, &[]);
    let mut progs = programs();
    progs.truncate(1);
    progs.push(sc::SceneProgram {
        path: "grey.tc".into(),
        program: c.program.expect("compiles"),
        pass: tcasm::registers::Pass::Texture,
    });
    let (ambient, sun, sun_dir, lamp, lamp_pos) =
        ([0.2, 0.2, 0.25], [0.6, 0.6, 0.5], [-0.4, -0.6, -0.7], [0.5, 0.4, 0.3], [1.5, 1.0, 1.0]);
    let lights = vec![
        sc::Light::Ambient(ambient),
        sc::Light::Directional { colour: sun, direction: sun_dir },
        sc::Light::Point { colour: lamp, position: lamp_pos },
    ];
    let params = progs[1].program.default_params();
    let scene =
        sphere_scene(&progs, params, true, [1.0, 0.9, 0.8], lights, ([0.3, 0.4, 4.0], [96, 80], [48, 24]));
    let built = engines(Kind::Interp, &scene.programs);
    let e: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
    let shot = scene.shot(0);
    let frame = sc::render(&scene, &e, &shot, Rasterizer::Reference).expect("runs");
    let eye = scene.eye(&shot);
    let g = &frame.gbuffers[0];
    let div = Divide::new(&eye, 0);
    let norm = |v: Vec3| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|c| c / l)
    };
    let dot = |a: Vec3, b: Vec3| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (sun_to, lamp_at) = (norm(eye.direction(sun_dir.map(|c| -c))), eye.point(lamp_pos));
    let mut worst = 0i32;
    let mut count = 0;
    for p in 0..g.id.len() {
        if g.id[p] == 0 {
            continue;
        }
        let f = |field: Field| field.at(g, &div, p) as f64 / 65536.0;
        let n = norm([f(Field::Normal(0)), f(Field::Normal(1)), f(Field::Normal(2))]);
        let (x, y) = ((p % 96) as f64 + 0.5, (p / 96) as f64 + 0.5);
        let e_dir = norm([48.0 - x, y - 40.0, eye.focal]);
        let n = if dot(n, e_dir) < 0.0 { n.map(|c| -c) } else { n };
        let dist = f(Field::Dist);
        let surface = e_dir.map(|c| -c * dist);
        let mut light = ambient;
        let mut spec = [0.0; 3];
        for (to, colour) in [(sun_to, sun), (norm([0, 1, 2].map(|k| lamp_at[k] - surface[k])), lamp)] {
            let ndl = dot(n, to).max(0.0);
            let h = norm([0, 1, 2].map(|k| to[k] + e_dir[k]));
            let nh = dot(n, h).clamp(0.0, 1.0);
            let s = if ndl > 0.0 { nh / (20.0 - 20.0 * nh + nh) } else { 0.0 };
            for k in 0..3 {
                light[k] += colour[k] * ndl;
                spec[k] += colour[k] * s;
            }
        }
        let (d, i) = ([0.6, 0.5, 0.4], [f(Field::Colour(0)), f(Field::Colour(1)), f(Field::Colour(2))]);
        for k in 0..3 {
            let want = ((d[k] * i[k] * light[k] + spec[k]).clamp(0.0, 1.0) * 255.0).round() as i32;
            worst = worst.max((i32::from(frame.rgb[p * 3 + k]) - want).abs());
        }
        count += 1;
    }
    assert!(count > 1500, "the sphere covers {count} pixels");
    assert!(worst <= 3, "the lighting differs from floating point by {worst}/255");
}

/// The environment-mapped texture on a sphere, seen from two places: wherever the camera
/// is, each pixel shows the square of the world-fixed checkerboard room that its reflected
/// eye vector (in world space, from floating point) points at.
#[test]
fn the_environment_map_stays_fixed_to_the_world_as_the_camera_moves() {
    let mut progs = programs();
    progs.truncate(1);
    progs.push(sc::SceneProgram {
        path: "envmap.tc".into(),
        program: tcasm_tests::compile_stdlib("envmap.tc"),
        pass: tcasm::registers::Pass::Texture,
    });
    // A smooth mirror: no hammering.
    let mut params = progs[1].program.default_params();
    params[tcir::EntityRef::index(progs[1].program.param_id("ripple").expect("a parameter"))] = 0;
    let mut scene =
        sphere_scene(&progs, params, false, [1.0; 3], vec![], ([0.0, 0.5, 4.0], [96, 96], [64, 32]));
    let built = engines(Kind::Native, &scene.programs);
    let e: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
    for position in [[0.0, 0.5, 4.0], [3.0, 1.5, -2.0]] {
        scene.camera.position = position;
        let shot = scene.shot(0);
        let frame = sc::render(&scene, &e, &shot, Rasterizer::Fast).expect("runs");
        let eye = scene.eye(&shot);
        let g = &frame.gbuffers[0];
        let div = Divide::new(&eye, 0);
        let (mut agree, mut total) = (0, 0);
        for p in 0..g.id.len() {
            if g.id[p] == 0 {
                continue;
            }
            let f = |field: Field| field.at(g, &div, p) as f64 / 65536.0;
            let n = [f(Field::Normal(0)), f(Field::Normal(1)), f(Field::Normal(2))];
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = n.map(|c| c / l);
            let (x, y) = ((p % 96) as f64 + 0.5, (p / 96) as f64 + 0.5);
            let ed = [48.0 - x, y - 48.0, eye.focal];
            let el = (ed[0] * ed[0] + ed[1] * ed[1] + ed[2] * ed[2]).sqrt();
            let ed = ed.map(|c| c / el);
            let k = 2.0 * (n[0] * ed[0] + n[1] * ed[1] + n[2] * ed[2]);
            let r = [0, 1, 2].map(|i| k * n[i] - ed[i]);
            // Eye space to world: the eye's axes are the world's right, up and back.
            let world =
                [0, 1, 2].map(|i| eye.axes[0][i] * r[0] + eye.axes[1][i] * r[1] + eye.axes[2][i] * r[2]);
            let m = world.iter().fold(0.0f64, |a, c| a.max(c.abs()));
            let hit = world.map(|c| c / m);
            // Away from the squares' edges and the room's corners.
            let near_edge = hit.iter().any(|c| {
                let t = (c * 2.0 + 0.25).rem_euclid(1.0);
                t.min((t - 0.5).abs()).min(1.0 - t) < 0.06
            });
            let mut sorted = world.map(f64::abs);
            sorted.sort_by(f64::total_cmp);
            if near_edge || sorted[2] - sorted[1] < 0.05 {
                continue;
            }
            let square = |c: f64| if (c * 2.0 + 0.25).rem_euclid(1.0) < 0.5 { 1 } else { 0 };
            let light = (square(hit[0]) + square(hit[1]) + square(hit[2])) % 2 == 1;
            let bright = frame.rgb[p * 3 + 1] > 60;
            agree += usize::from(light == bright);
            total += 1;
        }
        assert!(total > 1000, "only {total} pixels checked");
        assert!(
            agree as f64 >= total as f64 * 0.99,
            "from {position:?}: {agree} of {total} pixels show the world's square"
        );
    }
}

/// Two transparent layers over a white background, red then blue, each half opaque: the
/// frame is blue over (red over white), exactly; swapping the layers swaps the order; and a
/// layer behind an opaque polygon is not drawn.
#[test]
fn transparent_layers_blend_in_layer_order() {
    let colour = |name: &str, rgb: [f64; 3]| {
        let text = format!(
            "set D_Red; {}\nset D_Green; {}\nset D_Blue; {}\nset Opacity; 0.5\n",
            rgb[0], rgb[1], rgb[2]
        );
        sc::SceneProgram {
            path: name.into(),
            program: tcasm::compile_str(name, &text, &[]).program.expect("compiles"),
            pass: tcasm::registers::Pass::Texture,
        }
    };
    let mut progs = programs();
    progs.truncate(1);
    progs.extend([
        colour("red.tc", [1.0, 0.0, 0.0]),
        colour("blue.tc", [0.0, 0.0, 1.0]),
        colour("black.tc", [0.0; 3]),
    ]);
    let material = |program: usize, layer: u8| sc::Material {
        name: format!("m{program}"),
        program,
        params: progs[program].program.default_params(),
        layer,
        two_sided: true,
        lit: false,
        colour: [1.0; 3],
        mapping: sc::Mapping::Mesh,
        uv_scale: [1.0; 2],
        uv_offset: [0.0; 2],
    };
    let object = |material: usize, x: f64, z: f64| sc::Object {
        mesh: 0,
        position: [x, 0.0, z],
        rotate: [0.0; 3],
        scale: [1.0; 3],
        material,
        two_sided: true,
        shade: [1.0; 2],
        y_range: [0.0; 2],
    };
    let scene = |red_layer: u8, blue_layer: u8| sc::Scene {
        camera: sc::Camera {
            position: [0.0, 0.0, 5.0],
            target: [0.0; 3],
            fov: 40.0,
            size: [64, 32],
            near: 0.1,
            time: 0.0,
            fps: 12,
            path: vec![],
        },
        background: [1.0; 3],
        lights: vec![],
        lighting: 0,
        programs: progs.clone(),
        materials: vec![material(1, red_layer), material(2, blue_layer), material(3, 0)],
        // Red on the left, blue on the right, overlapping in the middle, the blue one behind;
        // an opaque black square in front of the red one's left end.
        objects: vec![object(0, -0.4, 0.5), object(1, 0.4, 0.0), object(2, -1.3, 1.0)],
        meshes: vec![mesh::quad(1.2, 1.0, [1, 1])],
    };
    let built = engines(Kind::Interp, &progs);
    let e: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
    let pixel = |s: &sc::Scene, x: usize| {
        let f = sc::render(s, &e, &s.shot(0), Rasterizer::Reference).expect("runs");
        let p = (16 * 64 + x) * 3;
        [f.rgb[p], f.rgb[p + 1], f.rgb[p + 2]]
    };
    // The middle: red (layer 1) then blue (layer 2) over white, exact integer blends.
    assert_eq!(pixel(&scene(1, 2), 32), [128, 64, 191]);
    // The other order: blue first, then red.
    assert_eq!(pixel(&scene(2, 1), 32), [191, 64, 128]);
    // Red alone over white, and behind the opaque black square nothing of it.
    assert_eq!(pixel(&scene(1, 2), 26), [255, 128, 128]);
    assert_eq!(pixel(&scene(1, 2), 23), [0, 0, 0]);
    assert_eq!(pixel(&scene(1, 2), 2), [255, 255, 255]);
}
