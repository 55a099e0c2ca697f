//! The report's figures, built from the studies' results (docs/model.md §9): what each shows is
//! in its caption.

use super::claims::{alpha, branch, delta_c, e_c, gamma, max_ratio};
use super::data::{BuckleCase, Data};
use super::figures::{Figure, Panel, Series, Style};
use crate::analysis::power_fit;
use crate::solve::relax::Start;
use std::path::{Path, PathBuf};

/// The cylinder value of |ε|/(hC) at buckling (docs/model.md §8).
const CYLINDER_RATIO: f64 = 0.61;

fn fit_line(points: &[(f64, f64)], label: &str, color: usize) -> Option<Series> {
    let (x, y): (Vec<f64>, Vec<f64>) = points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).unzip();
    let f = power_fit(&x, &y)?;
    let (lo, hi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let pts = (0..=20).map(|k| lo * (hi / lo).powf(k as f64 / 20.0)).map(|v| (v, f.prefactor * v.powf(f.exponent))).collect();
    Some(Series::new(format!("{label} ∝ x^{:.3}", f.exponent), pts, Style::Dashed, color))
}

fn points(cases: &[&BuckleCase], f: impl Fn(&BuckleCase) -> (f64, f64)) -> Vec<(f64, f64)> {
    cases.iter().map(|c| f(c)).collect()
}

/// The ridge-line |ε|/(hC) profile of a state where the observable `max_ratio` is taken
/// ([`crate::observe::RidgeProfile::observed_ratio`]).
fn ratio_profile(c: &BuckleCase, state: &str) -> Vec<(f64, f64)> {
    c.profile(state).map(|p| p.observed_ratio()).unwrap_or_default()
}

/// Every figure of the report that the data allow (one without data is left out).
pub fn figures(data: &Data) -> Vec<Figure> {
    let outward = branch(data, Start::Outward);
    let sharp = branch(data, Start::Sharp);
    let mut figs = Vec::new();

    // 1. Energies against λ, both branches, with the energy-ratio inset.
    {
        let mut series = Vec::new();
        let relax: Vec<(f64, f64)> =
            data.relax.get("resting").map_or(Vec::new(), |v| v.iter().map(|c| (c.config.ridge.lambda, c.summary.energy.total)).collect());
        let e0_out = points(&outward, |c| (c.lambda(), c.summary.rest.energy));
        let ec_out = points(&outward, |c| (c.lambda(), e_c(c)));
        let e0_sh = points(&sharp, |c| (c.lambda(), c.summary.rest.energy));
        let ec_sh = points(&sharp, |c| (c.lambda(), e_c(c)));
        series.push(Series::new("E₀, outward branch", e0_out.clone(), Style::Markers, 0));
        series.push(Series::new("E_c, outward branch", ec_out.clone(), Style::Markers, 1));
        series.push(Series::new("E₀, sharp-fold branch", e0_sh, Style::Markers, 2));
        series.push(Series::new("E_c, sharp-fold branch", ec_sh, Style::Markers, 3));
        series.push(Series::new("E₀, resting study", relax.clone(), Style::Markers, 4));
        series.extend(fit_line(&relax, "E₀ fit", 4));
        series.extend(fit_line(&ec_out, "E_c fit", 1));
        let inset = Panel {
            title: "(E_c − E₀)/E₀".into(),
            x_label: "λ".into(),
            y_label: String::new(),
            log_x: true,
            series: vec![
                Series::new(
                    "outward",
                    points(&outward, |c| (c.lambda(), c.summary.energy_ratio.unwrap_or(f64::NAN) - 1.0)),
                    Style::LineMarkers,
                    0,
                ),
                Series::new(
                    "sharp",
                    points(&sharp, |c| (c.lambda(), c.summary.energy_ratio.unwrap_or(f64::NAN) - 1.0)),
                    Style::LineMarkers,
                    2,
                ),
            ],
            hlines: vec![(0.2, "paper ≈ 0.2".into())],
            ..Default::default()
        };
        figs.push(Figure {
            name: "fig_energy_lambda".into(),
            caption: "Resting energy E₀ and threshold energy E_c against λ on both resting branches, with power-law fits (paper: b = −0.32 and −0.31); inset: (E_c − E₀)/E₀ (paper ≈ 0.2, λ^{0.05}).".into(),
            panels: vec![Panel {
                title: "Ridge energy against thickness".into(),
                x_label: "λ".into(),
                y_label: "energy (κ)".into(),
                log_x: true,
                log_y: true,
                series,
                legend_lower: true,
                ..Default::default()
            }],
            inset: Some(inset),
        });
    }

    // 2. The similarity collapse of the C_⊥ profiles.
    {
        let p = &data.collapse.profiles;
        let (lam, sd, v, k) = (p.column("lambda"), p.column("scaled_delta"), p.column("v_scaled"), p.column("curvature_scaled"));
        let panels: Vec<Panel> = data
            .collapse
            .summary
            .scaled
            .iter()
            .map(|&s| {
                let series = data
                    .collapse
                    .summary
                    .lambdas
                    .iter()
                    .enumerate()
                    .map(|(j, &l)| {
                        let pts = (0..lam.len()).filter(|&i| lam[i] == l && sd[i] == s).map(|i| (v[i], k[i])).collect();
                        Series::new(format!("λ = {l:.2e}"), pts, Style::Line, j)
                    })
                    .collect();
                Panel {
                    title: format!("Δλ^(−2/3) = {s}"),
                    x_label: "v λ^(−1/3)".into(),
                    y_label: "C_⊥ λ^(1/3)".into(),
                    series,
                    ..Default::default()
                }
            })
            .collect();
        if !panels.is_empty() {
            figs.push(Figure {
                name: "fig_collapse".into(),
                caption: "Similarity of the transverse-curvature profiles across the ridge (bisector): C_⊥λ^{1/3} against vλ^{−1/3} at equal Δλ^{−2/3} (paper: the profiles collapse).".into(),
                panels,
                inset: None,
            });
        }
    }

    // 3. The threshold profiles, rescaled.
    {
        let series: Vec<Series> = outward
            .iter()
            .enumerate()
            .filter_map(|(j, c)| {
                let p = c.csv("bisector_threshold").ok()?;
                let (l3, lm3) = (c.lambda().powf(1.0 / 3.0), c.lambda().powf(-1.0 / 3.0));
                let pts = p.column("v").iter().zip(p.column("curvature_perp")).map(|(v, k)| (v * lm3, k.abs() * l3)).collect();
                Some(Series::new(
                    format!("λ = {:.2e} (Δ_cλ^(−2/3) = {:.3})", c.lambda(), delta_c(c) * c.lambda().powf(-2.0 / 3.0)),
                    pts,
                    Style::Line,
                    j,
                ))
            })
            .collect();
        figs.push(Figure {
            name: "fig_threshold_profiles".into(),
            caption: "Transverse-curvature profiles across the ridge at the buckling threshold, rescaled: |C_⊥|λ^{1/3} against vλ^{−1/3} (outward branch). The thresholds themselves sit at different Δλ^{−2/3}.".into(),
            panels: vec![Panel {
                title: "C_⊥ across the ridge at threshold".into(),
                x_label: "v λ^(−1/3)".into(),
                y_label: "|C_⊥| λ^(1/3)".into(),
                series,
                ..Default::default()
            }],
            inset: None,
        });
    }

    // 4. α scaling.
    let all_angles = data.cases("angles", |_| true);
    let angles = super::claims::angles_at_paper_lambda(&all_angles);
    if !angles.is_empty() {
        let e0 = points(&angles, |c| (alpha(c), c.summary.rest.energy));
        let ec = points(&angles, |c| (alpha(c), e_c(c)));
        let mut series = vec![Series::new("E₀", e0.clone(), Style::Markers, 0), Series::new("E_c", ec.clone(), Style::Markers, 1)];
        series.extend(fit_line(&e0, "E₀", 0));
        series.extend(fit_line(&ec, "E_c", 1));
        figs.push(Figure {
            name: "fig_alpha".into(),
            caption: format!(
                "Resting and threshold energy against the half-angle α (dihedral π − 2α, 90°…126°) at λ = {:.2e} (paper: α^{{2.31}} and α^{{2.29}}; theory 7/3); right: Eλ^{{1/3}} for every λ of the angle study (one curve per state if E ∝ λ^{{−1/3}}).",
                angles[0].lambda()
            ),
            panels: vec![
                Panel {
                    title: "Energy against the ridge angle".into(),
                    x_label: "α (rad)".into(),
                    y_label: "energy (κ)".into(),
                    log_x: true,
                    log_y: true,
                    series,
                    ..Default::default()
                },
                Panel {
                    title: "Rescaled by λ^(1/3): every λ".into(),
                    x_label: "α (rad)".into(),
                    y_label: "E λ^(1/3) (κ)".into(),
                    log_x: true,
                    log_y: true,
                    series: super::claims::by_lambda(&all_angles)
                        .iter()
                        .enumerate()
                        .flat_map(|(j, (l, g))| {
                            let l3 = l.powf(1.0 / 3.0);
                            [
                                Series::new(format!("E₀, λ = {l:.2e}"), g.iter().map(|c| (alpha(c), c.summary.rest.energy * l3)).collect(), Style::LineMarkers, 2 * j),
                                Series::new(format!("E_c, λ = {l:.2e}"), g.iter().map(|c| (alpha(c), e_c(c) * l3)).collect(), Style::LineMarkers, 2 * j + 1),
                            ]
                        })
                        .collect(),
                    ..Default::default()
                },
            ],
            inset: None,
        });
    }

    // 5. Γ against λ and the angle.
    {
        let go = points(&outward, |c| (c.lambda(), gamma(c)));
        let gs = points(&sharp, |c| (c.lambda(), gamma(c)));
        let (lo, hi) = go.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let law: Vec<(f64, f64)> = if lo.is_finite() {
            (0..=10).map(|k| lo * (hi / lo).powf(k as f64 / 10.0)).map(|l| (l, 3.2 * l.powf(-1.65))).collect()
        } else {
            Vec::new()
        };
        let mut s1 =
            vec![Series::new("outward branch", go.clone(), Style::Markers, 0), Series::new("sharp-fold branch", gs, Style::Markers, 2)];
        s1.extend(fit_line(&go, "fit", 0));
        s1.push(Series::new("paper: 3.2 λ^(−1.65)", law, Style::Dashed, 7));
        let ga: Vec<Series> = super::claims::by_lambda(&all_angles)
            .iter()
            .enumerate()
            .map(|(j, (l, g))| {
                Series::new(format!("λ = {l:.2e}"), points(g, |c| (c.config.ridge.dihedral_deg, gamma(c))), Style::LineMarkers, j)
            })
            .collect();
        figs.push(Figure {
            name: "fig_gamma".into(),
            caption: "Γ of E = E₀ + ½Γ(Δ − Δ₀)² (E₀ fixed to the resting energy, Δ per vertex) against λ with the paper's law 3.2λ^{−1.65}, and against the dihedral angle (paper: nearly angle independent).".into(),
            panels: vec![
                Panel { title: "Γ against λ".into(), x_label: "λ".into(), y_label: "Γ (κ/X²)".into(), log_x: true, log_y: true, series: s1, ..Default::default() },
                Panel {
                    title: "Γ against the angle".into(),
                    x_label: "dihedral angle (degrees)".into(),
                    y_label: "Γ (κ/X²)".into(),
                    log_y: true,
                    series: ga,
                    ..Default::default()
                },
            ],
            inset: None,
        });
    }

    // 6. ε/(hC) at threshold: angles, long flanks, shells.
    {
        let cyl = vec![(CYLINDER_RATIO, "cylinder 0.61".to_string())];
        let s_angles: Vec<Series> = angles
            .iter()
            .enumerate()
            .map(|(j, c)| Series::new(format!("{:.0}°", c.config.ridge.dihedral_deg), ratio_profile(c, "threshold"), Style::Line, j))
            .collect();
        let flank_cases = data.cases("long_flanks", |_| true);
        let s_flanks: Vec<Series> = flank_cases
            .iter()
            .enumerate()
            .map(|(j, c)| {
                Series::new(
                    format!("{} flanks, λ = {:.1e}", c.config.ridge.flanks.name(), c.lambda()),
                    ratio_profile(c, "threshold"),
                    Style::Line,
                    j,
                )
            })
            .collect();
        let shell_cases = data.cases("shells", |_| true);
        let s_shells: Vec<Series> = shell_cases
            .iter()
            .enumerate()
            .map(|(j, c)| {
                Series::new(
                    format!("{}, λ = {:.1e}", if c.config.shell { "shell" } else { "ridge" }, c.lambda()),
                    ratio_profile(c, "threshold"),
                    Style::Line,
                    j,
                )
            })
            .collect();
        let panel = |title: &str, series| Panel {
            title: title.into(),
            x_label: "s (0 and 1: the vertices)".into(),
            y_label: "|ε_ss| / (h C_⊥)".into(),
            series,
            hlines: cyl.clone(),
            ..Default::default()
        };
        figs.push(Figure {
            name: "fig_ratio_threshold".into(),
            caption: "Ridge-line |ε_ss|/(hC_⊥) at the buckling threshold, with the cylinder's 0.61 (paper: peaks about 20% above it, the same for all angles at a given λ; shells and ridges alike).".into(),
            panels: vec![panel("Angles", s_angles), panel("Short and long flanks", s_flanks), panel("Shells and ridges", s_shells)],
            inset: None,
        });
    }

    // 7. Lowest eigenvalues against Δ.
    if let Some(m) = data.cases("modes", |_| true).first()
        && let Ok(p) = m.csv("path")
    {
        let (delta, buckled) = (p.column("delta"), p.column("buckled"));
        let series: Vec<Series> = (1..=8)
            .filter_map(|j| {
                let eig = p.column(&format!("eig_{j}"));
                (!eig.is_empty()).then(|| {
                    let pts = (0..delta.len()).filter(|&i| buckled[i] == 0.0).map(|i| (delta[i], eig[i])).collect();
                    Series::new(format!("K_{j}"), pts, Style::LineMarkers, j - 1)
                })
            })
            .collect();
        figs.push(Figure {
            name: "fig_modes".into(),
            caption: format!(
                "The eight lowest Hessian eigenvalues (plain metric, κ/X²) along the load path at λ = {:.0e}, up to the threshold Δ_c = {:.4e} where the lowest reaches zero.",
                m.lambda(),
                delta_c(m)
            ),
            panels: vec![Panel {
                title: format!("Lowest eigenvalues, λ = {:.0e}", m.lambda()),
                x_label: "Δ (X, per vertex)".into(),
                y_label: "eigenvalue (κ/X²)".into(),
                series,
                hlines: vec![(0.0, String::new())],
                ..Default::default()
            }],
            inset: None,
        });
    }

    // 8. The load path through buckling.
    {
        let mut series = Vec::new();
        for (j, c) in outward.iter().enumerate() {
            let Ok(p) = c.csv("path") else { continue };
            let (delta, b, s, buckled) =
                (p.column("delta"), p.column("energy_bending"), p.column("energy_stretching"), p.column("buckled"));
            let (e0, dc) = (c.summary.rest.energy, delta_c(c));
            let pre: Vec<(f64, f64)> =
                (0..delta.len()).filter(|&i| buckled[i] == 0.0).map(|i| (delta[i] / dc, (b[i] + s[i]) / e0)).collect();
            let post: Vec<(f64, f64)> =
                (0..delta.len()).filter(|&i| buckled[i] != 0.0).map(|i| (delta[i] / dc, (b[i] + s[i]) / e0)).collect();
            series.push(Series::new(format!("λ = {:.2e}", c.lambda()), pre, Style::Line, j));
            series.push(Series::new("", post, Style::Markers, j));
        }
        figs.push(Figure {
            name: "fig_post_buckled".into(),
            caption: "Elastic energy E/E₀ along the load path against Δ/Δ_c (outward branch); the dots are the first buckled states, past the threshold at Δ/Δ_c = 1.".into(),
            panels: vec![Panel {
                title: "Energy through the buckling transition".into(),
                x_label: "Δ / Δ_c".into(),
                y_label: "E / E₀".into(),
                series,
                ..Default::default()
            }],
            inset: None,
        });
    }

    // 9. Both resting branches.
    {
        let ratio = |cases: &[&BuckleCase]| points(cases, |c| (c.lambda(), c.summary.energy_ratio.unwrap_or(f64::NAN)));
        let scaled = |cases: &[&BuckleCase]| points(cases, |c| (c.lambda(), delta_c(c) * c.lambda().powf(-2.0 / 3.0)));
        let ratio_mr = |cases: &[&BuckleCase]| points(cases, |c| (c.lambda(), max_ratio(c)));
        figs.push(Figure {
            name: "fig_branches".into(),
            caption: "The two resting branches (outward flanks from the default start; the plain sharp fold) against λ: E_c/E₀, Δ_cλ^{−2/3} (constant if Δ_c ∝ λ^{2/3}) and the peak |ε|/(hC) at threshold.".into(),
            panels: vec![
                Panel {
                    title: "E_c / E₀".into(),
                    x_label: "λ".into(),
                    y_label: "E_c / E₀".into(),
                    log_x: true,
                    series: vec![Series::new("outward", ratio(&outward), Style::LineMarkers, 0), Series::new("sharp fold", ratio(&sharp), Style::LineMarkers, 2)],
                    hlines: vec![(1.2, "paper ≈ 1.2".into())],
                    ..Default::default()
                },
                Panel {
                    title: "Δ_c λ^(−2/3)".into(),
                    x_label: "λ".into(),
                    y_label: "Δ_c λ^(−2/3)".into(),
                    log_x: true,
                    series: vec![Series::new("outward", scaled(&outward), Style::LineMarkers, 0), Series::new("sharp fold", scaled(&sharp), Style::LineMarkers, 2)],
                    ..Default::default()
                },
                Panel {
                    title: "peak |ε|/(hC) at threshold".into(),
                    x_label: "λ".into(),
                    y_label: "|ε| / (hC)".into(),
                    log_x: true,
                    series: vec![Series::new("outward", ratio_mr(&outward), Style::LineMarkers, 0), Series::new("sharp fold", ratio_mr(&sharp), Style::LineMarkers, 2)],
                    hlines: vec![(CYLINDER_RATIO, "cylinder 0.61".into()), (1.2 * CYLINDER_RATIO, "paper: 20% above".into())],
                    ..Default::default()
                },
            ],
            inset: None,
        });
    }

    // 10. Bending and stretching: along the path and at rest against λ.
    {
        let mut along = Vec::new();
        for (j, c) in outward.iter().enumerate() {
            let Ok(p) = c.csv("path") else { continue };
            let (delta, b, s, buckled) =
                (p.column("delta"), p.column("energy_bending"), p.column("energy_stretching"), p.column("buckled"));
            let dc = delta_c(c);
            let idx: Vec<usize> = (0..delta.len()).filter(|&i| buckled[i] == 0.0).collect();
            along.push(Series::new(
                format!("bending, λ = {:.1e}", c.lambda()),
                idx.iter().map(|&i| (delta[i] / dc, b[i] / b[0])).collect(),
                Style::Line,
                j,
            ));
            along.push(Series::new("", idx.iter().map(|&i| (delta[i] / dc, s[i] / s[0])).collect(), Style::Dashed, j));
        }
        let bs: Vec<(f64, f64)> = data
            .relax
            .get("resting")
            .map_or(Vec::new(), |v| v.iter().filter_map(|c| Some((c.config.ridge.lambda, c.summary.bending_to_stretching?))).collect());
        figs.push(Figure {
            name: "fig_energy_terms".into(),
            caption: "Left: bending (solid) and stretching (dashed) energy along the load path, each over its resting value, against Δ/Δ_c (paper: bending nearly constant). Right: bending : stretching at rest against λ (Lobkovsky: → 5 : 1).".into(),
            panels: vec![
                Panel {
                    title: "Energy terms along the load path".into(),
                    x_label: "Δ / Δ_c".into(),
                    y_label: "term / its resting value".into(),
                    series: along,
                    hlines: vec![(1.0, String::new())],
                    ..Default::default()
                },
                Panel {
                    title: "Bending : stretching at rest".into(),
                    x_label: "λ".into(),
                    y_label: "E_B / E_S".into(),
                    log_x: true,
                    series: vec![Series::new("resting study", bs, Style::LineMarkers, 0)],
                    hlines: vec![(5.0, "5 : 1".into())],
                    ..Default::default()
                },
            ],
            inset: None,
        });
    }
    figs
}

/// A 3-D picture of the thickest outward case's first buckled state with its mirror images,
/// shaded by the bending-energy density (`ridgesim render`); None without such a case.
pub fn render_sheet(data: &Data, dir: &Path) -> Result<Option<(Figure, Vec<PathBuf>)>, crate::Error> {
    let outward = branch(data, Start::Outward);
    let Some(c) = outward.iter().max_by(|a, b| a.lambda().total_cmp(&b.lambda())) else { return Ok(None) };
    let state = c.dir.join("buckled.vtu");
    let vtu = crate::io::vtu::read_vtu(&state).map_err(|e| crate::Error::Failed(format!("{}: {e}", state.display())))?;
    let geometry = crate::geometry::RidgeGeometry::new(c.config.ridge.dihedral_deg, c.config.ridge.flanks)?;
    let options = crate::render::RenderOptions {
        field: Some("bending_density".into()),
        log: true,
        mirror: true,
        width: 900,
        height: 700,
        view: crate::render::DEFAULT_VIEW,
    };
    let png = dir.join("fig_sheet.png");
    if options.validate(&vtu).is_err() {
        return Ok(None);
    }
    crate::render::render(&vtu, Some(&geometry), &options, &png)?;
    let figure = Figure {
        name: "fig_sheet".into(),
        caption: format!(
            "The first buckled state at λ = {:.2e} with its four mirror images (the cube-edge view of the paper's Figure 2), shaded by the bending-energy density on a log scale.",
            c.lambda()
        ),
        panels: Vec::new(),
        inset: None,
    };
    Ok(Some((figure, vec![png])))
}
