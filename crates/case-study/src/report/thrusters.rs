//! The thruster study: the paper's manoeuvre flown through the vehicle's thrusters — each
//! allocator, the T200 at 16 V and 12 V and the ±30.6 N von Benzon curve, the controller told the
//! applied wrench or not, and the thrusters' lag and deadband.

use super::row::{Row, row};
use crate::Error;
use closed_loop::scenario::{ActuatorSpec, Feedback, Scenario, Segment};
use closed_loop::summary::Stat;
use closed_loop::{RunOptions, RunResult, run_scenario};
use serde::Serialize;
use vehicle_dynamics::thrusters::{AllocatorKind, ThrustModel};

/// The thruster lag of the study's runs (s): the middle of the 0.05–0.1 s that simulators use
/// (a T200 with its ESC responds in ~0.1 s) — UUV Simulator's RexROV uses 0.05 s.
pub const STUDY_LAG: f64 = 0.05;

/// The thruster limits of the study.
pub const STUDY_MODELS: [(&str, ThrustModel); 3] = [
    ("T200 16 V", ThrustModel::T200 { volts: 16.0 }),
    ("T200 12 V", ThrustModel::T200 { volts: 12.0 }),
    ("±30.6 N (von Benzon)", ThrustModel::VonBenzon),
];

/// One run of the thruster study.
#[derive(Clone, Debug, Serialize)]
pub struct ThrusterRow {
    /// The thruster limits.
    pub limits: String,
    /// The allocator.
    pub allocator: String,
    /// What the controller was told.
    pub feedback: String,
    /// Lag (s) and deadband (N).
    pub lag: f64,
    /// Deadband (N).
    pub deadband: f64,
    /// The path's speed relative to the scenario's (segment durations divided by it).
    pub speed: f64,
    /// Lead compensation of the lag.
    pub lag_compensation: bool,
    /// ‖η̃‖ over t ≥ 10 s (median, max): comparable across rows whatever their transient.
    pub after_10s: Option<Stat>,
    /// The run's summary (with its thrust statistics).
    pub row: Row,
}

/// The study's rows and the run drawn in the thruster figures (T200 16 V, exact allocator, told),
/// or the reason the study was skipped (a vehicle without thrusters).
#[derive(Debug)]
pub struct ThrusterStudy {
    /// The rows.
    pub rows: Vec<ThrusterRow>,
    /// The run for the figures.
    pub figure_run: Option<(Scenario, RunResult)>,
    /// Cells that could not be built, with the reason.
    pub skipped: Vec<String>,
}

/// The path speed-ups of the study (the paper's manoeuvre asks little of the thrusters after its
/// first second).
pub const STUDY_SPEEDS: [f64; 2] = [2.0, 3.0];

type Cell = (
    &'static str,
    ThrustModel,
    AllocatorKind,
    Feedback,
    f64,
    f64,
    f64,
    bool,
);

fn after_10s(run: &RunResult) -> Option<Stat> {
    Stat::of(
        run.records
            .iter()
            .filter(|r| r.t >= 10.0)
            .map(|r| r.eta_err)
            .collect(),
    )
}

/// The scenario with `actuators` (None: ideal) and its path `speed` times faster (segment
/// durations and sway periods divided by `speed`).
pub fn variant(
    scenario: &Scenario,
    actuators: Option<ActuatorSpec>,
    speed: f64,
) -> Result<Scenario, Error> {
    let mut spec = scenario.spec().clone();
    spec.actuators = actuators;
    if speed != 1.0 {
        for seg in &mut spec.path.segments {
            match seg {
                Segment::Hold { duration }
                | Segment::Move { duration, .. }
                | Segment::Circle { duration, .. } => *duration /= speed,
                Segment::Sway {
                    duration, period, ..
                } => {
                    *duration /= speed;
                    *period /= speed;
                }
            }
        }
    }
    Scenario::from_spec(spec, "thruster study", scenario.base_dir()).map_err(Error::from)
}

/// Runs the thruster study on `scenario`'s plant and path (skipped, with a note, when its
/// vehicle has no thrusters).
pub fn thruster_study(scenario: &Scenario) -> ThrusterStudy {
    let mut study = ThrusterStudy {
        rows: Vec::new(),
        figure_run: None,
        skipped: Vec::new(),
    };
    if scenario.vehicle().thrusters().is_none() {
        study.skipped.push(format!(
            "thruster study: skipped, the vehicle `{}` has no `thrusters`",
            scenario.vehicle().name()
        ));
        return study;
    }
    let cells = study_cells();
    ideal_rows(&mut study, scenario);
    for cell in cells {
        thruster_cell(&mut study, scenario, cell);
    }
    study
}

/// The study's cells with thrusters: every thrust model with every allocator; the feedback the
/// controller gets; the pseudo-inverse allocators not told; lag, deadband and lag compensation;
/// the path flown faster, where the limits bind.
// Long by design: the study's grid written out cell by cell, read as data.
fn study_cells() -> Vec<Cell> {
    let mut cells: Vec<Cell> = Vec::new();
    for (name, model) in STUDY_MODELS {
        for allocator in AllocatorKind::ALL {
            cells.push((
                name,
                model,
                allocator,
                Feedback::Measured,
                STUDY_LAG,
                0.0,
                1.0,
                false,
            ));
        }
    }
    for (name, model) in STUDY_MODELS {
        for feedback in [Feedback::Allocated, Feedback::NotTold] {
            cells.push((
                name,
                model,
                AllocatorKind::BoxLeastSquares,
                feedback,
                STUDY_LAG,
                0.0,
                1.0,
                false,
            ));
        }
    }
    let t200 = STUDY_MODELS[0].1;
    for allocator in [
        AllocatorKind::PseudoInverseClamp,
        AllocatorKind::GroupScaling,
    ] {
        cells.push((
            STUDY_MODELS[0].0,
            t200,
            allocator,
            Feedback::NotTold,
            STUDY_LAG,
            0.0,
            1.0,
            false,
        ));
    }
    for (feedback, lag, deadband, compensation) in [
        (Feedback::Measured, 0.0, 0.0, false),
        (Feedback::NotTold, 0.0, 0.0, false),
        (Feedback::Measured, 0.1, 0.0, false),
        (Feedback::Measured, STUDY_LAG, 0.0, true),
        (Feedback::Measured, 0.1, 0.0, true),
        (Feedback::Measured, STUDY_LAG, 1.0, false),
    ] {
        cells.push((
            STUDY_MODELS[0].0,
            t200,
            AllocatorKind::BoxLeastSquares,
            feedback,
            lag,
            deadband,
            1.0,
            compensation,
        ));
    }
    // The same path flown faster, where the limits bind.
    for speed in STUDY_SPEEDS {
        for (name, model) in STUDY_MODELS {
            cells.push((
                name,
                model,
                AllocatorKind::BoxLeastSquares,
                Feedback::Measured,
                STUDY_LAG,
                0.0,
                speed,
                false,
            ));
        }
    }
    cells
}

/// The ideal actuation at each path speed (the rows the thrusters are measured against).
fn ideal_rows(study: &mut ThrusterStudy, scenario: &Scenario) {
    let band = scenario.residual_band().band;
    for speed in std::iter::once(1.0).chain(STUDY_SPEEDS) {
        let run = variant(scenario, None, speed)
            .and_then(|s| run_scenario(&s, RunOptions::default()).map_err(Error::from));
        let name = format!("ideal actuation, path speed ×{speed}");
        match run {
            Ok(run) => study.rows.push(ThrusterRow {
                limits: "none (ideal)".into(),
                allocator: "—".into(),
                feedback: "—".into(),
                lag: 0.0,
                deadband: 0.0,
                speed,
                lag_compensation: false,
                after_10s: after_10s(&run),
                row: row(&name, &run, band),
            }),
            Err(e) => study.skipped.push(format!("{name}: skipped, {e}")),
        }
    }
}

/// One cell with thrusters, run; the figure's run is kept (the first thrust model, box least squares, told
/// the measured wrench, the study's lag, at speed ×1).
fn thruster_cell(study: &mut ThrusterStudy, scenario: &Scenario, cell: Cell) {
    let band = scenario.residual_band().band;
    let (limits, model, allocator, feedback, lag, deadband, speed, lag_compensation) = cell;
    let spec = ActuatorSpec {
        allocator,
        model: Some(model),
        lag: Some(lag),
        deadband: Some(deadband),
        feedback,
        lag_compensation,
    };
    let name = format!(
        "{limits}, {}, {}, lag {lag} s{}, deadband {deadband} N, path speed ×{speed}",
        allocator.name(),
        feedback.name(),
        if lag_compensation {
            " (compensated)"
        } else {
            ""
        }
    );
    let run = variant(scenario, Some(spec), speed).and_then(|s| {
        run_scenario(&s, RunOptions::default())
            .map(|r| (s, r))
            .map_err(Error::from)
    });
    match run {
        Ok((s, run)) => {
            study.rows.push(ThrusterRow {
                limits: limits.to_owned(),
                allocator: allocator.name().to_owned(),
                feedback: feedback.name().to_owned(),
                lag,
                deadband,
                speed,
                lag_compensation,
                after_10s: after_10s(&run),
                row: row(&name, &run, band),
            });
            let is_figure = limits == STUDY_MODELS[0].0
                && speed == 1.0
                && allocator == AllocatorKind::BoxLeastSquares
                && feedback == Feedback::Measured
                && lag == STUDY_LAG
                && deadband == 0.0
                && !lag_compensation;
            if is_figure {
                study.figure_run = Some((s, run));
            }
        }
        Err(e) => study.skipped.push(format!("{name}: skipped, {e}")),
    }
}
