"""Redundancy resolved during movement (Stalph & Butz, GPEM 2012) on the shipped 3-D arms: success and
final distance to a comfort posture with the null space's secondary goal 'limits' (the default) and
'posture'; and locked-joint runs with their outcomes. Prints a table, writes JSON.

    python scripts/redundancy_table.py [--model7 M.npz] [--model4 M.npz] [--out results/redundancy.json]

Distance to the comfort posture: the mean over joints of |final - comfort| / half range (0: at it,
1: a half range away on average). Methods: oracle (the true Jacobian), and pinv with a model if given.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from tasks import closed_loop, reaching  # noqa: E402
from tasks.arm_spec import model_path
from tasks.learned.forward import ArmForwardModel  # noqa: E402
from tasks.physics import load_physics

#: A relaxed posture of the 7-DOF arm: upper arm a little forward and out, elbow bent, wrist straight.
COMFORT_7DOF = [20.0, 20.0, 0.0, 60.0, 0.0, 0.0, 5.0]
#: The 4-DOF arm: turret straight, shoulder and elbow half bent.
COMFORT_4DOF = [0.0, 40.0, 70.0, 0.0]
LOCKS = {"arm_4dof.xml": ["yaw", "wrist"], "arm_7dof.xml": ["elbow", "shoulder_rotation"]}


def comfort_distance(records, comfort, ranges):
    half = (ranges[:, 1] - ranges[:, 0]) / 2
    final = np.array([r["postures"][-1] for r in records if r["success"]])
    return float(np.mean(np.abs(final - comfort) / half)) if len(final) else None


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model7")
    p.add_argument("--model4")
    p.add_argument("--out", default="results/redundancy.json")
    a = p.parse_args(argv)
    rows = []
    for name, comfort, model_file in (("arm_7dof.xml", COMFORT_7DOF, a.model7), ("arm_4dof.xml", COMFORT_4DOF,
                                                                                 a.model4)):
        path = model_path(name)
        physics = load_physics(path)
        ranges = physics.joint_ranges_deg()
        tests = reaching.suite_tests(0.3, path)
        model = ArmForwardModel.load(model_file) if model_file else None
        methods = ["oracle"] + (["pinv"] if model is not None else [])
        for method in methods:
            for secondary in ("limits", "posture"):
                kw = {"secondary": secondary}
                if secondary == "posture":
                    kw["posture_goal_deg"] = comfort
                s, recs = closed_loop.run_suite(model, method, tests, arm=path, controller_kwargs=kw)
                rows.append({"arm": name, "method": method, "secondary": secondary, "locked": [],
                             "n_success": s["n_success"], "mean_path_efficiency": s["mean_path_efficiency"],
                             "comfort_distance": comfort_distance(recs, np.array(comfort), ranges),
                             "outcomes": s["outcomes"]})
            for joint in LOCKS[name]:
                s, recs = closed_loop.run_suite(model, method, tests, arm=path, locked_joints=[joint])
                rows.append({"arm": name, "method": method, "secondary": "limits", "locked": [joint],
                             "n_success": s["n_success"], "mean_path_efficiency": s["mean_path_efficiency"],
                             "comfort_distance": None, "outcomes": s["outcomes"]})
    print(f"{'arm':<13} {'method':<7} {'secondary':<9} {'locked':<18} {'reached':>7} {'path eff':>8} "
          f"{'to comfort':>10}  outcomes")
    for r in rows:
        eff = "-" if r["mean_path_efficiency"] is None else f"{r['mean_path_efficiency']:.4f}"
        cd = "-" if r["comfort_distance"] is None else f"{r['comfort_distance']:.3f}"
        outs = ", ".join(f"{k} {v}" for k, v in r["outcomes"].items() if v)
        print(f"{r['arm']:<13} {r['method']:<7} {r['secondary']:<9} {','.join(r['locked']) or '-':<18} "
              f"{r['n_success']:>7} {eff:>8} {cd:>10}  {outs}")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"comfort": {"arm_7dof.xml": COMFORT_7DOF, "arm_4dof.xml": COMFORT_4DOF},
                               "models": {"arm_7dof.xml": a.model7, "arm_4dof.xml": a.model4}, "rows": rows},
                              indent=1) + "\n")
    print(f"written: {out}")


if __name__ == "__main__":
    main()
