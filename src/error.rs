//! Errors. Each module has its own error enum (built with `thiserror`, carrying its source);
//! [`Error`] gathers them for callers that run a whole job, and [`Error::class`] says which of
//! the three failure classes an error is — the CLI turns the class into its exit code in one
//! place (`cli::exit_code`): 2 = bad input, 1 = the computation failed, 3 = I/O failure.

use std::path::PathBuf;

/// A configuration value out of range: names the option and what is allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid --{field}: {message}")]
pub struct InputError {
    /// The option or configuration field, as the CLI spells it (`lambda`, `at-delta`, …).
    pub field: String,
    /// What was wrong and what is allowed.
    pub message: String,
}

impl InputError {
    /// An error naming `field`, with a message that says what is allowed.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        InputError { field: field.into(), message: message.into() }
    }
}

/// The three classes of failure, each with its exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorClass {
    /// Bad input: an option, a configuration or an input file that cannot be used (exit 2).
    Input,
    /// The computation failed: no convergence, an unstable state, no buckling (exit 1).
    Computation,
    /// Reading or writing a file failed (exit 3).
    Io,
}

impl ErrorClass {
    /// The process exit code of this class.
    pub fn exit_code(self) -> u8 {
        match self {
            ErrorClass::Input => 2,
            ErrorClass::Computation => 1,
            ErrorClass::Io => 3,
        }
    }
}

/// Any error of a whole job (relax, buckle, modes, a study), with its cause.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A valid configuration whose mesh or sheet cannot be built.
    #[error("building the ridge: {0}")]
    Build(#[from] crate::sheet::SheetError),
    /// A minimisation failed.
    #[error(transparent)]
    Minimize(#[from] crate::solve::MinimizeError),
    /// A load path failed.
    #[error(transparent)]
    Load(#[from] crate::load::LoadError),
    /// A normal-mode computation failed.
    #[error(transparent)]
    Modes(#[from] crate::modes::ModeError),
    /// The computation ended but its result is not one (not converged, not certified, never
    /// buckled); the message says what was written.
    #[error("{0}")]
    Failed(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A .vtu file could not be read or written.
    #[error(transparent)]
    Vtu(#[from] crate::io::vtu::VtuError),
}

impl Error {
    /// Which class of failure this is (and so the CLI's exit code).
    pub fn class(&self) -> ErrorClass {
        match self {
            Error::Input(_) | Error::Build(_) => ErrorClass::Input,
            Error::Minimize(_) | Error::Failed(_) => ErrorClass::Computation,
            Error::Load(e) => e.class(),
            Error::Modes(e) => e.class(),
            Error::Io { .. } => ErrorClass::Io,
            Error::Vtu(e) => e.class(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io { path: path.into(), source }
    }
}

/// Check a positive finite number, naming the field on failure.
pub fn positive(field: &str, value: f64) -> Result<f64, InputError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(InputError::new(field, format!("got {value}, must be a finite number > 0")))
    }
}

/// Check a finite number in [lo, hi], naming the field on failure.
pub fn in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<f64, InputError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(InputError::new(field, format!("got {value}, allowed {lo} ≤ {field} ≤ {hi}")))
    }
}

/// Check every item of a list option with `check`, and reject duplicates; names the option
/// and the item's position.
pub fn list<T: PartialEq + std::fmt::Display + Copy>(
    field: &str,
    items: &[T],
    mut check: impl FnMut(T) -> Result<T, InputError>,
) -> Result<(), InputError> {
    for (i, &x) in items.iter().enumerate() {
        check(x).map_err(|e| InputError::new(field, format!("item {} ({x}): {}", i + 1, e.message)))?;
        if items[..i].contains(&x) {
            return Err(InputError::new(field, format!("item {} ({x}) repeats an earlier item", i + 1)));
        }
    }
    Ok(())
}
