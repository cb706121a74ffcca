//! Computed torque (a nonlinear PID) on a full nominal model.

use super::pid::PidGains;
use super::{check_gain, check_mass, plain};
use crate::simulate::{ControlLaw, LawOutput};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::rigid_body::coriolis_from_mass_matrix;
use vehicle_dynamics::{Eta, Matrix6, Vector6, Vehicle, VehicleModel, j_inverse, j_matrix};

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
pub struct ComputedTorque {
    h: f64,
    nominal: Vehicle,
    mass: Matrix6,
    kp: f64,
    kd: f64,
    ki: f64,
    integral: Vector6,
}

impl ComputedTorque {
    /// Computed torque with the nominal model's D and g, inertia `mass` (the nominal M, or a
    /// wrong one; C(ν) follows from it) and period h.
    ///
    /// # Errors
    /// A gain that is not finite and positive, h ≤ 0, or an M that is not symmetric positive
    /// definite.
    pub fn new(nominal: &Vehicle, mass: Matrix6, h: f64, gains: &PidGains) -> Result<Self, String> {
        gains.check()?;
        check_gain("h", h, true)?;
        check_mass(&mass)?;
        let (kp, kd, ki) = gains.kp_kd_ki();
        Ok(Self {
            h,
            nominal: nominal.clone(),
            mass,
            kp,
            kd,
            ki,
            integral: Vector6::zeros(),
        })
    }
}

impl ControlLaw for ComputedTorque {
    fn period(&self) -> f64 {
        self.h
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        next: &ReferencePoint,
    ) -> Result<LawOutput, String> {
        let (eta, nu) = (&m.eta, &m.nu);
        let j = j_matrix(eta).map_err(|e| e.to_string())?;
        let j_inv = j_inverse(eta).map_err(|e| e.to_string())?;
        let eta_dot = j * nu.as_vector();
        let ahead = Eta::from_vector(eta.as_vector() + J_DOT_STEP * eta_dot);
        let j_dot_nu =
            (j_matrix(&ahead).map_err(|e| e.to_string())? - j) / J_DOT_STEP * nu.as_vector();
        let e = eta.as_vector() - now.eta.as_vector();
        let e_dot = eta_dot - now.eta_dot;
        self.integral += e * self.h;
        let eta_ddot_r = (next.eta_dot - now.eta_dot) / self.h;
        let a = eta_ddot_r - self.kd * e_dot - self.kp * e - self.ki * self.integral;
        let tau = self.mass * (j_inv * (a - j_dot_nu))
            + coriolis_from_mass_matrix(&self.mass, nu) * nu.as_vector()
            + self.nominal.damping_force(nu)
            + self.nominal.restoring(eta);
        Ok(plain(tau))
    }
}
