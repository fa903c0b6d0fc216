//! An env step allocates nothing on the heap: a counting global allocator watches
//! `Env::step` (every scenario option that runs per step: random trajectory, domain
//! randomisation, observation noise, preview, frame_skip, hydrodynamic info) and
//! `BatchEnv::step` on one to three threads (the caller and its workers), with and without
//! domain randomisation (packs of SIMD lanes form only without), after a warm-up step, between
//! resets.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use uwarm_envs::*;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn full_config() -> ScenarioConfig {
    ScenarioConfig {
        randomization: DomainRandomization { mass: Some([0.9, 1.1]), current: Some([0.1, 0.1, 0.1]), ..Default::default() },
        observation_noise: vec![1e-4],
        preview: PreviewConfig { count: 3, interval: 0.01 },
        frame_skip: 2,
        ..ScenarioConfig::paper_random()
    }
}

// Run without libtest's harness (`harness = false` in Cargo.toml): the counter is global, and
// the harness's own threads allocate now and then.
fn main() {
    env_step_does_not_allocate();
    batch_step_does_not_allocate();
    println!("no_alloc: Env::step and BatchEnv::step (one env at a time and in SIMD packs) on 1, 2 and 3 threads allocate nothing: ok");
}

fn env_step_does_not_allocate() {
    for (cfg, hydro) in [(ScenarioConfig::paper(), false), (ScenarioConfig::paper(), true), (full_config(), true)] {
        let mut env = Env::new(Arc::new(uwarm_core::paper_model()), cfg).unwrap();
        env.compute_hydrodynamics = hydro;
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(Some(3), None, &mut obs).unwrap();
        let a = [0.1, -0.2, 0.05, 0.0, 0.3, -0.1];
        env.step(&a, &mut obs).unwrap(); // warm-up
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..500 {
            env.step(&a, &mut obs).unwrap();
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(after - before, 0, "{} heap allocations in 500 env steps", after - before);
    }
}

/// No domain randomisation: one model for every env, so the batch steps packs of SIMD lanes
/// (docs/model.md §7); frame skip, noise, preview and the hydrodynamic info on.
fn shared_config() -> ScenarioConfig {
    ScenarioConfig { randomization: DomainRandomization::default(), ..full_config() }
}

fn batch_step_does_not_allocate() {
    for (threads, cfg, hydro) in [(1, full_config(), false), (2, full_config(), false), (3, full_config(), false), (1, shared_config(), true), (2, shared_config(), true), (3, shared_config(), false)] {
        let n = 22; // guided chunks of 8, the last of 6 (packs of 4 and 2)
        let mut b = BatchEnv::new(Arc::new(uwarm_core::paper_model()), cfg, n, Some(threads)).unwrap();
        b.set_compute_hydrodynamics(hydro);
        let (d, dof) = (b.obs_dim(), b.dof());
        let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
        let mut obs = vec![0.0; n * d];
        b.reset(&seeds, None, &mut obs).unwrap();
        let (mut rew, mut te, mut tr, mut hi) = (vec![0.0; n], vec![false; n], vec![false; n], vec![false; n]);
        let mut m = vec![vec![0.0; n * dof]; 5];
        let (mut rt, mut re) = (vec![0.0; n], vec![0.0; n]);
        let acts = vec![0.05; n * dof];
        let mut step = |b: &mut BatchEnv| {
            let [e, t, dt, f, h] = &mut m[..] else { unreachable!() };
            b.step(
                &acts,
                BatchOut {
                    obs: &mut obs,
                    reward: &mut rew,
                    terminated: &mut te,
                    truncated: &mut tr,
                    has_info: &mut hi,
                    tracking_error: e,
                    tau: t,
                    disturbance_torque: dt,
                    friction_torque: f,
                    hydrodynamic_torque: h,
                    reward_tracking: &mut rt,
                    reward_effort: &mut re,
                },
            )
            .unwrap();
        };
        for _ in 0..5 {
            step(&mut b); // warm-up: the pool's threads start and wait
        }
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..200 {
            step(&mut b);
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        // The job is published by reference and the threads woken by a condition variable:
        // nothing is boxed or queued per step.
        assert_eq!(after - before, 0, "{} heap allocations in 200 batch steps of {n} envs on {threads} threads", after - before);
    }
}
