//! Dynamic-parameter identification, paper §4.2 and eqs. (26)–(32) (docs/model.md §10).
//!
//! 1. [`regressor`]: τ = H(q, q̇, q̈) δ, 14 parameters per joint (eqs. (27)–(28)).
//! 2. [`base_parameters`]: QR with column pivoting of the stacked regressor Φ; the columns
//!    whose |r_kk| exceeds 10⁻⁸·|r₁₁| form the base set (the others are linear combinations).
//! 3. [`identify`]: least squares β̂ = argmin ‖Φ_b β − φ‖ ((32), printed transposed), then
//!    the full δ̂ with the non-base entries at zero (same torques on every trajectory).
//! 4. [`validate`]: relative RMS error per joint ‖τ_n − τ̂_n‖₂ / ‖τ_n‖₂ on another trajectory.
//! 5. [`excitation`]: excitation optimisation (31), minimising cond(Φ_b) with a seeded
//!    genetic algorithm under joint position/velocity/acceleration limits.
//!
//! Data come from the simulator's dry model (no drag, added mass or buoyancy) at 25 °C
//! ([`generate_data`]), with optional seeded Gaussian torque-measurement noise.
//! The result, an [`IdentifiedModel`], is saved as readable TOML and evaluated like a model:
//! inverse dynamics τ̂ = H δ̂ and mass matrix M̂ e_i = H(q, 0, e_i) δ̂ − H(q, 0, 0) δ̂.

// `!(x > 0.0)` deliberately rejects NaN; index loops mirror the equations' subscripts.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop, clippy::too_many_arguments)]

pub mod derivatives;
pub mod excitation;
pub mod regressor;

pub use regressor::{true_parameters, Kinematics, RegressorWorkspace, PARAMS_PER_JOINT, PARAM_NAMES};

use crate::dynamics::{rnea, Data};
use crate::error::{check_vec, Error, Result};
use crate::model::{Effects, Model};
use crate::trajectory::FourierTrajectory;
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Rank tolerance of the pivoted QR relative to |r₁₁| (docs/model.md §10).
pub const RANK_TOLERANCE: f64 = 1e-8;

/// Relative margin by which a column's remaining norm² must exceed the current pivot's to
/// displace it in the pivoted QR (near-ties go to the lower index; docs/model.md §10).
pub const PIVOT_TIE: f64 = 1e-10;

/// Sampled identification data along a trajectory: positions, velocities, accelerations and
/// measured torques, each `samples × dof`, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentData {
    /// Number of joints.
    pub dof: usize,
    /// q (rad).
    pub q: Vec<f64>,
    /// q̇ (rad/s).
    pub qd: Vec<f64>,
    /// q̈ (rad/s²).
    pub qdd: Vec<f64>,
    /// Measured τ (N·m).
    pub tau: Vec<f64>,
}

impl IdentData {
    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.q.len() / self.dof.max(1)
    }
}

/// Options of [`generate_data`].
#[derive(Debug, Clone, PartialEq)]
pub struct DataOptions {
    /// Duration sampled (s); default 10 s (one period of the paper's trajectories).
    pub duration: f64,
    /// Sampling period (s); default 1 ms (1 kHz, paper §4.2).
    pub sample_period: f64,
    /// Joint temperature K (°C); default 25 °C (paper: identification "without temperature").
    pub temperature: f64,
    /// Standard deviation of Gaussian torque-measurement noise per joint (N·m); default none.
    pub torque_noise: Option<Vec<f64>>,
    /// Seed of the noise stream.
    pub seed: u64,
}

impl Default for DataOptions {
    fn default() -> Self {
        DataOptions { duration: 10.0, sample_period: 1e-3, temperature: 25.0, torque_noise: None, seed: 0 }
    }
}

/// Identification data from the simulator's dry model (docs/model.md §10): the joint torque the
/// arm needs to follow `traj` exactly (dry inverse dynamics with the thermal friction law at
/// `opts.temperature`), sampled every `opts.sample_period`, plus optional seeded noise.
pub fn generate_data(model: &Model, traj: &FourierTrajectory, opts: &DataOptions) -> Result<IdentData> {
    let n = model.dof();
    if traj.dof != n {
        return Err(Error::SizeMismatch { name: "trajectory dof".into(), expected: n, got: traj.dof });
    }
    if !(opts.duration > 0.0 && opts.sample_period > 0.0 && opts.duration.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "duration/sample_period".into(),
            value: format!("{}/{}", opts.duration, opts.sample_period),
            expected: "positive finite times in seconds".into(),
        });
    }
    let noise = match &opts.torque_noise {
        Some(s) => {
            check_vec("torque_noise", s, n)?;
            if s.iter().any(|x| *x < 0.0) {
                return Err(Error::InvalidParameter {
                    name: "torque_noise".into(),
                    value: format!("{s:?}"),
                    expected: "standard deviations ≥ 0 N·m".into(),
                });
            }
            Some(s.clone())
        }
        None => None,
    };
    model.check_temperature("temperature", opts.temperature)?;
    // Four (samples × dof) arrays of f64: refuse before allocating what cannot be had.
    let samples_f = (opts.duration / opts.sample_period).round();
    crate::error::check_allocation("duration / sample_period (samples)", samples_f, samples_f * (4 * n * 8) as f64)?;
    let dry = model.with_effects(Effects::dry());
    let mut data = Data::new(&dry);
    let samples = samples_f as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let cap = samples * n;
    let mut out = IdentData { dof: n, q: Vec::with_capacity(cap), qd: Vec::with_capacity(cap), qdd: Vec::with_capacity(cap), tau: Vec::with_capacity(cap) };
    let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for k in 0..samples {
        traj.eval_into(k as f64 * opts.sample_period, &mut q, &mut v, &mut a);
        let tau = rnea(&dry, &mut data, &q, &v, &a, opts.temperature)?;
        out.q.extend_from_slice(&q);
        out.qd.extend_from_slice(&v);
        out.qdd.extend_from_slice(&a);
        for i in 0..n {
            let mut t = tau[i];
            if let Some(s) = &noise {
                if s[i] > 0.0 {
                    t += Normal::new(0.0, s[i]).expect("σ ≥ 0").sample(&mut rng);
                }
            }
            out.tau.push(t);
        }
    }
    Ok(out)
}

/// The stacked regressor Φ (samples·dof × 14·dof) of `data`, every `stride`-th sample.
pub fn stacked_regressor(kin: &Kinematics, data: &IdentData, stride: usize) -> DMatrix<f64> {
    let n = kin.dof();
    let stride = stride.max(1);
    let rows: Vec<usize> = (0..data.samples()).step_by(stride).collect();
    let mut phi = DMatrix::zeros(rows.len() * n, kin.n_params());
    let mut ws = RegressorWorkspace::new(kin);
    for (r, &k) in rows.iter().enumerate() {
        let s = k * n..(k + 1) * n;
        let h = ws.regressor(kin, &data.q[s.clone()], &data.qd[s.clone()], &data.qdd[s]);
        phi.view_mut((r * n, 0), (n, kin.n_params())).copy_from(h);
    }
    phi
}

/// Householder QR with column pivoting (Businger–Golub) of `a`: returns the column order
/// (pivots) and |r_kk| along the diagonal of R. Deterministic; ties go to the lower index, and
/// a column displaces the current pivot only if its remaining norm² is larger by more than
/// [`PIVOT_TIE`] (relative): columns that are equal in exact arithmetic (ZZ₁ and I_motor₁ are
/// both q̈₁) but computed by different operations differ in their last bits, and which one names
/// the base parameter must not hang on those bits.
pub fn pivoted_qr_diagonal(a: &DMatrix<f64>) -> (Vec<usize>, Vec<f64>) {
    let (m, n) = a.shape();
    let mut a = a.clone();
    let mut perm: Vec<usize> = (0..n).collect();
    let mut norms: Vec<f64> = (0..n).map(|j| a.column(j).norm_squared()).collect();
    let mut diag = Vec::with_capacity(n.min(m));
    for k in 0..n.min(m) {
        // Recompute the remaining norms exactly (robust; the sizes here are small).
        for j in k..n {
            norms[j] = a.view((k, j), (m - k, 1)).norm_squared();
        }
        let mut p = k;
        for j in k + 1..n {
            if norms[j] > norms[p] * (1.0 + PIVOT_TIE) {
                p = j;
            }
        }
        if p != k {
            a.swap_columns(k, p);
            perm.swap(k, p);
            norms.swap(k, p);
        }
        let mut x = a.view((k, k), (m - k, 1)).clone_owned();
        let alpha = x.norm();
        diag.push(alpha);
        if alpha == 0.0 {
            continue;
        }
        let sign = if x[0] >= 0.0 { 1.0 } else { -1.0 };
        x[0] += sign * alpha;
        let vn = x.norm_squared();
        if vn == 0.0 {
            continue;
        }
        // Apply (I − 2 v vᵀ / vᵀv) to the trailing columns.
        for j in k..n {
            let mut d = 0.0;
            for r in 0..m - k {
                d += x[r] * a[(k + r, j)];
            }
            let d = 2.0 * d / vn;
            for r in 0..m - k {
                a[(k + r, j)] -= d * x[r];
            }
        }
    }
    (perm, diag)
}

/// The base parameters of a stacked regressor: indices (into the 14·dof vector) of the
/// columns kept by the pivoted QR with tolerance [`RANK_TOLERANCE`]·|r₁₁|, in pivot order.
pub fn base_parameters(phi: &DMatrix<f64>) -> Vec<usize> {
    let (perm, diag) = pivoted_qr_diagonal(phi);
    let r11 = diag.first().copied().unwrap_or(0.0);
    let rank = diag.iter().take_while(|d| **d > RANK_TOLERANCE * r11).count();
    perm[..rank].to_vec()
}

/// The columns `cols` of `phi`.
pub fn select_columns(phi: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(phi.nrows(), cols.len(), |r, c| phi[(r, cols[c])])
}

/// 2-norm condition number σ_max/σ_min of a matrix (∞ if rank deficient).
pub fn condition_number(a: &DMatrix<f64>) -> f64 {
    let s = a.clone().singular_values();
    let (mx, mn) = s.iter().fold((0.0f64, f64::INFINITY), |(mx, mn), v| (mx.max(*v), mn.min(*v)));
    if mn > 0.0 {
        mx / mn
    } else {
        f64::INFINITY
    }
}

/// The 14 identified parameters of one joint/link, eq. (28) (docs/model.md §10), with the names
/// of [`PARAM_NAMES`] in the file: inertia about the joint frame (kg·m²), first moments
/// (kg·m), mass (kg), rotor inertia (kg·m²), friction f_c (N·m), f_1 (N·m·s/rad),
/// f_2 (N·m·s²/rad²). Non-base parameters are 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct JointParameters {
    /// I_xx about the frame origin.
    pub XX: f64,
    /// I_xy.
    pub XY: f64,
    /// I_xz.
    pub XZ: f64,
    /// I_yy.
    pub YY: f64,
    /// I_yz.
    pub YZ: f64,
    /// I_zz.
    pub ZZ: f64,
    /// m·c_x.
    pub mX: f64,
    /// m·c_y.
    pub mY: f64,
    /// m·c_z.
    pub mZ: f64,
    /// m.
    pub m: f64,
    /// Rotor inertia I_motor.
    pub I_motor: f64,
    /// Coulomb friction f_c.
    pub f_c: f64,
    /// Linear viscous friction f_1.
    pub f_1: f64,
    /// Quadratic viscous friction f_2.
    pub f_2: f64,
}

impl JointParameters {
    /// From 14 values in [`PARAM_NAMES`] order.
    pub fn from_slice(d: &[f64]) -> Self {
        JointParameters {
            XX: d[0], XY: d[1], XZ: d[2], YY: d[3], YZ: d[4], ZZ: d[5], mX: d[6], mY: d[7], mZ: d[8],
            m: d[9], I_motor: d[10], f_c: d[11], f_1: d[12], f_2: d[13],
        }
    }
    /// The 14 values in [`PARAM_NAMES`] order.
    pub fn to_array(&self) -> [f64; PARAMS_PER_JOINT] {
        [self.XX, self.XY, self.XZ, self.YY, self.YZ, self.ZZ, self.mX, self.mY, self.mZ, self.m, self.I_motor, self.f_c, self.f_1, self.f_2]
    }
}

/// The identified model (paper §4.2): kinematics, the full 14·dof parameter vector δ̂ with the
/// non-base entries at zero, and the identification's bookkeeping. Saved as TOML.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IdentifiedModel {
    /// Name.
    pub name: String,
    /// Joint placements, axes, gravity and the friction sign's ε.
    pub kinematics: Kinematics,
    /// δ̂ per joint (one `[[parameters]]` table per joint in the file).
    pub parameters: Vec<JointParameters>,
    /// Base parameters as "joint<i>.<name>" in pivot order.
    pub base_parameters: Vec<String>,
    /// cond(Φ_b) of the identification data.
    pub condition_number: f64,
    /// Relative RMS error per joint on the identification data (fraction).
    pub fit_error: Vec<f64>,
    /// Relative RMS error per joint on the validation trajectory, if validated (fraction).
    pub validation_error: Vec<f64>,
    /// What data were used (free text).
    pub description: String,
}

impl IdentifiedModel {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.kinematics.dof()
    }
    /// δ̂ as one 14·dof vector.
    pub fn delta(&self) -> Vec<f64> {
        self.parameters.iter().flat_map(|p| p.to_array()).collect()
    }
    fn check(&self) -> Result<()> {
        let n = self.kinematics.dof();
        let bad = |field: &str, value: String, expected: &str| Error::InvalidParameter {
            name: format!("identified model: {field}"),
            value,
            expected: expected.into(),
        };
        if n == 0 || self.kinematics.placement_rotation.len() != n || self.kinematics.placement_translation.len() != n {
            return Err(bad("kinematics", format!("{n} axes"), "one placement rotation, translation and axis per joint"));
        }
        if self.parameters.len() != n {
            return Err(bad("parameters", format!("{} tables", self.parameters.len()), "one [[parameters]] table per joint"));
        }
        if self.delta().iter().any(|v| !v.is_finite()) {
            return Err(bad("parameters", "non-finite".into(), "finite numbers"));
        }
        if !(self.kinematics.sign_epsilon >= 0.0) {
            return Err(bad("sign_epsilon", self.kinematics.sign_epsilon.to_string(), "≥ 0 rad/s"));
        }
        Ok(())
    }
    /// Serialise to TOML text.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Io { path: "<identified model>".into(), message: e.to_string() })
    }
    /// Parse TOML text.
    pub fn from_toml_str(text: &str, name: &str) -> Result<Self> {
        let m: IdentifiedModel = toml::from_str(text).map_err(|e| Error::Config {
            file: name.into(),
            field: "<document>".into(),
            value: String::new(),
            expected: e.to_string(),
        })?;
        m.check()?;
        Ok(m)
    }
    /// Save to `path` atomically (temporary file in the same directory, then rename).
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        let text = self.to_toml()?;
        crate::ident::write_atomic(path, &text)
    }
    /// Load from a TOML file.
    pub fn load(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io { path: path.display().to_string(), message: e.to_string() })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }
}

/// Write `text` to `path` atomically: a temporary file next to it, then a rename.
pub fn write_atomic(path: &std::path::Path, text: &str) -> Result<()> {
    let io = |e: std::io::Error| Error::Io { path: path.display().to_string(), message: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let tmp = dir.join(format!(".{}.tmp{}", path.file_name().and_then(|s| s.to_str()).unwrap_or("out"), std::process::id()));
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Evaluates an [`IdentifiedModel`] like an arm model (inverse dynamics and mass matrix),
/// with its own preallocated workspace. Never sees the true model.
#[derive(Debug, Clone)]
pub struct IdentifiedDynamics {
    /// The identified model.
    pub model: IdentifiedModel,
    delta: Vec<f64>,
    ws: RegressorWorkspace,
    zeros: Vec<f64>,
    unit: Vec<f64>,
}

impl IdentifiedDynamics {
    /// Wrap a (validated) identified model.
    pub fn new(model: IdentifiedModel) -> Result<Self> {
        model.check()?;
        let n = model.dof();
        Ok(IdentifiedDynamics { delta: model.delta(), ws: RegressorWorkspace::new(&model.kinematics), zeros: vec![0.0; n], unit: vec![0.0; n], model })
    }
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.model.dof()
    }
    fn check_in(&self, q: &[f64], v: &[f64], a: &[f64]) -> Result<()> {
        let n = self.dof();
        check_vec("q", q, n)?;
        check_vec("qd", v, n)?;
        check_vec("qdd", a, n)
    }
    /// τ̂ = H(q, q̇, q̈) δ̂ (N·m), into `out`.
    pub fn inverse_dynamics(&mut self, q: &[f64], v: &[f64], a: &[f64], out: &mut [f64]) -> Result<()> {
        self.check_in(q, v, a)?;
        check_vec("out", out, self.dof())?;
        out.copy_from_slice(self.ws.torque(&self.model.kinematics, &self.delta, q, v, a, true, true));
        Ok(())
    }
    /// Bias ĥ(q, q̇) = H(q, q̇, 0) δ̂: Coriolis, gravity and (26)'s friction (N·m), into `out`.
    pub fn nonlinear_effects(&mut self, q: &[f64], v: &[f64], out: &mut [f64]) -> Result<()> {
        let z = std::mem::take(&mut self.zeros);
        let r = self.inverse_dynamics(q, v, &z, out);
        self.zeros = z;
        r
    }
    /// Mass matrix M̂(q) (column i = H(q, 0, e_i) δ̂ − H(q, 0, 0) δ̂, computed without gravity
    /// and friction), row-major into `out` (dof² entries).
    pub fn mass_matrix(&mut self, q: &[f64], out: &mut [f64]) -> Result<()> {
        let n = self.dof();
        check_vec("q", q, n)?;
        check_vec("out", out, n * n)?;
        for i in 0..n {
            self.unit.fill(0.0);
            self.unit[i] = 1.0;
            let t = self.ws.torque(&self.model.kinematics, &self.delta, q, &self.zeros, &self.unit, false, false);
            for r in 0..n {
                out[r * n + i] = t[r];
            }
        }
        Ok(())
    }
}

/// Relative RMS error per joint ‖τ_n − τ̂_n‖₂ / ‖τ_n‖₂ (fraction), docs/model.md §10.
pub fn relative_rms_error(tau: &[f64], tau_hat: &[f64], dof: usize) -> Vec<f64> {
    (0..dof)
        .map(|i| {
            let (mut num, mut den) = (0.0, 0.0);
            for (t, th) in tau.iter().skip(i).step_by(dof).zip(tau_hat.iter().skip(i).step_by(dof)) {
                num += (t - th) * (t - th);
                den += t * t;
            }
            if den > 0.0 {
                (num / den).sqrt()
            } else {
                num.sqrt()
            }
        })
        .collect()
}

/// Torques predicted by `ident` along `data`'s samples.
pub fn predict(ident: &mut IdentifiedDynamics, data: &IdentData) -> Result<Vec<f64>> {
    let n = data.dof;
    let mut out = vec![0.0; data.tau.len()];
    for k in 0..data.samples() {
        let s = k * n..(k + 1) * n;
        ident.inverse_dynamics(&data.q[s.clone()], &data.qd[s.clone()], &data.qdd[s.clone()], &mut out[s])?;
    }
    Ok(out)
}

/// Options of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentOptions {
    /// ε of the friction columns' smooth sign (rad/s); default 0.02 (docs/model.md §4), 0 = sgn.
    pub sign_epsilon: f64,
    /// Use every `stride`-th sample in the least squares (default 1: all of 1 kHz).
    pub stride: usize,
}

impl Default for IdentOptions {
    fn default() -> Self {
        IdentOptions { sign_epsilon: 0.02, stride: 1 }
    }
}

/// Identify the base parameters from `data` (eqs. (30)–(32)): pivoted-QR base set, least
/// squares, δ̂ with the non-base entries at zero. `kinematics_of` supplies the arm's geometry
/// (joint placements and gravity only; its inertial parameters are not read).
pub fn identify(kinematics_of: &Model, data: &IdentData, opts: &IdentOptions) -> Result<IdentifiedModel> {
    let kin = Kinematics::from_model(kinematics_of, opts.sign_epsilon);
    let n = kin.dof();
    if data.dof != n || data.samples() == 0 {
        return Err(Error::SizeMismatch { name: "identification data dof".into(), expected: n, got: data.dof });
    }
    crate::error::check_finite("identification torques", &data.tau)?;
    let phi = stacked_regressor(&kin, data, opts.stride);
    let base = base_parameters(&phi);
    let phib = select_columns(&phi, &base);
    let rows: Vec<usize> = (0..data.samples()).step_by(opts.stride.max(1)).collect();
    let mut y = DVector::zeros(rows.len() * n);
    for (r, &k) in rows.iter().enumerate() {
        for i in 0..n {
            y[r * n + i] = data.tau[k * n + i];
        }
    }
    let svd = phib.clone().svd(true, true);
    let cond = {
        let s = &svd.singular_values;
        let (mx, mn) = s.iter().fold((0.0f64, f64::INFINITY), |(mx, mn), v| (mx.max(*v), mn.min(*v)));
        mx / mn
    };
    let beta = svd.solve(&y, 1e-300).map_err(|e| Error::InvalidParameter {
        name: "least squares".into(),
        value: e.into(),
        expected: "a full-rank base regressor".into(),
    })?;
    let mut delta = vec![0.0; kin.n_params()];
    for (b, &c) in base.iter().enumerate() {
        delta[c] = beta[b];
    }
    let names = base.iter().map(|&c| format!("joint{}.{}", c / PARAMS_PER_JOINT + 1, PARAM_NAMES[c % PARAMS_PER_JOINT])).collect();
    let mut model = IdentifiedModel {
        name: format!("{} (identified)", kinematics_of.name),
        kinematics: kin,
        parameters: delta.chunks(PARAMS_PER_JOINT).map(JointParameters::from_slice).collect(),
        base_parameters: names,
        condition_number: cond,
        fit_error: vec![],
        validation_error: vec![],
        description: format!("{} samples, stride {}", data.samples(), opts.stride),
    };
    let mut dynm = IdentifiedDynamics::new(model.clone())?;
    let fit = predict(&mut dynm, data)?;
    model.fit_error = relative_rms_error(&data.tau, &fit, n);
    Ok(model)
}

/// Validate `ident` on `data` (typically the tracking trajectory, dry): relative RMS error per
/// joint (fraction), docs/model.md §10.
pub fn validate(ident: &IdentifiedModel, data: &IdentData) -> Result<Vec<f64>> {
    let mut d = IdentifiedDynamics::new(ident.clone())?;
    let pred = predict(&mut d, data)?;
    Ok(relative_rms_error(&data.tau, &pred, data.dof))
}

/// Amplitude scale κ of the excitation trajectory used by [`paper_identification`].
///
/// docs/model.md §9 says κ = 1 (Table 2 as is). At κ = 1 the excitation reaches only 0.5 rad/s, so
/// the high-speed part of the friction law (|q̇|^δ, δ ≈ 6–9) is extrapolated on the tracking
/// trajectory (1.36 rad/s) and joints 4–5 miss the paper's validation figures (1.94 % vs
/// 1.79 %, 6.29 % vs 5.16 %). Criterion (31) prefers larger amplitudes: cond(Φ_b) falls from
/// 3.5·10³ (κ = 1) to 8.5·10² (κ = 2), peak |q̇| ≈ 1.0 rad/s, |q̈| ≈ 2.4 rad/s², still below
/// the tracking trajectory's range. We use κ = 2 (docs/reproduction.md).
pub const PAPER_EXCITATION_SCALE: f64 = 2.0;

/// The excitation trajectory of [`paper_identification`]: Table 2 × [`PAPER_EXCITATION_SCALE`],
/// q_init = q_c + [10, −10, 10, −10, 10, −10]°.
pub fn paper_identification_trajectory() -> FourierTrajectory {
    let ex = FourierTrajectory::paper_excitation();
    let k = PAPER_EXCITATION_SCALE;
    FourierTrajectory::new(ex.a.iter().map(|x| x * k).collect(), ex.b.iter().map(|x| x * k).collect(), ex.q_init.clone(), ex.base_frequency)
        .expect("scaled Table 2 is valid")
}

/// The paper's identification (§4.2): data on the excitation trajectory
/// ([`paper_identification_trajectory`], 1 kHz, 10 s, dry, 25 °C, optional seeded torque
/// noise), identification, validation on the tracking trajectory (dry, 25 °C).
pub fn paper_identification(model: &Model, noise: Option<Vec<f64>>, seed: u64) -> Result<IdentifiedModel> {
    let ex = paper_identification_trajectory();
    let tr = FourierTrajectory::paper_tracking();
    let data = generate_data(model, &ex, &DataOptions { torque_noise: noise.clone(), seed, ..Default::default() })?;
    let mut m = identify(model, &data, &IdentOptions::default())?;
    let val = generate_data(model, &tr, &DataOptions { seed: seed.wrapping_add(1), ..Default::default() })?;
    m.validation_error = validate(&m, &val)?;
    m.description = format!(
        "paper identification: excitation trajectory (Table 2, κ = 2), 10 s at 1 kHz, dry, 25 °C, torque noise σ = {} N·m (seed {seed}); validated on the tracking trajectory (κ = 2.5), dry, 25 °C",
        noise.map(|v| format!("{v:?}")).unwrap_or_else(|| "none".into())
    );
    Ok(m)
}

#[cfg(test)]
mod tests;
