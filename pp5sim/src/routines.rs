//! Bit-serial routines: integer arithmetic on fields of pixel memory, as instruction
//! sequences. Every routine's cost is the number of cycles it emits (ALU instructions take
//! one cycle each), so it can be read off the listing.
//!
//! Fields are least significant bit first. Unless a routine says otherwise, a destination may
//! be the same field as an operand, but must not partly overlap one. Writes to pixel memory
//! happen only in enabled processors, so every routine respects the caller's enable bit.
//!
//! Conditionals nest through an *enable stack* of memory bits, one bit a level. A slot must
//! be cleared ([`Asm::clear_slots`]) while every processor is enabled, and is zero again after
//! each [`Asm::pop`]: disabled processors cannot write memory, so a zero slot is what they
//! "save".

use crate::isa::{tables as t, Dst, Instr, Listing, Src};

/// A field of pixel memory: `width` bits from bit `offset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    pub offset: u8,
    pub width: u8,
}

impl Field {
    pub const fn new(offset: u8, width: u8) -> Field {
        Field { offset, width }
    }

    /// Memory bit `i` of the field.
    pub fn bit(self, i: usize) -> u8 {
        debug_assert!(i < self.width as usize);
        self.offset + i as u8
    }

    fn src(self, i: usize) -> Src {
        Src::Mem(self.bit(i))
    }

    /// Bit `i`, or the sign (or zero) past the top.
    fn extended(self, i: usize, sign: Sign) -> Src {
        if i < self.width as usize {
            self.src(i)
        } else {
            match sign {
                Sign::Signed => self.src(self.width as usize - 1),
                Sign::Unsigned => Src::Const(false),
            }
        }
    }

    /// `len` bits from bit `from` of this field.
    pub fn sub(self, from: usize, len: usize) -> Field {
        debug_assert!(from + len <= self.width as usize);
        Field { offset: self.offset + from as u8, width: len as u8 }
    }

    fn w(self) -> usize {
        self.width as usize
    }
}

/// How a field's bits are read as a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    Unsigned,
    Signed,
}

/// A comparison: what [`Asm::compare`] folds into the enable bit, and what a comparison
/// command ([`crate::command::Command::Cmp`]) writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cond {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl Cond {
    pub const ALL: [Cond; 6] = [Cond::Lt, Cond::Le, Cond::Gt, Cond::Ge, Cond::Eq, Cond::Ne];

    pub fn name(self) -> &'static str {
        match self {
            Cond::Lt => "lt",
            Cond::Le => "le",
            Cond::Gt => "gt",
            Cond::Ge => "ge",
            Cond::Eq => "eq",
            Cond::Ne => "ne",
        }
    }

    pub fn holds(self, a: i128, b: i128) -> bool {
        match self {
            Cond::Lt => a < b,
            Cond::Le => a <= b,
            Cond::Gt => a > b,
            Cond::Ge => a >= b,
            Cond::Eq => a == b,
            Cond::Ne => a != b,
        }
    }
}

/// An instruction sequence being built.
#[derive(Clone, Debug, Default)]
pub struct Asm {
    pub listing: Listing,
}

const ZERO: Src = Src::Const(false);

impl Asm {
    pub fn new() -> Asm {
        Asm::default()
    }

    /// Cycles emitted so far.
    pub fn cycles(&self) -> usize {
        self.listing.instrs().count()
    }

    pub fn alu(&mut self, dst: Dst, a: Src, b: Src, f: u8, g: u8) {
        self.listing.push(Instr::Alu { dst, a, b, f, g });
    }

    pub fn comment(&mut self, text: impl Into<String>) {
        self.listing.comment(text);
    }

    fn clc(&mut self) {
        self.alu(Dst::None, ZERO, ZERO, t::C, t::ZERO);
    }

    fn sec(&mut self) {
        self.alu(Dst::None, ZERO, ZERO, t::C, t::ONE);
    }

    /// `dst := a`. n cycles.
    pub fn copy(&mut self, dst: Field, a: Field, sign: Sign) {
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i, sign), ZERO, t::A, t::C);
        }
    }

    /// `dst := k` (the low bits of a broadcast constant). n cycles.
    pub fn set(&mut self, dst: Field, k: i64) {
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), Src::Const(k >> i.min(63) & 1 != 0), ZERO, t::A, t::C);
        }
    }

    /// `dst := a + b`, modulo 2^n (n = dst's width; narrower operands extend by `sign`).
    /// n + 1 cycles.
    pub fn add(&mut self, dst: Field, a: Field, b: Field, sign: Sign) {
        self.clc();
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i, sign), b.extended(i, sign), t::SUM, t::MAJ);
        }
    }

    /// `dst := a - b`, modulo 2^n. Leaves the carry set where no borrow came out of the
    /// top bit. n + 1 cycles.
    pub fn sub(&mut self, dst: Field, a: Field, b: Field, sign: Sign) {
        self.sec();
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i, sign), b.extended(i, sign), t::DIFF, t::MAJ_NOT_B);
        }
    }

    /// `dst := a + k` for a broadcast constant, modulo 2^n. n + 1 cycles.
    pub fn add_const(&mut self, dst: Field, a: Field, k: i64, sign: Sign) {
        self.clc();
        for i in 0..dst.w() {
            let kb = Src::Const(k >> i.min(63) & 1 != 0);
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i, sign), kb, t::SUM, t::MAJ);
        }
    }

    /// `dst := -a`, modulo 2^n. n + 1 cycles.
    pub fn neg(&mut self, dst: Field, a: Field, sign: Sign) {
        self.sec();
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), ZERO, a.extended(i, sign), t::DIFF, t::MAJ_NOT_B);
        }
    }

    /// `dst := a << s`, modulo 2^n. n cycles.
    pub fn shl(&mut self, dst: Field, a: Field, s: usize) {
        // High bits first, so dst may be a itself.
        for i in (0..dst.w()).rev() {
            let src = if i >= s && i - s < a.w() { a.src(i - s) } else { ZERO };
            self.alu(Dst::Mem(dst.bit(i)), src, ZERO, t::A, t::C);
        }
    }

    /// `dst := a >> s`, arithmetic when signed. n cycles.
    pub fn shr(&mut self, dst: Field, a: Field, s: usize, sign: Sign) {
        // Low bits first, so dst may be a itself.
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i + s, sign), ZERO, t::A, t::C);
        }
    }

    /// Leaves in the carry whether `a >= b` (without writing memory). n + 1 cycles.
    fn carry_ge(&mut self, a: Field, b: Field, sign: Sign) {
        let n = a.w().max(b.w());
        self.sec();
        for i in 0..n {
            let top = i == n - 1 && sign == Sign::Signed;
            // The top step of a signed comparison flips both sign bits (the carry of
            // !a + b + c), which turns it into an unsigned one.
            let g = if top { t::MAJ_NOT_A } else { t::MAJ_NOT_B };
            self.alu(Dst::None, a.extended(i, sign), b.extended(i, sign), t::C, g);
        }
    }

    /// Leaves in the carry whether `a == b`. n + 1 cycles.
    fn carry_eq(&mut self, a: Field, b: Field, sign: Sign) {
        let n = a.w().max(b.w());
        self.sec();
        let same = crate::isa::table(|x, y, c| c & (x == y));
        for i in 0..n {
            self.alu(Dst::None, a.extended(i, sign), b.extended(i, sign), t::C, same);
        }
    }

    /// `E := E & (a cond b)`. n + 2 cycles.
    pub fn compare(&mut self, cond: Cond, a: Field, b: Field, sign: Sign) {
        match cond {
            Cond::Lt => self.carry_ge(a, b, sign),
            Cond::Ge => self.carry_ge(a, b, sign),
            Cond::Gt => self.carry_ge(b, a, sign),
            Cond::Le => self.carry_ge(b, a, sign),
            Cond::Eq | Cond::Ne => self.carry_eq(a, b, sign),
        }
        // The carry holds ge (Lt, Ge), b >= a (Gt, Le) or eq (Eq, Ne).
        let keep_if_carry = matches!(cond, Cond::Ge | Cond::Le | Cond::Eq);
        let f = if keep_if_carry { t::A_AND_C } else { t::A_AND_NOT_C };
        self.alu(Dst::Enable, Src::Enable, ZERO, f, t::C);
    }

    /// Clears enable-stack slots; every processor must be enabled. One cycle a slot.
    pub fn clear_slots(&mut self, slots: &[u8]) {
        for &s in slots {
            self.alu(Dst::Mem(s), ZERO, ZERO, t::A, t::C);
        }
    }

    /// Saves the enable bit in `slot` (a cleared slot). One cycle. A condition (such as
    /// [`Asm::compare`]) then narrows the enable bit.
    pub fn push(&mut self, slot: u8) {
        self.alu(Dst::Mem(slot), Src::Enable, ZERO, t::A, t::C);
    }

    /// Enables exactly the processors the saved enable had and the condition since `push`
    /// turned off. One cycle.
    pub fn else_(&mut self, slot: u8) {
        self.alu(Dst::Enable, Src::Mem(slot), Src::Enable, t::AND_NOT, t::C);
    }

    /// Restores the enable bit saved in `slot` and clears the slot. Two cycles.
    pub fn pop(&mut self, slot: u8) {
        self.alu(Dst::Enable, Src::Mem(slot), ZERO, t::A, t::C);
        self.alu(Dst::Mem(slot), ZERO, ZERO, t::A, t::C);
    }

    /// `dst := c ? b : a` where the carry is set (bitwise). n cycles.
    fn mux(&mut self, dst: Field, a: Field, b: Field, sign: Sign) {
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), a.extended(i, sign), b.extended(i, sign), t::MUX_C, t::C);
        }
    }

    /// `dst := min(a, b)`, by comparing and selecting on the carry (no enable needed).
    /// 2n + 1 cycles.
    pub fn min(&mut self, dst: Field, a: Field, b: Field, sign: Sign) {
        self.carry_ge(a, b, sign);
        self.mux(dst, a, b, sign);
    }

    /// `dst := max(a, b)`. 2n + 1 cycles.
    pub fn max(&mut self, dst: Field, a: Field, b: Field, sign: Sign) {
        self.carry_ge(a, b, sign);
        self.mux(dst, b, a, sign);
    }

    /// `dst := a × b` (dst 2n bits for n-bit operands; dst must not overlap them). Shift and
    /// add, each partial product added under an enable formed from the multiplier bit, using
    /// `slot` of the enable stack. n² + 5n + 3 cycles unsigned; 2n + 4 more signed.
    pub fn mul(&mut self, dst: Field, a: Field, b: Field, sign: Sign, slot: u8) {
        let n = a.w();
        assert_eq!(b.w(), n, "mul takes operands of one width");
        assert_eq!(dst.w(), 2 * n, "mul gives a product of twice the width");
        self.set(dst, 0);
        self.push(slot);
        for j in 0..n {
            // E := saved & b_j; dst[j .. j+n] += a; the carry out is the new top bit.
            self.alu(Dst::Enable, Src::Mem(slot), b.src(j), t::AND, t::C);
            self.clc();
            for i in 0..n {
                let d = dst.bit(j + i);
                self.alu(Dst::Mem(d), Src::Mem(d), a.src(i), t::SUM, t::MAJ);
            }
            self.alu(Dst::Mem(dst.bit(j + n)), ZERO, ZERO, t::C, t::C);
        }
        if sign == Sign::Signed {
            // For two's complement A, B of n bits: A·B = U − 2^n (a_top·B + b_top·A) mod 2^2n,
            // U the unsigned product of the bit patterns.
            let high = dst.sub(n, n);
            for (top, other) in [(a.src(n - 1), b), (b.src(n - 1), a)] {
                self.alu(Dst::Enable, Src::Mem(slot), top, t::AND, t::C);
                self.sec();
                for i in 0..n {
                    let d = high.bit(i);
                    self.alu(Dst::Mem(d), Src::Mem(d), other.src(i), t::DIFF, t::MAJ_NOT_B);
                }
            }
        }
        self.pop(slot);
    }

    /// `dst := a × k` for a broadcast constant, modulo 2^m (m = dst's width; dst must not
    /// overlap a). One add or subtract of a shifted copy of `a` per nonzero digit of k's
    /// canonical signed-digit form: (nonzero digits) × (m + 1) cycles at most, plus m to clear.
    pub fn mul_const(&mut self, dst: Field, a: Field, k: i64, sign: Sign) {
        self.set(dst, 0);
        for (j, digit) in csd(k, dst.w()) {
            self.listing.comment(format!("{} a << {j}", if digit > 0 { "+" } else { "-" }));
            if digit > 0 {
                self.clc();
            } else {
                self.sec();
            }
            let (f, g) = if digit > 0 { (t::SUM, t::MAJ) } else { (t::DIFF, t::MAJ_NOT_B) };
            for i in j..dst.w() {
                let d = dst.bit(i);
                self.alu(Dst::Mem(d), Src::Mem(d), a.extended(i - j, sign), f, g);
            }
        }
    }

    /// Unsigned division: `q := a / b`, `r := a mod b` (q and a of n bits, b and r of n
    /// bits). Restoring division over a window of a work field (2n + 1 bits) and a trial
    /// field (n + 1 bits); the fields must not overlap each other or the operands. A zero
    /// divisor gives all ones and remainder a. 2n² + 7n + 1 cycles.
    pub fn div(&mut self, q: Field, r: Field, a: Field, b: Field, work: Field, trial: Field) {
        let n = a.w();
        assert!(b.w() == n && q.w() == n && r.w() == n, "div takes fields of one width");
        assert!(work.w() > 2 * n && trial.w() > n, "div needs 2n+1 work bits and n+1 trial bits");
        self.copy(work.sub(0, n), a, Sign::Unsigned);
        self.set(work.sub(n, n + 1), 0);
        for i in (0..n).rev() {
            // The partial remainder is work[i .. i + n + 1]; try subtracting b.
            let window = work.sub(i, n + 1);
            let trial = trial.sub(0, n + 1);
            self.sub(trial, window, b, Sign::Unsigned);
            self.alu(Dst::Mem(q.bit(i)), ZERO, ZERO, t::C, t::C);
            self.mux(window, window, trial, Sign::Unsigned);
        }
        self.copy(r, work.sub(0, n), Sign::Unsigned);
    }

    /// Unsigned square root: `root := floor(sqrt(a))` for an a of 2m bits and a root of m
    /// bits. Restoring, two bits a step, over a work field of 2m + 2 bits and a trial field of
    /// 2m + 2 bits (neither overlapping the others). 2m² + 11m + 2 cycles.
    pub fn sqrt(&mut self, root: Field, a: Field, work: Field, trial: Field) {
        let m = root.w();
        assert_eq!(a.w(), 2 * m, "sqrt takes a radicand of twice the root's width");
        assert!(work.w() >= 2 * m + 2 && trial.w() >= 2 * m + 2, "sqrt needs 2m+2 work and trial bits");
        self.copy(work.sub(0, 2 * m), a, Sign::Unsigned);
        self.set(work.sub(2 * m, 2), 0);
        self.set(root, 0);
        for i in (0..m).rev() {
            // Window: work[2i ..]; try subtracting 4Q + 1, Q the root's bits above i.
            let wlen = 2 * m + 2 - 2 * i;
            let window = work.sub(2 * i, wlen);
            let tr = trial.sub(0, wlen);
            self.sec();
            for j in 0..wlen {
                let tj = match j {
                    0 => Src::Const(true),
                    1 => ZERO,
                    _ if i + j - 1 < m => root.src(i + j - 1),
                    _ => ZERO,
                };
                self.alu(Dst::Mem(tr.bit(j)), window.src(j), tj, t::DIFF, t::MAJ_NOT_B);
            }
            self.alu(Dst::Mem(root.bit(i)), ZERO, ZERO, t::C, t::C);
            self.mux(window, window, tr, Sign::Unsigned);
        }
    }

    /// Table lookup by broadcast and compare (the machine has no indirect addressing):
    /// `dst := table[index]`, index an unsigned field; entries past the table give 0. For each
    /// entry the processors whose index matches enable themselves and the entry's one bits are
    /// broadcast. Uses `slot` of the enable stack. Cost: m to clear, then n + 2 + (one bits)
    /// per entry, plus 3.
    pub fn lookup(&mut self, dst: Field, index: Field, table: &[i64], slot: u8) {
        self.set(dst, 0);
        self.push(slot);
        let eq1 = crate::isa::table(|x, _, c| c & x);
        let eq0 = crate::isa::table(|x, _, c| c & !x);
        for (k, &entry) in table.iter().enumerate() {
            self.sec();
            for i in 0..index.w() {
                let g = if k >> i & 1 != 0 { eq1 } else { eq0 };
                self.alu(Dst::None, index.src(i), ZERO, t::C, g);
            }
            self.alu(Dst::Enable, Src::Mem(slot), ZERO, t::A_AND_C, t::C);
            for i in 0..dst.w() {
                if entry >> i & 1 != 0 {
                    self.alu(Dst::Mem(dst.bit(i)), Src::Const(true), ZERO, t::A, t::C);
                }
            }
        }
        self.pop(slot);
    }

    /// Loads the expression evaluator and copies `dst.width` bits of its value into `dst`:
    /// how rasterization puts a linear expression of the screen position into every pixel.
    pub fn load_expression(&mut self, dst: Field, q: crate::isa::Qee) {
        self.listing.push(Instr::Qee(q));
        for i in 0..dst.w() {
            self.alu(Dst::Mem(dst.bit(i)), Src::Qee(i as u8), ZERO, t::A, t::C);
        }
    }
}

/// The canonical signed-digit form of k modulo 2^bits: (position, ±1) for each nonzero
/// digit, no two adjacent. It has the fewest nonzero digits of any signed-binary form.
pub fn csd(k: i64, bits: usize) -> Vec<(usize, i8)> {
    let mask: i128 = if bits >= 64 { -1 } else { (1i128 << bits) - 1 };
    let mut v = (k as i128) & mask;
    let mut out = Vec::new();
    let mut i = 0;
    while v != 0 && i < bits {
        if v & 1 != 0 {
            let d: i8 = if v & 2 != 0 { -1 } else { 1 };
            out.push((i, d));
            v -= d as i128;
        }
        v >>= 1;
        i += 1;
    }
    out
}

/// The cycle costs of the routines at some widths, as a Markdown table: the numbers are
/// counted from the emitted listings, so the table is generated, never typed.
pub fn cost_table() -> String {
    let f = |o: u8, w: u8| Field::new(o, w);
    let mut rows: Vec<(String, usize)> = Vec::new();
    let mut measure = |name: String, build: &dyn Fn(&mut Asm)| {
        let mut a = Asm::new();
        build(&mut a);
        rows.push((name, a.cycles()));
    };
    for n in [8u8, 16, 32] {
        measure(format!("{n}-bit add"), &|a| a.add(f(0, n), f(0, n), f(64, n), Sign::Unsigned));
        measure(format!("{n}-bit subtract"), &|a| a.sub(f(0, n), f(0, n), f(64, n), Sign::Unsigned));
        measure(format!("{n}-bit compare (a < b into enable)"), &|a| {
            a.compare(Cond::Lt, f(0, n), f(64, n), Sign::Signed)
        });
        measure(format!("{n}-bit min"), &|a| a.min(f(0, n), f(0, n), f(64, n), Sign::Signed));
    }
    for n in [8u8, 16] {
        measure(format!("{n}×{n} → {} multiply, unsigned", 2 * n), &|a| {
            a.mul(f(100, 2 * n), f(0, n), f(64, n), Sign::Unsigned, 200)
        });
        measure(format!("{n}×{n} → {} multiply, signed", 2 * n), &|a| {
            a.mul(f(100, 2 * n), f(0, n), f(64, n), Sign::Signed, 200)
        });
    }
    measure("32-bit multiply by the constant 3 (2 signed digits)".into(), &|a| {
        a.mul_const(f(100, 32), f(0, 32), 3, Sign::Signed)
    });
    measure("32-bit multiply by the constant 0x55555555 (16 signed digits)".into(), &|a| {
        a.mul_const(f(100, 32), f(0, 32), 0x5555_5555, Sign::Signed)
    });
    for n in [8u8, 16] {
        measure(format!("{n}-bit divide (quotient and remainder)"), &|a| {
            a.div(f(0, n), f(20, n), f(40, n), f(60, n), f(80, 2 * n + 1), f(150, n + 1))
        });
        measure(format!("{}-bit square root", 2 * n), &|a| {
            a.sqrt(f(0, n), f(20, 2 * n), f(60, 2 * n + 2), f(120, 2 * n + 2))
        });
    }
    let table: Vec<i64> = (0..256).map(|i| (i * 37) & 0xff).collect();
    measure("256-entry table lookup, 8-bit index and entries".into(), &|a| {
        a.lookup(f(0, 8), f(16, 8), &table, 200)
    });
    let table16: Vec<i64> = (0..16).map(|i| i * 4097).collect();
    measure("16-entry table lookup, 4-bit index, 16-bit entries".into(), &|a| {
        a.lookup(f(0, 16), f(16, 4), &table16, 200)
    });
    measure("enable push + else + pop".into(), &|a| {
        a.push(200);
        a.else_(200);
        a.pop(200);
    });
    let t = crate::isa::Timing::default();
    let mut out = String::from("| routine | cycles | µs at 40 MHz |\n|---|---|---|\n");
    for (name, c) in rows {
        out.push_str(&format!("| {name} | {c} | {:.2} |\n", c as f64 * 1e6 / t.clock_hz as f64));
    }
    out
}
