//! Python bindings of the underwater-arm simulator (`underwater_arm._core`). Thin by design:
//! argument conversion, error conversion and GIL release; the physics lives in `uwarm-core`.

mod batch;
mod control;
mod convert;
mod deriv;
mod env;
mod errors;
mod model_based;

use convert::{read_into, to_2d, vec_2d, vec_n, Buf, Flag, PathArg, Real, Text, Vec3};
use errors::{invalid, to_py};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};
use uwarm_core::pack::Query;
use uwarm_core::{self as core, Data, Effects, Model};

/// (q_d, q̇_d, q̈_d) as numpy arrays.
type Reference<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// (q, q̇) trajectories (steps × dof).
type Trajectories<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn buf() -> Buf {
    [0.0; core::model::MAX_DOF]
}

/// An immutable arm model (kinematics, inertia, rotor inertia, friction, hydrodynamics,
/// limits). Shared, never copied, by the simulators and environments built on it.
#[pyclass(frozen, module = "underwater_arm._core")]
pub struct ArmModel {
    pub(crate) model: Arc<Model>,
    data: Mutex<Data>,
}

impl ArmModel {
    pub(crate) fn wrap(model: Model) -> Self {
        let data = Mutex::new(Data::new(&model));
        ArmModel { model: Arc::new(model), data }
    }
    fn data(&self) -> std::sync::MutexGuard<'_, Data> {
        self.data.lock().unwrap_or_else(|p| p.into_inner())
    }
    /// A temperature (°C) inside the model's valid friction range (docs/model.md §4).
    fn temp(&self, t: f64) -> PyResult<f64> {
        self.model.check_temperature("temperature", t).map_err(to_py)?;
        Ok(t)
    }
}

/// Refuse a non-finite result of a single call (inputs too large for finite arithmetic).
fn finite_result(what: &str, x: &[f64]) -> PyResult<()> {
    core::error::check_result(what, x).map_err(to_py)
}

/// A (rows × width) row-major buffer as a numpy array of shape `shape`.
fn shaped<'py>(py: Python<'py>, v: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(numpy::PyArrayMethods::reshape(&PyArray1::from_vec(py, v), shape.to_vec())?.into_any())
}

fn breakdown_dict<'py>(py: Python<'py>, b: &core::Breakdown) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("rigid_body", PyArray1::from_slice(py, b.rigid_body.as_slice()))?;
    d.set_item("rotor", PyArray1::from_slice(py, b.rotor.as_slice()))?;
    d.set_item("friction", PyArray1::from_slice(py, b.friction.as_slice()))?;
    d.set_item("drag", PyArray1::from_slice(py, b.drag.as_slice()))?;
    d.set_item("added_mass", PyArray1::from_slice(py, b.added_mass.as_slice()))?;
    d.set_item("buoyancy", PyArray1::from_slice(py, b.buoyancy.as_slice()))?;
    Ok(d)
}

/// The keys of a torque breakdown, in `breakdown_parts` order.
const BREAKDOWN_KEYS: [&str; 6] = ["rigid_body", "rotor", "friction", "drag", "added_mass", "buoyancy"];

fn breakdown_parts(b: &core::Breakdown) -> [&[f64]; 6] {
    [b.rigid_body.as_slice(), b.rotor.as_slice(), b.friction.as_slice(), b.drag.as_slice(), b.added_mass.as_slice(), b.buoyancy.as_slice()]
}

/// Whether any argument is 2-D (a batch of rows): a 2-D array, or a sequence of sequences.
fn is_batch(args: &[&Bound<'_, PyAny>]) -> bool {
    args.iter().any(|a| {
        if a.cast::<PyArray1<f64>>().is_ok() {
            return false;
        }
        if let Ok(u) = a.cast::<numpy::PyUntypedArray>() {
            return numpy::PyUntypedArrayMethods::ndim(u) >= 2;
        }
        if a.cast::<pyo3::types::PyList>().is_ok() || a.cast::<pyo3::types::PyTuple>().is_ok() {
            if let Ok(first) = a.get_item(0) {
                return first.cast::<pyo3::types::PyList>().is_ok()
                    || first.cast::<pyo3::types::PyTuple>().is_ok()
                    || first.cast::<numpy::PyUntypedArray>().is_ok();
            }
        }
        false
    })
}

#[pymethods]
impl ArmModel {
    /// The seed paper's arm (docs/model.md §2–§9), from the shipped `paper_arm.toml`.
    #[staticmethod]
    fn paper() -> PyResult<Self> {
        core::model_from_toml_str(core::config::PAPER_ARM_TOML, "paper_arm.toml").map(ArmModel::wrap).map_err(to_py)
    }

    /// Load an arm file (TOML, format in docs/model-format.md).
    #[staticmethod]
    fn from_file(path: PathArg) -> PyResult<Self> {
        core::model_from_file(&path.0).map(ArmModel::wrap).map_err(to_py)
    }

    /// Parse an arm file's text.
    #[staticmethod]
    #[pyo3(signature = (text, name = Text("<string>".into())), text_signature = "(text, name='<string>')")]
    fn from_toml_string(text: Text, name: Text) -> PyResult<Self> {
        core::model_from_toml_str(&text.0, &name.0).map(ArmModel::wrap).map_err(to_py)
    }

    /// The text of the paper arm's data file.
    #[staticmethod]
    fn paper_toml() -> &'static str {
        core::config::PAPER_ARM_TOML
    }

    /// Import a URDF (serial chain of revolute/continuous joints; fixed joints merged).
    /// In air unless `water_density` > 0.
    #[staticmethod]
    #[pyo3(signature = (path, gravity = Vec3([0.0, 0.0, -9.81]), *, water_density = 0.0, link_density = None,
        cylinders_from_collision = false, drag_coefficient = 1.2, added_mass_coefficient = 1.0,
        current = Vec3([0.0; 3]), dt = 0.001, velocity_limit = 20.0))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        path: PathArg,
        gravity: Vec3,
        #[pyo3(from_py_with = convert::real)] water_density: f64,
        link_density: Option<Real>,
        #[pyo3(from_py_with = convert::flag)] cylinders_from_collision: bool,
        #[pyo3(from_py_with = convert::real)] drag_coefficient: f64,
        #[pyo3(from_py_with = convert::real)] added_mass_coefficient: f64,
        current: Vec3,
        #[pyo3(from_py_with = convert::real)] dt: f64,
        #[pyo3(from_py_with = convert::real)] velocity_limit: f64,
    ) -> PyResult<Self> {
        let opts = core::urdf::UrdfOptions {
            gravity: nalgebra::Vector3::from(gravity.0),
            water_density: water_density,
            link_density: link_density.map(|r| r.0),
            cylinders_from_collision: cylinders_from_collision,
            drag_coefficient: drag_coefficient,
            added_mass_coefficient: added_mass_coefficient,
            current: nalgebra::Vector3::from(current.0),
            dt: dt,
            velocity_limit: velocity_limit,
        };
        core::urdf::model_from_urdf(&path.0, &opts).map(ArmModel::wrap).map_err(to_py)
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }
    /// Model name.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }
    /// Time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.model.dt
    }
    /// Torque limits τ_max (N·m).
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.model.torque_limits())
    }
    /// Position limits, (dof × 2) array (rad).
    #[getter]
    fn position_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.model.joints.iter().map(|j| j.position_limits.to_vec()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }
    /// Divergence speeds (rad/s).
    #[getter]
    fn velocity_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.model.joints.iter().map(|j| j.velocity_limit).collect())
    }
    /// Rotor inertias I_motor (kg·m²).
    #[getter]
    fn armature<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.model.joints.iter().map(|j| j.armature).collect())
    }
    /// Joint names.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints.iter().map(|j| j.name.clone()).collect()
    }
    /// Gravity in the base frame (m/s²).
    #[getter]
    fn gravity(&self) -> (f64, f64, f64) {
        let g = self.model.gravity;
        (g.x, g.y, g.z)
    }
    /// Water density (kg/m³).
    #[getter]
    fn water_density(&self) -> f64 {
        self.model.water_density
    }
    /// Water current (m/s, base frame).
    #[getter]
    fn current(&self) -> (f64, f64, f64) {
        let c = self.model.current;
        (c.x, c.y, c.z)
    }
    /// The effects switched on: {"drag", "added_mass", "buoyancy", "friction"} → bool.
    #[getter]
    fn effects<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.model.effects;
        let d = PyDict::new(py);
        d.set_item("drag", e.drag)?;
        d.set_item("added_mass", e.added_mass)?;
        d.set_item("buoyancy", e.buoyancy)?;
        d.set_item("friction", e.friction)?;
        Ok(d)
    }

    /// A copy with effects switched on/off. `hydrodynamics` sets drag and added mass together;
    /// the specific keywords override it.
    #[pyo3(signature = (*, hydrodynamics = None, drag = None, added_mass = None, buoyancy = None, friction = None))]
    fn with_effects(
        &self,
        hydrodynamics: Option<Flag>,
        drag: Option<Flag>,
        added_mass: Option<Flag>,
        buoyancy: Option<Flag>,
        friction: Option<Flag>,
    ) -> Self {
        let f = |o: Option<Flag>| o.map(|x| x.0);
        let (hydrodynamics, drag, added_mass, buoyancy, friction) = (f(hydrodynamics), f(drag), f(added_mass), f(buoyancy), f(friction));
        let mut e = self.model.effects;
        if let Some(h) = hydrodynamics {
            e.drag = h;
            e.added_mass = h;
        }
        e.drag = drag.unwrap_or(e.drag);
        e.added_mass = added_mass.unwrap_or(e.added_mass);
        e.buoyancy = buoyancy.unwrap_or(e.buoyancy);
        e.friction = friction.unwrap_or(e.friction);
        ArmModel::wrap(self.model.with_effects(e))
    }

    /// The dry model of the identification (docs/model.md §10): no drag, added mass or buoyancy.
    #[pyo3(signature = (*, friction = true))]
    fn dry(&self, #[pyo3(from_py_with = convert::flag)] friction: bool) -> Self {
        let e = if friction { Effects::dry() } else { Effects::dry_frictionless() };
        ArmModel::wrap(self.model.with_effects(e))
    }

    /// A copy with another uniform water current (m/s, base frame).
    fn with_current(&self, current: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = vec_n(current, "current", 3)?;
        Ok(ArmModel::wrap(self.model.with_current(nalgebra::Vector3::new(c[0], c[1], c[2]))))
    }

    /// A copy with another time step (s).
    fn with_dt(&self, dt: Real) -> PyResult<Self> {
        self.model.with_dt(dt.0).map(ArmModel::wrap).map_err(to_py)
    }

    /// A copy with scaled parameters (domain randomisation): per-link mass/inertia factors,
    /// per-joint friction factors, and C_D, C_A factors.
    #[pyo3(signature = (mass_scale, friction_scale, drag_scale = 1.0, added_mass_scale = 1.0))]
    fn scaled(&self, mass_scale: &Bound<'_, PyAny>, friction_scale: &Bound<'_, PyAny>, #[pyo3(from_py_with = convert::real)] drag_scale: f64, #[pyo3(from_py_with = convert::real)] added_mass_scale: f64) -> PyResult<Self> {
        let n = self.model.dof();
        let ms = vec_n(mass_scale, "mass_scale", n)?;
        let fs = vec_n(friction_scale, "friction_scale", n)?;
        self.model.scaled(&ms, &fs, drag_scale, added_mass_scale).map(ArmModel::wrap).map_err(to_py)
    }

    /// Inverse dynamics τ(q, q̇, q̈) of every effect the model has (N·m), eqs. (11)–(13),
    /// (18)–(24), (33). Temperature K in °C for the friction law. Each of q, qd, qdd is (dof,)
    /// or (N, dof); with any batched, the result is (N, dof), computed without the GIL.
    #[pyo3(signature = (q, qd, qdd, temperature = 25.0))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        if is_batch(&[q, qd, qdd]) {
            let (q, v, a) = (convert::rows(q, "q", n)?, convert::rows(qd, "qd", n)?, convert::rows(qdd, "qdd", n)?);
            let rows = batch::batch_rows(&[("q", &q), ("qd", &v), ("qdd", &a)])?.unwrap_or(1);
            let input = [q.strided(n), v.strided(n), a.strided(n)];
            let out = batch::run_packed(py, &self.model, "inverse_dynamics", rows, Query::InverseDynamics, 1, t, input, ["q", "qd", "qdd"], |m, d, r, o| {
                o.copy_from_slice(core::rnea(m, d, input[0].row(r, n), input[1].row(r, n), input[2].row(r, n), t)?.as_slice());
                Ok(())
            })?;
            let out = batch::one(out);
            return shaped(py, out, &[rows, n]);
        }
        let (mut bq, mut bv, mut ba) = (buf(), buf(), buf());
        read_into(q, "q", n, &mut bq)?;
        read_into(qd, "qd", n, &mut bv)?;
        read_into(qdd, "qdd", n, &mut ba)?;
        let mut d = self.data();
        let tau = core::rnea(&self.model, &mut d, &bq[..n], &bv[..n], &ba[..n], t).map_err(to_py)?;
        finite_result("inverse_dynamics", tau.as_slice())?;
        Ok(PyArray1::from_slice(py, tau.as_slice()).into_any())
    }

    /// The inverse-dynamics torque split by effect: dict of arrays "rigid_body", "rotor",
    /// "friction", "drag", "added_mass", "buoyancy" (N·m), summing to inverse_dynamics.
    /// Batched like `inverse_dynamics`: each array is then (N, dof).
    #[pyo3(signature = (q, qd, qdd, temperature = 25.0))]
    fn torque_breakdown<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        if is_batch(&[q, qd, qdd]) {
            let (q, v, a) = (convert::rows(q, "q", n)?, convert::rows(qd, "qd", n)?, convert::rows(qdd, "qdd", n)?);
            let rows = batch::batch_rows(&[("q", &q), ("qd", &v), ("qdd", &a)])?.unwrap_or(1);
            let input = [q.strided(n), v.strided(n), a.strided(n)];
            let parts = batch::run_packed(py, &self.model, "torque_breakdown", rows, Query::Breakdown, BREAKDOWN_KEYS.len(), t, input, ["q", "qd", "qdd"], |m, d, r, o| {
                let b = core::rnea_breakdown(m, d, input[0].row(r, n), input[1].row(r, n), input[2].row(r, n), t)?;
                for (k, part) in breakdown_parts(b).iter().enumerate() {
                    o[k * n..(k + 1) * n].copy_from_slice(part);
                }
                Ok(())
            })?;
            // Each effect straight into its own array (batch::run_packed's parts).
            let dict = PyDict::new(py);
            for (key, part) in BREAKDOWN_KEYS.iter().zip(parts) {
                dict.set_item(key, shaped(py, part, &[rows, n])?)?;
            }
            return Ok(dict);
        }
        let (mut bq, mut bv, mut ba) = (buf(), buf(), buf());
        read_into(q, "q", n, &mut bq)?;
        read_into(qd, "qd", n, &mut bv)?;
        read_into(qdd, "qdd", n, &mut ba)?;
        let mut d = self.data();
        let b = core::rnea_breakdown(&self.model, &mut d, &bq[..n], &bv[..n], &ba[..n], t).map_err(to_py)?;
        for part in breakdown_parts(b) {
            finite_result("torque_breakdown", part)?;
        }
        breakdown_dict(py, b)
    }

    /// Mass matrix M_RB + M_A + diag(I_motor) (kg·m², dof × dof); q of shape (N, dof) gives
    /// (N, dof, dof), computed without the GIL.
    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.model.dof();
        if is_batch(&[q]) {
            let q = convert::rows(q, "q", n)?;
            let rows = q.rows.unwrap_or(1);
            let input = [q.strided(n), q.strided(n), q.strided(n)];
            let out = batch::run_packed(py, &self.model, "mass_matrix", rows, Query::MassMatrix, 1, 25.0, input, ["q", "q", "q"], |m, d, r, o| {
                let mm = core::crba(m, d, input[0].row(r, n))?;
                for i in 0..n {
                    for j in 0..n {
                        o[i * n + j] = mm[(i, j)];
                    }
                }
                Ok(())
            })?;
            let out = batch::one(out);
            return shaped(py, out, &[rows, n, n]);
        }
        let mut bq = buf();
        read_into(q, "q", n, &mut bq)?;
        let mut d = self.data();
        let m = core::crba(&self.model, &mut d, &bq[..n]).map_err(to_py)?;
        finite_result("mass_matrix", m.as_slice())?;
        let out = PyArray2::<f64>::zeros(py, [n, n], false);
        {
            let mut rw = numpy::PyArrayMethods::readwrite(&out);
            let mut a = rw.as_array_mut();
            for i in 0..n {
                for j in 0..n {
                    a[[i, j]] = m[(i, j)];
                }
            }
        }
        Ok(out.into_any())
    }

    /// Net-weight torques G(q) (weight minus buoyancy) (N·m).
    fn generalized_gravity<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.model.dof();
        let mut bq = buf();
        read_into(q, "q", n, &mut bq)?;
        let mut d = self.data();
        let g = core::generalized_gravity(&self.model, &mut d, &bq[..n]).map_err(to_py)?;
        finite_result("generalized_gravity", g.as_slice())?;
        Ok(PyArray1::from_slice(py, g.as_slice()))
    }

    /// Bias torques n(q, q̇) + τ_f = inverse_dynamics(q, q̇, 0) (N·m).
    #[pyo3(signature = (q, qd, temperature = 25.0))]
    fn nonlinear_effects<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, qd: &Bound<'py, PyAny>, #[pyo3(from_py_with = convert::real)] temperature: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.model.dof();
        let (mut bq, mut bv) = (buf(), buf());
        read_into(q, "q", n, &mut bq)?;
        read_into(qd, "qd", n, &mut bv)?;
        let t = self.temp(temperature)?;
        let mut d = self.data();
        let b = core::nonlinear_effects(&self.model, &mut d, &bq[..n], &bv[..n], t).map_err(to_py)?;
        finite_result("nonlinear_effects", b.as_slice())?;
        Ok(PyArray1::from_slice(py, b.as_slice()))
    }

    /// Forward dynamics q̈ = M⁻¹(τ − n − τ_f) (rad/s²). Batched like `inverse_dynamics`.
    #[pyo3(signature = (q, qd, tau, temperature = 25.0))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        if is_batch(&[q, qd, tau]) {
            let (q, v, u) = (convert::rows(q, "q", n)?, convert::rows(qd, "qd", n)?, convert::rows(tau, "tau", n)?);
            let rows = batch::batch_rows(&[("q", &q), ("qd", &v), ("tau", &u)])?.unwrap_or(1);
            let input = [q.strided(n), v.strided(n), u.strided(n)];
            let out = batch::run_packed(py, &self.model, "forward_dynamics", rows, Query::ForwardDynamics, 1, t, input, ["q", "qd", "tau"], |m, d, r, o| {
                o.copy_from_slice(core::forward_dynamics(m, d, input[0].row(r, n), input[1].row(r, n), input[2].row(r, n), t)?.as_slice());
                Ok(())
            })?;
            let out = batch::one(out);
            return shaped(py, out, &[rows, n]);
        }
        let (mut bq, mut bv, mut bt) = (buf(), buf(), buf());
        read_into(q, "q", n, &mut bq)?;
        read_into(qd, "qd", n, &mut bv)?;
        read_into(tau, "tau", n, &mut bt)?;
        let mut d = self.data();
        let a = core::forward_dynamics(&self.model, &mut d, &bq[..n], &bv[..n], &bt[..n], t).map_err(to_py)?;
        finite_result("forward_dynamics", a.as_slice())?;
        Ok(PyArray1::from_slice(py, a.as_slice()).into_any())
    }

    /// Exact derivatives of inverse_dynamics (every effect, friction slope included):
    /// (∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈), each (dof, dof), or (N, dof, dof) for (N, dof) inputs.
    #[pyo3(signature = (q, qd, qdd, temperature = 25.0))]
    fn inverse_dynamics_derivatives<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<deriv::Jac3<'py>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        let (args, batch) = deriv::args3([(q, "q"), (qd, "qd"), (qdd, "qdd")], n)?;
        let model = &*self.model;
        let [a, b, c] = deriv::run(py, n, args, batch, [&[n, n], &[n, n], &[n, n]], |x, y, z, o| {
            let [o0, o1, o2] = o;
            core::derivatives::inverse_dynamics_derivatives_into(model, x, y, z, t, o0, o1, o2)
        })?;
        Ok((a, b, c))
    }

    /// Exact derivatives of forward_dynamics: (∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ), each (dof, dof), or
    /// (N, dof, dof) for (N, dof) inputs.
    #[pyo3(signature = (q, qd, tau, temperature = 25.0))]
    fn forward_dynamics_derivatives<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<deriv::Jac3<'py>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        let (args, batch) = deriv::args3([(q, "q"), (qd, "qd"), (tau, "tau")], n)?;
        let model = &*self.model;
        let [a, b, c] = deriv::run(py, n, args, batch, [&[n, n], &[n, n], &[n, n]], |x, y, z, o| {
            let [o0, o1, o2] = o;
            let mut qdd = [0.0; core::model::MAX_DOF];
            core::derivatives::forward_dynamics_derivatives_into(model, x, y, z, t, &mut qdd[..n], o0, o1, o2)
        })?;
        Ok((a, b, c))
    }

    /// Jacobians of one semi-implicit step x' = f(x, τ), x = (q, q̇), disturbance zero, torque
    /// clipped: (∂x'/∂x (2·dof, 2·dof), ∂x'/∂τ (2·dof, dof)), with a leading N for (N, dof) inputs.
    #[pyo3(signature = (q, qd, tau, temperature = 25.0))]
    fn step_derivatives<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = convert::real)] temperature: f64,
    ) -> PyResult<deriv::Jac2<'py>> {
        let n = self.model.dof();
        let t = self.temp(temperature)?;
        let (args, batch) = deriv::args3([(q, "q"), (qd, "qd"), (tau, "tau")], n)?;
        let model = &*self.model;
        let [_, a, b] = deriv::run(py, n, args, batch, [&[2 * n], &[2 * n, 2 * n], &[2 * n, n]], |x, y, z, o| {
            let [x1, a, b] = o;
            core::derivatives::step_derivatives_into(model, x, y, z, t, x1, a, b)
        })?;
        Ok((a, b))
    }

    /// Mechanical energy ½ q̇ᵀM q̇ + V_net(q) (J), added and rotor inertia included.
    fn mechanical_energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        let n = self.model.dof();
        let (mut bq, mut bv) = (buf(), buf());
        read_into(q, "q", n, &mut bq)?;
        read_into(qd, "qd", n, &mut bv)?;
        let mut d = self.data();
        let e = core::mechanical_energy(&self.model, &mut d, &bq[..n], &bv[..n]).map_err(to_py)?;
        finite_result("mechanical_energy", &[e])?;
        Ok(e)
    }

    /// Friction torque of every joint at speeds `qd` (rad/s) and temperature (°C), eq. (14).
    #[pyo3(signature = (qd, temperature = 25.0))]
    fn friction_torque<'py>(&self, py: Python<'py>, qd: &Bound<'py, PyAny>, #[pyo3(from_py_with = convert::real)] temperature: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.model.dof();
        let mut bv = buf();
        read_into(qd, "qd", n, &mut bv)?;
        let t = self.temp(temperature)?;
        let v: Vec<f64> = (0..n).map(|i| self.model.joints[i].friction.torque(bv[i], t)).collect();
        finite_result("friction_torque", &v)?;
        Ok(PyArray1::from_vec(py, v))
    }

    /// The temperatures (°C) where the friction law is valid, (low, high) (docs/model.md §4):
    /// every joint's f_c(K), f_v(K), δ(K) ≥ 0 and K ≥ −273.15 °C.
    #[getter]
    fn valid_temperature_range(&self) -> (f64, f64) {
        let [lo, hi] = self.model.valid_temperature_range();
        (lo, hi)
    }

    /// Origins of the base and of every joint frame in the base frame, ((dof+1) × 3) (m).
    fn frame_positions<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.model.dof();
        let mut bq = buf();
        read_into(q, "q", n, &mut bq)?;
        let mut d = self.data();
        core::forward_kinematics(&self.model, &mut d, &bq[..n]).map_err(to_py)?;
        let mut rows = vec![vec![0.0; 3]];
        for p in &d.world_position {
            rows.push(vec![p.x, p.y, p.z]);
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!("ArmModel(name={:?}, dof={}, dt={})", self.model.name, self.model.dof(), self.model.dt)
    }
}

/// A torque disturbance: a sum of components (docs/model.md §8), each with a per-joint scale
/// (N·m) and mask. Compose with `+`.
#[pyclass(frozen, module = "underwater_arm._core")]
#[derive(Clone)]
pub struct Disturbance {
    pub(crate) inner: core::Disturbance,
}

#[pymethods]
impl Disturbance {
    /// A component by kind name: "gaussian", "held" (params: hold s), "ou" (time constant s),
    /// "impulse" (time s, duration s), "step" (time s), "periodic" (frequency Hz, phase rad).
    #[staticmethod]
    #[pyo3(signature = (kind, scale, mask = None, params = convert::RealList(vec![])))]
    fn by_name(kind: Text, scale: &Bound<'_, PyAny>, mask: Option<convert::FlagList>, params: convert::RealList) -> PyResult<Self> {
        let s = convert::to_vec(scale, "scale")?;
        let c = core::DisturbanceComponent::by_name(&kind.0, s, mask.map(|m| m.0), &params.0).map_err(to_py)?;
        Ok(Disturbance { inner: core::Disturbance { components: vec![c] } })
    }
    /// White Gaussian, standard deviation `sigma` per joint (N·m), fresh every step.
    #[staticmethod]
    #[pyo3(signature = (sigma, mask = None))]
    fn gaussian(sigma: &Bound<'_, PyAny>, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("gaussian".into()), sigma, mask, convert::RealList(vec![]))
    }
    /// The paper's: white Gaussian σ = [5, 20, 15, 10, 8, 5] N·m.
    #[staticmethod]
    fn paper() -> Self {
        Disturbance { inner: core::Disturbance::paper() }
    }
    /// No disturbance.
    #[staticmethod]
    fn none() -> Self {
        Disturbance { inner: core::Disturbance::none() }
    }
    /// Gaussian redrawn every `hold` s.
    #[staticmethod]
    #[pyo3(signature = (sigma, hold, mask = None))]
    fn held(sigma: &Bound<'_, PyAny>, hold: Real, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("held".into()), sigma, mask, convert::RealList(vec![hold.0]))
    }
    /// Ornstein–Uhlenbeck (low-pass) noise, stationary std `sigma`, correlation time (s).
    #[staticmethod]
    #[pyo3(signature = (sigma, time_constant, mask = None))]
    fn ou(sigma: &Bound<'_, PyAny>, time_constant: Real, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("ou".into()), sigma, mask, convert::RealList(vec![time_constant.0]))
    }
    /// Rectangular pulse of `amplitude` from `time` for `duration` s.
    #[staticmethod]
    #[pyo3(signature = (amplitude, time, duration, mask = None))]
    fn impulse(amplitude: &Bound<'_, PyAny>, time: Real, duration: Real, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("impulse".into()), amplitude, mask, convert::RealList(vec![time.0, duration.0]))
    }
    /// Step of `amplitude` from `time` on.
    #[staticmethod]
    #[pyo3(signature = (amplitude, time, mask = None))]
    fn step(amplitude: &Bound<'_, PyAny>, time: Real, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("step".into()), amplitude, mask, convert::RealList(vec![time.0]))
    }
    /// amplitude · sin(2π f t + phase).
    #[staticmethod]
    #[pyo3(signature = (amplitude, frequency, phase = 0.0, mask = None))]
    fn periodic(amplitude: &Bound<'_, PyAny>, frequency: Real, #[pyo3(from_py_with = convert::real)] phase: f64, mask: Option<convert::FlagList>) -> PyResult<Self> {
        Self::by_name(Text("periodic".into()), amplitude, mask, convert::RealList(vec![frequency.0, phase]))
    }
    /// Every scale times `k`.
    fn scaled(&self, k: Real) -> PyResult<Self> {
        let k = k.0;
        if !(k >= 0.0 && k.is_finite()) {
            return Err(invalid("scale", k.to_string(), "a finite factor ≥ 0"));
        }
        Ok(Disturbance { inner: self.inner.scaled(k) })
    }
    fn __add__(&self, other: &Disturbance) -> Self {
        Disturbance { inner: self.inner.clone() + other.inner.clone() }
    }
    /// Number of components.
    fn __len__(&self) -> usize {
        self.inner.components.len()
    }
    fn __repr__(&self) -> String {
        format!("Disturbance({:?})", self.inner.components)
    }
}

/// Joint temperature schedule K(t) (°C), docs/model.md §4.
#[pyclass(frozen, module = "underwater_arm._core")]
#[derive(Clone)]
pub struct TemperatureSchedule {
    pub(crate) inner: core::TemperatureSchedule,
}

#[pymethods]
impl TemperatureSchedule {
    /// Constant K (°C).
    #[staticmethod]
    fn constant(k: Real) -> PyResult<Self> {
        let inner = core::TemperatureSchedule::Constant(k.0);
        inner.validate().map_err(to_py)?;
        Ok(TemperatureSchedule { inner })
    }
    /// Linear from `start` to `end` (°C) over `duration` (s), then held.
    #[staticmethod]
    fn linear(start: Real, end: Real, duration: Real) -> PyResult<Self> {
        let inner = core::TemperatureSchedule::Linear { start: start.0, end: end.0, duration: duration.0 };
        inner.validate().map_err(to_py)?;
        Ok(TemperatureSchedule { inner })
    }
    /// K at time t (°C).
    fn at(&self, t: Real) -> f64 {
        self.inner.at(t.0)
    }
    fn __repr__(&self) -> String {
        format!("TemperatureSchedule({:?})", self.inner)
    }
}

fn schedule_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<core::TemperatureSchedule> {
    match obj {
        None => Ok(core::TemperatureSchedule::Constant(25.0)),
        Some(o) => {
            if let Ok(s) = o.cast::<TemperatureSchedule>() {
                return Ok(s.get().inner);
            }
            if let Ok(k) = o.extract::<Real>() {
                let s = core::TemperatureSchedule::Constant(k.0);
                s.validate().map_err(to_py)?;
                return Ok(s);
            }
            Err(errors::named("InputTypeError", "temperature", "a real number (°C) or a TemperatureSchedule", convert::describe(o)))
        }
    }
}

/// A finite Fourier-series trajectory, eq. (29): `a`, `b` are (harmonics × dof) arrays in
/// rad/s, `q_init` in rad, `base_frequency` ω_f in rad/s.
#[pyclass(frozen, module = "underwater_arm._core")]
#[derive(Clone)]
pub struct FourierTrajectory {
    pub(crate) inner: core::FourierTrajectory,
}

#[pymethods]
impl FourierTrajectory {
    #[new]
    fn new(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>, q_init: &Bound<'_, PyAny>, base_frequency: Real) -> PyResult<Self> {
        let (av, ar, ac) = convert::matrix(a, "a")?;
        let (bv, br, bc) = convert::matrix(b, "b")?;
        if (ar, ac) != (br, bc) {
            return Err(invalid("b", format!("shape ({br}, {bc})"), &format!("the shape of a, ({ar}, {ac})")));
        }
        let q = convert::to_vec(q_init, "q_init")?;
        if q.len() != ac {
            return Err(to_py(core::Error::SizeMismatch { name: "q_init".into(), expected: ac, got: q.len() }));
        }
        core::FourierTrajectory::new(av.into_vec(), bv.into_vec(), q, base_frequency.0).map(|inner| FourierTrajectory { inner }).map_err(to_py)
    }
    /// The tracking trajectory of the paper's §4.2/§5: Table 2 × 2.5, q_init = q_c (docs/model.md §9).
    #[staticmethod]
    fn paper_tracking() -> Self {
        FourierTrajectory { inner: core::FourierTrajectory::paper_tracking() }
    }
    /// The excitation trajectory: Table 2, q_init = q_c + [10, −10, …]° (docs/model.md §9).
    #[staticmethod]
    fn paper_excitation() -> Self {
        FourierTrajectory { inner: core::FourierTrajectory::paper_excitation() }
    }
    /// (q_d, q̇_d, q̈_d) at time t (s).
    fn __call__<'py>(&self, py: Python<'py>, t: Real) -> Reference<'py> {
        let (q, v, a) = self.inner.eval(t.0);
        (PyArray1::from_vec(py, q), PyArray1::from_vec(py, v), PyArray1::from_vec(py, a))
    }
    /// (q_d, q̇_d, q̈_d) at time t (s).
    fn eval<'py>(&self, py: Python<'py>, t: Real) -> Reference<'py> {
        self.__call__(py, t)
    }
    /// Sine coefficients (harmonics × dof), rad/s.
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, &self.inner.a, self.inner.harmonics, self.inner.dof)
    }
    /// Cosine coefficients (harmonics × dof), rad/s.
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, &self.inner.b, self.inner.harmonics, self.inner.dof)
    }
    /// Offsets (rad).
    #[getter]
    fn q_init<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.q_init)
    }
    /// ω_f (rad/s).
    #[getter]
    fn base_frequency(&self) -> f64 {
        self.inner.base_frequency
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let me = slf.get();
        let args = (me.a(py)?, me.b(py)?, me.q_init(py), me.inner.base_frequency).into_pyobject(py)?.into_any();
        Ok((py.get_type::<FourierTrajectory>().into_any(), args))
    }
    fn __repr__(&self) -> String {
        format!("FourierTrajectory(harmonics={}, dof={}, base_frequency={})", self.inner.harmonics, self.inner.dof, self.inner.base_frequency)
    }
}

/// A simulator over an `ArmModel`: the semi-implicit integrator of docs/model.md §7 at the model's
/// time step, with torque clipping, disturbance and temperature schedule.
#[pyclass(module = "underwater_arm._core")]
pub struct Simulator {
    sim: core::Simulator,
    model_obj: Py<ArmModel>,
    /// Set by the first reset(): step, rollout and breakdown raise StateError before it.
    was_reset: bool,
}

impl Simulator {
    fn require_reset(&self, what: &str) -> PyResult<()> {
        if self.was_reset {
            Ok(())
        } else {
            Err(to_py(core::Error::State(format!("{what}() called before reset()"))))
        }
    }
}

#[pymethods]
impl Simulator {
    #[new]
    #[pyo3(signature = (model, *, disturbance = None, temperature = None, integrator = Text("semi_implicit".into())),
        text_signature = "(model, *, disturbance=None, temperature=None, integrator='semi_implicit')")]
    fn new(model: Bound<'_, ArmModel>, disturbance: Option<PyRef<'_, Disturbance>>, temperature: Option<&Bound<'_, PyAny>>, integrator: Text) -> PyResult<Self> {
        let mut sim = core::Simulator::new(model.get().model.clone());
        if let Some(d) = disturbance {
            sim.set_disturbance(d.inner.clone()).map_err(to_py)?;
        }
        sim.set_temperature(schedule_arg(temperature)?).map_err(to_py)?;
        sim.integrator = match integrator.0.as_str() {
            "semi_implicit" => core::Integrator::SemiImplicitEuler,
            "rk4" => core::Integrator::Rk4,
            other => return Err(invalid("integrator", format!("{other:?}"), "\"semi_implicit\" or \"rk4\"")),
        };
        Ok(Simulator { sim, model_obj: model.unbind(), was_reset: false })
    }

    /// Start an episode: seed the RNG stream, set (q, q̇) (default zeros), t = 0.
    #[pyo3(signature = (seed = 0, q = None, qd = None))]
    fn reset(&mut self, #[pyo3(from_py_with = convert::seed)] seed: u64, q: Option<&Bound<'_, PyAny>>, qd: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let n = self.sim.model.dof();
        let (mut bq, mut bv) = (buf(), buf());
        if let Some(q) = q {
            read_into(q, "q", n, &mut bq)?;
        }
        if let Some(v) = qd {
            read_into(v, "qd", n, &mut bv)?;
        }
        self.sim.reset(seed, &bq[..n], &bv[..n]).map_err(to_py)?;
        self.was_reset = true;
        Ok(())
    }

    /// One step under torque `tau` (N·m). Returns the new state {"q", "qd", "time",
    /// "temperature"}; the applied torque, disturbance and breakdown are attributes.
    /// Raises DivergenceError if the state diverged.
    fn step<'py>(&mut self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.sim.model.dof();
        let mut bt = buf();
        read_into(tau, "tau", n, &mut bt)?;
        self.require_reset("step")?;
        self.sim.step(&bt[..n]).map_err(to_py)?;
        self.state(py)
    }

    /// Run len(taus) steps under a (steps × dof) torque sequence with the GIL released;
    /// returns (q, qd) trajectories (steps × dof).
    fn rollout<'py>(&mut self, py: Python<'py>, taus: &Bound<'py, PyAny>) -> PyResult<Trajectories<'py>> {
        let n = self.sim.model.dof();
        let (tv, rows, cols) = convert::matrix(taus, "taus")?;
        if cols != n {
            return Err(to_py(core::Error::SizeMismatch { name: "taus columns".into(), expected: n, got: cols }));
        }
        self.require_reset("rollout")?;
        let sim = &mut self.sim;
        let res: Result<(Vec<f64>, Vec<f64>), core::Error> = py.detach(|| {
            let (mut qs, mut vs) = (Vec::with_capacity(rows * n), Vec::with_capacity(rows * n));
            for k in 0..rows {
                sim.step(&tv[k * n..(k + 1) * n])?;
                qs.extend_from_slice(sim.state.q.as_slice());
                vs.extend_from_slice(sim.state.qd.as_slice());
            }
            Ok((qs, vs))
        });
        let (qs, vs) = res.map_err(to_py)?;
        Ok((vec_2d(py, qs, rows, n)?, vec_2d(py, vs, rows, n)?))
    }

    /// The current state as a dict {"q", "qd", "time", "temperature"}.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("q", PyArray1::from_slice(py, self.sim.state.q.as_slice()))?;
        d.set_item("qd", PyArray1::from_slice(py, self.sim.state.qd.as_slice()))?;
        d.set_item("time", self.sim.state.time)?;
        d.set_item("temperature", self.sim.state.temperature)?;
        Ok(d)
    }

    /// q (rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.state.q.as_slice())
    }
    /// q̇ (rad/s).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim.state.qd.as_slice())
    }
    /// Time since reset (s).
    #[getter]
    fn time(&self) -> f64 {
        self.sim.state.time
    }
    /// Joint temperature now (°C).
    #[getter]
    fn temperature(&self) -> f64 {
        self.sim.state.temperature
    }
    /// The last step's disturbance torque (N·m).
    #[getter]
    fn disturbance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sim.last.disturbance)
    }
    /// The last step's applied (clipped) torque (N·m).
    #[getter]
    fn tau_applied<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sim.last.tau_applied)
    }
    /// The last step's q̈ (rad/s²).
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.sim.last.qdd)
    }
    /// Whether the last command was clipped.
    #[getter]
    fn saturated(&self) -> bool {
        self.sim.last.saturated
    }
    /// Whether a joint is outside its position limits.
    #[getter]
    fn joint_limit_violated(&self) -> bool {
        self.sim.last.joint_limit_violated
    }
    /// The model.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<ArmModel> {
        self.model_obj.clone_ref(py)
    }
    /// Jacobians of the next step from the current state and temperature under torque `tau`
    /// (disturbance zero): (∂x'/∂x (2·dof, 2·dof), ∂x'/∂τ (2·dof, dof)), x = (q, q̇).
    fn step_derivatives<'py>(&self, py: Python<'py>, tau: &Bound<'py, PyAny>) -> PyResult<deriv::Jac2<'py>> {
        if self.sim.integrator != core::Integrator::SemiImplicitEuler {
            return Err(invalid("integrator", "\"rk4\"".into(), "the semi-implicit integrator for step_derivatives"));
        }
        let n = self.sim.model.dof();
        let mut bt = buf();
        read_into(tau, "tau", n, &mut bt)?;
        let t = self.sim.temperature.at(self.sim.state.time);
        let (q, v) = (self.sim.state.q.as_slice().to_vec(), self.sim.state.qd.as_slice().to_vec());
        let model = &*self.sim.model;
        let [_, a, b] = deriv::run(py, n, [q, v, bt[..n].to_vec()], None, [&[2 * n], &[2 * n, 2 * n], &[2 * n, n]], |x, y, z, o| {
            let [x1, a, b] = o;
            core::derivatives::step_derivatives_into(model, x, y, z, t, x1, a, b)
        })?;
        Ok((a, b))
    }
    /// The last step's torques by effect (dict of arrays, N·m): they sum to the applied
    /// torque plus the disturbance.
    fn breakdown<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.require_reset("breakdown")?;
        let b = self.sim.last_breakdown().clone();
        breakdown_dict(py, &b)
    }
}

/// How batches step their environments and evaluate the batched analysis (docs/model.md §7,
/// packs of lanes): "avx512" (as "avx2", and the batched analysis in packs of eight lanes in
/// the AVX-512 build; the default where the CPU has AVX-512F), "avx2" (packs of four lanes in
/// the AVX2 build; the default where the CPU has AVX2 only), "lanes" (packs of four in the
/// baseline build) or "off" (one row or environment at a time). Results are the same bits in
/// every mode; only the speed differs. Without `mode`, returns the mode in force; with it, sets
/// it for the process ("avx512" falls back to "avx2" without AVX-512F, "avx2" to "lanes"
/// without AVX2) and returns the mode now in force.
/// The environment variable `UWARM_SIMD` sets the starting mode.
#[pyfunction]
#[pyo3(signature = (mode=None))]
fn simd_mode(mode: Option<Text>) -> PyResult<&'static str> {
    use core::sim::{pack_mode, set_pack_mode, PackMode};
    let m = match mode.as_ref().map(|t| t.0.as_str()) {
        None => pack_mode(),
        Some("off") => set_pack_mode(PackMode::Off),
        Some("lanes") => set_pack_mode(PackMode::Lanes),
        Some("avx2") => set_pack_mode(PackMode::Avx2),
        Some("avx512") => set_pack_mode(PackMode::Avx512),
        Some(other) => return Err(invalid("mode", format!("{other:?}"), "\"avx512\", \"avx2\", \"lanes\" or \"off\"")),
    };
    Ok(match m {
        PackMode::Off => "off",
        PackMode::Lanes => "lanes",
        PackMode::Avx2 => "avx2",
        PackMode::Avx512 => "avx512",
    })
}

/// The compiled core of `underwater_arm`.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ArmModel>()?;
    m.add_class::<Simulator>()?;
    m.add_class::<Disturbance>()?;
    m.add_class::<TemperatureSchedule>()?;
    m.add_class::<FourierTrajectory>()?;
    m.add_function(wrap_pyfunction!(simd_mode, m)?)?;
    control::register(m)?;
    model_based::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    env::register(m)?;
    Ok(())
}
