//! Vehicle parameter files (RON) and their validation.
//!
//! A vehicle file is a [`VehicleParams`] written in [RON](https://docs.rs/ron). Every field is
//! required unless marked optional, and unknown fields are errors (a misspelt `mas:` is reported
//! as such, not silently ignored). Sign conventions: SI units, body frame forward-starboard-down,
//! NED earth frame, hydrodynamic coefficients as **magnitudes** — the added-mass matrix is added to
//! the rigid-body one (M = M_RB + M_A, M_A positive semi-definite) and damping dissipates
//! (D(|ν|) positive semi-definite). Files that break these conventions are refused by
//! [`VehicleParams::validate`] with the field and the number that broke it.
//!
//! ```ron
//! (
//!     name: "Example box",
//!     source: "made up for the documentation",
//!     conversions: [],
//!     mass: 10.0,
//!     inertia_cg: Diagonal((0.2, 0.3, 0.4)),
//!     r_g: (0.0, 0.0, 0.0),
//!     added_mass: Diagonal((2.0, 4.0, 6.0, 0.1, 0.1, 0.1)),
//!     linear_damping: Diagonal((5.0, 5.0, 5.0, 0.5, 0.5, 0.5)),
//!     quadratic_damping: Diagonal((50.0, 50.0, 50.0, 1.0, 1.0, 1.0)),
//!     weight: 98.1,
//!     buoyancy: 98.1,
//!     r_b: (0.0, 0.0, -0.02),
//! )
//! ```
//!
//! An optional `thrusters: [ … ]` list gives the actuators (see
//! [`thruster_allocation::ThrusterSpec`]); without it the vehicle has ideal 6-DOF actuation:
//!
//! ```ron
//! thrusters: [
//!     (position: (0.156, 0.111, 0.085), direction: (-0.707, 0.707, 0.0), model: T200(volts: 16.0)),
//!     // … one entry per thruster; `model` is T200(volts: v), VonBenzon or
//!     // Limits(forward: f, reverse: r); optional `lag: T` (s) and `deadband: d` (N).
//! ],
//! ```

use crate::math::{Matrix3, Matrix6, Vector3, min_symmetric_eigenvalue};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};
use std::fmt;
#[cfg(feature = "ron")]
use std::path::Path;
use std::path::PathBuf;
use thiserror::Error;

pub use vehicle_kinematics::spec::{Matrix3Spec, Matrix6Spec};

/// The six quadratic-damping arrays D_qi of the paper's eq (4).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[allow(
    clippy::large_enum_variant,
    reason = "a configuration value, read once"
)]
pub enum QuadraticDampingSpec {
    /// The usual diagonal model: `Diagonal((d₁, …, d₆))` means D_qi has the single entry dᵢ at
    /// (i, i), i.e. the drag in DOF i is dᵢ |νᵢ| νᵢ.
    Diagonal([f64; 6]),
    /// Six full matrices D_q1 … D_q6 (each a [`Matrix6Spec`]); D_qi multiplies |νᵢ|.
    PerDof([Matrix6Spec; 6]),
}

impl QuadraticDampingSpec {
    /// The six matrices D_q1 … D_q6.
    pub fn to_matrices(&self) -> [Matrix6; 6] {
        match self {
            Self::Diagonal(d) => crate::hydrodynamics::diagonal_quadratic_damping(d),
            Self::PerDof(specs) => core::array::from_fn(|i| specs[i].to_matrix()),
        }
    }
}

/// The published parameters of a vehicle, as written in a vehicle file (see the module docs for
/// the format and conventions). Fields are public so that a study can perturb them (e.g. a Monte
/// Carlo sweep); [`crate::Vehicle::from_params`] validates them again.
///
/// `#[non_exhaustive]`: fields may be added (as `thrusters` was), so build one from a file, a
/// preset, or [`VehicleParams::new`] and the `with_…` methods, then change fields as needed.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[non_exhaustive]
pub struct VehicleParams {
    /// A short human-readable name.
    pub name: String,
    /// The citation of the published numbers.
    pub source: String,
    /// Every conversion applied to the published numbers (frames, signs, units, symmetrisation).
    #[cfg_attr(feature = "serde", serde(default))]
    pub conversions: Vec<String>,
    /// Dry mass m (kg), > 0.
    pub mass: f64,
    /// Inertia tensor about the centre of gravity, body axes (kg m²); symmetric positive definite.
    pub inertia_cg: Matrix3Spec,
    /// Centre of gravity r_g relative to the body origin, body FRD axes (m).
    pub r_g: [f64; 3],
    /// Added-mass matrix M_A (magnitudes: M = M_RB + M_A), symmetric positive semi-definite.
    pub added_mass: Matrix6Spec,
    /// Linear damping D_l of eq (4) (magnitudes), positive semi-definite.
    pub linear_damping: Matrix6Spec,
    /// Quadratic damping D_qi of eq (4) (magnitudes), each positive semi-definite.
    pub quadratic_damping: QuadraticDampingSpec,
    /// Weight W = m g (N), ≥ 0.
    pub weight: f64,
    /// Buoyancy B = ρ g ∇ (N), ≥ 0.
    pub buoyancy: f64,
    /// Centre of buoyancy r_b relative to the body origin, body FRD axes (m).
    pub r_b: [f64; 3],
    /// Optional: the thrusters (poses, limits, lag, deadband; see
    /// [`thruster_allocation::ThrusterSpec`]). Empty (the default): ideal 6-DOF actuation, τ is
    /// applied as commanded. Validated as a [`thruster_allocation::ThrusterLayout`] (B of rank 6,
    /// limits > 0, directions of non-zero length, finite numbers).
    #[cfg_attr(
        feature = "serde",
        serde(default, skip_serializing_if = "Vec::is_empty")
    )]
    pub thrusters: Vec<thruster_allocation::ThrusterSpec>,
}

/// Where a parse error was found: a 1-based line and column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// Why a vehicle file or parameter set was refused.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VehicleError {
    /// The file could not be read.
    #[error("cannot read vehicle file {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The text is not a valid vehicle file (syntax, a missing or unknown field, a wrong type).
    #[error("{origin}:{location}: {message}")]
    Parse {
        /// The file name (or the name given to [`VehicleParams::from_ron_str`]).
        origin: String,
        /// Line and column of the error.
        location: Location,
        /// What the RON parser said.
        message: String,
    },
    /// The numbers parse but are not a physical vehicle.
    #[error("{origin}: {problem}")]
    Invalid {
        /// The file name, or `<parameters>` for values built in code.
        origin: String,
        /// What is wrong, with the field and the value.
        problem: PhysicalError,
    },
    /// No shipped preset has this name ([`crate::presets::Preset::from_name`]).
    #[error("no vehicle preset named `{name}`; the presets are: {known}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The presets' file names.
        known: String,
    },
}

/// A physically invalid parameter: which field, and the number that broke it.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PhysicalError {
    /// A NaN or infinite entry.
    #[error("field `{field}` has a non-finite value {value}")]
    NonFinite {
        /// The field (with the entry, e.g. `added_mass[2][3]`).
        field: String,
        /// The value.
        value: f64,
    },
    /// A quantity that must be positive (mass) is not.
    #[error("field `{field}` must be > 0, got {value}")]
    NotPositive {
        /// The field.
        field: String,
        /// The value.
        value: f64,
    },
    /// A quantity that must be ≥ 0 (weight, buoyancy) is negative.
    #[error("field `{field}` must be ≥ 0, got {value}")]
    Negative {
        /// The field.
        field: String,
        /// The value.
        value: f64,
    },
    /// A matrix that must be symmetric is not.
    #[error(
        "field `{field}` must be symmetric: entry ({row},{col}) = {upper} but ({col},{row}) = {lower} \
         (indices from 0; symmetrise it and say so in `conversions`)"
    )]
    NotSymmetric {
        /// The field.
        field: String,
        /// Row of the worst pair.
        row: usize,
        /// Column of the worst pair.
        col: usize,
        /// The entry (row, col).
        upper: f64,
        /// The entry (col, row).
        lower: f64,
    },
    /// A matrix that must be positive definite is not.
    #[error("{what} must be positive definite, but its smallest eigenvalue is {min_eigenvalue:e}")]
    NotPositiveDefinite {
        /// The field or derived matrix (e.g. `M = M_RB + M_A`).
        what: String,
        /// The smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// The thrusters do not form a valid layout (the field, e.g. `thrusters[3].direction`, and the
    /// value are in the message).
    #[error("{0}")]
    Thruster(#[from] thruster_allocation::ThrusterError),
    /// A matrix that must be positive semi-definite (damping, added mass) is not.
    #[error(
        "{what} must be positive semi-definite ({hint}), but the smallest eigenvalue of its symmetric part is {min_eigenvalue:e}"
    )]
    NotPositiveSemiDefinite {
        /// The field (e.g. `quadratic_damping[2]`).
        what: String,
        /// The smallest eigenvalue of the symmetric part.
        min_eigenvalue: f64,
        /// The convention that was probably broken.
        hint: &'static str,
    },
}

const SYMMETRY_TOL: f64 = 1e-9;
const DAMPING_HINT: &str = "damping coefficients are magnitudes: the drag force is −D(|ν|)ν";
const ADDED_MASS_HINT: &str = "added-mass coefficients are magnitudes: M = M_RB + M_A";

impl VehicleParams {
    /// The parameters from their parts (SNAME notation, magnitudes as in a vehicle file): the
    /// centres of gravity and buoyancy at the origin, no source or conversions recorded, ideal
    /// 6-DOF actuation (no thrusters). Not validated here: [`crate::Vehicle::from_params`] does.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: impl Into<String>,
        mass: f64,
        inertia_cg: Matrix3Spec,
        added_mass: Matrix6Spec,
        linear_damping: Matrix6Spec,
        quadratic_damping: QuadraticDampingSpec,
        weight: f64,
        buoyancy: f64,
    ) -> Self {
        Self {
            name: name.into(),
            source: String::new(),
            conversions: Vec::new(),
            mass,
            inertia_cg,
            r_g: [0.0; 3],
            added_mass,
            linear_damping,
            quadratic_damping,
            weight,
            buoyancy,
            r_b: [0.0; 3],
            thrusters: Vec::new(),
        }
    }

    /// The same with the centres of gravity r_g and buoyancy r_b (body FRD, m).
    pub fn with_centres(self, r_g: [f64; 3], r_b: [f64; 3]) -> Self {
        Self { r_g, r_b, ..self }
    }

    /// The same with the citation of the numbers.
    pub fn with_source(self, source: impl Into<String>) -> Self {
        Self {
            source: source.into(),
            ..self
        }
    }

    /// The same with thrusters.
    pub fn with_thrusters(self, thrusters: Vec<thruster_allocation::ThrusterSpec>) -> Self {
        Self { thrusters, ..self }
    }

    /// Parses a vehicle file's text. `origin` names it in error messages (usually the path).
    ///
    /// # Errors
    /// [`VehicleError::Parse`] with line and column for malformed text, a missing field, an unknown
    /// field or a wrong type. The values are *not* validated here; see [`VehicleParams::validate`].
    #[cfg(feature = "ron")]
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, VehicleError> {
        ron::from_str(text).map_err(|e| VehicleError::Parse {
            origin: origin.to_owned(),
            location: Location {
                line: e.span.start.line,
                column: e.span.start.col,
            },
            message: e.code.to_string(),
        })
    }

    /// Reads and parses a vehicle file (not validated; [`crate::Vehicle::from_file`] does both).
    ///
    /// # Errors
    /// [`VehicleError::Io`] or [`VehicleError::Parse`].
    #[cfg(feature = "ron")]
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, VehicleError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| VehicleError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_ron_str(&text, &path.display().to_string())
    }

    /// The parameters as RON text (pretty-printed), the inverse of [`VehicleParams::from_ron_str`].
    ///
    /// # Errors
    /// Only if serialisation fails, which it does not for finite numbers.
    #[cfg(feature = "ron")]
    pub fn to_ron_string(&self) -> Result<String, ron::Error> {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
    }

    /// Checks that the parameters describe a physical vehicle: finite numbers; m > 0; W, B ≥ 0; the
    /// inertia tensor symmetric positive definite; M_A symmetric positive semi-definite;
    /// M = M_RB + M_A positive definite; D_l and every D_qi positive semi-definite (symmetric part).
    ///
    /// # Errors
    /// The first [`PhysicalError`] found, naming the field and the value.
    pub fn validate(&self) -> Result<(), PhysicalError> {
        self.check_finite()?;
        if self.mass <= 0.0 {
            return Err(PhysicalError::NotPositive {
                field: "mass".into(),
                value: self.mass,
            });
        }
        for (field, value) in [("weight", self.weight), ("buoyancy", self.buoyancy)] {
            if value < 0.0 {
                return Err(PhysicalError::Negative {
                    field: field.into(),
                    value,
                });
            }
        }
        let inertia = self.inertia_cg.to_matrix();
        check_symmetric3("inertia_cg", &inertia)?;
        let min = inertia
            .symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if min <= 0.0 {
            return Err(PhysicalError::NotPositiveDefinite {
                what: "field `inertia_cg`".into(),
                min_eigenvalue: min,
            });
        }
        let ma = self.added_mass.to_matrix();
        check_symmetric6("added_mass", &ma)?;
        check_psd("field `added_mass`", &ma, ADDED_MASS_HINT)?;
        check_psd(
            "field `linear_damping`",
            &self.linear_damping.to_matrix(),
            DAMPING_HINT,
        )?;
        for (i, dq) in self.quadratic_damping.to_matrices().iter().enumerate() {
            check_psd(
                &format!("field `quadratic_damping` (D_q{})", i + 1),
                dq,
                DAMPING_HINT,
            )?;
        }
        let m = self.rigid_body_mass_matrix() + ma;
        let min = min_symmetric_eigenvalue(&m);
        if min <= 0.0 || m.cholesky().is_none() {
            return Err(PhysicalError::NotPositiveDefinite {
                what: "the mass matrix M = M_RB + M_A".into(),
                min_eigenvalue: min,
            });
        }
        self.thruster_layout()?;
        Ok(())
    }

    /// The validated thruster layout, or None for ideal actuation (no `thrusters`).
    ///
    /// # Errors
    /// [`PhysicalError::Thruster`] naming the field and the value.
    pub fn thruster_layout(
        &self,
    ) -> Result<Option<thruster_allocation::ThrusterLayout>, PhysicalError> {
        if self.thrusters.is_empty() {
            return Ok(None);
        }
        Ok(Some(thruster_allocation::ThrusterLayout::new(
            &self.thrusters,
        )?))
    }

    /// M_RB of these parameters (Fossen 2011 eq 3.44).
    pub fn rigid_body_mass_matrix(&self) -> Matrix6 {
        crate::rigid_body::mass_matrix_rigid_body(
            self.mass,
            &Vector3::from(self.r_g),
            &self.inertia_cg.to_matrix(),
        )
    }

    fn check_finite(&self) -> Result<(), PhysicalError> {
        let mut fields: Vec<(String, Vec<f64>)> = vec![
            ("mass".into(), vec![self.mass]),
            ("weight".into(), vec![self.weight]),
            ("buoyancy".into(), vec![self.buoyancy]),
            ("r_g".into(), self.r_g.to_vec()),
            ("r_b".into(), self.r_b.to_vec()),
            ("inertia_cg".into(), self.inertia_cg.values()),
            ("added_mass".into(), self.added_mass.values()),
            ("linear_damping".into(), self.linear_damping.values()),
        ];
        match &self.quadratic_damping {
            QuadraticDampingSpec::Diagonal(d) => {
                fields.push(("quadratic_damping".into(), d.to_vec()));
            }
            QuadraticDampingSpec::PerDof(specs) => {
                for (i, s) in specs.iter().enumerate() {
                    fields.push((format!("quadratic_damping[{i}]"), s.values()));
                }
            }
        }
        for (field, values) in fields {
            if let Some((k, &value)) = values.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                let field = if values.len() > 1 {
                    format!("{field} (entry {k})")
                } else {
                    field
                };
                return Err(PhysicalError::NonFinite { field, value });
            }
        }
        Ok(())
    }
}

fn check_symmetric6(field: &str, m: &Matrix6) -> Result<(), PhysicalError> {
    check_symmetric_slice(field, 6, |i, j| m[(i, j)], m.amax())
}

fn check_symmetric3(field: &str, m: &Matrix3) -> Result<(), PhysicalError> {
    check_symmetric_slice(field, 3, |i, j| m[(i, j)], m.amax())
}

fn check_symmetric_slice(
    field: &str,
    n: usize,
    at: impl Fn(usize, usize) -> f64,
    scale: f64,
) -> Result<(), PhysicalError> {
    let tol = SYMMETRY_TOL * scale.max(1.0);
    let mut worst: Option<(usize, usize, f64)> = None;
    for i in 0..n {
        for j in (i + 1)..n {
            let d = (at(i, j) - at(j, i)).abs();
            if d > tol && worst.is_none_or(|(_, _, w)| d > w) {
                worst = Some((i, j, d));
            }
        }
    }
    match worst {
        None => Ok(()),
        Some((row, col, _)) => Err(PhysicalError::NotSymmetric {
            field: field.into(),
            row,
            col,
            upper: at(row, col),
            lower: at(col, row),
        }),
    }
}

fn check_psd(what: &str, m: &Matrix6, hint: &'static str) -> Result<(), PhysicalError> {
    let min = min_symmetric_eigenvalue(m);
    let tol = 1e-12 * m.amax().max(1.0);
    if min < -tol {
        return Err(PhysicalError::NotPositiveSemiDefinite {
            what: what.into(),
            min_eigenvalue: min,
            hint,
        });
    }
    Ok(())
}
