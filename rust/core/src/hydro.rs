//! Morison hydrodynamic loading by strip theory on each link's cylinder, eqs. (18), (21)–(24),
//! docs/model.md §6.
//!
//! For Gauss–Legendre points r_k along the cylinder axis u (weights w_k in metres) and the
//! cross-flow projector P = 𝟙 − u uᵀ:
//! - drag per metre f_D = −½ ρ_w C_D D |P v_k| P v_k, with v_k = v + ω × r_k − v_c the point's
//!   velocity relative to the water;
//! - added mass: each strip carries the fluid momentum ρ_w C_A A P v_k. Summed over strips this
//!   is a constant spatial inertia Λ in the link frame, and the load is the rate of change of
//!   the fluid impulse, f_A = −(Λ ν̇_r + ν_r ×* Λ ν_r) (Kirchhoff's form, Fossen's M_A and
//!   C_A). docs/model.md §6 writes the strip force as −ρ_w C_A A P a_k; that form omits the rotation
//!   of the projector with the link (d/dt P ≠ 0) and does not conserve energy, so we use the
//!   impulse form. Both have the same Λ (the same mass matrix) and agree on every joint torque
//!   about axes perpendicular to the cylinders at steady rotation (the closed forms below).
//!
//! Closed forms (a link of length L rotating at rate ω about a perpendicular axis through its
//! end): drag torque ½ ρ_w C_D D ω|ω| L⁴/4, added inertia ρ_w C_A A L³/3.

use nalgebra::{Matrix3, Matrix6, Vector3};

/// The Morison cylinder of one link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Cylinder {
    /// Start point p₀ (m).
    pub start: Vector3<f64>,
    /// Unit axis u.
    pub axis: Vector3<f64>,
    /// Length L (m).
    pub length: f64,
    /// Diameter D (m), for drag.
    pub diameter: f64,
    /// Section area A (m²), for added mass.
    pub area: f64,
    /// Drag coefficient C_D (docs/model.md §6: 1.2).
    pub drag_coefficient: f64,
    /// Added-mass coefficient C_A (docs/model.md §6: 1.0).
    pub added_mass_coefficient: f64,
}

/// Gauss–Legendre nodes and weights on [−1, 1], n = 1..8.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    // Newton iteration on the Legendre polynomial; exact to machine precision for n ≤ 8.
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 1 { z } else { p1 };
            let pnm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// Skew matrix [r]× with [r]× x = r × x.
#[inline]
pub fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

impl Cylinder {
    /// Validate the geometry and coefficients.
    pub fn validate(&self, field: &str) -> crate::Result<()> {
        let bad = |name: &str, value: String, expected: &str| crate::Error::InvalidParameter {
            name: format!("{field}.{name}"),
            value,
            expected: expected.into(),
        };
        if (self.axis.norm() - 1.0).abs() > 1e-9 {
            return Err(bad("axis", format!("{:?}", self.axis.as_slice()), "a unit vector"));
        }
        for (name, v) in [
            ("length", self.length),
            ("diameter", self.diameter),
            ("area", self.area),
            ("drag_coefficient", self.drag_coefficient),
            ("added_mass_coefficient", self.added_mass_coefficient),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(bad(name, v.to_string(), "a finite number ≥ 0"));
            }
        }
        Ok(())
    }

    /// Cross-flow projector P = 𝟙 − u uᵀ.
    pub fn projector(&self) -> Matrix3<f64> {
        Matrix3::identity() - self.axis * self.axis.transpose()
    }

    /// Quadrature points r_k (link frame) and weights w_k (m) along the axis.
    pub fn strips(&self, n: usize) -> Vec<(Vector3<f64>, f64)> {
        self.axial_strips(n).into_iter().map(|(s, w)| (self.start + self.axis * s, w)).collect()
    }

    /// The same quadrature as distances s_k along the axis from the start point (r_k = p₀ + s_k u,
    /// m) and weights w_k (m).
    pub fn axial_strips(&self, n: usize) -> Vec<(f64, f64)> {
        let (x, w) = gauss_legendre(n);
        x.iter().zip(&w).map(|(xi, wi)| (0.5 * self.length * (1.0 + xi), 0.5 * self.length * wi)).collect()
    }

    /// Added-mass spatial inertia Λ (6×6, (linear, angular), about the link origin),
    /// docs/model.md §6: Λ_ff = Σ κ P, Λ_fα = −Σ κ P[r]×, Λ_nf = Σ κ [r]×P, Λ_nα = −Σ κ [r]×P[r]×, κ = w ρ C_A A.
    /// Computed as C_A times [`Cylinder::unit_added_mass_inertia`] (Λ is linear in C_A), so that
    /// a pack of envs whose C_A differ forms each lane's Λ by the same products.
    pub fn added_mass_inertia(&self, strips: &[(Vector3<f64>, f64)], water_density: f64) -> Matrix6<f64> {
        self.unit_added_mass_inertia(strips, water_density) * self.added_mass_coefficient
    }

    /// Λ for C_A = 1 (κ = w ρ A).
    pub fn unit_added_mass_inertia(&self, strips: &[(Vector3<f64>, f64)], water_density: f64) -> Matrix6<f64> {
        let p = self.projector();
        let mut lam = Matrix6::zeros();
        for (r, w) in strips {
            let kappa = w * water_density * self.area;
            let rx = skew(r);
            lam.fixed_view_mut::<3, 3>(0, 0).add_assign(&(p * kappa));
            lam.fixed_view_mut::<3, 3>(0, 3).add_assign(&(-p * rx * kappa));
            lam.fixed_view_mut::<3, 3>(3, 0).add_assign(&(rx * p * kappa));
            lam.fixed_view_mut::<3, 3>(3, 3).add_assign(&(-rx * p * rx * kappa));
        }
        lam
    }
}

use std::ops::AddAssign;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in 1..=8 {
            let (x, w) = gauss_legendre(n);
            for deg in 0..(2 * n) {
                let q: f64 = x.iter().zip(&w).map(|(xi, wi)| wi * xi.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 { 0.0 } else { 2.0 / (deg as f64 + 1.0) };
                assert!((q - exact).abs() < 1e-13, "n={n} deg={deg}: {q} vs {exact}");
            }
        }
    }

    #[test]
    fn added_mass_inertia_is_symmetric_psd() {
        let c = Cylinder {
            start: Vector3::new(0.1, -0.2, 0.05),
            axis: Vector3::new(1.0, 2.0, 2.0) / 3.0,
            length: 0.7,
            diameter: 0.1,
            area: 0.01,
            drag_coefficient: 1.2,
            added_mass_coefficient: 1.0,
        };
        let lam = c.added_mass_inertia(&c.strips(4), 1000.0);
        assert!((lam - lam.transpose()).norm() < 1e-12 * lam.norm());
        assert!(lam.symmetric_eigenvalues().iter().all(|e| *e > -1e-10));
        // Total added mass in cross flow: ρ C_A A L on each cross direction.
        let cross = Vector3::new(2.0, -1.0, 0.0).normalize();
        let m = cross.dot(&(lam.fixed_view::<3, 3>(0, 0) * cross));
        assert!((m - 1000.0 * 0.01 * 0.7).abs() < 1e-9);
    }
}
