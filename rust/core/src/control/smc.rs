//! P2, the RBF-network adaptive sliding-mode controller of eqs. (36)–(45), corrected as
//! docs/model.md §11 says, and P3, P2 plus identified-model compensation.
//!
//! Sliding variable (36): s = ė + c e. RBF features (38), with the minus sign the printed
//! equation lost: h_j = exp(−‖x − c_j‖² / (2b²)), x = [q − q_c; q̇], c_j = ζ_j·𝟙.
//!
//! P2 control (40)–(41), fun1 = diag(M⁻¹) ≈ ĝ, fun2 = M⁻¹(−C q̇ − G − τ_f) ≈ f̂ = Q̂ h:
//! u_i = (−f̂_i + q̈_d,i + c ė_i + η sat(s_i/φ)) / ĝ_i, ĝ_i = clip(g_nom,i + V̂_i h, g_lo, g_hi),
//! g_nom = 1/M̄. Adaptive laws (45) with the signs the Lyapunov derivation needs:
//! Q̂̇ = −γ₁ s hᵀ, V̂̇_i = −γ₂ s_i u_i hᵀ, with projection: V̂ stops when ĝ sits on its band
//! edge and the update would push it out, and every weight is clamped to a box
//! (|Q̂| ≤ `q_hat_limit`, |V̂_i| ≤ g_nom,i), so the weights stay bounded whatever the input.
//!
//! P3 control: τ = M̂(q)[q̈_d + c ė + η sat(s/φ) − Q̂ h] + ĥ(q, q̇), i.e. (41) with
//! fun1 = M̂⁻¹ (full) and fun2 = −M̂⁻¹ĥ + Q̂h, with M̂, ĥ from the identified model only
//! ([`crate::ident::IdentifiedDynamics`]); Q̂ adapts with the same law.

use super::{check_gain, check_io, check_scalar, normalise, parse_toml, read_text, sat, Controller, PAPER_NOMINAL_INERTIA, PAPER_TORQUE_LIMITS};
use crate::error::{Error, Result};
use crate::ident::IdentifiedDynamics;

/// Gains of [`RbfSmc`] and [`ModelCompensatedRbfSmc`]. Defaults (docs/model.md §11): c = 20 s⁻¹,
/// η = 30 rad/s², φ = 0.1 rad/s, γ₁ = 2000, γ₂ = 10⁻³, J = 7 nodes ζ ∈ {−1.5, −1, …, 1.5},
/// b = 3, M̄ = [25, 26, 6, 3, 1.6, 1.3] kg·m², ĝ band [0.7, 1.5]·g_nom, q_c =
/// [0, 30, −60, −60, −90, 0]°, |Q̂| ≤ 500 rad/s², τ_max of the paper arm, dt = 1 ms.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmcGains {
    /// Sliding-surface slope c (s⁻¹), eq. (36), per joint.
    pub c: Vec<f64>,
    /// Switching gain η (rad/s²), eq. (40).
    pub eta: Vec<f64>,
    /// Boundary-layer width φ (rad/s): sat(s/φ) replaces sgn(s).
    pub phi: Vec<f64>,
    /// Adaptation gain γ₁ of Q̂, eq. (45).
    pub gamma1: f64,
    /// Adaptation gain γ₂ of V̂ (P2 only), eq. (45).
    pub gamma2: f64,
    /// RBF centres ζ_j (c_j = ζ_j·𝟙), eq. (38).
    pub rbf_centres: Vec<f64>,
    /// RBF width b, eq. (38).
    pub rbf_width: f64,
    /// Nominal inertia M̄ (kg·m²): g_nom = 1/M̄ (P2 only).
    pub nominal_inertia: Vec<f64>,
    /// ĝ band [low, high] as multiples of g_nom (P2 only).
    pub g_band: [f64; 2],
    /// Working-point centre q_c (rad) of the RBF input.
    pub centre: Vec<f64>,
    /// Box bound on each entry of Q̂ (rad/s²).
    pub q_hat_limit: f64,
    /// Torque limits τ_max for the action scale (N·m): the env's, not a true parameter.
    pub torque_limits: Vec<f64>,
    /// Control period (s) = env dt × frame_skip.
    pub dt: f64,
}

impl Default for SmcGains {
    fn default() -> Self {
        SmcGains {
            c: vec![20.0; 6],
            eta: vec![30.0; 6],
            phi: vec![0.1; 6],
            gamma1: 2000.0,
            gamma2: 1e-3,
            rbf_centres: vec![-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5],
            rbf_width: 3.0,
            nominal_inertia: PAPER_NOMINAL_INERTIA.to_vec(),
            g_band: [0.7, 1.5],
            centre: crate::trajectory::PAPER_CENTRE_DEG.iter().map(|d| d.to_radians()).collect(),
            q_hat_limit: 500.0,
            torque_limits: PAPER_TORQUE_LIMITS.to_vec(),
            dt: 1e-3,
        }
    }
}

pub(crate) fn check_kind(file: &str, got: Option<&str>, want: &str) -> Result<()> {
    match got {
        None => Ok(()),
        Some(k) if k == want => Ok(()),
        Some(k) => Err(Error::Config { file: file.into(), field: "controller".into(), value: format!("{k:?}"), expected: format!("\"{want}\"") }),
    }
}

/// Overlay a file's table on the serialised defaults and deserialise (unknown keys rejected).
pub(crate) fn merge_defaults<T: serde::Serialize + serde::de::DeserializeOwned>(def: T, over: toml::Table, file: &str) -> Result<T> {
    let mut base = toml::Table::try_from(def).map_err(|e| Error::Config { file: file.into(), field: "<defaults>".into(), value: String::new(), expected: e.to_string() })?;
    for (k, v) in over {
        base.insert(k, v);
    }
    base.try_into().map_err(|e: toml::de::Error| Error::Config { file: file.into(), field: "<gains>".into(), value: String::new(), expected: e.to_string() })
}

impl SmcGains {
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
        check_gain("c", &self.c, n, true)?;
        check_gain("eta", &self.eta, n, false)?;
        check_gain("phi", &self.phi, n, true)?;
        check_gain("nominal_inertia", &self.nominal_inertia, n, true)?;
        crate::error::check_vec("centre", &self.centre, n)?;
        crate::error::check_finite("centre", &self.centre)?;
        check_scalar("gamma1", self.gamma1, false)?;
        check_scalar("gamma2", self.gamma2, false)?;
        check_scalar("rbf_width", self.rbf_width, true)?;
        check_scalar("q_hat_limit", self.q_hat_limit, false)?;
        check_scalar("dt", self.dt, true)?;
        if self.rbf_centres.is_empty() || self.rbf_centres.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidParameter { name: "rbf_centres".into(), value: format!("{:?}", self.rbf_centres), expected: "at least one finite centre".into() });
        }
        if !(self.g_band[0] > 0.0 && self.g_band[0] <= 1.0 && self.g_band[1] >= 1.0 && self.g_band[1].is_finite()) {
            return Err(Error::InvalidParameter { name: "g_band".into(), value: format!("{:?}", self.g_band), expected: "0 < low ≤ 1 ≤ high (multiples of g_nom)".into() });
        }
        Ok(())
    }
    /// Parse gains from TOML text (missing fields take the defaults); `controller`, if given,
    /// must be `kind` ("rbf_smc" or "model_compensated_rbf_smc"); an `identified_model` key is
    /// returned apart (P3's model file, relative to the gains file).
    pub fn from_toml_str_kind(text: &str, file: &str, kind: &str) -> Result<(Self, Option<String>)> {
        let mut t: toml::Table = parse_toml(text, file)?;
        let controller = t.remove("controller");
        check_kind(file, controller.as_ref().and_then(|v| v.as_str()), kind)?;
        let model = match t.remove("identified_model") {
            Some(v) => Some(v.as_str().map(String::from).ok_or_else(|| Error::Config { file: file.into(), field: "identified_model".into(), value: v.to_string(), expected: "a path string".into() })?),
            None => None,
        };
        let g: SmcGains = merge_defaults(Self::default(), t, file)?;
        g.validate()?;
        Ok((g, model))
    }
    /// Load P2 gains from a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        Ok(Self::from_toml_str_kind(&read_text(path)?, &path.display().to_string(), "rbf_smc")?.0)
    }
}

/// State shared by P2 and P3: the RBF features and the Q̂ weights.
#[derive(Debug, Clone)]
struct RbfCore {
    n: usize,
    h: Vec<f64>,
    q_hat: Vec<f64>,
    s: Vec<f64>,
}

impl RbfCore {
    fn new(n: usize, nodes: usize) -> Self {
        RbfCore { n, h: vec![0.0; nodes], q_hat: vec![0.0; n * nodes], s: vec![0.0; n] }
    }
    /// Features h_j, eq. (38) (with its minus sign), and s = ė + c e, eq. (36).
    fn features(&mut self, g: &SmcGains, obs: &[f64]) {
        let n = self.n;
        let b2 = 2.0 * g.rbf_width * g.rbf_width;
        for (j, zeta) in g.rbf_centres.iter().enumerate() {
            let mut d2 = 0.0;
            for i in 0..n {
                let dq = obs[i] - g.centre[i] - zeta;
                let dv = obs[n + i] - zeta;
                d2 += dq * dq + dv * dv;
            }
            self.h[j] = (-d2 / b2).exp();
        }
        for i in 0..n {
            self.s[i] = obs[3 * n + i] + g.c[i] * obs[2 * n + i];
        }
    }
    /// f̂_i = Q̂_i · h.
    fn f_hat(&self, i: usize) -> f64 {
        let j = self.h.len();
        self.q_hat[i * j..(i + 1) * j].iter().zip(&self.h).map(|(a, b)| a * b).sum()
    }
    /// Q̂ ← Q̂ − dt γ₁ s hᵀ, clamped to the box (projection), eq. (45) corrected.
    fn adapt(&mut self, g: &SmcGains) {
        let j = self.h.len();
        for i in 0..self.n {
            for k in 0..j {
                let w = &mut self.q_hat[i * j + k];
                *w = (*w - g.dt * g.gamma1 * self.s[i] * self.h[k]).clamp(-g.q_hat_limit, g.q_hat_limit);
            }
        }
    }
    fn reset(&mut self) {
        self.q_hat.fill(0.0);
    }
    fn weight_norm(&self) -> f64 {
        self.q_hat.iter().fold(0.0, |m, x| m.max(x.abs()))
    }
}

/// P2, the RBF-network adaptive sliding-mode controller (docs/model.md §11).
#[derive(Debug, Clone)]
pub struct RbfSmc {
    /// Gains.
    pub gains: SmcGains,
    core: RbfCore,
    v_hat: Vec<f64>,
}

impl RbfSmc {
    /// A controller with validated gains.
    pub fn new(gains: SmcGains) -> Result<Self> {
        gains.validate()?;
        let (n, j) = (gains.torque_limits.len(), gains.rbf_centres.len());
        Ok(RbfSmc { core: RbfCore::new(n, j), v_hat: vec![0.0; n * j], gains })
    }
    /// The paper's defaults.
    pub fn paper() -> Self {
        Self::new(SmcGains::paper()).expect("defaults are valid")
    }
    /// Current ĝ_i (1/(kg·m²)), always inside its band.
    pub fn g_hat(&self, i: usize) -> f64 {
        let g = &self.gains;
        let j = self.core.h.len();
        let gn = 1.0 / g.nominal_inertia[i];
        let v: f64 = self.v_hat[i * j..(i + 1) * j].iter().zip(&self.core.h).map(|(a, b)| a * b).sum();
        (gn + v).clamp(g.g_band[0] * gn, g.g_band[1] * gn)
    }
}

impl Controller for RbfSmc {
    fn dof(&self) -> usize {
        self.gains.torque_limits.len()
    }
    fn reset(&mut self) {
        self.core.reset();
        self.v_hat.fill(0.0);
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        let n = self.dof();
        check_io(n, obs, action)?;
        self.core.features(&self.gains, obs);
        let j = self.core.h.len();
        for i in 0..n {
            let g = &self.gains;
            let (ed, qdd_ref) = (obs[3 * n + i], obs[6 * n + i]);
            let s = self.core.s[i];
            let g_hat = self.g_hat(i);
            let v = -self.core.f_hat(i) + qdd_ref + g.c[i] * ed + g.eta[i] * sat(s / g.phi[i]);
            let lim = g.torque_limits[i];
            // The applied (clipped) torque drives V̂, so its update stays bounded.
            let u = (v / g_hat).clamp(-lim, lim);
            action[i] = normalise(u, lim);
            // V̂̇_i = −γ₂ s_i u_i hᵀ with projection onto the ĝ band and the box |V̂| ≤ g_nom.
            let gn = 1.0 / g.nominal_inertia[i];
            let raw: f64 = gn + self.v_hat[i * j..(i + 1) * j].iter().zip(&self.core.h).map(|(a, b)| a * b).sum::<f64>();
            let step = -g.dt * g.gamma2 * s * u;
            let outward = (raw >= g.g_band[1] * gn && step > 0.0) || (raw <= g.g_band[0] * gn && step < 0.0);
            if !outward {
                for k in 0..j {
                    let w = &mut self.v_hat[i * j + k];
                    *w = (*w + step * self.core.h[k]).clamp(-gn, gn);
                }
            }
        }
        self.core.adapt(&self.gains);
        Ok(())
    }
    fn dt(&self) -> f64 {
        self.gains.dt
    }
    fn name(&self) -> &'static str {
        "rbf_smc"
    }
    fn clone_box(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }
    fn weight_norm(&self) -> f64 {
        self.core.weight_norm().max(self.v_hat.iter().fold(0.0, |m, x| m.max(x.abs())))
    }
}

/// P3, P2 plus identified-model compensation (docs/model.md §11). Uses the identified model only.
#[derive(Debug, Clone)]
pub struct ModelCompensatedRbfSmc {
    /// Gains (γ₂, M̄ and the ĝ band are unused).
    pub gains: SmcGains,
    core: RbfCore,
    model: IdentifiedDynamics,
    mass: Vec<f64>,
    bias: Vec<f64>,
    accel: Vec<f64>,
}

impl ModelCompensatedRbfSmc {
    /// A controller with validated gains and an identified model of the same dof.
    pub fn new(gains: SmcGains, model: IdentifiedDynamics) -> Result<Self> {
        gains.validate()?;
        let (n, j) = (gains.torque_limits.len(), gains.rbf_centres.len());
        if model.dof() != n {
            return Err(Error::SizeMismatch { name: "identified model dof".into(), expected: n, got: model.dof() });
        }
        Ok(ModelCompensatedRbfSmc { core: RbfCore::new(n, j), model, mass: vec![0.0; n * n], bias: vec![0.0; n], accel: vec![0.0; n], gains })
    }
    /// The identified model in use.
    pub fn identified(&self) -> &IdentifiedDynamics {
        &self.model
    }
}

impl Controller for ModelCompensatedRbfSmc {
    fn dof(&self) -> usize {
        self.gains.torque_limits.len()
    }
    fn reset(&mut self) {
        self.core.reset();
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> Result<()> {
        let n = self.dof();
        check_io(n, obs, action)?;
        let (q, qd) = (&obs[..n], &obs[n..2 * n]);
        self.model.mass_matrix(q, &mut self.mass)?;
        self.model.nonlinear_effects(q, qd, &mut self.bias)?;
        self.core.features(&self.gains, obs);
        let g = &self.gains;
        for i in 0..n {
            let (ed, qdd_ref) = (obs[3 * n + i], obs[6 * n + i]);
            self.accel[i] = qdd_ref + g.c[i] * ed + g.eta[i] * sat(self.core.s[i] / g.phi[i]) - self.core.f_hat(i);
        }
        for i in 0..n {
            let mut tau = self.bias[i];
            for k in 0..n {
                tau += self.mass[i * n + k] * self.accel[k];
            }
            // A non-finite identified model must never reach the actuators.
            action[i] = if tau.is_finite() { normalise(tau, g.torque_limits[i]) } else { 0.0 };
        }
        self.core.adapt(&self.gains);
        Ok(())
    }
    fn dt(&self) -> f64 {
        self.gains.dt
    }
    fn name(&self) -> &'static str {
        "model_compensated_rbf_smc"
    }
    fn clone_box(&self) -> Box<dyn Controller> {
        Box::new(self.clone())
    }
    fn weight_norm(&self) -> f64 {
        self.core.weight_norm()
    }
}
