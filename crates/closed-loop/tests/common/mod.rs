//! What several test files fly: a linear vehicle with a closed-form surge response, a law that
//! pushes with a set force, and a path that holds still.
#![allow(dead_code, reason = "each test file uses a part")]

use closed_loop::{ControlLaw, LawError, LawOutput, PathSpec, Reference, Segment, plain_output};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::{Eta, Matrix6, Nu, Vector6, VehicleModel};

/// M = m·I, D = d·I, no C, no g: under a constant surge force F from (x₀, u₀),
/// u(t) = F/d + (u₀ − F/d) e^{−d t/m}, x(t) = x₀ + (F/d) t + (u₀ − F/d)(m/d)(1 − e^{−d t/m})
/// ([`surge`]).
pub struct Linear {
    pub m: Matrix6,
    pub m_inv: Matrix6,
    pub d: f64,
}

impl Linear {
    pub fn new(m: f64, d: f64) -> Self {
        Self {
            m: Matrix6::identity() * m,
            m_inv: Matrix6::identity() / m,
            d,
        }
    }
}

impl VehicleModel for Linear {
    fn mass_matrix(&self) -> &Matrix6 {
        &self.m
    }
    fn inverse_mass_matrix(&self) -> &Matrix6 {
        &self.m_inv
    }
    fn coriolis(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::zeros()
    }
    fn damping(&self, _nu: &Nu) -> Matrix6 {
        Matrix6::identity() * self.d
    }
    fn restoring(&self, _eta: &Eta) -> Vector6 {
        Vector6::zeros()
    }
}

/// (x, u) after t seconds of [`Linear`]'s closed form.
pub fn surge(m: f64, d: f64, force: f64, (x0, u0): (f64, f64), t: f64) -> (f64, f64) {
    let (v, e) = (force / d, (-d * t / m).exp());
    (
        x0 + v * t + (u0 - v) * (m / d) * (1.0 - e),
        v + (u0 - v) * e,
    )
}

/// A law of period 0.1 s that holds τ = (F, 0, …) (and 0 before its first command arrives);
/// F may be changed between periods.
pub struct Push(pub f64);

impl ControlLaw for Push {
    fn period(&self) -> f64 {
        0.1
    }
    fn step(
        &mut self,
        _t: f64,
        _m: &Measurement,
        _now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        Ok(plain_output(Vector6::new(self.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
    }
}

/// A path that holds the origin's pose for `seconds`.
pub fn hold(seconds: f64) -> Reference {
    Reference::new(&PathSpec {
        start: [0.0; 6],
        segments: vec![Segment::Hold { duration: seconds }],
    })
    .expect("a valid path")
}
