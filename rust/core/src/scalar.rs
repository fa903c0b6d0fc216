//! The scalar type the physics core is generic over.
//!
//! Every dynamics algorithm ([`crate::kernel`]) is written once for any `T:` [`Real`]
//! (nalgebra's `RealField`, by value): `f64` for simulation and analysis, and the `num-dual`
//! crate's dual numbers for exact derivatives ([`crate::derivatives`]). Model parameters stay
//! `f64` in the [`crate::Model`] and enter the algorithms through [`c`]; for `T = f64` that is
//! the identity, so the generic code computes exactly the operations of a hand-written f64 one
//! (bit for bit).

use nalgebra::{Matrix3, Matrix6, RealField, SMatrix, SVector, SimdBool, SimdRealField, Vector3};

/// A real scalar the algorithms run on: `f64` or a dual number (`Copy` so that fixed-size
/// nalgebra arrays of it are `Copy` too).
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// A scalar or a pack of lanes the kernel runs on (docs/model.md §7, packs of lanes): every [`Real`]
/// (one lane, `bool` masks) and [`F64x4`] (four envs per instruction). Branches on values are
/// lane-wise selects ([`pick`]); for one lane they stay branches, so the f64 code is unchanged.
pub trait Lane: SimdRealField + Copy + 'static {}
impl<T: SimdRealField + Copy + 'static> Lane for T {}

/// Four f64 lanes, one env each (simba's `AutoSimd<[f64; 4]>`). Arithmetic is lane-wise IEEE
/// (vectorised by the compiler); `tanh`, `powf` and `sqrt` call the f64 functions lane by lane,
/// and the kernel's sin and cos ([`sin_cos`]) are the same operations for one value and for each
/// lane, so every lane equals the f64 path bit for bit.
pub type F64x4 = simba::simd::AutoF64x4;

/// Lanes of a pack.
pub const LANES: usize = 4;

/// `if cond { a() } else { b() }` lane by lane: lazy (one branch evaluated) for one lane, both
/// evaluated and blended for packs.
#[inline(always)]
pub fn pick<T: Lane>(cond: T::SimdBool, a: impl FnOnce() -> T, b: impl FnOnce() -> T) -> T {
    cond.if_else(a, b)
}

/// Lane `i` of `x` (x itself for one lane).
#[inline(always)]
pub fn lane<T: Lane>(x: T, i: usize) -> T::Element {
    x.extract(i)
}

/// An f64 model constant as the scalar `T` (the identity for f64; zero derivative for duals;
/// every lane for packs).
#[inline(always)]
pub fn c<T: Lane>(x: f64) -> T {
    nalgebra::convert(x)
}

/// sin and cos of an angle (rad) as the kernel takes them (docs/model.md §7, packs of lanes):
/// for `f64` and packs of lanes by [`sin_cos_poly`], the same operations in every lane, so that a
/// pack equals its envs stepped alone bit for bit and the AVX2 build evaluates four lanes per
/// instruction; for dual numbers by their own `sin_cos` (whose real part is `sin_cos_poly`).
#[inline(always)]
pub fn sin_cos<T: Lane>(x: T) -> (T, T) {
    use std::any::TypeId;
    if TypeId::of::<T>() == TypeId::of::<f64>() || TypeId::of::<T>() == TypeId::of::<F64x4>() {
        sin_cos_poly(x)
    } else {
        x.simd_sin_cos()
    }
}

/// sin x and cos x by Cody–Waite reduction to r = x − k π/2 (|r| ≤ π/4; π/2 in four parts,
/// the first three of 25 significant bits, so that k·part is exact for |k| < 2²⁸) and fdlibm's
/// minimax polynomials for sin r and cos r (`__kernel_sin`, `__kernel_cos`), the quadrant k mod 4
/// choosing and negating them. Only +, −, × and selects: vectorisable, and the same bits for one
/// value and for each lane. |x| > 64 and non-finite x go to libm (lane by lane). Within 1e-15
/// relative of libm for |x| ≤ 64, the zeros included (tested: `sin_cos_poly_matches_libm`;
/// docs/model.md §7).
#[inline(always)]
pub fn sin_cos_poly<T: Lane>(x: T) -> (T, T) {
    // π/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_4 (to 2e-41), the first three of 25 significant bits.
    const PIO2_1: f64 = 1.5707963109016418;
    const PIO2_2: f64 = 1.5893254712295857e-08;
    const PIO2_3: f64 = 6.123233932053594e-17;
    const PIO2_4: f64 = 6.36831716351095e-25;
    // 1.5·2⁵²: (y + MAGIC) − MAGIC rounds y to the nearest integer (ties to even), |y| < 2⁵¹.
    const MAGIC: f64 = 6755399441055744.0;
    const LIMIT: f64 = 64.0;
    const S: [f64; 6] = [
        -1.66666666666666324348e-01,
        8.33333333332248946124e-03,
        -1.98412698298579493134e-04,
        2.75573137070700676789e-06,
        -2.50507602534068634195e-08,
        1.58969099521155010221e-10,
    ];
    const C: [f64; 6] = [
        4.16666666666666019037e-02,
        -1.38888888888741095749e-03,
        2.48015872894767294178e-05,
        -2.75573143513906633035e-07,
        2.08757232129817482790e-09,
        -1.13596475577881948265e-11,
    ];
    let small = x.simd_abs().simd_le(c(LIMIT)); // false for NaN
    if small.none() {
        return x.simd_sin_cos();
    }
    let magic: T = c(MAGIC);
    let k = (x * c(std::f64::consts::FRAC_2_PI) + magic) - magic;
    // Each k·part of 25 bits is exact (|k| < 2²⁸). Where r cancels to near 0 (the zeros of sin
    // and cos) each difference but the last is exact too (its operands are within a factor 2),
    // so r is within about an ulp of x − k π/2 there as well.
    let r = (((x - k * c(PIO2_1)) - k * c(PIO2_2)) - k * c(PIO2_3)) - k * c(PIO2_4);
    let z = r * r;
    let ps = c::<T>(S[0]) + z * (c::<T>(S[1]) + z * (c::<T>(S[2]) + z * (c::<T>(S[3]) + z * (c::<T>(S[4]) + z * c::<T>(S[5])))));
    let pc = c::<T>(C[0]) + z * (c::<T>(C[1]) + z * (c::<T>(C[2]) + z * (c::<T>(C[3]) + z * (c::<T>(C[4]) + z * c::<T>(C[5])))));
    let sr = r + r * z * ps;
    let cr = (T::one() - z * c(0.5)) + z * z * pc;
    // The quadrant q = k − 4 round(k/4) ∈ {−2, −1, 0, 1, 2}: sin x = (sin r, cos r, −sin r, −cos r)
    // and cos x = (cos r, −sin r, −cos r, sin r) for q ≡ 0, 1, 2, 3 (mod 4).
    let m = (k * c(0.25) + magic) - magic;
    let q = k - m * c(4.0);
    let odd = q.simd_abs().simd_eq(T::one());
    let two = q.simd_abs().simd_eq(c(2.0));
    let (a, b) = (cr.select(odd, sr), sr.select(odd, cr));
    let mut s = (-a).select(two | q.simd_eq(-T::one()), a);
    let mut co = (-b).select(two | q.simd_eq(T::one()), b);
    if !small.all() {
        let (sl, cl) = x.simd_sin_cos();
        s = s.select(small, sl);
        co = co.select(small, cl);
    }
    (s, co)
}

/// The zero matrix (any fixed size, vectors included), from an array. nalgebra's `zeros()`
/// fills from an iterator of `Option<T>`, which for a 32-byte pack of lanes compiles to stores
/// and reloads that do not forward (measured: a third of a pack's mass-matrix query), and its
/// `from_fn` was left as a call in the AVX2 build; this is the same matrix for every scalar.
#[inline(always)]
pub fn zeros<T: Lane, const R: usize, const C: usize>() -> SMatrix<T, R, C> {
    SMatrix::from_array_storage(nalgebra::ArrayStorage([[T::zero(); R]; C]))
}

/// The identity matrix (as [`zeros`], instead of nalgebra's `identity()`).
#[inline(always)]
pub fn identity<T: Lane, const R: usize>() -> SMatrix<T, R, R> {
    let mut m = zeros::<T, R, R>();
    for i in 0..R {
        m[(i, i)] = T::one();
    }
    m
}

/// Column `j` of `m` as an owned vector (as [`zeros`], instead of `m.column(j).into_owned()`,
/// which copies through an iterator).
#[inline(always)]
pub fn column<T: Lane, const R: usize, const C: usize>(m: &SMatrix<T, R, C>, j: usize) -> SVector<T, R> {
    let mut v = zeros::<T, R, 1>();
    for i in 0..R {
        v[i] = m[(i, j)];
    }
    v
}

/// The R × C block of `m` at (r0, c0), owned (as [`column`]).
#[inline(always)]
pub fn block<T: Lane, const R: usize, const C: usize, const RM: usize, const CM: usize>(m: &SMatrix<T, RM, CM>, r0: usize, c0: usize) -> SMatrix<T, R, C> {
    let mut b = zeros::<T, R, C>();
    for j in 0..C {
        for i in 0..R {
            b[(i, j)] = m[(r0 + i, c0 + j)];
        }
    }
    b
}

/// A 3-vector of f64 constants as `T`.
#[inline(always)]
pub fn c3<T: Lane>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(c)
}

/// A 3×3 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c33<T: Lane>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(c)
}

/// A 6×6 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c66<T: Lane>(m: &Matrix6<f64>) -> Matrix6<T> {
    m.map(c)
}

/// Run `$body` with the const `$N` equal to the runtime dof `$n` (1 to [`crate::model::MAX_DOF`]),
/// so that joint-space vectors and matrices are fixed-size (stack, unrolled) in the body.
#[macro_export]
#[doc(hidden)]
macro_rules! with_dof {
    ($n:expr, $N:ident => $body:expr) => {
        match $n {
            1 => { const $N: usize = 1; $body }
            2 => { const $N: usize = 2; $body }
            3 => { const $N: usize = 3; $body }
            4 => { const $N: usize = 4; $body }
            5 => { const $N: usize = 5; $body }
            6 => { const $N: usize = 6; $body }
            7 => { const $N: usize = 7; $body }
            8 => { const $N: usize = 8; $body }
            9 => { const $N: usize = 9; $body }
            10 => { const $N: usize = 10; $body }
            11 => { const $N: usize = 11; $body }
            12 => { const $N: usize = 12; $body }
            _ => unreachable!("Model::new admits 1 to MAX_DOF joints"),
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The relative difference from libm of sin and cos at x (the larger), checking on the way
    /// that each lane of a pack is the f64 function on that lane, bit for bit.
    fn rel_err(x: f64) -> f64 {
        let (s, co) = sin_cos_poly(x);
        let (ls, lc) = x.sin_cos();
        let xs = [x, -x, 0.5 * x, x + 1.0];
        let (ps, pc) = sin_cos_poly(F64x4::from(xs));
        for (l, v) in xs.into_iter().enumerate() {
            let (s1, c1) = sin_cos_poly(v);
            let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
            assert!(same(ps.0[l], s1) && same(pc.0[l], c1), "lane {l} of x = {x:e}");
        }
        let rel = |a: f64, b: f64| if a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()) { 0.0 } else { (a - b).abs() / b.abs() };
        rel(s, ls).max(rel(co, lc))
    }

    /// docs/model.md §7: within 1e-15 relative of libm (the bound is 1e-12) on random
    /// angles of every scale up to the libm hand-over at |x| = 64, and on every double within
    /// 3000 ulps of each multiple of π/2 up to it (the zeros of sin and cos, where a relative
    /// error is largest, and the quadrant edges); beyond 64 and for non-finite x it is libm.
    #[test]
    fn sin_cos_poly_matches_libm() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut worst = (0.0, 0.0);
        let mut see = |x: f64| {
            let e = rel_err(x);
            if e > worst.0 {
                worst = (e, x);
            }
        };
        for _ in 0..200_000 {
            let scale = 10f64.powf(rng.random_range(-12.0..1.9));
            see(rng.random_range(-1.0..1.0) * scale);
        }
        for k in -41..=41 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in -3000i64..=3000 {
                // Steps of one ulp away from x (through the subnormals around 0).
                let y = if k == 0 { f64::from_bits(d.unsigned_abs()) * d.signum() as f64 } else { f64::from_bits((x.to_bits() as i64 + d) as u64) };
                see(y);
            }
        }
        eprintln!("worst relative difference from libm: {:e} at x = {:e}", worst.0, worst.1);
        assert!(worst.0 <= 1e-15, "{worst:?}");
        for x in [64.000001, -64.5, 100.0, 1e5, 1e300, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert_eq!(rel_err(x), 0.0, "x = {x}: libm beyond the hand-over");
        }
        // sin(±0) = +0 (libm keeps the sign of a zero; nothing here depends on it).
        assert_eq!(sin_cos_poly(-0.0f64), (0.0, 1.0));
    }
}
