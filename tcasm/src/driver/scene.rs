//! Scenes on the command line: `tcasm render SCENE.toml` (a frame, or an animation, of a
//! scene through any engine) and `tcasm check SCENE.toml`; the pipeline itself is the
//! library's [`crate::scene`].

use super::{engines, Error, Result};
use crate::scene::{self, Scene, Shot};
use std::path::{Path, PathBuf};
use tcir::engine::Engine;

/// Whether `path` names a scene file rather than a texture.
pub fn is_scene(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "toml")
}

/// Reads a scene, showing every diagnostic (the scene files' and its programs') on
/// standard error.
pub fn load(path: &Path, include: &[PathBuf]) -> Result<Scene> {
    let loaded = scene::load(path, include);
    for (files, diags) in &loaded.programs {
        crate::diag::emit_stderr(files, diags);
    }
    crate::diag::emit_stderr(&loaded.files, &loaded.diagnostics);
    loaded.scene.ok_or(Error::Diagnosed)
}

/// One engine for each of the scene's programs.
pub fn build(kind: engines::Kind, scene: &Scene) -> Result<Vec<Box<dyn Engine>>> {
    scene.programs.iter().map(|p| Ok(engines::build(kind, &p.program)?)).collect()
}

/// How a frame runs on `kind`: in batches over cores on the CPU's engines, in one run a
/// pass where each run has a fixed cost (a GPU's dispatch, a simulated machine's passes).
pub fn options(kind: engines::Kind) -> scene::Options {
    match kind.name() {
        "wgsl" | "pp5" => scene::Options::WHOLE,
        _ => scene::Options::CPU,
    }
}

/// `tcasm render SCENE.toml`.
pub fn render(args: &super::render::Args) -> Result<()> {
    let scene = load(&args.source.file, &args.source.include)?;
    let size = args.size.map_or(scene.camera.size, |(w, h)| [w, h]);
    if u64::from(size[0]) * u64::from(size[1]) > scene::MAX_PIXELS {
        return Err(Error::Argument(format!(
            "--size: a scene's frame is at most {} pixels",
            scene::MAX_PIXELS
        )));
    }
    let start = match &args.time {
        Some(t) => t
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| Error::Argument(format!("--time `{t}`: not a number")))?,
        None => scene.camera.time,
    };
    let count = args.frames.unwrap_or(1);
    let fps = args.fps.unwrap_or(scene.camera.fps);
    if !(1..=10_000).contains(&count) || fps == 0 {
        return Err(Error::Argument("--frames: from 1 to 10000, at an --fps of at least 1".into()));
    }
    let kind = args.backend.unwrap_or_else(engines::Kind::best);
    let built = build(kind, &scene)?;
    let engines: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
    let bar = indicatif::ProgressBar::new(u64::from(count));
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed} [{bar:40}] {pos}/{len} frames, {eta} left")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    if count == 1 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut images = Vec::new();
    let mut last = None;
    let mut buffers = scene::Buffers::default();
    for k in 0..count {
        let shot = Shot { time: start + f64::from(k) / f64::from(fps.max(1)), size };
        if let Some(frame) = last.take() {
            buffers.recycle(frame);
        }
        let frame = scene::render_in(&scene, &engines, &shot, &options(kind), &mut buffers)?;
        images.push(frame.image());
        bar.set_position(u64::from(k) + 1);
        last = Some(frame);
    }
    bar.finish_and_clear();
    crate::render::write_animation(&args.output, &images, fps)?;
    let what = if count > 1 { format!("{count} frames at {fps} fps, ") } else { String::new() };
    eprintln!("wrote {} ({}{}x{}, RGB)", args.output.display(), what, size[0], size[1]);
    if let Some(f) = last {
        let s = &f.stats;
        let ids: std::collections::BTreeSet<u16> =
            f.gbuffers.iter().flat_map(|g| g.id.iter().copied()).filter(|&i| i != 0).collect();
        eprintln!(
            "{} polygons ({} culled, {} outside the view, {} not finite), {} triangles; {} of {} materials in view; {kind_name} engine",
            s.polygons,
            s.culled,
            s.clipped,
            s.non_finite,
            s.triangles,
            ids.len(),
            scene.materials.len(),
            kind_name = kind.name(),
        );
        if s.non_finite > 0 {
            eprintln!(
                "warning: {} polygons with coordinates that are not finite numbers were left out",
                s.non_finite
            );
        }
    }
    Ok(())
}

/// `tcasm check SCENE.toml`: the scene and every program it names.
pub fn check(path: &Path, include: &[PathBuf]) -> Result<()> {
    load(path, include).map(|_| ())
}
