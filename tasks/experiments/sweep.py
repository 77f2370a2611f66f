"""The one sweep runner of the experiments: runs that resume, on a pool that survives a worker dying.

``run_sweep(items, run, out_dir, file_name, load_done)`` runs ``run(item)`` for every item whose
result file ``out_dir/file_name(item)`` is not there yet (``load_done(item, path)`` says whether a
file holds a finished run of that item), writes each result the moment it ends (atomically), and
returns all results in order: an interrupted sweep keeps what it finished and a rerun computes only
the rest. Backends: ``'process'`` (the pool below), ``'serial'`` (in this process) and ``'dask'`` (a
``distributed`` scheduler, or a ``LocalCluster``). A run that fails does not stop the others; once
all have ended a RuntimeError lists the failures.

The pool.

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
import os
import warnings
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Callable, Iterable, Optional

import numpy as np

from xcsf._files import write_json

log = logging.getLogger(__name__)

__all__ = ["BACKENDS", "WorkerDied", "run_in_processes", "run_sweep", "curve_stats"]

BACKENDS = ("process", "serial", "dask")


class WorkerDied(RuntimeError):
    """The worker process running this run died (killed, ``os._exit``, out of memory, crash)."""


def _finished(exc: BaseException) -> cf.Future:
    fut = cf.Future()
    fut.set_exception(exc)
    return fut


def _worker_logging() -> None:
    """A worker prints its warnings in its command's format (``tasks.logs.log_as``)."""
    from tasks.logs import log_as

    log_as()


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
    pool = cf.ProcessPoolExecutor(max_workers=min(jobs, len(items)) or 1, mp_context=ctx, initializer=_worker_logging)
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
                pool = cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_worker_logging)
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


# --------------------------------------------------------------------------------------------------
# backends: each calls on_done(item, future) as each run ends


def _backend_process(run, todo, jobs, on_done, address, cluster_kwargs):
    # spawn, not fork: the caller may hold threads (a Dask client, tqdm's monitor) and numba's
    # compiled functions load from their cache in each worker anyway. Interrupted: the queued runs
    # are dropped and the running ones not waited for.
    run_in_processes(run, todo, jobs, on_done, start_method="spawn")


def _backend_serial(run, todo, jobs, on_done, address, cluster_kwargs):
    for item in todo:
        fut = cf.Future()
        try:
            fut.set_result(run(item))
        except Exception as exc:   # noqa: BLE001 - handed to on_done like the other backends
            fut.set_exception(exc)
        on_done(item, fut)


def _backend_dask(run, todo, jobs, on_done, address, cluster_kwargs):
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ImportError("backend='dask' needs dask's distributed scheduler: "
                          "pip install 'dask[distributed]'") from None
    cluster = None
    own_client = True
    if isinstance(address, Client):
        client, own_client = address, False
    elif address is None:
        kw = {"n_workers": jobs, "threads_per_worker": 1, "processes": True, "dashboard_address": None}
        kw.update(cluster_kwargs or {})
        cluster = LocalCluster(**kw)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        futures = {client.submit(run, item, pure=False): item for item in todo}
        for fut in as_completed(list(futures)):
            on_done(futures[fut], fut)
            fut.release()
    finally:
        if own_client:
            client.close()
        if cluster is not None:
            cluster.close()


_BACKENDS = {"process": _backend_process, "serial": _backend_serial, "dask": _backend_dask}


def run_sweep(items: Iterable, run: Callable[[Any], dict], out_dir, file_name: Callable[[Any], str],
              load_done: Callable[[Any, Path], Optional[dict]], backend: str = "process",
              jobs: Optional[int] = None, address=None, cluster_kwargs: Optional[dict] = None,
              progress: bool = True, desc: str = "runs",
              postfix: Optional[Callable[[dict], dict]] = None) -> tuple[list, dict]:
    """Runs every item not finished yet in ``out_dir``; returns (results in item order, stats).

    ``run``: a picklable top-level function (it runs in worker processes). ``jobs``: workers
    (default ``os.cpu_count()``). ``address``: for 'dask', a scheduler address or a
    ``distributed.Client`` (None: a ``LocalCluster`` of ``jobs`` single-threaded workers, with
    ``cluster_kwargs``). ``postfix(result)``: what the progress bar shows after each run. ``stats``:
    {"computed": [file names], "skipped": [file names]}.
    """
    items = list(items)
    if backend not in BACKENDS:
        raise ValueError(f"backend={backend!r} is invalid: choose one of {BACKENDS}")
    if jobs is not None and (not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1):
        raise ValueError(f"jobs={jobs!r} is invalid: must be an integer >= 1")
    names = [file_name(item) for item in items]
    if len(set(names)) != len(names):
        raise ValueError("the sweep lists the same run more than once")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1

    results = {}
    for item, name in zip(items, names):
        done = load_done(item, out_dir / name)
        if done is not None:
            results[name] = done
    skipped = list(results)
    if skipped:
        log.info("%d of %d runs already in %s: skipped", len(skipped), len(items), out_dir)
    todo = [item for item, name in zip(items, names) if name not in results]
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(items), initial=len(skipped), unit="run", desc=desc)
    failures, computed = {}, []

    def on_done(item, fut):
        name = file_name(item)
        try:
            result = fut.result()
        except Exception as exc:   # noqa: BLE001 - reported after the sweep
            log.error("run %s failed: %s", name, exc)
            failures[name] = f"{type(exc).__name__}: {exc}"
        else:
            write_json(out_dir / name, result, compact=True)
            results[name] = load_done(item, out_dir / name)  # as a resumed sweep sees it
            computed.append(name)
            if bar is not None and postfix is not None:
                bar.set_postfix(**postfix(result), refresh=False)
        if bar is not None:
            bar.update(1)

    try:
        if todo:
            _BACKENDS[backend](run, todo, min(jobs, len(todo)), on_done, address, cluster_kwargs)
    finally:
        if bar is not None:
            bar.close()
    if failures:
        lines = "; ".join(f"{k}: {v}" for k, v in sorted(failures.items()))
        raise RuntimeError(f"{len(failures)} of {len(items)} runs failed (the {len(results)} finished ones are "
                           f"in {out_dir}: rerun to resume): {lines}")
    missing = [n for n in names if results.get(n) is None]
    if missing:
        raise RuntimeError(f"run file(s) {', '.join(missing)} in {out_dir} unreadable right after the run")
    return [results[n] for n in names], {"computed": computed, "skipped": skipped}


def curve_stats(rows) -> dict:
    """Mean, standard deviation and count over runs (axis 0) of equal-length curves, ignoring None
    and NaN entries (a column where no run has a value gets None): {"mean", "std", "n"}. With no
    missing entries the mean and std are numpy's ``mean``/``std`` to the last bit."""
    a = np.array([[np.nan if v is None else float(v) for v in r] for r in rows], dtype=float)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: no run succeeded there
        mean = np.nanmean(a, axis=0)
        std = np.nanstd(a, axis=0)
    count = np.sum(np.isfinite(a), axis=0)
    nan_to_none = lambda x: [None if not np.isfinite(v) else float(v) for v in x]  # noqa: E731
    return {"mean": nan_to_none(mean), "std": nan_to_none(std), "n": count.astype(int).tolist()}
