//! Scene files: TOML, read with serde into the definitions below, then resolved into a
//! [`Scene`]: textures compiled, meshes read and built, names and values checked. Every
//! problem is a diagnostic at its place in the file that has it (docs/pipeline.md has
//! the format).

use super::mesh::{self, Mesh, Vec3};
use super::{Camera, CameraKey, Light, Mapping, Material, Object, Scene, SceneProgram};
use crate::diag::{FileId, Files};
use crate::expand::Confine;
use crate::registers::Pass;
use codespan_reporting::diagnostic::{Diagnostic, Label};
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The lighting program a scene gets where it names none: Phong shading (stdlib).
pub const PHONG: &str = include_str!("../../../stdlib/lighting/phong.tc");

/// Polygons a scene may hold in all (after `repeat`): beyond it, a diagnostic.
pub const MAX_POLYGONS: u64 = 4_000_000;
/// Pixels a scene's frame may have (4096 × 4096): its G-buffer takes about 60 bytes a pixel.
pub const MAX_PIXELS: u64 = 1 << 24;
/// Files deep that includes may nest.
const MAX_DEPTH: usize = 16;

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct FileDef {
    #[serde(default)]
    include: Vec<Spanned<String>>,
    camera: Option<Spanned<CameraDef>>,
    background: Option<Spanned<Vec3>>,
    lighting: Option<Spanned<String>>,
    #[serde(default)]
    light: Vec<Spanned<LightDef>>,
    #[serde(default)]
    material: BTreeMap<String, Spanned<MaterialDef>>,
    #[serde(default)]
    object: Vec<Spanned<ObjectDef>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct CameraDef {
    position: Spanned<Vec3>,
    target: Spanned<Vec3>,
    #[serde(default = "default_fov")]
    fov: Spanned<f64>,
    #[serde(default = "default_size")]
    size: Spanned<[u32; 2]>,
    #[serde(default = "default_near")]
    near: Spanned<f64>,
    #[serde(default = "zero")]
    time: Spanned<f64>,
    #[serde(default = "default_fps")]
    fps: Spanned<u16>,
    #[serde(default)]
    path: Vec<Spanned<KeyDef>>,
}

fn default_fov() -> Spanned<f64> {
    Spanned::new(0..0, 50.0)
}
fn default_size() -> Spanned<[u32; 2]> {
    Spanned::new(0..0, [320, 256])
}
fn default_near() -> Spanned<f64> {
    Spanned::new(0..0, 0.1)
}
fn zero() -> Spanned<f64> {
    Spanned::new(0..0, 0.0)
}
fn opaque() -> Spanned<u8> {
    Spanned::new(0..0, 0)
}
fn default_fps() -> Spanned<u16> {
    Spanned::new(0..0, 12)
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct KeyDef {
    at: f64,
    position: Vec3,
    target: Vec3,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct LightDef {
    kind: Spanned<String>,
    #[serde(default = "white")]
    colour: Vec3,
    direction: Option<Vec3>,
    position: Option<Vec3>,
}

fn white() -> Vec3 {
    [1.0; 3]
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct MaterialDef {
    texture: Option<Spanned<String>>,
    #[serde(default)]
    set: BTreeMap<Spanned<String>, Spanned<f64>>,
    #[serde(default)]
    mapping: Option<Spanned<String>>,
    #[serde(default)]
    uv_scale: Option<Spanned<Scale2>>,
    #[serde(default)]
    uv_offset: [f64; 2],
    #[serde(default = "grey")]
    colour: Spanned<Vec3>,
    #[serde(default = "opaque")]
    layer: Spanned<u8>,
    #[serde(default)]
    two_sided: bool,
    #[serde(default = "yes")]
    lit: bool,
}

fn yes() -> bool {
    true
}

fn grey() -> Spanned<Vec3> {
    Spanned::new(0..0, [1.0; 3])
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(untagged)]
enum Scale2 {
    One(f64),
    Two([f64; 2]),
}

#[derive(Deserialize, Debug, Clone, Copy)]
#[serde(untagged)]
enum Scale3 {
    One(f64),
    Three(Vec3),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct ObjectDef {
    shape: Option<Spanned<String>>,
    mesh: Option<Spanned<String>>,
    material: Spanned<String>,
    size: Option<Spanned<Vec<f64>>>,
    radius: Option<Spanned<f64>>,
    height: Option<Spanned<f64>>,
    segments: Option<Spanned<Vec<u32>>>,
    #[serde(default)]
    position: Vec3,
    #[serde(default)]
    rotate: Vec3,
    scale: Option<Scale3>,
    two_sided: Option<bool>,
    shade: Option<Spanned<[f64; 2]>>,
    repeat: Option<Spanned<RepeatDef>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct RepeatDef {
    count: [u32; 3],
    step: Vec3,
}

/// A scene file, read: the scene where it had no errors, and every diagnostic — the
/// scene files' (in `files`) and each texture's, with its own sources.
#[derive(Debug)]
pub struct Loaded {
    pub scene: Option<Scene>,
    pub files: Files,
    pub diagnostics: Vec<Diagnostic<FileId>>,
    /// Each program's compilation diagnostics, with its files.
    pub programs: Vec<(Files, Vec<Diagnostic<FileId>>)>,
}

impl Loaded {
    pub fn has_errors(&self) -> bool {
        self.scene.is_none()
    }
}

struct Resolver {
    files: Files,
    diags: Vec<Diagnostic<FileId>>,
    programs: Vec<SceneProgram>,
    by_path: HashMap<PathBuf, usize>,
    reports: Vec<(Files, Vec<Diagnostic<FileId>>)>,
    include: Vec<PathBuf>,
    stack: Vec<PathBuf>,
    materials: Vec<(String, FileId, Spanned<MaterialDef>, PathBuf)>,
    objects: Vec<(FileId, Spanned<ObjectDef>, PathBuf)>,
    lights: Vec<(FileId, Spanned<LightDef>)>,
    camera: Option<(FileId, Spanned<CameraDef>)>,
    background: Option<(FileId, Spanned<Vec3>)>,
    lighting: Option<(FileId, Spanned<String>, PathBuf)>,
    /// A file that could not be read or parsed: what it would have defined is not
    /// reported missing.
    incomplete: bool,
    /// The root file's text where it is not read from disk (an editor's unsaved text).
    root_text: Option<String>,
    /// Where files may be read.
    confine: Confine,
}

impl Resolver {
    fn error(&mut self, file: FileId, span: std::ops::Range<usize>, message: impl Into<String>, label: &str) {
        self.diags.push(
            Diagnostic::error()
                .with_message(message.into())
                .with_labels(vec![Label::primary(file, span).with_message(label)]),
        );
    }

    fn warning(
        &mut self,
        file: FileId,
        span: std::ops::Range<usize>,
        message: impl Into<String>,
        label: &str,
    ) {
        self.diags.push(
            Diagnostic::warning()
                .with_message(message.into())
                .with_labels(vec![Label::primary(file, span).with_message(label)]),
        );
    }

    /// Reads one scene file and what it includes; `from` is the include naming it.
    fn file(&mut self, path: &Path, from: Option<(FileId, std::ops::Range<usize>)>) {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if self.stack.contains(&key) || self.stack.len() >= MAX_DEPTH {
            if let Some((f, span)) = from {
                let why = if self.stack.contains(&key) {
                    "this include makes a cycle"
                } else {
                    "includes nest too deep"
                };
                self.error(f, span, format!("cannot include `{}`: {why}", path.display()), "included here");
            }
            return;
        }
        let root = if from.is_none() { self.root_text.take() } else { None };
        let read = match root {
            Some(text) => Ok(text),
            _ => self
                .confine
                .check(path)
                .and_then(|()| std::fs::read_to_string(path).map_err(|e| e.to_string())),
        };
        let text = match read {
            Ok(t) => t,
            Err(e) => {
                match from {
                    Some((f, span)) => {
                        self.error(f, span, format!("cannot read `{}`: {e}", path.display()), "included here")
                    }
                    None => self.diags.push(
                        Diagnostic::error().with_message(format!("cannot read `{}`: {e}", path.display())),
                    ),
                }
                return;
            }
        };
        let file = self.files.add(path.display().to_string(), text.clone());
        let def: FileDef = match toml::from_str(&text) {
            Ok(d) => d,
            Err(e) => {
                let span = e.span().unwrap_or(0..0);
                self.error(file, span, format!("this scene file is not valid: {}", e.message()), "here");
                self.incomplete = true;
                return;
            }
        };
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        self.stack.push(key);
        for inc in &def.include {
            self.file(&dir.join(inc.get_ref()), Some((file, inc.span())));
        }
        self.stack.pop();
        if let Some(c) = def.camera {
            if self.camera.is_some() {
                self.warning(file, c.span(), "a camera is set already (by the including file)", "ignored");
            } else {
                self.camera = Some((file, c));
            }
        }
        if let Some(b) = def.background {
            self.background.get_or_insert((file, b));
        }
        if let Some(l) = def.lighting {
            self.lighting.get_or_insert((file, l, dir.clone()));
        }
        self.lights.extend(def.light.into_iter().map(|l| (file, l)));
        for (name, m) in def.material {
            if self.materials.iter().any(|(n, ..)| *n == name) {
                self.error(
                    file,
                    m.span(),
                    format!("material `{name}` is defined twice"),
                    "a second definition",
                );
                continue;
            }
            self.materials.push((name, file, m, dir.clone()));
        }
        self.objects.extend(def.object.into_iter().map(|o| (file, o, dir.clone())));
    }

    /// Compiles (once) the program at `path` for `pass`; its diagnostics join the report.
    fn program(&mut self, path: &Path, pass: Pass, at: (FileId, std::ops::Range<usize>)) -> Option<usize> {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if let Some(&i) = self.by_path.get(&key) {
            return self.check_pass(i, pass, at);
        }
        if !path.is_file() {
            self.error(at.0, at.1, format!("cannot read `{}`: no such file", path.display()), "named here");
            return None;
        }
        if let Err(why) = self.confine.check(path) {
            self.error(at.0, at.1, format!("cannot read `{}`: {why}", path.display()), "named here");
            return None;
        }
        let mut loader =
            crate::expand::FsLoader { search: self.include.clone(), confine: self.confine.clone() };
        let c = crate::compile(&mut loader, &path.to_string_lossy());
        self.add(key, path.to_path_buf(), c, pass, at)
    }

    fn add(
        &mut self,
        key: PathBuf,
        path: PathBuf,
        c: crate::Compilation,
        pass: Pass,
        at: (FileId, std::ops::Range<usize>),
    ) -> Option<usize> {
        let failed = c.has_errors();
        let (compiled_pass, program) = (c.pass, c.program);
        if !c.diagnostics.is_empty() {
            self.reports.push((c.files, c.diagnostics));
        }
        let Some(program) = program else {
            if failed {
                self.error(at.0, at.1, format!("`{}` has errors", path.display()), "named here");
            }
            return None;
        };
        let i = self.programs.len();
        self.programs.push(SceneProgram { path, program, pass: compiled_pass });
        self.by_path.insert(key, i);
        self.check_pass(i, pass, at)
    }

    fn check_pass(&mut self, i: usize, pass: Pass, at: (FileId, std::ops::Range<usize>)) -> Option<usize> {
        let got = self.programs[i].pass;
        if got != pass {
            let name = self.programs[i].path.display().to_string();
            let label = format!("a {} program is needed here", pass.name());
            self.error(
                at.0,
                at.1,
                format!("`{name}` is a {} program (its `# pass:` line)", got.name()),
                &label,
            );
            return None;
        }
        Some(i)
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Reads the scene file at `path`, `include` naming folders to search for the files its
/// textures include.
pub fn load(path: &Path, include: &[PathBuf]) -> Loaded {
    load_with(path, include, None, Confine::default())
}

/// [`load`], with the root file's text given (where `text` is) and every file read
/// confined as `confine` says (an editor's).
pub fn load_with(path: &Path, include: &[PathBuf], text: Option<String>, confine: Confine) -> Loaded {
    let mut r = Resolver {
        files: Files::new(),
        diags: Vec::new(),
        programs: Vec::new(),
        by_path: HashMap::new(),
        reports: Vec::new(),
        include: include.to_vec(),
        stack: Vec::new(),
        materials: Vec::new(),
        objects: Vec::new(),
        lights: Vec::new(),
        camera: None,
        background: None,
        lighting: None,
        incomplete: false,
        root_text: text,
        confine,
    };
    r.file(path, None);
    let scene = resolve(&mut r);
    let failed = scene.is_none()
        || r.diags.iter().any(|d| d.severity >= codespan_reporting::diagnostic::Severity::Error);
    Loaded {
        scene: if failed { None } else { scene },
        files: r.files,
        diagnostics: r.diags,
        programs: r.reports,
    }
}

fn resolve(r: &mut Resolver) -> Option<Scene> {
    if r.files.get(0).is_err() {
        return None;
    }
    // The lighting program: the scene's, or the stdlib's Phong.
    let lighting = match r.lighting.take() {
        Some((f, name, dir)) => r.program(&dir.join(name.get_ref()), Pass::Lighting, (f, name.span())),
        None => {
            let c = crate::compile_str("phong.tc", PHONG, &[]);
            r.add(
                PathBuf::from("<stdlib>/lighting/phong.tc"),
                PathBuf::from("phong.tc"),
                c,
                Pass::Lighting,
                (0, 0..0),
            )
        }
    };
    let camera = camera(r)?;
    let background = match r.background.take() {
        Some((f, b)) if !finite(b.get_ref()) => {
            r.error(f, b.span(), "the background is not three finite numbers", "here");
            [0.0; 3]
        }
        Some((_, b)) => *b.get_ref(),
        None => [0.0; 3],
    };
    let lights = lights(r, lighting);
    let (materials, index, failed) = materials(r);
    let (objects, meshes) = objects(r, &materials, &index, &failed)?;
    let lighting = lighting?;
    Some(Scene {
        camera,
        background,
        lights,
        lighting,
        programs: std::mem::take(&mut r.programs),
        materials,
        objects,
        meshes,
    })
}

/// The scene's lights; a light beyond the lighting program's slots is a warning.
fn lights(r: &mut Resolver, lighting: Option<usize>) -> Vec<Light> {
    let mut lights = Vec::new();
    let (mut suns, mut lamps) = (0, 0);
    for (f, l) in std::mem::take(&mut r.lights) {
        let span = l.span();
        let Some(light) = light(r, f, l) else { continue };
        // Lights beyond the lighting program's slots would be left out: say so.
        if let Some(i) = lighting {
            let p = &r.programs[i].program;
            let (slot, n) = match light {
                super::Light::Directional { .. } => (format!("sun{suns}.0"), &mut suns),
                super::Light::Point { .. } => (format!("lamp{lamps}.0"), &mut lamps),
                super::Light::Ambient(_) => (String::new(), &mut 0),
            };
            *n += 1;
            if !slot.is_empty() && p.param_id(&slot).is_none() {
                let what = if slot.starts_with("sun") { "directional" } else { "point" };
                r.warning(
                    f,
                    span,
                    format!("the lighting program has no slot for another {what} light (`{slot}`)"),
                    "this light is left out",
                );
            }
        }
        lights.push(light);
    }
    lights
}

/// The scene's materials, their indices by name, and the names of those that failed (an
/// object naming one is not reported again).
fn materials(r: &mut Resolver) -> (Vec<Material>, HashMap<String, usize>, std::collections::HashSet<String>) {
    let mut materials = Vec::new();
    let mut index = HashMap::new();
    let mut failed = std::collections::HashSet::new();
    for (name, f, m, dir) in std::mem::take(&mut r.materials) {
        match material(r, &name, f, m, &dir) {
            Some(mat) => {
                index.insert(name, materials.len());
                materials.push(mat);
            }
            None => {
                failed.insert(name);
            }
        }
    }
    (materials, index, failed)
}

/// The scene's objects (each `repeat` copy one) and their meshes; `None` past the limit on
/// polygons.
fn objects(
    r: &mut Resolver,
    materials: &[Material],
    index: &HashMap<String, usize>,
    failed: &std::collections::HashSet<String>,
) -> Option<(Vec<Object>, Vec<Mesh>)> {
    let mut meshes = Vec::new();
    let mut objects = Vec::new();
    let mut total = 0u64;
    for (f, o, dir) in std::mem::take(&mut r.objects) {
        let span = o.span();
        let o = o.into_inner();
        let Some(&m) = index.get(o.material.get_ref()) else {
            if failed.contains(o.material.get_ref()) || r.incomplete {
                continue;
            }
            let known: Vec<&str> = index.keys().map(String::as_str).collect();
            let msg = format!("no material `{}`; this scene has: {}", o.material.get_ref(), known.join(", "));
            r.error(f, o.material.span(), msg, "named here");
            continue;
        };
        let Some((mesh, two_sided)) = shape(r, f, &o, span.clone(), &dir) else { continue };
        let (count, step) =
            o.repeat.as_ref().map_or(([1, 1, 1], [0.0; 3]), |rep| (rep.get_ref().count, rep.get_ref().step));
        let copies = count.iter().fold(1u64, |a, &c| a.saturating_mul(u64::from(c)));
        total = total.saturating_add(copies.saturating_mul(mesh.polygons() as u64));
        if total > MAX_POLYGONS {
            r.error(
                f,
                span,
                format!("the scene holds over {MAX_POLYGONS} polygons here"),
                "this object goes past the limit",
            );
            return None;
        }
        if !finite(&o.position) || !finite(&o.rotate) || !finite(&step) {
            r.error(f, span, "a position, rotation or step is not a finite number", "in this object");
            continue;
        }
        let scale = match o.scale {
            None => [1.0; 3],
            Some(Scale3::One(s)) => [s; 3],
            Some(Scale3::Three(s)) => s,
        };
        let shade = o.shade.as_ref().map_or([1.0, 1.0], |s| *s.get_ref());
        if !finite(&scale) || !finite(&shade) {
            r.error(f, span, "a scale or shade is not a finite number", "in this object");
            continue;
        }
        let y_range = mesh
            .positions
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |a, p| [a[0].min(p[1]), a[1].max(p[1])]);
        let mesh_index = meshes.len();
        meshes.push(mesh);
        for i in 0..count[0] {
            for j in 0..count[1] {
                for k in 0..count[2] {
                    let at = [0, 1, 2].map(|c| o.position[c] + [i, j, k][c] as f64 * step[c]);
                    objects.push(Object {
                        mesh: mesh_index,
                        position: at,
                        rotate: o.rotate,
                        scale,
                        material: m,
                        two_sided: o.two_sided.unwrap_or(two_sided) || materials[m].two_sided,
                        shade,
                        y_range,
                    });
                }
            }
        }
    }
    Some((objects, meshes))
}

fn camera(r: &mut Resolver) -> Option<Camera> {
    let Some((f, c)) = r.camera.take() else {
        if !r.incomplete {
            r.error(0, 0..0, "the scene has no camera", "add a [camera] table with a position and a target");
        }
        return None;
    };
    let c = c.into_inner();
    let mut ok = true;
    for v in [&c.position, &c.target] {
        if !finite(v.get_ref()) {
            r.error(f, v.span(), "not three finite numbers", "here");
            ok = false;
        }
    }
    let fov = *c.fov.get_ref();
    if !(1.0..=170.0).contains(&fov) {
        r.error(f, c.fov.span(), "the field of view is from 1 to 170 degrees", "here");
        ok = false;
    }
    let [w, h] = *c.size.get_ref();
    if !(1..=8192).contains(&w) || !(1..=8192).contains(&h) || u64::from(w) * u64::from(h) > MAX_PIXELS {
        let msg = format!("a scene's frame is from 1 to 8192 pixels a side and at most {MAX_PIXELS} in all");
        r.error(f, c.size.span(), msg, "here");
        ok = false;
    }
    let near = *c.near.get_ref();
    if !(near.is_finite() && near > 1e-4 && near < 1e4) {
        r.error(f, c.near.span(), "the near plane's distance is from 0.0001 to 10000", "here");
        ok = false;
    }
    if !c.time.get_ref().is_finite() || *c.fps.get_ref() == 0 {
        r.error(f, c.time.span(), "the time is a finite number and fps at least 1", "here");
        ok = false;
    }
    let mut path = Vec::new();
    for k in &c.path {
        let d = k.get_ref();
        if !finite(&d.position) || !finite(&d.target) || !d.at.is_finite() {
            r.error(f, k.span(), "a camera key's numbers are finite", "here");
            ok = false;
        }
        path.push(CameraKey { at: d.at, position: d.position, target: d.target });
    }
    path.sort_by(|a, b| a.at.total_cmp(&b.at));
    ok.then(|| Camera {
        position: *c.position.get_ref(),
        target: *c.target.get_ref(),
        fov,
        size: [w, h],
        near,
        time: *c.time.get_ref(),
        fps: *c.fps.get_ref(),
        path,
    })
}

fn light(r: &mut Resolver, f: FileId, l: Spanned<LightDef>) -> Option<Light> {
    let span = l.span();
    let l = l.into_inner();
    if !finite(&l.colour) || !l.direction.is_none_or(|d| finite(&d)) || !l.position.is_none_or(|p| finite(&p))
    {
        r.error(f, span, "a light's numbers are finite", "in this light");
        return None;
    }
    Some(match l.kind.get_ref().as_str() {
        "ambient" => Light::Ambient(l.colour),
        "directional" => match l.direction {
            Some(d) => Light::Directional { colour: l.colour, direction: d },
            None => {
                r.error(f, span, "a directional light needs a `direction`", "in this light");
                return None;
            }
        },
        "point" => match l.position {
            Some(p) => Light::Point { colour: l.colour, position: p },
            None => {
                r.error(f, span, "a point light needs a `position`", "in this light");
                return None;
            }
        },
        other => {
            r.error(
                f,
                l.kind.span(),
                format!("no light kind `{other}`; choose ambient, directional or point"),
                "here",
            );
            return None;
        }
    })
}

fn material(
    r: &mut Resolver,
    name: &str,
    f: FileId,
    m: Spanned<MaterialDef>,
    dir: &Path,
) -> Option<Material> {
    let span = m.span();
    let m = m.into_inner();
    let program = match &m.texture {
        Some(t) => r.program(&dir.join(t.get_ref()), Pass::Texture, (f, t.span()))?,
        None => {
            r.error(f, span, format!("material `{name}` names no texture"), "add `texture = \"FILE.tc\"`");
            return None;
        }
    };
    let p = &r.programs[program].program;
    let mut params = p.default_params();
    let mut ok = true;
    let mut errors = Vec::new();
    for (key, value) in &m.set {
        match p.param_id(key.get_ref()) {
            Some(id) => match fixed(*value.get_ref()) {
                Some(raw) => params[tcir::EntityRef::index(id)] = raw,
                None => errors.push((value.span(), "not a number of the s15.16 format".to_string(), "here")),
            },
            None => {
                let names: Vec<&str> = p.params.values().map(|p| p.name.as_str()).collect();
                let shown = if names.len() > 12 {
                    format!("{}, …", names[..12].join(", "))
                } else {
                    names.join(", ")
                };
                errors.push((
                    key.span(),
                    format!(
                        "`{}` has no parameter `{}`; it has {shown}",
                        r.programs[program].path.display(),
                        key.get_ref()
                    ),
                    "set here",
                ));
            }
        }
    }
    for (span, msg, label) in errors {
        r.error(f, span, msg, label);
        ok = false;
    }
    let mapping = match m.mapping.as_ref().map(|s| s.get_ref().as_str()) {
        None | Some("mesh") => Mapping::Mesh,
        Some("planar-xy") => Mapping::Planar(0, 1),
        Some("planar-xz") => Mapping::Planar(0, 2),
        Some("planar-zy") => Mapping::Planar(2, 1),
        Some("cylindrical") => Mapping::Cylindrical,
        Some("spherical") => Mapping::Spherical,
        Some(other) => {
            let at = m.mapping.as_ref().map_or(span.clone(), |s| s.span());
            r.error(f, at, format!("no mapping `{other}`; choose mesh, planar-xy, planar-xz, planar-zy, cylindrical or spherical"), "here");
            return None;
        }
    };
    let uv_scale = match m.uv_scale.as_ref().map(|s| *s.get_ref()) {
        None => [1.0, 1.0],
        Some(Scale2::One(s)) => [s, s],
        Some(Scale2::Two(s)) => s,
    };
    if !finite(&uv_scale) || !finite(&m.uv_offset) || !finite(m.colour.get_ref()) {
        r.error(f, span, "a uv-scale, uv-offset or colour is not a finite number", "in this material");
        return None;
    }
    if *m.layer.get_ref() > 8 {
        r.error(f, m.layer.span(), "a layer is from 0 (opaque) to 8", "here");
        return None;
    }
    ok.then(|| Material {
        name: name.to_string(),
        program,
        params,
        layer: *m.layer.get_ref(),
        two_sided: m.two_sided,
        lit: m.lit,
        colour: *m.colour.get_ref(),
        mapping,
        uv_scale,
        uv_offset: m.uv_offset,
    })
}

/// A value in the registers' format, rounded to nearest; `None` outside it.
fn fixed(v: f64) -> Option<i64> {
    let raw = (v * 65536.0).round();
    (raw.is_finite() && raw >= i32::MIN as f64 && raw <= i32::MAX as f64).then_some(raw as i64)
}

/// The object's mesh, and whether the shape is open (drawn from both sides by default).
fn shape(
    r: &mut Resolver,
    f: FileId,
    o: &ObjectDef,
    span: std::ops::Range<usize>,
    dir: &Path,
) -> Option<(Mesh, bool)> {
    let nums = |v: &Option<Spanned<Vec<f64>>>,
                n: usize,
                default: &[f64]|
     -> Result<Vec<f64>, std::ops::Range<usize>> {
        match v {
            None => Ok(default.to_vec()),
            Some(s)
                if s.get_ref().len() == n
                    && s.get_ref().iter().all(|x| x.is_finite() && *x > 0.0 && *x < 1e6) =>
            {
                Ok(s.get_ref().clone())
            }
            Some(s) => Err(s.span()),
        }
    };
    let positive = |v: &Option<Spanned<f64>>, default: f64| -> Result<f64, std::ops::Range<usize>> {
        match v {
            None => Ok(default),
            Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 && *s.get_ref() < 1e6 => {
                Ok(*s.get_ref())
            }
            Some(s) => Err(s.span()),
        }
    };
    // Segment counts within range, and their polygons (a box's six faces of n² each)
    // within the scene's limit before anything is built.
    let is_box = o.shape.as_ref().is_some_and(|s| s.get_ref() == "box");
    let polygons = |v: &[u32]| {
        let p: u64 = v.iter().map(|&k| u64::from(k)).product();
        if is_box {
            6 * p * p
        } else {
            p
        }
    };
    let segs = |n: usize, default: &[u32]| -> Result<Vec<u32>, std::ops::Range<usize>> {
        match &o.segments {
            None => Ok(default.to_vec()),
            Some(s)
                if s.get_ref().len() == n
                    && s.get_ref().iter().all(|&k| (1..=2048).contains(&k))
                    && polygons(s.get_ref()) <= MAX_POLYGONS =>
            {
                Ok(s.get_ref().clone())
            }
            Some(s) => Err(s.span()),
        }
    };
    let built = match (&o.shape, &o.mesh) {
        (Some(_), Some(m)) => {
            r.error(f, m.span(), "an object is a `shape` or a `mesh`, not both", "here");
            return None;
        }
        (None, None) => {
            r.error(f, span, "an object needs a `shape` or a `mesh`", "in this object");
            return None;
        }
        (None, Some(m)) => {
            let path = dir.join(m.get_ref());
            return match r.confine.check(&path).and_then(|()| mesh::obj(&path)) {
                Ok(mesh) => Some((mesh, false)),
                Err(e) => {
                    r.error(
                        f,
                        m.span(),
                        format!("cannot read the mesh `{}`: {e}", path.display()),
                        "named here",
                    );
                    None
                }
            };
        }
        (Some(s), None) => match s.get_ref().as_str() {
            "quad" => nums(&o.size, 2, &[1.0, 1.0])
                .and_then(|v| segs(2, &[1, 1]).map(|s| (mesh::quad(v[0], v[1], [s[0], s[1]]), false))),
            "box" => nums(&o.size, 3, &[1.0, 1.0, 1.0])
                .and_then(|v| segs(1, &[1]).map(|s| (mesh::cuboid([v[0], v[1], v[2]], s[0]), false))),
            "sphere" => positive(&o.radius, 1.0).and_then(|rad| {
                segs(2, &[24, 12]).map(|s| (mesh::sphere(rad, [s[0].max(3), s[1].max(2)]), false))
            }),
            "cylinder" => positive(&o.radius, 0.5).and_then(|rad| {
                positive(&o.height, 1.0)
                    .and_then(|h| segs(1, &[24]).map(|s| (mesh::cylinder(rad, h, s[0].max(3)), false)))
            }),
            "terrain" => nums(&o.size, 2, &[100.0, 100.0]).and_then(|v| {
                let h = match &o.height {
                    Some(s) if s.get_ref().is_finite() && s.get_ref().abs() < 1e6 => Ok(*s.get_ref()),
                    Some(s) => Err(s.span()),
                    None => Ok(2.0),
                };
                h.and_then(|h| {
                    segs(2, &[64, 64]).map(|s| (mesh::terrain([v[0], v[1]], [s[0], s[1]], h), false))
                })
            }),
            "teapot" => segs(1, &[24]).map(|s| (mesh::teapot(s[0].max(4)), true)),
            other => {
                let msg =
                    format!("no shape `{other}`; choose quad, box, sphere, cylinder, terrain or teapot");
                r.error(f, s.span(), msg, "here");
                return None;
            }
        },
    };
    match built {
        Ok(m) => Some(m),
        Err(at) => {
            r.error(
                f,
                at,
                format!(
                    "this size, radius, height or segment count is out of range for the shape \
                     (sizes positive and under 10^6, segments 1 to 2048, at most {MAX_POLYGONS} polygons)"
                ),
                "here",
            );
            None
        }
    }
}
