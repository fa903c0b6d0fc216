//! The episode [`State`] and the [`Simulator`]: the semi-implicit integrator of docs/model.md §7
//! with torque clipping, disturbance (§8), temperature schedule (§4) and divergence detection.
//!
//! One step at h = model.dt, zero-order hold on the torque:
//! (M + h·diag(∂τ_f/∂q̇)) Δq̇ = h(clip(τ, ±τ_max) + d − n(q, q̇) − τ_f(q̇_k, K));
//! q̇_{k+1} = q̇_k + Δq̇; q_{k+1} = q_k + h q̇_{k+1}.

use crate::disturbance::{Disturbance, DisturbanceState, TemperatureSchedule};
use crate::dynamics::{crba_after_kinematics, rnea_pass, spd_solve, Breakdown, Data, Pass};
use crate::error::{check_vec, Error, Result};
use crate::model::{Effects, Model};
use nalgebra::DVector;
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
    slope: Vec<f64>,
    rhs: DVector<f64>,
    k: [DVector<f64>; 4],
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
            slope: z(),
            rhs: DVector::zeros(n),
            k: [DVector::zeros(n), DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)],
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
        let model = &*self.model;
        let n = model.dof();
        let h = model.dt;
        let no_friction = Effects { friction: false, ..model.effects };
        let zeros = std::mem::take(&mut self.data.zeros);
        // n(q, q̇): Coriolis, net weight, drag, added-mass velocity terms (friction apart).
        rnea_pass(model, &mut self.data, self.state.q.as_slice(), self.state.qd.as_slice(), &zeros, kelvin, Pass {
            effects: no_friction,
            gravity: true,
            separate: false,
        });
        self.data.zeros = zeros;
        crba_after_kinematics(model, &mut self.data);
        for i in 0..n {
            let (tf, slope) = if model.effects.friction {
                model.joints[i].friction.torque_and_slope(self.state.qd[i], kelvin)
            } else {
                (0.0, 0.0)
            };
            self.last.friction[i] = tf;
            self.slope[i] = h * slope;
            self.rhs[i] = h * (self.last.tau_applied[i] + self.last.disturbance[i] - self.data.tau[i] - tf);
        }
        let mut rhs = std::mem::replace(&mut self.rhs, DVector::zeros(0));
        let r = spd_solve(&mut self.data, Some(&self.slope), &mut rhs);
        for i in 0..n {
            let dv = rhs[i];
            self.last.friction[i] += self.slope[i] / h * dv;
            self.last.qdd[i] = dv / h;
            self.state.qd[i] += dv;
            self.state.q[i] += h * self.state.qd[i];
        }
        self.rhs = rhs;
        r
    }

    fn accel(&mut self, q: &DVector<f64>, v: &DVector<f64>, kelvin: f64, out: usize) -> Result<()> {
        let model = &*self.model;
        let zeros = std::mem::take(&mut self.data.zeros);
        rnea_pass(model, &mut self.data, q.as_slice(), v.as_slice(), &zeros, kelvin, Pass {
            effects: model.effects,
            gravity: true,
            separate: false,
        });
        self.data.zeros = zeros;
        crba_after_kinematics(model, &mut self.data);
        let mut rhs = std::mem::replace(&mut self.k[out], DVector::zeros(0));
        for i in 0..model.dof() {
            rhs[i] = self.last.tau_applied[i] + self.last.disturbance[i] - self.data.tau[i];
        }
        let r = spd_solve(&mut self.data, None, &mut rhs);
        self.k[out] = rhs;
        r
    }

    fn rk4(&mut self, kelvin: f64) -> Result<()> {
        // Stage states reuse `rhs` and a copy of q; RK4 is an analysis option, not the hot path.
        let h = self.model.dt;
        let q0 = self.state.q.clone();
        let v0 = self.state.qd.clone();
        self.accel(&q0, &v0, kelvin, 0)?;
        let (q1, v1) = (&q0 + &v0 * (h / 2.0), &v0 + &self.k[0] * (h / 2.0));
        self.accel(&q1, &v1, kelvin, 1)?;
        let (q2, v2) = (&q0 + &v1 * (h / 2.0), &v0 + &self.k[1] * (h / 2.0));
        self.accel(&q2, &v2, kelvin, 2)?;
        let (q3, v3) = (&q0 + &v2 * h, &v0 + &self.k[2] * h);
        self.accel(&q3, &v3, kelvin, 3)?;
        let dq = (&v0 + &v1 * 2.0 + &v2 * 2.0 + &v3) * (h / 6.0);
        let acc = (&self.k[0] + &self.k[1] * 2.0 + &self.k[2] * 2.0 + &self.k[3]) / 6.0;
        self.state.q = q0 + dq;
        self.state.qd = v0 + &acc * h;
        for i in 0..self.model.dof() {
            self.last.qdd[i] = acc[i];
            self.last.friction[i] = if self.model.effects.friction {
                self.model.joints[i].friction.torque(self.last.qd_prev[i], kelvin)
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
