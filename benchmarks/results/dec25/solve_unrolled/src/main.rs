// The L D Lᵀ solve of rust/core/src/kernel.rs (`spd_solve_lanes_in_place`, main at 37c3f20) as v1,
// and the same operations with every loop of constant trip count on a copy as v2: bits compared,
// then both timed on 64 random 6 × 6 packs in the AVX2 build. `cargo run --release` (offline works
// with the registry cache). docs/performance.md, 25 Dec.
use nalgebra::{SMatrix, SVector, SimdBool, SimdRealField, SimdValue};
use simba::simd::AutoSimd;
use std::hint::black_box;
type F64x4 = AutoSimd<[f64; 4]>;

#[inline(always)]
fn zeros<T: SimdRealField + Copy, const R: usize, const C: usize>() -> SMatrix<T, R, C> {
    SMatrix::from_array_storage(nalgebra::ArrayStorage([[T::zero(); R]; C]))
}

// The current code.
#[inline(always)]
pub fn v1<T: SimdRealField + Copy, const N: usize>(l: &mut SMatrix<T, N, N>, rhs: &mut SVector<T, N>) -> T::SimdBool
where T::Element: SimdRealField {
    let mut inv_d = zeros::<T, N, 1>();
    let mut failed = T::zero().simd_ne(T::zero());
    for j in 0..N {
        for k in 0..j {
            let ljk = l[(k, j)];
            for i in j..N {
                l[(i, j)] = -ljk * l[(i, k)] + l[(i, j)];
            }
        }
        let d = l[(j, j)];
        failed = failed | !d.simd_gt(T::zero());
        if failed.all() {
            return failed;
        }
        let inv = T::one() / d;
        inv_d[j] = inv;
        for i in j + 1..N {
            l[(j, i)] = l[(i, j)] * inv;
        }
    }
    let original = if failed.any() { Some(*rhs) } else { None };
    for i in 0..N {
        let yi = rhs[i];
        for r in i + 1..N {
            rhs[r] = -yi * l[(i, r)] + rhs[r];
        }
    }
    for i in (0..N).rev() {
        let mut x = rhs[i] * inv_d[i];
        for k in i + 1..N {
            x = -l[(i, k)] * rhs[k] + x;
        }
        rhs[i] = x;
    }
    if let Some(original) = original {
        for i in 0..N {
            rhs[i] = original[i].select(failed, rhs[i]);
        }
    }
    failed
}

// Constant trip counts, on a local copy.
#[inline(always)]
pub fn v2<T: SimdRealField + Copy, const N: usize>(lm: &mut SMatrix<T, N, N>, rhs_m: &mut SVector<T, N>) -> T::SimdBool
where T::Element: SimdRealField {
    let mut l = *lm;
    let mut rhs = *rhs_m;
    let mut inv_d = zeros::<T, N, 1>();
    let mut failed = T::zero().simd_ne(T::zero());
    for j in 0..N {
        for k in 0..N {
            if k < j {
                let ljk = l[(k, j)];
                for i in 0..N {
                    if i >= j {
                        l[(i, j)] = -ljk * l[(i, k)] + l[(i, j)];
                    }
                }
            }
        }
        let d = l[(j, j)];
        failed = failed | !d.simd_gt(T::zero());
        let inv = T::one() / d;
        inv_d[j] = inv;
        for i in 0..N {
            if i > j {
                l[(j, i)] = l[(i, j)] * inv;
            }
        }
    }
    if failed.all() {
        *lm = l;
        return failed;
    }
    let original = rhs;
    for i in 0..N {
        let yi = rhs[i];
        for r in 0..N {
            if r > i {
                rhs[r] = -yi * l[(i, r)] + rhs[r];
            }
        }
    }
    for ii in 0..N {
        let i = N - 1 - ii;
        let mut x = rhs[i] * inv_d[i];
        for k in 0..N {
            if k > i {
                x = -l[(i, k)] * rhs[k] + x;
            }
        }
        rhs[i] = x;
    }
    if failed.any() {
        for i in 0..N {
            rhs[i] = original[i].select(failed, rhs[i]);
        }
    }
    *lm = l;
    *rhs_m = rhs;
    failed
}

#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn run1(l: &mut SMatrix<F64x4, 6, 6>, r: &mut SVector<F64x4, 6>) -> <F64x4 as SimdValue>::SimdBool { v1(l, r) }
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn run2(l: &mut SMatrix<F64x4, 6, 6>, r: &mut SVector<F64x4, 6>) -> <F64x4 as SimdValue>::SimdBool { v2(l, r) }

fn main() {
    let mut x = 12345u64;
    let mut u = || { x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5 };
    let mut mats = vec![];
    for _ in 0..64 {
        let g = SMatrix::<f64, 6, 6>::from_fn(|_, _| u());
        let a: [SMatrix<f64, 6, 6>; 4] = std::array::from_fn(|_| { let g2 = SMatrix::<f64,6,6>::from_fn(|_,_| u()); g2 * g2.transpose() + g * 0.0 + SMatrix::identity() * 0.1 });
        let m = SMatrix::<F64x4, 6, 6>::from_fn(|i, j| AutoSimd([a[0][(i, j)], a[1][(i, j)], a[2][(i, j)], a[3][(i, j)]]));
        let b = SVector::<F64x4, 6>::from_fn(|_, _| AutoSimd([u(), u(), u(), u()]));
        mats.push((m, b));
    }
    // bits
    for (m, b) in &mats {
        let (mut m1, mut b1, mut m2, mut b2) = (*m, *b, *m, *b);
        let f1 = unsafe { run1(&mut m1, &mut b1) };
        let f2 = unsafe { run2(&mut m2, &mut b2) };
        assert_eq!(f1, f2);
        for i in 0..6 { for l in 0..4 { assert_eq!(b1[i].0[l].to_bits(), b2[i].0[l].to_bits()); } }
        for i in 0..36 { for l in 0..4 { assert_eq!(m1.as_slice()[i].0[l].to_bits(), m2.as_slice()[i].0[l].to_bits()); } }
    }
    println!("bits equal");
    for round in 0..3 {
        for (name, f) in [("v1", run1 as unsafe fn(&mut _, &mut _) -> _), ("v2", run2)] {
            let n = 2_000_000;
            let t0 = std::time::Instant::now();
            let mut acc = 0.0;
            for k in 0..n {
                let (mut m, mut b) = mats[k & 63];
                black_box(unsafe { f(black_box(&mut m), black_box(&mut b)) });
                acc += b[5].0[0];
            }
            println!("{round} {name}: {:.1} ns {}", t0.elapsed().as_secs_f64() / n as f64 * 1e9, acc > 1e300);
        }
    }
}
