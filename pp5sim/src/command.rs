//! IGC commands: operations on fields of pixel memory, as a Graphics Processor sends them to
//! the Image Generation Controller, which expands each into micro-instructions
//! ([`crate::isa`]) for the pixel processors.
//!
//! A field is `width` bits of pixel memory from bit `offset`, least significant first, read
//! as a two's complement number when signed and as a natural number otherwise. An operand is
//! a field or a literal (an integer broadcast bit by bit). Every command computes its result
//! exactly on the operands' values and writes it modulo `2^width` into its destination field:
//! a narrower operand extends by its sign, a wider one contributes all its bits. Saturation,
//! rounding and formats are the compiler's business, made of these commands.
//!
//! Conventions that every expansion keeps: every processor is enabled at each command's
//! start and end (a command may narrow the enable bit inside, as `mul` does, and restores it);
//! the carry is undefined between commands; a destination is disjoint from the operands or,
//! for the bitwise commands (`copy`, `add`, `sub`, `and`, `or`, `xor`, `not`, `mux`, `min`,
//! `max`), exactly the same field as one of them. Scratch fields (`work`) are the caller's,
//! disjoint from everything else, and hold nothing afterwards.

use crate::isa::{tables as t, Dst, Instr, Listing, Qee, Src, BS_BLOCKS, BS_BLOCK_BITS, MEM_BITS};
use std::fmt;

/// A field of pixel memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Loc {
    pub offset: u8,
    pub width: u8,
    pub signed: bool,
}

impl Loc {
    pub fn new(offset: u8, width: u8, signed: bool) -> Loc {
        Loc { offset, width, signed }
    }

    /// Bit `i` of the value, extended past the top.
    fn bit(self, i: usize) -> Src {
        let w = self.width as usize;
        if i < w {
            Src::Mem(self.offset + i as u8)
        } else if self.signed && w > 0 {
            Src::Mem(self.offset + w as u8 - 1)
        } else {
            Src::Const(false)
        }
    }

    fn dst(self, i: usize) -> Dst {
        Dst::Mem(self.offset + i as u8)
    }

    fn w(self) -> usize {
        self.width as usize
    }

    /// The memory bits it covers.
    pub fn bits(self) -> std::ops::Range<usize> {
        self.offset as usize..self.offset as usize + self.width as usize
    }
}

/// A command's operand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Operand<L = Loc> {
    Field(L),
    /// A literal, broadcast by the controller.
    Lit(i64),
}

impl Operand<Loc> {
    fn bit(self, i: usize) -> Src {
        match self {
            Operand::Field(l) => l.bit(i),
            Operand::Lit(k) => Src::Const(k >> i.min(63) & 1 != 0),
        }
    }

    /// Bits that hold the value exactly (with its sign bit, when it can be negative).
    fn span(self) -> usize {
        match self {
            Operand::Field(l) => l.w() + !l.signed as usize,
            Operand::Lit(k) => 65 - if k < 0 { (!k).leading_zeros() } else { k.leading_zeros() } as usize,
        }
    }
}

pub use crate::routines::Cond;

/// A bitwise or arithmetic command of two operands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    /// The exact product (the second operand a field, or a literal: one add or subtract per
    /// nonzero digit of its canonical signed-digit form).
    Mul,
    And,
    Or,
    Xor,
    Min,
    Max,
}

impl BinOp {
    pub const ALL: [BinOp; 8] =
        [BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::And, BinOp::Or, BinOp::Xor, BinOp::Min, BinOp::Max];

    pub fn name(self) -> &'static str {
        match self {
            BinOp::Add => "add",
            BinOp::Sub => "sub",
            BinOp::Mul => "mul",
            BinOp::And => "and",
            BinOp::Or => "or",
            BinOp::Xor => "xor",
            BinOp::Min => "min",
            BinOp::Max => "max",
        }
    }

    /// The exact result on two values.
    pub fn eval(self, a: i128, b: i128) -> i128 {
        match self {
            BinOp::Add => a + b,
            BinOp::Sub => a - b,
            BinOp::Mul => a * b,
            BinOp::And => a & b,
            BinOp::Or => a | b,
            BinOp::Xor => a ^ b,
            BinOp::Min => a.min(b),
            BinOp::Max => a.max(b),
        }
    }
}

/// One IGC command over fields of type `L` (a [`Loc`] once memory is allocated).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Command<L = Loc> {
    /// `d := a`.
    Copy { d: L, a: Operand<L> },
    /// `d := !a` (every bit, the sign extension included).
    Not { d: L, a: L },
    /// `d := a op b`.
    Bin { op: BinOp, d: L, a: Operand<L>, b: Operand<L> },
    /// `d := (a cond b)`, one or zero.
    Cmp { cond: Cond, d: L, a: Operand<L>, b: Operand<L> },
    /// `d := c ? a : b`, `c` one bit.
    Mux { d: L, c: Operand<L>, a: Operand<L>, b: Operand<L> },
    /// `q := min(floor(N / d), 2^width(q) − 1)`, a zero divisor giving all ones, for the
    /// dividend `N = (n · 2^shift) xor −flip`: `n` shifted left, and every bit flipped where
    /// the one-bit `flip` is set. `N` and `d` must be natural numbers (`n` may be a signed
    /// field whose flip makes it one). Restoring division over `work`
    /// ([`Command::div_work_bits`] bits).
    Div { q: L, n: L, shift: u8, flip: Operand<L>, d: L, work: L },
    /// `r := min(floor(sqrt(a · 2^shift)), 2^width(r) − 1)`, `a` a natural number; restoring,
    /// two bits a step, over `work` ([`Command::sqrt_work_bits`] bits).
    Sqrt { r: L, a: L, shift: u8, work: L },
    /// Loads the expression evaluator and copies its value, `A·x + B·y + C` at each pixel,
    /// into `d`.
    Eval { d: L, q: Qee },
    /// Copies 32 bits of pixel memory from `mem` into backing-store block `block`.
    Store { block: u8, mem: u8 },
    /// Copies backing-store block `block` into 32 bits of pixel memory from `mem`.
    Load { mem: u8, block: u8 },
}

impl<L: Copy> Command<L> {
    /// The fields it reads.
    pub fn uses(&self) -> Vec<L> {
        let field = |o: &Operand<L>| match *o {
            Operand::Field(l) => Some(l),
            Operand::Lit(_) => None,
        };
        match self {
            Command::Copy { a, .. } => field(a).into_iter().collect(),
            Command::Not { a, .. } => vec![*a],
            Command::Bin { a, b, .. } | Command::Cmp { a, b, .. } => {
                [a, b].into_iter().filter_map(field).collect()
            }
            Command::Mux { c, a, b, .. } => [c, a, b].into_iter().filter_map(field).collect(),
            Command::Div { n, flip, d, .. } => {
                [Some(*n), field(flip), Some(*d)].into_iter().flatten().collect()
            }
            Command::Sqrt { a, .. } => vec![*a],
            Command::Eval { .. } | Command::Store { .. } | Command::Load { .. } => vec![],
        }
    }

    /// The fields it writes: the destination, then any scratch.
    pub fn defs(&self) -> Vec<L> {
        match *self {
            Command::Copy { d, .. }
            | Command::Not { d, .. }
            | Command::Bin { d, .. }
            | Command::Cmp { d, .. }
            | Command::Mux { d, .. }
            | Command::Eval { d, .. } => vec![d],
            Command::Div { q, work, .. } => vec![q, work],
            Command::Sqrt { r, work, .. } => vec![r, work],
            Command::Store { .. } | Command::Load { .. } => vec![],
        }
    }

    /// The same command over other fields.
    pub fn map<M: Copy>(&self, mut f: impl FnMut(L) -> M) -> Command<M> {
        let mut op = |o: Operand<L>| match o {
            Operand::Field(l) => Operand::Field(f(l)),
            Operand::Lit(k) => Operand::Lit(k),
        };
        match *self {
            Command::Copy { d, a } => {
                let a = op(a);
                Command::Copy { d: f(d), a }
            }
            Command::Not { d, a } => Command::Not { d: f(d), a: f(a) },
            Command::Bin { op: o, d, a, b } => {
                let (a, b) = (op(a), op(b));
                Command::Bin { op: o, d: f(d), a, b }
            }
            Command::Cmp { cond, d, a, b } => {
                let (a, b) = (op(a), op(b));
                Command::Cmp { cond, d: f(d), a, b }
            }
            Command::Mux { d, c, a, b } => {
                let (c, a, b) = (op(c), op(a), op(b));
                Command::Mux { d: f(d), c, a, b }
            }
            Command::Div { q, n, shift, flip, d, work } => {
                let flip = op(flip);
                Command::Div { q: f(q), n: f(n), shift, flip, d: f(d), work: f(work) }
            }
            Command::Sqrt { r, a, shift, work } => Command::Sqrt { r: f(r), a: f(a), shift, work: f(work) },
            Command::Eval { d, q } => Command::Eval { d: f(d), q },
            Command::Store { block, mem } => Command::Store { block, mem },
            Command::Load { mem, block } => Command::Load { mem, block },
        }
    }

    /// The literal operands, in order, for patching.
    pub fn lits_mut(&mut self) -> Vec<&mut i64> {
        fn lit<L>(o: &mut Operand<L>) -> Option<&mut i64> {
            match o {
                Operand::Lit(k) => Some(k),
                Operand::Field(_) => None,
            }
        }
        match self {
            Command::Copy { a, .. } => lit(a).into_iter().collect(),
            Command::Bin { a, b, .. } | Command::Cmp { a, b, .. } => {
                [a, b].into_iter().filter_map(lit).collect()
            }
            Command::Mux { c, a, b, .. } => [c, a, b].into_iter().filter_map(lit).collect(),
            Command::Div { flip, .. } => lit(flip).into_iter().collect(),
            _ => vec![],
        }
    }
}

impl Command<Loc> {
    /// Scratch bits a division needs: quotient width `w`, divisor width `j`.
    pub fn div_work_bits(w: usize, j: usize) -> usize {
        w + j + 2
    }

    /// Scratch bits a square root needs for a root of `w` bits.
    pub fn sqrt_work_bits(w: usize) -> usize {
        2 * w + 3
    }

    /// Appends the command's micro-instructions to `out`.
    pub fn expand(&self, out: &mut Listing) {
        let mut e = Expander { out };
        match *self {
            Command::Copy { d, a } => {
                for i in 0..d.w() {
                    e.alu(d.dst(i), a.bit(i), ZERO, t::A, t::C);
                }
            }
            Command::Not { d, a } => {
                for i in 0..d.w() {
                    e.alu(d.dst(i), a.bit(i), ZERO, t::NOT_A, t::C);
                }
            }
            Command::Bin { op, d, a, b } => e.bin(op, d, a, b),
            Command::Cmp { cond, d, a, b } => {
                match cond {
                    Cond::Lt | Cond::Ge => e.ge(a, b),
                    Cond::Gt | Cond::Le => e.ge(b, a),
                    Cond::Eq | Cond::Ne => e.eq(a, b),
                }
                // The carry holds a >= b (lt, ge), b >= a (gt, le) or a == b (eq, ne).
                let f = if matches!(cond, Cond::Ge | Cond::Le | Cond::Eq) { t::C } else { NOT_C };
                e.alu(d.dst(0), ZERO, ZERO, f, t::C);
                for i in 1..d.w() {
                    e.alu(d.dst(i), ZERO, ZERO, t::A, t::C);
                }
            }
            Command::Mux { d, c, a, b } => {
                e.alu(Dst::None, c.bit(0), ZERO, t::C, t::A);
                for i in 0..d.w() {
                    e.alu(d.dst(i), b.bit(i), a.bit(i), t::MUX_C, t::C);
                }
            }
            Command::Div { q, n, shift, flip, d, work } => e.div(q, n, shift as usize, flip.bit(0), d, work),
            Command::Sqrt { r, a, shift, work } => e.sqrt(r, a, shift as usize, work),
            Command::Eval { d, q } => {
                e.out.push(Instr::Qee(q));
                for i in 0..d.w() {
                    e.alu(d.dst(i), Src::Qee(i.min(63) as u8), ZERO, t::A, t::C);
                }
            }
            Command::Store { block, mem } => e.out.push(Instr::Store { block, mem }),
            Command::Load { mem, block } => e.out.push(Instr::Load { mem, block }),
        }
    }

    /// Checks that every field lies in pixel memory, blocks in the backing store, and the
    /// shapes are ones the expansion handles.
    pub fn check(&self) -> Result<(), String> {
        for l in self.uses().into_iter().chain(self.defs()) {
            if l.width == 0 || l.offset as usize + l.width as usize > MEM_BITS {
                return Err(format!("field m{}:{} is outside the {MEM_BITS} bits", l.offset, l.width));
            }
        }
        match *self {
            Command::Store { block, mem } | Command::Load { mem, block }
                if block as usize >= BS_BLOCKS || mem as usize + BS_BLOCK_BITS > MEM_BITS =>
            {
                return Err(format!("transfer b{block}, m{mem} is outside memory"));
            }
            Command::Div { q, d, work, .. } if (work.w()) < Self::div_work_bits(q.w(), d.w()) => {
                return Err(format!("div needs {} work bits", Self::div_work_bits(q.w(), d.w())));
            }
            Command::Sqrt { r, work, .. } if work.w() < Self::sqrt_work_bits(r.w()) => {
                return Err(format!("sqrt needs {} work bits", Self::sqrt_work_bits(r.w())));
            }
            _ => {}
        }
        Ok(())
    }
}

const ZERO: Src = Src::Const(false);
const ONE: Src = Src::Const(true);
const NOT_C: u8 = !t::C;
const OR_A_C: u8 = t::A | t::C;

struct Expander<'a> {
    out: &'a mut Listing,
}

impl Expander<'_> {
    fn alu(&mut self, dst: Dst, a: Src, b: Src, f: u8, g: u8) {
        self.out.push(Instr::Alu { dst, a, b, f, g });
    }

    fn set_carry(&mut self, v: bool) {
        self.alu(Dst::None, ZERO, ZERO, t::C, if v { t::ONE } else { t::ZERO });
    }

    fn bin(&mut self, op: BinOp, d: Loc, a: Operand, b: Operand) {
        let n = d.w();
        let table = |f, g| (f, g);
        let (f, g) = match op {
            BinOp::Add => table(t::SUM, t::MAJ),
            BinOp::Sub => table(t::DIFF, t::MAJ_NOT_B),
            BinOp::And => table(t::AND, t::C),
            BinOp::Or => table(t::OR, t::C),
            BinOp::Xor => table(t::XOR, t::C),
            BinOp::Min | BinOp::Max => {
                // The carry says a >= b; then take b for min, a for max.
                self.ge(a, b);
                for i in 0..n {
                    let (lo, hi) = if op == BinOp::Min { (a, b) } else { (b, a) };
                    self.alu(d.dst(i), lo.bit(i), hi.bit(i), t::MUX_C, t::C);
                }
                return;
            }
            BinOp::Mul => return self.mul(d, a, b),
        };
        match op {
            BinOp::Add => self.set_carry(false),
            BinOp::Sub => self.set_carry(true),
            _ => {}
        }
        for i in 0..n {
            self.alu(d.dst(i), a.bit(i), b.bit(i), f, g);
        }
    }

    /// Leaves `a >= b` in the carry.
    fn ge(&mut self, a: Operand, b: Operand) {
        let n = a.span().max(b.span()).max(1);
        self.set_carry(true);
        for i in 0..n {
            // Over n bits both values are exact; the top step flips both signs.
            let g = if i == n - 1 { t::MAJ_NOT_A } else { t::MAJ_NOT_B };
            self.alu(Dst::None, a.bit(i), b.bit(i), t::C, g);
        }
    }

    /// Leaves `a == b` in the carry.
    fn eq(&mut self, a: Operand, b: Operand) {
        let n = a.span().max(b.span()).max(1);
        self.set_carry(true);
        let same = crate::isa::table(|x, y, c| c & (x == y));
        for i in 0..n {
            self.alu(Dst::None, a.bit(i), b.bit(i), t::C, same);
        }
    }

    /// `d[from..] ±= a << from` where the enable allows.
    fn accumulate(&mut self, d: Loc, a: Operand, from: usize, subtract: bool) {
        self.set_carry(subtract);
        let (f, g) = if subtract { (t::DIFF, t::MAJ_NOT_B) } else { (t::SUM, t::MAJ) };
        for i in from..d.w() {
            self.alu(d.dst(i), Src::Mem(d.offset + i as u8), a.bit(i - from), f, g);
        }
    }

    fn mul(&mut self, d: Loc, a: Operand, b: Operand) {
        // A literal belongs second: then it is the digits.
        let (a, b) = match (a, b) {
            (Operand::Lit(_), Operand::Field(_)) => (b, a),
            _ => (a, b),
        };
        for i in 0..d.w() {
            self.alu(d.dst(i), ZERO, ZERO, t::A, t::C);
        }
        match b {
            Operand::Field(bl) if Operand::Field(bl) == a => self.square(d, bl),
            Operand::Lit(k) => {
                for (j, digit) in crate::routines::csd(k, d.w()) {
                    self.accumulate(d, a, j, digit < 0);
                }
            }
            Operand::Field(bl) => match a {
                Operand::Field(al) => self.mul_fields(d, al, bl),
                Operand::Lit(_) => {
                    // b = Σ b_j 2^j, less b_top 2^(w−1) when signed: one add under each bit.
                    for j in 0..bl.w().min(d.w()) {
                        self.alu(Dst::Enable, Src::Mem(bl.offset + j as u8), ZERO, t::A, t::C);
                        self.accumulate(d, a, j, bl.signed && j == bl.w() - 1);
                    }
                    self.alu(Dst::Enable, ONE, ZERO, t::A, t::C);
                }
            },
        }
    }

    /// `d := a × b` (d cleared) for two fields. With A_u the bits of `a` read unsigned,
    /// a = A_u − a_top·2^wa when signed, and b = Σ b_j 2^j, less b_top 2^(wb−1) when
    /// signed, so a·b = Σ_j ±b_j·A_u·2^j − a_top·b·2^wa. While only rows that add have
    /// been made, the sum before row j is below 2^(j+wa): row j adds A_u's wa bits and
    /// writes its carry into the bit above them, no carry running up the rest of the width
    /// (the routine library's shift and add). Only b's signed top row and the correction
    /// for a's sign run over the whole width.
    fn mul_fields(&mut self, d: Loc, al: Loc, bl: Loc) {
        let (w, wa) = (d.w(), al.w());
        let unsigned = Loc { signed: false, ..al };
        for j in 0..bl.w().min(w) {
            self.alu(Dst::Enable, Src::Mem(bl.offset + j as u8), ZERO, t::A, t::C);
            if bl.signed && j == bl.w() - 1 {
                self.accumulate(d, Operand::Field(unsigned), j, true);
                continue;
            }
            self.set_carry(false);
            for i in j..(j + wa).min(w) {
                self.alu(d.dst(i), Src::Mem(d.offset + i as u8), unsigned.bit(i - j), t::SUM, t::MAJ);
            }
            if j + wa < w {
                self.alu(d.dst(j + wa), ZERO, ZERO, t::C, t::C);
            }
        }
        if al.signed && wa > 0 && wa < w {
            self.alu(Dst::Enable, Src::Mem(al.offset + wa as u8 - 1), ZERO, t::A, t::C);
            self.accumulate(d, Operand::Field(bl), wa, true);
        }
        self.alu(Dst::Enable, ONE, ZERO, t::A, t::C);
    }

    /// Restoring division. The subtraction happens in place under the enable bit (where
    /// the partial remainder reaches the divisor), so no trial field is needed.
    /// `d := x²` (d cleared): with s_i the weight signs of x's bits (−1 for a signed top),
    /// x² = Σ x_i 4^i + Σ_{i<j} 2 s_i s_j x_i x_j 2^(i+j). Row j, under the enable x_j, adds
    /// 4^j + (the field of the bits above j, read with x's sign) · 2^(2j+2): about half the
    /// partial products of a general multiply.
    fn square(&mut self, d: Loc, x: Loc) {
        let n = x.w();
        for j in 0..n.min(d.w().div_ceil(2)) {
            let from = 2 * j;
            if from >= d.w() {
                break;
            }
            self.alu(Dst::Enable, Src::Mem(x.offset + j as u8), ZERO, t::A, t::C);
            self.set_carry(false);
            let above = (j + 1 < n).then(|| Loc::new(x.offset + j as u8 + 1, (n - j - 1) as u8, x.signed));
            // Bit k of the row above `from`: 1, 0, then the bits above j, extended.
            for i in from..d.w() {
                let k = i - from;
                let bit = match (k, above) {
                    (0, _) => ONE,
                    (1, _) | (_, None) => ZERO,
                    (_, Some(v)) => v.bit(k - 2),
                };
                self.alu(d.dst(i), Src::Mem(d.offset + i as u8), bit, t::SUM, t::MAJ);
            }
        }
        self.alu(Dst::Enable, ONE, ZERO, t::A, t::C);
    }

    fn div(&mut self, q: Loc, n: Loc, shift: usize, flip: Src, d: Loc, work: Loc) {
        let (w, j) = (q.w(), d.w());
        let m = n.w() + shift;
        // The dividend's bit i, and whether it needs the flip applied.
        let nb = |i: usize| match i.checked_sub(shift) {
            None => (ZERO, true),
            Some(k) if i < m => (n.bit(k), true),
            Some(_) => (ZERO, false),
        };
        let wb = |i: usize| Dst::Mem(work.offset + i as u8);
        let ws = |i: usize| Src::Mem(work.offset + i as u8);
        let db = |i: usize| if i < j { Src::Mem(d.offset + i as u8) } else { ZERO };
        // Layout: [0, w + j + 1) the dividend's low bits under the sliding window, then the
        // overflow flag.
        let flag = w + j + 1;
        // Overflow where N >> w reaches the divisor: a bit at or above w + j, or the j bits
        // above w at least d.
        self.set_carry(false);
        let or_xor = crate::isa::table(|x, y, c| c | (x ^ y));
        for i in w + j..m {
            let (x, flipped) = nb(i);
            self.alu(Dst::None, x, if flipped { flip } else { ZERO }, t::C, or_xor);
        }
        self.alu(wb(flag), ZERO, ZERO, t::C, t::C);
        for i in 0..w + j {
            let (x, flipped) = nb(i);
            self.alu(wb(i), x, if flipped { flip } else { ZERO }, t::XOR, t::C);
        }
        self.alu(wb(w + j), ZERO, ZERO, t::A, t::C);
        self.set_carry(true);
        for k in 0..j {
            self.alu(Dst::None, ws(w + k), db(k), t::C, t::MAJ_NOT_B);
        }
        self.alu(wb(flag), ws(flag), ZERO, OR_A_C, t::C);
        for i in (0..w).rev() {
            // The partial remainder is work[i .. i + j + 1]: where it reaches the divisor,
            // the quotient bit is one and the divisor is subtracted.
            self.set_carry(true);
            for k in 0..=j {
                self.alu(Dst::None, ws(i + k), db(k), t::C, t::MAJ_NOT_B);
            }
            self.alu(q.dst(i), ZERO, ZERO, t::C, t::C);
            self.alu(Dst::Enable, ZERO, ZERO, t::C, t::C);
            self.set_carry(true);
            for k in 0..=j {
                self.alu(wb(i + k), ws(i + k), db(k), t::DIFF, t::MAJ_NOT_B);
            }
            self.alu(Dst::Enable, ONE, ZERO, t::A, t::C);
        }
        for i in 0..w {
            self.alu(q.dst(i), Src::Mem(q.offset + i as u8), ws(flag), t::OR, t::C);
        }
    }

    /// Restoring square root, two bits a step, subtracting in place under the enable bit.
    fn sqrt(&mut self, r: Loc, a: Loc, shift: usize, work: Loc) {
        let m = r.w();
        let ab = |i: usize| {
            if i >= shift && i - shift < a.w() {
                Src::Mem(a.offset + (i - shift) as u8)
            } else {
                ZERO
            }
        };
        let wb = |i: usize| Dst::Mem(work.offset + i as u8);
        let ws = |i: usize| Src::Mem(work.offset + i as u8);
        // Layout: [0, 2m + 2) the radicand under the window, then the overflow flag: any
        // radicand bit at or above 2m.
        let flag = 2 * m + 2;
        self.set_carry(false);
        for i in 2 * m..a.w() + shift {
            self.alu(Dst::None, ab(i), ZERO, t::C, OR_A_C);
        }
        self.alu(wb(flag), ZERO, ZERO, t::C, t::C);
        for i in 0..2 * m + 2 {
            self.alu(wb(i), if i < 2 * m { ab(i) } else { ZERO }, ZERO, t::A, t::C);
        }
        for i in 0..m {
            self.alu(r.dst(i), ZERO, ZERO, t::A, t::C);
        }
        for i in (0..m).rev() {
            // Window work[2i ..]; where it reaches 4Q + 1 (Q the root's bits above i), the
            // root bit is one and 4Q + 1 is subtracted.
            let len = 2 * m + 2 - 2 * i;
            let y = |k: usize| match k {
                0 => ONE,
                1 => ZERO,
                _ if i + k - 1 < m => Src::Mem(r.offset + (i + k - 1) as u8),
                _ => ZERO,
            };
            self.set_carry(true);
            for k in 0..len {
                self.alu(Dst::None, ws(2 * i + k), y(k), t::C, t::MAJ_NOT_B);
            }
            self.alu(r.dst(i), ZERO, ZERO, t::C, t::C);
            self.alu(Dst::Enable, ZERO, ZERO, t::C, t::C);
            self.set_carry(true);
            for k in 0..len {
                self.alu(wb(2 * i + k), ws(2 * i + k), y(k), t::DIFF, t::MAJ_NOT_B);
            }
            self.alu(Dst::Enable, ONE, ZERO, t::A, t::C);
        }
        for i in 0..m {
            self.alu(r.dst(i), Src::Mem(r.offset + i as u8), ws(flag), t::OR, t::C);
        }
    }
}

/// A command stream: the listing users read, one command a line, each with an optional
/// comment saying where it came from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Script {
    pub lines: Vec<ScriptLine>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ScriptLine {
    Command(Command, Option<String>),
    Comment(String),
}

impl Script {
    pub fn commands(&self) -> impl Iterator<Item = &Command> {
        self.lines.iter().filter_map(|l| match l {
            ScriptLine::Command(c, _) => Some(c),
            ScriptLine::Comment(_) => None,
        })
    }

    pub fn commands_mut(&mut self) -> impl Iterator<Item = &mut Command> {
        self.lines.iter_mut().filter_map(|l| match l {
            ScriptLine::Command(c, _) => Some(c),
            ScriptLine::Comment(_) => None,
        })
    }

    /// The micro-instructions of every command, in order.
    pub fn expand(&self) -> Listing {
        let mut out = Listing::default();
        for c in self.commands() {
            c.expand(&mut out);
        }
        out
    }
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "m{}:{}{}", self.offset, self.width, if self.signed { 's' } else { 'u' })
    }
}

impl fmt::Display for Operand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Operand::Field(l) => l.fmt(f),
            Operand::Lit(k) => write!(f, "#{k}"),
        }
    }
}

impl fmt::Display for Command {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Command::Copy { d, a } => write!(f, "{:<6} {d}, {a}", "copy"),
            Command::Not { d, a } => write!(f, "{:<6} {d}, {a}", "not"),
            Command::Bin { op, d, a, b } => write!(f, "{:<6} {d}, {a}, {b}", op.name()),
            Command::Cmp { cond, d, a, b } => write!(f, "{:<6} {d}, {a}, {b}", cond.name()),
            Command::Mux { d, c, a, b } => write!(f, "{:<6} {d}, {c}, {a}, {b}", "mux"),
            Command::Div { q, n, shift, flip, d, work } => {
                write!(f, "{:<6} {q}, {n}, #{shift}, {flip}, {d}, {work}", "div")
            }
            Command::Sqrt { r, a, shift, work } => write!(f, "{:<6} {r}, {a}, #{shift}, {work}", "sqrt"),
            Command::Eval { d, q } => {
                write!(f, "{:<6} {d}, {}, {}, {}", "eval", q.a, q.b, q.c)?;
                if (q.d, q.e, q.f) != (0, 0, 0) {
                    write!(f, ", {}, {}, {}", q.d, q.e, q.f)?;
                }
                Ok(())
            }
            Command::Store { block, mem } => write!(f, "{:<6} b{block}, m{mem}", "store"),
            Command::Load { mem, block } => write!(f, "{:<6} m{mem}, b{block}", "load"),
        }
    }
}

impl fmt::Display for Script {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for line in &self.lines {
            match line {
                ScriptLine::Command(c, None) => writeln!(f, "    {c}")?,
                ScriptLine::Command(c, Some(note)) => writeln!(f, "    {:<34} ; {note}", c.to_string())?,
                ScriptLine::Comment(c) => writeln!(f, "; {c}")?,
            }
        }
        Ok(())
    }
}

/// A malformed command listing: the same error as a malformed micro-instruction listing.
pub use crate::isa::ParseError;

struct Words<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Words<'a> {
    fn err<T>(&self, at: usize, message: impl Into<String>) -> Result<T, ParseError> {
        Err(ParseError { line: self.line, col: at + 1, message: message.into() })
    }

    fn next(&mut self) -> (usize, &'a str) {
        while self.text[self.pos..].starts_with([' ', '\t']) {
            self.pos += 1;
        }
        let start = self.pos;
        let rest = &self.text[start..];
        let n = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || matches!(c, ':' | '#' | '-' | '_')))
            .unwrap_or(rest.len());
        self.pos += n;
        (start, &rest[..n])
    }

    fn comma(&mut self) -> Result<(), ParseError> {
        while self.text[self.pos..].starts_with([' ', '\t']) {
            self.pos += 1;
        }
        if self.text[self.pos..].starts_with(',') {
            self.pos += 1;
            Ok(())
        } else {
            self.err(self.pos, "expected `,`")
        }
    }

    fn done(&mut self) -> bool {
        self.text[self.pos..].trim().is_empty()
    }

    fn loc(&mut self) -> Result<Loc, ParseError> {
        let (at, w) = self.next();
        let parsed = (|| {
            let (o, rest) = w.strip_prefix('m')?.split_once(':')?;
            let (width, sign) = rest.split_at(rest.len().checked_sub(1)?);
            let signed = match sign {
                "s" => true,
                "u" => false,
                _ => return None,
            };
            Some(Loc { offset: o.parse().ok()?, width: width.parse().ok()?, signed })
        })();
        match parsed {
            Some(l) if l.width > 0 && l.offset as usize + l.width as usize <= MEM_BITS => Ok(l),
            Some(l) => self.err(at, format!("field {l} is outside the {MEM_BITS} bits of pixel memory")),
            None => self.err(at, format!("expected a field like `m0:16s`, found `{w}`")),
        }
    }

    fn operand(&mut self) -> Result<Operand, ParseError> {
        let save = self.pos;
        let (at, w) = self.next();
        if let Some(k) = w.strip_prefix('#') {
            return k
                .parse::<i64>()
                .map(Operand::Lit)
                .or_else(|_| self.err(at, format!("`{w}` is not a literal")));
        }
        self.pos = save;
        self.loc().map(Operand::Field)
    }

    fn lit<T: std::str::FromStr>(&mut self) -> Result<T, ParseError> {
        let (at, w) = self.next();
        w.strip_prefix('#')
            .and_then(|k| k.parse::<T>().ok())
            .map_or_else(|| self.err(at, format!("`{w}` is not a literal like `#3`")), Ok)
    }

    fn int(&mut self) -> Result<i32, ParseError> {
        let (at, w) = self.next();
        w.parse::<i32>().or_else(|_| self.err(at, format!("`{w}` is not a 32-bit integer")))
    }

    fn index(&mut self, prefix: char, limit: usize, what: &str) -> Result<u8, ParseError> {
        let (at, w) = self.next();
        match w.strip_prefix(prefix).and_then(|d| d.parse::<usize>().ok()) {
            Some(n) if n < limit && !w[1..].starts_with('+') => Ok(n as u8),
            _ => self.err(at, format!("expected {what} `{prefix}0` to `{prefix}{}`, found `{w}`", limit - 1)),
        }
    }
}

/// Parses a command listing. Every error names its line and column; no input panics.
pub fn parse(text: &str) -> Result<Script, ParseError> {
    let mut script = Script::default();
    for (n, raw) in text.lines().enumerate() {
        let (code, note) = match raw.find(';') {
            Some(i) => (&raw[..i], Some(raw[i + 1..].strip_prefix(' ').unwrap_or(&raw[i + 1..]).to_string())),
            None => (raw, None),
        };
        let mut w = Words { text: code, pos: 0, line: n + 1 };
        if w.done() {
            if let Some(note) = note {
                script.lines.push(ScriptLine::Comment(note));
            }
            continue;
        }
        let (at, name) = w.next();
        // `d, a, b`: the form of the arithmetic commands and the comparisons.
        let three = |w: &mut Words| -> Result<(Loc, Operand, Operand), ParseError> {
            let d = w.loc()?;
            w.comma()?;
            let a = w.operand()?;
            w.comma()?;
            Ok((d, a, w.operand()?))
        };
        let command = if let Some(op) = BinOp::ALL.into_iter().find(|o| o.name() == name) {
            let (d, a, b) = three(&mut w)?;
            Command::Bin { op, d, a, b }
        } else if let Some(cond) = Cond::ALL.into_iter().find(|c| c.name() == name) {
            let (d, a, b) = three(&mut w)?;
            Command::Cmp { cond, d, a, b }
        } else {
            match name {
                "copy" => {
                    let d = w.loc()?;
                    w.comma()?;
                    Command::Copy { d, a: w.operand()? }
                }
                "not" => {
                    let d = w.loc()?;
                    w.comma()?;
                    Command::Not { d, a: w.loc()? }
                }
                "mux" => {
                    let d = w.loc()?;
                    w.comma()?;
                    let c = w.operand()?;
                    w.comma()?;
                    let a = w.operand()?;
                    w.comma()?;
                    Command::Mux { d, c, a, b: w.operand()? }
                }
                "div" => {
                    let q = w.loc()?;
                    w.comma()?;
                    let n = w.loc()?;
                    w.comma()?;
                    let shift = w.lit()?;
                    w.comma()?;
                    let flip = w.operand()?;
                    w.comma()?;
                    let d = w.loc()?;
                    w.comma()?;
                    Command::Div { q, n, shift, flip, d, work: w.loc()? }
                }
                "sqrt" => {
                    let r = w.loc()?;
                    w.comma()?;
                    let a = w.loc()?;
                    w.comma()?;
                    let shift = w.lit()?;
                    w.comma()?;
                    Command::Sqrt { r, a, shift, work: w.loc()? }
                }
                "eval" => {
                    let d = w.loc()?;
                    let mut v = [0i32; 6];
                    for slot in &mut v[..3] {
                        w.comma()?;
                        *slot = w.int()?;
                    }
                    if !w.done() {
                        for slot in &mut v[3..] {
                            w.comma()?;
                            *slot = w.int()?;
                        }
                    }
                    Command::Eval { d, q: Qee { a: v[0], b: v[1], c: v[2], d: v[3], e: v[4], f: v[5] } }
                }
                "store" => {
                    let block = w.index('b', BS_BLOCKS, "a block")?;
                    w.comma()?;
                    let mem = w.index('m', MEM_BITS - BS_BLOCK_BITS + 1, "the first bit of 32")?;
                    Command::Store { block, mem }
                }
                "load" => {
                    let mem = w.index('m', MEM_BITS - BS_BLOCK_BITS + 1, "the first bit of 32")?;
                    w.comma()?;
                    let block = w.index('b', BS_BLOCKS, "a block")?;
                    Command::Load { mem, block }
                }
                _ => return w.err(at, format!("unknown command `{name}`")),
            }
        };
        if !w.done() {
            let at = w.pos + w.text[w.pos..].len() - w.text[w.pos..].trim_start().len();
            return w.err(at, "unexpected text after the command");
        }
        if let Err(message) = command.check() {
            return w.err(at, message);
        }
        script.lines.push(ScriptLine::Command(command, note));
    }
    Ok(script)
}
