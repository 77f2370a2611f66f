"""One format for what a command prints besides its output: ``<prog>: WARNING: <what>``, for the
project's log messages and Python's warnings alike, in the command's process and in the worker
processes it starts (they find the command's name in ``PROG_ENV``)."""
from __future__ import annotations

import logging
import os
import warnings

__all__ = ["PROG_ENV", "log_as"]

#: The environment variable that carries a command's name to its worker processes (``log_as``).
PROG_ENV = "XCSF_ARM_PROG"


def log_as(prog: str | None = None, verbose: bool = False) -> None:
    """One format for every message a command prints besides its output: ``<prog>: WARNING: <what>``
    for the project's log messages and Python's warnings alike (a ``ConditionRangeWarning`` of XCSF
    included), in this process and in the worker processes it starts (they read ``PROG_ENV``)."""
    prog = prog or os.environ.get(PROG_ENV)
    if not prog:
        return
    os.environ[PROG_ENV] = prog
    root = logging.getLogger()
    for handler in list(root.handlers):  # the command owns its messages (dm_control's import adds a
        root.removeHandler(handler)      # handler of Python's default format, a second one)
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter(f"{prog}: %(levelname)s: %(message)s"))
    root.addHandler(handler)
    root.setLevel(logging.INFO if verbose else logging.WARNING)
    warnings.formatwarning = lambda message, category, *args, **kwargs: f"{category.__name__}: {message}"
    logging.captureWarnings(False)  # a second call in one process (tests) installs it afresh
    logging.captureWarnings(True)
