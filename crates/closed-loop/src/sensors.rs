//! Sensor models for the closed loop: per-channel white noise and a bias random walk, sample
//! rates below the control rate with the last sample held, per-channel transport latency,
//! dropouts, and an optional one-period computation delay (typical ROV levels: depth 1 cm,
//! attitude 0.5°, DVL body velocity 1 cm/s at 5–10 Hz, gyro 0.5°/s, USBL 0.1–0.5 m at ~1 Hz).
//!
//! **Timestamps.** A channel of rate r samples the true state at its own instants s_k = k/r (not
//! only at the control instants: the loop hands the suite the state at an instant inside a period,
//! [`SensorSuite::pending_sample`] / [`SensorSuite::capture`]); each sample is delivered
//! `latency` later, and the controller at t_n gets the latest sample delivered by t_n, with its
//! age t_n − s_k in [`Reading::age`]. A channel at the control rate (r = 0, or r ≥ 1/h) samples at
//! the control instants. The first reading (t = 0) is the state at 0 on every channel, age 0.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use sg_adaptive::estimation::Reading;
use vehicle_dynamics::{Eta, Nu, State, Vector6};

/// Gaussian measurement noise on η and ν (per DOF standard deviations).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// σ of the η measurement (m, rad).
    pub eta_sigma: [f64; 6],
    /// σ of the ν measurement (m/s, rad/s).
    pub nu_sigma: [f64; 6],
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

/// The sensors of a scenario (12 channels: η = x, y, z, φ, θ, ψ, then ν = u, v, w, p, q, r).
///
/// `#[non_exhaustive]` (fields are added, as the latencies and phases were): start from
/// [`SensorSpec::typical`], [`SensorSpec::realistic`] or a file and change fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SensorSpec {
    /// White-noise σ of each η channel (m, rad).
    pub eta_sigma: [f64; 6],
    /// White-noise σ of each ν channel (m/s, rad/s).
    pub nu_sigma: [f64; 6],
    /// σ of each η channel's bias random walk per √s (the bias after t seconds has σ·√t).
    #[serde(default)]
    pub eta_bias_walk: [f64; 6],
    /// σ of each ν channel's bias random walk per √s.
    #[serde(default)]
    pub nu_bias_walk: [f64; 6],
    /// Each η channel's sample rate (Hz); 0 = every control period.
    #[serde(default)]
    pub eta_rate: [f64; 6],
    /// Each ν channel's sample rate (Hz); 0 = every control period.
    #[serde(default)]
    pub nu_rate: [f64; 6],
    /// Each η channel's transport latency (s): a sample taken at s is delivered at s + latency.
    /// At most the channel's sample interval (1/rate; h at the control rate).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub eta_latency: [f64; 6],
    /// Each ν channel's transport latency (s), as `eta_latency` (a DVL: ~4 ms).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub nu_latency: [f64; 6],
    /// Each η channel's phase (s): its samples are taken at phase + k/rate (k ≥ 0; the sensor's
    /// own clock, not the controller's), in [0, interval). 0: the first sample after the start
    /// one interval after it.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub eta_phase: [f64; 6],
    /// Each ν channel's phase (s), as `eta_phase`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub nu_phase: [f64; 6],
    /// Probability that a due sample is lost (the channel holds its last value), in [0, 1).
    #[serde(default)]
    pub dropout: f64,
    /// τ_n is computed from the reading of t_{n−1} (a one-period computation delay).
    #[serde(default)]
    pub delay: bool,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

fn is_zero(v: &[f64; 6]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

/// The transport latency of a Water Linked A50 DVL's velocity (mean 4 ms; σ 2 ms, max 13 ms).
pub const DVL_LATENCY: f64 = 0.004;

/// The phase of [`SensorSpec::realistic_stamped`]'s DVL (s): half the paper's period, a sensor
/// whose clock is not the controller's.
pub const DVL_PHASE: f64 = 0.05;

/// The typical ROV levels of the report's noise study: 1 cm,
/// 0.5°, 1 cm/s, 0.5°/s on every channel at the control rate.
pub fn typical_sigmas() -> ([f64; 6], [f64; 6]) {
    let (pos, ang) = (1e-2, 0.5f64.to_radians());
    (
        [pos, pos, pos, ang, ang, ang],
        [pos, pos, pos, ang, ang, ang],
    )
}

impl SensorSpec {
    /// The typical ROV levels ([`typical_sigmas`]) × `scale`, at the control rate, no bias.
    pub fn typical(scale: f64, seed: u64) -> Self {
        let (e, n) = typical_sigmas();
        Self {
            eta_sigma: e.map(|x| x * scale),
            nu_sigma: n.map(|x| x * scale),
            eta_bias_walk: [0.0; 6],
            nu_bias_walk: [0.0; 6],
            eta_rate: [0.0; 6],
            nu_rate: [0.0; 6],
            eta_latency: [0.0; 6],
            nu_latency: [0.0; 6],
            eta_phase: [0.0; 6],
            nu_phase: [0.0; 6],
            dropout: 0.0,
            delay: false,
            seed,
        }
    }

    /// A realistic suite (the grades a BlueROV2 Heavy carries): USBL x, y 0.3 m at 1 Hz; depth 1 cm at 10 Hz; attitude
    /// 0.5° (roll, pitch) and 1° (heading) at 10 Hz; DVL 1 cm/s at 5 Hz; gyro 0.5°/s every period;
    /// 1 % dropouts.
    pub fn realistic(seed: u64) -> Self {
        let d = 0.5f64.to_radians();
        Self {
            eta_sigma: [0.3, 0.3, 0.01, d, d, 2.0 * d],
            nu_sigma: [0.01, 0.01, 0.01, d, d, d],
            eta_bias_walk: [0.0; 6],
            nu_bias_walk: [0.0; 6],
            eta_rate: [1.0, 1.0, 10.0, 10.0, 10.0, 10.0],
            nu_rate: [5.0, 5.0, 5.0, 0.0, 0.0, 0.0],
            eta_latency: [0.0; 6],
            nu_latency: [0.0; 6],
            eta_phase: [0.0; 6],
            nu_phase: [0.0; 6],
            dropout: 0.01,
            delay: false,
            seed,
        }
    }

    /// [`SensorSpec::realistic`] with the DVL on its own clock: its samples taken half a control
    /// period after the controller's instants ([`DVL_PHASE`]) and delivered [`DVL_LATENCY`] later,
    /// so each DVL value is 0.05 s old when the controller reads it (h = 0.1 s).
    pub fn realistic_stamped(seed: u64) -> Self {
        let mut s = Self::realistic(seed);
        s.nu_latency[..3].fill(DVL_LATENCY);
        s.nu_phase[..3].fill(DVL_PHASE);
        s
    }

    /// Channel i's (0–5 η, 6–11 ν) rate and latency.
    fn channel(&self, i: usize) -> (f64, f64) {
        if i < 6 {
            (self.eta_rate[i], self.eta_latency[i])
        } else {
            (self.nu_rate[i - 6], self.nu_latency[i - 6])
        }
    }

    /// Channel i's phase.
    fn phase(&self, i: usize) -> f64 {
        if i < 6 {
            self.eta_phase[i]
        } else {
            self.nu_phase[i - 6]
        }
    }

    /// The 12 white-noise σ, η then ν.
    pub fn sigmas(&self) -> [f64; 12] {
        core::array::from_fn(|i| {
            if i < 6 {
                self.eta_sigma[i]
            } else {
                self.nu_sigma[i - 6]
            }
        })
    }

    /// What is wrong with the values for a loop of period `h`, if anything: (field, problem).
    ///
    /// # Errors
    /// The field and the value.
    pub fn validate(&self, h: f64) -> Result<(), (String, String)> {
        for (name, v) in [
            ("eta_latency", &self.eta_latency),
            ("nu_latency", &self.nu_latency),
            ("eta_phase", &self.eta_phase),
            ("nu_phase", &self.nu_phase),
            ("eta_sigma", &self.eta_sigma),
            ("nu_sigma", &self.nu_sigma),
            ("eta_bias_walk", &self.eta_bias_walk),
            ("nu_bias_walk", &self.nu_bias_walk),
            ("eta_rate", &self.eta_rate),
            ("nu_rate", &self.nu_rate),
        ] {
            if let Some((i, x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err((
                    format!("sensors.{name}[{i}]"),
                    format!("must be finite and ≥ 0, got {x}"),
                ));
            }
        }
        for i in 0..12 {
            let (rate, latency) = self.channel(i);
            let interval = sample_interval(rate, h);
            let phase = self.phase(i);
            if phase >= interval && phase > 0.0 {
                let (name, j) = if i < 6 {
                    ("eta_phase", i)
                } else {
                    ("nu_phase", i - 6)
                };
                return Err((
                    format!("sensors.{name}[{j}]"),
                    format!("{phase} s must be below the channel's sample interval {interval} s"),
                ));
            }
            if latency > interval + 1e-12 {
                let (name, j) = if i < 6 {
                    ("eta_latency", i)
                } else {
                    ("nu_latency", i - 6)
                };
                return Err((
                    format!("sensors.{name}[{j}]"),
                    format!(
                        "{latency} s exceeds the channel's sample interval {interval} s (one \
                         sample in transit at a time)"
                    ),
                ));
            }
        }
        if !(self.dropout.is_finite() && (0.0..1.0).contains(&self.dropout)) {
            return Err((
                "sensors.dropout".into(),
                format!("must lie in [0, 1), got {}", self.dropout),
            ));
        }
        Ok(())
    }
}

/// A channel's interval between samples (s): 1/rate, or the control period h at the control rate
/// (rate 0, or faster than 1/h: the loop sees one sample per period).
fn sample_interval(rate: f64, h: f64) -> f64 {
    if rate <= 0.0 || rate * h >= 1.0 {
        h
    } else {
        1.0 / rate
    }
}

/// Two instants closer than this are the same (the control grid accumulated in floating point).
const SAME_INSTANT: f64 = 1e-9;

/// The sensors' state over a run.
#[derive(Debug)]
pub struct SensorSuite {
    spec: SensorSpec,
    h: f64,
    rng: ChaCha8Rng,
    bias: [f64; 12],
    held: [f64; 12],
    taken: [f64; 12],
    /// The instant of each channel's next sample.
    next_sample: [f64; 12],
    /// Samples taken and not yet delivered, oldest first: (instant, true value).
    transit: [[Option<(f64, f64)>; 2]; 12],
    started: bool,
    delayed: Option<Reading>,
}

/// The 12 true values a suite samples, η then ν.
fn channels(x: &State) -> [f64; 12] {
    core::array::from_fn(|i| {
        if i < 6 {
            x.eta.as_vector()[i]
        } else {
            x.nu.as_vector()[i - 6]
        }
    })
}

impl SensorSuite {
    /// The sensors of `spec` (validated by the scenario) in a loop of period `h`.
    pub fn new(spec: &SensorSpec, h: f64) -> Self {
        Self {
            spec: spec.clone(),
            h,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            bias: [0.0; 12],
            held: [0.0; 12],
            taken: [0.0; 12],
            next_sample: [0.0; 12],
            transit: [[None; 2]; 12],
            started: false,
            delayed: None,
        }
    }

    /// The earliest sample instant in [from, to), if any: the loop integrates the plant to it and
    /// hands the state to [`SensorSuite::capture`]. Instants on the control grid are taken by
    /// [`SensorSuite::read`] itself (the loop excludes them from [from, to)).
    pub fn pending_sample(&self, from: f64, to: f64) -> Option<f64> {
        if !self.started {
            return None;
        }
        self.next_sample
            .iter()
            .copied()
            .filter(|s| *s >= from && *s < to)
            .min_by(f64::total_cmp)
    }

    /// Takes the samples due at `s` (exactly the instant [`SensorSuite::pending_sample`] gave)
    /// from the state `x` at s.
    pub fn capture(&mut self, s: f64, x: &State) {
        for (i, value) in channels(x).into_iter().enumerate() {
            if self.next_sample[i] == s {
                self.take(i, s, value);
            }
        }
    }

    /// Channel i samples `value` at instant `s`; its next sample is one interval later.
    fn take(&mut self, i: usize, s: f64, value: f64) {
        let slot = &mut self.transit[i];
        if slot[1].is_some() {
            // Both places full (cannot happen with latency ≤ interval): drop the oldest.
            slot[0] = slot[1];
        }
        let free = usize::from(slot[0].is_some());
        slot[free] = Some((s, value));
        let (rate, _) = self.spec.channel(i);
        self.next_sample[i] += sample_interval(rate, self.h);
    }

    /// The reading the controller gets at t (one period old with `delay`), from the true state
    /// at t: the latest sample of each channel delivered by t, its age, and whether it is new.
    pub fn read(&mut self, t: f64, x: &State) -> Reading {
        let h = self.h;
        let truth = channels(x);
        let sigma = self.spec.sigmas();
        let mut fresh = [false; 12];
        for i in 0..12 {
            let (walk, latency) = if i < 6 {
                (self.spec.eta_bias_walk[i], self.spec.eta_latency[i])
            } else {
                (self.spec.nu_bias_walk[i - 6], self.spec.nu_latency[i - 6])
            };
            // The bias walks every period, whether or not a sample is due.
            let w: f64 = self.rng.sample(StandardNormal);
            self.bias[i] += walk * h.sqrt() * w;
            let noise: f64 = self.rng.sample(StandardNormal);
            let lost: f64 = self.rng.random();
            if !self.started {
                // The first reading: every channel, the state at t.
                self.held[i] = truth[i] + self.bias[i] + sigma[i] * noise;
                self.taken[i] = t;
                let phase = self.spec.phase(i);
                self.next_sample[i] = if phase > 0.0 {
                    t + phase
                } else {
                    t + sample_interval(self.spec.channel(i).0, h)
                };
                fresh[i] = true;
                continue;
            }
            if self.next_sample[i] <= t + SAME_INSTANT {
                self.take(i, t, truth[i]);
            }
            // The latest sample delivered by t.
            let mut delivered = None;
            while let Some((s, v)) = self.transit[i][0] {
                if s + latency > t + SAME_INSTANT {
                    break;
                }
                delivered = Some((s, v));
                self.transit[i] = [self.transit[i][1], None];
            }
            if let Some((s, v)) = delivered
                && lost >= self.spec.dropout
            {
                self.held[i] = v + self.bias[i] + sigma[i] * noise;
                self.taken[i] = s;
                fresh[i] = true;
            }
        }
        self.started = true;
        let reading = Reading {
            eta: Eta::from_vector(Vector6::from_column_slice(&self.held[..6])),
            nu: Nu::from_vector(Vector6::from_column_slice(&self.held[6..])),
            fresh,
            age: core::array::from_fn(|i| (t - self.taken[i]).max(0.0)),
        };
        if self.spec.delay {
            let out = self.delayed.map_or(reading, |mut r| {
                // One period older now.
                r.age = r.age.map(|a| a + h);
                r
            });
            self.delayed = Some(reading);
            out
        } else {
            reading
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still() -> State {
        State::new(Eta::new(1.0, 2.0, 3.0, 0.1, 0.2, 0.3), Nu::zeros())
    }

    #[test]
    fn white_noise_has_the_stated_sigma_and_slow_channels_hold() {
        let mut spec = SensorSpec::typical(1.0, 3);
        spec.eta_rate[0] = 1.0; // 1 Hz at h = 0.1 s: a new x every 10 periods
        let mut s = SensorSuite::new(&spec, 0.1);
        let (mut sum, mut sq, mut fresh_x) = (0.0, 0.0, 0i32);
        let n = 20_000;
        let mut last_x = f64::NAN;
        for k in 0..n {
            let r = s.read(f64::from(k) * 0.1, &still());
            let e = r.eta.as_vector()[2] - 3.0;
            sum += e;
            sq += e * e;
            if r.fresh[0] {
                fresh_x += 1;
            } else {
                assert_eq!(r.eta.as_vector()[0], last_x, "a stale channel holds");
            }
            last_x = r.eta.as_vector()[0];
        }
        let sd = (sq / f64::from(n) - (sum / f64::from(n)).powi(2)).sqrt();
        assert!((sd - 0.01).abs() < 0.0005, "σ = {sd}");
        assert!((fresh_x - n / 10).abs() <= 1, "{fresh_x} fresh x samples");
    }

    #[test]
    fn the_bias_walk_grows_like_the_square_root_of_time() {
        let mut spec = SensorSpec::typical(0.0, 1);
        spec.nu_bias_walk = [0.01; 6];
        // Over many independent channels-runs, Var(bias(T)) = walk² T.
        let (mut sq, runs) = (0.0, 400);
        for seed in 0..runs {
            spec.seed = seed;
            let mut s = SensorSuite::new(&spec, 0.1);
            let mut r = s.read(0.0, &still());
            for k in 1..=1000 {
                r = s.read(f64::from(k) * 0.1, &still());
            }
            sq += r.nu.as_vector().norm_squared() / 6.0;
        }
        let var = sq / f64::from(runs as u32);
        let expected = 0.01f64.powi(2) * 100.1;
        assert!((var / expected - 1.0).abs() < 0.15, "{var} vs {expected}");
    }

    #[test]
    fn dropouts_lose_the_stated_fraction_and_the_delay_shifts_by_one_period() {
        let mut spec = SensorSpec::typical(0.0, 9);
        spec.dropout = 0.25;
        let mut s = SensorSuite::new(&spec, 0.1);
        let mut lost = 0;
        for k in 0..10_000 {
            let r = s.read(f64::from(k) * 0.1, &still());
            lost += usize::from(!r.fresh[7]);
        }
        assert!((lost as f64 / 10_000.0 - 0.25).abs() < 0.02, "{lost}");
        let mut spec = SensorSpec::typical(0.0, 9);
        spec.delay = true;
        let mut s = SensorSuite::new(&spec, 0.1);
        let a = State::new(Eta::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0), Nu::zeros());
        let b = State::new(Eta::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0), Nu::zeros());
        assert_eq!(s.read(0.0, &a).eta.x(), 1.0);
        assert_eq!(s.read(0.1, &b).eta.x(), 1.0, "one period old");
        assert_eq!(s.read(0.2, &b).eta.x(), 2.0);
    }

    /// x = t along a line: a sample's value is the instant it was taken.
    fn moving(t: f64) -> State {
        State::new(
            Eta::new(t, 0.0, 0.0, 0.0, 0.0, 0.0),
            Nu::new(t, 0.0, 0.0, 0.0, 0.0, 0.0),
        )
    }

    /// Drives a suite as the loop does: read at t_n, then the samples inside the period.
    fn drive(spec: &SensorSpec, periods: u32) -> Vec<Reading> {
        let h = 0.1;
        let mut s = SensorSuite::new(spec, h);
        (0..periods)
            .map(|n| {
                let t = f64::from(n) * h;
                let r = s.read(t, &moving(t));
                while let Some(at) = s.pending_sample(t + 1e-9, t + h - 1e-9) {
                    s.capture(at, &moving(at));
                }
                r
            })
            .collect()
    }

    #[test]
    fn an_off_grid_channel_is_sampled_at_its_own_instants_and_aged() {
        // x at 4 Hz, 0.1 s latency: sample 0.25 delivered 0.35, read at 0.4 (age 0.15); sample
        // 0.5 delivered 0.6, read at 0.6 (age 0.1). u at 5 Hz, phase 0.05, latency 4 ms:
        // sampled at 0.05, 0.25, …, delivered by 0.054, …: every value 0.05 s old when read.
        let mut spec = SensorSpec::typical(0.0, 2);
        spec.eta_rate[0] = 4.0;
        spec.eta_latency[0] = 0.1;
        spec.nu_rate[0] = 5.0;
        spec.nu_phase[0] = 0.05;
        spec.nu_latency[0] = DVL_LATENCY;
        spec.validate(0.1).expect("valid");
        let readings = drive(&spec, 30);
        let fresh_x: Vec<(usize, f64, f64)> = readings
            .iter()
            .enumerate()
            .filter(|(_, r)| r.fresh[0])
            .map(|(n, r)| (n, r.eta.x(), r.age[0]))
            .collect();
        let expected = [
            (0, 0.0, 0.0),
            (4, 0.25, 0.15),
            (6, 0.5, 0.1),
            (9, 0.75, 0.15),
        ];
        for ((n, v, a), (en, ev, ea)) in fresh_x.iter().zip(expected) {
            assert_eq!(*n, en);
            assert!(
                (v - ev).abs() < 1e-12 && (a - ea).abs() < 1e-9,
                "{n}: {v}, {a}"
            );
        }
        assert_eq!(fresh_x.len(), 12, "{fresh_x:?}");
        for (n, r) in readings.iter().enumerate().skip(1) {
            let t = n as f64 * 0.1;
            // Held or fresh, the value is the state at t − age.
            assert!((r.eta.x() - (t - r.age[0])).abs() < 1e-9, "x at {t}");
            assert!(
                (r.nu.as_vector()[0] - (t - r.age[6])).abs() < 1e-9,
                "u at {t}"
            );
            if r.fresh[6] {
                assert!(
                    (r.age[6] - 0.05).abs() < 1e-9,
                    "u's age at {t}: {}",
                    r.age[6]
                );
            }
            assert!(r.fresh[1] && r.age[1] == 0.0, "y at the control rate");
        }
        assert_eq!(
            readings.iter().filter(|r| r.fresh[6]).count(),
            16,
            "the start and 15 samples"
        );
    }

    #[test]
    fn latencies_and_phases_beyond_the_interval_or_not_finite_are_refused() {
        let mut spec = SensorSpec::typical(0.0, 2);
        spec.eta_rate[0] = 1.0;
        spec.eta_latency[0] = 1.0;
        assert!(spec.validate(0.1).is_ok(), "a latency of one interval");
        spec.eta_latency[0] = 1.2;
        let (field, problem) = spec.validate(0.1).expect_err("beyond the interval");
        assert_eq!(field, "sensors.eta_latency[0]");
        assert!(
            problem.contains("1.2") && problem.contains("interval 1"),
            "{problem}"
        );
        let mut spec = SensorSpec::typical(0.0, 2);
        spec.nu_latency[2] = 0.15;
        let (field, _) = spec
            .validate(0.1)
            .expect_err("beyond h at the control rate");
        assert_eq!(field, "sensors.nu_latency[2]");
        let mut spec = SensorSpec::typical(0.0, 2);
        spec.nu_phase[1] = f64::NAN;
        assert_eq!(
            spec.validate(0.1).expect_err("NaN").0,
            "sensors.nu_phase[1]"
        );
        spec.nu_phase[1] = -0.01;
        assert_eq!(
            spec.validate(0.1).expect_err("negative").0,
            "sensors.nu_phase[1]"
        );
        spec.nu_phase[1] = 0.1;
        assert_eq!(
            spec.validate(0.1).expect_err("a whole interval").0,
            "sensors.nu_phase[1]"
        );
    }
}
