//! The interpreter is exactly the scalar definition: random programs over odd buffer
//! lengths (crossing chunk boundaries) agree with a plain pixel-by-pixel evaluation.

use tcir::interp::{self, InterpError};
use tcir::random::{self, Rng, Shape};
use tcir::{semantics, EntityRef, Program};

/// Evaluates one pixel by walking the instructions: the definition, with no arrangement for
/// speed.
fn eval_pixel(p: &Program, params: &[i64], inputs: &[i64]) -> Vec<i64> {
    let mut vals: Vec<i64> = Vec::with_capacity(p.insts.len());
    for (k, inst) in p.insts.iter() {
        let r = semantics::eval(p, k, |v| vals[v.index()], inputs, params);
        assert!(inst.ty.contains(r), "{r} is outside {} in\n{p}", inst.ty);
        vals.push(r);
    }
    p.outputs.iter().map(|o| vals[o.value.index()]).collect()
}

#[test]
fn interpreter_matches_pixel_by_pixel_definition() {
    for seed in 0..400 {
        let mut rng = Rng::new(seed);
        let p = random::program(&mut rng, Shape { insts: 30, ..Shape::default() });
        let len = [1, 7, 255, 256, 257, 600][seed as usize % 6];
        let cols = random::inputs(&mut rng, &p, len);
        let params = random::params(&mut rng, &p);
        let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
        let out = interp::run(&p, &params, &refs, len).expect("valid buffers");
        for px in 0..len {
            let inputs: Vec<i64> = cols.iter().map(|c| c[px]).collect();
            let want = eval_pixel(&p, &params, &inputs);
            let got: Vec<i64> = out.columns.iter().map(|c| c[px]).collect();
            assert_eq!(got, want, "seed {seed}, pixel {px}\n{p}");
        }
    }
}

fn sample() -> Program {
    tcir::text::parse(
        "program p\n    input x: s7.8\n    param k: u0.8 = 0.5\n    v0: s7.8 = input x\n    \
         v1: u0.8 = param k\n    v2: s7.8 = mul v0, v1\n    output y = v2\nend\n",
    )
    .expect("parses")
}

#[test]
fn interpreter_rejects_bad_buffers() {
    let p = sample();
    let x = [0i64, 1, 2];
    assert_eq!(interp::run(&p, &[128], &[], 3), Err(InterpError::InputCount { expected: 1, given: 0 }));
    assert!(matches!(interp::run(&p, &[128], &[&x[..2]], 3), Err(InterpError::InputLength { .. })));
    assert!(matches!(
        interp::run(&p, &[128], &[&[0, 40000, 0]], 3),
        Err(InterpError::InputRange { pixel: 1, .. })
    ));
    assert!(matches!(interp::run(&p, &[], &[&x], 3), Err(InterpError::ParamCount { .. })));
    assert!(matches!(interp::run(&p, &[256], &[&x], 3), Err(InterpError::ParamRange { .. })));
    let out = interp::run(&p, &[128], &[&[256, -256, 3]], 3).expect("runs");
    assert_eq!(out.get("y"), Some(&[128, -128, 1][..]));
}

#[test]
fn verifier_reports_every_broken_invariant() {
    let bad = |text: &str| -> Vec<String> {
        let p = tcir::text::parse(text).expect("parses");
        tcir::verify::verify(&p).expect_err("invalid").iter().map(|e| e.to_string()).collect()
    };
    let head = "program p\n    input x: s15.16\n    input b: bool\n    v0: s15.16 = input x\n    v1: bool = input b\n";
    let cases = [
        ("    v2: s7.8 = add v0, v0\n", "v2: operands s15.16 and s15.16 must both have the result type s7.8"),
        ("    v2: s15.16 = add v1, v1\n", "v2: operands bool and bool must both have the result type s15.16"),
        ("    v2: bool = add v1, v1\n", "v2: only and, or and xor take bool operands"),
        ("    v2: s15.16 = shl v0, 32\n", "v2: shift by 32 is not below the width 32"),
        ("    v2: s15.16 = cmp.lt v0, v0\n", "v2: a comparison gives bool"),
        (
            "    v2: bool = cmp.lt v1, v1\n",
            "v2: compared values must share one fixed-point type, not bool and bool",
        ),
        ("    v2: s15.16 = select v0, v0, v0\n", "v2: select's condition must be bool, not s15.16"),
        ("    v2: s15.16 = mul v0, v1\n", "v2: mul and div take and give fixed-point values"),
        ("    v2: s15.16 = sqrt v1\n", "v2: sqrt takes and gives fixed-point values"),
        ("    v2: s7.8 = input x\n", "v2: input `x` has type s15.16, not s7.8"),
        ("    v2: bool = neg v1\n", "v2: negation and absolute value need fixed-point values"),
    ];
    for (line, want) in cases {
        let text = format!("{head}{line}    output y = v2\nend\n");
        assert_eq!(bad(&text), [want], "{line}");
    }
    // No outputs, duplicate names.
    let text = "program p\n    input x: s15.16\n    input x: s15.16\n    v0: s15.16 = input x\nend\n";
    assert_eq!(
        bad(text),
        ["input 1: input `x` is declared twice", "program: a program has at least one output"]
    );
}
