//! Argument conversion at the Python boundary, in one place.
//!
//! - Arrays: numpy float64 arrays (fast path) or any array-like of real numbers, checked for
//!   dtype (complex, string and object arrays are refused, never truncated), shape, length and
//!   finiteness, copied into stack buffers (no allocation for dof ≤ 12). The caller passes the
//!   argument's name.
//! - Scalars and small values: the argument types [`Real`], [`Vec3`], [`PathArg`], [`Seed`],
//!   [`Count`], [`Flag`], [`Text`], [`RealList`], [`FlagList`] replace PyO3's own extraction
//!   (whose messages name no argument: "must be real number, not str"). Their errors are
//!   `underwater_arm.errors` exceptions saying what was expected and what was given; PyO3 then
//!   tells the exception which argument it was processing (`add_note("while processing
//!   'x'")`), and `InputError.add_note` puts that name in front of the message and in `.name`
//!   (python/underwater_arm/errors.py). So every message names the argument.

use crate::errors::{to_py, unnamed};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyFloat, PyInt, PyString};
use uwarm_core::error::check_finite;
use uwarm_core::Error;

/// Stack buffer for one joint vector.
pub type Buf = [f64; uwarm_core::model::MAX_DOF];

/// A short description of a value for messages: its type and a short repr.
pub fn describe(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "object".into());
    format!("{ty} {}", short_repr(obj))
}

/// A real scalar: float, int or a numpy real scalar. Bool, complex, str and anything else are
/// refused (`InputTypeError`); an int too large for a float is an `InvalidParameterError`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Real(pub f64);

impl<'py> FromPyObject<'_, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(f) = obj.cast::<PyFloat>() {
            return Ok(Real(f.value()));
        }
        let refuse = || unnamed("InputTypeError", "a real number (float or int)", describe(&obj));
        if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyComplex>() || obj.is_instance_of::<PyString>() {
            return Err(refuse());
        }
        if obj.is_instance_of::<PyInt>() {
            return obj.extract::<f64>().map(Real).map_err(|_| {
                unnamed("InvalidParameterError", "a real number within ±1.8e308", describe(&obj))
            });
        }
        // numpy scalars: only real kinds (a complex scalar's __float__ would drop the imaginary part).
        if let Ok(dtype) = obj.getattr("dtype") {
            let kind: String = dtype.getattr("kind").and_then(|k| k.extract()).unwrap_or_default();
            if !matches!(kind.as_str(), "f" | "i" | "u") || obj.getattr("ndim").and_then(|d| d.extract::<usize>()).unwrap_or(1) != 0 {
                return Err(refuse());
            }
        } else if obj.hasattr("imag").unwrap_or(false) && !obj.hasattr("__index__").unwrap_or(false) {
            // Other complex-like numbers.
            let imag = obj.getattr("imag").and_then(|i| i.extract::<f64>()).unwrap_or(1.0);
            if imag != 0.0 {
                return Err(refuse());
            }
        }
        obj.extract::<f64>().map(Real).map_err(|_| refuse())
    }
}

/// Three real numbers (a tuple, list or array), e.g. a gravity or current vector; finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vec3(pub [f64; 3]);

impl<'py> FromPyObject<'_, 'py> for Vec3 {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let v = real_array(&obj).map_err(|r| r.unnamed())?;
        if v.ndim != 1 || v.data.len() != 3 {
            return Err(unnamed("ShapeError", "3 real numbers", format!("shape {:?}", v.shape)));
        }
        if let Some(x) = v.data.iter().find(|x| !x.is_finite()) {
            return Err(unnamed("NonFiniteError", "3 finite numbers", format!("{x} in {:?}", v.data)));
        }
        Ok(Vec3([v.data[0], v.data[1], v.data[2]]))
    }
}

/// A file path: str or os.PathLike (bytes are refused: the paths are text).
#[derive(Debug, Clone, PartialEq)]
pub struct PathArg(pub std::path::PathBuf);

impl<'py> FromPyObject<'_, 'py> for PathArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let refuse = || unnamed("InputTypeError", "a path (str or os.PathLike)", describe(&obj));
        let py = obj.py();
        let s = py.import("os").and_then(|os| os.call_method1("fspath", (&*obj,))).map_err(|_| refuse())?;
        let s: String = s.extract().map_err(|_| refuse())?;
        Ok(PathArg(s.into()))
    }
}

/// An integer in [lo, hi] from an int or numpy integer (not bool, not float).
fn bounded_int(obj: &Borrowed<'_, '_, PyAny>, expected: &str, hi: u128) -> PyResult<u128> {
    let refuse_type = || unnamed("InputTypeError", expected, describe(obj));
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyFloat>() {
        return Err(refuse_type());
    }
    let idx = obj.call_method0("__index__").map_err(|_| refuse_type())?;
    match idx.extract::<i128>() {
        Ok(v) if v >= 0 && (v as u128) <= hi => Ok(v as u128),
        _ => Err(unnamed("InvalidParameterError", expected, short_repr(&idx))),
    }
}

/// A seed: an integer in [0, 2⁶⁴ − 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seed(pub u64);

impl<'py> FromPyObject<'_, 'py> for Seed {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        bounded_int(&obj, "an integer seed in [0, 2**64 - 1]", u64::MAX as u128).map(|v| Seed(v as u64))
    }
}

/// A count or size: an integer in [0, 2⁶³ − 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Count(pub usize);

impl<'py> FromPyObject<'_, 'py> for Count {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        bounded_int(&obj, "a non-negative integer", (isize::MAX as u128).min(usize::MAX as u128)).map(|v| Count(v as usize))
    }
}

/// A flag: bool or numpy.bool_.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flag(pub bool);

impl<'py> FromPyObject<'_, 'py> for Flag {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        obj.extract::<bool>().map(Flag).map_err(|_| unnamed("InputTypeError", "a bool", describe(&obj)))
    }
}

/// A string.
#[derive(Debug, Clone, PartialEq)]
pub struct Text(pub String);

impl<'py> FromPyObject<'_, 'py> for Text {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        match obj.cast::<PyString>() {
            Ok(s) => Ok(Text(s.to_str().map_err(|_| unnamed("InputTypeError", "a str", describe(&obj)))?.to_string())),
            Err(_) => Err(unnamed("InputTypeError", "a str", describe(&obj))),
        }
    }
}

/// A 1-D list of real numbers (any length; finiteness is the callee's).
#[derive(Debug, Clone, PartialEq)]
pub struct RealList(pub Vec<f64>);

impl<'py> FromPyObject<'_, 'py> for RealList {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let v = real_array(&obj).map_err(|r| r.unnamed())?;
        if v.ndim != 1 {
            return Err(unnamed("ShapeError", "a 1-D sequence of real numbers", format!("shape {:?}", v.shape)));
        }
        Ok(RealList(v.data))
    }
}

/// A 1-D list of bools.
#[derive(Debug, Clone, PartialEq)]
pub struct FlagList(pub Vec<bool>);

impl<'py> FromPyObject<'_, 'py> for FlagList {
    type Error = PyErr;
    fn extract(obj: Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let refuse = || unnamed("InputTypeError", "a sequence of bools", describe(&obj));
        if obj.is_instance_of::<PyString>() {
            return Err(refuse());
        }
        let mut out = vec![];
        for item in obj.try_iter().map_err(|_| refuse())? {
            let item = item.map_err(|_| refuse())?;
            out.push(item.extract::<bool>().map_err(|_| refuse())?);
        }
        Ok(FlagList(out))
    }
}

/// `#[pyo3(from_py_with = convert::real)]`: a [`Real`] as f64 (so that the signature's default
/// stays a literal that PyO3 can show in `__text_signature__`). Likewise `flag`, `seed`, `count`.
pub fn real(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    obj.extract::<Real>().map(|r| r.0)
}
/// A [`Flag`] as bool.
pub fn flag(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    obj.extract::<Flag>().map(|r| r.0)
}
/// A [`Seed`] as u64.
pub fn seed(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    obj.extract::<Seed>().map(|r| r.0)
}
/// A [`Count`] as usize.
pub fn count(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    obj.extract::<Count>().map(|r| r.0)
}

/// Why an array-like was refused, before the argument's name is known.
pub struct Refusal {
    cls: &'static str,
    expected: String,
    got: String,
}

impl Refusal {
    fn unnamed(self) -> PyErr {
        unnamed(self.cls, &self.expected, self.got)
    }
    fn named(self, name: &str) -> PyErr {
        crate::errors::named(self.cls, name, &self.expected, self.got)
    }
}

/// A real array-like as a flat row-major Vec with its shape.
pub struct RealArray {
    /// The entries, row-major.
    pub data: Vec<f64>,
    /// Number of dimensions.
    pub ndim: usize,
    /// Shape.
    pub shape: Vec<usize>,
}

/// Any array-like of real numbers (bool, int, float dtypes) as float64; complex, str, bytes,
/// object and other dtypes are refused, never truncated or parsed.
pub fn real_array(obj: &Bound<'_, PyAny>) -> Result<RealArray, Refusal> {
    let refuse = |got: String| Refusal { cls: "InputTypeError", expected: "an array-like of real numbers".into(), got };
    let py = obj.py();
    let np = py.import("numpy").map_err(|_| refuse("numpy unavailable".into()))?;
    if obj.is_instance_of::<PyString>() {
        return Err(refuse(describe(obj)));
    }
    let arr = np.call_method1("asarray", (obj,)).map_err(|_| refuse(describe(obj)))?;
    let dtype = arr.getattr("dtype").map_err(|_| refuse(describe(obj)))?;
    let kind: String = dtype.getattr("kind").and_then(|k| k.extract()).unwrap_or_default();
    if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        let what = match kind.as_str() {
            "c" => "complex numbers".to_string(),
            _ => format!("dtype {}", dtype.str().map(|s| s.to_string()).unwrap_or_default()),
        };
        return Err(refuse(format!("{what}: {}", short_repr(obj))));
    }
    // No copy when it is float64 already (copy=False); the data are copied once below.
    let kw = pyo3::types::PyDict::new(py);
    kw.set_item("copy", false).map_err(|_| refuse(describe(obj)))?;
    let arr = arr.call_method("astype", ("float64",), Some(&kw)).map_err(|_| refuse(describe(obj)))?;
    let untyped = arr.cast::<numpy::PyUntypedArray>().map_err(|_| refuse(describe(obj)))?;
    let shape = untyped.shape().to_vec();
    let ndim = shape.len();
    let flat = arr.call_method0("ravel").map_err(|_| refuse(describe(obj)))?;
    let flat = flat.cast::<PyArray1<f64>>().map_err(|_| refuse(describe(obj)))?;
    let ro = flat.readonly();
    // One memcpy when contiguous (ravel of a C-ordered array is a view), else element by element.
    let data = match ro.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => ro.as_array().iter().copied().collect(),
    };
    Ok(RealArray { data, ndim, shape })
}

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

/// Any 1-D array-like of real numbers to a Vec (not checked for finiteness).
pub fn to_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = real_array(obj).map_err(|r| r.named(name))?;
    if a.ndim != 1 {
        return Err(to_py(Error::InvalidParameter {
            name: name.into(),
            value: format!("an array with {} dimensions", a.ndim),
            expected: "a 1-D array".into(),
        }));
    }
    Ok(a.data)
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

/// A finite 2-D (rows × cols) array as row-major entries, with its shape (C-ordered float64
/// copied at once into a reused buffer, [`Spare`]; any other layout or real dtype element by element).
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Spare, usize, usize)> {
    if let Ok(arr) = obj.cast::<PyArray2<f64>>() {
        // SAFETY: as in `read_into`: read and copied at once while we hold the GIL (row-major only).
        if let (true, Ok(s)) = (arr.is_c_contiguous(), unsafe { arr.as_slice() }) {
            check_finite(name, s).map_err(to_py)?;
            let mut data = Spare::take();
            data.0.extend_from_slice(s);
            return Ok((data, arr.shape()[0], arr.shape()[1]));
        }
    }
    let a = real_array(obj).map_err(|r| r.named(name))?;
    if a.ndim != 2 {
        return Err(crate::errors::invalid(name, format!("an array of shape {:?}", a.shape), "a 2-D array"));
    }
    check_finite(name, &a.data).map_err(to_py)?;
    Ok((a.data.into(), a.shape[0], a.shape[1]))
}

/// The (r, c) float64 array of the row-major entries `v` (r·c of them), by one copy. (Built row
/// by row, as it was, a 5 000-step rollout's two outputs took 10 000 small allocations.)
pub fn to_2d<'py>(py: Python<'py>, v: &[f64], r: usize, c: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_slice(py, v).reshape([r, c])
}

/// [`to_2d`] taking `v` over, without a copy.
pub fn vec_2d<'py>(py: Python<'py>, v: Vec<f64>, r: usize, c: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, v).reshape([r, c])
}

/// Joint vectors, one (shape (n,)) or a batch (shape (rows, n)), row-major: finite if copied,
/// checked as they are read if read in place ([`rows`]).
pub struct Rows<'a> {
    /// The entries.
    data: RowData<'a>,
    /// `None` for a single vector, `Some(rows)` for a batch.
    pub rows: Option<usize>,
}

/// The entries of [`Rows`]: copied, or a C-ordered float64 array's own, read in place.
enum RowData<'a> {
    Copied(Spare),
    /// The array's entries, with rust-numpy's shared borrow of it held as long as they are read
    /// (so no Rust extension that borrows through rust-numpy can write the array meanwhile).
    InPlace(&'a [f64], #[allow(dead_code)] numpy::PyReadonlyArray2<'a, f64>),
}

/// Buffers of batched inputs kept for reuse on this thread: at most [`SPARE_COUNT`] of them,
/// [`SPARE_BYTES`] in all (so at most 64 MB stays allocated after a call; 10⁶ rows of a 6-DOF
/// arm are 48 MB an input). A batch's inputs copied into fresh memory are fresh pages, and the
/// allocator gives large freed blocks back to the system, so every call faulted them in again:
/// 436 page faults and a quarter of the CPU time of a 10⁴-row `inverse_dynamics`
/// (docs/performance.md, 22 Dec, evening). The buffers are only ever read while the caller
/// holds them, so reuse changes no value.
const SPARE_COUNT: usize = 8;
const SPARE_BYTES: usize = 64 << 20;

thread_local! {
    static SPARES: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A buffer from this thread's spares (empty, some capacity), returned to them when dropped.
pub struct Spare(Vec<f64>);

impl Spare {
    fn take() -> Spare {
        Spare(SPARES.with(|s| s.borrow_mut().pop()).unwrap_or_default())
    }

    /// The entries as a Vec of their own (the buffer is not returned to the spares).
    pub fn into_vec(mut self) -> Vec<f64> {
        std::mem::take(&mut self.0)
    }
}

impl From<Vec<f64>> for Spare {
    fn from(v: Vec<f64>) -> Spare {
        Spare(v)
    }
}

impl std::ops::Deref for Spare {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

impl Drop for Spare {
    fn drop(&mut self) {
        let mut v = std::mem::take(&mut self.0);
        if v.capacity() == 0 {
            return;
        }
        v.clear();
        // `try_with`: a buffer dropped while the thread's storage is torn down is just freed.
        let _ = SPARES.try_with(|s| {
            let mut s = s.borrow_mut();
            let kept: usize = s.iter().map(|b| b.capacity() * 8).sum();
            if s.len() < SPARE_COUNT && kept + v.capacity() * 8 <= SPARE_BYTES {
                s.push(v);
            }
        });
    }
}

impl Rows<'_> {
    fn entries(&self) -> &[f64] {
        match &self.data {
            RowData::Copied(s) => s,
            RowData::InPlace(s, _) => s,
        }
    }

    /// The rows as a [`uwarm_core::pack::Strided`] argument (stride 0 if not batched).
    pub fn strided(&self, n: usize) -> uwarm_core::pack::Strided<'_> {
        uwarm_core::pack::Strided { data: self.entries(), stride: if self.rows.is_some() { n } else { 0 } }
    }
}

/// Read `(n,)` or `(rows, n)` real numbers, finite. A C-ordered float64 `(rows, n)` array is
/// read in place, without a copy, for as long as the `Rows` lives, and its entries are checked
/// as the batch reads them ([`crate::batch::run_packed`]: the first non-finite entry is named as
/// here, before any error of the computation); any other input is copied and checked here. The
/// batched analysis reads the array without the GIL, as numpy's own functions read their
/// operands (docs/performance.md, 24 Dec, sixth session).
pub fn rows<'a>(obj: &'a Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Rows<'a>> {
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        let mut b: Buf = [0.0; uwarm_core::model::MAX_DOF];
        if n <= b.len() {
            read_into(arr.as_any(), name, n, &mut b)?;
            return Ok(Rows { data: RowData::Copied(b[..n].to_vec().into()), rows: None });
        }
    }
    if let Ok(arr) = obj.cast::<PyArray2<f64>>() {
        // Row-major only (`as_slice` also accepts Fortran order, whose slice is column by
        // column). rust-numpy's shared borrow is taken first: if some Rust code holds the array
        // for writing, it is copied below instead.
        if let (true, true, Ok(guard)) = (arr.shape()[1] == n, arr.is_c_contiguous(), arr.try_readonly()) {
            // SAFETY: `arr` is alive and C-contiguous for 'a (we hold a reference to it, so it
            // cannot be resized), and the shared borrow held beside the slice keeps every
            // rust-numpy writer out. Python code writing the array while a batch reads it without
            // the GIL is a data race of that code's making, as with numpy's own functions: the
            // rows it touches get unspecified values, and no more (the dynamics only does
            // arithmetic on them, its table lookups are bounded, and a non-finite entry or
            // result is reported).
            if let Ok(s) = unsafe { arr.as_slice() } {
                return Ok(Rows { data: RowData::InPlace(s, guard), rows: Some(arr.shape()[0]) });
            }
        }
    }
    let a = real_array(obj).map_err(|r| r.named(name))?;
    let shape_err = || {
        to_py(Error::InvalidParameter {
            name: name.into(),
            value: format!("an array of shape {:?}", a.shape),
            expected: format!("shape ({n},) or (N, {n})"),
        })
    };
    let rows = match a.ndim {
        1 if a.shape[0] == n => None,
        1 => return Err(to_py(Error::SizeMismatch { name: name.into(), expected: n, got: a.shape[0] })),
        2 if a.shape[1] == n => Some(a.shape[0]),
        2 => return Err(to_py(Error::SizeMismatch { name: format!("{name} columns"), expected: n, got: a.shape[1] })),
        _ => return Err(shape_err()),
    };
    check_rows(name, &a.data, n, rows)?;
    Ok(Rows { data: RowData::Copied(a.data.into()), rows })
}

/// Whether every entry of `s` is finite, without an early exit, so that it compiles to vector
/// instructions: |v| ≤ MAX fails for ±∞ and NaN, and an OR of integers is reassociable (an early
/// exit or a sum of floats would stay scalar). A `position` search took 7 instructions an entry.
#[inline]
pub fn all_finite(s: &[f64]) -> bool {
    s.iter().fold(0u64, |bad, v| bad | (!(v.abs() <= f64::MAX) as u64)) == 0
}

/// Every entry finite; the error names the row of a batch (`q[3]`) and the index in it.
pub fn check_rows(name: &str, data: &[f64], n: usize, rows: Option<usize>) -> PyResult<()> {
    match data.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => {
            let label = match rows {
                Some(_) => format!("{name}[{}]", i / n.max(1)),
                None => name.to_string(),
            };
            Err(to_py(Error::NonFinite { name: label, index: i % n.max(1), value: data[i] }))
        }
    }
}

/// The common number of rows of batched arguments (`None` if none is batched).
pub fn common_rows(args: &[(&str, &Rows<'_>)]) -> PyResult<Option<usize>> {
    let mut found: Option<(&str, usize)> = None;
    for (name, r) in args {
        if let Some(k) = r.rows {
            match found {
                None => found = Some((name, k)),
                Some((first, m)) if m != k => {
                    return Err(to_py(Error::InvalidParameter {
                        name: (*name).into(),
                        value: format!("{k} rows"),
                        expected: format!("as many rows as {first} ({m}), or a single (dof,) vector"),
                    }))
                }
                _ => {}
            }
        }
    }
    Ok(found.map(|(_, k)| k))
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
