"""``xcsf-arm adapt``: the body changes during use and XCSF keeps learning while acting
(``tasks.experiments.adapt_runs``): success-rate, path-efficiency and prediction-error curves
against the movements since the change (PNG + JSON)."""
from __future__ import annotations

import argparse
import shlex
import sys

from control.methods import METHODS
from tasks.cli._args import add_arm_option, add_plant_options, border, integer, plant_kwargs
from tasks.cli._inputs import arm_for, input_files, out_folder
from tasks.experiments.adapt_conditions import ACT_ON, CONDITIONS

__all__ = ["add_adapt_parser", "cmd_adapt"]


def _change(text):
    from tasks.body_change import parse_change

    try:
        return str(parse_change(text))
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _noise(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"noise must be a number of degrees, got {text!r}") from None
    if not (v == v and 0 <= v <= 1.8):
        raise argparse.ArgumentTypeError(f"noise must be in [0, 1.8] degrees, got {text}")
    return v


#: What ``adapt`` writes into its folder.
ADAPT_WRITES = ("adapt.json", "adapt.png", "changed_arm.xml", "base_seed*.npz", "adapted_seed*.npz")


def add_adapt_parser(sub) -> None:
    p = sub.add_parser("adapt", help="the arm's body changes; XCSF learns while acting (curves, PNG + JSON)",
                       description="Changes the arm (a modified MJCF), carries the model over and lets it learn "
                                   "from the movements it makes while it runs the suite; compares with no learning "
                                   "and with models of the changed arm learned from scratch.")
    add_arm_option(p)
    p.add_argument("--change", type=_change, action="append", required=True, metavar="CHANGE",
                   help="limb:LIMB:+20%% (or -20%%, x1.2; LIMB a joint name or 1-based number), tool:LENGTH, "
                        "range:JOINT:FACTOR (narrowed about its centre); several apply together")
    p.add_argument("--seeds", type=integer("seeds", 1), default=3, metavar="N", help="seeds 0..N-1 (default 3)")
    p.add_argument("--model", default=None, metavar="MODEL",
                   help="the model of the original arm (one seed); default: train one per seed")
    p.add_argument("--base-iterations", type=integer("base-iterations", 1), default=60_000, metavar="N",
                   help="training of each seed's model of the original arm (default 60000, the demo's)")
    p.add_argument("--steps", type=integer("steps", 1), default=20_000, metavar="N",
                   help="movement steps after the change (default 20000)")
    p.add_argument("--eval-every", type=integer("eval-every", 1), default=1000, metavar="K",
                   help="movements between evaluations on a frozen copy (default 1000)")
    p.add_argument("--method", choices=tuple(m for m, v in METHODS.items() if v.needs_model), default="pinv")
    p.add_argument("--noise", type=_noise, default=0.5, metavar="DEG",
                   help="motor noise while acting, standard deviation per joint in degrees (default 0.5)")
    p.add_argument("--learn-every", type=integer("learn-every", 1), default=10, metavar="N",
                   help="movements collected before XCSF learns them (default 10)")
    p.add_argument("--ga", action="store_true", help="keep XCSF's GA on while the carried-over model adapts "
                                                     "(default: off, the local models re-fit)")
    p.add_argument("--test-border", type=border, default=0.3, metavar="B")
    p.add_argument("--conditions", nargs="+", choices=CONDITIONS, default=list(CONDITIONS))
    p.add_argument("--act-on", choices=ACT_ON, default="suite",
                   help="what the arm runs while it learns: the suite (default) or 200 random tests of the "
                        "changed body (the suite is then evaluated on tests never practised)")
    add_plant_options(p, max_steps=False)
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for adapt.json, adapt.png, the arm, models")


def cmd_adapt(a) -> int:
    from tasks.experiments.adapt_runs import adapt_experiment

    if a.model is not None and a.seeds != 1:
        raise ValueError("--model is one model of the original arm: use it with --seeds 1")
    out = out_folder(a.out, writes=ADAPT_WRITES, inputs=input_files(a))
    result = adapt_experiment(a.change, out, seeds=range(a.seeds), arm=arm_for(a), base_model=a.model,
                              base_iterations=a.base_iterations, steps=a.steps, eval_every=a.eval_every,
                              method=a.method, noise_deg=a.noise, learn_every=a.learn_every, ga=a.ga,
                              test_border=a.test_border, conditions=a.conditions, act_on=a.act_on,
                              progress=not a.no_progress, plant=plant_kwargs(a),
                              command="xcsf-arm " + " ".join(shlex.quote(x) for x in sys.argv[1:]))
    sys.stdout.write(format_adapt(result) + "\n")
    return 0


def format_adapt(result: dict) -> str:
    """The table the command prints: per condition, the last evaluation (mean over seeds) and the
    movements after which each seed's success rate stays at the goal."""
    lines = [f"{result['config']['arm']} changed: {', '.join(result['config']['changes'])}",
             f"{'condition':<17} {'steps':>6} {'success':>8} {'path eff':>9} {'error':>9}  steps to >= 95% per seed"]
    for condition, c in result["aggregate"].items():
        i = 0 if condition == "frozen" else -1
        pe, err = c["path_efficiency"][i]["mean"], c["prediction_error"][i]["mean"]
        lines.append(f"{condition:<17} {c['steps'][i]:>6} {c['success_rate'][i]['mean']:>8.3f} "
                     f"{'-' if pe is None else f'{pe:.4f}':>9} {'-' if err is None else f'{err:.2e}':>9}  "
                     + " ".join("-" if v is None else str(v) for v in c["steps_to_goal"].values()))
    return "\n".join(lines)
