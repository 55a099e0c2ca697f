//! What the report is made from: every finished case of every study, with its summary and the
//! CSV files beside it, read back from the stores (so a report can be redrawn without
//! recomputing anything).

use super::Study;
use crate::experiment::buckle::BuckleSummary;
use crate::experiment::collapse::CollapseSummary;
use crate::experiment::relax::RelaxSummary;
use crate::observe::RidgeProfile;
use crate::study::plan::CaseConfig;
use crate::study::store::{Store, case_hash};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use crate::io::table::Csv;

/// A finished buckle case.
#[derive(Clone, Debug)]
pub struct BuckleCase {
    /// Its configuration.
    pub config: CaseConfig,
    /// Its summary.
    pub summary: BuckleSummary,
    /// Its directory in the store.
    pub dir: PathBuf,
}

impl BuckleCase {
    /// λ.
    pub fn lambda(&self) -> f64 {
        self.config.ridge.lambda
    }

    /// A CSV beside the summary (`path`, `profile_threshold`, …).
    pub fn csv(&self, stem: &str) -> Result<Csv, crate::Error> {
        Csv::read(&self.dir.join(format!("{stem}.csv")))
    }

    /// The ridge-line and bisector profiles of a named state (`rest`, `threshold`, `buckled`)
    /// read back from `profile_STATE.csv` and `bisector_STATE.csv`, so that the observables
    /// are the ones `observe` defines.
    pub fn profile(&self, state: &str) -> Result<RidgeProfile, crate::Error> {
        let (line, bisector) = (self.csv(&format!("profile_{state}"))?, self.csv(&format!("bisector_{state}"))?);
        let h = crate::mesh::thickness(self.config.ridge.lambda, self.config.ridge.nu);
        Ok(RidgeProfile::new(
            line.column("s"),
            line.column("strain_ss"),
            line.column("curvature_perp"),
            line.column("curvature_ss"),
            h,
            bisector.column("v"),
            bisector.column("curvature_perp"),
        ))
    }
}

/// A finished relax case.
#[derive(Clone, Debug)]
pub struct RelaxCase {
    /// Its configuration.
    pub config: CaseConfig,
    /// Its summary.
    pub summary: RelaxSummary,
}

/// The collapse experiment's outcome.
#[derive(Clone, Debug)]
pub struct CollapseData {
    /// Its summary.
    pub summary: CollapseSummary,
    /// Its rescaled profiles (lambda, scaled_delta, v_scaled, curvature_scaled).
    pub profiles: Csv,
}

/// Everything the report reads.
#[derive(Clone, Debug)]
pub struct Data {
    /// Finished buckle cases by study name, in the plan's order.
    pub buckle: BTreeMap<String, Vec<BuckleCase>>,
    /// Finished relax cases by study name.
    pub relax: BTreeMap<String, Vec<RelaxCase>>,
    /// Cases of each study that are not results (not converged, not buckled, failed, missing).
    pub incomplete: BTreeMap<String, usize>,
    /// The collapse experiment.
    pub collapse: CollapseData,
}

impl Data {
    /// Read every study's finished cases from the stores under `out`.
    pub fn load(out: &Path, studies: &[Study], collapse: CollapseData) -> Result<Data, crate::Error> {
        let mut data = Data { buckle: BTreeMap::new(), relax: BTreeMap::new(), incomplete: BTreeMap::new(), collapse };
        for study in studies {
            let store = Store::new(super::study_dir(out, study.name));
            let (mut buckle, mut relax, mut incomplete) = (Vec::new(), Vec::new(), 0);
            for case in study.plan.cases()? {
                let hash = case_hash(&case.config);
                let Some(summary) = store.summary(&hash)? else {
                    incomplete += 1;
                    continue;
                };
                let bad = |e: serde_json::Error| crate::Error::Failed(format!("{}/{hash}: {e}", study.name));
                match case.config.protocol {
                    crate::study::plan::Protocol::Relax(_) => {
                        let s: RelaxSummary = serde_json::from_value(summary).map_err(bad)?;
                        if s.converged && s.stable {
                            relax.push(RelaxCase { config: case.config, summary: s });
                        } else {
                            incomplete += 1;
                        }
                    }
                    crate::study::plan::Protocol::Buckle(_) => {
                        let mut s: BuckleSummary = serde_json::from_value(summary).map_err(bad)?;
                        if s.buckled && s.new_ridges.is_none() {
                            // Written before the summary had them: read them off its states.
                            s.new_ridges = crate::experiment::buckle::new_ridges_of_run(&store.case_dir(&hash)).ok();
                        }
                        if s.buckled && s.threshold.is_some() {
                            buckle.push(BuckleCase { config: case.config, summary: s, dir: store.case_dir(&hash) });
                        } else {
                            incomplete += 1;
                        }
                    }
                    crate::study::plan::Protocol::Modes(_) => incomplete += 1,
                }
            }
            data.buckle.insert(study.name.to_string(), buckle);
            data.relax.insert(study.name.to_string(), relax);
            data.incomplete.insert(study.name.to_string(), incomplete);
        }
        Ok(data)
    }

    /// The finished buckle cases of a study that satisfy `keep`.
    pub fn cases(&self, study: &str, keep: impl Fn(&BuckleCase) -> bool) -> Vec<&BuckleCase> {
        self.buckle.get(study).map_or(Vec::new(), |v| v.iter().filter(|c| keep(c)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_cells_are_numbers_flags_or_blank() {
        let csv = Csv::parse("a,b,c\n1e-3,true,\n2,false,3\n", Path::new("t.csv")).unwrap();
        assert_eq!(csv.column("a"), vec![1e-3, 2.0]);
        assert_eq!(csv.column("b"), vec![1.0, 0.0]);
        assert!(csv.column("c")[0].is_nan());
        assert!(csv.column("d").is_empty());
        assert!(Csv::parse("a,b\n1\n", Path::new("t.csv")).is_err(), "a short row is an error");
        assert!(Csv::parse("a\nx\n", Path::new("t.csv")).is_err(), "text is not a number");
    }
}
