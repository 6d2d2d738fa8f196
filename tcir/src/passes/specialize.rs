//! Specialization: uniform parameters become constants.
//!
//! Parameters stay parameters through compilation so that a renderer can change one between
//! frames without recompiling. Where a user wants a program fixed to its current values (to
//! let later passes fold them), this explicit step replaces each parameter by a constant.

use crate::entity::{self, EntityRef, SecondaryMap};
use crate::ir::{BinaryOp, Inst, Op, Program, Value};
use crate::types::Type;
use crate::verify::Verified;

/// Replaces every parameter with the constant `values[i]` (the defaults when `None`), and
/// drops the parameter list.
pub fn specialize(program: &Verified, values: Option<&[i64]>) -> Verified {
    let defaults = program.default_params();
    let values = values.unwrap_or(&defaults);
    let mut out = program.program().clone();
    for inst in out.insts.values_mut() {
        if let Op::Param(id) = inst.op {
            inst.op = Op::Const(values[id.index()]);
        }
    }
    out.params.clear();
    out.debug.params = Default::default();
    Verified::by_pass(out)
}

/// The interval around each parameter's value `v` that [`bound_params`] assumes: from 0 to
/// twice `v` (either way round), within the parameter's type. A kernel compiled for these
/// bounds serves every value a user scrubs within a factor of two of where it was.
pub fn param_bounds(program: &Program, values: &[i64]) -> Vec<(i64, i64)> {
    program
        .params
        .values()
        .zip(values)
        .map(|(p, &v)| {
            let t = Type::Fixed(p.ty);
            let (a, b) = (0i64.min(2 * v), 0i64.max(2 * v));
            (a.max(t.min_raw()), b.min(t.max_raw()))
        })
        .collect()
}

/// `program` with each parameter clamped to `bounds[i]` (`lo` at most `hi`, within its type)
/// where it is read: the same outputs wherever every parameter lies within its bounds, and
/// the range analysis and the optimizer know the bounds (a product by a factor of at most
/// 6 needs no saturation check). For a backend that checks the parameters at call time and
/// runs this program's code only where they lie within the bounds.
pub fn bound_params(program: &Verified, bounds: &[(i64, i64)]) -> Verified {
    let mut out: Program = program.program().clone();
    out.insts.clear();
    out.debug = program.debug.carried([]);
    let mut renumbered: SecondaryMap<Value, Value> = SecondaryMap::with_default(Value::from_u32(0));
    for (k, inst) in program.insts.iter() {
        let before = out.insts.next_key();
        let mut inst = inst.clone();
        inst.op.map_args(|a| renumbered[a]);
        let ty = inst.ty;
        let mut push = |op: Op| out.insts.push(Inst { op, ty });
        let v = push(inst.op.clone());
        let v = match inst.op {
            Op::Param(id) => {
                let (lo, hi) = bounds[id.index()];
                let (lo, hi) = (push(Op::Const(lo)), push(Op::Const(hi)));
                let above = push(Op::Binary(BinaryOp::Max, v, lo));
                push(Op::Binary(BinaryOp::Min, above, hi))
            }
            _ => v,
        };
        out.debug.inherit(program.debug.insts[k], entity::range(before, out.insts.next_key()));
        renumbered[k] = v;
    }
    for o in &mut out.outputs {
        o.value = renumbered[o.value];
    }
    Verified::by_pass(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{interp, verify};

    #[test]
    fn bounded_parameters_compute_the_same_within_their_bounds() {
        use crate::random::{self, Rng, Shape};
        for seed in 0..300 {
            let mut rng = Rng::new(seed);
            let p = random::program(&mut rng, Shape { inputs: 2, params: 3, insts: 30, outputs: 2 });
            let defaults = p.default_params();
            let bounds = param_bounds(&p, &defaults);
            for (&(lo, hi), (param, &v)) in bounds.iter().zip(p.params.values().zip(&defaults)) {
                let t = Type::Fixed(param.ty);
                assert!(t.min_raw() <= lo && lo <= hi && hi <= t.max_raw(), "seed {seed}");
                assert!((lo..=hi).contains(&v) && (lo..=hi).contains(&0), "seed {seed}");
            }
            let b = bound_params(&p, &bounds);
            verify::verify(&b).unwrap_or_else(|e| panic!("seed {seed}: {e:?}"));
            let len = 7;
            let cols = random::inputs(&mut rng, &p, len);
            let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
            // Within the bounds (at either end, and the values themselves): the same outputs.
            let lows: Vec<i64> = bounds.iter().map(|b| b.0).collect();
            let highs: Vec<i64> = bounds.iter().map(|b| b.1).collect();
            for params in [&defaults, &lows, &highs] {
                let want = interp::run(&p, params, &refs, len).unwrap();
                assert_eq!(interp::run(&b, params, &refs, len).unwrap(), want, "seed {seed}");
            }
        }
    }
}
