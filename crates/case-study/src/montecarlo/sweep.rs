//! The sweep: chunks of runs in parallel, the manifest that identifies it, atomic checkpoints
//! and resumption.

use super::MonteCarloError;
use super::envelope::Envelope;
use super::error::{read_file, read_json, to_json, write_file};
use super::run::{RunRow, csv_header, run_one};
use super::spec::{BaseScenario, SweepSpec};
use super::summary::finalize;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// What identifies a sweep: a resumed or merged output must match it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The spec, as RON.
    pub spec: String,
    /// Runs in the whole sweep.
    pub runs: usize,
    /// Master seed.
    pub seed: u64,
    /// This output's shard K.
    pub shard: usize,
    /// Of N shards.
    pub shards: usize,
}

impl Manifest {
    /// What differs from `other`, field by field, for the error message of a mismatch.
    pub fn differences(&self, other: &Self) -> String {
        let mut d = Vec::new();
        if self.spec != other.spec {
            d.push("the spec differs".to_owned());
        }
        if self.runs != other.runs {
            d.push(format!("runs {} vs {}", self.runs, other.runs));
        }
        if self.seed != other.seed {
            d.push(format!("seed {} vs {}", self.seed, other.seed));
        }
        if (self.shard, self.shards) != (other.shard, other.shards) {
            d.push(format!(
                "shard {}/{} vs {}/{}",
                self.shard, self.shards, other.shard, other.shards
            ));
        }
        if d.is_empty() {
            "no difference".to_owned()
        } else {
            d.join(", ")
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Checkpoint {
    /// Rows of runs.csv (after the header) that are complete.
    pub(crate) rows: usize,
    pub(crate) envelope: Envelope,
}

/// How a sweep runs (not part of its result).
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Worker threads (0: rayon's default).
    pub threads: usize,
    /// Shard K of N.
    pub shard: (usize, usize),
    /// The output folder.
    pub out: PathBuf,
    /// Show a progress bar (on a terminal only).
    pub progress: bool,
    /// Stop after this many chunks (to test resumption); None: run to the end.
    pub stop_after_chunks: Option<usize>,
    /// Test hook: make the run with this index panic (to test that a panic is contained).
    #[doc(hidden)]
    pub panic_in_run: Option<u64>,
}

/// What [`sweep`] did.
#[derive(Clone, Debug)]
pub struct SweepReport {
    /// Runs done by this call (excluding those resumed from a checkpoint).
    pub runs_done: usize,
    /// Runs already done by an earlier, interrupted call.
    pub runs_resumed: usize,
    /// Wall time (s), summary and figures included.
    pub seconds: f64,
    /// Wall time of the runs alone (s), without the final summary and figures.
    pub run_seconds: f64,
    /// The sweep (this shard) is complete.
    pub complete: bool,
}

fn load_base(spec: &SweepSpec, spec_dir: Option<&Path>) -> Result<Scenario, MonteCarloError> {
    let scenario = |e: crate::SetupError| MonteCarloError::Scenario(e.to_string());
    match &spec.scenario {
        BaseScenario::Paper => Scenario::paper().map_err(scenario),
        BaseScenario::File(p) => {
            let path = match spec_dir {
                Some(d) if p.is_relative() => d.join(p),
                _ => p.clone(),
            };
            Scenario::from_file(&path).map_err(scenario)
        }
    }
}

/// Runs (or resumes) the sweep, or one shard of it, into `options.out`, and — when the shard is
/// complete and it is the only shard — writes the summary and the figures.
///
/// # Errors
/// An invalid spec or scenario, a checkpoint of another sweep in the folder, an I/O error.
pub fn sweep(
    spec: &SweepSpec,
    seed: u64,
    runs: usize,
    spec_dir: Option<&Path>,
    options: &SweepOptions,
) -> Result<SweepReport, MonteCarloError> {
    let started = std::time::Instant::now();
    spec.validate("the sweep spec")?;
    let (k, n) = options.shard;
    if n == 0 || k >= n {
        return Err(MonteCarloError::InvalidOptions(format!(
            "--shard K/N needs 0 ≤ K < N, got {k}/{n}"
        )));
    }
    let base = load_base(spec, spec_dir)?;
    let steps = base.steps();
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(MonteCarloError::io(out))?;
    let manifest = Manifest {
        spec: spec.to_ron()?,
        runs,
        seed,
        shard: k,
        shards: n,
    };
    let manifest_path = out.join("manifest.json");
    let csv_path = out.join("runs.csv");
    let ckpt_path = out.join("checkpoint.json");
    let mut checkpoint = Checkpoint {
        rows: 0,
        envelope: Envelope::new(steps, base.spec.controller.period),
    };
    if manifest_path.exists() {
        let old: Manifest = read_json(&manifest_path)?;
        if old != manifest {
            return Err(MonteCarloError::ForeignSweep {
                path: out.clone(),
                what: format!(
                    "{}; use another --out or delete it",
                    old.differences(&manifest)
                ),
            });
        }
        if ckpt_path.exists() {
            checkpoint = read_json(&ckpt_path)?;
        }
    } else {
        write_file(
            &manifest_path,
            to_json("the manifest", &manifest, true)?.as_bytes(),
        )?;
    }
    // runs.csv: the header and exactly `checkpoint.rows` complete rows (drop a torn tail).
    let header = csv_header(spec);
    let mut kept = String::new();
    let _ = writeln!(kept, "{header}");
    if checkpoint.rows > 0 {
        let text = read_file(&csv_path)?;
        for line in text.lines().skip(1).take(checkpoint.rows) {
            let _ = writeln!(kept, "{line}");
        }
    }
    write_file(&csv_path, kept.as_bytes())?;
    let indices: Vec<u64> = (k..runs).step_by(n).map(|i| i as u64).collect();
    let resumed = checkpoint.rows.min(indices.len());
    let todo = &indices[resumed..];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|e| MonteCarloError::InvalidOptions(format!("thread pool: {e}")))?;
    let bar = if options.progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        let b = indicatif::ProgressBar::new(indices.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}",
        ) {
            b.set_style(style);
        }
        b.set_position(resumed as u64);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut done = 0;
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .map_err(MonteCarloError::io(&csv_path))?;
    for (c, chunk) in todo.chunks(spec.chunk).enumerate() {
        if options.stop_after_chunks.is_some_and(|m| c >= m) {
            bar.finish_and_clear();
            let seconds = started.elapsed().as_secs_f64();
            return Ok(SweepReport {
                runs_done: done,
                runs_resumed: resumed,
                seconds,
                run_seconds: seconds,
                complete: false,
            });
        }
        let results: Vec<(RunRow, Vec<f64>)> = pool.install(|| {
            use rayon::prelude::*;
            chunk
                .par_iter()
                .map(|&i| run_one(&base, spec, seed, i, steps, options.panic_in_run))
                .collect()
        });
        let mut text = String::new();
        for (row, errs) in &results {
            let _ = writeln!(text, "{}", row.csv());
            for (kk, e) in errs.iter().enumerate() {
                checkpoint.envelope.add(kk, *e);
            }
        }
        file.write_all(text.as_bytes())
            .and_then(|()| file.sync_data())
            .map_err(MonteCarloError::io(&csv_path))?;
        checkpoint.rows += results.len();
        write_file(
            &ckpt_path,
            to_json("the checkpoint", &checkpoint, false)?.as_bytes(),
        )?;
        done += results.len();
        bar.inc(results.len() as u64);
    }
    bar.finish_and_clear();
    let run_seconds = started.elapsed().as_secs_f64();
    if n == 1 {
        finalize(out, spec)?;
    }
    Ok(SweepReport {
        runs_done: done,
        runs_resumed: resumed,
        seconds: started.elapsed().as_secs_f64(),
        run_seconds,
        complete: true,
    })
}
