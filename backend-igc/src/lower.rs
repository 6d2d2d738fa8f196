//! Instruction selection: a verified program and its facts → IGC commands over virtual
//! fields.
//!
//! Every per-pixel value gets a field just wide enough for its range (the facts'), read
//! signed only where the value can be negative. Values that are the same for every pixel
//! (parameters, constants, anything computed from them alone) are never computed on the
//! pixel processors: they are literal operands, each recorded as a relocation so that an
//! edited parameter is written into the commands without compiling again. Each operation
//! computes its exact result in a field wide enough for it, rounds down by reading the
//! field from a higher bit (an arithmetic shift costs nothing), and saturates with a `max`
//! and a `min` against the type's bounds only where the facts say it can saturate.

use pp5sim::command::{BinOp, Command, Cond, Operand};
use tcir::ir::{BinaryOp, CmpOp, Op, ShiftOp, UnaryOp, Value};
use tcir::passes::ranges::{self, Range};
use tcir::semantics::isqrt;
use tcir::types::{Fixed, Type};
use tcir::{Analyzed, EntityRef, PrimaryMap, SecondaryMap};

/// A virtual register: storage the allocator places, of `width` bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Reg(u32);
tcir::entity_impl!(Reg, "r");

/// A field of a virtual register: `width` bits from bit `from`, signed or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct V {
    pub reg: Reg,
    pub from: u8,
    pub width: u8,
    pub signed: bool,
}

impl V {
    /// `width` bits from bit `from` of this field.
    fn sub(self, from: u8, width: u8, signed: bool) -> V {
        debug_assert!(from + width <= self.width);
        V { reg: self.reg, from: self.from + from, width, signed }
    }

    /// The sign bit, as a one-bit signed field (−1 or 0).
    fn sign(self) -> V {
        self.sub(self.width - 1, 1, true)
    }
}

/// Where a literal operand's value comes from when parameters change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reloc {
    /// The command (an index into [`VCode::cmds`]) and which of its literals.
    pub cmd: usize,
    pub lit: usize,
    /// The uniform value whose raw value the literal is.
    pub value: Value,
}

/// The program as commands over virtual registers.
#[derive(Clone, Debug, Default)]
pub struct VCode {
    /// Each register's width.
    pub regs: PrimaryMap<Reg, u8>,
    pub cmds: Vec<Command<V>>,
    /// The IR instruction each command was selected for (`None`: the outputs' stores).
    pub source: Vec<Option<Value>>,
    pub relocs: Vec<Reloc>,
    /// Registers that start in the backing store: each input, in its G-buffer block.
    pub inputs: Vec<(Reg, u8)>,
    /// Registers (32 bits) stored to G-buffer blocks at the end: each output.
    pub outputs: Vec<(Reg, u8)>,
    /// The commands that only put an output's value into its 32-bit register.
    pub output_copies: Vec<usize>,
}

/// Where an input's value comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Its G-buffer block, written before the program runs.
    GBuffer,
    /// The expression evaluator: `A·x + B·y + C` at screen pixel (x, y), exactly (how a
    /// flat surface's U and V arrive).
    Linear(pp5sim::isa::Qee),
    /// One value for every pixel, broadcast as a literal.
    Broadcast(i64),
}

/// An operand as lowering sees it.
#[derive(Clone, Copy, Debug)]
enum Val {
    /// A literal: a constant, or a uniform value (relocated).
    Lit(i64, Option<Value>),
    Field(V),
}

impl Val {
    fn operand(self) -> Operand<V> {
        match self {
            Val::Lit(k, _) => Operand::Lit(k),
            Val::Field(v) => Operand::Field(v),
        }
    }
}

/// The shape that holds every value of `r`: (width, signed).
pub fn shape(r: Range) -> (u8, bool) {
    let bits = |v: i128| 128 - v.leading_zeros();
    if r.lo >= 0 {
        (bits(r.hi).max(1) as u8, false)
    } else {
        ((bits(r.hi.max(0)).max(bits(-r.lo - 1)) + 1) as u8, true)
    }
}

fn fixed(ty: Type) -> Fixed {
    ty.fixed().unwrap_or(Fixed { signed: false, int_bits: 1, frac_bits: 0 })
}

fn frac(ty: Type) -> i32 {
    fixed(ty).frac_bits as i32
}

/// The raw value of every uniform instruction for these parameters (`None` where an
/// instruction varies per pixel).
pub fn uniforms(a: &Analyzed, params: &[i64]) -> SecondaryMap<Value, Option<i64>> {
    let p: &tcir::Program = &a.program;
    let mut out: SecondaryMap<Value, Option<i64>> = SecondaryMap::with_default(None);
    for v in p.insts.keys() {
        if !a.facts.varying[v] {
            out[v] = Some(tcir::semantics::eval(p, v, |x| out[x].unwrap_or(0), &[], params));
        }
    }
    out
}

struct Lower<'a> {
    a: &'a Analyzed,
    code: VCode,
    vals: SecondaryMap<Value, Option<Val>>,
    now: Option<Value>,
}

/// Selects commands for the program, every input from its G-buffer block.
pub fn lower(a: &Analyzed) -> VCode {
    lower_with(a, &vec![Source::GBuffer; a.program.inputs.len()])
}

/// Selects commands for the program, input `k` coming from `sources[k]`.
pub fn lower_with(a: &Analyzed, sources: &[Source]) -> VCode {
    let p: &tcir::Program = &a.program;
    let defaults: Vec<i64> = p.params.values().map(|q| q.default).collect();
    let uniform = uniforms(a, &defaults);
    let mut l = Lower { a, code: VCode::default(), vals: SecondaryMap::with_default(None), now: None };
    // Every input keeps its G-buffer block (the layout is fixed); only those read from it
    // start there.
    let mut input_regs = SecondaryMap::with_default(None);
    for (k, input) in p.inputs.iter() {
        let reg = l.reg(input.ty.width() as u8);
        input_regs[k] = Some(reg);
        if sources.get(k.index()).copied().unwrap_or(Source::GBuffer) == Source::GBuffer {
            l.code.inputs.push((reg, k.index() as u8));
        }
    }
    let live = live_values(a);
    // Each output is copied into its 32-bit register as soon as its value exists, so the
    // value need not live to the end.
    let mut outputs_of: SecondaryMap<Value, Vec<usize>> = SecondaryMap::default();
    for (k, o) in p.outputs.iter().enumerate() {
        outputs_of[o.value].push(k);
    }
    let mut out_regs = vec![None; p.outputs.len()];
    for (v, inst) in p.insts.iter() {
        if !live[v] {
            continue;
        }
        let r = a.facts.ranges[v];
        l.now = Some(v);
        let val = if r.lo == r.hi {
            Val::Lit(r.lo as i64, None)
        } else if let Some(k) = uniform[v] {
            Val::Lit(k, Some(v))
        } else if let Op::Input(id) = inst.op {
            let t = fixed(inst.ty);
            let field = |reg| V { reg, from: 0, width: inst.ty.width() as u8, signed: t.signed };
            match sources.get(id.index()).copied().unwrap_or(Source::GBuffer) {
                Source::GBuffer => Val::Field(field(input_regs[id].expect("every input has a register"))),
                Source::Broadcast(k) => Val::Lit(k, None),
                Source::Linear(q) => {
                    let d = field(l.reg(inst.ty.width() as u8));
                    l.push(Command::Eval { d, q }, &[]);
                    Val::Field(d)
                }
            }
        } else {
            l.inst(v)
        };
        l.vals[v] = Some(val);
        for &k in &outputs_of[v] {
            let reg = l.reg(32);
            l.code.output_copies.push(l.code.cmds.len());
            l.copy(V { reg, from: 0, width: 32, signed: true }, val);
            out_regs[k] = Some(reg);
        }
    }
    for (k, reg) in out_regs.into_iter().enumerate() {
        let reg = reg.expect("every output's value is live");
        l.code.outputs.push((reg, (p.inputs.len() + k) as u8));
    }
    l.code
}

/// Which instructions an output needs.
fn live_values(a: &Analyzed) -> SecondaryMap<Value, bool> {
    let p: &tcir::Program = &a.program;
    let mut live = SecondaryMap::with_default(false);
    for o in &p.outputs {
        live[o.value] = true;
    }
    for (v, inst) in p.insts.iter().rev() {
        if live[v] && a.facts.varying[v] {
            for x in inst.op.args() {
                live[x] = true;
            }
        }
    }
    live
}

impl Lower<'_> {
    fn reg(&mut self, width: u8) -> Reg {
        self.code.regs.push(width)
    }

    fn temp(&mut self, width: u8, signed: bool) -> V {
        V { reg: self.reg(width), from: 0, width, signed }
    }

    fn fresh(&mut self, r: Range) -> V {
        let (w, s) = shape(r);
        self.temp(w, s)
    }

    fn val(&self, v: Value) -> Val {
        self.vals[v].expect("operands are lowered before their users")
    }

    fn range(&self, v: Value) -> Range {
        self.a.facts.ranges[v]
    }

    /// Appends a command; `args` are its literal-bearing operands in the order
    /// [`Command::lits_mut`] visits them.
    fn push(&mut self, cmd: Command<V>, args: &[Val]) {
        let at = self.code.cmds.len();
        let mut lit = 0;
        for x in args {
            if let Val::Lit(_, reloc) = *x {
                if let Some(value) = reloc {
                    self.code.relocs.push(Reloc { cmd: at, lit, value });
                }
                lit += 1;
            }
        }
        self.code.cmds.push(cmd);
        self.code.source.push(self.now);
    }

    fn copy(&mut self, d: V, x: Val) {
        self.push(Command::Copy { d, a: x.operand() }, &[x]);
    }

    fn bin(&mut self, op: BinOp, d: V, a: Val, b: Val) {
        self.push(Command::Bin { op, d, a: a.operand(), b: b.operand() }, &[a, b]);
    }

    /// `x` in a field.
    fn field(&mut self, x: Val, r: Range) -> V {
        match x {
            Val::Field(v) => v,
            Val::Lit(..) => {
                let d = self.fresh(r);
                self.copy(d, x);
                d
            }
        }
    }

    /// `x >> s`, rounding down: a view of the higher bits.
    fn shr(&mut self, x: Val, r: Range, s: u32) -> Val {
        if s == 0 {
            return x;
        }
        let v = self.field(x, r);
        if s < v.width as u32 {
            Val::Field(v.sub(s as u8, v.width - s as u8, v.signed))
        } else if v.signed {
            Val::Field(v.sign())
        } else {
            Val::Lit(0, None)
        }
    }

    /// `x << s` in a new field, exactly.
    fn shl(&mut self, x: Val, r: Range, s: u32) -> Val {
        if s == 0 {
            return x;
        }
        let d = self.fresh(Range::new(r.lo << s, r.hi << s));
        self.shl_into(d, x, s);
        Val::Field(d)
    }

    /// `d := x << s`, modulo d's width.
    fn shl_into(&mut self, d: V, x: Val, s: u32) {
        let s = s.min(d.width as u32) as u8;
        if s < d.width {
            self.copy(d.sub(s, d.width - s, d.signed), x);
        }
        if s > 0 {
            self.copy(d.sub(0, s, false), Val::Lit(0, None));
        }
    }

    /// `x` (of range `r`) saturated into `ty`.
    fn saturate(&mut self, x: Val, r: Range, ty: Type) -> Val {
        let t = Range::of_type(ty);
        let (lo, hi) = (r.lo < t.lo, r.hi > t.hi);
        let out = Range::new(r.lo.clamp(t.lo, t.hi), r.hi.clamp(t.lo, t.hi));
        let lit = |k: i128| Val::Lit(k as i64, None);
        match (lo, hi) {
            (false, false) => x,
            (true, false) => {
                let d = self.fresh(out);
                self.bin(BinOp::Max, d, x, lit(t.lo));
                Val::Field(d)
            }
            (false, true) => {
                let d = self.fresh(out);
                self.bin(BinOp::Min, d, x, lit(t.hi));
                Val::Field(d)
            }
            (true, true) => {
                let m = self.fresh(Range::new(t.lo, r.hi));
                self.bin(BinOp::Max, m, x, lit(t.lo));
                let d = self.fresh(out);
                self.bin(BinOp::Min, d, Val::Field(m), lit(t.hi));
                Val::Field(d)
            }
        }
    }

    fn exact(&self, v: Value) -> Range {
        let p: &tcir::Program = &self.a.program;
        let inst = &p.insts[v];
        ranges::exact(p, &self.a.facts.ranges, &inst.op, inst.ty).expect("an operation with an exact range")
    }

    fn inst(&mut self, v: Value) -> Val {
        let p: &tcir::Program = &self.a.program;
        let inst = p.insts[v].clone();
        let rv = self.range(v);
        match inst.op {
            Op::Input(_) | Op::Param(_) | Op::Const(_) => {
                unreachable!("inputs, params and constants are operands")
            }
            Op::Unary(op, a) => self.unary(v, op, a),
            Op::Binary(op, a, b) => self.binary(v, op, a, b),
            Op::Shift(ShiftOp::Shl, a, n) => {
                let d = self.fresh(rv);
                let x = self.val(a);
                self.shl_into(d, x, n as u32);
                Val::Field(d)
            }
            Op::Shift(ShiftOp::Shr, a, n) => {
                let (x, ra) = (self.val(a), self.range(a));
                self.shr(x, ra, n as u32)
            }
            Op::Cmp(op, a, b) => {
                let cond = match op {
                    CmpOp::Lt => Cond::Lt,
                    CmpOp::Le => Cond::Le,
                    CmpOp::Gt => Cond::Gt,
                    CmpOp::Ge => Cond::Ge,
                    CmpOp::Eq => Cond::Eq,
                    CmpOp::Ne => Cond::Ne,
                };
                let (x, y) = (self.val(a), self.val(b));
                let d = self.temp(1, false);
                self.push(Command::Cmp { cond, d, a: x.operand(), b: y.operand() }, &[x, y]);
                Val::Field(d)
            }
            Op::Select(c, a, b) => {
                let (c, x, y) = (self.val(c), self.val(a), self.val(b));
                let d = self.fresh(rv);
                self.push(Command::Mux { d, c: c.operand(), a: x.operand(), b: y.operand() }, &[c, x, y]);
                Val::Field(d)
            }
            Op::Convert(a) => self.convert(v, a),
        }
    }

    fn unary(&mut self, v: Value, op: UnaryOp, a: Value) -> Val {
        let p: &tcir::Program = &self.a.program;
        let ty = p.insts[v].ty;
        let rv = self.range(v);
        let t = |x: Value| p.ty(x);
        let (x, ra) = (self.val(a), self.range(a));
        match op {
            UnaryOp::Neg => {
                let e = self.exact(v);
                let d = self.fresh(e);
                self.bin(BinOp::Sub, d, Val::Lit(0, None), x);
                self.saturate(Val::Field(d), e, ty)
            }
            UnaryOp::Abs => {
                let f = self.field(x, ra);
                if ra.lo >= 0 || !f.signed {
                    return x;
                }
                let flipped = self.temp(f.width, f.signed);
                self.bin(BinOp::Xor, flipped, Val::Field(f), Val::Field(f.sign()));
                let e = self.exact(v);
                let d = self.fresh(e);
                self.bin(BinOp::Sub, d, Val::Field(flipped), Val::Field(f.sign()));
                self.saturate(Val::Field(d), e, ty)
            }
            UnaryOp::Not => {
                let d = self.fresh(rv);
                match ty {
                    Type::Bool => self.bin(BinOp::Xor, d, x, Val::Lit(1, None)),
                    Type::Fixed(f) if !f.signed => self.bin(BinOp::Xor, d, x, Val::Lit(f.max_raw(), None)),
                    Type::Fixed(_) => {
                        let f = self.field(x, ra);
                        self.push(Command::Not { d, a: f }, &[]);
                    }
                }
                Val::Field(d)
            }
            UnaryOp::Sqrt => self.sqrt(x, ra, t(a), ty),
        }
    }

    fn binary(&mut self, v: Value, op: BinaryOp, a: Value, b: Value) -> Val {
        let rv = self.range(v);
        let ty = self.a.program.insts[v].ty;
        let (x, y) = (self.val(a), self.val(b));
        let simple = |op| {
            Some(match op {
                BinaryOp::Min => BinOp::Min,
                BinaryOp::Max => BinOp::Max,
                BinaryOp::And => BinOp::And,
                BinaryOp::Or => BinOp::Or,
                BinaryOp::Xor => BinOp::Xor,
                BinaryOp::AddWrap => BinOp::Add,
                BinaryOp::SubWrap => BinOp::Sub,
                _ => return None,
            })
        };
        if let Some(op) = simple(op) {
            let d = self.fresh(rv);
            self.bin(op, d, x, y);
            return Val::Field(d);
        }
        match op {
            BinaryOp::Add | BinaryOp::Sub => {
                let e = self.exact(v);
                let d = self.fresh(e);
                self.bin(if op == BinaryOp::Add { BinOp::Add } else { BinOp::Sub }, d, x, y);
                self.saturate(Val::Field(d), e, ty)
            }
            BinaryOp::Mul | BinaryOp::MulWrap => self.mul(v, op, a, b),
            BinaryOp::Div => self.div(v, a, b),
            _ => unreachable!("simple binary operations are handled above"),
        }
    }

    /// A product: its exact bits shifted and saturated, or its low bits where it wraps.
    fn mul(&mut self, v: Value, op: BinaryOp, a: Value, b: Value) -> Val {
        let p: &tcir::Program = &self.a.program;
        let ty = p.insts[v].ty;
        let rv = self.range(v);
        let t = |x: Value| p.ty(x);
        let (x, y) = (self.val(a), self.val(b));
        let (ra, rb) = (self.range(a), self.range(b));
        let prod = ranges::product(ra, rb, a == b);
        let s = frac(t(a)) + frac(t(b)) - frac(ty);
        // A literal multiplies best second (its digits are the adds).
        let (x, y, rx) = if matches!(x, Val::Lit(..)) { (y, x, rb) } else { (x, y, ra) };
        let xf = self.field(x, rx);
        if op == BinaryOp::MulWrap {
            // Only the low bits of the product that reach the result.
            let d = self.fresh(rv);
            let keep = (d.width as i32 + s).max(1) as u8;
            let (pw, ps) = shape(prod);
            let pt = self.temp(pw.min(keep), ps);
            self.bin(BinOp::Mul, pt, Val::Field(xf), y);
            if s >= 0 {
                let view = self.shr(Val::Field(pt), prod, s as u32);
                self.copy(d, view);
            } else {
                self.shl_into(d, Val::Field(pt), (-s) as u32);
            }
            return Val::Field(d);
        }
        let pt = self.fresh(prod);
        self.bin(BinOp::Mul, pt, Val::Field(xf), y);
        let e = self.exact(v);
        let scaled = if s >= 0 {
            self.shr(Val::Field(pt), prod, s as u32)
        } else {
            self.shl(Val::Field(pt), prod, (-s) as u32)
        };
        self.saturate(scaled, e, ty)
    }

    fn convert(&mut self, v: Value, a: Value) -> Val {
        let p: &tcir::Program = &self.a.program;
        let ty = p.insts[v].ty;
        let rv = self.range(v);
        let t = |x: Value| p.ty(x);
        let x = self.val(a);
        match (t(a), ty) {
            (_, Type::Bool) => {
                let d = self.temp(1, false);
                let zero = Val::Lit(0, None);
                self.push(Command::Cmp { cond: Cond::Ne, d, a: x.operand(), b: zero.operand() }, &[x, zero]);
                Val::Field(d)
            }
            (Type::Bool, Type::Fixed(f)) => {
                let d = self.fresh(rv);
                let (one, zero) = (Val::Lit(f.one_raw(), None), Val::Lit(0, None));
                let cmd = Command::Mux { d, c: x.operand(), a: one.operand(), b: zero.operand() };
                self.push(cmd, &[x, one, zero]);
                Val::Field(d)
            }
            (Type::Fixed(_), Type::Fixed(_)) => {
                let ra = self.range(a);
                let s = frac(t(a)) - frac(ty);
                let scaled = if s >= 0 { self.shr(x, ra, s as u32) } else { self.shl(x, ra, (-s) as u32) };
                let e = self.exact(v);
                self.saturate(scaled, e, ty)
            }
        }
    }

    /// `c ? −x : x` in a new field of range `r`, `c` one bit.
    fn negated_where(&mut self, c: V, x: V, r: Range) -> V {
        let neg = self.fresh(r);
        self.bin(BinOp::Sub, neg, Val::Lit(0, None), Val::Field(x));
        let d = self.fresh(r);
        let cmd = Command::Mux { d, c: Operand::Field(c), a: Operand::Field(neg), b: Operand::Field(x) };
        self.push(cmd, &[]);
        d
    }

    /// `floor(sqrt(a · 2^(2 Fr − Fa)))`, zero for `a <= 0`, saturated.
    fn sqrt(&mut self, x: Val, ra: Range, ta: Type, tr: Type) -> Val {
        let r = fixed(tr);
        // A type with no positive value (a signed one of one bit): every root saturates to
        // 0, which no field of the root's (at least one bit, saturating to all ones) holds.
        if r.max_raw() == 0 {
            return Val::Lit(0, None);
        }
        let pos = if ra.lo < 0 {
            let d = self.fresh(Range::new(0, ra.hi.max(0)));
            self.bin(BinOp::Max, d, x, Val::Lit(0, None));
            Val::Field(d)
        } else {
            x
        };
        let pr = Range::new(0, ra.hi.max(0));
        let e = 2 * r.frac_bits as i32 - frac(ta);
        let (n, shift, top) = if e >= 0 {
            (pos, e as u8, pr.hi << e)
        } else {
            (self.shr(pos, pr, (-e) as u32), 0, pr.hi >> -e)
        };
        let n = self.field(n, Range::new(0, top));
        let exact = isqrt(top as u128) as i128;
        let w = if exact <= r.max_raw() as i128 {
            shape(Range::new(0, exact)).0
        } else {
            shape(Range::new(0, r.max_raw() as i128)).0
        };
        let root = self.temp(w, false);
        let work = self.temp(Command::sqrt_work_bits(w as usize) as u8, false);
        self.push(Command::Sqrt { r: root, a: n, shift, work }, &[]);
        Val::Field(root)
    }

    /// Floor division through natural numbers: with `a' = a·sign(b)` the quotient is
    /// `Q = N / |b|` for `a' >= 0` and `!Q` for `a' < 0`, where `N = a'` or `!a'` (that is
    /// `−a' − 1`): `!` is a flip by the sign bit. A zero divisor saturates `Q`, which gives
    /// the bounds; `0 / 0` is zero.
    fn div(&mut self, v: Value, a: Value, b: Value) -> Val {
        let p: &tcir::Program = &self.a.program;
        let (ta, tb, tr) = (p.ty(a), p.ty(b), p.ty(v));
        let r = fixed(tr);
        let (ra, rb) = (self.range(a), self.range(b));
        let (x, y) = (self.val(a), self.val(b));
        let xf = self.field(x, ra);
        let yf = self.field(y, rb);
        let mag = |r: Range| Range::new(0, r.hi.max(0).max(-r.lo.min(0)));
        // a' and |b|.
        // A field read as a natural number is one, whatever the range says.
        let rb = if yf.signed { rb } else { Range::new(rb.lo.max(0), rb.hi) };
        let ra = if xf.signed { ra } else { Range::new(ra.lo.max(0), ra.hi) };
        let (a1, ra1, b1) = if rb.lo < 0 {
            let ra1 = Range::new(ra.lo.min(-ra.hi), ra.hi.max(-ra.lo));
            let a1 = self.negated_where(yf.sign(), xf, ra1);
            let b1 = self.negated_where(yf.sign(), yf, mag(rb));
            (a1, ra1, b1)
        } else {
            (xf, ra, yf)
        };
        let rb1 = mag(rb);
        let ra1 = if a1.signed { ra1 } else { Range::new(ra1.lo.max(0), ra1.hi) };
        // N: a' itself, or !a' where a' < 0 (the command flips the bits by a''s sign bit,
        // the shifted-in ones included: then N = !(a'·2^e)).
        let flip = if ra1.lo < 0 { Operand::Field(a1.sign().sub(0, 1, false)) } else { Operand::Lit(0) };
        let rn = if ra1.lo < 0 { Range::new(0, ra1.hi.max(-ra1.lo - 1)) } else { ra1 };
        let e = frac(tb) + frac(tr) - frac(ta);
        let (n, shift, top) = if e >= 0 {
            (a1, e as u8, ((rn.hi + 1) << e) - 1)
        } else {
            let s = (-e) as u32;
            let n = if s < a1.width as u32 {
                a1.sub(s as u8, a1.width - s as u8, a1.signed)
            } else if a1.signed {
                a1.sign()
            } else {
                self.field(Val::Lit(0, None), Range::point(0))
            };
            (n, 0, rn.hi >> s)
        };
        // The quotient's width: what saturation into the type needs, less where the facts
        // bound it.
        let full = (if r.signed { r.width() - 1 } else { r.width() }).max(1) as u8;
        let w = if rb1.lo >= 1 {
            let most = top / rb1.lo;
            if most < (1i128 << full) - 1 {
                shape(Range::new(0, most)).0
            } else {
                full
            }
        } else {
            full
        };
        let q = self.temp(w, false);
        let work = self.temp(Command::div_work_bits(w as usize, b1.width as usize) as u8, false);
        let d = if b1.signed { b1.sub(0, b1.width - 1, false) } else { b1 };
        let d = if d.width == 0 { b1 } else { d };
        self.push(Command::Div { q, n, shift, flip, d, work }, &[]);
        let mut out = Val::Field(q);
        let mut rq = Range::new(0, (1i128 << w) - 1);
        if ra1.lo < 0 {
            rq = Range::new(-(1i128 << w), (1i128 << w) - 1);
            let s = self.fresh(rq);
            self.bin(BinOp::Xor, s, Val::Field(q), Val::Field(a1.sign()));
            out = Val::Field(s);
        }
        if ra.contains(0) && rb.contains(0) {
            let z = self.temp(1, false);
            let zero = Val::Lit(0, None);
            self.push(Command::Cmp { cond: Cond::Eq, d: z, a: Operand::Field(xf), b: Operand::Lit(0) }, &[]);
            let d = self.fresh(rq);
            self.push(
                Command::Mux { d, c: Operand::Field(z), a: zero.operand(), b: out.operand() },
                &[zero, out],
            );
            out = Val::Field(d);
        }
        self.saturate(out, rq, tr)
    }
}
