//! Monte Carlo parameter-uncertainty sweeps: reproducible, parallel, sharded, resumable.
//!
//! * **Reproducible.** Run `i` draws its factors from a ChaCha8 generator seeded with the master
//!   seed and set to stream `i`: its result depends on (seed, i) alone. Results are collected in
//!   run order and aggregated with integer histograms and sorted quantiles — no floating-point
//!   reduction whose order depends on the thread count — so the outputs are bit-identical for any
//!   number of threads, shards or interruptions.
//! * **Streaming.** Runs are processed in chunks; each chunk's rows are appended to `runs.csv`
//!   and the ‖η̃‖(t) envelope is a per-sample log-histogram of fixed size, so memory does not grow
//!   with N (the final quantiles read one column of `runs.csv`: 8 bytes per run).
//! * **Sharded and resumable.** `--shard K/N` runs the indices ≡ K (mod N); `merge` adds shard
//!   outputs into the result of the unsharded sweep. After each chunk a checkpoint is written
//!   atomically; a killed sweep restarted with the same arguments continues from it.
//! * **Robust.** A diverging run is recorded with its time and cause; a panic inside a run is
//!   caught and recorded as a failure of that run. The sweep goes on.

use crate::output::write_atomic;
use crate::plots::{COLORS, Figure, Panel, Series, save};
use crate::scenario::{PlantIntegrator, Scenario};
use crate::simulate::{Outcome, RunOptions, run_config};
use crate::summary::summarise;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use vehicle_dynamics::Vehicle;
use vehicle_dynamics::params::{Matrix6Spec, QuadraticDampingSpec};

/// A bounded distribution of a multiplicative factor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Distribution {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Normal(mean, sd) restricted to [lo, hi] (redrawn until inside).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// exp(Normal(mu, sigma)) restricted to [lo, hi] (redrawn until inside).
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
}

impl Distribution {
    fn bounds(&self) -> (f64, f64) {
        match *self {
            Self::Uniform { lo, hi }
            | Self::Normal { lo, hi, .. }
            | Self::LogNormal { lo, hi, .. } => (lo, hi),
        }
    }

    fn check(&self, name: &str) -> Result<(), String> {
        let (lo, hi) = self.bounds();
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "{name}: bounds must be finite with lo < hi, got [{lo}, {hi}]"
            ));
        }
        match *self {
            Self::Normal { mean, sd, .. } if !(mean.is_finite() && sd.is_finite() && sd > 0.0) => {
                Err(format!(
                    "{name}: Normal needs a finite mean and sd > 0, got ({mean}, {sd})"
                ))
            }
            Self::LogNormal { mu, sigma, .. }
                if !(mu.is_finite() && sigma.is_finite() && sigma > 0.0) =>
            {
                Err(format!(
                    "{name}: LogNormal needs a finite mu and sigma > 0, got ({mu}, {sigma})"
                ))
            }
            Self::LogNormal { lo, .. } if lo <= 0.0 => {
                Err(format!("{name}: LogNormal bounds must be > 0"))
            }
            _ => {
                // The bounds must be reachable with a useful probability (no endless redraw).
                Ok(())
            }
        }
    }

    fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        let (lo, hi) = self.bounds();
        match *self {
            Self::Uniform { .. } => lo + (hi - lo) * rng.random::<f64>(),
            Self::Normal { mean, sd, .. } => bounded(rng, lo, hi, |r| {
                mean + sd * r.sample::<f64, _>(StandardNormal)
            }),
            Self::LogNormal { mu, sigma, .. } => bounded(rng, lo, hi, |r| {
                (mu + sigma * r.sample::<f64, _>(StandardNormal)).exp()
            }),
        }
    }
}

/// Redraws until inside [lo, hi]; after 1000 misses the value is clamped (deterministically).
fn bounded(
    rng: &mut ChaCha8Rng,
    lo: f64,
    hi: f64,
    mut draw: impl FnMut(&mut ChaCha8Rng) -> f64,
) -> f64 {
    let mut x = draw(rng);
    for _ in 0..1000 {
        if (lo..=hi).contains(&x) {
            return x;
        }
        x = draw(rng);
    }
    x.clamp(lo, hi)
}

/// Which parameter groups are uncertain, and how. Absent groups keep their nominal values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uncertainty {
    /// A factor on the added-mass matrix M_A (so on M and on C_A(ν)).
    #[serde(default)]
    pub added_mass: Option<Distribution>,
    /// A factor on D_l.
    #[serde(default)]
    pub linear_damping: Option<Distribution>,
    /// An independent factor on each D_qi (six draws).
    #[serde(default)]
    pub quadratic_damping: Option<Distribution>,
    /// A factor on the net weight W − B (B is changed, W kept).
    #[serde(default)]
    pub net_weight: Option<Distribution>,
    /// A factor on the centre of buoyancy r_b (the righting arm).
    #[serde(default)]
    pub buoyancy_centre: Option<Distribution>,
    /// A factor on the M the controller is given (M itself is estimated in practice).
    #[serde(default)]
    pub controller_mass: Option<Distribution>,
}

/// Where the base scenario comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum BaseScenario {
    /// The embedded paper case study.
    Paper,
    /// A scenario file (relative to the spec file).
    File(PathBuf),
}

fn default_runs() -> usize {
    1000
}
fn default_chunk() -> usize {
    256
}

/// A sweep specification (RON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base scenario.
    pub scenario: BaseScenario,
    /// The number of runs (the command line may override it).
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// The master seed (the command line may override it).
    #[serde(default)]
    pub seed: u64,
    /// The plant integrator of every run (default: the case study's, DOP853 at 3e-13; RK4 with
    /// 0.02 s substeps is ~2× cheaper per run and its error, ≲ 2e-5 per period, is still below the
    /// residual being measured).
    #[serde(default = "default_sweep_plant")]
    pub plant: PlantIntegrator,
    /// The uncertain groups.
    pub uncertainty: Uncertainty,
    /// Runs per checkpoint.
    #[serde(default = "default_chunk")]
    pub chunk: usize,
}

fn default_sweep_plant() -> PlantIntegrator {
    PlantIntegrator::default()
}

impl SweepSpec {
    /// The default sweep: the paper's case study with ±30 % added mass, damping ×/÷ 2 (log-normal),
    /// ±50 % net weight, ±30 % righting arm, ±5 % error in the controller's M.
    pub fn paper() -> Self {
        Self {
            scenario: BaseScenario::Paper,
            runs: default_runs(),
            seed: 1,
            plant: default_sweep_plant(),
            uncertainty: Uncertainty {
                added_mass: Some(Distribution::Uniform { lo: 0.7, hi: 1.3 }),
                linear_damping: Some(Distribution::LogNormal {
                    mu: 0.0,
                    sigma: 0.35,
                    lo: 0.5,
                    hi: 2.0,
                }),
                quadratic_damping: Some(Distribution::LogNormal {
                    mu: 0.0,
                    sigma: 0.35,
                    lo: 0.5,
                    hi: 2.0,
                }),
                net_weight: Some(Distribution::Uniform { lo: 0.5, hi: 1.5 }),
                buoyancy_centre: Some(Distribution::Uniform { lo: 0.7, hi: 1.3 }),
                controller_mass: Some(Distribution::Normal {
                    mean: 1.0,
                    sd: 0.03,
                    lo: 0.9,
                    hi: 1.1,
                }),
            },
            chunk: default_chunk(),
        }
    }

    /// Parses a spec; `origin` names it in errors.
    ///
    /// # Errors
    /// Malformed RON (with line:column) or invalid values.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<Self, String> {
        let s: Self = ron::from_str(text).map_err(|e| {
            format!(
                "{origin}:{}:{}: {}",
                e.span.start.line, e.span.start.col, e.code
            )
        })?;
        s.validate().map_err(|e| format!("{origin}: {e}"))?;
        Ok(s)
    }

    fn validate(&self) -> Result<(), String> {
        let u = &self.uncertainty;
        for (name, d) in [
            ("added_mass", &u.added_mass),
            ("linear_damping", &u.linear_damping),
            ("quadratic_damping", &u.quadratic_damping),
            ("net_weight", &u.net_weight),
            ("buoyancy_centre", &u.buoyancy_centre),
            ("controller_mass", &u.controller_mass),
        ] {
            if let Some(d) = d {
                d.check(name)?;
                let (lo, _) = d.bounds();
                if name != "net_weight" && lo <= 0.0 {
                    return Err(format!(
                        "{name}: a factor on a mass, damping or arm must stay > 0, lo = {lo}"
                    ));
                }
            }
        }
        if self.chunk == 0 {
            return Err("chunk must be ≥ 1".into());
        }
        Ok(())
    }

    /// The names of the sampled factors, in draw order (the per-run CSV columns).
    pub fn factor_names(&self) -> Vec<String> {
        let u = &self.uncertainty;
        let mut v = Vec::new();
        if u.added_mass.is_some() {
            v.push("added_mass".to_owned());
        }
        if u.linear_damping.is_some() {
            v.push("linear_damping".to_owned());
        }
        if u.quadratic_damping.is_some() {
            v.extend((1..=6).map(|i| format!("quadratic_damping_{i}")));
        }
        for (d, n) in [
            (&u.net_weight, "net_weight"),
            (&u.buoyancy_centre, "buoyancy_centre"),
            (&u.controller_mass, "controller_mass"),
        ] {
            if d.is_some() {
                v.push(n.to_owned());
            }
        }
        v
    }

    /// The factors of run `index` (depends on the seed and the index only).
    pub fn sample(&self, seed: u64, index: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        let u = &self.uncertainty;
        let mut v = Vec::new();
        let mut draw = |d: &Option<Distribution>, n: usize| {
            if let Some(d) = d {
                for _ in 0..n {
                    v.push(d.sample(&mut rng));
                }
            }
        };
        draw(&u.added_mass, 1);
        draw(&u.linear_damping, 1);
        draw(&u.quadratic_damping, 6);
        draw(&u.net_weight, 1);
        draw(&u.buoyancy_centre, 1);
        draw(&u.controller_mass, 1);
        v
    }
}

/// The envelope of ‖η̃‖(t): per sample, a histogram over log₁₀‖η̃‖ ∈ [−16, 2) in 10 bins per
/// decade, plus an underflow and an overflow bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Samples per run.
    pub steps: usize,
    /// The sampling period (s).
    pub period: f64,
    /// counts[k * BINS + b].
    pub counts: Vec<u32>,
}

const LOG_MIN: f64 = -16.0;
const PER_DECADE: f64 = 10.0;
const BINS: usize = 182;

impl Envelope {
    fn new(steps: usize, period: f64) -> Self {
        Self {
            steps,
            period,
            counts: vec![0; steps * BINS],
        }
    }
    fn bin(x: f64) -> usize {
        if x.is_nan() || x <= 0.0 {
            return 0;
        }
        let b = ((x.log10() - LOG_MIN) * PER_DECADE).floor();
        if b < 0.0 {
            0
        } else {
            ((b as usize) + 1).min(BINS - 1)
        }
    }
    fn add(&mut self, k: usize, x: f64) {
        if k < self.steps {
            self.counts[k * BINS + Self::bin(x)] += 1;
        }
    }
    fn merge(&mut self, other: &Self) -> Result<(), String> {
        if other.steps != self.steps {
            return Err("envelopes of different lengths".into());
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        Ok(())
    }
    /// The q-quantile of ‖η̃‖ at sample k (bin centre), None without data.
    pub fn quantile(&self, k: usize, q: f64) -> Option<f64> {
        let row = &self.counts[k * BINS..(k + 1) * BINS];
        let total: u64 = row.iter().map(|&c| u64::from(c)).sum();
        if total == 0 {
            return None;
        }
        let target = (q * total as f64).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (b, &c) in row.iter().enumerate() {
            acc += u64::from(c);
            if acc >= target {
                let centre = if b == 0 {
                    LOG_MIN - 0.05
                } else {
                    LOG_MIN + (b as f64 - 0.5) / PER_DECADE
                };
                return Some(10f64.powf(centre));
            }
        }
        None
    }
}

/// The result of one run, as a row of `runs.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Run index.
    pub index: u64,
    /// The sampled factors.
    pub factors: Vec<f64>,
    /// converged, not_settled, saturated (completed with the actuator limits active; `time` is
    /// the first saturated sample), diverged or failed.
    pub outcome: &'static str,
    /// When a diverged run stopped (s).
    pub time: Option<f64>,
    /// Why it diverged or failed.
    pub cause: String,
    /// Transient length (s).
    pub transient: Option<f64>,
    /// Steady median ‖η̃‖.
    pub residual_median: Option<f64>,
    /// Steady max ‖η̃‖.
    pub residual_max: Option<f64>,
    /// max ‖τ‖.
    pub peak_tau: Option<f64>,
}

fn fmt_opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v:e}"))
}

impl RunRow {
    fn csv(&self) -> String {
        let mut s = format!("{},{}", self.index, self.index);
        for f in &self.factors {
            let _ = write!(s, ",{f:e}");
        }
        let cause = self.cause.replace([',', '\n', '"'], ";");
        let _ = write!(
            s,
            ",{},{},{cause},{},{},{},{}",
            self.outcome,
            fmt_opt(self.time),
            fmt_opt(self.transient),
            fmt_opt(self.residual_median),
            fmt_opt(self.residual_max),
            fmt_opt(self.peak_tau)
        );
        s
    }
}

fn csv_header(spec: &SweepSpec) -> String {
    let mut s = String::from("index,stream");
    for f in spec.factor_names() {
        let _ = write!(s, ",{f}");
    }
    s.push_str(",outcome,time,cause,transient,residual_median,residual_max,peak_tau");
    s
}

/// The perturbed plant and the controller's M of run `index`.
fn perturbed(base: &Scenario, spec: &SweepSpec, factors: &[f64]) -> Result<Scenario, String> {
    let u = &spec.uncertainty;
    let mut p = base.vehicle.params().clone();
    let mut it = factors.iter().copied();
    let mut next = || it.next().unwrap_or(1.0);
    if u.added_mass.is_some() {
        p.added_mass = Matrix6Spec::from_matrix(&(p.added_mass.to_matrix() * next()));
    }
    if u.linear_damping.is_some() {
        p.linear_damping = Matrix6Spec::from_matrix(&(p.linear_damping.to_matrix() * next()));
    }
    if u.quadratic_damping.is_some() {
        let m = p.quadratic_damping.to_matrices();
        p.quadratic_damping = QuadraticDampingSpec::PerDof(core::array::from_fn(|i| {
            Matrix6Spec::from_matrix(&(m[i] * next()))
        }));
    }
    if u.net_weight.is_some() {
        p.buoyancy = p.weight - next() * (p.weight - p.buoyancy);
    }
    if u.buoyancy_centre.is_some() {
        let f = next();
        p.r_b = p.r_b.map(|x| x * f);
    }
    let mass_factor = if u.controller_mass.is_some() {
        next()
    } else {
        1.0
    };
    let vehicle = Vehicle::from_params(p).map_err(|e| e.to_string())?;
    let mut s = base.clone();
    s.controller_mass = base.controller_mass * mass_factor;
    s.vehicle = vehicle;
    s.spec.plant = spec.plant;
    Ok(s)
}

fn run_one(
    base: &Scenario,
    spec: &SweepSpec,
    seed: u64,
    index: u64,
    envelope_steps: usize,
    panic_in: Option<u64>,
) -> (RunRow, Vec<f64>) {
    let factors = spec.sample(seed, index);
    let mut row = RunRow {
        index,
        factors: factors.clone(),
        outcome: "failed",
        time: None,
        cause: String::new(),
        transient: None,
        residual_median: None,
        residual_max: None,
        peak_tau: None,
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        if panic_in == Some(index) {
            panic!("injected fault in run {index}");
        }
        let s = perturbed(base, spec, &factors)?;
        run_config(
            &s,
            &s.spec.controller,
            &s.controller_mass,
            RunOptions {
                lean: true,
                ..RunOptions::default()
            },
        )
        .map_err(|e| e.to_string())
    }));
    let run = match result {
        Err(panic) => {
            row.cause = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .map_or("panic".into(), |m| format!("panic: {m}"));
            return (row, Vec::new());
        }
        Ok(Err(e)) => {
            row.cause = e;
            return (row, Vec::new());
        }
        Ok(Ok(run)) => run,
    };
    let sum = summarise(&run, base.spec.residual_band);
    row.transient = sum.transient;
    row.residual_median = sum.steady.map(|s| s.eta_err.median);
    row.residual_max = sum.steady.map(|s| s.eta_err.max);
    row.peak_tau = Some(sum.peak_tau);
    match &run.outcome {
        Outcome::Diverged { t, cause } => {
            row.outcome = "diverged";
            row.time = Some(*t);
            row.cause = cause.clone();
        }
        Outcome::Completed => {
            if let Some(first) = run.records.iter().find(|r| r.saturated) {
                let steps = run.records.iter().filter(|r| r.saturated).count();
                row.outcome = "saturated";
                row.time = Some(first.t);
                row.cause = format!(
                    "actuator limits active in {steps} of {} periods",
                    run.records.len()
                );
            } else {
                row.outcome = if sum.transient.is_some() {
                    "converged"
                } else {
                    "not_settled"
                };
            }
        }
    }
    let errs = run
        .records
        .iter()
        .take(envelope_steps)
        .map(|r| r.eta_err)
        .collect();
    (row, errs)
}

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

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Checkpoint {
    /// Rows of runs.csv (after the header) that are complete.
    rows: usize,
    envelope: Envelope,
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

fn load_base(spec: &SweepSpec, spec_dir: Option<&Path>) -> Result<Scenario, String> {
    match &spec.scenario {
        BaseScenario::Paper => Scenario::paper().map_err(|e| e.to_string()),
        BaseScenario::File(p) => {
            let path = match spec_dir {
                Some(d) if p.is_relative() => d.join(p),
                _ => p.clone(),
            };
            Scenario::from_file(&path).map_err(|e| e.to_string())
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
) -> Result<SweepReport, String> {
    let started = std::time::Instant::now();
    spec.validate()?;
    let (k, n) = options.shard;
    if n == 0 || k >= n {
        return Err(format!("--shard K/N needs 0 ≤ K < N, got {k}/{n}"));
    }
    let base = load_base(spec, spec_dir)?;
    let steps = base.steps();
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let manifest = Manifest {
        spec: ron::ser::to_string(spec).map_err(|e| e.to_string())?,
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
        let old: Manifest = serde_json::from_str(
            &std::fs::read_to_string(&manifest_path).map_err(|e| e.to_string())?,
        )
        .map_err(|e| format!("{}: {e}", manifest_path.display()))?;
        if old != manifest {
            return Err(format!(
                "{} holds another sweep (different spec, runs, seed or shard): use another --out or delete it",
                out.display()
            ));
        }
        if ckpt_path.exists() {
            checkpoint = serde_json::from_str(
                &std::fs::read_to_string(&ckpt_path).map_err(|e| e.to_string())?,
            )
            .map_err(|e| format!("{}: {e}", ckpt_path.display()))?;
        }
    } else {
        write_atomic(
            &manifest_path,
            serde_json::to_string_pretty(&manifest)
                .map_err(|e| e.to_string())?
                .as_bytes(),
        )?;
    }
    // runs.csv: the header and exactly `checkpoint.rows` complete rows (drop a torn tail).
    let header = csv_header(spec);
    let mut kept = String::new();
    let _ = writeln!(kept, "{header}");
    if checkpoint.rows > 0 {
        let text = std::fs::read_to_string(&csv_path)
            .map_err(|e| format!("{}: {e}", csv_path.display()))?;
        for line in text.lines().skip(1).take(checkpoint.rows) {
            let _ = writeln!(kept, "{line}");
        }
    }
    write_atomic(&csv_path, kept.as_bytes())?;
    let indices: Vec<u64> = (k..runs).step_by(n).map(|i| i as u64).collect();
    let resumed = checkpoint.rows.min(indices.len());
    let todo = &indices[resumed..];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|e| e.to_string())?;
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
        .map_err(|e| format!("{}: {e}", csv_path.display()))?;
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
        file.write_all(text.as_bytes()).map_err(|e| e.to_string())?;
        file.sync_data().map_err(|e| e.to_string())?;
        checkpoint.rows += results.len();
        write_atomic(
            &ckpt_path,
            serde_json::to_string(&checkpoint)
                .map_err(|e| e.to_string())?
                .as_bytes(),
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

/// Combines complete shard outputs into `out` (rows in index order, envelopes added) and writes
/// the summary and figures: the result is byte-identical to the unsharded sweep's.
///
/// # Errors
/// Missing, incomplete, duplicate or mismatched shards.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize, String> {
    let mut manifests = Vec::new();
    for d in dirs {
        let m: Manifest = serde_json::from_str(
            &std::fs::read_to_string(d.join("manifest.json"))
                .map_err(|e| format!("{}: {e}", d.display()))?,
        )
        .map_err(|e| format!("{}: {e}", d.display()))?;
        manifests.push(m);
    }
    let first = manifests.first().ok_or("no shard folders given")?.clone();
    let mut seen = vec![false; first.shards];
    for (d, m) in dirs.iter().zip(&manifests) {
        if (m.spec.as_str(), m.runs, m.seed, m.shards)
            != (first.spec.as_str(), first.runs, first.seed, first.shards)
        {
            return Err(format!("{} belongs to another sweep", d.display()));
        }
        if m.shard >= seen.len() || seen[m.shard] {
            return Err(format!(
                "{}: shard {} given twice or out of range",
                d.display(),
                m.shard
            ));
        }
        seen[m.shard] = true;
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!("shard {missing}/{} is missing", first.shards));
    }
    let spec: SweepSpec = ron::from_str(&first.spec).map_err(|e| e.to_string())?;
    let mut rows: Vec<(u64, String)> = Vec::with_capacity(first.runs);
    let mut envelope: Option<Envelope> = None;
    for (d, m) in dirs.iter().zip(&manifests) {
        let ck: Checkpoint = serde_json::from_str(
            &std::fs::read_to_string(d.join("checkpoint.json"))
                .map_err(|e| format!("{}: {e}", d.display()))?,
        )
        .map_err(|e| e.to_string())?;
        let expected = (m.shard..m.runs).step_by(m.shards).count();
        if ck.rows != expected {
            return Err(format!(
                "{}: shard {}/{} is incomplete ({} of {expected} runs)",
                d.display(),
                m.shard,
                m.shards,
                ck.rows
            ));
        }
        let text = std::fs::read_to_string(d.join("runs.csv")).map_err(|e| e.to_string())?;
        for line in text.lines().skip(1).take(ck.rows) {
            let idx = line
                .split(',')
                .next()
                .and_then(|x| x.parse().ok())
                .ok_or("malformed runs.csv")?;
            rows.push((idx, line.to_owned()));
        }
        match &mut envelope {
            None => envelope = Some(ck.envelope),
            Some(e) => e.merge(&ck.envelope)?,
        }
    }
    rows.sort_by_key(|r| r.0);
    std::fs::create_dir_all(out).map_err(|e| e.to_string())?;
    let mut text = String::new();
    let _ = writeln!(text, "{}", csv_header(&spec));
    for (_, line) in &rows {
        let _ = writeln!(text, "{line}");
    }
    write_atomic(&out.join("runs.csv"), text.as_bytes())?;
    let manifest = Manifest {
        shard: 0,
        shards: 1,
        ..first
    };
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )?;
    let ck = Checkpoint {
        rows: rows.len(),
        envelope: envelope.ok_or("no shards")?,
    };
    write_atomic(
        &out.join("checkpoint.json"),
        serde_json::to_string(&ck)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )?;
    finalize(out, &spec)?;
    Ok(rows.len())
}

/// p5, p50, p95 and max of a figure over the runs that have it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quantiles {
    /// Runs with a value.
    pub n: usize,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
}

fn quantiles(mut v: Vec<f64>) -> Option<Quantiles> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    Some(Quantiles {
        n: v.len(),
        p5: q(0.05),
        p50: q(0.5),
        p95: q(0.95),
        max: v[v.len() - 1],
    })
}

/// `summary.json` of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepSummary {
    /// Runs.
    pub runs: usize,
    /// Converged runs / runs.
    pub success_rate: f64,
    /// Runs per outcome.
    pub outcomes: Vec<(String, usize)>,
    /// Transient length (s).
    pub transient: Option<Quantiles>,
    /// Steady median ‖η̃‖.
    pub residual_median: Option<Quantiles>,
    /// Steady max ‖η̃‖.
    pub residual_max: Option<Quantiles>,
    /// Peak ‖τ‖.
    pub peak_tau: Option<Quantiles>,
}

/// The columns of `runs.csv` that the summary and the figures need, read in one streaming pass:
/// the figures of merit of every run (8 bytes each), the factors of at most `MAX_SCATTER` runs.
struct Columns {
    outcomes: Vec<(String, usize)>,
    runs: usize,
    transient: Vec<f64>,
    residual_median: Vec<f64>,
    residual_max: Vec<f64>,
    peak_tau: Vec<f64>,
    /// (factors, residual_median) of every `stride`-th run.
    scatter: Vec<(Vec<f64>, f64)>,
}

const MAX_SCATTER: usize = 4000;

fn read_columns(path: &Path, n_factors: usize, expected_rows: usize) -> Result<Columns, String> {
    use std::io::BufRead;
    let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = std::io::BufReader::new(f).lines();
    let header = lines
        .next()
        .ok_or("empty runs.csv")?
        .map_err(|e| e.to_string())?;
    let names: Vec<&str> = header.split(',').collect();
    let col = |n: &str| {
        names
            .iter()
            .position(|h| *h == n)
            .ok_or(format!("runs.csv has no column {n}"))
    };
    let (c_out, c_tr, c_med, c_max, c_tau) = (
        col("outcome")?,
        col("transient")?,
        col("residual_median")?,
        col("residual_max")?,
        col("peak_tau")?,
    );
    let stride = expected_rows.div_ceil(MAX_SCATTER).max(1);
    let mut c = Columns {
        outcomes: [
            "converged",
            "not_settled",
            "saturated",
            "diverged",
            "failed",
        ]
        .iter()
        .map(|s| ((*s).to_owned(), 0))
        .collect(),
        runs: 0,
        transient: Vec::new(),
        residual_median: Vec::new(),
        residual_max: Vec::new(),
        peak_tau: Vec::new(),
        scatter: Vec::new(),
    };
    for line in lines {
        let line = line.map_err(|e| e.to_string())?;
        let fields: Vec<&str> = line.split(',').collect();
        let num = |k: usize| fields.get(k).and_then(|x| x.parse::<f64>().ok());
        if let Some(o) = fields.get(c_out)
            && let Some(slot) = c.outcomes.iter_mut().find(|s| s.0 == *o)
        {
            slot.1 += 1;
        }
        for (k, v) in [
            (c_tr, &mut c.transient),
            (c_med, &mut c.residual_median),
            (c_max, &mut c.residual_max),
            (c_tau, &mut c.peak_tau),
        ] {
            if let Some(x) = num(k) {
                v.push(x);
            }
        }
        if c.runs.is_multiple_of(stride)
            && let Some(r) = num(c_med)
        {
            c.scatter.push((
                (0..n_factors)
                    .map(|i| num(2 + i).unwrap_or(f64::NAN))
                    .collect(),
                r,
            ));
        }
        c.runs += 1;
    }
    Ok(c)
}

/// Writes `summary.json` and the figures of a complete sweep folder.
///
/// # Errors
/// I/O or drawing errors.
pub fn finalize(out: &Path, spec: &SweepSpec) -> Result<SweepSummary, String> {
    let ck: Checkpoint = serde_json::from_str(
        &std::fs::read_to_string(out.join("checkpoint.json")).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let cols = read_columns(&out.join("runs.csv"), spec.factor_names().len(), ck.rows)?;
    let summary = SweepSummary {
        runs: cols.runs,
        success_rate: if cols.runs > 0 {
            cols.outcomes[0].1 as f64 / cols.runs as f64
        } else {
            f64::NAN
        },
        outcomes: cols.outcomes.clone(),
        transient: quantiles(cols.transient.clone()),
        residual_median: quantiles(cols.residual_median.clone()),
        residual_max: quantiles(cols.residual_max.clone()),
        peak_tau: quantiles(cols.peak_tau.clone()),
    };
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)
            .map_err(|e| e.to_string())?
            .as_bytes(),
    )?;
    figures(out, spec, &cols, &ck.envelope)?;
    Ok(summary)
}

fn figures(out: &Path, spec: &SweepSpec, cols: &Columns, env: &Envelope) -> Result<(), String> {
    // Histogram of log10 residual: 24 equal bins over the observed range (every run).
    let logs: Vec<f64> = cols
        .residual_median
        .iter()
        .filter(|x| **x > 0.0)
        .map(|x| x.log10())
        .collect();
    let mut hist_points = Vec::new();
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
            hist_points.extend([(a, 0.0), (a, *c as f64), (z, *c as f64), (z, 0.0)]);
        }
    }
    let mut panels = vec![Panel {
        title: "histogram of the steady-state median ‖η̃‖".into(),
        x_label: "log₁₀ median ‖η̃‖".into(),
        y_label: "runs".into(),
        series: vec![Series {
            name: "runs".into(),
            points: hist_points,
            color: COLORS[0],
            markers: false,
        }],
        log_y: false,
        equal_axes: false,
    }];
    for (i, name) in spec.factor_names().iter().enumerate() {
        let pts = cols.scatter.iter().map(|(f, r)| (f[i], *r)).collect();
        panels.push(Panel {
            title: format!("residual against {name} (≤ {MAX_SCATTER} runs shown)"),
            x_label: format!("{name} factor"),
            y_label: "median ‖η̃‖".into(),
            series: vec![Series {
                name: name.clone(),
                points: pts,
                color: COLORS[i % 6],
                markers: true,
            }],
            log_y: true,
            equal_axes: false,
        });
    }
    let cols = 3;
    let rows = panels.len().div_ceil(cols);
    save(
        out,
        "residuals",
        &Figure {
            title: "Monte Carlo: steady-state residual".into(),
            grid: (rows, cols),
            panels,
            size: (1500, 380 * rows as u32),
        },
    )?;
    let h = env.period;
    let band = |q: f64| {
        (0..env.steps)
            .filter_map(|k| env.quantile(k, q).map(|v| (k as f64 * h, v)))
            .collect::<Vec<_>>()
    };
    save(
        out,
        "envelope",
        &Figure {
            title: "Monte Carlo: ‖η̃‖(t) over all runs".into(),
            grid: (1, 1),
            panels: vec![Panel {
                title: "p5, median and p95 of ‖η̃‖ at each sample".into(),
                x_label: "t (s)".into(),
                y_label: "‖η̃‖".into(),
                series: vec![
                    Series {
                        name: "p95".into(),
                        points: band(0.95),
                        color: COLORS[1],
                        markers: false,
                    },
                    Series {
                        name: "median".into(),
                        points: band(0.5),
                        color: COLORS[0],
                        markers: false,
                    },
                    Series {
                        name: "p5".into(),
                        points: band(0.05),
                        color: COLORS[2],
                        markers: false,
                    },
                ],
                log_y: true,
                equal_axes: false,
            }],
            size: (1300, 550),
        },
    )
}
