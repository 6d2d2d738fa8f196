//! The exact bits of every core T-code at its edges: zero, negative values, the extremes of
//! the default format, overflow and saturation, and D = 0 for swave.

const ONE: i64 = 1 << 16;
const MAX: i64 = i32::MAX as i64;
const MIN: i64 = i32::MIN as i64;

/// Compiles `src` and runs it on pixels whose inputs are given by name (raw s15.16; absent
/// inputs are zero). Returns the D_Red column.
fn run(src: &str, inputs: &[(&str, &[i64])]) -> Vec<i64> {
    run_output(src, inputs, "D_Red")
}

fn run_output(src: &str, inputs: &[(&str, &[i64])], output: &str) -> Vec<i64> {
    let c = tcasm::compile_str("test.tc", src, &[]);
    let Some(p) = c.program else { panic!("does not compile:\n{}", c.rendered()) };
    let len = inputs.first().map(|(_, c)| c.len()).unwrap_or(1);
    let columns: Vec<Vec<i64>> = p
        .inputs
        .values()
        .map(|i| match inputs.iter().find(|(n, _)| *n == i.name) {
            Some((_, c)) => c.to_vec(),
            None => vec![if i.name.starts_with("I_") { ONE } else { 0 }; len],
        })
        .collect();
    let refs: Vec<&[i64]> = columns.iter().map(|c| c.as_slice()).collect();
    let out = tcir::interp::run(&p, &p.default_params(), &refs, len).expect("runs");
    out.get(output).unwrap_or_else(|| panic!("{output} is not written")).to_vec()
}

#[test]
fn copy_and_set() {
    assert_eq!(run("copy D_Red, U", &[("U", &[0, -1, MAX, MIN])]), [0, -1, MAX, MIN]);
    // Literals round to the nearest raw value, ties away from zero.
    assert_eq!(run("set D_Red; 0.1", &[]), [6554]);
    assert_eq!(run("set D_Red; -0.1", &[]), [-6554]);
    assert_eq!(run("set D_Red; 32767.99999", &[]), [MAX]);
    assert_eq!(run("set D_Red; -32768", &[]), [MIN]);
    assert_eq!(run("set D_Red; 0.00000762939453125", &[]), [1]); // exactly half a step
}

#[test]
fn add_and_sub_saturate() {
    let u = [0, ONE, MAX, MIN, -ONE];
    let v = [0, -ONE, 1, -1, -ONE];
    assert_eq!(run("add D_Red, U, V", &[("U", &u), ("V", &v)]), [0, 0, MAX, MIN, -2 * ONE]);
    assert_eq!(run("sub D_Red, U, V", &[("U", &u), ("V", &v)]), [0, 2 * ONE, MAX - 1, MIN + 1, 0]);
    assert_eq!(run("sub D_Red, U; 1", &[("U", &[MIN, 0])]), [MIN, -ONE]);
    assert_eq!(run("add D_Red, U; 0.5", &[("U", &[MAX, -ONE])]), [MAX, -ONE / 2]);
}

#[test]
fn mul_rounds_down_and_saturates() {
    let u = [ONE / 2, 1, -1, MAX, MIN, MIN, -3 * ONE, 0];
    let v = [ONE / 2, 1, 1, MAX, MAX, MIN, 2 * ONE, MIN];
    assert_eq!(run("mul D_Red, U, V", &[("U", &u), ("V", &v)]), [ONE / 4, 0, -1, MAX, MIN, MAX, -6 * ONE, 0]);
    assert_eq!(run("mul D_Red, U; -1", &[("U", &[MIN, MAX, 5])]), [MAX, -MAX, -5]);
}

#[test]
fn div_rounds_down_and_saturates_at_zero() {
    let u = [ONE, -ONE, 5, -5, 0, MAX, MIN];
    let v = [3 * ONE, 3 * ONE, 0, 0, 0, 1, -ONE];
    assert_eq!(run("div D_Red, U, V", &[("U", &u), ("V", &v)]), [21845, -21846, MAX, MIN, 0, MAX, MAX]);
    assert_eq!(run("div D_Red, U; 0.5", &[("U", &[ONE, MAX])]), [2 * ONE, MAX]);
}

#[test]
fn min_max_abs_neg() {
    let u = [0, -1, MAX, MIN];
    let v = [1, -2, MIN, MAX];
    assert_eq!(run("min D_Red, U, V", &[("U", &u), ("V", &v)]), [0, -2, MIN, MIN]);
    assert_eq!(run("max D_Red, U, V", &[("U", &u), ("V", &v)]), [1, -1, MAX, MAX]);
    assert_eq!(run("max D_Red, U; 0", &[("U", &u)]), [0, 0, MAX, 0]);
    assert_eq!(run("abs D_Red, U", &[("U", &u)]), [0, 1, MAX, MAX]);
    assert_eq!(run("neg D_Red, U", &[("U", &u)]), [0, 1, -MAX, MAX]);
}

#[test]
fn scale_and_clamp_and_lerp() {
    assert_eq!(run("scale D_Red, U; 2", &[("U", &[ONE, -ONE, MAX])]), [2 * ONE, -2 * ONE, MAX]);
    assert_eq!(run("scale D_Red, U; 2, 0.5", &[("U", &[ONE, MIN])]), [5 * ONE / 2, MIN + ONE / 2]);
    assert_eq!(run("clamp D_Red, U; 0, 1", &[("U", &[-1, ONE / 3, 2 * ONE, MAX])]), [0, ONE / 3, ONE, ONE]);
    assert_eq!(
        run("clamp D_Red, U, V, D", &[("U", &[5, 5, 5]), ("V", &[0, 6, 0]), ("D", &[10, 10, 4])]),
        [5, 6, 4]
    );
    // lerp DEST, T; A, B = A + (B - A) * T.
    assert_eq!(
        run("lerp D_Red, U; 1, 3", &[("U", &[0, ONE / 2, ONE, 2 * ONE])]),
        [ONE, 2 * ONE, 3 * ONE, 5 * ONE]
    );
    assert_eq!(run("lerp D_Red, U, V, D", &[("U", &[ONE / 4]), ("V", &[0]), ("D", &[4 * ONE])]), [ONE]);
}

#[test]
fn sqrt_rounds_down() {
    let u = [4 * ONE, ONE / 4, 2 * ONE, -ONE, 0, MAX, 1, MIN];
    assert_eq!(run("sqrt D_Red, U", &[("U", &u)]), [2 * ONE, ONE / 2, 92681, 0, 0, 11863283, 256, 0]);
}

#[test]
fn comparisons_give_one_or_zero() {
    let u = [0, 1, -1, MAX];
    let v = [0, 0, 0, MIN];
    let cases = [
        ("lt", [0, 0, ONE, 0]),
        ("le", [ONE, 0, ONE, 0]),
        ("gt", [0, ONE, 0, ONE]),
        ("ge", [ONE, ONE, 0, ONE]),
        ("eq", [ONE, 0, 0, 0]),
        ("ne", [0, ONE, ONE, ONE]),
    ];
    for (op, want) in cases {
        assert_eq!(run(&format!("{op} D_Red, U, V"), &[("U", &u), ("V", &v)]), want, "{op}");
    }
    assert_eq!(run("lt D_Red, U; 0.5", &[("U", &[0, ONE])]), [ONE, 0]);
}

#[test]
fn conditionals_disable_pixels() {
    let src = "if_lt U; 0.5\n set D_Red; 1\nelse\n set D_Red; 0.25\nendif";
    assert_eq!(run(src, &[("U", &[0, ONE / 2 - 1, ONE / 2, ONE])]), [ONE, ONE, ONE / 4, ONE / 4]);
    // An output written under a condition keeps its default elsewhere (D_Red: I_Red).
    let src = "if_ge U, V\n set D_Red; 0\nendif";
    assert_eq!(run(src, &[("U", &[0, 1, 2]), ("V", &[1, 1, 1]), ("I_Red", &[7, 8, 9])]), [7, 0, 0]);
    // Nested conditionals: only pixels enabled by both write.
    let src = "set D_Red; 0\nif_gt U; 0\n if_gt V; 0\n  set D_Red; 1\n else\n  set D_Red; 2\n endif\nendif";
    assert_eq!(run(src, &[("U", &[1, 1, 0, 0]), ("V", &[1, 0, 1, 0])]), [ONE, 2 * ONE, 0, 0]);
    // Every comparison form.
    for (op, want) in
        [("if_le", [ONE, ONE, 0]), ("if_eq", [0, ONE, 0]), ("if_ne", [ONE, 0, ONE]), ("if_gt", [0, 0, ONE])]
    {
        let src = format!("set D_Red; 0\n{op} U; 1\n set D_Red; 1\nendif");
        assert_eq!(run(&src, &[("U", &[0, ONE, 2 * ONE])]), want, "{op}");
    }
    // A scratch register first written under a condition holds zero where disabled.
    let src = "if_gt U; 0\n set R; 3\nendif\ncopy D_Red, R";
    assert_eq!(run(src, &[("U", &[ONE, 0])]), [3 * ONE, 0]);
}

#[test]
fn swave_point_samples_at_zero_width() {
    // Duty 0.5, frequency 1, phase 0: high on [0, 0.5) of each period.
    let src = "swave D_Red, U, D; 0, 1, 0.5";
    let u = [0, ONE / 2 - 1, ONE / 2, ONE - 1, ONE, -1, -ONE / 2 - 1];
    assert_eq!(run(src, &[("U", &u)]), [ONE, ONE, 0, 0, ONE, 0, ONE]);
    // Phase shifts the wave by a fraction of a period.
    assert_eq!(run("swave D_Red, U, D; 0.5, 1, 0.5", &[("U", &[0, ONE / 2])]), [0, ONE]);
    // Duty cycles at and past their ends.
    assert_eq!(run("swave D_Red, U, D; 0, 1, 0", &[("U", &[0, ONE / 2])]), [0, 0]);
    assert_eq!(run("swave D_Red, U, D; 0, 1, 1", &[("U", &[0, ONE - 1])]), [ONE, ONE]);
    assert_eq!(run("swave D_Red, U, D; 0, 1, 2", &[("U", &[ONE / 2])]), [ONE]);
    assert_eq!(run("swave D_Red, U, D; 0, 1, -1", &[("U", &[0])]), [0]);
}

#[test]
fn swave_box_filters_over_width() {
    let src = "swave D_Red, U, D; 0, 1, 0.5";
    // A box of half a period centred in the high half is all high; centred on an edge,
    // half high.
    assert_eq!(run(src, &[("U", &[ONE / 4, ONE / 2, 0]), ("D", &[ONE / 2; 3])]), [ONE, ONE / 2, ONE / 2]);
    // A box of whole periods gives exactly the duty cycle, wherever it lies.
    let u = [0, 12345, -98765, 1000 * ONE];
    assert_eq!(run(src, &[("U", &u), ("D", &[ONE; 4])]), [ONE / 2; 4]);
    assert_eq!(run(src, &[("U", &u), ("D", &[3 * ONE; 4])]), [ONE / 2; 4]);
    // A negative width filters as its magnitude; a huge one is capped and near the mean.
    assert_eq!(run(src, &[("U", &[ONE / 4]), ("D", &[-ONE / 2])]), [ONE]);
    let wide = run(src, &[("U", &[ONE / 3]), ("D", &[MAX])]);
    assert!((wide[0] - ONE / 2).abs() <= ONE / 1024, "{wide:?}");
    // The smallest width still filters: one raw step.
    assert_eq!(run(src, &[("U", &[ONE / 2]), ("D", &[1])]), [0]);
    assert_eq!(run(src, &[("U", &[ONE / 2 - 1]), ("D", &[1])]), [ONE]);
    // Duty 0.25 at frequency 4: a box of one texture unit covers four periods.
    assert_eq!(run("swave D_Red, U, D; 0, 4, 0.25", &[("U", &[777]), ("D", &[ONE])]), [ONE / 4]);
}

#[test]
fn outputs_and_defaults() {
    // Output registers read before they are written hold their defaults.
    assert_eq!(run_output("copy D_Red, Opacity", &[], "D_Red"), [ONE]);
    assert_eq!(run_output("copy D_Red, Sharpness", &[], "D_Red"), [16 * ONE]);
    assert_eq!(run_output("copy Opacity, D_Green", &[("I_Green", &[5])], "Opacity"), [5]);
    assert_eq!(run_output("copy P_X, N_Y", &[("N_Y", &[-3])], "P_X"), [-3]);
}

#[test]
fn floor_frac_sin_cos() {
    let u = [0, ONE / 2, -1, -ONE - ONE / 4, 5 * ONE + 7];
    assert_eq!(run("floor D_Red, U", &[("U", &u)]), [0, 0, -ONE, -2 * ONE, 5 * ONE]);
    assert_eq!(run("frac D_Red, U", &[("U", &u)]), [0, ONE / 2, ONE - 1, 3 * ONE / 4, 7]);
    let s = run("sin D_Red, U", &[("U", &[0, ONE / 2])]);
    assert_eq!(s, [0, 0]);
    // cos x = sin(x + 1/4), bit for bit.
    let x = [0, 12345, -40000, 3 * ONE + 1];
    let shifted: Vec<i64> = x.iter().map(|v| v + ONE / 4).collect();
    assert_eq!(run("cos D_Red, U", &[("U", &x)]), run("sin D_Red, U", &[("U", &shifted)]));
}

#[test]
fn counts_are_compile_time_whole_numbers() {
    let bad = |src: &str| tcasm::compile_str("t.tc", src, &[]).rendered();
    let e = bad("param n = 4\nfnoise D_Red, U, V, D; n, 1, 0.5");
    assert!(e.contains("the number of octaves must be known when compiling"), "{e}");
    let e = bad("fnoise D_Red, U, V, D; 2.5, 1, 0.5");
    assert!(e.contains("bad number of octaves"), "{e}");
    let e = bad("julia D_Red, U, V; 0, 0, 100");
    assert!(e.contains("expected a whole number from 1 to 64"), "{e}");
    // A const and a number in place both work, and make no parameter.
    let c = tcasm::compile_str(
        "t.tc",
        "const n = 3\nfnoise D_Red, U, V, D; n, 1, 0.5\nsines D_Green, U, V; 2, 1, 0.5",
        &[],
    );
    let p = c.program.expect("compiles");
    assert!(p.params.values().all(|q| !q.name.starts_with("L2C23") && q.name != "n"), "{:?}", p.params);
}

#[test]
fn colour_tables_and_splines() {
    let e =
        tcasm::compile_str("t.tc", "ctable R, G, B, U; 1, 2, 3, 4, 5, 6, 7\ncopy D_Red, R", &[]).rendered();
    assert!(e.contains("a colour table needs whole RGB entries"), "{e}");
    // Entries at the ends, exactly; each channel its own column of the table.
    let src = "ctable D_Red, D_Green, D_Blue, U; 0, 0.5, 1, 1, 0.25, 0";
    let u = [0, ONE, -ONE, ONE / 2];
    assert_eq!(run_output(src, &[("U", &u)], "D_Red"), [0, ONE, 0, ONE / 2]);
    assert_eq!(run_output(src, &[("U", &u)], "D_Green"), [ONE / 2, ONE / 4, ONE / 2, 3 * ONE / 8]);
    assert_eq!(run_output(src, &[("U", &u)], "D_Blue"), [ONE, 0, ONE, ONE / 2]);
    // The antialiased table at zero width is the plain one.
    let a = "actable D_Red, D_Green, D_Blue, U, V; 0, 0.5, 1, 1, 0.25, 0";
    assert_eq!(
        run_output(a, &[("U", &u), ("V", &[0; 4])], "D_Green"),
        [ONE / 2, ONE / 4, ONE / 2, 3 * ONE / 8]
    );
    // Catmull-Rom through 0, 1, 2, 3: a straight line from 1 to 2.
    let sp = "spline D_Red, U; 0, 1, 2, 3";
    assert_eq!(run(sp, &[("U", &[0, ONE / 2, ONE, 2 * ONE])]), [ONE, 3 * ONE / 2, 2 * ONE, 2 * ONE]);
}
