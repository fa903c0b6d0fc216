//! Eight f64 lanes in one AVX-512 register (`core::arch`'s `__m512d`), a pack type for the
//! batched analysis (docs/model.md §7, packs of lanes; docs/performance.md, 25 Dec, second
//! session). Its +, −, ×, ÷, √, |x|, negation, comparisons and selects are single AVX-512F
//! instructions, so the compiler has no choice of how to vectorise a pack: simba's
//! `AutoSimd<[f64; 8]>` left that to LLVM's vectoriser, which built some products across matrix
//! entries instead (docs/performance.md, 24 Dec, eighth session). Every operation is IEEE lane
//! by lane, and the rest (max, min, sign, transcendental functions) are the f64 functions lane by
//! lane, so every lane equals the f64 path bit for bit, as [`crate::scalar::F64x4`] does.
//!
//! Only ever evaluated on CPUs with AVX-512F ([`crate::sim::PackMode::Avx512`]): an instruction of
//! it elsewhere would fault. Inside functions compiled with the feature the intrinsics inline.

#![allow(clippy::missing_safety_doc)]

use nalgebra::SimdBool;
use num_traits::{FromPrimitive, Num, One, Zero};
use simba::scalar::{Field, SubsetOf, SupersetOf};
use simba::simd::{PrimitiveSimdValue, SimdComplexField, SimdPartialOrd, SimdRealField, SimdSigned, SimdValue};
use std::arch::x86_64::*;
use std::fmt;
use std::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Div, DivAssign, Mul, MulAssign, Neg, Not, Rem, RemAssign, Sub, SubAssign};

/// Eight f64 lanes, one row of a batch each.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct F64x8(pub __m512d);

/// The mask of eight lanes' comparisons (an AVX-512 `__mmask8`, bit l for lane l).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(transparent)]
pub struct M8(pub u8);

impl F64x8 {
    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 8] {
        // SAFETY: __m512d and [f64; 8] have the same size, and every bit pattern is valid.
        unsafe { std::mem::transmute::<__m512d, [f64; 8]>(self.0) }
    }

    /// A pack of the lanes `a`.
    #[inline(always)]
    pub fn from_array(a: [f64; 8]) -> Self {
        // SAFETY: as above.
        F64x8(unsafe { std::mem::transmute::<[f64; 8], __m512d>(a) })
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F64x8::from_array(self.to_array().map(f))
    }

    #[inline(always)]
    fn zip_map(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let (a, b) = (self.to_array(), o.to_array());
        F64x8::from_array(std::array::from_fn(|i| f(a[i], b[i])))
    }

    #[inline(always)]
    fn zip_zip_map(self, o: Self, p: Self, f: impl Fn(f64, f64, f64) -> f64) -> Self {
        let (a, b, c) = (self.to_array(), o.to_array(), p.to_array());
        F64x8::from_array(std::array::from_fn(|i| f(a[i], b[i], c[i])))
    }

    #[inline(always)]
    fn map_bool(self, f: impl Fn(f64) -> bool) -> M8 {
        let a = self.to_array();
        M8((0..8).fold(0u8, |m, i| m | ((f(a[i]) as u8) << i)))
    }

    /// The bits of every lane as u64s.
    #[inline(always)]
    fn bits(self) -> __m512i {
        // SAFETY: a bit cast (AVX-512F, as every instruction of this type).
        unsafe { _mm512_castpd_si512(self.0) }
    }

    #[inline(always)]
    fn of_bits(x: __m512i) -> Self {
        // SAFETY: as above.
        F64x8(unsafe { _mm512_castsi512_pd(x) })
    }
}

impl fmt::Debug for F64x8 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "F64x8({:?})", self.to_array())
    }
}

impl fmt::Display for F64x8 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.to_array();
        write!(f, "({}", a[0])?;
        for x in &a[1..] {
            write!(f, ", {x}")?;
        }
        write!(f, ")")
    }
}

impl PartialEq for F64x8 {
    #[inline(always)]
    fn eq(&self, o: &Self) -> bool {
        self.to_array() == o.to_array()
    }
}

impl From<[f64; 8]> for F64x8 {
    #[inline(always)]
    fn from(a: [f64; 8]) -> Self {
        F64x8::from_array(a)
    }
}

/// A binary operation as one AVX-512F instruction.
macro_rules! binop {
    ($tr:ident, $m:ident, $atr:ident, $am:ident, $intr:ident) => {
        impl $tr for F64x8 {
            type Output = F64x8;
            #[inline(always)]
            fn $m(self, o: F64x8) -> F64x8 {
                // SAFETY: only evaluated on CPUs with AVX-512F (module doc).
                F64x8(unsafe { $intr(self.0, o.0) })
            }
        }
        impl $atr for F64x8 {
            #[inline(always)]
            fn $am(&mut self, o: F64x8) {
                *self = $tr::$m(*self, o);
            }
        }
    };
}
binop!(Add, add, AddAssign, add_assign, _mm512_add_pd);
binop!(Sub, sub, SubAssign, sub_assign, _mm512_sub_pd);
binop!(Mul, mul, MulAssign, mul_assign, _mm512_mul_pd);
binop!(Div, div, DivAssign, div_assign, _mm512_div_pd);

impl Rem for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn rem(self, o: F64x8) -> F64x8 {
        self.zip_map(o, |a, b| a % b)
    }
}

impl RemAssign for F64x8 {
    #[inline(always)]
    fn rem_assign(&mut self, o: F64x8) {
        *self = *self % o;
    }
}

impl Neg for F64x8 {
    type Output = F64x8;
    /// The sign bit flipped, as f64's negation.
    #[inline(always)]
    fn neg(self) -> F64x8 {
        // SAFETY: module doc.
        F64x8::of_bits(unsafe { _mm512_xor_si512(self.bits(), _mm512_set1_epi64(i64::MIN)) })
    }
}

impl Zero for F64x8 {
    #[inline(always)]
    fn zero() -> Self {
        // SAFETY: module doc.
        F64x8(unsafe { _mm512_setzero_pd() })
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.to_array().iter().all(|x| *x == 0.0)
    }
}

impl One for F64x8 {
    #[inline(always)]
    fn one() -> Self {
        F64x8::splat(1.0)
    }
}

impl Num for F64x8 {
    type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
    fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
        f64::from_str_radix(s, radix).map(F64x8::splat)
    }
}

impl FromPrimitive for F64x8 {
    fn from_i64(n: i64) -> Option<Self> {
        f64::from_i64(n).map(F64x8::splat)
    }
    fn from_u64(n: u64) -> Option<Self> {
        f64::from_u64(n).map(F64x8::splat)
    }
    fn from_f64(n: f64) -> Option<Self> {
        Some(F64x8::splat(n))
    }
}

impl SimdValue for F64x8 {
    const LANES: usize = 8;
    type Element = f64;
    type SimdBool = M8;

    #[inline(always)]
    fn splat(v: f64) -> Self {
        // SAFETY: module doc.
        F64x8(unsafe { _mm512_set1_pd(v) })
    }
    #[inline(always)]
    fn extract(&self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    unsafe fn extract_unchecked(&self, i: usize) -> f64 {
        *self.to_array().get_unchecked(i)
    }
    #[inline(always)]
    fn replace(&mut self, i: usize, v: f64) {
        let mut a = self.to_array();
        a[i] = v;
        *self = F64x8::from_array(a);
    }
    #[inline(always)]
    unsafe fn replace_unchecked(&mut self, i: usize, v: f64) {
        self.replace(i, v)
    }
    /// `self` where `cond`, else `other`: one masked blend.
    #[inline(always)]
    fn select(self, cond: M8, other: Self) -> Self {
        // SAFETY: module doc.
        F64x8(unsafe { _mm512_mask_blend_pd(cond.0, other.0, self.0) })
    }
}

impl PrimitiveSimdValue for F64x8 {}

impl SubsetOf<F64x8> for F64x8 {
    #[inline(always)]
    fn to_superset(&self) -> Self {
        *self
    }
    #[inline(always)]
    fn from_superset(e: &Self) -> Option<Self> {
        Some(*e)
    }
    #[inline(always)]
    fn from_superset_unchecked(e: &Self) -> Self {
        *e
    }
    #[inline(always)]
    fn is_in_subset(_: &Self) -> bool {
        true
    }
}

/// A scalar into every lane (nalgebra's `convert`, the kernel's constants).
macro_rules! scalar_subset {
    ($($t:ty),*) => {$(
        impl SubsetOf<F64x8> for $t {
            #[inline(always)]
            fn to_superset(&self) -> F64x8 {
                F64x8::splat(f64::from_subset(self))
            }
            #[inline(always)]
            fn from_superset_unchecked(e: &F64x8) -> $t {
                e.extract(0).to_subset_unchecked()
            }
            #[inline(always)]
            fn is_in_subset(c: &F64x8) -> bool {
                let a = c.to_array();
                <f64 as SupersetOf<$t>>::is_in_subset(&a[0]) && a.iter().all(|x| *x == a[0])
            }
        }
    )*};
}
scalar_subset!(f32, f64);

/// A comparison as one AVX-512F instruction (ordered and quiet as f64's `<`, `>`, `<=`, `>=`,
/// `==`; unordered for `!=`, true where either is NaN, as f64's).
macro_rules! cmp {
    ($m:ident, $pred:ident) => {
        #[inline(always)]
        fn $m(self, o: Self) -> M8 {
            // SAFETY: module doc.
            M8(unsafe { _mm512_cmp_pd_mask::<$pred>(self.0, o.0) })
        }
    };
}

impl SimdPartialOrd for F64x8 {
    cmp!(simd_gt, _CMP_GT_OQ);
    cmp!(simd_lt, _CMP_LT_OQ);
    cmp!(simd_ge, _CMP_GE_OQ);
    cmp!(simd_le, _CMP_LE_OQ);
    cmp!(simd_eq, _CMP_EQ_OQ);
    cmp!(simd_ne, _CMP_NEQ_UQ);
    /// f64's max lane by lane (its NaN and signed-zero rules).
    #[inline(always)]
    fn simd_max(self, o: Self) -> Self {
        self.zip_map(o, f64::max)
    }
    #[inline(always)]
    fn simd_min(self, o: Self) -> Self {
        self.zip_map(o, f64::min)
    }
    #[inline(always)]
    fn simd_clamp(self, min: Self, max: Self) -> Self {
        self.simd_max(min).simd_min(max)
    }
    fn simd_horizontal_min(self) -> f64 {
        self.to_array().into_iter().reduce(f64::min).unwrap()
    }
    fn simd_horizontal_max(self) -> f64 {
        self.to_array().into_iter().reduce(f64::max).unwrap()
    }
}

impl SimdSigned for F64x8 {
    /// The sign bit cleared, as f64's abs.
    #[inline(always)]
    fn simd_abs(&self) -> Self {
        // SAFETY: module doc.
        F64x8::of_bits(unsafe { _mm512_and_si512(self.bits(), _mm512_set1_epi64(i64::MAX)) })
    }
    fn simd_abs_sub(&self, o: &Self) -> Self {
        self.zip_map(*o, |a, b| SimdSigned::simd_abs_sub(&a, &b))
    }
    fn simd_signum(&self) -> Self {
        self.map(|x| SimdSigned::simd_signum(&x))
    }
    fn is_simd_positive(&self) -> M8 {
        self.map_bool(|x| x.is_simd_positive())
    }
    fn is_simd_negative(&self) -> M8 {
        self.map_bool(|x| x.is_simd_negative())
    }
}

impl Field for F64x8 {}

/// Constants in every lane.
macro_rules! splat_consts {
    ($($m:ident),*) => {$(
        #[inline(always)]
        fn $m() -> Self {
            F64x8::splat(f64::$m())
        }
    )*};
}

impl SimdRealField for F64x8 {
    fn simd_atan2(self, o: Self) -> Self {
        self.zip_map(o, f64::atan2)
    }
    fn simd_copysign(self, sign: Self) -> Self {
        self.zip_map(sign, f64::copysign)
    }
    #[inline(always)]
    fn simd_default_epsilon() -> Self {
        F64x8::splat(f64::EPSILON)
    }
    splat_consts!(
        simd_pi, simd_two_pi, simd_frac_pi_2, simd_frac_pi_3, simd_frac_pi_4, simd_frac_pi_6, simd_frac_pi_8,
        simd_frac_1_pi, simd_frac_2_pi, simd_frac_2_sqrt_pi, simd_e, simd_log2_e, simd_log10_e, simd_ln_2, simd_ln_10
    );
}

/// f64's own function lane by lane.
macro_rules! lanewise {
    ($($m:ident),*) => {$(
        fn $m(self) -> Self {
            self.map(|x| x.$m())
        }
    )*};
}

impl SimdComplexField for F64x8 {
    type SimdRealField = Self;

    fn simd_horizontal_sum(self) -> f64 {
        self.to_array().iter().sum()
    }
    fn simd_horizontal_product(self) -> f64 {
        self.to_array().iter().product()
    }
    #[inline(always)]
    fn from_simd_real(re: Self) -> Self {
        re
    }
    #[inline(always)]
    fn simd_real(self) -> Self {
        self
    }
    #[inline(always)]
    fn simd_imaginary(self) -> Self {
        Self::zero()
    }
    #[inline(always)]
    fn simd_norm1(self) -> Self {
        SimdSigned::simd_abs(&self)
    }
    #[inline(always)]
    fn simd_modulus(self) -> Self {
        SimdSigned::simd_abs(&self)
    }
    #[inline(always)]
    fn simd_modulus_squared(self) -> Self {
        self * self
    }
    fn simd_argument(self) -> Self {
        self.map(|x| x.simd_argument())
    }
    fn simd_to_exp(self) -> (Self, Self) {
        let ge = self.simd_ge(Self::one());
        let exp = Self::one().select(ge, -Self::one());
        (self * exp, exp)
    }
    fn simd_recip(self) -> Self {
        self.map(|x| x.simd_recip())
    }
    #[inline(always)]
    fn simd_conjugate(self) -> Self {
        self
    }
    #[inline(always)]
    fn simd_scale(self, factor: Self) -> Self {
        self * factor
    }
    #[inline(always)]
    fn simd_unscale(self, factor: Self) -> Self {
        self / factor
    }
    #[inline(always)]
    fn simd_abs(self) -> Self {
        SimdSigned::simd_abs(&self)
    }
    fn simd_signum(self) -> Self {
        SimdSigned::simd_signum(&self)
    }
    fn simd_mul_add(self, a: Self, b: Self) -> Self {
        self.zip_zip_map(a, b, f64::mul_add)
    }
    fn simd_powi(self, n: i32) -> Self {
        self.map(|x| x.powi(n))
    }
    fn simd_powf(self, n: Self) -> Self {
        self.zip_map(n, f64::powf)
    }
    fn simd_powc(self, n: Self) -> Self {
        self.zip_map(n, f64::powf)
    }
    /// IEEE square root (correctly rounded, as f64's).
    #[inline(always)]
    fn simd_sqrt(self) -> Self {
        // SAFETY: module doc.
        F64x8(unsafe { _mm512_sqrt_pd(self.0) })
    }
    fn simd_log(self, base: Self) -> Self {
        self.zip_map(base, f64::log)
    }
    fn simd_hypot(self, o: Self) -> Self {
        self.zip_map(o, f64::hypot)
    }
    fn simd_sin_cos(self) -> (Self, Self) {
        (self.simd_sin(), self.simd_cos())
    }
    lanewise!(
        simd_floor, simd_ceil, simd_round, simd_trunc, simd_fract, simd_exp, simd_exp2, simd_exp_m1, simd_ln_1p,
        simd_ln, simd_log2, simd_log10, simd_cbrt, simd_sin, simd_cos, simd_tan, simd_asin, simd_acos, simd_atan,
        simd_sinh, simd_cosh, simd_tanh, simd_asinh, simd_acosh, simd_atanh
    );
}

impl Not for M8 {
    type Output = M8;
    #[inline(always)]
    fn not(self) -> M8 {
        M8(!self.0)
    }
}

impl BitAnd for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitand(self, o: M8) -> M8 {
        M8(self.0 & o.0)
    }
}

impl BitOr for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitor(self, o: M8) -> M8 {
        M8(self.0 | o.0)
    }
}

impl BitXor for M8 {
    type Output = M8;
    #[inline(always)]
    fn bitxor(self, o: M8) -> M8 {
        M8(self.0 ^ o.0)
    }
}

impl SimdValue for M8 {
    const LANES: usize = 8;
    type Element = bool;
    type SimdBool = M8;

    #[inline(always)]
    fn splat(v: bool) -> Self {
        M8(if v { 0xff } else { 0 })
    }
    #[inline(always)]
    fn extract(&self, i: usize) -> bool {
        assert!(i < 8);
        self.0 >> i & 1 == 1
    }
    #[inline(always)]
    unsafe fn extract_unchecked(&self, i: usize) -> bool {
        self.0 >> i & 1 == 1
    }
    #[inline(always)]
    fn replace(&mut self, i: usize, v: bool) {
        assert!(i < 8);
        self.0 = (self.0 & !(1 << i)) | ((v as u8) << i);
    }
    #[inline(always)]
    unsafe fn replace_unchecked(&mut self, i: usize, v: bool) {
        self.replace(i, v)
    }
    #[inline(always)]
    fn select(self, cond: M8, other: Self) -> Self {
        M8((self.0 & cond.0) | (other.0 & !cond.0))
    }
}

impl SimdBool for M8 {
    #[inline(always)]
    fn bitmask(self) -> u64 {
        self.0 as u64
    }
    #[inline(always)]
    fn and(self) -> bool {
        self.0 == 0xff
    }
    #[inline(always)]
    fn or(self) -> bool {
        self.0 != 0
    }
    #[inline(always)]
    fn xor(self) -> bool {
        self.0.count_ones() % 2 == 1
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.and()
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.or()
    }
    #[inline(always)]
    fn none(self) -> bool {
        !self.or()
    }
    #[inline(always)]
    fn if_else<Res: SimdValue<SimdBool = Self>>(self, if_value: impl FnOnce() -> Res, else_value: impl FnOnce() -> Res) -> Res {
        let (a, b) = (if_value(), else_value());
        a.select(self, b)
    }
    #[inline(always)]
    fn if_else2<Res: SimdValue<SimdBool = Self>>(self, if_value: impl FnOnce() -> Res, else_if: (impl FnOnce() -> Self, impl FnOnce() -> Res), else_value: impl FnOnce() -> Res) -> Res {
        let (a, b, c) = (if_value(), else_if.1(), else_value());
        a.select(self, b.select(else_if.0(), c))
    }
    #[inline(always)]
    fn if_else3<Res: SimdValue<SimdBool = Self>>(
        self,
        if_value: impl FnOnce() -> Res,
        else_if: (impl FnOnce() -> Self, impl FnOnce() -> Res),
        else_else_if: (impl FnOnce() -> Self, impl FnOnce() -> Res),
        else_value: impl FnOnce() -> Res,
    ) -> Res {
        let (a, b, c, d) = (if_value(), else_if.1(), else_else_if.1(), else_value());
        a.select(self, b.select(else_if.0(), c.select(else_else_if.0(), d)))
    }
}

#[cfg(test)]
mod tests {
    //! Each operation of [`F64x8`] against f64's on every lane, bit for bit, on the values where
    //! IEEE rules matter: signed zeros, subnormals, the extremes, infinities and NaN.
    use super::*;
    use crate::scalar::c;

    const SPECIAL: [f64; 16] = [0.0, -0.0, 1.0, -1.0, 1e-310, -1e-310, 1e308, -1e308, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 0.5, 3.7, -2.2, f64::MIN_POSITIVE, 70.0];

    /// Every ordered pair of special values, eight pairs a pack.
    fn pairs() -> Vec<([f64; 8], [f64; 8])> {
        let all: Vec<(f64, f64)> = SPECIAL.iter().flat_map(|a| SPECIAL.iter().map(move |b| (*a, *b))).collect();
        all.chunks(8).map(|ch| (std::array::from_fn(|l| ch[l % ch.len()].0), std::array::from_fn(|l| ch[l % ch.len()].1))).collect()
    }

    fn same(x: F64x8, want: impl Fn(usize) -> f64, what: &str) {
        let got = x.to_array();
        for l in 0..8 {
            assert_eq!(got[l].to_bits(), want(l).to_bits(), "{what}, lane {l}: {} against {}", got[l], want(l));
        }
    }

    #[test]
    fn arithmetic_comparisons_and_selects_equal_f64_lane_by_lane() {
        if !crate::sim::avx512_available() {
            eprintln!("no AVX-512F on this CPU");
            return;
        }
        for (a, b) in pairs() {
            let (x, y) = (F64x8::from_array(a), F64x8::from_array(b));
            same(x + y, |l| a[l] + b[l], "+");
            same(x - y, |l| a[l] - b[l], "−");
            same(x * y, |l| a[l] * b[l], "×");
            same(x / y, |l| a[l] / b[l], "÷");
            same(x % y, |l| a[l] % b[l], "%");
            same(-x, |l| -a[l], "negation");
            same(SimdSigned::simd_abs(&x), |l| a[l].abs(), "abs");
            same(x.simd_sqrt(), |l| a[l].sqrt(), "sqrt");
            same(x.simd_max(y), |l| a[l].max(b[l]), "max");
            same(x.simd_min(y), |l| a[l].min(b[l]), "min");
            same(x.simd_copysign(y), |l| a[l].copysign(b[l]), "copysign");
            for (m, want, what) in [
                (x.simd_gt(y), (0..8).map(|l| a[l] > b[l]).collect::<Vec<_>>(), ">"),
                (x.simd_lt(y), (0..8).map(|l| a[l] < b[l]).collect(), "<"),
                (x.simd_ge(y), (0..8).map(|l| a[l] >= b[l]).collect(), ">="),
                (x.simd_le(y), (0..8).map(|l| a[l] <= b[l]).collect(), "<="),
                (x.simd_eq(y), (0..8).map(|l| a[l] == b[l]).collect(), "=="),
                (x.simd_ne(y), (0..8).map(|l| a[l] != b[l]).collect(), "!="),
            ] {
                for l in 0..8 {
                    assert_eq!(m.extract(l), want[l], "{what} on {} and {}", a[l], b[l]);
                }
                same(x.select(m, y), |l| if want[l] { a[l] } else { b[l] }, "select");
                assert_eq!(m.all(), want.iter().all(|w| *w));
                assert_eq!(m.any(), want.iter().any(|w| *w));
                assert_eq!(m.none(), !want.iter().any(|w| *w));
                assert_eq!((!m).bitmask(), want.iter().enumerate().fold(0, |s, (l, w)| s | ((!w as u64) << l)));
            }
        }
        same(F64x8::splat(-0.0), |_| -0.0, "splat");
        same(F64x8::zero(), |_| 0.0, "zero");
        same(c::<F64x8>(2.5), |_| 2.5, "a constant");
    }

    #[test]
    fn the_kernels_sin_cos_pow_and_tanh_equal_their_f64_path_lane_by_lane() {
        // The same polynomial operations for one value and for each lane (docs/model.md §7).
        if !crate::sim::avx512_available() {
            eprintln!("no AVX-512F on this CPU");
            return;
        }
        let xs = [0.0, -0.0, 1e-9, 0.3, -1.2, 2.0, 3.5, -7.0, 63.9, 64.5, -100.0, 1e-310, f64::NAN, f64::INFINITY, 0.75, -0.02];
        for ch in xs.chunks(8) {
            let a: [f64; 8] = std::array::from_fn(|l| ch[l]);
            let x = F64x8::from_array(a);
            let (s, co) = crate::scalar::sin_cos(x);
            same(s, |l| crate::scalar::sin_cos(a[l]).0, "sin");
            same(co, |l| crate::scalar::sin_cos(a[l]).1, "cos");
            same(crate::scalar::tanh(x), |l| crate::scalar::tanh(a[l]), "tanh");
            let y = F64x8::splat(11.75);
            let ax = SimdSigned::simd_abs(&x);
            same(crate::scalar::powf(ax, y), |l| crate::scalar::powf(a[l].abs(), 11.75), "powf");
        }
    }
}
