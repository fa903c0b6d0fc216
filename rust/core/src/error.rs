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
    /// A computation on finite inputs produced NaN or infinity (inputs too large for finite
    /// arithmetic, e.g. |q̇| = 1e300): never returned silently.
    #[error("{what}: result[{index}] is {value}: the inputs are too large for finite arithmetic")]
    NonFiniteResult {
        /// Which computation.
        what: String,
        /// Index of the first bad entry of the (flattened) result.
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
    #[error("{file}: {field} = {value}: {expected}")]
    Urdf {
        /// The file (or `<string>`).
        file: String,
        /// The element and attribute, e.g. `link 'forearm' inertial mass`, or `document`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What was expected, or what is wrong.
        expected: String,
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

/// Check that every entry of a computed result is finite (a [`Error::NonFiniteResult`] otherwise).
pub fn check_result(what: &str, x: &[f64]) -> Result<()> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFiniteResult { what: what.to_string(), index, value: x[index] }),
        None => Ok(()),
    }
}

/// The most memory (bytes) one request may ask the core to allocate: 1 GiB.
pub const MAX_ALLOCATION_BYTES: f64 = (1u64 << 30) as f64;

/// Refuse a request that would allocate more than [`MAX_ALLOCATION_BYTES`]: `bytes` is what it
/// needs, `name` and `value` the argument that sets it.
pub fn check_allocation(name: &str, value: f64, bytes: f64) -> Result<()> {
    if bytes.is_finite() && bytes <= MAX_ALLOCATION_BYTES {
        return Ok(());
    }
    Err(Error::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        expected: format!(
            "a request needing at most {} MiB (this one needs {:.3e} bytes)",
            MAX_ALLOCATION_BYTES / (1u64 << 20) as f64,
            bytes
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allocation_limit_names_the_argument_and_the_limit() {
        assert!(check_allocation("duration", 10.0, 1e6).is_ok());
        assert!(check_allocation("duration", 10.0, MAX_ALLOCATION_BYTES).is_ok());
        let e = check_allocation("duration", 1e12, 1.92e17).unwrap_err().to_string();
        assert!(e.starts_with("duration = 1000000000000") && e.contains("1024 MiB") && e.contains("1.920e17"), "{e}");
        assert!(check_allocation("rows", 1.0, f64::INFINITY).is_err());
        assert!(check_allocation("rows", 1.0, f64::NAN).is_err());
    }

    #[test]
    fn non_finite_results_name_the_computation_and_index() {
        assert!(check_result("rnea", &[1.0, 2.0]).is_ok());
        let e = check_result("rnea", &[1.0, f64::INFINITY]).unwrap_err();
        assert_eq!(e, Error::NonFiniteResult { what: "rnea".into(), index: 1, value: f64::INFINITY });
        assert!(e.to_string().starts_with("rnea: result[1] is inf"));
    }
}
