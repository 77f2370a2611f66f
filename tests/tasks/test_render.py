"""Off-screen renders (tasks.render, tasks.render_cli).

The rest of the suite imports MuJoCo with MUJOCO_GL=disable in this process, so everything that renders
runs in a subprocess with MUJOCO_GL=egl (one helper run per module writes frames and numbers to a
folder; the checks then run here). Those tests skip, with the reason, when no EGL can be opened here.
The still pictures (matplotlib Agg) and the montage need no GL and run in this process.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from tasks import render

ROOT = Path(__file__).resolve().parents[2]
INSTALL = "apt-get install libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri"


def _env(**extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["MUJOCO_GL"] = "egl"
    env.pop("PYOPENGL_PLATFORM", None)
    env.update(extra)
    return env


def _run(code, *args, timeout=120, **env):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *map(str, args)], cwd=ROOT,
                          env=_env(**env), capture_output=True, text=True, timeout=timeout)


# --------------------------------------------------------------------------------------------------
# one rendering subprocess for the module

_RENDER_JOB = """
import json, sys
from pathlib import Path
import numpy as np
out = Path(sys.argv[1])
from tasks import render
try:
    gl = render.gl_backend_check()
except render.RenderUnavailable as e:
    (out / "result.json").write_text(json.dumps({"unavailable": str(e)}))
    sys.exit(0)
import mujoco
res = {"gl": gl}
with render.Renderer(640, 480) as r:
    m, d = r.physics.model.ptr, r.physics.data.ptr
    posture, goal = [20.0, 60.0, 30.0], [-1.5, -1.2]
    trace = [[2.0, 2.0], [1.8, 2.2], [1.6, 2.3]]
    img = r.frame(posture, goal, trace=trace, caption="test 7\\nstep 3 / 10\\ndistance 1.234")
    np.save(out / "frame.npy", img)
    cam = r.camera_id
    sid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("hand", "target")}
    res["camera"] = {"pos": d.cam_xpos[cam].tolist(), "mat": d.cam_xmat[cam].tolist(),
                     "fovy": float(m.cam_fovy[cam])}
    res["sites"] = {n: {"pos": d.site_xpos[i].tolist(), "size": float(m.site_size[i, 0])} for n, i in sid.items()}
    res["hand_xy"] = r.hand_position().tolist()
    res["moved_target"] = {"pos": d.site_xpos[sid["target"]].tolist()}
    img2 = r.frame(posture, [1.0, -2.5])  # the target elsewhere: its old place must not stay green
    np.save(out / "frame_moved.npy", img2)
    res["moved_target"]["new_pos"] = d.site_xpos[sid["target"]].tolist()

    # a short trajectory: straight joint-space line, 320x240 video and GIF
    traj = np.linspace([-20.0, 30.0, 10.0], [40.0, 90.0, 60.0], 12)
with render.Renderer(320, 240) as small:
    frames = render.render_trajectory(traj, [0.5, 2.0], test_index=3, fps=10, stride=2, hold_s=0.5, renderer=small)
    res["n_frames"] = len(frames)
    res["expected_frames"] = render.trajectory_frame_count(len(traj), stride=2, fps=10, hold_s=0.5)
    res["frame_shape"] = list(frames[0].shape)
    res["n_video"] = render.write_video(frames, out / "t.mp4", fps=10)
    res["n_gif"] = render.write_gif(frames, out / "t.gif", fps=10, scale=0.5)
    np.save(out / "traj_last.npy", frames[-1])
(out / "result.json").write_text(json.dumps(res))
"""


def rendered_result(job, out, *args):
    """Runs a render job in its own process (``_run``) and returns its result.json, with ``dir``;
    skips where the machine has no EGL (the job says so instead of rendering)."""
    proc = _run(job, out, *args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads((out / "result.json").read_text())
    if "unavailable" in res:
        pytest.skip(f"no EGL on this machine: {res['unavailable']}")
    res["dir"] = out
    return res


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    return rendered_result(_RENDER_JOB, tmp_path_factory.mktemp("render"))


def _project(cam, point, width, height):
    """Pixel (col, row) of a world point in MuJoCo's camera: x right, y up, looking along -z;
    vertical field of view fovy."""
    R = np.asarray(cam["mat"]).reshape(3, 3)  # columns: camera axes in world coordinates
    pc = R.T @ (np.asarray(point) - np.asarray(cam["pos"]))
    depth = -pc[2]
    f = (height / 2) / np.tan(np.radians(cam["fovy"]) / 2)
    return width / 2 + f * pc[0] / depth, height / 2 - f * pc[1] / depth, f / depth


def _is_red(px):
    r, g, b = (int(v) for v in px)
    return r > 150 and g < 90 and b < 90


def _is_green(px):
    r, g, b = (int(v) for v in px)
    return g > 130 and r < 110 and b < 110


def test_frame_is_rgb_of_the_requested_size(rendered):
    img = np.load(rendered["dir"] / "frame.npy")
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not blank


@pytest.mark.parametrize("site, colour", [("hand", _is_red), ("target", _is_green)])
def test_sites_project_onto_pixels_of_their_colour(rendered, site, colour):
    img = np.load(rendered["dir"] / "frame.npy")
    s = rendered["sites"][site]
    u, v, px_per_unit = _project(rendered["camera"], s["pos"], 640, 480)
    radius_px = s["size"] * px_per_unit
    assert radius_px >= 2.5, f"the {site} marker is only {radius_px:.1f} px in radius"
    col, row = int(np.floor(u)), int(np.floor(v))
    assert 0 <= row < 480 and 0 <= col < 640
    patch = img[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3)
    assert sum(colour(p) for p in patch) >= 7, (site, (u, v), patch.tolist())
    # the blob of that colour is centred where the projection says
    mask = np.array([[colour(p) for p in r] for r in img[row - 12:row + 13, col - 12:col + 13]])
    rows, cols = np.nonzero(mask)
    assert abs(rows.mean() + row - 12 + 0.5 - v) < 1.5 and abs(cols.mean() + col - 12 + 0.5 - u) < 1.5


def test_the_target_pixel_follows_the_target(rendered):
    img = np.load(rendered["dir"] / "frame_moved.npy")
    cam = rendered["camera"]
    u, v, _ = _project(cam, rendered["moved_target"]["pos"], 640, 480)
    assert not _is_green(img[int(v), int(u)])
    u, v, _ = _project(cam, rendered["moved_target"]["new_pos"], 640, 480)
    assert _is_green(img[int(v), int(u)])


def test_caption_and_trace_are_drawn(rendered):
    img = np.load(rendered["dir"] / "frame.npy").astype(int)
    # caption: light text on a dark box in the top-left corner
    box = img[8:70, 8:150]
    assert (box.min(axis=2) > 200).sum() > 100
    # trace: amber pixels around the given path
    cam = rendered["camera"]
    u, v, _ = _project(cam, [1.8, 2.2, 0.004], 640, 480)
    patch = img[int(v) - 3:int(v) + 4, int(u) - 3:int(u) + 4].reshape(-1, 3)
    assert any(r > 200 and 120 < g < 220 and b < 90 for r, g, b in patch), patch.tolist()


def test_video_reads_back_with_the_right_frame_count_and_size(rendered):
    import imageio_ffmpeg
    import mediapy

    assert rendered["n_frames"] == rendered["expected_frames"] == rendered["n_video"]
    # 12 postures at stride 2: steps 0, 2, ..., 10 and the last (11); 0.5 s hold at 10 fps
    assert rendered["expected_frames"] == 7 + 5
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    video = mediapy.read_video(rendered["dir"] / "t.mp4")
    assert video.shape == (rendered["n_frames"], 240, 320, 3)
    assert video.metadata.fps == pytest.approx(10)
    last = np.load(rendered["dir"] / "traj_last.npy").astype(float)
    assert np.abs(video[-1].astype(float) - last).mean() < 6  # lossy, but the same picture
    assert not list(rendered["dir"].glob(".*tmp*"))  # no temporary files left


def test_gif_writes(rendered):
    from PIL import Image

    with Image.open(rendered["dir"] / "t.gif") as im:
        assert im.format == "GIF" and im.size == (160, 120)
        assert rendered["n_gif"] == rendered["n_frames"]
        # PIL merges the identical hold frames into one longer frame: the total time is what counts
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        assert im.n_frames == rendered["n_frames"] - 5  # the last frame and its 5 repeats: one frame
        assert sum(durations) == rendered["n_frames"] * 100


def test_joint_positions_match_mujoco_bodies():
    from tasks import paper_arm
    from tasks.physics import load_physics

    physics = load_physics()
    posture = [35.0, 70.0, -5.0]
    physics.set_posture(posture)
    d = physics.named.data
    mujoco_pts = np.array([d.xpos["base"][:2], d.xpos["forearm"][:2], d.xpos["hand_limb"][:2],
                           d.site_xpos["hand"][:2]])
    np.testing.assert_allclose(paper_arm.joint_positions(posture), mujoco_pts, atol=1e-9)


def test_importing_render_does_not_import_mujoco():
    proc = _run("""
        import os, sys
        os.environ.pop("MUJOCO_GL", None)
        import tasks.render
        assert "mujoco" not in sys.modules, "tasks.render imported mujoco"
        assert "MUJOCO_GL" not in os.environ
        print("ok")
    """)
    assert proc.returncode == 0 and "ok" in proc.stdout, proc.stderr


# --------------------------------------------------------------------------------------------------
# no EGL: one line, exit 2, no traceback

_HIDE_GL_LIBS = """
import ctypes, ctypes.util, sys
_init = ctypes.CDLL.__init__
def _no_gl(self, name, *a, **k):
    if name and ("EGL" in str(name) or "OpenGL" in str(name)):
        raise OSError(f"{name}: cannot open shared object file: No such file or directory")
    _init(self, name, *a, **k)
ctypes.CDLL.__init__ = _no_gl
_find = ctypes.util.find_library
ctypes.util.find_library = lambda n: None if n in ("EGL", "OpenGL", "GL") else _find(n)
from tasks.cli.main import main
sys.exit(main(sys.argv[1:]))
"""

_CLI = "import sys; from tasks.cli.main import main; sys.exit(main(sys.argv[1:]))"


@pytest.mark.parametrize("how", ["no_vendor_driver", "no_libegl"])
def test_without_egl_render_says_what_to_install_in_one_line(tmp_path, how):
    args = ["render", "--method", "oracle", "--test", "0", "--out", tmp_path / "v", "--no-progress"]
    if how == "no_vendor_driver":  # libglvnd finds no EGL driver: the display cannot be opened
        proc = _run(_CLI, *args, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    else:  # libEGL / libOpenGL absent, as on a machine without the Debian packages
        proc = _run(_HIDE_GL_LIBS, *args)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert INSTALL in lines[0] and "EGL" in lines[0]
    assert not list((tmp_path / "v").glob("*.mp4")) if (tmp_path / "v").exists() else True


def test_render_unavailable_from_the_api(tmp_path):
    proc = _run("""
        from tasks import render
        try:
            render.Renderer(64, 48)
        except render.RenderUnavailable as e:
            print("unavailable:", e)
    """, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("unavailable:") and INSTALL in proc.stdout
    assert len(proc.stdout.strip().splitlines()) == 1


# --------------------------------------------------------------------------------------------------
# the render command end to end (oracle: needs no model)


def test_render_command_writes_videos_gif_montage(tmp_path, rendered):
    import imageio_ffmpeg
    import mediapy

    out = tmp_path / "r"
    proc = _run(_CLI, "render", "--method", "oracle", "--test", "0", "--test", "40", "--width", "160",
                "--height", "120", "--fps", "10", "--hold", "0.3", "--gif", "--montage", "--out", out,
                "--no-progress", timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    names = sorted(p.name for p in out.iterdir())
    assert names == ["montage.gif", "montage.mp4", "montage.png", "results.json", "test_00.gif", "test_00.mp4",
                     "test_40.gif", "test_40.mp4"]
    results = json.loads((out / "results.json").read_text())
    steps = {r["index"]: r["steps"] for r in results["tests"]}
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    for i in (0, 40):
        video = mediapy.read_video(out / f"test_{i:02d}.mp4")
        assert video.shape == (render.trajectory_frame_count(steps[i] + 1, 1, 10, 0.3), 120, 160, 3)
    montage = mediapy.read_video(out / "montage.mp4")
    assert len(montage) == max(render.trajectory_frame_count(s + 1, 1, 10, 0.3) for s in steps.values())
    from PIL import Image

    with Image.open(out / "montage.gif") as gif:  # tiles narrower than --gif-width: not scaled
        assert 2 <= gif.n_frames <= len(montage) and gif.size == (montage.shape[2], montage.shape[1])


# --------------------------------------------------------------------------------------------------
# montage (no GL)


def test_montage_pads_shorter_sources_with_their_last_frame():
    def frames(n, value):
        return [np.full((40, 60, 3), value + k, np.uint8) for k in range(n)]

    out = render.montage([frames(3, 10), frames(5, 100), frames(1, 200)], cols=2, tile_width=30, gap=2)
    assert len(out) == 5
    h, w = out[0].shape[:2]
    assert (h, w) == (2 * 20 + 3 * 2, 2 * 30 + 3 * 2)
    last = out[-1]
    assert last[2 + 5, 2 + 5, 0] == 12          # source 0 ended at its frame 2
    assert last[2 + 5, 2 + 30 + 2 + 5, 0] == 104  # source 1 at its last frame
    assert last[2 + 20 + 2 + 5, 2 + 5, 0] == 200  # source 2: its only frame
    assert last[2 + 20 + 2 + 5, 2 + 30 + 2 + 5, 0] == 20  # empty cell: background
    # lazy sources (generators) work the same
    lazy = list(render.iter_montage([iter(frames(2, 0)), (f for f in frames(4, 50))], cols=2))
    assert len(lazy) == 4


def test_write_video_pads_odd_sizes(tmp_path):
    import imageio_ffmpeg
    import mediapy

    frames = [np.full((31, 45, 3), 40 * k, np.uint8) for k in range(4)]
    assert render.write_video(iter(frames), tmp_path / "odd.mp4", fps=5) == 4
    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    assert mediapy.read_video(tmp_path / "odd.mp4").shape == (4, 32, 46, 3)
    with pytest.raises(ValueError):
        render.write_video([], tmp_path / "none.mp4")
    assert not (tmp_path / "none.mp4").exists()


# --------------------------------------------------------------------------------------------------
# still pictures (no GL)


def _png_ok(path):
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 200
        return np.asarray(im.convert("RGB"))


def test_figure7_writes_a_png(tmp_path):
    from tasks import paper_arm, reaching
    from tasks.plots.arm import figure7

    tests = reaching.suite_tests(0.3)
    trajs, goals = [], []
    for i in (0, 13, 26, 39, 52, 65):  # two starts for each of the three goals
        t = tests[i]
        trajs.append(paper_arm.joint_positions(np.linspace(t.start, t.goal_posture, 25)))
        goals.append(t.goal)
    figure7(trajs, goals, tmp_path / "f7.png", titles=["low", "centre", "high"], suptitle="straight lines")
    img = _png_ok(tmp_path / "f7.png")
    assert img.shape[1] > 2 * img.shape[0]  # three panels side by side
    with pytest.raises(ValueError):
        figure7(trajs, goals[:-1], tmp_path / "bad.png")


def test_plot_conditions_writes_a_png(tmp_path):
    from tasks.plots.arm import plot_conditions

    rng = np.random.default_rng(0)
    n = 200

    def pop(k):
        q, _ = np.linalg.qr(rng.normal(size=(k, 3, 3)))
        return {"center": rng.uniform(size=(k, 3)), "stretch": rng.uniform(0.05, 0.4, size=(k, 3)),
                "rotation": q, "numerosity": rng.integers(1, 20, size=k)}

    plot_conditions(pop(n), tmp_path / "one.png")
    _png_ok(tmp_path / "one.png")
    plot_conditions([pop(n), pop(20)], tmp_path / "two.png", titles=["before", "after"])
    two = _png_ok(tmp_path / "two.png")
    one = _png_ok(tmp_path / "one.png")
    assert two.shape[0] > 1.5 * one.shape[0]  # one row per population


def test_projected_ellipse_is_the_shadow_of_the_ellipsoid():
    from tasks.plots.arm import projected_ellipses

    rng = np.random.default_rng(1)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    s = np.array([0.3, 0.1, 0.05])
    c = np.array([0.5, 0.4, 0.6])
    xy, w, h, ang = projected_ellipses(c[None], s[None], q[None], (0, 2), scale=1.0)
    # brute force: extent of the ellipsoid's points along directions in the (x0, x2) plane
    z = rng.normal(size=(200000, 3))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    pts = (q * s) @ z.T  # surface points minus the centre, (3, N)
    shadow = pts[[0, 2]]
    a = np.radians(ang[0])
    major = np.array([np.cos(a), np.sin(a)])
    minor = np.array([-np.sin(a), np.cos(a)])
    assert np.max(major @ shadow) == pytest.approx(w[0] / 2, rel=1e-3)
    assert np.max(minor @ shadow) == pytest.approx(h[0] / 2, rel=1e-3)
    np.testing.assert_allclose(xy[0], c[[0, 2]])
    # axis-aligned: the stretches themselves, times the scale
    _, w2, h2, _ = projected_ellipses(c[None], s[None], np.eye(3)[None], (0, 1), scale=0.2)
    assert (w2[0], h2[0]) == pytest.approx((2 * 0.2 * 0.3, 2 * 0.2 * 0.1))


def test_plot_jacobian_field_writes_a_png(tmp_path):
    from tasks import paper_arm
    from tasks.experiments.jacobian_field import jacobian_field
    from tasks.physics import hand_positions
    from tasks.plots.arm import plot_jacobian_field

    class Model:  # the ArmForwardModel.jacobians shape: (J (M,2,3), numerosity, fitness)
        calls = []

        def jacobians(self, posture):
            self.calls.append(posture)
            J = paper_arm.analytic_jacobian(posture)
            return np.stack([J * 0.9, J * 1.2]), np.array([1.0, 1.0]), np.array([0.75, 0.25])

    hands, learned, true, wrist = jacobian_field(Model().jacobians, n=4)
    assert len(Model.calls) == 16 and wrist == 70.0
    np.testing.assert_allclose(learned, true * (0.9 * 0.75 + 1.2 * 0.25))  # the fitness-weighted mean
    np.testing.assert_allclose(hands, hand_positions(np.array(Model.calls)), atol=1e-12)
    plot_jacobian_field(hands, learned, true, tmp_path / "jac.png", wrist_deg=wrist)
    _png_ok(tmp_path / "jac.png")
