//! The new ridges of a buckling run written before `new_ridges` was in the summary (ridgesim
//! < 0.3): reads DIR/threshold.vtu, DIR/buckled.vtu and DIR/profile_rest.csv of a
//! `ridgesim buckle --out DIR` and prints what the summary's `new_ridges` key would hold
//! (docs/model.md §7), as JSON.
//!
//! ```text
//! cargo run --release --example new_ridges -- DIR
//! ```

use ridgesim::io::vtu::{VtuMesh, read_vtu};
use ridgesim::mesh::Mesh;
use ridgesim::observe::{RidgeProfile, new_ridges};
use std::path::Path;

fn cell(vtu: &VtuMesh, name: &str) -> Vec<f64> {
    vtu.cell_array(name).unwrap_or_else(|| panic!("no cell field {name}")).values.clone()
}

fn curvature(vtu: &VtuMesh) -> Vec<[f64; 3]> {
    cell(vtu, "curvature").chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn main() {
    let dir = std::env::args().nth(1).expect("usage: new_ridges DIR (a `ridgesim buckle --out DIR`)");
    let dir = Path::new(&dir);
    let read = |name: &str| read_vtu(&dir.join(name)).unwrap_or_else(|e| panic!("{e}"));
    let (threshold, buckled) = (read("threshold.vtu"), read("buckled.vtu"));
    let material = threshold.point_array("material").expect("no point field material (not a ridgesim state)");
    let m = material.components;
    let mesh = Mesh { material: material.values.chunks_exact(m).map(|p| [p[0], p[1]]).collect(), triangles: threshold.triangles.clone() };
    // The resting profile's midpoint |C_⊥|, as `buckle` takes it.
    let csv = std::fs::read_to_string(dir.join("profile_rest.csv")).expect("profile_rest.csv");
    let rows: Vec<Vec<f64>> = csv.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let rest = RidgeProfile::new(col(0), col(1), col(2), col(3), 1.0, vec![], vec![]);
    let (_, reference) = rest.near_midpoint();
    let found = new_ridges(&mesh, &cell(&threshold, "area"), &curvature(&threshold), &curvature(&buckled), reference);
    println!("{}", serde_json::to_string_pretty(&found).unwrap());
}
