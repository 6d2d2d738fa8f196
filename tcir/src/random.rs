//! A generator of random well-typed programs and inputs, for property and differential
//! tests: every primitive operation, random formats from 1 to 32 bits, and values biased
//! towards the edges of their ranges, where fixed-point arithmetic goes wrong.

use crate::ir::{BinaryOp, Builder, CmpOp, Program, ShiftOp, UnaryOp, Value};
use crate::types::{Fixed, Type};
use crate::verify::Verified;

/// SplitMix64: a small, fast, well-distributed generator. Tests need reproducible streams
/// from a seed, nothing more.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform integer in `0..n` (`n > 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// A uniform integer in `lo..=hi`.
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        let span = (hi as i128 - lo as i128 + 1) as u128;
        (lo as i128 + (self.next_u64() as u128 % span) as i128) as i64
    }

    pub fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
}

/// A random fixed-point format.
pub fn fixed(rng: &mut Rng) -> Fixed {
    let signed = rng.chance(60);
    let width = if rng.chance(40) { 32 } else { rng.range(1, 32) as u32 };
    let bits = width - signed as u32;
    let frac = rng.range(0, bits as i64) as u8;
    Fixed { signed, int_bits: bits as u8 - frac, frac_bits: frac }
}

/// A random raw value of `ty`, often at an edge of its range.
pub fn raw(rng: &mut Rng, ty: Type) -> i64 {
    let (lo, hi) = (ty.min_raw(), ty.max_raw());
    match rng.below(10) {
        0 => lo,
        1 => hi,
        2 => 0.clamp(lo, hi),
        3 => (-1).clamp(lo, hi),
        4 => 1.clamp(lo, hi),
        5 => match ty {
            Type::Fixed(f) => f.one_raw(),
            Type::Bool => 1,
        },
        _ => rng.range(lo, hi),
    }
}

/// Columns of random input values for `program`, `len` pixels each.
pub fn inputs(rng: &mut Rng, program: &Program, len: usize) -> Vec<Vec<i64>> {
    program.inputs.values().map(|i| (0..len).map(|_| raw(rng, i.ty)).collect()).collect()
}

/// Random parameter values for `program`.
pub fn params(rng: &mut Rng, program: &Program) -> Vec<i64> {
    program.params.values().map(|p| raw(rng, Type::Fixed(p.ty))).collect()
}

/// How large a generated program is.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub inputs: usize,
    pub params: usize,
    pub insts: usize,
    pub outputs: usize,
}

impl Default for Shape {
    fn default() -> Shape {
        Shape { inputs: 3, params: 2, insts: 24, outputs: 3 }
    }
}

struct Gen<'a> {
    rng: &'a mut Rng,
    b: Builder,
    /// Whether steps may also build the T-code library's generators and operators.
    library: bool,
}

impl Gen<'_> {
    fn pick(&mut self, pred: impl Fn(Type) -> bool) -> Option<Value> {
        let found: Vec<Value> = self.b.program.insts.keys().filter(|&v| pred(self.b.ty(v))).collect();
        (!found.is_empty()).then(|| found[self.rng.below(found.len() as u64) as usize])
    }

    fn any(&mut self) -> Value {
        match self.pick(|_| true) {
            Some(v) => v,
            None => {
                let f = fixed(self.rng);
                let r = raw(self.rng, Type::Fixed(f));
                self.b.constant(Type::Fixed(f), r)
            }
        }
    }

    /// A value of exactly `ty`: an existing one, or a conversion of any.
    fn of_type(&mut self, ty: Type) -> Value {
        if self.rng.chance(70) {
            if let Some(v) = self.pick(|t| t == ty) {
                return v;
            }
        }
        if self.rng.chance(20) {
            let r = raw(self.rng, ty);
            return self.b.constant(ty, r);
        }
        let src = self.any();
        self.b.convert(src, ty)
    }

    fn fixed_value(&mut self) -> Value {
        match self.pick(|t| t.fixed().is_some()) {
            Some(v) if self.rng.chance(85) => v,
            _ => {
                let f = fixed(self.rng);
                self.of_type(Type::Fixed(f))
            }
        }
    }

    /// A value of narrower range than its type: a mask, a clamp or a shift, as generated
    /// texture code makes them (so range analysis and what depends on it get exercised).
    fn narrowed(&mut self) {
        let a = self.fixed_value();
        let ty = self.b.ty(a);
        let f = ty.fixed().expect("a fixed-point value");
        match self.rng.below(3) {
            0 => {
                // Low bits kept (a fraction), or cleared (a floor: a multiple of 2^bits).
                let bits = self.rng.below(f.width() as u64) as u32;
                let low = (1i64 << bits) - 1;
                let mask = if self.rng.chance(50) { low.min(f.max_raw()) } else { f.wrap(!low as i128) };
                let m = self.b.constant(ty, mask);
                self.b.binary(BinaryOp::And, a, m);
            }
            1 => {
                let (x, y) = (raw(self.rng, ty), raw(self.rng, ty));
                let (lo, hi) = (self.b.constant(ty, x.min(y)), self.b.constant(ty, x.max(y)));
                let m = self.b.binary(BinaryOp::Max, a, lo);
                self.b.binary(BinaryOp::Min, m, hi);
            }
            _ => {
                let n = self.rng.below(f.width() as u64) as u8;
                self.b.shift(ShiftOp::Shr, a, n);
            }
        }
    }

    /// One of the T-code library's generators or operators, on s15.16 operands (as the
    /// front end lowers them), with small counts.
    fn library_op(&mut self) {
        let d = Type::DEFAULT;
        let mut v = || self.of_type(d);
        let (x, y, z, w) = (v(), v(), v(), v());
        let count = 1 + self.rng.below(3) as u32;
        match self.rng.below(13) {
            0 => self.b.floor(x),
            1 => self.b.frac(x),
            2 => self.b.sin_turns(x),
            3 => self.b.noise2(x, y),
            4 => self.b.noise3(x, y, z),
            5 => {
                let duty = self.of_type(d);
                self.b.swave(x, y, z, w, duty)
            }
            6 => self.b.lerp(x, y, z),
            7 => self.b.clamp(x, y, z),
            8 => self.b.cells(x, y),
            9 => self.b.sines(x, y, count, z, w),
            10 => self.b.julia(x, y, z, w, 2 * count),
            11 => {
                let octaves = crate::library::Octaves { count, freq: z, gain: w };
                let third = self.rng.chance(50).then_some(y);
                self.b.fnoise(x, y, third, w, octaves)
            }
            _ => {
                // A spline takes four knots at least, a table two (as the front end checks).
                let spline = self.rng.chance(50);
                let n = if spline { 4 } else { 2 } + self.rng.below(4) as usize;
                let knots: Vec<Value> = (0..n).map(|_| self.of_type(d)).collect();
                if spline {
                    self.b.spline(x, &knots)
                } else {
                    self.b.table(x, &knots)
                }
            }
        };
    }

    fn step(&mut self) {
        if self.library && self.rng.chance(12) {
            return self.library_op();
        }
        let rng_op = self.rng.below(14);
        match rng_op {
            12 | 13 => self.narrowed(),
            0 => {
                let ty = if self.rng.chance(15) { Type::Bool } else { Type::Fixed(fixed(self.rng)) };
                let r = raw(self.rng, ty);
                self.b.constant(ty, r);
            }
            1 => {
                let op = UnaryOp::ALL[self.rng.below(UnaryOp::ALL.len() as u64) as usize];
                match op {
                    UnaryOp::Sqrt => {
                        let a = self.fixed_value();
                        let ty = Type::Fixed(fixed(self.rng));
                        self.b.sqrt(a, ty);
                    }
                    UnaryOp::Not if self.rng.chance(40) => {
                        let a = self.of_type(Type::Bool);
                        self.b.unary(op, a);
                    }
                    _ => {
                        let a = self.fixed_value();
                        self.b.unary(op, a);
                    }
                }
            }
            2..=5 => {
                let op = BinaryOp::ALL[self.rng.below(BinaryOp::ALL.len() as u64) as usize];
                match op {
                    BinaryOp::Mul | BinaryOp::MulWrap | BinaryOp::Div => {
                        let a = self.fixed_value();
                        let b = self.fixed_value();
                        let ty = Type::Fixed(fixed(self.rng));
                        self.b.binary_to(op, a, b, ty);
                    }
                    BinaryOp::And | BinaryOp::Or | BinaryOp::Xor if self.rng.chance(40) => {
                        let a = self.of_type(Type::Bool);
                        let b = self.of_type(Type::Bool);
                        self.b.binary(op, a, b);
                    }
                    _ => {
                        let a = self.fixed_value();
                        let b = self.of_type(self.b.ty(a));
                        self.b.binary(op, a, b);
                    }
                }
            }
            6 => {
                let a = self.fixed_value();
                let n = self.rng.below(self.b.ty(a).width() as u64) as u8;
                let op = if self.rng.chance(50) { ShiftOp::Shl } else { ShiftOp::Shr };
                self.b.shift(op, a, n);
            }
            7 | 8 => {
                let op = CmpOp::ALL[self.rng.below(CmpOp::ALL.len() as u64) as usize];
                let a = self.fixed_value();
                let b = self.of_type(self.b.ty(a));
                self.b.cmp(op, a, b);
            }
            9 | 10 => {
                let c = self.of_type(Type::Bool);
                let a = self.any();
                let b = self.of_type(self.b.ty(a));
                self.b.select(c, a, b);
            }
            _ => {
                let a = self.any();
                let ty = if self.rng.chance(10) { Type::Bool } else { Type::Fixed(fixed(self.rng)) };
                self.b.convert(a, ty);
            }
        }
    }
}

/// A random well-typed program, verified.
pub fn program(rng: &mut Rng, shape: Shape) -> Verified {
    generate(rng, shape, false)
}

/// A random program that also uses the T-code library's generators and operators (noise,
/// waves, sines, Julia, cells, splines, tables, ...) as the front end lowers them, among
/// the primitives: what reaches every T-code's lowering.
pub fn texture_program(rng: &mut Rng, shape: Shape) -> Verified {
    generate(rng, shape, true)
}

fn generate(rng: &mut Rng, shape: Shape, library: bool) -> Verified {
    let name = format!("random{}", rng.below(1_000_000));
    let mut g = Gen { rng, b: Builder::new(name), library };
    for i in 0..shape.inputs {
        let ty = if g.rng.chance(10) { Type::Bool } else { Type::Fixed(fixed(g.rng)) };
        let id = g.b.declare_input(&format!("in{i}"), ty);
        g.b.input(id);
    }
    for i in 0..shape.params {
        let f = fixed(g.rng);
        let default = raw(g.rng, Type::Fixed(f));
        let id = g.b.declare_param(&format!("p{i}"), f, default);
        g.b.param(id);
    }
    while g.b.program.insts.len() < shape.inputs + shape.params + shape.insts {
        g.step();
    }
    let n = g.b.program.insts.len() as u64;
    for i in 0..shape.outputs.max(1) {
        // Favour late values, which depend on more of the program.
        let back = g.rng.below(n.min(8)) as usize;
        let v = g.b.program.insts.keys().nth_back(back).expect("a program has instructions");
        g.b.output(&format!("out{i}"), v);
    }
    let p = g.b.finish();
    Verified::new(p).unwrap_or_else(|e| panic!("the generator built an invalid program: {e:?}"))
}
