//! The bridge's log: one CSV row per control period ([`row`], columns [`COLUMNS`]), and its
//! replay ([`replay`]): the controller re-run offline on the logged states and references,
//! whose τ must be the logged τ bit for bit (every number is written with Rust's shortest
//! round-trip formatting, so the file holds the exact values).
//!
//! An empty cell is "none" (no state yet, no command, nothing sent). Units: s, m, rad, m/s,
//! rad/s, N, N·m, µs, V.

use crate::bridge::Record;
use crate::watchdog::{Action, Fault, Phase};
use control_law::ControlLaw;
use sg_adaptive::{Measurement, ReferencePoint};
use std::fmt::Write as _;
use thiserror::Error;
use vehicle_kinematics::{Eta, Nu, Tau, Vector6};

const SIX: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];
const NU: [&str; 6] = ["u", "v", "w", "p", "q", "r"];
const TAU: [&str; 6] = ["X", "Y", "Z", "K", "M", "N"];

/// The columns, in order.
pub fn columns() -> Vec<String> {
    let mut c: Vec<String> = ["now", "t", "phase", "action", "state_age"]
        .iter()
        .map(|s| (*s).to_string())
        .collect();
    let mut group = |prefix: &str, names: &[&str; 6]| {
        c.extend(names.iter().map(|n| format!("{prefix}{n}")));
    };
    group("eta_", &SIX);
    group("nu_", &NU);
    group("ref_", &SIX);
    group("ref_dot_", &SIX);
    group("next_", &SIX);
    group("next_dot_", &SIX);
    group("tau_", &TAU);
    group("achieved_", &TAU);
    c.push("saturated".into());
    c.extend(
        ["pitch", "roll", "throttle", "yaw", "forward", "lateral"]
            .iter()
            .map(|n| format!("ch_{n}")),
    );
    c.extend((1..=8).map(|i| format!("motor_{i}")));
    c.extend(
        [
            "limited",
            "output_volts",
            "battery_volts",
            "pressure_hpa",
            "dvl_age",
            "datagrams",
            "messages",
            "ignored_datagrams",
            "undecodable",
            "cause",
        ]
        .iter()
        .map(|s| (*s).to_string()),
    );
    c
}

/// The header line.
pub fn header() -> String {
    columns().join(",")
}

/// The number of columns.
pub const COLUMNS: usize = 5 + 8 * 6 + 1 + 6 + 8 + 2 + 8;

fn phase_name(p: &Phase) -> String {
    match p {
        Phase::Waiting { .. } => "waiting".into(),
        Phase::Flying => "flying".into(),
        Phase::Neutral(f) => format!("neutral:{}", f.name()),
    }
}

/// The neutral's cause as a cell: the fault in words, no commas (`;` instead).
fn cause(p: &Phase) -> String {
    match p {
        Phase::Neutral(f) => f.to_string().replace(',', ";"),
        _ => String::new(),
    }
}

/// The fault of a phase, for callers that name it (the binary's stderr).
pub fn fault_of(p: &Phase) -> Option<Fault> {
    match p {
        Phase::Neutral(f) => Some(*f),
        _ => None,
    }
}

fn action_name(a: &Action) -> &'static str {
    match a {
        Action::Hold => "hold",
        Action::Command => "command",
        Action::Neutral => "neutral",
    }
}

fn push_opt(out: &mut String, v: Option<f64>) {
    out.push(',');
    if let Some(v) = v {
        let _ = write!(out, "{v:?}");
    }
}

fn push_six(out: &mut String, v: Option<[f64; 6]>) {
    for i in 0..6 {
        push_opt(out, v.map(|a| a[i]));
    }
}

/// One record as a CSV row (no newline).
pub fn row(r: &Record) -> String {
    let mut out = String::with_capacity(1024);
    let _ = write!(out, "{:?}", r.now);
    push_opt(&mut out, r.t);
    let _ = write!(out, ",{},{}", phase_name(&r.phase), action_name(&r.action));
    push_opt(&mut out, r.state_age);
    push_six(&mut out, r.state.map(|(e, _)| (*e.as_vector()).into()));
    push_six(&mut out, r.state.map(|(_, n)| (*n.as_vector()).into()));
    for p in [r.reference, r.reference_next] {
        push_six(&mut out, p.map(|p| (*p.eta.as_vector()).into()));
        push_six(&mut out, p.map(|p| p.eta_dot.into()));
    }
    push_six(&mut out, r.tau.map(Into::into));
    push_six(&mut out, r.achieved.map(Into::into));
    let _ = write!(out, ",{}", u8::from(r.saturated));
    for i in 0..6 {
        out.push(',');
        if let Some(ch) = r.channels {
            let _ = write!(out, "{}", ch[i]);
        }
    }
    for i in 0..8 {
        out.push(',');
        if let Some(m) = r.motors {
            let _ = write!(out, "{}", m[i]);
        }
    }
    out.push(',');
    if let Some(l) = r.limited {
        let _ = write!(out, "{l}");
    }
    push_opt(&mut out, r.output_volts);
    push_opt(&mut out, r.battery_volts);
    push_opt(&mut out, r.pressure_hpa);
    push_opt(&mut out, r.dvl_age);
    let c = r.counters;
    let _ = write!(
        out,
        ",{},{},{},{},{}",
        c.datagrams,
        c.messages,
        c.ignored_datagrams,
        c.undecodable,
        cause(&r.phase)
    );
    out
}

/// Why a log could not be replayed.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum LogError {
    /// The first line is not the bridge's header.
    #[error("line 1: not a bridge log (expected the header `now,t,phase,…`)")]
    Header,
    /// A row with the wrong number of cells.
    #[error("line {line}: {found} cells, a bridge log row has {expected}")]
    Cells {
        /// 1-based line.
        line: usize,
        /// Cells found.
        found: usize,
        /// Cells expected.
        expected: usize,
    },
    /// A cell that is not a number.
    #[error("line {line}, column `{column}`: `{value}` is not a number")]
    Number {
        /// 1-based line.
        line: usize,
        /// The column's name.
        column: String,
        /// The cell.
        value: String,
    },
}

/// What a replay found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Replayed {
    /// Periods in which the controller stepped.
    pub steps: usize,
    /// Of them, those whose τ was the logged one bit for bit (a failed step counts when the
    /// log has no τ either).
    pub identical: usize,
    /// The first period that differed: its line, the logged and the replayed τ.
    pub first_difference: Option<(usize, Option<Vector6>, Option<Vector6>)>,
}

struct Cells<'a> {
    line: usize,
    cells: Vec<&'a str>,
    names: &'a [String],
}

impl Cells<'_> {
    fn number(&self, i: usize) -> Result<Option<f64>, LogError> {
        let c = self.cells[i];
        if c.is_empty() {
            return Ok(None);
        }
        c.parse::<f64>().map(Some).map_err(|_| LogError::Number {
            line: self.line,
            column: self.names[i].clone(),
            value: c.to_string(),
        })
    }

    fn six(&self, first: usize) -> Result<Option<[f64; 6]>, LogError> {
        let mut v = [0.0; 6];
        for (k, x) in v.iter_mut().enumerate() {
            match self.number(first + k)? {
                Some(n) => *x = n,
                None => return Ok(None),
            }
        }
        Ok(Some(v))
    }
}

/// Re-runs `controller` (a fresh law — an [`sg_adaptive::Controller`] or any [`ControlLaw`] —
/// configured as the bridge's was) on the log's states and references, in order, at the logged
/// mission times, reporting the logged achieved wrench as the bridge did.
///
/// # Errors
/// A file that is not a bridge log, or a malformed row (with its line and column).
pub fn replay(text: &str, mut controller: impl ControlLaw) -> Result<Replayed, LogError> {
    let names = columns();
    let mut lines = text.lines();
    if lines.next() != Some(header().as_str()) {
        return Err(LogError::Header);
    }
    let mut result = Replayed {
        steps: 0,
        identical: 0,
        first_difference: None,
    };
    for (k, text) in lines.enumerate() {
        let line = k + 2;
        let cells: Vec<&str> = text.split(',').collect();
        if cells.len() != COLUMNS {
            return Err(LogError::Cells {
                line,
                found: cells.len(),
                expected: COLUMNS,
            });
        }
        let row = Cells {
            line,
            cells,
            names: &names,
        };
        let (eta, nu, r, rd, n, nd) = (
            row.six(5)?,
            row.six(11)?,
            row.six(17)?,
            row.six(23)?,
            row.six(29)?,
            row.six(35)?,
        );
        let (Some(eta), Some(nu), Some(r), Some(rd), Some(n), Some(nd)) = (eta, nu, r, rd, n, nd)
        else {
            continue;
        };
        let logged = row.six(41)?.map(Vector6::from);
        let measurement = Measurement {
            eta: Eta::from(eta),
            nu: Nu::from(nu),
        };
        let now = ReferencePoint {
            eta: Eta::from(r),
            eta_dot: Vector6::from(rd),
        };
        let next = ReferencePoint {
            eta: Eta::from(n),
            eta_dot: Vector6::from(nd),
        };
        let t = row.number(1)?.unwrap_or(0.0);
        let replayed = controller
            .step(t, &measurement, &now, &next)
            .ok()
            .map(|o| Vector6::from(o.tau));
        // The bridge reported the wrench its output achieved (when it sent a command).
        if let Some(achieved) = row.six(47)? {
            let _ = controller.report_applied(&Tau::from_vector(Vector6::from(achieved)));
        }
        result.steps += 1;
        let same = match (logged, replayed) {
            (Some(a), Some(b)) => a
                .iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            (None, None) => true,
            _ => false,
        };
        if same {
            result.identical += 1;
        } else if result.first_difference.is_none() {
            result.first_difference = Some((line, logged, replayed));
        }
    }
    Ok(result)
}
