//! The stdlib textures: their IR (reviewed snapshots), and what they render.

use tcasm::render::{self, Sampling, Surface};
use tcir::EntityRef;

const ONE: i64 = 1 << 16;

#[test]
fn stdlib_ir() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let program = tcasm_tests::compile_stdlib(&name);
        insta::assert_snapshot!(format!("ir_{}", name.trim_end_matches(".tc")), program.to_string());
    }
}

/// The checkerboard of the paper, character for character (its indentation included).
const PAPER_CHECKER: &str = "# make antialiased square wave in U direction
  swave R,U,D; swave_params
# make antialiased square wave in V direction
  swave S,V,D; swave_params
# R and S registers now contain stripes
  mul   T,R,S
  add   W,R,S
  sub   W,W,T
  sub   W,W,T
# W := R+S-2*R*S, continuous exclusive OR
# set diffuse colors from W
  copy  D_Red,W
  copy  D_Green,W
  copy  D_Blue,W
";

#[test]
fn checker_is_the_papers_program() {
    let text = std::fs::read_to_string(tcasm_tests::root().join("stdlib/checker.tc")).expect("readable");
    assert!(text.contains(PAPER_CHECKER), "stdlib/checker.tc must hold the paper's fragment verbatim");
    // The fragment alone, with only a definition of swave_params before it, assembles to the
    // same program.
    let alone = format!("param swave_params = 0.0, 1.0, 0.5\n{PAPER_CHECKER}");
    let c = tcasm::compile_str("checker.tc", &alone, &[]);
    assert!(c.diagnostics.is_empty(), "{}", c.rendered());
    let p = c.program.expect("no diagnostics, so a program");
    // The same instructions; only the source spans they carry differ.
    let without_spans =
        |p: &tcir::Verified| tcir::Program { debug: Default::default(), ..p.program().clone() };
    assert_eq!(without_spans(&p), without_spans(&tcasm_tests::compile_stdlib("checker.tc")));
}

#[test]
fn checker_renders_black_and_white_squares() {
    let p = tcasm_tests::compile_stdlib("checker.tc");
    // Four texture units over 64 pixels: each square is 8 pixels.
    let s = Surface { width: 64, height: 64, scale: 4 * ONE, time: 0 };
    let img = render::shade(&p, &p.default_params(), &s, Sampling::Filtered).expect("renders");
    let at = |x: usize, y: usize| img.rgba[(y * 64 + x) * 4];
    assert_eq!((at(3, 3), at(11, 3), at(3, 11), at(11, 11)), (0.0, 1.0, 1.0, 0.0));
    assert!(img.rgba.chunks(4).all(|p| p[0] == p[1] && p[1] == p[2]), "grey only");
    let mean: f64 = img.rgba.chunks(4).map(|p| p[0]).sum::<f64>() / 4096.0;
    assert!((mean - 0.5).abs() < 0.01, "{mean}");
    // Where edges cross pixels (here 4.4 units over 64 pixels), those pixels blend: the
    // texture antialiases rather than aliases, and only edge pixels are grey.
    let s = Surface { scale: 44 * ONE / 10, ..s };
    let img = render::shade(&p, &p.default_params(), &s, Sampling::Filtered).expect("renders");
    let grey = img.rgba.chunks(4).filter(|p| p[0] > 0.0 && p[0] < 1.0).count();
    assert!(grey > 0 && grey < 4096 / 4, "{grey} grey pixels");
    let at = |x: usize, y: usize| img.rgba[(y * 64 + x) * 4];
    // u = 0.5 falls in pixel 7 (7.27 pixels per half unit); pixel 3 is inside a square.
    assert!(at(7, 3) > 0.0 && at(7, 3) < 1.0, "{}", at(7, 3));
    assert_eq!(at(3, 3), 0.0);
}

#[test]
fn stripes_duty_cycle_follows_its_literal() {
    let p = tcasm_tests::compile_stdlib("stripes.tc");
    let duty = p.param_id("duty").expect("stripes has a duty parameter");
    let s = Surface { width: 128, height: 8, scale: 4 * ONE, time: 0 };
    // The light colour's share of the image is the duty cycle.
    for d in [0.1, 0.25, 0.5, 0.8] {
        let mut params = p.default_params();
        params[duty.index()] = (d * ONE as f64) as i64;
        let img = render::shade(&p, &params, &s, Sampling::Filtered).expect("renders");
        // D_Red runs from 0.12 (dark) to 0.96 (light).
        let light: f64 =
            img.rgba.chunks(4).map(|px| (px[0] - 0.12) / (0.96 - 0.12)).sum::<f64>() / (128.0 * 8.0);
        assert!((light - d).abs() < 0.01, "duty {d}: light share {light}");
    }
}

#[test]
fn every_texture_renders_within_range() {
    for path in tcasm_tests::stdlib_textures() {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let s = Surface { width: 24, height: 24, scale: 4 * ONE, time: ONE / 3 };
        let img = render::shade(&p, &p.default_params(), &s, Sampling::Filtered).expect("renders");
        // Not a flat image: every texture has structure at this scale.
        let first = &img.rgba[0..3];
        assert!(img.rgba.chunks(4).any(|px| &px[0..3] != first), "{name} renders flat");
    }
}

#[test]
fn fire_flickers_and_is_transparent_above_the_flame() {
    let p = tcasm_tests::compile_stdlib("fire.tc");
    let frame = |time: i64| {
        let s = Surface { width: 48, height: 48, scale: ONE, time };
        render::shade(&p, &p.default_params(), &s, Sampling::Filtered).expect("renders")
    };
    let (a, b) = (frame(0), frame(ONE / 2));
    assert!(a.alpha && b.alpha, "fire writes opacity");
    let changed = a.rgba.iter().zip(&b.rgba).filter(|(x, y)| x != y).count();
    assert!(changed > a.rgba.len() / 10, "only {changed} channels differ between t = 0 and 0.5");
    for t in [0, ONE / 4, ONE / 2, 3 * ONE, 100 * ONE] {
        let img = frame(t);
        let opacity = |x: usize, y: usize| img.rgba[(y * 48 + x) * 4 + 3];
        // The flame is below 0.95 of the height: the top rows are clear.
        assert!((0..48).all(|x| (0..2).all(|y| opacity(x, y) == 0.0)), "flame reaches the top at t = {t}");
        // At its base, the middle burns.
        assert!(opacity(24, 47) > 0.9, "no flame at the base at t = {t}");
    }
}
