"""Off-screen renders of a 3-D arm (tasks.render with arm_7dof and arm_4dof: n joints, hand space xyz,
metres), as in test_render.py: one rendering subprocess with MUJOCO_GL=egl writes frames and numbers,
the checks run here, and they skip with the reason when no EGL can be opened. The arm files are read
from this checkout's models/ folder.
"""

import json

import numpy as np
import pytest

from tasks import render
from tests.tasks.test_render import ROOT, _is_green, _project, rendered_result

_POSTURE_7 = [20.0, -40.0, 0.0, 30.0, 0.0, 20.0, 0.0]  # the hand in front of its limb, unhidden
_START_7 = [70.0, 20.0, 0.0, 80.0, 0.0, 0.0, 0.0]

_RENDER_3D_JOB = """
import json, sys
from pathlib import Path
import numpy as np
out, root = Path(sys.argv[1]), Path(sys.argv[2])
posture, start = json.loads(sys.argv[3]), json.loads(sys.argv[4])
from tasks import render
from tasks.physics import hand_positions, load_physics
try:
    render.gl_backend_check()
except render.RenderUnavailable as e:
    (out / "result.json").write_text(json.dumps({"unavailable": str(e)}))
    sys.exit(0)
import mujoco
physics = load_physics(root / "models" / "arm_7dof.xml")
m, d = physics.model.ptr, physics.data.ptr
trace = hand_positions(np.linspace(start, posture, 25), physics=physics)
goal = trace[-1] + [0.05, 0.25, -0.2]
res = {}
with render.Renderer(640, 480, arm=physics) as r:
    np.save(out / "plain.npy", r.frame(posture, None))
    np.save(out / "frame.npy", r.frame(posture, goal, trace))
    cam = r.camera_id
    res["camera_name"] = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, cam)
    res["camera"] = {"pos": d.cam_xpos[cam].tolist(), "mat": d.cam_xmat[cam].tolist(),
                     "fovy": float(m.cam_fovy[cam])}
    sid = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("hand", "target")}
    res["sites"] = {n: {"pos": d.site_xpos[i].tolist(), "size": float(m.site_size[i, 0])} for n, i in sid.items()}
    res["success_radius"] = r.success_radius
    for radius in (0.01, 0.02):  # the ring is 4 success radii
        np.save(out / f"ring_{radius}.npy", r.frame(posture, goal, success_radius=radius))
    refused = res["refused"] = {}

    def refuse(key, call):
        try:
            call()
        except ValueError as e:
            refused[key] = str(e)

    ok7 = np.zeros((4, 7)) + [0, 0, 0, 50, 0, 0, 0]
    path7 = root / "models" / "arm_7dof.xml"
    refuse("short_posture", lambda: r.frame(posture[:3], goal))
    refuse("flat_trace", lambda: r.frame(posture, goal, trace[:, :2]))
    refuse("short_trajectory", lambda: render.render_trajectory(np.zeros((4, 3)), goal, arm=path7))
    refuse("flat_goal", lambda: render.render_trajectory(ok7, goal[:2], arm=path7))
    refuse("flat_hand_path", lambda: render.render_trajectory(ok7, goal, arm=path7, hand_path=np.zeros((4, 2))))
    refuse("out_of_range", lambda: render.render_trajectory(ok7 * [0, 0, 0, -0.1, 0, 0, 0], goal, arm=path7))
    refuse("paper_arm_7_columns", lambda: render.render_trajectory(np.zeros((2, 7)), [1.0, 1.0]))
    refuse("negative_radius", lambda: render.render_trajectory(ok7, goal, renderer=r, success_radius=-0.1))
    refuse("arm_and_renderer", lambda: render.render_trajectory(ok7, goal, renderer=r, arm=path7))
with render.Renderer(320, 240, arm=physics, camera="side") as side:
    res["side_camera"] = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, side.camera_id)
path4 = root / "models" / "arm_4dof.xml"
frames = render.render_trajectory(np.linspace([-40.0, 20.0, 60.0, 0.0], [40.0, 60.0, 30.0, -20.0], 6),
                                  hand_positions([[40.0, 60.0, 30.0, -20.0]], physics=load_physics(path4))[0],
                                  arm=path4, width=160, height=120, fps=10, hold_s=0.2)
res["arm4_frames"] = [len(frames), list(frames[0].shape)]
res["trace"] = trace.tolist()
res["goal"] = goal.tolist()
(out / "result.json").write_text(json.dumps(res))
"""


@pytest.fixture(scope="module")
def rendered_3d(tmp_path_factory):
    return rendered_result(_RENDER_3D_JOB, tmp_path_factory.mktemp("render3d"), ROOT,
                           json.dumps(_POSTURE_7), json.dumps(_START_7))


def _is_hand_red(px):
    """The hand's red, shaded darker on the side away from the lights."""
    r, g, b = (int(v) for v in px)
    return r > 90 and r > 2.5 * g and r > 2.5 * b


def _is_amber(px):
    r, g, b = (int(v) for v in px)
    return r > 150 and 0.45 * r < g < 0.9 * r and b < 0.4 * r


def _near(img, u, v, colour, reach=2):
    """Whether a pixel of ``colour`` lies within ``reach`` pixels of (u, v)."""
    col, row = int(np.floor(u)), int(np.floor(v))
    patch = img[max(0, row - reach):row + reach + 1, max(0, col - reach):col + reach + 1].reshape(-1, 3)
    return any(colour(p) for p in patch)


def test_3d_frame_looks_through_the_perspective_camera_unless_told(rendered_3d):
    assert rendered_3d["camera_name"] == "perspective"
    assert rendered_3d["side_camera"] == "side"
    assert rendered_3d["arm4_frames"] == [6 + 2, [120, 160, 3]]  # an arm given by its path


def test_3d_hand_marker_is_where_the_camera_projects_the_hand_site(rendered_3d):
    img = np.load(rendered_3d["dir"] / "frame.npy")
    hand = rendered_3d["sites"]["hand"]
    u, v, px_per_m = _project(rendered_3d["camera"], hand["pos"], 640, 480)
    radius_px = hand["size"] * px_per_m
    assert radius_px >= 5, f"the hand marker is only {radius_px:.1f} px in radius"
    w = int(np.ceil(2 * radius_px))
    r0, c0 = int(v) - w, int(u) - w
    window = img[r0:r0 + 2 * w + 1, c0:c0 + 2 * w + 1]
    rows, cols = np.nonzero(np.array([[_is_hand_red(p) for p in row] for row in window]))
    assert len(rows) > 0.4 * np.pi * radius_px ** 2, f"{len(rows)} red pixels for a {radius_px:.1f} px marker"
    assert abs(rows.mean() + r0 + 0.5 - v) < 1.5 and abs(cols.mean() + c0 + 0.5 - u) < 1.5, \
        ((rows.mean() + r0 + 0.5, cols.mean() + c0 + 0.5), (v, u))


def test_3d_trace_goal_ring_and_drop_line_are_drawn(rendered_3d):
    img, plain = (np.load(rendered_3d["dir"] / f) for f in ("frame.npy", "plain.npy"))
    cam = rendered_3d["camera"]
    trace = np.asarray(rendered_3d["trace"])
    # the path through the recorded hand positions (in 3-D, not on the floor): amber where it projects
    on_path = [_near(img, *_project(cam, p, 640, 480)[:2], _is_amber) for p in trace[3:-3]]
    assert np.mean(on_path) > 0.8, on_path
    assert not any(_near(plain, *_project(cam, p, 640, 480)[:2], _is_amber) for p in trace[3:-3])
    # its shadow on the floor (the pedestal hides its first points)
    def dim_amber(q):
        return int(q[0]) > 1.3 * int(q[2]) + 40

    floor = [_project(cam, [x, y, 0.001], 640, 480)[:2] for x, y, _ in trace[3:-3]]
    shadow = [_near(img, u, v, dim_amber) for u, v in floor]
    assert np.mean(shadow) > 0.6 and not any(_near(plain, u, v, dim_amber) for u, v in floor), shadow
    goal = np.asarray(rendered_3d["goal"])
    np.testing.assert_allclose(rendered_3d["sites"]["target"]["pos"], goal)  # the site was moved there
    u, v, _ = _project(cam, goal, 640, 480)
    assert _is_green(img[int(v), int(u)]) and not _is_green(plain[int(v), int(u)])
    ring = 4 * rendered_3d["success_radius"]
    for a in np.radians([0, 90, 180, 270]):  # the ring on the floor below the goal
        point = [goal[0] + ring * np.cos(a), goal[1] + ring * np.sin(a), 0.001]
        assert _near(img, *_project(cam, point, 640, 480)[:2], _is_green), a
    for z in (0.25, 0.5, 0.75):  # the line from the goal down to the floor
        assert _near(img, *_project(cam, [goal[0], goal[1], z * goal[2]], 640, 480)[:2], _is_green), z


def test_3d_goal_ring_is_four_success_radii(rendered_3d):
    cam, goal = rendered_3d["camera"], np.asarray(rendered_3d["goal"])
    small, big = (np.load(rendered_3d["dir"] / f"ring_{r}.npy") for r in (0.01, 0.02))
    for a in np.radians([0, 90, 180, 270]):
        point = [goal[0] + 0.08 * np.cos(a), goal[1] + 0.08 * np.sin(a), 0.001]
        u, v, _ = _project(cam, point, 640, 480)
        assert _near(big, u, v, _is_green, reach=1) and not _near(small, u, v, _is_green, reach=1), a


@pytest.mark.parametrize("case, words", [
    ("short_posture", ["posture must have shape (7,)", "shoulder_flexion", "wrist_deviation"]),
    ("short_trajectory", ["trajectory must be (T, 7)", "shoulder_flexion, shoulder_abduction", "got shape (4, 3)"]),
    ("paper_arm_7_columns", ["trajectory must be (T, 3)", "shoulder, elbow, wrist", "got shape (2, 7)"]),
    ("out_of_range", ["elbow angle -5 degrees is outside its range"]),
    ("flat_goal", ["goal must have shape (3,)"]),
    ("flat_trace", ["trace must be (k, 3)", "got shape (25, 2)"]),
    ("flat_hand_path", ["hand_path must be (k, 3)"]),
    ("negative_radius", ["success_radius must be a positive number"]),
    ("arm_and_renderer", ["not both"]),
])
def test_inputs_that_do_not_fit_the_arm_are_refused_by_name(rendered_3d, case, words):
    message = rendered_3d["refused"].get(case)
    assert message is not None, f"{case} was not refused"
    for w in words:
        assert w in message, (w, message)


_NO_CAMERA_ARM = """<mujoco><compiler angle="degree"/><worldbody>
  <body><joint name="a" type="hinge" axis="0 0 1" range="-90 90"/><geom type="capsule" fromto="0 0 0 1 0 0"
  size="0.05"/>
    <site name="hand" pos="1 0 0" size="0.05"/></body>
  <body name="target" mocap="true"><site name="target" size="0.05"/></body></worldbody>
  <actuator><position joint="a"/></actuator></mujoco>"""


def test_default_camera_and_success_radius_follow_the_arm(tmp_path):
    assert render.default_camera() == "overhead"
    assert render.default_success_radius() == render.SUCCESS_RADIUS == 0.05  # the paper's, exactly
    for name in ("arm_4dof.xml", "arm_7dof.xml"):
        physics = render.arm_physics(ROOT / "models" / name)
        assert render.default_camera(physics) == "perspective"
        assert render.default_success_radius(physics) == pytest.approx(0.0092)  # 0.05 of 3.6 for 0.66 m
    bare = tmp_path / "bare.xml"
    bare.write_text(_NO_CAMERA_ARM)
    physics = render.arm_physics(bare)  # the testbed adds a camera that frames the reach (never in the file)
    assert render.default_camera(physics) == "overhead" and any("camera 'overhead'" in a for a in physics.loaded.added)
    assert "camera" not in bare.read_text()
    bare.write_text(_NO_CAMERA_ARM.replace("<worldbody>", '<worldbody><camera name="overhead" pos="0 0 5"/>'))
    assert not any("camera" in a for a in render.arm_physics(bare).loaded.added)  # the file's own is used
    with pytest.raises(TypeError, match="arm must be"):
        render.default_camera(3)
