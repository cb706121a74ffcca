//! `cargo xtask reference`: `docs/reference.md`, the reference of every file format, generated from
//! the doc comments of the types the files are parsed into (the library crates deny missing docs,
//! so a new field cannot go undocumented). A test fails when the committed page is out of date.

use crate::root;
use std::path::Path;

/// The file formats and the types they are read into, in reading order: (section, file of the
/// type, type name).
const FORMATS: &[(&str, &[(&str, &str)])] = &[
    (
        "Vehicle files (`vehicles/*.ron`, `Vehicle::from_file`)",
        &[
            ("crates/vehicle-dynamics/src/params.rs", "VehicleParams"),
            (
                "crates/vehicle-dynamics/src/params.rs",
                "QuadraticDampingSpec",
            ),
            ("crates/vehicle-kinematics/src/spec.rs", "Matrix3Spec"),
            ("crates/vehicle-kinematics/src/spec.rs", "Matrix6Spec"),
            ("crates/thruster-allocation/src/layout.rs", "ThrusterSpec"),
            ("crates/thruster-allocation/src/model.rs", "ThrustModel"),
        ],
    ),
    (
        "Controller configurations (`controller:` of a scenario, `ControllerConfig::from_file`)",
        &[
            ("crates/sg-adaptive/src/config.rs", "ControllerConfig"),
            ("crates/sg-adaptive/src/config.rs", "Gain"),
            ("crates/sg-adaptive/src/config.rs", "GammaSpec"),
            ("crates/sg-adaptive/src/quadratic.rs", "Tau2Rule"),
            ("crates/sg-adaptive/src/config.rs", "Robust"),
            ("crates/sg-adaptive/src/config.rs", "CoriolisModel"),
            ("crates/sg-adaptive/src/config.rs", "RegressorPoint"),
            ("crates/ab-model/src/model.rs", "InputModel"),
        ],
    ),
    (
        "Scenarios (`--scenario FILE`, `Scenario::from_file`)",
        &[
            ("crates/closed-loop/src/scenario.rs", "ScenarioSpec"),
            ("crates/closed-loop/src/scenario.rs", "VehicleSource"),
            ("crates/closed-loop/src/path.rs", "PathSpec"),
            ("crates/closed-loop/src/path.rs", "Segment"),
            ("crates/closed-loop/src/sensors.rs", "NoiseSpec"),
            ("crates/closed-loop/src/sensors.rs", "SensorSpec"),
            ("crates/closed-loop/src/scenario.rs", "EstimatorSpec"),
            ("crates/closed-loop/src/simulation.rs", "Limits"),
            ("crates/closed-loop/src/timing.rs", "TimingSpec"),
            ("crates/ab-sampled/src/exact.rs", "Method"),
            ("crates/closed-loop/src/actuation.rs", "ActuatorSpec"),
            ("crates/closed-loop/src/actuation.rs", "Feedback"),
            (
                "crates/thruster-allocation/src/allocate.rs",
                "AllocatorKind",
            ),
        ],
    ),
    (
        "Monte Carlo sweep specs (`cargo xtask montecarlo --spec FILE`)",
        &[
            ("crates/monte-carlo/src/spec.rs", "SweepSpec"),
            ("crates/monte-carlo/src/spec.rs", "BaseScenario"),
            ("crates/monte-carlo/src/spec.rs", "Uncertainty"),
            ("crates/monte-carlo/src/spec.rs", "Distribution"),
            ("crates/monte-carlo/src/spec.rs", "MassError"),
        ],
    ),
    (
        "Benchmark specs (`benchmark --spec FILE`)",
        &[
            ("crates/case-study/src/benchmark/spec.rs", "BenchmarkSpec"),
            ("crates/case-study/src/benchmark/spec.rs", "Trajectory"),
        ],
    ),
];

/// One field of a struct, or one variant of an enum (with its own fields, if any).
#[derive(Debug, PartialEq)]
pub struct Member {
    pub name: String,
    /// The field's type, or a variant's payload (empty for a unit variant).
    pub ty: String,
    pub doc: String,
    /// A struct field the file may leave out (`serde(default…)` on it or on the struct).
    pub optional: bool,
    /// The function serde takes a left-out field's value from (`serde(default = "…")`), if any.
    pub default_fn: Option<String>,
    /// A struct variant's fields.
    pub fields: Vec<Member>,
}

/// A struct or an enum as its source declares it.
#[derive(Debug, PartialEq)]
pub struct Item {
    pub name: String,
    pub is_enum: bool,
    pub doc: String,
    pub members: Vec<Member>,
}

fn indent(line: &str) -> usize {
    line.len() - line.trim_start().len()
}

/// Reads the `pub struct NAME` or `pub enum NAME` of `source`: its doc comment, its container
/// attributes, and the doc, type and attributes of each field or variant.
pub fn parse(source: &str, name: &str) -> Option<Item> {
    let lines: Vec<&str> = source.lines().collect();
    let start = lines.iter().position(|l| {
        let l = l.trim_end();
        l == format!("pub struct {name} {{") || l == format!("pub enum {name} {{")
    })?;
    let is_enum = lines[start].starts_with("pub enum");
    // The doc comment and attributes above the item.
    let mut doc = Vec::new();
    let mut container_default = false;
    for l in lines[..start].iter().rev() {
        let t = l.trim();
        if let Some(d) = t.strip_prefix("///") {
            doc.push(d.trim().to_owned());
        } else if t.is_empty()
            || t.ends_with('}')
            || t.ends_with(';')
            || t.starts_with("//")
            || t.starts_with("pub ")
        {
            break;
        } else if t.contains("serde(default") {
            // An attribute line (or a line inside a multi-line attribute).
            container_default = true;
        }
    }
    doc.reverse();
    let end = start + lines[start..].iter().position(|l| l.trim_end() == "}")?;
    let body = &lines[start + 1..end];
    let members = members(body, 4, container_default, is_enum);
    Some(Item {
        name: name.to_owned(),
        is_enum,
        doc: first_paragraph(&doc),
        members,
    })
}

fn first_paragraph(doc: &[String]) -> String {
    doc.iter()
        .take_while(|l| !l.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join(" ")
}

/// The members at indentation `at` of a body: fields (`pub name: Type,`) or variants.
// Long by design: one line-by-line parser of a struct or enum body (doc comments, attributes,
// defaults, nested braces) whose states share the same locals.
fn members(body: &[&str], at: usize, container_default: bool, variants: bool) -> Vec<Member> {
    let mut out = Vec::new();
    let mut doc: Vec<String> = Vec::new();
    let mut attrs = String::new();
    let mut i = 0;
    while i < body.len() {
        let line = body[i];
        let t = line.trim();
        if t.is_empty() || indent(line) != at {
            i += 1;
            continue;
        }
        if let Some(d) = t.strip_prefix("///") {
            doc.push(d.trim().to_owned());
            i += 1;
            continue;
        }
        if t.starts_with("#[") {
            // An attribute, perhaps over several lines: until its brackets balance.
            let mut depth = 0i32;
            loop {
                let l = body[i];
                attrs.push_str(l.trim());
                depth += l.matches('[').count() as i32 - l.matches(']').count() as i32;
                depth += l.matches('(').count() as i32 - l.matches(')').count() as i32;
                i += 1;
                if depth <= 0 || i >= body.len() {
                    break;
                }
            }
            continue;
        }
        let optional = container_default || attrs.contains("default");
        let default_fn = attrs
            .split_once("default = \"")
            .and_then(|(_, r)| r.split_once('"').map(|(f, _)| f.to_owned()));
        if variants {
            // `Name,` `Name(Payload),` or `Name {` … `},`
            let name: String = t
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let rest = t[name.len()..].trim();
            let mut fields = Vec::new();
            let ty = if rest.starts_with('{') {
                let close = i + body[i..]
                    .iter()
                    .position(|l| indent(l) == at && l.trim().starts_with('}'))
                    .unwrap_or(body.len() - i - 1);
                fields = members(&body[i + 1..close], at + 4, false, false);
                i = close;
                String::new()
            } else {
                rest.trim_end_matches(',').to_owned()
            };
            out.push(Member {
                name,
                ty,
                doc: first_paragraph(&doc),
                optional: false,
                default_fn: None,
                fields,
            });
        } else if let Some((name, ty)) = t.strip_prefix("pub ").unwrap_or(t).split_once(':') {
            // A field serde never reads (`serde(skip)`) is not part of the file format.
            let skipped = attrs.contains("serde(skip)") || attrs.contains("serde(skip,");
            if !skipped {
                let ty = ty.trim().trim_end_matches(',').to_owned();
                // serde's derive reads a missing Option field as None.
                let optional = optional || ty.starts_with("Option<");
                out.push(Member {
                    name: name.trim().to_owned(),
                    ty,
                    doc: first_paragraph(&doc),
                    optional,
                    default_fn: default_fn.clone(),
                    fields: Vec::new(),
                });
            }
        }
        doc.clear();
        attrs.clear();
        i += 1;
    }
    out
}

/// A doc text as a table cell: rustdoc's intra-doc links as plain code, pipes escaped.
fn cell(s: &str) -> String {
    let mut out = s.replace("[`", "`").replace("`]", "`").replace('|', "\\|");
    // `[text](Self::x)`-style links: keep the text.
    while let Some(i) = out.find("](") {
        let Some(j) = out[i..].find(')') else { break };
        let Some(k) = out[..i].rfind('[') else { break };
        out = format!("{}{}{}", &out[..k], &out[k + 1..i], &out[i + j + 1..]);
    }
    out
}

/// The value a default function returns, as a file would write it: the one-line body of
/// `fn NAME() -> T { BODY }` in `source`, Rust paths to RON (`Method::Dop853 { tolerance: 3e-13 }`
/// → `Dop853(tolerance: 3e-13)`). None when there is no such function or its body is not one line.
pub fn default_value(source: &str, name: &str) -> Option<String> {
    let lines: Vec<&str> = source.lines().collect();
    let at = lines.iter().position(|l| {
        let t = l.trim_start();
        (t.starts_with(&format!("fn {name}() ")) || t.starts_with(&format!("pub fn {name}() ")))
            && t.trim_end().ends_with('{')
    })?;
    let (body, close) = (lines.get(at + 1)?.trim(), lines.get(at + 2)?.trim());
    if close != "}" || body.is_empty() {
        return None;
    }
    // `Type::Variant` → `Variant`; `{ a: b }` → `(a: b)`.
    let mut v = body.to_owned();
    if let Some((path, rest)) = v.split_once("::")
        && path.chars().all(|c| c.is_alphanumeric() || c == '_')
        && path.starts_with(|c: char| c.is_uppercase())
    {
        v = rest.to_owned();
    }
    if let Some((variant, fields)) = v.split_once(" { ") {
        v = format!("{variant}({})", fields.trim_end_matches(" }"));
    }
    Some(v)
}

fn render_item(item: &Item, source: &str, text: &str, out: &mut String) -> Result<(), String> {
    let kind = if item.is_enum { "one of" } else { "fields" };
    out.push_str(&format!(
        "### `{}` ({kind}; `{source}`)\n\n{}\n\n",
        item.name,
        cell(&item.doc)
    ));
    if item.is_enum {
        out.push_str("| variant | payload | meaning |\n|---|---|---|\n");
        for v in &item.members {
            let payload = if v.fields.is_empty() {
                if v.ty.is_empty() {
                    "—".to_owned()
                } else {
                    format!("`{}`", cell(&v.ty))
                }
            } else {
                v.fields
                    .iter()
                    .map(|f| format!("`{}: {}` — {}", f.name, cell(&f.ty), cell(&f.doc)))
                    .collect::<Vec<_>>()
                    .join("<br>")
            };
            out.push_str(&format!(
                "| `{}` | {payload} | {} |\n",
                v.name,
                cell(&v.doc)
            ));
        }
    } else {
        out.push_str(
            "| field | type | required | meaning (unit, range, default) |\n|---|---|---|---|\n",
        );
        for f in &item.members {
            out.push_str(&format!(
                "| `{}` | `{}` | {} | {} |\n",
                f.name,
                cell(&f.ty),
                match (&f.default_fn, f.optional) {
                    (Some(d), _) => format!(
                        "no (default: `{}`)",
                        default_value(text, d).ok_or_else(|| format!(
                            "{}.{} in {source}: its default `{d}()` is not a one-line `fn {d}() -> T {{ value }}` in that file",
                            item.name, f.name
                        ))?
                    ),
                    (None, true) => "no".to_owned(),
                    (None, false) => "yes".to_owned(),
                },
                cell(&f.doc)
            ));
        }
    }
    out.push('\n');
    Ok(())
}

/// The page.
pub fn render(root: &Path) -> Result<String, String> {
    let mut out = String::from(
        "# File formats: the reference\n\n\
         Generated by `cargo xtask reference` from the doc comments of the types each file is read\n\
         into; a test (`cargo test -p xtask`) fails when this page is out of date. Every file is\n\
         [RON](https://github.com/ron-rs/ron): structs as `(field: value, …)`, enum variants by name\n\
         (`Builtin(\"…\")`, `Uniform(lo: 0.5, hi: 1.5)`), `Some(…)`/`None` for optional values,\n\
         arrays as `(a, b, c)` or `[a, b, c]`. Fields marked *required: no* may be left out: their\n\
         default is the value shown, else the one the meaning states, else zero, none, empty or\n\
         `false`. Unknown fields are refused with the file, line and column.\n\
         The examples are the shipped files: `crates/vehicle-dynamics/vehicles/`,\n\
         `crates/case-study/scenarios/`, `crates/case-study/benchmark/`.\n\n",
    );
    for (section, types) in FORMATS {
        out.push_str(&format!("## {section}\n\n"));
        for (file, name) in *types {
            let path = root.join(file);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let item = parse(&text, name)
                .ok_or_else(|| format!("no `pub struct {name}` or `pub enum {name}` in {file}"))?;
            if item.members.is_empty() {
                return Err(format!("{name} in {file}: no fields or variants found"));
            }
            render_item(&item, file, &text, &mut out)?;
        }
    }
    Ok(out)
}

pub const PAGE: &str = "docs/reference.md";

/// `cargo xtask reference [--check]`: writes the page, or checks it is up to date.
pub fn reference(args: &[String]) -> Result<(), String> {
    let check = match args {
        [] => false,
        [a] if a == "--check" => true,
        [a, ..] => {
            return Err(format!(
                "`cargo xtask reference` takes only --check, got `{a}`"
            ));
        }
    };
    let page = render(&root())?;
    let path = root().join(PAGE);
    if check {
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        if committed != page {
            return Err(format!(
                "{PAGE} is out of date: run `cargo xtask reference`"
            ));
        }
        println!("{PAGE} is up to date");
        return Ok(());
    }
    std::fs::write(&path, page).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {PAGE}");
    // docs/cli.md: the executables' own --help, written by the test that checks it.
    let status =
        std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args([
                "test",
                "--release",
                "-q",
                "-p",
                "case-study",
                "--test",
                "cli_reference",
            ])
            .env("DSA_UPDATE_REFERENCE", "1")
            .current_dir(root())
            .status()
            .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(
            "writing docs/cli.md failed (cargo test -p case-study --test cli_reference)".into(),
        );
    }
    println!("wrote docs/cli.md");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"
/// A thing in a file.
///
/// More words.
#[derive(Debug)]
#[serde(deny_unknown_fields)]
pub struct Thing {
    /// The mass (kg), > 0.
    pub mass: f64,
    /// Optional: the name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// With a default function.
    #[serde(default = "default_band")]
    pub band: f64,
    /// A multi-line attribute.
    #[cfg_attr(
        feature = "serde",
        serde(default)
    )]
    pub tags: Vec<String>,
    /// Not in the file (set by the loader).
    #[serde(skip)]
    pub origin: String,
}

/// A choice.
pub enum Choice {
    /// Nothing.
    Off,
    /// A value.
    Value(f64),
    /// Bounds.
    Range {
        /// Lower.
        lo: f64,
        /// Upper.
        hi: f64,
    },
}
"#;

    #[test]
    fn a_default_function_is_shown_as_its_value_in_ron() {
        let src = "fn default_runs() -> usize {\n    1000\n}\n\
                   fn default_plant() -> Method {\n    Method::Dop853 { tolerance: 3e-13 }\n}\n\
                   fn default_model() -> InputModel {\n    InputModel::ZeroOrderHold\n}\n\
                   fn computed() -> f64 {\n    let x = 2.0;\n    x\n}\n";
        assert_eq!(default_value(src, "default_runs").as_deref(), Some("1000"));
        assert_eq!(
            default_value(src, "default_plant").as_deref(),
            Some("Dop853(tolerance: 3e-13)")
        );
        assert_eq!(
            default_value(src, "default_model").as_deref(),
            Some("ZeroOrderHold")
        );
        assert_eq!(default_value(src, "computed"), None);
        assert_eq!(default_value(src, "missing"), None);
    }

    #[test]
    fn structs_and_enums_are_read_with_their_docs_and_defaults() {
        let t = parse(SAMPLE, "Thing").expect("struct");
        assert!(!t.is_enum);
        assert_eq!(t.doc, "A thing in a file.");
        let names: Vec<(&str, &str, bool)> = t
            .members
            .iter()
            .map(|m| (m.name.as_str(), m.ty.as_str(), m.optional))
            .collect();
        assert_eq!(
            names,
            vec![
                ("mass", "f64", false),
                ("name", "Option<String>", true),
                ("band", "f64", true),
                ("tags", "Vec<String>", true)
            ]
        );
        assert_eq!(t.members[0].doc, "The mass (kg), > 0.");
        assert_eq!(t.members[2].default_fn.as_deref(), Some("default_band"));
        assert_eq!(t.members[1].default_fn, None);
        let c = parse(SAMPLE, "Choice").expect("enum");
        assert!(c.is_enum);
        let v: Vec<&str> = c.members.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(v, vec!["Off", "Value", "Range"]);
        assert_eq!(c.members[1].ty, "(f64)");
        let range: Vec<&str> = c.members[2]
            .fields
            .iter()
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(range, vec!["lo", "hi"]);
        assert_eq!(c.members[2].fields[1].doc, "Upper.");
        assert!(parse(SAMPLE, "Missing").is_none());
    }

    /// The committed page is what the types say now: a field added, renamed or redocumented
    /// without regenerating the page fails here.
    #[test]
    fn the_reference_page_is_up_to_date_and_names_every_field() {
        let page = render(&root()).expect("renders");
        let committed = std::fs::read_to_string(root().join(PAGE)).unwrap_or_default();
        assert!(
            committed == page,
            "{PAGE} is out of date: run `cargo xtask reference`"
        );
        // Spot checks against fields the files are known to have.
        for field in [
            "`eta_latency`",
            "`nu_phase`",
            "`input_delay`",
            "`adaptation_time`",
            "`thrusters`",
            "`controller_mass`",
            "`bandwidths`",
        ] {
            assert!(page.contains(field), "{field} missing from the reference");
        }
        // Every struct field of every format has a meaning.
        for (_, types) in FORMATS {
            for (file, name) in *types {
                let text = std::fs::read_to_string(root().join(file)).expect("source");
                let item = parse(&text, name).expect("declared");
                for m in &item.members {
                    assert!(!m.doc.is_empty(), "{name}.{}: no doc comment", m.name);
                }
            }
        }
    }
}
