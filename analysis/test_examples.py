"""The examples of analysis/examples/ run as a user runs them (smaller), and say what they claim."""

from __future__ import annotations

import sys
from pathlib import Path

import polars as pl

import trainsweep

sys.path.insert(0, str(Path(__file__).resolve().parent / "examples"))

import feasible_region  # noqa: E402
import scipy_vs_refine  # noqa: E402


def finish(design: dict, material: str, placement: str) -> dict:
    rows = trainsweep.evaluate({k: [v] for k, v in design.items()}, material=material,
                               placement=placement)
    return rows.to_pylist()[0]


def test_scipy_and_refine_both_find_a_feasible_train_and_refine_is_not_slower(tmp_path, capsys):
    got = scipy_vs_refine.main(["--maxiter", "80", "--samples", "4000", "--out", str(tmp_path)])
    de = finish(got["scipy"], "copper", "behind")
    nm = finish(got["refine"], "copper", "behind")
    assert de["feasible"] and nm["feasible"]
    assert nm["t_finish_s"] <= de["t_finish_s"] + 1e-9
    assert de["t_finish_s"] - nm["t_finish_s"] < 0.3  # the penalised search gets close
    text = capsys.readouterr().out
    assert "| scipy differential_evolution |" in text and "| trainsweep sweep + refine |" in text
    # run again: the sweep's dataset is reused (resume), the answer is the same
    again = scipy_vs_refine.main(["--maxiter", "80", "--samples", "4000", "--out", str(tmp_path)])
    assert again == got


def test_the_feasible_region_example_plots_and_finds_the_fastest(tmp_path):
    fastest = feasible_region.main(["--samples", "20000", "--out", str(tmp_path)])
    png = tmp_path / "feasible_region.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 20_000
    copper = fastest.filter((pl.col("material") == "copper") & (pl.col("placement") == "behind"))
    assert copper.height == 1
    # the fastest feasible row of the dataset, read back independently with pyarrow
    import pyarrow.dataset as ds

    t = ds.dataset(tmp_path / "data", format="parquet", partitioning="hive").to_table()
    rows = pl.from_arrow(t).filter(
        pl.col("feasible") & (pl.col("material") == "copper") & (pl.col("placement") == "behind")
    )
    assert copper["t_finish_s"][0] == rows["t_finish_s"].min()
