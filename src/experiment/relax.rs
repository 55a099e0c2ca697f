//! The summary of a resting ridge (docs/model.md §5, §7): what `ridgesim relax` writes to
//! `summary.json`.

use super::finite;
use crate::config::{Ridge, RidgeConfig};
use crate::energy::Energies;
use crate::geometry::Flanks;
use crate::solve::relax::Relaxation;
use crate::solve::{Minimized, StopReason};
use serde::{Deserialize, Serialize};

/// The summary of one relaxation. Lengths in units of X, energies in κ, curvatures in 1/X.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaxSummary {
    /// The ridgesim version that made it.
    pub ridgesim_version: String,
    /// The full ridge configuration.
    pub config: RidgeConfig,
    /// Minimiser, settings, start and continuation.
    pub solver: Relaxation,
    /// λ (as in `config`).
    pub lambda: f64,
    /// Dihedral angle, degrees.
    pub dihedral_deg: f64,
    /// Flank length.
    pub flanks: Flanks,
    /// Mesh resolution knob.
    pub resolution: u32,
    /// Mesh nodes.
    pub nodes: usize,
    /// Mesh triangles.
    pub triangles: usize,
    /// Reduced degrees of freedom (after the mirror-plane constraints).
    pub dofs: usize,
    /// Energy terms, κ.
    pub energy: Energies,
    /// B/S, bending over stretching energy.
    pub bending_to_stretching: Option<f64>,
    /// d = |r_B − r_A|.
    pub vertex_distance: f64,
    /// Inset of each vertex along its line, inward from the sharp-fold corner.
    pub vertex_insets: [f64; 2],
    /// Far-flank mean displacement along the flank normal, outward positive, per flank.
    pub flank_displacement: [f64; 2],
    /// Midpoint below the crease of planes fitted to the far flanks.
    pub sag: Option<f64>,
    /// FWHM of |C_⊥| on the bisector.
    pub ridge_width: Option<f64>,
    /// Longitudinal radius of curvature of the ridge line over its middle half, X
    /// ([`crate::observe::RidgeProfile::longitudinal_radius`]).
    #[serde(default)]
    pub longitudinal_radius: Option<f64>,
    /// ε_ss next to the ridge midpoint (the mean over the segments beside the dimple).
    pub midpoint_strain: Option<f64>,
    /// ε_ss λ^{−2/3}.
    pub midpoint_strain_scaled: Option<f64>,
    /// |C_⊥| next to the ridge midpoint, 1/X.
    pub midpoint_curvature: Option<f64>,
    /// |C_⊥| λ^{1/3}.
    pub midpoint_curvature_scaled: Option<f64>,
    /// The elastic energy within 0.02, 0.05, 0.1 and 0.2 X of the vertices
    /// ([`crate::observe::vertex_core_energies`]); None in summaries made before 0.3.1.
    #[serde(default)]
    pub vertex_core: Option<[crate::observe::VertexCoreEnergy; 4]>,
    /// Gauss–Bonnet check of the vertices ([`crate::observe::gauss_bonnet`]); None in summaries
    /// made before 0.3.3.
    #[serde(default)]
    pub gauss_bonnet: Option<crate::observe::GaussBonnet>,
    /// Sheet thickness h in units of X.
    pub thickness_h: f64,
    /// Reduced gradient norm, κ/X.
    pub gradient_norm: f64,
    /// Energy change of the last step (None when no step was taken).
    pub last_energy_change: Option<f64>,
    /// Certified: no negative Hessian eigenvalue (LDLᵀ inertia).
    pub stable: bool,
    /// Negative eigenvalues of the exact Hessian found by the certificate.
    pub negative_eigenvalues: usize,
    /// A result: converged and certified. False for a last state written after a failure.
    pub converged: bool,
    /// Why the minimiser stopped.
    pub reason: StopReason,
    /// Iterations over every continuation stage.
    pub iterations: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// The state's file, beside the summary.
    pub mesh_file: String,
}

impl RelaxSummary {
    /// The summary of the state `m` of `ridge`, relaxed by `relaxation`.
    pub fn new(ridge: &Ridge, m: &Minimized, relaxation: &Relaxation) -> RelaxSummary {
        let x = ridge.model.sheet().positions(&m.q);
        let obs = crate::observe::ridge_observables(ridge, &x);
        let c = ridge.config;
        let profile = crate::observe::ridge_profile(ridge, &m.q);
        let (mid_strain, mid_curvature) = profile.near_midpoint();
        let fields = ridge.model.triangle_fields(&m.q);
        RelaxSummary {
            ridgesim_version: crate::VERSION.to_string(),
            config: c,
            solver: *relaxation,
            lambda: c.lambda,
            dihedral_deg: c.dihedral_deg,
            flanks: c.flanks,
            resolution: c.resolution,
            nodes: ridge.model.sheet().n_nodes(),
            triangles: ridge.model.sheet().mesh.triangles.len(),
            dofs: ridge.model.n_dofs(),
            energy: m.energies,
            bending_to_stretching: finite(m.energies.bending / m.energies.stretching),
            vertex_distance: obs.vertex_distance,
            vertex_insets: obs.insets,
            flank_displacement: obs.flank_displacement,
            sag: finite(crate::observe::sag(ridge, &x)),
            ridge_width: finite(profile.ridge_width()),
            longitudinal_radius: finite(profile.longitudinal_radius()),
            midpoint_strain: finite(mid_strain),
            midpoint_strain_scaled: finite(mid_strain * c.lambda.powf(-2.0 / 3.0)),
            midpoint_curvature: finite(mid_curvature),
            midpoint_curvature_scaled: finite(mid_curvature * c.lambda.cbrt()),
            vertex_core: Some(crate::observe::vertex_core_energies_of(ridge, &fields)),
            gauss_bonnet: Some(crate::observe::gauss_bonnet_of(ridge, &fields)),
            thickness_h: ridge.model.material.thickness(),
            gradient_norm: m.gradient_norm,
            last_energy_change: finite(m.last_energy_change),
            stable: m.stable,
            negative_eigenvalues: m.negative_eigenvalues,
            converged: m.is_result(),
            reason: m.reason,
            iterations: m.iterations,
            seconds: m.seconds,
            mesh_file: "sheet.vtu".into(),
        }
    }
}
