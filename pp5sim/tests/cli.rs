//! The `pp5sim` binary, as a user runs it.

use std::process::{Command, Output};

fn pp5sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pp5sim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("pp5sim runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn run_reports_cycles_time_and_fields() {
    let dir = std::env::temp_dir().join(format!("pp5sim-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let listing = dir.join("xy.lst");
    // m0..m15 := x + 2y, by the expression evaluator.
    let mut text_in = String::from("    qee    1, 2, 0\n");
    for i in 0..16 {
        text_in.push_str(&format!("    copy   m{i}, q{i}\n"));
    }
    std::fs::write(&listing, text_in).expect("writable");
    let png = dir.join("f.png");
    let out = pp5sim(&[
        "run",
        listing.to_str().expect("utf-8"),
        "--frame",
        "640x512",
        "--renderers",
        "16",
        "--dump",
        "0:16",
        "--at",
        "300,200",
        "--png",
        "0:16",
        png.to_str().expect("utf-8"),
    ]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // 4 cycles to load the expression, 16 to copy; 20 regions on 16 renderers: two passes.
    assert!(
        stdout.contains("17 instructions, 20 cycles per region; 20 regions on 16 renderer(s): 0.001 ms"),
        "{stdout}"
    );
    assert!(stdout.contains("m0:16 at (300, 200) = 700"), "{stdout}");
    assert!(png.exists());
}

#[test]
fn show_and_costs() {
    let out = pp5sim(&["show", "add", "4"]);
    assert!(out.status.success());
    let listing = text(&out.stdout);
    assert_eq!(listing.lines().filter(|l| l.trim_start().starts_with("add")).count(), 4, "{listing}");
    pp5sim::isa::parse(&listing).expect("show prints a valid listing");
    let costs = text(&pp5sim(&["costs"]).stdout);
    assert!(costs.contains("| 16-bit add | 17 |"), "{costs}");
}

#[test]
fn errors_are_messages() {
    let out = pp5sim(&["run", "tests/listings/nope.lst"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("cannot read"), "{}", text(&out.stderr));
    let out = pp5sim(&["show", "frob", "8"]);
    assert_eq!(out.status.code(), Some(1));
    let out = pp5sim(&["run", "tests/listings/add8.lst", "--dump", "300:8"]);
    assert!(text(&out.stderr).contains("inside the 208 bits"), "{}", text(&out.stderr));
    let out = pp5sim(&[]);
    assert!(text(&out.stderr).contains("usage:"));
}

#[test]
fn help_is_help_everywhere() {
    for args in [&["--help"][..], &["run", "--help"], &["show", "--help"], &["costs", "--help"]] {
        let out = pp5sim(args);
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        assert!(text(&out.stdout).contains("Usage:"), "{args:?}: {}", text(&out.stdout));
    }
}

#[test]
fn a_closed_pipe_ends_quietly() {
    use std::process::Stdio;
    for args in [&["show", "mul", "8"][..], &["costs"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_pp5sim"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("pp5sim runs");
        // The reader goes away before reading anything.
        drop(child.stdout.take());
        let out = child.wait_with_output().expect("pp5sim ends");
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        assert!(!text(&out.stderr).contains("panicked"), "{args:?}: {}", text(&out.stderr));
    }
}
