//! The figures of merit of a run (`summary.json`).

use crate::band::{Settling, settling};
use crate::records::{ActuationRecord, Record, RunResult, Stop};
use serde::Serialize;
use sg_adaptive::Branch;

/// Median and maximum of a quantity over a window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stat {
    /// Median.
    pub median: f64,
    /// Maximum.
    pub max: f64,
}

impl Stat {
    /// The median and maximum of `v` (None when empty).
    pub fn of(mut v: Vec<f64>) -> Option<Self> {
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self {
            median: v[v.len() / 2],
            max: v[v.len() - 1],
        })
    }
}

/// How often each τ₂ branch was taken in a window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BranchStats {
    /// Steps on the optimal branch (27).
    pub optimal: usize,
    /// Steps on the suboptimal branch (42).
    pub suboptimal: usize,
    /// Of those, steps whose discriminant was rounding noise.
    pub noise: usize,
    /// Fraction of optimal steps among the optimal and suboptimal ones.
    pub optimal_fraction: f64,
    /// Switches between the branches per second.
    pub switches_per_second: f64,
}

impl BranchStats {
    fn of(records: &[Record], h: f64) -> Self {
        let mut s = Self::default();
        let mut prev = None;
        let mut switches = 0;
        for r in records {
            match r.branch {
                Some(Branch::Optimal) => s.optimal += 1,
                Some(Branch::Suboptimal) => s.suboptimal += 1,
                _ => {}
            }
            if r.discriminant_is_noise {
                s.noise += 1;
            }
            if let (Some(p), Some(b)) = (prev, r.branch)
                && p != b
            {
                switches += 1;
            }
            prev = r.branch;
        }
        let n = s.optimal + s.suboptimal;
        s.optimal_fraction = if n > 0 {
            s.optimal as f64 / n as f64
        } else {
            f64::NAN
        };
        let duration = records.len() as f64 * h;
        s.switches_per_second = if duration > 0.0 {
            switches as f64 / duration
        } else {
            f64::NAN
        };
        s
    }
}

/// Steady-state figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Steady {
    /// The window starts here (s): the end of the transient, or 10 s if it never ended.
    pub from: f64,
    /// ‖η̃‖.
    pub eta_err: Stat,
    /// ‖ṽ‖.
    pub v_err: Stat,
    /// Q.
    pub q: Stat,
    /// ‖η̃‖ while the reference moves (|η̇_r| > 1 mm/s).
    pub eta_err_moving: Option<Stat>,
    /// ‖η̃‖ while the reference holds still.
    pub eta_err_holding: Option<Stat>,
}

/// What the thrusters did over a run (scenarios with `actuators`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ThrustStats {
    /// Fraction of the periods with at least one thruster at a limit (allocation).
    pub limited_fraction: f64,
    /// The same after the first 10 s (the adaptation phase excluded).
    pub limited_fraction_after_10s: f64,
    /// max |fᵢ| over the thrusters and periods (period means, N).
    pub peak_thrust: f64,
    /// RMS thrust over the thrusters and periods (N).
    pub rms_thrust: f64,
    /// RMS over the periods of ‖τ_applied − τ_commanded‖ (N, N m together).
    pub wrench_error_rms: f64,
    /// The same after the first 10 s.
    pub wrench_error_rms_after_10s: f64,
    /// max ‖τ_applied − τ_commanded‖.
    pub wrench_error_max: f64,
}

impl ThrustStats {
    /// The statistics of `records` on `thrusters` thrusters (None when there are no records).
    pub fn of(records: &[ActuationRecord], thrusters: usize) -> Option<Self> {
        if records.is_empty() || thrusters == 0 {
            return None;
        }
        let err = |r: &ActuationRecord| {
            (0..6)
                .map(|i| (r.applied[i] - r.commanded[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let rms = |v: &mut dyn Iterator<Item = f64>| {
            let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
            if n == 0 {
                f64::NAN
            } else {
                (sum / n as f64).sqrt()
            }
        };
        let late: Vec<&ActuationRecord> = records.iter().filter(|r| r.t >= 10.0).collect();
        let fraction = |rs: &mut dyn Iterator<Item = &ActuationRecord>| {
            let (hit, n) = rs.fold((0usize, 0usize), |(h, n), r| {
                (h + usize::from(r.at_limit != 0), n + 1)
            });
            if n == 0 {
                f64::NAN
            } else {
                hit as f64 / n as f64
            }
        };
        Some(Self {
            limited_fraction: fraction(&mut records.iter()),
            limited_fraction_after_10s: fraction(&mut late.iter().copied()),
            peak_thrust: records
                .iter()
                .flat_map(|r| r.thrust[..thrusters].iter())
                .fold(0.0, |m, f| f64::max(m, f.abs())),
            rms_thrust: rms(&mut records
                .iter()
                .flat_map(|r| r.thrust[..thrusters].iter().copied())),
            wrench_error_rms: rms(&mut records.iter().map(err)),
            wrench_error_rms_after_10s: rms(&mut late.iter().map(|r| err(r))),
            wrench_error_max: records.iter().map(err).fold(0.0, f64::max),
        })
    }
}

/// The summary of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// How the run ended.
    pub outcome: Stop,
    /// Samples recorded.
    pub samples: usize,
    /// The residual band of ‖η̃‖ used for the transient.
    pub residual_band: f64,
    /// The time after which ‖η̃‖, smoothed by a 1 s running median, enters the band and stays in
    /// it (None: it does not, or the run did not complete; see `settling`).
    pub transient: Option<f64>,
    /// When the smoothed ‖η̃‖ settled into the band, or why not ([`crate::band::settling`]).
    pub settling: Settling,
    /// The first time ‖η̃‖ < 1e-2, 1e-3 and 1e-4.
    pub first_below: [Option<f64>; 3],
    /// Steady-state figures (None if the run ended before the window).
    pub steady: Option<Steady>,
    /// Branch statistics in the transient.
    pub branches_transient: BranchStats,
    /// Branch statistics in the steady state.
    pub branches_steady: BranchStats,
    /// Branch statistics in the first 10 s (the paper's "adaptation phase", its Figs. 3–4 left).
    pub branches_first_10s: BranchStats,
    /// Branch statistics after 10 s (the "stationary phase").
    pub branches_after_10s: BranchStats,
    /// max ‖τ‖.
    pub peak_tau: f64,
    /// ∫ τᵀτ dt (N² s).
    pub control_energy: f64,
    /// The thrusters' figures (scenarios with `actuators` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust: Option<ThrustStats>,
}

/// The summary of a run with residual band `band`.
pub fn summarise(run: &RunResult, band: f64) -> Summary {
    let r = &run.records;
    let h = run.h;
    let completed = matches!(run.outcome, Stop::Completed);
    let times: Vec<f64> = r.iter().map(|x| x.t).collect();
    let errors: Vec<f64> = r.iter().map(|x| x.eta_err).collect();
    let settled = settling(&times, &errors, h, band);
    let transient = match settled {
        Settling::Settled { at } if completed => Some(at),
        _ => None,
    };
    let first_below = [1e-2, 1e-3, 1e-4].map(|b| r.iter().find(|x| x.eta_err < b).map(|x| x.t));
    let from = transient.unwrap_or(10.0);
    let split = r.iter().position(|x| x.t >= from).unwrap_or(r.len());
    let (head, tail) = r.split_at(split);
    let steady = Stat::of(tail.iter().map(|x| x.eta_err).collect()).map(|eta_err| Steady {
        from,
        eta_err,
        v_err: Stat::of(tail.iter().map(|x| x.v_err).collect()).unwrap_or(eta_err),
        q: Stat::of(tail.iter().map(|x| x.q).collect()).unwrap_or(eta_err),
        eta_err_moving: Stat::of(
            tail.iter()
                .filter(|x| x.ref_speed > 1e-3)
                .map(|x| x.eta_err)
                .collect(),
        ),
        eta_err_holding: Stat::of(
            tail.iter()
                .filter(|x| x.ref_speed <= 1e-3)
                .map(|x| x.eta_err)
                .collect(),
        ),
    });
    let ten = r.iter().position(|x| x.t >= 10.0).unwrap_or(r.len());
    let tau_sq = |x: &Record| x.tau.iter().map(|v| v * v).sum::<f64>();
    Summary {
        outcome: run.outcome.clone(),
        samples: r.len(),
        residual_band: band,
        transient,
        settling: settled,
        first_below,
        steady,
        branches_transient: BranchStats::of(head, h),
        branches_steady: BranchStats::of(tail, h),
        branches_first_10s: BranchStats::of(&r[..ten], h),
        branches_after_10s: BranchStats::of(&r[ten..], h),
        peak_tau: r.iter().map(|x| tau_sq(x).sqrt()).fold(0.0, f64::max),
        control_energy: r.iter().map(|x| tau_sq(x) * h).sum(),
        thrust: ThrustStats::of(&run.actuation, run.thrusters),
    }
}
