//! The driver: what the `tcasm` command line does with a compiled program. One module per
//! subcommand, and no subcommand imports another: what two of them share is here (loading
//! a file, arguments, showing a value's origin), in [`engines`] (engines chosen by name, so
//! a new backend joins render, bench and the tests without touching them) or in the
//! library's [`crate::render`]. The front end above it knows nothing of any backend.

pub mod competitors;
pub mod difftest;
pub mod diverge;
#[cfg(feature = "edit")]
pub mod edit;
pub mod engines;
pub mod gallery;
#[cfg(feature = "pp5")]
pub mod igc;
pub mod ir;
pub mod lsp;
pub mod render;
pub mod scene;
#[cfg(feature = "wgsl")]
pub mod wgsl;

#[cfg(feature = "native")]
pub mod asm;
#[cfg(feature = "native")]
pub mod bench;
#[cfg(feature = "native")]
pub mod scene_bench;

use crate::diag::Files;
use crate::expand::FsLoader;
use crate::render::View;
use codespan_reporting::files::Files as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use tcir::types::{parse_decimal, Fixed, Rounding};
use tcir::EntityRef;
use tcir::{Program, Value, Verified};

/// Why a command failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The source had errors; their diagnostics have been shown.
    #[error("the source has errors")]
    Diagnosed,
    /// The reader of standard output went away (`tcasm ir … | head`): the command ends
    /// quietly, as a success.
    #[error("standard output was closed")]
    ClosedPipe,
    /// Two engines gave different bits; the report is on standard output.
    #[error("the engines disagree")]
    Diverged,
    #[error("cannot write to standard output: {0}")]
    Stdout(std::io::Error),
    #[error("cannot read `{}`: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot write `{}`: {message}", path.display())]
    Write { path: PathBuf, message: String },
    /// An argument out of its range or naming nothing.
    #[error("{0}")]
    Argument(String),
    #[error(transparent)]
    Image(#[from] crate::render::WriteError),
    #[error(transparent)]
    Run(#[from] tcir::engine::RunError),
    #[error(transparent)]
    Engine(#[from] engines::EngineError),
}

pub type Result<T> = std::result::Result<T, Error>;

/// A texture file, assembled.
#[derive(Debug)]
pub struct Loaded {
    pub program: Verified,
    /// Its sources (for showing spans).
    pub files: Files,
    /// How it asks to be viewed.
    pub view: View,
}

/// Assembles `file`, searching `include` for included files; shows every diagnostic on
/// standard error.
pub fn load(file: &Path, include: &[PathBuf]) -> Result<Loaded> {
    let mut loader = FsLoader { search: include.to_vec(), ..FsLoader::default() };
    let c = crate::compile(&mut loader, &file.to_string_lossy());
    crate::diag::emit_stderr(&c.files, &c.diagnostics);
    let program = c.program.ok_or(Error::Diagnosed)?;
    Ok(Loaded { program, files: c.files, view: c.view })
}

/// [`load`], for the program alone.
pub fn compile_file(file: &Path, include: &[PathBuf]) -> Result<Verified> {
    Ok(load(file, include)?.program)
}

/// Where value `v` came from, as `file:line: tcode`, each macro call after it.
pub fn origin(p: &Program, files: &Files, v: Value) -> String {
    let Some(o) = p.debug.origin(v) else { return "(no source)".into() };
    let at = |s: &tcir::debug::SourceSpan| {
        let name = p.debug.files.get(s.file as usize).map_or("?", String::as_str);
        let line = files.line_index(s.file as usize, s.start as usize).map_or(0, |l| l + 1);
        format!("{name}:{line}")
    };
    let mut text = format!("{}: {}", at(&o.span), o.tcode);
    for (name, call) in o.expansion.iter().rev() {
        text.push_str(&format!(", in `{name}` called at {}", at(call)));
    }
    text
}

/// An engine's name, as `--backend` and `--engines` take it.
pub fn parse_engine(s: &str) -> std::result::Result<engines::Kind, String> {
    engines::Kind::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = engines::Kind::ALL.iter().map(|k| k.name()).collect();
        format!("no engine `{s}` in this build; choose from {}", names.join(", "))
    })
}

/// The parameters' values: the program's own, with `--set NAME=VALUE` applied.
pub fn params_with(program: &Program, set: &[String]) -> Result<Vec<i64>> {
    let mut params = program.default_params();
    for s in set {
        let (name, value) =
            s.split_once('=').ok_or_else(|| Error::Argument(format!("--set `{s}`: write NAME=VALUE")))?;
        let id = program.param_id(name).ok_or_else(|| {
            let names: Vec<&str> = program.params.values().map(|p| p.name.as_str()).collect();
            Error::Argument(format!("--set: no parameter `{name}`; this program has: {}", names.join(", ")))
        })?;
        params[id.index()] = fixed(&format!("--set {name}"), value)?;
    }
    Ok(params)
}

/// A decimal written by the user (`--time 0.5`) as a raw s15.16 value.
pub fn fixed(what: &str, text: &str) -> Result<i64> {
    parse_decimal(text, Fixed::DEFAULT, Rounding::Nearest)
        .map_err(|e| Error::Argument(format!("{what}: {e}")))
}

/// Every stdlib scene file, in name order.
pub fn stdlib_scenes() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../stdlib/scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "toml"));
    files.sort();
    files
}

/// Every stdlib texture file (not the macro libraries), in name order.
pub fn stdlib_textures() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "tc") && !p.to_string_lossy().ends_with("macros.tc"));
    files.sort();
    files
}

/// Reads a file the user named.
pub fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })
}

/// Writes to standard output; [`Error::ClosedPipe`] where the reader has closed the pipe.
pub fn to_stdout(text: std::fmt::Arguments) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(text).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Error::ClosedPipe),
        Err(e) => Err(Error::Stdout(e)),
    }
}

/// Writes one line to standard output (see [`to_stdout`]).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::driver::to_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

/// The source file a command reads.
#[derive(clap::Args, Debug, Clone)]
pub struct Source {
    /// The T-code source file.
    pub file: PathBuf,
    /// A folder to search for included files (after the including file's own folder).
    #[arg(short = 'I', long = "include", value_name = "DIR")]
    pub include: Vec<PathBuf>,
}

/// `tcasm check`: every diagnostic of a file.
pub fn check(source: &Source) -> Result<()> {
    if scene::is_scene(&source.file) {
        return scene::check(&source.file, &source.include);
    }
    compile_file(&source.file, &source.include).map(|_| ())
}

/// `tcasm ops`: the T-code table.
pub fn ops() -> Result<()> {
    for t in crate::tcodes::TCODES {
        let forms: Vec<&str> = t.forms.iter().map(|f| f.syntax).collect();
        say!("{:<44} {}", forms.join("  |  "), t.doc);
    }
    Ok(())
}
