//! The documentation's code, as a user would run it.
//!
//! - **The tutorial** (`docs/tutorial.md`) is run as written: each RON block that starts with
//!   `// file: PATH` is written to PATH in a scratch folder, each vehicle file is loaded, and each
//!   shell command runs there with the built executables (`cargo run --release -p case-study
//!   [--bin B] -- ARGS` runs B with ARGS, `cargo xtask montecarlo ARGS` runs `montecarlo` with
//!   ARGS); every one must exit 0 and write what the page says it writes.
//! - **Every other command** of the README and `docs/` (shell blocks): the package, binary or
//!   example it names exists, each `--flag` it passes is one the executable's `--help` lists, each
//!   `cargo xtask` command is one the xtask knows, and each repository file it names exists.
//! - The Rust blocks of `docs/how-to/` are doctests of this crate (`src/lib.rs`); the Python
//!   blocks run in `crates/python/tests/test_docs.py`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The fenced blocks of a Markdown text with their language tag.
fn fenced(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if let Some(lang) = t.strip_prefix("```") {
            let indent = line.len() - t.len();
            let mut body = String::new();
            for l in lines.by_ref() {
                if l.trim_start().starts_with("```") {
                    break;
                }
                body.push_str(l.get(indent..).unwrap_or(l.trim_start()));
                body.push('\n');
            }
            out.push((lang.trim().to_owned(), body));
        }
    }
    out
}

/// The commands of a shell block: one per line, comments and blank lines dropped, environment
/// assignments in front kept apart.
fn commands(block: &str) -> Vec<Vec<String>> {
    block
        .lines()
        .map(|l| l.split(" #").next().unwrap_or(l).trim())
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(str::to_owned).collect())
        .collect()
}

/// What a `cargo …` command line runs.
#[derive(Debug, PartialEq)]
enum Cargo {
    /// `cargo run -p P [--bin B | --example E] -- ARGS`.
    Run {
        package: String,
        bin: Option<String>,
        example: Option<String>,
        args: Vec<String>,
    },
    /// `cargo xtask COMMAND ARGS`.
    Xtask(Vec<String>),
    /// Any other cargo command (build, test, bench): its package, if it names one.
    Other(Option<String>),
}

fn parse_cargo(words: &[String]) -> Option<Cargo> {
    let words: Vec<&str> = words
        .iter()
        .map(String::as_str)
        .skip_while(|w| w.contains('='))
        .collect();
    if words.first() != Some(&"cargo") {
        return None;
    }
    let (head, args) = match words.iter().position(|w| *w == "--") {
        Some(i) => (&words[1..i], words[i + 1..].to_vec()),
        None => (&words[1..], Vec::new()),
    };
    let value = |flag: &str| {
        head.iter()
            .position(|w| *w == flag)
            .and_then(|i| head.get(i + 1))
            .map(|s| (*s).to_owned())
    };
    Some(match head.first() {
        Some(&"xtask") => Cargo::Xtask(head[1..].iter().map(|s| (*s).to_owned()).collect()),
        Some(&"run") => Cargo::Run {
            package: value("-p").unwrap_or_else(|| "case-study".into()),
            bin: value("--bin"),
            example: value("--example"),
            args: args.into_iter().map(str::to_owned).collect(),
        },
        _ => Cargo::Other(value("-p")),
    })
}

fn exe(bin: &str) -> &'static str {
    match bin {
        "case-study" => env!("CARGO_BIN_EXE_case-study"),
        "montecarlo" => env!("CARGO_BIN_EXE_montecarlo"),
        "benchmark" => env!("CARGO_BIN_EXE_benchmark"),
        other => panic!("no executable `{other}` in case-study"),
    }
}

fn help(bin: &str) -> String {
    let out = Command::new(exe(bin)).arg("--help").output().expect("runs");
    assert!(out.status.success(), "{bin} --help failed");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The xtask's help text (its source: the test cannot run cargo).
fn xtask_help() -> String {
    std::fs::read_to_string(root().join("xtask/src/main.rs")).expect("xtask source")
}

fn pages() -> Vec<PathBuf> {
    let mut out = vec![root().join("README.md"), root().join("CONTRIBUTING.md")];
    let mut stack = vec![root().join("docs")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("docs").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Checks a command line without running it; returns what is wrong.
fn check_command(words: &[String], page: &str) -> Vec<String> {
    let mut problems = Vec::new();
    let line = words.join(" ");
    match parse_cargo(words) {
        Some(Cargo::Run {
            package,
            bin,
            example,
            args,
        }) => {
            let dir = root().join("crates").join(&package);
            if !dir.join("Cargo.toml").exists() {
                problems.push(format!("{page}: `{line}`: no package {package}"));
                return problems;
            }
            if let Some(e) = &example {
                if !dir.join("examples").join(format!("{e}.rs")).exists() {
                    problems.push(format!("{page}: `{line}`: no example {e} in {package}"));
                }
            } else if package == "case-study" {
                let bin = bin.as_deref().unwrap_or("case-study");
                let text = help(bin);
                for a in args.iter().filter(|a| a.starts_with("--")) {
                    let flag = a.split('=').next().unwrap_or(a);
                    if !text.contains(flag) {
                        problems.push(format!("{page}: `{line}`: {bin} has no flag {flag}"));
                    }
                }
            }
            for a in &args {
                check_path(a, page, &line, &mut problems);
            }
        }
        Some(Cargo::Xtask(args)) => {
            let text = xtask_help();
            if let Some(cmd) = args.first()
                && !text.contains(&format!("\n  {cmd}"))
            {
                problems.push(format!("{page}: `{line}`: no xtask command {cmd}"));
            }
            if args.first().map(String::as_str) == Some("montecarlo") {
                let text = help("montecarlo");
                for a in args.iter().skip(1).filter(|a| a.starts_with("--")) {
                    if !text.contains(a.as_str()) {
                        problems.push(format!("{page}: `{line}`: montecarlo has no flag {a}"));
                    }
                }
            }
            for a in &args {
                check_path(a, page, &line, &mut problems);
            }
        }
        Some(Cargo::Other(Some(p))) => {
            if !root().join("crates").join(&p).join("Cargo.toml").exists() && p != "xtask" {
                problems.push(format!("{page}: `{line}`: no package {p}"));
            }
        }
        Some(Cargo::Other(None)) | None => {
            for a in words {
                check_path(a, page, &line, &mut problems);
            }
        }
    }
    problems
}

/// A word that names a file of the repository (crates/…, scripts/…) must exist.
fn check_path(word: &str, page: &str, line: &str, problems: &mut Vec<String>) {
    let w = word.trim_matches(|c| c == '`' || c == '"' || c == '\'');
    if (w.starts_with("crates/") || w.starts_with("scripts/") || w.starts_with("docs/"))
        && !w.contains('*')
        && !root().join(w).exists()
    {
        problems.push(format!("{page}: `{line}`: no file {w}"));
    }
}

#[test]
fn every_command_of_the_readme_and_the_docs_names_what_exists() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for path in pages() {
        let text = std::fs::read_to_string(&path).expect("page");
        let page = path
            .strip_prefix(root())
            .unwrap_or(&path)
            .display()
            .to_string();
        for (lang, block) in fenced(&text) {
            if lang == "toml" {
                // Dependency lines: `name = { path = "crates/…", … }` names a package of that name.
                for line in block.lines().filter(|l| l.contains("path = \"")) {
                    let name = line.split('=').next().unwrap_or("").trim();
                    let path = line
                        .split("path = \"")
                        .nth(1)
                        .and_then(|r| r.split('"').next());
                    let manifest = path.map(|p| root().join(p).join("Cargo.toml"));
                    let ok = manifest
                        .and_then(|m| std::fs::read_to_string(m).ok())
                        .is_some_and(|t| t.contains(&format!("name = \"{name}\"")));
                    if !ok {
                        problems.push(format!("{page}: `{line}`: no package {name} there"));
                    }
                    checked += 1;
                }
                continue;
            }
            if lang != "sh" {
                continue;
            }
            for words in commands(&block) {
                checked += 1;
                problems.extend(check_command(&words, &page));
            }
        }
    }
    assert!(checked >= 30, "only {checked} commands found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn a_wrong_flag_a_missing_example_and_a_missing_file_are_caught() {
    // The check itself, on commands that must fail it.
    let w = |s: &str| s.split_whitespace().map(str::to_owned).collect::<Vec<_>>();
    assert!(
        check_command(
            &w("cargo run --release -p case-study -- --scenario x --no-studies"),
            "p"
        )
        .is_empty()
    );
    assert_eq!(
        check_command(
            &w("cargo run --release -p case-study -- --no-such-flag"),
            "p"
        )
        .len(),
        1
    );
    assert_eq!(
        check_command(
            &w("cargo run --release -p vehicle-dynamics --example nope"),
            "p"
        )
        .len(),
        1
    );
    assert_eq!(check_command(&w("cargo xtask frobnicate"), "p").len(), 1);
    assert_eq!(
        check_command(&w("bash scripts/slurm/nope.sh"), "p").len(),
        1
    );
    assert_eq!(
        check_command(
            &w("cargo xtask montecarlo --spec crates/case-study/scenarios/none.ron"),
            "p"
        )
        .len(),
        1
    );
}

#[test]
fn the_tutorial_runs_as_written() {
    let text = std::fs::read_to_string(root().join("docs/tutorial.md")).expect("tutorial");
    let dir = std::env::temp_dir().join(format!("dsa-tutorial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let blocks = fenced(&text);
    let mut files = 0;
    for (lang, body) in &blocks {
        if lang != "ron" {
            continue;
        }
        let first = body.lines().next().unwrap_or("");
        let Some(name) = first.strip_prefix("// file: ") else {
            panic!("a RON block of the tutorial without `// file: PATH`: {first}");
        };
        let path = dir.join(name.trim());
        std::fs::create_dir_all(path.parent().expect("parent")).expect("folder");
        std::fs::write(&path, body).expect("write");
        files += 1;
    }
    assert_eq!(files, 3, "the tutorial's vehicle, scenario and sweep files");
    // The vehicle loads (what the `free_motion` example does with it first).
    let vehicle = vehicle_dynamics::Vehicle::from_file(dir.join("mine/my_rov.ron"))
        .unwrap_or_else(|e| panic!("the tutorial's vehicle: {e}"));
    use vehicle_dynamics::VehicleModel;
    // The page says m + X_u̇ = 28 kg.
    assert!((vehicle.mass_matrix()[(0, 0)] - 28.0).abs() < 1e-12);
    let mut ran = 0;
    for (lang, body) in &blocks {
        if lang != "sh" {
            continue;
        }
        for words in commands(body) {
            let (bin, args) = match parse_cargo(&words) {
                Some(Cargo::Run {
                    package,
                    bin,
                    example: None,
                    args,
                }) if package == "case-study" => (bin.unwrap_or_else(|| "case-study".into()), args),
                Some(Cargo::Xtask(args))
                    if args.first().map(String::as_str) == Some("montecarlo") =>
                {
                    ("montecarlo".to_owned(), args[1..].to_vec())
                }
                // Another package's example: checked by the other test (it names what exists).
                _ => {
                    assert!(check_command(&words, "docs/tutorial.md").is_empty());
                    continue;
                }
            };
            let out = Command::new(exe(&bin))
                .args(&args)
                .current_dir(&dir)
                .output()
                .expect("runs");
            assert!(
                out.status.success(),
                "`{}` exited with {:?}:\n{}",
                words.join(" "),
                out.status.code(),
                String::from_utf8_lossy(&out.stderr)
            );
            ran += 1;
        }
    }
    assert_eq!(ran, 3, "the paper's case, the scenario and the sweep");
    // What the page says each writes.
    for f in [
        "out/paper/samples.csv",
        "out/paper/summary.json",
        "out/paper/fig3_eta.png",
        "out/inspect/samples.csv",
        "out/inspect_sweep/runs.csv",
        "out/inspect_sweep/summary.json",
        "out/inspect_sweep/residuals.png",
        "out/inspect_sweep/envelope.png",
    ] {
        assert!(dir.join(f).is_file(), "the tutorial's {f} was not written");
    }
    let runs = std::fs::read_to_string(dir.join("out/inspect_sweep/runs.csv")).expect("runs.csv");
    assert_eq!(runs.lines().count(), 41, "a header and the spec's 40 runs");
    assert!(
        !runs.contains("diverged"),
        "a tutorial sweep run diverged:\n{runs}"
    );
    // What the page's figures show: every run falls to its sensors' floor within ~5 s and stays
    // there; the sweep says so (it said 0.75 against a fixed band below the noise).
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("out/inspect_sweep/summary.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(summary["success_rate"], 1.0, "{summary}");
    let p95 = summary["transient"]["p95"]
        .as_f64()
        .expect("a p95 transient");
    assert!(p95 < 8.0, "transient p95 {p95} s");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The vehicle file's error messages the docs show (`bad.ron: …` lines of text blocks), each
/// produced by loading a file broken the way the message says; `…` in a shown message stands for
/// any text.
#[test]
fn the_error_messages_the_docs_show_are_the_loaders() {
    let good = std::fs::read_to_string(
        root().join("crates/vehicle-dynamics/vehicles/bluerov2_heavy_vonbenzon2022.ron"),
    )
    .expect("vehicle");
    let t4 = "(position: (-0.156, -0.111,  0.085), direction: ( 0.707, -0.707, 0.0)";
    assert!(good.contains(t4), "T4 as the test expects it");
    let broken = |field: &str| -> String {
        match field {
            "linear_damping" => good.replace(
                "linear_damping: Diagonal((13.7, 0.0, 33.0, 0.0, 0.8, 0.0))",
                "linear_damping: Diagonal((13.7, 0.0, 33.0, -5.0, 0.8, 0.0))",
            ),
            "thrusters[3].direction" => good.replace(
                t4,
                "(position: (-0.156, -0.111,  0.085), direction: ( 0.0, 0.0, 0.0)",
            ),
            // Every thruster along x: no sway, heave, roll or yaw.
            "thrusters" => {
                let mut s = good.clone();
                for d in [
                    "(-0.707,  0.707, 0.0)",
                    "(-0.707, -0.707, 0.0)",
                    "( 0.707,  0.707, 0.0)",
                    "( 0.707, -0.707, 0.0)",
                    "(0.0, 0.0, 1.0)",
                ] {
                    s = s.replace(&format!("direction: {d}"), "direction: (1.0, 0.0, 0.0)");
                }
                s
            }
            other => panic!("no broken file for field `{other}`"),
        }
    };
    let dir = std::env::temp_dir().join(format!("dsa-doc-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch");
    let path = dir.join("bad.ron");
    let mut seen = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).expect("page");
        for (lang, body) in fenced(&text) {
            if lang != "text" {
                continue;
            }
            for shown in body.lines().filter(|l| l.starts_with("bad.ron: field `")) {
                let field = shown["bad.ron: field `".len()..]
                    .split('`')
                    .next()
                    .expect("field");
                assert_ne!(broken(field), good, "the file for `{field}` is not broken");
                std::fs::write(&path, broken(field)).expect("write");
                let err = vehicle_dynamics::Vehicle::from_file(&path)
                    .err()
                    .unwrap_or_else(|| panic!("the file broken at `{field}` loaded"))
                    .to_string();
                let got = err.replace(&path.display().to_string(), "bad.ron");
                let parts: Vec<&str> = shown.split('…').collect();
                let mut at = 0;
                let mut ok = got.starts_with(parts[0]);
                for part in &parts {
                    match got[at..].find(part) {
                        Some(i) => at += i + part.len(),
                        None => ok = false,
                    }
                }
                ok &= got.ends_with(parts[parts.len() - 1]);
                assert!(
                    ok,
                    "{}: shown\n  {shown}\nbut the loader says\n  {got}",
                    page.display()
                );
                seen += 1;
            }
        }
    }
    assert!(seen >= 4, "only {seen} messages checked");
    let _ = std::fs::remove_dir_all(&dir);
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push(slug(line.trim_start_matches('#')));
        }
    }
    out
}

/// Every relative link of the README and the docs names a file that exists, and an anchor a
/// heading of it.
#[test]
fn every_relative_link_of_the_readme_and_the_docs_resolves() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).expect("page");
        let dir = page.parent().expect("folder");
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = &rest[..end];
            if target.starts_with("http") || target.contains(' ') || target.is_empty() {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let path = if file.is_empty() {
                page.clone()
            } else {
                dir.join(file)
            };
            checked += 1;
            if !path.exists() {
                problems.push(format!(
                    "{}: link to {target}: no such file",
                    page.display()
                ));
                continue;
            }
            if !anchor.is_empty() && path.extension().is_some_and(|e| e == "md") {
                let other = std::fs::read_to_string(&path).expect("linked page");
                if !anchors(&other).iter().any(|a| a == anchor) {
                    problems.push(format!(
                        "{}: link to {target}: no such heading",
                        page.display()
                    ));
                }
            }
        }
    }
    assert!(checked >= 40, "only {checked} links");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_slurm_how_tos_by_hand_recipe_runs_as_written() {
    // Issue 35 item 7: the recipe ran one shard, then the merge refused the set. Run the page's
    // block as written, `cargo xtask montecarlo` being the montecarlo executable it builds and
    // runs, in a scratch folder instead of the checkout's out/.
    let page = std::fs::read_to_string(root().join("docs/how-to/slurm.md")).expect("page");
    let after = page.split("by hand").nth(1).expect("the by-hand recipe");
    let (_, block) = fenced(after)
        .into_iter()
        .find(|(lang, _)| lang == "sh")
        .expect("its sh block");
    assert!(block.contains("merge"), "{block}");
    let dir = std::env::temp_dir().join(format!("dsa-slurm-recipe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let script = block.replace("cargo xtask montecarlo", exe("montecarlo"));
    let out = Command::new("bash")
        .arg("-ec")
        .arg(&script)
        .current_dir(&dir)
        .output()
        .expect("bash runs");
    assert!(
        out.status.success(),
        "{script}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = dir.join("out/mc/merged/summary.json");
    assert!(summary.exists(), "no {}", summary.display());
    let _ = std::fs::remove_dir_all(&dir);
}
