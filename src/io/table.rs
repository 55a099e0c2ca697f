//! CSV tables people can load: every CSV ridgesim writes gets a JSON sidecar `NAME.csv.json`
//! describing it — the ridgesim version, the file's context (ridge configuration: λ,
//! geometry, mesh), the number of rows, and each column's unit and meaning. The CSV itself
//! stays plain (one header line, comma separated, no comments), so `numpy.genfromtxt(...,
//! names=True, delimiter=",")` and `pandas.read_csv` read it unchanged.

use serde::Serialize;
use std::path::Path;

/// One column of a table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Column {
    /// The header name.
    pub name: String,
    /// Its unit in ridgesim's units (X = ridge length, κ = bending modulus); `"1"` for a
    /// dimensionless number, `null` where unknown.
    pub unit: Option<&'static str>,
    /// What it is.
    pub description: Option<&'static str>,
}

/// Unit and meaning of the columns ridgesim writes (path.csv, sweep.csv, modes.csv, profile
/// and bisector CSVs, collapse tables).
fn describe(name: &str) -> (Option<&'static str>, Option<&'static str>) {
    let (u, d) = match name {
        "load_cp" => ("κ X^6", "tip-load strength C_P (docs/model.md §6)"),
        "delta" => ("X", "inward displacement of each vertex Δ = (d₀ − d)/2"),
        "energy_bending" => ("κ", "bending energy E_B"),
        "energy_stretching" => ("κ", "stretching energy E_S"),
        "energy_potential" => ("κ", "tip-load potential E_P"),
        "energy_total" => ("κ", "elastic energy E = E_B + E_S"),
        "lowest_eigenvalue" => ("κ/X^2", "lowest Hessian eigenvalue (plain metric)"),
        "stable" => ("bool", "certified minimum (no negative Hessian eigenvalue)"),
        "ridge_strain_mid" => ("1", "mean ridge-line strain over the middle half of the ridge"),
        "buckled" => ("bool", "past buckling"),
        "midpoint_curvature" => ("1/X", "|C_⊥| near the ridge midpoint (the two segments beside the midpoint pair)"),
        "flank_displacement_plus" | "flank_displacement_minus" => {
            ("X", "mean far-flank (|v| > 0.8c) displacement along the flank's sharp-fold normal, outward positive (C+ / C− side)")
        }
        "iterations" => ("1", "Newton iterations"),
        "solve_seconds" | "eigen_seconds" | "seconds" => ("s", "wall time"),
        "lambda" => ("1", "thickness aspect ratio λ = sqrt(κ/(Yh))/X"),
        "resolution" | "refined_resolution" => ("1", "mesh resolution knob N"),
        "nodes" => ("1", "mesh nodes"),
        "bending_to_stretching" => ("1", "B/S = E_B/E_S"),
        "vertex_distance" => ("X", "vertex distance d = |r_B − r_A|"),
        "inset_a" | "inset_b" => ("X", "vertex inset along its line from the sharp-fold corner"),
        "refined_energy" => ("κ", "energy on the refined mesh"),
        "refinement_change" => ("1", "relative change of the energy on refinement"),
        "index" => ("1", "mode index, ascending eigenvalue"),
        "eigenvalue" => ("κ/X^2 (plain) or κ/X^4 (mass)", "Hessian eigenvalue (metric in summary.json)"),
        "residual" => ("1", "relative eigen-residual"),
        "participation_ratio" => ("1", "localisation: participation ratio of the normal displacement"),
        "centre" | "from_vertex" => ("X", "mode position along the ridge"),
        "ridge_fraction" => ("1", "fraction of the mode on the ridge line"),
        "ridge_sign_changes" => ("1", "sign changes of the mode along the ridge"),
        "amplitude" => ("X", "mode amplitude"),
        "amplitude_stiffness" => ("κ/X^2", "stiffness of the mode amplitude K/C² = eigenvalue / C², C = max |normal displacement|"),
        "state" => ("1", "state index along the load path, ascending Δ"),
        "delta_fraction" => ("1", "Δ/Δ_c, Δ_c the buckling threshold"),
        "sigma_tilde" => ("1", "σ̃ = 1 − Δ/Δ_c"),
        "sigma_tilde_stress" => ("1", "σ̃_σ = 1 − ε̄/ε̄_c, ε̄ the mean ridge-line strain over the middle half"),
        "max_ratio" => ("1", "peak ridge-line |ε_ss|/(h C_⊥) over 0.1 ≤ s ≤ 0.9"),
        "track" => ("1", "mode identity, followed from state to state by maximum overlap"),
        "rank" => ("1", "position of the mode in ascending eigenvalue order at this state"),
        "overlap" => ("1", "overlap with the same track's vector at the previous state (empty: the track starts here)"),
        "plain_rayleigh" => ("κ/X^2", "vᵀHv/vᵀv (the plain eigenvalue in the plain metric)"),
        "mass_rayleigh" => ("κ/X^4", "vᵀHv/vᵀMv (the mass eigenvalue in the mass metric)"),
        "n_eff" => ("1", "N_eff = |v|²/C², the nodes the mode spreads over"),
        "wavelength" => ("X", "2π/k along the ridge-line, k² = ∫w'²/∫w² (empty: the mode hardly moves the ridge-line)"),
        "wavelength_sign_changes" => ("X", "wavelength from the zero crossings along the ridge-line (empty: fewer than two)"),
        "parity" => ("text", "even, odd or mixed under u → −u (the swap of the two vertices)"),
        "parity_value" => ("1", "Σ a w(u,v) w(−u,v) / Σ a w²: +1 even, −1 odd"),
        "parity_across" => ("1", "Σ a w(u,v) w(u,−v) / Σ a w²: parity across the ridge-line"),
        "envelope_length" => ("X", "(∫w²)²/∫w⁴ along the ridge-line"),
        "envelope_rms" => ("X", "RMS width of w² along the ridge-line about its centre"),
        "position_a" => ("X", "distance from vertex A of the centroid of w² on the half s < 1/2 of the ridge-line"),
        "position_b" => ("X", "distance from vertex B of the centroid of w² on the half s > 1/2 of the ridge-line"),
        "envelope_a" => ("X", "(∫w² ds)²/∫w⁴ ds over the half s < 1/2 of the ridge-line (one packet's envelope)"),
        "envelope_b" => ("X", "(∫w² ds)²/∫w⁴ ds over the half s > 1/2 of the ridge-line"),
        "share_a" => ("1", "share of ∫w² ds along the ridge-line on the half s < 1/2"),
        "share_b" => ("1", "share of ∫w² ds along the ridge-line on the half s > 1/2"),
        "s" => ("1", "position along the ridge line, 0 at vertex A to 1 at vertex B (segment midpoints)"),
        "strain_ss" => ("1", "longitudinal strain ε_ss on the ridge line"),
        "curvature_perp" => ("1/X", "transverse curvature C_⊥"),
        "curvature_ss" => ("1/X", "longitudinal curvature C_ss"),
        "ratio_over_h" => ("1", "|ε|/(h C), strain over thickness × curvature"),
        "v" => ("X", "distance across the ridge on the bisector"),
        "scaled_delta" => ("1", "Δ λ^(−2/3)"),
        "v_scaled" => ("1", "v λ^(−1/3)"),
        "curvature_scaled" => ("1", "C_⊥ λ^(1/3)"),
        "strain" => ("1", "axial compression ε = δ/L of the cylinder"),
        "strain_over_classical" => ("1", "ε/γ_cl, γ_cl = h/(R√(3(1−ν²)))"),
        "stage" => ("text", "step (load schedule), bisect (threshold refinement) or reference"),
        "negative_eigenvalues" => ("1", "negative pivots of the exact Hessian's LDLᵀ (empty: breakdown or not converged)"),
        "converged" => ("bool", "Newton converged on the prebuckled branch"),
        "gradient_norm" => ("κ/X", "reduced gradient norm"),
        "ring_deviation" => ("h", "rms departure of the radius from its ring's mean (0 = axisymmetric)"),
        n if n.starts_with("eig_") => ("κ/X^2", "K-th lowest Hessian eigenvalue (plain metric)"),
        _ => return (None, None),
    };
    (Some(u), Some(d))
}

/// The columns of `csv` (from its header line), described.
pub fn columns(csv: &str) -> Vec<Column> {
    let header = csv.lines().next().unwrap_or_default();
    header
        .split(',')
        .filter(|n| !n.is_empty())
        .map(|n| {
            let (unit, description) = describe(n.trim());
            Column { name: n.trim().to_string(), unit, description }
        })
        .collect()
}

/// The sidecar of the table `csv` written as `file_name`, with `context` (typically the
/// ridge configuration and the command's settings).
pub fn sidecar(file_name: &str, csv: &str, context: &impl Serialize) -> serde_json::Value {
    serde_json::json!({
        "file": file_name,
        "ridgesim_version": crate::VERSION,
        "format": "CSV, comma separated, one header line, no comments; empty field = no value",
        "units": "X = ridge length, κ = bending modulus (docs/model.md §1)",
        "rows": csv.lines().count().saturating_sub(1),
        "columns": columns(csv),
        "context": serde_json::to_value(context).unwrap_or_default(),
    })
}

/// Write `csv` to `path` and its sidecar to `path` + `.json`, each atomically (the table first).
pub fn write_csv(path: &Path, csv: &str, context: &impl Serialize) -> std::io::Result<()> {
    super::write_atomic(path, csv.as_bytes())?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut side = path.as_os_str().to_owned();
    side.push(".json");
    let text = serde_json::to_string_pretty(&sidecar(&name, csv, context)).unwrap_or_default();
    super::write_atomic(Path::new(&side), text.as_bytes())
}

/// A numeric CSV table read back (`true`/`false` read as 1/0, empty cells as NaN): the CSVs
/// ridgesim writes, for the report and the re-analysis of finished runs.
#[derive(Clone, Debug, Default)]
pub struct Csv {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of values.
    pub rows: Vec<Vec<f64>>,
}

impl Csv {
    /// Parse CSV text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Csv, crate::Error> {
        let mut lines = text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty());
        let columns: Vec<String> = lines.next().unwrap_or_default().split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            let row: Vec<f64> = line
                .split(',')
                .map(|c| match c.trim() {
                    "" => Ok(f64::NAN),
                    "true" => Ok(1.0),
                    "false" => Ok(0.0),
                    v => v.parse::<f64>(),
                })
                .collect::<Result<_, _>>()
                .map_err(|e| crate::Error::Failed(format!("{} line {}: {e}", path.display(), k + 2)))?;
            if row.len() != columns.len() {
                return Err(crate::Error::Failed(format!(
                    "{} line {}: {} cells, {} columns",
                    path.display(),
                    k + 2,
                    row.len(),
                    columns.len()
                )));
            }
            rows.push(row);
        }
        Ok(Csv { columns, rows })
    }

    /// Read and parse a CSV file (a regular file of at most 1 GB).
    pub fn read(path: &Path) -> Result<Csv, crate::Error> {
        let text = crate::io::read_text_capped(path, 1 << 30).map_err(|e| e.into_error(path, "table"))?;
        Csv::parse(&text, path)
    }

    /// A column by name (empty when absent).
    pub fn column(&self, name: &str) -> Vec<f64> {
        match self.columns.iter().position(|c| c == name) {
            Some(j) => self.rows.iter().map(|r| r[j]).collect(),
            None => Vec::new(),
        }
    }
}
