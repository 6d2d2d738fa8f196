//! Scenes for the tests: random ones (polygons overlapping, sharing edges, partly off the
//! image, degenerate, behind the eye, with coordinates that are not finite), built in
//! memory, and engines for every program of a scene.

use tcasm::driver::engines::{self, Kind};
use tcasm::registers::Pass;
use tcasm::scene::mesh::{Mesh, Vec3};
use tcasm::scene::{Camera, Light, Mapping, Material, Object, Scene, SceneProgram};
use tcir::engine::Engine;
use tcir::random::Rng;

/// The programs random scenes use: the lighting pass (stdlib Phong), an opaque texture,
/// a transparent one (fire, which writes Opacity), and one with bump mapping (water).
pub fn programs() -> Vec<SceneProgram> {
    let c = tcasm::compile_str("phong.tc", tcasm::scene::PHONG, &[]);
    let Some(phong) = c.program.clone() else { panic!("phong.tc:\n{}", c.rendered()) };
    let mut out = vec![SceneProgram { path: "phong.tc".into(), program: phong, pass: Pass::Lighting }];
    for name in ["checker.tc", "fire.tc", "water.tc", "brick.tc"] {
        out.push(SceneProgram {
            path: name.into(),
            program: crate::compile_stdlib(name),
            pass: Pass::Texture,
        });
    }
    out
}

/// One engine of `kind` per program.
pub fn engines(kind: Kind, programs: &[SceneProgram]) -> Vec<Box<dyn Engine>> {
    programs
        .iter()
        .map(|p| engines::build(kind, &p.program).unwrap_or_else(|e| panic!("{}: {e}", kind.name())))
        .collect()
}

fn f(rng: &mut Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * (rng.below(1 << 24) as f64 / (1u64 << 24) as f64)
}

fn v3(rng: &mut Rng, lo: f64, hi: f64) -> Vec3 {
    [f(rng, lo, hi), f(rng, lo, hi), f(rng, lo, hi)]
}

/// A random scene of `size` pixels over `programs` (as [`programs`] gives them): a camera
/// near the origin looking down -z, lights of every kind, and a mesh of random
/// polygons — loose triangles and quads, strips of quads sharing edges, polygons behind
/// the eye or far off the image, degenerate ones, and now and then one with a coordinate
/// that is not a finite number.
pub fn random_scene(rng: &mut Rng, programs: &[SceneProgram], size: [u32; 2]) -> Scene {
    let mut mesh = Mesh::default();
    let add = |mesh: &mut Mesh, ps: &[Vec3], rng: &mut Rng| {
        let base = mesh.positions.len() as u32;
        for p in ps {
            mesh.positions.push(*p);
            mesh.normals.push(v3(rng, -1.0, 1.0));
            mesh.uvs.push([f(rng, -3.0, 3.0), f(rng, -3.0, 3.0)]);
        }
        if mesh.starts.is_empty() {
            mesh.starts.push(0);
        }
        mesh.indices.extend((0..ps.len() as u32).map(|i| base + i));
        mesh.starts.push(mesh.indices.len() as u32);
    };
    let in_front = |rng: &mut Rng| [f(rng, -3.0, 3.0), f(rng, -2.5, 2.5), f(rng, -8.0, -1.0)];
    for _ in 0..rng.below(12) + 1 {
        match rng.below(8) {
            // A loose triangle or quad in front of the eye.
            0..=2 => {
                let n = if rng.chance(50) { 3 } else { 4 };
                let c = in_front(rng);
                let ps: Vec<Vec3> = (0..n).map(|_| [0, 1, 2].map(|k| c[k] + f(rng, -1.5, 1.5))).collect();
                add(&mut mesh, &ps, rng);
            }
            // A strip of quads sharing edges: a bent sheet.
            3 | 4 => {
                let c = in_front(rng);
                let (cols, rows) = (rng.below(4) + 1, rng.below(3) + 1);
                let at = |i: u64, j: u64, rng: &mut Rng| {
                    [
                        c[0] + i as f64 * 0.6 + f(rng, -0.05, 0.05),
                        c[1] + j as f64 * 0.5,
                        c[2] + (i as f64 * 0.9).sin() * 0.4,
                    ]
                };
                let grid: Vec<Vec<Vec3>> =
                    (0..=rows).map(|j| (0..=cols).map(|i| at(i, j, rng)).collect()).collect();
                // Shared vertices: the same positions (and other attributes differ), so the
                // edges between quads meet exactly.
                for j in 0..rows as usize {
                    for i in 0..cols as usize {
                        add(
                            &mut mesh,
                            &[grid[j][i], grid[j][i + 1], grid[j + 1][i + 1], grid[j + 1][i]],
                            rng,
                        );
                    }
                }
            }
            // Crossing the near plane or behind the eye.
            5 => {
                let ps = [
                    v3(rng, -2.0, 2.0),
                    [f(rng, -2.0, 2.0), f(rng, -2.0, 2.0), f(rng, 0.5, 3.0)],
                    in_front(rng),
                ];
                add(&mut mesh, &ps, rng);
            }
            // Far off the image, or huge.
            6 => {
                let k = if rng.chance(50) { 1e3 } else { 1e12 };
                let ps = [v3(rng, -k, k), v3(rng, -k, k), in_front(rng)];
                add(&mut mesh, &ps, rng);
            }
            // Degenerate: a repeated vertex, collinear points, or a coordinate not finite.
            _ => {
                let a = in_front(rng);
                let b = in_front(rng);
                let ps = match rng.below(3) {
                    0 => [a, a, b],
                    1 => [a, b, [0, 1, 2].map(|k| (a[k] + b[k]) / 2.0)],
                    _ => [a, b, [f64::NAN, 0.0, -2.0]],
                };
                add(&mut mesh, &ps, rng);
            }
        }
    }
    let materials: Vec<Material> = (0..4)
        .map(|k| Material {
            name: format!("m{k}"),
            program: 1 + k,
            params: programs[1 + k].program.default_params(),
            layer: if k == 1 { 1 + rng.below(2) as u8 } else { 0 },
            two_sided: rng.chance(50),
            lit: !rng.chance(20),
            colour: v3(rng, 0.0, 1.0),
            mapping: [Mapping::Mesh, Mapping::Planar(0, 1), Mapping::Cylindrical, Mapping::Spherical]
                [rng.below(4) as usize],
            uv_scale: [f(rng, 0.2, 4.0), f(rng, 0.2, 4.0)],
            uv_offset: [f(rng, -1.0, 1.0), f(rng, -1.0, 1.0)],
        })
        .collect();
    // The mesh split among objects of each material, some moved and turned.
    let mut meshes = Vec::new();
    let mut objects = Vec::new();
    let polys = mesh.polygons();
    let mut k = 0;
    while k < polys {
        let take = (rng.below(4) as usize + 1).min(polys - k);
        let mut part = Mesh::default();
        for i in k..k + take {
            let vs = mesh.polygon(i);
            let sub = Mesh {
                positions: vs.iter().map(|&v| mesh.positions[v as usize]).collect(),
                normals: vs.iter().map(|&v| mesh.normals[v as usize]).collect(),
                uvs: vs.iter().map(|&v| mesh.uvs[v as usize]).collect(),
                indices: (0..vs.len() as u32).collect(),
                starts: vec![0, vs.len() as u32],
            };
            part.append(&sub);
        }
        k += take;
        let material = rng.below(materials.len() as u64) as usize;
        let moved = rng.chance(30);
        objects.push(Object {
            mesh: meshes.len(),
            position: if moved { v3(rng, -0.3, 0.3) } else { [0.0; 3] },
            rotate: if moved { v3(rng, -20.0, 20.0) } else { [0.0; 3] },
            scale: [1.0; 3],
            material,
            two_sided: materials[material].two_sided,
            shade: [f(rng, 0.5, 1.0), 1.0],
            y_range: [-3.0, 3.0],
        });
        meshes.push(part);
    }
    Scene {
        camera: Camera {
            position: [0.0; 3],
            target: [f(rng, -0.3, 0.3), f(rng, -0.3, 0.3), -1.0],
            fov: f(rng, 30.0, 100.0),
            size,
            near: f(rng, 0.05, 1.0),
            time: f(rng, 0.0, 4.0),
            fps: 12,
            path: Vec::new(),
        },
        background: v3(rng, 0.0, 1.0),
        lights: vec![
            Light::Ambient(v3(rng, 0.0, 0.4)),
            Light::Directional { colour: v3(rng, 0.0, 1.0), direction: v3(rng, -1.0, 1.0) },
            Light::Point { colour: v3(rng, 0.0, 1.0), position: v3(rng, -3.0, 3.0) },
        ],
        lighting: 0,
        programs: programs.to_vec(),
        materials,
        objects,
        meshes,
    }
}
