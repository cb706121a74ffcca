//! Output folders: named after what they hold by default, and never overwritten by another run.
//!
//! A run writes a marker ([`MARKER`]) naming what it ran (the scenario's name and its input
//! files' content hashes). The same run again writes over its own folder; a folder holding
//! anything else — another scenario's results, or files without a marker — is moved aside to
//! `DIR.previous` (`DIR.previous-2`, … if that exists) first, and the caller says so on stderr.
//! Nothing is deleted.

use closed_loop::Scenario;
use std::path::{Path, PathBuf};

/// The marker file a run leaves in its output folder.
pub const MARKER: &str = ".dsa-run";

/// The default output folder: `out/<file stem>` for a file given on the command line (a
/// scenario or a sweep spec), `out/<name>` for the embedded default.
pub fn default_out(name: &str, file: Option<&Path>) -> PathBuf {
    match file.and_then(Path::file_stem) {
        Some(stem) => Path::new("out").join(stem),
        None => Path::new("out").join(name),
    }
}

/// What a run of `scenario` by the executable `program` writes in its marker.
pub fn identity(program: &str, scenario: &Scenario) -> String {
    let mut s = format!("{program}\nscenario: {}\n", scenario.spec().name);
    for input in scenario.inputs() {
        s.push_str(&format!("input: {} {}\n", input.name, input.hash));
    }
    s
}

/// How [`claim`] found the folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Claim {
    /// It did not exist, or was empty.
    Fresh,
    /// It holds an earlier run of the same thing: written over.
    Same,
    /// It held something else, now at this path.
    MovedAside(PathBuf),
}

/// Makes `out` the folder of the run `identity` (see the module docs).
///
/// # Errors
/// The folder cannot be read, moved or created, or the marker written.
pub fn claim(out: &Path, identity: &str) -> std::io::Result<Claim> {
    let mut claim = Claim::Fresh;
    if out.is_dir() {
        let marker = std::fs::read_to_string(out.join(MARKER)).ok();
        if marker.as_deref() == Some(identity) {
            claim = Claim::Same;
        } else if std::fs::read_dir(out)?.next().is_some() {
            let aside = (1..)
                .map(|n| {
                    let mut name = out.as_os_str().to_owned();
                    name.push(if n == 1 {
                        ".previous".to_owned()
                    } else {
                        format!(".previous-{n}")
                    });
                    PathBuf::from(name)
                })
                .find(|p| !p.exists())
                .unwrap_or_else(|| out.with_extension("previous"));
            std::fs::rename(out, &aside)?;
            claim = Claim::MovedAside(aside);
        }
    }
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join(MARKER), identity)?;
    Ok(claim)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dsa-folders-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_scenario_file_names_its_folder() {
        assert_eq!(
            default_out(
                "case-study",
                Some(Path::new("crates/x/scenarios/field.ron"))
            ),
            Path::new("out/field")
        );
        assert_eq!(default_out("case-study", None), Path::new("out/case-study"));
    }

    #[test]
    fn the_same_run_writes_over_its_folder_and_another_is_moved_aside() {
        let out = tmp("out");
        assert_eq!(claim(&out, "a\n").expect("claim"), Claim::Fresh);
        std::fs::write(out.join("report.md"), "a's report").expect("write");
        assert_eq!(claim(&out, "a\n").expect("claim"), Claim::Same);
        assert!(out.join("report.md").exists(), "kept for the same run");
        // Another run: a's folder is moved aside whole, b gets an empty one.
        let mut aside = out.as_os_str().to_owned();
        aside.push(".previous");
        let aside = PathBuf::from(aside);
        assert_eq!(
            claim(&out, "b\n").expect("claim"),
            Claim::MovedAside(aside.clone())
        );
        assert_eq!(
            std::fs::read_to_string(aside.join("report.md")).expect("moved"),
            "a's report"
        );
        assert!(!out.join("report.md").exists());
        // A third: the second place.
        std::fs::write(out.join("report.md"), "b's report").expect("write");
        match claim(&out, "c\n").expect("claim") {
            Claim::MovedAside(p) => assert!(p.to_string_lossy().ends_with(".previous-2"), "{p:?}"),
            other => panic!("{other:?}"),
        }
        // A folder of files without a marker is someone else's: moved aside too.
        let plain = tmp("plain");
        std::fs::create_dir_all(&plain).expect("mkdir");
        std::fs::write(plain.join("notes.txt"), "mine").expect("write");
        assert!(matches!(claim(&plain, "a\n"), Ok(Claim::MovedAside(_))));
        for d in [&out, &plain] {
            let _ = std::fs::remove_dir_all(d);
            for n in [".previous", ".previous-2"] {
                let mut p = d.as_os_str().to_owned();
                p.push(n);
                let _ = std::fs::remove_dir_all(PathBuf::from(p));
            }
        }
    }
}
