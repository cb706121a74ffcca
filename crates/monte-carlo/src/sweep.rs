//! The sweep: chunks of runs in parallel, the manifest that identifies it, atomic checkpoints
//! and resumption.

use crate::MonteCarloError;
use crate::envelope::MAX_ENVELOPE_STEPS;
use crate::envelope::{Checkpoint, Envelope};
use crate::error::{read_json, to_json, write_file};
use crate::finish::finalize_observed;
use crate::observer::{SweepObserver, Unobserved};
use crate::run::{RunRow, csv_header, csv_text, read_rows, run_one};
use crate::spec::check_runs;
use crate::spec::{BaseScenario, SweepSpec};
use closed_loop::Scenario;
use closed_loop::scenario::InputFile;
use serde::{Deserialize, Serialize};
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
    /// The files (and embedded texts) the base scenario was built from, with content hashes: a
    /// resume or a merge after one of them was edited is refused.
    #[serde(default)]
    pub inputs: Vec<InputFile>,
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
        if self.inputs != other.inputs {
            for (a, b) in self.inputs.iter().zip(&other.inputs) {
                if a != b {
                    d.push(format!(
                        "input {} has hash {} here but {} now (edited?)",
                        b.name, a.hash, b.hash
                    ));
                }
            }
            if self.inputs.len() != other.inputs.len() {
                d.push(format!(
                    "{} input files recorded, {} now",
                    self.inputs.len(),
                    other.inputs.len()
                ));
            }
        }
        if d.is_empty() {
            "no difference".to_owned()
        } else {
            d.join(", ")
        }
    }
}

/// How a sweep runs (not part of its result).
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Worker threads (0: rayon's default; at most [`MAX_THREADS`]).
    pub threads: usize,
    /// Shard K of N.
    pub shard: (usize, usize),
    /// The output folder.
    pub out: PathBuf,
}

impl SweepOptions {
    /// Every thread rayon would use, the whole sweep (shard 0 of 1), into `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            threads: 0,
            shard: (0, 1),
            out: out.into(),
        }
    }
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

/// Takes the exclusive lock of an output folder (`.lock` in it), held until the returned file is
/// dropped — or the process ends, however it ends: a second writer is refused, not interleaved.
///
/// # Errors
/// [`MonteCarloError::Locked`] when another process holds it; I/O errors.
pub(crate) fn lock_folder(out: &Path) -> Result<std::fs::File, MonteCarloError> {
    let path = out.join(".lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(MonteCarloError::io(&path))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(MonteCarloError::Locked {
            path: out.to_owned(),
        }),
        Err(std::fs::TryLockError::Error(e)) => Err(MonteCarloError::Io { path, source: e }),
    }
}

fn load_base(spec: &SweepSpec, spec_dir: Option<&Path>) -> Result<Scenario, MonteCarloError> {
    let scenario = |e: closed_loop::SetupError| MonteCarloError::Scenario(e.to_string());
    let base = match &spec.scenario {
        BaseScenario::Paper => Scenario::paper().map_err(scenario)?,
        BaseScenario::File(p) => {
            let path = match spec_dir {
                Some(d) if p.is_relative() => d.join(p),
                _ => p.clone(),
            };
            Scenario::from_file(&path).map_err(scenario)?
        }
    };
    let overridden = spec.actuators.is_some()
        || spec.sensors.is_some()
        || spec.estimator.is_some()
        || spec.robust.is_some()
        || spec.timing.is_some();
    let base = if overridden {
        base.with_spec(|s| {
            if let Some(a) = &spec.actuators {
                s.actuators = Some(a.clone());
            }
            if let Some(sensors) = &spec.sensors {
                s.noise = None;
                s.sensors = Some(sensors.clone());
            }
            if let Some(e) = &spec.estimator {
                s.estimator = Some(e.clone());
            }
            if let Some(r) = spec.robust {
                s.controller.robust = r;
            }
            if let Some(t) = &spec.timing {
                s.timing = t.clone();
            }
        })
        .map_err(|e| match e {
            // A value the spec's overrides wrote: named in the spec's file.
            closed_loop::SetupError::Invalid { field, problem, .. } => {
                MonteCarloError::InvalidSpec {
                    origin: spec.origin().into(),
                    field,
                    message: problem,
                }
            }
            other => scenario(other),
        })?
    } else {
        base
    };
    let u = &spec.uncertainty;
    if base.actuation().is_none() && (u.thrust_limits.is_some() || u.thruster_lag.is_some()) {
        return Err(MonteCarloError::InvalidSpec {
            origin: spec.origin().into(),
            field: "uncertainty".into(),
            message: "`thrust_limits` and `thruster_lag` need thruster-limited runs: set `actuators` (in the sweep spec or the base scenario)".into(),
        });
    }
    if let Some(d) = &u.input_delay {
        let (_, hi) = d.bounds();
        let h = base.spec().controller.period;
        let most = closed_loop::MAX_INPUT_DELAY_PERIODS * h - base.spec().timing.jitter;
        if hi > most + 1e-12 {
            return Err(MonteCarloError::InvalidSpec {
                origin: spec.origin().into(),
                field: "uncertainty.input_delay".into(),
                message: format!(
                    "the bound hi = {hi} s with the jitter {} s exceeds {} periods of h = {h} s",
                    base.spec().timing.jitter,
                    closed_loop::MAX_INPUT_DELAY_PERIODS
                ),
            });
        }
    }
    Ok(base)
}

/// The folder's checkpoint: a fresh one (the manifest written) for a new sweep, the saved one for
/// the same sweep resumed; a folder of another sweep is refused, saying what differs.
fn open_checkpoint(
    out: &Path,
    manifest: &Manifest,
    steps: usize,
    period: f64,
) -> Result<Checkpoint, MonteCarloError> {
    let manifest_path = out.join("manifest.json");
    let ckpt_path = out.join("checkpoint.json");
    let mut checkpoint = Checkpoint {
        rows: 0,
        envelope: Envelope::new(steps, period),
    };
    if manifest_path.exists() {
        let old: Manifest = read_json(&manifest_path)?;
        if old != *manifest {
            return Err(MonteCarloError::ForeignSweep {
                path: out.to_path_buf(),
                what: format!(
                    "{}; use another output folder or delete it",
                    old.differences(manifest)
                ),
            });
        }
        if ckpt_path.exists() {
            let old = Checkpoint::read(&ckpt_path)?;
            if (old.envelope.steps, old.envelope.period) != (steps, period) {
                return Err(MonteCarloError::Malformed {
                    path: ckpt_path,
                    message: format!(
                        "its envelope has {} samples of {} s, the sweep {steps} of {} s",
                        old.envelope.steps, old.envelope.period, period
                    ),
                });
            }
            checkpoint = old;
        }
    } else {
        write_file(
            &manifest_path,
            to_json("the manifest", manifest, true)?.as_bytes(),
        )?;
    }
    Ok(checkpoint)
}

/// `runs.csv` rewritten with its header and exactly the `rows_done` complete rows the checkpoint
/// counts (a torn tail dropped), each checked to be the run it should be.
fn keep_complete_rows(
    csv_path: &Path,
    spec: &SweepSpec,
    rows_done: usize,
    indices: &[u64],
) -> Result<(), MonteCarloError> {
    // runs.csv: the header and exactly `checkpoint.rows` complete rows (drop a torn tail), each
    // the run the checkpoint says it is.
    let header = csv_header(spec);
    let mut kept = vec![header.clone()];
    if rows_done > 0 {
        let (old_header, rows) = read_rows(csv_path, rows_done)?;
        let malformed = |message: String| MonteCarloError::Malformed {
            path: csv_path.to_path_buf(),
            message,
        };
        if old_header != header {
            return Err(malformed(format!(
                "its header {old_header:?} is not this sweep's {header:?}"
            )));
        }
        for (row, expected) in rows.iter().zip(indices) {
            if row.first().map(String::as_str) != Some(expected.to_string().as_str()) {
                return Err(malformed(format!(
                    "expected the row of run {expected}, found {:?}: the file was edited",
                    row.first()
                )));
            }
        }
        kept.extend(rows);
    }
    write_file(csv_path, &csv_text(&kept)?)
}

/// The most worker threads a sweep starts.
pub use closed_loop::ensemble::MAX_THREADS;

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
    sweep_observed(spec, seed, runs, spec_dir, options, &mut Unobserved)
}

/// [`sweep`], telling `observer` of each run and chunk, and handing it the complete sweep (its
/// figures, [`SweepObserver::finished`]).
///
/// # Errors
/// As [`sweep`].
pub fn sweep_observed(
    spec: &SweepSpec,
    seed: u64,
    runs: usize,
    spec_dir: Option<&Path>,
    options: &SweepOptions,
    observer: &mut dyn SweepObserver,
) -> Result<SweepReport, MonteCarloError> {
    let started = std::time::Instant::now();
    // Everything is checked before anything is created.
    let base = check_sweep(spec, runs, spec_dir, options)?;
    // The worker pool before the folder: a pool that cannot start leaves nothing behind.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|e| MonteCarloError::InvalidOptions(format!("thread pool: {e}")))?;
    let (k, n) = options.shard;
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(MonteCarloError::io(out))?;
    let _lock = lock_folder(out)?;
    let manifest = Manifest {
        spec: spec.to_ron()?,
        runs,
        seed,
        shard: k,
        shards: n,
        inputs: base.inputs().to_vec(),
    };
    let steps = base.steps();
    let mut checkpoint = open_checkpoint(out, &manifest, steps, base.spec().controller.period)?;
    let indices: Vec<u64> = (k..runs).step_by(n).map(|i| i as u64).collect();
    let csv_path = out.join("runs.csv");
    keep_complete_rows(&csv_path, spec, checkpoint.rows, &indices)?;
    let resumed = checkpoint.rows.min(indices.len());
    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&csv_path)
        .map_err(MonteCarloError::io(&csv_path))?;
    let mut done = 0;
    for chunk in indices[resumed..].chunks(spec.chunk) {
        let watcher: &dyn SweepObserver = observer;
        let run_started = |i: u64| watcher.run_started(i);
        let results: Vec<(RunRow, Vec<f64>)> = pool.install(|| {
            use rayon::prelude::*;
            chunk
                .par_iter()
                .map(|&i| run_one(&base, spec, seed, i, steps, &run_started))
                .collect()
        });
        append_chunk(out, &mut file, &mut checkpoint, &results)?;
        done += results.len();
        if observer
            .chunk_done(resumed + done, indices.len())
            .is_break()
            && resumed + done < indices.len()
        {
            let seconds = started.elapsed().as_secs_f64();
            return Ok(SweepReport {
                runs_done: done,
                runs_resumed: resumed,
                seconds,
                run_seconds: seconds,
                complete: false,
            });
        }
    }
    let run_seconds = started.elapsed().as_secs_f64();
    if n == 1 {
        finalize_observed(out, spec, observer)?;
    }
    Ok(SweepReport {
        runs_done: done,
        runs_resumed: resumed,
        seconds: started.elapsed().as_secs_f64(),
        run_seconds,
        complete: true,
    })
}

/// The checks of a sweep before anything is created: the spec, the run count, the shard, the
/// base scenario (loaded), the plant integrator, the envelope's length, the thread count.
fn check_sweep(
    spec: &SweepSpec,
    runs: usize,
    spec_dir: Option<&Path>,
    options: &SweepOptions,
) -> Result<Scenario, MonteCarloError> {
    spec.validate(spec.origin())?;
    // Library words, not command-line flags: Python and Rust callers see these too.
    check_runs(runs).map_err(|m| MonteCarloError::InvalidOptions(format!("runs {m}")))?;
    let (k, n) = options.shard;
    if n == 0 || k >= n {
        return Err(MonteCarloError::InvalidOptions(format!(
            "shard K/N needs 0 ≤ K < N, got {k}/{n}"
        )));
    }
    let base = load_base(spec, spec_dir)?;
    spec.plant
        .validate(base.spec().controller.period)
        .map_err(|message| MonteCarloError::InvalidSpec {
            origin: spec.origin().into(),
            field: "plant".into(),
            message: message.to_string(),
        })?;
    let steps = base.steps();
    if steps > MAX_ENVELOPE_STEPS {
        return Err(MonteCarloError::Scenario(format!(
            "the base scenario has {steps} periods; the sweep's ‖η̃‖(t) envelope supports at most {MAX_ENVELOPE_STEPS}"
        )));
    }
    if options.threads > MAX_THREADS {
        return Err(MonteCarloError::InvalidOptions(format!(
            "threads: {} is more than {MAX_THREADS}",
            options.threads
        )));
    }
    Ok(base)
}

/// One chunk's results into the folder: its rows appended to `runs.csv` (synced), then the
/// checkpoint with the envelope updated — written atomically, after the rows it counts.
fn append_chunk(
    out: &Path,
    file: &mut std::fs::File,
    checkpoint: &mut Checkpoint,
    results: &[(RunRow, Vec<f64>)],
) -> Result<(), MonteCarloError> {
    for (_, errs) in results {
        for (kk, e) in errs.iter().enumerate() {
            checkpoint.envelope.add(kk, *e);
        }
    }
    let records: Vec<Vec<String>> = results.iter().map(|(row, _)| row.record()).collect();
    let text = csv_text(&records)?;
    let csv_path = out.join("runs.csv");
    file.write_all(&text)
        .and_then(|()| file.sync_data())
        .map_err(MonteCarloError::io(&csv_path))?;
    checkpoint.rows += results.len();
    write_file(
        &out.join("checkpoint.json"),
        to_json("the checkpoint", &*checkpoint, false)?.as_bytes(),
    )
}
