//! The program representation: one straight-line block of SSA values.

use crate::debug::DebugInfo;
use crate::entity::PrimaryMap;
use crate::entity_impl;
use crate::types::{Fixed, Type};

/// An SSA value: the result of the instruction with this key in [`Program::insts`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Value(u32);
entity_impl!(Value, "v");

/// A key of [`Program::inputs`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InputId(u32);
entity_impl!(InputId);

/// A key of [`Program::params`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(u32);
entity_impl!(ParamId);

/// A per-pixel input register.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Input {
    pub name: String,
    pub ty: Type,
}

/// A uniform parameter: one value for all pixels, changed between frames without
/// recompiling. `default` is the raw value the source gave it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Param {
    pub name: String,
    pub ty: Fixed,
    pub default: i64,
}

/// A per-pixel result register.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Output {
    pub name: String,
    pub value: Value,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    /// Negation, saturating.
    Neg,
    /// Absolute value, saturating.
    Abs,
    /// Bitwise complement within the width; logical not on `bool`.
    Not,
    /// Square root, rounded down; negative operands give zero. The result type may differ.
    Sqrt,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    /// Sum, saturating. Operands and result share one type.
    Add,
    /// Difference, saturating.
    Sub,
    /// Sum, wrapping modulo 2^width.
    AddWrap,
    /// Difference, wrapping.
    SubWrap,
    /// Product of any two fixed-point types, rounded down to the result's fraction bits,
    /// saturating.
    Mul,
    /// Product as [`BinaryOp::Mul`], wrapping.
    MulWrap,
    /// Quotient of any two fixed-point types, rounded down, saturating.
    Div,
    Min,
    Max,
    And,
    Or,
    Xor,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShiftOp {
    /// Shift left by a constant, wrapping.
    Shl,
    /// Shift right by a constant: arithmetic when signed, so it rounds down.
    Shr,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// What an instruction computes. Operands are earlier values.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Op {
    Input(InputId),
    Param(ParamId),
    /// A constant raw value of the instruction's type.
    Const(i64),
    Unary(UnaryOp, Value),
    Binary(BinaryOp, Value, Value),
    Shift(ShiftOp, Value, u8),
    /// Compares two values of one fixed-point type, giving a `bool`.
    Cmp(CmpOp, Value, Value),
    /// `Select(c, a, b)` is `a` where `c` holds, else `b`.
    Select(Value, Value, Value),
    /// Changes format: rounds down to the result's fraction bits and saturates. A `bool`
    /// converts to one or zero.
    Convert(Value),
}

impl Op {
    /// The values this instruction reads.
    pub fn args(&self) -> Vec<Value> {
        match *self {
            Op::Input(_) | Op::Param(_) | Op::Const(_) => vec![],
            Op::Unary(_, a) | Op::Shift(_, a, _) | Op::Convert(a) => vec![a],
            Op::Binary(_, a, b) | Op::Cmp(_, a, b) => vec![a, b],
            Op::Select(c, a, b) => vec![c, a, b],
        }
    }

    /// Rewrites each operand through `f`.
    pub fn map_args(&mut self, mut f: impl FnMut(Value) -> Value) {
        match self {
            Op::Input(_) | Op::Param(_) | Op::Const(_) => {}
            Op::Unary(_, a) | Op::Shift(_, a, _) | Op::Convert(a) => *a = f(*a),
            Op::Binary(_, a, b) | Op::Cmp(_, a, b) => {
                *a = f(*a);
                *b = f(*b);
            }
            Op::Select(c, a, b) => {
                *c = f(*c);
                *a = f(*a);
                *b = f(*b);
            }
        }
    }
}

/// One instruction: its operation and the type of the value it defines.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Inst {
    pub op: Op,
    pub ty: Type,
}

/// A texture program.
///
/// Invariants (checked by [`crate::verify`]): every operand names an earlier instruction;
/// operand and result types follow each operation's rule; constants, parameter defaults and
/// shift amounts are in range; input, parameter and output names are unique.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Program {
    pub name: String,
    pub inputs: PrimaryMap<InputId, Input>,
    pub params: PrimaryMap<ParamId, Param>,
    pub insts: PrimaryMap<Value, Inst>,
    pub outputs: Vec<Output>,
    /// Where each instruction and parameter came from in the source (empty where there was
    /// no source). Passes carry it; nothing in the program's meaning depends on it.
    pub debug: DebugInfo,
}

impl Program {
    pub fn new(name: impl Into<String>) -> Program {
        Program { name: name.into(), ..Program::default() }
    }

    /// The type of a value.
    pub fn ty(&self, v: Value) -> Type {
        self.insts[v].ty
    }

    pub fn input_id(&self, name: &str) -> Option<InputId> {
        self.inputs.iter().find(|(_, i)| i.name == name).map(|(id, _)| id)
    }

    pub fn param_id(&self, name: &str) -> Option<ParamId> {
        self.params.iter().find(|(_, p)| p.name == name).map(|(id, _)| id)
    }

    pub fn output(&self, name: &str) -> Option<&Output> {
        self.outputs.iter().find(|o| o.name == name)
    }

    /// The parameters' default raw values, in order.
    pub fn default_params(&self) -> Vec<i64> {
        self.params.values().map(|p| p.default).collect()
    }
}

/// Appends instructions to a program, deriving result types where an operation's rule fixes
/// them. It does not check types: run [`crate::verify`] on the result.
#[derive(Debug)]
pub struct Builder {
    pub program: Program,
    /// Constants already built, so each (type, value) is defined once.
    consts: std::collections::HashMap<(Type, i64), Value>,
}

impl Builder {
    pub fn new(name: impl Into<String>) -> Builder {
        Builder { program: Program::new(name), consts: Default::default() }
    }

    pub fn finish(self) -> Program {
        self.program
    }

    pub fn push(&mut self, op: Op, ty: Type) -> Value {
        self.program.insts.push(Inst { op, ty })
    }

    pub fn ty(&self, v: Value) -> Type {
        self.program.ty(v)
    }

    /// Declares an input (once per name) and returns its id.
    pub fn declare_input(&mut self, name: &str, ty: Type) -> InputId {
        if let Some(id) = self.program.input_id(name) {
            return id;
        }
        self.program.inputs.push(Input { name: name.to_string(), ty })
    }

    /// Declares a uniform parameter (once per name) and returns its id.
    pub fn declare_param(&mut self, name: &str, ty: Fixed, default: i64) -> ParamId {
        if let Some(id) = self.program.param_id(name) {
            return id;
        }
        self.program.params.push(Param { name: name.to_string(), ty, default })
    }

    pub fn input(&mut self, id: InputId) -> Value {
        let ty = self.program.inputs[id].ty;
        self.push(Op::Input(id), ty)
    }

    pub fn param(&mut self, id: ParamId) -> Value {
        let ty = self.program.params[id].ty;
        self.push(Op::Param(id), Type::Fixed(ty))
    }

    /// The constant `raw` of `ty`, defined once however often it is asked for.
    pub fn constant(&mut self, ty: Type, raw: i64) -> Value {
        if let Some(&v) = self.consts.get(&(ty, raw)) {
            return v;
        }
        let v = self.push(Op::Const(raw), ty);
        self.consts.insert((ty, raw), v);
        v
    }

    /// The constant `n` (an integer) in `ty`, saturated.
    pub fn int_const(&mut self, ty: Fixed, n: i64) -> Value {
        self.constant(Type::Fixed(ty), ty.saturate((n as i128) << ty.frac_bits))
    }

    pub fn unary(&mut self, op: UnaryOp, a: Value) -> Value {
        let ty = self.ty(a);
        self.push(Op::Unary(op, a), ty)
    }

    pub fn sqrt(&mut self, a: Value, ty: Type) -> Value {
        self.push(Op::Unary(UnaryOp::Sqrt, a), ty)
    }

    /// A binary operation whose result has the first operand's type.
    pub fn binary(&mut self, op: BinaryOp, a: Value, b: Value) -> Value {
        let ty = self.ty(a);
        self.push(Op::Binary(op, a, b), ty)
    }

    /// A binary operation with an explicit result type (`mul`, `div`).
    pub fn binary_to(&mut self, op: BinaryOp, a: Value, b: Value, ty: Type) -> Value {
        self.push(Op::Binary(op, a, b), ty)
    }

    pub fn shift(&mut self, op: ShiftOp, a: Value, n: u8) -> Value {
        let ty = self.ty(a);
        self.push(Op::Shift(op, a, n), ty)
    }

    pub fn cmp(&mut self, op: CmpOp, a: Value, b: Value) -> Value {
        self.push(Op::Cmp(op, a, b), Type::Bool)
    }

    pub fn select(&mut self, c: Value, a: Value, b: Value) -> Value {
        let ty = self.ty(a);
        self.push(Op::Select(c, a, b), ty)
    }

    pub fn convert(&mut self, a: Value, ty: Type) -> Value {
        self.push(Op::Convert(a), ty)
    }

    pub fn output(&mut self, name: &str, value: Value) {
        match self.program.outputs.iter_mut().find(|o| o.name == name) {
            Some(o) => o.value = value,
            None => self.program.outputs.push(Output { name: name.to_string(), value }),
        }
    }
}
