//! Rendering: a texture program's pixel inputs for a surface, its runs through any
//! [`Engine`], and the shaded image its outputs make. What the command line's render,
//! gallery, bench and diverge share, and what a scene builds on.
//!
//! Today's surface is flat and screen-aligned: U and V grow with the pixel position, D is
//! one pixel's footprint in texture units, and the shading outputs become an RGB (or,
//! where the program writes opacity, RGBA) image.

mod image;
mod view;

pub use image::{write_animation, Image, WriteError};
pub use view::{View, ViewError};

use crate::registers::{self, Default};
use tcir::engine::{from_word, to_word, Engine, Interp, RunError};
use tcir::EntityRef;
use tcir::{Program, Verified};

const ONE: i64 = 1 << 16;

/// Where a flat surface lies in texture space and when.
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

impl Surface {
    /// The surface of frame `k` of an animation at `fps` frames a second: Time advanced by
    /// `k / fps` seconds, rounded down to the register's 1/65536 s.
    pub fn frame(&self, k: u32, fps: u16) -> Surface {
        Surface { time: self.time + (i64::from(k) << 16) / i64::from(fps.max(1)), ..*self }
    }

    /// Pixels in the frame.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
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

impl Sampling {
    /// Passes over the image a frame takes.
    pub fn passes(self) -> u32 {
        match self {
            Sampling::Super(n) => n.max(1) * n.max(1),
            Sampling::Filtered | Sampling::Point => 1,
        }
    }
}

/// The input columns for one filtered sample per pixel, in the program's input order.
pub fn surface_inputs(program: &Program, s: &Surface) -> Vec<Vec<i64>> {
    inputs(program, s, 1, (0, 0), footprint(s))
}

/// [`surface_inputs`] as the 32-bit words engines compute in ([`Engine::run_words`]): what
/// a renderer that keeps its columns from frame to frame holds.
pub fn surface_words(program: &Program, s: &Surface) -> Vec<Vec<u32>> {
    surface_inputs(program, s).iter().map(|c| c.iter().map(|&r| to_word(r)).collect()).collect()
}

/// One pixel's width in texture units, raw: the texture scale factor D of a flat,
/// screen-aligned surface.
pub fn footprint(s: &Surface) -> i64 {
    (s.scale / s.width.max(1) as i64).max(0)
}

/// The value an input has where the surface does not vary it: full intensity for the
/// lights, a normal facing the eye, the eye straight ahead at distance 1, zero for the rest.
fn flat_input(name: &str) -> i64 {
    if name.starts_with("I_") || name == "N_Z" || name == "E_Z" || name == "Dist" {
        ONE
    } else {
        0
    }
}

/// The input columns of one sample grid: sample `(i, j)` of an `n`×`n` grid in every
/// pixel, with texture scale `d` (raw).
fn inputs(program: &Program, s: &Surface, n: u32, (i, j): (u32, u32), d: i64) -> Vec<Vec<i64>> {
    let len = s.pixels();
    // u = (x + (i + 1/2) / n) * scale / width, rounded down, exactly in integers.
    let coord = |p: u32, k: u32| -> i64 {
        let num = (2 * (p as i128 * n as i128 + k as i128) + 1) * s.scale as i128;
        let den = 2 * n as i128 * s.width as i128;
        num.div_euclid(den).clamp(i32::MIN as i128, i32::MAX as i128) as i64
    };
    program
        .inputs
        .values()
        .map(|input| match input.name.as_str() {
            "U" => (0..len as u32).map(|p| coord(p % s.width, i)).collect(),
            "V" => (0..len as u32).map(|p| coord(p / s.width, j)).collect(),
            "D" => vec![d; len],
            "Time" => vec![s.time; len],
            name => vec![flat_input(name); len],
        })
        .collect()
}

/// The outputs an image is made of, in its channel order.
const SHADING: [&str; 4] = ["D_Red", "D_Green", "D_Blue", "Opacity"];

/// Where a shading output's column comes from: the program's output `k`, where it writes
/// it, else the output's default: an input's column, or a constant raw value.
enum Source {
    Output(usize),
    Input(tcir::ir::InputId),
    Raw(i64),
}

impl Source {
    fn of(program: &Program, name: &str) -> Source {
        if let Some(k) = program.outputs.iter().position(|o| o.name == name) {
            return Source::Output(k);
        }
        match registers::output(name).map(|o| o.default) {
            Some(Default::Input(input)) => match program.input_id(input) {
                Some(id) => Source::Input(id),
                None => Source::Raw(flat_input(input)),
            },
            Some(Default::Raw(raw)) => Source::Raw(raw),
            None => Source::Raw(0),
        }
    }
}

/// The column of shading output `name` for one run (see [`Source`]).
fn channel<'a>(
    program: &Program,
    out: &'a tcir::interp::Outputs,
    cols: &[&'a [i64]],
    name: &str,
    len: usize,
) -> std::borrow::Cow<'a, [i64]> {
    use std::borrow::Cow;
    match Source::of(program, name) {
        Source::Output(k) => Cow::Borrowed(&out.columns[k]),
        Source::Input(id) => Cow::Borrowed(cols[id.index()]),
        Source::Raw(raw) => Cow::Owned(vec![raw; len]),
    }
}

/// One filtered pass of `engine`'s program over input words `cols` (from
/// [`surface_words`]), as 8-bit RGBA: the bytes [`shade_with_progress`] and
/// [`Image::to_rgba8`] give, without the image between them (what an editor redraws). The
/// pixels run in batches shared among cores, each batch's words in cache from the engine
/// to its bytes.
pub fn shade_rgba8(engine: &dyn Engine, params: &[i64], cols: &[Vec<u32>]) -> Result<Vec<u8>, RunError> {
    use rayon::prelude::*;
    const BATCH: usize = 4096;
    let program: &Program = engine.program();
    let len = cols.first().map_or(0, Vec::len);
    let sources: Vec<Source> = SHADING.iter().map(|name| Source::of(program, name)).collect();
    let mut bytes = vec![255u8; len * 4];
    bytes.par_chunks_mut(BATCH * 4).enumerate().try_for_each(|(k, chunk)| {
        let range = k * BATCH..(k * BATCH + chunk.len() / 4);
        let n = range.len();
        let refs: Vec<&[u32]> = cols.iter().map(|c| &c[range.clone()]).collect();
        let mut out: Vec<Vec<u32>> = program.outputs.iter().map(|_| vec![0; n]).collect();
        let mut views: Vec<&mut [u32]> = out.iter_mut().map(Vec::as_mut_slice).collect();
        engine.run_words(params, &refs, &mut views, n)?;
        // round(r / 65536 * 255) for r in [0, 65536], exactly as the image's f64 gives it
        // (r * 255 fits a double's mantissa): half up is floor(x + 1/2).
        let byte = |raw: i64| ((raw.clamp(0, ONE) * 255 + ONE / 2) >> 16) as u8;
        for (c, source) in sources.iter().enumerate() {
            let (words, ty) = match *source {
                Source::Output(k) => (&out[k][..], program.ty(program.outputs[k].value)),
                Source::Input(id) => (refs[id.index()], program.inputs[id].ty),
                Source::Raw(raw) => {
                    let b = byte(raw);
                    (0..n).for_each(|p| chunk[p * 4 + c] = b);
                    continue;
                }
            };
            for (p, &w) in words.iter().enumerate() {
                chunk[p * 4 + c] = byte(from_word(w, ty));
            }
        }
        Ok::<(), RunError>(())
    })?;
    Ok(bytes)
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
    let len = s.pixels();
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
            for (c, name) in SHADING.iter().enumerate() {
                for (p, &raw) in channel(program, &out, &refs, name, len).iter().enumerate() {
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
