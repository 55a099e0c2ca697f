//! The persistent shape imperfection (`buckle --shape-imperfection A`, issue 30 item 4): the
//! stress-free shape deviates from flat by A × a smooth seeded bump field, so the imperfection
//! stays in the energy along the path instead of being relaxed away at rest.

use ridgesim::config::RidgeConfig;
use ridgesim::load::{imperfect_shape, imperfection_field, shape_imperfection};

fn ridge() -> ridgesim::config::Ridge {
    RidgeConfig { lambda: 2e-3, resolution: 1, ridge_cells: Some(4), ..Default::default() }.build().unwrap()
}

#[test]
fn the_bump_field_has_unit_rms_along_the_ridge_vanishes_at_the_vertices_and_decays_across_it() {
    let lambda = 2e-3;
    let field = imperfection_field(lambda, 7);
    let n = 20_000;
    let rms = ((0..n).map(|k| field(-0.5 + (k as f64 + 0.5) / n as f64, 0.0).powi(2)).sum::<f64>() / n as f64).sqrt();
    assert!((rms - 1.0).abs() < 1e-3, "rms {rms}");
    let w = lambda.cbrt();
    assert!((field(0.1, 2.0 * w) / field(0.1, 0.0) - (-4.0f64).exp()).abs() < 1e-12);
    assert!(field(-0.5, 0.0).abs() < 1e-12 && field(0.5, 0.0).abs() < 1e-12, "zero at the vertices");
    // Another seed, another field; the same seed, the same.
    assert_ne!(field(0.1, 0.0), imperfection_field(lambda, 8)(0.1, 0.0));
    assert_eq!(field(0.1, 0.0), imperfection_field(lambda, 7)(0.1, 0.0));
}

#[test]
fn the_imperfect_sheet_is_bending_free_in_its_bumped_shape_relative_to_the_fold() {
    let mut r = ridge();
    let x0 = r.model.sheet().x0.clone();
    let fold = r.model.energies(&r.model.sheet().reduce(&x0)).bending;
    shape_imperfection(&mut r, 0.0, 3);
    assert!(r.model.reference.is_none(), "amplitude 0 leaves the model as it is");
    let amplitude = 1e-4;
    shape_imperfection(&mut r, amplitude, 3);
    // C(x) − C⁰ at the bumped fold is the fold's own curvature: the same bending energy there
    // (the embedding is linear, so the reduced coordinates represent it exactly).
    let x = imperfect_shape(&r, amplitude, 3);
    // The bumped fold is the fold where the field vanishes (the vertices) and differs elsewhere.
    let x0s = &r.model.sheet().x0;
    for k in r.mesh.vertex_nodes {
        assert!(ridgesim::vec3::norm(ridgesim::vec3::sub(x[k], x0s[k])) < 1e-15, "vertex {k} moved");
    }
    assert!(x.iter().zip(x0s).any(|(a, b)| ridgesim::vec3::norm(ridgesim::vec3::sub(*a, *b)) > 0.5 * amplitude));
    let q = r.model.sheet().reduce(&x);
    let imperfect = r.model.energies(&q).bending;
    assert!((imperfect / fold - 1.0).abs() < 1e-9, "bending {imperfect} at the bumped fold vs {fold} at the fold");
    // And the plain fold now costs more bending than before: the imperfection is in the energy.
    let at_fold = r.model.energies(&r.model.sheet().reduce(&x0)).bending;
    assert!(at_fold > fold * (1.0 + 1e-6), "{at_fold} vs {fold}");
}
