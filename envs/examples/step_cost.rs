//! Cost of one env step of the paper scenario, with and without the hydrodynamic breakdown,
//! and of a batch of 256 on 1 and 2 threads. `cargo run --release -p uwarm-envs --example step_cost`.

use std::sync::Arc;
use std::time::Instant;
use uwarm_envs::{BatchEnv, BatchOut, Env, ScenarioConfig};

fn single(hydro: bool, steps: usize) -> f64 {
    let mut env = Env::new(Arc::new(uwarm_core::paper_model()), ScenarioConfig::paper()).unwrap();
    env.compute_hydrodynamics = hydro;
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(0), None, &mut obs).unwrap();
    let t = Instant::now();
    for k in 0..steps {
        let a = [0.1 * ((k % 7) as f64 - 3.0) / 3.0; 6];
        let r = env.step(&a, &mut obs).unwrap();
        if r.terminated || r.truncated {
            env.reset(None, None, &mut obs).unwrap();
        }
    }
    t.elapsed().as_secs_f64() / steps as f64 * 1e6
}

fn batched(threads: usize, n: usize, steps: usize) -> f64 {
    batched_with(ScenarioConfig::paper(), threads, n, steps)
}

/// Every parameter domain randomisation draws, each env its own model (packs of variants).
fn randomized() -> ScenarioConfig {
    ScenarioConfig {
        randomization: uwarm_envs::DomainRandomization {
            mass: Some([0.9, 1.1]),
            friction: Some([0.8, 1.2]),
            drag: Some([0.8, 1.2]),
            added_mass: Some([0.8, 1.2]),
            current: Some([0.1, 0.1, 0.1]),
        },
        ..ScenarioConfig::paper()
    }
}

fn batched_with(cfg: ScenarioConfig, threads: usize, n: usize, steps: usize) -> f64 {
    let mut b = BatchEnv::new(Arc::new(uwarm_core::paper_model()), cfg, n, Some(threads)).unwrap();
    let d = b.obs_dim();
    let mut obs = vec![0.0; n * d];
    let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
    b.reset(&seeds, None, &mut obs).unwrap();
    let (mut r, mut te, mut tr, mut hi) = (vec![0.0; n], vec![false; n], vec![false; n], vec![false; n]);
    let mut m = vec![vec![0.0; n * 6]; 5];
    let (mut rt, mut re) = (vec![0.0; n], vec![0.0; n]);
    let acts = vec![0.05; n * 6];
    let t = Instant::now();
    for _ in 0..steps {
        let [e, ta, di, f, h] = &mut m[..] else { unreachable!() };
        let out = BatchOut {
            obs: &mut obs,
            reward: &mut r,
            terminated: &mut te,
            truncated: &mut tr,
            has_info: &mut hi,
            tracking_error: e,
            tau: ta,
            disturbance_torque: di,
            friction_torque: f,
            hydrodynamic_torque: h,
            reward_tracking: &mut rt,
            reward_effort: &mut re,
        };
        b.step(&acts, out).unwrap();
    }
    (n * steps) as f64 / t.elapsed().as_secs_f64()
}

fn best(f: impl Fn() -> f64, better_is_less: bool) -> f64 {
    let v: Vec<f64> = (0..5).map(|_| f()).collect();
    v.iter().copied().fold(if better_is_less { f64::INFINITY } else { 0.0 }, |a, b| if better_is_less { a.min(b) } else { a.max(b) })
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("randomized") {
        // The domain-randomised batch alone, one thread, long (for `perf record`).
        let one = best(|| batched_with(randomized(), 1, 256, 400), false);
        println!("randomised batch 256, 1 thread: {one:.0} env-steps/s");
        return;
    }
    if std::env::args().nth(1).as_deref() == Some("batch") {
        // The shared-model batch alone, one thread, long (for `perf record`).
        let one = best(|| batched(1, 256, 400), false);
        println!("batch 256, 1 thread: {one:.0} env-steps/s");
        return;
    }
    // Best of 5: the machine may be shared.
    println!("simulator step alone:                     {:.2} µs", best(|| sim_only(20_000), true));
    println!("single step, with hydrodynamic info:      {:.2} µs", best(|| single(true, 20_000), true));
    println!("single step, without:                     {:.2} µs", best(|| single(false, 20_000), true));
    let one = best(|| batched(1, 256, 100), false);
    let two = best(|| batched(2, 256, 100), false);
    println!("batch 256, 1 thread: {one:.0} env-steps/s; 2 threads: {two:.0} ({:.2}×)", two / one);
    let one = best(|| batched_with(randomized(), 1, 256, 100), false);
    let two = best(|| batched_with(randomized(), 2, 256, 100), false);
    println!("randomised batch 256, 1 thread: {one:.0} env-steps/s; 2 threads: {two:.0} ({:.2}×)", two / one);
}


fn sim_only(steps: usize) -> f64 {
    let mut sim = uwarm_core::Simulator::new(Arc::new(uwarm_core::paper_model()));
    sim.set_disturbance(uwarm_core::Disturbance::paper()).unwrap();
    let (q, qd, _) = uwarm_core::FourierTrajectory::paper_tracking().eval(0.0);
    sim.reset(0, &q, &qd).unwrap();
    let t = Instant::now();
    for k in 0..steps {
        let a = [10.0 * ((k % 7) as f64 - 3.0) / 3.0; 6];
        if sim.step(&a).is_err() {
            sim.reset(0, &q, &qd).unwrap();
        }
    }
    t.elapsed().as_secs_f64() / steps as f64 * 1e6
}
