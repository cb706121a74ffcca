//! Figures (SVG and PNG), pure Rust, no system font packages: plotters draws the SVG (its text
//! measured with ab_glyph and the DejaVu Sans font embedded by the `dejavu` crate), and resvg
//! rasterises that same SVG into the PNG, with the same embedded font. The PNG is the SVG's
//! picture: no second drawing path whose artefacts could differ from it (plotters' bitmap
//! backend, used before, lost segments of 2-px lines and inflated steep peaks).

use crate::output::write_atomic;
use crate::simulate::Record;
use plotters::coord::Shift;
use plotters::prelude::*;
use sg_adaptive::Branch;
use std::path::Path;
use std::sync::Once;

/// Registers the embedded font once per process.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is valid TrueType; a failure would only cost the labels of the PNG figures.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// One curve.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Draw as points instead of a line.
    pub markers: bool,
}

/// One chart of a figure.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Equal scales on both axes (maps).
    pub equal_axes: bool,
}

/// A figure: panels on a grid.
#[derive(Clone, Debug)]
pub struct Figure {
    /// Caption.
    pub title: String,
    /// (rows, columns).
    pub grid: (usize, usize),
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Pixel size.
    pub size: (u32, u32),
}

/// Line colours.
pub const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];
/// The reference's colour.
pub const REFERENCE: RGBColor = RGBColor(0, 0, 0);

fn range(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for &(a, b) in &s.points {
            if !(a.is_finite() && b.is_finite()) || (panel.log_y && b <= 0.0) {
                continue;
            }
            x = (x.0.min(a), x.1.max(a));
            y = (y.0.min(b), y.1.max(b));
        }
    }
    if !x.0.is_finite() {
        x = (0.0, 1.0);
        y = if panel.log_y { (1e-6, 1.0) } else { (0.0, 1.0) };
    }
    if panel.log_y {
        y = (y.0.max(y.1 * 1e-14).max(1e-300) * 0.5, y.1 * 2.0);
    } else {
        let pad = ((y.1 - y.0) * 0.05).max(1e-9 * (1.0 + y.1.abs()));
        y = (y.0 - pad, y.1 + pad);
    }
    if x.1 <= x.0 {
        x.1 = x.0 + 1.0;
    }
    if panel.equal_axes {
        let (wx, wy) = (x.1 - x.0, y.1 - y.0);
        let w = wx.max(wy);
        let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
        x = (cx - 0.5 * w, cx + 0.5 * w);
        y = (cy - 0.5 * w, cy + 0.5 * w);
    }
    (x, y)
}

/// Font sizes (px): the figure's title, a panel's caption, axis descriptions, tick labels and
/// legends. Sized to be read on a page at the figures' 1300–1500 px widths.
const TITLE_PX: u32 = 26;
const CAPTION_PX: u32 = 20;
const AXIS_PX: u32 = 17;
const LABEL_PX: u32 = 15;

/// The series with a legend entry (those with a name).
fn named(panel: &Panel) -> impl Iterator<Item = &Series> {
    panel.series.iter().filter(|s| !s.name.is_empty())
}

/// The legend's box as fractions (width, height) of a plot area of `plot_px` pixels: a line
/// sample and the longest name at the legend's font size, one row per named series.
fn legend_box(panel: &Panel, plot_px: (f64, f64)) -> (f64, f64) {
    let chars = named(panel)
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let px = f64::from(LABEL_PX);
    let width = 40.0 + 0.62 * px * chars;
    let height = 12.0 + (px + 7.0) * named(panel).count() as f64;
    (
        (width / plot_px.0.max(1.0)).min(1.0),
        (height / plot_px.1.max(1.0)).min(0.9),
    )
}

/// Where a panel's legend goes.
#[derive(Clone, Debug)]
pub enum LegendPlacement {
    /// Inside the plot, in this corner, where its box covers no data point.
    Inside(SeriesLabelPosition),
    /// Below the plot, in columns: every corner has data under the legend's box.
    Outside,
}

/// Where the legend goes: the first corner (upper right, upper left, lower right, lower left)
/// whose legend-sized box holds no data point, or below the plot when there is none — the legend
/// never covers data, and the axes keep the data's range.
pub fn legend_layout(
    panel: &Panel,
    x: (f64, f64),
    y: (f64, f64),
    plot_px: (f64, f64),
) -> LegendPlacement {
    let (w, h) = legend_box(panel, plot_px);
    let scale = |b: f64| if panel.log_y { b.log10() } else { b };
    let fy = |b: f64| (scale(b) - scale(y.0)) / (scale(y.1) - scale(y.0));
    let count = |corner: (f64, f64, f64, f64)| {
        panel
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|&&(a, b)| {
                let (u, v) = ((a - x.0) / (x.1 - x.0), fy(b));
                u.is_finite()
                    && v.is_finite()
                    && (corner.0..=corner.1).contains(&u)
                    && (corner.2..=corner.3).contains(&v)
            })
            .count()
    };
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - w, 1.0, 1.0 - h, 1.0),
        ),
        (SeriesLabelPosition::UpperLeft, (0.0, w, 1.0 - h, 1.0)),
        (SeriesLabelPosition::LowerRight, (1.0 - w, 1.0, 0.0, h)),
        (SeriesLabelPosition::LowerLeft, (0.0, w, 0.0, h)),
    ];
    for (corner, bx) in corners {
        if count(bx) == 0 {
            return LegendPlacement::Inside(corner);
        }
    }
    LegendPlacement::Outside
}

/// The layout of a legend below the plot in a panel `width` pixels wide: (columns, rows,
/// column width, height) in pixels.
fn below_legend_layout(panel: &Panel, width: u32) -> (u32, u32, u32, u32) {
    let chars = named(panel)
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let column = (56.0 + 0.62 * f64::from(LABEL_PX) * chars).ceil() as u32;
    let n = named(panel).count() as u32;
    let columns = (width.saturating_sub(84) / column.max(1)).clamp(1, n.max(1));
    let rows = n.div_ceil(columns);
    (columns, rows, column, 14 + rows * (LABEL_PX + 8))
}

/// Draws a legend in its own area below the plot: a line or marker sample and the name of each
/// named series, in columns from the plot's left edge.
fn draw_below_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    columns: u32,
    column: u32,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let row = LABEL_PX as i32 + 8;
    for (k, s) in named(panel).enumerate() {
        let (c, r) = (k as u32 % columns, k as u32 / columns);
        let (x, y) = (84 + (c * column) as i32, 8 + row / 2 + r as i32 * row);
        if s.markers {
            area.draw(&Circle::new((x + 12, y), 3, s.color.filled()))
                .map_err(err)?;
        } else {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 24, y)],
                s.color.stroke_width(2),
            ))
            .map_err(err)?;
        }
        area.draw(&Text::new(
            s.name.as_str(),
            (x + 32, y - LABEL_PX as i32 / 2 - 1),
            ("sans-serif", LABEL_PX),
        ))
        .map_err(err)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = range(panel);
    // The plot area in pixels (the panel less its caption, label areas and margins).
    let (pw, ph) = area.dim_in_pixel();
    let plot_px = (
        f64::from(pw) - 84.0 - 20.0,
        f64::from(ph) - 46.0 - 20.0 - 30.0,
    );
    let with_legend = named(panel).count() > 1;
    let placement = if with_legend {
        legend_layout(panel, (x0, x1), (y0, y1), plot_px)
    } else {
        LegendPlacement::Inside(SeriesLabelPosition::UpperRight)
    };
    let (area, corner) = match placement {
        LegendPlacement::Inside(corner) => (area.clone(), Some(corner)),
        LegendPlacement::Outside => {
            let (columns, _, column, height) = below_legend_layout(panel, pw);
            let (plot, legend) = area.split_vertically(ph.saturating_sub(height.min(ph / 2)));
            draw_below_legend(&legend, panel, columns, column)?;
            (plot, None)
        }
    };
    let x_labels = ((f64::from(pw) - 104.0) / 110.0).clamp(3.0, 12.0) as usize;
    let mut builder = ChartBuilder::on(&area);
    builder
        .caption(&panel.title, ("sans-serif", CAPTION_PX))
        .margin(10)
        .x_label_area_size(46)
        .y_label_area_size(84);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let log_label = |v: &f64| format!("{v:.0e}");
    let lin_label = |v: &f64| {
        let a = v.abs();
        if a < 1e-12 {
            "0".to_owned()
        } else if !(1e-3..1e4).contains(&a) {
            format!("{v:.1e}")
        } else {
            format!("{}", (v * 1e6).round() / 1e6)
        }
    };
    macro_rules! body {
        ($chart:expr, $fmt:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .y_label_formatter($fmt)
                .x_label_formatter(&lin_label)
                .x_labels(x_labels)
                .label_style(("sans-serif", LABEL_PX))
                .axis_desc_style(("sans-serif", AXIS_PX))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for s in &panel.series {
                let color = s.color;
                let pts =
                    s.points.iter().copied().filter(|&(a, b)| {
                        a.is_finite() && b.is_finite() && (!panel.log_y || b > 0.0)
                    });
                // Only named series get a legend entry.
                let has_name = !s.name.is_empty();
                if s.markers {
                    let anno = chart
                        .draw_series(pts.map(|p| Circle::new(p, 3, color.filled())))
                        .map_err(err)?;
                    if has_name {
                        anno.label(s.name.as_str())
                            .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
                    }
                } else {
                    let anno = chart
                        .draw_series(LineSeries::new(
                            pts,
                            color.stroke_width(if color == REFERENCE { 1 } else { 2 }),
                        ))
                        .map_err(err)?;
                    if has_name {
                        anno.label(s.name.as_str()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    }
                }
            }
            if let (true, Some(corner)) = (with_legend, corner.clone()) {
                chart
                    .configure_series_labels()
                    .label_font(("sans-serif", LABEL_PX))
                    .background_style(WHITE.mix(0.9))
                    .border_style(RGBColor(180, 180, 180))
                    .position(corner)
                    .draw()
                    .map_err(err)?;
            }
        }};
    }
    if panel.log_y {
        body!(
            builder
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?,
            &log_label
        );
    } else {
        body!(
            builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?,
            &lin_label
        );
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(&fig.title, ("sans-serif", TITLE_PX))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly(fig.grid);
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The figure as SVG text.
///
/// # Errors
/// A drawing error.
pub fn svg(fig: &Figure) -> Result<String, String> {
    register_font();
    let mut svg = String::new();
    draw_figure(
        SVGBackend::with_string(&mut svg, fig.size).into_drawing_area(),
        fig,
    )?;
    Ok(svg)
}

/// The font database of the rasteriser: the embedded DejaVu Sans, the SVG's `sans-serif`.
fn font_database() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    })
    .clone()
}

/// Rasterises SVG text (at its own size) with resvg: the PNG of a figure is this picture of
/// its SVG.
///
/// # Errors
/// The SVG does not parse, or has a zero size.
pub fn rasterise(svg: &str) -> Result<resvg::tiny_skia::Pixmap, String> {
    let options = resvg::usvg::Options {
        fontdb: font_database(),
        font_family: "DejaVu Sans".to_owned(),
        ..resvg::usvg::Options::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options)
        .map_err(|e| format!("cannot read the figure's SVG: {e}"))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| format!("a figure of size {size:?} cannot be rasterised"))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap)
}

/// Writes `dir/stem.svg` and `dir/stem.png` (the SVG rasterised), each atomically.
///
/// # Errors
/// A drawing, rasterising or I/O error.
pub fn save(dir: &Path, stem: &str, fig: &Figure) -> Result<(), String> {
    let svg = svg(fig)?;
    let png = rasterise(&svg)?
        .encode_png()
        .map_err(|e| format!("cannot encode {stem}.png: {e}"))?;
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    write_atomic(&dir.join(format!("{stem}.png")), &png)
}

fn series(name: &str, records: &[Record], color: RGBColor, f: impl Fn(&Record) -> f64) -> Series {
    Series {
        name: name.to_owned(),
        points: records.iter().map(|r| (r.t, f(r))).collect(),
        color,
        markers: false,
    }
}

/// ‖(η − η_r)ᵢ‖ over the DOF `dofs` (0..3 position in m, 3..6 attitude in rad).
fn pose_error(r: &Record, dofs: std::ops::Range<usize>) -> f64 {
    dofs.map(|i| (r.eta[i] - r.eta_r[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A zero-order-hold signal as stairs: each value from its sample to the next sample.
fn stairs(records: &[Record], f: impl Fn(&Record) -> f64) -> Vec<(f64, f64)> {
    let mut points = Vec::with_capacity(2 * records.len());
    for (k, r) in records.iter().enumerate() {
        let v = f(r);
        points.push((r.t, v));
        if let Some(next) = records.get(k + 1) {
            points.push((next.t, v));
        }
    }
    points
}

fn panel(title: &str, y: &str, series: Vec<Series>, log_y: bool) -> Panel {
    Panel {
        title: title.to_owned(),
        x_label: "t (s)".to_owned(),
        y_label: y.to_owned(),
        series,
        log_y,
        equal_axes: false,
    }
}

/// The figures of one run: path projections (paper Fig. 2), η vs η_r (Fig. 3), ν vs ν_r (Fig. 4),
/// the error norms on a log scale, τ, and the optimal/suboptimal timeline.
///
/// # Errors
/// A drawing or I/O error.
pub fn run_figures(dir: &Path, records: &[Record], title: &str) -> Result<(), String> {
    let map = |name: &str, (i, j): (usize, usize), xl: &str, yl: &str, sign: f64| Panel {
        title: name.to_owned(),
        x_label: xl.to_owned(),
        y_label: yl.to_owned(),
        // The vehicle first, the (thinner) reference over it: both stay visible where they
        // coincide.
        series: vec![
            Series {
                name: "vehicle".into(),
                points: records
                    .iter()
                    .map(|r| (r.eta[i], sign * r.eta[j]))
                    .collect(),
                color: COLORS[0],
                markers: false,
            },
            Series {
                name: "reference".into(),
                points: records
                    .iter()
                    .map(|r| (r.eta_r[i], sign * r.eta_r[j]))
                    .collect(),
                color: REFERENCE,
                markers: false,
            },
        ],
        log_y: false,
        equal_axes: true,
    };
    save(
        dir,
        "fig2_path",
        &Figure {
            title: format!("{title}: path (Fig. 2)"),
            grid: (1, 3),
            panels: vec![
                map("top view", (1, 0), "y east (m)", "x north (m)", 1.0),
                map("side view", (0, 2), "x north (m)", "−z (m, up)", -1.0),
                map("front view", (1, 2), "y east (m)", "−z (m, up)", -1.0),
            ],
            size: (1500, 520),
        },
    )?;
    let eta_names = ["x (m)", "y (m)", "z (m)", "φ (rad)", "θ (rad)", "ψ (rad)"];
    let nu_names = [
        "u (m/s)",
        "v (m/s)",
        "w (m/s)",
        "p (rad/s)",
        "q (rad/s)",
        "r (rad/s)",
    ];
    let six =
        |names: [&str; 6], f: &dyn Fn(&Record, usize) -> (f64, f64), what: &str| -> Vec<Panel> {
            (0..6)
                .map(|i| {
                    panel(
                        names[i],
                        names[i],
                        // The reference (1 px, black) over the 2 px response.
                        vec![
                            series(what, records, COLORS[i], |r| f(r, i).0),
                            series(&format!("{what}_r"), records, REFERENCE, |r| f(r, i).1),
                        ],
                        false,
                    )
                })
                .collect()
        };
    save(
        dir,
        "fig3_eta",
        &Figure {
            title: format!("{title}: η and η_r (Fig. 3)"),
            grid: (3, 2),
            panels: six(eta_names, &|r, i| (r.eta[i], r.eta_r[i]), "η"),
            size: (1300, 1000),
        },
    )?;
    save(
        dir,
        "fig4_nu",
        &Figure {
            title: format!("{title}: ν and ν_r = J⁻¹η̇_r (Fig. 4)"),
            grid: (3, 2),
            panels: six(nu_names, &|r, i| (r.nu[i], r.nu_r[i]), "ν"),
            size: (1300, 1000),
        },
    )?;
    save(
        dir,
        "errors",
        &Figure {
            title: format!("{title}: path errors"),
            grid: (3, 1),
            // Position and attitude apart (metres and radians do not add); ṽ is the paper's
            // 6-vector of (14), whose norm mixes m/s and rad/s, and is labelled so.
            panels: vec![
                panel(
                    "position error ‖(η − η_r)₁…₃‖",
                    "position error (m)",
                    vec![series("position", records, COLORS[0], |r| {
                        pose_error(r, 0..3)
                    })],
                    true,
                ),
                panel(
                    "attitude error ‖(η − η_r)₄…₆‖",
                    "attitude error (rad)",
                    vec![series("attitude", records, COLORS[3], |r| {
                        pose_error(r, 3..6)
                    })],
                    true,
                ),
                panel(
                    "‖ṽ‖ of (14)",
                    "‖ṽ‖ (m/s and rad/s together)",
                    vec![series("‖ṽ‖", records, COLORS[1], |r| r.v_err)],
                    true,
                ),
            ],
            size: (1300, 1100),
        },
    )?;
    let tau_names = ["X (N)", "Y (N)", "Z (N)", "K (N m)", "M (N m)", "N (N m)"];
    save(
        dir,
        "tau",
        &Figure {
            title: format!("{title}: control action τ"),
            grid: (3, 2),
            panels: (0..6)
                .map(|i| {
                    // τ as applied: held over each period (zero-order hold), so stairs.
                    panel(
                        tau_names[i],
                        tau_names[i],
                        vec![Series {
                            name: "τ".into(),
                            points: stairs(records, |r| r.tau[i]),
                            color: COLORS[i],
                            markers: false,
                        }],
                        false,
                    )
                })
                .collect(),
            size: (1300, 1000),
        },
    )?;
    let pick = |b: Branch| {
        records
            .iter()
            .filter(|r| r.branch == Some(b))
            .map(|r| (r.t, r.eta_err))
            .collect::<Vec<_>>()
    };
    // τ₂ off (the robust preset): no branch to draw, so no (empty) figure — and none left over
    // from an earlier run in the same folder.
    if records
        .iter()
        .all(|r| matches!(r.branch, None | Some(Branch::Off)))
    {
        for ext in ["svg", "png"] {
            let stale = dir.join(format!("branches.{ext}"));
            if stale.exists() {
                std::fs::remove_file(&stale)
                    .map_err(|e| format!("cannot remove {}: {e}", stale.display()))?;
            }
        }
        return Ok(());
    }
    save(
        dir,
        "branches",
        &Figure {
            title: format!("{title}: optimal (27) and suboptimal (42) τ₂ over time"),
            grid: (1, 1),
            panels: vec![Panel {
                title: "‖η̃‖ at each sample, coloured by the branch of τ₂".into(),
                x_label: "t (s)".into(),
                y_label: "‖η̃‖".into(),
                series: vec![
                    Series {
                        name: "optimal (27)".into(),
                        points: pick(Branch::Optimal),
                        color: COLORS[2],
                        markers: true,
                    },
                    Series {
                        name: "suboptimal (42)".into(),
                        points: pick(Branch::Suboptimal),
                        color: COLORS[1],
                        markers: true,
                    },
                ],
                log_y: true,
                equal_axes: false,
            }],
            size: (1300, 500),
        },
    )?;
    Ok(())
}

/// The thruster figures of a run with `actuators`: each thruster's thrust over time with its
/// limits (`thrusters`), and the commanded against the applied wrench (`wrench`, the first
/// `zoom` seconds, where the limits bind).
///
/// # Errors
/// A drawing or I/O error.
pub fn thruster_figures(
    dir: &Path,
    run: &crate::RunResult,
    layout: &vehicle_dynamics::thrusters::ThrusterLayout,
    title: &str,
    zoom: f64,
) -> Result<(), String> {
    let a = &run.actuation;
    let line = |name: &str, points: Vec<(f64, f64)>, color: RGBColor| Series {
        name: name.to_owned(),
        points,
        color,
        markers: false,
    };
    let span = (
        a.first().map_or(0.0, |r| r.t),
        a.last().map_or(1.0, |r| r.t),
    );
    let grey = RGBColor(120, 120, 120);
    let limit = |v: f64, name: &str| line(name, vec![(span.0, v), (span.1, v)], grey);
    let n = layout.len();
    let panels = (0..n)
        .map(|i| {
            panel(
                &format!("T{} thrust (N)", i + 1),
                "f (N)",
                vec![
                    // Unnamed: no legend entry (the title says what the grey lines are).
                    limit(layout.upper()[i], ""),
                    limit(layout.lower()[i], ""),
                    line(
                        "period mean",
                        a.iter().map(|r| (r.t, r.thrust[i])).collect(),
                        COLORS[i % COLORS.len()],
                    ),
                ],
                false,
            )
        })
        .collect();
    save(
        dir,
        "thrusters",
        &Figure {
            title: format!(
                "{title}: thrust of each thruster (period mean), grey: its forward and reverse limits"
            ),
            grid: (n.div_ceil(2), 2),
            panels,
            size: (1300, 260 * n.div_ceil(2) as u32 + 60),
        },
    )?;
    let tau_names = ["X (N)", "Y (N)", "Z (N)", "K (N m)", "M (N m)", "N (N m)"];
    let early: Vec<_> = a.iter().filter(|r| r.t <= zoom).collect();
    let panels = (0..6)
        .map(|i| {
            panel(
                tau_names[i],
                tau_names[i],
                vec![
                    line(
                        "commanded",
                        early.iter().map(|r| (r.t, r.commanded[i])).collect(),
                        REFERENCE,
                    ),
                    line(
                        "applied (thrusters)",
                        early.iter().map(|r| (r.t, r.applied[i])).collect(),
                        COLORS[i],
                    ),
                ],
                false,
            )
        })
        .collect();
    save(
        dir,
        "wrench",
        &Figure {
            title: format!("{title}: commanded and applied wrench, first {zoom} s"),
            grid: (3, 2),
            panels,
            size: (1300, 1000),
        },
    )
}

/// The polylines of an SVG written by plotters: stroke colour and points (pixels).
/// An RGB colour as the SVG writes it.
/// An RGB colour as the SVG writes it.
pub type Rgb = (u8, u8, u8);

/// The value of the attribute `name` in an SVG element's text.
fn svg_attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = element.find(&key)? + key.len();
    let end = element[start..].find('"')? + start;
    Some(&element[start..end])
}

/// `#RRGGBB` as bytes (0 for what does not parse).
fn hex_rgb(colour: &str) -> Rgb {
    let byte = |i: usize| {
        u8::from_str_radix(colour.get(1 + 2 * i..3 + 2 * i).unwrap_or("00"), 16).unwrap_or(0)
    };
    (byte(0), byte(1), byte(2))
}

/// The polylines of an SVG written by plotters, in document (drawing) order: stroke colour and
/// points (pixels).
pub fn polylines(svg: &str) -> Vec<(Rgb, Vec<(f64, f64)>)> {
    let mut out = Vec::new();
    for element in svg.split("<polyline").skip(1) {
        let (Some(stroke), Some(points)) =
            (svg_attr(element, "stroke"), svg_attr(element, "points"))
        else {
            continue;
        };
        let pts = points
            .split_whitespace()
            .filter_map(|p| {
                let (x, y) = p.split_once(',')?;
                Some((x.parse().ok()?, y.parse().ok()?))
            })
            .collect();
        out.push((hex_rgb(stroke), pts));
    }
    out
}

/// A marker: its fill colour, centre and radius (pixels).
type Disc = (Rgb, (f64, f64), f64);

/// The circles of an SVG written by plotters.
fn circles(svg: &str) -> Vec<Disc> {
    svg.split("<circle")
        .skip(1)
        .filter_map(|element| {
            let number = |name: &str| svg_attr(element, name)?.parse::<f64>().ok();
            Some((
                hex_rgb(svg_attr(element, "fill")?),
                (number("cx")?, number("cy")?),
                number("r")?,
            ))
        })
        .collect()
}

/// Points every half pixel along a polyline.
fn along(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let n = ((x1 - x0).hypot(y1 - y0) * 2.0).ceil().max(1.0) as usize;
        out.extend((0..=n).map(|k| {
            let f = k as f64 / n as f64;
            (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
        }));
    }
    out
}

/// Ink: a saturated colour or a dark pixel (not the white ground nor the light grey mesh).
fn ink(p: &resvg::tiny_skia::PremultipliedColorU8) -> bool {
    let (r, g, b) = (p.red() as i32, p.green() as i32, p.blue() as i32);
    let spread = r.max(g).max(b) - r.min(g).min(b);
    spread > 40 || (r + g + b) / 3 < 150
}

/// An audit of a PNG against its SVG, independent of how either was drawn (it reads the SVG's
/// polylines and the PNG's pixels; `tests/figures.rs` and `--example audit_figures` use it).
/// For one rasterised figure and its SVG: the share of points along the SVG's data lines with
/// no ink within 1 px (missing segments), and the share of pixels of a line colour farther than
/// 3 px from every polyline of that colour (ink where there is no data: inflated peaks, lines
/// outside their frame).
pub fn audit(svg: &str, pixmap: &resvg::tiny_skia::Pixmap) -> (f64, f64) {
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let px = pixmap.pixels();
    let at =
        |x: i64, y: i64| (x >= 0 && y >= 0 && x < w && y < h).then(|| px[(y * w + x) as usize]);
    let lines: Vec<_> = polylines(svg)
        .into_iter()
        .filter(|(c, _)| *c != (0, 0, 0)) // the axes and the reference: black, checked as ink below
        .collect();
    let (mut sampled, mut missing) = (0usize, 0usize);
    let mut allowed: std::collections::HashMap<Rgb, Vec<bool>> = std::collections::HashMap::new();
    for (colour, pts) in &lines {
        let mask = allowed
            .entry(*colour)
            .or_insert_with(|| vec![false; (w * h) as usize]);
        for (x, y) in along(pts) {
            let (cx, cy) = (x.round() as i64, y.round() as i64);
            sampled += 1;
            let covered =
                (-1..=1).any(|dy| (-1..=1).any(|dx| at(cx + dx, cy + dy).is_some_and(|p| ink(&p))));
            if !covered {
                missing += 1;
            }
            for dy in -3..=3 {
                for dx in -3..=3 {
                    let (qx, qy) = (cx + dx, cy + dy);
                    if qx >= 0 && qy >= 0 && qx < w && qy < h {
                        mask[(qy * w + qx) as usize] = true;
                    }
                }
            }
        }
    }
    // Markers (`<circle>`): their disc, in their fill colour.
    for (colour, (cx, cy), r) in circles(svg) {
        let mask = allowed
            .entry(colour)
            .or_insert_with(|| vec![false; (w * h) as usize]);
        let reach = r.ceil() as i64 + 2;
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let (qx, qy) = (cx.round() as i64 + dx, cy.round() as i64 + dy);
                if qx >= 0 && qy >= 0 && qx < w && qy < h {
                    mask[(qy * w + qx) as usize] = true;
                }
            }
        }
    }
    // Pixels of a line's exact colour (the opaque core of a stroke) outside that line's mask.
    let (mut coloured, mut stray) = (0usize, 0usize);
    for (i, p) in px.iter().enumerate() {
        let c = (p.red(), p.green(), p.blue());
        // Neutral greys are also what anti-aliasing makes of the black axes: a grey line is
        // checked for gaps above, not here.
        if c.0 == c.1 && c.1 == c.2 {
            continue;
        }
        if let Some(mask) = allowed.get(&c) {
            coloured += 1;
            if !mask[i] {
                stray += 1;
            }
        }
    }
    (
        missing as f64 / sampled.max(1) as f64,
        stray as f64 / coloured.max(1) as f64,
    )
}
