"""Off-screen renders of the arm: GL probing (``gl``), frames (``frames``), video and image files
(``media``). The still pictures that need no GL are in ``tasks.plots``."""
from .frames import (Renderer, burn_caption, default_caption, iter_trajectory_frames, render_trajectory,
                     trajectory_frame_count, SUCCESS_RADIUS)
from .gl import INSTALL_HINT, RenderUnavailable, gl_backend_check
from .media import grid_image, iter_montage, montage, write_gif, write_png, write_video

__all__ = ["Renderer", "burn_caption", "default_caption", "iter_trajectory_frames", "render_trajectory",
           "trajectory_frame_count", "SUCCESS_RADIUS", "INSTALL_HINT", "RenderUnavailable", "gl_backend_check",
           "grid_image", "iter_montage", "montage", "write_gif", "write_png", "write_video"]
