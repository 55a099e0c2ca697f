//! The buckling study of one ridge (docs/model.md §6–7): the load path from rest to the first
//! buckled state, the threshold, the fits of E(Δ), the observables at each named state, and
//! optional displacement-controlled states. What `ridgesim buckle` computes and summarises.

use super::finite;
use crate::analysis::{QuadraticFit, quadratic_fit, quadratic_fit_fixed_e0};
use crate::config::{Ridge, RidgeConfig};
use crate::energy::Energies;
use crate::load::{Checkpoint, LoadPath, LoadRun, LoadSettings, LoadStep};
use crate::observe::{
    GaussBonnet, NewRidges, RidgeProfile, VertexCoreEnergy, gauss_bonnet_of, new_ridges, ridge_profile, vertex_core_energies_of,
};
use crate::solve::SolveSettings;
use serde::{Deserialize, Serialize};

/// The resting state of the path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestSummary {
    /// E₀ = bending + stretching, κ.
    pub energy: f64,
    /// Its terms.
    pub energies: Energies,
    /// FWHM of |C_⊥| on the bisector, X.
    pub ridge_width: Option<f64>,
    /// Longitudinal radius of curvature of the ridge line over its middle half, X.
    #[serde(default)]
    pub longitudinal_radius: Option<f64>,
    /// Peak |ε_ss|/(h C_⊥) along the ridge (midpoint segments left out).
    pub max_ratio: f64,
    /// The elastic energy within 0.02, 0.05, 0.1 and 0.2 X of the vertices
    /// ([`crate::observe::vertex_core_energies`]); None in summaries made before 0.3.1.
    #[serde(default)]
    pub vertex_core: Option<[VertexCoreEnergy; 4]>,
    /// Gauss–Bonnet check of the vertices ([`crate::observe::gauss_bonnet`]); None in summaries
    /// made before 0.3.3.
    #[serde(default)]
    pub gauss_bonnet: Option<GaussBonnet>,
}

/// The threshold: the last certified pre-buckled state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThresholdSummary {
    /// C_P.
    pub load: f64,
    /// Δ_c (units of X).
    pub delta: f64,
    /// E_c = bending + stretching, κ.
    pub energy: f64,
    /// Its terms.
    pub energies: Energies,
    /// Peak |ε_ss|/(h C_⊥) along the ridge (cylinder value 0.61).
    pub max_ratio: f64,
    /// Where that peak sits, as a fraction of the ridge length from the nearer vertex
    /// (`RidgeProfile::max_ratio_position`): the position of the threshold, which converges
    /// along the ridge where the snap's landing does not (docs/full/studies/ridge_cells).
    #[serde(default)]
    pub max_ratio_position: Option<f64>,
    /// Mean ridge-line strain over the middle half.
    pub ridge_strain_mid: f64,
    /// Lowest eigenvalue of the exact Hessian, κ/X² (plain metric).
    pub lowest_eigenvalue: Option<f64>,
    /// C_P(first buckled)/C_P(threshold) − 1: how precisely the threshold load is known.
    pub load_precision: f64,
    /// The lowest eigenvalues recorded (`--modes K`).
    pub eigenvalues: Vec<f64>,
    /// The elastic energy within 0.02, 0.05, 0.1 and 0.2 X of the vertices
    /// ([`crate::observe::vertex_core_energies`]); None in summaries made before 0.3.1.
    #[serde(default)]
    pub vertex_core: Option<[VertexCoreEnergy; 4]>,
    /// Gauss–Bonnet check of the vertices ([`crate::observe::gauss_bonnet`]); None in summaries
    /// made before 0.3.3.
    #[serde(default)]
    pub gauss_bonnet: Option<GaussBonnet>,
}

/// A state after buckling or at a target Δ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSummary {
    /// C_P.
    pub load: f64,
    /// Δ.
    pub delta: f64,
    /// Bending + stretching, κ.
    pub energy: f64,
    /// Its terms.
    pub energies: Energies,
    /// Mean ridge-line strain over the middle half.
    pub ridge_strain_mid: f64,
    /// Gauss–Bonnet check of the vertices ([`crate::observe::gauss_bonnet`]); None in summaries
    /// made before 0.3.3.
    #[serde(default)]
    pub gauss_bonnet: Option<GaussBonnet>,
}

/// A displacement-controlled state (`--at-delta`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AtDeltaSummary {
    /// The Δ asked for.
    pub target: f64,
    /// The Δ reached.
    pub delta: f64,
    /// Δ λ^{−2/3}.
    pub delta_scaled: f64,
    /// C_P solved for.
    pub load: f64,
    /// Bending + stretching, κ.
    pub energy: f64,
    /// Its terms.
    pub energies: Energies,
    /// Mean ridge-line strain over the middle half.
    pub ridge_strain_mid: f64,
    /// Peak |ε_ss|/(h C_⊥).
    pub max_ratio: f64,
    /// FWHM of |C_⊥| on the bisector.
    pub ridge_width: Option<f64>,
    /// The files written for it.
    pub files: Vec<String>,
}

/// Where a buckling run's time went (issue 30 item 5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuckleTimings {
    /// The load path, by phase.
    pub path: crate::load::PathTimings,
    /// The displacement-controlled states (`at_delta`), seconds.
    pub at_delta_seconds: f64,
    /// Profiles, new ridges, vertex cores and fits after the path, seconds.
    pub observables_seconds: f64,
}

/// The summary of a buckling run (`summary.json` of `ridgesim buckle`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuckleSummary {
    /// The ridgesim version that made it.
    pub ridgesim_version: String,
    /// The full ridge configuration.
    pub config: RidgeConfig,
    /// The load-path settings.
    pub load_settings: LoadSettings,
    /// The resting branch the path started from (None: a caller's own start state).
    pub start: Option<crate::solve::relax::Start>,
    /// A shell: the relaxed resting ridge made the stress-free reference state (metric and
    /// curvature), then loaded like the ridge (docs/model.md §4, paper §4.4.3).
    #[serde(default)]
    pub shell: bool,
    /// E_c − E₀, the work done on the sheet up to the threshold, κ.
    #[serde(default)]
    pub work: Option<f64>,
    /// Mesh nodes.
    pub nodes: usize,
    /// The resting state.
    pub rest: RestSummary,
    /// Equilibria on the path (the rest state not counted).
    pub steps: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Where the time went: the load path's phases ([`crate::load::PathTimings`]) and the
    /// observables after it (None in summaries made before 0.3.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timings: Option<BuckleTimings>,
    /// Whether the ridge buckled within the load steps allowed.
    pub buckled: bool,
    /// The threshold (None when it did not buckle).
    pub threshold: Option<ThresholdSummary>,
    /// The first buckled state.
    pub buckled_state: Option<StateSummary>,
    /// E_c/E₀.
    pub energy_ratio: Option<f64>,
    /// Where the new ridge's longitudinal curvature peaks, as a fraction of the ridge length from
    /// the nearer vertex.
    pub buckle_position: Option<f64>,
    /// The new ridges of the first buckled state (docs/model.md §7): patches where C_uu changed
    /// from the threshold by at least half the resting ridge's midpoint |C_⊥|.
    #[serde(default)]
    pub new_ridges: Option<NewRidges>,
    /// Γ of the free fit E = E₀ + ½Γ(Δ−Δ₀)² over the pre-buckled path.
    pub gamma: Option<f64>,
    /// Δ₀ of the free fit.
    pub delta0: Option<f64>,
    /// E₀ of the free fit.
    pub fit_e0: Option<f64>,
    /// rms residual of the free fit / E₀ (resting energy; for a shell, the ridge's).
    pub fit_rms_relative: Option<f64>,
    /// The free fit in full.
    pub fit: Option<QuadraticFit>,
    /// The fit with E₀ fixed to the resting energy (the paper's form).
    pub fit_fixed_e0: Option<QuadraticFit>,
    /// Displacement-controlled states.
    pub at_delta: Vec<AtDeltaSummary>,
}

/// A buckling run: the path, the displacement-controlled states, the summary, and the profile
/// of each named state.
pub struct Buckling {
    /// The load path.
    pub path: LoadPath,
    /// The states at the Δ asked for, in order.
    pub at_delta: Vec<LoadStep>,
    /// The summary.
    pub summary: BuckleSummary,
    /// Named states (`rest`, `threshold`, `buckled`, `delta_K`) with their profiles.
    pub states: Vec<NamedState>,
}

/// A state worth writing, with its ridge-line and bisector profiles.
pub struct NamedState {
    /// `rest`, `threshold`, `buckled` or `delta_K`.
    pub name: String,
    /// The equilibrium.
    pub step: LoadStep,
    /// Its profiles.
    pub profile: RidgeProfile,
    /// Cell fields of this state beyond the standard ones of [`crate::io::state::state_vtu`]
    /// (the buckled state: `curvature_uu_change` from the threshold and the `new_ridge` labels).
    pub cells: Vec<crate::io::vtu::DataArray>,
}

impl NamedState {
    /// The state as a .vtu mesh: the standard point and cell fields plus [`NamedState::cells`].
    /// `ridge` must be at this state's load.
    pub fn vtu(&self, ridge: &Ridge, meta: &impl Serialize) -> crate::io::vtu::VtuMesh {
        let mut vtu = crate::io::state::state_vtu(ridge, &self.step.q, meta);
        vtu.cell_data.extend(self.cells.iter().cloned());
        vtu
    }
}

pub use crate::load::set_load;

fn profile_of(ridge: &mut Ridge, step: &LoadStep) -> RidgeProfile {
    set_load(ridge, step.load);
    ridge_profile(ridge, &step.q)
}

/// Run the load path of `ridge` from `start` to the first buckled state, then solve for the
/// states at each Δ of `at_delta` (displacement control, to 1e-4 relative), and summarise.
/// A path that does not buckle within `load.max_steps` is not an error here: the summary says
/// `buckled: false` (the caller decides).
pub fn buckle(
    ridge: &mut Ridge,
    start: &[f64],
    solve: SolveSettings,
    load: LoadSettings,
    at_delta: &[f64],
    on_step: &mut dyn FnMut(&LoadStep),
) -> Result<Buckling, crate::Error> {
    buckle_resumable(ridge, start, solve, load, at_delta, on_step, None, None)
}

/// [`buckle`], handing the load path's [`Checkpoint`]s to `checkpoint` (see
/// [`LoadRun::checkpoint`]) and, given `resume`, continuing the path from that checkpoint
/// instead of starting it at `start` (the caller checks that it was made with this ridge and
/// these settings). The result equals the uninterrupted run's except for timings.
#[allow(clippy::too_many_arguments)]
pub fn buckle_resumable(
    ridge: &mut Ridge,
    start: &[f64],
    solve: SolveSettings,
    load: LoadSettings,
    at_delta: &[f64],
    on_step: &mut dyn FnMut(&LoadStep),
    checkpoint: Option<&mut dyn FnMut(&Checkpoint)>,
    resume: Option<Checkpoint>,
) -> Result<Buckling, crate::Error> {
    let t0 = std::time::Instant::now();
    // A persistent shape imperfection changes the stress-free state before anything is solved
    // (a reference state, but not a shell's).
    let shell = ridge.model.reference.is_some();
    crate::load::shape_imperfection(ridge, load.shape_imperfection, load.seed);
    let (path, controlled, path_timings, at_delta_seconds) = {
        let mut run = LoadRun::new(ridge, solve, load, on_step);
        if let Some(f) = checkpoint {
            run.checkpoint = Some(f);
        }
        let path = match resume {
            Some(cp) => run.resume(cp)?,
            None => run.run(start)?,
        };
        let t = std::time::Instant::now();
        let mut controlled = Vec::new();
        if path.threshold.is_some() {
            for &target in at_delta {
                controlled.push(run.at_delta(&path, target, 1e-4)?);
            }
        }
        (path, controlled, run.timings, t.elapsed().as_secs_f64())
    };
    let t_observe = std::time::Instant::now();
    let config = ridge.config;
    let e_rest = path.rest.energies.elastic();
    let rest_profile = profile_of(ridge, &path.rest);
    let rest_fields = ridge.model.triangle_fields(&path.rest.q);
    let mut states = vec![NamedState { name: "rest".into(), step: path.rest.clone(), profile: rest_profile, cells: Vec::new() }];
    let mut summary = BuckleSummary {
        ridgesim_version: crate::VERSION.to_string(),
        config,
        load_settings: load,
        start: None,
        shell,
        work: None,
        nodes: ridge.model.sheet().n_nodes(),
        rest: RestSummary {
            energy: e_rest,
            energies: path.rest.energies,
            ridge_width: finite(states[0].profile.ridge_width()),
            longitudinal_radius: finite(states[0].profile.longitudinal_radius()),
            max_ratio: states[0].profile.max_ratio(),
            vertex_core: Some(vertex_core_energies_of(ridge, &rest_fields)),
            gauss_bonnet: Some(gauss_bonnet_of(ridge, &rest_fields)),
        },
        steps: path.steps.len(),
        seconds: 0.0,
        timings: None,
        buckled: path.buckled.is_some(),
        threshold: None,
        buckled_state: None,
        energy_ratio: None,
        buckle_position: None,
        new_ridges: None,
        gamma: None,
        delta0: None,
        fit_e0: None,
        fit_rms_relative: None,
        fit: None,
        fit_fixed_e0: None,
        at_delta: Vec::new(),
    };
    if let (Some(ti), Some(bi)) = (path.threshold, path.buckled) {
        let (th, bk) = (&path.steps[ti], &path.steps[bi]);
        let th_profile = profile_of(ridge, th);
        let bk_profile = profile_of(ridge, bk);
        let e_c = th.energies.elastic();
        // Each state's per-triangle fields once, for its vertex cores, Gauss–Bonnet and the new ridges.
        let (th_fields, bk_fields) = (ridge.model.triangle_fields(&th.q), ridge.model.triangle_fields(&bk.q));
        summary.threshold = Some(ThresholdSummary {
            load: th.load,
            delta: th.delta,
            energy: e_c,
            energies: th.energies,
            max_ratio: th_profile.max_ratio(),
            max_ratio_position: finite(th_profile.max_ratio_position()),
            ridge_strain_mid: th.ridge_strain,
            lowest_eigenvalue: th.lowest_eigenvalue,
            load_precision: bk.load / th.load - 1.0,
            eigenvalues: th.eigenvalues.clone(),
            vertex_core: Some(vertex_core_energies_of(ridge, &th_fields)),
            gauss_bonnet: Some(gauss_bonnet_of(ridge, &th_fields)),
        });
        summary.buckled_state = Some(StateSummary {
            load: bk.load,
            delta: bk.delta,
            energy: bk.energies.elastic(),
            energies: bk.energies,
            ridge_strain_mid: bk.ridge_strain,
            gauss_bonnet: Some(gauss_bonnet_of(ridge, &bk_fields)),
        });
        // A shell rests at zero energy: the ratio is meaningless there, the work is not.
        summary.energy_ratio = if summary.shell { None } else { finite(e_c / e_rest) };
        summary.work = finite(e_c - e_rest);
        summary.buckle_position = finite(bk_profile.buckle_position());
        let (_, rest_mid_curvature) = states[0].profile.near_midpoint();
        let mut buckled_cells = Vec::new();
        if rest_mid_curvature.is_finite() && rest_mid_curvature > 0.0 {
            let (before, after) = (&th_fields.curvature, &bk_fields.curvature);
            let sheet = ridge.model.sheet();
            let area: Vec<f64> = sheet.stretch.iter().map(|s| s.area).collect();
            let found = new_ridges(&sheet.mesh, &area, before, after, rest_mid_curvature);
            let cell = |name: &str, values: Vec<f64>| crate::io::vtu::DataArray { name: name.into(), components: 1, values };
            buckled_cells.push(cell("curvature_uu_change", after.iter().zip(before).map(|(a, b)| a[0] - b[0]).collect()));
            buckled_cells.push(cell("new_ridge", found.labels.iter().map(|&l| l as f64).collect()));
            summary.new_ridges = Some(found);
        }
        // E(Δ) over the rest state and the pre-buckled path up to the threshold.
        let pre: Vec<&LoadStep> = std::iter::once(&path.rest).chain(path.steps[..=ti].iter().filter(|s| !s.buckled)).collect();
        let (d, e): (Vec<f64>, Vec<f64>) = pre.iter().map(|s| (s.delta, s.energies.elastic())).unzip();
        summary.fit = quadratic_fit(&d[1..], &e[1..]);
        summary.fit_fixed_e0 = quadratic_fit_fixed_e0(&d[1..], &e[1..], e_rest);
        if let Some(f) = summary.fit {
            (summary.gamma, summary.delta0, summary.fit_e0) = (Some(f.gamma), Some(f.delta0), Some(f.e0));
            summary.fit_rms_relative = finite(f.rms / load.energy_scale.unwrap_or(e_rest));
        }
        states.push(NamedState { name: "threshold".into(), step: th.clone(), profile: th_profile, cells: Vec::new() });
        states.push(NamedState { name: "buckled".into(), step: bk.clone(), profile: bk_profile, cells: buckled_cells });
        for (k, (s, &target)) in controlled.iter().zip(at_delta).enumerate() {
            let profile = profile_of(ridge, s);
            let name = format!("delta_{k}");
            summary.at_delta.push(AtDeltaSummary {
                target,
                delta: s.delta,
                delta_scaled: s.delta * config.lambda.powf(-2.0 / 3.0),
                load: s.load,
                energy: s.energies.elastic(),
                energies: s.energies,
                ridge_strain_mid: s.ridge_strain,
                max_ratio: profile.max_ratio(),
                ridge_width: finite(profile.ridge_width()),
                files: vec![format!("{name}.vtu"), format!("profile_{name}.csv"), format!("bisector_{name}.csv")],
            });
            states.push(NamedState { name, step: s.clone(), profile, cells: Vec::new() });
        }
    }
    summary.timings = Some(BuckleTimings { path: path_timings, at_delta_seconds, observables_seconds: t_observe.elapsed().as_secs_f64() });
    summary.seconds = t0.elapsed().as_secs_f64();
    Ok(Buckling { path, at_delta: controlled, summary, states })
}

/// Make `ridge` a shell (docs/model.md §4): relax it with `relaxation`, then take that resting
/// state as the stress-free reference (metric and curvature), so its energy there is zero.
/// Returns the resting state (the shell's start) and the ridge's resting energy, the energy
/// scale of the shell's load path ([`LoadSettings::energy_scale`]).
pub fn make_shell(ridge: &mut Ridge, relaxation: &crate::solve::relax::Relaxation) -> Result<(Vec<f64>, f64), crate::Error> {
    let rest = relaxation.run(ridge)?;
    if !rest.is_result() {
        return Err(crate::Error::Failed("the resting ridge that the shell is made from is not a certified minimum".into()));
    }
    let x = ridge.model.sheet().positions(&rest.q);
    ridge.model.reference = Some(crate::energy::Reference::from_configuration(ridge.model.sheet(), &x));
    Ok((rest.q, rest.energies.total))
}

/// The load path as CSV, one row per equilibrium (the rest state first); `modes` columns
/// eig_1..eig_K of recorded eigenvalues.
pub fn path_csv(path: &LoadPath, modes: usize) -> String {
    let mut csv = String::from(
        "load_cp,delta,energy_bending,energy_stretching,energy_potential,lowest_eigenvalue,stable,ridge_strain_mid,buckled,iterations,solve_seconds,eigen_seconds,midpoint_curvature,max_ratio,flank_displacement_plus,flank_displacement_minus",
    );
    for j in 1..=modes {
        csv += &format!(",eig_{j}");
    }
    csv += "\n";
    for s in std::iter::once(&path.rest).chain(&path.steps) {
        let eig: String = (0..modes).map(|j| s.eigenvalues.get(j).map_or(",".to_string(), |v| format!(",{v:e}"))).collect();
        csv += &format!(
            "{:e},{:e},{},{},{},{},{},{},{},{},{:.3},{:.3},{},{},{},{}{eig}\n",
            s.load,
            s.delta,
            s.energies.bending,
            s.energies.stretching,
            s.energies.potential,
            s.lowest_eigenvalue.map_or(String::new(), |v| format!("{v:e}")),
            s.stable,
            s.ridge_strain,
            s.buckled,
            s.iterations,
            s.solve_seconds,
            s.eigen_seconds,
            s.midpoint_curvature,
            s.max_ratio,
            s.flank_displacement[0],
            s.flank_displacement[1]
        );
    }
    csv
}

/// The new ridges of a buckling run already written to `dir` (`ridgesim buckle --out DIR` or a
/// study case), read back from its `threshold.vtu`, `buckled.vtu` and `profile_rest.csv`: what
/// [`BuckleSummary::new_ridges`] holds for runs written since it exists, for the ones before.
pub fn new_ridges_of_run(dir: &std::path::Path) -> Result<NewRidges, crate::Error> {
    use crate::io::vtu::read_vtu;
    let read = |name: &str| read_vtu(&dir.join(name)).map_err(|e| crate::Error::Failed(e.to_string()));
    let (threshold, buckled) = (read("threshold.vtu")?, read("buckled.vtu")?);
    let missing = |what: &str| crate::Error::Failed(format!("{}: no {what} (not a ridgesim state)", dir.display()));
    let material = threshold.point_array("material").ok_or_else(|| missing("point field material"))?;
    let m = material.components.max(2);
    let mesh = crate::mesh::Mesh {
        material: material.values.chunks_exact(m).map(|p| [p[0], p[1]]).collect(),
        triangles: threshold.triangles.clone(),
    };
    let curvature = |v: &crate::io::vtu::VtuMesh| -> Result<Vec<[f64; 3]>, crate::Error> {
        let a = v.cell_array("curvature").ok_or_else(|| missing("cell field curvature"))?;
        Ok(a.values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    };
    let area = threshold.cell_array("area").ok_or_else(|| missing("cell field area"))?.values.clone();
    let line = crate::io::table::Csv::read(&dir.join("profile_rest.csv"))?;
    let names = ["s", "strain_ss", "curvature_perp", "curvature_ss"];
    if let Some(absent) = names.iter().find(|n| !line.columns.iter().any(|c| c == *n)) {
        return Err(missing(&format!("column {absent} in profile_rest.csv")));
    }
    let [s, strain, perp, longitudinal] = names.map(|n| line.column(n));
    let rest = RidgeProfile::new(s, strain, perp, longitudinal, 1.0, vec![], vec![]);
    let (_, reference) = rest.near_midpoint();
    Ok(new_ridges(&mesh, &area, &curvature(&threshold)?, &curvature(&buckled)?, reference))
}
