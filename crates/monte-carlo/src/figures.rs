//! The sweep's figures: residual histogram, residual against each factor, the p5–p95 envelope.

use crate::MonteCarloError;
use crate::columns::{Columns, MAX_SCATTER};
use crate::envelope::Envelope;
use crate::spec::SweepSpec;
use figures::{COLORS, Figure, Panel, Series, save};
use std::path::Path;

pub(crate) fn draw_figures(
    out: &Path,
    spec: &SweepSpec,
    cols: &Columns,
    env: &Envelope,
) -> Result<(), MonteCarloError> {
    let saved = |stem: &str, fig: &Figure| {
        save(out, stem, fig).map_err(|e| MonteCarloError::Figure {
            path: out.join(format!("{stem}.svg")),
            message: e.to_string(),
        })
    };
    saved("residuals", &residuals_figure(spec, cols))?;
    saved("envelope", &envelope_figure(env))
}

/// The residual histogram, then the residual against each factor, three panels a row.
fn residuals_figure(spec: &SweepSpec, cols: &Columns) -> Figure {
    let mut panels = vec![Panel {
        title: "histogram of the steady-state median ‖η̃‖".into(),
        x_label: "log₁₀ median ‖η̃‖".into(),
        y_label: "runs".into(),
        series: vec![Series {
            name: "runs".into(),
            points: log_histogram(&cols.residual_median),
            color: COLORS[0],
            markers: false,
        }],
        log_y: false,
        equal_axes: false,
        spans: Vec::new(),
    }];
    for (i, name) in spec.factor_names().iter().enumerate() {
        let pts = cols.scatter.iter().map(|(f, r)| (f[i], *r)).collect();
        panels.push(Panel {
            title: format!("residual against {name} (≤ {MAX_SCATTER} runs shown)"),
            // Every draw is a factor on the nominal value but the delay, drawn in seconds.
            x_label: if name == "input_delay" {
                "input delay (s)".to_owned()
            } else {
                format!("{name} factor")
            },
            y_label: "median ‖η̃‖".into(),
            series: vec![Series {
                name: name.clone(),
                points: pts,
                color: COLORS[i % 6],
                markers: true,
            }],
            log_y: true,
            equal_axes: false,
            spans: Vec::new(),
        });
    }
    let per_row = 3;
    let rows = panels.len().div_ceil(per_row);
    Figure {
        title: "Monte Carlo: steady-state residual".into(),
        grid: (rows, per_row),
        panels,
        size: (1500, 380 * rows as u32),
    }
}

/// The outline of a histogram of log₁₀ of the positive values: 24 equal bins over their range.
fn log_histogram(values: &[f64]) -> Vec<(f64, f64)> {
    let logs: Vec<f64> = values
        .iter()
        .filter(|x| **x > 0.0)
        .map(|x| x.log10())
        .collect();
    let mut points = Vec::new();
    if let (Some(lo), Some(hi)) = (
        logs.iter().copied().reduce(f64::min),
        logs.iter().copied().reduce(f64::max),
    ) {
        let nb = 24usize;
        let width = ((hi - lo) / nb as f64).max(1e-3);
        let mut counts = vec![0usize; nb];
        for x in &logs {
            counts[(((x - lo) / width).floor() as usize).min(nb - 1)] += 1;
        }
        for (b, c) in counts.iter().enumerate() {
            let (a, z) = (lo + b as f64 * width, lo + (b + 1) as f64 * width);
            points.extend([(a, 0.0), (a, *c as f64), (z, *c as f64), (z, 0.0)]);
        }
    }
    points
}

/// p5, median and p95 of ‖η̃‖ at each sample.
fn envelope_figure(env: &Envelope) -> Figure {
    let h = env.period;
    let band = |q: f64| {
        (0..env.steps)
            .filter_map(|k| env.quantile(k, q).map(|v| (k as f64 * h, v)))
            .collect::<Vec<_>>()
    };
    let line = |name: &str, q: f64, color| Series {
        name: name.into(),
        points: band(q),
        color,
        markers: false,
    };
    Figure {
        title: "Monte Carlo: ‖η̃‖(t) over all runs".into(),
        grid: (1, 1),
        panels: vec![Panel {
            title: "p5, median and p95 of ‖η̃‖ at each sample".into(),
            x_label: "t (s)".into(),
            y_label: "‖η̃‖".into(),
            series: vec![
                line("p95", 0.95, COLORS[1]),
                line("median", 0.5, COLORS[0]),
                line("p5", 0.05, COLORS[2]),
            ],
            log_y: true,
            equal_axes: false,
            spans: Vec::new(),
        }],
        size: (1300, 550),
    }
}
