#!/usr/bin/env bash
# Submits a sharded Monte Carlo sweep to Slurm: a job array of MC_SHARDS shards
# (montecarlo.sbatch) and a merge job that runs once every shard succeeded
# (--dependency=afterok). The merged result in $MC_WORK/merged is identical to an unsharded
# run of the same spec, runs and seed.
#
# Environment (all optional):
#   MC_BIN     the montecarlo binary      (default: target/release/montecarlo of this checkout;
#                                          build it with: cargo build --release -p case-study --bin montecarlo)
#   MC_WORK    output root                (default: out/montecarlo-slurm)
#   MC_SHARDS  number of shards           (default: 8)
#   MC_RUNS, MC_SEED, MC_SPEC             passed on as --runs, --seed, --spec
#   MC_WAIT=1  block until the merge job has finished and exit with its status
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=$(realpath "${MC_BIN:-$here/../../target/release/montecarlo}")
[ -x "$bin" ] || { echo "no montecarlo binary at $bin (cargo build --release -p case-study --bin montecarlo)" >&2; exit 2; }
mkdir -p "${MC_WORK:-out/montecarlo-slurm}/logs"
work=$(realpath "${MC_WORK:-out/montecarlo-slurm}")
shards=${MC_SHARDS:-8}
export MC_BIN="$bin" MC_WORK="$work"
[ -n "${MC_SPEC:-}" ] && export MC_SPEC="$(realpath "$MC_SPEC")"
array=$(sbatch --parsable --array=0-$((shards - 1)) -o "$work/logs/%A_%a.log" --export=ALL "$here/montecarlo.sbatch")
echo "submitted shard array $array ($shards tasks)"
dirs=$(for k in $(seq 0 $((shards - 1))); do printf '%q ' "$work/shard-$k"; done)
wait_flag=()
[ "${MC_WAIT:-0}" = 1 ] && wait_flag=(--wait)
merge=$(sbatch --parsable "${wait_flag[@]}" --dependency=afterok:"$array" --kill-on-invalid-dep=yes \
  -o "$work/logs/merge_%j.log" --job-name=mc-merge \
  --wrap "$(printf '%q' "$bin") merge $dirs --out $(printf '%q' "$work/merged")")
echo "submitted merge job $merge (runs after every shard succeeded); result: $work/merged"
