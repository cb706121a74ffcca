//! Baselines to compare the adaptive controller against (all on the same plant and path):
//! (a) the same controller structure with fixed, nominal parameters that are wrong the way real
//! ones are; (b) a PID with restoring-force compensation, as UUV Simulator and Fossen's MSS ship;
//! (c) the adaptive controller at a small h (the continuous-time limit).
//!
//! Unlike the adaptive controller, these baselines are *given* (nominal) vehicle parameters: that is
//! what makes them baselines.

use crate::simulate::{ControlLaw, LawOutput};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::{
    FactorisedParameters, Matrix6, Tau, Vector6, Vehicle, VehicleModel, j_inverse, j_matrix,
};

/// The ideal U* of the paper's (31)–(35), consistent with (19): U_k* = −M⁻¹C_k, U₇* = M⁻¹D_l,
/// U_{7+i}* = M⁻¹D_qi, U₁₄* = B₁, U₁₅* = B₂ (see `docs/derivation.md`), for a vehicle whose
/// parameters are known (a nominal model).
pub fn ideal_estimates(vehicle: &Vehicle) -> Vec<Matrix6> {
    FactorisedParameters::of(vehicle)
        .ideal_adaptive_arrays(vehicle.inverse_mass_matrix())
        .to_vec()
}

/// A PID on the earth-frame pose error with computed-inertia scaling and restoring-force
/// compensation from a nominal model: τ = M_nom J⁻¹(−K_p e − K_d ė − K_i ∫e) + g_nom(η), with
/// e = η − η_r and ė = Jν − η̇_r. The shape of the PID controllers shipped with UUV Simulator and
/// Fossen's MSS toolbox (their gains are per-DOF matrices; here ω²I, 2ζωI and K_i = 0.3 ω³ I).
#[derive(Debug, Clone)]
pub struct PidLaw {
    h: f64,
    nominal: Vehicle,
    kp: f64,
    kd: f64,
    ki: f64,
    integral: Vector6,
}

impl PidLaw {
    /// A PID with closed-loop natural frequency `omega` (rad/s), damping ratio `zeta`, period h,
    /// and a nominal model for M and g(η).
    pub fn new(nominal: Vehicle, h: f64, omega: f64, zeta: f64) -> Self {
        Self {
            h,
            nominal,
            kp: omega * omega,
            kd: 2.0 * zeta * omega,
            ki: 0.3 * omega * omega * omega,
            integral: Vector6::zeros(),
        }
    }
}

impl ControlLaw for PidLaw {
    fn period(&self) -> f64 {
        self.h
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, String> {
        let j = j_matrix(&m.eta).map_err(|e| e.to_string())?;
        let j_inv = j_inverse(&m.eta).map_err(|e| e.to_string())?;
        let e = m.eta.as_vector() - now.eta.as_vector();
        let e_dot = j * m.nu.as_vector() - now.eta_dot;
        self.integral += e * self.h;
        let a = -self.kp * e - self.kd * e_dot - self.ki * self.integral;
        let tau = self.nominal.mass_matrix() * (j_inv * a) + self.nominal.restoring(&m.eta);
        Ok(LawOutput {
            tau: Tau::from_vector(tau),
            branch: None,
            discriminant_is_noise: false,
            saturated: false,
            u_norm: 0.0,
        })
    }
}
