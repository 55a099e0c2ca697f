//! Studies: a plan of cases ([`plan`]), a resumable results store with one directory per case
//! named by the digest of its configuration ([`store`]), deterministic shards for clusters
//! ([`shard`]), one case's computation ([`run`]) and the merged table ([`table`]). What
//! `ridgesim sweep` and `ridgesim collect` do, as library calls.
//!
//! ```no_run
//! use ridgesim::study::{self, plan::Plan, shard::Shard, store::Store};
//!
//! let plan = Plan::read("examples/plans/smoke.toml".as_ref())?;
//! let store = Store::new("out/smoke");
//! let report = study::sweep(&plan, None, &store, Shard::ALL, 1, &mut |_, _| {})?;
//! assert_eq!(report.failed, 0);
//! let table = study::table::collect(&store)?;
//! print!("{}", table.csv());
//! # Ok::<(), ridgesim::Error>(())
//! ```

pub mod plan;
pub mod run;
pub mod shard;
pub mod store;
pub mod table;

use plan::{Case, Plan};
use shard::Shard;
use store::{CaseState, Store};
use table::Row;

/// Where a sweep is: the case's position among this shard's cases.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// 1-based position among this shard's cases.
    pub done: usize,
    /// This shard's cases.
    pub total: usize,
}

/// What happened to one case.
pub enum CaseEvent<'a> {
    /// Its summary was already in the store.
    Skipped(&'a Row),
    /// Computed now (its row, read back from the store).
    Computed(&'a Row),
    /// The computation failed (recorded in `error.json`).
    Failed(&'a Case, &'a str, &'a crate::Error),
    /// Another sweep holds the case's lock (it is computing it now): left to that one.
    Busy(&'a Case, &'a str),
}

/// What a sweep did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Cases of the plan.
    pub cases: usize,
    /// Of them in this shard.
    pub in_shard: usize,
    /// Computed now.
    pub computed: usize,
    /// Found finished.
    pub skipped: usize,
    /// Finished but not results (not converged, not buckled, modes missing).
    pub not_result: usize,
    /// Failed.
    pub failed: usize,
    /// Left to another sweep that was computing them ([`CaseEvent::Busy`]).
    pub busy: usize,
}

/// Run this shard's cases of `plan` into `store`, with `threads` threads per case: finished
/// cases (same configuration, `summary.json` present) are skipped, the others computed in the
/// plan's order, each with its summary written last so that a killed run loses at most the case
/// in progress. Before any computation: the plan is validated, every case directory of this
/// shard is checked against its configuration and cleaned of stray temp files of its own, and
/// `study.json` (and `plan_text` as `plan.toml`) is written. A case that fails is recorded and the sweep goes on; an I/O failure stops it.
pub fn sweep(
    plan: &Plan,
    plan_text: Option<&str>,
    store: &Store,
    shard: Shard,
    threads: usize,
    on_case: &mut dyn FnMut(Progress, CaseEvent),
) -> Result<SweepReport, crate::Error> {
    let cases = plan.cases()?;
    let mine: Vec<(&Case, String)> = cases.iter().filter(|c| shard.owns(c.index)).map(|c| (c, store::case_hash(&c.config))).collect();
    for (c, hash) in &mine {
        store.check(hash, &c.config)?;
    }
    // Interrupted writes of an earlier run of this shard (its cases only: other shards may be
    // writing theirs right now).
    for (_, hash) in &mine {
        store.clean_tmp(hash)?;
    }
    store.write_index(&plan.label(), plan.protocol.name(), &cases, plan_text)?;
    let mut report = SweepReport { cases: cases.len(), in_shard: mine.len(), ..Default::default() };
    for (k, (case, hash)) in mine.iter().enumerate() {
        let progress = Progress { done: k + 1, total: mine.len() };
        // One sweep per case at a time: two sweeps of one plan into one store share the work
        // instead of computing (and committing) the same case together.
        let Some(_case_lock) = store.lock_case(hash)? else {
            report.busy += 1;
            on_case(progress, CaseEvent::Busy(case, hash));
            continue;
        };
        if store.state(hash, &case.config)? == CaseState::Finished {
            let row = table::row(store, case.index, hash, &case.config)?;
            report.skipped += 1;
            report.not_result += usize::from(row.status != table::Status::Ok);
            on_case(progress, CaseEvent::Skipped(&row));
            continue;
        }
        let dir = store.prepare(hash, &case.config)?;
        let result = crate::parallel::with_threads(threads, || run::run_case(&case.config, &dir, threads))
            .map_err(|e| crate::Error::Failed(e.to_string()))?;
        match result {
            Ok(()) => {
                let row = table::row(store, case.index, hash, &case.config)?;
                report.computed += 1;
                report.not_result += usize::from(row.status != table::Status::Ok);
                on_case(progress, CaseEvent::Computed(&row));
            }
            Err(e) if e.class() == crate::ErrorClass::Io => return Err(e),
            Err(e) => {
                store.write_error(hash, &e)?;
                report.failed += 1;
                on_case(progress, CaseEvent::Failed(case, hash, &e));
            }
        }
    }
    Ok(report)
}
