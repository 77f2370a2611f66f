"""Sample renders of the 3-D arms until the render command takes ``--arm``: arm_4dof and arm_7dof each
moving on a straight joint-space line between two postures, the goal at the last posture's hand.

    MUJOCO_GL=egl python scripts/render_3d_samples.py [OUT_DIR]   (default renders/)

writes ``arm_4dof.{png,mp4,gif}`` and ``arm_7dof.{png,mp4,gif}``: the PNG is the frame two thirds of the
way, the MP4 640x480 at 30 fps, the GIF 320x240 at 15 fps. The arms are read from this checkout's
``models/``.
"""

import sys
from pathlib import Path

import numpy as np

from tasks import render
from tasks.physics import hand_positions, load_physics

ROOT = Path(__file__).resolve().parents[1]
#: start and end posture (degrees) per arm: big movements across the perspective camera's view
MOVES = {"arm_4dof": ([34, 87, 84, -12], [22, 1, 30, 6]),
         "arm_7dof": ([60, -20, 20, 80, 30, 0, 0], [40, 80, -20, 60, -30, 20, 10])}


def main(out: Path, steps: int = 60) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, (start, end) in MOVES.items():
        physics = load_physics(ROOT / "models" / f"{name}.xml")
        postures = np.linspace(start, end, steps)
        goal = hand_positions(postures[-1:], physics=physics)[0]
        frames = render.render_trajectory(postures, goal, fps=30, hold_s=0.7, label=name, arm=physics)
        render.write_png(frames[2 * steps // 3], out / f"{name}.png")
        render.write_video(frames, out / f"{name}.mp4", fps=30)
        render.write_gif(frames[::2], out / f"{name}.gif", fps=15, scale=0.5, colors=96)
        print(*(out / f"{name}.{ext}" for ext in ("png", "mp4", "gif")))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "renders")
