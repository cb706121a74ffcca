//! `cargo xtask <command>`: project automation in plain Rust (std only). Heavy work is done by
//! release binaries of the workspace that these commands build and run.
mod docs;
mod package;
mod reference;
mod results;
#[cfg(test)]
mod tidy;
mod times;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const HELP: &str = "\
cargo xtask <command> [args]

Commands:
  montecarlo [ARGS]   build the release `montecarlo` binary and run a Monte Carlo sweep:
                        cargo xtask montecarlo [--spec FILE] [--runs N] [--seed S] [--threads T]
                                               [--out DIR] [--shard K/N]
                        cargo xtask montecarlo merge DIR... [--out DIR]
                      (`cargo xtask montecarlo --help` for all options)
  regen-snapshots     re-run every snapshot test with INSTA_UPDATE=always and list the
                      snapshot files that changed (review them with `git diff`)
  bench               run the benchmarks (release) and print their tables
  bench --instructions [--update]
                      count instructions with valgrind --tool=callgrind (independent of the
                      machine's load): one closed-loop period of the case study (controller +
                      plant, cold and warm sampler) and one controller step (full, lean, and
                      the field preset's lean step); compare them with
                      xtask/instruction-budget.txt (fails if one is more than 2 % over, or if
                      the field step costs more than 1.3× the lean one; --update rewrites the
                      file)
  package             the library crates as a registry sees them: `cargo publish --dry-run` of
                      the eleven library crates, their .crate files unpacked into
                      target/unpacked/ and tested there (release), the no_std build of
                      sg-adaptive (no `std` feature anywhere in its tree) and vehicle-dynamics
                      without serde and ron
  docs                `cargo doc --workspace --no-deps` with warnings as errors, then fail on
                      raw TeX (`$$`, `\\frac`, …) in the generated HTML of this workspace's crates
  reference [--check] write docs/reference.md, the reference of every file format, from the doc
                      comments of the types the files are read into, and docs/cli.md, every
                      flag and exit status, from the executables' --help (--check: fail if
                      docs/reference.md is out of date; cargo test checks docs/cli.md)
  check-results --case-study DIR --benchmark DIR [--sampled-data FILE] [--update]
                      every result the docs show is what the binaries wrote into those output
                      folders (CI: after running both): docs/results/case-study.md is the
                      report, docs/results/benchmark.md the benchmark's compact.md files,
                      docs/results/sampled-data.md the convergence example's output (FILE), each
                      `<!-- generated: … -->` block of the README and docs/ the named section,
                      docs/figures/*.png the case study's figures, and every number in
                      scientific notation in their prose occurs in an output (--update: rewrite
                      the pages, blocks and figures from the folders)
  build-times         the README's run and test commands timed from an empty target folder
                      (target/build-times/, removed after), written to docs/build-times.md
                      with the machine named (takes as long as a cold build: 15+ min on 2
                      cores); the README's block of it is checked by check-results
  help                this text

Exit status: 0 on success; 2 if a command fails (for montecarlo: the binary refused its input or
could not write, see `cargo xtask montecarlo --help`; or the build failed).
";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    c.current_dir(root());
    c
}

fn status(mut c: Command) -> Result<(), String> {
    let s = c.status().map_err(|e| format!("cannot run {c:?}: {e}"))?;
    if s.success() {
        Ok(())
    } else {
        Err(format!("{c:?} failed ({s})"))
    }
}

/// The string value of `"key":"…"` in a line of JSON (escapes undone), if the key is there.
fn json_string(json: &str, key: &str) -> Option<String> {
    let pattern = format!("\"{key}\":\"");
    let start = json.find(&pattern)? + pattern.len();
    let mut value = String::new();
    let mut chars = json[start..].chars();
    while let Some(c) = chars.next() {
        match c {
            '"' => return Some(value),
            '\\' => value.push(chars.next()?),
            c => value.push(c),
        }
    }
    None
}

/// The path of the executable that `cargo build --message-format=json` reports for the target
/// `name` of kind `kind` (`bin`, `example`), from its output (one JSON object a line): wherever
/// CARGO_TARGET_DIR or `build.target-dir` put it.
fn executable_of(json_lines: &str, name: &str, kind: &str) -> Option<PathBuf> {
    json_lines
        .lines()
        .filter(|l| l.contains("\"reason\":\"compiler-artifact\""))
        .filter(|l| l.contains(&format!("\"name\":\"{name}\"")))
        .filter(|l| l.contains(&format!("\"kind\":[\"{kind}\"]")))
        .find_map(|l| json_string(l, "executable").map(PathBuf::from))
}

/// The `"target_directory"` of `cargo metadata`'s JSON.
fn target_directory_of(metadata: &str) -> Option<PathBuf> {
    json_string(metadata, "target_directory").map(PathBuf::from)
}

/// The workspace's target directory as cargo resolves it (CARGO_TARGET_DIR, `build.target-dir`
/// in a config file, or `target/`); `target/` under the root if cargo cannot be asked.
pub(crate) fn target_dir() -> PathBuf {
    let mut c = cargo();
    c.args(["metadata", "--no-deps", "--format-version", "1"]);
    c.output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| target_directory_of(&String::from_utf8_lossy(&o.stdout)))
        .unwrap_or_else(|| root().join("target"))
}

/// Builds `targets` of case-study in release (`("bin" | "example", name)`) and returns their
/// executables, where cargo says it put them. The features are resolved for the whole workspace
/// (`--workspace`, the targets selected by name), as `cargo test --workspace --release` resolves
/// them: `-p case-study` would resolve them for case-study alone and rebuild much of the
/// dependency set after the tests (stable cargo has no `resolver.feature-unification`).
fn build_case_study(targets: &[(&str, &str)]) -> Result<Vec<PathBuf>, String> {
    let mut build = cargo();
    build.args([
        "build",
        "--release",
        "--message-format=json-render-diagnostics",
        "--workspace",
    ]);
    for (kind, name) in targets {
        build.args([format!("--{kind}"), (*name).to_owned()]);
    }
    build.stderr(std::process::Stdio::inherit());
    let out = build
        .output()
        .map_err(|e| format!("cannot run {build:?}: {e}"))?;
    if !out.status.success() {
        return Err(format!("{build:?} failed ({})", out.status));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    targets
        .iter()
        .map(|(kind, name)| {
            executable_of(&stdout, name, kind).ok_or_else(|| {
                format!(
                    "cargo built the {kind} `{name}` but did not say where (no executable in its JSON output)"
                )
            })
        })
        .collect()
}

fn montecarlo(args: &[String]) -> Result<(), String> {
    let exe = build_case_study(&[("bin", "montecarlo")])?
        .pop()
        .ok_or("no montecarlo executable")?;
    // The user's working directory, so that relative --spec and --out paths mean what they say.
    let mut run = Command::new(exe);
    run.args(args);
    status(run)
}

fn snapshot_files() -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root().join("crates")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "snap") {
                let bytes = std::fs::read(&p).unwrap_or_default();
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

fn regen_snapshots() -> Result<(), String> {
    let before = snapshot_files();
    let mut c = cargo();
    c.args(["test", "--workspace", "--release", "--", "snapshot"])
        .env("INSTA_UPDATE", "always");
    let result = status(c);
    let after = snapshot_files();
    let mut changed = 0;
    for (p, bytes) in &after {
        let old = before.iter().find(|(q, _)| q == p).map(|(_, b)| b);
        if old != Some(bytes) {
            println!(
                "{} {}",
                if old.is_none() { "new    " } else { "changed" },
                p.strip_prefix(root()).unwrap_or(p).display()
            );
            changed += 1;
        }
    }
    for (p, _) in &before {
        if !after.iter().any(|(q, _)| q == p) {
            println!("removed {}", p.display());
            changed += 1;
        }
    }
    println!(
        "{changed} snapshot file(s) changed; review with `git diff -- '*.snap'` and commit the deliberate ones"
    );
    result
}

fn bench(args: &[String]) -> Result<(), String> {
    if args.iter().any(|a| a == "--instructions") {
        return instructions(args.iter().any(|a| a == "--update"));
    }
    if let Some(a) = args.first() {
        return Err(format!(
            "bench: unknown argument `{a}` (try --instructions)"
        ));
    }
    let mut c = cargo();
    c.args(["bench", "--workspace"]);
    status(c)
}

/// The instruction count (callgrind's "Collected") of `binary mode` and the last number the
/// example printed (its periods or steps).
fn callgrind(binary: &Path, mode: &str) -> Result<(u64, u64), String> {
    let example = binary
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let out_file = std::env::temp_dir().join(format!(
        "xtask-callgrind-{example}-{mode}-{}",
        std::process::id()
    ));
    let output = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .arg(binary)
        .arg(mode)
        .output()
        .map_err(|e| format!("cannot run valgrind (is it installed?): {e}"))?;
    let _ = std::fs::remove_file(&out_file);
    if !output.status.success() {
        return Err(format!(
            "valgrind {} {mode} failed: {}",
            binary.display(),
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let stderr = String::from_utf8_lossy(&output.stderr);
    let collected = stderr
        .lines()
        .find_map(|l| l.split("Collected :").nth(1))
        .and_then(|n| n.trim().parse::<u64>().ok())
        .ok_or_else(|| format!("no instruction count in valgrind's output:\n{stderr}"))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    let count = stdout
        .split_whitespace()
        .last()
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or(0);
    Ok((collected, count))
}

const BUDGET: &str = "xtask/instruction-budget.txt";

// Long by design: one measurement script in order (build, run callgrind per workload, parse,
// compare or rewrite the budget); each stage is a few lines and is read top to bottom.
fn instructions(update: bool) -> Result<(), String> {
    let built = build_case_study(&[("example", "plant_cost"), ("example", "controller_cost")])?;
    let (plant_cost, controller_cost) = (&built[0], &built[1]);
    let (setup, _) = callgrind(plant_cost, "setup")?;
    let mut rows = Vec::new();
    for mode in ["cold", "warm"] {
        let (total, periods) = callgrind(plant_cost, mode)?;
        if periods == 0 {
            return Err(format!("plant_cost {mode} ran no periods"));
        }
        rows.push((
            format!("closed_loop_period_{mode}"),
            total.saturating_sub(setup) / periods,
        ));
    }
    let (none, _) = callgrind(controller_cost, "none")?;
    for mode in ["full", "lean", "field"] {
        let (total, steps) = callgrind(controller_cost, mode)?;
        if steps == 0 {
            return Err(format!("controller_cost {mode} printed no step count"));
        }
        rows.push((
            format!("controller_step_{mode}"),
            total.saturating_sub(none) / steps,
        ));
    }
    let path = root().join(BUDGET);
    if update {
        let mut text = String::from(
            "# Instructions per unit (valgrind --tool=callgrind), written by `cargo xtask bench --instructions --update`.\n# They depend on the toolchain, on glibc's libm variant for the CPU (FMA or not) and, by ~0.3 %, on the\n# checkout path; the check allows 2 %.\n",
        );
        for (name, n) in &rows {
            text.push_str(&format!("{name} {n}\n"));
        }
        std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    let budget = std::fs::read_to_string(&path).map_err(|e| {
        format!(
            "cannot read {}: {e} (create it with --update)",
            path.display()
        )
    })?;
    let mut over = Vec::new();
    println!(
        "{:<28} {:>12} {:>12} {:>8}",
        "what", "instructions", "budget", "ratio"
    );
    for (name, n) in &rows {
        let b = budget
            .lines()
            .filter(|l| !l.starts_with('#'))
            .find_map(|l| {
                let mut it = l.split_whitespace();
                (it.next() == Some(name.as_str()))
                    .then(|| it.next().and_then(|x| x.parse::<u64>().ok()))
            })
            .flatten();
        match b {
            Some(b) => {
                let ratio = *n as f64 / b as f64;
                println!("{name:<28} {n:>12} {b:>12} {ratio:>8.3}");
                if ratio > 1.02 {
                    over.push(format!(
                        "{name}: {n} instructions, {:.1} % over the budget {b}",
                        100.0 * (ratio - 1.0)
                    ));
                }
            }
            None => {
                println!("{name:<28} {n:>12} {:>12} {:>8}", "—", "—");
                over.push(format!("{name}: no budget in {BUDGET} (run with --update)"));
            }
        }
    }
    // The delay-aware law (the field preset) may cost at most 1.3× the paper's lean step.
    let of = |name: &str| rows.iter().find(|(n, _)| n == name).map(|(_, n)| *n as f64);
    if let (Some(field), Some(lean)) = (of("controller_step_field"), of("controller_step_lean")) {
        let ratio = field / lean;
        println!(
            "controller_step_field / controller_step_lean = {ratio:.3} (at most {FIELD_STEP_RATIO})"
        );
        if ratio > FIELD_STEP_RATIO {
            over.push(format!(
                "the field preset's step costs {ratio:.3}× the paper's lean step (at most {FIELD_STEP_RATIO})"
            ));
        }
    }
    if over.is_empty() {
        Ok(())
    } else {
        Err(over.join("\n"))
    }
}

/// The largest cost of the field preset's step relative to the paper's lean step.
const FIELD_STEP_RATIO: f64 = 1.3;

/// The part of [`HELP`] that describes `command`: every entry line naming it (`bench` has two)
/// and the indented lines under them.
fn command_help(command: &str) -> Option<String> {
    let mut text = format!("cargo xtask {command}\n\n");
    let mut inside = false;
    let mut found = false;
    for l in HELP.lines() {
        let entry = l.len() > 2 && l.starts_with("  ") && !l.starts_with("   ");
        if entry {
            inside = l.split_whitespace().next() == Some(command);
        } else if !l.starts_with("   ") {
            inside = false;
        }
        if inside {
            found = true;
            text.push_str(l);
            text.push('\n');
        }
    }
    found.then_some(text)
}

/// What `cargo xtask ARGS` does: print a help text, or run a command with its arguments.
#[derive(Debug, PartialEq)]
enum Route<'a> {
    Help(String),
    Run(&'a str, &'a [String]),
}

fn route(args: &[String]) -> Result<Route<'_>, String> {
    let Some(command) = args.first().map(String::as_str) else {
        return Ok(Route::Help(HELP.to_owned()));
    };
    let rest = &args[1..];
    match command {
        "help" | "--help" | "-h" => Ok(Route::Help(HELP.to_owned())),
        // The montecarlo binary has its own --help.
        "montecarlo" => Ok(Route::Run(command, rest)),
        "regen-snapshots" | "bench" | "package" | "docs" | "reference" | "check-results"
        | "build-times" => {
            if rest.iter().any(|a| a == "--help" || a == "-h") {
                let help =
                    command_help(command).ok_or_else(|| format!("no help text for `{command}`"))?;
                return Ok(Route::Help(help));
            }
            if command == "regen-snapshots"
                && let Some(a) = rest.first()
            {
                return Err(format!(
                    "`cargo xtask regen-snapshots` takes no arguments, got `{a}`"
                ));
            }
            Ok(Route::Run(command, rest))
        }
        other => Err(format!("unknown command `{other}`\n\n{HELP}")),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = route(&args).and_then(|r| match r {
        Route::Help(text) => {
            print!("{text}");
            Ok(())
        }
        Route::Run("montecarlo", rest) => montecarlo(rest),
        Route::Run("regen-snapshots", _) => regen_snapshots(),
        Route::Run("bench", rest) => bench(rest),
        Route::Run("package", rest) => package::package(rest),
        Route::Run("docs", rest) => docs::docs(rest),
        Route::Run("reference", rest) => reference::reference(rest),
        Route::Run("check-results", rest) => results::check_results(rest),
        Route::Run("build-times", rest) => times::build_times(rest),
        Route::Run(other, _) => Err(format!("unknown command `{other}`")),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_executable_is_read_from_cargos_json_wherever_the_target_directory_is() {
        let lines = concat!(
            r#"{"reason":"compiler-artifact","target":{"kind":["lib"],"name":"case_study"},"executable":null}"#,
            "\n",
            r#"{"reason":"compiler-artifact","target":{"kind":["bin"],"crate_types":["bin"],"name":"montecarlo","src_path":"/r/m.rs"},"executable":"/elsewhere/t\\x/release/montecarlo","fresh":true}"#,
            "\n",
            r#"{"reason":"build-finished","success":true}"#
        );
        assert_eq!(
            executable_of(lines, "montecarlo", "bin"),
            Some(PathBuf::from("/elsewhere/t\\x/release/montecarlo"))
        );
        assert_eq!(executable_of(lines, "case-study", "bin"), None);
        assert_eq!(executable_of(lines, "montecarlo", "example"), None);
    }

    #[test]
    fn the_target_directory_is_read_from_cargo_metadata() {
        let json = r#"{"packages":[],"target_directory":"/build/my \"t\"","version":1}"#;
        assert_eq!(
            target_directory_of(json),
            Some(PathBuf::from("/build/my \"t\""))
        );
        assert_eq!(target_directory_of("{}"), None);
        // And cargo answers for this workspace: an absolute path.
        assert!(target_dir().is_absolute());
    }

    #[test]
    fn an_examples_executable_is_read_from_cargos_json() {
        let lines = concat!(
            r#"{"reason":"compiler-artifact","target":{"kind":["example"],"crate_types":["bin"],"name":"plant_cost","src_path":"/r/e.rs"},"executable":"/custom/target/release/examples/plant_cost","fresh":false}"#,
            "\n",
            r#"{"reason":"compiler-artifact","target":{"kind":["bin"],"crate_types":["bin"],"name":"plant_cost","src_path":"/r/b.rs"},"executable":"/custom/target/release/plant_cost","fresh":false}"#,
        );
        assert_eq!(
            executable_of(lines, "plant_cost", "example"),
            Some(PathBuf::from("/custom/target/release/examples/plant_cost"))
        );
    }

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn help_is_printed_not_run_for_every_command_that_takes_it() {
        for command in ["regen-snapshots", "bench", "package", "docs", "reference"] {
            for flag in ["--help", "-h"] {
                let args = strings(&[command, flag]);
                match route(&args) {
                    Ok(Route::Help(text)) => {
                        assert!(text.contains(&format!("  {command}")), "{command}: {text}");
                        assert!(text.lines().count() >= 3, "{command}: {text}");
                    }
                    other => panic!("{command} {flag}: {other:?}"),
                }
            }
        }
        // `bench --instructions --help` is help too, not a measurement.
        let args = strings(&["bench", "--instructions", "--help"]);
        assert!(matches!(route(&args), Ok(Route::Help(_))));
        // The bench help names its --instructions option (the indented lines are kept).
        let Ok(Route::Help(text)) = route(&strings(&["bench", "--help"])) else {
            panic!("bench --help");
        };
        assert!(text.contains("--instructions"), "{text}");
        assert!(!text.contains("  package"), "{text}");
    }

    #[test]
    fn regen_snapshots_refuses_an_argument_instead_of_regenerating() {
        let args = strings(&["regen-snapshots", "--check"]);
        let e = route(&args).expect_err("refused");
        assert!(
            e.contains("takes no arguments") && e.contains("--check"),
            "{e}"
        );
        assert_eq!(
            route(&strings(&["regen-snapshots"])),
            Ok(Route::Run("regen-snapshots", &[]))
        );
    }

    #[test]
    fn montecarlo_passes_help_to_its_binary_and_unknown_commands_are_refused() {
        let args = strings(&["montecarlo", "--help"]);
        assert_eq!(route(&args), Ok(Route::Run("montecarlo", &args[1..])));
        assert!(route(&strings(&["frobnicate"])).is_err());
        assert!(matches!(route(&[]), Ok(Route::Help(_))));
    }
}
