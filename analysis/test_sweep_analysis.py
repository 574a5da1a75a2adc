"""The dataset of the real binary, read by Polars, pandas, pyarrow and DuckDB.

Builds (or finds) the release binary, runs sweeps/smoke.toml into a temporary directory, and
checks the schema, the row count (designs x materials x placements), a few rows against
`trainsweep simulate --json`, and the analysis script. Set TRAINSWEEP_BIN to use another binary.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow.dataset as pads
import pytest

import sweep_analysis

ROOT = Path(__file__).resolve().parent.parent
MATERIALS = [
    "pvc",
    "acrylic",
    "galvanized_steel",
    "stainless_steel",
    "titanium",
    "copper",
    "aluminum_6061",
]
MARGINS = {
    "height": "margin_height_m",
    "width": "margin_width_m",
    "length": "margin_length_m",
    "gear": "margin_gear_m",
    "wheel_slip": "margin_wheel_slip_n",
    "finish": "margin_finish_m",
    "track_end": "margin_track_end_m",
    "bounds": "margin_bounds",
}
FLOAT_COLUMNS = [
    *sweep_analysis.DESIGN_VARIABLES,
    *MARGINS.values(),
    "t_finish_s",
    "x_stop_m",
    "v_max_m_s",
    "t_thrust_end_s",
    "mass_kg",
    "tank_volume_m3",
    "train_height_m",
    "train_length_m",
    "max_traction_n",
]
SCHEMA = {
    "sample_id": pl.UInt64,
    "placement": pl.String,
    **{c: pl.Float64 for c in sweep_analysis.DESIGN_VARIABLES},
    "feasible": pl.Boolean,
    "status": pl.String,
    "violations": pl.List(pl.String),
    **{c: pl.Float64 for c in FLOAT_COLUMNS if c not in sweep_analysis.DESIGN_VARIABLES},
}


def binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = Path(os.environ.get("TRAINSWEEP_BIN", ROOT / target / "release" / "trainsweep"))
    if not path.exists():
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    assert path.exists(), f"no trainsweep binary at {path}"
    return path


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """(dataset directory, summary) of sweeps/smoke.toml."""
    out = tmp_path_factory.mktemp("sweep") / "smoke"
    done = subprocess.run(
        [str(binary()), "sweep", str(ROOT / "sweeps" / "smoke.toml"), "--out", str(out), "--quiet", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout)


def expected_rows(summary) -> int:
    materials = {g["material"] for g in summary["groups"]}
    placements = {g["placement"] for g in summary["groups"]}
    return summary["designs_per_group"] * len(materials) * len(placements)


def test_polars_reads_the_schema_and_every_row(smoke):
    out, summary = smoke
    df = pl.scan_parquet(f"{out}/**/*.parquet", hive_partitioning=True).collect()
    assert expected_rows(summary) == 2000 * 7 * 2
    assert df.height == expected_rows(summary) == summary["rows_written"]
    assert dict(df.schema) == {**SCHEMA, "material": pl.String}
    assert sorted(df["material"].unique()) == sorted(MATERIALS)
    counts = df.group_by("material", "placement").len()
    assert counts.height == 14 and (counts["len"] == 2000).all()
    # the same design point for every material and placement
    a = df.filter((pl.col("material") == "pvc") & (pl.col("placement") == "behind")).sort("sample_id")
    b = df.filter((pl.col("material") == "copper") & (pl.col("placement") == "underneath")).sort("sample_id")
    assert a.select(sweep_analysis.DESIGN_VARIABLES).equals(b.select(sweep_analysis.DESIGN_VARIABLES))
    # feasible rows break nothing and finish; the others list what they break
    assert (df.filter(pl.col("feasible"))["violations"].list.len() == 0).all()
    assert (df.filter(~pl.col("feasible"))["violations"].list.len() > 0).all()
    assert df.filter(pl.col("feasible"))["t_finish_s"].null_count() == 0


def test_pandas_reads_the_dataset_directory(smoke):
    out, summary = smoke
    df = pd.read_parquet(out)
    assert len(df) == expected_rows(summary)
    assert set(df["material"].astype(str)) == set(MATERIALS)
    assert str(df["sample_id"].dtype) == "uint64"
    assert df["feasible"].dtype == bool
    row = df.iloc[0]
    assert all(isinstance(v, str) for v in row["violations"])


def test_pyarrow_reads_the_hive_partitions(smoke):
    out, summary = smoke
    ds = pads.dataset(out, format="parquet", partitioning="hive")
    table = ds.to_table()
    assert table.num_rows == expected_rows(summary)
    assert "material" in table.schema.names
    assert str(table.schema.field("violations").type) == "list<element: string not null>"
    pvc = ds.to_table(filter=pads.field("material") == "pvc")
    assert pvc.num_rows == 4000


def test_duckdb_counts_the_same_feasible_designs_as_the_summary(smoke):
    out, summary = smoke
    rows = duckdb.sql(
        f"select material, placement, count(*), sum(feasible::int) "
        f"from read_parquet('{out}/**/*.parquet', hive_partitioning=true) group by 1, 2"
    ).fetchall()
    got = {(m, p): (n, f) for m, p, n, f in rows}
    for g in summary["groups"]:
        assert got[(g["material"], g["placement"])] == (g["designs"], g["feasible"])


def simulate(row: dict, tmp: Path) -> dict | None:
    """`trainsweep simulate --json` of one row's design, or None when simulate is not built."""
    flags = {
        "tank_length_m": "--tank-length",
        "tank_radius_m": "--tank-radius",
        "p0_gauge_pa": "--pressure",
        "gear_radius_m": "--gear-radius",
        "stroke_m": "--stroke",
        "piston_radius_m": "--piston-radius",
    }
    cmd = [str(binary()), "simulate", "--json", "--allow-out-of-bounds", "--out", str(tmp)]
    for col, flag in flags.items():
        cmd += [flag, repr(row[col])]  # repr: the shortest text that round-trips the f64
    cmd += ["--material", row["material"], "--placement", row["placement"]]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if "not built yet" in done.stderr:
        return None
    assert done.returncode in (0, 1), done.stderr
    assert done.returncode == (0 if row["feasible"] else 1)
    return json.loads(done.stdout)


def close(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-9)


def test_rows_agree_with_trainsweep_simulate(smoke, tmp_path):
    out, _ = smoke
    df = pl.scan_parquet(f"{out}/**/*.parquet", hive_partitioning=True).collect()
    assert df["feasible"].sum() > 0, "the smoke sweep should hold feasible designs"
    picks = pl.concat(
        [
            df.filter(pl.col("feasible")).sort("t_finish_s", "sample_id").head(2),
            df.filter((pl.col("status") == "ok") & ~pl.col("feasible")).sort("sample_id").head(2),
            df.filter(pl.col("status") != "ok").sort("sample_id").head(2),
            df.filter(pl.col("placement") == "underneath").sort("material", "sample_id").head(2),
        ]
    )
    assert picks.height >= 6
    for row in picks.iter_rows(named=True):
        sim = simulate(row, tmp_path)
        if sim is None:
            pytest.skip("trainsweep simulate is not built yet")
        assert sim["feasible"] == row["feasible"]
        assert sim["status"] == row["status"]
        assert sim["violations"] == row["violations"]
        for name, col in MARGINS.items():
            assert close(sim["margins"][name], row[col]), (name, sim["margins"][name], row[col])
        for col in [
            "t_finish_s",
            "x_stop_m",
            "v_max_m_s",
            "t_thrust_end_s",
            "mass_kg",
            "tank_volume_m3",
            "train_height_m",
            "train_length_m",
            "max_traction_n",
        ]:
            assert close(sim[col], row[col]), (col, sim[col], row[col])


def test_the_analysis_script_prints_the_tables_and_draws_the_map(smoke, tmp_path, capsys):
    out, summary = smoke
    png = tmp_path / "map.png"
    assert sweep_analysis.main([str(out), "--png", str(png), "--bins", "12"]) == 0
    text = capsys.readouterr().out
    for m in MATERIALS:
        assert m in text
    assert "fastest feasible designs" in text
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = sweep_analysis.feasibility_table(sweep_analysis.load(out))
    assert table["designs"].sum() == expected_rows(summary)
    by_group = {(r["material"], r["placement"]): r for r in table.iter_rows(named=True)}
    for g in summary["groups"]:
        r = by_group[(g["material"], g["placement"])]
        assert r["feasible"] == g["feasible"]
        for c in sweep_analysis.CONSTRAINTS:
            assert r[c] == g["violations"][c], c


def test_the_analysis_script_refuses_a_directory_without_a_dataset(tmp_path, capsys):
    assert sweep_analysis.main([str(tmp_path)]) == 2
    assert "holds no trainsweep dataset" in capsys.readouterr().err


def test_axis_labels_name_the_variable_and_its_unit():
    assert sweep_analysis.label("p0_gauge_pa") == "initial gauge pressure P0 (Pa)"
    assert sweep_analysis.label("tank_radius_m") == "tank outer radius r_o (m)"
    assert sweep_analysis.label("v_max_m_s") == "v max (m/s)"
    assert sweep_analysis.label("t_finish_s") == "t finish (s)"
    assert sweep_analysis.label("material") == "material"
