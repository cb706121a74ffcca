//! The case study's figures: every PNG shows its SVG's lines and nothing else, the stairs of a
//! sampled signal, the reference and units, a diverged order marked (the drawing itself is tested
//! in the `figures` crate).

use case_study::report::markdown::grid_series;
use case_study::report::studies::GridCell;
use closed_loop::{Record, RunResult, Stop, summarise};
use figures::audit;

fn record(t: f64, err: f64) -> Record {
    Record {
        t,
        eta: [0.0; 6],
        eta_r: [0.0; 6],
        nu: [0.0; 6],
        nu_r: [0.0; 6],
        tau: [0.0; 6],
        eta_err: err,
        v_err: err,
        q: 0.0,
        branch: None,
        discriminant_is_noise: false,
        saturated: false,
        u_norm: 0.0,
        ref_speed: 0.0,
    }
}

fn cell(h: f64, order: usize, diverged: bool) -> GridCell {
    let records: Vec<Record> = (0..200)
        .map(|k| record(k as f64 * h, 1e-2 * (-(k as f64) / 10.0).exp() + 1e-5))
        .collect();
    let outcome = if diverged {
        Stop::Failed {
            t: 3.0,
            cause: closed_loop::StopReason::NonFinite,
        }
    } else {
        Stop::Completed
    };
    let run = RunResult {
        records,
        outcome,
        h,
        actuation: vec![],
        thrusters: 0,
    };
    GridCell {
        h,
        order,
        k_p: 1.0,
        k_v: 1.0,
        summary: summarise(&run, 1e-3),
    }
}

/// A cell that diverged is not a result: it is named in its order's one legend entry, never drawn
/// at a made-up height; an order whose every cell diverged has an entry and no points.
#[test]
fn a_diverged_order_is_marked_not_silently_empty() {
    let grid = vec![
        cell(0.05, 1, false),
        cell(0.1, 1, false),
        cell(0.05, 4, true),
        cell(0.1, 4, true),
    ];
    let series = grid_series(&grid);
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, vec!["s = 1", "s = 4 (diverged at h = 0.05, 0.1)"]);
    assert!(!series[0].markers && series[0].points.len() == 2);
    assert!(series[1].points.is_empty(), "{:?}", series[1].points);
    // One entry per order, whatever mix of settled and diverged cells it has.
    let grid = vec![
        cell(0.05, 3, false),
        cell(0.1, 3, true),
        cell(0.2, 3, false),
    ];
    let series = grid_series(&grid);
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].name, "s = 3 (diverged at h = 0.1)");
    assert_eq!(series[0].points.len(), 2);
    // An order that settled at one h only is drawn as a point (a one-point line shows nothing).
    let grid = vec![cell(0.05, 2, false), cell(0.1, 2, true)];
    let series = grid_series(&grid);
    assert!(
        series[0].markers && series[0].points.len() == 1,
        "{:?}",
        series[0]
    );
    assert_eq!(series.len(), 1);
    assert_eq!(series[0].name, "s = 2 (diverged at h = 0.1)");
}

/// Every figure of the paper's case study: no stretch of a data line is missing from the PNG and
/// no line colour appears where its SVG has no line. (The bitmap backend used before failed the
/// first on `fig2_path`: 112 px of the side view's z = −12 m trace were blank.)
#[test]
fn every_case_study_png_shows_its_svgs_lines_and_nothing_else() {
    let (_, _, dir) = paper_figures("figures-case");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).expect("dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "svg") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("svg");
        let png = resvg::tiny_skia::Pixmap::load_png(path.with_extension("png")).expect("png");
        let (missing, stray) = audit(&text, &png);
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        assert!(
            missing < 1e-3,
            "{name}: {:.2} % of its lines missing",
            100.0 * missing
        );
        assert!(
            stray < 1e-3,
            "{name}: {:.2} % of a line's colour off its line",
            100.0 * stray
        );
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} figures");
    std::fs::remove_dir_all(&dir).expect("clean up");
}

/// The paper's run and its figures, drawn into a fresh temporary folder named `name`.
fn paper_figures(
    name: &str,
) -> (
    closed_loop::Scenario,
    closed_loop::RunResult,
    std::path::PathBuf,
) {
    let scenario = closed_loop::Scenario::paper().expect("valid");
    let run =
        closed_loop::run_scenario(&scenario, closed_loop::RunOptions::default()).expect("runs");
    let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let holds = scenario.spec().path.holds();
    case_study::plots::run_figures(&dir, &run.records, "case study", &holds).expect("figures");
    (scenario, run, dir)
}

/// What the case study's figures show, read back from the SVGs: τ as the stairs of the
/// zero-order hold actually applied, the reference drawn over the response (visible where they
/// coincide), position and attitude errors apart, each axis with its unit.
#[test]
fn the_case_study_figures_show_stairs_the_reference_and_units() {
    let (scenario, run, dir) = paper_figures("figures-content");
    let svg = |name: &str| std::fs::read_to_string(dir.join(name)).expect(name);
    let long = |text: &str| -> Vec<(figures::Rgb, Vec<(f64, f64)>)> {
        figures::polylines(text)
            .into_iter()
            .filter(|(_, p)| p.len() > 50)
            .collect()
    };
    // τ: six data lines, each only horizontal and vertical segments, both kinds present.
    let tau = long(&svg("tau.svg"));
    assert_eq!(tau.len(), 6, "{} τ lines", tau.len());
    for (colour, pts) in &tau {
        let (mut flat, mut steep) = (0, 0);
        for w in pts.windows(2) {
            let (dx, dy) = ((w[1].0 - w[0].0).abs(), (w[1].1 - w[0].1).abs());
            assert!(dx < 1e-9 || dy < 1e-9, "{colour:?}: a sloped segment {w:?}");
            if dy < 1e-9 && dx > 0.0 {
                flat += 1;
            } else if dx < 1e-9 && dy > 0.0 {
                steep += 1;
            }
        }
        assert!(
            flat > 100 && steep > 10,
            "{colour:?}: {flat} holds, {steep} jumps"
        );
    }
    // Figs 2–4: in every panel the black reference is drawn after (over) the response.
    for name in ["fig2_path.svg", "fig3_eta.svg", "fig4_nu.svg"] {
        let lines = long(&svg(name));
        let black = lines.iter().filter(|(c, _)| *c == (0, 0, 0)).count();
        assert!(black >= 3, "{name}: {black} reference lines");
        for (k, (c, _)) in lines.iter().enumerate() {
            if *c == (0, 0, 0) {
                assert!(
                    k > 0 && lines[k - 1].0 != (0, 0, 0),
                    "{name}: reference line {k} not drawn over a response"
                );
            }
        }
    }
    // Errors: position and attitude in their own panels, with units.
    let errors = svg("errors.svg");
    for label in [
        "position error (m)",
        "attitude error (rad)",
        "‖ṽ‖ (m/s and rad/s together)",
    ] {
        assert!(
            errors.contains(label),
            "errors.svg lacks the axis label {label:?}"
        );
    }
    // The path's holds shaded in each of its three panels, spanning the hold's share of the
    // time axis (the paper's path holds 0–2 s, …).
    let holds = scenario.spec().path.holds();
    assert!(!holds.is_empty());
    let shaded: Vec<f64> = errors
        .split("<rect")
        .skip(1)
        .filter(|r| {
            r.contains(&format!(
                "fill=\"#{:02X}{:02X}{:02X}\"",
                figures::SPAN.0,
                figures::SPAN.1,
                figures::SPAN.2
            ))
        })
        .filter_map(|r| {
            let attr = |name: &str| -> Option<f64> {
                let at = r.find(&format!(" {name}=\""))? + name.len() + 3;
                r[at..].split('"').next()?.parse().ok()
            };
            attr("width")
        })
        .collect();
    assert_eq!(shaded.len(), 3 * holds.len(), "shaded spans {shaded:?}");
    let duration = run.records.last().expect("records").t;
    let total: f64 = shaded.iter().sum::<f64>() / 3.0;
    let held: f64 = holds.iter().map(|(a, b)| b - a).sum();
    // Widths in pixels: their share of the sum over one panel against the holds' share of time,
    // measured against the plot width implied by the first hold.
    let px_per_s = shaded[0] / (holds[0].1 - holds[0].0);
    assert!(
        (total / px_per_s - held).abs() < 0.02 * duration,
        "shaded {:.1} s of {held:.1} s held",
        total / px_per_s
    );
    assert!(errors.contains("shaded: the path holds still"));
    std::fs::remove_dir_all(&dir).ok();
}
