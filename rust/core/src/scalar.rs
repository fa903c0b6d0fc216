//! The scalar type the physics core is generic over.
//!
//! Every dynamics algorithm ([`crate::kernel`]) is written once for any `T:` [`Real`]
//! (nalgebra's `RealField`, by value): `f64` for simulation and analysis, and the `num-dual`
//! crate's dual numbers for exact derivatives ([`crate::derivatives`]). Model parameters stay
//! `f64` in the [`crate::Model`] and enter the algorithms through [`c`]; for `T = f64` that is
//! the identity, so the generic code computes exactly the operations of a hand-written f64 one
//! (bit for bit).

use nalgebra::{Matrix3, Matrix6, RealField, Vector3};

/// A real scalar the algorithms run on: `f64` or a dual number (`Copy` so that fixed-size
/// nalgebra arrays of it are `Copy` too).
pub trait Real: RealField + Copy {}
impl<T: RealField + Copy> Real for T {}

/// An f64 model constant as the scalar `T` (the identity for f64; zero derivative for duals).
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// A 3-vector of f64 constants as `T`.
#[inline(always)]
pub fn c3<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(c)
}

/// A 3×3 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c33<T: Real>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(c)
}

/// A 6×6 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c66<T: Real>(m: &Matrix6<f64>) -> Matrix6<T> {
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
