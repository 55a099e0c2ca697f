//! The typed summary of a normal-mode computation at an equilibrium (the `modes` command's
//! summary.json and modes.csv; docs/model.md §8–9, paper §4.3.1). The JSON keys are those of the
//! README's section `ridgesim modes`.

use super::{EigenMethod, Metric, ModeSettings, ModeShape, Modes, mode_shape};
use crate::config::{Ridge, RidgeConfig};
use crate::energy::{Energies, Model};
use crate::load::LoadStep;
use serde::{Deserialize, Serialize};

/// One mode: its eigenvalue, residual and shape descriptors (a row of modes.csv).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeSummary {
    /// 1-based position in ascending order.
    pub index: usize,
    /// Eigenvalue (K in κ/X² or ω in κ/X⁴).
    pub eigenvalue: f64,
    /// ‖A y − λ y‖ of the pair in the standard form.
    pub residual: f64,
    /// [`ModeShape::participation_ratio`].
    pub participation_ratio: f64,
    /// [`ModeShape::centre`].
    pub centre: f64,
    /// [`ModeShape::from_vertex`].
    pub from_vertex: f64,
    /// [`ModeShape::ridge_fraction`].
    pub ridge_fraction: f64,
    /// [`ModeShape::ridge_sign_changes`].
    pub ridge_sign_changes: Option<usize>,
    /// [`ModeShape::amplitude`] C.
    pub amplitude: f64,
    /// eigenvalue / C²: the mesh-independent spring constant K_δ of W = ½ K_δ C².
    pub amplitude_stiffness: f64,
}

impl ModeSummary {
    /// The columns of modes.csv, in order (the keys of a mode in summary.json).
    pub const COLUMNS: [&'static str; 10] = [
        "index",
        "eigenvalue",
        "residual",
        "participation_ratio",
        "centre",
        "from_vertex",
        "ridge_fraction",
        "ridge_sign_changes",
        "amplitude",
        "amplitude_stiffness",
    ];

    /// The summary of mode `index` (1-based) with this eigenvalue, residual and shape.
    pub fn new(index: usize, eigenvalue: f64, residual: f64, shape: &ModeShape) -> ModeSummary {
        ModeSummary {
            index,
            eigenvalue,
            residual,
            participation_ratio: shape.participation_ratio,
            centre: shape.centre,
            from_vertex: shape.from_vertex,
            ridge_fraction: shape.ridge_fraction,
            ridge_sign_changes: shape.ridge_sign_changes,
            amplitude: shape.amplitude,
            amplitude_stiffness: eigenvalue / (shape.amplitude * shape.amplitude),
        }
    }

    /// The modes.csv row: [`Self::COLUMNS`] as JSON numbers (`null` for no sign count).
    pub fn csv_row(&self) -> String {
        let v = serde_json::to_value(self).unwrap_or_default();
        Self::COLUMNS.iter().map(|k| v[*k].to_string()).collect::<Vec<_>>().join(",")
    }
}

/// Each mode's summary row and its shape (the shape's fields go to the .vtu).
pub fn mode_rows(model: &Model, q: &[f64], modes: &Modes) -> Vec<(ModeSummary, ModeShape)> {
    modes
        .eigenvalues
        .iter()
        .enumerate()
        .map(|(j, &l)| {
            let shape = mode_shape(model, q, &modes.vectors[j]);
            (ModeSummary::new(j + 1, l, modes.residuals[j], &shape), shape)
        })
        .collect()
}

/// The inertia certificate: the number of eigenvalues below τ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// τ, just above the highest eigenvalue returned.
    pub tau: f64,
    /// Eigenvalues below τ by the inertia of A − τI.
    pub eigenvalues_below: usize,
}

/// Work counts of the equilibrium and of the modes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeSolves {
    /// Newton solves on the way to the equilibrium.
    pub equilibrium_newton_solves: usize,
    /// [`Modes::applications`].
    pub applications: usize,
    /// [`Modes::factorizations`].
    pub factorizations: usize,
}

/// Wall times, seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeTimings {
    /// Reaching the equilibrium (rest and load steps).
    pub equilibrium: f64,
    /// The normal modes.
    pub modes: f64,
    /// Of which in LDLᵀ factorisations.
    pub factorizations: f64,
}

/// The summary of the lowest modes at an equilibrium (summary.json of `ridgesim modes`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModesSummary {
    /// The crate version that computed it.
    pub ridgesim_version: String,
    /// The ridge configuration.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Reduced degrees of freedom.
    pub dofs: usize,
    /// Tip load C_P of the equilibrium.
    pub load: f64,
    /// Inward vertex displacement Δ of the equilibrium (units of X).
    pub delta: f64,
    /// Its energy terms.
    pub energies: Energies,
    /// Certified minimum (LDLᵀ inertia).
    pub stable: bool,
    /// Mean ridge-line strain over the middle half of the ridge.
    pub ridge_strain_mid: f64,
    /// The ridge-line strain collapsed on the way (docs/model.md §6): the state is past buckling.
    pub buckled: bool,
    /// The eigenproblem.
    pub metric: Metric,
    /// Units of the eigenvalues.
    pub units: String,
    /// The method.
    pub method: EigenMethod,
    /// Modes asked for.
    pub count: usize,
    /// Eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    /// Negative eigenvalues of the Hessian (inertia; null where it broke down).
    pub negative_eigenvalues: Option<usize>,
    /// The shift σ used.
    pub shift: f64,
    /// The inertia certificate (null when not certified).
    pub certificate: Option<Certificate>,
    /// Pairs that met the convergence criterion.
    pub converged: usize,
    /// Upper bound on ‖A‖₂, the scale of the residuals.
    pub operator_norm: f64,
    /// Per mode.
    pub modes: Vec<ModeSummary>,
    /// Work counts.
    pub solves: ModeSolves,
    /// Wall times.
    pub seconds: ModeTimings,
    /// The .vtu file with the mode fields, beside summary.json.
    pub mode_file: String,
}

impl ModesSummary {
    /// The summary of `modes` (computed with `settings`) at the equilibrium `state` of `ridge`,
    /// with the per-mode `rows` ([`mode_rows`]) and the equilibrium's cost (Newton solves,
    /// seconds).
    pub fn new(
        ridge: &Ridge,
        state: &LoadStep,
        modes: &Modes,
        settings: &ModeSettings,
        rows: Vec<ModeSummary>,
        equilibrium: (usize, f64),
    ) -> ModesSummary {
        ModesSummary {
            ridgesim_version: env!("CARGO_PKG_VERSION").to_string(),
            config: ridge.config,
            nodes: ridge.model.sheet().n_nodes(),
            dofs: ridge.model.n_dofs(),
            load: state.load,
            delta: state.delta,
            energies: state.energies,
            stable: state.stable,
            ridge_strain_mid: state.ridge_strain,
            buckled: state.buckled,
            metric: modes.metric,
            units: modes.metric.units().to_string(),
            method: settings.method,
            count: settings.count,
            eigenvalues: modes.eigenvalues.clone(),
            negative_eigenvalues: modes.negative_eigenvalues,
            shift: modes.shift,
            certificate: modes.certificate.map(|(tau, eigenvalues_below)| Certificate { tau, eigenvalues_below }),
            converged: modes.converged,
            operator_norm: modes.operator_norm,
            modes: rows,
            solves: ModeSolves {
                equilibrium_newton_solves: equilibrium.0,
                applications: modes.applications,
                factorizations: modes.factorizations,
            },
            seconds: ModeTimings { equilibrium: equilibrium.1, modes: modes.seconds, factorizations: modes.factor_seconds },
            mode_file: "modes.vtu".to_string(),
        }
    }

    /// modes.csv: a header of [`ModeSummary::COLUMNS`] and one row per mode.
    pub fn csv(&self) -> String {
        let mut csv = ModeSummary::COLUMNS.join(",") + "\n";
        for m in &self.modes {
            csv += &(m.csv_row() + "\n");
        }
        csv
    }

    /// The human-readable report (what `ridgesim modes` prints without --json).
    pub fn report(&self) -> String {
        let c = &self.config;
        let mut s = format!(
            "ridgesim {} modes: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes, {} dofs)\n",
            self.ridgesim_version,
            c.lambda,
            c.dihedral_deg,
            c.flanks.name(),
            c.resolution,
            self.nodes,
            self.dofs
        );
        s += &format!(
            "  equilibrium: C_P = {:.4e}  Δ = {:.5e}  E = {:.6}  {}{}  ({} Newton solves, {:.1} s)\n",
            self.load,
            self.delta,
            self.energies.elastic(),
            if self.stable { "certified minimum" } else { "NOT a certified minimum" },
            if self.buckled { ", buckled" } else { "" },
            self.solves.equilibrium_newton_solves,
            self.seconds.equilibrium
        );
        let certificate = self
            .certificate
            .map_or(String::new(), |c| format!(", inertia: {} eigenvalues below τ = {:.6e} (certified)", c.eigenvalues_below, c.tau));
        s += &format!(
            "  {} lowest modes, {} metric ({}), {}: σ = {:.3e}, {} negative eigenvalue(s){certificate}, {:.2} s\n",
            self.count,
            self.metric.name(),
            self.units,
            self.method.description(),
            self.shift,
            self.negative_eigenvalues.map_or("?".to_string(), |n| n.to_string()),
            self.seconds.modes
        );
        s += "     k   eigenvalue        ‖Av−λv‖    PR      centre   from vertex   on ridge   sign changes   K/C² (κ/X²)\n";
        for m in &self.modes {
            s += &format!(
                "  {:>4}   {:<15.9e}  {:.2e}   {:.3}   {:.3}    {:.3}         {:.3}      {:<12}   {:.4e}\n",
                m.index,
                m.eigenvalue,
                m.residual,
                m.participation_ratio,
                m.centre,
                m.from_vertex,
                m.ridge_fraction,
                m.ridge_sign_changes.map_or("—".to_string(), |c| c.to_string()),
                m.amplitude_stiffness
            );
        }
        s
    }
}
