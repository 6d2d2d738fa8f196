//! Bytes as a T-code file (with an included library): assembling never panics, every error
//! is a diagnostic whose labels lie inside the file they name, and an editor's analyses of
//! the file (index, highlighting, outline, hovers, completion, definitions, fixes, hints,
//! formatting) never panic either; formatting twice changes nothing.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tcasm::expand::MemLoader;
use tcasm::ide::{Analysis, ROOT};

const LIBRARY: &str = include_str!("../../../stdlib/macros.tc");

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut loader = MemLoader::default();
    loader.files.insert("fuzz.tc".into(), text.to_string());
    loader.files.insert("macros.tc".into(), LIBRARY.into());
    let a = Analysis::new(&mut loader, "fuzz.tc");
    let c = &a.compilation;
    let lens = [text.len(), LIBRARY.len()];
    for d in &c.diagnostics {
        for label in &d.labels {
            let len = codespan_len(c, label.file_id).unwrap_or(lens[0]);
            assert!(label.range.start <= label.range.end && label.range.end <= len, "a label outside its file: {d:?}");
        }
    }
    assert_eq!(c.has_errors(), c.program.is_none());
    // The rendering of every diagnostic is text, never a panic.
    let _ = c.rendered();

    let source = a.text(ROOT);
    let _ = (a.highlights(ROOT), a.outline(ROOT), a.hints(ROOT, &[]));
    let step = (source.len() / 16).max(1);
    for offset in (0..=source.len()).step_by(step) {
        let _ = a.hover(ROOT, offset);
        let _ = a.completions(ROOT, offset, &["macros.tc".to_string()]);
        let _ = a.definition(ROOT, offset);
        let _ = a.references(ROOT, offset, true);
        let _ = a.fixes(ROOT, offset..offset + 1);
    }
    let once = tcasm::ide::format::format(source);
    assert_eq!(tcasm::ide::format::format(&once), once, "formatting is not idempotent");
});

fn codespan_len(c: &tcasm::Compilation, file: usize) -> Option<usize> {
    use codespan_reporting::files::Files as _;
    c.files.source(file).ok().map(|s| s.len())
}
