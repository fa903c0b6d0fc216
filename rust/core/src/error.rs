//! The core crate's one error type. Every public entry checks sizes and finiteness and
//! returns one of these; numerical failure (a matrix that is not positive definite, a
//! diverging state) is an error value, never a panic.

use thiserror::Error;

/// Errors of the simulation core.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// An input had the wrong length.
    #[error("{name}: expected length {expected}, got {got}")]
    SizeMismatch {
        /// Which argument.
        name: String,
        /// Expected length.
        expected: usize,
        /// Length received.
        got: usize,
    },
    /// An input held NaN or infinity.
    #[error("{name}[{index}] is {value}, expected a finite number")]
    NonFinite {
        /// Which argument.
        name: String,
        /// Index of the first bad entry.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A parameter outside its valid range.
    #[error("{name} = {value}: expected {expected}")]
    InvalidParameter {
        /// Which parameter.
        name: String,
        /// The value given, as text.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A model file (TOML) that does not parse or fails validation.
    #[error("{file}: field `{field}` = {value}: {expected}")]
    Config {
        /// The file (or `<string>`).
        file: String,
        /// Dotted path of the field, e.g. `joints[2].link.mass`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A URDF that does not parse or does not describe a supported arm.
    #[error("{file}: {message}")]
    Urdf {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        message: String,
    },
    /// The simulation diverged (NaN, infinity or a joint speed above the model's limit).
    #[error("simulation diverged at t = {time} s: {detail}")]
    Divergence {
        /// Simulation time of the failed step (s).
        time: f64,
        /// What was detected.
        detail: String,
    },
    /// A matrix that should be symmetric positive definite is not.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
    },
    /// A simulator or environment used out of order (e.g. step before reset).
    #[error("{0}")]
    State(String),
}

/// Result alias of the core crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Check the length of an input slice.
pub fn check_len(name: &str, x: &[f64], expected: usize) -> Result<()> {
    if x.len() != expected {
        return Err(Error::SizeMismatch { name: name.to_string(), expected, got: x.len() });
    }
    Ok(())
}

/// Check that every entry of an input slice is finite.
pub fn check_finite(name: &str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { name: name.to_string(), index, value: x[index] }),
        None => Ok(()),
    }
}

/// Length and finiteness together: the check at every public entry.
pub fn check_vec(name: &str, x: &[f64], expected: usize) -> Result<()> {
    check_len(name, x, expected)?;
    check_finite(name, x)
}
