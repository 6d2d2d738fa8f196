//! The `pp5sim` command line: run listings on a simulated Pixel-Planes 5, show routines and
//! their costs.

use clap::{Parser, Subcommand};
use pp5sim::isa::{parse, Timing};
use pp5sim::routines::{self, Asm, Cond, Field, Sign};
use pp5sim::sim::{Frame, Program};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// A model of the Pixel-Planes 5 Renderer: run micro-instruction listings on a simulated
/// machine, show its bit-serial routines and their costs.
#[derive(Parser, Debug)]
#[command(name = "pp5sim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a listing on every 128x128 region of a frame, print the cycle count and the
    /// machine time, and print fields: at one pixel (--at) or as the frame's first 8x8
    /// pixels.
    Run {
        /// The listing to run.
        listing: PathBuf,
        /// The frame's size, WxH (up to 4096x4096).
        #[arg(long, default_value = "128x128", value_parser = |s: &str| pair(s, 'x', "--frame"))]
        frame: (usize, usize),
        /// Renderers sharing the frame's regions.
        #[arg(long, default_value = "1", value_parser = clap::value_parser!(u32).range(1..=1024))]
        renderers: u32,
        /// A field to print: OFFSET:WIDTH, or OFFSET:WIDTH:s for a signed one.
        #[arg(long, value_parser = field_spec)]
        dump: Vec<(usize, usize, bool)>,
        /// Print the fields at this pixel, X,Y, instead of the top-left 8x8.
        #[arg(long, value_parser = |s: &str| pair(s, ',', "--at"))]
        at: Option<(usize, usize)>,
        /// Write a field, scaled to 0-255, as a grey PNG: OFFSET:WIDTH[:s] FILE.
        #[arg(long, num_args = 2, value_names = ["FIELD", "FILE"])]
        png: Vec<String>,
    },
    /// Print the listing of a bit-serial routine (its cycle count on standard error).
    Show {
        /// add, sub, neg, lt, min, mul, smul, div, sqrt or lookup.
        routine: String,
        /// The operands' width in bits, 1 to 32.
        #[arg(value_parser = clap::value_parser!(u8).range(1..=32))]
        width: u8,
    },
    /// Print the cycle costs of the routines as a Markdown table.
    Costs,
}

fn field_spec(s: &str) -> Result<(usize, usize, bool), String> {
    let parts: Vec<&str> = s.split(':').collect();
    let num = |t: &str| t.parse::<usize>().map_err(|_| format!("`{s}`: expected OFFSET:WIDTH[:s]"));
    match parts.as_slice() {
        [o, w] => Ok((num(o)?, num(w)?, false)),
        [o, w, "s"] => Ok((num(o)?, num(w)?, true)),
        _ => Err(format!("`{s}`: expected OFFSET:WIDTH[:s]")),
    }
    .and_then(|(o, w, sgn)| {
        if w == 0 || w > 64 || o + w > pp5sim::isa::MEM_BITS {
            Err(format!("`{s}`: a field is 1 to 64 bits inside the 208 bits of pixel memory"))
        } else {
            Ok((o, w, sgn))
        }
    })
}

fn pair(s: &str, sep: char, what: &str) -> Result<(usize, usize), String> {
    let (a, b) = s.split_once(sep).ok_or_else(|| format!("{what} `{s}`: expected A{sep}B"))?;
    match (a.parse(), b.parse()) {
        (Ok(a), Ok(b)) => Ok((a, b)),
        _ => Err(format!("{what} `{s}`: expected two numbers")),
    }
}

fn run(command: Command, out: &mut String) -> Result<(), String> {
    let timing = Timing::default();
    match command {
        Command::Run { listing, frame, renderers, dump, at, png } => {
            let png_out = match png.as_slice() {
                [spec, file] => Some((field_spec(spec)?, file.clone())),
                _ => None,
            };
            run_listing(&listing, frame, renderers as usize, &dump, at, png_out, &timing, out)
        }
        Command::Show { routine, width } => show(&routine, width, out),
        Command::Costs => {
            out.push_str(&routines::cost_table());
            Ok(())
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn run_listing(
    path: &std::path::Path,
    (w, h): (usize, usize),
    renderers: usize,
    dumps: &[(usize, usize, bool)],
    at: Option<(usize, usize)>,
    png_out: Option<((usize, usize, bool), String)>,
    timing: &Timing,
    out: &mut String,
) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
    let listing = parse(&text).map_err(|e| format!("{}:{e}", path.display()))?;
    if w == 0 || h == 0 || w > 4096 || h > 4096 {
        return Err("--frame: from 1x1 to 4096x4096".into());
    }
    let program = Program::new(&listing, timing);
    let mut frame = Frame::new(w, h);
    let t = Instant::now();
    frame.run(&program);
    let wall = t.elapsed().as_secs_f64();
    let secs = frame.seconds(&program, renderers, timing);
    let _ = writeln!(
        out,
        "{} instructions, {} cycles per region; {} regions on {} renderer(s): {:.3} ms at {} MHz (simulated in {:.3} s)",
        listing.instrs().count(),
        program.cycles,
        frame.regions.len(),
        renderers,
        secs * 1e3,
        timing.clock_hz / 1_000_000,
        wall
    );
    for &(o, fw, sgn) in dumps {
        match at {
            Some((x, y)) if x < w && y < h => {
                let _ = writeln!(out, "m{o}:{fw} at ({x}, {y}) = {}", frame.field(x, y, o, fw, sgn));
            }
            Some(_) => return Err("--at lies outside the frame".into()),
            None => {
                let _ = writeln!(out, "m{o}:{fw}, top-left 8x8:");
                for y in 0..h.min(8) {
                    let row: Vec<String> =
                        (0..w.min(8)).map(|x| format!("{:>8}", frame.field(x, y, o, fw, sgn))).collect();
                    let _ = writeln!(out, "{}", row.join(""));
                }
            }
        }
    }
    if let Some(((o, fw, sgn), file)) = png_out {
        write_png(&frame, (o, fw, sgn), w, h, &file)?;
        let _ = writeln!(out, "wrote {file}");
    }
    Ok(())
}

fn write_png(
    frame: &Frame,
    (o, fw, sgn): (usize, usize, bool),
    w: usize,
    h: usize,
    file: &str,
) -> Result<(), String> {
    let img = frame.field_image(o, fw, sgn);
    let (lo, hi) = img.iter().fold((i64::MAX, i64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    let span = (hi - lo).max(1) as f64;
    let bytes: Vec<u8> = img.iter().map(|&v| ((v - lo) as f64 / span * 255.0).round() as u8).collect();
    let f = std::fs::File::create(file).map_err(|e| format!("cannot create `{file}`: {e}"))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w as u32, h as u32);
    enc.set_color(png::ColorType::Grayscale);
    let mut wr = enc.write_header().map_err(|e| e.to_string())?;
    wr.write_image_data(&bytes).map_err(|e| e.to_string())?;
    wr.finish().map_err(|e| e.to_string())
}

fn show(name: &str, width: u8, out: &mut String) -> Result<(), String> {
    let (a, b) = (Field::new(0, width), Field::new(64, width));
    let mut asm = Asm::new();
    asm.comment(format!("{name}, {width} bits: a = m0.., b = m64..; result at m128.."));
    let d = Field::new(128, width);
    match name {
        "add" => asm.add(d, a, b, Sign::Unsigned),
        "sub" => asm.sub(d, a, b, Sign::Unsigned),
        "neg" => asm.neg(d, a, Sign::Signed),
        "lt" => asm.compare(Cond::Lt, a, b, Sign::Signed),
        "min" => asm.min(d, a, b, Sign::Signed),
        "mul" | "smul" if width <= 16 => {
            let sign = if name == "mul" { Sign::Unsigned } else { Sign::Signed };
            asm.mul(Field::new(128, 2 * width), a, b, sign, 200)
        }
        "div" if width <= 16 => asm.div(
            Field::new(128, width),
            Field::new(160, width),
            a,
            b,
            Field::new(64 + width, 2 * width + 1),
            Field::new(176, width + 1),
        ),
        "sqrt" if width <= 16 && width % 2 == 0 => {
            asm.sqrt(Field::new(128, width / 2), a, Field::new(64, width + 2), Field::new(144, width + 2))
        }
        "lookup" if width <= 8 => {
            let table: Vec<i64> = (0..1i64 << width).map(|i| i * i).collect();
            asm.lookup(Field::new(128, 16), a, &table, 200)
        }
        _ => {
            return Err(format!(
                "no routine `{name}` at {width} bits: add, sub, neg, lt, min (any width), mul, smul, div (up to 16), sqrt (even, up to 16), lookup (up to 8)"
            ))
        }
    }
    out.push_str(&asm.listing.to_string());
    eprintln!("{} cycles", asm.cycles());
    Ok(())
}

fn main() -> ExitCode {
    let Some(command) = Cli::parse().command else {
        eprintln!("usage: pp5sim run LISTING | show ROUTINE WIDTH | costs (pp5sim --help says more)");
        return ExitCode::FAILURE;
    };
    let mut out = String::new();
    let result = run(command, &mut out);
    // What was printed goes out even before an error; a reader that closed the pipe
    // (`pp5sim show mul 8 | head`) ends it quietly.
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_all(out.as_bytes()).and_then(|()| stdout.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: cannot write to standard output: {e}");
            return ExitCode::FAILURE;
        }
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
