//! `REPORT.md`, `claims.csv` and `claims.json` of a reproduction. The report holds only what
//! the results determine (no wall times, no dates), so that rerunning on finished stores
//! rewrites it byte for byte; `run.json` beside it records the run itself.

use super::claims::{NOT_MEASURED, Verdict};
use super::data::Data;
use super::{Options, Report, Study};
use std::fmt::Write as _;

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The claims as CSV.
pub fn claims_csv(report: &Report) -> String {
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    let mut out = String::from("id,quantity,paper,ridgesim,paper_value,value,relative_difference,band,verdict,source\n");
    for c in &report.claims {
        let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:e}"));
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            c.id,
            q(&c.quantity),
            q(&c.paper),
            q(&c.ridgesim),
            num(c.paper_value),
            num(c.value),
            num(c.relative_difference),
            q(&c.band),
            c.verdict.name(),
            q(&c.source)
        );
    }
    out
}

/// The report's Markdown (figure links relative to `out`).
pub fn markdown(options: &Options, studies: &[Study], data: &Data, report: &Report) -> String {
    let mut md = String::new();
    let mode = options.scale.name();
    let count = |v: Verdict| report.claims.iter().filter(|c| c.verdict == v).count();
    let _ = writeln!(md, "# ridgesim reproduces DiDonna, \"Scaling of the buckling transition of ridges in thin sheets\"\n");
    let _ = writeln!(
        md,
        "Written by `ridgesim reproduce{} --out DIR` (ridgesim {}). Units: X = 1, κ = 1, Yh = 1/λ², h = √(12(1−ν²)) λ, \
         ν = 1/3, Δ per vertex (docs/model.md §1, §6). Every number below is read from the results stores under `studies/`; \
         each case's `summary.json` there records its full configuration, the ridgesim version and the mesh.\n",
        match options.scale {
            super::Scale::Full => String::new(),
            s => format!(" --{}", s.name()),
        },
        crate::VERSION
    );
    let _ = writeln!(
        md,
        "**{} claims measured: {} pass, {} fail, {} shown without a grade, {} missing** ({mode} mode{}).\n",
        report.claims.len(),
        count(Verdict::Pass),
        count(Verdict::Fail),
        count(Verdict::Info),
        count(Verdict::Missing),
        match options.scale {
            super::Scale::Smoke =>
                ": two or three thick sheets per study on the coarsest meshes, a check of the pipeline only — these numbers are not a reproduction",
            super::Scale::Quick => ": coarse meshes and fewer λ, so read the bands as checks of the trends, not of the last digit",
            super::Scale::Full => "",
        }
    );
    let _ = writeln!(md, "## The paper's claims against ridgesim\n");
    let _ = writeln!(md, "| # | quantity | paper | ridgesim | rel. diff. | band | verdict | study |");
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for (k, c) in report.claims.iter().enumerate() {
        let rel = c.relative_difference.map_or("—".to_string(), |d| format!("{:+.0}%", 100.0 * d));
        let verdict = match c.verdict {
            Verdict::Fail => "**FAIL**".to_string(),
            v => v.name().to_string(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {rel} | {} | {verdict} | {} |",
            k + 1,
            cell(&c.quantity),
            cell(&c.paper),
            cell(&c.ridgesim),
            cell(&c.band),
            cell(&c.source)
        );
    }
    let _ = writeln!(md, "\nNot measured by these studies:\n");
    for (claim, why) in NOT_MEASURED {
        let _ = writeln!(md, "- {claim}: {why}.");
    }
    let _ = writeln!(md, "\n## Figures\n");
    for (figure, files) in &report.figures {
        let Some(png) = files.iter().find(|f| f.extension().is_some_and(|e| e == "png")) else { continue };
        let name = png.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let svg = files.iter().any(|f| f.extension().is_some_and(|e| e == "svg"));
        let _ = writeln!(
            md,
            "### {}\n\n![{}](figures/{name})\n\n{}{}\n",
            figure.name,
            figure.name,
            figure.caption,
            if svg { format!(" (also `figures/{}.svg`)", figure.name) } else { String::new() }
        );
    }
    let _ = writeln!(md, "## The studies\n");
    let _ = writeln!(md, "| study | what | λ | resolution | cases | results | plan |");
    let _ = writeln!(md, "| --- | --- | --- | --- | --- | --- | --- |");
    for s in studies {
        let cases = s.plan.cases().unwrap_or_default();
        let incomplete = data.incomplete.get(s.name).copied().unwrap_or(0);
        let mut lambdas: Vec<f64> = cases.iter().map(|c| c.config.ridge.lambda).collect();
        lambdas.dedup();
        let mut resolutions: Vec<u32> = cases.iter().map(|c| c.config.ridge.resolution).collect();
        resolutions.sort_unstable();
        resolutions.dedup();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | `studies/{}/plan.toml` |",
            s.name,
            cell(s.plan.description.as_deref().unwrap_or("")),
            lambdas.iter().map(|l| format!("{l:e}")).collect::<Vec<_>>().join(", "),
            resolutions.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", "),
            cases.len(),
            cases.len() - incomplete.min(cases.len()),
            s.name
        );
    }
    let c = &data.collapse.summary;
    let _ = writeln!(
        md,
        "| collapse | C_⊥ profiles across the ridge at Δλ^(−2/3) = {:?} | {} | {} | {} | {} | `studies/collapse/summary.json` |",
        c.scaled,
        c.lambdas.iter().map(|l| format!("{l:e}")).collect::<Vec<_>>().join(", "),
        c.config.resolution,
        c.lambdas.len(),
        c.states.len() / c.scaled.len().max(1)
    );
    let _ = writeln!(
        md,
        "\nA study can be rerun or extended on its own: `ridgesim sweep DIR/studies/NAME/plan.toml --out DIR/studies/NAME`, \
         then `ridgesim reproduce --out DIR` redraws the report without recomputing finished cases. `claims.csv` and \
         `claims.json` hold the table above."
    );
    md
}

/// Write `REPORT.md`, `claims.csv`, `claims.json` and `run.json` into the result set (its
/// commit puts them in place together with `figures/`).
pub fn write(
    set: &mut crate::io::ResultSet,
    options: &Options,
    studies: &[Study],
    data: &Data,
    report: &Report,
) -> Result<(), crate::Error> {
    let md = markdown(options, studies, data, report);
    set.write("REPORT.md", md.as_bytes())?;
    set.write("claims.csv", claims_csv(report).as_bytes())?;
    set.write_json("claims.json", &report.claims)?;
    let run = serde_json::json!({
        "ridgesim_version": crate::VERSION,
        "scale": options.scale,
        "threads": options.threads,
        "cases_computed": report.cases.0,
        "cases_skipped": report.cases.1,
        "cases_failed": report.cases.2,
        "seconds": report.seconds,
    });
    set.write_json("run.json", &run)
}
