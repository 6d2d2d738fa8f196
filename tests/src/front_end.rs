//! What must hold of the front end on any input, shared by the robustness tests, the
//! fuzz target (`tests/fuzz/fuzz_targets/front_end.rs` includes this file) and the inputs
//! the fuzzer has found (`tests/regressions/front_end/`): assembling never panics, every
//! error is a diagnostic whose labels lie inside the file they name, and an editor's
//! analyses of the file (index, highlighting, outline, hovers, completion, definitions,
//! references, fixes, hints, formatting) never panic either; formatting twice changes
//! nothing.

use tcasm::expand::MemLoader;
use tcasm::ide::{Analysis, ROOT};

/// The macro library a checked file may include as `macros.tc`.
pub const LIBRARY: &str = include_str!("../../stdlib/macros.tc");

/// Checks `text` as a file that may include [`LIBRARY`]; panics where something fails.
pub fn holds(text: &str) {
    let mut loader = MemLoader::default();
    loader.files.insert("fuzz.tc".into(), text.to_string());
    loader.files.insert("macros.tc".into(), LIBRARY.into());
    let a = Analysis::new(&mut loader, "fuzz.tc");
    let c = &a.compilation;
    for d in &c.diagnostics {
        for label in &d.labels {
            let len = c.files.get(label.file_id).map(|f| f.source().len()).unwrap_or(text.len());
            assert!(
                label.range.start <= label.range.end && label.range.end <= len,
                "a label outside its file: {d:?}"
            );
        }
    }
    assert_eq!(c.has_errors(), c.program.is_none());
    // The rendering of every diagnostic is text, never a panic.
    let _ = c.rendered();

    let source = a.text(ROOT);
    let _ = (a.highlights(ROOT), a.outline(ROOT), a.hints(ROOT, &[]));
    let step = (source.len() / 4).max(1);
    for offset in (0..=source.len() + 1).step_by(step) {
        let _ = a.hover(ROOT, offset);
        let _ = a.completions(ROOT, offset, &["macros.tc".to_string()]);
        let _ = a.definition(ROOT, offset);
        let _ = a.references(ROOT, offset, true);
        let _ = a.fixes(ROOT, offset..offset + 1);
    }
    let once = tcasm::ide::format::format(source);
    assert_eq!(tcasm::ide::format::format(&once), once, "formatting is not idempotent");
}
