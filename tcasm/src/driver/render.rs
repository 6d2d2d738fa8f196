//! `tcasm render`: a texture on a flat surface, written as a PNG (animated for several
//! frames), through any engine; the rendering itself is the library's [`crate::render`].

use super::{fixed, load, params_with, parse_engine, Error};
use crate::render::{shade_with_progress, write_animation, Sampling, Surface};

/// `tcasm render`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: super::Source,
    /// The PNG to write.
    #[arg(short, long, value_name = "PNG")]
    pub output: std::path::PathBuf,
    /// Image size: `N` for N×N, or `WxH`. Default: 256 for a texture, the scene's camera's
    /// for a scene.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Texture units across the image's width (U runs from 0 to this; V likewise, with
    /// square pixels). D is this divided by the width. Default: the file's `# view:` line,
    /// else 4.
    #[arg(long)]
    pub uv_scale: Option<String>,
    /// The value of the Time register, in seconds (of the first frame). Default: the file's
    /// `# view:` line, else 0.
    #[arg(long)]
    pub time: Option<String>,
    /// Render this many frames, Time advancing 1/FPS each, into an animated PNG.
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Frames per second of an animation. Default: 12 for a texture, the scene's camera's
    /// for a scene.
    #[arg(long, value_name = "F")]
    pub fps: Option<u16>,
    /// Set a uniform parameter: `NAME=VALUE` (see `tcasm ir` for the names).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Point-sample (D = 0) instead of using the texture's antialiasing.
    #[arg(long)]
    pub point: bool,
    /// Average N×N point samples per pixel (a reference image for antialiasing).
    #[arg(long, value_name = "N")]
    pub supersample: Option<u32>,
    /// What runs the program: `native` (the default where built: the native backend's
    /// kernels on all cores, the quick tier until the optimized one is compiled), `wgsl`
    /// (a compute shader through wgpu), `pp5` (IGC commands on the simulated Pixel-Planes
    /// 5) or `interp` (the reference interpreter). Every engine gives the same bits.
    #[arg(long, value_parser = parse_engine)]
    pub backend: Option<super::engines::Kind>,
    /// With `--backend pp5`: the Pixel-Planes 5 Renderers the frame time is reported for,
    /// each taking its 128×128 regions in turn. Default: one per region of the frame. (The
    /// paper ran its walkthrough at 640×512 on 12 Renderers, and the stereo 640×512 bike
    /// ride on 20.)
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub renderers: Option<u16>,
}

pub(super) fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let parse = |t: &str| t.parse::<u32>().ok().filter(|&n| (1..=8192).contains(&n));
    let bad = || format!("`{s}` is not a size: write N or WxH, from 1 to 8192");
    match s.split_once(['x', 'X']) {
        Some((w, h)) => Ok((parse(w).ok_or_else(bad)?, parse(h).ok_or_else(bad)?)),
        None => parse(s).map(|n| (n, n)).ok_or_else(bad),
    }
}

impl Args {
    /// The surface the arguments describe, the file's view filling in what they leave out.
    fn surface(&self, view: crate::render::View) -> Result<Surface, Error> {
        let mut view = view;
        if let Some(s) = &self.uv_scale {
            view.uv_scale = fixed("--uv-scale", s)?;
        }
        if let Some(t) = &self.time {
            view.time = fixed("--time", t)?;
        }
        let (w, h) = self.size.unwrap_or((256, 256));
        Ok(view.surface(w, h))
    }

    fn sampling(&self) -> Result<Sampling, Error> {
        Ok(match (self.supersample, self.point) {
            (Some(n), _) if (1..=64).contains(&n) => Sampling::Super(n),
            (Some(n), _) => return Err(Error::Argument(format!("--supersample {n}: choose from 1 to 64"))),
            (None, true) => Sampling::Point,
            (None, false) => Sampling::Filtered,
        })
    }
}

/// `tcasm render`: the texture on a flat surface (or a scene, for a `.toml` file), one PNG
/// (animated for several frames).
pub fn run(args: &Args) -> Result<(), Error> {
    if super::scene::is_scene(&args.source.file) {
        return super::scene::render(args);
    }
    let loaded = load(&args.source.file, &args.source.include)?;
    let program = loaded.program;
    let params = params_with(&program, &args.set)?;
    let surface = args.surface(loaded.view)?;
    let sampling = args.sampling()?;
    let count = args.frames.unwrap_or(1);
    let fps = args.fps.unwrap_or(12);
    if !(1..=10_000).contains(&count) || fps == 0 {
        return Err(Error::Argument("--frames: from 1 to 10000, at an --fps of at least 1".into()));
    }
    let samples = sampling.passes();
    let bar = indicatif::ProgressBar::new(u64::from(count) * u64::from(samples));
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed} [{bar:40}] {pos}/{len} passes, {eta} left")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let engine = super::engines::build(args.backend.unwrap_or_else(super::engines::Kind::best), &program)?;
    let mut images = Vec::new();
    for k in 0..count {
        let frame = surface.frame(k, fps);
        let progress = &mut |done, _| bar.set_position(u64::from(k) * u64::from(samples) + u64::from(done));
        images.push(shade_with_progress(engine.as_ref(), &params, &frame, sampling, progress)?);
    }
    bar.finish_and_clear();
    write_animation(&args.output, &images, fps)?;
    let kind = if images[0].alpha { "RGBA" } else { "RGB" };
    let what = if count > 1 { format!("{count} frames at {fps} fps, ") } else { String::new() };
    eprintln!("wrote {} ({}{}x{}, {kind})", args.output.display(), what, surface.width, surface.height);
    if let tcir::engine::Report { cycles_per_pass: Some(cycles), clock_hz: Some(clock) } = engine.report() {
        report_machine(engine.name(), cycles, clock, engine.capacity().pixels_per_pass, args, samples);
    }
    Ok(())
}

/// What the frame costs on a simulated machine (Pixel-Planes 5): a pass of the program over
/// each region of `pixels_per_pass` pixels (128×128), the regions shared among the
/// Renderers.
fn report_machine(name: &str, cycles: u64, clock: u64, pixels_per_pass: usize, args: &Args, samples: u32) {
    let side = (pixels_per_pass as f64).sqrt() as u32;
    let (w, h) = args.size.unwrap_or((256, 256));
    let regions = w.div_ceil(side) as u64 * h.div_ceil(side) as u64;
    let renderers = args.renderers.map_or(regions, u64::from);
    let passes = regions.div_ceil(renderers) * u64::from(samples);
    let secs = (cycles * passes) as f64 / clock as f64;
    eprintln!(
        "{name}: {cycles} cycles a pass; {regions} regions on {renderers} Renderers, {passes} passes: {:.3} ms a frame at {} MHz ({:.0} frames/s)",
        secs * 1e3,
        clock / 1_000_000,
        1.0 / secs
    );
}
