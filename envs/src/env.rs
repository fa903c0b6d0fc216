//! One environment: the episode logic around a [`Simulator`] (reference, observation, reward,
//! termination, noise, domain randomisation), with the timing contract of the project:
//!
//! - `reset(seed)`: scenario draws (domain randomisation, then the random trajectory) from the
//!   scenario stream ChaCha8(seed ^ 0x9E37_79B9_7F4A_7C15); physics via
//!   `Simulator::reset(seed, q_d(0), q̇_d(0))` (the episode starts on the trajectory); obs₀
//!   from the state and the reference at t = 0. A reset without a seed takes the next seed of
//!   a chain seeded by the last explicit seed, so episode k of a seeded env is reproducible.
//! - `step(a)`: τ = a ⊙ τ_max held for `frame_skip` simulator steps (the simulator clips to
//!   ±τ_max), then the observation from the new state and the reference at the new time.

use crate::config::{next_seed, uniform, uniform_in, ScenarioConfig, TrajectorySource};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::sync::Arc;
use uwarm_core::error::{check_len, check_vec};
use uwarm_core::observation::{base_len, write_observation};
use uwarm_core::model::MAX_DOF;
use uwarm_core::pack::{self, Query};
use uwarm_core::scalar::LANES;
use uwarm_core::{Effects, Error, FourierTrajectory, Model, Result, Simulator};

/// XOR applied to an episode seed to seed its scenario stream (random trajectory, domain
/// randomisation, observation noise); the physics stream is seeded with the seed itself.
pub const SCENARIO_STREAM_XOR: u64 = 0x9E37_79B9_7F4A_7C15;
/// The longest episode (control periods): 10⁹, 11.6 days at 1 kHz.
pub const MAX_EPISODE_STEPS: usize = 1_000_000_000;

/// XOR applied to an explicit seed to seed the chain of later episodes' seeds.
pub const SEED_CHAIN_XOR: u64 = 0xD1B5_4A32_D192_ED03;

/// Observation bounds per block (q, q̇, e, ė, q_d, q̇_d, q̈_d; the preview uses the position
/// bound): generous finite limits (rad, rad/s, rad/s²) far outside any state the simulator
/// reaches before it reports divergence (|q̇| > 3 rad/s for the paper arm). The observation is
/// clamped to them, so it always lies in the observation space.
pub const OBSERVATION_BOUNDS: [f64; 7] = [
    4.0 * std::f64::consts::PI,
    100.0,
    8.0 * std::f64::consts::PI,
    200.0,
    4.0 * std::f64::consts::PI,
    100.0,
    1000.0,
];

/// Where the env is in its episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Never reset.
    NotReset,
    /// Running: `step` allowed.
    Running,
    /// Terminated or truncated: `reset` needed.
    Done,
}

/// What the last step reported besides observation and reward (the Python `info`). With
/// `frame_skip` > 1 the torques are means over the frame's simulator steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepInfo {
    /// e = q_d − q after the step (rad), true (noise-free).
    pub tracking_error: Vec<f64>,
    /// Applied torque after clipping to ±τ_max (N·m), docs/model.md §7.
    pub tau: Vec<f64>,
    /// Disturbance torque d (N·m), docs/model.md §8.
    pub disturbance_torque: Vec<f64>,
    /// Joint friction torque, eqs. (14)–(17) (N·m).
    pub friction_torque: Vec<f64>,
    /// Drag + added mass + buoyancy torque, eqs. (18)–(24) (N·m).
    pub hydrodynamic_torque: Vec<f64>,
    /// The tracking penalty −Σ w_i e_i².
    pub reward_tracking: f64,
    /// The effort penalty −c Σ clip(a_i, −1, 1)².
    pub reward_effort: f64,
    /// The step diverged (NaN, inf, |q̇| above the limit, singular mass matrix).
    pub diverged: bool,
    /// A joint left its position limits.
    pub joint_limit_violated: bool,
}

impl StepInfo {
    fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        StepInfo {
            tracking_error: z(),
            tau: z(),
            disturbance_torque: z(),
            friction_torque: z(),
            hydrodynamic_torque: z(),
            ..Default::default()
        }
    }
    fn clear(&mut self) {
        for v in [&mut self.tau, &mut self.disturbance_torque, &mut self.friction_torque, &mut self.hydrodynamic_torque] {
            v.fill(0.0);
        }
        self.reward_tracking = 0.0;
        self.reward_effort = 0.0;
        self.diverged = false;
        self.joint_limit_violated = false;
    }
}

/// The outcome of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    /// 1 / (1 − reward_tracking − reward_effort) ∈ (0, 1], or 0 on termination.
    pub reward: f64,
    /// Divergence or joint-limit violation.
    pub terminated: bool,
    /// End of the episode's steps.
    pub truncated: bool,
}

/// What one env step carries from frame to frame (frame skip).
#[derive(Debug, Clone, Copy, Default)]
struct Frames {
    /// Simulator steps taken.
    done: usize,
    diverged: bool,
    violated: bool,
    /// An error (not a divergence) ended the step.
    failed: bool,
}

/// One environment.
#[derive(Debug, Clone)]
pub struct Env {
    nominal: Arc<Model>,
    config: Arc<ScenarioConfig>,
    pub(crate) sim: Simulator,
    pub(crate) trajectory: FourierTrajectory,
    pub(crate) scenario_rng: ChaCha8Rng,
    pub(crate) seed_chain: ChaCha8Rng,
    pub(crate) status: Status,
    pub(crate) steps: usize,
    pub(crate) episode_steps: usize,
    pub(crate) episode_seed: u64,
    tau_max: Vec<f64>,
    tau_cmd: Vec<f64>,
    reference: [Vec<f64>; 3],
    scratch: [Vec<f64>; 2],
    noise: Vec<f64>,
    obs_dim: usize,
    /// Compute `hydrodynamic_torque` (one more, dry, inverse-dynamics pass per simulator step,
    /// about a third of the physics step's cost). Default false: opt-in; else the info's
    /// `hydrodynamic_torque` stays 0.
    pub compute_hydrodynamics: bool,
    /// The episode model without water and friction, and its workspace (for the hydrodynamic
    /// torque as the difference of the wet and dry inverse dynamics).
    dry: Arc<Model>,
    dry_data: uwarm_core::Data,
    wet_tau: Vec<f64>,
    /// The last step's info.
    pub info: StepInfo,
    /// The simulator's message if the last step diverged.
    pub(crate) divergence: Option<String>,
}

impl Env {
    /// An env over `model` (its effects and current overridden by the config's).
    pub fn new(model: Arc<Model>, config: ScenarioConfig) -> Result<Env> {
        config.validate()?;
        let n = model.dof();
        let mut nominal = model;
        if config.effects.is_some() || config.current.is_some() {
            let mut m = (*nominal).clone();
            if let Some(e) = config.effects {
                m = m.with_effects(e);
            }
            if let Some(c) = config.current {
                m = m.with_current(nalgebra::Vector3::new(c[0], c[1], c[2]));
            }
            nominal = Arc::new(m);
        }
        let trajectory = match &config.trajectory {
            TrajectorySource::Fixed(t) => t.clone(),
            TrajectorySource::Random(r) => {
                if r.dof() != n {
                    return Err(Error::SizeMismatch { name: "random trajectory centre".into(), expected: n, got: r.dof() });
                }
                r.sample(&mut ChaCha8Rng::seed_from_u64(0))
            }
        };
        check_traj(&trajectory, n)?;
        config.disturbance.check_dof(n)?;
        check_len("tracking_weight", &config.reward.tracking_weight, n)?;
        let obs_dim = base_len(n) + config.preview.count * n;
        let noise = match config.observation_noise.len() {
            0 => vec![],
            1 => vec![config.observation_noise[0]; obs_dim],
            k if k == obs_dim => config.observation_noise.clone(),
            k => {
                return Err(Error::InvalidParameter {
                    name: "observation_noise".into(),
                    value: format!("{k} values"),
                    expected: format!("one standard deviation, or one per observation entry ({obs_dim})"),
                })
            }
        };
        let noise = if noise.iter().all(|s| *s == 0.0) { vec![] } else { noise };
        let period = nominal.dt * config.frame_skip as f64;
        let from_duration = (config.episode_duration / period).round();
        if !(from_duration >= 1.0) {
            return Err(Error::InvalidParameter {
                name: "episode_duration".into(),
                value: config.episode_duration.to_string(),
                expected: format!("at least one control period ({period} s)"),
            });
        }
        if from_duration > MAX_EPISODE_STEPS as f64 {
            return Err(Error::InvalidParameter {
                name: "episode_duration".into(),
                value: format!("{} s ({from_duration:e} control periods)", config.episode_duration),
                expected: format!("at most {MAX_EPISODE_STEPS:e} control periods of {period} s ({} s)", MAX_EPISODE_STEPS as f64 * period),
            });
        }
        let episode_steps = config.max_episode_steps.map_or(from_duration as usize, |m| m.min(from_duration as usize));
        let mut sim = Simulator::new(nominal.clone());
        sim.set_disturbance(config.disturbance.clone())?;
        sim.set_temperature(config.temperature_schedule())?;
        let z = || vec![0.0; n];
        let dry = Arc::new(nominal.with_effects(Effects::dry_frictionless()));
        Ok(Env {
            dry_data: uwarm_core::Data::new(&dry),
            dry,
            wet_tau: z(),
            tau_max: nominal.torque_limits(),
            nominal,
            config: Arc::new(config),
            sim,
            trajectory,
            scenario_rng: ChaCha8Rng::seed_from_u64(SCENARIO_STREAM_XOR),
            seed_chain: ChaCha8Rng::seed_from_u64(SEED_CHAIN_XOR),
            status: Status::NotReset,
            steps: 0,
            episode_steps,
            episode_seed: 0,
            tau_cmd: z(),
            reference: [z(), z(), z()],
            scratch: [z(), z()],
            noise,
            obs_dim,
            compute_hydrodynamics: false,
            info: StepInfo::new(n),
            divergence: None,
        })
    }

    /// Number of joints (= action dimension).
    pub fn dof(&self) -> usize {
        self.nominal.dof()
    }
    /// Observation length, 7·dof + preview·dof.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Upper observation bounds (the lower ones are their negatives), see [`OBSERVATION_BOUNDS`].
    pub fn observation_high(&self) -> Vec<f64> {
        let n = self.dof();
        (0..self.obs_dim).map(|k| obs_bound(k, n)).collect()
    }
    /// The configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }
    /// The nominal model (after the config's overrides, before randomisation).
    pub fn nominal_model(&self) -> &Arc<Model> {
        &self.nominal
    }
    /// The model of the current episode (randomised, if domain randomisation is on).
    pub fn model(&self) -> &Arc<Model> {
        &self.sim.model
    }
    /// The simulator (state, last step record).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }
    /// The current episode's reference trajectory.
    pub fn trajectory(&self) -> &FourierTrajectory {
        &self.trajectory
    }
    /// Episode status.
    pub fn status(&self) -> Status {
        self.status
    }
    /// Steps since reset.
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Steps per episode (truncation).
    pub fn episode_steps(&self) -> usize {
        self.episode_steps
    }
    /// The seed of the current episode.
    pub fn episode_seed(&self) -> u64 {
        self.episode_seed
    }
    /// Control period, frame_skip · dt (s).
    pub fn control_period(&self) -> f64 {
        self.nominal.dt * self.config.frame_skip as f64
    }
    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.sim.state.time
    }
    /// The simulator's divergence message, if the last step diverged.
    pub fn divergence(&self) -> Option<&str> {
        self.divergence.as_deref()
    }
    /// Joint temperature now (°C) (not observed).
    pub fn temperature(&self) -> f64 {
        self.sim.state.temperature
    }

    /// Start an episode and write obs₀ into `obs` (length [`Env::obs_dim`]). `trajectory`
    /// replaces the reference for this episode only.
    pub fn reset(&mut self, seed: Option<u64>, trajectory: Option<&FourierTrajectory>, obs: &mut [f64]) -> Result<()> {
        check_len("obs", obs, self.obs_dim)?;
        let n = self.dof();
        if let Some(t) = trajectory {
            check_traj(t, n)?;
        }
        let seed = match seed {
            Some(s) => {
                self.seed_chain = ChaCha8Rng::seed_from_u64(s ^ SEED_CHAIN_XOR);
                s
            }
            None => next_seed(&mut self.seed_chain),
        };
        self.episode_seed = seed;
        self.scenario_rng = ChaCha8Rng::seed_from_u64(seed ^ SCENARIO_STREAM_XOR);
        // Domain randomisation first, so its draws do not depend on the trajectory source.
        self.draw_episode_model()?;
        match (trajectory, &self.config.trajectory) {
            (Some(t), _) => self.trajectory = t.clone(),
            (None, TrajectorySource::Fixed(t)) => {
                if &self.trajectory != t {
                    self.trajectory = t.clone();
                }
            }
            (None, TrajectorySource::Random(r)) => self.trajectory = r.sample(&mut self.scenario_rng),
        }
        let [q, qd, qdd] = &mut self.reference;
        self.trajectory.eval_into(0.0, q, qd, qdd);
        self.sim.reset(seed, q, qd)?;
        self.steps = 0;
        self.status = Status::Running;
        self.info.clear();
        self.info.tracking_error.fill(0.0);
        self.write_obs(obs, false);
        Ok(())
    }

    /// Draw the episode's model (domain randomisation) from the scenario stream, or restore
    /// the nominal one; sets the simulator's and the dry model.
    pub(crate) fn draw_episode_model(&mut self) -> Result<()> {
        let n = self.dof();
        let dr = &self.config.randomization;
        if dr.is_active() {
            let rng = &mut self.scenario_rng;
            let mut draw = |r: Option<[f64; 2]>, k: usize| -> Vec<f64> {
                match r {
                    Some(r) => (0..k).map(|_| uniform_in(rng, r)).collect(),
                    None => vec![1.0; k],
                }
            };
            let mass = draw(dr.mass, n);
            let friction = draw(dr.friction, n);
            let drag = draw(dr.drag, 1)[0];
            let added = draw(dr.added_mass, 1)[0];
            let mut m = self.nominal.scaled(&mass, &friction, drag, added)?;
            if let Some(w) = dr.current {
                let c = self.nominal.current;
                let dc = nalgebra::Vector3::new(uniform(rng, w[0]), uniform(rng, w[1]), uniform(rng, w[2]));
                m = m.with_current(c + dc);
            }
            self.dry = Arc::new(m.with_effects(Effects::dry_frictionless()));
            self.sim.model = Arc::new(m);
            // Variants of the nominal model step as the lanes of one pack in the batch.
            self.sim.set_pack_family(&self.nominal);
        } else if !Arc::ptr_eq(&self.sim.model, &self.nominal) {
            self.sim.model = self.nominal.clone();
            self.dry = Arc::new(self.nominal.with_effects(Effects::dry_frictionless()));
        }
        Ok(())
    }

    /// One env step under the normalised action `action` ∈ [−1, 1]^dof; writes the new
    /// observation into `obs` and the info into [`Env::info`].
    /// Errors: wrong length or non-finite action; step before reset or after the episode
    /// ended (`Error::State`). Divergence is not an error: it terminates the episode.
    pub fn step(&mut self, action: &[f64], obs: &mut [f64]) -> Result<StepResult> {
        self.begin_step(action, obs.len())?;
        let mut fr = Frames::default();
        for _ in 0..self.config.frame_skip {
            let r = self.sim.step(&self.tau_cmd).map(|_| ());
            if !self.end_frame(r, &mut fr)? {
                break;
            }
        }
        Ok(self.finish_step(action, obs, &fr))
    }

    /// Step up to [`LANES`] envs together (the `None` slots are empty): each simulator step of
    /// the envs that share their episode model is one pack of SIMD lanes
    /// ([`Simulator::step_pack`]). Every env ends bit for bit as [`Env::step`] leaves it, and
    /// `results[k]` is what `Env::step` returns.
    pub fn step_pack(envs: &mut [Option<(&mut Env, &[f64], &mut [f64])>; LANES], results: &mut [Result<StepResult>; LANES]) {
        let mut frames = [Frames::default(); LANES];
        let mut live = [false; LANES];
        let mut skip = 0;
        for (l, e) in envs.iter_mut().enumerate() {
            if let Some((env, action, obs)) = e {
                match env.begin_step(action, obs.len()) {
                    Ok(()) => {
                        live[l] = true;
                        skip = skip.max(env.config.frame_skip);
                    }
                    Err(err) => results[l] = Err(err),
                }
            }
        }
        let mut sim_results: [uwarm_core::Result<()>; LANES] = std::array::from_fn(|_| Ok(()));
        for f in 0..skip {
            let mut sims: [Option<(&mut Simulator, &[f64])>; LANES] = Default::default();
            for ((slot, e), &on) in sims.iter_mut().zip(envs.iter_mut()).zip(&live) {
                if let (true, Some((env, _, _))) = (on, e) {
                    if f < env.config.frame_skip {
                        let env = &mut **env;
                        *slot = Some((&mut env.sim, &env.tau_cmd[..]));
                    }
                }
            }
            let stepped: [bool; LANES] = std::array::from_fn(|l| sims[l].is_some());
            Simulator::step_pack(&mut sims, &mut sim_results);
            // The hydrodynamic info of the frame's successful steps, as one pack too.
            let mut hydro = [false; LANES];
            for l in 0..LANES {
                if !stepped[l] {
                    continue;
                }
                let env = &mut *envs[l].as_mut().unwrap().0;
                let r = std::mem::replace(&mut sim_results[l], Ok(()));
                // As end_frame: the info of a step that succeeded (the frame loop may still end).
                let due = r.is_ok() && env.compute_hydrodynamics;
                match env.end_frame_with(r, &mut frames[l], false) {
                    Ok(go) => {
                        live[l] = go;
                        hydro[l] = due;
                    }
                    Err(err) => {
                        live[l] = false;
                        frames[l].failed = true;
                        results[l] = Err(err);
                    }
                }
            }
            if let Err((l, err)) = Env::add_hydrodynamic_torque_pack(envs, &hydro) {
                live[l] = false;
                frames[l].failed = true;
                results[l] = Err(err);
            }
        }
        for (l, e) in envs.iter_mut().enumerate() {
            if let Some((env, action, obs)) = e {
                if !frames[l].failed && results[l].is_ok() {
                    results[l] = Ok(env.finish_step(action, obs, &frames[l]));
                }
            }
        }
    }

    /// The checks and the set-up of [`Env::step`], before the simulator steps.
    fn begin_step(&mut self, action: &[f64], obs_len: usize) -> Result<()> {
        match self.status {
            Status::NotReset => return Err(Error::State("step() called before reset()".into())),
            Status::Done => {
                return Err(Error::State("the episode has ended (terminated or truncated): call reset() before step()".into()))
            }
            Status::Running => {}
        }
        let n = self.dof();
        check_vec("action", action, n)?;
        if obs_len != self.obs_dim {
            return Err(Error::SizeMismatch { name: "obs".into(), expected: self.obs_dim, got: obs_len });
        }
        for ((t, a), m) in self.tau_cmd.iter_mut().zip(action).zip(&self.tau_max) {
            *t = a * m;
        }
        self.info.clear();
        self.divergence = None;
        Ok(())
    }

    /// Take one simulator step's result into the info (frame skip: summed, averaged at the
    /// end); returns whether the next frame runs (not after a joint-limit violation or a
    /// divergence, which ends the episode).
    fn end_frame(&mut self, r: uwarm_core::Result<()>, fr: &mut Frames) -> Result<bool> {
        self.end_frame_with(r, fr, true)
    }

    /// [`Env::end_frame`], with the hydrodynamic info added here (`hydro`) or left to the
    /// caller ([`Env::add_hydrodynamic_torque_pack`]).
    fn end_frame_with(&mut self, r: uwarm_core::Result<()>, fr: &mut Frames, hydro: bool) -> Result<bool> {
        let n = self.dof();
        fr.done += 1;
        match r {
            Ok(()) => {
                let rec = &self.sim.last;
                fr.violated = rec.joint_limit_violated;
                for i in 0..n {
                    self.info.tau[i] += rec.tau_applied[i];
                    self.info.disturbance_torque[i] += rec.disturbance[i];
                    self.info.friction_torque[i] += rec.friction[i];
                }
                if hydro && self.compute_hydrodynamics {
                    self.add_hydrodynamic_torque()?;
                }
                Ok(!fr.violated)
            }
            Err(e @ (Error::Divergence { .. } | Error::NotPositiveDefinite { .. })) => {
                fr.diverged = true;
                self.divergence = Some(e.to_string());
                let rec = &self.sim.last;
                for i in 0..n {
                    self.info.tau[i] += rec.tau_applied[i];
                    self.info.disturbance_torque[i] += rec.disturbance[i];
                    if rec.friction[i].is_finite() {
                        self.info.friction_torque[i] += rec.friction[i];
                    }
                }
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// The observation, reward and flags of [`Env::step`] after its simulator steps.
    fn finish_step(&mut self, action: &[f64], obs: &mut [f64], fr: &Frames) -> StepResult {
        let Frames { done, diverged, violated, .. } = *fr;
        if done > 1 {
            let k = 1.0 / done as f64;
            for v in [&mut self.info.tau, &mut self.info.disturbance_torque, &mut self.info.friction_torque, &mut self.info.hydrodynamic_torque] {
                v.iter_mut().for_each(|x| *x *= k);
            }
        }
        self.steps += 1;
        // The observation of a diverged state that is no longer finite is the last finite one.
        let st = &self.sim.state;
        let finite = st.q.iter().chain(st.qd.iter()).all(|v| v.is_finite());
        self.write_obs(obs, !finite);
        let cfg = &self.config;
        let w = &cfg.reward.tracking_weight;
        let tracking: f64 = w.iter().zip(&self.info.tracking_error).map(|(w, e)| w * e * e).sum();
        let mut effort = 0.0;
        for a in action {
            let a = a.clamp(-1.0, 1.0);
            effort += a * a;
        }
        let effort = cfg.reward.effort_weight * effort;
        let terminated = diverged || (violated && cfg.terminate_on_joint_limit);
        let truncated = !terminated && self.steps >= self.episode_steps;
        self.info.reward_tracking = -tracking;
        self.info.reward_effort = -effort;
        // r = 1 / (1 + p): in (0, 1] for any finite penalty, 0 for an infinite one, 0 on termination.
        // (1 + tracking) + effort, so that r = 1 / (1 − reward_tracking − reward_effort) exactly.
        let denom = 1.0 + tracking + effort;
        let reward = if terminated || denom.is_nan() { 0.0 } else { 1.0 / denom };
        self.info.diverged = diverged;
        self.info.joint_limit_violated = violated;
        if terminated || truncated {
            self.status = Status::Done;
        }
        StepResult { reward, terminated, truncated }
    }

    /// Add the last simulator step's drag + added-mass + buoyancy torque (eqs. (18)–(24)) to
    /// the info: the wet inverse dynamics without friction at (q_k, q̇_k, q̈), M(q_k) q̈ + n(q_k,
    /// q̇_k), both left in the simulator's workspace by the semi-implicit step (docs/model.md §7),
    /// minus the dry, frictionless inverse dynamics (rigid body, full weight, rotor). Equal to
    /// `Simulator::last_breakdown().hydrodynamic(i)` to rounding, at a fraction of its cost.
    fn add_hydrodynamic_torque(&mut self) -> Result<()> {
        if !self.wet() {
            return Ok(()); // exactly zero, not a rounding-level difference
        }
        self.wet_torque();
        let last = &self.sim.last;
        let dry = uwarm_core::rnea(&self.dry, &mut self.dry_data, &last.q_prev, &last.qd_prev, &last.qdd, last.temperature)?;
        for (h, (w, d)) in self.info.hydrodynamic_torque.iter_mut().zip(self.wet_tau.iter().zip(dry.iter())) {
            *h += w - d;
        }
        Ok(())
    }

    /// Whether the episode model has water effects (else the hydrodynamic torque is exactly 0).
    fn wet(&self) -> bool {
        let e = self.sim.model.effects;
        (e.drag || e.added_mass || e.buoyancy) && self.sim.model.water_density != 0.0
    }

    /// The wet inverse dynamics without friction M(q_k) q̈ + n(q_k, q̇_k) of the last step into
    /// `wet_tau`, from the step's own bias and mass matrix.
    fn wet_torque(&mut self) {
        let n = self.dof();
        let last = &self.sim.last;
        let m = &self.sim.data.mass_matrix;
        for i in 0..n {
            let mut t = self.sim.data.tau[i];
            for j in 0..n {
                t += m[(i, j)] * last.qdd[j];
            }
            self.wet_tau[i] = t;
        }
    }

    /// [`Env::add_hydrodynamic_torque`] for the envs of a pack flagged in `due`: their dry
    /// inverse dynamics as one pack of SIMD lanes when at least two share their dry model (the
    /// same bits as one at a time, docs/model.md §7), else one at a time. On an error, the lane
    /// and the error (the others are done).
    fn add_hydrodynamic_torque_pack(envs: &mut [Option<(&mut Env, &[f64], &mut [f64])>; LANES], due: &[bool; LANES]) -> std::result::Result<(), (usize, Error)> {
        let wet: [bool; LANES] = std::array::from_fn(|l| due[l] && envs[l].as_ref().is_some_and(|e| e.0.wet()));
        let Some(first) = wet.iter().position(|&w| w) else { return Ok(()) };
        let dry = envs[first].as_ref().unwrap().0.dry.clone();
        let n = dry.dof();
        // The row checks of uwarm_core::rnea (a refused row is left to it, one at a time).
        let finite = |e: &Env| {
            let l = &e.sim.last;
            [("q", &l.q_prev), ("qd", &l.qd_prev), ("qdd", &l.qdd)].iter().all(|(name, v)| check_vec(name, v, n).is_ok())
        };
        let packable = uwarm_core::sim::pack_mode() != uwarm_core::sim::PackMode::Off
            && wet.iter().filter(|&&w| w).count() > 1
            && (0..LANES).filter(|&l| wet[l]).all(|l| {
                let e = &*envs[l].as_ref().unwrap().0;
                Arc::ptr_eq(&e.dry, &dry) && finite(e)
            });
        if !packable {
            for l in 0..LANES {
                if wet[l] {
                    envs[l].as_mut().unwrap().0.add_hydrodynamic_torque().map_err(|e| (l, e))?;
                }
            }
            return Ok(());
        }
        let lanes: [usize; LANES] = std::array::from_fn(|l| if wet[l] { l } else { first });
        let mut out = [0.0; LANES * MAX_DOF];
        {
            let rows: [(&[f64], &[f64], &[f64]); LANES] = lanes.map(|l| {
                let last = &envs[l].as_ref().unwrap().0.sim.last;
                (&last.q_prev[..], &last.qd_prev[..], &last.qdd[..])
            });
            // The dry model has no friction: the temperature is not read.
            uwarm_core::sim::with_pack_workspace(&dry, |ws| pack::eval(&dry, ws, Query::InverseDynamics, &rows, 25.0, &mut out[..LANES * n]));
        }
        for l in 0..LANES {
            if !wet[l] {
                continue;
            }
            let env = &mut *envs[l].as_mut().unwrap().0;
            env.wet_torque();
            for (i, h) in env.info.hydrodynamic_torque.iter_mut().enumerate() {
                *h += env.wet_tau[i] - out[l * n + i];
            }
        }
        Ok(())
    }

    /// The observation at the simulator's time from the simulator's state (or the state before
    /// the last step, if `prev`); also sets `info.tracking_error`; adds the noise.
    fn write_obs(&mut self, obs: &mut [f64], prev: bool) {
        let n = self.dof();
        let t = self.sim.state.time;
        let [qr, qdr, qddr] = &mut self.reference;
        self.trajectory.eval_into(t, qr, qdr, qddr);
        let (q, qd): (&[f64], &[f64]) = if prev {
            (&self.sim.last.q_prev, &self.sim.last.qd_prev)
        } else {
            (self.sim.state.q.as_slice(), self.sim.state.qd.as_slice())
        };
        write_observation(q, qd, qr, qdr, qddr, &mut obs[..base_len(n)]);
        for i in 0..n {
            self.info.tracking_error[i] = obs[2 * n + i];
        }
        let p = self.config.preview;
        let [s1, s2] = &mut self.scratch;
        for k in 0..p.count {
            let off = base_len(n) + k * n;
            let tk = t + (k + 1) as f64 * p.interval;
            self.trajectory.eval_into(tk, &mut obs[off..off + n], s1, s2);
        }
        if !self.noise.is_empty() {
            for (o, s) in obs.iter_mut().zip(&self.noise) {
                let z: f64 = StandardNormal.sample(&mut self.scenario_rng);
                *o += s * z;
            }
        }
        // Each block of n entries has its bound (obs_bound), the preview the position bound.
        for (k, block) in obs.chunks_mut(n).enumerate() {
            let b = obs_bound(k * n, n);
            for o in block {
                *o = o.clamp(-b, b);
            }
        }
    }
}

/// The bound of observation entry k (n joints): its block's, the position bound for the preview.
#[inline]
fn obs_bound(k: usize, n: usize) -> f64 {
    if k < base_len(n) {
        OBSERVATION_BOUNDS[k / n]
    } else {
        OBSERVATION_BOUNDS[0]
    }
}

fn check_traj(t: &FourierTrajectory, n: usize) -> Result<()> {
    if t.dof != n {
        return Err(Error::SizeMismatch { name: "trajectory dof".into(), expected: n, got: t.dof });
    }
    Ok(())
}
