//! Excitation-trajectory optimisation, eq. (31) (docs/model.md §10): choose the Fourier
//! coefficients of (29) that minimise the condition number of the base regressor, subject to
//! joint position, velocity and acceleration limits, with a seeded genetic algorithm
//! (tournament selection, blend crossover, Gaussian mutation, elitism).

use super::{base_parameters, condition_number, select_columns, stacked_regressor, IdentData, Kinematics};
use crate::error::{Error, Result};
use crate::trajectory::FourierTrajectory;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Options of [`optimise_excitation`]. Defaults: population 24, 15 generations, bounds
/// ±8 deg/s, 200 samples over one 10 s period, |q − q_init| ≤ 60°, |q̇| ≤ 1 rad/s,
/// |q̈| ≤ 2.5 rad/s², seed 0.
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationOptions {
    /// Individuals per generation.
    pub population: usize,
    /// Generations.
    pub generations: usize,
    /// Bound on each coefficient |A|, |B| (rad/s).
    pub coefficient_bound: f64,
    /// Samples over one period for the condition number.
    pub samples: usize,
    /// Maximum excursion from q_init (rad) (position limit).
    pub position_excursion: f64,
    /// Velocity limit (rad/s).
    pub velocity_limit: f64,
    /// Acceleration limit (rad/s²).
    pub acceleration_limit: f64,
    /// Seed of the GA's stream.
    pub seed: u64,
}

impl Default for ExcitationOptions {
    fn default() -> Self {
        ExcitationOptions {
            population: 24,
            generations: 15,
            coefficient_bound: 8f64.to_radians(),
            samples: 200,
            position_excursion: 60f64.to_radians(),
            velocity_limit: 1.0,
            acceleration_limit: 2.5,
            seed: 0,
        }
    }
}

/// The result: the best trajectory, its cost, and the best cost per generation.
#[derive(Debug, Clone)]
pub struct ExcitationResult {
    /// The optimised trajectory.
    pub trajectory: FourierTrajectory,
    /// cond(Φ_b) of the best trajectory (penalised if infeasible).
    pub cost: f64,
    /// cond(Φ_b) of the starting trajectory.
    pub initial_cost: f64,
    /// Best cost after each generation.
    pub history: Vec<f64>,
}

/// Cost (31) of a trajectory: cond(Φ_b) over `base` columns, times (1 + 10·violation) when a
/// limit is exceeded (violation = the largest relative excess).
pub fn excitation_cost(kin: &Kinematics, traj: &FourierTrajectory, base: &[usize], opts: &ExcitationOptions) -> f64 {
    let n = kin.dof();
    let period = 2.0 * std::f64::consts::PI / traj.base_frequency;
    let dt = period / opts.samples as f64;
    let mut data = IdentData { dof: n, q: vec![], qd: vec![], qdd: vec![], tau: vec![] };
    let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut violation: f64 = 0.0;
    for k in 0..opts.samples {
        traj.eval_into(k as f64 * dt, &mut q, &mut v, &mut a);
        for i in 0..n {
            violation = violation
                .max((q[i] - traj.q_init[i]).abs() / opts.position_excursion - 1.0)
                .max(v[i].abs() / opts.velocity_limit - 1.0)
                .max(a[i].abs() / opts.acceleration_limit - 1.0);
        }
        data.q.extend_from_slice(&q);
        data.qd.extend_from_slice(&v);
        data.qdd.extend_from_slice(&a);
    }
    let phi = stacked_regressor(kin, &data, 1);
    let c = condition_number(&select_columns(&phi, base));
    if violation > 0.0 {
        c * (1.0 + 10.0 * violation)
    } else {
        c
    }
}

/// Optimise the excitation trajectory from `start` (its q_init and ω_f are kept).
/// `progress(generation, best_cost)` is called after each generation; return `false` to stop.
pub fn optimise_excitation(
    kin: &Kinematics,
    start: &FourierTrajectory,
    opts: &ExcitationOptions,
    mut progress: impl FnMut(usize, f64) -> bool,
) -> Result<ExcitationResult> {
    if opts.population < 4 || opts.samples < 10 || !(opts.coefficient_bound > 0.0) {
        return Err(Error::InvalidParameter {
            name: "excitation options".into(),
            value: format!("population {}, samples {}, bound {}", opts.population, opts.samples, opts.coefficient_bound),
            expected: "population ≥ 4, samples ≥ 10, bound > 0 rad/s".into(),
        });
    }
    if start.dof != kin.dof() {
        return Err(Error::SizeMismatch { name: "trajectory dof".into(), expected: kin.dof(), got: start.dof });
    }
    let n = kin.dof();
    // The base set is structural: take it from the starting trajectory.
    let data0 = {
        let mut d = IdentData { dof: n, q: vec![], qd: vec![], qdd: vec![], tau: vec![] };
        let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let period = 2.0 * std::f64::consts::PI / start.base_frequency;
        for k in 0..opts.samples.max(200) {
            start.eval_into(k as f64 * period / opts.samples.max(200) as f64, &mut q, &mut v, &mut a);
            d.q.extend_from_slice(&q);
            d.qd.extend_from_slice(&v);
            d.qdd.extend_from_slice(&a);
        }
        d
    };
    let base = base_parameters(&stacked_regressor(kin, &data0, 1));
    let len = start.a.len();
    let bound = opts.coefficient_bound;
    let make = |g: &[f64]| {
        FourierTrajectory::new(g[..len].to_vec(), g[len..].to_vec(), start.q_init.clone(), start.base_frequency).expect("finite genome")
    };
    let cost = |g: &[f64]| excitation_cost(kin, &make(g), &base, opts);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let start_genome: Vec<f64> = start.a.iter().chain(&start.b).map(|x| x.clamp(-bound, bound)).collect();
    let initial_cost = cost(&start_genome);
    let mut pop: Vec<(Vec<f64>, f64)> = vec![(start_genome.clone(), initial_cost)];
    while pop.len() < opts.population {
        let g: Vec<f64> = (0..2 * len).map(|_| rng.random_range(-bound..bound)).collect();
        let c = cost(&g);
        pop.push((g, c));
    }
    let mutation = Normal::new(0.0, 0.1 * bound).expect("σ > 0");
    let mut history = Vec::with_capacity(opts.generations);
    for gen in 0..opts.generations {
        pop.sort_by(|a, b| a.1.total_cmp(&b.1));
        let elite = (opts.population / 6).max(1);
        let mut next: Vec<(Vec<f64>, f64)> = pop[..elite].to_vec();
        while next.len() < opts.population {
            let pick = |rng: &mut ChaCha8Rng| {
                let (i, j) = (rng.random_range(0..pop.len()), rng.random_range(0..pop.len()));
                if pop[i].1 < pop[j].1 {
                    i
                } else {
                    j
                }
            };
            let (p1, p2) = (pick(&mut rng), pick(&mut rng));
            let child: Vec<f64> = (0..2 * len)
                .map(|k| {
                    let w: f64 = rng.random_range(-0.25..1.25);
                    let mut x = pop[p1].0[k] * w + pop[p2].0[k] * (1.0 - w);
                    if rng.random_range(0.0..1.0) < 0.2 {
                        x += mutation.sample(&mut rng);
                    }
                    x.clamp(-bound, bound)
                })
                .collect();
            let c = cost(&child);
            next.push((child, c));
        }
        pop = next;
        let best = pop.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        history.push(best);
        if !progress(gen, best) {
            break;
        }
    }
    pop.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(ExcitationResult { trajectory: make(&pop[0].0), cost: pop[0].1, initial_cost, history })
}
