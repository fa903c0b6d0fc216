//! Bindings of `uwarm-envs`: the single env (`_Env`), the batch (`_BatchEnv`, GIL released
//! while it steps) and the random trajectory distribution (`RandomFourierTrajectories`).
//! Conversion only: every default lives in `uwarm_envs::ScenarioConfig`; a keyword left at
//! `None` keeps it.

use crate::convert::{self, short_repr};
use crate::errors::{invalid, to_py};
use crate::{schedule_arg, ArmModel, Disturbance, FourierTrajectory};
use numpy::{PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use std::sync::Arc;
use uwarm_core::disturbance::PAPER_SIGMA;
use uwarm_core::{self as core, Effects, Model};
use uwarm_envs::{BatchEnv, BatchOut, DomainRandomization, Env, RandomFourier, ScenarioConfig, TrajectorySource};

/// A seeded distribution of Fourier trajectories, eq. (29), drawn at each reset: coefficients
/// U(−bound, bound) (rad/s), q_init = centre + U(−offset, offset) (rad), each joint scaled
/// down to keep its peak speed ≤ max_velocity (rad/s) and its excursion ≤ max_excursion (rad).
/// Defaults (paper arm): 5 harmonics, ω_f = 2π·0.1 rad/s, bound 20°/s, centre q_c, offset 10°,
/// 1.4 rad/s, 62°.
#[pyclass(frozen, module = "underwater_arm._core")]
#[derive(Clone)]
pub struct RandomFourierTrajectories {
    pub(crate) inner: RandomFourier,
}

fn per_joint(obj: Option<&Bound<'_, PyAny>>, name: &str, n: usize, default: f64) -> PyResult<Vec<f64>> {
    match obj {
        None => Ok(vec![default; n]),
        Some(o) => {
            if let Ok(x) = o.extract::<f64>() {
                return Ok(vec![x; n]);
            }
            convert::vec_n(o, name, n)
        }
    }
}

#[pymethods]
impl RandomFourierTrajectories {
    #[new]
    #[pyo3(signature = (*, harmonics = None, base_frequency = None, coefficient_bound = None, centre = None,
        centre_offset = None, max_velocity = None, max_excursion = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        harmonics: Option<usize>,
        base_frequency: Option<f64>,
        coefficient_bound: Option<&Bound<'_, PyAny>>,
        centre: Option<&Bound<'_, PyAny>>,
        centre_offset: Option<&Bound<'_, PyAny>>,
        max_velocity: Option<f64>,
        max_excursion: Option<f64>,
    ) -> PyResult<Self> {
        let mut r = RandomFourier::paper();
        if let Some(c) = centre {
            r.centre = convert::to_vec(c, "centre")?;
        }
        let n = r.centre.len();
        r.coefficient_bound = per_joint(coefficient_bound, "coefficient_bound", n, r.coefficient_bound[0])?;
        r.centre_offset = per_joint(centre_offset, "centre_offset", n, r.centre_offset[0])?;
        r.harmonics = harmonics.unwrap_or(r.harmonics);
        r.base_frequency = base_frequency.unwrap_or(r.base_frequency);
        r.max_velocity = max_velocity.unwrap_or(r.max_velocity);
        r.max_excursion = max_excursion.unwrap_or(r.max_excursion);
        r.validate().map_err(to_py)?;
        Ok(RandomFourierTrajectories { inner: r })
    }
    /// Draw one trajectory with a ChaCha8 stream seeded by `seed`.
    fn sample(&self, seed: u64) -> FourierTrajectory {
        FourierTrajectory { inner: self.inner.sample_seeded(seed) }
    }
    /// Number of harmonics.
    #[getter]
    fn harmonics(&self) -> usize {
        self.inner.harmonics
    }
    /// ω_f (rad/s).
    #[getter]
    fn base_frequency(&self) -> f64 {
        self.inner.base_frequency
    }
    /// Coefficient bound per joint (rad/s).
    #[getter]
    fn coefficient_bound<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.coefficient_bound)
    }
    /// Centre of q_init (rad).
    #[getter]
    fn centre<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.centre)
    }
    /// Half-width of the q_init offset (rad).
    #[getter]
    fn centre_offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.centre_offset)
    }
    /// Peak speed bound (rad/s).
    #[getter]
    fn max_velocity(&self) -> f64 {
        self.inner.max_velocity
    }
    /// Excursion bound (rad).
    #[getter]
    fn max_excursion(&self) -> f64 {
        self.inner.max_excursion
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let kw = PyDict::new(py);
        kw.set_item("harmonics", me.inner.harmonics)?;
        kw.set_item("base_frequency", me.inner.base_frequency)?;
        kw.set_item("coefficient_bound", me.coefficient_bound(py))?;
        kw.set_item("centre", me.centre(py))?;
        kw.set_item("centre_offset", me.centre_offset(py))?;
        kw.set_item("max_velocity", me.inner.max_velocity)?;
        kw.set_item("max_excursion", me.inner.max_excursion)?;
        let rebuild = py.import("underwater_arm.envs._util")?.getattr("rebuild_random_trajectories")?;
        let args = PyTuple::new(py, [py.get_type::<RandomFourierTrajectories>().into_any(), kw.into_any()])?;
        Ok((rebuild, args))
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "RandomFourierTrajectories(dof={}, harmonics={}, base_frequency={}, max_velocity={}, max_excursion={})",
            r.dof(),
            r.harmonics,
            r.base_frequency,
            r.max_velocity,
            r.max_excursion
        )
    }
}

fn range2(v: &Bound<'_, PyAny>, key: &str) -> PyResult<[f64; 2]> {
    let x = convert::to_vec(v, key).map_err(|_| invalid(&format!("domain_randomization[{key:?}]"), short_repr(v), "a (low, high) pair"))?;
    if x.len() != 2 {
        return Err(invalid(&format!("domain_randomization[{key:?}]"), short_repr(v), "a (low, high) pair of factors"));
    }
    Ok([x[0], x[1]])
}

fn randomization_arg(obj: &Bound<'_, PyAny>) -> PyResult<DomainRandomization> {
    let d = obj.cast::<PyDict>().map_err(|_| invalid("domain_randomization", short_repr(obj), "a dict with keys mass, friction, drag, added_mass, current"))?;
    let mut dr = DomainRandomization::default();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| invalid("domain_randomization key", short_repr(&k), "a string"))?;
        if v.is_none() {
            continue;
        }
        match key.as_str() {
            "mass" => dr.mass = Some(range2(&v, &key)?),
            "friction" => dr.friction = Some(range2(&v, &key)?),
            "drag" => dr.drag = Some(range2(&v, &key)?),
            "added_mass" => dr.added_mass = Some(range2(&v, &key)?),
            "current" => {
                let c = per_joint(Some(&v), "domain_randomization[\"current\"]", 3, 0.0)?;
                dr.current = Some([c[0], c[1], c[2]]);
            }
            other => {
                return Err(invalid(
                    "domain_randomization key",
                    format!("{other:?}"),
                    "one of \"mass\", \"friction\", \"drag\", \"added_mass\", \"current\"",
                ))
            }
        }
    }
    dr.validate().map_err(to_py)?;
    Ok(dr)
}

fn trajectory_arg(obj: &Bound<'_, PyAny>) -> PyResult<TrajectorySource> {
    if let Ok(t) = obj.cast::<FourierTrajectory>() {
        return Ok(TrajectorySource::Fixed(t.get().inner.clone()));
    }
    if let Ok(r) = obj.cast::<RandomFourierTrajectories>() {
        return Ok(TrajectorySource::Random(r.get().inner.clone()));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return match s.to_str()? {
            "paper_tracking" => Ok(TrajectorySource::Fixed(core::FourierTrajectory::paper_tracking())),
            "paper_excitation" => Ok(TrajectorySource::Fixed(core::FourierTrajectory::paper_excitation())),
            "random" => Ok(TrajectorySource::Random(RandomFourier::paper())),
            other => Err(invalid(
                "trajectory",
                format!("{other:?}"),
                "a FourierTrajectory, a RandomFourierTrajectories, or \"paper_tracking\", \"paper_excitation\", \"random\"",
            )),
        };
    }
    Err(invalid("trajectory", short_repr(obj), "a FourierTrajectory, a RandomFourierTrajectories or a name"))
}

/// The disturbance from a kind name (or a `Disturbance`), a scale and the kind's parameters.
/// For a name, the base scale per joint is the paper's σ on a 6-joint arm, 4 % of τ_max on
/// others; a float `scale` multiplies it, an array replaces it (N·m).
/// The largest disturbance scale accepted per joint (N·m): far beyond any actuator (the
/// paper arm's τ_max ≤ 500 N·m), small enough that no product in the dynamics overflows.
const MAX_DISTURBANCE_SCALE: f64 = 1e6;

fn check_scale(sigma: &[f64]) -> PyResult<()> {
    if let Some(s) = sigma.iter().find(|s| !(s.is_finite() && **s <= MAX_DISTURBANCE_SCALE)) {
        return Err(invalid("disturbance_scale", format!("{s} N·m"), "a disturbance scale of at most 1e6 N·m per joint"));
    }
    Ok(())
}

fn disturbance_arg(model: &Model, kind: &Bound<'_, PyAny>, scale: Option<&Bound<'_, PyAny>>, params: Option<Vec<f64>>) -> PyResult<core::Disturbance> {
    let d = disturbance_arg_unchecked(model, kind, scale, params)?;
    for c in &d.components {
        check_scale(&c.scale)?;
    }
    Ok(d)
}

fn disturbance_arg_unchecked(model: &Model, kind: &Bound<'_, PyAny>, scale: Option<&Bound<'_, PyAny>>, params: Option<Vec<f64>>) -> PyResult<core::Disturbance> {
    let n = model.dof();
    if let Ok(d) = kind.cast::<Disturbance>() {
        let mut d = d.get().inner.clone();
        if let Some(s) = scale {
            let k: f64 = s.extract().map_err(|_| invalid("disturbance_scale", short_repr(s), "a float factor with a Disturbance object"))?;
            if !(k >= 0.0 && k.is_finite()) {
                return Err(invalid("disturbance_scale", k.to_string(), "a finite factor ≥ 0"));
            }
            d = d.scaled(k);
        }
        return Ok(d);
    }
    if kind.is_none() {
        return Ok(core::Disturbance::none());
    }
    let name: String = kind.extract().map_err(|_| invalid("disturbance", short_repr(kind), "a kind name, a Disturbance or None"))?;
    if name == "none" {
        return Ok(core::Disturbance::none());
    }
    let base: Vec<f64> = if n == PAPER_SIGMA.len() { PAPER_SIGMA.to_vec() } else { model.torque_limits().iter().map(|t| 0.04 * t).collect() };
    let sigma = match scale {
        None => base,
        Some(s) => {
            if let Ok(k) = s.extract::<f64>() {
                if !(k >= 0.0 && k.is_finite()) {
                    return Err(invalid("disturbance_scale", k.to_string(), "a finite factor ≥ 0"));
                }
                base.iter().map(|b| b * k).collect()
            } else {
                let v = convert::vec_n(s, "disturbance_scale", n)?;
                if v.iter().any(|x| *x < 0.0) {
                    return Err(invalid("disturbance_scale", format!("{v:?}"), "scales ≥ 0 N·m"));
                }
                v
            }
        }
    };
    let params = params.unwrap_or_else(|| match name.as_str() {
        "held" => vec![0.1],
        "ou" => vec![0.1],
        "impulse" => vec![5.0, 0.1],
        "step" => vec![5.0],
        "periodic" => vec![0.5, 0.0],
        _ => vec![],
    });
    let c = core::DisturbanceComponent::by_name(&name, sigma, None, &params).map_err(to_py)?;
    Ok(core::Disturbance { components: vec![c] })
}

/// Keyword arguments shared by `_Env` and `_BatchEnv` (None keeps the scenario default).
#[derive(Default)]
struct Kwargs<'py> {
    frame_skip: Option<usize>,
    episode_duration: Option<f64>,
    max_episode_steps: Option<usize>,
    trajectory: Option<Bound<'py, PyAny>>,
    disturbance_scale: Option<Bound<'py, PyAny>>,
    disturbance_params: Option<Vec<f64>>,
    temperature: Option<Bound<'py, PyAny>>,
    hydrodynamics: Option<bool>,
    buoyancy: Option<bool>,
    friction: Option<bool>,
    current: Option<Bound<'py, PyAny>>,
    tracking_weight: Option<Bound<'py, PyAny>>,
    effort_weight: Option<f64>,
    observation_noise: Option<Bound<'py, PyAny>>,
    preview: Option<usize>,
    preview_interval: Option<f64>,
    domain_randomization: Option<Bound<'py, PyAny>>,
    terminate_on_joint_limit: Option<bool>,
}

/// `d[key]` as T (None if absent or None), with an error naming the key and what it expects.
fn item<'py, T: for<'a> FromPyObject<'a, 'py>>(d: &Bound<'py, PyDict>, key: &str, expected: &str) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract::<T>().map(Some).map_err(|_| invalid(key, short_repr(&v), expected)),
    }
}

fn any_item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(d.get_item(key)?.filter(|v| !v.is_none()))
}

impl<'py> Kwargs<'py> {
    fn from_dict(d: &Bound<'py, PyDict>) -> PyResult<Self> {
        let bool_ = "True or False";
        Ok(Kwargs {
            frame_skip: item(d, "frame_skip", "an integer ≥ 1")?,
            episode_duration: item(d, "episode_duration", "a duration in seconds")?,
            max_episode_steps: item(d, "max_episode_steps", "an integer ≥ 1")?,
            trajectory: any_item(d, "trajectory")?,
            disturbance_scale: any_item(d, "disturbance_scale")?,
            disturbance_params: item(d, "disturbance_params", "a sequence of floats (the kind's parameters)")?,
            temperature: any_item(d, "temperature")?,
            hydrodynamics: item(d, "hydrodynamics", bool_)?,
            buoyancy: item(d, "buoyancy", bool_)?,
            friction: item(d, "friction", bool_)?,
            current: any_item(d, "current")?,
            tracking_weight: any_item(d, "tracking_weight")?,
            effort_weight: item(d, "effort_weight", "a weight ≥ 0")?,
            observation_noise: any_item(d, "observation_noise")?,
            preview: item(d, "preview", "an integer ≥ 0 (number of future reference positions)")?,
            preview_interval: item(d, "preview_interval", "a time in seconds")?,
            domain_randomization: any_item(d, "domain_randomization")?,
            terminate_on_joint_limit: item(d, "terminate_on_joint_limit", bool_)?,
        })
    }
}

const KWARGS: [&str; 20] = [
    "hydrodynamic_info",
    "frame_skip",
    "episode_duration",
    "max_episode_steps",
    "trajectory",
    "disturbance",
    "disturbance_scale",
    "disturbance_params",
    "temperature",
    "hydrodynamics",
    "buoyancy",
    "friction",
    "current",
    "tracking_weight",
    "effort_weight",
    "observation_noise",
    "preview",
    "preview_interval",
    "domain_randomization",
    "terminate_on_joint_limit",
];

fn build<'py>(py: Python<'py>, model: &Arc<Model>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<(Arc<Model>, ScenarioConfig)> {
    // `disturbance=None` means "no disturbance"; an absent key means the default.
    let dist_obj = match kwargs {
        Some(d) => d.get_item("disturbance")?,
        None => None,
    };
    let k: Kwargs = match kwargs {
        None => Kwargs::default(),
        Some(d) => {
            for key in d.keys() {
                let s: String = key.extract()?;
                if !KWARGS.contains(&s.as_str()) {
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!("unexpected keyword argument {s:?}")));
                }
            }
            Kwargs::from_dict(d)?
        }
    };
    let n = model.dof();
    let mut c = ScenarioConfig::paper();
    c.reward = uwarm_envs::RewardConfig::default_for(n);
    if let Some(v) = k.frame_skip {
        c.frame_skip = v;
    }
    if let Some(v) = k.episode_duration {
        c.episode_duration = v;
    }
    c.max_episode_steps = k.max_episode_steps;
    if let Some(t) = &k.trajectory {
        c.trajectory = trajectory_arg(t)?;
    }
    let mut eff: Effects = model.effects;
    if let Some(h) = k.hydrodynamics {
        eff.drag = h;
        eff.added_mass = h;
    }
    if let Some(b) = k.buoyancy {
        eff.buoyancy = b;
    }
    if let Some(f) = k.friction {
        eff.friction = f;
    }
    if eff != model.effects {
        c.effects = Some(eff);
    }
    if let Some(cur) = &k.current {
        let v = convert::vec_n(cur, "current", 3)?;
        c.current = Some([v[0], v[1], v[2]]);
    }
    let paper_default = c.disturbance.clone();
    c.disturbance = match &dist_obj {
        Some(d) => disturbance_arg(model, d, k.disturbance_scale.as_ref(), k.disturbance_params.clone())?,
        None => {
            if k.disturbance_scale.is_some() || k.disturbance_params.is_some() || n != PAPER_SIGMA.len() {
                let gaussian = PyString::new(py, "gaussian");
                disturbance_arg(model, gaussian.as_any(), k.disturbance_scale.as_ref(), k.disturbance_params.clone())?
            } else {
                paper_default
            }
        }
    };
    if let Some(t) = &k.temperature {
        c.temperature = Some(schedule_arg(Some(t))?);
    }
    if let Some(w) = &k.tracking_weight {
        c.reward.tracking_weight = per_joint(Some(w), "tracking_weight", n, 0.0)?;
    }
    if let Some(v) = k.effort_weight {
        c.reward.effort_weight = v;
    }
    if let Some(o) = &k.observation_noise {
        c.observation_noise = match o.extract::<f64>() {
            Ok(x) => vec![x],
            Err(_) => convert::to_vec(o, "observation_noise")?,
        };
    }
    if let Some(p) = k.preview {
        c.preview.count = p;
    }
    if let Some(p) = k.preview_interval {
        c.preview.interval = p;
    }
    if let Some(d) = &k.domain_randomization {
        c.randomization = randomization_arg(d)?;
    }
    if let Some(t) = k.terminate_on_joint_limit {
        c.terminate_on_joint_limit = t;
    }
    Ok((model.clone(), c))
}

/// `hydrodynamic_info` (default False): compute info["hydrodynamic_torque"] (one more
/// inverse-dynamics pass per simulator step, about a third of the physics step); False (the
/// default) leaves the key out.
fn hydro_flag(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<bool> {
    match kwargs {
        Some(d) => Ok(item::<bool>(d, "hydrodynamic_info", "True or False")?.unwrap_or(false)),
        None => Ok(false),
    }
}

fn info_dict<'py>(py: Python<'py>, template: &mut Option<(bool, Py<PyDict>)>, i: &uwarm_envs::StepInfo, hydro: bool) -> PyResult<Bound<'py, PyDict>> {
    // From the second step on, a copy of the first step's dict, whose values are all replaced:
    // CPython copies a small dict's key table as it is, so no key is hashed, inserted or resized
    // per step (the keys are interned, in their order).
    let reused = template.as_ref().filter(|(h, _)| *h == hydro).map(|(_, t)| t.bind(py).copy()).transpose()?;
    let first = reused.is_none();
    let d = reused.unwrap_or_else(|| PyDict::new(py));
    d.set_item(pyo3::intern!(py, "tracking_error"), PyArray1::from_slice(py, &i.tracking_error))?;
    d.set_item(pyo3::intern!(py, "tau"), PyArray1::from_slice(py, &i.tau))?;
    d.set_item(pyo3::intern!(py, "disturbance_torque"), PyArray1::from_slice(py, &i.disturbance_torque))?;
    d.set_item(pyo3::intern!(py, "friction_torque"), PyArray1::from_slice(py, &i.friction_torque))?;
    if hydro {
        d.set_item(pyo3::intern!(py, "hydrodynamic_torque"), PyArray1::from_slice(py, &i.hydrodynamic_torque))?;
    }
    d.set_item(pyo3::intern!(py, "reward_tracking"), i.reward_tracking)?;
    d.set_item(pyo3::intern!(py, "reward_effort"), i.reward_effort)?;
    if first {
        *template = Some((hydro, d.copy()?.unbind()));
    }
    Ok(d)
}

/// Read a 1-D action of `n` floats (float64 or float32 numpy arrays on the fast path).
fn read_action(obj: &Bound<'_, PyAny>, n: usize, buf: &mut convert::Buf) -> PyResult<()> {
    if let Ok(arr) = obj.cast::<PyArray1<f32>>() {
        // SAFETY: as in `convert::read_into`: the values are copied out at once with the GIL
        // held, skipping the dynamic borrow bookkeeping of `readonly()`; a contiguous array
        // only (a strided one takes the general path).
        if let Ok(s) = unsafe { arr.as_slice() } {
            if s.len() != n {
                return Err(to_py(core::Error::SizeMismatch { name: "action".into(), expected: n, got: s.len() }));
            }
            for (b, x) in buf.iter_mut().zip(s.iter()) {
                *b = *x as f64;
            }
            return core::error::check_finite("action", &buf[..n]).map_err(to_py);
        }
    }
    if let Ok(arr) = obj.cast::<numpy::PyUntypedArray>() {
        // A numpy action must hold floats or integers (not bools, complex numbers or objects).
        let dtype = arr.dtype();
        if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
            return Err(to_py(core::Error::InvalidParameter {
                name: "action dtype".into(),
                value: dtype.str().map(|s| s.to_string()).unwrap_or_default(),
                expected: format!("a float (or integer) array of shape ({n},)"),
            }));
        }
        if arr.ndim() != 1 {
            return Err(to_py(core::Error::InvalidParameter {
                name: "action".into(),
                value: format!("an array of shape {:?}", arr.shape()),
                expected: format!("shape ({n},)"),
            }));
        }
    }
    convert::read_into(obj, "action", n, buf)
}

/// One environment (the Rust side of `underwater_arm.envs.UnderwaterArmEnv`).
#[pyclass(module = "underwater_arm._core")]
pub struct _Env {
    env: Env,
    obs: Vec<f64>,
    /// A copy of the first step's info dict, whose keys later steps reuse ([`info_dict`]), with
    /// the hydrodynamic flag it was made for.
    info_template: Option<(bool, Py<PyDict>)>,
}

#[pymethods]
impl _Env {
    #[new]
    #[pyo3(signature = (model, **kwargs))]
    fn new(model: &Bound<'_, ArmModel>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let env = make_env(model, kwargs)?;
        let obs = vec![0.0; env.obs_dim()];
        Ok(_Env { env, obs, info_template: None })
    }
    /// Start an episode (seed None: the next seed of the chain) and return obs₀.
    #[pyo3(signature = (seed = None, trajectory = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<&Bound<'py, PyAny>>, trajectory: Option<PyRef<'py, FourierTrajectory>>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let seed = opt_seed_arg(seed, "seed")?;
        let t = trajectory.as_ref().map(|t| &t.inner);
        self.env.reset(seed, t, &mut self.obs).map_err(to_py)?;
        Ok(PyArray1::from_slice(py, &self.obs))
    }
    /// One step: (obs, reward, terminated, truncated, info).
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.env.dof();
        let mut a: convert::Buf = [0.0; core::model::MAX_DOF];
        read_action(action, n, &mut a)?;
        let r = self.env.step(&a[..n], &mut self.obs).map_err(to_py)?;
        let obs = PyArray1::from_slice(py, &self.obs);
        let info = info_dict(py, &mut self.info_template, &self.env.info, self.env.compute_hydrodynamics)?;
        (obs, r.reward, r.terminated, r.truncated, info).into_pyobject(py)
    }
    /// The running state as bytes (simulator state, RNG streams, time, temperature,
    /// trajectory, episode counters, last info): `set_state` on an env built with the same
    /// arguments continues bit-identically.
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        pyo3::types::PyBytes::new(py, &self.env.snapshot())
    }
    /// Continue from `get_state()` bytes of an env built with the same arguments.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        self.env.restore(state).map_err(to_py)
    }
    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.env.dof()
    }
    /// Observation length.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.env.obs_dim()
    }
    /// Upper observation bounds (lower = −upper).
    #[getter]
    fn observation_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.env.observation_high())
    }
    /// Steps per episode.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.env.episode_steps()
    }
    /// Steps since reset.
    #[getter]
    fn steps(&self) -> usize {
        self.env.steps()
    }
    /// Control period (s).
    #[getter]
    fn control_period(&self) -> f64 {
        self.env.control_period()
    }
    /// Simulation time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.env.time()
    }
    /// Joint temperature now (°C), not observed.
    #[getter]
    fn temperature(&self) -> f64 {
        self.env.temperature()
    }
    /// Seed of the current episode.
    #[getter]
    fn episode_seed(&self) -> u64 {
        self.env.episode_seed()
    }
    /// Torque limits τ_max (N·m).
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.env.nominal_model().torque_limits())
    }
    /// The model of the current episode (randomised if domain randomisation is on).
    #[getter]
    fn model(&self) -> ArmModel {
        ArmModel::wrap((**self.env.model()).clone())
    }
    /// The current episode's reference trajectory.
    #[getter]
    fn trajectory(&self) -> FourierTrajectory {
        FourierTrajectory { inner: self.env.trajectory().clone() }
    }
    /// Joint positions now (rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.env.simulator().state.q.as_slice())
    }
    /// Whether step() is allowed ("running"), or "not_reset" / "done".
    #[getter]
    fn status(&self) -> &'static str {
        match self.env.status() {
            uwarm_envs::Status::NotReset => "not_reset",
            uwarm_envs::Status::Running => "running",
            uwarm_envs::Status::Done => "done",
        }
    }
    /// Whether the last step diverged.
    #[getter]
    fn diverged(&self) -> bool {
        self.env.info.diverged
    }
    /// Whether the last step left the joint limits.
    #[getter]
    fn joint_limit_violated(&self) -> bool {
        self.env.info.joint_limit_violated
    }
}

/// N environments stepped in one call on a thread pool (the Rust side of
/// `underwater_arm.envs.UnderwaterArmVectorEnv`).
#[pyclass(module = "underwater_arm._core")]
pub struct _BatchEnv {
    batch: BatchEnv,
    hydro: bool,
    /// The output arrays reused by `step(copy=False)`, made on first use.
    bufs: Option<StepBufs>,
}

/// Output arrays of one batched step: obs, reward, terminated, truncated, has_info, the five
/// N × dof info arrays, reward_tracking, reward_effort.
struct StepBufs {
    obs: Py<PyArray2<f64>>,
    reward: Py<PyArray1<f64>>,
    flags: [Py<PyArray1<bool>>; 3],
    joints: [Py<PyArray2<f64>>; 5],
    terms: [Py<PyArray1<f64>>; 2],
}

impl StepBufs {
    fn new(py: Python<'_>, n: usize, d: usize, dof: usize) -> Self {
        let f = || PyArray1::<bool>::zeros(py, n, false).unbind();
        let m = || PyArray2::<f64>::zeros(py, [n, dof], false).unbind();
        let r = || PyArray1::<f64>::zeros(py, n, false).unbind();
        StepBufs { obs: PyArray2::<f64>::zeros(py, [n, d], false).unbind(), reward: r(), flags: [f(), f(), f()], joints: [m(), m(), m(), m(), m()], terms: [r(), r()] }
    }
}

#[pymethods]
impl _BatchEnv {
    #[new]
    #[pyo3(signature = (model, num_envs, num_threads = None, **kwargs))]
    fn new(model: &Bound<'_, ArmModel>, num_envs: &Bound<'_, PyAny>, num_threads: Option<&Bound<'_, PyAny>>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let count = |o: &Bound<'_, PyAny>, name: &str, expected: &str| -> PyResult<usize> {
            if o.is_instance_of::<pyo3::types::PyBool>() || !o.is_instance_of::<pyo3::types::PyInt>() && !o.hasattr("__index__")? {
                return Err(invalid(name, short_repr(o), expected));
            }
            o.extract::<usize>().map_err(|_| invalid(name, short_repr(o), expected))
        };
        let num_envs = count(num_envs, "num_envs", "an integer from 1 to 2²⁰ environments")?;
        let num_threads = match num_threads {
            Some(t) if !t.is_none() => Some(count(t, "num_threads", "an integer from 1 to 1024 threads, or None")?),
            _ => None,
        };
        let (m, c) = build(model.py(), &model.get().model, kwargs)?;
        let mut batch = BatchEnv::new(m, c, num_envs, num_threads).map_err(to_py)?;
        let hydro = hydro_flag(kwargs)?;
        batch.set_compute_hydrodynamics(hydro);
        Ok(_BatchEnv { batch, hydro, bufs: None })
    }
    /// Reset every env (`seeds`: one int or None per env) and return obs (N × obs_dim).
    #[pyo3(signature = (seeds, trajectory = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seeds: &Bound<'py, PyAny>, trajectory: Option<PyRef<'py, FourierTrajectory>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let seeds: Vec<Option<u64>> = seeds
            .try_iter()
            .map_err(|_| invalid("seed", short_repr(seeds), "a list of one seed (or None) per env"))?
            .enumerate()
            .map(|(i, x)| opt_seed_arg(Some(&x?), &format!("seed[{i}]")))
            .collect::<PyResult<_>>()?;
        let (n, d) = (self.batch.num_envs(), self.batch.obs_dim());
        let obs = PyArray2::<f64>::zeros(py, [n, d], false);
        // SAFETY: `obs` was just created here and is referenced nowhere else.
        let o = unsafe { obs.as_slice_mut() }.expect("new arrays are contiguous");
        let t = trajectory.as_ref().map(|t| t.inner.clone());
        let batch = &mut self.batch;
        py.detach(|| batch.reset(&seeds, t.as_ref(), o)).map_err(to_py)?;
        Ok(obs)
    }
    /// Step every env with actions (N × dof): (obs, reward, terminated, truncated, info),
    /// info as Gymnasium vector info (arrays plus "_key" masks). NEXT_STEP autoreset.
    /// `copy=False` writes into the same arrays every step (as SyncVectorEnv(copy=False)): no
    /// allocation, but the arrays of the last step are overwritten by the next.
    #[pyo3(signature = (actions, copy = true))]
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>, copy: bool) -> PyResult<Bound<'py, PyTuple>> {
        let (n, d, dof) = (self.batch.num_envs(), self.batch.obs_dim(), self.batch.dof());
        let acts = batch_actions(actions, n, dof)?;
        let fresh;
        let b = if copy {
            fresh = StepBufs::new(py, n, d, dof);
            &fresh
        } else {
            self.bufs.get_or_insert_with(|| StepBufs::new(py, n, d, dof))
        };
        let obs = b.obs.bind(py).clone();
        let reward = b.reward.bind(py).clone();
        let [term, trunc, has] = b.flags.each_ref().map(|a| a.bind(py).clone());
        let [e, t, dist, f, h] = b.joints.each_ref().map(|a| a.bind(py).clone());
        let [rt, re] = b.terms.each_ref().map(|a| a.bind(py).clone());
        // SAFETY: the arrays are contiguous and owned by this object: either made just now and
        // referenced nowhere else until returned, or (copy=False) the reused output arrays,
        // which by contract are rewritten by every step while the caller holds the GIL.
        let out = unsafe {
            BatchOut {
                obs: obs.as_slice_mut().expect("contiguous"),
                reward: reward.as_slice_mut().expect("contiguous"),
                terminated: term.as_slice_mut().expect("contiguous"),
                truncated: trunc.as_slice_mut().expect("contiguous"),
                has_info: has.as_slice_mut().expect("contiguous"),
                tracking_error: e.as_slice_mut().expect("contiguous"),
                tau: t.as_slice_mut().expect("contiguous"),
                disturbance_torque: dist.as_slice_mut().expect("contiguous"),
                friction_torque: f.as_slice_mut().expect("contiguous"),
                hydrodynamic_torque: h.as_slice_mut().expect("contiguous"),
                reward_tracking: rt.as_slice_mut().expect("contiguous"),
                reward_effort: re.as_slice_mut().expect("contiguous"),
            }
        };
        let batch = &mut self.batch;
        py.detach(|| batch.step(&acts, out)).map_err(to_py)?;
        let info = PyDict::new(py);
        // Gymnasium's vector info: no key at all when no env has info this step (every env
        // autoreset), as SyncVectorEnv returns.
        let any_info = unsafe { has.as_slice() }.expect("contiguous").iter().any(|h| *h);
        // Interned keys (and their "_" mask keys): no string is made per step.
        for (idx, (k, mk, v)) in [
            (pyo3::intern!(py, "tracking_error"), pyo3::intern!(py, "_tracking_error"), e.into_any()),
            (pyo3::intern!(py, "tau"), pyo3::intern!(py, "_tau"), t.into_any()),
            (pyo3::intern!(py, "disturbance_torque"), pyo3::intern!(py, "_disturbance_torque"), dist.into_any()),
            (pyo3::intern!(py, "friction_torque"), pyo3::intern!(py, "_friction_torque"), f.into_any()),
            (pyo3::intern!(py, "hydrodynamic_torque"), pyo3::intern!(py, "_hydrodynamic_torque"), h.into_any()),
            (pyo3::intern!(py, "reward_tracking"), pyo3::intern!(py, "_reward_tracking"), rt.into_any()),
            (pyo3::intern!(py, "reward_effort"), pyo3::intern!(py, "_reward_effort"), re.into_any()),
        ]
        .into_iter()
        .enumerate()
        {
            const HYDRO: usize = 4; // the hydrodynamic_torque row: only when it is computed
            if !any_info || (idx == HYDRO && !self.hydro) {
                continue;
            }
            info.set_item(k, v)?;
            info.set_item(mk, has.clone())?;
        }
        (obs, reward, term, trunc, info).into_pyobject(py)
    }
    /// Reset the envs with `mask[i]` True (seeds: one int or None per env), writing their rows
    /// of `obs` (N × obs_dim float64, C-contiguous) in place; the others are untouched.
    #[pyo3(signature = (mask, seeds, obs, trajectory = None))]
    fn reset_masked(&mut self, py: Python<'_>, mask: Vec<bool>, seeds: &Bound<'_, PyAny>, obs: &Bound<'_, PyAny>, trajectory: Option<PyRef<'_, FourierTrajectory>>) -> PyResult<()> {
        let obs = obs_arg(obs, self.batch.num_envs(), self.batch.obs_dim())?;
        let seeds: Vec<Option<u64>> = seeds
            .try_iter()
            .map_err(|_| invalid("seed", short_repr(seeds), "a list of one seed (or None) per env"))?
            .enumerate()
            .map(|(i, x)| opt_seed_arg(Some(&x?), &format!("seed[{i}]")))
            .collect::<PyResult<_>>()?;
        let mut rw = obs.try_readwrite().map_err(|e| invalid("obs", e.to_string(), "a writeable float64 array"))?;
        let o = rw.as_slice_mut().map_err(|_| invalid("obs", "a non-contiguous array".into(), "a C-contiguous (N, obs_dim) float64 array"))?;
        let t = trajectory.as_ref().map(|t| t.inner.clone());
        let batch = &mut self.batch;
        py.detach(|| batch.reset_masked(&mask, &seeds, t.as_ref(), o)).map_err(to_py)
    }
    /// NEXT_STEP autoreset on (default) or off (Gymnasium's DISABLED mode: stepping an env
    /// that ended raises StateError).
    fn set_autoreset(&mut self, on: bool) {
        self.batch.set_autoreset(on);
    }
    /// Reset now every env that ended on the last step, writing its row of `obs` (N × obs_dim,
    /// float64, C-contiguous) in place (SB3's same-step autoreset).
    fn reset_done(&mut self, py: Python<'_>, obs: &Bound<'_, PyAny>) -> PyResult<()> {
        let obs = obs_arg(obs, self.batch.num_envs(), self.batch.obs_dim())?;
        let mut rw = obs.try_readwrite().map_err(|e| invalid("obs", e.to_string(), "a writeable float64 array"))?;
        let o = rw.as_slice_mut().map_err(|_| invalid("obs", "a non-contiguous array".into(), "a C-contiguous (N, obs_dim) float64 array"))?;
        let batch = &mut self.batch;
        py.detach(|| batch.reset_done(o)).map_err(to_py)
    }
    /// Benchmark helper: `steps` batched steps with the same actions (N × dof) entirely in Rust
    /// (GIL released, no Python object per step, autoresets included); returns the wall time in
    /// seconds. Used by benchmarks/bench_env.py to split the cost of a
    /// step between the engine and the Python boundary.
    fn bench_steps(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>, steps: usize) -> PyResult<f64> {
        let (n, d, dof) = (self.batch.num_envs(), self.batch.obs_dim(), self.batch.dof());
        let acts = batch_actions(actions, n, dof)?;
        let mut obs = vec![0.0; n * d];
        let (mut rew, mut te, mut tr, mut hi) = (vec![0.0; n], vec![false; n], vec![false; n], vec![false; n]);
        let mut m = vec![vec![0.0; n * dof]; 5];
        let (mut rt, mut re) = (vec![0.0; n], vec![0.0; n]);
        let batch = &mut self.batch;
        py.detach(|| {
            let t = std::time::Instant::now();
            for _ in 0..steps {
                let [e, tq, dt, f, h] = &mut m[..] else { unreachable!() };
                batch.step(
                    &acts,
                    BatchOut {
                        obs: &mut obs,
                        reward: &mut rew,
                        terminated: &mut te,
                        truncated: &mut tr,
                        has_info: &mut hi,
                        tracking_error: e,
                        tau: tq,
                        disturbance_torque: dt,
                        friction_torque: f,
                        hydrodynamic_torque: h,
                        reward_tracking: &mut rt,
                        reward_effort: &mut re,
                    },
                )?;
            }
            Ok(t.elapsed().as_secs_f64())
        })
        .map_err(to_py)
    }
    /// Every env's running state and the autoreset flags as bytes (see `_Env.get_state`).
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        pyo3::types::PyBytes::new(py, &self.batch.snapshot())
    }
    /// Continue from `get_state()` bytes of a batch built with the same arguments.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        self.batch.restore(state).map_err(to_py)
    }
    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.num_envs()
    }
    /// Threads of the pool.
    #[getter]
    fn num_threads(&self) -> usize {
        self.batch.num_threads()
    }
    /// Joints per env.
    #[getter]
    fn dof(&self) -> usize {
        self.batch.dof()
    }
    /// Observation length per env.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.batch.obs_dim()
    }
    /// Upper observation bounds (lower = −upper).
    #[getter]
    fn observation_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.batch.envs()[0].observation_high())
    }
    /// Steps per episode.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.batch.envs()[0].episode_steps()
    }
    /// Control period (s).
    #[getter]
    fn control_period(&self) -> f64 {
        self.batch.envs()[0].control_period()
    }
    /// Torque limits τ_max (N·m).
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.batch.envs()[0].nominal_model().torque_limits())
    }
    /// Joint positions of every env (N × dof, rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.batch.envs().iter().map(|e| e.simulator().state.q.as_slice().to_vec()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    }
    /// The reference trajectory of env i.
    fn trajectory(&self, i: usize) -> PyResult<FourierTrajectory> {
        let envs = self.batch.envs();
        let e = envs.get(i).ok_or_else(|| invalid("index", i.to_string(), &format!("an env index below {}", envs.len())))?;
        Ok(FourierTrajectory { inner: e.trajectory().clone() })
    }
}

/// The `obs` buffer of `reset_done`/`reset_masked`: a writeable C-contiguous float64 numpy
/// array of shape (n, d), with a message saying so for anything else.
fn obs_arg<'py>(obj: &Bound<'py, PyAny>, n: usize, d: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let expected = format!("a writeable C-contiguous float64 numpy array of shape ({n}, {d})");
    let got = match obj.cast::<numpy::PyUntypedArray>() {
        Ok(a) => format!("an array of dtype {} and shape {:?}", a.dtype(), a.shape()),
        Err(_) => short_repr(obj),
    };
    let a = obj.cast::<PyArray2<f64>>().map_err(|_| invalid("obs", got.clone(), &expected))?;
    if a.shape() != [n, d] || !a.is_c_contiguous() {
        return Err(invalid("obs", got, &expected));
    }
    Ok(a.clone())
}

fn batch_actions(obj: &Bound<'_, PyAny>, n: usize, dof: usize) -> PyResult<Vec<f64>> {
    let shape_err = |got: String| {
        to_py(core::Error::InvalidParameter { name: "actions".into(), value: got, expected: format!("an array of shape ({n}, {dof})") })
    };
    let v: Vec<f64> = if let Ok(a) = obj.cast::<PyArray2<f64>>() {
        let ro = a.readonly();
        let arr = ro.as_array();
        if arr.shape() != [n, dof] {
            return Err(shape_err(format!("shape {:?}", arr.shape())));
        }
        match ro.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => arr.iter().copied().collect(),
        }
    } else if let Ok(a) = obj.cast::<PyArray2<f32>>() {
        let ro = a.readonly();
        let arr = ro.as_array();
        if arr.shape() != [n, dof] {
            return Err(shape_err(format!("shape {:?}", arr.shape())));
        }
        arr.iter().map(|x| *x as f64).collect()
    } else {
        let np = obj.py().import("numpy")?;
        let a = np
            .call_method1("asarray", (obj, "float64"))
            .map_err(|_| invalid("actions", short_repr(obj), &format!("an array of shape ({n}, {dof}) of floats")))?;
        let a = a.cast::<PyArray2<f64>>().map_err(|_| shape_err(short_repr(obj)))?;
        let ro = a.readonly();
        let arr = ro.as_array();
        if arr.shape() != [n, dof] {
            return Err(shape_err(format!("shape {:?}", arr.shape())));
        }
        arr.iter().copied().collect()
    };
    core::error::check_finite("actions", &v).map_err(to_py)?;
    Ok(v)
}

/// The Rust env of `model` and the env keywords (the scenario of `_Env(model, **kwargs)`),
/// with `hydrodynamic_info` applied.
pub(crate) fn make_env(model: &Bound<'_, ArmModel>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Env> {
    let (m, c) = build(model.py(), &model.get().model, kwargs)?;
    let mut env = Env::new(m, c).map_err(to_py)?;
    env.compute_hydrodynamics = hydro_flag(kwargs)?;
    Ok(env)
}

const SEED_EXPECTED: &str = "an integer from 0 to 2⁶⁴ − 1";

/// One seed: a Python or numpy integer in [0, 2⁶⁴); anything else is an
/// `InvalidParameterError` naming `name` (never a bare OverflowError or TypeError).
pub(crate) fn seed_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    use pyo3::types::{PyBool, PyInt};
    if obj.is_instance_of::<PyBool>() {
        return Err(invalid(name, short_repr(obj), SEED_EXPECTED));
    }
    let int = if obj.is_instance_of::<PyInt>() {
        obj.clone()
    } else if obj.hasattr("__index__")? {
        obj.call_method0("__index__").map_err(|_| invalid(name, short_repr(obj), SEED_EXPECTED))?
    } else {
        return Err(invalid(name, short_repr(obj), SEED_EXPECTED));
    };
    int.extract::<u64>().map_err(|_| invalid(name, short_repr(obj), SEED_EXPECTED))
}

/// An optional seed (None: the next seed of the chain).
pub(crate) fn opt_seed_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<u64>> {
    match obj {
        None => Ok(None),
        Some(o) if o.is_none() => Ok(None),
        Some(o) => seed_arg(o, name).map(Some),
    }
}

/// A sequence of seeds, each checked by [`seed_arg`] (the message names `name[i]`).
pub(crate) fn seed_list(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<u64>> {
    let it = obj.try_iter().map_err(|_| invalid(name, short_repr(obj), "a sequence of integers from 0 to 2⁶⁴ − 1"))?;
    it.enumerate().map(|(i, x)| seed_arg(&x?, &format!("{name}[{i}]"))).collect()
}

/// Register the env classes in `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<_Env>()?;
    m.add_class::<_BatchEnv>()?;
    m.add_class::<RandomFourierTrajectories>()?;
    Ok(())
}
