"""``xcsf-arm``: train an arm's learned model, reach with it, compare the methods, render (the
paper's figures are ``xcsf-experiments``, ``tasks.cli.experiments``).

Subcommands (``xcsf-arm <command> --help`` for every option):

- ``train --iterations N --seed S --train-border B --out MODEL [--checkpoint PATH --checkpoint-every N]``:
  learns a forward model (progress bar), prints its prediction error on fresh samples and its
  population size, writes MODEL (one file). With ``--checkpoint``, a checkpoint is written every
  N iterations (default 10000) and at the end; if PATH exists, the run resumes from it (it prints the
  iteration) and ends with the model an uninterrupted run would have given, bit for bit.
  ``--inverse`` learns the direct inverse model instead (joint change from hand change), for
  ``--method inverse-xcsf``.
- ``reach --model MODEL --method {zero,transpose,pinv,oracle,mink,plan,plan-oracle,inverse-xcsf} --test-border B
[--tests FILE] --out RESULTS.json``:
  runs the 78 tests (or the tests of FILE, a JSON list of {"start": [deg x3], "goal": [x, y]}),
  prints the summary table, writes the results JSON. ``oracle`` needs no model.
- ``demo``: the README's main job: trains on defaults, runs the 78 tests at test border 0.3 with
  transpose, pinv and oracle, prints the table, writes the model and the results.
- ``adapt --change limb:2:+20% --out DIR``: the body changes and XCSF learns while acting
  (``tasks.experiments.adapt_runs``; curves PNG + JSON).

Every bad input ends with one line ``xcsf-arm: error: <what is wrong>`` on stderr and exit status 2;
set XCSF_ARM_DEBUG=1 to get the traceback of an unexpected error instead.
"""

from __future__ import annotations

import logging
import os
import sys

# MuJoCo needs no GL context except for renders, which open EGL themselves (tasks.render.gl); without
# this, importing mujoco looks for an X display (GLFW) and warns on a headless machine.
os.environ.setdefault("MUJOCO_GL", "disable")
import time
from pathlib import Path

from tasks.cli import adapt as adapt_cli
from tasks.cli import arm as arm_cli
from tasks.cli import render as render_cli
from tasks.cli._args import (
    Parser,
    Problems,
    UsageError,
    add_arm_option,
    add_compaction_options,
    add_plant_options,
    border,
    degrees,
    fail,
    integer,
    plant_kwargs,
    plant_meta,
    positive,
    run_command,
)
from tasks.cli._inputs import arm_for, arm_meta, arm_name, input_files, load_model_for, out_file, out_folder
from tasks.methods import METHODS
from tasks.plant_modes import PLANT_MODES

PROG = "xcsf-arm"
#: ``reach`` shows a progress bar from this many tests on (unless --no-progress).
PROGRESS_FROM = 1000

log = logging.getLogger("tasks.cli")

# --------------------------------------------------------------------------------------------------
# parser


def build_parser() -> Parser:
    p = Parser(prog=PROG, description="XCSF learns the forward model of a 3-joint MuJoCo arm and steers "
                                       "the hand to goals by inverting it (Butz & Herbort, GECCO 2008).")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress messages")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    arm_cli.add_arm_parser(sub)
    render_cli.add_render_parser(sub)
    adapt_cli.add_adapt_parser(sub)

    t = sub.add_parser("train", help="learn a forward model of the arm (or with --inverse its inverse model)")
    add_arm_option(t)
    t.add_argument("--iterations", type=integer("iterations", 1), required=True, metavar="N")
    t.add_argument("--seed", type=integer("seed", 0), default=0, metavar="S")
    t.add_argument("--train-border", type=border, default=0.1, metavar="B",
                   help="fraction of each joint range left unsampled at both ends (default 0.1)")
    t.add_argument("--n-max", type=integer("n-max", 1), default=6400, help="population size (micro-classifiers)")
    t.add_argument("--eps0", type=float, default=None, metavar="E",
                   help="XCSF's error threshold (default: the paper's 1e-4 scaled to the arm's reach)")
    add_compaction_options(t)
    t.add_argument("--plant", choices=PLANT_MODES, default="kinematic",
                   help="where the samples come from: kinematic (the paper's), dynamic, or continuous (babbling in "
                        "time: the hand change over a control period per command, tasks.babbling)")
    t.add_argument("--control-rate", type=positive("control-rate"), default=None, metavar="HZ",
                   help="the continuous plant's control rate (default 50; needs --plant continuous)")
    t.add_argument("--inverse", action="store_true",
                   help="learn the direct inverse model (joint change from hand change; for --method "
                        "inverse-xcsf) from the same babbling, eps0 by default 0.15 of the 0.18-degree joint scale")
    t.add_argument("--inverse-context", choices=("posture", "posture+direction"), default=None,
                   help="what the inverse model's conditions see (default posture; needs --inverse)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--out", required=True, metavar="MODEL", help="model file to write (one file)")
    t.add_argument("--checkpoint", metavar="PATH", default=None,
                   help="checkpoint file, written every --checkpoint-every iterations and at the end; "
                        "if PATH exists, training resumes from it (same options needed)")
    t.add_argument("--checkpoint-every", type=integer("checkpoint-every", 1), default=None, metavar="N",
                   help="iterations between checkpoints (default 10000; needs --checkpoint)")

    r = sub.add_parser("reach", help="run the reaching tests with a model (or the oracle)")
    r.add_argument("--model", metavar="MODEL", help="model file from 'train' (not needed for oracle)")
    r.add_argument("--method", choices=tuple(METHODS), required=True)
    add_arm_option(r, "the model's arm (without a model: the paper's planar arm)")
    r.add_argument("--test-border", type=border, default=0.3, metavar="B",
                   help="border of the arm's suite (the paper's arm: its 78 tests; others: 100 random tests, "
                        "the committed ones at 0.3) (default 0.3); ignored with --tests")
    r.add_argument("--tests", metavar="FILE",
                   help='JSON list of {"start": [n joint angles, deg], "goal": [x, y] or [x, y, z]}')
    r.add_argument("--lock-joint", action="append", default=[], metavar="NAME",
                   help="a joint the loop never moves (repeatable); goals out of reach without it end "
                        "'unreachable'")
    r.add_argument("--posture-goal", type=degrees, default=None, metavar="DEG,DEG,...",
                   help="a comfort posture the null space moves toward (pinv, oracle): the secondary goal "
                        "'posture' instead of the joint-limit avoidance")
    r.add_argument("--secondary", choices=("limits", "posture", "none"), default=None,
                   help="the null-space goal of pinv/oracle (default: limits; posture with --posture-goal)")
    add_plant_options(r)
    r.add_argument("--rows", action="store_true", help="print one row per test")
    r.add_argument("--no-trajectories", action="store_true",
                   help="leave the joint and hand trajectories out of the results JSON (very large runs)")
    r.add_argument("--no-progress", action="store_true",
                   help=f"no progress bar (shown on stderr for more than {PROGRESS_FROM} tests)")
    r.add_argument("--out", required=True, metavar="RESULTS.json",
                   help="results JSON to write ('-': standard output, the table then goes to stderr)")

    c = sub.add_parser("compare", help="every control method on an arm's suite, side by side (table + JSON)")
    c.add_argument("--model", metavar="MODEL", help="model file from 'train' (methods that need one are "
                                                   "skipped without it)")
    add_arm_option(c, "the model's arm (without a model: the paper's planar arm)")
    c.add_argument("--methods", nargs="+", choices=tuple(METHODS), default=None,
                   help="methods to run (default: every method that applies to the arm)")
    c.add_argument("--test-border", type=border, default=0.3, metavar="B")
    add_plant_options(c)
    c.add_argument("--out", required=True, metavar="RESULTS.json", help="summaries JSON to write")

    d = sub.add_parser("demo", help="train on defaults, run the 78 tests with transpose, pinv, oracle")
    add_arm_option(d)
    d.add_argument("--iterations", type=integer("iterations", 1), default=60_000, metavar="N")
    d.add_argument("--seed", type=integer("seed", 0), default=0, metavar="S")
    d.add_argument("--test-border", type=border, default=0.3, metavar="B")
    add_plant_options(d)
    d.add_argument("--out-dir", default="results/demo", metavar="DIR")
    d.add_argument("--no-progress", action="store_true")

    return p


# --------------------------------------------------------------------------------------------------
# commands


def _test_rng(seed):
    import numpy as np

    return np.random.default_rng([int(seed), 2])  # not the training streams ([seed, 0], [seed, 1])


def _compaction_kwargs(a) -> dict:
    """XCSF's ``compaction`` where --compaction names one (else its default)."""
    return {} if a.compaction is None else {"compaction": a.compaction}


def cmd_train(a) -> int:
    from tasks.learned.record import SIDECAR_SUFFIX
    from tasks.training import prediction_error, train_arm_model

    if a.out == "-":
        raise UsageError("--out -: a model file is binary, not JSON; give a file name")
    inputs = input_files(a)  # the arm's file; the checkpoint is read too where it exists
    out = out_file(a.out, reserved=(SIDECAR_SUFFIX,), inputs=inputs + [("--checkpoint", a.checkpoint)])
    if a.checkpoint_every is not None and a.checkpoint is None:
        raise UsageError("--checkpoint-every needs --checkpoint PATH")
    if a.inverse_context is not None and not a.inverse:
        raise UsageError("--inverse-context needs --inverse")
    ckpt = None
    if a.checkpoint is not None:
        ckpt = out_file(a.checkpoint, "--checkpoint", reserved=(SIDECAR_SUFFIX,), inputs=inputs)
    resumed = []

    def on_resume(iteration):
        resumed.append(iteration)
        print(f"resuming from iteration {iteration} (checkpoint {ckpt})", flush=True)
    if a.compaction_iteration is not None and a.compaction_iteration >= a.iterations:
        log.warning("compaction at %d never starts in %d iterations", a.compaction_iteration, a.iterations)
    from tasks.physics import arm_physics

    arm = arm_for(a)
    arm_physics(arm).check_plant(a.plant)  # before any work
    if a.control_rate is not None and a.plant != "continuous":
        raise UsageError("--control-rate is the continuous plant's: give --plant continuous")
    t0 = time.perf_counter()
    model = train_arm_model(a.iterations, a.seed, train_border=a.train_border, n_max=a.n_max, eps0=a.eps0,
                            compaction_iteration=a.compaction_iteration, plant_mode=a.plant, arm=arm,
                            progress=not a.no_progress,
                            checkpoint=ckpt, checkpoint_every=a.checkpoint_every or 10_000, resume=ckpt is not None,
                            on_resume=on_resume, inverse=a.inverse, inverse_context=a.inverse_context or "posture",
                            control_rate=a.control_rate, **_compaction_kwargs(a))
    wall = time.perf_counter() - t0
    err = prediction_error(model, 5000, _test_rng(a.seed), a.train_border, a.plant)
    _save_trained(model, out, ckpt)
    print(f"arm: {model.describe_arm()}")
    print(f"trained {model.n_iter} iterations in {wall:.1f} s (seed {a.seed}, train border {a.train_border:g}, "
          f"plant {a.plant}{'' if a.compaction_iteration is None else f', compaction at {a.compaction_iteration}'}"
          f"{f', resumed at iteration {resumed[0]}' if resumed else ''})")
    if a.inverse:
        print(f"prediction error (mean absolute joint-change error on 5000 fresh samples): "
              f"{err * model.joint_scale_deg:.3e} degrees ({err:.3f} of the 0.18-degree scale)")
    else:
        print(f"prediction error (mean absolute hand-change error on 5000 fresh samples): {err:.3e}")
    print(f"population: {model.n_macro} macro-classifiers, {model.n_micro} micro-classifiers")
    print(f"model written to {out}")
    return 0


def _save_trained(model, out, ckpt) -> None:
    """``model.save(out)``; a failed write says whether the trained model is lost or what keeps it."""
    from xcsf._files import noted

    try:
        model.save(out)
    except OSError as e:
        if ckpt is not None and ckpt.exists():
            note = (f"the trained model is kept in the checkpoint {ckpt} (iteration {model.n_iter}): free space and "
                    "run the same command again to write it")
        else:
            note = (f"the trained model ({model.n_iter} iterations) is lost: free space and train again "
                    "(--checkpoint PATH keeps a run on disk)")
        raise noted(e, note) from None


def cmd_reach(a) -> int:
    from tasks import reaching
    from tasks.closed_loop import run_suite
    from tasks.physics import arm_physics
    from tasks.results import ResultsWriter

    method = METHODS[a.method]
    problems = Problems()  # every refusal before any work, named at once
    model = problems.check(load_model_for, a.model, a.method)
    arm_path = problems.check(arm_for, a, model) if not problems.messages else None
    inputs = input_files(a, arm_path, suite=True) if not problems.messages else input_files(a)
    out = problems.check(out_file, a.out, stdout=True, inputs=inputs)  # None: the JSON goes to stdout
    if not problems.messages:
        problems.check(lambda: arm_physics(arm_path).check_plant(a.plant))
    controller_kwargs = problems.check(_redundancy_options, a, method)
    problems.refuse()
    table = sys.stdout if out is not None else sys.stderr
    if a.tests:
        tests = reaching.load_tests(a.tests, arm=arm_path)
        source = f"{len(tests)} tests from {a.tests}"
    else:
        tests = reaching.suite_tests(a.test_border, arm_path)
        source = f"the {len(tests)} suite tests at test border {a.test_border:g}"
    meta = {"command": "reach", "model": a.model, "method": a.method, **plant_meta(a), "max_steps": a.max_steps,
            **arm_meta(arm_path), "locked_joints": a.lock_joint, "controller_kwargs": controller_kwargs,
            "tests_file": a.tests, "test_border": None if a.tests else a.test_border,
            "trajectories": not a.no_trajectories,
            "model_info": model.info if model is not None else None,
            "model_iterations": model.n_iter if model is not None else None}
    with ResultsWriter("-" if out is None else out, meta) as writer:  # each record written as it is made
        summary, _ = run_suite(model, a.method, tests, max_steps=a.max_steps, **plant_kwargs(a),
                               stream=table, verbose=a.rows, trajectories=not a.no_trajectories,
                               progress=not a.no_progress and len(tests) > PROGRESS_FROM,
                               title=f"{a.method} on {source} of {arm_name(arm_path)} ({a.plant} plant)",
                               arm=arm_path, locked_joints=a.lock_joint, controller_kwargs=controller_kwargs,
                               sink=writer.add)
        writer.finish(summary)
    if out is not None:
        print(f"results written to {out}")
    return 0


def _redundancy_options(a, method) -> dict:
    """The method's options of --secondary / --posture-goal, for a method with a null space."""
    secondary = a.secondary or ("posture" if a.posture_goal is not None else None)
    if secondary is None:
        return {}
    if "secondary" not in method.options:
        with_null_space = ", ".join(n for n, m in METHODS.items() if "secondary" in m.options)
        raise UsageError(f"--secondary/--posture-goal need a method with a null space ({with_null_space}), not "
                         f"{method.name}")
    if secondary == "posture" and a.posture_goal is None:
        raise UsageError("--secondary posture needs --posture-goal DEG,DEG,...")
    kwargs = {"secondary": secondary}
    if a.posture_goal is not None:
        kwargs["posture_goal_deg"] = a.posture_goal
    return kwargs


def cmd_compare(a) -> int:
    from tasks import reaching
    from tasks.closed_loop import run_suite
    from tasks.learned import load_model
    from tasks.learned.record import wrong_kind_message
    from tasks.methods import needs_model_message
    from tasks.physics import arm_physics
    from tasks.results import format_table
    from xcsf._files import write_json

    out_file(a.out, inputs=input_files(a))
    try:
        model = load_model(a.model) if a.model else None
    except (ValueError, OSError) as e:
        raise UsageError(f"cannot load model: {e}") from None
    arm_path = arm_for(a, model)
    out = out_file(a.out, inputs=input_files(a, arm_path, suite=True))
    tests = reaching.suite_tests(a.test_border, arm_path)
    physics = arm_physics(arm_path)
    spec = physics.spec
    try:
        physics.check_plant(a.plant)
    except ValueError as e:
        raise UsageError(str(e)) from None
    kind = model.MODEL_KIND if model is not None else None
    methods = a.methods or [m for m in METHODS if METHODS[m].model_kind in (None, kind)]
    if not a.methods and spec.n_joints != spec.hand_dims + 1:
        methods = [m for m in methods if m != "zero"]  # defined for n = d + 1 joints only
    summaries = []
    for name in methods:
        method = METHODS[name]
        if method.needs_model and model is None:
            raise UsageError(f"--methods {name}: {needs_model_message(method)}")
        if method.needs_model and method.model_kind != kind:
            raise UsageError(f"--methods {name}: {wrong_kind_message(a.model, kind, method.model_kind)}")
        summary, _ = run_suite(model if method.needs_model else None, name, tests, max_steps=a.max_steps,
                               arm=arm_path, **plant_kwargs(a))
        summaries.append(summary)
    print(format_table(summaries, title=f"{len(tests)} suite tests of {spec.path.name} at test border "
                                        f"{a.test_border:g}, {a.plant} plant"
                                        + (f" (model: {model.n_iter} iterations, {model.n_macro} macro)" if model
                                           else "")))
    write_json(out, {"command": "compare", "arm": spec.path.name, **plant_meta(a), "model": a.model,
                     "test_border": a.test_border,
                     "model_iterations": model.n_iter if model else None, "summaries": summaries}, indent=1)
    print(f"results written to {out}")
    return 0


def _render_hook(out_dir: Path, model_path: Path, results: dict) -> None:
    """Videos of three of the demo's reaches (one per goal) with the transpose method, as MP4 and
    GIF; without EGL, the render command's one-line message and the demo goes on."""
    code = main(["render", "--results", str(results["transpose"]), "--test", "13", "--test", "39",
                 "--test", "65", "--gif", "--out", str(out_dir / "videos")])
    if code:
        print("video: not written (see the message above)")


#: What ``demo`` writes into its folder (the render hook's videos with it).
DEMO_WRITES = ("model.npz", "reach-*.json", "summary.json", "videos/test_*.mp4", "videos/test_*.gif")


def cmd_demo(a) -> int:
    from tasks import reaching
    from tasks.closed_loop import run_suite
    from tasks.results import format_table, save_results
    from tasks.training import prediction_error, train_arm_model
    from xcsf._files import write_json

    out_dir = out_folder(a.out_dir, "--out-dir", writes=DEMO_WRITES, inputs=input_files(a, suite=True))
    arm = arm_for(a)
    from tasks.physics import arm_physics

    try:
        arm_physics(arm).check_plant(a.plant)  # before any work
    except ValueError as e:
        raise UsageError(str(e)) from None
    print(f"training XCSF on the arm: {a.iterations} iterations, seed {a.seed}, train border 0.1")
    model = train_arm_model(a.iterations, a.seed, train_border=0.1, progress=not a.no_progress, arm=arm)
    if arm is not None:
        print(f"arm: {model.describe_arm()}")
    model_path = out_dir / "model.npz"
    _save_trained(model, model_path, None)
    err = prediction_error(model, 5000, _test_rng(a.seed), 0.1)
    print(f"prediction error {err:.3e}; population {model.n_macro} macro / {model.n_micro} micro; "
          f"model written to {model_path}")
    tests = reaching.suite_tests(a.test_border, arm)
    summaries, paths = [], {}
    for method in ("transpose", "pinv", "oracle"):
        summary, records = run_suite(model if METHODS[method].needs_model else None, method, tests, arm=arm,
                                     max_steps=a.max_steps, **plant_kwargs(a))
        summaries.append(summary)
        paths[method] = out_dir / f"reach-{method}.json"
        save_results(paths[method], summary, records,
                     {"command": "demo", "method": method, "test_border": a.test_border,
                      **plant_meta(a), **arm_meta(arm),
                      "model": str(model_path), "model_iterations": model.n_iter, "seed": a.seed})
    print()
    print(format_table(summaries, title=f"the {len(tests)} tests at test border {a.test_border:g}, {a.plant} plant "
                                        f"(model: {model.n_iter} iterations)"))
    write_json(out_dir / "summary.json",
                      {"iterations": model.n_iter, "seed": a.seed, "test_border": a.test_border,
                       "prediction_error": err, "macro": model.n_macro, "micro": model.n_micro,
                       "summaries": summaries, "results": {m: str(p) for m, p in paths.items()}}, indent=1)
    _render_hook(out_dir, model_path, paths)
    print(f"results written to {out_dir}")
    return 0


#: The paper's figures, once ``xcsf-arm`` commands: their ``xcsf-experiments`` names.
MOVED = {"fig4": "figure4", "fig56": "figure56", "figure7": "figure7"}


COMMANDS = {"arm": arm_cli.cmd_arm, "train": cmd_train, "reach": cmd_reach, "compare": cmd_compare,
            "demo": cmd_demo, "adapt": adapt_cli.cmd_adapt}
COMMANDS.update({c: render_cli.run_render for c in render_cli.COMMANDS})


def main(argv=None) -> int:
    """Entry point of ``xcsf-arm``; returns the exit status (0 on success)."""
    args = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in args if not a.startswith("-")), None)
    if command in MOVED:
        return fail(PROG, f"'{PROG} {command}' is now 'xcsf-experiments {MOVED[command]}' (the paper's figures are "
                          "xcsf-experiments commands)")
    return run_command(PROG, build_parser(), COMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
