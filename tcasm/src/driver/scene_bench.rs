//! `tcasm bench --scenes`: each scene's frame, its time split by stage, on the native
//! backend on one core and on all, and on the WGSL backend where an adapter is found.

use super::{scene::load, Result};
use crate::say;
use crate::scene::{self, Options, Scene, Shot, Timings};
use backend_native::{Cores, Kernel};
use std::path::PathBuf;
use std::time::Duration;
use tcir::engine::Engine;

/// One configuration's medians, in seconds: the frame and each stage.
struct Split {
    frame: f64,
    setup: f64,
    raster: f64,
    textures: f64,
    lighting: f64,
    transparency: f64,
    /// The slowest texture pass: its material and time.
    slowest: (String, f64),
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Renders `runs` frames (after one to warm up), the medians of each stage.
fn measure(
    scene: &Scene,
    engines: &[&dyn Engine],
    shot: &Shot,
    options: &Options,
    runs: usize,
) -> Result<Split> {
    // Frames one after another in the same memory, as an animation renders them.
    let mut buffers = scene::Buffers::default();
    let frame = scene::render_in(scene, engines, shot, options, &mut buffers)?;
    buffers.recycle(frame);
    let mut all: Vec<(f64, Timings)> = Vec::new();
    for _ in 0..runs.max(1) {
        let t = std::time::Instant::now();
        let mut frame = scene::render_in(scene, engines, shot, options, &mut buffers)?;
        all.push((t.elapsed().as_secs_f64(), std::mem::take(&mut frame.timings)));
        buffers.recycle(frame);
    }
    let secs =
        |f: &dyn Fn(&Timings) -> Duration| median(all.iter().map(|(_, t)| f(t).as_secs_f64()).collect());
    let textures = |t: &Timings| t.textures.iter().map(|(_, d)| *d).sum::<Duration>();
    let mut slowest = (String::new(), 0.0);
    if let Some((_, t)) = all.first() {
        for (name, _) in &t.textures {
            let s = median(
                all.iter()
                    .map(|(_, t)| {
                        t.textures.iter().filter(|(n, _)| n == name).map(|(_, d)| d.as_secs_f64()).sum()
                    })
                    .collect(),
            );
            if s > slowest.1 {
                slowest = (name.clone(), s);
            }
        }
    }
    Ok(Split {
        frame: median(all.iter().map(|(f, _)| *f).collect()),
        setup: secs(&|t| t.setup),
        raster: secs(&|t| t.raster),
        textures: secs(&textures),
        lighting: secs(&|t| t.lighting),
        transparency: secs(&|t| t.transparency),
        slowest,
    })
}

pub fn run(files: &[PathBuf], size: Option<u32>, runs: usize) -> Result<()> {
    let files = if files.is_empty() { super::stdlib_scenes() } else { files.to_vec() };
    say!(
        "{:<10} {:>9} {:>8} {:<8} {:>9} {:>8} {:>7} {:>7} {:>8} {:>7} {:>7}  slowest texture",
        "scene",
        "size",
        "polygons",
        "engine",
        "frame ms",
        "frames/s",
        "setup",
        "raster",
        "textures",
        "light",
        "transp"
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| super::Error::Argument(e.to_string()))?;
    for file in &files {
        let scene = load(file, &[])?;
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let size = match size {
            Some(w) => [w, (w * scene.camera.size[1] / scene.camera.size[0]).max(1)],
            None => scene.camera.size,
        };
        let shot = Shot { size, ..scene.shot(0) };
        let kernels: Vec<Kernel> = scene
            .programs
            .iter()
            .map(|p| {
                backend_native::compile_with(
                    &tcir::Analyzed::optimized(&p.program),
                    backend_native::Options::default(),
                )
            })
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| super::Error::Engine(e.into()))?;
        let (e1, en): (Vec<_>, Vec<_>) = kernels.iter().map(|k| (k.on(Cores::One), k.on(Cores::All))).unzip();
        let r1: Vec<&dyn Engine> = e1.iter().map(|e| e as &dyn Engine).collect();
        let rn: Vec<&dyn Engine> = en.iter().map(|e| e as &dyn Engine).collect();
        let mut rows = vec![("native1", one.install(|| measure(&scene, &r1, &shot, &Options::CPU, runs))?)];
        rows.push(("nativeN", measure(&scene, &rn, &shot, &Options::CPU, runs)?));
        #[cfg(feature = "wgsl")]
        if let Ok(built) = super::scene::build(super::engines::Kind::Wgsl, &scene) {
            let e: Vec<&dyn Engine> = built.iter().map(|e| e.as_ref()).collect();
            rows.push(("wgsl", measure(&scene, &e, &shot, &Options::WHOLE, runs)?));
        }
        for (engine, s) in rows {
            let ms = |x: f64| format!("{:.2}", x * 1e3);
            say!(
                "{:<10} {:>9} {:>8} {:<8} {:>9} {:>8.1} {:>7} {:>7} {:>8} {:>7} {:>7}  {} {} ms",
                name,
                format!("{}x{}", size[0], size[1]),
                scene.polygons(),
                engine,
                ms(s.frame),
                1.0 / s.frame,
                ms(s.setup),
                ms(s.raster),
                ms(s.textures),
                ms(s.lighting),
                ms(s.transparency),
                s.slowest.0,
                ms(s.slowest.1)
            );
        }
    }
    Ok(())
}
