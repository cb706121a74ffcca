//! The controllers the field ships, as [`ControlLaw`](crate::ControlLaw)s, to compare the adaptive controller with
//! on the same plant, path and conditions (the back-to-back benchmark of `case-study`):
//!
//! - [`CascadePid`]: ArduSub's cascade, position P → body-velocity PID, with feed-forward of η̇_r;
//! - [`PidLaw`]: a PID with inertia scaling and restoring-force compensation (UUV Simulator's and
//!   Fossen's MSS shape);
//! - [`ComputedTorque`]: a nonlinear PID (computed torque) on a full nominal model;
//! - [`AdaptiveSmc`]: sliding mode with an adaptive switching gain and a boundary layer.
//!
//! Unlike the adaptive controller, these laws are *given* vehicle parameters: a **nominal** model
//! that is not the plant ([`nominal_model`]): the other published parameter set of the same
//! vehicle where one exists (the two BlueROV2 Heavy sets are each other's nominal), otherwise the
//! plant's parameters perturbed by [`PERTURBATION`]. That is what makes them baselines.

mod model_based;
mod pid;
mod smc;

pub use model_based::ComputedTorque;
pub use pid::{CascadeGains, CascadePid, PidGains, PidLaw};
pub use smc::{AdaptiveSmc, SmcGains};

use crate::BUILTIN_VEHICLES;
use vehicle_dynamics::params::{Matrix6Spec, QuadraticDampingSpec};
use vehicle_dynamics::{FactorisedParameters, Matrix6, Vehicle, VehicleError, VehicleModel};

/// Why a baseline could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BaselineError {
    /// A gain (or h) out of range.
    #[error("{name} must be finite and {rule} 0, got {value}")]
    Gain {
        /// The gain.
        name: String,
        /// Its value.
        value: f64,
        /// `>` or `≥`.
        rule: &'static str,
    },
    /// The nominal M has a NaN or is not symmetric.
    #[error("the nominal M must be finite and symmetric")]
    MassNotSymmetric,
    /// The nominal M is not positive definite.
    #[error("the nominal M must be positive definite")]
    MassNotPositiveDefinite,
    /// A diagonal entry of the nominal M is not > 0.
    #[error("the nominal M has diagonal entry {index} = {value}, not > 0")]
    MassDiagonal {
        /// The entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A builtin vehicle name that is not shipped.
    #[error("no builtin vehicle {0}")]
    UnknownBuiltin(String),
    /// A nominal vehicle that is not physical.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
}

/// The ideal U* of the paper's (31)–(35), consistent with (19): U_k* = −M⁻¹C_k, U₇* = M⁻¹D_l,
/// U_{7+i}* = M⁻¹D_qi, U₁₄* = B₁, U₁₅* = B₂ (see `docs/derivation.md`), for a vehicle whose
/// parameters are known (a nominal model).
pub fn ideal_estimates(vehicle: &Vehicle) -> Vec<Matrix6> {
    FactorisedParameters::of(vehicle)
        .ideal_adaptive_arrays(vehicle.inverse_mass_matrix())
        .to_vec()
}

/// Published parameter sets of the same vehicle, each the other's nominal model.
pub const NOMINAL_PAIRS: &[(&str, &str)] = &[
    ("bluerov2_heavy_vonbenzon2022", "bluerov2_heavy_wu2018"),
    ("bluerov2_heavy_wu2018", "bluerov2_heavy_vonbenzon2022"),
];

/// The error stated for a vehicle without a second published set: factors on the plant's added
/// mass, linear damping, quadratic damping, net weight W − B and righting arm r_b (inside the
/// ranges of the default Monte Carlo sweep).
pub const PERTURBATION: Perturbation = Perturbation {
    added_mass: 1.3,
    linear_damping: 0.6,
    quadratic_damping: 0.6,
    net_weight: 1.5,
    buoyancy_centre: 0.8,
};

/// Factors applied to a vehicle's parameters (see [`PERTURBATION`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perturbation {
    /// On M_A.
    pub added_mass: f64,
    /// On D_l.
    pub linear_damping: f64,
    /// On every D_qi.
    pub quadratic_damping: f64,
    /// On W − B (B changed, W kept).
    pub net_weight: f64,
    /// On r_b.
    pub buoyancy_centre: f64,
}

impl Perturbation {
    /// The vehicle with these factors applied.
    ///
    /// # Errors
    /// The perturbed vehicle is not physical.
    pub fn apply(&self, vehicle: &Vehicle) -> Result<Vehicle, VehicleError> {
        let mut p = vehicle.params().clone();
        p.name = format!("{} (perturbed nominal)", p.name);
        p.added_mass = Matrix6Spec::from_matrix(&(p.added_mass.to_matrix() * self.added_mass));
        p.linear_damping =
            Matrix6Spec::from_matrix(&(p.linear_damping.to_matrix() * self.linear_damping));
        let q = p.quadratic_damping.to_matrices();
        p.quadratic_damping = QuadraticDampingSpec::PerDof(core::array::from_fn(|i| {
            Matrix6Spec::from_matrix(&(q[i] * self.quadratic_damping))
        }));
        p.buoyancy = p.weight - self.net_weight * (p.weight - p.buoyancy);
        p.r_b = p.r_b.map(|x| x * self.buoyancy_centre);
        Vehicle::from_params(p)
    }
}

/// Where a nominal model comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum NominalSource {
    /// Another published parameter set of the same vehicle (a builtin name).
    Published(String),
    /// The plant's own parameters perturbed by [`PERTURBATION`].
    Perturbed,
}

/// The model a baseline is given in place of the plant.
#[derive(Clone, Debug)]
pub struct NominalModel {
    /// The nominal vehicle.
    pub vehicle: Vehicle,
    /// Where it comes from.
    pub source: NominalSource,
}

impl NominalModel {
    /// One line for a report.
    pub fn describe(&self) -> String {
        match &self.source {
            NominalSource::Published(n) => format!("{} (builtin `{n}`)", self.vehicle.name()),
            NominalSource::Perturbed => format!(
                "the plant perturbed: M_A ×{}, D_l ×{}, D_q ×{}, W − B ×{}, r_b ×{}",
                PERTURBATION.added_mass,
                PERTURBATION.linear_damping,
                PERTURBATION.quadratic_damping,
                PERTURBATION.net_weight,
                PERTURBATION.buoyancy_centre
            ),
        }
    }
}

fn builtin(name: &str) -> Result<Vehicle, BaselineError> {
    let (_, text) = BUILTIN_VEHICLES
        .iter()
        .find(|(n, _)| *n == name)
        .ok_or_else(|| BaselineError::UnknownBuiltin(name.to_owned()))?;
    Ok(Vehicle::from_ron_str(text, name)?)
}

/// The nominal model of a plant: the other published set of the same vehicle (recognised by the
/// name in its file) where [`NOMINAL_PAIRS`] has one, otherwise the plant perturbed by
/// [`PERTURBATION`]. Never the plant itself.
///
/// # Errors
/// A builtin that does not load, or a perturbed vehicle that is not physical.
pub fn nominal_model(plant: &Vehicle) -> Result<NominalModel, BaselineError> {
    for (name, text) in BUILTIN_VEHICLES {
        let Ok(v) = Vehicle::from_ron_str(text, name) else {
            continue;
        };
        if v.name() != plant.name() {
            continue;
        }
        if let Some((_, other)) = NOMINAL_PAIRS.iter().find(|(p, _)| p == name) {
            return Ok(NominalModel {
                vehicle: builtin(other)?,
                source: NominalSource::Published((*other).to_owned()),
            });
        }
    }
    Ok(NominalModel {
        vehicle: PERTURBATION.apply(plant)?,
        source: NominalSource::Perturbed,
    })
}

pub(crate) use crate::law::plain_output as plain;

/// Checks a gain: finite and ≥ 0 (or > 0 when `positive`).
pub(crate) fn check_gain(name: &str, v: f64, positive: bool) -> Result<(), BaselineError> {
    if v.is_finite() && (v > 0.0 || (!positive && v == 0.0)) {
        Ok(())
    } else {
        Err(BaselineError::Gain {
            name: name.to_owned(),
            value: v,
            rule: if positive { ">" } else { "≥" },
        })
    }
}

/// Checks the mass given to a law: symmetric positive definite.
pub(crate) fn check_mass(m: &Matrix6) -> Result<(), BaselineError> {
    if !m.iter().all(|x| x.is_finite()) || (m - m.transpose()).amax() > 1e-9 * m.amax() {
        return Err(BaselineError::MassNotSymmetric);
    }
    if m.cholesky().is_none() {
        return Err(BaselineError::MassNotPositiveDefinite);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nominal_model_is_never_the_plant_and_belongs_to_the_same_vehicle() {
        for (name, text) in BUILTIN_VEHICLES {
            let plant = Vehicle::from_ron_str(text, name).unwrap_or_else(|e| panic!("{e}"));
            let nominal = nominal_model(&plant).unwrap_or_else(|e| panic!("{e}"));
            assert_ne!(
                nominal.vehicle.params(),
                plant.params(),
                "{name}: nominal is the plant"
            );
            assert_ne!(nominal.vehicle.mass_matrix(), plant.mass_matrix(), "{name}");
            // The same vehicle class: the rigid-body mass within 25 % (a RexROV is not given a
            // BlueROV2's model).
            let (a, b) = (nominal.vehicle.params().mass, plant.params().mass);
            assert!((a / b - 1.0).abs() < 0.25, "{name}: {a} vs {b}");
            match *name {
                "bluerov2_heavy_vonbenzon2022" => assert_eq!(
                    nominal.source,
                    NominalSource::Published("bluerov2_heavy_wu2018".into())
                ),
                "bluerov2_heavy_wu2018" => assert_eq!(
                    nominal.source,
                    NominalSource::Published("bluerov2_heavy_vonbenzon2022".into())
                ),
                _ => {
                    assert_eq!(nominal.source, NominalSource::Perturbed);
                    // The stated amount, exactly.
                    let ma = nominal.vehicle.added_mass_matrix();
                    assert!((ma - plant.added_mass_matrix() * 1.3).amax() < 1e-9);
                    let dl = nominal.vehicle.linear_damping();
                    assert!((dl - plant.linear_damping() * 0.6).amax() < 1e-9);
                }
            }
        }
    }
}
