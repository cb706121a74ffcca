//! The vehicle's clock against the companion computer's monotonic clock: each message's age on
//! arrival, and a reboot when the vehicle's boot time goes backwards.
//!
//! ArduSub stamps its telemetry with the time since it booted (`time_boot_ms`). The two clocks
//! differ by an unknown offset plus the link's latency; the fastest message seen so far is taken
//! as the one with no latency (the offset is the least `received − boot_time`), so an age is the
//! latency beyond the fastest one — a lower bound of the true age, exact when the link's minimum
//! latency is zero. The offset may creep up by `drift` seconds per second (the two crystals'
//! difference, 100 ppm by default), so that a vehicle clock running slow does not age every
//! later message without bound.

use thiserror::Error;

/// The largest reorder tolerance (s): a vehicle that reboots within this after its last message
/// is still seen rebooting, since a boot takes longer.
pub const MAX_REORDER_TOLERANCE: f64 = 10.0;

/// The largest drift allowance (s/s): 1 %, far beyond two crystals' difference.
pub const MAX_DRIFT: f64 = 0.01;

/// What one message's time stamp says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stamp {
    /// Its age on arrival (s, ≥ 0).
    Aged {
        /// Seconds.
        age: f64,
    },
    /// The vehicle's boot time went back by more than the tolerance: it rebooted (the clock
    /// starts again from this message, which is `age` 0).
    Reboot {
        /// The boot time before (s).
        before: f64,
        /// The boot time now (s).
        now: f64,
    },
}

/// Why a clock was refused.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ClockError {
    /// A setting outside its range.
    #[error("clock: `{field}` must lie in [0, {max}], got {value}")]
    Setting {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The largest value accepted.
        max: f64,
    },
    /// A time stamp is not finite.
    #[error("clock: a time stamp is not finite (boot time {boot_time}, received {received})")]
    NonFinite {
        /// The vehicle's time (s).
        boot_time: f64,
        /// The local time (s).
        received: f64,
    },
}

/// The vehicle's clock as seen from the companion computer.
#[derive(Clone, Debug)]
pub struct VehicleClock {
    reorder_tolerance: f64,
    drift: f64,
    offset: Option<(f64, f64)>,
    last_boot: Option<f64>,
}

impl VehicleClock {
    /// A clock that takes a boot time more than `reorder_tolerance` seconds older than the newest
    /// for a reboot (UDP may reorder messages by less) and lets the offset creep by `drift` s/s.
    ///
    /// # Errors
    /// A setting that is negative, not finite, or beyond its bound: a reorder tolerance over
    /// [`MAX_REORDER_TOLERANCE`] would hide a reboot, a drift over [`MAX_DRIFT`] would let the
    /// ages of a delayed link fade away.
    pub fn new(reorder_tolerance: f64, drift: f64) -> Result<Self, ClockError> {
        for (field, value, max) in [
            (
                "reorder_tolerance",
                reorder_tolerance,
                MAX_REORDER_TOLERANCE,
            ),
            ("drift", drift, MAX_DRIFT),
        ] {
            if !(value.is_finite() && (0.0..=max).contains(&value)) {
                return Err(ClockError::Setting { field, value, max });
            }
        }
        Ok(Self {
            reorder_tolerance,
            drift,
            offset: None,
            last_boot: None,
        })
    }

    /// A message stamped `boot_time` (s, the vehicle's) that arrived at `received` (s, the local
    /// monotonic clock).
    ///
    /// # Errors
    /// A time that is not finite.
    pub fn stamp(&mut self, boot_time: f64, received: f64) -> Result<Stamp, ClockError> {
        if !(boot_time.is_finite() && received.is_finite()) {
            return Err(ClockError::NonFinite {
                boot_time,
                received,
            });
        }
        if let Some(last) = self.last_boot
            && boot_time < last - self.reorder_tolerance
        {
            self.offset = Some((received - boot_time, received));
            self.last_boot = Some(boot_time);
            return Ok(Stamp::Reboot {
                before: last,
                now: boot_time,
            });
        }
        self.last_boot = Some(self.last_boot.map_or(boot_time, |l| l.max(boot_time)));
        let seen = received - boot_time;
        let offset = match self.offset {
            None => seen,
            Some((o, at)) => (o + self.drift * (received - at).max(0.0)).min(seen),
        };
        self.offset = Some((offset, received));
        Ok(Stamp::Aged {
            age: (seen - offset).max(0.0),
        })
    }
}

impl Default for VehicleClock {
    /// Reordering up to 1 s, 100 ppm of drift.
    fn default() -> Self {
        Self {
            reorder_tolerance: 1.0,
            drift: 1e-4,
            offset: None,
            last_boot: None,
        }
    }
}
