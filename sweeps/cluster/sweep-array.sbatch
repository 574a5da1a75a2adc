#!/bin/bash
# A sweep as a Slurm job array: each array task is one shard of the sweep's chunks.
#
#     sbatch --array=0-7 sweeps/cluster/sweep-array.sbatch            # 8 shards
#     SPEC=sweeps/my.toml OUT=/scratch/$USER/my sbatch --array=0-15 sweeps/cluster/sweep-array.sbatch
#
# trainsweep reads its shard from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT (any first
# index and step work: --array=1-8 or --array=0-14:2 too), so every task runs the same
# command. All tasks write into one directory on a shared file system; chunk files have
# distinct names, so they never clash. --resume makes a requeued or re-submitted task keep
# what it already finished, and the last task to finish writes OUT.summary.json for the
# whole sweep. Resubmitting the same array after a failure finishes only what is missing.
#
# To resubmit only some tasks, pin the number of shards, because Slurm then counts only the
# tasks of the new array: with --array=0-7 at first,
#
#     SHARDS=8 sbatch --array=3,5 sweeps/cluster/sweep-array.sbatch      # shards 3/8 and 5/8
#
# Resources: 2 CPUs and 512 MB per task fit the smallest nodes (a test starts a real single-node
# Slurm with 2 CPUs and 1000 MB and runs this script on it). A request larger than every node
# does not fail: the tasks wait in the queue for ever (squeue shows PartitionConfig or
# Resources), so raise --cpus-per-task only to what your nodes have, e.g.
# `sbatch --cpus-per-task=16 --mem=2G --array=0-7 ...`; each task runs that many threads.
# Memory (measured on 2 threads): about 22 MB with keep = "feasible", about 210 MB with
# keep = "all" (one row group of compressed pages). Time: rows / rate / number of shards, where
# the rate measured on 2 cores is 1.4 to 1.7 M rows/s with keep = "all" and 2.6 to 3.7 M with
# keep = "feasible"; it grows with the cores per task.
#
# Slurm runs a copy of this script from its spool directory, in the directory sbatch was called
# from (SLURM_SUBMIT_DIR): submit from the checkout so the relative SPEC and OUT and the
# checkout's release build are found, or give absolute paths and TRAINSWEEP.
#SBATCH --job-name=trainsweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=512M
#SBATCH --time=04:00:00
#SBATCH --requeue
#SBATCH --output=trainsweep-%A_%a.log
set -euo pipefail

SPEC=${SPEC:-sweeps/overnight.toml}
OUT=${OUT:-out/overnight}
# The binary: $TRAINSWEEP, else trainsweep on PATH, else the release build of the checkout
# sbatch was called from (under Slurm this file is a copy in the spool directory, so its own
# location says nothing), else of the checkout this file is in (when run with bash directly).
if [ -z "${TRAINSWEEP:-}" ]; then
    if command -v trainsweep >/dev/null 2>&1; then
        TRAINSWEEP=trainsweep
    else
        TRAINSWEEP=""
        for base in "${SLURM_SUBMIT_DIR:-}" "$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"; do
            if [ -n "$base" ] && [ -x "$base/target/release/trainsweep" ]; then
                TRAINSWEEP="$base/target/release/trainsweep"
                break
            fi
        done
        if [ -z "$TRAINSWEEP" ]; then
            echo "error: no trainsweep binary: not on PATH, and no target/release/trainsweep in" \
                 "the submit directory ${SLURM_SUBMIT_DIR:-(not under Slurm)}; run" \
                 "'cargo build --release' in the checkout and submit from there, or set" \
                 "TRAINSWEEP=/path/to/trainsweep" >&2
            exit 2
        fi
    fi
fi
THREADS=${SLURM_CPUS_PER_TASK:-$(nproc)}
SHARD=()
if [ -n "${SHARDS:-}" ]; then
    if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
        echo "error: SHARDS=$SHARDS pins the number of shards of a Slurm job array, but this is" \
             "not an array task (SLURM_ARRAY_TASK_ID is not set): submit it with sbatch" \
             "--array=..., or run one shard directly with trainsweep sweep SPEC --out OUT" \
             "--resume --shard I/$SHARDS" >&2
        exit 2
    fi
    SHARD=(--shard "$SLURM_ARRAY_TASK_ID/$SHARDS")   # else trainsweep reads the array's env
fi

# exec: Slurm's SIGTERM (time limit, preemption, scancel) reaches trainsweep itself, which
# stops cleanly within a second: finished chunks stay, the one in progress is dropped whole.
exec "$TRAINSWEEP" sweep "$SPEC" --out "$OUT" --resume --threads "$THREADS" --log-every 300 \
    "${SHARD[@]}"
