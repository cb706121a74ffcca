//! The feature set of every dependency is the same whether the workspace is tested as a whole
//! (`cargo test --workspace`, with every dev-dependency) or case-study or the Python package is
//! built alone (`cargo run -p case-study`, maturin): otherwise each of those rebuilds part of the
//! dependency set after the tests (the CI's time budget). Read off `cargo tree -e features`; a
//! dependency added with features of its own makes this fail and names what to add to this
//! crate's `Cargo.toml`.

use std::collections::BTreeMap;
use std::process::Command;

/// Package → its enabled features, in the tree `args` select.
fn features(args: &[&str]) -> BTreeMap<String, Vec<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../../Cargo.toml");
    let out = Command::new(cargo)
        .args(["tree", "--manifest-path", manifest, "--prefix", "none"])
        .args(["-f", "{p}|{f}"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Some((pkg, f)) = line.trim_end_matches(" (*)").split_once('|') else {
            continue;
        };
        let pkg = pkg.replace(" (proc-macro)", "");
        let entry = map.entry(pkg).or_default();
        for x in f.split(',').filter(|x| !x.is_empty()) {
            if !entry.iter().any(|e| e == x) {
                entry.push(x.to_owned());
            }
        }
        entry.sort();
    }
    map
}

#[test]
fn case_study_and_the_python_package_alone_resolve_the_workspace_features() {
    let workspace = features(&["--workspace", "-e", "normal,build,dev"]);
    assert!(workspace.len() > 100, "{} packages", workspace.len());
    let mut split = Vec::new();
    for package in ["case-study", "digital-sg-adaptive-py"] {
        let alone = features(&["-p", package, "-e", "normal,build"]);
        assert!(
            alone.keys().any(|k| k.starts_with("workspace-hack")),
            "{package} does not depend on workspace-hack"
        );
        for (pkg, f) in &alone {
            if let Some(w) = workspace.get(pkg)
                && w != f
            {
                split.push(format!(
                    "{package}: {pkg} has {f:?}, the workspace build {w:?}"
                ));
            }
        }
    }
    assert!(
        split.is_empty(),
        "add these features to crates/workspace-hack/Cargo.toml:\n{}",
        split.join("\n")
    );
}
