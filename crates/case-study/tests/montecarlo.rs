//! The Monte Carlo command line (flags named in its errors; a Slurm job array giving the
//! library's local result) and the sweep spec files shipped beside the case study.

use monte_carlo::{MonteCarloError, SweepOptions, SweepSpec, sweep};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cs-mc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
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
    expected.uncertainty.controller_mass_error = monte_carlo::MassError::PerEntryOfPlant;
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
        monte_carlo::MassError::ScalarOfNominal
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
    spec.uncertainty.thruster_lag = Some(monte_carlo::Distribution::Uniform { lo: 0.03, hi: 0.1 });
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
        .map(|i| monte_carlo::spec::run_noise_seed(7, i))
        .collect();
    assert!(seeds.windows(2).all(|w| w[0] != w[1]));
    assert_eq!(seeds[2], monte_carlo::spec::run_noise_seed(7, 2));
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
    // diverges, and the median path error stays at the estimator's floor (the USBL's 0.3 m σ
    // fused with the DVL). Judged against the band that floor gives (not the paper's 1e-2,
    // below the noise), a run with up to 0.1 s of delay settles; beyond, the attitude error
    // grows and a run may end `not_settled`, with its cause.
    let header: Vec<&str> = csv.lines().next().expect("a header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (outcome, median, delay, cause) = (
        col("outcome"),
        col("residual_median"),
        col("input_delay"),
        col("cause"),
    );
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), header.len(), "a cause without a comma: {line}");
        let d: f64 = f[delay].parse().expect("a delay");
        match f[outcome] {
            "converged" => assert!(f[cause].is_empty(), "{line}"),
            "not_settled" if d > 0.1 => assert!(f[cause].contains("band"), "{line}"),
            other => panic!("{other} with a delay of {d} s: {line}"),
        }
        let m: f64 = f[median].parse().expect("a median");
        assert!(m < 0.15, "median ‖η̃‖ {m}: {line}");
    }
    // A bound beyond ten periods is refused before anything is written; a negative one at parse.
    spec.uncertainty.input_delay = Some(monte_carlo::Distribution::Uniform { lo: 0.0, hi: 1.2 });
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
