//! The paper's claims (docs/model.md §9) measured on the studies' results: one row each with
//! the paper's number, ridgesim's, the band it is judged in and the verdict. Bands are stated
//! once here and in the report; nothing is tuned toward the paper — a claim outside its band
//! fails and says so.

use super::data::{BuckleCase, Data};
use crate::analysis::{PowerFit, power_fit};
use crate::solve::relax::Start;
use serde::{Deserialize, Serialize};

/// How a claim came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Within the band.
    Pass,
    /// Outside the band.
    Fail,
    /// Measured and shown, not graded (the paper's number is in another normalisation).
    Info,
    /// Not enough finished cases to measure it.
    Missing,
}

impl Verdict {
    /// As the report prints it.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Info => "info",
            Verdict::Missing => "missing",
        }
    }
}

/// One measured claim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    /// A stable key (`rest_exponent`, …).
    pub id: String,
    /// What is measured.
    pub quantity: String,
    /// The paper's number, as the paper gives it.
    pub paper: String,
    /// ridgesim's number, with its uncertainty or range where there is one.
    pub ridgesim: String,
    /// The paper's number as a number (None for a qualitative claim).
    pub paper_value: Option<f64>,
    /// ridgesim's headline number.
    pub value: Option<f64>,
    /// (value − paper)/|paper| where both are numbers.
    pub relative_difference: Option<f64>,
    /// The band the verdict uses.
    pub band: String,
    /// The verdict.
    pub verdict: Verdict,
    /// The studies it is measured on.
    pub source: String,
}

impl Claim {
    fn new(id: &str, quantity: &str, paper: &str, band: &str, source: &str) -> Claim {
        Claim {
            id: id.into(),
            quantity: quantity.into(),
            paper: paper.into(),
            ridgesim: "—".into(),
            paper_value: None,
            value: None,
            relative_difference: None,
            band: band.into(),
            verdict: Verdict::Missing,
            source: source.into(),
        }
    }

    /// Set the measured value and grade it: pass when `ok`.
    fn measured(mut self, value: f64, paper_value: Option<f64>, text: String, ok: Option<bool>) -> Claim {
        self.value = Some(value).filter(|v| v.is_finite());
        self.paper_value = paper_value;
        self.relative_difference = paper_value.filter(|p| *p != 0.0).map(|p| (value - p) / p.abs()).filter(|d| d.is_finite());
        self.ridgesim = text;
        self.verdict = match ok {
            Some(true) => Verdict::Pass,
            Some(false) => Verdict::Fail,
            None => Verdict::Info,
        };
        self
    }

    /// Add `text` (if any) to the ridgesim column.
    fn append_text(mut self, text: Option<String>) -> Claim {
        if let Some(t) = text {
            self.ridgesim += &t;
        }
        self
    }

    /// Grade an exponent b ± σ against `paper` within ±`band`.
    fn exponent(self, fit: Option<PowerFit>, paper: f64, band: f64) -> Claim {
        match fit {
            Some(f) if f.points >= 3 => {
                let text = format!("{:.3} ± {:.3} ({} points)", f.exponent, f.exponent_stderr, f.points);
                self.measured(f.exponent, Some(paper), text, Some((f.exponent - paper).abs() <= band))
            }
            _ => self,
        }
    }

    /// Grade a value against [lo, hi].
    fn within(self, value: Option<f64>, paper: Option<f64>, lo: f64, hi: f64, text: impl FnOnce(f64) -> String) -> Claim {
        match value.filter(|v| v.is_finite()) {
            Some(v) => {
                let t = text(v);
                self.measured(v, paper, t, Some((lo..=hi).contains(&v)))
            }
            None => self,
        }
    }
}

fn fit(points: &[(f64, f64)]) -> Option<PowerFit> {
    let (x, y): (Vec<f64>, Vec<f64>) = points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).unzip();
    power_fit(&x, &y)
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn min_max(v: &[f64]) -> Option<(f64, f64)> {
    let finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    (!finite.is_empty())
        .then(|| (finite.iter().copied().fold(f64::INFINITY, f64::min), finite.iter().copied().fold(f64::NEG_INFINITY, f64::max)))
}

/// (max − min)/mean.
fn spread(v: &[f64]) -> Option<f64> {
    let (lo, hi) = min_max(v)?;
    let m = mean(v)?;
    (v.len() >= 2 && m != 0.0).then(|| (hi - lo) / m.abs())
}

/// Half-angle α = (π − dihedral)/2 of a case, radians (docs/model.md §2).
pub fn alpha(c: &BuckleCase) -> f64 {
    (180.0 - c.config.ridge.dihedral_deg).to_radians() / 2.0
}

/// E_c (bending + stretching at the threshold).
pub fn e_c(c: &BuckleCase) -> f64 {
    c.summary.threshold.as_ref().map_or(f64::NAN, |t| t.energy)
}

/// Δ_c (per vertex).
pub fn delta_c(c: &BuckleCase) -> f64 {
    c.summary.threshold.as_ref().map_or(f64::NAN, |t| t.delta)
}

/// Peak ridge-line |ε|/(hC) at the threshold.
pub fn max_ratio(c: &BuckleCase) -> f64 {
    c.summary.threshold.as_ref().map_or(f64::NAN, |t| t.max_ratio)
}

/// Γ of the fit with E₀ fixed to the resting energy (the paper's form).
pub fn gamma(c: &BuckleCase) -> f64 {
    c.summary.fit_fixed_e0.as_ref().map_or(f64::NAN, |f| f.gamma)
}

/// The force conjugate to Δ at the threshold from the fixed-E₀ fit: dE/dΔ = Γ(Δ_c − Δ₀).
pub fn tip_force(c: &BuckleCase) -> f64 {
    c.summary.fit_fixed_e0.as_ref().map_or(f64::NAN, |f| f.gamma * (delta_c(c) - f.delta0))
}

/// (E_c − E₀)/E₀.
pub fn excess(c: &BuckleCase) -> f64 {
    c.summary.energy_ratio.map_or(f64::NAN, |r| r - 1.0)
}

/// The load paths against λ from one resting branch: the `thickness` study (outward) or the
/// `sharp` study.
pub fn branch(data: &Data, start: Start) -> Vec<&BuckleCase> {
    let study = if start == Start::Sharp { "sharp" } else { "thickness" };
    data.cases(study, |c| c.config.start == start)
}

/// |C_⊥| near the ridge midpoint of a named state ([`crate::observe::RidgeProfile::near_midpoint`]:
/// the two segments either side of the midpoint pair, which carries the mesh's dimple).
pub fn midpoint_curvature(c: &BuckleCase, state: &str) -> Option<f64> {
    Some(c.profile(state).ok()?.near_midpoint().1).filter(|k| k.is_finite())
}

/// Γ of E = E₀ + ½Γ(Δ−Δ₀)² (E₀ fixed to the resting energy) fitted over the pre-buckled states
/// with lo·Δ_c < Δ ≤ hi·Δ_c (the rest state, Δ = 0, never: as the summary's fit); None with fewer
/// than three such states.
pub fn gamma_over(c: &BuckleCase, lo: f64, hi: f64) -> Option<f64> {
    let p = c.csv("path").ok()?;
    let dc = delta_c(c);
    let (d, b, st, buckled) = (p.column("delta"), p.column("energy_bending"), p.column("energy_stretching"), p.column("buckled"));
    let (x, y): (Vec<f64>, Vec<f64>) = (0..d.len())
        .filter(|&i| buckled.get(i) == Some(&0.0) && d[i] > 0.0 && d[i] > lo * dc && d[i] <= hi * dc * (1.0 + 1e-12))
        .map(|i| (d[i], b[i] + st[i]))
        .unzip();
    if x.len() < 3 {
        return None;
    }
    crate::analysis::quadratic_fit_fixed_e0(&x, &y, c.summary.rest.energy).map(|f| f.gamma).filter(|g| g.is_finite())
}

/// Largest |B/B₀ − 1| of the bending energy over the pre-buckled load path.
pub fn bending_variation(c: &BuckleCase) -> Option<f64> {
    let p = c.csv("path").ok()?;
    let (b, buckled) = (p.column("energy_bending"), p.column("buckled"));
    let b0 = *b.first()?;
    b.iter().zip(&buckled).filter(|(_, k)| **k == 0.0).map(|(x, _)| (x / b0 - 1.0).abs()).reduce(f64::max)
}

/// Slope dK/dσ̃ of each recorded eigenvalue near the threshold (σ̃ = 1 − Δ/Δ_c ≤ 0.5), by
/// least squares over the pre-buckled path.
pub fn mode_slopes(c: &BuckleCase) -> Vec<f64> {
    let Ok(p) = c.csv("path") else { return Vec::new() };
    let dc = delta_c(c);
    let (delta, buckled) = (p.column("delta"), p.column("buckled"));
    let mut slopes = Vec::new();
    for j in 1.. {
        let eig = p.column(&format!("eig_{j}"));
        if eig.is_empty() {
            break;
        }
        let pts: Vec<(f64, f64)> = (0..delta.len())
            .filter(|&i| buckled[i] == 0.0 && eig[i].is_finite())
            .map(|i| (1.0 - delta[i] / dc, eig[i]))
            .filter(|(s, _)| (0.0..=0.5).contains(s))
            .collect();
        let (x, y): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
        slopes.push(if x.len() < 3 { f64::NAN } else { crate::analysis::slope(&x, &y).unwrap_or(f64::NAN) });
    }
    slopes
}

fn lambdas(cases: &[&BuckleCase]) -> String {
    match min_max(&cases.iter().map(|c| c.lambda()).collect::<Vec<_>>()) {
        Some((lo, hi)) => format!("λ = {lo:.3e} … {hi:.3e}"),
        None => String::new(),
    }
}

/// The λ the paper's angle study used.
pub const ANGLES_LAMBDA: f64 = 5.6e-4;

/// The angle cases at the λ nearest the paper's 5.6e-4 (the angle study may span several λ).
pub fn angles_at_paper_lambda<'a>(cases: &[&'a BuckleCase]) -> Vec<&'a BuckleCase> {
    let nearest = cases.iter().map(|c| c.lambda()).min_by(|a, b| (a / ANGLES_LAMBDA).ln().abs().total_cmp(&(b / ANGLES_LAMBDA).ln().abs()));
    cases.iter().copied().filter(|c| Some(c.lambda()) == nearest).collect()
}

/// The cases grouped by λ (ascending), each group in the plan's order.
pub fn by_lambda<'a>(cases: &[&'a BuckleCase]) -> Vec<(f64, Vec<&'a BuckleCase>)> {
    let mut groups: Vec<(f64, Vec<&BuckleCase>)> = Vec::new();
    for c in cases {
        match groups.iter_mut().find(|g| g.0 == c.lambda()) {
            Some(g) => g.1.push(c),
            None => groups.push((c.lambda(), vec![c])),
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    groups
}

/// The largest over groups of (max − min)/mean of `f`, with the group's λ.
fn worst_spread(groups: &[(f64, Vec<f64>)]) -> Option<(f64, f64)> {
    groups.iter().filter_map(|(l, v)| Some((*l, spread(v)?))).max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The part of `energy` beyond `observe::VERTEX_CORE_RADIUS` of the vertices, from a summary's
/// split (None for a summary without one, made before 0.3.1).
fn outside_vertex_cores(energy: f64, split: Option<&[crate::observe::VertexCoreEnergy; 4]>) -> Option<f64> {
    Some(energy - crate::observe::core_radius_energy(split?)?)
}

/// Every claim the studies measure, in the order of docs/model.md §9.
pub fn claims(data: &Data) -> Vec<Claim> {
    let outward = branch(data, Start::Outward);
    let sharp = branch(data, Start::Sharp);
    let all_angles = data.cases("angles", |_| true);
    let angles = angles_at_paper_lambda(&all_angles);
    let long = data.cases("long_flanks", |c| c.config.ridge.flanks == crate::geometry::Flanks::Long);
    let short = data.cases("long_flanks", |c| c.config.ridge.flanks == crate::geometry::Flanks::Short);
    let shells = data.cases("shells", |c| c.config.shell);
    let ridges = data.cases("shells", |c| !c.config.shell);
    let relax = data.relax.get("resting").cloned().unwrap_or_default();
    let mut out = Vec::new();

    // Energies against λ.
    let rest: Vec<(f64, f64)> = relax.iter().map(|c| (c.config.ridge.lambda, c.summary.energy.total)).collect();
    out.push(Claim::new("rest_exponent", "resting energy E₀ ∝ λ^b (π/2 ridge)", "b = −0.32 (theory −1/3)", "±0.03", "resting").exponent(
        fit(&rest),
        -0.32,
        0.03,
    ));
    for (name, cases, source) in [("", &outward, "thickness"), ("_sharp", &sharp, "sharp")] {
        let threshold: Vec<(f64, f64)> = cases.iter().map(|c| (c.lambda(), e_c(c))).collect();
        let which = if name.is_empty() { "outward" } else { "sharp-fold" };
        out.push(
            Claim::new(
                &format!("threshold_exponent{name}"),
                &format!("threshold energy E_c ∝ λ^b ({which} branch)"),
                "b = −0.31",
                "±0.03",
                source,
            )
            .exponent(fit(&threshold), -0.31, 0.03),
        );
    }
    let study = |name: &str| if name == "sharp" { "sharp" } else { "thickness" };
    for (name, cases) in [("outward", &outward), ("sharp", &sharp)] {
        let ex: Vec<f64> = cases.iter().map(|c| excess(c)).collect();
        let m = mean(&ex);
        out.push(
            Claim::new(
                &format!("excess_value_{name}"),
                &format!("(E_c − E₀)/E₀, mean ({name} branch)"),
                "≈ 0.2",
                "[0.15, 0.25]",
                study(name),
            )
            .within(m, Some(0.2), 0.15, 0.25, |v| {
                let (lo, hi) = min_max(&ex).unwrap_or((v, v));
                format!("{v:.3} (range {lo:.3} … {hi:.3}; {})", lambdas(cases))
            }),
        );
        let pts: Vec<(f64, f64)> = cases.iter().map(|c| (c.lambda(), excess(c))).collect();
        out.push(
            Claim::new(
                &format!("excess_exponent_{name}"),
                &format!("(E_c − E₀)/E₀ ∝ λ^b ({name} branch)"),
                "b = 0.05 ± 0.02",
                "±0.03",
                study(name),
            )
            .exponent(fit(&pts), 0.05, 0.03),
        );
    }

    // The similarity collapse.
    let peak = data.collapse.summary.spreads.iter().map(|s| s.peak_spread).fold(f64::NAN, f64::max);
    out.push(
        Claim::new(
            "collapse_peaks",
            "C_⊥λ^{1/3} profiles at equal Δλ^{−2/3}: spread of the peaks",
            "profiles collapse",
            "≤ 0.10",
            "collapse",
        )
        .within(Some(peak), None, 0.0, 0.10, |v| {
            format!(
                "largest peak spread {:.1}% over {} λ at Δλ^{{−2/3}} = {:?}",
                100.0 * v,
                data.collapse.summary.lambdas.len(),
                data.collapse.summary.scaled
            )
        }),
    );
    // The profiles at threshold (paper §3.2: identical at equal Δλ^{−2/3}; the thresholds lie at
    // nearly equal Δ_cλ^{−2/3}): peak |C_⊥|λ^{1/3} on the bisector over λ = 1.25e-4 … 1.25e-3.
    let at_threshold: Vec<(f64, f64, f64)> = outward
        .iter()
        .filter(|c| (1.2e-4..=1.3e-3).contains(&c.lambda()))
        .filter_map(|c| {
            let p = c.profile("threshold").ok()?;
            let peak = p.bisector_curvature.iter().map(|k| k.abs()).fold(f64::NAN, f64::max);
            Some((c.lambda(), peak * c.lambda().cbrt(), delta_c(c) * c.lambda().powf(-2.0 / 3.0)))
        })
        .filter(|t| t.1.is_finite())
        .collect();
    let claim = Claim::new(
        "threshold_profiles",
        "C_⊥λ^{1/3} profiles at threshold, λ = 1.25e-4 … 1.25e-3: spread of the peaks",
        "identical profiles",
        "≤ 0.10",
        "thickness",
    );
    out.push(if at_threshold.len() >= 2 {
        let peaks: Vec<f64> = at_threshold.iter().map(|t| t.1).collect();
        let scaled: Vec<f64> = at_threshold.iter().map(|t| t.2).collect();
        let (lo, hi) = min_max(&peaks).unwrap_or((f64::NAN, f64::NAN));
        let (dlo, dhi) = min_max(&scaled).unwrap_or((f64::NAN, f64::NAN));
        claim.within(spread(&peaks), None, 0.0, 0.10, |v| {
            format!("{:.1}% over {} λ (peaks {lo:.3} … {hi:.3}; Δ_cλ^{{−2/3}} = {dlo:.3} … {dhi:.3})", 100.0 * v, at_threshold.len())
        })
    } else {
        claim
    });
    let dc: Vec<(f64, f64)> = outward.iter().map(|c| (c.lambda(), delta_c(c))).collect();
    out.push(
        Claim::new("delta_c_exponent", "threshold displacement Δ_c ∝ λ^b", "b = 2/3 (the collapse's Δλ^{−2/3})", "±0.05", "thickness")
            .exponent(fit(&dc), 2.0 / 3.0, 0.05),
    );

    // Angles.
    let at = |cases: &[&BuckleCase]| cases.first().map_or(String::new(), |c| format!(", λ = {:.2e}", c.lambda()));
    let a_rest: Vec<(f64, f64)> = angles.iter().map(|c| (alpha(c), c.summary.rest.energy)).collect();
    out.push(
        Claim::new(
            "alpha_rest_exponent",
            &format!("resting energy ∝ α^b, 90°…126°{}", at(&angles)),
            "b = 2.31 (theory 7/3)",
            "±0.10",
            "angles",
        )
        .exponent(fit(&a_rest), 2.31, 0.10),
    );
    let a_th: Vec<(f64, f64)> = angles.iter().map(|c| (alpha(c), e_c(c))).collect();
    out.push(
        Claim::new("alpha_threshold_exponent", &format!("threshold energy ∝ α^b, 90°…126°{}", at(&angles)), "b = 2.29", "±0.10", "angles")
            .exponent(fit(&a_th), 2.29, 0.10),
    );
    // The split of docs/fidelity.md row 5: the energy away from the vertex cores is the ridge's
    // (theory α^{7/3}); the cores scale more slowly. Only summaries made since 0.3.1 carry it.
    let o_rest: Option<Vec<(f64, f64)>> = angles
        .iter()
        .map(|c| Some((alpha(c), outside_vertex_cores(c.summary.rest.energy, c.summary.rest.vertex_core.as_ref())?)))
        .collect();
    let o_th: Option<Vec<(f64, f64)>> = angles
        .iter()
        .map(|c| {
            let t = c.summary.threshold.as_ref()?;
            Some((alpha(c), outside_vertex_cores(t.energy, t.vertex_core.as_ref())?))
        })
        .collect();
    out.push(
        Claim::new(
            "alpha_exponent_outside_vertex_cores",
            &format!("resting energy beyond 0.05 X of the vertices ∝ α^b, 90°…126°{}: the ridge's own exponent", at(&angles)),
            "theory 7/3 (the paper fits the whole sheet)",
            "±0.10",
            "angles",
        )
        .exponent(o_rest.as_deref().and_then(fit), 7.0 / 3.0, 0.10)
        .append_text(
            o_th.as_deref()
                .and_then(fit)
                .filter(|f| f.points >= 3)
                .map(|f| format!("; threshold {:.3} ± {:.3}", f.exponent, f.exponent_stderr)),
        ),
    );
    // The exponents approach theory's 7/3 as the sheet thins: the same fits at the thinnest λ of
    // the study (when it is not the paper's).
    let thinnest =
        by_lambda(&all_angles).into_iter().next().filter(|(l, g)| g.len() >= 3 && Some(*l) != angles.first().map(|c| c.lambda()));
    if let Some((l, g)) = thinnest {
        let rest: Vec<(f64, f64)> = g.iter().map(|c| (alpha(c), c.summary.rest.energy)).collect();
        let th: Vec<(f64, f64)> = g.iter().map(|c| (alpha(c), e_c(c))).collect();
        out.push(
            Claim::new(
                "alpha_exponents_thinnest",
                &format!("resting and threshold energy ∝ α^b, 90°…126°, thinnest λ = {l:.2e}: the rest exponent"),
                "theory 7/3 as λ → 0",
                "±0.10",
                "angles",
            )
            .exponent(fit(&rest), 7.0 / 3.0, 0.10)
            .append_text(fit(&th).map(|f| format!("; threshold {:.3} ± {:.3}", f.exponent, f.exponent_stderr))),
        );
    }
    let ratios: Vec<f64> = all_angles.iter().chain(&long).map(|c| c.summary.energy_ratio.unwrap_or(f64::NAN)).collect();
    out.push(
        Claim::new(
            "ratio_all_geometries",
            "E_c/E₀ for every angle and for long flanks",
            "≈ 1.2",
            "every case in [1.10, 1.35]",
            "angles, long_flanks",
        )
        .within(min_max(&ratios).map(|(lo, hi)| if lo < 1.10 { lo } else { hi }), Some(1.2), 1.10, 1.35, |_| {
            let (lo, hi) = min_max(&ratios).unwrap_or((f64::NAN, f64::NAN));
            format!("{lo:.3} … {hi:.3} ({} cases)", ratios.len())
        }),
    );

    // Γ.
    let g: Vec<f64> = outward.iter().map(|c| gamma(c) * c.lambda().powf(1.65)).collect();
    out.push(Claim::new("gamma_prefactor", "Γλ^{1.65} of E = E₀ + ½Γ(Δ−Δ₀)² (E₀ fixed), κ/X²", "3.2", "±30%", "thickness").within(
        mean(&g),
        Some(3.2),
        3.2 * 0.7,
        3.2 * 1.3,
        |v| {
            let (lo, hi) = min_max(&g).unwrap_or((v, v));
            format!("{v:.2} (range {lo:.2} … {hi:.2})")
        },
    ));
    // E(Δ) is not exactly quadratic: its curvature falls towards the threshold, so Γ depends on
    // the part of the path fitted. The upper half (Δ ≥ Δ_c/2) and the lower half separately.
    let upper: Vec<f64> = outward.iter().filter_map(|c| Some(gamma_over(c, 0.5, 1.0)? * c.lambda().powf(1.65))).collect();
    let lower: Vec<f64> = outward.iter().filter_map(|c| Some(gamma_over(c, 0.0, 0.5)? * c.lambda().powf(1.65))).collect();
    out.push(
        Claim::new(
            "gamma_prefactor_upper",
            "Γλ^{1.65} fitted over the upper half of the path (Δ ≥ Δ_c/2, E₀ fixed), κ/X²",
            "3.2",
            "±30%",
            "thickness",
        )
        .within(mean(&upper), Some(3.2), 3.2 * 0.7, 3.2 * 1.3, |v| {
            let (lo, hi) = min_max(&upper).unwrap_or((v, v));
            let (llo, lhi) = min_max(&lower).unwrap_or((f64::NAN, f64::NAN));
            format!("{v:.2} (range {lo:.2} … {hi:.2}; the lower half gives {llo:.2} … {lhi:.2})")
        }),
    );
    let gl: Vec<(f64, f64)> = outward.iter().map(|c| (c.lambda(), gamma(c))).collect();
    out.push(Claim::new("gamma_exponent", "Γ ∝ λ^b", "b = −1.65", "±0.10", "thickness").exponent(fit(&gl), -1.65, 0.10));
    let groups = by_lambda(&all_angles);
    // Issue 12 states the λ ranges of these two claims (Γ over 1.25e-3 … 1.25e-4, the λ^{1/3}
    // collapse over 1.25e-3 … 2.5e-4, the paper's figure): they are graded there, and the
    // study's other λ are reported beside the grade.
    let within_lambdas = |l: f64, thinnest: f64| l >= thinnest * (1.0 - 1e-9) && l <= 1.25e-3 * (1.0 + 1e-9);
    let ga_all: Vec<(f64, Vec<f64>)> = groups.iter().map(|(l, g)| (*l, g.iter().map(|c| gamma(c)).collect())).collect();
    let (ga, ga_other): (Vec<(f64, Vec<f64>)>, Vec<(f64, Vec<f64>)>) = ga_all.into_iter().partition(|(l, _)| within_lambdas(*l, 1.25e-4));
    out.push(
        Claim::new(
            "gamma_angles",
            "Γ against the angle: (max − min)/mean over 90°…126°, worst λ of 1.25e-3 … 1.25e-4",
            "nearly angle independent",
            "≤ 0.20",
            "angles",
        )
        .within(worst_spread(&ga).map(|w| w.1), None, 0.0, 0.20, |v| {
            let l = worst_spread(&ga).map_or(f64::NAN, |w| w.0);
            let other =
                worst_spread(&ga_other).map_or(String::new(), |(l, w)| format!("; other λ: up to {:.1}% at λ = {l:.2e}", 100.0 * w));
            format!("{:.1}% (at λ = {l:.2e}; {} λ){other}", 100.0 * v, ga.len())
        }),
    );
    // Energies rescaled by λ^{1/3} fall on one curve of α per state (issue 12): the spread
    // over λ of Eλ^{1/3} at each angle, the worst angle.
    for (id, name, energy) in [("alpha_rescaled_rest", "E₀", 0usize), ("alpha_rescaled_threshold", "E_c", 1)] {
        let per_angle = |cases: &mut dyn Iterator<Item = &&BuckleCase>| -> Vec<(f64, Vec<f64>)> {
            let mut per_angle: Vec<(f64, Vec<f64>)> = Vec::new();
            for c in cases {
                let e = if energy == 0 { c.summary.rest.energy } else { e_c(c) } * c.lambda().powf(1.0 / 3.0);
                let d = c.config.ridge.dihedral_deg;
                match per_angle.iter_mut().find(|g| g.0 == d) {
                    Some(g) => g.1.push(e),
                    None => per_angle.push((d, vec![e])),
                }
            }
            per_angle
        };
        let graded = per_angle(&mut all_angles.iter().filter(|c| within_lambdas(c.lambda(), 2.5e-4)));
        let worst = worst_spread(&graded);
        let n_graded = groups.iter().filter(|(l, _)| within_lambdas(*l, 2.5e-4)).count();
        let all = (n_graded < groups.len()).then(|| worst_spread(&per_angle(&mut all_angles.iter()))).flatten();
        out.push(
            Claim::new(
                id,
                &format!("{name}λ^(1/3) against α: one curve for λ = 1.25e-3 … 2.5e-4 (spread over λ, worst angle)"),
                "one line per state",
                "≤ 0.05",
                "angles",
            )
            .within(worst.map(|w| w.1), None, 0.0, 0.05, |v| {
                let all = all.map_or(String::new(), |(d, w)| format!("; all {} λ: {:.1}% at {d:.0}°", groups.len(), 100.0 * w));
                format!("{:.1}% (at {:.0}°; {n_graded} λ){all}", 100.0 * v, worst.map_or(f64::NAN, |w| w.0))
            }),
        );
    }

    // ε/(hC) at threshold.
    let mr: Vec<f64> = outward.iter().map(|c| max_ratio(c)).collect();
    let (mr_lo, mr_hi) = min_max(&mr).unwrap_or((f64::NAN, f64::NAN));
    out.push(
        Claim::new(
            "ratio_threshold",
            "peak ridge-line |ε|/(hC) at threshold",
            "≈ 20% above 0.61 (0.73)",
            "every λ in 0.61·(1.2 ± 0.15) = [0.64, 0.82]",
            "thickness",
        )
        .within(if mr_lo < 0.64 { Some(mr_lo) } else { Some(mr_hi) }, Some(0.732), 0.64, 0.82, |_| {
            format!("{mr_lo:.3} … {mr_hi:.3} ({})", lambdas(&outward))
        }),
    );
    let ma: Vec<(f64, Vec<f64>)> = groups.iter().map(|(l, g)| (*l, g.iter().map(|c| max_ratio(c)).collect())).collect();
    out.push(
        Claim::new(
            "ratio_angles",
            "peak |ε|/(hC) at threshold across angles: (max − min)/mean, worst λ",
            "the same for all angles at a given λ",
            "≤ 0.15",
            "angles",
        )
        .within(worst_spread(&ma).map(|w| w.1), None, 0.0, 0.15, |v| {
            let l = worst_spread(&ma).map_or(f64::NAN, |w| w.0);
            let all: Vec<f64> = ma.iter().flat_map(|g| g.1.iter().copied()).collect();
            let (lo, hi) = min_max(&all).unwrap_or((f64::NAN, f64::NAN));
            format!("{:.1}% at λ = {l:.2e} (all: {lo:.3} … {hi:.3})", 100.0 * v)
        }),
    );

    // Paper §4.4.1: across angles the strain at buckling varies (by about 2×) while ε/(hC) does
    // not: max/min over the angles of |mean ridge-line strain over the middle half| at threshold.
    let strains: Vec<f64> = angles.iter().filter_map(|c| Some(c.summary.threshold.as_ref()?.ridge_strain_mid.abs())).collect();
    let strain_range = min_max(&strains).filter(|_| strains.len() >= 3).map(|(lo, hi)| hi / lo);
    out.push(
        Claim::new(
            "buckling_strain_angles",
            &format!("ridge-line strain at threshold across 90°…126°{}: max/min of |ε_ss| (middle half)", at(&angles)),
            "varies by 2×",
            "[1.5, 2.5]",
            "angles",
        )
        .within(strain_range, Some(2.0), 1.5, 2.5, |v| {
            let (lo, hi) = min_max(&strains).unwrap_or((f64::NAN, f64::NAN));
            format!("{v:.2} (|ε_ss| = {lo:.3e} … {hi:.3e})")
        }),
    );

    // Where it buckles.
    let pos: Vec<f64> = outward.iter().filter_map(|c| c.summary.buckle_position).collect();
    out.push(
        Claim::new("buckle_position", "new ridge, fraction of the length from the nearer vertex", "≈ 2/5", "[0.30, 0.50]", "thickness")
            .within(mean(&pos), Some(0.4), 0.30, 0.50, |v| {
                let (lo, hi) = min_max(&pos).unwrap_or((v, v));
                format!("{v:.3} (range {lo:.3} … {hi:.3})")
            }),
    );
    // The new ridges of the first buckled state (docs/model.md §7; paper §4.2: one about a ridge
    // width long for thick sheets, several small ones at λ ≈ 2e-4).
    let with_ridges: Vec<(&BuckleCase, &crate::observe::NewRidges)> =
        outward.iter().filter_map(|c| Some((*c, c.summary.new_ridges.as_ref()?))).collect();
    let thickest = with_ridges.iter().max_by(|a, b| a.0.lambda().total_cmp(&b.0.lambda()));
    let length_in_widths =
        |c: &BuckleCase, n: &crate::observe::NewRidges| -> Option<f64> { Some(n.ridges.first()?.length / c.summary.rest.ridge_width?) };
    let claim = Claim::new(
        "new_ridge_thick",
        "thickest sheet: one new ridge, its length across the ridge in resting ridge widths",
        "one, about a ridge width long",
        "count 1, length [0.5, 2]",
        "thickness",
    );
    out.push(match thickest.and_then(|(c, n)| Some((c, n, length_in_widths(c, n)?))) {
        Some((c, n, l)) => claim.measured(
            l,
            Some(1.0),
            format!("{} new ridge(s), the strongest {l:.2} ridge widths long, at λ = {:.2e}", n.count, c.lambda()),
            Some(n.count == 1 && (0.5..=2.0).contains(&l)),
        ),
        None => claim,
    });
    // The λ nearest 2e-4, if one is within a factor 2 of it.
    let off = |c: &BuckleCase| (c.lambda() / 2e-4).ln().abs();
    let near = with_ridges.iter().filter(|(c, _)| off(c) <= 2f64.ln()).min_by(|a, b| off(a.0).total_cmp(&off(b.0)));
    let claim = Claim::new("new_ridges_thin", "λ ≈ 2e-4: number of new ridges", "several small ones", "≥ 2", "thickness");
    out.push(match near {
        Some((c, n)) => {
            let lengths: Vec<String> =
                n.ridges.iter().filter_map(|r| Some(format!("{:.2}", r.length / c.summary.rest.ridge_width?))).collect();
            claim.measured(
                n.count as f64,
                None,
                format!("{} at λ = {:.2e} (lengths {} ridge widths)", n.count, c.lambda(), lengths.join(", ")),
                Some(n.count >= 2),
            )
        }
        None => claim,
    });
    let pairs: Vec<(f64, f64, f64)> = long
        .iter()
        .filter_map(|l| {
            let s = short.iter().find(|s| s.lambda() == l.lambda())?;
            Some((l.lambda(), l.summary.buckle_position?, s.summary.buckle_position?))
        })
        .collect();
    if !pairs.is_empty() {
        // Closer by more than round-off: the two meshes share their ridge-line segments, so equal
        // positions can differ in the last digits.
        let closer = pairs.iter().filter(|(_, l, s)| *l < *s - 1e-6).count();
        let text = pairs.iter().map(|(lam, l, s)| format!("λ = {lam:.2e}: {l:.3} vs {s:.3}")).collect::<Vec<_>>().join("; ");
        out.push(
            Claim::new(
                "long_flank_position",
                "long flanks: new ridge closer to the vertices than with short flanks",
                "closer",
                "at every λ",
                "long_flanks",
            )
            .measured(
                closer as f64 / pairs.len() as f64,
                None,
                format!("closer at {closer}/{} λ ({text})", pairs.len()),
                Some(closer == pairs.len()),
            ),
        );
    } else {
        out.push(Claim::new("long_flank_position", "long flanks: new ridge closer to the vertices", "closer", "at every λ", "long_flanks"));
    }
    // Paper §4.4.2: the ε/(hC) peaks at threshold sit closer to the vertices with long flanks.
    let peak_at = |c: &BuckleCase| c.profile("threshold").ok().map(|p| p.max_ratio_position()).filter(|x| x.is_finite());
    let peaks: Vec<(f64, f64, f64)> = long
        .iter()
        .filter_map(|l| {
            let s = short.iter().find(|s| s.lambda() == l.lambda())?;
            Some((l.lambda(), peak_at(l)?, peak_at(s)?))
        })
        .collect();
    let claim = Claim::new(
        "long_flank_ratio_peak",
        "long flanks: peak ridge-line |ε|/(hC) at threshold closer to the vertices than with short flanks (fraction of the length)",
        "closer",
        "at every λ",
        "long_flanks",
    );
    out.push(if peaks.is_empty() {
        claim
    } else {
        let closer = peaks.iter().filter(|(_, l, s)| *l < *s - 1e-6).count();
        let text = peaks.iter().map(|(lam, l, s)| format!("λ = {lam:.2e}: {l:.3} vs {s:.3}")).collect::<Vec<_>>().join("; ");
        claim.measured(
            closer as f64 / peaks.len() as f64,
            None,
            format!("closer at {closer}/{} λ ({text})", peaks.len()),
            Some(closer == peaks.len()),
        )
    });

    // Shells.
    let shell_pairs: Vec<(&BuckleCase, &BuckleCase)> =
        shells.iter().filter_map(|s| Some((*s, *ridges.iter().find(|r| r.lambda() == s.lambda())?))).collect();
    if !shell_pairs.is_empty() {
        let more = shell_pairs.iter().filter(|(s, r)| s.summary.work > r.summary.work).count();
        let text = shell_pairs
            .iter()
            .map(|(s, r)| {
                format!("λ = {:.2e}: {:.2} vs {:.2}", s.lambda(), s.summary.work.unwrap_or(f64::NAN), r.summary.work.unwrap_or(f64::NAN))
            })
            .collect::<Vec<_>>()
            .join("; ");
        out.push(
            Claim::new("shell_work", "shells need more work E_c − E₀ to buckle than ridges", "more", "at every λ", "shells").measured(
                more as f64 / shell_pairs.len() as f64,
                None,
                format!("more at {more}/{} λ (shell vs ridge, κ: {text})", shell_pairs.len()),
                Some(more == shell_pairs.len()),
            ),
        );
        let dev: Vec<f64> = shell_pairs.iter().map(|(s, r)| max_ratio(s) / max_ratio(r) - 1.0).collect();
        let worst = dev.iter().copied().fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
        out.push(
            Claim::new(
                "shell_ratio",
                "shells and ridges buckle at the same peak ε/(hC): largest relative difference",
                "the same",
                "≤ 0.15",
                "shells",
            )
            .within(Some(worst.abs()), None, 0.0, 0.15, |_| format!("{:+.1}%", 100.0 * worst)),
        );
        let w: Vec<(f64, f64)> = shells.iter().map(|s| (s.lambda(), s.summary.work.unwrap_or(f64::NAN))).collect();
        out.push(Claim::new("shell_work_exponent", "shells: E_c − E₀ ∝ λ^b", "b = −1/3", "±0.10", "shells").exponent(
            fit(&w),
            -1.0 / 3.0,
            0.10,
        ));
    }

    // Modes.
    if let Some(m) = data.cases("modes", |_| true).first() {
        let slopes = mode_slopes(m);
        if let Some(s1) = slopes.first().copied().filter(|s| s.is_finite()) {
            let text = format!(
                "dK₁/dσ̃ = {s1:.3e} κ/X² (plain metric, {} nodes); all 8: {}",
                m.summary.nodes,
                slopes.iter().map(|s| format!("{s:.2e}")).collect::<Vec<_>>().join(", ")
            );
            out.push(
                Claim::new(
                    "mode_slope",
                    &format!("lowest Hessian eigenvalue against σ̃ = 1 − Δ/Δ_c, λ = {:.0e}", m.lambda()),
                    "long mode ~4e2, short localised ~1e6 κ/X² per σ̃ (on the paper's grid)",
                    "not graded: the paper's eigenvalues are per unit Euclidean norm on its coarser grid (docs/fidelity.md row 11)",
                    "modes",
                )
                .measured(s1, Some(4e2), text, None),
            );
        }
    }

    // Energies at rest and along the path.
    if let Some(thin) = relax.iter().min_by(|a, b| a.config.ridge.lambda.total_cmp(&b.config.ridge.lambda)) {
        out.push(
            Claim::new("bending_to_stretching", "bending : stretching at rest, thinnest λ", "→ 5 : 1 as λ → 0", "[4.5, 5.5]", "resting")
                .within(thin.summary.bending_to_stretching, Some(5.0), 4.5, 5.5, |v| {
                    format!("{v:.2} at λ = {:.2e}", thin.config.ridge.lambda)
                }),
        );
    }
    let mid: Vec<f64> = outward.iter().filter_map(|c| Some(midpoint_curvature(c, "threshold")? / midpoint_curvature(c, "rest")?)).collect();
    out.push(Claim::new("midridge_curvature", "mid-ridge C_⊥ at threshold ÷ at rest", "nearly ½", "[0.40, 0.60]", "thickness").within(
        mean(&mid),
        Some(0.5),
        0.40,
        0.60,
        |v| {
            let (lo, hi) = min_max(&mid).unwrap_or((v, v));
            format!("{v:.3} (range {lo:.3} … {hi:.3})")
        },
    ));
    let bend: Vec<f64> = outward.iter().filter_map(|c| bending_variation(c)).collect();
    out.push(
        Claim::new(
            "bending_along_path",
            "bending energy along the load path: largest |B/B₀ − 1| before buckling",
            "nearly constant",
            "≤ 0.10",
            "thickness",
        )
        .within(min_max(&bend).map(|m| m.1), None, 0.0, 0.10, |v| format!("{:.1}% (worst λ)", 100.0 * v)),
    );
    let force: Vec<(f64, f64)> = outward.iter().map(|c| (c.lambda(), tip_force(c))).collect();
    out.push(Claim::new("tip_force_exponent", "tip force at threshold Γ(Δ_c − Δ₀) ∝ λ^b", "b = −1", "±0.10", "thickness").exponent(
        fit(&force),
        -1.0,
        0.10,
    ));

    // ν_b.
    let with_nu_b = data.cases("nu_b", |_| true);
    let reference = outward
        .iter()
        .find(|c| with_nu_b.first().is_some_and(|n| n.lambda() == c.lambda() && n.config.ridge.resolution == c.config.ridge.resolution));
    if let (Some(n), Some(r)) = (with_nu_b.first(), reference) {
        let d_delta = delta_c(n) / delta_c(r) - 1.0;
        let d_ratio = n.summary.energy_ratio.unwrap_or(f64::NAN) / r.summary.energy_ratio.unwrap_or(f64::NAN) - 1.0;
        let worst = d_delta.abs().max(d_ratio.abs());
        out.push(
            Claim::new("nu_b", "Gaussian-curvature term ν_b = 0.3 vs 0: change of Δ_c and E_c/E₀", "no effect", "≤ 2%", "nu_b, thickness")
                .within(Some(worst), None, 0.0, 0.02, |_| {
                    format!("Δ_c {:+.2}%, E_c/E₀ {:+.2}% (λ = {:.2e})", 100.0 * d_delta, 100.0 * d_ratio, r.lambda())
                }),
        );
    } else {
        out.push(Claim::new("nu_b", "Gaussian-curvature term ν_b = 0.3 vs 0", "no effect", "≤ 2%", "nu_b, thickness"));
    }
    out
}

/// The paper's claims the report's studies do not measure, with where they are measured.
pub const NOT_MEASURED: &[(&str, &str)] = &[
    (
        "shortest buckling wavelength (X/20 at λ = 1e-3, X/10 at 2e-3)",
        "not in these studies (`ridgesim theory` gives the cylinder estimate); `ridgesim modes --track --lambda L --count 16` measures the wavelengths of the lowest modes near the threshold (docs/fidelity.md row 16)",
    ),
    (
        "eight lowest modes in the paper's normalisation (K/C², N_eff)",
        "not in this report (row `mode_slope` is the plain eigenvalue); `ridgesim modes --track --lambda 2e-3` tracks them by overlap with K/C² and N_eff (docs/fidelity.md row 11)",
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exponent_is_graded_in_its_band() {
        let pts: Vec<(f64, f64)> = [1e-3, 1e-4, 1e-5].iter().map(|&l: &f64| (l, 2.0 * l.powf(-0.30))).collect();
        let c = Claim::new("x", "q", "p", "±0.03", "s").exponent(fit(&pts), -0.32, 0.03);
        assert_eq!(c.verdict, Verdict::Pass);
        assert!((c.value.unwrap() + 0.30).abs() < 1e-12);
        let c = Claim::new("x", "q", "p", "±0.01", "s").exponent(fit(&pts), -0.32, 0.01);
        assert_eq!(c.verdict, Verdict::Fail, "an exponent 0.02 off fails a ±0.01 band");
        let two = &pts[..2];
        assert_eq!(Claim::new("x", "q", "p", "b", "s").exponent(fit(two), -0.3, 0.1).verdict, Verdict::Missing, "two points are no fit");
    }

    #[test]
    fn the_energy_outside_the_vertex_cores_uses_the_core_radius() {
        use crate::observe::{VERTEX_CORE_RADII, VertexCoreEnergy};
        let split = VERTEX_CORE_RADII.map(|radius| VertexCoreEnergy {
            radius,
            bending: radius,
            stretching: 0.5 * radius,
            energy: 1.5 * radius,
            fraction: None,
        });
        assert_eq!(outside_vertex_cores(10.0, Some(&split)), Some(10.0 - 1.5 * crate::observe::VERTEX_CORE_RADIUS));
        assert_eq!(outside_vertex_cores(10.0, None), None, "an old summary has no split");
    }

    #[test]
    fn a_value_outside_its_range_fails() {
        let c = Claim::new("x", "q", "p", "[1,2]", "s").within(Some(2.5), Some(1.5), 1.0, 2.0, |v| format!("{v}"));
        assert_eq!(c.verdict, Verdict::Fail);
        assert!((c.relative_difference.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(Claim::new("x", "q", "p", "b", "s").within(None, None, 0.0, 1.0, |v| format!("{v}")).verdict, Verdict::Missing);
        assert_eq!(spread(&[1.0, 3.0]), Some(1.0));
    }
}
