//! `ridgesim reproduce`: the paper's studies, the claims table and the figures in one command
//! (docs/model.md §9; the library's `reproduce` module).

use super::{CliError, ThreadArgs};
use crate::reproduce::{Options, Scale, reproduce};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {
    /// Fewer λ and coarser meshes: minutes instead of hours (the report says which).
    #[arg(long, conflicts_with = "smoke")]
    pub quick: bool,
    /// A check of the whole pipeline in about a minute: two or three λ per study at the thick
    /// end, coarsest meshes (the report's numbers check the plumbing, not the paper).
    #[arg(long)]
    pub smoke: bool,
    /// Output directory: REPORT.md, claims.csv/.json, figures/, and one results store per study
    /// under studies/ (a rerun skips finished cases).
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    #[command(flatten)]
    pub threads: ThreadArgs,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: ReproduceArgs) -> Result<(), CliError> {
    super::check_output_dir(&a.out)?;
    let scale = if a.smoke {
        Scale::Smoke
    } else if a.quick {
        Scale::Quick
    } else {
        Scale::Full
    };
    let options = Options { scale, threads: a.threads.count() };
    let tty = !a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if tty {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} cases  {elapsed_precise} elapsed, ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    if !a.quiet {
        eprintln!("ridgesim {} reproduce ({}): {} threads, into {}", super::VERSION, scale.name(), options.threads, a.out.display());
    }
    let mut log = |done: usize, total: usize, line: &str| {
        if a.quiet {
            return;
        }
        if tty {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.println(line);
        } else {
            eprintln!("{line}");
        }
    };
    let report = reproduce(&a.out, &options, &mut log)?;
    bar.finish_and_clear();
    let (computed, skipped, failed) = report.cases;
    println!(
        "{} claims: {} pass, {} fail; {} figures; {computed} cases computed, {skipped} finished before, {failed} failed; {:.0} s → {}",
        report.claims.len(),
        report.passed(),
        report.claims.iter().filter(|c| c.verdict == crate::reproduce::claims::Verdict::Fail).count(),
        report.figures.len(),
        report.seconds,
        a.out.join("REPORT.md").display()
    );
    if failed > 0 {
        return Err(crate::Error::Failed(format!(
            "{failed} case(s) failed (their error.json in the stores says why); the report shows what finished"
        )));
    }
    Ok(())
}
