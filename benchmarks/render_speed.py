"""Rendering speed of ``tasks.render``: frames per second, MP4 encoding time, and what rendering the
78 suite tests' videos costs on this machine.

Run with the project venv (needs EGL; on a machine without a GPU Mesa's software llvmpipe)::

    PYTHONPATH=. .venv/bin/python benchmarks/render_speed.py [--frames 150] [--width 640 --height 480]
        [--json benchmarks/results/render_speed.json]

What is timed, per configuration (the model's 4x multisampling on, and off as with ``--fast``; the
full size and a montage tile of the 78-test montage):

- render: ``Renderer.frame`` of a moving arm (a straight joint-space sweep over ``--frames`` steps) with
  the goal ring, the hand's trace so far and the caption burned in, frames kept in memory;
- encode: ``write_video`` of those frames to H.264 MP4 (ffmpeg from imageio-ffmpeg), alone;
- stream: rendering straight into the encoder, as ``xcsf-arm render`` does (the two overlap: ffmpeg is
  another process).

The estimate for the 78 tests takes the frame counts from an oracle run of the suite (true Jacobian:
the shortest runs a controller can make) and from an assumed mean of 100 and 300 steps per test (what
learned models take), with the render command's 1 s hold at 30 fps, at the streamed rate.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np

from tasks import render


def _sweep(n):
    """A moving arm: n postures on a straight joint-space line across most of the ranges."""
    return np.linspace([-40.0, 20.0, 0.0], [120.0, 130.0, 120.0], n)


def _time_config(width, height, n_frames, antialias):
    traj = _sweep(n_frames)
    goal = [-1.0, 2.0]
    with render.Renderer(width, height, antialias=antialias) as r:
        from tasks.physics import hand_positions

        hands = hand_positions(traj, physics=r.physics)
        r.frame(traj[0], goal, hands[:1], "warm-up")  # first frame compiles shaders
        t0 = time.perf_counter()
        frames = [r.frame(traj[k], goal, hands[:k + 1],
                          render.default_caption(7, k, n_frames - 1, float(np.linalg.norm(hands[k] - goal))))
                  for k in range(n_frames)]
        t_render = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            render.write_video(frames, Path(tmp) / "a.mp4", fps=30)
            t_encode = time.perf_counter() - t0
            size = (Path(tmp) / "a.mp4").stat().st_size

            def stream():
                for k in range(n_frames):
                    yield r.frame(traj[k], goal, hands[:k + 1], f"test 7\nstep {k}")

            t0 = time.perf_counter()
            render.write_video(stream(), Path(tmp) / "b.mp4", fps=30)
            t_stream = time.perf_counter() - t0
    return {"width": width, "height": height, "antialias": antialias, "frames": n_frames,
            "render_fps": n_frames / t_render, "encode_s": t_encode, "encode_fps": n_frames / t_encode,
            "stream_fps": n_frames / t_stream, "mp4_bytes": size}


def _suite_frames(fps=30.0, hold_s=1.0):
    """Frame counts of the 78 tests' videos as the render command makes them, from an oracle run."""
    from tasks import closed_loop, reaching

    _, records = closed_loop.run_suite(None, "oracle", reaching.suite_tests(0.3))
    steps = [r["steps"] for r in records]
    return steps, sum(render.trajectory_frame_count(s + 1, 1, fps, hold_s) for s in steps)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=150, help="frames per timing (default 150)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--tile", default="156x156", help="montage tile size WxH (78 tests: 12 columns of square "
                                                      "tiles within 1920 px: 156x156)")
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args(argv)
    try:
        gl = render.gl_backend_check()
    except render.RenderUnavailable as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    tw, th = (int(v) for v in args.tile.lower().split("x"))
    print(f"GL: {gl}; {os.cpu_count()} CPU cores; {platform.processor() or platform.machine()}")
    rows = []
    for (w, h) in ((args.width, args.height), (tw, th)):
        for aa in (True, False):
            rows.append(_time_config(w, h, args.frames, aa))
    print()
    print(f"{'size':>9} {'anti-alias':>10} {'render fps':>10} {'encode s':>8} {'encode fps':>10} "
          f"{'stream fps':>10} {'MP4 kB':>7}")
    for r in rows:
        print(f"{r['width']:>4}x{r['height']:<4} {'4x MSAA' if r['antialias'] else 'off':>10} "
              f"{r['render_fps']:>10.1f} {r['encode_s']:>8.2f} {r['encode_fps']:>10.0f} {r['stream_fps']:>10.1f} "
              f"{r['mp4_bytes'] / 1e3:>7.0f}")

    steps, oracle_frames = _suite_frames()
    full = {aa: next(r for r in rows if r["width"] == args.width and r["antialias"] == aa) for aa in (True, False)}
    tile = next(r for r in rows if r["width"] == tw and r["antialias"])
    print()
    print(f"78 tests' videos at {args.width}x{args.height}, 30 fps, 1 s hold (render + encode, streamed):")
    print(f"{'steps per test':>22} {'frames':>7} {'4x MSAA min':>11} {'--fast min':>10} {'montage min':>11}")
    estimates = []
    for label, frames in ((f"oracle, mean {np.mean(steps):.0f}", oracle_frames),
                          ("assumed mean 100", 78 * (101 + 30)), ("assumed mean 300", 78 * (301 + 30))):
        est = {"case": label, "frames": frames,
               "minutes": frames / full[True]["stream_fps"] / 60,
               "minutes_fast": frames / full[False]["stream_fps"] / 60,
               "montage_minutes": frames / tile["stream_fps"] / 60}
        estimates.append(est)
        print(f"{label:>22} {frames:>7} {est['minutes']:>11.1f} {est['minutes_fast']:>10.1f} "
              f"{est['montage_minutes']:>11.1f}")
    print("(montage: every test's frames again as tiles, on top of the per-test videos)")
    if args.json:
        path = Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"gl": gl, "cpus": os.cpu_count(), "rows": rows, "estimates": estimates},
                                   indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
