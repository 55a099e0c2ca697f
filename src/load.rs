//! Loading and buckling (MODEL.md §4 tip potential, §6): the load C_P raised on an adaptive
//! geometric schedule, each equilibrium continued from the last and certified; the threshold
//! refined by bisection on C_P.

use crate::config::Ridge;
use crate::energy::{Energies, TipLoad};
use crate::observe::{RidgeProfile, ridge_profile};
use crate::solve::ldlt::SparseLdlt;
use crate::solve::{MinimizeError, Minimized, SolveSettings, newton};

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
    /// Amplitude (units of X) of the seeded random normal imperfection; 0 = none.
    pub imperfection: f64,
    pub seed: u64,
    /// Lowest Hessian eigenvalues (plain metric, κ/X²) recorded at every equilibrium; 0 = none.
    pub modes: usize,
    /// Newton iterations allowed when continuing the pre-buckled branch from a nearby stable
    /// state (it converges in a handful while the branch exists). A solve that needs more has
    /// left the branch, i.e. the load is past the threshold: during bisection it is stopped
    /// there, and only the final first-buckled state is relaxed to the end.
    pub branch_iterations: usize,
}

impl Default for LoadSettings {
    fn default() -> Self {
        LoadSettings {
            first_potential_fraction: 1e-3,
            growth: 2.0,
            min_growth: 1.0005,
            max_steps: 200,
            max_load: 1e30,
            threshold_tolerance: 1e-3,
            imperfection: 0.0,
            seed: 1,
            modes: 0,
            branch_iterations: 15,
        }
    }
}

/// One equilibrium on the load path.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LoadStep {
    pub load: f64,
    pub delta: f64,
    pub energies: Energies,
    pub lowest_eigenvalue: Option<f64>,
    pub stable: bool,
    /// Mean ridge-line strain over the middle half of the ridge.
    pub ridge_strain: f64,
    pub buckled: bool,
    pub iterations: usize,
    /// The `LoadSettings::modes` lowest eigenvalues of the Hessian, ascending (empty when 0).
    pub eigenvalues: Vec<f64>,
    /// Wall time of the equilibrium solve and of the eigenvalue computation, seconds.
    pub solve_seconds: f64,
    pub eigen_seconds: f64,
    #[serde(skip)]
    pub q: Vec<f64>,
}

/// The result of a load path.
#[derive(Clone, Debug)]
pub struct LoadPath {
    pub rest: LoadStep,
    pub steps: Vec<LoadStep>,
    /// Index in `steps` of the last stable pre-buckled state (the threshold), if buckling was found.
    pub threshold: Option<usize>,
    /// Index of the first buckled state.
    pub buckled: Option<usize>,
}

#[derive(Debug)]
pub enum LoadError {
    Minimize {
        load: f64,
        error: MinimizeError,
    },
    Modes {
        load: f64,
        error: crate::modes::ModeError,
    },
    /// A displacement-control target outside (0, Δ_c] or not reached.
    Target {
        target: f64,
        range: f64,
    },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Minimize { load, error } => write!(f, "at load C_P = {load:e}: {error}"),
            LoadError::Modes { load, error } => write!(f, "at load C_P = {load:e}: {error}"),
            LoadError::Target { target, range } => {
                write!(f, "target Δ = {target:e} not reached on the pre-buckled branch (allowed 0 < Δ ≤ {range:e})")
            }
        }
    }
}
impl std::error::Error for LoadError {}

/// The sharp-fold vertex positions A₀, B₀: the centres of the tip potential.
pub fn tip_centres(ridge: &Ridge) -> [crate::vec3::Vec3; 2] {
    [ridge.geometry.vertex_line(-1).0, ridge.geometry.vertex_line(1).0]
}

fn vertex_distance(ridge: &Ridge, q: &[f64]) -> f64 {
    let x = ridge.model.sheet.positions(q);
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

/// Has the state at this step buckled relative to the pre-buckled branch? The ridge-line
/// strain collapses (MODEL.md §6): its mid-ridge magnitude falls below half the previous step's.
fn collapsed(previous: &LoadStep, strain: f64) -> bool {
    strain.abs() < 0.5 * previous.ridge_strain.abs()
}

/// Seeded small random normal displacement (so symmetric states cannot hide on a saddle).
pub fn imperfection(ridge: &Ridge, amplitude: f64, seed: u64) -> Vec<f64> {
    let mut state = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let sheet = &ridge.model.sheet;
    let x: Vec<crate::vec3::Vec3> = (0..sheet.n_nodes())
        .map(|i| {
            let v = sheet.mesh.material[i][1];
            let n = ridge.geometry.flank_normal(if v >= 0.0 { 1 } else { -1 });
            crate::vec3::add(sheet.x0[i], crate::vec3::scale(amplitude * uniform(), n))
        })
        .collect();
    sheet.reduce(&x)
}

/// Lowest eigenvalue of the exact Hessian at q (inverse iteration on the LDLᵀ factorisation).
pub fn lowest_eigenvalue(ridge: &Ridge, q: &[f64], settings: &SolveSettings) -> Option<f64> {
    crate::solve::newton::lowest_eigenvalue(&ridge.model, q, settings.par())
}

pub struct LoadRun<'a> {
    pub ridge: &'a mut Ridge,
    pub solve: SolveSettings,
    pub load: LoadSettings,
    /// Called after each accepted step (progress bar).
    pub on_step: &'a mut dyn FnMut(&LoadStep),
    /// Symbolic analysis reused by the per-step lowest eigenvalue (None until first needed).
    eigen_ldlt: Option<SparseLdlt>,
}

impl<'a> LoadRun<'a> {
    pub fn new(ridge: &'a mut Ridge, solve: SolveSettings, load: LoadSettings, on_step: &'a mut dyn FnMut(&LoadStep)) -> LoadRun<'a> {
        LoadRun { ridge, solve, load, on_step, eigen_ldlt: None }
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
        let centres = tip_centres(self.ridge);
        self.ridge.model.load = Some(TipLoad { strength: load, centres });
    }

    /// The certified equilibrium at this load from `from`, with its observables.
    fn equilibrium(&mut self, load: f64, from: &[f64]) -> Result<LoadStep, LoadError> {
        self.set_load(load);
        let m = newton::minimize(&self.ridge.model, from, &self.solve, &Default::default())
            .map_err(|error| LoadError::Minimize { load, error })?;
        self.observe(load, m)
    }

    /// Continue the pre-buckled branch to this load with at most `branch_iterations` Newton
    /// iterations.
    fn continue_branch(&mut self, load: f64, from: &[f64]) -> Result<Continued, LoadError> {
        self.set_load(load);
        let settings = SolveSettings { max_iterations: self.load.branch_iterations, ..self.solve };
        match newton::minimize(&self.ridge.model, from, &settings, &Default::default()) {
            Ok(m) => Ok(Continued::Equilibrium(self.observe(load, m)?)),
            Err(MinimizeError::MaxIterations { state, .. }) => Ok(Continued::Departed(state.q)),
            Err(error) => Err(LoadError::Minimize { load, error }),
        }
    }

    fn observe(&mut self, load: f64, m: Minimized) -> Result<LoadStep, LoadError> {
        let x = self.ridge.model.sheet.positions(&m.q);
        let profile = ridge_profile(self.ridge, &m.q, &x);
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
                if self.eigen_ldlt.is_none() {
                    self.eigen_ldlt = SparseLdlt::analyse(self.ridge.model.pattern.symbolic_ref()).ok();
                }
                let par = self.solve.par();
                self.eigen_ldlt.as_mut().and_then(|l| newton::lowest_eigenvalue_with(l, &self.ridge.model, &m.q, par))
            }
        };
        Ok(LoadStep {
            load,
            delta: f64::NAN,
            energies: m.energies,
            lowest_eigenvalue: lowest,
            stable: m.stable,
            ridge_strain: mid_ridge_strain(&profile),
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
        for _ in 0..60 {
            let (x_lo, x_hi) = (coordinate(lo.load), coordinate(hi.load));
            let x = x_lo - f_lo * (x_hi - x_lo) / (f_hi - f_lo);
            let load = if logarithmic { x.exp() } else { x };
            let mut step = match self.continue_branch(load, &lo.q)? {
                Continued::Equilibrium(s) => s,
                Continued::Departed(_) => self.equilibrium(load, &lo.q)?,
            };
            step.delta = d0 - vertex_distance(self.ridge, &step.q);
            let f = step.delta - target;
            if f.abs() <= tolerance * target {
                return Ok(step);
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
        Err(LoadError::Target { target, range: top })
    }

    /// Relax at rest, then raise the load until the ridge buckles; refine the threshold.
    pub fn run(&mut self, q_start: &[f64]) -> Result<LoadPath, LoadError> {
        let mut rest = self.equilibrium(0.0, q_start)?;
        let d0 = vertex_distance(self.ridge, &rest.q);
        rest.delta = 0.0;
        (self.on_step)(&rest);
        // First load: potential at rest = fraction × resting energy.
        self.set_load(1.0);
        let unit = self.ridge.model.energies(&rest.q).potential;
        let mut load = self.load.first_potential_fraction * rest.energies.total / unit;
        let mut growth = self.load.growth;
        let mut steps: Vec<LoadStep> = Vec::new();
        let mut last = rest.clone();
        while steps.len() < self.load.max_steps && load <= self.load.max_load {
            // Past the threshold: the buckled state found (or the state reached on the way).
            let beyond: Option<(f64, Option<LoadStep>, Vec<f64>)> = match self.continue_branch(load, &last.q)? {
                Continued::Departed(q) => Some((load, None, q)),
                Continued::Equilibrium(mut step) => {
                    step.delta = d0 - vertex_distance(self.ridge, &step.q);
                    step.buckled = collapsed(&last, step.ridge_strain) && !steps.is_empty();
                    // A big jump in Δ on a pre-buckled step: take a smaller step instead.
                    let jump = steps.len() >= 2 && !step.buckled && {
                        let prev = last.delta - steps[steps.len() - 2].delta;
                        step.delta - last.delta > 8.0 * prev.abs().max(1e-12)
                    };
                    if jump && growth > self.load.min_growth {
                        growth = growth.sqrt();
                        load = last.load * growth;
                        continue;
                    }
                    if step.buckled {
                        let q = step.q.clone();
                        Some((load, Some(step), q))
                    } else {
                        (self.on_step)(&step);
                        last = step.clone();
                        steps.push(step);
                        None
                    }
                }
            };
            let Some((mut hi_load, mut hi_step, mut hi_q)) = beyond else {
                load *= growth;
                // Recover the step size after a cautious stretch.
                growth = (growth * growth).min(self.load.growth);
                continue;
            };
            // Bisection on C_P between the last pre-buckled state and the first load past it.
            let mut lo = last.clone();
            while hi_load / lo.load - 1.0 >= self.load.threshold_tolerance {
                // Geometric midpoint (arithmetic while the lower end is the unloaded rest state).
                let mid_load = if lo.load > 0.0 { (lo.load * hi_load).sqrt() } else { 0.5 * hi_load };
                match self.continue_branch(mid_load, &lo.q)? {
                    Continued::Departed(q) => (hi_load, hi_step, hi_q) = (mid_load, None, q),
                    Continued::Equilibrium(mut mid) => {
                        mid.delta = d0 - vertex_distance(self.ridge, &mid.q);
                        mid.buckled = collapsed(&lo, mid.ridge_strain);
                        if mid.buckled {
                            hi_q = mid.q.clone();
                            (hi_load, hi_step) = (mid_load, Some(mid));
                        } else {
                            lo = mid.clone();
                            steps.push(mid);
                            (self.on_step)(steps.last().unwrap());
                        }
                    }
                }
            }
            // The first buckled state, relaxed to the end.
            let mut hi = match hi_step {
                Some(s) => s,
                None => self.equilibrium(hi_load, &hi_q)?,
            };
            hi.delta = d0 - vertex_distance(self.ridge, &hi.q);
            hi.buckled = collapsed(&lo, hi.ridge_strain);
            steps.sort_by(|a, b| a.load.total_cmp(&b.load));
            if !hi.buckled {
                // A slow solve, not buckling: the branch goes on from here.
                (self.on_step)(&hi);
                last = hi.clone();
                steps.push(hi);
                growth = growth.sqrt().max(self.load.min_growth);
                load = last.load * growth;
                continue;
            }
            let threshold = steps.iter().rposition(|s| !s.buckled);
            steps.push(hi);
            (self.on_step)(steps.last().unwrap());
            let buckled = Some(steps.len() - 1);
            return Ok(LoadPath { rest, steps, threshold, buckled });
        }
        Ok(LoadPath { rest, steps, threshold: None, buckled: None })
    }
}
