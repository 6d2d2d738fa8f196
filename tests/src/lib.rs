//! Helpers shared by the cross-crate tests.

pub mod front_end;
pub mod scenes;

use std::path::{Path, PathBuf};
use tcir::{Analyzed, Verified};

/// The repository's root folder.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The stdlib texture files (not the macro libraries), sorted.
pub fn stdlib_textures() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("stdlib"))
        .expect("stdlib/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "tc"))
        .filter(|p| !p.file_stem().is_some_and(|s| s.to_string_lossy().ends_with("macros")))
        .collect();
    files.sort();
    files
}

/// Compiles a stdlib file, panicking with the rendered diagnostics on error.
pub fn compile_stdlib(name: &str) -> Verified {
    let mut loader = tcasm::expand::FsLoader::default();
    let path = root().join("stdlib").join(name);
    let c = tcasm::compile(&mut loader, &path.to_string_lossy());
    match c.program {
        Some(p) => p,
        None => panic!("{name} does not compile:\n{}", c.rendered()),
    }
}

/// Compiles a program for the native backend as the toolchain does: optimized, with its
/// facts, then with `options`.
pub fn native(p: &Verified, options: backend_native::Options) -> backend_native::Kernel {
    backend_native::compile_with(&Analyzed::optimized(p), options)
        .unwrap_or_else(|e| panic!("{}: {e}", p.name))
}

/// Compiles a program for the native backend as written, without the optimizer: the
/// backend alone.
pub fn native_as_written(p: &Verified, options: backend_native::Options) -> backend_native::Kernel {
    backend_native::compile_with(&Analyzed::new(p.clone()), options)
        .unwrap_or_else(|e| panic!("{}: {e}", p.name))
}

/// Checks every engine against the interpreter on the columns `cols` (one per input of
/// `p`), through the one comparison every differential test shares
/// (`tcir::harness::agree`); panics with the first mismatch, its inputs and the program.
pub fn agree_with_interp(
    what: &str,
    p: &Verified,
    engines: &[&dyn tcir::engine::Engine],
    params: &[i64],
    cols: &[Vec<i64>],
) {
    let reference = tcir::engine::Interp::new(p);
    let refs: Vec<&[i64]> = cols.iter().map(|c| c.as_slice()).collect();
    let len = cols.first().map_or(0, |c| c.len());
    for engine in engines {
        tcir::harness::agree(&reference, *engine, params, &refs, len)
            .unwrap_or_else(|e| panic!("{what}, {len} pixels: {e}"));
    }
}

/// `len` pixels of each of a texture's inputs: texture-like values (within ±8.0) most of
/// the time, any `s15.16` value some of the time.
pub fn texture_inputs(rng: &mut tcir::random::Rng, p: &Verified, len: usize) -> Vec<Vec<i64>> {
    p.inputs
        .values()
        .map(|_| {
            (0..len)
                .map(|_| {
                    if rng.chance(85) {
                        rng.range(-8 << 16, 8 << 16)
                    } else {
                        tcir::random::raw(rng, tcir::Type::DEFAULT)
                    }
                })
                .collect()
        })
        .collect()
}
