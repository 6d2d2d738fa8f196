//! Program transformations. Each takes a verified program and returns a verified program.

mod specialize;

pub use specialize::specialize;
