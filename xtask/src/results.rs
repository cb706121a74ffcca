//! `cargo xtask check-results --case-study DIR --benchmark DIR [--sampled-data FILE] [--update]`: every result the
//! documentation shows is what the binaries write. DIR are the output folders of
//! `cargo run --release -p case-study -- --out DIR` and of the benchmark; CI runs both and then
//! this check, so no number of a results page, of a generated block or of the README's figure is
//! copied by hand.
//!
//! What is checked:
//! - **Results pages** (`docs/results/`): `case-study.md` is the case study's `report.md` under a
//!   header; `benchmark.md` holds the benchmark's two `compact.md` (field-tuned and ideal-loop-tuned)
//!   under its `## Field-tuned gains` and `## Ideal-loop-tuned gains` headings; `sampled-data.md`,
//!   from its first `## ` heading on, is FILE, the output of `cargo run --release -p ab-sampled
//!   --example convergence`.
//! - **Generated blocks** in the README and the hand-written pages of `docs/`: the text between
//!   `<!-- generated: SOURCE FILE, section "HEADING" -->` and `<!-- end generated -->` is that section
//!   of that output file (SOURCE `case-study` or `benchmark`; `repository` for a page of the
//!   repository an xtask writes from its measurements, `docs/build-times.md`).
//! - **Figures**: `docs/figures/NAME.png` is the case study's `NAME.png`, byte for byte.
//! - **Numbers in prose**: every number in scientific notation (`2.5e-3`) in the README and the
//!   hand-written pages, outside generated blocks, occurs in some output file (a result quoted in
//!   prose must be one the binaries print).
//!
//! `--update` rewrites the pages, the blocks and the figures from the folders instead of failing.

use crate::root;
use std::path::{Path, PathBuf};

/// The table rows (lines starting with `|`) of a Markdown text.
fn rows(text: &str) -> Vec<&str> {
    text.lines().filter(|l| l.starts_with('|')).collect()
}

/// The body of the Markdown section headed exactly `heading` (any level): from the line after the
/// heading to the next heading of the same or a higher level, trimmed.
pub fn md_section<'a>(text: &'a str, heading: &str) -> Option<&'a str> {
    let mut offset = 0;
    let mut start = None;
    let mut level = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim_end();
        let hashes = t.chars().take_while(|c| *c == '#').count();
        let is_heading = hashes > 0 && t[hashes..].starts_with(' ');
        match start {
            None if is_heading && t[hashes..].trim() == heading => {
                start = Some(offset + line.len());
                level = hashes;
            }
            Some(s) if is_heading && hashes <= level => return Some(text[s..offset].trim()),
            _ => {}
        }
        offset += line.len();
    }
    start.map(|s| text[s..].trim())
}

/// What differs: the rows of `claimed` that `produced` does not have, and the rows of `produced`
/// missing from `claimed`.
pub fn compare(claimed: &str, produced: &str, what: &str) -> Vec<String> {
    let have = rows(produced);
    let said = rows(claimed);
    let mut out: Vec<String> = said
        .iter()
        .filter(|r| !have.contains(r))
        .map(|r| format!("{what}: not in the output: {r}"))
        .collect();
    out.extend(
        have.iter()
            .filter(|r| !said.contains(r))
            .map(|r| format!("{what}: missing: {r}")),
    );
    out
}

/// A generated block: where its text starts and ends in the page, and what it names.
#[derive(Debug, PartialEq)]
pub struct Block {
    /// Byte range of the block's text (between the two markers).
    pub range: std::ops::Range<usize>,
    /// `case-study` or `benchmark`.
    pub source: String,
    /// The output file, relative to the source's folder.
    pub file: String,
    /// The section's heading.
    pub heading: String,
}

const OPEN: &str = "<!-- generated: ";
const CLOSE: &str = "<!-- end generated -->";

/// The generated blocks of a page.
pub fn blocks(page: &str) -> Result<Vec<Block>, String> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = page[from..].find(OPEN) {
        let at = from + i;
        // A marker starts a line; a mention of one in prose (`<!-- generated: … -->`) does not.
        if at > 0 && page.as_bytes()[at - 1] != b'\n' {
            from = at + OPEN.len();
            continue;
        }
        let line_end = page[at..]
            .find("-->")
            .map(|j| at + j)
            .ok_or("a generated marker without `-->`")?;
        let spec = page[at + OPEN.len()..line_end].trim();
        let parse = || -> Option<(String, String, String)> {
            let (source, rest) = spec.split_once(' ')?;
            let (file, rest) = rest.split_once(", section \"")?;
            let heading = rest.strip_suffix('"')?;
            Some((source.to_owned(), file.to_owned(), heading.to_owned()))
        };
        let (source, file, heading) = parse().ok_or_else(|| {
            format!("malformed marker `{spec}` (want: SOURCE FILE, section \"HEADING\")")
        })?;
        let body = line_end + 3;
        let end = page[body..]
            .find(CLOSE)
            .map(|j| body + j)
            .ok_or_else(|| format!("`{spec}`: no `{CLOSE}`"))?;
        out.push(Block {
            range: body..end,
            source,
            file,
            heading,
        });
        from = end + CLOSE.len();
    }
    Ok(out)
}

/// The page with its generated blocks and its fenced code blocks removed: the hand-written
/// prose. (Code blocks are commands, files and example messages; the commands and files are run
/// or checked by `crates/case-study/tests/docs.rs`.)
fn prose(page: &str) -> Result<String, String> {
    let mut text = String::new();
    let mut last = 0;
    for b in blocks(page)? {
        text.push_str(&page[last..b.range.start]);
        last = b.range.end;
    }
    text.push_str(&page[last..]);
    let mut out = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            out.push_str(line);
            out.push('\n');
        }
    }
    Ok(out)
}

/// The numbers in scientific notation of a text (`2.5e-3`, `1e-13`, `3.0e+2`), outside code spans
/// of the form `` `…` `` that hold no result.
pub fn scientific_numbers(text: &str) -> Vec<String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'.'));
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j < b.len() && b[j] == b'.' && j + 1 < b.len() && b[j + 1].is_ascii_digit() {
            j += 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
        }
        if j < b.len() && b[j] == b'e' {
            let mut k = j + 1;
            if k < b.len() && (b[k] == b'-' || b[k] == b'+') {
                k += 1;
            }
            let digits = k;
            while k < b.len() && b[k].is_ascii_digit() {
                k += 1;
            }
            if k > digits && (k == b.len() || !b[k].is_ascii_alphabetic()) {
                out.push(text[i..k].to_owned());
                i = k;
                continue;
            }
        }
        i = j.max(i + 1);
    }
    out
}

/// The hand-written pages whose prose and blocks are checked: the README and `docs/**/*.md` but
/// the generated ones (`docs/results/`, `docs/reference.md`, `docs/cli.md`), the derivation, whose
/// numbers are the method's (analytic values, the ablations it records with the commands that give
/// them), and `docs/performance.md`, a dated log of wall-clock and instruction measurements on a
/// named machine (the instruction counts are checked by `cargo xtask bench --instructions`).
fn pages() -> Vec<PathBuf> {
    let mut out = vec![root().join("README.md")];
    let mut stack = vec![root().join("docs")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n != "results") {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|e| e == "md")
                && !p.ends_with("reference.md")
                && !p.ends_with("cli.md")
                && !p.ends_with("performance.md")
                && !p.ends_with("derivation.md")
            {
                out.push(p);
            }
        }
    }
    out
}

/// The output files of a folder (recursively), as (path relative to it, text).
fn outputs(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .extension()
                .is_some_and(|x| x == "md" || x == "json" || x == "csv")
                && let Ok(text) = std::fs::read_to_string(&p)
            {
                let rel = p.strip_prefix(dir).unwrap_or(&p).display().to_string();
                out.push((rel, text));
            }
        }
    }
    out.sort();
    out
}

pub const CASE_STUDY_PAGE: &str = "docs/results/case-study.md";
pub const BENCHMARK_PAGE: &str = "docs/results/benchmark.md";
pub const SAMPLED_DATA_PAGE: &str = "docs/results/sampled-data.md";
const FIGURES: &str = "docs/figures";

fn read(p: &Path) -> Result<String, String> {
    std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))
}

fn write(p: &Path, text: &[u8]) -> Result<(), String> {
    std::fs::write(p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))
}

/// The header of `case-study.md` and the report under it, its links to the figures beside the
/// report (`[x.png](x.png)`, not in the repository) as the figures' names; the one figure
/// `docs/figures/` holds is linked there.
fn case_study_page(report: &str) -> String {
    let mut body = String::with_capacity(report.len());
    let mut rest = report;
    while let Some(i) = rest.find("](") {
        let Some(open) = rest[..i].rfind('[') else {
            break;
        };
        let Some(len) = rest[i + 2..].find(')') else {
            break;
        };
        let (text, target) = (&rest[open + 1..i], &rest[i + 2..i + 2 + len]);
        body.push_str(&rest[..open]);
        if text == target && target.ends_with(".png") && !target.contains('/') {
            if root().join(FIGURES).join(target).is_file() {
                body.push_str(&format!("[{text}](../figures/{target})"));
            } else {
                body.push_str(&format!("`{text}`"));
            }
        } else {
            body.push_str(&rest[open..i + 3 + len]);
        }
        rest = &rest[i + 3 + len..];
    }
    body.push_str(rest);
    format!(
        "<!-- Written by `cargo xtask check-results --update` from the case study's report.md \
         (`cargo run --release -p case-study`); CI checks that it is the report of this commit, \
         its figures named (they are beside the report). -->\n\n{body}"
    )
}

/// The benchmark page from its two `compact.md`.
fn benchmark_page(field: &str, ideal: &str) -> String {
    format!(
        "<!-- Written by `cargo xtask check-results --update` from the benchmark's compact.md files \
         (`cargo run --release -p case-study --bin benchmark`); CI checks them against a fresh run. -->\n\n\
         # Back-to-back benchmark: results\n\n\
         The benchmark's own `compact.md` (field-tuned gains) and \
         `ideal_loop_tuned/compact.md`, as written by the run of this commit. The method (controllers, \
         what each knows, trajectories, conditions, the tuning procedure) is in \
         [../design.md](../design.md#the-back-to-back-benchmark).\n\n\
         ## Field-tuned gains\n\n{}\n\n## Ideal-loop-tuned gains\n\n{}\n",
        field.trim(),
        ideal.trim()
    )
}

struct Sources {
    case_study: PathBuf,
    benchmark: PathBuf,
    repository: PathBuf,
}

impl Sources {
    fn dir(&self, source: &str) -> Result<&Path, String> {
        match source {
            "case-study" => Ok(&self.case_study),
            "benchmark" => Ok(&self.benchmark),
            // A page of measurements written by an xtask (`docs/build-times.md`).
            "repository" => Ok(&self.repository),
            other => Err(format!(
                "unknown source `{other}` (case-study, benchmark or repository)"
            )),
        }
    }
}

// Long by design: the list of every check of the results pages, one short block per page or
// figure, in the order the docs present them.
pub fn check_results(args: &[String]) -> Result<(), String> {
    let usage = "usage: cargo xtask check-results --case-study DIR --benchmark DIR [--sampled-data FILE] [--update]";
    let (mut case_study, mut benchmark, mut sampled, mut update) = (None, None, None, false);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--case-study" => case_study = it.next().map(PathBuf::from),
            "--benchmark" => benchmark = it.next().map(PathBuf::from),
            "--sampled-data" => sampled = it.next().map(PathBuf::from),
            "--update" => update = true,
            _ => return Err(format!("unexpected argument `{a}`; {usage}")),
        }
    }
    let (Some(case_study), Some(benchmark)) = (case_study, benchmark) else {
        return Err(usage.into());
    };
    let src = Sources {
        case_study,
        benchmark,
        repository: root(),
    };
    let mut problems = Vec::new();
    let mut checked = 0usize;

    // The results pages.
    let report = read(&src.case_study.join("report.md"))?;
    let page = case_study_page(&report);
    let path = root().join(CASE_STUDY_PAGE);
    if update {
        write(&path, page.as_bytes())?;
    } else if read(&path).ok().as_deref() != Some(page.as_str()) {
        problems.push(format!(
            "{CASE_STUDY_PAGE} is not the case study's report.md of {}",
            src.case_study.display()
        ));
    }
    let field = read(&src.benchmark.join("compact.md"))?;
    let ideal = read(&src.benchmark.join("ideal_loop_tuned/compact.md"))?;
    let page = benchmark_page(&field, &ideal);
    let path = root().join(BENCHMARK_PAGE);
    if update {
        write(&path, page.as_bytes())?;
    } else {
        let have = read(&path).unwrap_or_default();
        if have != page {
            let field_part = md_section(&have, "Field-tuned gains").unwrap_or("");
            let ideal_part = md_section(&have, "Ideal-loop-tuned gains").unwrap_or("");
            let mut rows = compare(field_part, &field, BENCHMARK_PAGE);
            rows.extend(compare(ideal_part, &ideal, BENCHMARK_PAGE));
            if rows.is_empty() {
                rows.push(format!(
                    "{BENCHMARK_PAGE}: its text differs from the benchmark's"
                ));
            }
            problems.extend(rows);
        }
    }
    checked += 2;
    if let Some(file) = &sampled {
        let produced = read(file)?;
        let path = root().join(SAMPLED_DATA_PAGE);
        let have = read(&path)?;
        let split = have.find("\n## ").map_or(have.len(), |i| i + 1);
        if update {
            write(&path, format!("{}{produced}", &have[..split]).as_bytes())?;
        } else if have[split..] != produced {
            problems.push(format!(
                "{SAMPLED_DATA_PAGE} is not the output of the convergence example ({})",
                file.display()
            ));
        }
        checked += 1;
    }

    // Generated blocks and numbers in prose.
    let mut produced: Vec<(String, String)> = outputs(&src.case_study);
    produced.extend(outputs(&src.benchmark));
    // Whole numbers only: "7e-3" is not found inside "1.27e-3".
    let known: std::collections::HashSet<String> = produced
        .iter()
        .flat_map(|(_, t)| scientific_numbers(t))
        .collect();
    for path in pages() {
        let text = read(&path)?;
        let name = path
            .strip_prefix(root())
            .unwrap_or(&path)
            .display()
            .to_string();
        let mut rewritten = text.clone();
        let found = blocks(&text).map_err(|e| format!("{name}: {e}"))?;
        for b in found.iter().rev() {
            let file = src.dir(&b.source)?.join(&b.file);
            let out = read(&file)?;
            let Some(section) = md_section(&out, &b.heading) else {
                problems.push(format!(
                    "{name}: {} has no section \"{}\"",
                    file.display(),
                    b.heading
                ));
                continue;
            };
            let want = format!("\n{section}\n");
            if text[b.range.clone()] != want {
                problems.push(format!(
                    "{name}: the block of {} {}, section \"{}\", differs from the output",
                    b.source, b.file, b.heading
                ));
            }
            rewritten.replace_range(b.range.clone(), &want);
            checked += 1;
        }
        if update && rewritten != text {
            write(&path, rewritten.as_bytes())?;
        }
        let hand = prose(&rewritten).map_err(|e| format!("{name}: {e}"))?;
        for n in scientific_numbers(&hand) {
            checked += 1;
            if !known.contains(&n) {
                problems.push(format!(
                    "{name}: the number {n} is in no output of the case study or the benchmark (a hand-copied result?)"
                ));
            }
        }
    }

    // Figures.
    if let Ok(entries) = std::fs::read_dir(root().join(FIGURES)) {
        for e in entries.flatten() {
            let p = e.path();
            let Some(file) = p.file_name() else { continue };
            let fresh = src.case_study.join(file);
            let fresh_bytes = std::fs::read(&fresh)
                .map_err(|e| format!("cannot read {}: {e}", fresh.display()))?;
            if update {
                write(&p, &fresh_bytes)?;
            } else if std::fs::read(&p).ok() != Some(fresh_bytes) {
                problems.push(format!(
                    "{FIGURES}/{} is not the case study's {}",
                    file.to_string_lossy(),
                    fresh.display()
                ));
            }
            checked += 1;
        }
    }

    if problems.is_empty() {
        println!(
            "results pages, generated blocks, figures and numbers in prose match the outputs ({checked} checks){}",
            if update { ", updated" } else { "" }
        );
        Ok(())
    } else {
        Err(format!(
            "{} difference(s) from the outputs (`cargo xtask check-results … --update` rewrites the pages and blocks):\n{}",
            problems.len(),
            problems.join("\n")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_results_page_names_the_figures_beside_the_report() {
        let page = case_study_page(
            "# T\n\n- [The run](#the-run)\n\nFigures: [tau.png](tau.png) (τ), [errors.png](errors.png) (e).\n[x](y.md)\n",
        );
        assert!(page.contains("- [The run](#the-run)"), "{page}");
        assert!(
            page.contains("Figures: `tau.png` (τ), [errors.png](../figures/errors.png) (e)."),
            "{page}"
        );
        assert!(page.contains("[x](y.md)"), "{page}");
    }

    #[test]
    fn a_changed_or_missing_row_is_reported() {
        let produced = "| a | 1 |\n|---|---|\n| b | 2 |\nText.\n";
        assert!(compare("| a | 1 |\n|---|---|\n| b | 2 |\n", produced, "p").is_empty());
        let edited = compare("| a | 1 |\n|---|---|\n| b | 3 |\n", produced, "p");
        assert_eq!(
            edited,
            vec![
                "p: not in the output: | b | 3 |".to_owned(),
                "p: missing: | b | 2 |".to_owned()
            ]
        );
    }

    #[test]
    fn sections_end_at_the_next_heading_of_their_level() {
        let text = "# T\n## A\n| x |\n### A1\nmore\n## B\n| y |\n";
        assert_eq!(md_section(text, "A"), Some("| x |\n### A1\nmore"));
        assert_eq!(md_section(text, "A1"), Some("more"));
        assert_eq!(md_section(text, "B"), Some("| y |"));
        assert_eq!(md_section(text, "C"), None);
        // A heading is a whole line: "A" is not "A1", and "#x" is not a heading.
        assert_eq!(md_section("#x\n## AB\nz\n", "A"), None);
    }

    #[test]
    fn generated_blocks_are_found_and_malformed_markers_refused() {
        let page = "intro\n<!-- generated: case-study report.md, section \"The run\" -->\n| a |\n<!-- end generated -->\nmore 2.5e-3\n";
        let b = blocks(page).expect("blocks");
        assert_eq!(b.len(), 1);
        assert_eq!(
            (
                b[0].source.as_str(),
                b[0].file.as_str(),
                b[0].heading.as_str()
            ),
            ("case-study", "report.md", "The run")
        );
        assert_eq!(&page[b[0].range.clone()], "\n| a |\n");
        assert_eq!(
            prose(page).expect("prose"),
            "intro\n<!-- generated: case-study report.md, section \"The run\" --><!-- end generated -->\nmore 2.5e-3\n"
        );
        assert_eq!(
            prose("a\n```text\n1.5e0\n```\nb\n").expect("prose"),
            "a\nb\n"
        );
        assert!(
            blocks("<!-- generated: case-study report.md -->\n<!-- end generated -->").is_err()
        );
        // A mention in prose is not a marker.
        assert!(
            blocks("the `<!-- generated: … -->` blocks")
                .expect("blocks")
                .is_empty()
        );
        assert!(blocks("<!-- generated: a b, section \"c\" -->\nno end").is_err());
    }

    #[test]
    fn numbers_in_scientific_notation_are_found() {
        assert_eq!(
            scientific_numbers(
                "median 2.5e-3 m, 1e-13, 3.0e+2 N; not x2e3, v1.2e5, 12ea, 4e, 0.156 s"
            ),
            vec!["2.5e-3", "1e-13", "3.0e+2"]
        );
        assert_eq!(scientific_numbers("(7.6e-3)"), vec!["7.6e-3"]);
    }
}
