//! The hand-written Rust competitors compute exactly their T-code programs' bits.

use tcasm::driver::competitors::{self, CheckerParams, StripesParams};
use tcir::random::Rng;
use tcir::EntityRef;

fn columns(p: &tcir::Program, len: usize, seed: u64) -> Vec<Vec<i64>> {
    let mut rng = Rng::new(seed);
    p.inputs
        .values()
        .map(|i| {
            (0..len)
                .map(|_| match (i.name.as_str(), rng.below(10)) {
                    ("D", 0) => 0,
                    ("D", _) => rng.range(0, 1 << 16),
                    (_, 0) => tcir::random::raw(&mut rng, tcir::Type::DEFAULT),
                    _ => rng.range(-20 << 16, 20 << 16),
                })
                .collect()
        })
        .collect()
}

fn lanes(c: &[i64]) -> Vec<i32> {
    c.iter().map(|&v| v as i32).collect()
}

fn param(p: &tcir::Program, name: &str) -> i32 {
    p.params[p.param_id(name).unwrap_or_else(|| panic!("no param {name}"))].default as i32
}

fn input<'a>(p: &tcir::Program, cols: &'a [Vec<i64>], name: &str) -> &'a [i64] {
    &cols[p.input_id(name).unwrap_or_else(|| panic!("no input {name}")).index()]
}

fn interp(p: &tcir::Program, cols: &[Vec<i64>], output: &str) -> Vec<i32> {
    let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
    let out = tcir::interp::run(p, &p.default_params(), &refs, cols[0].len()).expect("runs");
    lanes(out.get(output).expect("an output"))
}

#[test]
fn checker_matches_the_interpreter() {
    let p = tcasm_tests::compile_stdlib("checker.tc");
    let cols = columns(&p, 20_000, 1);
    let params = CheckerParams {
        phase: param(&p, "swave_params.0"),
        freq: param(&p, "swave_params.1"),
        duty: param(&p, "swave_params.2"),
    };
    let (u, v, d) =
        (lanes(input(&p, &cols, "U")), lanes(input(&p, &cols, "V")), lanes(input(&p, &cols, "D")));
    let mut out = vec![0; u.len()];
    competitors::checker(&u, &v, &d, params, &mut out);
    assert_eq!(out, interp(&p, &cols, "D_Red"));
}

#[test]
fn stripes_matches_the_interpreter() {
    let p = tcasm_tests::compile_stdlib("stripes.tc");
    let cols = columns(&p, 20_000, 2);
    let params = StripesParams {
        phase: param(&p, "phase"),
        freq: param(&p, "freq"),
        duty: param(&p, "duty"),
        dark: [param(&p, "dark.0"), param(&p, "dark.1"), param(&p, "dark.2")],
        light: [param(&p, "light.0"), param(&p, "light.1"), param(&p, "light.2")],
    };
    let (u, d) = (lanes(input(&p, &cols, "U")), lanes(input(&p, &cols, "D")));
    let (mut r, mut g, mut b) = (vec![0; u.len()], vec![0; u.len()], vec![0; u.len()]);
    competitors::stripes(&u, &d, params, [&mut r, &mut g, &mut b]);
    assert_eq!(r, interp(&p, &cols, "D_Red"));
    assert_eq!(g, interp(&p, &cols, "D_Green"));
    assert_eq!(b, interp(&p, &cols, "D_Blue"));
}

#[test]
fn noise_matches_the_interpreter() {
    let p = tcasm_tests::compile_stdlib("noise.tc");
    let cols = columns(&p, 20_000, 3);
    let (u, v, d) =
        (lanes(input(&p, &cols, "U")), lanes(input(&p, &cols, "V")), lanes(input(&p, &cols, "D")));
    let mut out = vec![0; u.len()];
    competitors::noise(&u, &v, &d, &mut out);
    assert_eq!(out, interp(&p, &cols, "D_Red"));
}
