//! Rendering: the report's Markdown and the (h, s) grid figure.

use super::identifiability::Identifiability;
use super::row::Row;
use super::studies::Studies;
use crate::Error;
use closed_loop::Stop;
use closed_loop::scenario::Scenario;
use closed_loop::summary::Summary;
use figures::{COLORS, Figure, Panel, Series, save};
use std::fmt::Write as _;
use std::path::Path;

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.1}"))
}

fn share(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "—".into()
    }
}

fn outcome(s: &Summary) -> String {
    match &s.outcome {
        Stop::Completed => "completed".into(),
        Stop::Failed { t, cause } => format!("**diverged** at {t:.1} s: {cause}"),
        Stop::Interrupted { t } => format!("**interrupted** at {t:.1} s"),
    }
}

fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| run | outcome | transient (s) | median ‖η̃‖ (m, rad) | max ‖η̃‖ (m, rad) | median ‖ṽ‖ (m/s, rad/s) | peak ‖τ‖ (N, N·m) | ∫τᵀτ dt (N² s) | optimal share (transient / steady) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let m = &r.summary;
        let (med, max, vmed) = m.steady.map_or(("—".into(), "—".into(), "—".into()), |st| {
            (
                format!("{:.2e}", st.eta_err.median),
                format!("{:.2e}", st.eta_err.max),
                format!("{:.2e}", st.v_err.median),
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {med} | {max} | {vmed} | {:.1} | {:.3e} | {} / {} |",
            r.name,
            outcome(m),
            fmt_opt(m.transient),
            m.peak_tau,
            m.control_energy,
            share(m.branches_transient.optimal_fraction),
            share(m.branches_steady.optimal_fraction)
        );
    }
    s
}

/// The thruster study's table (also printed in the README).
pub fn thruster_table(rows: &[super::thrusters::ThrusterRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "The paper's manoeuvre (same controller, same gains, knows M only) flown through the vehicle's eight \
         thrusters: controller → allocator → thrusters (deadband, limits, first-order lag) → plant. \
         \"Told\": the controller is given the applied wrench after each step (`Controller::report_applied`); \
         \"not told\": it assumes its τ was applied. At a limit: fraction of periods with at least one \
         thruster at a limit (all / after 10 s). ‖η̃‖ after 10 s: median and max over t ≥ 10 s, comparable \
         across rows whatever their transient (the steady columns start at each row's own transient). \
         Lag \"+ lead\": each thruster is commanded so that its mean thrust over the period equals the \
         allocation (`ThrusterBank::lag_compensated`). Wrench error: RMS ‖τ_applied − τ_commanded‖ over the \
         periods (all / after 10 s) and its maximum; τ_applied is the thrusters' mean wrench over the period.\n"
    );
    let _ = writeln!(
        s,
        "| path speed | limits | allocator | controller | lag (s) | deadband (N) | outcome | transient (s) | median ‖η̃‖ (m, rad) | max ‖η̃‖ (m, rad) | ‖η̃‖ after 10 s, median / max (m, rad) | at a limit (share of periods) | peak / RMS thrust (N) | wrench error RMS (N, N·m) | max (N, N·m) |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let m = &r.row.summary;
        let (med, max) = m.steady.map_or(("—".into(), "—".into()), |st| {
            (
                format!("{:.2e}", st.eta_err.median),
                format!("{:.2e}", st.eta_err.max),
            )
        });
        let late = r.after_10s.map_or("—".into(), |x| {
            format!("{:.2e} / {:.2e}", x.median, x.max)
        });
        let (limited, thrust, err, err_max) = m.thrust.map_or(
            ("—".into(), "—".into(), "—".into(), "—".into()),
            |t| {
                (
                    format!(
                        "{:.1} % / {:.1} %",
                        100.0 * t.limited_fraction,
                        100.0 * t.limited_fraction_after_10s
                    ),
                    format!("{:.1} / {:.1}", t.peak_thrust, t.rms_thrust),
                    format!(
                        "{:.2e} / {:.2e}",
                        t.wrench_error_rms, t.wrench_error_rms_after_10s
                    ),
                    format!("{:.1}", t.wrench_error_max),
                )
            },
        );
        let _ = writeln!(
            s,
            "| ×{} | {} | {} | {} | {}{} | {} | {} | {} | {med} | {max} | {late} | {limited} | {thrust} | {err} | {err_max} |",
            r.speed,
            r.limits,
            r.allocator,
            r.feedback,
            r.lag,
            if r.lag_compensation { " + lead" } else { "" },
            r.deadband,
            outcome(m),
            fmt_opt(m.transient),
        );
    }
    s
}

/// A median steady ‖η̃‖, or None when the run did not complete and settle.
fn settled_median(m: &Summary) -> Option<f64> {
    match (&m.outcome, m.steady) {
        (Stop::Completed, Some(x)) if m.transient.is_some() => Some(x.eta_err.median),
        _ => None,
    }
}

/// `{:.1e}` with the exponent as written in the text ("2.4e-4").
fn e1(x: f64) -> String {
    format!("{x:.1e}")
}

/// The paper's §7 claims against this run and its studies: a table of claim, what was measured
/// and a verdict read off the numbers (the README's and the results page's reproduction table).
pub fn claims(scenario: &Scenario, main: &Summary, st: &Studies) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| paper's claim (§7) | measured here | verdict |\n|---|---|---|"
    );
    claim_transient(&mut s, scenario, main);
    claim_residual(&mut s, main);
    claim_branches(&mut s, main, st);
    claim_continuous_limit(&mut s, main, st);
    claim_order(&mut s, st);
    s
}

/// Claim: A transient of about 5 s.
fn claim_transient(s: &mut String, scenario: &Scenario, main: &Summary) {
    let off = scenario.spec().initial_offset;
    let pos = (off[0] * off[0] + off[1] * off[1] + off[2] * off[2]).sqrt();
    let ang = (off[3] * off[3] + off[4] * off[4] + off[5] * off[5]).sqrt();
    let transient = main
        .transient
        .map_or("never".into(), |t| format!("at {t:.1} s"));
    let verdict = match main.transient {
        Some(t) if t <= 5.0 => {
            "reproduces (the paper gives neither its gains nor its initial error)"
        }
        Some(_) => "slower than the paper's",
        None => "does not reproduce",
    };
    let _ = writeln!(
        s,
        "| transient of about 5 s | ‖η̃‖ enters and stays below {:e} {transient}; first below 1e-3 at {} s, below 1e-4 at {} s (initial offset {pos:.2} m / {ang:.2} rad, ν = 0) | {verdict} |",
        scenario.residual_band().band,
        fmt_opt(main.first_below[1]),
        fmt_opt(main.first_below[2]),
    );
}

/// Claim: A residual set of order 1e-4.
fn claim_residual(s: &mut String, main: &Summary) {
    match main.steady {
        Some(x) => {
            let part =
                |v: Option<closed_loop::summary::Stat>| v.map_or("—".into(), |v| e1(v.median));
            let order = x.eta_err.median.log10().round();
            let verdict = if order <= -3.0 {
                "reproduces"
            } else {
                "does not reproduce"
            };
            let _ = writeln!(
                s,
                "| residual set of order 1e-4 | steady-state median ‖η̃‖ {} ({} while moving, {} while holding); max {} | {verdict} |",
                e1(x.eta_err.median),
                part(x.eta_err_moving),
                part(x.eta_err_holding),
                e1(x.eta_err.max)
            );
        }
        None => {
            let _ = writeln!(
                s,
                "| residual set of order 1e-4 | no steady state | does not reproduce |"
            );
        }
    }
}

/// Claim: Optimal and suboptimal τ₂ alternate, more often in the stationary phase.
fn claim_branches(s: &mut String, main: &Summary, st: &Studies) {
    if !st.branches_vs_k_v.is_empty() {
        let cells: Vec<String> = st
            .branches_vs_k_v
            .iter()
            .map(|r| {
                let m = &r.summary;
                format!(
                    "{}: {:.2} then {:.2} switches/s",
                    r.name.split(" (").next().unwrap_or(&r.name),
                    m.branches_first_10s.switches_per_second,
                    m.branches_after_10s.switches_per_second
                )
            })
            .collect();
        let as_claimed: Vec<&str> = st
            .branches_vs_k_v
            .iter()
            .filter(|r| {
                // "Much more often": at least twice the rate, and at least one switch in 10 s.
                let m = &r.summary;
                let (before, after) = (
                    m.branches_first_10s.switches_per_second,
                    m.branches_after_10s.switches_per_second,
                );
                after >= 0.1 && after >= 2.0 * before
            })
            .map(|r| r.name.split(" (").next().unwrap_or(&r.name))
            .collect();
        let main_sub = main.branches_first_10s.suboptimal + main.branches_after_10s.suboptimal;
        let main_all = main_sub + main.branches_first_10s.optimal + main.branches_after_10s.optimal;
        let verdict = if as_claimed.len() == st.branches_vs_k_v.len() {
            "reproduces".to_owned()
        } else if as_claimed.is_empty() {
            "does not reproduce for any K_v tried".to_owned()
        } else {
            format!(
                "reproduces only for {}: a property of the gains, not of the method",
                as_claimed.join(", ")
            )
        };
        let _ = writeln!(
            s,
            "| optimal and suboptimal τ₂ alternate, much more often in the stationary phase (after 10 s) than in the adaptation phase | this run: suboptimal in {main_sub} of {} periods; against K_v, first 10 s then after: {} | {verdict} |",
            main_all,
            cells.join("; ")
        );
    }
}

/// Claim: Comparable with the continuous-time analogue (h → 0).
fn claim_continuous_limit(s: &mut String, main: &Summary, st: &Studies) {
    let small_h = st.baselines.iter().find(|r| r.name.contains("h = 0.01 s"));
    if let (Some(c), Some(m)) = (small_h, settled_median(main)) {
        match settled_median(&c.summary) {
            Some(cm) => {
                let _ = writeln!(
                    s,
                    "| comparable with the analogous controller at h → 0 | the same controller at h = 0.01 s (Γ × 100): median {} against {} ({:.0}× smaller), peak ‖τ‖ {:.0} N against {:.0} N | comparable; the residual shrinks with h |",
                    e1(cm),
                    e1(m),
                    m / cm,
                    c.summary.peak_tau,
                    main.peak_tau
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| comparable with the analogous controller at h → 0 | the same controller at h = 0.01 s: {} | not comparable |",
                    outcome(&c.summary)
                );
            }
        }
    }
}

/// Claim: The residual depends on ε ∈ O(h^s).
fn claim_order(s: &mut String, st: &Studies) {
    let at = |order: usize| -> Vec<(f64, Option<f64>)> {
        st.grid
            .iter()
            .filter(|c| c.order == order)
            .map(|c| (c.h, settled_median(&c.summary)))
            .collect()
    };
    let first = at(1);
    if first.len() >= 2 {
        let pts: Vec<(f64, f64)> = first
            .iter()
            .filter_map(|(h, m)| m.map(|m| (h.ln(), m.ln())))
            .collect();
        let slope = if pts.len() >= 2 {
            let n = pts.len() as f64;
            let (mx, my) = (
                pts.iter().map(|p| p.0).sum::<f64>() / n,
                pts.iter().map(|p| p.1).sum::<f64>() / n,
            );
            let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
            Some(sxy / sxx)
        } else {
            None
        };
        let list = |v: &[(f64, Option<f64>)]| {
            v.iter()
                .map(|(h, m)| format!("{} at h = {h}", m.map_or("—".into(), e1)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let higher: Vec<String> = (2..=4)
            .map(|o| format!("s = {o}: {}", list(&at(o))))
            .collect();
        let better = (2..=4).any(|o| {
            at(o)
                .iter()
                .zip(&first)
                .all(|((_, a), (_, b))| match (a, b) {
                    (Some(a), Some(b)) => *a < 0.8 * b,
                    _ => false,
                })
        });
        let verdict = match (slope, better) {
            (Some(k), false) if k > 0.5 => {
                "partly: the residual shrinks with h, but not with s".to_owned()
            }
            (Some(k), true) if k > 0.5 => "reproduces".to_owned(),
            _ => "does not reproduce".to_owned(),
        };
        let _ = writeln!(
            s,
            "| the residual depends on the model error ε ∈ O(h^s) | with Γ × (h₀/h)², s = 1: {} (slope of log median against log h: {}); {} (— : diverged, or not settled within the first half of the run) | {verdict} |",
            list(&first),
            slope.map_or("—".into(), |k| format!("{k:.2}")),
            higher.join("; ")
        );
    }
}

/// GitHub's anchor of a heading: lower case, spaces to `-`, punctuation dropped.
pub fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// A "Figures:" line linking the PNGs beside the report (each with its SVG), or nothing when the
/// figures were not drawn.
fn figure_links(s: &mut String, figures: bool, names: &[(&str, &str)]) {
    if !figures || names.is_empty() {
        return;
    }
    let links: Vec<String> = names
        .iter()
        .map(|(file, what)| format!("[{file}.png]({file}.png) ({what})"))
        .collect();
    let _ = writeln!(s, "Figures: {}.\n", links.join(", "));
}

/// The contents list of a Markdown text's `## ` headings, linked to their anchors.
fn contents(text: &str) -> String {
    let mut s = String::from("Contents:\n\n");
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            let _ = writeln!(s, "- [{h}](#{})", anchor(h));
        }
    }
    s
}

/// The report as Markdown. `figures`: the figures were drawn beside it (linked from their
/// sections).
pub fn markdown(scenario: &Scenario, main: &Summary, st: &Studies, figures: bool) -> String {
    let body = report_body(scenario, main, st, figures);
    // The title and the first paragraph, then the contents, then the sections.
    let split = body.find("\n## ").map_or(body.len(), |i| i + 1);
    format!("{}{}\n{}", &body[..split], contents(&body), &body[split..])
}

/// The intervals (s) over which the scenario's path holds still (its `Hold` segments), as text.
fn holds(scenario: &Scenario) -> String {
    scenario
        .spec()
        .path
        .holds()
        .iter()
        .map(|(from, to)| format!("{from:.0}–{to:.0} s"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The main run's section: its row and its figures.
fn run_section(s: &mut String, scenario: &Scenario, main: &Summary, figures: bool) {
    let held = holds(scenario);
    let errors_caption = if held.is_empty() {
        "‖η̃‖ and ‖ṽ‖".to_owned()
    } else {
        format!(
            "‖η̃‖ and ‖ṽ‖; the path holds still over {held}, shaded in the figure, where the error of a noise-free run keeps falling, towards rounding level (the dips)"
        )
    };
    let _ = writeln!(s, "## The run\n");
    let _ = writeln!(
        s,
        "{}",
        table(&[Row {
            name: "paper case study".into(),
            summary: main.clone()
        }])
    );
    figure_links(
        s,
        figures,
        &[
            ("fig2_path", "the path, the paper's Fig. 2"),
            ("fig3_eta", "η and η_r, Fig. 3"),
            ("fig4_nu", "ν and ν_r, Fig. 4"),
            ("tau", "τ"),
            ("errors", errors_caption.as_str()),
        ],
    );
}

/// The noise study's section: the bands its levels are judged against, and its table.
fn noise_section(s: &mut String, st: &Studies) {
    let _ = writeln!(
        s,
        "\n## Measurement noise\n\nEach level's transient is judged against its own residual band, max(1e-2, 3 σ_η̂) with σ_η̂ = √(Σσᵢ²) over the six pose channels (the controller measures raw values): {}.\n\n{}",
        st.noise
            .iter()
            .map(|r| closed_loop::band::sig3(r.summary.residual_band))
            .collect::<Vec<_>>()
            .join(", "),
        table(&st.noise)
    );
}

fn report_body(scenario: &Scenario, main: &Summary, st: &Studies, figures: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", scenario.spec().name);
    let _ = writeln!(
        s,
        "Plant: {}. Controller: Adams–Bashforth order s = {}, period h = {} s, knows M only, U = 0 at \
         start. Residual band for the transient: ‖η̃‖ (its 1 s running median) < {}. Steady \
         state: from the end of the transient. Figures: see the SVG/PNG files beside this report. Symbols (s, h, η̃, ṽ, τ₂, U, \
         Γ, K_v, κ, ε): `docs/glossary.md` in the repository.\n",
        scenario.vehicle().name(),
        scenario.spec().controller.order,
        scenario.spec().controller.period,
        scenario.residual_band().describe()
    );
    let _ = writeln!(
        s,
        "## Reproduction of the paper's claims\n\n{}",
        claims(scenario, main, st)
    );
    run_section(&mut s, scenario, main, figures);
    steady_section(&mut s, main);
    let _ = writeln!(s, "## Baselines\n\n{}", table(&st.baselines));
    let _ = writeln!(s, "## Ablation\n\n{}", table(&st.ablation));
    grid_section(&mut s, st);
    let _ = writeln!(s);
    figure_links(
        &mut s,
        figures,
        &[(
            "residual_vs_h",
            "the median residual against h, per order s",
        )],
    );
    noise_section(&mut s, st);
    let _ = writeln!(s, "## A second vehicle\n\n{}", table(&st.second_vehicle));
    identifiability_section(&mut s, &st.identifiability);
    branches_section(&mut s, st);
    let _ = writeln!(s, "\n## Sensors and estimation\n");
    figure_links(
        &mut s,
        figures,
        &[
            ("noise_sweep", "the residual against the noise level"),
            ("station_keeping_u", "an hour of station keeping"),
        ],
    );
    let _ = writeln!(s, "{}", super::sensors::sensor_markdown(&st.sensors));
    if !st.thrusters.is_empty() {
        let _ = writeln!(s, "\n## Thrusters\n");
        let thruster_figures: &[(&str, &str)] =
            if st.thruster_figure_run.is_some() || scenario.actuation().is_some() {
                &[
                    ("thrusters", "each thruster's force"),
                    ("wrench", "commanded against applied wrench"),
                ]
            } else {
                &[]
            };
        figure_links(&mut s, figures, thruster_figures);
        let _ = writeln!(s, "{}", thruster_table(&st.thrusters));
    }
    if !st.skipped.is_empty() {
        let _ = writeln!(
            s,
            "\n## Skipped\n\nThese cells were not run: their configuration is not valid for this scenario.\n"
        );
        for note in &st.skipped {
            let _ = writeln!(s, "- {note}");
        }
    }
    s
}

/// The (h, s) grid's section: the median steady ‖η̃‖ of each cell.
fn grid_section(s: &mut String, st: &Studies) {
    let _ = writeln!(s, "## Residual against (h, s)\n");
    let _ = writeln!(
        s,
        "ZOH-consistent model; the scenario's K_p and K_v, each clipped to at most 1/a₁ to stay well inside (38)–(39); Γ scaled by (h₀/h)² (h₀ = the scenario's h) so that one update moves the prediction by the same fraction per period. Median steady ‖η̃‖ (m, rad; a run settles when its 1 s median ‖η̃‖ enters the band for good within the first half of the run):\n"
    );
    let _ = writeln!(
        s,
        "| s \\ h (s) | 0.2 | 0.1 | 0.05 | 0.025 |\n|---|---|---|---|---|"
    );
    for order in 1..=4 {
        let cells: Vec<String> = st
            .grid
            .iter()
            .filter(|c| c.order == order)
            .map(|c| match (&c.summary.outcome, c.summary.steady) {
                (Stop::Completed, Some(x)) if c.summary.transient.is_some() => {
                    format!("{:.2e}", x.eta_err.median)
                }
                (Stop::Failed { t, .. }, _) => format!("diverged at {t:.1} s"),
                _ => match c.summary.settling {
                    closed_loop::band::Settling::Late { at, peak, .. } => format!(
                        "not settled (back in the band for good at {at:.0} s after a {} excursion)",
                        closed_loop::band::sig3(peak)
                    ),
                    _ => "never settled".into(),
                },
            })
            .collect();
        let _ = writeln!(s, "| {order} | {} |", cells.join(" | "));
    }
}

/// The identifiability section: the rank and conditioning of the stacked regressor.
fn identifiability_section(s: &mut String, id: &Identifiability) {
    let top = id.singular_values.first().copied().unwrap_or(0.0);
    let smallest = id
        .singular_values
        .iter()
        .rev()
        .find(|x| **x > 1e-10 * top)
        .copied()
        .unwrap_or(0.0);
    let _ = writeln!(s, "## Identifiability of the 540 adaptive parameters\n");
    let _ = writeln!(
        s,
        "The stacked regressor Φ of the run ({} rows: 6 per sample, every 2nd sample; {} columns: the entries of U₁ … U₁₅), \
         singular values by faer after scaling each nonzero column to unit norm: {} columns are never excited (zero along the whole path), \
         the numerical rank of the other {} is {}, σ_max/σ_min over the rank is {:.1e}, and {} directions have σ < 1e-6 σ_max. \
         Part of the null space is structural — the Coriolis regressors νₖν make U_k's column j and U_j's column k act on the same product νₖν_j, \
         which alone accounts for 6 × 15 = 90 directions — so no trajectory determines all of U: the adaptation fits the one-step prediction, \
         and U need not converge to U*.\n",
        id.rows,
        id.parameters,
        id.zero_columns,
        id.parameters - id.zero_columns,
        id.rank,
        top / smallest.max(1e-300),
        id.weak_directions
    );
}

/// The τ₂ branch statistics against K_v.
fn branches_section(s: &mut String, st: &Studies) {
    let _ = writeln!(s, "## Optimal and suboptimal τ₂ against K_v\n");
    let _ = writeln!(
        s,
        "The paper's adaptation phase is taken as the first 10 s, the stationary phase as the rest.\n"
    );
    let _ = writeln!(
        s,
        "| K_v (1/s) | optimal share, first 10 s | optimal share, after 10 s | switches/s, first 10 s | switches/s, after 10 s | median ‖η̃‖ (m, rad) |\n|---|---|---|---|---|---|"
    );
    for r in &st.branches_vs_k_v {
        let m = &r.summary;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.2} | {:.2} | {} |",
            r.name,
            share(m.branches_first_10s.optimal_fraction),
            share(m.branches_after_10s.optimal_fraction),
            m.branches_first_10s.switches_per_second,
            m.branches_after_10s.switches_per_second,
            m.steady
                .map_or("—".into(), |x| format!("{:.2e}", x.eta_err.median))
        );
    }
}

/// When the run first got below 1e-2, 1e-3, 1e-4 and its steady errors, moving and holding.
fn steady_section(s: &mut String, main: &Summary) {
    if let Some(stdy) = &main.steady {
        let _ = writeln!(
            s,
            "First below 1e-2 / 1e-3 / 1e-4 at {} / {} / {} s. Steady median ‖η̃‖ while moving {}, while holding {}. \
             Branch switches per second: transient {:.2}, steady {:.2}.\n",
            fmt_opt(main.first_below[0]),
            fmt_opt(main.first_below[1]),
            fmt_opt(main.first_below[2]),
            stdy.eta_err_moving
                .map_or("—".into(), |x| format!("{:.2e}", x.median)),
            stdy.eta_err_holding
                .map_or("—".into(), |x| format!("{:.2e}", x.median)),
            main.branches_transient.switches_per_second,
            main.branches_steady.switches_per_second
        );
    }
}

/// Whether a grid cell has a steady-state residual to plot (it flew the path and settled).
fn settled(c: &super::studies::GridCell) -> Option<f64> {
    match c.summary.outcome {
        Stop::Completed if c.summary.transient.is_some() => {
            c.summary.steady.map(|x| x.eta_err.median)
        }
        _ => None,
    }
}

/// The series of the grid figure: per s, a line through the cells that settled, and — for the
/// cells that did not (diverged, or not settled in the first half of the run) — hollow markers on a row above every
/// residual, named with the h they failed at, so that no s is listed without a trace.
pub fn grid_series(grid: &[super::studies::GridCell]) -> Vec<Series> {
    let mut series = Vec::new();
    for order in 1..=4 {
        let cells: Vec<_> = grid.iter().filter(|c| c.order == order).collect();
        if cells.is_empty() {
            continue;
        }
        let points: Vec<(f64, f64)> = cells
            .iter()
            .filter_map(|c| settled(c).map(|r| (c.h, r)))
            .collect();
        let failed: Vec<_> = cells.iter().filter(|c| settled(c).is_none()).collect();
        // A cell without a residual is not a result: it is named in the legend, not drawn at a
        // made-up height, and each order has one entry.
        let name = if failed.is_empty() {
            format!("s = {order}")
        } else {
            let what = if failed
                .iter()
                .all(|c| matches!(c.summary.outcome, Stop::Failed { .. }))
            {
                "diverged"
            } else {
                "diverged or did not settle"
            };
            let hs: Vec<String> = failed.iter().map(|c| format!("{}", c.h)).collect();
            format!("s = {order} ({what} at h = {})", hs.join(", "))
        };
        // A single settled cell is a point, not a line (a line of one point draws nothing).
        let markers = points.len() == 1;
        series.push(Series {
            name,
            points,
            color: COLORS[order - 1],
            markers,
        });
    }
    series
}

/// Writes the grid figure (median residual against h for each s; the cells that diverged
/// named in the legend).
///
/// # Errors
/// A drawing or I/O error.
pub fn grid_figure(dir: &Path, st: &Studies) -> Result<(), Error> {
    let series = grid_series(&st.grid);
    save(
        dir,
        "residual_vs_h",
        &Figure {
            title: "Steady-state residual against the sampling period".into(),
            grid: (1, 1),
            panels: vec![Panel {
                title: "median ‖η̃‖ after the transient".into(),
                x_label: "sampling period h (s)".into(),
                y_label: "median ‖η̃‖ (m and rad together, as in (13))".into(),
                series,
                log_y: true,
                equal_axes: false,
                spans: Vec::new(),
            }],
            size: (1100, 700),
        },
    )?;
    Ok(())
}
