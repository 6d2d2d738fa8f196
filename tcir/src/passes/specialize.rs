//! Specialization: uniform parameters become constants.
//!
//! Parameters stay parameters through compilation so that a renderer can change one between
//! frames without recompiling. Where a user wants a program fixed to its current values (to
//! let later passes fold them), this explicit step replaces each parameter by a constant.

use crate::ir::{Op, Program};

/// Replaces every parameter with the constant `values[i]` (the defaults when `None`), and
/// drops the parameter list.
pub fn specialize(program: &Program, values: Option<&[i64]>) -> Program {
    let defaults = program.default_params();
    let values = values.unwrap_or(&defaults);
    let mut out = program.clone();
    for inst in &mut out.insts {
        if let Op::Param(id) = inst.op {
            inst.op = Op::Const(values[id.0 as usize]);
        }
    }
    out.params.clear();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{interp, text, verify};

    #[test]
    fn specialized_program_computes_the_same() {
        let p = text::parse(
            "program p\n    input x: s15.16\n    param k: s15.16 = 2.5\n    v0: s15.16 = input x\n    \
             v1: s15.16 = param k\n    v2: s15.16 = mul v0, v1\n    output y = v2\nend\n",
        )
        .unwrap();
        let s = specialize(&p, Some(&[3 << 16]));
        verify::verify(&s).unwrap();
        assert!(s.params.is_empty());
        let xs: Vec<i64> = (-5..5).map(|i| i << 15).collect();
        let a = interp::run(&p, &[3 << 16], &[&xs], xs.len()).unwrap();
        let b = interp::run(&s, &[], &[&xs], xs.len()).unwrap();
        assert_eq!(a, b);
    }
}
