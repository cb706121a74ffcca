//! The residual band a run's ‖η̃‖ is judged against, and how the end of its transient is found.
//!
//! The paper judges its noise-free case study against a residual set of order 1e-4 and a
//! transient of ~5 s (section 7); this toolkit's default band for a run without measurement
//! noise is [`PAPER_BAND`] = 1e-2. A run whose controller sees noisy measurements cannot do
//! better than what its measurements tell it: the true path error ‖η̃‖ sits at the estimation
//! error's level, whatever the controller. A fixed 1e-2 band below that floor would call every
//! such run "not settled" (and end its transient at the last noise spike). So, unless a scenario
//! gives `residual_band`, the band follows its sensors ([`measurement_floor`], [`ResidualBand::from_floor`]):
//!
//! > band = max(1e-2, [`FLOOR_MULTIPLE`] · σ_η̂), σ_η̂ = √(Σᵢ σᵢ²) over the six pose DOF,
//!
//! where σᵢ² is the variance of what the controller is given for DOF i:
//! - without an estimator, the sensors' (or `noise`'s) white-noise variance σ²_ηᵢ;
//! - with one, the estimator's own steady-state pose variance, computed by running that filter
//!   (same kind, σ's and sensor schedule: rates, phases, latencies, dropouts, delay) on a vehicle
//!   at rest for [`FLOOR_HORIZON`] and averaging its pose variance over the second half;
//! - plus, for a sensor with a bias random walk, the bias's variance at the end of the run
//!   (walk² · duration).
//!
//! For a two-DOF Gaussian error of that size, ‖e‖ exceeds 3σ_η̂ with probability e^(−9) ≈ 1e-4.
//! The transient ends when ‖η̃‖, smoothed by a centred running median over [`SMOOTHING_WINDOW`]
//! (a median keeps a monotone decay as it is and rejects the noise's spikes), enters the band and
//! stays in it ([`settling`]); a run has settled when that happens within its first half (a run
//! that enters for good only later had an excursion after settling, or never settled in time).

use crate::sensors::{NoiseSpec, SensorSpec, SensorSuite};
use serde::Serialize;
use sg_adaptive::estimation::{EstimatorConfig, Filter, Knowledge, Reading};
use vehicle_dynamics::{Eta, Nu, State};

/// The band of a run without measurement noise (m and rad together, as ‖η̃‖ of (13)).
pub const PAPER_BAND: f64 = 1e-2;

/// The band is this many times the measurement floor σ_η̂.
pub const FLOOR_MULTIPLE: f64 = 3.0;

/// How long the estimator is run at rest to find its steady-state pose variance (s):
/// longer than any shipped sensor's interval and the filters' settling.
pub const FLOOR_HORIZON: f64 = 60.0;

/// The width of the centred running median ‖η̃‖ is smoothed with before the band is applied (s).
pub const SMOOTHING_WINDOW: f64 = 1.0;

/// Where a run's residual band came from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum BandRule {
    /// The scenario's `residual_band`.
    Given,
    /// [`PAPER_BAND`]: the controller measures the true state (or the floor is below 1e-2/3).
    Paper,
    /// [`FLOOR_MULTIPLE`] times the measurement floor.
    Sensors,
}

/// A run's residual band and the floor it was derived from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ResidualBand {
    /// The band of ‖η̃‖ (m and rad together).
    pub band: f64,
    /// σ_η̂: the measurement floor of ‖η̃‖ (0 without noise).
    pub floor: f64,
    /// Which rule gave the band.
    pub rule: BandRule,
}

impl ResidualBand {
    /// A band given as a number.
    pub fn given(band: f64) -> Self {
        Self {
            band,
            floor: 0.0,
            rule: BandRule::Given,
        }
    }

    /// The band of a measurement floor σ_η̂: max([`PAPER_BAND`], [`FLOOR_MULTIPLE`] · σ_η̂).
    pub fn from_floor(floor: f64) -> Self {
        let scaled = FLOOR_MULTIPLE * floor;
        if scaled > PAPER_BAND {
            Self {
                band: scaled,
                floor,
                rule: BandRule::Sensors,
            }
        } else {
            Self {
                band: PAPER_BAND,
                floor,
                rule: BandRule::Paper,
            }
        }
    }

    /// One line for a report: the band and its rule.
    pub fn describe(&self) -> String {
        match self.rule {
            BandRule::Given => format!("{} (the scenario's residual_band)", sig3(self.band)),
            BandRule::Paper if self.floor == 0.0 => {
                format!("{} (no measurement noise: the default)", sig3(self.band))
            }
            BandRule::Paper => format!(
                "{} (the default; the measurement floor σ_η̂ = {} is below a third of it)",
                sig3(self.band),
                sig3(self.floor)
            ),
            BandRule::Sensors => format!(
                "{} ({FLOOR_MULTIPLE} × the measurement floor σ_η̂ = {})",
                sig3(self.band),
                sig3(self.floor)
            ),
        }
    }
}

/// `x` to three significant digits: plain between 1e-3 and 1e3 (`0.314`, `0.0100`), else
/// scientific (`2.43e-4`).
pub fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor();
    if (-3.0..3.0).contains(&magnitude) {
        format!("{x:.*}", (2.0 - magnitude).max(0.0) as usize)
    } else {
        format!("{x:.2e}")
    }
}

/// σ_η̂ of a loop of period `h` and duration `duration` (s) whose controller is given the
/// readings of `sensors` (or white `noise`; neither: the true state, floor 0), through the
/// estimator `estimator` if any (see the module docs). An estimator that cannot be built (the
/// scenario refuses it) counts as none.
pub fn measurement_floor(
    h: f64,
    duration: f64,
    sensors: Option<&SensorSpec>,
    noise: Option<&NoiseSpec>,
    estimator: Option<&EstimatorConfig>,
) -> f64 {
    let (white, walk): ([f64; 6], [f64; 6]) = match (sensors, noise) {
        (Some(s), _) => (s.eta_sigma, s.eta_bias_walk),
        (None, Some(n)) => (n.eta_sigma, [0.0; 6]),
        (None, None) => return 0.0,
    };
    let variances = estimator
        .and_then(|e| estimator_floor(h, sensors, e))
        .unwrap_or_else(|| white.map(|s| s * s));
    let bias = walk.map(|w| w * w * duration.max(0.0));
    (0..6).map(|i| variances[i] + bias[i]).sum::<f64>().sqrt()
}

/// The estimator's mean pose variance over the second half of [`FLOOR_HORIZON`] at rest, fed by
/// the sensor schedule (every channel every period without `sensors`).
fn estimator_floor(h: f64, sensors: Option<&SensorSpec>, e: &EstimatorConfig) -> Option<[f64; 6]> {
    if !(h.is_finite() && h > 0.0) {
        return None;
    }
    let mut filter = Filter::new(e, h).ok()?;
    let mut suite = sensors.map(|s| SensorSuite::new(s, h));
    let rest = State::new(Eta::zeros(), Nu::zeros());
    let steps = (FLOOR_HORIZON / h).ceil() as usize;
    let (mut sum, mut n) = ([0.0; 6], 0usize);
    for k in 0..steps {
        let t = k as f64 * h;
        let reading = match suite.as_mut() {
            Some(s) => s.read(t, &rest),
            None => Reading::all_fresh(rest.eta, rest.nu),
        };
        filter.estimate(&reading, &Knowledge::default()).ok()?;
        if 2 * k >= steps {
            for (acc, v) in sum.iter_mut().zip(filter.pose_variances()) {
                *acc += v;
            }
            n += 1;
        }
        if let Some(s) = suite.as_mut() {
            // The samples between the control instants, as the loop takes them.
            while let Some(at) = s.pending_sample(t + 1e-9, t + h - 1e-9) {
                s.capture(at, &rest);
            }
        }
    }
    (n > 0).then(|| sum.map(|v| v / n as f64))
}

/// When ‖η̃‖ settled into `band`, or why it did not.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Settling {
    /// The smoothed ‖η̃‖ is inside the band from `at` (s) to the end.
    Settled {
        /// The transient's end (s).
        at: f64,
    },
    /// The smoothed ‖η̃‖ entered the band for good only in the second half of the run: an
    /// excursion after it had settled (or a slow transient) — not settled.
    Late {
        /// When it entered the band for good (s).
        at: f64,
        /// The largest smoothed ‖η̃‖ after its first entry into the band.
        peak: f64,
        /// When (s).
        peak_t: f64,
    },
    /// The smoothed ‖η̃‖ was last outside the band at the run's last sample.
    NeverEntered {
        /// Its smallest value over the run.
        min: f64,
    },
    /// The smoothed ‖η̃‖ entered the band but was outside it at the end.
    LeftAtEnd {
        /// When it last left the band (s).
        since: f64,
        /// Its value at the end.
        value: f64,
    },
    /// No samples.
    Empty,
}

impl Settling {
    /// Why a run did not settle, in words without a comma (a CSV cell; None if it did).
    pub fn cause(&self, band: f64) -> Option<String> {
        match *self {
            Self::Settled { .. } => None,
            Self::Late { at, peak, peak_t } => Some(format!(
                "‖η̃‖ (1 s median) entered the band {} for good only at t = {at:.1} s (in the second half of the run; peak {} at t = {peak_t:.1} s after it first entered)",
                sig3(band),
                sig3(peak)
            )),
            Self::NeverEntered { min } => Some(format!(
                "‖η̃‖ (1 s median) never entered the band {}: its smallest value {}",
                sig3(band),
                sig3(min)
            )),
            Self::LeftAtEnd { since, value } => Some(format!(
                "‖η̃‖ (1 s median) left the band {} at t = {since:.1} s and ended outside it (at {})",
                sig3(band),
                sig3(value)
            )),
            Self::Empty => Some("no samples".into()),
        }
    }
}

/// The centred running median of `v` over `width` samples (`width / 2` on each side; at the ends
/// the window shrinks symmetrically, so a monotone signal is its own median everywhere).
pub fn running_median(v: &[f64], width: usize) -> Vec<f64> {
    let half = width / 2;
    let mut window = Vec::with_capacity(2 * half + 1);
    (0..v.len())
        .map(|k| {
            let side = half.min(k).min(v.len() - 1 - k);
            let (a, b) = (k - side, k + side + 1);
            window.clear();
            window.extend_from_slice(&v[a..b]);
            window.sort_by(f64::total_cmp);
            let m = window.len();
            if m % 2 == 1 {
                window[m / 2]
            } else {
                0.5 * (window[m / 2 - 1] + window[m / 2])
            }
        })
        .collect()
}

/// Where the smoothed ‖η̃‖ (samples `eta_err` at times `t`, period `h`) enters `band` and stays.
pub fn settling(t: &[f64], eta_err: &[f64], h: f64, band: f64) -> Settling {
    if eta_err.is_empty() || t.len() != eta_err.len() {
        return Settling::Empty;
    }
    let width = ((SMOOTHING_WINDOW / h).round() as usize).max(1) | 1;
    let smooth = running_median(eta_err, width);
    let half = t[0] + 0.5 * (t[t.len() - 1] - t[0]);
    // Outside: not below the band (a NaN counts as outside).
    let inside = |x: &f64| *x < band;
    match smooth.iter().rposition(|x| !inside(x)) {
        None => Settling::Settled { at: t[0] },
        Some(k) if k + 1 < smooth.len() && t[k + 1] <= half => Settling::Settled { at: t[k + 1] },
        Some(k) if k + 1 < smooth.len() => {
            let first = smooth.iter().position(inside).unwrap_or(k);
            let (peak_k, peak) = smooth[first..=k].iter().enumerate().fold(
                (first, f64::NEG_INFINITY),
                |(bk, bv), (j, v)| {
                    if *v > bv { (first + j, *v) } else { (bk, bv) }
                },
            );
            Settling::Late {
                at: t[k + 1],
                peak,
                peak_t: t[peak_k],
            }
        }
        Some(k) => {
            if let Some(j) = smooth.iter().rposition(inside) {
                Settling::LeftAtEnd {
                    since: t[j + 1],
                    value: smooth[k],
                }
            } else {
                Settling::NeverEntered {
                    min: smooth.iter().copied().fold(f64::INFINITY, f64::min),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_running_median_keeps_a_monotone_signal_and_drops_a_spike() {
        let decay: Vec<f64> = (0..50).map(|k| (-0.1 * k as f64).exp()).collect();
        assert_eq!(running_median(&decay, 11), decay);
        let mut flat = vec![1.0; 21];
        flat[10] = 100.0;
        assert!(running_median(&flat, 11).iter().all(|x| *x == 1.0));
    }

    #[test]
    fn settling_is_the_entry_into_the_band_for_good() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        // Decays below 0.1 at t = 2.4 s (e^{-t} < 0.1 from t > ln 10 = 2.30), with a lone spike
        // at 6 s that the median ignores.
        let mut e: Vec<f64> = t.iter().map(|t| (-t).exp()).collect();
        e[60] = 5.0;
        assert_eq!(settling(&t, &e, 0.1, 0.1), Settling::Settled { at: t[24] });
        // Three seconds above the band at the end: outside, since 7 s, with the last value.
        for x in &mut e[70..] {
            *x = 0.2;
        }
        assert_eq!(
            settling(&t, &e, 0.1, 0.1),
            Settling::LeftAtEnd {
                since: t[70],
                value: 0.2
            }
        );
        // An excursion at 7–8 s after settling at 2.4 s: back for good only in the second half.
        let mut late: Vec<f64> = t.iter().map(|t| (-t).exp()).collect();
        for x in &mut late[70..80] {
            *x = 0.3;
        }
        assert_eq!(
            settling(&t, &late, 0.1, 0.1),
            Settling::Late {
                at: t[80],
                peak: 0.3,
                peak_t: t[70]
            }
        );
        assert_eq!(
            settling(&t, &vec![0.5; 100], 0.1, 0.1),
            Settling::NeverEntered { min: 0.5 }
        );
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(0.31359), "0.314");
        assert_eq!(sig3(0.01), "0.0100");
        assert_eq!(sig3(2.43e-4), "2.43e-4");
        assert_eq!(sig3(12.345), "12.3");
    }

    #[test]
    fn the_floor_rule_takes_the_larger_of_the_paper_band_and_three_floors() {
        assert_eq!(ResidualBand::from_floor(0.0).band, PAPER_BAND);
        assert_eq!(ResidualBand::from_floor(0.0).rule, BandRule::Paper);
        assert!((ResidualBand::from_floor(0.02).band - 0.06).abs() < 1e-15);
        assert_eq!(ResidualBand::from_floor(0.02).rule, BandRule::Sensors);
    }
}
