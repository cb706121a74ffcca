//! Sliding mode with an adaptive switching gain.

use super::{BaselineError, check_gain, check_mass, plain};
use crate::law::{ControlLaw, LawError, LawOutput};
use serde::{Deserialize, Serialize};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::{Matrix6, Vector6, Vehicle, VehicleModel, j_inverse};

/// Gains of [`AdaptiveSmc`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SmcGains {
    /// λ of the sliding surface (1/s).
    pub lambda: f64,
    /// K of the linear term (1/s), per unit of the nominal inertia.
    pub k: f64,
    /// The adaptation rate γ of the switching gain (1/m … per unit of |s|).
    pub gamma: f64,
    /// The boundary layer φ of each DOF (m/s, rad/s): inside it the switch is linear.
    pub boundary: [f64; 6],
    /// The switching gain's upper bound (m/s², rad/s²).
    pub k_max: f64,
}

impl SmcGains {
    /// The benchmark's rule for a bandwidth ω: λ = ω, K = 2ω, γ = 5, k̂ ≤ 1 (m/s², rad/s²) and
    /// the boundary layer φ = k_max/K, so that inside it the switch at most doubles the linear
    /// gain (a layer thinner than k_max·h makes the sampled switch chatter).
    pub fn from_bandwidth(omega: f64) -> Self {
        let (k, k_max) = (2.0 * omega, 1.0);
        Self {
            lambda: omega,
            k,
            gamma: 5.0,
            boundary: [k_max / k; 6],
            k_max,
        }
    }

    pub(crate) fn check(&self) -> Result<(), BaselineError> {
        check_gain("lambda", self.lambda, true)?;
        check_gain("k", self.k, false)?;
        check_gain("gamma", self.gamma, false)?;
        check_gain("k_max", self.k_max, false)?;
        for (i, b) in self.boundary.iter().enumerate() {
            check_gain(&format!("boundary[{i}]"), *b, true)?;
        }
        Ok(())
    }
}

/// Sliding-mode control with an adaptive switching gain and a boundary layer, as UUV Simulator's
/// and the ROS 2 marine stacks' sliding-mode controllers: in the body frame the sliding variable
/// is s = ν − ν_r with ν_r = J⁻¹(η)(η̇_r − λ(η − η_r)), and
///
/// τ = M(ν̇_r − K s − k̂ ⊙ sat(s/φ)) + g_nom(η),
///
/// ν̇_r the difference of successive ν_r, sat the unit saturation (linear inside the boundary
/// layer φ: no chatter), and the switching gain adapted per DOF, k̂ᵢ ← clamp(k̂ᵢ + hγ(|sᵢ| − φᵢ),
/// 0, k_max): it grows while the state is outside the layer and relaxes inside it (Plestan et al.
/// 2010).
#[derive(Debug, Clone)]
pub struct AdaptiveSmc {
    h: f64,
    nominal: Vehicle,
    mass: Matrix6,
    gains: SmcGains,
    k_hat: Vector6,
    nu_r_prev: Option<Vector6>,
}

impl AdaptiveSmc {
    /// The controller with the nominal model's g(η), inertia `mass` (the nominal M, or a wrong
    /// one) and period h; k̂ starts at 0.
    ///
    /// # Errors
    /// A gain that is not finite and non-negative (λ, φ > 0), h ≤ 0, or an M that is not symmetric
    /// positive definite.
    pub fn new(
        nominal: &Vehicle,
        mass: Matrix6,
        h: f64,
        gains: &SmcGains,
    ) -> Result<Self, BaselineError> {
        gains.check()?;
        check_gain("h", h, true)?;
        check_mass(&mass)?;
        Ok(Self {
            h,
            nominal: nominal.clone(),
            mass,
            gains: *gains,
            k_hat: Vector6::zeros(),
            nu_r_prev: None,
        })
    }

    /// The switching gains k̂.
    pub fn switching_gain(&self) -> &Vector6 {
        &self.k_hat
    }
}

impl ControlLaw for AdaptiveSmc {
    fn period(&self) -> f64 {
        self.h
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        let g = &self.gains;
        let j_inv = j_inverse(&m.eta)?;
        let e = m.eta.as_vector() - now.eta.as_vector();
        let nu_r = j_inv * (now.eta_dot - g.lambda * e);
        let nu_r_dot = self
            .nu_r_prev
            .map_or_else(Vector6::zeros, |p| (nu_r - p) / self.h);
        self.nu_r_prev = Some(nu_r);
        let s = m.nu.as_vector() - nu_r;
        let mut switch = Vector6::zeros();
        for i in 0..6 {
            self.k_hat[i] = (self.k_hat[i] + self.h * g.gamma * (s[i].abs() - g.boundary[i]))
                .clamp(0.0, g.k_max);
            switch[i] = self.k_hat[i] * (s[i] / g.boundary[i]).clamp(-1.0, 1.0);
        }
        let tau = self.mass * (nu_r_dot - g.k * s - switch) + self.nominal.restoring(&m.eta);
        Ok(plain(tau))
    }
}
