//! Output files, written atomically: each goes to a temporary file in the same folder and is
//! renamed into place only when complete, so a failed run never leaves a half-written file.

use crate::simulate::{ActuationRecord, Record};
use sg_adaptive::Branch;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file + rename).
///
/// # Errors
/// An I/O error naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    write_atomic_io(path, bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// [`write_atomic`] with the I/O error itself, for callers with typed errors.
///
/// # Errors
/// The first I/O error (the temporary file is removed).
pub fn write_atomic_io(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename is durable only once the folder's entry is: without this a crash (a node
        // of a cluster losing power) may bring back the old file or none.
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::File::open(dir)?.sync_all()
    })();
    result.inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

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
