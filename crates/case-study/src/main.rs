//! `cargo run --release -p case-study [-- --scenario FILE --out DIR]`
use case_study::Error;
use case_study::folders;
use case_study::plots;
use case_study::report::{grid_figure, markdown, run_studies_with};
use clap::Parser;
use closed_loop::{RunOptions, Scenario, Stop, output, run_scenario, summarise};
use figures::write_atomic;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs the paper's §7 case study (or a scenario file) and writes the samples, the summary, the
/// figures and the report of baselines, ablation, (h, s) grid, noise, a second vehicle, sensors
/// and estimation (with an hour of station keeping), and thrusters (`report.md`, and with the
/// figures `report.html`: the same report with its figures inline, self-contained). With
/// `actuators` in the scenario it also writes `thrusters.csv` and the thruster figures.
///
/// Exit status: 0 on success; 1 if the main run diverged (the outputs and the cause are still
/// written); 2 if the scenario or an argument is invalid, or the output folder cannot be created
/// (nothing runs, nothing is written); 3 if writing an output failed after the run (the files
/// already written are complete: each is written atomically). A study whose configuration is
/// invalid for the scenario is skipped and listed in the report, not an error.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Args {
    /// A scenario file (RON). Default: the embedded paper scenario (crates/closed-loop/scenarios/paper.ron).
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// The output folder (created if missing). Default: `out/case-study` for the embedded
    /// scenario, `out/<FILE's stem>` for `--scenario FILE`. A folder holding another run's
    /// results is moved aside to `DIR.previous` first (said on stderr); nothing is deleted.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Only the main run: skip the studies of the report (baselines, ablation, grid, noise, RexROV,
    /// sensors and estimation, thrusters; they take most of the run's time).
    #[arg(long)]
    no_studies: bool,
    /// No progress on stderr (a line per study when stderr is not a terminal, a spinner when it
    /// is); the outputs are the same either way.
    #[arg(long, short)]
    quiet: bool,
    /// Skip the figures (SVG and PNG): the samples, summary, studies and report are written as
    /// usual. For headless batch runs and CI (the figures take a few seconds to draw).
    #[arg(long)]
    no_figures: bool,
}

/// println! that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

fn main() -> ExitCode {
    let args = Args::parse();
    let scenario = match &args.scenario {
        None => Scenario::paper(),
        Some(p) => Scenario::from_file(p),
    };
    let scenario = match scenario {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| folders::default_out("case-study", args.scenario.as_deref()));
    match folders::claim(&out, &folders::identity("case-study", &scenario)) {
        Ok(folders::Claim::MovedAside(aside)) => eprintln!(
            "{} held another run's results: moved to {}",
            out.display(),
            aside.display()
        ),
        Ok(_) => {}
        Err(e) => {
            eprintln!(
                "error: cannot use {} as the output folder: {e}",
                out.display()
            );
            return ExitCode::from(2);
        }
    }
    match run(&scenario, &args, &out) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(3)
        }
    }
}

fn run(scenario: &Scenario, args: &Args, out: &Path) -> Result<bool, Error> {
    let started = std::time::Instant::now();
    let result = run_scenario(scenario, RunOptions::default())?;
    let summary = summarise(&result, scenario.residual_band().band);
    write_atomic(
        &out.join("samples.csv"),
        output::records_csv(&result.records).as_bytes(),
    )?;
    if !result.actuation.is_empty() {
        write_atomic(
            &out.join("thrusters.csv"),
            output::actuation_csv(&result.actuation, result.thrusters).as_bytes(),
        )?;
    }
    let json = serde_json::to_string_pretty(&summary)?;
    write_atomic(&out.join("summary.json"), json.as_bytes())?;
    tell(scenario, &result, &summary, started);
    if !args.no_figures {
        // The figures' titles name the scenario (the embedded one is "the case study").
        let title = if args.scenario.is_some() {
            scenario.spec().name.as_str()
        } else {
            "case study"
        };
        plots::run_figures(out, &result.records, title, &scenario.spec().path.holds())?;
        if let Some(a) = scenario.actuation() {
            plots::thruster_figures(out, &result, &a.layout, title, 20.0)?;
        }
    }
    if !args.no_studies {
        studies(scenario, &summary, args, out)?;
    }
    say!(
        "  wrote {} in {:.2} s",
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(matches!(summary.outcome, Stop::Completed))
}

/// What the run did, on standard output: its outcome, transient, steady state, τ₂ branches.
fn tell(
    scenario: &Scenario,
    result: &closed_loop::RunResult,
    summary: &closed_loop::summary::Summary,
    started: std::time::Instant,
) {
    say!(
        "{}: {} samples in {:.2} s",
        scenario.spec().name,
        result.records.len(),
        started.elapsed().as_secs_f64()
    );
    match &summary.outcome {
        Stop::Completed => say!("  completed"),
        Stop::Failed { t, cause } => say!("  DIVERGED at t = {t:.2} s: {cause}"),
        Stop::Interrupted { t } => say!("  interrupted at t = {t:.2} s"),
    }
    if let Some(t) = &summary.thrust {
        say!(
            "  thrusters: {:.1} % of the periods with one at a limit; peak {:.1} N; RMS wrench error {:.2e}",
            100.0 * t.limited_fraction,
            t.peak_thrust,
            t.wrench_error_rms
        );
    }
    let band = scenario.residual_band();
    match summary.transient {
        Some(t) => say!(
            "  transient (‖η̃‖, its 1 s median, enters and stays below the band {}): {t:.1} s",
            band.describe()
        ),
        None => {
            if let Some(cause) = summary.settling.cause(band.band)
                && matches!(summary.outcome, Stop::Completed)
            {
                say!("  not settled: {cause}; the band: {}", band.describe());
            }
        }
    }
    if let Some(s) = &summary.steady {
        say!(
            "  steady state: median ‖η̃‖ {:.2e}, max {:.2e}; median ‖ṽ‖ {:.2e}",
            s.eta_err.median,
            s.eta_err.max,
            s.v_err.median
        );
    }
    if summary.branches_transient.optimal_fraction.is_nan()
        && summary.branches_steady.optimal_fraction.is_nan()
    {
        say!("  τ₂ off; peak ‖τ‖ {:.1}", summary.peak_tau);
    } else {
        // Counts beside the shares: 5 suboptimal steps of 2041 would round to "1.00".
        let (t, st) = (&summary.branches_transient, &summary.branches_steady);
        say!(
            "  optimal τ₂: transient {}/{} periods, steady {}/{} ({} suboptimal); peak ‖τ‖ {:.1}",
            t.optimal,
            t.optimal + t.suboptimal,
            st.optimal,
            st.optimal + st.suboptimal,
            t.suboptimal + st.suboptimal,
            summary.peak_tau
        );
    }
}

/// The report's studies: `report.md`, `studies.json` and (unless `--no-figures`) their figures
/// and `report.html`, the report with its figures inline.
fn studies(
    scenario: &Scenario,
    summary: &closed_loop::summary::Summary,
    args: &Args,
    out: &Path,
) -> Result<(), Error> {
    let studies = run_studies_with(
        scenario,
        &case_study::progress::Progress::new("case-study", args.quiet),
    )?;
    let report = markdown(scenario, summary, &studies, !args.no_figures);
    write_atomic(&out.join("report.md"), report.as_bytes())?;
    let json = serde_json::to_string_pretty(&studies)?;
    write_atomic(&out.join("studies.json"), json.as_bytes())?;
    if !args.no_figures {
        grid_figure(out, &studies)?;
        case_study::report::sensors::sensor_figures(out, &studies.sensors)?;
        if scenario.actuation().is_none()
            && let Some((run, layout)) = &studies.thruster_figure_run
        {
            plots::thruster_figures(
                out,
                run,
                layout,
                "thruster study (T200 16 V, exact allocator, told)",
                20.0,
            )?;
        }
        // The same report with its figures inline, for a browser (the figures are drawn now).
        let html = case_study::report::report_html(&report, &scenario.spec().name, out);
        write_atomic(&out.join("report.html"), html.as_bytes())?;
    }
    Ok(())
}
