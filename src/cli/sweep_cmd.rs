//! `ridgesim sweep`: run a study plan into a resumable results store, all of it or one shard,
//! or print a SLURM job-array script that runs it on a cluster.

use super::{CliError, ThreadArgs, input, requires};
use crate::study::plan::Plan;
use crate::study::shard::Shard;
use crate::study::store::Store;
use crate::study::table::{Row, Status, start_name};
use crate::study::{CaseEvent, Progress, SweepReport};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// The study plan (TOML; see examples/plans/ and the README's "Studies and clusters").
    pub plan: PathBuf,
    /// The results store: DIR/cases/<hash>/ per case, DIR/study.json, DIR/plan.toml.
    #[arg(long)]
    pub out: PathBuf,
    /// Run only shard I of N: the cases k with k mod N = I.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    #[command(flatten)]
    pub threads: ThreadArgs,
    /// Print a SLURM job-array script (one shard per array task) instead of running; it also
    /// prepares DIR (plan.toml, study.json, logs/).
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: the partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// With --slurm: the time limit per task, as SLURM writes it (e.g. 30, 2:00:00, 1-00).
    #[arg(long)]
    pub time: Option<String>,
    /// With --slurm: CPUs per task, each task's --threads (default 1).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=256))]
    pub cpus: Option<u16>,
    /// With --slurm: array tasks (default: one per case, at most the number of cases).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub tasks: Option<u32>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: SweepArgs) -> Result<(), CliError> {
    let text = crate::io::read_text_capped(&a.plan, crate::study::plan::MAX_PLAN_BYTES).map_err(|e| e.into_error(&a.plan, "plan"))?;
    let plan = Plan::from_file_text(&text, &a.plan)?;
    let n_cases = plan.cases()?.len();
    requires(!a.slurm && a.partition.is_some(), "partition", "--slurm")?;
    requires(!a.slurm && a.time.is_some(), "time", "--slurm")?;
    requires(!a.slurm && a.cpus.is_some(), "cpus", "--slurm")?;
    requires(!a.slurm && a.tasks.is_some(), "tasks", "--slurm")?;
    if a.slurm {
        if a.threads.threads.is_some() {
            return Err(input("threads", "with --slurm each task runs with --cpus threads; drop --threads"));
        }
        if a.shard.is_some() {
            return Err(input("shard", "the job array chooses the shards; drop --shard with --slurm"));
        }
        return slurm(&a, &plan, &text, n_cases);
    }
    super::check_output_dir(&a.out)?;
    let store = Store::new(&a.out);
    let shard = a.shard.unwrap_or(Shard::ALL);
    let threads = a.threads.count();
    let tty = !a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    // The bar counts the cases to compute (finished ones leave it, so the ETA is of real work).
    let bar = if tty {
        let b = indicatif::ProgressBar::new((0..n_cases).filter(|&k| shard.owns(k)).count() as u64);
        b.enable_steady_tick(std::time::Duration::from_secs(1));
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} cases  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let label = plan.label();
    if !a.quiet {
        eprintln!(
            "ridgesim {} sweep {label}: {n_cases} cases ({}), shard {shard}, {threads} threads, into {}",
            crate::VERSION,
            plan.protocol.name(),
            a.out.display()
        );
    }
    let mut on_case = |p: Progress, e: CaseEvent| {
        if a.quiet {
            return;
        }
        let skipped = matches!(e, CaseEvent::Skipped(_) | CaseEvent::Busy(..));
        let line = match e {
            CaseEvent::Skipped(r) => format!("[{}/{}] {} finished earlier: {}", p.done, p.total, case_label(r), outcome(r)),
            CaseEvent::Computed(r) => {
                format!("[{}/{}] {} {} ({:.2} s)", p.done, p.total, case_label(r), outcome(r), r.seconds.unwrap_or(0.0))
            }
            CaseEvent::Failed(c, hash, err) => format!("[{}/{}] case {} {hash} FAILED: {err}", p.done, p.total, c.index),
            CaseEvent::Busy(c, hash) => {
                format!("[{}/{}] case {} {hash} is being computed by another sweep: left to it", p.done, p.total, c.index)
            }
        };
        if tty {
            if skipped {
                bar.set_length(bar.length().unwrap_or(1).saturating_sub(1));
            } else {
                bar.inc(1);
            }
            bar.println(&line);
        } else {
            eprintln!("{line}");
        }
    };
    let report = crate::study::sweep(&plan, Some(&text), &store, shard, threads, &mut on_case)?;
    bar.finish_and_clear();
    finish(&a, &report)
}

fn case_label(r: &Row) -> String {
    format!(
        "case {} {}  λ={:e} dihedral={} {} res={} {}",
        r.index,
        r.hash,
        r.lambda,
        r.dihedral_deg,
        r.flanks.name(),
        r.resolution,
        start_name(r.start)
    )
}

fn outcome(r: &Row) -> String {
    let h = r.headline.as_ref().map_or(String::new(), |h| h.phrase());
    match r.status {
        Status::Ok => h,
        s => format!("{h} [{}]", s.name()),
    }
}

fn finish(a: &SweepArgs, r: &SweepReport) -> Result<(), CliError> {
    if !a.quiet {
        eprintln!(
            "{} of {} cases in this shard: {} computed, {} finished earlier, {} failed, {} not results{}; `ridgesim collect {}` merges the table",
            r.in_shard,
            r.cases,
            r.computed,
            r.skipped,
            r.failed,
            r.not_result,
            if r.busy > 0 { format!(", {} left to another sweep computing them", r.busy) } else { String::new() },
            a.out.display()
        );
    }
    if r.failed > 0 || r.not_result > 0 {
        return Err(crate::Error::Failed(format!(
            "{} case(s) failed and {} finished without a result (see their error.json / summary.json under {}/cases); a rerun recomputes the failed ones",
            r.failed,
            r.not_result,
            a.out.display()
        )));
    }
    Ok(())
}

/// Single-quote a string for the shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn absolute(p: &Path) -> Result<PathBuf, CliError> {
    std::path::absolute(p).map_err(|e| crate::Error::io(p, e))
}

/// A path that goes into the job script: no control characters (a newline would start a line
/// of its own, a command for bash or a directive for sbatch); where it goes into an `#SBATCH`
/// directive (`spaces` false), which sbatch splits at blanks, no whitespace or quotes either.
fn script_safe(field: &str, path: &str, spaces: bool) -> Result<(), CliError> {
    if let Some(c) = path.chars().find(|c| c.is_control() || (!spaces && (c.is_whitespace() || "\"'".contains(*c)))) {
        return Err(input(
            field,
            format!(
                "the path holds {c:?}, which cannot go into a SLURM job script ({}); rename it",
                if spaces { "no control characters" } else { "no control characters, blanks or quotes in #SBATCH --output" }
            ),
        ));
    }
    Ok(())
}

fn slurm(a: &SweepArgs, plan: &Plan, text: &str, n_cases: usize) -> Result<(), CliError> {
    if let Some(p) = &a.partition
        && (p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || "_-.,".contains(c)))
    {
        return Err(input("partition", format!("got '{p}', allowed: letters, digits, _ - . ,")));
    }
    if let Some(t) = &a.time
        && (t.is_empty() || !t.chars().all(|c| c.is_ascii_digit() || c == ':' || c == '-'))
    {
        return Err(input("time", format!("got '{t}', allowed: SLURM's time formats (MM, HH:MM:SS, D-HH, …)")));
    }
    let tasks = a.tasks.map_or(n_cases, |t| (t as usize).min(n_cases));
    let cpus = a.cpus.unwrap_or(1);
    // The job script is code: nothing written into it may end a line (issue 32 item 3).
    script_safe("plan", &a.plan.display().to_string(), true)?;
    script_safe("out", &absolute(&a.out)?.display().to_string(), false)?;
    super::check_output_dir(&a.out)?;
    let dir = absolute(&a.out)?;
    let store = Store::new(&dir);
    store.write_index(&plan.label(), plan.protocol.name(), &plan.cases()?, Some(text))?;
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| crate::Error::io(&logs, e))?;
    let exe = std::env::current_exe().map_err(|e| crate::Error::io("ridgesim", e))?;
    let name: String = plan.label().chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let mut s = String::from("#!/bin/bash\n");
    s += &format!("# ridgesim {} sweep {}: {n_cases} cases in {tasks} array tasks (shard = task id)\n", crate::VERSION, a.plan.display());
    s += &format!("#SBATCH --job-name=ridgesim-{name}\n");
    s += &format!("#SBATCH --array=0-{}\n", tasks - 1);
    s += "#SBATCH --ntasks=1\n";
    s += &format!("#SBATCH --cpus-per-task={cpus}\n");
    if let Some(t) = &a.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    if let Some(p) = &a.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    s += &format!("#SBATCH --output={}\n", logs.join("task_%a.txt").display());
    s += "set -euo pipefail\n";
    s += &format!(
        "exec {} sweep {} --out {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        quote(&exe.display().to_string()),
        quote(&dir.join("plan.toml").display().to_string()),
        quote(&dir.display().to_string())
    );
    print!("{s}");
    if !a.quiet {
        eprintln!("prepared {}; submit with `sbatch`, then `ridgesim collect {}`", dir.display(), dir.display());
    }
    Ok(())
}
