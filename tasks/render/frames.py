"""Frames of an arm, rendered off-screen through EGL (``tasks.render.gl``).

Any arm of the testbed's convention (``tasks.render.scene``): the paper's planar arm (postures of 3
joints, goals and hand paths ``[x, y]``) or a 3-D one (n joints, ``[x, y, z]``). Pictures (all uint8
RGB, (height, width, 3)): the arm at a posture, the goal (the model's green ``target`` site), the hand's
path so far (an amber polyline of GL line geoms added to MuJoCo's scene, so the arm is drawn over it;
lines because a capsule costs ~0.5 ms a piece in software GL), a small white dot at the start hand
position, and a caption burned in with PIL (matplotlib's DejaVu Sans Mono) on a dark box, top left.
The goal also gets a thin green ring of 4x the success radius, so it is seen from afar: around it on
the floor for a planar arm (path and dot lie on the floor too); for a 3-D arm on the floor below it,
with a thin green line down to the ring's centre, so its height and its place on the floor both read.
MuJoCo is imported only inside the functions, once a GL context is open.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .gl import open_gl_context
from .scene import PAPER_SUCCESS_RADIUS, arm_physics, default_camera, default_success_radius, floor_height

__all__ = [
    "Renderer",
    "iter_trajectory_frames",
    "render_trajectory",
    "trajectory_frame_count",
    "default_caption",
    "burn_caption",
    "AUTO_CAMERA",
]

#: The paper's success radius (tasks.reaching.SUCCESS_RADIUS): the default of the captions.
SUCCESS_RADIUS = PAPER_SUCCESS_RADIUS
#: ``camera=AUTO_CAMERA``: the arm's own default (``tasks.render.scene.default_camera``).
AUTO_CAMERA = "auto"

TRACE_RGBA = (1.0, 0.72, 0.12, 1.0)     # amber: far from the red hand and the green goal
#: 3-D arm: the path's shadow on the floor (straight below it), a dimmer amber, so its depth reads.
TRACE_SHADOW_RGBA = (0.62, 0.45, 0.1, 1.0)
GOAL_RING_RGBA = (0.25, 0.95, 0.25, 0.9)
#: The goal ring's radius, in success radii.
GOAL_RING_SCALE = 4
START_RGBA = (0.95, 0.95, 0.95, 1.0)
#: The start dot's radius, in radii of the model's hand marker (the paper arm's: 0.035 of 0.06).
START_DOT_SCALE = 0.035 / 0.06
_TRACE_Z = 0.004                       # planar arm: just above the floor, under the arm and the target
_FLOOR_LIFT = 0.1                      # 3-D arm: ring and shadow this many success radii above the floor

_FONT_CACHE: dict = {}


def _font(size: int):
    from PIL import ImageFont

    size = int(size)
    if size not in _FONT_CACHE:
        font = None
        try:
            import matplotlib

            path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSansMono.ttf"
            font = ImageFont.truetype(str(path), size)
        except Exception:  # noqa: BLE001 - no matplotlib font / no FreeType: PIL's own font
            try:
                font = ImageFont.load_default(size)
            except TypeError:  # Pillow < 10.1
                font = ImageFont.load_default()
        _FONT_CACHE[size] = font
    return _FONT_CACHE[size]


def burn_caption(image: np.ndarray, caption: str, font_size: int | None = None, margin: int | None = None,
                 alpha: float = 0.62) -> np.ndarray:
    """Writes ``caption`` (lines separated by newlines) top left on a dark translucent box; a new array."""
    from PIL import Image, ImageDraw

    h, w = image.shape[:2]
    size = font_size or max(9, round(h / 26))
    margin = margin if margin is not None else max(3, size // 2)
    font = _font(size)
    im = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(im)
    spacing = max(1, size // 4)
    left, top, right, bottom = draw.multiline_textbbox((0, 0), caption, font=font, spacing=spacing)
    pad = max(2, size // 3)
    x0, y0 = margin, margin
    x1 = min(w, x0 + (right - left) + 2 * pad)
    y1 = min(h, y0 + (bottom - top) + 2 * pad)
    out = np.array(im)
    region = out[y0:y1, x0:x1].astype(np.float32)
    out[y0:y1, x0:x1] = (region * (1 - alpha) + 12 * alpha).astype(np.uint8)
    im = Image.fromarray(out)
    draw = ImageDraw.Draw(im)
    y = y0 + pad - top
    line_h = draw.textbbox((0, 0), "A", font=font)[3] + spacing  # as multiline_text spaces lines
    for line in caption.split("\n"):
        fill = (120, 235, 120) if line.rstrip().endswith("reached") else (245, 245, 245)
        draw.text((x0 + pad - left, y), line, font=font, fill=fill)
        y += line_h
    return np.asarray(im).copy()


class Renderer:
    """Renders an arm off-screen through EGL.

    ``Renderer(width=640, height=480, camera='auto', arm=None)`` holds one GL context, one ``MjrContext``
    and the arm's physics (``arm``: an ``ArmPhysics`` of ``tasks.arm.load_physics(path)``, a path to an
    MJCF file, or None for a fresh paper arm; ``frame`` overwrites its state).
    ``frame(posture_deg, goal, trace=None, caption=None)`` returns a uint8 (height, width, 3) image.
    Use as a context manager or call ``close()``.

    ``camera``: ``'auto'`` (``AUTO_CAMERA``) for the arm's default (``default_camera``: ``overhead`` for
    the planar arm, ``perspective`` for a 3-D one), a camera name or id of the model, or None for
    MuJoCo's default free camera.
    ``success_radius``: the goal ring is ``GOAL_RING_SCALE`` times it (default: ``default_success_radius``,
    0.05 for the paper's arm, 0.0092 m for the shipped 3-D arms).
    ``max_trace``: at most this many trace segments per frame (a longer path is thinned evenly).
    ``antialias``: keep the model's 4x multisampling (default); False renders ~2x faster with jagged edges.
    """

    def __init__(self, width: int = 640, height: int = 480, camera=AUTO_CAMERA, arm=None,
                 max_trace: int = 400, font_size: int | None = None, goal_ring: bool = True,
                 antialias: bool = True, success_radius: float | None = None):
        width, height = int(width), int(height)
        if not (16 <= width <= 8192 and 16 <= height <= 8192):
            raise ValueError(f"width and height must be in [16, 8192], got {width}x{height}")
        self.width, self.height = width, height
        self.max_trace = int(max_trace)
        self.font_size = font_size
        self.goal_ring = bool(goal_ring)
        # the GL context first: without EGL, importing dm_control (tasks.arm) fails with its own message
        self._ctx = open_gl_context(width, height)
        try:
            self.physics = arm_physics(arm)
            self.success_radius = _radius(default_success_radius(self.physics) if success_radius is None
                                          else success_radius)
        except BaseException:
            self.close()
            raise
        self.hand_dims = self.physics.spec.hand_dims
        if isinstance(camera, str) and camera == AUTO_CAMERA:
            camera = default_camera(self.physics)
        import mujoco

        self._mj = mujoco
        m = self.physics.model.ptr
        # the off-screen buffer must hold the image; grow it on this model instance if needed
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        if not antialias:  # the model asks for 4x multisampling; without it frames render ~2x faster
            m.vis.quality.offsamples = 0
        self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        self._scene = mujoco.MjvScene(m, maxgeom=m.ngeom + m.nsite + 2 * self.max_trace + 200)  # path, shadow
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        if camera is None:
            mujoco.mjv_defaultFreeCamera(m, self._cam)
        else:
            cam_id = camera if isinstance(camera, (int, np.integer)) else mujoco.mj_name2id(
                m, mujoco.mjtObj.mjOBJ_CAMERA, str(camera))
            if not 0 <= cam_id < m.ncam:
                raise ValueError(f"the model has no camera {camera!r}")
            self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._cam.fixedcamid = int(cam_id)
        self.camera_id = None if camera is None else int(self._cam.fixedcamid)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._line_px = max(1.5, height / 160)  # trace width in pixels: 3 at 480 rows
        from tasks.arm_spec import HAND_SITE

        hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        self._start_radius = START_DOT_SCALE * float(m.site_size[hand, 0])
        self._floor_z = floor_height(self.physics)

    # -- scene decoration
    @staticmethod
    def _ring_points(radius, n):
        a = np.linspace(0, 2 * np.pi, n + 1)
        return np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)

    def _add_geom(self, kind, size, pos, rgba):
        mj, scn = self._mj, self._scene
        if scn.ngeom >= scn.maxgeom:
            return None
        g = scn.geoms[scn.ngeom]
        mj.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float), np.eye(3).ravel(),
                        np.asarray(rgba, np.float32))
        scn.ngeom += 1
        return g

    def _add_polyline(self, points, width_px, rgba):
        """A polyline through ``points`` (k, 3) of GL line geoms (``width_px`` pixels wide). Lines, not
        capsules: with software GL a capsule costs ~0.5 ms to draw, a line ~0.03 ms."""
        mj = self._mj
        line = mj.mjtGeom.mjGEOM_LINE
        for a, b in zip(points[:-1], points[1:]):
            if not np.any(a != b):
                continue
            g = self._add_geom(line, (width_px, 0, 0), a, rgba)
            if g is None:
                return
            mj.mjv_connector(g, line, width_px, a, b)

    def _in_scene(self, points) -> np.ndarray:
        """Hand-space points (k, d) as scene points (k, 3): a planar arm's on the floor (at _TRACE_Z)."""
        if self.hand_dims == 3:
            return points
        return np.column_stack([points, np.full(len(points), _TRACE_Z)])

    def _on_floor(self, xy, success_radius) -> np.ndarray:
        """3-D arm: points (k, 2) as scene points on the floor (a hair above it)."""
        return np.column_stack([xy, np.full(len(xy), self._floor_z + _FLOOR_LIFT * success_radius)])

    def _decorate(self, goal, trace, success_radius):
        mj = self._mj
        if goal is not None and self.goal_ring:
            ring = self._ring_points(GOAL_RING_SCALE * success_radius, 40)
            if self.hand_dims == 2:
                self._add_polyline(self._in_scene(ring + goal), self._line_px * 0.75, GOAL_RING_RGBA)
            else:  # on the floor below the goal, and a line from the goal down to its centre
                self._add_polyline(self._on_floor(ring + goal[:2], success_radius), self._line_px * 0.75,
                                   GOAL_RING_RGBA)
                self._add_polyline(np.vstack([goal, self._on_floor(goal[None, :2], success_radius)]),
                                   self._line_px * 0.5, GOAL_RING_RGBA)
        if trace is not None and len(trace):
            if len(trace) - 1 > self.max_trace:  # thin evenly, keeping both ends
                keep = np.unique(np.linspace(0, len(trace) - 1, self.max_trace + 1).round().astype(int))
                trace = trace[keep]
            points = self._in_scene(trace)
            if self.hand_dims == 3:
                self._add_polyline(self._on_floor(trace[:, :2], success_radius), self._line_px * 0.75,
                                   TRACE_SHADOW_RGBA)
            self._add_polyline(points, self._line_px, TRACE_RGBA)
            start = points[0] if self.hand_dims == 3 else (*trace[0], _TRACE_Z + 0.01)
            self._add_geom(mj.mjtGeom.mjGEOM_SPHERE, (self._start_radius, 0, 0), start, START_RGBA)

    def _goal(self, goal) -> np.ndarray:
        from tasks.postures import finite_vector

        return finite_vector(goal, self.hand_dims, "goal")

    def _trace(self, trace) -> np.ndarray | None:
        if trace is None or np.size(trace) == 0:
            return None
        return _points(trace, self.hand_dims, "trace")

    # -- rendering
    def render_current(self, goal=None, trace=None, caption: str | None = None,
                       success_radius: float | None = None) -> np.ndarray:
        """Renders the physics as it is (decorations for ``goal`` (d,) and the hand path ``trace`` (k, d)
        if given; the goal ring for ``success_radius``, by default the renderer's)."""
        mj = self._mj
        goal = None if goal is None else self._goal(goal)
        trace = self._trace(trace)
        radius = self.success_radius if success_radius is None else _radius(success_radius)
        m, d = self.physics.model.ptr, self.physics.data.ptr
        self._ctx.make_current()
        mj.mjv_updateScene(m, d, self._opt, None, self._cam, mj.mjtCatBit.mjCAT_ALL.value, self._scene)
        self._decorate(goal, trace, radius)
        mj.mjr_render(self._rect, self._scene, self._con)
        mj.mjr_readPixels(self._rgb, None, self._rect, self._con)
        img = np.flipud(self._rgb).copy()  # OpenGL rows run bottom-up
        if caption:
            img = burn_caption(img, caption, self.font_size)
        return img

    def frame(self, posture_deg, goal, trace=None, caption: str | None = None,
              success_radius: float | None = None) -> np.ndarray:
        """The arm at ``posture_deg`` (n,) (degrees), the goal at ``goal`` (d,), the hand path ``trace``
        (k, d) so far, ``caption`` burned in top left: uint8 (height, width, 3). A posture of the wrong
        length or outside the ranges, a goal or trace of the wrong shape: ValueError naming it."""
        if goal is not None:
            goal = self._goal(goal)
        trace = self._trace(trace)
        self.physics.set_posture(posture_deg)
        if goal is not None:
            self.physics.set_target(goal)
        return self.render_current(goal, trace, caption, success_radius)

    def hand_position(self) -> np.ndarray:
        return self.physics.hand_position()

    def close(self) -> None:
        if getattr(self, "_con", None) is not None:
            self._ctx.make_current()
            self._con.free()
            self._con = None
        if getattr(self, "_ctx", None) is not None:
            self._ctx.free()
            self._ctx = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


def _radius(r) -> float:
    try:
        r = float(r)
    except (TypeError, ValueError):
        raise ValueError(f"success_radius must be a number, got {r!r}") from None
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"success_radius must be a positive number, got {r}")
    return r


def _points(points, dims: int, name: str) -> np.ndarray:
    """``points`` as a finite float array (k, dims), or ValueError naming ``name``."""
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (k, {dims}) hand positions, got {points!r}") from None
    if p.ndim != 2 or p.shape[1] != dims:
        raise ValueError(f"{name} must be (k, {dims}) hand positions (the arm's hand space has {dims} "
                         f"dimensions), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} contains NaN or infinity")
    return p


def _trajectory(trajectory_deg, physics) -> np.ndarray:
    names = physics.spec.joint_names
    try:
        t = np.asarray(trajectory_deg, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"trajectory must be (T, {len(names)}) joint angles in degrees, got {trajectory_deg!r}") \
            from None
    if t.ndim != 2 or t.shape[1] != len(names) or len(t) == 0:
        raise ValueError(f"trajectory must be (T, {len(names)}) joint angles in degrees ({', '.join(names)}) "
                         f"with T >= 1, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("trajectory contains NaN or infinity")
    return t


def _frame_steps(n_postures: int, stride: int, period_s: float | None = None, fps: float = 30) -> list[int]:
    """The trajectory rows the frames show: every ``stride``-th; or, for a trajectory sampled every
    ``period_s`` seconds (the continuous plant's control period), the row at each frame's time when
    played at ``fps`` in real time (one frame per period where ``fps`` is the control rate)."""
    stride = int(stride)
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    if period_s is not None:
        if not (period_s > 0 and fps > 0):
            raise ValueError(f"period_s and fps must be positive, got {period_s!r} and {fps!r}")
        duration = (n_postures - 1) * period_s
        frames = int(math.floor(duration * fps + 1e-9)) + 1
        steps = [min(n_postures - 1, int(round(j / fps / period_s))) for j in range(frames)]  # repeats above the rate
        if steps[-1] != n_postures - 1:
            steps.append(n_postures - 1)
        return steps
    steps = list(range(0, n_postures, stride))
    if steps[-1] != n_postures - 1:
        steps.append(n_postures - 1)  # always show where it ended
    return steps


def trajectory_frame_count(n_postures: int, stride: int = 1, fps: float = 30, hold_s: float = 0.5,
                           period_s: float | None = None) -> int:
    """Frames ``render_trajectory`` makes for a trajectory of ``n_postures`` rows (steps + 1)."""
    return len(_frame_steps(int(n_postures), stride, period_s, fps)) + int(round(hold_s * fps))


def default_caption(test_index, step, n_steps, distance, radius=SUCCESS_RADIUS, label=None,
                    period_s: float | None = None) -> str:
    """Test, method, step (or, in the continuous plant, the clock: simulated seconds), distance."""
    head = f"test {test_index}" if test_index is not None else "reach"
    if label:
        head += f"  {label}"
    state = "  reached" if distance <= radius else ""
    clock = (f"step {step:>3} / {n_steps}" if period_s is None
             else f"t {step * period_s:5.2f} s / {n_steps * period_s:.2f} s")
    return f"{head}\n{clock}\ndistance {distance:6.3f}{state}"


def iter_trajectory_frames(trajectory_deg, goal, test_index=None, fps: float = 30, stride: int = 1,
                           hold_s: float = 0.5, renderer: Renderer | None = None, width: int = 640,
                           height: int = 480, caption=True, label: str | None = None, hand_path=None,
                           arm=None, camera=AUTO_CAMERA, success_radius: float | None = None,
                           period_s: float | None = None):
    """Yields the frames of one test (see ``render_trajectory``) one at a time (constant memory). The
    inputs are checked against the arm at the call (ValueError naming what is wrong), before a frame is
    rendered; a renderer made here is opened first (no EGL: RenderUnavailable) and closed at the end."""
    if renderer is not None and arm is not None and arm is not renderer.physics:
        raise ValueError("give the arm or a renderer, not both (a renderer draws its own arm)")
    own = renderer is None
    r = Renderer(width, height, camera, arm, success_radius=success_radius) if own else renderer
    try:
        checked = _checked_trajectory(r.physics, trajectory_deg, goal, hand_path, stride)
        radius = r.success_radius if success_radius is None else _radius(success_radius)
        _frame_steps(len(checked[0]), stride, period_s, fps)
    except BaseException:
        if own:
            r.close()
        raise
    return _trajectory_frames(r, own, *checked, radius, test_index, fps, stride, hold_s, caption, label, period_s)


def _checked_trajectory(physics, trajectory_deg, goal, hand_path, stride):
    """(postures (T, n), goal (d,), hand path (T, d)) checked against the arm, or ValueError."""
    from tasks.physics import hand_positions
    from tasks.postures import finite_vector

    traj = _trajectory(trajectory_deg, physics)
    dims = physics.spec.hand_dims
    goal = finite_vector(goal, dims, "goal")
    if hand_path is None:  # checks every posture against the ranges, naming the joint
        hand_path = hand_positions(traj, physics=physics)
    hand_path = _points(hand_path, dims, "hand_path")
    if len(hand_path) != len(traj):
        raise ValueError(f"hand_path has {len(hand_path)} rows, the trajectory {len(traj)}")
    _frame_steps(len(traj), stride)
    return traj, goal, hand_path


def _trajectory_frames(r, own, traj, goal, hand_path, radius, test_index, fps, stride, hold_s, caption, label,
                       period_s=None):
    try:
        dist = np.linalg.norm(hand_path - goal, axis=1)
        n_steps = len(traj) - 1
        img = None
        for k in _frame_steps(len(traj), stride, period_s, fps):
            if caption is True:
                text = default_caption(test_index, k, n_steps, dist[k], radius=radius, label=label, period_s=period_s)
            elif callable(caption):
                text = caption(k, n_steps, float(dist[k]))
            else:
                text = caption or None
            img = r.frame(traj[k], goal, hand_path[:k + 1], text, success_radius=radius)
            yield img
        for _ in range(int(round(hold_s * fps))):
            yield img
    finally:
        if own:
            r.close()


def render_trajectory(trajectory_deg, goal, test_index=None, fps: float = 30, stride: int = 1,
                      progress: bool = False, hold_s: float = 0.5, renderer: Renderer | None = None,
                      width: int = 640, height: int = 480, caption=True, label: str | None = None,
                      hand_path=None, arm=None, camera=AUTO_CAMERA,
                      success_radius: float | None = None, period_s: float | None = None) -> list[np.ndarray]:
    """Frames of one reaching test: the arm at every ``stride``-th posture of ``trajectory_deg`` (T, n)
    (degrees; the last posture always included), the goal (d,), the hand's path so far (``hand_path``
    (T, d), by default MuJoCo's hand for each posture) and a caption (test number, step, distance to the
    goal, "reached" within ``success_radius``; ``caption``: True for that, a string, a function
    (step, n_steps, distance) -> str, or False), then the last frame repeated for ``hold_s`` seconds
    at ``fps``. ``renderer``: reuse one (its arm, camera and size then win over ``arm``, ``camera``,
    ``width``/``height``); else one is made for ``arm`` (see ``Renderer``) and closed at the end.
    ``period_s``: the trajectory is the continuous plant's, one row per control period of that many
    seconds: the video plays it in real time at ``fps`` (``stride`` unused) with a clock in the caption."""
    it = iter_trajectory_frames(trajectory_deg, goal, test_index, fps, stride, hold_s, renderer, width, height,
                                caption, label, hand_path, arm, camera, success_radius, period_s)
    if progress:
        from tqdm.auto import tqdm

        total = trajectory_frame_count(len(np.asarray(trajectory_deg)), stride, fps, hold_s, period_s)
        it = tqdm(it, total=total, desc=f"test {test_index}" if test_index is not None else "frames",
                  unit="frame", leave=False)
    return [f.copy() for f in it]  # the hold frames share one array
