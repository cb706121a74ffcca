//! The benchmark's outputs: the table (Markdown and CSV), the tolerated M ranges, one figure per
//! trajectory.

use super::{BenchmarkResult, Condition, Prepared, Row};
use crate::Error;
use figures::write_atomic;
use figures::{COLORS, Figure, Panel, Series, save};
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::Path;

/// The palette of the controllers (nine).
const PALETTE: [RGBColor; 9] = [
    COLORS[0],
    COLORS[1],
    COLORS[2],
    COLORS[3],
    COLORS[4],
    COLORS[5],
    RGBColor(110, 110, 110),
    RGBColor(140, 86, 75),
    RGBColor(188, 189, 34),
];

/// ‖η̃‖ below this is drawn at it (the figure's floor: smaller errors are rounding-level).
const FLOOR: f64 = 1e-7;

fn num(x: f64, digits: usize) -> String {
    if x.is_nan() {
        "—".into()
    } else if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-2 && x.abs() < 1e4 {
        format!("{x:.digits$}")
    } else {
        format!("{x:.1e}")
    }
}

/// "lo – hi", with ≤ / ≥ where the range reaches the end of the factors `tried` (sorted).
fn range_cell(lo: f64, hi: f64, tried: &[(f64, f64)]) -> String {
    let first = tried.first().map_or(lo, |t| t.0);
    let last = tried.last().map_or(hi, |t| t.0);
    format!(
        "{}{lo} – {}{hi}",
        if lo <= first { "≤ " } else { "" },
        if hi >= last { "≥ " } else { "" }
    )
}

fn outcome(row: &Row) -> String {
    if row.condition.is_aggregate() {
        match &row.metrics.diverged {
            Some((t, cause)) => format!("none flew (first stop at {t:.1} s: {cause})"),
            None if row.completed < row.runs => format!("{} of {} flew", row.completed, row.runs),
            None => "all flew".into(),
        }
    } else {
        match &row.metrics.diverged {
            None => "flew".into(),
            Some((t, cause)) => format!("diverged at {t:.1} s: {cause}"),
        }
    }
}

/// The table as Markdown.
pub fn markdown(p: &Prepared, r: &BenchmarkResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Benchmark: {}\n", p.spec.name);
    let _ = writeln!(
        s,
        "Plant: {}. Every controller is given the nominal model — {} — and uses only what it names. Controller period h = {} s. Metrics over t ≥ {} s (energy: the whole run). Monte Carlo rows: medians over the runs that flew (max ‖η̃‖: 95th percentile), the same {} draws for every controller. Thrust: the eight T200s' RMS thrust; without thrusters, the thrust the commanded τ would need (pseudo-inverse) and the fraction of periods it would exceed the T200 16 V limits. {} runs in {:.1} s.\n",
        p.scenarios[0][0].vehicle().name(),
        p.nominal.describe(),
        p.spec.sg.period,
        p.spec.warmup,
        p.spec.runs,
        r.total_runs,
        r.seconds
    );
    let _ = writeln!(
        s,
        "| controller (knows) | trajectory | condition | flew (%) | outcome | RMSE pos (m) | RMSE att (°) | max ‖η̃‖ | ∫‖τ‖²dt (N²s) | RMS thrust (N) | saturated (%) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &r.rows {
        let m = &row.metrics;
        let _ = writeln!(
            s,
            "| {} ({}) | {} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} |",
            row.controller.label(),
            row.controller.knows(),
            row.trajectory,
            row.condition.label(&p.spec),
            100.0 * row.completed as f64 / row.runs as f64,
            outcome(row),
            num(m.rmse_position, 4),
            num(m.rmse_attitude.to_degrees(), 3),
            num(m.max_error, 3),
            num(m.energy, 0),
            num(m.rms_thrust, 2),
            num(100.0 * m.saturated, 1),
        );
    }
    mass_error_section(&mut s, p, r);
    let _ = writeln!(s, "\n## Robustness\n\n{}", robustness_table(p, r));
    let _ = writeln!(
        s,
        "\n## Gains (tuning procedure, {})\n\n{}\n",
        p.gains.objective.label(),
        p.gains.procedure
    );
    let _ = writeln!(s, "| controller | ω (rad/s) | gains |\n|---|---|---|");
    for l in &p.gains.laws {
        let _ = writeln!(
            s,
            "| {} | {} | {:?} |",
            l.controller.label(),
            l.bandwidth,
            l.gains
        );
    }
    s
}

/// The tolerated error in the M each controller is given, per trajectory.
fn mass_error_section(s: &mut String, p: &Prepared, r: &BenchmarkResult) {
    let _ = writeln!(
        s,
        "\n## Tolerated error in the M each controller is given\n\nFactors on the nominal M tried: {:?}; tolerated: the path flown with position RMSE ≤ {} m. The range is the contiguous run of tolerated factors around 1.\n",
        p.spec.mass_errors, p.spec.tolerance
    );
    let _ = writeln!(
        s,
        "| controller | {} |",
        p.spec
            .trajectories
            .iter()
            .map(|t| t.name.as_str())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(s, "|---|{}", "---|".repeat(p.spec.trajectories.len()));
    for kind in &p.spec.controllers {
        let cells: Vec<String> = p
            .spec
            .trajectories
            .iter()
            .map(|t| {
                r.mass_ranges
                    .iter()
                    .find(|m| m.controller == *kind && m.trajectory == t.name)
                    .map_or("—".into(), |m| match m.range {
                        Some((lo, hi)) => range_cell(lo, hi, &m.tried),
                        None => "none (fails at ×1)".into(),
                    })
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", kind.label(), cells.join(" | "));
    }
}

/// A row's position / attitude RMSE ("diverged at t s" for a run that diverged; an aggregate
/// condition: "all diverged" or the share that flew when not all did).
fn rmse_cell(row: &Row) -> String {
    let m = &row.metrics;
    let aggregate = row.condition.is_aggregate();
    let base = match &m.diverged {
        Some((t, _)) if aggregate && row.completed == 0 => {
            format!("all diverged (first at {t:.1} s)")
        }
        Some((t, _)) if !aggregate => format!("diverged at {t:.1} s"),
        _ => format!(
            "{} / {}",
            num(m.rmse_position, 4),
            num(m.rmse_attitude.to_degrees(), 3)
        ),
    };
    if aggregate && row.completed < row.runs {
        format!(
            "{base} ({:.0} % flew)",
            100.0 * row.completed as f64 / row.runs as f64
        )
    } else {
        base
    }
}

/// The M factors a controller tolerates on every trajectory (the intersection of its ranges),
/// or "none".
fn mass_range_cell(r: &BenchmarkResult, kind: super::ControllerKind) -> String {
    let ranges: Vec<_> = r
        .mass_ranges
        .iter()
        .filter(|m| m.controller == kind)
        .collect();
    let both = ranges
        .iter()
        .try_fold((0.0f64, f64::INFINITY), |(lo, hi), m| {
            m.range.map(|(a, b)| (lo.max(a), hi.min(b)))
        });
    let tried = ranges.first().map_or(&[][..], |m| &m.tried[..]);
    both.map_or("none".into(), |(lo, hi)| range_cell(lo, hi, tried))
}

/// A controller's simulated delay margin on a trajectory (the linear one beside it, labelled
/// `linear`, for the speed-gradient laws) and its largest initial offset.
fn robustness_cell(
    r: &BenchmarkResult,
    kind: super::ControllerKind,
    trajectory: &str,
    linear: &str,
) -> String {
    r.robustness
        .iter()
        .find(|x| x.controller == kind && x.trajectory == trajectory)
        .map_or("—".into(), |x| {
            let model = x
                .linear_margin
                .map_or(String::new(), |l| format!(" ({linear} {l:.3})"));
            format!(
                "{}{model} / {}",
                margin_cell(x.delay_margin, super::MARGIN_LIMIT, 3),
                margin_cell(x.offset, super::OFFSET_LIMIT, 2)
            )
        })
}

/// The field preset against the paper's law on the first trajectory, condition by condition,
/// with the robustness figures: what the field configuration tolerates (the how-to's table).
pub fn preset_table(p: &Prepared, r: &BenchmarkResult) -> String {
    use super::ControllerKind::{SgField, SgPaper};
    let mut s = String::new();
    let Some(first) = p.spec.trajectories.first().map(|t| t.name.as_str()) else {
        return s;
    };
    let kinds = [SgField, SgPaper];
    if !kinds.iter().all(|k| p.spec.controllers.contains(k)) {
        return s;
    }
    let _ = writeln!(
        s,
        "On the {first} (position / attitude RMSE over t ≥ 10 s, m / °; every trajectory and condition: the benchmark's tables *Position and attitude RMSE* and *Delay margin and largest initial offset*, docs/results/benchmark.md). {}\n\n| condition | {}, benchmark gains (ω = {}) | {}, benchmark gains (ω = {}) |\n|---|---|---|",
        success_test(p),
        SgField.label(),
        omega(p, SgField),
        SgPaper.label(),
        omega(p, SgPaper)
    );
    for c in Condition::ALL {
        let cells: Vec<String> = kinds
            .iter()
            .map(|k| {
                r.rows
                    .iter()
                    .find(|row| {
                        row.controller == *k && row.condition == c && row.trajectory == first
                    })
                    .map_or("—".into(), rmse_cell)
            })
            .collect();
        let _ = writeln!(s, "| {} | {} |", c.label(&p.spec), cells.join(" | "));
    }
    let margins: Vec<String> = kinds
        .iter()
        .map(|k| robustness_cell(r, *k, first, "linear model"))
        .collect();
    let _ = writeln!(
        s,
        "| simulated delay margin (s) / largest initial offset (m): runs that fly (complete, max ‖η̃‖ ≤ {} over the second half) | {} |",
        closed_loop::robustness::SETTLED_ERROR,
        margins.join(" | ")
    );
    let ranges: Vec<String> = kinds.iter().map(|k| mass_range_cell(r, *k)).collect();
    let _ = writeln!(
        s,
        "| the M it is given off by a factor (tolerated on all trajectories) | {} |",
        ranges.join(" | ")
    );
    s
}

/// The bandwidth a controller was run with.
fn omega(p: &Prepared, kind: super::ControllerKind) -> String {
    p.gains
        .laws
        .iter()
        .find(|g| g.controller == kind)
        .map_or("—".into(), |g| format!("{}", g.bandwidth))
}

/// The compact tables (docs/results/benchmark.md): per controller and condition, the position RMSE on each
/// trajectory ("div. t s" for a run that diverged; Monte Carlo: median, with the share that flew
/// when not all did), then the tolerated M range over all trajectories.
pub fn compact(p: &Prepared, r: &BenchmarkResult) -> String {
    let mut s = String::new();
    let names: Vec<&str> = p
        .spec
        .trajectories
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    let _ = writeln!(s, "### Position and attitude RMSE\n");
    let _ = writeln!(
        s,
        "| controller (knows) | condition | {} |",
        names
            .iter()
            .map(|n| format!("{n}: RMSE pos (m) / att (°)"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(s, "|---|---|{}", "---|".repeat(names.len()));
    for kind in &p.spec.controllers {
        for c in Condition::ALL {
            let cells: Vec<String> = names
                .iter()
                .map(|n| {
                    r.rows
                        .iter()
                        .find(|row| {
                            row.controller == *kind && row.condition == c && row.trajectory == *n
                        })
                        .map_or("—".into(), rmse_cell)
                })
                .collect();
            let _ = writeln!(
                s,
                "| {} ({}) | {} | {} |",
                kind.label(),
                kind.knows(),
                c.label(&p.spec),
                cells.join(" | ")
            );
        }
    }
    let _ = writeln!(
        s,
        "\n### Tolerated error of the given M\n\n| controller | tolerated M factor (all trajectories) |\n|---|---|"
    );
    for kind in &p.spec.controllers {
        let _ = writeln!(s, "| {} | {} |", kind.label(), mass_range_cell(r, *kind));
    }
    let _ = writeln!(s, "\n### Delay margin and largest initial offset\n");
    let _ = writeln!(s, "{}\n", success_test(p));
    s.push_str(&robustness_table(p, r));
    let table = preset_table(p, r);
    if !table.is_empty() {
        let _ = writeln!(
            s,
            "\n### The field preset against the paper's law\n\n{table}"
        );
    }
    s
}

fn margin_cell(m: Option<f64>, limit: f64, digits: usize) -> String {
    match m {
        None => "does not fly".into(),
        Some(x) if x >= limit => format!("≥ {limit}"),
        Some(x) => format!("{x:.digits$}"),
    }
}

/// What a stated margin was measured with: the vehicle, the success test, the search's limits,
/// and which gains each controller flew.
fn success_test(p: &Prepared) -> String {
    let vehicle = p
        .scenarios
        .first()
        .and_then(|t| t.first())
        .map_or("the spec's vehicle".to_owned(), |s| {
            s.vehicle().name().to_owned()
        });
    format!(
        "Simulated on the {vehicle}, on each path of the benchmark: the delay margin is the largest input delay (searched up to {} s) for which every delay up to it *flies* — the run completes its path and max ‖η̃‖ over its second half is ≤ {} (m and rad together); the largest initial offset likewise (1 m at 45° with 10° of heading per unit, up to {} units). Each controller flies the benchmark's gains for it (its ω in the tables): the *SG digital (paper)* row is the paper's law at its tuned ω, not the shipped `paper` preset. The linear model's margin (`Controller::margins()`) is beside the simulated one.",
        super::MARGIN_LIMIT,
        closed_loop::robustness::SETTLED_ERROR,
        super::OFFSET_LIMIT
    )
}

/// Per controller and trajectory: the simulated delay margin (the linear one beside it for the
/// speed-gradient laws) and the largest initial offset it recovers from.
pub fn robustness_table(p: &Prepared, r: &BenchmarkResult) -> String {
    let mut s = String::new();
    let names: Vec<&str> = p
        .spec
        .trajectories
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    let _ = writeln!(
        s,
        "| controller | {} |",
        names
            .iter()
            .map(|n| format!("{n}: delay margin (s) / largest offset (m)"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(s, "|---|{}", "---|".repeat(names.len()));
    for kind in &p.spec.controllers {
        let cells: Vec<String> = names
            .iter()
            .map(|n| robustness_cell(r, *kind, n, "linear"))
            .collect();
        let _ = writeln!(s, "| {} | {} |", kind.label(), cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\nDelay margin: the largest input delay up to which every delay on a 10 ms grid flies (refined to 2.5 ms; flies: completes the path with max ‖η̃‖ ≤ {} over its second half). Largest offset: the extra initial offset along (1 m at 45°, 10° of heading) per unit it recovers from. Linear: `sg_adaptive::margins` (the s = 1 law on a double integrator, κ at its cap).",
        closed_loop::robustness::SETTLED_ERROR
    );
    s.push_str(&field_front_table(r));
    s
}

/// The most accurate setting of each controller over its ω grid that meets every field target
/// (empty without the front).
pub fn field_front_table(r: &BenchmarkResult) -> String {
    let mut s = String::new();
    if r.pareto.is_empty() {
        return s;
    }
    let front = super::field_front(&r.pareto);
    let _ = writeln!(
        s,
        "\n### Field targets\n\n| controller | most accurate ω meeting every field target | sea-bottom manoeuvre: RMSE pos (m), nominal | delay margin (s) |\n|---|---|---|---|"
    );
    for x in &front {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2e} | {:.3} |",
            x.controller.label(),
            x.bandwidth,
            x.rmse_position,
            x.delay_margin.unwrap_or(f64::NAN)
        );
    }
    let missing: Vec<&str> = super::ControllerKind::ALL
        .iter()
        .filter(|k| {
            r.pareto.iter().any(|x| x.controller == **k)
                && !front.iter().any(|x| x.controller == **k)
        })
        .map(super::ControllerKind::label)
        .collect();
    let _ = writeln!(
        s,
        "\nField targets (on the sea-bottom manoeuvre, over each controller's ω grid): simulated delay margin ≥ {} s (every delay up to it flies: the run completes and max ‖η̃‖ ≤ {} over its second half); the realistic sensors on all {} seeds with a position RMSE < {} m; the {} Hz DVL with < {} m; recovery from 2 m / 20°. No ω meets them: {}.",
        super::FIELD_MARGIN_TARGET,
        closed_loop::robustness::SETTLED_ERROR,
        super::REALISTIC_SEEDS.len(),
        super::FIELD_REALISTIC_RMSE,
        super::DVL_RATE,
        super::FIELD_DVL_RMSE,
        if missing.is_empty() {
            "—".to_owned()
        } else {
            missing.join(", ")
        }
    );
    s
}

/// Every controller's front: nominal RMSE on the first trajectory against the simulated delay
/// margin, one point per ω of the grid that flew (a point whose margin reached the search limit is
/// drawn at the limit).
fn pareto_figure(p: &Prepared, r: &BenchmarkResult) -> Figure {
    let series = p
        .spec
        .controllers
        .iter()
        .enumerate()
        .filter_map(|(k, kind)| {
            let points: Vec<(f64, f64)> = r
                .pareto
                .iter()
                .filter(|x| x.controller == *kind && x.rmse_position.is_finite())
                .filter_map(|x| x.delay_margin.map(|m| (m, x.rmse_position.max(FLOOR))))
                .collect();
            (!points.is_empty()).then(|| Series {
                name: kind.label().to_owned(),
                points,
                color: PALETTE[k % PALETTE.len()],
                markers: true,
            })
        })
        .collect();
    Figure {
        title: format!(
            "{}: accuracy against delay margin over each controller's ω grid",
            p.spec.trajectories[0].name
        ),
        grid: (1, 1),
        panels: vec![Panel {
            title: "one point per ω (right and low is better)".into(),
            x_label: "simulated delay margin (s)".into(),
            y_label: "nominal RMSE position (m)".into(),
            series,
            log_y: true,
            equal_axes: false,
            spans: Vec::new(),
        }],
        size: (1100, 750),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// The table as CSV (one row per controller × trajectory × condition; SI units, attitude in rad).
pub fn csv(p: &Prepared, r: &BenchmarkResult) -> String {
    let mut s = String::from(
        "controller,knows,trajectory,condition,runs,completed,diverged_t,diverged_cause,rmse_position_m,rmse_attitude_rad,max_eta_err,energy_n2s,rms_thrust_n,saturated_fraction\n",
    );
    for row in &r.rows {
        let m = &row.metrics;
        let (dt, dc) = m
            .diverged
            .as_ref()
            .map_or((String::new(), String::new()), |(t, c)| {
                (format!("{t}"), c.clone())
            });
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(row.controller.label()),
            csv_field(row.controller.knows()),
            csv_field(&row.trajectory),
            csv_field(&row.condition.label(&p.spec)),
            row.runs,
            row.completed,
            dt,
            csv_field(&dc),
            m.rmse_position,
            m.rmse_attitude,
            m.max_error,
            m.energy,
            m.rms_thrust,
            m.saturated
        );
    }
    s
}

fn slug(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    s.trim_matches('_').to_owned()
}

/// Writes `table.md`, `table.csv`, `compact.md` (the results page's tables), `mass_range.csv` and (unless `figures` is false) one figure per
/// trajectory, `fig_<trajectory>.svg/png`: ‖η̃(t)‖ of every controller, nominal and with
/// thrusters.
///
/// # Errors
/// An I/O or drawing error.
pub fn write(dir: &Path, p: &Prepared, r: &BenchmarkResult, figures: bool) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(Error::io("create", dir))?;
    write_atomic(&dir.join("table.md"), markdown(p, r).as_bytes())?;
    write_atomic(&dir.join("table.csv"), csv(p, r).as_bytes())?;
    write_atomic(&dir.join("compact.md"), compact(p, r).as_bytes())?;
    write_atomic(&dir.join("mass_range.csv"), mass_range_csv(r).as_bytes())?;
    write_atomic(&dir.join("robustness.csv"), robustness_csv(r).as_bytes())?;
    if !r.pareto.is_empty() {
        write_atomic(&dir.join("pareto.csv"), pareto_csv(r).as_bytes())?;
        if figures {
            save(dir, "pareto", &pareto_figure(p, r))?;
        }
    }
    if figures {
        for (ti, t) in p.spec.trajectories.iter().enumerate() {
            save(
                dir,
                &format!("fig_{}", slug(&t.name)),
                &trajectory_figure(p, r, ti),
            )?;
        }
    }
    Ok(())
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

/// `mass_range.csv`: each factor of M tried, with the tolerated range around 1.
fn mass_range_csv(r: &BenchmarkResult) -> String {
    let mut m =
        String::from("controller,trajectory,tolerated_min,tolerated_max,factor,rmse_position_m\n");
    for mr in &r.mass_ranges {
        for (f, e) in &mr.tried {
            let (lo, hi) = mr.range.map_or((String::new(), String::new()), |(a, b)| {
                (a.to_string(), b.to_string())
            });
            let _ = writeln!(
                m,
                "{},{},{lo},{hi},{f},{e}",
                csv_field(mr.controller.label()),
                csv_field(&mr.trajectory)
            );
        }
    }
    m
}

/// `robustness.csv`: the simulated and linear delay margins and the largest offset.
fn robustness_csv(r: &BenchmarkResult) -> String {
    let mut rb =
        String::from("controller,trajectory,delay_margin_s,linear_margin_s,largest_offset_m\n");
    for x in &r.robustness {
        let _ = writeln!(
            rb,
            "{},{},{},{},{}",
            csv_field(x.controller.label()),
            csv_field(&x.trajectory),
            opt(x.delay_margin),
            opt(x.linear_margin),
            opt(x.offset)
        );
    }
    rb
}

/// `pareto.csv`: each controller's RMSE, delay margin and field targets at each ω.
fn pareto_csv(r: &BenchmarkResult) -> String {
    let mut pc = String::from(
        "controller,bandwidth,rmse_position_m,delay_margin_s,realistic,dvl,offset,meets_field_targets\n",
    );
    for x in &r.pareto {
        let _ = writeln!(
            pc,
            "{},{},{},{},{},{},{},{}",
            csv_field(x.controller.label()),
            x.bandwidth,
            x.rmse_position,
            opt(x.delay_margin),
            x.realistic,
            x.dvl,
            x.offset,
            x.meets_field_targets()
        );
    }
    pc
}

/// ‖η̃(t)‖ of every controller on trajectory `ti`, nominal and with thrusters.
fn trajectory_figure(p: &Prepared, r: &BenchmarkResult, ti: usize) -> Figure {
    let panel = |title: &str, which: usize| Panel {
        title: title.to_owned(),
        x_label: "t (s)".into(),
        y_label: format!("‖η̃‖ (floor {FLOOR:.0e})"),
        series: p
            .spec
            .controllers
            .iter()
            .enumerate()
            .map(|(k, kind)| Series {
                name: kind.label().to_owned(),
                points: {
                    let tr = &r.traces[ti][k];
                    let pts = if which == 0 { &tr.0 } else { &tr.1 };
                    pts.iter()
                        .filter(|(_, y)| y.is_finite())
                        .map(|(t, y)| (*t, y.max(FLOOR)))
                        .collect()
                },
                color: PALETTE[k % PALETTE.len()],
                markers: false,
            })
            .collect(),
        log_y: true,
        equal_axes: false,
        spans: Vec::new(),
    };
    Figure {
        title: format!("{} — every controller", p.spec.trajectories[ti].name),
        grid: (2, 1),
        panels: vec![
            panel("nominal plant", 0),
            panel("T200 thrusters at 16 V", 1),
        ],
        size: (1100, 900),
    }
}
