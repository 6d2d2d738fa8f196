//! The error corpus: every bad program in `tests/errors/` renders its diagnostics (without
//! colour or paths) as a reviewed snapshot, and none of them panics or yields a program.

use std::collections::HashMap;
use tcasm::expand::MemLoader;

fn corpus() -> MemLoader {
    let dir = tcasm_tests::root().join("tests/errors");
    let mut files = HashMap::new();
    for entry in std::fs::read_dir(&dir).expect("tests/errors exists") {
        let path = entry.expect("readable").path();
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        files.insert(name, std::fs::read_to_string(&path).expect("utf-8"));
    }
    MemLoader { files }
}

#[test]
fn error_corpus() {
    insta::glob!("../errors", "*.tc", |path| {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let mut loader = corpus();
        let c = tcasm::compile(&mut loader, &name);
        assert!(c.program.is_none(), "{name} should not compile");
        assert!(!c.diagnostics.is_empty(), "{name} should report errors");
        insta::assert_snapshot!(c.rendered());
    });
}

#[test]
fn corpus_is_large_enough() {
    assert!(corpus().files.len() >= 25);
}

#[test]
fn warnings_leave_the_program_compiled() {
    let c =
        tcasm::compile_str("typo.tc", "set R; 0.5\ncopy D_Red, R\ncopy D_green, R\ncopy D_Blue, R\n", &[]);
    assert!(c.program.is_some(), "a warning is not an error");
    insta::assert_snapshot!(c.rendered(), @r"
    warning: `D_green` is written but never read
      ┌─ typo.tc:3:6
      │
    3 │ copy D_green, R
      │      ^^^^^^^ this value is unused
      │
      = did you mean the output register `D_Green`?
    ");
}
