//! The case study's runs: the paper's claims as closed-loop bounds, divergence reporting, and the
//! command line.

use closed_loop::run_config;
use closed_loop::{RunOptions, Scenario, Stop, StopReason, run_scenario, summarise};
use std::process::Command;

#[test]
fn the_paper_case_study_settles_fast_into_a_residual_of_order_1e_4() {
    // The paper: a transient of about 5 s and a residual set of order 1e-4 (s = 1, h = 0.1 s,
    // M known only, U = 0 at start). Bounds, not the measured figures: ≤ 5 s into ‖η̃‖ < 1e-2,
    // and a steady median within [1e-5, 1e-3].
    let s = Scenario::paper().expect("valid");
    let run = run_scenario(&s, RunOptions::default()).expect("valid");
    assert_eq!(run.outcome, Stop::Completed);
    let sum = summarise(&run, 1e-2);
    let t = sum.transient.expect("settles");
    assert!(t <= 5.0, "transient {t} s");
    let med = sum.steady.expect("steady window").eta_err.median;
    assert!((1e-5..1e-3).contains(&med), "median {med:e}");
    // It flies the whole path.
    assert!(run.records.last().expect("records").t > s.reference().duration() - 0.2);
}

#[test]
fn a_diverging_run_ends_with_the_time_and_the_cause() {
    let s = Scenario::paper().expect("valid");
    let mut cfg = s.spec().controller.clone();
    cfg.normalised = false; // the plain law (28) with these gains blows up within a second
    let run =
        run_config(&s, &cfg, s.controller_mass(), RunOptions::default()).expect("valid config");
    match &run.outcome {
        Stop::Failed { t, cause } => {
            assert!(*t > 0.0 && *t < 10.0, "{t}");
            assert!(
                matches!(
                    cause,
                    StopReason::PathError { .. } | StopReason::Speed { .. } | StopReason::NonFinite
                ),
                "{cause}"
            );
        }
        other => panic!("expected a divergence, got {other:?}"),
    }
    let sum = summarise(&run, 1e-2);
    assert!(sum.transient.is_none());
}

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_case-study"))
}

#[test]
fn without_tau2_there_is_no_empty_branch_figure() {
    // The field scenario's robust preset has τ₂ off: no sample has a branch. Its folder first
    // holds a paper run's branches figure, which must not survive as a stale file.
    let dir = std::env::temp_dir().join(format!("cs-no-tau2-{}", std::process::id()));
    let run = |scenario: Option<&str>| {
        let mut c = exe();
        c.args(["--no-studies", "--out"]).arg(&dir);
        if let Some(s) = scenario {
            c.args(["--scenario", s]);
        }
        let out = c.output().expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let paper = run(None);
    assert!(dir.join("branches.png").exists());
    // The few suboptimal steps are counted, not rounded away ("1.00").
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("json"))
            .expect("valid");
    let suboptimal = summary["branches_transient"]["suboptimal"]
        .as_u64()
        .expect("count")
        + summary["branches_steady"]["suboptimal"]
            .as_u64()
            .expect("count");
    assert!(suboptimal > 0, "the paper run has suboptimal steps");
    assert!(
        paper.contains(&format!("({suboptimal} suboptimal)")),
        "{paper}"
    );
    let field = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/field.ron");
    let field_out = run(Some(field));
    assert!(field_out.contains("τ₂ off"), "{field_out}");
    assert!(dir.join("errors.png").exists());
    for f in ["branches.png", "branches.svg"] {
        assert!(!dir.join(f).exists(), "{f} drawn or left over without τ₂");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_command_line_writes_every_output_and_refuses_bad_scenarios() {
    let dir = std::env::temp_dir().join(format!("cs-cli-{}", std::process::id()));
    let out = exe()
        .args(["--no-studies", "--out"])
        .arg(&dir)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "samples.csv",
        "summary.json",
        "fig2_path.svg",
        "fig2_path.png",
        "fig3_eta.png",
        "fig4_nu.png",
        "errors.png",
        "tau.png",
        "branches.png",
    ] {
        let p = dir.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 100).unwrap_or(false),
            "{f} missing or empty"
        );
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let csv = std::fs::read_to_string(dir.join("samples.csv")).expect("csv");
    assert!(
        csv.starts_with("t,x,y,z,phi,theta,psi,ref_x"),
        "{}",
        &csv[..80]
    );
    assert!(csv.lines().count() > 2000);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("json"))
            .expect("valid JSON");
    assert!(json["transient"].as_f64().is_some(), "{json}");

    let bad = dir.join("bad.ron");
    std::fs::write(&bad, "(name: \"x\",").expect("write");
    let out = exe()
        .arg("--scenario")
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("never"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.ron:1:"), "{err}");
    assert!(
        !dir.join("never").exists(),
        "nothing may be written for an invalid scenario"
    );

    // A diverging run: outputs and the cause are still written, and the exit status is 1.
    let diverging = dir.join("diverging.ron");
    std::fs::write(
        &diverging,
        closed_loop::scenario::DEFAULT_SCENARIO.replacen(
            "period: 0.1,",
            "period: 0.1,\n        normalised: false,",
            1,
        ),
    )
    .expect("write");
    let out = exe()
        .arg("--scenario")
        .arg(&diverging)
        .args(["--no-studies", "--no-figures", "--out"])
        .arg(dir.join("div"))
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("DIVERGED at t = "));
    let json = std::fs::read_to_string(dir.join("div/summary.json")).expect("summary written");
    assert!(
        json.contains("Diverged") && json.contains("cause"),
        "{json}"
    );

    let help = exe().arg("--help").output().expect("runs");
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(
        text.contains("--scenario") && text.contains("--out") && text.contains("Exit status"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn atomic_writes_leave_nothing_on_failure() {
    let dir = std::env::temp_dir().join(format!("cs-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let target = dir.join("missing-folder").join("x.csv");
    assert!(figures::write_atomic(&target, b"data").is_err());
    assert!(!target.exists());
    let ok = dir.join("y.csv");
    figures::write_atomic(&ok, b"data").expect("writes");
    assert_eq!(std::fs::read(&ok).expect("read"), b"data");
    assert_eq!(
        std::fs::read_dir(&dir).expect("dir").count(),
        1,
        "only y.csv"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_adaptive_parameters_are_not_all_identifiable_from_the_path() {
    // Structure, not tuning: g₁ = [k; 0] and g₂ = [0; k] leave 2 × 18 entries of U₁₄, U₁₅ without
    // a regressor, and νₖν_j = ν_jνₖ makes 6 × 15 pairs of Coriolis entries act identically, so
    // the rank of the stacked regressor is at most 540 − 36 − 90 = 414.
    let s = Scenario::paper().expect("valid");
    let run = run_scenario(&s, RunOptions::default()).expect("valid");
    let id =
        case_study::report::identifiability(&run.records, s.controller_mass(), 4).expect("svd");
    assert_eq!(id.parameters, 540);
    assert_eq!(id.zero_columns, 36);
    assert!(id.rank <= 414 && id.rank > 300, "rank {}", id.rank);
    assert!(
        id.singular_values.windows(2).all(|w| w[0] >= w[1]),
        "sorted"
    );
}

#[test]
fn records_use_the_gains_the_controller_used_not_the_scenarios() {
    // The (h, s) grid clips K_p per cell; the records' ṽ and Q must be the controller's own
    // (14)–(15). Oracle: the controller's diagnostics on the noise-free loop (measurement = truth).
    use closed_loop::{ControlLaw, SgLaw, run_law};
    use sg_adaptive::{Controller, Gain};
    struct Recording(SgLaw, Vec<(f64, f64)>);
    impl ControlLaw for Recording {
        fn period(&self) -> f64 {
            self.0.period()
        }
        fn velocity_error_gain(&self) -> Option<vehicle_dynamics::Matrix6> {
            self.0.velocity_error_gain()
        }
        fn step(
            &mut self,
            t: f64,
            m: &sg_adaptive::Measurement,
            now: &sg_adaptive::ReferencePoint,
            next: &sg_adaptive::ReferencePoint,
        ) -> Result<closed_loop::LawOutput, closed_loop::LawError> {
            let d = self.0.controller.clone().step(m, now, next)?.diagnostics;
            self.1.push((d.v_tilde.norm(), d.q));
            self.0.step(t, m, now, next)
        }
    }
    let s = Scenario::paper().expect("valid");
    let mut cfg = s.spec().controller.clone();
    assert_eq!(cfg.k_p, Gain::Scalar(5.0));
    cfg.k_p = Gain::Scalar(2.0); // as a grid cell would clip it
    let controller = Controller::new(&cfg, s.controller_mass()).expect("valid");
    let mut law = Recording(SgLaw::new(controller), Vec::new());
    let run = run_law(
        &s,
        &mut law,
        RunOptions {
            duration: Some(3.0),
            ..RunOptions::default()
        },
    )
    .expect("the loop builds");
    assert_eq!(run.records.len(), law.1.len());
    for (r, (v, q)) in run.records.iter().zip(&law.1) {
        assert!(
            (r.v_err - v).abs() <= 1e-12 * v.max(1.0),
            "t = {}: {} vs {v}",
            r.t,
            r.v_err
        );
        assert!(
            (r.q - q).abs() <= 1e-12 * q.max(1.0),
            "t = {}: {} vs {q}",
            r.t,
            r.q
        );
    }
    // With the scenario's K_p = 5 the records would differ (the test can fail).
    let first = &run.records[1];
    assert!(first.eta_err > 1e-3);
}

#[test]
fn studies_stay_valid_and_relative_paths_follow_the_scenario_file() {
    // A scenario outside the working directory, naming its vehicle by a relative path, at an h
    // where the old fixed K_v values of the branch study would break (39): it must run every
    // study with the vehicle beside the scenario and exit 0 (or 1 on a divergence), never 2 or 3.
    let dir = std::env::temp_dir().join(format!("cs-rel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("vehicles")).expect("dir");
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/vehicles/bluerov2_heavy_wu2018.ron"
        ),
        dir.join("vehicles/rov.ron"),
    )
    .expect("copy");
    let text = closed_loop::scenario::DEFAULT_SCENARIO
        .replacen(
            "vehicle: Builtin(\"bluerov2_heavy_vonbenzon2022\")",
            "vehicle: File(\"vehicles/rov.ron\")",
            1,
        )
        .replacen("period: 0.1,", "period: 0.25,", 1);
    std::fs::write(dir.join("scenario.ron"), text).expect("write");
    let out = exe()
        .current_dir(std::env::temp_dir())
        .args(["--no-figures", "--scenario"])
        .arg(dir.join("scenario.ron"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .expect("runs");
    let code = out.status.code();
    assert!(
        matches!(code, Some(0 | 1)),
        "exit {code:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("out/report.md")).expect("report written");
    // The branch study ran at a₁K_v < 2 for h = 0.25 (K_v up to 0.99/0.25 = 3.96).
    assert!(report.contains("K_v = 3.96 (a₁K_v = 0.99)"), "{report}");
    assert!(report.contains("## A second vehicle"), "{report}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn help_documents_every_exit_code() {
    let out = exe().arg("--help").output().expect("runs");
    let help = String::from_utf8_lossy(&out.stdout);
    for code in [
        "0 on success",
        "1 if the main run diverged",
        "2 if the scenario",
        "3 if writing",
    ] {
        assert!(help.contains(code), "--help lacks `{code}`:\n{help}");
    }
}
