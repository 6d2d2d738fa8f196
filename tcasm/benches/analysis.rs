//! How long the language server takes to analyse a file again after an edit (compile,
//! index, facts, diagnostics in the protocol's form), and to compute its inlay hints
//! (with each line's Pixel-Planes cycles where the IGC backend is built): medians of
//! repeated runs over every stdlib texture and a 40-line file.
//!
//! `cargo bench -p tcasm --bench analysis` (add `--no-default-features --features pp5`
//! to build without Cranelift and wgpu).

use tcasm::driver::lsp::convert;
use tcasm::driver::lsp::text::Encoding;
use tcasm::expand::MemLoader;
use tcasm::ide::{Analysis, ROOT};

mod timing;
use timing::time;

/// A 40-line texture of the stdlib's kind: generators, arithmetic, a colour table.
fn forty_lines() -> String {
    let mut s = String::from("# forty lines\ninclude \"macros.tc\"\nparam scale = 4.0\n");
    let body = [
        "mul X, U; scale",
        "mul Y, V; scale",
        "swave A, X, D; 0, 1, 0.5",
        "swave B, Y, D; 0, 1, 0.5",
        "cxor C, A, B",
        "noise N, X, Y",
        "scale N, N; 0.5, 0.5",
        "add C, C, N",
        "clamp C, C; 0, 1",
    ];
    while s.lines().count() < 37 {
        for l in body {
            if s.lines().count() < 37 {
                s.push_str(l);
                s.push('\n');
            }
        }
    }
    s.push_str("ctable D_Red, D_Green, D_Blue, C; 0, 0, 0, 1, 1, 1\nset Opacity; 1\n# end\n");
    s
}

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
    let macros = std::fs::read_to_string(dir.join("macros.tc")).expect("macros.tc");
    let mut files: Vec<(String, String)> = tcasm::driver::stdlib_textures()
        .iter()
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(p).unwrap()))
        .collect();
    files.push(("forty-lines.tc".into(), forty_lines()));
    let runs = std::env::var("RUNS").ok().and_then(|r| r.parse().ok()).unwrap_or(51);
    println!("{:<16} {:>6} {:>12} {:>10}", "file", "lines", "analysis ms", "hints ms");
    for (name, text) in &files {
        let mut loader = MemLoader::default();
        loader.files.insert(name.clone(), text.clone());
        loader.files.insert("macros.tc".into(), macros.clone());
        let analysis = time(runs, || {
            let a = Analysis::new(&mut loader, name);
            std::hint::black_box(convert::diagnostics(&a, Encoding::Utf16));
        });
        let a = Analysis::new(&mut loader, name);
        assert!(a.compilation.program.is_some(), "{name} compiles: {}", a.compilation.rendered());
        let hints = time(runs, || {
            #[cfg(feature = "pp5")]
            let cycles = tcasm::driver::lsp::cost::cycles(&a);
            #[cfg(not(feature = "pp5"))]
            let cycles = Vec::new();
            std::hint::black_box(a.hints(ROOT, &cycles));
        });
        println!("{name:<16} {:>6} {analysis:>12.3} {hints:>10.3}", text.lines().count());
    }
}
