"""The trainsweep engine from Python.

``evaluate`` runs the batch RK4 kernel over a table of designs and returns the sweep's own
result columns as a ``pyarrow.Table``; ``simulate`` runs one design; ``sweep``, ``refine``
and ``robust`` are the command line's stages, returning what their ``--json`` prints.

Units are SI and are part of every column name: ``_m`` metres, ``_pa`` pascals (gauge),
``_s`` seconds, ``_m_s`` m/s, ``_n`` newtons, ``_kg`` kilograms, ``_m3`` cubic metres.

Names are case-insensitive, and spaces, hyphens and underscores in them are ignored. Materials:
``pvc``; ``acrylic`` (``pmma``, ``plexiglass``, ``perspex``); ``galvanized_steel``
(``galvanized``, ``galvanised``); ``stainless_steel`` (``stainless``, ``ss``, ``inox``);
``titanium`` (``ti``); ``copper`` (``cu``); ``aluminum_6061`` (``aluminium``, ``aluminum``,
``al``, ``al6061``, ``6061``). Placements: ``behind`` (``caboose``, ``rear``) and
``underneath`` (``under``, ``below``). Results always use the first, canonical names.

Bad input raises ``TrainsweepError`` (a ``ValueError``) with the message the command line
gives; a bug in trainsweep raises ``InternalError`` (a ``RuntimeError``). Every call releases
the GIL while the engine works, and Ctrl-C raises ``KeyboardInterrupt`` within a second.

``sweep``, ``refine`` and ``robust`` show their progress: ``progress=`` is called with a
``Progress`` (stage, done, total, message) on the calling thread; without it, a tqdm bar
(``tqdm.auto``, a widget in Jupyter) when tqdm is installed, else the command line's lines
on stderr; ``quiet=True`` shows nothing.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Literal, Mapping, Optional, Sequence, Tuple, Union

import numpy as _np
import pyarrow as _pa

from . import _inputs as _in
from . import _trainsweep
from ._progress import Callback, Progress, shown
from ._trainsweep import InternalError, TrainsweepError, __version__

__all__ = [
    "DESIGN_COLUMNS",
    "InternalError",
    "MATERIALS",
    "PLACEMENTS",
    "Progress",
    "TrainsweepError",
    "__version__",
    "evaluate",
    "params",
    "refine",
    "robust",
    "simulate",
    "sweep",
]

#: The six design variables in dataset order: tank_length_m (m), tank_radius_m (m),
#: p0_gauge_pa (Pa, gauge), gear_radius_m (m), stroke_m (m), piston_radius_m (m).
DESIGN_COLUMNS: Tuple[str, ...] = _in.DESIGN_COLUMNS
#: Canonical tube material names (case-insensitive aliases such as "stainless" work too).
MATERIALS: Tuple[str, ...] = _in.MATERIALS
#: Piston placements: behind (a caboose) or underneath.
PLACEMENTS: Tuple[str, ...] = _in.PLACEMENTS

#: Designs: a dict of 1-D arrays or lists, a pyarrow Table or RecordBatch, a Polars or
#: pandas DataFrame, or anything with ``__arrow_c_stream__``.
Designs = Union[Mapping[str, Union[Sequence[Any], _np.ndarray, _pa.Array]], _pa.Table, Any]
PathLike = Union[str, "_os.PathLike[str]"]


def params(model: Optional[PathLike] = None) -> dict:
    """The model the engine uses, with ``model`` (a model TOML file, docs/model.md) applied.

    A dict spelled as a model file spells it: the fixed parameters (``finish_line_m``,
    ``rolling_resistance``, ...), ``bounds`` (each design variable's ``[lo, hi]``, Table 2 by
    default: ``params()["bounds"]["p0_gauge_pa"] == [70000.0, 200000.0]``) and
    ``density_kg_m3`` (each material's tube density). In ``DESIGN_COLUMNS`` order, the box
    is ``[tuple(p["bounds"][c]) for c in DESIGN_COLUMNS]``.

    Raises TrainsweepError naming the file and the field when the model file is bad.
    """
    return _json.loads(_trainsweep.params_json(_in.path(model)))


def evaluate(
    designs: Designs,
    *,
    material: Optional[str] = None,
    placement: Optional[str] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    threads: Optional[int] = None,
) -> _pa.Table:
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
    (``feasible``, ``status``, ``violations``, each ``*_margin_*``, ``t_finish_s`` in s (null
    when the finish is not reached), ``x_stop_m``, ``v_max_m_s``, ``t_thrust_end_s``,
    ``mass_kg``, ``tank_volume_m3``, ``train_height_m``, ``train_length_m``,
    ``max_traction_n``). Text columns are dictionary<int8, string>. Each column is one chunk
    when the input's columns were (a dict, a NumPy array, a frame of one chunk).

    Raises TrainsweepError naming the column and row: a missing column, a wrong type, a null,
    NaN, infinity, zero or negative value, a value out of bounds, an unknown material or
    placement, a bad dt_s, model or threads.
    """
    table = _in.lined_up(_in.as_table(designs))
    columns = [_in.numbers(table, name) for name in DESIGN_COLUMNS]
    material = _in.keyword_name("material", material)
    placement = _in.keyword_name("placement", placement)
    batches = _trainsweep.evaluate_columns(
        columns,
        None if material is not None else _in.names(table, "material"),
        None if placement is not None else _in.names(table, "placement"),
        material,
        placement,
        _in.step(dt_s),
        _in.path(model),
        bool(allow_out_of_bounds),
        _in.threads(threads),
    )
    result = _pa.Table.from_batches(batches)
    if all(c.num_chunks <= 1 for c in table.columns):
        # One chunk per column when the input had one, so ``to_numpy(zero_copy_only=True)``
        # works on it; the engine hands its results over in batches of 65,536 rows.
        result = result.combine_chunks()
    return result


def simulate(
    design: Mapping[str, Any],
    *,
    material: Optional[str] = None,
    placement: Optional[str] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    trajectory: bool = False,
) -> dict:
    """Simulate one design: the object ``trainsweep simulate --json`` prints.

    design: the six ``DESIGN_COLUMNS`` as numbers (m, Pa gauge), and ``material`` and
        ``placement`` unless given as keywords (keywords win). Other keys are ignored, so a
        ``refine`` or ``robust`` record or a sweep's row (``df.row(0, named=True)``) works.
    dt_s, model, allow_out_of_bounds: as for ``evaluate``.
    trajectory: also return ``"trajectory"``: a dict of float64 NumPy arrays ``t`` (s),
        ``x`` (m), ``v`` (m/s), ``a`` (m/s^2), the recorded samples of the race, and
        ``events``: the index in those arrays of ``thrust_end``, ``finish`` and ``stop``
        (None for an event the run does not have), e.g. ``x[events["finish"]]``.

    Raises TrainsweepError with the command line's message (``design: tank_length_m = ...``).
    """
    x = _in.design_values(design)
    text, traj = _trainsweep.simulate_design(
        x,
        _in.design_name(design, "material", material),
        _in.design_name(design, "placement", placement),
        _in.step(dt_s),
        _in.path(model),
        bool(allow_out_of_bounds),
        bool(trajectory),
    )
    result = _json.loads(text)
    if trajectory:
        arrays = {
            key: _np.asarray(values, dtype=_np.float64)
            for key, values in zip(("t", "x", "v", "a"), traj)
        }
        arrays["events"] = {
            name: _event_index(arrays["t"], result.get(key))
            for name, key in (("thrust_end", "t_thrust_end_s"), ("finish", "t_finish_s"),
                              ("stop", "t_stop_s"))
        }
        result["trajectory"] = arrays
    return result


def _event_index(t, at):
    """The index of the recorded sample at time `at` (the recorder keeps every event's), or
    None when the run has no such event."""
    if at is None:
        return None
    i = int(_np.searchsorted(t, at))
    return i if i < len(t) and t[i] == at else None


def sweep(
    spec: Union[PathLike, Mapping[str, Any]],
    *,
    out: Optional[PathLike] = None,
    resume: bool = False,
    shard: Union[str, Tuple[int, int], None] = None,
    threads: Optional[int] = None,
    quiet: bool = False,
    model: Optional[PathLike] = None,
    allow_out_of_bounds: bool = False,
    yes: bool = False,
    progress: Optional[Callback] = None,
) -> dict:
    """Run a sweep spec (docs/sweeps.md) into its Parquet dataset, as ``trainsweep sweep``.

    spec: the spec file (TOML, docs/sweeps.md), or a dict of its keys (``{"sampler": "lhs",
        "samples": 1000, "output": {"keep": "all"}}``; ``name`` defaults to "sweep"), checked
        key by key as a file is.
    out: the dataset directory (default: the spec's output.dir).
    resume: keep the valid chunk files already there and write only the rest.
    shard: write only shard I of N, ``"I/N"`` or ``(I, N)`` counted from 0, as ``--shard``
        (default: the whole sweep; the union of all N shards is the whole dataset).
    threads: worker threads (default: one per core); the dataset does not depend on it.
    model, allow_out_of_bounds: as for ``evaluate``. yes: confirm a sweep of more than 10^10
    rows. progress: called with a ``Progress`` (rows written of the rows to write) on the
    calling thread while the sweep runs; without it, a tqdm bar when tqdm is installed, else
    the command's lines on stderr. quiet: none of these (a callback is still called).

    Returns the summary, the object ``trainsweep sweep --json`` prints (also written to the
    dataset's summary file). The files are the command line's, byte for byte. Ctrl-C stops
    the sweep as it stops the command: every finished chunk is kept and resume=True goes on.
    """
    spec_path, spec_json = _in.spec_source(spec)
    with shown("sweep", progress, quiet) as (show, quiet):
        text = _trainsweep.sweep_spec(
            spec_path,
            spec_json,
            _in.path(out),
            bool(resume),
            _in.shard(shard),
            _in.threads(threads),
            quiet,
            _in.path(model),
            bool(allow_out_of_bounds),
            bool(yes),
            show,
        )
    return _json.loads(text)


def refine(
    dataset: PathLike,
    top: int = 20,
    *,
    method: Literal["reduced", "penalty"] = "reduced",
    threads: Optional[int] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    out: Optional[PathLike] = None,
    quiet: bool = False,
    progress: Optional[Callback] = None,
    check_samples: int = 100_000,
    reduced_check_samples: int = 4096,
    check_box: float = 0.01,
    seed: int = 0,
    polish: Optional[bool] = None,
    cross_seeds: Optional[int] = None,
    handout: bool = True,
    allow_incomplete: bool = False,
) -> list:
    """Refine a sweep's best candidates, as ``trainsweep refine DATASET --json``.

    dataset: the sweep's dataset directory. top: candidates per material and placement
    (1 ..= 10000). method: "reduced" (default, with polish and 3 cross seeds) or "penalty".
    dt_s (s), model: the sweep's own (from the dataset) unless given. out: also write the
    files of ``trainsweep refine --out DIR`` there. progress, quiet: as for ``sweep``; the
    units are searches and checks, and ``total`` grows as each phase starts.
    check_samples, reduced_check_samples, check_box, seed: the local check's samples (>= 77),
    box half-width (a fraction of each range, 0 < f <= 0.5) and seed, as ``--check-samples``,
    ``--reduced-check-samples``, ``--check-box``, ``--seed``. polish, cross_seeds: as
    ``--polish``, ``--cross-seeds`` (None: the method's preset). handout: run the handout's
    recipe for comparison. allow_incomplete: read a dataset with missing chunk files (a shard
    still running) instead of refusing it.

    Returns the records of ``refine --json`` (optima.json): one per material and placement,
    with the optimum's design, ``t_finish_s`` and margins. A group with no feasible design
    reports its least infeasible one (``feasible`` False), whose ``t_finish_s`` may be the
    smallest of all: pick the record with ``winner`` True, or filter on ``feasible``. Ctrl-C
    stops the stage (within one batch of kernel runs), which writes nothing, then raises
    KeyboardInterrupt.
    """
    _in.check_top(top)
    if not isinstance(method, str):
        raise TrainsweepError(f"method = {method!r}: give reduced or penalty")
    if method not in ("reduced", "penalty"):
        raise TrainsweepError(f"method = {method!r} is not known; use one of: reduced, penalty")
    config = {
        "dataset": _os.fspath(dataset),
        "top": top,
        "method": method,
        "threads": _in.threads(threads),
        "dt_s": _in.step(dt_s),
        "model": _in.path(model),
        "check_samples": _in.check_samples("check_samples", check_samples),
        "reduced_check_samples": _in.check_samples("reduced_check_samples", reduced_check_samples),
        "check_box": _in.real("check_box", check_box),
        "seed": _in.count("seed", seed),
        "polish": None if polish is None else bool(polish),
        "cross_seeds": None if cross_seeds is None else _in.count("cross_seeds", cross_seeds),
        "handout": bool(handout),
        "allow_incomplete": bool(allow_incomplete),
    }
    return _staged("refine", _trainsweep.refine_dataset, config, out, quiet, progress)


def robust(
    dataset: PathLike,
    *,
    gauge_psi: float = 1.0,
    cr_rel: float = 0.0,
    cd_rel: float = 0.0,
    mu_rel: float = 0.0,
    top: int = 20,
    draws: int = 100_000,
    seed: int = 0,
    trade_off: bool = True,
    catalogue: Optional[PathLike] = None,
    parts: bool = True,
    check_samples: int = 100_000,
    threads: Optional[int] = None,
    dt_s: Optional[float] = None,
    model: Optional[PathLike] = None,
    out: Optional[PathLike] = None,
    quiet: bool = False,
    progress: Optional[Callback] = None,
    allow_incomplete: bool = False,
) -> dict:
    """The fastest train of every material and placement that obeys every rule under
    uncertainty, as ``trainsweep robust DATASET --json`` (docs/robust.md).

    gauge_psi: gauge reading error E in psi (the true pressure is anywhere in setting ± E).
    cr_rel, cd_rel, mu_rel: relative errors of C_r, C_d and mu_s (0.2 = ±20 %).
    top: candidates per material and placement read from the dataset (1 ..= 10000).
    draws: Monte Carlo draws per design (0 skips the validation). seed: of the draws and the
    local checks. trade_off: run the trade-off (gauge error 0..3 psi, C_r error 0..20 %).
    catalogue: a parts catalogue (TOML or CSV) for the robust realistic train (default: the
    built-in one); parts=False skips the parts search. check_samples: designs of each
    robust optimum's local check (>= 77). threads, dt_s, model, out, quiet, progress,
    allow_incomplete: as for ``refine``.

    Returns the study, the document ``study.json`` holds (docs/robust.md): ``robust``, the
    records of ``robust --json`` (one per material and placement); ``nominal``, the nominal
    optima; ``robust_realistic``, the robust train built from catalogue parts (None without
    one, or with parts=False); ``monte_carlo``, the draws' legal shares at the nominal optimum
    and at the robust winner; ``trade_off``, the winner's group re-optimised as the errors
    grow (None with trade_off=False); ``uncertainty``; and the kernel evaluations. Ctrl-C
    stops the stage (within one batch of kernel runs), which writes nothing, then raises
    KeyboardInterrupt.
    """
    _in.check_top(top)
    config = {
        "dataset": _os.fspath(dataset),
        "gauge_psi": _in.real("gauge_psi", gauge_psi),
        "cr_rel": _in.real("cr_rel", cr_rel),
        "cd_rel": _in.real("cd_rel", cd_rel),
        "mu_rel": _in.real("mu_rel", mu_rel),
        "top": top,
        "draws": _in.count("draws", draws),
        "seed": _in.count("seed", seed),
        "trade_off": bool(trade_off),
        "catalogue": _in.path(catalogue),
        "parts": bool(parts),
        "check_samples": _in.check_samples("check_samples", check_samples),
        "threads": _in.threads(threads),
        "dt_s": _in.step(dt_s),
        "model": _in.path(model),
        "allow_incomplete": bool(allow_incomplete),
    }
    return _staged("robust", _trainsweep.robust_dataset, config, out, quiet, progress)


def _staged(stage: str, run, config: dict, out, quiet, progress) -> list:
    """The records of the stage `run` (refine_dataset or robust_dataset) with `config`."""
    with shown(stage, progress, quiet) as (show, quiet):
        text = run(_in.config_json(config), _in.path(out), quiet, show)
    return _json.loads(text)
