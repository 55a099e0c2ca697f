//! The results store of a study: one directory per case, named by a digest of the case's full
//! configuration, so that a rerun (or another shard, or another plan holding the same case) finds
//! finished work.
//!
//! ```text
//! DIR/study.json              the plan's case list in order (index, hash, configuration)
//! DIR/plan.toml               the plan last run into DIR
//! DIR/cases/<hash>/case.json  the case's configuration (written first)
//! DIR/cases/<hash>/…          what the protocol's command writes (CSVs, .vtu)
//! DIR/cases/<hash>/summary.json   written last, atomically: the case is finished
//! DIR/cases/<hash>/error.json     a case that failed (recomputed on the next run)
//! ```
//!
//! Every file is written atomically (`.name.ridgesim-tmp.<pid>`, then renamed), so a run killed at any
//! moment leaves complete files and at most stray temp files of ridgesim in the directory of the case in
//! progress; those are removed when a run of that case's shard starts.

use super::plan::{Case, CaseConfig};
use crate::error::InputError;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Hex digits of the case hash (of SHA-256's 64).
pub const HASH_DIGITS: usize = 16;

/// The canonical serialisation of a configuration: compact JSON, fields in declaration order,
/// floats in their shortest round-trip form.
pub fn canonical(config: &CaseConfig) -> String {
    serde_json::to_string(config).expect("a case configuration serialises")
}

/// The case's hash: the first 16 hex digits of SHA-256 of [`canonical`].
pub fn case_hash(config: &CaseConfig) -> String {
    let digest = Sha256::digest(canonical(config).as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect::<String>()[..HASH_DIGITS].to_string()
}

/// `case.json`: the configuration behind a case directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseFile {
    /// The hash (the directory's name).
    pub hash: String,
    /// The configuration.
    pub config: CaseConfig,
}

/// `error.json`: why a case failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseError {
    /// The error's message.
    pub message: String,
    /// Its exit code class: 2 input, 1 computation, 3 I/O.
    pub exit_code: u8,
}

/// One case of `study.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyCase {
    /// Position in the plan's order.
    pub index: usize,
    /// Its hash.
    pub hash: String,
    /// Its configuration.
    pub config: CaseConfig,
}

/// `study.json`: the plan's cases in order (what `collect` merges).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyIndex {
    /// The ridgesim version that wrote it.
    pub ridgesim_version: String,
    /// The plan's name.
    pub name: String,
    /// The protocol (`relax`, `buckle`, `modes`).
    pub protocol: String,
    /// The cases.
    pub cases: Vec<StudyCase>,
}

/// What the store holds for one case.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseState {
    /// No directory, or one without a summary or an error.
    Missing,
    /// `summary.json` exists.
    Finished,
    /// `error.json` exists (and no summary).
    Failed(CaseError),
}

/// A results store rooted at a directory.
#[derive(Clone, Debug)]
pub struct Store {
    /// The root.
    pub dir: PathBuf,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> crate::Error + '_ {
    move |e| crate::Error::io(path, e)
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<(), crate::Error> {
    let text = serde_json::to_string_pretty(value).map_err(|e| crate::Error::Failed(format!("{}: {e}", path.display())))?;
    crate::io::write_atomic(path, text.as_bytes()).map_err(io(path))
}

/// Largest store file read (study.json lists every case, ≈ 1 KB each, at most
/// [`crate::study::plan::MAX_CASES`] of them; a case's summary is a few KB).
const MAX_STORE_FILE_BYTES: u64 = 1 << 28;

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Option<T>, crate::Error> {
    match crate::io::read_text_capped(path, MAX_STORE_FILE_BYTES) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| InputError::new("out", format!("{} cannot be read ({e}); remove it to recompute", path.display())).into()),
        Err(crate::io::CappedReadError::NotFound(_)) => Ok(None),
        Err(e) => Err(e.into_error(path, "out")),
    }
}

impl Store {
    /// The store at `dir` (nothing is touched).
    pub fn new(dir: impl Into<PathBuf>) -> Store {
        Store { dir: dir.into() }
    }

    /// The directory of the case with `hash`.
    pub fn case_dir(&self, hash: &str) -> PathBuf {
        self.dir.join("cases").join(hash)
    }

    /// `study.json`.
    pub fn index_path(&self) -> PathBuf {
        self.dir.join("study.json")
    }

    /// Write `study.json` (and the plan's text as `plan.toml`) for `cases`. Shards of one plan
    /// write the same contents.
    pub fn write_index(&self, name: &str, protocol: &str, cases: &[Case], plan_text: Option<&str>) -> Result<StudyIndex, crate::Error> {
        let index = StudyIndex {
            ridgesim_version: crate::VERSION.into(),
            name: name.into(),
            protocol: protocol.into(),
            cases: cases.iter().map(|c| StudyCase { index: c.index, hash: case_hash(&c.config), config: c.config.clone() }).collect(),
        };
        std::fs::create_dir_all(self.dir.join("cases")).map_err(io(&self.dir))?;
        // Written only when they change: the shards of one plan (array tasks started together,
        // perhaps on several hosts sharing the file system) find them written already.
        let unchanged = |p: &Path, bytes: &[u8]| std::fs::read(p).is_ok_and(|old| old == bytes);
        if let Some(text) = plan_text {
            let p = self.dir.join("plan.toml");
            if !unchanged(&p, text.as_bytes()) {
                crate::io::write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
            }
        }
        let p = self.index_path();
        let text = serde_json::to_string_pretty(&index).map_err(|e| crate::Error::Failed(format!("{}: {e}", p.display())))?;
        if !unchanged(&p, text.as_bytes()) {
            crate::io::write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
        }
        Ok(index)
    }

    /// Read `study.json`. Every case's hash must be the hash of its configuration: the case
    /// directories are named by it, so an edited hash (`../../outside`) would lead the readers
    /// out of the store.
    pub fn read_index(&self) -> Result<StudyIndex, crate::Error> {
        let p = self.index_path();
        let index: StudyIndex = read_json(&p)?.ok_or_else(|| {
            InputError::new(
                "dir",
                format!("{} has no study.json: not a study store (run `ridgesim sweep` into it first)", self.dir.display()),
            )
        })?;
        for case in &index.cases {
            let expected = case_hash(&case.config);
            if case.hash != expected {
                return Err(InputError::new(
                    "dir",
                    format!(
                        "{}: case {} has hash {:?}, not its configuration's {expected}; the index was edited (rerun `ridgesim sweep` to rewrite it)",
                        p.display(),
                        case.index,
                        case.hash.chars().take(80).collect::<String>()
                    ),
                )
                .into());
            }
        }
        Ok(index)
    }

    /// The case's lock (an advisory `flock` on its directory, [`crate::io::lock_directory`]),
    /// held while a sweep computes it; None while another process holds it.
    pub fn lock_case(&self, hash: &str) -> Result<Option<crate::io::DirLock>, crate::Error> {
        let dir = self.own_dir(hash)?;
        crate::io::lock_directory(&dir).map_err(io(&dir))
    }

    /// Refuse a case directory (or the store's `cases/`) that is a symbolic link: the store
    /// writes and reads only inside itself.
    fn own_dir(&self, hash: &str) -> Result<PathBuf, crate::Error> {
        if hash.len() != HASH_DIGITS || !hash.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(InputError::new("dir", format!("{hash:?} is not a case hash ({HASH_DIGITS} hex digits)")).into());
        }
        let dir = self.case_dir(hash);
        for d in [self.dir.join("cases"), dir.clone()] {
            if std::fs::symlink_metadata(&d).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(InputError::new(
                    "dir",
                    format!(
                        "{} is a symbolic link; a study store writes and reads only its own directories (replace it by a directory)",
                        d.display()
                    ),
                )
                .into());
            }
        }
        Ok(dir)
    }

    /// Make the case's directory ready to compute into: check that a `case.json` there is this
    /// configuration (else refuse: the directory belongs to another case), remove stray
    /// temp files of ridgesim ([`Store::clean_tmp`]) and an old `error.json`, and write `case.json`.
    pub fn prepare(&self, hash: &str, config: &CaseConfig) -> Result<PathBuf, crate::Error> {
        let dir = self.own_dir(hash)?;
        self.check(hash, config)?;
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        self.clean_tmp(hash)?;
        let err = dir.join("error.json");
        if err.exists() {
            std::fs::remove_file(&err).map_err(io(&err))?;
        }
        write_json(&dir.join("case.json"), &CaseFile { hash: hash.into(), config: config.clone() })?;
        Ok(dir)
    }

    /// Refuse a case directory whose `case.json` is another configuration than `config`.
    pub fn check(&self, hash: &str, config: &CaseConfig) -> Result<(), crate::Error> {
        let path = self.own_dir(hash)?.join("case.json");
        let Some(existing) = read_json::<serde_json::Value>(&path)? else { return Ok(()) };
        let expected = serde_json::to_value(CaseFile { hash: hash.into(), config: config.clone() }).unwrap_or_default();
        if existing != expected {
            return Err(InputError::new(
                "out",
                format!(
                    "{} describes another configuration than the case with hash {hash}; the store is inconsistent (remove that directory to recompute the case)",
                    path.display()
                ),
            )
            .into());
        }
        Ok(())
    }

    /// Remove stray temp files of interrupted writes in a case's directory: only ridgesim's
    /// own, of processes that no longer run ([`crate::io::commit::is_stale_temp`]).
    pub fn clean_tmp(&self, hash: &str) -> Result<usize, crate::Error> {
        let dir = self.own_dir(hash)?;
        let entries = match std::fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
            Err(e) => return Err(crate::Error::io(&dir, e)),
        };
        let mut n = 0;
        for entry in entries {
            let entry = entry.map_err(io(&dir))?;
            if entry.file_name().to_str().is_some_and(|name| crate::io::commit::is_stale_temp(&dir, name)) {
                std::fs::remove_file(entry.path()).map_err(io(&dir))?;
                n += 1;
            }
        }
        Ok(n)
    }

    /// What the store holds for the case (a `case.json` of another configuration is an error).
    pub fn state(&self, hash: &str, config: &CaseConfig) -> Result<CaseState, crate::Error> {
        self.check(hash, config)?;
        let dir = self.own_dir(hash)?;
        if dir.join("summary.json").is_file() {
            return Ok(CaseState::Finished);
        }
        Ok(match read_json::<CaseError>(&dir.join("error.json"))? {
            Some(e) => CaseState::Failed(e),
            None => CaseState::Missing,
        })
    }

    /// Record that a case failed.
    pub fn write_error(&self, hash: &str, error: &crate::Error) -> Result<(), crate::Error> {
        let e = CaseError { message: error.to_string(), exit_code: error.class().exit_code() };
        write_json(&self.case_dir(hash).join("error.json"), &e)
    }

    /// The case's `summary.json` as JSON (None while it is not finished).
    pub fn summary(&self, hash: &str) -> Result<Option<serde_json::Value>, crate::Error> {
        read_json(&self.own_dir(hash)?.join("summary.json"))
    }
}
