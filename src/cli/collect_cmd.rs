//! `ridgesim collect`: merge a results store into one table, CSV and JSON, one row per case in
//! the plan's order.

use super::{CliError, write_file, write_json};
use crate::study::store::Store;
use crate::study::table::{Status, collect};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CollectArgs {
    /// The results store (the --out of `ridgesim sweep`).
    pub dir: PathBuf,
    /// The table, written as TABLE.csv and TABLE.json (an extension .csv or .json is dropped
    /// first). Default DIR/table.
    #[arg(long, value_name = "TABLE")]
    pub out: Option<PathBuf>,
    /// Write the table even when cases are missing or failed (their rows say so), and exit 0.
    #[arg(long)]
    pub partial: bool,
    /// Do not print the CSV on stdout.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: CollectArgs) -> Result<(), CliError> {
    let store = Store::new(&a.dir);
    let table = collect(&store)?;
    let mut base = a.out.clone().unwrap_or_else(|| a.dir.join("table"));
    if matches!(base.extension().and_then(|e| e.to_str()), Some("csv" | "json")) {
        base.set_extension("");
    }
    let (csv, json) = (base.with_extension("csv"), base.with_extension("json"));
    write_file(&csv, &table.csv())?;
    write_json(&json, &table)?;
    if !a.quiet {
        print!("{}", table.csv());
    }
    let (missing, failed, not_result) = (table.count(Status::Missing), table.count(Status::Failed), table.count(Status::NotResult));
    eprintln!(
        "{} cases: {} ok, {not_result} not results, {failed} failed, {missing} missing; wrote {}, {}",
        table.rows.len(),
        table.count(Status::Ok),
        csv.display(),
        json.display()
    );
    if !a.partial && (missing > 0 || failed > 0) {
        return Err(crate::Error::Failed(format!(
            "{missing} case(s) missing and {failed} failed in {}: run (or rerun) `ridgesim sweep` into it, or pass --partial",
            a.dir.display()
        )));
    }
    Ok(())
}
