//! The episode [`State`] and the [`Simulator`]: the semi-implicit integrator of docs/model.md §7
//! with torque clipping, disturbance (§8), temperature schedule (§4) and divergence detection.
//!
//! One step at h = model.dt, zero-order hold on the torque:
//! (M + h·diag(∂τ_f/∂q̇)) Δq̇ = h(clip(τ, ±τ_max) + d − n(q, q̇) − τ_f(q̇_k, K));
//! q̇_{k+1} = q̇_k + Δq̇; q_{k+1} = q_k + h q̇_{k+1}.

use crate::disturbance::{Disturbance, DisturbanceState, TemperatureSchedule};
use crate::dynamics::{rnea_pass, Breakdown, Data};
use crate::error::{check_vec, Error, Result};
use crate::kernel::{self, Pass, StepOut};
use crate::model::{Effects, Model};
use nalgebra::{DVector, SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Semi-implicit in friction, symplectic Euler otherwise (docs/model.md §7, default).
    SemiImplicitEuler,
    /// Classical Runge–Kutta 4 on the full dynamics (explicit: use with small steps or with
    /// friction off; the friction slope reaches 10⁴ N·m·s/rad near 2 rad/s).
    Rk4,
}

/// The episode state: joint positions and velocities, time, temperature and the RNG stream.
#[derive(Debug, Clone)]
pub struct State {
    /// q (rad).
    pub q: DVector<f64>,
    /// q̇ (rad/s).
    pub qd: DVector<f64>,
    /// Time since reset (s).
    pub time: f64,
    /// Joint temperature K (°C) now.
    pub temperature: f64,
    /// The episode's own RNG stream (ChaCha8, seeded at reset).
    pub rng: ChaCha8Rng,
    /// Disturbance component states.
    pub disturbance_state: DisturbanceState,
    /// Steps since reset.
    pub steps: u64,
    /// Set when a step diverged; cleared by reset.
    pub diverged: bool,
}

/// What one step produced, besides the new state.
#[derive(Debug, Clone, Default)]
pub struct StepRecord {
    /// Torque applied after clipping (N·m).
    pub tau_applied: Vec<f64>,
    /// Disturbance torque d (N·m).
    pub disturbance: Vec<f64>,
    /// Friction torque actually applied, τ_f(q̇_k) + ∂τ_f/∂q̇ · Δq̇ (N·m).
    pub friction: Vec<f64>,
    /// q̈ of the step, Δq̇/h (rad/s²).
    pub qdd: Vec<f64>,
    /// State before the step (for the lazy breakdown).
    pub q_prev: Vec<f64>,
    /// q̇ before the step.
    pub qd_prev: Vec<f64>,
    /// Temperature during the step (°C).
    pub temperature: f64,
    /// A joint is outside its position limits after the step.
    pub joint_limit_violated: bool,
    /// Some command was clipped to ±τ_max.
    pub saturated: bool,
}

/// A simulator over a shared model.
#[derive(Debug, Clone)]
pub struct Simulator {
    /// The model (shared, immutable).
    pub model: Arc<Model>,
    /// Workspace.
    pub data: Data,
    /// Episode state.
    pub state: State,
    /// Disturbance.
    pub disturbance: Disturbance,
    /// Temperature schedule.
    pub temperature: TemperatureSchedule,
    /// Integrator.
    pub integrator: Integrator,
    /// The last step's record.
    pub last: StepRecord,
}

impl Simulator {
    /// A simulator at q = 0, no disturbance, constant 25 °C, seed 0.
    pub fn new(model: Arc<Model>) -> Self {
        let n = model.dof();
        let data = Data::new(&model);
        let disturbance = Disturbance::none();
        let state = State {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            time: 0.0,
            temperature: 25.0,
            rng: ChaCha8Rng::seed_from_u64(0),
            disturbance_state: DisturbanceState::new(&disturbance),
            steps: 0,
            diverged: false,
        };
        let z = || vec![0.0; n];
        Simulator {
            model,
            data,
            state,
            disturbance,
            temperature: TemperatureSchedule::Constant(25.0),
            integrator: Integrator::SemiImplicitEuler,
            last: StepRecord {
                tau_applied: z(),
                disturbance: z(),
                friction: z(),
                qdd: z(),
                q_prev: z(),
                qd_prev: z(),
                ..Default::default()
            },
        }
    }

    /// Set the disturbance (checked against the model's dof).
    pub fn set_disturbance(&mut self, d: Disturbance) -> Result<()> {
        d.check_dof(self.model.dof())?;
        self.state.disturbance_state = DisturbanceState::new(&d);
        self.disturbance = d;
        Ok(())
    }

    /// Set the temperature schedule.
    pub fn set_temperature(&mut self, t: TemperatureSchedule) -> Result<()> {
        self.model.check_temperature_schedule(&t)?;
        self.temperature = t;
        Ok(())
    }

    /// Start an episode: RNG seeded with `seed`, state (q, q̇), t = 0.
    pub fn reset(&mut self, seed: u64, q: &[f64], qd: &[f64]) -> Result<()> {
        let n = self.model.dof();
        check_vec("q", q, n)?;
        check_vec("qd", qd, n)?;
        self.state.q.copy_from_slice(q);
        self.state.qd.copy_from_slice(qd);
        self.state.time = 0.0;
        self.state.steps = 0;
        self.state.diverged = false;
        self.state.rng = ChaCha8Rng::seed_from_u64(seed);
        self.state.temperature = self.temperature.at(0.0);
        self.state.disturbance_state.reset(&self.disturbance, &mut self.state.rng);
        self.last.tau_applied.fill(0.0);
        self.last.disturbance.fill(0.0);
        self.last.friction.fill(0.0);
        self.last.qdd.fill(0.0);
        Ok(())
    }

    /// Advance one step of model.dt under the commanded torque `tau` (N·m). The state lands in
    /// `self.state`, the applied torque, disturbance and friction in `self.last`.
    /// Errors: bad input; divergence (NaN, inf, |q̇| above a joint's velocity limit), after
    /// which the simulator refuses to step until reset.
    pub fn step(&mut self, tau: &[f64]) -> Result<&StepRecord> {
        let n = self.model.dof();
        check_vec("tau", tau, n)?;
        if self.state.diverged {
            return Err(Error::State("the simulation diverged: call reset() before step()".into()));
        }
        let model = &*self.model;
        let h = model.dt;
        let t = self.state.time;
        let kelvin = self.temperature.at(t);
        self.last.temperature = kelvin;
        self.last.q_prev.copy_from_slice(self.state.q.as_slice());
        self.last.qd_prev.copy_from_slice(self.state.qd.as_slice());
        // Torque clipping, docs/model.md §7.
        self.last.saturated = false;
        for i in 0..n {
            let lim = model.joints[i].torque_limit;
            self.last.tau_applied[i] = tau[i].clamp(-lim, lim);
            self.last.saturated |= tau[i].abs() > lim;
        }
        // Disturbance d_k, docs/model.md §8.
        self.state.disturbance_state.sample(&self.disturbance, t, h, &mut self.state.rng, &mut self.last.disturbance);
        match self.integrator {
            Integrator::SemiImplicitEuler => self.semi_implicit(kelvin)?,
            Integrator::Rk4 => self.rk4(kelvin)?,
        }
        self.state.time = t + h;
        self.state.steps += 1;
        self.state.temperature = self.temperature.at(self.state.time);
        // Divergence detection: never propagate NaN silently.
        let model = &*self.model;
        for i in 0..n {
            let (q, v) = (self.state.q[i], self.state.qd[i]);
            if !q.is_finite() || !v.is_finite() || v.abs() > model.joints[i].velocity_limit {
                self.state.diverged = true;
                return Err(Error::Divergence {
                    time: self.state.time,
                    detail: format!(
                        "joint {i} ({}): q = {q}, qd = {v} rad/s (limit {} rad/s)",
                        model.joints[i].name, model.joints[i].velocity_limit
                    ),
                });
            }
        }
        self.last.joint_limit_violated = (0..n).any(|i| {
            let [lo, hi] = model.joints[i].position_limits;
            self.state.q[i] < lo || self.state.q[i] > hi
        });
        Ok(&self.last)
    }

    fn semi_implicit(&mut self, kelvin: f64) -> Result<()> {
        crate::with_dof!(self.model.dof(), N => self.semi_implicit_n::<N>(kelvin))
    }

    /// The semi-implicit step on fixed-size joint-space arrays ([`kernel::semi_implicit`]).
    /// Leaves n(q_k, q̇_k) (friction apart) in `data.tau` and M(q_k) in `data.mass_matrix`.
    fn semi_implicit_n<const N: usize>(&mut self, kelvin: f64) -> Result<()> {
        let q = SVector::<f64, N>::from_column_slice(self.state.q.as_slice());
        let qd = SVector::<f64, N>::from_column_slice(self.state.qd.as_slice());
        let u = SVector::<f64, N>::from_fn(|i, _| self.last.tau_applied[i] + self.last.disturbance[i]);
        let mut out = StepOut::<f64, N>::default();
        let r = kernel::semi_implicit(&self.model, &mut self.data.ws, &q, &qd, &u, kelvin, &mut out);
        self.state.q.copy_from_slice(out.q.as_slice());
        self.state.qd.copy_from_slice(out.qd.as_slice());
        self.last.friction.copy_from_slice(out.friction.as_slice());
        self.last.qdd.copy_from_slice(out.qdd.as_slice());
        self.data.tau.copy_from_slice(out.bias.as_slice());
        self.data.mass_matrix.copy_from_slice(out.mass.as_slice());
        r
    }

    fn rk4(&mut self, kelvin: f64) -> Result<()> {
        crate::with_dof!(self.model.dof(), N => self.rk4_n::<N>(kelvin))
    }

    /// Classical RK4 on q̈ = M⁻¹(u − n − τ_f) with every effect, fixed-size.
    fn rk4_n<const N: usize>(&mut self, kelvin: f64) -> Result<()> {
        let model = &*self.model;
        let h = model.dt;
        let u = SVector::<f64, N>::from_fn(|i, _| self.last.tau_applied[i] + self.last.disturbance[i]);
        let ws = &mut self.data.ws;
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut accel = |q: &SVector<f64, N>, v: &SVector<f64, N>| -> Result<SVector<f64, N>> {
            let mut ddq = SVector::zeros();
            kernel::forward_dynamics(model, ws, q, v, &u, kelvin, &mut mass, &mut ddq)?;
            Ok(ddq)
        };
        let q0 = SVector::<f64, N>::from_column_slice(self.state.q.as_slice());
        let v0 = SVector::<f64, N>::from_column_slice(self.state.qd.as_slice());
        let k0 = accel(&q0, &v0)?;
        let (q1, v1) = (q0 + v0 * (h / 2.0), v0 + k0 * (h / 2.0));
        let k1 = accel(&q1, &v1)?;
        let (q2, v2) = (q0 + v1 * (h / 2.0), v0 + k1 * (h / 2.0));
        let k2 = accel(&q2, &v2)?;
        let (q3, v3) = (q0 + v2 * h, v0 + k2 * h);
        let k3 = accel(&q3, &v3)?;
        let dq = (v0 + v1 * 2.0 + v2 * 2.0 + v3) * (h / 6.0);
        let acc = (k0 + k1 * 2.0 + k2 * 2.0 + k3) / 6.0;
        self.state.q.copy_from_slice((q0 + dq).as_slice());
        self.state.qd.copy_from_slice((v0 + acc * h).as_slice());
        for i in 0..N {
            self.last.qdd[i] = acc[i];
            self.last.friction[i] = if model.effects.friction {
                model.joints[i].friction.torque(self.last.qd_prev[i], kelvin)
            } else {
                0.0
            };
        }
        Ok(())
    }

    /// The last step's torques by effect, evaluated at the step's (q_k, q̇_k, q̈) with the
    /// friction actually applied: they sum to the applied torque plus the disturbance.
    pub fn last_breakdown(&mut self) -> &Breakdown {
        let model = &*self.model;
        let (q, v, a) = (&self.last.q_prev, &self.last.qd_prev, &self.last.qdd);
        let eff = Effects { friction: false, ..model.effects };
        rnea_pass(model, &mut self.data, q, v, a, self.last.temperature, Pass { effects: eff, gravity: true, separate: true });
        self.data.breakdown.friction.copy_from_slice(&self.last.friction);
        &self.data.breakdown
    }
}
