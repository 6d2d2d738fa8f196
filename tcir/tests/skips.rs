//! The skip analysis is sound: on random programs and inputs, for every condition and both
//! polarities, each pixel where the condition holds gets its outputs' exact bits when the
//! jump is taken: the instructions up to the condition run, the carried values take what
//! the analysis says they equal, execution resumes at the landing, and no skipped value
//! that was not carried is ever read.

use tcir::interp;
use tcir::passes::skips::{self, Analysis, Known};
use tcir::random::{self, Rng, Shape};
use tcir::{semantics, EntityRef, Op, Program, Type, Value};

/// One pixel's values, computed instruction by instruction from `from`, reading operands
/// from `vals` (a `None` operand is a skipped value: reading it is the bug to catch).
fn eval_from(p: &Program, vals: &mut [Option<i64>], from: usize, to: usize, inputs: &[i64], params: &[i64]) {
    for k in from..to {
        let get = |v: Value| vals[v.index()].unwrap_or_else(|| panic!("v{k} reads skipped {v}\n{p}"));
        vals[k] = Some(semantics::eval(p, Value::from_u32(k as u32), get, inputs, params));
    }
}

/// A pixel's outputs where the jump of `skip` is taken.
fn with_jump(p: &Program, skip: &skips::Skip, varying: &[bool], inputs: &[i64], params: &[i64]) -> Vec<i64> {
    let n = p.insts.len();
    let mut all = vec![None; n];
    eval_from(p, &mut all, 0, n, inputs, params);
    // Everything up to the condition has run; uniform values are computed before any
    // pixel, and inputs read where needed, whatever is skipped. The rest is unknown until
    // computed, but for the carried values.
    let c = skip.cond.index();
    let read = |k: usize| k <= c || !varying[k] || matches!(p.insts[Value::new(k)].op, Op::Input(_));
    let mut out: Vec<Option<i64>> = (0..n).map(|k| all[k].filter(|_| read(k))).collect();
    for &(v, known) in &skip.carried {
        out[v.index()] = Some(match known {
            Known::Value(x) => out[x.index()].expect("known values are computed before the condition"),
            Known::Const(raw) => raw,
            // Any value will do: an extreme one, to catch a reader that does depend on it.
            Known::Any => match p.ty(v) {
                Type::Bool => 1,
                Type::Fixed(f) => f.min_raw(),
            },
        });
    }
    eval_from(p, &mut out, skip.resume, n, inputs, params);
    p.outputs
        .iter()
        .map(|o| out[o.value.index()].unwrap_or_else(|| panic!("output {} skipped", o.name)))
        .collect()
}

#[test]
fn every_jump_keeps_the_outputs_of_every_pixel_where_its_condition_holds() {
    let (mut tried, mut jumped, mut long, mut carried_any) = (0, 0, 0, 0);
    for seed in 0..6000 {
        let mut rng = Rng::new(seed ^ 0x5c19);
        let p =
            random::program(&mut rng, Shape { insts: [20, 50, 90][seed as usize % 3], ..Shape::default() });
        let p = if seed % 2 == 0 { tcir::passes::optimize(&p) } else { p };
        let analysis = Analysis::new(&p);
        let varying = analysis.varying().as_slice().to_vec();
        let len = 24;
        let cols = random::inputs(&mut rng, &p, len);
        let params = random::params(&mut rng, &p);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let expected = interp::run(&p, &params, &refs, len).expect("valid buffers");
        for (v, inst) in p.insts.iter() {
            let k = v.index();
            if inst.ty != Type::Bool || !varying[k] {
                continue;
            }
            for when in [false, true] {
                let skip = analysis.skip(v, when);
                tried += 1;
                if skip.skipped > 0 {
                    jumped += 1;
                }
                if skip.skipped >= 8 {
                    long += 1;
                }
                if skip.carried.iter().any(|c| c.1 == Known::Any) {
                    carried_any += 1;
                }
                for px in 0..len {
                    let inputs: Vec<i64> = cols.iter().map(|c| c[px]).collect();
                    let mut all = vec![None; p.insts.len()];
                    eval_from(&p, &mut all, 0, k + 1, &inputs, &params);
                    if all[k] != Some(when as i64) {
                        continue;
                    }
                    let got = with_jump(&p, &skip, &varying, &inputs, &params);
                    let want: Vec<i64> = expected.columns.iter().map(|c| c[px]).collect();
                    assert_eq!(got, want, "seed {seed}, v{k} = {when}, pixel {px}: {skip:?}\n{p}");
                }
            }
        }
    }
    // The random programs give the analysis real work: most conditions allow some jump.
    assert!(jumped * 2 > tried && long * 10 > tried, "{jumped} jumps, {long} long, of {tried} tries");
    // And jumps over select arms that the condition decides against, which carry them as
    // any value.
    assert!(carried_any * 50 > tried, "{carried_any} jumps carry any value, of {tried} tries");
}
