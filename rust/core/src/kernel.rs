//! The dynamics algorithms written once, generic over the scalar [`Lane`] (docs/model.md §2–§7):
//! joint rotations, the recursive Newton–Euler pass with rotor, friction, Morison drag,
//! Kirchhoff added mass and buoyancy ([`rnea_into`]), the composite-rigid-body mass matrix
//! ([`crba_into`]) and the semi-implicit step of docs/model.md §7 ([`semi_implicit`]).
//!
//! `f64` instantiations are the simulator and the analysis functions of [`crate::dynamics`];
//! dual-number instantiations give exact derivatives ([`crate::derivatives`]). Link-space
//! quantities live in a [`Workspace`] allocated once per model; joint-space vectors and
//! matrices are fixed-size (`SVector<T, N>`, `SMatrix<T, N, N>`, N = dof chosen at run time by
//! a dispatch over 1..=12), so nothing is allocated per call.

use crate::error::{Error, Result};
use crate::hydro::skew;
use crate::model::{Effects, Model};
use crate::scalar::{block, c, c3, c33, c66, column, identity, sin_cos, zeros, F64x4, Lane, Real, LANES};
use nalgebra::{Matrix3, Matrix6, SMatrix, SVector, SimdBool, Vector3, Vector6};

pub(crate) const RIGID: usize = 0;
pub(crate) const BUOY: usize = 1;
pub(crate) const DRAG: usize = 2;
pub(crate) const ADDED: usize = 3;

/// Link-space workspace of the generic algorithms (one entry per link), allocated once.
#[derive(Debug, Clone)]
pub struct Workspace<T: Lane> {
    /// ^{i−1}R_i of the last pass.
    pub rotation: Vec<Matrix3<T>>,
    force: Vec<[Vector3<T>; 4]>,
    moment: Vec<[Vector3<T>; 4]>,
    /// The CRBA's F_i = I^c_i S_i of each link (force, moment), in its own frame.
    column: Vec<(Vector3<T>, Vector3<T>)>,
    /// The CRBA's composite inertias (packs and dual numbers; see [`crba_body`]).
    composite: Vec<Composite<T>>,
}

/// The blocks of a symmetric (linear, angular) spatial inertia the CRBA reads:
/// [[a, b], [bᵀ, c]] (the lower-left block is never needed).
#[derive(Debug, Clone, Copy)]
struct Composite<T: Lane> {
    a: Matrix3<T>,
    b: Matrix3<T>,
    c: Matrix3<T>,
}

impl<T: Lane> Composite<T> {
    #[inline(always)]
    fn of(m: &Matrix6<T>) -> Self {
        Composite {
            a: block(m, 0, 0),
            b: block(m, 0, 3),
            c: block(m, 3, 3),
        }
    }
}

impl<T: Lane> Workspace<T> {
    /// Workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Workspace {
            rotation: vec![Matrix3::identity(); n],
            force: vec![[Vector3::zeros(); 4]; n],
            moment: vec![[Vector3::zeros(); 4]; n],
            column: vec![(Vector3::zeros(), Vector3::zeros()); n],
            composite: vec![Composite { a: Matrix3::zeros(), b: Matrix3::zeros(), c: Matrix3::zeros() }; n],
        }
    }
}

/// The constants the kernel reads that domain randomisation changes (docs/model.md §7, packs of
/// lanes): link masses and inertias, drag and added-mass coefficients, friction levels, the
/// current. A [`Model`] gives them as constants for every lane; [`LaneModels`] gives each lane
/// its own model's, so that envs whose models differ only in these step as one pack. Everything
/// else (the structure) is read from [`Varying::model`].
pub trait Varying<T: Lane> {
    /// The model the structure is read from.
    fn model(&self) -> &Model;
    /// m_i (kg).
    fn mass(&self, i: usize) -> T;
    /// I_O of link i (kg·m²).
    fn inertia_origin(&self, i: usize) -> Matrix3<T>;
    /// The rigid-body spatial inertia of link i about its origin.
    fn rigid_inertia(&self, i: usize) -> Matrix6<T>;
    /// The added-mass spatial inertia Λ of link i.
    fn added_mass_inertia(&self, i: usize) -> Matrix6<T>;
    /// The spatial inertia of link i the CRBA starts from: the rigid body's, plus Λ if added
    /// mass is on (it is implicit, docs/model.md §6).
    #[inline(always)]
    fn crba_inertia(&self, i: usize) -> Matrix6<T> {
        let mut m = self.rigid_inertia(i);
        if self.model().effects.added_mass {
            acc(&mut m, &self.added_mass_inertia(i));
        }
        m
    }
    /// ½ ρ_w C_D D w_k of a strip of link i with weight `wk` (docs/model.md §6).
    fn drag_weight(&self, i: usize, wk: f64) -> T;
    /// The water current in the base frame (m/s).
    fn current(&self) -> Vector3<T>;
    /// Friction levels [f_c0, f_c1, f_v0, f_v1] of joint i, eqs. (15)–(16).
    fn friction_levels(&self, i: usize) -> [T; 4];
    /// Whether the current is exactly zero ([`Model::still_water`]); every lane of a pack agrees
    /// (`Simulator::step_pack` packs no others together).
    fn still_water(&self) -> bool;
    /// Link i's [`FoldedBody`]: mass (kg), first moment (kg·m) and I_O (kg·m²) with the rigid
    /// part of the added mass folded in, and Σκ (kg).
    fn folded_body(&self, i: usize) -> (T, Vector3<T>, Matrix3<T>, T);
    /// The joints' friction laws four to a pack, with their levels (`friction::JointPack`), if
    /// they are the model's own ([`Model`]; not for lanes of their own levels).
    fn friction_packs(&self) -> Option<&[crate::friction::JointPack]> {
        None
    }
}

/// A link's rigid body with the rigid part of its added mass folded in, for still water
/// (docs/model.md §7). A cylinder's Λ = Σ κ_k J_kᵀ P J_k (J_k = [𝟙, −[r_k]×], P = 𝟙 − u uᵀ, §6)
/// splits exactly as Σ κ_k J_kᵀ J_k − (Σ κ_k) g gᵀ with g = (u, p₀ × u), since r_k × u = p₀ × u
/// for every point r_k = p₀ + s_k u of the axis. The first part is the spatial inertia of point
/// masses κ_k at r_k, so it adds to the link's own: mass m + Σκ, first moment m c + Σ κ_k r_k,
/// I_O + Σ κ_k (|r_k|²𝟙 − r_k r_kᵀ). With no current the relative velocity is the link's own, so
/// the Newton–Euler pass evaluates this body once and leaves only the rank-one part to the
/// added mass. Without a cylinder: the link's own body and Σκ = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct FoldedBody {
    pub(crate) mass: f64,
    pub(crate) moment: Vector3<f64>,
    pub(crate) inertia: Matrix3<f64>,
    /// Σ κ_k = ρ_w C_A A Σ w_k (kg).
    pub(crate) kappa: f64,
    /// g = (u, p₀ × u): the axis and its moment about the origin.
    pub(crate) axis: Vector3<f64>,
    pub(crate) axis_moment: Vector3<f64>,
    /// k if u is exactly the unit vector e_k and p₀ × u is exactly zero (an axis through the
    /// origin along a frame axis, as on every link of the paper arm): the rank-one term then
    /// skips its products by zero and one.
    pub(crate) unit_axis: Option<usize>,
}

impl FoldedBody {
    /// Link i of `model` (its strips and I_O already computed).
    pub(crate) fn of(model: &Model, i: usize) -> Self {
        let l = &model.links[i];
        let mut b = FoldedBody {
            mass: l.mass,
            moment: l.com * l.mass,
            inertia: model.inertia_origin[i],
            kappa: 0.0,
            axis: Vector3::zeros(),
            axis_moment: Vector3::zeros(),
            unit_axis: None,
        };
        if let Some(cyl) = &l.cylinder {
            for (r, w) in &model.strips[i] {
                // κ_k = w_k ρ_w C_A A, docs/model.md §6.
                let kappa = w * model.water_density * cyl.added_mass_coefficient * cyl.area;
                b.mass += kappa;
                b.moment += r * kappa;
                b.inertia += (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * kappa;
                b.kappa += kappa;
            }
            b.axis = cyl.axis;
            b.axis_moment = cyl.start.cross(&cyl.axis);
            let through_origin = b.axis_moment == Vector3::zeros();
            b.unit_axis = (0..3).find(|&k| through_origin && cyl.axis == Vector3::ith(k, 1.0));
        }
        b
    }
}

/// ½ ρ_w C_D D w_k (the same operations for a model and for each lane; 0 for a link without a
/// cylinder, which has no strips).
#[inline(always)]
fn drag_weight_of(model: &Model, i: usize, wk: f64) -> f64 {
    model.links[i].cylinder.as_ref().map_or(0.0, |cyl| 0.5 * model.water_density * cyl.drag_coefficient * cyl.diameter * wk)
}

impl<T: Lane> Varying<T> for Model {
    #[inline(always)]
    fn model(&self) -> &Model {
        self
    }
    #[inline(always)]
    fn friction_packs(&self) -> Option<&[crate::friction::JointPack]> {
        Some(&self.friction_packs)
    }
    #[inline(always)]
    fn mass(&self, i: usize) -> T {
        c(self.links[i].mass)
    }
    #[inline(always)]
    fn inertia_origin(&self, i: usize) -> Matrix3<T> {
        c33(&self.inertia_origin[i])
    }
    #[inline(always)]
    fn rigid_inertia(&self, i: usize) -> Matrix6<T> {
        c66(&self.rigid_inertia[i])
    }
    #[inline(always)]
    fn added_mass_inertia(&self, i: usize) -> Matrix6<T> {
        c66(&self.added_mass_inertia[i])
    }
    /// Precomputed: the sum of two constants, entry by entry, is the same for f64 and for lanes.
    #[inline(always)]
    fn crba_inertia(&self, i: usize) -> Matrix6<T> {
        c66(if self.effects.added_mass { &self.crba_inertia[i] } else { &self.rigid_inertia[i] })
    }
    #[inline(always)]
    fn drag_weight(&self, i: usize, wk: f64) -> T {
        c(drag_weight_of(self, i, wk))
    }
    #[inline(always)]
    fn current(&self) -> Vector3<T> {
        c3(&self.current)
    }
    #[inline(always)]
    fn friction_levels(&self, i: usize) -> [T; 4] {
        self.joints[i].friction.levels().map(c)
    }
    #[inline(always)]
    fn still_water(&self) -> bool {
        Model::still_water(self)
    }
    #[inline(always)]
    fn folded_body(&self, i: usize) -> (T, Vector3<T>, Matrix3<T>, T) {
        let b = &self.folded[i];
        (c(b.mass), c3(&b.moment), c33(&b.inertia), c(b.kappa))
    }
}

/// The rigid-body spatial inertia about the link origin, [[m𝟙, −m[c]×], [m[c]×, I_O]] ((f, n) =
/// I (a, α) for a body at rest), for any scalar: [`Model`] precomputes it with this function, and
/// [`LaneModels`] forms each lane's with it, so that the two agree bit for bit.
#[inline(always)]
pub(crate) fn rigid_spatial_inertia<T: Lane>(com: &Vector3<f64>, mass: T, io: &Matrix3<T>) -> Matrix6<T> {
    let mc = c33::<T>(&skew(com)) * mass;
    let mut s: Matrix6<T> = zeros();
    s.fixed_view_mut::<3, 3>(0, 0).copy_from(&(identity::<T, 3>() * mass));
    s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
    s.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
    s.fixed_view_mut::<3, 3>(3, 3).copy_from(io);
    s
}

/// The models of the four lanes of a pack, which differ at most in the constants of
/// [`Varying`] ([`Model::pack_compatible`]); the structure is lane 0's.
#[derive(Clone, Copy)]
pub struct LaneModels<'a>(pub [&'a Model; LANES]);

impl LaneModels<'_> {
    /// `f` of each lane's model, as one pack. Written out lane by lane: `[T; N]::map` and
    /// `std::array::from_fn` were left as calls in the AVX2 build (measured).
    #[inline(always)]
    fn lanes(&self, f: impl Fn(&Model) -> f64) -> F64x4 {
        let m = &self.0;
        simba::simd::AutoSimd([f(m[0]), f(m[1]), f(m[2]), f(m[3])])
    }
}

impl Varying<F64x4> for LaneModels<'_> {
    #[inline(always)]
    fn model(&self) -> &Model {
        self.0[0]
    }
    #[inline(always)]
    fn mass(&self, i: usize) -> F64x4 {
        self.lanes(|m| m.links[i].mass)
    }
    #[inline(always)]
    fn inertia_origin(&self, i: usize) -> Matrix3<F64x4> {
        let mut io = zeros::<F64x4, 3, 3>();
        for k in 0..3 {
            for r in 0..3 {
                io[(r, k)] = self.lanes(|m| m.inertia_origin[i][(r, k)]);
            }
        }
        io
    }
    /// By [`rigid_spatial_inertia`], as `Model` forms it (the COM is shared).
    #[inline(always)]
    fn rigid_inertia(&self, i: usize) -> Matrix6<F64x4> {
        rigid_spatial_inertia(&self.0[0].links[i].com, self.mass(i), &self.inertia_origin(i))
    }
    /// C_A × Λ(C_A = 1), entry by entry, as `Model` forms it (the geometry is shared).
    #[inline(always)]
    fn added_mass_inertia(&self, i: usize) -> Matrix6<F64x4> {
        let ca = self.lanes(|m| m.links[i].cylinder.as_ref().map_or(0.0, |c| c.added_mass_coefficient));
        c66::<F64x4>(&self.0[0].unit_added_mass_inertia[i]) * ca
    }
    #[inline(always)]
    fn drag_weight(&self, i: usize, wk: f64) -> F64x4 {
        self.lanes(|m| drag_weight_of(m, i, wk))
    }
    #[inline(always)]
    fn current(&self) -> Vector3<F64x4> {
        Vector3::new(self.lanes(|m| m.current.x), self.lanes(|m| m.current.y), self.lanes(|m| m.current.z))
    }
    #[inline(always)]
    fn friction_levels(&self, i: usize) -> [F64x4; 4] {
        let f = |k: usize| self.lanes(|m| m.joints[i].friction.levels()[k]);
        [f(0), f(1), f(2), f(3)]
    }
    /// Lane 0's: a pack's lanes agree (`Simulator::step_pack`).
    #[inline(always)]
    fn still_water(&self) -> bool {
        self.0[0].still_water()
    }
    /// Each lane's model's [`FoldedBody`].
    #[inline(always)]
    fn folded_body(&self, i: usize) -> (F64x4, Vector3<F64x4>, Matrix3<F64x4>, F64x4) {
        let mut io = zeros::<F64x4, 3, 3>();
        for k in 0..3 {
            for r in 0..3 {
                io[(r, k)] = self.lanes(|m| m.folded[i].inertia[(r, k)]);
            }
        }
        let h = Vector3::new(self.lanes(|m| m.folded[i].moment.x), self.lanes(|m| m.folded[i].moment.y), self.lanes(|m| m.folded[i].moment.z));
        (self.lanes(|m| m.folded[i].mass), h, io, self.lanes(|m| m.folded[i].kappa))
    }
}

/// Options of the inverse-dynamics pass.
#[derive(Clone, Copy, Debug)]
pub struct Pass {
    /// Effects included (friction, drag, added mass, buoyancy).
    pub effects: Effects,
    /// Include the weight (and buoyancy) forces.
    pub gravity: bool,
    /// Keep the effects apart (see [`rnea_into`]'s `parts`).
    pub separate: bool,
}

/// Rotation by angle `q` about the unit `axis` (Rodrigues), for any scalar.
#[inline(always)]
pub fn axis_rotation<T: Lane>(axis: &Vector3<f64>, q: T) -> Matrix3<T> {
    let (s, co) = sin_cos(q);
    axis_rotation_of(axis, s, co)
}

/// [`axis_rotation`] from sin q and cos q.
#[inline(always)]
fn axis_rotation_of<T: Lane>(axis: &Vector3<f64>, s: T, co: T) -> Matrix3<T> {
    let (o, z) = (T::one(), T::zero());
    if is_z(axis) {
        return Matrix3::new(co, -s, z, s, co, z, z, z, o);
    }
    let k: Matrix3<T> = c33(&skew(axis));
    identity::<T, 3>() + k * s + mm(&k, &k) * (o - co)
}

/// A x for fixed sizes, with the operations of nalgebra's `A * x` for f64 in their order (y =
/// A₀ x₀, then y += A_j x_j column by column), so the same bits; always inlined, so that
/// packs of lanes do not pay a call and gemv's α·, β· products.
#[inline(always)]
pub(crate) fn mv<T: Lane, const R: usize, const C: usize>(a: &SMatrix<T, R, C>, x: &SVector<T, C>) -> SVector<T, R> {
    let mut y = SVector::<T, R>::from_fn(|i, _| a[(i, 0)] * x[0]);
    for j in 1..C {
        for i in 0..R {
            y[i] = a[(i, j)] * x[j] + y[i];
        }
    }
    y
}

/// A B for fixed sizes, column by column as [`mv`] (nalgebra's order: the same bits).
#[inline(always)]
pub(crate) fn mm<T: Lane, const R: usize, const K: usize, const C: usize>(a: &SMatrix<T, R, K>, b: &SMatrix<T, K, C>) -> SMatrix<T, R, C> {
    let mut out = zeros::<T, R, C>();
    for j in 0..C {
        out.set_column(j, &mv(a, &column(b, j)));
    }
    out
}

/// a += b entry by entry (nalgebra's `+=`, the same sums, but always inlined: for packs of
/// lanes it was left as a call in the AVX2 build, measured).
#[inline(always)]
fn acc<T: Lane, const R: usize, const C: usize>(a: &mut SMatrix<T, R, C>, b: &SMatrix<T, R, C>) {
    for (x, y) in a.iter_mut().zip(b.iter()) {
        *x += *y;
    }
}

/// `x` as an f64 vector when `T` is f64 (a no-op after monomorphisation).
#[inline(always)]
fn as_f64<T: Lane>(x: &Vector3<T>) -> Option<&Vector3<f64>> {
    (x as &dyn std::any::Any).downcast_ref::<Vector3<f64>>()
}

/// An f64 vector as `Vector3<T>` when `T` is f64 (only called then).
#[inline(always)]
fn from_f64<T: Lane>(x: Vector3<f64>) -> Vector3<T> {
    let mut out: Vector3<T> = zeros();
    if let Some(o) = (&mut out as &mut dyn std::any::Any).downcast_mut::<Vector3<f64>>() {
        *o = x;
    }
    out
}

/// An f64 as `T` when `T` is f64 (only called then: a no-op after monomorphisation, the check
/// a constant).
#[inline(always)]
fn f64_as<T: Lane>(x: f64) -> T {
    assert!(crate::scalar::is_f64::<T>(), "f64_as: T is not f64");
    // SAFETY: T is f64 (checked above).
    unsafe { std::mem::transmute_copy::<f64, T>(&x) }
}

/// For one f64 env (`T` = f64, on a [`Model`]): τ_f of every joint into `tau`, and with `SLOPE`
/// ∂τ_f/∂q̇ into `slope`, by [`crate::friction::joints`], four joints to a pack of lanes: each
/// value bit for bit the joint's own [`crate::friction::Friction::torque_and_slope_with`] (or
/// `torque_with`). Returns false, writing nothing, for any other scalar, or for lanes with
/// levels of their own.
#[inline(always)]
fn friction_one_env<T: Lane, V: Varying<T> + ?Sized, const SLOPE: bool>(pv: &V, v: &[T], kelvin: T, tau: &mut [f64], slope: &mut [f64]) -> bool {
    use crate::scalar::as_f64s;
    let n = pv.model().dof();
    let (Some(packs), Some(v), Some(&[k])) = (pv.friction_packs(), as_f64s(&v[..n]), as_f64s(std::slice::from_ref(&kelvin))) else {
        return false;
    };
    crate::friction::joints::<SLOPE>(packs, v, k, &mut tau[..n], if SLOPE { &mut slope[..n] } else { &mut [] });
    true
}

/// The drag sums (Σ f_k, Σ s_k f_k) of one link's strips for one f64 env (docs/model.md §6),
/// four strips per instruction: strip k of a group of four in lane k of [`F64x4`], each lane
/// taking the operations the generic loop takes for that strip (u = P b + s P d, |u|, the weight
/// times |u| times u, and s times that), then summed strip by strip in the generic loop's order.
/// So the same bits as the loop, with a quarter of its square roots, whose throughput bounded
/// the drag (docs/performance.md).
#[inline(always)]
fn drag_sums_f64(pb: &Vector3<f64>, pd: &Vector3<f64>, strips: &[(f64, f64)], weight: impl Fn(f64) -> f64) -> (Vector3<f64>, Vector3<f64>) {
    use simba::simd::SimdValue;
    let (mut fsum, mut ssum) = (Vector3::zeros(), Vector3::zeros());
    let splat3 = |x: &Vector3<f64>| Vector3::new(F64x4::splat(x.x), F64x4::splat(x.y), F64x4::splat(x.z));
    let (pbv, pdv) = (splat3(pb), splat3(pd));
    for (s, w, len) in strip_lanes(strips, weight) {
        let u = pbv + pdv * s;
        let speed = u.norm();
        let fk = u * (w * speed);
        let fs = fk * s;
        // A strip at rest adds ±0, which leaves the sums' bits as they were (see the generic loop).
        for k in 0..len {
            fsum += Vector3::new(fk.x.extract(k), fk.y.extract(k), fk.z.extract(k));
            ssum += Vector3::new(fs.x.extract(k), fs.y.extract(k), fs.z.extract(k));
        }
    }
    (fsum, ssum)
}

/// Whether a cylinder lies along a frame axis with its start on that axis: `Some((k, t))` if its
/// axis is exactly e_k and its start is t e_k (t may be 0), as on every link of the paper arm.
/// The drag then skips the products by the zeros and ones of u and p₀ ([`drag_on_axis`]).
pub(crate) fn axial_cylinder(cyl: &crate::hydro::Cylinder) -> Option<(u8, f64)> {
    let k = (0..3).find(|&k| cyl.axis[k] == 1.0)?;
    let off_axis_zero = |v: &Vector3<f64>| (0..3).all(|j| j == k || v[j] == 0.0);
    (off_axis_zero(&cyl.axis) && off_axis_zero(&cyl.start)).then_some((k as u8, cyl.start[k]))
}

/// The Morison drag of a cylinder along e_K starting at p₀ = t e_K (docs/model.md §6, as the
/// general loop in [`rnea_into`]), added to the link's force `f` and moment `m`. Across the axis
/// only entries K+1 and K+2 (mod 3) are nonzero: b = v + ω × p₀ (− v_c), whose projection P b
/// keeps them; ω × u = (ω_{K+2}, −ω_{K+1}) there; and entry K of each strip's velocity, force
/// and sum is zero. So each strip takes two entries, and |u| = √(u₁² + u₂²) is the same sum as
/// the three-entry norm with its zero square. The moment p₀ × Σf + u × Σ s f is
/// (−(t Σf₂ + Σsf₂), t Σf₁ + Σsf₁) across the axis and 0 along it. The same values as the
/// general loop (a zero may differ in sign).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn drag_on_axis<T: Lane, V: Varying<T> + ?Sized, const K: usize>(
    pv: &V,
    i: usize,
    t: f64,
    vel: &Vector3<T>,
    w: &Vector3<T>,
    still: bool,
    vc: &Vector3<T>,
    f: &mut Vector3<T>,
    m: &mut Vector3<T>,
) {
    let (k1, k2) = ((K + 1) % 3, (K + 2) % 3);
    let model = pv.model();
    let tt: T = c(t);
    let (mut b1, mut b2) = (vel[k1], vel[k2]);
    if t != 0.0 {
        b1 = b1 + w[k2] * tt;
        b2 = b2 - w[k1] * tt;
    }
    if !still {
        b1 = b1 - vc[k1];
        b2 = b2 - vc[k2];
    }
    let (d1, d2) = (w[k2], -w[k1]);
    let strips = &model.axial_strips[i];
    let ([f1, f2], [s1, s2]) = if let (Some(b), Some(d)) = (as_f64_pair(b1, b2), as_f64_pair(d1, d2)) {
        // One env: four strips per instruction, the same bits ([`drag_sums_f64`]).
        let (fs, ss) = drag_sums_2_f64(b, d, strips, |wk| drag_weight_of(model, i, wk));
        (from_f64_pair(fs), from_f64_pair(ss))
    } else {
        let z = T::zero();
        let (mut fs, mut ss) = ([z; 2], [z; 2]);
        for &(s, wk) in strips {
            let s: T = c(s);
            let (u1, u2) = (b1 + d1 * s, b2 + d2 * s);
            let speed = (u1 * u1 + u2 * u2).simd_sqrt();
            let g = pv.drag_weight(i, wk) * speed;
            let (g1, g2) = (u1 * g, u2 * g);
            if crate::scalar::is_f64_or_pack::<T>() {
                // A strip at rest adds ±0 (see the general loop): no skip.
                fs = [fs[0] + g1, fs[1] + g2];
                ss = [ss[0] + g1 * s, ss[1] + g2 * s];
            } else {
                // Dual numbers: skip a strip at rest, lane by lane (see the general loop).
                let moving = speed.simd_gt(T::zero());
                fs = [(fs[0] + g1).select(moving, fs[0]), (fs[1] + g2).select(moving, fs[1])];
                ss = [(ss[0] + g1 * s).select(moving, ss[0]), (ss[1] + g2 * s).select(moving, ss[1])];
            }
        }
        (fs, ss)
    };
    f[k1] += f1;
    f[k2] += f2;
    if t != 0.0 {
        m[k1] -= tt * f2 + s2;
        m[k2] += tt * f1 + s1;
    } else {
        m[k1] -= s2;
        m[k2] += s1;
    }
}

/// (x, y) as f64 when `T` is f64 (a no-op after monomorphisation).
#[inline(always)]
fn as_f64_pair<T: Lane>(x: T, y: T) -> Option<[f64; 2]> {
    let any = |v: &T| (v as &dyn std::any::Any).downcast_ref::<f64>().copied();
    Some([any(&x)?, any(&y)?])
}

/// An f64 pair as `[T; 2]` when `T` is f64 (only called then).
#[inline(always)]
fn from_f64_pair<T: Lane>(x: [f64; 2]) -> [T; 2] {
    let mut out = [T::zero(); 2];
    for (o, v) in out.iter_mut().zip(x) {
        if let Some(o) = (o as &mut dyn std::any::Any).downcast_mut::<f64>() {
            *o = v;
        }
    }
    out
}

/// A link's strips four at a time, as lanes: (s_k, weight(w_k)) for each strip of the group,
/// zeros in the lanes past its end, and how many strips the group has.
#[inline(always)]
fn strip_lanes<'a>(strips: &'a [(f64, f64)], weight: impl Fn(f64) -> f64 + 'a) -> impl Iterator<Item = (F64x4, F64x4, usize)> + 'a {
    strips.chunks(LANES).map(move |group| {
        let (mut s, mut w) = ([0.0; LANES], [0.0; LANES]);
        for (k, &(sk, wk)) in group.iter().enumerate() {
            s[k] = sk;
            w[k] = weight(wk);
        }
        (simba::simd::AutoSimd(s), simba::simd::AutoSimd(w), group.len())
    })
}

/// [`drag_sums_f64`] for the two entries across a cylinder on a frame axis ([`drag_on_axis`]).
#[inline(always)]
fn drag_sums_2_f64(b: [f64; 2], d: [f64; 2], strips: &[(f64, f64)], weight: impl Fn(f64) -> f64) -> ([f64; 2], [f64; 2]) {
    use simba::simd::{SimdComplexField, SimdValue};
    let (mut fs, mut ss) = ([0.0; 2], [0.0; 2]);
    let (b1, b2, d1, d2) = (F64x4::splat(b[0]), F64x4::splat(b[1]), F64x4::splat(d[0]), F64x4::splat(d[1]));
    for (s, w, len) in strip_lanes(strips, weight) {
        let (u1, u2) = (b1 + d1 * s, b2 + d2 * s);
        let speed = (u1 * u1 + u2 * u2).simd_sqrt();
        let g = w * speed;
        let (g1, g2) = (u1 * g, u2 * g);
        let (h1, h2) = (g1 * s, g2 * s);
        for k in 0..len {
            fs = [fs[0] + g1.extract(k), fs[1] + g2.extract(k)];
            ss = [ss[0] + h1.extract(k), ss[1] + h2.extract(k)];
        }
    }
    (fs, ss)
}

/// `a` where `cond`, else `b`, lane by lane (for one lane: `if cond { a } else { b }`).
#[inline(always)]
fn keep_where<T: Lane>(cond: T::SimdBool, a: Vector3<T>, b: Vector3<T>) -> Vector3<T> {
    if cond.all() {
        a
    } else if cond.none() {
        b
    } else {
        a.zip_map(&b, |x, y| x.select(cond, y))
    }
}

/// Whether a joint axis is exactly z (the modified-DH axis), whose zeros the kernel skips.
#[inline]
pub(crate) fn is_z(axis: &Vector3<f64>) -> bool {
    axis.x == 0.0 && axis.y == 0.0 && axis.z == 1.0
}

/// A joint's placement translation p by its zero entries (docs/model.md §7, sparse placements),
/// whose products the kernel skips. A modified-DH row has p = (a, −d sin α, d cos α): p = 0 for
/// a = d = 0, and p on one axis for most other rows of an arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Shift {
    /// p = 0.
    Zero,
    /// p = s e_k: only entry k is nonzero.
    Axis(u8, f64),
    /// Any other p.
    General,
}

impl Shift {
    /// The shift of placement translation `p`.
    pub(crate) fn of(p: &Vector3<f64>) -> Shift {
        match (0..3).filter(|&k| p[k] != 0.0).collect::<Vec<_>>()[..] {
            [] => Shift::Zero,
            [k] => Shift::Axis(k as u8, p[k]),
            _ => Shift::General,
        }
    }
}

/// base + p × x, p = s e_K, without the products by p's zeros: (p × x)_K = 0, (p × x)_{K+1} =
/// −s x_{K+2}, (p × x)_{K+2} = s x_{K+1} (indices mod 3). The same values as the full sum
/// (base + (0·x − s·x) is base − s·x); a zero may differ in sign.
#[inline(always)]
fn add_axis_cross<T: Lane, const K: usize>(s: f64, base: Vector3<T>, x: &Vector3<T>) -> Vector3<T> {
    let (k1, k2) = ((K + 1) % 3, (K + 2) % 3);
    let s: T = c(s);
    let mut out = base;
    out[k1] = base[k1] - s * x[k2];
    out[k2] = base[k2] + s * x[k1];
    out
}

/// The velocity and acceleration of a point at p on a body moving with (v, ω) and (a, α), eqs.
/// (2)–(3): (v + ω × p, a + α × p + ω × (ω × p)), without the products by p's zeros
/// ([`Shift`]; the same values, a zero may differ in sign).
#[inline(always)]
fn transport<T: Lane>(sh: Shift, p: &Vector3<f64>, v: &Vector3<T>, w: &Vector3<T>, a: &Vector3<T>, al: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    match sh {
        Shift::Zero => (*v, *a),
        Shift::Axis(0, s) => transport_axis::<T, 0>(s, v, w, a, al),
        Shift::Axis(1, s) => transport_axis::<T, 1>(s, v, w, a, al),
        Shift::Axis(_, s) => transport_axis::<T, 2>(s, v, w, a, al),
        Shift::General => {
            let p = c3::<T>(p);
            let wp = w.cx(&p);
            (v + wp, a + al.cx(&p) + w.cx(&wp))
        }
    }
}

/// [`transport`] for p = s e_K: (x × p)_K = 0, (x × p)_{K+1} = s x_{K+2}, (x × p)_{K+2} =
/// −s x_{K+1}; and ω × y for y = ω × p, whose entry K is 0, without the products by it.
#[inline(always)]
fn transport_axis<T: Lane, const K: usize>(s: f64, v: &Vector3<T>, w: &Vector3<T>, a: &Vector3<T>, al: &Vector3<T>) -> (Vector3<T>, Vector3<T>) {
    let (k1, k2) = ((K + 1) % 3, (K + 2) % 3);
    let s: T = c(s);
    // y = ω × p: y_K = 0, y_{K+1} = s ω_{K+2}, y_{K+2} = −s ω_{K+1}.
    let (y1, y2) = (s * w[k2], -(s * w[k1]));
    let mut vel = *v;
    vel[k1] = v[k1] + y1;
    vel[k2] = v[k2] + y2;
    // ω × y: entry K = ω_{K+1} y_{K+2} − ω_{K+2} y_{K+1}; K+1: −ω_K y_{K+2}; K+2: ω_K y_{K+1}.
    let mut acc = *a;
    acc[K] = a[K] + (w[k1] * y2 - w[k2] * y1);
    acc[k1] = (a[k1] + s * al[k2]) - w[K] * y2;
    acc[k2] = (a[k2] - s * al[k1]) + w[K] * y1;
    (vel, acc)
}

/// base + p × x for joint placement translation `p` with [`Shift`] `sh` (as [`add_axis_cross`]).
#[inline(always)]
fn add_p_cross<T: Lane>(sh: Shift, p: &Vector3<f64>, base: Vector3<T>, x: &Vector3<T>) -> Vector3<T> {
    match sh {
        Shift::Zero => base,
        Shift::Axis(0, s) => add_axis_cross::<T, 0>(s, base, x),
        Shift::Axis(1, s) => add_axis_cross::<T, 1>(s, base, x),
        Shift::Axis(_, s) => add_axis_cross::<T, 2>(s, base, x),
        Shift::General => base + c3::<T>(p).cx(x),
    }
}

/// Where joint i's rotation ^{i−1}R_i = P Rz(q) has its zeros (docs/model.md §7, sparse joint
/// rotations): `Some(z)` if the axis is z and the placement P is a signed permutation (every
/// entry exactly 0 or ±1, one ±1 per row and column; a modified-DH α of 0, ±90° or 180°). Then
/// row z of R is (0, 0, ±1) and the other rows are (±cos, ±sin, 0) or (±sin, ±cos, 0).
pub(crate) fn sparse_row(j: &crate::model::Joint) -> Option<u8> {
    let p = &j.placement_rotation;
    let nonzero = |r: usize, c: usize| p[(r, c)] != 0.0;
    let one_per_line = (0..3).all(|i| (0..3).filter(|&k| nonzero(i, k)).count() == 1 && (0..3).filter(|&k| nonzero(k, i)).count() == 1);
    if !is_z(&j.axis) || p.iter().any(|v| !(*v == 0.0 || v.abs() == 1.0)) || !one_per_line {
        return None;
    }
    (0..3u8).find(|&i| nonzero(i as usize, 2))
}

/// The two rows of a sparse rotation other than row Z, in order.
#[inline(always)]
const fn other_rows<const Z: usize>() -> (usize, usize) {
    match Z {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// R x for a rotation with [`sparse_row`] Z: [`mv`]'s products and sums without its products
/// by the zero entries, so the same values (a zero may differ in sign).
#[inline(always)]
fn rot_mv_z<T: Lane, const Z: usize>(r: &Matrix3<T>, x: &Vector3<T>) -> Vector3<T> {
    let row = |i: usize| if i == Z { r[(i, 2)] * x[2] } else { r[(i, 1)] * x[1] + r[(i, 0)] * x[0] };
    Vector3::new(row(0), row(1), row(2))
}

/// Rᵀ x for a rotation with [`sparse_row`] Z (as [`rot_mv_z`]).
#[inline(always)]
fn rot_tr_mv_z<T: Lane, const Z: usize>(r: &Matrix3<T>, x: &Vector3<T>) -> Vector3<T> {
    let (a, b) = other_rows::<Z>();
    Vector3::new(r[(a, 0)] * x[a] + r[(b, 0)] * x[b], r[(a, 1)] * x[a] + r[(b, 1)] * x[b], r[(Z, 2)] * x[Z])
}

/// R X Rᵀ for a rotation with [`sparse_row`] Z: `mm(mm(R, X), Rᵀ)` without the products by
/// zero entries (as [`rot_mv_z`]).
#[inline(always)]
fn rot_congruence_z<T: Lane, const Z: usize>(r: &Matrix3<T>, x: &Matrix3<T>) -> Matrix3<T> {
    let mut y = zeros::<T, 3, 3>();
    for k in 0..3 {
        for i in 0..3 {
            y[(i, k)] = if i == Z { r[(i, 2)] * x[(2, k)] } else { r[(i, 1)] * x[(1, k)] + r[(i, 0)] * x[(0, k)] };
        }
    }
    let mut out = zeros::<T, 3, 3>();
    for j in 0..3 {
        for i in 0..3 {
            out[(i, j)] = if j == Z { r[(j, 2)] * y[(i, 2)] } else { r[(j, 1)] * y[(i, 1)] + r[(j, 0)] * y[(i, 0)] };
        }
    }
    out
}

/// R x for joint rotation `r` with [`sparse_row`] `sp` (dense [`mv`] for `None`).
#[inline(always)]
fn rot_mv<T: Lane>(sp: Option<u8>, r: &Matrix3<T>, x: &Vector3<T>) -> Vector3<T> {
    match sp {
        Some(0) => rot_mv_z::<T, 0>(r, x),
        Some(1) => rot_mv_z::<T, 1>(r, x),
        Some(2) => rot_mv_z::<T, 2>(r, x),
        _ => mv(r, x),
    }
}

/// Rᵀ x for joint rotation `r` with [`sparse_row`] `sp` (nalgebra's `tr_mul` for `None`).
#[inline(always)]
fn rot_tr_mv<T: Lane>(sp: Option<u8>, r: &Matrix3<T>, x: &Vector3<T>) -> Vector3<T> {
    match sp {
        Some(0) => rot_tr_mv_z::<T, 0>(r, x),
        Some(1) => rot_tr_mv_z::<T, 1>(r, x),
        Some(2) => rot_tr_mv_z::<T, 2>(r, x),
        _ => tr_mv(r, x),
    }
}

/// Rᵀ x with the operations of nalgebra's `tr_mul` for 3 × 3 (each entry a column's dot
/// product, (a₀b₀ + a₁b₁) + a₂b₂): the same bits, always inlined (left as a call for packs of
/// eight: docs/performance.md, 25 Dec, second session).
#[inline(always)]
fn tr_mv<T: Lane>(r: &Matrix3<T>, x: &Vector3<T>) -> Vector3<T> {
    let d = |j: usize| r[(0, j)] * x[0] + r[(1, j)] * x[1] + r[(2, j)] * x[2];
    Vector3::new(d(0), d(1), d(2))
}

/// a × b with the operations of nalgebra's `cross` for 3-vectors (the same bits), always
/// inlined: nalgebra's was left as a call for packs of eight, its products calls too
/// (docs/performance.md, 25 Dec, second session).
pub(crate) trait Cross<T> {
    /// a × b.
    fn cx(&self, b: &Vector3<T>) -> Vector3<T>;
}

impl<T: Lane> Cross<T> for Vector3<T> {
    #[inline(always)]
    fn cx(&self, b: &Vector3<T>) -> Vector3<T> {
        let (a, b) = (self, b);
        Vector3::new(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    }
}

/// R X Rᵀ for joint rotation `r` with [`sparse_row`] `sp` (`mm(mm(R, X), Rᵀ)` for `None`).
#[inline(always)]
fn rot_congruence<T: Lane>(sp: Option<u8>, r: &Matrix3<T>, x: &Matrix3<T>) -> Matrix3<T> {
    match sp {
        Some(0) => rot_congruence_z::<T, 0>(r, x),
        Some(1) => rot_congruence_z::<T, 1>(r, x),
        Some(2) => rot_congruence_z::<T, 2>(r, x),
        _ => mm(&mm(r, x), &r.transpose()),
    }
}

/// ^{i−1}R_i for every joint into `ws.rotation`.
#[inline(always)]
pub fn joint_rotations<T: Lane>(model: &Model, ws: &mut Workspace<T>, q: &[T]) {
    let mut sc = [(0.0, 0.0); crate::model::MAX_DOF];
    let packed = sin_cos_one_env(&q[..model.dof()], &mut sc);
    for (i, j) in model.joints.iter().enumerate() {
        let p = c33::<T>(&j.placement_rotation);
        let (s, co) = if packed { (f64_as::<T>(sc[i].0), f64_as::<T>(sc[i].1)) } else { sin_cos(q[i]) };
        ws.rotation[i] = if model.z_axes[i] {
            // P·Rz(q) by columns, the zero and unit entries of Rz skipped: the same sums as the
            // full product, bit for bit.
            let (c0, c1) = (p.column(0), p.column(1));
            Matrix3::from_columns(&[c0 * co + c1 * s, c1 * co - c0 * s, column(&p, 2)])
        } else {
            mm(&p, &axis_rotation_of(&j.axis, s, co))
        };
    }
}

/// For one f64 env (`T` = f64): sin q_i and cos q_i of every joint into `out`, four joints to a
/// pack of lanes (lane l of pack p is joint 4p + l; a last pack's spare lanes repeat its first
/// joint). [`sin_cos`] is the same operations for one value and for each lane, so each is the
/// joint's own bit for bit; six joints take two packs' instructions instead of six values'
/// (docs/performance.md, 24 Dec, fourth session). Returns false, writing nothing, for any other
/// scalar.
#[inline(always)]
fn sin_cos_one_env<T: Lane>(q: &[T], out: &mut [(f64, f64)]) -> bool {
    let Some(q) = crate::scalar::as_f64s(q) else {
        return false;
    };
    let n = q.len();
    for p in 0..n.div_ceil(LANES) {
        let j = |l: usize| crate::scalar::item_of_lane(n, p, l);
        let (s, co) = sin_cos(F64x4::from([q[j(0)], q[j(1)], q[j(2)], q[j(3)]]));
        for l in 0..LANES.min(n - LANES * p) {
            out[LANES * p + l] = (s.0[l], co.0[l]);
        }
    }
    true
}

/// The recursive Newton–Euler pass with hydrodynamics, eqs. (1)–(13), (18)–(24), (33), for any
/// effect selection: τ = M(q)q̈ + n(q, q̇) (+ τ_f(q̇, K) if friction is on) into `tau`. With
/// `pass.separate`, `parts` receives [rigid body, buoyancy, drag, added mass, rotor, friction]
/// per joint (they sum to `tau`). q, v, a, tau: length dof; sizes are the caller's duty.
///
/// Always inlined: into the step of a pack compiled for wider registers, and into every caller,
/// since with its two variants (still water folded or not) it was otherwise left as a call, the
/// pass options then unknown to it, and the dry pass took 8 % more instructions (measured;
/// `step_parts`, `dynamics::rnea dry`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn rnea_into<T: Lane, V: Varying<T> + ?Sized>(
    pv: &V,
    ws: &mut Workspace<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    temperature: T,
    pass: Pass,
    tau: &mut [T],
    parts: Option<&mut [[T; 6]]>,
) {
    // Still water, every effect summed: the rigid part of the added mass rides on the rigid body
    // ([`FoldedBody`]). The two variants are compiled apart, so neither tests the other's case.
    // Kept apart or not is a constant of each variant too, so that a pass's one slot of loads
    // lives in registers: with the slot chosen at run time the four slots of force and moment
    // were arrays on the stack, zeroed for every link (docs/performance.md, 24 Dec, fifth
    // session).
    if pass.separate {
        rnea_variant::<T, V, false, true>(pv, ws, q, v, a, temperature, pass, tau, parts)
    } else if pass.effects.added_mass && pv.still_water() {
        rnea_variant::<T, V, true, false>(pv, ws, q, v, a, temperature, pass, tau, parts)
    } else {
        rnea_variant::<T, V, false, false>(pv, ws, q, v, a, temperature, pass, tau, parts)
    }
}

/// [`rnea_into`] with the folded added mass (`FOLD`, still water only) or without, the effects
/// kept apart (`SEP`, `pass.separate`) or summed.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rnea_variant<T: Lane, V: Varying<T> + ?Sized, const FOLD: bool, const SEP: bool>(
    pv: &V,
    ws: &mut Workspace<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    temperature: T,
    pass: Pass,
    tau: &mut [T],
    mut parts: Option<&mut [[T; 6]]>,
) {
    let model = pv.model();
    let n = model.dof();
    let eff = pass.effects;
    debug_assert_eq!(SEP, pass.separate);
    let slot = |e: usize| if SEP { e } else { RIGID };
    let slots = if SEP { 4 } else { 1 };
    // Friction, eq. (14), first for one f64 env: its joints four to a pack (`friction_one_env`).
    let mut friction = [0.0; crate::model::MAX_DOF];
    let packed = eff.friction && friction_one_env::<T, V, false>(pv, v, temperature, &mut friction[..n], &mut []);
    joint_rotations(model, ws, q);
    // Forward recursion, eqs. (1)–(4): velocities and true accelerations of each frame; gravity
    // and current are carried into each link frame alongside.
    let z3: Vector3<T> = zeros();
    let (mut w_p, mut v_p, mut al_p, mut a_p) = (z3, z3, z3, z3);
    // In still water the current's transport and subtraction are skipped (it is zero).
    let fold = FOLD;
    let still = FOLD || pv.still_water();
    let (mut g_local, mut vc) = (c3::<T>(&model.gravity), pv.current());
    for i in 0..n {
        let j = &model.joints[i];
        // ^{i−1}R_iᵀ x as Rᵀx (tr_mul: the same sums as transpose() * x, bit for bit, without
        // the transposed copy or gemv's α·, β· products — which cost for dual numbers).
        let r = &ws.rotation[i];
        let sp = model.sparse_rows[i];
        let axis = c3::<T>(&j.axis);
        let w_in = rot_tr_mv(sp, r, &w_p);
        // The parent's velocity and acceleration at this frame's origin p (not yet rotated).
        let (v_at, a_at) = transport(model.shifts[i], &j.placement_translation, &v_p, &w_p, &a_p, &al_p);
        let vel = rot_tr_mv(sp, r, &v_at);
        let (w, al) = if model.z_axes[i] {
            // Axis z: w_in + z q̇, w_in × (z q̇) = (w_y q̇, −w_x q̇, 0) and + z q̈ without their
            // products by zero (the same values; a zero may differ in sign).
            let (mut w, mut al) = (w_in, rot_tr_mv(sp, r, &al_p));
            w.z += v[i];
            al.x += w_in.y * v[i];
            al.y += -(w_in.x * v[i]);
            al.z += a[i];
            (w, al)
        } else {
            let wq = axis * v[i];
            (w_in + wq, rot_tr_mv(sp, r, &al_p) + w_in.cx(&wq) + axis * a[i])
        };
        let acc = rot_tr_mv(sp, r, &a_at);
        g_local = rot_tr_mv(sp, r, &g_local);
        if !still {
            vc = rot_tr_mv(sp, r, &vc);
        }
        (w_p, v_p, al_p, a_p) = (w, vel, al, acc);
        // Loads the joints must supply for link i, eqs. (5)–(8), (18)–(24).
        let l = &model.links[i];
        let com = c3::<T>(&l.com);
        let mass: T = pv.mass(i);
        let mut f = [z3; 4];
        let mut m = [z3; 4];
        // Rigid body about the frame origin (mass M, first moment h = M c, I_O), eqs. (7)–(8)
        // moved from the COM to the origin; in still water with the rigid part of the added mass
        // folded in ([`FoldedBody`]).
        let kappa = if fold {
            let (body_m, body_h, body_i, kappa) = pv.folded_body(i);
            f[RIGID] = acc * body_m + al.cx(&body_h) + w.cx(&w.cx(&body_h));
            m[RIGID] = mv(&body_i, &al) + w.cx(&mv(&body_i, &w)) + body_h.cx(&acc);
            kappa
        } else {
            let io = pv.inertia_origin(i);
            f[RIGID] = (acc + al.cx(&com) + w.cx(&w.cx(&com))) * mass;
            m[RIGID] = mv(&io, &al) + w.cx(&mv(&io, &w)) + com.cx(&acc) * mass;
            T::zero()
        };
        if pass.gravity {
            // Weight m g at the COM, eq. (6) without the base-acceleration trick (docs/model.md §5).
            let weight = g_local * mass;
            f[RIGID] -= weight;
            m[RIGID] -= com.cx(&weight);
            if eff.buoyancy {
                // Buoyancy −(ρ_w/ρ_arm) m g at the COM, eq. (19).
                let lift = -weight * c::<T>(model.water_density / l.density);
                f[slot(BUOY)] -= lift;
                m[slot(BUOY)] -= com.cx(&lift);
            }
        }
        if let Some(cyl) = &l.cylinder {
            if let (true, Some((k, t))) = (eff.drag, model.axial_cylinders[i]) {
                // As below, for a cylinder along a frame axis with its start on the axis.
                let (df, dm) = (&mut f[slot(DRAG)], &mut m[slot(DRAG)]);
                match k {
                    0 => drag_on_axis::<T, V, 0>(pv, i, t, &vel, &w, still, &vc, df, dm),
                    1 => drag_on_axis::<T, V, 1>(pv, i, t, &vel, &w, still, &vc, df, dm),
                    _ => drag_on_axis::<T, V, 2>(pv, i, t, &vel, &w, still, &vc, df, dm),
                }
            } else if eff.drag {
                // Morison drag per strip, docs/model.md §6: the joint supplies +½ρ C_D D |P v_k| P v_k w_k.
                // Along the axis (r_k = p₀ + s_k u) the strip velocity is affine, v_k = b + s_k d, so
                // P v_k = P b + s_k P d, and the moment Σ r_k × f_k = p₀ × Σ f_k + u × Σ s_k f_k.
                let cax = c3::<T>(&cyl.axis);
                let p0 = c3::<T>(&cyl.start);
                let b = if still { vel + w.cx(&p0) } else { vel + w.cx(&p0) - vc };
                let d = w.cx(&cax);
                let (pb, pd) = (b - cax * cax.dot(&b), d - cax * cax.dot(&d));
                let (mut fsum, mut ssum) = (z3, z3);
                let strips = &model.axial_strips[i];
                if let (Some(pb), Some(pd)) = (as_f64(&pb), as_f64(&pd)) {
                    // One env: four strips per instruction, the same bits ([`drag_sums_f64`]).
                    let (fs, ss) = drag_sums_f64(pb, pd, strips, |wk| drag_weight_of(model, i, wk));
                    (fsum, ssum) = (from_f64(fs), from_f64(ss));
                } else {
                    for &(s, wk) in strips {
                        let s: T = c(s);
                        let u = pb + pd * s;
                        let speed = u.norm();
                        if crate::scalar::is_f64_or_pack::<T>() {
                            // At rest (|u| = 0) the strip adds ±0, which leaves a sum's bits as they
                            // were (a sum of finite terms starting at +0 is never −0): no skip.
                            let fk = u * (pv.drag_weight(i, wk) * speed);
                            fsum += fk;
                            ssum += fk * s;
                            continue;
                        }
                        // |u| u is C¹ with zero derivative at u = 0 (where √ is not): skip the strip
                        // (lane by lane: the sums of a lane at rest are kept as they were).
                        let moving = speed.simd_gt(T::zero());
                        if moving.any() {
                            let fk = u * (pv.drag_weight(i, wk) * speed);
                            fsum = keep_where(moving, fsum + fk, fsum);
                            ssum = keep_where(moving, ssum + fk * s, ssum);
                        }
                    }
                }
                f[slot(DRAG)] += fsum;
                m[slot(DRAG)] += p0.cx(&fsum) + cax.cx(&ssum);
            }
            if fold {
                // The rank-one rest of the added mass, −Σκ g gᵀ ([`FoldedBody`]), in the Kirchhoff
                // impulse form Λ ν̇ + ν ×* (Λ ν), docs/model.md §6 (ν_r = ν in still water):
                // −Σκ [(gᵀν̇) g + (gᵀν) ν ×* g], with ν ×* g = (ω × u, ω × (p₀ × u) + v × u).
                let fb = &model.folded[i];
                if let Some(k) = fb.unit_axis {
                    // The axis as a constant of each variant: indexed at run time, the link's
                    // force and moment could not stay in registers.
                    let (fr, mr) = (&mut f[RIGID], &mut m[RIGID]);
                    match k {
                        0 => rank_one_on_axis::<T, 0>(kappa, &vel, &acc, &w, fr, mr),
                        1 => rank_one_on_axis::<T, 1>(kappa, &vel, &acc, &w, fr, mr),
                        _ => rank_one_on_axis::<T, 2>(kappa, &vel, &acc, &w, fr, mr),
                    }
                } else {
                    let (u, gm) = (c3::<T>(&fb.axis), c3::<T>(&fb.axis_moment));
                    let dv = acc - w.cx(&vel);
                    let s_v = u.dot(&vel) + gm.dot(&w);
                    let s_a = u.dot(&dv) + gm.dot(&al);
                    let (ka, kv) = (-(kappa * s_a), -(kappa * s_v));
                    f[RIGID] += u * ka + w.cx(&u) * kv;
                    m[RIGID] += gm * ka + (w.cx(&gm) + vel.cx(&u)) * kv;
                }
            } else if eff.added_mass {
                // Added mass, Kirchhoff impulse form: Λ ν̇_r + ν_r ×* (Λ ν_r), docs/model.md §6.
                let lam = pv.added_mass_inertia(i);
                let vr = vel - vc;
                let nu = Vector6::new(vr.x, vr.y, vr.z, w.x, w.y, w.z);
                let dv = acc - w.cx(&vr);
                let dnu = Vector6::new(dv.x, dv.y, dv.z, al.x, al.y, al.z);
                let h = mv(&lam, &nu);
                let hl = Vector3::new(h[0], h[1], h[2]);
                let ha = Vector3::new(h[3], h[4], h[5]);
                let fa = mv(&lam, &dnu);
                f[slot(ADDED)] += Vector3::new(fa[0], fa[1], fa[2]) + w.cx(&hl);
                m[slot(ADDED)] += Vector3::new(fa[3], fa[4], fa[5]) + w.cx(&ha) + vr.cx(&hl);
            }
        }
        // Only the slots in use (one unless the effects are kept apart), entry by entry: four
        // slots of a pack as `copy_from_slice` were a memcpy call each. The one slot is stored
        // apart on purpose: the same loop for both passes (slots = 1) compiled the breakdown's
        // pack to 5 124 instructions per row against 3 846 (docs/performance.md, 23 Dec).
        if SEP {
            for e in 0..slots {
                ws.force[i][e] = f[e];
                ws.moment[i][e] = m[e];
            }
        } else {
            ws.force[i][RIGID] = f[RIGID];
            ws.moment[i][RIGID] = m[RIGID];
        }
    }
    // Backward recursion, eqs. (9)–(11): forces to the parent, torque = axis · moment.
    for i in (0..n.saturating_sub(1)).rev() {
        let r = ws.rotation[i + 1];
        let sp = model.sparse_rows[i + 1];
        let (sh, p) = (model.shifts[i + 1], &model.joints[i + 1].placement_translation);
        for e in 0..slots {
            let fc = rot_mv(sp, &r, &ws.force[i + 1][e]);
            let mc = add_p_cross(sh, p, rot_mv(sp, &r, &ws.moment[i + 1][e]), &fc);
            ws.force[i][e] += fc;
            ws.moment[i][e] += mc;
        }
    }
    for i in 0..n {
        let j = &model.joints[i];
        let axis = c3::<T>(&j.axis);
        // Rotor inertia diag(I_motor) q̈, eqs. (13), (33); friction, eq. (14).
        let rotor = c::<T>(j.armature) * a[i];
        let fric = if !eff.friction {
            T::zero()
        } else if packed {
            f64_as::<T>(friction[i])
        } else {
            j.friction.torque_with(pv.friction_levels(i), v[i], temperature)
        };
        let z = model.z_axes[i];
        // The moment's component along the axis. In packs by [`along`], always inlined: as this
        // closure it was left as a call, compiled without the AVX2 features of the pack functions.
        // The closure stays for the other scalars: for one f64 it compiled to about 100
        // instructions fewer per step than `along` (docs/performance.md, 23 Dec).
        let tq = |e: usize| if crate::scalar::is_pack::<T>() { along(z, &axis, &ws.moment[i][e]) } else if z { ws.moment[i][e].z } else { axis.dot(&ws.moment[i][e]) };
        if SEP {
            let (rb, bu, dr, ad) = (tq(RIGID), tq(BUOY), tq(DRAG), tq(ADDED));
            if let Some(p) = parts.as_deref_mut() {
                p[i] = [rb, bu, dr, ad, rotor, fric];
            }
            tau[i] = rb + bu + dr + ad + rotor + fric;
        } else {
            tau[i] = tq(RIGID) + rotor + fric;
        }
    }
}

/// The rank-one rest of the folded added mass ([`FoldedBody`]) for a cylinder along e_K through
/// the origin (u = e_K, p₀ × u = 0): gᵀν = v_K, gᵀν̇ = a_K − (ω × v)_K and ν ×* g =
/// (ω × e_K, v × e_K), so −Σκ [(gᵀν̇) g + (gᵀν) ν ×* g] adds to the link's force `f` and
/// moment `m` (docs/model.md §6).
#[inline(always)]
fn rank_one_on_axis<T: Lane, const K: usize>(kappa: T, vel: &Vector3<T>, acc: &Vector3<T>, w: &Vector3<T>, f: &mut Vector3<T>, m: &mut Vector3<T>) {
    let (k1, k2) = ((K + 1) % 3, (K + 2) % 3);
    let s_v = vel[K];
    let s_a = acc[K] - (w[k1] * vel[k2] - w[k2] * vel[k1]);
    let (ka, kv) = (-(kappa * s_a), -(kappa * s_v));
    // x × e_K has x_{k2} at k1 and −x_{k1} at k2.
    f[K] += ka;
    f[k1] += w[k2] * kv;
    f[k2] += -(w[k1] * kv);
    m[k1] += vel[k2] * kv;
    m[k2] += -(vel[k1] * kv);
}

/// The component of a moment along a joint's axis: its z entry for the z axis, axis · m otherwise.
#[inline(always)]
fn along<T: Lane>(z: bool, axis: &Vector3<T>, m: &Vector3<T>) -> T {
    if z {
        m.z
    } else {
        axis.dot(m)
    }
}

/// [p]× m, column by column as cross products (the zero entries of [p]× skipped: the same
/// sums as the full product, bit for bit).
#[inline(always)]
fn skew_mul<T: Lane>(p: &Vector3<T>, m: &Matrix3<T>) -> Matrix3<T> {
    let (a, b, cc) = (p.cx(&column(m, 0)), p.cx(&column(m, 1)), p.cx(&column(m, 2)));
    Matrix3::from_columns(&[a, b, cc])
}

/// m [p]×, column by column (the zero entries of [p]× skipped).
#[inline(always)]
fn mul_skew<T: Lane>(m: &Matrix3<T>, p: &Vector3<T>) -> Matrix3<T> {
    let (c0, c1, c2) = (m.column(0), m.column(1), m.column(2));
    Matrix3::from_columns(&[c1 * p.z - c2 * p.y, c2 * p.x - c0 * p.z, c0 * p.y - c1 * p.x])
}

/// Congruence X_iᵀ I X_i: a (linear, angular) spatial inertia of frame i expressed in its
/// parent frame, with ^{i−1}R_i = r and the origin of i at p in the parent (its [`Shift`] `sh`);
/// added to `parent`. With X_r = R X Rᵀ for each block and P = [p]×: A' = A_r, B' = B_r − A_r P,
/// C' = C_r + P B_r − (P A_r + B_rᵀ) P.
#[inline(always)]
fn add_inertia_to_parent<T: Lane>(child: &Composite<T>, sp: Option<u8>, r: &Matrix3<T>, sh: Shift, p: &Vector3<f64>, parent: &mut Composite<T>) {
    let a = rot_congruence(sp, r, &child.a);
    let b = rot_congruence(sp, r, &child.b);
    let cc = rot_congruence(sp, r, &child.c);
    acc(&mut parent.a, &a);
    match sh {
        Shift::Zero => {
            acc(&mut parent.b, &b);
            acc(&mut parent.c, &cc);
        }
        Shift::Axis(0, s) => shift_axis::<T, 0>(s, &a, &b, &cc, parent),
        Shift::Axis(1, s) => shift_axis::<T, 1>(s, &a, &b, &cc, parent),
        Shift::Axis(_, s) => shift_axis::<T, 2>(s, &a, &b, &cc, parent),
        Shift::General => {
            let p = c3::<T>(p);
            let pa_bt = skew_mul(&p, &a) + b.transpose();
            acc(&mut parent.b, &(b - mul_skew(&a, &p)));
            acc(&mut parent.c, &(cc + skew_mul(&p, &b) - mul_skew(&pa_bt, &p)));
        }
    }
}

/// The B and C updates of [`add_inertia_to_parent`] for p = s e_K, without the products by p's
/// zeros: (P X)'s row K is 0, its row K+1 is −s X(K+2, ·) and its row K+2 is s X(K+1, ·); (X P)'s
/// column K is 0, its column K+1 is s X(·, K+2) and its column K+2 is −s X(·, K+1). The same
/// values as the full products, summed in the same order (a zero may differ in sign).
#[inline(always)]
fn shift_axis<T: Lane, const K: usize>(s: f64, a: &Matrix3<T>, b: &Matrix3<T>, cc: &Matrix3<T>, parent: &mut Composite<T>) {
    let (k1, k2) = ((K + 1) % 3, (K + 2) % 3);
    let s: T = c(s);
    // X = P A' + B'ᵀ.
    let mut x = b.transpose();
    for col in 0..3 {
        x[(k1, col)] = x[(k1, col)] - s * a[(k2, col)];
        x[(k2, col)] = x[(k2, col)] + s * a[(k1, col)];
    }
    // B' − A' P.
    for row in 0..3 {
        parent.b[(row, K)] += b[(row, K)];
        parent.b[(row, k1)] += b[(row, k1)] - s * a[(row, k2)];
        parent.b[(row, k2)] += b[(row, k2)] + s * a[(row, k1)];
    }
    // (C' + P B') − X P.
    for col in 0..3 {
        for row in 0..3 {
            let mut t = cc[(row, col)];
            if row == k1 {
                t = t - s * b[(k2, col)];
            } else if row == k2 {
                t = t + s * b[(k1, col)];
            }
            if col == k1 {
                t = t - s * x[(row, k2)];
            } else if col == k2 {
                t = t + s * x[(row, k1)];
            }
            parent.c[(row, col)] += t;
        }
    }
}

/// Composite-rigid-body algorithm after [`joint_rotations`] (uses `ws.rotation`): the mass
/// matrix M_RB(q) + M_A(q) + diag(I_motor) (kg·m²) into `mass`, column-major dof × dof.
pub fn crba_into<T: Lane, V: Varying<T> + ?Sized>(pv: &V, ws: &mut Workspace<T>, mass: &mut [T]) {
    crba_body(pv, ws, mass)
}

/// [`crba_into`], always inlined (into the step of a pack compiled for wider registers).
#[inline(always)]
pub(crate) fn crba_body<T: Lane, V: Varying<T> + ?Sized>(pv: &V, ws: &mut Workspace<T>, mass: &mut [T]) {
    let model = pv.model();
    let n = model.dof();
    // The composite inertia of links i..n in frame i, from the tip (a serial chain: link i's
    // parent is i − 1); of each only F_i = I^c_i S_i is kept, for the columns. For one f64 the
    // composite is carried in registers. A pack's 27 lanes of it spill, so there it is kept in the
    // workspace: carried, the mass-matrix pack took 40 % longer; kept, the single step took
    // 10–20 % longer (docs/performance.md, 23 Dec, evening). The same operations either way.
    // F_i for axis z is column 2: mv without its products by zero.
    // A function, always inlined: as a closure it was left as a call in the packs' AVX2 build.
    #[inline(always)]
    fn keep<T: Lane>(model: &Model, i: usize, run: &Composite<T>, out: &mut (Vector3<T>, Vector3<T>)) {
        *out = if model.z_axes[i] {
            (column(&run.b, 2), column(&run.c, 2))
        } else {
            let axis = c3::<T>(&model.joints[i].axis);
            (mv(&run.b, &axis), mv(&run.c, &axis))
        };
    }
    if crate::scalar::is_f64::<T>() {
        let mut run = Composite::of(&pv.crba_inertia(n - 1));
        for i in (0..n).rev() {
            keep(model, i, &run, &mut ws.column[i]);
            if i > 0 {
                let mut parent = Composite::of(&pv.crba_inertia(i - 1));
                add_inertia_to_parent(&run, model.sparse_rows[i], &ws.rotation[i], model.shifts[i], &model.joints[i].placement_translation, &mut parent);
                run = parent;
            }
        }
    } else {
        for i in 0..n {
            ws.composite[i] = Composite::of(&pv.crba_inertia(i));
        }
        for i in (0..n).rev() {
            // Link i's composite borrowed beside its parent's: copied out, it was a memcpy of
            // 27 lanes per link.
            let (parents, from_i) = ws.composite.split_at_mut(i);
            let run = &from_i[0];
            keep(model, i, run, &mut ws.column[i]);
            if let Some(parent) = parents.last_mut() {
                add_inertia_to_parent(run, model.sparse_rows[i], &ws.rotation[i], model.shifts[i], &model.joints[i].placement_translation, parent);
            }
        }
    }
    for i in 0..n {
        // For axis z, entry z: dot without its products by zero.
        let dot = |k: usize, m: &Vector3<T>| if model.z_axes[k] { m.z } else { c3::<T>(&model.joints[k].axis).dot(m) };
        let (mut f, mut m) = ws.column[i];
        // Rotor inertia on the diagonal, eqs. (13), (33).
        mass[i + i * n] = dot(i, &m) + c::<T>(model.joints[i].armature);
        for j in (1..=i).rev() {
            let (r, sp) = (&ws.rotation[j], model.sparse_rows[j]);
            let fp = rot_mv(sp, r, &f);
            m = add_p_cross(model.shifts[j], &model.joints[j].placement_translation, rot_mv(sp, r, &m), &fp);
            f = fp;
            let mji = dot(j - 1, &m);
            mass[(j - 1) + i * n] = mji;
            mass[i + (j - 1) * n] = mji;
        }
    }
}

/// Solve (M + diag(extra)) x = rhs in place for a symmetric positive definite M by the
/// square-root-free Cholesky factorisation M = L D Lᵀ (L unit lower triangular, D diagonal;
/// only the lower triangle of M is read), written out for the fixed size: no allocation, no
/// square root, one division per pivot (the rest are products by its reciprocal). Fails with
/// `NotPositiveDefinite` if a pivot d_j is not positive (or not a number): M is positive
/// definite exactly when every pivot is.
#[inline]
pub fn spd_solve<T: Real, const N: usize>(mass: &SMatrix<T, N, N>, extra: Option<&SVector<T, N>>, rhs: &mut SVector<T, N>) -> Result<()> {
    if spd_solve_lanes(mass, extra, rhs) {
        return Err(Error::NotPositiveDefinite { what: "mass matrix".into() });
    }
    Ok(())
}

/// [`spd_solve`] lane by lane: returns the mask of the lanes whose matrix is not positive
/// definite; their `rhs` is left as it was, as `spd_solve` leaves it on failure. The other lanes
/// are solved exactly as `spd_solve` solves them alone.
#[inline(always)]
pub fn spd_solve_lanes<T: Lane, const N: usize>(mass: &SMatrix<T, N, N>, extra: Option<&SVector<T, N>>, rhs: &mut SVector<T, N>) -> T::SimdBool {
    let mut l = *mass;
    spd_solve_lanes_in_place(&mut l, extra, rhs)
}

/// [`spd_solve_lanes`] overwriting `l` (M on entry) with its factors, for a caller that no
/// longer needs M: the same operations without the copy of M.
#[inline(always)]
pub fn spd_solve_lanes_in_place<T: Lane, const N: usize>(l: &mut SMatrix<T, N, N>, extra: Option<&SVector<T, N>>, rhs: &mut SVector<T, N>) -> T::SimdBool {
    // Below the diagonal: W_ij = L_ij d_j; above it, transposed: L_ij at (j, i).
    if let Some(d) = extra {
        for i in 0..N {
            l[(i, i)] += d[i];
        }
    }
    let mut inv_d = zeros::<T, N, 1>();
    let mut failed = T::zero().simd_ne(T::zero());
    for j in 0..N {
        // Column j from row j down: A_ij − Σ_{k<j} W_ik L_jk, the terms subtracted in order of k.
        for k in 0..j {
            let ljk = l[(k, j)];
            for i in j..N {
                l[(i, j)] = -ljk * l[(i, k)] + l[(i, j)];
            }
        }
        let d = l[(j, j)];
        // Not positive, or not a number.
        failed = failed | !d.simd_gt(T::zero());
        if failed.all() {
            return failed;
        }
        let inv = T::one() / d;
        inv_d[j] = inv;
        for i in j + 1..N {
            l[(j, i)] = l[(i, j)] * inv;
        }
    }
    // The failed lanes' right-hand side, kept (copied only when some lane failed).
    let original = if failed.any() { Some(*rhs) } else { None };
    // L y = b, by columns.
    for i in 0..N {
        let yi = rhs[i];
        for r in i + 1..N {
            rhs[r] = -yi * l[(i, r)] + rhs[r];
        }
    }
    // D z = y, then Lᵀ x = z, row i by the sum over L's column i below the diagonal.
    for i in (0..N).rev() {
        let mut x = rhs[i] * inv_d[i];
        for k in i + 1..N {
            x = -l[(i, k)] * rhs[k] + x;
        }
        rhs[i] = x;
    }
    if let Some(original) = original {
        for i in 0..N {
            rhs[i] = original[i].select(failed, rhs[i]);
        }
    }
    failed
}

/// What [`semi_implicit`] produces besides the new state.
#[derive(Debug, Clone, Copy)]
pub struct StepOut<T: Lane, const N: usize> {
    /// q_{k+1} (rad).
    pub q: SVector<T, N>,
    /// q̇_{k+1} (rad/s).
    pub qd: SVector<T, N>,
    /// Friction actually applied, τ_f(q̇_k) + ∂τ_f/∂q̇ · Δq̇ (N·m).
    pub friction: SVector<T, N>,
    /// Δq̇/h (rad/s²).
    pub qdd: SVector<T, N>,
    /// n(q_k, q̇_k) without friction (N·m): the bias of the step.
    pub bias: SVector<T, N>,
    /// M(q_k) (kg·m²).
    pub mass: SMatrix<T, N, N>,
}

impl<T: Lane, const N: usize> Default for StepOut<T, N> {
    fn default() -> Self {
        StepOut {
            q: zeros(),
            qd: zeros(),
            friction: zeros(),
            qdd: zeros(),
            bias: zeros(),
            mass: zeros(),
        }
    }
}

/// One semi-implicit step of docs/model.md §7 at h = model.dt, for any scalar:
/// (M + h·diag(∂τ_f/∂q̇)) Δq̇ = h(u − n(q, q̇) − τ_f(q̇_k, K)); q̇_{k+1} = q̇_k + Δq̇;
/// q_{k+1} = q_k + h q̇_{k+1}. `u` is the applied torque (clipped command plus disturbance).
/// Errors: `NotPositiveDefinite` (the state is still updated, from the unsolved right-hand side).
pub fn semi_implicit<T: Real, const N: usize>(
    model: &Model,
    ws: &mut Workspace<T>,
    q: &SVector<T, N>,
    qd: &SVector<T, N>,
    u: &SVector<T, N>,
    kelvin: T,
    out: &mut StepOut<T, N>,
) -> Result<()> {
    if semi_implicit_lanes(model, ws, q, qd, u, kelvin, out) {
        return Err(Error::NotPositiveDefinite { what: "mass matrix".into() });
    }
    Ok(())
}

/// [`semi_implicit`] for a pack of lanes (one env each, all on `model`): returns the mask of the
/// lanes whose matrix was not positive definite. Every lane equals [`semi_implicit`] on its own
/// bit for bit (the lanes never mix).
pub fn semi_implicit_lanes<T: Lane, const N: usize>(
    model: &Model,
    ws: &mut Workspace<T>,
    q: &SVector<T, N>,
    qd: &SVector<T, N>,
    u: &SVector<T, N>,
    kelvin: T,
    out: &mut StepOut<T, N>,
) -> T::SimdBool {
    semi_implicit_body::<T, N, false, Model>(model, ws, q, qd, u, kelvin, out)
}

/// [`semi_implicit_lanes`] with the passes called (`FLAT = false`) or inlined into one body
/// (`FLAT = true`: for a caller compiled with `#[target_feature]`, so that the whole step uses
/// its registers). The same operations either way.
#[inline(always)]
pub fn semi_implicit_body<T: Lane, const N: usize, const FLAT: bool, V: Varying<T> + ?Sized>(
    pv: &V,
    ws: &mut Workspace<T>,
    q: &SVector<T, N>,
    qd: &SVector<T, N>,
    u: &SVector<T, N>,
    kelvin: T,
    out: &mut StepOut<T, N>,
) -> T::SimdBool {
    let model = pv.model();
    let h: T = c(model.dt);
    let no_friction = Effects { friction: false, ..model.effects };
    let zero = zeros::<T, N, 1>();
    // n(q, q̇): Coriolis, net weight, drag, added-mass velocity terms (friction apart).
    let pass = Pass { effects: no_friction, gravity: true, separate: false };
    // The friction law first: it reads only q̇ and K, so its long chains (pow, tanh) overlap
    // the passes below. `slope` is ∂τ_f/∂q̇, `damping` h ∂τ_f/∂q̇ on the diagonal of the solve.
    let mut slope = zeros::<T, N, 1>();
    let mut damping = zeros::<T, N, 1>();
    // For one f64 env its joints four to a pack ([`friction_one_env`]), the same values.
    let (mut tf1, mut s1) = ([0.0; N], [0.0; N]);
    let packed = model.effects.friction && friction_one_env::<T, V, true>(pv, qd.as_slice(), kelvin, &mut tf1, &mut s1);
    for i in 0..N {
        let (tf, s) = if !model.effects.friction {
            (T::zero(), T::zero())
        } else if packed {
            (f64_as::<T>(tf1[i]), f64_as::<T>(s1[i]))
        } else {
            model.joints[i].friction.torque_and_slope_with(pv.friction_levels(i), qd[i], kelvin)
        };
        out.friction[i] = tf;
        slope[i] = s;
        damping[i] = h * s;
    }
    rnea_into(pv, ws, q.as_slice(), qd.as_slice(), zero.as_slice(), kelvin, pass, out.bias.as_mut_slice(), None);
    if FLAT {
        crba_body(pv, ws, out.mass.as_mut_slice());
    } else {
        crba_into(pv, ws, out.mass.as_mut_slice());
    }
    let mut rhs = zeros::<T, N, 1>();
    for i in 0..N {
        rhs[i] = h * (u[i] - out.bias[i] - out.friction[i]);
    }
    let r = spd_solve_lanes(&out.mass, Some(&damping), &mut rhs);
    let inv_h: T = c(1.0 / model.dt);
    for i in 0..N {
        let dv = rhs[i];
        // The implicit friction τ_f + ∂τ_f/∂q̇ Δq̇ (docs/model.md §7).
        out.friction[i] += slope[i] * dv;
        out.qdd[i] = dv * inv_h;
        out.qd[i] = qd[i] + dv;
        out.q[i] = q[i] + h * out.qd[i];
    }
    r
}

/// Forward dynamics q̈ = M⁻¹(u − n(q, q̇) − τ_f(q̇, K)) with every effect of the model (rad/s²),
/// for any scalar; also leaves M in `mass`.
#[allow(clippy::too_many_arguments)]
pub fn forward_dynamics<T: Real, const N: usize>(
    model: &Model,
    ws: &mut Workspace<T>,
    q: &SVector<T, N>,
    qd: &SVector<T, N>,
    u: &SVector<T, N>,
    kelvin: T,
    mass: &mut SMatrix<T, N, N>,
    ddq: &mut SVector<T, N>,
) -> Result<()> {
    let zero = zeros::<T, N, 1>();
    let pass = Pass { effects: model.effects, gravity: true, separate: false };
    let mut nle = zeros::<T, N, 1>();
    rnea_into(model, ws, q.as_slice(), qd.as_slice(), zero.as_slice(), kelvin, pass, nle.as_mut_slice(), None);
    crba_into(model, ws, mass.as_mut_slice());
    *ddq = u - nle;
    spd_solve(mass, None, ddq)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Cholesky;
    use proptest::prelude::*;

    #[test]
    fn one_envs_sin_cos_four_to_a_pack_equal_each_alone_bit_for_bit() {
        // `sin_cos_one_env`, 1 to MAX_DOF joints (a last pack part empty), angles small, large,
        // past the polynomial's range (libm), at zero of either sign and not finite.
        let xs = [0.0, -0.0, 1e-300, 0.3, -1.5707963267948966, 3.141592653589793, -2.9, 63.9, 64.5, -1e5, 7.25, f64::NAN, f64::INFINITY];
        for n in 1..=crate::model::MAX_DOF {
            for start in 0..xs.len() {
                let q: Vec<f64> = (0..n).map(|i| xs[(start + 5 * i) % xs.len()]).collect();
                let mut out = [(0.0, 0.0); crate::model::MAX_DOF];
                assert!(sin_cos_one_env(&q, &mut out));
                for i in 0..n {
                    let (s, co) = sin_cos(q[i]);
                    assert_eq!((out[i].0.to_bits(), out[i].1.to_bits()), (s.to_bits(), co.to_bits()), "q {q:?}, joint {i}");
                }
            }
        }
        // Not f64: nothing written.
        let mut out = [(7.0, 7.0); 2];
        assert!(!sin_cos_one_env(&[F64x4::from([0.1; 4])], &mut out));
        assert_eq!(out, [(7.0, 7.0); 2]);
    }

    /// The fixed-size L D Lᵀ solve against the matrix's eigenvalues and nalgebra's `Cholesky`:
    /// where the smallest eigenvalue of M + diag(extra) is clearly positive it solves, with a
    /// backward-stable residual and the Cholesky solution to within the condition number; where it
    /// is clearly negative it refuses; for every dof 1–12.
    fn solve_checked<const N: usize>(seed: &[f64], shift: f64) {
        let g = SMatrix::<f64, N, N>::from_fn(|i, j| seed[(i * 13 + j * 7) % seed.len()] * (1.0 + (i + 2 * j) as f64 * 0.37));
        let a = g * g.transpose() + SMatrix::<f64, N, N>::identity() * shift;
        let extra = SVector::<f64, N>::from_fn(|i, _| seed[(3 * i + 1) % seed.len()].abs() * 0.5);
        let b = SVector::<f64, N>::from_fn(|i, _| seed[(5 * i + 2) % seed.len()] - 0.3);
        let mut full = a;
        for i in 0..N {
            full[(i, i)] += extra[i];
        }
        let eig = nalgebra::DMatrix::from_column_slice(N, N, full.as_slice()).symmetric_eigenvalues();
        let (lo, hi) = (eig.min(), eig.amax());
        let mut ours = b;
        let r = spd_solve(&a, Some(&extra), &mut ours);
        if lo > 1e-6 * hi {
            assert!(r.is_ok(), "N = {N}: refused a positive definite matrix (eigenvalues {lo} … {hi})");
            let residual = (full * ours - b).amax();
            assert!(residual <= 1e-13 * (hi * ours.amax() + b.amax()), "N = {N}: residual {residual}");
            let mut theirs = b;
            Cholesky::new(full).unwrap().solve_mut(&mut theirs);
            let cond = hi / lo;
            assert!((ours - theirs).amax() <= 1e-14 * cond * theirs.amax().max(1e-300), "N = {N}: {ours} vs {theirs}");
        } else if lo < -1e-6 * hi {
            assert!(matches!(r, Err(Error::NotPositiveDefinite { .. })), "N = {N}: {r:?} (smallest eigenvalue {lo})");
            assert_eq!(ours, b, "a refused solve leaves the right-hand side as it was");
        }
    }

    proptest! {
        #[test]
        fn spd_solve_solves_positive_definite_and_refuses_indefinite(seed in proptest::collection::vec(-2.0f64..2.0, 16), shift in -3.0f64..1.0) {
            solve_checked::<1>(&seed, shift);
            solve_checked::<2>(&seed, shift);
            solve_checked::<3>(&seed, shift);
            solve_checked::<4>(&seed, shift);
            solve_checked::<5>(&seed, shift);
            solve_checked::<6>(&seed, shift);
            solve_checked::<7>(&seed, shift);
            solve_checked::<8>(&seed, shift);
            solve_checked::<9>(&seed, shift);
            solve_checked::<10>(&seed, shift);
            solve_checked::<11>(&seed, shift);
            solve_checked::<12>(&seed, shift);
        }
    }

    /// The 24 rotations among the signed permutation matrices.
    fn signed_permutation_rotations() -> Vec<Matrix3<f64>> {
        let mut out = vec![];
        for perm in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            for signs in 0..8 {
                let m = Matrix3::from_fn(|i, j| if perm[i] == j { if signs >> i & 1 == 1 { -1.0 } else { 1.0 } } else { 0.0 });
                if m.determinant() == 1.0 {
                    out.push(m);
                }
            }
        }
        out
    }

    /// The paper arm with placement rotations `rots` (its DH rotations if empty), rebuilt by
    /// `Model::new`, and the same model told to take every product densely.
    fn sparse_and_dense(rots: &[Matrix3<f64>]) -> (Model, Model) {
        let p = crate::paper_model();
        let mut joints = p.joints.clone();
        for (j, r) in joints.iter_mut().zip(rots) {
            j.placement_rotation = *r;
        }
        let m = Model::new(p.name.clone(), joints, p.links.clone(), p.gravity, p.water_density, p.current, p.dt, p.gauss_points).unwrap();
        let mut dense = m.clone();
        dense.sparse_rows = vec![None; m.dof()];
        dense.z_axes = vec![false; m.dof()];
        (m, dense)
    }

    #[test]
    fn sparse_rotations_are_found_where_they_are() {
        let (paper, _) = sparse_and_dense(&[]);
        // Modified DH with α = 0 or 90°: every joint (docs/model.md §7, sparse joint rotations).
        assert!(paper.sparse_rows.iter().all(|s| s.is_some()) && paper.z_axes.iter().all(|z| *z), "{:?}", paper.sparse_rows);
        for r in signed_permutation_rotations() {
            let (m, _) = sparse_and_dense(&[r]);
            let z = (0..3).find(|&i| r[(i, 2)] != 0.0).unwrap() as u8;
            assert_eq!(m.sparse_rows[0], Some(z));
        }
        // A general rotation, a tilted axis: dense.
        let mut j = paper.joints[0].clone();
        j.placement_rotation = crate::config::rpy_rotation([0.1, 0.0, 0.0]);
        assert_eq!(sparse_row(&j), None);
        let mut j = paper.joints[0].clone();
        j.axis = Vector3::new(0.0, 0.6, 0.8);
        assert_eq!(sparse_row(&j), None);
    }

    proptest! {
        /// The sparse joint rotations and z axes against the dense products they skip: the
        /// same values (`==`: a zero's sign aside) for inverse dynamics split by effect, the
        /// mass matrix, forward dynamics and the step, on arms whose placements are any of
        /// the 24 signed-permutation rotations.
        #[test]
        fn sparse_rotations_give_the_dense_values(
            picks in proptest::collection::vec(0usize..24, 6),
            q in proptest::collection::vec(-3.2f64..3.2, 6),
            v in proptest::collection::vec(-2.5f64..2.5, 6),
            a in proptest::collection::vec(-5.0f64..5.0, 6),
            temp in 0.0f64..40.0,
        ) {
            let rots = signed_permutation_rotations();
            let chosen: Vec<Matrix3<f64>> = picks.iter().map(|&k| rots[k]).collect();
            for (m, dense) in [sparse_and_dense(&chosen), sparse_and_dense(&[])] {
                let (mut d1, mut d2) = (crate::Data::new(&m), crate::Data::new(&dense));
                let b1 = crate::rnea_breakdown(&m, &mut d1, &q, &v, &a, temp).unwrap().clone();
                let b2 = crate::rnea_breakdown(&dense, &mut d2, &q, &v, &a, temp).unwrap().clone();
                prop_assert_eq!(&b1, &b2);
                prop_assert_eq!(crate::rnea(&m, &mut d1, &q, &v, &a, temp).unwrap(), crate::rnea(&dense, &mut d2, &q, &v, &a, temp).unwrap());
                prop_assert_eq!(crate::crba(&m, &mut d1, &q).unwrap(), crate::crba(&dense, &mut d2, &q).unwrap());
                prop_assert_eq!(crate::forward_dynamics(&m, &mut d1, &q, &v, &a, temp).unwrap(), crate::forward_dynamics(&dense, &mut d2, &q, &v, &a, temp).unwrap());
                let (qs, vs, us) = (SVector::<f64, 6>::from_column_slice(&q), SVector::<f64, 6>::from_column_slice(&v), SVector::<f64, 6>::from_column_slice(&a));
                let (mut w1, mut w2) = (Workspace::new(&m), Workspace::new(&dense));
                let (mut o1, mut o2) = (StepOut::<f64, 6>::default(), StepOut::<f64, 6>::default());
                let r1 = semi_implicit(&m, &mut w1, &qs, &vs, &us, temp, &mut o1).is_ok();
                let r2 = semi_implicit(&dense, &mut w2, &qs, &vs, &us, temp, &mut o2).is_ok();
                prop_assert_eq!(r1, r2);
                prop_assert_eq!(o1.q, o2.q);
                prop_assert_eq!(o1.qd, o2.qd);
                prop_assert_eq!(o1.mass, o2.mass);
                prop_assert_eq!(o1.bias, o2.bias);
            }
        }
    }

    #[test]
    fn spd_solve_refuses_nan_and_indefinite() {
        let mut rhs = SVector::<f64, 2>::new(1.0, 2.0);
        let bad = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0); // eigenvalues 3 and −1
        assert!(matches!(spd_solve(&bad, None, &mut rhs), Err(Error::NotPositiveDefinite { .. })));
        let nan = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, f64::NAN);
        assert!(matches!(spd_solve(&nan, None, &mut rhs), Err(Error::NotPositiveDefinite { .. })));
    }

    /// The paper model with its cylinders moved to random axes and start points (`seed`), so that
    /// the folded added mass takes its general path (u not a frame axis, p₀ × u ≠ 0).
    fn skewed_cylinders(seed: u64) -> Model {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let m = crate::config::paper_model();
        let mut links = m.links.clone();
        for l in links.iter_mut() {
            if let Some(c) = l.cylinder.as_mut() {
                let u = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                c.axis = u.normalize();
                c.start = Vector3::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1));
                c.added_mass_coefficient = rng.random_range(0.5..1.5);
            }
        }
        Model::new(m.name.clone(), m.joints.clone(), links, m.gravity, m.water_density, m.current, m.dt, m.gauss_points).unwrap()
    }

    /// [`FoldedBody`]'s split of the added mass against Λ formed from the strips (docs/model.md
    /// §6): the point masses κ_k at r_k minus Σκ g gᵀ, g = (u, p₀ × u), is Λ to rounding, on the
    /// paper's cylinders and on skewed ones.
    #[test]
    fn folded_body_splits_the_added_mass_inertia_exactly() {
        for (model, paper) in [(crate::config::paper_model(), true), (skewed_cylinders(1), false), (skewed_cylinders(2), false)] {
            for i in 0..model.dof() {
                let Some(cyl) = &model.links[i].cylinder else { continue };
                let fb = FoldedBody::of(&model, i);
                let l = &model.links[i];
                let (m_a, h_a, i_a) = (fb.mass - l.mass, fb.moment - l.com * l.mass, fb.inertia - model.inertia_origin[i]);
                let mut split = Matrix6::<f64>::zeros();
                split.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m_a));
                split.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&h_a)));
                split.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&h_a));
                split.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_a);
                let g = Vector6::new(fb.axis.x, fb.axis.y, fb.axis.z, fb.axis_moment.x, fb.axis_moment.y, fb.axis_moment.z);
                split -= g * g.transpose() * fb.kappa;
                let lam = cyl.added_mass_inertia(&model.strips[i], model.water_density);
                let scale = lam.abs().max();
                assert!(scale > 0.0);
                assert!((split - lam).abs().max() <= 1e-13 * scale, "link {i}: {split} vs {lam}");
                assert!((fb.kappa - model.water_density * cyl.added_mass_coefficient * cyl.area * cyl.length).abs() <= 1e-12 * fb.kappa);
                // Every cylinder of the paper arm lies on a frame axis through the origin.
                assert_eq!(fb.unit_axis.is_some(), paper, "link {i}");
            }
        }
    }

    /// The Newton–Euler pass with the folded added mass (still water, effects summed) against the
    /// same pass with every effect kept apart, which takes Λ as formed from the strips: the same
    /// torques to rounding, at random states, on the paper's cylinders (unit axes) and on skewed
    /// ones (the general path).
    #[test]
    fn folded_added_mass_equals_the_kirchhoff_terms_of_lambda() {
        use rand::SeedableRng;
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for model in [crate::config::paper_model(), skewed_cylinders(3)] {
            assert!(model.still_water());
            let mut ws = Workspace::<f64>::new(&model);
            for _ in 0..200 {
                let r = |rng: &mut rand::rngs::StdRng, s: f64| (0..6).map(|_| rng.random_range(-s..s)).collect::<Vec<f64>>();
                let (q, v, a) = (r(&mut rng, 3.0), r(&mut rng, 2.0), r(&mut rng, 5.0));
                let k = rng.random_range(5.0..40.0);
                let (mut folded, mut apart, mut parts) = ([0.0; 6], [0.0; 6], [[0.0; 6]; 6]);
                let pass = Pass { effects: model.effects, gravity: true, separate: false };
                rnea_into(&model, &mut ws, &q, &v, &a, k, pass, &mut folded, None);
                rnea_into(&model, &mut ws, &q, &v, &a, k, Pass { separate: true, ..pass }, &mut apart, Some(&mut parts));
                let scale = apart.iter().map(|x: &f64| x.abs()).fold(1.0, f64::max);
                for j in 0..6 {
                    assert!((folded[j] - apart[j]).abs() <= 1e-12 * scale, "joint {j}: {} vs {}", folded[j], apart[j]);
                }
            }
        }
    }

    /// The kernel's sparse forms against its full products: the placements by their zeros
    /// ([`Shift`]) and the drag of cylinders on a frame axis ([`drag_on_axis`]) give the values of
    /// the full cross products and three-entry strip sums (a zero may differ in sign, so compared
    /// by value), in still water and in a current, for one f64 and for a pack of lanes.
    #[test]
    fn sparse_placements_and_axial_cylinders_equal_the_full_products() {
        use rand::SeedableRng;
        use simba::simd::AutoSimd;
        let paper = crate::config::paper_model();
        // Not vacuous: the paper arm has every kind (p = 0, p on one axis, a general p).
        assert!(paper.shifts.contains(&Shift::Zero) && paper.shifts.contains(&Shift::General));
        assert!(paper.shifts.iter().any(|s| matches!(s, Shift::Axis(..))));
        assert!(paper.links.iter().zip(&paper.axial_cylinders).all(|(l, a)| l.cylinder.is_some() == a.is_some()));
        assert!(paper.axial_cylinders.iter().any(|a| a.is_some_and(|(_, t)| t != 0.0)));
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for model in [paper.clone(), paper.with_current(Vector3::new(0.3, -0.2, 0.1))] {
            let mut full = model.clone();
            full.shifts = vec![Shift::General; model.dof()];
            full.axial_cylinders = vec![None; model.dof()];
            let (mut ws, mut wf) = (Workspace::<f64>::new(&model), Workspace::<f64>::new(&model));
            let (mut wl, mut wlf) = (Workspace::<F64x4>::new(&model), Workspace::<F64x4>::new(&model));
            for _ in 0..200 {
                let r = |rng: &mut rand::rngs::StdRng, s: f64| (0..6).map(|_| rng.random_range(-s..s)).collect::<Vec<f64>>();
                let (q, v, a) = (r(&mut rng, 3.0), r(&mut rng, 2.0), r(&mut rng, 5.0));
                for separate in [false, true] {
                    let pass = Pass { effects: model.effects, gravity: true, separate };
                    let (mut t1, mut t2, mut p1, mut p2) = ([0.0; 6], [0.0; 6], [[0.0; 6]; 6], [[0.0; 6]; 6]);
                    rnea_into(&model, &mut ws, &q, &v, &a, 20.0, pass, &mut t1, Some(&mut p1));
                    rnea_into(&full, &mut wf, &q, &v, &a, 20.0, pass, &mut t2, Some(&mut p2));
                    assert_eq!((t1, p1), (t2, p2), "separate {separate}");
                    // Lane 0 of a pack, the others other states.
                    let lanes = |x: &[f64], k: f64| x.iter().map(|&x| AutoSimd([x, x * k, -x, x + k])).collect::<Vec<F64x4>>();
                    let (ql, vl, al) = (lanes(&q, 0.5), lanes(&v, 0.7), lanes(&a, 1.3));
                    let (mut l1, mut l2) = ([AutoSimd([0.0; 4]); 6], [AutoSimd([0.0; 4]); 6]);
                    rnea_into(&model, &mut wl, &ql, &vl, &al, AutoSimd([20.0; 4]), pass, &mut l1, None);
                    rnea_into(&full, &mut wlf, &ql, &vl, &al, AutoSimd([20.0; 4]), pass, &mut l2, None);
                    assert_eq!(l1.map(|x| x.0), l2.map(|x| x.0), "lanes, separate {separate}");
                }
                let (mut m1, mut m2) = ([0.0; 36], [0.0; 36]);
                joint_rotations(&model, &mut ws, &q);
                joint_rotations(&full, &mut wf, &q);
                crba_into(&model, &mut ws, &mut m1);
                crba_into(&full, &mut wf, &mut m2);
                assert_eq!(m1, m2);
            }
        }
    }
}
