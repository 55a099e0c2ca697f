//! `ridgesim render`: a 3-D picture (PNG or SVG) of a .vtu state shaded by a cell field,
//! optionally with its mirror images (library: [`crate::render`]).

use super::CliError;
use crate::error::InputError;
use crate::geometry::RidgeGeometry;
use crate::io::state::provenance;
use crate::io::vtu::{VtuError, read_vtu};
use crate::render::{DEFAULT_VIEW, ImageFormat, RenderOptions, render};
use std::path::PathBuf;

/// Options of `ridgesim render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The .vtu state to draw (any triangle .vtu; `--mirror` needs one that ridgesim wrote).
    pub state: PathBuf,
    /// The picture: FILE.png or FILE.svg (the extension picks the format).
    #[arg(long)]
    pub out: PathBuf,
    /// The cell field that colours the triangles (e.g. bending_density, energy_density); a
    /// vector field is shown by its norm. Default: one colour, shading only.
    #[arg(long)]
    pub field: Option<String>,
    /// Colour by log10 |value|, over at most 6 decades below the largest.
    #[arg(long)]
    pub log: bool,
    /// Draw the sheet's reflections across its four mirror planes too (the cube-edge view);
    /// needs the ridge configuration the file records.
    #[arg(long)]
    pub mirror: bool,
    /// Picture width in pixels, 64 ≤ width ≤ 8192.
    #[arg(long, default_value_t = 1200, allow_hyphen_values = true)]
    pub width: i64,
    /// Picture height in pixels, 64 ≤ height ≤ 8192.
    #[arg(long, default_value_t = 900, allow_hyphen_values = true)]
    pub height: i64,
    /// View direction X,Y,Z (from the eye into the scene). Default: the cube-edge view down
    /// the flanks' bisector, 0.25,0.45,-1.
    #[arg(long, value_delimiter = ',', num_args = 1, allow_hyphen_values = true)]
    pub view: Option<Vec<f64>>,
}

fn size(field: &str, v: i64) -> Result<u32, InputError> {
    let (lo, hi) = crate::render::SIZE_RANGE;
    if v >= lo as i64 && v <= hi as i64 {
        Ok(v as u32)
    } else {
        Err(InputError::new(field, format!("got {v}, allowed {lo} ≤ {field} ≤ {hi}")))
    }
}

/// Validate the options and the file, draw the picture, say where it went.
pub fn run(a: RenderArgs) -> Result<(), CliError> {
    // Options that need no file first.
    ImageFormat::from_path(&a.out)?;
    let (width, height) = (size("width", a.width)?, size("height", a.height)?);
    let view = match &a.view {
        None => DEFAULT_VIEW,
        Some(v) if v.len() == 3 => [v[0], v[1], v[2]],
        Some(v) => return Err(InputError::new("view", format!("got {} numbers, need X,Y,Z", v.len())).into()),
    };
    let options = RenderOptions { field: a.field.clone(), log: a.log, mirror: a.mirror, width, height, view };
    let name = a.state.display().to_string();
    super::settle_input(&a.state);
    let vtu = read_vtu(&a.state).map_err(|e| -> CliError {
        match &e {
            VtuError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound => e.into(),
            _ => InputError::new("state", e.to_string()).into(),
        }
    })?;
    options.validate(&vtu)?;
    let geometry = if a.mirror {
        let config = provenance(&vtu).map_err(|e| InputError::new("mirror", format!("{name}: {e}")))?.ok_or_else(|| {
            InputError::new("mirror", format!("{name} records no ridgesim configuration, so its mirror planes are unknown"))
        })?;
        Some(RidgeGeometry::new(config.dihedral_deg, config.flanks).map_err(|e| InputError::new("mirror", format!("{name}: {e}")))?)
    } else {
        None
    };
    render(&vtu, geometry.as_ref(), &options, &a.out)?;
    let images = if geometry.is_some() { "the sheet and its 4 mirror images" } else { "the sheet" };
    println!(
        "ridgesim {} — render: {images}, {} triangles each, {}×{} → {}",
        super::VERSION,
        vtu.triangles.len(),
        width,
        height,
        a.out.display()
    );
    Ok(())
}
