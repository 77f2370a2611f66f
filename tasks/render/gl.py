"""OpenGL for off-screen renders: EGL probing and one GL context, with one-line errors.

Rendering needs OpenGL through EGL: Mesa's software EGL (llvmpipe) on a machine without a GPU
(Debian: ``apt-get install libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri``), or a GPU's vendor
EGL, which libglvnd picks by itself, with no code change. The context is opened with ``mujoco.egl``
directly (not through ``mujoco.Renderer``, which uses whatever backend ``MUJOCO_GL`` named when
MuJoCo was first imported), so rendering also works in a process that imported MuJoCo with
``MUJOCO_GL=disable`` (the test suite, the CLI). If no EGL can be opened (library missing, no device,
no display), ``RenderUnavailable`` is raised with one line that says what to install.
``MUJOCO_EGL_DEVICE_ID`` picks the EGL device as usual. This module imports MuJoCo only inside its
functions, and sets ``MUJOCO_GL=egl`` first if it is unset, so merely importing it changes nothing.
"""

from __future__ import annotations

import os

__all__ = ["RenderUnavailable", "INSTALL_HINT", "gl_backend_check", "open_gl_context", "check_environment"]

INSTALL_HINT = ("install Mesa's EGL (apt-get install libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri) "
                "or use a GPU with its vendor's EGL driver")


_DISABLED = ("disable", "disabled", "off", "false", "0")


class RenderUnavailable(RuntimeError):
    """No OpenGL context could be opened through EGL. The message is one line saying what to install."""


def _one_line(e: BaseException, limit: int = 160) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."


def check_environment() -> None:
    """RenderUnavailable (one line) if the environment asks MuJoCo for another GL backend than EGL
    (``MUJOCO_GL=osmesa``/``glfw``, ``PYOPENGL_PLATFORM``): checked before anything imports MuJoCo,
    whose own messages for these cases mislead. Sets ``MUJOCO_GL=egl`` if unset."""
    _prepare_environment()


def _prepare_environment() -> None:
    """MUJOCO_GL=egl if unset (before MuJoCo is imported here); PYOPENGL_PLATFORM must allow EGL."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    backend = os.environ["MUJOCO_GL"].lower()
    if backend not in ("egl", "disable", ""):
        # MuJoCo's own osmesa/glfw paths would fail with their own messages (one prints a literal
        # '{!r}'); the renders here open EGL themselves
        raise RenderUnavailable(f"cannot render: MUJOCO_GL={os.environ['MUJOCO_GL']!r} is set, but rendering "
                                "uses EGL: unset it or set MUJOCO_GL=egl")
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


def open_gl_context(width: int, height: int):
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
    ctx = open_gl_context(16, 16)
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


