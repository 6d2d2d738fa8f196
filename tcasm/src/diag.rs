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

/// Renders diagnostics to standard error, in colour where the terminal takes it.
pub fn emit_stderr(files: &Files, diags: &[Diagnostic<FileId>]) {
    use term::termcolor::{ColorChoice, StandardStream};
    let stream = StandardStream::stderr(ColorChoice::Auto);
    let config = term::Config::default();
    let mut lock = stream.lock();
    for d in diags {
        let _ = term::emit_to_write_style(&mut lock, &config, files, d);
    }
}
