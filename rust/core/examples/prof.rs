use std::time::Instant;
use uwarm_core::ident::{paper_identification, IdentifiedDynamics, derivatives::DynamicsDerivatives};
use nalgebra::DMatrix;
fn main() {
    let m = paper_identification(&uwarm_core::paper_model(), None, 0).unwrap();
    let mut d = IdentifiedDynamics::new(m.clone()).unwrap();
    let mut dd = DynamicsDerivatives::new(m).unwrap();
    let q = [0.1, 0.5, -1.0, -1.0, -1.5, 0.2]; let v = [0.3, -0.2, 0.5, 0.4, -0.6, 0.7]; let a = [1.0; 6];
    let mut out = vec![0.0; 6]; let mut mm = vec![0.0; 36];
    let reps = 20000;
    let t = Instant::now(); for _ in 0..reps { d.inverse_dynamics(&q, &v, &a, &mut out).unwrap(); } println!("ID f64 {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let t = Instant::now(); for _ in 0..reps { d.mass_matrix(&q, &mut mm).unwrap(); } println!("M f64 {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let (mut jq, mut jv) = (DMatrix::zeros(6, 6), DMatrix::zeros(6, 6));
    let t = Instant::now(); for _ in 0..reps { dd.inverse_dynamics_derivatives(&q, &v, &a, &mut jq, &mut jv).unwrap(); } println!("ID derivs {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let t = Instant::now(); for _ in 0..reps { dd.forward_dynamics(&q, &v, &a, &mut out).unwrap(); } println!("FD {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let t = Instant::now(); for _ in 0..reps { let _ = dd.forward_dynamics_derivatives(&q, &v, &a).unwrap(); } println!("FD derivs {:.2} us", t.elapsed().as_secs_f64() / reps as f64 * 1e6);
    let x = DMatrix::<f64>::from_fn(12, 12, |r, c| (r * 3 + c) as f64 * 0.01); let b = DMatrix::<f64>::from_fn(12, 6, |r, c| (r + c) as f64 * 0.01);
    let t = Instant::now(); let mut s = 0.0; for _ in 0..reps { let y = x.transpose() * (&x * &x); let z = b.transpose() * &x * &b; s += y[(0,0)] + z[(0,0)]; } println!("2 12x12 matmul chain {:.2} us {}", t.elapsed().as_secs_f64() / reps as f64 * 1e6, s > 0.0);
}
