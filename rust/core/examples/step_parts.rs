//! The physics step of the paper arm and its parts (docs/model.md §2–§7), timed by this
//! thread's CPU clock (best of 7), so that figures stay comparable on a loaded machine (a
//! process that is not scheduled accrues no CPU time). Speed is never asserted; this is a
//! profiling aid: `cargo run --release -p uwarm-core --example step_parts` for every part,
//! `-- sim [K]` for `Simulator::step` alone (long, for `perf record`; K steps per round).

use nalgebra::{SMatrix, SVector};
use std::hint::black_box;
use std::sync::Arc;
use uwarm_core::kernel::{self, Pass, StepOut, Workspace};
use uwarm_core::*;

/// CPU time of the calling thread (s); wall time where there is no per-thread clock.
fn cpu() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: clock_gettime writes only the timespec it is given.
        unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    }
    #[cfg(not(unix))]
    {
        use std::sync::OnceLock;
        static START: OnceLock<std::time::Instant> = OnceLock::new();
        START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
    }
}

fn time<F: FnMut()>(name: &str, iters: usize, mut f: F) {
    // `STEP_PARTS_ONLY=name`: time only the parts whose name starts with it (for an instruction
    // count by `valgrind --tool=cachegrind`, which does not depend on the host's load).
    if std::env::var("STEP_PARTS_ONLY").is_ok_and(|only| !name.starts_with(&only)) {
        return;
    }
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t0 = cpu();
        for _ in 0..iters {
            f();
        }
        best = best.min((cpu() - t0) / iters as f64 * 1e9);
    }
    println!("{name:40} {best:8.1} ns");
}

/// The paper arm's simulator under the paper disturbance and temperature ramp, started at
/// (q, q̇), and the gravity-holding torque at q.
fn paper_sim(model: &Arc<Model>, q: &[f64], v: &[f64]) -> (Simulator, Vec<f64>) {
    let mut sim = Simulator::new(model.clone());
    sim.set_disturbance(Disturbance::paper()).unwrap();
    sim.set_temperature(TemperatureSchedule::paper(10.0)).unwrap();
    sim.reset(0, q, v).unwrap();
    let mut g = Data::new(model);
    let hold = generalized_gravity(model, &mut g, q).unwrap().as_slice().to_vec();
    (sim, hold)
}

/// Time `Simulator::step` holding `hold`, restarting from (q, q̇) every 5000 steps.
fn time_sim_step(sim: &mut Simulator, hold: &[f64], q: &[f64], v: &[f64], iters: usize) {
    time("sim.step", iters, || {
        if sim.state.steps >= 5000 {
            sim.reset(0, q, v).unwrap();
        }
        black_box(sim.step(hold).unwrap().tau_applied[0]);
    });
}

/// The analysis queries on one pack of four rows (each SIMD mode) against four f64 calls.
fn time_packs(model: &Model) {
    use uwarm_core::pack::{self, Query};
    use uwarm_core::sim::{set_pack_mode, PackMode};
    let tr = FourierTrajectory::paper_tracking();
    let mut rows: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = (0..4).map(|k| tr.eval(0.3 + k as f64)).collect();
    if std::env::var("STEP_PARTS_RANDOM").is_ok() {
        let mut x = 12345u64;
        let mut u = |lo: f64, hi: f64| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
        };
        for r in rows.iter_mut() {
            r.0 = (0..6).map(|_| u(-1.5, 1.5)).collect();
            r.1 = (0..6).map(|_| u(-1.0, 1.0)).collect();
            r.2 = (0..6).map(|_| u(-2.0, 2.0)).collect();
        }
    }
    let mut wsp = Workspace::new(model);
    let n = std::env::var("STEP_PARTS_ITERS").ok().and_then(|k| k.parse().ok()).unwrap_or(100_000);
    if std::env::args().nth(2).as_deref() == Some("effects") {
        // The inverse-dynamics pack with one effect off at a time (what each costs in a pack).
        let ins: Vec<pack::RowIn<'_>> = rows.iter().map(|(q, v, a)| (&q[..], &v[..], &a[..])).collect();
        let mut out = vec![0.0; 4 * model.dof()];
        set_pack_mode(PackMode::Avx2);
        let e = model.effects;
        for (name, effects) in [
            ("all", e),
            ("no friction", Effects { friction: false, ..e }),
            ("no drag", Effects { drag: false, ..e }),
            ("no added mass", Effects { added_mass: false, ..e }),
            ("no buoyancy", Effects { buoyancy: false, ..e }),
            ("dry", Effects::dry()),
            ("dry frictionless", Effects::dry_frictionless()),
        ] {
            let m = model.with_effects(effects);
            let mut ws = Workspace::new(&m);
            time(&format!("id pack: {name}"), n, || {
                black_box(pack::eval(&m, &mut ws, Query::InverseDynamics, black_box(&ins), 25.0, &mut out));
            });
        }
        return;
    }
    if std::env::args().nth(2).as_deref() == Some("many") {
        // 10⁴ random rows (as benchmarks/bench_batch_analysis.py draws them), 4 per pack, in turn.
        let mut x = 12345u64;
        let mut u = |lo: f64, hi: f64| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
        };
        let many: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = (0..10_000)
            .map(|_| ((0..6).map(|_| u(-1.5, 1.5)).collect(), (0..6).map(|_| u(-1.0, 1.0)).collect(), (0..6).map(|_| u(-2.0, 2.0)).collect()))
            .collect();
        set_pack_mode(PackMode::Avx2);
        for (name, query) in [("inverse dynamics", Query::InverseDynamics), ("mass matrix", Query::MassMatrix), ("forward dynamics", Query::ForwardDynamics)] {
            let mut out = vec![0.0; 10_000 * query.width(model.dof())];
            let w = 4 * query.width(model.dof());
            time(&format!("{name}: 10^4 rows, per row"), 1, || {
                for (k, o) in out.chunks_mut(w).enumerate() {
                    let ins: Vec<pack::RowIn<'_>> = many[4 * k..4 * k + 4].iter().map(|(q, v, a)| (&q[..], &v[..], &a[..])).collect();
                    black_box(pack::eval(model, &mut wsp, query, &ins, 25.0, o));
                }
            });
            // Two threads, half the rows each, wall time.
            let mut best = f64::INFINITY;
            for _ in 0..7 {
                let t0 = std::time::Instant::now();
                std::thread::scope(|sc| {
                    for (h, half) in out.chunks_mut(w * 1250).enumerate() {
                        let many = &many;
                        sc.spawn(move || {
                            let mut ws = Workspace::new(model);
                            set_pack_mode(PackMode::Avx2);
                            for (k, o) in half.chunks_mut(w).enumerate() {
                                let r = h * 5000 + 4 * k;
                                let ins: Vec<pack::RowIn<'_>> = many[r..r + 4].iter().map(|(q, v, a)| (&q[..], &v[..], &a[..])).collect();
                                black_box(pack::eval(model, &mut ws, query, &ins, 25.0, o));
                            }
                        });
                    }
                });
                best = best.min(t0.elapsed().as_secs_f64());
            }
            println!("{name}: 2 threads, wall per row {:.1} ns", best / 10_000.0 * 1e9);
        }
        return;
    }
    if let Some(which) = std::env::args().nth(2) {
        // One query in the AVX2 build for a long time (for `perf record`).
        let query = match which.as_str() {
            "id" => Query::InverseDynamics,
            "mm" => Query::MassMatrix,
            "fd" => Query::ForwardDynamics,
            _ => Query::Breakdown,
        };
        let mut out = vec![0.0; 4 * query.width(model.dof())];
        let ins: Vec<pack::RowIn<'_>> = rows.iter().map(|(q, v, a)| (&q[..], &v[..], &a[..])).collect();
        set_pack_mode(PackMode::Avx2);
        time(&format!("{which}: pack of 4, Avx2"), 2 * n, || {
            black_box(pack::eval(model, &mut wsp, query, black_box(&ins), 25.0, &mut out));
        });
        return;
    }
    for (name, query) in [
        ("inverse dynamics", Query::InverseDynamics),
        ("mass matrix", Query::MassMatrix),
        ("forward dynamics", Query::ForwardDynamics),
        ("breakdown", Query::Breakdown),
    ] {
        let mut out = vec![0.0; 4 * query.width(model.dof())];
        let ins: Vec<pack::RowIn<'_>> = rows.iter().map(|(q, v, a)| (&q[..], &v[..], &a[..])).collect();
        for mode in [PackMode::Lanes, PackMode::Avx2] {
            set_pack_mode(mode);
            time(&format!("{name}: pack of 4, {mode:?}"), n, || {
                black_box(pack::eval(model, &mut wsp, query, black_box(&ins), 25.0, &mut out));
            });
        }
        let mut d = Data::new(model);
        time(&format!("{name}: 4 f64 calls"), n, || {
            for (q, v, a) in &rows {
                match query {
                    Query::InverseDynamics => { black_box(rnea(model, &mut d, black_box(q), v, a, 25.0).unwrap()[0]); }
                    Query::MassMatrix => { black_box(crba(model, &mut d, black_box(q)).unwrap()[0]); }
                    Query::ForwardDynamics => { black_box(forward_dynamics(model, &mut d, black_box(q), v, a, 25.0).unwrap()[0]); }
                    Query::Breakdown => { black_box(rnea_breakdown(model, &mut d, black_box(q), v, a, 25.0).unwrap().rigid_body[0]); }
                }
            }
        });
    }
}

/// Eight rows as one pack of eight (AVX-512, [`F64x8`]) against two packs of four (AVX2), per query:
/// `-- wide [id|mm|fd|bd]` (all four without an argument).
fn time_wide(model: &Model) {
    use std::mem::MaybeUninit;
    use uwarm_core::pack::{self, Query, Strided};
    use uwarm_core::scalar::{F64x4, F64x8};
    use uwarm_core::sim::{set_pack_mode, PackMode};
    let mut x = 12345u64;
    let mut u = |lo: f64, hi: f64| {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    let q: Vec<f64> = (0..48).map(|_| u(-1.5, 1.5)).collect();
    let v: Vec<f64> = (0..48).map(|_| u(-1.0, 1.0)).collect();
    let a: Vec<f64> = (0..48).map(|_| u(-2.0, 2.0)).collect();
    let args = [Strided { data: &q, stride: 6 }, Strided { data: &v, stride: 6 }, Strided { data: &a, stride: 6 }];
    let n = std::env::var("STEP_PARTS_ITERS").ok().and_then(|k| k.parse().ok()).unwrap_or(100_000);
    let only = std::env::args().nth(2);
    let mut w4 = Workspace::<F64x4>::new(model);
    // Made only where the CPU has AVX-512F: its zeros are AVX-512 instructions.
    let mut w8 = None::<Workspace<F64x8>>;
    for (name, query) in [("id", Query::InverseDynamics), ("mm", Query::MassMatrix), ("fd", Query::ForwardDynamics), ("bd", Query::Breakdown)] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let mut out = vec![MaybeUninit::<f64>::uninit(); 8 * query.width(6)];
        let w = 4 * query.width(6);
        set_pack_mode(PackMode::Avx2);
        time(&format!("{name}: 8 rows, 2 packs of 4 (avx2)"), n, || {
            let (lo, hi) = out.split_at_mut(w);
            black_box(pack::eval_strided_uninit(model, &mut w4, query, black_box(args), 0, 4, 25.0, lo));
            black_box(pack::eval_strided_uninit(model, &mut w4, query, black_box(args), 4, 4, 25.0, hi));
        });
        let four: Vec<u64> = out.iter().map(|x| unsafe { x.assume_init() }.to_bits()).collect();
        if set_pack_mode(PackMode::Avx512) != PackMode::Avx512 {
            println!("no AVX-512 on this CPU");
            return;
        }
        let w8 = w8.get_or_insert_with(|| Workspace::new(model));
        time(&format!("{name}: 8 rows, 1 pack of 8 (avx512)"), n, || {
            black_box(pack::eval_strided_uninit_wide(model, w8, query, black_box(args), 0, 8, 25.0, &mut out));
        });
        let eight: Vec<u64> = out.iter().map(|x| unsafe { x.assume_init() }.to_bits()).collect();
        assert_eq!(four, eight, "{name}: the pack of eight differs from the packs of four");
    }
}

fn main() {
    let model = Arc::new(paper_model());
    let tr = FourierTrajectory::paper_tracking();
    let (q, v, _a) = tr.eval(1.234);
    let qs = SVector::<f64, 6>::from_column_slice(&q);
    let vs = SVector::<f64, 6>::from_column_slice(&v);
    let u = SVector::<f64, 6>::from_element(1.0);
    let mut ws = Workspace::<f64>::new(&model);
    let mut out = StepOut::<f64, 6>::default();
    // `STEP_PARTS_ITERS=n`: calls per timed round (default 200 000).
    let n = std::env::var("STEP_PARTS_ITERS").ok().and_then(|k| k.parse().ok()).unwrap_or(200_000);
    if std::env::args().nth(1).as_deref() == Some("pack") {
        time_packs(&model);
        return;
    }
    if std::env::args().nth(1).as_deref() == Some("wide") {
        time_wide(&model);
        return;
    }
    if std::env::args().nth(1).as_deref() == Some("sim") {
        let (mut sim, hold) = paper_sim(&model, &q, &v);
        // `-- sim K`: K steps per timed round (default 200 000); short rounds let two builds
        // alternate many times on a noisy host.
        let iters = std::env::args().nth(2).and_then(|k| k.parse().ok()).unwrap_or(200_000);
        time_sim_step(&mut sim, &hold, &q, &v, iters);
        return;
    }
    if std::env::args().nth(1).as_deref() == Some("rnea") {
        // One long run of the bias pass without drag, for a profiler.
        let pass = Pass { effects: Effects { friction: false, drag: false, ..model.effects }, gravity: true, separate: false };
        let (mut tau, z) = ([0.0; 6], [0.0; 6]);
        time("rnea bias no drag (long)", 20 * n, || {
            kernel::rnea_into(&*model, &mut ws, black_box(qs.as_slice()), vs.as_slice(), &z, 25.0, pass, &mut tau, None);
            black_box(tau[0]);
        });
        return;
    }
    time("semi_implicit", n, || {
        kernel::semi_implicit(&model, &mut ws, black_box(&qs), &vs, &u, 25.0, &mut out).unwrap();
        black_box(out.q[0]);
    });
    time("joint_rotations", n, || {
        kernel::joint_rotations(&model, &mut ws, black_box(qs.as_slice()));
        black_box(ws.rotation[5][(0, 0)]);
    });
    let mut tau = [0.0; 6];
    let z = [0.0; 6];
    let e = model.effects;
    for (name, effects) in [
        ("rnea bias (incl rotations)", Effects { friction: false, ..e }),
        ("rnea bias no drag", Effects { friction: false, drag: false, ..e }),
        ("rnea bias no drag no added", Effects { friction: false, drag: false, added_mass: false, ..e }),
    ] {
        let pass = Pass { effects, gravity: true, separate: false };
        time(name, n, || {
            kernel::rnea_into(&*model, &mut ws, black_box(qs.as_slice()), vs.as_slice(), &z, 25.0, pass, &mut tau, None);
            black_box(tau[0]);
        });
    }
    let mut m = SMatrix::<f64, 6, 6>::zeros();
    time("crba", n, || {
        kernel::crba_into(&*model, &mut ws, m.as_mut_slice());
        black_box(m[0]);
    });
    time("friction x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            let (a, b) = model.joints[i].friction.torque_and_slope(black_box(vs[i]), 25.0);
            s += a + b;
        }
        black_box(s);
    });
    time("sin_cos x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            let (a, b) = black_box(qs[i]).sin_cos();
            s += a + b;
        }
        black_box(s);
    });
    time("powf x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += black_box(vs[i].abs()).powf(11.0 + i as f64 * 0.1);
        }
        black_box(s);
    });
    time("tanh x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += black_box(vs[i] / 0.02).tanh();
        }
        black_box(s);
    });
    time("powf_poly x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += uwarm_core::scalar::powf_poly(black_box(vs[i].abs()), 11.0 + i as f64 * 0.1);
        }
        black_box(s);
    });
    time("tanh_poly x6", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += uwarm_core::scalar::tanh_poly(black_box(vs[i] / 0.02));
        }
        black_box(s);
    });
    time("tanh_poly x6 (|x| < 0.5)", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += uwarm_core::scalar::tanh_poly(black_box(vs[i] * 0.3));
        }
        black_box(s);
    });
    time("tanh x6 (|x| < 0.5)", n, || {
        let mut s = 0.0;
        for i in 0..6 {
            s += black_box(vs[i] * 0.3).tanh();
        }
        black_box(s);
    });
    // The library's inverse dynamics, wet and dry (as the controllers call it on the identified,
    // dry model), not inlined into this function.
    let dry = model.with_effects(Effects::dry());
    let mut dd = Data::new(&dry);
    let mut dw = Data::new(&model);
    let (qv, vv) = (qs.as_slice().to_vec(), vs.as_slice().to_vec());
    let av = vec![0.5; 6];
    time("dynamics::rnea wet", n, || {
        black_box(rnea(&model, &mut dw, black_box(&qv), &vv, &av, 25.0).unwrap()[0]);
    });
    time("dynamics::rnea dry", n, || {
        black_box(rnea(&dry, &mut dd, black_box(&qv), &vv, &av, 25.0).unwrap()[0]);
    });
    let mut rhs = u;
    time("spd_solve", n, || {
        rhs = u;
        kernel::spd_solve(black_box(&m), Some(&u), &mut rhs).unwrap();
        black_box(rhs[0]);
    });
    let (mut sim, hold) = paper_sim(&model, &q, &v);
    time_sim_step(&mut sim, &hold, &q, &v, 4000);
    sim.reset(0, &q, &v).unwrap();
    let mut states = vec![];
    for _ in 0..4000 {
        sim.step(&hold).unwrap();
        states.push((
            SVector::<f64, 6>::from_column_slice(sim.state.q.as_slice()),
            SVector::<f64, 6>::from_column_slice(sim.state.qd.as_slice()),
        ));
    }
    println!("last qd {:?}", sim.state.qd.as_slice());
    let mut k = 0;
    time("semi_implicit on sim states", 4000, || {
        let (a, b) = &states[k % 4000];
        k += 1;
        kernel::semi_implicit(&model, &mut ws, a, b, &u, 25.0, &mut out).unwrap();
        black_box(out.q[0]);
    });
    let mut k = 0;
    time("friction x6 on sim states", 4000, || {
        let (_, b) = &states[k % 4000];
        k += 1;
        let mut s = 0.0;
        for i in 0..6 {
            let (x, y) = model.joints[i].friction.torque_and_slope(b[i], 25.0);
            s += x + y;
        }
        black_box(s);
    });
    let d = Disturbance::paper();
    let mut ds = disturbance::DisturbanceState::new(&d);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut o = [0.0; 6];
    time("disturbance sample", n, || {
        ds.sample(&d, 0.5, 0.001, &mut rng, &mut o);
        black_box(o[0]);
    });
}
