"""Independent tasks over the cores: the worker processes every parallel stage shares.

Workers are started by ``spawn`` (safe whatever threads the caller runs) with the BLAS libraries
at one thread each (``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` set for the
workers unless the user exported them): the pool already uses every core, and a BLAS thread per
core on top of it only contends. A worker takes about a second to start (the interpreter and
numpy), so a stage starts a pool only when its work repays that.

:func:`map_tasks` runs a module-level function over argument tuples and returns the results in
order. The warnings a task issues are recorded in its worker and issued again here, in task order,
so a parallel stage reports what the serial one does. A pool that breaks (a worker killed, a
script without an ``if __name__ == "__main__":`` guard) is not fatal: the tasks it did not finish
run in this process, with a warning.

:func:`map_threads` runs tasks over threads of this process instead: for work that spends its
time in OpenCV, which releases the GIL, threads start in microseconds and share the inputs
where a worker process takes a second to start and receives a pickled copy.
"""

from __future__ import annotations

import multiprocessing
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from handeye.errors import HandEyeWarning, InvalidArgumentError

__all__ = [
    "TaskPool",
    "available_cores",
    "check_jobs",
    "map_tasks",
    "map_threads",
    "one_blas_thread",
    "worker_count",
]

#: The BLAS thread variables set to 1 for the workers (unless already set).
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on every system (macOS, Windows)
        return max(1, os.cpu_count() or 1)


def check_jobs(jobs: int | None) -> int:
    """The number of worker processes ``jobs`` asks for: None or 0 = every core."""
    if jobs is None or jobs == 0:
        return available_cores()
    if isinstance(jobs, bool) or not hasattr(jobs, "__index__") or jobs < 0:
        raise InvalidArgumentError(
            f"jobs: expected an int >= 1 (0 or None: all cores), got {jobs!r}"
        )
    return int(jobs)


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """The BLAS thread variables at 1 while workers start (each reads them as numpy loads); a
    value the user exported is kept, and the caller's environment restored after."""
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    for v in THREAD_VARS:
        os.environ.setdefault(v, "1")
    try:
        yield
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _recorded(func: Callable[..., Any], args: tuple) -> tuple[Any, list[tuple[str, type]]]:
    """A worker's job: ``func(*args)`` and the warnings it issued (message, category)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = func(*args)
    return out, [(str(w.message), w.category) for w in caught]


class TaskPool:
    """Worker processes kept across the :func:`map_tasks` calls of one stage: started on first
    use (under :func:`one_blas_thread`), stopped by :meth:`close` or at the end of a ``with``
    block. A pool that broke runs what follows in this process."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._executor: Any = None

    def __enter__(self) -> TaskPool:
        return self

    def __getstate__(self) -> dict[str, Any]:
        # A task that carries the pool (a fit holding it) gets a serial one in its worker:
        # the running workers cannot be sent, and nested pools would oversubscribe the cores.
        return {"workers": 1, "_executor": None}

    def __exit__(self, *exc: object) -> None:
        self.close()

    def executor(self) -> Any:
        """The running ``ProcessPoolExecutor`` (started here on first use)."""
        if self._executor is None:
            from concurrent.futures import ProcessPoolExecutor

            ctx = multiprocessing.get_context("spawn")
            with one_blas_thread():
                self._executor = ProcessPoolExecutor(self.workers, mp_context=ctx)
        return self._executor

    def close(self) -> None:
        """Stop the workers (what they were given finished first)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None


def worker_count(workers: int | TaskPool) -> int:
    """How many processes ``workers`` (a count or a :class:`TaskPool`) runs tasks over."""
    return workers.workers if isinstance(workers, TaskPool) else workers


def map_tasks(
    func: Callable[..., Any],
    tasks: Sequence[tuple],
    workers: int | TaskPool,
    progress: Callable[[int, int], None] | None = None,
) -> list[Any]:
    """``[func(*t) for t in tasks]``, over ``workers`` processes (a count, or a
    :class:`TaskPool` kept for several calls) when that is more than one.

    ``func`` must be importable by name (a module-level function) and ``tasks`` picklable.
    ``progress(i, n)`` is called as tasks finish (i: how many have). The results are the same
    as the serial ones: each task runs the same code on the same inputs.
    """
    n = len(tasks)
    count = worker_count(workers)
    if count <= 1 or n <= 1:
        out = []
        for i, t in enumerate(tasks):
            if progress is not None:
                progress(i, n)
            out.append(func(*t))
        return out
    if isinstance(workers, TaskPool):
        results = _pooled(func, tasks, workers, progress)
    else:
        with TaskPool(min(count, n)) as pool:
            results = _pooled(func, tasks, pool, progress)
    out = []
    for value, caught in results:
        for message, category in caught:
            warnings.warn(message, category, stacklevel=2)
        out.append(value)
    return out


def _pooled(
    func: Callable[..., Any],
    tasks: Sequence[tuple],
    pool: TaskPool,
    progress: Callable[[int, int], None] | None,
) -> list[tuple[Any, list[tuple[str, type]]]]:
    """Each task's result and recorded warnings, in task order, from ``pool``; what a broken
    pool did not finish runs here (and the pool's later calls too)."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    n = len(tasks)
    results: dict[int, tuple[Any, list[tuple[str, type]]]] = {}
    try:
        ex = pool.executor()
        futures = {ex.submit(_recorded, func, t): i for i, t in enumerate(tasks)}
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            if progress is not None:
                progress(len(results), n)
    except BrokenProcessPool as exc:
        warnings.warn(
            f"parallel work stopped ({exc}); running the {n - len(results)} tasks left in "
            "this process",
            HandEyeWarning,
            stacklevel=3,
        )
        pool.close()
        pool.workers = 1
        for i in range(n):
            if i not in results:
                results[i] = _recorded(func, tasks[i])
    return [results[i] for i in range(n)]


def map_threads(func: Callable[..., Any], tasks: Sequence[tuple], workers: int) -> list[Any]:
    """``[func(*t) for t in tasks]`` over at most ``workers`` threads of this process (here
    alone for one worker or one task), the results in task order.

    Only work that releases the GIL gains (OpenCV's functions do; numpy's small operations
    barely). A task's exception is raised here, the first in task order, once the tasks before
    it have finished; ``func`` must not rely on warnings filters set around the call (they are
    not thread-local).
    """
    count = min(workers, len(tasks))
    if count <= 1:
        return [func(*t) for t in tasks]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(count) as pool:
        return list(pool.map(lambda t: func(*t), tasks))
