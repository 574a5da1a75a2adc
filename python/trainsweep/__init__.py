"""The trainsweep engine from Python.

``evaluate`` runs the batch kernel over a table of designs and returns the sweep's own
result columns as a ``pyarrow.Table``; ``simulate`` runs one design and returns the
``trainsweep simulate --json`` object. Bad input raises ``TrainsweepError`` (a
``ValueError``) with the message the command line gives; a bug in trainsweep raises
``InternalError`` (a ``RuntimeError``).
"""

from __future__ import annotations

import json as _json
import os as _os
from collections.abc import Mapping as _Mapping

import numpy as _np
import pyarrow as _pa
import pyarrow.compute as _pc

from . import _trainsweep
from ._trainsweep import InternalError, TrainsweepError, __version__

__all__ = [
    "DESIGN_COLUMNS",
    "InternalError",
    "MATERIALS",
    "PLACEMENTS",
    "TrainsweepError",
    "__version__",
    "evaluate",
    "refine",
    "simulate",
    "sweep",
]

_vars, _materials, _placements = _trainsweep.names()
#: The six design variables, in the order and with the names of the dataset's columns.
DESIGN_COLUMNS: tuple = tuple(_vars)
#: Canonical material names (aliases such as "stainless" are accepted too).
MATERIALS: tuple = tuple(_materials)
#: Piston placements.
PLACEMENTS: tuple = tuple(_placements)
del _vars, _materials, _placements


def _is_text(t: _pa.DataType) -> bool:
    return (
        _pa.types.is_string(t)
        or _pa.types.is_large_string(t)
        or (hasattr(_pa.types, "is_string_view") and _pa.types.is_string_view(t))
    )


def _as_table(designs) -> _pa.Table:
    """Whatever holds the designs, as a pyarrow Table (columns left as they are)."""
    if isinstance(designs, _pa.Table):
        return designs
    if isinstance(designs, _pa.RecordBatch):
        return _pa.Table.from_batches([designs])
    if isinstance(designs, _Mapping):
        arrays = {}
        for name, values in designs.items():
            arrays[str(name)] = _column_from_values(str(name), values)
        lengths = {name: len(a) for name, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise TrainsweepError(
                "the columns have different lengths: "
                + ", ".join(f"{n} has {k}" for n, k in lengths.items())
                + "; give every column one value per design"
            )
        return _pa.table(arrays) if arrays else _pa.table({})
    if hasattr(designs, "__arrow_c_stream__"):
        # Polars, pandas (>= 2.2), DuckDB, nanoarrow, ...: the Arrow PyCapsule interface.
        return _pa.table(designs)
    if hasattr(designs, "to_arrow"):  # an older Polars
        return _as_table(designs.to_arrow())
    try:
        import pandas as pd  # noqa: PLC0415
    except ImportError:  # pragma: no cover
        pd = None
    if pd is not None and isinstance(designs, pd.DataFrame):
        return _pa.Table.from_pandas(designs, preserve_index=False)
    raise TrainsweepError(
        f"designs: a {type(designs).__name__} is not a table of designs; give a dict of "
        "1-D arrays or lists, a pyarrow Table or RecordBatch, or a Polars or pandas DataFrame"
    )


def _column_from_values(name: str, values):
    """One column of a dict of designs, as a pyarrow array."""
    if isinstance(values, (_pa.Array, _pa.ChunkedArray)):
        return values
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise TrainsweepError(
            f"column {name}: a {type(values).__name__} is not a column; give a 1-D array or "
            "list with one value per design"
        )
    if isinstance(values, _np.ndarray) and values.ndim != 1:
        raise TrainsweepError(
            f"column {name}: a {values.ndim}-D array is not a column; give a 1-D array"
        )
    try:
        return _pa.array(values)
    except (_pa.ArrowException, TypeError, ValueError, OverflowError) as e:
        raise TrainsweepError(
            f"column {name}: cannot read its values as one type ({e}); give numbers for the "
            "design variables and names for material and placement"
        ) from None


def _numbers(table: _pa.Table, name: str) -> _pa.Array:
    if name not in table.column_names:
        raise TrainsweepError(
            f"column {name} is missing; the design columns are " + ", ".join(DESIGN_COLUMNS)
        )
    col = table.column(name)
    t = col.type
    if _pa.types.is_dictionary(t):
        t = t.value_type
    if not (_pa.types.is_integer(t) or _pa.types.is_floating(t) or _pa.types.is_decimal(t)):
        if _pa.types.is_null(t) and len(col) > 0:
            raise TrainsweepError(f"row 0: {name} is missing (null); give a number")
        if not _pa.types.is_null(t):
            raise TrainsweepError(
                f"column {name} holds {col.type} values; give numbers (any integer or float type)"
            )
    try:
        return _pc.cast(col, _pa.float64()).combine_chunks()
    except _pa.ArrowException as e:  # pragma: no cover - decimals too large, ...
        raise TrainsweepError(f"column {name}: cannot read it as float64: {e}") from None


def _names(table: _pa.Table, name: str):
    """A text column (string, large string, dictionary/categorical) as a string array, or None."""
    if name not in table.column_names:
        return None
    col = table.column(name)
    t = col.type
    value_type = t.value_type if _pa.types.is_dictionary(t) else t
    if _pa.types.is_null(t) and len(col) > 0:
        raise TrainsweepError(f"row 0: {name} is missing (null); give a name")
    if not (_is_text(value_type) or _pa.types.is_null(t)):
        raise TrainsweepError(
            f"column {name} holds {col.type} values; give names such as "
            + ", ".join((MATERIALS if name == "material" else PLACEMENTS)[:2])
        )
    if _pa.types.is_dictionary(t):
        # decoded chunk by chunk: a categorical's values may be a string view or large string
        chunks = [c.dictionary.cast(_pa.string()).take(c.indices) for c in col.chunks]
        return _pa.chunked_array(chunks, type=_pa.string()).combine_chunks()
    return _pc.cast(col, _pa.string()).combine_chunks()


def _path(model):
    return None if model is None else _os.fspath(model)


def _threads(threads):
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 1024:
        raise TrainsweepError(f"threads = {threads!r}: give a whole number 1 ..= 1024, or None for one per core")
    return threads


def _step(dt_s):
    if dt_s is None:
        return None
    try:
        return float(dt_s)
    except (TypeError, ValueError):
        raise TrainsweepError(f"dt_s = {dt_s!r}: not a number; give a step in s, e.g. 0.006") from None


def _keyword_name(what: str, value):
    if value is None:
        return None
    if not isinstance(value, str):
        raise TrainsweepError(f"{what} = {value!r}: give a name as a str")
    return value


def evaluate(
    designs,
    *,
    material=None,
    placement=None,
    dt_s=None,
    model=None,
    allow_out_of_bounds=False,
    threads=None,
) -> _pa.Table:
    """Evaluates every design (one row each) with the batch kernel; see __init__.pyi."""
    table = _as_table(designs)
    columns = [_numbers(table, name) for name in DESIGN_COLUMNS]
    material = _keyword_name("material", material)
    placement = _keyword_name("placement", placement)
    material_column = None if material is not None else _names(table, "material")
    placement_column = None if placement is not None else _names(table, "placement")
    batch = _trainsweep.evaluate_columns(
        columns,
        material_column,
        placement_column,
        material,
        placement,
        _step(dt_s),
        _path(model),
        bool(allow_out_of_bounds),
        _threads(threads),
    )
    return _pa.Table.from_batches([batch])


def simulate(
    design,
    *,
    material=None,
    placement=None,
    dt_s=None,
    model=None,
    allow_out_of_bounds=False,
    trajectory=False,
) -> dict:
    """Simulates one design, as ``trainsweep simulate --json``; see __init__.pyi."""
    if not isinstance(design, _Mapping):
        raise TrainsweepError(
            f"design: a {type(design).__name__} is not a design; give a dict with "
            + ", ".join(DESIGN_COLUMNS)
        )
    known = set(DESIGN_COLUMNS) | {"material", "placement"}
    unknown = sorted(str(k) for k in design if k not in known)
    if unknown:
        raise TrainsweepError(
            f"design: unknown key {unknown[0]!r}; the keys are " + ", ".join(sorted(known))
        )
    x = []
    for name in DESIGN_COLUMNS:
        if name not in design:
            raise TrainsweepError(f"design: {name} is missing; give all of " + ", ".join(DESIGN_COLUMNS))
        v = design[name]
        if isinstance(v, (bool, _np.bool_)) or isinstance(v, (str, bytes)):
            raise TrainsweepError(f"design: {name} = {v!r} is not a number")
        try:
            x.append(float(v))
        except (TypeError, ValueError):
            raise TrainsweepError(f"design: {name} = {v!r} is not a number") from None
    names = {}
    for key, given in (("material", material), ("placement", placement)):
        value = given if given is not None else design.get(key)
        if value is None:
            raise TrainsweepError(f"design: {key} is missing; give it in the design or as {key}=")
        names[key] = _keyword_name(key, value)
    text, traj = _trainsweep.simulate_design(
        x,
        names["material"],
        names["placement"],
        _step(dt_s),
        _path(model),
        bool(allow_out_of_bounds),
        bool(trajectory),
    )
    result = _json.loads(text)
    if trajectory:
        t, xs, v, a = traj
        result["trajectory"] = {
            "t": _np.asarray(t, dtype=_np.float64),
            "x": _np.asarray(xs, dtype=_np.float64),
            "v": _np.asarray(v, dtype=_np.float64),
            "a": _np.asarray(a, dtype=_np.float64),
        }
    return result


def sweep(spec, *, out=None, resume=False, threads=None, quiet=True, model=None, allow_out_of_bounds=False, yes=False) -> dict:
    """Runs a sweep spec into its Parquet dataset, as ``trainsweep sweep SPEC --json``; see __init__.pyi."""
    text = _trainsweep.sweep_spec(
        _os.fspath(spec),
        _path(out),
        bool(resume),
        _threads(threads),
        bool(quiet),
        _path(model),
        bool(allow_out_of_bounds),
        bool(yes),
    )
    return _json.loads(text)


def refine(
    dataset,
    top=20,
    *,
    method="reduced",
    threads=None,
    dt_s=None,
    model=None,
    out=None,
    quiet=True,
    check_samples=100_000,
    reduced_check_samples=4096,
    seed=0,
) -> list:
    """Refines a dataset's best candidates, as ``trainsweep refine DATASET --json``; see __init__.pyi."""
    if isinstance(top, bool) or not isinstance(top, int):
        raise TrainsweepError(f"top = {top!r}: give a whole number of candidates, 1 ..= 10000")
    if not 1 <= top <= 10_000:
        raise TrainsweepError(f"top = {top}: give 1 ..= 10000 candidates per material and placement")
    if not isinstance(method, str):
        raise TrainsweepError(f"method = {method!r}: give reduced or penalty")
    text = _trainsweep.refine_dataset(
        _os.fspath(dataset),
        top,
        method,
        _threads(threads),
        _step(dt_s),
        _path(model),
        _path(out),
        bool(quiet),
        _count("check_samples", check_samples),
        _count("reduced_check_samples", reduced_check_samples),
        _count("seed", seed, lo=0),
    )
    return _json.loads(text)


def _count(name, n, lo=77):
    if isinstance(n, bool) or not isinstance(n, int) or not lo <= n < 2**63:
        raise TrainsweepError(f"{name} = {n!r}: give a whole number >= {lo}")
    return n
