//! Shaded images and the PNGs they are written to.

use std::path::{Path, PathBuf};

/// A shaded image: linear channel values in [0, 1], four per pixel (RGBA).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f64>,
    /// Whether the program writes opacity.
    pub alpha: bool,
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("cannot write `{}`: {source}", path.display())]
    Png { path: PathBuf, source: png::EncodingError },
    #[error("no frames to write to `{}`", path.display())]
    NoFrames { path: PathBuf },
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
    pub fn write_png(&self, path: &Path) -> Result<(), WriteError> {
        write_animation(path, std::slice::from_ref(self), 1)
    }
}

/// Writes frames as an animated PNG (a plain PNG for one frame), `fps` frames a second,
/// looping forever.
pub fn write_animation(path: &Path, frames: &[Image], fps: u16) -> Result<(), WriteError> {
    let first = frames.first().ok_or_else(|| WriteError::NoFrames { path: path.to_path_buf() })?;
    encode(path, first, frames, fps).map_err(|source| WriteError::Png { path: path.to_path_buf(), source })
}

fn encode(path: &Path, first: &Image, frames: &[Image], fps: u16) -> Result<(), png::EncodingError> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), first.width, first.height);
    enc.set_color(if first.alpha { png::ColorType::Rgba } else { png::ColorType::Rgb });
    enc.set_depth(png::BitDepth::Eight);
    if frames.len() > 1 {
        enc.set_animated(frames.len() as u32, 0)?;
        enc.set_frame_delay(1, fps.max(1))?;
    }
    let mut w = enc.write_header()?;
    for f in frames {
        w.write_image_data(&f.png_data())?;
    }
    w.finish()
}
