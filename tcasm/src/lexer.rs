//! The T-code lexer (logos). Newlines are tokens: one T-code a line.

use logos::Logos;
use std::ops::Range;

#[derive(Logos, Clone, Copy, Debug, PartialEq, Eq)]
#[logos(skip r"[ \t\r\f]+")]
#[logos(skip(r"#[^\n]*", allow_greedy = true))]
pub enum Tok<'a> {
    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'a str),
    #[regex(r"[-+]?([0-9]+(\.[0-9]*)?|\.[0-9]+)")]
    Number(&'a str),
    #[regex(r#""[^"\n]*""#, |lex| { let s = lex.slice(); &s[1..s.len() - 1] })]
    Str(&'a str),
    #[regex(r#""[^"\n]*"#)]
    UnterminatedStr,
    #[token(",")]
    Comma,
    #[token(";")]
    Semi,
    #[token("=")]
    Eq,
    #[token("\n")]
    Newline,
}

/// A character that starts no token.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LexError {
    Unexpected(Range<usize>),
    UnterminatedString(Range<usize>),
}

impl LexError {
    pub fn span(&self) -> Range<usize> {
        match self {
            LexError::Unexpected(r) | LexError::UnterminatedString(r) => r.clone(),
        }
    }
}

/// The token stream lalrpop reads: `(start, token, end)`, always closed by a newline so
/// the last line needs none of its own.
pub fn tokens(src: &str) -> impl Iterator<Item = Result<(usize, Tok<'_>, usize), LexError>> + '_ {
    let mut lex = Tok::lexer(src).spanned();
    let mut finished = false;
    std::iter::from_fn(move || {
        if finished {
            return None;
        }
        match lex.next() {
            Some((Ok(Tok::UnterminatedStr), span)) => Some(Err(LexError::UnterminatedString(span))),
            Some((Ok(tok), span)) => Some(Ok((span.start, tok, span.end))),
            Some((Err(()), span)) => Some(Err(LexError::Unexpected(span))),
            None => {
                finished = true;
                Some(Ok((src.len(), Tok::Newline, src.len())))
            }
        }
    })
}
