//! A vehicle model of one's own (a struct implementing `VehicleModel`, not a vehicle file) in the
//! closed loop, through the public API only: against a closed-form response, with thrusters,
//! sensors and an estimator under the robust controller, step by step and with an observer, and
//! in a small Monte Carlo sweep.

#[path = "../examples/own_vehicle.rs"]
#[allow(dead_code)]
mod own_vehicle;

mod common;

use closed_loop::ensemble::RunOutcome;
use closed_loop::ensemble::{ModelSweep, sweep_model};
use closed_loop::{ClosedLoop, LoopSettings, Observer, Record, SgLaw, Stop, TimingSpec, fly};
use common::{Linear, Push, hold};
use core::ops::ControlFlow;
use own_vehicle::BoxRov;
use rand::RngExt;
use sg_adaptive::{Controller, ControllerConfig};
use vehicle_dynamics::{Vector6, VehicleModel};

#[test]
fn the_loop_integrates_a_users_model_as_its_closed_form_with_and_without_input_delay() {
    let (m, d, tau) = (20.0, 8.0, 10.0);
    let vehicle = Linear::new(m, d);
    let x = |t: f64| {
        if t <= 0.0 {
            0.0
        } else {
            (tau / d) * (t - (m / d) * (1.0 - (-d * t / m).exp()))
        }
    };
    for delay in [0.0, 0.05, 0.23] {
        let settings = LoopSettings::new().with_timing(TimingSpec::delay(delay));
        let run = fly(&vehicle, &mut Push(tau), &hold(10.0), settings).expect("flies");
        assert_eq!(run.outcome, Stop::Completed);
        assert_eq!(run.records.len(), 100);
        for r in &run.records {
            let want = x(r.t - delay);
            assert!(
                (r.eta[0] - want).abs() < 1e-9 * (1.0 + want),
                "δ = {delay}, t = {}: x = {} vs {want}",
                r.t,
                r.eta[0]
            );
        }
    }
}

#[test]
fn a_users_model_flies_through_thrusters_sensors_and_an_estimator_under_the_robust_law() {
    let vehicle = BoxRov::new(1.0, 1.0);
    let path = own_vehicle::path();
    let controller =
        Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix()).expect("valid");
    let run = fly(
        &vehicle,
        &mut SgLaw::new(controller),
        &path,
        own_vehicle::settings(1).expect("settings"),
    )
    .expect("flies");
    assert_eq!(run.outcome, Stop::Completed);
    assert_eq!((run.thrusters, run.actuation.len()), (8, run.records.len()));
    // Converges from the 0.4 m / 0.1 rad initial error and holds the end pose within the
    // sensors' noise (1–2 cm position σ).
    let last = run.records.last().expect("records");
    assert!(run.records[0].eta_err > 0.35, "{}", run.records[0].eta_err);
    assert!(last.eta_err < 0.05, "final ‖η̃‖ = {}", last.eta_err);
    // The thrusters did the work: the applied wrench follows the command in the hold.
    let a = &run.actuation[run.actuation.len() - 1];
    let gap: f64 = (0..6)
        .map(|i| (a.applied[i] - a.commanded[i]).powi(2))
        .sum::<f64>();
    assert!(gap.sqrt() < 5.0, "{a:?}");
}

/// Breaks after `n` periods.
struct StopAt(usize);

impl Observer for StopAt {
    fn period(
        &mut self,
        n: usize,
        _steps: usize,
        _record: &Record,
        _actuation: Option<&closed_loop::ActuationRecord>,
    ) -> ControlFlow<()> {
        if n + 1 >= self.0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

#[test]
fn stepping_by_hand_is_the_run_and_an_observer_can_end_it() {
    let vehicle = BoxRov::new(1.0, 1.0);
    let path = own_vehicle::path();
    let make = || {
        SgLaw::new(
            Controller::new(&ControllerConfig::robust(), vehicle.mass_matrix()).expect("valid"),
        )
    };
    let mut law = make();
    let whole = fly(
        &vehicle,
        &mut law,
        &path,
        own_vehicle::settings(4).expect("settings"),
    )
    .expect("flies");
    let mut law = make();
    let mut lp = ClosedLoop::new(
        &vehicle,
        &mut law,
        &path,
        own_vehicle::settings(4).expect("settings"),
    )
    .expect("builds");
    assert_eq!(lp.steps(), 300);
    let mut records = Vec::new();
    loop {
        match lp.step() {
            Ok(period) => {
                assert!(period.actuation.is_some());
                records.push(period.record);
            }
            Err(stop) => {
                assert_eq!(stop, Stop::Completed);
                break;
            }
        }
    }
    assert_eq!(lp.step(), Err(Stop::Completed), "finished stays finished");
    assert_eq!(lp.stopped(), Some(&Stop::Completed));
    assert_eq!(records, whole.records, "bit for bit");
    let mut law = make();
    let mut lp = ClosedLoop::new(
        &vehicle,
        &mut law,
        &path,
        own_vehicle::settings(4).expect("settings"),
    )
    .expect("builds");
    let outcome = lp.run(&mut StopAt(25));
    assert_eq!(lp.periods_flown(), 25);
    assert!(
        matches!(outcome, Stop::Interrupted { t } if (t - 2.5).abs() < 1e-12),
        "{outcome:?}"
    );
}

#[test]
fn bad_settings_are_refused_with_the_field_and_the_value() {
    let vehicle = BoxRov::new(1.0, 1.0);
    let path = own_vehicle::path();
    let mut law = Push(0.0);
    let e = ClosedLoop::new(
        &vehicle,
        &mut law,
        &path,
        LoopSettings::new().with_timing(TimingSpec::delay(f64::NAN)),
    )
    .expect_err("refused");
    assert!(
        e.to_string().contains("timing.input_delay") && e.to_string().contains("NaN"),
        "{e}"
    );
    let e = ClosedLoop::new(
        &vehicle,
        &mut law,
        &path,
        LoopSettings::new().with_initial(
            Vector6::new(0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0),
            Vector6::zeros(),
        ),
    )
    .expect_err("refused");
    assert!(e.to_string().contains("initial_offset[1]"), "{e}");
    // Every other setting: NaN, negative, zero and huge values, each named with its value.
    let nan = f64::NAN;
    let cases: Vec<(LoopSettings, &str)> = vec![
        (LoopSettings::new().with_duration(nan), "duration"),
        (LoopSettings::new().with_duration(-1.0), "duration"),
        (
            LoopSettings::new().with_limits(closed_loop::Limits {
                max_path_error: 0.0,
                max_speed: 10.0,
            }),
            "limits.max_path_error",
        ),
        (
            LoopSettings::new().with_limits(closed_loop::Limits {
                max_path_error: 20.0,
                max_speed: nan,
            }),
            "limits.max_speed",
        ),
        (
            LoopSettings::new().with_current(
                Vector6::new(0.0, 0.0, nan, 0.0, 0.0, 0.0),
                vehicle_dynamics::Vector3::zeros(),
            ),
            "current[2]",
        ),
        (
            LoopSettings::new().with_current(
                Vector6::zeros(),
                vehicle_dynamics::Vector3::new(f64::INFINITY, 0.0, 0.0),
            ),
            "earth_current[0]",
        ),
        (
            LoopSettings::new().with_timing(TimingSpec::delay(-0.01)),
            "timing.input_delay",
        ),
        // 1e6 periods of delay would size a buffer of 56 MB: refused.
        (
            LoopSettings::new().with_timing(TimingSpec::delay(1e5)),
            "periods of the law",
        ),
    ];
    for (settings, needle) in cases {
        let e = ClosedLoop::new(&vehicle, &mut law, &path, settings).expect_err("refused");
        assert!(e.to_string().contains(needle), "{needle}: {e}");
    }
}

#[test]
fn a_model_sweep_refuses_bad_options_with_the_value() {
    let fail = |_: u64, _: &mut rand::rngs::ChaCha8Rng| -> Result<closed_loop::RunResult, String> {
        Err("never called".into())
    };
    let spec = ModelSweep {
        runs: 2,
        seed: 1,
        threads: 1,
        residual_band: 0.1,
    };
    for (bad, field) in [
        (ModelSweep { runs: 0, ..spec }, "runs"),
        (
            ModelSweep {
                residual_band: f64::NAN,
                ..spec
            },
            "residual_band",
        ),
        (
            ModelSweep {
                residual_band: -1.0,
                ..spec
            },
            "residual_band",
        ),
        (
            ModelSweep {
                threads: 5000,
                ..spec
            },
            "threads",
        ),
    ] {
        let e = sweep_model(&bad, fail).expect_err("refused");
        assert!(e.to_string().starts_with(field), "{field}: {e}");
    }
    // A closure that fails is recorded, not fatal: both runs failed with the reason, none converged.
    let r = sweep_model(&spec, fail).expect("runs");
    assert!(r.runs.iter().all(|run| matches!(
        &run.outcome,
        RunOutcome::Failed { cause, .. } if cause == "never called"
    )));
    assert_eq!((r.success_rate, r.residual_median), (0.0, None));
}

#[test]
fn a_sweep_over_a_users_model_is_deterministic_and_survives_a_panicking_run() {
    let path = own_vehicle::path();
    let nominal = *BoxRov::new(1.0, 1.0).mass_matrix();
    let run = |i: u64, rng: &mut rand::rngs::ChaCha8Rng| -> Result<_, Box<dyn std::error::Error>> {
        if i == 2 {
            panic!("injected fault");
        }
        let plant = BoxRov::new(rng.random_range(0.7..1.3), rng.random_range(0.7..1.3));
        let controller = Controller::new(&ControllerConfig::robust(), &nominal)?;
        Ok(fly(
            &plant,
            &mut SgLaw::lean(controller),
            &path,
            own_vehicle::settings(10 + i)?,
        )?)
    };
    let spec = |threads| ModelSweep {
        runs: 6,
        seed: 11,
        threads,
        residual_band: 0.1,
    };
    let one = sweep_model(&spec(1), run).expect("sweeps");
    let two = sweep_model(&spec(2), run).expect("sweeps");
    assert_eq!(one.runs.len(), 6);
    for (a, b) in one.runs.iter().zip(&two.runs) {
        assert_eq!(a.index, b.index);
        assert_eq!(a.outcome, b.outcome);
        assert_eq!(
            a.summary
                .as_ref()
                .map(|s| (s.transient, s.steady.map(|st| st.eta_err.median))),
            b.summary
                .as_ref()
                .map(|s| (s.transient, s.steady.map(|st| st.eta_err.median))),
            "run {} differs between 1 and 2 threads",
            a.index
        );
    }
    assert!(
        matches!(&one.runs[2].outcome, RunOutcome::Failed { cause, .. } if cause.contains("panic: injected fault")),
        "{:?}",
        one.runs[2].outcome
    );
    assert_eq!(
        one.runs
            .iter()
            .filter(|r| r.outcome == RunOutcome::Converged)
            .count(),
        5
    );
    assert!((one.success_rate - 5.0 / 6.0).abs() < 1e-12);
    let q = one.residual_median.expect("converged runs");
    assert!(q.max < 0.05, "{q:?}");
    // The draws differ per run (each its own stream).
    let transients: Vec<_> = one
        .runs
        .iter()
        .filter_map(|r| r.summary.as_ref()?.transient)
        .collect();
    assert!(
        transients.windows(2).any(|w| w[0] != w[1]),
        "{transients:?}"
    );
}
