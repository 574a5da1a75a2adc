"""The trainsweep engine from Python (type stubs with the documentation).

Units are SI and are part of every column name: ``_m`` metres, ``_pa`` pascals (gauge),
``_s`` seconds, ``_m_s`` m/s, ``_n`` newtons, ``_kg`` kilograms, ``_m3`` cubic metres.
"""

import os
from typing import Any, Literal, Mapping, Optional, Sequence, Union

import numpy as np
import pyarrow as pa

__version__: str
"""The engine's version (the trainsweep crate's Cargo.toml version)."""

DESIGN_COLUMNS: tuple[str, ...]
"""The six design variables in dataset order: tank_length_m (m), tank_radius_m (m),
p0_gauge_pa (Pa, gauge), gear_radius_m (m), stroke_m (m), piston_radius_m (m)."""

MATERIALS: tuple[str, ...]
"""Canonical tube material names: pvc, acrylic, galvanized_steel, stainless_steel, titanium,
copper, aluminum_6061 (case-insensitive aliases such as "stainless" are accepted)."""

PLACEMENTS: tuple[str, ...]
"""Piston placements: behind (a caboose) or underneath."""

class TrainsweepError(ValueError):
    """Bad input. The message is the command line's (exit code 2): it names the column or
    field, the row (``row 3: ...``), the value and the fix."""

class InternalError(RuntimeError):
    """A bug in trainsweep, not the input's fault (the command line's exit code 70)."""

Designs = Union[
    Mapping[str, Union[Sequence[Any], np.ndarray, pa.Array, pa.ChunkedArray]],
    pa.Table,
    pa.RecordBatch,
    Any,  # a Polars or pandas DataFrame, or anything with __arrow_c_stream__
]
PathLike = Union[str, os.PathLike[str]]

def evaluate(
    designs: Designs,
    *,
    material: Optional[str] = None,
    placement: Optional[str] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    threads: Optional[int] = None,
) -> pa.Table:
    """Evaluate every design with the batch RK4 kernel, exactly as a sweep does.

    designs: a table with the six ``DESIGN_COLUMNS`` (any integer or float type) and, unless
        given as keywords, ``material`` and ``placement`` (string, large string, dictionary
        or categorical). A dict of 1-D arrays or lists, a pyarrow Table or RecordBatch, a
        Polars or pandas DataFrame, or anything with ``__arrow_c_stream__``. Other columns are
        ignored, so a frame read back from a sweep's Parquet works as it comes.
    material, placement: one value for every row (overrides the columns).
    dt_s: RK4 step in s (default 0.006; 1e-5 .. 0.1).
    model: a model TOML file (docs/model.md) overriding fixed parameters, bounds or densities.
    allow_out_of_bounds: evaluate designs outside the model's bounds (their ``bounds`` margin
        is negative and ``bounds`` is among their violations) instead of raising.
    threads: worker threads, 1 ..= 1024 (default: one per core). The result does not depend
        on it.

    Returns one row per input row, in order: ``material``, ``placement``, the six design
    columns, then every result column of the sweep's dataset with its name, type and value
    (``feasible``, ``status``, ``violations``, each ``*_margin_*``, ``t_finish_s`` (null when
    the finish is not reached), ``x_stop_m``, ``v_max_m_s``, ``t_thrust_end_s``, ``mass_kg``,
    ``tank_volume_m3``, ``train_height_m``, ``train_length_m``, ``max_traction_n``). Text
    columns are dictionary<int8, string>. The GIL is released while the kernel runs.

    Raises TrainsweepError naming the column and row: a missing column, a wrong type, a null,
    NaN, infinity, zero or negative value, a value out of bounds, an unknown material or
    placement, a bad dt_s, model or threads.
    """

def simulate(
    design: Mapping[str, Any],
    *,
    material: Optional[str] = None,
    placement: Optional[str] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    trajectory: bool = False,
) -> dict[str, Any]:
    """Simulate one design: the object ``trainsweep simulate --json`` prints.

    design: the six ``DESIGN_COLUMNS`` as numbers, and ``material`` and ``placement`` unless
        given as keywords (keywords win).
    dt_s, model, allow_out_of_bounds: as for ``evaluate``.
    trajectory: also return ``"trajectory"``: a dict of float64 NumPy arrays ``t`` (s),
        ``x`` (m), ``v`` (m/s), ``a`` (m/s^2), the recorded samples of the race.

    Raises TrainsweepError with the command line's message (``design: tank_length_m = ...``).
    """

def sweep(
    spec: PathLike,
    *,
    out: Optional[PathLike] = None,
    resume: bool = False,
    threads: Optional[int] = None,
    quiet: bool = True,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    yes: bool = False,
) -> dict[str, Any]:
    """Run a sweep spec (docs/sweeps.md) into its Parquet dataset, as ``trainsweep sweep``.

    spec: the spec file (TOML). out: the dataset directory (default: the spec's output.dir).
    resume: keep the valid chunk files already there and write only the rest.
    threads: worker threads (default: one per core); the dataset does not depend on it.
    quiet: no progress lines on stderr. model, allow_out_of_bounds: as for ``evaluate``.
    yes: confirm a sweep of more than 10^10 rows.

    Returns the summary, the object ``trainsweep sweep --json`` prints (also written to the
    dataset's summary file). The GIL is released while it runs; Ctrl-C is only seen when it
    returns (a stopped run can be resumed with resume=True).
    """

def refine(
    dataset: PathLike,
    top: int = 20,
    *,
    method: Literal["reduced", "penalty"] = "reduced",
    threads: Optional[int] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    out: Optional[PathLike] = None,
    quiet: bool = True,
    check_samples: int = 100_000,
    reduced_check_samples: int = 4096,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """Refine a sweep's best candidates, as ``trainsweep refine DATASET --json``.

    dataset: the sweep's dataset directory. top: candidates per material and placement
    (1 ..= 10000). method: "reduced" (default, with polish and 3 cross seeds) or "penalty".
    dt_s, model: the sweep's own (from the dataset) unless given. out: also write the files of
    ``trainsweep refine --out DIR`` there. quiet: no progress lines on stderr.
    check_samples, reduced_check_samples, seed: the local check's samples (>= 77) and seed,
    as ``--check-samples``, ``--reduced-check-samples``, ``--seed``.

    Returns the records of ``refine --json`` (optima.json): one per material and placement.
    """
