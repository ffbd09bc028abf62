"""Writing frames to a video file (shared by the envs' renderers)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_video(frames: np.ndarray, path: str | Path, fps: int = 30) -> Path:
    """Write (T, H, W, 3) uint8 frames to an .mp4 (ffmpeg via imageio) or a .gif."""
    import warnings

    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames = np.asarray(frames, dtype=np.uint8)
    suffix = path.suffix.lower()
    # imageio-ffmpeg starts ffmpeg with subprocess (fork + exec at once), which is safe beside JAX's threads.
    warnings.filterwarnings("ignore", message="os.fork\\(\\) was called", category=RuntimeWarning)
    if suffix == ".gif":
        imageio.mimsave(path, list(frames), duration=1.0 / fps, loop=0)
    elif suffix == ".mp4":
        imageio.mimsave(path, list(frames), fps=fps, macro_block_size=1)
    else:
        raise ValueError(f"video path {str(path)!r}: the suffix must be .mp4 or .gif")
    return path
