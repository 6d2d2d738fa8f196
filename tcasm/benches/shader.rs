//! How long the WGSL backend takes to produce a texture's shader: building the naga module,
//! validating it and writing its text (what `tcasm wgsl` and the wgpu engine do), beside
//! what naga takes to read that text back and validate it (what printing text and parsing
//! it cost): medians of repeated runs over every stdlib texture, in one process.
//!
//! `cargo bench -p tcasm --bench shader`

use std::path::Path;
use tcir::Analyzed;

mod timing;
use timing::time;

fn main() {
    let stdlib = Path::new(env!("CARGO_MANIFEST_DIR")).join("../stdlib");
    let mut files: Vec<_> = std::fs::read_dir(&stdlib)
        .expect("stdlib/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "tc") && !p.ends_with("macros.tc"))
        .collect();
    files.sort();
    let runs = 31;
    println!("| texture | lines | build ms | read back ms | read back / build |");
    println!("|---|---|---|---|---|");
    for path in files {
        let name = path.file_stem().expect("a file").to_string_lossy().into_owned();
        let mut loader = tcasm::expand::FsLoader::default();
        let c = tcasm::compile(&mut loader, &path.to_string_lossy());
        let Some(program) = c.program else { panic!("{name} does not compile:\n{}", c.rendered()) };
        let analyzed = Analyzed::optimized(&program);
        let shader = backend_wgsl::emit(&analyzed).expect("every stdlib shader validates");
        let build = time(runs, || drop(backend_wgsl::emit(&analyzed)));
        let read = time(runs, || drop(backend_wgsl::validate(&shader.source)));
        let lines = shader.source.lines().count();
        println!("| {name} | {lines} | {build:.2} | {read:.2} | {:.1}× |", read / build);
    }
}
