"""A process pool for sweeps that survives a worker dying.

When one worker of a ``concurrent.futures.ProcessPoolExecutor`` dies (SIGKILL, ``os._exit``, the
out-of-memory killer, a segfault in a native library), the executor is "broken": every run still
queued or running, in any worker, fails with ``BrokenProcessPool``, and the other workers are
terminated. A sweep would lose every unfinished run to one bad one.

``run_in_processes`` resubmits the runs lost that way, each alone in a fresh one-worker pool (up to
``jobs`` of those at a time), so the run whose worker dies again is identified and fails with
``WorkerDied``, while every other run completes. Results are reported as each run ends, so the
caller saves them at once: a rerun of the sweep computes only the runs that failed.
"""
from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable

log = logging.getLogger(__name__)

__all__ = ["WorkerDied", "run_in_processes"]


class WorkerDied(RuntimeError):
    """The worker process running this run died (killed, ``os._exit``, out of memory, crash)."""


def _finished(exc: BaseException) -> cf.Future:
    fut = cf.Future()
    fut.set_exception(exc)
    return fut


def run_in_processes(fn: Callable, items: Iterable, jobs: int, on_done: Callable,
                     start_method: str = "spawn") -> None:
    """Calls ``fn(item)`` for every item in worker processes; ``on_done(item, future)`` (in this
    process) as each one ends, ``future.result()`` giving its value or raising its exception.

    A run lost to a broken pool is retried alone in its own worker; if that worker dies too, its
    future raises ``WorkerDied``. Ctrl-C (or any exception from ``on_done``) cancels the queued runs
    and does not wait for the running ones.
    """
    items = list(items)
    ctx = multiprocessing.get_context(start_method)
    lost = _shared_pool(fn, items, max(1, int(jobs)), on_done, ctx)
    if lost:
        log.warning("a worker process died; running the %d run(s) it took down again, each in its own "
                    "process", len(lost))
        _isolated(fn, lost, max(1, int(jobs)), on_done, ctx)


def _shared_pool(fn, items, jobs, on_done, ctx) -> list:
    """One pool for every item; returns the items lost to a broken pool (not reported)."""
    lost = []
    pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(items)) or 1, mp_context=ctx)
    try:
        futures = {pool.submit(fn, item): item for item in items}
        for fut in cf.as_completed(futures):
            if isinstance(fut.exception(), BrokenProcessPool):
                lost.append(futures[fut])
            else:
                on_done(futures[fut], fut)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    order = {id(item): i for i, item in enumerate(items)}
    return sorted(lost, key=lambda item: order[id(item)])


def _isolated(fn, items, jobs, on_done, ctx) -> None:
    """Each item in its own one-worker pool, ``jobs`` at a time."""
    queue = list(items)
    running = {}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                item = queue.pop(0)
                pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx)
                running[pool.submit(fn, item)] = (item, pool)
            done, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                item, pool = running.pop(fut)
                exc = fut.exception()
                pool.shutdown(wait=not isinstance(exc, BrokenProcessPool))
                if isinstance(exc, BrokenProcessPool):
                    fut = _finished(WorkerDied(
                        "its worker process died while running it alone (killed, os._exit, out of "
                        "memory or a crash)"))
                on_done(item, fut)
    except BaseException:
        for _, pool in running.values():
            pool.shutdown(wait=False, cancel_futures=True)
        raise
