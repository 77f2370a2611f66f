"""Off-screen renders of the arm: trajectory videos, montages, Figure 7 stills, pictures of what XCSF learned.

Rendering (``Renderer``, ``render_trajectory``, the videos) needs OpenGL through EGL: Mesa's software
EGL (llvmpipe) on a machine without a GPU (Debian: ``apt-get install libegl1 libegl-mesa0 libopengl0
libgl1-mesa-dri``), or a GPU's vendor EGL, which libglvnd picks by itself, with no code change.
Nothing else in the project needs a GL library: the still pictures (``figure7``, ``plot_conditions``,
``plot_jacobian_field``) are drawn with matplotlib's Agg from the kinematics and need no GL at all.

Backend. This module imports MuJoCo only inside its functions, and sets ``MUJOCO_GL=egl`` first if it
is unset, so merely importing it changes nothing. The GL context is opened with ``mujoco.egl``
directly (not through ``mujoco.Renderer``, which uses whatever backend ``MUJOCO_GL`` named when
MuJoCo was first imported), so rendering also works in a process that imported MuJoCo with
``MUJOCO_GL=disable`` (the test suite, the CLI). If no EGL can be opened (library missing, no device,
no display), ``RenderUnavailable`` is raised with one line that says what to install.
``MUJOCO_EGL_DEVICE_ID`` picks the EGL device as usual.

Pictures (all uint8 RGB, (height, width, 3)):

- the arm at a posture, the goal (the model's green ``target`` site, plus a thin green ring of 4x the
  success radius so it is seen from afar), the hand's path so far (an amber polyline of GL line geoms
  added to MuJoCo's scene, so the arm is drawn over it; lines because a capsule costs ~0.5 ms a piece in
  software GL), a small white dot at the start hand
  position, and a caption burned in with PIL (matplotlib's DejaVu Sans Mono) on a dark box, top left;
- videos: MP4 (H.264, yuv420p) streamed to ffmpeg through mediapy, with ffmpeg from imageio-ffmpeg;
  GIFs through PIL (one adaptive palette per frame). Both are written to a temporary file beside the
  target and renamed, so a reader never sees half a file.
"""

from __future__ import annotations

import itertools
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "RenderUnavailable",
    "INSTALL_HINT",
    "gl_backend_check",
    "Renderer",
    "iter_trajectory_frames",
    "render_trajectory",
    "trajectory_frame_count",
    "write_video",
    "write_gif",
    "iter_montage",
    "montage",
    "grid_image",
    "write_png",
    "figure7",
    "plot_conditions",
    "plot_jacobian_field",
    "joint_positions",
]

INSTALL_HINT = ("install Mesa's EGL (apt-get install libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri) "
                "or use a GPU with its vendor's EGL driver")

#: Goal counts as reached within this distance (tasks.reaching.SUCCESS_RADIUS; not imported, to keep
#: this module free of MuJoCo imports until it renders).
SUCCESS_RADIUS = 0.05

TRACE_RGBA = (1.0, 0.72, 0.12, 1.0)     # amber: far from the red hand and the green goal
GOAL_RING_RGBA = (0.25, 0.95, 0.25, 0.9)
GOAL_RING_RADIUS = 4 * SUCCESS_RADIUS
START_RGBA = (0.95, 0.95, 0.95, 1.0)
_TRACE_Z = 0.004                       # just above the floor, under the arm and the target

_DISABLED = ("disable", "disabled", "off", "false", "0")


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be opened through EGL. The message is one line saying what to install."""


def _one_line(e: BaseException, limit: int = 160) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _prepare_environment() -> None:
    """MUJOCO_GL=egl if unset (before MuJoCo is imported here); PYOPENGL_PLATFORM must allow EGL."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if platform and platform.lower() != "egl":
        raise RenderUnavailable(f"cannot render: PYOPENGL_PLATFORM={platform!r} is set, but rendering uses "
                                "EGL: unset it or set it to 'egl'")


def _missing_gl_libraries() -> list[str]:
    """The GL libraries EGL rendering loads (libglvnd's libEGL and libOpenGL) that cannot be loaded."""
    import ctypes
    import ctypes.util
    import sys

    if not sys.platform.startswith("linux"):
        return []
    missing = []
    for soname, short in (("libEGL.so.1", "EGL"), ("libOpenGL.so.0", "OpenGL")):
        try:
            ctypes.CDLL(soname)
        except OSError:
            found = ctypes.util.find_library(short)
            try:
                if not found:
                    raise OSError(soname)
                ctypes.CDLL(found)
            except OSError:
                missing.append(soname)
    return missing


def _open_gl_context(width: int, height: int):
    """An EGL GL context, made current; RenderUnavailable (one line) if there is none."""
    _prepare_environment()
    missing = _missing_gl_libraries()
    if missing:
        raise RenderUnavailable(f"cannot render: no EGL: {' and '.join(missing)} cannot be loaded; {INSTALL_HINT}")
    try:
        from mujoco import egl
    except Exception as e:  # noqa: BLE001 - missing libEGL/libOpenGL: ImportError, OSError, ...
        raise RenderUnavailable(f"cannot render: no EGL library could be loaded ({_one_line(e)}); "
                                f"{INSTALL_HINT}") from None
    try:
        ctx = egl.GLContext(width, height)
        ctx.make_current()
    except Exception as e:  # noqa: BLE001 - no device/display/config: ImportError, RuntimeError, GLError
        raise RenderUnavailable(f"cannot render: EGL could not open a GL context ({_one_line(e)}); "
                                f"{INSTALL_HINT}") from None
    return ctx


def gl_backend_check() -> str:
    """Opens (and frees) a small EGL context; returns the GL renderer's name, e.g. 'llvmpipe (LLVM 15.0.6,
    256 bits), Mesa 22.3.6' (software) or the GPU's. Raises RenderUnavailable (one line) without EGL."""
    ctx = _open_gl_context(16, 16)
    try:
        from OpenGL import GL
        name = GL.glGetString(GL.GL_RENDERER)
        version = GL.glGetString(GL.GL_VERSION)
        name = name.decode(errors="replace") if name else "unknown renderer"
        version = version.decode(errors="replace") if version else ""
        return f"{name}, OpenGL {version}" if version else name
    except Exception as e:  # noqa: BLE001
        raise RenderUnavailable(f"cannot render: the EGL context does not answer ({_one_line(e)}); "
                                f"{INSTALL_HINT}") from None
    finally:
        ctx.free()


# --------------------------------------------------------------------------------------------------
# caption font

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


# --------------------------------------------------------------------------------------------------
# the renderer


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
        self._ctx = _open_gl_context(width, height)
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


# --------------------------------------------------------------------------------------------------
# trajectories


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


# --------------------------------------------------------------------------------------------------
# files


def _temp_beside(path: Path, suffix: str) -> str:
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: folder {directory} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp" + suffix, dir=directory)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the finished file gets the usual permissions
    return tmp


def _even(frame: np.ndarray) -> np.ndarray:
    """H.264 with yuv420p needs even sizes: pads one black row/column where needed."""
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)))


def _as_rgb(frame) -> np.ndarray:
    f = np.asarray(frame)
    if f.ndim != 3 or f.shape[2] != 3 or f.dtype != np.uint8:
        raise ValueError(f"frames must be uint8 (H, W, 3), got {f.dtype} {f.shape}")
    return f


def _setup_ffmpeg():
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def write_video(frames, path, fps: float = 30, crf: int = 20, progress: bool = False, total: int | None = None) -> int:
    """Encodes ``frames`` (an iterable of uint8 (H, W, 3), consumed as it goes) to an MP4 (H.264, yuv420p)
    at ``path``, atomically; returns the frame count. Odd sizes are padded by one pixel to even."""
    media = _setup_ffmpeg()
    path = Path(path)
    it = iter(frames)
    if progress:
        from tqdm.auto import tqdm

        it = iter(tqdm(it, total=total, desc=path.name, unit="frame", leave=False))
    try:
        first = _even(_as_rgb(next(it)))
    except StopIteration:
        raise ValueError("write_video needs at least one frame") from None
    tmp = _temp_beside(path, path.suffix or ".mp4")
    n = 0
    try:
        with media.VideoWriter(tmp, shape=first.shape[:2], fps=fps, codec="h264", crf=crf,
                               encoded_format="yuv420p") as w:
            for f in itertools.chain([first], it):
                f = _even(_as_rgb(f))
                if f.shape != first.shape:
                    raise ValueError(f"frame {n} has shape {f.shape}, the first {first.shape}")
                w.add_image(f)
                n += 1
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return n


def write_gif(frames, path, fps: float = 15, scale: float | None = None, colors: int = 128, loop: int = 0) -> int:
    """Writes ``frames`` as an animated GIF (PIL, adaptive palette per frame) at ``path``, atomically;
    ``scale`` (e.g. 0.5) shrinks the frames first; returns the frame count. Frame delays are rounded to
    GIF's 10 ms units."""
    from PIL import Image

    path = Path(path)
    images = []
    for f in frames:
        im = Image.fromarray(_as_rgb(f))
        if scale is not None and scale != 1:
            im = im.resize((max(1, round(im.width * scale)), max(1, round(im.height * scale))),
                           Image.Resampling.LANCZOS)
        images.append(im.quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
    if not images:
        raise ValueError("write_gif needs at least one frame")
    tmp = _temp_beside(path, ".gif")
    try:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(20, int(round(1000 / fps / 10)) * 10), loop=loop, optimize=False,
                       disposal=1)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return len(images)


def write_png(image, path) -> None:
    """Writes one uint8 (H, W, 3) image as PNG, atomically."""
    from PIL import Image

    path = Path(path)
    tmp = _temp_beside(path, ".png")
    try:
        Image.fromarray(_as_rgb(image)).save(tmp, format="PNG")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# --------------------------------------------------------------------------------------------------
# montage


def _tile(frame: np.ndarray, size) -> np.ndarray:
    if frame.shape[1] == size[0] and frame.shape[0] == size[1]:
        return frame
    from PIL import Image

    return np.asarray(Image.fromarray(frame).resize(size, Image.Resampling.BOX))


def _grid_shape(n: int, cols: int | None):
    cols = int(cols) if cols else max(1, math.ceil(math.sqrt(n * 4 / 3)))
    if cols < 1:
        raise ValueError(f"cols must be >= 1, got {cols}")
    cols = min(cols, n)
    return cols, math.ceil(n / cols)


def grid_image(images, cols: int | None = None, tile_width: int | None = None, gap: int = 2,
               background=(20, 20, 22), max_width: int = 1920) -> np.ndarray:
    """Images side by side in a grid (row-major), each scaled to ``tile_width`` (by default the largest
    that keeps the grid within ``max_width``), ``gap`` pixels apart."""
    images = [_as_rgb(i) for i in images]
    if not images:
        raise ValueError("grid_image needs at least one image")
    cols, rows = _grid_shape(len(images), cols)
    h0, w0 = images[0].shape[:2]
    if tile_width is None:
        tile_width = min(w0, (max_width - gap * (cols + 1)) // cols)
    tw = max(8, int(tile_width))
    th = max(8, round(h0 * tw / w0))
    out = np.empty((rows * th + (rows + 1) * gap, cols * tw + (cols + 1) * gap, 3), np.uint8)
    out[:] = background
    for i, img in enumerate(images):
        r, c = divmod(i, cols)
        y, x = gap + r * (th + gap), gap + c * (tw + gap)
        out[y:y + th, x:x + tw] = _tile(img, (tw, th))
    return out


def iter_montage(frame_sources, cols: int | None = None, tile_width: int | None = None, gap: int = 2,
                 max_width: int = 1920):
    """Yields montage frames: at time t, frame t of every source (a list or an iterator of frames)
    tiled in a grid; a source that has ended shows its last frame. Runs as long as the longest source.
    Sources are pulled lazily, so each may be a generator (``iter_trajectory_frames``)."""
    its = [iter(s) for s in frame_sources]
    if not its:
        raise ValueError("montage needs at least one frame source")
    last = [None] * len(its)
    alive = [True] * len(its)
    while True:
        for i, it in enumerate(its):
            if alive[i]:
                try:
                    last[i] = _as_rgb(next(it)).copy()
                except StopIteration:
                    alive[i] = False
                    if last[i] is None:
                        raise ValueError(f"frame source {i} is empty") from None
        if not any(alive):
            return
        yield grid_image(last, cols, tile_width, gap, max_width=max_width)


def montage(frame_lists, cols: int | None = None, tile_width: int | None = None, gap: int = 2,
            max_width: int = 1920) -> list[np.ndarray]:
    """Many tests side by side: frame lists tiled in a grid of ``cols`` columns, scaled-down tiles,
    shorter lists padded with their last frame (see ``iter_montage``)."""
    return list(iter_montage(frame_lists, cols, tile_width, gap, max_width))


# --------------------------------------------------------------------------------------------------
# still pictures (matplotlib Agg; no GL)


def _figure(figsize, layout=None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=110, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def _save_figure(fig, path_png) -> None:
    path = Path(path_png)
    tmp = _temp_beside(path, ".png")
    try:
        fig.savefig(tmp, format="png", bbox_inches="tight", facecolor="white")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def joint_positions(postures_deg) -> np.ndarray:
    """(..., 3) postures in degrees -> (..., 4, 2): base, elbow, wrist, hand (SPEC section 3 kinematics;
    the same numbers as MuJoCo's bodies, checked in tests/test_render.py)."""
    from tasks.arm import LIMB_LENGTHS

    phi = np.cumsum(np.radians(np.asarray(postures_deg, dtype=float)), axis=-1)
    seg = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * LIMB_LENGTHS[:, None]
    pts = np.cumsum(seg, axis=-2)
    zero = np.zeros(pts.shape[:-2] + (1, 2))
    return np.concatenate([zero, pts], axis=-2)


def _workspace_outline(ax, reach=3.6):
    a = np.linspace(0, 2 * np.pi, 200)
    ax.plot(reach * np.cos(a), reach * np.sin(a), color="0.85", lw=0.8, zorder=0)
    ax.plot([0], [0], marker="s", color="0.3", ms=5, zorder=5)


def _group_by_goal(goals, tol=1e-6):
    keys, groups = [], []
    for i, g in enumerate(goals):
        for k, key in enumerate(keys):
            if np.linalg.norm(key - g) < tol:
                groups[k].append(i)
                break
        else:
            keys.append(g)
            groups.append([i])
    return keys, groups


def figure7(trajectories, goals, path_png, titles=None, posture_every: int | None = None,
            max_postures: int = 14, radius: float = SUCCESS_RADIUS, suptitle: str | None = None,
            panel_size: float = 4.2) -> None:
    """A Figure 7 style still (PNG): one panel per distinct goal; in it each trajectory's postures
    (every ``posture_every``-th, by default about ``max_postures`` per trajectory) as thin lines, the
    final posture thick, the hand path, the start hand (open circle) and the goal (green disc of the
    success radius and a cross).

    ``trajectories``: list of (T, 3) joint angles in degrees; ``goals``: one (2,) per trajectory.
    ``titles``: one per panel (in order of first appearance of each goal), or None.
    """
    trajs = [_trajectory(t) for t in trajectories]
    goals = [np.asarray(g, dtype=float).reshape(2) for g in goals]
    if len(trajs) != len(goals) or not trajs:
        raise ValueError(f"need one goal per trajectory and at least one, got {len(trajs)} and {len(goals)}")
    keys, groups = _group_by_goal(goals)
    import matplotlib

    fig = _figure((panel_size * len(keys), panel_size + 0.3))
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    cmap = matplotlib.colormaps["tab10"]
    extents = []
    for p, (goal, members) in enumerate(zip(keys, groups)):
        ax = axes[p]
        _workspace_outline(ax)
        pts_all = [np.array([[0.0, 0.0]]), goal[None]]
        for j, i in enumerate(members):
            t = trajs[i]
            colour = cmap(j % 10)
            every = posture_every or max(1, math.ceil((len(t) - 1) / max(1, max_postures)))
            idx = list(range(0, len(t) - 1, every))
            joints = joint_positions(t)  # (T, 4, 2)
            for k in idx:
                ax.plot(joints[k, :, 0], joints[k, :, 1], color=colour, lw=0.6, alpha=0.45,
                        solid_capstyle="round", zorder=2)
            ax.plot(joints[-1, :, 0], joints[-1, :, 1], color=colour, lw=2.6, solid_capstyle="round",
                    marker="o", ms=3, zorder=4)
            ax.plot(joints[:, 3, 0], joints[:, 3, 1], color=colour, lw=1.0, ls="-", alpha=0.9, zorder=3)
            ax.plot(joints[0, 3, 0], joints[0, 3, 1], marker="o", mfc="white", mec=colour, ms=5, zorder=5)
            pts_all.append(joints.reshape(-1, 2))
        import matplotlib.patches as mpatches

        ax.add_patch(mpatches.Circle(goal, radius, color=(0.1, 0.75, 0.1), alpha=0.6, zorder=6))
        ax.plot(*goal, marker="+", color=(0.0, 0.45, 0.0), ms=14, mew=1.5, zorder=7)
        extents.append(np.concatenate(pts_all))
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        title = titles[p] if titles and p < len(titles) else (f"goal ({goal[0]:.2f}, {goal[1]:.2f}), "
                                                               f"{len(members)} trajectories")
        ax.set_title(title, fontsize=9)
    # one scale for all panels, so they compare
    allp = np.concatenate(extents)
    lo, hi = allp.min(0) - 0.25, allp.max(0) + 0.25
    c, half = (lo + hi) / 2, max(hi - lo) / 2
    for ax in axes:
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
        fig.tight_layout(rect=(0, 0, 1, 0.95))
    else:
        fig.tight_layout()
    _save_figure(fig, path_png)


def _classifier_arrays(pop):
    if not isinstance(pop, dict):
        raise TypeError(f"classifiers must be a dict of arrays (XCSF.classifiers()), got {type(pop).__name__}")
    center = np.asarray(pop["center"], dtype=float)
    stretch = np.asarray(pop["stretch"], dtype=float)
    n, k = center.shape if center.ndim == 2 else (0, 0)
    if center.ndim != 2 or stretch.shape != center.shape:
        raise ValueError(f"center and stretch must be (n, k) arrays, got {center.shape} and {stretch.shape}")
    rot = pop.get("rotation")
    rot = np.broadcast_to(np.eye(k), (n, k, k)) if rot is None else np.asarray(rot, dtype=float).reshape(n, k, k)
    num = np.asarray(pop.get("numerosity", np.ones(n)), dtype=float).reshape(n)
    return center, stretch, rot, num


def projected_ellipses(center, stretch, rotation, pair, scale: float = 0.2):
    """2-D shadows of ellipsoids {c + R diag(s) z : |z| <= 1} on dimensions ``pair``: (centres (n,2),
    widths (n,), heights (n,), angles in degrees (n,)), full axis lengths already times ``scale``.

    The shadow of an ellipsoid with axes A = R diag(s) on the rows P of ``pair`` is the ellipse with
    shape matrix P A A^T P^T (its semi-axes: square roots of that matrix's eigenvalues)."""
    pair = list(pair)
    A = rotation * stretch[:, None, :]  # columns of R scaled by s
    PA = A[:, pair, :]  # (n, 2, k)
    cov = PA @ np.swapaxes(PA, 1, 2)  # (n, 2, 2)
    evals, evecs = np.linalg.eigh(cov)  # ascending
    semi = np.sqrt(np.clip(evals, 0, None)) * scale
    major = evecs[:, :, 1]
    angles = np.degrees(np.arctan2(major[:, 1], major[:, 0]))
    return center[:, pair], 2 * semi[:, 1], 2 * semi[:, 0], angles


def plot_conditions(classifiers, path_png, pairs=((0, 1), (0, 2), (1, 2)), scale: float = 0.2,
                    title: str | None = None, titles=None, labels=("shoulder", "elbow", "wrist"),
                    ranges_deg=((-60, 150), (0, 150), (-10, 150)), panel_size: float = 3.6) -> None:
    """The population's conditions as ellipses: each ellipsoid projected (its shadow) onto each pair of
    posture dimensions, at ``scale`` (0.2 = the paper's 20%) of its size, in normalised posture space
    ([0, 1] per joint; ticks also in degrees). Line darkness grows with numerosity.

    ``classifiers``: one population (a dict with 'center' (n,k), 'stretch' (n,k), optional 'rotation'
    (n,k,k) whose columns are the axes, optional 'numerosity' (n,); ``XCSF.classifiers()`` gives this)
    or a list of them (e.g. before and after compaction): one row of panels each; ``titles`` per row.
    """
    pops = [classifiers] if isinstance(classifiers, dict) else list(classifiers)
    if not pops:
        raise ValueError("plot_conditions needs at least one population")
    from matplotlib.collections import EllipseCollection

    fig = _figure((panel_size * len(pairs), (panel_size + 0.3) * len(pops) + 0.4), layout="constrained")
    subfigs = fig.subfigures(len(pops), 1, squeeze=False)[:, 0]
    for r, pop in enumerate(pops):
        center, stretch, rot, num = _classifier_arrays(pop)
        order = np.argsort(num)  # the most numerous drawn last, on top
        n = len(num)
        base = min(0.9, 25 / math.sqrt(max(n, 1)))  # thousands of outlines: fainter lines
        colours = np.zeros((n, 4))
        colours[:, :3] = (0.1, 0.25, 0.6)
        if n:
            colours[:, 3] = base * (0.35 + 0.65 * np.log1p(num) / max(np.log1p(num.max()), 1e-9))
        axes = subfigs[r].subplots(1, len(pairs), squeeze=False)[0]
        for c, pair in enumerate(pairs):
            ax = axes[c]
            if n:
                xy, w, h, ang = projected_ellipses(center[order], stretch[order], rot[order], pair, scale)
                ax.add_collection(EllipseCollection(w, h, ang, units="xy", offsets=xy,
                                                    offset_transform=ax.transData, facecolors="none",
                                                    edgecolors=colours[order], linewidths=0.5))
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_aspect("equal")
            for axis, dim, setter in ((ax.xaxis, pair[0], ax.set_xlabel), (ax.yaxis, pair[1], ax.set_ylabel)):
                lo, hi = ranges_deg[dim]
                axis.set_ticks([0, 0.5, 1])
                axis.set_ticklabels([f"{lo:g}°", f"{(lo + hi) / 2:g}°", f"{hi:g}°"], fontsize=7)
                setter(labels[dim], fontsize=8)
        row_title = titles[r] if titles and r < len(titles) else None
        subfigs[r].suptitle((row_title + ": " if row_title else "") + f"{n} classifiers ({int(num.sum())} micro)",
                            fontsize=9)
    fig.suptitle(title or f"conditions projected onto joint pairs ({scale:.0%} of their size)", fontsize=10)
    _save_figure(fig, path_png)


def _mean_jacobian(out) -> np.ndarray:
    """(2, 3) from a jacobian function's result: a (2, 3) array or (J (M,2,3), numerosity, fitness),
    the latter reduced to the fitness-weighted mean (what XCSF's system prediction uses)."""
    if isinstance(out, tuple):
        J, _num, fit = (np.asarray(x, dtype=float) for x in out[:3])
        if len(J) == 0:
            return np.full((2, 3), np.nan)
        w = fit if np.sum(fit) > 0 else np.ones(len(J))
        return np.einsum("m,mij->ij", w / w.sum(), J)
    J = np.asarray(out, dtype=float)
    return J.reshape(2, 3)


def plot_jacobian_field(jacobian_fn, path_png, n: int = 7, wrist_deg: float | None = None,
                        border: float = 0.1, arrow_deg: float = 10.0, compare_true: bool = True,
                        title: str | None = None, panel_size: float = 5.0) -> None:
    """Local Jacobians as arrows over the workspace (PNG).

    Postures: an n x n grid of shoulder x elbow inside the ranges shrunk by ``border``, the wrist at
    ``wrist_deg`` (default the centre of its range). At each posture's hand position, three arrows: the
    hand displacement for ``arrow_deg`` degrees of each joint (shoulder, elbow, wrist: three colours),
    from ``jacobian_fn(posture_deg)`` (per radian; a (2, 3) array, or an ``ArmForwardModel.jacobians``
    style tuple, reduced to the fitness-weighted mean). With ``compare_true`` a second panel shows the
    true (analytic) Jacobian the same way, and the title gives the mean relative error.
    """
    from tasks.arm import JOINT_RANGES_DEG, analytic_jacobian

    ranges = np.asarray(JOINT_RANGES_DEG, dtype=float)
    width = ranges[:, 1] - ranges[:, 0]
    lo, hi = ranges[:, 0] + border * width, ranges[:, 1] - border * width
    wrist = float(np.mean(ranges[2])) if wrist_deg is None else float(wrist_deg)
    sh, el = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
    postures = np.stack([sh.ravel(), el.ravel(), np.full(sh.size, wrist)], axis=1)
    learned = np.array([_mean_jacobian(jacobian_fn(p)) for p in postures])
    true = analytic_jacobian(postures)
    hands = joint_positions(postures)[:, 3]
    panels = [("learned", learned)] + ([("true", true)] if compare_true else [])
    colours = [(0.85, 0.2, 0.15), (0.15, 0.45, 0.85), (0.2, 0.65, 0.2)]
    fig = _figure((panel_size * len(panels), panel_size + 0.4))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    step = math.radians(arrow_deg)
    for ax, (name, J) in zip(axes, panels):
        _workspace_outline(ax)
        ax.scatter(hands[:, 0], hands[:, 1], s=4, color="0.4", zorder=3)
        for j, jn in enumerate(("shoulder", "elbow", "wrist")):
            d = J[:, :, j] * step
            ok = np.all(np.isfinite(d), axis=1)
            ax.quiver(hands[ok, 0], hands[ok, 1], d[ok, 0], d[ok, 1], angles="xy", scale_units="xy", scale=1,
                      color=colours[j], width=0.004, headwidth=3.5, headlength=4, zorder=4,
                      label=f"{jn} +{arrow_deg:g}°")
        ax.set_aspect("equal")
        ax.set_xlim(-3.9, 3.9)
        ax.set_ylim(-3.9, 3.9)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{name} Jacobian (wrist at {wrist:g}°)", fontsize=9)
        ax.legend(loc="lower left", fontsize=7, framealpha=0.8)
    ok = np.all(np.isfinite(learned), axis=(1, 2))
    err = np.linalg.norm(learned[ok] - true[ok], axis=1) / np.maximum(np.linalg.norm(true[ok], axis=1), 1e-12)
    summary = f"mean relative column error {np.mean(err):.3f}" if ok.any() else "no local models"
    fig.suptitle(title or f"hand displacement for {arrow_deg:g}° of each joint; {summary}", fontsize=10)
    fig.tight_layout()
    _save_figure(fig, path_png)
