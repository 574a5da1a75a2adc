"""What the public calls share: designs of any kind as Arrow columns, and the checks of the
keywords, each raising TrainsweepError with a message that names the value and the fix."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from . import _trainsweep
from ._trainsweep import TrainsweepError

_vars, _materials, _placements = _trainsweep.names()
DESIGN_COLUMNS: tuple = tuple(_vars)
MATERIALS: tuple = tuple(_materials)
PLACEMENTS: tuple = tuple(_placements)
del _vars, _materials, _placements


def is_text(t: pa.DataType) -> bool:
    return (
        pa.types.is_string(t)
        or pa.types.is_large_string(t)
        or (hasattr(pa.types, "is_string_view") and pa.types.is_string_view(t))
    )


#: The columns `evaluate` reads; a table's other columns are never converted or copied.
COLUMNS = (*DESIGN_COLUMNS, "material", "placement")


def as_table(designs) -> pa.Table:
    """Whatever holds the designs, as a pyarrow Table of the columns evaluate reads (the
    others are dropped before any conversion, so a wide frame costs no copy of them)."""
    if isinstance(designs, pa.RecordBatch):
        designs = pa.Table.from_batches([designs])
    if isinstance(designs, np.ndarray):
        return as_table(array_columns(designs))
    if isinstance(designs, list) and designs and all(isinstance(d, Mapping) for d in designs):
        return pa.Table.from_pylist([{k: d[k] for k in COLUMNS if k in d} for d in designs])
    if type(designs).__name__ == "LazyFrame" and hasattr(designs, "collect_schema"):
        # Polars: only the columns read, collected once (asking a LazyFrame for `columns`
        # resolves its schema with a PerformanceWarning).
        keep = [c for c in designs.collect_schema().names() if c in COLUMNS]
        return as_table(designs.select(keep).collect())
    if isinstance(designs, pa.Table):
        return designs.select([c for c in designs.column_names if c in COLUMNS])
    if isinstance(designs, Mapping):
        arrays = {}
        for name, values in designs.items():
            if str(name) in COLUMNS:
                arrays[str(name)] = column_from_values(str(name), values)
        lengths = {name: len(a) for name, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise TrainsweepError(
                "the columns have different lengths: "
                + ", ".join(f"{n} has {k}" for n, k in lengths.items())
                + "; give every column one value per design"
            )
        return pa.table(arrays) if arrays else pa.table({})
    columns = getattr(designs, "columns", None)
    if columns is not None and hasattr(designs, "__arrow_c_stream__"):
        # Polars (select) or pandas (indexing) first keeps only what is read, without a copy;
        # then the Arrow PyCapsule interface (also DuckDB, nanoarrow, ...).
        keep = [c for c in columns if c in COLUMNS]
        designs = designs.select(keep) if hasattr(designs, "select") else designs[keep]
    if hasattr(designs, "to_arrow"):  # Polars: its chunks as they are
        return as_table(designs.to_arrow())
    if hasattr(designs, "__arrow_c_stream__"):
        return pa.table(designs)
    try:
        import pandas as pd  # noqa: PLC0415
    except ImportError:  # pragma: no cover
        pd = None
    if pd is not None and isinstance(designs, pd.DataFrame):
        keep = [c for c in designs.columns if c in COLUMNS]
        return pa.Table.from_pandas(designs[keep], preserve_index=False)
    raise TrainsweepError(
        f"designs: a {type(designs).__name__} is not a table of designs; give a dict of "
        "1-D arrays or lists, a list of dicts, an (n, 6) NumPy array, a pyarrow Table or "
        "RecordBatch, or a Polars (lazy or not) or pandas DataFrame"
    )


def array_columns(x: np.ndarray) -> dict:
    """A NumPy array of designs as columns: a structured array by its field names, or an
    (n, 6) float array in DESIGN_COLUMNS order (material and placement then as keywords)."""
    if x.dtype.names:
        return {name: x[name] for name in x.dtype.names}
    if x.ndim == 2 and x.shape[1] == len(DESIGN_COLUMNS):
        return {name: x[:, k] for k, name in enumerate(DESIGN_COLUMNS)}
    raise TrainsweepError(
        f"designs: a NumPy array of shape {x.shape} is not a table of designs; give an (n, 6) "
        "array with the columns " + ", ".join(DESIGN_COLUMNS) + " in that order (and material= "
        "and placement=), or a structured array with those field names"
    )


def column_from_values(name: str, values):
    """One column of a dict of designs, as a pyarrow array."""
    if isinstance(values, (pa.Array, pa.ChunkedArray)):
        return values
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise TrainsweepError(
            f"column {name}: a {type(values).__name__} is not a column; give a 1-D array or "
            "list with one value per design"
        )
    if isinstance(values, np.ndarray) and values.ndim != 1:
        raise TrainsweepError(
            f"column {name}: a {values.ndim}-D array is not a column; give a 1-D array"
        )
    try:
        return pa.array(values)
    except (pa.ArrowException, TypeError, ValueError, OverflowError) as e:
        raise TrainsweepError(
            f"column {name}: cannot read its values as one type ({e}); give numbers for the "
            "design variables and names for material and placement"
        ) from None


def numbers(table: pa.Table, name: str) -> list:
    """A design column as float64 chunks (the table's own when already float64), which line
    up with the other columns' (see `lined_up`)."""
    if name not in table.column_names:
        raise TrainsweepError(
            f"column {name} is missing; the design columns are " + ", ".join(DESIGN_COLUMNS)
        )
    col = table.column(name)
    t = col.type
    if pa.types.is_dictionary(t):
        t = t.value_type
    if not (pa.types.is_integer(t) or pa.types.is_floating(t) or pa.types.is_decimal(t)):
        if pa.types.is_null(t) and len(col) > 0:
            raise TrainsweepError(f"row 0: {name} is missing (null); give a number")
        if not pa.types.is_null(t):
            raise TrainsweepError(
                f"column {name} holds {col.type} values; give numbers (any integer or float type)"
            )
    try:
        if col.type != pa.float64():
            col = pc.cast(col, pa.float64())
        return col.chunks
    except pa.ArrowException as e:  # pragma: no cover - decimals too large, ...
        raise TrainsweepError(f"column {name}: cannot read it as float64: {e}") from None


def lined_up(table: pa.Table) -> pa.Table:
    """The table with its columns' chunks covering the same rows (slices, not copies)."""
    return pa.Table.from_batches(table.to_batches(), schema=table.schema)


def names(table: pa.Table, name: str):
    """A text column (string, large string, string view, dictionary or categorical) as
    (int32 indices, string dictionary): each distinct name is handed over and parsed once;
    None when the table has no such column."""
    if name not in table.column_names:
        return None
    col = table.column(name)
    t = col.type
    value_type = t.value_type if pa.types.is_dictionary(t) else t
    if pa.types.is_null(t) and len(col) > 0:
        raise TrainsweepError(f"row 0: {name} is missing (null); give a name")
    if not (is_text(value_type) or pa.types.is_null(t)):
        raise TrainsweepError(
            f"column {name} holds {col.type} values; give names such as "
            + ", ".join((MATERIALS if name == "material" else PLACEMENTS)[:2])
        )
    if pa.types.is_null(t):
        col = col.cast(pa.string())
    if not pa.types.is_dictionary(col.type):
        col = pc.dictionary_encode(col)
    one = col.unify_dictionaries().combine_chunks() if col.num_chunks != 1 else col.chunk(0)
    return one.indices.cast(pa.int32()), one.dictionary.cast(pa.string())


def path(model):
    return None if model is None else os.fspath(model)


def threads(threads):
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 1024:
        raise TrainsweepError(f"threads = {threads!r}: give a whole number 1 ..= 1024, or None for one per core")
    return threads


def step(dt_s):
    if dt_s is None:
        return None
    try:
        return float(dt_s)
    except (TypeError, ValueError):
        raise TrainsweepError(f"dt_s = {dt_s!r}: not a number; give a step in s, e.g. 0.006") from None


def keyword_name(what: str, value):
    if value is None:
        return None
    if not isinstance(value, str):
        raise TrainsweepError(f"{what} = {value!r}: give a name as a str")
    return value


def shard(shard):
    """``"I/N"`` or ``(I, N)`` as the ``I/N`` text ``--shard`` takes; None is the whole sweep."""
    if shard is None:
        return None
    if isinstance(shard, str):
        return shard
    if isinstance(shard, (tuple, list)) and len(shard) == 2 and all(
        isinstance(k, int) and not isinstance(k, bool) for k in shard
    ):
        return f"{shard[0]}/{shard[1]}"
    raise TrainsweepError(
        f"shard = {shard!r}: give \"I/N\" or (I, N), shard I of N counted from 0, e.g. (0, 4)"
    )


def check_top(top):
    if isinstance(top, bool) or not isinstance(top, int):
        raise TrainsweepError(f"top = {top!r}: give a whole number of candidates, 1 ..= 10000")
    if not 1 <= top <= 10_000:
        raise TrainsweepError(f"top = {top}: give 1 ..= 10000 candidates per material and placement")


def real(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TrainsweepError(f"{name} = {v!r}: give a number")
    return float(v)


def count(name, n, lo=0, why=""):
    if isinstance(n, bool) or not isinstance(n, int) or not lo <= n < 2**63:
        raise TrainsweepError(f"{name} = {n!r}: give a whole number >= {lo}{why}")
    return n


def check_samples(name, n):
    """A local check's sample count: at least 77, for the corners and axis points it holds."""
    return count(name, n, lo=77, why=" (the local check samples every corner)")


def design_values(design) -> list:
    """The six numbers of one design (a dict, such as a `refine` record or a sweep's row:
    other keys are ignored, as `evaluate` ignores other columns), in DESIGN_COLUMNS order."""
    if not isinstance(design, Mapping):
        raise TrainsweepError(
            f"design: a {type(design).__name__} is not a design; give a dict with "
            + ", ".join(DESIGN_COLUMNS)
        )
    x = []
    for name in DESIGN_COLUMNS:
        if name not in design:
            raise TrainsweepError(
                f"design: {name} is missing; give all of " + ", ".join(DESIGN_COLUMNS)
            )
        v = design[name]
        if isinstance(v, (bool, np.bool_, str, bytes)):
            raise TrainsweepError(f"design: {name} = {v!r} is not a number")
        try:
            x.append(float(v))
        except (TypeError, ValueError):
            raise TrainsweepError(f"design: {name} = {v!r} is not a number") from None
    return x


def design_name(design, key: str, given):
    """The material or placement of one design: the keyword, else the design's key."""
    value = given if given is not None else design.get(key)
    if value is None:
        raise TrainsweepError(f"design: {key} is missing; give it in the design or as {key}=")
    return keyword_name(key, value)


def spec_source(spec):
    """A spec as (path, None) for a file or (None, JSON text) for a dict of its keys."""
    if isinstance(spec, Mapping):
        keys = {str(k): v for k, v in spec.items()}
        keys.setdefault("name", "sweep")
        try:
            return None, json.dumps(keys, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise TrainsweepError(
                f"spec (a dict): {e}; give the spec file's keys with str, int, float, bool, "
                "list or dict values"
            ) from None
    try:
        return os.fspath(spec), None
    except TypeError:
        raise TrainsweepError(
            f"spec: a {type(spec).__name__} is not a spec; give the path of a spec file or a "
            "dict of its keys"
        ) from None


def config_json(config: dict) -> str:
    """A stage's keyword arguments as the JSON its engine config reads (the same names as the
    command line's flags); a number JSON cannot hold is refused here, naming its keyword."""
    for name, value in config.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise TrainsweepError(f"{name} = {value}: give a finite number")
    return json.dumps(config)
