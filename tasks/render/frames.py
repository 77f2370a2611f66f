"""Frames of the arm, rendered off-screen through EGL (``tasks.render.gl``).

Pictures (all uint8 RGB, (height, width, 3)): the arm at a posture, the goal (the model's green
``target`` site, plus a thin green ring of 4x the success radius so it is seen from afar), the hand's
path so far (an amber polyline of GL line geoms added to MuJoCo's scene, so the arm is drawn over it;
lines because a capsule costs ~0.5 ms a piece in software GL), a small white dot at the start hand
position, and a caption burned in with PIL (matplotlib's DejaVu Sans Mono) on a dark box, top left.
MuJoCo is imported only inside the functions, once a GL context is open.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .gl import open_gl_context

__all__ = [
    "Renderer",
    "iter_trajectory_frames",
    "render_trajectory",
    "trajectory_frame_count",
    "default_caption",
    "burn_caption",
]

#: Goal counts as reached within this distance (tasks.reaching.SUCCESS_RADIUS; not imported, to keep
#: this module free of MuJoCo imports until it renders).
SUCCESS_RADIUS = 0.05

TRACE_RGBA = (1.0, 0.72, 0.12, 1.0)     # amber: far from the red hand and the green goal
GOAL_RING_RGBA = (0.25, 0.95, 0.25, 0.9)
GOAL_RING_RADIUS = 4 * SUCCESS_RADIUS
START_RGBA = (0.95, 0.95, 0.95, 1.0)
_TRACE_Z = 0.004                       # just above the floor, under the arm and the target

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
    """Renders the arm off-screen through EGL.

    ``Renderer(width=640, height=480, camera='overhead')`` holds one GL context, one ``MjrContext``
    and the arm's physics (``physics``: an ``ArmPhysics``; by default a fresh ``tasks.arm.load_physics()``,
    whose state ``frame`` overwrites). ``frame(posture_deg, goal_xy, trace_xy=None, caption=None)``
    returns a uint8 (height, width, 3) image. Use as a context manager or call ``close()``.

    ``camera``: a camera name or id of the model, or None for MuJoCo's default free camera.
    ``max_trace``: at most this many trace segments per frame (a longer path is thinned evenly).
    ``antialias``: keep the model's 4x multisampling (default); False renders ~2x faster with jagged edges.
    """

    def __init__(self, width: int = 640, height: int = 480, camera="overhead", physics=None,
                 max_trace: int = 400, font_size: int | None = None, goal_ring: bool = True,
                 antialias: bool = True):
        width, height = int(width), int(height)
        if not (16 <= width <= 8192 and 16 <= height <= 8192):
            raise ValueError(f"width and height must be in [16, 8192], got {width}x{height}")
        self.width, self.height = width, height
        self.max_trace = int(max_trace)
        self.font_size = font_size
        self.goal_ring = bool(goal_ring)
        self._ctx = open_gl_context(width, height)
        import mujoco

        from tasks import arm

        self._mj = mujoco
        self.physics = physics if physics is not None else arm.load_physics()
        m = self.physics.model.ptr
        # the off-screen buffer must hold the image; grow it on this model instance if needed
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
        if not antialias:  # the model asks for 4x multisampling; without it frames render ~2x faster
            m.vis.quality.offsamples = 0
        self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        self._scene = mujoco.MjvScene(m, maxgeom=m.ngeom + m.nsite + self.max_trace + 200)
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
        self._ring = self._ring_points(GOAL_RING_RADIUS, 40)
        self._line_px = max(1.5, height / 160)  # trace width in pixels: 3 at 480 rows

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

    def _add_polyline(self, xy, width_px, rgba, z):
        """A polyline of GL line geoms (``width_px`` pixels wide). Lines, not capsules: with software GL
        a capsule costs ~0.5 ms to draw, a line ~0.03 ms."""
        mj = self._mj
        line = mj.mjtGeom.mjGEOM_LINE
        pts = np.column_stack([xy, np.full(len(xy), z)])
        for a, b in zip(pts[:-1], pts[1:]):
            if not np.any(a != b):
                continue
            g = self._add_geom(line, (width_px, 0, 0), a, rgba)
            if g is None:
                return
            mj.mjv_connector(g, line, width_px, a, b)

    def _decorate(self, goal_xy, trace_xy):
        mj = self._mj
        if goal_xy is not None and self.goal_ring:
            self._add_polyline(self._ring + goal_xy, self._line_px * 0.75, GOAL_RING_RGBA, _TRACE_Z)
        if trace_xy is not None and len(trace_xy):
            trace = np.asarray(trace_xy, dtype=float).reshape(-1, 2)
            if len(trace) - 1 > self.max_trace:  # thin evenly, keeping both ends
                keep = np.unique(np.linspace(0, len(trace) - 1, self.max_trace + 1).round().astype(int))
                trace = trace[keep]
            self._add_polyline(trace, self._line_px, TRACE_RGBA, _TRACE_Z)
            self._add_geom(mj.mjtGeom.mjGEOM_SPHERE, (0.035, 0, 0), (*trace[0], _TRACE_Z + 0.01), START_RGBA)

    # -- rendering
    def render_current(self, goal_xy=None, trace_xy=None, caption: str | None = None) -> np.ndarray:
        """Renders the physics as it is (decorations for ``goal_xy``/``trace_xy`` if given)."""
        mj = self._mj
        m, d = self.physics.model.ptr, self.physics.data.ptr
        self._ctx.make_current()
        mj.mjv_updateScene(m, d, self._opt, None, self._cam, mj.mjtCatBit.mjCAT_ALL.value, self._scene)
        self._decorate(None if goal_xy is None else np.asarray(goal_xy, float), trace_xy)
        mj.mjr_render(self._rect, self._scene, self._con)
        mj.mjr_readPixels(self._rgb, None, self._rect, self._con)
        img = np.flipud(self._rgb).copy()  # OpenGL rows run bottom-up
        if caption:
            img = burn_caption(img, caption, self.font_size)
        return img

    def frame(self, posture_deg, goal_xy, trace_xy=None, caption: str | None = None) -> np.ndarray:
        """The arm at ``posture_deg`` (degrees), the goal at ``goal_xy``, the hand path ``trace_xy`` (k, 2)
        so far, ``caption`` burned in top left: uint8 (height, width, 3)."""
        self.physics.set_posture(posture_deg)
        if goal_xy is not None:
            self.physics.set_target(goal_xy)
        return self.render_current(goal_xy, trace_xy, caption)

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


def _trajectory(trajectory_deg) -> np.ndarray:
    t = np.asarray(trajectory_deg, dtype=float)
    if t.ndim != 2 or t.shape[1] != 3 or len(t) == 0:
        raise ValueError(f"trajectory must be (T, 3) joint angles in degrees with T >= 1, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("trajectory contains NaN or infinity")
    return t


def _frame_steps(n_postures: int, stride: int) -> list[int]:
    stride = int(stride)
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    steps = list(range(0, n_postures, stride))
    if steps[-1] != n_postures - 1:
        steps.append(n_postures - 1)  # always show where it ended
    return steps


def trajectory_frame_count(n_postures: int, stride: int = 1, fps: float = 30, hold_s: float = 0.5) -> int:
    """Frames ``render_trajectory`` makes for a trajectory of ``n_postures`` rows (steps + 1)."""
    return len(_frame_steps(int(n_postures), stride)) + int(round(hold_s * fps))


def default_caption(test_index, step, n_steps, distance, radius=SUCCESS_RADIUS, label=None) -> str:
    head = f"test {test_index}" if test_index is not None else "reach"
    if label:
        head += f"  {label}"
    state = "  reached" if distance <= radius else ""
    return f"{head}\nstep {step:>3} / {n_steps}\ndistance {distance:6.3f}{state}"


def iter_trajectory_frames(trajectory_deg, goal, test_index=None, fps: float = 30, stride: int = 1,
                           hold_s: float = 0.5, renderer: Renderer | None = None, width: int = 640,
                           height: int = 480, caption=True, label: str | None = None, hand_path=None):
    """Yields the frames of one test (see ``render_trajectory``) one at a time (constant memory)."""
    traj = _trajectory(trajectory_deg)
    goal = np.asarray(goal, dtype=float).reshape(2)
    own = renderer is None
    r = Renderer(width, height) if own else renderer
    try:
        if hand_path is None:
            from tasks import arm

            hand_path = arm.hand_positions(traj, physics=r.physics)
        hand_path = np.asarray(hand_path, dtype=float).reshape(-1, 2)
        if len(hand_path) != len(traj):
            raise ValueError(f"hand_path has {len(hand_path)} rows, the trajectory {len(traj)}")
        dist = np.linalg.norm(hand_path - goal, axis=1)
        n_steps = len(traj) - 1
        img = None
        for k in _frame_steps(len(traj), stride):
            if caption is True:
                text = default_caption(test_index, k, n_steps, dist[k], label=label)
            elif callable(caption):
                text = caption(k, n_steps, float(dist[k]))
            else:
                text = caption or None
            img = r.frame(traj[k], goal, hand_path[:k + 1], text)
            yield img
        for _ in range(int(round(hold_s * fps))):
            yield img
    finally:
        if own:
            r.close()


def render_trajectory(trajectory_deg, goal, test_index=None, fps: float = 30, stride: int = 1,
                      progress: bool = False, hold_s: float = 0.5, renderer: Renderer | None = None,
                      width: int = 640, height: int = 480, caption=True, label: str | None = None,
                      hand_path=None) -> list[np.ndarray]:
    """Frames of one reaching test: the arm at every ``stride``-th posture of ``trajectory_deg`` (T, 3)
    (degrees; the last posture always included), the goal, the hand's path so far and a caption (test
    number, step, distance to the goal; ``caption``: True for that, a string, a function
    (step, n_steps, distance) -> str, or False), then the last frame repeated for ``hold_s`` seconds
    at ``fps``. ``renderer``: reuse one (its size then wins over width/height)."""
    it = iter_trajectory_frames(trajectory_deg, goal, test_index, fps, stride, hold_s, renderer, width, height,
                                caption, label, hand_path)
    if progress:
        from tqdm.auto import tqdm

        total = trajectory_frame_count(len(_trajectory(trajectory_deg)), stride, fps, hold_s)
        it = tqdm(it, total=total, desc=f"test {test_index}" if test_index is not None else "frames",
                  unit="frame", leave=False)
    return [f.copy() for f in it]  # the hold frames share one array


