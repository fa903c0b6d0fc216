//! SIMD lanes (docs/model.md §7, packs of lanes): `Simulator::step_lanes` steps up to four simulators as the
//! lanes of one pack, and every lane must end exactly as `Simulator::step` leaves a simulator
//! stepped alone: the same bits of q, q̇, friction, q̈, bias and mass matrix, the same results
//! (including divergence and refused input), whatever the lane position and the pack size.

use std::sync::Arc;
use uwarm_core::*;

/// Everything a step leaves behind, as bits.
fn bits(s: &Simulator) -> Vec<u64> {
    let st = &s.state;
    let l = &s.last;
    st.q.iter()
        .chain(st.qd.iter())
        .chain(&l.friction)
        .chain(&l.qdd)
        .chain(&l.tau_applied)
        .chain(&l.disturbance)
        .chain(s.data.tau.iter())
        .chain(s.data.mass_matrix.iter())
        .chain([st.time, st.temperature].iter())
        .map(|x| x.to_bits())
        .chain([st.steps, st.diverged as u64, l.joint_limit_violated as u64])
        .collect()
}

fn kind(r: &Result<()>) -> String {
    match r {
        Ok(()) => "ok".into(),
        Err(e) => format!("{e}"),
    }
}

/// A torque sequence per lane: smooth, large enough to saturate some joints, different per lane.
fn torque(lane: usize, k: usize, n: usize, big: bool) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = k as f64 * 1e-3;
            let a = if big && i == n - 1 { 80.0 } else { 40.0 + 30.0 * i as f64 };
            a * (t * (1.0 + lane as f64 + 0.7 * i as f64)).sin() + 5.0 * lane as f64
        })
        .collect()
}

/// Step `k` simulators alone and as one pack for `steps` steps; compare after every step.
fn lanes_equal_alone(model: Arc<Model>, k: usize, steps: usize, diverge_lane: Option<usize>, rest_lane: Option<usize>) -> usize {
    let n = model.dof();
    let make = |lane: usize| {
        let mut s = Simulator::new(model.clone());
        if s.set_disturbance(Disturbance::paper()).is_err() {
            s.set_disturbance(Disturbance::gaussian(&vec![2.0; n])).unwrap();
        }
        s.set_temperature(TemperatureSchedule::Linear { start: 15.0, end: 35.0, duration: 0.5 }).unwrap();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0) * (lane as f64 - 1.5)).collect();
        let v: Vec<f64> = if Some(lane) == rest_lane { vec![0.0; n] } else { (0..n).map(|i| 0.3 * ((lane + i) as f64).cos()).collect() };
        s.reset(100 + lane as u64, &q, &v).unwrap();
        s
    };
    let mut alone: Vec<Simulator> = (0..k).map(make).collect();
    let mut packed: Vec<Simulator> = (0..k).map(make).collect();
    packed_equal_alone(&mut alone, &mut packed, steps, diverge_lane)
}

/// Step `alone` one by one and `packed` as one pack for `steps` steps under the same torques;
/// compare results and states after every step; the number of errors.
fn packed_equal_alone(alone: &mut [Simulator], packed: &mut [Simulator], steps: usize, diverge_lane: Option<usize>) -> usize {
    let (k, n) = (alone.len(), alone[0].model.dof());
    let mut errors = 0;
    for step in 0..steps {
        let taus: Vec<Vec<f64>> = (0..k).map(|l| torque(l, step, n, Some(l) == diverge_lane)).collect();
        let want: Vec<String> = alone.iter_mut().zip(&taus).map(|(s, t)| kind(&s.step(t).map(|_| ()))).collect();
        let mut refs: Vec<&mut Simulator> = packed.iter_mut().collect();
        let trefs: Vec<&[f64]> = taus.iter().map(|t| t.as_slice()).collect();
        let mut got: Vec<Result<()>> = (0..k).map(|_| Ok(())).collect();
        Simulator::step_lanes(&mut refs, &trefs, &mut got);
        for l in 0..k {
            assert_eq!(kind(&got[l]), want[l], "step {step}, lane {l} of {k}");
            assert!(bits(&packed[l]) == bits(&alone[l]), "step {step}, lane {l} of {k}: state differs");
            errors += got[l].is_err() as usize;
        }
    }
    errors
}

fn two_link() -> Model {
    let link = |x: f64| {
        format!(
            r#"
[[joint]]
axis = [0.0, 1.0, 0.0]
armature = 0.01
[joint.origin]
xyz = [{x}, 0.0, 0.0]
rpy = [0.0, 0.0, 0.0]
[joint.friction]
coulomb = [2.0, 0.01]
viscous = [1.5, -0.02]
exponent = [1.3, 0.01]
[joint.link]
mass = 3.0
com = [0.25, 0.0, 0.0]
inertia = [0.01, 0.0, 0.0, 0.06, 0.0, 0.06]
density = 2700.0
[joint.link.cylinder]
start = [0.0, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]
length = 0.5
diameter = 0.1
area = 0.0079
drag_coefficient = 1.1
added_mass_coefficient = 1.0
"#
        )
    };
    let text = format!("[water]\ndensity = 1025.0\ncurrent = [0.2, 0.0, 0.1]\n{}{}", link(0.0), link(0.5));
    model_from_toml_str(&text, "two_link.toml").unwrap()
}

#[test]
fn paper_arm_lanes_equal_the_scalar_step_bit_for_bit() {
    let m = Arc::new(paper_model());
    // Both builds of the pack step (the AVX2 one only where the CPU has AVX2).
    use uwarm_core::sim::{set_pack_mode, PackMode};
    for mode in [PackMode::Lanes, PackMode::Avx2] {
        set_pack_mode(mode);
        for k in 1..=4 {
            lanes_equal_alone(m.clone(), k, 400, None, Some(1));
        }
    }
    set_pack_mode(PackMode::Avx2);
}

#[test]
fn lanes_with_a_current_and_another_dof_equal_the_scalar_step() {
    let m = Arc::new(paper_model().with_current(nalgebra::Vector3::new(0.3, -0.1, 0.05)));
    lanes_equal_alone(m, 4, 300, None, Some(0));
    let m = Arc::new(two_link());
    for k in [2, 3, 4] {
        lanes_equal_alone(m.clone(), k, 300, None, Some(2));
    }
}

#[test]
fn a_diverging_lane_is_reported_alone_and_the_others_go_on() {
    let m = Arc::new(paper_model().with_effects(Effects { friction: false, ..Effects::default() }));
    let errors = lanes_equal_alone(m, 4, 3000, Some(2), None);
    assert!(errors >= 1, "lane 2 should diverge");
}

#[test]
fn refused_input_and_mixed_models_fall_back_exactly() {
    let m = Arc::new(paper_model());
    let other = Arc::new(paper_model());
    let mut a = Simulator::new(m.clone());
    let mut b = Simulator::new(other);
    let mut c = Simulator::new(m.clone());
    for s in [&mut a, &mut b, &mut c] {
        s.reset(1, &[0.1; 6], &[0.2; 6]).unwrap();
    }
    let (mut a1, mut b1, mut c1) = (a.clone(), b.clone(), c.clone());
    let tau = [10.0; 6];
    let short = [1.0; 5];
    // Another model in the pack: one by one.
    let mut res: Vec<Result<()>> = (0..3).map(|_| Ok(())).collect();
    Simulator::step_lanes(&mut [&mut a, &mut b, &mut c], &[&tau, &tau, &tau], &mut res);
    for (s, s1) in [(&a, &mut a1), (&b, &mut b1), (&c, &mut c1)] {
        s1.step(&tau).unwrap();
        assert!(bits(s) == bits(s1));
    }
    // A refused torque leaves its lane untouched and the others stepped.
    let mut res: Vec<Result<()>> = (0..2).map(|_| Ok(())).collect();
    Simulator::step_lanes(&mut [&mut a, &mut c], &[&short, &tau], &mut res);
    assert!(matches!(res[0], Err(Error::SizeMismatch { .. })), "{:?}", res[0]);
    assert!(res[1].is_ok());
    assert!(a1.step(&short).is_err());
    c1.step(&tau).unwrap();
    assert!(bits(&a) == bits(&a1) && bits(&c) == bits(&c1));
}

/// Domain-randomised variants of one nominal model (mass, friction, drag, added mass, current
/// drawn per lane, as the envs draw them per episode) step as one pack, each lane reading its
/// own model's constants, and equal each simulator stepped alone bit for bit.
#[test]
fn randomised_variants_of_one_model_pack_and_equal_the_scalar_step() {
    use uwarm_core::sim::{set_pack_mode, PackMode};
    let nominal = Arc::new(paper_model());
    let variant = |l: usize| {
        let f = |i: usize| 0.7 + 0.1 * ((l * 7 + i * 3) % 6) as f64;
        let m = nominal.scaled(&(0..6).map(f).collect::<Vec<_>>(), &(0..6).map(|i| 1.6 - 0.5 * f(i)).collect::<Vec<_>>(), 0.8 + 0.15 * l as f64, 1.2 - 0.1 * l as f64).unwrap();
        Arc::new(m.with_current(nalgebra::Vector3::new(0.1 * l as f64, -0.05, 0.02 * l as f64)))
    };
    let make = |l: usize, family: bool| {
        let mut s = Simulator::new(variant(l));
        s.set_disturbance(Disturbance::paper()).unwrap();
        s.set_temperature(TemperatureSchedule::Linear { start: 15.0, end: 35.0, duration: 0.5 }).unwrap();
        s.reset(40 + l as u64, &(0..6).map(|i| 0.1 * (i as f64 + 1.0) * (l as f64 - 1.5)).collect::<Vec<_>>(), &[0.2 * l as f64; 6]).unwrap();
        if family {
            assert!(s.set_pack_family(&nominal), "a scaled variant is pack-compatible");
        }
        s
    };
    for mode in [PackMode::Lanes, PackMode::Avx2] {
        set_pack_mode(mode);
        for k in 2..=4 {
            let mut alone: Vec<Simulator> = (0..k).map(|l| make(l, false)).collect();
            let mut packed: Vec<Simulator> = (0..k).map(|l| make(l, true)).collect();
            assert!(Simulator::can_pack(packed.iter()), "variants of one nominal model pack");
            assert!(!Simulator::can_pack(alone.iter()), "different models without a family do not");
            packed_equal_alone(&mut alone, &mut packed, 400, None);
        }
    }
    set_pack_mode(PackMode::Avx2);
}

/// A model that differs in more than the randomised constants is not pack-compatible, and a
/// simulator whose model was replaced after `set_pack_family` no longer packs as a variant.
#[test]
fn structural_differences_and_replaced_models_do_not_pack_as_variants() {
    let nominal = Arc::new(paper_model());
    let scaled = nominal.scaled(&[1.1; 6], &[0.9; 6], 1.2, 0.8).unwrap();
    assert!(scaled.pack_compatible(&nominal) && nominal.pack_compatible(&scaled));
    let mut armature = scaled.clone();
    armature.joints[2].armature *= 1.5;
    let mut density = scaled.clone();
    density.links[1].density *= 1.1;
    let mut exponent = scaled.clone();
    exponent.joints[0].friction.exponent[0] += 0.1;
    for (what, m) in [("armature", armature), ("density", density), ("exponent", exponent), ("dt", scaled.with_dt(2e-3).unwrap())] {
        assert!(!m.pack_compatible(&nominal), "{what}: a structural difference must not pack");
        let mut s = Simulator::new(Arc::new(m));
        assert!(!s.set_pack_family(&nominal), "{what}");
    }
    let mut a = Simulator::new(Arc::new(scaled.clone()));
    let mut b = Simulator::new(Arc::new(scaled));
    assert!(a.set_pack_family(&nominal) && b.set_pack_family(&nominal));
    assert!(Simulator::can_pack([&a, &b].into_iter()));
    b.model = Arc::new(paper_model().with_effects(Effects { drag: false, ..Effects::default() }));
    assert!(!Simulator::can_pack([&a, &b].into_iter()), "a replaced model is no longer a checked variant");
}

/// Still and moving water take different operations (the folded added mass, docs/model.md §7):
/// variants in still water pack (the folded bodies read per lane) and equal each simulator
/// stepped alone bit for bit; a mix of still and moving water does not pack, and each lane still
/// equals its own single step.
#[test]
fn still_water_variants_pack_and_a_mix_of_still_and_moving_water_does_not() {
    let nominal = Arc::new(paper_model());
    let make = |l: usize, current: bool| {
        let f = |i: usize| 0.8 + 0.1 * ((l * 5 + i) % 4) as f64;
        let m = nominal.scaled(&(0..6).map(f).collect::<Vec<_>>(), &[1.0; 6], 1.0, 0.7 + 0.2 * l as f64).unwrap();
        let m = if current { m.with_current(nalgebra::Vector3::new(0.05, 0.0, -0.02)) } else { m };
        assert_eq!(m.still_water(), !current);
        let mut s = Simulator::new(Arc::new(m));
        s.set_disturbance(Disturbance::paper()).unwrap();
        s.reset(70 + l as u64, &(0..6).map(|i| 0.15 * (i as f64 - 2.0) + 0.1 * l as f64).collect::<Vec<_>>(), &[0.3 - 0.2 * l as f64; 6]).unwrap();
        assert!(s.set_pack_family(&nominal), "a scaled variant is pack-compatible, in still water or not");
        s
    };
    let still: Vec<Simulator> = (0..4).map(|l| make(l, false)).collect();
    assert!(Simulator::can_pack(still.iter()), "still-water variants pack");
    let (mut alone, mut packed): (Vec<Simulator>, Vec<Simulator>) = ((0..4).map(|l| make(l, false)).collect(), still);
    packed_equal_alone(&mut alone, &mut packed, 300, None);
    let mixed = |l: usize| make(l, l % 2 == 1);
    let mut packed: Vec<Simulator> = (0..4).map(mixed).collect();
    assert!(!Simulator::can_pack(packed.iter()), "still and moving water do not pack together");
    let mut alone: Vec<Simulator> = (0..4).map(mixed).collect();
    packed_equal_alone(&mut alone, &mut packed, 300, None);
}
