use super::*;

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
