//! A malformed or physically invalid scenario is refused before anything runs, naming the file,
//! line:column or field, and the value.

use case_study::{Scenario, SetupError};

fn paper_with(from: &str, to: &str) -> String {
    let text = case_study::scenario::DEFAULT_SCENARIO;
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
        case_study::scenario::BUILTIN_VEHICLES[0].1.replace(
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
