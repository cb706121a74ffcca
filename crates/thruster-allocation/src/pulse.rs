//! The Blue Robotics T200's thrust as a function of its ESC's pulse width, at a supply voltage,
//! and its inverse: what a thruster-level command (ArduSub's RC-input passthrough, a PWM board)
//! must send for a thrust.
//!
//! **Data.** Blue Robotics, *T200 Public Performance Data 10–20 V* (September 2019; Basic ESC
//! R3, bollard thrust, steps of 4 µs from 1100 to 1900 µs): the readings at 10, 16 and 20 V at
//! the pulses of [`T200_CURVE_PULSES`] are [`T200_CURVE_KGF`] (kgf, as published; negative is
//! reverse). Above 1500 µs the thruster pushes "forward" (the stronger side: 5.25 kgf at 16 V
//! against 4.07 reverse) — the direction dᵢ of the thruster's [`crate::ThrusterSpec`].
//!
//! **Model.** At each of the three voltages the curve is the readings joined by straight lines
//! (the dead zone, 1472–1528 µs at 16 V and 1460–1540 µs at 10 V, is zero). Between voltages,
//! the curve *normalised by its full-pulse value* is interpolated linearly in the voltage and
//! multiplied by [`crate::t200_limits`] (the six-voltage table of full thrust): so at 1900 and
//! 1100 µs the model gives the limits the allocator uses, at every voltage, exactly. Checks
//! against readings that are not knots (16 V: 1176, 1376, 1624, 1776 µs) and against the full
//! thrust at 12, 14 and 18 V (voltages with no curve here) are this module's tests.
//!
//! The pulse for a thrust ([`t200_pulse`]) inverts the model on the same pieces (exactly: the
//! model is piecewise linear and monotone in the pulse); a thrust of 0 is the neutral 1500 µs.

use crate::model::{ModelError, t200_limits};

/// The pulses (µs) at which the curve's readings are kept.
pub const T200_CURVE_PULSES: [f64; KNOTS] = [
    1100.0, 1148.0, 1200.0, 1252.0, 1300.0, 1352.0, 1400.0, 1452.0, 1456.0, 1460.0, 1468.0, 1472.0,
    1476.0, 1500.0, 1528.0, 1532.0, 1540.0, 1544.0, 1548.0, 1600.0, 1652.0, 1700.0, 1752.0, 1800.0,
    1852.0, 1900.0,
];

/// The number of knots of the curve.
pub const KNOTS: usize = 26;

/// The thrust (kgf) at each pulse of [`T200_CURVE_PULSES`], at 10, 16 and 20 V (Blue Robotics
/// 2019, as published).
pub const T200_CURVE_KGF: [(f64, [f64; KNOTS]); 3] = [
    (
        10.0,
        [
            -2.31, -1.95, -1.54, -1.14, -0.80, -0.49, -0.24, -0.05, -0.03, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.04, 0.05, 0.29, 0.64, 0.97, 1.48, 1.91, 2.48, 2.93,
        ],
    ),
    (
        16.0,
        [
            -4.07, -3.52, -2.71, -2.02, -1.44, -0.90, -0.48, -0.10, -0.09, -0.07, -0.04, 0.0, 0.0,
            0.0, 0.0, 0.04, 0.08, 0.10, 0.13, 0.60, 1.18, 1.82, 2.65, 3.42, 4.51, 5.25,
        ],
    ),
    (
        20.0,
        [
            -5.04, -4.16, -3.13, -2.26, -1.58, -0.94, -0.53, -0.15, -0.12, -0.09, -0.05, -0.04,
            0.0, 0.0, 0.0, 0.06, 0.11, 0.15, 0.18, 0.64, 1.17, 1.92, 2.91, 3.96, 5.52, 6.72,
        ],
    ),
];

/// The narrowest and widest pulse a T200's ESC reads (µs).
pub const T200_PULSE_RANGE: (f64, f64) = (1100.0, 1900.0);

/// The neutral pulse (µs): no thrust.
pub const T200_NEUTRAL: f64 = 1500.0;

/// The normalised curve at `volts` at knot k: thrust / full thrust of its side, in [−1, 1].
fn shape(volts: f64, k: usize) -> f64 {
    let norm = |row: &[f64; KNOTS]| {
        let v = row[k];
        if v >= 0.0 {
            v / row[KNOTS - 1]
        } else {
            -v / row[0]
        }
    };
    let (lo, hi) = if volts <= T200_CURVE_KGF[1].0 {
        (&T200_CURVE_KGF[0], &T200_CURVE_KGF[1])
    } else {
        (&T200_CURVE_KGF[1], &T200_CURVE_KGF[2])
    };
    let s = ((volts - lo.0) / (hi.0 - lo.0)).clamp(0.0, 1.0);
    norm(&lo.1) + s * (norm(&hi.1) - norm(&lo.1))
}

/// The T200's thrust (N; > 0 along its direction) for an ESC pulse of `pulse` µs at `volts`
/// (see the module docs). Pulses outside 1100–1900 µs are read as the nearest end (the ESC
/// saturates); a NaN pulse is no thrust.
///
/// # Errors
/// A voltage outside 10–20 V or not finite.
pub fn t200_thrust(pulse: f64, volts: f64) -> Result<f64, ModelError> {
    let (fwd, rev) = t200_limits(volts)?;
    if pulse.is_nan() {
        return Ok(0.0);
    }
    let p = pulse.clamp(T200_PULSE_RANGE.0, T200_PULSE_RANGE.1);
    let x = &T200_CURVE_PULSES;
    let k = (1..KNOTS).find(|&k| p <= x[k]).unwrap_or(KNOTS - 1);
    let (a, b) = (shape(volts, k - 1), shape(volts, k));
    let s = a + (b - a) * (p - x[k - 1]) / (x[k] - x[k - 1]);
    Ok(if s >= 0.0 { s * fwd } else { s * rev })
}

/// The pulse (µs, not rounded) for a thrust of `thrust` N at `volts`: the inverse of
/// [`t200_thrust`] on its pieces. A thrust beyond the side's full thrust gives 1900 or 1100 µs;
/// 0 (and NaN) gives the neutral 1500 µs; a thrust smaller than the first reading beyond the
/// dead zone gives a pulse inside the last piece before it (the thrust is then met on the line
/// the model draws, which the ESC may not reach: the dead zone is the model's, as measured).
///
/// # Errors
/// A voltage outside 10–20 V or not finite.
pub fn t200_pulse(thrust: f64, volts: f64) -> Result<f64, ModelError> {
    let (fwd, rev) = t200_limits(volts)?;
    if thrust.is_nan() || thrust == 0.0 {
        return Ok(T200_NEUTRAL);
    }
    let target = if thrust > 0.0 {
        (thrust / fwd).min(1.0)
    } else {
        (thrust / rev).max(-1.0)
    };
    let x = &T200_CURVE_PULSES;
    if target > 0.0 {
        // The first piece, from the neutral upward, whose end reaches the target.
        let mut k = (1..KNOTS)
            .find(|&k| x[k] > T200_NEUTRAL)
            .unwrap_or(KNOTS - 1);
        while k < KNOTS - 1 && shape(volts, k) < target {
            k += 1;
        }
        Ok(piece_inverse(volts, k, target))
    } else {
        // From the neutral downward.
        let mut k = (1..KNOTS)
            .rev()
            .find(|&k| x[k - 1] < T200_NEUTRAL)
            .unwrap_or(1);
        while k > 1 && shape(volts, k - 1) > target {
            k -= 1;
        }
        Ok(piece_inverse(volts, k, target))
    }
}

/// The pulse on the piece [k−1, k] where the normalised curve equals `target` (the piece's end
/// when the piece is flat).
fn piece_inverse(volts: f64, k: usize, target: f64) -> f64 {
    let x = &T200_CURVE_PULSES;
    let (a, b) = (shape(volts, k - 1), shape(volts, k));
    if (b - a).abs() < 1e-12 {
        return if target > 0.0 { x[k] } else { x[k - 1] };
    }
    let s = ((target - a) / (b - a)).clamp(0.0, 1.0);
    x[k - 1] + s * (x[k] - x[k - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    const KGF: f64 = 9.80665;

    #[test]
    fn the_knots_are_increasing_and_each_curve_monotone() {
        for k in 1..KNOTS {
            assert!(T200_CURVE_PULSES[k] > T200_CURVE_PULSES[k - 1], "{k}");
        }
        for (v, row) in &T200_CURVE_KGF {
            for k in 1..KNOTS {
                assert!(row[k] >= row[k - 1], "{v} V knot {k}");
            }
            // The neutral pulse is in every curve's dead zone.
            assert_eq!(row[13], 0.0, "{v} V at 1500 µs");
        }
    }

    #[test]
    fn full_pulses_give_the_limits_at_every_table_voltage() {
        // Including 12, 14 and 18 V, where the curve is interpolated: the ends are the limits.
        for (v, f, r) in crate::T200_TABLE {
            assert!(
                (t200_thrust(1900.0, v).expect("in range") - f).abs() < 1e-9,
                "{v}"
            );
            assert!(
                (t200_thrust(1100.0, v).expect("in range") + r).abs() < 1e-9,
                "{v}"
            );
            // And the published readings (kgf) at the table's own curve voltages agree with the
            // limits table (two transcriptions of one source: within 0.1 N).
            if let Some((_, row)) = T200_CURVE_KGF.iter().find(|(cv, _)| *cv == v) {
                assert!((row[KNOTS - 1] * KGF - f).abs() < 0.1, "{v} V forward");
                assert!((-row[0] * KGF - r).abs() < 0.1, "{v} V reverse");
            }
        }
    }

    #[test]
    fn readings_that_are_not_knots_are_met_within_a_tenth_of_a_kilogram() {
        // Blue Robotics 2019, 16 V, pulses between the knots (kgf).
        for (pulse, kgf) in [
            (1176.0, -3.04),
            (1376.0, -0.68),
            (1624.0, 0.87),
            (1776.0, 3.05),
        ] {
            let f = t200_thrust(pulse, 16.0).expect("in range") / KGF;
            assert!(
                (f - kgf).abs() < 0.1,
                "{pulse} µs: model {f:.3} kgf, reading {kgf}"
            );
        }
        // 10 V and 20 V likewise.
        for (volts, pulse, kgf) in [
            (10.0, 1776.0, 1.69),
            (10.0, 1624.0, 0.44),
            (20.0, 1776.0, 3.36),
        ] {
            let f = t200_thrust(pulse, volts).expect("in range") / KGF;
            assert!(
                (f - kgf).abs() < 0.1,
                "{volts} V {pulse} µs: {f:.3} vs {kgf}"
            );
        }
    }

    #[test]
    fn the_dead_zone_gives_no_thrust_and_the_neutral_pulse_none() {
        for p in [1472.0, 1490.0, 1500.0, 1510.0, 1528.0] {
            assert_eq!(t200_thrust(p, 16.0).expect("in range"), 0.0, "{p}");
        }
        // 10 V's dead zone is wider.
        assert_eq!(t200_thrust(1540.0, 10.0).expect("in range"), 0.0);
        assert!(t200_thrust(1540.0, 16.0).expect("in range") > 0.0);
        assert_eq!(t200_pulse(0.0, 16.0), Ok(1500.0));
        assert_eq!(t200_pulse(f64::NAN, 16.0), Ok(1500.0));
        assert_eq!(t200_thrust(f64::NAN, 16.0), Ok(0.0));
    }

    #[test]
    fn the_pulse_inverts_the_thrust_on_both_sides_and_saturates_beyond_the_limits() {
        for volts in [10.0, 12.0, 14.8, 16.0, 17.3, 20.0] {
            let (fwd, rev) = t200_limits(volts).expect("in range");
            for i in 1..=40 {
                for f in [fwd * f64::from(i) / 40.0, -rev * f64::from(i) / 40.0] {
                    let p = t200_pulse(f, volts).expect("in range");
                    let back = t200_thrust(p, volts).expect("in range");
                    assert!(
                        (back - f).abs() < 1e-9 * fwd,
                        "{volts} V {f} N: {p} µs → {back}"
                    );
                    assert!((1100.0..=1900.0).contains(&p));
                    assert_eq!(p > 1500.0, f > 0.0);
                }
            }
            assert_eq!(t200_pulse(10.0 * fwd, volts), Ok(1900.0));
            assert_eq!(t200_pulse(-10.0 * rev, volts), Ok(1100.0));
        }
        // Monotone: a larger thrust never asks for a smaller pulse.
        let mut last = 0.0;
        for i in -200..=200 {
            let p = t200_pulse(f64::from(i) * 0.3, 16.0).expect("in range");
            assert!(p >= last, "{i}");
            last = p;
        }
    }

    #[test]
    fn voltages_outside_the_table_are_refused_with_the_value() {
        for v in [9.9, 20.1, f64::NAN, -16.0] {
            assert!(matches!(
                t200_thrust(1600.0, v),
                Err(ModelError::VoltsOutsideTable { .. })
            ));
            assert!(matches!(
                t200_pulse(10.0, v),
                Err(ModelError::VoltsOutsideTable { .. })
            ));
        }
    }
}
