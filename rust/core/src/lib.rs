//! # uwarm-core
//!
//! The simulation core of the underwater-arm control benchmark: a serial revolute manipulator
//! in water as specified by `docs/model.md` after Fu et al., "Adaptive sliding mode control of
//! underwater manipulator based on nonlinear dynamics model compensation" (equations
//! (1)–(45) cited by number):
//!
//! - [`Model`] (immutable), [`Data`] (preallocated workspace), [`State`] (episode), after
//!   Pinocchio's split;
//! - algorithms with Pinocchio's names: [`rnea`], [`crba`], [`nonlinear_effects`],
//!   [`generalized_gravity`], [`forward_dynamics`];
//! - Morison hydrodynamics ([`hydro`]), thermal friction ([`friction`]), disturbances
//!   ([`disturbance`]), Fourier trajectories ([`trajectory`]);
//! - the [`Simulator`] with the semi-implicit integrator of docs/model.md §7;
//! - the algorithms written once generic over the scalar ([`kernel`], [`scalar`]): f64 for
//!   simulation (fixed-size joint-space arrays, no allocation per step), dual numbers for the
//!   exact derivatives of [`derivatives`].

#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate: it rejects NaN too. Index loops mirror the equations.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod config;
pub mod derivatives;
pub mod dual;
pub mod disturbance;
pub mod dynamics;
pub mod error;
pub mod friction;
pub mod hydro;
pub mod ident;
pub mod kernel;
pub mod control;
pub mod model;
pub mod observation;
pub mod pack;
pub(crate) mod rnea_derivatives;
pub mod scalar;
pub mod sim;
pub mod temperature;
pub mod trajectory;
pub mod urdf;
#[cfg(target_arch = "x86_64")]
pub mod zmm;

pub use derivatives::{forward_dynamics_derivatives, inverse_dynamics_derivatives, step_derivatives};
pub use config::{model_from_file, model_from_toml_str, paper_model};
pub use disturbance::{Disturbance, DisturbanceComponent, DisturbanceKind, TemperatureSchedule};
pub use dynamics::{crba, forward_dynamics, forward_kinematics, rnea_breakdown, generalized_gravity, mechanical_energy, nonlinear_effects, rnea, Breakdown, Data};
pub use error::{Error, Result};
pub use friction::{Friction, FrictionLaw};
pub use hydro::Cylinder;
pub use model::{Effects, Joint, Link, Model};
pub use sim::{Integrator, Simulator, State, StepRecord};
pub use trajectory::FourierTrajectory;
