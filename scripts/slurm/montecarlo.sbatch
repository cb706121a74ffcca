#!/usr/bin/env bash
# One shard of a Monte Carlo sweep, as one task of a Slurm job array.
# Submitted by submit.sh (which also queues the dependent merge job); by hand:
#   sbatch --array=0-7 -o logs/%A_%a.log --export=ALL,MC_BIN=...,MC_WORK=...,MC_RUNS=10000 montecarlo.sbatch
# Task i of an array of N tasks runs the runs whose index ≡ i (mod N) into $MC_WORK/shard-i.
#SBATCH --job-name=mc-shard
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?run this as a Slurm job array (sbatch --array=0-N)}"
: "${MC_BIN:?MC_BIN must name the montecarlo binary}" "${MC_WORK:?MC_WORK must name the output folder}"
k=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
n=${SLURM_ARRAY_TASK_COUNT:?}
args=(--shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$MC_WORK/shard-$k")
[ -n "${MC_RUNS:-}" ] && args+=(--runs "$MC_RUNS")
[ -n "${MC_SEED:-}" ] && args+=(--seed "$MC_SEED")
[ -n "${MC_SPEC:-}" ] && args+=(--spec "$MC_SPEC")
exec "$MC_BIN" "${args[@]}"
