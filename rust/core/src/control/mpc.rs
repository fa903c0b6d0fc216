//! Receding-horizon iLQR / MPC on the identified model, with torque limits as box
//! constraints (box-DDP: a projected-Newton box QP in the backward pass, Tassa et al. 2014).
//!
//! **Model** (identified only, docs/model.md §10; never the simulator's true parameters):
//! x = (q, q̇), u = τ, the identified forward dynamics q̈ = M̂⁻¹(q)(u + d̂ − ĥ(q, q̇)) stepped like
//! the simulator (semi-implicit Euler at the control period Δ: q̇⁺ = q̇ + Δ q̈, q⁺ = q + Δ q̇⁺).
//! Its Jacobians A = ∂x⁺/∂x, B = ∂x⁺/∂u are exact ([`crate::ident::derivatives`], forward-mode
//! AD), not finite differences.
//!
//! **Offset-free estimate d̂** (N·m): the identified model is dry and friction-approximated, so
//! the water's torques and the friction's temperature drift are a slowly varying model error.
//! Each step the residual of the last step, r = M̂(q⁻)(q̇ − q̇⁻)/Δ + ĥ(q⁻, q̇⁻) − u⁻ (u⁻ the
//! applied, clipped torque, which the controller knows), is low-pass filtered:
//! d̂ ← d̂ + (Δ/T_d)(r − d̂). d̂ is held constant over the horizon.
//!
//! **Reference over the horizon**: the observation gives q_d, q̇_d, q̈_d at the current time
//! only, and the scored suites have no preview; the controller assumes the reference keeps
//! its current acceleration: q_r(t + kΔ) = q_d + q̇_d kΔ + ½ q̈_d (kΔ)², q̇_r = q̇_d + q̈_d kΔ.
//!
//! **Cost**: Σ_{k<N} ½‖x_k − r_k‖²_Q + ½‖u_k − u_ref,k‖²_R + ½‖x_N − r_N‖²_P with
//! u_ref,k = τ̂(q_r, q̇_r, q̈_d) − d̂ (the identified feedforward, so exact tracking costs
//! nothing), per joint Q = diag((M̄ω²)², c (M̄ω)²), R = 1 N⁻²m⁻² — the continuous LQR of a
//! double integrator of inertia M̄ with these weights has K_p = M̄ω², K_d = M̄ω√(c + 2)
//! (ζ = 1 at c = 2) — and P the discrete-time LQR cost-to-go (Riccati solution) of that
//! double integrator per joint, so that a short horizon acts like an infinite one.
//!
//! **Solve** (real-time iteration): warm start from the previous plan shifted by the steps
//! since it was made, rolled out from the measured state through its feedback gains;
//! `iterations` iLQR iterations (box-QP backward pass, line search α ∈ {1, ½, ¼, ⅛}), a fixed
//! amount of work per step (the result never depends on the clock). Between re-plans
//! (`replan_every` > 1) the plan's feedback policy u = ū_j + K_j (x − x̄_j) is applied.

use super::computed_torque::{take_model_key, SolveTime};
use super::{check_gain, check_io, check_scalar, normalise, parse_toml, read_text, Controller, PAPER_NOMINAL_INERTIA, PAPER_TORQUE_LIMITS};
use crate::error::{Error, Result};
use crate::ident::derivatives::DynamicsDerivatives;
use crate::ident::IdentifiedDynamics;
use nalgebra::{DMatrix, DVector};

/// Gains of [`Mpc`]. Defaults: horizon N = 10 steps of 1 ms, 1 iLQR iteration per step,
/// re-plan every step, one linearisation point (the current state), ω = 150 rad/s on every joint, c = 2 (ζ = 1), M̄ of the paper arm,
/// T_d = 5 ms, τ_max of the paper arm, dt = 1 ms.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcGains {
    /// Horizon N (steps of `dt`).
    pub horizon: usize,
    /// iLQR iterations per solve.
    pub iterations: usize,
    /// Re-plan every k control steps (between: the plan's feedback policy).
    pub replan_every: usize,
    /// Linearisation points L along the horizon (1 ≤ L ≤ N): step k uses the exact Jacobians
    /// at point ⌊kL/N⌋ of the rollout (L = N: every step; L = 1: those at the current state
    /// for the whole horizon). The rollouts and costs always use the nonlinear model.
    pub linearisations: usize,
    /// Tracking bandwidth ω per joint (rad/s): Q_q = (M̄ω²)².
    pub bandwidth: Vec<f64>,
    /// Velocity weight c: Q_q̇ = c (M̄ω)² (c = 2: critically damped).
    pub velocity_weight: f64,
    /// Weight scale M̄ per joint (kg·m²): a design constant, not a true parameter.
    pub nominal_inertia: Vec<f64>,
    /// Time constant T_d of the model-error estimate d̂ (s); 0 disables it (d̂ = 0).
    pub observer_time_constant: f64,
    /// Levenberg–Marquardt regularisation of Q_uu, relative to R (dimensionless).
    pub regularisation: f64,
    /// Torque limits τ_max (N·m): the box of the QP and the action scale; the env's.
    pub torque_limits: Vec<f64>,
    /// Control period (s) = env dt × frame_skip; also the planning step Δ.
    pub dt: f64,
}

impl Default for MpcGains {
    fn default() -> Self {
        MpcGains {
            horizon: 10,
            iterations: 1,
            replan_every: 1,
            linearisations: 1,
            bandwidth: vec![150.0; 6],
            velocity_weight: 2.0,
            nominal_inertia: PAPER_NOMINAL_INERTIA.to_vec(),
            observer_time_constant: 5e-3,
            regularisation: 1e-9,
            torque_limits: PAPER_TORQUE_LIMITS.to_vec(),
            dt: 1e-3,
        }
    }
}

impl MpcGains {
    /// The documented defaults.
    pub fn paper() -> Self {
        Self::default()
    }
    /// The gains as TOML text (the format `from_toml_str` reads).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("gains serialise")
    }
    /// Validate sizes, signs and ranges.
    pub fn validate(&self) -> Result<()> {
        let n = self.torque_limits.len();
        check_gain("torque_limits", &self.torque_limits, n, true)?;
        check_gain("bandwidth", &self.bandwidth, n, true)?;
        check_gain("nominal_inertia", &self.nominal_inertia, n, true)?;
        check_scalar("velocity_weight", self.velocity_weight, false)?;
        check_scalar("observer_time_constant", self.observer_time_constant, false)?;
        check_scalar("regularisation", self.regularisation, false)?;
        check_scalar("dt", self.dt, true)?;
        let count = |name: &str, v: usize, lo: usize, hi: usize| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(Error::InvalidParameter { name: name.into(), value: v.to_string(), expected: format!("an integer in [{lo}, {hi}]") })
            }
        };
        count("horizon", self.horizon, 1, 1000)?;
        count("iterations", self.iterations, 1, 100)?;
        count("replan_every", self.replan_every, 1, self.horizon)?;
        count("linearisations", self.linearisations, 1, self.horizon)?;
        if self.observer_time_constant > 0.0 && self.observer_time_constant < self.dt {
            return Err(Error::InvalidParameter {
                name: "observer_time_constant".into(),
                value: self.observer_time_constant.to_string(),
                expected: format!("0 (off) or ≥ dt = {} s", self.dt),
            });
        }
        Ok(())
    }
    /// Parse gains from TOML text (missing fields take the defaults); `controller`, if
    /// given, must be "mpc"; an `identified_model` key is returned apart.
    pub fn from_toml_str(text: &str, file: &str) -> Result<(Self, Option<String>)> {
        let mut t: toml::Table = parse_toml(text, file)?;
        let controller = t.remove("controller");
        super::smc::check_kind(file, controller.as_ref().and_then(|v| v.as_str()), "mpc")?;
        let model = take_model_key(&mut t, file)?;
        let g: MpcGains = super::smc::merge_defaults(Self::default(), t, file)?;
        g.validate()?;
        Ok((g, model))
    }
    /// Load gains from a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<(Self, Option<String>)> {
        Self::from_toml_str(&read_text(path)?, &path.display().to_string())
    }
}

/// Result of [`box_qp`].
#[derive(Debug, Clone)]
pub struct BoxQpSolution {
    /// The minimiser.
    pub x: DVector<f64>,
    /// Per coordinate: free (not held at a bound by the gradient).
    pub free: Vec<bool>,
    /// Cholesky factor of the Hessian's free block (None if no coordinate is free).
    pub free_factor: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
}

fn sub_matrix(h: &DMatrix<f64>, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |r, c| h[(rows[r], cols[c])])
}

/// Projected-Newton box QP: min ½ xᵀHx + gᵀx subject to lo ≤ x ≤ hi, from `x0` (Bertsekas
/// 1982; the form of Tassa et al. 2014). H must be positive definite on the free set; None
/// if a free block cannot be factored.
pub fn box_qp(h: &DMatrix<f64>, g: &DVector<f64>, lo: &DVector<f64>, hi: &DVector<f64>, x0: &DVector<f64>) -> Option<BoxQpSolution> {
    let n = g.len();
    let clamp = |x: &DVector<f64>| DVector::from_fn(n, |i, _| x[i].clamp(lo[i], hi[i]));
    let value = |x: &DVector<f64>| 0.5 * x.dot(&(h * x)) + g.dot(x);
    let mut x = clamp(x0);
    let mut f = value(&x);
    let mut free = vec![true; n];
    let mut factor = None;
    for _ in 0..50 {
        let grad = g + h * &x;
        for i in 0..n {
            free[i] = !((x[i] <= lo[i] && grad[i] > 0.0) || (x[i] >= hi[i] && grad[i] < 0.0));
        }
        let fi: Vec<usize> = (0..n).filter(|&i| free[i]).collect();
        if fi.is_empty() {
            return Some(BoxQpSolution { x, free, free_factor: None });
        }
        let chol = sub_matrix(h, &fi, &fi).cholesky()?;
        let gf = DVector::from_fn(fi.len(), |r, _| grad[fi[r]]);
        if gf.norm() <= 1e-12 * (1.0 + g.norm()) {
            factor = Some(chol);
            break;
        }
        // Newton direction on the free set (clamped coordinates stay).
        let step = chol.solve(&gf);
        let mut dir = DVector::zeros(n);
        for (r, &i) in fi.iter().enumerate() {
            dir[i] = -step[r];
        }
        let slope = grad.dot(&dir);
        let mut alpha = 1.0;
        let mut accepted = None;
        while alpha > 1e-10 {
            let xn = clamp(&(&x + alpha * &dir));
            let fnew = value(&xn);
            if fnew - f <= 0.1 * alpha * slope.min(0.0) + 1e-14 * f.abs() {
                accepted = Some((xn, fnew));
                break;
            }
            alpha *= 0.6;
        }
        factor = Some(chol);
        match accepted {
            Some((xn, fnew)) => {
                let done = (f - fnew).abs() <= 1e-14 * (1.0 + f.abs());
                x = xn;
                f = fnew;
                if done {
                    break;
                }
            }
            None => break,
        }
    }
    // The free set and factor at the returned point.
    let grad = g + h * &x;
    for i in 0..n {
        free[i] = !((x[i] <= lo[i] && grad[i] > 0.0) || (x[i] >= hi[i] && grad[i] < 0.0));
    }
    let fi: Vec<usize> = (0..n).filter(|&i| free[i]).collect();
    let _ = factor;
    let free_factor = if fi.is_empty() { None } else { Some(sub_matrix(h, &fi, &fi).cholesky()?) };
    Some(BoxQpSolution { x, free, free_factor })
}

/// Discrete-time LQR cost-to-go P (2×2, row-major) of a double integrator of inertia m
/// stepped semi-implicitly at Δ (A = [[1, Δ], [0, 1]], B = [Δ²/m, Δ/m]) with stage cost
/// diag(qp, qv), r, by Riccati iteration to convergence.
pub fn double_integrator_riccati(m: f64, dt: f64, qp: f64, qv: f64, r: f64) -> [f64; 4] {
    let (b0, b1) = (dt * dt / m, dt / m);
    let mut p = [qp, 0.0, 0.0, qv];
    for _ in 0..1_000_000 {
        // AᵀPA, AᵀPB, BᵀPB with A = [[1, Δ], [0, 1]].
        let (p00, p01, p11) = (p[0], p[1], p[3]);
        let apa00 = p00;
        let apa01 = p00 * dt + p01;
        let apa11 = p00 * dt * dt + 2.0 * p01 * dt + p11;
        let pb0 = p00 * b0 + p01 * b1;
        let pb1 = p01 * b0 + p11 * b1;
        let apb0 = pb0;
        let apb1 = dt * pb0 + pb1;
        let bpb = b0 * pb0 + b1 * pb1;
        let s = r + bpb;
        let n00 = qp + apa00 - apb0 * apb0 / s;
        let n01 = apa01 - apb0 * apb1 / s;
        let n11 = qv + apa11 - apb1 * apb1 / s;
        let change = ((n00 - p00).abs() / n00.abs()).max((n11 - p11).abs() / n11.abs());
        p = [n00, n01, n01, n11];
        if change < 1e-13 {
            break;
        }
    }
    p
}

/// One stored plan: states x̄_0..x̄_N, controls ū_0..ū_{N−1}, feedback gains K_k (n × 2n).
#[derive(Debug, Clone)]
struct Plan {
    x: Vec<DVector<f64>>,
    u: Vec<DVector<f64>>,
    k: Vec<DMatrix<f64>>,
}

/// The receding-horizon iLQR controller (module docs). Uses the identified model only.
#[derive(Debug, Clone)]
pub struct Mpc {
    /// Gains.
    pub gains: MpcGains,
    model: DynamicsDerivatives,
    q_diag: DVector<f64>,
    terminal: DMatrix<f64>,
    plan: Option<Plan>,
    since_plan: usize,
    d_hat: DVector<f64>,
    prev: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    mass: Vec<f64>,
    bias: Vec<f64>,
    /// Time per `act` call, accumulated over episodes until [`Mpc::clear_solve_time`].
    pub solve_time: SolveTime,
    /// iLQR iterations whose line search found no decrease (the previous plan was kept).
    pub rejected_iterations: u64,
}

/// Linearisation of one planning step.
struct Step {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
}

impl Mpc {
    /// A controller with validated gains and an identified model of the same dof.
    pub fn new(gains: MpcGains, model: IdentifiedDynamics) -> Result<Self> {
        gains.validate()?;
        let n = gains.torque_limits.len();
        if model.dof() != n {
            return Err(Error::SizeMismatch { name: "identified model dof".into(), expected: n, got: model.dof() });
        }
        let mut q_diag = DVector::zeros(2 * n);
        let mut terminal = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            let (m, w) = (gains.nominal_inertia[i], gains.bandwidth[i]);
            let qp = (m * w * w).powi(2);
            let qv = gains.velocity_weight * (m * w).powi(2);
            q_diag[i] = qp;
            q_diag[n + i] = qv;
            let p = double_integrator_riccati(m, gains.dt, qp, qv, 1.0);
            terminal[(i, i)] = p[0];
            terminal[(i, n + i)] = p[1];
            terminal[(n + i, i)] = p[2];
            terminal[(n + i, n + i)] = p[3];
        }
        Ok(Mpc {
            model: DynamicsDerivatives::from_dynamics(&model)?,
            q_diag,
            terminal,
            plan: None,
            since_plan: 0,
            d_hat: DVector::zeros(n),
            prev: None,
            mass: vec![0.0; n * n],
            bias: vec![0.0; n],
            solve_time: SolveTime::default(),
            rejected_iterations: 0,
            gains,
        })
    }
    /// The identified model in use.
    pub fn identified(&self) -> &IdentifiedDynamics {
        &self.model.dynamics
    }
    /// Reset the solve-time record.
    pub fn clear_solve_time(&mut self) {
        self.solve_time = SolveTime::default();
    }
    /// The current model-error estimate d̂ (N·m).
    pub fn model_error_estimate(&self) -> &[f64] {
        self.d_hat.as_slice()
    }
    /// The current plan's controls ū_k (N·m), if any (for tests and plots).
    pub fn planned_torques(&self) -> Option<Vec<Vec<f64>>> {
        self.plan.as_ref().map(|p| p.u.iter().map(|u| u.as_slice().to_vec()).collect())
    }

    fn n(&self) -> usize {
        self.gains.torque_limits.len()
    }

    /// Model step x⁺ = f(x, u) (semi-implicit Euler of the identified dynamics with d̂), and
    /// its Jacobians when `lin` is set.
    fn step(&mut self, x: &DVector<f64>, u: &DVector<f64>, lin: bool) -> Result<(DVector<f64>, Option<Step>)> {
        let n = self.n();
        let dt = self.gains.dt;
        let (q, v) = (x.rows(0, n).clone_owned(), x.rows(n, n).clone_owned());
        let tau: Vec<f64> = (0..n).map(|i| u[i] + self.d_hat[i]).collect();
        let mut out = DVector::zeros(2 * n);
        if lin {
            let fd = self.model.forward_dynamics_derivatives(q.as_slice(), v.as_slice(), &tau)?;
            for i in 0..n {
                let vn = v[i] + dt * fd.acceleration[i];
                out[n + i] = vn;
                out[i] = q[i] + dt * vn;
            }
            // v⁺ = v + Δa: ∂v⁺/∂q = Δ a_q, ∂v⁺/∂v = I + Δ a_v, ∂v⁺/∂u = Δ a_τ; q⁺ = q + Δ v⁺.
            let mut a = DMatrix::zeros(2 * n, 2 * n);
            let mut b = DMatrix::zeros(2 * n, n);
            for r in 0..n {
                for c in 0..n {
                    let dvq = dt * fd.d_q[(r, c)];
                    let dvv = dt * fd.d_qd[(r, c)] + if r == c { 1.0 } else { 0.0 };
                    let dvu = dt * fd.d_tau[(r, c)];
                    a[(n + r, c)] = dvq;
                    a[(n + r, n + c)] = dvv;
                    b[(n + r, c)] = dvu;
                    a[(r, c)] = dt * dvq + if r == c { 1.0 } else { 0.0 };
                    a[(r, n + c)] = dt * dvv;
                    b[(r, c)] = dt * dvu;
                }
            }
            Ok((out, Some(Step { a, b })))
        } else {
            let mut acc = vec![0.0; n];
            self.model.forward_dynamics(q.as_slice(), v.as_slice(), &tau, &mut acc)?;
            for i in 0..n {
                let vn = v[i] + dt * acc[i];
                out[n + i] = vn;
                out[i] = q[i] + dt * vn;
            }
            Ok((out, None))
        }
    }

    fn clamp_u(&self, u: &mut DVector<f64>) {
        for (i, x) in u.iter_mut().enumerate() {
            let l = self.gains.torque_limits[i];
            *x = x.clamp(-l, l);
        }
    }

    fn stage_cost(&self, x: &DVector<f64>, r: &DVector<f64>, u: &DVector<f64>, ur: &DVector<f64>) -> f64 {
        let ex = x - r;
        let eu = u - ur;
        0.5 * ex.iter().zip(self.q_diag.iter()).map(|(e, w)| w * e * e).sum::<f64>() + 0.5 * eu.norm_squared()
    }

    fn terminal_cost(&self, x: &DVector<f64>, r: &DVector<f64>) -> f64 {
        let ex = x - r;
        0.5 * ex.dot(&(&self.terminal * &ex))
    }

    /// Closed-loop rollout from x0 of the policy u_k = clamp(ū_k + α k_k + K_k (x_k − x̄_k)).
    /// Returns (states, controls, cost, linearisations if `lin`).
    #[allow(clippy::type_complexity)]
    fn rollout(
        &mut self,
        x0: &DVector<f64>,
        nominal: &Plan,
        ff: Option<(&[DVector<f64>], f64)>,
        refs: &[DVector<f64>],
        uref: &[DVector<f64>],
        lin: bool,
    ) -> Result<(Vec<DVector<f64>>, Vec<DVector<f64>>, f64, Vec<Step>)> {
        let big_n = self.gains.horizon;
        let mut xs = Vec::with_capacity(big_n + 1);
        let mut us = Vec::with_capacity(big_n);
        let mut steps = Vec::with_capacity(if lin { big_n } else { 0 });
        let mut x = x0.clone();
        let mut cost = 0.0;
        let points = self.gains.linearisations;
        for k in 0..big_n {
            let mut u = &nominal.u[k] + &nominal.k[k] * (&x - &nominal.x[k]);
            if let Some((kff, alpha)) = ff {
                u += alpha * &kff[k];
            }
            self.clamp_u(&mut u);
            cost += self.stage_cost(&x, &refs[k], &u, &uref[k]);
            // Step k linearises at point ⌊kL/N⌋: a new point where ⌊kL/N⌋ changes.
            let new_point = lin && (k == 0 || (k * points) / big_n != ((k - 1) * points) / big_n);
            let (xn, st) = self.step(&x, &u, new_point)?;
            if let Some(s) = st {
                steps.push(s);
            } else if lin {
                let last = steps.last().expect("step 0 is linearised");
                steps.push(Step { a: last.a.clone(), b: last.b.clone() });
            }
            xs.push(x);
            us.push(u);
            x = xn;
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { name: "MPC rollout state".into(), index: 0, value: f64::NAN });
        }
        cost += self.terminal_cost(&x, &refs[big_n]);
        xs.push(x);
        Ok((xs, us, cost, steps))
    }

    /// Box-DDP backward pass along `steps`; returns (feedforward k_k, gains K_k, expected
    /// decrease) or None if a Q_uu block cannot be factored.
    #[allow(clippy::type_complexity)]
    fn backward(&self, xs: &[DVector<f64>], us: &[DVector<f64>], steps: &[Step], refs: &[DVector<f64>], uref: &[DVector<f64>]) -> Option<(Vec<DVector<f64>>, Vec<DMatrix<f64>>, f64)> {
        let n = self.n();
        let big_n = self.gains.horizon;
        let mut vx = &self.terminal * (&xs[big_n] - &refs[big_n]);
        let mut vxx = self.terminal.clone();
        let mut kff = vec![DVector::zeros(n); big_n];
        let mut kfb = vec![DMatrix::zeros(n, 2 * n); big_n];
        let mut decrease = 0.0;
        let mu = self.gains.regularisation;
        for k in (0..big_n).rev() {
            let (a, b) = (&steps[k].a, &steps[k].b);
            let lx = (&xs[k] - &refs[k]).component_mul(&self.q_diag);
            let lu = &us[k] - &uref[k];
            let qx = lx + a.transpose() * &vx;
            let qu = lu + b.transpose() * &vx;
            let vxx_a = &vxx * a;
            let vxx_b = &vxx * b;
            let mut qxx = a.transpose() * &vxx_a;
            for i in 0..2 * n {
                qxx[(i, i)] += self.q_diag[i];
            }
            let mut quu = b.transpose() * &vxx_b;
            for i in 0..n {
                quu[(i, i)] += 1.0 + mu;
            }
            let quu = 0.5 * (&quu + quu.transpose());
            let qux = b.transpose() * &vxx_a;
            let lo = DVector::from_fn(n, |i, _| -self.gains.torque_limits[i] - us[k][i]);
            let hi = DVector::from_fn(n, |i, _| self.gains.torque_limits[i] - us[k][i]);
            let warm = if k + 1 < big_n { kff[k + 1].clone() } else { DVector::zeros(n) };
            let sol = box_qp(&quu, &qu, &lo, &hi, &warm)?;
            let mut gain = DMatrix::zeros(n, 2 * n);
            if let Some(ch) = &sol.free_factor {
                let fi: Vec<usize> = (0..n).filter(|&i| sol.free[i]).collect();
                let qux_f = DMatrix::from_fn(fi.len(), 2 * n, |r, c| qux[(fi[r], c)]);
                let kf = -ch.solve(&qux_f);
                for (r, &i) in fi.iter().enumerate() {
                    gain.row_mut(i).copy_from(&kf.row(r));
                }
            }
            let kv = sol.x;
            decrease += kv.dot(&qu) + 0.5 * kv.dot(&(&quu * &kv));
            let kt = gain.transpose();
            vx = &qx + &kt * (&quu * &kv) + &kt * &qu + qux.transpose() * &kv;
            let nv = &qxx + &kt * &quu * &gain + &kt * &qux + qux.transpose() * &gain;
            vxx = 0.5 * (&nv + nv.transpose());
            kff[k] = kv;
            kfb[k] = gain;
        }
        Some((kff, kfb, decrease))
    }

    /// References r_0..r_N (constant-acceleration extrapolation) and u_ref,0..u_ref,N−1.
    #[allow(clippy::type_complexity)]
    fn references(&mut self, obs: &[f64]) -> Result<(Vec<DVector<f64>>, Vec<DVector<f64>>)> {
        let n = self.n();
        let dt = self.gains.dt;
        let big_n = self.gains.horizon;
        let (qd, vd, ad) = (&obs[4 * n..5 * n], &obs[5 * n..6 * n], &obs[6 * n..7 * n]);
        let mut refs = Vec::with_capacity(big_n + 1);
        let mut urefs = Vec::with_capacity(big_n);
        let mut tau = vec![0.0; n];
        for k in 0..=big_n {
            let t = k as f64 * dt;
            let mut r = DVector::zeros(2 * n);
            for i in 0..n {
                r[i] = qd[i] + vd[i] * t + 0.5 * ad[i] * t * t;
                r[n + i] = vd[i] + ad[i] * t;
            }
            if k < big_n {
                let (q, v) = (r.rows(0, n).clone_owned(), r.rows(n, n).clone_owned());
                self.model.dynamics.inverse_dynamics(q.as_slice(), v.as_slice(), ad, &mut tau)?;
                urefs.push(DVector::from_fn(n, |i, _| tau[i] - self.d_hat[i]));
            }
            refs.push(r);
        }
        Ok((refs, urefs))
    }

    /// Update d̂ from the last step's residual (module docs).
    fn observe(&mut self, v: &[f64]) -> Result<()> {
        let n = self.n();
        let tc = self.gains.observer_time_constant;
        if let Some((pq, pv, pu)) = self.prev.take() {
            if tc > 0.0 {
                self.model.dynamics.mass_matrix(&pq, &mut self.mass)?;
                self.model.dynamics.nonlinear_effects(&pq, &pv, &mut self.bias)?;
                let beta = self.gains.dt / tc;
                for i in 0..n {
                    let mut r = self.bias[i] - pu[i];
                    for c in 0..n {
                        r += self.mass[i * n + c] * (v[c] - pv[c]) / self.gains.dt;
                    }
                    self.d_hat[i] += beta * (r - self.d_hat[i]);
                }
            }
        }
        Ok(())
    }

    /// Solve from the measured state; returns the new plan.
    fn solve(&mut self, x0: &DVector<f64>, obs: &[f64]) -> Result<Plan> {
        let n = self.n();
        let big_n = self.gains.horizon;
        let (refs, urefs) = self.references(obs)?;
        // Warm start: the previous plan shifted by the steps since it was made (its feedback
        // gains kept), padded with the feedforward; cold start: the feedforward, no feedback.
        let shift = self.since_plan;
        let nominal = match &self.plan {
            Some(p) => Plan {
                x: (0..big_n).map(|k| p.x.get(k + shift).cloned().unwrap_or_else(|| refs[k].clone())).collect(),
                u: (0..big_n).map(|k| p.u.get(k + shift).cloned().unwrap_or_else(|| urefs[k].clone())).collect(),
                k: (0..big_n).map(|k| p.k.get(k + shift).cloned().unwrap_or_else(|| DMatrix::zeros(n, 2 * n))).collect(),
            },
            None => Plan { x: refs[..big_n].to_vec(), u: urefs.clone(), k: vec![DMatrix::zeros(n, 2 * n); big_n] },
        };
        let (mut xs, mut us, mut cost, mut steps) = self.rollout(x0, &nominal, None, &refs, &urefs, true)?;
        let mut gains = nominal.k.clone();
        for it in 0..self.gains.iterations {
            let Some((kff, kfb, decrease)) = self.backward(&xs, &us, &steps, &refs, &urefs) else {
                self.rejected_iterations += 1;
                break;
            };
            let base = Plan { x: xs.clone(), u: us.clone(), k: kfb.clone() };
            let mut accepted = false;
            for alpha in [1.0, 0.5, 0.25, 0.125] {
                let lin = it + 1 < self.gains.iterations;
                let (nx, nu, nc, ns) = self.rollout(x0, &base, Some((&kff, alpha)), &refs, &urefs, lin)?;
                if nc < cost || decrease.abs() <= 1e-12 * cost.abs() {
                    (xs, us, cost, steps) = (nx, nu, nc, ns);
                    gains = kfb.clone();
                    accepted = true;
                    break;
                }
            }
            if !accepted {
                // Keep the warm-start trajectory with the new feedback gains' policy unchanged.
                self.rejected_iterations += 1;
                break;
            }
        }
        Ok(Plan { x: xs, u: us, k: gains })
    }

    fn control(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        let n = self.n();
        let (q, v) = (&obs[..n], &obs[n..2 * n]);
        let saved = (self.d_hat.clone(), self.prev.clone());
        let x0 = DVector::from_iterator(2 * n, q.iter().chain(v).copied());
        let result = (|| -> Result<DVector<f64>> {
            self.observe(v)?;
            let replan = self.plan.is_none() || self.since_plan >= self.gains.replan_every;
            if replan {
                let plan = self.solve(&x0, obs)?;
                let u = plan.u[0].clone();
                self.plan = Some(plan);
                self.since_plan = 1;
                Ok(u)
            } else {
                let p = self.plan.as_ref().expect("a plan");
                let j = self.since_plan;
                let mut u = &p.u[j] + &p.k[j] * (&x0 - &p.x[j]);
                self.clamp_u(&mut u);
                self.since_plan += 1;
                Ok(u)
            }
        })();
        match result {
            Ok(u) if u.iter().all(|x| x.is_finite()) => {
                for i in 0..n {
                    action[i] = normalise(u[i], self.gains.torque_limits[i]);
                }
                let applied: Vec<f64> = (0..n).map(|i| action[i] * self.gains.torque_limits[i]).collect();
                self.prev = Some((q.to_vec(), v.to_vec(), applied));
                Ok(())
            }
            other => {
                // Restore the state; a failed solve leaves no trace but the error.
                (self.d_hat, self.prev) = saved;
                action.fill(0.0);
                match other {
                    Err(e) => Err(e),
                    Ok(_) => Err(Error::NonFinite { name: "MPC torque (identified model)".into(), index: 0, value: f64::NAN }),
                }
            }
        }
    }
}

impl Controller for Mpc {
    fn dof(&self) -> usize {
        self.n()
    }
    fn reset(&mut self) {
        self.plan = None;
        self.since_plan = 0;
        self.d_hat.fill(0.0);
        self.prev = None;
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        let n = self.dof();
        check_io(n, obs, action)?;
        let t0 = super::computed_torque::thread_time();
        let r = self.control(obs, action);
        self.solve_time.record(super::computed_torque::thread_time() - t0);
        r
    }
    fn dt(&self) -> f64 {
        self.gains.dt
    }
    fn name(&self) -> &'static str {
        "mpc"
    }
    fn clone_box(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ident::paper_identification;

    fn ident() -> IdentifiedDynamics {
        IdentifiedDynamics::new(paper_identification(&crate::config::paper_model(), None, 0).unwrap()).unwrap()
    }

    /// A deterministic symmetric positive definite matrix and vectors.
    fn qp_case(k: usize, n: usize) -> (DMatrix<f64>, DVector<f64>, DVector<f64>, DVector<f64>) {
        let f = |i: usize, s: f64| ((k * 17 + i * 7) as f64 * s).sin();
        let a = DMatrix::from_fn(n, n, |r, c| f(r * n + c, 0.37));
        let h = &a * a.transpose() + DMatrix::identity(n, n) * 0.1;
        let g = DVector::from_fn(n, |i, _| 5.0 * f(i, 1.1));
        let lo = DVector::from_fn(n, |i, _| -0.5 - f(i, 0.5).abs());
        let hi = DVector::from_fn(n, |i, _| 0.3 + f(i, 0.9).abs());
        (h, g, lo, hi)
    }

    #[test]
    fn box_qp_satisfies_the_kkt_conditions() {
        // Optimality of a box QP (independent of the algorithm): x in the box, the gradient
        // is 0 on free coordinates, ≥ 0 at the lower and ≤ 0 at the upper bound.
        let mut active = 0;
        for k in 0..200 {
            let n = 1 + k % 6;
            let (h, g, lo, hi) = qp_case(k, n);
            let s = box_qp(&h, &g, &lo, &hi, &DVector::zeros(n)).unwrap();
            let grad = &g + &h * &s.x;
            for i in 0..n {
                assert!(s.x[i] >= lo[i] && s.x[i] <= hi[i]);
                if s.x[i] <= lo[i] {
                    assert!(grad[i] >= -1e-9, "case {k} coord {i}: at lower bound with gradient {}", grad[i]);
                    active += 1;
                } else if s.x[i] >= hi[i] {
                    assert!(grad[i] <= 1e-9, "case {k} coord {i}: at upper bound with gradient {}", grad[i]);
                    active += 1;
                } else {
                    assert!(grad[i].abs() < 1e-8 * (1.0 + g.amax()), "case {k} coord {i}: free with gradient {}", grad[i]);
                }
            }
        }
        assert!(active > 50, "the cases exercise the bounds ({active} active)");
    }

    #[test]
    fn terminal_cost_solves_the_riccati_equation() {
        let (m, dt, w): (f64, f64, f64) = (3.0, 1e-3, 150.0);
        let (qp, qv) = ((m * w * w).powi(2), 2.0 * (m * w).powi(2));
        let p = double_integrator_riccati(m, dt, qp, qv, 1.0);
        let p = nalgebra::Matrix2::new(p[0], p[1], p[2], p[3]);
        let a = nalgebra::Matrix2::new(1.0, dt, 0.0, 1.0);
        let b = nalgebra::Vector2::new(dt * dt / m, dt / m);
        let s = 1.0 + (b.transpose() * p * b)[0];
        let pb = a.transpose() * p * b;
        let rhs = nalgebra::Matrix2::new(qp, 0.0, 0.0, qv) + a.transpose() * p * a - pb * pb.transpose() / s;
        assert!((rhs - p).amax() < 1e-9 * p.amax());
        // The gain approaches the continuous LQR's K = [mω², mω√(c+2)] for ωΔ ≪ 1.
        let k = pb.transpose() / s;
        assert!((k[0] / (m * w * w) - 1.0).abs() < 0.15, "K_p {} vs {}", k[0], m * w * w);
        assert!((k[1] / (m * w * 2.0) - 1.0).abs() < 0.15, "K_d {} vs {}", k[1], 2.0 * m * w);
    }

    #[test]
    fn mpc_respects_the_torque_box() {
        // A far reference (0.5 rad error on every joint) asks for far more than τ_max: the
        // planned torques stay inside the box and the action saturates at ±1.
        let mut c = Mpc::new(MpcGains::paper(), ident()).unwrap();
        let q: Vec<f64> = crate::trajectory::PAPER_CENTRE_DEG.iter().map(|d| d.to_radians()).collect();
        let mut obs = vec![0.0; 42];
        for i in 0..6 {
            obs[i] = q[i];
            obs[4 * 6 + i] = q[i] + 0.5;
            obs[2 * 6 + i] = 0.5;
        }
        let mut a = vec![0.0; 6];
        for _ in 0..3 {
            c.act(&obs, &mut a).unwrap();
            let lim = &c.gains.torque_limits;
            for u in c.planned_torques().unwrap() {
                for i in 0..6 {
                    assert!(u[i].abs() <= lim[i] * (1.0 + 1e-12), "planned torque {} beyond ±{}", u[i], lim[i]);
                }
            }
            assert!(a.iter().all(|x| x.abs() <= 1.0));
            assert!(a.iter().filter(|x| x.abs() == 1.0).count() >= 3, "the box is active: {a:?}");
        }
    }

}
