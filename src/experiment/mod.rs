//! The study logic of ridgesim's commands as library calls, each with a typed summary
//! (`Serialize + Deserialize`, the JSON keys the README documents):
//! - [`relax`]: the summary of a resting ridge ([`relax::RelaxSummary`]);
//! - [`sweep`]: the resting-ridge study over λ with its power-law fit, resumable;
//! - [`buckle`]: the load path to the buckling threshold and its observables;
//! - [`collapse`](mod@collapse): the bisector-profile collapse at equal Δ·λ^{−2/3};
//! - [`cylinder`](mod@cylinder): a thin cylindrical shell compressed axially, its buckling strain
//!   against the classical value.

pub mod buckle;
pub mod collapse;
pub mod cylinder;
pub mod relax;
pub mod sweep;

pub use collapse::{Collapse, CollapseCurve, CollapseRun, CollapseSpread, collapse, spread};

/// `Some(x)` for a finite x, else `None` (JSON has no NaN: a missing value is `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
