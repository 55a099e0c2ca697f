//! The cylinder (issue 12 item 3; docs/model.md "The cylinder"): a thin cylindrical shell
//! compressed axially, its buckling strain against the classical γ_cl = h/(R√(3(1−ν²))).
//! Small meshes; the measured table (R/h = 50 … 500, three resolutions) is in docs/model.md.

mod common;
use common::ridgesim;

use ridgesim::energy::HessianKind;
use ridgesim::experiment::cylinder::{self, CylinderConfig, CylinderModel, Ends, Triangulation, donnell_strain};
use ridgesim::solve::ldlt::SparseLdlt;
use std::path::Path;

/// R/h at λ = 1e-3, ν = 1/3, default length and sector (two classical half-wavelengths each).
fn config(radius_over_h: f64, resolution: u32) -> CylinderConfig {
    CylinderConfig { resolution, ..CylinderConfig::with_radius_over_h(radius_over_h, 1e-3) }
}

fn run(c: &CylinderConfig) -> cylinder::CylinderSummary {
    let s = cylinder::run(c, 1, &mut |_| {}).unwrap().summary;
    eprintln!(
        "R/h = {:.0}, {:?} ends, N = {} ({} nodes): ε_c/γ_cl = {:.5} (Donnell {:.5}), mode (m, j) = ({}, {}), {} solves, {:.2} s",
        s.radius_over_thickness,
        s.config.ends,
        s.config.resolution,
        s.mesh.nodes,
        s.ratio,
        s.donnell_strain / s.classical_strain,
        s.mode.axial_half_waves,
        s.mode.azimuthal_half_waves,
        s.solves,
        s.seconds
    );
    s
}

#[test]
fn the_reference_cylinder_has_zero_energy_zero_gradient_and_is_stable() {
    for ends in [Ends::Symmetric, Ends::Clamped, Ends::SimplySupported] {
        let cm = CylinderModel::new(&CylinderConfig { ends, ..config(50.0, 6) }).unwrap();
        let n = cm.model.n_dofs();
        let q = vec![0.0; n];
        let mut g = vec![0.0; n];
        let e = cm.model.energy_gradient(&q, &mut g);
        // Scales: the energy and the force per node of the cylinder compressed to γ_cl.
        let young = cm.model.material.young();
        let classical = cm.config.theory().classical_strain;
        let area = cm.grid.extent[0] * cm.grid.extent[1];
        let energy_scale = 0.5 * young * classical * classical * area;
        let force_scale = young * classical * cm.config.spacing()[1];
        let gn = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        eprintln!("{ends:?}: E = {:e} (scale {energy_scale:.3e}), |g| = {gn:.3e} (scale {force_scale:.3e})", e.total);
        assert!(e.total.abs() < 1e-13 * energy_scale, "{ends:?}: E = {:e}", e.total);
        assert!(gn < 1e-10 * force_scale, "{ends:?}: |g| = {gn:e}");
        // Positive definite: no rigid-body or other zero mode survives the planes.
        let h = cm.model.hessian(&q, HessianKind::Exact);
        let mut ldlt = SparseLdlt::analyse(h.symbolic()).unwrap();
        let inertia = ldlt.factorize(h.as_ref(), 0.0, faer::Par::Seq).unwrap();
        assert!(inertia.is_positive_definite(), "{ends:?}: {inertia:?}");
    }
}

#[test]
fn the_energy_gradient_matches_finite_differences_with_moved_ends_and_fixed_corners() {
    // Clamped ends: per-node tangent planes, corner nodes with no dofs, a moved end plane and
    // parallelogram mirror ghosts, all at once.
    let mut cm = CylinderModel::new(&CylinderConfig { ends: Ends::Clamped, ..config(50.0, 4) }).unwrap();
    let fixed = cm.model.sheet().dof_count.iter().filter(|&&k| k == 0).count();
    assert_eq!(fixed, 4, "the four corners of a clamped sector are fixed");
    let strain = 0.7 * cm.config.theory().classical_strain;
    cm.set_strain(strain);
    let h = cm.config.thickness();
    let x: Vec<[f64; 3]> = cm
        .carry(&cm.reference.clone(), 0.0, strain)
        .iter()
        .zip(&cm.grid.mesh.material)
        .map(|(p, m)| {
            let w = 0.05 * h * (40.0 * m[0]).sin() * (70.0 * m[1]).cos();
            let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
            [p[0] * (1.0 + w / rho), p[1] * (1.0 + w / rho), p[2] + 0.01 * w]
        })
        .collect();
    let q = cm.reduce(&x);
    let n = q.len();
    let mut g = vec![0.0; n];
    cm.model.energy_gradient(&q, &mut g);
    let step = 1e-6 * h;
    let mut worst: f64 = 0.0;
    for k in (0..n).step_by(n / 40 + 1) {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[k] += step;
        qm[k] -= step;
        let fd = (cm.model.energies(&qp).total - cm.model.energies(&qm).total) / (2.0 * step);
        let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        worst = worst.max((fd - g[k]).abs() / scale);
    }
    eprintln!("worst relative gradient error {worst:.2e}");
    assert!(worst < 1e-5, "{worst:e}");
}

#[test]
fn a_subcritical_compression_is_certified_stable() {
    let mut cm = CylinderModel::new(&config(50.0, 6)).unwrap();
    let strain = 0.6 * cm.config.theory().classical_strain;
    cm.set_strain(strain);
    let q0 = cm.reduce(&cm.carry(&cm.reference.clone(), 0.0, strain));
    let m = ridgesim::solve::newton::minimize(&cm.model, &q0, &Default::default(), &Default::default()).unwrap();
    assert!(m.is_result(), "certified minimum: {:?}, {} negative", m.reason, m.negative_eigenvalues);
    let x = cm.model.sheet().positions(&m.q);
    let [hoop, axial] = cm.membrane_strain(&m.q);
    eprintln!("ε = 0.6 γ_cl: E = {:.6e}, membrane strain hoop {hoop:.4e} axial {axial:.4e}", m.energies.total);
    // Uniform: axial Green strain −ε + ε²/2, hoop ≈ ν ε (free Poisson expansion), axisymmetric.
    assert!((axial + strain - 0.5 * strain * strain).abs() < 1e-3 * strain, "axial {axial}");
    assert!((hoop - strain / 3.0).abs() < 0.02 * strain, "hoop {hoop}");
    assert!(cm.ring_deviation(&x) < 1e-3, "{}", cm.ring_deviation(&x));
}

#[test]
fn the_critical_strain_is_classical_for_thin_cylinders() {
    // R/h = 50 … 500 on the default sector and length (2ℓ × 2ℓ): measured 0.976, 0.988, 0.993,
    // 0.996 at N = 8 (docs/model.md, "The cylinder"); the mode is the diamond (1, 1), degenerate
    // on Koiter's circle with the axisymmetric (2, 0).
    for (rh, lo, hi) in [(50.0, 0.96, 0.99), (100.0, 0.975, 1.0), (200.0, 0.98, 1.005), (500.0, 0.985, 1.01)] {
        let s = run(&config(rh, 8));
        assert!(s.ratio > lo && s.ratio < hi, "R/h = {rh}: ratio {}", s.ratio);
        assert!((s.ratio - 1.0).abs() < 0.15, "issue 12's band");
        assert!(s.critical_strain >= s.last_stable_strain && s.critical_strain <= s.first_unstable_strain);
        let (m, j) = (s.mode.axial_half_waves, s.mode.azimuthal_half_waves);
        assert!((m, j) == (1, 1) || (m, j) == (2, 0), "R/h = {rh}: mode ({m}, {j})");
        assert!(s.mode.purity > 0.9, "{}", s.mode.purity);
        assert!((s.donnell_strain / s.classical_strain - 1.0).abs() < 1e-9, "2ℓ × 2ℓ admits modes on Koiter's circle");
    }
}

#[test]
fn refinement_converges() {
    // R/h = 50: measured ε_c/γ_cl = 0.9759 (N = 8), 0.9772 (16) and 0.9777 (32).
    let r: Vec<f64> = [4, 8, 16].iter().map(|&n| run(&config(50.0, n)).ratio).collect();
    eprintln!("N = 4, 8, 16: {r:?}");
    assert!((r[2] - r[1]).abs() < (r[1] - r[0]).abs() + 1e-4, "{r:?}");
    assert!((r[2] - r[1]).abs() < 3e-3, "{r:?}");
}

#[test]
fn a_short_cylinder_is_not_undercut() {
    // L = 0.6 ℓ: no mode on Koiter's circle fits; the axisymmetric m = 1 (Timoshenko)
    // ε = λ²k² + 1/(R²k²), k = π/L, is the lowest, 1.5687 γ_cl. Measured 0.9994 of it at N = 8.
    let base = config(50.0, 8);
    let ell = base.theory().half_wavelength;
    let s = run(&CylinderConfig { length: Some(0.6 * ell), ..base });
    let k = std::f64::consts::PI / (0.6 * ell);
    let timoshenko = 1e-6 * k * k + 1.0 / (base.radius * base.radius * k * k);
    assert!((s.donnell_strain / timoshenko - 1.0).abs() < 1e-12);
    assert_eq!(s.donnell_mode, [1, 0]);
    assert!(s.ratio > 1.5, "{}", s.ratio);
    assert!(s.ratio_to_donnell > 0.98 && s.ratio_to_donnell < 1.03, "{}", s.ratio_to_donnell);
    assert_eq!((s.mode.axial_half_waves, s.mode.azimuthal_half_waves), (1, 0));
}

#[test]
fn clamped_and_simply_supported_ends_buckle_near_the_classical_strain() {
    // L = 5ℓ. Measured at N = 8: clamped 0.982, simply supported (rotation and azimuthal
    // displacement free) 0.886.
    let base = config(50.0, 8);
    let ell = base.theory().half_wavelength;
    for (ends, lo, hi) in [(Ends::Clamped, 0.9, 1.1), (Ends::SimplySupported, 0.8, 1.0)] {
        let s = run(&CylinderConfig { ends, length: Some(5.0 * ell), ..base });
        assert!(s.ratio > lo && s.ratio < hi, "{ends:?}: {}", s.ratio);
        assert!(s.mode.axial_half_waves >= 1);
        assert_eq!(s.boundary_conditions.ends, ends);
    }
}

#[test]
fn meshes_with_two_kinds_of_node_buckle_low() {
    // Why the diagonal mesh: the union jack and the criss-cross let their two kinds of node
    // offset radially against each other, which lowers a smooth mode's bending energy, and
    // buckle ~14% low whatever the resolution (measured 0.854 / 0.856 at N = 4 / 8).
    for triangulation in [Triangulation::UnionJack, Triangulation::CrissCross] {
        let s = run(&CylinderConfig { triangulation, ..config(50.0, 4) });
        assert!(s.ratio < 0.9, "{triangulation:?}: {}", s.ratio);
    }
}

#[test]
fn the_donnell_strain_is_classical_on_koiters_circle() {
    let (lambda, radius): (f64, f64) = (1e-3, 0.2);
    let ell = std::f64::consts::PI * (lambda * radius).sqrt();
    let classical = 2.0 * lambda / radius;
    let (e, m, j) = donnell_strain(lambda, radius, 4.0 * ell, 4.0 * ell);
    assert!((e / classical - 1.0).abs() < 1e-12, "{e} vs {classical}");
    assert!(m >= 1);
    // kz = m/4 kc, ks = j/4 kc on the circle: (m/4)² + (j/4)² = m/4.
    assert_eq!(m * m + j * j, 4 * m, "({m}, {j})");
    // The theory module agrees: γ_cl = h/(R√(3(1−ν²))) = 2λ/R.
    let h = ridgesim::mesh::thickness(lambda, 1.0 / 3.0);
    let t = ridgesim::theory::Cylinder::new(radius, h, 1.0 / 3.0);
    assert!((t.classical_strain / classical - 1.0).abs() < 1e-12);
    assert!((t.half_wavelength / ell - 1.0).abs() < 1e-12);
}

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("cylinder", name)
}

fn is_empty_or_missing(dir: &Path) -> bool {
    std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none())
}

#[test]
fn the_command_writes_its_summary_path_and_state() {
    let out = tmp("run");
    let o = out.to_str().unwrap();
    let r = ridgesim(&["cylinder", "--radius", "0.16330", "--resolution", "4", "--out", o, "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    for key in ["critical_strain", "classical_strain", "ratio", "mode", "boundary_conditions", "mesh", "ridgesim_version", "config"] {
        assert!(s.get(key).is_some(), "summary key {key}");
    }
    assert!(s["mode"]["axial_half_waves"].is_u64() && s["mode"]["azimuthal_half_waves"].is_u64());
    assert_eq!(s["boundary_conditions"]["ends"], "symmetric");
    assert!(s["config"]["length"].is_f64() && s["config"]["sector_deg"].is_f64(), "the resolved config");
    let on_disk: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk, s);
    let csv = std::fs::read_to_string(out.join("path.csv")).unwrap();
    assert!(csv.starts_with("strain,strain_over_classical,stage"));
    assert!(out.join("path.csv.json").exists());
    let vtu = ridgesim::io::vtu::read_vtu(&out.join("cylinder.vtu")).unwrap();
    assert!(vtu.point_data.iter().any(|a| a.name == "mode_1"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_input_exits_2_naming_the_field_and_writes_nothing() {
    let out = tmp("bad");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--radius", "-1"], "radius"),
        (vec!["--radius", "nan"], "radius"),
        (vec!["--radius", "0.01"], "radius"),
        (vec!["--radius", "0.16", "--lambda", "0"], "lambda"),
        (vec!["--radius", "0.16", "--lambda", "inf"], "lambda"),
        (vec!["--radius", "0.16", "--length", "-1"], "length"),
        (vec!["--radius", "0.16", "--length", "100"], "length"),
        (vec!["--radius", "0.16", "--sector-deg", "180"], "sector-deg"),
        (vec!["--radius", "0.16", "--sector-deg", "0"], "sector-deg"),
        (vec!["--radius", "0.16", "--resolution", "1"], "resolution"),
        (vec!["--radius", "0.16", "--resolution", "-3"], "resolution"),
        (vec!["--radius", "0.16", "--resolution", "64"], "resolution"),
        (vec!["--radius", "0.16", "--ends", "free"], "ends"),
        (vec!["--radius", "0.16", "--step", "0"], "step"),
        (vec!["--radius", "0.16", "--max-strain", "0.05"], "max-strain"),
        (vec!["--radius", "0.16", "--tolerance", "1"], "tolerance"),
        (vec!["--radius", "0.16", "--nu", "0.5"], "nu"),
        (vec!["--radius", "0.16", "--triangulation", "delaunay"], "triangulation"),
        (vec!["--lambda", "1e-3"], "radius"),
    ];
    let mut failures = Vec::new();
    for (args, field) in &cases {
        let mut a = vec!["cylinder"];
        a.extend(args.iter().copied());
        a.extend(["--out", o]);
        let r = ridgesim(&a);
        let err = String::from_utf8_lossy(&r.stderr);
        let ok = r.status.code() == Some(2)
            && err.trim().lines().count() == 1
            && err.contains(field)
            && r.stdout.is_empty()
            && is_empty_or_missing(&out);
        if !ok {
            failures.push(format!("{a:?} (exit {:?}, should name {field}): {}", r.status.code(), err.trim()));
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
