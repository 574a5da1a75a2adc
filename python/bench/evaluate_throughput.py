"""`trainsweep.evaluate` on a sweep's own designs, against the sweep itself (docs/performance.md).

    .venv/bin/python python/bench/evaluate_throughput.py [--samples 131072] [--out DIR]

1. `trainsweep.sweep` of a Latin hypercube (`samples` x 7 materials x 2 placements rows,
   keep = "all", seed 1: the designs of `cargo bench --bench sweep -- two_threads`), timed.
2. The dataset read back with Polars; `trainsweep.evaluate(df)` on it, timed, best of 5.
3. In a fresh process: the most resident memory `evaluate` adds, against the result's size.
Prints rows/s of each and the memory ratio.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import polars as pl

import trainsweep


def load(out: Path) -> pl.DataFrame:
    return pl.read_parquet(out / "**" / "*.parquet", hive_partitioning=True)


def rss() -> int:
    """This process's resident memory now, in bytes."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def memory(out: Path) -> dict:
    """Run in a process of its own: the most resident memory `evaluate` adds while it runs
    (sampled every millisecond by a Python thread, which runs since the GIL is released)."""
    df = load(out)
    before = rss()
    peak = [before]
    done = threading.Event()

    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], rss())
            time.sleep(0.001)

    sampler = threading.Thread(target=sample)
    sampler.start()
    table = trainsweep.evaluate(df)
    done.set()
    sampler.join()
    peak[0] = max(peak[0], rss())
    return {"rows": table.num_rows, "result_bytes": table.nbytes, "peak_added_bytes": peak[0] - before}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1 << 17)
    ap.add_argument("--out", type=Path, default=Path("out/bench-evaluate"))
    ap.add_argument("--memory", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory:
        print(json.dumps(memory(args.out)))
        return
    spec = {"name": "bench", "sampler": "lhs", "samples": args.samples, "seed": 1,
            "output": {"keep": "all"}}
    sweeps = []
    for _ in range(3):
        shutil.rmtree(args.out, ignore_errors=True)
        Path(str(args.out) + ".summary.json").unlink(missing_ok=True)
        start = time.perf_counter()
        summary = trainsweep.sweep(spec, out=args.out)
        sweeps.append(time.perf_counter() - start)
    rows = summary["rows"]
    df = load(args.out)
    assert df.height == rows
    runs = []
    for _ in range(5):
        start = time.perf_counter()
        table = trainsweep.evaluate(df)
        runs.append(time.perf_counter() - start)
    assert table.num_rows == rows
    mem = json.loads(subprocess.run(
        [sys.executable, __file__, "--memory", "--out", str(args.out)],
        check=True, capture_output=True, text=True).stdout)
    print(f"rows {rows:,}")
    print(f"sweep keep=all: best {min(sweeps):.3f} s, {rows / min(sweeps) / 1e6:.2f} M rows/s "
          f"(runs {', '.join(f'{s:.3f}' for s in sweeps)})")
    print(f"evaluate(polars df): best {min(runs):.3f} s, {rows / min(runs) / 1e6:.2f} M rows/s "
          f"(runs {', '.join(f'{s:.3f}' for s in runs)})")
    print(f"memory: result {mem['result_bytes'] / 1e6:.1f} MB, peak RSS added by evaluate "
          f"{mem['peak_added_bytes'] / 1e6:.1f} MB = {mem['peak_added_bytes'] / mem['result_bytes']:.2f}x")


if __name__ == "__main__":
    main()
