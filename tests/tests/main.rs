//! The cross-crate tests, one module a subject, in one binary: each test binary links the
//! whole toolchain (Cranelift, wgpu, naga), so one link instead of eleven, and the tests of
//! every subject share the cores.

mod antialiasing;
mod competitors;
mod corpus;
mod diagnostics;
mod engines;
mod filetests;
mod native;
mod pp5;
mod robustness;
mod scenes;
mod spans;
mod stdlib;
mod tcodes;
mod wgsl;
