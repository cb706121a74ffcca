//! The closed loop through the thrusters: against the ideal loop when the thrusters cannot bind,
//! the exact lag against an independent integration of the thruster ODE, the adaptation told the
//! applied wrench against not told, and bad `actuators` refused.

use closed_loop::scenario::{ActuatorSpec, Feedback, Scenario, VehicleSource};
use closed_loop::{RunOptions, run_scenario};
use vehicle_dynamics::thrusters::{AllocatorKind, ThrustModel, ThrusterBank, Thrusts};
use vehicle_dynamics::{Eta, Nu, Plant, State, Tau};

fn paper_with(actuators: Option<ActuatorSpec>) -> Scenario {
    let base = Scenario::paper().expect("the embedded scenario is valid");
    let mut spec = base.spec().clone();
    spec.actuators = actuators;
    Scenario::from_spec(spec, "test", None).unwrap_or_else(|e| panic!("{e}"))
}

fn actuators(model: ThrustModel, lag: f64, feedback: Feedback) -> ActuatorSpec {
    ActuatorSpec {
        allocator: AllocatorKind::BoxLeastSquares,
        model: Some(model),
        lag: Some(lag),
        deadband: Some(0.0),
        feedback,
        lag_compensation: false,
    }
}

fn opts(duration: f64) -> RunOptions {
    RunOptions {
        duration: Some(duration),
        lean: false,
    }
}

/// Thrusters that cannot bind (±10⁶ N) and have no lag: τ = B B⁺ τ to rounding, so the run is the
/// ideal one — an independent path (no allocator, no thrusters) as the oracle.
#[test]
fn thrusters_that_cannot_bind_give_the_ideal_run() {
    let big = ThrustModel::Limits {
        forward: 1e6,
        reverse: 1e6,
    };
    let ideal = run_scenario(&paper_with(None), opts(40.0)).expect("valid");
    let through = run_scenario(
        &paper_with(Some(actuators(big, 0.0, Feedback::Measured))),
        opts(40.0),
    )
    .expect("valid");
    assert_eq!(ideal.records.len(), through.records.len());
    let mut worst: f64 = 0.0;
    for (a, b) in ideal.records.iter().zip(&through.records) {
        for i in 0..6 {
            worst = worst.max((a.eta[i] - b.eta[i]).abs());
        }
    }
    assert!(worst < 1e-9, "max |Δη| = {worst:e}");
    // And every period's applied wrench is the commanded one.
    for r in &through.actuation {
        for i in 0..6 {
            assert!((r.applied[i] - r.commanded[i]).abs() < 1e-9 * (1.0 + r.commanded[i].abs()));
        }
        assert_eq!(r.at_limit, 0);
    }
    assert!(ideal.actuation.is_empty() && through.actuation.len() == through.records.len());
}

/// One period of the plant under lagging thrusters, by the closed-form thrust law inside the
/// exact sampler, against a fine RK4 of the augmented ODE [η̇; ν̇; ḟ = (f* − f)/T].
#[test]
fn the_lag_inside_the_period_matches_the_augmented_ode() {
    let s = paper_with(Some(actuators(
        ThrustModel::T200 { volts: 16.0 },
        0.07,
        Feedback::Measured,
    )));
    let act = s.actuation().expect("actuators");
    let layout = &act.layout;
    let plant = Plant::new(s.vehicle());
    let (t0, h) = (3.0, 0.1);
    let x0 = State::new(
        Eta::new(0.2, -0.1, 4.0, 0.05, -0.03, 0.4),
        Nu::new(0.3, -0.1, 0.2, 0.05, -0.04, 0.1),
    );
    // A bank with some thrust already (from a previous period), then a command that binds T1.
    let mut bank = ThrusterBank::new(layout.clone());
    let mut first = Thrusts::zeros();
    for i in 0..8 {
        first[i] = 10.0 - 3.0 * i as f64;
    }
    bank.period(&first, h);
    let f0 = *bank.thrust();
    let mut command = Thrusts::zeros();
    for i in 0..8 {
        command[i] = -20.0 + 6.0 * i as f64;
    }
    command[0] = 80.0; // beyond the forward limit
    let period = bank.period(&command, h);
    let sampler = ab_sampled::ExactSampler {
        method: s.spec().plant,
    };
    let closed = sampler
        .advance_with_input(
            &plant,
            t0,
            &x0,
            |t| Tau::from_vector(layout.wrench(&period.at(t - t0))),
            h,
        )
        .expect("plant");
    // The oracle: classical RK4 on 20 states, 4000 steps.
    let target = period.target;
    let deriv = |t: f64, x: &State, f: &Thrusts| {
        let tau = Tau::from_vector(layout.wrench(f));
        let d = plant.derivative(t, x, &tau).expect("regular pose");
        let mut df = Thrusts::zeros();
        for i in 0..8 {
            df[i] = (target[i] - f[i]) / layout.lag()[i];
        }
        (d, df)
    };
    let rk4 = |n: u32| {
        let dt = h / f64::from(n);
        let (mut y, mut f) = (x0.to_vector(), f0);
        for k in 0..n {
            let t = t0 + f64::from(k) * dt;
            let st = |y: &nalgebra::SVector<f64, 12>| State::from_vector(y);
            let (k1, l1) = deriv(t, &st(&y), &f);
            let (k2, l2) = deriv(
                t + 0.5 * dt,
                &st(&(y + 0.5 * dt * k1)),
                &(f + 0.5 * dt * l1),
            );
            let (k3, l3) = deriv(
                t + 0.5 * dt,
                &st(&(y + 0.5 * dt * k2)),
                &(f + 0.5 * dt * l2),
            );
            let (k4, l4) = deriv(t + dt, &st(&(y + dt * k3)), &(f + dt * l3));
            y += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            f += dt / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4);
        }
        (y, f)
    };
    let (y, f) = rk4(4000);
    // The oracle has converged: halving its step changes it by far less than the tolerance.
    let (y2, _) = rk4(2000);
    assert!((y - y2).amax() < 1e-12, "oracle {:e}", (y - y2).amax());
    // The plant integrator's accuracy is ≤ 1e-9 per period (DOP853 at 3e-13, see `plant_accuracy`).
    let diff = (closed.to_vector() - y).amax();
    assert!(diff < 1e-9, "state differs by {diff:e}");
    assert!((f - period.end).amax() < 1e-10, "thrust at the end");
    assert_eq!(period.target[0], layout.upper()[0]);
    // The thrust really moved over the period (the lag is not a no-op here).
    assert!((period.end - f0).amax() > 5.0);
}

/// The anti-windup claim of `Controller::report_applied`: with lagging thrusters, a controller
/// told the applied wrench tracks the manoeuvre; one not told learns the shortfall as if it were
/// the vehicle and does not (measured: 4.0e-4 against 5.9 m at T200 16 V, lag 0.05 s).
#[test]
fn the_adaptation_told_the_applied_wrench_tracks_and_the_one_not_told_winds_up() {
    let model = ThrustModel::T200 { volts: 16.0 };
    let told = run_scenario(
        &paper_with(Some(actuators(model, 0.05, Feedback::Measured))),
        RunOptions::default(),
    )
    .expect("valid");
    let not_told = run_scenario(
        &paper_with(Some(actuators(model, 0.05, Feedback::NotTold))),
        RunOptions::default(),
    )
    .expect("valid");
    let late = |r: &closed_loop::RunResult| {
        let mut v: Vec<f64> = r
            .records
            .iter()
            .filter(|x| x.t >= 10.0)
            .map(|x| x.eta_err)
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b) = (late(&told), late(&not_told));
    assert!(matches!(told.outcome, closed_loop::Stop::Completed));
    assert!(a < 5e-4, "told: median ‖η̃‖ after 10 s = {a:e}");
    assert!(b > 100.0 * a, "not told: {b:e} against told {a:e}");
    // Told, the thrusters are rarely at a limit after the first second; not told, nearly always.
    let limited = |r: &closed_loop::RunResult| {
        r.actuation
            .iter()
            .filter(|x| x.t >= 10.0 && x.at_limit != 0)
            .count() as f64
            / r.actuation.iter().filter(|x| x.t >= 10.0).count() as f64
    };
    assert!(limited(&told) < 0.01 && limited(&not_told) > 0.5);
}

#[test]
fn actuators_on_a_vehicle_without_thrusters_or_with_bad_replacements_are_refused() {
    let base = Scenario::paper().expect("valid");
    let mut spec = base.spec().clone();
    spec.vehicle = VehicleSource::Builtin("rexrov_berg2012".into());
    spec.actuators = Some(actuators(ThrustModel::VonBenzon, 0.05, Feedback::Measured));
    let e = Scenario::from_spec(spec, "bad.ron", None)
        .expect_err("no thrusters")
        .to_string();
    assert!(
        e.contains("actuators") && e.contains("has no `thrusters`") && e.contains("RexROV"),
        "{e}"
    );
    for (model, lag, text) in [
        (
            ThrustModel::T200 { volts: 30.0 },
            0.05,
            "`volts` = 30 is outside",
        ),
        (
            ThrustModel::Limits {
                forward: 10.0,
                reverse: 0.0,
            },
            0.05,
            "`reverse` must be > 0 N",
        ),
        (ThrustModel::VonBenzon, -1.0, "thrusters[0].lag"),
    ] {
        let mut spec = base.spec().clone();
        spec.actuators = Some(actuators(model, lag, Feedback::Measured));
        let e = Scenario::from_spec(spec, "bad.ron", None)
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("bad.ron") && e.contains("actuators") && e.contains(text),
            "{e}"
        );
    }
    // In a scenario file, an unknown allocator names its line.
    let text = closed_loop::scenario::DEFAULT_SCENARIO.replacen(
        "    initial_offset:",
        "    actuators: Some((allocator: Magic)),\n    initial_offset:",
        1,
    );
    let e = Scenario::from_ron_str(&text, "bad.ron", None)
        .expect_err("refused")
        .to_string();
    assert!(e.starts_with("bad.ron:") && e.contains("Magic"), "{e}");
}

#[test]
fn the_shipped_thruster_scenario_is_the_paper_through_t200_thrusters_and_meets_its_target() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper_thrusters.ron");
    let s = Scenario::from_file(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
    let paper = Scenario::paper().expect("valid");
    assert_eq!(s.spec().path, paper.spec().path);
    assert_eq!(s.spec().controller, paper.spec().controller);
    let a = s.actuation().expect("actuators");
    assert_eq!((a.layout.upper()[0], a.layout.lower()[0]), (51.5, -39.9));
    let run = run_scenario(&s, RunOptions::default()).expect("valid");
    let summary = closed_loop::summarise(&run, s.residual_band().band);
    // The target: completes, steady median ‖η̃‖ ≤ 5e-4 (ideal actuation: 2.4e-4).
    assert!(matches!(summary.outcome, closed_loop::Stop::Completed));
    let median = summary.steady.expect("steady window").eta_err.median;
    assert!(median <= 5e-4, "{median:e}");
}
