//! Joint torque disturbances d, docs/model.md §8: white Gaussian d_k ~ N(0, diag(σ²)) drawn fresh
//! every step (the paper's §4.3 "Gaussian noise of amplitude 5, 20, 15, 10, 8, 5 N·m", read as
//! standard deviations), and the other kinds (held, Ornstein–Uhlenbeck, impulse, step,
//! periodic). Components are picked by name, composed by summation, masked per joint, and
//! draw only from the episode State's own RNG stream.

use crate::error::{Error, Result};
use crate::model::MAX_DOF;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The kind of one disturbance component. `scale` (per joint, N·m) is its standard deviation
/// (random kinds) or amplitude (deterministic kinds).
#[derive(Debug, Clone, PartialEq)]
pub enum DisturbanceKind {
    /// White Gaussian, fresh each step (docs/model.md §8 default).
    Gaussian,
    /// Gaussian, redrawn every `hold` seconds and held in between.
    Held {
        /// Hold time (s).
        hold: f64,
    },
    /// Ornstein–Uhlenbeck (low-pass) noise with stationary standard deviation `scale`.
    OrnsteinUhlenbeck {
        /// Correlation time (s).
        time_constant: f64,
    },
    /// A rectangular pulse of height `scale` from `time` for `duration` seconds.
    Impulse {
        /// Start (s).
        time: f64,
        /// Width (s).
        duration: f64,
    },
    /// A step of height `scale` from `time` on.
    Step {
        /// Start (s).
        time: f64,
    },
    /// scale · sin(2π f t + phase).
    Periodic {
        /// Frequency f (Hz).
        frequency: f64,
        /// Phase (rad).
        phase: f64,
    },
}

/// The names of the registered kinds, for [`DisturbanceComponent::by_name`].
pub const KINDS: [&str; 6] = ["gaussian", "held", "ou", "impulse", "step", "periodic"];

/// One component: a kind, a per-joint scale (N·m) and a per-joint mask.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceComponent {
    /// The kind.
    pub kind: DisturbanceKind,
    /// Standard deviation or amplitude per joint (N·m).
    pub scale: Vec<f64>,
    /// Which joints it acts on.
    pub mask: Vec<bool>,
}

impl DisturbanceComponent {
    /// A component of the named kind (`gaussian`, `held`, `ou`, `impulse`, `step`,
    /// `periodic`) with its one or two parameters `p` (hold; time constant; time, duration;
    /// time; frequency, phase).
    pub fn by_name(name: &str, scale: Vec<f64>, mask: Option<Vec<bool>>, p: &[f64]) -> Result<Self> {
        let need = |k: usize| -> Result<()> {
            if p.len() < k {
                return Err(Error::InvalidParameter {
                    name: format!("disturbance '{name}' parameters"),
                    value: format!("{p:?}"),
                    expected: format!("{k} parameter(s)"),
                });
            }
            Ok(())
        };
        let pos = |v: f64, what: &str| -> Result<f64> {
            if v > 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(Error::InvalidParameter { name: what.into(), value: v.to_string(), expected: "> 0".into() })
            }
        };
        let kind = match name {
            "gaussian" => DisturbanceKind::Gaussian,
            "held" => {
                need(1)?;
                DisturbanceKind::Held { hold: pos(p[0], "hold")? }
            }
            "ou" => {
                need(1)?;
                DisturbanceKind::OrnsteinUhlenbeck { time_constant: pos(p[0], "time_constant")? }
            }
            "impulse" => {
                need(2)?;
                DisturbanceKind::Impulse { time: p[0], duration: pos(p[1], "duration")? }
            }
            "step" => {
                need(1)?;
                DisturbanceKind::Step { time: p[0] }
            }
            "periodic" => {
                need(2)?;
                DisturbanceKind::Periodic { frequency: pos(p[0], "frequency")?, phase: p[1] }
            }
            other => {
                return Err(Error::InvalidParameter {
                    name: "disturbance kind".into(),
                    value: format!("{other:?}"),
                    expected: format!("one of {KINDS:?}"),
                })
            }
        };
        crate::error::check_finite("scale", &scale)?;
        if scale.len() > MAX_DOF {
            return Err(Error::SizeMismatch { name: "scale".into(), expected: MAX_DOF, got: scale.len() });
        }
        let mask = mask.unwrap_or_else(|| vec![true; scale.len()]);
        if mask.len() != scale.len() {
            return Err(Error::SizeMismatch { name: "mask".into(), expected: scale.len(), got: mask.len() });
        }
        Ok(DisturbanceComponent { kind, scale, mask })
    }
}

/// A sum of components (empty: no disturbance).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Disturbance {
    /// The components.
    pub components: Vec<DisturbanceComponent>,
}

/// The paper's σ (N·m), docs/model.md §8.
pub const PAPER_SIGMA: [f64; 6] = [5.0, 20.0, 15.0, 10.0, 8.0, 5.0];

impl std::ops::Add for Disturbance {
    type Output = Disturbance;
    /// Compose two disturbances (their sum).
    fn add(mut self, other: Disturbance) -> Disturbance {
        self.components.extend(other.components);
        self
    }
}

impl Disturbance {
    /// No disturbance.
    pub fn none() -> Self {
        Disturbance::default()
    }
    /// White Gaussian with per-joint σ (N·m).
    pub fn gaussian(sigma: &[f64]) -> Self {
        Disturbance {
            components: vec![DisturbanceComponent {
                kind: DisturbanceKind::Gaussian,
                scale: sigma.to_vec(),
                mask: vec![true; sigma.len()],
            }],
        }
    }
    /// The paper's: white Gaussian, σ = [5, 20, 15, 10, 8, 5] N·m.
    pub fn paper() -> Self {
        Self::gaussian(&PAPER_SIGMA)
    }
    /// Every scale multiplied by `k`.
    pub fn scaled(&self, k: f64) -> Self {
        let mut d = self.clone();
        for c in &mut d.components {
            c.scale.iter_mut().for_each(|s| *s *= k);
        }
        d
    }
    /// Check it fits a model of `dof` joints.
    pub fn check_dof(&self, dof: usize) -> Result<()> {
        for c in &self.components {
            if c.scale.len() != dof {
                return Err(Error::SizeMismatch { name: "disturbance scale".into(), expected: dof, got: c.scale.len() });
            }
        }
        Ok(())
    }
}

/// Per-episode state of the components (held values, OU values), fixed size: no allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct DisturbanceState {
    values: Vec<[f64; MAX_DOF]>,
    next_draw: Vec<f64>,
}

impl DisturbanceState {
    /// The state as numbers, for snapshots of a running episode: per component its MAX_DOF
    /// held/OU values, then its next draw time. [`DisturbanceState::from_words`] inverts it.
    pub fn to_words(&self) -> Vec<f64> {
        let mut w = Vec::with_capacity(self.values.len() * (MAX_DOF + 1));
        for (v, t) in self.values.iter().zip(&self.next_draw) {
            w.extend_from_slice(v);
            w.push(*t);
        }
        w
    }

    /// The state written by [`DisturbanceState::to_words`].
    pub fn from_words(w: &[f64]) -> Result<Self> {
        if w.len() % (MAX_DOF + 1) != 0 {
            return Err(Error::InvalidParameter {
                name: "disturbance state".into(),
                value: format!("{} numbers", w.len()),
                expected: format!("a multiple of {}", MAX_DOF + 1),
            });
        }
        let mut s = DisturbanceState { values: vec![], next_draw: vec![] };
        for c in w.chunks(MAX_DOF + 1) {
            let mut v = [0.0; MAX_DOF];
            v.copy_from_slice(&c[..MAX_DOF]);
            s.values.push(v);
            s.next_draw.push(c[MAX_DOF]);
        }
        Ok(s)
    }

    /// State for `d`, reset.
    pub fn new(d: &Disturbance) -> Self {
        DisturbanceState { values: vec![[0.0; MAX_DOF]; d.components.len()], next_draw: vec![0.0; d.components.len()] }
    }

    /// Reset for a new episode; the OU process starts from its stationary law.
    pub fn reset(&mut self, d: &Disturbance, rng: &mut ChaCha8Rng) {
        if self.values.len() != d.components.len() {
            *self = DisturbanceState::new(d);
        }
        for (ci, c) in d.components.iter().enumerate() {
            self.values[ci] = [0.0; MAX_DOF];
            self.next_draw[ci] = 0.0;
            if let DisturbanceKind::OrnsteinUhlenbeck { .. } = c.kind {
                for (i, s) in c.scale.iter().enumerate() {
                    let z: f64 = StandardNormal.sample(rng);
                    self.values[ci][i] = s * z;
                }
            }
        }
    }

    /// Disturbance torque at time t for a step of dt, written into `out` (N·m).
    pub fn sample(&mut self, d: &Disturbance, t: f64, dt: f64, rng: &mut ChaCha8Rng, out: &mut [f64]) {
        out.fill(0.0);
        for (ci, c) in d.components.iter().enumerate() {
            let n = c.scale.len().min(out.len());
            match c.kind {
                DisturbanceKind::Gaussian => {
                    for i in 0..n {
                        let z: f64 = StandardNormal.sample(rng);
                        if c.mask[i] {
                            out[i] += c.scale[i] * z;
                        }
                    }
                }
                DisturbanceKind::Held { hold } => {
                    if t + 1e-12 >= self.next_draw[ci] {
                        for i in 0..n {
                            let z: f64 = StandardNormal.sample(rng);
                            self.values[ci][i] = c.scale[i] * z;
                        }
                        self.next_draw[ci] += hold;
                    }
                    for i in 0..n {
                        if c.mask[i] {
                            out[i] += self.values[ci][i];
                        }
                    }
                }
                DisturbanceKind::OrnsteinUhlenbeck { time_constant } => {
                    // Exact discretisation: x ← φ x + σ √(1 − φ²) z, φ = exp(−dt/τ_c).
                    let phi = (-dt / time_constant).exp();
                    let k = (1.0 - phi * phi).sqrt();
                    for i in 0..n {
                        let z: f64 = StandardNormal.sample(rng);
                        let x = &mut self.values[ci][i];
                        *x = phi * *x + c.scale[i] * k * z;
                        if c.mask[i] {
                            out[i] += *x;
                        }
                    }
                }
                DisturbanceKind::Impulse { time, duration } => {
                    if t >= time && t < time + duration {
                        for i in 0..n {
                            if c.mask[i] {
                                out[i] += c.scale[i];
                            }
                        }
                    }
                }
                DisturbanceKind::Step { time } => {
                    if t >= time {
                        for i in 0..n {
                            if c.mask[i] {
                                out[i] += c.scale[i];
                            }
                        }
                    }
                }
                DisturbanceKind::Periodic { frequency, phase } => {
                    let s = (2.0 * std::f64::consts::PI * frequency * t + phase).sin();
                    for i in 0..n {
                        if c.mask[i] {
                            out[i] += c.scale[i] * s;
                        }
                    }
                }
            }
        }
    }
}

/// Joint temperature schedule K(t) (°C), docs/model.md §4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TemperatureSchedule {
    /// Constant K.
    Constant(f64),
    /// K(t) = start + (end − start) t/duration, held at `end` afterwards (paper §5: 15 → 35 °C).
    Linear {
        /// K(0) (°C).
        start: f64,
        /// K(duration) (°C).
        end: f64,
        /// Ramp length (s).
        duration: f64,
    },
}

impl TemperatureSchedule {
    /// K at time t (°C).
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            TemperatureSchedule::Constant(k) => k,
            TemperatureSchedule::Linear { start, end, duration } => start + (end - start) * (t / duration).clamp(0.0, 1.0),
        }
    }
    /// The paper's 15 → 35 °C over an episode of `duration` s.
    pub fn paper(duration: f64) -> Self {
        TemperatureSchedule::Linear { start: 15.0, end: 35.0, duration }
    }
    /// Validate.
    pub fn validate(&self) -> Result<()> {
        let ok = match *self {
            TemperatureSchedule::Constant(k) => k.is_finite(),
            TemperatureSchedule::Linear { start, end, duration } => start.is_finite() && end.is_finite() && duration > 0.0,
        };
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name: "temperature schedule".into(),
                value: format!("{self:?}"),
                expected: "finite temperatures (°C) and a positive duration (s)".into(),
            })
        }
    }
}
