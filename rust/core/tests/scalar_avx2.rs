//! The scalar step's two builds (docs/model.md §7, packs of lanes): in SIMD mode "avx2" a single
//! `Simulator::step` runs the kernel compiled for AVX2, otherwise the baseline build. The
//! operations are the same IEEE ones in the same order (no FMA), so the two must leave a
//! simulator bit for bit the same. In its own test binary: the pack mode is process-wide.

use std::sync::Arc;
use uwarm_core::sim::{set_pack_mode, PackMode};
use uwarm_core::*;

fn bits(s: &Simulator) -> Vec<u64> {
    let (st, l) = (&s.state, &s.last);
    st.q.iter()
        .chain(st.qd.iter())
        .chain(&l.friction)
        .chain(&l.qdd)
        .chain(s.data.tau.iter())
        .chain(s.data.mass_matrix.iter())
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn the_avx2_build_of_the_scalar_step_equals_the_baseline_bit_for_bit() {
    if set_pack_mode(PackMode::Avx2) != PackMode::Avx2 {
        eprintln!("no AVX2 on this CPU: only the baseline build exists");
        return;
    }
    for model in [paper_model(), paper_model().with_current(nalgebra::Vector3::new(0.3, -0.1, 0.05))] {
        let model = Arc::new(model);
        let n = model.dof();
        let make = || {
            let mut s = Simulator::new(model.clone());
            s.set_disturbance(Disturbance::paper()).unwrap();
            s.set_temperature(TemperatureSchedule::Linear { start: 15.0, end: 35.0, duration: 0.5 }).unwrap();
            s.reset(7, &(0..n).map(|i| 0.2 * i as f64 - 0.4).collect::<Vec<_>>(), &vec![0.0; n]).unwrap();
            s
        };
        let (mut base, mut wide) = (make(), make());
        let mut steps = 0;
        let q0: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.4).collect();
        let hold = generalized_gravity(&model, &mut Data::new(&model), &q0).unwrap().as_slice().to_vec();
        for k in 0..1500 {
            // About the holding torque, large enough to swing the arm (drag, friction at speed),
            // from rest (strips at rest) on.
            let tau: Vec<f64> = (0..n).map(|i| hold[i] + 40.0 * (k as f64 * 2e-3 * (1.0 + 0.6 * i as f64)).sin()).collect();
            set_pack_mode(PackMode::Lanes);
            let a = base.step(&tau).map(|_| ()).map_err(|e| e.to_string());
            set_pack_mode(PackMode::Avx2);
            let b = wide.step(&tau).map(|_| ()).map_err(|e| e.to_string());
            assert_eq!(a, b, "step {k}");
            assert!(bits(&base) == bits(&wide), "step {k}: the AVX2 build differs");
            if a.is_err() {
                break;
            }
            steps += 1;
        }
        assert!(steps > 1000, "only {steps} steps before an error: {:?}", base.step(&vec![0.0; n]).err());
    }
}
