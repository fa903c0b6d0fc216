//! Reference controllers of the paper's §5 as policies on the environment's observation
//! (docs/model.md §11): pure functions of the observation and their own state. Whole episodes
//! run on the env's engine (`uwarm_envs::run_episode`).
//!
//! Every [`Controller`] sees only the 7n observation of [`crate::observation`] (q, q̇, e, ė,
//! q_d, q̇_d, q̈_d) and writes a normalised action a = clip(τ_c/τ_max, −1, 1), the env's
//! action (τ = a ⊙ τ_max). It never reads the simulator's state, disturbance, temperature or true
//! parameters; P3 uses an [`crate::ident::IdentifiedModel`] only.
//!
//! - [`Pid`]: P1, the double-loop PID;
//! - [`RbfSmc`]: P2, the RBF-network adaptive sliding-mode controller (36)–(45), corrected;
//! - [`ModelCompensatedRbfSmc`]: P3, P2 plus identified-model compensation.
//!
//! Invalid input (wrong length, NaN or infinity, or an entry beyond ±[`OBSERVATION_LIMIT`]
//! in the observation) makes [`Controller::act`] return an error, write a zero action (no
//! torque) and leave the controller's state unchanged, so no input can poison the integrators
//! or adaptive weights (products like ∞·0 = NaN cannot arise below the limit).

// `!(x > 0.0)` deliberately rejects NaN; index loops mirror the equations' subscripts.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop, clippy::too_many_arguments)]

pub mod computed_torque;
pub mod mpc;
mod pid;
mod smc;

pub use pid::{Pid, PidGains};
pub use smc::{ModelCompensatedRbfSmc, RbfSmc, SmcGains};

use crate::error::{Error, Result};

/// Nominal diagonal inertia M̄ of the paper arm (kg·m²), docs/model.md §11: the scale of P1's
/// velocity-loop gains and P2's g_nom = 1/M̄.
pub const PAPER_NOMINAL_INERTIA: [f64; 6] = [25.0, 26.0, 6.0, 3.0, 1.6, 1.3];

/// Torque limits τ_max of the paper arm (N·m), docs/model.md §7 (the action scale of the env).
pub const PAPER_TORQUE_LIMITS: [f64; 6] = [300.0, 500.0, 300.0, 150.0, 100.0, 60.0];

/// Largest magnitude accepted in an observation entry (rad, rad/s, rad/s²): far beyond any
/// physical state (the simulator diverges above 3 rad/s), small enough that no product in
/// the control laws overflows.
pub const OBSERVATION_LIMIT: f64 = 1e6;

/// A policy on the environment's observation.
pub trait Controller: Send + Sync {
    /// Number of joints.
    fn dof(&self) -> usize;
    /// Start a new episode: clear integrators and adaptive weights.
    fn reset(&mut self);
    /// One control step: read `obs` (at least 7n entries), write the normalised action
    /// (n entries in [−1, 1]). On invalid input: error, zero action, state unchanged.
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()>;
    /// Control period the gains assume (s): must equal the env's dt × frame_skip.
    fn dt(&self) -> f64;
    /// Short name ("pid", "rbf_smc", "model_compensated_rbf_smc").
    fn name(&self) -> &'static str;
    /// A boxed copy (same gains and current state).
    fn clone_box(&self) -> Box<dyn Controller>;
    /// The adaptive weights' largest magnitude (0 for non-adaptive controllers).
    fn weight_norm(&self) -> f64 {
        0.0
    }
}

impl Clone for Box<dyn Controller> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// Check an observation and action buffer for `n` joints; on failure zero the action.
pub(crate) fn check_io(n: usize, obs: &[f64], action: &mut [f64]) -> Result<()> {
    if action.len() != n {
        return Err(Error::SizeMismatch { name: "action".into(), expected: n, got: action.len() });
    }
    action.fill(0.0);
    if obs.len() < 7 * n {
        return Err(Error::SizeMismatch { name: "observation".into(), expected: 7 * n, got: obs.len() });
    }
    if let Some((i, v)) = obs[..7 * n].iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::NonFinite { name: "observation".into(), index: i, value: *v });
    }
    if let Some((i, v)) = obs[..7 * n].iter().enumerate().find(|(_, v)| v.abs() > OBSERVATION_LIMIT) {
        return Err(Error::InvalidParameter {
            name: format!("observation[{i}]"),
            value: v.to_string(),
            expected: format!("|x| ≤ {OBSERVATION_LIMIT:e} (rad, rad/s, rad/s²)"),
        });
    }
    Ok(())
}

/// The action of a torque command: a = clip(τ_c / τ_max, −1, 1).
#[inline]
pub(crate) fn normalise(tau: f64, limit: f64) -> f64 {
    (tau / limit).clamp(-1.0, 1.0)
}

/// Boundary-layer saturation sat(x) = clip(x, −1, 1) (replaces sgn in (40), docs/model.md §11).
#[inline]
pub(crate) fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// Check a per-joint gain vector: length n, finite, ≥ 0 (or > 0 when `positive`).
pub(crate) fn check_gain(name: &str, v: &[f64], n: usize, positive: bool) -> Result<()> {
    crate::error::check_vec(name, v, n)?;
    for (i, x) in v.iter().enumerate() {
        if !(x.is_finite() && (*x > 0.0 || (!positive && *x == 0.0))) {
            return Err(Error::InvalidParameter {
                name: format!("{name}[{i}]"),
                value: x.to_string(),
                expected: if positive { "a finite gain > 0".into() } else { "a finite gain ≥ 0".into() },
            });
        }
    }
    Ok(())
}

/// Check a scalar gain: finite and > 0 (or ≥ 0).
pub(crate) fn check_scalar(name: &str, x: f64, positive: bool) -> Result<()> {
    if x.is_finite() && (x > 0.0 || (!positive && x == 0.0)) {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name: name.into(), value: x.to_string(), expected: if positive { "finite > 0".into() } else { "finite ≥ 0".into() } })
    }
}

/// Parse a gains TOML text into `T` with a readable error naming the file.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, file: &str) -> Result<T> {
    toml::from_str(text).map_err(|e| Error::Config { file: file.into(), field: "<gains>".into(), value: String::new(), expected: e.to_string() })
}

/// Read a text file with an [`Error::Io`] naming it.
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Io { path: path.display().to_string(), message: e.to_string() })
}

#[cfg(test)]
mod tests;
