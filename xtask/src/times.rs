//! `cargo xtask build-times`: what the README's two commands cost from nothing, measured on the
//! machine it runs on and written to `docs/build-times.md` (the README's block of it is checked
//! by `check-results`, so the times it states are measured, not typed).
//!
//! In a scratch target folder (`target/build-times/`, emptied first): the README's run command
//! (`cargo run --release -p case-study -- --out …`) timed as its build and its run, then the test
//! command (`cargo test --workspace --release`) timed as what it compiles beyond the run's build
//! (`--no-run`) and its run; the folder's size after each; what the test build recompiled of the
//! run's (cargo's `Compiling` lines of crates the run had built).

use crate::{cargo, root, target_dir};
use std::path::Path;
use std::time::Instant;

pub const PAGE: &str = "docs/build-times.md";

/// The machine, as a line: CPU model, logical cores, memory, rustc.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines().find_map(|l| {
                l.strip_prefix("model name")
                    .map(|r| r.trim_start_matches([' ', '\t', ':']).to_owned())
            })
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let mem = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines().find_map(|l| {
                let kb: f64 = l
                    .strip_prefix("MemTotal:")?
                    .trim()
                    .trim_end_matches("kB")
                    .trim()
                    .parse()
                    .ok()?;
                Some(kb / 1024.0 / 1024.0)
            })
        })
        .map_or("unknown memory".into(), |g| format!("{g:.0} GiB"));
    let rustc = std::process::Command::new("rustc")
        .arg("-V")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_default();
    format!("{cpu}, {cores} logical cores, {mem}; {rustc}")
}

/// The size of a folder (bytes).
fn size(dir: &Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(e.path()),
                Ok(m) => total += m.len(),
                Err(_) => {}
            }
        }
    }
    total
}

/// Runs `args` with cargo in `dir` as the target folder: (seconds, the registry crates it
/// compiled).
fn timed(args: &[&str], dir: &Path) -> Result<(f64, Vec<String>), String> {
    let mut c = cargo();
    c.args(args)
        .env("CARGO_TARGET_DIR", dir)
        .env("CARGO_TERM_COLOR", "never");
    let start = Instant::now();
    let out = c
        .output()
        .map_err(|e| format!("cannot run cargo {args:?}: {e}"))?;
    let seconds = start.elapsed().as_secs_f64();
    if !out.status.success() {
        return Err(format!(
            "cargo {} failed:\n{}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    // The registry crates compiled (`Compiling serde v1.0.228`; the workspace's own crates carry
    // their path and are compiled again for their test harnesses anyway).
    let compiled = String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter_map(|l| l.trim().strip_prefix("Compiling "))
        .filter(|c| !c.contains(" ("))
        .map(str::to_owned)
        .collect();
    Ok((seconds, compiled))
}

fn minutes(s: f64) -> String {
    format!(
        "{} min {:02} s",
        (s / 60.0).floor(),
        (s % 60.0).round() as u32 % 60
    )
}

/// The page, from the measurements.
pub fn page(machine: &str, m: &Measured) -> String {
    format!(
        "# Build and test times\n\n\
         Written by `cargo xtask build-times`, which measures them from an empty target folder; the \
         README's block is this page's section below, checked by `cargo xtask check-results`. \
         Figures for one machine — a loaded or a faster one differs.\n\n\
         ## What the README's two commands cost\n\n\
         Measured on {machine}, from an empty target folder:\n\n\
         | step | time | target folder after |\n|---|---|---|\n\
         | `cargo run --release -p case-study -- --out out/case-study`: the build | {} | {:.1} GB |\n\
         | … and the run (the case study and its studies) | {} | |\n\
         | `cargo test --workspace --release`: what it compiles beyond the run's build | {} | {:.1} GB |\n\
         | … and the tests themselves | {} | |\n\n\
         The test command compiles again {} of the {} dependencies the run command built (one \
         profile, and one feature set through the `workspace-hack` crate); what it adds is every \
         crate's test harnesses, examples and benches and their dev-dependencies.\n",
        minutes(m.run_build),
        m.size_after_run as f64 / 1e9,
        minutes(m.run),
        minutes(m.test_build),
        m.size_after_test as f64 / 1e9,
        minutes(m.test_run),
        if m.rebuilt.is_empty() {
            "none".to_owned()
        } else {
            format!("{} ({})", m.rebuilt.len(), m.rebuilt.join(", "))
        },
        m.run_crates,
    )
}

/// What was measured.
pub struct Measured {
    pub run_build: f64,
    pub run: f64,
    pub test_build: f64,
    pub test_run: f64,
    pub size_after_run: u64,
    pub size_after_test: u64,
    pub run_crates: usize,
    pub rebuilt: Vec<String>,
}

/// `cargo xtask build-times`.
pub fn build_times(args: &[String]) -> Result<(), String> {
    if let Some(a) = args.first() {
        return Err(format!(
            "`cargo xtask build-times` takes no arguments, got `{a}`"
        ));
    }
    let dir = target_dir().join("build-times");
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!("build-times: the run command's build, from nothing (minutes) …");
    let (run_build, run_crates) = timed(
        &[
            "build",
            "--release",
            "-p",
            "case-study",
            "--bin",
            "case-study",
        ],
        &dir,
    )?;
    let size_after_run = size(&dir);
    eprintln!("build-times: the run …");
    let start = Instant::now();
    let out = dir.join("out-case-study");
    let status = std::process::Command::new(dir.join("release/case-study"))
        .args(["--quiet", "--out"])
        .arg(&out)
        .current_dir(root())
        .status()
        .map_err(|e| format!("cannot run the case study: {e}"))?;
    if !status.success() {
        return Err(format!("the case study failed ({status})"));
    }
    let run = start.elapsed().as_secs_f64();
    eprintln!("build-times: the test command's build …");
    let (test_build, compiled) = timed(&["test", "--workspace", "--release", "--no-run"], &dir)?;
    let size_after_test = size(&dir);
    let rebuilt: Vec<String> = compiled
        .into_iter()
        .filter(|c| run_crates.contains(c))
        .collect();
    eprintln!("build-times: the tests …");
    let (test_run, _) = timed(&["test", "--workspace", "--release"], &dir)?;
    let m = Measured {
        run_build,
        run,
        test_build,
        test_run,
        size_after_run,
        size_after_test,
        run_crates: run_crates.len(),
        rebuilt,
    };
    let text = page(&machine(), &m);
    std::fs::write(root().join(PAGE), &text).map_err(|e| format!("cannot write {PAGE}: {e}"))?;
    print!("{text}");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_states_each_time_in_minutes_and_what_was_rebuilt() {
        let m = Measured {
            run_build: 754.4,
            run: 21.0,
            test_build: 301.0,
            test_run: 95.5,
            size_after_run: 1_500_000_000,
            size_after_test: 3_100_000_000,
            run_crates: 250,
            rebuilt: vec!["case-study".into()],
        };
        let p = page("a CPU, 2 logical cores", &m);
        assert!(p.contains("| 12 min 34 s | 1.5 GB |"), "{p}");
        assert!(p.contains("| 5 min 01 s | 3.1 GB |"), "{p}");
        assert!(
            p.contains("compiles again 1 (case-study) of the 250 dependencies"),
            "{p}"
        );
        assert!(p.contains("Measured on a CPU, 2 logical cores"), "{p}");
    }
}
