//! Typed configuration with validation in one place.

use crate::energy::{Material, Model};
use crate::error::InputError;
use crate::geometry::{Flanks, RidgeGeometry};
use crate::mesh::{MeshSpec, RidgeMesh};
use crate::sheet::Sheet;

/// Everything that defines one ridge problem.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RidgeConfig {
    /// Thickness aspect ratio λ = sqrt(κ/(Yh))/X (docs/model.md §1).
    pub lambda: f64,
    /// Dihedral angle π − 2α between the flanks, degrees (90 = cube edge).
    pub dihedral_deg: f64,
    /// Flank length: short (square sheet) or long (kite).
    pub flanks: Flanks,
    /// Mesh resolution knob N ≥ 1 (docs/model.md §3).
    pub resolution: u32,
    /// Poisson ratio of the stretching energy.
    pub nu: f64,
    /// Poisson ratio of the bending energy (the paper's 0).
    pub nu_b: f64,
    /// Finest mesh spacing at the vertices, units of h (docs/model.md §3; default 0.4). Left out
    /// of the JSON at its default, so configurations (and study case hashes) made before it
    /// existed read and hash as before.
    #[serde(default = "default_vertex_floor", skip_serializing_if = "is_default_vertex_floor")]
    pub vertex_floor: f64,
    /// Cells per critical wavelength 2πλ^{2/3} X along the ridge: the resolved-ridge mesh
    /// (docs/model.md §3); absent, the mesh with the fixed along-ridge spacing. Left out of the
    /// JSON when absent, so earlier configurations read and hash as before.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge_cells: Option<u32>,
}

pub(crate) fn default_vertex_floor() -> f64 {
    crate::mesh::DEFAULT_VERTEX_FLOOR
}

fn is_default_vertex_floor(f: &f64) -> bool {
    *f == crate::mesh::DEFAULT_VERTEX_FLOOR
}

impl Default for RidgeConfig {
    /// The cube-edge ridge at λ = 1e-3 (paper's default geometry).
    fn default() -> Self {
        RidgeConfig {
            lambda: 1e-3,
            dihedral_deg: 90.0,
            flanks: Flanks::Short,
            resolution: crate::DEFAULT_RESOLUTION,
            nu: 1.0 / 3.0,
            nu_b: 0.0,
            vertex_floor: crate::mesh::DEFAULT_VERTEX_FLOOR,
            ridge_cells: None,
        }
    }
}

/// The ridge built from a config: mesh bookkeeping, geometry and energy model.
pub struct Ridge {
    /// The configuration it was built from.
    pub config: RidgeConfig,
    /// Mirror planes, vertex lines and the sharp-fold embedding.
    pub geometry: RidgeGeometry,
    /// The graded mesh with its ridge-line and vertex bookkeeping.
    pub mesh: RidgeMesh,
    /// The energy model (sheet, material, optional load and reference state).
    pub model: Model,
}

impl RidgeConfig {
    /// The mesh part of the configuration.
    pub fn mesh_spec(&self) -> MeshSpec {
        MeshSpec {
            lambda: self.lambda,
            nu: self.nu,
            flanks: self.flanks,
            resolution: self.resolution,
            vertex_floor: self.vertex_floor,
            ridge_cells: self.ridge_cells,
        }
    }

    /// Check every field against its allowed range; the error names the field.
    pub fn validate(&self) -> Result<(), InputError> {
        self.mesh_spec().validate()?;
        RidgeGeometry::new(self.dihedral_deg, self.flanks)?;
        Material::new(self.lambda, self.nu, self.nu_b)?;
        Ok(())
    }

    /// Validate, then build geometry, mesh, sheet and energy model.
    pub fn build(&self) -> Result<Ridge, crate::Error> {
        self.validate()?;
        let geometry = RidgeGeometry::new(self.dihedral_deg, self.flanks)?;
        let mesh = self.mesh_spec().build()?;
        let sheet = Sheet::ridge(&mesh, &geometry)?;
        let model = Model::new(sheet, Material::new(self.lambda, self.nu, self.nu_b)?);
        Ok(Ridge { config: *self, geometry, mesh, model })
    }
}

impl Ridge {
    /// Starting guess for the resting ridge: the sharp fold with each flank displaced outward
    /// along its normal by 0.5 λ^{1/3}, ramped in over the ridge width λ^{1/3} from the
    /// ridge-line. At rest the flanks sit displaced outward along their two soft modes
    /// (docs/model.md §5, ~0.05 at λ = 1e-3); from the plain sharp fold the minimiser can fall into a
    /// metastable state with the flanks displaced inward (E ≈ 6% higher at λ = 1e-3).
    pub fn rest_guess(&self) -> Vec<f64> {
        let width = self.config.lambda.cbrt();
        let amplitude = 0.5 * width;
        let sheet = &self.model.sheet();
        let x: Vec<crate::vec3::Vec3> = (0..sheet.n_nodes())
            .map(|i| {
                let v = sheet.mesh.material[i][1];
                if v == 0.0 {
                    return sheet.x0[i];
                }
                let n = self.geometry.flank_normal(if v > 0.0 { 1 } else { -1 });
                let out = if n[2] >= 0.0 { 1.0 } else { -1.0 };
                let ramp = (v.abs() / width).min(1.0);
                crate::vec3::add(sheet.x0[i], crate::vec3::scale(out * amplitude * ramp, n))
            })
            .collect();
        sheet.reduce(&x)
    }
}

impl Ridge {
    /// Reduced coordinates on this ridge's mesh of the configuration `q` of another ridge of the
    /// same geometry (typically a coarser mesh): the displacement from the sharp fold is
    /// interpolated linearly on the other mesh's triangles (material coordinates), then reduced
    /// onto this mesh's constraints. Used for mesh continuation (coarse → fine).
    pub fn interpolate_from(&self, other: &Ridge, q: &[f64]) -> Vec<f64> {
        let src = &other.model.sheet();
        let x_src = src.positions(q);
        let disp: Vec<crate::vec3::Vec3> = x_src.iter().zip(&src.x0).map(|(a, b)| crate::vec3::sub(*a, *b)).collect();
        // Strips between consecutive distinct u-coordinates of the source mesh.
        let mut us: Vec<f64> = src.mesh.material.iter().map(|p| p[0]).collect();
        us.sort_by(f64::total_cmp);
        us.dedup_by(|a, b| (*a - *b).abs() < 1e-15);
        let strip_of = |u: f64| us.partition_point(|&x| x <= u).saturating_sub(1).min(us.len().saturating_sub(2));
        let mut strips: Vec<Vec<usize>> = vec![Vec::new(); us.len()];
        for (t, tri) in src.mesh.triangles.iter().enumerate() {
            let umin = tri.iter().map(|&i| src.mesh.material[i][0]).fold(f64::INFINITY, f64::min);
            strips[strip_of(umin)].push(t);
        }
        let barycentric = |t: usize, p: [f64; 2]| {
            let [a, b, c] = src.mesh.triangles[t].map(|i| src.mesh.material[i]);
            let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
            let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
            [1.0 - l1 - l2, l1, l2]
        };
        let sheet = &self.model.sheet();
        let x: Vec<crate::vec3::Vec3> = sheet
            .mesh
            .material
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let s = strip_of(p[0]);
                // The containing triangle (largest minimum barycentric weight, robust on edges).
                let mut best = (f64::NEG_INFINITY, 0usize, [0.0; 3]);
                for strip in s.saturating_sub(1)..=(s + 1).min(strips.len() - 1) {
                    for &t in &strips[strip] {
                        let l = barycentric(t, p);
                        let m = l[0].min(l[1]).min(l[2]);
                        if m > best.0 {
                            best = (m, t, l);
                        }
                    }
                }
                let tri = src.mesh.triangles[best.1];
                let mut d = [0.0; 3];
                for k in 0..3 {
                    d = crate::vec3::add(d, crate::vec3::scale(best.2[k], disp[tri[k]]));
                }
                crate::vec3::add(sheet.x0[i], d)
            })
            .collect();
        sheet.reduce(&x)
    }
}
