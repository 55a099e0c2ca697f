//! Stretching energy of one linear triangle (docs/model.md §4):
//! e_S = A · Yh/(2(1−ν²)) · [(1−ν) tr(ε²) + ν (tr ε)²], ε = ½(FᵀF − ḡ), F = Σ_a r_a β_aᵀ.
//! ḡ = I for a flat sheet, the reference metric for a shell.

use crate::vec3::{Mat3, Vec3, ZERO3, add, diag, dot, mat_axpy, outer, scale};

/// Material constants of one element.
#[derive(Clone, Copy, Debug)]
pub struct StretchParams {
    /// A · Yh/(2(1−ν²)).
    pub weight: f64,
    /// Poisson ratio ν.
    pub nu: f64,
}

/// Energy, gradient (one 3-vector per vertex) and, when asked, Hessian blocks `H[a][b]`.
pub struct StretchOut {
    /// Element stretching energy.
    pub energy: f64,
    /// Gradient with respect to each vertex position.
    pub grad: [Vec3; 3],
    /// Hessian blocks `H[a][b]` (zero when not asked).
    pub hess: [[Mat3; 3]; 3],
}

/// The columns of F = Σ_a r_a β_aᵀ (r: positions, or displacements for dF).
#[inline]
fn deformation_gradient(beta: &[[f64; 2]; 3], r: &[Vec3; 3]) -> [Vec3; 2] {
    let mut f = [[0.0; 3]; 2];
    for a in 0..3 {
        for j in 0..2 {
            f[j] = add(f[j], scale(beta[a][j], r[a]));
        }
    }
    f
}

#[inline]
fn strain(beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3]) -> ([Vec3; 2], [[f64; 2]; 2]) {
    let f = deformation_gradient(beta, r);
    let mut e = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            e[i][j] = 0.5 * (dot(f[i], f[j]) - gbar[i][j]);
        }
    }
    (f, e)
}

/// The energy density part: W(ε)/weight.
#[inline]
fn density(e: &[[f64; 2]; 2], nu: f64) -> f64 {
    let tr = e[0][0] + e[1][1];
    (1.0 - nu) * (e[0][0] * e[0][0] + 2.0 * e[0][1] * e[0][1] + e[1][1] * e[1][1]) + nu * tr * tr
}

/// Green strain of a triangle, for observables.
pub fn green_strain(beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3]) -> [[f64; 2]; 2] {
    strain(beta, gbar, r).1
}

/// Stretching energy of one element (no derivatives).
pub fn energy(p: StretchParams, beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3]) -> f64 {
    let (_, e) = strain(beta, gbar, r);
    p.weight * density(&e, p.nu)
}

/// Energy and gradient only.
pub fn gradient(p: StretchParams, beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3]) -> (f64, [Vec3; 3]) {
    let (f, e) = strain(beta, gbar, r);
    let s = stress(p, &e);
    (p.weight * density(&e, p.nu), gradient_from_stress(beta, &f, &s))
}

/// S = ∂W/∂ε (symmetric).
#[inline]
fn stress(p: StretchParams, e: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let tr = e[0][0] + e[1][1];
    let c = p.weight;
    let mut s = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            s[i][j] = c * (2.0 * (1.0 - p.nu) * e[i][j] + if i == j { 2.0 * p.nu * tr } else { 0.0 });
        }
    }
    s
}

/// g_a = F S β_a.
#[inline]
fn gradient_from_stress(beta: &[[f64; 2]; 3], f: &[Vec3; 2], s: &[[f64; 2]; 2]) -> [Vec3; 3] {
    let fs = [add(scale(s[0][0], f[0]), scale(s[1][0], f[1])), add(scale(s[0][1], f[0]), scale(s[1][1], f[1]))];
    beta.map(|b| add(scale(b[0], fs[0]), scale(b[1], fs[1])))
}

/// Energy, gradient and Hessian. `project`: replace the stress in the geometric term by its
/// positive part, which makes the element Hessian positive semi-definite (projected Newton).
pub fn evaluate(
    p: StretchParams,
    beta: &[[f64; 2]; 3],
    gbar: &[[f64; 2]; 2],
    r: &[Vec3; 3],
    want_hessian: bool,
    project: bool,
) -> StretchOut {
    evaluate_mixed(p, beta, gbar, r, want_hessian, project, None)
}

/// The stress S = ∂W/∂ε of the element (symmetric 2×2, in the units of [`evaluate`]'s geometric
/// term).
pub fn stress_at(p: StretchParams, beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3]) -> [[f64; 2]; 2] {
    stress(p, &strain(beta, gbar, r).1)
}

/// The stress of the strain linearised about r along the displacement dr:
/// S(ε(r) + Dε(r)·dr) (W is quadratic in ε, so S is linear in it).
pub fn linearized_stress(p: StretchParams, beta: &[[f64; 2]; 3], gbar: &[[f64; 2]; 2], r: &[Vec3; 3], dr: &[Vec3; 3]) -> [[f64; 2]; 2] {
    let (f, mut e) = strain(beta, gbar, r);
    let df = deformation_gradient(beta, dr);
    for i in 0..2 {
        for j in 0..2 {
            e[i][j] += 0.5 * (dot(f[i], df[j]) + dot(f[j], df[i]));
        }
    }
    stress(p, &e)
}

/// [`evaluate`] with the geometric term's stress given (`geo_stress`) instead of the element's
/// own: the mixed (Hellinger–Reissner) Newton tangent, whose stress is an unknown of its own
/// (docs/model.md §5). The energy and gradient are the element's own either way.
pub fn evaluate_mixed(
    p: StretchParams,
    beta: &[[f64; 2]; 3],
    gbar: &[[f64; 2]; 2],
    r: &[Vec3; 3],
    want_hessian: bool,
    project: bool,
    geo_stress: Option<&[[f64; 2]; 2]>,
) -> StretchOut {
    let (f, e) = strain(beta, gbar, r);
    let nu = p.nu;
    let c = p.weight;
    let s = stress(p, &e);
    let grad = gradient_from_stress(beta, &f, &s);
    let mut hess = [[ZERO3; 3]; 3];
    if want_hessian {
        let s_geo = geo_stress.copied().unwrap_or(s);
        let sg = if project { positive_part(s_geo) } else { s_geo };
        // D^a_ij = ½(β_ai f_j + β_aj f_i) = ∂ε_ij/∂r_a.
        let mut d = [[[[0.0; 3]; 2]; 2]; 3];
        for a in 0..3 {
            for i in 0..2 {
                for j in 0..2 {
                    d[a][i][j] = scale(0.5, add(scale(beta[a][i], f[j]), scale(beta[a][j], f[i])));
                }
            }
        }
        for a in 0..3 {
            for b in 0..3 {
                let mut geo = 0.0;
                for i in 0..2 {
                    for j in 0..2 {
                        geo += beta[a][i] * sg[i][j] * beta[b][j];
                    }
                }
                let mut h = diag(geo);
                for i in 0..2 {
                    for j in 0..2 {
                        mat_axpy(&mut h, 2.0 * c * (1.0 - nu), &outer(d[a][i][j], d[b][i][j]));
                    }
                }
                let ta = add(d[a][0][0], d[a][1][1]);
                let tb = add(d[b][0][0], d[b][1][1]);
                mat_axpy(&mut h, 2.0 * c * nu, &outer(ta, tb));
                hess[a][b] = h;
            }
        }
    }
    StretchOut { energy: c * density(&e, nu), grad, hess }
}

/// Positive part of a symmetric 2×2 matrix (eigenvalues clamped at zero).
fn positive_part(s: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let (a, b, d) = (s[0][0], s[0][1], s[1][1]);
    let mean = 0.5 * (a + d);
    let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let (l1, l2) = (mean + rad, mean - rad);
    if l2 >= 0.0 {
        return s;
    }
    if l1 <= 0.0 {
        return [[0.0; 2]; 2];
    }
    // Eigenvector of l1.
    let v = if b.abs() > 1e-300 {
        [l1 - d, b]
    } else if a >= d {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let n2 = v[0] * v[0] + v[1] * v[1];
    [[l1 * v[0] * v[0] / n2, l1 * v[0] * v[1] / n2], [l1 * v[1] * v[0] / n2, l1 * v[1] * v[1] / n2]]
}
