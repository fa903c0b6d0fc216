//! Rigid-body algorithms with Pinocchio's names, extended with the underwater effects:
//! [`rnea`] (inverse dynamics, eqs. (1)–(13) with (18)–(24) and (33)), [`crba`] (mass matrix),
//! [`nonlinear_effects`], [`generalized_gravity`] and [`forward_dynamics`].
//!
//! Conventions: every link quantity is expressed in its own frame i; spatial vectors are
//! ordered (linear, angular); the base is fixed. Accelerations are true accelerations
//! (gravity enters as an explicit weight force on each link, docs/model.md §5, so that the added
//! mass never feels gravity).

use crate::error::{check_vec, Result};
use crate::kernel::{self, Pass, Workspace};
use crate::model::{Effects, Model};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};

/// Joint torques split by physical effect (N·m each); they sum to the total.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakdown {
    /// Rigid-body inertia, Coriolis/centrifugal and full weight m g, eqs. (7)–(12).
    pub rigid_body: DVector<f64>,
    /// Rotor inertia diag(I_motor) q̈, eqs. (13), (33).
    pub rotor: DVector<f64>,
    /// Joint friction, eqs. (14)–(17).
    pub friction: DVector<f64>,
    /// Morison drag, eq. (18), docs/model.md §6.
    pub drag: DVector<f64>,
    /// Added mass (inertial and velocity-product parts), eq. (18), docs/model.md §6.
    pub added_mass: DVector<f64>,
    /// Buoyancy (negative: it relieves the weight), eqs. (19)–(20), docs/model.md §5.
    pub buoyancy: DVector<f64>,
}

impl Breakdown {
    fn new(n: usize) -> Self {
        let z = || DVector::zeros(n);
        Breakdown { rigid_body: z(), rotor: z(), friction: z(), drag: z(), added_mass: z(), buoyancy: z() }
    }
    /// Drag + added mass + buoyancy: the whole hydrodynamic effect.
    pub fn hydrodynamic(&self, i: usize) -> f64 {
        self.drag[i] + self.added_mass[i] + self.buoyancy[i]
    }
}

/// Preallocated workspace the algorithms write into. Make one per model with [`Data::new`];
/// no algorithm allocates after that.
#[derive(Debug, Clone)]
pub struct Data {
    /// ^{i−1}R_i: rotation of frame i in its parent (incl. the joint rotation).
    pub rotation: Vec<Matrix3<f64>>,
    /// ^0R_i: rotation of frame i in the base.
    pub world_rotation: Vec<Matrix3<f64>>,
    /// Origin of frame i in the base (m).
    pub world_position: Vec<Vector3<f64>>,
    /// Angular velocity ω_i (rad/s), eq. (1).
    pub omega: Vec<Vector3<f64>>,
    /// Linear velocity of the origin v_i (m/s), eq. (3).
    pub velocity: Vec<Vector3<f64>>,
    /// Angular acceleration α_i (rad/s²), eq. (2).
    pub alpha: Vec<Vector3<f64>>,
    /// True linear acceleration of the origin a_i (m/s², no gravity), eq. (4).
    pub acceleration: Vec<Vector3<f64>>,
    /// Link-space workspace of the generic algorithms ([`crate::kernel`]).
    pub(crate) ws: Workspace<f64>,
    pub(crate) parts: Vec<[f64; 6]>,
    /// Total joint torque of the last [`rnea`] (N·m).
    pub tau: DVector<f64>,
    /// The last [`rnea`]'s torques by effect (filled when asked for).
    pub breakdown: Breakdown,
    /// Mass matrix of the last [`crba`] (kg·m²), symmetric, including rotor and added inertia.
    pub mass_matrix: DMatrix<f64>,
    /// Bias torques of the last [`nonlinear_effects`] (N·m).
    pub nle: DVector<f64>,
    /// Joint accelerations of the last [`forward_dynamics`] (rad/s²).
    pub ddq: DVector<f64>,
    /// Net-weight torques of the last [`generalized_gravity`] (N·m).
    pub gravity_torque: DVector<f64>,
    pub(crate) zeros: Vec<f64>,
}

impl Data {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Data {
        let n = model.dof();
        Data {
            rotation: vec![Matrix3::identity(); n],
            world_rotation: vec![Matrix3::identity(); n],
            world_position: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            velocity: vec![Vector3::zeros(); n],
            alpha: vec![Vector3::zeros(); n],
            acceleration: vec![Vector3::zeros(); n],
            ws: Workspace::new(model),
            parts: vec![[0.0; 6]; n],
            tau: DVector::zeros(n),
            breakdown: Breakdown::new(n),
            mass_matrix: DMatrix::zeros(n, n),
            nle: DVector::zeros(n),
            ddq: DVector::zeros(n),
            gravity_torque: DVector::zeros(n),
            zeros: vec![0.0; n],
        }
    }
}

/// Rotation by angle `q` about the unit `axis` (Rodrigues).
#[inline]
pub fn axis_rotation(axis: &Vector3<f64>, q: f64) -> Matrix3<f64> {
    kernel::axis_rotation(axis, q)
}

/// Forward kinematics: fills `rotation`, `world_rotation`, `world_position` for q.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    check_vec("q", q, model.dof())?;
    kinematics(model, data, q);
    Ok(())
}

pub(crate) fn kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    let mut wr = Matrix3::identity();
    let mut wp = Vector3::zeros();
    for (i, j) in model.joints.iter().enumerate() {
        let r = j.placement_rotation * axis_rotation(&j.axis, q[i]);
        wp += wr * j.placement_translation;
        wr *= r;
        data.rotation[i] = r;
        data.world_rotation[i] = wr;
        data.world_position[i] = wp;
    }
}

/// The f64 inverse-dynamics pass into `data.tau` (and `data.breakdown` if `pass.separate`).
pub(crate) fn rnea_pass(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64], temperature: f64, pass: Pass) {
    let parts = if pass.separate { Some(data.parts.as_mut_slice()) } else { None };
    kernel::rnea_into(model, &mut data.ws, q, v, a, temperature, pass, data.tau.as_mut_slice(), parts);
    if pass.separate {
        let b = &mut data.breakdown;
        for (i, p) in data.parts.iter().enumerate() {
            b.rigid_body[i] = p[0];
            b.buoyancy[i] = p[1];
            b.drag[i] = p[2];
            b.added_mass[i] = p[3];
            b.rotor[i] = p[4];
            b.friction[i] = p[5];
        }
    }
}

fn check_qva(model: &Model, q: &[f64], v: &[f64], a: &[f64], a_name: &str) -> Result<()> {
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", v, n)?;
    check_vec(a_name, a, n)
}

fn check_temperature(t: f64) -> Result<()> {
    if !t.is_finite() {
        return Err(crate::Error::NonFinite { name: "temperature".into(), index: 0, value: t });
    }
    Ok(())
}

/// Inverse dynamics τ = M(q)q̈ + n(q, q̇) + τ_f(q̇, K) of every effect the model has
/// (eqs. (11)–(13), (18)–(24), (33)). q, v, a: length dof (rad, rad/s, rad/s²); temperature
/// in °C. The result lands in `data.tau` (N·m); [`rnea_breakdown`] also splits it by effect.
///
/// # Examples
/// ```
/// use uwarm_core::{paper_model, Data, rnea};
/// let model = paper_model();
/// let mut data = Data::new(&model);
/// let z = vec![0.0; 6];
/// let tau = rnea(&model, &mut data, &z, &z, &z, 25.0).unwrap();
/// assert_eq!(tau.len(), 6);
/// ```
pub fn rnea<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], a: &[f64], temperature: f64) -> Result<&'a DVector<f64>> {
    check_qva(model, q, v, a, "qdd")?;
    check_temperature(temperature)?;
    rnea_pass(model, data, q, v, a, temperature, Pass { effects: model.effects, gravity: true, separate: false });
    Ok(&data.tau)
}

/// [`rnea`] with the torque split by effect into `data.breakdown` (rigid body, rotor,
/// friction, drag, added mass, buoyancy; they sum to `data.tau`).
pub fn rnea_breakdown<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], a: &[f64], temperature: f64) -> Result<&'a Breakdown> {
    check_qva(model, q, v, a, "qdd")?;
    check_temperature(temperature)?;
    rnea_pass(model, data, q, v, a, temperature, Pass { effects: model.effects, gravity: true, separate: true });
    Ok(&data.breakdown)
}

/// Bias torques n(q, q̇) + τ_f(q̇, K) = rnea(q, q̇, 0): Coriolis, centrifugal, net weight, drag,
/// added-mass velocity terms and friction (N·m), into `data.nle`.
pub fn nonlinear_effects<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], temperature: f64) -> Result<&'a DVector<f64>> {
    let n = model.dof();
    check_vec("q", q, n)?;
    check_vec("qd", v, n)?;
    check_temperature(temperature)?;
    let zeros = std::mem::take(&mut data.zeros);
    rnea_pass(model, data, q, v, &zeros, temperature, Pass { effects: model.effects, gravity: true, separate: false });
    data.zeros = zeros;
    data.nle.copy_from(&data.tau);
    Ok(&data.nle)
}

/// Net-weight torques G(q) (weight minus buoyancy, eqs. (19)–(20)), into `data.gravity_torque`.
pub fn generalized_gravity<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DVector<f64>> {
    check_vec("q", q, model.dof())?;
    let effects = Effects { drag: false, added_mass: false, friction: false, buoyancy: model.effects.buoyancy };
    let zeros = std::mem::take(&mut data.zeros);
    rnea_pass(model, data, q, &zeros, &zeros, 0.0, Pass { effects, gravity: true, separate: false });
    data.zeros = zeros;
    data.gravity_torque.copy_from(&data.tau);
    Ok(&data.gravity_torque)
}

/// Composite-rigid-body algorithm after the joint rotations of the last pass: `data.mass_matrix`.
pub(crate) fn crba_after_kinematics(model: &Model, data: &mut Data) {
    kernel::crba_into(model, &mut data.ws, data.mass_matrix.as_mut_slice());
}

/// Joint-space mass matrix M_RB(q) + M_A(q) + diag(I_motor) (kg·m², dof × dof) by the
/// composite-rigid-body algorithm, into `data.mass_matrix`.
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    check_vec("q", q, model.dof())?;
    kernel::joint_rotations(model, &mut data.ws, q);
    crba_after_kinematics(model, data);
    Ok(&data.mass_matrix)
}

/// Forward dynamics q̈ = M⁻¹(τ − n(q, q̇) − τ_f(q̇, K)) (rad/s²), into `data.ddq`.
pub fn forward_dynamics<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], tau: &[f64], temperature: f64) -> Result<&'a DVector<f64>> {
    check_qva(model, q, v, tau, "tau")?;
    nonlinear_effects(model, data, q, v, temperature)?;
    crba_after_kinematics(model, data);
    crate::with_dof!(model.dof(), N => {
        let m = SMatrix::<f64, N, N>::from_column_slice(data.mass_matrix.as_slice());
        let mut rhs = SVector::<f64, N>::from_fn(|i, _| tau[i] - data.nle[i]);
        kernel::spd_solve(&m, None, &mut rhs)?;
        data.ddq.copy_from_slice(rhs.as_slice());
    });
    Ok(&data.ddq)
}

/// Mechanical energy ½ q̇ᵀ M q̇ + V(q) (J), with V the net-weight potential −Σ m_i (1 − ρ_w/ρ_i) g·p_ci
/// and M including added and rotor inertia (the fluid's kinetic energy is ½ νᵀ Λ ν).
pub fn mechanical_energy(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Result<f64> {
    crba(model, data, q)?;
    check_vec("qd", v, model.dof())?;
    kinematics(model, data, q);
    let vv = DVector::from_column_slice(v);
    let kinetic = 0.5 * vv.dot(&(&data.mass_matrix * &vv));
    let mut potential = 0.0;
    for (i, l) in model.links.iter().enumerate() {
        let pc = data.world_position[i] + data.world_rotation[i] * l.com;
        potential -= l.mass * model.net_weight_factor(i) * model.gravity.dot(&pc);
    }
    Ok(kinetic + potential)
}
