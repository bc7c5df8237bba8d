"""Independent fits on the machine's other cores, in forked child processes.

The fit holds the GIL for most of its time (many small numpy operations), so threads do
not run two fits at once; processes do. A child is forked (it inherits the skeleton, the
skin model and the drawing: nothing is sent to it but an index) and sends its results
back, pickled, through a pipe. The results are those of running the same calls here, to
the bit: the code and its inputs are the same.

Forking is only done where it is safe: on Linux (macOS's system frameworks do not survive
a fork without exec; Windows has no fork). Anything that goes wrong in a child — an
exception, a crash, no answer within the time limit — is not an error: the calls that
child had are run here instead, so the caller gets the same results (or the same
exception) it would get without workers, only later.
"""
from __future__ import annotations

import os
import sys
import time
import traceback

#: A child that has not answered this many times the parent's own work after the parent
#: finished (and at least :data:`MIN_WAIT_S`) is stopped and its calls run here.
WAIT_FACTOR = 3.0
MIN_WAIT_S = 30.0


def fork_available() -> bool:
    """True where :func:`map_with_workers` forks (Linux with the ``fork`` start method)."""
    if not sys.platform.startswith("linux"):
        return False
    import multiprocessing
    return "fork" in multiprocessing.get_all_start_methods()


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity where known)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def default_workers() -> int:
    """``GESTURE3D_FIT_WORKERS`` if set, else the available cores, at most 2 (the fit has
    two lists of starts), and 1 where :func:`fork_available` is False."""
    env = os.environ.get("GESTURE3D_FIT_WORKERS", "").strip()
    if env.isdigit() and int(env) > 0:
        return int(env)
    return min(2, available_cores()) if fork_available() else 1


def _child(fn, items, conn):
    try:
        conn.send(("ok", [fn(x) for x in items]))
    except BaseException:  # noqa: BLE001 - the parent runs the calls itself and raises
        try:
            conn.send(("error", traceback.format_exc()))
        except Exception:  # noqa: BLE001
            pass
    finally:
        conn.close()


def map_with_workers(fn, items, workers: int, main=None):
    """``(main(), [fn(x) for x in items])``, the items on up to ``workers − 1`` forked
    children (item i on child ``i mod (workers − 1)``) while this process runs ``main``
    (a callable without arguments, or None: then the first result is None).

    With ``workers <= 1``, no items, or no fork (:func:`fork_available`) everything runs
    here, one after the other. A child that fails is replaced by running its items here,
    so the results (or the exception raised) are those of the plain loop."""
    items = list(items)
    n_children = min(max(0, int(workers) - 1), len(items))
    if n_children == 0 or not fork_available():
        first = main() if main is not None else None
        return first, [fn(x) for x in items]
    import multiprocessing
    ctx = multiprocessing.get_context("fork")
    shares = [list(range(i, len(items), n_children)) for i in range(n_children)]
    children = []
    try:
        for share in shares:
            recv, send = ctx.Pipe(duplex=False)
            p = ctx.Process(target=_child, args=(fn, [items[i] for i in share], send),
                            daemon=True)
            p.start()
            send.close()
            children.append((p, recv, share))
        t0 = time.perf_counter()
        first = main() if main is not None else None
        wait = max(MIN_WAIT_S, WAIT_FACTOR * (time.perf_counter() - t0))
        results = [None] * len(items)
        for p, recv, share in children:
            got = None
            try:
                if recv.poll(wait):
                    status, value = recv.recv()
                    if status == "ok" and len(value) == len(share):
                        got = value
            except (EOFError, OSError):
                got = None
            finally:
                recv.close()
            if got is None:
                # the child raised, crashed or hung: run its items here (the same results,
                # or the same exception)
                if p.is_alive():
                    p.terminate()
                got = [fn(items[i]) for i in share]
            for i, r in zip(share, got):
                results[i] = r
        return first, results
    finally:
        for p, recv, _ in children:
            if p.is_alive():
                p.terminate()
            p.join(timeout=5)
            recv.close()
