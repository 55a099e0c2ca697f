//! Where a mode lives (docs/model.md §7; paper §4.3.1, Fig. 13): its normal displacement,
//! localisation and position along the ridge.

use crate::energy::Model;
use crate::vec3::{Vec3, add, dot, norm, normalize, scale};

/// Where a mode lives (docs/model.md §7; paper §4.3.1, Fig. 13).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ModeShape {
    /// PR = (Σ a w²)² / ((Σ a) Σ a w⁴): 1 for a uniform field, small for a localised one.
    pub participation_ratio: f64,
    /// Centre along the ridge, Σ a w² (u + ½) / Σ a w²: 0 at vertex A, 1 at vertex B.
    pub centre: f64,
    /// Distance of the weight from the nearer vertex as a fraction of the ridge length,
    /// ½ − Σ a w² |u| / Σ a w² (the paper's buckling position ≈ 2/5; at a symmetric state every
    /// mode has `centre` = ½, and this says where its two mirror lobes sit).
    pub from_vertex: f64,
    /// Fraction of Σ a w² within |v| < 2 λ^{1/3} of the ridge-line.
    pub ridge_fraction: f64,
    /// Sign changes of w along the ridge-line, counted between nodes where |w| ≥ 20% of its
    /// largest value there: a rough wavenumber (half-wavelength ≈ ridge length spanned / changes).
    /// None when the mode hardly moves the ridge-line (its largest |w| there < 10% of the mode's),
    /// e.g. a mode odd across the ridge.
    pub ridge_sign_changes: Option<usize>,
    /// Largest |w_n|: the mode's amplitude C. vᵀHv / C² (= eigenvalue / C², whichever metric
    /// normalised v) is the mesh-independent spring constant K_δ of W = ½ K_δ C² (paper §4.3.1).
    pub amplitude: f64,
    /// Normal displacement per node w_n = (B_n v_n)·n̂_n, n̂ the normalised sum of the normals of
    /// the triangles at the node, in the state.
    #[serde(skip)]
    pub normal: Vec<f64>,
    /// 3-D displacement per node B_n v_n.
    #[serde(skip)]
    pub displacement: Vec<Vec3>,
}

/// Node normals at a state: the normalised sum of the incident triangles' unit normals.
pub fn node_normals(model: &Model, x: &[Vec3]) -> Vec<Vec3> {
    let sheet = &model.sheet();
    let mut nn = vec![[0.0; 3]; sheet.n_nodes()];
    for t in 0..sheet.mesh.triangles.len() {
        let nt = sheet.triangle_normal(t, x);
        for &i in &sheet.mesh.triangles[t] {
            nn[i] = add(nn[i], nt);
        }
    }
    nn.into_iter().map(|v| if norm(v) > 0.0 { normalize(v) } else { v }).collect()
}

/// Shape descriptors of a mode `v` (reduced coordinates) at the state `q`.
pub fn mode_shape(model: &Model, q: &[f64], v: &[f64]) -> ModeShape {
    let sheet = &model.sheet();
    let x = sheet.positions(q);
    let normals = node_normals(model, &x);
    let displacement: Vec<Vec3> = (0..sheet.n_nodes())
        .map(|i| {
            let o = sheet.dof_offset[i];
            (0..sheet.dof_count[i] as usize).fold([0.0; 3], |acc, c| add(acc, scale(v[o + c], sheet.basis[i][c])))
        })
        .collect();
    let normal: Vec<f64> = displacement.iter().zip(&normals).map(|(d, n)| dot(*d, *n)).collect();
    let a = &sheet.lumped_area;
    let width = 2.0 * model.material.lambda.cbrt();
    let (mut s2, mut s4, mut sa, mut su, mut sr, mut sabs) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..sheet.n_nodes() {
        let w2 = normal[i] * normal[i];
        let [u, vv] = sheet.mesh.material[i];
        s2 += a[i] * w2;
        s4 += a[i] * w2 * w2;
        sa += a[i];
        su += a[i] * w2 * (u + 0.5);
        sabs += a[i] * w2 * u.abs();
        if vv.abs() < width {
            sr += a[i] * w2;
        }
    }
    // Ridge-line nodes ordered by u.
    let mut line: Vec<usize> = (0..sheet.n_nodes()).filter(|&i| sheet.mesh.material[i][1] == 0.0).collect();
    line.sort_by(|&i, &j| sheet.mesh.material[i][0].total_cmp(&sheet.mesh.material[j][0]));
    let wmax = line.iter().fold(0.0f64, |m, &i| m.max(normal[i].abs()));
    let amplitude = normal.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    let ridge_sign_changes = (wmax >= 0.1 * amplitude && wmax > 0.0).then(|| {
        let significant: Vec<f64> = line.iter().map(|&i| normal[i]).filter(|w| w.abs() >= 0.2 * wmax).collect();
        significant.windows(2).filter(|p| p[0].signum() != p[1].signum()).count()
    });
    let safe = |num: f64, den: f64| if den > 0.0 { num / den } else { f64::NAN };
    ModeShape {
        participation_ratio: safe(s2 * s2, sa * s4),
        centre: safe(su, s2),
        from_vertex: 0.5 - safe(sabs, s2),
        ridge_fraction: safe(sr, s2),
        ridge_sign_changes,
        amplitude,
        normal,
        displacement,
    }
}
