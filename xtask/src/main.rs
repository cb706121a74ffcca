//! `cargo xtask <command>`: project automation in plain Rust (std only). Heavy work is done by
//! release binaries of the workspace that these commands build and run.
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
  help                this text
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

fn montecarlo(args: &[String]) -> Result<(), String> {
    let mut build = cargo();
    build.args([
        "build",
        "--release",
        "--quiet",
        "-p",
        "case-study",
        "--bin",
        "montecarlo",
    ]);
    status(build)?;
    let mut run = Command::new(root().join("target/release/montecarlo"));
    run.args(args).current_dir(root());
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

fn bench() -> Result<(), String> {
    let mut c = cargo();
    c.args(["bench", "--workspace"]);
    status(c)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        None | Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            Ok(())
        }
        Some("montecarlo") => montecarlo(&args[1..]),
        Some("regen-snapshots") => regen_snapshots(),
        Some("bench") => bench(),
        Some(other) => Err(format!("unknown command `{other}`\n\n{HELP}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::from(2)
        }
    }
}
