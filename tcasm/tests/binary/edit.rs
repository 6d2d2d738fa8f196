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
