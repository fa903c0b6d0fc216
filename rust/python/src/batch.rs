//! Batched analysis: `ArmModel.inverse_dynamics`, `mass_matrix`, `forward_dynamics` and
//! `torque_breakdown` on (N, dof) arrays, computed in Rust with the GIL released.
//!
//! Rows are independent, each computed by the same code as a single call (four rows at a time as
//! the lanes of one pack, docs/model.md §7), in its own workspace, so the result is
//! bit-identical to a per-row loop whatever the thread count and SIMD mode. Rows are split over
//! rayon's pool in chunks; the error reported is the first failing row's.

use crate::convert::Rows;
use crate::errors::to_py;
use pyo3::prelude::*;
use rayon::prelude::*;
use uwarm_core::kernel::Workspace;
use uwarm_core::pack::{self, Query, RowIn};
use uwarm_core::scalar::{F64x4, LANES};
use uwarm_core::sim::{pack_mode, PackMode};
use uwarm_core::{Data, Error, Model};

/// Rows per rayon task: big enough that scheduling is negligible next to the dynamics.
const CHUNK: usize = 64;

/// Evaluate `f(model, data, row, out_row)` for `rows` rows into a (rows × width) buffer,
/// without the GIL. `what` names the computation in errors (a non-finite result included).
pub fn run<F>(py: Python<'_>, model: &Model, what: &str, rows: usize, width: usize, f: F) -> PyResult<Vec<f64>>
where
    F: Fn(&Model, &mut Data, usize, &mut [f64]) -> uwarm_core::Result<()> + Sync,
{
    let bytes = rows as f64 * width as f64 * 8.0;
    uwarm_core::error::check_allocation("number of rows", rows as f64, bytes).map_err(to_py)?;
    let mut out = vec![0.0; rows * width];
    if rows == 0 || width == 0 {
        return Ok(out);
    }
    let res: Vec<uwarm_core::Result<()>> = py.detach(|| {
        out.par_chunks_mut(CHUNK * width)
            .enumerate()
            .map_init(
                || Data::new(model),
                |data, (c, chunk)| rows_one_by_one(&f, model, data, what, c * CHUNK, chunk, width),
            )
            .collect()
    });
    for r in res {
        r.map_err(to_py)?;
    }
    Ok(out)
}

/// [`run`] with rows taken [`LANES`] at a time as one pack of SIMD lanes
/// ([`uwarm_core::pack::eval`], docs/model.md §7): the same results bit for bit, and the same
/// errors. `input(r)` gives row r's (q, q̇, q̈ or τ), read from [`crate::convert::Rows`], which
/// has checked every entry (finite, dof per row, the row named in its error) before any row is
/// computed, so no row of a pack is refused here. In SIMD mode "off", exactly [`run`].
#[allow(clippy::too_many_arguments)]
pub fn run_packed<'a, F, I>(
    py: Python<'_>,
    model: &Model,
    what: &str,
    rows: usize,
    query: Query,
    temperature: f64,
    input: I,
    f: F,
) -> PyResult<Vec<f64>>
where
    F: Fn(&Model, &mut Data, usize, &mut [f64]) -> uwarm_core::Result<()> + Sync,
    I: Fn(usize) -> RowIn<'a> + Sync,
{
    if pack_mode() == PackMode::Off {
        return run(py, model, what, rows, query.width(model.dof()), f);
    }
    let n = model.dof();
    let width = query.width(n);
    let bytes = rows as f64 * width as f64 * 8.0;
    uwarm_core::error::check_allocation("number of rows", rows as f64, bytes).map_err(to_py)?;
    let len = rows * width;
    // Written once per entry without zeroing first: each pack is computed into a buffer on the
    // stack and copied into its place. Zeroing the output first was a serial pass (with it, a
    // 10⁴-row mass matrix took 153 ns per row, without it 126; docs/performance.md, 22 Dec,
    // evening).
    let mut out: Vec<f64> = Vec::with_capacity(len);
    if len == 0 {
        return Ok(out);
    }
    let res: Vec<uwarm_core::Result<()>> = py.detach(|| {
        out.spare_capacity_mut()[..len]
            .par_chunks_mut(CHUNK * width)
            .enumerate()
            .map_init(
                || (Data::new(model), Workspace::<F64x4>::new(model)),
                |(data, ws), (c, chunk)| {
                    let mut buf = [0.0; LANES * MAX_WIDTH];
                    for (g, group) in chunk.chunks_mut(LANES * width).enumerate() {
                        let r0 = c * CHUNK + g * LANES;
                        let k = group.len() / width;
                        let tmp = &mut buf[..group.len()];
                        if k > 1 {
                            let ins: [RowIn<'a>; LANES] = std::array::from_fn(|l| input(r0 + l.min(k - 1)));
                            let failed = pack::eval(model, ws, query, &ins[..k], temperature, tmp);
                            for (l, o) in tmp.chunks(width).enumerate() {
                                let r = r0 + l;
                                if failed[l] {
                                    return Err(at_row(Error::NotPositiveDefinite { what: "mass matrix".into() }, what, r));
                                }
                                if o.iter().any(|v| !v.is_finite()) {
                                    uwarm_core::error::check_result(&format!("{what}, row {r}"), o)?;
                                }
                            }
                        } else {
                            rows_one_by_one(&f, model, data, what, r0, tmp, width)?;
                        }
                        group.write_copy_of_slice(tmp);
                    }
                    Ok(())
                },
            )
            .collect()
    });
    for r in res {
        r.map_err(to_py)?;
    }
    // SAFETY: every chunk returned Ok, and each wrote all of its entries (`write_copy_of_slice`
    // of a buffer as long as the chunk), so the first `len` entries are initialised.
    unsafe { out.set_len(len) };
    Ok(out)
}

/// The widest row of a query: the mass matrix or the breakdown of [`uwarm_core::model::MAX_DOF`] joints.
const MAX_WIDTH: usize = {
    let n = uwarm_core::model::MAX_DOF;
    if n * n > 6 * n { n * n } else { 6 * n }
};

/// Rows `r0..` of `out` (`width` values each) by `f`, one at a time; stops at the first error
/// (a non-finite result included).
fn rows_one_by_one<F>(f: &F, model: &Model, data: &mut Data, what: &str, r0: usize, out: &mut [f64], width: usize) -> uwarm_core::Result<()>
where
    F: Fn(&Model, &mut Data, usize, &mut [f64]) -> uwarm_core::Result<()>,
{
    for (k, o) in out.chunks_mut(width).enumerate() {
        let r = r0 + k;
        f(model, data, r, o).map_err(|e| at_row(e, what, r))?;
        if o.iter().any(|v| !v.is_finite()) {
            uwarm_core::error::check_result(&format!("{what}, row {r}"), o)?;
        }
    }
    Ok(())
}

fn at_row(e: Error, what: &str, r: usize) -> Error {
    match e {
        Error::NotPositiveDefinite { what: w } => Error::NotPositiveDefinite { what: format!("{w} ({what}, row {r})") },
        other => other,
    }
}

/// The number of rows of a batch (`None` if no argument is batched).
pub fn batch_rows(args: &[(&str, &Rows)]) -> PyResult<Option<usize>> {
    crate::convert::common_rows(args)
}
