"""What the reliability tests share: running the child processes of ``_ckpt_child.py`` (and
killing them), comparing two models bit for bit, and a command's one-line refusal."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tests import _ckpt_child as child
from xcsf import XCSF
from xcsf.population import Population

ROOT = Path(__file__).resolve().parents[1]
CHILD = Path(child.__file__).resolve()
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "disable"}
SIGKILLED = -signal.SIGKILL


def assert_same_model(a: XCSF, b: XCSF, errors: bool = True) -> None:
    """Bit for bit: every population array, the counters, the normalisation, the generator state."""
    for f in Population._fields:
        np.testing.assert_array_equal(getattr(a.population_, f), getattr(b.population_, f), err_msg=f)
        assert getattr(a.population_, f).dtype == getattr(b.population_, f).dtype
    assert a.n_iter_ == b.n_iter_
    np.testing.assert_array_equal(a.condition_low_, b.condition_low_)
    np.testing.assert_array_equal(a.condition_scale_, b.condition_scale_)
    assert a.rng_.bit_generator.state == b.rng_.bit_generator.state
    pa, pb = a.get_params(), b.get_params()
    for params in (pa, pb):    # a Generator seed is not stored (its state is)
        if isinstance(params["random_state"], np.random.Generator):
            params["random_state"] = None
    assert pa == pb
    if errors:
        np.testing.assert_array_equal(a.train_errors_, b.train_errors_)


def run_child(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(CHILD), *map(str, args)], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


def start_child(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(CHILD), *map(str, args)], cwd=ROOT, env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait_for(predicate, proc, timeout=120.0, what="condition"):
    t0 = time.monotonic()
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"child ended (rc {proc.returncode}) before {what}: {proc.stderr.read()!r}")
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def kill(proc) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == SIGKILLED, proc.returncode


def cli_refusal(capsys, argv, *fragments, command=None, prog="xcsf-arm", within_s: float = 20.0) -> str:
    """Runs ``command(argv)`` (default ``xcsf-arm``'s ``main``) and checks its refusal: exit status 2,
    one line ``<prog>: error: ...`` on stderr holding every fragment, within ``within_s`` seconds (so
    before the work of commands given work for days); returns the line."""
    if command is None:
        from tasks.cli.main import main as command
    t0 = time.perf_counter()
    rc = command(argv)
    out, err = capsys.readouterr()
    assert rc == 2, (argv, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    assert time.perf_counter() - t0 < within_s  # refused before the work
    return lines[0]
