"""Independent fits on the machine's other cores, in forked child processes.

The fit holds the GIL for most of its time (many small numpy operations), so threads do
not run two fits at once; processes do. A child is forked (it inherits the skeleton, the
skin model and the drawing: nothing is sent to it) and sends each result back, pickled,
through a pipe as soon as it has it. The results are those of making the same calls
here, to the bit: the code and its inputs are the same.

Forking is only done where it is safe: on Linux (macOS's system frameworks do not survive
a fork without exec; Windows has no fork). Anything that goes wrong in a child — an
exception, a crash, no answer in time — is not an error: the calls it had not answered
are made here instead, so the caller gets the same results (or the same exception) it
would get without workers, only later.
"""
from __future__ import annotations

import os
import sys
import time
import traceback
import warnings

#: A child that has not answered within this many times the time since it was started
#: (and at least :data:`MIN_WAIT_S`) is stopped and its calls are made here.
WAIT_FACTOR = 3.0
MIN_WAIT_S = 30.0


def fork_available() -> bool:
    """True where :class:`ForkedCalls` forks (Linux with the ``fork`` start method)."""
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


def _die_with_parent():
    """Linux: have the kernel stop this child when its parent dies (best effort)."""
    try:
        import ctypes
        import signal
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)          # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - without it the child only outlives a killed parent
        pass


def _run_calls(calls, parent_pid, conn):
    """The child: each call in order, each result sent as ``('ok', i, value)``; the first
    exception is sent as ``('error', i, traceback)`` and ends the child, as does a parent
    that has gone (nobody reads the pipe any more)."""
    _die_with_parent()
    try:
        if os.getppid() != parent_pid:
            return                                            # the parent died before we began
        for i, call in enumerate(calls):
            try:
                value = call()
            except BaseException:  # noqa: BLE001 - the parent makes the call and raises
                conn.send(("error", i, traceback.format_exc()))
                return
            conn.send(("ok", i, value))
    except (BrokenPipeError, EOFError, OSError):
        pass
    finally:
        conn.close()


class ForkedCalls:
    """Calls without arguments made in order on one forked child while this process goes
    on; :meth:`result` gives call i's value, waiting for the child as needed.

    fork : False (or no :func:`fork_available`, or no calls) makes every call here, when
        :meth:`result` first asks for it. A child that fails is treated the same way from
        the first call it did not answer. Use as a context manager (or call
        :meth:`close`): a child still running then is stopped."""

    def __init__(self, calls, fork: bool = True):
        self.calls = list(calls)
        self._results = {}
        self._proc = self._conn = None
        self._started = time.perf_counter()
        if fork and self.calls and fork_available():
            import multiprocessing
            ctx = multiprocessing.get_context("fork")
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_run_calls, args=(self.calls, os.getpid(), send),
                               daemon=True)
            try:
                with warnings.catch_warnings():
                    # Python 3.12+ warns that a fork of a process with threads (Blender
                    # has its own) may deadlock the child; a child that hangs is stopped
                    # and its calls made here (``_receive``), so the warning says nothing
                    # a user can act on
                    warnings.filterwarnings("ignore", message=r".*fork\(\) may lead to deadlocks",
                                            category=DeprecationWarning)
                    proc.start()
            except (AssertionError, OSError, RuntimeError, ValueError):
                # no child here (this is a daemonic multiprocessing worker — a batch
                # script's Pool —, or the system refused the fork): the calls run here
                recv.close()
            else:
                self._proc, self._conn = proc, recv
            finally:
                send.close()

    @property
    def forked(self) -> bool:
        """True while a child is answering the calls."""
        return self._conn is not None

    def _receive(self):
        """The child's next answer into ``_results``; a child that failed is stopped."""
        wait = max(MIN_WAIT_S, WAIT_FACTOR * (time.perf_counter() - self._started))
        try:
            if self._conn.poll(wait):
                status, i, value = self._conn.recv()
                if status == "ok":
                    self._results[i] = value
                    return
        except (EOFError, OSError):
            pass
        # raised, crashed or hung: the calls it has not answered are made here (the same
        # values, or the same exception)
        self.close()

    def result(self, i: int):
        """Call ``i``'s value (its exception raised here when it raises)."""
        while i not in self._results and self.forked:
            self._receive()
        if i not in self._results:
            self._results[i] = self.calls[i]()
        return self._results[i]

    def close(self):
        if self._proc is not None:
            if self._proc.is_alive():
                self._proc.terminate()
            self._proc.join(timeout=5)
            self._proc = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
