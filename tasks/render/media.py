"""Videos and pictures as files: MP4 (H.264, yuv420p, streamed to ffmpeg through mediapy, with
ffmpeg from imageio-ffmpeg), GIF (PIL, one adaptive palette per frame), PNG, and montages that tile
several tests' frames. Every file is written to a temporary file beside the target and renamed
(``xcsf._files.atomic_path``), so a reader never sees half a file. No GL, no MuJoCo.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from xcsf._files import atomic_path

__all__ = ["write_video", "write_gif", "write_png", "grid_image", "iter_montage", "montage"]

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
    n = 0
    with atomic_path(path, path.suffix or ".mp4") as tmp:
        with media.VideoWriter(tmp, shape=first.shape[:2], fps=fps, codec="h264", crf=crf,
                               encoded_format="yuv420p") as w:
            for f in itertools.chain([first], it):
                f = _even(_as_rgb(f))
                if f.shape != first.shape:
                    raise ValueError(f"frame {n} has shape {f.shape}, the first {first.shape}")
                w.add_image(f)
                n += 1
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
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(20, int(round(1000 / fps / 10)) * 10), loop=loop, optimize=False,
                       disposal=1)
    return len(images)


def write_png(image, path) -> None:
    """Writes one uint8 (H, W, 3) image as PNG, atomically."""
    from PIL import Image

    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray(_as_rgb(image)).save(tmp, format="PNG")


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


