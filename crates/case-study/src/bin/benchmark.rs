//! The back-to-back benchmark: every controller on every trajectory and condition, one table.
use case_study::Error;
use case_study::benchmark::{
    BenchmarkSpec, DEFAULT_FIELD_GAINS, DEFAULT_GAINS, DEFAULT_SPEC, Gains, Objective, Prepared,
    output, run_with, tune,
};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// The speed-gradient controller back to back with the controllers the field ships (ArduSub's
/// cascade PID, PID + restoring compensation, computed torque, adaptive sliding mode, and the
/// continuous-time analogue), on the same vehicle, trajectories and conditions (nominal, Monte
/// Carlo parameter uncertainty, T200 thrusters, sensor noise, an error in M, and the field's:
/// input delay 0.05 s and 0.15 s, realistic sensors, a 5 Hz DVL, a 2 m / 20° offset, and
/// thrusters with noise and a 0.05 s delay), with each controller's simulated delay margin and
/// largest initial offset.
///
/// Writes into --out the field-tuned table (table.md, table.csv, compact.md: the results page's tables),
/// robustness.csv, mass_range.csv, pareto.csv with its figure (nominal RMSE against delay margin
/// of every controller over its ω grid), one figure per trajectory, and the same tables for the
/// ideal-loop-tuned gains in --out/ideal_loop_tuned/. With --tune, runs the tuning procedure for
/// both objectives instead and writes the two gains files (--gains and --field-gains; default:
/// gains.ron and gains_field.ron beside --spec, or in crates/case-study/benchmark/ from the
/// workspace root). Exit status: 0 on success (a diverged run is a filled cell), 2 on an invalid
/// argument, spec, gains file or output folder.
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Args {
    /// A benchmark spec (RON). Default: the shipped BlueROV2 Heavy benchmark
    /// (crates/case-study/benchmark/bluerov2_heavy.ron).
    #[arg(long, value_name = "FILE")]
    spec: Option<PathBuf>,
    /// The ideal-loop-tuned gains file (RON). Default: gains.ron beside --spec, or the shipped
    /// gains.
    #[arg(long, value_name = "FILE")]
    gains: Option<PathBuf>,
    /// The field-tuned gains file (RON). Default: gains_field.ron beside --spec, or the shipped
    /// gains.
    #[arg(long, value_name = "FILE")]
    field_gains: Option<PathBuf>,
    /// Monte Carlo runs per cell (overrides the spec).
    #[arg(long, value_name = "N")]
    runs: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "T", default_value_t = 0)]
    threads: usize,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/benchmark")]
    out: PathBuf,
    /// Run the tuning procedure and write the gains file instead of the table.
    #[arg(long)]
    tune: bool,
    /// Skip the figures (`fig_<trajectory>.svg/png`, `pareto.svg/png`): the tables are written as
    /// usual. CI runs the benchmark this way.
    #[arg(long)]
    no_figures: bool,
    /// Skip the front (pareto.csv and its figure: every controller's delay margin over its ω
    /// grid, the most expensive part).
    #[arg(long)]
    no_pareto: bool,
    /// No progress on stderr (a bar on a terminal, a line per stage otherwise); the tables and
    /// files are the same either way.
    #[arg(long, short)]
    quiet: bool,
}

fn read(path: &PathBuf) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(Error::io("read", path))
}

fn go(args: &Args) -> Result<(), Error> {
    let (text, origin, base) = match &args.spec {
        Some(p) => (
            read(p)?,
            p.display().to_string(),
            p.parent().map(PathBuf::from),
        ),
        None => (
            DEFAULT_SPEC.to_owned(),
            "builtin benchmark bluerov2_heavy.ron".to_owned(),
            None,
        ),
    };
    let mut spec = BenchmarkSpec::from_ron_str(&text, &origin)?;
    if let Some(n) = args.runs {
        spec.runs = n;
    }
    let beside = |name: &str| {
        args.spec
            .as_ref()
            .and_then(|p| p.parent().map(|d| d.join(name)))
    };
    let gains_path = args.gains.clone().or_else(|| beside("gains.ron"));
    let field_path = args
        .field_gains
        .clone()
        .or_else(|| beside("gains_field.ron"));
    if args.tune {
        return tune_gains(args, &spec, base.as_deref(), [&gains_path, &field_path]);
    }
    let load = |path: &Option<PathBuf>, builtin: &str, name: &str| match path {
        Some(p) => Ok(Gains::from_ron_str(&read(p)?, &p.display().to_string())?),
        None => Gains::from_ron_str(builtin, name).map_err(Error::from),
    };
    let field = load(
        &field_path,
        DEFAULT_FIELD_GAINS,
        "builtin benchmark gains_field.ron",
    )?;
    let ideal = load(&gains_path, DEFAULT_GAINS, "builtin benchmark gains.ron")?;
    let mut total = 0;
    let mut seconds = 0.0;
    for (gains, dir, front, name) in [
        (
            field,
            args.out.clone(),
            !args.no_pareto,
            "benchmark, field-tuned gains",
        ),
        (
            ideal,
            args.out.join("ideal_loop_tuned"),
            false,
            "benchmark, ideal-loop-tuned gains",
        ),
    ] {
        let prepared = Prepared::new(spec.clone(), gains, base.as_deref())?;
        let progress = case_study::progress::Progress::new(name, args.quiet);
        let result = run_with(&prepared, args.threads, front, &progress)?;
        output::write(&dir, &prepared, &result, !args.no_figures)?;
        total += result.total_runs;
        seconds += result.seconds;
    }
    println!(
        "{total} table runs (and the robustness searches) in {seconds:.1} s; wrote {}/table.md, table.csv, compact.md, robustness.csv, mass_range.csv{}{} and ideal_loop_tuned/",
        args.out.display(),
        if args.no_pareto { "" } else { ", pareto.csv" },
        if args.no_figures {
            ""
        } else {
            " and the figures"
        }
    );
    Ok(())
}

/// `--tune`: the tuning procedure for both objectives, each gains file written (`paths`: the
/// ideal loop's and the field's, or beside the spec, or the shipped files).
fn tune_gains(
    args: &Args,
    spec: &BenchmarkSpec,
    base: Option<&std::path::Path>,
    paths: [&Option<PathBuf>; 2],
) -> Result<(), Error> {
    let start = std::time::Instant::now();
    for (objective, path, default) in [
        (
            Objective::IdealLoop,
            paths[0],
            "crates/case-study/benchmark/gains.ron",
        ),
        (
            Objective::Field,
            paths[1],
            "crates/case-study/benchmark/gains_field.ron",
        ),
    ] {
        let out = path.clone().unwrap_or_else(|| PathBuf::from(default));
        let gains = tune::tune(spec, base, args.threads, objective)?;
        let text = ron::ser::to_string_pretty(&gains, ron::ser::PrettyConfig::default())?;
        figures::write_atomic(
            &out,
            format!("// Written by `benchmark --tune`: the tuning procedure's result.\n{text}\n")
                .as_bytes(),
        )?;
        println!("{} ({}):", out.display(), objective.label());
        for l in &gains.laws {
            println!("  {:<36} ω = {}", l.controller.label(), l.bandwidth);
        }
    }
    println!("tuned in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    match go(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
