//! Argument conversion: numpy float64 arrays (fast path) or any array-like, checked for
//! length and finiteness, copied into stack buffers (no allocation for dof ≤ 12).

use crate::errors::to_py;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use uwarm_core::error::check_finite;
use uwarm_core::Error;

/// Stack buffer for one joint vector.
pub type Buf = [f64; uwarm_core::model::MAX_DOF];

/// Read a 1-D vector of exactly `n` finite floats into `buf`.
pub fn read_into(obj: &Bound<'_, PyAny>, name: &str, n: usize, buf: &mut Buf) -> PyResult<()> {
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        // SAFETY: the slice is read and copied at once while we hold the GIL, so no Python
        // code can resize or write the array meanwhile. This skips rust-numpy's dynamic
        // borrow tracking, which costs more than the dynamics of a 6-DOF arm.
        if let Ok(s) = unsafe { arr.as_slice() } {
            return fill(s, name, n, buf);
        }
    }
    let v = to_vec(obj, name)?;
    fill(&v, name, n, buf)
}

fn fill(s: &[f64], name: &str, n: usize, buf: &mut Buf) -> PyResult<()> {
    if s.len() != n {
        return Err(to_py(Error::SizeMismatch { name: name.into(), expected: n, got: s.len() }));
    }
    check_finite(name, s).map_err(to_py)?;
    buf[..n].copy_from_slice(s);
    Ok(())
}

/// Any 1-D array-like of floats to a Vec (not checked for finiteness).
pub fn to_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj, "float64")).map_err(|_| {
        crate::errors::invalid(name, short_repr(obj), "an array-like of floats")
    })?;
    let arr = arr.cast::<PyArray1<f64>>().map_err(|_| {
        let ndim = arr.cast::<numpy::PyUntypedArray>().map(|a| a.ndim()).unwrap_or(0);
        to_py(Error::InvalidParameter {
            name: name.into(),
            value: format!("an array with {ndim} dimensions"),
            expected: "a 1-D array".into(),
        })
    })?;
    let ro = arr.readonly();
    Ok(ro.as_array().iter().copied().collect())
}

/// A finite 1-D vector of length `n` as a Vec.
pub fn vec_n(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let mut b: Buf = [0.0; uwarm_core::model::MAX_DOF];
    if n > b.len() {
        let v = to_vec(obj, name)?;
        uwarm_core::error::check_vec(name, &v, n).map_err(to_py)?;
        return Ok(v);
    }
    read_into(obj, name, n, &mut b)?;
    Ok(b[..n].to_vec())
}

/// A finite 2-D (rows × cols) array as a row-major Vec, with its shape.
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, usize, usize)> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|_| crate::errors::invalid(name, short_repr(obj), "a 2-D array-like of floats"))?;
    let arr = arr.cast::<numpy::PyArray2<f64>>().map_err(|_| {
        crate::errors::invalid(name, short_repr(obj), "a 2-D array (harmonics × dof)")
    })?;
    let ro = arr.readonly();
    let a = ro.as_array();
    let (r, c) = (a.nrows(), a.ncols());
    let v: Vec<f64> = a.iter().copied().collect();
    check_finite(name, &v).map_err(to_py)?;
    Ok((v, r, c))
}

/// A short repr for error messages.
pub fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    let s = obj.repr().map(|r| r.to_string()).unwrap_or_else(|_| "<unprintable>".into());
    if s.chars().count() > 80 {
        format!("{}…", s.chars().take(80).collect::<String>())
    } else {
        s
    }
}
