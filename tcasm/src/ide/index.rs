//! The symbol index of a compilation: every name in every file it read, resolved to what it
//! means. It is built from the parsed statements, not from the expanded program, so it
//! answers for files with errors too (a half-written line is simply not in it).

use crate::ast::{Arg, Span, Spanned, Stmt};
use crate::diag::{FileId, Loc};
use crate::registers::{self, InputReg, OutputReg};
use crate::tcodes::{self, TCode};
use crate::Compilation;
use std::collections::HashMap;
use tcir::PrimaryMap;

/// An index into [`Index::symbols`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SymbolId(u32);
tcir::entity_impl!(SymbolId);

/// What a user-defined name is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    Macro,
    /// `param NAME = ...`: a uniform, changeable without recompiling.
    Param,
    /// `const NAME = ...`: a compile-time constant.
    Const,
    /// A scratch register of the program (any name that is no machine register).
    Scratch,
    /// A macro's register parameter.
    MacroParam,
    /// A macro's literal parameter (after `;`).
    MacroLit,
    /// A macro's `local` register.
    Local,
    /// An included file.
    File,
}

/// A user-defined name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Symbol {
    pub name: String,
    pub kind: Kind,
    /// Its name where it is defined (a scratch register: where it is first written).
    pub def: Loc,
    /// The whole definition: a macro's lines, a definition's statement.
    pub extent: Loc,
    /// The macro a parameter or local belongs to.
    pub scope: Option<SymbolId>,
    /// The definition as written, one line (`macro ramp t; r0, g0, b0, r1, g1, b1`).
    pub detail: String,
    /// The comment above the definition, or at the end of its line.
    pub doc: Option<String>,
    /// A file's id, for [`Kind::File`].
    pub file: Option<FileId>,
}

/// What one word of the source means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    TCode(&'static TCode),
    /// `include`, `macro`, `endmacro`, `local`, `const`, `param`.
    Directive,
    Input(&'static InputReg),
    Output(&'static OutputReg),
    Symbol(SymbolId),
    /// A name that means nothing here (the compiler reports it).
    Unresolved,
    Number,
    Str,
}

/// Where in its statement a word stands, for completion, hovers and fixes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// The statement's first word.
    Head,
    /// A register operand; `dest` where the T-code writes it.
    Operand { index: usize, dest: bool },
    /// A literal parameter after `;`.
    Lit { index: usize },
    /// The name a `macro`, `const`, `param` or `local` line defines.
    Definition,
    /// A value of a `const` or `param` definition.
    Value { index: usize },
    /// The path of an `include`.
    Path,
}

/// One word of the source and its meaning.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Occurrence {
    pub span: Span,
    pub role: Role,
    pub slot: Slot,
    /// The statement it is in.
    pub stmt: Span,
    /// The head of that statement (its T-code, macro or directive).
    pub head: String,
}

/// Every symbol of a compilation and every word of each file.
#[derive(Clone, Debug, Default)]
pub struct Index {
    pub symbols: PrimaryMap<SymbolId, Symbol>,
    /// Each file's words in source order.
    pub occurrences: HashMap<FileId, Vec<Occurrence>>,
    /// Each file's comments.
    pub comments: HashMap<FileId, Vec<Span>>,
    globals: HashMap<String, SymbolId>,
}

impl Index {
    pub fn symbol(&self, id: SymbolId) -> &Symbol {
        &self.symbols[id]
    }

    /// The word at byte `offset` of `file` (its end counts, so a cursor just after a word
    /// finds it).
    pub fn at(&self, file: FileId, offset: usize) -> Option<&Occurrence> {
        let list = self.occurrences.get(&file)?;
        let i = list.partition_point(|o| o.span.end < offset);
        list.get(i).filter(|o| o.span.start <= offset)
    }

    /// Every place that names `id`, its definition included, in file and source order.
    pub fn references(&self, id: SymbolId) -> Vec<Loc> {
        let mut files: Vec<&FileId> = self.occurrences.keys().collect();
        files.sort();
        let mut out = Vec::new();
        for &file in files {
            for o in &self.occurrences[&file] {
                if o.role == Role::Symbol(id) {
                    out.push(Loc::new(file, o.span.clone()));
                }
            }
        }
        out
    }

    /// The global (not macro-scoped) symbol named `name` of one of `kinds`.
    pub fn global(&self, name: &str) -> Option<SymbolId> {
        self.globals.get(name).copied()
    }

    /// The symbols in scope at a statement: the globals, and a macro's own names inside it.
    pub fn in_scope(&self, scope: Option<SymbolId>) -> impl Iterator<Item = (SymbolId, &Symbol)> {
        self.symbols.iter().filter(move |(_, s)| s.scope.is_none() || s.scope == scope)
    }

    /// The macro whose body holds byte `offset` of `file`, if any.
    pub fn macro_at(&self, file: FileId, offset: usize) -> Option<SymbolId> {
        self.symbols
            .iter()
            .find(|(_, s)| s.kind == Kind::Macro && s.extent.file == file && s.extent.span.contains(&offset))
            .map(|(id, _)| id)
    }

    fn add(&mut self, s: Symbol) -> SymbolId {
        self.symbols.push(s)
    }
}

/// The comments of a text: from a `#` outside a string to the end of its line.
pub fn comments(text: &str) -> Vec<Span> {
    let mut out = Vec::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        let mut in_str = false;
        for (i, c) in line.char_indices() {
            match c {
                '"' => in_str = !in_str,
                '#' if !in_str => {
                    let end = line.trim_end_matches(['\n', '\r']).len();
                    out.push(start + i..start + end);
                    break;
                }
                _ => {}
            }
        }
        start += line.len();
    }
    out
}

/// How many of a T-code's first operands it writes.
pub fn dests(t: &TCode) -> usize {
    let Some(form) = t.forms.first() else { return 0 };
    let operands = form.syntax.split_once(' ').map_or("", |(_, rest)| rest);
    let operands = operands.split(';').next().unwrap_or("");
    operands.split(',').map(str::trim).take_while(|o| matches!(*o, "DEST" | "R" | "G" | "B")).count()
}

struct Builder<'c> {
    c: &'c Compilation,
    index: Index,
    /// Names defined by each macro, by macro.
    scoped: HashMap<(SymbolId, String), SymbolId>,
    /// Scratch registers: each occurrence (file, position in its list) with whether it is
    /// written there, to find the first write.
    scratch_uses: HashMap<SymbolId, Vec<(FileId, Span, bool)>>,
}

/// Builds the index of a compilation.
pub fn build(c: &Compilation) -> Index {
    let mut b = Builder { c, index: Index::default(), scoped: HashMap::new(), scratch_uses: HashMap::new() };
    for (file, stmts) in &c.parsed {
        b.definitions(*file, stmts);
    }
    for (file, stmts) in &c.parsed {
        b.words(*file, stmts);
        let text = b.text(*file);
        b.index.comments.insert(*file, comments(text));
    }
    for (id, uses) in std::mem::take(&mut b.scratch_uses) {
        let first = uses.iter().find(|u| u.2).or(uses.first());
        if let Some((file, span, _)) = first {
            let s = &mut b.index.symbols[id];
            s.def = Loc::new(*file, span.clone());
            s.extent = s.def.clone();
        }
    }
    for list in b.index.occurrences.values_mut() {
        list.sort_by_key(|o| o.span.start);
    }
    b.index
}

fn name_of(a: &Spanned<Arg>) -> Option<&str> {
    match &a.node {
        Arg::Name(n) => Some(n),
        _ => None,
    }
}

impl Builder<'_> {
    fn text(&self, file: FileId) -> &str {
        self.c.files.get(file).map(|f| f.source().as_str()).unwrap_or("")
    }

    /// The statement's own line of source, trimmed, without its comment.
    fn line_text(&self, file: FileId, span: &Span) -> String {
        let text = self.text(file);
        let s = text.get(span.clone()).unwrap_or("");
        s.split_whitespace().collect::<Vec<_>>().join(" ")
    }

    /// The comment lines just above `at` (a line start), or the comment closing its line.
    fn doc(&self, file: FileId, span: &Span) -> Option<String> {
        let text = self.text(file);
        let line_start = text[..span.start.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[span.end.min(text.len())..].find('\n').map_or(text.len(), |i| span.end + i);
        let mut above = Vec::new();
        let mut lines = text[..line_start].lines().rev();
        for l in lines.by_ref() {
            match l.trim().strip_prefix('#') {
                Some(c) => above.push(c.trim().to_string()),
                None => break,
            }
        }
        above.reverse();
        if !above.is_empty() {
            return Some(above.join("\n"));
        }
        let own = &text[span.end.min(line_end)..line_end];
        comments(own).first().map(|c| own[c.clone()].trim_start_matches('#').trim().to_string())
    }

    fn definitions(&mut self, file: FileId, stmts: &[Stmt]) {
        let mut open: Option<SymbolId> = None;
        for stmt in stmts {
            match stmt {
                Stmt::Def { keyword, name, span, .. } => {
                    let kind = match keyword.node.as_str() {
                        "param" => Kind::Param,
                        "const" => Kind::Const,
                        _ => continue,
                    };
                    if open.is_some() || self.index.globals.contains_key(&name.node) {
                        continue;
                    }
                    let s = Symbol {
                        name: name.node.clone(),
                        kind,
                        def: Loc::new(file, name.span.clone()),
                        extent: Loc::new(file, span.clone()),
                        scope: None,
                        detail: self.line_text(file, span),
                        doc: self.doc(file, span),
                        file: None,
                    };
                    let id = self.index.add(s);
                    self.index.globals.insert(name.node.clone(), id);
                }
                Stmt::Op { head, label, args, lits, span } => match head.node.as_str() {
                    "macro" if open.is_none() => open = self.macro_head(file, label, args, lits, span),
                    "endmacro" => {
                        if let Some(m) = open.take() {
                            let s = &mut self.index.symbols[m];
                            s.extent.span.end = span.end;
                        }
                    }
                    "local" => {
                        if let Some(m) = open {
                            for a in args {
                                if let Some(n) = name_of(a) {
                                    self.scoped_symbol(m, n, Kind::Local, file, &a.span, span);
                                }
                            }
                        }
                    }
                    _ => {}
                },
            }
        }
        // An unterminated macro runs to the end of its file.
        if let Some(m) = open {
            let end = self.text(file).len();
            self.index.symbols[m].extent.span.end = end;
        }
    }

    fn macro_head(
        &mut self,
        file: FileId,
        label: &Option<Spanned<String>>,
        args: &[Spanned<Arg>],
        lits: &Option<(usize, Vec<Spanned<Arg>>)>,
        span: &Span,
    ) -> Option<SymbolId> {
        let (name, params): (Spanned<String>, &[Spanned<Arg>]) = match (label, args.split_first()) {
            (Some(l), _) => (l.clone(), args),
            (None, Some((first, rest))) if rest.is_empty() => {
                (Spanned { node: name_of(first)?.to_string(), span: first.span.clone() }, rest)
            }
            _ => return None,
        };
        if self.index.globals.contains_key(&name.node) || tcodes::find(&name.node).is_some() {
            return None;
        }
        let s = Symbol {
            name: name.node.clone(),
            kind: Kind::Macro,
            def: Loc::new(file, name.span.clone()),
            extent: Loc::new(file, span.clone()),
            scope: None,
            detail: self.line_text(file, span),
            doc: self.doc(file, span),
            file: None,
        };
        let id = self.index.add(s);
        self.index.globals.insert(name.node, id);
        for a in params {
            if let Some(n) = name_of(a) {
                self.scoped_symbol(id, n, Kind::MacroParam, file, &a.span, span);
            }
        }
        for a in lits.iter().flat_map(|(_, l)| l) {
            if let Some(n) = name_of(a) {
                self.scoped_symbol(id, n, Kind::MacroLit, file, &a.span, span);
            }
        }
        Some(id)
    }

    fn scoped_symbol(&mut self, m: SymbolId, name: &str, kind: Kind, file: FileId, at: &Span, stmt: &Span) {
        if self.scoped.contains_key(&(m, name.to_string())) {
            return;
        }
        let what = match kind {
            Kind::Local => "local register",
            Kind::MacroLit => "literal parameter",
            _ => "register parameter",
        };
        let s = Symbol {
            name: name.to_string(),
            kind,
            def: Loc::new(file, at.clone()),
            extent: Loc::new(file, stmt.clone()),
            scope: Some(m),
            detail: format!("{what} of macro `{}`", self.index.symbol(m).name),
            doc: None,
            file: None,
        };
        let id = self.index.add(s);
        self.scoped.insert((m, name.to_string()), id);
    }

    fn push(&mut self, file: FileId, o: Occurrence) {
        self.index.occurrences.entry(file).or_default().push(o);
    }

    fn words(&mut self, file: FileId, stmts: &[Stmt]) {
        let mut open: Option<SymbolId> = None;
        for stmt in stmts {
            let stmt_span = stmt.span();
            match stmt {
                Stmt::Def { keyword, name, values, .. } => {
                    let head = keyword.node.clone();
                    let w = |span: &Span, role, slot| Occurrence {
                        span: span.clone(),
                        role,
                        slot,
                        stmt: stmt_span.clone(),
                        head: head.clone(),
                    };
                    let kw = if matches!(head.as_str(), "param" | "const") {
                        Role::Directive
                    } else {
                        Role::Unresolved
                    };
                    self.push(file, w(&keyword.span, kw, Slot::Head));
                    let role = match self.index.global(&name.node) {
                        Some(id) if matches!(self.index.symbol(id).kind, Kind::Param | Kind::Const) => {
                            Role::Symbol(id)
                        }
                        _ => Role::Unresolved,
                    };
                    self.push(file, w(&name.span, role, Slot::Definition));
                    for (index, v) in values.iter().enumerate() {
                        let role = self.literal_role(None, v);
                        self.push(file, w(&v.span, role, Slot::Value { index }));
                    }
                }
                Stmt::Op { head, label, args, lits, .. } => {
                    let w = |span: &Span, role, slot| Occurrence {
                        span: span.clone(),
                        role,
                        slot,
                        stmt: stmt_span.clone(),
                        head: head.node.clone(),
                    };
                    match head.node.as_str() {
                        "macro" => {
                            self.push(file, w(&head.span, Role::Directive, Slot::Head));
                            open = self
                                .index
                                .macro_at(file, head.span.start)
                                .filter(|&m| self.index.symbol(m).extent.span.start == stmt_span.start);
                            let names = label
                                .iter()
                                .map(|l| (l.span.clone(), Some(l.node.clone())))
                                .chain(args.iter().map(|a| (a.span.clone(), name_of(a).map(str::to_string))));
                            for (i, (span, n)) in names.enumerate() {
                                let role = match (open, n) {
                                    (Some(m), Some(_)) if i == 0 => Role::Symbol(m),
                                    (Some(m), Some(n)) => self.scoped_role(m, &n).unwrap_or(Role::Unresolved),
                                    _ => Role::Unresolved,
                                };
                                self.push(file, w(&span, role, Slot::Definition));
                            }
                            for a in lits.iter().flat_map(|(_, l)| l) {
                                let role = self.defined(open, a);
                                self.push(file, w(&a.span, role, Slot::Definition));
                            }
                        }
                        "endmacro" => {
                            self.push(file, w(&head.span, Role::Directive, Slot::Head));
                            open = None;
                        }
                        "local" => {
                            self.push(file, w(&head.span, Role::Directive, Slot::Head));
                            for a in args {
                                let role = self.defined(open, a);
                                self.push(file, w(&a.span, role, Slot::Definition));
                            }
                        }
                        "include" => {
                            self.push(file, w(&head.span, Role::Directive, Slot::Head));
                            for a in args {
                                let role = self.include_role(file, a);
                                self.push(file, w(&a.span, role, Slot::Path));
                            }
                        }
                        _ => self.statement(file, open, stmt, w),
                    }
                }
            }
        }
    }

    fn statement(
        &mut self,
        file: FileId,
        open: Option<SymbolId>,
        stmt: &Stmt,
        w: impl Fn(&Span, Role, Slot) -> Occurrence,
    ) {
        let Stmt::Op { head, label, args, lits, .. } = stmt else { return };
        let (head_role, dests) = match (tcodes::find(&head.node), self.index.global(&head.node)) {
            (Some(t), _) => (Role::TCode(t), dests(t)),
            (None, Some(m)) if self.index.symbol(m).kind == Kind::Macro => (Role::Symbol(m), usize::MAX),
            _ => (Role::Unresolved, 0),
        };
        self.push(file, w(&head.span, head_role, Slot::Head));
        let label = label.iter().map(|l| Spanned { node: Arg::Name(l.node.clone()), span: l.span.clone() });
        let operands: Vec<Spanned<Arg>> = label.chain(args.iter().cloned()).collect();
        for (index, a) in operands.iter().enumerate() {
            let dest = index < dests;
            let role = match &a.node {
                Arg::Name(n) => self.register_role(file, open, n, &a.span, dest),
                Arg::Number(_) => Role::Number,
                Arg::Str(_) => Role::Str,
            };
            self.push(file, w(&a.span, role, Slot::Operand { index, dest }));
        }
        for (index, a) in lits.iter().flat_map(|(_, l)| l).enumerate() {
            let role = self.literal_role(open, a);
            self.push(file, w(&a.span, role, Slot::Lit { index }));
        }
    }

    /// What a name a macro's head or `local` line defines is (where the macro is open).
    fn defined(&self, open: Option<SymbolId>, a: &Spanned<Arg>) -> Role {
        match (open, name_of(a)) {
            (Some(m), Some(n)) => self.scoped_role(m, n).unwrap_or(Role::Unresolved),
            _ => Role::Unresolved,
        }
    }

    fn scoped_role(&self, m: SymbolId, name: &str) -> Option<Role> {
        self.scoped.get(&(m, name.to_string())).map(|&id| Role::Symbol(id))
    }

    fn register_role(
        &mut self,
        file: FileId,
        open: Option<SymbolId>,
        name: &str,
        span: &Span,
        dest: bool,
    ) -> Role {
        if let Some(role) = open.and_then(|m| self.scoped_role(m, name)) {
            if let Role::Symbol(id) = role {
                if self.index.symbol(id).kind != Kind::MacroLit {
                    return role;
                }
            }
        }
        if let Some(r) = registers::input(name) {
            return Role::Input(r);
        }
        if let Some(r) = registers::output(name) {
            return Role::Output(r);
        }
        let key = format!("register {name}");
        let id = match self.index.globals.get(&key) {
            Some(&id) => id,
            None => {
                let id = self.index.add(Symbol {
                    name: name.to_string(),
                    kind: Kind::Scratch,
                    def: Loc::new(file, span.clone()),
                    extent: Loc::new(file, span.clone()),
                    scope: None,
                    detail: format!("scratch register `{name}`"),
                    doc: None,
                    file: None,
                });
                self.index.globals.insert(key, id);
                id
            }
        };
        self.scratch_uses.entry(id).or_default().push((file, span.clone(), dest));
        Role::Symbol(id)
    }

    fn literal_role(&self, open: Option<SymbolId>, a: &Spanned<Arg>) -> Role {
        match &a.node {
            Arg::Number(_) => Role::Number,
            Arg::Str(_) => Role::Str,
            Arg::Name(n) => {
                if let Some(Role::Symbol(id)) = open.and_then(|m| self.scoped_role(m, n)) {
                    if self.index.symbol(id).kind == Kind::MacroLit {
                        return Role::Symbol(id);
                    }
                }
                match self.index.global(n) {
                    Some(id) if matches!(self.index.symbol(id).kind, Kind::Param | Kind::Const) => {
                        Role::Symbol(id)
                    }
                    _ => Role::Unresolved,
                }
            }
        }
    }

    fn include_role(&mut self, file: FileId, a: &Spanned<Arg>) -> Role {
        let Arg::Str(path) = &a.node else { return Role::Unresolved };
        let target = self
            .c
            .includes
            .iter()
            .find(|(loc, _)| loc.file == file && loc.span == a.span)
            .and_then(|(_, t)| *t);
        let Some(target) = target else { return Role::Unresolved };
        let key = format!("file {target}");
        if let Some(&id) = self.index.globals.get(&key) {
            return Role::Symbol(id);
        }
        let shown = self.c.files.get(target).map(|f| f.name().clone()).unwrap_or_else(|_| path.clone());
        let id = self.index.add(Symbol {
            name: path.clone(),
            kind: Kind::File,
            def: Loc::new(target, 0..0),
            extent: Loc::new(target, 0..self.text(target).len()),
            scope: None,
            detail: shown,
            doc: None,
            file: Some(target),
        });
        self.index.globals.insert(key, id);
        Role::Symbol(id)
    }
}
