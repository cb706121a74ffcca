//! Repository checks run as tests (rust-analyzer's `tidy`): the source of every crate's `src/`
//! is read as text, its comments and literals blanked, and two rules of the code's shape checked —
//! no function over [`MAX_FUNCTION_LINES`] lines without a stated reason, and no import cycle
//! between the modules of a crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longer functions need a comment `// Long by design: <why>` above them (with their docs and
/// attributes).
const MAX_FUNCTION_LINES: usize = 80;

const REASON: &str = "Long by design:";

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

/// Every crate's `src/` folder, the xtask's and the firmware skeleton's.
fn source_dirs() -> Vec<(String, PathBuf)> {
    let mut dirs = Vec::new();
    let crates = workspace().join("crates");
    for entry in std::fs::read_dir(&crates).expect("crates/") {
        let path = entry.expect("entry").path();
        let src = path.join("src");
        if src.is_dir() {
            let name = path
                .file_name()
                .expect("name")
                .to_string_lossy()
                .into_owned();
            dirs.push((name, src));
        }
    }
    // The repository's own tasks and the firmware skeleton are code a contributor reads too.
    for (name, src) in [
        ("xtask", "xtask/src"),
        ("dsa-firmware", "examples/no-std-firmware/src"),
    ] {
        dirs.push((name.to_owned(), workspace().join(src)));
    }
    dirs.sort();
    dirs
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable folder") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out.sort();
}

/// The text with comments, string and character literals replaced by spaces (newlines kept,
/// so that line numbers and brace depths stay those of the source).
// Long by design: one lexer state machine (comments, nested block comments, strings, raw
// strings, byte and char literals, lifetimes) over shared state.
fn blank(text: &str) -> String {
    let c: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let keep = |ch: char| if ch == '\n' { '\n' } else { ' ' };
    while i < c.len() {
        let next = c.get(i + 1).copied();
        if c[i] == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c[i] == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(keep(c[i]));
                    i += 1;
                }
            }
        } else if c[i] == 'r'
            && (next == Some('"')
                || (next == Some('#') && c.get(i + 2).is_some_and(|&x| x == '"' || x == '#')))
            && (i == 0 || !(c[i - 1].is_alphanumeric() || c[i - 1] == '_'))
        {
            // A raw string r#…"…"#….
            let mut j = i + 1;
            let mut hashes = 0;
            while c.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            out.push_str(&" ".repeat(j - i + 1));
            j += 1;
            while j < c.len() {
                if c[j] == '"' && (0..hashes).all(|k| c.get(j + 1 + k) == Some(&'#')) {
                    out.push_str(&" ".repeat(1 + hashes));
                    j += 1 + hashes;
                    break;
                }
                out.push(keep(c[j]));
                j += 1;
            }
            i = j;
        } else if c[i] == '"' {
            out.push(' ');
            i += 1;
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < c.len() {
                    out.push(keep(c[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\u{..}'); a lifetime ('a) is left as it is.
            let close = if next == Some('\\') {
                (i + 2..c.len().min(i + 12)).find(|&k| c[k] == '\'')
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(k) => {
                    out.push_str(&" ".repeat(k - i + 1));
                    i = k + 1;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// A function item's name if the (blanked) line starts one.
fn function_name(line: &str) -> Option<&str> {
    let mut rest = line.trim_start();
    loop {
        let before = rest;
        for q in [
            "pub(crate) ",
            "pub(super) ",
            "pub ",
            "const ",
            "async ",
            "unsafe ",
            "extern ",
        ] {
            if let Some(r) = rest.strip_prefix(q) {
                rest = r.trim_start();
            }
        }
        if rest == before {
            break;
        }
    }
    let rest = rest.strip_prefix("fn ")?;
    let end = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    (end > 0).then(|| &rest[..end])
}

/// (name, first line, lines) of every function with a body in `text`.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let blanked = blank(text);
    let lines: Vec<&str> = blanked.lines().collect();
    let mut found = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let Some(name) = function_name(line) else {
            continue;
        };
        let mut depth = 0i64;
        let mut opened = false;
        'scan: for (k, l) in lines.iter().enumerate().skip(start) {
            for ch in l.chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    ';' if !opened && depth == 0 => break 'scan,
                    _ => {}
                }
                if opened && depth == 0 {
                    found.push((name.to_owned(), start + 1, k - start + 1));
                    break 'scan;
                }
            }
        }
    }
    found
}

/// Whether the lines just above line `first` (1-based) — its docs, attributes and comments, up
/// to the previous item — state why the function is long.
fn has_reason(text: &str, first: usize) -> bool {
    let lines: Vec<&str> = text.lines().collect();
    lines[..first - 1]
        .iter()
        .rev()
        .take_while(|l| {
            let t = l.trim();
            !(t.is_empty() || t.ends_with('}') || t.ends_with(';') || t.ends_with('{'))
                || t.starts_with("//")
                || t.starts_with("#[")
                || t.ends_with(")]")
        })
        .any(|l| l.contains(REASON))
}

/// The module path of a file under `src` (None for binaries: each is a crate of its own).
fn module_of(src: &Path, file: &Path) -> Option<Vec<String>> {
    let rel = file.strip_prefix(src).ok()?.with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.first().is_some_and(|p| p == "bin") {
        return None;
    }
    if parts
        .last()
        .is_some_and(|p| p == "lib" || p == "main" || p == "mod")
    {
        parts.pop();
    }
    Some(parts)
}

/// The paths a (blanked) file names after `crate::` (each item of a `crate::{…}` group), and
/// after `super::` outside any inline module, resolved against `module`.
fn referenced_paths(blanked: &str, module: &[String]) -> Vec<Vec<String>> {
    let ident = |s: &str| -> Vec<String> {
        let end = s
            .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .unwrap_or(s.len());
        s[..end]
            .split("::")
            .filter(|p| !p.is_empty())
            .map(str::to_owned)
            .collect()
    };
    let mut paths = Vec::new();
    // Inline `mod x {` blocks: `super::` inside one names this file's own module.
    let mut inline_depths: Vec<i64> = Vec::new();
    let mut depth = 0i64;
    let bytes = blanked.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let rest = &blanked[i..];
        let word_start = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if rest.starts_with('{') {
            depth += 1;
        } else if rest.starts_with('}') {
            depth -= 1;
            if inline_depths.last() == Some(&depth) {
                inline_depths.pop();
            }
        } else if word_start && rest.starts_with("mod ") {
            let after = rest[4..].trim_start();
            let name_end = after
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            if after[name_end..].trim_start().starts_with('{') {
                inline_depths.push(depth);
            }
        } else if word_start && rest.starts_with("crate::") {
            let tail = &rest[7..];
            if let Some(group) = tail.strip_prefix('{') {
                let mut level = 1;
                let mut item = String::new();
                for ch in group.chars() {
                    match ch {
                        '{' => level += 1,
                        '}' => level -= 1,
                        _ => {}
                    }
                    if level == 0 || (level == 1 && ch == ',') {
                        paths.push(ident(item.trim()));
                        item.clear();
                        if level == 0 {
                            break;
                        }
                    } else {
                        item.push(ch);
                    }
                }
            } else {
                paths.push(ident(tail));
            }
        } else if word_start && rest.starts_with("super::") && inline_depths.is_empty() {
            let mut p: Vec<String> = module[..module.len().saturating_sub(1)].to_vec();
            p.extend(ident(&rest[7..]));
            paths.push(p);
        }
        i += rest.chars().next().map_or(1, char::len_utf8);
    }
    paths
}

/// The import cycles between the modules of the crate at `src` (each as its modules).
fn cycles(src: &Path) -> Vec<Vec<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut modules: BTreeMap<Vec<String>, String> = BTreeMap::new();
    for f in &files {
        if let Some(m) = module_of(src, f) {
            modules.insert(m, std::fs::read_to_string(f).expect("readable source"));
        }
    }
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for (m, text) in &modules {
        let mut to = BTreeSet::new();
        for path in referenced_paths(&blank(text), m) {
            let Some(target) = (1..=path.len())
                .rev()
                .map(|k| path[..k].to_vec())
                .find(|p| modules.contains_key(p))
            else {
                continue;
            };
            // A module and its ancestors or descendants are one tree, not a cycle.
            if target.starts_with(m) || m.starts_with(&target) {
                continue;
            }
            to.insert(target);
        }
        edges.insert(m.clone(), to);
    }
    // A cycle: a module that reaches itself. Report each strongly connected set once.
    let reach = |from: &Vec<String>| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(m) = stack.pop() {
            for n in edges.get(&m).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    stack.push(n.clone());
                }
            }
        }
        seen
    };
    let reachable: BTreeMap<_, _> = edges.keys().map(|m| (m.clone(), reach(m))).collect();
    let mut reported: BTreeSet<Vec<String>> = BTreeSet::new();
    let mut out = Vec::new();
    for (m, r) in &reachable {
        if !r.contains(m) || reported.contains(m) {
            continue;
        }
        let set: Vec<Vec<String>> = r
            .iter()
            .filter(|n| reachable[*n].contains(m))
            .cloned()
            .collect();
        reported.extend(set.iter().cloned());
        out.push(set.iter().map(|p| p.join("::")).collect());
    }
    out
}

#[test]
fn no_function_is_over_80_lines_without_a_reason() {
    let mut long = Vec::new();
    let mut counted = 0;
    for (_, src) in source_dirs() {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).expect("readable source");
            for (name, first, lines) in functions(&text) {
                counted += 1;
                if lines > MAX_FUNCTION_LINES && !has_reason(&text, first) {
                    let rel = f
                        .strip_prefix(workspace())
                        .unwrap_or(&f)
                        .display()
                        .to_string();
                    long.push(format!("{rel}:{first} `{name}`: {lines} lines"));
                }
            }
        }
    }
    assert!(
        counted > 500,
        "only {counted} functions found: the scan is broken"
    );
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines without `// {REASON} …` above them:\n{}",
        long.join("\n")
    );
}

#[test]
fn no_module_of_a_crate_imports_one_that_imports_it() {
    let mut found = Vec::new();
    for (name, src) in source_dirs() {
        for cycle in cycles(&src) {
            found.push(format!("{name}: {}", cycle.join(" ↔ ")));
        }
    }
    assert!(found.is_empty(), "import cycles:\n{}", found.join("\n"));
}

#[test]
fn the_checks_see_what_they_check() {
    // Functions: a body's length, through strings and comments that hold braces.
    let text = "/// doc\npub(crate) fn a() {\n    let s = \"}\";\n    // }\n    let c = '{';\n}\nfn b(x: &'static str);\n";
    assert_eq!(functions(text), vec![("a".to_owned(), 2, 5)]);
    let reasoned = "/// doc\n// Long by design: a table.\n#[allow(clippy::x)]\nfn t() {\n}\n";
    assert!(has_reason(reasoned, 4));
    assert!(!has_reason("fn s() {\n}\n\nfn t() {\n}\n", 4));
    // Cycles: two sibling modules naming each other, and none through a parent.
    let dir = std::env::temp_dir().join(format!("xtask-tidy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("src/a")).expect("temp folder");
    let write = |p: &str, s: &str| std::fs::write(dir.join("src").join(p), s).expect("write");
    write("lib.rs", "mod a; mod b; pub use a::X;");
    write(
        "a/mod.rs",
        "mod inner; use crate::{b::Y, a::inner::Z};\nmod tests { use super::c; }",
    );
    write("a/inner.rs", "use super::super::b;");
    write("b.rs", "// use crate::c;\nuse crate::a::X;");
    write("c.rs", "");
    assert_eq!(
        cycles(&dir.join("src")),
        vec![vec!["a".to_owned(), "b".to_owned()]]
    );
    write("b.rs", "use crate::c;");
    assert!(cycles(&dir.join("src")).is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

/// Where a text names a path outside the repository: the developers' folder beside the
/// checkout (which a user's clone does not have) — its name and a slash after `../`, a space, a
/// quote, a backtick or a bracket, or at the start of a line. Returns the 1-based lines.
fn outside_paths(text: &str) -> Vec<usize> {
    let folder = ["sha", "red/"].concat();
    let mut lines = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let hit = line.match_indices(folder.as_str()).any(|(i, _)| {
            let before = line[..i].chars().next_back();
            line[..i].ends_with("../")
                || before.is_none_or(|c| matches!(c, ' ' | '`' | '"' | '\'' | '(' | '[' | '<'))
        });
        if hit {
            lines.push(n + 1);
        }
    }
    lines
}

#[test]
fn no_tracked_file_names_a_path_outside_the_repository() {
    // Issue 35 item 5: files a user reads cited the developers' folder beside the checkout, which
    // a clone does not have.
    let out = std::process::Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(workspace())
        .output()
        .expect("git runs");
    assert!(out.status.success(), "git ls-files failed");
    let mut found = Vec::new();
    let mut read = 0;
    for path in out.stdout.split(|b| *b == 0).filter(|p| !p.is_empty()) {
        let path = workspace().join(String::from_utf8_lossy(path).as_ref());
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue; // binary files (figures) and links
        };
        read += 1;
        for line in outside_paths(&text) {
            found.push(format!("{}:{line}", path.display()));
        }
    }
    assert!(read > 200, "only {read} text files read");
    assert!(
        found.is_empty(),
        "paths outside the repository:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_outside_path_check_sees_what_it_checks() {
    // Built from pieces, so that this file does not name the folder itself.
    let d = ["sha", "red/"].concat();
    let text = format!("a\nsee `../{d}vehicles.md` §4\n({d}field/x.py)\n{d}y\n");
    assert_eq!(outside_paths(&text), vec![2, 3, 4]);
    assert_eq!(outside_paths(&format!("a {d}exclusive lock")), vec![1]);
    assert!(outside_paths(&format!("un{d} and pre{d} are words")).is_empty());
}
