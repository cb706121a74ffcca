//! The PNG figures are faithful to their data: rasterised from the SVG (the same picture), with no
//! segment lost and no peak inflated — the failure modes of the bitmap backend used before
//! (a missing stretch of the case study's side view, τ peaks 1.5–2.4× too tall).
//! The oracle is geometric: the coloured pixels of a known line.

use figures::{Figure, LegendPlacement, Panel, Series, audit, legend_layout, rasterise, save, svg};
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
            spans: Vec::new(),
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
        spans: Vec::new(),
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
        spans: Vec::new(),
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

/// A logarithmic axis is labelled however narrow or wide its range: at least two labels within
/// a factor of 1.5 (a sweep's residuals), one per decade over a few decades, at most eight over
/// many; every tick inside the range and an integer multiple of a power of ten.
#[test]
fn log_axes_carry_readable_ticks_over_any_range() {
    for (lo, hi) in [
        (4.1e-2, 6.0e-2),
        (3e-2, 2e-1),
        (1e-3, 5e-1),
        (2e-7, 3e-3),
        (1e-14, 2.0),
        (1e-300, 1e10),
    ] {
        let (bold, light) = figures::log_ticks(lo, hi);
        let decades = hi.log10() - lo.log10();
        assert!(bold.len() >= 2, "[{lo:e}, {hi:e}]: labels {bold:?}");
        assert!(bold.len() <= 9, "[{lo:e}, {hi:e}]: {} labels", bold.len());
        if (2.0..=6.0).contains(&decades) {
            assert!(bold.len() >= decades.floor() as usize);
        }
        for v in bold.iter().chain(&light) {
            assert!(
                (lo * 0.999_999..=hi * 1.000_001).contains(v),
                "{v:e} outside"
            );
            let k = v.log10().floor();
            let m = v / 10f64.powf(k);
            assert!(
                (m - m.round()).abs() < 1e-9,
                "{v:e} not a multiple of 10^{k}"
            );
        }
        assert!(bold.windows(2).all(|w| w[0] < w[1]), "{bold:?} unordered");
    }
    assert_eq!(figures::log_ticks(0.0, 1.0), (Vec::new(), Vec::new()));
    assert_eq!(figures::log_ticks(1.0, f64::NAN), (Vec::new(), Vec::new()));
}
