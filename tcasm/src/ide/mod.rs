//! What an editor asks of the front end: one [`Analysis`] of a file (its compilation, the
//! symbol index and the facts of its program) answers hovers, completion, definitions,
//! references, symbols, highlighting, formatting, quick fixes and inlay hints, all in byte
//! offsets of the files it read. The language server turns them into the protocol's
//! positions; nothing here knows of any backend (a backend's costs come in as data).

pub mod format;
pub mod index;

use crate::ast::Span;
use crate::diag::{FileId, Loc};
use crate::expand::Loader;
use crate::registers;
use crate::tcodes;
use crate::Compilation;
use index::{Index, Kind, Occurrence, Role, Slot, SymbolId};
use tcir::debug::SourceSpan;
use tcir::passes::ranges::Range;
use tcir::types::{format_raw, parse_decimal, Fixed, Rounding};

/// The file every analysis starts from.
pub const ROOT: FileId = 0;

/// One file analysed: everything an editor's requests read.
#[derive(Debug)]
pub struct Analysis {
    pub compilation: Compilation,
    pub index: Index,
    /// The facts of the program as written, where it compiled.
    pub facts: Option<tcir::Facts>,
}

/// A completion candidate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Completion {
    pub label: String,
    pub kind: CompletionKind,
    pub detail: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompletionKind {
    TCode,
    Directive,
    Macro,
    Register,
    Param,
    Const,
    File,
}

/// A replacement that fixes a diagnostic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fix {
    pub title: String,
    pub loc: Loc,
    pub replacement: String,
}

/// A symbol of a file's outline.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outline {
    pub name: String,
    pub kind: Kind,
    pub detail: String,
    pub extent: Span,
    pub name_span: Span,
    pub children: Vec<Outline>,
}

/// What a highlighted word is, for semantic tokens.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Highlight {
    TCode,
    Conditional,
    Directive,
    Macro,
    Input,
    Output,
    Scratch,
    MacroParam,
    Param,
    Const,
    Number,
    Str,
    Comment,
}

/// An inlay hint: text shown at the end of a line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hint {
    /// The byte offset of the end of the line's code.
    pub at: usize,
    pub text: String,
}

impl Analysis {
    /// Compiles `root` through `loader` and indexes it.
    pub fn new(loader: &mut dyn Loader, root: &str) -> Analysis {
        let compilation = crate::compile(loader, root);
        let index = index::build(&compilation);
        let facts = compilation.program.as_ref().map(tcir::Facts::of);
        Analysis { compilation, index, facts }
    }

    /// The text of a file the analysis read.
    pub fn text(&self, file: FileId) -> &str {
        self.compilation.files.get(file).map(|f| f.source().as_str()).unwrap_or("")
    }

    /// The file named `name` (as the loader showed it).
    pub fn file_named(&self, name: &str) -> Option<FileId> {
        (0..)
            .map_while(|id| self.compilation.files.get(id).ok().map(|f| (id, f)))
            .find(|(_, f)| f.name() == name)
            .map(|(id, _)| id)
    }

    fn occurrence(&self, file: FileId, offset: usize) -> Option<&Occurrence> {
        self.index.at(file, offset)
    }

    /// Where the name at `offset` is defined.
    pub fn definition(&self, file: FileId, offset: usize) -> Option<Loc> {
        match self.occurrence(file, offset)?.role {
            Role::Symbol(id) => Some(self.index.symbol(id).def.clone()),
            _ => None,
        }
    }

    /// Every place that names what the word at `offset` names, the definition first where
    /// `with_definition`.
    pub fn references(&self, file: FileId, offset: usize, with_definition: bool) -> Vec<Loc> {
        let Some(Role::Symbol(id)) = self.occurrence(file, offset).map(|o| o.role) else {
            return Vec::new();
        };
        let def = self.index.symbol(id).def.clone();
        let mut out: Vec<Loc> = self.index.references(id).into_iter().filter(|l| *l != def).collect();
        if with_definition && self.index.symbol(id).kind != Kind::File {
            out.insert(0, def);
        }
        out
    }

    /// The word at `offset` where it can be renamed: a name this file defines and alone
    /// uses (a name an included file defines may be used by files this analysis never
    /// read).
    pub fn renamable(&self, file: FileId, offset: usize) -> Result<(SymbolId, Span), String> {
        let o = self.occurrence(file, offset).ok_or("no name here")?;
        let Role::Symbol(id) = o.role else {
            return Err("only names the program defines can be renamed".into());
        };
        let s = self.index.symbol(id);
        if s.kind == Kind::File {
            return Err("an included file is renamed on disk".into());
        }
        if s.def.file != file {
            let shown = self.compilation.files.get(s.def.file).map(|f| f.name().clone()).unwrap_or_default();
            return Err(format!("`{}` is defined in {shown}, which other files may use", s.name));
        }
        Ok((id, o.span.clone()))
    }

    /// The places to change to rename the name at `offset` to `to`.
    pub fn rename(&self, file: FileId, offset: usize, to: &str) -> Result<Vec<Loc>, String> {
        let (id, _) = self.renamable(file, offset)?;
        let is_name = to.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && to.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !is_name {
            return Err(format!("`{to}` is not a name"));
        }
        if tcodes::find(to).is_some() || tcodes::DIRECTIVES.contains(&to) {
            return Err(format!("`{to}` is a built-in name"));
        }
        if registers::input(to).is_some() || registers::output(to).is_some() {
            return Err(format!("`{to}` is a machine register"));
        }
        let scope = self.index.symbol(id).scope;
        if self.index.in_scope(scope).any(|(other, s)| other != id && s.name == to && s.kind != Kind::File) {
            return Err(format!("`{to}` is already a name here"));
        }
        let mut places = self.index.references(id);
        places.sort_by_key(|l| (l.file, l.span.start));
        places.dedup();
        Ok(places)
    }

    /// The hover text (Markdown) for the word at `offset`, and the word's span.
    pub fn hover(&self, file: FileId, offset: usize) -> Option<(Span, String)> {
        let o = self.occurrence(file, offset)?;
        let text = match o.role {
            Role::TCode(t) => tcode_doc(t),
            Role::Directive => directive_doc(&self.text(file)[o.span.clone()])?,
            Role::Input(r) => format!(
                "```tcode\n{}\n```\ninput register ({}, read-only): {}",
                r.name,
                Fixed::DEFAULT,
                r.doc
            ),
            Role::Output(r) => {
                let default = match r.default {
                    registers::Default::Input(i) => format!("`{i}`"),
                    registers::Default::Raw(raw) => format_raw(raw, Fixed::DEFAULT.frac_bits),
                };
                let mut s = format!(
                    "```tcode\n{}\n```\noutput register ({}): {}; {} until written",
                    r.name,
                    Fixed::DEFAULT,
                    r.doc,
                    default
                );
                self.add_range(&mut s, file, o);
                s
            }
            Role::Symbol(id) => self.symbol_doc(file, o, id),
            Role::Number => self.number_doc(file, o)?,
            Role::Str | Role::Unresolved => return None,
        };
        Some((o.span.clone(), text))
    }

    fn symbol_doc(&self, file: FileId, o: &Occurrence, id: SymbolId) -> String {
        let s = self.index.symbol(id);
        let mut out = match s.kind {
            Kind::File => format!("```tcode\ninclude \"{}\"\n```\n`{}`", s.name, s.detail),
            Kind::Scratch => format!("```tcode\n{}\n```\nscratch register ({})", s.name, Fixed::DEFAULT),
            Kind::Param | Kind::Const => {
                let what = if s.kind == Kind::Param {
                    "parameter: a uniform, changeable without recompiling"
                } else {
                    "constant: folded in at compile time"
                };
                format!("```tcode\n{}\n```\n{what}", s.detail)
            }
            _ => format!("```tcode\n{}\n```", s.detail),
        };
        if let Some(doc) = &s.doc {
            out.push_str("\n\n");
            out.push_str(doc.lines().next().unwrap_or(""));
        }
        if s.kind == Kind::Scratch {
            self.add_range(&mut out, file, o);
        }
        out
    }

    /// The range of the value a destination operand receives, or a source operand reads
    /// (the register's last write before its statement), from the facts.
    fn add_range(&self, out: &mut String, file: FileId, o: &Occurrence) {
        let (Some(facts), Slot::Operand { dest, .. }) = (&self.facts, o.slot) else { return };
        let writes = &self.compilation.writes;
        let found = if dest {
            let at = Loc::new(file, o.span.clone());
            writes.iter().rev().find(|w| w.at == at)
        } else {
            let name = &self.text(file)[o.span.clone()];
            writes.iter().rev().find(|w| {
                let at = w.expansion.first().map_or(&w.item, |(_, call)| call);
                w.register == name && at.file == file && at.span.start < o.stmt.start
            })
        };
        let Some(w) = found else { return };
        let what = if dest { "written here" } else { "holds here" };
        out.push_str(&format!("\n\n{what}: {}", describe_range(facts.ranges[w.value])));
    }

    fn number_doc(&self, file: FileId, o: &Occurrence) -> Option<String> {
        let text = &self.text(file)[o.span.clone()];
        let raw = parse_decimal(text, Fixed::DEFAULT, Rounding::Nearest).ok()?;
        let exact = parse_decimal(text, Fixed::DEFAULT, Rounding::Exact).is_ok();
        let value = format_raw(raw, Fixed::DEFAULT.frac_bits);
        let ty = Fixed::DEFAULT;
        let mut s = if exact {
            format!("`{value}` (raw {raw:#x} in {ty})")
        } else {
            format!("`{text}` is `{value}`, the nearest value in {ty} (raw {raw:#x})")
        };
        match o.slot {
            Slot::Lit { index } => {
                let owner = match tcodes::find(&o.head) {
                    Some(t) => lit_name(t, index).map(|n| format!("`{n}` of `{}`", t.name)),
                    None => self
                        .index
                        .global(&o.head)
                        .and_then(|m| {
                            self.index.in_scope(Some(m)).filter(|(_, x)| x.kind == Kind::MacroLit).nth(index)
                        })
                        .map(|(_, x)| format!("`{}` of macro `{}`", x.name, o.head)),
                };
                let line = self.compilation.files.get(file).ok().and_then(|f| {
                    codespan_reporting::files::Files::location(&self.compilation.files, file, o.span.start)
                        .ok()
                        .map(|l| (f.name().clone(), l))
                });
                s.push_str("\n\nuniform parameter");
                if let Some(owner) = owner {
                    s.push_str(&format!(" {owner}"));
                }
                if let Some((_, l)) = line {
                    s.push_str(&format!(", named `L{}C{}`", l.line_number, l.column_number));
                }
                s.push_str(": changeable without recompiling");
            }
            Slot::Value { index } => {
                if let Some(Role::Symbol(id)) = self
                    .index
                    .occurrences
                    .get(&file)
                    .and_then(|l| l.iter().find(|x| x.stmt == o.stmt && x.slot == Slot::Definition))
                    .map(|x| x.role)
                {
                    let d = self.index.symbol(id);
                    let many = self.index.occurrences.get(&file).is_some_and(|l| {
                        l.iter().filter(|x| x.stmt == o.stmt && matches!(x.slot, Slot::Value { .. })).count()
                            > 1
                    });
                    let name = if many { format!("{}.{index}", d.name) } else { d.name.clone() };
                    let what = if d.kind == Kind::Param { "value of parameter" } else { "value of constant" };
                    s.push_str(&format!("\n\n{what} `{name}`"));
                }
            }
            _ => {}
        }
        Some(s)
    }

    /// What may be written at `offset`: T-codes and macros at a statement's start,
    /// registers in operand positions, parameters and constants after `;` or `=`, file
    /// names (from `files`) in an include.
    pub fn completions(&self, file: FileId, offset: usize, files: &[String]) -> Vec<Completion> {
        let text = self.text(file);
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
        let before = &text[line_start..offset];
        let code = before.split('#').next().unwrap_or("");
        if code.len() < before.len() {
            return Vec::new();
        }
        let scope = self.index.macro_at(file, offset);
        let words: Vec<&str> =
            code.split(|c: char| c.is_whitespace() || c == ',').filter(|w| !w.is_empty()).collect();
        let typing = !code.ends_with(|c: char| c.is_whitespace() || c == ',' || c == ';' || c == '=');
        let settled = words.len() - usize::from(typing && !words.is_empty());
        let head = words.first().copied().unwrap_or("");
        let mut out = Vec::new();
        if head == "include" {
            if code.contains('"') || settled >= 1 {
                for f in files {
                    out.push(Completion {
                        label: f.clone(),
                        kind: CompletionKind::File,
                        detail: "T-code file".into(),
                    });
                }
            }
            return out;
        }
        if settled == 0 {
            for t in tcodes::TCODES {
                out.push(Completion {
                    label: t.name.into(),
                    kind: CompletionKind::TCode,
                    detail: t.forms.iter().map(|f| f.syntax).collect::<Vec<_>>().join("  |  "),
                });
            }
            for d in tcodes::DIRECTIVES {
                out.push(Completion {
                    label: d.to_string(),
                    kind: CompletionKind::Directive,
                    detail: "directive".into(),
                });
            }
            for (_, s) in self.index.in_scope(None).filter(|(_, s)| s.kind == Kind::Macro) {
                out.push(Completion {
                    label: s.name.clone(),
                    kind: CompletionKind::Macro,
                    detail: s.detail.clone(),
                });
            }
            return out;
        }
        if matches!(head, "macro" | "local" | "endmacro") {
            return out;
        }
        let literal = code.contains(';') || code.contains('=');
        for (_, s) in self.index.in_scope(scope) {
            let kind = match (s.kind, literal) {
                (Kind::Param, true) => CompletionKind::Param,
                (Kind::Const, true) | (Kind::MacroLit, true) => CompletionKind::Const,
                (Kind::Scratch | Kind::MacroParam | Kind::Local, false) => CompletionKind::Register,
                _ => continue,
            };
            if matches!(head, "param" | "const") && kind != CompletionKind::Const {
                continue;
            }
            out.push(Completion { label: s.name.clone(), kind, detail: s.detail.clone() });
        }
        if !literal {
            for r in registers::INPUTS {
                out.push(Completion {
                    label: r.name.into(),
                    kind: CompletionKind::Register,
                    detail: format!("input: {}", r.doc),
                });
            }
            for r in registers::OUTPUTS {
                out.push(Completion {
                    label: r.name.into(),
                    kind: CompletionKind::Register,
                    detail: format!("output: {}", r.doc),
                });
            }
        }
        out
    }

    /// The outline of a file: its macros (with their parameters and locals), parameters,
    /// constants, scratch registers (where first written) and includes.
    pub fn outline(&self, file: FileId) -> Vec<Outline> {
        let mut out: Vec<Outline> = Vec::new();
        let mut children: std::collections::HashMap<SymbolId, Vec<Outline>> = Default::default();
        for (id, s) in self.index.symbols.iter() {
            if s.def.file != file || s.kind == Kind::File {
                continue;
            }
            let o = Outline {
                name: s.name.clone(),
                kind: s.kind,
                detail: s.detail.clone(),
                extent: s.extent.span.clone(),
                name_span: s.def.span.clone(),
                children: Vec::new(),
            };
            match s.scope {
                Some(m) => children.entry(m).or_default().push(o),
                None => {
                    let _ = id;
                    out.push(o);
                }
            }
        }
        for (id, s) in self.index.symbols.iter() {
            if let Some(kids) = children.remove(&id) {
                if let Some(o) = out.iter_mut().find(|o| o.kind == Kind::Macro && o.name == s.name) {
                    o.children = kids;
                }
            }
        }
        for o in self.index.occurrences.get(&file).into_iter().flatten() {
            if let (Slot::Path, Role::Symbol(id)) = (o.slot, o.role) {
                out.push(Outline {
                    name: self.index.symbol(id).name.clone(),
                    kind: Kind::File,
                    detail: self.index.symbol(id).detail.clone(),
                    extent: o.stmt.clone(),
                    name_span: o.span.clone(),
                    children: Vec::new(),
                });
            }
        }
        out.sort_by_key(|o| o.extent.start);
        out
    }

    /// Every word and comment of a file with what it is, in source order.
    pub fn highlights(&self, file: FileId) -> Vec<(Span, Highlight)> {
        let mut out: Vec<(Span, Highlight)> = Vec::new();
        for o in self.index.occurrences.get(&file).into_iter().flatten() {
            let h = match o.role {
                Role::TCode(t) if t.name.starts_with("if_") || matches!(t.name, "else" | "endif") => {
                    Highlight::Conditional
                }
                Role::TCode(_) => Highlight::TCode,
                Role::Directive => Highlight::Directive,
                Role::Input(_) => Highlight::Input,
                Role::Output(_) => Highlight::Output,
                Role::Number => Highlight::Number,
                Role::Str => Highlight::Str,
                Role::Unresolved => continue,
                Role::Symbol(id) => match self.index.symbol(id).kind {
                    Kind::Macro => Highlight::Macro,
                    Kind::Param => Highlight::Param,
                    Kind::Const => Highlight::Const,
                    Kind::Scratch | Kind::Local => Highlight::Scratch,
                    Kind::MacroParam | Kind::MacroLit => Highlight::MacroParam,
                    Kind::File => Highlight::Str,
                },
            };
            out.push((o.span.clone(), h));
        }
        for c in self.index.comments.get(&file).into_iter().flatten() {
            out.push((c.clone(), Highlight::Comment));
        }
        out.sort_by_key(|(s, _)| s.start);
        out
    }

    /// Replacements for a misspelt name in `span` of `file`: a register written in the
    /// wrong case, an unknown T-code or macro, an undefined register, parameter or constant
    /// close to one that exists.
    pub fn fixes(&self, file: FileId, span: Span) -> Vec<Fix> {
        let mut out = Vec::new();
        let text = self.text(file);
        for o in self.index.occurrences.get(&file).into_iter().flatten() {
            if o.span.end < span.start || o.span.start > span.end {
                continue;
            }
            let Some(word) = text.get(o.span.clone()) else { continue };
            let candidates: Vec<String> = match (o.role, o.slot) {
                (Role::Unresolved, Slot::Head) => tcodes::TCODES
                    .iter()
                    .map(|t| t.name.to_string())
                    .chain(
                        self.index
                            .in_scope(None)
                            .filter(|(_, s)| s.kind == Kind::Macro)
                            .map(|(_, s)| s.name.clone()),
                    )
                    .collect(),
                (Role::Unresolved, Slot::Lit { .. } | Slot::Value { .. }) => self
                    .index
                    .in_scope(self.index.macro_at(file, o.span.start))
                    .filter(|(_, s)| matches!(s.kind, Kind::Param | Kind::Const | Kind::MacroLit))
                    .map(|(_, s)| s.name.clone())
                    .collect(),
                (Role::Symbol(id), Slot::Operand { .. }) if self.index.symbol(id).kind == Kind::Scratch => {
                    if let Some(r) = registers::near_miss(word) {
                        vec![r.to_string()]
                    } else if self.written(id) {
                        continue;
                    } else {
                        registers::INPUTS
                            .iter()
                            .map(|r| r.name.to_string())
                            .chain(registers::OUTPUTS.iter().map(|r| r.name.to_string()))
                            .chain(
                                self.index
                                    .in_scope(self.index.macro_at(file, o.span.start))
                                    .filter(|&(other, s)| {
                                        other != id
                                            && matches!(
                                                s.kind,
                                                Kind::Scratch | Kind::MacroParam | Kind::Local
                                            )
                                            && (s.kind != Kind::Scratch || self.written(other))
                                    })
                                    .map(|(_, s)| s.name.clone()),
                            )
                            .collect()
                    }
                }
                _ => continue,
            };
            if let Some(best) = closest(word, &candidates) {
                out.push(Fix {
                    title: format!("change `{word}` to `{best}`"),
                    loc: Loc::new(file, o.span.clone()),
                    replacement: best,
                });
            }
        }
        out
    }

    /// Whether a scratch register is written anywhere.
    fn written(&self, id: SymbolId) -> bool {
        self.index.occurrences.values().flatten().any(|o| {
            o.role == Role::Symbol(id)
                && (matches!(o.slot, Slot::Operand { dest: true, .. })
                    || (matches!(o.slot, Slot::Operand { .. }) && self.index.global(&o.head).is_some()))
        })
    }

    /// Inlay hints for `file`: per line, the bits of the values it writes (from the facts),
    /// and the machine cycles `cycles` gives the statements of that line (each T-code's
    /// span, or the outermost macro call's, with its cycles).
    pub fn hints(&self, file: FileId, cycles: &[(SourceSpan, u64)]) -> Vec<Hint> {
        let text = self.text(file);
        let mut lines: std::collections::BTreeMap<usize, (Vec<(String, u32)>, u64)> = Default::default();
        let starts: Vec<usize> =
            std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
        let line_of = |offset: usize| starts.partition_point(|&s| s <= offset) - 1;
        if let Some(facts) = &self.facts {
            for w in &self.compilation.writes {
                let at = w.expansion.first().map_or(&w.item, |(_, call)| call);
                if at.file != file {
                    continue;
                }
                let bits = range_bits(facts.ranges[w.value]);
                let regs = &mut lines.entry(line_of(at.span.start)).or_default().0;
                match regs.iter_mut().find(|(r, _)| *r == w.register) {
                    Some(slot) => slot.1 = bits,
                    None => regs.push((w.register.clone(), bits)),
                }
            }
        }
        for (span, c) in cycles {
            if span.file as usize == file {
                lines.entry(line_of(span.start as usize)).or_default().1 += c;
            }
        }
        let mut out = Vec::new();
        for (line, (regs, cycles)) in lines {
            let Some(&start) = starts.get(line) else { continue };
            let end = text[start..].find('\n').map_or(text.len(), |i| start + i);
            let code = text[start..end].split('#').next().unwrap_or("");
            let at = start + code.trim_end().len();
            let mut parts = Vec::new();
            match regs.as_slice() {
                [] => {}
                [(_, b)] => parts.push(format!("{b} bits")),
                many if many.iter().all(|(_, b)| *b == many[0].1) => {
                    parts.push(format!("{} bits", many[0].1))
                }
                many => parts.push(
                    many.iter().map(|(r, b)| format!("{r} {b}")).collect::<Vec<_>>().join(", ") + " bits",
                ),
            }
            if cycles > 0 {
                parts.push(format!("{cycles} cycles"));
            }
            if !parts.is_empty() {
                out.push(Hint { at, text: parts.join(" · ") });
            }
        }
        out
    }
}

/// The bits a value in `r` needs: a sign bit only where it can be negative.
pub fn range_bits(r: Range) -> u32 {
    let len = |v: i128| 128 - v.leading_zeros();
    if r.lo >= 0 {
        len(r.hi).max(1)
    } else {
        1 + len(-(r.lo + 1)).max(len(r.hi.max(0)))
    }
}

fn describe_range(r: Range) -> String {
    let f = Fixed::DEFAULT.frac_bits;
    let show = |v: i128| format_raw(v as i64, f);
    let bits = range_bits(r);
    let sign = if r.lo < 0 { "signed" } else { "not negative" };
    if r.lo == r.hi {
        format!("always {} ({bits} bits)", show(r.lo))
    } else {
        format!("{} to {} ({bits} bits, {sign})", show(r.lo), show(r.hi))
    }
}

fn tcode_doc(t: &tcodes::TCode) -> String {
    let forms: Vec<&str> = t.forms.iter().map(|f| f.syntax).collect();
    format!("```tcode\n{}\n```\n{}", forms.join("\n"), t.doc)
}

fn directive_doc(word: &str) -> Option<String> {
    let doc = match word {
        "include" => "include \"FILE.tc\"\n```\nreads a file's macros, definitions and T-codes here, once",
        "macro" => "macro NAME REG, REG; LIT, LIT\n```\nstarts a macro definition, up to `endmacro`",
        "endmacro" => "endmacro\n```\nends a macro definition",
        "local" => "local NAME, NAME\n```\na macro's own scratch registers, renamed at each call",
        "const" => "const NAME = VALUE, ...\n```\nnamed compile-time constants",
        "param" => "param NAME = VALUE, ...\n```\nnamed uniform parameters, changeable without recompiling",
        _ => return None,
    };
    Some(format!("```tcode\n{doc}"))
}

/// The name of a T-code's `index`th literal, from its first form's syntax.
fn lit_name(t: &tcodes::TCode, index: usize) -> Option<String> {
    let form = t.forms.iter().find(|f| f.lits > index)?;
    let lits = form.syntax.split_once(';')?.1;
    let names: Vec<&str> =
        lits.split(',').map(|s| s.trim().trim_start_matches('[').trim_end_matches(']').trim()).collect();
    match names.get(index) {
        Some(n) if *n != "..." => Some(n.to_string()),
        _ => Some(format!("literal {}", index + 1)),
    }
}

/// The candidate closest to `word`: equal but for case, or within two edits.
fn closest(word: &str, candidates: &[String]) -> Option<String> {
    if let Some(c) = candidates.iter().find(|c| c.as_str() != word && c.eq_ignore_ascii_case(word)) {
        return Some(c.clone());
    }
    candidates
        .iter()
        .filter(|c| c.as_str() != word && c.len().abs_diff(word.len()) <= 2)
        .map(|c| (crate::expand::edit_distance(c, word), c))
        .filter(|(d, c)| *d <= 2 && *d < c.len())
        .min()
        .map(|(_, c)| c.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The editors' TextMate grammar names every T-code and machine register.
    #[test]
    fn the_textmate_grammar_knows_every_name() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("editors/tcode.tmLanguage.json");
        let g: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let repo = &g["repository"];
        let words = |pattern: &str| -> Vec<String> {
            let inner = pattern.split_once('(').map_or("", |(_, r)| r).split(')').next().unwrap_or("");
            inner.split('|').map(str::to_string).collect()
        };
        let tcodes: Vec<String> =
            [repo["tcode"]["match"].as_str().unwrap(), repo["conditional"]["match"].as_str().unwrap()]
                .iter()
                .flat_map(|p| words(p))
                .collect();
        for t in tcodes::TCODES {
            assert!(tcodes.contains(&t.name.to_string()), "the grammar lacks `{}`", t.name);
        }
        assert_eq!(tcodes.len(), tcodes::TCODES.len());
        let regs = repo["register"]["patterns"].as_array().unwrap();
        let inputs = words(regs[0]["match"].as_str().unwrap());
        let outputs = words(regs[1]["match"].as_str().unwrap());
        assert_eq!(inputs, registers::INPUTS.iter().map(|r| r.name.to_string()).collect::<Vec<_>>());
        assert_eq!(outputs, registers::OUTPUTS.iter().map(|r| r.name.to_string()).collect::<Vec<_>>());
    }

    fn analyse(text: &str) -> Analysis {
        let mut loader = crate::expand::MemLoader::default();
        loader.files.insert("t.tc".into(), text.to_string());
        Analysis::new(&mut loader, "t.tc")
    }

    /// `text` without its `$0` marks, and where each mark was in that text, in order: one
    /// mark is a cursor, a pair a range.
    fn marked(text: &str) -> (String, Vec<usize>) {
        let pieces: Vec<&str> = text.split("$0").collect();
        let mut clean = String::new();
        let mut marks = Vec::new();
        for (k, piece) in pieces.iter().enumerate() {
            if k > 0 {
                marks.push(clean.len());
            }
            clean.push_str(piece);
        }
        (clean, marks)
    }

    /// Each kind of misspelt name gets its fix: a T-code, a parameter, a register read
    /// before any write, an output register in the wrong case; a name that is right has
    /// none.
    #[test]
    fn misspelt_names_are_fixed() {
        let (text, marks) = marked(
            "param courses = 4\n$0mull$0 A, U; $0coarses$0\nmul B, U; coarses\ncopy $0D_green$0, B\n\
             copy D_Red, $0d_blue$0\ncopy $0D_Blue$0, B\n",
        );
        let a = analyse(&text);
        let fixes: Vec<Vec<String>> = marks
            .chunks(2)
            .map(|r| a.fixes(ROOT, r[0]..r[1]).into_iter().map(|f| f.replacement).collect())
            .collect();
        assert_eq!(fixes, [vec!["mul"], vec!["courses"], vec!["D_Green"], vec!["D_Blue"], vec![]]);
    }

    /// Definitions, references and hovers answer in a file with errors too: from the use of
    /// a register (the first mark) to its definition through a macro call (the second), and
    /// from the call to the macro's name.
    #[test]
    fn a_file_with_errors_is_still_indexed() {
        let (text, marks) = marked(
            "macro $0twice d, s\n    add d, s, s\nendmacro\n$0twice $0X, U\nfrob Y\ncopy D_Red, $0X\n",
        );
        let [name, call, def, use_at] = marks[..] else { panic!("four marks") };
        let a = analyse(&text);
        assert!(a.compilation.has_errors());
        let found = a.definition(ROOT, use_at).expect("X has a definition");
        assert_eq!(found.span.start, def);
        assert_eq!(a.references(ROOT, use_at, true).len(), 2);
        assert_eq!(a.definition(ROOT, call).map(|l| l.span.start), Some(name));
        let (_, hover) = a.hover(ROOT, call).expect("a hover on the call");
        assert!(hover.contains("macro twice d, s"), "{hover}");
    }

    #[test]
    fn bits_of_ranges() {
        assert_eq!(range_bits(Range::new(0, 0)), 1);
        assert_eq!(range_bits(Range::new(0, 65536)), 17);
        assert_eq!(range_bits(Range::new(-1, 0)), 1);
        assert_eq!(range_bits(Range::new(-65536, 65536)), 18);
        assert_eq!(range_bits(Range::new(-65536, 65535)), 17);
    }
}
