//! # figures
//!
//! Figures (SVG and PNG), pure Rust, no system font packages: plotters draws the SVG (its text
//! measured with ab_glyph and the DejaVu Sans font embedded by the `dejavu` crate), and resvg
//! rasterises that same SVG into the PNG, with the same embedded font. The PNG is the SVG's
//! picture: no second drawing path whose artefacts could differ from it (plotters' bitmap
//! backend, used before, lost segments of 2-px lines and inflated steep peaks).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::io::Write as _;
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

/// Writes `bytes` to `path` atomically: to a temporary file in the same folder, renamed into place
/// only when complete, so a failed run never leaves a half-written file.
///
/// # Errors
/// An I/O error naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FigureError> {
    write_atomic_io(path, bytes).map_err(|source| FigureError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Why a figure could not be drawn, rasterised or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// plotters could not draw it.
    #[error("{0}")]
    Draw(String),
    /// resvg could not read the SVG.
    #[error("cannot read the figure's SVG: {0}")]
    Svg(String),
    /// A zero-sized figure.
    #[error("a figure of size {width}x{height} cannot be rasterised")]
    Size {
        /// Pixels.
        width: u32,
        /// Pixels.
        height: u32,
    },
    /// The PNG could not be encoded.
    #[error("cannot encode {stem}.png: {message}")]
    Encode {
        /// The file's stem.
        stem: String,
        /// The encoder's message.
        message: String,
    },
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// [`write_atomic`] with the I/O error itself, for callers with typed errors.
///
/// # Errors
/// The first I/O error (the temporary file is removed).
pub fn write_atomic_io(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename is durable only once the folder's entry is: without this a crash (a node
        // of a cluster losing power) may bring back the old file or none.
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::File::open(dir)?.sync_all()
    })();
    result.inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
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
    /// Shaded intervals of the x axis, drawn behind the curves (e.g. where a path holds
    /// still); the panel's title should say what the shading means.
    pub spans: Vec<(f64, f64)>,
}

/// The colour of a [`Panel`]'s shaded spans.
pub const SPAN: RGBColor = RGBColor(222, 230, 242);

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
        // A margin of 5 % of the decades shown each side, between 0.05 and 0.3 decade: a
        // narrow range (a sweep's residuals) keeps its spread, a wide one its ends in view.
        let lo = y.0.max(y.1 * 1e-14).max(1e-300);
        let pad = 10f64.powf((0.05 * (y.1.log10() - lo.log10())).clamp(0.05, 0.3));
        y = (lo / pad, y.1 * pad);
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
) -> Result<(), FigureError> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| FigureError::Draw(e.to_string());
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

/// The panel's plot area, and the corner of its legend when the legend goes inside: a legend
/// that would cover data goes below the plot, in an area of its own (drawn here).
fn place_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(DrawingArea<DB, Shift>, Option<SeriesLabelPosition>), FigureError> {
    let ((x0, x1), (y0, y1)) = range(panel);
    // The plot area in pixels (the panel less its caption, label areas and margins).
    let (pw, ph) = area.dim_in_pixel();
    let plot_px = (
        f64::from(pw) - 84.0 - 20.0,
        f64::from(ph) - 46.0 - 20.0 - 30.0,
    );
    let placement = if named(panel).count() > 1 {
        legend_layout(panel, (x0, x1), (y0, y1), plot_px)
    } else {
        LegendPlacement::Inside(SeriesLabelPosition::UpperRight)
    };
    Ok(match placement {
        LegendPlacement::Inside(corner) => (area.clone(), Some(corner)),
        LegendPlacement::Outside => {
            let (columns, _, column, height) = below_legend_layout(panel, pw);
            let (plot, legend) = area.split_vertically(ph.saturating_sub(height.min(ph / 2)));
            draw_below_legend(&legend, panel, columns, column)?;
            (plot, None)
        }
    })
}

/// A linear axis's tick label: 0, six significant decimals, or scientific outside [1e-3, 1e4).
fn linear_label(v: &f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".to_owned()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        format!("{}", (v * 1e6).round() / 1e6)
    }
}

/// A logarithmic axis's tick label: `1e-2`, `2e-2`, … (the ticks of [`log_ticks`] are integer
/// multiples of a power of ten).
fn log_label(v: &f64) -> String {
    format!("{v:.0e}")
}

/// The ticks of a logarithmic axis over `[lo, hi]`: (labelled, light). Over many decades every
/// first, second, … power of ten is labelled so that at most eight are; over 2.5 to six decades
/// every power of ten, with light lines at 2…9 × 10ᵏ; over less, 1, 2 and 5 × 10ᵏ are labelled
/// and, over less than one decade, every integer multiple 1…9 × 10ᵏ, so that a narrow axis
/// (a sweep's residuals within a factor of two) still carries at least two labels.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let decades = hi.log10() - lo.log10();
    let within = |v: &f64| (lo * (1.0 - 1e-12)..=hi * (1.0 + 1e-12)).contains(v);
    let multiples = |m: &[u32]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| m.iter().map(move |&m| f64::from(m) * 10f64.powi(k)))
            .filter(within)
            .collect()
    };
    let all: Vec<u32> = (1..=9).collect();
    if decades > 6.0 {
        let step = (decades / 8.0).ceil().max(1.0) as i32;
        let bold = (k0..=k1)
            .filter(|k| k.rem_euclid(step) == 0)
            .map(|k| 10f64.powi(k))
            .filter(within)
            .collect();
        (bold, multiples(&[1]))
    } else if decades > 2.5 {
        (multiples(&[1]), multiples(&all))
    } else if decades > 0.9 {
        (multiples(&[1, 2, 5]), multiples(&all))
    } else {
        (multiples(&all), multiples(&all))
    }
}

/// One panel: axes, mesh, series, legend (the body is written once for the linear and the
/// logarithmic y axis, whose chart types differ).
// Long by design: the body is a macro written once for the linear and the logarithmic y
// axis, whose chart types differ; split, it would be written twice.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), FigureError> {
    let ((x0, x1), (y0, y1)) = range(panel);
    let pw = area.dim_in_pixel().0;
    let with_legend = named(panel).count() > 1;
    let (area, corner) = place_legend(area, panel)?;
    // At most one label per ~110 px, and at least five (plotters picks a round step giving at
    // most that many: with three, a 0.55–1.45 axis showed only "1").
    let x_labels = ((f64::from(pw) - 104.0) / 110.0).clamp(5.0, 12.0) as usize;
    let mut builder = ChartBuilder::on(&area);
    builder
        .caption(&panel.title, ("sans-serif", CAPTION_PX))
        .margin(10)
        .x_label_area_size(46)
        .y_label_area_size(84);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| FigureError::Draw(e.to_string());
    macro_rules! body {
        ($chart:expr, $fmt:expr) => {{
            let mut chart = $chart;
            // The shaded spans first, behind the mesh and the curves.
            for &(a, b) in &panel.spans {
                let (a, b) = (a.max(x0), b.min(x1));
                if a < b {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(a, y0), (b, y1)],
                            SPAN.filled(),
                        )))
                        .map_err(err)?;
                }
            }
            chart
                .configure_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .y_label_formatter($fmt)
                .x_label_formatter(&linear_label)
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
        let (bold, light) = log_ticks(y0, y1);
        body!(
            builder
                .build_cartesian_2d(
                    x0..x1,
                    (y0..y1)
                        .log_scale()
                        .with_key_points(bold)
                        .with_light_points(light)
                )
                .map_err(err)?,
            &log_label
        );
    } else {
        body!(
            builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?,
            &linear_label
        );
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), FigureError> {
    root.fill(&WHITE)
        .map_err(|e| FigureError::Draw(e.to_string()))?;
    let root = root
        .titled(&fig.title, ("sans-serif", TITLE_PX))
        .map_err(|e| FigureError::Draw(e.to_string()))?;
    let areas = root.split_evenly(fig.grid);
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(|e| FigureError::Draw(e.to_string()))
}

/// The figure as SVG text.
///
/// # Errors
/// A drawing error.
pub fn svg(fig: &Figure) -> Result<String, FigureError> {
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
pub fn rasterise(svg: &str) -> Result<resvg::tiny_skia::Pixmap, FigureError> {
    let options = resvg::usvg::Options {
        fontdb: font_database(),
        font_family: "DejaVu Sans".to_owned(),
        ..resvg::usvg::Options::default()
    };
    let tree =
        resvg::usvg::Tree::from_str(svg, &options).map_err(|e| FigureError::Svg(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(size.width(), size.height()).ok_or(FigureError::Size {
            width: size.width(),
            height: size.height(),
        })?;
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
pub fn save(dir: &Path, stem: &str, fig: &Figure) -> Result<(), FigureError> {
    let svg = svg(fig)?;
    let png = rasterise(&svg)?
        .encode_png()
        .map_err(|e| FigureError::Encode {
            stem: stem.to_owned(),
            message: e.to_string(),
        })?;
    write_atomic(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    write_atomic(&dir.join(format!("{stem}.png")), &png)
}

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

/// The README's examples, compiled and run as doctests (so the published README cannot rot).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
