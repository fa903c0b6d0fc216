//! P1: the double-loop PID of the paper's §5 (docs/model.md §11).
//!
//! Position loop v_cmd = q̇_d + K_pp e + K_ip ∫e + K_dp ė; velocity loop
//! τ = K_pv e_v + K_iv ∫e_v + K_dv ė_v with e_v = v_cmd − q̇ (ė_v by backward difference).
//! Anti-windup on both integrators: clamping (|K_iv ∫e_v| ≤ τ_max, |K_ip ∫e| ≤
//! `position_integral_limit`) and conditional integration (∫e_v holds while the command is
//! saturated in the direction of e_v).

use super::{check_gain, check_io, check_scalar, normalise, parse_toml, read_text, Controller, PAPER_NOMINAL_INERTIA, PAPER_TORQUE_LIMITS};
use crate::error::Result;

/// Gains of [`Pid`]. Defaults (docs/model.md §11, M̄ = [25, 26, 6, 3, 1.6, 1.3] kg·m²):
/// K_pp = 10 s⁻¹, K_pv = 40 M̄ N·m·s/rad, K_iv = 400 M̄ N·m/rad, K_ip = K_dp = K_dv = 0,
/// position-integral limit 0.5 rad/s, τ_max of the paper arm, dt = 1 ms.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// Position-loop proportional gain K_pp (s⁻¹), per joint.
    pub k_pp: Vec<f64>,
    /// Position-loop integral gain K_ip (s⁻²).
    pub k_ip: Vec<f64>,
    /// Position-loop derivative gain K_dp (dimensionless).
    pub k_dp: Vec<f64>,
    /// Velocity-loop proportional gain K_pv (N·m·s/rad).
    pub k_pv: Vec<f64>,
    /// Velocity-loop integral gain K_iv (N·m/rad).
    pub k_iv: Vec<f64>,
    /// Velocity-loop derivative gain K_dv (N·m·s²/rad).
    pub k_dv: Vec<f64>,
    /// Clamp of K_ip ∫e (rad/s).
    pub position_integral_limit: f64,
    /// Torque limits τ_max used for the action scale (N·m): the env's, not a true parameter.
    pub torque_limits: Vec<f64>,
    /// Control period (s) = env dt × frame_skip.
    pub dt: f64,
}

impl Default for PidGains {
    fn default() -> Self {
        let m = PAPER_NOMINAL_INERTIA;
        PidGains {
            k_pp: vec![10.0; 6],
            k_ip: vec![0.0; 6],
            k_dp: vec![0.0; 6],
            k_pv: m.iter().map(|x| 40.0 * x).collect(),
            k_iv: m.iter().map(|x| 400.0 * x).collect(),
            k_dv: vec![0.0; 6],
            position_integral_limit: 0.5,
            torque_limits: PAPER_TORQUE_LIMITS.to_vec(),
            dt: 1e-3,
        }
    }
}

impl PidGains {
    /// The paper's defaults (docs/model.md §11).
    pub fn paper() -> Self {
        Self::default()
    }
    /// The gains as TOML text (the format `from_toml_str` reads).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("gains serialise")
    }
    /// Validate sizes and signs.
    pub fn validate(&self) -> Result<()> {
        let n = self.torque_limits.len();
        check_gain("torque_limits", &self.torque_limits, n, true)?;
        for (name, v) in [("k_pp", &self.k_pp), ("k_ip", &self.k_ip), ("k_dp", &self.k_dp), ("k_pv", &self.k_pv), ("k_iv", &self.k_iv), ("k_dv", &self.k_dv)] {
            check_gain(name, v, n, false)?;
        }
        check_scalar("position_integral_limit", self.position_integral_limit, false)?;
        check_scalar("dt", self.dt, true)
    }
    /// Parse gains from TOML text (missing fields take the defaults).
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self> {
        let mut t: toml::Table = parse_toml(text, file)?;
        let controller = t.remove("controller");
        super::smc::check_kind(file, controller.as_ref().and_then(|v| v.as_str()), "pid")?;
        let g: PidGains = super::smc::merge_defaults(Self::default(), t, file)?;
        g.validate()?;
        Ok(g)
    }
    /// Load gains from a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        Self::from_toml_str(&read_text(path)?, &path.display().to_string())
    }
}

/// P1, the double-loop PID (docs/model.md §11).
#[derive(Debug, Clone)]
pub struct Pid {
    /// Gains.
    pub gains: PidGains,
    int_e: Vec<f64>,
    int_ev: Vec<f64>,
    prev_ev: Vec<f64>,
    started: bool,
}

impl Pid {
    /// A PID with validated gains.
    pub fn new(gains: PidGains) -> Result<Self> {
        gains.validate()?;
        let n = gains.torque_limits.len();
        Ok(Pid { gains, int_e: vec![0.0; n], int_ev: vec![0.0; n], prev_ev: vec![0.0; n], started: false })
    }
    /// The paper's defaults.
    pub fn paper() -> Self {
        Self::new(PidGains::paper()).expect("defaults are valid")
    }
}

impl Controller for Pid {
    fn dof(&self) -> usize {
        self.gains.torque_limits.len()
    }
    fn reset(&mut self) {
        self.int_e.fill(0.0);
        self.int_ev.fill(0.0);
        self.prev_ev.fill(0.0);
        self.started = false;
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        let n = self.dof();
        check_io(n, obs, action)?;
        let g = &self.gains;
        let dt = g.dt;
        for i in 0..n {
            let (qd, e, ed, qd_ref) = (obs[n + i], obs[2 * n + i], obs[3 * n + i], obs[5 * n + i]);
            // Position loop with a clamped integrator.
            let mut ie = self.int_e[i] + e * dt;
            if g.k_ip[i] > 0.0 {
                let lim = g.position_integral_limit / g.k_ip[i];
                ie = ie.clamp(-lim, lim);
            } else {
                ie = 0.0;
            }
            let v_cmd = qd_ref + g.k_pp[i] * e + g.k_ip[i] * ie + g.k_dp[i] * ed;
            let ev = v_cmd - qd;
            let dev = if self.started { (ev - self.prev_ev[i]) / dt } else { 0.0 };
            let lim = g.torque_limits[i];
            let unsat = g.k_pv[i] * ev + g.k_iv[i] * self.int_ev[i] + g.k_dv[i] * dev;
            // Conditional integration: hold ∫e_v while saturated in e_v's direction.
            let mut iev = self.int_ev[i];
            if !(unsat.abs() >= lim && unsat.signum() == ev.signum()) {
                iev += ev * dt;
            }
            if g.k_iv[i] > 0.0 {
                iev = iev.clamp(-lim / g.k_iv[i], lim / g.k_iv[i]);
            }
            let tau = g.k_pv[i] * ev + g.k_iv[i] * iev + g.k_dv[i] * dev;
            action[i] = normalise(tau, lim);
            self.int_e[i] = ie;
            self.int_ev[i] = iev;
            self.prev_ev[i] = ev;
        }
        self.started = true;
        Ok(())
    }
    fn dt(&self) -> f64 {
        self.gains.dt
    }
    fn name(&self) -> &'static str {
        "pid"
    }
    fn clone_box(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }
}
