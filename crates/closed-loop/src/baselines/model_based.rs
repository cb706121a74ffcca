//! Computed torque (a nonlinear PID) on a full nominal model.

use super::pid::{PidGains, PoseLoop};
use super::{BaselineError, plain};
use crate::law::{ControlLaw, LawError, LawOutput};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::rigid_body::coriolis_from_mass_matrix;
use vehicle_dynamics::{Eta, Matrix6, Vehicle, VehicleModel, j_inverse, j_matrix};

/// The step of the directional difference that gives J̇(η)ν (s).
const J_DOT_STEP: f64 = 1e-6;

/// Computed torque — the nonlinear PID of Fossen 2011 §12.3 — on a nominal model: the PID
/// acceleration a = η̈_r − K_d ė − K_p e − K_i ∫e in the earth frame is turned into a body force
/// through the whole nominal model,
///
/// τ = M J⁻¹(η)(a − J̇(η)ν) + C_M(ν)ν + D_nom(ν)ν + g_nom(η),
///
/// with e = η − η_r, ė = Jν − η̇_r, η̈_r the reference's acceleration over the period (from the
/// reference at t_n and t_{n+1}), C_M of the given M (Theorem 3.2) and J̇ν a directional
/// difference. With the plant's own model and a small h the error obeys
/// ë + K_d ė + K_p e + K_i ∫e = 0 (a test checks it).
#[derive(Debug, Clone)]
pub struct ComputedTorque(PoseLoop);

impl ComputedTorque {
    /// Computed torque with the nominal model's D and g, inertia `mass` (the nominal M, or a
    /// wrong one; C(ν) follows from it) and period h.
    ///
    /// # Errors
    /// A gain that is not finite and positive, h ≤ 0, or an M that is not symmetric positive
    /// definite.
    pub fn new(
        nominal: &Vehicle,
        mass: Matrix6,
        h: f64,
        gains: &PidGains,
    ) -> Result<Self, BaselineError> {
        PoseLoop::new(nominal, mass, h, gains).map(Self)
    }
}

impl ControlLaw for ComputedTorque {
    fn period(&self) -> f64 {
        self.0.h
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        let (eta, nu) = (&m.eta, &m.nu);
        let j = j_matrix(eta)?;
        let j_inv = j_inverse(eta)?;
        let eta_dot = j * nu.as_vector();
        let ahead = Eta::from_vector(eta.as_vector() + J_DOT_STEP * eta_dot);
        let j_dot_nu = (j_matrix(&ahead)? - j) / J_DOT_STEP * nu.as_vector();
        let e = eta.as_vector() - now.eta.as_vector();
        let e_dot = eta_dot - now.eta_dot;
        let p = &mut self.0;
        let eta_ddot_r = (next.eta_dot - now.eta_dot) / p.h;
        let a = eta_ddot_r + p.feedback(&e, &e_dot);
        let tau = p.mass * (j_inv * (a - j_dot_nu))
            + coriolis_from_mass_matrix(&p.mass, nu) * nu.as_vector()
            + p.nominal.damping_force(nu)
            + p.nominal.restoring(eta);
        Ok(plain(tau))
    }
}
