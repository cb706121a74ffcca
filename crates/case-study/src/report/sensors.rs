//! The sensor study: the paper's manoeuvre on noisy measurements — a noise sweep for raw
//! measurements and each estimator, the robust modifications of the adaptive law, realistic
//! sensor rates, a computation delay — and one hour of noisy station keeping in a current, where
//! parameter drift would show.

use crate::Error;
use closed_loop::scenario::{EstimatorSpec, PathSpec, Scenario, Segment};
use closed_loop::sensors::SensorSpec;
use closed_loop::{RunOptions, RunResult, Stop, run_scenario};
use figures::{COLORS, Figure, Panel, Series, save};
use serde::Serialize;
use sg_adaptive::Robust;
use sg_adaptive::estimation::EstimatorKind;
use std::path::Path;
use vehicle_dynamics::thrusters::{Allocator, BoxLeastSquares, ThrustModel, ThrusterLayout};

/// The noise levels of the sweep, as multiples of the typical ROV's.
pub const NOISE_SCALES: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];
/// Seeds per noisy cell (the figures are the median over them).
pub const SEEDS: [u64; 3] = [7, 8, 9];
/// The constant-velocity filters' acceleration σ (m/s², rad/s²).
pub const RECOMMENDED_ACCELERATION: f64 = 1.0;
/// The force-input filter's white acceleration σ beyond the known input (its unknown
/// acceleration walks at the default 0.05 per √s).
pub const FORCE_INPUT_ACCELERATION: f64 = 0.01;

/// The recommended robust modification for noisy measurements: σ-modification with σ = 0.01 /s
/// (a time constant of 100 s, long beside the manoeuvre's 205 s of adaptation and short beside
/// an hour of station keeping).
pub fn recommended_robust() -> Robust {
    Robust {
        leakage: 0.01,
        ..Robust::default()
    }
}

/// The projection variant compared: ‖U − U(0)‖ ≤ 10.
pub fn projection_robust() -> Robust {
    Robust {
        projection: Some(10.0),
        ..Robust::default()
    }
}

/// The front-ends compared.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum FrontEnd {
    /// Raw measurements into the controller.
    Raw,
    /// The kinematic (constant-velocity) filter.
    Kinematic,
    /// The filter on the controller's own prediction.
    Model,
    /// The filter with the applied force as a known input and the unknown acceleration as a state.
    ForceInput,
}

impl FrontEnd {
    /// All of them.
    pub const ALL: [Self; 4] = [Self::Raw, Self::Kinematic, Self::Model, Self::ForceInput];
    /// For tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Raw => "raw",
            Self::Kinematic => "kinematic filter",
            Self::Model => "model-based filter",
            Self::ForceInput => "force-input filter",
        }
    }
    fn spec(&self) -> Option<EstimatorSpec> {
        let (kind, a) = match self {
            Self::Raw => return None,
            Self::Kinematic => (EstimatorKind::Kinematic, RECOMMENDED_ACCELERATION),
            Self::Model => (EstimatorKind::Model, RECOMMENDED_ACCELERATION),
            Self::ForceInput => (EstimatorKind::ForceInput, FORCE_INPUT_ACCELERATION),
        };
        Some(EstimatorSpec {
            kind,
            measurement_sigma: None,
            acceleration_sigma: Some([a; 6]),
            bias_walk: None,
        })
    }
}

/// Figures of one cell (median over the seeds).
#[derive(Clone, Debug, Serialize)]
pub struct NoiseRow {
    /// What was run.
    pub name: String,
    /// Noise level × the typical ROV's.
    pub scale: f64,
    /// The front-end.
    pub front_end: String,
    /// The robust modification.
    pub robust: String,
    /// Runs (seeds) and how many diverged.
    pub runs: usize,
    /// Diverged runs.
    pub diverged: usize,
    /// The earliest divergence among them (s).
    pub first_divergence: Option<f64>,
    /// Median over the seeds of the median ‖η̃‖ over t ≥ 10 s (true state; the same window for
    /// every row, whatever its transient).
    pub median_eta: f64,
    /// The smallest and largest over the seeds.
    pub median_eta_range: (f64, f64),
    /// max ‖τ‖ after the first second (max over the seeds).
    pub peak_tau_after_1s: f64,
    /// RMS ‖τ‖ after the first second (median over the seeds).
    pub rms_tau_after_1s: f64,
    /// Chatter: RMS ‖τ_n − τ_{n−1}‖ after 10 s (N per period, median over the seeds).
    pub chatter: f64,
    /// Fraction of the periods after the first second whose τ is outside the BlueROV2 Heavy's
    /// 16 V envelope (the exact allocator cannot produce it), max over the seeds.
    pub outside_envelope: f64,
}

/// One hour of station keeping.
#[derive(Clone, Debug, Serialize)]
pub struct HourRow {
    /// What was run.
    pub name: String,
    /// How it ended.
    pub outcome: Stop,
    /// max ‖U‖ over the first 10 minutes.
    pub u_max_first_10min: f64,
    /// max ‖U‖ over the last 10 minutes.
    pub u_max_last_10min: f64,
    /// Their ratio (the target: ≤ 1.2).
    pub ratio: f64,
    /// Median ‖η̃‖ after the first minute.
    pub median_eta: f64,
    /// ‖U‖ every 10 s, for the figure.
    pub u_norm: Vec<(f64, f64)>,
}

/// The study's results.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SensorStudy {
    /// The noise sweep: every level × front-end, no robust modification.
    pub sweep: Vec<NoiseRow>,
    /// At the typical level: each front-end × robust modification, realistic sensors, delay,
    /// and the noiseless run with the recommended front-end tuned for noise.
    pub variants: Vec<NoiseRow>,
    /// One hour of noisy station keeping in a current.
    pub hour: Vec<HourRow>,
    /// Cells not run, with the reason.
    pub skipped: Vec<String>,
}

fn variant(
    base: &Scenario,
    sensors: Option<SensorSpec>,
    estimator: Option<EstimatorSpec>,
    robust: Robust,
) -> Result<Scenario, Error> {
    let mut spec = base.spec().clone();
    spec.noise = None;
    spec.sensors = sensors;
    spec.estimator = estimator;
    spec.controller.robust = robust;
    Scenario::from_spec(spec, "sensor study", base.base_dir()).map_err(Error::from)
}

struct Figures {
    median: Option<f64>,
    peak: f64,
    rms: f64,
    chatter: f64,
    outside: f64,
    diverged: Option<f64>,
}

fn figures(run: &RunResult, envelope: Option<&ThrusterLayout>) -> Figures {
    let late: Vec<_> = run.records.iter().filter(|r| r.t >= 1.0).collect();
    let norm = |t: &[f64; 6]| t.iter().map(|x| x * x).sum::<f64>().sqrt();
    let peak = late.iter().map(|r| norm(&r.tau)).fold(0.0, f64::max);
    let rms =
        (late.iter().map(|r| norm(&r.tau).powi(2)).sum::<f64>() / late.len().max(1) as f64).sqrt();
    let after10: Vec<_> = run.records.iter().filter(|r| r.t >= 10.0).collect();
    let chatter = (after10
        .windows(2)
        .map(|w| {
            (0..6)
                .map(|i| (w[1].tau[i] - w[0].tau[i]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / after10.len().saturating_sub(1).max(1) as f64)
        .sqrt();
    let outside = envelope.map_or(f64::NAN, |layout| {
        let a = BoxLeastSquares::default();
        let n = late
            .iter()
            .filter(|r| {
                let t = vehicle_dynamics::Vector6::from(r.tau);
                (a.allocate(layout, &t).achieved - t).norm() > 1e-6 * (1.0 + t.norm())
            })
            .count();
        n as f64 / late.len().max(1) as f64
    });
    let after: Vec<f64> = run
        .records
        .iter()
        .filter(|r| r.t >= 10.0)
        .map(|r| r.eta_err)
        .collect();
    Figures {
        median: (!after.is_empty()).then(|| median(after)),
        peak,
        rms,
        chatter,
        outside,
        diverged: match run.outcome {
            Stop::Completed => None,
            Stop::Failed { t, .. } | Stop::Interrupted { t } => Some(t),
        },
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The paper's manoeuvre with the typical noise × `scale` over `seeds`, through `kind`'s filter
/// (None: raw) with acceleration σ `acceleration`, and `robust`: one row (a tuning aid).
///
/// # Errors
/// An invalid configuration.
pub fn typical_cell(
    scenario: &Scenario,
    scale: f64,
    kind: Option<EstimatorKind>,
    acceleration: f64,
    robust: Robust,
    seeds: &[u64],
) -> Result<NoiseRow, Error> {
    let front = match kind {
        None => FrontEnd::Raw,
        Some(EstimatorKind::Kinematic) => FrontEnd::Kinematic,
        Some(EstimatorKind::Model) => FrontEnd::Model,
        Some(EstimatorKind::ForceInput) => FrontEnd::ForceInput,
    };
    let est = kind.map(|kind| EstimatorSpec {
        kind,
        measurement_sigma: None,
        acceleration_sigma: Some([acceleration; 6]),
        bias_walk: None,
    });
    cell(
        scenario,
        format!("σ × {scale}, {}, σ_a = {acceleration}", front.name()),
        (scale, front, robust, "—"),
        &|seed| (scale > 0.0).then(|| SensorSpec::typical(scale, seed)),
        est,
        seeds,
        None,
    )
}

/// Runs one cell over `seeds`.
fn cell(
    base: &Scenario,
    name: String,
    (scale, front, robust, robust_name): (f64, FrontEnd, Robust, &str),
    make_sensors: &dyn Fn(u64) -> Option<SensorSpec>,
    estimator: Option<EstimatorSpec>,
    seeds: &[u64],
    envelope: Option<&ThrusterLayout>,
) -> Result<NoiseRow, Error> {
    let mut all = Vec::new();
    for &seed in seeds {
        let s = variant(base, make_sensors(seed), estimator.clone(), robust)?;
        let run = run_scenario(&s, RunOptions::default())?;
        all.push(figures(&run, envelope));
    }
    let medians: Vec<f64> = all.iter().filter_map(|f| f.median).collect();
    Ok(NoiseRow {
        name,
        scale,
        front_end: front.name().to_owned(),
        robust: robust_name.to_owned(),
        runs: all.len(),
        diverged: all.iter().filter(|f| f.diverged.is_some()).count(),
        first_divergence: all
            .iter()
            .filter_map(|f| f.diverged)
            .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.min(t)))),
        median_eta: median(medians.clone()),
        median_eta_range: (
            medians.iter().copied().fold(f64::INFINITY, f64::min),
            medians.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        peak_tau_after_1s: all.iter().map(|f| f.peak).fold(0.0, f64::max),
        rms_tau_after_1s: median(all.iter().map(|f| f.rms).collect()),
        chatter: median(all.iter().map(|f| f.chatter).collect()),
        outside_envelope: largest_known(all.iter().map(|f| f.outside)),
    })
}

/// One front-end's line over the noise levels: only the levels where every seed completed are
/// results; a level where a run diverged is not drawn as a point but named in the legend.
fn noise_series(
    name: &str,
    rows: &[&NoiseRow],
    color: plotters::style::RGBColor,
    f: &dyn Fn(&NoiseRow) -> f64,
) -> Series {
    let diverged: Vec<String> = rows
        .iter()
        .filter(|r| r.diverged > 0)
        .map(|r| format!("× {}", r.scale))
        .collect();
    Series {
        name: if diverged.is_empty() {
            name.to_owned()
        } else {
            format!("{name} (diverged at σ {})", diverged.join(", "))
        },
        points: rows
            .iter()
            .filter(|r| r.diverged == 0)
            .map(|r| (r.scale, f(r)))
            .collect(),
        color,
        markers: false,
    }
}

/// A run of the hour's ‖U‖(t); a run that diverged ends in a marker, named with the time.
fn hour_series(h: &HourRow, color: plotters::style::RGBColor) -> Vec<Series> {
    let mut out = vec![Series {
        name: h.name.clone(),
        points: h.u_norm.clone(),
        color,
        markers: false,
    }];
    if let (Stop::Failed { t, .. }, Some(last)) = (&h.outcome, h.u_norm.last()) {
        out[0].name = format!("{} (diverged at {t:.0} s)", h.name);
        out.push(Series {
            name: String::new(),
            points: vec![*last],
            color,
            markers: true,
        });
    }
    out
}

/// The largest of the values that are known; NaN when none is (a vehicle without thrusters has
/// no envelope: `f64::max` from 0 would report that as 0 %).
fn largest_known(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(f64::NAN, f64::max)
}

/// The station-keeping scenario: the paper's start pose held for `seconds` in the current
/// `current` (body frame), with typical noise.
fn station_keeping(
    base: &Scenario,
    seconds: f64,
    current: [f64; 6],
    estimator: Option<EstimatorSpec>,
    robust: Robust,
) -> Result<Scenario, Error> {
    let mut spec = base.spec().clone();
    spec.path = PathSpec {
        start: [0.0, 0.0, 5.0, 0.0, 0.0, 0.0],
        segments: vec![Segment::Hold { duration: seconds }],
    };
    spec.initial_offset = [0.05, -0.05, 0.02, 0.0, 0.0, 0.02];
    spec.noise = None;
    spec.sensors = Some(SensorSpec::typical(1.0, 11));
    spec.estimator = estimator;
    spec.current = Some(current);
    spec.controller.robust = robust;
    Scenario::from_spec(spec, "station keeping", base.base_dir()).map_err(Error::from)
}

/// The slow current of the station-keeping run (body frame, m/s).
pub const HOUR_CURRENT: [f64; 6] = [0.05, 0.02, 0.0, 0.0, 0.0, 0.0];

fn hour_row(name: &str, s: &Scenario) -> Result<HourRow, Error> {
    let run = run_scenario(s, RunOptions::default())?;
    let u_max = |lo: f64, hi: f64| {
        run.records
            .iter()
            .filter(|r| r.t >= lo && r.t < hi)
            .map(|r| r.u_norm)
            .fold(0.0, f64::max)
    };
    let end = run.records.last().map_or(0.0, |r| r.t + run.h);
    let (first, last) = (u_max(0.0, 600.0), u_max(end - 600.0, end + 1.0));
    Ok(HourRow {
        name: name.to_owned(),
        outcome: run.outcome.clone(),
        u_max_first_10min: first,
        u_max_last_10min: last,
        ratio: last / first,
        median_eta: median(
            run.records
                .iter()
                .filter(|r| r.t >= 60.0)
                .map(|r| r.eta_err)
                .collect(),
        ),
        u_norm: run
            .records
            .iter()
            .step_by(100)
            .map(|r| (r.t, r.u_norm))
            .collect(),
    })
}

/// A cell of the study beyond the sweep: name, sensors by seed, front-end, estimator, noise scale.
type ExtraCell<'a> = (
    &'a str,
    &'a dyn Fn(u64) -> Option<SensorSpec>,
    FrontEnd,
    Option<EstimatorSpec>,
    f64,
);

/// Runs the study on `scenario`'s plant and path.
pub fn sensor_study(scenario: &Scenario) -> SensorStudy {
    let mut st = SensorStudy::default();
    let envelope = scenario
        .vehicle()
        .thrusters()
        .and_then(|l| l.with_model(ThrustModel::T200 { volts: 16.0 }).ok());
    let env = envelope.as_ref();
    noise_sweep(&mut st, scenario, env);
    robust_variants(&mut st, scenario, env);
    loop_variants(&mut st, scenario, env);
    hour_of_station_keeping(&mut st, scenario);
    st
}

/// The noise scales against each front-end, no robust modification.
fn noise_sweep(st: &mut SensorStudy, scenario: &Scenario, env: Option<&ThrusterLayout>) {
    let none = Robust::default();
    for scale in NOISE_SCALES {
        for front in FrontEnd::ALL {
            let name = format!("σ × {scale}, {}", front.name());
            let seeds: &[u64] = if scale == 0.0 { &SEEDS[..1] } else { &SEEDS };
            let sensors = move |seed| (scale > 0.0).then(|| SensorSpec::typical(scale, seed));
            match cell(
                scenario,
                name.clone(),
                (scale, front, none, "none"),
                &sensors,
                front.spec(),
                seeds,
                env,
            ) {
                Ok(row) => st.sweep.push(row),
                Err(e) => st.skipped.push(format!("{name}: skipped, {e}")),
            }
        }
    }
}

/// Typical noise, each front-end with each robust modification of the adaptation.
fn robust_variants(st: &mut SensorStudy, scenario: &Scenario, env: Option<&ThrusterLayout>) {
    let none = Robust::default();
    let typical = |seed| Some(SensorSpec::typical(1.0, seed));
    let n = closed_loop::sensors::typical_sigmas().1;
    let d_noise = 2.0 * (n.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let robusts = [
        ("none", none),
        (
            "σ-modification, σ = 0.01 /s",
            Robust {
                leakage: 0.01,
                ..none
            },
        ),
        (
            "dead zone, d = 2√Σσ_ν² of the raw ν",
            Robust {
                dead_zone: d_noise,
                ..none
            },
        ),
        (
            "dead zone, d = 0.1 × that",
            Robust {
                dead_zone: 0.1 * d_noise,
                ..none
            },
        ),
        ("projection, ‖U − U(0)‖ ≤ 10", projection_robust()),
    ];
    for front in FrontEnd::ALL {
        for (rname, robust) in robusts {
            let name = format!("typical σ, {}, {rname}", front.name());
            match cell(
                scenario,
                name.clone(),
                (1.0, front, robust, rname),
                &typical,
                front.spec(),
                &SEEDS,
                env,
            ) {
                Ok(row) => st.variants.push(row),
                Err(e) => st.skipped.push(format!("{name}: skipped, {e}")),
            }
        }
    }
}

/// Realistic rates and dropouts; a computation delay; the recommended front-end on noiseless
/// measurements (tuned for the typical noise: what it costs when there is none).
// Long by design: a table of six study cells (name, sensors, front-end, estimator, noise
// scale), read as data.
fn loop_variants(st: &mut SensorStudy, scenario: &Scenario, env: Option<&ThrusterLayout>) {
    let none = Robust::default();
    let (e, n) = closed_loop::sensors::typical_sigmas();
    let realistic = |seed| Some(SensorSpec::realistic(seed));
    let delayed = |seed| {
        let mut s = SensorSpec::typical(1.0, seed);
        s.delay = true;
        Some(s)
    };
    let noiseless = |_| None;
    let tuned = EstimatorSpec {
        kind: EstimatorKind::Kinematic,
        measurement_sigma: Some(core::array::from_fn(
            |i| {
                if i < 6 { e[i] } else { n[i - 6] }
            },
        )),
        acceleration_sigma: Some([RECOMMENDED_ACCELERATION; 6]),
        bias_walk: None,
    };
    let tuned_force = EstimatorSpec {
        kind: EstimatorKind::ForceInput,
        acceleration_sigma: Some([FORCE_INPUT_ACCELERATION; 6]),
        ..tuned.clone()
    };
    let extra: [ExtraCell<'_>; 6] = [
        (
            "realistic sensors (USBL 0.3 m at 1 Hz, DVL 5 Hz, 1 % dropouts), kinematic filter",
            &realistic,
            FrontEnd::Kinematic,
            FrontEnd::Kinematic.spec(),
            1.0,
        ),
        (
            "realistic sensors, model-based filter",
            &realistic,
            FrontEnd::Model,
            FrontEnd::Model.spec(),
            1.0,
        ),
        (
            "typical σ + one-period computation delay, raw",
            &delayed,
            FrontEnd::Raw,
            None,
            1.0,
        ),
        (
            "typical σ + one-period computation delay, kinematic filter",
            &delayed,
            FrontEnd::Kinematic,
            FrontEnd::Kinematic.spec(),
            1.0,
        ),
        (
            "no noise, kinematic filter tuned for the typical σ, σ-modification σ = 0.01 /s",
            &noiseless,
            FrontEnd::Kinematic,
            Some(tuned),
            0.0,
        ),
        (
            "no noise, force-input filter tuned for the typical σ, σ-modification σ = 0.01 /s",
            &noiseless,
            FrontEnd::ForceInput,
            Some(tuned_force),
            0.0,
        ),
    ];
    for (name, sensors, front, est, scale) in extra {
        let robust = if scale == 0.0 {
            recommended_robust()
        } else {
            none
        };
        let seeds: &[u64] = if scale == 0.0 { &SEEDS[..1] } else { &SEEDS };
        match cell(
            scenario,
            name.to_owned(),
            (
                scale,
                front,
                robust,
                if scale == 0.0 {
                    "σ-modification"
                } else {
                    "none"
                },
            ),
            sensors,
            est,
            seeds,
            env,
        ) {
            Ok(row) => st.variants.push(row),
            Err(e) => st.skipped.push(format!("{name}: skipped, {e}")),
        }
    }
}

/// One hour of station keeping in a slow current, with typical noise.
fn hour_of_station_keeping(st: &mut SensorStudy, scenario: &Scenario) {
    let none = Robust::default();
    let kin = FrontEnd::Kinematic.spec();
    let force = FrontEnd::ForceInput.spec();
    for (name, est, robust) in [
        ("raw measurements, no modification", None, none),
        ("kinematic filter, no modification", kin.clone(), none),
        (
            "kinematic filter, projection ‖U − U(0)‖ ≤ 10",
            kin.clone(),
            projection_robust(),
        ),
        (
            "kinematic filter, σ-modification σ = 0.01 /s (recommended)",
            kin,
            recommended_robust(),
        ),
        ("force-input filter, no modification", force.clone(), none),
        (
            "force-input filter, σ-modification σ = 0.01 /s",
            force,
            recommended_robust(),
        ),
    ] {
        match station_keeping(scenario, 3600.0, HOUR_CURRENT, est, robust)
            .and_then(|s| hour_row(name, &s))
        {
            Ok(row) => st.hour.push(row),
            Err(e) => st
                .skipped
                .push(format!("station keeping, {name}: skipped, {e}")),
        }
    }
}

/// The study's figures: median ‖η̃‖ against the noise level for each front-end, and ‖U‖ over the
/// hour of station keeping.
///
/// # Errors
/// A drawing or I/O error.
pub fn sensor_figures(dir: &Path, st: &SensorStudy) -> Result<(), Error> {
    let series = |front: FrontEnd, i: usize, f: &dyn Fn(&NoiseRow) -> f64| {
        let rows: Vec<&NoiseRow> = st
            .sweep
            .iter()
            .filter(|r| r.front_end == front.name())
            .collect();
        noise_series(front.name(), &rows, COLORS[i], f)
    };
    let panel = |title: &str, y: &str, f: &dyn Fn(&NoiseRow) -> f64, log_y: bool| Panel {
        title: title.to_owned(),
        x_label: "noise σ × the typical ROV's (1 cm, 0.5°, 1 cm/s, 0.5°/s)".into(),
        y_label: y.to_owned(),
        series: FrontEnd::ALL
            .iter()
            .enumerate()
            .map(|(i, fe)| series(*fe, i, f))
            .collect(),
        log_y,
        equal_axes: false,
        spans: Vec::new(),
    };
    save(
        dir,
        "noise_sweep",
        &Figure {
            title: "the paper's manoeuvre on noisy measurements (median over 3 seeds)".into(),
            grid: (1, 3),
            panels: vec![
                panel(
                    "median ‖η̃‖ after 10 s",
                    "‖η̃‖ (m and rad together)",
                    &|r| r.median_eta,
                    true,
                ),
                panel(
                    "peak ‖τ‖ after 1 s",
                    "‖τ‖ (N and N m together)",
                    &|r| r.peak_tau_after_1s,
                    true,
                ),
                panel(
                    "chatter: RMS ‖Δτ‖ per period",
                    "‖Δτ‖ (N and N m together)",
                    &|r| r.chatter,
                    true,
                ),
            ],
            size: (1500, 520),
        },
    )?;
    save(
        dir,
        "station_keeping_u",
        &Figure {
            title: "one hour of noisy station keeping in a current: ‖U‖".into(),
            grid: (1, 1),
            panels: vec![Panel {
                title: "‖U‖ (Frobenius, 15 matrices)".into(),
                x_label: "t (s)".into(),
                y_label: "‖U‖".into(),
                series: st
                    .hour
                    .iter()
                    .enumerate()
                    .flat_map(|(i, h)| hour_series(h, COLORS[i % COLORS.len()]))
                    .collect(),
                log_y: false,
                equal_axes: false,
                spans: Vec::new(),
            }],
            size: (1300, 600),
        },
    )?;
    Ok(())
}

fn row_line(r: &NoiseRow) -> String {
    let (lo, hi) = r.median_eta_range;
    let completed = match r.first_divergence {
        None => format!("{}/{}", r.runs, r.runs),
        Some(t) => format!(
            "{}/{} (first divergence at {t:.1} s)",
            r.runs - r.diverged,
            r.runs
        ),
    };
    let median = if r.median_eta.is_finite() {
        format!("{:.2e} ({lo:.2e} – {hi:.2e})", r.median_eta)
    } else {
        "— (diverged before 10 s)".to_owned()
    };
    let chatter = if r.chatter > 0.0 {
        format!("{:.2e}", r.chatter)
    } else {
        "—".to_owned()
    };
    format!(
        "| {} | {completed} | {median} | {:.1} | {:.1} | {chatter} | {} |",
        r.name,
        r.peak_tau_after_1s,
        r.rms_tau_after_1s.max(0.0),
        if r.outside_envelope.is_nan() {
            "—".to_owned()
        } else {
            format!("{:.1} %", 100.0 * r.outside_envelope)
        }
    )
}

/// The study as Markdown (a section of the report).
pub fn sensor_markdown(st: &SensorStudy) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let head = "| run | completed | median ‖η̃‖ after 10 s, range over seeds (m, rad) | peak ‖τ‖ after 1 s (N, N·m) | RMS ‖τ‖ after 1 s (N, N·m) | chatter RMS ‖Δτ‖ (N, N·m) | τ outside the 16 V envelope (share of periods) |\n|---|---|---|---|---|---|---|";
    let _ = writeln!(
        s,
        "White noise on every channel at the control rate, σ × the typical ROV's (1 cm, 0.5°, 1 cm/s, \
         0.5°/s); three seeds per cell; the true state's ‖η̃‖. Front-ends: raw measurements, the \
         kinematic (constant-velocity) filter and the filter on the controller's own prediction, both with \
         σ_a = {RECOMMENDED_ACCELERATION} m/s² (rad/s²), and the force-input filter (the applied M⁻¹τ as a known \
         input, the unknown acceleration as a state; σ_a = {FORCE_INPUT_ACCELERATION}), all told the sensors' σ. \"Outside the envelope\": \
         the fraction of periods after 1 s whose τ the BlueROV2 Heavy's thrusters at 16 V cannot produce \
         (exact allocator).\n"
    );
    let _ = writeln!(s, "### Noise sweep\n\n{head}");
    for r in &st.sweep {
        let _ = writeln!(s, "{}", row_line(r));
    }
    let _ = writeln!(
        s,
        "\n### Robust modifications, sensor rates, delay\n\n{head}"
    );
    for r in &st.variants {
        let _ = writeln!(s, "{}", row_line(r));
    }
    let _ = writeln!(
        s,
        "\n### One hour of station keeping\n\nTypical noise, a current of ({}, {}) m/s in surge and sway, \
         the paper's controller holding a pose for 3600 s. Parameter drift would show as ‖U‖ growing: the \
         target is max ‖U‖ over the last 10 minutes ≤ 1.2 × its max over the first 10.\n",
        HOUR_CURRENT[0], HOUR_CURRENT[1]
    );
    let _ = writeln!(
        s,
        "| run | outcome | max ‖U‖, first 10 min (Frobenius, mixed units) | max ‖U‖, last 10 min (Frobenius, mixed units) | ratio | median ‖η̃‖ after 1 min (m, rad) |\n|---|---|---|---|---|---|"
    );
    for h in &st.hour {
        let outcome = match &h.outcome {
            Stop::Completed => "completed".to_owned(),
            Stop::Failed { t, cause } => format!("**diverged** at {t:.1} s: {cause}"),
            Stop::Interrupted { t } => format!("**interrupted** at {t:.1} s"),
        };
        let _ = writeln!(
            s,
            "| {} | {outcome} | {:.3} | {:.3} | {:.2} | {:.2e} |",
            h.name, h.u_max_first_10min, h.u_max_last_10min, h.ratio, h.median_eta
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(scale: f64, diverged: usize, median: f64) -> NoiseRow {
        NoiseRow {
            name: format!("σ × {scale}"),
            scale,
            front_end: "raw".into(),
            robust: "—".into(),
            runs: 3,
            diverged,
            first_divergence: (diverged > 0).then_some(1.0),
            median_eta: median,
            median_eta_range: (median, median),
            peak_tau_after_1s: 10.0,
            rms_tau_after_1s: 1.0,
            chatter: 1.0,
            outside_envelope: f64::NAN,
        }
    }

    #[test]
    fn a_noise_level_that_diverged_is_named_not_drawn_as_a_result() {
        let rows = [row(0.5, 0, 1e-2), row(1.0, 1, 2e-2), row(1.5, 3, 5e-2)];
        let refs: Vec<&NoiseRow> = rows.iter().collect();
        let s = noise_series("raw", &refs, plotters::style::RGBColor(1, 2, 3), &|r| {
            r.median_eta
        });
        assert_eq!(s.points, vec![(0.5, 1e-2)]);
        assert_eq!(s.name, "raw (diverged at σ × 1, × 1.5)");
        let ok = [row(0.5, 0, 1e-2), row(1.0, 0, 2e-2)];
        let refs: Vec<&NoiseRow> = ok.iter().collect();
        let s = noise_series(
            "kinematic",
            &refs,
            plotters::style::RGBColor(1, 2, 3),
            &|r| r.median_eta,
        );
        assert_eq!((s.name.as_str(), s.points.len()), ("kinematic", 2));
    }

    #[test]
    fn a_diverged_hour_ends_in_a_marker_named_with_the_time() {
        let h = HourRow {
            name: "raw".into(),
            outcome: Stop::Failed {
                t: 2205.4,
                cause: closed_loop::StopReason::PathError {
                    value: 21.0,
                    limit: 20.0,
                },
            },
            u_max_first_10min: 1.0,
            u_max_last_10min: 2.0,
            ratio: 2.0,
            median_eta: f64::NAN,
            u_norm: vec![(0.0, 1.0), (2205.0, 3.0)],
        };
        let s = hour_series(&h, plotters::style::RGBColor(1, 2, 3));
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].name, "raw (diverged at 2205 s)");
        assert!(s[1].markers && s[1].points == vec![(2205.0, 3.0)] && s[1].name.is_empty());
        let mut done = h.clone();
        done.outcome = Stop::Completed;
        assert_eq!(
            hour_series(&done, plotters::style::RGBColor(1, 2, 3)).len(),
            1
        );
    }

    #[test]
    fn without_thrusters_the_envelope_column_is_unknown_not_zero() {
        assert!(largest_known([f64::NAN, f64::NAN].into_iter()).is_nan());
        assert!(largest_known(std::iter::empty()).is_nan());
        assert_eq!(largest_known([f64::NAN, 0.25, 0.0].into_iter()), 0.25);
        // A cell on a vehicle without thrusters (no envelope), run for real.
        let scenario = Scenario::paper().expect("paper");
        let row = cell(
            &scenario,
            "no thrusters".into(),
            (1.0, FrontEnd::Raw, Robust::default(), "—"),
            &|seed| Some(SensorSpec::typical(0.1, seed)),
            None,
            &[1],
            None,
        )
        .expect("runs");
        assert!(row.outside_envelope.is_nan(), "{}", row.outside_envelope);
        let line = row_line(&row);
        assert!(line.trim_end().ends_with("| — |"), "{line}");
        assert!(!line.contains("0.0 %"), "{line}");
    }
}
