//! Scenes: textures on lit, rasterized surfaces, rendered by deferred shading as the paper's
//! system did (docs/pipeline.md). A frame is:
//!
//! 1. setup ([`setup`]): each object's polygons transformed to eye space, clipped, snapped
//!    and reduced to integer linear expressions;
//! 2. rasterization ([`raster`]): each pixel keeps its front-most triangle's fields, the
//!    G-buffer;
//! 3. the z-divide and texture passes: for each texture-id in the frame, its program runs
//!    over exactly the pixels holding that id, through any [`Engine`];
//! 4. the lighting pass: the lighting program (stdlib's Phong unless the scene names
//!    another) over every covered pixel, reading the texture passes' outputs;
//! 5. transparent layers, each rasterized in front of the opaque depth, shaded and lit the
//!    same way, and blended over the frame by its Opacity, in layer order.
//!
//! Everything after setup is integer arithmetic, so a frame is the same bytes on every
//! engine.

mod file;
pub mod mesh;
pub mod raster;
pub mod setup;

pub use file::{load, load_with, Loaded, MAX_PIXELS, MAX_POLYGONS, PHONG};

use crate::registers::{self, Default};
use mesh::{dot, normalize, Mesh, Vec3};
use raster::{Divide, GBuffer};
use rayon::prelude::*;
use setup::{Eye, SetupStats, Triangle};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tcir::engine::{Engine, RunError};
use tcir::{EntityRef, Verified};

const ONE: i64 = 1 << 16;

/// A scene, read and checked: everything a frame needs but the engines.
#[derive(Clone, Debug)]
pub struct Scene {
    pub camera: Camera,
    pub background: Vec3,
    pub lights: Vec<Light>,
    /// The lighting program, an index into `programs`.
    pub lighting: usize,
    /// Every program the scene runs, each once.
    pub programs: Vec<SceneProgram>,
    /// The materials; material `k` gives its pixels texture-id `k + 1`.
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    pub meshes: Vec<Mesh>,
}

#[derive(Clone, Debug)]
pub struct SceneProgram {
    pub path: PathBuf,
    pub program: Verified,
    pub pass: registers::Pass,
}

/// The camera, and its path over time.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub fov: f64,
    pub size: [u32; 2],
    pub near: f64,
    /// The first frame's time, in seconds.
    pub time: f64,
    pub fps: u16,
    /// Keys in time order; between two the position and target move linearly, and before
    /// the first or after the last they hold.
    pub path: Vec<CameraKey>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraKey {
    pub at: f64,
    pub position: Vec3,
    pub target: Vec3,
}

impl Camera {
    /// Where the camera is and looks at time `t` (seconds).
    pub fn at(&self, t: f64) -> (Vec3, Vec3) {
        let p = &self.path;
        match p.iter().position(|k| k.at > t) {
            _ if p.is_empty() => (self.position, self.target),
            Some(0) => (p[0].position, p[0].target),
            None => (p[p.len() - 1].position, p[p.len() - 1].target),
            Some(i) => {
                let (a, b) = (&p[i - 1], &p[i]);
                let s = (t - a.at) / (b.at - a.at);
                let l = |x: Vec3, y: Vec3| [0, 1, 2].map(|c| x[c] + (y[c] - x[c]) * s);
                (l(a.position, b.position), l(a.target, b.target))
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    Ambient(Vec3),
    /// `direction` is where the light travels (world space).
    Directional {
        colour: Vec3,
        direction: Vec3,
    },
    Point {
        colour: Vec3,
        position: Vec3,
    },
}

/// How a material's texture coordinates come from an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// The mesh's own (built-in shapes: scene units along the surface).
    Mesh,
    /// Two of the object's (scaled) coordinates: x, y or z by index.
    Planar(usize, usize),
    /// The angle around the object's y axis (one turn is 1) and its y.
    Cylindrical,
    /// The angle around y (one turn is 1) and the angle from the top (top to bottom is 1).
    Spherical,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub program: usize,
    /// Values of the program's parameters, raw s15.16.
    pub params: Vec<i64>,
    /// 0: opaque; 1 and up: a transparent layer, blended in this order.
    pub layer: u8,
    pub two_sided: bool,
    /// Whether the lighting pass runs on its pixels; where not, the texture's diffuse
    /// colour is the pixel's (a sky, a flame: what gives light rather than takes it).
    pub lit: bool,
    pub colour: Vec3,
    pub mapping: Mapping,
    pub uv_scale: [f64; 2],
    pub uv_offset: [f64; 2],
}

#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub mesh: usize,
    pub position: Vec3,
    /// Degrees about x, y and z; applied z first, then x, then y.
    pub rotate: Vec3,
    pub scale: Vec3,
    pub material: usize,
    pub two_sided: bool,
    /// Intrinsic colour factors at the object's bottom and top (faked radiosity).
    pub shade: [f64; 2],
    /// The mesh's y extent, for `shade`.
    pub y_range: [f64; 2],
}

/// Which rasterizer a frame uses. They give the same G-buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rasterizer {
    /// The golden model: plain loops, obviously right.
    Reference,
    /// Bands of rows over cores, spans from edge values.
    Fast,
}

/// One frame to render: its time and image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shot {
    pub time: f64,
    pub size: [u32; 2],
}

impl Scene {
    /// Frame `k` of the scene's animation at its own size.
    pub fn shot(&self, k: u32) -> Shot {
        Shot {
            time: self.camera.time + f64::from(k) / f64::from(self.camera.fps.max(1)),
            size: self.camera.size,
        }
    }

    /// The eye of a shot.
    pub fn eye(&self, shot: &Shot) -> Eye {
        let (position, target) = self.camera.at(shot.time);
        Eye::new(setup::Camera {
            position,
            target,
            fov: self.camera.fov,
            width: shot.size[0],
            height: shot.size[1],
            near: self.camera.near,
        })
    }

    /// Polygons in the scene, all objects counted.
    pub fn polygons(&self) -> u64 {
        self.objects.iter().map(|o| self.meshes[o.mesh].polygons() as u64).sum()
    }
}

/// Where a frame's time went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Timings {
    pub setup: Duration,
    pub raster: Duration,
    /// Each texture pass: the material's name and its time (opaque and transparent).
    pub textures: Vec<(String, Duration)>,
    pub lighting: Duration,
    /// The transparent layers: rasterizing, shading, lighting and blending them.
    pub transparency: Duration,
}

/// A rendered frame: its colours and the G-buffers they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// 8-bit RGB, row by row.
    pub rgb: Vec<u8>,
    /// The opaque G-buffer, then one per transparent layer drawn.
    pub gbuffers: Vec<GBuffer>,
    pub stats: SetupStats,
    pub timings: Timings,
}

impl Frame {
    /// The frame as an image for writing.
    pub fn image(&self) -> crate::render::Image {
        crate::render::Image {
            width: self.width,
            height: self.height,
            rgba: self
                .rgb
                .chunks(3)
                .flat_map(|p| [p[0], p[1], p[2], 255].map(|b| f64::from(b) / 255.0))
                .collect(),
            alpha: false,
        }
    }
}

/// Sets up every object's polygons for `eye`: the triangles of each layer, in object order.
pub fn setup_scene(scene: &Scene, eye: &Eye) -> (Vec<(u8, Vec<Triangle>)>, SetupStats) {
    // Work in pieces of at most CHUNK polygons, so that one big object shares the cores;
    // the pieces keep the objects' order.
    const CHUNK: usize = 2048;
    let pieces: Vec<(&Object, std::ops::Range<usize>)> = scene
        .objects
        .iter()
        .flat_map(|o| {
            let n = scene.meshes[o.mesh].polygons();
            (0..n.div_ceil(CHUNK)).map(move |k| (o, k * CHUNK..((k + 1) * CHUNK).min(n)))
        })
        .collect();
    let per_object: Vec<(u8, Vec<Triangle>, SetupStats)> =
        pieces.into_par_iter().map(|(o, range)| setup_object(scene, o, range, eye)).collect();
    let mut layers: Vec<(u8, Vec<Triangle>)> = Vec::new();
    let mut stats = SetupStats::default();
    for (layer, tris, s) in per_object {
        stats.polygons += s.polygons;
        stats.culled += s.culled;
        stats.clipped += s.clipped;
        stats.non_finite += s.non_finite;
        stats.triangles += s.triangles;
        match layers.iter_mut().find(|(l, _)| *l == layer) {
            Some((_, v)) => v.extend(tris),
            None => layers.push((layer, tris)),
        }
    }
    layers.sort_by_key(|(l, _)| *l);
    (layers, stats)
}

fn rotation(deg: Vec3) -> [Vec3; 3] {
    let [x, y, z] = deg.map(f64::to_radians);
    let rz = [[z.cos(), -z.sin(), 0.0], [z.sin(), z.cos(), 0.0], [0.0, 0.0, 1.0]];
    let rx = [[1.0, 0.0, 0.0], [0.0, x.cos(), -x.sin()], [0.0, x.sin(), x.cos()]];
    let ry = [[y.cos(), 0.0, y.sin()], [0.0, 1.0, 0.0], [-y.sin(), 0.0, y.cos()]];
    let mul = |a: [Vec3; 3], b: [Vec3; 3]| {
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum::<f64>()))
    };
    mul(ry, mul(rx, rz))
}

fn apply(m: &[Vec3; 3], v: Vec3) -> Vec3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// Sets up polygons `range` of object `o`.
fn setup_object(
    scene: &Scene,
    o: &Object,
    range: std::ops::Range<usize>,
    eye: &Eye,
) -> (u8, Vec<Triangle>, SetupStats) {
    let mesh = &scene.meshes[o.mesh];
    let mat = &scene.materials[o.material];
    let r = rotation(o.rotate);
    let inv_s = o.scale.map(|s| if s != 0.0 { 1.0 / s } else { 0.0 });
    let mut tris = Vec::new();
    let mut stats = SetupStats::default();
    let mut vs = Vec::with_capacity(8);
    let height = (o.y_range[1] - o.y_range[0]).max(1e-9);
    let id = (o.material + 1) as u16;
    // Mirroring scales reverse the winding.
    let mirrored = o.scale.iter().filter(|&&s| s < 0.0).count() % 2 == 1;
    // Each vertex transformed once, where a polygon of this piece first needs it.
    let mut cache: Vec<Option<setup::Vertex>> = vec![None; mesh.positions.len()];
    let vertex = |i: usize| {
        let local = mesh.positions[i];
        let scaled = [0, 1, 2].map(|c| local[c] * o.scale[c]);
        let world = apply(&r, scaled);
        let world = [0, 1, 2].map(|c| world[c] + o.position[c]);
        let n = mesh.normals[i];
        let n = normalize(apply(&r, [0, 1, 2].map(|c| n[c] * inv_s[c])));
        let uv = match mat.mapping {
            Mapping::Mesh => mesh.uvs[i],
            Mapping::Planar(a, b) => [scaled[a], scaled[b]],
            Mapping::Cylindrical => [scaled[0].atan2(scaled[2]) / std::f64::consts::TAU + 0.5, scaled[1]],
            Mapping::Spherical => {
                let l = dot(scaled, scaled).sqrt().max(1e-12);
                [
                    scaled[0].atan2(scaled[2]) / std::f64::consts::TAU + 0.5,
                    (scaled[1] / l).clamp(-1.0, 1.0).acos() / std::f64::consts::PI,
                ]
            }
        };
        let t = ((local[1] - o.y_range[0]) / height).clamp(0.0, 1.0);
        let shade = o.shade[0] + (o.shade[1] - o.shade[0]) * t;
        setup::Vertex {
            position: eye.point(world),
            normal: eye.direction(n),
            uv,
            colour: mat.colour.map(|c| c * shade),
        }
    };
    for k in range {
        vs.clear();
        let poly = mesh.polygon(k);
        for j in 0..poly.len() {
            let i = poly[if mirrored { poly.len() - 1 - j } else { j }] as usize;
            vs.push(*cache[i].get_or_insert_with(|| vertex(i)));
        }
        // Around the seam of an angle mapping, one polygon's u must not jump by a turn.
        if matches!(mat.mapping, Mapping::Cylindrical | Mapping::Spherical) {
            let hi = vs.iter().map(|v| v.uv[0]).fold(f64::NEG_INFINITY, f64::max);
            for v in &mut vs {
                if hi - v.uv[0] > 0.5 {
                    v.uv[0] += 1.0;
                }
            }
        }
        for v in &mut vs {
            v.uv = [0, 1].map(|c| v.uv[c] * mat.uv_scale[c] + mat.uv_offset[c]);
        }
        setup::polygon(eye, id, o.two_sided, &vs, &mut stats, &mut tris);
    }
    (mat.layer, tris, stats)
}

/// A value of the registers' format, rounded to nearest and clamped.
fn raw(v: f64) -> i64 {
    (v * ONE as f64).round().clamp(i32::MIN as f64, i32::MAX as f64) as i64
}

/// Sets `name` in `params` where the program has it.
fn set(program: &Verified, params: &mut [i64], name: &str, v: f64) {
    if let Some(id) = program.param_id(name) {
        params[id.index()] = raw(v);
    }
}

fn set3(program: &Verified, params: &mut [i64], name: &str, v: Vec3) {
    for (c, x) in v.iter().enumerate() {
        set(program, params, &format!("{name}.{c}"), *x);
    }
}

/// The lighting program's parameters for `eye`: its defaults, then the scene's lights —
/// `ambient` (their sum; 0 without one), directional lights into `sun0`, `sun1`, … (colour) and
/// `sun0_dir`, … (unit vector towards the light, eye space), point lights into `lamp0`, …
/// and `lamp0_pos`, … (eye space). Lights beyond the program's slots are left out.
pub fn lighting_params(scene: &Scene, eye: &Eye) -> Vec<i64> {
    let p = &scene.programs[scene.lighting].program;
    let mut params = p.default_params();
    let mut ambient = [0.0; 3];
    let (mut suns, mut lamps) = (0, 0);
    for l in &scene.lights {
        match *l {
            Light::Ambient(c) => ambient = [0, 1, 2].map(|i| ambient[i] + c[i]),
            Light::Directional { colour, direction } => {
                let to = normalize(eye.direction(direction.map(|d| -d)));
                set3(p, &mut params, &format!("sun{suns}"), colour);
                set3(p, &mut params, &format!("sun{suns}_dir"), to);
                suns += 1;
            }
            Light::Point { colour, position } => {
                set3(p, &mut params, &format!("lamp{lamps}"), colour);
                set3(p, &mut params, &format!("lamp{lamps}_pos"), eye.point(position));
                lamps += 1;
            }
        }
    }
    set3(p, &mut params, "ambient", ambient);
    params
}

/// A material's parameters for `eye`: its values, and where its program declares them,
/// `world_x`, `world_y` and `world_z` set to the world's axes in eye space (what a texture
/// needs to look a direction up in a world-fixed environment; the paper broadcast the
/// transformation matrix to the pixels for its water).
pub fn material_params(scene: &Scene, m: &Material, eye: &Eye) -> Vec<i64> {
    let p = &scene.programs[m.program].program;
    let mut params = m.params.clone();
    for (k, name) in ["world_x", "world_y", "world_z"].iter().enumerate() {
        let mut axis = [0.0; 3];
        axis[k] = 1.0;
        set3(p, &mut params, name, eye.direction(axis));
    }
    params
}

/// How a frame is computed; every choice gives the same bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    pub rasterizer: Rasterizer,
    /// Run each pass's pixels through the engine in batches of this many, the batches
    /// shared among cores, each gathered, run and kept while it is in cache; `None`: one
    /// run of all of them (for engines whose every run has a fixed cost: a GPU's).
    pub batch: Option<usize>,
}

impl Options {
    /// For engines on the CPU (the native kernels, the interpreter): the fast rasterizer and
    /// batches of 4,096 pixels.
    pub const CPU: Options = Options { rasterizer: Rasterizer::Fast, batch: Some(4096) };
    /// For engines where a run has a fixed cost: the fast rasterizer, one run a pass.
    pub const WHOLE: Options = Options { rasterizer: Rasterizer::Fast, batch: None };
}

/// Renders one frame through `engines` (`engines[k]` runs `scene.programs[k]`), in one run
/// a pass.
pub fn render(
    scene: &Scene,
    engines: &[&dyn Engine],
    shot: &Shot,
    rasterizer: Rasterizer,
) -> Result<Frame, RunError> {
    render_with(scene, engines, shot, &Options { rasterizer, batch: None })
}

/// Renders one frame through `engines`, as `options` ask.
pub fn render_with(
    scene: &Scene,
    engines: &[&dyn Engine],
    shot: &Shot,
    options: &Options,
) -> Result<Frame, RunError> {
    let rasterizer = options.rasterizer;
    let mut timings = Timings::default();
    let eye = scene.eye(shot);
    let start = Instant::now();
    let (layers, stats) = setup_scene(scene, &eye);
    timings.setup = start.elapsed();
    let [w, h] = shot.size;
    let divide = Divide::new(&eye, raw(shot.time));
    let lighting = lighting_params(scene, &eye);
    let passes = Passes { scene, engines, divide, eye, lighting, batch: options.batch };
    let bg = scene.background.map(|c| raw(c).clamp(0, ONE));
    let n = w as usize * h as usize;
    let mut colour: [Vec<i64>; 3] = [vec![bg[0]; n], vec![bg[1]; n], vec![bg[2]; n]];
    let mut gbuffers = Vec::new();
    let raster = |tris: &[Triangle], g: &mut GBuffer, behind: Option<&[i64]>| match rasterizer {
        Rasterizer::Reference => raster::rasterize(tris, g, behind),
        Rasterizer::Fast => raster::rasterize_fast(tris, g, behind),
    };
    let none: Vec<Triangle> = Vec::new();
    let opaque = layers.iter().find(|(l, _)| *l == 0).map_or(&none, |(_, t)| t);
    let start = Instant::now();
    let mut g = GBuffer::new(w, h);
    raster(opaque, &mut g, None);
    timings.raster = start.elapsed();
    let (lit, _) = shade(&passes, &g, &mut timings)?;
    for (p, c) in lit {
        for k in 0..3 {
            colour[k][p] = c[k];
        }
    }
    gbuffers.push(g);
    for (_, tris) in layers.iter().filter(|(l, _)| *l > 0) {
        let start = Instant::now();
        let mut layer = GBuffer::new(w, h);
        raster(tris, &mut layer, Some(&gbuffers[0].q));
        let mut t = Timings::default();
        let (lit, opacity) = shade(&passes, &layer, &mut t)?;
        for ((p, c), a) in lit.into_iter().zip(opacity) {
            let a = a.clamp(0, ONE);
            for k in 0..3 {
                let (under, over) = (colour[k][p], c[k]);
                colour[k][p] = under + (((over - under) * a) >> 16);
            }
        }
        timings.textures.extend(t.textures);
        gbuffers.push(layer);
        timings.transparency += start.elapsed();
    }
    let rgb = (0..n).flat_map(|p| [0, 1, 2].map(|k| ((colour[k][p] * 255 + ONE / 2) >> 16) as u8)).collect();
    Ok(Frame { width: w, height: h, rgb, gbuffers, stats, timings })
}

/// Runs `engine` over `n` pixels whose input columns `inputs` gathers for a range of them:
/// in one run, or in batches of `batch` shared among cores. The output columns, in the
/// program's output order.
fn run_batched(
    engine: &dyn Engine,
    params: &[i64],
    n: usize,
    batch: Option<usize>,
    inputs: &(dyn Fn(std::ops::Range<usize>) -> Vec<Vec<i64>> + Sync),
) -> Result<Vec<Vec<i64>>, RunError> {
    let program: &tcir::Program = engine.program();
    let names: Vec<&str> = program.outputs.iter().map(|o| o.name.as_str()).collect();
    let run = |r: std::ops::Range<usize>| -> Result<Vec<Vec<i64>>, RunError> {
        let cols = inputs(r.clone());
        let refs: Vec<&[i64]> = cols.iter().map(Vec::as_slice).collect();
        let out = engine.run(params, &refs, r.len())?;
        Ok(names.iter().map(|name| out.get(name).map(<[i64]>::to_vec).unwrap_or_default()).collect())
    };
    let size = batch.unwrap_or(n).max(1);
    if n <= size {
        return run(0..n);
    }
    let parts: Vec<Vec<Vec<i64>>> = (0..n.div_ceil(size))
        .into_par_iter()
        .map(|b| run(b * size..((b + 1) * size).min(n)))
        .collect::<Result<_, _>>()?;
    let mut columns: Vec<Vec<i64>> = names.iter().map(|_| Vec::with_capacity(n)).collect();
    for part in parts {
        for (c, p) in columns.iter_mut().zip(part) {
            c.extend(p);
        }
    }
    Ok(columns)
}

/// The texture passes and the lighting pass over one G-buffer: each covered pixel's
/// colour (lit, or the texture's own for an unlit material; clamped to [0, 1]) and the
/// Opacity its texture left. Pixels go through the passes grouped by texture-id (every
/// engine computes each pixel on its own, so the order changes no bit), and each pass's
/// outputs stay in that order for the lighting pass to read.
/// What every shading pass of a frame shares.
struct Passes<'a> {
    scene: &'a Scene,
    engines: &'a [&'a dyn Engine],
    divide: Divide,
    eye: Eye,
    /// The lighting program's parameters.
    lighting: Vec<i64>,
    batch: Option<usize>,
}

#[allow(clippy::type_complexity)]
fn shade(
    f: &Passes,
    g: &GBuffer,
    timings: &mut Timings,
) -> Result<(Vec<(usize, [i64; 3])>, Vec<i64>), RunError> {
    let (scene, engines, divide, eye, lighting, batch) =
        (f.scene, f.engines, &f.divide, &f.eye, &f.lighting[..], f.batch);
    let mut by_id: Vec<Vec<u32>> = vec![Vec::new(); scene.materials.len() + 1];
    for (p, &id) in g.id.iter().enumerate() {
        if let Some(v) = by_id.get_mut(id as usize) {
            v.push(p as u32);
        }
    }
    // The lit pixels in material order, and every texture output for each, in
    // [`registers::OUTPUTS`] order.
    let outputs_n = registers::OUTPUTS.len();
    let mut lit_pixels: Vec<u32> = Vec::new();
    let mut lit_out: Vec<Vec<i64>> = vec![Vec::new(); outputs_n];
    let mut result: Vec<(usize, [i64; 3])> = Vec::new();
    let mut opacity: Vec<i64> = Vec::new();
    let opacity_k = registers::OUTPUTS.iter().position(|o| o.name == "Opacity").unwrap_or(0);
    for (m, mat) in scene.materials.iter().enumerate() {
        let pixels = &by_id[m + 1];
        if pixels.is_empty() {
            continue;
        }
        let start = Instant::now();
        let program = &scene.programs[mat.program].program;
        let names: Vec<&str> = program.inputs.values().map(|i| i.name.as_str()).collect();
        let params = material_params(scene, mat, eye);
        let mut out = run_batched(engines[mat.program], &params, pixels.len(), batch, &|r| {
            raster::columns(g, divide, &pixels[r], &names)
        })?;
        let mut columns: Vec<Vec<i64>> = Vec::with_capacity(outputs_n);
        for reg in registers::OUTPUTS {
            let written = program.outputs.iter().position(|o| o.name == reg.name);
            columns.push(match written {
                Some(k) => std::mem::take(&mut out[k]),
                None => match reg.default {
                    Default::Input(name) => {
                        raster::columns(g, divide, pixels, &[name]).pop().unwrap_or_default()
                    }
                    Default::Raw(v) => vec![v; pixels.len()],
                },
            });
        }
        if mat.lit {
            lit_pixels.extend_from_slice(pixels);
            for (all, c) in lit_out.iter_mut().zip(&columns) {
                all.extend_from_slice(c);
            }
        } else {
            for (i, &p) in pixels.iter().enumerate() {
                result.push((p as usize, [0, 1, 2].map(|k| columns[k][i].clamp(0, ONE))));
            }
            opacity.extend_from_slice(&columns[opacity_k]);
        }
        timings.textures.push((mat.name.clone(), start.elapsed()));
    }
    // The lighting pass, over every covered pixel of a lit material.
    let start = Instant::now();
    let program = &scene.programs[scene.lighting].program;
    let output_index = |name: &str| registers::OUTPUTS.iter().position(|o| o.name == name);
    let names: Vec<&str> = program.inputs.values().map(|i| i.name.as_str()).collect();
    let fields: Vec<&str> = names.iter().copied().filter(|n| output_index(n).is_none()).collect();
    let lit_opacity = lit_out[opacity_k].clone();
    let out = run_batched(engines[scene.lighting], lighting, lit_pixels.len(), batch, &|r| {
        let mut gathered = raster::columns(g, divide, &lit_pixels[r.clone()], &fields).into_iter();
        names
            .iter()
            .map(|n| match output_index(n) {
                Some(k) => lit_out[k][r.clone()].to_vec(),
                None => gathered.next().unwrap_or_default(),
            })
            .collect()
    })?;
    // What the lighting program leaves in a colour register, or, where it does not write
    // it, what the texture left there.
    let channel = |name: &str| -> &[i64] {
        match (program.outputs.iter().position(|o| o.name == name), output_index(name)) {
            (Some(k), _) => &out[k],
            (None, Some(k)) => &lit_out[k],
            (None, None) => &[],
        }
    };
    let rgb = [channel("D_Red"), channel("D_Green"), channel("D_Blue")];
    for (i, &p) in lit_pixels.iter().enumerate() {
        result.push((p as usize, [0, 1, 2].map(|k| rgb[k].get(i).copied().unwrap_or(0).clamp(0, ONE))));
    }
    opacity.extend(lit_opacity);
    timings.lighting += start.elapsed();
    Ok((result, opacity))
}
