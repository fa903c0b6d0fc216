//! Criterion benchmarks of the core algorithms on the paper arm (docs/model.md §2–§7).
//! Python-side ratios against Pinocchio and MuJoCo: `benchmarks/bench_core.py`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::sync::Arc;
use uwarm_core::*;

fn paper_state() -> ([f64; 6], [f64; 6], [f64; 6]) {
    let tr = FourierTrajectory::paper_tracking();
    let (q, v, a) = tr.eval(1.234);
    let mut out = ([0.0; 6], [0.0; 6], [0.0; 6]);
    out.0.copy_from_slice(&q);
    out.1.copy_from_slice(&v);
    out.2.copy_from_slice(&a);
    out
}

fn benches(c: &mut Criterion) {
    let model = paper_model();
    let mut data = Data::new(&model);
    let (q, v, a) = paper_state();
    c.bench_function("rnea/paper wet", |b| b.iter(|| black_box(rnea(&model, &mut data, &q, &v, &a, 25.0).unwrap()[0])));
    let dry = model.with_effects(Effects::dry_frictionless());
    c.bench_function("rnea/paper dry", |b| b.iter(|| black_box(rnea(&dry, &mut data, &q, &v, &a, 25.0).unwrap()[0])));
    c.bench_function("crba/paper wet", |b| b.iter(|| black_box(crba(&model, &mut data, &q).unwrap()[(0, 0)])));
    c.bench_function("forward_dynamics/paper wet", |b| {
        b.iter(|| black_box(forward_dynamics(&model, &mut data, &q, &v, &[1.0; 6], 25.0).unwrap()[0]))
    });
    let t = 25.0;
    let (mut dq, mut dv, mut du, mut acc) = ([0.0; 36], [0.0; 36], [0.0; 36], [0.0; 6]);
    c.bench_function("forward_dynamics_derivatives/paper dry", |b| {
        b.iter(|| {
            derivatives::forward_dynamics_derivatives_into(&dry, &q, &v, &a, t, &mut acc, &mut dq, &mut dv, &mut du).unwrap();
            black_box(dq[0])
        })
    });
    c.bench_function("forward_dynamics_derivatives/paper wet", |b| {
        b.iter(|| {
            derivatives::forward_dynamics_derivatives_into(&model, &q, &v, &a, t, &mut acc, &mut dq, &mut dv, &mut du).unwrap();
            black_box(dq[0])
        })
    });
    c.bench_function("inverse_dynamics_derivatives/paper dry", |b| {
        b.iter(|| {
            derivatives::inverse_dynamics_derivatives_into(&dry, &q, &v, &a, t, &mut dq, &mut dv, &mut du).unwrap();
            black_box(dq[0])
        })
    });
    let (mut x1, mut sa, mut sb) = ([0.0; 12], [0.0; 144], [0.0; 72]);
    c.bench_function("step_derivatives/paper wet", |b| {
        b.iter(|| {
            derivatives::step_derivatives_into(&model, &q, &v, &a, t, &mut x1, &mut sa, &mut sb).unwrap();
            black_box(sa[0])
        })
    });
    let shared = Arc::new(model);
    let mut sim = Simulator::new(shared.clone());
    sim.set_disturbance(Disturbance::paper()).unwrap();
    sim.set_temperature(TemperatureSchedule::paper(10.0)).unwrap();
    let mut g = Data::new(&shared);
    let hold = generalized_gravity(&shared, &mut g, &q).unwrap().clone();
    c.bench_function("step/paper full (hydro, friction, disturbance, integration)", |b| {
        sim.reset(0, &q, &v).unwrap();
        b.iter(|| {
            if sim.state.steps >= 5000 {
                sim.reset(0, &q, &v).unwrap();
            }
            black_box(sim.step(hold.as_slice()).unwrap().tau_applied[0])
        })
    });
}

criterion_group!(core, benches);
criterion_main!(core);
