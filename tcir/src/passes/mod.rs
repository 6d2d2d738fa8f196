//! Program transformations and analyses. Each transformation takes a verified program and
//! returns a verified program with the same outputs.

mod optimize;
pub mod ranges;
pub mod repeats;
pub mod shape;
pub mod skips;
mod specialize;

pub(crate) use optimize::dead_code;
pub use optimize::optimize;
pub use shape::{shape, Costs, Shaped};
pub use specialize::{bound_params, param_bounds, specialize};
