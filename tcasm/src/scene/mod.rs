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
use raster::Field;
use raster::{Divide, GBuffer};
use rayon::prelude::*;
use setup::{Eye, SetupStats, Triangle};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tcir::engine::{from_word, to_word, Engine, RunError};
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
    // Each object's vertices transformed once, shared among cores; then its polygons in
    // pieces of at most CHUNK, so that one big object shares the cores too. The pieces keep
    // the objects' order.
    const CHUNK: usize = 2048;
    let vertices: Vec<Vec<setup::Vertex>> =
        scene.objects.iter().map(|o| object_vertices(scene, o, eye)).collect();
    let pieces: Vec<(usize, std::ops::Range<usize>)> = scene
        .objects
        .iter()
        .enumerate()
        .flat_map(|(k, o)| {
            let n = scene.meshes[o.mesh].polygons();
            (0..n.div_ceil(CHUNK)).map(move |c| (k, c * CHUNK..((c + 1) * CHUNK).min(n)))
        })
        .collect();
    let per_piece: Vec<(u8, Vec<Triangle>, SetupStats)> = pieces
        .into_par_iter()
        .map(|(k, range)| setup_polygons(scene, &scene.objects[k], &vertices[k], range, eye))
        .collect();
    let mut stats = SetupStats::default();
    let mut sizes: Vec<(u8, usize)> = Vec::new();
    for (layer, tris, s) in &per_piece {
        stats.polygons += s.polygons;
        stats.culled += s.culled;
        stats.clipped += s.clipped;
        stats.non_finite += s.non_finite;
        stats.triangles += s.triangles;
        match sizes.iter_mut().find(|(l, _)| l == layer) {
            Some((_, n)) => *n += tris.len(),
            None => sizes.push((*layer, tris.len())),
        }
    }
    // Each layer's triangles in one vector of the size they need (growing it piece by
    // piece copied them over and over).
    sizes.sort_by_key(|(l, _)| *l);
    let mut layers: Vec<(u8, Vec<Triangle>)> =
        sizes.iter().map(|&(l, n)| (l, Vec::with_capacity(n))).collect();
    for (layer, tris, _) in per_piece {
        if let Some((_, v)) = layers.iter_mut().find(|(l, _)| *l == layer) {
            v.extend(tris);
        }
    }
    (layers, stats)
}

/// Object `o`'s vertices in eye space, with their texture coordinates and intrinsic
/// colours, computed a piece at a time on all cores.
fn object_vertices(scene: &Scene, o: &Object, eye: &Eye) -> Vec<setup::Vertex> {
    let mesh = &scene.meshes[o.mesh];
    let mat = &scene.materials[o.material];
    let r = rotation(o.rotate);
    let inv_s = o.scale.map(|s| if s != 0.0 { 1.0 / s } else { 0.0 });
    let height = (o.y_range[1] - o.y_range[0]).max(1e-9);
    (0..mesh.positions.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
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
        })
        .collect()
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

/// Sets up polygons `range` of object `o`, whose vertices are `vertices`.
fn setup_polygons(
    scene: &Scene,
    o: &Object,
    vertices: &[setup::Vertex],
    range: std::ops::Range<usize>,
    eye: &Eye,
) -> (u8, Vec<Triangle>, SetupStats) {
    let mesh = &scene.meshes[o.mesh];
    let mat = &scene.materials[o.material];
    let mut tris = Vec::new();
    let mut stats = SetupStats::default();
    let mut vs = Vec::with_capacity(8);
    let id = (o.material + 1) as u16;
    // Mirroring scales reverse the winding.
    let mirrored = o.scale.iter().filter(|&&s| s < 0.0).count() % 2 == 1;
    for k in range {
        vs.clear();
        let poly = mesh.polygon(k);
        for j in 0..poly.len() {
            vs.push(vertices[poly[if mirrored { poly.len() - 1 - j } else { j }] as usize]);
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
    render_in(scene, engines, shot, options, &mut Buffers::default())
}

/// The memory frames are made in, kept from one frame to the next: a sequence of frames
/// (an animation, a benchmark, an editor's) then reuses it rather than having the system
/// hand out and clear fresh pages for every frame (a third of the room's frame time).
/// Give each frame back ([`Buffers::recycle`]) once it is read.
#[derive(Debug, Default)]
pub struct Buffers {
    gbuffers: Vec<GBuffer>,
    rgb: Vec<u8>,
    /// The frame's colour as it is composed, raw, per channel.
    colour: [Vec<i64>; 3],
    shaded: Shaded,
    /// The texture registers kept for each shaded pixel.
    tex: Vec<Vec<u32>>,
    /// Each texture-id's pixels.
    by_id: Vec<Vec<u32>>,
    /// Each pixel's eye vector, for the frame's size and focal length.
    eyes: raster::Eyes,
}

impl Buffers {
    /// Takes back a frame's memory for the next.
    pub fn recycle(&mut self, frame: Frame) {
        let Frame { rgb, gbuffers, .. } = frame;
        self.rgb = rgb;
        self.gbuffers.extend(gbuffers);
    }

    /// An empty G-buffer, in memory a frame gave back where there is some.
    fn gbuffer(&mut self, width: u32, height: u32) -> GBuffer {
        match self.gbuffers.pop() {
            Some(mut g) => {
                g.reset(width, height);
                g
            }
            None => GBuffer::new(width, height),
        }
    }
}

/// [`render_with`] in memory kept from earlier frames.
pub fn render_in(
    scene: &Scene,
    engines: &[&dyn Engine],
    shot: &Shot,
    options: &Options,
    buffers: &mut Buffers,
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
    let mut colour = std::mem::take(&mut buffers.colour);
    for (c, bg) in colour.iter_mut().zip(bg) {
        c.clear();
        c.resize(n, bg);
    }
    let mut gbuffers = Vec::new();
    let raster = |tris: &[Triangle], g: &mut GBuffer, behind: Option<&[i64]>| match rasterizer {
        Rasterizer::Reference => raster::rasterize(tris, g, behind),
        Rasterizer::Fast => raster::rasterize_fast(tris, g, behind),
    };
    let none: Vec<Triangle> = Vec::new();
    let opaque = layers.iter().find(|(l, _)| *l == 0).map_or(&none, |(_, t)| t);
    let start = Instant::now();
    let mut g = buffers.gbuffer(w, h);
    raster(opaque, &mut g, None);
    timings.raster = start.elapsed();
    shade(&passes, &g, &mut timings, buffers)?;
    let shaded = &buffers.shaded;
    for (all, channel) in colour.iter_mut().zip(&shaded.colour) {
        for (&p, &c) in shaded.pixels.iter().zip(channel) {
            all[p as usize] = i64::from(c);
        }
    }
    gbuffers.push(g);
    for (_, tris) in layers.iter().filter(|(l, _)| *l > 0) {
        let start = Instant::now();
        let mut layer = buffers.gbuffer(w, h);
        raster(tris, &mut layer, Some(&gbuffers[0].q));
        let mut t = Timings::default();
        shade(&passes, &layer, &mut t, buffers)?;
        let shaded = &buffers.shaded;
        for (all, channel) in colour.iter_mut().zip(&shaded.colour) {
            for ((&p, &over), &a) in shaded.pixels.iter().zip(channel).zip(&shaded.opacity) {
                let (under, a) = (all[p as usize], i64::from(a).clamp(0, ONE));
                all[p as usize] = under + (((i64::from(over) - under) * a) >> 16);
            }
        }
        timings.textures.extend(t.textures);
        gbuffers.push(layer);
        timings.transparency += start.elapsed();
    }
    let mut rgb = std::mem::take(&mut buffers.rgb);
    rgb.clear();
    rgb.extend((0..n).flat_map(|p| [0, 1, 2].map(|k| ((colour[k][p] * 255 + ONE / 2) >> 16) as u8)));
    buffers.colour = colour;
    Ok(Frame { width: w, height: h, rgb, gbuffers, stats, timings })
}

/// Calls `f(range, chunk)` on pieces of `size` pixels of `columns` (each `len` long), every
/// column's piece of that range together, the pieces shared among cores.
fn par_pieces(
    columns: &mut [&mut [u32]],
    len: usize,
    size: usize,
    f: impl Fn(std::ops::Range<usize>, &mut [&mut [u32]]) -> Result<(), RunError> + Sync,
) -> Result<(), RunError> {
    let size = size.max(1);
    if len <= size {
        return f(0..len, columns);
    }
    let mut pieces: Vec<Vec<&mut [u32]>> = (0..len.div_ceil(size)).map(|_| Vec::new()).collect();
    for column in columns.iter_mut() {
        for (k, chunk) in column.chunks_mut(size).enumerate() {
            pieces[k].push(chunk);
        }
    }
    pieces
        .into_par_iter()
        .enumerate()
        .try_for_each(|(k, mut piece)| f(k * size..((k + 1) * size).min(len), &mut piece))
}

/// A texture output's word as the lighting pass and the frame read it: its value saturated
/// to the registers' signed 32 bits (only an unsigned 32-bit type holds more).
fn register_word(w: u32, ty: tcir::Type) -> u32 {
    from_word(w, ty).clamp(i32::MIN as i64, i32::MAX as i64) as i32 as u32
}

/// A shaded pixel's colour channel: the raw value clamped to [0, 1].
fn unit(raw: i64) -> u32 {
    raw.clamp(0, ONE) as u32
}

/// What the shading passes over one G-buffer give: each covered pixel, its colour (lit, or
/// the texture's own for an unlit material; each channel raw, clamped to [0, 1]) and the
/// Opacity its texture left, in one order.
#[derive(Debug, Default)]
struct Shaded {
    pixels: Vec<u32>,
    colour: [Vec<u32>; 3],
    /// Raw, as the texture left it (saturated to 32 bits).
    opacity: Vec<i32>,
}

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

/// The texture passes and the lighting pass over one G-buffer. Pixels go through the
/// passes grouped by texture-id, lit materials first (every engine computes each pixel on
/// its own, so the order changes no bit). Each pass runs in pieces of the batch size
/// shared among cores, its columns the engines' 32-bit words: a piece's inputs are
/// gathered from the G-buffer, run, and its outputs written in place into the columns the
/// lighting pass reads, which it then reads where they lie.
fn shade(f: &Passes, g: &GBuffer, timings: &mut Timings, buffers: &mut Buffers) -> Result<(), RunError> {
    let (scene, engines, divide, eye) = (f.scene, f.engines, &f.divide, &f.eye);
    buffers.eyes.update(g, divide);
    let eyes = &buffers.eyes;
    let by_id = &mut buffers.by_id;
    by_id.resize_with(scene.materials.len() + 1, Vec::new);
    by_id.iter_mut().for_each(Vec::clear);
    for (p, &id) in g.id.iter().enumerate() {
        if let Some(v) = by_id.get_mut(id as usize) {
            v.push(p as u32);
        }
    }
    let mut order: Vec<usize> = (0..scene.materials.len()).filter(|&m| !by_id[m + 1].is_empty()).collect();
    order.sort_by_key(|&m| !scene.materials[m].lit);
    let Shaded { pixels, colour, opacity } = &mut buffers.shaded;
    pixels.clear();
    let mut spans = Vec::with_capacity(order.len());
    for &m in &order {
        spans.push((m, pixels.len()..pixels.len() + by_id[m + 1].len()));
        pixels.extend_from_slice(&by_id[m + 1]);
    }
    let total = pixels.len();
    let lit_n =
        order.iter().zip(&spans).filter(|(&m, _)| scene.materials[m].lit).map(|(_, (_, r))| r.len()).sum();
    let size = f.batch.unwrap_or(total).max(1);

    // The texture registers kept for each pixel: the colour, the Opacity, and what the
    // lighting program reads.
    let lighting = &scene.programs[scene.lighting].program;
    let output_index = |name: &str| registers::OUTPUTS.iter().position(|o| o.name == name);
    let mut kept: Vec<usize> =
        ["D_Red", "D_Green", "D_Blue", "Opacity"].iter().filter_map(|n| output_index(n)).collect();
    for input in lighting.inputs.values() {
        if let Some(k) = output_index(&input.name) {
            if !kept.contains(&k) {
                kept.push(k);
            }
        }
    }
    let slot = |k: usize| kept.iter().position(|&j| j == k);
    let tex = &mut buffers.tex;
    tex.resize_with(kept.len(), Vec::new);
    for column in tex.iter_mut() {
        column.clear();
        column.resize(total, 0);
    }

    for (m, span) in &spans {
        let start = Instant::now();
        let mat = &scene.materials[*m];
        let engine = engines[mat.program];
        let program: &tcir::Program = engine.program();
        let fields: Vec<Option<Field>> = program.inputs.values().map(|i| Field::from_name(&i.name)).collect();
        let params = material_params(scene, mat, eye);
        // Where each kept register comes from: an output (with its type), an input the
        // program reads, another pixel field, or a constant.
        enum From {
            Output(usize, tcir::Type),
            Input(usize),
            Field(Option<Field>),
            Raw(u32),
        }
        let from: Vec<From> = kept
            .iter()
            .map(|&k| {
                let reg = &registers::OUTPUTS[k];
                if let Some(o) = program.outputs.iter().position(|o| o.name == reg.name) {
                    return From::Output(o, program.ty(program.outputs[o].value));
                }
                match reg.default {
                    Default::Input(name) => match program.input_id(name) {
                        Some(id) => From::Input(id.index()),
                        None => From::Field(Field::from_name(name)),
                    },
                    Default::Raw(v) => From::Raw(to_word(v)),
                }
            })
            .collect();
        let mine = &pixels[span.clone()];
        let mut columns: Vec<&mut [u32]> = tex.iter_mut().map(|c| &mut c[span.clone()]).collect();
        par_pieces(&mut columns, mine.len(), size, |r, out| {
            let px = &mine[r.clone()];
            let n = px.len();
            let mut ins: Vec<Vec<u32>> = fields.iter().map(|_| vec![0; n]).collect();
            let mut views: Vec<&mut [u32]> = ins.iter_mut().map(Vec::as_mut_slice).collect();
            raster::gather_with(g, divide, Some(eyes), px, &fields, &mut views);
            let refs: Vec<&[u32]> = ins.iter().map(Vec::as_slice).collect();
            let mut outs: Vec<Vec<u32>> = program.outputs.iter().map(|_| vec![0; n]).collect();
            let mut views: Vec<&mut [u32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
            engine.run_words(&params, &refs, &mut views, n)?;
            for (column, from) in out.iter_mut().zip(&from) {
                match from {
                    From::Output(o, ty) if ty.max_raw() > i64::from(i32::MAX) => {
                        for (w, &v) in column.iter_mut().zip(&outs[*o]) {
                            *w = register_word(v, *ty);
                        }
                    }
                    // A value of a type within the signed 32 bits is its word already.
                    From::Output(o, _) => column.copy_from_slice(&outs[*o]),
                    From::Input(i) => column.copy_from_slice(&ins[*i]),
                    From::Field(field) => {
                        raster::gather_with(g, divide, Some(eyes), px, &[*field], &mut [&mut **column])
                    }
                    From::Raw(w) => column.fill(*w),
                }
            }
            Ok(())
        })?;
        timings.textures.push((mat.name.clone(), start.elapsed()));
    }

    // The lighting pass, over every covered pixel of a lit material: the prefix `..lit_n`.
    let start = Instant::now();
    let engine = engines[scene.lighting];
    // Each input of the lighting program: a kept texture register, or a pixel field
    // gathered (the `k`th of `own`).
    let mut own: Vec<Option<Field>> = Vec::new();
    let sources: Vec<Result<usize, usize>> = lighting
        .inputs
        .values()
        .map(|i| match output_index(&i.name).and_then(slot) {
            Some(s) => Ok(s),
            None => {
                own.push(Field::from_name(&i.name));
                Err(own.len() - 1)
            }
        })
        .collect();
    // What the lighting program leaves in a colour register, or, where it does not write
    // it, what the texture left there.
    let channels: Vec<Result<(usize, tcir::Type), usize>> = ["D_Red", "D_Green", "D_Blue"]
        .iter()
        .map(|name| match lighting.outputs.iter().position(|o| o.name == *name) {
            Some(k) => Ok((k, lighting.ty(lighting.outputs[k].value))),
            None => Err(output_index(name).and_then(slot).unwrap_or(0)),
        })
        .collect();
    for c in colour.iter_mut() {
        c.clear();
        c.resize(total, 0);
    }
    let pixels = &pixels[..];
    let tex_ref = &*tex;
    {
        let mut lit_cols: Vec<&mut [u32]> = colour.iter_mut().map(|c| &mut c[..lit_n]).collect();
        par_pieces(&mut lit_cols, lit_n, size, |r, rgb| {
            let px = &pixels[r.clone()];
            let n = px.len();
            let mut gathered: Vec<Vec<u32>> = own.iter().map(|_| vec![0; n]).collect();
            let mut views: Vec<&mut [u32]> = gathered.iter_mut().map(Vec::as_mut_slice).collect();
            raster::gather_with(g, divide, Some(eyes), px, &own, &mut views);
            let refs: Vec<&[u32]> = sources
                .iter()
                .map(|source| match *source {
                    Ok(s) => &tex_ref[s][r.clone()],
                    Err(k) => gathered[k].as_slice(),
                })
                .collect();
            let mut outs: Vec<Vec<u32>> = lighting.outputs.iter().map(|_| vec![0; n]).collect();
            let mut views: Vec<&mut [u32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
            engine.run_words(&f.lighting, &refs, &mut views, n)?;
            for (column, channel) in rgb.iter_mut().zip(&channels) {
                match channel {
                    Ok((k, ty)) => {
                        for (w, &v) in column.iter_mut().zip(&outs[*k]) {
                            *w = unit(from_word(v, *ty));
                        }
                    }
                    Err(s) => {
                        for (w, &v) in column.iter_mut().zip(&tex_ref[*s][r.clone()]) {
                            *w = unit(i64::from(v as i32));
                        }
                    }
                }
            }
            Ok(())
        })?;
    }
    // The unlit pixels keep their texture's colour.
    for (c, name) in ["D_Red", "D_Green", "D_Blue"].iter().enumerate() {
        let s = output_index(name).and_then(slot).unwrap_or(0);
        for (w, &v) in colour[c][lit_n..].iter_mut().zip(&tex[s][lit_n..]) {
            *w = unit(i64::from(v as i32));
        }
    }
    let opacity_slot = output_index("Opacity").and_then(slot).unwrap_or(0);
    opacity.clear();
    opacity.extend(tex[opacity_slot].iter().map(|&w| w as i32));
    timings.lighting += start.elapsed();
    Ok(())
}
