"""One estimator, one thread at a time: the lock that ``XCSF``'s methods take.

A fitted model's population, counters and work buffers are shared by every call: two threads
learning at once, or one predicting while another learns, would mix half-updated arrays (counts
beyond ``n_max``, misleading FloatingPointErrors, a saved file that does not load). So every method
that reads or writes them takes the model's lock: readers (``predict``, the match sets, ``save``)
wait for another thread's call to end (calls are serialised); learners (``fit``, ``partial_fit``)
raise ``ModelInUseError`` instead, since two threads training one model is a mistake no order of
the calls could make right. The lock is reentrant, so a ``fit`` callback may use its model. It is
not pickled or copied (``clone``, ``pickle`` and ``copy`` give a new model its own).
"""
from __future__ import annotations

import threading

__all__ = ["ModelInUseError", "Held", "acquire"]


class ModelInUseError(RuntimeError):
    """``fit``/``partial_fit`` called on a model that another thread is using: one estimator learns
    in one thread at a time (``sklearn.base.clone`` gives each thread its own)."""


class Held:
    """A lock already taken, released when the ``with`` block ends."""
    __slots__ = ("lock",)

    def __init__(self, lock):
        self.lock = lock

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.lock.release()
        return False


def acquire(model, what: str, wait: bool) -> threading.RLock:
    """Takes ``model``'s lock (created on first use, stored as ``model._lock``) and returns it;
    with ``wait=False`` raises ``ModelInUseError`` naming ``what`` if another thread holds it."""
    lock = model.__dict__.get("_lock")
    if lock is None:
        lock = model.__dict__.setdefault("_lock", threading.RLock())  # atomic under the GIL
    if lock.acquire(blocking=False):
        return lock
    if not wait:
        raise ModelInUseError(
            f"XCSF.{what} called while another thread is using this model; one estimator learns "
            "in one thread at a time (give each thread its own: sklearn.base.clone(model))")
    lock.acquire()
    return lock
