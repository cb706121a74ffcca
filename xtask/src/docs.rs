//! `cargo xtask docs`: `cargo doc` of the workspace with warnings as errors, then a scan of the
//! generated HTML of this workspace's crates for raw TeX. The maths in rustdoc is Unicode (in
//! `text` blocks where it is a display formula): docs.rs runs no KaTeX for these crates, so a
//! `$$ … $$` or `\frac` would reach the reader as source.
use crate::{cargo, root, status, target_dir};
use std::path::{Path, PathBuf};

/// What only TeX source looks like: display delimiters and common commands.
const TEX: [&str; 9] = [
    "$$", "\\begin{", "\\frac", "\\sum", "\\mathbf", "\\dot", "\\hat", "\\nu", "\\tau",
];

/// The raw-TeX markers in one HTML page, each with a little context.
pub fn raw_tex(html: &str) -> Vec<String> {
    let mut found = Vec::new();
    for marker in TEX {
        let mut from = 0;
        while let Some(i) = html[from..].find(marker) {
            let at = from + i;
            let start = html[..at]
                .char_indices()
                .rev()
                .nth(30)
                .map_or(0, |(k, _)| k);
            let end = html[at..]
                .char_indices()
                .nth(40)
                .map_or(html.len(), |(k, _)| at + k);
            found.push(format!("`{marker}` in …{}…", &html[start..end]));
            from = at + marker.len();
        }
    }
    found
}

/// The folder rustdoc writes a crate to: its `[lib] name`, else its package name with `_`.
pub fn doc_name(manifest: &str) -> String {
    let name_in = |section: &str| {
        let start = manifest.find(section)? + section.len();
        let body = &manifest[start..];
        let body = &body[..body.find("\n[").unwrap_or(body.len())];
        body.lines().find_map(|l| {
            let v = l.trim().strip_prefix("name = \"")?;
            Some(v.strip_suffix('"')?.to_owned())
        })
    };
    name_in("[lib]")
        .or_else(|| name_in("[package]"))
        .unwrap_or_default()
        .replace('-', "_")
}

fn html_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
        if path.is_dir() {
            html_files(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "html") {
            out.push(path);
        }
    }
    Ok(())
}

pub fn docs(args: &[String]) -> Result<(), String> {
    if let Some(a) = args.first() {
        return Err(format!("`cargo xtask docs` takes no arguments, got `{a}`"));
    }
    let mut c = cargo();
    c.args(["doc", "--workspace", "--no-deps"])
        .env("RUSTDOCFLAGS", "-D warnings");
    status(c)?;
    let doc = target_dir().join("doc");
    let mut pages = Vec::new();
    let crates = std::fs::read_dir(root().join("crates"))
        .map_err(|e| format!("cannot read crates/: {e}"))?;
    for krate in crates {
        let dir = krate.map_err(|e| format!("crates/: {e}"))?.path();
        let manifest = std::fs::read_to_string(dir.join("Cargo.toml"))
            .map_err(|e| format!("cannot read {}: {e}", dir.join("Cargo.toml").display()))?;
        html_files(&doc.join(doc_name(&manifest)), &mut pages)?;
    }
    let mut problems = Vec::new();
    for page in &pages {
        let html = std::fs::read_to_string(page)
            .map_err(|e| format!("cannot read {}: {e}", page.display()))?;
        for p in raw_tex(&html) {
            problems.push(format!("{}: {p}", page.display()));
        }
    }
    if problems.is_empty() {
        println!("docs ok: {} pages, no raw TeX", pages.len());
        Ok(())
    } else {
        Err(format!(
            "raw TeX in the generated docs (write the maths in Unicode):\n{}",
            problems.join("\n")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_doc_folder_is_the_lib_name_or_the_package_name() {
        let package =
            "[package]\nname = \"ab-model\"\nversion = \"0.1\"\n\n[dependencies]\nx = 1\n";
        assert_eq!(doc_name(package), "ab_model");
        let lib = "[package]\nname = \"digital-sg-adaptive-py\"\n\n[lib]\nname = \"digital_sg_adaptive\"\ncrate-type = [\"cdylib\"]\n";
        assert_eq!(doc_name(lib), "digital_sg_adaptive");
    }

    #[test]
    fn tex_is_found_and_unicode_is_not() {
        let page = "<p>where $$ \\hat G = \\sum_{k} U_k $$ holds</p>";
        let found = raw_tex(page);
        assert_eq!(found.len(), 4, "{found:?}"); // $$ twice, \hat, \sum
        assert!(found[0].contains("where $$"));
        assert!(raw_tex("<pre>Ĝ = Σₖ U_k φ_k,  ν̇ = M⁻¹(τ − Cν)</pre>").is_empty());
    }
}
