"""Side-by-side throughput benchmark: our XCSF vs PyPI's ``xcsf`` (C, 1.5.x).

Run with the project venv (the peer venv comes from ``benchmarks/setup_peer.sh``)::

    .venv/bin/python benchmarks/throughput.py [--iterations 100000]
        [--n-max 6400 1600] [--problems sin2 sin3 lin5] [--seeds 1]

Every configuration runs in its own subprocess, one at a time, single
threaded (``OMP_NUM_THREADS=1``): the peer as ``benchmarks/.peer-venv/bin/python
benchmarks/peer_xcsf.py`` and ours as ``<this python> benchmarks/ours_xcsf.py``.
Both generate the same data from the seed (``problems.make_data``).  The
table is printed at the end and the rows are written to
``benchmarks/results/throughput.json`` (rewritten after every run).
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

from _common import render_table, shown, write_json

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PEER_PY = os.path.join(HERE, ".peer-venv", "bin", "python")
PEER_SCRIPT = os.path.join(HERE, "peer_xcsf.py")
OURS_SCRIPT = os.path.join(HERE, "ours_xcsf.py")
DEFAULT_OUT = os.path.join(HERE, "results", "throughput.json")
PROBLEMS = ("sin2", "sin3", "lin5")

_SINGLE_THREAD = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}


def _env(peer: bool) -> dict:
    env = dict(os.environ)
    env.update(_SINGLE_THREAD)
    if peer:
        # never let our package shadow PyPI's ``xcsf`` in the peer process
        env.pop("PYTHONPATH", None)
    return env


def run_one(impl: str, problem: str, n_max: int, iterations: int, seed: int,
            timeout: float | None, extra: list[str]) -> dict:
    """Run one configuration in a subprocess and return its JSON row
    (or an error row with ``"error"`` set)."""
    peer = impl == "peer"
    cmd = [PEER_PY if peer else sys.executable, PEER_SCRIPT if peer else OURS_SCRIPT,
           "--problem", problem, "--n-max", str(n_max),
           "--iterations", str(iterations), "--seed", str(seed), *extra]
    base = {"impl": impl, "problem": problem, "n_max": n_max,
            "iterations": iterations, "seed": seed}
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        cp = subprocess.run(cmd, cwd=ROOT, env=_env(peer), capture_output=True,
                            text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {**base, "error": f"timed out after {timeout:g} s"}
    wall = time.perf_counter() - t0
    rows = []
    for line in cp.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                pass
    if cp.returncode != 0 or not rows:
        tail = (cp.stderr.strip() or cp.stdout.strip()).splitlines()[-1:] or ["no output"]
        return {**base, "error": f"exit {cp.returncode}: {tail[0][:300]}"}
    row = rows[-1]
    row["side"] = impl
    row["process_seconds"] = round(wall, 3)
    # 1-min load average before the run: > ~1 on this 2-core box means the
    # wall-clock rates were shared with other work (compare iters_per_cpu_sec)
    row["loadavg_before"] = round(load_before, 2)
    return row


def _mean(vals):
    vals = [v for v in vals if v is not None]
    return sum(vals) / len(vals) if vals else None


def _fmt(v, kind):
    if v is None:
        return "-"
    if kind == "rate":
        return f"{v:,.0f}"
    if kind == "err":
        return f"{v:.4g}"
    if kind == "int":
        return f"{v:,.0f}"
    if kind == "ratio":
        return f"{v:.2f}x"
    return str(v)


def summarize(rows: list[dict]) -> list[dict]:
    """Mean over seeds per (problem, N, side), with ours/peer ratios."""
    groups: dict[tuple, list[dict]] = {}
    order = []
    for r in rows:
        key = (r["problem"], r["n_max"], r.get("side", r["impl"]))
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append(r)
    out = []
    for key in order:
        g = [r for r in groups[key] if "error" not in r]
        errs = [r["error"] for r in groups[key] if "error" in r]
        out.append({
            "problem": key[0], "n_max": key[1], "side": key[2],
            "impl": (g[0]["impl"] if g else key[2]),
            "runs": len(g),
            "iters_per_sec": _mean([r["iters_per_sec"] for r in g]),
            "iters_per_cpu_sec": _mean([r.get("iters_per_cpu_sec") for r in g]),
            "test_mae": _mean([r["test_mae"] for r in g]),
            "predict_per_sec": _mean([r["predict_per_sec"] for r in g]),
            "macro_size": _mean([r.get("macro_size") for r in g]),
            "error": errs[0] if errs and not g else None,
        })
    by = {(s["problem"], s["n_max"], s["side"]): s for s in out}
    for s in out:
        p = by.get((s["problem"], s["n_max"], "peer"))
        o = by.get((s["problem"], s["n_max"], "ours"))
        s["speed_ratio"] = s["cpu_speed_ratio"] = s["mae_ratio"] = s["predict_ratio"] = None
        if s["side"] == "ours" and p and o and p["iters_per_sec"] and o["iters_per_sec"]:
            s["speed_ratio"] = o["iters_per_sec"] / p["iters_per_sec"]
            if p["iters_per_cpu_sec"] and o["iters_per_cpu_sec"]:
                s["cpu_speed_ratio"] = o["iters_per_cpu_sec"] / p["iters_per_cpu_sec"]
            if p["test_mae"] and o["test_mae"] is not None:
                s["mae_ratio"] = o["test_mae"] / p["test_mae"]
            if p["predict_per_sec"] and o["predict_per_sec"]:
                s["predict_ratio"] = o["predict_per_sec"] / p["predict_per_sec"]
    return out


def table(summary: list[dict]) -> str:
    head = ["problem", "N", "impl", "it/s", "it/cpu-s", "test MAE", "predict/s", "macro",
            "it/s ours/peer", "it/cpu-s ours/peer", "MAE ours/peer", "pred/s ours/peer"]
    lines = [head]
    for s in summary:
        impl = s["impl"] if s["runs"] else f"{s['side']} (FAILED)"
        lines.append([s["problem"], str(s["n_max"]), impl,
                      _fmt(s["iters_per_sec"], "rate"), _fmt(s["iters_per_cpu_sec"], "rate"),
                      _fmt(s["test_mae"], "err"),
                      _fmt(s["predict_per_sec"], "rate"), _fmt(s["macro_size"], "int"),
                      _fmt(s.get("speed_ratio"), "ratio"), _fmt(s.get("cpu_speed_ratio"), "ratio"),
                      _fmt(s.get("mae_ratio"), "ratio"),
                      _fmt(s.get("predict_ratio"), "ratio")])
    out = [render_table(lines, left=3)]
    for s in summary:
        if not s["runs"]:
            out.append(f"FAILED {s['side']} {s['problem']} N={s['n_max']}: {s['error']}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=100_000)
    ap.add_argument("--n-max", type=int, nargs="+", default=[6400, 1600])
    ap.add_argument("--problems", nargs="+", choices=PROBLEMS, default=list(PROBLEMS))
    ap.add_argument("--seeds", type=int, default=1, help="number of seeds (0 .. k-1)")
    ap.add_argument("--impl", choices=["both", "peer", "ours"], default="both",
                    help="which side(s) to run")
    ap.add_argument("--timeout", type=float, default=3600.0,
                    help="seconds per subprocess")
    ap.add_argument("--peer-args", default="",
                    help="extra arguments for peer_xcsf.py, e.g. '--mutation fixed'")
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args(argv)

    sides = ["peer", "ours"] if a.impl == "both" else [a.impl]
    if "peer" in sides and not os.access(PEER_PY, os.X_OK):
        print("peer venv missing (benchmarks/.peer-venv): run benchmarks/setup_peer.sh",
              file=sys.stderr)
        return 2

    meta = {
        "started": _dt.datetime.now().isoformat(timespec="seconds"),
        "argv": sys.argv[1:] if argv is None else list(argv),
        "iterations": a.iterations,
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python_ours": sys.version.split()[0],
        "env": _SINGLE_THREAD,
        "protocol": ("each of `iterations` fresh U[0,1]^n samples presented once, in order; "
                     "train_seconds = perf_counter around fit only; test MAE over 10,000 "
                     "fresh samples, all outputs"),
    }
    peer_extra = a.peer_args.split()
    rows: list[dict] = []
    n_runs = len(a.problems) * len(a.n_max) * a.seeds * len(sides)
    k = 0
    for problem in a.problems:
        for n_max in a.n_max:
            for seed in range(a.seeds):
                for side in sides:
                    k += 1
                    print(f"[{k}/{n_runs}] {side:4s} {problem} N={n_max} "
                          f"iterations={a.iterations} seed={seed} ...", end=" ",
                          file=sys.stderr, flush=True)
                    row = run_one(side, problem, n_max, a.iterations, seed, a.timeout,
                                  peer_extra if side == "peer" else [])
                    rows.append(row)
                    if "error" in row:
                        print(f"FAILED ({row['error']})", file=sys.stderr, flush=True)
                    else:
                        print(f"{row['iters_per_sec']:,.0f} it/s, MAE {row['test_mae']:.4g}",
                              file=sys.stderr, flush=True)
                    write_json(a.out, {"meta": meta, "rows": rows, "summary": summarize(rows)})

    print(table(summarize(rows)))
    print(f"\nrows written to {shown(a.out)}")
    return 1 if any("error" in r for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
