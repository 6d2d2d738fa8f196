//! Antialiasing, measured: at minified scales, a texture's own filtering against a 16×16
//! supersampled reference, compared with point sampling. Run with `--nocapture` to print the
//! table in docs/antialiasing.md.

use tcasm::render::{self, Sampling, Surface};

const ONE: i64 = 1 << 16;

fn measure(texture: &str, units_across: i64) -> (f64, f64) {
    let p = tcasm_tests::compile_stdlib(texture);
    let params = p.default_params();
    let s = Surface { width: 64, height: 64, scale: units_across * ONE, time: 0 };
    let reference = render::shade(&p, &params, &s, Sampling::Super(16)).expect("renders");
    let filtered = render::shade(&p, &params, &s, Sampling::Filtered).expect("renders");
    let point = render::shade(&p, &params, &s, Sampling::Point).expect("renders");
    (filtered.rms_error(&reference), point.rms_error(&reference))
}

#[test]
fn antialiasing_beats_point_sampling_threefold() {
    println!(
        "| texture | texture units across 64 px | periods per pixel | RMS filtered | RMS point | ratio |"
    );
    println!("|---|---|---|---|---|---|");
    // A 16×16 reference resolves a pattern only up to about four periods per pixel; past
    // that the reference itself aliases, so the scales stop there.
    for (texture, freq, scales) in
        [("checker.tc", 1.0, [24, 48, 100, 250]), ("stripes.tc", 2.0, [12, 24, 48, 100])]
    {
        for units in scales {
            let (filtered, point) = measure(texture, units);
            let ratio = point / filtered.max(1e-9);
            println!(
                "| {texture} | {units} | {:.2} | {filtered:.4} | {point:.4} | {ratio:.1}× |",
                units as f64 * freq / 64.0
            );
            assert!(ratio >= 3.0, "{texture} at {units}: filtered {filtered}, point {point}");
        }
    }
}
