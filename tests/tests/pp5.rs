//! The Pixel-Planes 5 backend: every stdlib texture compiles into the machine's 208 bits
//! of pixel memory (its allocation checked) and runs on pp5sim with the interpreter's bits,
//! on random inputs written into the G-buffer; also in a pixel memory of 176 bits,
//! where most swap more.

use backend_igc::{Options, Pp5};
use tcir::engine::Engine;
use tcir::random::{self, Rng};
use tcir::Analyzed;

#[test]
fn stdlib_textures_are_bit_exact_on_pp5sim() {
    let mut swapped_more = 0;
    let textures = tcasm_tests::stdlib_textures();
    for path in &textures {
        let name = path.file_name().expect("a file").to_string_lossy().into_owned();
        let p = tcasm_tests::compile_stdlib(&name);
        let analyzed = Analyzed::optimized(&p);
        let full = Pp5::compile(&analyzed, &Options { memory_bits: 208, check: true })
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let half = Pp5::compile(&analyzed, &Options { memory_bits: 176, check: true })
            .unwrap_or_else(|e| panic!("{name} in 176 bits: {e}"));
        let (more, less) = (half.compiled().stats.transfers, full.compiled().stats.transfers);
        swapped_more += (more > less) as usize;
        for (seed, len) in [(1u64, 1usize), (2, 16 * 1024 + 5)] {
            let mut rng = Rng::new(seed * 7919 + name.len() as u64);
            let cols = tcasm_tests::texture_inputs(&mut rng, &p, len);
            let params = if seed == 2 { random::params(&mut rng, &p) } else { p.default_params() };
            let engines: [&dyn Engine; 2] = [&full, &half];
            tcasm_tests::agree_with_interp(&name, &p, &engines, &params, &cols);
        }
    }
    assert!(swapped_more * 2 > textures.len(), "only {swapped_more} textures swapped more in 176 bits");
}
