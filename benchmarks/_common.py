"""What the benchmark scripts of this folder share: the aligned text table they print, what they
record of the machine and the run (load averages, the checkout's commit, the JSON file), and the
refusal of a renamed option.

It imports numpy only and nothing of the project, so that importing it compiles nothing and sets no
thread count, and the peer's scripts (``benchmarks/.peer-venv``) may import it too.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import time
from typing import Sequence

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

__all__ = ["render_table", "loadavg", "git_state", "machine_meta", "write_json", "shown", "renamed_option", "Timers"]


def render_table(rows: Sequence[Sequence[str]], left: int = 0) -> str:
    """``rows`` (the header first, then one list of cells per row) as aligned text: the first ``left``
    columns left-aligned, the others right-aligned, two spaces between columns, a dashed line under
    the header, no trailing spaces."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    out = []
    for j, row in enumerate(rows):
        out.append("  ".join(c.ljust(w) if i < left else c.rjust(w)
                             for i, (c, w) in enumerate(zip(row, widths))).rstrip())
        if j == 0:
            out.append("  ".join("-" * w for w in widths))
    return "\n".join(out)


def loadavg() -> list[float]:
    """The 1, 5 and 15-minute load averages, rounded."""
    return [round(v, 2) for v in os.getloadavg()]


def git_state() -> dict:
    """Commit and whether the working tree differs from it (``xcsf/``, ``control/``, ``tasks/``)."""
    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                                  timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""
    return {"commit": git("rev-parse", "--short", "HEAD"),
            "modified": git("status", "--porcelain", "--untracked-files=no", "xcsf", "control",
                            "tasks").splitlines()}


def machine_meta(argv) -> dict:
    """The machine, the software and the checkout a measurement ran on, and the load at its start."""
    return {
        "started": _dt.datetime.now().isoformat(timespec="seconds"),
        "argv": list(argv),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "git": git_state(),
        "loadavg_start": loadavg(),
    }


def write_json(path, data) -> None:
    """``data`` as indented JSON at ``path`` (its folder made), written beside it and renamed over it."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def shown(path) -> str:
    """``path`` relative to the checkout where it lies inside it, else absolute."""
    path = os.path.abspath(path)
    return os.path.relpath(path, ROOT) if path.startswith(ROOT + os.sep) else path


class _Renamed(argparse.Action):
    """An option that was renamed: using it ends with the parser's error naming the new spelling."""

    def __init__(self, option_strings, dest, new=None, **kwargs):
        self.new = new
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string} is now {self.new}")


def renamed_option(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """``old`` refused with a message naming ``new`` (as ``tasks.cli._args.renamed_option`` does for
    the project's commands; this one ends in argparse's usage error, exit status 2)."""
    parser.add_argument(old, action=_Renamed, new=new, dest=f"_renamed_{old.strip('-').replace('-', '_')}",
                        default=None)


class Timers:
    """Accumulating wall timers around functions and methods (of a module, a class or one object),
    installed by patching and removed on leaving the ``with`` block: ``total[part]`` seconds and
    ``calls[part]`` calls. A call made inside another timed call of the same part is not counted
    again (a controller's call inside its batch of calls, an inherited method wrapped on the base
    class and on the subclass); a name the owner does not have is left alone."""

    def __init__(self, parts):
        self.total = dict.fromkeys(parts, 0.0)
        self.calls = dict.fromkeys(parts, 0)
        self._depth = dict.fromkeys(parts, 0)
        self._undo = []

    def wrap(self, owner, name, part):
        original = getattr(owner, name, None)
        if original is None:
            return
        total, calls, depth, clock = self.total, self.calls, self._depth, time.perf_counter

        def timed(*args, **kw):
            if depth[part]:
                return original(*args, **kw)
            depth[part] += 1
            t0 = clock()
            try:
                return original(*args, **kw)
            finally:
                total[part] += clock() - t0
                calls[part] += 1
                depth[part] -= 1

        self.patch(owner, name, timed)

    def patch(self, owner, name, replacement):
        """``owner.name = replacement`` until the ``with`` block ends (what ``wrap`` installs; a
        counting stand-in of one's own)."""
        self._undo.append((owner, name, getattr(owner, name), name in vars(owner)))
        setattr(owner, name, replacement)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for owner, name, original, own in reversed(self._undo):
            if own:
                setattr(owner, name, original)
            else:  # it was the class's (or a base class's): the object's own stand-in goes
                delattr(owner, name)
        return False
