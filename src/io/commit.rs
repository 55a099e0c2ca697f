//! One run's result files, committed together: a kill at any moment leaves, once
//! [`recover`] has run, either the complete old result set or the complete new one.
//!
//! A [`ResultSet`] stages every file (and directory: a `.pvd` series' states, `--npy`
//! arrays) of a run in a hidden staging directory inside the output directory,
//! `OUT/.staging-<pid>-<n>/`. [`ResultSet::commit`] then
//!
//! 1. fsyncs the staging directory and writes the journal `OUT/.commit-<pid>-<n>.json`
//!    atomically ([`super::write_atomic`]: temp file, fsync, rename) — the commit point;
//! 2. renames every staged entry into place, `summary.json` last (a directory of the same name
//!    as a staged one is first moved aside into the staging directory), and removes the
//!    entries the set supersedes ([`ResultSet::remove`]: a stale `NAME_npy`, a finished run's
//!    `checkpoint.json`) just before `summary.json`;
//! 3. fsyncs OUT, removes the journal, and removes the staging directory (with whatever was
//!    moved aside).
//!
//! [`recover`], called by every command before it writes into a directory (and, as
//! [`roll_forward`], by readers of a result directory), finishes what a killed commit left:
//! a journal is rolled forward (the remaining renames done — each step is idempotent), a
//! staging directory without a journal is removed (the old set was never touched), and stray
//! temp files `.NAME.ridgesim-tmp.<pid>` of processes that no longer run are removed.
//!
//! Only ridgesim's own entries are touched: every committed directory carries [`DIR_MARKER`],
//! and a commit refuses (before its commit point, so that OUT stays as it was) to replace a
//! directory without it or one where it writes a file; superseded directories go only with it;
//! recovery acts only on journals whose staging directory holds its lock file, on staging
//! directories of that shape, and on temp files named `.NAME.ridgesim-tmp.<pid>`.
//!
//! Whether the writer of a staging directory still runs is decided by an advisory lock
//! (`flock`) that the writer holds on `.staging-<pid>-<n>/.lock` until it is done: the kernel
//! drops it when the process dies, so a recycled pid (a container that starts at pid 1 again)
//! cannot make a dead writer look alive, and a concurrent writer's files are never touched.
//! Where the filesystem has no `flock`, the pid in the name is checked instead (on this
//! machine). Temp files carry only the pid and are removed when no process has it.

use serde::{Deserialize, Serialize};
use std::ffi::OsStr;
use std::fs::{self, File};
use std::io;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The name every result set commits last.
pub const SUMMARY: &str = "summary.json";
/// Prefix of staging directories (`.staging-<pid>-<n>`).
pub const STAGING_PREFIX: &str = ".staging-";
/// Prefix of journals (`.commit-<pid>-<n>.json`).
pub const JOURNAL_PREFIX: &str = ".commit-";
/// The lock file inside a staging directory.
const LOCK: &str = ".lock";
/// The marker file in every directory a result set commits (`NAME_npy/`, a `.pvd` series'
/// folder, `figures/`): a directory of OUT is replaced or removed by a commit only when it has
/// one — a user's directory, even one named like a result, is never touched.
pub const DIR_MARKER: &str = ".ridgesim";
/// Where a staging directory keeps what its commit moved aside or removed.
const REPLACED: &str = ".replaced";
/// Version of the journal format.
const JOURNAL_VERSION: u32 = 1;

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// The journal of a commit, `OUT/.commit-<pid>-<n>.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Journal {
    /// Always [`JOURNAL_VERSION`].
    ridgesim_commit: u32,
    /// The staging directory's name inside OUT.
    staging: String,
    /// The staged entries (names inside OUT), in the order they are renamed into place.
    entries: Vec<String>,
    /// Entries of OUT removed after the renames of every entry but `summary.json`.
    remove: Vec<String>,
}

/// What [`recover`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recovery {
    /// Journals of killed commits rolled forward.
    pub rolled_forward: usize,
    /// Staging directories of killed runs (no journal: nothing committed) removed.
    pub staging_removed: usize,
    /// Stray temp files of dead processes removed.
    pub temp_removed: usize,
}

/// The result files of one run, staged and then committed together (see the module docs).
///
/// Dropped without [`commit`](Self::commit), the set removes its staging directory: the old
/// result stays as it was.
#[derive(Debug)]
pub struct ResultSet {
    out: PathBuf,
    staging: PathBuf,
    journal: PathBuf,
    entries: Vec<String>,
    remove: Vec<String>,
    lock: Option<File>,
    finished: bool,
}

impl ResultSet {
    /// Start a result set for `out` (created if missing): a fresh staging directory
    /// `out/.staging-<pid>-<n>`, locked while this set lives.
    pub fn begin(out: &Path) -> io::Result<ResultSet> {
        fs::create_dir_all(out)?;
        let pid = std::process::id();
        let (staging, n) = loop {
            let n = NEXT.fetch_add(1, Ordering::Relaxed);
            let staging = out.join(format!("{STAGING_PREFIX}{pid}-{n}"));
            match fs::create_dir(&staging) {
                Ok(()) => break (staging, n),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        };
        // The lock file is locked under another name and then renamed: a `.lock` that
        // [`recover`] finds unlocked is never one whose writer is about to lock it. (On a
        // filesystem without flock the pid in the name stands in for the lock.)
        let locked = || -> io::Result<File> {
            let fresh = staging.join(".lock-new");
            let f = File::create(&fresh)?;
            let _ = try_lock(&f);
            fs::rename(&fresh, staging.join(LOCK))?;
            Ok(f)
        };
        let lock = match locked() {
            Ok(f) => f,
            Err(e) => {
                let _ = fs::remove_dir_all(&staging);
                return Err(e);
            }
        };
        Ok(ResultSet {
            out: out.to_path_buf(),
            staging,
            journal: out.join(format!("{JOURNAL_PREFIX}{pid}-{n}.json")),
            entries: Vec::new(),
            remove: Vec::new(),
            lock: Some(lock),
            finished: false,
        })
    }

    /// The output directory.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The staging directory (inside [`out`](Self::out)).
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Where `name` (a relative path such as `sheet.vtu` or `path/step_0001.vtu`; no `..`,
    /// no hidden components) is staged: its parent directories are created, and its first
    /// component becomes an entry of the set (a file, or a directory renamed into place
    /// whole). Write the file there with any writer ([`super::write_atomic`],
    /// [`super::vtu::write_vtu_as`], …).
    pub fn path(&mut self, name: &str) -> io::Result<PathBuf> {
        let top = top_component(name)?;
        let path = self.staging.join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent)?;
        }
        self.add(top);
        Ok(path)
    }

    /// The staged directory `name` (created), an entry of the set; fill it with any writer.
    pub fn dir(&mut self, name: &str) -> io::Result<PathBuf> {
        let top = top_component(name)?;
        let path = self.staging.join(name);
        fs::create_dir_all(&path)?;
        self.add(top);
        Ok(path)
    }

    fn add(&mut self, top: String) {
        if !self.entries.contains(&top) {
            self.entries.push(top);
        }
    }

    /// The path `name` will have once committed (for messages).
    pub fn final_path(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }

    /// Stage `bytes` as `name` (fsynced); a failure names the file's final path.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<(), crate::Error> {
        let fin = self.final_path(name);
        let path = self.path(name).map_err(|e| crate::Error::io(&fin, e))?;
        super::write_atomic(&path, bytes).map_err(|e| crate::Error::io(&fin, e))
    }

    /// Stage `value` as pretty JSON under `name`.
    pub fn write_json(&mut self, name: &str, value: &impl Serialize) -> Result<(), crate::Error> {
        let text =
            serde_json::to_string_pretty(value).map_err(|e| crate::Error::Failed(format!("{}: {e}", self.final_path(name).display())))?;
        self.write(name, text.as_bytes())
    }

    /// Stage the mesh `mesh` as `name` in `format` ([`super::vtu::write_vtu_as`]).
    pub fn write_vtu(&mut self, name: &str, mesh: &super::vtu::VtuMesh, format: super::vtu::VtuFormat) -> Result<(), crate::Error> {
        let path = self.path(name).map_err(|e| crate::Error::io(self.final_path(name), e))?;
        super::vtu::write_vtu_as(&path, mesh, format).map_err(|e| self.vtu_error(name, e))
    }

    /// Stage the arrays of `mesh` as the directory `name` ([`super::npy::write_npy_dir`]).
    pub fn write_npy_dir(&mut self, name: &str, mesh: &super::vtu::VtuMesh) -> Result<(), crate::Error> {
        let dir = self.dir(name).map_err(|e| crate::Error::io(self.final_path(name), e))?;
        super::npy::write_npy_dir(&dir, mesh).map(|_| ()).map_err(|e| self.vtu_error(name, e))
    }

    /// Stage the table `csv` as `name` and its JSON sidecar as `name.json`
    /// ([`super::table::write_csv`]).
    pub fn write_csv(&mut self, name: &str, csv: &str, context: &impl Serialize) -> Result<(), crate::Error> {
        let path = self.path(name).map_err(|e| crate::Error::io(self.final_path(name), e))?;
        self.path(&format!("{name}.json")).map_err(|e| crate::Error::io(self.final_path(name), e))?;
        super::table::write_csv(&path, csv, context).map_err(|e| crate::Error::io(self.final_path(name), e))
    }

    /// Stage the ParaView collection `entries` as `name` ([`super::pvd::write_pvd`]).
    pub fn write_pvd(&mut self, name: &str, entries: &[super::pvd::PvdEntry]) -> Result<(), crate::Error> {
        let path = self.path(name).map_err(|e| crate::Error::io(self.final_path(name), e))?;
        super::pvd::write_pvd(&path, entries).map_err(|e| crate::Error::io(self.final_path(name), e))
    }

    /// A VtuError about a staged file, naming the file's final path.
    fn vtu_error(&self, name: &str, e: super::vtu::VtuError) -> crate::Error {
        use super::vtu::VtuError;
        let staged = self.staging.display().to_string();
        let out = self.out.display().to_string();
        match e {
            VtuError::Io { source, .. } => crate::Error::io(self.final_path(name), source),
            VtuError::Parse { path, message } => VtuError::Parse { path: path.replacen(&staged, &out, 1), message }.into(),
        }
    }

    /// Remove the entry `name` of OUT (a file or a directory) as part of the commit, unless the
    /// set stages it: an output of an earlier run that this one supersedes and does not write
    /// (a `NAME_npy` without `--npy`, a finished run's checkpoint).
    pub fn remove(&mut self, name: &str) -> io::Result<()> {
        let top = top_component(name)?;
        if top != name {
            return Err(invalid(format!("{name}: only entries of the output directory itself can be removed")));
        }
        if !self.remove.contains(&top) {
            self.remove.push(top);
        }
        Ok(())
    }

    /// [`remove`](Self::remove) every entry of OUT, as it is now, whose name satisfies `stale`.
    pub fn remove_matching(&mut self, stale: impl Fn(&str) -> bool) -> io::Result<()> {
        let mut names: Vec<String> = fs::read_dir(&self.out)?
            .flatten()
            .filter_map(|e| e.file_name().to_str().map(str::to_string))
            .filter(|n| !n.starts_with('.') && stale(n))
            .collect();
        names.sort();
        for n in names {
            self.remove(&n)?;
        }
        Ok(())
    }

    /// The staged entries, in commit order (`summary.json` last).
    pub fn entries(&self) -> Vec<String> {
        let mut e: Vec<String> = self.entries.iter().filter(|n| *n != SUMMARY).cloned().collect();
        if self.entries.iter().any(|n| n == SUMMARY) {
            e.push(SUMMARY.to_string());
        }
        e
    }

    /// Commit the set: journal, renames (`summary.json` last), cleanup. On an error the
    /// journal (when written) stays, so that [`recover`] finishes the commit later.
    pub fn commit(self) -> io::Result<()> {
        self.commit_steps(None).map(|_| ())
    }

    /// For tests of the recovery: do only the first `steps` filesystem steps of the commit
    /// (0: nothing after staging; 1: the journal written; then one step per move aside,
    /// rename, removal, then the journal's removal, then the staging directory's) and stop as
    /// if killed there, leaving the set's files as they are and releasing its lock. Returns
    /// whether it stopped before the end.
    #[doc(hidden)]
    pub fn commit_interrupted(self, steps: usize) -> io::Result<bool> {
        self.commit_steps(Some(steps)).map(|done| !done)
    }

    /// The commit, stopping after `limit` steps if given; `Ok(true)` when it ran to the end.
    fn commit_steps(mut self, limit: Option<usize>) -> io::Result<bool> {
        let mut steps = Steps { done: 0, limit };
        let entries = self.entries();
        // Before the commit point, so that a refusal leaves OUT as it was: mark the staged
        // directories as ridgesim's, and refuse to replace what ridgesim did not make.
        for name in &entries {
            let staged_dir = fs::symlink_metadata(self.staging.join(name))?.is_dir();
            if staged_dir {
                File::create(self.staging.join(name).join(DIR_MARKER))?;
            }
            check_target(&self.out, name, staged_dir)?;
        }
        // Superseded entries go only when they are ridgesim's (a directory with its marker).
        let remove: Vec<String> =
            self.remove.iter().filter(|n| !self.entries.contains(n) && removable(&self.out.join(n))).cloned().collect();
        let staging_name = self.staging.file_name().and_then(OsStr::to_str).unwrap_or_default().to_string();
        let journal = Journal { ridgesim_commit: JOURNAL_VERSION, staging: staging_name, entries, remove };
        sync_tree(&self.staging)?;
        if !steps.next() {
            self.finished = true; // as if killed: the staging directory stays for recover
            return Ok(false);
        }
        let text = serde_json::to_string_pretty(&journal).map_err(io::Error::other)?;
        super::write_atomic(&self.journal, text.as_bytes())?;
        // From here on what is on disk is the journal's: an error leaves it for recover.
        self.finished = true;
        if !apply(&self.out, &self.staging, &journal, &mut steps)? {
            return Ok(false);
        }
        sync_dir(&self.out);
        if !steps.next() {
            return Ok(false);
        }
        fs::remove_file(&self.journal)?;
        sync_dir(&self.out);
        if !steps.next() {
            return Ok(false);
        }
        remove_all(&self.staging)?;
        self.lock = None;
        Ok(true)
    }
}

impl Drop for ResultSet {
    fn drop(&mut self) {
        if !self.finished {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

/// A step counter that stops at `limit`.
struct Steps {
    done: usize,
    limit: Option<usize>,
}

impl Steps {
    /// May the next step run? (Counts it.)
    fn next(&mut self) -> bool {
        if self.limit.is_some_and(|l| self.done >= l) {
            return false;
        }
        self.done += 1;
        true
    }
}

/// Refuse to commit `name` over an entry of `out` that ridgesim did not make: a directory
/// where a file is staged, or any directory without [`DIR_MARKER`] (issue 32: a user's folder
/// `out/sheet.vtu/` was deleted by the next `relax --out out`), or a file where a directory is
/// staged. A file over a file is the ordinary replacement of an earlier result.
fn check_target(out: &Path, name: &str, staged_dir: bool) -> io::Result<()> {
    let target = out.join(name);
    let Ok(m) = fs::symlink_metadata(&target) else { return Ok(()) };
    let refuse = |what: &str| {
        Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} is {what} that ridgesim did not make; move it away and rerun (nothing was written)", target.display()),
        ))
    };
    match (m.is_dir(), staged_dir) {
        (true, false) => refuse("a directory where this run writes a file,"),
        (true, true) if !target.join(DIR_MARKER).is_file() => refuse("a directory without ridgesim's marker (.ridgesim),"),
        (false, true) => refuse("a file where this run writes a directory,"),
        _ => Ok(()),
    }
}

/// Whether a superseded entry may be removed by a commit: a file, or a directory with
/// [`DIR_MARKER`].
fn removable(path: &Path) -> bool {
    match fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => path.join(DIR_MARKER).is_file(),
        _ => true,
    }
}

/// The journal's renames and removals, each skipped when already done: `Ok(false)` when the
/// step limit stopped it.
fn apply(out: &Path, staging: &Path, journal: &Journal, steps: &mut Steps) -> io::Result<bool> {
    let replaced = staging.join(REPLACED);
    let aside = |name: &str| -> io::Result<()> {
        fs::create_dir_all(&replaced)?;
        let to = replaced.join(name);
        if fs::symlink_metadata(&to).is_ok() {
            remove_all(&to)?;
        }
        fs::rename(out.join(name), to)
    };
    let (summary, rest): (Vec<&String>, Vec<&String>) = journal.entries.iter().partition(|n| *n == SUMMARY);
    let rename = |name: &str, steps: &mut Steps| -> io::Result<bool> {
        let (src, dst) = (staging.join(name), out.join(name));
        let Ok(s) = fs::symlink_metadata(&src) else { return Ok(true) }; // already in place
        if let Ok(d) = fs::symlink_metadata(&dst)
            && (d.is_dir() || s.is_dir())
        {
            if !steps.next() {
                return Ok(false);
            }
            aside(name)?;
        }
        if !steps.next() {
            return Ok(false);
        }
        fs::rename(&src, &dst)?;
        Ok(true)
    };
    for name in rest {
        if !rename(name, steps)? {
            return Ok(false);
        }
    }
    for name in &journal.remove {
        let Ok(d) = fs::symlink_metadata(out.join(name)) else { continue };
        if !steps.next() {
            return Ok(false);
        }
        if d.is_dir() {
            aside(name)?; // one rename: the directory disappears whole
        } else {
            match fs::remove_file(out.join(name)) {
                Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
                _ => {}
            }
        }
    }
    for name in summary {
        if !rename(name, steps)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// Finish or undo what killed runs left in `dir` before writing into it: roll every journal
/// of a dead writer forward, remove staging directories of dead writers that have no journal,
/// and remove stray temp files `.NAME.ridgesim-tmp.<pid>` in `dir` whose process no longer runs. A directory that does not exist needs nothing.
pub fn recover(dir: &Path) -> io::Result<Recovery> {
    recover_as(dir, true)
}

/// The part of [`recover`] that readers of a result directory need: roll forward the
/// journals of dead writers, so that the files read are one complete set. Nothing else is
/// removed.
pub fn roll_forward(dir: &Path) -> io::Result<usize> {
    recover_as(dir, false).map(|r| r.rolled_forward)
}

fn recover_as(dir: &Path, clean: bool) -> io::Result<Recovery> {
    let mut r = Recovery::default();
    let listing = match fs::read_dir(dir) {
        Ok(l) => l,
        Err(e) if matches!(e.kind(), io::ErrorKind::NotFound | io::ErrorKind::NotADirectory) => return Ok(r),
        Err(e) => return Err(e),
    };
    let mut names: Vec<String> = listing.flatten().filter_map(|e| e.file_name().to_str().map(str::to_string)).collect();
    names.sort();
    // Journals, oldest first.
    let mut journals: Vec<(std::time::SystemTime, String)> = names
        .iter()
        .filter(|n| parse_journal_name(n).is_some())
        .map(|n| (fs::metadata(dir.join(n)).and_then(|m| m.modified()).unwrap_or(std::time::UNIX_EPOCH), n.clone()))
        .collect();
    journals.sort();
    for (_, name) in journals {
        let path = dir.join(&name);
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => continue, // finished meanwhile
            Err(e) => return Err(e),
        };
        let journal: Journal = serde_json::from_str(&text)
            .map_err(|e| invalid(format!("{}: not a ridgesim commit journal ({e}); remove it by hand", path.display())))?;
        check_journal(&journal).map_err(|m| invalid(format!("{}: {m}", path.display())))?;
        let staging = dir.join(&journal.staging);
        // Every commit's staging directory holds its lock file until the journal is gone: a
        // journal without one is not a ridgesim commit (a planted one could name any file in
        // `remove`) and is left alone.
        if !has_lock_file(&staging) {
            continue;
        }
        let Some(_lock) = claim(&staging, parse_pid(&journal.staging)) else { continue }; // its writer runs
        apply(dir, &staging, &journal, &mut Steps { done: 0, limit: None })?;
        sync_dir(dir);
        match fs::remove_file(&path) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        sync_dir(dir);
        remove_all(&staging)?;
        r.rolled_forward += 1;
    }
    if !clean {
        return Ok(r);
    }
    for name in names.iter().filter(|n| n.starts_with(STAGING_PREFIX)) {
        let staging = dir.join(name);
        if !staging.is_dir() {
            continue;
        }
        // A staging directory whose journal exists belongs to a running commit (handled above).
        let journal = format!("{JOURNAL_PREFIX}{}.json", &name[STAGING_PREFIX.len()..]);
        if dir.join(journal).exists() {
            continue;
        }
        // Only ridgesim's: one that holds its lock file, or one left empty (or with only the
        // lock about to be renamed) by a writer killed as it began.
        let ours =
            has_lock_file(&staging) || fs::read_dir(&staging).is_ok_and(|mut l| l.all(|e| e.is_ok_and(|e| e.file_name() == ".lock-new")));
        if !ours {
            continue;
        }
        if let Some(_lock) = claim(&staging, parse_pid(name)) {
            remove_all(&staging)?;
            r.staging_removed += 1;
        }
    }
    // Temp files: only in `dir` itself (what goes into folders is staged; a folder of an
    // earlier ridgesim with stray temp files goes whole when a commit replaces it).
    for name in &names {
        if is_stale_temp(dir, name) {
            match fs::remove_file(dir.join(name)) {
                Ok(()) => r.temp_removed += 1,
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
    }
    Ok(r)
}

/// Whether `name` in `dir` is a temp file of [`super::write_atomic`] or of the CLI's write probe
/// whose process no longer runs: a regular file (not a link), named as only ridgesim names
/// them. The study store's case directories are cleaned with it too.
pub fn is_stale_temp(dir: &Path, name: &str) -> bool {
    temp_pid(name).is_some_and(|pid| fs::symlink_metadata(dir.join(name)).is_ok_and(|m| m.is_file()) && !pid_alive(pid))
}

/// Whether a staging directory holds its lock file (a regular file, not a link): every staging
/// directory of ridgesim has one from its first moments until it is removed.
fn has_lock_file(staging: &Path) -> bool {
    fs::symlink_metadata(staging.join(LOCK)).is_ok_and(|m| m.is_file())
}

/// The pid of a temp file of [`super::write_atomic`] (`.NAME.ridgesim-tmp.<pid>`) or of the
/// write probe of the CLI (`.ridgesim-write-test.<pid>`).
fn temp_pid(name: &str) -> Option<u32> {
    let digits = match name.rsplit_once(super::TEMP_TAG) {
        Some((stem, d)) if stem.len() > 1 && stem.starts_with('.') => d,
        _ => name.strip_prefix(".ridgesim-write-test.")?,
    };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// `.commit-<pid>-<n>.json` → (pid, n).
fn parse_journal_name(name: &str) -> Option<(u32, usize)> {
    let core = name.strip_prefix(JOURNAL_PREFIX)?.strip_suffix(".json")?;
    let (pid, n) = core.split_once('-')?;
    Some((pid.parse().ok()?, n.parse().ok()?))
}

/// The pid of `.staging-<pid>-<n>`.
fn parse_pid(staging: &str) -> Option<u32> {
    let core = staging.strip_prefix(STAGING_PREFIX)?;
    let (pid, n) = core.split_once('-')?;
    n.parse::<usize>().ok()?;
    pid.parse().ok()
}

/// A journal read from disk names only plain entries of its directory.
fn check_journal(j: &Journal) -> Result<(), String> {
    if j.ridgesim_commit != JOURNAL_VERSION {
        return Err(format!("journal version {}, this ridgesim reads {JOURNAL_VERSION}", j.ridgesim_commit));
    }
    if parse_pid(&j.staging).is_none() || j.staging.contains(['/', '\\']) {
        return Err(format!("staging directory {:?} is not a ridgesim staging directory", j.staging));
    }
    for n in j.entries.iter().chain(&j.remove) {
        match top_component(n) {
            Ok(t) if &t == n => {}
            _ => return Err(format!("entry {n:?} is not a plain name")),
        }
    }
    Ok(())
}

/// The first component of a relative name of a result file; an error for an absolute name,
/// `..`, `.` or a hidden component.
fn top_component(name: &str) -> io::Result<String> {
    let mut top = None;
    for c in Path::new(name).components() {
        match c {
            Component::Normal(s) if !s.to_string_lossy().starts_with('.') => {
                top.get_or_insert_with(|| s.to_string_lossy().into_owned());
            }
            _ => return Err(invalid(format!("{name:?} is not a plain relative name of a result file"))),
        }
    }
    top.ok_or_else(|| invalid(format!("{name:?} is empty")))
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, message)
}

/// The staging directory's lock, when its writer is gone (`None` while it runs). Without a
/// lock file or flock, the pid decides.
fn claim(staging: &Path, pid: Option<u32>) -> Option<Option<File>> {
    let by_pid = || if pid.is_some_and(pid_alive) { None } else { Some(None) };
    match File::open(staging.join(LOCK)) {
        Ok(f) => match try_lock(&f) {
            Lock::Acquired => Some(Some(f)),
            Lock::Busy => None,
            Lock::Unsupported => by_pid(),
        },
        Err(_) => by_pid(),
    }
}

/// An exclusive lock held by one writer of a directory (`DIR/NAME`, flock), released when
/// dropped or when the process dies. See [`lock_dir`].
#[derive(Debug)]
pub struct DirLock {
    _file: File,
}

/// Lock the directory `dir` itself (created if missing) for one writer at a time, an advisory
/// `flock` on the directory, so that nothing is written into it: `Ok(None)` when another
/// process holds it. Released when dropped or when the process dies. Where flock is
/// unsupported the lock is granted (best effort).
pub fn lock_directory(dir: &Path) -> io::Result<Option<DirLock>> {
    fs::create_dir_all(dir)?;
    Ok(hold(File::open(dir)?))
}

/// The lock on `file` for this process, None while another holds it (granted where flock is
/// unsupported).
fn hold(file: File) -> Option<DirLock> {
    match try_lock(&file) {
        Lock::Busy => None,
        Lock::Acquired | Lock::Unsupported => Some(DirLock { _file: file }),
    }
}

/// Take the lock `DIR/NAME` for one writer at a time: `Ok(None)` when another process holds it.
/// Where flock is unsupported the lock is granted (best effort, as for staging directories).
pub fn lock_dir(dir: &Path, name: &str) -> io::Result<Option<DirLock>> {
    fs::create_dir_all(dir)?;
    Ok(hold(fs::OpenOptions::new().create(true).truncate(false).write(true).open(dir.join(name))?))
}

enum Lock {
    Acquired,
    Busy,
    Unsupported,
}

#[cfg(unix)]
fn try_lock(f: &File) -> Lock {
    use std::os::fd::AsRawFd;
    // SAFETY: flock on a file descriptor this `File` owns; no memory is involved.
    let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
    if r == 0 {
        return Lock::Acquired;
    }
    match io::Error::last_os_error().raw_os_error() {
        Some(libc::EWOULDBLOCK) => Lock::Busy,
        _ => Lock::Unsupported,
    }
}

#[cfg(not(unix))]
fn try_lock(_: &File) -> Lock {
    Lock::Unsupported
}

/// Whether a process `pid` runs on this machine (this process included).
#[cfg(unix)]
fn pid_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let Ok(p) = libc::pid_t::try_from(pid) else { return false };
    if p <= 0 {
        return false;
    }
    // SAFETY: signal 0 only checks that the process exists; nothing is sent.
    let r = unsafe { libc::kill(p, 0) };
    r == 0 || io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Without a way to ask, only this process counts as running.
#[cfg(not(unix))]
fn pid_alive(pid: u32) -> bool {
    pid == std::process::id()
}

/// fsync a directory (best effort: not every platform can).
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// fsync the directories of a staged tree (the files are fsynced as they are written).
fn sync_tree(dir: &Path) -> io::Result<()> {
    for entry in fs::read_dir(dir)?.flatten() {
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            sync_tree(&entry.path())?;
        }
    }
    sync_dir(dir);
    Ok(())
}

/// Remove a file or a directory tree; nothing there is fine.
fn remove_all(path: &Path) -> io::Result<()> {
    let r = match fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => fs::remove_dir_all(path),
        Ok(_) => fs::remove_file(path),
        Err(e) => Err(e),
    };
    match r {
        Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert_eq!(temp_pid(".sheet.vtu.ridgesim-tmp.123"), Some(123));
        assert_eq!(temp_pid(".ridgesim-write-test.77"), Some(77));
        assert_eq!(temp_pid(".sheet.vtu.ridgesim-tmp."), None);
        assert_eq!(temp_pid(".a.ridgesim-tmp.12x"), None);
        assert_eq!(temp_pid(".ridgesim-tmp.5"), None);
        // A user's names, and the temp names of ridgesim before 0.3.3, are not ridgesim's.
        assert_eq!(temp_pid("sheet.vtu.tmp.123"), None);
        assert_eq!(temp_pid("sheet.vtu.ridgesim-tmp.123"), None);
        assert_eq!(parse_journal_name(".commit-12-3.json"), Some((12, 3)));
        assert_eq!(parse_journal_name(".commit-12.json"), None);
        assert_eq!(parse_pid(".staging-12-3"), Some(12));
        assert!(top_component("../x").is_err());
        assert!(top_component("/x").is_err());
        assert!(top_component(".hidden").is_err());
        assert!(top_component("").is_err());
        assert_eq!(top_component("path/step_0001.vtu").unwrap(), "path");
    }
}
