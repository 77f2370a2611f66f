"""The render commands of ``xcsf-arm`` (``tasks.cli.main`` adds them with ``add_render_parser``):
``render``, ``figure7``, ``conditions`` and ``jacobians``. Their default outputs are under
``renders/``, where the curated renders the README shows live (``renders/README.md``).

- ``render --model MODEL --method M [--tests FILE | --test N ...] [--results FILE] --out DIR``: runs the
  chosen tests (default: all 78 of the test border) through the reaching suite and writes
  ``DIR/test_NN.mp4`` per test (``--gif``: also ``test_NN.gif``, small), ``DIR/results.json`` and with
  ``--montage`` ``DIR/montage.mp4`` and ``DIR/montage.png`` (all tests side by side). ``--results``
  renders the trajectories of a saved suite run instead of running the tests again.
- ``figure7 --model MODEL --method M --out PNG``: the Figure 7 still (inner and outer goals).
- ``conditions --model MODEL [MODEL2] --out PNG``: the conditions projected onto joint pairs at 20%
  (two models: e.g. before and after compaction, one row each).
- ``jacobians --model MODEL --out PNG``: learned vs true local Jacobians as arrows over the workspace.

Exit codes as every command (``tasks.cli._args``): 0 done; 2 with one line on stderr for rendering
unavailable (no EGL) or bad input (unreadable model or tests file, unknown method, ...).
"""

from __future__ import annotations

import sys
from pathlib import Path

from control.methods import METHODS, get_method
from tasks.modes import PLANT_MODES
from tasks.cli._args import UsageError, add_arm_option

__all__ = ["COMMANDS", "add_render_parser", "run_render"]

COMMANDS = ("render", "figure7", "conditions", "jacobians")
_GOAL_NAMES = ("low", "centre", "high")  # suite goal order: all-low, all-centre, all-high posture


# --------------------------------------------------------------------------------------------------
# parsers


def _add_reach_options(p, model_required=False):
    p.add_argument("--model", help="forward model file (from 'xcsf-arm train'); not needed for --method oracle",
                   required=model_required)
    p.add_argument("--method", default="transpose",
                   help=f"control method: {', '.join(METHODS)} (default transpose)")
    p.add_argument("--test-border", type=float, default=0.3, help="test border of the 78 suite tests (default 0.3)")
    p.add_argument("--plant", choices=PLANT_MODES, default="kinematic", help="plant mode")
    p.add_argument("--max-steps", type=int, default=1000, help="step budget per test (default 1000)")
    p.add_argument("--results", help="a results JSON of a suite run (tasks.results.save_results): render its "
                                     "trajectories instead of running the tests")


def add_render_parser(subparsers) -> None:
    """Adds the render, figure7, conditions and jacobians subcommands to an argparse subparsers object.
    Each sets ``render_command`` and ``func`` (= ``run_render``) in the parsed namespace."""
    p = subparsers.add_parser("render", help="MP4/GIF videos of reaching tests (off-screen, EGL)",
                              description="Runs reaching tests and renders each to an MP4: the arm moving, the "
                                          "goal, the hand's path, a caption. Needs EGL (Mesa's on a CPU).")
    _add_reach_options(p)
    add_arm_option(p, "the model's or the results file's arm (else the paper's planar arm)")
    p.add_argument("--camera", default=None, help="camera of the arm's model (default: overhead for a planar arm, "
                                                  "perspective for a 3-D one)")
    sel = p.add_mutually_exclusive_group()
    sel.add_argument("--tests", help="tests JSON file (list of {start, goal}); default: the 78 suite tests")
    sel.add_argument("--test", type=int, action="append", metavar="N",
                     help="suite test index 0..77 (repeat for more)")
    p.add_argument("--out", default="renders/videos", help="output folder (created)")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--stride", type=int, default=1, help="render every N-th step (the last is always shown)")
    p.add_argument("--hold", type=float, default=1.0, help="seconds the last frame is held (default 1)")
    p.add_argument("--gif", action="store_true", help="also write a small GIF per test (and of the montage)")
    p.add_argument("--gif-width", type=int, default=320, help="GIF width in pixels (default 320)")
    p.add_argument("--gif-fps", type=float, default=15.0, help="GIF frame rate (frames are dropped to match)")
    p.add_argument("--montage", action="store_true", help="also montage.mp4 and montage.png: all tests side by side")
    p.add_argument("--montage-cols", type=int, default=None, help="montage columns (default: about 4:3)")
    p.add_argument("--montage-width", type=int, default=1920, help="montage width limit in pixels (default 1920)")
    p.add_argument("--no-videos", action="store_true", help="skip the per-test videos (e.g. only --montage)")
    p.add_argument("--fast", action="store_true", help="no anti-aliasing: about 2x faster, jagged edges")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(render_command="render", func=run_render)

    p = subparsers.add_parser("figure7", help="Figure 7 still: arm postures along trajectories (PNG)",
                              description="Runs the tests of the inner goal (all-centre posture) and the outer "
                                          "goals (all-low, all-high) and draws each trajectory's postures, "
                                          "the final one thicker. No GL needed.")
    _add_reach_options(p)
    p.add_argument("--goals", nargs="+", choices=_GOAL_NAMES, default=["centre", "low", "high"],
                   help="goals to show, one panel each (default: centre low high)")
    p.add_argument("--per-goal", type=int, default=6, help="trajectories per goal, spread over the 26 starts "
                                                            "(default 6; 26 = all)")
    p.add_argument("--out", default="renders/figure7.png", help="PNG file")
    p.set_defaults(render_command="figure7", func=run_render)

    p = subparsers.add_parser("conditions", help="classifier conditions projected onto joint pairs (PNG)",
                              description="Each classifier's ellipsoid projected onto the pairs of posture "
                                          "dimensions at 20%% of its size (the paper's Figures 1 and 3). Two "
                                          "models (e.g. before/after compaction): one row each.")
    p.add_argument("--model", nargs="+", required=True, help="one or two model files")
    p.add_argument("--titles", nargs="+", help="row titles (default: from the models)")
    p.add_argument("--scale", type=float, default=0.2, help="drawn size relative to the real one (default 0.2)")
    p.add_argument("--out", default="renders/conditions.png", help="PNG file")
    p.set_defaults(render_command="conditions", func=run_render)

    p = subparsers.add_parser("jacobians", help="learned vs true local Jacobians as arrows (PNG)",
                              description="Over a grid of shoulder x elbow postures (wrist fixed), arrows of "
                                          "the hand displacement per joint from the model's match set, next "
                                          "to the true Jacobian's.")
    p.add_argument("--model", required=True, help="model file")
    p.add_argument("--grid", type=int, default=7, help="grid points per joint (default 7)")
    p.add_argument("--wrist", type=float, default=None, help="wrist angle in degrees (default: range centre)")
    p.add_argument("--border", type=float, default=0.1, help="grid stays this fraction inside the ranges")
    p.add_argument("--arrow-deg", type=float, default=10.0, help="arrows show this many degrees of joint change")
    p.add_argument("--out", default="renders/jacobians.png", help="PNG file")
    p.set_defaults(render_command="jacobians", func=run_render)


# --------------------------------------------------------------------------------------------------
# helpers


def _load_model(path, method=None):
    if method is not None and not get_method(method).needs_model and not path:
        return None
    if not path:
        raise UsageError(f"--model is needed for method {method!r} (only methods on the true Jacobian, "
                         "e.g. 'oracle', run without one)")
    from tasks.inverse_model import load_arm_model

    try:  # the method's kind of model; the pictures without a method draw a forward model
        return load_arm_model(path, "forward" if method is None else get_method(method).model_kind)
    except (ValueError, OSError) as e:  # ModelLoadError is a ValueError
        raise UsageError(f"cannot load model: {e}") from None


def _parent_dir(path: Path) -> None:
    """The one output check (``xcsf._files.check_output_file``) of a picture file, before work."""
    from xcsf._files import check_output_file

    check_output_file(path, "--out")


def _render_arm(args, model=None, meta=None):
    """The arm to render: --arm, else the model's, else the results file's (its meta 'arm'), else the
    paper's (None)."""
    if getattr(args, "arm", None) is not None:
        return args.arm
    if model is not None:
        path = model.arm_path()
        if path is None:
            raise UsageError(f"the model's arm file {model.arm_record['file']} is not there: give it with --arm")
        return None if path.name == "planar_arm.xml" and not Path(model.arm_record["file"]).is_absolute() else path
    name = (meta or {}).get("arm")
    if name and name != "planar_arm.xml":
        from tasks.cli._args import arm_file

        return arm_file(name)
    return None


def _select_tests(args, arm=None):
    from tasks import reaching

    if not 0 <= args.test_border < 0.5:
        raise UsageError(f"--test-border must be in [0, 0.5), got {args.test_border}")
    if getattr(args, "tests", None):
        try:
            return reaching.load_tests(args.tests, arm=arm)
        except (ValueError, OSError) as e:
            raise UsageError(str(e)) from None
    tests = reaching.suite_tests(args.test_border, arm)
    chosen = getattr(args, "test", None)
    if chosen:
        bad = [i for i in chosen if not 0 <= i < len(tests)]
        if bad:
            raise UsageError(f"--test {bad[0]}: suite tests are numbered 0..{len(tests) - 1}")
        tests = [tests[i] for i in dict.fromkeys(chosen)]
    return tests


def _records_from_results(path, indices=None):
    from tasks import results

    try:
        data = results.load_results(path)
    except ValueError as e:
        raise UsageError(str(e)) from None
    records = list(data.get("tests") or [])
    meta = data.get("meta") or {}
    if indices:
        by_index = {int(r["index"]): r for r in records}
        missing = [i for i in indices if i not in by_index]
        if missing:
            raise UsageError(f"{path}: has no test {missing[0]}")
        records = [by_index[i] for i in dict.fromkeys(indices)]
    if not records:
        raise UsageError(f"{path}: no test records")
    return records, data.get("summary", {}).get("method"), meta


def _run_tests(args, tests, model, stream=None, arm=None):
    from tasks import closed_loop, results

    stream = stream or sys.stdout
    try:
        summary, records = closed_loop.run_suite(model, args.method, tests, plant_mode=args.plant,
                                                 max_steps=args.max_steps, arm=arm)
    except (ValueError, TypeError) as e:
        raise UsageError(str(e)) from None
    stream.write(results.format_table([summary]) + "\n")
    stream.flush()
    return summary, records


def _postures(record):
    for key in ("postures", "trajectory_deg", "trajectory"):
        if key in record:
            return record[key]
    raise UsageError(f"test record {record.get('index')} has no joint-angle trajectory ('postures')")


# --------------------------------------------------------------------------------------------------
# commands


def _cmd_render(args) -> int:
    from tasks import render

    get_method(args.method)  # ValueError naming the valid methods
    if args.stride < 1 or args.fps <= 0 or args.hold < 0 or args.gif_fps <= 0:
        raise UsageError("--stride must be >= 1, --fps and --gif-fps > 0, --hold >= 0")
    from xcsf._files import check_output_folder

    out = check_output_folder(args.out, "--out")  # before any work
    renderer_name = render.gl_backend_check()  # fail before running anything
    if args.results and args.tests:
        raise UsageError("--results and --tests exclude each other (--test N picks tests of the results file)")
    if args.results:
        records, method, meta = _records_from_results(args.results, args.test)
        method = method or args.method
        arm = _render_arm(args, meta=meta)
        out.mkdir(parents=True, exist_ok=True)
    else:
        model = _load_model(args.model, args.method)
        arm = _render_arm(args, model)
        tests = _select_tests(args, arm)
        summary, records = _run_tests(args, tests, model, arm=arm)
        method = args.method
        from tasks import results

        out.mkdir(parents=True, exist_ok=True)
        results.save_results(out / "results.json", summary, records,
                             meta={"method": args.method, "model": args.model, "test_border": args.test_border,
                                   "plant": args.plant, "arm": Path(arm).name if arm is not None else "planar_arm.xml"})
    args.arm = arm
    progress = not args.no_progress
    print(f"rendering {len(records)} test(s) at {args.width}x{args.height} with {renderer_name}", file=sys.stderr)
    written = []
    if not args.no_videos:
        written += _render_videos(args, records, method, out, progress)
    if args.montage:
        written += _render_montage(args, records, out, progress)
    for w in written:
        print(w)
    return 0


def _render_videos(args, records, method, out: Path, progress: bool):
    import numpy as np
    from PIL import Image

    from tasks import render

    total = sum(render.trajectory_frame_count(len(_postures(r)), args.stride, args.fps, args.hold) for r in records)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, desc="rendering", unit="frame", file=sys.stderr)
    gif_every = max(1, round(args.fps / args.gif_fps))
    written = []
    try:
        with render.Renderer(args.width, args.height, antialias=not args.fast, arm=args.arm,
                             camera=args.camera or render.AUTO_CAMERA) as r:
            for rec in records:
                idx = int(rec["index"])
                gif_frames = []

                def frames():
                    for k, f in enumerate(render.iter_trajectory_frames(
                            _postures(rec), rec["goal"], idx, fps=args.fps, stride=args.stride,
                            hold_s=args.hold, renderer=r, label=method, hand_path=rec.get("hand_path"))):
                        if args.gif and k % gif_every == 0:
                            im = Image.fromarray(f)
                            scale = args.gif_width / im.width
                            gif_frames.append(np.asarray(im.resize(
                                (args.gif_width, max(2, round(im.height * scale))), Image.Resampling.LANCZOS)))
                        if bar is not None:
                            bar.update(1)
                        yield f

                path = out / f"test_{idx:02d}.mp4"
                render.write_video(frames(), path, fps=args.fps)
                written.append(str(path))
                if args.gif:
                    gpath = out / f"test_{idx:02d}.gif"
                    render.write_gif(gif_frames, gpath, fps=args.fps / gif_every)
                    written.append(str(gpath))
    finally:
        if bar is not None:
            bar.close()
    return written


def _render_montage(args, records, out: Path, progress: bool):
    import math

    import numpy as np

    from tasks import render

    n = len(records)
    # square tiles (the floor is square: a 4:3 frame is a quarter black margin), a grid of about 16:9
    cols = args.montage_cols or max(1, math.ceil(math.sqrt(n * 16 / 9)))
    cols = min(cols, n)
    gap = 2
    tile = min(args.height, (args.montage_width - gap * (cols + 1)) // cols)
    tile_w = tile_h = max(16, tile - tile % 2)
    lengths = [render.trajectory_frame_count(len(_postures(r)), args.stride, args.fps, args.hold) for r in records]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max(lengths), desc="montage", unit="frame", file=sys.stderr)
    last = None
    with render.Renderer(tile_w, tile_h, antialias=not args.fast, font_size=max(10, round(tile_h / 26)),
                         arm=args.arm, camera=args.camera or render.AUTO_CAMERA) as r:
        radius = render.default_success_radius(args.arm)

        def short(idx):
            return lambda k, n_steps, d: f"{idx}  " + ("reached" if d <= radius else f"{d:.2f}")

        sources = [render.iter_trajectory_frames(_postures(rec), rec["goal"], int(rec["index"]), fps=args.fps,
                                                 stride=args.stride, hold_s=args.hold, renderer=r,
                                                 caption=short(int(rec["index"])), hand_path=rec.get("hand_path"))
                   for rec in records]

        gif_every = max(1, round(args.fps / args.gif_fps))
        gif_frames = []

        def frames():
            nonlocal last
            for k, f in enumerate(render.iter_montage(sources, cols, tile_w, gap, max_width=10 ** 6)):
                last = f
                if args.gif and k % gif_every == 0:
                    gif_frames.append(f.copy())
                if bar is not None:
                    bar.update(1)
                yield f

        path = out / "montage.mp4"
        try:
            render.write_video(frames(), path, fps=args.fps)
        finally:
            if bar is not None:
                bar.close()
    png = out / "montage.png"
    render.write_png(np.asarray(last), png)
    written = [str(path), str(png)]
    if args.gif:  # the montage as a GIF, each tile about --gif-width wide
        gif = out / "montage.gif"
        render.write_gif(gif_frames, gif, fps=args.fps / gif_every, scale=min(1.0, args.gif_width / tile_w))
        written.append(str(gif))
    return written


def _cmd_figure7(args) -> int:
    get_method(args.method)  # ValueError naming the valid methods
    if not 1 <= args.per_goal <= 26:
        raise UsageError("--per-goal must be in 1..26")
    if args.results:
        records, _ = _records_from_results(args.results)
    else:
        import numpy as np

        from tasks import reaching

        if not 0 <= args.test_border < 0.5:
            raise UsageError(f"--test-border must be in [0, 0.5), got {args.test_border}")
        tests = reaching.suite_tests(args.test_border)
        picks = np.unique(np.linspace(0, 25, args.per_goal).round().astype(int))
        chosen = [tests[_GOAL_NAMES.index(g) * 26 + int(k)] for g in args.goals for k in picks]
        _, records = _run_tests(args, chosen, _load_model(args.model, args.method))
    # panels in the order of --goals, whichever way the records came
    goals_xy = _suite_goals(args.test_border)
    trajs, goals, titles = [], [], []
    titles_by = {"centre": "inner goal (all-centre posture)", "low": "outer goal (all-low posture)",
                 "high": "outer goal (all-high posture)"}
    import numpy as np

    for g in args.goals:
        members = [rec for rec in records if np.linalg.norm(np.asarray(rec["goal"]) - goals_xy[g]) < 1e-6]
        if args.results:
            members = members[:: max(1, round(len(members) / args.per_goal))][:args.per_goal] if members else []
        if not members:
            continue
        n_ok = sum(1 for m in members if m.get("success"))
        titles.append(f"{titles_by[g]}, {n_ok}/{len(members)} reached")
        for m in members:
            trajs.append(_postures(m))
            goals.append(m["goal"])
    if not trajs:
        raise UsageError("no trajectories for the chosen goals (a --results file of other tests?)")
    out = Path(args.out)
    _parent_dir(out)
    sup = f"method {args.method}, test border {args.test_border:g}" + (f", model {Path(args.model).name}"
                                                                       if args.model else "")
    from tasks.arm import joint_positions
    from tasks.plots.arm import figure7

    figure7([joint_positions(t) for t in trajs], goals, out, titles=titles, suptitle=sup)
    print(out)
    return 0


def _suite_goals(border):
    from tasks import reaching

    tests = reaching.suite_tests(border)
    return {name: tests[i * 26].goal for i, name in enumerate(_GOAL_NAMES)}


def _model_title(path, model):
    s = model.xcsf.summary()
    state = "compacting" if s.get("compacting") else "learning"
    return f"{Path(path).name}, {model.n_iter} iterations ({state})"


def _cmd_conditions(args) -> int:
    if len(args.model) > 2:
        raise UsageError("--model takes one or two files")
    models = [_load_model(p) for p in args.model]
    pops = [m.xcsf.classifiers() for m in models]
    titles = args.titles or [_model_title(p, m) for p, m in zip(args.model, models)]
    out = Path(args.out)
    _parent_dir(out)
    from tasks.plots.arm import plot_conditions

    plot_conditions(pops, out, scale=args.scale, titles=titles)
    print(out)
    return 0


def _cmd_jacobians(args) -> int:
    if args.grid < 2:
        raise UsageError("--grid must be >= 2")
    model = _load_model(args.model)
    out = Path(args.out)
    _parent_dir(out)
    from tasks.forward_model import jacobian_field
    from tasks.plots.arm import plot_jacobian_field

    hands, learned, true, wrist = jacobian_field(model, n=args.grid, wrist_deg=args.wrist, border=args.border)
    plot_jacobian_field(hands, learned, true, out, wrist_deg=wrist, arrow_deg=args.arrow_deg)
    print(out)
    return 0


_HANDLERS = {"render": _cmd_render, "figure7": _cmd_figure7, "conditions": _cmd_conditions,
             "jacobians": _cmd_jacobians}


def run_render(args) -> int:
    """Runs a parsed render/figure7/conditions/jacobians command; returns the exit code (errors are
    raised, for ``tasks.cli._args.run_command`` to report in one line)."""
    from tasks.render.gl import check_environment

    check_environment()  # MUJOCO_GL=egl if unset, other backends refused, before MuJoCo is imported
    if args.render_command != "render":
        _parent_dir(Path(args.out))  # the picture's path is checked before any work
    return _HANDLERS[args.render_command](args)
