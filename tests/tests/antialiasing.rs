//! Antialiasing, measured: at minified scales, a texture's own filtering against a 16×16
//! supersampled reference, compared with point sampling. Run with `--nocapture` to print the
//! table in docs/antialiasing.md.

use tcasm::render::{self, Sampling, Surface};

const ONE: i64 = 1 << 16;

/// RMS errors of the filtered and the point-sampled render against the reference, on a
/// square of `pixels` a side at `units_across` / 64 texture units a pixel.
fn measure_on(texture: &str, pixels: u32, units_across: i64) -> (f64, f64) {
    let p = tcasm_tests::compile_stdlib(texture);
    let params = p.default_params();
    let scale = units_across * ONE * pixels as i64 / 64;
    let s = Surface { width: pixels, height: pixels, scale, time: 0 };
    let reference = render::shade(&p, &params, &s, Sampling::Super(16)).expect("renders");
    let filtered = render::shade(&p, &params, &s, Sampling::Filtered).expect("renders");
    let point = render::shade(&p, &params, &s, Sampling::Point).expect("renders");
    (filtered.rms_error(&reference), point.rms_error(&reference))
}

fn measure(texture: &str, units_across: i64) -> (f64, f64) {
    measure_on(texture, 64, units_across)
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

/// Noise roll-off and the antialiased colour table. Both approximate the box filter rather
/// than compute it (the paper says as much): they are measured, and must be 3× better than
/// point sampling, where a pixel covers many texels; milder scales are printed for the record.
#[test]
fn noise_rolloff_and_filtered_colour_tables_beat_point_sampling() {
    println!(
        "| texture | technique | texture units per 64 px (on 32×32) | RMS filtered | RMS point | ratio |"
    );
    println!("|---|---|---|---|---|---|");
    let cases: [(&str, &str, &[i64], &[i64]); 4] = [
        ("grass.tc", "noise roll-off", &[16, 32], &[64, 128]),
        ("road.tc", "noise roll-off", &[], &[16, 32, 64, 128]),
        ("marble.tc", "antialiased colour table, roll-off", &[16, 32], &[64, 128]),
        ("wood.tc", "antialiased colour table, roll-off", &[8, 16], &[32, 64]),
    ];
    for (texture, technique, mild, minified) in cases {
        for &units in mild.iter().chain(minified) {
            // 32 pixels a side at the same footprint: the generators cost 10 to 40 times the
            // stripes, and the reference takes 256 samples a pixel.
            let (filtered, point) = measure_on(texture, 32, units);
            let ratio = point / filtered.max(1e-9);
            let note = if minified.contains(&units) { "" } else { " (mild)" };
            println!(
                "| {texture} | {technique} | {units}{note} | {filtered:.4} | {point:.4} | {ratio:.1}× |"
            );
            if minified.contains(&units) {
                assert!(ratio >= 3.0, "{texture} at {units}: filtered {filtered}, point {point}");
            }
        }
    }
}
