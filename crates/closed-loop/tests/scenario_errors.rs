//! A malformed or physically invalid scenario is refused before anything runs, naming the file,
//! line:column or field, and the value.

use closed_loop::{Scenario, SetupError};

fn paper_with(from: &str, to: &str) -> String {
    let text = closed_loop::scenario::DEFAULT_SCENARIO;
    assert!(
        text.contains(from),
        "the default scenario must contain {from:?}"
    );
    text.replacen(from, to, 1)
}

fn refuse(text: &str) -> String {
    match Scenario::from_ron_str(text, "bad.ron", None) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn syntax_errors_and_unknown_fields_name_line_and_column() {
    let msg = refuse(&paper_with(
        "duration: 35.0),     // descend",
        "duration: 35.0,,),     // descend",
    ));
    assert!(msg.starts_with("bad.ron:"), "{msg}");
    let msg = refuse(&paper_with("initial_offset:", "initial_ofset:"));
    assert!(
        msg.starts_with("bad.ron:") && msg.contains("initial_ofset"),
        "{msg}"
    );
    let line: usize = msg
        .split(':')
        .nth(1)
        .and_then(|l| l.parse().ok())
        .expect("a line number");
    assert!(line > 20, "{msg}");
}

#[test]
fn invalid_values_name_the_field_and_the_value() {
    let msg = refuse(&paper_with("Hold(duration: 5.0)", "Hold(duration: -5.0)"));
    assert!(
        msg.contains("path.segments[0].duration") && msg.contains("-5"),
        "{msg}"
    );
    let msg = refuse(&paper_with("k_v: Scalar(5.0)", "k_v: Scalar(25.0)"));
    assert!(
        msg.contains("field `controller`") && msg.contains("(39)") && msg.contains("25"),
        "{msg}"
    );
    let msg = refuse(&paper_with("period: 6.0", "period: 0.1"));
    assert!(msg.contains("period") && msg.contains("0.4"), "{msg}");
    let msg = refuse(&paper_with(
        "(9.0, 5.0, 12.0, 0.0, -0.1, 0.5)",
        "(9.0, 5.0, 12.0, 0.0, -1.5, 0.5)",
    ));
    assert!(msg.contains("singularity"), "{msg}");
}

#[test]
fn unknown_vehicles_and_bad_vehicle_files_are_refused() {
    let e = Scenario::from_ron_str(
        &paper_with(
            "Builtin(\"bluerov2_heavy_vonbenzon2022\")",
            "Builtin(\"nautilus\")",
        ),
        "bad.ron",
        None,
    )
    .expect_err("unknown");
    assert!(
        matches!(&e, SetupError::UnknownVehicle { name, .. } if name == "nautilus"),
        "{e}"
    );
    let dir = std::env::temp_dir().join(format!("cs-veh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    std::fs::write(
        dir.join("neg.ron"),
        closed_loop::scenario::BUILTIN_VEHICLES[0].1.replace(
            "linear_damping: Diagonal((13.7,",
            "linear_damping: Diagonal((-13.7,",
        ),
    )
    .expect("write");
    let scenario = paper_with(
        "Builtin(\"bluerov2_heavy_vonbenzon2022\")",
        "File(\"neg.ron\")",
    );
    std::fs::write(dir.join("s.ron"), scenario).expect("write");
    let msg = Scenario::from_file(&dir.join("s.ron"))
        .expect_err("negative damping")
        .to_string();
    assert!(
        msg.contains("neg.ron") && msg.contains("linear_damping") && msg.contains("-1.37e1"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn inputs_that_would_exhaust_memory_or_time_are_refused_up_front() {
    // A tiny h: 2e11 periods of records.
    let msg = refuse(&paper_with("period: 0.1,", "period: 1e-9,"));
    assert!(
        msg.contains("field `controller`") || msg.contains("periods"),
        "{msg}"
    );
    let msg = refuse(&paper_with("Hold(duration: 5.0),", "Hold(duration: 1e12),"));
    assert!(
        msg.contains("path.segments") && msg.contains("at most 1000000 periods"),
        "{msg}"
    );
    // A path shorter than two periods.
    let text = paper_with("name:", "name:");
    let start = text.find("segments: [").expect("segments");
    let end = text[start..].find("],").expect("end") + start;
    let short = format!(
        "{}segments: [Hold(duration: 0.05)]{}",
        &text[..start],
        &text[end + 1..]
    );
    let msg = refuse(&short);
    assert!(msg.contains("less than two periods"), "{msg}");
}

#[test]
fn every_plant_integrator_setting_is_validated() {
    for (plant, needle) in [
        (
            "Rk4(max_substep: 0.0)",
            "max_substep must be finite and > 0",
        ),
        (
            "Rk4(max_substep: -0.01)",
            "max_substep must be finite and > 0",
        ),
        (
            "Rk4(max_substep: NaN)",
            "max_substep must be finite and > 0",
        ),
        ("Rk4(max_substep: 1e-9)", "substeps per period"),
        ("Dop853(tolerance: 0.0)", "tolerance must lie in"),
        ("DormandPrince(tolerance: 1e-20)", "tolerance must lie in"),
        ("DormandPrince(tolerance: inf)", "tolerance must lie in"),
    ] {
        let text = paper_with("    name:", &format!("    plant: {plant},\n    name:"));
        let msg = refuse(&text);
        assert!(
            msg.contains("field `plant`") && msg.contains(needle),
            "{plant}: {msg}"
        );
    }
}

#[test]
fn every_pose_near_the_euler_singularity_is_refused() {
    for (from, to, field) in [
        (
            "start: (0.0, 0.0, 2.0, 0.0, 0.0, 0.0)",
            "start: (0.0, 0.0, 2.0, 0.0, 1.5707963, 0.0)",
            "path.start",
        ),
        (
            "start: (0.0, 0.0, 2.0, 0.0, 0.0, 0.0)",
            "start: (0.0, 0.0, 2.0, 0.0, 1.3, 0.0)",
            "initial_offset", // with a pitch offset of 0.15 rad set below
        ),
        (
            "amplitude: (0.0, 0.0, 0.0, 0.05, 0.05, 0.0)",
            "amplitude: (0.0, 0.0, 0.0, 0.05, 1.5, 0.0)",
            "path.segments[7].amplitude",
        ),
    ] {
        let mut text = paper_with(from, to);
        if field == "initial_offset" {
            text = text.replacen(
                "initial_offset: (0.1, -0.1, 0.05, 0.0, 0.0, 0.05)",
                "initial_offset: (0.1, -0.1, 0.05, 0.0, 0.15, 0.05)",
                1,
            );
        }
        let msg = refuse(&text);
        assert!(
            msg.contains(&format!("field `{field}`")) && msg.contains("Euler singularity"),
            "{field}: {msg}"
        );
    }
}

#[test]
fn limits_must_be_finite_and_positive() {
    for v in ["0.0", "-1.0", "NaN", "inf"] {
        let text = paper_with(
            "    name:",
            &format!("    limits: (max_path_error: {v}, max_speed: 10.0),\n    name:"),
        );
        let msg = refuse(&text);
        assert!(msg.contains("limits.max_path_error"), "{v}: {msg}");
    }
}

/// The sensor, estimator, current and robust fields: NaN, negative, out of range and conflicting
/// values are refused with the field and the value; huge but valid values run to a report, never a
/// panic.
#[test]
fn sensor_estimator_current_and_robust_fields_are_validated() {
    let base = "    initial_offset: (0.1, -0.1, 0.05, 0.0, 0.0, 0.05),";
    let sensors = |extra: &str| {
        format!(
            "{base}\n    sensors: Some((eta_sigma: (0.01, 0.01, 0.01, 0.01, 0.01, 0.01), nu_sigma: (0.01, 0.01, 0.01, 0.01, 0.01, 0.01), seed: 1{extra})),"
        )
    };
    for (with, field, value) in [
        (sensors(", dropout: 1.0"), "sensors.dropout", "got 1"),
        (
            sensors(", eta_rate: (1.0, -1.0, 0.0, 0.0, 0.0, 0.0)"),
            "sensors.eta_rate[1]",
            "-1",
        ),
        (
            sensors(", nu_bias_walk: (0.0, 0.0, NaN, 0.0, 0.0, 0.0)"),
            "sensors.nu_bias_walk[2]",
            "NaN",
        ),
        (
            sensors(", eta_latency: (0.0, 0.0, 0.0, 0.0, 0.0, -0.01)"),
            "sensors.eta_latency[5]",
            "-0.01",
        ),
        (
            sensors(
                ", nu_rate: (5.0, 5.0, 5.0, 0.0, 0.0, 0.0), nu_latency: (0.0, 0.3, 0.0, 0.0, 0.0, 0.0)",
            ),
            "sensors.nu_latency[1]",
            "0.3 s exceeds the channel's sample interval 0.2 s",
        ),
        (
            sensors(", nu_phase: (inf, 0.0, 0.0, 0.0, 0.0, 0.0)"),
            "sensors.nu_phase[0]",
            "inf",
        ),
        (
            format!(
                "{}\n    noise: Some((eta_sigma: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), nu_sigma: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), seed: 1)),",
                sensors("")
            ),
            "sensors",
            "not both",
        ),
        (
            format!("{base}\n    current: Some((NaN, 0.0, 0.0, 0.0, 0.0, 0.0)),"),
            "current",
            "NaN",
        ),
        (
            format!(
                "{}\n    estimator: Some((kind: Kinematic, acceleration_sigma: Some((1.0, -0.5, 1.0, 1.0, 1.0, 1.0)))),",
                sensors("")
            ),
            "estimator",
            "acceleration_sigma[1]",
        ),
        (
            format!(
                "{}\n    estimator: Some((kind: ForceInput, bias_walk: Some((NaN, 0.0, 0.0, 0.0, 0.0, 0.0)))),",
                sensors("")
            ),
            "estimator",
            "bias_walk[0]",
        ),
        (
            // No noise anywhere and σ_a = 0: no gain is defined.
            format!(
                "{base}\n    estimator: Some((kind: Kinematic, acceleration_sigma: Some((0.0, 0.0, 0.0, 0.0, 0.0, 0.0)))),"
            ),
            "estimator",
            "acceleration σ > 0",
        ),
    ] {
        let msg = refuse(&paper_with(base, &with));
        assert!(
            msg.starts_with("bad.ron") && msg.contains(field) && msg.contains(value),
            "{field}: {msg}"
        );
    }
    for (robust, text) in [
        ("leakage: -1.0", "robust.leakage"),
        ("leakage: 1e9", "σh"),
        ("projection: Some(0.0)", "robust.projection"),
        ("dead_zone: NaN", "robust.dead_zone"),
    ] {
        let msg = refuse(&paper_with(
            "        order: 1,",
            &format!("        order: 1,\n        robust: ({robust}),"),
        ));
        assert!(
            msg.contains("field `controller`") && msg.contains(text),
            "{robust}: {msg}"
        );
    }
    // Huge but valid: a 1e6 s thruster lag and 1e6 Hz sensors run (the lag freezes the thrust at
    // zero, so the run ends by its own divergence report, not a panic).
    let text = paper_with(
        base,
        &format!(
            "{}\n    actuators: Some((lag: Some(1e6))),",
            sensors(", eta_rate: (1e6, 1e6, 1e6, 1e6, 1e6, 1e6)")
        ),
    );
    let s = Scenario::from_ron_str(&text, "huge.ron", None).expect("valid");
    let run = closed_loop::run_scenario(
        &s,
        closed_loop::RunOptions {
            duration: Some(20.0),
            lean: true,
        },
    )
    .expect("valid");
    assert!(!run.records.is_empty());
}

#[test]
fn the_builtin_vehicles_are_vehicle_dynamics_presets_under_their_file_names() {
    use vehicle_dynamics::presets::Preset;
    let names: Vec<&str> = closed_loop::scenario::BUILTIN_VEHICLES
        .iter()
        .map(|(n, _)| *n)
        .collect();
    assert_eq!(names.len(), Preset::ALL.len());
    for (name, text) in closed_loop::scenario::BUILTIN_VEHICLES {
        let preset = Preset::from_name(name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(*text, preset.ron_text(), "{name}");
    }
}

#[test]
fn an_edit_of_a_validated_scenario_is_validated_again_and_is_what_runs() {
    use closed_loop::scenario::{TimingSpec, VehicleSource};
    use closed_loop::{Actuation, Feedback, RunOptions};
    let s = Scenario::paper().expect("valid");
    for (bad, needle) in [(f64::NAN, "NaN"), (-0.1, "-0.1"), (5.0, "10 periods")] {
        let e = s
            .with_spec(|sp| sp.timing = TimingSpec::delay(bad))
            .expect_err("refused");
        let text = e.to_string();
        assert!(
            text.contains("timing.input_delay") && text.contains(needle),
            "{text}"
        );
    }
    let d = s
        .with_spec(|sp| sp.timing = TimingSpec::delay(0.05))
        .expect("valid");
    assert_eq!(d.spec().timing.input_delay, 0.05);
    assert_eq!(
        d.loop_settings(RunOptions::default()).timing.input_delay,
        0.05,
        "the run uses the edited, validated spec"
    );
    assert_eq!(
        d.vehicle().params(),
        s.vehicle().params(),
        "the plant is kept"
    );
    // A new vehicle source is loaded; the controller is told its M.
    let r = s
        .with_spec(|sp| sp.vehicle = VehicleSource::Builtin("rexrov_berg2012".into()))
        .expect("loads");
    assert_ne!(r.vehicle().name(), s.vehicle().name());
    assert_eq!(
        r.controller_mass(),
        vehicle_dynamics::VehicleModel::mass_matrix(r.vehicle())
    );
    // Another plant with an M the controller cannot be built with is refused, naming it.
    let e = s
        .with_plant(s.vehicle().clone(), vehicle_dynamics::Matrix6::zeros())
        .expect_err("refused");
    assert!(e.to_string().contains("controller"), "{e}");
    // Thrusters replace thrusters, never ideal actuation.
    let layout = vehicle_dynamics::thrusters::ThrusterLayout::new(
        &vehicle_dynamics::thrusters::bluerov2_heavy(
            vehicle_dynamics::thrusters::ThrustModel::T200 { volts: 16.0 },
        ),
    )
    .expect("layout");
    let e = s
        .clone()
        .with_actuation(Actuation::from_layout(
            layout,
            vehicle_dynamics::thrusters::AllocatorKind::BoxLeastSquares,
            Feedback::Measured,
        ))
        .expect_err("no actuators");
    assert!(e.to_string().contains("actuators"), "{e}");
}
