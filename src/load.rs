//! Loading and buckling (MODEL.md §4 tip potential, §6): the load C_P raised on an adaptive
//! geometric schedule, each equilibrium continued from the last and certified; the threshold
//! refined by bisection on C_P.

use crate::config::Ridge;
use crate::energy::{Energies, TipLoad};
use crate::observe::{RidgeProfile, ridge_profile};
use crate::solve::{MinimizeError, Minimized, SolveSettings, newton};

/// Load-path settings.
#[derive(Clone, Copy, Debug, serde::Serialize)]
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
    Minimize { load: f64, error: MinimizeError },
    Modes { load: f64, error: crate::modes::ModeError },
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Minimize { load, error } => write!(f, "at load C_P = {load:e}: {error}"),
            LoadError::Modes { load, error } => write!(f, "at load C_P = {load:e}: {error}"),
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
}

impl LoadRun<'_> {
    fn equilibrium(&mut self, load: f64, from: &[f64]) -> Result<LoadStep, LoadError> {
        let centres = tip_centres(self.ridge);
        self.ridge.model.load = Some(TipLoad { strength: load, centres });
        let m: Minimized = newton::minimize(&self.ridge.model, from, &self.solve, &Default::default())
            .map_err(|error| LoadError::Minimize { load, error })?;
        let x = self.ridge.model.sheet.positions(&m.q);
        let profile = ridge_profile(self.ridge, &m.q, &x);
        let eigenvalues = if self.load.modes > 0 {
            let settings = crate::modes::ModeSettings { count: self.load.modes, threads: self.solve.threads, ..Default::default() };
            crate::modes::lowest_modes(&self.ridge.model, &m.q, &settings).map_err(|error| LoadError::Modes { load, error })?.eigenvalues
        } else {
            Vec::new()
        };
        let lowest = match eigenvalues.first() {
            Some(&l) => Some(l),
            None => lowest_eigenvalue(self.ridge, &m.q, &self.solve),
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
            q: m.q,
        })
    }

    /// Relax at rest, then raise the load until the ridge buckles; refine the threshold.
    pub fn run(&mut self, q_start: &[f64]) -> Result<LoadPath, LoadError> {
        let mut rest = self.equilibrium(0.0, q_start)?;
        let d0 = vertex_distance(self.ridge, &rest.q);
        rest.delta = 0.0;
        (self.on_step)(&rest);
        // First load: potential at rest = fraction × resting energy.
        let centres = tip_centres(self.ridge);
        self.ridge.model.load = Some(TipLoad { strength: 1.0, centres });
        let unit = self.ridge.model.energies(&rest.q).potential;
        let mut load = self.load.first_potential_fraction * rest.energies.total / unit;
        let mut growth = self.load.growth;
        let mut steps: Vec<LoadStep> = Vec::new();
        let mut last = rest.clone();
        while steps.len() < self.load.max_steps && load <= self.load.max_load {
            let mut step = self.equilibrium(load, &last.q)?;
            step.delta = d0 - vertex_distance(self.ridge, &step.q);
            step.buckled = collapsed(&last, step.ridge_strain) && steps.len() + 1 > 1;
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
                // Bisection on C_P between the last pre-buckled state and this one.
                let (mut lo, mut hi) = (last.clone(), step.clone());
                for _ in 0..60 {
                    if hi.load / lo.load - 1.0 < self.load.threshold_tolerance {
                        break;
                    }
                    let mid_load = (lo.load * hi.load).sqrt();
                    let mut mid = self.equilibrium(mid_load, &lo.q)?;
                    mid.delta = d0 - vertex_distance(self.ridge, &mid.q);
                    mid.buckled = collapsed(&lo, mid.ridge_strain);
                    if mid.buckled {
                        hi = mid;
                    } else {
                        lo = mid.clone();
                        steps.push(mid);
                        (self.on_step)(steps.last().unwrap());
                    }
                }
                steps.sort_by(|a, b| a.load.total_cmp(&b.load));
                let threshold = steps.iter().rposition(|s| !s.buckled);
                steps.push(hi);
                (self.on_step)(steps.last().unwrap());
                let buckled = Some(steps.len() - 1);
                return Ok(LoadPath { rest, steps, threshold, buckled });
            }
            (self.on_step)(&step);
            last = step.clone();
            steps.push(step);
            load *= growth;
            // Recover the step size after a cautious stretch.
            growth = (growth * growth).min(self.load.growth);
        }
        Ok(LoadPath { rest, steps, threshold: None, buckled: None })
    }
}
