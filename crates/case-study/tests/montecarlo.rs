//! Monte Carlo sweeps: bit-identical for any thread count, sharding or interruption; a failing run
//! never ends the sweep; and, when a Slurm cluster is up, a job array gives the same result.

use case_study::montecarlo::{MonteCarloError, SweepOptions, SweepSpec, merge, sweep};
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
        progress: false,
        stop_after_chunks: None,
        panic_in_run: None,
    }
}

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(f).display()))
}

const RUNS: usize = 10;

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
    let mut o = options(&resumed, 2, (0, 1));
    o.stop_after_chunks = Some(1);
    let r = sweep(&spec, 7, RUNS, None, &o).expect("partial");
    assert!(!r.complete && r.runs_done == 3);
    // A torn last line (a kill during a write) is dropped on resume.
    let mut csv = std::fs::OpenOptions::new()
        .append(true)
        .open(resumed.join("runs.csv"))
        .expect("open");
    std::io::Write::write_all(&mut csv, b"99,99,1.0,conv").expect("write");
    o.stop_after_chunks = None;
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
    let mut o = options(&d, 2, (0, 1));
    o.panic_in_run = Some(4);
    sweep(&spec, 1, 6, None, &o).expect("the sweep survives");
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

/// End to end on a real Slurm cluster. Ignored by a plain `cargo test` (a skip must not count as
/// a pass): `.ci/run` starts a single-node cluster and runs this test by name, and fails if it
/// did not run. By hand: `bash scripts/slurm/slurm-local-up.sh`, source its env file, then
/// `cargo test --release -p case-study --test montecarlo -- --ignored a_slurm_job_array`.
#[test]
#[ignore = "needs a Slurm cluster: .ci/run starts one and runs this test by name"]
fn a_slurm_job_array_gives_the_local_result() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let script = root.join("scripts/slurm/montecarlo.sbatch");
    let bin = Path::new(env!("CARGO_BIN_EXE_montecarlo"));
    let work = tmp("slurm");
    std::fs::create_dir_all(&work).expect("dir");
    let status = std::process::Command::new("timeout")
        .args(["300", "bash"])
        .arg(root.join("scripts/slurm/submit.sh"))
        .env("MC_BIN", bin)
        .env("MC_SBATCH", &script)
        .env("MC_WORK", &work)
        .env("MC_SHARDS", "4")
        .env("MC_RUNS", "12")
        .env("MC_SEED", "5")
        .env("MC_WAIT", "1")
        .status()
        .expect("submit.sh runs");
    assert!(
        status.success(),
        "the Slurm job array failed: see {}/logs",
        work.display()
    );
    let local = work.join("local");
    let mut spec = SweepSpec::paper();
    spec.chunk = 256;
    sweep(&spec, 5, 12, None, &options(&local, 2, (0, 1))).expect("local sweep");
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(
            read(&local, f),
            read(&work.join("merged"), f),
            "{f}: Slurm result differs from the local run"
        );
    }
    std::fs::remove_dir_all(&work).ok();
}

#[test]
fn the_example_spec_file_is_the_default_sweep() {
    let text = include_str!("../scenarios/montecarlo.ron");
    assert_eq!(
        SweepSpec::from_ron_str(text, "montecarlo.ron").expect("valid"),
        SweepSpec::paper()
    );
}

#[test]
fn the_per_entry_mass_spec_is_the_default_sweep_with_the_plants_m_perturbed_per_entry() {
    let text = include_str!("../scenarios/montecarlo_mass_per_entry.ron");
    let spec = SweepSpec::from_ron_str(text, "montecarlo_mass_per_entry.ron").expect("valid");
    let mut expected = SweepSpec::paper();
    expected.uncertainty.controller_mass_error = case_study::montecarlo::MassError::PerEntryOfPlant;
    assert_eq!(spec, expected);
    // An unknown mode is refused with the file, line and column.
    let bad = text.replace(
        "controller_mass_error: PerEntryOfPlant",
        "controller_mass_error: PerEntry",
    );
    let e = SweepSpec::from_ron_str(&bad, "montecarlo_mass_per_entry.ron")
        .expect_err("unknown variant")
        .to_string();
    assert!(e.contains("montecarlo_mass_per_entry.ron:18:"), "{e}");
    // The default sweep's file does not name the mode: it is the default, one scalar.
    assert_eq!(
        SweepSpec::paper().uncertainty.controller_mass_error,
        case_study::montecarlo::MassError::ScalarOfNominal
    );
}

#[test]
fn runs_that_hit_the_actuator_limits_are_reported_as_saturated() {
    // A scenario whose controller may use at most 20 N / 1 N m: the start from an offset saturates.
    let dir = tmp("sat");
    std::fs::create_dir_all(&dir).expect("dir");
    let scenario = case_study::scenario::DEFAULT_SCENARIO.replacen(
        "period: 0.1,",
        "period: 0.1,\n        saturation: Some((20.0, 20.0, 20.0, 1.0, 1.0, 1.0)),",
        1,
    );
    std::fs::write(dir.join("sat.ron"), scenario).expect("write");
    let mut spec = small_spec();
    spec.scenario = case_study::montecarlo::BaseScenario::File("sat.ron".into());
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
    let mut o = options(&d, 1, (0, 1));
    o.stop_after_chunks = Some(1);
    sweep(&spec, 1, RUNS, None, &o).expect("first chunk");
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
    fine.plant = case_study::scenario::PlantIntegrator::Rk4 { max_substep: 1e-7 };
    let e = sweep(&fine, 1, 3, None, &options(&d, 1, (0, 1))).expect_err("1e6 substeps");
    assert!(e.to_string().contains("substeps per period"), "{e}");
    assert!(!d.exists());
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
    std::fs::write(&scenario, case_study::scenario::DEFAULT_SCENARIO).expect("write");
    let mut spec = small_spec();
    spec.scenario = case_study::montecarlo::BaseScenario::File("base.ron".into());
    let out = d.join("out");
    let mut o = options(&out, 1, (0, 1));
    o.stop_after_chunks = Some(2);
    sweep(&spec, 1, RUNS, Some(&d), &o).expect("two chunks");
    // Rows lost behind the checkpoint (the file truncated to its header and one row).
    let csv = std::fs::read_to_string(out.join("runs.csv")).expect("csv");
    let two: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(out.join("runs.csv"), format!("{}\n", two.join("\n"))).expect("truncate");
    o.stop_after_chunks = None;
    let e = sweep(&spec, 1, RUNS, Some(&d), &o).expect_err("lost rows");
    assert!(
        matches!(&e, MonteCarloError::Malformed { .. }) && e.to_string().contains("rows were lost"),
        "{e}"
    );
    std::fs::write(out.join("runs.csv"), &csv).expect("restore");
    // The base scenario edited (a comment is enough: the content hash changes).
    std::fs::write(
        &scenario,
        format!("// edited\n{}", case_study::scenario::DEFAULT_SCENARIO),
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
    std::fs::write(&scenario, case_study::scenario::DEFAULT_SCENARIO).expect("write");
    let mut spec = small_spec();
    spec.scenario = case_study::montecarlo::BaseScenario::File("base.ron".into());
    let (s0, s1) = (d.join("s0"), d.join("s1"));
    sweep(&spec, 1, 4, Some(&d), &options(&s0, 1, (0, 2))).expect("shard 0");
    // The scenario edited between the two shards' runs (a comment changes its hash).
    std::fs::write(
        &scenario,
        format!("// edited\n{}", case_study::scenario::DEFAULT_SCENARIO),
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

#[test]
fn the_command_line_names_the_flag_of_a_bad_number() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_montecarlo"))
        .args(["--runs", "-1", "--out"])
        .arg(tmp("flag"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--runs"), "{err}");
    let help = std::process::Command::new(env!("CARGO_BIN_EXE_montecarlo"))
        .arg("--help")
        .output()
        .expect("runs");
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("0 on success") && help.contains("2 on an invalid"),
        "{help}"
    );
}

#[test]
fn the_thruster_sweep_spec_draws_limits_and_lag_and_is_deterministic() {
    let text = include_str!("../scenarios/montecarlo_thrusters.ron");
    let spec = SweepSpec::from_ron_str(text, "montecarlo_thrusters.ron").expect("valid");
    let names = spec.factor_names();
    assert_eq!(
        &names[names.len() - 2..],
        ["thrust_limits", "thruster_lag"],
        "drawn last"
    );
    // Adding the thruster factors leaves every other factor of a run unchanged.
    let plain = SweepSpec::paper();
    let (a, b) = (spec.sample(5, 17), plain.sample(5, 17));
    assert_eq!(&a[..b.len()], &b[..]);
    let (limit, lag) = (a[a.len() - 2], a[a.len() - 1]);
    assert!((0.7..=1.0).contains(&limit) && (0.03..=0.1).contains(&lag));
    let mut small = spec.clone();
    small.chunk = 2;
    let (x, y) = (tmp("thr1"), tmp("thr2"));
    sweep(&small, 3, 4, None, &options(&x, 1, (0, 1))).expect("sweep");
    sweep(&small, 3, 4, None, &options(&y, 2, (0, 1))).expect("sweep");
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(
            read(&x, f),
            read(&y, f),
            "{f} differs between 1 and 2 threads"
        );
    }
    let csv = String::from_utf8(read(&x, "runs.csv")).expect("utf8");
    assert!(
        csv.lines()
            .next()
            .is_some_and(|h| h.contains("thrust_limits,thruster_lag"))
    );
    for d in [x, y] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn thruster_factors_without_thrusters_are_refused_before_anything_is_written() {
    let mut spec = SweepSpec::paper();
    spec.uncertainty.thruster_lag =
        Some(case_study::montecarlo::Distribution::Uniform { lo: 0.03, hi: 0.1 });
    let out = tmp("thr-none");
    let e = sweep(&spec, 1, 2, None, &options(&out, 1, (0, 1))).expect_err("refused");
    assert!(
        matches!(e, MonteCarloError::InvalidSpec { .. })
            && e.to_string().contains("set `actuators`"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written");
    // A lag outside [0, 1] s is refused with the field.
    let text = include_str!("../scenarios/montecarlo_thrusters.ron")
        .replace("Uniform(lo: 0.03, hi: 0.1)", "Uniform(lo: -0.1, hi: 0.1)");
    let e = SweepSpec::from_ron_str(&text, "spec.ron").expect_err("refused");
    assert!(e.to_string().contains("uncertainty.thruster_lag"), "{e}");
}

#[test]
fn a_noisy_sweep_with_an_estimator_is_deterministic_and_draws_noise_per_run() {
    let text = include_str!("../scenarios/montecarlo_sensors.ron");
    let mut spec = SweepSpec::from_ron_str(text, "montecarlo_sensors.ron").expect("valid");
    spec.chunk = 2;
    let (x, y) = (tmp("sen1"), tmp("sen2"));
    sweep(&spec, 3, 4, None, &options(&x, 1, (0, 1))).expect("sweep");
    sweep(&spec, 3, 4, None, &options(&y, 2, (0, 1))).expect("sweep");
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(
            read(&x, f),
            read(&y, f),
            "{f} differs between 1 and 2 threads"
        );
    }
    // Each run its own noise seed, deterministic.
    let seeds: Vec<u64> = (0..4)
        .map(|i| case_study::montecarlo::spec::run_noise_seed(7, i))
        .collect();
    assert!(seeds.windows(2).all(|w| w[0] != w[1]));
    assert_eq!(seeds[2], case_study::montecarlo::spec::run_noise_seed(7, 2));
    for d in [x, y] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn the_field_sweep_draws_the_input_delay_per_run_and_is_deterministic() {
    let text = include_str!("../scenarios/montecarlo_field.ron");
    let mut spec = SweepSpec::from_ron_str(text, "montecarlo_field.ron").expect("valid");
    spec.chunk = 2;
    let names = spec.factor_names();
    assert_eq!(
        names.last().map(String::as_str),
        Some("input_delay"),
        "drawn last"
    );
    let delays: Vec<f64> = (0..4)
        .map(|i| *spec.sample(1, i).last().expect("a draw"))
        .collect();
    assert!(
        delays.iter().all(|d| (0.0..=0.15).contains(d)),
        "{delays:?}"
    );
    assert!(delays.windows(2).all(|w| w[0] != w[1]), "a draw per run");
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"));
    let (x, y) = (tmp("field1"), tmp("field2"));
    sweep(&spec, 1, 4, Some(dir), &options(&x, 1, (0, 1))).expect("sweep");
    sweep(&spec, 1, 4, Some(dir), &options(&y, 2, (0, 1))).expect("sweep");
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(
            read(&x, f),
            read(&y, f),
            "{f} differs between 1 and 2 threads"
        );
    }
    let csv = String::from_utf8(read(&x, "runs.csv")).expect("utf8");
    assert!(
        csv.lines()
            .next()
            .is_some_and(|h| h.contains("input_delay")),
        "{csv}"
    );
    // The robust preset flies every drawn delay of 0–0.15 s with the realistic sensors: no run
    // diverges, and the median path error stays at the USBL's noise level (0.3 m σ), not the
    // paper's residual band (so "not_settled").
    let header: Vec<&str> = csv.lines().next().expect("a header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (outcome, median) = (col("outcome"), col("residual_median"));
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert!(
            f[outcome] == "completed" || f[outcome] == "not_settled",
            "{line}"
        );
        let m: f64 = f[median].parse().expect("a median");
        assert!(m < 0.15, "median ‖η̃‖ {m}: {line}");
    }
    // A bound beyond ten periods is refused before anything is written; a negative one at parse.
    spec.uncertainty.input_delay =
        Some(case_study::montecarlo::Distribution::Uniform { lo: 0.0, hi: 1.2 });
    let out = tmp("field-bad");
    let e = sweep(&spec, 1, 4, Some(dir), &options(&out, 1, (0, 1))).expect_err("refused");
    assert!(
        e.to_string().contains("uncertainty.input_delay") && e.to_string().contains("1.2"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written");
    let bad = text.replace(
        "input_delay: Some(Uniform(lo: 0.0,",
        "input_delay: Some(Uniform(lo: -0.1,",
    );
    let e = SweepSpec::from_ron_str(&bad, "spec.ron").expect_err("refused");
    assert!(e.to_string().contains("uncertainty.input_delay"), "{e}");
    for d in [x, y] {
        std::fs::remove_dir_all(d).ok();
    }
}
