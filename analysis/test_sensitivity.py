"""The sensitivity script: SALib's indices on Ishigami's function (known in closed form), a
small real run through `trainsweep.evaluate`, and its rows against `trainsweep sweep` with
the table sampler (the script's way before the Python package: the same outputs, so the same
indices)."""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sensitivity

ROOT = Path(__file__).resolve().parent.parent


def ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[list[float], list[float]]:
    """Closed-form first-order and total indices (Ishigami and Homma 1990)."""
    pi = math.pi
    v1 = 0.5 * (1 + b * pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * pi**8 * (1 / 18 - 1 / 50)
    var = v1 + v2 + v13
    return [v1 / var, v2 / var, 0.0], [(v1 + v13) / var, v2 / var, v13 / var]


def test_the_indices_of_ishigamis_function_match_the_closed_form():
    prob = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    x = sensitivity.saltelli(prob, 4096, seed=1)
    assert x.shape == (4096 * 5, 3)
    res = sensitivity.indices(prob, ishigami(x), seed=1)
    s1, st = ishigami_indices()
    for i, name in enumerate(prob["names"]):
        assert res[name]["S1"] == pytest.approx(s1[i], abs=0.03), name
        assert res[name]["ST"] == pytest.approx(st[i], abs=0.03), name
        assert 0 < res[name]["ST_conf"] < 0.1
    var, resolved = sensitivity.top_variable(res)
    assert var == "x1" and resolved  # ST 0.558 vs 0.442


def test_a_constant_output_has_no_indices_and_non_finishers_are_censored():
    prob = sensitivity.problem()
    assert sensitivity.indices(prob, np.ones(80), seed=0) is None
    t = sensitivity.finish_time(np.array([5.5, np.nan, 6.25, np.nan]))
    assert list(t) == [5.5, 6.25, 6.25, 6.25]
    assert sensitivity.finish_time(np.array([np.nan, np.nan])) is None


def test_every_seed_reproduces_the_bootstrap_zero_included():
    prob = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
    x = sensitivity.saltelli(prob, 256, seed=0)
    y = ishigami(x)
    for seed in (0, 7):
        np.random.seed(12345)  # whatever the global generator held before
        first = sensitivity.indices(prob, y, seed=seed)
        np.random.seed(999)
        assert sensitivity.indices(prob, y, seed=seed) == first, seed


def test_feasibility_carried_by_a_few_designs_has_no_indices():
    prob = sensitivity.problem()
    x = sensitivity.saltelli(prob, 64, seed=0)
    few = np.zeros(len(x))
    few[: sensitivity.MIN_FEASIBLE - 1] = 1.0
    enough = np.zeros(len(x))
    enough[: sensitivity.MIN_FEASIBLE] = 1.0
    zeros = {name: np.zeros(len(x)) + np.arange(len(x)) for name in sensitivity.OUTPUTS}
    res = sensitivity.analyse(prob, {**zeros, "feasible": few}, seed=0)
    assert res["feasible"] is None
    assert sensitivity.no_indices("feasible", 1) == "1 feasible design: no information"
    assert sensitivity.no_indices("feasible", 0) == "does not vary"
    res = sensitivity.analyse(prob, {**zeros, "feasible": enough}, seed=0)
    assert res["feasible"] is not None
    res = sensitivity.analyse(prob, {**zeros, "feasible": 1.0 - few}, seed=0)
    assert res["feasible"] is None, "a few infeasible designs say as little"


@pytest.fixture(scope="module")
def binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = Path(os.environ.get("TRAINSWEEP_BIN", ROOT / target / "release" / "trainsweep"))
    if not path.exists():
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    return path


def test_a_small_real_run_writes_the_indices_of_every_output(tmp_path, capsys):
    out = tmp_path / "sens"
    code = sensitivity.main(["--samples", "256", "--materials", "copper", "pvc", "--out", str(out)])
    assert code == 0
    res = json.loads((out / "sensitivity.json").read_text())
    assert list(res) == ["pvc", "copper"]
    for m in res:
        assert set(res[m]) == set(sensitivity.OUTPUTS)
        for name in ("t_finish_s", "x_stop_m", "margin_wheel_slip_n", "margin_height_m"):
            got = res[m][name]
            assert set(got) == set(sensitivity.VARIABLES), (m, name)
            for v in got.values():
                assert set(v) == {"S1", "ST", "S1_conf", "ST_conf"}
                assert all(isinstance(x, float) for x in v.values())
        # the height margin depends on the tank radius alone (piston behind): the other total
        # indices are exactly 0, and its own are 1
        h = res[m]["margin_height_m"]
        assert h["tank_radius_m"]["ST"] == pytest.approx(1.0, abs=1e-3)
        assert h["tank_radius_m"]["S1"] == pytest.approx(1.0, abs=1e-3)
        assert max(abs(h[v]["ST"]) for v in sensitivity.VARIABLES if v != "tank_radius_m") < 1e-12
    # no PVC design of this sample is feasible: no indices, written as null
    assert res["pvc"]["feasible"] is None
    run = json.loads((out / "run.json").read_text())
    assert run["rows"] == 256 * 8 and run["placement"] == "behind"
    assert run["top_total_index"]["pvc"]["feasible"] is None
    assert (out / "sensitivity.png").read_bytes()[:4] == b"\x89PNG"
    assert "copper" in capsys.readouterr().out


def table_sweep(binary: Path, x: np.ndarray, materials: list[str], placement: str, out: Path):
    """The sample as a design table through `trainsweep sweep` (sampler = "table"): per
    material, each output by row."""
    import pyarrow.dataset as pads

    out.mkdir(parents=True)
    with (out / "designs.csv").open("w") as f:
        f.write("design_id," + ",".join(sensitivity.VARIABLES) + "\n")
        for i, row in enumerate(x):
            f.write(f"{i}," + ",".join(repr(float(v)) for v in row) + "\n")
    spec = out / "sensitivity.toml"
    spec.write_text(
        'name = "sensitivity"\nsampler = "table"\ndesigns = "designs.csv"\n'
        f"materials = {json.dumps(materials)}\nplacements = [{json.dumps(placement)}]\n"
    )
    subprocess.run([str(binary), "sweep", str(spec), "--out", str(out / "data"), "--quiet"],
                   check=True, capture_output=True)
    t = pads.dataset(out / "data", format="parquet", partitioning="hive").to_table()
    mat = np.asarray(t.column("material").to_pylist())
    ids = t.column("design_id").to_numpy()
    res = {}
    for m in materials:
        sel = np.flatnonzero(mat == m)
        order = sel[np.argsort(ids[sel], kind="stable")]
        assert np.array_equal(ids[order], np.arange(len(x)))
        res[m] = {c: t.column(c).to_numpy(zero_copy_only=False)[order].astype(float)
                  for c in sensitivity.OUTPUTS}
    return res


def test_the_outputs_and_indices_are_those_of_a_table_sweep(tmp_path, binary):
    prob = sensitivity.problem()
    x = sensitivity.saltelli(prob, 128, seed=3)
    materials = ["copper", "aluminum_6061"]
    got = sensitivity.evaluate(x, materials, "underneath")
    want = table_sweep(binary, x, materials, "underneath", tmp_path / "table")
    for m in materials:
        for c in sensitivity.OUTPUTS:
            np.testing.assert_array_equal(got[m][c], want[m][c], err_msg=f"{m} {c}")
        assert sensitivity.analyse(prob, got[m], 0) == sensitivity.analyse(prob, want[m], 0)
