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
use uwarm_core::pack::{self, Query, Strided};
use uwarm_core::scalar::{F64x4, F64x8, LANES, WIDE_LANES};
use uwarm_core::sim::{pack_mode, with_pack_workspace, with_wide_pack_workspace, PackMode};
use uwarm_core::{Data, Error, Model};

/// Rows per rayon task: big enough that scheduling is negligible next to the dynamics.
const CHUNK: usize = 64;

/// The most values a row can have: the breakdown's six effects, or a mass matrix.
const MAX_WIDTH: usize = {
    let (six, square) = (6 * uwarm_core::model::MAX_DOF, uwarm_core::model::MAX_DOF * uwarm_core::model::MAX_DOF);
    if six > square {
        six
    } else {
        square
    }
};

/// Evaluate `query` for `rows` rows without the GIL, [`LANES`] rows at a time as one pack of
/// SIMD lanes ([`uwarm_core::pack::eval`], docs/model.md §7), or row by row by
/// `f(model, data, row, out_row)` in SIMD mode "off" and for a last row alone: the same results
/// bit for bit, and the same errors. `what` names the computation in errors (a non-finite result
/// included). `args` are the (q, q̇, q̈ or τ) of every row ([`crate::convert::Rows::strided`]),
/// dof entries a row.
///
/// The arguments' entries are checked as they are read: a pack's on its lanes once gathered
/// ([`pack::Found`], a few vector instructions), a row computed alone before it is computed
/// (docs/performance.md, 24 Dec, sixth session). If any row fails, every argument is checked
/// in full, in order, before the failure is reported: a non-finite entry is named (`q[3]`, as
/// [`crate::convert::check_rows`] names it) in preference to an error of the computation,
/// whichever row it is in. `names` are the arguments' names.
///
/// A row's `query.width(dof)` values are `parts` equal parts, and each part goes to an array of
/// its own (rows × width / parts): one for every query but the breakdown, whose six effects are
/// six arrays. Gathering them from one (rows × width) array afterwards was a second pass over
/// all of the output (docs/performance.md, 23 Dec).
#[allow(clippy::too_many_arguments)]
pub fn run_packed<F>(
    py: Python<'_>,
    model: &Model,
    what: &str,
    rows: usize,
    query: Query,
    parts: usize,
    temperature: f64,
    args: [Strided<'_>; 3],
    names: [&str; 3],
    f: F,
) -> PyResult<Vec<Vec<f64>>>
where
    F: Fn(&Model, &mut Data, usize, &mut [f64]) -> uwarm_core::Result<()> + Sync,
{
    let n = model.dof();
    let width = query.width(n);
    let part = width / parts;
    let bytes = rows as f64 * width as f64 * 8.0;
    uwarm_core::error::check_allocation("number of rows", rows as f64, bytes).map_err(to_py)?;
    let len = rows * part;
    // Written once per entry without zeroing first: with one output each pack is computed
    // straight into its rows ([`pack::eval_strided_uninit`]); the breakdown's packs (and single
    // rows) go to a buffer of the task's own and are copied into their places. Zeroing the
    // output first was a serial pass (with it, a 10⁴-row mass matrix took 153 ns per row,
    // without it 126; docs/performance.md, 22 Dec, evening); the copy was 3 % of a batched
    // inverse dynamics (24 Dec).
    let mut outs: Vec<Vec<f64>> = (0..parts).map(|_| Vec::with_capacity(len)).collect();
    if len == 0 {
        return Ok(outs);
    }
    let mode = pack_mode();
    let packs = mode != PackMode::Off;
    // Packs of eight lanes in the AVX-512 build, else of four.
    let lanes = if mode == PackMode::Avx512 { WIDE_LANES } else { LANES };
    // One task's rows: CHUNK rows of each part, `dest[p]` in output p.
    let task = |mut ws: PackWorkspace<'_>, c: usize, dest: &mut [&mut [std::mem::MaybeUninit<f64>]]| -> uwarm_core::Result<()> {
        // A buffer for the rows of a pack that are not written in place (on the stack, not
        // initialised: a Vec a task cost the breakdown 5 %; docs/performance.md, 24 Dec, sixth
        // session).
        let (mut data, mut buf) = (None::<Data>, [std::mem::MaybeUninit::<f64>::uninit(); WIDE_LANES * MAX_WIDTH]);
        let r_end = ((c + 1) * CHUNK).min(rows);
        for r0 in (c * CHUNK..r_end).step_by(lanes) {
            let k = (r_end - r0).min(lanes);
            let at = (r0 - c * CHUNK) * part;
            // A non-finite argument is reported after every argument is checked in full, in
            // order (below); the pack's own check is on its gathered lanes.
            let inputs = |found: pack::Found| match found.inputs_finite {
                true => Ok(()),
                false => Err(non_finite(names, r0, k)),
            };
            if packs && k > 1 {
                // With one output the pack is written straight into its rows, else into `buf`.
                let direct = parts == 1;
                let to = if direct { &mut dest[0][at..at + k * width] } else { &mut buf[..k * width] };
                let found = match ws {
                    PackWorkspace::Four(ref mut ws) => pack::eval_strided_uninit(model, ws, query, args, r0, k, temperature, to),
                    PackWorkspace::Eight(ref mut ws) => pack::eval_strided_uninit_wide(model, ws, query, args, r0, k, temperature, to),
                };
                inputs(found)?;
                // SAFETY: eval_strided_uninit wrote all k × width entries of `to`.
                check_pack(found, unsafe { to.assume_init_ref() }, width, r0, what)?;
                if direct {
                    continue;
                }
            } else {
                // A row computed alone: its arguments checked first.
                if !args.iter().all(|a| crate::convert::all_finite(entries(a, r0, k, n))) {
                    return Err(non_finite(names, r0, k));
                }
                // The row-by-row workspace only where a row is computed alone.
                let data = data.get_or_insert_with(|| Data::new(model));
                let to = &mut buf[..k * width];
                for x in to.iter_mut() {
                    x.write(0.0);
                }
                // SAFETY: every entry of `to` was just written.
                rows_one_by_one(&f, model, data, what, r0, unsafe { to.assume_init_mut() }, width)?;
            }
            // SAFETY: either branch above wrote all k × width entries of `buf` (a pack written
            // straight into its rows has continued).
            let tmp = unsafe { buf[..k * width].assume_init_ref() };
            // Row l's part p goes to output p's row r0 + l: in one piece if one part.
            if let [d] = &mut dest[..] {
                d[at..at + tmp.len()].write_copy_of_slice(tmp);
            } else {
                for (p, d) in dest.iter_mut().enumerate() {
                    for (to, row) in d[at..at + k * part].chunks_exact_mut(part).zip(tmp.chunks_exact(width)) {
                        to.write_copy_of_slice(&row[p * part..(p + 1) * part]);
                    }
                }
            }
        }
        Ok(())
    };
    // Each task's scratch: its thread's pack workspace (kept from call to call,
    // [`uwarm_core::sim::with_pack_workspace`]), and a row workspace only if a row is computed
    // alone. With one output its chunks are the tasks. Before, every call built a list of each
    // task's chunks (a Vec per task) and every split a row workspace: without them a batched
    // inverse dynamics on two threads took 119–120 ns a row against 129–131 (docs/performance.md,
    // 24 Dec, fifth session); every split also built a pack workspace (1 % of the call; sixth).
    let res: Vec<uwarm_core::Result<()>> = if parts == 1 {
        let out = &mut outs[0].spare_capacity_mut()[..len];
        py.detach(|| out.par_chunks_mut(CHUNK * part).enumerate().map(|(c, d)| with_workspace(model, lanes, |ws| task(ws, c, &mut [d]))).collect())
    } else {
        // Each task's rows in every output: CHUNK rows of each part.
        let mut tasks: Vec<Vec<&mut [std::mem::MaybeUninit<f64>]>> = (0..rows.div_ceil(CHUNK)).map(|_| Vec::with_capacity(parts)).collect();
        for o in outs.iter_mut() {
            for (t, c) in tasks.iter_mut().zip(o.spare_capacity_mut()[..len].chunks_mut(CHUNK * part)) {
                t.push(c);
            }
        }
        py.detach(|| tasks.into_par_iter().enumerate().map(|(c, mut d)| with_workspace(model, lanes, |ws| task(ws, c, &mut d))).collect())
    };
    if let Some(e) = res.into_iter().find_map(|r| r.err()) {
        // The first non-finite entry of the arguments, in order, else the first row's failure.
        for (a, name) in args.iter().zip(names) {
            let batched = a.stride > 0;
            crate::convert::check_rows(name, if batched { &a.data[..rows * n] } else { &a.data[..n] }, n, batched.then_some(rows))?;
        }
        return Err(to_py(e));
    }
    for o in outs.iter_mut() {
        // SAFETY: every task returned Ok, and each wrote every entry of its rows in every output
        // (by `pack::eval_strided_uninit`, k × width entries a pack, or by `write_copy_of_slice`
        // of the pack's `part` values per row and output), so the first `len` entries of each
        // output are initialised.
        unsafe { o.set_len(len) };
    }
    Ok(outs)
}

/// A task's pack workspace: for packs of four or of eight lanes.
enum PackWorkspace<'a> {
    Four(&'a mut Workspace<F64x4>),
    Eight(&'a mut Workspace<F64x8>),
}

/// Run `f` with this thread's pack workspace for packs of `lanes` lanes (kept from call to call).
fn with_workspace<R>(model: &Model, lanes: usize, f: impl FnOnce(PackWorkspace<'_>) -> R) -> R {
    if lanes == WIDE_LANES {
        with_wide_pack_workspace(model, |ws| f(PackWorkspace::Eight(ws)))
    } else {
        with_pack_workspace(model, |ws| f(PackWorkspace::Four(ws)))
    }
}

/// The entries of rows `r0..r0 + k` of `a` (dof `n`).
fn entries<'a>(a: &Strided<'a>, r0: usize, k: usize, n: usize) -> &'a [f64] {
    &a.data[r0 * a.stride..(r0 + k - 1) * a.stride + n]
}

/// Rows `r0..r0 + k` found not finite. Only a placeholder: [`run_packed`] checks every argument
/// in full before it reports a failure, and names the entry; this is reported only if another
/// thread has made the rows finite since they were read.
fn non_finite(names: [&str; 3], r0: usize, k: usize) -> Error {
    Error::InvalidParameter { name: format!("rows {r0} to {} of {}", r0 + k - 1, names.join(", ")), value: "not finite when read".into(), expected: "finite numbers, not written while the call runs".into() }
}

/// The first failing row of a pack whose rows start at `r0` (`width` values each in `out`): its
/// mass matrix not positive definite, or a value not finite. The pack's values were checked on
/// its lanes ([`pack::Found`]); row by row only to name the first bad one.
fn check_pack(found: pack::Found, out: &[f64], width: usize, r0: usize, what: &str) -> uwarm_core::Result<()> {
    let failed = found.singular;
    if !failed.iter().any(|&f| f) && found.outputs_finite {
        return Ok(());
    }
    for (l, o) in out.chunks(width).enumerate() {
        let r = r0 + l;
        if failed[l] {
            return Err(at_row(Error::NotPositiveDefinite { what: "mass matrix".into() }, what, r));
        }
        if o.iter().any(|v| !v.is_finite()) {
            uwarm_core::error::check_result(&format!("{what}, row {r}"), o)?;
        }
    }
    Ok(())
}

/// The one output of [`run_packed`] with `parts` = 1.
pub fn one(outs: Vec<Vec<f64>>) -> Vec<f64> {
    outs.into_iter().next().unwrap_or_default()
}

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
pub fn batch_rows(args: &[(&str, &Rows<'_>)]) -> PyResult<Option<usize>> {
    crate::convert::common_rows(args)
}
