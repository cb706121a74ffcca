//! The Monte Carlo sweep engine behind `cargo xtask montecarlo` (a release binary; the xtask
//! only builds and runs it).
use case_study::Error;
use clap::{Parser, Subcommand};
use monte_carlo::{SweepObserver, SweepOptions, SweepSpec, merge, sweep_observed};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;

/// Reproducible parallel Monte Carlo parameter-uncertainty sweeps of the case study.
///
/// Each run's factors come from (seed, run index) alone: the outputs (runs.csv, summary.json,
/// figures) are bit-identical for any --threads, any sharding and any interruption. Exit status:
/// 0 on success (whatever the runs' outcomes: a failed or diverged run is a row of runs.csv);
/// 2 on an invalid argument, spec, scenario or output folder (another sweep's, one being written
/// by another process, an edited input, lost rows) — nothing is run or written then — or on an
/// I/O error while writing (every file already written is complete: writes are atomic).
#[derive(Parser, Debug)]
#[command(version, about, long_about)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(clap::Args, Debug)]
struct RunArgs {
    /// A sweep spec (RON). Default: the paper's case study with the default uncertainties.
    #[arg(long, value_name = "FILE")]
    spec: Option<PathBuf>,
    /// Runs (overrides the spec), 1 … 100 000 000.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    runs: Option<usize>,
    /// Master seed (overrides the spec).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(
        long,
        value_name = "T",
        default_value_t = 0,
        allow_negative_numbers = true
    )]
    threads: usize,
    /// Output folder; an interrupted sweep in it is resumed, a folder of another sweep refused.
    /// Default: `out/montecarlo` for the embedded sweep, `out/<FILE's stem>` for `--spec FILE`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Run only the runs whose index ≡ K (mod N); combine the shards with `merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Stop after this many chunks (a test of resumption).
    #[arg(long, hide = true)]
    stop_after_chunks: Option<usize>,
}

/// The sweep's progress bar (on a terminal only), and the hidden `--stop-after-chunks`.
struct Bar {
    bar: Option<indicatif::ProgressBar>,
    chunks_left: Option<usize>,
}

impl SweepObserver for Bar {
    fn chunk_done(&mut self, done: usize, total: usize) -> ControlFlow<()> {
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            let bar = self.bar.get_or_insert_with(|| {
                let b = indicatif::ProgressBar::new(total as u64);
                if let Ok(style) = indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}",
                ) {
                    b.set_style(style);
                }
                b
            });
            bar.set_position(done as u64);
        }
        match &mut self.chunks_left {
            Some(0 | 1) => ControlFlow::Break(()),
            Some(n) => {
                *n -= 1;
                ControlFlow::Continue(())
            }
            None => ControlFlow::Continue(()),
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Combine complete shard folders into one result, identical to the unsharded sweep.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the merged result.
        #[arg(long, value_name = "DIR", default_value = "out/montecarlo")]
        out: PathBuf,
    },
}

/// println! that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

fn parse_shard(s: &str) -> Result<(usize, usize), Error> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| Error::Usage(format!("--shard takes K/N, got {s:?}")))?;
    let k = k
        .trim()
        .parse()
        .map_err(|_| Error::Usage(format!("--shard: K must be a whole number, got {k:?}")))?;
    let n = n
        .trim()
        .parse()
        .map_err(|_| Error::Usage(format!("--shard: N must be a whole number, got {n:?}")))?;
    Ok((k, n))
}

fn rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.command {
        Some(Command::Merge { dirs, out }) => merge(&dirs, &out)
            .map(|n| say!("merged {n} runs into {}", out.display()))
            .map_err(Error::from),
        None => run(args.run),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(a: RunArgs) -> Result<(), Error> {
    let (spec, dir) = match &a.spec {
        None => (SweepSpec::paper(), None),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(Error::io("read", p))?;
            (
                SweepSpec::from_ron_str(&text, &p.display().to_string())?,
                p.parent().map(|d| d.to_path_buf()),
            )
        }
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| case_study::folders::default_out("montecarlo", a.spec.as_deref()));
    let runs = a.runs.unwrap_or(spec.runs);
    let seed = a.seed.unwrap_or(spec.seed);
    let shard = a
        .shard
        .as_deref()
        .map(parse_shard)
        .transpose()?
        .unwrap_or((0, 1));
    let options = SweepOptions {
        threads: a.threads,
        shard,
        out: out.clone(),
    };
    let mut bar = Bar {
        bar: None,
        chunks_left: a.stop_after_chunks,
    };
    let r = sweep_observed(&spec, seed, runs, dir.as_deref(), &options, &mut bar)?;
    if let Some(b) = &bar.bar {
        b.finish_and_clear();
    }
    let threads = if a.threads == 0 {
        rayon::current_num_threads()
    } else {
        a.threads
    };
    say!(
        "{} runs in {:.2} s ({:.1} runs/s, {threads} threads; {:.2} s with the summary and figures){}; peak RSS {}",
        r.runs_done,
        r.run_seconds,
        r.runs_done as f64 / r.run_seconds.max(1e-9),
        r.seconds,
        if r.runs_resumed > 0 {
            format!(", {} resumed from a checkpoint", r.runs_resumed)
        } else {
            String::new()
        },
        rss_mb().map_or("unknown".into(), |m| format!("{m:.1} MB"))
    );
    if !r.complete {
        say!("stopped early: run the same command again to resume");
    } else if shard.1 > 1 {
        say!(
            "shard {}/{} complete in {}",
            shard.0,
            shard.1,
            out.display()
        );
    } else if let Ok(s) = std::fs::read_to_string(out.join("summary.json")) {
        say!("{s}");
        say!(
            "wrote {} (runs.csv, summary.json, residuals.png, envelope.png)",
            out.display()
        );
    }
    Ok(())
}
