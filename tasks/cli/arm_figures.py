"""The paper's arm figures as ``xcsf-experiments`` commands (``tasks.cli.experiments`` adds them):
``figure4`` (prediction error and population size during learning), ``figure56`` (success rate
and path efficiency during learning; with ``--arm`` the learning curves of any arm on its suite)
and ``figure7`` (the arm's postures along trajectories to the inner and outer goals)."""
from __future__ import annotations

from pathlib import Path

from tasks.cli._args import UsageError, add_arm_option, add_compaction_options, border, integer, plant_kwargs
from tasks.cli._inputs import (
    arm_for,
    input_files,
    load_model_for,
    out_folder,
    postures_of,
    records_from_results,
    run_tests,
)
from tasks.cli.render import add_reach_options, picture_path
from tasks.methods import METHODS, get_method

__all__ = ["COMMANDS", "add_parsers"]

_GOAL_NAMES = ("low", "centre", "high")  # suite goal order: all-low, all-centre, all-high posture


def add_parsers(sub) -> None:
    f4 = sub.add_parser("figure4", help="Figure 4: prediction error and population size during learning")
    add_arm_option(f4)
    f4.add_argument("--runs", type=integer("runs", 1), default=10)
    f4.add_argument("--iterations", type=integer("iterations", 1), nargs="+", default=None, metavar="N",
                    help="run lengths (default 120000 500000), paired with --compaction-iteration")
    add_compaction_options(f4, iterations=True)
    f4.add_argument("--train-borders", type=border, nargs="+", default=[0.0, 0.1], metavar="B")
    f4.add_argument("--seeds", type=integer("first seed", 0), default=0, metavar="START",
                    help="seed of the first run; run r uses START + r")
    f4.add_argument("--n-max", type=integer("n-max", 1), default=6400)
    f4.add_argument("--record-every", type=integer("record-every", 1), default=1000)
    f4.add_argument("--jobs", type=integer("jobs", 1), default=None, help="worker processes (default: CPU count)")
    f4.add_argument("--out", default="results/fig4", metavar="DIR")
    f4.add_argument("--no-progress", action="store_true")

    f5 = sub.add_parser("figure56", help="Figures 5/6: success rate and path efficiency during learning "
                                         "(with --arm: the learning curves of any arm on its suite)")
    add_arm_option(f5)
    f5.add_argument("--runs", type=integer("runs", 1), default=10)
    f5.add_argument("--iterations", type=integer("iterations", 1), default=120_000, metavar="N")
    add_compaction_options(f5, 100_000)
    f5.add_argument("--eval-every", type=integer("eval-every", 1), default=10_000, metavar="N")
    f5.add_argument("--train-border", type=border, default=0.1, metavar="B")
    f5.add_argument("--test-borders", type=border, nargs="+", default=[0.1, 0.3], metavar="B")
    f5.add_argument("--methods", nargs="+", choices=tuple(METHODS), default=["zero", "transpose", "pinv"])
    f5.add_argument("--seeds", type=integer("first seed", 0), default=0, metavar="START")
    f5.add_argument("--n-max", type=integer("n-max", 1), default=6400)
    f5.add_argument("--max-steps", type=integer("max-steps", 1), default=1000)
    f5.add_argument("--jobs", type=integer("jobs", 1), default=None)
    f5.add_argument("--out", default="results/fig56", metavar="DIR")
    f5.add_argument("--no-progress", action="store_true")

    f7 = sub.add_parser("figure7", help="Figure 7 still: arm postures along trajectories (PNG)",
                        description="Runs the tests of the inner goal (all-centre posture) and the outer goals "
                                    "(all-low, all-high) and draws each trajectory's postures, the final one "
                                    "thicker. No GL needed.")
    add_reach_options(f7)
    f7.add_argument("--goals", nargs="+", choices=_GOAL_NAMES, default=["centre", "low", "high"],
                    help="goals to show, one panel each (default: centre low high)")
    f7.add_argument("--per-goal", type=int, default=6, help="trajectories per goal, spread over the 26 starts "
                                                             "(default 6; 26 = all)")
    f7.add_argument("--out", default="renders/figure7.png", help="PNG file")


def _compaction_kwargs(a) -> dict:
    return {} if a.compaction is None else {"compaction": a.compaction}


def cmd_figure4(a) -> int:
    from tasks.experiments import arm_runs as ex

    out_folder(a.out, writes=("fig4.json", "fig4.png", "*.json"), inputs=input_files(a))
    iterations = a.iterations
    compaction = a.compaction_iteration
    if iterations is None:
        if compaction is not None:
            raise UsageError("figure4 --compaction-iteration needs --iterations (one per run length)")
        configs = ex.FIG4_CONFIGS
    else:
        if compaction is None:
            compaction = [None] * len(iterations)
        if len(compaction) != len(iterations):
            raise UsageError(f"figure4 needs one --compaction-iteration per --iterations value, got "
                             f"{len(compaction)} for {len(iterations)}")
        configs = tuple(zip(iterations, compaction))
    agg, stats = ex.figure4(a.out, runs=a.runs, configs=configs, train_borders=a.train_borders,
                            seed_start=a.seeds, jobs=a.jobs, n_max=a.n_max, record_every=a.record_every,
                            progress=not a.no_progress, arm=arm_for(a), xcsf_kwargs=_compaction_kwargs(a))
    print(f"runs: {len(stats['computed'])} computed, {len(stats['skipped'])} already done")
    print(f"{'iterations':>10} {'compaction':>10} {'border':>6} {'runs':>4} {'error before':>12} "
          f"{'error end':>10} {'macro before':>12} {'macro end':>9}")
    for c in agg["curves"]:
        it = c["iterations"]
        k = (max(i for i, v in enumerate(it) if v <= c["compaction"]) if c["compaction"] is not None
             and c["compaction"] <= it[-1] and it[0] <= c["compaction"] else len(it) - 1)
        print(f"{c['iterations_total']:>10} {str(c['compaction']):>10} {c['train_border']:>6g} {c['n_runs']:>4} "
              f"{c['error']['mean'][k]:>12.3e} {c['error']['mean'][-1]:>10.3e} "
              f"{c['macro']['mean'][k]:>12.0f} {c['macro']['mean'][-1]:>9.0f}")
    print(f"written: {Path(a.out) / 'fig4.json'}, {Path(a.out) / 'fig4.png'}")
    return 0


def cmd_figure56(a) -> int:
    from tasks.experiments import arm_runs as ex

    out_folder(a.out, writes=("fig56.json", "fig56.png", "*.json"), inputs=input_files(a))
    agg, stats = ex.figure56(a.out, runs=a.runs, iterations=a.iterations, compaction=a.compaction_iteration,
                             eval_every=a.eval_every, train_border=a.train_border, test_borders=a.test_borders,
                             methods=a.methods, seed_start=a.seeds, jobs=a.jobs, n_max=a.n_max,
                             max_steps=a.max_steps, progress=not a.no_progress, arm=arm_for(a),
                             xcsf_kwargs=_compaction_kwargs(a))
    print(f"runs: {len(stats['computed'])} computed, {len(stats['skipped'])} already done")
    its = agg["iterations"]
    comp = agg["config"]["compaction"]
    before = max((i for i, v in enumerate(its) if comp is None or v <= comp), default=len(its) - 1)

    def fmt(v):
        return "-" if v is None else f"{v:.3f}"

    print(f"{'method':<10} {'border':>6}  {'success@' + str(its[before]):>15} {'path eff':>8}  "
          f"{'success@' + str(its[-1]):>15} {'path eff':>8}")
    for method, by_border in agg["results"].items():
        for b, r in by_border.items():
            print(f"{method:<10} {b:>6}  {fmt(r['success_rate']['mean'][before]):>15} "
                  f"{fmt(r['path_efficiency']['mean'][before]):>8}  {fmt(r['success_rate']['mean'][-1]):>15} "
                  f"{fmt(r['path_efficiency']['mean'][-1]):>8}")
    print(f"written: {Path(a.out) / 'fig56.json'}, {Path(a.out) / 'fig56.png'}")
    return 0


def cmd_figure7(args) -> int:
    import numpy as np

    from tasks import reaching
    from tasks.paper_arm import joint_positions
    from tasks.plots.arm import figure7

    get_method(args.method)  # ValueError naming the valid methods
    if not 1 <= args.per_goal <= 26:
        raise UsageError("--per-goal must be in 1..26")
    out = Path(args.out)
    picture_path(out, args)  # before any work
    if args.results:
        records, _method, _meta = records_from_results(args.results)
    else:
        if not 0 <= args.test_border < 0.5:
            raise UsageError(f"--test-border must be in [0, 0.5), got {args.test_border}")
        tests = reaching.suite_tests(args.test_border)
        picks = np.unique(np.linspace(0, 25, args.per_goal).round().astype(int))
        chosen = [tests[_GOAL_NAMES.index(g) * 26 + int(k)] for g in args.goals for k in picks]
        _, records = run_tests(args.method, chosen, load_model_for(args.model, args.method), plant_kwargs(args),
                               args.max_steps)
    # panels in the order of --goals, whichever way the records came
    goals_xy = _suite_goals(args.test_border)
    trajs, goals, titles = [], [], []
    titles_by = {"centre": "inner goal (all-centre posture)", "low": "outer goal (all-low posture)",
                 "high": "outer goal (all-high posture)"}
    for g in args.goals:
        members = [rec for rec in records if np.linalg.norm(np.asarray(rec["goal"]) - goals_xy[g]) < 1e-6]
        if args.results:
            members = members[:: max(1, round(len(members) / args.per_goal))][:args.per_goal] if members else []
        if not members:
            continue
        n_ok = sum(1 for m in members if m.get("success"))
        titles.append(f"{titles_by[g]}, {n_ok}/{len(members)} reached")
        for m in members:
            trajs.append(postures_of(m))
            goals.append(m["goal"])
    if not trajs:
        raise UsageError("no trajectories for the chosen goals (a --results file of other tests?)")
    sup = f"method {args.method}, test border {args.test_border:g}" + (f", model {Path(args.model).name}"
                                                                       if args.model else "")
    figure7([joint_positions(t) for t in trajs], goals, out, titles=titles, suptitle=sup)
    print(out)
    return 0


def _suite_goals(border):
    from tasks import reaching

    tests = reaching.suite_tests(border)
    return {name: tests[i * 26].goal for i, name in enumerate(_GOAL_NAMES)}


COMMANDS = {"figure4": cmd_figure4, "figure56": cmd_figure56, "figure7": cmd_figure7}
