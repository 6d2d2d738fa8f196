//! Bytes as a T-code file (with an included library): assembling never panics, and every
//! error is a diagnostic whose labels lie inside the file they name.
#![no_main]

use libfuzzer_sys::fuzz_target;

const LIBRARY: &str = include_str!("../../../stdlib/macros.tc");

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let c = tcasm::compile_str("fuzz.tc", &text, &[("macros.tc", LIBRARY)]);
    let lens = [text.len(), LIBRARY.len()];
    for d in &c.diagnostics {
        for label in &d.labels {
            let len = codespan_len(&c, label.file_id).unwrap_or(lens[0]);
            assert!(label.range.start <= label.range.end && label.range.end <= len, "a label outside its file: {d:?}");
        }
    }
    assert_eq!(c.has_errors(), c.program.is_none());
    // The rendering of every diagnostic is text, never a panic.
    let _ = c.rendered();
});

fn codespan_len(c: &tcasm::Compilation, file: usize) -> Option<usize> {
    use codespan_reporting::files::Files as _;
    c.files.source(file).ok().map(|s| s.len())
}
