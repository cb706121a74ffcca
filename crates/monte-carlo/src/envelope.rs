//! The ‖η̃‖(t) envelope: a fixed-size per-sample log-histogram, added across runs and shards.

use crate::MonteCarloError;
use crate::error::read_json;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The envelope of ‖η̃‖(t): per sample, a histogram over log₁₀‖η̃‖ ∈ [−16, 2) in 10 bins per
/// decade, plus an underflow and an overflow bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Samples per run.
    pub steps: usize,
    /// The sampling period (s).
    pub period: f64,
    /// counts[k * BINS + b].
    pub counts: Vec<u32>,
}

const LOG_MIN: f64 = -16.0;
const PER_DECADE: f64 = 10.0;
const BINS: usize = 182;

/// The most samples per run the envelope holds (182 four-byte bins each: ≤ 255 MB).
pub const MAX_ENVELOPE_STEPS: usize = 350_000;

impl Envelope {
    pub(crate) fn new(steps: usize, period: f64) -> Self {
        Self {
            steps,
            period,
            counts: vec![0; steps * BINS],
        }
    }
    fn bin(x: f64) -> usize {
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        let b = ((x.log10() - LOG_MIN) * PER_DECADE).floor();
        if b < 0.0 {
            0
        } else {
            ((b as usize) + 1).min(BINS - 1)
        }
    }
    pub(crate) fn add(&mut self, k: usize, x: f64) {
        if let Some(c) = self.counts.get_mut(k * BINS + Self::bin(x))
            && k < self.steps
        {
            *c = c.saturating_add(1);
        }
    }
    /// What is wrong with an envelope read from a file, if anything.
    pub(crate) fn check(&self) -> Result<(), String> {
        if self.steps > MAX_ENVELOPE_STEPS {
            return Err(format!(
                "the envelope has {} samples, more than {MAX_ENVELOPE_STEPS}",
                self.steps
            ));
        }
        if self.counts.len() != self.steps * BINS {
            return Err(format!(
                "the envelope holds {} counts, not {} samples × {BINS} bins",
                self.counts.len(),
                self.steps
            ));
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(format!("the envelope's period is {}", self.period));
        }
        Ok(())
    }
    pub(crate) fn merge(&mut self, other: &Self) -> Result<(), MonteCarloError> {
        if other.steps != self.steps {
            return Err(MonteCarloError::Shards(format!(
                "envelopes of different lengths ({} and {} samples)",
                self.steps, other.steps
            )));
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a = a.saturating_add(*b);
        }
        Ok(())
    }
    /// The q-quantile of ‖η̃‖ at sample k (bin centre), None without data.
    pub fn quantile(&self, k: usize, q: f64) -> Option<f64> {
        let row = self.counts.get(k * BINS..(k + 1) * BINS)?;
        let total: u64 = row.iter().map(|&c| u64::from(c)).sum();
        if total == 0 {
            return None;
        }
        let target = (q * total as f64).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (b, &c) in row.iter().enumerate() {
            acc += u64::from(c);
            if acc >= target {
                let centre = if b == 0 {
                    LOG_MIN - 0.05
                } else {
                    LOG_MIN + (b as f64 - 0.5) / PER_DECADE
                };
                return Some(10f64.powf(centre));
            }
        }
        None
    }
}

impl Checkpoint {
    /// Reads and checks a `checkpoint.json`.
    pub(crate) fn read(path: &Path) -> Result<Self, MonteCarloError> {
        let ck: Self = read_json(path)?;
        ck.envelope
            .check()
            .map_err(|message| MonteCarloError::Malformed {
                path: path.to_owned(),
                message,
            })?;
        Ok(ck)
    }
}

/// What a sweep folder's `checkpoint.json` holds: the complete rows of `runs.csv` and the
/// envelope so far.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Checkpoint {
    /// Rows of runs.csv (after the header) that are complete.
    pub(crate) rows: usize,
    pub(crate) envelope: Envelope,
}
