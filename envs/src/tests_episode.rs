//! Tests of the fast path on the one episode engine: the paper ordering of P1–P3, a
//! hand-written Gymnasium-style loop over `Env` on many scenario options, parallel runs equal
//! single ones, metrics of known signals, robustness on perturbed scenarios.

use crate::*;
use std::sync::Arc;
use uwarm_core::control::computed_torque::{ComputedTorque, ComputedTorqueGains};
use uwarm_core::control::mpc::{Mpc, MpcGains};
use uwarm_core::control::{Controller, ModelCompensatedRbfSmc, Pid, PidGains, RbfSmc, SmcGains};
use uwarm_core::ident::{paper_identification, IdentifiedDynamics};
use uwarm_core::{paper_model, Disturbance, DisturbanceComponent};

fn p3() -> ModelCompensatedRbfSmc {
    let ident = paper_identification(&paper_model(), None, 0).unwrap();
    ModelCompensatedRbfSmc::new(SmcGains::paper(), IdentifiedDynamics::new(ident).unwrap()).unwrap()
}

fn env(cfg: ScenarioConfig) -> Env {
    let mut e = Env::new(Arc::new(paper_model()), cfg).unwrap();
    e.compute_hydrodynamics = false;
    e
}

#[test]
fn paper_scenario_orders_p3_p2_p1_on_every_seed() {
    let e = env(ScenarioConfig::paper());
    let seeds: Vec<u64> = (0..3).collect();
    let r1 = run_episodes(&Pid::paper(), &e, &seeds).unwrap();
    let r2 = run_episodes(&RbfSmc::paper(), &e, &seeds).unwrap();
    let r3 = run_episodes(&p3(), &e, &seeds).unwrap();
    for k in 0..seeds.len() {
        let (a, b, c) = (&r1[k].metrics, &r2[k].metrics, &r3[k].metrics);
        for r in [&r1[k], &r2[k], &r3[k]] {
            assert!(r.diverged.is_none() && r.truncated && !r.terminated && r.steps == 10_000);
        }
        assert!(c.max_error < b.max_error && b.max_error < a.max_error);
        assert!(c.rms_error < b.rms_error && b.rms_error < a.rms_error);
        for i in 0..3 {
            assert!(c.chattering[i] < b.chattering[i], "joint {i}");
        }
    }
}

#[test]
fn control_period_must_match_frame_skip() {
    let mut e = env(ScenarioConfig { frame_skip: 2, max_episode_steps: Some(100), ..ScenarioConfig::paper() });
    assert!(matches!(run_episode(&mut Pid::paper(), &mut e, 0), Err(uwarm_core::Error::InvalidParameter { .. })));
    let mut g = PidGains::paper();
    g.dt = 2e-3;
    let ep = run_episode(&mut Pid::new(g).unwrap(), &mut e, 0).unwrap();
    assert_eq!(ep.steps, 100);
}

/// The Gymnasium loop written out by hand over `Env::step` (what a Python `predict` loop does).
fn manual(ctrl: &mut dyn Controller, env: &mut Env, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>, usize) {
    let n = env.dof();
    let mut obs = vec![0.0; env.obs_dim()];
    env.reset(Some(seed), None, &mut obs).unwrap();
    ctrl.reset();
    let (mut e, mut t, mut a) = (vec![], vec![], vec![]);
    let mut act = vec![0.0; n];
    let mut steps = 0;
    loop {
        ctrl.act(&obs, &mut act).unwrap();
        let r = env.step(&act, &mut obs).unwrap();
        // The error and torque as the info reports them: e from the noise-free state.
        let st = &env.simulator().state;
        let (qd, _, _) = env.trajectory().eval(st.time);
        for i in 0..n {
            e.push(qd[i] - st.q[i]);
        }
        t.extend_from_slice(&env.info.tau);
        a.extend_from_slice(&act);
        steps += 1;
        if r.terminated || r.truncated {
            return (e, t, a, steps);
        }
    }
}

#[test]
fn fast_path_is_the_env_loop_on_every_scenario_option() {
    let mut dr = DomainRandomization::default();
    dr.mass = Some([0.9, 1.1]);
    dr.friction = Some([0.8, 1.2]);
    dr.drag = Some([0.8, 1.2]);
    dr.added_mass = Some([0.9, 1.1]);
    dr.current = Some([0.1, 0.1, 0.05]);
    let ou = Disturbance { components: vec![DisturbanceComponent::by_name("ou", vec![5.0, 20.0, 15.0, 10.0, 8.0, 5.0], None, &[0.05]).unwrap()] };
    let configs = [
        ScenarioConfig { max_episode_steps: Some(400), ..ScenarioConfig::paper() },
        ScenarioConfig {
            max_episode_steps: Some(300),
            randomization: dr,
            observation_noise: vec![1e-4],
            preview: PreviewConfig { count: 3, interval: 0.02 },
            frame_skip: 2,
            disturbance: ou,
            ..ScenarioConfig::paper_random()
        },
    ];
    for cfg in configs {
        let fs = cfg.frame_skip;
        let mut g = SmcGains::paper();
        g.dt = 1e-3 * fs as f64;
        let ctrl = RbfSmc::new(g).unwrap();
        let mut e = env(cfg);
        let ep = run_episode(&mut ctrl.clone(), &mut e, 9).unwrap();
        let (err, tau, act, steps) = manual(&mut ctrl.clone(), &mut e, 9);
        assert_eq!(ep.steps, steps);
        assert_eq!(ep.torques, tau);
        assert_eq!(ep.actions, act);
        for (x, y) in ep.errors.iter().zip(&err) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        // Parallel runs on copies of the template equal single runs, whatever the seed order.
        let many = run_episodes(&ctrl, &e, &[3, 9, 4]).unwrap();
        assert_eq!(many[1].errors, ep.errors);
        assert_ne!(many[0].errors, many[1].errors);
    }
}

#[test]
fn metrics_of_known_signals() {
    // e = ±0.1 alternating on joint 0, torque alternating ±1: rms 0.1, Δτ = ±2 → std 2.
    let (mut e, mut t) = (vec![], vec![]);
    for k in 0..1000 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        e.extend_from_slice(&[0.1 * s, 0.0]);
        t.extend_from_slice(&[s, 3.0]);
    }
    let m = metrics(&e, &t, 2, 250);
    assert!((m.rms_error_joint[0] - 0.1).abs() < 1e-12);
    assert!((m.max_error - 0.1).abs() < 1e-12);
    assert!((m.chattering[0] - 2.0).abs() < 1e-2);
    assert_eq!(m.chattering[1], 0.0);
    assert!((m.saturation_fraction - 0.25).abs() < 1e-12);
}

#[test]
fn robust_on_random_trajectories_perturbed_models_and_other_disturbances() {
    // Random trajectories, ±20 % masses, ±30 % friction, C_D/C_A × 0.7–1.3, coloured and
    // impulsive disturbances: no divergence, torques within limits, adaptive weights within
    // their boxes, error bounded.
    let base = paper_model();
    let ctrls: Vec<Box<dyn Controller>> = vec![Box::new(Pid::paper()), Box::new(RbfSmc::paper()), Box::new(p3())];
    for k in 0..4u64 {
        let f = |i: usize| 1.0 + 0.2 * (((k as usize * 7 + i * 3) % 5) as f64 - 2.0) / 2.0;
        let model = base
            .scaled(&(0..6).map(f).collect::<Vec<_>>(), &(0..6).map(|i| 2.0 - f(i) * 1.5 + 0.5).collect::<Vec<_>>(), 0.7 + 0.2 * k as f64, 1.3 - 0.2 * k as f64)
            .unwrap();
        let sigma = vec![5.0, 20.0, 15.0, 10.0, 8.0, 5.0];
        let dist = match k % 2 {
            0 => Disturbance { components: vec![DisturbanceComponent::by_name("ou", sigma.clone(), None, &[0.05]).unwrap()] },
            _ => Disturbance { components: vec![DisturbanceComponent::by_name("impulse", sigma.iter().map(|s| 3.0 * s).collect(), None, &[4.0, 0.05]).unwrap()] },
        };
        let cfg = ScenarioConfig {
            disturbance: dist,
            max_episode_steps: Some(6000),
            trajectory: TrajectorySource::Fixed(random_tracking_trajectory(500 + k, 1.4)),
            ..ScenarioConfig::paper()
        };
        let lim = model.torque_limits();
        let e = Env::new(Arc::new(model), cfg).unwrap();
        for c in &ctrls {
            let ep = run_episodes(&**c, &e, &[k]).unwrap().remove(0);
            assert!(ep.diverged.is_none() && ep.truncated, "{} diverged: {:?}", c.name(), ep.diverged);
            assert!(ep.torques.iter().zip(lim.iter().cycle()).all(|(t, l)| t.is_finite() && t.abs() <= *l));
            assert!(ep.max_weight <= 500.0);
            assert!(ep.metrics.max_error < 0.2, "{}: {}", c.name(), ep.metrics.max_error);
        }
    }
}

fn ident() -> IdentifiedDynamics {
    IdentifiedDynamics::new(paper_identification(&paper_model(), None, 0).unwrap()).unwrap()
}

    #[test]
    fn invalid_observations_leave_the_state_unchanged() {
        let mut sc = env(ScenarioConfig { max_episode_steps: Some(50), ..ScenarioConfig::paper() });
        let cs: Vec<Box<dyn Controller>> =
            vec![Box::new(ComputedTorque::new(ComputedTorqueGains::paper(), ident()).unwrap()), Box::new(Mpc::new(MpcGains::paper(), ident()).unwrap())];
        for mut c in cs {
            // Warm the controller up on a real episode, then compare a copy that saw bad input.
            let _ = run_episode(&mut *c, &mut sc, 1).unwrap();
            let obs: Vec<f64> = (0..42).map(|i| 0.3 + 0.01 * i as f64).collect();
            let mut clean = c.clone_box();
            let mut a = vec![0.5; 6];
            for bad in [f64::NAN, f64::INFINITY, 1e300] {
                let mut o = obs.clone();
                o[9] = bad;
                assert!(c.act(&o, &mut a).is_err());
                assert_eq!(a, vec![0.0; 6], "{}: zero action on bad input", c.name());
            }
            assert!(matches!(c.act(&obs[..41], &mut a), Err(uwarm_core::Error::SizeMismatch { .. })));
            let (mut a1, mut a2) = (vec![0.0; 6], vec![0.0; 6]);
            c.act(&obs, &mut a1).unwrap();
            clean.act(&obs, &mut a2).unwrap();
            assert_eq!(a1, a2, "{}: bad input changed the state", c.name());
        }
    }

    #[test]
    fn model_based_controllers_track_the_paper_trajectory() {
        // 1 s of the paper scenario (disturbance, water, temperature drift): both controllers
        // on the identified model stay within P2's documented max error (1.6e-3 rad).
        let mut sc = env(ScenarioConfig { max_episode_steps: Some(1000), ..ScenarioConfig::paper() });
        let mut ct = ComputedTorque::new(ComputedTorqueGains::paper(), ident()).unwrap();
        let mut mpc = Mpc::new(MpcGains::paper(), ident()).unwrap();
        for c in [&mut ct as &mut dyn Controller, &mut mpc] {
            let ep = run_episode(c, &mut sc, 0).unwrap();
            eprintln!("{}: rms {:.3e} max {:.3e} joints {:?}", c.name(), ep.metrics.rms_error, ep.metrics.max_error, ep.metrics.max_error_joint);
            assert!(ep.diverged.is_none());
            assert!(ep.metrics.max_error < 1.6e-3, "{}: max error {}", c.name(), ep.metrics.max_error);
        }
    }
