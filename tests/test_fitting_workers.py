"""Forked workers for independent fits (core/fitting/workers.py): the results of the plain
loop, in order, whatever happens to a child."""
import os

import pytest

from gesture3d_addon.core.fitting import workers
from gesture3d_addon.core.fitting.workers import map_with_workers

PARENT = os.getpid()
FORKS = workers.fork_available()     # Linux; elsewhere everything runs here (same results)


def _square_and_pid(x):
    return x * x, os.getpid()


def test_items_run_on_children_and_come_back_in_order():
    first, results = map_with_workers(_square_and_pid, range(5), 3, main=lambda: "main")
    assert first == "main"
    assert [r for r, _ in results] == [0, 1, 4, 9, 16]
    pids = [p for _, p in results]
    if FORKS:
        # item i on child i mod 2: two children, neither of them this process
        assert pids[0] == pids[2] == pids[4] and pids[1] == pids[3]
        assert pids[0] != pids[1] and PARENT not in pids
    else:
        assert set(pids) == {PARENT}


def test_one_worker_or_no_fork_runs_everything_here(monkeypatch):
    first, results = map_with_workers(_square_and_pid, [2, 3], 1, main=lambda: 7)
    assert first == 7 and results == [(4, os.getpid()), (9, os.getpid())]
    monkeypatch.setattr(workers, "fork_available", lambda: False)
    _, results = map_with_workers(_square_and_pid, [2, 3], 4)
    assert results == [(4, os.getpid()), (9, os.getpid())]


def _dies_in_a_child(x):
    if os.getpid() != PARENT:
        os._exit(3)                  # a crash: no answer at all
    return x + 1


def _hangs_in_a_child(x):
    if os.getpid() != PARENT:
        import time
        time.sleep(60)
    return x + 1


def _fails_on_two(x):
    if x == 2:
        raise ValueError("no strokes for item 2")
    return x


def test_a_crashed_or_hung_child_is_replaced_by_running_its_items_here(monkeypatch):
    _, results = map_with_workers(_dies_in_a_child, [1, 2, 3], 2)
    assert results == [2, 3, 4]
    monkeypatch.setattr(workers, "MIN_WAIT_S", 0.5)
    monkeypatch.setattr(workers, "WAIT_FACTOR", 1.0)
    _, results = map_with_workers(_hangs_in_a_child, [5], 2)
    assert results == [6]


def test_an_exception_in_a_child_is_raised_here_as_without_workers():
    with pytest.raises(ValueError, match="no strokes for item 2"):
        map_with_workers(_fails_on_two, [1, 2, 3], 3)
    # the main call's exception wins and the children are stopped
    with pytest.raises(RuntimeError):
        map_with_workers(_hangs_in_a_child, [1], 2, main=lambda: (_ for _ in ()).throw(RuntimeError("x")))


def test_default_workers_follow_the_environment(monkeypatch):
    monkeypatch.setenv("GESTURE3D_FIT_WORKERS", "3")
    assert workers.default_workers() == 3
    monkeypatch.setenv("GESTURE3D_FIT_WORKERS", "")
    expected = min(2, workers.available_cores()) if workers.fork_available() else 1
    assert workers.default_workers() == expected
    monkeypatch.setattr(workers, "fork_available", lambda: False)
    assert workers.default_workers() == 1
