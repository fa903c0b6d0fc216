//! The valid temperature range of the thermal friction law, eqs. (14)–(17), docs/model.md §4.
//!
//! The law's three coefficients are affine in the temperature K (°C): f_c(K) = f_c0 + f_c1 K,
//! f_v(K) = f_v0 + f_v1 K, δ(K) = δ0 + δ1 K. The law is valid where, for every joint, all three
//! are ≥ 0: then τ_f(q̇) is finite, continuous, odd and dissipative (τ_f q̇ ≥ 0) at every finite
//! speed. Outside, it is not: δ < 0 makes |q̇|^δ unbounded at rest (the paper arm's joints 1–2
//! reach δ = 0 at 15.2/0.23 = 66.09 °C, where `inverse_dynamics` used to return inf), and a
//! negative f_c or f_v makes friction push the joint. The range is the intersection of these
//! half-lines over the joints, and never below absolute zero (−273.15 °C). It depends only on
//! the coefficients, not on whether friction is switched on, and domain randomisation (factors
//! ≥ 0 on f_c and f_v, `Model::scaled`) never narrows it.

use crate::disturbance::TemperatureSchedule;
use crate::error::{Error, Result};
use crate::friction::Friction;
use crate::model::{Joint, Model};

/// Absolute zero (°C): no temperature below it is accepted.
pub const ABSOLUTE_ZERO: f64 = -273.15;

/// The temperatures K (°C) where c0 + c1 K ≥ 0, as [lo, hi] (possibly empty: lo > hi).
fn nonnegative_range([c0, c1]: [f64; 2]) -> [f64; 2] {
    if c1 > 0.0 {
        [-c0 / c1, f64::INFINITY]
    } else if c1 < 0.0 {
        [f64::NEG_INFINITY, -c0 / c1]
    } else if c0 >= 0.0 {
        [f64::NEG_INFINITY, f64::INFINITY]
    } else {
        [f64::INFINITY, f64::NEG_INFINITY]
    }
}

/// The range of one joint's law: f_c, f_v and δ all ≥ 0 (empty if lo > hi).
pub fn friction_temperature_range(f: &Friction) -> [f64; 2] {
    let mut r = [ABSOLUTE_ZERO, f64::INFINITY];
    for c in [f.coulomb, f.viscous, f.exponent] {
        let [lo, hi] = nonnegative_range(c);
        r = [r[0].max(lo), r[1].min(hi)];
    }
    r
}

/// The range of a set of joints: the intersection of their ranges.
pub fn joints_temperature_range(joints: &[Joint]) -> [f64; 2] {
    joints.iter().fold([ABSOLUTE_ZERO, f64::INFINITY], |r, j| {
        let [lo, hi] = friction_temperature_range(&j.friction);
        [r[0].max(lo), r[1].min(hi)]
    })
}

/// Refuse joints whose friction laws are valid at no common temperature (used by `Model::new`).
pub(crate) fn check_joints(joints: &[Joint]) -> Result<()> {
    let [lo, hi] = joints_temperature_range(joints);
    if lo <= hi {
        return Ok(());
    }
    // Name the joint that empties the range.
    let mut r = [ABSOLUTE_ZERO, f64::INFINITY];
    for (i, j) in joints.iter().enumerate() {
        let [a, b] = friction_temperature_range(&j.friction);
        r = [r[0].max(a), r[1].min(b)];
        if r[0] > r[1] {
            let f = &j.friction;
            return Err(Error::InvalidParameter {
                name: format!("joints[{i}].friction"),
                value: format!("coulomb {:?}, viscous {:?}, exponent {:?}", f.coulomb, f.viscous, f.exponent),
                expected: "coefficients f_c(K), f_v(K), δ(K) that are all ≥ 0 at some temperature K ≥ −273.15 °C \
                           shared with the other joints (docs/model.md §4)"
                    .into(),
            });
        }
    }
    Ok(())
}

impl Model {
    /// The temperatures (°C) at which this model's friction law is valid, [lo, hi] (docs/model.md
    /// §4): f_c(K), f_v(K), δ(K) ≥ 0 for every joint, K ≥ −273.15 °C. The paper arm's is
    /// [−80.95, 66.09] °C. `hi` is +∞ if no coefficient decreases with temperature.
    pub fn valid_temperature_range(&self) -> [f64; 2] {
        joints_temperature_range(&self.joints)
    }

    /// Refuse a temperature (°C) outside [`Model::valid_temperature_range`] (or NaN).
    pub fn check_temperature(&self, name: &str, k: f64) -> Result<()> {
        let [lo, hi] = self.valid_temperature_range();
        if k >= lo && k <= hi {
            return Ok(());
        }
        Err(Error::InvalidParameter {
            name: name.to_string(),
            value: format!("{k} °C"),
            expected: format!(
                "a temperature in the friction law's valid range [{lo:.4}, {hi:.4}] °C of model '{}' (docs/model.md §4)",
                self.name
            ),
        })
    }

    /// Refuse a schedule that leaves the valid range (a linear ramp is checked at both ends).
    pub fn check_temperature_schedule(&self, s: &TemperatureSchedule) -> Result<()> {
        s.validate()?;
        match *s {
            TemperatureSchedule::Constant(k) => self.check_temperature("temperature", k),
            TemperatureSchedule::Linear { start, end, .. } => {
                self.check_temperature("temperature schedule start", start)?;
                self.check_temperature("temperature schedule end", end)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_range_is_where_the_first_coefficient_crosses_zero() {
        let m = crate::paper_model();
        let [lo, hi] = m.valid_temperature_range();
        // Closed forms from Table 1: joint 1's f_v = 0.51 + 0.0063 K = 0; joints 1–2's δ = 15.2 − 0.23 K = 0.
        assert!((lo - (-0.51 / 0.0063)).abs() < 1e-12, "{lo}");
        assert!((hi - 15.2 / 0.23).abs() < 1e-12, "{hi}");
        // At both ends the law is finite at every speed, including tiny ones; beyond them it is refused.
        for k in [lo, hi] {
            for j in &m.joints {
                for v in [0.0, 1e-300, 1e-12, 0.5, 2.0, 3.0] {
                    assert!(j.friction.torque(v, k).is_finite(), "K={k} v={v}");
                }
            }
            assert!(m.check_temperature("t", k).is_ok());
        }
        assert!(m.check_temperature("t", hi + 1e-9).is_err());
        assert!(m.check_temperature("t", lo - 1e-9).is_err());
        assert!(m.check_temperature("t", f64::NAN).is_err());
        // Just above the range the law is singular at rest: |q̇|^δ with δ < 0.
        let j1 = &m.joints[0].friction;
        assert!(!j1.torque(1e-300, 80.0).is_finite() || j1.torque(1e-300, 80.0).abs() > 1e100);
    }

    #[test]
    fn schedules_are_checked_at_both_ends() {
        let m = crate::paper_model();
        assert!(m.check_temperature_schedule(&TemperatureSchedule::paper(10.0)).is_ok());
        let hot = TemperatureSchedule::Linear { start: 15.0, end: 70.0, duration: 10.0 };
        let e = m.check_temperature_schedule(&hot).unwrap_err().to_string();
        assert!(e.contains("temperature schedule end") && e.contains("66.0870"), "{e}");
        assert!(m.check_temperature_schedule(&TemperatureSchedule::Constant(-300.0)).is_err());
    }

    #[test]
    fn no_friction_means_unbounded_above_and_absolute_zero_below() {
        assert_eq!(friction_temperature_range(&Friction::none()), [ABSOLUTE_ZERO, f64::INFINITY]);
        // Negative Coulomb level at every temperature: empty.
        let f = Friction { coulomb: [-1.0, 0.0], ..Friction::none() };
        let [lo, hi] = friction_temperature_range(&f);
        assert!(lo > hi);
    }
}
