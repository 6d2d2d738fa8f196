//! The `pp5sim` command line: run listings on a simulated Pixel-Planes 5, show routines and
//! their costs.

use pp5sim::isa::{parse, Timing};
use pp5sim::routines::{self, Asm, Cond, Field, Sign};
use pp5sim::sim::{Frame, Program};
use std::process::ExitCode;
use std::time::Instant;

const USAGE: &str = "\
usage:
  pp5sim run LISTING [--frame WxH] [--renderers N] [--dump OFFSET:WIDTH[:s]]... [--at X,Y]
                     [--png OFFSET:WIDTH FILE]
      Run a listing on every 128x128 region of a frame (default 128x128), print the cycle
      count and the machine time, and print fields: at one pixel (--at) or as the frame's
      first 8x8 pixels. --png writes a field, scaled to 0-255, as a grey image.
  pp5sim show ROUTINE WIDTH
      Print the listing of a bit-serial routine: add, sub, neg, lt, min, mul, smul, div,
      sqrt, lookup.
  pp5sim costs
      Print the cycle costs of the routines as a Markdown table.";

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

fn run(args: &[String]) -> Result<(), String> {
    let timing = Timing::default();
    match args.first().map(String::as_str) {
        Some("run") => {
            let path = args.get(1).ok_or(USAGE)?;
            let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read `{path}`: {e}"))?;
            let listing = parse(&text).map_err(|e| format!("{path}:{e}"))?;
            let (mut w, mut h, mut renderers, mut at) = (128, 128, 1, None);
            let mut dumps = Vec::new();
            let mut png_out = None;
            let mut i = 2;
            while i < args.len() {
                let value = || args.get(i + 1).cloned().ok_or_else(|| format!("{} needs a value", args[i]));
                match args[i].as_str() {
                    "--frame" => (w, h) = pair(&value()?, 'x', "--frame")?,
                    "--renderers" => {
                        renderers = value()?.parse().map_err(|_| "--renderers: expected a number")?
                    }
                    "--dump" => dumps.push(field_spec(&value()?)?),
                    "--at" => at = Some(pair(&value()?, ',', "--at")?),
                    "--png" => {
                        let spec = field_spec(&value()?)?;
                        let file = args.get(i + 2).cloned().ok_or("--png needs OFFSET:WIDTH FILE")?;
                        png_out = Some((spec, file));
                        i += 1;
                    }
                    other => return Err(format!("unknown option `{other}`\n{USAGE}")),
                }
                i += 2;
            }
            if w == 0 || h == 0 || w > 4096 || h > 4096 {
                return Err("--frame: from 1x1 to 4096x4096".into());
            }
            let program = Program::new(&listing, &timing);
            let mut frame = Frame::new(w, h);
            let t = Instant::now();
            frame.run(&program);
            let wall = t.elapsed().as_secs_f64();
            let secs = frame.seconds(&program, renderers, &timing);
            println!(
                "{} instructions, {} cycles per region; {} regions on {} renderer(s): {:.3} ms at {} MHz (simulated in {:.3} s)",
                listing.instrs().count(),
                program.cycles,
                frame.regions.len(),
                renderers,
                secs * 1e3,
                timing.clock_hz / 1_000_000,
                wall
            );
            for &(o, fw, sgn) in &dumps {
                match at {
                    Some((x, y)) if x < w && y < h => {
                        println!("m{o}:{fw} at ({x}, {y}) = {}", frame.field(x, y, o, fw, sgn))
                    }
                    Some(_) => return Err("--at lies outside the frame".into()),
                    None => {
                        println!("m{o}:{fw}, top-left 8x8:");
                        for y in 0..h.min(8) {
                            let row: Vec<String> = (0..w.min(8))
                                .map(|x| format!("{:>8}", frame.field(x, y, o, fw, sgn)))
                                .collect();
                            println!("{}", row.join(""));
                        }
                    }
                }
            }
            if let Some(((o, fw, sgn), file)) = png_out {
                let img = frame.field_image(o, fw, sgn);
                let (lo, hi) = img.iter().fold((i64::MAX, i64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
                let span = (hi - lo).max(1) as f64;
                let bytes: Vec<u8> =
                    img.iter().map(|&v| ((v - lo) as f64 / span * 255.0).round() as u8).collect();
                let f = std::fs::File::create(&file).map_err(|e| format!("cannot create `{file}`: {e}"))?;
                let mut enc = png::Encoder::new(std::io::BufWriter::new(f), w as u32, h as u32);
                enc.set_color(png::ColorType::Grayscale);
                let mut wr = enc.write_header().map_err(|e| e.to_string())?;
                wr.write_image_data(&bytes).map_err(|e| e.to_string())?;
                wr.finish().map_err(|e| e.to_string())?;
                println!("wrote {file}");
            }
            Ok(())
        }
        Some("show") => {
            let (name, width) = match (args.get(1), args.get(2).and_then(|w| w.parse::<u8>().ok())) {
                (Some(n), Some(w)) if (1..=32).contains(&w) => (n.as_str(), w),
                _ => return Err(format!("show takes a routine and a width from 1 to 32\n{USAGE}")),
            };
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
                "sqrt" if width <= 16 && width % 2 == 0 => asm.sqrt(
                    Field::new(128, width / 2),
                    a,
                    Field::new(64, width + 2),
                    Field::new(144, width + 2),
                ),
                "lookup" if width <= 8 => {
                    let table: Vec<i64> = (0..1i64 << width).map(|i| i * i).collect();
                    asm.lookup(Field::new(128, 16), a, &table, 200)
                }
                _ => return Err(format!("no routine `{name}` at {width} bits\n{USAGE}")),
            }
            print!("{}", asm.listing);
            eprintln!("{} cycles", asm.cycles());
            Ok(())
        }
        Some("costs") => {
            print!("{}", routines::cost_table());
            Ok(())
        }
        _ => Err(USAGE.into()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
