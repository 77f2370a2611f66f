"""Peer side of ``compaction_functions.py``: PyPI ``xcsf`` 1.5 trained with its compaction switched
on at iteration C. Runs in the peer venv and prints one JSON line::

    OMP_NUM_THREADS=1 benchmarks/.peer-venv/bin/python benchmarks/peer_compaction.py \\
        --problem crossed_ridge --n-max 6400 --iterations 200000 --compaction-iteration 150000 --seed 0

What the peer calls compaction (``COMPACTION``, ``clset.c: clset_pset_roulette``): while the
system error (a beta-average of the training error) is below ``e0``, each deletion spins the
deletion roulette twice and deletes the winner with the larger condition + prediction size. With
hyperellipsoids and linear RLS every classifier has the same size, so the first winner is deleted,
as without compaction: it draws one extra random number per deletion and changes nothing else (no
closest matching, no condensation). We switch it on at C (``set_params(compaction=True)``) and
continue with ``fit(..., warm_start=True)``: the same peer parameters and data protocol as the
throughput benchmark (``peer_xcsf.peer_params``, ``problems.make_data``).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import peer_xcsf  # scrubs sys.path and imports PyPI's xcsf (exits if that fails)
import problems
from _common import renamed_option

xcsf = peer_xcsf.xcsf
#: the bindings keep a pointer into the last ``cover`` array passed (and zero it on later calls):
#: every one is kept alive here, and each call gets a fresh one
_COVERS: list = []


def _state(model, x_te, y_te) -> dict:
    """Test MAE (unmatched inputs predict 0, as in peer_xcsf.py), population, and the share of test
    inputs that no condition matches (they get the NaN ``cover`` instead of a prediction)."""
    _COVERS.append(np.full(y_te.shape[1], np.nan))
    pred = np.array(model.predict(x_te, cover=_COVERS[-1]), dtype=float)
    pred = pred.reshape(y_te.shape)
    unmatched = np.isnan(pred).any(axis=1)
    pred[np.isnan(pred)] = 0.0
    return {"test_mae": problems.mean_abs_error(pred, y_te), "macro": int(model.pset_size()),
            "micro": int(model.pset_num()), "unmatched": float(unmatched.mean()),
            "iterations": int(model.time()), "system_error": float(model.error())}


def run(problem: str, n_max: int, iterations: int, compaction: int, seed: int) -> dict:
    x_tr, y_tr, x_te, y_te = problems.make_data(problem, iterations, seed)
    n_in, n_out = problems.dims(problem)
    params = peer_xcsf.peer_params(n_in, n_out, n_max, compaction, seed)
    model = xcsf.XCS(**params)
    peer_xcsf._compare(model.get_params(), params, "")
    model.fit(x_tr[:compaction], y_tr[:compaction], shuffle=False, warm_start=False, verbose=False)
    at_switch = _state(model, x_te, y_te)
    model.set_params(compaction=True, max_trials=iterations - compaction)
    if model.get_params()["compaction"] is not True:
        raise SystemExit("peer_compaction.py: set_params(compaction=True) did not take")
    model.fit(x_tr[compaction:], y_tr[compaction:], shuffle=False, warm_start=True, verbose=False)
    final = _state(model, x_te, y_te)
    if final["iterations"] != iterations:
        raise SystemExit(f"peer_compaction.py: ran {final['iterations']} trials, wanted {iterations}")
    return {"system": "peer", "impl": peer_xcsf.IMPL, "version": str(model.get_params().get("version")),
            "problem": problem, "n_max": n_max, "iterations": iterations, "compaction": compaction,
            "seed": seed, "kind": "COMPACTION=true",
            "at_switch": at_switch, "final": final}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", choices=sorted(problems.PROBLEMS), required=True)
    ap.add_argument("--n-max", type=int, default=6400)
    ap.add_argument("--iterations", type=int, required=True)
    ap.add_argument("--compaction-iteration", type=int, required=True, metavar="C",
                    help="the iteration at which the peer's compaction is switched on")
    renamed_option(ap, "--compaction", "--compaction-iteration")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if not 0 < a.compaction_iteration < a.iterations or a.n_max < 1:
        ap.error("need 0 < --compaction-iteration < --iterations and --n-max >= 1")
    print(json.dumps(run(a.problem, a.n_max, a.iterations, a.compaction_iteration, a.seed)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
