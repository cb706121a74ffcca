//! The case study's figures of a run (pose, errors, τ, branches, thrusters), drawn with the
//! `figures` crate.

use crate::Error;
use closed_loop::Record;
use figures::{COLORS, Figure, Panel, REFERENCE, Series, save};
use plotters::style::RGBColor;
use sg_adaptive::Branch;
use std::path::Path;

/// A line of `f` over the records' times.
fn series(name: &str, records: &[Record], color: RGBColor, f: impl Fn(&Record) -> f64) -> Series {
    line(name, records.iter().map(|r| (r.t, f(r))).collect(), color)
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
        spans: Vec::new(),
    }
}

/// The figures of one run: path projections (paper Fig. 2), η vs η_r (Fig. 3), ν vs ν_r (Fig. 4),
/// the error norms on a log scale, τ, and the optimal/suboptimal timeline.
///
/// `holds` are the path's still intervals ([`closed_loop::PathSpec::holds`]), shaded on the
/// error figure: there η̇_r = 0 and a noise-free error keeps falling towards rounding level.
///
/// # Errors
/// A drawing or I/O error.
pub fn run_figures(
    dir: &Path,
    records: &[Record],
    title: &str,
    holds: &[(f64, f64)],
) -> Result<(), Error> {
    save(dir, "fig2_path", &path_figure(records, title))?;
    let eta_names = ["x (m)", "y (m)", "z (m)", "φ (rad)", "θ (rad)", "ψ (rad)"];
    let nu_names = [
        "u (m/s)",
        "v (m/s)",
        "w (m/s)",
        "p (rad/s)",
        "q (rad/s)",
        "r (rad/s)",
    ];
    save(
        dir,
        "fig3_eta",
        &Figure {
            title: format!("{title}: η and η_r (Fig. 3)"),
            grid: (3, 2),
            panels: six_against_reference(records, eta_names, "η", |r, i| (r.eta[i], r.eta_r[i])),
            size: (1300, 1000),
        },
    )?;
    save(
        dir,
        "fig4_nu",
        &Figure {
            title: format!("{title}: ν and ν_r = J⁻¹η̇_r (Fig. 4)"),
            grid: (3, 2),
            panels: six_against_reference(records, nu_names, "ν", |r, i| (r.nu[i], r.nu_r[i])),
            size: (1300, 1000),
        },
    )?;
    save(dir, "errors", &errors_figure(records, title, holds))?;
    save(dir, "tau", &tau_figure(records, title))?;
    branches_figure(dir, records, title)
}

/// Fig. 2: the path's top, side and front views, the vehicle under the reference.
fn path_figure(records: &[Record], title: &str) -> Figure {
    let map = |name: &str, (i, j): (usize, usize), xl: &str, yl: &str, sign: f64| Panel {
        title: name.to_owned(),
        x_label: xl.to_owned(),
        y_label: yl.to_owned(),
        // The vehicle first, the (thinner) reference over it: both stay visible where they
        // coincide.
        series: vec![
            line(
                "vehicle",
                records
                    .iter()
                    .map(|r| (r.eta[i], sign * r.eta[j]))
                    .collect(),
                COLORS[0],
            ),
            line(
                "reference",
                records
                    .iter()
                    .map(|r| (r.eta_r[i], sign * r.eta_r[j]))
                    .collect(),
                REFERENCE,
            ),
        ],
        log_y: false,
        equal_axes: true,
        spans: Vec::new(),
    };
    Figure {
        title: format!("{title}: path (Fig. 2)"),
        grid: (1, 3),
        panels: vec![
            map("top view", (1, 0), "y east (m)", "x north (m)", 1.0),
            map("side view", (0, 2), "x north (m)", "−z (m, up)", -1.0),
            map("front view", (1, 2), "y east (m)", "−z (m, up)", -1.0),
        ],
        size: (1500, 520),
    }
}

/// Six panels, one per DOF: the response `f(r, i).0` and, over it, its reference `f(r, i).1`.
fn six_against_reference(
    records: &[Record],
    names: [&str; 6],
    what: &str,
    f: impl Fn(&Record, usize) -> (f64, f64),
) -> Vec<Panel> {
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
}

/// The position and attitude errors and ‖ṽ‖, on log scales, the path's holds shaded.
fn errors_figure(records: &[Record], title: &str, holds: &[(f64, f64)]) -> Figure {
    let shaded = |mut p: Panel| {
        p.spans = holds.to_vec();
        p
    };
    let first = if holds.is_empty() {
        "position error ‖(η − η_r)₁…₃‖".to_owned()
    } else {
        "position error ‖(η − η_r)₁…₃‖ (shaded: the path holds still)".to_owned()
    };
    let mut fig = Figure {
        title: format!("{title}: path errors"),
        grid: (3, 1),
        // Position and attitude apart (metres and radians do not add); ṽ is the paper's
        // 6-vector of (14), whose norm mixes m/s and rad/s, and is labelled so.
        panels: vec![
            panel(
                &first,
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
    };
    fig.panels = fig.panels.into_iter().map(shaded).collect();
    fig
}

/// The wrench's names and units, in the order of τ.
const TAU_NAMES: [&str; 6] = ["X (N)", "Y (N)", "Z (N)", "K (N m)", "M (N m)", "N (N m)"];

/// τ as applied: held over each period (zero-order hold), so stairs.
fn tau_figure(records: &[Record], title: &str) -> Figure {
    Figure {
        title: format!("{title}: control action τ"),
        grid: (3, 2),
        panels: (0..6)
            .map(|i| {
                panel(
                    TAU_NAMES[i],
                    TAU_NAMES[i],
                    vec![line("τ", stairs(records, |r| r.tau[i]), COLORS[i])],
                    false,
                )
            })
            .collect(),
        size: (1300, 1000),
    }
}

/// ‖η̃‖ at each sample, coloured by the branch of τ₂. With τ₂ off (the robust preset) there is
/// no branch to draw, so no (empty) figure — and none left over from an earlier run in the same
/// folder.
fn branches_figure(dir: &Path, records: &[Record], title: &str) -> Result<(), Error> {
    if records
        .iter()
        .all(|r| matches!(r.branch, None | Some(Branch::Off)))
    {
        for ext in ["svg", "png"] {
            let stale = dir.join(format!("branches.{ext}"));
            if stale.exists() {
                std::fs::remove_file(&stale).map_err(Error::io("remove", &stale))?;
            }
        }
        return Ok(());
    }
    let pick = |b: Branch| {
        records
            .iter()
            .filter(|r| r.branch == Some(b))
            .map(|r| (r.t, r.eta_err))
            .collect::<Vec<_>>()
    };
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
                spans: Vec::new(),
            }],
            size: (1300, 500),
        },
    )?;
    Ok(())
}

/// A named line through `points`.
fn line(name: &str, points: Vec<(f64, f64)>, color: RGBColor) -> Series {
    Series {
        name: name.to_owned(),
        points,
        color,
        markers: false,
    }
}

/// The thruster figures of a run with `actuators`: each thruster's thrust over time with its
/// limits (`thrusters`), and the commanded against the applied wrench (`wrench`, the first
/// `zoom` seconds, where the limits bind).
///
/// # Errors
/// A drawing or I/O error.
pub fn thruster_figures(
    dir: &Path,
    run: &closed_loop::RunResult,
    layout: &vehicle_dynamics::thrusters::ThrusterLayout,
    title: &str,
    zoom: f64,
) -> Result<(), Error> {
    save(
        dir,
        "thrusters",
        &thrust_figure(&run.actuation, layout, title),
    )?;
    save(dir, "wrench", &wrench_figure(&run.actuation, title, zoom))?;
    Ok(())
}

/// Each thruster's thrust (period mean) with its forward and reverse limits.
fn thrust_figure(
    a: &[closed_loop::ActuationRecord],
    layout: &vehicle_dynamics::thrusters::ThrusterLayout,
    title: &str,
) -> Figure {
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
    Figure {
        title: format!(
            "{title}: thrust of each thruster (period mean), grey: its forward and reverse limits"
        ),
        grid: (n.div_ceil(2), 2),
        panels,
        size: (1300, 260 * n.div_ceil(2) as u32 + 60),
    }
}

/// The commanded and the applied wrench over the first `zoom` seconds.
fn wrench_figure(a: &[closed_loop::ActuationRecord], title: &str, zoom: f64) -> Figure {
    let early: Vec<_> = a.iter().filter(|r| r.t <= zoom).collect();
    let panels = (0..6)
        .map(|i| {
            panel(
                TAU_NAMES[i],
                TAU_NAMES[i],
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
    Figure {
        title: format!("{title}: commanded and applied wrench, first {zoom} s"),
        grid: (3, 2),
        panels,
        size: (1300, 1000),
    }
}
