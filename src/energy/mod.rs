//! The total energy of a sheet (docs/model.md §4) with its exact gradient and sparse Hessian in
//! reduced coordinates: stretching and bending per triangle (one element, one kernel call), the
//! tip potential per node, and an optional shell reference state.

/// Sparse Hessian pattern and conflict-free parallel scatter.
pub mod assembly;
/// Bending element (6-point quadratic fit).
pub mod bend;
/// Stretching element (linear triangle).
pub mod stretch;
/// Tip-forcing potential.
pub mod tip;

use crate::error::InputError;
use crate::sheet::Sheet;
use crate::vec3::{Mat3, Vec3, add, dot, scale};
use assembly::{HessianPattern, SyncSlice};
use rayon::prelude::*;

pub use tip::TipLoad;

/// Material constants in units of X and κ (docs/model.md §1): Yh = 1/λ², κ = 1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Thickness aspect ratio λ = sqrt(κ/(Yh))/X.
    pub lambda: f64,
    /// Poisson ratio of the stretching energy.
    pub nu: f64,
    /// Poisson ratio of the bending energy (the paper's choice is 0).
    pub nu_b: f64,
}

impl Material {
    /// Validated constants: λ > 0, −0.99 ≤ ν ≤ 0.499, −0.99 ≤ ν_b ≤ 0.99.
    pub fn new(lambda: f64, nu: f64, nu_b: f64) -> Result<Material, InputError> {
        crate::error::positive("lambda", lambda)?;
        crate::error::in_range("nu", nu, -0.99, 0.499)?;
        crate::error::in_range("nu-b", nu_b, -0.99, 0.99)?;
        Ok(Material { lambda, nu, nu_b })
    }
    /// 2-D Young modulus Yh = 1/λ².
    pub fn young(&self) -> f64 {
        1.0 / (self.lambda * self.lambda)
    }
    /// Physical thickness h = sqrt(12(1−ν²)) λ.
    pub fn thickness(&self) -> f64 {
        crate::mesh::thickness(self.lambda, self.nu)
    }
}

/// Shell reference state (docs/model.md §4, paper §4.4.3): per triangle the metric ḡ = F₀ᵀF₀ and
/// curvature C⁰ of a reference configuration; the energy of that configuration is zero.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Reference metric ḡ of each triangle.
    pub metric: Vec<[[f64; 2]; 2]>,
    /// Reference curvature (C₁₁, C₁₂, C₂₂) of each triangle.
    pub curvature: Vec<Vec3>,
}

impl Reference {
    /// The reference state of the configuration with positions `x` (its energy becomes zero).
    pub fn from_configuration(sheet: &Sheet, x: &[Vec3]) -> Reference {
        let mut metric = Vec::with_capacity(sheet.mesh.triangles.len());
        let mut curvature = Vec::with_capacity(sheet.mesh.triangles.len());
        for t in 0..sheet.mesh.triangles.len() {
            let r = sheet.mesh.triangles[t].map(|i| x[i]);
            let beta = &sheet.stretch[t].beta;
            let f = [0, 1].map(|j| (0..3).fold([0.0; 3], |acc, a| add(acc, scale(beta[a][j], r[a]))));
            metric.push([[dot(f[0], f[0]), dot(f[0], f[1])], [dot(f[1], f[0]), dot(f[1], f[1])]]);
            let s = sheet.stencil_positions(t, x);
            curvature.push(bend::curvature(&sheet.bend[t].fit, &[r[0], r[1], r[2]], &[s[3], s[4], s[5]]));
        }
        Reference { metric, curvature }
    }
}

/// Energy terms, in units of κ.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Bending energy.
    pub bending: f64,
    /// Stretching energy.
    pub stretching: f64,
    /// Tip-forcing potential energy.
    pub potential: f64,
    /// Sum of the three.
    pub total: f64,
}

impl Energies {
    /// The sheet's own energy E = E_B + E_S, without the tip potential (docs/model.md §6).
    pub fn elastic(&self) -> f64 {
        self.bending + self.stretching
    }
}

/// Which Hessian to assemble.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianKind {
    /// The true second derivative.
    Exact,
    /// Every element block made positive semi-definite: Gauss–Newton bending, the positive part
    /// of the stress in the stretching geometric term, the convex part of the tip potential.
    Projected,
}

/// Per-triangle fields for output (docs/model.md §7).
#[derive(Clone, Debug, Default)]
pub struct TriangleFields {
    /// Bending energy per material area.
    pub bending_density: Vec<f64>,
    /// Stretching energy per material area.
    pub stretching_density: Vec<f64>,
    /// Green strain (ε₁₁, ε₁₂, ε₂₂) in material coordinates.
    pub strain: Vec<[f64; 3]>,
    /// Curvature (C₁₁, C₁₂, C₂₂) in material coordinates.
    pub curvature: Vec<[f64; 3]>,
}

/// Component-wise sum of (bending, stretching) pairs.
fn add_pair(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 + b.0, a.1 + b.1)
}

const IDENTITY_METRIC: [[f64; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

/// The energy of one sheet: geometry, material, load, reference; the Hessian pattern built once.
pub struct Model {
    /// Mesh, constraints and element data (private: the pattern is built from it).
    sheet: Sheet,
    /// Material constants.
    pub material: Material,
    /// Tip load, if any.
    pub load: Option<TipLoad>,
    /// Shell reference state, if any (None: flat sheet).
    pub reference: Option<Reference>,
    /// Sparsity pattern of the Hessian and the node partitions of assembly (private: built from the
    /// sheet, and must stay in step with it).
    pattern: HessianPattern,
}

/// Element output in stencil-point coordinates.
struct ElementOut {
    bending: f64,
    stretching: f64,
    grad: [Vec3; 6],
    hess: [[Mat3; 6]; 6],
}

impl Model {
    /// The unloaded flat-sheet model (build the Hessian pattern once).
    pub fn new(sheet: Sheet, material: Material) -> Model {
        let pattern = HessianPattern::new(&sheet);
        Model { sheet, material, load: None, reference: None, pattern }
    }

    /// Mesh, constraints and element data.
    pub fn sheet(&self) -> &Sheet {
        &self.sheet
    }

    /// Move one of the sheet's planes to pass through `point` ([`Sheet::move_plane`]): a
    /// prescribed boundary displacement. The pattern is unchanged.
    pub fn move_plane(&mut self, plane: usize, point: Vec3) {
        self.sheet.move_plane(plane, point);
    }

    /// Sparsity pattern of the Hessian and the node partitions of assembly.
    pub fn pattern(&self) -> &HessianPattern {
        &self.pattern
    }

    /// Number of reduced coordinates.
    pub fn n_dofs(&self) -> usize {
        self.sheet.n_dofs
    }

    fn metric(&self, t: usize) -> &[[f64; 2]; 2] {
        self.reference.as_ref().map_or(&IDENTITY_METRIC, |r| &r.metric[t])
    }
    fn curvature0(&self, t: usize) -> Vec3 {
        self.reference.as_ref().map_or([0.0; 3], |r| r.curvature[t])
    }
    fn stretch_params(&self, t: usize) -> stretch::StretchParams {
        let nu = self.material.nu;
        stretch::StretchParams { weight: self.sheet.stretch[t].area * self.material.young() / (2.0 * (1.0 - nu * nu)), nu }
    }
    fn bend_params(&self, t: usize) -> bend::BendParams {
        bend::BendParams { weight: self.sheet.stretch[t].area, nu_b: self.material.nu_b }
    }

    fn own_and_opposite(&self, t: usize, x: &[Vec3]) -> ([Vec3; 3], [Option<Vec3>; 3]) {
        let s = self.sheet.stencil_positions(t, x);
        ([s[0].unwrap(), s[1].unwrap(), s[2].unwrap()], [s[3], s[4], s[5]])
    }

    fn element_energy(&self, t: usize, x: &[Vec3]) -> (f64, f64) {
        let (own, opp) = self.own_and_opposite(t, x);
        let es = stretch::energy(self.stretch_params(t), &self.sheet.stretch[t].beta, self.metric(t), &own);
        let eb = bend::energy(self.bend_params(t), &self.sheet.bend[t].fit, &self.curvature0(t), &own, &opp);
        (eb, es)
    }

    /// Energy and stencil-point gradient of one element.
    fn element_gradient(&self, t: usize, x: &[Vec3]) -> (f64, f64, [Vec3; 6]) {
        let (own, opp) = self.own_and_opposite(t, x);
        let (es, gs) = stretch::gradient(self.stretch_params(t), &self.sheet.stretch[t].beta, self.metric(t), &own);
        let (eb, mut g) = bend::gradient(self.bend_params(t), &self.sheet.bend[t].fit, &self.curvature0(t), &own, &opp);
        for a in 0..3 {
            g[a] = add(g[a], gs[a]);
        }
        (eb, es, g)
    }

    /// Energy, gradient and Hessian of one element in stencil-point coordinates.
    fn element(&self, t: usize, x: &[Vec3], kind: HessianKind, geo_stress: Option<&[[f64; 2]; 2]>) -> ElementOut {
        let (own, opp) = self.own_and_opposite(t, x);
        let s = stretch::evaluate_mixed(
            self.stretch_params(t),
            &self.sheet.stretch[t].beta,
            self.metric(t),
            &own,
            true,
            kind == HessianKind::Projected,
            geo_stress,
        );
        let mut b =
            bend::evaluate(self.bend_params(t), &self.sheet.bend[t].fit, &self.curvature0(t), &own, &opp, true, kind == HessianKind::Exact);
        for a in 0..3 {
            b.grad[a] = add(b.grad[a], s.grad[a]);
            for c in 0..3 {
                crate::vec3::mat_axpy(&mut b.hess[a][c], 1.0, &s.hess[a][c]);
            }
        }
        ElementOut { bending: b.energy, stretching: s.energy, grad: b.grad, hess: b.hess }
    }

    fn tip_energy(&self, x: &[Vec3]) -> f64 {
        match &self.load {
            Some(load) if load.strength > 0.0 => {
                crate::parallel::sum_f64(x.len(), |i| tip::evaluate(load, self.sheet.lumped_area[i], x[i], false).0)
            }
            _ => 0.0,
        }
    }

    /// Energy terms at reduced coordinates q.
    pub fn energies(&self, q: &[f64]) -> Energies {
        let x = self.sheet.positions(q);
        let (eb, es) = crate::parallel::sum_chunks(self.sheet.mesh.triangles.len(), (0.0, 0.0), |t| self.element_energy(t, &x), add_pair);
        let ep = self.tip_energy(&x);
        Energies { bending: eb, stretching: es, potential: ep, total: eb + es + ep }
    }

    /// Energy terms and the gradient with respect to q (written into `grad`).
    pub fn energy_gradient(&self, q: &[f64], grad: &mut [f64]) -> Energies {
        self.assemble(q, grad, None, HessianKind::Exact, None)
    }

    /// Energy, gradient and Hessian values (in the order of `self.pattern`).
    pub fn energy_gradient_hessian(&self, q: &[f64], grad: &mut [f64], hess: &mut [f64], kind: HessianKind) -> Energies {
        self.assemble(q, grad, Some(hess), kind, None)
    }

    /// [`Model::energy_gradient_hessian`] with the stretching geometric term built from the
    /// given per-triangle stresses (the mixed Newton tangent, docs/model.md §5).
    pub fn energy_gradient_hessian_mixed(
        &self,
        q: &[f64],
        grad: &mut [f64],
        hess: &mut [f64],
        kind: HessianKind,
        stress: &[[[f64; 2]; 2]],
    ) -> Energies {
        assert_eq!(stress.len(), self.sheet.mesh.triangles.len());
        self.assemble(q, grad, Some(hess), kind, Some(stress))
    }

    /// Each triangle's stretching stress at q.
    pub fn stresses(&self, q: &[f64]) -> Vec<[[f64; 2]; 2]> {
        let x = self.sheet.positions(q);
        (0..self.sheet.mesh.triangles.len())
            .into_par_iter()
            .map(|t| {
                let own = self.sheet.mesh.triangles[t].map(|i| x[i]);
                stretch::stress_at(self.stretch_params(t), &self.sheet.stretch[t].beta, self.metric(t), &own)
            })
            .collect()
    }

    /// Each triangle's stress of the strain linearised at q along the step d (reduced
    /// coordinates): the mixed Newton's stress update.
    pub fn linearized_stresses(&self, q: &[f64], d: &[f64]) -> Vec<[[f64; 2]; 2]> {
        let x = self.sheet.positions(q);
        let qd: Vec<f64> = q.iter().zip(d).map(|(a, b)| a + b).collect();
        let xd = self.sheet.positions(&qd);
        let dx: Vec<Vec3> = xd.iter().zip(&x).map(|(a, b)| crate::vec3::sub(*a, *b)).collect();
        (0..self.sheet.mesh.triangles.len())
            .into_par_iter()
            .map(|t| {
                let tri = self.sheet.mesh.triangles[t];
                let own = tri.map(|i| x[i]);
                let dr = tri.map(|i| dx[i]);
                stretch::linearized_stress(self.stretch_params(t), &self.sheet.stretch[t].beta, self.metric(t), &own, &dr)
            })
            .collect()
    }

    /// Hessian as a faer sparse matrix (both triangles stored).
    pub fn hessian(&self, q: &[f64], kind: HessianKind) -> faer::sparse::SparseColMat<usize, f64> {
        let mut g = vec![0.0; self.n_dofs()];
        let mut h = vec![0.0; self.pattern.nnz()];
        self.energy_gradient_hessian(q, &mut g, &mut h, kind);
        self.pattern.matrix(h)
    }

    fn assemble(
        &self,
        q: &[f64],
        grad: &mut [f64],
        hess: Option<&mut [f64]>,
        kind: HessianKind,
        geo_stress: Option<&[[[f64; 2]; 2]]>,
    ) -> Energies {
        assert_eq!(grad.len(), self.n_dofs());
        let x = self.sheet.positions(q);
        grad.iter_mut().for_each(|g| *g = 0.0);
        let want_h = hess.is_some();
        let hess_slice = hess.map(|h| {
            assert_eq!(h.len(), self.pattern.nnz());
            h.iter_mut().for_each(|v| *v = 0.0);
            SyncSlice::new(h)
        });
        let grad_slice = SyncSlice::new(grad);
        // Element energies land in a per-element buffer and are summed by `sum_chunks` in
        // element order, as in `energies`: no scheduling-dependent reduction. Each node
        // partition evaluates the elements touching its nodes in element order and writes only
        // its own gradient entries and Hessian columns (assembly.rs), so every entry sums its
        // contributions in element order too, whatever the partition or thread count.
        let n_tri = self.sheet.mesh.triangles.len();
        let mut element_energies = vec![0.0; 2 * n_tri];
        let energy_slice = SyncSlice::new(&mut element_energies);
        self.pattern.partitions.par_iter().for_each(|part| {
            for &t in &part.elements {
                let t = t as usize;
                // SAFETY (both branches): partitions own disjoint node ranges, so they write
                // disjoint gradient entries and Hessian columns; element t's energy slots 2t and
                // 2t + 1 are written by the one partition that owns its first node.
                let (eb, es) = if want_h {
                    let out = self.element(t, &x, kind, geo_stress.map(|s| &s[t]));
                    unsafe {
                        self.pattern.scatter(&self.sheet, t, &part.nodes, &out.grad, Some(&out.hess), &grad_slice, hess_slice.as_ref())
                    };
                    (out.bending, out.stretching)
                } else {
                    let (eb, es, g) = self.element_gradient(t, &x);
                    unsafe { self.pattern.scatter(&self.sheet, t, &part.nodes, &g, None, &grad_slice, None) };
                    (eb, es)
                };
                if part.owns_element(&self.sheet, t) {
                    unsafe {
                        energy_slice.add(2 * t, eb);
                        energy_slice.add(2 * t + 1, es);
                    }
                }
            }
        });
        let (eb, es) = crate::parallel::sum_chunks(n_tri, (0.0, 0.0), |t| (element_energies[2 * t], element_energies[2 * t + 1]), add_pair);
        let mut total = Energies { bending: eb, stretching: es, ..Default::default() };
        if let Some(load) = self.load.as_ref().filter(|l| l.strength > 0.0) {
            let mut node_energies = vec![0.0; x.len()];
            let node_slice = SyncSlice::new(&mut node_energies);
            (0..x.len()).into_par_iter().for_each(|i| {
                let (e, g, h) = tip::evaluate(load, self.sheet.lumped_area[i], x[i], kind == HessianKind::Projected);
                // SAFETY: each node writes only its own gradient entries, diagonal block and
                // energy slot.
                unsafe {
                    self.pattern.scatter_node(&self.sheet, i, g, want_h.then_some(&h), &grad_slice, hess_slice.as_ref());
                    node_slice.add(i, e);
                }
            });
            total.potential = crate::parallel::sum_f64(x.len(), |i| node_energies[i]);
        }
        total.total = total.bending + total.stretching + total.potential;
        total
    }

    /// Per-triangle energy densities, strain and curvature (docs/model.md §7).
    pub fn triangle_fields(&self, q: &[f64]) -> TriangleFields {
        let x = self.sheet.positions(q);
        let mut out = TriangleFields::default();
        for t in 0..self.sheet.mesh.triangles.len() {
            let (eb, es) = self.element_energy(t, &x);
            let area = self.sheet.stretch[t].area;
            out.bending_density.push(eb / area);
            out.stretching_density.push(es / area);
            let (own, opp) = self.own_and_opposite(t, &x);
            let e = stretch::green_strain(&self.sheet.stretch[t].beta, self.metric(t), &own);
            out.strain.push([e[0][0], e[0][1], e[1][1]]);
            let c = bend::curvature(&self.sheet.bend[t].fit, &own, &opp);
            out.curvature.push(c);
        }
        out
    }

    /// Reduced-gradient norm relative to the natural scale κ/X (= 1 in our units): the
    /// Euclidean norm of ∂E/∂q.
    pub fn gradient_norm(grad: &[f64]) -> f64 {
        grad.iter().map(|g| g * g).sum::<f64>().sqrt()
    }
}
