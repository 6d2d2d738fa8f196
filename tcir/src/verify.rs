//! The verifier: checks every invariant stated on [`Program`].
//!
//! Passes and backends trust a verified program; they never re-check it.

use crate::ir::{BinaryOp, Op, Program, UnaryOp, Value};
use crate::types::Type;
use std::collections::HashSet;
use std::fmt;

/// Where in a program a verifier error lies.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    Program,
    Input(usize),
    Param(usize),
    Inst(Value),
    Output(usize),
}

/// One broken invariant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VerifyError {
    pub location: Location,
    pub message: String,
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.location {
            Location::Program => write!(f, "program: {}", self.message),
            Location::Input(i) => write!(f, "input {i}: {}", self.message),
            Location::Param(i) => write!(f, "param {i}: {}", self.message),
            Location::Inst(v) => write!(f, "{v}: {}", self.message),
            Location::Output(i) => write!(f, "output {i}: {}", self.message),
        }
    }
}

impl std::error::Error for VerifyError {}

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
    let mut err = |location: Location, message: String| errors.push(VerifyError { location, message });

    let mut names = HashSet::new();
    for (i, input) in program.inputs.iter().enumerate() {
        if !names.insert(&input.name) {
            err(Location::Input(i), format!("input `{}` is declared twice", input.name));
        }
    }
    let mut names = HashSet::new();
    for (i, p) in program.params.iter().enumerate() {
        if !names.insert(&p.name) {
            err(Location::Param(i), format!("param `{}` is declared twice", p.name));
        }
        if !p.ty.contains(p.default) {
            err(Location::Param(i), format!("default {} is out of range for {}", p.default, p.ty));
        }
    }

    for (i, inst) in program.insts.iter().enumerate() {
        let here = Value(i as u32);
        let loc = || Location::Inst(here);
        let args = inst.op.args();
        if let Some(a) = args.iter().find(|a| a.index() >= i) {
            err(loc(), format!("operand {a} is not defined before its use"));
            continue;
        }
        let ty = |v: Value| program.ty(v);
        let is_fixed = |t: Type| t.fixed().is_some();
        let problem: Option<String> = match inst.op {
            Op::Input(id) => match program.inputs.get(id.index()) {
                None => Some(format!("input #{} does not exist", id.0)),
                Some(input) if input.ty != inst.ty => {
                    Some(format!("input `{}` has type {}, not {}", input.name, input.ty, inst.ty))
                }
                Some(_) => None,
            },
            Op::Param(id) => match program.params.get(id.index()) {
                None => Some(format!("param #{} does not exist", id.0)),
                Some(p) if Type::Fixed(p.ty) != inst.ty => {
                    Some(format!("param `{}` has type {}, not {}", p.name, p.ty, inst.ty))
                }
                Some(_) => None,
            },
            Op::Const(raw) => {
                (!inst.ty.contains(raw)).then(|| format!("constant {raw} is out of range for {}", inst.ty))
            }
            Op::Unary(UnaryOp::Sqrt, a) => (!is_fixed(ty(a)) || !is_fixed(inst.ty))
                .then(|| "sqrt takes and gives fixed-point values".to_string()),
            Op::Unary(op, a) => {
                if ty(a) != inst.ty {
                    Some(format!("{op:?} of {} cannot give {}", ty(a), inst.ty).to_lowercase())
                } else if op != UnaryOp::Not && !is_fixed(inst.ty) {
                    Some("negation and absolute value need fixed-point values".to_string())
                } else {
                    None
                }
            }
            Op::Binary(op, a, b) => match op {
                BinaryOp::Mul | BinaryOp::MulWrap | BinaryOp::Div => {
                    (!is_fixed(ty(a)) || !is_fixed(ty(b)) || !is_fixed(inst.ty))
                        .then(|| "mul and div take and give fixed-point values".to_string())
                }
                _ => {
                    if ty(a) != inst.ty || ty(b) != inst.ty {
                        Some(format!(
                            "operands {} and {} must both have the result type {}",
                            ty(a),
                            ty(b),
                            inst.ty
                        ))
                    } else if inst.ty == Type::Bool
                        && !matches!(op, BinaryOp::And | BinaryOp::Or | BinaryOp::Xor)
                    {
                        Some("only and, or and xor take bool operands".to_string())
                    } else {
                        None
                    }
                }
            },
            Op::Shift(_, a, n) => {
                if ty(a) != inst.ty || !is_fixed(inst.ty) {
                    Some("a shift keeps its operand's fixed-point type".to_string())
                } else if n as u32 >= inst.ty.width() {
                    Some(format!("shift by {n} is not below the width {}", inst.ty.width()))
                } else {
                    None
                }
            }
            Op::Cmp(_, a, b) => {
                if inst.ty != Type::Bool {
                    Some("a comparison gives bool".to_string())
                } else if ty(a) != ty(b) || !is_fixed(ty(a)) {
                    Some(format!(
                        "compared values must share one fixed-point type, not {} and {}",
                        ty(a),
                        ty(b)
                    ))
                } else {
                    None
                }
            }
            Op::Select(c, a, b) => {
                if ty(c) != Type::Bool {
                    Some(format!("select's condition must be bool, not {}", ty(c)))
                } else if ty(a) != inst.ty || ty(b) != inst.ty {
                    Some(format!("select's arms {} and {} must have its type {}", ty(a), ty(b), inst.ty))
                } else {
                    None
                }
            }
            Op::Convert(_) => None,
        };
        if let Some(m) = problem {
            err(loc(), m);
        }
    }

    let mut names = HashSet::new();
    for (i, o) in program.outputs.iter().enumerate() {
        if !names.insert(&o.name) {
            err(Location::Output(i), format!("output `{}` is given twice", o.name));
        }
        if o.value.index() >= program.insts.len() {
            err(Location::Output(i), format!("value {} does not exist", o.value));
        }
    }
    if program.outputs.is_empty() {
        err(Location::Program, "a program has at least one output".to_string());
    }

    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}
