"""Progress and stopping, as a notebook uses them: a callback that gets the stage's events on
the calling thread, the tqdm bar shown without one, and Ctrl-C that stops the stage itself,
leaving none of its threads behind.

The measured time to stop and the CPU used in the second after it are printed (run with -s
to see them); the tests assert only what does not depend on the machine's speed."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

import trainsweep
from test_trainsweep import SMOKE_KEYS

ROOT = Path(__file__).resolve().parents[2]


def assert_a_whole_run(events: list, stage: str) -> None:
    """Events came, all of `stage`, `done` and `total` never went down, the last one complete."""
    assert events, "no progress event"
    assert all(isinstance(e, trainsweep.Progress) and e.stage == stage for e in events)
    done = [e.done for e in events]
    total = [e.total for e in events]
    assert done == sorted(done) and total == sorted(total), (done, total)
    assert all(e.done <= e.total for e in events)
    assert events[-1].done == events[-1].total > 0


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    data = tmp_path_factory.mktemp("progress") / "smoke"
    trainsweep.sweep(SMOKE_KEYS, out=data, quiet=True)
    return data


# -- the callback ----------------------------------------------------------------------------


def test_a_sweep_tells_its_rows_as_it_writes_them(tmp_path):
    events = []
    keys = {**SMOKE_KEYS, "samples": 20_000}  # 280,000 rows: several steps of 20 ms
    summary = trainsweep.sweep(keys, out=tmp_path / "d", threads=1, progress=events.append)
    assert_a_whole_run(events, "sweep")
    assert {e.total for e in events} == {summary["rows"]}  # known from the start
    assert len({e.done for e in events}) > 2, "rows came in several steps"


def test_refine_tells_its_searches_and_its_lines(smoke):
    events = []
    fast = {"method": "penalty", "check_samples": 2000, "reduced_check_samples": 200}
    records = trainsweep.refine(smoke, top=2, **fast, progress=events.append)
    assert records
    assert_a_whole_run(events, "refine")
    lines = [e.message for e in events if e.message]
    assert any("candidates for" in line for line in lines), lines
    assert any("kernel evaluations" in line for line in lines), lines


def test_robust_tells_its_searches(smoke):
    events = []
    trainsweep.robust(smoke, top=1, draws=200, trade_off=False, parts=False, check_samples=100,
                      progress=events.append)
    assert_a_whole_run(events, "robust")


def test_an_exception_of_the_callback_stops_the_stage_and_is_raised(smoke, tmp_path):
    seen = []

    def fail(event):
        seen.append(event)
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        trainsweep.refine(smoke, top=2, method="penalty", out=tmp_path / "files", progress=fail)
    assert len(seen) == 1, "not called again once it raised"
    assert not (tmp_path / "files").exists(), "the stage stopped before writing"


def test_a_progress_that_is_not_callable_is_refused(smoke):
    with pytest.raises(trainsweep.TrainsweepError, match="progress"):
        trainsweep.refine(smoke, progress="yes")


# -- the bar ---------------------------------------------------------------------------------


def test_without_a_callback_a_tqdm_bar_shows_the_sweep(tmp_path, capsys):
    pytest.importorskip("tqdm")
    summary = trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "d")
    err = capsys.readouterr().err
    assert "sweep: 100%" in err, err
    assert "28.0k/28.0k" in err and summary["rows"] == 28_000, err


def test_quiet_shows_no_bar(tmp_path, capsys):
    pytest.importorskip("tqdm")
    trainsweep.sweep(SMOKE_KEYS, out=tmp_path / "d", quiet=True)
    assert "sweep" not in capsys.readouterr().err


def test_without_tqdm_the_lines_go_to_stderr_as_before(smoke, monkeypatch, capfd):
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # import tqdm.auto raises ImportError
    trainsweep.refine(smoke, top=1, method="penalty", check_samples=200, reduced_check_samples=100)
    err = capfd.readouterr().err
    assert "refine [" in err and "candidates for" in err, err
    assert "100%" not in err


# -- Ctrl-C ----------------------------------------------------------------------------------


def threads() -> int:
    """Threads of this process now."""
    return len(os.listdir("/proc/self/task"))


def threads_settle(at_most: int) -> int:
    """The thread count once it is `at_most` (a dropped worker pool's threads end on their own,
    just after the call returned), or after 5 s, whichever comes first."""
    for _ in range(100):
        if threads() <= at_most:
            break
        time.sleep(0.05)
    return threads()


def interrupted_under_way(call) -> float:
    """Seconds from a SIGINT, sent once `call(progress)` reported work done, to its
    KeyboardInterrupt: the stage is under way, however fast the machine."""
    sent, under_way = [], threading.Event()

    def send():
        under_way.wait()
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    def progress(event):
        if event.done > 0:
            under_way.set()

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    sender = threading.Thread(target=send)
    sender.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call(progress)
    finally:
        under_way.set()
        sender.join()
        signal.signal(signal.SIGINT, previous)
    return time.perf_counter() - sent[0]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="counts threads in /proc")
@pytest.mark.parametrize("stage", ["refine", "robust"])
def test_ctrl_c_leaves_no_thread_of_the_stage(smoke, stage):
    call = getattr(trainsweep, stage)
    before = threads()
    late = interrupted_under_way(lambda progress: call(smoke, threads=2, progress=progress))
    after = threads()
    cpu = time.process_time()
    time.sleep(1.0)
    cpu = time.process_time() - cpu
    print(f"\n{stage}: stopped {late * 1000:.0f} ms after Ctrl-C, then {cpu:.3f} s CPU in 1 s; "
          f"threads {before} before, {after} on return, {threads()} 1 s later")
    # The stage's pool is dropped as the call returns; its idle threads end on their own.
    assert threads_settle(before) <= before  # (a thread of tqdm's may have ended meanwhile)
