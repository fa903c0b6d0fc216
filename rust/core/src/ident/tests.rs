use super::*;
use crate::config::paper_model;

fn sample_states(k: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    // Deterministic, varied states (not on a trajectory).
    let f = |i: usize, s: f64| ((k * 7 + i * 13) as f64 * s).sin() * 1.3;
    ((0..6).map(|i| f(i, 0.37)).collect(), (0..6).map(|i| f(i, 0.91)).collect(), (0..6).map(|i| f(i, 1.73)).collect())
}

#[test]
fn regressor_times_true_parameters_is_dry_inverse_dynamics() {
    // H·δ = the dry frictionless model's RNEA (independent code path) to 1e-9.
    let model = paper_model().with_effects(Effects::dry_frictionless());
    let kin = Kinematics::from_model(&model, 0.02);
    let delta = true_parameters(&model, None);
    let mut ws = RegressorWorkspace::new(&kin);
    let mut data = Data::new(&model);
    for k in 0..50 {
        let (q, v, a) = sample_states(k);
        let h = ws.regressor(&kin, &q, &v, &a).clone();
        let tau = rnea(&model, &mut data, &q, &v, &a, 25.0).unwrap().clone();
        let hd = &h * DVector::from_column_slice(&delta);
        for i in 0..6 {
            assert!((hd[i] - tau[i]).abs() < 1e-9, "k {k} joint {i}: {} vs {}", hd[i], tau[i]);
        }
        // The parameter Newton–Euler pass gives the same torque as H δ.
        let t2 = ws.torque(&kin, &delta, &q, &v, &a, true, true).to_vec();
        for i in 0..6 {
            assert!((hd[i] - t2[i]).abs() < 1e-9);
        }
    }
}

#[test]
fn friction_columns_are_the_approximation_26() {
    let model = paper_model().with_effects(Effects::dry_frictionless());
    let kin = Kinematics::from_model(&model, 0.0);
    let mut ws = RegressorWorkspace::new(&kin);
    let (q, v, a) = sample_states(3);
    let fr = [[40.0, 0.5, 0.2]; 6];
    let d_with = true_parameters(&model, Some(&fr));
    let d_without = true_parameters(&model, None);
    let t1 = ws.torque(&kin, &d_with, &q, &v, &a, true, true).to_vec();
    let t0 = ws.torque(&kin, &d_without, &q, &v, &a, true, true).to_vec();
    for i in 0..6 {
        let expected = 40.0 * v[i].signum() + 0.5 * v[i] + 0.2 * v[i] * v[i].abs();
        assert!((t1[i] - t0[i] - expected).abs() < 1e-12);
    }
}

#[test]
fn identified_mass_matrix_matches_crba_for_true_parameters() {
    let model = paper_model().with_effects(Effects::dry_frictionless());
    let kin = Kinematics::from_model(&model, 0.02);
    let im = IdentifiedModel {
        name: "true".into(),
        kinematics: kin,
        parameters: true_parameters(&model, None).chunks(14).map(JointParameters::from_slice).collect(),
        base_parameters: vec![],
        condition_number: 0.0,
        fit_error: vec![],
        validation_error: vec![],
        description: String::new(),
    };
    let mut d = IdentifiedDynamics::new(im).unwrap();
    let mut data = Data::new(&model);
    let (q, _, _) = sample_states(5);
    let m = crate::crba(&model, &mut data, &q).unwrap().clone();
    let mut mh = vec![0.0; 36];
    d.mass_matrix(&q, &mut mh).unwrap();
    for r in 0..6 {
        for c in 0..6 {
            assert!((m[(r, c)] - mh[r * 6 + c]).abs() < 1e-9);
        }
    }
}

#[test]
fn pivoted_qr_finds_the_rank_of_a_known_matrix() {
    // Columns 2 = 0 + 1 and 4 = 0: rank 3 out of 5.
    let a = DMatrix::from_fn(8, 5, |r, c| {
        let x = [(r as f64 * 0.7).sin(), (r as f64 * 1.3).cos(), (r as f64).powi(2) * 0.1];
        match c {
            0 => x[0],
            1 => x[1],
            2 => x[0] + x[1],
            3 => x[2],
            _ => x[0],
        }
    });
    assert_eq!(base_parameters(&a).len(), 3);
}

#[test]
fn the_base_set_does_not_hang_on_last_bits() {
    // docs/model.md §10: equal columns (ZZ₁ and I_motor₁ are both q̈₁) computed by different
    // operations differ in their last bits; the base set (which of them names the parameter)
    // must stay the same when every entry of Φ moves by an ulp or so.
    let model = paper_model();
    let data = generate_data(&model, &paper_identification_trajectory(), &DataOptions::default()).unwrap();
    let kin = Kinematics::from_model(&model, IdentOptions::default().sign_epsilon);
    let phi = stacked_regressor(&kin, &data, IdentOptions::default().stride);
    let mut want = base_parameters(&phi);
    want.sort();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
    for _ in 0..6 {
        let moved = phi.map(|x| x * (1.0 + 4e-16 * rand::RngExt::random_range(&mut rng, -1.0..1.0)));
        let mut got = base_parameters(&moved);
        got.sort();
        assert_eq!(got, want);
    }
    // The rotor inertia of joint 1 is represented by ZZ₁ (the lower index), as the docs say.
    let rotor = |j: usize| j * PARAMS_PER_JOINT + 10;
    assert!(!want.contains(&rotor(0)) && !want.contains(&rotor(1)));
    assert!((2..6).all(|j| want.contains(&rotor(j))));
}

#[test]
fn paper_identification_counts_and_validation() {
    let model = paper_model();
    let m = paper_identification(&model, None, 0).unwrap();
    eprintln!("base parameters: {}", m.base_parameters.len());
    eprintln!("cond: {}", m.condition_number);
    eprintln!("fit: {:?}", m.fit_error);
    eprintln!("validation: {:?}", m.validation_error);
    // docs/model.md §10: 58 base parameters for this kinematics (36 inertial + 4 rotor + 18 friction).
    assert_eq!(m.base_parameters.len(), 58);
    let paper = [0.0566, 0.0774, 0.0997, 0.0179, 0.0516, 0.0129];
    for i in 0..6 {
        assert!(m.validation_error[i] < paper[i], "joint {}: {} ≥ paper {}", i + 1, m.validation_error[i], paper[i]);
    }
    // Round trip through the TOML file.
    let dir = std::env::temp_dir().join(format!("uwarm-ident-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("ident.toml");
    m.save(&p).unwrap();
    let back = IdentifiedModel::load(&p).unwrap();
    assert_eq!(back, m);
    std::fs::remove_dir_all(&dir).ok();
    // With measurement noise (σ = 1 % of the peak torque scale) it still beats the paper.
    let noisy = paper_identification(&model, Some(vec![2.0, 5.0, 2.0, 0.5, 0.3, 0.1]), 7).unwrap();
    eprintln!("noisy validation: {:?}", noisy.validation_error);
    for i in 0..6 {
        assert!(noisy.validation_error[i] < paper[i]);
    }
}

#[test]
fn excitation_optimisation_does_not_worsen_the_cost() {
    let model = paper_model();
    let kin = Kinematics::from_model(&model, 0.02);
    let start = FourierTrajectory::paper_excitation();
    let opts = excitation::ExcitationOptions { population: 6, generations: 3, samples: 60, ..Default::default() };
    let mut calls = 0;
    let r = excitation::optimise_excitation(&kin, &start, &opts, |_, _| {
        calls += 1;
        true
    })
    .unwrap();
    assert_eq!(calls, 3);
    assert!(r.cost <= r.initial_cost);
    assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
    // Seeded: the same seed gives the same trajectory.
    let again = excitation::optimise_excitation(&kin, &start, &opts, |_, _| true).unwrap();
    assert_eq!(again.trajectory, r.trajectory);
}

