//! Pictures of a sheet for papers and slides: an orthographic 3-D view of the triangles of a
//! .vtu state, flat-shaded by a cell field, optionally with the sheet's mirror images (the
//! cube-edge view of the paper's Figure 2).
//!
//! The picture is drawn with a painter's algorithm: every triangle (of the sheet and of its
//! images) is projected along the view direction, sorted by the depth of its centroid and
//! painted from the farthest to the nearest. Each triangle's colour is a viridis-like colour map
//! of its cell value (or of log10 |value| with [`RenderOptions::log`]) times a two-sided Lambert
//! factor from its normal. PNG or SVG is chosen by the output file's extension. There is no text
//! (no fonts are needed): the colour map runs from dark violet (lowest) to yellow (highest) over
//! the range stated in [`RenderOptions::log`].

use crate::error::InputError;
use crate::geometry::{RidgeGeometry, SheetEdge};
use crate::io::vtu::VtuMesh;
use crate::vec3::{Vec3, cross, dot, normalize, scale, sub};
use std::path::Path;

/// The smallest and largest picture side accepted, in pixels.
pub const SIZE_RANGE: (u32, u32) = (64, 8192);

/// How many decades below its maximum a log-scale colour map reaches (lower values saturate).
pub const LOG_DECADES: f64 = 6.0;

/// The default view direction: the cube-edge view, looking down the bisector of the ridge's
/// flanks (−z: the fold's flanks slope down from the ridge-line at z = 0) tilted a little
/// along the ridge (x) and across it (y), so both flanks and the sag of the ridge are seen.
pub const DEFAULT_VIEW: [f64; 3] = [0.25, 0.45, -1.0];

/// What to draw and how.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// The cell field that colours the triangles (a vector field is shown by its Euclidean
    /// norm); `None`: one colour, shading only.
    pub field: Option<String>,
    /// Colour by log10 |value| over at most [`LOG_DECADES`] decades below the largest (zero
    /// values take the lowest colour); otherwise linearly from the smallest to the largest value.
    pub log: bool,
    /// Draw the mirror images too (needs the geometry passed to [`render`]).
    pub mirror: bool,
    /// Picture width in pixels ([`SIZE_RANGE`]).
    pub width: u32,
    /// Picture height in pixels ([`SIZE_RANGE`]).
    pub height: u32,
    /// View direction (from the eye into the scene); need not be unit length, must not be zero.
    /// The ridge-line (x) is kept horizontal on the picture unless the view looks along it.
    pub view: [f64; 3],
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { field: None, log: false, mirror: false, width: 1200, height: 900, view: DEFAULT_VIEW }
    }
}

/// The picture format, from the file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// A PNG bitmap (`.png`).
    Png,
    /// An SVG vector picture (`.svg`).
    Svg,
}

impl ImageFormat {
    /// The format of `path` by its extension (case-insensitive), or an error naming `out`.
    pub fn from_path(path: &Path) -> Result<ImageFormat, InputError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("svg") => Ok(ImageFormat::Svg),
            _ => Err(InputError::new("out", format!("{}: the picture must end in .png or .svg", path.display()))),
        }
    }
}

impl RenderOptions {
    /// Check the options against the file: sizes in [`SIZE_RANGE`], a non-zero finite view, the
    /// field present in the cell data (the error lists those there are).
    pub fn validate(&self, vtu: &VtuMesh) -> Result<(), InputError> {
        let (lo, hi) = SIZE_RANGE;
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if !(lo..=hi).contains(&v) {
                return Err(InputError::new(name, format!("got {v}, allowed {lo} ≤ {name} ≤ {hi}")));
            }
        }
        if self.view.iter().any(|c| !c.is_finite()) || dot(self.view, self.view) == 0.0 {
            return Err(InputError::new("view", format!("got {:?}, must be a finite non-zero direction", self.view)));
        }
        if let Some(name) = &self.field {
            match vtu.cell_array(name) {
                None => {
                    let names: Vec<&str> = vtu.cell_data.iter().map(|a| a.name.as_str()).collect();
                    return Err(InputError::new(
                        "field",
                        format!(
                            "no cell field '{name}' in the file; available: {}",
                            if names.is_empty() { "none".into() } else { names.join(", ") }
                        ),
                    ));
                }
                Some(a) if a.components == 0 || a.values.len() != a.components * vtu.triangles.len() => {
                    return Err(InputError::new("field", format!("cell field '{name}' does not have one value per triangle")));
                }
                Some(_) => {}
            }
        }
        Ok(())
    }
}

/// The images of the sheet drawn with `mirror`: the sheet itself, then its reflection across
/// each of the four mirror planes once (A–C+, A–C−, B–C+, B–C−, in [`SheetEdge::ALL`] order):
/// the two planes through each vertex line. At a 90° dihedral these are the four neighbouring
/// cube edges that meet the ridge at its two vertices: five edges of the cube in all.
pub fn mirror_images(points: &[Vec3], geometry: &RidgeGeometry) -> Vec<Vec<Vec3>> {
    let mut images = vec![points.to_vec()];
    for edge in SheetEdge::ALL {
        let plane = geometry.mirror_plane(edge);
        images.push(points.iter().map(|&p| plane.reflect(p)).collect());
    }
    images
}

/// A viridis-like colour map: t in [0, 1] → RGB in [0, 1].
pub fn viridis(t: f64) -> [f64; 3] {
    // RGB stops of the colour map; 0.318 is a colour, not 1/π.
    #[allow(clippy::approx_constant)]
    const STOPS: [[f64; 3]; 9] = [
        [0.267, 0.005, 0.329],
        [0.283, 0.141, 0.458],
        [0.254, 0.265, 0.530],
        [0.207, 0.372, 0.553],
        [0.164, 0.471, 0.558],
        [0.128, 0.567, 0.551],
        [0.135, 0.659, 0.518],
        [0.478, 0.821, 0.318],
        [0.993, 0.906, 0.144],
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])]
}

/// Each triangle's position on the colour map, in [0, 1] (0.6 everywhere without a field).
fn colour_positions(vtu: &VtuMesh, options: &RenderOptions) -> Vec<f64> {
    let n = vtu.triangles.len();
    let Some(array) = options.field.as_ref().and_then(|f| vtu.cell_array(f)) else {
        return vec![0.6; n];
    };
    let k = array.components.max(1);
    let raw: Vec<f64> =
        array.values.chunks(k).take(n).map(|c| if k == 1 { c[0] } else { c.iter().map(|v| v * v).sum::<f64>().sqrt() }).collect();
    let values: Vec<f64> = if options.log {
        let top = raw.iter().filter(|v| v.is_finite() && **v != 0.0).map(|v| v.abs().log10()).fold(f64::NEG_INFINITY, f64::max);
        raw.iter().map(|v| if v.is_finite() && *v != 0.0 { v.abs().log10().max(top - LOG_DECADES) } else { f64::NAN }).collect()
    } else {
        raw
    };
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    values
        .iter()
        .map(|&v| if !v.is_finite() || !(hi > lo) { if v.is_finite() { 0.5 } else { 0.0 } } else { (v - lo) / (hi - lo) })
        .collect()
}

/// One triangle ready to paint: screen corners (pixels), depth, RGB colour.
struct Painted {
    corners: [(f64, f64); 3],
    depth: f64,
    rgb: [u8; 3],
}

/// Draw `vtu` (its points and triangles, coloured by `options.field`) into `path`, PNG or SVG by
/// the extension, written atomically. With `options.mirror` and a geometry, the images of
/// [`mirror_images`] are drawn as well (without a geometry `mirror` is ignored). The scene is
/// scaled to fill the picture with a 4% margin, keeping its aspect. Errors: bad options or
/// extension (input), the drawing or encoding (computation), writing the file (I/O).
pub fn render(vtu: &VtuMesh, mirrors: Option<&RidgeGeometry>, options: &RenderOptions, path: &Path) -> Result<(), crate::Error> {
    options.validate(vtu)?;
    let format = ImageFormat::from_path(path)?;
    if vtu.triangles.is_empty() {
        return Err(InputError::new("state", "the file has no triangles to draw").into());
    }
    if let Some(bad) = vtu.triangles.iter().flatten().find(|&&i| i >= vtu.points.len()) {
        return Err(InputError::new("state", format!("a triangle names point {bad}, there are {}", vtu.points.len())).into());
    }
    let images = match (options.mirror, mirrors) {
        (true, Some(g)) => mirror_images(&vtu.points, g),
        _ => vec![vtu.points.clone()],
    };
    // Camera: forward f, right r (the x axis projected onto the picture plane), up u = r × f.
    let f = normalize(options.view);
    let mut r = sub([1.0, 0.0, 0.0], scale(f[0], f));
    if dot(r, r) < 1e-6 {
        r = sub([0.0, 1.0, 0.0], scale(f[1], f));
    }
    let r = normalize(r);
    let u = cross(r, f);
    // Light from the upper left, in front of the picture plane, so that the flanks differ.
    let light =
        normalize([-0.6 * f[0] + 0.6 * u[0] - 0.5 * r[0], -0.6 * f[1] + 0.6 * u[1] - 0.5 * r[1], -0.6 * f[2] + 0.6 * u[2] - 0.5 * r[2]]);
    let t = colour_positions(vtu, options);

    let mut tris = Vec::with_capacity(images.len() * vtu.triangles.len());
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for pts in &images {
        for (k, tri) in vtu.triangles.iter().enumerate() {
            let p = tri.map(|i| pts[i]);
            if p.iter().flatten().any(|c| !c.is_finite()) {
                continue;
            }
            let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let nn = dot(n, n).sqrt();
            let lambert = if nn > 0.0 { dot(n, light).abs() / nn } else { 0.0 };
            let shade = 0.3 + 0.7 * lambert;
            let c = viridis(t[k]);
            let rgb = c.map(|v| (255.0 * (v * shade).clamp(0.0, 1.0)).round() as u8);
            let corners = p.map(|q| (dot(q, r), dot(q, u)));
            for &(x, y) in &corners {
                (xmin, xmax, ymin, ymax) = (xmin.min(x), xmax.max(x), ymin.min(y), ymax.max(y));
            }
            let depth = (dot(p[0], f) + dot(p[1], f) + dot(p[2], f)) / 3.0;
            tris.push(Painted { corners, depth, rgb });
        }
    }
    if tris.is_empty() {
        return Err(InputError::new("state", "no triangle has finite positions").into());
    }
    // Fit the scene into the picture.
    let (w, h) = (options.width as f64, options.height as f64);
    let margin = 0.04 * w.min(h);
    let span = ((xmax - xmin) / (w - 2.0 * margin)).max((ymax - ymin) / (h - 2.0 * margin)).max(1e-300);
    let (cx, cy) = (0.5 * (xmin + xmax), 0.5 * (ymin + ymax));
    for t in &mut tris {
        t.corners = t.corners.map(|(x, y)| (0.5 * w + (x - cx) / span, 0.5 * h - (y - cy) / span));
    }
    // Painter's algorithm: farthest first (depth grows along the view direction).
    tris.sort_by(|a, b| b.depth.total_cmp(&a.depth));

    let failed = |e: String| crate::Error::Failed(format!("rendering {}: {e}", path.display()));
    let bytes = match format {
        ImageFormat::Png => {
            let mut buf = vec![0u8; 3 * options.width as usize * options.height as usize];
            {
                let backend = plotters::prelude::BitMapBackend::with_buffer(&mut buf, (options.width, options.height));
                paint(backend, &tris).map_err(failed)?;
            }
            encode_png(&buf, options.width, options.height).map_err(failed)?
        }
        ImageFormat::Svg => {
            let mut text = String::new();
            {
                let backend = plotters::prelude::SVGBackend::with_string(&mut text, (options.width, options.height));
                paint(backend, &tris).map_err(failed)?;
            }
            text.into_bytes()
        }
    };
    crate::io::write_atomic(path, &bytes).map_err(|e| crate::Error::io(path, e))
}

/// PNG bytes of an RGB8 buffer of `width` × `height` pixels (what plotters' bitmap backend
/// paints into): the renderer's and the report figures' one encoder.
pub(crate) fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, String> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out).write_image(rgb, width, height, image::ColorType::Rgb8).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Paint the sorted triangles on a white background: each filled, and outlined in its own
/// colour so that no seams show between neighbours.
fn paint<B: plotters::prelude::DrawingBackend>(backend: B, tris: &[Painted]) -> Result<(), String> {
    use plotters::prelude::*;
    let area = backend.into_drawing_area();
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    for t in tris {
        let pts: Vec<(i32, i32)> = t.corners.iter().map(|&(x, y)| (x.round() as i32, y.round() as i32)).collect();
        let colour = RGBColor(t.rgb[0], t.rgb[1], t.rgb[2]);
        area.draw(&Polygon::new(pts.clone(), colour.filled())).map_err(|e| e.to_string())?;
        let mut ring = pts;
        ring.push(ring[0]);
        area.draw(&PathElement::new(ring, colour.stroke_width(1))).map_err(|e| e.to_string())?;
    }
    area.present().map_err(|e| e.to_string())
}
