//! Errors that name what the user did and the allowed range.

/// A configuration value out of range: names the option and what is allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct InputError {
    pub field: String,
    pub message: String,
}

impl InputError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        InputError { field: field.into(), message: message.into() }
    }
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "invalid --{}: {}", self.field, self.message)
    }
}

impl std::error::Error for InputError {}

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
