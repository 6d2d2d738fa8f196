//! The verifier: checks every invariant stated on [`Program`].
//!
//! Passes and backends trust a verified program; they never re-check it.

use crate::ir::{BinaryOp, InputId, Inst, Op, ParamId, Program, UnaryOp, Value};
use crate::types::{Fixed, Type};
use std::collections::HashSet;
use std::fmt;

/// One broken invariant, with where it lies and what the program says there.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum VerifyError {
    #[error("input {}: input `{name}` is declared twice", input.as_u32())]
    DuplicateInput { input: InputId, name: String },
    #[error("param {}: param `{name}` is declared twice", param.as_u32())]
    DuplicateParam { param: ParamId, name: String },
    #[error("param {}: default {default} is out of range for {ty}", param.as_u32())]
    DefaultOutOfRange { param: ParamId, default: i64, ty: Fixed },
    #[error("{inst}: operand {operand} is not defined before its use")]
    UndefinedOperand { inst: Value, operand: Value },
    #[error("{inst}: input #{} does not exist", input.as_u32())]
    NoSuchInput { inst: Value, input: InputId },
    #[error("{inst}: param #{} does not exist", param.as_u32())]
    NoSuchParam { inst: Value, param: ParamId },
    #[error("{inst}: input `{name}` has type {declared}, not {ty}")]
    InputType { inst: Value, name: String, declared: Type, ty: Type },
    #[error("{inst}: param `{name}` has type {declared}, not {ty}")]
    ParamType { inst: Value, name: String, declared: Fixed, ty: Type },
    #[error("{inst}: constant {raw} is out of range for {ty}")]
    ConstOutOfRange { inst: Value, raw: i64, ty: Type },
    /// An operation's operands or result break its typing rule (`found` is the operands'
    /// types, then the result's).
    #[error("{inst}: {}", rule.describe(found))]
    Types { inst: Value, rule: TypeRule, found: Vec<Type> },
    #[error("{inst}: shift by {amount} is not below the width {width}")]
    ShiftTooFar { inst: Value, amount: u8, width: u32 },
    #[error("output {output}: output `{name}` is given twice")]
    DuplicateOutput { output: usize, name: String },
    #[error("output {output}: value {value} does not exist")]
    NoSuchValue { output: usize, value: Value },
    #[error("program: a program has at least one output")]
    NoOutputs,
}

/// The typing rule of an operation (the list in [`crate`]'s documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TypeRule {
    /// `sqrt` takes and gives fixed-point values.
    SqrtFixed,
    /// `neg`, `abs` and `not` keep their operand's type.
    UnarySameType(UnaryOp),
    /// `neg` and `abs` need fixed-point values.
    NegAbsFixed,
    /// `mul` and `div` take and give fixed-point values.
    MulDivFixed,
    /// The other binary operations keep one type for operands and result.
    BinarySameType,
    /// Only `and`, `or` and `xor` take `bool`s.
    BoolLogic,
    /// A shift keeps its operand's fixed-point type.
    ShiftFixed,
    /// A comparison gives a `bool`.
    CmpGivesBool,
    /// Compared values share one fixed-point type.
    CmpSameFixed,
    /// A select's condition is a `bool`.
    SelectCondition,
    /// A select's arms have its type.
    SelectArms,
}

impl TypeRule {
    /// What broke, given the operands' types then the result's.
    fn describe(self, found: &[Type]) -> String {
        let t = |i: usize| found.get(i).map_or_else(|| "?".to_string(), |t| t.to_string());
        match self {
            TypeRule::SqrtFixed => "sqrt takes and gives fixed-point values".to_string(),
            TypeRule::UnarySameType(op) => format!("{op:?} of {} cannot give {}", t(0), t(1)).to_lowercase(),
            TypeRule::NegAbsFixed => "negation and absolute value need fixed-point values".to_string(),
            TypeRule::MulDivFixed => "mul and div take and give fixed-point values".to_string(),
            TypeRule::BinarySameType => {
                format!("operands {} and {} must both have the result type {}", t(0), t(1), t(2))
            }
            TypeRule::BoolLogic => "only and, or and xor take bool operands".to_string(),
            TypeRule::ShiftFixed => "a shift keeps its operand's fixed-point type".to_string(),
            TypeRule::CmpGivesBool => "a comparison gives bool".to_string(),
            TypeRule::CmpSameFixed => {
                format!("compared values must share one fixed-point type, not {} and {}", t(0), t(1))
            }
            TypeRule::SelectCondition => format!("select's condition must be bool, not {}", t(0)),
            TypeRule::SelectArms => {
                format!("select's arms {} and {} must have its type {}", t(1), t(2), t(3))
            }
        }
    }
}

/// A program that has passed [`verify`]. Only the verifier makes one from a plain
/// [`Program`], and the passes make one from another, so a function that takes a
/// `Verified` knows every invariant holds and checks none of them again. It reads as the
/// program it holds.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Verified(Program);

impl Verified {
    /// Verifies `program` and wraps it; returns every error found otherwise.
    pub fn new(program: Program) -> Result<Verified, Vec<VerifyError>> {
        verify(&program)?;
        Ok(Verified(program))
    }

    /// A program a pass built from a verified one. Passes keep every invariant (the tests
    /// verify what each returns); this is their way back into the type.
    pub(crate) fn by_pass(program: Program) -> Verified {
        Verified(program)
    }

    pub fn program(&self) -> &Program {
        &self.0
    }

    pub fn into_program(self) -> Program {
        self.0
    }
}

impl fmt::Display for Verified {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl std::ops::Deref for Verified {
    type Target = Program;
    fn deref(&self) -> &Program {
        &self.0
    }
}

/// Checks `program`, returning every error found.
pub fn verify(program: &Program) -> Result<(), Vec<VerifyError>> {
    let mut errors = Vec::new();
    let mut names = HashSet::new();
    for (input, i) in program.inputs.iter() {
        if !names.insert(&i.name) {
            errors.push(VerifyError::DuplicateInput { input, name: i.name.clone() });
        }
    }
    let mut names = HashSet::new();
    for (param, p) in program.params.iter() {
        if !names.insert(&p.name) {
            errors.push(VerifyError::DuplicateParam { param, name: p.name.clone() });
        }
        if !p.ty.contains(p.default) {
            errors.push(VerifyError::DefaultOutOfRange { param, default: p.default, ty: p.ty });
        }
    }
    for (inst, i) in program.insts.iter() {
        if let Some(&operand) = i.op.args().iter().find(|&&a| a >= inst) {
            errors.push(VerifyError::UndefinedOperand { inst, operand });
        } else if let Some(e) = check_inst(program, inst, i) {
            errors.push(e);
        }
    }
    let mut names = HashSet::new();
    for (output, o) in program.outputs.iter().enumerate() {
        if !names.insert(&o.name) {
            errors.push(VerifyError::DuplicateOutput { output, name: o.name.clone() });
        }
        if !program.insts.is_valid(o.value) {
            errors.push(VerifyError::NoSuchValue { output, value: o.value });
        }
    }
    if program.outputs.is_empty() {
        errors.push(VerifyError::NoOutputs);
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// The first rule instruction `inst` (whose operands are defined) breaks.
fn check_inst(program: &Program, inst: Value, i: &Inst) -> Option<VerifyError> {
    let ty = |v: Value| program.ty(v);
    let is_fixed = |t: Type| t.fixed().is_some();
    let broken = |rule: TypeRule, operands: &[Value]| {
        let found = operands.iter().map(|&v| ty(v)).chain([i.ty]).collect();
        Some(VerifyError::Types { inst, rule, found })
    };
    match i.op {
        Op::Input(input) => match program.inputs.get(input) {
            None => Some(VerifyError::NoSuchInput { inst, input }),
            Some(d) if d.ty != i.ty => {
                Some(VerifyError::InputType { inst, name: d.name.clone(), declared: d.ty, ty: i.ty })
            }
            Some(_) => None,
        },
        Op::Param(param) => match program.params.get(param) {
            None => Some(VerifyError::NoSuchParam { inst, param }),
            Some(d) if Type::Fixed(d.ty) != i.ty => {
                Some(VerifyError::ParamType { inst, name: d.name.clone(), declared: d.ty, ty: i.ty })
            }
            Some(_) => None,
        },
        Op::Const(raw) => {
            (!i.ty.contains(raw)).then_some(VerifyError::ConstOutOfRange { inst, raw, ty: i.ty })
        }
        Op::Unary(UnaryOp::Sqrt, a) => {
            if !is_fixed(ty(a)) || !is_fixed(i.ty) {
                broken(TypeRule::SqrtFixed, &[a])
            } else {
                None
            }
        }
        Op::Unary(op, a) => {
            if ty(a) != i.ty {
                broken(TypeRule::UnarySameType(op), &[a])
            } else if op != UnaryOp::Not && !is_fixed(i.ty) {
                broken(TypeRule::NegAbsFixed, &[a])
            } else {
                None
            }
        }
        Op::Binary(BinaryOp::Mul | BinaryOp::MulWrap | BinaryOp::Div, a, b) => {
            if !is_fixed(ty(a)) || !is_fixed(ty(b)) || !is_fixed(i.ty) {
                broken(TypeRule::MulDivFixed, &[a, b])
            } else {
                None
            }
        }
        Op::Binary(op, a, b) => {
            if ty(a) != i.ty || ty(b) != i.ty {
                broken(TypeRule::BinarySameType, &[a, b])
            } else if i.ty == Type::Bool && !matches!(op, BinaryOp::And | BinaryOp::Or | BinaryOp::Xor) {
                broken(TypeRule::BoolLogic, &[a, b])
            } else {
                None
            }
        }
        Op::Shift(_, a, amount) => {
            if ty(a) != i.ty || !is_fixed(i.ty) {
                broken(TypeRule::ShiftFixed, &[a])
            } else if amount as u32 >= i.ty.width() {
                Some(VerifyError::ShiftTooFar { inst, amount, width: i.ty.width() })
            } else {
                None
            }
        }
        Op::Cmp(_, a, b) => {
            if i.ty != Type::Bool {
                broken(TypeRule::CmpGivesBool, &[a, b])
            } else if ty(a) != ty(b) || !is_fixed(ty(a)) {
                broken(TypeRule::CmpSameFixed, &[a, b])
            } else {
                None
            }
        }
        Op::Select(c, a, b) => {
            if ty(c) != Type::Bool {
                broken(TypeRule::SelectCondition, &[c, a, b])
            } else if ty(a) != i.ty || ty(b) != i.ty {
                broken(TypeRule::SelectArms, &[c, a, b])
            } else {
                None
            }
        }
        Op::Convert(_) => None,
    }
}
