//! The cost of one controller step over every state of the paper's case study, with and without
//! the diagnostics: the 2050 measurements of the closed loop are replayed into fresh controllers,
//! and each step is timed. Prints the median and p99 per step of `Controller::step` and
//! `Controller::step_lean`, and their ratio, measured in one run (interleaved repetitions, so a
//! load change on the machine hits both alike).
//!
//! ```sh
//! cargo run --release -p case-study --example controller_cost            # wall clock
//! valgrind --tool=callgrind cargo-built-binary full|lean|none            # instruction counts
//! ```
//!
//! With an argument `full`, `lean`, `field` or `none` it replays once with that step (or none)
//! and prints nothing else: the difference of two callgrind totals is the instruction count of
//! the steps. `field` is `step_lean` of the field preset (`ControllerConfig::robust`: the
//! delay-aware law with its Smith predictor, desired compensation and start-up join), given the
//! reference at t + L.

use closed_loop::{RunOptions, Scenario, run_scenario};
use sg_adaptive::{Controller, Measurement, ReferencePoint};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Full,
    Lean,
    Field,
    None,
}

/// Replays the measurements; returns the time of each step (ns) and a checksum of τ.
fn replay(
    controller: &Controller,
    inputs: &[(Measurement, ReferencePoint, ReferencePoint)],
    mode: Mode,
) -> Result<(Vec<u64>, f64), sg_adaptive::ControlError> {
    let mut c = controller.clone();
    let mut times = Vec::with_capacity(inputs.len());
    let mut sum = 0.0;
    for (m, now, next) in inputs {
        let start = Instant::now();
        let tau = match mode {
            Mode::Full => c.step(m, now, next)?.tau,
            Mode::Lean | Mode::Field => c.step_lean(m, now, next)?.tau,
            Mode::None => return Ok((times, sum)),
        };
        times.push(start.elapsed().as_nanos() as u64);
        sum += tau.surge();
    }
    Ok((times, sum))
}

fn quantile(sorted: &[u64], q: f64) -> f64 {
    sorted[((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1)] as f64
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let s = Scenario::paper()?;
    let run = run_scenario(&s, RunOptions::default())?;
    let h = s.spec().controller.period;
    let inputs: Vec<_> = run
        .records
        .iter()
        .map(|r| {
            (
                Measurement {
                    eta: r.eta.into(),
                    nu: r.nu.into(),
                },
                s.reference().at(r.t),
                s.reference().at(r.t + h),
            )
        })
        .collect();
    let controller = Controller::new(&s.spec().controller, s.controller_mass())?;
    // The field preset, built in every mode (so that `none` subtracts its construction too), and
    // its inputs with the reference at t + L.
    let field = Controller::new(
        &sg_adaptive::ControllerConfig::robust(),
        s.controller_mass(),
    )?;
    let lead = field.lead();
    let field_inputs: Vec<_> = inputs
        .iter()
        .zip(&run.records)
        .map(|((m, _, _), r)| {
            (
                *m,
                s.reference().at(r.t + lead),
                s.reference().at(r.t + lead + h),
            )
        })
        .collect();
    let mode = match std::env::args().nth(1).as_deref() {
        None => None,
        Some("full") => Some(Mode::Full),
        Some("lean") => Some(Mode::Lean),
        Some("field") => Some(Mode::Field),
        Some("none") => Some(Mode::None),
        Some(other) => {
            return Err(format!("unknown mode `{other}` (full, lean, field or none)").into());
        }
    };
    if let Some(mode) = mode {
        let (_, sum) = if mode == Mode::Field {
            replay(&field, &field_inputs, mode)?
        } else {
            replay(&controller, &inputs, mode)?
        };
        println!("checksum {sum:e} steps {}", inputs.len());
        return Ok(());
    }
    let (mut full, mut lean, mut delay) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..20 {
        let (t, a) = replay(&controller, &inputs, Mode::Full)?;
        full.extend(t);
        let (t, b) = replay(&controller, &inputs, Mode::Lean)?;
        lean.extend(t);
        let (t, _) = replay(&field, &field_inputs, Mode::Field)?;
        delay.extend(t);
        if a != b {
            return Err(format!("the lean step gave another τ (checksum {a:e} vs {b:e})").into());
        }
    }
    full.sort_unstable();
    lean.sort_unstable();
    delay.sort_unstable();
    println!(
        "{} states of the paper's case study × 20 repetitions, interleaved:",
        inputs.len()
    );
    for (name, v) in [
        ("step", &full),
        ("step_lean", &lean),
        ("field lean", &delay),
    ] {
        println!(
            "  {name:<10} median {:7.0} ns   p99 {:7.0} ns",
            quantile(v, 0.5),
            quantile(v, 0.99)
        );
    }
    println!(
        "  lean / full: median {:.2}, p99 {:.2}",
        quantile(&lean, 0.5) / quantile(&full, 0.5),
        quantile(&lean, 0.99) / quantile(&full, 0.99)
    );
    println!(
        "  field lean / paper lean: median {:.2}, p99 {:.2}",
        quantile(&delay, 0.5) / quantile(&lean, 0.5),
        quantile(&delay, 0.99) / quantile(&lean, 0.99)
    );
    Ok(())
}
