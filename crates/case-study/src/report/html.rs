//! `report.html`: the report beside `report.md`, the same text with its figures inline —
//! self-contained (the PNGs as `data:` URIs, the style inline, no request to anywhere), for a
//! browser.
//!
//! Each link of the Markdown to a PNG beside the report (`[errors.png](errors.png)`) becomes a
//! link to the figure, which follows its paragraph. The headings carry the anchors the contents
//! list links to ([`super::markdown::anchor`]). A short inline script marks the page with how
//! many of its figures loaded (`data-figures-loaded="n/m"` on `<html>`), which CI reads in a
//! headless browser.

use pulldown_cmark::{Event, HeadingLevel, Options, Parser, Tag, TagEnd};
use std::path::Path;

const STYLE: &str = "body{font-family:system-ui,sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;line-height:1.45;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}th,td{border:1px solid #ccc;padding:0.25em 0.5em;vertical-align:top}\
th{background:#f3f3f3}code{background:#f3f3f3;padding:0 0.2em}figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}\
figcaption{font-size:0.9em;color:#555}";

const SCRIPT: &str = "window.addEventListener('load',function(){var im=document.images,n=0;\
for(var k=0;k<im.length;k++){if(im[k].complete&&im[k].naturalWidth>0){n++;}}\
document.documentElement.setAttribute('data-figures-loaded',n+'/'+im.length);});";

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for (i, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            if i <= chunk.len() {
                out.push(char::from(ABC[((n >> shift) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A link target that is a PNG beside the report (no folder, no scheme).
fn local_png(target: &str) -> bool {
    target.ends_with(".png") && !target.contains('/') && !target.contains(':')
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The HTML page of the report `markdown`, titled `title`, its figures read from `dir` (a PNG
/// that is not there is left as a link).
pub fn report_html(markdown: &str, title: &str, dir: &Path) -> String {
    let mut events: Vec<Event<'_>> = Vec::new();
    // The figures linked from the current block, put after it.
    let mut pending: Vec<String> = Vec::new();
    let mut heading: Option<(HeadingLevel, String)> = None;
    for event in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        match event {
            Event::Start(Tag::Heading { level, .. }) => heading = Some((level, String::new())),
            Event::End(TagEnd::Heading(level)) => {
                let text = heading.take().map(|(_, t)| t).unwrap_or_default();
                let tag = level.to_string();
                events.push(Event::Html(
                    format!(
                        "<{tag} id=\"{}\">{}</{tag}>\n",
                        super::markdown::anchor(&text),
                        escape(&text)
                    )
                    .into(),
                ));
            }
            Event::Text(t) | Event::Code(t) if heading.is_some() => {
                if let Some((_, h)) = heading.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::Start(Tag::Link { dest_url, .. })
                if local_png(&dest_url) && dir.join(dest_url.as_ref()).is_file() =>
            {
                let name = dest_url.to_string();
                events.push(Event::Html(
                    format!(
                        "<a href=\"#fig-{}\">",
                        escape(name.trim_end_matches(".png"))
                    )
                    .into(),
                ));
                pending.push(name);
            }
            Event::End(TagEnd::Paragraph) | Event::End(TagEnd::Item) if !pending.is_empty() => {
                events.push(event);
                for name in pending.drain(..) {
                    let stem = name.trim_end_matches(".png");
                    let img = std::fs::read(dir.join(&name)).map(|b| base64(&b));
                    if let Ok(data) = img {
                        events.push(Event::Html(
                            format!(
                                "<figure id=\"fig-{s}\"><img alt=\"{s}\" src=\"data:image/png;base64,{data}\"><figcaption>{s}.png (its SVG beside the report)</figcaption></figure>\n",
                                s = escape(stem)
                            )
                            .into(),
                        ));
                    }
                }
            }
            other if heading.is_none() => events.push(other),
            _ => {}
        }
    }
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, events.into_iter());
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n<script>{SCRIPT}</script>\n</head>\n<body>\n{body}</body>\n</html>\n",
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_is_rfc_4648() {
        // RFC 4648 §10's test vectors.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn figures_follow_their_paragraph_and_headings_carry_their_anchors() {
        let dir = std::env::temp_dir().join(format!("dsa-html-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("tau.png"), b"\x89PNG").expect("png");
        let md = "# T\n\n- [The run](#the-run)\n\n## The run\n\n| a (m) | b |\n|---|---|\n| 1 | 2 |\n\nFigures: [tau.png](tau.png) (τ), [gone.png](gone.png).\n";
        let html = report_html(md, "T & co", &dir);
        assert!(html.contains("<h2 id=\"the-run\">The run</h2>"), "{html}");
        assert!(html.contains("<a href=\"#the-run\">The run</a>"), "{html}");
        assert!(html.contains("<th>a (m)</th>"), "{html}");
        assert!(html.contains("<a href=\"#fig-tau\">tau.png</a>"), "{html}");
        assert!(
            html.contains(
                "<figure id=\"fig-tau\"><img alt=\"tau\" src=\"data:image/png;base64,iVBORw==\">"
            ),
            "{html}"
        );
        // A figure that is not there stays a plain link; the title is escaped.
        assert!(html.contains("<a href=\"gone.png\">gone.png</a>"), "{html}");
        assert!(html.contains("<title>T &amp; co</title>"), "{html}");
        // Self-contained: nothing fetched from anywhere.
        assert!(!html.contains("src=\"http"), "{html}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
