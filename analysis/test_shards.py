"""Shards of a sweep, loaded as one dataset: the recipe in sweeps/cluster/README.md.

Runs sweeps/smoke.toml whole and as three shards (separate processes of the real binary, all
at once, into one directory), then loads the union with Polars and DuckDB exactly as the
README shows and checks that it is the unsharded dataset, row for row and value for value.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import duckdb
import polars as pl
from polars.testing import assert_frame_equal

from test_sweep_analysis import ROOT, binary

KEY = ["material", "placement", "sample_id"]


def sweep(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(binary()), "sweep", str(ROOT / "sweeps" / "smoke.toml"), "--out", str(out),
         "--quiet", "--json", "--resume", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(p: subprocess.Popen) -> dict:
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    return json.loads(out)


def load_polars(path: Path) -> pl.DataFrame:
    return (
        pl.scan_parquet(f"{path}/**/*.parquet", hive_partitioning=True)
        .collect()
        .sort(KEY)
    )


def test_the_union_of_three_shards_is_the_unsharded_dataset(tmp_path):
    whole = tmp_path / "whole"
    finish(sweep(whole))
    union = tmp_path / "union"
    shards = [sweep(union, "--shard", f"{i}/3") for i in range(3)]
    summaries = [finish(p) for p in shards]
    assert [s["shard"] for s in summaries] == ["0/3", "1/3", "2/3"]
    assert sum(s["files"] for s in summaries) == 21

    a, b = load_polars(whole), load_polars(union)
    assert b.height == 28_000
    assert_frame_equal(a, b)

    q = """select material, placement, count(*) as rows, sum(feasible::int) as feasible,
                  min(t_finish_s) filter (where feasible) as best
           from read_parquet('{}/**/*.parquet', hive_partitioning = true)
           group by all order by all"""
    assert duckdb.sql(q.format(whole)).fetchall() == duckdb.sql(q.format(union)).fetchall()

    # The summary the last shard wrote for the whole union is the unsharded run's.
    got = json.loads((tmp_path / "union.summary.json").read_text())
    want = json.loads((tmp_path / "whole.summary.json").read_text())
    assert got["groups"] == want["groups"]


def test_shards_in_separate_directories_load_together(tmp_path):
    whole = tmp_path / "whole"
    finish(sweep(whole))
    dirs = [tmp_path / f"node{i}" / "smoke" for i in range(2)]
    for i, d in enumerate(dirs):
        finish(sweep(d, "--shard", f"{i}/2"))
    both = (
        pl.scan_parquet([f"{d}/**/*.parquet" for d in dirs], hive_partitioning=True)
        .collect()
        .sort(KEY)
    )
    assert_frame_equal(load_polars(whole), both)
    n = duckdb.sql(
        "select count(*) from read_parquet([{}], hive_partitioning = true)".format(
            ", ".join(f"'{d}/**/*.parquet'" for d in dirs)
        )
    ).fetchall()[0][0]
    assert n == 28_000
