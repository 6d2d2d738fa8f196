//! The printer: one verified program (with its facts) as one WGSL compute shader.
//!
//! Every value is a `let` of the type that holds its raw value: `i32` for signed formats,
//! `u32` for unsigned ones (canonical: sign- or zero-extended), `bool` for predicates.
//! Where the facts prove an operation's exact result fits a 32-bit word, it is computed
//! there and clamped (or wrapped) into its type; otherwise the prelude's 64-bit
//! algorithms (`W`, from 32-bit halves) compute it. A conversion never needs them: its
//! saturation bounds are constants, compared before the shift.

use std::fmt::Write;
use tcir::ir::{BinaryOp, CmpOp, Op, ShiftOp, UnaryOp};
use tcir::passes::ranges::{self, Range};
use tcir::{Analyzed, Fixed, Program, Type, Value};

/// The word a value lives in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Repr {
    I32,
    U32,
    Bool,
}

impl Repr {
    fn of(ty: Type) -> Repr {
        match ty {
            Type::Bool => Repr::Bool,
            Type::Fixed(f) if f.signed => Repr::I32,
            Type::Fixed(_) => Repr::U32,
        }
    }

    /// Every value the word holds.
    fn range(self) -> Range {
        match self {
            Repr::I32 => Range::new(i32::MIN as i128, i32::MAX as i128),
            Repr::U32 => Range::new(0, u32::MAX as i128),
            Repr::Bool => Range::new(0, 1),
        }
    }

    /// `v` as a literal of this word.
    fn lit(self, v: i128) -> String {
        match self {
            Repr::I32 if v == i32::MIN as i128 => "bitcast<i32>(0x80000000u)".to_string(),
            Repr::I32 => format!("{v}i"),
            Repr::U32 => format!("{v}u"),
            Repr::Bool => (v != 0).to_string(),
        }
    }

    /// `x`'s 32 bits as a `u32`.
    fn bits(self, x: &str) -> String {
        match self {
            Repr::I32 => format!("bitcast<u32>({x})"),
            Repr::U32 => x.to_string(),
            Repr::Bool => format!("select(0u, 1u, {x})"),
        }
    }
}

/// A `W` literal (the prelude's 64-bit integer).
fn wide(v: i128) -> String {
    let v = v as i64;
    format!("W({}, {}u)", Repr::I32.lit((v >> 32) as i128), v as u32)
}

fn fixed(ty: Type) -> Fixed {
    ty.fixed().unwrap_or(Fixed { signed: false, int_bits: 1, frac_bits: 0 })
}

/// Bits (a `u32` expression) read as a value of `ty` that they are known to hold.
fn from_bits(bits: &str, ty: Type) -> String {
    match Repr::of(ty) {
        Repr::I32 => format!("bitcast<i32>({bits})"),
        Repr::U32 => bits.to_string(),
        Repr::Bool => format!("({bits} != 0u)"),
    }
}

/// Bits (a `u32` expression) wrapped into `ty`: the low `width` bits, sign-extended where
/// signed.
fn wrap_bits(bits: &str, ty: Type) -> String {
    let w = ty.width();
    match Repr::of(ty) {
        Repr::I32 if w == 32 => format!("bitcast<i32>({bits})"),
        Repr::I32 => format!("((bitcast<i32>({bits}) << {s}u) >> {s}u)", s = 32 - w),
        Repr::U32 if w == 32 => bits.to_string(),
        Repr::U32 => format!("({bits} & {}u)", (1u64 << w) - 1),
        Repr::Bool => format!("({bits} != 0u)"),
    }
}

/// `x`, a word of `repr` whose low bits are the result, wrapped into `ty`.
fn wrap_word(x: &str, repr: Repr, ty: Type) -> String {
    if repr == Repr::of(ty) && ty.width() == 32 {
        x.to_string()
    } else {
        wrap_bits(&repr.bits(x), ty)
    }
}

/// `x`, held in `repr` with every value in `range`, saturated into `ty`.
fn clamp_to(x: &str, repr: Repr, range: Range, ty: Type) -> String {
    let t = Range::of_type(ty);
    let (lo, hi) = (t.lo.max(repr.range().lo), t.hi.min(repr.range().hi));
    let mut e = x.to_string();
    if range.lo < lo {
        e = format!("max({e}, {})", repr.lit(lo));
    }
    if range.hi > hi {
        e = format!("min({e}, {})", repr.lit(hi));
    }
    convert_word(&e, repr, Repr::of(ty))
}

/// `x` in another word, its value (which both hold) unchanged.
fn convert_word(x: &str, from: Repr, to: Repr) -> String {
    match (from, to) {
        (Repr::I32, Repr::U32) => format!("bitcast<u32>({x})"),
        (Repr::U32, Repr::I32) => format!("bitcast<i32>({x})"),
        _ => x.to_string(),
    }
}

/// `floor(x / 2^k)` in `x`'s word.
fn shr(x: &str, repr: Repr, k: u32) -> String {
    match (repr, k) {
        (_, 0) => x.to_string(),
        (Repr::I32, k) => format!("({x} >> {}u)", k.min(31)),
        (_, k) if k >= 32 => "0u".to_string(),
        (_, k) => format!("({x} >> {k}u)"),
    }
}

/// `x · 2^k` saturated into `ty`, for `x` in `repr` with values in `range`: compared with
/// the type's bounds divided by `2^k` (rounded inwards) before the shift, so the shifted
/// value always fits.
fn shl_sat(x: &str, repr: Repr, range: Range, k: u32, ty: Type) -> String {
    let t = Range::of_type(ty);
    let hi = t.hi >> k.min(100);
    let lo = -((-t.lo) >> k.min(100));
    let shifted = if k >= 32 || hi == 0 && lo == 0 {
        Repr::of(ty).lit(0)
    } else if k == 0 {
        convert_word(x, repr, Repr::of(ty))
    } else {
        convert_word(&format!("({x} << {k}u)"), repr, Repr::of(ty))
    };
    let out = Repr::of(ty);
    let mut e = shifted;
    if range.lo < lo {
        e = format!("select({e}, {}, {x} < {})", out.lit(t.lo), repr.lit(lo.max(repr.range().lo)));
    }
    if range.hi > hi {
        e = format!("select({e}, {}, {x} > {})", out.lit(t.hi), repr.lit(hi.min(repr.range().hi)));
    }
    e
}

/// One shader: its text and what the host binds.
#[derive(Clone, Debug)]
pub struct Shader {
    pub source: String,
    /// Input columns, output columns and parameters, in the program's order.
    pub inputs: usize,
    pub outputs: usize,
    pub params: usize,
}

/// Pixels a workgroup computes.
pub const WORKGROUP: u32 = 64;

/// Prints `analyzed`'s program as a WGSL compute shader (docs/wgsl.md: the bindings).
pub fn emit(analyzed: &Analyzed) -> Shader {
    let program: &Program = &analyzed.program;
    let mut p = Printer { program, ranges: &analyzed.facts.ranges, body: String::new() };
    for i in 0..program.insts.len() {
        let v = Value(i as u32);
        let e = p.inst(v);
        let _ = writeln!(p.body, "    let {v} = {e};");
    }
    for (k, o) in program.outputs.iter().enumerate() {
        let bits = Repr::of(program.ty(o.value)).bits(&o.value.to_string());
        let _ = writeln!(p.body, "    outputs[{k}u * u.len + px] = {bits};");
    }
    let mut source = String::new();
    let _ = writeln!(source, "// {}: generated by tcasm's WGSL backend.", program.name);
    let helpers = crate::prelude::needed(&p.body);
    if !helpers.is_empty() {
        source.push('\n');
        source.push_str(&helpers);
    }
    let _ = write!(
        source,
        "
struct Uniforms {{
    len: u32,
    stride: u32,
    params: array<vec4<u32>, {params}>,
}}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var<storage, read> inputs: array<u32>;
@group(0) @binding(2) var<storage, read_write> outputs: array<u32>;

@compute @workgroup_size({WORKGROUP})
fn main(@builtin(global_invocation_id) id: vec3<u32>) {{
    let px = id.y * u.stride + id.x;
    if px >= u.len {{
        return;
    }}
{body}}}
",
        params = program.params.len().div_ceil(4).max(1),
        body = p.body,
    );
    Shader {
        source,
        inputs: program.inputs.len(),
        outputs: program.outputs.len(),
        params: program.params.len(),
    }
}

struct Printer<'a> {
    program: &'a Program,
    ranges: &'a ranges::Ranges,
    body: String,
}

impl Printer<'_> {
    fn ty(&self, v: Value) -> Type {
        self.program.ty(v)
    }

    fn repr(&self, v: Value) -> Repr {
        Repr::of(self.ty(v))
    }

    fn range(&self, v: Value) -> Range {
        self.ranges[v]
    }

    /// `v` in the word `to`, where every value of `v` fits it.
    fn as_word(&self, v: Value, to: Repr) -> String {
        convert_word(&v.to_string(), self.repr(v), to)
    }

    /// `v` as a prelude `W`.
    fn widened(&self, v: Value) -> String {
        match self.repr(v) {
            Repr::I32 => format!("w_i({v})"),
            _ => format!("w_u({v})"),
        }
    }

    fn inst(&mut self, v: Value) -> String {
        let inst = &self.program.insts[v.index()];
        let ty = inst.ty;
        match inst.op {
            Op::Input(id) => {
                let bits = format!("inputs[{}u * u.len + px]", id.index());
                from_bits(&bits, ty)
            }
            Op::Param(id) => {
                let k = id.index();
                from_bits(&format!("u.params[{}][{}]", k / 4, k % 4), ty)
            }
            Op::Const(raw) => Repr::of(ty).lit(raw as i128),
            Op::Unary(op, a) => self.unary(op, a, ty),
            Op::Binary(op, a, b) => self.binary(&inst.op, op, a, b, ty),
            Op::Shift(ShiftOp::Shl, a, n) => {
                let bits = format!("({} << {n}u)", self.repr(a).bits(&a.to_string()));
                wrap_bits(&bits, ty)
            }
            Op::Shift(ShiftOp::Shr, a, n) => shr(&a.to_string(), self.repr(a), n as u32),
            Op::Cmp(op, a, b) => {
                let sym = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "==",
                    CmpOp::Ne => "!=",
                };
                format!("{a} {sym} {b}")
            }
            Op::Select(c, a, b) => format!("select({b}, {a}, {c})"),
            Op::Convert(a) => self.convert(a, ty),
        }
    }

    fn unary(&self, op: UnaryOp, a: Value, ty: Type) -> String {
        let (repr, r) = (self.repr(a), self.range(a));
        match (op, repr) {
            (UnaryOp::Not, Repr::Bool) => format!("!{a}"),
            (UnaryOp::Not, _) => wrap_bits(&format!("~{}", repr.bits(&a.to_string())), ty),
            (UnaryOp::Neg, Repr::U32) => "0u".to_string(),
            (UnaryOp::Abs, Repr::U32) => a.to_string(),
            (UnaryOp::Neg | UnaryOp::Abs, _) => {
                let (e, exact) = if op == UnaryOp::Neg {
                    (format!("-{a}"), Range::new(-r.hi, -r.lo))
                } else {
                    (format!("abs({a})"), Range::new(0, r.hi.max(-r.lo).max(0)))
                };
                if exact.hi > i32::MAX as i128 {
                    // Only -(-2^31) leaves the word; it saturates to 2^31 - 1.
                    format!("select({e}, 2147483647i, {a} == {})", Repr::I32.lit(i32::MIN as i128))
                } else {
                    clamp_to(&e, Repr::I32, exact, ty)
                }
            }
            (UnaryOp::Sqrt, _) => self.sqrt(a, ty),
        }
    }

    fn sqrt(&self, a: Value, ty: Type) -> String {
        let (fa, fr) = (fixed(self.ty(a)).frac_bits as i32, fixed(ty).frac_bits as i32);
        let d = 2 * fr - fa;
        let (up, down) = if d >= 0 { (d, 0) } else { (0, -d) };
        let max = Range::of_type(ty).hi;
        let root = format!("sqrt_sat({}, {up}u, {down}u, {max}u)", self.repr(a).bits(&a.to_string()));
        let zero = Repr::of(ty).lit(0);
        format!("select({zero}, {}, {a} > {})", from_bits(&root, ty), self.repr(a).lit(0))
    }

    fn binary(&self, whole: &Op, op: BinaryOp, a: Value, b: Value, ty: Type) -> String {
        let repr = self.repr(a);
        if ty == Type::Bool {
            return match op {
                BinaryOp::And | BinaryOp::Min => format!("({a} & {b})"),
                BinaryOp::Or | BinaryOp::Max => format!("({a} | {b})"),
                BinaryOp::Xor => format!("({a} != {b})"),
                _ => "false".to_string(),
            };
        }
        match op {
            BinaryOp::And => format!("({a} & {b})"),
            BinaryOp::Or => format!("({a} | {b})"),
            BinaryOp::Xor => format!("({a} ^ {b})"),
            BinaryOp::Min => format!("min({a}, {b})"),
            BinaryOp::Max => format!("max({a}, {b})"),
            BinaryOp::AddWrap | BinaryOp::SubWrap => {
                // Words wrap: their low bits are the exact result's.
                let sym = if op == BinaryOp::AddWrap { "+" } else { "-" };
                let sum = format!("({a} {sym} {b})");
                if ranges::fits(self.program, self.ranges, whole, ty) {
                    sum
                } else {
                    wrap_word(&sum, repr, ty)
                }
            }
            BinaryOp::Add | BinaryOp::Sub => {
                let sym = if op == BinaryOp::Add { "+" } else { "-" };
                let exact = ranges::exact(self.program, self.ranges, whole, ty).expect("a sum's range");
                if exact.within(Range::of_type(ty)) {
                    format!("({a} {sym} {b})")
                } else if exact.within(Repr::I32.range())
                    && self.fits_word(a, Repr::I32)
                    && self.fits_word(b, Repr::I32)
                {
                    let e = format!("({} {sym} {})", self.as_word(a, Repr::I32), self.as_word(b, Repr::I32));
                    clamp_to(&e, Repr::I32, exact, ty)
                } else if exact.within(Repr::U32.range()) && repr == Repr::U32 {
                    clamp_to(&format!("({a} {sym} {b})"), Repr::U32, exact, ty)
                } else if Range::of_type(ty) == Repr::I32.range()
                    && repr == Repr::I32
                    && self.repr(b) == Repr::I32
                {
                    let f = if op == BinaryOp::Add { "add_sat" } else { "sub_sat" };
                    format!("{f}({a}, {b})")
                } else {
                    let f = if op == BinaryOp::Add { "w_add" } else { "w_sub" };
                    let w = format!("{f}({}, {})", self.widened(a), self.widened(b));
                    let t = Range::of_type(ty);
                    from_bits(&format!("w_clamp({w}, {}, {})", wide(t.lo), wide(t.hi)), ty)
                }
            }
            BinaryOp::Mul | BinaryOp::MulWrap => self.mul(whole, op == BinaryOp::Mul, a, b, ty),
            BinaryOp::Div => self.div(a, b, ty),
        }
    }

    /// Whether every value of `v` fits the word `w`.
    fn fits_word(&self, v: Value, w: Repr) -> bool {
        self.range(v).within(w.range())
    }

    fn mul(&self, whole: &Op, saturating: bool, a: Value, b: Value, ty: Type) -> String {
        let s = fixed(self.ty(a)).frac_bits as i32 + fixed(self.ty(b)).frac_bits as i32
            - fixed(ty).frac_bits as i32;
        if !saturating && s <= 0 {
            // Only the product's low word reaches a wrapped result: a word's multiply.
            let k = (-s) as u32;
            let (ra, rb) = (self.repr(a), self.repr(b));
            let p = if ra == rb {
                format!("({a} * {b})")
            } else {
                format!("({} * {})", ra.bits(&a.to_string()), rb.bits(&b.to_string()))
            };
            let p_repr = if ra == rb { ra } else { Repr::U32 };
            return match k {
                0 => wrap_word(&p, p_repr, ty),
                k if k >= 32 => Repr::of(ty).lit(0),
                k => wrap_word(&format!("({p} << {k}u)"), p_repr, ty),
            };
        }
        let product = ranges::product(self.range(a), self.range(b), a == b);
        let exact = ranges::exact(self.program, self.ranges, whole, ty).expect("a product's range");
        // The product in one word, where both factors and it fit.
        let word = [Repr::I32, Repr::U32]
            .into_iter()
            .find(|&w| product.within(w.range()) && self.fits_word(a, w) && self.fits_word(b, w));
        if let Some(w) = word {
            let p = format!("({} * {})", self.as_word(a, w), self.as_word(b, w));
            return if s >= 0 {
                let q = shr(&p, w, s as u32);
                if saturating {
                    clamp_to(&q, w, exact, ty)
                } else {
                    wrap_word(&q, w, ty)
                }
            } else {
                shl_sat(&p, w, product, (-s) as u32, ty)
            };
        }
        // The full 64-bit product.
        let (ra, rb) = (self.repr(a), self.repr(b));
        if saturating
            && s >= 0
            && (ra, rb) == (Repr::I32, Repr::I32)
            && Range::of_type(ty) == Repr::I32.range()
        {
            return format!("mul_sat({a}, {b}, {s}u)");
        }
        let mut shift = s;
        let wide_product = match (ra, rb) {
            (Repr::I32, Repr::I32) => format!("w_mul_ii({a}, {b})"),
            (Repr::I32, _) => format!("w_mul_iu({a}, {b})"),
            (_, Repr::I32) => format!("w_mul_iu({b}, {a})"),
            _ if s >= 1 => {
                shift -= 1;
                format!("w_mul_uu_half({a}, {b})")
            }
            _ if saturating => format!("w_mul_uu_sat({a}, {b})"),
            _ => format!("w_mul_uu_bits({a}, {b})"),
        };
        let t = Range::of_type(ty);
        if shift >= 0 {
            let q = if shift > 0 { format!("w_shr({wide_product}, {shift}u)") } else { wide_product };
            if saturating {
                from_bits(&format!("w_clamp({q}, {}, {})", wide(t.lo), wide(t.hi)), ty)
            } else {
                wrap_bits(&format!("{q}.lo"), ty)
            }
        } else {
            // Saturating (a wrapped result with a left shift took a word's multiply).
            let k = (-shift) as u32;
            let hi = t.hi >> k;
            let lo = -((-t.lo) >> k);
            let bits = format!(
                "w_shl_sat({wide_product}, {}u, {}, {}, {}u, {}u)",
                k.min(31),
                wide(lo),
                wide(hi),
                t.lo as i64 as u32,
                t.hi as u32
            );
            from_bits(&bits, ty)
        }
    }

    fn div(&self, a: Value, b: Value, ty: Type) -> String {
        let e = fixed(self.ty(b)).frac_bits as i32 + fixed(ty).frac_bits as i32
            - fixed(self.ty(a)).frac_bits as i32;
        let (up, down) = if e >= 0 { (e, 0) } else { (0, -e) };
        let magnitude = |v: Value| match self.repr(v) {
            Repr::I32 => format!("select(bitcast<u32>({v}), 0u - bitcast<u32>({v}), {v} < 0i)"),
            _ => v.to_string(),
        };
        let negative = |v: Value| match self.repr(v) {
            Repr::I32 => format!("({v} < 0i)"),
            _ => "false".to_string(),
        };
        let t = Range::of_type(ty);
        let out = Repr::of(ty);
        let quotient = format!(
            "div_sat({} != {}, {}, max({}, 1u), {up}u, {down}u, {}u, {}u)",
            negative(a),
            negative(b),
            magnitude(a),
            magnitude(b),
            (-t.lo) as u32,
            t.hi as u32
        );
        let zero_lit = self.repr(b).lit(0);
        let by_zero = format!(
            "select(select({}, {}, {a} < {za}), {}, {a} > {za})",
            out.lit(0),
            out.lit(t.lo),
            out.lit(t.hi),
            za = self.repr(a).lit(0)
        );
        format!("select({}, {by_zero}, {b} == {zero_lit})", from_bits(&quotient, ty))
    }

    fn convert(&self, a: Value, ty: Type) -> String {
        let ta = self.ty(a);
        match (ta, ty) {
            (Type::Bool, Type::Bool) => a.to_string(),
            (_, Type::Bool) => format!("{a} != {}", self.repr(a).lit(0)),
            (Type::Bool, Type::Fixed(r)) => {
                format!("select({}, {}, {a})", Repr::of(ty).lit(0), Repr::of(ty).lit(r.one_raw() as i128))
            }
            (Type::Fixed(fa), Type::Fixed(fr)) => {
                let d = fr.frac_bits as i32 - fa.frac_bits as i32;
                let (repr, r) = (self.repr(a), self.range(a));
                if d >= 0 {
                    shl_sat(&a.to_string(), repr, r, d as u32, ty)
                } else {
                    let k = (-d) as u32;
                    let shifted = Range::new(r.lo >> k, r.hi >> k);
                    clamp_to(&shr(&a.to_string(), repr, k), repr, shifted, ty)
                }
            }
        }
    }
}
