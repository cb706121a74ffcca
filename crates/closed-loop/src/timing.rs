//! The loop's timing: when each command reaches the vehicle (input delay, jitter) and the
//! commands in flight.

use serde::{Deserialize, Serialize};
use vehicle_dynamics::Vector6;

/// The loop's timing: when each command reaches the vehicle. τ_n, computed at t_n, acts from
/// t_n + δ_n until the next command arrives (the plant integrated piecewise inside the period:
/// exact zero-order hold with the switch), with δ_n = `input_delay` + `jitter` × U[0, 1) drawn per
/// period. Commands keep their order (a command cannot overtake the one before it).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingSpec {
    /// The input delay δ (s), 0 ≤ δ; δ + jitter ≤ [`MAX_INPUT_DELAY_PERIODS`] periods.
    #[serde(default)]
    pub input_delay: f64,
    /// The jitter bound (s): δ_n is drawn uniformly in [δ, δ + jitter) each period. 0 = none.
    #[serde(default)]
    pub jitter: f64,
    /// Seed of the jitter's ChaCha8 generator (its own stream: noise and sensors unchanged).
    #[serde(default)]
    pub seed: u64,
}

/// The longest input delay (δ + jitter) a scenario may state, in control periods.
pub const MAX_INPUT_DELAY_PERIODS: f64 = 10.0;

impl TimingSpec {
    /// No delay: today's loop, bit for bit.
    pub fn is_none(&self) -> bool {
        self.input_delay == 0.0 && self.jitter == 0.0
    }

    /// A constant input delay of `delay` seconds.
    pub fn delay(delay: f64) -> Self {
        Self {
            input_delay: delay,
            ..Self::default()
        }
    }

    /// What is wrong with the values as a scenario states them at control period `h`, if
    /// anything: (field, problem). A scenario's delay is bounded by
    /// [`MAX_INPUT_DELAY_PERIODS`] of its period.
    ///
    /// # Errors
    /// The field and the value.
    pub fn validate(&self, h: f64) -> Result<(), (String, String)> {
        self.check_values()?;
        let total = self.input_delay + self.jitter;
        let bound = MAX_INPUT_DELAY_PERIODS * h;
        if total > bound {
            return Err((
                "timing.input_delay".into(),
                format!(
                    "input_delay + jitter = {total} s exceeds the bound of {MAX_INPUT_DELAY_PERIODS} periods = {bound} s"
                ),
            ));
        }
        Ok(())
    }
}

impl TimingSpec {
    /// Whether the delay and the jitter are finite and ≥ 0: (field, problem) if not.
    ///
    /// # Errors
    /// The field and the value.
    pub fn check_values(&self) -> Result<(), (String, String)> {
        for (name, v) in [("input_delay", self.input_delay), ("jitter", self.jitter)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    format!("timing.{name}"),
                    format!("must be finite and ≥ 0 (s), got {v}"),
                ));
            }
        }
        Ok(())
    }

    /// The most commands in flight at once at period `h` (the loop's buffer, allocated once).
    pub(crate) fn in_flight_capacity(&self, h: f64) -> usize {
        let periods = ((self.input_delay + self.jitter) / h).ceil();
        (periods as usize).saturating_add(2).max(MIN_IN_FLIGHT)
    }
}

/// The longest input delay (δ + jitter) a loop accepts, in periods of its law: it sizes the
/// buffer of commands in flight.
pub const MAX_LOOP_DELAY_PERIODS: f64 = 1000.0;

/// The smallest buffer of commands in flight.
const MIN_IN_FLIGHT: usize = 16;

/// The commands in flight: (arrival offset from the start of the current period, τ), oldest
/// first, in a buffer allocated once.
pub(crate) struct InFlight {
    queue: Vec<(f64, Vector6)>,
    capacity: usize,
    active: Vector6,
}

impl InFlight {
    /// At most `capacity` commands in flight (the pieces of a period: at most `capacity` + 1).
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            queue: Vec::with_capacity(capacity),
            capacity,
            active: Vector6::zeros(),
        }
    }

    /// The pieces of constant input over [0, h) of the period that starts now, after `tau`
    /// was sent with arrival offset `arrival` (≥ the previous arrival); `out` gets
    /// (start, end, τ) with exact 0 and h at the ends.
    pub(crate) fn pieces(
        &mut self,
        tau: Vector6,
        arrival: f64,
        h: f64,
        out: &mut Vec<(f64, f64, Vector6)>,
    ) {
        out.clear();
        let last = self.queue.last().map_or(0.0, |(a, _)| *a);
        if self.queue.len() < self.capacity {
            self.queue.push((arrival.max(last), tau));
        }
        let mut start = 0.0;
        while let Some(&(a, t)) = self.queue.first() {
            if a >= h {
                break;
            }
            if a > start {
                out.push((start, a, self.active));
                start = a;
            }
            self.active = t;
            self.queue.remove(0);
        }
        out.push((start, h, self.active));
        for (a, _) in &mut self.queue {
            *a -= h;
        }
    }
}
