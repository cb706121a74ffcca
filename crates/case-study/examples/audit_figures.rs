//! Audits every figure of a folder: each PNG against its SVG (`figures::audit`): the
//! share of the SVG's data lines missing from the PNG and of line-coloured pixels off every line.
//!
//! ```text
//! cargo run --release -p case-study --example audit_figures -- out/case-study [more folders]
//! ```
//!
//! Exit status 1 if a figure has more than 0.1 % of either, 2 on a folder or file that cannot be
//! read.
use std::process::ExitCode;

fn main() -> ExitCode {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    if dirs.is_empty() {
        eprintln!("usage: audit_figures DIR [DIR…]");
        return ExitCode::from(2);
    }
    let mut bad = 0;
    for dir in dirs {
        let mut svgs: Vec<_> = match std::fs::read_dir(&dir) {
            Ok(entries) => entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "svg"))
                .collect(),
            Err(e) => {
                eprintln!("cannot read {dir}: {e}");
                return ExitCode::from(2);
            }
        };
        svgs.sort();
        for svg in svgs {
            let (text, png) = match (
                std::fs::read_to_string(&svg),
                resvg::tiny_skia::Pixmap::load_png(svg.with_extension("png")),
            ) {
                (Ok(t), Ok(p)) => (t, p),
                (Err(e), _) => {
                    eprintln!("cannot read {}: {e}", svg.display());
                    return ExitCode::from(2);
                }
                (_, Err(e)) => {
                    eprintln!("cannot read the PNG of {}: {e}", svg.display());
                    return ExitCode::from(2);
                }
            };
            let (missing, stray) = figures::audit(&text, &png);
            let ok = missing < 1e-3 && stray < 1e-3;
            bad += usize::from(!ok);
            println!(
                "{} {:<60} missing {:>6.3} %  stray {:>6.3} %",
                if ok { "ok " } else { "BAD" },
                svg.display(),
                100.0 * missing,
                100.0 * stray
            );
        }
    }
    if bad == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
