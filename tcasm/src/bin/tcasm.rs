//! The `tcasm` command line.

use clap::{Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use tcasm::expand::FsLoader;
use tcasm::render::{self, Sampling, Surface, View};
use tcasm::Compilation;
use tcir::types::{parse_decimal, Fixed, Rounding};

/// The T-code toolchain: assemble, inspect and render procedural textures.
#[derive(Parser, Debug)]
#[command(name = "tcasm", version, about, long_about = None)]
#[command(after_help = "Example:\n  tcasm render stdlib/checker.tc -o checker.png --size 256 --uv-scale 4")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Debug)]
struct Source {
    /// The T-code source file.
    file: PathBuf,
    /// A folder to search for included files (after the including file's own folder).
    #[arg(short = 'I', long = "include", value_name = "DIR")]
    include: Vec<PathBuf>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum BackendChoice {
    Native,
    Interp,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a file and report every error in it (exit code 1 on errors).
    Check {
        #[command(flatten)]
        source: Source,
    },
    /// Print a file's IR in its text form.
    Ir {
        #[command(flatten)]
        source: Source,
        /// Replace the uniform parameters by constants of their current values.
        #[arg(long)]
        specialize: bool,
        /// Print the program as the optimizer leaves it (after `--specialize`, if given):
        /// what the native backend compiles.
        #[arg(long, short = 'O')]
        optimize: bool,
        /// Follow each instruction with the range of values it can take, as a comment.
        #[arg(long)]
        ranges: bool,
    },
    /// Render a texture on a flat, screen-aligned surface to a PNG.
    Render {
        #[command(flatten)]
        source: Source,
        /// The PNG to write.
        #[arg(short, long, value_name = "PNG")]
        output: PathBuf,
        /// Image size: `N` for N×N, or `WxH`.
        #[arg(long, default_value = "256", value_parser = parse_size)]
        size: (u32, u32),
        /// Texture units across the image's width (U runs from 0 to this; V likewise, with
        /// square pixels). D is this divided by the width. Default: the file's `# view:`
        /// line, else 4.
        #[arg(long)]
        uv_scale: Option<String>,
        /// The value of the Time register, in seconds (of the first frame). Default: the
        /// file's `# view:` line, else 0.
        #[arg(long)]
        time: Option<String>,
        /// Render this many frames, Time advancing 1/FPS each, into an animated PNG.
        #[arg(long, value_name = "N")]
        frames: Option<u32>,
        /// Frames per second of an animation.
        #[arg(long, default_value = "12", value_name = "F")]
        fps: u16,
        /// Set a uniform parameter: `NAME=VALUE` (see `tcasm ir` for the names).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Point-sample (D = 0) instead of using the texture's antialiasing.
        #[arg(long)]
        point: bool,
        /// Average N×N point samples per pixel (a reference image for antialiasing).
        #[arg(long, value_name = "N")]
        supersample: Option<u32>,
        /// What runs the program: the native backend's kernels on all cores (the default;
        /// the quick tier until the optimized one is compiled, both giving the
        /// interpreter's bits), or the reference interpreter.
        #[arg(long, value_enum, default_value = "native")]
        backend: BackendChoice,
    },
    /// Render every stdlib texture into DIR/gallery/ and write DIR/gallery.md.
    Gallery {
        /// The folder to write into (the repository's `docs` for its gallery).
        dir: PathBuf,
        /// Pixels on a side of each picture.
        #[arg(long, default_value = "128")]
        size: u32,
    },
    /// Measure throughput on texture files, side by side: the interpreter, the native
    /// backend on one core and on all, and hand-written Rust where it exists (medians).
    Bench {
        /// Texture files (default: every stdlib texture).
        files: Vec<PathBuf>,
        /// Pixels on a side of the benchmark frame (which shows each texture's own view,
        /// as `tcasm render` does).
        #[arg(long, default_value = "256")]
        size: u32,
        /// Timed runs per texture; the median is reported.
        #[arg(long, default_value = "9")]
        runs: usize,
        /// Groups of four pixels per iteration of the native kernels' loop (1 to 8),
        /// instead of as many as fit the code budget: to measure that choice.
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
        groups: Option<u8>,
        /// Run the quick tier's kernels (what a texture being edited runs first) in the
        /// native columns, instead of the optimized tier's.
        #[arg(long)]
        quick: bool,
        /// Shuffle the frame's pixels (one order for every input, so each pixel keeps its
        /// own inputs), so that no input repeats from one pixel to the next: what the
        /// engines do where pixels do not come in raster order.
        #[arg(long)]
        scattered: bool,
    },
    /// Print the x86-64 code the native backend generates for a file (Cranelift's
    /// listing): the kernel's loop, in groups of four pixels per iteration.
    Asm {
        #[command(flatten)]
        source: Source,
        /// Compile the program as written, without the optimizer.
        #[arg(long)]
        no_optimize: bool,
        /// Groups of four pixels per iteration (1 to 8), instead of as many as fit the code
        /// budget: to read one group's code, or to see what another choice generates.
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
        groups: Option<u8>,
    },
    /// List the built-in T-codes.
    Ops,
}

/// A square frame of `size` pixels on a side showing a texture as its source's `# view:`
/// line asks (4 texture units across and time 0 where it does not say).
fn viewed_surface(text: &str, size: u32) -> Result<Surface, String> {
    let view = View::of_source(text);
    Ok(Surface {
        width: size,
        height: size,
        scale: fixed("view", view.uv_scale.as_deref().unwrap_or("4"))?,
        time: fixed("view", view.time.as_deref().unwrap_or("0"))?,
    })
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let parse = |t: &str| t.parse::<u32>().ok().filter(|&n| (1..=8192).contains(&n));
    let bad = || format!("`{s}` is not a size: write N or WxH, from 1 to 8192");
    match s.split_once(['x', 'X']) {
        Some((w, h)) => Ok((parse(w).ok_or_else(bad)?, parse(h).ok_or_else(bad)?)),
        None => parse(s).map(|n| (n, n)).ok_or_else(bad),
    }
}

fn fixed(what: &str, text: &str) -> Result<i64, String> {
    parse_decimal(text, Fixed::DEFAULT, Rounding::Nearest).map_err(|e| format!("{what}: {e}"))
}

fn compile(source: &Source) -> Result<tcir::Program, ExitCode> {
    let mut loader = FsLoader { search: source.include.clone() };
    let c: Compilation = tcasm::compile(&mut loader, &source.file.to_string_lossy());
    tcasm::diag::emit_stderr(&c.files, &c.diagnostics);
    c.program.ok_or(ExitCode::FAILURE)
}

fn stdlib_textures() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "tc") && !p.to_string_lossy().ends_with("macros.tc"));
    files.sort();
    files
}

/// Writes to standard output; `Ok(false)` where the reader has closed the pipe (`tcasm ir …
/// | head`), which is no error.
fn to_stdout(text: std::fmt::Arguments) -> Result<bool, String> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(text).and_then(|()| out.flush()) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
        Err(e) => Err(format!("cannot write to standard output: {e}")),
    }
}

/// Writes a listing to standard output; a closed pipe ends it quietly.
fn print_listing(text: &str) -> Result<(), String> {
    to_stdout(format_args!("{text}")).map(|_| ())
}

/// The program's text with each instruction followed by `; in [lo, hi]`, its range in the
/// value's own units (`tcir::passes::ranges`).
fn with_ranges(p: &tcir::Program, text: &str) -> String {
    let rs = tcir::passes::ranges::ranges(p);
    let mut next = 0;
    let mut out = String::with_capacity(text.len() * 2);
    for line in text.lines() {
        out.push_str(line);
        let is_inst = line.trim_start().strip_prefix('v').is_some_and(|rest| rest.contains(": "));
        if is_inst && next < rs.len() {
            let r = rs[next];
            let frac = p.insts[next].ty.fixed().map_or(0, |f| f.frac_bits);
            let show = |raw: i128| tcir::types::format_raw(raw as i64, frac);
            out.push_str(&format!("  ; in [{}, {}]", show(r.lo), show(r.hi)));
            next += 1;
        }
        out.push('\n');
    }
    out
}

/// Writes a line of a table to standard output, with `say_line`; a closed pipe (`tcasm
/// bench | head`) ends the command quietly.
macro_rules! say {
    ($($arg:tt)*) => {
        say_line(format_args!($($arg)*))?
    };
}

fn say_line(line: std::fmt::Arguments) -> Result<(), String> {
    if to_stdout(format_args!("{line}\n"))? {
        Ok(())
    } else {
        Err(String::new())
    }
}

/// The median wall time of `runs` calls of `f`, after one call to warm up.
fn median_secs<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    f();
    let mut times: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The hand-written Rust version of a texture, ready to run on its input columns, where
/// one exists.
fn competitor<'a>(name: &str, p: &tcir::Program, lanes: &'a [Vec<i32>]) -> Option<Box<dyn FnMut() + 'a>> {
    use tcasm::competitors::{self, CheckerParams, StripesParams};
    let col = |n: &str| p.input_id(n).map(|id| lanes[id.0 as usize].as_slice());
    let param = |n: &str| p.param_id(n).map(|id| p.params[id.0 as usize].default as i32);
    let len = lanes.first().map(|c| c.len()).unwrap_or(0);
    match name {
        "checker" => {
            let (u, v, d) = (col("U")?, col("V")?, col("D")?);
            let params = CheckerParams {
                phase: param("swave_params.0")?,
                freq: param("swave_params.1")?,
                duty: param("swave_params.2")?,
            };
            let mut out = vec![0; len];
            Some(Box::new(move || competitors::checker(u, v, d, params, std::hint::black_box(&mut out))))
        }
        "stripes" => {
            let (u, d) = (col("U")?, col("D")?);
            let params = StripesParams {
                phase: param("L8C16")?,
                freq: param("freq")?,
                duty: param("duty")?,
                dark: [param("L9C9")?, param("L9C15")?, param("L9C21")?],
                light: [param("L9C27")?, param("L9C33")?, param("L9C39")?],
            };
            let (mut r, mut g, mut b) = (vec![0; len], vec![0; len], vec![0; len]);
            Some(Box::new(move || competitors::stripes(u, d, params, [&mut r, &mut g, &mut b])))
        }
        "noise" => {
            let (u, v, d) = (col("U")?, col("V")?, col("D")?);
            let mut out = vec![0; len];
            Some(Box::new(move || competitors::noise(u, v, d, std::hint::black_box(&mut out))))
        }
        _ => None,
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Check { source } => {
            compile(&source).map_err(|_| String::new())?;
            Ok(())
        }
        Command::Ir { source, specialize, optimize, ranges } => {
            let p = compile(&source).map_err(|_| String::new())?;
            let p = if specialize { tcir::passes::specialize(&p, None) } else { p };
            let p = if optimize { tcir::passes::optimize(&p) } else { p };
            let mut text = p.to_string();
            if ranges {
                text = with_ranges(&p, &text);
            }
            print_listing(&text)
        }
        Command::Render {
            source,
            output,
            size,
            uv_scale,
            time,
            set,
            point,
            supersample,
            frames,
            fps,
            backend,
        } => {
            let program = compile(&source).map_err(|_| String::new())?;
            let mut params = program.default_params();
            for s in &set {
                let (name, value) =
                    s.split_once('=').ok_or_else(|| format!("--set `{s}`: write NAME=VALUE"))?;
                let id = program.param_id(name).ok_or_else(|| {
                    let names: Vec<&str> = program.params.iter().map(|p| p.name.as_str()).collect();
                    format!("--set: no parameter `{name}`; this program has: {}", names.join(", "))
                })?;
                params[id.0 as usize] = fixed(&format!("--set {name}"), value)?;
            }
            let view = View::of_source(&std::fs::read_to_string(&source.file).unwrap_or_default());
            let uv_scale = uv_scale.or(view.uv_scale).unwrap_or_else(|| "4".into());
            let time = time.or(view.time).unwrap_or_else(|| "0".into());
            let surface = Surface {
                width: size.0,
                height: size.1,
                scale: fixed("--uv-scale", &uv_scale)?,
                time: fixed("--time", &time)?,
            };
            let sampling = match (supersample, point) {
                (Some(n), _) if (1..=64).contains(&n) => Sampling::Super(n),
                (Some(n), _) => return Err(format!("--supersample {n}: choose from 1 to 64")),
                (None, true) => Sampling::Point,
                (None, false) => Sampling::Filtered,
            };
            let count = frames.unwrap_or(1);
            if !(1..=10_000).contains(&count) || fps == 0 {
                return Err("--frames: from 1 to 10000, at an --fps of at least 1".into());
            }
            let samples = match sampling {
                Sampling::Super(n) => n * n,
                _ => 1,
            };
            let bar = indicatif::ProgressBar::new(u64::from(count) * u64::from(samples));
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed} [{bar:40}] {pos}/{len} passes, {eta} left",
                )
                .map_err(|e| e.to_string())?
                .progress_chars("=> "),
            );
            let kernel = match backend {
                BackendChoice::Native => {
                    Some(backend_native::TieredKernel::compile(&program).map_err(|e| e.to_string())?)
                }
                BackendChoice::Interp => None,
            };
            let engine = match &kernel {
                Some(k) => render::Engine::Native(k),
                None => render::Engine::Interp,
            };
            let mut images = Vec::new();
            for k in 0..count {
                // Frame k shows time + k / fps, rounded down to the register's 1/65536 s.
                let t = surface.time + ((k as i64) << 16) / fps as i64;
                let frame = Surface { time: t, ..surface };
                let image = render::shade_with_progress(
                    &program,
                    engine,
                    &params,
                    &frame,
                    sampling,
                    &mut |done, _| bar.set_position(u64::from(k) * u64::from(samples) + u64::from(done)),
                )
                .map_err(|e| e.to_string())?;
                images.push(image);
            }
            bar.finish_and_clear();
            render::write_animation(&output, &images, fps)?;
            let kind = if images[0].alpha { "RGBA" } else { "RGB" };
            let what = if count > 1 { format!("{count} frames at {fps} fps, ") } else { String::new() };
            eprintln!("wrote {} ({}{}x{}, {kind})", output.display(), what, size.0, size.1);
            Ok(())
        }
        Command::Gallery { dir, size } => {
            let pictures = dir.join("gallery");
            std::fs::create_dir_all(&pictures)
                .map_err(|e| format!("cannot create `{}`: {e}", pictures.display()))?;
            let mut md = String::from(
                "# Gallery\n\nEvery stdlib texture, rendered by the reference interpreter on a flat surface at the\n\
                 scale and time its `# view:` line asks for. Regenerate with\n\n\
                 ```\ncargo run --release -p tcasm -- gallery docs\n```\n\n| texture | | what it is |\n|---|---|---|\n",
            );
            for f in stdlib_textures() {
                let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                let text =
                    std::fs::read_to_string(&f).map_err(|e| format!("cannot read `{}`: {e}", f.display()))?;
                let program =
                    compile(&Source { file: f.clone(), include: vec![] }).map_err(|_| String::new())?;
                let surface = viewed_surface(&text, size)?;
                let image = render::shade(&program, &program.default_params(), &surface, Sampling::Filtered)
                    .map_err(|e| e.to_string())?;
                image.write_png(&pictures.join(format!("{name}.png")))?;
                // The description: the file's opening comment, up to its first blank line.
                let about: Vec<&str> = text
                    .lines()
                    .take_while(|l| l.starts_with('#') && !l.starts_with("# view:"))
                    .map(|l| l.trim_start_matches('#').trim())
                    .collect();
                md.push_str(&format!(
                    "| `{name}.tc` | ![{name}](gallery/{name}.png) | {} |\n",
                    about.join(" ").replace('|', "\\|")
                ));
                eprintln!("rendered {name}");
            }
            let path = dir.join("gallery.md");
            std::fs::write(&path, md).map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
            eprintln!("wrote {}", path.display());
            Ok(())
        }
        Command::Bench { files, size, runs, groups, quick, scattered } => {
            let files = if files.is_empty() { stdlib_textures() } else { files };
            say!("native kernels {}", backend_native::Tuning::host());
            say!(
                "{:<10} {:>6} {:>6} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10}",
                "texture",
                "insts",
                "opt",
                "jit ms",
                "quick ms",
                "interp",
                "native1",
                "nativeN",
                "rust1",
                "nat1/intp",
                "nat1/rust"
            );
            say!(
                "{:<10} {:>6} {:>6} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9}",
                "",
                "",
                "",
                "",
                "",
                "Mpx/s",
                "Mpx/s",
                "Mpx/s",
                "Mpx/s"
            );
            for f in files {
                let program =
                    compile(&Source { file: f.clone(), include: vec![] }).map_err(|_| String::new())?;
                let name = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                let tier = if quick { backend_native::Tier::Quick } else { backend_native::Tier::Optimized };
                let options =
                    backend_native::Options { tier, groups: groups.map(usize::from), ..Default::default() };
                let kernel = backend_native::compile_with(&program, options).map_err(|e| e.to_string())?;
                // Compilation is timed like the rest: the median of several.
                let jit = median_secs(runs, || {
                    std::hint::black_box(
                        backend_native::compile_with(&program, options).map(|k| k.compile_time),
                    )
                });
                let quick_options =
                    backend_native::Options { tier: backend_native::Tier::Quick, ..Default::default() };
                let quick = median_secs(runs, || {
                    std::hint::black_box(
                        backend_native::compile_with(&program, quick_options).map(|k| k.compile_time),
                    )
                });
                let optimized = tcir::passes::optimize(&program).insts.len();
                // The frame `tcasm render` draws by default: the texture's own view.
                let text =
                    std::fs::read_to_string(&f).map_err(|e| format!("cannot read `{}`: {e}", f.display()))?;
                let surface = viewed_surface(&text, size)?;
                let params = program.default_params();
                let mut columns = render::surface_inputs(&program, &surface);
                if scattered {
                    // Fisher–Yates with a fixed seed: every run shuffles alike.
                    let mut rng = tcir::random::Rng::new(0x5ca7_7e2ed);
                    let n = columns.first().map_or(0, |c| c.len());
                    let mut order: Vec<usize> = (0..n).collect();
                    for i in (1..n).rev() {
                        order.swap(i, rng.below(i as u64 + 1) as usize);
                    }
                    for c in columns.iter_mut() {
                        *c = order.iter().map(|&i| c[i]).collect();
                    }
                }
                let inputs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
                let lanes: Vec<Vec<i32>> =
                    columns.iter().map(|c| c.iter().map(|&v| backend_native::to_lane(v)).collect()).collect();
                let lane_refs: Vec<&[i32]> = lanes.iter().map(|c| c.as_slice()).collect();
                let len = (size * size) as usize;
                let rate = |secs: f64| len as f64 / secs / 1e6;
                // Into buffers allocated once, as a renderer (and the Rust below) does.
                let mut outs: Vec<Vec<i32>> = program.outputs.iter().map(|_| vec![0; len]).collect();
                let mut views: Vec<&mut [i32]> = outs.iter_mut().map(|c| c.as_mut_slice()).collect();
                // Each engine once, checked (and warming caches and code up), then one run of
                // each single-threaded engine in turn, so that the machine's slow moments fall
                // on all of them alike and the ratios stay fair. All cores come last: their
                // idle threads spin for a while after a run and would slow the next one.
                tcir::interp::run(&program, &params, &inputs, len).map_err(|e| e.to_string())?;
                kernel.run_into(&params, &lane_refs, &mut views).map_err(|e| e.to_string())?;
                kernel.run_parallel_into(&params, &lane_refs, &mut views).map_err(|e| e.to_string())?;
                let mut rust_run = competitor(&name, &program, &lanes);
                if let Some(run) = rust_run.as_mut() {
                    run();
                }
                let mut times: [Vec<f64>; 4] = Default::default();
                for _ in 0..runs.max(1) {
                    let mut time = |k: usize, f: &mut dyn FnMut()| {
                        let t = Instant::now();
                        f();
                        times[k].push(t.elapsed().as_secs_f64());
                    };
                    time(0, &mut || {
                        let _ = std::hint::black_box(tcir::interp::run(&program, &params, &inputs, len));
                    });
                    time(1, &mut || {
                        let _ = std::hint::black_box(kernel.run_into(&params, &lane_refs, &mut views));
                    });
                    if let Some(run) = rust_run.as_mut() {
                        time(3, run);
                    }
                }
                for _ in 0..runs.max(1) {
                    let t = Instant::now();
                    let _ = std::hint::black_box(kernel.run_parallel_into(&params, &lane_refs, &mut views));
                    times[2].push(t.elapsed().as_secs_f64());
                }
                let [interp, native1, native_n, rust] = times.map(|mut t| {
                    t.sort_by(f64::total_cmp);
                    t.get(t.len() / 2).copied()
                });
                let (Some(interp), Some(native1), Some(native_n)) = (interp, native1, native_n) else {
                    unreachable!("every engine ran at least once")
                };
                let (rust_text, vs_rust) = match rust {
                    Some(r) => (format!("{:.2}", rate(r)), format!("{:.2}x", r / native1)),
                    None => ("-".into(), "-".into()),
                };
                say!(
                    "{:<10} {:>6} {:>6} {:>8.2} {:>8.2} {:>9.2} {:>9.2} {:>9.2} {:>9} {:>9.0}x {:>10}",
                    name,
                    program.insts.len(),
                    optimized,
                    jit * 1e3,
                    quick * 1e3,
                    rate(interp),
                    rate(native1),
                    rate(native_n),
                    rust_text,
                    interp / native1,
                    vs_rust
                );
            }
            Ok(())
        }
        Command::Asm { source, no_optimize, groups } => {
            let program = compile(&source).map_err(|_| String::new())?;
            let options = backend_native::Options {
                optimize: !no_optimize,
                disassemble: true,
                groups: groups.map(usize::from),
                ..Default::default()
            };
            let kernel = backend_native::compile_with(&program, options).map_err(|e| e.to_string())?;
            let groups = kernel.pixels_per_iteration() / 4;
            let header = format!(
                "; {} pixels per iteration ({groups} group{} of four); {} jumps over regions a uniform condition leaves unchanged; {} stretches of values reused where their inputs repeat\n",
                kernel.pixels_per_iteration(),
                if groups == 1 { "" } else { "s" },
                kernel.jumps(),
                kernel.reuses()
            );
            print_listing(&(header + kernel.disassembly().unwrap_or_default()))
        }
        Command::Ops => {
            for t in tcasm::tcodes::TCODES {
                let forms: Vec<&str> = t.forms.iter().map(|f| f.syntax).collect();
                say!("{:<44} {}", forms.join("  |  "), t.doc);
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            if !message.is_empty() {
                eprintln!("error: {message}");
            }
            ExitCode::FAILURE
        }
    }
}
