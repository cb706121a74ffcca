//! A run's records as CSV text (`samples.csv`, `actuation.csv`).

use crate::records::{ActuationRecord, Record};
use sg_adaptive::Branch;
use std::fmt::Write as _;

/// The CSV of every sample: t, η, η_r, ν, ν_r, τ, Q, ‖η̃‖, ‖ṽ‖, branch.
pub fn records_csv(records: &[Record]) -> String {
    let mut s = String::with_capacity(records.len() * 400);
    let names = |p: &str, n: [&str; 6]| n.map(|x| format!("{p}{x}")).join(",");
    let eta = ["x", "y", "z", "phi", "theta", "psi"];
    let nu = ["u", "v", "w", "p", "q", "r"];
    let tau = ["X", "Y", "Z", "K", "M", "N"];
    let _ = writeln!(
        s,
        "t,{},{},{},{},{},Q,eta_err,v_err,branch",
        names("", eta),
        names("ref_", eta),
        names("", nu),
        names("ref_", nu),
        names("tau_", tau)
    );
    for r in records {
        let _ = write!(s, "{}", r.t);
        for v in r
            .eta
            .iter()
            .chain(&r.eta_r)
            .chain(&r.nu)
            .chain(&r.nu_r)
            .chain(&r.tau)
        {
            let _ = write!(s, ",{v:e}");
        }
        let branch = match r.branch {
            Some(Branch::Optimal) => "optimal",
            Some(Branch::Suboptimal) => "suboptimal",
            Some(Branch::Off) => "off",
            None => "",
        };
        let _ = writeln!(s, ",{:e},{:e},{:e},{branch}", r.q, r.eta_err, r.v_err);
    }
    s
}

/// The CSV of the thrusters' periods (scenarios with `actuators`): t, the commanded wrench, the
/// allocator's achieved wrench, the applied (period-mean) wrench, each thruster's mean thrust, and
/// the thrusters at a limit (a `|`-separated list of T1 … Tn, empty when none).
pub fn actuation_csv(records: &[ActuationRecord], thrusters: usize) -> String {
    let mut s = String::with_capacity(records.len() * 400);
    let tau = ["X", "Y", "Z", "K", "M", "N"];
    let names = |p: &str| tau.map(|x| format!("{p}_{x}")).join(",");
    let thrust: Vec<String> = (1..=thrusters).map(|i| format!("T{i}")).collect();
    let _ = writeln!(
        s,
        "t,{},{},{},{},at_limit",
        names("commanded"),
        names("allocated"),
        names("applied"),
        thrust.join(",")
    );
    for r in records {
        let _ = write!(s, "{}", r.t);
        for v in r
            .commanded
            .iter()
            .chain(&r.allocated)
            .chain(&r.applied)
            .chain(&r.thrust[..thrusters])
        {
            let _ = write!(s, ",{v:e}");
        }
        let limited: Vec<String> = (0..thrusters)
            .filter(|i| r.at_limit & (1 << i) != 0)
            .map(|i| format!("T{}", i + 1))
            .collect();
        let _ = writeln!(s, ",{}", limited.join("|"));
    }
    s
}
