"""The Python package against the command line: `trainsweep sweep` rows and `trainsweep
simulate --json` for the same designs, every input kind, every bad input.

The binary is $TRAINSWEEP_BIN or target/release/trainsweep (scripts/test builds it)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pytest

import trainsweep

ROOT = Path(__file__).resolve().parents[2]

DESIGN = {
    "tank_length_m": 0.25,
    "tank_radius_m": 0.115,
    "p0_gauge_pa": 96000.0,
    "gear_radius_m": 0.005,
    "stroke_m": 0.3,
    "piston_radius_m": 0.032,
}
FLAGS = {
    "tank_length_m": "--tank-length",
    "tank_radius_m": "--tank-radius",
    "p0_gauge_pa": "--pressure",
    "gear_radius_m": "--gear-radius",
    "stroke_m": "--stroke",
    "piston_radius_m": "--piston-radius",
}


def random_designs(n: int, seed: int = 1) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "tank_length_m": rng.uniform(0.2, 0.3, n),
        "tank_radius_m": rng.uniform(0.05, 0.2, n),
        "p0_gauge_pa": rng.uniform(70e3, 200e3, n),
        "gear_radius_m": rng.uniform(0.002, 0.01, n),
        "stroke_m": rng.uniform(0.1, 0.5, n),
        "piston_radius_m": rng.uniform(0.02, 0.04, n),
    }


def binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = Path(os.environ.get("TRAINSWEEP_BIN", target / "release" / "trainsweep"))
    assert path.exists(), f"no trainsweep binary at {path}: cargo build --release first"
    return path


def cli_simulate(design: dict, material: str, placement: str, tmp: Path, *extra) -> dict:
    cmd = [str(binary()), "simulate", "--json", "--out", str(tmp), *extra]
    for col, flag in FLAGS.items():
        cmd += [flag, repr(float(design[col]))]
    cmd += ["--material", material, "--placement", placement]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode in (0, 1), done.stderr
    return json.loads(done.stdout)


def cli_error(args: list[str]) -> str:
    done = subprocess.run([str(binary()), *args], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    return done.stderr.strip().removeprefix("error: ")


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """The rows of `trainsweep sweep sweeps/smoke.toml`, read with pyarrow, in a fixed order."""
    out = tmp_path_factory.mktemp("sweep") / "smoke"
    done = subprocess.run(
        [str(binary()), "sweep", str(ROOT / "sweeps" / "smoke.toml"), "--out", str(out), "--quiet", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    table = ds.dataset(out, format="parquet", partitioning="hive").to_table()
    table = table.replace_schema_metadata({"dir": str(out)})
    return table.sort_by([("material", "ascending"), ("placement", "ascending"), ("sample_id", "ascending")])


def smoke_dir(table: pa.Table) -> Path:
    return Path(table.schema.metadata[b"dir"].decode())


def some_rows(table: pa.Table, n: int = 300) -> pa.Table:
    """Every feasible row and an even spread of the others."""
    feasible = table.filter(pc.field("feasible"))
    step = max(1, table.num_rows // n)
    return pa.concat_tables([feasible, table.take(list(range(0, table.num_rows, step)))])


def plain(table: pa.Table) -> pa.Table:
    """Text columns as plain strings (the Parquet files carry no Arrow schema)."""
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_dictionary(col.type):
            col = col.cast(pa.string())
        elif pa.types.is_list(col.type) and pa.types.is_dictionary(col.type.value_type):
            col = col.cast(pa.list_(pa.field("element", pa.string(), nullable=False)))
        elif pa.types.is_large_string(col.type) or pa.types.is_dictionary(col.type):
            col = col.cast(pa.string())
        cols[name] = col
    return pa.table(cols)


# -- version and errors --------------------------------------------------------------------


def test_version_is_the_engines():
    text = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', text, re.M).group(1)
    assert trainsweep.__version__ == version
    done = subprocess.run([str(binary()), "--version"], capture_output=True, text=True)
    assert version in done.stdout


def test_error_types():
    assert issubclass(trainsweep.TrainsweepError, ValueError)
    assert issubclass(trainsweep.InternalError, RuntimeError)
    assert not issubclass(trainsweep.InternalError, ValueError)
    assert not issubclass(trainsweep.TrainsweepError, RuntimeError)


# -- evaluate: the sweep's own rows ----------------------------------------------------------


def test_evaluate_gives_the_sweeps_rows_exactly(smoke):
    rows = some_rows(smoke)
    got = trainsweep.evaluate(rows)
    assert got.num_rows == rows.num_rows
    expected = plain(rows.drop_columns(["sample_id"]))
    got = plain(got).select(expected.column_names)
    assert got.schema == expected.schema
    for name in expected.column_names:
        assert got.column(name).to_pylist() == expected.column(name).to_pylist(), name
    assert pc.sum(got.column("feasible")).as_py() > 0


def test_the_result_has_the_sweep_schemas_columns_and_types():
    got = trainsweep.evaluate({k: [v] for k, v in DESIGN.items()}, material="pvc", placement="behind")
    names = got.column_names
    assert names[0] == "material" and "sample_id" not in names
    parquet_names = [
        "placement", *trainsweep.DESIGN_COLUMNS, "feasible", "status", "violations",
        "margin_height_m", "margin_wheel_slip_n", "margin_bounds", "t_finish_s", "x_stop_m", "v_max_m_s", "t_thrust_end_s", "mass_kg",
        "tank_volume_m3", "train_height_m", "train_length_m", "max_traction_n",
    ]
    for n in parquet_names:
        assert n in names, n
    assert got.schema.field("feasible").type == pa.bool_()
    assert got.schema.field("status").type == pa.dictionary(pa.int8(), pa.string())
    assert got.schema.field("x_stop_m").type == pa.float64()


def test_evaluate_agrees_with_simulate_json(tmp_path):
    designs = {
        **random_designs(12, seed=7),
        "material": ["pvc", "acrylic", "galvanized_steel", "stainless_steel", "titanium", "copper"] * 2,
        "placement": ["behind", "underneath"] * 6,
    }
    got = trainsweep.evaluate(designs).to_pylist()
    for i, row in enumerate(got):
        design = {k: designs[k][i] for k in trainsweep.DESIGN_COLUMNS}
        cli = cli_simulate(design, designs["material"][i], designs["placement"][i], tmp_path / str(i))
        py = trainsweep.simulate(design, material=designs["material"][i], placement=designs["placement"][i])
        assert py == cli
        assert row["feasible"] == cli["feasible"]
        assert row["violations"] == cli["violations"]
        assert row["status"] == cli["status"]
        for key, value in cli.items():
            if key in row and isinstance(value, float):
                assert row[key] == value, key


def test_threads_do_not_change_the_result(smoke):
    rows = some_rows(smoke, 2000)
    one = trainsweep.evaluate(rows, threads=1)
    two = trainsweep.evaluate(rows, threads=2)
    many = trainsweep.evaluate(rows, threads=7)
    assert one.equals(two) and one.equals(many)


def test_empty_input_gives_an_empty_table():
    got = trainsweep.evaluate({k: [] for k in trainsweep.DESIGN_COLUMNS}, material="pvc", placement="behind")
    assert got.num_rows == 0
    assert "feasible" in got.column_names


# -- evaluate: every input kind gives the same table ----------------------------------------


def test_dict_pyarrow_polars_pandas_give_the_same_table(smoke):
    rows = some_rows(smoke, 100)
    base = trainsweep.evaluate(rows)
    data = {c: rows.column(c).to_pylist() for c in [*trainsweep.DESIGN_COLUMNS, "material", "placement"]}
    inputs = {
        "dict of lists": data,
        "dict of numpy": {k: (np.asarray(v) if k in trainsweep.DESIGN_COLUMNS else v) for k, v in data.items()},
        "record batch": rows.combine_chunks().to_batches()[0],
        "polars": pl.from_arrow(rows),
        "polars categorical": pl.from_arrow(rows).with_columns(
            pl.col("material").cast(pl.Categorical), pl.col("placement").cast(pl.Categorical)
        ),
        "pandas": rows.to_pandas(),
        "list of dicts": rows.to_pylist(),
        "polars lazy": pl.from_arrow(rows).lazy(),
        "numpy structured": np.rec.fromarrays(
            [np.asarray(data[c]) for c in data], names=list(data)
        ),
        "pandas categorical": rows.to_pandas().astype({"material": "category", "placement": "category"}),
        "float32 and int": pa.table(
            {
                **{c: rows.column(c).cast(pa.float32()) for c in trainsweep.DESIGN_COLUMNS},
                "p0_gauge_pa": pc.round(rows.column("p0_gauge_pa")).cast(pa.int64()),
                "material": rows.column("material").cast(pa.large_string()),
                "placement": rows.column("placement").dictionary_encode(),
            }
        ),
    }
    for what, value in inputs.items():
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no warning of Polars' or NumPy's on the way
            got = trainsweep.evaluate(value)
        if what == "float32 and int":
            # other numbers, but the same conversion as casting to float64 first
            expected = trainsweep.evaluate(
                {c: value.column(c).cast(pa.float64()) for c in trainsweep.DESIGN_COLUMNS}
                | {"material": data["material"], "placement": data["placement"]}
            )
            assert got.equals(expected), what
        else:
            assert got.equals(base), what


def test_one_chunk_in_gives_one_chunk_out_for_zero_copy_numpy(smoke):
    rows = pa.concat_tables([smoke] * 3).combine_chunks()
    assert rows.num_rows > 65_536  # more than one of the engine's batches
    designs = {c: rows.column(c).to_numpy() for c in trainsweep.DESIGN_COLUMNS} | {
        c: rows.column(c).cast(pa.string()) for c in ("material", "placement")
    }
    got = trainsweep.evaluate(designs)
    assert all(c.num_chunks == 1 for c in got.columns)
    assert got.column("x_stop_m").chunk(0).to_numpy(zero_copy_only=True).shape == (rows.num_rows,)
    assert got.column("x_stop_m").equals(rows.column("x_stop_m"))


def test_an_n_by_6_array_with_material_and_placement_keywords(smoke):
    rows = some_rows(smoke, 50)
    one = rows.filter(pc.and_(pc.equal(rows.column("material"), rows.column("material")[0]),
                              pc.equal(rows.column("placement"), rows.column("placement")[0])))
    m, pl_ = one.column("material")[0].as_py(), one.column("placement")[0].as_py()
    x = np.column_stack([one.column(c).to_numpy() for c in trainsweep.DESIGN_COLUMNS])
    got = trainsweep.evaluate(x, material=m, placement=pl_)
    assert got.equals(trainsweep.evaluate(one))
    with pytest.raises(trainsweep.TrainsweepError, match=r"\(n, 6\)"):
        trainsweep.evaluate(x[:, :5], material=m, placement=pl_)


def test_the_sweeps_dataset_read_with_polars_and_pandas_works_as_it_comes(smoke):
    out = smoke_dir(smoke)
    frames = {
        "polars hive": pl.read_parquet(f"{out}/**/*.parquet", hive_partitioning=True),
        "pandas directory": pd.read_parquet(out),  # material is categorical
    }
    base = trainsweep.evaluate(smoke)
    for what, frame in frames.items():
        got = trainsweep.evaluate(frame)
        assert got.num_rows == smoke.num_rows, what
        order = [("material", "ascending"), ("placement", "ascending"), ("tank_length_m", "ascending")]
        assert plain(got).sort_by(order).equals(plain(base).sort_by(order)), what


def test_a_frame_read_back_from_the_sweeps_parquet_works_as_it_comes(smoke, tmp_path):
    path = tmp_path / "rows.parquet"
    import pyarrow.parquet as pq

    pq.write_table(some_rows(smoke, 50), path)
    for frame in (pl.read_parquet(path), pd.read_parquet(path), pq.read_table(path)):
        got = trainsweep.evaluate(frame)
        assert got.num_rows == pq.read_metadata(path).num_rows


def test_keywords_override_the_columns():
    designs = {k: [v, v] for k, v in DESIGN.items()}
    designs["material"] = ["wood", "wood"]  # ignored: the keyword wins
    got = trainsweep.evaluate(designs, material="Stainless", placement="underneath")
    assert got.column("material").to_pylist() == ["stainless_steel"] * 2
    assert got.column("placement").to_pylist() == ["underneath"] * 2


def test_model_file_and_step(tmp_path):
    model = tmp_path / "model.toml"
    model.write_text("[bounds]\ntank_length_m = [0.1, 0.3]\n")
    designs = {k: [v] for k, v in DESIGN.items()} | {"tank_length_m": [0.15]}
    with pytest.raises(trainsweep.TrainsweepError):
        trainsweep.evaluate(designs, material="pvc", placement="behind")
    got = trainsweep.evaluate(designs, material="pvc", placement="behind", model=model, dt_s=0.003)
    cli = cli_simulate(
        {k: v[0] for k, v in designs.items()}, "pvc", "behind", tmp_path / "s", "--model", str(model), "--dt", "0.003"
    )
    assert got.column("x_stop_m").to_pylist() == [cli["x_stop_m"]]
    assert trainsweep.simulate(designs_row(designs), material="pvc", placement="behind", model=model, dt_s=0.003) == cli


def test_params_are_the_engines_model_with_a_model_file_applied(tmp_path):
    p = trainsweep.params()
    # Table 2 and Table 3 of the handout, as docs/model.md gives them.
    assert p["bounds"]["p0_gauge_pa"] == [70000.0, 200000.0]
    assert p["bounds"]["tank_length_m"] == [0.2, 0.3]
    assert set(p["bounds"]) == set(trainsweep.DESIGN_COLUMNS)
    assert set(p["density_kg_m3"]) == set(trainsweep.MATERIALS)
    assert p["finish_line_m"] == 10.0 and p["track_end_m"] == 12.5
    model = tmp_path / "model.toml"
    model.write_text("rolling_resistance = 0.05\n[bounds]\ntank_length_m = [0.1, 0.3]\n")
    q = trainsweep.params(model)
    assert q["bounds"]["tank_length_m"] == [0.1, 0.3] and q["rolling_resistance"] == 0.05
    assert {k: v for k, v in q.items() if k not in ("bounds", "rolling_resistance")} == {
        k: v for k, v in p.items() if k not in ("bounds", "rolling_resistance")
    }
    # The box it gives is the one evaluate checks against: its lower corner is inside.
    lo = {c: [q["bounds"][c][0]] for c in trainsweep.DESIGN_COLUMNS}
    t = trainsweep.evaluate(lo, material="pvc", placement="behind", model=model)
    assert t.column("margin_bounds").to_pylist() == [0.0]
    model.write_text("rolling_resistanse = 0.05\n")
    with pytest.raises(trainsweep.TrainsweepError, match="rolling_resistanse"):
        trainsweep.params(model)


def designs_row(designs: dict) -> dict:
    return {k: v[0] for k, v in designs.items()}


def test_allow_out_of_bounds():
    designs = {k: [v] for k, v in DESIGN.items()} | {"stroke_m": [0.6]}
    got = trainsweep.evaluate(designs, material="pvc", placement="behind", allow_out_of_bounds=True)
    assert "bounds" in got.column("violations").to_pylist()[0]
    assert got.column("feasible").to_pylist() == [False]


# -- evaluate: bad input ------------------------------------------------------------------


def good(n: int = 4) -> dict:
    d = {k: [v] * n for k, v in DESIGN.items()}
    d["material"] = ["pvc"] * n
    d["placement"] = ["behind"] * n
    return d


def with_value(column: str, row: int, value) -> dict:
    d = good()
    d[column] = list(d[column])
    d[column][row] = value
    return d


@pytest.mark.parametrize(
    ("designs", "words"),
    [
        (with_value("stroke_m", 2, float("nan")), ["row 2", "stroke_m", "NaN"]),
        (with_value("tank_radius_m", 1, float("inf")), ["row 1", "tank_radius_m", "inf"]),
        (with_value("p0_gauge_pa", 3, -5.0), ["row 3", "p0_gauge_pa", "-5"]),
        (with_value("gear_radius_m", 0, 0.5), ["row 0", "gear_radius_m", "0.5", "allow_out_of_bounds"]),
        (with_value("piston_radius_m", 2, None), ["row 2", "piston_radius_m", "null"]),
        (with_value("material", 1, "wood"), ["row 1", "material", "wood", "pvc"]),
        (with_value("placement", 3, "on top"), ["row 3", "placement", "on top", "behind"]),
        (with_value("material", 2, None), ["row 2", "material", "null"]),
        ({k: v for k, v in good().items() if k != "stroke_m"}, ["stroke_m", "missing"]),
        ({k: v for k, v in good().items() if k != "placement"}, ["placement", "missing"]),
        (good() | {"stroke_m": ["a", "b", "c", "d"]}, ["stroke_m", "string"]),
        (good() | {"stroke_m": [True] * 4}, ["stroke_m", "bool"]),
        (good() | {"material": [1, 2, 3, 4]}, ["material", "int64"]),
        (good() | {"stroke_m": [0.3, "x", 0.3, 0.3]}, ["stroke_m"]),
        (good() | {"stroke_m": [0.3, 0.3]}, ["stroke_m", "length"]),
        (good() | {"stroke_m": np.ones((2, 2))}, ["stroke_m", "2-D"]),
        (good() | {"stroke_m": 0.3}, ["stroke_m", "not a column"]),
        ([1, 2, 3], ["designs", "list"]),
    ],
)
def test_bad_input_names_the_column_and_row(designs, words):
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.evaluate(designs)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_bad_keywords():
    for kwargs, word in [
        ({"dt_s": 0.0}, "dt_s"),
        ({"dt_s": float("nan")}, "dt_s"),
        ({"dt_s": "fast"}, "dt_s"),
        ({"threads": 0}, "threads"),
        ({"threads": 1.5}, "threads"),
        ({"threads": 10**6}, "threads"),
        ({"material": "wood"}, "wood"),
        ({"material": 3}, "material"),
        ({"model": "/nonexistent/model.toml"}, "/nonexistent/model.toml"),
    ]:
        with pytest.raises(trainsweep.TrainsweepError) as e:
            trainsweep.evaluate(good(), **kwargs)
        assert word in str(e.value), (kwargs, str(e.value))


def test_messages_are_the_command_lines():
    """The same check, the same words: only where the value came from differs."""
    cli = cli_error(
        ["simulate", "--preset", "table4", "--stroke", "0.6", "--out", "/nonexistent/never-written"]
    )
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.evaluate(with_value("stroke_m", 1, 0.6) | {"material": ["stainless_steel"] * 4})
    core = "stroke_m = 0.6 is outside its allowed range 0.1 ..= 0.5 m; pass a value inside the range"
    assert core in cli and core in str(e.value)
    cli = cli_error(["simulate", "--preset", "table4", "--material", "wood"])
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.evaluate(good(), material="wood")
    assert 'material = "wood" is not known; use one of:' in cli
    assert str(e.value) in cli


def test_odd_inputs_do_not_crash():
    for designs in [None, 3, "designs", {}, {"stroke_m": []}, pa.table({"x": [1]}), object()]:
        with pytest.raises(trainsweep.TrainsweepError):
            trainsweep.evaluate(designs)
    big = good() | {"p0_gauge_pa": [10**30] * 4}
    with pytest.raises(trainsweep.TrainsweepError):
        trainsweep.evaluate(big)


# -- evaluate releases the GIL -------------------------------------------------------------


def test_another_thread_runs_while_evaluate_works():
    designs = random_designs(300_000)
    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    start = time.perf_counter()
    try:
        trainsweep.evaluate(designs, material="pvc", placement="behind", threads=1)
    finally:
        end = time.perf_counter()
        done.set()
        t.join()
    during = [x for x in ticks if start < x < end]
    assert end - start > 0.05, "too little work to tell"
    # With the GIL held the ticker would be frozen for the whole call.
    assert len(during) >= 10, (len(during), end - start)


# -- simulate ------------------------------------------------------------------------------


def test_simulate_is_simulate_json(tmp_path):
    cli = cli_simulate(DESIGN, "stainless_steel", "behind", tmp_path)
    got = trainsweep.simulate(DESIGN | {"material": "stainless_steel", "placement": "behind"})
    assert got == cli
    assert got["violations"] == ["height", "width", "wheel_slip"]


def test_simulate_trajectory_matches_the_csv(tmp_path):
    cli_simulate(DESIGN, "pvc", "underneath", tmp_path)
    csv = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", names=True)
    got = trainsweep.simulate(DESIGN, material="pvc", placement="underneath", trajectory=True)
    traj = got.pop("trajectory")
    events = traj.pop("events")
    assert set(traj) == {"t", "x", "v", "a"}
    assert all(isinstance(a, np.ndarray) and a.dtype == np.float64 for a in traj.values())
    # each event is a recorded sample: the end of thrust at the stroke's length of track, the
    # finish line at 10 m, the stop at rest where the run came to rest
    t, x, v = traj["t"], traj["x"], traj["v"]
    assert t[events["thrust_end"]] == got["t_thrust_end_s"]
    assert x[events["thrust_end"]] == pytest.approx(got["thrust_length_m"], abs=1e-9)
    if got["t_finish_s"] is None:
        assert events["finish"] is None
    else:
        assert x[events["finish"]] == pytest.approx(10.0, abs=1e-9)
    assert events["stop"] == len(t) - 1 and v[-1] == 0.0
    assert x[-1] == pytest.approx(got["x_stop_m"], abs=1e-12)
    assert len(traj["t"]) == len(csv) > 10
    cols = csv.dtype.names
    np.testing.assert_allclose(traj["t"], csv[cols[0]], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj["x"], csv[cols[1]], rtol=0, atol=1e-9)  # the CSV has 9 decimals
    assert got == trainsweep.simulate(DESIGN, material="pvc", placement="underneath")


@pytest.mark.parametrize(
    ("design", "kwargs", "words"),
    [
        (DESIGN | {"stroke_m": float("nan")}, {}, ["stroke_m", "NaN"]),
        (DESIGN | {"stroke_m": 0.9}, {}, ["stroke_m", "0.9", "allow_out_of_bounds"]),
        ({k: v for k, v in DESIGN.items() if k != "stroke_m"}, {}, ["stroke_m", "missing"]),
        (DESIGN | {"stroke_m": "long"}, {}, ["stroke_m", "not a number"]),
        (DESIGN, {"material": "wood"}, ["material", "wood"]),
        (DESIGN, {"placement": None}, ["placement", "missing"]),
        ([0.25], {}, ["design"]),
    ],
)
def test_simulate_bad_input(design, kwargs, words):
    kw = {"material": "pvc", "placement": "behind"} | kwargs
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.simulate(design, **kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


# -- sweep and refine ----------------------------------------------------------------------

RUN_FIELDS = {"elapsed_s", "rows_per_s", "threads", "dir"}  # how this run went, not what it found


def cli_json(args: list[str]):
    done = subprocess.run([str(binary()), *args], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode in (0, 1), done.stderr
    return json.loads(done.stdout)


def test_sweep_returns_the_summary_of_sweep_json(tmp_path):
    spec = ROOT / "sweeps" / "smoke.toml"
    got = trainsweep.sweep(spec, out=tmp_path / "py", threads=2)
    cli = cli_json(["sweep", str(spec), "--out", str(tmp_path / "cli"), "--quiet", "--json"])
    assert {k: v for k, v in got.items() if k not in RUN_FIELDS} == {
        k: v for k, v in cli.items() if k not in RUN_FIELDS
    }
    assert got["rows"] == 28000 and got["dir"] == str(tmp_path / "py")
    py_rows = ds.dataset(tmp_path / "py", format="parquet", partitioning="hive").to_table()
    cli_rows = ds.dataset(tmp_path / "cli", format="parquet", partitioning="hive").to_table()
    order = [("material", "ascending"), ("placement", "ascending"), ("sample_id", "ascending")]
    assert py_rows.sort_by(order).equals(cli_rows.sort_by(order))
    # the same directory again is refused without resume, and resumes with it
    with pytest.raises(trainsweep.TrainsweepError):
        trainsweep.sweep(spec, out=tmp_path / "py")
    again = trainsweep.sweep(spec, out=tmp_path / "py", resume=True)
    assert again["files_resumed"] == got["files"] and again["rows_evaluated"] == 0


def test_messages_name_keywords_not_flags(tmp_path):
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "d")
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "d")
    message = str(e.value)
    assert "resume=True" in message and "out=" in message, message
    assert "--resume" not in message and "--out" not in message, message


@pytest.mark.parametrize(
    ("call", "kwargs", "says", "not_said"),
    [
        ("robust", {"gauge_psi": -1}, ["gauge_psi = -1", "pass e.g. gauge_psi=1"], ["gauge_psi= ", "--"]),
        ("robust", {"cr_rel": 2.0}, ["cr_rel = 2", "cr_rel=0.2"], ["cr_rel= ", "--"]),
        ("refine", {"check_box": -1.0}, ["check_box = -1"], ["--", "half-width"]),
        ("refine", {"check_samples": 10}, ["check_samples = 10"], ["--"]),
    ],
)
def test_messages_are_in_pythons_words(smoke, call, kwargs, says, not_said):
    with pytest.raises(trainsweep.TrainsweepError) as e:
        getattr(trainsweep, call)(smoke_dir(smoke), **kwargs)
    message = str(e.value)
    for w in says:
        assert w in message, message
    for w in not_said:
        assert w not in message, message


def test_sweep_bad_input(tmp_path):
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep(tmp_path / "missing.toml")
    assert "missing.toml" in str(e.value)
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nsampler = "lhs"\nsamples = 0\n')
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep(bad, out=tmp_path / "out")
    assert "samples" in str(e.value)


def test_ctrl_c_stops_a_sweep_within_a_second_and_resume_finishes_it(tmp_path):
    keys = {"name": "big", "sampler": "lhs", "samples": 400_000, "seed": 1,
            "output": {"keep": "all", "chunk_rows": 100_000}}
    late = interrupted_after(1.5, lambda: trainsweep.sweep(keys, out=tmp_path / "out", threads=1))
    assert late < 1.0, late
    kept = parquet_hashes(tmp_path / "out")
    assert kept, "the chunks finished before Ctrl-C are kept"
    summary = trainsweep.sweep(keys, out=tmp_path / "out", resume=True)
    assert summary["files_resumed"] == len(kept)
    assert summary["rows"] == 400_000 * 14


def test_refine_returns_the_records_of_refine_json(tmp_path):
    spec = ROOT / "sweeps" / "smoke.toml"
    data = tmp_path / "smoke"
    trainsweep.sweep(spec, out=data)
    # the penalty method and small local checks: 1 s here, where the default method takes 10
    fast = {"method": "penalty", "check_samples": 2000, "reduced_check_samples": 200}
    got = trainsweep.refine(data, top=2, **fast, out=tmp_path / "files")
    cli = cli_json(
        ["refine", str(data), "--top", "2", "--method", "penalty", "--check-samples", "2000",
         "--reduced-check-samples", "200", "--json", "--quiet", "--out", str(tmp_path / "cli")]
    )
    assert got == cli
    assert json.loads((tmp_path / "files" / "optima.json").read_text()) == cli
    assert any(r["feasible"] for r in got)
    # A record goes straight back into simulate (its other keys ignored): the same race.
    record = next(r for r in got if r["feasible"])
    again = trainsweep.simulate(record)
    assert again["t_finish_s"] == record["t_finish_s"] and again["feasible"]
    # So does a sweep's row read back with Polars.
    rows = pl.read_parquet(data / "**" / "*.parquet", hive_partitioning=True)
    row = rows.row(0, named=True)
    assert trainsweep.simulate(row)["x_stop_m"] == row["x_stop_m"]


def test_refine_takes_every_option_of_the_command_under_its_flags_name(tmp_path):
    data = tmp_path / "smoke"
    trainsweep.sweep(ROOT / "sweeps" / "smoke.toml", out=data)
    got = trainsweep.refine(
        data, top=1, method="penalty", check_samples=500, reduced_check_samples=100,
        check_box=0.02, seed=4, polish=True, cross_seeds=1, handout=False,
    )
    cli = cli_json(
        ["refine", str(data), "--top", "1", "--method", "penalty", "--check-samples", "500",
         "--reduced-check-samples", "100", "--check-box", "0.02", "--seed", "4",
         "--polish", "on", "--cross-seeds", "1", "--no-handout", "--json", "--quiet",
         "--out", str(tmp_path / "cli")]
    )
    assert got == cli


def test_an_incomplete_dataset_is_refused_unless_allowed(tmp_path):
    data = tmp_path / "smoke"
    trainsweep.sweep(SMOKE_KEYS, out=data)
    gone = sorted((data / "material=titanium").glob("*.parquet"))[0]
    gone.unlink()
    for call in (trainsweep.refine, trainsweep.robust):
        with pytest.raises(trainsweep.TrainsweepError) as e:
            call(data, top=1, check_samples=100)
        message = str(e.value)
        assert "incomplete" in message and gone.name in message, message
        assert "allow_incomplete=True" in message and "--" not in message, message
    got = trainsweep.refine(data, top=1, check_samples=100, reduced_check_samples=100,
                            allow_incomplete=True)
    assert len(got) == 14


def test_refine_bad_input(tmp_path):
    for kwargs, word in [
        ({"top": 0}, "top"),
        ({"method": "newton"}, "newton"),
        ({"check_samples": 10}, "check_samples"),
    ]:
        with pytest.raises(trainsweep.TrainsweepError) as e:
            trainsweep.refine(tmp_path, **kwargs)
        assert word in str(e.value)
    with pytest.raises(trainsweep.TrainsweepError):
        trainsweep.refine(tmp_path / "no-dataset")


# -- sweep: the command line's files, a dict spec, shards ----------------------------------


def parquet_hashes(root: Path) -> dict:
    """sha256 of every Parquet file under root, by its path inside root."""
    import hashlib

    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*.parquet"))
    }


SMOKE_KEYS = {
    "name": "smoke",
    "sampler": "lhs",
    "samples": 2000,
    "seed": 1,
    "output": {"keep": "all", "chunk_rows": 1500, "row_group_rows": 500},
}


def test_sweep_writes_the_clis_bytes_and_verify_passes(tmp_path):
    spec = ROOT / "sweeps" / "smoke.toml"
    trainsweep.sweep(spec, out=tmp_path / "py")
    cli_json(["sweep", str(spec), "--out", str(tmp_path / "cli"), "--quiet", "--json"])
    py, cli = parquet_hashes(tmp_path / "py"), parquet_hashes(tmp_path / "cli")
    assert len(py) > 14 and py == cli
    done = subprocess.run(
        [str(binary()), "verify", str(tmp_path / "py")], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_dict_spec_is_the_file_spec(tmp_path):
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "dict")
    trainsweep.sweep(ROOT / "sweeps" / "smoke.toml", out=tmp_path / "file")
    assert parquet_hashes(tmp_path / "dict") == parquet_hashes(tmp_path / "file")
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep({**SMOKE_KEYS, "samples": 0}, out=tmp_path / "bad")
    assert str(e.value).startswith("spec (a dict): samples = 0"), str(e.value)
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep({"sampler": {"kind": "lhs"}}, out=tmp_path / "bad")
    assert str(e.value).startswith("spec (a dict): sampler = "), str(e.value)
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep({**SMOKE_KEYS, "seed": None}, out=tmp_path / "bad")
    assert "None" in str(e.value)
    with pytest.raises(trainsweep.TrainsweepError) as e:
        trainsweep.sweep({**SMOKE_KEYS, "sampels": 10}, out=tmp_path / "bad")
    assert "sampels" in str(e.value)
    assert not (tmp_path / "bad").exists()


def test_the_union_of_the_shards_is_the_whole_sweep(tmp_path):
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "whole")
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "shards", shard=(0, 2))
    part = parquet_hashes(tmp_path / "shards")
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "shards", shard="1/2", resume=True)
    whole, union = parquet_hashes(tmp_path / "whole"), parquet_hashes(tmp_path / "shards")
    assert 0 < len(part) < len(whole) and union == whole
    for bad in ["2/2", (1,), "x"]:
        with pytest.raises(trainsweep.TrainsweepError) as e:
            trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "bad", shard=bad)
        assert "shard" in str(e.value)


# -- robust ----------------------------------------------------------------------------------


def test_robust_returns_the_study_of_study_json(tmp_path):
    data = tmp_path / "smoke"
    trainsweep.sweep(SMOKE_KEYS, out=data)
    fast = ["--top", "1", "--draws", "500", "--no-trade-off", "--no-parts", "--check-samples", "100"]
    cli = cli_json(["robust", str(data), *fast, "--gauge-psi", "0.5", "--cr-rel", "0.1",
                    "--json", "--quiet", "--out", str(tmp_path / "cli")])
    got = trainsweep.robust(
        data, gauge_psi=0.5, cr_rel=0.1, top=1, draws=500, trade_off=False, parts=False,
        check_samples=100, out=tmp_path / "py",
    )
    assert got["robust"] == cli and len(cli) == 14
    assert got == json.loads((tmp_path / "cli" / "study.json").read_text())
    assert json.loads((tmp_path / "py" / "robust.json").read_text()) == cli
    for kwargs, word in [
        ({"gauge_psi": 50.0}, "gauge"),
        ({"cr_rel": float("nan")}, "cr_rel"),
        ({"top": 0}, "top"),
        ({"check_samples": 5}, "check_samples"),
        ({"catalogue": tmp_path / "none.csv"}, "none.csv"),
    ]:
        with pytest.raises(trainsweep.TrainsweepError) as e:
            trainsweep.robust(data, **kwargs)
        assert word in str(e.value), str(e.value)


def test_robust_gives_its_parts_train_monte_carlo_and_trade_off_without_out(tmp_path):
    data = tmp_path / "smoke"
    trainsweep.sweep(SMOKE_KEYS, out=data)
    got = trainsweep.robust(data, gauge_psi=0.5, top=1, draws=200, check_samples=100)
    cli_dir = tmp_path / "cli"
    cli_json(["robust", str(data), "--top", "1", "--draws", "200", "--check-samples", "100",
              "--gauge-psi", "0.5", "--json", "--quiet", "--out", str(cli_dir)])
    assert got == json.loads((cli_dir / "study.json").read_text())  # field by field
    train = got["robust_realistic"]
    assert train["parts"]["tube"]["source"] and train["parts"]["cylinder"]["source"]
    assert train["worst_t_finish_s"] >= train["t_finish_s"] > 0
    mc = got["monte_carlo"]["robust_winner"]
    assert mc["draws"] == 200 and 0.0 <= mc["share"] <= 1.0
    points = got["trade_off"]["points"]
    assert len(points) > 2 and {p["axis"] for p in points} == {"gauge_psi", "cr_rel"}


# -- Ctrl-C ----------------------------------------------------------------------------------


def interrupted_after(delay_s: float, call) -> float:
    """Seconds from a SIGINT sent `delay_s` into `call()` to its KeyboardInterrupt."""
    import signal

    sent = []

    def send():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    # Python's own Ctrl-C handler, even where this process was started with SIGINT ignored
    # (as `nohup` and some CI runners do); the previous handler comes back afterwards.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(delay_s, send)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    return time.perf_counter() - sent[0]


def test_ctrl_c_stops_evaluate_within_a_second():
    designs = random_designs(3_000_000)  # about 5 s on one thread here
    # 1.5 s in, the kernel is running (it looks at Ctrl-C between batches of 65,536 rows)
    late = interrupted_after(
        1.5, lambda: trainsweep.evaluate(designs, material="pvc", placement="behind", threads=1)
    )
    assert late < 1.0, late


def cpu_after_return(wait_s: float = 0.5) -> float:
    """CPU seconds this process (every thread) uses in the `wait_s` after a call returned."""
    start = time.process_time()
    time.sleep(wait_s)
    return time.process_time() - start


@pytest.mark.parametrize("stage", ["refine", "robust"])
def test_ctrl_c_stops_the_stage_itself_and_writes_nothing(tmp_path, stage):
    data = tmp_path / "smoke"
    trainsweep.sweep(SMOKE_KEYS, out=data)
    call = getattr(trainsweep, stage)
    late = interrupted_after(0.3, lambda: call(data, out=tmp_path / "files"))
    assert late < 1.0, late
    assert not (tmp_path / "files").exists()
    # The stage itself stopped: nothing of it runs on once the call has returned (it used
    # to go on in the background, on every core).
    assert cpu_after_return() < 0.2


def test_a_result_of_several_batches_keeps_the_rows_in_order():
    designs = random_designs(70_000, seed=3)  # two record batches of the engine
    whole = trainsweep.evaluate(designs, material="copper", placement="underneath", threads=2)
    assert whole.num_rows == 70_000
    tail = {k: v[65_530:65_550] for k, v in designs.items()}
    part = trainsweep.evaluate(tail, material="copper", placement="underneath", threads=1)
    assert whole.slice(65_530, 20).combine_chunks().equals(part.combine_chunks())


def test_the_package_is_python_3_9_syntax():
    """The wheel is abi3 for CPython >= 3.9 (the tests run on a newer one): no newer syntax."""
    import ast

    package = Path(trainsweep.__file__).parent
    for path in [*package.glob("*.py"), *package.glob("*.pyi")]:
        ast.parse(path.read_text(), filename=str(path), feature_version=(3, 9))


def test_the_trajectorys_events_of_a_train_that_finishes():
    design = {"tank_length_m": 0.25, "tank_radius_m": 0.09, "p0_gauge_pa": 110e3,
              "gear_radius_m": 0.004, "stroke_m": 0.3, "piston_radius_m": 0.03}
    got = trainsweep.simulate(design, material="copper", placement="behind", trajectory=True)
    t, x = got["trajectory"]["t"], got["trajectory"]["x"]
    events = got["trajectory"]["events"]
    assert got["t_finish_s"] is not None
    assert t[events["finish"]] == got["t_finish_s"] and x[events["finish"]] == pytest.approx(10.0)
    assert events["thrust_end"] < events["finish"] < events["stop"] == len(t) - 1
