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
pub trait Lane: SimdRealField + Copy {}
impl<T: SimdRealField + Copy> Lane for T {}

/// Four f64 lanes, one env each (simba's `AutoSimd<[f64; 4]>`). Arithmetic is lane-wise IEEE
/// (vectorised by the compiler); `sin`, `cos`, `tanh`, `powf` and `sqrt` call the f64 functions
/// lane by lane, so every lane equals the f64 path bit for bit.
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
