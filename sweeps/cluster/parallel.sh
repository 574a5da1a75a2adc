#!/bin/bash
# A sweep as N shards run by GNU parallel: on this machine, or over ssh on several hosts that
# share the output directory (add -S host1,host2 to the parallel line).
#
#     sweeps/cluster/parallel.sh                        # 4 shards of sweeps/overnight.toml
#     N=3 JOBS=3 SPEC=sweeps/smoke.toml OUT=out/smoke sweeps/cluster/parallel.sh
#
# Each shard is `trainsweep sweep SPEC --out OUT --resume --shard I/N`; run the script again
# after any stop and only the missing chunks are written. The exit code is trainsweep's
# (non-zero if any shard failed; the others are stopped).
set -euo pipefail

SPEC=${SPEC:-sweeps/overnight.toml}
OUT=${OUT:-out/overnight}
# The binary: $TRAINSWEEP, else trainsweep on PATH, else this checkout's release build.
if [ -z "${TRAINSWEEP:-}" ]; then
    if command -v trainsweep >/dev/null 2>&1; then
        TRAINSWEEP=trainsweep
    else
        TRAINSWEEP="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)/target/release/trainsweep"
    fi
fi
N=${N:-4}
JOBS=${JOBS:-$N}
THREADS=${THREADS:-$(( ($(nproc) + JOBS - 1) / JOBS ))}

parallel --jobs "$JOBS" --halt soon,fail=1 --line-buffer --tagstring 'shard {}' \
    "$TRAINSWEEP" sweep "$SPEC" --out "$OUT" --resume --shard "{}/$N" --threads "$THREADS" \
    --quiet ::: $(seq 0 $((N - 1)))

"$TRAINSWEEP" verify "$OUT" --quick
