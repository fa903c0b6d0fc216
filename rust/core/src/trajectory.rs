//! Finite Fourier-series joint trajectories, eq. (29), with Table 2's coefficients (docs/model.md §9).
//!
//! θ_n(t) = Σ_j [a_{j,n}/(ω_f j) sin(ω_f j t) − b_{j,n}/(ω_f j) cos(ω_f j t)] + q_init(n),
//! with a, b in rad/s, ω_f in rad/s and q_init in rad.

use crate::error::{Error, Result};

/// Table 2 of the paper: A_{j,n} (deg/s), rows j = 1..5, columns joints 1..6.
pub const TABLE2_A: [[f64; 6]; 5] = [
    [6.456, -6.090, -6.960, -1.226, -2.516, -4.262],
    [-0.658, -3.999, 6.402, 7.399, -5.453, -6.304],
    [6.674, -4.390, 6.148, 7.696, 6.184, -1.603],
    [1.729, 6.192, 6.661, -6.111, 6.982, 6.552],
    [3.752, 0.274, 7.985, 3.605, 7.305, -3.889],
];
/// Table 2 of the paper: B_{j,n} (deg/s).
pub const TABLE2_B: [[f64; 6]; 5] = [
    [6.857, -3.340, -1.701, -1.850, -7.570, 4.585],
    [6.914, 5.384, 5.473, -6.050, -7.808, -7.085],
    [3.448, 6.980, 0.288, 2.183, 4.043, -0.635],
    [-4.971, 7.308, -1.035, 3.577, 0.603, -6.837],
    [-6.934, -1.322, -6.248, -7.173, 3.457, 0.345],
];
/// Working-point centre q_c (deg), docs/model.md §2.
pub const PAPER_CENTRE_DEG: [f64; 6] = [0.0, 30.0, -60.0, -60.0, -90.0, 0.0];
/// Base frequency ω_f = 2π·0.1 rad/s (docs/model.md §9).
pub const PAPER_BASE_FREQUENCY: f64 = 2.0 * std::f64::consts::PI * 0.1;

/// A Fourier trajectory, eq. (29).
#[derive(Debug, Clone, PartialEq)]
pub struct FourierTrajectory {
    /// Sine coefficients a (harmonics × dof, row-major), rad/s.
    pub a: Vec<f64>,
    /// Cosine coefficients b (harmonics × dof, row-major), rad/s.
    pub b: Vec<f64>,
    /// Offset q_init (rad).
    pub q_init: Vec<f64>,
    /// ω_f (rad/s).
    pub base_frequency: f64,
    /// Number of harmonics.
    pub harmonics: usize,
    /// Number of joints.
    pub dof: usize,
}

impl FourierTrajectory {
    /// Build and validate: `a`, `b` row-major (harmonics × dof) in rad/s.
    pub fn new(a: Vec<f64>, b: Vec<f64>, q_init: Vec<f64>, base_frequency: f64) -> Result<Self> {
        let dof = q_init.len();
        if dof == 0 {
            return Err(Error::InvalidParameter { name: "q_init".into(), value: "[]".into(), expected: "one offset per joint".into() });
        }
        if a.len() % dof != 0 || a.is_empty() {
            return Err(Error::InvalidParameter {
                name: "a".into(),
                value: format!("{} values", a.len()),
                expected: format!("a (harmonics × {dof}) array"),
            });
        }
        crate::error::check_vec("b", &b, a.len())?;
        crate::error::check_finite("a", &a)?;
        crate::error::check_finite("q_init", &q_init)?;
        if !(base_frequency > 0.0 && base_frequency.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "base_frequency".into(),
                value: base_frequency.to_string(),
                expected: "> 0 rad/s".into(),
            });
        }
        Ok(FourierTrajectory { harmonics: a.len() / dof, dof, a, b, q_init, base_frequency })
    }

    fn table2(scale: f64, offset_deg: [f64; 6]) -> Self {
        let k = scale * std::f64::consts::PI / 180.0;
        let a = TABLE2_A.iter().flatten().map(|v| v * k).collect();
        let b = TABLE2_B.iter().flatten().map(|v| v * k).collect();
        let q = PAPER_CENTRE_DEG.iter().zip(offset_deg).map(|(c, o)| (c + o).to_radians()).collect();
        FourierTrajectory::new(a, b, q, PAPER_BASE_FREQUENCY).expect("Table 2 is valid")
    }

    /// The excitation (identification) trajectory: Table 2 as is, κ = 1,
    /// q_init = q_c + [10, −10, 10, −10, 10, −10]° (docs/model.md §9).
    pub fn paper_excitation() -> Self {
        Self::table2(1.0, [10.0, -10.0, 10.0, -10.0, 10.0, -10.0])
    }

    /// The tracking ("validation") trajectory: κ = 2.5, q_init = q_c (docs/model.md §9).
    pub fn paper_tracking() -> Self {
        Self::table2(2.5, [0.0; 6])
    }

    /// Reference position, velocity and acceleration at time t (s), written into the slices:
    /// eq. (29) and its derivatives. The harmonics' sin jωt and cos jωt come from sin ωt and
    /// cos ωt ([`crate::scalar::sin_cos_poly`]) by the angle-addition recurrence (an ulp or so
    /// per harmonic), and 1/(jω) is taken once per harmonic: one sin/cos and one division per
    /// call instead of one per harmonic and one per harmonic and joint (docs/performance.md).
    #[inline]
    pub fn eval_into(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let n = self.dof;
        let (q, qd, qdd) = (&mut q[..n], &mut qd[..n], &mut qdd[..n]);
        q.copy_from_slice(&self.q_init);
        qd.fill(0.0);
        qdd.fill(0.0);
        let w = self.base_frequency;
        let (s1, c1) = crate::scalar::sin_cos_poly(w * t);
        let (mut s, mut c) = (s1, c1);
        for j in 0..self.harmonics {
            let wj = w * (j + 1) as f64;
            let inv = 1.0 / wj;
            let (a, b) = (&self.a[j * n..(j + 1) * n], &self.b[j * n..(j + 1) * n]);
            for i in 0..n {
                let x = a[i] * s - b[i] * c;
                q[i] += x * inv;
                qd[i] += a[i] * c + b[i] * s;
                qdd[i] -= wj * x;
            }
            // sin (j+1)ωt and cos (j+1)ωt.
            (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
        }
    }

    /// (q_d, q̇_d, q̈_d) at time t.
    pub fn eval(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.dof;
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.eval_into(t, &mut q, &mut qd, &mut qdd);
        (q, qd, qdd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let tr = FourierTrajectory::paper_tracking();
        let h = 1e-5;
        for &t in &[0.0, 1.3, 4.7, 9.9] {
            let (qp, qdp, _) = tr.eval(t + h);
            let (qm, qdm, _) = tr.eval(t - h);
            let (_, qd, qdd) = tr.eval(t);
            for i in 0..6 {
                assert!(((qp[i] - qm[i]) / (2.0 * h) - qd[i]).abs() < 1e-8);
                assert!(((qdp[i] - qdm[i]) / (2.0 * h) - qdd[i]).abs() < 1e-7);
            }
        }
    }

    /// Eq. (29) summed term by term with libm's sin and cos of jωt (the independent reference
    /// of the recurrence in `eval_into`), for 40 harmonics up to t = 1000 s.
    #[test]
    fn recurrence_matches_the_direct_sum() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (h, n) = (40, 3);
        let a: Vec<f64> = (0..h * n).map(|_| rng.random_range(-0.1..0.1)).collect();
        let b: Vec<f64> = (0..h * n).map(|_| rng.random_range(-0.1..0.1)).collect();
        let tr = FourierTrajectory::new(a.clone(), b.clone(), vec![0.3, -0.2, 0.1], 0.7).unwrap();
        let mut worst = 0.0f64;
        for k in 0..2000 {
            let t = k as f64 * 0.5;
            let (q, qd, qdd) = tr.eval(t);
            for i in 0..n {
                let (mut rq, mut rv, mut ra) = (tr.q_init[i], 0.0, 0.0);
                for j in 0..h {
                    let wj = 0.7 * (j + 1) as f64;
                    let (s, c) = (wj * t).sin_cos();
                    let (aj, bj) = (a[j * n + i], b[j * n + i]);
                    rq += (aj * s - bj * c) / wj;
                    rv += aj * c + bj * s;
                    ra += wj * (bj * c - aj * s);
                }
                worst = worst.max((q[i] - rq).abs()).max((qd[i] - rv).abs()).max((qdd[i] - ra).abs() / 28.0);
            }
        }
        // The recurrence loses about an ulp per harmonic and the angles jωt reach 2.8e4 rad.
        eprintln!("worst difference from the direct sum: {worst:e}");
        assert!(worst < 1e-11, "{worst:e}");
    }

    #[test]
    fn excitation_peaks_are_as_model_md_says() {
        // docs/model.md §9: peak |q̇| ≈ 0.5 rad/s, |q̈| ≤ 1.2 rad/s² at κ = 1; ≈ 1.36 rad/s at κ = 2.5.
        let ex = FourierTrajectory::paper_excitation();
        let tr = FourierTrajectory::paper_tracking();
        let (mut v1, mut a1, mut v2) = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..10000 {
            let t = k as f64 * 1e-3;
            let (_, qd, qdd) = ex.eval(t);
            v1 = qd.iter().fold(v1, |m, x| m.max(x.abs()));
            a1 = qdd.iter().fold(a1, |m, x| m.max(x.abs()));
            let (_, qd, _) = tr.eval(t);
            v2 = qd.iter().fold(v2, |m, x| m.max(x.abs()));
        }
        assert!((0.4..0.6).contains(&v1), "{v1}");
        assert!(a1 <= 1.2, "{a1}");
        assert!((1.25..1.45).contains(&v2), "{v2}");
    }
}
