//! PID laws: ArduSub's cascade and a PID with restoring-force compensation.

use super::{BaselineError, check_gain, check_mass, plain};
use crate::law::{ControlLaw, LawError, LawOutput};
use serde::{Deserialize, Serialize};
use sg_adaptive::{Measurement, ReferencePoint};
use vehicle_dynamics::{Matrix6, Vector6, Vehicle, VehicleModel, j_inverse, j_matrix};

/// Gains of a PID on the pose error (also those of [`super::ComputedTorque`]): K_p = ω²,
/// K_d = 2ζω, K_i = `integral` ω³ (per unit of the nominal inertia).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidGains {
    /// The closed-loop natural frequency ω (rad/s).
    pub omega: f64,
    /// The damping ratio ζ.
    pub zeta: f64,
    /// K_i / ω³.
    pub integral: f64,
}

impl PidGains {
    /// The benchmark's rule for a bandwidth ω: ζ = 1, K_i = 0.3 ω³.
    pub fn from_bandwidth(omega: f64) -> Self {
        Self {
            omega,
            zeta: 1.0,
            integral: 0.3,
        }
    }

    /// (K_p, K_d, K_i).
    pub fn kp_kd_ki(&self) -> (f64, f64, f64) {
        let w = self.omega;
        (w * w, 2.0 * self.zeta * w, self.integral * w * w * w)
    }

    pub(crate) fn check(&self) -> Result<(), BaselineError> {
        check_gain("omega", self.omega, true)?;
        check_gain("zeta", self.zeta, true)?;
        check_gain("integral", self.integral, false)
    }
}

/// The pose loop shared by [`PidLaw`] and [`super::ComputedTorque`]: the nominal model, the M
/// the law is given, the gains and ∫e.
#[derive(Debug, Clone)]
pub(crate) struct PoseLoop {
    pub(crate) h: f64,
    pub(crate) nominal: Vehicle,
    pub(crate) mass: Matrix6,
    kp: f64,
    kd: f64,
    ki: f64,
    integral: Vector6,
}

impl PoseLoop {
    pub(crate) fn new(
        nominal: &Vehicle,
        mass: Matrix6,
        h: f64,
        gains: &PidGains,
    ) -> Result<Self, BaselineError> {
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

    /// −K_p e − K_d ė − K_i ∫e, after adding e h to the integral.
    pub(crate) fn feedback(&mut self, e: &Vector6, e_dot: &Vector6) -> Vector6 {
        self.integral += e * self.h;
        -self.kp * e - self.kd * e_dot - self.ki * self.integral
    }
}

/// A PID on the earth-frame pose error with computed-inertia scaling and restoring-force
/// compensation from a nominal model: τ = M_nom J⁻¹(−K_p e − K_d ė − K_i ∫e) + g_nom(η), with
/// e = η − η_r and ė = Jν − η̇_r. The shape of the PID controllers shipped with UUV Simulator and
/// Fossen's MSS toolbox (per-DOF gains there; here the same ω for every DOF, [`PidGains`]).
#[derive(Debug, Clone)]
pub struct PidLaw(PoseLoop);

impl PidLaw {
    /// A PID with the nominal model's g(η), inertia `mass` (the nominal M, or a wrong one) and
    /// period h.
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

impl ControlLaw for PidLaw {
    fn period(&self) -> f64 {
        self.0.h
    }
    fn step(
        &mut self,
        _t: f64,
        m: &Measurement,
        now: &ReferencePoint,
        _next: &ReferencePoint,
    ) -> Result<LawOutput, LawError> {
        let j = j_matrix(&m.eta)?;
        let j_inv = j_inverse(&m.eta)?;
        let e = m.eta.as_vector() - now.eta.as_vector();
        let e_dot = j * m.nu.as_vector() - now.eta_dot;
        let a = self.0.feedback(&e, &e_dot);
        Ok(plain(
            self.0.mass * (j_inv * a) + self.0.nominal.restoring(&m.eta),
        ))
    }
}

/// Gains of [`CascadePid`]: the position loop's P (1/s), the velocity loop's P (1/s) and I
/// (1/s²), per unit of the nominal inertia diag(M), and the integrator's limit per DOF (N, N m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CascadeGains {
    /// Position loop P (1/s): ν_d = J⁻¹(η̇_r + k_pos (η_r − η)).
    pub position: f64,
    /// Velocity loop P (1/s).
    pub velocity: f64,
    /// Velocity loop I (1/s²).
    pub integral: f64,
    /// |diag(M) k_i ∫(ν_d − ν)| ≤ this, per DOF (anti-windup, ArduSub's IMAX).
    pub integral_limit: [f64; 6],
}

impl CascadeGains {
    /// The benchmark's rule for a bandwidth ω: position P = ω, velocity P = 4ω (the inner loop
    /// four times faster), velocity I = 2ω², integrator limits 40 N and 5 N m.
    pub fn from_bandwidth(omega: f64) -> Self {
        Self {
            position: omega,
            velocity: 4.0 * omega,
            integral: 2.0 * omega * omega,
            integral_limit: [40.0, 40.0, 40.0, 5.0, 5.0, 5.0],
        }
    }

    pub(crate) fn check(&self) -> Result<(), BaselineError> {
        check_gain("position", self.position, true)?;
        check_gain("velocity", self.velocity, true)?;
        check_gain("integral", self.integral, false)?;
        for (i, l) in self.integral_limit.iter().enumerate() {
            check_gain(&format!("integral_limit[{i}]"), *l, false)?;
        }
        Ok(())
    }
}

/// ArduSub's cascade as it flies a BlueROV2 (position hold → velocity → thrust), per DOF in the
/// body frame: an outer P on the earth-frame pose error gives the desired body velocity, with the
/// reference velocity fed forward, ν_d = J⁻¹(η)(η̇_r − k_pos(η − η_r)); an inner PI on the velocity
/// error, τ = diag(M)(k_v(ν_d − ν) + k_i ∫(ν_d − ν)), the integrator clamped (anti-windup). No
/// model beyond diag(M) for the gain scaling: the integrator takes up buoyancy, damping and
/// current, as on the real vehicle.
#[derive(Debug, Clone)]
pub struct CascadePid {
    h: f64,
    inertia: Vector6,
    gains: CascadeGains,
    integral: Vector6,
}

impl CascadePid {
    /// The cascade with the diagonal of `mass` (the nominal M, or a wrong one) for the scaling.
    ///
    /// # Errors
    /// A gain that is not finite and non-negative, h ≤ 0, or a non-positive diagonal of M.
    pub fn new(mass: &Matrix6, h: f64, gains: &CascadeGains) -> Result<Self, BaselineError> {
        gains.check()?;
        check_gain("h", h, true)?;
        let inertia = mass.diagonal();
        if let Some((i, m)) = inertia
            .iter()
            .enumerate()
            .find(|(_, m)| !(m.is_finite() && **m > 0.0))
        {
            return Err(BaselineError::MassDiagonal {
                index: i,
                value: *m,
            });
        }
        Ok(Self {
            h,
            inertia,
            gains: *gains,
            integral: Vector6::zeros(),
        })
    }

    /// The integrator's state, ∫(ν_d − ν) dt (clamped).
    pub fn integral(&self) -> &Vector6 {
        &self.integral
    }
}

impl ControlLaw for CascadePid {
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
        let j_inv = j_inverse(&m.eta)?;
        let e = m.eta.as_vector() - now.eta.as_vector();
        let nu_d = j_inv * (now.eta_dot - self.gains.position * e);
        let ev = nu_d - m.nu.as_vector();
        let g = &self.gains;
        let mut tau = Vector6::zeros();
        for i in 0..6 {
            let limit = g.integral_limit[i] / (self.inertia[i] * g.integral.max(f64::MIN_POSITIVE));
            self.integral[i] = (self.integral[i] + ev[i] * self.h).clamp(-limit, limit);
            tau[i] = self.inertia[i] * (g.velocity * ev[i] + g.integral * self.integral[i]);
        }
        Ok(plain(tau))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicle_dynamics::{Eta, Nu};

    fn at_rest(eta: Eta) -> Measurement {
        Measurement {
            eta,
            nu: Nu::zeros(),
        }
    }

    fn still(eta: Eta) -> ReferencePoint {
        ReferencePoint {
            eta,
            eta_dot: Vector6::zeros(),
        }
    }

    #[test]
    fn the_cascade_is_a_p_on_position_times_a_p_on_velocity_at_the_first_step() {
        // Heading east (ψ = 90°), 1 m north of the reference: ν_d = J⁻¹(−k_pos e) points south,
        // which in the body frame is +y (starboard) — τ_y = M_yy k_v k_pos · 1 m (+ the first
        // integrator step).
        let mass = Matrix6::from_diagonal(&Vector6::new(20.0, 30.0, 40.0, 1.0, 2.0, 3.0));
        let g = CascadeGains::from_bandwidth(1.0);
        let mut c = CascadePid::new(&mass, 0.1, &g).expect("valid");
        let psi = std::f64::consts::FRAC_PI_2;
        let eta = Eta::new(1.0, 0.0, 5.0, 0.0, 0.0, psi);
        let r = still(Eta::new(0.0, 0.0, 5.0, 0.0, 0.0, psi));
        let tau = c.step(0.0, &at_rest(eta), &r, &r).expect("step").tau;
        let ev = g.position; // 1 m × k_pos, along body y
        let want = 30.0 * (g.velocity * ev + g.integral * ev * 0.1);
        assert!(
            (tau.as_vector()[1] - want).abs() < 1e-9,
            "{tau:?} vs {want}"
        );
        assert!(tau.as_vector()[0].abs() < 1e-9);
    }

    #[test]
    fn the_cascade_integrator_is_clamped_to_its_limit() {
        let mass = Matrix6::identity() * 10.0;
        let g = CascadeGains::from_bandwidth(1.0);
        let mut c = CascadePid::new(&mass, 0.1, &g).expect("valid");
        let r = still(Eta::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0));
        let far = at_rest(Eta::new(100.0, 0.0, 0.0, 0.0, 0.0, 0.0));
        for _ in 0..10_000 {
            c.step(0.0, &far, &r, &r).expect("step");
        }
        let i_force = 10.0 * g.integral * c.integral()[0];
        assert!((i_force.abs() - 40.0).abs() < 1e-9, "{i_force}");
    }

    #[test]
    fn the_pid_compensates_the_nominal_restoring_force_exactly_at_the_reference() {
        let nominal = super::super::builtin("bluerov2_heavy_wu2018").expect("loads");
        let mut pid = PidLaw::new(
            &nominal,
            *nominal.mass_matrix(),
            0.1,
            &PidGains::from_bandwidth(1.0),
        )
        .expect("valid");
        let eta = Eta::new(0.0, 0.0, 5.0, 0.1, -0.1, 0.3);
        let tau = pid
            .step(0.0, &at_rest(eta), &still(eta), &still(eta))
            .expect("step");
        assert!((tau.tau.as_vector() - nominal.restoring(&eta)).amax() < 1e-12);
    }

    #[test]
    fn bad_gains_and_masses_are_refused_with_the_value() {
        let m = Matrix6::identity();
        let mut g = CascadeGains::from_bandwidth(1.0);
        g.velocity = f64::NAN;
        let e = CascadePid::new(&m, 0.1, &g).expect_err("refused");
        assert!(
            matches!(&e, BaselineError::Gain { name, value, .. } if name == "velocity" && value.is_nan()),
            "{e}"
        );
        let mut m2 = m;
        m2[(2, 2)] = -1.0;
        let e = CascadePid::new(&m2, 0.1, &CascadeGains::from_bandwidth(1.0)).expect_err("refused");
        assert!(
            matches!(e, BaselineError::MassDiagonal { index: 2, value } if value == -1.0),
            "{e}"
        );
        let nominal = super::super::builtin("bluerov2_heavy_wu2018").expect("loads");
        let e =
            PidLaw::new(&nominal, m2, 0.1, &PidGains::from_bandwidth(1.0)).expect_err("refused");
        assert!(matches!(e, BaselineError::MassNotPositiveDefinite), "{e}");
    }
}
