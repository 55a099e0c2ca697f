//! ridgesim: stretching ridges in thin elastic sheets, their response to load and their buckling.
//! The model is pinned down in MODEL.md (kept beside the project); module docs cite its sections.

pub mod cli;
pub mod config;
pub mod energy;
pub mod error;
pub use error::{Error, ErrorClass};
pub mod experiment;
pub mod geometry;
pub mod io;
pub mod load;
pub mod mesh;
pub mod modes;
pub mod observe;
mod rng;
pub mod sheet;
pub mod solve;
pub mod vec3;

/// The default mesh resolution knob (MODEL.md §3; see the README for node counts).
pub const DEFAULT_RESOLUTION: u32 = 4;

/// The default resolution for a thickness: [`DEFAULT_RESOLUTION`] down to λ = 5e-6, then
/// ⌈4 (5e-6/λ)^0.18⌉ (6 at λ = 1e-6). Measured (BENCHMARKS.md): the resting energy's mesh error
/// falls like N⁻² with a prefactor growing like λ^−0.86 while E grows like λ^−1/3, so keeping
/// the change to the next finer mesh under 1% needs N ∝ λ^−0.18.
pub fn default_resolution(lambda: f64) -> u32 {
    let n = DEFAULT_RESOLUTION as f64 * (5e-6 / lambda).powf(0.18);
    if n.is_finite() && n > DEFAULT_RESOLUTION as f64 { (n - 1e-9).ceil().min(64.0) as u32 } else { DEFAULT_RESOLUTION }
}
