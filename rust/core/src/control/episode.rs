//! The fast path: whole episodes of a [`Controller`] on a scenario, inside Rust, with the
//! COMMON episode timing (so a Gymnasium `predict` loop reproduces it bit for bit):
//!
//! - reset(seed): `Simulator::reset(seed, q_d(0), q̇_d(0))`, obs₀ from the state and the
//!   reference at t = 0;
//! - step(a): τ = a ⊙ τ_max held for `frame_skip` simulator steps, then obs from the new state
//!   and the reference at the simulator's new time `state.time`.
//!
//! The recorded error of step k is the e of the observation after step k (rad); the recorded
//! torque is the applied (clipped) torque of the step's last simulator step (N·m).

use super::Controller;
use crate::disturbance::{Disturbance, TemperatureSchedule};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::observation::write_observation;
use crate::sim::Simulator;
use crate::trajectory::{FourierTrajectory, PAPER_BASE_FREQUENCY, PAPER_CENTRE_DEG};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// XOR applied to the seed of the scenario stream (random trajectories, domain
/// randomisation), COMMON contract: never the physics stream.
pub const SCENARIO_STREAM_XOR: u64 = 0x9E37_79B9_7F4A_7C15;

/// What an episode runs on.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The true arm (the simulator's; controllers never see it).
    pub model: Arc<Model>,
    /// Reference trajectory.
    pub trajectory: FourierTrajectory,
    /// Torque disturbance.
    pub disturbance: Disturbance,
    /// Joint temperature schedule.
    pub temperature: TemperatureSchedule,
    /// Env steps per episode.
    pub steps: usize,
    /// Simulator steps per env step.
    pub frame_skip: usize,
}

impl Scenario {
    /// The paper scenario ("UnderwaterArm-v0"): paper arm in water, the tracking trajectory,
    /// σ = [5, 20, 15, 10, 8, 5] N·m white noise, 15 → 35 °C over 10 s, 10 000 steps of 1 ms.
    pub fn paper() -> Self {
        Scenario {
            model: Arc::new(crate::config::paper_model()),
            trajectory: FourierTrajectory::paper_tracking(),
            disturbance: Disturbance::paper(),
            temperature: TemperatureSchedule::paper(10.0),
            steps: 10_000,
            frame_skip: 1,
        }
    }
    /// The paper scenario on another trajectory.
    pub fn with_trajectory(&self, trajectory: FourierTrajectory) -> Self {
        Scenario { trajectory, ..self.clone() }
    }
}

/// A random tracking trajectory (29) for training and robustness: 5 harmonics, coefficients
/// uniform in ±2.5·8 deg/s, ω_f = 2π·0.1 rad/s, q_init = q_c; each joint's coefficients are
/// scaled down so that its peak speed is at most `max_speed` rad/s (default use: 1.4, the
/// paper trajectory's range) and its excursion from q_c at most 1.2 rad. Drawn from the
/// scenario stream ChaCha8(seed ^ [`SCENARIO_STREAM_XOR`]).
pub fn random_tracking_trajectory(seed: u64, max_speed: f64) -> FourierTrajectory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ SCENARIO_STREAM_XOR);
    let (h, n) = (5usize, 6usize);
    let bound = 2.5 * 8f64.to_radians();
    let mut a: Vec<f64> = (0..h * n).map(|_| rng.random_range(-bound..bound)).collect();
    let mut b: Vec<f64> = (0..h * n).map(|_| rng.random_range(-bound..bound)).collect();
    let q_init: Vec<f64> = PAPER_CENTRE_DEG.iter().map(|d| d.to_radians()).collect();
    let t0 = FourierTrajectory::new(a.clone(), b.clone(), q_init.clone(), PAPER_BASE_FREQUENCY).expect("finite");
    let (mut peak_v, mut peak_q) = (vec![0.0f64; n], vec![0.0f64; n]);
    for k in 0..1000 {
        let (q, v, _) = t0.eval(k as f64 * 0.01);
        for i in 0..n {
            peak_v[i] = peak_v[i].max(v[i].abs());
            peak_q[i] = peak_q[i].max((q[i] - q_init[i]).abs());
        }
    }
    for i in 0..n {
        let k = (max_speed / peak_v[i]).min(1.2 / peak_q[i]).min(1.0);
        for j in 0..h {
            a[j * n + i] *= k;
            b[j * n + i] *= k;
        }
    }
    FourierTrajectory::new(a, b, q_init, PAPER_BASE_FREQUENCY).expect("finite")
}

/// Tracking metrics of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// RMS of e over all steps and joints (rad).
    pub rms_error: f64,
    /// max |e| over all steps and joints (rad).
    pub max_error: f64,
    /// RMS of e per joint (rad).
    pub rms_error_joint: Vec<f64>,
    /// max |e| per joint (rad).
    pub max_error_joint: Vec<f64>,
    /// Chattering index per joint: standard deviation of the per-step torque change (N·m).
    pub chattering: Vec<f64>,
    /// RMS torque per joint (N·m).
    pub rms_torque: Vec<f64>,
    /// Fraction of steps where some joint's command reached ±τ_max (|a_i| ≥ 1).
    pub saturation_fraction: f64,
}

/// One episode's record.
#[derive(Debug, Clone)]
pub struct Episode {
    /// Number of joints.
    pub dof: usize,
    /// Steps completed.
    pub steps: usize,
    /// e after each step (steps × dof, rad).
    pub errors: Vec<f64>,
    /// Applied torque of each step (steps × dof, N·m).
    pub torques: Vec<f64>,
    /// Normalised actions (steps × dof).
    pub actions: Vec<f64>,
    /// Steps with a clipped command.
    pub saturated_steps: usize,
    /// Some(message) if the simulation diverged (the episode then ends early).
    pub diverged: Option<String>,
    /// Largest adaptive-weight magnitude seen.
    pub max_weight: f64,
    /// Metrics over the completed steps.
    pub metrics: Metrics,
}

/// Metrics of `errors`/`torques` (steps × dof) with `saturated_steps` clipped steps.
pub fn metrics(errors: &[f64], torques: &[f64], dof: usize, saturated_steps: usize) -> Metrics {
    let steps = errors.len() / dof.max(1);
    let mut m = Metrics {
        rms_error: 0.0,
        max_error: 0.0,
        rms_error_joint: vec![0.0; dof],
        max_error_joint: vec![0.0; dof],
        chattering: vec![0.0; dof],
        rms_torque: vec![0.0; dof],
        saturation_fraction: if steps > 0 { saturated_steps as f64 / steps as f64 } else { 0.0 },
    };
    if steps == 0 {
        return m;
    }
    let mut total = 0.0;
    for i in 0..dof {
        let (mut s2, mut mx, mut t2) = (0.0, 0.0f64, 0.0);
        let (mut d1, mut d2) = (0.0, 0.0);
        for k in 0..steps {
            let e = errors[k * dof + i];
            s2 += e * e;
            mx = mx.max(e.abs());
            let t = torques[k * dof + i];
            t2 += t * t;
            if k > 0 {
                let d = t - torques[(k - 1) * dof + i];
                d1 += d;
                d2 += d * d;
            }
        }
        total += s2;
        m.rms_error_joint[i] = (s2 / steps as f64).sqrt();
        m.max_error_joint[i] = mx;
        m.rms_torque[i] = (t2 / steps as f64).sqrt();
        if steps > 1 {
            let c = (steps - 1) as f64;
            let mean = d1 / c;
            m.chattering[i] = (d2 / c - mean * mean).max(0.0).sqrt();
        }
    }
    m.rms_error = (total / (steps * dof) as f64).sqrt();
    m.max_error = m.max_error_joint.iter().fold(0.0, |a, b| a.max(*b));
    m
}

/// Run one episode of `ctrl` (reset first) on `sc` with physics seed `seed`.
/// Divergence ends the episode early with `diverged` set (not an error); a controller error
/// (it cannot happen on simulator observations, which are finite) is returned as an error.
///
/// # Examples
/// ```
/// use uwarm_core::control::{run_episode, Pid, Scenario};
/// let sc = Scenario { steps: 200, ..Scenario::paper() };
/// let ep = run_episode(&mut Pid::paper(), &sc, 0).unwrap();
/// assert_eq!(ep.steps, 200);
/// assert!(ep.metrics.max_error < 0.05);
/// ```
pub fn run_episode(ctrl: &mut dyn Controller, sc: &Scenario, seed: u64) -> Result<Episode> {
    let n = sc.model.dof();
    if ctrl.dof() != n || sc.trajectory.dof != n {
        return Err(Error::SizeMismatch { name: "controller/trajectory dof".into(), expected: n, got: ctrl.dof() });
    }
    if sc.frame_skip == 0 {
        return Err(Error::InvalidParameter { name: "frame_skip".into(), value: "0".into(), expected: "≥ 1".into() });
    }
    let period = sc.model.dt * sc.frame_skip as f64;
    if (ctrl.dt() - period).abs() > 1e-12 * period {
        return Err(Error::InvalidParameter {
            name: "controller dt".into(),
            value: format!("{} s", ctrl.dt()),
            expected: format!("the control period dt × frame_skip = {period} s (set the gains' dt)"),
        });
    }
    let mut sim = Simulator::new(sc.model.clone());
    sim.set_disturbance(sc.disturbance.clone())?;
    sim.set_temperature(sc.temperature)?;
    let lim = sc.model.torque_limits();
    let (mut qr, mut vr, mut ar) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    sc.trajectory.eval_into(0.0, &mut qr, &mut vr, &mut ar);
    sim.reset(seed, &qr, &vr)?;
    ctrl.reset();
    let mut obs = vec![0.0; 7 * n];
    write_observation(sim.state.q.as_slice(), sim.state.qd.as_slice(), &qr, &vr, &ar, &mut obs);
    let mut ep = Episode {
        dof: n,
        steps: 0,
        errors: Vec::with_capacity(sc.steps * n),
        torques: Vec::with_capacity(sc.steps * n),
        actions: Vec::with_capacity(sc.steps * n),
        saturated_steps: 0,
        diverged: None,
        max_weight: 0.0,
        metrics: metrics(&[], &[], n, 0),
    };
    let (mut action, mut tau) = (vec![0.0; n], vec![0.0; n]);
    'episode: for _ in 0..sc.steps {
        ctrl.act(&obs, &mut action)?;
        ep.max_weight = ep.max_weight.max(ctrl.weight_norm());
        for i in 0..n {
            tau[i] = action[i] * lim[i];
        }
        // Saturated: the policy asked for the torque limit (|a_i| = 1) or more.
        let mut saturated = action.iter().any(|a| a.abs() >= 1.0);
        for _ in 0..sc.frame_skip {
            match sim.step(&tau) {
                Ok(r) => saturated |= r.saturated,
                Err(Error::Divergence { time, detail }) => {
                    ep.diverged = Some(format!("t = {time} s: {detail}"));
                    break 'episode;
                }
                Err(e) => return Err(e),
            }
        }
        sc.trajectory.eval_into(sim.state.time, &mut qr, &mut vr, &mut ar);
        write_observation(sim.state.q.as_slice(), sim.state.qd.as_slice(), &qr, &vr, &ar, &mut obs);
        ep.errors.extend_from_slice(&obs[2 * n..3 * n]);
        ep.torques.extend_from_slice(&sim.last.tau_applied);
        ep.actions.extend_from_slice(&action);
        ep.saturated_steps += saturated as usize;
        ep.steps += 1;
    }
    ep.metrics = metrics(&ep.errors, &ep.torques, n, ep.saturated_steps);
    Ok(ep)
}

/// Run one episode per seed, each on a fresh copy of `ctrl` (sequential; the bindings
/// parallelise over seeds). Results in seed order, identical to single runs.
pub fn run_batch(ctrl: &dyn Controller, sc: &Scenario, seeds: &[u64]) -> Result<Vec<Episode>> {
    seeds.iter().map(|&s| run_episode(&mut *ctrl.clone_box(), sc, s)).collect()
}
