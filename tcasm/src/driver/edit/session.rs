//! One page's editing session, with no networking in it: the text the page holds, the
//! program it compiled to, the picture, and the file on disk. The server feeds it the
//! page's messages one at a time and sends back what it returns.
//!
//! An edit that changes only the values of literal parameters (a scrubbed literal) keeps
//! the compiled engine and passes the new values: the front end runs again (a few
//! milliseconds), and where the program's code is the same as the one compiled, nothing is
//! compiled. Any other edit compiles again, the native backend's quick tier first.

use super::files::{self, Disk};
use super::scene_view::{Orbit, SceneView};
use crate::diag::FileId;
use crate::driver::engines::{self, Kind};
use crate::driver::lsp::convert;
use crate::driver::lsp::text::{Encoding, Lines};
use crate::expand::{Confine, FsLoader, LoadError, Loaded, Loader};
use crate::ide::{Analysis, ROOT};
use crate::render::{shade_rgba8, surface_words, Surface, View};
use serde_json::{json, Value as Json};
use std::path::{Path, PathBuf};
use std::time::Instant;
use tcir::engine::Engine;
use tcir::{Program, Verified};

/// What the session sends the page.
#[derive(Debug)]
pub enum Out {
    /// A JSON message.
    Json(Json),
    /// A picture: a header of five little-endian `u32`s (the sequence number of the last
    /// message it reflects, width, height, the microseconds it took to render, and its
    /// form), then the pixels: in form 0 all of them, RGBA, 8 bits a channel; in form 1 the
    /// changes from the last picture sent, as runs of `u32`s: pixels unchanged, then a
    /// count of changed pixels and their values (see [`delta`]); in form 2 all of them,
    /// RGB, where every pixel is opaque.
    Frame(Vec<u8>),
}

/// The program a session runs, compiled.
struct Built {
    program: Verified,
    engine: Box<dyn Engine>,
    params: Vec<i64>,
    view: View,
    /// Each line's costs (its values' bits, its Pixel-Planes cycles), which depend on the
    /// code alone: computed when it compiles, kept while only parameters change.
    hints: Vec<Json>,
}

impl std::fmt::Debug for Built {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Built").field("engine", &self.engine.name()).finish()
    }
}

/// What a picture's input columns depend on: the surface and the program's inputs.
type ColumnsKey = (Surface, Vec<String>);

/// How a session was started.
#[derive(Clone, Debug)]
pub struct Config {
    /// The file edited, as the user named it.
    pub file: PathBuf,
    /// Folders to search for included files (after the file's own).
    pub include: Vec<PathBuf>,
    /// The picture's size; for a scene, where none is given, its camera's (at most 640
    /// wide).
    pub size: Option<(u32, u32)>,
    /// What renders the picture.
    pub engine: Kind,
}

impl Config {
    /// Where the session may read: the edited file's folder and the include folders.
    pub fn confine(&self) -> Confine {
        let folder = self.file.parent().map(Path::to_path_buf).unwrap_or_default();
        let folders: Vec<PathBuf> = std::iter::once(folder).chain(self.include.iter().cloned()).collect();
        Confine::to(&folders)
    }
}

/// One page's session.
#[derive(Debug)]
pub struct Session {
    config: Config,
    /// The text the page holds.
    text: String,
    /// The file's text as last read or written, and its version: a number this session
    /// gives each text it finds on disk, which a save names as the one it replaces.
    disk: Disk,
    disk_version: u32,
    built: Option<Built>,
    /// The Time input of the picture, raw s15.16, where the page sets it.
    time: Option<i64>,
    /// The sequence number of the page's last message.
    seq: u32,
    /// Compilations and parameter patches so far (the page shows them; tests count them).
    compiles: u32,
    patches: u32,
    /// Where the session may read (the folders canonicalized once, at the start).
    confine: Confine,
    /// The edited file's key for the front end (its canonical path).
    root_key: String,
    /// What the last analysis sent said of the text (its diagnostics, hints and
    /// parameters): an analysis that says the same is sent as `same` (a scrub's).
    said: Option<Json>,
    /// The last picture sent, RGBA, for sending the next as its changes.
    shown: Vec<u8>,
    /// The picture's input columns, and the surface and inputs they are for.
    columns: Option<(ColumnsKey, Vec<Vec<u32>>)>,
    /// Where the file is a scene: the scene.
    scene: Option<SceneView>,
}

impl Session {
    /// A session on the file's text as it is on disk.
    pub fn open(config: Config) -> Result<Session, String> {
        let disk = files::read(&config.file)?;
        let text = disk.text.clone();
        let scene = crate::driver::scene::is_scene(&config.file).then(SceneView::default);
        let confine = config.confine();
        let root_key = std::fs::canonicalize(&config.file).unwrap_or_else(|_| config.file.clone());
        Ok(Session {
            root_key: root_key.to_string_lossy().into_owned(),
            confine,
            config,
            text,
            disk,
            disk_version: 1,
            built: None,
            time: None,
            seq: 0,
            compiles: 0,
            patches: 0,
            columns: None,
            said: None,
            shown: Vec::new(),
            scene,
        })
    }

    /// The first messages: the file's text, then its analysis and picture.
    pub fn hello(&mut self) -> Vec<Out> {
        let mut out = vec![Out::Json(json!({
            "type": "hello",
            "file": self.config.file.display().to_string(),
            "text": self.text,
            "engine": self.config.engine.name(),
            "scene": self.scene.is_some(),
            "disk": self.disk_version,
        }))];
        out.extend(self.update(true));
        out
    }

    /// Handles one message of the page.
    pub fn handle(&mut self, message: &Json) -> Result<Vec<Out>, String> {
        let kind = message.get("type").and_then(Json::as_str).ok_or("a message needs a string `type`")?;
        if let Some(seq) = message.get("seq") {
            self.seq = seq.as_u64().and_then(|s| u32::try_from(s).ok()).ok_or("`seq` must be a u32")?;
        }
        let text =
            || message.get("text").and_then(Json::as_str).ok_or(format!("`{kind}` needs a string `text`"));
        match kind {
            "edit" => {
                self.text = text()?.to_string();
                Ok(self.update(false))
            }
            "time" => {
                let seconds =
                    message.get("seconds").and_then(Json::as_f64).ok_or("`time` needs `seconds`")?;
                if !(0.0..32768.0).contains(&seconds) {
                    return Err("`seconds` must be from 0 to 32767".into());
                }
                self.time = Some((seconds * 65536.0) as i64);
                Ok(self.frame().into_iter().collect())
            }
            "orbit" => {
                let view = self.scene.as_mut().ok_or("`orbit` is for a scene")?;
                let number = |k: &str| message.get(k).and_then(Json::as_f64).filter(|v| v.is_finite());
                let (yaw, pitch, zoom) = (number("yaw"), number("pitch"), number("zoom"));
                let (Some(yaw), Some(pitch), Some(zoom)) = (yaw, pitch, zoom) else {
                    return Err("`orbit` needs finite `yaw`, `pitch` and `zoom`".into());
                };
                view.orbit = Orbit { yaw, pitch, zoom: zoom.clamp(0.05, 20.0) };
                Ok(self.frame().into_iter().collect())
            }
            "save" => {
                let force = message.get("force").and_then(Json::as_bool).unwrap_or(false);
                let base =
                    message.get("base").and_then(Json::as_u64).ok_or("`save` needs the `base` version")?;
                self.text = text()?.to_string();
                Ok(vec![self.save(base, force)])
            }
            "revert" => {
                self.found(files::read(&self.config.file)?);
                self.text = self.disk.text.clone();
                let mut out = vec![self.disk_message(false)];
                out.extend(self.update(false));
                Ok(out)
            }
            _ => Err(format!("unknown message type `{kind}`")),
        }
    }

    /// The file changed on disk (another editor saved it): where the page has no unsaved
    /// edits, it takes the new text; otherwise it is told of the conflict and nothing is
    /// overwritten.
    pub fn disk_changed(&mut self) -> Vec<Out> {
        let Ok(now) = files::read(&self.config.file) else { return Vec::new() };
        if now.text == self.disk.text {
            return Vec::new();
        }
        let unsaved = self.text != self.disk.text;
        self.found(now);
        if unsaved {
            return vec![self.disk_message(true)];
        }
        self.text = self.disk.text.clone();
        let mut out = vec![self.disk_message(false)];
        out.extend(self.update(false));
        out
    }

    /// A text found on disk, the next version where it is new.
    fn found(&mut self, disk: Disk) {
        if disk != self.disk {
            self.disk = disk;
            self.disk_version += 1;
        }
    }

    /// The disk's text for the page: to take, or (`conflict`) to decide on.
    fn disk_message(&self, conflict: bool) -> Out {
        Out::Json(
            json!({ "type": "disk", "text": self.disk.text, "disk": self.disk_version, "conflict": conflict }),
        )
    }

    /// Writes the page's text to the file, atomically, unless the disk holds another text
    /// than version `base`, the one the page last agreed with (then `force` is needed).
    fn save(&mut self, base: u64, force: bool) -> Out {
        if let Ok(now) = files::read(&self.config.file) {
            self.found(now);
        }
        if !force && base != u64::from(self.disk_version) {
            return Out::Json(
                json!({ "type": "conflict", "reason": "the file changed on disk since the page last loaded it" }),
            );
        }
        match files::write_atomically(&self.config.file, &self.text) {
            Ok(()) => {
                self.found(Disk { text: self.text.clone() });
                Out::Json(json!({ "type": "saved", "seq": self.seq, "disk": self.disk_version }))
            }
            Err(reason) => Out::Json(json!({ "type": "error", "reason": reason })),
        }
    }

    /// Analyses the text; compiles where its code changed, patches the parameters where
    /// only their values did; renders.
    fn update(&mut self, first: bool) -> Vec<Out> {
        if self.scene.is_some() {
            return self.update_scene();
        }
        let mut loader = Confined {
            text: &self.text,
            key: &self.root_key,
            fs: FsLoader { search: self.config.include.clone(), confine: self.confine.clone() },
        };
        let root = self.config.file.to_string_lossy().into_owned();
        let analysis = Analysis::new(&mut loader, &root);
        let mut status = "errors";
        let mut costs = None;
        if let Some(program) = &analysis.compilation.program {
            let view = analysis.compilation.view;
            match &mut self.built {
                Some(b) if !first && same_code(&b.program, program) => {
                    b.params = program.default_params();
                    b.program = program.clone();
                    b.view = view;
                    self.patches += 1;
                    status = "patched";
                }
                _ => match engines::build(self.config.engine, program) {
                    Ok(engine) => {
                        let params = program.default_params();
                        // The Pixel-Planes cycles by source span: each line's hint and the
                        // texture's total, from one compilation by the IGC backend.
                        #[cfg(feature = "pp5")]
                        let cycles = crate::driver::lsp::cost::cycles(&analysis);
                        #[cfg(not(feature = "pp5"))]
                        let cycles = Vec::new();
                        let lines = Lines::new(analysis.text(ROOT), Encoding::Utf16);
                        let hints = hints(&analysis, &lines, &cycles);
                        costs = Some(costs_message(&cycles));
                        self.built = Some(Built { program: program.clone(), engine, params, view, hints });
                        self.compiles += 1;
                        status = "compiled";
                    }
                    Err(e) => {
                        self.built = None;
                        return vec![Out::Json(json!({ "type": "error", "reason": e.to_string() }))];
                    }
                },
            }
        }
        // The picture first: what a scrub waits for.
        let mut out: Vec<Out> =
            if status != "errors" { self.frame().into_iter().collect() } else { Vec::new() };
        out.push(Out::Json(self.analysis_message(&analysis, status)));
        out.extend(costs.map(Out::Json));
        out
    }

    /// [`Session::update`] for a scene file.
    fn update_scene(&mut self) -> Vec<Out> {
        let Some(view) = self.scene.as_mut() else { return Vec::new() };
        let read = view.read(
            &self.config.file,
            &self.text,
            &self.config.include,
            self.confine.clone(),
            self.config.engine,
        );
        self.compiles += read.compiles;
        if read.status == "patched" {
            self.patches += 1;
        }
        let animated = view.animated();
        let mut out: Vec<Out> =
            if read.status != "errors" { self.frame().into_iter().collect() } else { Vec::new() };
        let said =
            json!({ "diagnostics": read.diagnostics, "hints": [], "params": [], "animated": animated });
        out.push(Out::Json(self.say(read.status, said)));
        out
    }

    /// An analysis message: the counts, and what it says of the text unless that is what
    /// the last one said.
    fn say(&mut self, status: &str, said: Json) -> Json {
        let mut message = json!({
            "type": "analysis",
            "seq": self.seq,
            "status": status,
            "compiles": self.compiles,
            "patches": self.patches,
        });
        if self.said.as_ref() == Some(&said) {
            message["same"] = json!(true);
        } else if let (Json::Object(m), Json::Object(s)) = (&mut message, &said) {
            m.extend(s.clone());
            self.said = Some(said);
        }
        message
    }

    /// The analysis as the page shows it: diagnostics, each line's costs, and the
    /// literals that are parameters (which scrub without recompiling).
    fn analysis_message(&mut self, a: &Analysis, status: &str) -> Json {
        let lines = Lines::new(a.text(ROOT), Encoding::Utf16);
        let diagnostics: Vec<Json> = convert::diagnostics(a, Encoding::Utf16)
            .into_iter()
            .map(|d| {
                let severity = match d.severity {
                    Some(lsp_types::DiagnosticSeverity::ERROR) => "error",
                    Some(lsp_types::DiagnosticSeverity::WARNING) => "warning",
                    _ => "note",
                };
                json!({
                    "line": d.range.start.line, "col": d.range.start.character,
                    "endLine": d.range.end.line, "endCol": d.range.end.character,
                    "severity": severity, "message": d.message,
                })
            })
            .collect();
        let mut params = Vec::new();
        if let Some(p) = &a.compilation.program {
            for (id, param) in p.params.iter() {
                for span in &p.debug.params[id] {
                    if span.file as FileId != ROOT {
                        continue;
                    }
                    let r = lines.range(&(span.start as usize..span.end as usize));
                    params.push(json!({
                        "name": param.name, "line": r.start.line, "col": r.start.character,
                        "endCol": r.end.character,
                    }));
                }
            }
        }
        let said = json!({
            "diagnostics": diagnostics,
            "hints": self.built.as_ref().filter(|_| a.compilation.program.is_some()).map_or(&[][..], |b| &b.hints),
            "params": params,
            "animated": a.compilation.program.as_ref().is_some_and(|p| p.input_id("Time").is_some()),
        });
        self.say(status, said)
    }

    /// The picture of the compiled program at the page's time, with how long the engine
    /// took.
    fn frame(&mut self) -> Option<Out> {
        let start = Instant::now();
        let rendered = match self.scene.as_mut() {
            Some(view) => {
                let size = self.config.size.or(view.size())?;
                let time = self.time.map(|t| t as f64 / 65536.0);
                view.render(size, time, self.config.engine).map(|rgba| (size, rgba))
            }
            None => self.texture_frame(),
        };
        let ((w, h), image) = match rendered {
            Ok(r) => r,
            Err(reason) => return Some(Out::Json(json!({ "type": "error", "reason": reason }))),
        };
        let changes = (self.shown.len() == image.len()).then(|| delta(&self.shown, &image));
        let opaque = image.chunks_exact(4).all(|p| p[3] == 255);
        let (form, body): (u32, Option<Vec<u8>>) = match changes {
            Some(d) if d.len() < image.len() * 3 / 4 || (!opaque && d.len() < image.len()) => (1, Some(d)),
            _ if opaque => (2, Some(image.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect())),
            _ => (0, None),
        };
        let body = body.as_deref().unwrap_or(&image);
        let micros = start.elapsed().as_micros().min(u32::MAX as u128) as u32;
        let mut bytes = Vec::with_capacity(20 + body.len());
        for word in [self.seq, w, h, micros, form] {
            bytes.extend_from_slice(&word.to_le_bytes());
        }
        bytes.extend_from_slice(body);
        self.shown = image;
        Some(Out::Frame(bytes))
    }

    /// The texture's picture, RGBA, and its size.
    fn texture_frame(&mut self) -> Result<((u32, u32), Vec<u8>), String> {
        let b = self.built.as_ref().ok_or("the texture has errors")?;
        let (w, h) = self.config.size.unwrap_or((512, 512));
        let mut surface = b.view.surface(w, h);
        if let Some(t) = self.time {
            surface.time = t;
        }
        let key = (surface, b.program.inputs.values().map(|i| i.name.clone()).collect::<Vec<_>>());
        let columns = match self.columns.take() {
            Some((k, cols)) if k == key => cols,
            _ => surface_words(&b.program, &surface),
        };
        let image = shade_rgba8(b.engine.as_ref(), &b.params, &columns);
        self.columns = Some((key, columns));
        Ok(((w, h), image.map_err(|e| e.to_string())?))
    }
}

/// The changes from picture `old` to `new` (RGBA, the same size): runs of `u32`s, each
/// the number of pixels unchanged, the number changed, then those pixels. A run of changes
/// ends at eight unchanged pixels (fewer are sent as changes, cheaper than a new run).
fn delta(old: &[u8], new: &[u8]) -> Vec<u8> {
    let same = |i: usize| old[i * 4..i * 4 + 4] == new[i * 4..i * 4 + 4];
    let n = new.len() / 4;
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        let start = i;
        while i < n && same(i) {
            i += 1;
        }
        let skip = i - start;
        let from = i;
        let mut unchanged = 0;
        while i < n && unchanged < 8 {
            unchanged = if same(i) { unchanged + 1 } else { 0 };
            i += 1;
        }
        if unchanged == 8 {
            i -= 8;
        }
        out.extend_from_slice(&(skip as u32).to_le_bytes());
        out.extend_from_slice(&((i - from) as u32).to_le_bytes());
        out.extend_from_slice(&new[from * 4..i * 4]);
    }
    out
}

/// Whether two programs have the same code: the same instructions, inputs, outputs and
/// parameters, whatever the parameters' values.
pub(super) fn same_code(a: &Program, b: &Program) -> bool {
    a.name == b.name
        && a.inputs == b.inputs
        && a.insts == b.insts
        && a.outputs == b.outputs
        && a.params.len() == b.params.len()
        && a.params.values().zip(b.params.values()).all(|(x, y)| x.name == y.name && x.ty == y.ty)
}

/// Each line's costs, as the language server's inlay hints give them: the bits of the
/// values it writes and, where the Pixel-Planes backend is built, its cycles.
fn hints(a: &Analysis, lines: &Lines, cycles: &[(tcir::debug::SourceSpan, u64)]) -> Vec<Json> {
    a.hints(ROOT, cycles)
        .into_iter()
        .map(|h| json!({ "line": lines.position(h.at).line, "text": h.text }))
        .collect()
}

/// What the texture costs: its cycles a pass on Pixel-Planes 5 and the frame rate of a
/// 640×512 frame on the paper's 12 Renderers.
/// (`cycles`: by source span; none where the Pixel-Planes backend is not built or the
/// program does not fit the machine.)
fn costs_message(cycles: &[(tcir::debug::SourceSpan, u64)]) -> Json {
    let cycles: u64 = cycles.iter().map(|(_, c)| c).sum();
    if cycles == 0 {
        return json!({ "type": "costs", "cycles": null, "fps": null });
    }
    // 640×512 is 5×4 regions of 128×128; 12 Renderers take 2 each, in turn.
    let passes = 20u64.div_ceil(12);
    let seconds = (cycles * passes) as f64 / 40e6;
    json!({ "type": "costs", "cycles": cycles, "fps": 1.0 / seconds })
}

/// Loads the edited file from the page's text and its includes from disk, inside the
/// folders the session may read.
struct Confined<'s> {
    text: &'s str,
    key: &'s str,
    fs: FsLoader,
}

impl Loader for Confined<'_> {
    fn load(&mut self, from: Option<&str>, name: &str) -> Result<Loaded, LoadError> {
        match from {
            None => {
                Ok(Loaded { key: self.key.to_string(), shown: name.to_string(), text: self.text.to_string() })
            }
            Some(_) => self.fs.load(from, name),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session on a copy of `text` as `t.tc` in a fresh folder, rendering 8×8 with the
    /// interpreter.
    fn session(name: &str, text: &str) -> (Session, PathBuf) {
        let dir = std::env::temp_dir().join(format!("tcasm-session-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        let file = dir.join("t.tc");
        std::fs::write(&file, text).expect("written");
        let config =
            Config { file: file.clone(), include: Vec::new(), size: Some((8, 8)), engine: Kind::Interp };
        (Session::open(config).expect("opened"), dir)
    }

    fn handle(s: &mut Session, message: Json) -> Vec<Out> {
        s.handle(&message).expect("handled")
    }

    fn analysis(outs: &[Out]) -> &Json {
        outs.iter()
            .find_map(|o| match o {
                Out::Json(j) if j["type"] == "analysis" => Some(j),
                _ => None,
            })
            .expect("an analysis")
    }

    /// The picture of the frame in `outs`, RGBA, `before` the picture the page showed.
    fn frame(outs: &[Out], before: &[u8]) -> Vec<u8> {
        let f = outs
            .iter()
            .find_map(|o| match o {
                Out::Frame(f) => Some(f),
                _ => None,
            })
            .expect("a frame");
        let body = &f[20..];
        match f[16] {
            0 => body.to_vec(),
            1 => apply(before, body),
            _ => body.chunks(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect(),
        }
    }

    const TEXT: &str = "param k = 0.25\nmul D_Red, U; k\nfnoise D_Green, U, V, D; 2, 2, 0.5\n";

    #[test]
    fn an_edit_to_a_parameter_patches_it_and_one_to_the_code_compiles() {
        let (mut s, dir) = session("patch", TEXT);
        let first = s.hello();
        assert_eq!(analysis(&first)["status"], "compiled");
        let edited = TEXT.replace("0.25", "0.75");
        let patched = handle(&mut s, json!({ "type": "edit", "text": edited, "seq": 1 }));
        assert_eq!(analysis(&patched)["status"], "patched");
        assert_eq!(analysis(&patched)["compiles"], 1);
        // The patched picture is the one a fresh compilation of the edited text gives.
        let (mut fresh, dir2) = session("patch-fresh", &edited);
        let shown = frame(&first, &[]);
        assert_eq!(frame(&patched, &shown), frame(&fresh.hello(), &[]));
        assert_ne!(frame(&patched, &shown), shown);
        // An octave count shapes the program: it compiles again.
        let reshaped = handle(&mut s, json!({ "type": "edit", "text": edited.replace("; 2,", "; 3,") }));
        assert_eq!(analysis(&reshaped)["status"], "compiled");
        assert_eq!(analysis(&reshaped)["compiles"], 2);
        let broken = handle(&mut s, json!({ "type": "edit", "text": "mul D_Red, U; \n" }));
        assert_eq!(analysis(&broken)["status"], "errors");
        assert!(!analysis(&broken)["diagnostics"].as_array().expect("a list").is_empty());
        for d in [dir, dir2] {
            let _ = std::fs::remove_dir_all(d);
        }
    }

    #[test]
    fn the_picture_is_the_image_tcasm_render_writes() {
        let (mut s, dir) = session("picture", TEXT);
        let out = s.hello();
        let program = crate::compile_str("t.tc", TEXT, &[]).program.expect("compiles");
        let surface = crate::render::View::DEFAULT.surface(8, 8);
        let image = crate::render::shade(
            &program,
            &program.default_params(),
            &surface,
            crate::render::Sampling::Filtered,
        );
        assert_eq!(frame(&out, &[]), image.expect("renders").to_rgba8());
        let _ = std::fs::remove_dir_all(dir);
    }

    /// Applies [`delta`]'s runs to `old`, as the page does.
    fn apply(old: &[u8], d: &[u8]) -> Vec<u8> {
        let words: Vec<u32> = d.chunks(4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]])).collect();
        let mut out = old.to_vec();
        let (mut at, mut k) = (0usize, 0usize);
        while k < words.len() {
            at += words[k] as usize;
            let count = words[k + 1] as usize;
            k += 2;
            for _ in 0..count {
                out[at * 4..at * 4 + 4].copy_from_slice(&words[k].to_le_bytes());
                at += 1;
                k += 1;
            }
        }
        out
    }

    #[test]
    fn a_pictures_changes_rebuild_it() {
        let old: Vec<u8> = (0..4000u32).flat_map(|i| (i / 7).to_le_bytes()).collect();
        for edit in
            [vec![], vec![0], vec![3999], vec![5, 6, 7, 20, 21, 1000, 1009, 3000], (0..4000).collect()]
        {
            let mut new = old.clone();
            for &i in &edit {
                new[i * 4] ^= 0x55;
            }
            assert_eq!(apply(&old, &delta(&old, &new)), new, "{edit:?}");
        }
        assert!(delta(&old, &old).len() <= 8, "no changes, one run");
    }

    #[test]
    fn the_parameters_literals_are_named_at_their_place() {
        let (mut s, dir) = session("names", TEXT);
        let out = s.hello();
        let params = analysis(&out)["params"].as_array().expect("a list").clone();
        assert!(params.iter().any(|p| p["name"] == "k" && p["line"] == 0 && p["col"] == 10), "{params:?}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn malformed_messages_are_refused_with_a_reason() {
        let (mut s, dir) = session("malformed", TEXT);
        s.hello();
        for (m, says) in [
            (json!({ "text": "" }), "type"),
            (json!({ "type": "fly" }), "unknown message type"),
            (json!({ "type": "edit" }), "text"),
            (json!({ "type": "time", "seconds": -1 }), "seconds"),
            (json!({ "type": "save", "text": "" }), "base"),
            (json!({ "type": "edit", "text": "", "seq": "x" }), "seq"),
        ] {
            let e = s.handle(&m).expect_err("refused");
            assert!(e.contains(says), "{m}: {e}");
        }
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_save_over_a_newer_disk_is_a_conflict_until_forced() {
        let (mut s, dir) = session("conflict", TEXT);
        s.hello();
        let file = dir.join("t.tc");
        std::fs::write(&file, "copy D_Red, U\n").expect("another editor saves");
        let out = handle(&mut s, json!({ "type": "save", "text": "copy D_Red, V\n", "base": 1 }));
        assert!(matches!(&out[..], [Out::Json(j)] if j["type"] == "conflict"));
        assert_eq!(std::fs::read_to_string(&file).expect("read"), "copy D_Red, U\n");
        let out =
            handle(&mut s, json!({ "type": "save", "text": "copy D_Red, V\n", "base": 1, "force": true }));
        assert!(matches!(&out[..], [Out::Json(j)] if j["type"] == "saved"));
        assert_eq!(std::fs::read_to_string(&file).expect("read"), "copy D_Red, V\n");
        let _ = std::fs::remove_dir_all(dir);
    }

    /// Random messages (every type and none, fields of every JSON kind, the texts random
    /// edits of a stdlib texture) are each answered or refused: never a panic, and the
    /// session answers a good edit after them.
    #[test]
    fn random_messages_are_answered_or_refused() {
        let stdlib = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib/checker.tc");
        let base = std::fs::read_to_string(stdlib).expect("the stdlib");
        let (mut s, dir) = session("random", &base);
        std::fs::write(dir.join("macros.tc"), include_str!("../../../../stdlib/macros.tc")).expect("written");
        s.hello();
        let mut rng = tcir::random::Rng::new(29);
        let mut text = base.clone();
        for _ in 0..400 {
            // A random edit: a span replaced by a few characters of T-code's alphabet.
            let at = rng.below(text.len() as u64 + 1) as usize;
            let end = (at + rng.below(6) as usize).min(text.len());
            if text.is_char_boundary(at) && text.is_char_boundary(end) {
                let alphabet = b"0.5,;#\n Rmul-\"x";
                let junk: String = (0..rng.below(4))
                    .map(|_| alphabet[rng.below(alphabet.len() as u64) as usize] as char)
                    .collect();
                text.replace_range(at..end, &junk);
            }
            let value = |rng: &mut tcir::random::Rng, text: &str| match rng.below(7) {
                0 => json!(text),
                1 => json!(rng.range(-5, 1 << 40)),
                2 => json!(f64::from(rng.range(-1000, 1000) as i32) / 7.0),
                3 => json!(rng.chance(50)),
                4 => Json::Null,
                5 => json!([1, "two"]),
                _ => json!({ "type": "edit" }),
            };
            let kinds = ["edit", "time", "save", "revert", "orbit", "drawn", "fly"];
            let mut m = serde_json::Map::new();
            if rng.chance(90) {
                m.insert("type".into(), json!(kinds[rng.below(kinds.len() as u64) as usize]));
            }
            for key in ["text", "seq", "seconds", "base", "force", "yaw", "pitch", "zoom"] {
                if rng.chance(40) {
                    m.insert(key.into(), value(&mut rng, &text));
                }
            }
            let _ = s.handle(&Json::Object(m));
        }
        let out = handle(&mut s, json!({ "type": "edit", "text": base }));
        assert_ne!(analysis(&out)["status"], "errors", "the session goes on");
        assert!(out.iter().any(|o| matches!(o, Out::Frame(_))), "with a picture");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn includes_outside_the_folder_are_refused() {
        let (mut s, dir) = session("confined", "include \"../../etc/passwd\"\ncopy D_Red, U\n");
        let out = s.hello();
        let diagnostics = analysis(&out)["diagnostics"].to_string();
        assert!(diagnostics.contains("outside the folders"), "{diagnostics}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
