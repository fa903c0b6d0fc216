//! The scenario configuration: every default of the environments, in one place.
//!
//! [`ScenarioConfig::paper`] is the scenario of `UnderwaterArm-v0` (docs/model.md §4, §8, §9): the
//! tracking trajectory of eq. (29) with κ = 2.5 for 10 s at 1 kHz, white Gaussian disturbance
//! σ = [5, 20, 15, 10, 8, 5] N·m, temperature 15 → 35 °C over the episode, start on the
//! trajectory. The Python bindings start from these defaults and override single fields.

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;
use uwarm_core::trajectory::{PAPER_BASE_FREQUENCY, PAPER_CENTRE_DEG};
use uwarm_core::{Disturbance, Effects, Error, FourierTrajectory, Result, TemperatureSchedule};

/// Where an episode's reference trajectory comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectorySource {
    /// The same trajectory every episode.
    Fixed(FourierTrajectory),
    /// A fresh draw at every reset, from the scenario RNG stream.
    Random(RandomFourier),
}

/// A seeded distribution of Fourier trajectories, eq. (29) (docs/model.md §9).
///
/// Coefficients a_{j,n}, b_{j,n} ~ U(−bound, bound) (rad/s), q_init = centre + U(−offset,
/// offset) (rad); then each joint's series is scaled down, if needed, so that its peak speed
/// bound Σ_j √(a²+b²) stays ≤ `max_velocity` and its excursion bound Σ_j √(a²+b²)/(ω_f j)
/// stays ≤ `max_excursion` (bounds of the sum, so the real peaks are smaller).
#[derive(Debug, Clone, PartialEq)]
pub struct RandomFourier {
    /// Number of harmonics. Default 5 (Table 2).
    pub harmonics: usize,
    /// ω_f (rad/s). Default 2π·0.1 (docs/model.md §9).
    pub base_frequency: f64,
    /// Bound on |a|, |b| (rad/s), per joint. Default 2.5 × 8 deg/s = 0.349 rad/s (Table 2's
    /// ±8 deg/s at the tracking trajectory's κ = 2.5).
    pub coefficient_bound: Vec<f64>,
    /// Centre of q_init (rad). Default q_c = [0, 30, −60, −60, −90, 0]° (docs/model.md §2).
    pub centre: Vec<f64>,
    /// Half-width of the uniform offset of q_init around the centre (rad). Default 10°.
    pub centre_offset: Vec<f64>,
    /// Bound on the peak joint speed (rad/s). Default 1.4 (the tracking trajectory's 1.36).
    pub max_velocity: f64,
    /// Bound on the excursion around q_init (rad). Default 62° (docs/model.md §9).
    pub max_excursion: f64,
}

impl RandomFourier {
    /// The defaults above, for the 6-joint paper arm.
    pub fn paper() -> Self {
        let n = PAPER_CENTRE_DEG.len();
        RandomFourier {
            harmonics: 5,
            base_frequency: PAPER_BASE_FREQUENCY,
            coefficient_bound: vec![(2.5 * 8.0f64).to_radians(); n],
            centre: PAPER_CENTRE_DEG.iter().map(|d| d.to_radians()).collect(),
            centre_offset: vec![10f64.to_radians(); n],
            max_velocity: 1.4,
            max_excursion: 62f64.to_radians(),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.centre.len()
    }

    /// Check the fields.
    pub fn validate(&self) -> Result<()> {
        let n = self.dof();
        let bad = |name: &str, value: String, expected: &str| Error::InvalidParameter {
            name: format!("random trajectory {name}"),
            value,
            expected: expected.into(),
        };
        if n == 0 {
            return Err(bad("centre", "[]".into(), "one entry per joint"));
        }
        if !(1..=50).contains(&self.harmonics) {
            return Err(bad("harmonics", self.harmonics.to_string(), "1 to 50"));
        }
        if !(self.base_frequency > 0.0 && self.base_frequency.is_finite()) {
            return Err(bad("base_frequency", self.base_frequency.to_string(), "> 0 rad/s"));
        }
        uwarm_core::error::check_vec("coefficient_bound", &self.coefficient_bound, n)?;
        uwarm_core::error::check_vec("centre_offset", &self.centre_offset, n)?;
        uwarm_core::error::check_finite("centre", &self.centre)?;
        if self.coefficient_bound.iter().chain(&self.centre_offset).any(|v| *v < 0.0) {
            return Err(bad("bounds", format!("{:?} / {:?}", self.coefficient_bound, self.centre_offset), "≥ 0"));
        }
        if !(self.max_velocity > 0.0 && self.max_velocity.is_finite()) {
            return Err(bad("max_velocity", self.max_velocity.to_string(), "> 0 rad/s"));
        }
        if !(self.max_excursion > 0.0 && self.max_excursion.is_finite()) {
            return Err(bad("max_excursion", self.max_excursion.to_string(), "> 0 rad"));
        }
        Ok(())
    }

    /// Draw one trajectory from a ChaCha8 stream seeded with `seed`.
    pub fn sample_seeded(&self, seed: u64) -> FourierTrajectory {
        self.sample(&mut <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed))
    }

    /// Draw one trajectory from `rng` (a fixed number of draws: 2·harmonics·dof + dof).
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> FourierTrajectory {
        let (n, h, w) = (self.dof(), self.harmonics, self.base_frequency);
        let mut a = vec![0.0; h * n];
        let mut b = vec![0.0; h * n];
        for j in 0..h {
            for i in 0..n {
                a[j * n + i] = uniform(rng, self.coefficient_bound[i]);
                b[j * n + i] = uniform(rng, self.coefficient_bound[i]);
            }
        }
        let q: Vec<f64> = (0..n).map(|i| self.centre[i] + uniform(rng, self.centre_offset[i])).collect();
        for i in 0..n {
            let (mut speed, mut excursion) = (0.0, 0.0);
            for j in 0..h {
                let amp = a[j * n + i].hypot(b[j * n + i]);
                speed += amp;
                excursion += amp / (w * (j + 1) as f64);
            }
            let k = (self.max_velocity / speed).min(self.max_excursion / excursion).min(1.0);
            if k.is_finite() && k < 1.0 {
                for j in 0..h {
                    a[j * n + i] *= k;
                    b[j * n + i] *= k;
                }
            }
        }
        FourierTrajectory::new(a, b, q, w).expect("finite by construction")
    }
}

/// U(−half_width, half_width), written so that a zero width never panics.
pub(crate) fn uniform(rng: &mut ChaCha8Rng, half_width: f64) -> f64 {
    half_width * (2.0 * rng.random::<f64>() - 1.0)
}

/// U(lo, hi).
pub(crate) fn uniform_in(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Domain randomisation of the physical parameters, drawn at every reset from the scenario
/// RNG stream and applied with `Model::scaled` and `Model::with_current` (docs/model.md §3, §4,
/// §6). `None` leaves a parameter at its nominal value. Factors are multiplicative.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DomainRandomization {
    /// Range of the per-link factor on mass and inertia (Table 1).
    pub mass: Option<[f64; 2]>,
    /// Range of the per-joint factor on the friction law, eqs. (14)–(17).
    pub friction: Option<[f64; 2]>,
    /// Range of the factor on every drag coefficient C_D, eq. (18).
    pub drag: Option<[f64; 2]>,
    /// Range of the factor on every added-mass coefficient C_A, eq. (18).
    pub added_mass: Option<[f64; 2]>,
    /// Per-axis half-width (m/s) of a uniform current added to the model's (docs/model.md §6).
    pub current: Option<[f64; 3]>,
}

impl DomainRandomization {
    /// Whether any parameter is randomised.
    pub fn is_active(&self) -> bool {
        self.mass.is_some() || self.friction.is_some() || self.drag.is_some() || self.added_mass.is_some() || self.current.is_some()
    }

    /// Check the ranges: finite, lo ≤ hi, factors ≥ 0, current widths ≥ 0.
    pub fn validate(&self) -> Result<()> {
        for (name, r) in [("mass", self.mass), ("friction", self.friction), ("drag", self.drag), ("added_mass", self.added_mass)] {
            if let Some([lo, hi]) = r {
                if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
                    return Err(Error::InvalidParameter {
                        name: format!("domain_randomization[{name:?}]"),
                        value: format!("({lo}, {hi})"),
                        expected: "a range (low, high) of factors with 0 ≤ low ≤ high".into(),
                    });
                }
            }
        }
        if let Some(c) = self.current {
            if c.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::InvalidParameter {
                    name: "domain_randomization[\"current\"]".into(),
                    value: format!("{c:?}"),
                    expected: "three half-widths ≥ 0 m/s".into(),
                });
            }
        }
        Ok(())
    }
}

/// The dense reward, bounded: r = 1 / (1 + p) ∈ (0, 1] with the penalty
/// p = Σ_i w_i e_i² + c Σ_i clip(a_i, −1, 1)² (e = q_d − q after the step, rad; a: the
/// normalised action); a terminating step (divergence, joint limits) pays r = 0 and ends the
/// episode. Every non-terminating step pays more than 0, so ending early never beats tracking
/// badly, for any discount. The info reports the penalty terms reward_tracking = −Σ_i w_i e_i²
/// and reward_effort = −c Σ_i clip(a_i, −1, 1)², so r = 1 / (1 − reward_tracking −
/// reward_effort) off termination.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardConfig {
    /// w_i (rad⁻²), per joint. Default 10.
    pub tracking_weight: Vec<f64>,
    /// c. Default 10⁻³.
    pub effort_weight: f64,
}

impl RewardConfig {
    /// The defaults for `dof` joints.
    pub fn default_for(dof: usize) -> Self {
        RewardConfig { tracking_weight: vec![10.0; dof], effort_weight: 1e-3 }
    }
}

/// Future reference positions appended to the observation: q_d(t + k·interval), k = 1..count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreviewConfig {
    /// Number of future positions (0: none). Default 0.
    pub count: usize,
    /// Time between them (s). Default 0.01.
    pub interval: f64,
}

/// The whole scenario: one place for every default.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioConfig {
    /// Simulator steps per env step (control period = frame_skip · dt). Default 1.
    pub frame_skip: usize,
    /// Episode length (s): truncation after round(duration / (frame_skip · dt)) steps. Default 10.
    pub episode_duration: f64,
    /// Extra cap on the episode's steps (Gymnasium's `max_episode_steps`). Default none.
    pub max_episode_steps: Option<usize>,
    /// The reference trajectory. Default the paper's tracking trajectory, eq. (29), κ = 2.5.
    pub trajectory: TrajectorySource,
    /// The torque disturbance (docs/model.md §8). Default white Gaussian σ = [5, 20, 15, 10, 8, 5] N·m.
    pub disturbance: Disturbance,
    /// Temperature schedule (docs/model.md §4). Default (None): 15 → 35 °C over the episode.
    pub temperature: Option<TemperatureSchedule>,
    /// Effects override (None: the model's own). Default none.
    pub effects: Option<Effects>,
    /// Water current override, base frame (m/s). Default none (the model's).
    pub current: Option<[f64; 3]>,
    /// Reward weights.
    pub reward: RewardConfig,
    /// Standard deviation of Gaussian observation noise: empty (none), one value for every
    /// entry, or one per observation entry (observation units). Default none.
    pub observation_noise: Vec<f64>,
    /// Reference preview.
    pub preview: PreviewConfig,
    /// Domain randomisation. Default none.
    pub randomization: DomainRandomization,
    /// Terminate when a joint leaves its position limits (docs/model.md §7). Default true.
    pub terminate_on_joint_limit: bool,
}

impl ScenarioConfig {
    /// The paper scenario of `UnderwaterArm-v0`, for the 6-joint paper arm.
    pub fn paper() -> Self {
        ScenarioConfig {
            frame_skip: 1,
            episode_duration: 10.0,
            max_episode_steps: None,
            trajectory: TrajectorySource::Fixed(FourierTrajectory::paper_tracking()),
            disturbance: Disturbance::paper(),
            temperature: None,
            effects: None,
            current: None,
            reward: RewardConfig::default_for(6),
            observation_noise: vec![],
            preview: PreviewConfig { count: 0, interval: 0.01 },
            randomization: DomainRandomization::default(),
            terminate_on_joint_limit: true,
        }
    }

    /// The training variant of `UnderwaterArmRandom-v0`: the paper scenario with a fresh
    /// random trajectory ([`RandomFourier::paper`]) at each reset.
    pub fn paper_random() -> Self {
        ScenarioConfig { trajectory: TrajectorySource::Random(RandomFourier::paper()), ..Self::paper() }
    }

    /// The temperature schedule in force: the override, or 15 → 35 °C over the episode.
    pub fn temperature_schedule(&self) -> TemperatureSchedule {
        self.temperature.unwrap_or(TemperatureSchedule::paper(self.episode_duration))
    }

    /// Check the fields that do not depend on the model.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, value: String, expected: &str| Error::InvalidParameter {
            name: name.into(),
            value,
            expected: expected.into(),
        };
        if self.frame_skip == 0 || self.frame_skip > 1_000_000 {
            return Err(bad("frame_skip", self.frame_skip.to_string(), "an integer from 1 to 10⁶"));
        }
        if !(self.episode_duration > 0.0 && self.episode_duration.is_finite()) {
            return Err(bad("episode_duration", self.episode_duration.to_string(), "a positive duration in seconds"));
        }
        if self.max_episode_steps == Some(0) {
            return Err(bad("max_episode_steps", "0".into(), "a positive number of steps"));
        }
        if let TrajectorySource::Random(r) = &self.trajectory {
            r.validate()?;
        }
        if let Some(t) = self.temperature {
            t.validate()?;
        }
        if let Some(c) = self.current {
            uwarm_core::error::check_finite("current", &c)?;
        }
        uwarm_core::error::check_finite("tracking_weight", &self.reward.tracking_weight)?;
        let r = &self.reward;
        if r.tracking_weight.iter().any(|w| *w < 0.0) || !(r.effort_weight >= 0.0 && r.effort_weight.is_finite()) {
            return Err(bad("reward weights", format!("{:?}, {}", r.tracking_weight, r.effort_weight), "finite weights ≥ 0"));
        }
        uwarm_core::error::check_finite("observation_noise", &self.observation_noise)?;
        if self.observation_noise.iter().any(|s| *s < 0.0) {
            return Err(bad("observation_noise", format!("{:?}", self.observation_noise), "standard deviations ≥ 0"));
        }
        if self.preview.count > 1000 {
            return Err(bad("preview", self.preview.count.to_string(), "0 to 1000 future positions"));
        }
        if !(self.preview.interval > 0.0 && self.preview.interval.is_finite()) {
            return Err(bad("preview_interval", self.preview.interval.to_string(), "a positive time in seconds"));
        }
        self.randomization.validate()
    }
}

/// Draw one u64 (the next episode's seed) from a stream.
pub(crate) fn next_seed(rng: &mut ChaCha8Rng) -> u64 {
    rng.next_u64()
}
