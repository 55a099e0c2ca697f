//! Shared helpers for the integration tests: small meshes, a deterministic PRNG.
#![allow(dead_code)]

use ridgesim::energy::{Material, Model};
use ridgesim::geometry::{Flanks, RidgeGeometry};
use ridgesim::mesh::MeshSpec;
use ridgesim::sheet::Sheet;

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    /// Uniform in [−1, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

pub fn ridge_sheet(lambda: f64, dihedral: f64, flanks: Flanks, resolution: u32) -> Sheet {
    let spec =
        MeshSpec { lambda, nu: 1.0 / 3.0, flanks, resolution, vertex_floor: ridgesim::mesh::DEFAULT_VERTEX_FLOOR, ridge_cells: None };
    let rm = spec.build().unwrap();
    let g = RidgeGeometry::new(dihedral, flanks).unwrap();
    Sheet::ridge(&rm, &g).unwrap()
}

pub fn ridge_model(lambda: f64, dihedral: f64, flanks: Flanks, resolution: u32) -> Model {
    Model::new(ridge_sheet(lambda, dihedral, flanks, resolution), Material::new(lambda, 1.0 / 3.0, 0.0).unwrap())
}

/// Run the `ridgesim` binary with `args` and wait for it.
pub fn ridgesim(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ridgesim")).args(args).output().unwrap()
}

/// A scratch path for test `name` of the suite `suite`, unique to this process, removed if it
/// was left over (not created).
pub fn scratch(suite: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
