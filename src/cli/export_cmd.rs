//! `ridgesim export`: the ridge as a Surface Evolver datafile ([`crate::io::evolver`]).

use super::{CliError, RidgeArgs, input, write_file};
use crate::config::Ridge;
use crate::io::vtu::{VtuError, read_vtu};
use std::path::{Path, PathBuf};

/// Options of `ridgesim export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Write the Surface Evolver datafile FILE.fe: the identical triangulation, the mirror-plane
    /// constraints, linear_elastic stretching and star_perp_sq_mean_curvature bending.
    #[arg(long, value_name = "FILE.fe")]
    pub evolver: PathBuf,
    /// Start state: the positions of a .vtu written by ridgesim for the same ridge options
    /// (same mesh; default: the sharp fold).
    #[arg(long, value_name = "STATE.vtu")]
    pub state: Option<PathBuf>,
    /// Start from relax's default start (the sharp fold with the flanks displaced outward)
    /// instead of the sharp fold.
    #[arg(long, conflicts_with = "state")]
    pub outward: bool,
}

/// Tolerance on material coordinates and on the distance of a state's node to its mirror planes.
const STATE_TOLERANCE: f64 = 1e-9;

/// The reduced coordinates of the state in `path`, checked against the ridge's mesh: same
/// points, triangles and material coordinates, constrained nodes on their planes. Every
/// mismatch is bad input naming `state`; a file that exists but cannot be read is an I/O failure.
fn read_state(path: &Path, ridge: &Ridge) -> Result<Vec<f64>, CliError> {
    let name = path.display();
    super::settle_input(path);
    let vtu = read_vtu(path).map_err(|e| match &e {
        VtuError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound => e.into(),
        _ => input("state", e.to_string()),
    })?;
    let sheet = ridge.model.sheet();
    let bad = |msg: String| input("state", format!("{name}: {msg}"));
    if vtu.points.len() != sheet.n_nodes() || vtu.triangles != sheet.mesh.triangles {
        return Err(bad(format!(
            "{} points and {} triangles, but the ridge's mesh (these ridge options) has {} nodes and {} triangles, or other triangles",
            vtu.points.len(),
            vtu.triangles.len(),
            sheet.n_nodes(),
            sheet.mesh.triangles.len()
        )));
    }
    let material = vtu.point_array("material").filter(|a| a.components == 2 && a.values.len() == 2 * sheet.n_nodes());
    let Some(material) = material else {
        return Err(bad("no 2-component point field 'material' with one entry per point".into()));
    };
    for (i, (m, p)) in material.values.chunks_exact(2).zip(&sheet.mesh.material).enumerate() {
        if !((m[0] - p[0]).abs() <= STATE_TOLERANCE && (m[1] - p[1]).abs() <= STATE_TOLERANCE) {
            return Err(bad(format!("material coordinates of point {i} differ from the ridge's mesh (other ridge options?)")));
        }
    }
    for (i, r) in vtu.points.iter().enumerate() {
        if !r.iter().all(|c| c.is_finite()) {
            return Err(bad(format!("point {i} is not finite")));
        }
        for &p in &sheet.node_planes[i] {
            let d = sheet.planes[p].signed_distance(*r);
            if d.abs() > STATE_TOLERANCE {
                return Err(bad(format!("point {i} lies {d:.3e} off its mirror plane {}", p + 1)));
            }
        }
    }
    Ok(sheet.reduce(&vtu.points))
}

/// Build the ridge, take the start state, write the datafile.
pub fn run(a: ExportArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    if a.evolver.file_name().is_none() {
        return Err(input("evolver", format!("{}: not a file name", a.evolver.display())));
    }
    let ridge = config.build()?;
    let (q, start) = match &a.state {
        Some(path) => (read_state(path, &ridge)?, format!("the state in {}", path.display())),
        None if a.outward => (ridge.rest_guess(), "the outward start".to_string()),
        None => (vec![0.0; ridge.model.n_dofs()], "the sharp fold".to_string()),
    };
    let text = crate::io::evolver::evolver_datafile(&ridge, &q);
    write_file(&a.evolver, &text)?;
    let sheet = ridge.model.sheet();
    println!(
        "ridgesim {} — wrote {}: {} vertices, {} facets, {} mirror-plane constraints, at {start}",
        super::VERSION,
        a.evolver.display(),
        sheet.n_nodes(),
        sheet.mesh.triangles.len(),
        sheet.planes.len()
    );
    Ok(())
}
