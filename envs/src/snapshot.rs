//! State capture: a running env (or batch) as bytes, restored bit-identically into an env built
//! with the same scenario, so that a copy continues exactly as the original (planning, MPC,
//! checkpoints, pickling across processes).
//!
//! The snapshot holds everything an episode carries from step to step: the simulator state
//! (q, q̇, time, temperature, its RNG stream, the disturbance state, step count), the env's
//! RNG streams (scenario stream, seed chain), its episode status, step count and seed, the
//! reference trajectory and the last info. The episode model under domain randomisation is
//! not stored: it is drawn again from the episode seed (the same draws as at reset). The
//! scenario (model, configuration) is not stored either: the snapshot restores only into an
//! env of the same dof, observation length and episode length, built with the same
//! arguments (the Python bindings pickle those arguments beside the snapshot).
//!
//! Layout: little-endian 64-bit words (u64 or f64 bits), after a magic word.

use crate::batch::BatchEnv;
use crate::env::{Env, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use uwarm_core::disturbance::DisturbanceState;
use uwarm_core::{Error, FourierTrajectory, Result};

const ENV_MAGIC: u64 = 0x5557_454E_5653_0001; // "UWENVS" v1
const BATCH_MAGIC: u64 = 0x5557_4241_5443_0001; // "UWBATC" v1

struct Writer(Vec<u8>);

impl Writer {
    fn u(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f(&mut self, x: f64) {
        self.u(x.to_bits());
    }
    fn fs(&mut self, v: &[f64]) {
        self.u(v.len() as u64);
        v.iter().for_each(|x| self.f(*x));
    }
    fn rng(&mut self, r: &ChaCha8Rng) {
        for c in r.get_seed().chunks(8) {
            self.u(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        self.u(r.get_stream());
        let p = r.get_word_pos();
        self.u(p as u64);
        self.u((p >> 64) as u64);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u(b.len() as u64);
        self.0.extend_from_slice(b);
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

fn corrupt(what: &str) -> Error {
    Error::InvalidParameter { name: "state".into(), value: format!("a snapshot that ends or breaks at {what}"), expected: "a snapshot written by get_state()".into() }
}

impl<'a> Reader<'a> {
    fn u(&mut self) -> Result<u64> {
        let s = self.b.get(self.at..self.at + 8).ok_or_else(|| corrupt("a word"))?;
        self.at += 8;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn f(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u()?))
    }
    fn len(&mut self, max: usize) -> Result<usize> {
        let n = self.u()? as usize;
        if n > max {
            return Err(corrupt("a length"));
        }
        Ok(n)
    }
    fn fs(&mut self, max: usize) -> Result<Vec<f64>> {
        let n = self.len(max)?;
        (0..n).map(|_| self.f()).collect()
    }
    fn fs_into(&mut self, out: &mut [f64]) -> Result<()> {
        if self.len(out.len())? != out.len() {
            return Err(corrupt("a joint vector"));
        }
        for o in out.iter_mut() {
            *o = self.f()?;
        }
        Ok(())
    }
    fn rng(&mut self) -> Result<ChaCha8Rng> {
        let mut seed = [0u8; 32];
        for c in seed.chunks_mut(8) {
            c.copy_from_slice(&self.u()?.to_le_bytes());
        }
        let mut r = ChaCha8Rng::from_seed(seed);
        r.set_stream(self.u()?);
        let lo = self.u()? as u128;
        let hi = self.u()? as u128;
        r.set_word_pos(lo | (hi << 64));
        Ok(r)
    }
    fn bytes(&mut self, max: usize) -> Result<&'a [u8]> {
        let n = self.len(max)?;
        let s = self.b.get(self.at..self.at + n).ok_or_else(|| corrupt("a string"))?;
        self.at += n;
        Ok(s)
    }
}

impl Env {
    fn write_state(&self, w: &mut Writer) {
        w.u(ENV_MAGIC);
        w.u(self.dof() as u64);
        w.u(self.obs_dim() as u64);
        w.u(self.episode_steps as u64);
        w.u(match self.status {
            Status::NotReset => 0,
            Status::Running => 1,
            Status::Done => 2,
        });
        w.u(self.steps as u64);
        w.u(self.episode_seed);
        w.rng(&self.scenario_rng);
        w.rng(&self.seed_chain);
        let t = &self.trajectory;
        w.u(t.harmonics as u64);
        w.f(t.base_frequency);
        w.fs(&t.a);
        w.fs(&t.b);
        w.fs(&t.q_init);
        let st = &self.sim.state;
        w.fs(st.q.as_slice());
        w.fs(st.qd.as_slice());
        w.f(st.time);
        w.f(st.temperature);
        w.rng(&st.rng);
        w.fs(&st.disturbance_state.to_words());
        w.u(st.steps);
        w.u(st.diverged as u64);
        let i = &self.info;
        for v in [&i.tracking_error, &i.tau, &i.disturbance_torque, &i.friction_torque, &i.hydrodynamic_torque] {
            w.fs(v);
        }
        w.f(i.reward_tracking);
        w.f(i.reward_effort);
        w.u(i.diverged as u64);
        w.u(i.joint_limit_violated as u64);
        w.bytes(self.divergence.as_deref().unwrap_or("").as_bytes());
    }

    fn read_state(&mut self, r: &mut Reader<'_>) -> Result<()> {
        if r.u()? != ENV_MAGIC {
            return Err(Error::InvalidParameter { name: "state".into(), value: "bytes of another format".into(), expected: "an env snapshot of get_state()".into() });
        }
        let n = self.dof();
        for (name, want) in [("dof", n), ("observation length", self.obs_dim()), ("episode steps", self.episode_steps)] {
            let got = r.u()? as usize;
            if got != want {
                return Err(Error::InvalidParameter {
                    name: "state".into(),
                    value: format!("a snapshot of an env with {name} {got}"),
                    expected: format!("a snapshot of an env built with the same arguments ({name} {want})"),
                });
            }
        }
        let status = match r.u()? {
            0 => Status::NotReset,
            1 => Status::Running,
            2 => Status::Done,
            _ => return Err(corrupt("the status")),
        };
        let steps = r.u()? as usize;
        let episode_seed = r.u()?;
        let scenario_rng = r.rng()?;
        let seed_chain = r.rng()?;
        let harmonics = r.u()? as usize;
        let w = r.f()?;
        let a = r.fs(1 << 20)?;
        let b = r.fs(1 << 20)?;
        let q_init = r.fs(n)?;
        if a.len() != harmonics * n || b.len() != harmonics * n || q_init.len() != n {
            return Err(corrupt("the trajectory"));
        }
        let trajectory = FourierTrajectory::new(a, b, q_init, w)?;
        // Everything read and checked: now change the env.
        let mut q = vec![0.0; n];
        let mut qd = vec![0.0; n];
        r.fs_into(&mut q)?;
        r.fs_into(&mut qd)?;
        let time = r.f()?;
        let temperature = r.f()?;
        let rng = r.rng()?;
        let dist = DisturbanceState::from_words(&r.fs(1 << 16)?)?;
        let sim_steps = r.u()?;
        let sim_diverged = r.u()? != 0;
        let mut info = self.info.clone();
        for v in [&mut info.tracking_error, &mut info.tau, &mut info.disturbance_torque, &mut info.friction_torque, &mut info.hydrodynamic_torque] {
            r.fs_into(v)?;
        }
        info.reward_tracking = r.f()?;
        info.reward_effort = r.f()?;
        info.diverged = r.u()? != 0;
        info.joint_limit_violated = r.u()? != 0;
        let msg = std::str::from_utf8(r.bytes(1 << 16)?).map_err(|_| corrupt("the divergence message"))?.to_string();
        // The episode model: drawn again from the episode seed, as at reset.
        if status != Status::NotReset {
            self.scenario_rng = ChaCha8Rng::seed_from_u64(episode_seed ^ crate::env::SCENARIO_STREAM_XOR);
            self.draw_episode_model()?;
        }
        self.status = status;
        self.steps = steps;
        self.episode_seed = episode_seed;
        self.scenario_rng = scenario_rng;
        self.seed_chain = seed_chain;
        self.trajectory = trajectory;
        let st = &mut self.sim.state;
        st.q.as_mut_slice().copy_from_slice(&q);
        st.qd.as_mut_slice().copy_from_slice(&qd);
        st.time = time;
        st.temperature = temperature;
        st.rng = rng;
        st.disturbance_state = dist;
        st.steps = sim_steps;
        st.diverged = sim_diverged;
        self.info = info;
        self.divergence = if msg.is_empty() { None } else { Some(msg) };
        Ok(())
    }

    /// The env's running state as bytes (see the module doc).
    pub fn snapshot(&self) -> Vec<u8> {
        let mut w = Writer(Vec::with_capacity(1024));
        self.write_state(&mut w);
        w.0
    }

    /// Continue from a [`Env::snapshot`] of an env built with the same arguments. On error
    /// (another format, another scenario shape, corrupt bytes) the env is unchanged.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<()> {
        let mut copy = self.clone();
        let mut r = Reader { b: bytes, at: 0 };
        copy.read_state(&mut r)?;
        if r.at != bytes.len() {
            return Err(corrupt("trailing bytes"));
        }
        *self = copy;
        Ok(())
    }
}

impl BatchEnv {
    /// Every env's running state and the autoreset flags as bytes.
    pub fn snapshot(&self) -> Vec<u8> {
        let mut w = Writer(Vec::with_capacity(1024 * self.num_envs()));
        w.u(BATCH_MAGIC);
        w.u(self.num_envs() as u64);
        w.u(self.was_reset() as u64);
        for (e, f) in self.envs().iter().zip(self.needs_reset()) {
            w.u(*f as u64);
            e.write_state(&mut w);
        }
        w.0
    }

    /// Continue from a [`BatchEnv::snapshot`] of a batch built with the same arguments and
    /// number of envs. On error the batch is unchanged.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<()> {
        let mut r = Reader { b: bytes, at: 0 };
        if r.u()? != BATCH_MAGIC {
            return Err(Error::InvalidParameter { name: "state".into(), value: "bytes of another format".into(), expected: "a batch snapshot of get_state()".into() });
        }
        let n = r.u()? as usize;
        if n != self.num_envs() {
            return Err(Error::InvalidParameter {
                name: "state".into(),
                value: format!("a snapshot of {n} envs"),
                expected: format!("a snapshot of {} envs built with the same arguments", self.num_envs()),
            });
        }
        let was_reset = r.u()? != 0;
        let mut envs = self.envs().to_vec();
        let mut flags = vec![false; n];
        for (e, f) in envs.iter_mut().zip(flags.iter_mut()) {
            *f = r.u()? != 0;
            e.read_state(&mut r)?;
        }
        if r.at != bytes.len() {
            return Err(corrupt("trailing bytes"));
        }
        self.set_state_parts(envs, flags, was_reset);
        Ok(())
    }
}
