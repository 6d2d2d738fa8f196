//! `tcasm bench`: throughput of the engines side by side, each texture in its own view.

use super::{compile_file, load, stdlib_textures, Result};
use crate::render::{surface_inputs, Surface};
use crate::say;
use std::path::PathBuf;
use std::time::Instant;
use tcir::EntityRef;
use tcir::{Analyzed, Verified};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Texture files (default: every stdlib texture).
    pub files: Vec<PathBuf>,
    /// Pixels on a side of the benchmark frame (which shows each texture's own view, as
    /// `tcasm render` does).
    #[arg(long, default_value = "256")]
    pub size: u32,
    /// Timed runs per texture; the median is reported.
    #[arg(long, default_value = "9")]
    pub runs: usize,
    /// Groups of four pixels per iteration of the native kernels' loop (1 to 8), instead of
    /// as many as fit the code budget: to measure that choice.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=8))]
    pub groups: Option<u8>,
    /// Run the quick tier's kernels (what a texture being edited runs first) in the native
    /// columns, instead of the optimized tier's.
    #[arg(long)]
    pub quick: bool,
    /// Shuffle the frame's pixels (one order for every input, so each pixel keeps its own
    /// inputs), so that no input repeats from one pixel to the next: what the engines do
    /// where pixels do not come in raster order.
    #[arg(long)]
    pub scattered: bool,
    /// Measure only the Pixel-Planes 5 backend (its table).
    #[arg(long)]
    pub pp5: bool,
    /// Measure scenes instead (the files are scene files; default: every stdlib scene):
    /// each frame's time split into setup, rasterization, texture passes, lighting and
    /// transparent layers, on the native backend on one core and all, and on WGSL. With
    /// `--size W`, frames W pixels wide instead of each scene's own size.
    #[arg(long)]
    pub scenes: bool,
}

/// One texture's figures: seconds per frame are medians.
struct Row {
    name: String,
    insts: usize,
    optimized: usize,
    jit: f64,
    quick: f64,
    interp: f64,
    native1: f64,
    native_n: f64,
    /// The median of the rounds' ratios of `native1`'s time to `nativeN`'s.
    speedup: f64,
    rust: Option<f64>,
    wgsl: Option<Wgsl>,
    pixels: usize,
}

/// The WGSL backend's figures for one texture.
struct Wgsl {
    /// Printing the shader and validating it with naga (median).
    emit: f64,
    /// Building its pipeline on the device, and running it on one pixel the first time
    /// (once: a driver may cache what it compiled).
    pipeline: f64,
    /// Seconds per frame (median), columns from and to the host included.
    frame: f64,
}

pub fn run(args: &Args) -> Result<()> {
    if args.scenes {
        let size = (args.size != 256).then_some(args.size);
        return super::scene_bench::run(&args.files, size, args.runs);
    }
    let files = if args.files.is_empty() { stdlib_textures() } else { args.files.clone() };
    if !args.pp5 {
        engines_table(&files, args)?;
    }
    #[cfg(feature = "pp5")]
    pp5_table(&files, args)?;
    Ok(())
}

/// The Pixel-Planes 5 backend's figures: cycles of a pass at -O0 and -O2, the -O2
/// allocation's peaks and traffic (with a lower bound on any allocation's), the simulated frame rate at 640×512 on the paper's 20
/// Renderers (one pass each), and the compiler's time (IR to commands, allocation
/// included) and a parameter patch's (medians).
#[cfg(feature = "pp5")]
fn pp5_table(files: &[PathBuf], args: &Args) -> Result<()> {
    use backend_igc::{compile, Level, Options};
    say!(
        "{:<10} {:>9} {:>9} {:>7} {:>9} {:>8} {:>6} {:>8} {:>6} {:>6} {:>9} {:>9} {:>9}",
        "pp5",
        "O0 cyc",
        "O2 cyc",
        "O0/O2",
        "cyc bound",
        "O2/bound",
        "pixel",
        "backing",
        "xfers",
        "bound",
        "fps@20R",
        "igc ms",
        "patch µs"
    );
    let fast = Options { check: false, ..Options::default() };
    for file in files {
        let program = compile_file(file, &[])?;
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let err = |e: backend_igc::CompileError| super::Error::Engine(e.into());
        let o0 =
            compile(&Analyzed::new(program.clone()), &Options { level: Level::O0, ..fast }).map_err(err)?;
        let analyzed = Analyzed::optimized(&program);
        let mut o2 = compile(&analyzed, &fast).map_err(err)?;
        let build = median_secs(args.runs, || compile(&analyzed, &fast).is_ok());
        let params = program.default_params();
        let patch = median_secs(args.runs.max(25), || o2.patch(&params));
        let (s, o0) = (o2.stats(), o0.stats());
        let fps = pp5sim::isa::Timing::default().clock_hz as f64 / s.cycles as f64;
        say!(
            "{:<10} {:>9} {:>9} {:>6.2}x {:>9} {:>7.2}x {:>6} {:>8} {:>6} {:>6} {:>9.0} {:>9.3} {:>9.1}",
            name,
            o0.cycles,
            s.cycles,
            o0.cycles as f64 / s.cycles as f64,
            o2.cycles_bound(),
            s.cycles as f64 / o2.cycles_bound().max(1) as f64,
            s.pixel_bits,
            s.backing_bits,
            s.transfers,
            s.transfers_bound,
            fps,
            build * 1e3,
            patch * 1e6
        );
    }
    Ok(())
}

fn engines_table(files: &[PathBuf], args: &Args) -> Result<()> {
    say!("native kernels {}", backend_native::Tuning::host());
    say!(
        "{:<10} {:>6} {:>6} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8} {:>8} {:>8} {:>9} {:>9}",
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
        "nat1/rust",
        "natN/1",
        "wgsl ms",
        "pipe ms",
        "wgsl",
        "wgsl/nat1"
    );
    say!(
        "{:<10} {:>6} {:>6} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10} {:>8} {:>8} {:>8} {:>9}",
        "",
        "",
        "",
        "",
        "",
        "Mpx/s",
        "Mpx/s",
        "Mpx/s",
        "Mpx/s",
        "",
        "",
        "",
        "",
        "",
        "Mpx/s"
    );
    for f in files {
        let row = measure(f, args)?;
        print(&row)?;
    }
    Ok(())
}

fn print(r: &Row) -> Result<()> {
    let rate = |secs: f64| r.pixels as f64 / secs / 1e6;
    let (rust_text, vs_rust) = match r.rust {
        Some(t) => (format!("{:.2}", rate(t)), format!("{:.2}x", t / r.native1)),
        None => ("-".into(), "-".into()),
    };
    let wgsl = match &r.wgsl {
        Some(w) => [
            format!("{:.2}", w.emit * 1e3),
            format!("{:.0}", w.pipeline * 1e3),
            format!("{:.2}", rate(w.frame)),
            format!("{:.2}x", r.native1 / w.frame),
        ],
        None => ["-".into(), "-".into(), "-".into(), "-".into()],
    };
    say!(
        "{:<10} {:>6} {:>6} {:>8.2} {:>8.2} {:>9.2} {:>9.2} {:>9.2} {:>9} {:>9.0}x {:>10} {:>7.2}x {:>8} {:>8} {:>9} {:>9}",
        r.name,
        r.insts,
        r.optimized,
        r.jit * 1e3,
        r.quick * 1e3,
        rate(r.interp),
        rate(r.native1),
        rate(r.native_n),
        rust_text,
        r.interp / r.native1,
        vs_rust,
        r.speedup,
        wgsl[0],
        wgsl[1],
        wgsl[2],
        wgsl[3]
    );
    Ok(())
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
    median(&mut times)
}

fn median(times: &mut [f64]) -> f64 {
    times.sort_by(f64::total_cmp);
    times.get(times.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The benchmark frame's input columns: the texture's own view, its pixels shuffled where
/// asked (Fisher–Yates with a fixed seed, one order for every input).
fn frame(program: &Verified, surface: &Surface, args: &Args) -> Vec<Vec<i64>> {
    let mut columns = surface_inputs(program, surface);
    if args.scattered {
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
    columns
}

fn measure(file: &std::path::Path, args: &Args) -> Result<Row> {
    let super::Loaded { program, view, .. } = load(file, &[])?;
    let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let analyzed = Analyzed::optimized(&program);
    let tier = if args.quick { backend_native::Tier::Quick } else { backend_native::Tier::Optimized };
    let options =
        backend_native::Options { tier, groups: args.groups.map(usize::from), ..Default::default() };
    let native =
        |options| backend_native::compile_with(&analyzed, options).map_err(super::engines::EngineError::from);
    let kernel = native(options)?;
    // Compilation is timed like the rest: the median of several.
    let jit = median_secs(args.runs, || native(options).map(|k| k.compile_time));
    let quick_options = backend_native::Options { tier: backend_native::Tier::Quick, ..Default::default() };
    let quick = median_secs(args.runs, || native(quick_options).map(|k| k.compile_time));
    let columns = frame(&program, &view.surface(args.size, args.size), args);
    let len = (args.size * args.size) as usize;
    let wgsl = wgsl_engine(&analyzed, args.runs)?;
    let engine = wgsl.as_ref().map(|w| &*w.engine);
    let [interp, native1, native_n, rust, speedup, wgsl_frame] =
        time_engines(&program, &kernel, engine, &name, &columns, len, args.runs)?;
    Ok(Row {
        name,
        insts: program.insts.len(),
        optimized: analyzed.program.insts.len(),
        jit,
        quick,
        interp,
        native1,
        native_n,
        speedup,
        rust: (!rust.is_nan()).then_some(rust),
        wgsl: wgsl.map(|w| Wgsl { emit: w.emit, pipeline: w.pipeline, frame: wgsl_frame }),
        pixels: len,
    })
}

/// The WGSL backend's engine for a texture, built.
struct WgslEngine {
    engine: Box<dyn tcir::engine::Engine>,
    emit: f64,
    pipeline: f64,
}

/// The WGSL backend's engine for a texture, with the median time to print and validate
/// its shader and the time its pipeline took to build and first run; `None` (said once)
/// where there is no adapter.
#[cfg(feature = "wgsl")]
fn wgsl_engine(analyzed: &Analyzed, runs: usize) -> Result<Option<WgslEngine>> {
    let emit = median_secs(runs, || backend_wgsl::emit(analyzed).is_ok());
    let start = Instant::now();
    let built = backend_wgsl::Kernel::compile(analyzed).and_then(|k| {
        let one: Vec<Vec<i64>> = analyzed.program.inputs.values().map(|_| vec![0]).collect();
        let refs: Vec<&[i64]> = one.iter().map(|c| c.as_slice()).collect();
        tcir::engine::Engine::run(&k, &analyzed.program.default_params(), &refs, 1)
            .map_err(|e| backend_wgsl::GpuError::Rejected(e.to_string()))?;
        Ok(k)
    });
    match built {
        Ok(kernel) => {
            Ok(Some(WgslEngine { engine: Box::new(kernel), emit, pipeline: start.elapsed().as_secs_f64() }))
        }
        Err(e) => {
            static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
            if !SAID.swap(true, std::sync::atomic::Ordering::Relaxed) {
                say!("wgsl: {e}");
            }
            Ok(None)
        }
    }
}

#[cfg(not(feature = "wgsl"))]
fn wgsl_engine(_: &Analyzed, _: usize) -> Result<Option<WgslEngine>> {
    Ok(None)
}

/// Median seconds per frame of the interpreter, the kernel on one core and on all, and the
/// hand-written Rust (NaN where there is none), then the median of the rounds' ratios of
/// one core's time to all cores', then the WGSL engine's (NaN where there is none).
fn time_engines(
    program: &Verified,
    kernel: &backend_native::Kernel,
    wgsl: Option<&dyn tcir::engine::Engine>,
    name: &str,
    columns: &[Vec<i64>],
    len: usize,
    runs: usize,
) -> Result<[f64; 6]> {
    let params = program.default_params();
    let inputs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
    let words: Vec<Vec<u32>> =
        columns.iter().map(|c| c.iter().map(|&v| tcir::engine::to_word(v)).collect()).collect();
    let lane_refs: Vec<&[u32]> = words.iter().map(|c| c.as_slice()).collect();
    // The hand-written Rust reads the words as the signed values they hold.
    let lanes: Vec<Vec<i32>> = words.iter().map(|c| c.iter().map(|&w| w as i32).collect()).collect();
    // Into buffers allocated once, as a renderer (and the Rust below) does.
    let mut outs: Vec<Vec<u32>> = program.outputs.iter().map(|_| vec![0; len]).collect();
    let mut views: Vec<&mut [u32]> = outs.iter_mut().map(|c| c.as_mut_slice()).collect();
    // Each engine once, checked (and warming caches and code up), then one run of each
    // engine in turn, so that the machine's slow moments fall on all of them alike and the
    // ratios stay fair. All cores run first in each round, the interpreter next, so that
    // the pool's threads, which spin a while after a run, are asleep by the time the
    // kernel runs on one core.
    tcir::interp::run(program, &params, &inputs, len).map_err(tcir::engine::RunError::from)?;
    kernel.run_into(&params, &lane_refs, &mut views).map_err(tcir::engine::RunError::from)?;
    kernel.run_parallel_into(&params, &lane_refs, &mut views).map_err(tcir::engine::RunError::from)?;
    let mut rust_run = competitor(name, program, &lanes);
    if let Some(run) = rust_run.as_mut() {
        run();
    }
    if let Some(engine) = wgsl {
        tcir::harness::agree(&tcir::engine::Interp::new(program), engine, &params, &inputs, len)
            .map_err(|e| tcir::engine::RunError::engine("wgsl", e))?;
    }
    let mut times: [Vec<f64>; 5] = Default::default();
    for _ in 0..runs.max(1) {
        let mut time = |k: usize, f: &mut dyn FnMut()| {
            let t = Instant::now();
            f();
            times[k].push(t.elapsed().as_secs_f64());
        };
        time(2, &mut || {
            let _ = std::hint::black_box(kernel.run_parallel_into(&params, &lane_refs, &mut views));
        });
        time(0, &mut || {
            let _ = std::hint::black_box(tcir::interp::run(program, &params, &inputs, len));
        });
        time(1, &mut || {
            let _ = std::hint::black_box(kernel.run_into(&params, &lane_refs, &mut views));
        });
        if let Some(run) = rust_run.as_mut() {
            time(3, run);
        }
        if let Some(engine) = wgsl {
            time(4, &mut || {
                let _ = std::hint::black_box(engine.run(&params, &inputs, len));
            });
        }
    }
    // All cores against one: the median of each round's own ratio, which the machine's
    // slow moments move least.
    let mut speedups: Vec<f64> = times[1].iter().zip(&times[2]).map(|(one, all)| one / all).collect();
    let speedup = median(&mut speedups);
    let [interp, native1, native_n, rust, wgsl] = times.map(|mut t| median(&mut t));
    Ok([interp, native1, native_n, rust, speedup, wgsl])
}

/// The hand-written Rust version of a texture, ready to run on its input columns, where
/// one exists and the program declares the parameters it takes (by name).
fn competitor<'a>(name: &str, p: &Verified, lanes: &'a [Vec<i32>]) -> Option<Box<dyn FnMut() + 'a>> {
    use super::competitors::{self, CheckerParams, StripesParams};
    let col = |n: &str| p.input_id(n).map(|id| lanes[id.index()].as_slice());
    let param = |n: &str| p.param_id(n).map(|id| p.params[id].default as i32);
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
                phase: param("phase")?,
                freq: param("freq")?,
                duty: param("duty")?,
                dark: [param("dark.0")?, param("dark.1")?, param("dark.2")?],
                light: [param("light.0")?, param("light.1")?, param("light.2")?],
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
