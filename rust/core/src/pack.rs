//! The analysis functions of [`crate::dynamics`] on packs of [`LANES`] rows (docs/model.md §7,
//! packs of lanes): inverse dynamics (whole or split by effect), the mass matrix and forward
//! dynamics of up to four states at once, or eight on CPUs with AVX-512F
//! ([`eval_strided_uninit_wide`]), each row equal bit for bit to the f64 function on that row
//! (the same generic kernel, lane by lane). In [`crate::sim::PackMode::Avx2`] the packs of four run in the
//! AVX2 build. Rows are validated by the caller (finite, length dof; the temperature finite).

use crate::kernel::{self, Pass, Workspace};
use crate::model::Model;
use crate::scalar::{zeros, F64x4, F64x8, Lane, Pack, LANES, WIDE_LANES};
use crate::sim::pack_mode;
use nalgebra::{SMatrix, SVector};
use std::mem::MaybeUninit;

/// What to compute for a pack of rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Query {
    /// τ = M q̈ + n + τ_f ([`crate::rnea`]): dof values per row.
    InverseDynamics,
    /// τ split by effect ([`crate::rnea_breakdown`]): 6 × dof values per row, in the order
    /// rigid body, rotor, friction, drag, added mass, buoyancy.
    Breakdown,
    /// M(q) ([`crate::crba`]): dof × dof values per row, row-major.
    MassMatrix,
    /// q̈ = M⁻¹(τ − n − τ_f) ([`crate::forward_dynamics`]): dof values per row.
    ForwardDynamics,
}

impl Query {
    /// Output values per row for `dof` joints.
    pub fn width(self, dof: usize) -> usize {
        match self {
            Query::InverseDynamics | Query::ForwardDynamics => dof,
            Query::Breakdown => 6 * dof,
            Query::MassMatrix => dof * dof,
        }
    }
}

/// One row's inputs: (q, q̇, q̈ or τ); the mass matrix reads q only.
pub type RowIn<'a> = (&'a [f64], &'a [f64], &'a [f64]);

/// Evaluate `query` for `rows.len()` (1 to [`LANES`]) rows as one pack at `temperature` (°C),
/// writing `query.width(dof)` values per row into `out` (rows one after another). Returns, per
/// row, whether its mass matrix was not positive definite (forward dynamics only; that row's
/// output is then not meaningful). `ws` is the caller's pack workspace for `model`.
pub fn eval(model: &Model, ws: &mut Workspace<F64x4>, query: Query, rows: &[RowIn<'_>], temperature: f64, out: &mut [f64]) -> [bool; LANES] {
    assert!(!rows.is_empty() && rows.len() <= LANES, "pack::eval: 1 to {LANES} rows");
    // SAFETY: MaybeUninit<f64> has f64's layout, and `eval_with` only writes finished f64s.
    let out = unsafe { &mut *(out as *mut [f64] as *mut [MaybeUninit<f64>]) };
    let singular = eval_with(model, ws, query, Rows::Listed(rows), temperature, out).singular;
    std::array::from_fn(|l| singular[l])
}

/// One argument of a batch whose rows lie one after another: row r is
/// `data[r · stride..r · stride + dof]`, and stride 0 gives every row the same vector.
#[derive(Debug, Clone, Copy)]
pub struct Strided<'a> {
    /// The entries.
    pub data: &'a [f64],
    /// Entries from one row to the next (dof, or 0 for one vector for every row).
    pub stride: usize,
}

impl<'a> Strided<'a> {
    /// Row `r`'s first `n` entries.
    #[inline(always)]
    pub fn row(&self, r: usize, n: usize) -> &'a [f64] {
        &self.data[r * self.stride..][..n]
    }
}

/// [`eval`] for rows `r0..r0 + k` (1 ≤ k ≤ [`LANES`]) of the arguments (q, q̇, q̈ or τ), into
/// uninitialised memory: the first `k × query.width(dof)` entries of `out` are written (and only
/// those), so that a batch's output needs no zeroing pass and no copy from a buffer of its own
/// (docs/performance.md, 24 Dec). The same values as [`eval`], with each pack's rows read
/// straight from the arguments. Built as a list of rows per pack ([`RowIn`]), the rows' slices
/// were written field by field and read back whole, loads that waited on stores they could not
/// be forwarded from: a seventh of a batch's time outside the kernel (docs/performance.md,
/// 24 Dec, second session).
pub fn eval_strided_uninit(model: &Model, ws: &mut Workspace<F64x4>, query: Query, args: [Strided<'_>; 3], r0: usize, k: usize, temperature: f64, out: &mut [MaybeUninit<f64>]) -> Found {
    assert!((1..=LANES).contains(&k), "pack::eval: 1 to {LANES} rows");
    let n = model.dof();
    for a in &args {
        assert!((r0 + k - 1) * a.stride + n <= a.data.len(), "pack::eval: rows {r0}..{} out of the arguments", r0 + k);
    }
    eval_with(model, ws, query, Rows::Strided(args, r0, k), temperature, out)
}

/// [`eval_strided_uninit`] for 1 to [`WIDE_LANES`] rows as one pack of eight lanes ([`F64x8`],
/// one AVX-512 register per value), in the AVX-512 build: the batched analysis in
/// [`crate::sim::PackMode::Avx512`]. The same values bit for bit: each lane is the same operations as in a
/// pack of four and as the f64 function. Panics on a CPU without AVX-512F (where
/// [`crate::sim::PackMode::Avx512`] is never in force), whatever the pack mode: its instructions would fault.
#[allow(clippy::too_many_arguments)]
pub fn eval_strided_uninit_wide(model: &Model, ws: &mut Workspace<F64x8>, query: Query, args: [Strided<'_>; 3], r0: usize, k: usize, temperature: f64, out: &mut [MaybeUninit<f64>]) -> Found {
    assert!((1..=WIDE_LANES).contains(&k), "pack::eval: 1 to {WIDE_LANES} rows");
    assert!(crate::sim::avx512_available(), "pack::eval_strided_uninit_wide: this CPU has no AVX-512F");
    let n = model.dof();
    for a in &args {
        assert!((r0 + k - 1) * a.stride + n <= a.data.len(), "pack::eval: rows {r0}..{} out of the arguments", r0 + k);
    }
    let rows = Rows::Strided(args, r0, k);
    assert!(out.len() >= rows.len() * query.width(n), "pack::eval: output too short");
    #[cfg(target_arch = "x86_64")]
    {
        crate::with_dof!(n, N => {
            // SAFETY: the CPU has AVX-512F (asserted above).
            unsafe { eval_n_avx512::<N>(model, ws, query, rows, temperature, out) }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no AVX-512 off x86_64")
}

/// What a pack's evaluation found besides its results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Found {
    /// Lane by lane, a mass matrix not positive definite (forward dynamics); lanes past the
    /// pack's rows are false.
    pub singular: [bool; WIDE_LANES],
    /// Whether every entry the query reads (q, and q̇ and q̈ or τ but for the mass matrix) of
    /// every lane is finite: checked on the packs once gathered, so a batch reads its arguments
    /// once (docs/performance.md, 24 Dec, sixth session).
    pub inputs_finite: bool,
    /// Whether every result of every lane is finite (checked on the packs, as the inputs).
    pub outputs_finite: bool,
}

/// A pack's rows: listed, or `k` consecutive rows from `r0` of strided arguments.
#[derive(Clone, Copy)]
enum Rows<'a, 'b> {
    Listed(&'b [RowIn<'a>]),
    Strided([Strided<'a>; 3], usize, usize),
}

impl<'a> Rows<'a, '_> {
    #[inline(always)]
    fn len(&self) -> usize {
        match *self {
            Rows::Listed(rows) => rows.len(),
            Rows::Strided(_, _, k) => k,
        }
    }

    /// Lane l's row; missing lanes copy row 0 (computed, never written).
    #[inline(always)]
    fn row<const N: usize>(&self, l: usize) -> (&'a [f64], &'a [f64], &'a [f64]) {
        match *self {
            Rows::Listed(rows) => rows[if l < rows.len() { l } else { 0 }],
            Rows::Strided([q, v, a], r0, k) => {
                let r = r0 + if l < k { l } else { 0 };
                let at = |x: Strided<'a>| &x.data[r * x.stride..][..N];
                (at(q), at(v), at(a))
            }
        }
    }
}

#[inline(always)]
fn eval_with(model: &Model, ws: &mut Workspace<F64x4>, query: Query, rows: Rows<'_, '_>, temperature: f64, out: &mut [MaybeUninit<f64>]) -> Found {
    assert!(out.len() >= rows.len() * query.width(model.dof()), "pack::eval: output too short");
    crate::with_dof!(model.dof(), N => {
        #[cfg(target_arch = "x86_64")]
        if pack_mode().avx2() {
            // SAFETY: PackMode::Avx2 is only in force on CPUs with AVX2.
            return unsafe { eval_n_avx2::<N>(model, ws, query, rows, temperature, out) };
        }
        eval_n::<F64x4, Four, LANES, N>(model, ws, query, rows, temperature, out, Build::Base)
    })
}

/// Which build of the kernel a pack runs in.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Build {
    /// The baseline target (SSE2 on x86_64).
    Base,
    /// `#[target_feature(enable = "avx2")]`.
    Avx2,
    /// `#[target_feature(enable = "avx512f")]`.
    Avx512,
}

/// [`eval_n`] in the AVX2 build, the gathering of the rows into lanes and the scattering of the
/// results included: compiled for SSE2 they moved each pack of lanes in two halves, and spent
/// as many instructions per row as a fifth of the mass matrix (docs/performance.md, 23 Dec).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn eval_n_avx2<const N: usize>(model: &Model, ws: &mut Workspace<F64x4>, query: Query, rows: Rows<'_, '_>, temperature: f64, out: &mut [MaybeUninit<f64>]) -> Found {
    eval_n::<F64x4, Four, LANES, N>(model, ws, query, rows, temperature, out, Build::Avx2)
}

/// [`eval_n`] for packs of eight in the AVX-512 build, as [`eval_n_avx2`] (AVX-512F alone: every
/// instruction of [`F64x8`] is one of it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn eval_n_avx512<const N: usize>(model: &Model, ws: &mut Workspace<F64x8>, query: Query, rows: Rows<'_, '_>, temperature: f64, out: &mut [MaybeUninit<f64>]) -> Found {
    eval_n::<F64x8, Eight, WIDE_LANES, N>(model, ws, query, rows, temperature, out, Build::Avx512)
}

#[inline(always)]
fn eval_n<P: Pack<L>, B: Passes<P>, const L: usize, const N: usize>(model: &Model, ws: &mut Workspace<P>, query: Query, rows: Rows<'_, '_>, temperature: f64, out: &mut [MaybeUninit<f64>], build: Build) -> Found {
    // Written out as loops: `std::array::from_fn` gathers were left as calls (measured: 8 % of
    // an inverse-dynamics pack), and so were the row closure and an array `map` unless always
    // inlined. Each row is sliced to N once, so the loads need no bounds checks. Each joint's
    // pack is built whole from its four rows' entries and stored at once: stored lane by lane,
    // the kernel's first loads of it waited on narrower stores they could not be forwarded from
    // (docs/performance.md, 24 Dec, second session).
    let zero = P::from_lanes([0.0; L]);
    let (mut q, mut v, mut a) = ([zero; N], [zero; N], [zero; N]);
    let mut r = [(&[][..], &[][..], &[][..]); L];
    for (l, r) in r.iter_mut().enumerate() {
        *r = rows.row::<N>(l);
    }
    #[inline(always)]
    fn gather<P: Pack<L>, const L: usize, const N: usize>(x: [&[f64]; L], to: &mut [P; N]) {
        let mut xs = [&[0.0; N]; L];
        for l in 0..L {
            xs[l] = x[l][..N].try_into().unwrap();
        }
        for i in 0..N {
            let mut p = [0.0; L];
            for l in 0..L {
                p[l] = xs[l][i];
            }
            to[i] = P::from_lanes(p);
        }
    }
    // Every lane's entries finite: x − x is +0 for a finite x and NaN for ±∞ and NaN, so the
    // lanes' sums of x − x are all zero exactly when every entry is finite. Two vector
    // instructions a pack and one test at the end (no early exit); a per-entry |x| ≤ MAX,
    // ORed as integers, was packed to bytes and extracted lane by lane (docs/performance.md,
    // 24 Dec, seventh session).
    #[inline(always)]
    fn bad<P: Pack<L>, const L: usize>(x: &[P]) -> u64 {
        let mut sum = P::from_lanes([0.0; L]);
        for p in x {
            sum = sum + (*p - *p);
        }
        sum.to_lanes().iter().fold(0, |b, s| b | (*s != 0.0) as u64)
    }
    gather(r.map(|r| r.0), &mut q);
    let mut bad_inputs = bad(&q[..]);
    if query != Query::MassMatrix {
        gather(r.map(|r| r.1), &mut v);
        gather(r.map(|r| r.2), &mut a);
        bad_inputs |= bad(&v[..]) | bad(&a[..]);
    }
    let t = P::from_lanes([temperature; L]);
    let width = query.width(N);
    let mut failed = [false; WIDE_LANES];
    let bad_outputs;
    match query {
        Query::InverseDynamics => {
            let mut tau = [zero; N];
            let pass = Pass { effects: model.effects, gravity: true, separate: false };
            B::rnea(build, model, ws, &q, &v, &a, t, pass, &mut tau, None);
            bad_outputs = bad(&tau[..]);
            for (l, o) in out.chunks_mut(width).take(rows.len()).enumerate() {
                let o = &mut o[..N];
                for i in 0..N {
                    o[i].write(tau[i].to_lanes()[l]);
                }
            }
        }
        Query::Breakdown => {
            let mut tau = [zero; N];
            let mut parts = [[zero; 6]; N];
            let pass = Pass { effects: model.effects, gravity: true, separate: true };
            B::rnea(build, model, ws, &q, &v, &a, t, pass, &mut tau, Some(&mut parts[..]));
            bad_outputs = bad(parts.as_flattened());
            for (l, o) in out.chunks_mut(width).take(rows.len()).enumerate() {
                let o = &mut o[..6 * N];
                // [rigid body, buoyancy, drag, added mass, rotor, friction] per joint, reordered
                // as the breakdown's rigid body, rotor, friction, drag, added mass, buoyancy.
                for (k, slot) in [0usize, 4, 5, 2, 3, 1].into_iter().enumerate() {
                    for i in 0..N {
                        o[k * N + i].write(parts[i][slot].to_lanes()[l]);
                    }
                }
            }
        }
        Query::MassMatrix => {
            let mut m = zeros::<P, N, N>();
            B::crba(build, model, ws, &q, m.as_mut_slice());
            bad_outputs = bad(m.as_slice());
            for (l, o) in out.chunks_mut(width).take(rows.len()).enumerate() {
                let o = &mut o[..N * N];
                for i in 0..N {
                    for j in 0..N {
                        o[i * N + j].write(m[(i, j)].to_lanes()[l]);
                    }
                }
            }
        }
        Query::ForwardDynamics => {
            // As crate::forward_dynamics: nle = rnea(q, q̇, 0) with every effect, M after its
            // rotations, then (M) q̈ = τ − nle by the same L D Lᵀ solve.
            let no_acc = [zero; N];
            let mut nle = [zero; N];
            let pass = Pass { effects: model.effects, gravity: true, separate: false };
            B::rnea(build, model, ws, &q, &v, &no_acc, t, pass, &mut nle, None);
            let mut m = zeros::<P, N, N>();
            B::crba_after(build, model, ws, m.as_mut_slice());
            let mut rhs = SVector::<P, N>::from_fn(|i, _| a[i] - nle[i]);
            let singular = B::solve(build, &mut m, &mut rhs);
            bad_outputs = bad(rhs.as_slice());
            for (l, o) in out.chunks_mut(width).take(rows.len()).enumerate() {
                failed[l] = P::mask_lanes(singular)[l];
                let o = &mut o[..N];
                for i in 0..N {
                    o[i].write(rhs[i].to_lanes()[l]);
                }
            }
        }
    }
    Found { singular: failed, inputs_finite: bad_inputs == 0, outputs_finite: bad_outputs == 0 }
}

/// Packs of four lanes ([`F64x4`]): their passes in the baseline build and the AVX2 one.
struct Four;

/// Packs of eight lanes ([`F64x8`]): their passes in the AVX-512 build only.
struct Eight;

/// The kernel's passes for packs `P`, in the builds those packs run in ([`Four`], [`Eight`]).
/// Each build is the same generic function compiled with its target features (the kernel
/// inlined into it). A pack type is compiled only in its own builds: the eight-lane kernel,
/// whose operations are AVX-512 instructions, would never run in the AVX2 or baseline build.
macro_rules! pass_builds {
    ($(fn $name:ident<$($g:ident),*>($($a:ident: $t:ty),*) $(-> $r:ty)? = $kernel:path;)*) => {
        trait Passes<P: Lane> {
            $(
                #[allow(clippy::too_many_arguments)]
                fn $name<$(const $g: usize),*>(build: Build, $($a: $t),*) $(-> $r)?;
            )*
        }

        impl<P: Lane> Passes<P> for Four {
            $(
                #[allow(clippy::too_many_arguments)]
                #[inline]
                fn $name<$(const $g: usize),*>(build: Build, $($a: $t),*) $(-> $r)? {
                    #[cfg(target_arch = "x86_64")]
                    #[target_feature(enable = "avx2")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn avx2<P: Lane, $(const $g: usize),*>($($a: $t),*) $(-> $r)? {
                        $kernel($($a),*)
                    }
                    #[cfg(target_arch = "x86_64")]
                    if build == Build::Avx2 {
                        // SAFETY: Build::Avx2 is only chosen on CPUs with AVX2 (PackMode::Avx2).
                        return unsafe { avx2($($a),*) };
                    }
                    let _ = build;
                    $kernel($($a),*)
                }
            )*
        }

        impl<P: Lane> Passes<P> for Eight {
            $(
                #[allow(clippy::too_many_arguments)]
                #[inline]
                fn $name<$(const $g: usize),*>(build: Build, $($a: $t),*) $(-> $r)? {
                    #[cfg(target_arch = "x86_64")]
                    #[target_feature(enable = "avx512f")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn avx512<P: Lane, $(const $g: usize),*>($($a: $t),*) $(-> $r)? {
                        $kernel($($a),*)
                    }
                    debug_assert!(build == Build::Avx512);
                    let _ = build;
                    // SAFETY: packs of eight only run on CPUs with AVX-512F (asserted by
                    // eval_strided_uninit_wide, their only entry).
                    #[cfg(target_arch = "x86_64")]
                    return unsafe { avx512($($a),*) };
                    #[cfg(not(target_arch = "x86_64"))]
                    $kernel($($a),*)
                }
            )*
        }
    };
}

pass_builds! {
    fn rnea<N>(model: &Model, ws: &mut Workspace<P>, q: &[P; N], v: &[P; N], a: &[P; N], t: P, pass: Pass, tau: &mut [P; N], parts: Option<&mut [[P; 6]]>) = rnea_kernel;
    fn crba<N>(model: &Model, ws: &mut Workspace<P>, q: &[P; N], mass: &mut [P]) = crba_with_rotations;
    fn crba_after<>(model: &Model, ws: &mut Workspace<P>, mass: &mut [P]) = kernel::crba_body;
    fn solve<N>(m: &mut SMatrix<P, N, N>, rhs: &mut SVector<P, N>) -> P::SimdBool = solve_kernel;
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rnea_kernel<P: Lane, const N: usize>(model: &Model, ws: &mut Workspace<P>, q: &[P; N], v: &[P; N], a: &[P; N], t: P, pass: Pass, tau: &mut [P; N], parts: Option<&mut [[P; 6]]>) {
    kernel::rnea_into(model, ws, q, v, a, t, pass, tau, parts)
}

/// The joint rotations (their sin and cos are vectorised too) and the CRBA.
#[inline(always)]
fn crba_with_rotations<P: Lane, const N: usize>(model: &Model, ws: &mut Workspace<P>, q: &[P; N], mass: &mut [P]) {
    kernel::joint_rotations(model, ws, q);
    kernel::crba_body(model, ws, mass)
}

#[inline(always)]
fn solve_kernel<P: Lane, const N: usize>(m: &mut SMatrix<P, N, N>, rhs: &mut SVector<P, N>) -> P::SimdBool {
    kernel::spd_solve_lanes_in_place(m, None, rhs)
}

#[cfg(test)]
mod tests {
    //! The packs of eight ([`eval_strided_uninit_wide`]) against the f64 functions and the
    //! packs of four, bit for bit (only where the CPU has AVX-512F).
    use super::*;
    use nalgebra::Vector3;

    /// The paper arm; with a current; with a tilted joint axis and a general placement rotation
    /// (the dense rotation products); its first three joints alone (another dof).
    fn models() -> Vec<Model> {
        let p = crate::paper_model();
        let rebuilt = |joints: Vec<crate::model::Joint>, links: Vec<crate::model::Link>| {
            Model::new(p.name.clone(), joints, links, p.gravity, p.water_density, p.current, p.dt, p.gauss_points).unwrap()
        };
        let mut tilted = p.joints.clone();
        tilted[1].axis = Vector3::new(0.0, 0.6, 0.8);
        tilted[3].placement_rotation = crate::config::rpy_rotation([0.1, -0.2, 0.3]);
        vec![
            p.clone(),
            p.with_current(Vector3::new(0.3, -0.1, 0.05)),
            rebuilt(tilted, p.links.clone()),
            rebuilt(p.joints[..3].to_vec(), p.links[..3].to_vec()),
        ]
    }

    /// `rows` rows of dof `n`: random, with speeds exactly at rest (±0), at and above the
    /// friction law's continuation point, and large angles (libm's sin and cos).
    fn rows(n: usize, rows: usize, seed: u64) -> [Vec<f64>; 3] {
        let mut x = seed;
        let mut u = |lo: f64, hi: f64| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
        };
        let special = [0.0, -0.0, 2.0, -2.0, 3.5, -7.0, 1e-9];
        let mut q: Vec<f64> = (0..n * rows).map(|_| u(-3.2, 3.2)).collect();
        let mut v: Vec<f64> = (0..n * rows).map(|_| u(-2.5, 2.5)).collect();
        let a: Vec<f64> = (0..n * rows).map(|_| u(-40.0, 40.0)).collect();
        for (i, s) in special.iter().enumerate() {
            v[(5 * i + 1) % (n * rows)] = *s;
        }
        q[n * rows / 2] = 70.0;
        [q, v, a]
    }

    #[test]
    fn packs_of_eight_equal_the_f64_functions_and_the_packs_of_four_bit_for_bit() {
        if !crate::sim::avx512_available() {
            eprintln!("no AVX-512F on this CPU: packs of eight are never used here");
            return;
        }
        for (mi, model) in models().iter().enumerate() {
            let n = model.dof();
            let total = 24;
            let [q, v, a] = rows(n, total, 7 + mi as u64);
            let args = [Strided { data: &q, stride: n }, Strided { data: &v, stride: n }, Strided { data: &a, stride: n }];
            let mut w8 = Workspace::<F64x8>::new(model);
            let mut w4 = Workspace::<F64x4>::new(model);
            let mut data = crate::Data::new(model);
            for query in [Query::InverseDynamics, Query::Breakdown, Query::MassMatrix, Query::ForwardDynamics] {
                let width = query.width(n);
                // Packs of 8, and of 1 to 7 rows (a last part-filled pack), from several starts.
                for (r0, k) in [(0, 8), (8, 8), (16, 8), (0, 1), (3, 5), (17, 7), (9, 3)] {
                    let mut out8 = vec![MaybeUninit::<f64>::uninit(); k * width];
                    let f8 = eval_strided_uninit_wide(model, &mut w8, query, args, r0, k, 25.0, &mut out8);
                    let out8: Vec<f64> = out8.iter().map(|x| unsafe { x.assume_init() }).collect();
                    let (mut out4, mut singular4) = (Vec::new(), Vec::new());
                    let (mut in4, mut outf4) = (true, true);
                    for s in (0..k).step_by(LANES) {
                        let kk = (k - s).min(LANES);
                        let mut o = vec![MaybeUninit::<f64>::uninit(); kk * width];
                        let f4 = eval_strided_uninit(model, &mut w4, query, args, r0 + s, kk, 25.0, &mut o);
                        out4.extend(o.iter().map(|x| unsafe { x.assume_init() }));
                        singular4.extend_from_slice(&f4.singular[..kk]);
                        in4 &= f4.inputs_finite;
                        outf4 &= f4.outputs_finite;
                    }
                    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&out8), bits(&out4), "model {mi}, {query:?}, rows {r0}..{}", r0 + k);
                    assert_eq!(&f8.singular[..k], &singular4[..], "model {mi}, {query:?}");
                    assert!(f8.singular[k..].iter().all(|s| !s), "lanes past the rows are not singular");
                    assert_eq!((f8.inputs_finite, f8.outputs_finite), (in4, outf4), "model {mi}, {query:?}");
                    for l in 0..k {
                        let r = r0 + l;
                        let (qr, vr, ar) = (&q[r * n..][..n], &v[r * n..][..n], &a[r * n..][..n]);
                        let want: Vec<f64> = match query {
                            Query::InverseDynamics => crate::rnea(model, &mut data, qr, vr, ar, 25.0).unwrap().as_slice().to_vec(),
                            Query::MassMatrix => crate::crba(model, &mut data, qr).unwrap().transpose().as_slice().to_vec(),
                            Query::ForwardDynamics => crate::forward_dynamics(model, &mut data, qr, vr, ar, 25.0).unwrap().as_slice().to_vec(),
                            Query::Breakdown => {
                                let b = crate::rnea_breakdown(model, &mut data, qr, vr, ar, 25.0).unwrap();
                                [&b.rigid_body, &b.rotor, &b.friction, &b.drag, &b.added_mass, &b.buoyancy].iter().flat_map(|x| x.iter().copied()).collect()
                            }
                        };
                        assert_eq!(bits(&out8[l * width..][..width]), bits(&want), "model {mi}, {query:?}, row {r} against the f64 function");
                    }
                }
            }
        }
    }

    #[test]
    fn a_non_finite_row_is_found_in_a_pack_of_eight() {
        if !crate::sim::avx512_available() {
            eprintln!("no AVX-512F on this CPU");
            return;
        }
        let model = crate::paper_model();
        let [mut q, v, a] = rows(6, 8, 3);
        q[6 * 5 + 2] = f64::NAN;
        let args = [Strided { data: &q, stride: 6 }, Strided { data: &v, stride: 6 }, Strided { data: &a, stride: 6 }];
        let mut w8 = Workspace::<F64x8>::new(&model);
        let mut out = vec![MaybeUninit::<f64>::uninit(); 8 * 6];
        let found = eval_strided_uninit_wide(&model, &mut w8, Query::InverseDynamics, args, 0, 8, 25.0, &mut out);
        assert!(!found.inputs_finite && !found.outputs_finite);
        let found = eval_strided_uninit_wide(&model, &mut w8, Query::InverseDynamics, args, 0, 5, 25.0, &mut out);
        assert!(found.inputs_finite && found.outputs_finite, "the NaN row is not in rows 0..5");
    }
}
