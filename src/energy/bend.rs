//! Bending energy by the 6-point quadratic fit (docs/model.md §4).
//!
//! Heights z_p = (r_p − r₀)·n̂ of the three opposite points above the current triangle give the
//! curvature C = K z (K from the material fit, `sheet::bending_fit`); the energy is
//! e_B = ½ κA [(tr C)² − 2(1−ν_b) det C] = ½ κA cᵀ M c with c = (C₁₁, C₁₂, C₂₂).
//! For shells c is replaced by c − c⁰. Derivatives: z_p = w·n̂(e₁, e₂), w = r_p − r₀,
//! e₁ = r₁ − r₀, e₂ = r₂ − r₀, n = e₁ × e₂; the first and second derivatives of n̂ are exact.

use crate::vec3::{Mat3, Vec3, ZERO3, add, cross, diag, dot, mat_axpy, mat_mul, norm, outer, scale, skew, sub, transpose};

/// Constants of one bending element.
#[derive(Clone, Copy, Debug)]
pub struct BendParams {
    /// κ · A (material area).
    pub weight: f64,
    /// Bending Poisson ratio ν_b.
    pub nu_b: f64,
}

/// Energy, gradient and (when asked) Hessian of one bending element.
pub struct BendOut {
    /// Element bending energy.
    pub energy: f64,
    /// Gradient per stencil point: three own, three opposite (zero for a free ghost).
    pub grad: [Vec3; 6],
    /// Hessian blocks `H[p][q]` between stencil points (zero when not asked).
    pub hess: [[Mat3; 6]; 6],
}

/// M with cᵀ M c = (tr C)² − 2(1−ν_b) det C.
#[inline]
fn metric(nu_b: f64) -> Mat3 {
    [[1.0, 0.0, nu_b], [0.0, 2.0 * (1.0 - nu_b), 0.0], [nu_b, 0.0, 1.0]]
}

#[inline]
fn mv(m: &Mat3, v: Vec3) -> Vec3 {
    crate::vec3::mat_vec(m, v)
}

/// Curvature components (C₁₁, C₁₂, C₂₂) in material coordinates.
pub fn curvature(fit: &Mat3, own: &[Vec3; 3], opp: &[Option<Vec3>; 3]) -> Vec3 {
    let n = cross(sub(own[1], own[0]), sub(own[2], own[0]));
    let nh = scale(1.0 / norm(n), n);
    let z = opp.map(|o| o.map_or(0.0, |r| dot(sub(r, own[0]), nh)));
    mv(fit, z)
}

/// Bending energy of one element (no derivatives).
pub fn energy(p: BendParams, fit: &Mat3, c0: &Vec3, own: &[Vec3; 3], opp: &[Option<Vec3>; 3]) -> f64 {
    let dc = sub(curvature(fit, own, opp), *c0);
    0.5 * p.weight * dot(dc, mv(&metric(p.nu_b), dc))
}

/// The triangle's frame and the opposite points' heights above it.
struct Heights {
    e1: Vec3,
    e2: Vec3,
    /// |n|, n = e₁ × e₂.
    m: f64,
    nh: Vec3,
    /// w_k = r_{3+k} − r₀ and z_k = w_k·n̂ (zero for a free ghost).
    w: [Vec3; 3],
    z: [f64; 3],
}

#[inline]
fn heights(own: &[Vec3; 3], opp: &[Option<Vec3>; 3]) -> Heights {
    let e1 = sub(own[1], own[0]);
    let e2 = sub(own[2], own[0]);
    let n = cross(e1, e2);
    let m = norm(n);
    let nh = scale(1.0 / m, n);
    let mut z = [0.0; 3];
    let mut w = [[0.0; 3]; 3];
    for k in 0..3 {
        if let Some(r) = opp[k] {
            w[k] = sub(r, own[0]);
            z[k] = dot(w[k], nh);
        }
    }
    Heights { e1, e2, m, nh, w, z }
}

/// Energy and gradient only.
pub fn gradient(p: BendParams, fit: &Mat3, c0: &Vec3, own: &[Vec3; 3], opp: &[Option<Vec3>; 3]) -> (f64, [Vec3; 6]) {
    let Heights { e1, e2, m, nh, w, z } = heights(own, opp);
    let met = metric(p.nu_b);
    let dc = sub(mv(fit, z), *c0);
    let mdc = mv(&met, dc);
    let t = scale(p.weight, crate::vec3::mat_t_vec(fit, mdc));
    // Σ_k t_k ∇z_k: ∂/∂w_k = t_k n̂; ∂/∂n = Σ_k t_k (I − n̂n̂ᵀ) w_k / |n|.
    let mut gsum = [0.0; 3];
    let mut grad = [[0.0; 3]; 6];
    let mut tsum = 0.0;
    for k in 0..3 {
        if opp[k].is_some() {
            gsum = add(gsum, scale(t[k] / m, sub(w[k], scale(z[k], nh))));
            grad[3 + k] = scale(t[k], nh);
            tsum += t[k];
        }
    }
    grad[1] = cross(e2, gsum);
    grad[2] = cross(gsum, e1);
    grad[0] = scale(-1.0, add(scale(tsum, nh), add(grad[1], grad[2])));
    (0.5 * p.weight * dot(dc, mdc), grad)
}

/// Energy, gradient and Hessian. `exact == false` keeps only the Gauss–Newton part
/// (Σ W_pq ∇z_p ∇z_qᵀ), which is positive semi-definite (projected Newton).
pub fn evaluate(
    p: BendParams,
    fit: &Mat3,
    c0: &Vec3,
    own: &[Vec3; 3],
    opp: &[Option<Vec3>; 3],
    want_hessian: bool,
    exact: bool,
) -> BendOut {
    let Heights { e1, e2, m, nh, w, z } = heights(own, opp);
    // ∂z_k/∂n = (I − n̂n̂ᵀ) w_k / |n|.
    let mut gn = [[0.0; 3]; 3];
    for k in 0..3 {
        if opp[k].is_some() {
            gn[k] = scale(1.0 / m, sub(w[k], scale(z[k], nh)));
        }
    }
    let met = metric(p.nu_b);
    let dc = sub(mv(fit, z), *c0);
    let mdc = mv(&met, dc);
    let energy = 0.5 * p.weight * dot(dc, mdc);
    // t = ∂E/∂z = κA Kᵀ M (c − c⁰).
    let t = scale(p.weight, crate::vec3::mat_t_vec(fit, mdc));
    // ∇z_k over the six points.
    let mut gz = [[[0.0; 3]; 6]; 3];
    for k in 0..3 {
        if opp[k].is_none() {
            continue;
        }
        let g1 = cross(e2, gn[k]);
        let g2 = cross(gn[k], e1);
        gz[k][0] = scale(-1.0, add(nh, add(g1, g2)));
        gz[k][1] = g1;
        gz[k][2] = g2;
        gz[k][3 + k] = nh;
    }
    let mut grad = [[0.0; 3]; 6];
    for k in 0..3 {
        for pt in 0..6 {
            grad[pt] = add(grad[pt], scale(t[k], gz[k][pt]));
        }
    }
    let mut hess = [[ZERO3; 6]; 6];
    if !want_hessian {
        return BendOut { energy, grad, hess };
    }
    // Gauss–Newton part with W = κA KᵀMK.
    let wz = {
        let mk = mat_mul(&met, fit);
        let mut wz = mat_mul(&transpose(fit), &mk);
        for row in wz.iter_mut() {
            for v in row.iter_mut() {
                *v *= p.weight;
            }
        }
        wz
    };
    // H_ab = Σ_kl W_kl ∇_a z_k ∇_b z_lᵀ = Σ_k ∇_a z_k (W∇_b z)_kᵀ: W applied to the gradients
    // once (W symmetric, so H_ba = H_abᵀ and only a ≤ b is summed).
    let mut wgz = [[[0.0; 3]; 6]; 3];
    for k in 0..3 {
        for b in 0..6 {
            for l in 0..3 {
                wgz[k][b] = add(wgz[k][b], scale(wz[k][l], gz[l][b]));
            }
        }
    }
    for a in 0..6 {
        for b in a..6 {
            let mut h = ZERO3;
            for k in 0..3 {
                mat_axpy(&mut h, 1.0, &outer(gz[k][a], wgz[k][b]));
            }
            hess[b][a] = transpose(&h);
            hess[a][b] = h;
        }
    }
    if exact {
        let j1 = scale_m(-1.0, &skew(e2)); // ∂n/∂e₁
        let j2 = skew(e1); // ∂n/∂e₂
        let proj = {
            let mut pm = diag(1.0 / m);
            mat_axpy(&mut pm, -1.0 / m, &outer(nh, nh));
            pm
        };
        for k in 0..3 {
            if opp[k].is_none() || t[k] == 0.0 {
                continue;
            }
            // Hessian of z in the variables (w, e₁, e₂).
            let mut hnn = outer(w[k], nh);
            mat_axpy(&mut hnn, 1.0, &outer(nh, w[k]));
            mat_axpy(&mut hnn, z[k], &sub_m(&diag(1.0), &scale_m(3.0, &outer(nh, nh))));
            let hnn = scale_m(-1.0 / (m * m), &hnn);
            let mut hv = [[ZERO3; 3]; 3];
            hv[0][1] = mat_mul(&proj, &j1);
            hv[0][2] = mat_mul(&proj, &j2);
            hv[1][1] = mat_mul(&transpose(&j1), &mat_mul(&hnn, &j1));
            hv[2][2] = mat_mul(&transpose(&j2), &mat_mul(&hnn, &j2));
            hv[1][2] = sub_m(&mat_mul(&transpose(&j1), &mat_mul(&hnn, &j2)), &skew(gn[k]));
            hv[1][0] = transpose(&hv[0][1]);
            hv[2][0] = transpose(&hv[0][2]);
            hv[2][1] = transpose(&hv[1][2]);
            // Variables in terms of points: w = r_{3+k} − r₀, e₁ = r₁ − r₀, e₂ = r₂ − r₀.
            let vars: [[(usize, f64); 2]; 3] = [[(3 + k, 1.0), (0, -1.0)], [(1, 1.0), (0, -1.0)], [(2, 1.0), (0, -1.0)]];
            for (va, pa) in vars.iter().enumerate() {
                for (vb, pb) in vars.iter().enumerate() {
                    if va == 0 && vb == 0 {
                        continue;
                    }
                    for &(ia, sa) in pa {
                        for &(ib, sb) in pb {
                            mat_axpy(&mut hess[ia][ib], t[k] * sa * sb, &hv[va][vb]);
                        }
                    }
                }
            }
        }
    }
    BendOut { energy, grad, hess }
}

fn scale_m(s: f64, a: &Mat3) -> Mat3 {
    a.map(|row| row.map(|v| s * v))
}
fn sub_m(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = *a;
    mat_axpy(&mut c, -1.0, b);
    c
}
