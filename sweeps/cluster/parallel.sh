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
# The binary: $TRAINSWEEP, else trainsweep on PATH, else this checkout's release build (in
# $CARGO_TARGET_DIR when that is set).
if [ -z "${TRAINSWEEP:-}" ]; then
    if command -v trainsweep >/dev/null 2>&1; then
        TRAINSWEEP=trainsweep
    else
        checkout="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
        target="${CARGO_TARGET_DIR:-$checkout/target}"
        case "$target" in /*) ;; *) target="$checkout/$target" ;; esac
        TRAINSWEEP="$target/release/trainsweep"
        if [ ! -x "$TRAINSWEEP" ]; then
            echo "error: no trainsweep binary: not on PATH, and no $TRAINSWEEP; run" \
                 "'cargo build --release' in $checkout, or set TRAINSWEEP=/path/to/trainsweep" >&2
            exit 2
        fi
    fi
fi
N=${N:-4}
JOBS=${JOBS:-$N}
for var in N JOBS; do
    if ! [[ "${!var}" =~ ^[1-9][0-9]*$ ]]; then
        what="the number of shards"
        [ "$var" = JOBS ] && what="the number of shards run at once"
        echo "error: $var=${!var}: $what must be a whole number of at least 1, e.g. $var=4" >&2
        exit 2
    fi
done
THREADS=${THREADS:-$(( ($(nproc) + JOBS - 1) / JOBS ))}

parallel --jobs "$JOBS" --halt soon,fail=1 --line-buffer --tagstring 'shard {}' \
    "$TRAINSWEEP" sweep "$SPEC" --out "$OUT" --resume --shard "{}/$N" --threads "$THREADS" \
    --quiet ::: $(seq 0 $((N - 1)))

"$TRAINSWEEP" verify "$OUT" --quick
