//! Expansion: includes, macros, named constants and parameter lists.
//!
//! The result is a flat list of built-in T-codes whose literal parameters are resolved to
//! uniform parameters or compile-time constants. Every item keeps the span it came from and
//! the chain of macro calls that produced it, for diagnostics.

use crate::ast::{Arg, Span, Spanned, Stmt};
use crate::diag::{also, Diags, FileId, Files, Loc};
use crate::lexer::{self, LexError, Tok};
use crate::tcodes;
use lalrpop_util::ParseError;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use tcir::types::{parse_decimal, Fixed, Rounding};

/// A source file a [`Loader`] found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loaded {
    /// What identifies the file, for include-once and cycle detection (a canonical path).
    pub key: String,
    /// The name diagnostics show.
    pub shown: String,
    pub text: String,
}

/// Why a source file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("cannot read `{name}`: {kind}")]
    Io { name: String, kind: std::io::ErrorKind },
    #[error("cannot read `{name}`: not found")]
    NotFound { name: String },
    /// The loader may not read the file (an editor confined to a folder).
    #[error("cannot read `{name}`: {reason}")]
    Refused { name: String, reason: String },
}

/// Finds and reads source files.
pub trait Loader {
    /// Reads `name`, included from the file keyed `from` (`None` for the root).
    fn load(&mut self, from: Option<&str>, name: &str) -> Result<Loaded, LoadError>;
}

/// Loads from the file system: relative to the including file, then from search folders.
#[derive(Debug, Default)]
pub struct FsLoader {
    pub search: Vec<PathBuf>,
    /// Where it may read: files inside these folders only (an editor serving a page reads
    /// nothing else); anywhere where empty.
    pub confine: Confine,
}

/// The folders a loader may read in; anywhere where there are none.
#[derive(Clone, Debug, Default)]
pub struct Confine {
    folders: Vec<PathBuf>,
}

impl Confine {
    /// Reading confined to `folders` (and what is inside them).
    pub fn to(folders: &[PathBuf]) -> Confine {
        let canonical =
            |d: &PathBuf| std::fs::canonicalize(if d.as_os_str().is_empty() { Path::new(".") } else { d });
        Confine { folders: folders.iter().filter_map(|d| canonical(d).ok()).collect() }
    }

    /// Whether the file at `path` may be read; why not where it may not.
    pub fn check(&self, path: &Path) -> Result<(), String> {
        if self.folders.is_empty() {
            return Ok(());
        }
        match std::fs::canonicalize(path) {
            Ok(real) if self.folders.iter().any(|d| real.starts_with(d)) => Ok(()),
            Ok(_) => Err("it is outside the folders the editor may read".into()),
            Err(e) => Err(e.to_string()),
        }
    }
}

impl FsLoader {
    /// Where `name`, included from `from`, may be, in the order they are tried.
    pub fn candidates(&self, from: Option<&str>, name: &str) -> Vec<PathBuf> {
        let mut candidates = Vec::new();
        match from.and_then(|f| Path::new(f).parent()) {
            Some(dir) => candidates.push(dir.join(name)),
            None => candidates.push(PathBuf::from(name)),
        }
        candidates.extend(self.search.iter().map(|d| d.join(name)));
        candidates
    }
}

impl Loader for FsLoader {
    fn load(&mut self, from: Option<&str>, name: &str) -> Result<Loaded, LoadError> {
        let candidates = self.candidates(from, name);
        // The first candidate's error is the one to report: it is where the file belongs.
        let mut first_error = None;
        for path in candidates {
            if path.exists() {
                if let Err(reason) = self.confine.check(&path) {
                    return Err(LoadError::Refused { name: name.to_string(), reason });
                }
            }
            match std::fs::read_to_string(&path) {
                Ok(text) => {
                    let key = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
                    return Ok(Loaded {
                        key: key.to_string_lossy().into_owned(),
                        shown: path.to_string_lossy().into_owned(),
                        text,
                    });
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        Err(match first_error {
            Some(e) => LoadError::Io { name: name.to_string(), kind: e.kind() },
            None => LoadError::NotFound { name: name.to_string() },
        })
    }
}

/// Loads from memory, for tests and editors: file names map to texts.
#[derive(Debug, Default)]
pub struct MemLoader {
    pub files: HashMap<String, String>,
}

impl Loader for MemLoader {
    fn load(&mut self, _from: Option<&str>, name: &str) -> Result<Loaded, LoadError> {
        match self.files.get(name) {
            Some(text) => Ok(Loaded { key: name.to_string(), shown: name.to_string(), text: text.clone() }),
            None => Err(LoadError::NotFound { name: name.to_string() }),
        }
    }
}

/// A literal parameter after expansion.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LitValue {
    /// A uniform: changeable per frame without recompiling. `named` where a `param`
    /// definition gave it its name, not its position in the source.
    Param { name: String, raw: i64, named: bool },
    /// A compile-time constant.
    Const(i64),
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lit {
    pub value: LitValue,
    /// Where it is used.
    pub loc: Loc,
    /// Where its value is written: the number itself, or the number in the `param` or
    /// `const` definition that names it (what an editor changes to change it).
    pub written: Loc,
}

/// An operand before `;`, after macro substitution.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Operand {
    pub arg: Arg,
    pub loc: Loc,
}

/// The macro calls an item was expanded from, outermost first: each macro's name and the
/// call's location.
pub type Expansion = Vec<(String, Loc)>;

/// One built-in T-code, ready to lower.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    pub op: String,
    pub loc: Loc,
    pub head: Loc,
    /// A word written where a `,` was missing, kept to report it.
    pub stray: Option<Loc>,
    pub operands: Vec<Operand>,
    pub lits: Vec<Lit>,
    pub expansion: Expansion,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DefKind {
    Const,
    Param,
}

#[derive(Debug)]
struct Def {
    kind: DefKind,
    values: Vec<i64>,
    /// Where each value is written.
    written: Vec<Loc>,
    loc: Loc,
}

#[derive(Debug)]
struct Macro {
    params: Vec<String>,
    lit_params: Vec<String>,
    locals: Vec<String>,
    body: Vec<Stmt>,
    file: FileId,
    loc: Loc,
}

/// What names mean inside one macro expansion.
#[derive(Default)]
struct Subst {
    regs: HashMap<String, Operand>,
    lits: HashMap<String, Lit>,
    locals: HashMap<String, String>,
}

/// The macro nesting limit; deeper expansion is almost surely a runaway.
const MAX_DEPTH: usize = 64;

pub struct Expander<'l> {
    loader: &'l mut dyn Loader,
    pub files: Files,
    pub diags: Diags,
    defs: HashMap<String, Def>,
    macros: HashMap<String, Macro>,
    /// File keys already read (include once), and the chain being read (cycles).
    included: HashSet<String>,
    stack: Vec<String>,
    keys: HashMap<FileId, String>,
    pub items: Vec<Item>,
    expansions: usize,
    /// Each file's statements as parsed, in the order the files were read: what an editor's
    /// index walks.
    pub parsed: Vec<(FileId, Vec<Stmt>)>,
    /// Each `include` line's path (its file and the string's span) and the file it names,
    /// where it was found: read there, or earlier (include once).
    pub includes: Vec<(Loc, Option<FileId>)>,
}

impl std::fmt::Debug for Expander<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Expander").field("items", &self.items.len()).finish()
    }
}

fn lex_message(e: &LexError) -> (&'static str, &'static str) {
    match e {
        LexError::Unexpected(_) => ("unexpected character", "no token starts with this"),
        LexError::UnterminatedString(_) => ("unterminated string", "this string has no closing `\"`"),
    }
}

fn describe(tok: &Tok<'_>) -> String {
    match tok {
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Number(s) => format!("number `{s}`"),
        Tok::Str(s) => format!("string \"{s}\""),
        Tok::UnterminatedStr => "unterminated string".into(),
        Tok::Comma => "`,`".into(),
        Tok::Semi => "`;`".into(),
        Tok::Eq => "`=`".into(),
        Tok::Newline => "end of line".into(),
    }
}

impl<'l> Expander<'l> {
    pub fn new(loader: &'l mut dyn Loader) -> Expander<'l> {
        Expander {
            loader,
            files: Files::new(),
            diags: Diags::default(),
            defs: HashMap::new(),
            macros: HashMap::new(),
            included: HashSet::new(),
            stack: Vec::new(),
            keys: HashMap::new(),
            items: Vec::new(),
            expansions: 0,
            parsed: Vec::new(),
            includes: Vec::new(),
        }
    }

    /// Expands the root file `name`. Returns its file id, or `None` where it cannot be read
    /// (reported as a diagnostic without a span).
    pub fn root(&mut self, name: &str) -> Option<FileId> {
        match self.loader.load(None, name) {
            Ok(f) => Some(self.file(f.key, f.shown, f.text)),
            Err(e) => {
                self.diags
                    .list
                    .push(codespan_reporting::diagnostic::Diagnostic::error().with_message(e.to_string()));
                None
            }
        }
    }

    /// Parses a file, reporting every syntax error.
    fn parse(&mut self, file: FileId, text: &str) -> Vec<Stmt> {
        let mut errors = Vec::new();
        let result = crate::grammar::FileParser::new().parse(&mut errors, lexer::tokens(text));
        let mut all: Vec<ParseError<usize, Tok<'_>, LexError>> =
            errors.into_iter().map(|e| e.error).collect();
        let stmts = match result {
            Ok(stmts) => stmts,
            Err(e) => {
                all.push(e);
                Vec::new()
            }
        };
        for e in all {
            let (span, message, label) = match &e {
                ParseError::InvalidToken { location } => {
                    (*location..*location + 1, "invalid token".into(), String::new())
                }
                ParseError::UnrecognizedEof { location, .. } => {
                    (*location..*location, "unexpected end of file".into(), String::new())
                }
                ParseError::UnrecognizedToken { token: (l, tok, r), expected } => {
                    let wants = expected_text(expected);
                    (*l..*r, format!("unexpected {}", describe(tok)), wants)
                }
                ParseError::ExtraToken { token: (l, tok, r) } => {
                    (*l..*r, format!("unexpected {}", describe(tok)), String::new())
                }
                ParseError::User { error } => {
                    let (m, l) = lex_message(error);
                    (error.span(), m.to_string(), l.to_string())
                }
            };
            self.diags.error(&Loc::new(file, span), message, label);
        }
        stmts
    }

    fn file(&mut self, key: String, shown: String, text: String) -> FileId {
        let text = lone_carriage_returns_as_newlines(text);
        let id = self.files.add(shown, text.clone());
        self.keys.insert(id, key.clone());
        self.included.insert(key.clone());
        self.stack.push(key);
        let stmts = self.parse(id, &text);
        self.parsed.push((id, stmts.clone()));
        self.top_level(id, stmts);
        self.stack.pop();
        id
    }

    fn top_level(&mut self, file: FileId, stmts: Vec<Stmt>) {
        // The macro being defined, if any (`None` inside one whose head was bad: its body is
        // skipped), and how many nested `macro` lines are open inside it.
        let mut open: Option<Option<(String, Macro)>> = None;
        let mut nested = 0;
        for stmt in stmts {
            let head = match &stmt {
                Stmt::Op { head, .. } => Some(head.node.clone()),
                Stmt::Def { .. } => None,
            };
            if let Some(current) = &mut open {
                match head.as_deref() {
                    Some("endmacro") if nested > 0 => nested -= 1,
                    Some("endmacro") => {
                        self.no_operands(file, &stmt, "endmacro");
                        if let Some(Some((name, m))) = open.take() {
                            self.macros.insert(name, m);
                        }
                    }
                    Some("macro") => {
                        nested += 1;
                        let d = self.diags.error(
                            &Loc::new(file, stmt.span()),
                            "macro definitions cannot nest",
                            "this `macro` is inside another",
                        );
                        if let Some((_, m)) = current {
                            also(d, &m.loc, "the open macro starts here");
                        }
                    }
                    _ if nested > 0 => {}
                    Some("local") => {
                        if let Some((_, m)) = current {
                            self.local(file, &stmt, m);
                        }
                    }
                    _ => {
                        if let Some((_, m)) = current {
                            m.body.push(stmt);
                        }
                    }
                }
                continue;
            }
            match (&stmt, head.as_deref()) {
                (Stmt::Def { .. }, _) => self.define(file, &stmt),
                (_, Some("include")) => self.include(file, &stmt),
                (_, Some("macro")) => open = Some(self.macro_head(file, &stmt)),
                (_, Some("endmacro")) => {
                    self.diags.error(
                        &Loc::new(file, stmt.span()),
                        "`endmacro` without `macro`",
                        "no macro is open",
                    );
                }
                (_, Some("local")) => {
                    self.diags.error(
                        &Loc::new(file, stmt.span()),
                        "`local` outside a macro",
                        "local registers belong in a macro body",
                    );
                }
                _ => self.statement(file, &stmt, &Subst::default(), &[]),
            }
        }
        if let Some(Some((name, m))) = open {
            self.diags.error(&m.loc, format!("unterminated macro `{name}`"), "this macro has no `endmacro`");
        }
    }

    fn no_operands(&mut self, file: FileId, stmt: &Stmt, what: &str) {
        if let Stmt::Op { label, args, lits, span, .. } = stmt {
            if label.is_some() || !args.is_empty() || lits.is_some() {
                self.diags.error(
                    &Loc::new(file, span.clone()),
                    format!("`{what}` takes no operands"),
                    "remove these",
                );
            }
        }
    }

    fn local(&mut self, file: FileId, stmt: &Stmt, m: &mut Macro) {
        let Stmt::Op { label, args, lits, span, .. } = stmt else {
            return;
        };
        if label.is_some() || lits.is_some() || args.is_empty() {
            self.diags.error(
                &Loc::new(file, span.clone()),
                "malformed `local`",
                "write `local NAME, NAME, ...`",
            );
            return;
        }
        for a in args {
            match &a.node {
                Arg::Name(n) if !m.params.contains(n) && !m.locals.contains(n) => m.locals.push(n.clone()),
                Arg::Name(n) => {
                    self.diags.error(
                        &Loc::new(file, a.span.clone()),
                        format!("`{n}` is already a name in this macro"),
                        "declared twice",
                    );
                }
                _ => {
                    self.diags.error(
                        &Loc::new(file, a.span.clone()),
                        "a local register needs a name",
                        "not a name",
                    );
                }
            }
        }
    }

    fn is_reserved(name: &str) -> bool {
        tcodes::find(name).is_some() || tcodes::DIRECTIVES.contains(&name)
    }

    fn macro_head(&mut self, file: FileId, stmt: &Stmt) -> Option<(String, Macro)> {
        let Stmt::Op { head, label, args, lits, span } = stmt else {
            return None;
        };
        let loc = Loc::new(file, span.clone());
        let (name, params): (Spanned<String>, &[Spanned<Arg>]) = match (label, args.split_first()) {
            (Some(l), _) => (l.clone(), args),
            (None, Some((first, rest))) => match &first.node {
                Arg::Name(n) if rest.is_empty() => {
                    (Spanned { node: n.clone(), span: first.span.clone() }, rest)
                }
                _ => {
                    self.diags.error(
                        &loc,
                        "malformed macro definition",
                        "write `macro NAME REG, REG; LIT, LIT`",
                    );
                    return None;
                }
            },
            (None, None) => {
                self.diags.error(
                    &Loc::new(file, head.span.clone()),
                    "a macro needs a name",
                    "write `macro NAME REG, REG; LIT, LIT`",
                );
                return None;
            }
        };
        let name_loc = Loc::new(file, name.span.clone());
        if Self::is_reserved(&name.node) {
            self.diags.error(
                &name_loc,
                format!("`{}` is a built-in name", name.node),
                "a macro cannot take this name",
            );
            return None;
        }
        if let Some(old) = self.macros.get(&name.node) {
            let old = old.loc.clone();
            let d = self.diags.error(
                &name_loc,
                format!("macro `{}` is defined twice", name.node),
                "redefined here",
            );
            also(d, &old, "first defined here");
            return None;
        }
        let mut seen = HashSet::new();
        let mut names = |list: &[Spanned<Arg>], diags: &mut Diags| -> Vec<String> {
            let mut out = Vec::new();
            for a in list {
                match &a.node {
                    Arg::Name(n) if seen.insert(n.clone()) => out.push(n.clone()),
                    Arg::Name(n) => {
                        diags.error(
                            &Loc::new(file, a.span.clone()),
                            format!("parameter `{n}` is named twice"),
                            "duplicate",
                        );
                    }
                    _ => {
                        diags.error(
                            &Loc::new(file, a.span.clone()),
                            "a macro parameter needs a name",
                            "not a name",
                        );
                    }
                }
            }
            out
        };
        let params = names(params, &mut self.diags);
        let lit_params = lits.as_ref().map(|(_, l)| names(l, &mut self.diags)).unwrap_or_default();
        let m = Macro { params, lit_params, locals: Vec::new(), body: Vec::new(), file, loc: name_loc };
        Some((name.node.clone(), m))
    }

    fn define(&mut self, file: FileId, stmt: &Stmt) {
        let Stmt::Def { keyword, name, values, span } = stmt else {
            return;
        };
        let kind = match keyword.node.as_str() {
            "const" => DefKind::Const,
            "param" => DefKind::Param,
            other => {
                self.diags.error(
                    &Loc::new(file, keyword.span.clone()),
                    format!("`{other}` does not define a name"),
                    "expected `const NAME = ...` or `param NAME = ...`",
                );
                return;
            }
        };
        let name_loc = Loc::new(file, name.span.clone());
        if let Some(old) = self.defs.get(&name.node) {
            let old = old.loc.clone();
            let d =
                self.diags.error(&name_loc, format!("`{}` is defined twice", name.node), "redefined here");
            also(d, &old, "first defined here");
            return;
        }
        if values.is_empty() {
            self.diags.error(
                &Loc::new(file, span.clone()),
                format!("`{}` has no value", name.node),
                "give one or more numbers after `=`",
            );
            return;
        }
        let mut out = Vec::new();
        let mut written = Vec::new();
        for v in values {
            let loc = Loc::new(file, v.span.clone());
            match &v.node {
                Arg::Number(text) => match parse_decimal(text, Fixed::DEFAULT, Rounding::Nearest) {
                    Ok(raw) => {
                        out.push(raw);
                        written.push(loc);
                    }
                    Err(e) => {
                        self.diags.error(&loc, "bad literal", e.to_string());
                        return;
                    }
                },
                Arg::Name(n) => match self.defs.get(n) {
                    Some(d) if d.kind == DefKind::Const => {
                        out.extend(d.values.iter().copied());
                        written.extend(d.written.iter().cloned());
                    }
                    Some(_) => {
                        self.diags.error(
                            &loc,
                            format!("`{n}` is a parameter, not a constant"),
                            "a definition may use only numbers and constants",
                        );
                        return;
                    }
                    None => {
                        self.diags.error(
                            &loc,
                            format!("undefined constant `{n}`"),
                            "not defined before this line",
                        );
                        return;
                    }
                },
                Arg::Str(_) => {
                    self.diags.error(&loc, "a string is not a number", "expected a number");
                    return;
                }
            }
        }
        self.defs.insert(name.node.clone(), Def { kind, values: out, written, loc: name_loc });
    }

    fn include(&mut self, file: FileId, stmt: &Stmt) {
        let Stmt::Op { label, args, lits, span, .. } = stmt else {
            return;
        };
        let loc = Loc::new(file, span.clone());
        let path = match (label, args.as_slice(), lits) {
            (None, [Spanned { node: Arg::Str(p), span: s }], None) => {
                Spanned { node: p.clone(), span: s.clone() }
            }
            _ => {
                self.diags.error(&loc, "malformed include", "write `include \"FILE.tc\"`");
                return;
            }
        };
        let path_loc = Loc::new(file, path.span.clone());
        let from = self.keys.get(&file).cloned();
        let found = match self.loader.load(from.as_deref(), &path.node) {
            Err(e) => {
                self.diags.error(&path_loc, e.to_string(), "included here");
                None
            }
            Ok(f) if self.stack.contains(&f.key) => {
                self.diags.error(
                    &path_loc,
                    format!("`{}` includes itself", path.node),
                    "this include is a cycle",
                );
                self.file_of(&f.key)
            }
            Ok(f) if self.included.contains(&f.key) => self.file_of(&f.key),
            Ok(f) => Some(self.file(f.key, f.shown, f.text)),
        };
        self.includes.push((path_loc, found));
    }

    /// The file already read under `key`.
    fn file_of(&self, key: &str) -> Option<FileId> {
        self.keys.iter().find(|(_, k)| k.as_str() == key).map(|(&id, _)| id)
    }

    /// The uniform name of an anonymous literal: its position in the source.
    fn anon_name(&self, loc: &Loc) -> String {
        use codespan_reporting::files::Files as _;
        let (line, col) = match self.files.location(loc.file, loc.span.start) {
            Ok(l) => (l.line_number, l.column_number),
            Err(_) => (0, 0),
        };
        let stem = match self.files.get(loc.file) {
            Ok(f) if loc.file != 0 => {
                let s: String = Path::new(f.name())
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() || c == '_' { c } else { '_' })
                    .collect();
                let s = if s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
                    s
                } else {
                    format!("f{s}")
                };
                format!("{s}.")
            }
            _ => String::new(),
        };
        format!("{stem}L{line}C{col}")
    }

    fn lits(&mut self, file: FileId, args: &[Spanned<Arg>], subst: &Subst) -> Option<Vec<Lit>> {
        let mut out = Vec::new();
        let mut ok = true;
        for a in args {
            let loc = Loc::new(file, a.span.clone());
            match &a.node {
                Arg::Number(text) => match parse_decimal(text, Fixed::DEFAULT, Rounding::Nearest) {
                    Ok(raw) => {
                        let name = self.anon_name(&loc);
                        out.push(Lit {
                            value: LitValue::Param { name, raw, named: false },
                            written: loc.clone(),
                            loc,
                        });
                    }
                    Err(e) => {
                        self.diags.error(&loc, "bad literal", e.to_string());
                        ok = false;
                    }
                },
                Arg::Name(n) => {
                    if let Some(l) = subst.lits.get(n) {
                        out.push(l.clone());
                    } else if let Some(d) = self.defs.get(n) {
                        let many = d.values.len() > 1;
                        for (i, &raw) in d.values.iter().enumerate() {
                            let value = match d.kind {
                                DefKind::Const => LitValue::Const(raw),
                                DefKind::Param if many => {
                                    LitValue::Param { name: format!("{n}.{i}"), raw, named: true }
                                }
                                DefKind::Param => LitValue::Param { name: n.clone(), raw, named: true },
                            };
                            out.push(Lit { value, loc: loc.clone(), written: d.written[i].clone() });
                        }
                    } else if subst.regs.contains_key(n) {
                        self.diags.error(
                            &loc,
                            format!("`{n}` is a register parameter"),
                            "literal parameters after `;` are numbers or named constants",
                        );
                        ok = false;
                    } else {
                        self.diags.error(
                            &loc,
                            format!("undefined literal `{n}`"),
                            "no constant, parameter list or macro literal has this name",
                        );
                        ok = false;
                    }
                }
                Arg::Str(_) => {
                    self.diags.error(&loc, "a string is not a literal parameter", "expected a number");
                    ok = false;
                }
            }
        }
        ok.then_some(out)
    }

    fn operands(&self, file: FileId, args: &[Spanned<Arg>], subst: &Subst) -> Vec<Operand> {
        args.iter()
            .map(|a| {
                let here = Operand { arg: a.node.clone(), loc: Loc::new(file, a.span.clone()) };
                match &a.node {
                    Arg::Name(n) => match (subst.regs.get(n), subst.locals.get(n)) {
                        (Some(op), _) => op.clone(),
                        (None, Some(renamed)) => Operand { arg: Arg::Name(renamed.clone()), ..here },
                        (None, None) => here,
                    },
                    _ => here,
                }
            })
            .collect()
    }

    fn statement(&mut self, file: FileId, stmt: &Stmt, subst: &Subst, chain: &[(String, Loc)]) {
        let loc = Loc::new(file, stmt.span());
        let Stmt::Op { head, label, args, lits, .. } = stmt else {
            self.diags.error(&loc, "definitions belong outside macros", "move this before the macro");
            return;
        };
        let name = head.node.as_str();
        let head_loc = Loc::new(file, head.span.clone());
        if matches!(name, "include" | "macro" | "endmacro" | "const" | "param") {
            self.diags.error(
                &loc,
                format!("`{name}` cannot appear in a macro body"),
                "move this outside the macro",
            );
            return;
        }
        if self.macros.contains_key(name) {
            self.call(file, stmt, subst, chain);
            return;
        }
        if tcodes::find(name).is_none() {
            let suggestion = self.suggest(name);
            let d = self.diags.error(&head_loc, format!("unknown T-code `{name}`"), "not a T-code or macro");
            if let Some(s) = suggestion {
                d.notes.push(format!("did you mean `{s}`?"));
            }
            return;
        }
        let mut operands = Vec::new();
        let stray = label.as_ref().map(|l| {
            let l_loc = Loc::new(file, l.span.clone());
            operands.extend(self.operands(
                file,
                &[Spanned { node: Arg::Name(l.node.clone()), span: l.span.clone() }],
                subst,
            ));
            l_loc
        });
        operands.extend(self.operands(file, args, subst));
        let Some(lits) = self.lits(file, lits.as_ref().map(|(_, l)| l.as_slice()).unwrap_or(&[]), subst)
        else {
            return;
        };
        self.items.push(Item {
            op: name.to_string(),
            loc,
            head: head_loc,
            stray,
            operands,
            lits,
            expansion: chain.to_vec(),
        });
    }

    fn suggest(&self, name: &str) -> Option<String> {
        let known = tcodes::TCODES.iter().map(|t| t.name.to_string()).chain(self.macros.keys().cloned());
        // Names more than two characters longer or shorter are never within two edits:
        // skipping them keeps a line of one huge word as quick to diagnose as any.
        known
            .filter(|k| k.len().abs_diff(name.len()) <= 2)
            .map(|k| (edit_distance(&k, name), k))
            .filter(|(d, k)| *d <= 2 && *d < k.len())
            .min()
            .map(|(_, k)| k)
    }

    fn call(&mut self, file: FileId, stmt: &Stmt, subst: &Subst, chain: &[(String, Loc)]) {
        let Stmt::Op { head, label, args, lits, span } = stmt else {
            return;
        };
        let name = head.node.clone();
        let loc = Loc::new(file, span.clone());
        if let Some((_, first)) = chain.iter().find(|(n, _)| *n == name) {
            let first = first.clone();
            let d = self.diags.error(
                &loc,
                format!("recursive macro `{name}`"),
                format!("this call expands `{name}` inside itself"),
            );
            also(d, &first, "the expansion started here");
            return;
        }
        if chain.len() >= MAX_DEPTH {
            self.diags.error(
                &loc,
                "macros nest too deeply",
                format!("more than {MAX_DEPTH} expansions deep"),
            );
            return;
        }
        if let Some(l) = label {
            self.diags.error(
                &Loc::new(file, l.span.clone()),
                "expected `,` before this operand",
                "missing comma",
            );
            return;
        }
        let m = &self.macros[&name];
        let (nparams, nlits, def_loc) = (m.params.len(), m.lit_params.len(), m.loc.clone());
        let operands = self.operands(file, args, subst);
        let Some(lit_values) =
            self.lits(file, lits.as_ref().map(|(_, l)| l.as_slice()).unwrap_or(&[]), subst)
        else {
            return;
        };
        if operands.len() != nparams || lit_values.len() != nlits {
            let d = self.diags.error(
                &loc,
                format!("wrong number of arguments to macro `{name}`"),
                format!(
                    "given {} register{} and {} literal{}",
                    operands.len(),
                    if operands.len() == 1 { "" } else { "s" },
                    lit_values.len(),
                    if lit_values.len() == 1 { "" } else { "s" }
                ),
            );
            also(d, &def_loc, format!("`{name}` takes {nparams} registers and {nlits} literals"));
            return;
        }
        if let Some(bad) = operands.iter().find(|o| !matches!(o.arg, Arg::Name(_))) {
            self.diags.error(
                &bad.loc,
                "expected a register",
                "a macro's operands before `;` are registers; numbers go after `;`",
            );
            return;
        }
        self.expansions += 1;
        let m = &self.macros[&name];
        let inner = Subst {
            regs: m.params.iter().cloned().zip(operands).collect(),
            lits: m.lit_params.iter().cloned().zip(lit_values).collect(),
            locals: m.locals.iter().map(|l| (l.clone(), format!("{l}@{name}{}", self.expansions))).collect(),
        };
        let (body, body_file) = (m.body.clone(), m.file);
        let mut chain = chain.to_vec();
        chain.push((name, loc));
        for s in &body {
            self.statement(body_file, s, &inner, &chain);
        }
    }
}

fn expected_text(expected: &[String]) -> String {
    let names: Vec<&str> = expected
        .iter()
        .map(|e| match e.as_str() {
            "\"name\"" => "a name",
            "\"number\"" => "a number",
            "\"string\"" => "a string",
            "\",\"" => "`,`",
            "\";\"" => "`;`",
            "\"=\"" => "`=`",
            "\"\\n\"" => "end of line",
            other => other,
        })
        .collect();
    match names.as_slice() {
        [] => String::new(),
        [one] => format!("expected {one}"),
        [init @ .., last] => format!("expected {} or {last}", init.join(", ")),
    }
}

/// Levenshtein distance, for "did you mean".
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + (ca != cb) as usize).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A text whose lines end in a carriage return alone (old Mac files) with newlines in
/// their place: the same length, so every span still points at the same bytes. Windows'
/// `\r\n` is left as it is (the lexer skips the `\r`).
fn lone_carriage_returns_as_newlines(text: String) -> String {
    if !text.contains('\r') {
        return text;
    }
    let lone: Vec<usize> = text
        .match_indices('\r')
        .map(|(i, _)| i)
        .filter(|&i| text.as_bytes().get(i + 1) != Some(&b'\n'))
        .collect();
    let mut bytes = text.into_bytes();
    for i in lone {
        bytes[i] = b'\n';
    }
    // Only ASCII bytes changed, for ASCII bytes.
    String::from_utf8(bytes).unwrap_or_default()
}

/// The byte span of a whole file, for diagnostics about it.
pub fn file_start(file: FileId) -> Loc {
    Loc::new(file, Span { start: 0, end: 0 })
}
