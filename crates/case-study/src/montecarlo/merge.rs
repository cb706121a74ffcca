//! Merging complete shard outputs into the result of the unsharded sweep.

use super::MonteCarloError;
use super::envelope::Envelope;
use super::error::{read_file, read_json, to_json, write_file};
use super::run::csv_header;
use super::spec::SweepSpec;
use super::summary::finalize;
use super::sweep::{Checkpoint, Manifest};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Combines complete shard outputs into `out` (rows in index order, envelopes added) and writes
/// the summary and figures: the result is byte-identical to the unsharded sweep's.
///
/// # Errors
/// Missing, incomplete, duplicate or mismatched shards.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize, MonteCarloError> {
    let mut manifests = Vec::new();
    for d in dirs {
        let m: Manifest = read_json(&d.join("manifest.json"))?;
        manifests.push(m);
    }
    let first = manifests
        .first()
        .ok_or_else(|| MonteCarloError::Shards("no shard folders given".into()))?
        .clone();
    let mut seen = vec![false; first.shards];
    for (d, m) in dirs.iter().zip(&manifests) {
        if (m.spec.as_str(), m.runs, m.seed, m.shards)
            != (first.spec.as_str(), first.runs, first.seed, first.shards)
        {
            let as_first = Manifest {
                shard: first.shard,
                ..m.clone()
            };
            return Err(MonteCarloError::ForeignSweep {
                path: d.clone(),
                what: format!(
                    "against {}: {}",
                    dirs[0].display(),
                    as_first.differences(&first)
                ),
            });
        }
        if m.shard >= seen.len() || seen[m.shard] {
            return Err(MonteCarloError::Shards(format!(
                "{}: shard {}/{} given twice or out of range",
                d.display(),
                m.shard,
                m.shards
            )));
        }
        seen[m.shard] = true;
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(MonteCarloError::Shards(format!(
            "shard {missing}/{} is missing",
            first.shards
        )));
    }
    let spec = SweepSpec::from_ron_str(&first.spec, "the manifest's spec")?;
    let mut rows: Vec<(u64, String)> = Vec::with_capacity(first.runs);
    let mut envelope: Option<Envelope> = None;
    for (d, m) in dirs.iter().zip(&manifests) {
        let ck: Checkpoint = read_json(&d.join("checkpoint.json"))?;
        let expected = (m.shard..m.runs).step_by(m.shards).count();
        if ck.rows != expected {
            return Err(MonteCarloError::Shards(format!(
                "{}: shard {}/{} is incomplete ({} of {expected} runs)",
                d.display(),
                m.shard,
                m.shards,
                ck.rows
            )));
        }
        let csv = d.join("runs.csv");
        let text = read_file(&csv)?;
        for (n, line) in text.lines().skip(1).take(ck.rows).enumerate() {
            let idx = line
                .split(',')
                .next()
                .and_then(|x| x.parse().ok())
                .ok_or_else(|| MonteCarloError::Malformed {
                    path: csv.clone(),
                    message: format!("line {}: no run index", n + 2),
                })?;
            rows.push((idx, line.to_owned()));
        }
        match &mut envelope {
            None => envelope = Some(ck.envelope),
            Some(e) => e.merge(&ck.envelope)?,
        }
    }
    rows.sort_by_key(|r| r.0);
    std::fs::create_dir_all(out).map_err(MonteCarloError::io(out))?;
    let mut text = String::new();
    let _ = writeln!(text, "{}", csv_header(&spec));
    for (_, line) in &rows {
        let _ = writeln!(text, "{line}");
    }
    write_file(&out.join("runs.csv"), text.as_bytes())?;
    let manifest = Manifest {
        shard: 0,
        shards: 1,
        ..first
    };
    write_file(
        &out.join("manifest.json"),
        to_json("the manifest", &manifest, true)?.as_bytes(),
    )?;
    let ck = Checkpoint {
        rows: rows.len(),
        envelope: envelope.ok_or_else(|| MonteCarloError::Shards("no shards".into()))?,
    };
    write_file(
        &out.join("checkpoint.json"),
        to_json("the checkpoint", &ck, false)?.as_bytes(),
    )?;
    finalize(out, &spec)?;
    Ok(rows.len())
}
