//! The controllers' fast path: whole episodes of a [`Controller`] on an [`Env`], inside Rust.
//!
//! There is one episode engine, [`Env`]: the fast path is exactly the Gymnasium loop
//! `obs = reset(seed); repeat { a = ctrl.act(obs); obs, …, info = step(a) }` until the episode
//! terminates or truncates, run without Python. So every scenario option of the env
//! (random trajectories, domain randomisation, every disturbance kind, observation noise,
//! preview, frame_skip, joint-limit termination) runs on the fast path too, and a Python
//! `predict` loop over `gymnasium.make("UnderwaterArm-v0", …)` reproduces it bit for bit.
//!
//! The record of step k is what the env's `info` reports after step k: the true (noise-free)
//! tracking error e (rad) and the applied torque τ (N·m; with frame_skip > 1 the mean over the
//! control period), plus the normalised action the controller wrote. The terminating step is
//! recorded too.

use crate::env::{Env, SCENARIO_STREAM_XOR};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use uwarm_core::control::Controller;
use uwarm_core::trajectory::{PAPER_BASE_FREQUENCY, PAPER_CENTRE_DEG};
use uwarm_core::{Error, FourierTrajectory, Result};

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
    /// Steps completed (the terminating step included).
    pub steps: usize,
    /// e after each step (steps × dof, rad), the env's `info["tracking_error"]`.
    pub errors: Vec<f64>,
    /// Applied torque of each step (steps × dof, N·m), the env's `info["tau"]`.
    pub torques: Vec<f64>,
    /// Normalised actions (steps × dof).
    pub actions: Vec<f64>,
    /// Steps with a command at or beyond the torque limit (some |a_i| ≥ 1).
    pub saturated_steps: usize,
    /// The episode terminated (divergence or joint-limit violation).
    pub terminated: bool,
    /// The episode was truncated (its step count reached).
    pub truncated: bool,
    /// Some(message) if the simulation diverged (the episode then ended early).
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

/// Check that `ctrl` fits `env`: same dof, gains' dt = the env's control period.
fn check_fit(ctrl: &dyn Controller, env: &Env) -> Result<()> {
    let n = env.dof();
    if ctrl.dof() != n {
        return Err(Error::SizeMismatch { name: "controller dof".into(), expected: n, got: ctrl.dof() });
    }
    let period = env.control_period();
    if (ctrl.dt() - period).abs() > 1e-12 * period {
        return Err(Error::InvalidParameter {
            name: "controller dt".into(),
            value: format!("{} s", ctrl.dt()),
            expected: format!("the env's control period dt × frame_skip = {period} s (set the gains' dt)"),
        });
    }
    Ok(())
}

/// Run one episode of `ctrl` (reset first) on `env`, reset with `seed`: the Gymnasium loop of
/// the module doc, until the env terminates or truncates. Divergence ends the episode with
/// `diverged` set (not an error); an env or controller error is returned as an error.
///
/// # Examples
/// ```
/// use std::sync::Arc;
/// use uwarm_envs::{run_episode, Env, ScenarioConfig};
/// use uwarm_core::control::Pid;
/// let cfg = ScenarioConfig { max_episode_steps: Some(200), ..ScenarioConfig::paper() };
/// let mut env = Env::new(Arc::new(uwarm_core::paper_model()), cfg).unwrap();
/// let ep = run_episode(&mut Pid::paper(), &mut env, 0).unwrap();
/// assert_eq!(ep.steps, 200);
/// assert!(ep.truncated && ep.metrics.max_error < 0.05);
/// ```
pub fn run_episode(ctrl: &mut dyn Controller, env: &mut Env, seed: u64) -> Result<Episode> {
    check_fit(ctrl, env)?;
    let n = env.dof();
    // Reserve at most 2²⁰ steps up front (the records grow beyond, for long episodes).
    let cap = env.episode_steps().min(1 << 20);
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(seed), None, &mut obs)?;
    ctrl.reset();
    let mut ep = Episode {
        dof: n,
        steps: 0,
        errors: Vec::with_capacity(cap * n),
        torques: Vec::with_capacity(cap * n),
        actions: Vec::with_capacity(cap * n),
        saturated_steps: 0,
        terminated: false,
        truncated: false,
        diverged: None,
        max_weight: 0.0,
        metrics: metrics(&[], &[], n, 0),
    };
    let mut action = vec![0.0; n];
    loop {
        ctrl.act(&obs, &mut action)?;
        ep.max_weight = ep.max_weight.max(ctrl.weight_norm());
        let r = env.step(&action, &mut obs)?;
        ep.errors.extend_from_slice(&env.info.tracking_error);
        ep.torques.extend_from_slice(&env.info.tau);
        ep.actions.extend_from_slice(&action);
        // Saturated: the policy asked for the torque limit (|a_i| = 1) or more.
        ep.saturated_steps += action.iter().any(|a| a.abs() >= 1.0) as usize;
        ep.steps += 1;
        if env.info.diverged {
            ep.diverged = Some(env.divergence().unwrap_or("diverged").to_string());
        }
        if r.terminated || r.truncated {
            ep.terminated = r.terminated;
            ep.truncated = r.truncated;
            break;
        }
    }
    ep.metrics = metrics(&ep.errors, &ep.torques, n, ep.saturated_steps);
    Ok(ep)
}

/// Run one episode per seed, each on a fresh copy of `ctrl` and of `env` (a template: its own
/// state is not touched), in parallel on rayon's current pool. Results in seed order,
/// identical to [`run_episode`] one at a time, whatever the number of threads.
pub fn run_episodes(ctrl: &dyn Controller, env: &Env, seeds: &[u64]) -> Result<Vec<Episode>> {
    use rayon::prelude::*;
    check_fit(ctrl, env)?;
    seeds
        .par_iter()
        .map(|&s| {
            let mut e = env.clone();
            run_episode(&mut *ctrl.clone_box(), &mut e, s)
        })
        .collect()
}

/// A random tracking trajectory (29), the distribution the reference controllers were tuned
/// on (baselines/tune.py): 5 harmonics, coefficients uniform in ±2.5·8 deg/s, ω_f = 2π·0.1
/// rad/s, q_init = q_c; each joint's coefficients are scaled down so that its sampled peak
/// speed is at most `max_speed` rad/s and its excursion from q_c at most 1.2 rad. Drawn from
/// ChaCha8(seed ^ [`SCENARIO_STREAM_XOR`]), the scenario stream of `seed`. (The envs' own
/// distribution, drawn at each reset, is [`crate::RandomFourier`].)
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
