use super::*;
use crate::ident::{paper_identification, IdentifiedDynamics};

fn p3() -> ModelCompensatedRbfSmc {
    let ident = paper_identification(&crate::config::paper_model(), None, 0).unwrap();
    ModelCompensatedRbfSmc::new(SmcGains::paper(), IdentifiedDynamics::new(ident).unwrap()).unwrap()
}

#[test]
fn paper_scenario_orders_p3_p2_p1_on_every_seed() {
    let sc = Scenario::paper();
    let seeds: Vec<u64> = (0..3).collect();
    let r1 = run_batch(&Pid::paper(), &sc, &seeds).unwrap();
    let r2 = run_batch(&RbfSmc::paper(), &sc, &seeds).unwrap();
    let r3 = run_batch(&p3(), &sc, &seeds).unwrap();
    for k in 0..seeds.len() {
        let (a, b, c) = (&r1[k].metrics, &r2[k].metrics, &r3[k].metrics);
        eprintln!("seed {k}: max P1 {:.5} P2 {:.5} P3 {:.5}; rms {:.6} {:.6} {:.6}", a.max_error, b.max_error, c.max_error, a.rms_error, b.rms_error, c.rms_error);
        eprintln!("  P1 max/joint {:?}", a.max_error_joint);
        eprintln!("  P2 max/joint {:?}", b.max_error_joint);
        eprintln!("  P3 max/joint {:?}", c.max_error_joint);
        eprintln!("  chatter P2 {:?}\n  chatter P3 {:?}", b.chattering, c.chattering);
        eprintln!("  sat {} {} {}", a.saturation_fraction, b.saturation_fraction, c.saturation_fraction);
        assert!(r1[k].diverged.is_none() && r2[k].diverged.is_none() && r3[k].diverged.is_none());
        assert!(c.max_error < b.max_error && b.max_error < a.max_error);
        assert!(c.rms_error < b.rms_error && b.rms_error < a.rms_error);
        for i in 0..3 {
            assert!(c.chattering[i] < b.chattering[i], "joint {i}");
        }
    }
}

#[test]
fn control_period_must_match_frame_skip() {
    let sc = Scenario { steps: 100, frame_skip: 2, ..Scenario::paper() };
    assert!(matches!(run_episode(&mut Pid::paper(), &sc, 0), Err(crate::Error::InvalidParameter { .. })));
    let mut g = PidGains::paper();
    g.dt = 2e-3;
    let ep = run_episode(&mut Pid::new(g).unwrap(), &sc, 0).unwrap();
    assert_eq!(ep.steps, 100);
}

#[test]
fn batch_equals_single_runs() {
    let sc = Scenario { steps: 500, ..Scenario::paper() };
    let b = run_batch(&RbfSmc::paper(), &sc, &[4, 5]).unwrap();
    let single = run_episode(&mut RbfSmc::paper(), &sc, 5).unwrap();
    assert_eq!(b[1].errors, single.errors);
    assert_eq!(b[1].torques, single.torques);
    assert_ne!(b[0].errors, b[1].errors);
}

#[test]
fn nan_observation_gives_error_and_zero_action() {
    let mut cs: Vec<Box<dyn Controller>> = vec![Box::new(Pid::paper()), Box::new(RbfSmc::paper())];
    for c in cs.iter_mut() {
        let mut obs = vec![0.1; 42];
        obs[7] = f64::NAN;
        let mut a = vec![0.5; 6];
        assert!(matches!(c.act(&obs, &mut a), Err(crate::Error::NonFinite { index: 7, .. })));
        assert_eq!(a, vec![0.0; 6]);
        assert!(matches!(c.act(&obs[..10], &mut a), Err(crate::Error::SizeMismatch { .. })));
        // Huge but finite entries are refused too (∞ − ∞ and ∞·0 would poison the state).
        let mut big = vec![0.1; 42];
        big[20] = 1e300;
        a.fill(0.5);
        assert!(matches!(c.act(&big, &mut a), Err(crate::Error::InvalidParameter { .. })));
        assert_eq!(a, vec![0.0; 6]);
        assert!(c.act(&vec![0.1; 42], &mut a).is_ok());
        assert!(a.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn wild_observations_keep_actions_and_weights_bounded() {
    // Huge errors, velocities and accelerations: actions stay in [−1, 1], weights in their box.
    let mut p2 = RbfSmc::paper();
    let mut a = vec![0.0; 6];
    for k in 0..5000 {
        let obs: Vec<f64> = (0..42).map(|i| ((k * 31 + i * 17) as f64).sin() * 1e3).collect();
        p2.act(&obs, &mut a).unwrap();
        assert!(a.iter().all(|x| x.abs() <= 1.0 && x.is_finite()));
        for i in 0..6 {
            let gn = 1.0 / p2.gains.nominal_inertia[i];
            let g = p2.g_hat(i);
            assert!(g >= 0.7 * gn - 1e-15 && g <= 1.5 * gn + 1e-15);
        }
    }
    assert!(p2.weight_norm() <= p2.gains.q_hat_limit);
}

#[test]
fn gains_files_parse_and_reject_typos() {
    let g = PidGains::from_toml_str("controller = \"pid\"\nk_pp = [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]\n", "x.toml").unwrap();
    assert_eq!(g.k_pp[0], 5.0);
    assert_eq!(g.k_pv, PidGains::paper().k_pv);
    assert!(PidGains::from_toml_str("k_ppp = 1.0\n", "x.toml").is_err());
    assert!(PidGains::from_toml_str("controller = \"rbf_smc\"\n", "x.toml").is_err());
    let (s, m) = SmcGains::from_toml_str_kind("eta = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\nidentified_model = \"m.toml\"\n", "y.toml", "model_compensated_rbf_smc").unwrap();
    assert_eq!(s.eta[3], 1.0);
    assert_eq!(m.as_deref(), Some("m.toml"));
    assert!(SmcGains::from_toml_str_kind("phi = [0.0, 1, 1, 1, 1, 1]\n", "y.toml", "rbf_smc").is_err());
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
    // Random trajectories from the scenario stream, ±20 % masses, ±30 % friction, C_D/C_A
    // × 0.7–1.3, coloured and impulsive disturbances: no divergence, torques within limits,
    // adaptive weights within their boxes, error bounded.
    use crate::disturbance::{Disturbance, DisturbanceComponent};
    let base = crate::config::paper_model();
    let p3 = p3();
    let ctrls: Vec<Box<dyn Controller>> = vec![Box::new(Pid::paper()), Box::new(RbfSmc::paper()), Box::new(p3)];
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
        let sc = Scenario { model: std::sync::Arc::new(model), disturbance: dist, steps: 6000, ..Scenario::paper() }.with_trajectory(random_tracking_trajectory(500 + k, 1.4));
        for c in &ctrls {
            let ep = run_episode(&mut *c.clone_box(), &sc, k).unwrap();
            assert!(ep.diverged.is_none(), "{} diverged: {:?}", c.name(), ep.diverged);
            assert!(ep.torques.iter().zip(sc.model.torque_limits().iter().cycle()).all(|(t, l)| t.is_finite() && t.abs() <= *l));
            assert!(ep.max_weight <= 500.0);
            assert!(ep.metrics.max_error < 0.2, "{}: {}", c.name(), ep.metrics.max_error);
        }
    }
}
