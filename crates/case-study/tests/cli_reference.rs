//! `docs/cli.md`, the reference of every command-line flag and exit status, is the executables'
//! own `--help` (and the xtask's help text): a flag added, renamed or removed without the page
//! changing fails this test. `DSA_UPDATE_REFERENCE=1 cargo test --release -p case-study --test
//! cli_reference` (or `cargo xtask reference`) rewrites the page.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn help(exe: &str, args: &[&str]) -> String {
    let out = Command::new(exe)
        .args(args)
        .arg("--help")
        .output()
        .expect("runs");
    assert!(out.status.success(), "{exe} {args:?} --help failed");
    String::from_utf8_lossy(&out.stdout).trim_end().to_owned()
}

/// The xtask's help text, read from its source (a test cannot run cargo): the `HELP` string
/// constant, unescaped.
fn xtask_help() -> String {
    let src = std::fs::read_to_string(root().join("xtask/src/main.rs")).expect("xtask source");
    let start = src
        .find("const HELP: &str = \"\\\n")
        .expect("the HELP constant")
        + 22;
    let end = start + src[start..].find("\";\n").expect("its end");
    src[start..end]
        .replace("\\\\", "\u{0}")
        .replace("\\\"", "\"")
        .replace('\u{0}', "\\")
        .trim_end()
        .to_owned()
}

fn page() -> String {
    let mut s = String::from(
        "<!-- Written by `cargo xtask reference` from the executables' own --help; a test \
         (crates/case-study/tests/cli_reference.rs) fails when it is out of date. -->\n\n\
         # Command-line reference\n\n\
         Every flag and exit status of the project's executables, as their `--help` prints them. The \
         file formats they read are in [reference.md](reference.md). The ArduSub bridge's flags and \
         exit statuses are in its own [README](../crates/ardusub-bridge/README.md) (checked against \
         its `--help` by `crates/ardusub-bridge/tests/cli.rs`).\n",
    );
    let sections: [(&str, &str, &[&str]); 4] = [
        (
            "`case-study` — the paper's case study, or a scenario",
            env!("CARGO_BIN_EXE_case-study"),
            &[],
        ),
        (
            "`montecarlo` — a Monte Carlo sweep (what `cargo xtask montecarlo` runs)",
            env!("CARGO_BIN_EXE_montecarlo"),
            &[],
        ),
        (
            "`montecarlo merge` — combine shards",
            env!("CARGO_BIN_EXE_montecarlo"),
            &["merge"],
        ),
        (
            "`benchmark` — the back-to-back benchmark",
            env!("CARGO_BIN_EXE_benchmark"),
            &[],
        ),
    ];
    for (title, exe, args) in sections {
        s.push_str(&format!(
            "\n## {title}\n\n```text\n{}\n```\n",
            help(exe, args)
        ));
    }
    s.push_str(&format!(
        "\n## `cargo xtask` — the repository's tasks\n\n```text\n{}\n```\n",
        xtask_help()
    ));
    s
}

#[test]
fn the_command_line_reference_is_the_executables_help() {
    let want = page();
    let path = root().join("docs/cli.md");
    if std::env::var_os("DSA_UPDATE_REFERENCE").is_some() {
        std::fs::write(&path, &want).expect("write docs/cli.md");
        return;
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "docs/cli.md is out of date: run `cargo xtask reference` (first differing line: {:?})",
        have.lines()
            .zip(want.lines())
            .find(|(a, b)| a != b)
            .map_or_else(
                || "(one is a prefix of the other)".to_owned(),
                |(a, b)| format!("{a} ≠ {b}")
            )
    );
    // Every exit status the executables state is on the page.
    for needle in [
        "Exit status",
        "0 on success",
        "--scenario",
        "--shard",
        "--tune",
        "check-results",
    ] {
        assert!(want.contains(needle), "the page lacks {needle}");
    }
}
