"""The kinds of compaction compared (``XCSF(compaction=...)``): Figure 2's configurations and the
arm of Figure 4, one table.

The paper claims two things for compaction at once: the population falls by more than 90% and the
error does not rise. Per configuration and kind this measures the error at the switch and at the
end, the macro-population at both, its reduction, and the share of inputs that no condition
contains (function runs: the fixed test set; arm: 2000 fixed postures inside the train border).

Every kind shares the run up to the switch (those iterations do not depend on the kind): one work
item is one seed of one configuration with all kinds, run to the switch once and then once per
kind from a copy (``function_runs.run_branches``, ``run_arm_branches``), which gives each kind
bit for bit the run it would have alone. Each item is saved as it ends (a rerun resumes).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from xcsf._files import write_json
from xcsf.retune import set_learning_params

from . import sweep
from .function_runs import RunSpec, run_branches

__all__ = ["FIG2_CONFIGS", "function_items", "arm_items", "run_items", "function_rows", "arm_rows",
           "format_table", "summary_row", "compare", "export_runs", "run_arm_branches"]

#: Figure 2: (function, m, a), n = 3, b = 1
FIG2_CONFIGS = tuple((f, m, a) for f in ("f1", "f2", "f3") for m in (1, 2, 3) for a in (1.0, 2.0))


def _key(obj) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True).encode()).hexdigest()[:10]


def function_items(variants, configs=FIG2_CONFIGS, seeds=range(3), n_max=6400, iterations=500_000,
                   compaction_iteration=400_000, eval_every=5000, n_test=1000) -> list:
    """One item per (configuration, seed): the spec (without a kind) and the kinds to branch into;
    seed by seed, so that a sweep stopped early has as many runs of every configuration."""
    items = []
    for s in seeds:
        for f, m, a in configs:
            spec = RunSpec(function=f, k=3, m=m, a=a, b=1.0, n_max=n_max, iterations=iterations,
                           compaction_iteration=compaction_iteration, eval_every=eval_every,
                           n_test=n_test, seed=s)
            item = {"kind": "functions", "spec": spec.to_dict(), "variants": list(variants)}
            items.append({**item, "name": f"{spec.name()}-{_key(item)}.json"})
    return items


def arm_items(variants, seeds=range(3), configs=((120_000, 100_000), (500_000, 400_000)),
              train_border=0.1, n_max=6400) -> list:
    """One item per (Figure 4 configuration, seed)."""
    items = []
    for iterations, switch in configs:
        for s in seeds:
            item = {"kind": "arm", "seed": int(s), "iterations": int(iterations), "compaction": int(switch),
                    "train_border": float(train_border), "n_max": int(n_max), "variants": list(variants)}
            items.append({**item, "name": f"arm-it{iterations}-c{switch}-b{train_border:g}-s{s}-{_key(item)}.json"})
    return items


def run_arm_branches(item: dict) -> list:
    """The Figure 4 run (``arm_runs.run_fig4``'s curve and summary) of each kind in ``item``,
    sharing the iterations before the switch."""
    from tasks.training import continue_training, make_arm_model, sample_rng

    from .arm_runs import _curve_recorder

    border, switch = item["train_border"], item["compaction"]
    model = make_arm_model(item["seed"], border, item["n_max"], compaction_iteration=switch,
                           compaction=item["variants"][0])
    rng = sample_rng(item["seed"])
    curve = {"iterations": [], "error": [], "macro": [], "micro": []}
    continue_training(model, switch, rng, border, callback=_curve_recorder(curve, border, item["iterations"]))
    out = []
    for v in item["variants"]:
        m, r, c = copy.deepcopy((model, rng, curve))
        set_learning_params(m.xcsf, compaction=v)
        record = _curve_recorder(c, border, item["iterations"])   # the same fixed postures
        c["unmatched"] = curve["unmatched"][:]
        continue_training(m, item["iterations"] - switch, r, border, callback=record)
        out.append({"variant": v, "curve": c, "final": m.summary()})
    return out


def _run_item(item: dict) -> dict:
    if item["kind"] == "functions":
        return {**item, "records": run_branches(RunSpec.from_dict(item["spec"]), item["variants"])}
    return {**item, "runs": run_arm_branches(item)}


def _load_item(item: dict, path: Path):
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    same = all(data.get(k) == v for k, v in item.items())
    return data if same and ("records" in data or "runs" in data) else None


def run_items(items, out_dir, jobs=2, progress=False) -> list:
    """Runs (or loads) every item in ``out_dir``; returns their results in order."""
    results, _ = sweep.run_sweep(items, _run_item, out_dir, lambda it: it["name"], _load_item,
                                 backend="process" if jobs > 1 else "serial", jobs=jobs, progress=progress)
    return results


def _mean(values):
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(values)) if values else None


def function_rows(results) -> list:
    """One row per (configuration, kind), averaged over seeds; ``holds``: runs whose final error
    is at most the error at the switch."""
    groups = {}
    for res in results:
        for rec in res["records"]:
            sp = rec["spec"]
            key = (f"{sp['function']} m={sp['m']} a={sp['a']:g}", sp["params"]["compaction"])
            groups.setdefault(key, []).append(rec)
    rows = []
    for (label, variant), recs in groups.items():
        comp = [r["compaction"] for r in recs]
        rows.append(summary_row(label, variant, n_max=recs[0]["spec"]["n_max"],
                         before=[c["error_before"] for c in comp], after=[c["error_after"] for c in comp],
                         macro_before=[c["macro_before"] for c in comp],
                         macro_after=[c["macro_after"] for c in comp],
                         unmatched=[c["unmatched_after"] for c in comp]))
    return rows


def summary_row(label, variant, n_max, before, after, macro_before, macro_after, unmatched) -> dict:
    """One row of the table: the runs' errors and macro-populations at the switch (``before``,
    ``macro_before``) and at the end, averaged, and the share of inputs uncovered at the end."""
    return {"configuration": label, "compaction": variant, "runs": len(before),
            "error_switch": _mean(before), "error_final": _mean(after),
            "error_change": _mean(after) / _mean(before) - 1.0,
            "holds": int(sum(a <= b for a, b in zip(after, before))),
            "macro_switch": _mean(macro_before), "macro_final": _mean(macro_after),
            "reduction_of_n": 1.0 - _mean(macro_after) / n_max,
            "reduction": 1.0 - _mean(macro_after) / _mean(macro_before),
            "unmatched_final": _mean(unmatched)}


def arm_rows(results, window=1) -> list:
    """Rows as ``function_rows`` for the arm: the error is XCSF's online error of the
    ``window`` records (of 1000 iterations) up to the switch and up to the end."""
    groups = {}
    for res in results:
        for run in res["runs"]:
            key = (f"arm {res['iterations'] // 1000}k (from {res['compaction'] // 1000}k) "
                   f"border {res['train_border']:g}", run["variant"], res["compaction"], res["n_max"])
            groups.setdefault(key, []).append(run)
    rows = []
    for (label, variant, switch, n_max), runs in groups.items():
        at = [r["curve"]["iterations"].index(switch) for r in runs]
        rows.append(summary_row(label, variant, n_max,
                         before=[float(np.mean(r["curve"]["error"][i + 1 - window:i + 1])) for r, i in zip(runs, at)],
                         after=[float(np.mean(r["curve"]["error"][-window:])) for r in runs],
                         macro_before=[r["curve"]["macro"][i] for r, i in zip(runs, at)],
                         macro_after=[r["curve"]["macro"][-1] for r in runs],
                         unmatched=[r["curve"]["unmatched"][-1] for r in runs]))
    return rows


def format_table(rows) -> str:
    """A markdown table of ``rows``."""
    head = ("| configuration | compaction | runs | error at switch | final error | change | final <= switch "
            "| macro at switch | final macro | cut (of N) | unmatched |")
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        lines.append(f"| {r['configuration']} | {r['compaction']} | {r['runs']} | {r['error_switch']:.4g} | "
                     f"{r['error_final']:.4g} | {100 * r['error_change']:+.0f}% | {r['holds']}/{r['runs']} | "
                     f"{r['macro_switch']:.0f} | {r['macro_final']:.0f} | {100 * r['reduction_of_n']:.1f}% | "
                     f"{100 * (r['unmatched_final'] or 0):.2f}% |")
    return "\n".join(lines)


def export_runs(results, runs_dir) -> int:
    """Writes every function run record of ``results`` as ``runs_dir/<record name>.json``, the
    per-run file of ``function_runs.run_sweep``, unless there: with the same spec (evaluation
    interval included) Figure 2's command (``figure2 --compaction K``) takes them as its own runs."""
    runs_dir = Path(runs_dir)
    written = 0
    for res in results:
        for rec in res["records"]:
            path = runs_dir / f"{rec['name']}.json"
            if not path.exists():
                write_json(path, rec, compact=True, make_folder=True)
                written += 1
    return written


def compare(out_dir, variants, configs=FIG2_CONFIGS, seeds=range(3), arm_seeds=(), jobs=2,
            progress=False, runs_out=None, **function_kw) -> dict:
    """Runs (or resumes) the comparison in ``out_dir`` (``functions/``, ``arm/``); writes
    ``compaction.json`` and ``compaction.md`` there and returns the table's rows. With
    ``runs_out``, every function run is also saved there as Figure 2's per-run file
    (``export_runs``)."""
    out = Path(out_dir)
    rows = []
    if configs and seeds:
        items = function_items(variants, configs, seeds, **function_kw)
        results = run_items(items, out / "functions", jobs, progress)
        if runs_out is not None:
            export_runs(results, runs_out)
        rows += function_rows(results)
    if arm_seeds:
        rows += arm_rows(run_items(arm_items(variants, arm_seeds), out / "arm", jobs, progress))
    table = format_table(rows)
    write_json(out / "compaction.json", {"variants": list(variants), "rows": rows}, make_folder=True)
    (out / "compaction.md").write_text(table + "\n")
    return {"rows": rows, "table": table}
