//! Study plans in TOML: axes whose Cartesian product is the list of cases, and the protocol
//! each case runs. Everything is validated before any computation; an error names the TOML path
//! of the bad value (`axes.lambda[2]`, 0-based, counting the values an axis expands to) and what
//! is allowed.
//!
//! ```
//! use ridgesim::study::plan::Plan;
//!
//! let plan = Plan::from_toml(r#"
//!     name = "demo"
//!     [axes]
//!     lambda = { from = 1e-2, to = 1e-3, count = 3 }   # geometric
//!     dihedral_deg = [90, 110]
//!     resolution = [1]
//!     [protocol]
//!     kind = "relax"
//! "#)?;
//! let cases = plan.cases()?;
//! assert_eq!(cases.len(), 6);
//! assert_eq!(cases[1].config.ridge.dihedral_deg, 110.0);
//! # Ok::<(), ridgesim::error::InputError>(())
//! ```

use crate::config::RidgeConfig;
use crate::error::InputError;
use crate::geometry::Flanks;
use crate::modes::Metric;
use crate::solve::Method;
use crate::solve::relax::Start;
use serde::{Deserialize, Serialize};

/// One value or a list of them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a value or a list of values")]
pub enum OneOrMany<T> {
    /// A single value.
    One(T),
    /// A list.
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    /// The values, in order.
    pub fn values(&self) -> Vec<T> {
        match self {
            OneOrMany::One(x) => vec![x.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// A numeric axis: a value, a list, or a range of `count` values from `from` to `to` (both
/// included): geometric for λ, linear for the dihedral angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged, expecting = "a number, a list of numbers, or a range { from, to, count }")]
pub enum NumberAxis {
    /// A single value.
    One(f64),
    /// A list of values.
    Many(Vec<f64>),
    /// `{ from, to, count }`.
    Range(Range),
}

/// `{ from, to, count }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values (≥ 1; 1 gives `from` alone).
    pub count: u32,
}

/// Values of a range are rounded to this many significant digits (so that a geometric range
/// from 1e-3 to 1e-5 gives 1e-4, not 1.0000000000000002e-4); the ends are exact.
pub const RANGE_DIGITS: usize = 10;

impl NumberAxis {
    /// The values; `field` names the axis in errors.
    pub fn values(&self, field: &str, geometric: bool) -> Result<Vec<f64>, InputError> {
        match self {
            NumberAxis::One(x) => Ok(vec![*x]),
            NumberAxis::Many(v) => Ok(v.clone()),
            NumberAxis::Range(r) => {
                if r.count == 0 || r.count > 10_000 {
                    return Err(InputError::new(format!("{field}.count"), format!("got {}, allowed 1 ≤ count ≤ 10000", r.count)));
                }
                if !r.from.is_finite() || !r.to.is_finite() {
                    return Err(InputError::new(field, "from and to must be finite numbers"));
                }
                if geometric && !(r.from > 0.0 && r.to > 0.0) {
                    return Err(InputError::new(
                        field,
                        format!("a geometric range needs from > 0 and to > 0, got from = {}, to = {}", r.from, r.to),
                    ));
                }
                let n = r.count as usize;
                Ok((0..n)
                    .map(|k| {
                        if k == 0 {
                            return r.from;
                        }
                        if k == n - 1 {
                            return r.to;
                        }
                        let t = k as f64 / (n - 1) as f64;
                        let x = if geometric { r.from * (r.to / r.from).powf(t) } else { r.from + (r.to - r.from) * t };
                        format!("{:.*e}", RANGE_DIGITS - 1, x).parse().unwrap_or(x)
                    })
                    .collect())
            }
        }
    }
}

/// The axes of a study: every combination of their values is one case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axes {
    /// Thickness λ (required): a value, a list, or a geometric range `{ from, to, count }`.
    pub lambda: NumberAxis,
    /// Dihedral angle, degrees (default 90): a value, a list or a linear range.
    #[serde(default = "default_dihedral")]
    pub dihedral_deg: NumberAxis,
    /// Flank length, `short` or `long` (default short).
    #[serde(default = "default_flanks")]
    pub flanks: OneOrMany<Flanks>,
    /// Mesh resolution knob (default: [`crate::default_resolution`] of each λ).
    #[serde(default)]
    pub resolution: Option<OneOrMany<u32>>,
    /// Finest spacing at the vertices in units of h (default 0.4, docs/model.md §3; allowed
    /// 0.2 … 2): a value, a list or a linear range, for refinement studies of the vertex cores.
    #[serde(default = "default_vertex_floor")]
    pub vertex_floor: NumberAxis,
    /// Cells per critical wavelength along the ridge (`--ridge-cells`, 2 … 64; default: the
    /// mesh without the resolved band): a value or a list, for refinement studies along the
    /// ridge (docs/model.md §3).
    #[serde(default)]
    pub ridge_cells: Option<OneOrMany<u32>>,
    /// Resting branch the case starts from, `outward` or `sharp` (default outward; `both` for
    /// the relax protocol only).
    #[serde(default = "default_start")]
    pub start: OneOrMany<Start>,
    /// Shell model (default false): `true` makes the relaxed resting ridge the stress-free
    /// reference state, then loads it (buckle protocol only; `ridgesim buckle --shell`).
    #[serde(default = "default_shell")]
    pub shell: OneOrMany<bool>,
}

fn default_dihedral() -> NumberAxis {
    NumberAxis::One(90.0)
}
fn default_vertex_floor() -> NumberAxis {
    NumberAxis::One(crate::mesh::DEFAULT_VERTEX_FLOOR)
}
fn default_flanks() -> OneOrMany<Flanks> {
    OneOrMany::One(Flanks::Short)
}
fn default_start() -> OneOrMany<Start> {
    OneOrMany::One(Start::Outward)
}
fn default_shell() -> OneOrMany<bool> {
    OneOrMany::One(false)
}

/// Material constants shared by every case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialPlan {
    /// Poisson ratio of the stretching energy (default 1/3).
    #[serde(default = "default_nu")]
    pub nu: f64,
    /// Poisson ratio of the bending energy (default 0, the paper's).
    #[serde(default)]
    pub nu_b: f64,
}

fn default_nu() -> f64 {
    1.0 / 3.0
}

impl Default for MaterialPlan {
    fn default() -> Self {
        MaterialPlan { nu: default_nu(), nu_b: 0.0 }
    }
}

/// Minimiser settings shared by every case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverPlan {
    /// Minimiser of the relax protocol (default newton; the load paths always use Newton).
    #[serde(default = "default_method")]
    pub method: Method,
    /// Reduced gradient norm to stop at, 0 < tolerance ≤ 1e-2 (default 1e-7, κ/X).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Iteration limit per minimisation, 1 ≤ N ≤ 1000000 (default 500).
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
    /// Mesh and thickness continuation in the relax protocol (default true).
    #[serde(default = "default_true")]
    pub continuation: bool,
}

fn default_method() -> Method {
    Method::Newton
}
fn default_tolerance() -> f64 {
    1e-7
}
fn default_max_iterations() -> u32 {
    500
}
fn default_true() -> bool {
    true
}

impl Default for SolverPlan {
    fn default() -> Self {
        SolverPlan {
            method: default_method(),
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            continuation: true,
        }
    }
}

/// The relax protocol: the certified resting ridge (what `ridgesim relax` writes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RelaxProtocol {}

/// The buckle protocol: the load path to the buckling threshold (what `ridgesim buckle` writes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuckleProtocol {
    /// Initial ratio between successive loads, 1 < growth ≤ 100 (default 1.5).
    #[serde(default = "default_growth")]
    pub growth: f64,
    /// Relative precision of the threshold load, 1e-8 ≤ T ≤ 0.5 (default 1e-3).
    #[serde(default = "default_threshold_tolerance")]
    pub threshold_tolerance: f64,
    /// Most load steps, 1 ≤ N ≤ 10000 (default 200).
    #[serde(default = "default_max_steps")]
    pub max_steps: u32,
    /// Lowest Hessian eigenvalues recorded at every equilibrium, 0 ≤ K ≤ 64 (default 0).
    #[serde(default)]
    pub modes: u32,
    /// Displacement-controlled states at these Δ (0 < Δ ≤ 1, no repeats; default none).
    #[serde(default)]
    pub at_delta: Vec<f64>,
}

fn default_growth() -> f64 {
    crate::load::LoadSettings::default().growth
}
fn default_threshold_tolerance() -> f64 {
    1e-3
}
fn default_max_steps() -> u32 {
    200
}

impl Default for BuckleProtocol {
    fn default() -> Self {
        BuckleProtocol {
            growth: default_growth(),
            threshold_tolerance: default_threshold_tolerance(),
            max_steps: default_max_steps(),
            modes: 0,
            at_delta: Vec::new(),
        }
    }
}

/// The modes protocol: the lowest normal modes at an equilibrium (what `ridgesim modes`
/// writes), at a load C_P or a displacement Δ (default: the resting ridge).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModesProtocol {
    /// How many of the lowest modes, 1 ≤ K ≤ 200 (default 8).
    #[serde(default = "default_count")]
    pub count: u32,
    /// `plain` (K_δ, κ/X²) or `mass` (ω, κ/X⁴); default plain.
    #[serde(default = "default_metric")]
    pub metric: Metric,
    /// Tip load C_P ≥ 0 of the equilibrium.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<f64>,
    /// Instead of `load`: the vertex displacement Δ, 0 < Δ ≤ 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta: Option<f64>,
    /// Ratio between successive loads on the way there, 1 < growth ≤ 100 (default 1.5).
    #[serde(default = "default_growth")]
    pub growth: f64,
}

fn default_count() -> u32 {
    8
}
fn default_metric() -> Metric {
    Metric::Plain
}

impl Default for ModesProtocol {
    fn default() -> Self {
        ModesProtocol { count: default_count(), metric: default_metric(), load: None, delta: None, growth: default_growth() }
    }
}

/// What each case runs. The cross-λ `collapse` experiment is not a protocol (yet): run the
/// buckle protocol with `at_delta`, or `ridgesim collapse`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Protocol {
    /// The resting ridge.
    Relax(RelaxProtocol),
    /// The load path to buckling.
    Buckle(BuckleProtocol),
    /// Normal modes at an equilibrium.
    Modes(ModesProtocol),
}

impl Protocol {
    /// `relax`, `buckle` or `modes`.
    pub fn name(&self) -> &'static str {
        match self {
            Protocol::Relax(_) => "relax",
            Protocol::Buckle(_) => "buckle",
            Protocol::Modes(_) => "modes",
        }
    }
}

/// A study plan (a TOML file; see `examples/plans/`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// A short name (job names, logs).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The axes.
    pub axes: Axes,
    /// Material constants.
    #[serde(default)]
    pub material: MaterialPlan,
    /// Minimiser settings.
    #[serde(default)]
    pub solver: SolverPlan,
    /// What each case runs.
    pub protocol: Protocol,
}

/// Solver settings that enter a case's configuration (only those its protocol uses).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSolver {
    /// Gradient tolerance, κ/X.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: u32,
    /// The minimiser (relax only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    /// Continuation (relax only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuation: Option<bool>,
}

/// The full configuration of one case: what its hash is a digest of.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseConfig {
    /// ridgesim's major.minor: results of another minor version are not reused.
    pub ridgesim: String,
    /// The ridge.
    pub ridge: RidgeConfig,
    /// Its starting branch.
    pub start: Start,
    /// Shell model: the relaxed resting ridge is the reference state (buckle protocol).
    pub shell: bool,
    /// The protocol and its settings.
    pub protocol: Protocol,
    /// The solver settings the protocol uses.
    pub solver: CaseSolver,
}

/// One case of a plan: its position in the plan's order and its configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Position in the plan's case order (0-based).
    pub index: usize,
    /// The configuration.
    pub config: CaseConfig,
}

/// Most cases a plan may have (issue 32 item 1): a plan with more is refused, with its count,
/// before anything is written (a 220-byte plan of two 10³-value ranges once became a 606 MB
/// study.json).
pub const MAX_CASES: usize = 100_000;

/// Largest plan file read (a plan is a few hundred bytes of TOML).
pub const MAX_PLAN_BYTES: u64 = 1 << 20;

/// ridgesim's version as major.minor.
pub fn version_major_minor() -> String {
    crate::VERSION.splitn(3, '.').take(2).collect::<Vec<_>>().join(".")
}

fn at(field: &str, i: usize) -> String {
    format!("{field}[{i}]")
}

/// Reject repeated values of an axis, naming the repeat.
fn distinct<T: PartialEq + std::fmt::Debug>(field: &str, values: &[T]) -> Result<(), InputError> {
    if values.is_empty() {
        return Err(InputError::new(field, "is empty; give at least one value"));
    }
    for (i, x) in values.iter().enumerate() {
        if let Some(j) = values[..i].iter().position(|y| y == x) {
            return Err(InputError::new(at(field, i), format!("{x:?} repeats {}", at(field, j))));
        }
    }
    Ok(())
}

impl Plan {
    /// Parse a plan (unknown keys are errors), then validate it.
    pub fn from_toml(text: &str) -> Result<Plan, InputError> {
        let plan: Plan = toml::from_str(text).map_err(|e| {
            // One line: where, then what (toml's own rendering spans several lines).
            let place = e.span().map_or(String::new(), |s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                format!("line {line}, column {column}: ")
            });
            InputError::new("plan", format!("{place}{}", e.message().trim_end().replace('\n', " ")))
        })?;
        plan.validate()?;
        Ok(plan)
    }

    /// Read and parse a plan file (a regular file of at most [`MAX_PLAN_BYTES`]).
    pub fn read(path: &std::path::Path) -> Result<Plan, crate::Error> {
        let text = crate::io::read_text_capped(path, MAX_PLAN_BYTES).map_err(|e| e.into_error(path, "plan"))?;
        Plan::from_file_text(&text, path)
    }

    /// Parse the text of the plan file at `path` (errors name the file), for a caller that keeps
    /// the text too.
    pub fn from_file_text(text: &str, path: &std::path::Path) -> Result<Plan, crate::Error> {
        Plan::from_toml(text).map_err(|e| {
            let message = if e.field == "plan" { e.message } else { format!("{}: {}", e.field, e.message) };
            InputError::new("plan", format!("{}: {message}", path.display())).into()
        })
    }

    /// A name for jobs and logs: `name`, else `study`.
    pub fn label(&self) -> String {
        self.name.clone().filter(|n| !n.is_empty()).unwrap_or_else(|| "study".into())
    }

    /// Check every value (the protocol, the solver, each axis, every case's ridge), naming the
    /// TOML path of the first bad one.
    pub fn validate(&self) -> Result<(), InputError> {
        self.cases().map(|_| ())
    }

    fn validate_settings(&self) -> Result<(), InputError> {
        let s = &self.solver;
        if !(s.tolerance.is_finite() && s.tolerance > 0.0 && s.tolerance <= 1e-2) {
            return Err(InputError::new("solver.tolerance", format!("got {:e}, allowed 0 < tolerance ≤ 1e-2 (κ/X)", s.tolerance)));
        }
        if !(1..=1_000_000).contains(&s.max_iterations) {
            return Err(InputError::new(
                "solver.max_iterations",
                format!("got {}, allowed 1 ≤ max_iterations ≤ 1000000", s.max_iterations),
            ));
        }
        let growth = |g: f64| {
            if g.is_finite() && g > 1.0 && g <= 100.0 {
                Ok(())
            } else {
                Err(InputError::new("protocol.growth", format!("got {g}, allowed 1 < growth ≤ 100")))
            }
        };
        match &self.protocol {
            Protocol::Relax(_) => {}
            Protocol::Buckle(b) => {
                growth(b.growth)?;
                crate::error::in_range("protocol.threshold_tolerance", b.threshold_tolerance, 1e-8, 0.5)?;
                if !(1..=10_000).contains(&b.max_steps) {
                    return Err(InputError::new("protocol.max_steps", format!("got {}, allowed 1 ≤ max_steps ≤ 10000", b.max_steps)));
                }
                if b.modes > 64 {
                    return Err(InputError::new("protocol.modes", format!("got {}, allowed 0 ≤ modes ≤ 64", b.modes)));
                }
                for (i, &d) in b.at_delta.iter().enumerate() {
                    crate::error::in_range("at_delta", d, 1e-12, 1.0)
                        .map_err(|e| InputError::new(at("protocol.at_delta", i), e.message))?;
                }
                distinct("protocol.at_delta", &b.at_delta).or_else(|e| if b.at_delta.is_empty() { Ok(()) } else { Err(e) })?;
            }
            Protocol::Modes(m) => {
                growth(m.growth)?;
                if !(1..=200).contains(&m.count) {
                    return Err(InputError::new("protocol.count", format!("got {}, allowed 1 ≤ count ≤ 200", m.count)));
                }
                if m.load.is_some() && m.delta.is_some() {
                    return Err(InputError::new("protocol.delta", "give load or delta, not both"));
                }
                if let Some(c) = m.load {
                    crate::error::in_range("protocol.load", c, 0.0, 1e30)?;
                }
                if let Some(d) = m.delta
                    && !(d.is_finite() && d > 0.0 && d <= 0.5)
                {
                    return Err(InputError::new(
                        "protocol.delta",
                        format!("got {d}, allowed 0 < delta ≤ 0.5 (Δ = 0 is the resting ridge)"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The cases: the Cartesian product of the axes in the order λ, dihedral, flanks,
    /// resolution, vertex floor, ridge cells, start, shell (the last varying fastest), each validated.
    pub fn cases(&self) -> Result<Vec<Case>, InputError> {
        self.validate_settings()?;
        let a = &self.axes;
        let lambdas = a.lambda.values("axes.lambda", true)?;
        let dihedrals = a.dihedral_deg.values("axes.dihedral_deg", false)?;
        let flanks = a.flanks.values();
        let resolutions = a.resolution.as_ref().map(OneOrMany::values);
        let floors = a.vertex_floor.values("axes.vertex_floor", false)?;
        let ridge_cells: Vec<Option<u32>> = a.ridge_cells.as_ref().map_or(vec![None], |r| r.values().into_iter().map(Some).collect());
        let starts = a.start.values();
        let shells = a.shell.values();
        let n_res = resolutions.as_ref().map_or(1, Vec::len);
        let count = [lambdas.len(), dihedrals.len(), flanks.len(), n_res, floors.len(), ridge_cells.len(), starts.len(), shells.len()]
            .iter()
            .fold(1usize, |a, &b| a.saturating_mul(b));
        if count > MAX_CASES {
            return Err(InputError::new(
                "plan",
                format!(
                    "{count} cases (the product of the axes' lengths), allowed at most {MAX_CASES}: split the study into several plans"
                ),
            ));
        }
        distinct("axes.lambda", &lambdas)?;
        distinct("axes.dihedral_deg", &dihedrals)?;
        distinct("axes.flanks", &flanks)?;
        if let Some(r) = &resolutions {
            distinct("axes.resolution", r)?;
        }
        distinct("axes.vertex_floor", &floors)?;
        distinct("axes.ridge_cells", &ridge_cells)?;
        distinct("axes.start", &starts)?;
        distinct("axes.shell", &shells)?;
        for (i, s) in starts.iter().enumerate() {
            if *s == Start::Both && !matches!(self.protocol, Protocol::Relax(_)) {
                return Err(InputError::new(at("axes.start", i), "a load path starts from one branch: outward or sharp"));
            }
        }
        for (i, &s) in shells.iter().enumerate() {
            if s && !matches!(self.protocol, Protocol::Buckle(_)) {
                return Err(InputError::new(at("axes.shell", i), "shells are loaded by the buckle protocol only (allowed here: false)"));
            }
        }
        let solver = match self.protocol {
            Protocol::Relax(_) => CaseSolver {
                tolerance: self.solver.tolerance,
                max_iterations: self.solver.max_iterations,
                method: Some(self.solver.method),
                continuation: Some(self.solver.continuation),
            },
            _ => CaseSolver {
                tolerance: self.solver.tolerance,
                max_iterations: self.solver.max_iterations,
                method: None,
                continuation: None,
            },
        };
        let version = version_major_minor();
        let mut cases = Vec::new();
        for (il, &lambda) in lambdas.iter().enumerate() {
            for (id, &dihedral_deg) in dihedrals.iter().enumerate() {
                for (ifl, &fl) in flanks.iter().enumerate() {
                    let cells = &ridge_cells;
                    let mesh_axes = (0..n_res).flat_map(|ir| {
                        floors.iter().enumerate().flat_map(move |f| cells.iter().copied().enumerate().map(move |c| (ir, f, c)))
                    });
                    for (ir, (iv, &vertex_floor), (ic, ridge_cells)) in mesh_axes {
                        let resolution = resolutions.as_ref().map_or_else(|| crate::default_resolution(lambda), |r| r[ir]);
                        let ridge = RidgeConfig {
                            lambda,
                            dihedral_deg,
                            flanks: fl,
                            resolution,
                            nu: self.material.nu,
                            nu_b: self.material.nu_b,
                            vertex_floor,
                            ridge_cells,
                        };
                        ridge.validate().map_err(|e| {
                            let field = match e.field.as_str() {
                                "lambda" => at("axes.lambda", il),
                                "dihedral" => at("axes.dihedral_deg", id),
                                "flanks" => at("axes.flanks", ifl),
                                "resolution" if resolutions.is_some() => at("axes.resolution", ir),
                                "resolution" => format!("{} (its default resolution {resolution})", at("axes.lambda", il)),
                                "nu" => "material.nu".into(),
                                "nu-b" => "material.nu_b".into(),
                                "vertex-floor" => at("axes.vertex_floor", iv),
                                "ridge-cells" => at("axes.ridge_cells", ic),
                                other => other.to_string(),
                            };
                            InputError::new(field, e.message)
                        })?;
                        for &start in &starts {
                            for &shell in &shells {
                                let config =
                                    CaseConfig { ridgesim: version.clone(), ridge, start, shell, protocol: self.protocol.clone(), solver };
                                cases.push(Case { index: cases.len(), config });
                            }
                        }
                    }
                }
            }
        }
        Ok(cases)
    }
}
