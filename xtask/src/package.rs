//! `cargo xtask package`: the library crates as a registry would see them.
//!
//! 1. `cargo publish --dry-run` of every library crate (all but `case-study` and `xtask`, which
//!    are `publish = false`): metadata, licence files, readme, versioned path dependencies.
//! 2. Unpack the `.crate` files into `target/unpacked/`, a workspace of the unpacked sources whose
//!    `[patch.crates-io]` points each crate at the others' unpacked sources (they are not on
//!    crates.io yet), and run their tests there in release: every test, example and doctest must
//!    pass with only what the package contains (no `../../fixtures`).
//! 3. The `no_std` builds, on the unpacked sources: `sg-adaptive` (and the crates under it)
//!    without default features, with no `std` feature enabled anywhere in its dependency tree;
//!    `vehicle-dynamics` without default features, with neither serde nor ron in its tree.
use crate::{cargo, root, status, target_dir};
use std::path::Path;
use std::process::Command;

/// The crates published, in dependency order.
pub const PUBLISHED: [&str; 12] = [
    "vehicle-kinematics",
    "state-estimation",
    "rk-integrators",
    "thruster-allocation",
    "vehicle-dynamics",
    "ab-model",
    "ab-sampled",
    "sg-adaptive",
    "control-law",
    "figures",
    "closed-loop",
    "monte-carlo",
];

fn version() -> Result<String, String> {
    let text = std::fs::read_to_string(root().join("Cargo.toml"))
        .map_err(|e| format!("cannot read Cargo.toml: {e}"))?;
    text.lines()
        .find_map(|l| {
            let v = l.trim().strip_prefix("version = \"")?;
            Some(v.strip_suffix('"')?.to_owned())
        })
        .ok_or_else(|| "no `version = \"…\"` in the workspace Cargo.toml".to_owned())
}

/// The workspace manifest of the unpacked crates.
pub fn unpacked_manifest(dirs: &[(String, String)]) -> String {
    let members: Vec<String> = dirs.iter().map(|(_, d)| format!("    \"{d}\",")).collect();
    let patches: Vec<String> = dirs
        .iter()
        .map(|(n, d)| format!("{n} = {{ path = \"{d}\" }}"))
        .collect();
    format!(
        "# Written by `cargo xtask package`: the published crates, unpacked from their .crate files.\n\
         [workspace]\nresolver = \"3\"\nmembers = [\n{}\n]\n\n\
         # Not on crates.io yet: each crate finds the others' unpacked sources.\n\
         [patch.crates-io]\n{}\n\n\
         # The repository's release profile, so that the dependencies built for it are reused.\n\
         [profile.release]\ndebug = \"line-tables-only\"\n",
        members.join("\n"),
        patches.join("\n")
    )
}

/// The features enabled on any package of `cargo tree -e normal -f '{p} [{f}]'` output whose
/// feature list holds `feature`.
pub fn packages_with_feature(tree: &str, feature: &str) -> Vec<String> {
    tree.lines()
        .filter_map(|l| {
            let open = l.rfind('[')?;
            let close = l[open..].find(']')? + open;
            let features = &l[open + 1..close];
            features.split(',').any(|f| f.trim() == feature).then(|| {
                l.trim_start_matches(|c: char| !c.is_alphanumeric())
                    .to_owned()
            })
        })
        .collect()
}

fn run_in(dir: &Path, args: &[&str]) -> Result<String, String> {
    let mut c = cargo();
    c.current_dir(dir)
        .args(args)
        .env("CARGO_TARGET_DIR", target_dir());
    let out = c.output().map_err(|e| format!("cannot run {c:?}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{c:?} failed ({}):\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Builds `krate` of the unpacked workspace without its default features and returns its normal
/// dependency tree without the tree drawing (`cargo tree --prefix none -f FORMAT`).
fn build_without_default_features(
    unpacked: &Path,
    krate: &str,
    format: &str,
) -> Result<String, String> {
    let without = ["-p", krate, "--no-default-features"];
    run_in(unpacked, &[&["build", "--release"][..], &without].concat())?;
    run_in(
        unpacked,
        &[
            &["tree", "-e", "normal", "--prefix", "none", "-f", format][..],
            &without,
        ]
        .concat(),
    )
}

// Long by design: the release checklist in the order it runs (dry-run publish, unpack, test,
// no_std build, the std-feature audit, lints); splitting it would scatter one sequence.
pub fn package(args: &[String]) -> Result<(), String> {
    if let Some(a) = args.first() {
        return Err(format!(
            "`cargo xtask package` takes no arguments, got `{a}`"
        ));
    }
    let excluded = [
        "--exclude",
        "case-study",
        "--exclude",
        "xtask",
        "--exclude",
        "digital-sg-adaptive-py",
        // Unpublished until a wet test; the program depends on its library by path only.
        "--exclude",
        "ardusub-link",
        "--exclude",
        "ardusub-bridge",
    ];
    println!("== cargo publish --dry-run (library crates)");
    let mut c = cargo();
    c.args([
        "publish",
        "--dry-run",
        "--workspace",
        "--no-verify",
        "--allow-dirty",
    ])
    .args(excluded);
    status(c)?;
    // `cargo package` writes the archives to target/package/<name>-<version>.crate.
    let mut c = cargo();
    c.args(["package", "--workspace", "--no-verify", "--allow-dirty"])
        .args(excluded)
        .arg("--quiet");
    status(c)?;

    let version = version()?;
    let unpacked = target_dir().join("unpacked");
    if unpacked.exists() {
        std::fs::remove_dir_all(&unpacked)
            .map_err(|e| format!("cannot clear {}: {e}", unpacked.display()))?;
    }
    std::fs::create_dir_all(&unpacked)
        .map_err(|e| format!("cannot create {}: {e}", unpacked.display()))?;
    let mut dirs = Vec::new();
    for name in PUBLISHED {
        let archive = target_dir()
            .join("package")
            .join(format!("{name}-{version}.crate"));
        let mut tar = Command::new("tar");
        // `--touch`: the files get the time of extraction, not the archive's, so that cargo
        // rebuilds the unpacked sources instead of trusting a previous build's fingerprints.
        tar.arg("-xzf")
            .arg(&archive)
            .arg("--touch")
            .arg("-C")
            .arg(&unpacked);
        status(tar)?;
        dirs.push((name.to_owned(), format!("{name}-{version}")));
    }
    let manifest = unpacked.join("Cargo.toml");
    std::fs::write(&manifest, unpacked_manifest(&dirs))
        .map_err(|e| format!("cannot write {}: {e}", manifest.display()))?;
    // The repository's lock file: the same dependency versions as the tests of the repository.
    std::fs::copy(root().join("Cargo.lock"), unpacked.join("Cargo.lock"))
        .map_err(|e| format!("cannot copy Cargo.lock: {e}"))?;

    println!(
        "== the unpacked crates' tests (release), in {}",
        unpacked.display()
    );
    let mut c = cargo();
    c.current_dir(&unpacked)
        .args(["test", "--release", "--workspace"])
        .env("CARGO_TARGET_DIR", target_dir());
    status(c)?;

    println!(
        "== no_std: sg-adaptive (and state-estimation, ab-model, vehicle-kinematics) without default features"
    );
    let tree = build_without_default_features(&unpacked, "sg-adaptive", "{p} [{f}]")?;
    let with_std = packages_with_feature(&tree, "std");
    if !with_std.is_empty() {
        return Err(format!(
            "the no_std build of sg-adaptive enables `std` on: {}",
            with_std.join("; ")
        ));
    }
    println!("no package in sg-adaptive's no_std tree enables `std`");
    // Lints (and the MSRV lint) on the no_std code paths too, in the repository (clippy's
    // check build is the one CI's clippy step made).
    let mut c = cargo();
    c.args([
        "clippy",
        "-q",
        "-p",
        "sg-adaptive",
        "-p",
        "ab-model",
        "-p",
        "vehicle-kinematics",
        "-p",
        "vehicle-dynamics",
        "-p",
        "thruster-allocation",
        "--no-default-features",
        "--",
        "-D",
        "warnings",
    ]);
    status(c)?;

    println!("== vehicle-dynamics without default features (no serde, no ron)");
    let tree = build_without_default_features(&unpacked, "vehicle-dynamics", "{p}")?;
    let file_crates: Vec<&str> = tree
        .lines()
        .filter(|l| {
            l.starts_with("serde ") || l.starts_with("ron ") || l.starts_with("serde_core ")
        })
        .collect();
    if !file_crates.is_empty() {
        return Err(format!(
            "vehicle-dynamics without default features still depends on: {}",
            file_crates.join("; ")
        ));
    }
    println!(
        "package ok: {} crates published (dry run), tested unpacked, no_std built",
        PUBLISHED.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_feature_scan_finds_std_wherever_it_is_in_the_list() {
        let tree = "sg-adaptive v0.1.0 (/x) []\n├── nalgebra v0.35.0 [libm,macros]\n│   └── num-traits v0.2.19 [libm,std]\n└── serde v1.0.230 [alloc,derive,std_thing]\n";
        assert_eq!(
            packages_with_feature(tree, "std"),
            vec!["num-traits v0.2.19 [libm,std]"]
        );
        assert!(packages_with_feature(tree, "macro").is_empty());
    }

    #[test]
    fn the_unpacked_workspace_patches_every_published_crate() {
        let dirs: Vec<(String, String)> = PUBLISHED
            .iter()
            .map(|n| (n.to_string(), format!("{n}-0.1.0")))
            .collect();
        let m = unpacked_manifest(&dirs);
        for n in PUBLISHED {
            assert!(
                m.contains(&format!("{n} = {{ path = \"{n}-0.1.0\" }}")),
                "{m}"
            );
            assert!(m.contains(&format!("\"{n}-0.1.0\",")), "{m}");
        }
    }

    /// Every workspace member that is not `publish = false` is in PUBLISHED, and the other way.
    #[test]
    fn the_published_list_is_the_workspace_less_the_unpublished_crates() {
        let mut publishable = Vec::new();
        for entry in std::fs::read_dir(root().join("crates")).expect("crates/") {
            let dir = entry.expect("entry").path();
            let toml = std::fs::read_to_string(dir.join("Cargo.toml")).expect("Cargo.toml");
            if !toml.contains("publish = false") {
                publishable.push(
                    dir.file_name()
                        .expect("name")
                        .to_string_lossy()
                        .into_owned(),
                );
            }
        }
        publishable.sort();
        let mut listed: Vec<String> = PUBLISHED.iter().map(|s| s.to_string()).collect();
        listed.sort();
        assert_eq!(publishable, listed);
    }

    fn read(path: &str) -> String {
        std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
    }

    /// What a registry shows of each library crate: licence files (the root's, byte for byte),
    /// a README, the metadata fields, and no placeholder repository.
    #[test]
    fn every_published_crate_has_its_licences_readme_and_metadata() {
        let (mit, apache) = (read("LICENSE-MIT"), read("LICENSE-APACHE"));
        assert!(mit.contains("Permission is hereby granted") && apache.contains("Apache License"));
        for name in PUBLISHED {
            let dir = format!("crates/{name}");
            assert_eq!(read(&format!("{dir}/LICENSE-MIT")), mit, "{name}");
            assert_eq!(read(&format!("{dir}/LICENSE-APACHE")), apache, "{name}");
            let readme = read(&format!("{dir}/README.md"));
            assert!(
                readme.starts_with(&format!("# {name}\n")),
                "{name}: README title"
            );
            assert!(
                readme.contains("```rust"),
                "{name}: README without an example"
            );
            let toml = read(&format!("{dir}/Cargo.toml"));
            for field in [
                "description = ",
                "keywords = ",
                "categories = ",
                "readme = \"README.md\"",
            ] {
                assert!(toml.contains(field), "{name}: no `{field}`");
            }
            assert!(
                !toml.contains("repository"),
                "{name}: a repository field before there is one"
            );
            // The README is compiled as doctests of the crate.
            let lib = read(&format!("{dir}/src/lib.rs"));
            assert!(
                lib.contains("include_str!(\"../README.md\")"),
                "{name}: README not doctested"
            );
        }
        assert!(!read("Cargo.toml").contains("example.invalid"));
        assert!(read("crates/case-study/Cargo.toml").contains("publish = false"));
    }

    /// The repository's fixtures are the vehicles shipped in vehicle-dynamics.
    #[test]
    fn the_fixture_vehicles_are_the_shipped_presets() {
        let shipped = root().join("crates/vehicle-dynamics/vehicles");
        let mut names: Vec<_> = std::fs::read_dir(&shipped)
            .expect("vehicles/")
            .map(|e| e.expect("entry").file_name())
            .collect();
        names.sort();
        assert_eq!(names.len(), 3);
        for n in names {
            let a = std::fs::read(shipped.join(&n)).expect("shipped");
            let b = std::fs::read(root().join("fixtures/vehicles").join(&n)).expect("fixture");
            assert_eq!(a, b, "{n:?}");
        }
    }

    /// The root README's library example is the one doctested in sg-adaptive's README.
    #[test]
    fn the_readme_library_example_is_the_doctested_one() {
        let block = |text: &str| -> String {
            let start = text
                .find("```rust\nuse ab_sampled::ExactSampler;")
                .expect("the example");
            let end = text[start + 7..].find("```").expect("its end") + start + 7;
            text[start..end]
                .lines()
                .filter(|l| !l.starts_with("# "))
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert_eq!(
            block(&read("README.md")),
            block(&read("crates/sg-adaptive/README.md"))
        );
    }
}
