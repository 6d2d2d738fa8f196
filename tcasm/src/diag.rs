//! Diagnostics: every error carries a labelled source span, and all of a file's errors are
//! reported together. Only the front end and the command line know codespan.

use crate::ast::Span;
use codespan_reporting::diagnostic::{Diagnostic, Label, Severity};
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term;

pub type FileId = usize;
pub type Files = SimpleFiles<String, String>;

/// A span in a particular file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    pub file: FileId,
    pub span: Span,
}

impl Loc {
    pub fn new(file: FileId, span: Span) -> Loc {
        Loc { file, span }
    }
}

/// The diagnostics of one compilation.
#[derive(Debug, Default)]
pub struct Diags {
    pub list: Vec<Diagnostic<FileId>>,
}

impl Diags {
    /// Adds an error with its primary label; returns it for notes and more labels.
    pub fn error(
        &mut self,
        loc: &Loc,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> &mut Diagnostic<FileId> {
        self.push(Diagnostic::error(), loc, message.into(), label.into())
    }

    /// Adds a warning: the program still compiles.
    pub fn warning(
        &mut self,
        loc: &Loc,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> &mut Diagnostic<FileId> {
        self.push(Diagnostic::warning(), loc, message.into(), label.into())
    }

    fn push(
        &mut self,
        d: Diagnostic<FileId>,
        loc: &Loc,
        message: String,
        label: String,
    ) -> &mut Diagnostic<FileId> {
        let primary = Label::primary(loc.file, loc.span.clone()).with_message(label);
        self.list.push(d.with_message(message).with_labels(vec![primary]));
        self.list.last_mut().expect("just pushed")
    }

    pub fn has_errors(&self) -> bool {
        self.list.iter().any(|d| d.severity >= Severity::Error)
    }

    /// Orders diagnostics by file and position, keeping the order of those at one place.
    pub fn sort(&mut self) {
        self.list.sort_by_key(|d| d.labels.first().map(|l| (l.file_id, l.range.start)));
    }
}

/// Adds a secondary label to a diagnostic.
pub fn also(d: &mut Diagnostic<FileId>, loc: &Loc, message: impl Into<String>) {
    d.labels.push(Label::secondary(loc.file, loc.span.clone()).with_message(message.into()));
}

/// Renders diagnostics as plain text, without colour.
pub fn render(files: &Files, diags: &[Diagnostic<FileId>]) -> String {
    let mut out = Vec::<u8>::new();
    let config = term::Config::default();
    for d in diags {
        let mut w = term::termcolor::NoColor::new(&mut out);
        // Rendering into memory fails only for spans outside their file: a front-end bug.
        term::emit_to_write_style(&mut w, &config, files, d).expect("diagnostic spans lie in their files");
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// When diagnostics on a terminal are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Color {
    /// On a terminal, unless `NO_COLOR` is set (and not empty) or `TERM` is `dumb`.
    #[default]
    Auto,
    Always,
    Never,
}

/// How diagnostics are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MessageFormat {
    /// Text with the source lines and labels, for people.
    #[default]
    Human,
    /// One JSON object a line for each diagnostic, for editors and CI tools.
    Json,
}

/// The command line's choice of diagnostic output, made once at start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Output {
    pub color: Color,
    pub format: MessageFormat,
}

static OUTPUT: std::sync::OnceLock<Output> = std::sync::OnceLock::new();

/// Sets how [`emit_stderr`] writes; the first call wins.
pub fn set_output(output: Output) {
    let _ = OUTPUT.set(output);
}

/// Whether human-readable diagnostics on standard error are coloured.
fn colored(color: Color) -> bool {
    use std::io::IsTerminal;
    match color {
        Color::Always => true,
        Color::Never => false,
        Color::Auto => {
            let no_color = std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty());
            let dumb = std::env::var_os("TERM").is_some_and(|t| t == "dumb");
            !no_color && !dumb && std::io::stderr().is_terminal()
        }
    }
}

/// Writes diagnostics to standard error as the command line chose ([`set_output`]):
/// text, coloured only on a terminal, or JSON lines.
pub fn emit_stderr(files: &Files, diags: &[Diagnostic<FileId>]) {
    use std::io::Write;
    use term::termcolor::{ColorChoice, StandardStream};
    let output = OUTPUT.get().copied().unwrap_or_default();
    if output.format == MessageFormat::Json {
        let mut err = std::io::stderr().lock();
        for d in diags {
            let _ = writeln!(err, "{}", json(files, d));
        }
        return;
    }
    let choice = if colored(output.color) { ColorChoice::Always } else { ColorChoice::Never };
    let stream = StandardStream::stderr(choice);
    let config = term::Config::default();
    let mut lock = stream.lock();
    for d in diags {
        let _ = term::emit_to_write_style(&mut lock, &config, files, d);
    }
}

/// One diagnostic as a JSON object: its severity, message, the place of its primary label
/// (`file`, 1-based `line` and `column`, and where it ends), every label, the notes and
/// the text rendering.
pub fn json(files: &Files, d: &Diagnostic<FileId>) -> serde_json::Value {
    use codespan_reporting::diagnostic::LabelStyle;
    use codespan_reporting::files::Files as _;
    use serde_json::json;
    let place = |file: FileId, range: &Span| {
        let name = files.name(file).ok();
        let at = |offset: usize| files.location(file, offset).ok().map(|l| (l.line_number, l.column_number));
        let (start, end) = (at(range.start), at(range.end));
        json!({
            "file": name,
            "line": start.map(|s| s.0),
            "column": start.map(|s| s.1),
            "end_line": end.map(|e| e.0),
            "end_column": end.map(|e| e.1),
        })
    };
    let severity = match d.severity {
        Severity::Bug => "bug",
        Severity::Error => "error",
        Severity::Warning => "warning",
        Severity::Note => "note",
        Severity::Help => "help",
    };
    let labels: Vec<serde_json::Value> = d
        .labels
        .iter()
        .map(|l| {
            let mut v = place(l.file_id, &l.range);
            v["message"] = json!(l.message);
            v["primary"] = json!(l.style == LabelStyle::Primary);
            v
        })
        .collect();
    let primary = d.labels.iter().find(|l| l.style == LabelStyle::Primary).or(d.labels.first());
    let mut v = match primary {
        Some(l) => place(l.file_id, &l.range),
        None => json!({ "file": null, "line": null, "column": null, "end_line": null, "end_column": null }),
    };
    v["severity"] = json!(severity);
    v["message"] = json!(d.message);
    v["labels"] = json!(labels);
    v["notes"] = json!(d.notes);
    v["rendered"] = json!(render(files, std::slice::from_ref(d)));
    v
}
