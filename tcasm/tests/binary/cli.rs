//! The `tcasm` binary, as a user runs it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tcasm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tcasm"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("tcasm runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tcasm-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

#[test]
fn check_accepts_stdlib_and_rejects_errors_with_exit_code_one() {
    let ok = tcasm(&["check", "stdlib/checker.tc"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    assert!(ok.stderr.is_empty());
    let bad = tcasm(&["check", "tests/errors/many_errors.tc"]);
    assert_eq!(bad.status.code(), Some(1));
    let err = text(&bad.stderr);
    assert!(err.contains("unknown T-code `frob`") && err.contains("unterminated conditional"), "{err}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let out = tcasm(&["check", "no/such/file.tc"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot read `no/such/file.tc`"), "{}", text(&out.stderr));
}

#[test]
fn ir_prints_the_program_text() {
    let out = tcasm(&["ir", "stdlib/stripes.tc"]);
    assert!(out.status.success());
    let ir = text(&out.stdout);
    assert!(ir.starts_with("program stripes\n") && ir.contains("param duty: s15.16 = 0.25"), "{ir}");
    let parsed = tcir::text::parse(&ir).expect("the printed IR parses");
    tcir::verify::verify(&parsed).expect("and verifies");
    let spec = text(&tcasm(&["ir", "--specialize", "stdlib/stripes.tc"]).stdout);
    assert!(!spec.contains("param") && spec.contains("const 0.25"), "{spec}");
}

#[test]
fn ir_with_spans_names_each_instructions_line_through_macros() {
    let out = tcasm(&["ir", "--spans", "-O", "stdlib/stripes.tc"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let ir = text(&out.stdout);
    // The wave on line 12 of the texture, the ramp's interpolation on the macro's line,
    // called from line 13.
    assert!(ir.contains("; stdlib/stripes.tc:12: swave"), "{ir}");
    let lerp = ir.lines().find(|l| l.contains(": lerp, in `ramp` called at stdlib/stripes.tc:13"));
    assert!(lerp.is_some_and(|l| l.contains("macros.tc:")), "{ir}");
    // Every instruction has a note, and the listing still parses (they are comments).
    let insts = ir.lines().filter(|l| l.trim_start().starts_with('v')).count();
    assert_eq!(ir.lines().filter(|l| l.contains("  ; ") && l.contains(".tc:")).count(), insts, "{ir}");
    let parsed = tcir::text::parse(&ir).expect("the printed IR parses");
    tcir::verify::verify(&parsed).expect("and verifies");
}

#[test]
fn ir_optimized_with_ranges_and_asm() {
    let out = tcasm(&["ir", "-O", "--ranges", "stdlib/checker.tc"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let ir = text(&out.stdout);
    // The duty cycle clamped to [0, 1], and its range shown.
    assert!(ir.contains("= min v6, v7  ; in [0.0, 1.0]"), "{ir}");
    // The listing still parses (ranges are comments) and is the optimizer's program.
    let parsed = tcir::text::parse(&ir).expect("the printed IR parses");
    tcir::verify::verify(&parsed).expect("and verifies");
    let full = text(&tcasm(&["ir", "stdlib/checker.tc"]).stdout);
    assert!(parsed.insts.len() < tcir::text::parse(&full).expect("parses").insts.len());
    let asm = tcasm(&["asm", "stdlib/checker.tc"]);
    assert!(asm.status.success(), "{}", text(&asm.stderr));
    let listing = text(&asm.stdout);
    assert!(listing.contains("block"), "{listing}");
    // The default groups depend on the processor's tuning; the header says how many.
    let header = listing.lines().next().unwrap_or_default();
    let groups: usize = header
        .split_once('(')
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("a header with the groups: {header}"));
    assert!((1..=8).contains(&groups), "{header}");
    assert!(header.starts_with(&format!("; {} pixels per iteration", 4 * groups)), "{header}");
    let eight = text(&tcasm(&["asm", "--groups", "8", "stdlib/checker.tc"]).stdout);
    assert!(eight.starts_with("; 32 pixels per iteration (8 groups of four); 0 jumps"), "{eight}");
    let one = text(&tcasm(&["asm", "--groups", "1", "stdlib/checker.tc"]).stdout);
    assert!(one.starts_with("; 4 pixels per iteration (1 group of four); 0 jumps"), "{one}");
    assert!(one.len() < eight.len() / 4, "one group's loop is shorter:\n{one}");
    let julia = text(&tcasm(&["asm", "stdlib/julia.tc"]).stdout);
    assert!(julia.lines().next().is_some_and(|h| h.contains("; 11 jumps over regions")), "{julia}");
    if cfg!(target_arch = "x86_64") {
        // swave's division runs in f64 vectors.
        assert!(listing.contains("divpd"), "{listing}");
    }
}

fn read_png(path: &Path) -> (png::OutputInfo, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("written")));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().expect("sized")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    buf.truncate(info.buffer_size());
    (info, buf)
}

#[test]
fn render_writes_a_png_of_the_requested_size() {
    let out_path = scratch("checker.png");
    let out =
        tcasm(&["render", "stdlib/checker.tc", "-o", out_path.to_str().expect("utf-8"), "--size", "48x32"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (info, data) = read_png(&out_path);
    assert_eq!((info.width, info.height, info.color_type), (48, 32, png::ColorType::Rgb));
    assert!(data.contains(&0) && data.contains(&255), "black and white squares");
}

#[test]
fn render_writes_rgba_where_opacity_is_written_and_takes_parameters() {
    let src = scratch("fade.tc");
    std::fs::write(&src, "param k = 0.5\ncopy Opacity, U\nset D_Red; k\n").expect("writable");
    let out_path = scratch("fade.png");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "render",
            src.to_str().expect("utf-8"),
            "-o",
            out_path.to_str().expect("utf-8"),
            "--size",
            "4",
        ];
        args.extend_from_slice(extra);
        tcasm(&args)
    };
    let out = run(&["--uv-scale", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let (info, data) = read_png(&out_path);
    assert_eq!(info.color_type, png::ColorType::Rgba);
    // Opacity = U = (x + 0.5) / 4; red = k; green and blue keep the white intrinsic colour.
    assert_eq!(&data[0..4], &[128, 255, 255, 32]);
    assert_eq!(data[3 * 4 + 3], 223);
    let out = run(&["--set", "k=0.25"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(read_png(&out_path).1[0], 64);
    let out = run(&["--set", "nope=1"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no parameter `nope`; this program has: k"), "{}", text(&out.stderr));
}

#[test]
fn bad_options_are_messages() {
    let out = tcasm(&["render", "stdlib/checker.tc", "-o", "x.png", "--size", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("is not a size"), "{}", text(&out.stderr));
    let out = tcasm(&["render", "stdlib/checker.tc", "-o", "x.png", "--uv-scale", "huge"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("--uv-scale: `huge` is not a decimal number"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn help_names_every_command() {
    let out = tcasm(&["--help"]);
    let help = text(&out.stdout);
    for cmd in ["check", "ir", "render", "bench", "ops"] {
        assert!(help.contains(cmd), "{help}");
    }
    let render = text(&tcasm(&["render", "--help"]).stdout);
    for opt in ["--size", "--uv-scale", "--time", "--set", "--output"] {
        assert!(render.contains(opt), "{render}");
    }
}

#[test]
fn render_writes_animations_of_time() {
    let out_path = scratch("fire.png");
    let out = tcasm(&[
        "render",
        "stdlib/fire.tc",
        "-o",
        out_path.to_str().expect("utf-8"),
        "--size",
        "16",
        "--frames",
        "6",
        "--fps",
        "24",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("6 frames at 24 fps"), "{}", text(&out.stderr));
    let decoder =
        png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out_path).expect("written")));
    let mut reader = decoder.read_info().expect("a PNG");
    let control = reader.info().animation_control().expect("an animated PNG");
    assert_eq!((control.num_frames, control.num_plays), (6, 0));
    let mut frames = Vec::new();
    for _ in 0..6 {
        let mut buf = vec![0; reader.output_buffer_size().expect("sized")];
        reader.next_frame(&mut buf).expect("a frame");
        frames.push(buf);
    }
    assert!(frames.windows(2).all(|w| w[0] != w[1]), "every frame of the fire differs from the last");
}

#[test]
fn gallery_renders_every_texture() {
    let dir = scratch("gallery-out");
    let out = tcasm(&["gallery", dir.to_str().expect("utf-8"), "--size", "12"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let md = std::fs::read_to_string(dir.join("gallery.md")).expect("written");
    for t in ["checker", "stripes", "fire", "marble", "julia"] {
        assert!(md.contains(&format!("![{t}](gallery/{t}.png)")), "{md}");
        assert!(dir.join("gallery").join(format!("{t}.png")).exists());
    }
}

#[test]
fn every_engine_renders_the_same_bytes() {
    for texture in ["stdlib/checker.tc", "stdlib/fire.tc", "stdlib/marble.tc"] {
        let (a, b, c, d) =
            (scratch("native.png"), scratch("interp.png"), scratch("wgsl.png"), scratch("pp5.png"));
        for (path, backend) in [(&a, "native"), (&b, "interp"), (&c, "wgsl"), (&d, "pp5")] {
            let out = tcasm(&[
                "render",
                texture,
                "-o",
                path.to_str().expect("utf-8"),
                "--size",
                "40x24",
                "--backend",
                backend,
            ]);
            assert!(out.status.success(), "{}", text(&out.stderr));
        }
        assert_eq!(read_png(&a).1, read_png(&b).1, "{texture}");
        assert_eq!(read_png(&c).1, read_png(&b).1, "{texture}");
        assert_eq!(read_png(&d).1, read_png(&b).1, "{texture}");
    }
}

#[test]
fn igc_prints_a_listing_and_its_costs() {
    let out = tcasm(&["igc", "stdlib/checker.tc"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let listing = text(&out.stdout);
    assert!(listing.contains("(stdlib/checker.tc:") && listing.contains("    mul "), "{listing}");
    let out = tcasm(&["igc", "stdlib/checker.tc", "--stats"]);
    let stats = text(&out.stdout);
    for name in ["cycles", "pixel_bits", "backing_bits", "transfers", "commands"] {
        let line =
            stats.lines().find(|l| l.starts_with(&format!("{name}: "))).unwrap_or_else(|| panic!("{stats}"));
        assert!(line[name.len() + 2..].parse::<u64>().is_ok(), "{line}");
    }
    let out = tcasm(&["igc", "stdlib/marble.tc", "--memory-bits", "40"]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("does not fit the pixel memory given") && err.contains("marble.tc"), "{err}");
}

#[test]
fn igc_out_of_memory_names_the_least_memory_that_fits() {
    // The diagnostic's figure is the least that compiles: it does, and one bit less does not.
    for opt in ["-O2", "-O0"] {
        for file in ["stdlib/marble.tc", "stdlib/checker.tc"] {
            let out = tcasm(&["igc", file, opt, "--memory-bits", "40"]);
            assert_eq!(out.status.code(), Some(1), "{file} {opt}");
            let err = text(&out.stderr);
            let fits: u16 = err
                .split("`--memory-bits ")
                .nth(1)
                .and_then(|r| r.split('`').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("no least memory named: {err}"));
            assert!(err.contains(&format!("the least it fits is {fits} bits")), "{err}");
            let at = |bits: u16| tcasm(&["igc", file, opt, "--stats", "--memory-bits", &bits.to_string()]);
            assert!(at(fits).status.success(), "{file} {opt} at {fits}: {}", text(&at(fits).stderr));
            assert_eq!(at(fits - 1).status.code(), Some(1), "{file} {opt} at {}", fits - 1);
        }
    }
}

#[test]
fn wgsl_prints_a_validated_shader() {
    let out = tcasm(&["wgsl", "stdlib/checker.tc"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let shader = text(&out.stdout);
    assert!(shader.starts_with("// checker: generated by tcasm's WGSL backend."), "{shader}");
    assert!(
        shader.contains("@compute @workgroup_size(64, 1, 1)") && shader.contains("fn div_sat("),
        "{shader}"
    );
}

/// Without an adapter (here: asking wgpu for OpenGL, which this build leaves out), the WGSL
/// engine is a message that says what to install, not a panic.
#[test]
fn wgsl_without_an_adapter_says_what_to_install() {
    let out = Command::new(env!("CARGO_BIN_EXE_tcasm"))
        .args(["render", "stdlib/checker.tc", "--backend", "wgsl", "-o"])
        .arg(scratch("none.png"))
        .env("WGPU_BACKEND", "gl")
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("tcasm runs");
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains("no GPU adapter was found") && err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Output into a closed pipe (`tcasm ops | head -1`, the reader gone before the first
/// line) ends a command quietly, without a panic.
#[test]
fn a_closed_output_pipe_is_not_a_panic() {
    for args in [
        &["ops"][..],
        &["ir", "stdlib/checker.tc"],
        &["asm", "--groups", "1", "stdlib/checker.tc"],
        &["bench", "--runs", "1", "--size", "16", "stdlib/checker.tc"],
    ] {
        let (reader, writer) = std::io::pipe().expect("a pipe");
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_tcasm"))
            .args(args)
            .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
            .stdout(writer)
            .output()
            .expect("tcasm runs");
        let stderr = text(&out.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert_ne!(out.status.code(), Some(101), "{args:?}: {stderr}");
    }
}

#[test]
fn diverge_reports_agreement_and_wants_two_engines() {
    let out = tcasm(&["diverge", "stdlib/checker.tc", "--size", "32"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("interp and native agree on every value"), "{}", text(&out.stdout));
    // Pixel-Planes 5 takes every value of a large texture, a few columns at a time.
    let out = tcasm(&["diverge", "stdlib/brick.tc", "--engines", "interp,pp5", "--size", "8"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("interp and pp5 agree on every value"), "{}", text(&out.stdout));
    let out = tcasm(&["diverge", "stdlib/checker.tc", "--engines", "interp"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("name two engines"), "{}", text(&out.stderr));
    let out = tcasm(&["diverge", "stdlib/checker.tc", "--engines", "interp,frob"]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("no engine `frob`"), "{}", text(&out.stderr));
}

#[test]
fn difftest_runs_random_programs_and_sums_up() {
    let out = tcasm(&["difftest", "--programs", "200", "--engines", "native-quick,native-optimized,native"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let summary = text(&out.stdout);
    assert!(
        summary.contains("200 programs, 12800 pixels") && summary.contains(": 0 mismatches in"),
        "{summary}"
    );
}

#[test]
fn diagnostics_into_a_pipe_have_no_colour_unless_asked() {
    let piped = tcasm(&["check", "tests/errors/many_errors.tc"]);
    assert!(!piped.stderr.is_empty());
    assert!(!piped.stderr.contains(&0x1b), "escape codes in a pipe: {}", text(&piped.stderr));
    let always = tcasm(&["check", "--color", "always", "tests/errors/many_errors.tc"]);
    assert!(always.stderr.contains(&0x1b));
    let never = tcasm(&["--color=never", "check", "tests/errors/many_errors.tc"]);
    assert_eq!(never.stderr, piped.stderr);
    let out = Command::new(env!("CARGO_BIN_EXE_tcasm"))
        .args(["check", "tests/errors/many_errors.tc"])
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .env("NO_COLOR", "1")
        .output()
        .expect("tcasm runs");
    assert_eq!(out.stderr, piped.stderr);
}

/// Every file of the error corpus, as JSON lines: one object per diagnostic the text
/// format shows, each at the place the text shows.
#[test]
fn json_diagnostics_on_the_error_corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/errors");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.retain(|p| p.extension().is_some_and(|e| e == "tc"));
    files.sort();
    assert!(files.len() >= 30);
    for f in files {
        let name = format!("tests/errors/{}", f.file_name().unwrap().to_string_lossy());
        let human = text(&tcasm(&["check", &name]).stderr);
        let out = tcasm(&["check", "--message-format", "json", &name]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let lines: Vec<serde_json::Value> = text(&out.stderr)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{name}: {e}: {l}")))
            .collect();
        let headers = human.lines().filter(|l| l.starts_with("error") || l.starts_with("warning")).count();
        assert_eq!(lines.len(), headers, "{name}: {human}");
        assert!(lines.iter().any(|d| d["severity"] == "error"), "{name}");
        for d in &lines {
            for key in
                ["file", "line", "column", "end_line", "end_column", "message", "labels", "notes", "rendered"]
            {
                assert!(d.get(key).is_some(), "{name}: no `{key}` in {d}");
            }
            assert!(human.contains(d["message"].as_str().unwrap()), "{name}");
            if let (Some(file), Some(line), Some(col)) =
                (d["file"].as_str(), d["line"].as_u64(), d["column"].as_u64())
            {
                assert!(human.contains(&format!("{file}:{line}:{col}")), "{name}: {d}");
                assert!(d["labels"].as_array().unwrap().iter().any(|l| l["primary"] == true));
            }
        }
    }
}

/// A scene file in the scratch folder, naming stdlib textures by absolute path.
fn scene_file(name: &str, body: &str) -> PathBuf {
    let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
    let text = body.replace("STDLIB", &stdlib.to_string_lossy());
    let path = scratch(name);
    std::fs::write(&path, text).expect("writes");
    path
}

const CAMERA: &str = "[camera]\nposition = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nsize = [48, 32]\n";

#[test]
fn render_draws_a_scene_and_its_animation() {
    let out = scratch("room.png");
    let r = tcasm(&["render", "stdlib/scenes/room.toml", "-o", out.to_str().unwrap(), "--size", "80x64"]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let err = text(&r.stderr);
    assert!(err.contains("80x64, RGB") && err.contains("polygons"), "{err}");
    let (info, _) = read_png(&out);
    assert_eq!((info.width, info.height), (80, 64));
    let anim = scratch("fire.png");
    let r = tcasm(&[
        "render",
        "stdlib/scenes/fireplace.toml",
        "-o",
        anim.to_str().unwrap(),
        "--size",
        "40x32",
        "--frames",
        "3",
        "--backend",
        "interp",
    ]);
    assert!(r.status.success(), "{}", text(&r.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&anim).unwrap()));
    let reader = decoder.read_info().expect("a PNG");
    assert_eq!(reader.info().animation_control().map(|a| a.num_frames), Some(3));
    // Every engine, the same bytes.
    let mut images = Vec::new();
    for engine in ["interp", "native", "wgsl", "pp5"] {
        let path = scratch(&format!("envmap-{engine}.png"));
        let r = tcasm(&[
            "render",
            "stdlib/scenes/envmap.toml",
            "-o",
            path.to_str().unwrap(),
            "--size",
            "40x32",
            "--time",
            "1.5",
            "--backend",
            engine,
        ]);
        assert!(r.status.success(), "{engine}: {}", text(&r.stderr));
        images.push(read_png(&path).1);
    }
    assert!(images.windows(2).all(|w| w[0] == w[1]), "the engines' frames differ");
}

#[test]
fn check_reads_a_scene_and_every_program_it_names() {
    let ok = tcasm(&["check", "stdlib/scenes/room.toml"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let bad_texture = scene_file(
        "bad_texture.toml",
        &format!(
            "{CAMERA}[material.m]\ntexture = \"{}\"\n[[object]]\nshape = \"box\"\nmaterial = \"m\"\n",
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/errors/many_errors.tc").display()
        ),
    );
    let r = tcasm(&["check", bad_texture.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    let err = text(&r.stderr);
    assert!(err.contains("unknown T-code `frob`") && err.contains("has errors"), "{err}");
}

/// Hostile scene files end in a diagnostic at the place that is wrong, or in a frame —
/// never a panic — in bounded time.
#[test]
fn hostile_scenes_end_in_a_diagnostic_or_a_frame() {
    let material = "[material.m]\ntexture = \"STDLIB/checker.tc\"\n";
    let cases: &[(&str, String, Option<&str>)] = &[
        ("missing_obj.toml", format!("{CAMERA}{material}[[object]]\nmesh = \"no-such.obj\"\nmaterial = \"m\"\n"), Some("cannot read the mesh")),
        ("missing_texture.toml", format!("{CAMERA}[material.m]\ntexture = \"no-such.tc\"\n[[object]]\nshape = \"box\"\nmaterial = \"m\"\n"), Some("no such file")),
        ("no_param.toml", format!("{CAMERA}{material}set = {{ frequency = 2.0 }}\n[[object]]\nshape = \"box\"\nmaterial = \"m\"\n"), Some("has no parameter `frequency`")),
        ("no_material.toml", format!("{CAMERA}{material}[[object]]\nshape = \"box\"\nmaterial = \"mm\"\n"), Some("no material `mm`")),
        ("cycle_a.toml", format!("include = [\"cycle_b.toml\"]\n{CAMERA}"), Some("makes a cycle")),
        ("syntax.toml", format!("{CAMERA}[[object]\nshape = 1\n"), Some("not valid")),
        ("typo.toml", format!("{CAMERA}{material}[[object]]\nshap = \"box\"\nmaterial = \"m\"\n"), Some("unknown field `shap`")),
        ("nan.toml", format!("{CAMERA}{material}[[object]]\nshape = \"box\"\nposition = [nan, 0.0, 0.0]\nmaterial = \"m\"\n"), Some("not a finite number")),
        ("no_camera.toml", format!("{material}[[object]]\nshape = \"box\"\nmaterial = \"m\"\n"), Some("no camera")),
        ("too_many.toml", format!("{CAMERA}{material}[[object]]\nshape = \"terrain\"\nsegments = [2048, 2048]\nmaterial = \"m\"\n"), Some("polygons")),
        ("lighting_as_texture.toml", format!("{CAMERA}[material.m]\ntexture = \"STDLIB/lighting/phong.tc\"\n[[object]]\nshape = \"box\"\nmaterial = \"m\"\n"), Some("is a lighting program")),
        ("huge_repeat.toml", format!("{CAMERA}{material}[[object]]\nshape = \"box\"\nmaterial = \"m\"\nrepeat = {{ count = [4000000000, 4000000000, 4000000000], step = [1.0, 1.0, 1.0] }}\n"), Some("polygons")),
        ("huge_frame.toml", format!("[camera]\nposition = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nsize = [8192, 8192]\n{material}[[object]]\nshape = \"box\"\nmaterial = \"m\"\n"), Some("at most")),
        ("bad_shape.toml", format!("{CAMERA}{material}[[object]]\nshape = \"donut\"\nmaterial = \"m\"\n"), Some("no shape `donut`")),
        // A million polygons, a mesh with coordinates that are not finite or are huge: frames.
        ("million.toml", format!("{CAMERA}{material}[[object]]\nshape = \"terrain\"\nsegments = [1000, 1000]\nmaterial = \"m\"\nposition = [0.0, -3.0, 0.0]\n"), None),
        ("nan_obj.toml", format!("{CAMERA}{material}[[object]]\nmesh = \"nan.obj\"\nmaterial = \"m\"\n"), None),
        ("huge_obj.toml", format!("{CAMERA}{material}[[object]]\nmesh = \"huge.obj\"\nmaterial = \"m\"\n"), None),
    ];
    std::fs::write(scratch("cycle_b.toml"), "include = [\"cycle_a.toml\"]\n").unwrap();
    std::fs::write(scratch("nan.obj"), "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n").unwrap();
    std::fs::write(
        scratch("huge.obj"),
        "v -1e30 -1e30 -1\nv 1e30 -1e30 -1\nv 0 1e30 -1\nv 1e38 0 0\nv 0 0 0\nf 1 2 3\nf 3 4 5\n",
    )
    .unwrap();
    for (name, body, want) in cases {
        let path = scene_file(name, body);
        let png = scratch(&format!("{name}.png"));
        let start = std::time::Instant::now();
        let r = tcasm(&["render", path.to_str().unwrap(), "-o", png.to_str().unwrap()]);
        let err = text(&r.stderr);
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(start.elapsed() < std::time::Duration::from_secs(60), "{name} took {:?}", start.elapsed());
        match want {
            Some(message) => {
                assert_eq!(r.status.code(), Some(1), "{name}: {err}");
                assert!(err.contains(message), "{name}: {err}");
                // Each diagnostic of the file points into it (a line and column).
                assert!(err.contains(".toml:") || err.contains("no camera"), "{name} has no span: {err}");
            }
            None => {
                assert!(r.status.success(), "{name}: {err}");
                assert!(png.exists(), "{name}: no frame");
            }
        }
    }
    // The mesh whose vertex is not a number is drawn without it, and the user is told.
    let r = tcasm(&[
        "render",
        scratch("nan_obj.toml").to_str().unwrap(),
        "-o",
        scratch("nan.png").to_str().unwrap(),
    ]);
    assert!(text(&r.stderr).contains("not finite numbers were left out"), "{}", text(&r.stderr));
}
