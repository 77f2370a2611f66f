"""How the cost of one learning iteration grows with the population size N and the condition dimension.

Run with the project venv, on a machine as quiet as you can find::

    nice -n 0 .venv/bin/python benchmarks/scaling.py [--window 30000] [--n-values 400 1600 6400 25600]
        [--dims 2 3 5 7] [--dims-n 1600] [--seed 0] [--out docs/benchmarks/scaling.json]

Classic XCSF (conditions and predictions see the same x ~ U[0, 1]^n), rotating hyperellipsoids, RLS,
y = sin(2 pi sum_i x_i), eps0 = 0.01, the estimator's defaults otherwise. Two sweeps:

- N in ``--n-values`` at n = 2;
- n in ``--dims`` at N = ``--dims-n`` (its first row repeats an N-sweep configuration: a check of
  the run-to-run noise).

Each configuration streams fresh samples through ``partial_fit`` in chunks of 1,000 (each sample
presented once), timing every chunk with ``perf_counter`` and ``process_time``, after an untimed
warm-up fit on a separate small model (numba's compile or cache load stays out of the timer). The
population starts empty and only reaches N micro-classifiers after a while (at N = 25,600 on sin2
after about 50k iterations), and until then iterations are cheaper; so a fixed iteration count would
compare half-empty populations. The table therefore gives the **steady-state** rate: ``--window``
(30,000) iterations timed from the first chunk after which the population holds N (``full at``),
plus the mean rate of the growth phase before it. The mean match set size (over 1,000 fresh inputs,
after training) is printed too: the RLS updates and the GA work on the match set, so they grow with
it, not with N; matching grows with N.

The single-thread environment (``OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1``) is set before numpy and numba
are imported. Each row records the 1-minute load average before the run; on this 2-core machine wall
rates above a load of about 1 were shared with other work, so compare the CPU rates (``process_time``).
Writes the rows as JSON and, with matplotlib, a PNG (``--png``, default beside the JSON).
"""

from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import numpy as np
from _common import loadavg, machine_meta, render_table, shown, write_json

DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "scaling.json")
CHUNK = 1000


def make_data(n_dims: int, iterations: int, seed: int):
    rng = np.random.default_rng(seed)
    x = rng.random((iterations, n_dims))
    return x, np.sin(2.0 * np.pi * x.sum(axis=1))


def warm_up(seed: int) -> float:
    from xcsf import XCSF

    t0 = time.perf_counter()
    for n in (2, 3):  # one fit compiles (or loads) every kernel; two dims in case of specialisations
        x, y = make_data(n, 1000, seed)
        w = XCSF(n_max=100, eps0=0.01, random_state=seed).fit(x, y, n_iter=len(x))
        w.predict(x[:10])
    return time.perf_counter() - t0


def run_one(n_max: int, n_dims: int, window: int, seed: int, max_fill: int) -> dict:
    """Streams fresh samples in chunks of ``CHUNK`` through ``partial_fit`` until the population holds
    N micro-classifiers (the growth phase), then times ``window`` more iterations (the steady state)."""
    from xcsf import XCSF

    model = XCSF(n_max=n_max, eps0=0.01, random_state=seed)
    rng = np.random.default_rng(seed)
    load_before = os.getloadavg()[0]

    def stretch(n):
        x = rng.random((n, n_dims))
        y = np.sin(2.0 * np.pi * x.sum(axis=1))
        c0, t0 = time.process_time(), time.perf_counter()
        model.partial_fit(x, y)
        return time.perf_counter() - t0, time.process_time() - c0

    grow_wall = grow_cpu = 0.0
    filled = False
    while getattr(model, "n_iter_", 0) < max_fill:
        w, c = stretch(CHUNK)
        grow_wall += w
        grow_cpu += c
        if model.n_micro_ >= n_max:
            filled = True
            break
    fill_at = int(model.n_iter_)
    steady_wall = steady_cpu = 0.0
    for start in range(0, window, CHUNK):
        w, c = stretch(min(CHUNK, window - start))
        steady_wall += w
        steady_cpu += c

    probe = rng.random((1000, n_dims))
    match = float(np.mean([len(model.match_set(p)) for p in probe]))
    xt = rng.random((10_000, n_dims))
    mae = float(np.mean(np.abs(model.predict(xt) - np.sin(2.0 * np.pi * xt.sum(axis=1)))))
    return {
        "n_max": n_max, "n_dims": n_dims, "seed": seed,
        "population_full_at": fill_at if filled else None,
        "growth_iters_per_sec": fill_at / grow_wall, "growth_iters_per_cpu_sec": fill_at / max(grow_cpu, 1e-9),
        "window": window, "train_seconds": round(steady_wall, 4), "train_cpu_seconds": round(steady_cpu, 4),
        "iters_per_sec": window / steady_wall, "iters_per_cpu_sec": window / max(steady_cpu, 1e-9),
        "macro_size": model.n_macro_, "micro_size": model.n_micro_,
        "mean_match_set": round(match, 2), "test_mae": mae,
        "loadavg_before": round(load_before, 2), "loadavg_after": round(os.getloadavg()[0], 2),
    }


def _rate(r, cpu):
    """Steady-state rate (iterations per CPU or wall second)."""
    return r["iters_per_cpu_sec" if cpu else "iters_per_sec"]


def growth(rows: list[dict]) -> dict:
    """Least-squares slope b of log(CPU time per iteration) against log N (t ~ N^b), and the ratio of
    successive times per iteration (4x in N: linear growth would be 4.0)."""
    rows = sorted(rows, key=lambda r: r["n_max"])
    if len(rows) < 2:
        return {}
    ln = np.log([r["n_max"] for r in rows])
    lt = np.log([1.0 / _rate(r, cpu=True) for r in rows])
    slope = float(np.polyfit(ln, lt, 1)[0])
    ratios = [(_rate(a, True) / _rate(b, True)) for a, b in zip(rows, rows[1:])]
    n_ratios = [b["n_max"] / a["n_max"] for a, b in zip(rows, rows[1:])]
    last = float(np.log(ratios[-1]) / np.log(n_ratios[-1]))
    return {"slope_all": slope, "slope_last_pair": last, "time_ratios": ratios, "n_ratios": n_ratios}


def _fmt_rate(v):
    return "-" if v is None else f"{v:,.0f}"


def table(rows: list[dict]) -> str:
    head = ["sweep", "N", "dims", "full at", "growth it/cpu-s", "it/s", "it/cpu-s", "us/it (cpu)",
            "macro", "micro", "mean [M]", "test MAE", "load"]
    lines = [head]
    for r in rows:
        lines.append([r["sweep"], str(r["n_max"]), str(r["n_dims"]),
                      "never" if r["population_full_at"] is None else f"{r['population_full_at']:,}",
                      _fmt_rate(r["growth_iters_per_cpu_sec"]),
                      _fmt_rate(r["iters_per_sec"]), _fmt_rate(r["iters_per_cpu_sec"]),
                      f"{1e6 / _rate(r, True):.1f}", f"{r['macro_size']:,}", f"{r['micro_size']:,}",
                      f"{r['mean_match_set']:.1f}", f"{r['test_mae']:.4f}", f"{r['loadavg_before']:.2f}"])
    return render_table(lines, left=1)


def verdict(g: dict) -> str:
    if not g:
        return "growth in N: not enough N values"
    ratios = ", ".join(f"{r:.2f}x (N x{n:g})" for r, n in zip(g["time_ratios"], g["n_ratios"]))
    b, b_last = g["slope_all"], g["slope_last_pair"]
    if 0.8 <= b_last <= 1.2:
        word = "close to linear"
    elif b_last < 0.8:
        word = "sub-linear"
    else:
        word = "super-linear"
    return (f"growth in N (steady-state CPU time per iteration): t ~ N^{b:.2f} over all N, "
            f"N^{b_last:.2f} between the two largest; successive time ratios {ratios}: {word} "
            f"at large N (linear = 1.00)")


def plot(rows: list[dict], path: str) -> bool:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=90)
    ns = sorted((r for r in rows if r["sweep"] == "N"), key=lambda r: r["n_max"])
    if ns:
        n = np.array([r["n_max"] for r in ns], float)
        cpu = np.array([_rate(r, True) for r in ns])
        wall = np.array([_rate(r, False) for r in ns])
        a.loglog(n, cpu, "o-", label="it / CPU s")
        a.loglog(n, wall, "s--", alpha=0.7, label="it / wall s")
        a.loglog(n, cpu[0] * n[0] / n, ":", color="grey", label="~ 1/N (linear cost)")
        a.set_xlabel("N (micro-classifiers)")
        a.set_ylabel("iterations per second (steady state)")
        a.set_title(f"n = {ns[0]['n_dims']}, sin(2 pi sum x)")
        a.legend(fontsize=8)
        a.grid(True, which="both", alpha=0.3)
    ds = sorted((r for r in rows if r["sweep"] == "dims"), key=lambda r: r["n_dims"])
    if ds:
        d = [r["n_dims"] for r in ds]
        b.plot(d, [_rate(r, True) for r in ds], "o-", label="it / CPU s")
        b.plot(d, [_rate(r, False) for r in ds], "s--", alpha=0.7, label="it / wall s")
        b.set_xlabel("condition dimensions n")
        b.set_ylabel("iterations per second (steady state)")
        b.set_title(f"N = {ds[0]['n_max']}")
        b.set_ylim(bottom=0)
        b.set_xticks(d)
        b.legend(fontsize=8)
        b.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--window", type=int, default=30_000,
                    help="timed iterations once the population is full (steady state)")
    ap.add_argument("--max-fill", type=int, default=400_000,
                    help="give up waiting for a full population after this many iterations")
    ap.add_argument("--n-values", type=int, nargs="*", default=[400, 1600, 6400, 25600])
    ap.add_argument("--n-dims", type=int, default=2, help="condition dimension of the N sweep")
    ap.add_argument("--dims", type=int, nargs="*", default=[2, 3, 5, 7])
    ap.add_argument("--dims-n", type=int, default=1600, help="N of the dimension sweep")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--png", default=None, help="default: the JSON path with .png")
    a = ap.parse_args(argv)
    if a.window < CHUNK:
        ap.error(f"--window must be at least {CHUNK}")

    meta = machine_meta(sys.argv[1:] if argv is None else argv)
    meta["window"] = a.window
    meta["problem"] = "classic XCSF, y = sin(2 pi sum x), x ~ U[0,1]^n, eps0 = 0.01, rotating ellipsoids"
    meta["warmup_seconds"] = round(warm_up(a.seed), 3)
    configs = [("N", n, a.n_dims) for n in a.n_values] + [("dims", a.dims_n, d) for d in a.dims]
    rows = []
    for k, (sweep, n_max, n_dims) in enumerate(configs, 1):
        print(f"[{k}/{len(configs)}] N={n_max} dims={n_dims} ...", end=" ", file=sys.stderr, flush=True)
        row = {"sweep": sweep, **run_one(n_max, n_dims, a.window, a.seed, a.max_fill)}
        rows.append(row)
        print(f"{row['iters_per_cpu_sec']:,.0f} it/cpu-s (load {row['loadavg_before']:.2f})",
              file=sys.stderr, flush=True)
    g = growth([r for r in rows if r["sweep"] == "N"])
    meta["loadavg_end"] = loadavg()
    text = table(rows)
    note = verdict(g)
    write_json(a.out, {"meta": meta, "rows": rows, "growth_in_n": g, "verdict": note})
    png = a.png or os.path.splitext(a.out)[0] + ".png"
    print(text)
    print()
    print(note)
    print(f"load average (1, 5, 15 min): start {meta['loadavg_start']}, end {meta['loadavg_end']}")
    drawn = plot(rows, png)
    print(f"\nrows written to {shown(a.out)}" + (f", plot to {shown(png)}" if drawn else " (no matplotlib: no plot)"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
