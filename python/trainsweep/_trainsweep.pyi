"""Stubs of the compiled engine module (python/src/); call the functions of ``trainsweep``,
which check their arguments and turn them into what these take."""

from typing import Any, Callable, Optional, Sequence

import pyarrow as pa

__version__: str

class TrainsweepError(ValueError): ...
class InternalError(RuntimeError): ...

#: What the long calls call on the calling thread while the stage runs: ``show(done, total,
#: line)``, the work's counts (``done`` never decreases, ``total`` only grows) whenever they
#: changed, at most every 20 ms, and each progress line of the stage; once more at the end.
#: An exception it raises stops the stage and is raised once the stage has stopped.
Show = Callable[[int, int, Optional[str]], None]

def names() -> tuple[list[str], list[str], list[str]]: ...
def params_json(model: Optional[str]) -> str: ...
def evaluate_columns(
    columns: Sequence[Sequence[pa.Array]],
    material_column: Optional[tuple[pa.Array, pa.Array]],
    placement_column: Optional[tuple[pa.Array, pa.Array]],
    material: Optional[str],
    placement: Optional[str],
    dt_s: Optional[float],
    model: Optional[str],
    allow_out_of_bounds: bool,
    threads: Optional[int],
) -> list[pa.RecordBatch]: ...
def simulate_design(
    x: Sequence[float],
    material: str,
    placement: str,
    dt_s: Optional[float],
    model: Optional[str],
    allow_out_of_bounds: bool,
    trajectory: bool,
) -> tuple[str, Optional[tuple[list[float], list[float], list[float], list[float]]]]: ...
def sweep_spec(
    spec: Optional[str],
    spec_json: Optional[str],
    out: Optional[str],
    resume: bool,
    shard: Optional[str],
    threads: Optional[int],
    quiet: bool,
    model: Optional[str],
    allow_out_of_bounds: bool,
    yes: bool,
    show: Optional[Show],
) -> str: ...
def refine_dataset(config: str, out: Optional[str], quiet: bool, show: Optional[Show]) -> str: ...
def robust_dataset(config: str, out: Optional[str], quiet: bool, show: Optional[Show]) -> str: ...
