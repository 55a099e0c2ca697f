//! A thin cylindrical shell compressed axially (issue 12 item 3; docs/model.md "The cylinder",
//! §8): its buckling strain found as for the ridge — equilibria continued step by step on the
//! prebuckled branch, the inertia of the exact Hessian's LDLᵀ factorisation deciding stability,
//! the threshold refined by bisection — and compared with the classical
//! γ_cl = h/(R√(3(1−ν²))) of [`crate::theory::Cylinder`].
//!
//! **Geometry.** Material coordinates (s, z): s = Rφ the arc length, 0 ≤ s ≤ S = RΘ, and the
//! axial 0 ≤ z ≤ L. The stress-free reference state is the rolled sector
//! r = (R cos(s/R), R sin(s/R), z), made the shell reference of the energy (metric and
//! curvature, [`Reference::from_configuration`]), so its energy is zero. The sector is cut off by
//! two mirror planes through the axis, at azimuth 0 and Θ (a sheet has no periodic boundary;
//! a mode cos(jπs/S) of the sector is a mode of the whole cylinder with circumferential wave
//! number n = jπ/Θ). The ends are the planes z = 0 and z = L(1 − ε): the end displacement
//! δ = εL is prescribed by moving the second plane ([`Model::move_plane`]), and ε is the axial
//! strain. Three kinds of end ([`Ends`]): mirror planes (symmetric: the prebuckling state is
//! uniform, the cleanest check of the classical value), clamped and simply supported.
//!
//! **Mesh.** A structured triangulation of the rectangle, every cell split along the same
//! diagonal ([`Triangulation::Diagonal`]): all nodes alike. Across each mirror edge the bending
//! stencil's ghost is the mirror image of the node that completes the parallelogram, so every
//! stencil is an interior one and the uniform state is an equilibrium of the discrete problem
//! too. (Meshes with two kinds of node — alternating diagonals, or a centre node per cell — are
//! mirror symmetric, but the six-point fit lets their two kinds of node offset against each
//! other and fake part of a smooth mode's curvature: they buckle 12–15% low at every
//! resolution; they are kept as options to show it.) The spacing is the shortest of ℓ, L and
//! S = RΘ over the resolution N, ℓ = π√(Rh)/(12(1−ν²))^{1/4} the classical half-wavelength, and
//! never below 0.3h (docs/model.md §3).
//!
//! **Threshold.** ε is raised in steps of `step`·γ_cl; at each, Newton with the exact Hessian
//! (no shift, no line search, so that it stays on the branch past a bifurcation) from the
//! previous equilibrium scaled to the new end position; the state is stable when the exact
//! Hessian's LDLᵀ factorisation has no negative pivot. The first unstable step (or one where the
//! branch cannot be continued: a limit point) brackets the threshold with the last stable one,
//! and bisection on ε narrows the bracket to `tolerance` (or until Newton no longer converges
//! cleanly, right next to the singular point, where the ~1e-5 h departures of the discrete
//! prebuckling state from axisymmetry decide which way it goes). The critical strain is where
//! the lowest eigenvalue (linear in ε there) crosses zero between the bracket's ends. The
//! buckling mode is the lowest eigenvector at the last stable state (mass metric), its radial
//! component projected on the modes the boundaries admit to name its wave numbers.

use crate::energy::{Energies, HessianKind, Material, Model, Reference};
use crate::error::InputError;
use crate::geometry::Plane;
use crate::mesh::Mesh;
use crate::modes::{EigenMethod, Metric, ModeSettings, lowest_modes};
use crate::sheet::Sheet;
use crate::solve::ldlt::{Inertia, LdltError, SparseLdlt};
use crate::theory::Cylinder;
use crate::vec3::{Vec3, add, dot, scale};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::time::Instant;

/// Default length and arc length of the sector, in classical half-wavelengths ℓ.
pub const DEFAULT_HALF_WAVES: f64 = 2.0;
/// Default resolution: mesh cells per classical half-wavelength.
pub const DEFAULT_RESOLUTION: u32 = 8;
/// The spacing floor of docs/model.md §3, in units of h.
pub const MIN_SPACING_OVER_H: f64 = 0.3;
/// Largest mesh accepted (nodes).
pub const MAX_NODES: usize = 400_000;
/// Newton iterations allowed to continue the branch to a new strain (it needs 1–3 while the
/// branch exists; a solve that needs more has left it, or is too near the threshold to tell).
pub const BRANCH_ITERATIONS: usize = 8;
/// Index of the moving end plane z = L(1 − ε) among the sheet's planes.
const MOVING_END: usize = 3;

/// How the two ends of the cylinder are held. In every case the axial displacement of each end
/// is prescribed (z = 0 and z = L(1 − ε)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Ends {
    /// Mirror planes: radial and azimuthal displacement free, slope zero (a plane of symmetry).
    /// The prebuckling state is uniform (free Poisson expansion).
    Symmetric,
    /// Mirror planes and the radial displacement held at zero (each end node in the plane
    /// tangent to the cylinder): slope zero, azimuthal displacement free.
    Clamped,
    /// Radial displacement zero, no mirror ghost across the end (the bending stencil continues
    /// flat, moment-free): rotation free, azimuthal displacement free.
    SimplySupported,
}

impl Ends {
    /// The name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Ends::Symmetric => "symmetric",
            Ends::Clamped => "clamped",
            Ends::SimplySupported => "simply-supported",
        }
    }
    /// What the ends hold, in words (recorded in the summary).
    pub fn description(self) -> &'static str {
        match self {
            Ends::Symmetric => {
                "ends on mirror planes z = 0 and z = L(1 - eps): axial displacement prescribed, radial and azimuthal \
                 displacement free, slope zero (a plane of symmetry; uniform prebuckling state)"
            }
            Ends::Clamped => {
                "ends on mirror planes z = 0 and z = L(1 - eps) and each end node in the plane tangent to the reference \
                 cylinder: axial displacement prescribed, radial displacement zero, slope zero, azimuthal displacement free"
            }
            Ends::SimplySupported => {
                "end nodes held in the planes z = 0 and z = L(1 - eps) and tangent to the reference cylinder, no mirror \
                 ghost across the end (moment-free): axial displacement prescribed, radial displacement zero, rotation \
                 free, azimuthal displacement free"
            }
        }
    }
    /// The axial basis of the radial mode shape: cos(mπz/L) for mirror ends, sin(mπz/L) where
    /// the radial displacement vanishes at the ends.
    fn axial_basis(self, m: usize, z: f64, length: f64) -> f64 {
        let a = m as f64 * PI * z / length;
        if self == Ends::Symmetric { a.cos() } else { a.sin() }
    }
}

impl std::str::FromStr for Ends {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "symmetric" => Ok(Ends::Symmetric),
            "clamped" => Ok(Ends::Clamped),
            "simply-supported" => Ok(Ends::SimplySupported),
            _ => Err(InputError::new("ends", format!("got '{s}', allowed: symmetric, clamped, simply-supported"))),
        }
    }
}

/// A cylinder run: geometry, material, ends, mesh and the load schedule. Lengths in units of X
/// (the ridge length; any length unit works, the results scale), energies in κ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CylinderConfig {
    /// Radius R of the reference cylinder, X.
    pub radius: f64,
    /// Length L, X (None: [`DEFAULT_HALF_WAVES`] classical half-wavelengths).
    pub length: Option<f64>,
    /// Opening angle Θ of the sector between the two mirror planes, degrees (None: the angle
    /// whose arc RΘ is [`DEFAULT_HALF_WAVES`] classical half-wavelengths).
    pub sector_deg: Option<f64>,
    /// Thickness aspect ratio λ (Yh = 1/λ², κ = 1; h = √(12(1−ν²)) λ).
    pub lambda: f64,
    /// Poisson ratio of the stretching energy.
    pub nu: f64,
    /// Poisson ratio of the bending energy.
    pub nu_b: f64,
    /// How the ends are held.
    pub ends: Ends,
    /// Mesh cells per classical half-wavelength ℓ.
    pub resolution: u32,
    /// Strain step of the load schedule, in units of the classical strain γ_cl.
    pub step: f64,
    /// Largest strain tried, in units of γ_cl (None: 3, or twice the Donnell strain of this
    /// sector and length where that is more — a short cylinder buckles above γ_cl).
    pub max_strain: Option<f64>,
    /// Relative precision of the critical strain (bisection stops when the bracket is narrower).
    pub tolerance: f64,
    /// How the mesh cells are split.
    #[serde(default)]
    pub triangulation: Triangulation,
}

impl Default for CylinderConfig {
    fn default() -> Self {
        CylinderConfig::with_radius_over_h(50.0, 1e-3)
    }
}

impl CylinderConfig {
    /// The defaults for the cylinder of R/h = `radius_over_h` at thickness λ = `lambda`.
    pub fn with_radius_over_h(radius_over_h: f64, lambda: f64) -> CylinderConfig {
        let nu = 1.0 / 3.0;
        CylinderConfig {
            radius: radius_over_h * crate::mesh::thickness(lambda, nu),
            length: None,
            sector_deg: None,
            lambda,
            nu,
            nu_b: 0.0,
            ends: Ends::Symmetric,
            resolution: DEFAULT_RESOLUTION,
            step: 0.1,
            max_strain: None,
            tolerance: 1e-3,
            triangulation: Triangulation::default(),
        }
    }

    /// Thickness h = √(12(1−ν²)) λ, X.
    pub fn thickness(&self) -> f64 {
        crate::mesh::thickness(self.lambda, self.nu)
    }
    /// The classical numbers of this cylinder (docs/model.md §8).
    pub fn theory(&self) -> Cylinder {
        Cylinder::new(self.radius, self.thickness(), self.nu)
    }
    /// Length L, X.
    pub fn length(&self) -> f64 {
        self.length.unwrap_or(DEFAULT_HALF_WAVES * self.theory().half_wavelength)
    }
    /// Opening angle Θ of the sector, radians.
    pub fn sector(&self) -> f64 {
        self.sector_deg.map_or(DEFAULT_HALF_WAVES * self.theory().half_wavelength / self.radius, f64::to_radians)
    }
    /// Cells (azimuthal, axial) of the mesh: `resolution` cells per classical half-wavelength ℓ,
    /// or per the length or arc where that is shorter (a short cylinder's mode spans its length).
    pub fn cells(&self) -> [usize; 2] {
        let shortest = self.theory().half_wavelength.min(self.length()).min(self.radius * self.sector());
        let spacing = shortest / self.resolution.max(1) as f64;
        let cells = |extent: f64| ((extent / spacing).round() as usize).max(2);
        [cells(self.radius * self.sector()), cells(self.length())]
    }
    /// Mesh spacing (azimuthal arc, axial), X.
    pub fn spacing(&self) -> [f64; 2] {
        let [ns, nz] = self.cells();
        [self.radius * self.sector() / ns as f64, self.length() / nz as f64]
    }
    /// The shortest mesh edge, X (a criss-cross cell's half diagonal, else the smaller spacing).
    pub fn shortest_edge(&self) -> f64 {
        let [ds, dz] = self.spacing();
        match self.triangulation {
            Triangulation::CrissCross => ds.min(dz).min(0.5 * ds.hypot(dz)),
            _ => ds.min(dz),
        }
    }
    /// Largest strain tried, in units of γ_cl.
    pub fn max_strain(&self) -> f64 {
        self.max_strain.unwrap_or_else(|| {
            let donnell = donnell_strain(self.lambda, self.radius, self.length(), self.radius * self.sector()).0;
            (2.0 * donnell / self.theory().classical_strain).max(3.0)
        })
    }
    /// The same configuration with the defaulted length, sector and largest strain filled in.
    pub fn resolved(&self) -> CylinderConfig {
        CylinderConfig {
            length: Some(self.length()),
            sector_deg: Some(self.sector().to_degrees()),
            max_strain: Some(self.max_strain()),
            ..*self
        }
    }

    /// Check every field, naming it (as the CLI spells it) and what is allowed.
    pub fn validate(&self) -> Result<(), InputError> {
        crate::error::in_range("lambda", self.lambda, 1e-8, 0.1)?;
        Material::new(self.lambda, self.nu, self.nu_b)?;
        crate::error::positive("radius", self.radius)?;
        let h = self.thickness();
        let ratio = self.radius / h;
        if !(10.0..=1e5).contains(&ratio) {
            return Err(InputError::new(
                "radius",
                format!("got {}, R/h = {ratio:.4} with h = {h:.4e}; allowed 10 ≤ R/h ≤ 1e5 (a thin shell)", self.radius),
            ));
        }
        let ell = self.theory().half_wavelength;
        if let Some(l) = self.length {
            crate::error::positive("length", l)?;
            if !(0.1..=200.0).contains(&(l / ell)) {
                return Err(InputError::new(
                    "length",
                    format!("got {l}, {:.4} classical half-wavelengths ℓ = {ell:.4e}; allowed 0.1 ℓ ≤ length ≤ 200 ℓ", l / ell),
                ));
            }
        }
        if let Some(t) = self.sector_deg {
            if !(t.is_finite() && t > 0.0 && t <= 120.0) {
                return Err(InputError::new("sector-deg", format!("got {t}, allowed 0 < sector-deg ≤ 120")));
            }
            let arc = self.radius * t.to_radians();
            if arc < 0.1 * ell {
                return Err(InputError::new(
                    "sector-deg",
                    format!("got {t}: an arc of {arc:.4e}, under 0.1 classical half-wavelengths ℓ = {ell:.4e}"),
                ));
            }
        } else if self.sector().to_degrees() > 120.0 {
            return Err(InputError::new("sector-deg", "the default sector (arc of two half-wavelengths) is over 120°; give --sector-deg"));
        }
        if !(2..=64).contains(&self.resolution) {
            return Err(InputError::new(
                "resolution",
                format!("got {}, allowed 2 ≤ resolution ≤ 64 (cells per half-wavelength)", self.resolution),
            ));
        }
        let shortest = self.shortest_edge();
        if shortest < MIN_SPACING_OVER_H * h {
            return Err(InputError::new(
                "resolution",
                format!(
                    "got {}: shortest edge {shortest:.3e} = {:.3} h, below the floor {MIN_SPACING_OVER_H} h (docs/model.md §3)",
                    self.resolution,
                    shortest / h
                ),
            ));
        }
        let [ns, nz] = self.cells();
        let nodes = (ns + 1) * (nz + 1) + if self.triangulation == Triangulation::CrissCross { ns * nz } else { 0 };
        if nodes > MAX_NODES {
            return Err(InputError::new(
                "resolution",
                format!("got {}: the mesh would have {nodes} nodes ({ns} × {nz} cells), more than {MAX_NODES}", self.resolution),
            ));
        }
        if !(self.step.is_finite() && self.step > 0.0 && self.step <= 1.0) {
            return Err(InputError::new("step", format!("got {}, allowed 0 < step ≤ 1 (units of the classical strain)", self.step)));
        }
        if let Some(m) = self.max_strain
            && !(m.is_finite() && m > self.step && m <= 100.0)
        {
            return Err(InputError::new("max-strain", format!("got {m}, allowed step < max-strain ≤ 100 (units of the classical strain)")));
        }
        crate::error::in_range("tolerance", self.tolerance, 1e-8, 0.1)?;
        Ok(())
    }
}

/// The structured mesh of the sector and its node grid.
#[derive(Clone, Debug)]
pub struct CylinderMesh {
    /// Material mesh in (s, z).
    pub mesh: Mesh,
    /// Cells (azimuthal, axial).
    pub cells: [usize; 2],
    /// Arc length S = RΘ and length L.
    pub extent: [f64; 2],
}

impl CylinderMesh {
    /// The node at grid point (i, j): i along the arc, j along the axis.
    pub fn node(&self, i: usize, j: usize) -> usize {
        j * (self.cells[0] + 1) + i
    }
}

/// How the cells of the structured mesh are split into triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Triangulation {
    /// Every cell split along the diagonal from (i+1, j) to (i, j+1): all nodes alike (one node
    /// per cell). The default; the mirror ghosts complete the parallelogram, so every stencil is
    /// an interior one.
    #[default]
    Diagonal,
    /// Diagonals alternating from cell to cell (two kinds of node). Not for results: the
    /// six-point fit then lets the two kinds of node offset radially against each other, which
    /// fakes part of a smooth mode's curvature and lowers its bending energy by ~25%; buckling
    /// comes ~12–15% below the classical strain at every resolution.
    UnionJack,
    /// Four triangles per cell around a node at its centre (two kinds of node). Not for
    /// results, for the same reason as [`Triangulation::UnionJack`].
    CrissCross,
}

impl Triangulation {
    /// The name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Triangulation::Diagonal => "diagonal",
            Triangulation::UnionJack => "union-jack",
            Triangulation::CrissCross => "criss-cross",
        }
    }
}

/// The rectangle [0, S] × [0, L] in `cells` cells, triangulated by `pattern` (triangles
/// counter-clockwise). The grid nodes come first, row by row (see [`CylinderMesh::node`]); a
/// criss-cross mesh appends one node per cell centre. No six-point fit is singular in any of
/// the three (no conic through its six points; the condition numbers are in the summary).
pub fn cylinder_mesh(extent: [f64; 2], cells: [usize; 2], pattern: Triangulation) -> CylinderMesh {
    let [ns, nz] = cells;
    let mut material = Vec::with_capacity((ns + 1) * (nz + 1));
    for j in 0..=nz {
        for i in 0..=ns {
            material.push([extent[0] * i as f64 / ns as f64, extent[1] * j as f64 / nz as f64]);
        }
    }
    let id = |i: usize, j: usize| j * (ns + 1) + i;
    let mut triangles = Vec::with_capacity(4 * ns * nz);
    for j in 0..nz {
        for i in 0..ns {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            match pattern {
                Triangulation::CrissCross => {
                    let e = material.len();
                    material.push([extent[0] * (i as f64 + 0.5) / ns as f64, extent[1] * (j as f64 + 0.5) / nz as f64]);
                    triangles.extend([[a, b, e], [b, c, e], [c, d, e], [d, a, e]]);
                }
                Triangulation::UnionJack if (i + j) % 2 == 0 => triangles.extend([[a, b, c], [a, c, d]]),
                _ => triangles.extend([[a, b, d], [b, c, d]]),
            }
        }
    }
    CylinderMesh { mesh: Mesh { material, triangles }, cells, extent }
}

/// The reference (rolled) position of material point (s, z).
fn rolled(radius: f64, p: [f64; 2]) -> Vec3 {
    let phi = p[0] / radius;
    [radius * phi.cos(), radius * phi.sin(), p[1]]
}

/// The cylinder as a model: sheet with its planes, the rolled reference state (energy zero) and
/// the mesh grid. Planes: 0 azimuth 0, 1 azimuth Θ, 2 the end z = 0, 3 the moving end, then (for
/// clamped and simply supported ends) one tangent plane per end node.
pub struct CylinderModel {
    /// The energy, with the rolled reference state.
    pub model: Model,
    /// The mesh and its grid.
    pub grid: CylinderMesh,
    /// The configuration (length and sector resolved).
    pub config: CylinderConfig,
    /// The reference positions.
    pub reference: Vec<Vec3>,
    /// The strain ε the moving end is at.
    pub strain: f64,
}

impl CylinderModel {
    /// Build the cylinder of `config` (validated first) at zero strain.
    pub fn new(config: &CylinderConfig) -> Result<CylinderModel, crate::Error> {
        config.validate()?;
        let config = config.resolved();
        let (radius, length, theta) = (config.radius, config.length(), config.sector());
        let grid = cylinder_mesh([radius * theta, length], config.cells(), config.triangulation);
        let [ns, nz] = grid.cells;
        let reference: Vec<Vec3> = grid.mesh.material.iter().map(|&p| rolled(radius, p)).collect();
        let mut planes = vec![
            Plane { point: [0.0; 3], normal: [0.0, 1.0, 0.0] },
            Plane { point: [0.0; 3], normal: [-theta.sin(), theta.cos(), 0.0] },
            Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] },
            Plane { point: [0.0, 0.0, length], normal: [0.0, 0.0, 1.0] },
        ];
        // Grid position of each node (cell centres of a criss-cross mesh: none).
        let on_grid = (ns + 1) * (nz + 1);
        let ij = |n: usize| if n < on_grid { (n % (ns + 1), n / (ns + 1)) } else { (usize::MAX, usize::MAX) };
        let end_plane = |j: usize| {
            if j == 0 {
                Some(2)
            } else if j == nz {
                Some(MOVING_END)
            } else {
                None
            }
        };
        // Tangent planes (radial displacement zero) of the end nodes, for clamped and simply
        // supported ends.
        let mut tangent = vec![None; reference.len()];
        if config.ends != Ends::Symmetric {
            for (n, r) in reference.iter().enumerate() {
                if end_plane(ij(n).1).is_some() {
                    let normal = [r[0] / radius, r[1] / radius, 0.0];
                    tangent[n] = Some(planes.len());
                    planes.push(Plane { point: *r, normal });
                }
            }
        }
        let mirror_ends = config.ends != Ends::SimplySupported;
        let edge_plane = |a: usize, b: usize| {
            let ((ia, ja), (ib, jb)) = (ij(a), ij(b));
            if ia == 0 && ib == 0 {
                Some(0)
            } else if ia == ns && ib == ns {
                Some(1)
            } else if ja == jb && mirror_ends {
                end_plane(ja)
            } else {
                None
            }
        };
        let node_planes = |n: usize| {
            let mut p: Vec<usize> = tangent[n].into_iter().collect();
            if !mirror_ends && let Some(e) = end_plane(ij(n).1) {
                p.push(e);
            }
            p
        };
        // Across a mirror edge (a, b), the node whose mirror image completes the parallelogram
        // a + b − own: for the diagonal mesh the neighbour the mesh would have if it went on
        // uniformly, so that every boundary stencil is an interior one (for the symmetric
        // meshes it is `own` itself).
        let material = &grid.mesh.material;
        let [ds, dz] = [grid.extent[0] / ns as f64, grid.extent[1] / nz as f64];
        let diagonal = config.triangulation == Triangulation::Diagonal;
        let ghost = |own: usize, a: usize, b: usize| {
            if !diagonal {
                return own;
            }
            let (pa, pb, po) = (material[a], material[b], material[own]);
            let target = [pa[0] + pb[0] - po[0], pa[1] + pb[1] - po[1]];
            // Its mirror image across the edge line (a vertical or a horizontal grid line).
            let image = if pa[0] == pb[0] { [2.0 * pa[0] - target[0], target[1]] } else { [target[0], 2.0 * pa[1] - target[1]] };
            let (i, j) = ((image[0] / ds).round(), (image[1] / dz).round());
            let on = (0.0..=ns as f64).contains(&i) && (0.0..=nz as f64).contains(&j);
            let node = if on { grid.node(i as usize, j as usize) } else { own };
            let m = material[node];
            if (m[0] - image[0]).abs() < 1e-9 * ds && (m[1] - image[1]).abs() < 1e-9 * dz { node } else { own }
        };
        let sheet = Sheet::with_node_planes(grid.mesh.clone(), reference.clone(), planes, &edge_plane, &node_planes, &ghost)?;
        let mut model = Model::new(sheet, Material::new(config.lambda, config.nu, config.nu_b)?);
        model.reference = Some(Reference::from_configuration(model.sheet(), &reference));
        Ok(CylinderModel { model, grid, config, reference, strain: 0.0 })
    }

    /// Move the end to strain ε: the plane z = L(1 − ε).
    pub fn set_strain(&mut self, strain: f64) {
        self.model.move_plane(MOVING_END, [0.0, 0.0, self.config.length() * (1.0 - strain)]);
        self.strain = strain;
    }

    /// The reduced state nearest to positions `x` (on the current planes).
    pub fn reduce(&self, x: &[Vec3]) -> Vec<f64> {
        self.model.sheet().reduce(x)
    }

    /// Positions `x` at strain `from` carried to strain `to`: axially scaled to the new end,
    /// radially by the Poisson expansion (1 + ν ε).
    pub fn carry(&self, x: &[Vec3], from: f64, to: f64) -> Vec<Vec3> {
        let axial = (1.0 - to) / (1.0 - from);
        let radial = (1.0 + self.config.nu * to) / (1.0 + self.config.nu * from);
        x.iter().map(|p| [p[0] * radial, p[1] * radial, p[2] * axial]).collect()
    }

    /// How far positions `x` are from axisymmetric: the rms over the nodes of the radius's
    /// deviation from the mean radius of its ring (grid row of equal z), over h. Zero on the
    /// prebuckling branch of symmetric ends (to round-off), small for the others; a buckled or
    /// buckling state has it of order the mode amplitude.
    pub fn ring_deviation(&self, x: &[Vec3]) -> f64 {
        let [ns, nz] = self.grid.cells;
        let mut sum = 0.0;
        for j in 0..=nz {
            let rho: Vec<f64> = (0..=ns).map(|i| x[self.grid.node(i, j)]).map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt()).collect();
            let mean = rho.iter().sum::<f64>() / rho.len() as f64;
            sum += rho.iter().map(|r| (r - mean).powi(2)).sum::<f64>();
        }
        (sum / ((ns + 1) * (nz + 1)) as f64).sqrt() / self.config.thickness()
    }

    /// Area-weighted mean Green strain (hoop ε_ss, axial ε_zz) relative to the reference, at q.
    pub fn membrane_strain(&self, q: &[f64]) -> [f64; 2] {
        let f = self.model.triangle_fields(q);
        let sheet = self.model.sheet();
        let area: f64 = sheet.stretch.iter().map(|s| s.area).sum();
        let mean = |c: usize| f.strain.iter().zip(&sheet.stretch).map(|(e, s)| e[c] * s.area).sum::<f64>() / area;
        [mean(0), mean(2)]
    }
}

/// One equilibrium on the prebuckled branch.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BranchPoint {
    /// Axial strain ε = δ/L.
    pub strain: f64,
    /// ε/γ_cl.
    pub strain_over_classical: f64,
    /// `step` on the schedule or `bisect` in the refinement.
    pub stage: String,
    /// Energy terms, κ.
    pub energies: Energies,
    /// Negative pivots of the exact Hessian's LDLᵀ (None: the factorisation broke down, an
    /// exactly singular pivot; or the branch was not reached).
    pub negative_eigenvalues: Option<usize>,
    /// Lowest eigenvalue of the exact Hessian, plain metric, κ/X² (None when not computed).
    pub lowest_eigenvalue: Option<f64>,
    /// Certified stable: converged and no negative (or zero) pivot.
    pub stable: bool,
    /// Newton converged on the branch.
    pub converged: bool,
    /// [`CylinderModel::ring_deviation`]: rms departure from axisymmetry, units of h.
    pub ring_deviation: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Reduced gradient norm, κ/X.
    pub gradient_norm: f64,
    /// Wall time of the solve, seconds.
    pub seconds: f64,
    /// Positions (for the next continuation).
    #[serde(skip)]
    pub x: Vec<Vec3>,
}

impl BranchPoint {
    /// The CSV header of [`BranchPoint::csv_row`].
    pub const CSV_HEADER: &'static str = "strain,strain_over_classical,stage,energy_bending,energy_stretching,energy_total,negative_eigenvalues,lowest_eigenvalue,stable,converged,ring_deviation,iterations,gradient_norm,seconds";
    /// One CSV row.
    pub fn csv_row(&self) -> String {
        let opt = |v: Option<String>| v.unwrap_or_default();
        format!(
            "{:.10e},{:.8},{},{:.10e},{:.10e},{:.10e},{},{},{},{},{:.3e},{},{:.3e},{:.4}",
            self.strain,
            self.strain_over_classical,
            self.stage,
            self.energies.bending,
            self.energies.stretching,
            self.energies.elastic(),
            opt(self.negative_eigenvalues.map(|n| n.to_string())),
            opt(self.lowest_eigenvalue.map(|v| format!("{v:.6e}"))),
            self.stable,
            self.converged,
            self.ring_deviation,
            self.iterations,
            self.gradient_norm,
            self.seconds
        )
    }
}

/// Newton on the branch: exact Hessian, no shift, full steps (capped at a quarter spacing).
struct BranchSolver {
    ldlt: SparseLdlt,
    g: Vec<f64>,
    h: Vec<f64>,
    par: faer::Par,
    /// Largest step component, X.
    max_step: f64,
    /// Steps below this (X) mean converged.
    step_tolerance: f64,
    /// The Newton decrement below ENERGY_ROUNDOFF × this energy means converged.
    energy_scale: f64,
}

enum Solved {
    /// Converged, with the inertia of the exact Hessian there (None: breakdown).
    Converged { q: Vec<f64>, energies: Energies, inertia: Option<Inertia>, iterations: usize, gradient_norm: f64 },
    /// Not converged within the iterations allowed: the branch is lost.
    Lost { q: Vec<f64>, energies: Energies, iterations: usize, gradient_norm: f64 },
}

impl BranchSolver {
    fn new(model: &Model, spacing: f64, energy_scale: f64, threads: usize) -> Result<BranchSolver, crate::Error> {
        let ldlt = crate::solve::ordering::analyse(model).map_err(|e| crate::Error::Failed(e.to_string()))?;
        let n = model.n_dofs();
        let par = if threads <= 1 || n < crate::modes::SEQUENTIAL_BELOW { faer::Par::Seq } else { faer::Par::rayon(threads) };
        Ok(BranchSolver {
            ldlt,
            g: vec![0.0; n],
            h: vec![0.0; model.pattern().nnz()],
            par,
            max_step: 0.25 * spacing,
            step_tolerance: 1e-9 * spacing,
            energy_scale,
        })
    }

    fn solve(&mut self, model: &Model, mut q: Vec<f64>) -> Result<Solved, crate::Error> {
        for iteration in 0..=BRANCH_ITERATIONS {
            let energies = model.energy_gradient_hessian(&q, &mut self.g, &mut self.h, HessianKind::Exact);
            let gradient_norm = Model::gradient_norm(&self.g);
            if !energies.total.is_finite() {
                return Ok(Solved::Lost { q, energies, iterations: iteration, gradient_norm });
            }
            let a = model.pattern().matrix_ref(&self.h);
            let inertia = match self.ldlt.factorize(a, 0.0, self.par) {
                Ok(i) => Some(i),
                Err(LdltError::Breakdown(_)) => {
                    // Exactly singular (at the threshold itself): solve with a tiny shift.
                    let scale = crate::solve::newton::diagonal_scale(model, &self.h);
                    self.ldlt.factorize(a, 1e-12 * scale, self.par).map_err(|e| crate::Error::Failed(e.to_string()))?;
                    None
                }
                Err(e) => return Err(crate::Error::Failed(e.to_string())),
            };
            let mut d: Vec<f64> = self.g.iter().map(|x| -x).collect();
            self.ldlt.solve_in_place(&mut d, self.par);
            let largest = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let decrement = -0.5 * crate::solve::dot(&self.g, &d);
            if largest <= self.step_tolerance || decrement.abs() <= 0.1 * crate::solve::ENERGY_ROUNDOFF * self.energy_scale {
                return Ok(Solved::Converged { q, energies, inertia, iterations: iteration, gradient_norm });
            }
            if iteration == BRANCH_ITERATIONS || !largest.is_finite() {
                return Ok(Solved::Lost { q, energies, iterations: iteration, gradient_norm });
            }
            let cap = if largest > self.max_step { self.max_step / largest } else { 1.0 };
            for (qi, di) in q.iter_mut().zip(&d) {
                *qi += cap * di;
            }
        }
        unreachable!("the loop returns at its last iteration")
    }
}

/// A mode at the threshold, named by its wave numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CylinderMode {
    /// Eigenvalue of the exact Hessian, mass metric (H v = ω M v), κ/X⁴.
    pub eigenvalue: f64,
    /// m: axial half-waves (radial displacement ∝ cos(mπz/L) for symmetric ends, sin(mπz/L) for
    /// the others).
    pub axial_half_waves: usize,
    /// j: azimuthal half-waves across the sector (∝ cos(jπs/S); 0 = axisymmetric).
    pub azimuthal_half_waves: usize,
    /// n = jπ/Θ: the circumferential wave number of the same mode on the whole cylinder.
    pub circumferential_waves: f64,
    /// Axial half-wavelength L/m over the classical ℓ (None for m = 0).
    pub axial_half_wavelength_over_classical: Option<f64>,
    /// Fraction of Σ a w² (w the radial displacement) in that one (m, j) term.
    pub purity: f64,
    /// Fraction of the mode's Σ a |u|² that is radial.
    pub radial_fraction: f64,
}

/// Name a mode `v` (reduced coordinates) at positions `x` by its dominant (m, j).
pub fn classify_mode(cm: &CylinderModel, x: &[Vec3], v: &[f64], eigenvalue: f64) -> CylinderMode {
    let sheet = cm.model.sheet();
    let [ns, nz] = cm.grid.cells;
    let [arc, length] = cm.grid.extent;
    let mut w = vec![0.0; sheet.n_nodes()];
    let (mut total, mut radial) = (0.0, 0.0);
    for (n, wn) in w.iter_mut().enumerate() {
        let o = sheet.dof_offset[n];
        let u = (0..sheet.dof_count[n] as usize).fold([0.0; 3], |acc, c| add(acc, scale(v[o + c], sheet.basis[n][c])));
        let rho = (x[n][0] * x[n][0] + x[n][1] * x[n][1]).sqrt();
        *wn = dot(u, [x[n][0] / rho, x[n][1] / rho, 0.0]);
        total += sheet.lumped_area[n] * dot(u, u);
        radial += sheet.lumped_area[n] * *wn * *wn;
    }
    let first_m = if cm.config.ends == Ends::Symmetric { 0 } else { 1 };
    let mut best = (0, 0, 0.0);
    for m in first_m..=nz / 2 {
        for j in 0..=ns / 2 {
            let (mut num, mut den) = (0.0, 0.0);
            for (n, &wn) in w.iter().enumerate() {
                let [s, z] = sheet.mesh.material[n];
                let f = cm.config.ends.axial_basis(m, z, length) * (j as f64 * PI * s / arc).cos();
                num += sheet.lumped_area[n] * wn * f;
                den += sheet.lumped_area[n] * f * f;
            }
            let p = if den > 0.0 && radial > 0.0 { num * num / (den * radial) } else { 0.0 };
            if p > best.2 {
                best = (m, j, p);
            }
        }
    }
    let (m, j, purity) = best;
    CylinderMode {
        eigenvalue,
        axial_half_waves: m,
        azimuthal_half_waves: j,
        circumferential_waves: j as f64 * PI / cm.config.sector(),
        axial_half_wavelength_over_classical: (m > 0).then(|| length / m as f64 / cm.config.theory().half_wavelength),
        purity,
        radial_fraction: if total > 0.0 { radial / total } else { 0.0 },
    }
}

/// The linear (Donnell) critical strain of the modes cos(mπz/L)·cos(jπs/S) the sector and length
/// admit, over a uniform prebuckling state: min over m ≥ 1, j ≥ 0 of
/// λ²k⁴/k_z² + k_z²/(R²k⁴), k_z = mπ/L, k_s = jπ/S, k² = k_z² + k_s². Exact (to O(h/R)) for
/// symmetric ends; its minimum over all wave numbers is γ_cl = 2λ/R; for L below ℓ it is the
/// axisymmetric (Timoshenko) value of m = 1. Returns (strain, m, j).
pub fn donnell_strain(lambda: f64, radius: f64, length: f64, arc: f64) -> (f64, usize, usize) {
    let kc = 1.0 / (lambda * radius).sqrt();
    let m_max = ((4.0 * kc * length / PI).ceil() as usize).max(2);
    let j_max = ((4.0 * kc * arc / PI).ceil() as usize).max(1);
    let mut best = (f64::INFINITY, 0, 0);
    for m in 1..=m_max {
        for j in 0..=j_max {
            let kz = m as f64 * PI / length;
            let ks = j as f64 * PI / arc;
            let k2 = kz * kz + ks * ks;
            let e = lambda * lambda * k2 * k2 / (kz * kz) + kz * kz / (radius * radius * k2 * k2);
            if e < best.0 {
                best = (e, m, j);
            }
        }
    }
    best
}

/// How the ends and sides are held, in words.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundaryConditions {
    /// The kind of end.
    pub ends: Ends,
    /// What that means.
    pub ends_description: String,
    /// The two sides of the sector.
    pub sides: String,
}

/// The mesh of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CylinderMeshInfo {
    /// Nodes.
    pub nodes: usize,
    /// Triangles.
    pub triangles: usize,
    /// Reduced degrees of freedom.
    pub dofs: usize,
    /// Cells (azimuthal, axial).
    pub cells: [usize; 2],
    /// Spacing (azimuthal arc, axial), X.
    pub spacing: [f64; 2],
    /// The shortest edge over h.
    pub spacing_over_h: f64,
    /// Classical half-wavelength over the larger spacing.
    pub cells_per_half_wavelength: f64,
    /// Worst condition number of the six-point bending fits.
    pub worst_fit_condition: f64,
    /// How the cells are split.
    pub triangulation: Triangulation,
}

/// The summary of `ridgesim cylinder` (`summary.json`). Lengths in X, energies in κ, strains
/// dimensionless (compression positive for ε, Green strains signed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CylinderSummary {
    /// The ridgesim version that made it.
    pub ridgesim_version: String,
    /// The full configuration (length and sector resolved).
    pub config: CylinderConfig,
    /// How the ends and sides are held.
    pub boundary_conditions: BoundaryConditions,
    /// R, X.
    pub radius: f64,
    /// h = √(12(1−ν²)) λ, X.
    pub thickness_h: f64,
    /// R/h.
    pub radius_over_thickness: f64,
    /// L, X.
    pub length: f64,
    /// Θ, degrees.
    pub sector_deg: f64,
    /// S = RΘ, X.
    pub arc_length: f64,
    /// Classical half-wavelength ℓ = π√(Rh)/(12(1−ν²))^{1/4}, X.
    pub half_wavelength: f64,
    /// L/ℓ.
    pub length_over_half_wavelength: f64,
    /// S/ℓ.
    pub arc_over_half_wavelength: f64,
    /// The mesh.
    pub mesh: CylinderMeshInfo,
    /// γ_cl = h/(R√(3(1−ν²))).
    pub classical_strain: f64,
    /// The critical strain ε = δ/L: where the lowest eigenvalue of the exact Hessian on the
    /// prebuckling branch crosses zero, interpolated linearly between the last stable and the
    /// first unstable state.
    pub critical_strain: f64,
    /// critical_strain / classical_strain.
    pub ratio: f64,
    /// The last stable ε found (the bottom of the bracket; the state written and analysed).
    pub last_stable_strain: f64,
    /// The first unstable ε found (the top of the bracket).
    pub first_unstable_strain: f64,
    /// Linear Donnell strain of the modes this sector and length admit ([`donnell_strain`]).
    pub donnell_strain: f64,
    /// Its (m, j).
    pub donnell_mode: [usize; 2],
    /// critical_strain / donnell_strain.
    pub ratio_to_donnell: f64,
    /// Mean Green strain (hoop ε_ss, axial ε_zz) at the threshold.
    pub membrane_strain: [f64; 2],
    /// Energy terms at the threshold, κ.
    pub energy: Energies,
    /// The softening mode at the threshold (the lowest eigenvector).
    pub mode: CylinderMode,
    /// The lowest modes at the threshold, ascending.
    pub modes: Vec<CylinderMode>,
    /// The classical numbers (docs/model.md §8).
    pub theory: Cylinder,
    /// Equilibria solved.
    pub solves: usize,
    /// Newton iterations over all of them.
    pub newton_iterations: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// The load path's table, beside the summary.
    pub path_file: String,
    /// The state at the threshold, beside the summary.
    pub state_file: String,
}

/// A finished run: the summary, the path and the model at the threshold state.
pub struct CylinderRun {
    /// The summary.
    pub summary: CylinderSummary,
    /// Every equilibrium solved, in order.
    pub path: Vec<BranchPoint>,
    /// The model, its end at the critical strain.
    pub cylinder: CylinderModel,
    /// The threshold state (reduced coordinates of `cylinder`).
    pub q: Vec<f64>,
    /// The lowest mode vectors there (reduced coordinates).
    pub mode_vectors: Vec<Vec<f64>>,
}

/// How many of the lowest modes are named at the threshold.
pub const MODES_AT_THRESHOLD: usize = 4;

/// Run the cylinder of `config`: step the strain, find the threshold, name the mode. `threads`
/// for the linear algebra; `on_point` sees every equilibrium as it is solved.
pub fn run(config: &CylinderConfig, threads: usize, on_point: &mut dyn FnMut(&BranchPoint)) -> Result<CylinderRun, crate::Error> {
    let start = Instant::now();
    let mut cm = CylinderModel::new(config)?;
    let config = cm.config;
    let theory = config.theory();
    let classical = theory.classical_strain;
    let spacing = config.spacing();
    let area = cm.grid.extent[0] * cm.grid.extent[1];
    let energy_scale = 0.5 * cm.model.material.young() * classical * classical * area;
    let mut solver = BranchSolver::new(&cm.model, spacing[0].min(spacing[1]), energy_scale, threads)?;
    let mut eigen_ldlt = crate::solve::ordering::analyse(&cm.model).map_err(|e| crate::Error::Failed(e.to_string()))?;
    let mut path: Vec<BranchPoint> = Vec::new();
    let mut iterations = 0;
    let mut solve_at = |cm: &mut CylinderModel, from: &BranchPoint, strain: f64, stage: &str| -> Result<BranchPoint, crate::Error> {
        let t = Instant::now();
        cm.set_strain(strain);
        let x = cm.carry(&from.x, from.strain, strain);
        let q0 = cm.reduce(&x);
        let solved = solver.solve(&cm.model, q0)?;
        let (q, energies, inertia, its, gn, converged) = match solved {
            Solved::Converged { q, energies, inertia, iterations, gradient_norm } => {
                (q, energies, inertia, iterations, gradient_norm, true)
            }
            Solved::Lost { q, energies, iterations, gradient_norm } => (q, energies, None, iterations, gradient_norm, false),
        };
        iterations += its;
        let negative = inertia.map(|i| i.negative);
        let stable = converged && negative == Some(0);
        let x = cm.model.sheet().positions(&q);
        let ring_deviation = cm.ring_deviation(&x);
        let lowest =
            if converged { crate::solve::newton::lowest_eigenvalue_with(&mut eigen_ldlt, &cm.model, &q, solver.par) } else { None };
        Ok(BranchPoint {
            strain,
            strain_over_classical: strain / classical,
            stage: stage.into(),
            energies,
            negative_eigenvalues: negative,
            lowest_eigenvalue: lowest,
            stable,
            converged,
            ring_deviation,
            iterations: its,
            gradient_norm: gn,
            seconds: t.elapsed().as_secs_f64(),
            x,
        })
    };
    let origin = BranchPoint {
        strain: 0.0,
        strain_over_classical: 0.0,
        stage: "reference".into(),
        energies: Energies::default(),
        negative_eigenvalues: None,
        lowest_eigenvalue: None,
        stable: true,
        converged: true,
        ring_deviation: 0.0,
        iterations: 0,
        gradient_norm: 0.0,
        seconds: 0.0,
        x: cm.reference.clone(),
    };
    let rest = solve_at(&mut cm, &origin, 0.0, "reference")?;
    on_point(&rest);
    path.push(rest.clone());
    if !rest.stable {
        return Err(crate::Error::Failed(format!(
            "the reference cylinder is not a certified minimum ({:?} negative eigenvalues, converged {})",
            rest.negative_eigenvalues, rest.converged
        )));
    }
    let mut lo = rest;
    let mut k = 1;
    let mut hi = loop {
        let strain = k as f64 * config.step * classical;
        if strain > config.max_strain() * classical * (1.0 + 1e-12) {
            return Err(crate::Error::Failed(format!(
                "no loss of stability up to ε = {:.4e} ({} γ_cl); raise --max-strain",
                lo.strain,
                config.max_strain()
            )));
        }
        let p = solve_at(&mut cm, &lo, strain, "step")?;
        on_point(&p);
        path.push(p.clone());
        if p.stable {
            lo = p;
            k += 1;
        } else {
            break p;
        }
    };
    if lo.strain == 0.0 {
        return Err(crate::Error::Failed(format!("unstable at the first step ε = {:.4e} already; lower --step", hi.strain)));
    }
    // Bisection, stopped where the branch can no longer be continued cleanly: there the
    // Hessian is nearly singular and the smallest imperfection of the discrete problem (its
    // prebuckling state is axisymmetric only to ~1e-5 h) decides which way Newton goes.
    while hi.strain - lo.strain > config.tolerance * lo.strain {
        let mid = 0.5 * (lo.strain + hi.strain);
        let p = solve_at(&mut cm, &lo, mid, "bisect")?;
        on_point(&p);
        path.push(p.clone());
        // A solve that does not converge is ambiguous next to a converged unstable state (too
        // near the singular point to tell): stop. Next to an unconverged one (the branch ends,
        // as at a limit point) it moves the top of the bracket down.
        if !p.converged && hi.converged {
            break;
        }
        if p.stable {
            lo = p;
        } else {
            hi = p;
        }
    }
    // The threshold: where the lowest eigenvalue, linear in ε near it, crosses zero between the
    // last stable and the first unstable state (the bracket's midpoint when either is missing).
    let critical = match (lo.lowest_eigenvalue, hi.lowest_eigenvalue) {
        (Some(a), Some(b)) if a > 0.0 && b < 0.0 => lo.strain + (hi.strain - lo.strain) * a / (a - b),
        _ => 0.5 * (lo.strain + hi.strain),
    };
    // The threshold state, its modes and their names.
    cm.set_strain(lo.strain);
    let q = cm.reduce(&lo.x);
    let settings = ModeSettings {
        count: MODES_AT_THRESHOLD.min(cm.model.n_dofs().saturating_sub(1)).max(1),
        metric: Metric::Mass,
        method: EigenMethod::ShiftInvert,
        threads,
        ..Default::default()
    };
    let modes = lowest_modes(&cm.model, &q, &settings)?;
    let named: Vec<CylinderMode> = modes.vectors.iter().zip(&modes.eigenvalues).map(|(v, &ev)| classify_mode(&cm, &lo.x, v, ev)).collect();
    let (donnell, dm, dj) = donnell_strain(config.lambda, config.radius, config.length(), cm.grid.extent[0]);
    let sheet = cm.model.sheet();
    let h = config.thickness();
    let summary = CylinderSummary {
        ridgesim_version: crate::VERSION.to_string(),
        config,
        boundary_conditions: BoundaryConditions {
            ends: config.ends,
            ends_description: config.ends.description().into(),
            sides: "mirror planes through the axis at azimuth 0 and at the sector angle: azimuthal displacement zero, \
                    radial and axial free, slope zero (the sector repeats by reflection)"
                .into(),
        },
        radius: config.radius,
        thickness_h: h,
        radius_over_thickness: config.radius / h,
        length: config.length(),
        sector_deg: config.sector().to_degrees(),
        arc_length: cm.grid.extent[0],
        half_wavelength: theory.half_wavelength,
        length_over_half_wavelength: config.length() / theory.half_wavelength,
        arc_over_half_wavelength: cm.grid.extent[0] / theory.half_wavelength,
        mesh: CylinderMeshInfo {
            nodes: sheet.n_nodes(),
            triangles: sheet.mesh.triangles.len(),
            dofs: sheet.n_dofs,
            cells: cm.grid.cells,
            spacing,
            spacing_over_h: config.shortest_edge() / h,
            cells_per_half_wavelength: theory.half_wavelength / spacing[0].max(spacing[1]),
            worst_fit_condition: sheet.worst_fit_condition(),
            triangulation: config.triangulation,
        },
        classical_strain: classical,
        critical_strain: critical,
        ratio: critical / classical,
        last_stable_strain: lo.strain,
        first_unstable_strain: hi.strain,
        donnell_strain: donnell,
        donnell_mode: [dm, dj],
        ratio_to_donnell: critical / donnell,
        membrane_strain: cm.membrane_strain(&q),
        energy: lo.energies,
        mode: named[0].clone(),
        modes: named,
        theory,
        solves: path.len(),
        newton_iterations: iterations,
        seconds: start.elapsed().as_secs_f64(),
        path_file: "path.csv".into(),
        state_file: "cylinder.vtu".into(),
    };
    Ok(CylinderRun { summary, path, cylinder: cm, q, mode_vectors: modes.vectors })
}

/// The summary of the cylinder of `config` ([`run`] with one thread per core, no callback).
pub fn cylinder(config: &CylinderConfig) -> Result<CylinderSummary, crate::Error> {
    Ok(run(config, rayon::current_num_threads(), &mut |_| {})?.summary)
}

/// The path as CSV (header and one row per equilibrium).
pub fn path_csv(path: &[BranchPoint]) -> String {
    let mut s = format!("{}\n", BranchPoint::CSV_HEADER);
    for p in path {
        s += &p.csv_row();
        s.push('\n');
    }
    s
}

/// The threshold state as a .vtu mesh: [`crate::io::state::model_state_vtu`] plus, per named
/// mode k, its radial displacement `mode_k` and 3-D displacement `mode_k_vector`.
pub fn state_vtu(r: &CylinderRun, summary: &impl Serialize) -> crate::io::vtu::VtuMesh {
    let model = &r.cylinder.model;
    let sheet = model.sheet();
    let x = sheet.positions(&r.q);
    let mut vtu = crate::io::state::model_state_vtu(model, &r.q, summary);
    for (k, v) in r.mode_vectors.iter().enumerate() {
        let u: Vec<Vec3> = (0..sheet.n_nodes())
            .map(|n| {
                let o = sheet.dof_offset[n];
                (0..sheet.dof_count[n] as usize).fold([0.0; 3], |acc, c| add(acc, scale(v[o + c], sheet.basis[n][c])))
            })
            .collect();
        let w: Vec<f64> = u
            .iter()
            .zip(&x)
            .map(|(u, p)| {
                let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
                dot(*u, [p[0] / rho, p[1] / rho, 0.0])
            })
            .collect();
        vtu.point_data.push(crate::io::vtu::DataArray { name: format!("mode_{}", k + 1), components: 1, values: w });
        vtu.point_data.push(crate::io::vtu::DataArray {
            name: format!("mode_{}_vector", k + 1),
            components: 3,
            values: u.iter().flatten().copied().collect(),
        });
    }
    vtu
}
