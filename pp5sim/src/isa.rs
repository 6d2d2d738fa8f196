//! The pixel processors' micro-instruction set, at the level of bit operations: what the
//! Image Generation Controller (IGC) expands its commands ([`crate::command`]) into.
//!
//! Every pixel processor runs each instruction in lock step. The machine state of one
//! processor is its 208 bits of pixel memory, a carry bit `C`, an enable bit `E`, and 4096
//! bits of backing store (128 blocks of 32 bits) that the ALU cannot address.
//!
//! An ALU instruction reads two operand bits `a` and `b` (each a pixel-memory bit, the enable
//! bit, a bit of the quadratic expression evaluator's value, or a broadcast constant), and
//! with the carry as a third input computes a result bit by the truth table `f` and a new
//! carry by the truth table `g`. The result goes to a pixel-memory bit (written only where
//! `E` is set), to `E` itself (every processor, so a disabled processor can be re-enabled), or
//! nowhere. The carry is updated in every processor.
//!
//! Truth tables are bytes indexed by `a << 2 | b << 1 | c`.

use std::fmt;

/// Bits of pixel memory in each processor.
pub const MEM_BITS: usize = 208;
/// 32-bit blocks of backing store in each processor.
pub const BS_BLOCKS: usize = 128;
/// Bits in one backing-store block.
pub const BS_BLOCK_BITS: usize = 32;
/// Bits of the expression evaluator's value a program may read (two's complement).
pub const QEE_BITS: u8 = 64;

/// An operand bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Src {
    /// A pixel-memory bit, `m0` … `m207`.
    Mem(u8),
    /// The enable bit.
    Enable,
    /// Bit `n` of the expression evaluator's value at this pixel, `q0` … `q63`.
    Qee(u8),
    /// A broadcast constant bit, `0` or `1`.
    Const(bool),
}

/// Where an ALU result goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dst {
    /// A pixel-memory bit, written where the enable bit is set.
    Mem(u8),
    /// The enable bit, written in every processor.
    Enable,
    /// Nowhere: only the carry changes.
    None,
}

/// The expression evaluator's coefficients: at pixel (x, y) in screen coordinates it
/// delivers `a·x + b·y + c + d·x² + e·x·y + f·y²`, exactly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Qee {
    pub a: i32,
    pub b: i32,
    pub c: i32,
    pub d: i32,
    pub e: i32,
    pub f: i32,
}

impl Qee {
    /// The evaluator's value at (x, y).
    pub fn eval(&self, x: i64, y: i64) -> i64 {
        self.a as i64 * x
            + self.b as i64 * y
            + self.c as i64
            + self.d as i64 * x * x
            + self.e as i64 * x * y
            + self.f as i64 * y * y
    }

    fn is_linear(&self) -> bool {
        self.d == 0 && self.e == 0 && self.f == 0
    }
}

/// One instruction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Instr {
    /// `dst := f(a, b, C)`, `C := g(a, b, C)`.
    Alu { dst: Dst, a: Src, b: Src, f: u8, g: u8 },
    /// Loads the expression evaluator's coefficients.
    Qee(Qee),
    /// Copies pixel-memory bits `mem .. mem + 32` into backing-store block `block`.
    Store { block: u8, mem: u8 },
    /// Copies backing-store block `block` into pixel-memory bits `mem .. mem + 32`.
    Load { mem: u8, block: u8 },
}

/// A line of a listing: an instruction (with an optional trailing comment), or a comment on
/// its own line. Comments let a backend say which T-code each group of instructions came
/// from; they change nothing.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Line {
    Instr(Instr, Option<String>),
    Comment(String),
}

/// A program for the pixel processors.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Listing {
    pub lines: Vec<Line>,
}

impl Listing {
    pub fn instrs(&self) -> impl Iterator<Item = &Instr> {
        self.lines.iter().filter_map(|l| match l {
            Line::Instr(i, _) => Some(i),
            Line::Comment(_) => None,
        })
    }

    pub fn push(&mut self, i: Instr) {
        self.lines.push(Line::Instr(i, None));
    }

    pub fn comment(&mut self, text: impl Into<String>) {
        self.lines.push(Line::Comment(text.into()));
    }

    pub fn extend(&mut self, other: Listing) {
        self.lines.extend(other.lines);
    }
}

/// Builds a truth table, in constant context, from a boolean expression of `a`, `b`, `c`.
macro_rules! truth_table {
    (|$a:pat_param, $b:pat_param, $c:pat_param| $e:expr) => {{
        let mut table = 0u8;
        let mut i = 0;
        while i < 8 {
            let ($a, $b, $c): (bool, bool, bool) = (i & 4 != 0, i & 2 != 0, i & 1 != 0);
            if $e {
                table |= 1 << i;
            }
            i += 1;
        }
        table
    }};
}

/// Builds a truth table from a boolean function of (a, b, c).
pub fn table(f: impl Fn(bool, bool, bool) -> bool) -> u8 {
    (0..8).fold(0, |t, i| if f(i & 4 != 0, i & 2 != 0, i & 1 != 0) { t | 1 << i } else { t })
}

/// Looks up a truth table.
pub fn apply(t: u8, a: bool, b: bool, c: bool) -> bool {
    t >> ((a as u8) << 2 | (b as u8) << 1 | c as u8) & 1 != 0
}

/// Tables: result and carry.
pub mod tables {
    pub const A: u8 = truth_table!(|a, _, _| a);
    pub const NOT_A: u8 = truth_table!(|a, _, _| !a);
    pub const AND: u8 = truth_table!(|a, b, _| a & b);
    pub const AND_NOT: u8 = truth_table!(|a, b, _| a & !b);
    pub const OR: u8 = truth_table!(|a, b, _| a | b);
    pub const XOR: u8 = truth_table!(|a, b, _| a ^ b);
    pub const C: u8 = truth_table!(|_, _, c| c);
    pub const SUM: u8 = truth_table!(|a, b, c| a ^ b ^ c);
    pub const MAJ: u8 = truth_table!(|a, b, c| (a & b) | (a & c) | (b & c));
    pub const DIFF: u8 = truth_table!(|a, b, c| a ^ !b ^ c);
    pub const MAJ_NOT_B: u8 = truth_table!(|a, b, c| (a & !b) | (a & c) | (!b & c));
    /// Carry of `!a + b + c`: the top step of a signed comparison.
    pub const MAJ_NOT_A: u8 = truth_table!(|a, b, c| (!a & b) | (!a & c) | (b & c));
    pub const ZERO: u8 = 0x00;
    pub const ONE: u8 = 0xff;
    /// `a & !c`: the enable after an unsigned `a < b` test leaves the borrow in the carry.
    pub const A_AND_NOT_C: u8 = truth_table!(|a, _, c| a & !c);
    pub const A_AND_C: u8 = truth_table!(|a, _, c| a & c);
    /// `c ? b : a`: conditional copy on the carry.
    pub const MUX_C: u8 = truth_table!(|a, b, c| if c { b } else { a });
}

/// A named instruction form: mnemonic, tables, and how many operands it shows.
struct Mnemonic {
    name: &'static str,
    f: u8,
    g: u8,
    /// 0: `name dst`; 1: `name dst, a`; 2: `name dst, a, b`.
    srcs: u8,
}

use tables as t;

/// The mnemonics, in printing priority. A form is printed by the first mnemonic whose tables
/// match and whose hidden operands are the constant 0.
const MNEMONICS: &[Mnemonic] = &[
    Mnemonic { name: "add", f: t::SUM, g: t::MAJ, srcs: 2 },
    Mnemonic { name: "sub", f: t::DIFF, g: t::MAJ_NOT_B, srcs: 2 },
    Mnemonic { name: "copy", f: t::A, g: t::C, srcs: 1 },
    Mnemonic { name: "not", f: t::NOT_A, g: t::C, srcs: 1 },
    Mnemonic { name: "and", f: t::AND, g: t::C, srcs: 2 },
    Mnemonic { name: "andn", f: t::AND_NOT, g: t::C, srcs: 2 },
    Mnemonic { name: "or", f: t::OR, g: t::C, srcs: 2 },
    Mnemonic { name: "xor", f: t::XOR, g: t::C, srcs: 2 },
    Mnemonic { name: "mux", f: t::MUX_C, g: t::C, srcs: 2 },
    Mnemonic { name: "andc", f: t::A_AND_C, g: t::C, srcs: 1 },
    Mnemonic { name: "andnc", f: t::A_AND_NOT_C, g: t::C, srcs: 1 },
    Mnemonic { name: "getc", f: t::C, g: t::C, srcs: 0 },
    Mnemonic { name: "clc", f: t::C, g: t::ZERO, srcs: 0 },
    Mnemonic { name: "sec", f: t::C, g: t::ONE, srcs: 0 },
    Mnemonic { name: "setc", f: t::C, g: t::A, srcs: 1 },
];

impl Instr {
    pub fn alu(dst: Dst, a: Src, b: Src, f: u8, g: u8) -> Instr {
        Instr::Alu { dst, a, b, f, g }
    }

    /// The processor cycles the instruction takes to issue (see [`Timing`]).
    pub fn issue_cycles(&self, timing: &Timing) -> u64 {
        match self {
            Instr::Alu { .. } => 1,
            Instr::Qee(q) => {
                if q.is_linear() {
                    timing.qee_linear
                } else {
                    timing.qee_quadratic
                }
            }
            Instr::Store { .. } | Instr::Load { .. } => 1,
        }
    }
}

/// The timing model. Values marked *inferred* are parameters: the 1992 paper and the
/// Pixel-Planes 5 overview give the clock and the shape of the machine, not these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timing {
    /// Processor clock, Hz (documented design target: 40 MHz).
    pub clock_hz: u64,
    /// Cycles to load a linear expression into the evaluator (inferred).
    pub qee_linear: u64,
    /// Cycles to load a quadratic expression (inferred).
    pub qee_quadratic: u64,
    /// Cycles one backing-store block transfer keeps the backing-store port busy (inferred:
    /// 32 bits moved over a slower off-chip path). It overlaps other instructions.
    pub bs_block: u64,
}

impl Default for Timing {
    fn default() -> Timing {
        Timing { clock_hz: 40_000_000, qee_linear: 4, qee_quadratic: 8, bs_block: 64 }
    }
}

impl fmt::Display for Src {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Src::Mem(i) => write!(f, "m{i}"),
            Src::Enable => f.write_str("E"),
            Src::Qee(n) => write!(f, "q{n}"),
            Src::Const(b) => write!(f, "{}", *b as u8),
        }
    }
}

impl fmt::Display for Dst {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dst::Mem(i) => write!(f, "m{i}"),
            Dst::Enable => f.write_str("E"),
            Dst::None => f.write_str("_"),
        }
    }
}

const ZERO: Src = Src::Const(false);

impl fmt::Display for Instr {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Instr::Alu { dst, a, b, f, g } => {
                let named = MNEMONICS.iter().find(|m| {
                    m.f == f && m.g == g && (m.srcs >= 1 || a == ZERO) && (m.srcs >= 2 || b == ZERO)
                });
                match named {
                    Some(m) => {
                        write!(out, "{:<6} {dst}", m.name)?;
                        if m.srcs >= 1 {
                            write!(out, ", {a}")?;
                        }
                        if m.srcs >= 2 {
                            write!(out, ", {b}")?;
                        }
                        Ok(())
                    }
                    None => write!(out, "alu.{f:02x}.{g:02x} {dst}, {a}, {b}"),
                }
            }
            Instr::Qee(q) => {
                write!(out, "{:<6} {}, {}, {}", "qee", q.a, q.b, q.c)?;
                if !q.is_linear() {
                    write!(out, ", {}, {}, {}", q.d, q.e, q.f)?;
                }
                Ok(())
            }
            Instr::Store { block, mem } => write!(out, "{:<6} b{block}, m{mem}", "store"),
            Instr::Load { mem, block } => write!(out, "{:<6} m{mem}, b{block}", "load"),
        }
    }
}

impl fmt::Display for Listing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for line in &self.lines {
            match line {
                Line::Instr(i, None) => writeln!(f, "    {i}")?,
                Line::Instr(i, Some(c)) => {
                    let text = i.to_string();
                    writeln!(f, "    {text:<26} ; {c}")?
                }
                Line::Comment(c) => writeln!(f, "; {c}")?,
            }
        }
        Ok(())
    }
}

/// A malformed listing, with its 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{line}:{col}: {message}")]
pub struct ParseError {
    pub line: usize,
    pub col: usize,
    pub message: String,
}

struct Cursor<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn err<T>(&self, at: usize, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError { line: self.line, col: at + 1, message: message.into() })
    }

    fn skip(&mut self) {
        while self.text[self.pos..].starts_with([' ', '\t']) {
            self.pos += 1;
        }
    }

    fn word(&mut self) -> (usize, &'a str) {
        self.skip();
        let start = self.pos;
        let rest = &self.text[start..];
        let n = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-'))
            .unwrap_or(rest.len());
        self.pos += n;
        (start, &rest[..n])
    }

    fn comma(&mut self) -> Result<(), ParseError> {
        self.skip();
        if self.text[self.pos..].starts_with(',') {
            self.pos += 1;
            Ok(())
        } else {
            self.err(self.pos, "expected `,`")
        }
    }

    fn at_end(&mut self) -> bool {
        self.skip();
        self.pos >= self.text.len()
    }

    fn index(&self, at: usize, w: &str, prefix: char, limit: usize, what: &str) -> Result<u8, ParseError> {
        match w.strip_prefix(prefix).and_then(|d| d.parse::<usize>().ok()).filter(|_| w.len() > 1) {
            Some(n) if n < limit && !w[1..].starts_with('+') => Ok(n as u8),
            Some(n) => self.err(at, format!("{what} {n} is out of range (0 to {})", limit - 1)),
            None => self.err(at, format!("expected {what} like `{prefix}0`, found `{w}`")),
        }
    }

    fn src(&mut self) -> Result<Src, ParseError> {
        let (at, w) = self.word();
        match w {
            "E" => Ok(Src::Enable),
            "0" => Ok(Src::Const(false)),
            "1" => Ok(Src::Const(true)),
            _ if w.starts_with('m') => Ok(Src::Mem(self.index(at, w, 'm', MEM_BITS, "memory bit")?)),
            _ if w.starts_with('q') => {
                Ok(Src::Qee(self.index(at, w, 'q', QEE_BITS as usize, "evaluator bit")?))
            }
            "" => self.err(at, "expected an operand (m0-m207, E, q0-q63, 0 or 1)"),
            _ => self.err(at, format!("`{w}` is not an operand (m0-m207, E, q0-q63, 0 or 1)")),
        }
    }

    fn dst(&mut self) -> Result<Dst, ParseError> {
        let (at, w) = self.word();
        match w {
            "E" => Ok(Dst::Enable),
            "_" => Ok(Dst::None),
            _ if w.starts_with('m') => Ok(Dst::Mem(self.index(at, w, 'm', MEM_BITS, "memory bit")?)),
            _ => self.err(at, format!("`{w}` is not a destination (m0-m207, E or _)")),
        }
    }

    fn int(&mut self) -> Result<i32, ParseError> {
        let (at, w) = self.word();
        w.parse::<i32>().or_else(|_| self.err(at, format!("`{w}` is not a 32-bit integer")))
    }

    fn hex(&self, at: usize, w: &str) -> Result<u8, ParseError> {
        if w.len() == 2 {
            if let Ok(v) = u8::from_str_radix(w, 16) {
                return Ok(v);
            }
        }
        self.err(at, format!("`{w}` is not a two-digit hex truth table"))
    }
}

/// Parses a listing. Every error names its line and column; no input panics.
pub fn parse(text: &str) -> Result<Listing, ParseError> {
    let mut listing = Listing::default();
    for (n, raw) in text.lines().enumerate() {
        let (code, comment) = match raw.find(';') {
            Some(i) => (&raw[..i], Some(raw[i + 1..].strip_prefix(' ').unwrap_or(&raw[i + 1..]).to_string())),
            None => (raw, None),
        };
        let mut c = Cursor { text: code, pos: 0, line: n + 1 };
        if c.at_end() {
            if let Some(comment) = comment {
                listing.lines.push(Line::Comment(comment));
            }
            continue;
        }
        let (at, op) = c.word();
        let instr = match op {
            "qee" => {
                let mut v = [0i32; 6];
                v[0] = c.int()?;
                c.comma()?;
                v[1] = c.int()?;
                c.comma()?;
                v[2] = c.int()?;
                if !c.at_end() {
                    for slot in &mut v[3..] {
                        c.comma()?;
                        *slot = c.int()?;
                    }
                }
                Instr::Qee(Qee { a: v[0], b: v[1], c: v[2], d: v[3], e: v[4], f: v[5] })
            }
            "store" => {
                let (bat, b) = c.word();
                let block = c.index(bat, b, 'b', BS_BLOCKS, "backing-store block")?;
                c.comma()?;
                let (mat, m) = c.word();
                let mem =
                    c.index(mat, m, 'm', MEM_BITS - BS_BLOCK_BITS + 1, "first memory bit of a block")?;
                Instr::Store { block, mem }
            }
            "load" => {
                let (mat, m) = c.word();
                let mem =
                    c.index(mat, m, 'm', MEM_BITS - BS_BLOCK_BITS + 1, "first memory bit of a block")?;
                c.comma()?;
                let (bat, b) = c.word();
                let block = c.index(bat, b, 'b', BS_BLOCKS, "backing-store block")?;
                Instr::Load { mem, block }
            }
            _ if op.starts_with("alu.") => {
                let parts: Vec<&str> = op.split('.').collect();
                if parts.len() != 3 {
                    return c.err(at, format!("`{op}` is not `alu.FF.GG`"));
                }
                let f = c.hex(at + 4, parts[1])?;
                let g = c.hex(at + 7, parts[2])?;
                let dst = c.dst()?;
                c.comma()?;
                let a = c.src()?;
                c.comma()?;
                let b = c.src()?;
                Instr::Alu { dst, a, b, f, g }
            }
            _ => match MNEMONICS.iter().find(|m| m.name == op) {
                None => return c.err(at, format!("unknown instruction `{op}`")),
                Some(m) => {
                    let dst = c.dst()?;
                    let mut a = ZERO;
                    let mut b = ZERO;
                    if m.srcs >= 1 {
                        c.comma()?;
                        a = c.src()?;
                    }
                    if m.srcs >= 2 {
                        c.comma()?;
                        b = c.src()?;
                    }
                    Instr::Alu { dst, a, b, f: m.f, g: m.g }
                }
            },
        };
        if !c.at_end() {
            return c.err(c.pos, "unexpected text after the instruction");
        }
        listing.lines.push(Line::Instr(instr, comment));
    }
    Ok(listing)
}
