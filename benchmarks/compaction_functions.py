"""Compaction on functions the paper did not use: is the chosen kind tuned to f1-f3?

Three 2-D benchmarks of the XCSF literature (``problems.LITERATURE``: sine-in-sine, crossed ridge,
radial sine; formulas and sources in ``problems.py``), each learned by three systems at the same N:

* ``ours-classic``: ``XCSF(compaction_iteration=C, compaction=KIND).fit(u, y)``, conditions and
  predictions on u (the prediction on u - centre);
* ``ours-separated``: the same with ``context=u``: conditions match u, the prediction is linear
  in u itself (separated inputs with context = prediction input);
* ``peer``: PyPI ``xcsf`` 1.5 with its ``COMPACTION`` switched on at C (``peer_compaction.py``
  says what that does: for these conditions, nothing).

Run with the project venv (the peer venv comes from ``benchmarks/setup_peer.sh``)::

    .venv/bin/python benchmarks/compaction_functions.py [--iterations 200000 --compaction-iteration 150000]
        [--n-max 6400] [--seeds 1] [--functions sine_in_sine crossed_ridge radial_sine]
        [--compaction matching] [--systems ours-classic ours-separated peer]

``--compaction KIND`` and ``--compaction-iteration C`` are ``XCSF``'s ``compaction`` and
``compaction_iteration`` (the old ``--kind`` is refused naming ``--compaction``; a number after
``--compaction``, its old meaning, is refused naming ``--compaction-iteration``). The records keep
the names of their first runs: ``compaction`` is C there and ``kind`` the compaction kind.

Protocol (``problems.make_data``, as ``throughput.py``): the training samples u ~ U[0, 1]^2 are
each presented once (ours: ``fit`` on the first C rows, which takes them in a random permutation,
then ``partial_fit`` on the rest, in order; the peer: in order); the same seed gives both sides
the same data. Every run is a subprocess of its own, one at a time, single threaded. Recorded
just before the switch (after C iterations) and at the end: the mean absolute error on the fixed
10,000 test inputs, the macro- and micro-population, and the share of test inputs that no
condition contains (ours: ``match_counts == 0``; the peer: ``predict`` returns its ``cover``).
The paper's protocol is T = 500,000 with compaction from 400,000; the default here is
T = 200,000 from 150,000, to fit the CPU budget of a shared 2-core machine.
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

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
if ROOT not in sys.path:
    sys.path.insert(1, ROOT)

import numpy as np
import problems
from _common import renamed_option
from throughput import PEER_PY, _env  # single-thread env, PYTHONPATH dropped for the peer

from tasks.cli._args import _compaction_kind  # the commands' type: a kind; a number refused naming the iteration

PEER_SCRIPT = os.path.join(HERE, "peer_compaction.py")
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "compaction_functions.json")
SYSTEMS = ("ours-classic", "ours-separated", "peer")
EPS0 = 0.01


def _ours_state(model, x_te, y_te, separated: bool) -> dict:
    ctx = {"context": x_te} if separated else {}
    pred = np.asarray(model.predict(x_te, **ctx), dtype=float)
    return {"test_mae": problems.mean_abs_error(pred, y_te), "macro": int(model.n_macro_),
            "micro": int(model.n_micro_),
            "unmatched": float(np.mean(model.match_counts(x_te) == 0)),
            "iterations": int(model.n_iter_), "compacting": bool(model.compacting_)}


def run_ours(function: str, separated: bool, n_max: int, iterations: int, compaction_iteration: int,
             seed: int, compaction: str, return_model: bool = False):
    """One run of our XCSF, compacting the ``compaction`` way from ``compaction_iteration``: the
    record (and the model when ``return_model``)."""
    from xcsf import XCSF
    x_tr, y_tr, x_te, y_te = problems.make_data(function, iterations, seed)
    model = XCSF(n_max=n_max, eps0=EPS0, compaction_iteration=compaction_iteration, compaction=compaction,
                 random_state=seed)
    ctx = (lambda rows: {"context": x_tr[rows]}) if separated else (lambda rows: {})
    head, tail = slice(0, compaction_iteration), slice(compaction_iteration, iterations)
    c0 = time.process_time()
    model.fit(x_tr[head], y_tr[head], n_iter=compaction_iteration, **ctx(head))
    at_switch = _ours_state(model, x_te, y_te, separated)
    model.partial_fit(x_tr[tail], y_tr[tail], **ctx(tail))
    final = _ours_state(model, x_te, y_te, separated)
    record = {"system": "ours-separated" if separated else "ours-classic", "function": function,
              "n_max": n_max, "iterations": iterations, "compaction": compaction_iteration, "seed": seed,
              "kind": compaction, "at_switch": at_switch, "final": final,
              "cpu_seconds": round(time.process_time() - c0, 2)}
    return (record, model) if return_model else record


def _command(system: str, function: str, a, seed: int) -> list:
    common = ["--n-max", str(a.n_max), "--iterations", str(a.iterations),
              "--compaction-iteration", str(a.compaction_iteration), "--seed", str(seed)]
    if system == "peer":
        return [PEER_PY, PEER_SCRIPT, "--problem", function, *common]
    return [sys.executable, os.path.abspath(__file__), "--worker", system, "--functions", function,
            "--compaction", a.compaction, *common]


def run_one(system: str, function: str, a, seed: int) -> dict:
    """One run in a subprocess: its JSON record, or an error record."""
    base = {"system": system, "function": function, "n_max": a.n_max, "iterations": a.iterations,
            "compaction": a.compaction_iteration, "seed": seed}
    t0 = time.perf_counter()
    try:
        cp = subprocess.run(_command(system, function, a, seed), cwd=ROOT, env=_env(system == "peer"),
                            capture_output=True, text=True, timeout=a.timeout)
    except subprocess.TimeoutExpired:
        return {**base, "error": f"timed out after {a.timeout:g} s"}
    lines = [ln for ln in cp.stdout.splitlines() if ln.startswith("{")]
    if cp.returncode != 0 or not lines:
        tail = (cp.stderr.strip() or cp.stdout.strip()).splitlines()[-1:] or ["no output"]
        return {**base, "error": f"exit {cp.returncode}: {tail[0][:300]}"}
    row = json.loads(lines[-1])
    row.setdefault("function", row.pop("problem", function))
    row["process_seconds"] = round(time.perf_counter() - t0, 2)
    return row


_SAME_RUN = ("iterations", "compaction", "n_max", "kind", "eps0", "n_test")


def _earlier_rows(path: str, meta: dict) -> dict:
    """The finished runs of an earlier ``--out`` file with the same settings, by (system,
    function, seed): runs are deterministic in their seed, so a rerun with more seeds reuses them."""
    try:
        with open(path) as fh:
            old = json.load(fh)
    except (OSError, ValueError):
        return {}
    if any(old.get("meta", {}).get(k) != meta[k] for k in _SAME_RUN):
        return {}
    return {(r["system"], r["function"], r["seed"]): r for r in old.get("rows", []) if "error" not in r}


def summarize(rows: list, n_max: int) -> list:
    """Mean over seeds per (function, system): ``compaction_compare.summary_row``, plus the share
    of test inputs uncovered at the switch."""
    from tasks.experiments.compaction_compare import summary_row
    groups: dict = {}
    for r in rows:
        if "error" not in r:
            groups.setdefault((r["function"], r["system"]), []).append(r)
    out = []
    for (function, system), g in groups.items():
        at = lambda when, key: [r[when][key] for r in g]  # noqa: E731
        row = summary_row(function, f"{system} ({g[0]['kind']})", n_max,
                          before=at("at_switch", "test_mae"), after=at("final", "test_mae"),
                          macro_before=at("at_switch", "macro"), macro_after=at("final", "macro"),
                          unmatched=at("final", "unmatched"))
        out.append({**row, "unmatched_switch": float(np.mean(at("at_switch", "unmatched")))})
    return out


def table(summary: list) -> str:
    from tasks.experiments.compaction_compare import format_table
    return format_table(summary)


def _check_args(ap, a) -> None:
    unknown = [f for f in a.functions if f not in problems.PROBLEMS]
    if unknown:
        ap.error(f"unknown function(s) {', '.join(unknown)}; choose from {', '.join(problems.LITERATURE)}")
    if a.iterations < 2 or a.n_max < 1 or a.seeds < 1:
        ap.error("--iterations must be >= 2, --n-max and --seeds >= 1")
    if not 0 < a.compaction_iteration < a.iterations:
        ap.error(f"--compaction-iteration {a.compaction_iteration} must lie in 1 .. --iterations - 1 = "
                 f"{a.iterations - 1}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=200_000)
    ap.add_argument("--compaction-iteration", type=int, default=150_000, metavar="C",
                    help="iteration C of the switch (XCSF's compaction_iteration)")
    ap.add_argument("--n-max", type=int, default=6400)
    ap.add_argument("--seeds", type=int, default=1, help="number of seeds (0 .. k-1)")
    ap.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)  # worker only
    ap.add_argument("--functions", nargs="+", default=list(problems.LITERATURE))
    ap.add_argument("--compaction", type=_compaction_kind, default="matching", metavar="KIND",
                    help="our compaction kind (XCSF's compaction: COMPACTION_KINDS)")
    renamed_option(ap, "--kind", "--compaction")
    ap.add_argument("--systems", nargs="+", choices=SYSTEMS, default=list(SYSTEMS))
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per run")
    ap.add_argument("--out", default=DEFAULT_OUT, help="JSON file (and the table beside it as .md)")
    ap.add_argument("--fresh", action="store_true",
                    help="rerun everything (default: reuse the runs of --out with the same settings)")
    ap.add_argument("--worker", choices=SYSTEMS[:2], help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    _check_args(ap, a)
    if a.worker:  # one of our runs, in this process: one JSON line
        print(json.dumps(run_ours(a.functions[0], a.worker == "ours-separated", a.n_max,
                                  a.iterations, a.compaction_iteration, a.seed, a.compaction)), flush=True)
        return 0
    if "peer" in a.systems and not os.access(PEER_PY, os.X_OK):
        print("peer venv missing (benchmarks/.peer-venv): run benchmarks/setup_peer.sh, "
              "or leave peer out of --systems", file=sys.stderr)
        return 2

    from xcsf._files import write_json
    meta = {"started": _dt.datetime.now().isoformat(timespec="seconds"),
            "argv": sys.argv[1:] if argv is None else list(argv),
            "iterations": a.iterations, "compaction": a.compaction_iteration, "n_max": a.n_max,
            "kind": a.compaction, "eps0": EPS0, "n_test": problems.N_TEST,
            "platform": platform.platform(), "cpu_count": os.cpu_count()}
    earlier = {} if a.fresh else _earlier_rows(a.out, meta)
    rows: list = []
    runs = [(f, s, sy) for s in range(a.seeds) for f in a.functions for sy in a.systems]
    for k, (function, seed, system) in enumerate(runs, 1):
        print(f"[{k}/{len(runs)}] {system} {function} seed={seed} ...", end=" ", file=sys.stderr, flush=True)
        row = earlier.get((system, function, seed))
        if row is not None:
            print("(from --out)", end=" ", file=sys.stderr)
        else:
            row = run_one(system, function, a, seed)
        rows.append(row)
        if "error" in row:
            print(f"FAILED ({row['error']})", file=sys.stderr, flush=True)
        else:
            print(f"MAE {row['at_switch']['test_mae']:.4g} -> {row['final']['test_mae']:.4g}, macro "
                  f"{row['at_switch']['macro']} -> {row['final']['macro']} ({row['process_seconds']:.0f} s)",
                  file=sys.stderr, flush=True)
        summary = summarize(rows, a.n_max)
        write_json(a.out, {"meta": meta, "rows": rows, "summary": summary}, indent=1, make_folder=True)
    text = table(summary)
    md = os.path.splitext(a.out)[0] + ".md"
    with open(md + ".tmp", "w") as fh:
        fh.write(f"N = {a.n_max}, {a.iterations} iterations, compaction from {a.compaction_iteration}, "
                 f"our kind {a.compaction!r}, seeds 0..{a.seeds - 1}; unmatched: share of the test inputs "
                 "that no condition contains, at the end\n\n" + text + "\n")
    os.replace(md + ".tmp", md)
    print(text)
    for r in rows:
        if "error" in r:
            print(f"FAILED {r['system']} {r['function']} seed={r['seed']}: {r['error']}")
    return 1 if any("error" in r for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
