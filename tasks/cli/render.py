"""The render commands of ``xcsf-arm`` (``tasks.cli.main`` adds them with ``add_render_parser``):
``render``, ``conditions`` and ``jacobians`` (the paper's Figure 7 is ``xcsf-experiments figure7``).
Their default outputs are under ``renders/``, where the curated renders the README shows live
(``renders/README.md``).

- ``render --model MODEL --method M [--tests FILE | --test N ...] [--results FILE] --out DIR``: runs the
  chosen tests (default: all 78 of the test border) through the reaching suite and writes
  ``DIR/test_NN.mp4`` per test (``--gif``: also ``test_NN.gif``, small), ``DIR/results.json`` and with
  ``--montage`` ``DIR/montage.mp4`` and ``DIR/montage.png`` (all tests side by side). ``--results``
  renders the trajectories of a saved suite run instead of running the tests again.
- ``conditions --model MODEL [MODEL2] --out PNG``: the conditions projected onto joint pairs at 20%
  (two models: e.g. before and after compaction, one row each).
- ``jacobians --model MODEL --out PNG``: learned vs true local Jacobians as arrows over the workspace.

Exit codes as every command (``tasks.cli._args``): 0 done; 2 with one line on stderr for rendering
unavailable (no EGL) or bad input (unreadable model or tests file, unknown method, ...).
"""

from __future__ import annotations

import sys
from pathlib import Path

from tasks.cli._args import UsageError, add_arm_option, add_plant_options, plant_kwargs, plant_meta
from tasks.cli._inputs import (
    arm_for,
    arm_meta,
    input_files,
    load_model_for,
    out_file,
    out_folder,
    postures_of,
    records_from_results,
    run_tests,
)
from tasks.methods import METHODS, get_method

__all__ = ["COMMANDS", "add_reach_options", "add_render_parser", "run_render", "picture_path"]

COMMANDS = ("render", "conditions", "jacobians")


# --------------------------------------------------------------------------------------------------
# parsers


def add_reach_options(p, model_required=False):
    p.add_argument("--model", help="forward model file (from 'xcsf-arm train'); not needed for --method oracle",
                   required=model_required)
    p.add_argument("--method", default="transpose",
                   help=f"control method: {', '.join(METHODS)} (default transpose)")
    p.add_argument("--test-border", type=float, default=0.3, help="test border of the 78 suite tests (default 0.3)")
    add_plant_options(p)
    p.add_argument("--results", help="a results JSON of a suite run (tasks.results.save_results): render its "
                                     "trajectories instead of running the tests")


def add_render_parser(subparsers) -> None:
    """Adds the render, conditions and jacobians subcommands to an argparse subparsers object.
    Each sets ``render_command`` and ``func`` (= ``run_render``) in the parsed namespace."""
    p = subparsers.add_parser("render", help="MP4/GIF videos of reaching tests (off-screen, EGL)",
                              description="Runs reaching tests and renders each to an MP4: the arm moving, the "
                                          "goal, the hand's path, a caption. Needs EGL (Mesa's on a CPU).")
    add_reach_options(p)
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
    p.add_argument("--fps", type=float, default=None,
                   help="video frame rate (default 30; the continuous plant's: its control rate up to 60, so the "
                        "video plays in the simulation's real time)")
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


def picture_path(path: Path, args=None) -> None:
    """The one output check (``out_file``) of a picture file, before work: never one of the inputs
    of ``args`` (``input_files``)."""
    out_file(path, "--out", inputs=input_files(args) if args is not None else ())


def _select_tests(args, arm=None):
    from tasks import reaching

    if not 0 <= args.test_border < 0.5:
        raise UsageError(f"--test-border must be in [0, 0.5), got {args.test_border}")
    if args.tests:
        try:
            return reaching.load_tests(args.tests, arm=arm)
        except (ValueError, OSError) as e:
            raise UsageError(str(e)) from None
    tests = reaching.suite_tests(args.test_border, arm)
    chosen = args.test
    if chosen:
        bad = [i for i in chosen if not 0 <= i < len(tests)]
        if bad:
            raise UsageError(f"--test {bad[0]}: suite tests are numbered 0..{len(tests) - 1}")
        tests = [tests[i] for i in dict.fromkeys(chosen)]
    return tests


# --------------------------------------------------------------------------------------------------
# commands

#: What ``render`` writes into its folder.
RENDER_WRITES = ("results.json", "test_*.mp4", "test_*.gif", "montage.mp4", "montage.png", "montage.gif")


def _cmd_render(args) -> int:
    from tasks import render

    get_method(args.method)  # ValueError naming the valid methods
    if args.stride < 1 or (args.fps is not None and args.fps <= 0) or args.hold < 0 or args.gif_fps <= 0:
        raise UsageError("--stride must be >= 1, --fps and --gif-fps > 0, --hold >= 0")
    out = out_folder(args.out, writes=RENDER_WRITES, inputs=input_files(args))  # before any work
    renderer_name = render.gl_backend_check()  # fail before running anything
    if args.results and args.tests:
        raise UsageError("--results and --tests exclude each other (--test N picks tests of the results file)")
    if args.results:
        records, method, meta = records_from_results(args.results, args.test)
        method = method or args.method
        arm = arm_for(args, meta=meta)
        out_folder(args.out, writes=RENDER_WRITES, inputs=input_files(args, arm))
        out.mkdir(parents=True, exist_ok=True)
    else:
        model = load_model_for(args.model, args.method)
        arm = arm_for(args, model)
        out_folder(args.out, writes=RENDER_WRITES, inputs=input_files(args, arm, suite=True))
        tests = _select_tests(args, arm)
        summary, records = run_tests(args.method, tests, model, plant_kwargs(args), args.max_steps, arm=arm)
        method = args.method
        from tasks import results

        out.mkdir(parents=True, exist_ok=True)
        results.save_results(out / "results.json", summary, records,
                             meta={"method": args.method, "model": args.model, "test_border": args.test_border,
                                   **plant_meta(args), **arm_meta(arm)})
    args.arm = arm
    args.period_s = _control_period(records)
    if args.fps is None:
        args.fps = 30.0 if args.period_s is None else min(60.0, 1.0 / args.period_s)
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


def _control_period(records) -> float | None:
    """The continuous plant's control period of the records (their simulated time per step), None
    for step-based records; UsageError for records of different periods."""
    periods = {round(r["time_s"] / r["steps"], 12) for r in records if r.get("time_s") is not None and r["steps"]}
    if len(periods) > 1:
        raise UsageError(f"the records come from different control rates ({sorted(periods)} s per step)")
    return periods.pop() if periods else None


def _render_videos(args, records, method, out: Path, progress: bool):
    import numpy as np
    from PIL import Image

    from tasks import render

    total = sum(render.trajectory_frame_count(len(postures_of(r)), args.stride, args.fps, args.hold, args.period_s)
                for r in records)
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
                            postures_of(rec), rec["goal"], idx, fps=args.fps, stride=args.stride,
                            hold_s=args.hold, renderer=r, label=method, hand_path=rec.get("hand_path"),
                            period_s=args.period_s)):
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
    lengths = [render.trajectory_frame_count(len(postures_of(r)), args.stride, args.fps, args.hold, args.period_s)
               for r in records]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max(lengths), desc="montage", unit="frame", file=sys.stderr)
    last = None
    with render.Renderer(tile_w, tile_h, antialias=not args.fast, font_size=max(10, round(tile_h / 26)),
                         arm=args.arm, camera=args.camera or render.AUTO_CAMERA) as r:
        radius = render.default_success_radius(args.arm)

        period = args.period_s

        def short(idx):  # the test, the clock in continuous time, the distance or 'reached'
            clock = (lambda k: "") if period is None else (lambda k: f"  {k * period:4.2f} s")
            return lambda k, n_steps, d: f"{idx}{clock(k)}  " + ("reached" if d <= radius else f"{d:.2f}")

        sources = [render.iter_trajectory_frames(postures_of(rec), rec["goal"], int(rec["index"]), fps=args.fps,
                                                 stride=args.stride, hold_s=args.hold, renderer=r,
                                                 period_s=args.period_s,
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


def _model_title(path, model):
    s = model.xcsf.summary()
    state = "compacting" if s.get("compacting") else "learning"
    return f"{Path(path).name}, {model.n_iter} iterations ({state})"


def _cmd_conditions(args) -> int:
    if len(args.model) > 2:
        raise UsageError("--model takes one or two files")
    models = [load_model_for(p) for p in args.model]
    pops = [m.xcsf.classifiers() for m in models]
    titles = args.titles or [_model_title(p, m) for p, m in zip(args.model, models)]
    out = Path(args.out)
    picture_path(out, args)
    from tasks.plots.arm import plot_conditions

    plot_conditions(pops, out, scale=args.scale, titles=titles)
    print(out)
    return 0


def _cmd_jacobians(args) -> int:
    if args.grid < 2:
        raise UsageError("--grid must be >= 2")
    model = load_model_for(args.model)
    out = Path(args.out)
    picture_path(out, args)
    from tasks.experiments.jacobian_field import check_paper_model, jacobian_field
    from tasks.plots.arm import plot_jacobian_field

    check_paper_model(model)
    hands, learned, true, wrist = jacobian_field(model.jacobians, n=args.grid, wrist_deg=args.wrist,
                                                 border=args.border)
    plot_jacobian_field(hands, learned, true, out, wrist_deg=wrist, arrow_deg=args.arrow_deg)
    print(out)
    return 0


_HANDLERS = {"render": _cmd_render, "conditions": _cmd_conditions, "jacobians": _cmd_jacobians}


def run_render(args) -> int:
    """Runs a parsed render/conditions/jacobians command; returns the exit code (errors are
    raised, for ``tasks.cli._args.run_command`` to report in one line)."""
    from tasks.render.gl import check_environment

    check_environment()  # MUJOCO_GL=egl if unset, other backends refused, before MuJoCo is imported
    if args.render_command != "render":
        picture_path(Path(args.out), args)  # the picture's path is checked before any work
    return _HANDLERS[args.render_command](args)
