//! A forward-mode dual number with `W` derivative directions, `DualN<W> = re + Σ_k eps_k ε_k`
//! (ε_k ε_l = 0): the scalar the exact derivatives ([`crate::derivatives`]) run the generic
//! dynamics ([`crate::kernel`]) on.
//!
//! Plain storage (`re: f64`, `eps: [f64; W]`, a constant flag, `Copy`, no `Option`, no
//! allocation) and small `#[inline]` operations whose loops over the `W` directions the compiler
//! vectorises: a product costs 1 + 2W multiplications and W additions (W multiplications with a
//! constant, a copy with the constant 1), without the branches and moves of a derivative part
//! wrapped in `Option<SVector>` (the `num-dual` crate's `DualSVec64`).
//!
//! It implements the whole nalgebra scalar stack (`RealField` ⇒ `ComplexField`,
//! `SimdRealField`, `SimdComplexField`, `Field`, `SimdValue`), num-traits (`Num`, `Signed`,
//! `FromPrimitive`, …), approx and simba's `SubsetOf`/`SupersetOf`. Every elementary function
//! follows the chain rule f(x + x′ε) = f(x) + f′(x) x′ ε ([`DualN::chain`]) with the real part
//! computed by the f64 function itself (for sin, cos, tanh and powf the kernel's:
//! [`crate::scalar::sin_cos_poly`], [`crate::scalar::tanh_poly`], [`crate::scalar::powf_poly`]),
//! so the real part of any computation equals the f64 computation bit for bit. Comparisons (`==`, `<`, `max`, …) look at the real part only, so
//! dual code takes the same branches as f64 code (and the derivative of the branch taken).
//! Piecewise-constant functions (`floor`, `round`, `signum`, …) have zero derivative; at a kink
//! (`abs` at 0, `hypot` at the origin) the derivative is that of one side (documented per method).
//!
//! The trait layout and the comparison/approx semantics follow `num-dual` 0.15
//! (`src/nalgebra_macros.rs`, `src/macros.rs`; MIT/Apache-2.0, G. Bauer, P. Rehner et al.).

use approx::{AbsDiffEq, RelativeEq, UlpsEq};
use nalgebra::{ComplexField, Field, RealField, SimdValue};
use num_traits::{FromPrimitive, Num, One, Signed, Zero};
use simba::scalar::{SubsetOf, SupersetOf};
use std::cmp::Ordering;
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign};

/// A dual number with `W` derivative directions: value `re`, derivative part `eps()[k]` = ∂/∂x_k.
///
/// A flag marks numbers known to have a zero derivative part (constants: model parameters,
/// `one()` and `zero()`, and whatever is computed from constants only); a product with a
/// constant then costs W multiplications instead of 2W plus W additions, and one with the
/// constant 1 (nalgebra's generic matrix products multiply by 1 for α and β) a copy. The flag
/// is only ever set where the derivative part is zero, so it changes no result (other than the
/// sign of a zero or a NaN from ∞·0 that the full product rule would produce).
///
/// Layout: the derivative part first and 16-byte alignment (aligned vector loads), the flag a
/// full word (whole-word copies: a one-byte flag made copies of the struct partial and slow).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct DualN<const W: usize> {
    eps: [f64; W],
    /// The value.
    pub re: f64,
    konst: u64,
}

impl<const W: usize> DualN<W> {
    /// A constant (zero derivative part).
    #[inline(always)]
    pub const fn from_re(re: f64) -> Self {
        DualN { re, eps: [0.0; W], konst: 1 }
    }

    /// The dual number re + Σ_k eps_k ε_k.
    #[inline]
    pub fn new(re: f64, eps: [f64; W]) -> Self {
        DualN { re, eps, konst: 0 }
    }

    /// `re` with the unit derivative along direction `k` (the variable x_k). Panics if k ≥ W.
    #[inline]
    pub fn variable(re: f64, k: usize) -> Self {
        let mut eps = [0.0; W];
        eps[k] = 1.0;
        Self::new(re, eps)
    }

    /// The derivative part: ∂/∂x_k for the `W` seeded directions.
    #[inline(always)]
    pub fn eps(&self) -> &[f64; W] {
        &self.eps
    }

    /// Whether the derivative part is known to be zero (a constant).
    #[inline(always)]
    pub fn is_constant(&self) -> bool {
        self.konst != 0
    }

    /// f(self) given f(re) = `f0` and f′(re) = `f1`: the chain rule, eps ↦ f1·eps.
    #[inline(always)]
    pub fn chain(&self, f0: f64, f1: f64) -> Self {
        if self.is_constant() {
            return Self::from_re(f0);
        }
        let mut eps = [0.0; W];
        for k in 0..W {
            eps[k] = f1 * self.eps[k];
        }
        Self::new(f0, eps)
    }

    /// The same derivative part with value `re` (for f(x) = x + const).
    #[inline(always)]
    fn with_re(mut self, re: f64) -> Self {
        self.re = re;
        self
    }

    /// Value `re` and derivative part a·x.eps + b·y.eps: g(x, y) with ∂g/∂x = a, ∂g/∂y = b.
    #[inline(always)]
    fn chain2(re: f64, x: &Self, a: f64, y: &Self, b: f64) -> Self {
        match (x.is_constant(), y.is_constant()) {
            (true, true) => Self::from_re(re),
            (true, false) => y.chain(re, b),
            (false, true) => x.chain(re, a),
            (false, false) => {
                let mut eps = [0.0; W];
                for k in 0..W {
                    eps[k] = a * x.eps[k] + b * y.eps[k];
                }
                Self::new(re, eps)
            }
        }
    }

    /// c·y for a constant c (`re` = the product's value): a copy for c = 1.
    #[inline(always)]
    fn scaled(re: f64, c: f64, y: &Self) -> Self {
        if c == 1.0 {
            y.with_re(re)
        } else {
            y.chain(re, c)
        }
    }
}

impl<const W: usize> Default for DualN<W> {
    #[inline]
    fn default() -> Self {
        Self::from_re(0.0)
    }
}

impl<const W: usize> From<f64> for DualN<W> {
    #[inline(always)]
    fn from(re: f64) -> Self {
        Self::from_re(re)
    }
}

impl<const W: usize> fmt::Display for DualN<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} + {:?}ε", self.re, self.eps)
    }
}

// ---------------------------------------------------------------------------------------------
// Arithmetic.

impl<const W: usize> Add for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

impl<const W: usize> AddAssign for DualN<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        if o.is_constant() {
            self.re += o.re;
        } else if self.is_constant() {
            *self = o.with_re(self.re + o.re);
        } else {
            self.re += o.re;
            for k in 0..W {
                self.eps[k] += o.eps[k];
            }
        }
    }
}

impl<const W: usize> Sub for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self -= o;
        self
    }
}

impl<const W: usize> SubAssign for DualN<W> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        if o.is_constant() {
            self.re -= o.re;
        } else if self.is_constant() {
            *self = o.chain(self.re - o.re, -1.0);
        } else {
            self.re -= o.re;
            for k in 0..W {
                self.eps[k] -= o.eps[k];
            }
        }
    }
}

impl<const W: usize> Mul for DualN<W> {
    type Output = Self;
    /// (a + a′ε)(b + b′ε) = ab + (a b′ + b a′)ε.
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let re = self.re * o.re;
        match (self.is_constant(), o.is_constant()) {
            (true, true) => Self::from_re(re),
            (true, false) => Self::scaled(re, self.re, &o),
            (false, true) => Self::scaled(re, o.re, &self),
            (false, false) => {
                let mut eps = [0.0; W];
                for k in 0..W {
                    eps[k] = o.re * self.eps[k] + self.re * o.eps[k];
                }
                Self::new(re, eps)
            }
        }
    }
}

impl<const W: usize> MulAssign for DualN<W> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const W: usize> Div for DualN<W> {
    type Output = Self;
    /// a/b + (a′ − (a/b) b′)/b ε.
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        let inv = 1.0 / o.re;
        Self::chain2(re, &self, inv, &o, -re * inv)
    }
}

impl<const W: usize> DivAssign for DualN<W> {
    #[inline(always)]
    fn div_assign(&mut self, o: Self) {
        *self = *self / o;
    }
}

impl<const W: usize> Rem for DualN<W> {
    type Output = Self;
    /// a % b = a − trunc(a/b)·b (the sign of a, as f64's `%`): derivative a′ − trunc(a/b) b′
    /// (trunc is piecewise constant).
    #[inline]
    fn rem(self, o: Self) -> Self {
        let q = (self.re / o.re).trunc();
        Self::chain2(self.re % o.re, &self, 1.0, &o, -q)
    }
}

impl<const W: usize> RemAssign for DualN<W> {
    #[inline]
    fn rem_assign(&mut self, o: Self) {
        *self = *self % o;
    }
}

impl<const W: usize> Neg for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.chain(-self.re, -1.0)
    }
}

/// Operations with an f64 constant (cheaper than with a constant dual).
impl<const W: usize> Mul<f64> for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, c: f64) -> Self {
        self.chain(self.re * c, c)
    }
}

impl<const W: usize> Div<f64> for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn div(self, c: f64) -> Self {
        self.chain(self.re / c, 1.0 / c)
    }
}

impl<const W: usize> Add<f64> for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn add(self, c: f64) -> Self {
        self.with_re(self.re + c)
    }
}

impl<const W: usize> Sub<f64> for DualN<W> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, c: f64) -> Self {
        self.with_re(self.re - c)
    }
}

impl<const W: usize> Sum for DualN<W> {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::zero(), |a, b| a + b)
    }
}

impl<'a, const W: usize> Sum<&'a DualN<W>> for DualN<W> {
    fn sum<I: Iterator<Item = &'a Self>>(iter: I) -> Self {
        iter.fold(Self::zero(), |a, b| a + *b)
    }
}

impl<const W: usize> Product for DualN<W> {
    fn product<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::one(), |a, b| a * b)
    }
}

impl<'a, const W: usize> Product<&'a DualN<W>> for DualN<W> {
    fn product<I: Iterator<Item = &'a Self>>(iter: I) -> Self {
        iter.fold(Self::one(), |a, b| a * *b)
    }
}

// ---------------------------------------------------------------------------------------------
// Comparisons: real part only (as num-dual), so dual code branches like f64 code.

impl<const W: usize> PartialEq for DualN<W> {
    #[inline(always)]
    fn eq(&self, o: &Self) -> bool {
        self.re == o.re
    }
}

impl<const W: usize> PartialOrd for DualN<W> {
    #[inline(always)]
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        self.re.partial_cmp(&o.re)
    }
}

impl<const W: usize> AbsDiffEq for DualN<W> {
    type Epsilon = Self;
    fn default_epsilon() -> Self {
        Self::from_re(f64::default_epsilon())
    }
    fn abs_diff_eq(&self, other: &Self, epsilon: Self) -> bool {
        self.re.abs_diff_eq(&other.re, epsilon.re)
    }
}

impl<const W: usize> RelativeEq for DualN<W> {
    fn default_max_relative() -> Self {
        Self::from_re(f64::default_max_relative())
    }
    fn relative_eq(&self, other: &Self, epsilon: Self, max_relative: Self) -> bool {
        self.re.relative_eq(&other.re, epsilon.re, max_relative.re)
    }
}

impl<const W: usize> UlpsEq for DualN<W> {
    fn default_max_ulps() -> u32 {
        f64::default_max_ulps()
    }
    fn ulps_eq(&self, other: &Self, epsilon: Self, max_ulps: u32) -> bool {
        self.re.ulps_eq(&other.re, epsilon.re, max_ulps)
    }
}

// ---------------------------------------------------------------------------------------------
// num-traits.

impl<const W: usize> Zero for DualN<W> {
    #[inline(always)]
    fn zero() -> Self {
        Self::from_re(0.0)
    }
    #[inline]
    fn is_zero(&self) -> bool {
        self.re == 0.0
    }
}

impl<const W: usize> One for DualN<W> {
    #[inline(always)]
    fn one() -> Self {
        Self::from_re(1.0)
    }
    #[inline]
    fn is_one(&self) -> bool {
        self.re == 1.0
    }
}

impl<const W: usize> Num for DualN<W> {
    type FromStrRadixErr = num_traits::ParseFloatError;
    /// A constant parsed as f64.
    fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        <f64 as Num>::from_str_radix(s, radix).map(Self::from_re)
    }
}

impl<const W: usize> Signed for DualN<W> {
    /// |x|, derivative sign(x)·x′ (at ±0 that of the side of the zero's sign, as num-dual).
    #[inline]
    fn abs(&self) -> Self {
        if self.re.is_sign_negative() {
            -*self
        } else {
            *self
        }
    }
    #[inline]
    fn abs_sub(&self, other: &Self) -> Self {
        if self.re <= other.re {
            Self::zero()
        } else {
            *self - *other
        }
    }
    /// f64's signum (±1, NaN for NaN), zero derivative.
    #[inline]
    fn signum(&self) -> Self {
        Self::from_re(self.re.signum())
    }
    #[inline]
    fn is_positive(&self) -> bool {
        self.re.is_sign_positive()
    }
    #[inline]
    fn is_negative(&self) -> bool {
        self.re.is_sign_negative()
    }
}

impl<const W: usize> FromPrimitive for DualN<W> {
    fn from_i64(n: i64) -> Option<Self> {
        Some(Self::from_re(n as f64))
    }
    fn from_u64(n: u64) -> Option<Self> {
        Some(Self::from_re(n as f64))
    }
    fn from_i128(n: i128) -> Option<Self> {
        Some(Self::from_re(n as f64))
    }
    fn from_u128(n: u128) -> Option<Self> {
        Some(Self::from_re(n as f64))
    }
    fn from_f32(n: f32) -> Option<Self> {
        Some(Self::from_re(n as f64))
    }
    fn from_f64(n: f64) -> Option<Self> {
        Some(Self::from_re(n))
    }
}

// ---------------------------------------------------------------------------------------------
// simba / nalgebra.

impl<const W: usize> SimdValue for DualN<W> {
    const LANES: usize = 1;
    type Element = Self;
    type SimdBool = bool;
    #[inline(always)]
    fn splat(val: Self) -> Self {
        val
    }
    #[inline(always)]
    fn extract(&self, _: usize) -> Self {
        *self
    }
    #[inline(always)]
    unsafe fn extract_unchecked(&self, _: usize) -> Self {
        *self
    }
    #[inline(always)]
    fn replace(&mut self, _: usize, val: Self) {
        *self = val
    }
    #[inline(always)]
    unsafe fn replace_unchecked(&mut self, _: usize, val: Self) {
        *self = val
    }
    #[inline(always)]
    fn select(self, cond: bool, other: Self) -> Self {
        if cond {
            self
        } else {
            other
        }
    }
}

impl<const W: usize> Field for DualN<W> {}

impl<const W: usize> SubsetOf<DualN<W>> for DualN<W> {
    #[inline(always)]
    fn to_superset(&self) -> Self {
        *self
    }
    #[inline(always)]
    fn from_superset(element: &Self) -> Option<Self> {
        Some(*element)
    }
    #[inline(always)]
    fn from_superset_unchecked(element: &Self) -> Self {
        *element
    }
    #[inline(always)]
    fn is_in_subset(_: &Self) -> bool {
        true
    }
}

impl<const W: usize> SupersetOf<f64> for DualN<W> {
    /// A dual is an f64 when its derivative part is zero.
    #[inline]
    fn is_in_subset(&self) -> bool {
        self.is_constant() || self.eps.iter().all(|e| *e == 0.0)
    }
    #[inline(always)]
    fn to_subset_unchecked(&self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn from_subset(element: &f64) -> Self {
        Self::from_re(*element)
    }
}

impl<const W: usize> SupersetOf<f32> for DualN<W> {
    #[inline]
    fn is_in_subset(&self) -> bool {
        SupersetOf::<f64>::is_in_subset(self) && self.re as f32 as f64 == self.re
    }
    #[inline(always)]
    fn to_subset_unchecked(&self) -> f32 {
        self.re as f32
    }
    #[inline(always)]
    fn from_subset(element: &f32) -> Self {
        Self::from_re(*element as f64)
    }
}

impl<const W: usize> ComplexField for DualN<W> {
    type RealField = Self;

    #[inline(always)]
    fn from_real(re: Self) -> Self {
        re
    }
    #[inline(always)]
    fn real(self) -> Self {
        self
    }
    #[inline(always)]
    fn imaginary(self) -> Self {
        Self::zero()
    }
    #[inline]
    fn modulus(self) -> Self {
        Signed::abs(&self)
    }
    #[inline]
    fn modulus_squared(self) -> Self {
        self * self
    }
    /// The argument of a real: 0 for x ≥ 0, π for x < 0 (as f64's), zero derivative.
    #[inline]
    fn argument(self) -> Self {
        Self::from_re(self.re.argument())
    }
    #[inline]
    fn norm1(self) -> Self {
        Signed::abs(&self)
    }
    #[inline(always)]
    fn scale(self, factor: Self) -> Self {
        self * factor
    }
    #[inline(always)]
    fn unscale(self, factor: Self) -> Self {
        self / factor
    }
    /// Piecewise constant: zero derivative.
    #[inline]
    fn floor(self) -> Self {
        Self::from_re(self.re.floor())
    }
    /// Piecewise constant: zero derivative.
    #[inline]
    fn ceil(self) -> Self {
        Self::from_re(self.re.ceil())
    }
    /// Piecewise constant: zero derivative.
    #[inline]
    fn round(self) -> Self {
        Self::from_re(self.re.round())
    }
    /// Piecewise constant: zero derivative.
    #[inline]
    fn trunc(self) -> Self {
        Self::from_re(self.re.trunc())
    }
    /// x − trunc(x): derivative x′.
    #[inline]
    fn fract(self) -> Self {
        self.with_re(self.re.fract())
    }
    /// self·a + b, the real part fused as f64's `mul_add`.
    #[inline]
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut d = Self::chain2(self.re.mul_add(a.re, b.re), &self, a.re, &a, self.re);
        let re = d.re;
        d += b.with_re(0.0);
        d.re = re;
        d
    }
    #[inline]
    fn abs(self) -> Self {
        Signed::abs(&self)
    }
    /// √(a² + b²), derivative (a a′ + b b′)/√(a² + b²); zero derivative at the origin (where
    /// the function has a cone, not a derivative).
    #[inline]
    fn hypot(self, other: Self) -> Self {
        let h = self.re.hypot(other.re);
        if h == 0.0 {
            return Self::from_re(h);
        }
        Self::chain2(h, &self, self.re / h, &other, other.re / h)
    }
    #[inline]
    fn recip(self) -> Self {
        let r = 1.0 / self.re;
        self.chain(r, -r * r)
    }
    #[inline(always)]
    fn conjugate(self) -> Self {
        self
    }
    #[inline]
    fn sin(self) -> Self {
        let (s, c) = crate::scalar::sin_cos_poly(self.re);
        self.chain(s, c)
    }
    /// cos, sin and sin_cos take the real part's by the kernel's f64 function
    /// ([`crate::scalar::sin_cos_poly`]), so that dual code equals f64 code there too.
    #[inline]
    fn cos(self) -> Self {
        let (s, c) = crate::scalar::sin_cos_poly(self.re);
        self.chain(c, -s)
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = crate::scalar::sin_cos_poly(self.re);
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn sinh_cosh(self) -> (Self, Self) {
        let (s, c) = (self.re.sinh(), self.re.cosh());
        (self.chain(s, c), self.chain(c, s))
    }
    /// tan′ = 1 + tan².
    #[inline]
    fn tan(self) -> Self {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    /// asin′ = 1/√(1 − x²).
    #[inline]
    fn asin(self) -> Self {
        self.chain(self.re.asin(), 1.0 / (1.0 - self.re * self.re).sqrt())
    }
    /// acos′ = −1/√(1 − x²).
    #[inline]
    fn acos(self) -> Self {
        self.chain(self.re.acos(), -1.0 / (1.0 - self.re * self.re).sqrt())
    }
    /// atan′ = 1/(1 + x²).
    #[inline]
    fn atan(self) -> Self {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    #[inline]
    fn sinh(self) -> Self {
        self.chain(self.re.sinh(), self.re.cosh())
    }
    #[inline]
    fn cosh(self) -> Self {
        self.chain(self.re.cosh(), self.re.sinh())
    }
    /// tanh′ = 1 − tanh² (the real part by the kernel's [`crate::scalar::tanh_poly`]).
    #[inline]
    fn tanh(self) -> Self {
        let t = crate::scalar::tanh_poly(self.re);
        self.chain(t, 1.0 - t * t)
    }
    /// asinh′ = 1/√(x² + 1).
    #[inline]
    fn asinh(self) -> Self {
        self.chain(self.re.asinh(), 1.0 / (self.re * self.re + 1.0).sqrt())
    }
    /// acosh′ = 1/√(x² − 1).
    #[inline]
    fn acosh(self) -> Self {
        self.chain(self.re.acosh(), 1.0 / (self.re * self.re - 1.0).sqrt())
    }
    /// atanh′ = 1/(1 − x²).
    #[inline]
    fn atanh(self) -> Self {
        self.chain(self.re.atanh(), 1.0 / (1.0 - self.re * self.re))
    }
    /// ln(x)/ln(base), both possibly dual.
    #[inline]
    fn log(self, base: Self) -> Self {
        self.ln() / base.ln()
    }
    #[inline]
    fn log2(self) -> Self {
        self.chain(self.re.log2(), 1.0 / (self.re * std::f64::consts::LN_2))
    }
    #[inline]
    fn log10(self) -> Self {
        self.chain(self.re.log10(), 1.0 / (self.re * std::f64::consts::LN_10))
    }
    #[inline]
    fn ln(self) -> Self {
        self.chain(self.re.ln(), 1.0 / self.re)
    }
    #[inline]
    fn ln_1p(self) -> Self {
        self.chain(self.re.ln_1p(), 1.0 / (1.0 + self.re))
    }
    /// √′ = 1/(2√x) (infinite at 0).
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        self.chain(s, 0.5 / s)
    }
    #[inline]
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    #[inline]
    fn exp2(self) -> Self {
        let e = self.re.exp2();
        self.chain(e, e * std::f64::consts::LN_2)
    }
    /// (eˣ − 1)′ = eˣ.
    #[inline]
    fn exp_m1(self) -> Self {
        self.chain(self.re.exp_m1(), self.re.exp())
    }
    /// (xⁿ)′ = n xⁿ⁻¹.
    #[inline]
    fn powi(self, n: i32) -> Self {
        let d = if n == 0 { 0.0 } else { n as f64 * self.re.powi(n - 1) };
        self.chain(self.re.powi(n), d)
    }
    /// x^n for a dual exponent: ∂/∂x = n x^(n−1), ∂/∂n = x^n ln x. The ∂/∂n term is dropped
    /// where n′ = 0 (so 0^n with a constant n has the derivative n·0^(n−1), not NaN) and is 0
    /// at x = 0 (where x^n = 0 for n > 0).
    #[inline]
    fn powf(self, n: Self) -> Self {
        let p = crate::scalar::powf_poly(self.re, n.re);
        let dx = if n.re == 0.0 { 0.0 } else { n.re * self.re.powf(n.re - 1.0) };
        if n.is_constant() || n.eps.iter().all(|e| *e == 0.0) {
            return self.chain(p, dx);
        }
        let dn = if p == 0.0 { 0.0 } else { p * self.re.ln() };
        Self::chain2(p, &self, dx, &n, dn)
    }
    /// A real has no complex power other than [`ComplexField::powf`].
    #[inline]
    fn powc(self, n: Self) -> Self {
        self.powf(n)
    }
    /// ∛′ = 1/(3 ∛x²) (infinite at 0).
    #[inline]
    fn cbrt(self) -> Self {
        let c = self.re.cbrt();
        self.chain(c, 1.0 / (3.0 * c * c))
    }
    /// Finite value and derivatives.
    #[inline]
    fn is_finite(&self) -> bool {
        self.re.is_finite() && self.eps.iter().all(|e| e.is_finite())
    }
    #[inline]
    fn try_sqrt(self) -> Option<Self> {
        if self.re >= 0.0 {
            Some(self.sqrt())
        } else {
            None
        }
    }
    /// f64's signum, zero derivative.
    #[inline]
    fn signum(self) -> Self {
        Signed::signum(&self)
    }
}

impl<const W: usize> RealField for DualN<W> {
    #[inline]
    fn is_sign_positive(&self) -> bool {
        self.re.is_sign_positive()
    }
    #[inline]
    fn is_sign_negative(&self) -> bool {
        self.re.is_sign_negative()
    }
    /// ±|self| with the sign of `sign` (whose derivative does not enter).
    #[inline]
    fn copysign(self, sign: Self) -> Self {
        let a = Signed::abs(&self);
        if sign.re.is_sign_positive() {
            a
        } else {
            -a
        }
    }
    /// The larger (with its derivative); as f64's, a NaN loses.
    #[inline]
    fn max(self, other: Self) -> Self {
        if self.re.is_nan() || other.re > self.re {
            other
        } else {
            self
        }
    }
    /// The smaller (with its derivative); as f64's, a NaN loses.
    #[inline]
    fn min(self, other: Self) -> Self {
        if self.re.is_nan() || other.re < self.re {
            other
        } else {
            self
        }
    }
    /// The bound (with its derivative) where it clamps, else self.
    #[inline]
    fn clamp(self, min: Self, max: Self) -> Self {
        if self.re < min.re {
            min
        } else if self.re > max.re {
            max
        } else {
            self
        }
    }
    /// atan2(y, x), derivative (x y′ − y x′)/(x² + y²); zero at the origin.
    #[inline]
    fn atan2(self, other: Self) -> Self {
        let (y, x) = (self.re, other.re);
        let r2 = x * x + y * y;
        let re = y.atan2(x);
        if r2 == 0.0 {
            return Self::from_re(re);
        }
        Self::chain2(re, &self, x / r2, &other, -y / r2)
    }
    fn min_value() -> Option<Self> {
        Some(Self::from_re(f64::MIN))
    }
    fn max_value() -> Option<Self> {
        Some(Self::from_re(f64::MAX))
    }
    fn pi() -> Self {
        Self::from_re(std::f64::consts::PI)
    }
    fn two_pi() -> Self {
        Self::from_re(std::f64::consts::TAU)
    }
    fn frac_pi_2() -> Self {
        Self::from_re(std::f64::consts::FRAC_PI_2)
    }
    fn frac_pi_3() -> Self {
        Self::from_re(std::f64::consts::FRAC_PI_3)
    }
    fn frac_pi_4() -> Self {
        Self::from_re(std::f64::consts::FRAC_PI_4)
    }
    fn frac_pi_6() -> Self {
        Self::from_re(std::f64::consts::FRAC_PI_6)
    }
    fn frac_pi_8() -> Self {
        Self::from_re(std::f64::consts::FRAC_PI_8)
    }
    fn frac_1_pi() -> Self {
        Self::from_re(std::f64::consts::FRAC_1_PI)
    }
    fn frac_2_pi() -> Self {
        Self::from_re(std::f64::consts::FRAC_2_PI)
    }
    fn frac_2_sqrt_pi() -> Self {
        Self::from_re(std::f64::consts::FRAC_2_SQRT_PI)
    }
    fn e() -> Self {
        Self::from_re(std::f64::consts::E)
    }
    fn log2_e() -> Self {
        Self::from_re(std::f64::consts::LOG2_E)
    }
    fn log10_e() -> Self {
        Self::from_re(std::f64::consts::LOG10_E)
    }
    fn ln_2() -> Self {
        Self::from_re(std::f64::consts::LN_2)
    }
    fn ln_10() -> Self {
        Self::from_re(std::f64::consts::LN_10)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Cholesky, Matrix3, Vector3};

    type D1 = DualN<1>;
    type D2 = DualN<2>;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    /// d/dx of each elementary function at several points against its closed-form derivative.
    #[test]
    fn elementary_derivatives_match_closed_forms() {
        type F = (&'static str, fn(D1) -> D1, fn(f64) -> f64, fn(f64) -> f64);
        let fs: [F; 22] = [
            ("tanh", |x| x.tanh(), crate::scalar::tanh_poly, |x| 1.0 / x.cosh().powi(2)),
            ("sqrt", |x| x.sqrt(), f64::sqrt, |x| 0.5 / x.sqrt()),
            ("cbrt", |x| x.cbrt(), f64::cbrt, |x| x.powf(-2.0 / 3.0) / 3.0),
            ("sin", |x| x.sin(), |x| crate::scalar::sin_cos_poly(x).0, f64::cos),
            ("cos", |x| x.cos(), |x| crate::scalar::sin_cos_poly(x).1, |x| -x.sin()),
            ("sin_cos.0", |x| x.sin_cos().0, |x| crate::scalar::sin_cos_poly(x).0, f64::cos),
            ("sin_cos.1", |x| x.sin_cos().1, |x| crate::scalar::sin_cos_poly(x).1, |x| -x.sin()),
            ("tan", |x| x.tan(), f64::tan, |x| 1.0 / x.cos().powi(2)),
            ("asin", |x| x.asin(), f64::asin, |x| 1.0 / (1.0 - x * x).sqrt()),
            ("acos", |x| x.acos(), f64::acos, |x| -1.0 / (1.0 - x * x).sqrt()),
            ("atan", |x| x.atan(), f64::atan, |x| 1.0 / (1.0 + x * x)),
            ("sinh", |x| x.sinh(), f64::sinh, f64::cosh),
            ("cosh", |x| x.cosh(), f64::cosh, f64::sinh),
            ("asinh", |x| x.asinh(), f64::asinh, |x| 1.0 / (x * x + 1.0).sqrt()),
            ("atanh", |x| x.atanh(), f64::atanh, |x| 1.0 / (1.0 - x * x)),
            ("exp", |x| x.exp(), f64::exp, f64::exp),
            ("exp2", |x| x.exp2(), f64::exp2, |x| x.exp2() * 2f64.ln()),
            ("exp_m1", |x| x.exp_m1(), f64::exp_m1, f64::exp),
            ("ln", |x| x.ln(), f64::ln, |x| 1.0 / x),
            ("log10", |x| x.log10(), f64::log10, |x| 1.0 / (x * 10f64.ln())),
            ("recip", |x| x.recip(), f64::recip, |x| -1.0 / (x * x)),
            ("powi(3)", |x| x.powi(3), |x| x * x * x, |x| 3.0 * x * x),
        ];
        for (name, f, f0, f1) in fs {
            for x in [0.13, 0.4, 0.77, 0.95] {
                let y = f(D1::variable(x, 0));
                assert_eq!(y.re, f0(x), "{name}({x}) value");
                assert!(close(y.eps()[0], f1(x), 1e-14), "{name}'({x}) = {} vs {}", y.eps()[0], f1(x));
            }
        }
        for x in [1.3f64, 2.0, 5.5] {
            let y = D1::variable(x, 0).acosh();
            assert!(close(y.eps()[0], 1.0 / (x * x - 1.0).sqrt(), 1e-14));
            let y = D1::variable(x, 0).log2();
            assert!(close(y.eps()[0], 1.0 / (x * 2f64.ln()), 1e-14));
        }
    }

    /// x^n: ∂/∂x = n x^(n−1), ∂/∂n = x^n ln x, with x and n both seeded; 0^n with constant n.
    #[test]
    fn powf_both_partials() {
        for (x, n) in [(0.3, 2.5), (1.7, -0.4), (2.2, 1.0), (0.9, 0.0)] {
            let y = D2::variable(x, 0).powf(D2::variable(n, 1));
            assert_eq!(y.re, crate::scalar::powf_poly(x, n));
            let dx = if n == 0.0 { 0.0 } else { n * x.powf(n - 1.0) };
            assert!(close(y.eps()[0], dx, 1e-14), "d/dx {x}^{n}: {} vs {dx}", y.eps()[0]);
            assert!(close(y.eps()[1], x.powf(n) * x.ln(), 1e-14), "d/dn {x}^{n}");
        }
        // 0^2.5 with a constant exponent: value 0, derivative 2.5·0^1.5 = 0, not NaN.
        let y = D1::variable(0.0, 0).powf(D1::from_re(2.5));
        assert_eq!((y.re, y.eps()[0]), (0.0, 0.0));
        // A constant base: d/dn 2^n = 2^n ln 2.
        let y = D1::from_re(2.0).powf(D1::variable(3.0, 0));
        assert!(close(y.eps()[0], 8.0 * 2f64.ln(), 1e-15));
    }

    /// atan2(y, x) and hypot(y, x): both partials against closed forms in all four quadrants.
    #[test]
    fn atan2_and_hypot_partials() {
        for (y, x) in [(0.3, 0.8), (-1.2, 0.5), (0.7, -2.0), (-0.4, -0.9)] {
            let a = D2::variable(y, 0).atan2(D2::variable(x, 1));
            let r2 = x * x + y * y;
            assert_eq!(a.re, f64::atan2(y, x));
            assert!(close(a.eps()[0], x / r2, 1e-15) && close(a.eps()[1], -y / r2, 1e-15), "atan2({y}, {x}): {:?}", a.eps());
            let h = D2::variable(y, 0).hypot(D2::variable(x, 1));
            assert!(close(h.eps()[0], y / r2.sqrt(), 1e-15) && close(h.eps()[1], x / r2.sqrt(), 1e-15));
        }
        let o = D2::variable(0.0, 0).atan2(D2::variable(0.0, 1));
        assert!(o.is_finite());
    }

    /// Arithmetic, fused multiply-add and remainder against their partial derivatives.
    #[test]
    fn arithmetic_partials() {
        let (a, b) = (D2::variable(1.7, 0), D2::variable(-0.6, 1));
        let p = a * b;
        assert_eq!((p.re, *p.eps()), (1.7 * -0.6, [-0.6, 1.7]));
        let q = a / b;
        assert_eq!(q.re, 1.7 / -0.6);
        assert!(close(q.eps()[0], 1.0 / -0.6, 1e-15) && close(q.eps()[1], -1.7 / 0.36, 1e-15));
        let s = a - b * 2.0 + 3.0;
        assert_eq!(*s.eps(), [1.0, -2.0]);
        let m = a.mul_add(b, a);
        assert_eq!(m.re, 1.7f64.mul_add(-0.6, 1.7));
        assert!(close(m.eps()[0], -0.6 + 1.0, 1e-15) && close(m.eps()[1], 1.7, 1e-15));
        // 7.5 % 2 = 1.5 = a − 3b: partials 1 and −3.
        let r = D2::variable(7.5, 0) % D2::variable(2.0, 1);
        assert_eq!((r.re, *r.eps()), (1.5, [1.0, -3.0]));
        let f = D1::variable(2.75, 0);
        assert_eq!((f.fract().re, f.fract().eps()[0]), (0.75, 1.0));
        assert_eq!((f.floor().re, f.floor().eps()[0]), (2.0, 0.0));
        let n = -D1::variable(-0.5, 0);
        assert_eq!((n.abs().re, n.abs().eps()[0]), (0.5, -1.0));
        assert_eq!(D1::variable(-0.5, 0).abs().eps()[0], -1.0);
    }

    /// Comparisons and max/min look at the real part and keep the chosen operand's derivative.
    #[test]
    fn comparisons_follow_the_real_part() {
        let (a, b) = (D2::variable(1.0, 0), D2::variable(2.0, 1));
        assert!(a < b && a != b && a == D2::from_re(1.0));
        assert_eq!(*a.max(b).eps(), [0.0, 1.0]);
        assert_eq!(*a.min(b).eps(), [1.0, 0.0]);
        assert_eq!(D2::from_re(f64::NAN).max(a).re, 1.0);
        assert_eq!(a.max(D2::from_re(f64::NAN)).re, 1.0);
        assert_eq!(*D2::variable(3.0, 0).clamp(a, b).eps(), [0.0, 1.0]);
        assert_eq!(a.copysign(-b).re, -1.0);
        assert_eq!(*a.copysign(-b).eps(), [-1.0, 0.0]);
    }

    /// The constant flag changes no result: the same expressions with the constants entered as
    /// non-flagged duals with a zero derivative part (the full product rule everywhere).
    #[test]
    fn constant_flag_changes_no_result() {
        fn g(x: D2, y: D2, c: [D2; 4]) -> D2 {
            let a = c[0] * x + y * c[1] - c[2] / (x * x + c[3]);
            let b = (c[1] * y).sin_cos();
            let mut m = a * b.0 + c[0] * c[1] * b.1;
            m -= c[2];
            m += x / c[3];
            m *= c[1] - x;
            m.mul_add(c[0], y * c[2]).tanh() + (c[3] - y).sqrt() - c[0].exp() * x
        }
        let consts = [1.0, 0.5, -2.0, 3.0];
        let flagged = consts.map(D2::from_re);
        let unflagged = consts.map(|c| D2::new(c, [0.0; 2]));
        assert!(flagged.iter().all(|c| c.is_constant()) && unflagged.iter().all(|c| !c.is_constant()));
        for (x, y) in [(0.3, 0.7), (-0.8, 1.1), (1.4, -0.5)] {
            let (vx, vy) = (D2::variable(x, 0), D2::variable(y, 1));
            let (a, b) = (g(vx, vy, flagged), g(vx, vy, unflagged));
            assert_eq!(a.re, b.re);
            for k in 0..2 {
                assert!(close(a.eps()[k], b.eps()[k], 1e-15), "{k}: {:?} vs {:?}", a.eps(), b.eps());
            }
            assert!(!a.is_constant());
        }
        // Constants stay constants, and 1·x is x exactly.
        let c = flagged[0] * flagged[1] + flagged[2].sin() / flagged[3];
        assert!(c.is_constant() && *c.eps() == [0.0; 2]);
        let x = D2::new(0.7, [0.1, -3.3]);
        assert_eq!(*(D2::one() * x).eps(), *x.eps());
    }

    /// A composite function written once for any RealField, its dual derivative against
    /// central finite differences of its f64 instance (and the real part equal bit for bit;
    /// sin, tanh and powf taken as the kernel takes them, [`crate::scalar`]).
    #[test]
    fn composite_matches_central_differences() {
        use crate::scalar::{powf, sin_cos, tanh};
        fn f<T: RealField + Copy>(x: T, y: T) -> T {
            let two: T = nalgebra::convert(2.0);
            let half: T = nalgebra::convert(0.5);
            let a = sin_cos(x * y).0 + tanh(x / (y * y + two)) * x.exp();
            let b = powf((x * x + y * y).sqrt(), half + y * half) - y.atan2(x + two);
            let c = (x - y).abs().ln_1p() * ComplexField::cosh(y * half) + x.hypot(y).cbrt();
            a * b + c / (two + x.cos())
        }
        for (x, y) in [(0.3, 0.7), (-0.8, 1.1), (1.4, -0.5), (0.05, 0.9)] {
            let d = f(D2::variable(x, 0), D2::variable(y, 1));
            assert_eq!(d.re, f(x, y));
            let h = 1e-6;
            let fx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
            let fy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
            assert!(close(d.eps()[0], fx, 1e-8) && close(d.eps()[1], fy, 1e-8), "({x}, {y}): {:?} vs {fx}, {fy}", d.eps());
        }
    }

    /// Through nalgebra: the derivative of x(t) = A(t)⁻¹ b by a dual Cholesky solve against the
    /// closed form x′ = −A⁻¹ A′ x.
    #[test]
    fn nalgebra_cholesky_solve_derivative() {
        let a0 = Matrix3::new(4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0);
        let a1 = Matrix3::new(0.3, -0.1, 0.0, -0.1, 0.5, 0.2, 0.0, 0.2, -0.4);
        let b = Vector3::new(1.0, -2.0, 0.5);
        let t = D1::variable(0.0, 0);
        let ad = Matrix3::from_fn(|i, j| D1::from_re(a0[(i, j)]) + D1::from_re(a1[(i, j)]) * t);
        let x = Cholesky::new(ad).unwrap().solve(&b.map(D1::from_re));
        let x0 = Cholesky::new(a0).unwrap().solve(&b);
        let dx = -(Cholesky::new(a0).unwrap().solve(&(a1 * x0)));
        for i in 0..3 {
            assert!(close(x[i].re, x0[i], 1e-14));
            assert!(close(x[i].eps()[0], dx[i], 1e-13), "{i}: {} vs {}", x[i].eps()[0], dx[i]);
        }
        // The Euclidean norm goes through nalgebra's SimdComplexField path.
        let v = Vector3::new(D1::variable(3.0, 0), D1::from_re(4.0), D1::from_re(0.0));
        assert_eq!(v.norm().re, 5.0);
        assert!(close(v.norm().eps()[0], 0.6, 1e-15));
    }
}
