"""How the long calls show their progress: a ``progress=`` callback, or a tqdm bar."""

from __future__ import annotations

import contextlib
import functools
from dataclasses import dataclass
from typing import Callable, Iterator, Optional, Tuple

#: The unit of each stage's ``done`` and ``total``.
UNITS = {"sweep": "rows", "refine": "searches", "robust": "searches"}


@dataclass(frozen=True)
class Progress:
    """How far a long call is: what its ``progress=`` callback gets, on the calling thread.

    stage: "sweep", "refine" or "robust". done: units finished (``UNITS[stage]``: the sweep's
    rows; the searches and checks of refine and robust, each one run of an optimiser or a
    root find). total: units known so far; the sweep's are known from the start, refine and
    robust add each phase's when it starts, so ``total`` grows and ``done == total`` only at
    the end. message: the stage's progress line (what the command line prints), when this
    event brings one, else None. ``done`` never decreases.
    """

    stage: str
    done: int
    total: int
    message: Optional[str] = None


Callback = Callable[[Progress], None]


@contextlib.contextmanager
def shown(
    stage: str, progress: Optional[Callback], quiet: bool
) -> Iterator[Tuple[Optional[Callable], bool]]:
    """What the engine calls with ``(done, total, line)``: ``progress`` with a ``Progress``,
    else (unless quiet) a tqdm bar, closed on the way out, else None; and whether the
    engine keeps its lines off stderr (when quiet or when something else shows them)."""
    if progress is not None and not callable(progress):
        from ._trainsweep import TrainsweepError

        raise TrainsweepError(f"progress = {progress!r}: give a function of one Progress, or None")
    bar = None if progress is not None or quiet else _bar(stage)
    if bar is not None:
        progress = functools.partial(_advance, bar)
    try:
        if progress is None:
            yield None, bool(quiet)
        else:
            yield (lambda d, t, m: progress(Progress(stage, d, t, m))), True
    finally:
        if bar is not None:
            bar.close()


def _bar(stage: str):
    """A tqdm bar (a widget in Jupyter: ``tqdm.auto``), or None without tqdm."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(desc=stage, unit=UNITS[stage], unit_scale=stage == "sweep")


def _advance(bar, event: Progress) -> None:
    bar.total = event.total
    bar.update(event.done - bar.n)
    if event.message:
        bar.set_postfix_str(event.message, refresh=False)
    bar.refresh()
