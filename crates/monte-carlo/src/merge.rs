//! Merging complete shard outputs into the result of the unsharded sweep.

use crate::MonteCarloError;
use crate::envelope::Checkpoint;
use crate::envelope::Envelope;
use crate::error::{read_json, to_json, write_file};
use crate::finish::finalize_observed;
use crate::observer::{SweepObserver, Unobserved};
use crate::run::{csv_header, csv_text, read_rows};
use crate::spec::{SweepSpec, check_runs};
use crate::sweep::{Manifest, lock_folder};
use std::path::{Path, PathBuf};

/// Combines complete shard outputs into `out` (rows in index order, envelopes added) and writes
/// the summary and figures: the result is byte-identical to the unsharded sweep's.
///
/// # Errors
/// Missing, incomplete, duplicate or mismatched shards.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<usize, MonteCarloError> {
    merge_observed(dirs, out, &mut Unobserved)
}

/// [`merge`], handing the merged sweep to `observer`'s [`finished`](SweepObserver::finished)
/// (its figures).
///
/// # Errors
/// As [`merge`], or what the observer returns.
pub fn merge_observed(
    dirs: &[PathBuf],
    out: &Path,
    observer: &mut dyn SweepObserver,
) -> Result<usize, MonteCarloError> {
    check_output_folder(dirs, out)?;
    let (first, manifests) = complete_shard_set(dirs)?;
    let spec = SweepSpec::from_ron_str(&first.spec, "the manifest's spec")?;
    let (mut rows, envelope) = shard_rows(dirs, &manifests, &spec, first.runs)?;
    rows.sort_by_key(|r| r.0);
    let manifest = Manifest {
        shard: 0,
        shards: 1,
        ..first
    };
    // A complete result already in --out must be this sweep's (re-merging is harmless).
    let out_manifest = out.join("manifest.json");
    if out_manifest.exists() {
        let existing: Manifest = read_json(&out_manifest)?;
        if existing != manifest {
            return Err(MonteCarloError::ForeignSweep {
                path: out.to_owned(),
                what: format!(
                    "{}; merge into another folder or delete it",
                    existing.differences(&manifest)
                ),
            });
        }
    }
    std::fs::create_dir_all(out).map_err(MonteCarloError::io(out))?;
    let _lock = lock_folder(out)?;
    let text = csv_text(std::iter::once(&csv_header(&spec)).chain(rows.iter().map(|(_, r)| r)))?;
    write_file(&out.join("runs.csv"), &text)?;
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
    finalize_observed(out, &spec, observer)?;
    Ok(rows.len())
}

/// The output folder is not one of the shard folders (or inside one): that would overwrite an
/// input.
fn check_output_folder(dirs: &[PathBuf], out: &Path) -> Result<(), MonteCarloError> {
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    let out_abs = canonical(out).or_else(|| {
        let parent = out.parent().filter(|p| !p.as_os_str().is_empty())?;
        Some(canonical(parent)?.join(out.file_name()?))
    });
    for d in dirs {
        if let (Some(o), Some(d_abs)) = (&out_abs, canonical(d))
            && o.starts_with(&d_abs)
        {
            return Err(MonteCarloError::Shards(format!(
                "the output folder {} is (inside) the shard folder {}: it would overwrite an input",
                out.display(),
                d.display()
            )));
        }
    }
    Ok(())
}

/// The shards' manifests: one sweep (same spec, runs, seed, shard count and inputs), every shard
/// once. Returns the first manifest and all of them, in the order of `dirs`.
fn complete_shard_set(dirs: &[PathBuf]) -> Result<(Manifest, Vec<Manifest>), MonteCarloError> {
    let mut manifests = Vec::new();
    for d in dirs {
        let m: Manifest = read_json(&d.join("manifest.json"))?;
        manifests.push(m);
    }
    let first = manifests
        .first()
        .ok_or_else(|| MonteCarloError::Shards("no shard folders given".into()))?
        .clone();
    check_runs(first.runs).map_err(|m| MonteCarloError::Malformed {
        path: dirs[0].join("manifest.json"),
        message: format!("runs {m}"),
    })?;
    if !(1..=first.runs).contains(&first.shards) {
        return Err(MonteCarloError::Malformed {
            path: dirs[0].join("manifest.json"),
            message: format!(
                "shards must lie in 1 ..= runs = {}, got {}",
                first.runs, first.shards
            ),
        });
    }
    let mut seen = vec![false; first.shards];
    for (d, m) in dirs.iter().zip(&manifests) {
        // The inputs too: a scenario file edited between two shards' runs makes them samples of
        // two different sweeps, even with the same spec text.
        if (m.spec.as_str(), m.runs, m.seed, m.shards, &m.inputs)
            != (
                first.spec.as_str(),
                first.runs,
                first.seed,
                first.shards,
                &first.inputs,
            )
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
    Ok((first, manifests))
}

/// Every complete shard's rows of `runs.csv` (each with its run index) and their envelopes added.
#[allow(clippy::type_complexity)]
fn shard_rows(
    dirs: &[PathBuf],
    manifests: &[Manifest],
    spec: &SweepSpec,
    runs: usize,
) -> Result<(Vec<(u64, Vec<String>)>, Option<Envelope>), MonteCarloError> {
    let mut rows: Vec<(u64, Vec<String>)> = Vec::with_capacity(runs.min(1 << 20));
    let mut envelope: Option<Envelope> = None;
    for (d, m) in dirs.iter().zip(manifests) {
        let ck = Checkpoint::read(&d.join("checkpoint.json"))?;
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
        let (header, records) = read_rows(&csv, ck.rows)?;
        if header != csv_header(spec) {
            return Err(MonteCarloError::Malformed {
                path: csv,
                message: format!("its header {header:?} is not the sweep's"),
            });
        }
        for (n, record) in records.into_iter().enumerate() {
            let idx = record.first().and_then(|x| x.parse().ok()).ok_or_else(|| {
                MonteCarloError::Malformed {
                    path: csv.clone(),
                    message: format!("row {}: no run index", n + 1),
                }
            })?;
            rows.push((idx, record));
        }
        match &mut envelope {
            None => envelope = Some(ck.envelope),
            Some(e) => e.merge(&ck.envelope)?,
        }
    }
    Ok((rows, envelope))
}
