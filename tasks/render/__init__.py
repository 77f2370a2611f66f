"""Off-screen renders of an arm (the paper's planar one or any 3-D arm of the testbed's convention): GL
probing (``gl``), what a frame needs of the arm (``scene``), frames (``frames``), video and image files
(``media``). The still pictures that need no GL are in ``tasks.plots``."""
from .frames import (
                     AUTO_CAMERA,
                     SUCCESS_RADIUS,
                     Renderer,
                     burn_caption,
                     default_caption,
                     iter_trajectory_frames,
                     render_trajectory,
                     trajectory_frame_count,
)
from .gl import INSTALL_HINT, RenderUnavailable, gl_backend_check
from .media import grid_image, iter_montage, montage, write_gif, write_png, write_video
from .scene import arm_physics, default_camera, default_success_radius

__all__ = ["Renderer", "burn_caption", "default_caption", "iter_trajectory_frames", "render_trajectory",
           "trajectory_frame_count", "SUCCESS_RADIUS", "AUTO_CAMERA", "arm_physics", "default_camera",
           "default_success_radius", "INSTALL_HINT", "RenderUnavailable", "gl_backend_check",
           "grid_image", "iter_montage", "montage", "write_gif", "write_png", "write_video"]
