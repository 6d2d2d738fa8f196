//! No input makes the assembler panic: random bytes and random token sequences give
//! diagnostics (or a program), never a crash.

use tcir::random::Rng;

const WORDS: &[&str] = &[
    "swave",
    "add",
    "mul",
    "copy",
    "if_lt",
    "else",
    "endif",
    "macro",
    "endmacro",
    "local",
    "include",
    "param",
    "const",
    "R",
    "S",
    "U",
    "V",
    "D",
    "D_Red",
    "Opacity",
    "x",
    ",",
    ";",
    "=",
    "\n",
    "0.5",
    "-1",
    "99999",
    "1e3",
    "\"macros.tc\"",
    "\"",
    "#",
    "@",
    ".",
    "..",
    "sqrt",
    "clamp",
    "lerp",
];

fn check(src: &str) {
    let c = tcasm::compile_str("fuzz.tc", src, &[("macros.tc", "macro m a\n copy a, U\nendmacro\n")]);
    // Rendering walks every span: a span outside its file would panic here.
    let _ = c.rendered();
    if let Some(p) = c.program {
        tcir::verify::verify(&p).expect("the front end emits verified programs");
    }
    tcasm_tests::front_end::holds(src);
}

/// The inputs the front-end fuzzer found, each fixed: they hold now.
#[test]
fn inputs_the_fuzzer_found() {
    let dir = tcasm_tests::root().join("tests/regressions/front_end");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("the regressions folder") {
        let path = e.expect("an entry").path();
        let bytes = std::fs::read(&path).expect("readable");
        tcasm_tests::front_end::holds(&String::from_utf8_lossy(&bytes));
        n += 1;
    }
    assert!(n >= 2);
}

#[test]
fn random_bytes() {
    for seed in 0..3000 {
        let mut rng = Rng::new(seed);
        let n = rng.below(120) as usize;
        let bytes: Vec<u8> = (0..n).map(|_| rng.below(256) as u8).collect();
        check(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn random_token_sequences() {
    for seed in 0..5000 {
        let mut rng = Rng::new(seed);
        let mut src = String::new();
        for _ in 0..rng.below(60) {
            src.push_str(WORDS[rng.below(WORDS.len() as u64) as usize]);
            src.push(if rng.chance(70) { ' ' } else { '\n' });
        }
        check(&src);
    }
}

#[test]
fn mutated_stdlib_sources() {
    // Deleting and duplicating lines of real programs finds structure errors (a lost
    // `endmacro` or `endif`) that random tokens rarely build.
    let macros = std::fs::read_to_string(tcasm_tests::root().join("stdlib/macros.tc")).expect("readable");
    for path in tcasm_tests::stdlib_textures() {
        let text = std::fs::read_to_string(&path).expect("readable");
        let lines: Vec<&str> = text.lines().chain(macros.lines()).collect();
        for seed in 0..300 {
            let mut rng = Rng::new(seed);
            let mut out: Vec<&str> = Vec::new();
            for l in &lines {
                match rng.below(10) {
                    0 => {}
                    1 => {
                        out.push(l);
                        out.push(l);
                    }
                    _ => out.push(l),
                }
            }
            check(&out.join("\n"));
        }
    }
}

/// Lines that end in a carriage return alone are lines: the file assembles as with `\n`,
/// and diagnostics name the right line.
#[test]
fn carriage_returns_alone_end_lines() {
    let unix = "param k = 0.5\n  mul R, U; k\n  add D_Red, R, V\n";
    let mac = unix.replace('\n', "\r");
    let windows = unix.replace('\n', "\r\n");
    for text in [&mac, &windows] {
        let c = tcasm::compile_str("t.tc", text, &[]);
        assert!(c.diagnostics.is_empty(), "{:?}: {}", text, c.rendered());
        let strip = |c: &tcasm::Compilation| {
            let p = c.program.as_ref().expect("a program");
            tcir::Program { debug: Default::default(), ..p.program().clone() }
        };
        assert_eq!(strip(&c), strip(&tcasm::compile_str("t.tc", unix, &[])));
    }
    let c = tcasm::compile_str("t.tc", "  copy D_Red, U\r  frob R\r", &[]);
    let text = c.rendered();
    assert!(text.contains("unknown T-code `frob`") && text.contains("t.tc:2:"), "{text}");
}

/// A line of one huge word is diagnosed like any other.
#[test]
fn one_huge_word_is_an_ordinary_error() {
    let word = "x".repeat(1 << 20);
    let c = tcasm::compile_str("t.tc", &format!("  {word} R, U\n"), &[]);
    assert!(c.has_errors());
    assert!(c.diagnostics.iter().any(|d| d.message.contains("unknown T-code")), "{:?}", c.diagnostics);
}
