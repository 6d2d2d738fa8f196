//! A scene file in the editor: the page's text read as the scene (its includes, programs
//! and meshes from disk, inside the session's folders), each program compiled once while
//! its code is the same, and the frame rendered from a camera the user orbits.

use crate::diag::Files;
use crate::driver::engines::{self, Kind};
use crate::driver::lsp::text::{Encoding, Lines};
use crate::expand::Confine;
use crate::scene::{self, Scene, Shot};
use codespan_reporting::diagnostic::{Diagnostic, LabelStyle, Severity};
use codespan_reporting::files::Files as _;
use serde_json::{json, Value as Json};
use std::path::{Path, PathBuf};
use tcir::engine::Engine;
use tcir::Verified;

/// The camera as the user moved it: turned about its target (radians; up is +y) and
/// moved nearer or farther (a factor of its distance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    pub yaw: f64,
    pub pitch: f64,
    pub zoom: f64,
}

impl Default for Orbit {
    fn default() -> Orbit {
        Orbit { yaw: 0.0, pitch: 0.0, zoom: 1.0 }
    }
}

/// One compiled program of the scene.
struct Compiled {
    path: PathBuf,
    program: Verified,
    engine: Box<dyn Engine>,
}

/// The scene being edited.
#[derive(Default)]
pub struct SceneView {
    scene: Option<Scene>,
    compiled: Vec<Compiled>,
    pub orbit: Orbit,
    /// The memory each frame is made in, kept for the next.
    buffers: scene::Buffers,
}

impl std::fmt::Debug for SceneView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneView")
            .field("programs", &self.compiled.len())
            .field("orbit", &self.orbit)
            .finish()
    }
}

/// What reading the scene's text came to.
pub struct Read {
    /// `compiled`, `patched` (no program compiled: the same code) or `errors`.
    pub status: &'static str,
    /// Programs compiled.
    pub compiles: u32,
    /// The diagnostics, placed in the root file as the page shows them.
    pub diagnostics: Vec<Json>,
}

impl SceneView {
    /// Reads the scene from `text` (the file at `path`), compiling the programs whose code
    /// changed.
    pub fn read(
        &mut self,
        path: &Path,
        text: &str,
        include: &[PathBuf],
        confine: Confine,
        kind: Kind,
    ) -> Read {
        let loaded = scene::load_with(path, include, Some(text.to_string()), confine);
        let mut diagnostics = place(&loaded.files, &loaded.diagnostics, text, true);
        for (files, diags) in &loaded.programs {
            diagnostics.extend(place(files, diags, text, false));
        }
        let Some(scene) = loaded.scene else {
            self.scene = None;
            return Read { status: "errors", compiles: 0, diagnostics };
        };
        let mut compiles = 0;
        let mut compiled = Vec::new();
        for p in &scene.programs {
            let old = self
                .compiled
                .iter()
                .position(|c| c.path == p.path && super::session::same_code(&c.program, &p.program));
            match old {
                Some(i) => {
                    let mut c = self.compiled.swap_remove(i);
                    c.program = p.program.clone();
                    compiled.push(c);
                }
                None => match engines::build(kind, &p.program) {
                    Ok(engine) => {
                        compiles += 1;
                        compiled.push(Compiled { path: p.path.clone(), program: p.program.clone(), engine });
                    }
                    Err(e) => {
                        diagnostics.push(json!({
                            "line": 0, "col": 0, "endLine": 0, "endCol": 0, "severity": "error",
                            "message": format!("{}: {e}", p.path.display()),
                        }));
                        self.scene = None;
                        return Read { status: "errors", compiles, diagnostics };
                    }
                },
            }
        }
        self.compiled = compiled;
        self.scene = Some(scene);
        Read { status: if compiles > 0 { "compiled" } else { "patched" }, compiles, diagnostics }
    }

    /// Whether the scene moves by itself: its camera has a path, or a program reads Time.
    pub fn animated(&self) -> bool {
        self.scene.as_ref().is_some_and(|s| {
            !s.camera.path.is_empty() || s.programs.iter().any(|p| p.program.input_id("Time").is_some())
        })
    }

    /// The size of the scene's frame, where the user gave none: its camera's, at most
    /// 640 wide.
    pub fn size(&self) -> Option<(u32, u32)> {
        let [w, h] = self.scene.as_ref()?.camera.size;
        let scale = (640.0 / f64::from(w)).min(1.0);
        Some((((f64::from(w) * scale) as u32).max(1), ((f64::from(h) * scale) as u32).max(1)))
    }

    /// The frame at `time` (seconds; the camera's own time where none), RGBA.
    pub fn render(&mut self, size: (u32, u32), time: Option<f64>, kind: Kind) -> Result<Vec<u8>, String> {
        let Some(scene) = self.scene.as_mut() else { return Err("the scene has errors".into()) };
        let time = time.unwrap_or(scene.camera.time);
        let original = scene.camera.clone();
        let (position, target) = scene.camera.at(time);
        scene.camera.position = orbit(position, target, self.orbit);
        scene.camera.target = target;
        scene.camera.path.clear();
        let engines: Vec<&dyn Engine> = self.compiled.iter().map(|c| c.engine.as_ref()).collect();
        let shot = Shot { time, size: [size.0, size.1] };
        let options = crate::driver::scene::options(kind);
        let frame = scene::render_in(scene, &engines, &shot, &options, &mut self.buffers);
        scene.camera = original;
        let frame = frame.map_err(|e| e.to_string())?;
        let rgba = frame.rgb.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
        self.buffers.recycle(frame);
        Ok(rgba)
    }
}

/// The camera's position turned about `target` by the orbit (the very position where it
/// is not turned, so that the frame is the one `tcasm render` gives).
fn orbit(position: [f64; 3], target: [f64; 3], o: Orbit) -> [f64; 3] {
    if o == Orbit::default() {
        return position;
    }
    let d = [0, 1, 2].map(|i| position[i] - target[i]);
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if r <= 0.0 || !r.is_finite() {
        return position;
    }
    let azimuth = d[0].atan2(d[2]) + o.yaw;
    let limit = 85f64.to_radians();
    let elevation = ((d[1] / r).asin() + o.pitch).clamp(-limit, limit);
    let r = r * o.zoom.clamp(0.05, 20.0);
    [
        target[0] + r * elevation.cos() * azimuth.sin(),
        target[1] + r * elevation.sin(),
        target[2] + r * elevation.cos() * azimuth.cos(),
    ]
}

/// Diagnostics as the page places them: in the root file (file 0 of `files`, whose text
/// is `text`) where `root` and a label is there; the others at the top, their place in
/// their message.
fn place(files: &Files, diags: &[Diagnostic<usize>], text: &str, root: bool) -> Vec<Json> {
    let lines = Lines::new(text, Encoding::Utf16);
    diags
        .iter()
        .map(|d| {
            let primary = d.labels.iter().find(|l| l.style == LabelStyle::Primary).or(d.labels.first());
            let severity = match d.severity {
                Severity::Bug | Severity::Error => "error",
                Severity::Warning => "warning",
                _ => "note",
            };
            let mut message = d.message.clone();
            let mut range = lines.range(&(0..0));
            match primary {
                Some(l) if root && l.file_id == 0 => {
                    range = lines.range(&l.range);
                    if !l.message.is_empty() {
                        message.push_str(&format!(": {}", l.message));
                    }
                }
                Some(l) => {
                    let name = files.name(l.file_id).map(|n| n.to_string()).unwrap_or_default();
                    let line = files.line_index(l.file_id, l.range.start).map_or(0, |i| i + 1);
                    message = format!("{name}:{line}: {message}");
                }
                None => {}
            }
            json!({
                "line": range.start.line, "col": range.start.character,
                "endLine": range.end.line, "endCol": range.end.character,
                "severity": severity, "message": message,
            })
        })
        .collect()
}
