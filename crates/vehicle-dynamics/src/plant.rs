//! The continuous plant of the paper's eqs (1)–(2) with the disturbances of its Fig. 1:
//!
//! $$ \dot\nu = M^{-1}\big(\tau + \tau_c(t) - C(\nu)\nu - D(|\nu|)\nu - g(\eta)\big), \qquad
//!    \dot\eta = J(\eta)\,(\nu + \nu_c(t)), $$
//!
//! with g(η) in Fossen's sign (the paper's +g on the right of (1) is this −g, see
//! [`crate::restoring`]). The current ν_c enters the kinematics only, exactly as the paper's eq (2)
//! writes it; the hydrodynamic forces see ν.

use crate::disturbance::{TimeFunction, Zero};
use crate::integrate::rk4_substeps;
use crate::kinematics::{KinematicsError, rotation_and_attitude_transform};
use crate::state::{State, Tau};
use crate::vehicle::VehicleModel;
use nalgebra::SVector;

/// A vehicle with its disturbances: the right-hand side of (1)–(2).
#[derive(Clone, Debug)]
pub struct Plant<V, Tc = Zero, Vc = Zero> {
    /// The vehicle.
    pub vehicle: V,
    /// The disturbance force τ_c(t) of eq (1), body frame.
    pub tau_c: Tc,
    /// The velocity disturbance ν_c(t) of eq (2), body frame.
    pub nu_c: Vc,
}

impl<V: VehicleModel> Plant<V> {
    /// The vehicle without disturbances.
    pub fn new(vehicle: V) -> Self {
        Self {
            vehicle,
            tau_c: Zero,
            nu_c: Zero,
        }
    }
}

impl<V: VehicleModel, Tc: TimeFunction, Vc: TimeFunction> Plant<V, Tc, Vc> {
    /// The vehicle with the disturbances τ_c(t) and ν_c(t).
    pub fn with_disturbances(vehicle: V, tau_c: Tc, nu_c: Vc) -> Self {
        Self {
            vehicle,
            tau_c,
            nu_c,
        }
    }

    /// [η̇; ν̇] at time `t`, state `x` and control force `tau` (eqs 1–2).
    ///
    /// # Errors
    /// [`KinematicsError`] at the Euler singularity θ = ±90° or for non-finite angles.
    pub fn derivative(
        &self,
        t: f64,
        x: &State,
        tau: &Tau,
    ) -> Result<SVector<f64, 12>, KinematicsError> {
        let (r, t_att) = rotation_and_attitude_transform(&x.eta)?;
        let nu_k = x.nu.as_vector() + self.nu_c.value(t);
        let lin = r * nu_k.fixed_rows::<3>(0);
        let ang = t_att * nu_k.fixed_rows::<3>(3);
        // k(η) = R_zyxᵀ e₃: the last row of R.
        let k = crate::math::Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
        let tau_total = tau.as_vector() + self.tau_c.value(t);
        let nu_dot = self
            .vehicle
            .acceleration_with_gravity_direction(&x.eta, &x.nu, &tau_total, &k);
        let mut d = SVector::<f64, 12>::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&lin);
        d.fixed_rows_mut::<3>(3).copy_from(&ang);
        d.fixed_rows_mut::<6>(6).copy_from(&nu_dot);
        Ok(d)
    }

    /// Advances the state from t to t + h with τ held constant (zero-order hold), by `substeps`
    /// classical RK4 steps. For the accuracy of a sampled-data model, see `ab-sampled`'s exact
    /// sampler, which also estimates its own error.
    ///
    /// # Errors
    /// As [`Plant::derivative`].
    pub fn step(
        &self,
        t: f64,
        x: &State,
        tau: &Tau,
        h: f64,
        substeps: usize,
    ) -> Result<State, KinematicsError> {
        let y = rk4_substeps(
            |s, y: &SVector<f64, 12>| self.derivative(s, &State::from_vector(y), tau),
            t,
            &x.to_vector(),
            h,
            substeps,
        )?;
        Ok(State::from_vector(&y))
    }
}
