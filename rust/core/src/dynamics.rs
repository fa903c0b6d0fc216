//! Rigid-body algorithms with Pinocchio's names, extended with the underwater effects:
//! [`rnea`] (inverse dynamics, eqs. (1)–(13) with (18)–(24) and (33)), [`crba`] (mass matrix),
//! [`nonlinear_effects`], [`generalized_gravity`] and [`forward_dynamics`].
//!
//! Conventions: every link quantity is expressed in its own frame i; spatial vectors are
//! ordered (linear, angular); the base is fixed. Accelerations are true accelerations
//! (gravity enters as an explicit weight force on each link, docs/model.md §5, so that the added
//! mass never feels gravity).

use crate::error::{check_vec, Result};
use crate::hydro::skew;
use crate::model::{Effects, Model};
use nalgebra::{Cholesky, DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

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

const RIGID: usize = 0;
const BUOY: usize = 1;
const DRAG: usize = 2;
const ADDED: usize = 3;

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
    force: Vec<[Vector3<f64>; 4]>,
    moment: Vec<[Vector3<f64>; 4]>,
    composite: Vec<Matrix6<f64>>,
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
    pub(crate) factor: DMatrix<f64>,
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
            force: vec![[Vector3::zeros(); 4]; n],
            moment: vec![[Vector3::zeros(); 4]; n],
            composite: vec![Matrix6::zeros(); n],
            tau: DVector::zeros(n),
            breakdown: Breakdown::new(n),
            mass_matrix: DMatrix::zeros(n, n),
            nle: DVector::zeros(n),
            ddq: DVector::zeros(n),
            gravity_torque: DVector::zeros(n),
            factor: DMatrix::zeros(n, n),
            zeros: vec![0.0; n],
        }
    }
}

/// Rotation by angle `q` about the unit `axis` (Rodrigues).
#[inline]
pub fn axis_rotation(axis: &Vector3<f64>, q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    if axis.x == 0.0 && axis.y == 0.0 && axis.z == 1.0 {
        return Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    }
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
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

/// Joint rotations ^{i−1}R_i only (the hot path needs no world poses).
#[inline]
pub(crate) fn joint_rotations(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, j) in model.joints.iter().enumerate() {
        data.rotation[i] = j.placement_rotation * axis_rotation(&j.axis, q[i]);
    }
}

/// Options of the inverse-dynamics pass.
#[derive(Clone, Copy)]
pub(crate) struct Pass {
    pub effects: Effects,
    /// Include the weight (and buoyancy) forces.
    pub gravity: bool,
    /// Keep the effects apart in `data.breakdown`.
    pub separate: bool,
}

/// The recursive Newton–Euler pass with hydrodynamics, for any effect selection.
/// Writes `data.tau` (and `data.breakdown` if `pass.separate`). Sizes are the caller's duty.
pub(crate) fn rnea_pass(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64], temperature: f64, pass: Pass) {
    let n = model.dof();
    let eff = pass.effects;
    let slot = |e: usize| if pass.separate { e } else { RIGID };
    joint_rotations(model, data, q);
    // Forward recursion, eqs. (1)–(4): velocities and true accelerations of each frame; gravity
    // and current are carried into each link frame alongside.
    let (mut w_p, mut v_p, mut al_p, mut a_p) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    let (mut g_local, mut vc) = (model.gravity, model.current);
    for i in 0..n {
        let j = &model.joints[i];
        let rt = data.rotation[i].transpose();
        let p = &j.placement_translation;
        let wq = j.axis * v[i];
        let w_in = rt * w_p;
        let w = w_in + wq;
        let vel = rt * (v_p + w_p.cross(p));
        let al = rt * al_p + w_in.cross(&wq) + j.axis * a[i];
        let acc = rt * (a_p + al_p.cross(p) + w_p.cross(&w_p.cross(p)));
        g_local = rt * g_local;
        vc = rt * vc;
        (w_p, v_p, al_p, a_p) = (w, vel, al, acc);
        // Loads the joints must supply for link i, eqs. (5)–(8), (18)–(24).
        let l = &model.links[i];
        let io = &model.inertia_origin[i];
        let c = &l.com;
        let mut f = [Vector3::zeros(); 4];
        let mut m = [Vector3::zeros(); 4];
        // Rigid body about the frame origin, eqs. (7)–(8) moved from the COM to the origin.
        f[RIGID] = l.mass * (acc + al.cross(c) + w.cross(&w.cross(c)));
        m[RIGID] = io * al + w.cross(&(io * w)) + l.mass * c.cross(&acc);
        if pass.gravity {
            // Weight m g at the COM, eq. (6) without the base-acceleration trick (docs/model.md §5).
            let weight = g_local * l.mass;
            f[RIGID] -= weight;
            m[RIGID] -= c.cross(&weight);
            if eff.buoyancy {
                // Buoyancy −(ρ_w/ρ_arm) m g at the COM, eq. (19).
                let lift = -weight * (model.water_density / l.density);
                f[slot(BUOY)] -= lift;
                m[slot(BUOY)] -= c.cross(&lift);
            }
        }
        if let Some(cyl) = &l.cylinder {
            if eff.drag {
                // Morison drag per strip, docs/model.md §6: the joint supplies +½ρ C_D D |P v_k| P v_k w_k.
                let k = 0.5 * model.water_density * cyl.drag_coefficient * cyl.diameter;
                for (r, wk) in &model.strips[i] {
                    let vk = vel + w.cross(r) - vc;
                    let u = vk - cyl.axis * cyl.axis.dot(&vk);
                    let fk = u * (k * wk * u.norm());
                    f[slot(DRAG)] += fk;
                    m[slot(DRAG)] += r.cross(&fk);
                }
            }
            if eff.added_mass {
                // Added mass, Kirchhoff impulse form: Λ ν̇_r + ν_r ×* (Λ ν_r), docs/model.md §6.
                let lam = &model.added_mass_inertia[i];
                let vr = vel - vc;
                let nu = Vector6::new(vr.x, vr.y, vr.z, w.x, w.y, w.z);
                let dv = acc - w.cross(&vr);
                let dnu = Vector6::new(dv.x, dv.y, dv.z, al.x, al.y, al.z);
                let h = lam * nu;
                let hl = Vector3::new(h[0], h[1], h[2]);
                let ha = Vector3::new(h[3], h[4], h[5]);
                let fa = lam * dnu;
                f[slot(ADDED)] += Vector3::new(fa[0], fa[1], fa[2]) + w.cross(&hl);
                m[slot(ADDED)] += Vector3::new(fa[3], fa[4], fa[5]) + w.cross(&ha) + vr.cross(&hl);
            }
        }
        data.force[i] = f;
        data.moment[i] = m;
    }
    // Backward recursion, eqs. (9)–(11): forces to the parent, torque = axis · moment.
    let slots = if pass.separate { 4 } else { 1 };
    for i in (0..n).rev() {
        if i + 1 < n {
            let r = data.rotation[i + 1];
            let p = model.joints[i + 1].placement_translation;
            for e in 0..slots {
                let fc = r * data.force[i + 1][e];
                let mc = r * data.moment[i + 1][e] + p.cross(&fc);
                data.force[i][e] += fc;
                data.moment[i][e] += mc;
            }
        }
    }
    for i in 0..n {
        let j = &model.joints[i];
        let rotor = j.armature * a[i];
        let fric = if eff.friction { j.friction.torque(v[i], temperature) } else { 0.0 };
        let tq = |e: usize| j.axis.dot(&data.moment[i][e]);
        if pass.separate {
            let b = &mut data.breakdown;
            b.rigid_body[i] = tq(RIGID);
            b.buoyancy[i] = tq(BUOY);
            b.drag[i] = tq(DRAG);
            b.added_mass[i] = tq(ADDED);
            b.rotor[i] = rotor;
            b.friction[i] = fric;
            data.tau[i] = b.rigid_body[i] + b.buoyancy[i] + b.drag[i] + b.added_mass[i] + rotor + fric;
        } else {
            data.tau[i] = tq(RIGID) + rotor + fric;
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

/// Congruence X_iᵀ I X_i: a (linear, angular) spatial inertia of frame i expressed in its
/// parent frame, with ^{i−1}R_i = r and the origin of i at p in the parent.
#[inline]
fn inertia_to_parent(inertia: &Matrix6<f64>, r: &Matrix3<f64>, p: &Vector3<f64>) -> Matrix6<f64> {
    let rt = r.transpose();
    let a = r * inertia.fixed_view::<3, 3>(0, 0) * rt;
    let b = r * inertia.fixed_view::<3, 3>(0, 3) * rt;
    let c = r * inertia.fixed_view::<3, 3>(3, 3) * rt;
    let px = skew(p);
    let pa_bt = px * a + b.transpose();
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(b - a * px));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&pa_bt);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(c + px * b - pa_bt * px));
    out
}

/// Composite-rigid-body algorithm after [`joint_rotations`]: writes `data.mass_matrix`.
pub(crate) fn crba_after_kinematics(model: &Model, data: &mut Data) {
    let n = model.dof();
    for i in 0..n {
        data.composite[i] = model.rigid_inertia[i];
        if model.effects.added_mass {
            // Added mass is implicit: Λ joins the link's spatial inertia (docs/model.md §6).
            data.composite[i] += model.added_mass_inertia[i];
        }
    }
    for i in (1..n).rev() {
        let child = inertia_to_parent(&data.composite[i], &data.rotation[i], &model.joints[i].placement_translation);
        data.composite[i - 1] += child;
    }
    for i in 0..n {
        let axis = model.joints[i].axis;
        let ic = &data.composite[i];
        let mut f = ic.fixed_view::<3, 3>(0, 3) * axis;
        let mut m = ic.fixed_view::<3, 3>(3, 3) * axis;
        // Rotor inertia on the diagonal, eqs. (13), (33).
        data.mass_matrix[(i, i)] = axis.dot(&m) + model.joints[i].armature;
        for j in (1..=i).rev() {
            let r = data.rotation[j];
            let fp = r * f;
            m = r * m + model.joints[j].placement_translation.cross(&fp);
            f = fp;
            let mji = model.joints[j - 1].axis.dot(&m);
            data.mass_matrix[(j - 1, i)] = mji;
            data.mass_matrix[(i, j - 1)] = mji;
        }
    }
}

/// Joint-space mass matrix M_RB(q) + M_A(q) + diag(I_motor) (kg·m², dof × dof) by the
/// composite-rigid-body algorithm, into `data.mass_matrix`.
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    check_vec("q", q, model.dof())?;
    joint_rotations(model, data, q);
    crba_after_kinematics(model, data);
    Ok(&data.mass_matrix)
}

/// Solve (M + diag(extra_diag)) x = rhs in place, M = `data.mass_matrix`, factorising a copy
/// in `data.factor` (Cholesky), without allocating.
pub(crate) fn spd_solve(data: &mut Data, extra_diag: Option<&[f64]>, rhs: &mut DVector<f64>) -> Result<()> {
    data.factor.copy_from(&data.mass_matrix);
    if let Some(d) = extra_diag {
        for (i, di) in d.iter().enumerate() {
            data.factor[(i, i)] += di;
        }
    }
    let m = std::mem::replace(&mut data.factor, DMatrix::zeros(0, 0));
    match Cholesky::new(m) {
        Some(ch) => {
            ch.solve_mut(rhs);
            data.factor = ch.unpack();
            Ok(())
        }
        None => {
            let n = rhs.len();
            data.factor = DMatrix::zeros(n, n);
            Err(crate::Error::NotPositiveDefinite { what: "mass matrix".into() })
        }
    }
}

/// Forward dynamics q̈ = M⁻¹(τ − n(q, q̇) − τ_f(q̇, K)) (rad/s²), into `data.ddq`.
pub fn forward_dynamics<'a>(model: &Model, data: &'a mut Data, q: &[f64], v: &[f64], tau: &[f64], temperature: f64) -> Result<&'a DVector<f64>> {
    check_qva(model, q, v, tau, "tau")?;
    nonlinear_effects(model, data, q, v, temperature)?;
    crba_after_kinematics(model, data);
    let mut rhs = std::mem::replace(&mut data.ddq, DVector::zeros(0));
    for i in 0..model.dof() {
        rhs[i] = tau[i] - data.nle[i];
    }
    let r = spd_solve(data, None, &mut rhs);
    data.ddq = rhs;
    r?;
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
