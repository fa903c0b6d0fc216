//! The episode [`State`] and the [`Simulator`]: the semi-implicit integrator of docs/model.md §7
//! with torque clipping, disturbance (§8), temperature schedule (§4) and divergence detection.
//!
//! One step at h = model.dt, zero-order hold on the torque:
//! (M + h·diag(∂τ_f/∂q̇)) Δq̇ = h(clip(τ, ±τ_max) + d − n(q, q̇) − τ_f(q̇_k, K));
//! q̇_{k+1} = q̇_k + Δq̇; q_{k+1} = q_k + h q̇_{k+1}.

use crate::disturbance::{Disturbance, DisturbanceState, TemperatureSchedule};
use crate::dynamics::{rnea_pass, Breakdown, Data};
use crate::error::{check_vec, Error, Result};
use crate::kernel::{self, LaneModels, Pass, StepOut, Varying, Workspace};
use crate::model::{Effects, Model, MAX_DOF};
use crate::scalar::{zeros, F64x4, F64x8, LANES};
use simba::simd::AutoSimd;
use std::cell::RefCell;
use std::sync::atomic::{AtomicU8, Ordering};
use nalgebra::{DVector, SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Semi-implicit in friction, symplectic Euler otherwise (docs/model.md §7, default).
    SemiImplicitEuler,
    /// Classical Runge–Kutta 4 on the full dynamics (explicit: use with small steps or with
    /// friction off; the friction slope reaches 10⁴ N·m·s/rad near 2 rad/s).
    Rk4,
}

/// The episode state: joint positions and velocities, time, temperature and the RNG stream.
#[derive(Debug, Clone)]
pub struct State {
    /// q (rad).
    pub q: DVector<f64>,
    /// q̇ (rad/s).
    pub qd: DVector<f64>,
    /// Time since reset (s).
    pub time: f64,
    /// Joint temperature K (°C) now.
    pub temperature: f64,
    /// The episode's own RNG stream (ChaCha8, seeded at reset).
    pub rng: ChaCha8Rng,
    /// Disturbance component states.
    pub disturbance_state: DisturbanceState,
    /// Steps since reset.
    pub steps: u64,
    /// Set when a step diverged; cleared by reset.
    pub diverged: bool,
}

/// What one step produced, besides the new state.
#[derive(Debug, Clone, Default)]
pub struct StepRecord {
    /// Torque applied after clipping (N·m).
    pub tau_applied: Vec<f64>,
    /// Disturbance torque d (N·m).
    pub disturbance: Vec<f64>,
    /// Friction torque actually applied, τ_f(q̇_k) + ∂τ_f/∂q̇ · Δq̇ (N·m).
    pub friction: Vec<f64>,
    /// q̈ of the step, Δq̇/h (rad/s²).
    pub qdd: Vec<f64>,
    /// State before the step (for the lazy breakdown).
    pub q_prev: Vec<f64>,
    /// q̇ before the step.
    pub qd_prev: Vec<f64>,
    /// Temperature during the step (°C).
    pub temperature: f64,
    /// A joint is outside its position limits after the step.
    pub joint_limit_violated: bool,
    /// Some command was clipped to ±τ_max.
    pub saturated: bool,
}

/// A simulator over a shared model.
#[derive(Debug, Clone)]
pub struct Simulator {
    /// The model (shared, immutable).
    pub model: Arc<Model>,
    /// Workspace.
    pub data: Data,
    /// Episode state.
    pub state: State,
    /// Disturbance.
    pub disturbance: Disturbance,
    /// Temperature schedule.
    pub temperature: TemperatureSchedule,
    /// Integrator.
    pub integrator: Integrator,
    /// The last step's record.
    pub last: StepRecord,
    /// (the model checked, the nominal model) of [`Simulator::set_pack_family`].
    family: Option<(Arc<Model>, Arc<Model>)>,
}

impl Simulator {
    /// A simulator at q = 0, no disturbance, constant 25 °C, seed 0.
    pub fn new(model: Arc<Model>) -> Self {
        let n = model.dof();
        let data = Data::new(&model);
        let disturbance = Disturbance::none();
        let state = State {
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            time: 0.0,
            temperature: 25.0,
            rng: ChaCha8Rng::seed_from_u64(0),
            disturbance_state: DisturbanceState::new(&disturbance),
            steps: 0,
            diverged: false,
        };
        let z = || vec![0.0; n];
        Simulator {
            model,
            data,
            state,
            disturbance,
            temperature: TemperatureSchedule::Constant(25.0),
            integrator: Integrator::SemiImplicitEuler,
            last: StepRecord {
                tau_applied: z(),
                disturbance: z(),
                friction: z(),
                qdd: z(),
                q_prev: z(),
                qd_prev: z(),
                ..Default::default()
            },
            family: None,
        }
    }

    /// Declare the simulator's model a variant of `nominal` that differs from it only in the
    /// constants domain randomisation draws ([`Model::pack_compatible`]), so that
    /// [`Simulator::step_pack`] packs it with other variants of the same `nominal`. Returns
    /// whether it is one (if not, it steps on its own, as before). Holds until the model is
    /// replaced: a simulator whose `model` is no longer the one checked is not packed this way.
    pub fn set_pack_family(&mut self, nominal: &Arc<Model>) -> bool {
        let ok = self.model.pack_compatible(nominal);
        self.family = ok.then(|| (self.model.clone(), nominal.clone()));
        ok
    }

    /// Whether these simulators step as the lanes of one pack in [`Simulator::step_pack`]: they
    /// integrate semi-implicitly and share one model, or their models are variants of one
    /// nominal model ([`Simulator::set_pack_family`]). (Packs also need the SIMD mode on.)
    pub fn can_pack<'a>(sims: impl Iterator<Item = &'a Simulator> + Clone) -> bool {
        sims.clone().all(|s| s.integrator == Integrator::SemiImplicitEuler)
            && one_water(sims.clone())
            && pack_kind(sims).is_some_and(|(same, variants)| same || variants)
    }

    /// The nominal model of [`Simulator::set_pack_family`], if it still holds.
    fn pack_nominal(&self) -> Option<&Arc<Model>> {
        self.family.as_ref().filter(|(m, _)| Arc::ptr_eq(m, &self.model)).map(|(_, n)| n)
    }

    /// Set the disturbance (checked against the model's dof).
    pub fn set_disturbance(&mut self, d: Disturbance) -> Result<()> {
        d.check_dof(self.model.dof())?;
        self.state.disturbance_state = DisturbanceState::new(&d);
        self.disturbance = d;
        Ok(())
    }

    /// Set the temperature schedule.
    pub fn set_temperature(&mut self, t: TemperatureSchedule) -> Result<()> {
        self.model.check_temperature_schedule(&t)?;
        self.temperature = t;
        Ok(())
    }

    /// Start an episode: RNG seeded with `seed`, state (q, q̇), t = 0.
    pub fn reset(&mut self, seed: u64, q: &[f64], qd: &[f64]) -> Result<()> {
        let n = self.model.dof();
        check_vec("q", q, n)?;
        check_vec("qd", qd, n)?;
        self.state.q.copy_from_slice(q);
        self.state.qd.copy_from_slice(qd);
        self.state.time = 0.0;
        self.state.steps = 0;
        self.state.diverged = false;
        self.state.rng = ChaCha8Rng::seed_from_u64(seed);
        self.state.temperature = self.temperature.at(0.0);
        self.state.disturbance_state.reset(&self.disturbance, &mut self.state.rng);
        self.last.tau_applied.fill(0.0);
        self.last.disturbance.fill(0.0);
        self.last.friction.fill(0.0);
        self.last.qdd.fill(0.0);
        Ok(())
    }

    /// Advance one step of model.dt under the commanded torque `tau` (N·m). The state lands in
    /// `self.state`, the applied torque, disturbance and friction in `self.last`.
    /// Errors: bad input; divergence (NaN, inf, |q̇| above a joint's velocity limit), after
    /// which the simulator refuses to step until reset.
    pub fn step(&mut self, tau: &[f64]) -> Result<&StepRecord> {
        let kelvin = self.begin_step(tau)?;
        match self.integrator {
            Integrator::SemiImplicitEuler => self.semi_implicit(kelvin)?,
            Integrator::Rk4 => self.rk4(kelvin)?,
        }
        self.end_step()?;
        Ok(&self.last)
    }

    /// Step `sims` (at most [`LANES`] simulators) as the lanes of one pack when they share one
    /// model and integrate semi-implicitly, else one by one: `results[k]` is what
    /// `sims[k].step(taus[k])` returns, and every simulator ends bit for bit as that call
    /// leaves it (docs/model.md §7, packs of lanes).
    pub fn step_lanes(sims: &mut [&mut Simulator], taus: &[&[f64]], results: &mut [Result<()>]) {
        let k = sims.len();
        assert!(k <= LANES && taus.len() == k && results.len() == k, "step_lanes: at most {LANES} simulators, one torque and result each");
        let mut it = sims.iter_mut().zip(taus);
        let mut lanes: [Option<(&mut Simulator, &[f64])>; LANES] = std::array::from_fn(|_| it.next().map(|(s, t)| (&mut **s, *t)));
        let mut res: [Result<()>; LANES] = std::array::from_fn(|_| Ok(()));
        Simulator::step_pack(&mut lanes, &mut res);
        for (r, x) in results.iter_mut().zip(res) {
            *r = x;
        }
    }

    /// [`Simulator::step_lanes`] on a pack whose empty lanes are `None` (their result is
    /// `Ok(())` and nothing is computed for them); allocates nothing.
    pub fn step_pack(lanes: &mut [Option<(&mut Simulator, &[f64])>; LANES], results: &mut [Result<()>; LANES]) {
        let Some(first) = lanes.iter().position(|l| l.is_some()) else { return };
        let model = lanes[first].as_ref().unwrap().0.model.clone();
        let count = lanes.iter().filter(|l| l.is_some()).count();
        let sims = lanes.iter().flatten().map(|(s, _)| &**s);
        let semi_implicit = sims.clone().all(|s| s.integrator == Integrator::SemiImplicitEuler);
        let one_water = one_water(sims.clone());
        let (same, variants) = pack_kind(sims).unwrap_or((false, false));
        let packable = count > 1 && pack_mode() != PackMode::Off && semi_implicit && (same || variants) && one_water;
        if !packable {
            for (l, r) in lanes.iter_mut().zip(results.iter_mut()) {
                if let Some((s, t)) = l {
                    *r = s.step(t).map(|_| ());
                }
            }
            return;
        }
        // Lanes whose input is refused take no further part (their result is the refusal).
        let mut kelvin = [0.0; LANES];
        let mut live = [false; LANES];
        for (l, lane) in lanes.iter_mut().enumerate() {
            if let Some((s, t)) = lane {
                match s.begin_step(t) {
                    Ok(k) => {
                        kelvin[l] = k;
                        live[l] = true;
                        results[l] = Ok(());
                    }
                    Err(e) => results[l] = Err(e),
                }
            }
        }
        let Some(first) = live.iter().position(|&x| x) else { return };
        let failed = crate::with_dof!(model.dof(), N => lanes_n::<N>(&model, !same, lanes, &live, first, &kelvin));
        for (l, lane) in lanes.iter_mut().enumerate() {
            if let (true, Some((s, _))) = (live[l], lane) {
                results[l] = if failed[l] { Err(Error::NotPositiveDefinite { what: "mass matrix".into() }) } else { s.end_step() };
            }
        }
    }

    /// The first half of [`Simulator::step`]: input checks, the temperature, the torque clipping
    /// and the disturbance; returns the temperature of the step (°C).
    fn begin_step(&mut self, tau: &[f64]) -> Result<f64> {
        let n = self.model.dof();
        check_vec("tau", tau, n)?;
        if self.state.diverged {
            return Err(Error::State("the simulation diverged: call reset() before step()".into()));
        }
        let model = &*self.model;
        let h = model.dt;
        let t = self.state.time;
        let kelvin = self.temperature.at(t);
        self.last.temperature = kelvin;
        self.last.q_prev.copy_from_slice(self.state.q.as_slice());
        self.last.qd_prev.copy_from_slice(self.state.qd.as_slice());
        // Torque clipping, docs/model.md §7.
        self.last.saturated = false;
        for i in 0..n {
            let lim = model.joints[i].torque_limit;
            self.last.tau_applied[i] = tau[i].clamp(-lim, lim);
            self.last.saturated |= tau[i].abs() > lim;
        }
        // Disturbance d_k, docs/model.md §8.
        self.state.disturbance_state.sample(&self.disturbance, t, h, &mut self.state.rng, &mut self.last.disturbance);
        Ok(kelvin)
    }

    /// The second half of [`Simulator::step`], after the integration: time, temperature,
    /// divergence detection and the joint-limit flag.
    fn end_step(&mut self) -> Result<()> {
        let n = self.model.dof();
        let h = self.model.dt;
        self.state.time += h;
        self.state.steps += 1;
        self.state.temperature = self.temperature.at(self.state.time);
        // Divergence detection: never propagate NaN silently.
        let model = &*self.model;
        for i in 0..n {
            let (q, v) = (self.state.q[i], self.state.qd[i]);
            if !q.is_finite() || !v.is_finite() || v.abs() > model.joints[i].velocity_limit {
                self.state.diverged = true;
                return Err(Error::Divergence {
                    time: self.state.time,
                    detail: format!(
                        "joint {i} ({}): q = {q}, qd = {v} rad/s (limit {} rad/s)",
                        model.joints[i].name, model.joints[i].velocity_limit
                    ),
                });
            }
        }
        self.last.joint_limit_violated = (0..n).any(|i| {
            let [lo, hi] = model.joints[i].position_limits;
            self.state.q[i] < lo || self.state.q[i] > hi
        });
        Ok(())
    }

    fn semi_implicit(&mut self, kelvin: f64) -> Result<()> {
        crate::with_dof!(self.model.dof(), N => self.semi_implicit_n::<N>(kelvin))
    }

    /// The semi-implicit step on fixed-size joint-space arrays ([`kernel::semi_implicit`]).
    /// Leaves n(q_k, q̇_k) (friction apart) in `data.tau` and M(q_k) in `data.mass_matrix`.
    fn semi_implicit_n<const N: usize>(&mut self, kelvin: f64) -> Result<()> {
        let q = SVector::<f64, N>::from_column_slice(self.state.q.as_slice());
        let qd = SVector::<f64, N>::from_column_slice(self.state.qd.as_slice());
        let u = SVector::<f64, N>::from_fn(|i, _| self.last.tau_applied[i] + self.last.disturbance[i]);
        let mut out = StepOut::<f64, N>::default();
        let r = semi_implicit_one::<N>(&self.model, &mut self.data.ws, &q, &qd, &u, kelvin, &mut out);
        self.state.q.copy_from_slice(out.q.as_slice());
        self.state.qd.copy_from_slice(out.qd.as_slice());
        self.last.friction.copy_from_slice(out.friction.as_slice());
        self.last.qdd.copy_from_slice(out.qdd.as_slice());
        self.data.tau.copy_from_slice(out.bias.as_slice());
        self.data.mass_matrix.copy_from_slice(out.mass.as_slice());
        r
    }

    fn rk4(&mut self, kelvin: f64) -> Result<()> {
        crate::with_dof!(self.model.dof(), N => self.rk4_n::<N>(kelvin))
    }

    /// Classical RK4 on q̈ = M⁻¹(u − n − τ_f) with every effect, fixed-size.
    fn rk4_n<const N: usize>(&mut self, kelvin: f64) -> Result<()> {
        let model = &*self.model;
        let h = model.dt;
        let u = SVector::<f64, N>::from_fn(|i, _| self.last.tau_applied[i] + self.last.disturbance[i]);
        let ws = &mut self.data.ws;
        let mut mass = SMatrix::<f64, N, N>::zeros();
        let mut accel = |q: &SVector<f64, N>, v: &SVector<f64, N>| -> Result<SVector<f64, N>> {
            let mut ddq = SVector::zeros();
            kernel::forward_dynamics(model, ws, q, v, &u, kelvin, &mut mass, &mut ddq)?;
            Ok(ddq)
        };
        let q0 = SVector::<f64, N>::from_column_slice(self.state.q.as_slice());
        let v0 = SVector::<f64, N>::from_column_slice(self.state.qd.as_slice());
        let k0 = accel(&q0, &v0)?;
        let (q1, v1) = (q0 + v0 * (h / 2.0), v0 + k0 * (h / 2.0));
        let k1 = accel(&q1, &v1)?;
        let (q2, v2) = (q0 + v1 * (h / 2.0), v0 + k1 * (h / 2.0));
        let k2 = accel(&q2, &v2)?;
        let (q3, v3) = (q0 + v2 * h, v0 + k2 * h);
        let k3 = accel(&q3, &v3)?;
        let dq = (v0 + v1 * 2.0 + v2 * 2.0 + v3) * (h / 6.0);
        let acc = (k0 + k1 * 2.0 + k2 * 2.0 + k3) / 6.0;
        self.state.q.copy_from_slice((q0 + dq).as_slice());
        self.state.qd.copy_from_slice((v0 + acc * h).as_slice());
        for i in 0..N {
            self.last.qdd[i] = acc[i];
            self.last.friction[i] = if model.effects.friction {
                model.joints[i].friction.torque(self.last.qd_prev[i], kelvin)
            } else {
                0.0
            };
        }
        Ok(())
    }

    /// The last step's torques by effect, evaluated at the step's (q_k, q̇_k, q̈) with the
    /// friction actually applied: they sum to the applied torque plus the disturbance.
    pub fn last_breakdown(&mut self) -> &Breakdown {
        let model = &*self.model;
        let (q, v, a) = (&self.last.q_prev, &self.last.qd_prev, &self.last.qdd);
        let eff = Effects { friction: false, ..model.effects };
        rnea_pass(model, &mut self.data, q, v, a, self.last.temperature, Pass { effects: eff, gravity: true, separate: true });
        self.data.breakdown.friction.copy_from_slice(&self.last.friction);
        &self.data.breakdown
    }
}

/// Whether the models are all in still water or all in a current. The two take different
/// operations (the folded added mass, [`crate::kernel::FoldedBody`]), so one pack is one of the
/// two and each lane equals its own single step bit for bit.
fn one_water<'a>(mut sims: impl Iterator<Item = &'a Simulator> + Clone) -> bool {
    let still = |s: &Simulator| s.model.still_water();
    sims.clone().all(still) || !sims.any(still)
}

/// (one shared model, variants of one nominal model) of a non-empty group of simulators.
fn pack_kind<'a>(mut sims: impl Iterator<Item = &'a Simulator> + Clone) -> Option<(bool, bool)> {
    let first = sims.clone().next()?;
    let same = sims.clone().all(|s| Arc::ptr_eq(&s.model, &first.model));
    let variants = !same
        && first.pack_nominal().is_some_and(|nom| sims.all(|s| s.pack_nominal().is_some_and(|n| Arc::ptr_eq(n, nom))));
    Some((same, variants))
}

thread_local! {
    /// The pack workspaces of this thread, one per dof, for [`Simulator::step_pack`]: allocated
    /// on first use (or by [`prepare_pack_workspace`]) and kept, so a step allocates nothing.
    static LANE_WS: RefCell<[Option<Workspace<F64x4>>; MAX_DOF]> = const { RefCell::new([const { None }; MAX_DOF]) };
}

/// Run `f` with this thread's pack workspace for `model`'s dof (made on first use).
pub fn with_pack_workspace<R>(model: &Model, f: impl FnOnce(&mut Workspace<F64x4>) -> R) -> R {
    LANE_WS.with_borrow_mut(|ws| f(ws[model.dof() - 1].get_or_insert_with(|| Workspace::new(model))))
}

thread_local! {
    /// This thread's workspaces for packs of eight ([`crate::pack::eval_strided_uninit_wide`]),
    /// one per dof, as [`LANE_WS`].
    static WIDE_WS: RefCell<[Option<Workspace<F64x8>>; MAX_DOF]> = const { RefCell::new([const { None }; MAX_DOF]) };
}

/// Run `f` with this thread's workspace for packs of eight lanes for `model`'s dof (made on first
/// use).
pub fn with_wide_pack_workspace<R>(model: &Model, f: impl FnOnce(&mut Workspace<F64x8>) -> R) -> R {
    WIDE_WS.with_borrow_mut(|ws| f(ws[model.dof() - 1].get_or_insert_with(|| Workspace::new(model))))
}

/// Allocate this thread's pack workspace for `model`'s dof now, so that no later step on this
/// thread allocates (the batch calls it on each of its threads when it is built).
pub fn prepare_pack_workspace(model: &Model) {
    with_pack_workspace(model, |_| ());
}

/// The semi-implicit step of the live lanes as one pack (the dead lanes compute a copy of lane
/// `first`, and nothing of theirs is written); returns the lanes whose matrix was not positive
/// definite. Writes what [`Simulator::semi_implicit_n`] writes, lane by lane.
fn lanes_n<const N: usize>(
    model: &Model,
    variants: bool,
    lanes: &mut [Option<(&mut Simulator, &[f64])>; LANES],
    live: &[bool; LANES],
    first: usize,
    kelvin: &[f64; LANES],
) -> [bool; LANES] {
    let src: [usize; LANES] = std::array::from_fn(|l| if live[l] { l } else { first });
    let sims: [&Simulator; LANES] = src.map(|l| &*lanes[l].as_ref().unwrap().0);
    let mut q = zeros::<F64x4, N, 1>();
    let mut qd = zeros::<F64x4, N, 1>();
    let mut u = zeros::<F64x4, N, 1>();
    for (l, s) in sims.iter().enumerate() {
        for i in 0..N {
            q[i].0[l] = s.state.q[i];
            qd[i].0[l] = s.state.qd[i];
            u[i].0[l] = s.last.tau_applied[i] + s.last.disturbance[i];
        }
    }
    let k = AutoSimd(src.map(|l| kelvin[l]));
    // SAFETY: every field of StepOut is f64 lanes, for which all-zero bits are 0.0.
    let mut out: StepOut<F64x4, N> = unsafe { std::mem::MaybeUninit::zeroed().assume_init() };
    let failed = if variants {
        let models = LaneModels(sims.map(|s| &*s.model));
        with_pack_workspace(model, |ws| semi_implicit_pack::<N, _>(&models, ws, &q, &qd, &u, k, &mut out))
    } else {
        with_pack_workspace(model, |ws| semi_implicit_pack::<N, _>(model, ws, &q, &qd, &u, k, &mut out))
    };
    let mut bad = [false; LANES];
    for (l, lane) in lanes.iter_mut().enumerate() {
        let (true, Some((sim, _))) = (live[l], lane) else { continue };
        bad[l] = failed.0[l];
        for i in 0..N {
            sim.state.q[i] = out.q[i].0[l];
            sim.state.qd[i] = out.qd[i].0[l];
            sim.last.friction[i] = out.friction[i].0[l];
            sim.last.qdd[i] = out.qdd[i].0[l];
            sim.data.tau[i] = out.bias[i].0[l];
        }
        for (m, o) in sim.data.mass_matrix.as_mut_slice().iter_mut().zip(out.mass.as_slice()) {
            *m = o.0[l];
        }
    }
    bad
}

/// How [`Simulator::step_pack`] steps (docs/performance.md): the results are the same bits in
/// every mode, only the speed differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PackMode {
    /// One simulator at a time (no lanes).
    Off = 0,
    /// Packs of [`LANES`] lanes, built for the baseline target (SSE2 on x86_64).
    Lanes = 1,
    /// Packs of lanes in the AVX2 build (x86_64 CPUs with AVX2 only).
    Avx2 = 2,
    /// As [`PackMode::Avx2`], and the batched analysis in packs of eight lanes in the AVX-512
    /// build ([`crate::pack::eval_strided_uninit_wide`]; x86_64 CPUs with AVX-512F only).
    Avx512 = 3,
}

impl PackMode {
    /// Whether the packs of four (and the scalar step) run in the AVX2 build.
    #[inline(always)]
    pub fn avx2(self) -> bool {
        matches!(self, PackMode::Avx2 | PackMode::Avx512)
    }
}

static PACK_MODE: AtomicU8 = AtomicU8::new(u8::MAX);

/// The mode in force: set by [`set_pack_mode`], else from the environment variable
/// `UWARM_SIMD` (`off`, `lanes`, `avx2` or `avx512`, each where the CPU has it), else AVX-512
/// where the CPU has AVX-512F, else AVX2 where it has AVX2, else lanes.
/// Inlined (it is read twice a pack): the first call's look-up is a function of its own.
#[inline]
pub fn pack_mode() -> PackMode {
    match PACK_MODE.load(Ordering::Relaxed) {
        0 => PackMode::Off,
        1 => PackMode::Lanes,
        2 => PackMode::Avx2,
        3 => PackMode::Avx512,
        _ => first_pack_mode(),
    }
}

#[cold]
#[inline(never)]
fn first_pack_mode() -> PackMode {
    let m = match std::env::var("UWARM_SIMD").as_deref() {
        Ok("off") => PackMode::Off,
        Ok("lanes") => PackMode::Lanes,
        Ok("avx2") if avx2_available() => PackMode::Avx2,
        _ if avx512_available() => PackMode::Avx512,
        _ if avx2_available() => PackMode::Avx2,
        _ => PackMode::Lanes,
    };
    PACK_MODE.store(m as u8, Ordering::Relaxed);
    m
}

/// Set the pack mode for the process (`Avx512` falls back to `Avx2` without AVX-512F, `Avx2` to
/// `Lanes` without AVX2); returns the mode now in force.
pub fn set_pack_mode(mode: PackMode) -> PackMode {
    let m = match mode {
        PackMode::Avx512 if !avx512_available() => return set_pack_mode(PackMode::Avx2),
        PackMode::Avx2 if !avx2_available() => PackMode::Lanes,
        m => m,
    };
    PACK_MODE.store(m as u8, Ordering::Relaxed);
    m
}

/// Whether this CPU has AVX-512F (and AVX2): [`PackMode::Avx512`] can be in force.
pub fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && avx2_available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The pack step ([`kernel::semi_implicit_lanes`]), in the AVX2 build in [`PackMode::Avx2`].
#[inline]
fn semi_implicit_pack<const N: usize, V: Varying<F64x4>>(
    model: &V,
    ws: &mut Workspace<F64x4>,
    q: &SVector<F64x4, N>,
    qd: &SVector<F64x4, N>,
    u: &SVector<F64x4, N>,
    k: F64x4,
    out: &mut StepOut<F64x4, N>,
) -> <F64x4 as nalgebra::SimdValue>::SimdBool {
    #[cfg(target_arch = "x86_64")]
    if pack_mode().avx2() {
        // SAFETY: AVX2 is present (checked at run time).
        return unsafe { semi_implicit_avx2::<N, V>(model, ws, q, qd, u, k, out) };
    }
    kernel::semi_implicit_body::<F64x4, N, false, V>(model, ws, q, qd, u, k, out)
}

/// The pack step compiled for AVX2 (four f64 lanes per register): the whole step inlined into
/// this function, so that it all takes the target feature.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn semi_implicit_avx2<const N: usize, V: Varying<F64x4>>(
    model: &V,
    ws: &mut Workspace<F64x4>,
    q: &SVector<F64x4, N>,
    qd: &SVector<F64x4, N>,
    u: &SVector<F64x4, N>,
    k: F64x4,
    out: &mut StepOut<F64x4, N>,
) -> <F64x4 as nalgebra::SimdValue>::SimdBool {
    kernel::semi_implicit_body::<F64x4, N, true, V>(model, ws, q, qd, u, k, out)
}

/// The scalar step ([`kernel::semi_implicit`]), in the AVX2 build in [`PackMode::Avx2`]: the
/// same IEEE operations in the same order (no FMA), so the same bits, with wider registers
/// for the 3- and 6-vectors.
#[inline]
fn semi_implicit_one<const N: usize>(
    model: &Model,
    ws: &mut Workspace<f64>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    u: &SVector<f64, N>,
    k: f64,
    out: &mut StepOut<f64, N>,
) -> Result<()> {
    #[cfg(target_arch = "x86_64")]
    if pack_mode().avx2() {
        // SAFETY: AVX2 is present (checked at run time).
        let failed = unsafe { semi_implicit_one_avx2::<N>(model, ws, q, qd, u, k, out) };
        return if failed { Err(Error::NotPositiveDefinite { what: "mass matrix".into() }) } else { Ok(()) };
    }
    kernel::semi_implicit(model, ws, q, qd, u, k, out)
}

/// The scalar step compiled for AVX2, its passes inlined (as [`semi_implicit_avx2`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn semi_implicit_one_avx2<const N: usize>(
    model: &Model,
    ws: &mut Workspace<f64>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    u: &SVector<f64, N>,
    k: f64,
    out: &mut StepOut<f64, N>,
) -> bool {
    kernel::semi_implicit_body::<f64, N, true, Model>(model, ws, q, qd, u, k, out)
}
