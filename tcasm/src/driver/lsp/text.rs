//! Positions: the protocol counts lines and columns (in UTF-16 code units, or bytes where
//! the client takes UTF-8); the front end counts bytes.

use lsp_types::{Position, Range};

/// How columns are counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Utf8,
    Utf16,
}

/// A text's line starts, to turn byte offsets into positions and back.
#[derive(Clone, Debug)]
pub struct Lines<'t> {
    text: &'t str,
    starts: Vec<usize>,
    encoding: Encoding,
}

impl<'t> Lines<'t> {
    pub fn new(text: &'t str, encoding: Encoding) -> Lines<'t> {
        let starts = std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
        Lines { text, starts, encoding }
    }

    /// The position of byte `offset` (clamped to the text, and to a character boundary).
    pub fn position(&self, offset: usize) -> Position {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let prefix = &self.text[self.starts[line]..offset];
        let column = match self.encoding {
            Encoding::Utf8 => prefix.len(),
            Encoding::Utf16 => prefix.encode_utf16().count(),
        };
        Position { line: line as u32, character: column as u32 }
    }

    pub fn range(&self, span: &std::ops::Range<usize>) -> Range {
        Range { start: self.position(span.start), end: self.position(span.end) }
    }

    /// The byte offset of `p`: a column past its line's end is the line's end, a line past
    /// the text's end is the text's end.
    pub fn offset(&self, p: Position) -> usize {
        let Some(&start) = self.starts.get(p.line as usize) else {
            return self.text.len();
        };
        let end = self.starts.get(p.line as usize + 1).map_or(self.text.len(), |&e| e - 1);
        let line = &self.text[start..end];
        let mut units = 0usize;
        for (i, c) in line.char_indices() {
            if units >= p.character as usize {
                return start + i;
            }
            units += match self.encoding {
                Encoding::Utf8 => c.len_utf8(),
                Encoding::Utf16 => c.len_utf16(),
            };
        }
        end
    }

    /// The number of lines.
    pub fn len(&self) -> usize {
        self.starts.len()
    }

    pub fn is_empty(&self) -> bool {
        self.text.is_empty()
    }

    /// The byte span of line `line`, without its ending.
    pub fn line_span(&self, line: usize) -> std::ops::Range<usize> {
        let start = self.starts[line];
        let end = self.starts.get(line + 1).map_or(self.text.len(), |&e| e - 1);
        let end = if self.text[start..end].ends_with('\r') { end - 1 } else { end };
        start..end
    }
}

/// Applies one change from the client: `range` replaced by `text` (the whole document
/// where there is no range).
pub fn apply(doc: &mut String, range: Option<Range>, text: &str, encoding: Encoding) {
    match range {
        None => *doc = text.to_string(),
        Some(r) => {
            let lines = Lines::new(doc, encoding);
            let (a, b) = (lines.offset(r.start), lines.offset(r.end));
            let (a, b) = (a.min(b), a.max(b));
            doc.replace_range(a..b, text);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_round_trip() {
        let text = "set A; 1\n# é𝄞 x\r\nmul B, A; 2";
        for enc in [Encoding::Utf8, Encoding::Utf16] {
            let l = Lines::new(text, enc);
            for (i, _) in text.char_indices() {
                assert_eq!(l.offset(l.position(i)), i, "{enc:?} {i}");
            }
        }
        let l = Lines::new(text, Encoding::Utf16);
        // `x` after é (1 unit) and 𝄞 (2 units), a space and `# `.
        let x = text.find('x').unwrap();
        assert_eq!(l.position(x), Position { line: 1, character: 6 });
        assert_eq!(l.offset(Position { line: 1, character: 99 }), text.find('\r').unwrap() + 1);
        assert_eq!(l.offset(Position { line: 9, character: 0 }), text.len());
    }

    #[test]
    fn changes_apply() {
        let mut doc = "set A; 1\nmul B, A; 2\n".to_string();
        let r = Range { start: Position { line: 1, character: 4 }, end: Position { line: 1, character: 5 } };
        apply(&mut doc, Some(r), "C", Encoding::Utf16);
        assert_eq!(doc, "set A; 1\nmul C, A; 2\n");
        apply(&mut doc, None, "x", Encoding::Utf16);
        assert_eq!(doc, "x");
    }
}
