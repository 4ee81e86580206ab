"""Videos of episodes: an animated GIF (Pillow, always there) or, with the ``video`` extra (imageio,
imageio-ffmpeg), any format imageio writes (``.mp4``, …)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .extras import require

VIDEO_FFMPEG_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv", ".avi", ".webm")


def check_video_path(video: Path | str) -> Path:
    """Fail early (before any episode runs) where ``video``'s format needs a writer that is missing:
    ``.gif`` needs only Pillow; other formats imageio, and ``.mp4`` & co. its ffmpeg plugin."""
    path = Path(video)
    suffix = path.suffix.lower()
    if not suffix:
        raise ValueError(f"--video {video}: give a file name with its format, e.g. episode.gif or episode.mp4")
    if suffix != ".gif":
        purpose = f"--video {path.name} (only .gif is written without it)"
        require("imageio", "video", purpose)
        if suffix in VIDEO_FFMPEG_SUFFIXES:
            require("imageio_ffmpeg", "video", purpose)
    return path


def write_video(path: Path | str, frames: list[np.ndarray], fps: float) -> None:
    """Write frames as an animated GIF (Pillow) or, with the ``video`` extra (imageio, imageio-ffmpeg),
    any format imageio knows (``.mp4``, …)."""
    if not frames:
        raise ValueError("no frames to write")
    path = check_video_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        return
    import imageio.v3 as iio

    iio.imwrite(path, np.stack(frames), fps=fps)
