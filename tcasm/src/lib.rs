//! `tcasm`: the T-code assembler.
//!
//! Source text flows through [`lexer`] (logos) and the lalrpop grammar into an [`ast`], then
//! [`expand`] resolves includes, macros and named literals, and [`lower`] turns registers
//! into SSA values and conditionals into predication, giving a [`tcir::Verified`] program
//! whose instructions and parameters keep their source spans. The front end imports no
//! backend: [`driver`], the command line's work, chooses engines by name, each behind a
//! cargo feature.
//! Every problem on the way is a diagnostic with a source span; all of them are reported
//! together, and no input makes the assembler panic.

pub mod ast;
pub mod diag;
pub mod driver;
pub mod expand;
pub mod ide;
pub mod lexer;
pub mod lower;
pub mod registers;
pub mod render;
pub mod scene;
pub mod tcodes;

#[allow(clippy::all, unused_parens, missing_debug_implementations)]
mod grammar {
    include!(concat!(env!("OUT_DIR"), "/grammar.rs"));
}

use codespan_reporting::diagnostic::Diagnostic;
use diag::{FileId, Files};
use expand::{Expander, Loader};
use std::path::Path;

/// The result of assembling one file: its sources, diagnostics (errors and warnings), and
/// the program where there were no errors.
#[derive(Debug)]
pub struct Compilation {
    pub files: Files,
    pub diagnostics: Vec<Diagnostic<FileId>>,
    pub program: Option<tcir::Verified>,
    /// Every register write lowering made, in program order (also where there were
    /// errors: up to them), keyed to the values of `program`.
    pub writes: Vec<lower::Write>,
    /// Each file's statements and each include's target, for an editor's index.
    pub parsed: Vec<(FileId, Vec<ast::Stmt>)>,
    pub includes: Vec<(diag::Loc, Option<FileId>)>,
    /// How the root file asks to be viewed (its `# view:` line), defaults filling in.
    pub view: render::View,
    /// The pass of a frame the root file is written for (its `# pass:` line; a texture
    /// where it has none).
    pub pass: registers::Pass,
}

impl Compilation {
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.program.is_none()
    }

    /// The diagnostics as plain text, without colour.
    pub fn rendered(&self) -> String {
        diag::render(&self.files, &self.diagnostics)
    }
}

/// Assembles the file `root`, reading it and its includes through `loader`.
pub fn compile(loader: &mut dyn Loader, root: &str) -> Compilation {
    let mut ex = Expander::new(loader);
    let file = ex.root(root);
    let name = Path::new(root)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "texture".into());
    let name: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' }).collect();
    let name = if name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        name
    } else {
        format!("t{name}")
    };
    let view = file.map_or(render::View::DEFAULT, |file| read_view(&ex.files, file, &mut ex.diags));
    let pass = file.map_or(registers::Pass::Texture, |file| read_pass(&ex.files, file, &mut ex.diags));
    let (program, writes) = match file {
        Some(_) => {
            let items = std::mem::take(&mut ex.items);
            let had_errors = ex.diags.has_errors();
            let names: Vec<String> =
                (0..).map_while(|id| codespan_reporting::files::Files::name(&ex.files, id).ok()).collect();
            let (program, writes) = lower::lower(&items, &name, &names, pass, &mut ex.diags);
            (if had_errors { None } else { program }, writes)
        }
        None => (None, Vec::new()),
    };
    ex.diags.sort();
    Compilation {
        files: ex.files,
        diagnostics: ex.diags.list,
        program,
        writes,
        parsed: ex.parsed,
        includes: ex.includes,
        view,
        pass,
    }
}

/// Reads the `# pass:` line of `file` (the first one): `texture` or `lighting`; another
/// word is an error.
fn read_pass(files: &Files, file: FileId, diags: &mut diag::Diags) -> registers::Pass {
    let text = files.get(file).map(|f| f.source().as_str()).unwrap_or_default();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("# pass:") {
            let word = rest.trim();
            let start =
                offset + (line.len() - trimmed.len()) + "# pass:".len() + rest.find(word).unwrap_or(0);
            return match word {
                "texture" => registers::Pass::Texture,
                "lighting" => registers::Pass::Lighting,
                _ => {
                    let loc = diag::Loc::new(file, start..start + word.len());
                    diags.error(
                        &loc,
                        format!("unknown pass `{word}`; a program is for `texture` or `lighting`"),
                        "here",
                    );
                    registers::Pass::Texture
                }
            };
        }
        offset += line.len();
    }
    registers::Pass::Texture
}

/// Reads the `# view:` line of `file`: an unknown setting is a warning, a setting without
/// a value or with a malformed one an error.
fn read_view(files: &Files, file: FileId, diags: &mut diag::Diags) -> render::View {
    let text = files.get(file).map(|f| f.source().as_str()).unwrap_or_default();
    let (view, errors) = render::View::parse(text);
    for e in errors {
        let loc = diag::Loc::new(file, e.span());
        match e {
            render::ViewError::UnknownKey { .. } => diags.warning(&loc, e.to_string(), "ignored"),
            _ => diags.error(&loc, e.to_string(), "in this view line"),
        };
    }
    view
}

/// Assembles source text held in memory, named `name` in diagnostics; includes resolve
/// against `others` (file name to text).
pub fn compile_str(name: &str, text: &str, others: &[(&str, &str)]) -> Compilation {
    let mut loader = expand::MemLoader::default();
    loader.files.insert(name.to_string(), text.to_string());
    for (n, t) in others {
        loader.files.insert(n.to_string(), t.to_string());
    }
    compile(&mut loader, name)
}
