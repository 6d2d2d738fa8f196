//! What the fuzz targets share: a structured case from the fuzzer's bytes.

use tcir::random::{self, Rng, Shape};
use tcir::Verified;

/// A random program (with or without the T-code library), its inputs and parameters, and
/// the seed the bytes hashed to, whose higher bits the targets read for their own choices.
#[derive(Debug)]
pub struct Case {
    pub seed: u64,
    pub program: Verified,
    pub inputs: Vec<Vec<i64>>,
    pub params: Vec<i64>,
    pub len: usize,
}

impl Case {
    /// The case `data` seeds: up to `max_insts` instructions (by the input's length) over up
    /// to `max_len` pixels.
    pub fn new(data: &[u8], max_insts: usize, max_len: usize) -> Case {
        let mut seed = [0u8; 8];
        for (i, b) in data.iter().enumerate() {
            seed[i % 8] ^= b.rotate_left(i as u32 / 8);
        }
        let seed = u64::from_le_bytes(seed);
        let mut rng = Rng::new(seed);
        let shape = Shape {
            inputs: 1 + (seed as usize % 4),
            params: (seed >> 8) as usize % 3,
            insts: 1 + data.len() % max_insts,
            outputs: 1 + (seed >> 16) as usize % 3,
        };
        let program = if seed >> 20 & 1 == 0 {
            random::program(&mut rng, shape)
        } else {
            random::texture_program(&mut rng, shape)
        };
        let len = 1 + (seed >> 24) as usize % max_len;
        let inputs = random::inputs(&mut rng, &program, len);
        let params = random::params(&mut rng, &program);
        Case { seed, program, inputs, params, len }
    }

    /// The input columns as the engines take them.
    pub fn columns(&self) -> Vec<&[i64]> {
        self.inputs.iter().map(|c| c.as_slice()).collect()
    }
}
