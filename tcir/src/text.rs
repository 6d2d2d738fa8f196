//! The textual form of a program. `parse(&print(p)) == p` for every program, and
//! `print(&parse(t))` is `t` for every text that `print` wrote.
//!
//! ```text
//! program stripes
//!     input U: s15.16
//!     param duty: s15.16 = 0.25
//!     v0: s15.16 = input U
//!     v1: s15.16 = param duty
//!     v2: bool = cmp.lt v0, v1
//!     v3: s15.16 = select v2, v0, v1
//!     output D_Red = v3
//! end
//! ```
//!
//! A `;` starts a comment that runs to the end of its line.

use crate::ir::{BinaryOp, CmpOp, Inst, Op, Output, Program, ShiftOp, UnaryOp, Value};
use crate::types::{format_raw, parse_decimal, Fixed, Rounding, Type};
use std::fmt::{self, Write};

/// A malformed text, with the 1-based line and column where the problem starts.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{line}:{col}: {message}")]
pub struct ParseError {
    pub line: usize,
    pub col: usize,
    pub message: String,
}

impl UnaryOp {
    pub fn name(self) -> &'static str {
        match self {
            UnaryOp::Neg => "neg",
            UnaryOp::Abs => "abs",
            UnaryOp::Not => "not",
            UnaryOp::Sqrt => "sqrt",
        }
    }
    pub const ALL: [UnaryOp; 4] = [UnaryOp::Neg, UnaryOp::Abs, UnaryOp::Not, UnaryOp::Sqrt];
}

impl BinaryOp {
    pub fn name(self) -> &'static str {
        match self {
            BinaryOp::Add => "add",
            BinaryOp::Sub => "sub",
            BinaryOp::AddWrap => "add.wrap",
            BinaryOp::SubWrap => "sub.wrap",
            BinaryOp::Mul => "mul",
            BinaryOp::MulWrap => "mul.wrap",
            BinaryOp::Div => "div",
            BinaryOp::Min => "min",
            BinaryOp::Max => "max",
            BinaryOp::And => "and",
            BinaryOp::Or => "or",
            BinaryOp::Xor => "xor",
        }
    }
    pub const ALL: [BinaryOp; 12] = [
        BinaryOp::Add,
        BinaryOp::Sub,
        BinaryOp::AddWrap,
        BinaryOp::SubWrap,
        BinaryOp::Mul,
        BinaryOp::MulWrap,
        BinaryOp::Div,
        BinaryOp::Min,
        BinaryOp::Max,
        BinaryOp::And,
        BinaryOp::Or,
        BinaryOp::Xor,
    ];
}

impl ShiftOp {
    pub fn name(self) -> &'static str {
        match self {
            ShiftOp::Shl => "shl",
            ShiftOp::Shr => "shr",
        }
    }
}

impl CmpOp {
    pub fn name(self) -> &'static str {
        match self {
            CmpOp::Lt => "cmp.lt",
            CmpOp::Le => "cmp.le",
            CmpOp::Gt => "cmp.gt",
            CmpOp::Ge => "cmp.ge",
            CmpOp::Eq => "cmp.eq",
            CmpOp::Ne => "cmp.ne",
        }
    }
    pub const ALL: [CmpOp; 6] = [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge, CmpOp::Eq, CmpOp::Ne];
}

fn raw_text(raw: i64, ty: Type) -> String {
    match ty {
        Type::Bool => if raw != 0 { "true" } else { "false" }.to_string(),
        Type::Fixed(f) => format_raw(raw, f.frac_bits),
    }
}

impl fmt::Display for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "program {}", self.name)?;
        for i in self.inputs.values() {
            writeln!(f, "    input {}: {}", i.name, i.ty)?;
        }
        for p in self.params.values() {
            writeln!(f, "    param {}: {} = {}", p.name, p.ty, format_raw(p.default, p.ty.frac_bits))?;
        }
        for (i, inst) in self.insts.iter() {
            write!(f, "    {i}: {} = ", inst.ty)?;
            match inst.op {
                Op::Input(id) => write!(f, "input {}", self.inputs[id].name)?,
                Op::Param(id) => write!(f, "param {}", self.params[id].name)?,
                Op::Const(raw) => write!(f, "const {}", raw_text(raw, inst.ty))?,
                Op::Unary(op, a) => write!(f, "{} {a}", op.name())?,
                Op::Binary(op, a, b) => write!(f, "{} {a}, {b}", op.name())?,
                Op::Shift(op, a, n) => write!(f, "{} {a}, {n}", op.name())?,
                Op::Cmp(op, a, b) => write!(f, "{} {a}, {b}", op.name())?,
                Op::Select(c, a, b) => write!(f, "select {c}, {a}, {b}")?,
                Op::Convert(a) => write!(f, "convert {a}")?,
            }
            f.write_char('\n')?;
        }
        for o in &self.outputs {
            writeln!(f, "    output {} = {}", o.name, o.value)?;
        }
        writeln!(f, "end")
    }
}

/// Prints a program in its text form.
pub fn print(program: &Program) -> String {
    program.to_string()
}

/// A cursor over one line's words.
struct Line<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

fn is_name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-' || c == '+'
}

impl<'a> Line<'a> {
    fn err<T>(&self, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError { line: self.line, col: self.pos + 1, message: message.into() })
    }

    fn skip_space(&mut self) {
        while self.text[self.pos..].starts_with([' ', '\t']) {
            self.pos += 1;
        }
    }

    fn at_end(&mut self) -> bool {
        self.skip_space();
        self.pos >= self.text.len()
    }

    /// The next word: a run of name characters.
    fn word(&mut self, what: &str) -> Result<&'a str, ParseError> {
        self.skip_space();
        let rest = &self.text[self.pos..];
        let n = rest.find(|c: char| !is_name_char(c)).unwrap_or(rest.len());
        if n == 0 {
            return self.err(format!("expected {what}"));
        }
        Ok(&rest[..n])
    }

    fn take_word(&mut self, what: &str) -> Result<&'a str, ParseError> {
        let w = self.word(what)?;
        self.pos += w.len();
        Ok(w)
    }

    fn name(&mut self, what: &str) -> Result<&'a str, ParseError> {
        let w = self.word(what)?;
        let first = w.chars().next().unwrap_or('0');
        if !(first.is_ascii_alphabetic() || first == '_') || w.contains(['-', '+']) {
            return self.err(format!("`{w}` is not a name"));
        }
        self.pos += w.len();
        Ok(w)
    }

    fn punct(&mut self, p: char) -> Result<(), ParseError> {
        self.skip_space();
        if self.text[self.pos..].starts_with(p) {
            self.pos += 1;
            Ok(())
        } else {
            self.err(format!("expected `{p}`"))
        }
    }

    fn end(&mut self) -> Result<(), ParseError> {
        if self.at_end() {
            Ok(())
        } else {
            self.err("unexpected text at the end of the line")
        }
    }

    fn ty(&mut self) -> Result<Type, ParseError> {
        let start = self.pos;
        let w = self.take_word("a type")?;
        match Type::parse(w) {
            Some(Ok(t)) => Ok(t),
            Some(Err(e)) => {
                self.pos = start;
                self.skip_space();
                self.err(e.to_string())
            }
            None => {
                self.pos = start;
                self.skip_space();
                self.err(format!("`{w}` is not a type (bool, s15.16, u0.8, ...)"))
            }
        }
    }

    fn fixed(&mut self) -> Result<Fixed, ParseError> {
        let start = self.pos;
        match self.ty()? {
            Type::Fixed(f) => Ok(f),
            Type::Bool => {
                self.pos = start;
                self.skip_space();
                self.err("expected a fixed-point type")
            }
        }
    }

    fn raw(&mut self, ty: Type) -> Result<i64, ParseError> {
        self.skip_space();
        let start = self.pos;
        let w = self.take_word("a number")?;
        let r = match ty {
            Type::Bool => match w {
                "true" => Ok(1),
                "false" => Ok(0),
                _ => Err("a bool constant is `true` or `false`".to_string()),
            },
            Type::Fixed(f) => parse_decimal(w, f, Rounding::Exact).map_err(|e| e.to_string()),
        };
        r.or_else(|m| {
            self.pos = start;
            self.err(m)
        })
    }

    fn value(&mut self, defined: usize) -> Result<Value, ParseError> {
        self.skip_space();
        let start = self.pos;
        let w = self.take_word("a value")?;
        let n = w.strip_prefix('v').and_then(|d| d.parse::<u32>().ok()).filter(|_| !w[1..].starts_with('+'));
        match n {
            Some(n) if (n as usize) < defined => Ok(Value::from_u32(n)),
            Some(_) => {
                self.pos = start;
                self.err(format!("{w} is not defined before this line"))
            }
            None => {
                self.pos = start;
                self.err(format!("expected a value like v3, found `{w}`"))
            }
        }
    }

    fn comma(&mut self) -> Result<(), ParseError> {
        self.punct(',')
    }
}

/// Parses a program's text form. Types are not checked: run [`crate::verify`] on the
/// result.
pub fn parse(text: &str) -> Result<Program, ParseError> {
    let mut program = Program::default();
    let mut started = false;
    let mut ended = false;
    let mut last_line = 0;
    for (i, raw_line) in text.lines().enumerate() {
        last_line = i + 1;
        let code = raw_line.split(';').next().unwrap_or("");
        let mut l = Line { text: code, pos: 0, line: i + 1 };
        if l.at_end() {
            continue;
        }
        if ended {
            return l.err("text after `end`");
        }
        let head_pos = l.pos;
        let head = l.take_word("a keyword or value")?;
        if !started {
            if head != "program" {
                l.pos = head_pos;
                return l.err("a program starts with `program NAME`");
            }
            program.name = l.name("the program's name")?.to_string();
            l.end()?;
            started = true;
            continue;
        }
        match head {
            "input" => {
                let name = l.name("an input name")?.to_string();
                l.punct(':')?;
                let ty = l.ty()?;
                l.end()?;
                program.inputs.push(crate::ir::Input { name, ty });
            }
            "param" => {
                let name = l.name("a param name")?.to_string();
                l.punct(':')?;
                let ty = l.fixed()?;
                l.punct('=')?;
                let default = l.raw(Type::Fixed(ty))?;
                l.end()?;
                program.params.push(crate::ir::Param { name, ty, default });
            }
            "output" => {
                let name = l.name("an output name")?.to_string();
                l.punct('=')?;
                let value = l.value(program.insts.len())?;
                l.end()?;
                program.outputs.push(Output { name, value });
            }
            "end" => {
                l.end()?;
                ended = true;
            }
            _ => {
                let expected = program.insts.len();
                if head != format!("v{expected}") {
                    l.pos = head_pos;
                    return l.err(format!(
                        "expected `v{expected}` (values are numbered in order), found `{head}`"
                    ));
                }
                l.punct(':')?;
                let ty = l.ty()?;
                l.punct('=')?;
                let op = parse_op(&mut l, &program, ty)?;
                l.end()?;
                program.insts.push(Inst { op, ty });
            }
        }
    }
    if !started {
        return Err(ParseError { line: 1, col: 1, message: "empty text: expected `program NAME`".into() });
    }
    if !ended {
        return Err(ParseError { line: last_line + 1, col: 1, message: "missing `end`".into() });
    }
    Ok(program)
}

fn parse_op(l: &mut Line<'_>, program: &Program, ty: Type) -> Result<Op, ParseError> {
    let defined = program.insts.len();
    l.skip_space();
    let start = l.pos;
    let op = l.take_word("an operation")?;
    if let Some(u) = UnaryOp::ALL.iter().find(|u| u.name() == op) {
        return Ok(Op::Unary(*u, l.value(defined)?));
    }
    if let Some(b) = BinaryOp::ALL.iter().find(|b| b.name() == op) {
        let a = l.value(defined)?;
        l.comma()?;
        return Ok(Op::Binary(*b, a, l.value(defined)?));
    }
    if let Some(c) = CmpOp::ALL.iter().find(|c| c.name() == op) {
        let a = l.value(defined)?;
        l.comma()?;
        return Ok(Op::Cmp(*c, a, l.value(defined)?));
    }
    Ok(match op {
        "input" => {
            let p = l.pos;
            let name = l.name("an input name")?;
            match program.input_id(name) {
                Some(id) => Op::Input(id),
                None => {
                    l.pos = p;
                    l.skip_space();
                    return l.err(format!("input `{name}` is not declared"));
                }
            }
        }
        "param" => {
            let p = l.pos;
            let name = l.name("a param name")?;
            match program.param_id(name) {
                Some(id) => Op::Param(id),
                None => {
                    l.pos = p;
                    l.skip_space();
                    return l.err(format!("param `{name}` is not declared"));
                }
            }
        }
        "const" => Op::Const(l.raw(ty)?),
        "shl" | "shr" => {
            let a = l.value(defined)?;
            l.comma()?;
            l.skip_space();
            let p = l.pos;
            let n = l.take_word("a shift amount")?;
            let n = n.parse::<u8>().or_else(|_| {
                l.pos = p;
                l.err(format!("`{n}` is not a shift amount"))
            })?;
            Op::Shift(if op == "shl" { ShiftOp::Shl } else { ShiftOp::Shr }, a, n)
        }
        "select" => {
            let c = l.value(defined)?;
            l.comma()?;
            let a = l.value(defined)?;
            l.comma()?;
            Op::Select(c, a, l.value(defined)?)
        }
        "convert" => Op::Convert(l.value(defined)?),
        _ => {
            l.pos = start;
            return l.err(format!("unknown operation `{op}`"));
        }
    })
}
