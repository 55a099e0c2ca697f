//! Loading and buckling (docs/model.md §4 tip potential, §6): the load C_P raised on an adaptive
//! geometric schedule, each equilibrium continued from the last and certified; the threshold
//! refined by bisection on C_P. [`LoadRun`] also gives single equilibria on that path: at a
//! target load ([`LoadRun::at_load`]) and at a target vertex displacement Δ
//! ([`LoadRun::to_delta`], [`LoadRun::at_delta`]).

use crate::config::Ridge;
use crate::energy::{Energies, TipLoad};
use crate::error::{ErrorClass, InputError};
use crate::observe::{RidgeProfile, ridge_profile};
use crate::solve::{MinimizeError, Minimized, SolveSettings, Tangent, newton};

/// Load-path settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LoadSettings {
    /// First load, as a fraction of the resting energy that the tip potential holds at rest.
    pub first_potential_fraction: f64,
    /// Initial ratio between successive loads.
    pub growth: f64,
    /// Smallest ratio before the path gives up refining a step.
    pub min_growth: f64,
    /// Most load steps.
    pub max_steps: usize,
    /// Largest load C_P tried.
    pub max_load: f64,
    /// Relative precision of the threshold load C_P (Δ grows more slowly than C_P near the
    /// threshold, so Δ is known at least as precisely).
    pub threshold_tolerance: f64,
    /// Amplitude (units of X) of the seeded random normal imperfection ([`imperfection`]) that
    /// [`LoadRun`] adds to the start of the resting relaxation; 0 = none. The relaxation removes
    /// it again (measured: E₀ to 1e-14, Δ_c to 1e-8): `shape_imperfection` is the persistent one.
    pub imperfection: f64,
    /// Seed of the imperfection.
    pub seed: u64,
    /// Amplitude (units of X) of a persistent shape imperfection ([`shape_imperfection`]): the
    /// sheet's stress-free shape deviates from flat by a smooth seeded bump field of this height
    /// along the ridge; 0 = none. Left out of the JSON when 0, so earlier settings hash as before.
    /// It changes the model, so the path's owner applies it once before the path:
    /// `experiment::buckle` does; a `LoadRun` made by hand calls [`shape_imperfection`] first.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub shape_imperfection: f64,
    /// Lowest Hessian eigenvalues (plain metric, κ/X²) recorded at every equilibrium; 0 = none.
    pub modes: usize,
    /// Newton iterations allowed when continuing the pre-buckled branch from a nearby stable
    /// state (it converges in a handful while the branch exists). A solve that needs more has
    /// left the branch, i.e. the load is past the threshold: during bisection it is stopped
    /// there, and only the final first-buckled state is relaxed to the end.
    pub branch_iterations: usize,
    /// The energy the first load is a fraction of (None: the resting energy). A shell's resting
    /// energy is zero, so its path takes the scale of the ridge it was made from.
    #[serde(default)]
    pub energy_scale: Option<f64>,
}

impl Default for LoadSettings {
    fn default() -> Self {
        LoadSettings {
            first_potential_fraction: 1e-3,
            growth: 1.5,
            min_growth: 1.0005,
            max_steps: 200,
            max_load: 1e30,
            threshold_tolerance: 1e-3,
            imperfection: 0.0,
            seed: 1,
            shape_imperfection: 0.0,
            modes: 0,
            branch_iterations: 15,
            energy_scale: None,
        }
    }
}

impl LoadSettings {
    /// Check the settings, naming the offending option as the CLI spells it.
    pub fn validate(&self) -> Result<(), InputError> {
        if !(self.growth.is_finite() && self.growth > 1.0 && self.growth <= 100.0) {
            return Err(InputError::new("growth", format!("got {}, allowed 1 < growth ≤ 100", self.growth)));
        }
        if !(self.min_growth.is_finite() && self.min_growth > 1.0 && self.min_growth <= self.growth) {
            return Err(InputError::new("min-growth", format!("got {}, allowed 1 < min-growth ≤ growth", self.min_growth)));
        }
        crate::error::positive("first-potential-fraction", self.first_potential_fraction)?;
        crate::error::positive("max-load", self.max_load)?;
        crate::error::positive("threshold-tolerance", self.threshold_tolerance)?;
        crate::error::in_range("imperfection", self.imperfection, 0.0, 0.1)?;
        crate::error::in_range("shape-imperfection", self.shape_imperfection, 0.0, 1e-2)?;
        Ok(())
    }
}

/// One equilibrium on the load path.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LoadStep {
    /// Tip load C_P.
    pub load: f64,
    /// Inward vertex displacement Δ (units of X) relative to the resting state.
    pub delta: f64,
    /// Energy terms.
    pub energies: Energies,
    /// Lowest Hessian eigenvalue (plain metric), when computed.
    pub lowest_eigenvalue: Option<f64>,
    /// Certified minimum (LDLᵀ inertia).
    pub stable: bool,
    /// Mean ridge-line strain over the middle half of the ridge.
    pub ridge_strain: f64,
    /// |C_⊥| near the ridge midpoint ([`RidgeProfile::near_midpoint`]), 1/X.
    #[serde(default)]
    pub midpoint_curvature: f64,
    /// Peak ridge-line |ε_ss|/(h C_⊥) ([`RidgeProfile::max_ratio`]).
    #[serde(default)]
    pub max_ratio: f64,
    /// Far-flank displacement along each flank's sharp-fold normal, outward positive, (C+ side,
    /// C− side), X ([`crate::observe::RidgeObservables::flank_displacement`]).
    #[serde(default)]
    pub flank_displacement: [f64; 2],
    /// Past buckling: the ridge-line strain collapsed (docs/model.md §6) at this step or on the way.
    pub buckled: bool,
    /// Newton iterations of this equilibrium's solve.
    pub iterations: usize,
    /// The `LoadSettings::modes` lowest eigenvalues of the Hessian, ascending (empty when 0).
    pub eigenvalues: Vec<f64>,
    /// Wall time of the equilibrium solve, seconds.
    pub solve_seconds: f64,
    /// Wall time of the eigenvalue computation, seconds.
    pub eigen_seconds: f64,
    /// The state (reduced coordinates).
    #[serde(skip)]
    pub q: Vec<f64>,
}

/// Where a load path's time went, by phase (issue 30 item 5: measure before cutting): wall
/// seconds and Newton solves of the resting equilibrium, of the load steps, of the bisection's
/// trials (those that found the pre-buckled branch, and those that left it: `branch_iterations`
/// exceeded), and of the final relaxation of the first buckled state (the snap). Not part of the
/// path's result: a resumed path counts only what it computed itself.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PathTimings {
    /// The resting equilibrium.
    pub rest_seconds: f64,
    /// Load steps (solves, seconds) before the threshold was bracketed, the last one included.
    pub stepping_solves: usize,
    /// Seconds of those.
    pub stepping_seconds: f64,
    /// Bisection trials that stayed on the pre-buckled branch.
    pub bisection_solves: usize,
    /// Seconds of those.
    pub bisection_seconds: f64,
    /// Trials (steps or bisection) that left the branch.
    pub departed_solves: usize,
    /// Seconds of those.
    pub departed_seconds: f64,
    /// The first buckled state relaxed to the end.
    pub snap_seconds: f64,
    /// Newton iterations of that relaxation (0 when a step found it already relaxed).
    pub snap_iterations: usize,
}

/// One more solve of `seconds` in a phase of [`PathTimings`].
fn tally(solves: &mut usize, total: &mut f64, seconds: f64) {
    *solves += 1;
    *total += seconds;
}

/// The result of a load path.
#[derive(Clone, Debug)]
pub struct LoadPath {
    /// The resting equilibrium (C_P = 0, Δ = 0).
    pub rest: LoadStep,
    /// The loaded equilibria, by ascending load.
    pub steps: Vec<LoadStep>,
    /// Index in `steps` of the last stable pre-buckled state (the threshold), if buckling was found.
    pub threshold: Option<usize>,
    /// Index of the first buckled state.
    pub buckled: Option<usize>,
}

/// Why a load path or an equilibrium on it failed.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The equilibrium solve at this load failed.
    #[error("at load C_P = {load:e}: {error}")]
    Minimize {
        /// The load C_P.
        load: f64,
        /// The solver's error.
        #[source]
        error: MinimizeError,
    },
    /// The eigenvalues recorded at this load failed.
    #[error("at load C_P = {load:e}: {error}")]
    Modes {
        /// The load C_P.
        load: f64,
        /// The eigensolver's error.
        #[source]
        error: crate::modes::ModeError,
    },
    /// A displacement-control target outside (0, Δ_max], Δ_max the largest Δ the path reached
    /// before it ended (step or load limit) without buckling.
    #[error("target Δ = {target:e} not reached on the pre-buckled branch (allowed 0 < Δ ≤ {range:e})")]
    Target {
        /// The target Δ.
        target: f64,
        /// The largest Δ reached on the pre-buckled branch.
        range: f64,
    },
    /// A displacement-control target past the buckling threshold.
    #[error("got {target}, but the ridge buckles first, at Δ_c ≈ {delta_c:.5e} (C_P ≈ {load_c:.4e}); ask for a smaller Δ")]
    PastThreshold {
        /// The target Δ.
        target: f64,
        /// Δ of the last stable pre-buckled state (the threshold).
        delta_c: f64,
        /// Its load C_P.
        load_c: f64,
    },
    /// Displacement control did not converge to its target within its iterations.
    #[error("target Δ = {target:e} not met to the tolerance (closest Δ = {delta:e})")]
    NotReached {
        /// The target Δ.
        target: f64,
        /// The Δ of the last iterate.
        delta: f64,
    },
    /// A target load not reached within `LoadSettings::max_steps` load steps.
    #[error("target load C_P = {target:e} not reached within {steps} load steps (last C_P = {load:e})")]
    Steps {
        /// The target load.
        target: f64,
        /// Steps taken.
        steps: usize,
        /// The last load reached.
        load: f64,
    },
}

impl LoadError {
    /// A target outside the pre-buckled branch (`Target`, `PastThreshold`) is bad input; the
    /// rest are failed computations.
    pub fn class(&self) -> ErrorClass {
        match self {
            LoadError::Target { .. } | LoadError::PastThreshold { .. } => ErrorClass::Input,
            LoadError::Modes { error, .. } => error.class(),
            _ => ErrorClass::Computation,
        }
    }
}

/// Set the tip load of `ridge` to C_P = `load` (docs/model.md §4), centred on the sharp-fold
/// vertex positions, so its energies and fields are those of a state at that load.
pub fn set_load(ridge: &mut Ridge, load: f64) {
    ridge.model.load = Some(TipLoad { strength: load, centres: tip_centres(ridge) });
}

/// The sharp-fold vertex positions A₀, B₀: the centres of the tip potential.
pub fn tip_centres(ridge: &Ridge) -> [crate::vec3::Vec3; 2] {
    [ridge.geometry.vertex_line(-1).0, ridge.geometry.vertex_line(1).0]
}

/// Δ, the inward displacement of *each* vertex (docs/model.md §6): half the approach of the two
/// vertices, Δ = (d₀ − d)/2, as the paper defines it (the full approach d₀ − d would make Γ four
/// times smaller than the paper's).
pub fn approach(d0: f64, d: f64) -> f64 {
    0.5 * (d0 - d)
}

fn vertex_distance(ridge: &Ridge, q: &[f64]) -> f64 {
    let x = ridge.model.sheet().positions(q);
    let [a, b] = ridge.mesh.vertex_nodes;
    crate::vec3::norm(crate::vec3::sub(x[b], x[a]))
}

/// Mean longitudinal ridge-line strain over |u| < ¼.
fn mid_ridge_strain(profile: &RidgeProfile) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for (i, &pos) in profile.s.iter().enumerate() {
        if (pos - 0.5).abs() < 0.25 {
            s += profile.strain[i];
            n += 1;
        }
    }
    s / n.max(1) as f64
}

/// Relative fall of the elastic energy under a rising load that counts as a snap. Along a
/// stable branch E_B + E_S rises with C_P (dE_el/dC_P = −C_P dU/dC_P > 0: the potential U
/// falls as the vertices give way), by ≳ 1e-4 relative even between the bisection's closest
/// loads (threshold tolerance 1e-3); converged energies are good to ~1e-10 relative.
const SNAP_ENERGY_FALL: f64 = 1e-6;

/// Has the state at this step buckled relative to the pre-buckled branch `previous` (at a
/// lower load)? Either the ridge-line strain collapses (docs/model.md §6: its mid-ridge
/// magnitude falls below half the previous step's), or the elastic energy fell although the
/// load rose: the step snapped to another stable state across a fold that the inertia of the
/// two end states cannot see (seen at λ = 4e-5 on resolution 1, where the strain fell by 30%
/// and E by 2%).
fn collapsed(previous: &LoadStep, step: &LoadStep) -> bool {
    let (e0, e1) = (previous.energies.elastic(), step.energies.elastic());
    step.ridge_strain.abs() < 0.5 * previous.ridge_strain.abs() || (step.load > previous.load && e1 < e0 - SNAP_ENERGY_FALL * e0.abs())
}

/// Seeded small random normal displacement (so symmetric states cannot hide on a saddle):
/// each node moves by `amplitude` × U(−1, 1) along the normal of its flank, in reduced
/// coordinates (add it to a state).
pub fn imperfection(ridge: &Ridge, amplitude: f64, seed: u64) -> Vec<f64> {
    let mut rng = crate::rng::SplitMix64::new(seed);
    let sheet = &ridge.model.sheet();
    let x: Vec<crate::vec3::Vec3> = (0..sheet.n_nodes())
        .map(|i| {
            let v = sheet.mesh.material[i][1];
            let n = ridge.geometry.flank_normal(if v >= 0.0 { 1 } else { -1 });
            crate::vec3::add(sheet.x0[i], crate::vec3::scale(amplitude * rng.symmetric(), n))
        })
        .collect();
    sheet.reduce(&x)
}

/// How many times a solve's Newton iterations the final relaxation of the first buckled state
/// may take (a descent through the snap, not a step along a branch).
pub const SNAP_ITERATION_FACTOR: usize = 4;

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The smooth seeded bump field of [`shape_imperfection`] at material point (u, v): random
/// amplitudes and phases of the along-ridge waves cos(2πm(u + ½) + θ_m), m = 1 … M, from the
/// ridge length X down to the critical wavelength 2πλ^{2/3} (M = ⌊1/(2πλ^{2/3})⌋, at least 1),
/// tapered by cos(πu) so that it vanishes at the vertices (which stay on their lines), scaled to
/// unit rms along the ridge line, times a Gaussian exp(−(v/λ^{1/3})²) across the ridge: a
/// deviation where the ridge buckles, on the scales it buckles at.
pub fn imperfection_field(lambda: f64, seed: u64) -> impl Fn(f64, f64) -> f64 {
    let waves = ((1.0 / crate::mesh::critical_wavelength(lambda)).floor() as usize).max(1);
    let mut rng = crate::rng::SplitMix64::new(seed);
    let modes: Vec<(f64, f64)> = (1..=waves).map(|_| (rng.symmetric(), std::f64::consts::PI * rng.symmetric())).collect();
    let along = move |u: f64| -> f64 {
        let waves: f64 = modes
            .iter()
            .enumerate()
            .map(|(k, (a, theta))| a * (2.0 * std::f64::consts::PI * (k + 1) as f64 * (u + 0.5) + theta).cos())
            .sum();
        waves * (std::f64::consts::PI * u).cos()
    };
    // Unit rms along the ridge line (midpoint rule, 64 points per shortest wave at least).
    let samples = 64 * waves.max(64);
    let rms =
        ((0..samples).map(|k| along(-0.5 + (k as f64 + 0.5) / samples as f64).powi(2)).sum::<f64>() / samples as f64).sqrt().max(1e-300);
    let width = lambda.cbrt();
    move |u: f64, v: f64| {
        let across = (-(v / width).powi(2)).exp();
        // Far from the ridge the Gaussian underflows: no waves to sum there.
        if across == 0.0 { 0.0 } else { along(u) / rms * across }
    }
}

/// The sharp fold x₀ bumped by `amplitude` × [`imperfection_field`] along the flank normals
/// (along their bisector on the ridge line): the shape whose curvature change from the fold
/// [`shape_imperfection`] makes stress-free. The vertices stay on their lines (the field is zero
/// there) and edge nodes in their mirror planes (which hold the flank normals).
pub fn imperfect_shape(ridge: &Ridge, amplitude: f64, seed: u64) -> Vec<crate::vec3::Vec3> {
    let field = imperfection_field(ridge.config.lambda, seed);
    let sheet = ridge.model.sheet();
    let (plus, minus) = (ridge.geometry.flank_normal(1), ridge.geometry.flank_normal(-1));
    let crease = crate::vec3::normalize(crate::vec3::add(plus, minus));
    (0..sheet.n_nodes())
        .map(|i| {
            let [u, v] = sheet.mesh.material[i];
            let n = if v > 0.0 {
                plus
            } else if v < 0.0 {
                minus
            } else {
                crease
            };
            crate::vec3::add(sheet.x0[i], crate::vec3::scale(amplitude * field(u, v), n))
        })
        .collect()
}

/// A persistent shape imperfection (docs/model.md §6, issue 30 item 4): the stress-free shape of
/// the sheet deviates from flat by `amplitude` × [`imperfection_field`] along the flank normals.
/// The model's reference curvature becomes C⁰ += C(x₀ + A φ n) − C(x₀), x₀ the sharp fold (its
/// crease's own curvature cancels), the reference metric stays (the flat one unless a shell's):
/// unlike `imperfection`, which the resting relaxation removes again, this stays in the energy
/// along the whole path. Amplitude 0 leaves the model as it is.
pub fn shape_imperfection(ridge: &mut Ridge, amplitude: f64, seed: u64) {
    if amplitude == 0.0 {
        return;
    }
    let bumped = imperfect_shape(ridge, amplitude, seed);
    let sheet = ridge.model.sheet();
    let flat = crate::energy::Reference::from_configuration(sheet, &sheet.x0);
    let shaped = crate::energy::Reference::from_configuration(sheet, &bumped);
    let change: Vec<crate::vec3::Vec3> = shaped.curvature.iter().zip(&flat.curvature).map(|(a, b)| crate::vec3::sub(*a, *b)).collect();
    let n_triangles = sheet.mesh.triangles.len();
    let reference = ridge.model.reference.get_or_insert_with(|| crate::energy::Reference {
        metric: vec![[[1.0, 0.0], [0.0, 1.0]]; n_triangles],
        curvature: vec![[0.0; 3]; n_triangles],
    });
    for (c, d) in reference.curvature.iter_mut().zip(change) {
        *c = crate::vec3::add(*c, d);
    }
}

/// A load path on a ridge: its settings, progress callback and the equilibria it computes
/// ([`LoadRun::run`], [`LoadRun::at_load`], [`LoadRun::to_delta`], [`LoadRun::at_delta`]).
/// Every entry relaxes at rest from the start it is given plus the seeded
/// `LoadSettings::imperfection`, then continues each equilibrium from the last.
pub struct LoadRun<'a> {
    /// The ridge; its model's tip load is set to each load in turn.
    pub ridge: &'a mut Ridge,
    /// Settings of each equilibrium solve (but its `tangent`: a load path always takes the
    /// displacement tangent: docs/model.md §5).
    pub solve: SolveSettings,
    /// Load-path settings.
    pub load: LoadSettings,
    /// Called after each accepted step (progress bar).
    pub on_step: &'a mut dyn FnMut(&LoadStep),
    /// Called by [`LoadRun::run`] and [`LoadRun::resume`] with the loop's whole state after the
    /// resting equilibrium, after every later solve that moves the path on, and once at the end
    /// ([`Checkpoint::done`]); None = no checkpoints.
    pub checkpoint: Option<&'a mut dyn FnMut(&Checkpoint)>,
    /// Newton's symbolic analysis, reused by every solve of the path, and the factorised Hessian
    /// at the last certified equilibrium, reused by its lowest eigenvalue (None until first needed).
    workspace: Option<newton::Workspace>,
    /// Newton solves so far.
    solves: usize,
    /// The branch's tangent at the equilibrium the last prediction started from.
    tangent: Option<BranchTangent>,
    /// Where the time went so far.
    pub timings: PathTimings,
}

/// The pre-buckled branch at an equilibrium q of load C_P (docs/model.md §6, the predictor):
/// along the branch g(q(C), C) = 0, and g is linear in C (the tip potential is C·U), so with the
/// exact Hessian H at q, dq/dC = −H⁻¹∇U. `offset` = H⁻¹g(q, C) is the Newton correction of
/// the residual gradient the solve left; the equilibrium at C' is predicted as
/// q − offset − (C' − C)·H⁻¹∇U, one Euler step with the factorisation the solve left behind.
struct BranchTangent {
    q: Vec<f64>,
    load: f64,
    offset: Vec<f64>,
    rate: Vec<f64>,
}

impl<'a> LoadRun<'a> {
    /// A load run on `ridge`; `on_step` is called after each accepted equilibrium.
    pub fn new(ridge: &'a mut Ridge, solve: SolveSettings, load: LoadSettings, on_step: &'a mut dyn FnMut(&LoadStep)) -> LoadRun<'a> {
        LoadRun {
            ridge,
            solve,
            load,
            on_step,
            checkpoint: None,
            workspace: None,
            solves: 0,
            tangent: None,
            timings: PathTimings::default(),
        }
    }

    /// Newton solves this run has made so far (all entries together).
    pub fn solves(&self) -> usize {
        self.solves
    }
}

/// The outcome of a solve continued along the pre-buckled branch.
enum Continued {
    Equilibrium(LoadStep),
    /// The solve exceeded `branch_iterations`: no equilibrium near the start, the branch is
    /// gone. The state reached is kept as a start for the final buckled relaxation.
    Departed(Vec<f64>),
}

impl LoadRun<'_> {
    fn set_load(&mut self, load: f64) {
        set_load(self.ridge, load);
    }

    /// The certified equilibrium at this load from `from`, with its observables.
    /// The displacement tangent (see [`LoadRun::continue_branch`]).
    fn equilibrium(&mut self, load: f64, from: &[f64]) -> Result<LoadStep, LoadError> {
        self.solve_at(load, from, SolveSettings { tangent: Tangent::Displacement, ..self.solve })
    }

    /// One Newton solve at `load` from `from` with these settings (their tangent), observed.
    fn solve_at(&mut self, load: f64, from: &[f64], settings: SolveSettings) -> Result<LoadStep, LoadError> {
        self.set_load(load);
        self.solves += 1;
        let m = self.minimize_with(from, &settings).map_err(|error| LoadError::Minimize { load, error })?;
        self.observe(load, m)
    }

    /// Continue the pre-buckled branch from the equilibrium `from` to this load with at most
    /// `branch_iterations` Newton iterations, from the predicted equilibrium ([`BranchTangent`]).
    /// With the displacement tangent (docs/model.md §5): each step starts next to its
    /// equilibrium, so the mixed tangent saves little here (measured: `buckle --lambda 1e-3`
    /// none, 1.77e-5 6%), and the branch is told apart by its iteration count.
    fn continue_branch(&mut self, load: f64, from: &LoadStep) -> Result<Continued, LoadError> {
        let start = self.predicted(from, load).map_err(|error| LoadError::Minimize { load, error })?;
        self.set_load(load);
        let settings = SolveSettings { max_iterations: self.load.branch_iterations, ..self.solve };
        self.solves += 1;
        // The start is a prediction beside the equilibrium: straight into the exact phase
        // (λ = 1.25e-4, n = 8: the load steps' iterations 107 → 98, the threshold the same).
        let newton = newton::NewtonSettings { start_exact: true, ..Default::default() };
        match self.minimize_in(&start, &SolveSettings { tangent: Tangent::Displacement, ..settings }, &newton) {
            Ok(m) => Ok(Continued::Equilibrium(self.observe(load, m)?)),
            Err(MinimizeError::MaxIterations { state, .. }) => Ok(Continued::Departed(state.q)),
            Err(error) => Err(LoadError::Minimize { load, error }),
        }
    }

    /// The start of a solve at `load` continued from the equilibrium `from`: the branch's Euler
    /// prediction ([`BranchTangent`]), or a fraction ½, ¼ of its step, whichever first has a
    /// lower energy at `load` than `from` itself; `from` when none has (or when the exact
    /// Hessian there is not positive definite). Measured (λ = 5.6e-4, n = 8): the load steps'
    /// Newton iterations 131 → 97 (docs/model.md §6).
    fn predicted(&mut self, from: &LoadStep, load: f64) -> Result<Vec<f64>, MinimizeError> {
        if self.tangent.as_ref().is_none_or(|t| t.q != from.q) {
            self.tangent = None;
            let n = from.q.len();
            // g(q, C) = g_el(q) + C ∇U(q): the elastic gradient and ∇U from two evaluations.
            self.ridge.model.load = None;
            let mut elastic = vec![0.0; n];
            self.ridge.model.energy_gradient(&from.q, &mut elastic);
            set_load(self.ridge, 1.0);
            let mut unit = vec![0.0; n];
            self.ridge.model.energy_gradient(&from.q, &mut unit);
            // H at `from`'s own load (the solve that certified `from` left it factorised).
            set_load(self.ridge, from.load);
            let mut rate: Vec<f64> = unit.iter().zip(&elastic).map(|(u, e)| u - e).collect();
            let mut offset: Vec<f64> = elastic.iter().zip(&rate).map(|(e, r)| e + from.load * r).collect();
            if self.workspace.is_none() {
                self.workspace = Some(newton::Workspace::new(&self.ridge.model)?);
            }
            let workspace = self.workspace.as_mut().expect("just created");
            let par = self.solve.par();
            if !workspace.solve_exact_at(&self.ridge.model, &from.q, &mut rate, par)? {
                return Ok(from.q.clone());
            }
            workspace.solve_exact_at(&self.ridge.model, &from.q, &mut offset, par)?;
            self.tangent = Some(BranchTangent { q: from.q.clone(), load: from.load, offset, rate });
        }
        set_load(self.ridge, load);
        let tangent = self.tangent.as_ref().expect("just computed");
        let e_from = self.ridge.model.energies(&from.q).total;
        let dc = load - tangent.load;
        for fraction in [1.0, 0.5, 0.25] {
            let q: Vec<f64> =
                from.q.iter().zip(tangent.offset.iter().zip(&tangent.rate)).map(|(q, (o, r))| q - fraction * (o + dc * r)).collect();
            if self.ridge.model.energies(&q).total < e_from {
                return Ok(q);
            }
        }
        Ok(from.q.clone())
    }

    /// The final relaxation of the first buckled state (the snap) from `from` at `load`, with
    /// at most `max_iterations` Newton iterations and the mixed tangent (docs/model.md §5): a
    /// long descent, not a step along a branch. Measured at λ = 1.25e-4, n = 8 (38,988 nodes),
    /// from one checkpoint: displacement tangent 388 iterations, 270 s, E = 15.474; mixed 146
    /// iterations, 112 s, E = 15.420, the new ridge at 0.41 against 0.40 (trust region: 92
    /// iterations, 85 s and still at E = 16.89).
    fn snap(&mut self, load: f64, from: &[f64], max_iterations: usize) -> Result<LoadStep, LoadError> {
        self.solve_at(load, from, SolveSettings { max_iterations, tangent: Tangent::Mixed, ..self.solve })
    }

    /// One Newton solve at the current load, in the path's workspace, with the settings' own
    /// tangent.
    fn minimize_with(&mut self, from: &[f64], settings: &SolveSettings) -> Result<Minimized, MinimizeError> {
        self.minimize_in(from, settings, &Default::default())
    }

    /// One Newton solve at the current load with the settings' own tangent and these Newton knobs.
    fn minimize_in(&mut self, from: &[f64], settings: &SolveSettings, newton: &newton::NewtonSettings) -> Result<Minimized, MinimizeError> {
        if self.workspace.is_none() {
            self.workspace = Some(newton::Workspace::new(&self.ridge.model)?);
        }
        let workspace = self.workspace.as_mut().expect("just created");
        newton::minimize_in(workspace, &self.ridge.model, from, settings, newton)
    }

    fn observe(&mut self, load: f64, m: Minimized) -> Result<LoadStep, LoadError> {
        let profile = ridge_profile(self.ridge, &m.q);
        let flank = crate::observe::ridge_observables(self.ridge, &self.ridge.model.sheet().positions(&m.q)).flank_displacement;
        let t_eigen = std::time::Instant::now();
        let eigenvalues = if self.load.modes > 0 {
            let settings = crate::modes::ModeSettings { count: self.load.modes, threads: self.solve.threads, ..Default::default() };
            crate::modes::lowest_modes(&self.ridge.model, &m.q, &settings).map_err(|error| LoadError::Modes { load, error })?.eigenvalues
        } else {
            Vec::new()
        };
        let lowest = match eigenvalues.first() {
            Some(&l) => Some(l),
            None => {
                if self.workspace.is_none() {
                    self.workspace = newton::Workspace::new(&self.ridge.model).ok();
                }
                let par = self.solve.par();
                self.workspace.as_mut().and_then(|w| w.lowest_eigenvalue(&self.ridge.model, &m.q, par))
            }
        };
        Ok(LoadStep {
            load,
            delta: f64::NAN,
            energies: m.energies,
            lowest_eigenvalue: lowest,
            stable: m.stable,
            ridge_strain: mid_ridge_strain(&profile),
            midpoint_curvature: profile.near_midpoint().1,
            max_ratio: profile.max_ratio(),
            flank_displacement: flank,
            buckled: false,
            iterations: m.iterations,
            eigenvalues,
            solve_seconds: m.seconds,
            eigen_seconds: t_eigen.elapsed().as_secs_f64(),
            q: m.q,
        })
    }

    /// Displacement control: the pre-buckled equilibrium at which Δ = `target`, C_P solved for
    /// by regula falsi (Illinois) between the two states of `path` that bracket it (in ln C_P,
    /// where Δ is smooth; in C_P on the first interval, which starts at rest), each solve
    /// continued from the lower end of the bracket. Stops when |Δ − target| ≤ tolerance·target.
    pub fn at_delta(&mut self, path: &LoadPath, target: f64, tolerance: f64) -> Result<LoadStep, LoadError> {
        let d0 = vertex_distance(self.ridge, &path.rest.q);
        let branch: Vec<&LoadStep> =
            std::iter::once(&path.rest).chain(path.steps.iter().take(path.threshold.map_or(path.steps.len(), |t| t + 1))).collect();
        let top = branch.last().map_or(0.0, |s| s.delta);
        if let Some(t) = path.threshold
            && target > top
        {
            return Err(LoadError::PastThreshold { target, delta_c: top, load_c: path.steps[t].load });
        }
        if !(target > 0.0 && target <= top) {
            return Err(LoadError::Target { target, range: top });
        }
        let k = branch.iter().position(|s| s.delta >= target).unwrap_or(branch.len() - 1).max(1);
        let (mut lo, mut hi) = (branch[k - 1].clone(), branch[k].clone());
        if hi.delta == target {
            return Ok(hi);
        }
        let logarithmic = lo.load > 0.0;
        let coordinate = |load: f64| if logarithmic { load.ln() } else { load };
        let (mut f_lo, mut f_hi) = (lo.delta - target, hi.delta - target);
        let mut side = 0i8;
        let mut closest = lo.delta;
        for _ in 0..60 {
            let (x_lo, x_hi) = (coordinate(lo.load), coordinate(hi.load));
            let x = x_lo - f_lo * (x_hi - x_lo) / (f_hi - f_lo);
            let load = if logarithmic { x.exp() } else { x };
            let mut step = match self.continue_branch(load, &lo)? {
                Continued::Equilibrium(s) => s,
                Continued::Departed(_) => self.equilibrium(load, &lo.q)?,
            };
            step.delta = approach(d0, vertex_distance(self.ridge, &step.q));
            let f = step.delta - target;
            if f.abs() <= tolerance * target {
                return Ok(step);
            }
            if f.abs() < (closest - target).abs() {
                closest = step.delta;
            }
            // Illinois: halve the stale end's residual when the same end is kept twice.
            if f < 0.0 {
                (lo, f_lo) = (step, f);
                if side == -1 {
                    f_hi *= 0.5;
                }
                side = -1;
            } else {
                (hi, f_hi) = (step, f);
                if side == 1 {
                    f_lo *= 0.5;
                }
                side = 1;
            }
        }
        Err(LoadError::NotReached { target, delta: closest })
    }

    /// The start of the resting relaxation: `q_start` plus the seeded imperfection.
    fn start(&self, q_start: &[f64]) -> Vec<f64> {
        let mut q = q_start.to_vec();
        if self.load.imperfection > 0.0 {
            let imp = imperfection(self.ridge, self.load.imperfection, self.load.seed);
            q.iter_mut().zip(imp).for_each(|(s, d)| *s += d);
        }
        q
    }

    /// The resting equilibrium from `q_start` (plus the imperfection), Δ = 0, reported to
    /// `on_step`; and the vertex distance there.
    fn rest(&mut self, q_start: &[f64]) -> Result<(LoadStep, f64), LoadError> {
        let start = self.start(q_start);
        let t = std::time::Instant::now();
        // A relaxation from a guess, not a step along the branch: the mixed tangent, as `relax`
        // takes (docs/model.md §5; λ = 1.77e-5 on the resolved ridge, n = 8: displacement 85
        // iterations, 226 s).
        let mut rest = self.solve_at(0.0, &start, SolveSettings { tangent: Tangent::Mixed, ..self.solve })?;
        self.timings.rest_seconds += t.elapsed().as_secs_f64();
        let d0 = vertex_distance(self.ridge, &rest.q);
        rest.delta = 0.0;
        (self.on_step)(&rest);
        Ok((rest, d0))
    }

    /// The first load of the path: the tip potential at rest holds
    /// `first_potential_fraction` of the resting energy (or of `energy_scale`).
    fn first_load(&mut self, rest: &LoadStep) -> f64 {
        self.set_load(1.0);
        let unit = self.ridge.model.energies(&rest.q).potential;
        self.load.first_potential_fraction * self.load.energy_scale.unwrap_or(rest.energies.total) / unit
    }

    /// The certified equilibrium at load `c_p` ≥ 0: relax at rest from `q_start` (plus the
    /// imperfection), then raise C_P geometrically from the path's first load by `growth`
    /// (the last step landing on `c_p`), each Newton solve from the last, each step reported to
    /// `on_step`. The result's `buckled` says whether the ridge-line strain collapsed on the
    /// way (docs/model.md §6), i.e. the state is past buckling.
    pub fn at_load(&mut self, c_p: f64, q_start: &[f64]) -> Result<LoadStep, LoadError> {
        let (rest, d0) = self.rest(q_start)?;
        if c_p <= 0.0 {
            return Ok(rest);
        }
        let mut load = self.first_load(&rest).min(c_p);
        let mut last = rest;
        let mut buckled = false;
        for _ in 0..self.load.max_steps.max(1) {
            let mut step = self.equilibrium(load, &last.q)?;
            step.delta = approach(d0, vertex_distance(self.ridge, &step.q));
            buckled |= last.load > 0.0 && collapsed(&last, &step);
            step.buckled = buckled;
            (self.on_step)(&step);
            if load >= c_p {
                return Ok(step);
            }
            last = step;
            load = (load * self.load.growth).min(c_p);
        }
        Err(LoadError::Steps { target: c_p, steps: self.load.max_steps, load: last.load })
    }

    /// Displacement control without a path computed beforehand: the pre-buckled equilibrium
    /// with Δ = `target` (to `tolerance`·target). The load path is run from `q_start` only as
    /// far as needed — until Δ passes the target, or to the refined threshold if the ridge
    /// buckles first — then [`LoadRun::at_delta`] solves for C_P on it. A target past the
    /// threshold is [`LoadError::PastThreshold`], naming Δ_c.
    pub fn to_delta(&mut self, target: f64, tolerance: f64, q_start: &[f64]) -> Result<LoadStep, LoadError> {
        if !(target > 0.0 && target.is_finite()) {
            return Err(LoadError::Target { target, range: 0.0 });
        }
        let path = self.path(q_start, target)?;
        self.at_delta(&path, target, tolerance)
    }

    /// Relax at rest, then raise the load until the ridge buckles; refine the threshold.
    pub fn run(&mut self, q_start: &[f64]) -> Result<LoadPath, LoadError> {
        self.path(q_start, f64::INFINITY)
    }

    /// Continue the load path of [`LoadRun::run`] from a [`Checkpoint`] it handed out (same
    /// ridge, settings and threads: the caller checks): the path returned is the one the
    /// uninterrupted run returns, bit for bit except timings. `on_step` is called only for
    /// the equilibria computed from here on; checkpoints go on being handed out.
    pub fn resume(&mut self, checkpoint: Checkpoint) -> Result<LoadPath, LoadError> {
        self.advance(checkpoint, f64::INFINITY, false)
    }

    /// [`LoadRun::run`], stopping early (no threshold) once a pre-buckled Δ reaches `stop_delta`.
    fn path(&mut self, q_start: &[f64], stop_delta: f64) -> Result<LoadPath, LoadError> {
        let (rest, d0) = self.rest(q_start)?;
        let load = self.first_load(&rest);
        let state = Checkpoint { rest, d0, steps: Vec::new(), phase: Phase::Stepping { load, growth: self.load.growth } };
        self.advance(state, stop_delta, true)
    }

    /// Hand the state out, when asked for (only for a full path: `stop_delta` infinite).
    fn emit(&mut self, state: &Checkpoint, stop_delta: f64) {
        if stop_delta == f64::INFINITY
            && let Some(f) = self.checkpoint.as_mut()
        {
            f(state);
        }
    }

    /// The load loop from `cp`: geometric steps with step-size control, then bisection on C_P
    /// to the threshold. The loop's state lives in `cp` (the last pre-buckled state is always
    /// the last of `cp.steps`, or the rest state), so it can be handed out and taken up again.
    fn advance(&mut self, mut cp: Checkpoint, stop_delta: f64, mut dirty: bool) -> Result<LoadPath, LoadError> {
        loop {
            if dirty {
                self.emit(&cp, stop_delta);
                dirty = false;
            }
            let phase = std::mem::replace(&mut cp.phase, Phase::Done { threshold: None, buckled: None });
            let last = cp.steps.last().unwrap_or(&cp.rest).clone();
            match phase {
                Phase::Done { threshold, buckled } => {
                    cp.phase = Phase::Done { threshold, buckled };
                    return Ok(LoadPath { rest: cp.rest, steps: cp.steps, threshold, buckled });
                }
                Phase::Stepping { mut load, mut growth } => {
                    if !(cp.steps.len() < self.load.max_steps && load <= self.load.max_load) || last.delta >= stop_delta {
                        cp.phase = Phase::Done { threshold: None, buckled: None };
                        self.emit(&cp, stop_delta);
                        return Ok(LoadPath { rest: cp.rest, steps: cp.steps, threshold: None, buckled: None });
                    }
                    let t = std::time::Instant::now();
                    let continued = self.continue_branch(load, &last)?;
                    let seconds = t.elapsed().as_secs_f64();
                    match continued {
                        // Past the threshold: the state reached on the way.
                        Continued::Departed(q) => {
                            tally(&mut self.timings.departed_solves, &mut self.timings.departed_seconds, seconds);
                            cp.phase = Phase::Bisecting { growth, hi_load: load, hi: Beyond::Departed(q) }
                        }
                        Continued::Equilibrium(mut step) => {
                            tally(&mut self.timings.stepping_solves, &mut self.timings.stepping_seconds, seconds);
                            step.delta = approach(cp.d0, vertex_distance(self.ridge, &step.q));
                            step.buckled = collapsed(&last, &step) && !cp.steps.is_empty();
                            // A big jump in Δ on a pre-buckled step: take a smaller step instead.
                            let n = cp.steps.len();
                            let jump = n >= 2 && !step.buckled && {
                                let prev = last.delta - cp.steps[n - 2].delta;
                                step.delta - last.delta > 8.0 * prev.abs().max(1e-12)
                            };
                            if jump && growth > self.load.min_growth {
                                growth = growth.sqrt();
                                cp.phase = Phase::Stepping { load: last.load * growth, growth };
                                continue;
                            }
                            if step.buckled {
                                // Past the threshold: the buckled state found.
                                cp.phase = Phase::Bisecting { growth, hi_load: load, hi: Beyond::Step(step) };
                            } else {
                                (self.on_step)(&step);
                                cp.steps.push(step);
                                load *= growth;
                                // Recover the step size after a cautious stretch.
                                growth = (growth * growth).min(self.load.growth);
                                cp.phase = Phase::Stepping { load, growth };
                            }
                        }
                    }
                    dirty = true;
                }
                Phase::Bisecting { growth, hi_load, hi } => {
                    // Bisection on C_P between the last pre-buckled state and the first load past it.
                    let lo = last;
                    if hi_load / lo.load - 1.0 >= self.load.threshold_tolerance {
                        // Geometric midpoint (arithmetic while the lower end is the unloaded rest state).
                        let mid_load = if lo.load > 0.0 { (lo.load * hi_load).sqrt() } else { 0.5 * hi_load };
                        let t = std::time::Instant::now();
                        let continued = self.continue_branch(mid_load, &lo)?;
                        let seconds = t.elapsed().as_secs_f64();
                        cp.phase = match continued {
                            Continued::Departed(q) => {
                                tally(&mut self.timings.departed_solves, &mut self.timings.departed_seconds, seconds);
                                Phase::Bisecting { growth, hi_load: mid_load, hi: Beyond::Departed(q) }
                            }
                            Continued::Equilibrium(mut mid) => {
                                tally(&mut self.timings.bisection_solves, &mut self.timings.bisection_seconds, seconds);
                                mid.delta = approach(cp.d0, vertex_distance(self.ridge, &mid.q));
                                mid.buckled = collapsed(&lo, &mid);
                                if mid.buckled {
                                    Phase::Bisecting { growth, hi_load: mid_load, hi: Beyond::Step(mid) }
                                } else {
                                    cp.steps.push(mid);
                                    (self.on_step)(cp.steps.last().unwrap());
                                    Phase::Bisecting { growth, hi_load, hi }
                                }
                            }
                        };
                        dirty = true;
                        continue;
                    }
                    // The first buckled state, relaxed to the end.
                    let t = std::time::Instant::now();
                    let mut hi = match hi {
                        Beyond::Step(s) => s,
                        Beyond::Departed(q) => {
                            // The snap is a long descent to a far state, longer on finer meshes
                            // (1.25e-4, 75k nodes, displacement tangent: |g| = 472 after 500
                            // iterations): it gets SNAP_ITERATION_FACTOR times the solve's
                            // iterations, and the mixed tangent (`snap`).
                            let budget = self.solve.max_iterations.saturating_mul(SNAP_ITERATION_FACTOR);
                            let s = self.snap(hi_load, &q, budget)?;
                            self.timings.snap_iterations += s.iterations;
                            s
                        }
                    };
                    self.timings.snap_seconds += t.elapsed().as_secs_f64();
                    hi.delta = approach(cp.d0, vertex_distance(self.ridge, &hi.q));
                    hi.buckled = collapsed(&lo, &hi);
                    cp.steps.sort_by(|a, b| a.load.total_cmp(&b.load));
                    if !hi.buckled {
                        // A slow solve, not buckling: the branch goes on from here.
                        (self.on_step)(&hi);
                        let growth = growth.sqrt().max(self.load.min_growth);
                        let load = hi.load * growth;
                        cp.steps.push(hi);
                        cp.phase = Phase::Stepping { load, growth };
                        dirty = true;
                        continue;
                    }
                    let threshold = cp.steps.iter().rposition(|s| !s.buckled);
                    cp.steps.push(hi);
                    (self.on_step)(cp.steps.last().unwrap());
                    cp.phase = Phase::Done { threshold, buckled: Some(cp.steps.len() - 1) };
                    dirty = true;
                }
            }
        }
    }
}

/// The whole state of a [`LoadRun::run`] load loop after an accepted equilibrium, enough to
/// continue it exactly ([`LoadRun::resume`]): the rest state, d₀, the steps so far (states
/// included) and where the loop stands (stepping with its next load and growth, or bisecting
/// with its upper bracket end). Serialisable; every float round-trips exactly through
/// serde_json (`float_roundtrip`). It does not record the ridge or the settings: whoever
/// stores it stores those beside it and compares them before resuming.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    #[serde(with = "stored")]
    rest: LoadStep,
    d0: f64,
    #[serde(with = "stored_vec")]
    steps: Vec<LoadStep>,
    phase: Phase,
}

impl Checkpoint {
    /// Loaded equilibria on the path so far (the rest state not counted).
    pub fn steps(&self) -> usize {
        self.steps.len()
    }

    /// The path is complete (the last checkpoint of a run): resuming returns it at once.
    pub fn done(&self) -> bool {
        matches!(self.phase, Phase::Done { .. })
    }

    /// Check that this checkpoint can be the state of a load path on a model of `n_dofs`
    /// reduced coordinates (issue 32 item 4): every state of that length and finite, d₀ > 0,
    /// loads finite, positive and ascending, the phase's load and growth in range. The message
    /// names the field.
    pub fn validate(&self, n_dofs: usize) -> Result<(), String> {
        let state = |what: &str, q: &[f64]| -> Result<(), String> {
            if q.len() != n_dofs {
                return Err(format!("{what}: a state of {} values, the ridge has {n_dofs} coordinates", q.len()));
            }
            if q.iter().any(|x| !x.is_finite()) {
                return Err(format!("{what}: a state with a non-finite value"));
            }
            Ok(())
        };
        state("rest", &self.rest.q)?;
        if self.rest.load != 0.0 {
            return Err(format!("rest.load: got {}, the resting state has no load", self.rest.load));
        }
        if !(self.d0.is_finite() && self.d0 > 0.0) {
            return Err(format!("d0: got {}, the vertex distance at rest is positive", self.d0));
        }
        let mut last = 0.0;
        for (i, step) in self.steps.iter().enumerate() {
            state(&format!("steps[{i}]"), &step.q)?;
            if !(step.load.is_finite() && step.load > 0.0 && step.load >= last) {
                return Err(format!("steps[{i}].load: got {}, loads are positive and ascending (previous {last})", step.load));
            }
            if !step.delta.is_finite() {
                return Err(format!("steps[{i}].delta: got {}", step.delta));
            }
            last = step.load;
        }
        let growth_ok = |g: f64| g.is_finite() && g > 1.0;
        match &self.phase {
            Phase::Stepping { load, growth } => {
                if !(load.is_finite() && *load > 0.0 && growth_ok(*growth)) {
                    return Err(format!("phase.stepping: load {load}, growth {growth} (allowed: load > 0, growth > 1)"));
                }
            }
            Phase::Bisecting { growth, hi_load, hi } => {
                if !(hi_load.is_finite() && *hi_load > last && growth_ok(*growth)) {
                    return Err(format!("phase.bisecting: hi_load {hi_load} (above the last load {last}), growth {growth}"));
                }
                match hi {
                    Beyond::Step(s) => state("phase.bisecting.hi", &s.q)?,
                    Beyond::Departed(q) => state("phase.bisecting.hi", q)?,
                }
            }
            Phase::Done { threshold, buckled } => {
                for (name, index) in [("threshold", threshold), ("buckled", buckled)] {
                    if let Some(i) = index
                        && *i >= self.steps.len()
                    {
                        return Err(format!("phase.done.{name}: step {i} of {}", self.steps.len()));
                    }
                }
            }
        }
        Ok(())
    }

    /// Where the loop stands: `stepping`, `bisecting` or `done`.
    pub fn phase(&self) -> &'static str {
        match self.phase {
            Phase::Stepping { .. } => "stepping",
            Phase::Bisecting { .. } => "bisecting",
            Phase::Done { .. } => "done",
        }
    }
}

/// Where the load loop stands.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
enum Phase {
    /// Raising the load: the next load to try and the current growth ratio.
    Stepping { load: f64, growth: f64 },
    /// Refining the threshold between the last pre-buckled state and `hi_load`.
    Bisecting { growth: f64, hi_load: f64, hi: Beyond },
    /// The path is complete.
    Done { threshold: Option<usize>, buckled: Option<usize> },
}

/// The upper end of the bisection bracket.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
enum Beyond {
    /// A buckled equilibrium.
    Step(#[serde(with = "stored")] LoadStep),
    /// The state a solve that left the branch reached.
    Departed(Vec<f64>),
}

/// A [`LoadStep`] with its state, as the pair `[step, q]`.
mod stored {
    use super::LoadStep;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(step: &LoadStep, s: S) -> Result<S::Ok, S::Error> {
        (step, &step.q).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<LoadStep, D::Error> {
        let (mut step, q): (LoadStep, Vec<f64>) = Deserialize::deserialize(d)?;
        step.q = q;
        Ok(step)
    }
}

mod stored_vec {
    use super::LoadStep;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(steps: &[LoadStep], s: S) -> Result<S::Ok, S::Error> {
        let pairs: Vec<(&LoadStep, &Vec<f64>)> = steps.iter().map(|st| (st, &st.q)).collect();
        pairs.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<LoadStep>, D::Error> {
        let pairs: Vec<(LoadStep, Vec<f64>)> = Deserialize::deserialize(d)?;
        Ok(pairs
            .into_iter()
            .map(|(mut step, q)| {
                step.q = q;
                step
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(load: f64, elastic: f64, strain: f64) -> LoadStep {
        LoadStep {
            load,
            delta: 0.0,
            energies: Energies { bending: elastic, stretching: 0.0, potential: 0.0, total: elastic },
            lowest_eigenvalue: None,
            stable: true,
            ridge_strain: strain,
            midpoint_curvature: 0.0,
            max_ratio: 0.0,
            flank_displacement: [0.0; 2],
            buckled: false,
            iterations: 0,
            eigenvalues: Vec::new(),
            solve_seconds: 0.0,
            eigen_seconds: 0.0,
            q: Vec::new(),
        }
    }

    #[test]
    fn a_collapse_of_the_ridge_strain_is_buckling() {
        assert!(collapsed(&step(1.0, 10.0, -1e-3), &step(1.1, 10.1, -0.4e-3)));
        assert!(!collapsed(&step(1.0, 10.0, -1e-3), &step(1.1, 10.1, -0.9e-3)));
    }

    #[test]
    fn an_energy_fall_under_a_rising_load_is_a_snap() {
        // The λ = 4e-5 (resolution 1) case: strain −5.77e-4 → −4.01e-4, E 29.074 → 28.466.
        assert!(collapsed(&step(3.8674e-17, 29.07415, -5.77e-4), &step(3.8705e-17, 28.46613, -4.01e-4)));
        // Round-off is not a snap, and neither is a lower energy at a lower load (bisection).
        assert!(!collapsed(&step(1.0, 10.0, -1e-3), &step(1.0001, 10.0 * (1.0 - 1e-9), -1e-3)));
        assert!(!collapsed(&step(1.0, 10.0, -1e-3), &step(0.9, 9.9, -1e-3)));
    }
}
