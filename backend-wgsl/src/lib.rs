//! `backend-wgsl`: T-code programs as WGSL compute shaders.
//!
//! [`emit`] builds a verified program (with its facts) as one compute shader, a naga
//! module validated by naga and written as WGSL text by naga's writer, whose bindings are the same for every program (docs/wgsl.md): a uniform buffer with the
//! pixel count and the parameters, so a literal edit is a buffer write and not a new
//! shader, and two storage buffers of canonical 32-bit raw values, the input columns one
//! after another and the output columns likewise. WGSL has no 64-bit integers: the
//! operations whose exact intermediates can need more than 32 bits (wide products, the
//! division, the square root) are computed by the prelude's 32-bit algorithms, and only
//! where the facts do not prove that one word holds them.
//!
//! [`validate`] parses and checks WGSL text with naga, without a device. [`Kernel`] runs one through
//! wgpu on whatever adapter it finds (a GPU, or Mesa's lavapipe on the CPU) and is a
//! [`tcir::engine::Engine`]: its outputs are the interpreter's, bit for bit.

mod emit;
mod gpu;
mod module;

pub use emit::{emit, Shader, WORKGROUP};
pub use gpu::{Gpu, GpuError, Kernel};

/// Why naga rejects a shader: its diagnostic, with the shader's lines it names.
#[derive(Clone, Debug, thiserror::Error)]
#[error("the WGSL shader does not validate:\n{0}")]
pub struct InvalidShader(pub String);

/// Parses and validates `source` with naga, as a device would before running it.
pub fn validate(source: &str) -> Result<naga::Module, InvalidShader> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| InvalidShader(e.emit_to_string(source)))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
        .validate(&module)
        .map_err(|e| InvalidShader(e.emit_to_string(source)))?;
    Ok(module)
}

/// An error and its sources, one line each.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out.push_str(&format!("\n  because: {s}"));
        source = s.source();
    }
    out
}
