//! The syntax tree of one source file: a list of statements, each with its span.

use std::ops::Range;

pub type Span = Range<usize>;

/// A piece of syntax with its byte range in its file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Spanned<T> {
    pub node: T,
    pub span: Span,
}

/// One argument of a statement.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Arg {
    /// A register, macro parameter or named constant.
    Name(String),
    /// A decimal number, as written.
    Number(String),
    /// A quoted string (its contents).
    Str(String),
}

/// One line of T-code.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stmt {
    /// `head arg, arg, ...; lit, lit, ...`: a T-code, a macro call or a directive.
    Op {
        head: Spanned<String>,
        /// A name after the head with no comma: the macro name in `macro NAME a, b`.
        label: Option<Spanned<String>>,
        args: Vec<Spanned<Arg>>,
        /// The literal parameters after `;`, with the `;`'s position.
        lits: Option<(usize, Vec<Spanned<Arg>>)>,
        span: Span,
    },
    /// `keyword name = value, value, ...`: a named constant or parameter list.
    Def { keyword: Spanned<String>, name: Spanned<String>, values: Vec<Spanned<Arg>>, span: Span },
}

impl Stmt {
    pub fn span(&self) -> Span {
        match self {
            Stmt::Op { span, .. } | Stmt::Def { span, .. } => span.clone(),
        }
    }
}
