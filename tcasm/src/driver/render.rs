//! Rendering a texture on a flat, screen-aligned surface: U and V grow with the pixel
//! position, D is one pixel's footprint in texture units, and the shading outputs become
//! an RGB (or, where the program writes opacity, RGBA) image.

use super::Error;
use crate::registers::{self, Default};
use std::path::Path;
use tcir::engine::{Engine, Interp, RunError};
use tcir::EntityRef;
use tcir::{Program, Verified};

const ONE: i64 = 1 << 16;

/// Where a surface lies in texture space and when.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Surface {
    pub width: u32,
    pub height: u32,
    /// Texture units across the image's width, raw s15.16. Pixels are square in texture
    /// space, so the height spans `scale * height / width`.
    pub scale: i64,
    /// The time input, raw s15.16.
    pub time: i64,
}

/// How each pixel is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// One sample at the pixel centre, with D the pixel's footprint: the texture's own
    /// antialiasing.
    Filtered,
    /// One sample at the pixel centre with D = 0: plain point sampling.
    Point,
    /// n×n point samples per pixel (D = 0), averaged: the reference for measuring
    /// antialiasing.
    Super(u32),
}

/// A shaded image: linear channel values in [0, 1], four per pixel (RGBA).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f64>,
    /// Whether the program writes opacity.
    pub alpha: bool,
}

/// The input columns for one filtered sample per pixel, in the program's input order.
pub fn surface_inputs(program: &Program, s: &Surface) -> Vec<Vec<i64>> {
    inputs(program, s, 1, (0, 0), footprint(s))
}

/// One pixel's width in texture units, raw: the texture scale factor D of a flat,
/// screen-aligned surface.
pub fn footprint(s: &Surface) -> i64 {
    (s.scale / s.width.max(1) as i64).max(0)
}

/// The input columns of one sample grid: sample `(i, j)` of an `n`×`n` grid in every
/// pixel, with texture scale `d` (raw).
fn inputs(program: &Program, s: &Surface, n: u32, (i, j): (u32, u32), d: i64) -> Vec<Vec<i64>> {
    let len = (s.width * s.height) as usize;
    // u = (x + (i + 1/2) / n) * scale / width, rounded down, exactly in integers.
    let coord = |p: u32, k: u32| -> i64 {
        let num = (2 * (p as i128 * n as i128 + k as i128) + 1) * s.scale as i128;
        let den = 2 * n as i128 * s.width as i128;
        num.div_euclid(den).clamp(i32::MIN as i128, i32::MAX as i128) as i64
    };
    program
        .inputs
        .values()
        .map(|input| {
            let constant = |v: i64| vec![v; len];
            match input.name.as_str() {
                "U" => (0..len as u32).map(|p| coord(p % s.width, i)).collect(),
                "V" => (0..len as u32).map(|p| coord(p / s.width, j)).collect(),
                "D" => constant(d),
                "Time" => constant(s.time),
                "N_Z" | "I_Red" | "I_Green" | "I_Blue" => constant(ONE),
                _ => constant(0),
            }
        })
        .collect()
}

/// Runs `program` over the surface with the interpreter and returns the shaded image.
pub fn shade(program: &Verified, params: &[i64], s: &Surface, sampling: Sampling) -> Result<Image, RunError> {
    shade_with_progress(&Interp::new(program), params, s, sampling, &mut |_, _| {})
}

/// Runs `engine`'s program over the surface, reporting `(samples done, samples in all)`
/// after each pass over the image.
pub fn shade_with_progress(
    engine: &dyn Engine,
    params: &[i64],
    s: &Surface,
    sampling: Sampling,
    progress: &mut dyn FnMut(u32, u32),
) -> Result<Image, RunError> {
    let program: &Program = engine.program();
    let len = (s.width * s.height) as usize;
    let (n, d) = match sampling {
        Sampling::Filtered => (1, footprint(s)),
        Sampling::Point => (1, 0),
        Sampling::Super(n) => (n.max(1), 0),
    };
    let mut sum = vec![0f64; len * 4];
    for j in 0..n {
        for i in 0..n {
            let cols = inputs(program, s, n, (i, j), d);
            let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
            let out = engine.run(params, &refs, len)?;
            let channel = |name: &str| -> Vec<i64> {
                if let Some(c) = out.get(name) {
                    return c.to_vec();
                }
                match registers::output(name).map(|o| o.default) {
                    Some(Default::Input(input)) => match program.input_id(input) {
                        Some(id) => cols[id.index()].clone(),
                        None => vec![if input.starts_with("I_") || input == "N_Z" { ONE } else { 0 }; len],
                    },
                    Some(Default::Raw(raw)) => vec![raw; len],
                    None => vec![0; len],
                }
            };
            for (c, name) in ["D_Red", "D_Green", "D_Blue", "Opacity"].iter().enumerate() {
                for (p, raw) in channel(name).into_iter().enumerate() {
                    sum[p * 4 + c] += raw.clamp(0, ONE) as f64 / ONE as f64;
                }
            }
            progress(j * n + i + 1, n * n);
        }
    }
    let k = (n * n) as f64;
    Ok(Image {
        width: s.width,
        height: s.height,
        rgba: sum.into_iter().map(|v| v / k).collect(),
        alpha: program.output("Opacity").is_some(),
    })
}

impl Image {
    /// 8-bit channels, rounded to nearest.
    pub fn to_rgba8(&self) -> Vec<u8> {
        self.rgba.iter().map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect()
    }

    /// The root-mean-square difference of the colour channels (and opacity, where either
    /// image has it).
    pub fn rms_error(&self, other: &Image) -> f64 {
        let channels = if self.alpha || other.alpha { 4 } else { 3 };
        let mut sum = 0.0;
        let mut n = 0usize;
        for (a, b) in self.rgba.chunks(4).zip(other.rgba.chunks(4)) {
            for c in 0..channels {
                sum += (a[c] - b[c]).powi(2);
                n += 1;
            }
        }
        (sum / n.max(1) as f64).sqrt()
    }

    /// The image's bytes as the PNG stores them: RGBA where the program writes opacity,
    /// else RGB.
    fn png_data(&self) -> Vec<u8> {
        let bytes = self.to_rgba8();
        if self.alpha {
            bytes
        } else {
            bytes.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
        }
    }

    /// Writes the image as a PNG: RGBA where the program writes opacity, else RGB.
    pub fn write_png(&self, path: &Path) -> Result<(), Error> {
        write_animation(path, std::slice::from_ref(self), 1)
    }
}

/// Writes frames as an animated PNG (a plain PNG for one frame), `fps` frames a second,
/// looping forever.
pub fn write_animation(path: &Path, frames: &[Image], fps: u16) -> Result<(), Error> {
    let fail = |e: &dyn std::fmt::Display| Error::Write { path: path.to_path_buf(), message: e.to_string() };
    let first = frames.first().ok_or_else(|| fail(&"no frames to write"))?;
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), first.width, first.height);
    enc.set_color(if first.alpha { png::ColorType::Rgba } else { png::ColorType::Rgb });
    enc.set_depth(png::BitDepth::Eight);
    if frames.len() > 1 {
        enc.set_animated(frames.len() as u32, 0).map_err(|e| fail(&e))?;
        enc.set_frame_delay(1, fps.max(1)).map_err(|e| fail(&e))?;
    }
    let mut w = enc.write_header().map_err(|e| fail(&e))?;
    for f in frames {
        w.write_image_data(&f.png_data()).map_err(|e| fail(&e))?;
    }
    w.finish().map_err(|e| fail(&e))
}

/// How a texture file asks to be viewed: a comment line `# view: uv-scale=4 time=0.5`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct View {
    pub uv_scale: Option<String>,
    pub time: Option<String>,
}

impl View {
    /// Reads the first `# view:` line of a source text, if any.
    pub fn of_source(text: &str) -> View {
        let mut v = View::default();
        if let Some(line) = text.lines().find_map(|l| l.trim_start().strip_prefix("# view:")) {
            for word in line.split_whitespace() {
                match word.split_once('=') {
                    Some(("uv-scale", x)) => v.uv_scale = Some(x.to_string()),
                    Some(("time", x)) => v.time = Some(x.to_string()),
                    _ => {}
                }
            }
        }
        v
    }
}

/// `tcasm render`'s arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub source: super::Source,
    /// The PNG to write.
    #[arg(short, long, value_name = "PNG")]
    pub output: std::path::PathBuf,
    /// Image size: `N` for N×N, or `WxH`.
    #[arg(long, default_value = "256", value_parser = parse_size)]
    pub size: (u32, u32),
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
    /// Frames per second of an animation.
    #[arg(long, default_value = "12", value_name = "F")]
    pub fps: u16,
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

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let parse = |t: &str| t.parse::<u32>().ok().filter(|&n| (1..=8192).contains(&n));
    let bad = || format!("`{s}` is not a size: write N or WxH, from 1 to 8192");
    match s.split_once(['x', 'X']) {
        Some((w, h)) => Ok((parse(w).ok_or_else(bad)?, parse(h).ok_or_else(bad)?)),
        None => parse(s).map(|n| (n, n)).ok_or_else(bad),
    }
}

/// An engine's name, as `--backend` takes it.
pub fn parse_engine(s: &str) -> Result<super::engines::Kind, String> {
    super::engines::Kind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = super::engines::Kind::ALL.iter().map(|k| k.name()).collect();
        format!("no engine `{s}` in this build; choose from {}", names.join(", "))
    })
}

/// The parameters' values: the program's own, with `--set NAME=VALUE` applied.
pub fn params_with(program: &Program, set: &[String]) -> Result<Vec<i64>, Error> {
    let mut params = program.default_params();
    for s in set {
        let (name, value) =
            s.split_once('=').ok_or_else(|| Error::Argument(format!("--set `{s}`: write NAME=VALUE")))?;
        let id = program.param_id(name).ok_or_else(|| {
            let names: Vec<&str> = program.params.values().map(|p| p.name.as_str()).collect();
            Error::Argument(format!("--set: no parameter `{name}`; this program has: {}", names.join(", ")))
        })?;
        params[id.index()] = super::fixed(&format!("--set {name}"), value)?;
    }
    Ok(params)
}

impl Args {
    /// The surface the arguments describe (the file's `# view:` line filling in).
    fn surface(&self) -> Result<Surface, Error> {
        let view = View::of_source(&std::fs::read_to_string(&self.source.file).unwrap_or_default());
        let uv_scale = self.uv_scale.clone().or(view.uv_scale).unwrap_or_else(|| "4".into());
        let time = self.time.clone().or(view.time).unwrap_or_else(|| "0".into());
        Ok(Surface {
            width: self.size.0,
            height: self.size.1,
            scale: super::fixed("--uv-scale", &uv_scale)?,
            time: super::fixed("--time", &time)?,
        })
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

/// `tcasm render`: the texture on a flat surface, one PNG (animated for several frames).
pub fn run(args: &Args) -> Result<(), Error> {
    let program = super::compile_file(&args.source.file, &args.source.include)?;
    let params = params_with(&program, &args.set)?;
    let surface = args.surface()?;
    let sampling = args.sampling()?;
    let count = args.frames.unwrap_or(1);
    let fps = args.fps;
    if !(1..=10_000).contains(&count) || fps == 0 {
        return Err(Error::Argument("--frames: from 1 to 10000, at an --fps of at least 1".into()));
    }
    let samples = match sampling {
        Sampling::Super(n) => n * n,
        _ => 1,
    };
    let bar = indicatif::ProgressBar::new(u64::from(count) * u64::from(samples));
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed} [{bar:40}] {pos}/{len} passes, {eta} left")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let engine = super::engines::build(args.backend.unwrap_or_else(super::engines::Kind::best), &program)?;
    let mut images = Vec::new();
    for k in 0..count {
        // Frame k shows time + k / fps, rounded down to the register's 1/65536 s.
        let frame = Surface { time: surface.time + ((k as i64) << 16) / fps as i64, ..surface };
        let progress = &mut |done, _| bar.set_position(u64::from(k) * u64::from(samples) + u64::from(done));
        images.push(shade_with_progress(engine.as_ref(), &params, &frame, sampling, progress)?);
    }
    bar.finish_and_clear();
    write_animation(&args.output, &images, fps)?;
    let kind = if images[0].alpha { "RGBA" } else { "RGB" };
    let what = if count > 1 { format!("{count} frames at {fps} fps, ") } else { String::new() };
    eprintln!("wrote {} ({}{}x{}, {kind})", args.output.display(), what, args.size.0, args.size.1);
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
    let regions = args.size.0.div_ceil(side) as u64 * args.size.1.div_ceil(side) as u64;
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
