//! The observation vector that the Gymnasium environments emit and that every reference
//! policy consumes (policies see exactly what an agent sees). One layout, defined here only.
//!
//! For `n` joints the base observation has 7n entries, in blocks of n:
//!
//! | block | slice            | content                          | unit   |
//! |-------|------------------|----------------------------------|--------|
//! | 0     | `[0, n)`         | q, joint positions               | rad    |
//! | 1     | `[n, 2n)`        | q̇, joint velocities             | rad/s  |
//! | 2     | `[2n, 3n)`       | e = q_d − q, tracking error      | rad    |
//! | 3     | `[3n, 4n)`       | ė = q̇_d − q̇, error rate        | rad/s  |
//! | 4     | `[4n, 5n)`       | q_d, reference position now      | rad    |
//! | 5     | `[5n, 6n)`       | q̇_d, reference velocity now     | rad/s  |
//! | 6     | `[6n, 7n)`       | q̈_d, reference acceleration now | rad/s² |
//!
//! An optional preview of future reference positions (k blocks of n) may follow at `[7n, …)`.
//! Temperature, disturbance and true parameters are not observed.

/// Number of entries of the base observation for `n` joints.
pub const fn base_len(n: usize) -> usize {
    7 * n
}

/// Block offsets, in units of n.
pub mod block {
    /// q
    pub const Q: usize = 0;
    /// q̇
    pub const QD: usize = 1;
    /// e = q_d − q
    pub const ERR: usize = 2;
    /// ė = q̇_d − q̇
    pub const ERR_RATE: usize = 3;
    /// q_d
    pub const Q_REF: usize = 4;
    /// q̇_d
    pub const QD_REF: usize = 5;
    /// q̈_d
    pub const QDD_REF: usize = 6;
}

/// Write the base observation (7n entries) into `out[..7n]`.
#[inline]
pub fn write_observation(q: &[f64], qd: &[f64], q_ref: &[f64], qd_ref: &[f64], qdd_ref: &[f64], out: &mut [f64]) {
    let n = q.len();
    for i in 0..n {
        out[i] = q[i];
        out[n + i] = qd[i];
        out[2 * n + i] = q_ref[i] - q[i];
        out[3 * n + i] = qd_ref[i] - qd[i];
        out[4 * n + i] = q_ref[i];
        out[5 * n + i] = qd_ref[i];
        out[6 * n + i] = qdd_ref[i];
    }
}

/// A read-only view of an observation's blocks.
#[derive(Debug, Clone, Copy)]
pub struct ObservationView<'a> {
    /// The observation (at least 7n entries).
    pub obs: &'a [f64],
    /// Number of joints.
    pub n: usize,
}

impl<'a> ObservationView<'a> {
    /// Block `b` (see [`block`]).
    #[inline]
    pub fn block(&self, b: usize) -> &'a [f64] {
        &self.obs[b * self.n..(b + 1) * self.n]
    }
    /// q (rad).
    pub fn q(&self) -> &'a [f64] {
        self.block(block::Q)
    }
    /// q̇ (rad/s).
    pub fn qd(&self) -> &'a [f64] {
        self.block(block::QD)
    }
    /// e = q_d − q (rad).
    pub fn error(&self) -> &'a [f64] {
        self.block(block::ERR)
    }
    /// ė (rad/s).
    pub fn error_rate(&self) -> &'a [f64] {
        self.block(block::ERR_RATE)
    }
    /// q_d (rad).
    pub fn q_ref(&self) -> &'a [f64] {
        self.block(block::Q_REF)
    }
    /// q̇_d (rad/s).
    pub fn qd_ref(&self) -> &'a [f64] {
        self.block(block::QD_REF)
    }
    /// q̈_d (rad/s²).
    pub fn qdd_ref(&self) -> &'a [f64] {
        self.block(block::QDD_REF)
    }
}
