//! Monte Carlo sweeps: bit-identical for any thread count, sharding or interruption; a failing run
//! never ends the sweep (the command line and the Slurm job array: `case-study`'s tests).

use core::ops::ControlFlow;
use monte_carlo::{
    MonteCarloError, SweepObserver, SweepOptions, SweepSpec, merge, sweep, sweep_observed,
};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cs-mc-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn small_spec() -> SweepSpec {
    let mut s = SweepSpec::paper();
    s.chunk = 3;
    s
}

fn options(out: &Path, threads: usize, shard: (usize, usize)) -> SweepOptions {
    SweepOptions {
        threads,
        shard,
        out: out.to_path_buf(),
    }
}

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(f).display()))
}

const RUNS: usize = 10;

/// Stops a sweep after `chunks` chunks (an interrupted sweep, to resume).
struct StopAfter {
    chunks: usize,
}

impl SweepObserver for StopAfter {
    fn chunk_done(&mut self, _done: usize, _total: usize) -> ControlFlow<()> {
        self.chunks = self.chunks.saturating_sub(1);
        if self.chunks == 0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// Makes one run panic when it starts (a fault inside a run, to be contained).
struct PanicIn(u64);

impl SweepObserver for PanicIn {
    fn run_started(&self, index: u64) {
        if index == self.0 {
            panic!("injected fault in run {index}");
        }
    }
}

#[test]
fn one_thread_and_two_threads_give_identical_results() {
    let spec = small_spec();
    let (a, b) = (tmp("t1"), tmp("t2"));
    sweep(&spec, 42, RUNS, None, &options(&a, 1, (0, 1))).expect("sweep");
    sweep(&spec, 42, RUNS, None, &options(&b, 2, (0, 1))).expect("sweep");
    for f in ["runs.csv", "summary.json", "checkpoint.json"] {
        assert_eq!(
            read(&a, f),
            read(&b, f),
            "{f} differs between 1 and 2 threads"
        );
    }
    let csv = String::from_utf8(read(&a, "runs.csv")).expect("utf8");
    assert_eq!(csv.lines().count(), RUNS + 1);
    // Different seeds give different factors.
    let c = tmp("t3");
    sweep(&spec, 43, RUNS, None, &options(&c, 2, (0, 1))).expect("sweep");
    assert_ne!(read(&a, "runs.csv"), read(&c, "runs.csv"));
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn merged_shards_equal_the_unsharded_sweep_and_an_interrupted_sweep_resumes() {
    let spec = small_spec();
    let whole = tmp("whole");
    sweep(&spec, 7, RUNS, None, &options(&whole, 2, (0, 1))).expect("sweep");
    let shards: Vec<PathBuf> = (0..3).map(|k| tmp(&format!("shard{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        sweep(&spec, 7, RUNS, None, &options(d, 1, (k, 3))).expect("shard");
    }
    let merged = tmp("merged");
    // An incomplete set is refused.
    assert!(merge(&shards[..2], &merged).is_err());
    assert_eq!(merge(&shards, &merged).expect("merge"), RUNS);
    for f in ["runs.csv", "summary.json", "checkpoint.json"] {
        assert_eq!(
            read(&whole, f),
            read(&merged, f),
            "{f}: merged shards differ from the unsharded sweep"
        );
    }
    // Interrupted after one chunk, then resumed: the same result.
    let resumed = tmp("resumed");
    let o = options(&resumed, 2, (0, 1));
    let r =
        sweep_observed(&spec, 7, RUNS, None, &o, &mut StopAfter { chunks: 1 }).expect("partial");
    assert!(!r.complete && r.runs_done == 3);
    // A torn last line (a kill during a write) is dropped on resume.
    let mut csv = std::fs::OpenOptions::new()
        .append(true)
        .open(resumed.join("runs.csv"))
        .expect("open");
    std::io::Write::write_all(&mut csv, b"99,99,1.0,conv").expect("write");
    let r = sweep(&spec, 7, RUNS, None, &o).expect("resume");
    assert!(
        r.complete && r.runs_resumed == 3 && r.runs_done == RUNS - 3,
        "{r:?}"
    );
    for f in ["runs.csv", "summary.json", "checkpoint.json"] {
        assert_eq!(
            read(&whole, f),
            read(&resumed, f),
            "{f}: the resumed sweep differs"
        );
    }
    // Another sweep in the same folder is refused, not mixed in.
    assert!(sweep(&spec, 8, RUNS, None, &o).is_err());
    for d in shards.into_iter().chain([whole, merged, resumed]) {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn a_panicking_run_is_recorded_and_the_sweep_goes_on() {
    let spec = small_spec();
    let d = tmp("panic");
    let o = options(&d, 2, (0, 1));
    sweep_observed(&spec, 1, 6, None, &o, &mut PanicIn(4)).expect("the sweep survives");
    let csv = String::from_utf8(read(&d, "runs.csv")).expect("utf8");
    let row = csv
        .lines()
        .find(|l| l.starts_with("4,"))
        .expect("run 4 recorded");
    assert!(
        row.contains(",failed,0e0,") && row.contains("panic: injected fault in run 4"),
        "a failed row has its time: {row}"
    );
    assert_eq!(
        csv.lines().filter(|l| l.contains(",converged,")).count(),
        5,
        "{csv}"
    );
    let summary = String::from_utf8(read(&d, "summary.json")).expect("utf8");
    assert!(summary.contains("\"success_rate\": 0.8333"), "{summary}");
    // Both residual populations, labelled: the converged runs and every run with a window.
    assert!(
        summary.contains("\"residual_median\"") && summary.contains("\"residual_median_all_runs\""),
        "{summary}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_specs_are_refused_with_the_position() {
    let e = SweepSpec::from_ron_str(
        "(scenario: Paper, uncertainty: (added_mas: None))",
        "mc.ron",
    )
    .expect_err("typo");
    assert!(
        matches!(&e, MonteCarloError::Parse { origin, line: 1, .. } if origin == "mc.ron"),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(e.starts_with("mc.ron:1:") && e.contains("added_mas"), "{e}");
    let e = SweepSpec::from_ron_str(
        "(scenario: Paper, uncertainty: (added_mass: Some(Uniform(lo: 1.2, hi: 0.8))))",
        "mc.ron",
    )
    .expect_err("bounds");
    assert!(
        matches!(&e, MonteCarloError::InvalidSpec { field, .. } if field == "uncertainty.added_mass"),
        "{e:?}"
    );
    let e = e.to_string();
    assert!(e.contains("lo < hi") && e.contains("[1.2, 0.8]"), "{e}");
    let e = SweepSpec::from_ron_str(
        "(scenario: Paper, uncertainty: (linear_damping: Some(Uniform(lo: -1.0, hi: 2.0))))",
        "mc.ron",
    )
    .expect_err("negative");
    let e = e.to_string();
    assert!(
        e.contains("> 0") && e.contains("uncertainty.linear_damping"),
        "{e}"
    );
    // Bounds a truncated distribution cannot reach: hundreds of σ from the centre.
    for (field, dist) in [
        (
            "net_weight",
            "Normal(mean: 1.0, sd: 0.01, lo: 5.0, hi: 6.0)",
        ),
        (
            "added_mass",
            "LogNormal(mu: 0.0, sigma: 0.01, lo: 0.1, hi: 0.5)",
        ),
        // Within reach, but a sliver: 0.4 % of the probability (1.5 % is fine).
        (
            "linear_damping",
            "Normal(mean: 1.0, sd: 0.1, lo: 1.265, hi: 2.0)",
        ),
    ] {
        let text = format!("(scenario: Paper, uncertainty: ({field}: Some({dist})))");
        let e = SweepSpec::from_ron_str(&text, "mc.ron").expect_err(dist);
        let m = e.to_string();
        assert!(
            matches!(&e, MonteCarloError::InvalidSpec { field: f, .. } if *f == format!("uncertainty.{field}")),
            "{e:?}"
        );
        assert!(m.contains("probability") && m.contains("0.01"), "{m}");
    }
    let text = "(scenario: Paper, uncertainty: (linear_damping: Some(Normal(mean: 1.0, sd: 0.1, lo: 1.217, hi: 2.0))))";
    SweepSpec::from_ron_str(text, "mc.ron").expect("1.5 % of the probability is enough");
}

#[test]
fn runs_that_hit_the_actuator_limits_are_reported_as_saturated() {
    // A scenario whose controller may use at most 20 N / 1 N m: the start from an offset saturates.
    let dir = tmp("sat");
    std::fs::create_dir_all(&dir).expect("dir");
    let scenario = closed_loop::scenario::DEFAULT_SCENARIO.replacen(
        "period: 0.1,",
        "period: 0.1,\n        saturation: Some((20.0, 20.0, 20.0, 1.0, 1.0, 1.0)),",
        1,
    );
    std::fs::write(dir.join("sat.ron"), scenario).expect("write");
    let mut spec = small_spec();
    spec.scenario = monte_carlo::BaseScenario::File("sat.ron".into());
    let out = dir.join("out");
    sweep(&spec, 3, 3, Some(&dir), &options(&out, 2, (0, 1))).expect("sweep");
    let csv = String::from_utf8(read(&out, "runs.csv")).expect("utf8");
    for line in csv.lines().skip(1) {
        assert!(
            line.contains(",saturated,") && line.contains("actuator limits active in"),
            "{line}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_folder_of_another_sweep_is_refused_saying_what_differs() {
    let spec = small_spec();
    let d = tmp("foreign");
    let o = options(&d, 1, (0, 1));
    sweep_observed(&spec, 1, RUNS, None, &o, &mut StopAfter { chunks: 1 }).expect("first chunk");
    let e = sweep(&spec, 2, RUNS, None, &o).expect_err("another seed");
    match &e {
        MonteCarloError::ForeignSweep { path, what } => {
            assert_eq!(path, &d);
            assert!(what.contains("seed 1 vs 2"), "{what}");
        }
        other => panic!("expected ForeignSweep, got {other:?}"),
    }
    let e = sweep(&spec, 1, RUNS + 1, None, &o).expect_err("more runs");
    assert!(e.to_string().contains("runs 10 vs 11"), "{e}");
    // Merge: a shard of another seed names both folders and the difference.
    let (s0, s1) = (tmp("foreign-s0"), tmp("foreign-s1"));
    sweep(&spec, 1, 4, None, &options(&s0, 1, (0, 2))).expect("shard 0");
    sweep(&spec, 3, 4, None, &options(&s1, 1, (1, 2))).expect("shard 1");
    let e = merge(&[s0.clone(), s1.clone()], &tmp("foreign-m")).expect_err("mixed seeds");
    assert!(
        matches!(&e, MonteCarloError::ForeignSweep { path, what } if path == &s1 && what.contains("seed 3 vs 1")),
        "{e}"
    );
    for x in [d, s0, s1] {
        std::fs::remove_dir_all(x).ok();
    }
}

#[test]
fn zero_runs_and_unvalidated_fields_are_refused_before_anything_is_written() {
    let spec = small_spec();
    let d = tmp("zero");
    let e = sweep(&spec, 1, 0, None, &options(&d, 1, (0, 1))).expect_err("zero runs");
    assert!(e.to_string().contains("runs must lie in 1"), "{e}");
    // Library errors use the library's words, not the command line's flags.
    assert!(!e.to_string().contains("--"), "{e}");
    assert!(!d.exists(), "nothing may be created for a refused sweep");
    // A worker pool that cannot start leaves no folder behind.
    let e = sweep(&spec, 1, 4, None, &options(&d, 1 << 20, (0, 1))).expect_err("threads");
    assert!(
        matches!(&e, MonteCarloError::InvalidOptions(m) if m.contains("threads")),
        "{e}"
    );
    assert!(
        !d.exists(),
        "a pool that cannot start leaves no output folder"
    );
    for (text, field) in [
        ("(scenario: Paper, runs: 0, uncertainty: ())", "runs"),
        ("(scenario: Paper, chunk: 0, uncertainty: ())", "chunk"),
        (
            "(scenario: Paper, plant: Rk4(max_substep: 0.0), uncertainty: ())",
            "plant",
        ),
        (
            "(scenario: Paper, plant: Rk4(max_substep: -1.0), uncertainty: ())",
            "plant",
        ),
        (
            "(scenario: Paper, plant: Rk4(max_substep: NaN), uncertainty: ())",
            "plant",
        ),
        (
            "(scenario: Paper, plant: Dop853(tolerance: 0.0), uncertainty: ())",
            "plant",
        ),
    ] {
        let e = SweepSpec::from_ron_str(text, "mc.ron").expect_err(text);
        assert!(
            matches!(&e, MonteCarloError::InvalidSpec { field: f, .. } if f == field),
            "{text}: {e}"
        );
    }
    // The RK4 bound depends on the base scenario's h: checked by the sweep, before writing.
    let mut fine = small_spec();
    fine.plant = closed_loop::scenario::Method::Rk4 { max_substep: 1e-7 };
    let e = sweep(&fine, 1, 3, None, &options(&d, 1, (0, 1))).expect_err("1e6 substeps");
    assert!(e.to_string().contains("substeps per period"), "{e}");
    assert!(!d.exists());
    // Values the spec's own fields wrote are named in the spec's file, not in the base
    // scenario's (an override of the timing, an input-delay bound, the plant integrator).
    for (text, field) in [
        (
            "(scenario: Paper, timing: Some((input_delay: -0.5)), uncertainty: ())",
            "timing.input_delay",
        ),
        (
            "(scenario: Paper, uncertainty: (input_delay: Some(Uniform(lo: 0.0, hi: 50.0))))",
            "uncertainty.input_delay",
        ),
        (
            "(scenario: Paper, plant: Rk4(max_substep: 1e-7), uncertainty: ())",
            "plant",
        ),
    ] {
        let spec = SweepSpec::from_ron_str(text, "my_sweep.ron").expect("parses");
        let e = sweep(&spec, 1, 2, None, &options(&d, 1, (0, 1))).expect_err(text);
        assert!(
            matches!(&e, MonteCarloError::InvalidSpec { origin, field: f, .. } if origin == "my_sweep.ron" && f == field),
            "{text}: {e}"
        );
        assert!(e.to_string().starts_with("my_sweep.ron"), "{e}");
        assert!(!d.exists());
    }
}

#[test]
fn a_second_writer_is_refused_while_the_first_holds_the_folder() {
    let spec = small_spec();
    let d = tmp("locked");
    std::fs::create_dir_all(&d).expect("dir");
    let holder = std::fs::File::create(d.join(".lock")).expect("lock file");
    holder.try_lock().expect("the test takes the lock");
    let e = sweep(&spec, 1, 3, None, &options(&d, 1, (0, 1))).expect_err("locked");
    assert!(matches!(e, MonteCarloError::Locked { .. }), "{e}");
    assert!(!d.join("runs.csv").exists());
    drop(holder);
    sweep(&spec, 1, 3, None, &options(&d, 1, (0, 1))).expect("free again");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_resume_after_an_input_was_edited_or_rows_were_lost_is_refused() {
    let d = tmp("edited");
    std::fs::create_dir_all(&d).expect("dir");
    let scenario = d.join("base.ron");
    std::fs::write(&scenario, closed_loop::scenario::DEFAULT_SCENARIO).expect("write");
    let mut spec = small_spec();
    spec.scenario = monte_carlo::BaseScenario::File("base.ron".into());
    let out = d.join("out");
    let o = options(&out, 1, (0, 1));
    sweep_observed(&spec, 1, RUNS, Some(&d), &o, &mut StopAfter { chunks: 2 }).expect("two chunks");
    // Rows lost behind the checkpoint (the file truncated to its header and one row).
    let csv = std::fs::read_to_string(out.join("runs.csv")).expect("csv");
    let two: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(out.join("runs.csv"), format!("{}\n", two.join("\n"))).expect("truncate");
    let e = sweep(&spec, 1, RUNS, Some(&d), &o).expect_err("lost rows");
    assert!(
        matches!(&e, MonteCarloError::Malformed { .. }) && e.to_string().contains("rows were lost"),
        "{e}"
    );
    std::fs::write(out.join("runs.csv"), &csv).expect("restore");
    // The base scenario edited (a comment is enough: the content hash changes).
    std::fs::write(
        &scenario,
        format!("// edited\n{}", closed_loop::scenario::DEFAULT_SCENARIO),
    )
    .expect("edit");
    let e = sweep(&spec, 1, RUNS, Some(&d), &o).expect_err("edited input");
    assert!(
        matches!(&e, MonteCarloError::ForeignSweep { what, .. } if what.contains("base.ron") && what.contains("edited")),
        "{e}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_merge_of_shards_run_on_different_versions_of_the_scenario_file_is_refused() {
    let d = tmp("merge-edited");
    std::fs::create_dir_all(&d).expect("dir");
    let scenario = d.join("base.ron");
    std::fs::write(&scenario, closed_loop::scenario::DEFAULT_SCENARIO).expect("write");
    let mut spec = small_spec();
    spec.scenario = monte_carlo::BaseScenario::File("base.ron".into());
    let (s0, s1) = (d.join("s0"), d.join("s1"));
    sweep(&spec, 1, 4, Some(&d), &options(&s0, 1, (0, 2))).expect("shard 0");
    // The scenario edited between the two shards' runs (a comment changes its hash).
    std::fs::write(
        &scenario,
        format!("// edited\n{}", closed_loop::scenario::DEFAULT_SCENARIO),
    )
    .expect("edit");
    sweep(&spec, 1, 4, Some(&d), &options(&s1, 1, (1, 2))).expect("shard 1");
    let out = d.join("merged");
    let e = merge(&[s0.clone(), s1.clone()], &out).expect_err("two versions");
    assert!(
        matches!(&e, MonteCarloError::ForeignSweep { what, .. } if what.contains("base.ron")),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn merge_never_overwrites_an_input_or_a_foreign_result() {
    let spec = small_spec();
    let (s0, s1, other) = (tmp("mo-s0"), tmp("mo-s1"), tmp("mo-other"));
    sweep(&spec, 1, 4, None, &options(&s0, 1, (0, 2))).expect("shard 0");
    sweep(&spec, 1, 4, None, &options(&s1, 1, (1, 2))).expect("shard 1");
    let before = read(&s0, "runs.csv");
    let e = merge(&[s0.clone(), s1.clone()], &s0).expect_err("into a shard");
    assert!(e.to_string().contains("would overwrite an input"), "{e}");
    let e = merge(&[s0.clone(), s1.clone()], &s0.join("sub")).expect_err("inside a shard");
    assert!(e.to_string().contains("would overwrite an input"), "{e}");
    assert_eq!(read(&s0, "runs.csv"), before);
    // A complete result of another sweep in --out is kept.
    sweep(&spec, 9, 4, None, &options(&other, 1, (0, 1))).expect("another sweep");
    let theirs = read(&other, "runs.csv");
    let e = merge(&[s0.clone(), s1.clone()], &other).expect_err("foreign result");
    assert!(matches!(e, MonteCarloError::ForeignSweep { .. }), "{e}");
    assert_eq!(read(&other, "runs.csv"), theirs);
    // Re-merging into its own result is harmless.
    let m = tmp("mo-merged");
    merge(&[s0.clone(), s1.clone()], &m).expect("merge");
    merge(&[s0.clone(), s1.clone()], &m).expect("merge again");
    for x in [s0, s1, other, m] {
        std::fs::remove_dir_all(x).ok();
    }
}

/// Draws its own figure of a complete sweep (one line per run's residual) instead of the
/// standard ones, and keeps what it was shown.
#[derive(Default)]
struct OwnFigures {
    seen: Option<(monte_carlo::SweepSummary, usize, PathBuf)>,
}

impl SweepObserver for OwnFigures {
    fn finished(&mut self, done: &monte_carlo::CompletedSweep<'_>) -> Result<(), MonteCarloError> {
        let text: String = done
            .residual_medians()
            .iter()
            .map(|r| format!("{r:e}\n"))
            .collect();
        std::fs::write(done.out().join("own.txt"), text).map_err(|e| MonteCarloError::Io {
            path: done.out().join("own.txt"),
            source: e,
        })?;
        self.seen = Some((
            done.summary().clone(),
            done.residual_medians().len(),
            done.out().to_path_buf(),
        ));
        Ok(())
    }
}

#[test]
fn the_observer_draws_the_figures_of_a_complete_sweep_and_a_merge() {
    let spec = small_spec();
    // The default observer draws the standard figures.
    let standard = tmp("fig-standard");
    sweep(&spec, 3, 4, None, &options(&standard, 2, (0, 1))).expect("sweep");
    for f in [
        "residuals.svg",
        "residuals.png",
        "envelope.svg",
        "envelope.png",
    ] {
        assert!(standard.join(f).is_file(), "{f} not drawn by default");
    }
    // An observer of its own: its figure, none of the standard ones, the same results.
    let own = tmp("fig-own");
    let mut observer = OwnFigures::default();
    sweep_observed(&spec, 3, 4, None, &options(&own, 2, (0, 1)), &mut observer).expect("sweep");
    let (summary, residuals, out) = observer.seen.expect("finished was called");
    assert_eq!(out, own);
    assert_eq!(summary.runs, 4);
    let json: serde_json::Value =
        serde_json::from_slice(&read(&own, "summary.json")).expect("summary.json");
    assert_eq!(json["runs"], 4);
    assert_eq!(read(&own, "summary.json"), read(&standard, "summary.json"));
    assert_eq!(read(&own, "runs.csv"), read(&standard, "runs.csv"));
    // One line per run with a steady window, as runs.csv's residual_median column says.
    let csv = String::from_utf8(read(&own, "runs.csv")).expect("utf8");
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "residual_median")
        .expect("residual_median column");
    let with_window = csv
        .lines()
        .skip(1)
        .filter(|l| {
            l.split(',')
                .nth(col)
                .is_some_and(|v| v.parse::<f64>().is_ok())
        })
        .count();
    assert_eq!(residuals, with_window);
    assert_eq!(
        String::from_utf8(read(&own, "own.txt"))
            .expect("utf8")
            .lines()
            .count(),
        with_window
    );
    assert!(!own.join("residuals.svg").exists() && !own.join("envelope.png").exists());
    // A shard is not complete: its observer is not told; the merge's observer is.
    let shards: Vec<PathBuf> = (0..2).map(|k| tmp(&format!("fig-shard{k}"))).collect();
    for (k, d) in shards.iter().enumerate() {
        let mut o = OwnFigures::default();
        sweep_observed(&spec, 3, 4, None, &options(d, 1, (k, 2)), &mut o).expect("shard");
        assert!(o.seen.is_none(), "a shard was handed to finished");
    }
    let merged = tmp("fig-merged");
    let mut o = OwnFigures::default();
    monte_carlo::merge_observed(&shards, &merged, &mut o).expect("merge");
    assert_eq!(o.seen.expect("merge finished").1, residuals);
    assert!(!merged.join("residuals.svg").exists());
    for d in [standard, own, merged].into_iter().chain(shards) {
        std::fs::remove_dir_all(d).ok();
    }
}
