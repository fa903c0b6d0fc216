//! Bindings of `uwarm_core::ident` (identification) and `uwarm_core::control` (reference
//! controllers and the fast episode path). Conversion only; the algorithms live in the core.

use crate::convert::{self, matrix, to_2d, vec_n, PathArg, Text};
use crate::errors::{invalid, to_py};
use crate::{ArmModel, FourierTrajectory};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;
use uwarm_core::control as ctl;
use uwarm_core::ident;
use uwarm_core::{self as core};

/// An identified dynamic model (paper §4.2, docs/model.md §10): the arm's kinematics and the
/// identified parameter vector δ̂ (14 per joint, non-base entries zero). Evaluates inverse
/// dynamics τ̂ = H δ̂ and the mass matrix like an `ArmModel`. Readable TOML on disk.
#[pyclass(module = "underwater_arm._core")]
#[derive(Clone)]
pub struct IdentifiedModel {
    pub(crate) inner: ident::IdentifiedDynamics,
}

impl IdentifiedModel {
    fn wrap(m: ident::IdentifiedModel) -> PyResult<Self> {
        Ok(IdentifiedModel { inner: ident::IdentifiedDynamics::new(m).map_err(to_py)? })
    }
}

#[pymethods]
impl IdentifiedModel {
    /// Load from a TOML file.
    #[staticmethod]
    fn load(path: PathArg) -> PyResult<Self> {
        Self::wrap(ident::IdentifiedModel::load(&path.0).map_err(to_py)?)
    }
    /// Parse TOML text.
    #[staticmethod]
    #[pyo3(signature = (text, name = Text("<string>".into())), text_signature = "(text, name='<string>')")]
    fn from_toml_string(text: Text, name: Text) -> PyResult<Self> {
        Self::wrap(ident::IdentifiedModel::from_toml_str(&text.0, &name.0).map_err(to_py)?)
    }
    /// Save as TOML (atomically: temporary file, then rename).
    fn save(&self, path: PathArg) -> PyResult<()> {
        self.inner.model.save(&path.0).map_err(to_py)
    }
    /// The TOML text.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.model.to_toml().map_err(to_py)
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    /// Name.
    #[getter]
    fn name(&self) -> String {
        self.inner.model.name.clone()
    }
    /// δ̂ as a (dof × 14) array, columns in `PARAMETER_NAMES` order.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.inner.model.delta();
        to_2d(py, &d, self.inner.dof(), ident::PARAMS_PER_JOINT)
    }
    /// Base parameters ("joint<i>.<name>"), in pivot order.
    #[getter]
    fn base_parameters(&self) -> Vec<String> {
        self.inner.model.base_parameters.clone()
    }
    /// cond(Φ_b) of the identification data.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.model.condition_number
    }
    /// Relative RMS error per joint on the identification data (fraction).
    #[getter]
    fn fit_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.model.fit_error)
    }
    /// Relative RMS error per joint on the validation trajectory (fraction; empty if none).
    #[getter]
    fn validation_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.model.validation_error)
    }
    /// Free-text description of the data used.
    #[getter]
    fn description(&self) -> String {
        self.inner.model.description.clone()
    }
    /// τ̂ = H(q, q̇, q̈) δ̂ (N·m).
    fn inverse_dynamics<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, qdd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.dof();
        let (q, v, a) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?, vec_n(qdd, "qdd", n)?);
        let mut out = vec![0.0; n];
        self.inner.inverse_dynamics(&q, &v, &a, &mut out).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, out))
    }
    /// ĥ(q, q̇) = H(q, q̇, 0) δ̂: Coriolis, gravity, friction (N·m).
    fn nonlinear_effects<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.dof();
        let (q, v) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?);
        let mut out = vec![0.0; n];
        self.inner.nonlinear_effects(&q, &v, &mut out).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, out))
    }
    /// M̂(q) (dof × dof, kg·m²): column i = H(q, 0, e_i) δ̂ − H(q, 0, 0) δ̂.
    fn mass_matrix<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.dof();
        let q = vec_n(q, "q", n)?;
        let mut out = vec![0.0; n * n];
        self.inner.mass_matrix(&q, &mut out).map_err(to_py)?;
        to_2d(py, &out, n, n)
    }
    fn __repr__(&self) -> String {
        format!("IdentifiedModel(name={:?}, base_parameters={})", self.inner.model.name, self.inner.model.base_parameters.len())
    }
}

fn data_from(q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>, qdd: &Bound<'_, PyAny>, tau: &Bound<'_, PyAny>, n: usize) -> PyResult<ident::IdentData> {
    let mut out = ident::IdentData { dof: n, q: vec![], qd: vec![], qdd: vec![], tau: vec![] };
    let mut rows = None;
    for (name, obj, slot) in [("q", q, 0), ("qd", qd, 1), ("qdd", qdd, 2), ("tau", tau, 3)] {
        let (v, r, c) = matrix(obj, name)?;
        if c != n {
            return Err(to_py(core::Error::SizeMismatch { name: format!("{name} columns"), expected: n, got: c }));
        }
        if *rows.get_or_insert(r) != r {
            return Err(to_py(core::Error::SizeMismatch { name: format!("{name} rows"), expected: rows.unwrap_or(0), got: r }));
        }
        match slot {
            0 => out.q = v.into_vec(),
            1 => out.qd = v.into_vec(),
            2 => out.qdd = v.into_vec(),
            _ => out.tau = v.into_vec(),
        }
    }
    Ok(out)
}

fn data_dict<'py>(py: Python<'py>, d: &ident::IdentData) -> PyResult<Bound<'py, PyDict>> {
    let r = d.samples();
    let out = PyDict::new(py);
    out.set_item("q", to_2d(py, &d.q, r, d.dof)?)?;
    out.set_item("qd", to_2d(py, &d.qd, r, d.dof)?)?;
    out.set_item("qdd", to_2d(py, &d.qdd, r, d.dof)?)?;
    out.set_item("tau", to_2d(py, &d.tau, r, d.dof)?)?;
    Ok(out)
}

/// Regressor H(q, q̇, q̈) (dof × 14·dof) of eqs. (27)–(28) for `model`'s kinematics.
#[pyfunction]
#[pyo3(signature = (model, q, qd, qdd, sign_epsilon = 0.02))]
fn regressor<'py>(py: Python<'py>, model: &ArmModel, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, qdd: &Bound<'py, PyAny>, #[pyo3(from_py_with = convert::real)] sign_epsilon: f64) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = model.model.dof();
    let (q, v, a) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?, vec_n(qdd, "qdd", n)?);
    if !(sign_epsilon >= 0.0 && sign_epsilon.is_finite()) {
        return Err(invalid("sign_epsilon", sign_epsilon.to_string(), "a finite ε ≥ 0 rad/s"));
    }
    let kin = ident::Kinematics::from_model(&model.model, sign_epsilon);
    let mut ws = ident::RegressorWorkspace::new(&kin);
    let h = ws.regressor(&kin, &q, &v, &a);
    let mut rows = vec![0.0; n * kin.n_params()];
    for r in 0..n {
        for c in 0..kin.n_params() {
            rows[r * kin.n_params() + c] = h[(r, c)];
        }
    }
    to_2d(py, &rows, n, kin.n_params())
}

/// The true parameter vector δ (14·dof) of `model`'s rigid bodies and rotors (friction 0).
#[pyfunction]
fn true_parameters<'py>(py: Python<'py>, model: &ArmModel) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, ident::true_parameters(&model.model, None))
}

/// Identification data on `trajectory` from `model`'s dry inverse dynamics (docs/model.md §10):
/// dict of (samples × dof) arrays "q", "qd", "qdd", "tau".
#[pyfunction]
#[pyo3(signature = (model, trajectory, *, duration = 10.0, sample_period = 0.001, temperature = 25.0, torque_noise = None, seed = 0))]
#[allow(clippy::too_many_arguments)]
fn generate_identification_data<'py>(
    py: Python<'py>,
    model: &ArmModel,
    trajectory: &FourierTrajectory,
    #[pyo3(from_py_with = convert::real)] duration: f64,
    #[pyo3(from_py_with = convert::real)] sample_period: f64,
    #[pyo3(from_py_with = convert::real)] temperature: f64,
    torque_noise: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = convert::seed)] seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let noise = match torque_noise {
        Some(o) => Some(vec_n(o, "torque_noise", model.model.dof())?),
        None => None,
    };
    let opts = ident::DataOptions { duration, sample_period, temperature, torque_noise: noise, seed };
    let m = model.model.clone();
    let t = trajectory.inner.clone();
    let d = py.detach(|| ident::generate_data(&m, &t, &opts)).map_err(to_py)?;
    data_dict(py, &d)
}

/// Identify base parameters from data (arrays samples × dof); `model` supplies the kinematics
/// only. Returns an `IdentifiedModel` (validation_error empty).
#[pyfunction]
#[pyo3(signature = (model, q, qd, qdd, tau, *, sign_epsilon = 0.02, stride = 1))]
#[allow(clippy::too_many_arguments)]
fn identify(py: Python<'_>, model: &ArmModel, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>, qdd: &Bound<'_, PyAny>, tau: &Bound<'_, PyAny>, #[pyo3(from_py_with = convert::real)] sign_epsilon: f64, #[pyo3(from_py_with = convert::count)] stride: usize) -> PyResult<IdentifiedModel> {
    let d = data_from(q, qd, qdd, tau, model.model.dof())?;
    check_regressor_size(&d, stride)?;
    if !(sign_epsilon >= 0.0 && sign_epsilon.is_finite()) {
        return Err(invalid("sign_epsilon", sign_epsilon.to_string(), "a finite ε ≥ 0 rad/s"));
    }
    let m = model.model.clone();
    let r = py.detach(|| ident::identify(&m, &d, &ident::IdentOptions { sign_epsilon, stride })).map_err(to_py)?;
    IdentifiedModel::wrap(r)
}

/// The stacked regressor (samples/stride · dof × 14·dof floats) must fit the allocation limit.
fn check_regressor_size(d: &ident::IdentData, stride: usize) -> PyResult<()> {
    let rows = d.samples().div_ceil(stride.max(1)) * d.dof;
    let bytes = rows as f64 * (14 * d.dof) as f64 * 8.0;
    core::error::check_allocation("q (samples)", d.samples() as f64, bytes).map_err(to_py)
}

/// Relative RMS error per joint of `identified` on data (arrays samples × dof).
#[pyfunction]
fn validate<'py>(py: Python<'py>, identified: &IdentifiedModel, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, qdd: &Bound<'py, PyAny>, tau: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let d = data_from(q, qd, qdd, tau, identified.inner.dof())?;
    let v = ident::validate(&identified.inner.model, &d).map_err(to_py)?;
    Ok(PyArray1::from_vec(py, v))
}

/// Base-parameter indices (into the 14·dof vector) of the stacked regressor of the data.
#[pyfunction]
#[pyo3(signature = (model, q, qd, qdd, *, sign_epsilon = 0.02))]
fn base_parameter_indices(model: &ArmModel, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>, qdd: &Bound<'_, PyAny>, #[pyo3(from_py_with = convert::real)] sign_epsilon: f64) -> PyResult<Vec<usize>> {
    if !(sign_epsilon >= 0.0 && sign_epsilon.is_finite()) {
        return Err(invalid("sign_epsilon", sign_epsilon.to_string(), "a finite ε ≥ 0 rad/s"));
    }
    let n = model.model.dof();
    let d = data_from(q, qd, qdd, qdd, n)?;
    check_regressor_size(&d, 1)?;
    let kin = ident::Kinematics::from_model(&model.model, sign_epsilon);
    Ok(ident::base_parameters(&ident::stacked_regressor(&kin, &d, 1)))
}

/// The paper's identification (§4.2): excitation data (Table 2 × κ = 2, 10 s, 1 kHz, dry,
/// 25 °C, optional torque noise σ per joint, seeded), least squares, validation on the
/// tracking trajectory.
#[pyfunction]
#[pyo3(signature = (model = None, *, torque_noise = None, seed = 0))]
fn paper_identification(py: Python<'_>, model: Option<&ArmModel>, torque_noise: Option<&Bound<'_, PyAny>>, #[pyo3(from_py_with = convert::seed)] seed: u64) -> PyResult<IdentifiedModel> {
    let m: Arc<core::Model> = match model {
        Some(m) => m.model.clone(),
        None => Arc::new(core::paper_model()),
    };
    let noise = match torque_noise {
        Some(o) => Some(vec_n(o, "torque_noise", m.dof())?),
        None => None,
    };
    let r = py.detach(|| ident::paper_identification(&m, noise, seed)).map_err(to_py)?;
    IdentifiedModel::wrap(r)
}

/// The excitation trajectory of `paper_identification` (Table 2 × κ = 2).
#[pyfunction]
fn paper_identification_trajectory() -> FourierTrajectory {
    FourierTrajectory { inner: ident::paper_identification_trajectory() }
}

/// Excitation optimisation (31) by a seeded GA: returns (trajectory, cost, initial_cost,
/// history). `progress(generation, best_cost)` is called each generation; a falsy return stops.
#[pyfunction]
#[pyo3(signature = (model, start, *, population = 24, generations = 15, coefficient_bound = None, samples = 200,
    position_excursion = None, velocity_limit = 1.0, acceleration_limit = 2.5, seed = 0, progress = None))]
#[allow(clippy::too_many_arguments)]
fn optimise_excitation(
    py: Python<'_>,
    model: &ArmModel,
    start: &FourierTrajectory,
    population: usize,
    generations: usize,
    coefficient_bound: Option<f64>,
    samples: usize,
    position_excursion: Option<f64>,
    velocity_limit: f64,
    acceleration_limit: f64,
    seed: u64,
    progress: Option<Py<PyAny>>,
) -> PyResult<(FourierTrajectory, f64, f64, Vec<f64>)> {
    let def = ident::excitation::ExcitationOptions::default();
    let opts = ident::excitation::ExcitationOptions {
        population,
        generations,
        coefficient_bound: coefficient_bound.unwrap_or(def.coefficient_bound),
        samples,
        position_excursion: position_excursion.unwrap_or(def.position_excursion),
        velocity_limit,
        acceleration_limit,
        seed,
    };
    let kin = ident::Kinematics::from_model(&model.model, 0.02);
    let mut err: Option<PyErr> = None;
    let r = ident::excitation::optimise_excitation(&kin, &start.inner, &opts, |g, c| match &progress {
        None => true,
        Some(f) => match f.call1(py, (g, c)).and_then(|v| v.is_truthy(py)) {
            Ok(b) => b,
            Err(e) => {
                err = Some(e);
                false
            }
        },
    })
    .map_err(to_py)?;
    if let Some(e) = err {
        return Err(e);
    }
    Ok((FourierTrajectory { inner: r.trajectory }, r.cost, r.initial_cost, r.history))
}

/// A random tracking trajectory (scenario stream of `seed`), peak speed ≤ `max_speed` rad/s.
#[pyfunction]
#[pyo3(signature = (seed, max_speed = 1.4))]
fn random_tracking_trajectory(seed: u64, max_speed: f64) -> PyResult<FourierTrajectory> {
    if !(max_speed > 0.0 && max_speed.is_finite()) {
        return Err(invalid("max_speed", max_speed.to_string(), "a finite speed > 0 rad/s"));
    }
    Ok(FourierTrajectory { inner: uwarm_envs::random_tracking_trajectory(seed, max_speed) })
}

/// A reference controller on the environment's observation (docs/model.md §11): "pid" (P1),
/// "rbf_smc" (P2) or "model_compensated_rbf_smc" (P3, needs `identified_model`). Gains from
/// TOML text (missing keys take the documented defaults). Keeps one internal state per
/// batch row; a change of batch size resets them.
#[pyclass(module = "underwater_arm._core")]
pub struct Controller {
    template: Box<dyn ctl::Controller>,
    instances: Vec<Box<dyn ctl::Controller>>,
    gains_toml: String,
}

fn build(kind: &str, gains: Option<&str>, model: Option<&IdentifiedModel>) -> PyResult<(Box<dyn ctl::Controller>, String)> {
    let file = "<gains>";
    match kind {
        "pid" => {
            let g = match gains {
                Some(t) => ctl::PidGains::from_toml_str(t, file).map_err(to_py)?,
                None => ctl::PidGains::paper(),
            };
            let text = g.to_toml_string();
            Ok((Box::new(ctl::Pid::new(g).map_err(to_py)?), text))
        }
        "rbf_smc" | "model_compensated_rbf_smc" => {
            let g = match gains {
                Some(t) => ctl::SmcGains::from_toml_str_kind(t, file, kind).map_err(to_py)?.0,
                None => ctl::SmcGains::paper(),
            };
            let text = g.to_toml_string();
            if kind == "rbf_smc" {
                Ok((Box::new(ctl::RbfSmc::new(g).map_err(to_py)?), text))
            } else {
                let m = model.ok_or_else(|| invalid("identified_model", "None".into(), "an IdentifiedModel for model_compensated_rbf_smc"))?;
                Ok((Box::new(ctl::ModelCompensatedRbfSmc::new(g, m.inner.clone()).map_err(to_py)?), text))
            }
        }
        other => Err(invalid("kind", format!("{other:?}"), "\"pid\", \"rbf_smc\" or \"model_compensated_rbf_smc\"")),
    }
}

/// The seeds and the env of a fast-path `run_episodes` call: `_Env(model, **kwargs)` without the
/// (opt-in) hydrodynamic info, which the episode records do not use.
pub(crate) fn fast_path_env<'py>(
    seeds: &Bound<'py, PyAny>,
    model: &Bound<'py, ArmModel>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Vec<u64>, uwarm_envs::Env)> {
    let seeds = crate::env::seed_list(seeds, "seeds")?;
    let mut env = crate::env::make_env(model, kwargs)?;
    env.compute_hydrodynamics = false;
    Ok((seeds, env))
}

pub(crate) fn episode_dict<'py>(py: Python<'py>, e: &uwarm_envs::Episode, keep: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let m = &e.metrics;
    d.set_item("steps", e.steps)?;
    d.set_item("diverged", e.diverged.clone())?;
    d.set_item("terminated", e.terminated)?;
    d.set_item("truncated", e.truncated)?;
    d.set_item("rms_error", m.rms_error)?;
    d.set_item("max_error", m.max_error)?;
    d.set_item("rms_error_joint", PyArray1::from_slice(py, &m.rms_error_joint))?;
    d.set_item("max_error_joint", PyArray1::from_slice(py, &m.max_error_joint))?;
    d.set_item("chattering", PyArray1::from_slice(py, &m.chattering))?;
    d.set_item("rms_torque", PyArray1::from_slice(py, &m.rms_torque))?;
    d.set_item("saturation_fraction", m.saturation_fraction)?;
    d.set_item("max_weight", e.max_weight)?;
    if keep {
        d.set_item("errors", to_2d(py, &e.errors, e.steps, e.dof)?)?;
        d.set_item("torques", to_2d(py, &e.torques, e.steps, e.dof)?)?;
        d.set_item("actions", to_2d(py, &e.actions, e.steps, e.dof)?)?;
    }
    Ok(d)
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (kind, gains_toml = None, identified_model = None))]
    fn new(kind: &str, gains_toml: Option<&str>, identified_model: Option<PyRef<'_, IdentifiedModel>>) -> PyResult<Self> {
        let (template, text) = build(kind, gains_toml, identified_model.as_deref())?;
        Ok(Controller { instances: vec![template.clone()], template, gains_toml: text })
    }
    /// "pid", "rbf_smc" or "model_compensated_rbf_smc".
    #[getter]
    fn kind(&self) -> &'static str {
        self.template.name()
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.template.dof()
    }
    /// The effective gains as TOML text.
    #[getter]
    fn gains_toml(&self) -> String {
        self.gains_toml.clone()
    }
    /// Reset every internal state (all batch rows).
    fn reset(&mut self) {
        for c in self.instances.iter_mut() {
            c.reset();
        }
    }
    /// Number of internal states (the last batch size).
    #[getter]
    fn batch_size(&self) -> usize {
        self.instances.len()
    }
    /// Largest adaptive-weight magnitude over the internal states.
    #[getter]
    fn weight_norm(&self) -> f64 {
        self.instances.iter().map(|c| c.weight_norm()).fold(0.0, f64::max)
    }
    /// Actions for a batch of observations (N × ≥7n); `episode_start` (N bools) resets rows
    /// first. A batch size different from the last one resets all states.
    #[pyo3(signature = (obs, episode_start = None))]
    fn act_batch<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>, episode_start: Option<Vec<bool>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (v, rows, cols) = matrix(obs, "obs")?;
        let n = self.template.dof();
        if cols < 7 * n {
            return Err(to_py(core::Error::SizeMismatch { name: "obs columns".into(), expected: 7 * n, got: cols }));
        }
        if self.instances.len() != rows {
            self.instances = (0..rows).map(|_| self.template.clone()).collect();
            for c in self.instances.iter_mut() {
                c.reset();
            }
        }
        if let Some(s) = &episode_start {
            if s.len() != rows {
                return Err(to_py(core::Error::SizeMismatch { name: "episode_start".into(), expected: rows, got: s.len() }));
            }
            for (c, &st) in self.instances.iter_mut().zip(s) {
                if st {
                    c.reset();
                }
            }
        }
        let mut out = vec![0.0; rows * n];
        for r in 0..rows {
            self.instances[r].act(&v[r * cols..(r + 1) * cols], &mut out[r * n..(r + 1) * n]).map_err(to_py)?;
        }
        to_2d(py, &out, rows, n)
    }
    /// Action for one observation (≥ 7n entries, 1-D); uses a single internal state.
    fn act<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = convert::to_vec(obs, "obs")?;
        let n = self.template.dof();
        if self.instances.len() != 1 {
            self.instances = vec![self.template.clone()];
            self.instances[0].reset();
        }
        let mut out = vec![0.0; n];
        self.instances[0].act(&v, &mut out).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, out))
    }
    /// Run whole episodes in Rust on the env's engine (GIL released, one fresh controller and
    /// env per seed, parallel over seeds, results identical to sequential runs): exactly the
    /// Gymnasium loop over `_Env(model, **kwargs)` (every scenario keyword of the env), until
    /// it terminates or truncates. Returns a list of dicts of metrics (and per-step "errors",
    /// "torques", "actions" if `record`).
    #[pyo3(signature = (seeds, model, *, record = true, **kwargs))]
    fn run_episodes<'py>(
        &self,
        py: Python<'py>,
        seeds: &Bound<'py, PyAny>,
        model: &Bound<'py, ArmModel>,
        record: bool,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let (seeds, env) = fast_path_env(seeds, model, kwargs)?;
        let template = &self.template;
        let res = py.detach(|| uwarm_envs::run_episodes(&**template, &env, &seeds)).map_err(to_py)?;
        let out = PyList::empty(py);
        for e in &res {
            out.append(episode_dict(py, e, record)?)?;
        }
        Ok(out)
    }
    fn __repr__(&self) -> String {
        format!("Controller(kind={:?}, dof={})", self.template.name(), self.template.dof())
    }
}

/// Register the identification and control bindings in `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<IdentifiedModel>()?;
    m.add_class::<Controller>()?;
    m.add_function(wrap_pyfunction!(regressor, m)?)?;
    m.add_function(wrap_pyfunction!(true_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(generate_identification_data, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(base_parameter_indices, m)?)?;
    m.add_function(wrap_pyfunction!(paper_identification, m)?)?;
    m.add_function(wrap_pyfunction!(paper_identification_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(optimise_excitation, m)?)?;
    m.add_function(wrap_pyfunction!(random_tracking_trajectory, m)?)?;
    m.add("PARAMETER_NAMES", ident::PARAM_NAMES.to_vec())?;
    Ok(())
}
