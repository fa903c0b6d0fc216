//! N environments stepped in one call on a thread pool, with Gymnasium's NEXT_STEP
//! autoreset: the step after an env terminated or truncated resets it (seed: the next of its
//! own seed chain) and reports the reset observation, reward 0, not done, and no info.
//!
//! Every env has its own RNG streams and state and is stepped by exactly the code of
//! [`Env::step`], so the results are bit-identical to N single envs seeded the same way,
//! whatever the number of threads or the split of the work.
//!
//! The calling thread steps envs too: the pool has `threads − 1` workers, and the caller and
//! the workers take chunks (guided: about the envs left / (2 × threads), a multiple of
//! [`CHUNK`]) from a shared queue until none are left (`workers.rs`), so a worker that wakes up
//! late just takes fewer chunks. Within a chunk, the envs that share their model step four at a
//! time as SIMD lanes ([`Env::step_pack`]).

use crate::env::{Env, StepResult};
use crate::workers::{Rows, RowsMut, SplitFront, Workers};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use uwarm_core::error::{check_finite, check_len};
use uwarm_core::scalar::LANES;
use uwarm_core::{Error, FourierTrajectory, Model, Result};

use crate::config::ScenarioConfig;

/// Output buffers of one batched step, row-major (env-major): `obs` N × obs_dim, the
/// per-joint info arrays N × dof, the rest N.
#[derive(Debug, Default)]
pub struct BatchOut<'a> {
    /// Observations.
    pub obs: &'a mut [f64],
    /// Rewards.
    pub reward: &'a mut [f64],
    /// Terminated flags.
    pub terminated: &'a mut [bool],
    /// Truncated flags.
    pub truncated: &'a mut [bool],
    /// Whether env i has info this step (false on the autoreset step).
    pub has_info: &'a mut [bool],
    /// e (rad).
    pub tracking_error: &'a mut [f64],
    /// Applied torque (N·m).
    pub tau: &'a mut [f64],
    /// Disturbance torque (N·m).
    pub disturbance_torque: &'a mut [f64],
    /// Friction torque (N·m).
    pub friction_torque: &'a mut [f64],
    /// Hydrodynamic torque (N·m).
    pub hydrodynamic_torque: &'a mut [f64],
    /// Tracking reward term.
    pub reward_tracking: &'a mut [f64],
    /// Effort reward term.
    pub reward_effort: &'a mut [f64],
}

impl<'a> BatchOut<'a> {
    fn split_at(self, k: usize, obs_dim: usize, dof: usize) -> (BatchOut<'a>, BatchOut<'a>) {
        let (o1, o2) = self.obs.split_at_mut(k * obs_dim);
        let (r1, r2) = self.reward.split_at_mut(k);
        let (te1, te2) = self.terminated.split_at_mut(k);
        let (tr1, tr2) = self.truncated.split_at_mut(k);
        let (h1, h2) = self.has_info.split_at_mut(k);
        let (e1, e2) = self.tracking_error.split_at_mut(k * dof);
        let (t1, t2) = self.tau.split_at_mut(k * dof);
        let (d1, d2) = self.disturbance_torque.split_at_mut(k * dof);
        let (f1, f2) = self.friction_torque.split_at_mut(k * dof);
        let (y1, y2) = self.hydrodynamic_torque.split_at_mut(k * dof);
        let (rt1, rt2) = self.reward_tracking.split_at_mut(k);
        let (re1, re2) = self.reward_effort.split_at_mut(k);
        (
            BatchOut {
                obs: o1,
                reward: r1,
                terminated: te1,
                truncated: tr1,
                has_info: h1,
                tracking_error: e1,
                tau: t1,
                disturbance_torque: d1,
                friction_torque: f1,
                hydrodynamic_torque: y1,
                reward_tracking: rt1,
                reward_effort: re1,
            },
            BatchOut {
                obs: o2,
                reward: r2,
                terminated: te2,
                truncated: tr2,
                has_info: h2,
                tracking_error: e2,
                tau: t2,
                disturbance_torque: d2,
                friction_torque: f2,
                hydrodynamic_torque: y2,
                reward_tracking: rt2,
                reward_effort: re2,
            },
        )
    }

    fn check(&self, n: usize, obs_dim: usize, dof: usize) -> Result<()> {
        check_len("obs", self.obs, n * obs_dim)?;
        for (name, v) in [("reward", &*self.reward), ("reward_tracking", &*self.reward_tracking), ("reward_effort", &*self.reward_effort)] {
            check_len(name, v, n)?;
        }
        for (name, v) in [
            ("tracking_error", &*self.tracking_error),
            ("tau", &*self.tau),
            ("disturbance_torque", &*self.disturbance_torque),
            ("friction_torque", &*self.friction_torque),
            ("hydrodynamic_torque", &*self.hydrodynamic_torque),
        ] {
            check_len(name, v, n * dof)?;
        }
        for (name, v) in [("terminated", &*self.terminated), ("truncated", &*self.truncated), ("has_info", &*self.has_info)] {
            if v.len() != n {
                return Err(Error::SizeMismatch { name: name.into(), expected: n, got: v.len() });
            }
        }
        Ok(())
    }
}

/// Heap bytes of one env of the paper arm (6 joints), measured (about 19 kB), with a margin;
/// the per-joint matrices make it grow with dof².
const BYTES_PER_ENV_6DOF: u64 = 24 * 1024;

/// The memory `num_envs` envs of `dof` joints need (bytes, an upper estimate).
pub fn estimated_bytes(num_envs: usize, dof: usize) -> u64 {
    let k = ((dof.max(6) * dof.max(6)) as u64).div_ceil(36);
    (num_envs as u64).saturating_mul(BYTES_PER_ENV_6DOF * k)
}

/// The memory this process may still allocate (bytes): the smaller of the system's
/// available memory (/proc/meminfo MemAvailable) and the cgroup's limit minus its usage;
/// None where neither is known.
pub fn available_memory() -> Option<u64> {
    let mem = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines().find(|l| l.starts_with("MemAvailable:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok()).map(|kb| kb * 1024)
    });
    let read = |p: &str| std::fs::read_to_string(p).ok().and_then(|t| t.trim().parse::<u64>().ok());
    let cg = match (read("/sys/fs/cgroup/memory.max"), read("/sys/fs/cgroup/memory.current")) {
        (Some(max), Some(cur)) => Some(max.saturating_sub(cur)),
        _ => None,
    };
    match (mem, cg) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Refuse a request of `need` bytes (for `value` of the argument `name`) above `available`.
pub fn check_memory(name: &str, value: usize, need: u64, available: Option<u64>) -> Result<()> {
    if let Some(avail) = available {
        if need > avail {
            let gb = |b: u64| b as f64 / 1e9;
            return Err(Error::InvalidParameter {
                name: name.into(),
                value: value.to_string(),
                expected: format!(
                    "at most the memory available: {value} needs about {:.1} GB, {:.1} GB are available (limit about {} here)",
                    gb(need),
                    gb(avail),
                    (value as u128 * avail as u128 / need.max(1) as u128)
                ),
            });
        }
    }
    Ok(())
}

/// The output rows of a step (obs_dim, dof per row) for [`Workers::run_chunks`].
struct OutRows<'a>(BatchOut<'a>, usize, usize);

impl SplitFront for OutRows<'_> {
    fn split_front(&mut self, k: usize) -> Self {
        let (a, b) = std::mem::take(&mut self.0).split_at(k, self.1, self.2);
        self.0 = b;
        OutRows(a, self.1, self.2)
    }
}

/// The smallest chunk of the work split, and the unit of every chunk (two packs of four
/// lanes): the last chunks are this small, so that the threads end together (a caller that
/// finds the queue empty waits for at most one chunk per worker, about 8 µs of the paper arm's
/// envs); the first are large (guided scheduling), so that the queue's lock is taken about a
/// dozen times per step of 256 envs, not 32 (docs/performance.md).
pub const CHUNK: usize = 8;

/// A batch of envs with a thread pool.
#[derive(Debug)]
pub struct BatchEnv {
    envs: Vec<Env>,
    needs_reset: Vec<bool>,
    pool: Workers,
    was_reset: bool,
    autoreset: bool,
}

impl BatchEnv {
    /// `num_envs` envs over `model` with `config`, stepped on `threads` threads (None: one per
    /// core).
    pub fn new(model: Arc<Model>, config: ScenarioConfig, num_envs: usize, threads: Option<usize>) -> Result<BatchEnv> {
        if num_envs == 0 || num_envs > 1 << 20 {
            return Err(Error::InvalidParameter {
                name: "num_envs".into(),
                value: num_envs.to_string(),
                expected: "1 to 2²⁰ environments".into(),
            });
        }
        if threads == Some(0) || threads.is_some_and(|t| t > 1024) {
            return Err(Error::InvalidParameter {
                name: "num_threads".into(),
                value: format!("{threads:?}"),
                expected: "1 to 1024 threads, or None for one per core".into(),
            });
        }
        let need = estimated_bytes(num_envs, model.dof());
        check_memory("num_envs", num_envs, need, available_memory())?;
        let first = Env::new(model, config)?;
        let envs = vec![first; num_envs];
        let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
        let mut pool = Workers::new(threads)?;
        // Each thread's workspace for packs of SIMD lanes, now, so that no step allocates: every
        // thread runs this job once and waits (up to 1 s) until all have, so that each worker
        // wakes up to take it while the others still run it.
        let model = envs[0].model().clone();
        let arrived = AtomicUsize::new(0);
        pool.run(&|| {
            uwarm_core::sim::prepare_pack_workspace(&model);
            arrived.fetch_add(1, Ordering::SeqCst);
            let t0 = Instant::now();
            while arrived.load(Ordering::SeqCst) < threads && t0.elapsed() < Duration::from_secs(1) {
                std::thread::yield_now();
            }
        });
        Ok(BatchEnv { needs_reset: vec![false; num_envs], envs, pool, was_reset: false, autoreset: true })
    }

    /// NEXT_STEP autoreset on (default) or off. Off (Gymnasium's DISABLED mode), stepping an
    /// env that ended is an `Error::State`: reset it first ([`BatchEnv::reset_masked`]).
    pub fn set_autoreset(&mut self, on: bool) {
        self.autoreset = on;
    }

    /// Compute the hydrodynamic torque of the info in every env (default false).
    pub fn set_compute_hydrodynamics(&mut self, on: bool) {
        self.envs.iter_mut().for_each(|e| e.compute_hydrodynamics = on);
    }
    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }
    /// Threads that step the envs: the caller plus `num_threads() − 1` workers.
    pub fn num_threads(&self) -> usize {
        self.pool.threads()
    }
    /// Joints per env.
    pub fn dof(&self) -> usize {
        self.envs[0].dof()
    }
    /// Observation length per env.
    pub fn obs_dim(&self) -> usize {
        self.envs[0].obs_dim()
    }
    /// The envs (read-only).
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }
    /// Whether the batch was reset (step allowed).
    pub fn was_reset(&self) -> bool {
        self.was_reset
    }
    pub(crate) fn set_state_parts(&mut self, envs: Vec<Env>, flags: Vec<bool>, was_reset: bool) {
        self.envs = envs;
        self.needs_reset = flags;
        self.was_reset = was_reset;
    }
    /// Envs that will be reset by the next step (NEXT_STEP autoreset).
    pub fn needs_reset(&self) -> &[bool] {
        &self.needs_reset
    }

    /// Reset every env: env i gets `seeds[i]` (None: the next seed of its chain) and
    /// `trajectory` for this episode. Writes N × obs_dim observations.
    pub fn reset(&mut self, seeds: &[Option<u64>], trajectory: Option<&FourierTrajectory>, obs: &mut [f64]) -> Result<()> {
        let (n, d) = (self.num_envs(), self.obs_dim());
        if seeds.len() != n {
            return Err(Error::SizeMismatch { name: "seeds".into(), expected: n, got: seeds.len() });
        }
        check_len("obs", obs, n * d)?;
        if let Some(t) = trajectory {
            if t.dof != self.dof() {
                return Err(Error::SizeMismatch { name: "trajectory dof".into(), expected: self.dof(), got: t.dof });
            }
        }
        let work = (RowsMut(&mut self.envs[..], 1), RowsMut(obs, d), Rows(seeds, 1));
        self.pool.run_chunks(n, CHUNK, work, |(e, o, s)| {
            for ((e, o), s) in e.0.iter_mut().zip(o.0.chunks_mut(d)).zip(s.0) {
                e.reset(*s, trajectory, o)?;
            }
            Ok(())
        })?;
        self.needs_reset.fill(false);
        self.was_reset = true;
        Ok(())
    }

    /// Reset the envs with `mask[i]` set (seed `seeds[i]`, None: the next of its chain), writing
    /// their rows of `obs` (N × obs_dim; other rows untouched) and clearing their autoreset
    /// flags; Gymnasium's `reset(options={"reset_mask": mask})`.
    pub fn reset_masked(&mut self, mask: &[bool], seeds: &[Option<u64>], trajectory: Option<&FourierTrajectory>, obs: &mut [f64]) -> Result<()> {
        let (n, d) = (self.num_envs(), self.obs_dim());
        if mask.len() != n {
            return Err(Error::SizeMismatch { name: "reset_mask".into(), expected: n, got: mask.len() });
        }
        if seeds.len() != n {
            return Err(Error::SizeMismatch { name: "seeds".into(), expected: n, got: seeds.len() });
        }
        check_len("obs", obs, n * d)?;
        if !self.was_reset && !mask.iter().all(|m| *m) {
            return Err(Error::State("reset(options={\"reset_mask\": ...}) before a full reset(): reset every env first".into()));
        }
        if let Some(t) = trajectory {
            if t.dof != self.dof() {
                return Err(Error::SizeMismatch { name: "trajectory dof".into(), expected: self.dof(), got: t.dof });
            }
        }
        let work = (RowsMut(&mut self.envs[..], 1), RowsMut(&mut self.needs_reset[..], 1), RowsMut(obs, d), Rows(mask, 1), Rows(seeds, 1));
        self.pool.run_chunks(n, CHUNK, work, |(e, f, o, m, s)| {
            for ((((e, f), o), m), s) in e.0.iter_mut().zip(f.0).zip(o.0.chunks_mut(d)).zip(m.0).zip(s.0) {
                if *m {
                    *f = false;
                    e.reset(*s, trajectory, o)?;
                }
            }
            Ok(())
        })?;
        self.was_reset = true;
        Ok(())
    }

    /// Reset now (seed: the next of each env's chain) every env that ended on the last step,
    /// writing their rows of `obs` (N × obs_dim; other rows untouched) and clearing their
    /// autoreset flags: the same-step autoreset of stable-baselines3's `VecEnv`.
    pub fn reset_done(&mut self, obs: &mut [f64]) -> Result<()> {
        let d = self.obs_dim();
        check_len("obs", obs, self.num_envs() * d)?;
        let n = self.num_envs();
        let work = (RowsMut(&mut self.envs[..], 1), RowsMut(&mut self.needs_reset[..], 1), RowsMut(obs, d));
        self.pool.run_chunks(n, CHUNK, work, |(e, f, o)| {
            for ((e, f), o) in e.0.iter_mut().zip(f.0).zip(o.0.chunks_mut(d)) {
                if *f {
                    *f = false;
                    e.reset(None, None, o)?;
                }
            }
            Ok(())
        })
    }

    /// Step every env with its row of `actions` (N × dof, normalised torques), autoresetting
    /// those that ended on the previous step. Inputs are checked before any env moves.
    pub fn step(&mut self, actions: &[f64], out: BatchOut<'_>) -> Result<()> {
        let (n, d, dof) = (self.num_envs(), self.obs_dim(), self.dof());
        if !self.was_reset {
            return Err(Error::State("step() called before reset()".into()));
        }
        check_len("actions", actions, n * dof)?;
        check_finite("actions", actions)?;
        out.check(n, d, dof)?;
        if !self.autoreset {
            if let Some(i) = self.needs_reset.iter().position(|f| *f) {
                return Err(Error::State(format!(
                    "env {i} has ended (terminated or truncated) and autoreset is off: reset it (reset_mask) before stepping"
                )));
            }
        }
        // The caller and the pool's workers take chunks of CHUNK envs until none are left.
        let work = (RowsMut(&mut self.envs[..], 1), RowsMut(&mut self.needs_reset[..], 1), Rows(actions, dof), OutRows(out, d, dof));
        self.pool.run_chunks(n, CHUNK, work, |(e, f, a, o)| step_rows(e.0, f.0, a.0, o.0, d, dof))
    }
}

/// Step `envs` (autoresetting those flagged) with their rows of `actions`, writing their rows
/// of `out`; stops at the first error. The envs that step go in packs of [`LANES`]
/// ([`Env::step_pack`]: SIMD lanes when they share their episode model), the others reset.
fn step_rows(envs: &mut [Env], flags: &mut [bool], actions: &[f64], out: BatchOut<'_>, d: usize, dof: usize) -> Result<()> {
    // Autoresets first: an env that resets does not step (NEXT_STEP autoreset).
    for (k, env) in envs.iter_mut().enumerate() {
        if !flags[k] {
            continue;
        }
        let rows = k * dof..(k + 1) * dof;
        env.reset(None, None, &mut out.obs[k * d..(k + 1) * d])?;
        out.reward[k] = 0.0;
        out.terminated[k] = false;
        out.truncated[k] = false;
        out.has_info[k] = false;
        for v in [&mut *out.tracking_error, &mut *out.tau, &mut *out.disturbance_torque, &mut *out.friction_torque, &mut *out.hydrodynamic_torque] {
            v[rows.clone()].fill(0.0);
        }
        out.reward_tracking[k] = 0.0;
        out.reward_effort[k] = 0.0;
    }
    // The others, in packs of up to LANES (rows in order; the envs just reset are skipped and
    // their flag cleared).
    let mut rows = envs.iter_mut().zip(out.obs.chunks_mut(d)).zip(actions.chunks(dof)).zip(flags.iter_mut()).enumerate().filter_map(
        |(k, (((env, obs), action), flag))| {
            if *flag {
                *flag = false;
                None
            } else {
                Some((k, env, obs, action, flag))
            }
        },
    );
    loop {
        let mut index = [usize::MAX; LANES];
        let mut flag: [Option<&mut bool>; LANES] = Default::default();
        let mut pack: [Option<(&mut Env, &[f64], &mut [f64])>; LANES] = Default::default();
        for ((slot, ix), fl) in pack.iter_mut().zip(index.iter_mut()).zip(flag.iter_mut()) {
            if let Some((k, env, obs, action, f)) = rows.next() {
                *slot = Some((env, action, obs));
                *ix = k;
                *fl = Some(f);
            }
        }
        if pack[0].is_none() {
            return Ok(());
        }
        let mut results: [Result<StepResult>; LANES] = std::array::from_fn(|_| Ok(StepResult { reward: 0.0, terminated: false, truncated: false }));
        Env::step_pack(&mut pack, &mut results);
        for (((slot, r), &k), fl) in pack.iter().zip(results).zip(&index).zip(flag) {
            let (Some((env, _, _)), Some(fl)) = (slot, fl) else { continue };
            let StepResult { reward, terminated, truncated } = r?;
            let rows = k * dof..(k + 1) * dof;
            *fl = terminated || truncated;
            out.reward[k] = reward;
            out.terminated[k] = terminated;
            out.truncated[k] = truncated;
            out.has_info[k] = true;
            let i = &env.info;
            out.tracking_error[rows.clone()].copy_from_slice(&i.tracking_error);
            out.tau[rows.clone()].copy_from_slice(&i.tau);
            out.disturbance_torque[rows.clone()].copy_from_slice(&i.disturbance_torque);
            out.friction_torque[rows.clone()].copy_from_slice(&i.friction_torque);
            out.hydrodynamic_torque[rows].copy_from_slice(&i.hydrodynamic_torque);
            out.reward_tracking[k] = i.reward_tracking;
            out.reward_effort[k] = i.reward_effort;
        }
    }
}
