"""Forked workers for independent fits (core/fitting/workers.py): the values of making the
calls here, whatever happens to the child."""
import os
import time

import pytest

from gesture3d_addon.core.fitting import workers
from gesture3d_addon.core.fitting.workers import ForkedCalls

PARENT = os.getpid()
FORKS = workers.fork_available()     # Linux; elsewhere every call is made here (same values)


def _square_and_pid(x):
    return x * x, os.getpid()


def test_calls_run_on_a_child_and_their_values_come_back():
    with ForkedCalls([lambda x=x: _square_and_pid(x) for x in range(4)]) as calls:
        assert calls.forked == FORKS
        values = [calls.result(i) for i in (2, 0, 3, 1)]          # any order of asking
        assert [v for v, _ in values] == [4, 0, 9, 1]
        pids = {p for _, p in values}
        if FORKS:
            assert len(pids) == 1 and PARENT not in pids           # one child made them all
        else:
            assert pids == {PARENT}
        assert calls.result(2) == values[0]                       # kept, not made again
    assert not calls.forked


def test_without_fork_the_calls_are_made_here_when_asked(monkeypatch):
    made = []
    calls = ForkedCalls([lambda: made.append("a") or "a", lambda: made.append("b") or "b"],
                        fork=False)
    assert not calls.forked and made == []
    assert calls.result(1) == "b" and made == ["b"]
    monkeypatch.setattr(workers, "fork_available", lambda: False)
    with ForkedCalls([lambda: _square_and_pid(3)]) as calls:
        assert not calls.forked and calls.result(0) == (9, PARENT)


def _dies_in_a_child(x):
    if os.getpid() != PARENT:
        os._exit(3)                  # a crash: no answer at all
    return x + 1


def _hangs_in_a_child(x):
    if os.getpid() != PARENT:
        time.sleep(60)
    return x + 1


def test_a_crashed_or_hung_child_is_replaced_by_making_its_calls_here(monkeypatch):
    with ForkedCalls([lambda: 1, lambda: _dies_in_a_child(2)]) as calls:
        assert calls.result(1) == 3 and calls.result(0) == 1
        assert not calls.forked
    monkeypatch.setattr(workers, "MIN_WAIT_S", 0.5)
    monkeypatch.setattr(workers, "WAIT_FACTOR", 1.0)
    t0 = time.perf_counter()
    with ForkedCalls([lambda: _hangs_in_a_child(5)]) as calls:
        assert calls.result(0) == 6
    assert time.perf_counter() - t0 < 10


def _fails_on_two(x):
    if x == 2:
        raise ValueError("no strokes for item 2")
    return x


def test_an_exception_in_a_child_is_raised_here_as_without_workers():
    with ForkedCalls([lambda x=x: _fails_on_two(x) for x in (1, 2, 3)]) as calls:
        assert calls.result(0) == 1
        with pytest.raises(ValueError, match="no strokes for item 2"):
            calls.result(1)
        assert calls.result(2) == 3                               # made here after the failure


def test_default_workers_follow_the_environment(monkeypatch):
    monkeypatch.setenv("GESTURE3D_FIT_WORKERS", "3")
    assert workers.default_workers() == 3
    monkeypatch.setenv("GESTURE3D_FIT_WORKERS", "")
    expected = min(2, workers.available_cores()) if FORKS else 1
    assert workers.default_workers() == expected
    monkeypatch.setattr(workers, "fork_available", lambda: False)
    assert workers.default_workers() == 1


def _in_a_pool_worker(x):
    with ForkedCalls([lambda: x * 10]) as calls:
        return calls.forked, calls.result(0)


def test_a_process_that_may_not_fork_makes_the_calls_here(monkeypatch):
    """A daemonic multiprocessing worker (a batch script's Pool) may not have children:
    the calls are then made here instead of failing."""
    import multiprocessing
    import multiprocessing.process as mp_process
    if FORKS:
        with multiprocessing.get_context("fork").Pool(1) as pool:
            assert pool.apply(_in_a_pool_worker, (3,)) == (False, 30)

    def refuse(self):
        raise AssertionError("daemonic processes are not allowed to have children")
    monkeypatch.setattr(mp_process.BaseProcess, "start", refuse)
    with ForkedCalls([lambda: _square_and_pid(4)]) as calls:
        assert not calls.forked and calls.result(0) == (16, PARENT)
