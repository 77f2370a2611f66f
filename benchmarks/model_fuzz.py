"""The model-file fuzz at a larger size, and (with ``--before``) the same edits on another checkout.

Run with the project venv::

    .venv/bin/python benchmarks/model_fuzz.py [--edits 20000] [--seed 2026] [--before PATH]
        [--out docs/benchmarks/model_fuzz.json]

``tests/xcsf/_model_fuzz.py`` makes the edits (one random field of a small saved model or
checkpoint set to a hostile value, or a consistent pair of fields, the digest recomputed each
time) and uses what loads; here it runs in a child process per checkout. The same seed gives the
same edits on both, as long as both fit the same base model bit for bit. ``--before`` runs the
edits on that checkout with ``--fork`` (each edited file used in a forked child, so that its
crashes are counted). Prints the outcomes side by side and writes both summaries to ``--out``
(with the first 25 failures of each listed, and their number).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "model_fuzz.json")
ENGINE = os.path.join(ROOT, "tests", "xcsf", "_model_fuzz.py")


def run(tree: str, edits: int, seed: int, fork: bool) -> dict:
    """The fuzz summary of ``edits`` edits with the library of ``tree``. The engine runs as a
    script from this checkout (its folder, not the checkout's root, first on the path), so that
    ``xcsf`` comes from ``tree``."""
    env = {**os.environ, "PYTHONPATH": tree, "MUJOCO_GL": "disable"}
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        args = [sys.executable, ENGINE, str(edits), str(seed), out.name] + (["--fork"] if fork else [])
        proc = subprocess.run(args, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
        if proc.returncode != 0:
            last = [line for line in proc.stderr.splitlines() if line.startswith("edit ")][-1:]
            return {"ended": proc.returncode, "at": last, "stderr": proc.stderr[-800:]}
        with open(out.name) as fh:
            return json.load(fh)


def trimmed(summary: dict, keep: int = 25) -> dict:
    """``summary`` with its list of failures cut to the first ``keep`` (and their number kept)."""
    failures = summary.get("failures", [])
    return {**summary, "failures": failures[:keep], "failures_total": len(failures)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--edits", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--before", default=None)
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args()
    result = {"edits": a.edits, "seed": a.seed, "after": run(ROOT, a.edits, a.seed, fork=False)}
    if a.before:
        result["before"] = run(os.path.abspath(a.before), a.edits, a.seed, fork=True)
        result["before_tree"] = os.path.abspath(a.before)
    sides = [k for k in ("before", "after") if k in result]
    kinds = sorted({k.split(":")[0] for s in sides for k in result[s].get("outcomes", {})})
    print(f"{'outcome':<34}" + "".join(f"{s:>10}" for s in sides))
    for kind in kinds:
        counts = [sum(v for k, v in result[s].get("outcomes", {}).items() if k.split(":")[0] == kind)
                  for s in sides]
        print(f"{kind:<34}" + "".join(f"{c:>10}" for c in counts))
    for s in sides:
        r = result[s]
        print(f"{s}: {len(r.get('failures', []))} failures, {r.get('crashes', '?')} crashes, "
              f"{r.get('cpu_seconds', '?')} s CPU" + (f"; ended {r['ended']} at {r['at']}" if "ended" in r else ""))
    with open(a.out, "w") as fh:
        json.dump({k: trimmed(v) if k in sides else v for k, v in result.items()}, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
