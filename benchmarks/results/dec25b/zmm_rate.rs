// The check that this host executes 512-bit f64 operations at full width (run before writing
// zmm::F64x8): 12 independent chains of a·m + c, in ymm (4 lanes) and zmm (8 lanes).
// `cargo new`, this as src/main.rs, `cargo run --release`. Output on this host (3 rounds):
//   ymm 10.647 Gop/s  zmm 13.265 Gop/s  flops ratio zmm/ymm 2.49
//   ymm 13.283 Gop/s  zmm 13.706 Gop/s  flops ratio zmm/ymm 2.06
//   ymm 13.299 Gop/s  zmm 13.150 Gop/s  flops ratio zmm/ymm 1.98
// i.e. the same instruction rate, twice the lanes.
use std::arch::x86_64::*;
use std::time::Instant;
#[target_feature(enable = "avx2")]
unsafe fn ymm(n: usize) -> f64 {
    let mut acc = [_mm256_set1_pd(1.0); 12];
    let m = _mm256_set1_pd(0.9999999); let a = _mm256_set1_pd(1e-9);
    for _ in 0..n { for k in 0..12 { acc[k] = _mm256_add_pd(_mm256_mul_pd(acc[k], m), a); } }
    let mut s = 0.0; for k in 0..12 { let mut o=[0.0;4]; _mm256_storeu_pd(o.as_mut_ptr(), acc[k]); s += o.iter().sum::<f64>(); } s
}
#[target_feature(enable = "avx512f")]
unsafe fn zmm(n: usize) -> f64 {
    let mut acc = [_mm512_set1_pd(1.0); 12];
    let m = _mm512_set1_pd(0.9999999); let a = _mm512_set1_pd(1e-9);
    for _ in 0..n { for k in 0..12 { acc[k] = _mm512_add_pd(_mm512_mul_pd(acc[k], m), a); } }
    let mut s = 0.0; for k in 0..12 { s += _mm512_reduce_add_pd(acc[k]); } s
}
fn main() {
    let n = 20_000_000;
    for _ in 0..3 {
        let t = Instant::now(); let s = unsafe { ymm(n) }; let dy = t.elapsed().as_secs_f64();
        let t = Instant::now(); let s2 = unsafe { zmm(n) }; let dz = t.elapsed().as_secs_f64();
        let ops = (n * 12 * 2) as f64;
        println!("ymm {:.3} Gop/s ({:.2} ns/op)  zmm {:.3} Gop/s   flops ratio zmm/ymm {:.2}  {} {}", ops/dy/1e9, dy/ops*1e9, ops/dz/1e9, (2.0*dy)/dz, s, s2);
    }
}
