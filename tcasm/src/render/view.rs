//! How a texture file asks to be viewed: a comment line such as
//! `# view: uv-scale=4 time=0.5`, read once by the front end ([`crate::compile`]) and
//! kept on the [`Compilation`](crate::Compilation).

use super::Surface;
use std::ops::Range;
use tcir::types::{parse_decimal, Fixed, LiteralError, Rounding};

/// The part of texture space a flat surface shows, and when: a texture's own view, with
/// the defaults for what its `# view:` line leaves out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct View {
    /// Texture units across the image's width, raw s15.16.
    pub uv_scale: i64,
    /// The time input, raw s15.16.
    pub time: i64,
}

/// What is wrong with a word of a `# view:` line, and where (a byte range of the source).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ViewError {
    #[error("unknown view setting `{key}`; a view sets uv-scale and time")]
    UnknownKey { key: String, span: Range<usize> },
    #[error("view setting `{key}`: {source}")]
    BadValue { key: &'static str, source: LiteralError, span: Range<usize> },
    #[error("view setting `{word}` has no value; write NAME=VALUE")]
    NoValue { word: String, span: Range<usize> },
}

impl ViewError {
    /// Where the word is in the source text.
    pub fn span(&self) -> Range<usize> {
        match self {
            ViewError::UnknownKey { span, .. }
            | ViewError::BadValue { span, .. }
            | ViewError::NoValue { span, .. } => span.clone(),
        }
    }
}

impl View {
    /// A view for a file that gives none: four texture units across, at time zero.
    pub const DEFAULT: View = View { uv_scale: 4 << 16, time: 0 };

    /// Reads the first `# view:` line of a source text, if any; what it does not set keeps
    /// its default. Returns the view and what was wrong with its words.
    pub fn parse(text: &str) -> (View, Vec<ViewError>) {
        let mut view = View::DEFAULT;
        let mut errors = Vec::new();
        let mut offset = 0;
        for line in text.split_inclusive('\n') {
            let trimmed = line.trim_start();
            if let Some(rest) = trimmed.strip_prefix("# view:") {
                let base = offset + (line.len() - trimmed.len()) + "# view:".len();
                view.read_words(rest, base, &mut errors);
                break;
            }
            offset += line.len();
        }
        (view, errors)
    }

    fn read_words(&mut self, line: &str, base: usize, errors: &mut Vec<ViewError>) {
        let mut at = 0;
        for word in line.split_whitespace() {
            let start = base + at + line[at..].find(word).unwrap_or(0);
            at = start - base + word.len();
            let span = start..start + word.len();
            let Some((key, value)) = word.split_once('=') else {
                errors.push(ViewError::NoValue { word: word.to_string(), span });
                continue;
            };
            let (key, slot) = match key {
                "uv-scale" => ("uv-scale", &mut self.uv_scale),
                "time" => ("time", &mut self.time),
                _ => {
                    errors.push(ViewError::UnknownKey { key: key.to_string(), span });
                    continue;
                }
            };
            match parse_decimal(value, Fixed::DEFAULT, Rounding::Nearest) {
                Ok(raw) => *slot = raw,
                Err(source) => errors.push(ViewError::BadValue { key, source, span }),
            }
        }
    }

    /// The surface of `width`×`height` pixels showing this view.
    pub fn surface(&self, width: u32, height: u32) -> Surface {
        Surface { width, height, scale: self.uv_scale, time: self.time }
    }
}

impl Default for View {
    fn default() -> View {
        View::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_view_line_sets_what_it_names_and_the_rest_keeps_its_default() {
        let (v, errors) = View::parse("# Wood.\n  # view: time=0.5\nmul D_Red, U; 2\n");
        assert_eq!((v, errors), (View { uv_scale: 4 << 16, time: 1 << 15 }, vec![]));
        assert_eq!(View::parse("copy D_Red, U\n"), (View::DEFAULT, vec![]));
        // Only the first view line counts.
        let (v, _) = View::parse("# view: uv-scale=8\n# view: uv-scale=2\n");
        assert_eq!(v.uv_scale, 8 << 16);
    }

    #[test]
    fn each_bad_word_is_named_at_its_place() {
        let text = "# view: uv-scale=x  zoom=2 time";
        let (v, errors) = View::parse(text);
        assert_eq!(v, View::DEFAULT);
        let words: Vec<&str> = errors.iter().map(|e| &text[e.span()]).collect();
        assert_eq!(words, ["uv-scale=x", "zoom=2", "time"]);
        assert!(matches!(errors[0], ViewError::BadValue { key: "uv-scale", .. }));
        assert!(matches!(&errors[1], ViewError::UnknownKey { key, .. } if key == "zoom"));
        assert!(matches!(errors[2], ViewError::NoValue { .. }));
    }
}
