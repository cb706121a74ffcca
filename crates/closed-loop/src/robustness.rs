//! Robustness measured in simulation: the delay margin (bisection over the input delay) and the
//! largest initial offset a law recovers from, for any [`ControlLaw`].
//!
//! A run **flies** when it completes the path and its pose error settles: max ‖η̃‖ over the
//! second half of the run ≤ [`SETTLED_ERROR`] (m and rad together). A loop that oscillates
//! without hitting the scenario's divergence limits does not fly. (With sensor noise, judge a run
//! by [`completed`] and its RMSE instead: the noise alone can exceed the bound.)

use crate::law::ControlLaw;
use crate::records::{RunResult, Stop};
use crate::scenario::{RunOptions, Scenario, ScenarioSpec, run_law};
use crate::timing::TimingSpec;

/// The settled-error bound of [`flies`] (m and rad together).
pub const SETTLED_ERROR: f64 = 0.1;

/// Why a [`LawFactory`] could not build its law: any error of the factory's own (a refused
/// configuration, gains out of range, …), boxed.
pub type FactoryError = Box<dyn std::error::Error + Send + Sync>;

/// A law built afresh for each run.
pub type LawFactory<'a> = dyn Fn() -> Result<Box<dyn ControlLaw>, FactoryError> + Sync + 'a;

/// Whether a run completed its path (no divergence limit hit).
pub fn completed(run: &RunResult) -> bool {
    run.outcome == Stop::Completed && !run.records.is_empty()
}

/// Whether a run flew (see the module docs).
pub fn flies(run: &RunResult) -> bool {
    if !completed(run) {
        return false;
    }
    let half = run.records.len() / 2;
    run.records[half..]
        .iter()
        .all(|r| r.eta_err.is_finite() && r.eta_err <= SETTLED_ERROR)
}

/// Runs a fresh law of `make` on `scenario` (lean).
///
/// # Errors
/// The law cannot be built, or the loop cannot be built for it.
pub fn run_fresh(scenario: &Scenario, make: &LawFactory<'_>) -> Result<RunResult, FactoryError> {
    let mut law = make()?;
    Ok(run_law(
        scenario,
        law.as_mut(),
        RunOptions {
            lean: true,
            ..RunOptions::default()
        },
    )?)
}

/// Whether the law flies the scenario edited by `edit` (an edit the scenario refuses does not fly).
fn flies_with(
    scenario: &Scenario,
    make: &LawFactory<'_>,
    edit: impl FnOnce(&mut ScenarioSpec),
) -> bool {
    let Ok(s) = scenario.with_spec(edit) else {
        return false;
    };
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_fresh(&s, make).is_ok_and(|r| flies(&r))
    }))
    .unwrap_or(false)
}

/// The largest x in [0, limit] such that `ok` holds on the whole grid 0, step, 2·step, … up to
/// x, refined by bisection to `tolerance` between the last grid point that holds and the first
/// that fails. None when `ok(0)` fails; `limit` when no grid point fails.
pub fn largest_passing(
    ok: impl Fn(f64) -> bool,
    step: f64,
    limit: f64,
    tolerance: f64,
) -> Option<f64> {
    if !ok(0.0) {
        return None;
    }
    let mut last = 0.0;
    let mut i = 1u32;
    loop {
        let x = (f64::from(i) * step).min(limit);
        if !ok(x) {
            let (mut a, mut b) = (last, x);
            while b - a > tolerance {
                let m = 0.5 * (a + b);
                if ok(m) {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Some(a);
        }
        last = x;
        if x >= limit {
            return Some(limit);
        }
        i += 1;
    }
}

/// The simulated delay margin: the largest input delay δ ≤ `limit` (s) such that the law flies
/// `scenario` with every delay on the 10 ms grid up to δ (refined to 2.5 ms). None when it does
/// not fly without delay. The scenario's own timing is replaced.
pub fn simulated_delay_margin(
    scenario: &Scenario,
    make: &LawFactory<'_>,
    limit: f64,
) -> Option<f64> {
    largest_passing(
        |d| flies_with(scenario, make, |s| s.timing = TimingSpec::delay(d)),
        0.01,
        limit,
        2.5e-3,
    )
}

/// The largest initial offset `scale` × `direction` (added to the scenario's own, in [0, limit])
/// from which the law flies, on a grid of `limit`/8 refined to 1/64 of `limit`.
pub fn largest_initial_offset(
    scenario: &Scenario,
    make: &LawFactory<'_>,
    direction: [f64; 6],
    limit: f64,
) -> Option<f64> {
    largest_passing(
        |k| {
            flies_with(scenario, make, |s| {
                for (o, d) in s.initial_offset.iter_mut().zip(direction) {
                    *o += k * d;
                }
            })
        },
        limit / 8.0,
        limit,
        limit / 64.0,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_finds_the_first_failure_of_a_threshold() {
        let m = largest_passing(|x| x < 0.137, 0.01, 1.0, 1e-4).expect("passes at 0");
        assert!((m - 0.137).abs() <= 1e-4, "{m}");
        assert_eq!(largest_passing(|_| true, 0.1, 0.35, 1e-3), Some(0.35));
        assert_eq!(largest_passing(|x| x > 1.0, 0.1, 1.0, 1e-3), None);
    }
}
