//! `cargo xtask check-results DIR`: the benchmark's numbers in `docs/benchmark-results.md` and in
//! the README are the ones the benchmark writes. DIR is a benchmark output folder (`compact.md`
//! and `ideal_loop_tuned/compact.md`); CI runs the benchmark and then this check, so no number of
//! those tables is copied by hand.

use crate::root;
use std::path::Path;

/// The table rows (lines starting with `|`) of a Markdown text.
fn rows(text: &str) -> Vec<&str> {
    text.lines().filter(|l| l.starts_with('|')).collect()
}

/// The part of `text` from the line `start` to the next line starting with `stop` (or the end).
fn section<'a>(text: &'a str, start: &str, stop: &str) -> Option<&'a str> {
    let i = text.find(start)?;
    let rest = &text[i + start.len()..];
    let end = rest.find(stop).unwrap_or(rest.len());
    Some(&rest[..end])
}

/// What differs: the rows of `claimed` that `produced` does not have, and, when `all`, the rows of
/// `produced` missing from `claimed`.
pub fn compare(claimed: &str, produced: &str, all: bool, what: &str) -> Vec<String> {
    let have = rows(produced);
    let said = rows(claimed);
    let mut out: Vec<String> = said
        .iter()
        .filter(|r| !have.contains(r))
        .map(|r| format!("{what}: not in the benchmark's output: {r}"))
        .collect();
    if all {
        out.extend(
            have.iter()
                .filter(|r| !said.contains(r))
                .map(|r| format!("{what}: missing: {r}")),
        );
    }
    out
}

pub const PAGE: &str = "docs/benchmark-results.md";

pub fn check_results(args: &[String]) -> Result<(), String> {
    let [dir] = args else {
        return Err("usage: cargo xtask check-results DIR (a benchmark output folder)".into());
    };
    let dir = Path::new(dir);
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let field = read(&dir.join("compact.md"))?;
    let ideal = read(&dir.join("ideal_loop_tuned/compact.md"))?;
    let page = read(&root().join(PAGE))?;
    let readme = read(&root().join("README.md"))?;
    let mut problems = Vec::new();
    let field_part = section(&page, "## Field-tuned gains", "## Ideal-loop-tuned")
        .ok_or_else(|| format!("{PAGE}: no `## Field-tuned gains` section"))?;
    let ideal_part = section(&page, "## Ideal-loop-tuned", "\n## ")
        .ok_or_else(|| format!("{PAGE}: no `## Ideal-loop-tuned` section"))?;
    problems.extend(compare(field_part, &field, true, PAGE));
    problems.extend(compare(ideal_part, &ideal, true, PAGE));
    // The README's benchmark tables are rows of the field-tuned output.
    let bench = section(&readme, "## Back-to-back benchmark", "\n## ")
        .ok_or("README.md: no `## Back-to-back benchmark` section")?;
    problems.extend(compare(
        bench,
        &field,
        false,
        "README.md, benchmark section",
    ));
    if problems.is_empty() {
        println!(
            "{PAGE} and the README's benchmark tables are the benchmark's output ({} rows)",
            rows(field_part).len() + rows(ideal_part).len() + rows(bench).len()
        );
        Ok(())
    } else {
        Err(format!(
            "{} row(s) differ from the benchmark's output (regenerate the page from {}):\n{}",
            problems.len(),
            dir.display(),
            problems.join("\n")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_changed_or_missing_row_is_reported() {
        let produced = "| a | 1 |\n|---|---|\n| b | 2 |\nText.\n";
        assert!(compare("| a | 1 |\n|---|---|\n| b | 2 |\n", produced, true, "p").is_empty());
        let edited = compare("| a | 1 |\n|---|---|\n| b | 3 |\n", produced, true, "p");
        assert_eq!(
            edited,
            vec![
                "p: not in the benchmark's output: | b | 3 |".to_owned(),
                "p: missing: | b | 2 |".to_owned()
            ]
        );
        // A subset is fine where only claimed rows are checked (the README's selection).
        assert!(compare("| b | 2 |\n", produced, false, "r").is_empty());
        assert_eq!(compare("| b | 2 |\n", produced, true, "r").len(), 2);
    }

    #[test]
    fn sections_end_at_the_next_heading() {
        let text = "# T\n## A\n| x |\n## B\n| y |\n";
        assert_eq!(section(text, "## A", "\n## "), Some("\n| x |"));
        assert_eq!(section(text, "## B", "\n## "), Some("\n| y |\n"));
        assert_eq!(section(text, "## C", "\n## "), None);
    }
}
