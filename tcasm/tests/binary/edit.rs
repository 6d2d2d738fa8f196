//! `tcasm edit` in a real browser: the end-to-end tests of `tests/browser/edit.test.mjs`,
//! Debian's chromium driven headless by Playwright (playwright-core, with the system's
//! chromium as its browser; nothing is downloaded), against this build's binary.

use std::path::Path;
use std::process::Command;

/// Needs node, chromium (`apt-get install chromium`) and playwright-core
/// (`npm ci --prefix tcasm/tests/browser`); CI installs them.
#[test]
fn browser_end_to_end() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    assert!(
        dir.join("node_modules/playwright-core").is_dir(),
        "playwright-core is not installed: `npm ci --prefix tcasm/tests/browser`"
    );
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).exists(),
        "no chromium at {chromium}: `apt-get install chromium`, or set CHROMIUM"
    );
    let out = Command::new("node")
        .args(["--test", "--test-concurrency=1", "edit.test.mjs"])
        .current_dir(&dir)
        .env("TCASM", env!("CARGO_BIN_EXE_tcasm"))
        .env("CHROMIUM", &chromium)
        .output()
        .expect("node runs (the browser tests need Node.js)");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{text}");
    let count = |what: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("# {what} ")))
            .and_then(|n| n.trim().parse::<u32>().ok())
    };
    assert_eq!(count("fail"), Some(0), "{text}");
    assert_eq!(count("skipped"), Some(0), "{text}");
    assert!(count("pass").is_some_and(|n| n >= 7), "{text}");
}

fn tcasm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tcasm"))
        .args(args)
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .output()
        .expect("tcasm runs")
}

/// What cannot be edited is refused on the command line, with a reason and no server.
#[test]
fn bad_arguments_are_refused_before_serving() {
    for (args, says) in [
        (&["edit", "no/such/file.tc", "--no-open"][..], "is not a file"),
        (&["edit", "stdlib", "--no-open"][..], "is not a file"),
        (&["edit", "stdlib/checker.tc", "--no-open", "--size", "0"][..], "not a size"),
        (&["edit", "stdlib/checker.tc", "--no-open", "--size", "8192x8192"][..], "at most 4096×4096"),
        (&["edit", "stdlib/checker.tc", "--no-open", "--backend", "gpu9000"][..], "no engine"),
    ] {
        let out = tcasm(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
