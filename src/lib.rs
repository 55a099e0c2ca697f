#![warn(missing_docs)]
// `!(x > 0.0)` is how validation rejects NaN along with the out-of-range values: intended.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
//! ridgesim: stretching ridges in thin elastic sheets, their response to load and their buckling
//! (DiDonna, *Scaling of the buckling transition of ridges in thin sheets*). The model — units
//! X = 1, κ = 1, Yh = 1/λ², geometry, mesh, energies, loading, observables — is described in the
//! repository's `docs/model.md`; module docs cite its sections.
//!
//! Data flows one way: [`geometry`] → [`mesh`] → [`sheet`] → [`energy`] → [`solve`] →
//! [`observe`] → [`io`]. [`config::RidgeConfig`] builds a ridge in one validated step;
//! [`solve::relax::Relaxation`] relaxes it to a certified minimum; [`load::LoadRun`] pushes on
//! its vertices; [`modes`] finds the lowest normal modes; [`experiment`] holds the studies with
//! their typed summaries and [`analysis`] the fits; [`bench`](mod@bench) the benchmarks behind
//! `ridgesim bench`; [`cli`] is the thin command line on top.
//! Errors are [`Error`], whose [`Error::class`] is bad input, a failed computation or an I/O
//! failure.
//!
//! # Example: the main job in a few lines
//!
//! ```
//! use ridgesim::config::RidgeConfig;
//! use ridgesim::solve::relax::Relaxation;
//!
//! // A thick sheet on the coarsest mesh, so that the example runs in a blink.
//! let ridge = RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() }.build()?;
//! let rest = Relaxation::default().run(&ridge)?;
//! assert!(rest.is_result(), "a certified minimum");
//! assert!(rest.energies.bending > rest.energies.stretching);
//! # Ok::<(), ridgesim::Error>(())
//! ```

pub mod analysis;
pub mod bench;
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
pub mod parallel;
pub mod render;
pub mod reproduce;
mod rng;
pub mod sheet;
pub mod solve;
pub mod study;
pub mod theory;
pub mod vec3;

/// The version of ridgesim, recorded in every result file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The default mesh resolution knob (docs/model.md §3; see the README for node counts).
pub const DEFAULT_RESOLUTION: u32 = 4;

/// The default resolution for a thickness: [`DEFAULT_RESOLUTION`] down to λ = 5e-6, then
/// ⌈4 (5e-6/λ)^0.18⌉ (6 at λ = 1e-6). Measured (BENCHMARKS.md): the resting energy's mesh error
/// falls like N⁻² with a prefactor growing like λ^−0.86 while E grows like λ^−1/3, so keeping
/// the change to the next finer mesh under 1% needs N ∝ λ^−0.18.
pub fn default_resolution(lambda: f64) -> u32 {
    let n = DEFAULT_RESOLUTION as f64 * (5e-6 / lambda).powf(0.18);
    if n.is_finite() && n > DEFAULT_RESOLUTION as f64 { (n - 1e-9).ceil().min(64.0) as u32 } else { DEFAULT_RESOLUTION }
}
