//! The scalar type the physics core is generic over.
//!
//! Every dynamics algorithm ([`crate::kernel`]) is written once for any `T:` [`Real`]
//! (nalgebra's `RealField`, by value): `f64` for simulation and analysis, and the `num-dual`
//! crate's dual numbers for exact derivatives ([`crate::derivatives`]). Model parameters stay
//! `f64` in the [`crate::Model`] and enter the algorithms through [`c`]; for `T = f64` that is
//! the identity, so the generic code computes exactly the operations of a hand-written f64 one
//! (bit for bit).

use nalgebra::{Matrix3, Matrix6, RealField, SMatrix, SVector, SimdBool, SimdRealField, SimdValue, Vector3};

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
/// (vectorised by the compiler); `sqrt` is IEEE, and the kernel's sin, cos ([`sin_cos`]), tanh
/// ([`tanh`]) and powf ([`powf`]) are the same operations for one value and for each lane, so
/// every lane equals the f64 path bit for bit.
pub type F64x4 = simba::simd::AutoF64x4;

/// Eight f64 lanes in one AVX-512 register ([`crate::zmm::F64x8`]): the batched analysis's packs
/// on CPUs with AVX-512F ([`crate::sim::PackMode::Avx512`]). The same operations lane by lane as
/// [`F64x4`], so the same bits.
#[cfg(target_arch = "x86_64")]
pub type F64x8 = crate::zmm::F64x8;
/// Eight f64 lanes (simba's `AutoSimd<[f64; 8]>`; not used off x86_64, where there is no
/// [`crate::sim::PackMode::Avx512`]).
#[cfg(not(target_arch = "x86_64"))]
pub type F64x8 = simba::simd::AutoF64x8;

/// A pack of `L` f64 lanes that rows are gathered into and results scattered from.
pub trait Pack<const L: usize>: Lane + SimdValue<Element = f64> {
    /// The pack of lanes `a`.
    fn from_lanes(a: [f64; L]) -> Self;
    /// The lanes.
    fn to_lanes(self) -> [f64; L];
    /// A mask's lanes.
    fn mask_lanes(m: Self::SimdBool) -> [bool; L];
}

impl Pack<LANES> for F64x4 {
    #[inline(always)]
    fn from_lanes(a: [f64; LANES]) -> Self {
        simba::simd::AutoSimd(a)
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; LANES] {
        self.0
    }
    #[inline(always)]
    fn mask_lanes(m: Self::SimdBool) -> [bool; LANES] {
        m.0
    }
}

#[cfg(target_arch = "x86_64")]
impl Pack<WIDE_LANES> for F64x8 {
    #[inline(always)]
    fn from_lanes(a: [f64; WIDE_LANES]) -> Self {
        F64x8::from_array(a)
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; WIDE_LANES] {
        self.to_array()
    }
    #[inline(always)]
    fn mask_lanes(m: Self::SimdBool) -> [bool; WIDE_LANES] {
        std::array::from_fn(|l| m.0 >> l & 1 == 1)
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl Pack<WIDE_LANES> for F64x8 {
    fn from_lanes(a: [f64; WIDE_LANES]) -> Self {
        simba::simd::AutoSimd(a)
    }
    fn to_lanes(self) -> [f64; WIDE_LANES] {
        self.0
    }
    fn mask_lanes(m: Self::SimdBool) -> [bool; WIDE_LANES] {
        m.0
    }
}

/// Lanes of a wide pack ([`F64x8`]).
pub const WIDE_LANES: usize = 8;

/// Lanes of a pack.
pub const LANES: usize = 4;

/// The item in lane `l` of pack `p` when `n` items (one env's joints) go four to a pack: item
/// 4p + l, or for a last pack's spare lanes its first item (a real one, whose result is dropped).
#[inline(always)]
pub(crate) fn item_of_lane(n: usize, p: usize, l: usize) -> usize {
    if LANES * p + l < n {
        LANES * p + l
    } else {
        LANES * p
    }
}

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
    if TypeId::of::<T>() == TypeId::of::<f64>() || is_pack::<T>() {
        sin_cos_poly(x)
    } else {
        x.simd_sin_cos()
    }
}

/// sin x and cos x by Cody–Waite reduction to r = x − k π/2 (|r| ≤ π/4; π/2 in four parts,
/// the first three of 25 significant bits, so that k·part is exact for |k| < 2²⁸) and fdlibm's
/// minimax polynomials for sin r and cos r (`__kernel_sin`, `__kernel_cos`), the quadrant k mod 4
/// choosing and negating them. Only +, −, × and bit operations: vectorisable, and the same bits
/// for one value and for each lane. |x| > 64 and non-finite x go to libm (lane by lane). Within 1e-15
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
    // The constants are read as packs through an opaque reference (see [`konsts`]).
    const K: [f64; 19] = [
        MAGIC, std::f64::consts::FRAC_2_PI, PIO2_1, PIO2_2, PIO2_3, PIO2_4, 0.5,
        S[0], S[1], S[2], S[3], S[4], S[5], C[0], C[1], C[2], C[3], C[4], C[5],
    ];
    static PACKS: [F64x4; 19] = splats(K);
    let kk = konsts::<T, 19>(&K, &PACKS);
    let magic: T = kk(0);
    let kb = x * kk(1) + magic;
    let k = kb - magic;
    // Each k·part of 25 bits is exact (|k| < 2²⁸). Where r cancels to near 0 (the zeros of sin
    // and cos) each difference but the last is exact too (its operands are within a factor 2),
    // so r is within about an ulp of x − k π/2 there as well.
    let r = (((x - k * kk(2)) - k * kk(3)) - k * kk(4)) - k * kk(5);
    let z = r * r;
    let ps = kk(7) + z * (kk(8) + z * (kk(9) + z * (kk(10) + z * (kk(11) + z * kk(12)))));
    let pc = kk(13) + z * (kk(14) + z * (kk(15) + z * (kk(16) + z * (kk(17) + z * kk(18)))));
    let sr = r + r * z * ps;
    let cr = (T::one() - z * kk(6)) + z * z * pc;
    // The quadrant n = k mod 4, the two low bits of kb (they hold k in two's complement):
    // sin x = (sin r, cos r, −sin r, −cos r) and cos x = (cos r, −sin r, −cos r, sin r) for
    // n = 0, 1, 2, 3. Chosen and negated on the bits (a negation is the sign bit flipped): as
    // selects, each comparison's mask was rebuilt from one bool per lane (docs/performance.md,
    // 24 Dec, third session).
    let swap = |n: u64| 0u64.wrapping_sub(n & 1);
    let a = zip_bits(kb, cr, sr, |n, c, s| (c & swap(n)) | (s & !swap(n)));
    let b = zip_bits(kb, sr, cr, |n, s, c| (s & swap(n)) | (c & !swap(n)));
    let mut s = zip_bits(kb, a, a, |n, a, _| a ^ ((n & 2) << 62));
    let mut co = zip_bits(kb, b, b, |n, b, _| b ^ ((n.wrapping_add(1) & 2) << 62));
    if !small.all() {
        let (sl, cl) = x.simd_sin_cos();
        s = s.select(small, sl);
        co = co.select(small, cl);
    }
    (s, co)
}

/// x^y as the kernel takes it (the friction law's |q̇|^δ, eq. (17)): for `f64` and packs of
/// lanes by [`powf_poly`] (the same operations in every lane, as [`sin_cos`]); for dual numbers
/// by their own `powf` (whose real part is `powf_poly`).
#[inline(always)]
pub fn powf<T: Lane>(x: T, y: T) -> T {
    if is_f64_or_pack::<T>() {
        powf_poly(x, y)
    } else {
        x.simd_powf(y)
    }
}

/// tanh x as the kernel takes it (the friction law's sgn_ε, eq. (14)): [`tanh_poly`] for `f64`
/// and packs, the dual numbers' own `tanh` (real part `tanh_poly`) for them.
#[inline(always)]
pub fn tanh<T: Lane>(x: T) -> T {
    if is_f64_or_pack::<T>() {
        tanh_poly(x)
    } else {
        x.simd_tanh()
    }
}

/// Whether `T` is f64 or a pack of lanes ([`is_f64`], [`is_pack`]).
#[inline(always)]
pub(crate) fn is_f64_or_pack<T: 'static>() -> bool {
    is_f64::<T>() || is_pack::<T>()
}

/// Whether `T` is f64: a constant once monomorphised.
#[inline(always)]
pub(crate) fn is_f64<T: 'static>() -> bool {
    std::any::TypeId::of::<T>() == std::any::TypeId::of::<f64>()
}

/// `x` as f64s when `T` is f64 (a no-op after monomorphisation), else `None`.
#[inline(always)]
pub(crate) fn as_f64s<T: 'static>(x: &[T]) -> Option<&[f64]> {
    if !is_f64::<T>() {
        return None;
    }
    // SAFETY: T is f64 (checked above), so this reinterprets f64s as f64s.
    Some(unsafe { std::slice::from_raw_parts(x.as_ptr() as *const f64, x.len()) })
}

/// Whether `T` is a pack of lanes ([`F64x4`] or [`F64x8`]): a constant once monomorphised.
#[inline(always)]
pub(crate) fn is_pack<T: 'static>() -> bool {
    is_pack4::<T>() || std::any::TypeId::of::<T>() == std::any::TypeId::of::<F64x8>()
}

/// Whether `T` is [`F64x4`].
#[inline(always)]
fn is_pack4<T: 'static>() -> bool {
    std::any::TypeId::of::<T>() == std::any::TypeId::of::<F64x4>()
}

/// `f` on the IEEE bits of each lane of `x` (`T` is `f64` or [`F64x4`]; written out lane by
/// lane, so the AVX2 build does it with integer vector instructions).
#[inline(always)]
fn map_bits<T: Lane>(x: T, f: impl Fn(u64) -> u64) -> T {
    use std::any::TypeId;
    if TypeId::of::<T>() == TypeId::of::<f64>() {
        // SAFETY: T is f64 (checked above), so this copies an f64 into an f64.
        let v: f64 = unsafe { std::mem::transmute_copy(&x) };
        let r = f64::from_bits(f(v.to_bits()));
        unsafe { std::mem::transmute_copy(&r) }
    } else if TypeId::of::<T>() == TypeId::of::<F64x4>() {
        // SAFETY: T is F64x4 (checked above).
        let v: F64x4 = unsafe { std::mem::transmute_copy(&x) };
        let b = |l: usize| f64::from_bits(f(v.0[l].to_bits()));
        let r = F64x4::from([b(0), b(1), b(2), b(3)]);
        unsafe { std::mem::transmute_copy(&r) }
    } else if TypeId::of::<T>() == TypeId::of::<F64x8>() {
        // SAFETY: T is F64x8 (checked above).
        let v = <F64x8 as Pack<WIDE_LANES>>::to_lanes(unsafe { std::mem::transmute_copy(&x) });
        let r = <F64x8 as Pack<WIDE_LANES>>::from_lanes(v.map(|x| f64::from_bits(f(x.to_bits()))));
        unsafe { std::mem::transmute_copy(&r) }
    } else {
        unreachable!("map_bits is only called for f64, F64x4 and F64x8")
    }
}

/// `f` on the IEEE bits of the lanes of `x`, `y` and `z` together, as [`map_bits`] (which stays
/// apart: written over this one, the inverse-dynamics pack took 861 ns against 838).
#[inline(always)]
fn zip_bits<T: Lane>(x: T, y: T, z: T, f: impl Fn(u64, u64, u64) -> u64) -> T {
    use std::any::TypeId;
    if TypeId::of::<T>() == TypeId::of::<f64>() {
        // SAFETY: T is f64 (checked above), so these copy f64s into f64s.
        let (a, b, d): (f64, f64, f64) = unsafe { (std::mem::transmute_copy(&x), std::mem::transmute_copy(&y), std::mem::transmute_copy(&z)) };
        let r = f64::from_bits(f(a.to_bits(), b.to_bits(), d.to_bits()));
        unsafe { std::mem::transmute_copy(&r) }
    } else if TypeId::of::<T>() == TypeId::of::<F64x4>() {
        // SAFETY: T is F64x4 (checked above).
        let (a, b, d): (F64x4, F64x4, F64x4) = unsafe { (std::mem::transmute_copy(&x), std::mem::transmute_copy(&y), std::mem::transmute_copy(&z)) };
        let l = |i: usize| f64::from_bits(f(a.0[i].to_bits(), b.0[i].to_bits(), d.0[i].to_bits()));
        let r = F64x4::from([l(0), l(1), l(2), l(3)]);
        unsafe { std::mem::transmute_copy(&r) }
    } else if TypeId::of::<T>() == TypeId::of::<F64x8>() {
        // SAFETY: T is F64x8 (checked above).
        let lanes = |x: &T| <F64x8 as Pack<WIDE_LANES>>::to_lanes(unsafe { std::mem::transmute_copy(x) });
        let (a, b, d) = (lanes(&x), lanes(&y), lanes(&z));
        let r = <F64x8 as Pack<WIDE_LANES>>::from_lanes(std::array::from_fn(|i| f64::from_bits(f(a[i].to_bits(), b[i].to_bits(), d[i].to_bits()))));
        unsafe { std::mem::transmute_copy(&r) }
    } else {
        unreachable!("zip_bits is only called for f64, F64x4 and F64x8")
    }
}

/// 1.5·2⁵²: (y + MAGIC) − MAGIC rounds y to the nearest integer (ties to even), |y| < 2⁵¹; the
/// low bits of y + MAGIC then hold that integer in two's complement.
const MAGIC: f64 = 6755399441055744.0;
/// ln 2 in two parts (fdlibm), the first with 32 trailing zero bits, so that k·LN2_HI is exact
/// for |k| < 2²⁰.
const LN2_HI: f64 = 6.93147180369123816490e-01;
const LN2_LO: f64 = 1.90821492927058770002e-10;

#[path = "scalar_tables.rs"]
mod tables;

/// A table entry per lane, chosen by the bits of that lane of `x`.
#[inline(always)]
fn lookup<T: Lane, const K: usize>(x: T, table: &'static [f64; K], index: impl Fn(u64) -> usize) -> T {
    map_bits(x, |b| table[index(b) % K].to_bits())
}

/// The constants of [`exp_parts`] and [`ln_core`], and their packs (see [`konsts`]).
const EXP_K: [f64; 9] = [MAGIC, 32.0 * std::f64::consts::LOG2_E, LN2_HI / 32.0, LN2_LO / 32.0, 0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0];
static EXP_K_PACKS: [F64x4; 9] = splats(EXP_K);
const LN_K: [f64; 10] = [MAGIC, 1023.0, LN2_HI, LN2_LO, -0.5, 1.0 / 3.0, -0.25, 0.2, -1.0 / 6.0, 1.0 / 7.0];
static LN_K_PACKS: [F64x4; 10] = splats(LN_K);

const fn splats<const K: usize>(v: [f64; K]) -> [F64x4; K] {
    let mut out = [simba::simd::AutoSimd([0.0; LANES]); K];
    let mut i = 0;
    while i < K {
        out[i] = simba::simd::AutoSimd([v[i]; LANES]);
        i += 1;
    }
    out
}

/// Constant i of `vals` as a `T`. For a pack it is read through an opaque reference to its
/// pre-splatted copy, so that the load folds into the arithmetic that uses it as a memory
/// operand; a `c(x)` constant is instead broadcast into a register before each use (measured:
/// 423 such broadcasts in an inverse-dynamics pack; docs/performance.md, 24 Dec, sixth session).
/// The same value either way, so the same bits.
#[inline(always)]
fn konsts<T: Lane, const K: usize>(vals: &'static [f64; K], packs: &'static [F64x4; K]) -> impl Fn(usize) -> T {
    let p: &[F64x4; K] = if is_pack4::<T>() { std::hint::black_box(packs) } else { packs };
    move |i| {
        if is_pack4::<T>() {
            // SAFETY: T is F64x4 (checked).
            unsafe { std::mem::transmute_copy(&p[i]) }
        } else {
            c(vals[i])
        }
    }
}

/// The table-driven reduction of eʸ: y = (32 e + j) ln2/32 + r with |r| ≤ ln2/64 (k = 32 e + j
/// rounded from 32 y/ln 2, r = hi − lo with ln2/32 in two parts so that k·hi is exact), and
/// eʳ − 1 by its Taylor series to r⁶ (the next term is below 4e-18). Returns (2^e, 2^(j/32) as
/// hi + lo from [`tables`], eʳ − 1).
#[inline(always)]
fn exp_parts<T: Lane>(y: T) -> (T, T, T, T) {
    let kk = konsts::<T, 9>(&EXP_K, &EXP_K_PACKS);
    let magic: T = kk(0);
    let mb = MAGIC.to_bits();
    let kb = y * kk(1) + magic;
    let k = kb - magic;
    let r = (y - k * kk(2)) - k * kk(3);
    let r2 = r * r;
    let p = r + r2 * ((kk(4) + r * kk(5)) + r2 * ((kk(6) + r * kk(7)) + r2 * kk(8)));
    // The low bits of kb hold k (two's complement): j = k mod 32, e = ⌊k/32⌋.
    let scale = map_bits(kb, |b| (((b.wrapping_sub(mb) as i64) >> 5) + 1023).wrapping_shl(52) as u64);
    let t_hi = lookup(kb, &tables::EXP2_HI, |b| (b & 31) as usize);
    let t_lo = lookup(kb, &tables::EXP2_LO, |b| (b & 31) as usize);
    (scale, t_hi, t_lo, p)
}

/// eʸ for |y| ≤ 708 (a normal result): 2^e (T_j + T_j (eʳ − 1)) with T_j = 2^(j/32) in two
/// parts, [`exp_parts`]. Within about an ulp; only +, −, ×, table loads and exponent bits.
#[inline(always)]
fn exp_core<T: Lane>(y: T) -> T {
    let (scale, t_hi, t_lo, p) = exp_parts(y);
    scale * (t_hi + (t_lo + t_hi * p))
}

/// eʸ − 1 for −44 ≤ y ≤ 0: (2^e T_hi − 1) + 2^e (T_lo + T_hi (eʳ − 1)), which is eʳ − 1 itself
/// for |y| ≤ ln2/64 (j = e = 0), so the relative accuracy holds as y → 0; 2^e T_hi − 1 is exact
/// where 2^e T_hi ≥ ½ (Sterbenz) and |eʸ − 1| ≥ ½ where it is not; 2^e is normal for
/// y ≥ −44.
#[inline(always)]
fn expm1_core<T: Lane>(y: T) -> T {
    let (scale, t_hi, t_lo, p) = exp_parts(y);
    (scale * t_hi - T::one()) + scale * (t_lo + t_hi * p)
}

/// ln x for normal positive finite x, to an absolute error of about an ulp of ln x (what x^y
/// needs): x = 2^e m with m ∈ [1, 2) from the bits, c = 1 + (i + ½)/64 the centre of m's
/// 64th (m with its mantissa cut after 6 bits and a half added), r = (m − c)/c with m − c exact
/// (|r| < 1/128), ln x = e ln 2 + ln c + ln(1 + r), ln c from [`tables`], ln(1 + r) by its series
/// to r⁷ (the next term is below 3e-18).
#[inline(always)]
fn ln_core<T: Lane>(x: T) -> T {
    let kk = konsts::<T, 10>(&LN_K, &LN_K_PACKS);
    let magic: T = kk(0);
    let mb = MAGIC.to_bits();
    // The exponent as a float: the biased exponent's bits added to MAGIC's, then MAGIC taken off.
    let e = (map_bits(x, |b| (b >> 52).wrapping_add(mb)) - magic) - kk(1);
    let m = map_bits(x, |b| (b & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let centre = map_bits(x, |b| (b & 0x000f_c000_0000_0000) | 0x3ff0_2000_0000_0000);
    let index = |b: u64| ((b >> 46) & 63) as usize;
    let r = (m - centre) * lookup(x, &tables::INV_C, index);
    let r2 = r * r;
    let p = r + r2 * ((kk(4) + r * kk(5)) + r2 * ((kk(6) + r * kk(7)) + r2 * (kk(8) + r * kk(9))));
    let hi = e * kk(2) + lookup(x, &tables::LN_C_HI, index);
    let lo = e * kk(3) + lookup(x, &tables::LN_C_LO, index) + p;
    hi + lo
}

/// x^y = e^{y ln x} by the table-driven [`ln_core`] and [`exp_core`], written over the scalar
/// ([`sin_cos_poly`]'s way: the same bits for one value and for each lane; docs/model.md §7).
/// Where x is not a normal positive finite number, y is not finite or |y ln x| > 708 (a result
/// that over- or underflows), libm, lane by lane. Within 1e-12 relative of libm where the result
/// is normal (measured 1.8e-13; the error of e^{y ln x} grows with |y ln x|; tested:
/// `pow_and_tanh_poly_match_libm`).
#[inline(always)]
pub fn powf_poly<T: Lane>(x: T, y: T) -> T {
    let normal = x.simd_ge(c(f64::MIN_POSITIVE)) & x.simd_le(c(f64::MAX)) & y.simd_abs().simd_le(c(f64::MAX));
    // Every lane normal and in range (the common case): the same operations as below without
    // the selects, whose masks waited on the compares (on a, on the chain to the result): a
    // pack's x^y in 26 ns against 40 (docs/performance.md, 24 Dec, third session). The same bits.
    if normal.all() {
        let a = y * ln_core(x);
        if a.simd_abs().simd_le(c(708.0)).all() {
            return exp_core(a);
        }
    }
    if normal.none() {
        return x.simd_powf(y);
    }
    // The rejected lanes compute on 1 (finite, no exception) and take libm's below.
    let xs = x.select(normal, T::one());
    let ys = y.select(normal, T::zero());
    let a = ys * ln_core(xs);
    let ok = normal & a.simd_abs().simd_le(c(708.0));
    let p = exp_core(a.select(ok, T::zero()));
    if ok.all() {
        p
    } else {
        p.select(ok, x.simd_powf(y))
    }
}

/// tanh x = −t/(t + 2) with t = e^{−2|x|} − 1 ([`expm1_core`], accurate as x → 0; no
/// cancellation for large |x|, where t → −1), |x| clamped at 22 (where tanh is 1 in double),
/// the sign of x copied, NaN kept: no libm, the same bits for one value and for each lane.
/// Within 1e-15 relative of libm (tested: `pow_and_tanh_poly_match_libm`).
#[inline(always)]
pub fn tanh_poly<T: Lane>(x: T) -> T {
    let a = x.simd_abs();
    // Always inlined (a call would be compiled without the AVX2 features of a pack's caller).
    let t = pick(a.simd_gt(c(22.0)), T::one, #[inline(always)] || {
        let em = expm1_core(c::<T>(-2.0) * a.simd_min(c(22.0)));
        -em / (em + c(2.0))
    });
    // |t| with the sign of x; NaN stays NaN (a NaN fails every comparison above).
    let t = t.simd_abs().simd_copysign(x);
    t.select(x.simd_eq(x), x)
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
    consts_of(v)
}

/// A 3×3 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c33<T: Lane>(m: &Matrix3<f64>) -> Matrix3<T> {
    consts_of(m)
}

/// A 6×6 matrix of f64 constants as `T`.
#[inline(always)]
pub fn c66<T: Lane>(m: &Matrix6<f64>) -> Matrix6<T> {
    consts_of(m)
}

/// Every entry of `m` as `T` ([`c`]), written out as a loop: nalgebra's `map` was left as a call
/// for packs of eight, its splats then calls too (docs/performance.md, 25 Dec, second session).
#[inline(always)]
fn consts_of<T: Lane, const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> SMatrix<T, R, C> {
    let mut out = zeros::<T, R, C>();
    for j in 0..C {
        for i in 0..R {
            out[(i, j)] = c(m[(i, j)]);
        }
    }
    out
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

    /// Whether a and b are the same bits (or both NaN).
    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Each lane of a pack of `x`-lanes equals the f64 function on that lane, bit for bit.
    fn check_lanes(xs: [f64; 4], ys: [f64; 4]) {
        let p = powf_poly(F64x4::from(xs), F64x4::from(ys));
        let t = tanh_poly(F64x4::from(xs));
        for l in 0..4 {
            assert!(same(p.0[l], powf_poly(xs[l], ys[l])), "powf lane {l} of {xs:?}^{ys:?}");
            assert!(same(t.0[l], tanh_poly(xs[l])), "tanh lane {l} of {xs:?}");
        }
    }

    /// docs/model.md §7: powf within 1e-12 relative of libm (the bound) wherever the
    /// result is a normal number, and tanh within 1e-15, on random arguments of every scale (the
    /// friction law's |q̇|^δ with δ up to 20 included) and at the branch points; libm's result
    /// outside the covered range; each lane of mixed packs equal to the f64 function.
    #[test]
    fn pow_and_tanh_poly_match_libm() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let rel = |a: f64, b: f64| if same(a, b) { 0.0 } else { (a - b).abs() / b.abs() };
        let (mut worst_pow, mut worst_tanh, mut worst_friction) = ((0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0));
        for i in 0..300_000 {
            let x = 10f64.powf(rng.random_range(-300.0..300.0) * if i % 2 == 0 { 1.0 } else { 0.01 });
            let y = rng.random_range(-1.0..1.0) * 10f64.powf(rng.random_range(-3.0..1.5));
            let (p, l) = (powf_poly(x, y), x.powf(y));
            if l.is_normal() {
                let e = rel(p, l);
                if e > worst_pow.0 {
                    worst_pow = (e, x, y);
                }
            } else {
                assert!(same(p, l), "{x}^{y}: {p} vs libm {l} (not a normal result: libm's)");
            }
            // The friction law's range: |q̇| from 1e-6 to 2 rad/s, δ from 0 to 20.
            let (v, d) = (10f64.powf(rng.random_range(-6.0..0.31)), rng.random_range(0.0..20.0));
            let e = rel(powf_poly(v, d), v.powf(d));
            if e > worst_friction.0 {
                worst_friction = (e, v, d);
            }
            let t = rng.random_range(-1.0..1.0) * 10f64.powf(rng.random_range(-12.0..1.6));
            let e = rel(tanh_poly(t), t.tanh());
            if e > worst_tanh.0 {
                worst_tanh = (e, t);
            }
            if i % 1000 == 0 {
                check_lanes([x, 0.0, t.abs(), 1.0], [y, 2.5, 15.2, y]);
                check_lanes([t, -t, 2.0 * t, 0.5], [0.5, y, -y, 1e300]);
                // Every lane normal and in range (powf_poly's path without selects), and every
                // lane normal with one result out of range.
                check_lanes([v, 1.5 * v, 0.3, 1.7], [d, d, 11.75, 0.5]);
                check_lanes([1e-300, v, 0.5, 2.0], [3.0, d, d, d]);
            }
        }
        // The branch point of tanh (22) and the edges of the exp reduction's intervals (2|x| at
        // odd multiples of ln2/64, where k steps), ulp by ulp.
        let edges = (0..40).map(|k| (2 * k + 1) as f64 * std::f64::consts::LN_2 / 256.0);
        for x0 in edges.chain([22.0, 0.5493061443340548]) {
            for d in -50i64..=50 {
                let t = f64::from_bits((x0.to_bits() as i64 + d) as u64);
                for t in [t, -t] {
                    let e = rel(tanh_poly(t), t.tanh());
                    if e > worst_tanh.0 {
                        worst_tanh = (e, t);
                    }
                }
            }
        }
        eprintln!("worst relative difference from libm: powf {:e} at {:e}^{:e}, tanh {:e} at {:e}", worst_pow.0, worst_pow.1, worst_pow.2, worst_tanh.0, worst_tanh.1);
        eprintln!("powf on the friction law's range: {:e} at {:e}^{:e}", worst_friction.0, worst_friction.1, worst_friction.2);
        assert!(worst_pow.0 <= 1e-12, "{worst_pow:?}");
        assert!(worst_friction.0 <= 1e-13, "{worst_friction:?}");
        assert!(worst_tanh.0 <= 1e-15, "{worst_tanh:?}");
        // Exact where libm is exact on the friction law's inputs at rest and at 1 rad/s.
        assert_eq!(powf_poly(1.0, 11.75), 1.0);
        assert_eq!(powf_poly(2.0, 0.0), 1.0);
        // Edge cases are libm's.
        for (x, y) in [(0.0, 2.5), (0.0, 0.0), (-2.0, 3.0), (-2.0, 0.5), (f64::INFINITY, 2.0), (f64::NAN, 1.0), (2.0, f64::NAN), (1e-310, 0.5), (10.0, 400.0), (0.1, 400.0)] {
            assert!(same(powf_poly(x, y), x.powf(y)), "{x}^{y}");
        }
        for x in [0.0, -0.0, 1e-320, 30.0, -30.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert!(same(tanh_poly(x), x.tanh()), "tanh {x}");
        }
    }
}
