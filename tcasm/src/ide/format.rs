//! The canonical layout of T-code, as the stdlib writes it: one space after the head, `, `
//! between operands, `; ` before the literals, ` = ` in definitions, macro and conditional
//! bodies indented four spaces, a line's comment kept in its column where the code leaves
//! room. A line that does not lex is left as it is, so formatting never loses text.

use crate::lexer::{self, Tok};

const INDENT: &str = "    ";

/// `text` laid out canonically.
pub fn format(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut depth = 0usize;
    for raw in text.split_inclusive('\n') {
        let (line, ending) = match raw.strip_suffix("\r\n") {
            Some(l) => (l, "\r\n"),
            None => match raw.strip_suffix('\n') {
                Some(l) => (l, "\n"),
                None => (raw, ""),
            },
        };
        out.push_str(&format_line(line, &mut depth));
        out.push_str(ending);
    }
    if !out.is_empty() && !out.ends_with('\n') {
        out.push('\n');
    }
    out
}

/// One line without its ending; `depth` is the indentation level, updated by the line.
fn format_line(line: &str, depth: &mut usize) -> String {
    let (code, comment) = split_comment(line);
    let mut toks = Vec::new();
    for t in lexer::tokens(code) {
        match t {
            Ok((_, Tok::Newline, _)) => {}
            Ok((l, tok, r)) => toks.push((tok, &code[l..r])),
            // A line that does not lex is the user's to fix: kept as written, but for the
            // spaces and tabs at its end (which the lexer skips, so it still does not lex).
            Err(_) => return line.trim_end_matches([' ', '\t', '\x0c']).to_string(),
        }
    }
    let head = match toks.first() {
        Some((Tok::Ident(h), _)) => Some(*h),
        _ => None,
    };
    let closes = matches!(head, Some("endmacro" | "endif" | "else"));
    let opens = matches!(head, Some("macro" | "else")) || head.is_some_and(|h| h.starts_with("if_"));
    if closes {
        *depth = depth.saturating_sub(1);
    }
    let indent = INDENT.repeat(*depth);
    if opens {
        *depth += 1;
    }
    let mut s = String::new();
    if !toks.is_empty() {
        s.push_str(&indent);
        s.push_str(&join(&toks));
    }
    match comment {
        None => s,
        Some(c) if toks.is_empty() => {
            // A comment line takes the indentation of the code around it.
            let here = if closes || opens { &indent } else { &INDENT.repeat(*depth) };
            format!("{here}{}", c.trim_end())
        }
        Some(c) => {
            // Where the code still leaves room, the comment keeps its column.
            let column = code.chars().count();
            let width = s.chars().count();
            let pad = if column > width { column - width } else { 1 };
            format!("{s}{}{}", " ".repeat(pad), c.trim_end())
        }
    }
}

/// Tokens joined with the canonical spacing.
fn join(toks: &[(Tok<'_>, &str)]) -> String {
    let mut s = String::new();
    for (i, (tok, text)) in toks.iter().enumerate() {
        match tok {
            Tok::Comma => s.push(','),
            Tok::Semi => s.push(';'),
            Tok::Eq => s.push_str(" ="),
            _ => {
                if i > 0 {
                    s.push(' ');
                }
                s.push_str(text);
            }
        }
    }
    s
}

/// A line's code and its comment (from a `#` outside a string).
fn split_comment(line: &str) -> (&str, Option<&str>) {
    let mut in_str = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => in_str = !in_str,
            '#' if !in_str => return (&line[..i], Some(&line[i..])),
            _ => {}
        }
    }
    (line, None)
}

#[cfg(test)]
mod tests {
    use super::format;

    #[test]
    fn spacing_is_canonical() {
        assert_eq!(format("  swave R,U,D; swave_params\n"), "swave R, U, D; swave_params\n");
        assert_eq!(format("param  c=-0.8 ,0.156"), "param c = -0.8, 0.156\n");
        assert_eq!(format("mul   T,R,S   # both\n"), "mul T, R, S   # both\n");
        assert_eq!(
            format("macro m a;k\nlocal t\n  # body\nmul t,a;k\nendmacro\n"),
            "macro m a; k\n    local t\n    # body\n    mul t, a; k\nendmacro\n"
        );
        assert_eq!(
            format("if_lt U; 0.5\nset R; 1\nelse\nset R; 0\nendif\n"),
            "if_lt U; 0.5\n    set R; 1\nelse\n    set R; 0\nendif\n"
        );
    }

    #[test]
    fn what_does_not_lex_is_kept() {
        assert_eq!(format("mul X, @ Y\r\n"), "mul X, @ Y\r\n");
        // A vertical tab is no space to the lexer: the line stays as it is.
        assert_eq!(format("    macro m a\x0b\nU\n"), "    macro m a\x0b\nU\n");
        assert_eq!(format("include \"a b.tc\"  # c\n"), "include \"a b.tc\"  # c\n");
    }

    /// The stdlib is the canonical layout, but for the checkerboard, which is written as
    /// the original T-code listing was; formatting it keeps its program.
    #[test]
    fn the_stdlib_is_canonical() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
        let files: Vec<(String, String)> = [dir.clone(), dir.join("lighting")]
            .iter()
            .flat_map(|d| std::fs::read_dir(d).unwrap())
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "tc"))
            .map(|path| {
                (
                    path.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read_to_string(&path).unwrap(),
                )
            })
            .collect();
        let others: Vec<(&str, &str)> =
            files.iter().filter(|(n, _)| n == "macros.tc").map(|(n, t)| (n.as_str(), t.as_str())).collect();
        for (name, text) in &files {
            let (name, text) = (name.clone(), text.clone());
            let formatted = format(&text);
            if name == "checker.tc" {
                assert_ne!(formatted, text);
                assert_eq!(format(&formatted), formatted);
                let before = crate::compile_str(&name, &text, &others).program.expect("compiles");
                let after = crate::compile_str(&name, &formatted, &others).program.expect("compiles");
                assert_eq!(before.program().insts, after.program().insts);
            } else {
                assert_eq!(formatted, text, "{name} is not laid out canonically");
            }
        }
    }

    #[test]
    fn formatting_twice_changes_nothing() {
        let text = "macro   ramp t;r0,g0\n lerp D_Red,t;r0,g0    # x\nendmacro\n\n\nset A;1";
        let once = format(text);
        assert_eq!(format(&once), once);
    }
}
