//! The PNG figures are faithful to their data: rasterised from the SVG (the same picture), with no
//! segment lost and no peak inflated — the failure modes of the bitmap backend used before
//! (a missing stretch of the side view in `fig2_path.png`, τ peaks 1.5–2.4× too tall in `tau.png`).
//! The oracle is geometric: the coloured pixels of a known line.

use case_study::plots::{
    Figure, LegendPlacement, Panel, Series, audit, legend_layout, rasterise, save, svg,
};
use case_study::report::markdown::grid_series;
use case_study::report::studies::GridCell;
use case_study::{Outcome, Record, RunResult, summarise};
use plotters::prelude::{RGBColor, SeriesLabelPosition};

const LINE: RGBColor = RGBColor(214, 39, 40);

fn figure(series: Vec<Series>) -> Figure {
    Figure {
        title: "test".into(),
        grid: (1, 1),
        panels: vec![Panel {
            title: "panel".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series,
            log_y: false,
            equal_axes: false,
        }],
        size: (900, 600),
    }
}

fn line(points: Vec<(f64, f64)>) -> Series {
    Series {
        name: "line".into(),
        points,
        color: LINE,
        markers: false,
    }
}

/// The pixels within a small distance of the line's colour (anti-aliased edges are excluded, the
/// 2-px core is in).
fn line_pixels(pixmap: &resvg::tiny_skia::Pixmap) -> Vec<(u32, u32)> {
    let w = pixmap.width();
    pixmap
        .pixels()
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            let (r, g, b) = (p.red() as i32, p.green() as i32, p.blue() as i32);
            (r - 214).abs() < 40 && (g - 39).abs() < 40 && (b - 40).abs() < 40
        })
        .map(|(i, _)| (i as u32 % w, i as u32 / w))
        .collect()
}

fn rows_and_columns(px: &[(u32, u32)]) -> (Vec<u32>, Vec<u32>) {
    let mut cols: Vec<u32> = px.iter().map(|p| p.0).collect();
    let mut rows: Vec<u32> = px.iter().map(|p| p.1).collect();
    cols.sort_unstable();
    cols.dedup();
    rows.sort_unstable();
    rows.dedup();
    (cols, rows)
}

fn largest_gap(sorted: &[u32]) -> u32 {
    sorted.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
}

/// A diagonal across the whole plot covers every pixel column and row between its ends: a lost
/// segment would leave a gap.
#[test]
fn a_diagonal_line_has_no_missing_segment() {
    let fig = figure(vec![line(
        (0..=100).map(|k| (k as f64, k as f64)).collect(),
    )]);
    let px = line_pixels(&rasterise(&svg(&fig).expect("svg")).expect("png"));
    let (cols, rows) = rows_and_columns(&px);
    assert!(
        cols.len() > 600 && rows.len() > 400,
        "{} columns, {} rows",
        cols.len(),
        rows.len()
    );
    assert!(
        largest_gap(&cols) <= 1,
        "a gap of {} px columns",
        largest_gap(&cols)
    );
    assert!(
        largest_gap(&rows) <= 1,
        "a gap of {} px rows",
        largest_gap(&rows)
    );
}

/// A steep, narrow spike reaches exactly as high as a plateau of the same value drawn beside it
/// (not higher: the bitmap backend inflated such peaks), and its flanks are continuous (steep
/// curves must not turn dashed).
#[test]
fn a_steep_spike_is_drawn_to_its_true_height_without_dashes() {
    let mut pts = vec![
        (0.0, 0.0),
        (30.0, 0.0),
        (30.05, 10.0),
        (30.1, 0.0),
        (60.0, 0.0),
    ];
    pts.extend([(60.0, 0.0), (70.0, 10.0), (90.0, 10.0), (100.0, 0.0)]);
    let fig = figure(vec![line(pts)]);
    let px = line_pixels(&rasterise(&svg(&fig).expect("svg")).expect("png"));
    let (cols, _) = rows_and_columns(&px);
    let (x_min, x_max) = (cols[0] as f64, *cols.last().expect("some") as f64);
    let at = |x: f64| x_min + (x_max - x_min) * x / 100.0;
    let top_near = |x: f64, half: f64| {
        px.iter()
            .filter(|p| (p.0 as f64 - at(x)).abs() <= half)
            .map(|p| p.1)
            .min()
            .expect("pixels near x")
    };
    let spike_top = top_near(30.05, 3.0);
    let plateau_top = top_near(80.0, 3.0);
    assert!(
        (spike_top as i64 - plateau_top as i64).abs() <= 3,
        "spike top at row {spike_top}, plateau at row {plateau_top}"
    );
    // The spike's column: every row from its base to its top is coloured.
    let mut spike_rows: Vec<u32> = px
        .iter()
        .filter(|p| (p.0 as f64 - at(30.05)).abs() <= 3.0)
        .map(|p| p.1)
        .collect();
    spike_rows.sort_unstable();
    spike_rows.dedup();
    assert!(largest_gap(&spike_rows) <= 1, "the spike's flank is broken");
}

/// Nothing is drawn outside the frame: every line pixel lies inside the plot's own panel.
#[test]
fn lines_stay_inside_their_panel() {
    let mut fig = figure(vec![line(vec![(0.0, 0.0), (1.0, 1.0)])]);
    fig.grid = (2, 1);
    fig.panels.push(Panel {
        title: "below".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        series: vec![],
        log_y: false,
        equal_axes: false,
    });
    let px = line_pixels(&rasterise(&svg(&fig).expect("svg")).expect("png"));
    assert!(!px.is_empty());
    assert!(
        px.iter().all(|p| p.1 < 300),
        "a line pixel in the lower panel"
    );
}

/// The PNG written beside the SVG is that SVG's rasterisation, pixel for pixel.
#[test]
fn the_png_is_the_svg_rasterised() {
    let dir = std::env::temp_dir().join(format!("figures-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let fig = figure(vec![line(vec![(0.0, 1.0), (1.0, -1.0), (2.0, 0.5)])]);
    save(&dir, "f", &fig).expect("saved");
    let text = std::fs::read_to_string(dir.join("f.svg")).expect("svg");
    let png = resvg::tiny_skia::Pixmap::load_png(dir.join("f.png")).expect("png decodes");
    let again = rasterise(&text).expect("rasterises");
    assert_eq!((png.width(), png.height()), (900, 600));
    assert!(
        png.data() == again.data(),
        "the PNG differs from its SVG's picture"
    );
    // The tilde of η̃ is a combining character: the SVG keeps it, and the embedded font has it.
    assert!(
        svg(&Figure {
            title: "‖η̃‖".into(),
            ..fig
        })
        .expect("svg")
        .contains("η̃")
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn the_legend_goes_to_an_empty_corner_or_beside_the_plot() {
    let panel = |pts: Vec<(f64, f64)>| Panel {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        series: vec![line(pts.clone()), line(pts)],
        log_y: false,
        equal_axes: false,
    };
    let (r, px) = ((0.0, 100.0), (800.0, 500.0));
    let corner = |p: LegendPlacement| match p {
        LegendPlacement::Inside(c) => Some(c),
        LegendPlacement::Outside => None,
    };
    // A rising line fills the lower-left and upper-right corners: upper left is free.
    let rising = panel((0..=100).map(|k| (k as f64, k as f64)).collect());
    let c = corner(legend_layout(&rising, r, r, px));
    assert!(matches!(c, Some(SeriesLabelPosition::UpperLeft)), "{c:?}");
    // Data only near the top: the legend goes low.
    let high = panel((0..=100).map(|k| (k as f64, 95.0)).collect());
    let c = corner(legend_layout(&high, r, r, px));
    assert!(matches!(c, Some(SeriesLabelPosition::LowerRight)), "{c:?}");
    // A line through every corner (a V and a Λ): beside the plot.
    let mut both: Vec<(f64, f64)> = (0..=100)
        .map(|k| (k as f64, (k as f64 - 50.0).abs() * 2.0))
        .collect();
    both.extend((0..=100).map(|k| (k as f64, 100.0 - (k as f64 - 50.0).abs() * 2.0)));
    assert!(corner(legend_layout(&panel(both.clone()), r, r, px)).is_none());
    // And then the figure draws it there, its lines still whole and alone in their colour.
    let mut fig = figure(vec![
        line(both.clone()),
        Series {
            color: RGBColor(44, 160, 44),
            ..line(both)
        },
    ]);
    fig.panels[0].series[1].name = "second".into();
    let text = svg(&fig).expect("svg");
    assert_eq!(audit(&text, &rasterise(&text).expect("png")), (0.0, 0.0));
}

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
        Outcome::Diverged {
            t: 3.0,
            cause: "test".into(),
        }
    } else {
        Outcome::Completed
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
    let scenario = case_study::Scenario::paper().expect("valid");
    let run = case_study::run_scenario(&scenario, case_study::RunOptions::default()).expect("runs");
    let dir = std::env::temp_dir().join(format!("figures-case-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    case_study::plots::run_figures(&dir, &run.records, "case study").expect("figures");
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

/// The oracle itself can fail: a PNG with a blanked stretch of a line is caught, and so is a
/// stray stroke of a line's colour.
#[test]
fn the_fidelity_oracle_catches_a_blank_stretch_and_a_stray_stroke() {
    let fig = figure(vec![line(
        (0..=100)
            .map(|k| (k as f64, (k as f64 / 10.0).sin()))
            .collect(),
    )]);
    let text = svg(&fig).expect("svg");
    let clean = rasterise(&text).expect("png");
    assert_eq!(audit(&text, &clean), (0.0, 0.0));
    let mut blanked = clean.clone();
    let w = blanked.width() as usize;
    for y in 0..blanked.height() as usize {
        for x in 400..460 {
            blanked.pixels_mut()[y * w + x] =
                resvg::tiny_skia::PremultipliedColorU8::from_rgba(255, 255, 255, 255)
                    .expect("opaque");
        }
    }
    assert!(audit(&text, &blanked).0 > 0.03);
    let mut stray = clean;
    for y in 100..110 {
        for x in 100..200 {
            stray.pixels_mut()[y * w + x] =
                resvg::tiny_skia::PremultipliedColorU8::from_rgba(214, 39, 40, 255)
                    .expect("opaque");
        }
    }
    assert!(audit(&text, &stray).1 > 0.01);
}

/// What the case study's figures show, read back from the SVGs: τ as the stairs of the
/// zero-order hold actually applied, the reference drawn over the response (visible where they
/// coincide), position and attitude errors apart, each axis with its unit.
#[test]
fn the_case_study_figures_show_stairs_the_reference_and_units() {
    let scenario = case_study::Scenario::paper().expect("valid");
    let run = case_study::run_scenario(&scenario, case_study::RunOptions::default()).expect("runs");
    let dir = std::env::temp_dir().join(format!("figures-content-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    case_study::plots::run_figures(&dir, &run.records, "case study").expect("figures");
    let svg = |name: &str| std::fs::read_to_string(dir.join(name)).expect(name);
    let long = |text: &str| -> Vec<(case_study::plots::Rgb, Vec<(f64, f64)>)> {
        case_study::plots::polylines(text)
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
    std::fs::remove_dir_all(&dir).ok();
}
