//! Bindings of the model-based controllers (`uwarm_core::control::{computed_torque, mpc}`) and
//! of the identified model's exact derivatives (`uwarm_core::ident::derivatives`). Conversion
//! only; the algorithms live in the core.

use crate::control::IdentifiedModel;
use crate::convert::{self, matrix, to_2d, vec_n};
use crate::errors::{invalid, to_py};
use crate::ArmModel;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use uwarm_core::control::computed_torque::{ComputedTorque, ComputedTorqueGains, SolveTime};
use uwarm_core::control::mpc::{Mpc, MpcGains};
use uwarm_core::control as ctl;
use uwarm_core::ident::derivatives::DynamicsDerivatives;
use uwarm_core::{self as core};

fn mat<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = m.shape();
    let v: Vec<f64> = (0..r).flat_map(|i| (0..c).map(move |j| (i, j))).map(|(i, j)| m[(i, j)]).collect();
    convert::vec_2d(py, v, r, c)
}

#[derive(Clone)]
enum Mb {
    Ct(ComputedTorque),
    Mpc(Box<Mpc>),
}

impl Mb {
    fn ctrl(&mut self) -> &mut dyn ctl::Controller {
        match self {
            Mb::Ct(c) => c,
            Mb::Mpc(c) => c.as_mut(),
        }
    }
    fn get(&self) -> &dyn ctl::Controller {
        match self {
            Mb::Ct(c) => c,
            Mb::Mpc(c) => c.as_ref(),
        }
    }
    fn solve_time(&self) -> SolveTime {
        match self {
            Mb::Ct(c) => c.solve_time,
            Mb::Mpc(c) => c.solve_time,
        }
    }
    fn clear_solve_time(&mut self) {
        match self {
            Mb::Ct(c) => c.clear_solve_time(),
            Mb::Mpc(c) => c.clear_solve_time(),
        }
    }
}

fn build(kind: &str, gains: Option<&str>, model: Option<&IdentifiedModel>) -> PyResult<(Mb, String)> {
    let file = "<gains>";
    let m = || model.map(|m| m.inner.clone()).ok_or_else(|| invalid("identified_model", "None".into(), "an IdentifiedModel (computed_torque and mpc use an identified model only)"));
    match kind {
        "computed_torque" => {
            let g = match gains {
                Some(t) => ComputedTorqueGains::from_toml_str(t, file).map_err(to_py)?.0,
                None => ComputedTorqueGains::paper(),
            };
            let text = g.to_toml_string();
            Ok((Mb::Ct(ComputedTorque::new(g, m()?).map_err(to_py)?), text))
        }
        "mpc" => {
            let g = match gains {
                Some(t) => MpcGains::from_toml_str(t, file).map_err(to_py)?.0,
                None => MpcGains::paper(),
            };
            let text = g.to_toml_string();
            Ok((Mb::Mpc(Box::new(Mpc::new(g, m()?).map_err(to_py)?)), text))
        }
        other => Err(invalid("kind", format!("{other:?}"), "\"computed_torque\" or \"mpc\"")),
    }
}

fn solve_time_dict<'py>(py: Python<'py>, s: &SolveTime) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("steps", s.steps)?;
    d.set_item("mean_s", s.mean())?;
    d.set_item("max_s", s.max)?;
    d.set_item("p99_s", s.quantile(0.99))?;
    d.set_item("p999_s", s.quantile(0.999))?;
    Ok(d)
}

/// The fast path's episode dict of `Controller.run_episodes`, plus "solve_time".
fn episode_dict<'py>(py: Python<'py>, e: &uwarm_envs::Episode, st: &SolveTime, keep: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = crate::control::episode_dict(py, e, keep)?;
    d.set_item("solve_time", solve_time_dict(py, st)?)?;
    Ok(d)
}

/// A model-based controller on the environment's observation: "computed_torque" or "mpc"
/// (both on an identified model only). Same interface as `Controller`, plus the wall-clock
/// solve time per control step (`solve_time`, a diagnostic that never changes an action).
#[pyclass(module = "underwater_arm._core")]
pub struct ModelBasedController {
    template: Mb,
    instances: Vec<Mb>,
    gains_toml: String,
}

#[pymethods]
impl ModelBasedController {
    #[new]
    #[pyo3(signature = (kind, gains_toml = None, identified_model = None))]
    fn new(kind: &str, gains_toml: Option<&str>, identified_model: Option<PyRef<'_, IdentifiedModel>>) -> PyResult<Self> {
        let (template, text) = build(kind, gains_toml, identified_model.as_deref())?;
        Ok(ModelBasedController { instances: vec![template.clone()], template, gains_toml: text })
    }
    /// "computed_torque" or "mpc".
    #[getter]
    fn kind(&self) -> &'static str {
        self.template.get().name()
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.template.get().dof()
    }
    /// The effective gains as TOML text.
    #[getter]
    fn gains_toml(&self) -> String {
        self.gains_toml.clone()
    }
    /// Reset every internal state (all batch rows); the solve-time record is kept.
    fn reset(&mut self) {
        for c in self.instances.iter_mut() {
            c.ctrl().reset();
        }
    }
    /// Number of internal states (the last batch size).
    #[getter]
    fn batch_size(&self) -> usize {
        self.instances.len()
    }
    /// 0 (no adaptive weights).
    #[getter]
    fn weight_norm(&self) -> f64 {
        0.0
    }
    /// Solve time per control step over every `act` since construction or
    /// `clear_solve_time()`, all batch rows: {"steps", "mean_s", "max_s", "p99_s", "p999_s"}
    /// (seconds; the quantiles from a histogram of 8 bins per octave, at most 9 % high).
    #[getter]
    fn solve_time<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut s = SolveTime::default();
        for c in &self.instances {
            s.merge(&c.solve_time());
        }
        solve_time_dict(py, &s)
    }
    /// Clear the solve-time record.
    fn clear_solve_time(&mut self) {
        for c in self.instances.iter_mut() {
            c.clear_solve_time();
        }
    }
    /// Actions for a batch of observations (N × ≥7n); `episode_start` (N bools) resets rows
    /// first. A batch size different from the last one resets all states.
    #[pyo3(signature = (obs, episode_start = None))]
    fn act_batch<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>, episode_start: Option<Vec<bool>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (v, rows, cols) = matrix(obs, "obs")?;
        let n = self.template.get().dof();
        if cols < 7 * n {
            return Err(to_py(core::Error::SizeMismatch { name: "obs columns".into(), expected: 7 * n, got: cols }));
        }
        if self.instances.len() != rows {
            self.instances = (0..rows).map(|_| self.template.clone()).collect();
            for c in self.instances.iter_mut() {
                c.ctrl().reset();
            }
        }
        if let Some(s) = &episode_start {
            if s.len() != rows {
                return Err(to_py(core::Error::SizeMismatch { name: "episode_start".into(), expected: rows, got: s.len() }));
            }
            for (c, &st) in self.instances.iter_mut().zip(s) {
                if st {
                    c.ctrl().reset();
                }
            }
        }
        let mut out = vec![0.0; rows * n];
        for r in 0..rows {
            self.instances[r].ctrl().act(&v[r * cols..(r + 1) * cols], &mut out[r * n..(r + 1) * n]).map_err(to_py)?;
        }
        to_2d(py, &out, rows, n)
    }
    /// Action for one observation (≥ 7n entries, 1-D); uses a single internal state.
    fn act<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = convert::to_vec(obs, "obs")?;
        let n = self.template.get().dof();
        if self.instances.len() != 1 {
            self.instances = vec![self.template.clone()];
            self.instances[0].ctrl().reset();
        }
        let mut out = vec![0.0; n];
        self.instances[0].ctrl().act(&v, &mut out).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, out))
    }
    /// Run whole episodes in Rust on the env's engine, like `Controller.run_episodes` (every
    /// scenario keyword of the env; GIL released, one fresh controller and env per seed,
    /// parallel over seeds, results identical to sequential runs); each dict also has
    /// "solve_time" {"steps", "mean_s", "max_s", "p99_s", "p999_s"}.
    #[pyo3(signature = (seeds, model, *, record = true, **kwargs))]
    fn run_episodes<'py>(
        &self,
        py: Python<'py>,
        seeds: &Bound<'py, PyAny>,
        model: &Bound<'py, ArmModel>,
        record: bool,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let (seeds, env) = crate::control::fast_path_env(seeds, model, kwargs)?;
        let template = &self.template;
        let res: Vec<core::Result<(uwarm_envs::Episode, SolveTime)>> = py.detach(|| {
            seeds
                .par_iter()
                .map(|&s| {
                    let mut c = template.clone();
                    c.clear_solve_time();
                    let mut e = env.clone();
                    let ep = uwarm_envs::run_episode(c.ctrl(), &mut e, s)?;
                    Ok((ep, c.solve_time()))
                })
                .collect()
        });
        let out = PyList::empty(py);
        for r in res {
            let (e, st) = r.map_err(to_py)?;
            out.append(episode_dict(py, &e, &st, record)?)?;
        }
        Ok(out)
    }
    fn __repr__(&self) -> String {
        format!("ModelBasedController(kind={:?}, dof={})", self.template.get().name(), self.template.get().dof())
    }
}

fn deriv(m: &IdentifiedModel) -> PyResult<DynamicsDerivatives> {
    DynamicsDerivatives::from_dynamics(&m.inner).map_err(to_py)
}

/// q̈ = M̂⁻¹(q)(τ − ĥ(q, q̇)) of an identified model (rad/s²).
#[pyfunction]
fn identified_forward_dynamics<'py>(py: Python<'py>, model: &IdentifiedModel, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, tau: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let n = model.inner.dof();
    let (q, v, t) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?, vec_n(tau, "tau", n)?);
    let mut out = vec![0.0; n];
    deriv(model)?.forward_dynamics(&q, &v, &t, &mut out).map_err(to_py)?;
    Ok(PyArray1::from_vec(py, out))
}

/// Exact (∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ) of an identified model's forward dynamics, each (n, n).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn identified_forward_dynamics_derivatives<'py>(
    py: Python<'py>,
    model: &IdentifiedModel,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let n = model.inner.dof();
    let (q, v, t) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?, vec_n(tau, "tau", n)?);
    let r = deriv(model)?.forward_dynamics_derivatives(&q, &v, &t).map_err(to_py)?;
    Ok((mat(py, &r.d_q)?, mat(py, &r.d_qd)?, mat(py, &r.d_tau)?))
}

/// Exact (∂τ̂/∂q, ∂τ̂/∂q̇, ∂τ̂/∂q̈ = M̂) of an identified model's inverse dynamics, each (n, n).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn identified_inverse_dynamics_derivatives<'py>(
    py: Python<'py>,
    model: &IdentifiedModel,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    qdd: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let n = model.inner.dof();
    let (q, v, a) = (vec_n(q, "q", n)?, vec_n(qd, "qd", n)?, vec_n(qdd, "qdd", n)?);
    let mut d = deriv(model)?;
    let (mut jq, mut jv) = (nalgebra::DMatrix::zeros(n, n), nalgebra::DMatrix::zeros(n, n));
    d.inverse_dynamics_derivatives(&q, &v, &a, &mut jq, &mut jv).map_err(to_py)?;
    let mut m = vec![0.0; n * n];
    d.dynamics.mass_matrix(&q, &mut m).map_err(to_py)?;
    Ok((mat(py, &jq)?, mat(py, &jv)?, to_2d(py, &m, n, n)?))
}

/// Register the model-based bindings in `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ModelBasedController>()?;
    m.add_function(wrap_pyfunction!(identified_forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(identified_forward_dynamics_derivatives, m)?)?;
    m.add_function(wrap_pyfunction!(identified_inverse_dynamics_derivatives, m)?)?;
    Ok(())
}
