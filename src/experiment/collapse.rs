//! Experiments across thicknesses. The collapse of the bisector curvature profile at equal
//! rescaled load (docs/model.md §7, paper §4.3): at the same Δ·λ^{−2/3} the profiles C_⊥·λ^{1/3}
//! against v·λ^{−1/3} of different λ fall on one curve.

use crate::config::RidgeConfig;
use crate::load::{LoadRun, LoadSettings, LoadStep};
use crate::observe::ridge_profile;
use crate::solve::SolveSettings;

/// One rescaled bisector profile at a displacement-controlled state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseCurve {
    /// Thickness λ.
    pub lambda: f64,
    /// Δ·λ^{−2/3} asked for.
    pub scaled_delta: f64,
    /// The state reached: Δ, C_P and energies.
    pub delta: f64,
    /// C_P reached.
    pub load: f64,
    /// Bending + stretching energy, κ.
    pub energy: f64,
    /// v·λ^{−1/3} (v ≥ 0, across the ridge along the bisector) and C_⊥·λ^{1/3}.
    pub v_scaled: Vec<f64>,
    /// C_⊥·λ^{1/3} at each `v_scaled`.
    pub curvature_scaled: Vec<f64>,
}

/// How far the curves of one Δ·λ^{−2/3} are from one another.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseSpread {
    /// The Δ·λ^{−2/3} compared at.
    pub scaled_delta: f64,
    /// Largest (max − min)/mean of C_⊥·λ^{1/3} over the λ, on the grid v·λ^{−1/3} ∈ [v_min, v_max].
    pub max_relative_spread: f64,
    /// The same at the ridge-line (v = 0, the first point off it), where the mesh's midpoint
    /// dimple (docs/model.md §3) depresses C_⊥: reported, not part of the range by default.
    pub spread_at_ridge: f64,
    /// (max − min)/mean of the profiles' peak values, and the peak positions v·λ^{−1/3}.
    pub peak_spread: f64,
    /// Peak positions v·λ^{−1/3}, one per λ.
    pub peak_positions: Vec<f64>,
    /// Lower end of the compared range of v·λ^{−1/3}.
    pub v_min: f64,
    /// Upper end of the compared range of v·λ^{−1/3}.
    pub v_max: f64,
}

/// Per-λ outcome of the load path: threshold Δ_c·λ^{−2/3} and the time it took.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseRun {
    /// Thickness λ.
    pub lambda: f64,
    /// Mesh nodes.
    pub nodes: usize,
    /// Δ_c·λ^{−2/3} at the threshold (None: not reached).
    pub threshold_scaled_delta: Option<f64>,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// The collapse experiment's outcome: per-λ runs, the rescaled curves and their spreads.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collapse {
    /// Per-λ load paths.
    pub runs: Vec<CollapseRun>,
    /// The rescaled profiles, per λ and Δ·λ^{−2/3}.
    pub curves: Vec<CollapseCurve>,
    /// Their spreads, per Δ·λ^{−2/3}.
    pub spreads: Vec<CollapseSpread>,
}

/// Linear interpolation of (x, y) sorted by x at t (clamped to the ends).
fn interpolate(x: &[f64], y: &[f64], t: f64) -> f64 {
    let k = x.partition_point(|&a| a < t);
    if k == 0 {
        return y[0];
    }
    if k >= x.len() {
        return y[x.len() - 1];
    }
    let w = (t - x[k - 1]) / (x[k] - x[k - 1]);
    y[k - 1] + w * (y[k] - y[k - 1])
}

/// (max − min)/mean of values.
fn relative_range(vals: &[f64]) -> f64 {
    let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    (hi - lo) / mean.abs().max(1e-300)
}

/// Spread of a set of curves: the largest relative range over `points` + 1 grid values in
/// [v_min, v_max], and the relative range at v = 0.
pub fn spread(curves: &[&CollapseCurve], v_min: f64, v_max: f64, points: usize) -> (f64, f64) {
    let at = |t: f64| relative_range(&curves.iter().map(|c| interpolate(&c.v_scaled, &c.curvature_scaled, t)).collect::<Vec<_>>());
    let max = (0..=points).map(|i| at(v_min + (v_max - v_min) * i as f64 / points as f64)).fold(0.0, f64::max);
    (max, at(0.0))
}

/// Peak value and its position of a curve.
fn peak(c: &CollapseCurve) -> (f64, f64) {
    c.v_scaled.iter().zip(&c.curvature_scaled).fold((f64::NEG_INFINITY, 0.0), |best, (&v, &k)| if k > best.0 { (k, v) } else { best })
}

/// Run the load path at each λ (same geometry and resolution as `base`), then solve, by
/// displacement control, for the states at each Δ·λ^{−2/3} and rescale their bisector profiles.
/// `on_run` reports each finished λ (progress).
pub fn collapse(
    base: &RidgeConfig,
    lambdas: &[f64],
    scaled: &[f64],
    load: &LoadSettings,
    solve: &SolveSettings,
    v_min: f64,
    v_max: f64,
    on_run: &mut dyn FnMut(&CollapseRun),
) -> Result<Collapse, crate::Error> {
    let mut runs = Vec::new();
    let mut curves = Vec::new();
    for &lambda in lambdas {
        let t = std::time::Instant::now();
        let config = RidgeConfig { lambda, ..*base };
        let mut ridge = config.build()?;
        let start = ridge.rest_guess();
        let mut quiet = |_: &LoadStep| {};
        let mut run = LoadRun::new(&mut ridge, *solve, *load, &mut quiet);
        let path = run.run(&start)?;
        let l23 = lambda.powf(2.0 / 3.0);
        let threshold_scaled_delta = path.threshold.map(|k| path.steps[k].delta / l23);
        for &s in scaled {
            let step = run.at_delta(&path, s * l23, 1e-4)?;
            let profile = ridge_profile(run.ridge, &step.q);
            let mut points: Vec<(f64, f64)> = profile
                .bisector_v
                .iter()
                .zip(&profile.bisector_curvature)
                .filter(|(v, _)| **v >= 0.0)
                .map(|(v, c)| (v / lambda.cbrt(), c.abs() * lambda.cbrt()))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            curves.push(CollapseCurve {
                lambda,
                scaled_delta: s,
                delta: step.delta,
                load: step.load,
                energy: step.energies.elastic(),
                v_scaled: points.iter().map(|p| p.0).collect(),
                curvature_scaled: points.iter().map(|p| p.1).collect(),
            });
        }
        let r =
            CollapseRun { lambda, nodes: run.ridge.model.sheet().n_nodes(), threshold_scaled_delta, seconds: t.elapsed().as_secs_f64() };
        on_run(&r);
        runs.push(r);
    }
    let spreads = scaled
        .iter()
        .map(|&s| {
            let set: Vec<&CollapseCurve> = curves.iter().filter(|c| c.scaled_delta == s).collect();
            let (max_relative_spread, spread_at_ridge) = spread(&set, v_min, v_max, 200);
            let peaks: Vec<(f64, f64)> = set.iter().map(|c| peak(c)).collect();
            CollapseSpread {
                scaled_delta: s,
                max_relative_spread,
                spread_at_ridge,
                peak_spread: relative_range(&peaks.iter().map(|p| p.0).collect::<Vec<_>>()),
                peak_positions: peaks.iter().map(|p| p.1).collect(),
                v_min,
                v_max,
            }
        })
        .collect();
    Ok(Collapse { runs, curves, spreads })
}

/// One displacement-controlled state of the experiment (the curves without their points).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseState {
    /// Thickness λ.
    pub lambda: f64,
    /// Δ·λ^{−2/3} asked for.
    pub scaled_delta: f64,
    /// Δ reached.
    pub delta: f64,
    /// C_P.
    pub load: f64,
    /// Bending + stretching energy, κ.
    pub energy: f64,
}

/// `summary.json` of `ridgesim collapse`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseSummary {
    /// The ridgesim version that made it.
    pub ridgesim_version: String,
    /// The base configuration (λ varies).
    pub config: RidgeConfig,
    /// The thicknesses compared.
    pub lambdas: Vec<f64>,
    /// The rescaled loads Δ·λ^{−2/3} compared at.
    pub scaled: Vec<f64>,
    /// The load-path settings.
    pub load_settings: LoadSettings,
    /// Per-λ runs.
    pub runs: Vec<CollapseRun>,
    /// Per-Δ·λ^{−2/3} spreads.
    pub spreads: Vec<CollapseSpread>,
    /// The states compared.
    pub states: Vec<CollapseState>,
    /// Wall time, seconds.
    pub seconds: f64,
    /// The profiles' file, beside the summary.
    pub profiles_file: String,
}

impl Collapse {
    /// The summary of this outcome.
    pub fn summary(&self, base: &RidgeConfig, lambdas: &[f64], scaled: &[f64], load: &LoadSettings, seconds: f64) -> CollapseSummary {
        CollapseSummary {
            ridgesim_version: crate::VERSION.to_string(),
            config: *base,
            lambdas: lambdas.to_vec(),
            scaled: scaled.to_vec(),
            load_settings: *load,
            runs: self.runs.clone(),
            spreads: self.spreads.clone(),
            states: self
                .curves
                .iter()
                .map(|c| CollapseState { lambda: c.lambda, scaled_delta: c.scaled_delta, delta: c.delta, load: c.load, energy: c.energy })
                .collect(),
            seconds,
            profiles_file: "collapse.csv".into(),
        }
    }

    /// The rescaled profiles as CSV: lambda, scaled_delta, v_scaled, curvature_scaled.
    pub fn csv(&self) -> String {
        let mut csv = String::from("lambda,scaled_delta,v_scaled,curvature_scaled\n");
        for c in &self.curves {
            for (v, k) in c.v_scaled.iter().zip(&c.curvature_scaled) {
                csv += &format!("{:e},{},{},{}\n", c.lambda, c.scaled_delta, v, k);
            }
        }
        csv
    }
}
