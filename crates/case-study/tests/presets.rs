//! The controller presets are the one source of truth: the paper's scenario file writes out
//! exactly `ControllerConfig::paper()`, and a scenario can name a preset instead of writing it.

use closed_loop::Scenario;
use closed_loop::SetupError;
use sg_adaptive::ControllerConfig;

const PAPER: &str = closed_loop::scenario::DEFAULT_SCENARIO;

/// paper.ron with its controller block replaced by `with`.
fn with_controller(with: &str) -> String {
    let start = PAPER.find("    controller: (").expect("a controller block");
    let end = PAPER[start..].find("\n    ),\n").expect("its end") + start + "\n    ),\n".len();
    format!(
        "{}    controller: {with},\n{}",
        &PAPER[..start],
        &PAPER[end..]
    )
}

#[test]
fn the_paper_scenario_writes_out_the_paper_preset() {
    let s = Scenario::paper().expect("valid");
    let mut preset = ControllerConfig::paper();
    preset.name = None;
    assert_eq!(s.spec().controller, preset);
}

#[test]
fn a_scenario_can_name_a_preset() {
    for name in ControllerConfig::PRESETS {
        let text = with_controller(&format!("\"{name}\""));
        let s = Scenario::from_ron_str(&text, "named.ron", None).expect("valid");
        assert_eq!(
            Some(s.spec().controller.clone()),
            ControllerConfig::preset(name)
        );
        assert_eq!(s.spec().controller.name.as_deref(), Some(name));
    }
    // The paper's preset by name runs exactly as the written-out one.
    let named =
        Scenario::from_ron_str(&with_controller("\"paper\""), "named.ron", None).expect("valid");
    let written = Scenario::paper().expect("valid");
    let opts = closed_loop::RunOptions {
        duration: Some(10.0),
        lean: true,
    };
    let (a, b) = (
        closed_loop::run_scenario(&named, opts).expect("runs"),
        closed_loop::run_scenario(&written, opts).expect("runs"),
    );
    assert_eq!(a.records.len(), b.records.len());
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(x.eta, y.eta);
    }
}

#[test]
fn an_unknown_preset_or_field_is_refused_with_line_and_column() {
    let text = with_controller("\"fast\"");
    let line = text
        .lines()
        .position(|l| l.contains("\"fast\""))
        .expect("present")
        + 1;
    match Scenario::from_ron_str(&text, "named.ron", None) {
        Err(SetupError::Parse {
            origin,
            line: l,
            message,
            ..
        }) => {
            assert_eq!(origin, "named.ron");
            assert_eq!(l, line);
            assert!(
                message.contains("\"fast\"") && message.contains("robust"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
    let text =
        with_controller("(order: 1, period: 0.1, k_p: Scalar(5.0), k_v: Scalar(5.0), bogus: 1)");
    match Scenario::from_ron_str(&text, "named.ron", None) {
        Err(SetupError::Parse {
            line: l, message, ..
        }) => {
            assert_eq!(l, line, "{message}");
            assert!(message.contains("bogus"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}
