"""Arms of other projects, unedited (issue 24): dm_control's reacher and manipulator and Gymnasium's
reacher and pusher straight from the installed packages, trained and reached on their suites (100
random tests at test border 0.3), every method beside the learned pinv, in the kinematic and the
dynamic plant.

    python scripts/foreign_arms.py [--iterations 200000] [--arms dm_control:reacher ...]
                                   [--models results/foreign] [--out docs/arms/foreign_arms.json]

Writes the JSON (per arm: what was trained and in what wall time, and per plant and method the
suite's summary) and prints the markdown table of ``docs/arms.md``. A model already in ``--models``
with the same settings is reused (training is deterministic in its seed), with the wall time its
training took (a JSON beside it).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tasks.arm_spec import ArmSpec  # noqa: E402
from tasks.arms import FOREIGN_ARMS, named_arm  # noqa: E402
from tasks.closed_loop import run_suite  # noqa: E402
from tasks.learned import load_model  # noqa: E402
from tasks.reaching import suite_tests  # noqa: E402
from tasks.training import train_arm_model  # noqa: E402
from xcsf._files import write_json  # noqa: E402

KINEMATIC = ("oracle", "mink", "plan", "pinv")
DYNAMIC = ("oracle", "pinv")


def _model(name: str, spec, iterations: int, n_max: int, seed: int, folder: Path):
    path = folder / f"{name.replace(':', '_')}-{iterations}-s{seed}-n{n_max}.npz"
    timing = path.with_suffix(".timing.json")
    if path.is_file() and timing.is_file():
        return load_model(path, "forward"), json.loads(timing.read_text())["train_wall_s"], path
    t0 = time.perf_counter()
    model = train_arm_model(iterations, seed, n_max=n_max, arm=spec, progress=True)
    wall = time.perf_counter() - t0
    folder.mkdir(parents=True, exist_ok=True)
    model.save(path)
    write_json(timing, {"train_wall_s": wall, "iterations": iterations, "cores": 1})
    return model, wall, path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--arms", nargs="+", default=list(FOREIGN_ARMS))
    p.add_argument("--iterations", type=int, default=200_000)
    p.add_argument("--n-max", type=int, default=6400)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--models", default="results/foreign")
    p.add_argument("--out", default="docs/arms/foreign_arms.json")
    a = p.parse_args(argv)
    rows, out = [], {"iterations": a.iterations, "n_max": a.n_max, "seed": a.seed, "test_border": 0.3, "arms": {}}
    for name in a.arms:
        path, choices = named_arm(name)
        spec = ArmSpec.from_mjcf(path, **choices)
        model, wall, file = _model(name, spec, a.iterations, a.n_max, a.seed, Path(a.models))
        tests = suite_tests(0.3, spec)
        entry = {"arm": spec.describe(), "hand": str(spec.hand), "train_wall_s": wall, "model": str(file),
                 "macro": model.n_macro, "micro": model.n_micro, "plants": {}}
        for plant, methods in (("kinematic", KINEMATIC), ("dynamic", DYNAMIC)):
            entry["plants"][plant] = {}
            for method in methods:
                summary, _ = run_suite(model, method, tests, arm=spec, plant_mode=plant, progress=True)
                entry["plants"][plant][method] = summary
                eff = summary["mean_path_efficiency"]
                rows.append(f"| {name} | {plant} | {method} | {summary['n_success']}/{summary['n_tests']} | "
                            f"{'-' if eff is None else f'{eff:.3f}'} | {summary['mean_steps']:.1f} | "
                            f"{summary['wall_time_s']:.1f} |")
                print(rows[-1], flush=True)
        out["arms"][name] = entry
        write_json(a.out, out, indent=1, make_folder=True)
    print("\n| arm | plant | method | reached | path efficiency | mean steps | wall s |\n|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"written: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
