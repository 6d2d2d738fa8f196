//! Meshes: convex polygons in object space, from an OBJ file or built in.
//!
//! Every built-in shape is wound counter-clockwise seen from outside (its front), with
//! normals pointing out, and texture coordinates in scene units along the surface (so a
//! material's `uv-scale` is texture units per scene unit and textures keep their size
//! across objects) except where noted.

use std::f64::consts::TAU;

pub type Vec3 = [f64; 3];

/// Convex polygons sharing a vertex list. Polygon `k` is `indices[starts[k]..starts[k+1]]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<[f64; 2]>,
    pub indices: Vec<u32>,
    pub starts: Vec<u32>,
}

impl Mesh {
    /// Polygons in the mesh.
    pub fn polygons(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// The vertex indices of polygon `k`.
    pub fn polygon(&self, k: usize) -> &[u32] {
        &self.indices[self.starts[k] as usize..self.starts[k + 1] as usize]
    }

    fn vertex(&mut self, p: Vec3, n: Vec3, uv: [f64; 2]) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        (self.positions.len() - 1) as u32
    }

    fn face(&mut self, vs: &[u32]) {
        if self.starts.is_empty() {
            self.starts.push(0);
        }
        self.indices.extend_from_slice(vs);
        self.starts.push(self.indices.len() as u32);
    }

    /// Appends `other`'s polygons.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        for k in 0..other.polygons() {
            let vs: Vec<u32> = other.polygon(k).iter().map(|i| i + base).collect();
            self.face(&vs);
        }
    }

    /// A grid of `n`×`m` quads over parameters (s, t) in [0, 1]², each vertex made by `at`
    /// (position, normal, uv); quads are wound so that a grid whose s runs along x and t
    /// along y faces +z.
    fn grid(&mut self, n: u32, m: u32, at: impl Fn(f64, f64) -> (Vec3, Vec3, [f64; 2])) {
        let base = self.positions.len() as u32;
        for j in 0..=m {
            for i in 0..=n {
                let (p, nrm, uv) = at(f64::from(i) / f64::from(n), f64::from(j) / f64::from(m));
                self.vertex(p, nrm, uv);
            }
        }
        let row = n + 1;
        for j in 0..m {
            for i in 0..n {
                let a = base + j * row + i;
                self.face(&[a, a + 1, a + row + 1, a + row]);
            }
        }
    }
}

/// A `w`×`h` rectangle in the xy plane centred on the origin, facing +z, cut into
/// `seg[0]`×`seg[1]` quads (radiosity's elements); uv from its lower left corner.
pub fn quad(w: f64, h: f64, seg: [u32; 2]) -> Mesh {
    let mut m = Mesh::default();
    m.grid(seg[0].max(1), seg[1].max(1), |s, t| {
        ([(s - 0.5) * w, (t - 0.5) * h, 0.0], [0.0, 0.0, 1.0], [s * w, t * h])
    });
    m
}

/// A box of size `[w, h, d]` centred on the origin: six faces, each cut into `seg`×`seg`
/// quads, flat normals; each face's uv are its two in-plane coordinates from its lower
/// corner.
pub fn cuboid([w, h, d]: Vec3, seg: u32) -> Mesh {
    let mut m = Mesh::default();
    // Each face: its normal, and the axes its s and t run along (s × t = normal).
    let faces: [(Vec3, Vec3, Vec3); 6] = [
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ];
    let half = [w / 2.0, h / 2.0, d / 2.0];
    let ext = |a: Vec3| a[0].abs() * w + a[1].abs() * h + a[2].abs() * d;
    for (n, s_axis, t_axis) in faces {
        let (sw, tw) = (ext(s_axis), ext(t_axis));
        m.grid(seg.max(1), seg.max(1), |s, t| {
            let mut p = [0.0; 3];
            for k in 0..3 {
                p[k] = n[k] * half[k] + s_axis[k] * (s - 0.5) * sw + t_axis[k] * (t - 0.5) * tw;
            }
            (p, n, [s * sw, t * tw])
        });
    }
    m
}

/// A sphere of radius `r`: `seg[0]` segments around, `seg[1]` from pole to pole; uv in
/// scene units along the equator and a meridian.
pub fn sphere(r: f64, seg: [u32; 2]) -> Mesh {
    let mut m = Mesh::default();
    m.grid(seg[0], seg[1], |s, t| {
        let (lon, lat) = (s * TAU, (t - 0.5) * std::f64::consts::PI);
        let n = [lat.cos() * lon.sin(), lat.sin(), lat.cos() * lon.cos()];
        ([n[0] * r, n[1] * r, n[2] * r], n, [s * TAU * r, t * std::f64::consts::PI * r])
    });
    m
}

/// A closed cylinder of radius `r` and height `h` along y, centred on the origin, with
/// `seg` segments around; uv along the circumference and the height.
pub fn cylinder(r: f64, h: f64, seg: u32) -> Mesh {
    let mut m = Mesh::default();
    m.grid(seg, 1, |s, t| {
        let a = s * TAU;
        let n = [a.sin(), 0.0, a.cos()];
        ([n[0] * r, (t - 0.5) * h, n[2] * r], n, [s * TAU * r, t * h])
    });
    for (y, ny) in [(h / 2.0, 1.0), (-h / 2.0, -1.0)] {
        let ring: Vec<u32> = (0..seg)
            .map(|i| {
                // Counter-clockwise seen from outside: the top cap runs one way, the bottom
                // the other.
                let k = if ny > 0.0 { i } else { seg - 1 - i };
                let a = f64::from(k) / f64::from(seg) * TAU;
                let (x, z) = (a.sin() * r, a.cos() * r);
                m.vertex([x, y, z], [0.0, ny, 0.0], [x + r, z + r])
            })
            .collect();
        m.face(&ring);
    }
    m
}

/// A terrain grid of `size[0]`×`size[1]` on the xz plane, `seg` quads a side, rolling
/// hills of amplitude `height` (a fixed sum of sines, so every run makes the same
/// ground); normals from the height's derivatives; uv are x and z from the corner.
pub fn terrain(size: [f64; 2], seg: [u32; 2], height: f64) -> Mesh {
    let h = |x: f64, z: f64| {
        height
            * (0.5 * (x * 0.21 + 0.3).sin() * (z * 0.17).cos()
                + 0.3 * (x * 0.05 - z * 0.07 + 1.0).sin()
                + 0.2 * (x * 0.43 + z * 0.31).sin())
    };
    let mut m = Mesh::default();
    m.grid(seg[0], seg[1], |s, t| {
        let (x, z) = ((s - 0.5) * size[0], (0.5 - t) * size[1]);
        let e = 1e-3;
        let (dx, dz) = ((h(x + e, z) - h(x - e, z)) / (2.0 * e), (h(x, z + e) - h(x, z - e)) / (2.0 * e));
        let n = normalize([-dx, 1.0, -dz]);
        ([x, h(x, z), z], n, [s * size[0], t * size[1]])
    });
    m
}

/// A teapot: a surface of revolution with the Utah teapot's body and lid profile, a spout
/// and a handle (tubes swept along curves), `seg` segments around. Height about 1.6 at
/// scale 1, standing on the origin.
pub fn teapot(seg: u32) -> Mesh {
    // The profile (radius, height) from the foot up through the lid to the knob.
    const PROFILE: &[[f64; 2]] = &[
        [0.0, 0.0],
        [1.00, 0.0],
        [1.25, 0.12],
        [1.42, 0.45],
        [1.47, 0.80],
        [1.40, 1.12],
        [1.27, 1.35],
        [1.12, 1.47],
        [1.05, 1.50],
        [0.90, 1.55],
        [0.55, 1.62],
        [0.20, 1.72],
        [0.12, 1.82],
        [0.22, 1.92],
        [0.18, 2.00],
        [0.0, 2.02],
    ];
    let scale = 0.8;
    let mut m = Mesh::default();
    let rows = PROFILE.len() - 1;
    let arc: Vec<f64> = PROFILE
        .windows(2)
        .scan(0.0, |acc, w| {
            *acc += ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            Some(*acc)
        })
        .collect();
    m.grid(seg, rows as u32, |s, t| {
        let k = ((t * rows as f64).round() as usize).min(rows);
        let [r, y] = PROFILE[k];
        let (prev, next) = (PROFILE[k.saturating_sub(1)], PROFILE[(k + 1).min(rows)]);
        let (dr, dy) = (next[0] - prev[0], next[1] - prev[1]);
        let a = s * TAU;
        let n = normalize([dy * a.sin(), -dr, dy * a.cos()]);
        let along = if k == 0 { 0.0 } else { arc[k - 1] };
        ([r * a.sin() * scale, y * scale, r * a.cos() * scale], n, [s * TAU * scale, along * scale])
    });
    // Spout and handle: tubes along quadratic curves in the xy plane.
    let tube = |m: &mut Mesh, c: [[f64; 2]; 3], r0: f64, r1: f64| {
        m.grid(seg / 2, 8, |s, t| {
            let p = |t: f64| {
                let u = 1.0 - t;
                [0, 1].map(|i| u * u * c[0][i] + 2.0 * u * t * c[1][i] + t * t * c[2][i])
            };
            let (a, b) = (p((t - 0.01).max(0.0)), p((t + 0.01).min(1.0)));
            let tan = normalize([b[0] - a[0], b[1] - a[1], 0.0]);
            let side = [-tan[1], tan[0], 0.0];
            let r = r0 + (r1 - r0) * t;
            let ang = s * TAU;
            let n = [side[0] * ang.cos(), side[1] * ang.cos(), ang.sin()];
            let c = p(t);
            ([(c[0] + n[0] * r) * scale, (c[1] + n[1] * r) * scale, n[2] * r * scale], n, [s * TAU * r, t])
        });
    };
    tube(&mut m, [[1.2, 0.5], [2.2, 0.6], [2.4, 1.4]], 0.28, 0.10);
    tube(&mut m, [[-1.35, 1.25], [-2.3, 1.3], [-1.40, 0.35]], 0.09, 0.09);
    m
}

pub fn normalize(v: Vec3) -> Vec3 {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// Reads an OBJ file's polygons (every model in it, faces triangulated by `tobj`).
/// Vertices without normals take their face's; without texture coordinates, zero.
pub fn obj(path: &std::path::Path) -> Result<Mesh, String> {
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) = tobj::load_obj(path, &options).map_err(|e| e.to_string())?;
    let mut m = Mesh::default();
    for model in models {
        let mesh = &model.mesh;
        let count = mesh.positions.len() / 3;
        let at = |v: &[f32], i: usize, n: usize| -> Vec<f64> {
            (0..n).map(|k| v.get(i * n + k).copied().unwrap_or(0.0) as f64).collect()
        };
        let base = m.positions.len() as u32;
        for i in 0..count {
            let p = at(&mesh.positions, i, 3);
            let n = if mesh.normals.len() == mesh.positions.len() {
                at(&mesh.normals, i, 3)
            } else {
                vec![0.0; 3]
            };
            let uv = if mesh.texcoords.len() / 2 == count { at(&mesh.texcoords, i, 2) } else { vec![0.0; 2] };
            m.vertex([p[0], p[1], p[2]], [n[0], n[1], n[2]], [uv[0], uv[1]]);
        }
        let has_normals = mesh.normals.len() == mesh.positions.len();
        for tri in mesh.indices.chunks_exact(3) {
            if tri.iter().any(|&i| i as usize >= count) {
                return Err("a face names a vertex the file does not have".into());
            }
            let vs = [base + tri[0], base + tri[1], base + tri[2]];
            if !has_normals {
                // A face normal, on copies of the vertices so that neighbours keep theirs.
                let [a, b, c] = vs.map(|i| m.positions[i as usize]);
                let n = normalize(cross(sub(b, a), sub(c, a)));
                let copies = vs.map(|i| {
                    let (p, uv) = (m.positions[i as usize], m.uvs[i as usize]);
                    m.vertex(p, n, uv)
                });
                m.face(&copies);
            } else {
                m.face(&vs);
            }
        }
    }
    Ok(m)
}

pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An OBJ file's faces, triangulated, with face normals where it gives none.
    #[test]
    fn an_obj_file_reads_into_triangles() {
        let path = std::env::temp_dir().join(format!("tcasm-mesh-{}.obj", std::process::id()));
        std::fs::write(
            &path,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
        )
        .unwrap();
        let m = obj(&path).expect("reads");
        assert_eq!(m.polygons(), 2, "the quad in two triangles");
        for k in 0..2 {
            for &i in m.polygon(k) {
                assert_eq!(m.normals[i as usize], [0.0, 0.0, 1.0]);
            }
        }
        assert!(m.uvs.contains(&[1.0, 1.0]));
        assert!(obj(&path.with_extension("missing")).is_err());
        let _ = std::fs::remove_file(&path);
    }

    /// Every polygon of a closed shape faces out: its winding's normal agrees with the
    /// direction from the centre.
    #[test]
    fn built_in_shapes_are_wound_outwards() {
        for (name, m) in [
            ("box", cuboid([1.0, 2.0, 3.0], 2)),
            ("sphere", sphere(1.0, [12, 8])),
            ("cylinder", cylinder(1.0, 2.0, 10)),
            ("quad", quad(2.0, 1.0, [3, 2])),
        ] {
            for k in 0..m.polygons() {
                let vs = m.polygon(k);
                let p: Vec<Vec3> = vs.iter().map(|&i| m.positions[i as usize]).collect();
                let mut n = [0.0; 3];
                for i in 0..p.len() {
                    let c = cross(p[i], p[(i + 1) % p.len()]);
                    n = [n[0] + c[0], n[1] + c[1], n[2] + c[2]];
                }
                if dot(n, n) < 1e-12 {
                    continue; // a pole's degenerate quad
                }
                let centre = p.iter().fold([0.0; 3], |a, q| [a[0] + q[0], a[1] + q[1], a[2] + q[2]]);
                let outward = if name == "quad" { [0.0, 0.0, 1.0] } else { centre };
                assert!(dot(n, outward) > 0.0, "{name} polygon {k} faces in");
            }
        }
    }
}
