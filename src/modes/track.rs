//! Normal modes tracked along the load path (issue 11 item 4; docs/model.md §7–§9, paper §4.3.1
//! and its Fig. "Evolution of modes"): the K lowest modes at each of a list of pre-buckled
//! equilibria, each mode followed from state to state by maximum overlap, so that it keeps its
//! identity (its *track*) through eigenvalue crossings; per tracked mode and state the plain and
//! amplitude-normalised stiffness, N_eff, wavelength, parity and envelope; the slopes dK/dσ̃ near
//! the threshold, and the cylinder estimate of that slope from the measured wavelength.
//!
//! Definitions (every quantity in units of X and κ; v a mode vector in reduced coordinates, per
//! node orthonormal, so |v|² = Σ_n |d_n|² with d_n = B_n v_n the node's 3-D displacement):
//! * normal displacement w_n = d_n · n̂_n, n̂ the node normal of the state ([`mode_shape`]);
//! * amplitude C = max_n |w_n|;
//! * K/C² (`amplitude_stiffness`) = eigenvalue / C², the K_δ of W = ½ K_δ C² (paper §4.3.1). The
//!   eigenvalue is vᵀHv for the vector as the metric normalises it (|v| = 1 plain, vᵀMv = 1 mass),
//!   so K/C² = vᵀHv/C² in either metric, independent of the normalisation;
//! * N_eff = |v|² / C² (the Euclidean norm of the whole vector, in-plane motion included): the
//!   number of nodes the mode spreads over, n for a normal displacement of 1 on n nodes, 1 for a
//!   single node. The plain eigenvalue is (K/C²)/N_eff (docs/model.md §9 notes): the paper's
//!   eigenvalues are K_δ divided by the nodes of *its* grid that the mode spreads over;
//! * `plain_rayleigh` = vᵀHv/vᵀv and `mass_rayleigh` = vᵀHv/vᵀMv (M the lumped material area
//!   on each node's dofs, κ/X⁴): the eigenvalue itself in the metric that was solved; in the
//!   other it is the Rayleigh quotient of this vector (the other metric's eigenproblem is not
//!   solved: run the track with the other `--metric` for its eigenvalues);
//! * along the ridge-line (nodes from A to B, s = u + ½, w piecewise linear between nodes):
//!   `wavelength` = 2π/k, k² = ∫w'² ds / ∫w² ds (the root-mean-square wavenumber: the k² that
//!   enters the stress work σ∫(∂ₛw)²); `wavelength_sign_changes` = 2 (s_last − s_first)/(n − 1)
//!   from the n ≥ 2 zero crossings (interpolated) between nodes where |w| ≥ 20% of its largest
//!   value on the line; `envelope_length` = (∫w² ds)²/∫w⁴ ds (1 for a uniform w, 2/3 for a sine
//!   over the whole ridge, about 2.5 σ for one Gaussian packet exp(−s²/2σ²)); `envelope_rms` the
//!   RMS width of w² about its centre (for an even or odd mode with two mirror lobes it measures
//!   their separation); per half of the line (A: s < ½, B: s > ½) the distance of w²'s centroid
//!   from that half's vertex, the half's (∫w²)²/∫w⁴ (one packet's envelope) and its share of ∫w².
//!   All `None` when the mode hardly moves the ridge-line (largest |w| there below 10% of C);
//! * the critical mode ([`CriticalMode`]): the softening track's mode at the last state (the
//!   threshold), its position and envelope the halves' values weighted by their shares, against
//!   2πλ^{2/3}, the cylinder's packet scale 2π√(hR) and κXk²/h (issue 31 item 1);
//! * `parity` = Σ a_n w_n w_{m(n)} / Σ a_n w_n², m the mirror node u → −u (the symmetry that swaps
//!   the two vertices; a the lumped area): +1 even, −1 odd; `parity_across` the same for v → −v.
//!   The label is even above 0.9, odd below −0.9, mixed between;
//! * σ̃ = 1 − Δ/Δ_c, Δ_c the threshold's Δ: 1 at rest, 0 at the threshold (the paper's
//!   σ̃ ≈ (0.2 − Δ)/0.2 has this form and ignores the pre-stress); σ̃_σ = 1 − ε̄/ε̄_c with ε̄ the
//!   mean ridge-line strain over the middle half of the ridge (`LoadStep::ridge_strain`), the
//!   ridge-line stress ratio σ/σ_c in linear elasticity, pre-stress included;
//! * slopes dK/dσ̃: least-squares slope over the states of a track with σ̃ ≤ `slope_window`
//!   (positive when the mode softens towards the threshold), and the secant between its two
//!   states nearest the threshold. The softening mode falls faster than linearly towards the
//!   threshold (measured at λ = 2e-3 over σ̃ = 0.01 … 0.2: its eigenvalue about as σ̃^0.5, its
//!   K/C² as σ̃^0.8, at resolutions 3–5), so dK/dσ̃ grows as the window shrinks: the exponent
//!   d ln K/d ln σ̃ is reported beside it. The mid-ridge strain saturates just before Δ_c
//!   (σ̃_σ turns slightly negative in the last 2–5%), so the σ̃_σ slopes are only indicative.

use super::{Metric, ModeError, ModeSettings, dof_mass, lowest_modes, mode_shape};
pub use crate::analysis::{linear_fit, log_slope, slope};
use crate::config::{Ridge, RidgeConfig};
use crate::error::InputError;
use crate::experiment::finite;
use crate::load::{LoadPath, LoadRun, LoadSettings, LoadStep, set_load};
use crate::observe::ridge_profile;
use crate::solve::SolveSettings;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::time::Instant;

/// Settings of a mode track.
#[derive(Clone, Copy, Debug)]
pub struct TrackSettings {
    /// The modes computed at each state (count K, metric, method).
    pub modes: ModeSettings,
    /// A mode continues a track when its overlap with the track's last vector is at least this
    /// (0 < x ≤ 1); below, it starts a new track.
    pub min_overlap: f64,
    /// The slopes near the threshold use the states with σ̃ ≤ this (0 < x ≤ 1).
    pub slope_window: f64,
    /// Relative precision of Δ at each state (displacement control, [`LoadRun::at_delta`]).
    pub delta_tolerance: f64,
}

impl Default for TrackSettings {
    fn default() -> Self {
        TrackSettings { modes: ModeSettings::default(), min_overlap: 0.5, slope_window: 0.3, delta_tolerance: 1e-5 }
    }
}

impl TrackSettings {
    /// Check the settings, naming the offending option as the CLI spells it.
    pub fn validate(&self) -> Result<(), InputError> {
        self.modes.validate()?;
        if !(self.min_overlap > 0.0 && self.min_overlap <= 1.0) {
            return Err(InputError::new("min-overlap", format!("got {}, allowed 0 < min-overlap ≤ 1", self.min_overlap)));
        }
        if !(self.slope_window > 0.0 && self.slope_window <= 1.0) {
            return Err(InputError::new("slope-window", format!("got {}, allowed 0 < slope-window ≤ 1", self.slope_window)));
        }
        crate::error::positive("delta-tolerance", self.delta_tolerance)?;
        Ok(())
    }
}

/// `n` equally spaced fractions Δ/Δ_c from 0 (rest) to 1 (threshold), n ≥ 2.
pub fn equally_spaced(n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n).map(|i| i as f64 / (n - 1) as f64).collect()
}

/// Check a list of fractions Δ/Δ_c: at least two, each in [0, 1], strictly ascending.
pub fn validate_fractions(field: &str, fractions: &[f64]) -> Result<(), InputError> {
    if fractions.len() < 2 {
        return Err(InputError::new(field, format!("got {} state(s), need at least 2", fractions.len())));
    }
    crate::error::list(field, fractions, |f| crate::error::in_range(field, f, 0.0, 1.0))?;
    if let Some(i) = fractions.windows(2).position(|p| p[1] <= p[0]) {
        return Err(InputError::new(
            field,
            format!("item {} ({}) is not above the one before: list Δ/Δ_c ascending", i + 2, fractions[i + 1]),
        ));
    }
    Ok(())
}

/// Mode parity under a mirror symmetry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Parity {
    /// Parity value above 0.9.
    Even,
    /// Below −0.9.
    Odd,
    /// In between (or no mirror map).
    Mixed,
}

impl Parity {
    /// The label of a parity value p ∈ [−1, 1].
    pub fn of(p: Option<f64>) -> Parity {
        match p {
            Some(p) if p > 0.9 => Parity::Even,
            Some(p) if p < -0.9 => Parity::Odd,
            _ => Parity::Mixed,
        }
    }
    /// `even`, `odd`, `mixed`.
    pub fn name(&self) -> &'static str {
        match self {
            Parity::Even => "even",
            Parity::Odd => "odd",
            Parity::Mixed => "mixed",
        }
    }
}

/// |⟨a, b⟩| / (|a| |b|) in the plain metric (`mass = None`) or with the diagonal mass
/// ⟨a, b⟩ = Σ m a b; 0 when either vector vanishes.
pub fn overlap(a: &[f64], b: &[f64], mass: Option<&[f64]>) -> f64 {
    let inner = |x: &[f64], y: &[f64]| match mass {
        Some(m) => x.iter().zip(y).zip(m).map(|((p, q), w)| p * q * w).sum::<f64>(),
        None => x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>(),
    };
    let d = (inner(a, a) * inner(b, b)).sqrt();
    if d > 0.0 { inner(a, b).abs() / d } else { 0.0 }
}

/// Assign current modes to previous ones by maximum overlap. `overlaps[i][j]` is the overlap of
/// previous mode i with current mode j; pairs are taken greedily from the largest overlap down,
/// each mode at most once, and only while the overlap is ≥ `min_overlap`. Returns, for each
/// current mode j, the previous mode it continues (None: a new one).
pub fn match_by_overlap(overlaps: &[Vec<f64>], min_overlap: f64) -> Vec<Option<usize>> {
    let n_cur = overlaps.first().map_or(0, Vec::len);
    let mut pairs: Vec<(f64, usize, usize)> =
        overlaps.iter().enumerate().flat_map(|(i, row)| row.iter().enumerate().map(move |(j, &o)| (o, i, j))).collect();
    // Descending overlap; ties by index, so the assignment is deterministic.
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut taken_prev = vec![false; overlaps.len()];
    let mut out = vec![None; n_cur];
    for (o, i, j) in pairs {
        if o < min_overlap {
            break;
        }
        if !taken_prev[i] && out[j].is_none() {
            taken_prev[i] = true;
            out[j] = Some(i);
        }
    }
    out
}

/// Follows modes from state to state by maximum overlap ([`match_by_overlap`]), handing out
/// track identities 1, 2, … . A mode that continues no track starts a new one; a track whose
/// mode is not matched ends.
#[derive(Clone, Debug)]
pub struct ModeTracker {
    mass: Option<Vec<f64>>,
    min_overlap: f64,
    tracks: Vec<usize>,
    vectors: Vec<Vec<f64>>,
    next: usize,
}

impl ModeTracker {
    /// A tracker measuring overlaps in the plain metric (`mass = None`) or with the diagonal
    /// mass `mass`.
    pub fn new(mass: Option<Vec<f64>>, min_overlap: f64) -> ModeTracker {
        ModeTracker { mass, min_overlap, tracks: Vec::new(), vectors: Vec::new(), next: 1 }
    }

    /// The modes of the next state (any order): for each, its track and its overlap with that
    /// track's vector at the previous state (None for a new track). Each vector continuing a
    /// track is flipped, if need be, so that its inner product with the track's last vector is
    /// positive (a mode keeps its sign along the path).
    pub fn advance(&mut self, vectors: &mut [Vec<f64>]) -> Vec<(usize, Option<f64>)> {
        let mass = self.mass.as_deref();
        let overlaps: Vec<Vec<f64>> = self.vectors.iter().map(|p| vectors.iter().map(|c| overlap(p, c, mass)).collect()).collect();
        let assignment = if self.vectors.is_empty() { vec![None; vectors.len()] } else { match_by_overlap(&overlaps, self.min_overlap) };
        let mut out = Vec::with_capacity(vectors.len());
        for (j, a) in assignment.iter().enumerate() {
            match *a {
                Some(i) => {
                    let inner: f64 = match mass {
                        Some(m) => self.vectors[i].iter().zip(&vectors[j]).zip(m).map(|((p, q), w)| p * q * w).sum(),
                        None => self.vectors[i].iter().zip(&vectors[j]).map(|(p, q)| p * q).sum(),
                    };
                    if inner < 0.0 {
                        vectors[j].iter_mut().for_each(|x| *x = -*x);
                    }
                    out.push((self.tracks[i], Some(overlaps[i][j])));
                }
                None => {
                    out.push((self.next, None));
                    self.next += 1;
                }
            }
        }
        self.tracks = out.iter().map(|o| o.0).collect();
        self.vectors = vectors.to_vec();
        out
    }

    /// Tracks started so far.
    pub fn tracks(&self) -> usize {
        self.next - 1
    }
}

/// N_eff = |v|² / max_n w_n² (see the module docs): `v` the whole vector, `w` its normal
/// displacement per node. Infinite when w vanishes.
pub fn effective_nodes(v: &[f64], w: &[f64]) -> f64 {
    let c2 = w.iter().fold(0.0f64, |m, x| m.max(x * x));
    v.iter().map(|x| x * x).sum::<f64>() / c2
}

/// The shape of a mode along the ridge-line (module docs), from positions `s` (ascending) and
/// the normal displacement `w` there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RidgeLineShape {
    /// 2π/k_rms, X.
    pub wavelength: Option<f64>,
    /// From the zero crossings, X.
    pub wavelength_sign_changes: Option<f64>,
    /// (∫w²)²/∫w⁴, X.
    pub envelope_length: Option<f64>,
    /// RMS width of w² about its centre, X.
    pub envelope_rms: Option<f64>,
    /// Per half of the ridge-line (s < ½ from vertex A, s > ½ from vertex B): the distance of the
    /// centroid of w² from that half's vertex, X (None for a half where w² vanishes).
    pub half_positions: [Option<f64>; 2],
    /// Per half: (∫w²)²/∫w⁴ over the half, X — one packet's envelope where an even or odd mode
    /// has one in each half.
    pub half_envelopes: [Option<f64>; 2],
    /// Per half: its share of ∫w² ds.
    pub half_shares: [f64; 2],
}

/// [`RidgeLineShape`] of w on the ridge-line; all `None` when max |w| there is below 10% of
/// `amplitude` (the mode's largest |w| anywhere) or zero.
pub fn ridge_line_shape(s: &[f64], w: &[f64], amplitude: f64) -> RidgeLineShape {
    let wmax = w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !(wmax > 0.0 && wmax >= 0.1 * amplitude) || s.len() < 2 {
        return RidgeLineShape::default();
    }
    let (mut i2, mut d2, mut i4, mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    // Per half (a segment belongs to the half holding its middle): ∫w², ∫w⁴, ∫w²·(distance from
    // the half's vertex).
    let (mut h2, mut h4, mut h1) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    for k in 0..s.len() - 1 {
        let (ds, a, b) = (s[k + 1] - s[k], w[k], w[k + 1]);
        if ds <= 0.0 {
            continue;
        }
        // Exact for w linear on the segment.
        let (seg2, seg4) =
            (ds * (a * a + a * b + b * b) / 3.0, ds * (a.powi(4) + a.powi(3) * b + a * a * b * b + a * b.powi(3) + b.powi(4)) / 5.0);
        i2 += seg2;
        d2 += (b - a) * (b - a) / ds;
        i4 += seg4;
        let half = usize::from(s[k] + s[k + 1] > 1.0);
        let distance = |x: f64| if half == 0 { x } else { 1.0 - x };
        h2[half] += seg2;
        h4[half] += seg4;
        // ∫w² x ds exact for w and x linear on the segment (x from a to b: weights of w²'s moments).
        let (xa, xb) = (distance(s[k]), distance(s[k + 1]));
        h1[half] += ds * (a * a * (3.0 * xa + xb) + 2.0 * a * b * (xa + xb) + b * b * (xa + 3.0 * xb)) / 12.0;
        // Moments of w² by the trapezoidal rule.
        let (wa, wb) = (a * a, b * b);
        m0 += 0.5 * ds * (wa + wb);
        m1 += 0.5 * ds * (wa * s[k] + wb * s[k + 1]);
        m2 += 0.5 * ds * (wa * s[k] * s[k] + wb * s[k + 1] * s[k + 1]);
    }
    let wavelength = (d2 > 0.0 && i2 > 0.0).then(|| 2.0 * std::f64::consts::PI / (d2 / i2).sqrt());
    let envelope_length = (i4 > 0.0).then(|| i2 * i2 / i4);
    let envelope_rms = (m0 > 0.0).then(|| {
        let c = m1 / m0;
        (m2 / m0 - c * c).max(0.0).sqrt()
    });
    // Zero crossings between consecutive significant nodes.
    let significant: Vec<(f64, f64)> = s.iter().zip(w).filter(|(_, x)| x.abs() >= 0.2 * wmax).map(|(a, b)| (*a, *b)).collect();
    let crossings: Vec<f64> = significant
        .windows(2)
        .filter(|p| p[0].1.signum() != p[1].1.signum())
        .map(|p| p[0].0 + (p[1].0 - p[0].0) * p[0].1.abs() / (p[0].1.abs() + p[1].1.abs()))
        .collect();
    let wavelength_sign_changes =
        (crossings.len() >= 2).then(|| 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64);
    let half_positions = [0, 1].map(|h| (h2[h] > 0.0).then(|| h1[h] / h2[h]));
    let half_envelopes = [0, 1].map(|h| (h4[h] > 0.0).then(|| h2[h] * h2[h] / h4[h]));
    let total = h2[0] + h2[1];
    let half_shares = [0, 1].map(|h| if total > 0.0 { h2[h] / total } else { 0.0 });
    RidgeLineShape { wavelength, wavelength_sign_changes, envelope_length, envelope_rms, half_positions, half_envelopes, half_shares }
}

/// The mirror map of the mesh's nodes under u → −u (`axis` 0) or v → −v (`axis` 1) in material
/// coordinates; None if some node has no mirror partner (to 1e-9).
pub fn mirror_map(material: &[[f64; 2]], axis: usize) -> Option<Vec<usize>> {
    let key = |p: [f64; 2]| ((p[0] * 1e9).round() as i64, (p[1] * 1e9).round() as i64);
    let index: HashMap<(i64, i64), usize> = material.iter().enumerate().map(|(i, p)| (key(*p), i)).collect();
    material
        .iter()
        .map(|p| {
            let mut m = *p;
            m[axis] = -m[axis];
            index.get(&key(m)).copied()
        })
        .collect()
}

/// Σ a w w∘m / Σ a w²: +1 for a field even under the node map `mirror`, −1 for an odd one.
pub fn mirror_parity(w: &[f64], area: &[f64], mirror: &[usize]) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..w.len() {
        num += area[i] * w[i] * w[mirror[i]];
        den += area[i] * w[i] * w[i];
    }
    (den > 0.0).then(|| num / den)
}

/// One mode at one state (a row of modes_track.csv; module docs for the definitions).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackedMode {
    /// Track identity (1-based), kept through crossings.
    pub track: usize,
    /// Position in ascending eigenvalue order at this state (1-based).
    pub rank: usize,
    /// Overlap with the same track's vector at the previous state (None: the track starts here).
    pub overlap: Option<f64>,
    /// Eigenvalue in the metric solved (κ/X² plain, κ/X⁴ mass).
    pub eigenvalue: f64,
    /// ‖Ay − λy‖ of the pair in the standard form.
    pub residual: f64,
    /// vᵀHv / vᵀv, κ/X² (the plain eigenvalue in the plain metric).
    pub plain_rayleigh: f64,
    /// vᵀHv / vᵀMv, κ/X⁴ (the mass eigenvalue in the mass metric).
    pub mass_rayleigh: f64,
    /// C = max |w|, for the vector as normalised by the metric.
    pub amplitude: f64,
    /// K/C² = eigenvalue / C², κ/X².
    pub amplitude_stiffness: f64,
    /// N_eff = |v|²/C².
    pub n_eff: f64,
    /// [`RidgeLineShape::wavelength`], X.
    pub wavelength: Option<f64>,
    /// [`RidgeLineShape::wavelength_sign_changes`], X.
    pub wavelength_sign_changes: Option<f64>,
    /// [`super::ModeShape::ridge_sign_changes`].
    pub ridge_sign_changes: Option<usize>,
    /// Even / odd / mixed under u → −u (the vertex swap).
    pub parity: Parity,
    /// The parity value under u → −u, in [−1, 1] (None: no mirror map).
    pub parity_value: Option<f64>,
    /// The parity value under v → −v (across the ridge-line).
    pub parity_across: Option<f64>,
    /// [`RidgeLineShape::envelope_length`], X.
    pub envelope_length: Option<f64>,
    /// [`RidgeLineShape::envelope_rms`], X.
    pub envelope_rms: Option<f64>,
    /// [`RidgeLineShape::half_positions`]: the w² centroid's distance from vertex A in the half
    /// s < ½, from vertex B in the other, X.
    #[serde(default)]
    pub half_positions: [Option<f64>; 2],
    /// [`RidgeLineShape::half_envelopes`], X.
    #[serde(default)]
    pub half_envelopes: [Option<f64>; 2],
    /// [`RidgeLineShape::half_shares`].
    #[serde(default)]
    pub half_shares: [f64; 2],
    /// [`super::ModeShape::ridge_fraction`].
    pub ridge_fraction: f64,
    /// [`super::ModeShape::participation_ratio`].
    pub participation_ratio: f64,
    /// [`super::ModeShape::from_vertex`].
    pub from_vertex: f64,
}

/// One state of the track: the equilibrium and its tracked modes (ascending).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    /// 1-based, by ascending Δ.
    pub index: usize,
    /// Tip load C_P.
    pub load: f64,
    /// Δ = (d₀ − d)/2, X.
    pub delta: f64,
    /// Δ/Δ_c.
    pub delta_fraction: f64,
    /// σ̃ = 1 − Δ/Δ_c.
    pub sigma_tilde: f64,
    /// Mean ridge-line strain over the middle half of the ridge, ε̄.
    pub ridge_strain_mid: f64,
    /// σ̃_σ = 1 − ε̄/ε̄_c.
    pub sigma_tilde_stress: f64,
    /// Peak ridge-line |ε_ss|/(h C_⊥) (docs/model.md §7 `max_ratio`).
    pub max_ratio: f64,
    /// Elastic energy E = E_B + E_S, κ.
    pub energy: f64,
    /// Certified minimum (LDLᵀ inertia).
    pub stable: bool,
    /// Negative Hessian eigenvalues (inertia; None where it broke down).
    pub negative_eigenvalues: Option<usize>,
    /// The K lowest modes, ascending.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub modes: Vec<TrackedMode>,
}

/// A track's slopes near the threshold and its shape there, with the cylinder estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackSlope {
    /// The track.
    pub track: usize,
    /// States where the track appears.
    pub states: usize,
    /// Of which with σ̃ ≤ the window (the points of the fits).
    pub points: usize,
    /// The σ̃ of its state nearest the threshold.
    pub last_sigma_tilde: f64,
    /// Its eigenvalue there.
    pub last_eigenvalue: f64,
    /// Its K/C² there, κ/X².
    pub last_amplitude_stiffness: f64,
    /// dK/dσ̃ of the eigenvalue (least squares over the window).
    pub eigenvalue_slope: Option<f64>,
    /// d(K/C²)/dσ̃, κ/X².
    pub amplitude_stiffness_slope: Option<f64>,
    /// The secant of the eigenvalue between the track's two states nearest the threshold within
    /// the window.
    pub eigenvalue_secant: Option<f64>,
    /// The secant of K/C² between the same two states.
    pub amplitude_stiffness_secant: Option<f64>,
    /// d ln K / d ln σ̃ of the eigenvalue (least squares over the window's states with σ̃ > 0
    /// and K > 0): 1 for K ∝ σ̃, ½ for the square root of a fold.
    pub eigenvalue_exponent: Option<f64>,
    /// d ln(K/C²) / d ln σ̃, same states.
    pub amplitude_stiffness_exponent: Option<f64>,
    /// dK/dσ̃_σ of the eigenvalue (σ̃_σ = 1 − ε̄/ε̄_c), same points.
    pub eigenvalue_slope_stress: Option<f64>,
    /// d(K/C²)/dσ̃_σ.
    pub amplitude_stiffness_slope_stress: Option<f64>,
    /// The mode at its state nearest the threshold: wavelength (X), parity, ridge fraction, N_eff.
    pub wavelength: Option<f64>,
    /// Parity there.
    pub parity: Parity,
    /// Ridge fraction there.
    pub ridge_fraction: f64,
    /// N_eff there.
    pub n_eff: f64,
    /// The paper's estimate of the slope from the measured wavelength, κ X k²/h with
    /// k = 2π/`wavelength` ([`crate::theory::mode_stiffness_slope`]), κ/X².
    pub cylinder_estimate: Option<f64>,
    /// `amplitude_stiffness_slope` / `cylinder_estimate`.
    pub measured_over_estimate: Option<f64>,
}

/// Wall times of a track, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackTimings {
    /// The load path to the threshold.
    pub path: f64,
    /// The equilibria at the states (displacement control).
    pub states: f64,
    /// The modes and their descriptors.
    pub modes: f64,
}

/// The threshold the σ̃ are measured from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackThreshold {
    /// Δ_c, X.
    pub delta: f64,
    /// C_P there.
    pub load: f64,
    /// ε̄_c, the mid-ridge strain there.
    pub ridge_strain_mid: f64,
    /// E_c, κ.
    pub energy: f64,
    /// Its lowest Hessian eigenvalue (plain metric), κ/X².
    pub lowest_eigenvalue: Option<f64>,
}

/// The mode that reaches zero at the threshold (issue 31 item 1): the lowest mode at the track's
/// last state — the threshold itself when the fractions end at 1 — with its shape along the
/// ridge-line, its stiffness slopes, and the cylinder scales it is compared with (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CriticalMode {
    /// Its track.
    pub track: usize,
    /// Δ/Δ_c of the state it is read at (1: the threshold).
    pub delta_fraction: f64,
    /// Its eigenvalue there (the metric solved).
    pub eigenvalue: f64,
    /// 2π/k_rms along the ridge-line, X.
    pub wavelength: Option<f64>,
    /// The classical critical wavelength 2πλ^{2/3}, X.
    pub critical_wavelength: f64,
    /// `wavelength` / `critical_wavelength`.
    pub wavelength_over_critical: Option<f64>,
    /// One packet's envelope (∫w²)²/∫w⁴: the halves' values weighted by their shares of ∫w², X.
    pub envelope: Option<f64>,
    /// The cylinder's packet scale 2π√(hR), R = 1/C_⊥ with C_⊥λ^{1/3} = 0.5 (docs/model.md §8), X.
    pub packet_scale: f64,
    /// Even / odd / mixed under the vertex swap u → −u.
    pub parity: Parity,
    /// The parity value, in [−1, 1].
    pub parity_value: Option<f64>,
    /// Distance of the packets from their vertex: the halves' w² centroids weighted by their
    /// shares, X (ridge length 1).
    pub position: Option<f64>,
    /// Per half (A: s < ½, B: s > ½), the centroid's distance from that half's vertex, X.
    pub half_positions: [Option<f64>; 2],
    /// Per half, its share of ∫w² ds.
    pub half_shares: [f64; 2],
    /// Share of the mode's |w|² on the ridge band.
    pub ridge_fraction: f64,
    /// N_eff = |v|²/C².
    pub n_eff: f64,
    /// d(K/C²)/dσ̃ of its track, least squares over the slope window, κ/X².
    pub amplitude_stiffness_slope: Option<f64>,
    /// The secant of K/C² between the track's two states nearest the threshold, κ/X².
    pub amplitude_stiffness_secant: Option<f64>,
    /// κXk²/h from its wavelength, κ/X².
    pub cylinder_estimate: Option<f64>,
    /// `amplitude_stiffness_secant` / `cylinder_estimate`.
    pub secant_over_estimate: Option<f64>,
}

/// [`CriticalMode`] of `track` at the last state of `states`; None when that state has no mode
/// of the track.
fn critical_mode(states: &[TrackState], slope: &TrackSlope, lambda: f64, nu: f64) -> Option<CriticalMode> {
    let state = states.last()?;
    let m = state.modes.iter().find(|m| m.track == slope.track)?;
    let theory = crate::theory::RidgeTheory::new(lambda, nu, 0.5);
    let weighted = |values: [Option<f64>; 2]| {
        let (mut sum, mut weight) = (0.0, 0.0);
        for (v, share) in values.iter().zip(m.half_shares) {
            if let Some(v) = v {
                sum += share * v;
                weight += share;
            }
        }
        (weight > 0.0).then(|| sum / weight)
    };
    Some(CriticalMode {
        track: m.track,
        delta_fraction: state.delta_fraction,
        eigenvalue: m.eigenvalue,
        wavelength: m.wavelength,
        critical_wavelength: theory.shortest_wavelength,
        wavelength_over_critical: m.wavelength.map(|z| z / theory.shortest_wavelength),
        envelope: weighted(m.half_envelopes),
        packet_scale: 2.0 * std::f64::consts::PI * (theory.cylinder.thickness * theory.cylinder.radius).sqrt(),
        parity: m.parity,
        parity_value: m.parity_value,
        position: weighted(m.half_positions),
        half_positions: m.half_positions,
        half_shares: m.half_shares,
        ridge_fraction: m.ridge_fraction,
        n_eff: m.n_eff,
        amplitude_stiffness_slope: slope.amplitude_stiffness_slope,
        amplitude_stiffness_secant: slope.amplitude_stiffness_secant,
        cylinder_estimate: slope.cylinder_estimate,
        secant_over_estimate: slope.amplitude_stiffness_secant.zip(slope.cylinder_estimate).map(|(a, b)| a / b).and_then(finite),
    })
}

/// Modes tracked along a load path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeTrack {
    /// The eigenproblem solved at each state.
    pub metric: Metric,
    /// The threshold.
    pub threshold: TrackThreshold,
    /// The states, by ascending Δ, each with its modes.
    pub states: Vec<TrackState>,
    /// Tracks started.
    pub tracks: usize,
    /// Per track, by track number.
    pub slopes: Vec<TrackSlope>,
    /// The track of the lowest mode at the last state: the softening (buckling) mode when the
    /// last state is the threshold.
    pub softening_track: Option<usize>,
    /// The softening track's mode at the last state ([`CriticalMode`]).
    pub critical_mode: Option<CriticalMode>,
    /// The σ̃ window of the slopes.
    pub slope_window: f64,
    /// Wall times.
    pub seconds: TrackTimings,
}

/// Track the `settings.modes.count` lowest modes over `states` (pre-buckled equilibria of
/// `ridge`, ascending Δ), σ̃ measured from `threshold`. The tip load of `ridge` is set to each
/// state's load in turn (the Hessian includes the tip potential) and left at the last one.
pub fn track_modes(ridge: &mut Ridge, states: &[LoadStep], threshold: &LoadStep, settings: &TrackSettings) -> Result<ModeTrack, ModeError> {
    settings.validate()?;
    let t0 = Instant::now();
    let model_mass = dof_mass(&ridge.model);
    let mass = (settings.modes.metric == Metric::Mass).then(|| model_mass.clone());
    let mut tracker = ModeTracker::new(mass, settings.min_overlap);
    let material = ridge.model.sheet().mesh.material.clone();
    let (mirror_u, mirror_v) = (mirror_map(&material, 0), mirror_map(&material, 1));
    let line = ridge.mesh.ridge_line.clone();
    let s: Vec<f64> = line.iter().map(|&i| material[i][0] + 0.5).collect();
    let (delta_c, strain_c) = (threshold.delta, threshold.ridge_strain);
    let mut out = Vec::with_capacity(states.len());
    for (k, state) in states.iter().enumerate() {
        set_load(ridge, state.load);
        let model = &ridge.model;
        let mut modes = lowest_modes(model, &state.q, &settings.modes)?;
        if modes.converged < settings.modes.count {
            return Err(ModeError::NotConverged { converged: modes.converged, wanted: settings.modes.count });
        }
        let ids = tracker.advance(&mut modes.vectors);
        let h = model.hessian(&state.q, crate::energy::HessianKind::Exact);
        let area = &model.sheet().lumped_area;
        let mut hv = vec![0.0; model.n_dofs()];
        let mut rows = Vec::with_capacity(ids.len());
        for (j, v) in modes.vectors.iter().enumerate() {
            crate::solve::sparse::mul_vec(h.as_ref(), v, &mut hv);
            let vhv: f64 = v.iter().zip(&hv).map(|(a, b)| a * b).sum();
            let vv: f64 = v.iter().map(|a| a * a).sum();
            let vmv: f64 = v.iter().zip(&model_mass).map(|(a, m)| a * a * m).sum();
            let shape = mode_shape(model, &state.q, v);
            let c = shape.amplitude;
            let wl: Vec<f64> = line.iter().map(|&i| shape.normal[i]).collect();
            let ridge = ridge_line_shape(&s, &wl, c);
            let parity_value = mirror_u.as_ref().and_then(|m| mirror_parity(&shape.normal, area, m));
            rows.push(TrackedMode {
                track: ids[j].0,
                rank: j + 1,
                overlap: ids[j].1,
                eigenvalue: modes.eigenvalues[j],
                residual: modes.residuals[j],
                plain_rayleigh: vhv / vv,
                mass_rayleigh: vhv / vmv,
                amplitude: c,
                amplitude_stiffness: modes.eigenvalues[j] / (c * c),
                n_eff: vv / (c * c),
                wavelength: ridge.wavelength,
                wavelength_sign_changes: ridge.wavelength_sign_changes,
                ridge_sign_changes: shape.ridge_sign_changes,
                parity: Parity::of(parity_value),
                parity_value,
                parity_across: mirror_v.as_ref().and_then(|m| mirror_parity(&shape.normal, area, m)),
                envelope_length: ridge.envelope_length,
                envelope_rms: ridge.envelope_rms,
                half_positions: ridge.half_positions,
                half_envelopes: ridge.half_envelopes,
                half_shares: ridge.half_shares,
                ridge_fraction: shape.ridge_fraction,
                participation_ratio: shape.participation_ratio,
                from_vertex: shape.from_vertex,
            });
        }
        let profile = ridge_profile(ridge, &state.q);
        out.push(TrackState {
            index: k + 1,
            load: state.load,
            delta: state.delta,
            delta_fraction: state.delta / delta_c,
            sigma_tilde: 1.0 - state.delta / delta_c,
            ridge_strain_mid: state.ridge_strain,
            sigma_tilde_stress: 1.0 - state.ridge_strain / strain_c,
            max_ratio: profile.max_ratio(),
            energy: state.energies.elastic(),
            stable: state.stable,
            negative_eigenvalues: modes.negative_eigenvalues,
            modes: rows,
        });
    }
    let lambda = ridge.config.lambda;
    let nu = ridge.config.nu;
    let slopes: Vec<TrackSlope> = (1..=tracker.tracks()).map(|t| track_slope(&out, t, settings.slope_window, lambda, nu)).collect();
    let softening_track = out.last().and_then(|s| s.modes.first()).map(|m| m.track);
    let critical_mode = softening_track.and_then(|t| slopes.iter().find(|s| s.track == t)).and_then(|s| critical_mode(&out, s, lambda, nu));
    Ok(ModeTrack {
        metric: settings.modes.metric,
        threshold: TrackThreshold {
            delta: delta_c,
            load: threshold.load,
            ridge_strain_mid: strain_c,
            energy: threshold.energies.elastic(),
            lowest_eigenvalue: threshold.lowest_eigenvalue,
        },
        states: out,
        tracks: tracker.tracks(),
        slopes,
        softening_track,
        critical_mode,
        slope_window: settings.slope_window,
        seconds: TrackTimings { modes: t0.elapsed().as_secs_f64(), ..Default::default() },
    })
}

/// The slopes of track `track` over the states with σ̃ ≤ `window`.
fn track_slope(states: &[TrackState], track: usize, window: f64, lambda: f64, nu: f64) -> TrackSlope {
    let points: Vec<(&TrackState, &TrackedMode)> =
        states.iter().filter_map(|s| s.modes.iter().find(|m| m.track == track).map(|m| (s, m))).collect();
    let near: Vec<&(&TrackState, &TrackedMode)> = points.iter().filter(|(s, _)| s.sigma_tilde <= window + 1e-12).collect();
    let col = |f: &dyn Fn(&(&TrackState, &TrackedMode)) -> f64| near.iter().map(|p| f(p)).collect::<Vec<f64>>();
    let (x, xs) = (col(&|p| p.0.sigma_tilde), col(&|p| p.0.sigma_tilde_stress));
    let (k, kc) = (col(&|p| p.1.eigenvalue), col(&|p| p.1.amplitude_stiffness));
    let (last_state, last) = *points.last().expect("a track has at least one state");
    let secant = |f: &dyn Fn(&TrackedMode) -> f64| {
        let n = near.len();
        (n >= 2).then(|| {
            let (a, b) = (near[n - 2], near[n - 1]);
            (f(a.1) - f(b.1)) / (a.0.sigma_tilde - b.0.sigma_tilde)
        })
    };
    let amplitude_stiffness_slope = slope(&x, &kc);
    let cylinder_estimate = last.wavelength.map(|z| crate::theory::mode_stiffness_slope(lambda, nu, z));
    TrackSlope {
        track,
        states: points.len(),
        points: near.len(),
        last_sigma_tilde: last_state.sigma_tilde,
        last_eigenvalue: last.eigenvalue,
        last_amplitude_stiffness: last.amplitude_stiffness,
        eigenvalue_slope: slope(&x, &k),
        amplitude_stiffness_slope,
        eigenvalue_secant: secant(&|m| m.eigenvalue).and_then(finite),
        amplitude_stiffness_secant: secant(&|m| m.amplitude_stiffness).and_then(finite),
        eigenvalue_exponent: log_slope(&x, &k),
        amplitude_stiffness_exponent: log_slope(&x, &kc),
        eigenvalue_slope_stress: slope(&xs, &k),
        amplitude_stiffness_slope_stress: slope(&xs, &kc),
        wavelength: last.wavelength,
        parity: last.parity,
        ridge_fraction: last.ridge_fraction,
        n_eff: last.n_eff,
        cylinder_estimate,
        measured_over_estimate: amplitude_stiffness_slope.zip(cylinder_estimate).map(|(a, b)| a / b).and_then(finite),
    }
}

/// The pre-buckled equilibria at the fractions Δ/Δ_c of `path`'s threshold (0: the rest state,
/// 1: the threshold itself, else displacement control to `tolerance`·Δ), ascending.
pub fn states_on_path(run: &mut LoadRun<'_>, path: &LoadPath, fractions: &[f64], tolerance: f64) -> Result<Vec<LoadStep>, crate::Error> {
    let t =
        path.threshold.ok_or_else(|| crate::Error::Failed("the load path did not buckle: no threshold to track the modes to".into()))?;
    let threshold = &path.steps[t];
    fractions
        .iter()
        .map(|&f| {
            if f <= 0.0 {
                Ok(path.rest.clone())
            } else if f >= 1.0 {
                Ok(threshold.clone())
            } else {
                Ok(run.at_delta(path, f * threshold.delta, tolerance)?)
            }
        })
        .collect()
}

/// The whole track along the load path of `ridge` from `start`: the path to the refined
/// threshold ([`LoadRun::run`]), the equilibria at `fractions` of Δ_c ([`states_on_path`]) and
/// the tracked modes there ([`track_modes`]). A path that does not buckle within
/// `load.max_steps` is an error (nothing to measure σ̃ from). `on_step` is called after each
/// equilibrium of the path and of the states.
pub fn track_load_path(
    ridge: &mut Ridge,
    start: &[f64],
    solve: SolveSettings,
    load: LoadSettings,
    fractions: &[f64],
    settings: &TrackSettings,
    on_step: &mut dyn FnMut(&LoadStep),
) -> Result<(LoadPath, ModeTrack), crate::Error> {
    settings.validate()?;
    validate_fractions("fractions", fractions)?;
    let t0 = Instant::now();
    let (path, states, seconds) = {
        let mut run = LoadRun::new(ridge, solve, load, on_step);
        let path = run.run(start)?;
        let path_seconds = t0.elapsed().as_secs_f64();
        let states = states_on_path(&mut run, &path, fractions, settings.delta_tolerance)?;
        (path, states, (path_seconds, t0.elapsed().as_secs_f64() - path_seconds))
    };
    let threshold = &path.steps[path.threshold.expect("states_on_path checked the threshold")];
    let mut track = track_modes(ridge, &states, threshold, settings)?;
    track.seconds.path = seconds.0;
    track.seconds.states = seconds.1;
    Ok((path, track))
}

/// summary.json of `ridgesim modes --track`: provenance, the threshold, the states (without
/// their modes, which are modes_track.csv), the slopes per track and the cylinder theory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeTrackSummary {
    /// The crate version that computed it.
    pub ridgesim_version: String,
    /// The ridge configuration.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Mesh triangles.
    pub triangles: usize,
    /// Reduced degrees of freedom.
    pub dofs: usize,
    /// Load-path settings.
    pub load_settings: LoadSettings,
    /// The modes computed and tracked.
    pub modes: TrackModeSettings,
    /// The definitions of σ̃ and σ̃_σ, K/C² and N_eff used.
    pub definitions: Definitions,
    /// The fractions Δ/Δ_c asked for.
    pub fractions: Vec<f64>,
    /// Load steps of the path (rest not counted).
    pub path_steps: usize,
    /// The threshold.
    pub threshold: TrackThreshold,
    /// The states, without their modes.
    pub states: Vec<TrackState>,
    /// Tracks started.
    pub tracks: usize,
    /// The track of the lowest mode at the threshold.
    pub softening_track: Option<usize>,
    /// That track's mode at the last state: the mode that reaches zero ([`CriticalMode`]).
    pub critical_mode: Option<CriticalMode>,
    /// Per track.
    pub slopes: Vec<TrackSlope>,
    /// The cylinder theory at this λ (docs/model.md §8) with the resting midpoint C_⊥λ^{1/3} = 0.5.
    pub theory: crate::theory::RidgeTheory,
    /// Wall times, seconds.
    pub seconds: TrackSeconds,
    /// The per-state, per-mode table beside summary.json.
    pub table: String,
}

/// How many of the lowest modes, and of which kind, a track summary reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackModeSettings {
    /// Modes per state.
    pub count: usize,
    /// Eigenproblem.
    pub metric: Metric,
    /// Units of its eigenvalues.
    pub units: String,
    /// Method.
    pub method: super::EigenMethod,
    /// [`TrackSettings::min_overlap`].
    pub min_overlap: f64,
    /// [`TrackSettings::slope_window`].
    pub slope_window: f64,
}

/// The definitions, as text (so the file says which σ̃ it used).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Definitions {
    /// σ̃.
    pub sigma_tilde: String,
    /// σ̃_σ.
    pub sigma_tilde_stress: String,
    /// K/C².
    pub amplitude_stiffness: String,
    /// N_eff.
    pub n_eff: String,
    /// The cylinder estimate.
    pub cylinder_estimate: String,
}

impl Default for Definitions {
    fn default() -> Self {
        Definitions {
            sigma_tilde: "1 - Delta/Delta_c, Delta = (d0 - d)/2 per vertex, Delta_c at the threshold (pre-stress ignored, as the paper's (0.2 - Delta)/0.2)".into(),
            sigma_tilde_stress: "1 - eps/eps_c, eps the mean ridge-line strain over |s - 1/2| < 1/4 (pre-stress included)".into(),
            amplitude_stiffness: "eigenvalue / C^2, C = max over nodes of |w|, w = node displacement . node normal, vector normalised by the metric (|v| = 1 plain, v'Mv = 1 mass): v'Hv/C^2".into(),
            n_eff: "|v|^2 / C^2, |v| the Euclidean norm of the reduced vector (= sum of the nodes' 3-D displacements squared)".into(),
            cylinder_estimate: "kappa X k^2 / h, k = 2 pi / wavelength (rms wavenumber along the ridge-line), h = sqrt(12(1 - nu^2)) lambda: the paper's K_delta = (kappa/R^2)(X/h) sigma~ r^2 with r = k R".into(),
        }
    }
}

/// Wall times of `modes --track`, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackSeconds {
    /// The load path to the threshold.
    pub path: f64,
    /// The equilibria at the states.
    pub states: f64,
    /// The modes and their descriptors.
    pub modes: f64,
    /// The whole run.
    pub total: f64,
}

impl ModeTrackSummary {
    /// The summary of `track` on `ridge` (states without their modes).
    pub fn new(
        ridge: &Ridge,
        path: &LoadPath,
        track: &ModeTrack,
        settings: &TrackSettings,
        load_settings: LoadSettings,
        fractions: &[f64],
        total_seconds: f64,
    ) -> ModeTrackSummary {
        let m = &settings.modes;
        ModeTrackSummary {
            ridgesim_version: crate::VERSION.to_string(),
            config: ridge.config,
            nodes: ridge.model.sheet().n_nodes(),
            triangles: ridge.model.sheet().mesh.triangles.len(),
            dofs: ridge.model.n_dofs(),
            load_settings,
            modes: TrackModeSettings {
                count: m.count,
                metric: m.metric,
                units: m.metric.units().to_string(),
                method: m.method,
                min_overlap: settings.min_overlap,
                slope_window: settings.slope_window,
            },
            definitions: Definitions::default(),
            fractions: fractions.to_vec(),
            path_steps: path.steps.len(),
            threshold: track.threshold,
            states: track.states.iter().map(|s| TrackState { modes: Vec::new(), ..s.clone() }).collect(),
            tracks: track.tracks,
            softening_track: track.softening_track,
            critical_mode: track.critical_mode.clone(),
            slopes: track.slopes.clone(),
            theory: crate::theory::RidgeTheory::new(ridge.config.lambda, ridge.config.nu, 0.5),
            seconds: TrackSeconds {
                path: track.seconds.path,
                states: track.seconds.states,
                modes: track.seconds.modes,
                total: total_seconds,
            },
            table: TABLE.to_string(),
        }
    }
}

/// The file name of the table.
pub const TABLE: &str = "modes_track.csv";

/// The columns of modes_track.csv, in order.
pub const COLUMNS: [&str; 36] = [
    "state",
    "delta_fraction",
    "sigma_tilde",
    "sigma_tilde_stress",
    "delta",
    "load_cp",
    "ridge_strain_mid",
    "max_ratio",
    "track",
    "rank",
    "overlap",
    "eigenvalue",
    "residual",
    "plain_rayleigh",
    "mass_rayleigh",
    "amplitude",
    "amplitude_stiffness",
    "n_eff",
    "wavelength",
    "wavelength_sign_changes",
    "ridge_sign_changes",
    "parity",
    "parity_value",
    "parity_across",
    "envelope_length",
    "envelope_rms",
    "position_a",
    "position_b",
    "envelope_a",
    "envelope_b",
    "share_a",
    "share_b",
    "ridge_fraction",
    "participation_ratio",
    "from_vertex",
    "stable",
];

impl ModeTrack {
    /// modes_track.csv: a header of [`COLUMNS`] and one row per state × mode (ascending Δ, then
    /// rank); an empty field is no value.
    pub fn csv(&self) -> String {
        let num =
            |x: f64| if x.is_finite() { serde_json::Number::from_f64(x).map_or(String::new(), |n| n.to_string()) } else { String::new() };
        let opt = |x: Option<f64>| x.map_or(String::new(), num);
        let mut csv = COLUMNS.join(",") + "\n";
        for s in &self.states {
            for m in &s.modes {
                let fields = [
                    s.index.to_string(),
                    num(s.delta_fraction),
                    num(s.sigma_tilde),
                    num(s.sigma_tilde_stress),
                    num(s.delta),
                    num(s.load),
                    num(s.ridge_strain_mid),
                    num(s.max_ratio),
                    m.track.to_string(),
                    m.rank.to_string(),
                    opt(m.overlap),
                    num(m.eigenvalue),
                    num(m.residual),
                    num(m.plain_rayleigh),
                    num(m.mass_rayleigh),
                    num(m.amplitude),
                    num(m.amplitude_stiffness),
                    num(m.n_eff),
                    opt(m.wavelength),
                    opt(m.wavelength_sign_changes),
                    m.ridge_sign_changes.map_or(String::new(), |c| c.to_string()),
                    m.parity.name().to_string(),
                    opt(m.parity_value),
                    opt(m.parity_across),
                    opt(m.envelope_length),
                    opt(m.envelope_rms),
                    opt(m.half_positions[0]),
                    opt(m.half_positions[1]),
                    opt(m.half_envelopes[0]),
                    opt(m.half_envelopes[1]),
                    num(m.half_shares[0]),
                    num(m.half_shares[1]),
                    num(m.ridge_fraction),
                    num(m.participation_ratio),
                    num(m.from_vertex),
                    s.stable.to_string(),
                ];
                csv += &(fields.join(",") + "\n");
            }
        }
        csv
    }

    /// The human-readable report: per state the tracked modes, then the slopes.
    pub fn report(&self) -> String {
        let mut s = format!(
            "  threshold: Δ_c = {:.5e}, C_P = {:.4e}, E_c = {:.6}; {} tracks over {} states ({} metric)\n",
            self.threshold.delta,
            self.threshold.load,
            self.threshold.energy,
            self.tracks,
            self.states.len(),
            self.metric.name()
        );
        s += "  state  Δ/Δ_c   σ̃       track  eigenvalue     K/C² (κ/X²)    N_eff      wavelength  parity  ridge\n";
        for st in &self.states {
            for m in &st.modes {
                s += &format!(
                    "  {:>5}  {:.4}  {:.4}  {:>5}  {:<13.6e}  {:<13.6e}  {:<9.3e}  {:<10}  {:<6}  {:.3}\n",
                    st.index,
                    st.delta_fraction,
                    st.sigma_tilde,
                    m.track,
                    m.eigenvalue,
                    m.amplitude_stiffness,
                    m.n_eff,
                    m.wavelength.map_or("—".to_string(), |z| format!("{z:.4}")),
                    m.parity.name(),
                    m.ridge_fraction
                );
            }
        }
        s += &format!("  slopes over σ̃ ≤ {} (least squares; secant between the two states nearest the threshold):\n", self.slope_window);
        s += "  track  points  dK/dσ̃         d(K/C²)/dσ̃     secant K/C²    dlnK/dlnσ̃  cylinder κXk²/h   ratio\n";
        let o = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.4e}"));
        for t in &self.slopes {
            if t.points == 0 {
                continue;
            }
            s += &format!(
                "  {:>5}{}  {:>6}  {:<13}  {:<13}  {:<13}  {:<10}  {:<16}  {}\n",
                t.track,
                if Some(t.track) == self.softening_track { "*" } else { " " },
                t.points,
                o(t.eigenvalue_slope),
                o(t.amplitude_stiffness_slope),
                o(t.amplitude_stiffness_secant),
                t.eigenvalue_exponent.map_or("—".to_string(), |v| format!("{v:.3}")),
                o(t.cylinder_estimate),
                t.measured_over_estimate.map_or("—".to_string(), |v| format!("{v:.3}"))
            );
        }
        s += "  (* the softening track: the lowest mode at the last state)\n";
        if let Some(c) = &self.critical_mode {
            let o = |x: Option<f64>, p: usize| x.map_or("—".to_string(), |v| format!("{v:.p$}"));
            s += &format!(
                "  critical mode (track {} at Δ/Δ_c = {:.4}): {} (parity {}), wavelength {} X = {} × 2πλ^(2/3), packet envelope {} X (2π√(hR) = {:.4}), at {} X from its vertex (halves {} / {}, shares {:.2} / {:.2}), {:.0}% on the ridge, N_eff {:.0}; secant K/C² {} = {} × κXk²/h\n",
                c.track,
                c.delta_fraction,
                c.parity.name(),
                o(c.parity_value, 3),
                o(c.wavelength, 4),
                o(c.wavelength_over_critical, 2),
                o(c.envelope, 4),
                c.packet_scale,
                o(c.position, 3),
                o(c.half_positions[0], 3),
                o(c.half_positions[1], 3),
                c.half_shares[0],
                c.half_shares[1],
                100.0 * c.ridge_fraction,
                c.n_eff,
                c.amplitude_stiffness_secant.map_or("—".to_string(), |v| format!("{v:.4e}")),
                o(c.secant_over_estimate, 3)
            );
        }
        s
    }
}
