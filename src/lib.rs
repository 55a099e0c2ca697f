//! ridgesim: stretching ridges in thin elastic sheets, their response to load and their buckling.
//! The model is pinned down in MODEL.md (kept beside the project); module docs cite its sections.

pub mod cli;
pub mod config;
pub mod energy;
pub mod error;
pub mod experiment;
pub mod geometry;
pub mod io;
pub mod load;
pub mod mesh;
pub mod modes;
pub mod observe;
pub mod sheet;
pub mod solve;
pub mod vec3;

/// The default mesh resolution knob (MODEL.md §3; see the README for node counts).
pub const DEFAULT_RESOLUTION: u32 = 4;
