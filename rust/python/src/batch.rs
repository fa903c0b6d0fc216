//! Batched analysis: `ArmModel.inverse_dynamics`, `mass_matrix`, `forward_dynamics` and
//! `torque_breakdown` on (N, dof) arrays, computed in Rust with the GIL released.
//!
//! Rows are independent, each computed by the same scalar code as a single call, in its own
//! workspace, so the result is bit-identical to a per-row loop whatever the thread count. Rows
//! are split over rayon's pool in chunks; the error reported is the first failing row's.

use crate::convert::Rows;
use crate::errors::to_py;
use pyo3::prelude::*;
use rayon::prelude::*;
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
                |data, (c, chunk)| {
                    for (k, o) in chunk.chunks_mut(width).enumerate() {
                        let r = c * CHUNK + k;
                        f(model, data, r, o).map_err(|e| at_row(e, what, r))?;
                        if o.iter().any(|v| !v.is_finite()) {
                            uwarm_core::error::check_result(&format!("{what}, row {r}"), o)?;
                        }
                    }
                    Ok(())
                },
            )
            .collect()
    });
    for r in res {
        r.map_err(to_py)?;
    }
    Ok(out)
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
