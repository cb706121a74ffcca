//! Thrust limits of one thruster: a stated pair, the Blue Robotics T200 at a supply voltage, or
//! the symmetric von Benzon et al. (2022) curve.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a thrust model's limits cannot be given: the value that broke it.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A stated limit is NaN or infinite.
    #[error("`{name}` is not finite ({value})")]
    NotFinite {
        /// `forward` or `reverse`.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// A stated limit is zero or negative (the limits are magnitudes).
    #[error(
        "`{name}` must be > 0 N (a magnitude; the thrust lies in [−reverse, forward]), got {value}"
    )]
    NotPositive {
        /// `forward` or `reverse`.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// A T200 supply voltage outside the table (it is not extrapolated) or not finite.
    #[error("the T200 table covers {low}–{high} V; `volts` = {volts} is outside it")]
    VoltsOutsideTable {
        /// The voltage asked for.
        volts: f64,
        /// The table's lowest voltage.
        low: f64,
        /// The table's highest voltage.
        high: f64,
    },
}

/// The Blue Robotics T200's maximum thrust (N) at 10, 12, …, 20 V: forward, then reverse
/// (*T200 Public Performance Data 10–20 V*, September 2019; kgf × 9.80665). Forward (cable side)
/// is ~30 % stronger than reverse.
pub const T200_TABLE: [(f64, f64, f64); 6] = [
    (10.0, 28.7, 22.7),
    (12.0, 36.4, 28.6),
    (14.0, 44.4, 34.5),
    (16.0, 51.5, 39.9),
    (18.0, 59.0, 45.0),
    (20.0, 65.9, 49.4),
];

/// The von Benzon et al. (2022) BlueROV2 benchmark's thrust curve,
/// F(u) = −140.3u⁹ + 389.9u⁷ − 404.1u⁵ + 176.0u³ + 8.9u (N) for a normalised command u ∈ [−1, 1].
pub fn von_benzon_thrust(u: f64) -> f64 {
    let u2 = u * u;
    u * (8.9 + u2 * (176.0 + u2 * (-404.1 + u2 * (389.9 - 140.3 * u2))))
}

/// The largest |F(u)| of [`von_benzon_thrust`] over u ∈ [−1, 1] (≈ 30.6 N; the curve is odd, so
/// forward and reverse are equal). Found by a fine grid refined by golden-section search.
pub fn von_benzon_peak() -> f64 {
    let (mut best_u, mut best) = (0.0, 0.0);
    for k in 0..=1000 {
        let u = f64::from(k) / 1000.0;
        let f = von_benzon_thrust(u);
        if f > best {
            (best_u, best) = (u, f);
        }
    }
    let (mut a, mut b) = ((best_u - 1e-3f64).max(0.0), (best_u + 1e-3f64).min(1.0));
    let r = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let c = b - r * (b - a);
        let d = a + r * (b - a);
        if von_benzon_thrust(c) > von_benzon_thrust(d) {
            b = d;
        } else {
            a = c;
        }
    }
    von_benzon_thrust(0.5 * (a + b)).max(best)
}

/// The thrust limits of a thruster, as written in a vehicle file.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub enum ThrustModel {
    /// Stated limits (N): the thrust lies in [−`reverse`, `forward`]; both > 0.
    Limits {
        /// Largest thrust along the thruster's direction (N), > 0.
        forward: f64,
        /// Largest thrust against it, as a magnitude (N), > 0.
        reverse: f64,
    },
    /// A Blue Robotics T200 at this supply voltage (10–20 V; linear between the table's points,
    /// [`T200_TABLE`]).
    T200 {
        /// Supply voltage (V).
        volts: f64,
    },
    /// The symmetric von Benzon et al. (2022) curve: ±[`von_benzon_peak`] ≈ ±30.6 N.
    VonBenzon,
}

impl ThrustModel {
    /// (forward, reverse) limits in N, both as positive magnitudes.
    ///
    /// # Errors
    /// The problem with the value: a non-finite or non-positive stated limit, a T200 voltage
    /// outside 10–20 V.
    pub fn limits(&self) -> Result<(f64, f64), ModelError> {
        match *self {
            Self::Limits { forward, reverse } => {
                for (name, value) in [("forward", forward), ("reverse", reverse)] {
                    if !value.is_finite() {
                        return Err(ModelError::NotFinite { name, value });
                    }
                    if value <= 0.0 {
                        return Err(ModelError::NotPositive { name, value });
                    }
                }
                Ok((forward, reverse))
            }
            Self::T200 { volts } => t200_limits(volts),
            Self::VonBenzon => {
                let p = von_benzon_peak();
                Ok((p, p))
            }
        }
    }
}

/// The T200's (forward, reverse) maximum thrust at `volts`, linear between the points of
/// [`T200_TABLE`].
///
/// # Errors
/// A voltage outside [10, 20] V or not finite (the table is not extrapolated).
pub fn t200_limits(volts: f64) -> Result<(f64, f64), ModelError> {
    let (low, high) = (T200_TABLE[0].0, T200_TABLE[T200_TABLE.len() - 1].0);
    if !(volts.is_finite() && (low..=high).contains(&volts)) {
        return Err(ModelError::VoltsOutsideTable { volts, low, high });
    }
    for w in T200_TABLE.windows(2) {
        let ((v0, f0, r0), (v1, f1, r1)) = (w[0], w[1]);
        if volts <= v1 {
            let s = (volts - v0) / (v1 - v0);
            return Ok((f0 + s * (f1 - f0), r0 + s * (r1 - r0)));
        }
    }
    let (_, f, r) = T200_TABLE[T200_TABLE.len() - 1];
    Ok((f, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t200_table_points_are_returned_exactly_and_interpolated_between() {
        assert_eq!(t200_limits(16.0), Ok((51.5, 39.9)));
        assert_eq!(t200_limits(12.0), Ok((36.4, 28.6)));
        // The 4S battery's nominal 14.8 V: the T200 datasheet gives ≈ 47.2 / 36.7 N.
        let (f, r) = t200_limits(14.8).expect("in range");
        assert!(
            (f - 47.24).abs() < 0.01 && (r - 36.66).abs() < 0.01,
            "{f} {r}"
        );
        assert_eq!(
            t200_limits(9.9),
            Err(ModelError::VoltsOutsideTable {
                volts: 9.9,
                low: 10.0,
                high: 20.0
            })
        );
        let e = t200_limits(f64::NAN).expect_err("NaN refused");
        assert!(matches!(e, ModelError::VoltsOutsideTable { volts, .. } if volts.is_nan()));
        assert_eq!(
            e.to_string(),
            "the T200 table covers 10–20 V; `volts` = NaN is outside it"
        );
    }

    #[test]
    fn von_benzon_curve_peaks_near_30_6_newtons() {
        // the T200 datasheet: "peaks at ≈ ±30.6 N". F(1) = 30.4 N, below the interior peak.
        let p = von_benzon_peak();
        assert!((p - 30.6).abs() < 0.05, "{p}");
        assert!((von_benzon_thrust(1.0) - 30.4).abs() < 1e-9);
        assert_eq!(von_benzon_thrust(-0.7), -von_benzon_thrust(0.7));
    }

    #[test]
    fn stated_limits_must_be_positive_and_finite() {
        let e = ThrustModel::Limits {
            forward: 0.0,
            reverse: 10.0,
        }
        .limits()
        .expect_err("refused");
        assert_eq!(
            e,
            ModelError::NotPositive {
                name: "forward",
                value: 0.0
            }
        );
        let e = e.to_string();
        assert!(
            e.contains("`forward` must be > 0") && e.contains("got 0"),
            "{e}"
        );
        let e = ThrustModel::Limits {
            forward: 10.0,
            reverse: f64::NAN,
        }
        .limits()
        .expect_err("refused");
        assert!(matches!(e, ModelError::NotFinite { name: "reverse", value } if value.is_nan()));
        assert!(e.to_string().contains("`reverse` is not finite"), "{e}");
    }
}
