//! Sensor models for the closed loop: per-channel white noise and a bias random walk, sample
//! rates below the control rate with the last sample held, dropouts, and an optional one-period
//! computation delay (`../shared/vehicles.md` §4 for typical levels).

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use sg_adaptive::estimation::Reading;
use vehicle_dynamics::{Eta, Nu, State, Vector6};

/// The sensors of a scenario (12 channels: η = x, y, z, φ, θ, ψ, then ν = u, v, w, p, q, r).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
    /// Probability that a due sample is lost (the channel holds its last value), in [0, 1).
    #[serde(default)]
    pub dropout: f64,
    /// τ_n is computed from the reading of t_{n−1} (a one-period computation delay).
    #[serde(default)]
    pub delay: bool,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

/// The typical ROV levels of the report's noise study (`../shared/vehicles.md` §4): 1 cm,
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
            dropout: 0.0,
            delay: false,
            seed,
        }
    }

    /// A realistic suite (vehicles.md §4): USBL x, y 0.3 m at 1 Hz; depth 1 cm at 10 Hz; attitude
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
            dropout: 0.01,
            delay: false,
            seed,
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

    /// What is wrong with the values, if anything: (field, problem).
    ///
    /// # Errors
    /// The field and the value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (name, v) in [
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
        if !(self.dropout.is_finite() && (0.0..1.0).contains(&self.dropout)) {
            return Err((
                "sensors.dropout".into(),
                format!("must lie in [0, 1), got {}", self.dropout),
            ));
        }
        Ok(())
    }
}

/// The sensors' state over a run.
#[derive(Debug)]
pub struct SensorSuite {
    spec: SensorSpec,
    rng: ChaCha8Rng,
    bias: [f64; 12],
    held: [f64; 12],
    next_due: [f64; 12],
    started: bool,
    delayed: Option<Reading>,
}

impl SensorSuite {
    /// The sensors of `spec` (validated by the scenario).
    pub fn new(spec: &SensorSpec) -> Self {
        Self {
            spec: spec.clone(),
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            bias: [0.0; 12],
            held: [0.0; 12],
            next_due: [0.0; 12],
            started: false,
            delayed: None,
        }
    }

    /// The reading the controller gets at t (one period old with `delay`), from the true state.
    /// `h` is the control period (for the bias walk and the sample schedule).
    pub fn read(&mut self, t: f64, x: &State, h: f64) -> Reading {
        let truth: [f64; 12] = core::array::from_fn(|i| {
            if i < 6 {
                x.eta.as_vector()[i]
            } else {
                x.nu.as_vector()[i - 6]
            }
        });
        let sigma = self.spec.sigmas();
        let mut fresh = [false; 12];
        for i in 0..12 {
            let (walk, rate) = if i < 6 {
                (self.spec.eta_bias_walk[i], self.spec.eta_rate[i])
            } else {
                (self.spec.nu_bias_walk[i - 6], self.spec.nu_rate[i - 6])
            };
            // The bias walks every period, whether or not a sample is due.
            let w: f64 = self.rng.sample(StandardNormal);
            self.bias[i] += walk * h.sqrt() * w;
            let noise: f64 = self.rng.sample(StandardNormal);
            let lost: f64 = self.rng.random();
            let due = !self.started || rate <= 0.0 || t + 1e-9 >= self.next_due[i];
            if due {
                if rate > 0.0 {
                    self.next_due[i] = if self.started {
                        self.next_due[i] + 1.0 / rate
                    } else {
                        t + 1.0 / rate
                    };
                }
                if !self.started || lost >= self.spec.dropout {
                    self.held[i] = truth[i] + self.bias[i] + sigma[i] * noise;
                    fresh[i] = true;
                }
            }
        }
        self.started = true;
        let reading = Reading {
            eta: Eta::from_vector(Vector6::from_column_slice(&self.held[..6])),
            nu: Nu::from_vector(Vector6::from_column_slice(&self.held[6..])),
            fresh,
        };
        if self.spec.delay {
            let out = self.delayed.unwrap_or(reading);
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
        let mut s = SensorSuite::new(&spec);
        let (mut sum, mut sq, mut fresh_x) = (0.0, 0.0, 0i32);
        let n = 20_000;
        let mut last_x = f64::NAN;
        for k in 0..n {
            let r = s.read(f64::from(k) * 0.1, &still(), 0.1);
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
            let mut s = SensorSuite::new(&spec);
            let mut r = s.read(0.0, &still(), 0.1);
            for k in 1..=1000 {
                r = s.read(f64::from(k) * 0.1, &still(), 0.1);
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
        let mut s = SensorSuite::new(&spec);
        let mut lost = 0;
        for k in 0..10_000 {
            let r = s.read(f64::from(k) * 0.1, &still(), 0.1);
            lost += usize::from(!r.fresh[7]);
        }
        assert!((lost as f64 / 10_000.0 - 0.25).abs() < 0.02, "{lost}");
        let mut spec = SensorSpec::typical(0.0, 9);
        spec.delay = true;
        let mut s = SensorSuite::new(&spec);
        let a = State::new(Eta::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0), Nu::zeros());
        let b = State::new(Eta::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0), Nu::zeros());
        assert_eq!(s.read(0.0, &a, 0.1).eta.x(), 1.0);
        assert_eq!(s.read(0.1, &b, 0.1).eta.x(), 1.0, "one period old");
        assert_eq!(s.read(0.2, &b, 0.1).eta.x(), 2.0);
    }
}
