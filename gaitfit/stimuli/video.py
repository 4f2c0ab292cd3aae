"""Write rendered stimulus frames to a video file, atomically (:mod:`gaitfit.io.atomic`).

Grayscale 8-bit frames ``(T, H, W)``.  The container follows the suffix: ``.mkv`` (FFV1,
lossless, the default for stimuli), ``.avi`` (MJPG), ``.mp4`` (mp4v), as
:func:`gaitfit.video.render.render_video` does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GaitfitError
from ..io.atomic import atomic_path

__all__ = ["CODECS", "write_video", "read_video"]

CODECS = {".mkv": "FFV1", ".avi": "MJPG", ".mp4": "mp4v"}


def write_video(frames, path, *, fps: float = 30.0, codec: str | None = None) -> Path:
    """Write ``frames`` (``(T, H, W)`` uint8) to ``path``; nothing is left on failure."""
    from ..runtime import quiet_opencv

    path = Path(path)
    frames = np.asarray(frames)
    if frames.ndim != 3 or frames.shape[0] < 1:
        raise GaitfitError(f"frames must be (T, H, W) grayscale, got shape {frames.shape}")
    if not (np.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps must be a positive number, got {fps}")
    sfx = path.suffix.lower()
    if codec is None:
        if sfx not in CODECS:
            raise GaitfitError(f"unsupported video type {path.suffix!r}; use .mkv, .avi or .mp4")
        codec = CODECS[sfx]
    frames = np.clip(frames, 0, 255).astype(np.uint8)
    _, h, w = frames.shape
    quiet_opencv()
    import cv2

    with atomic_path(path) as tmp:
        vw = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*codec), float(fps), (w, h), False)
        if not vw.isOpened():
            raise GaitfitError(f"OpenCV cannot write codec {codec!r} to {path.suffix}")
        try:
            for fr in frames:
                vw.write(np.ascontiguousarray(fr))
        finally:
            vw.release()
    return path


def read_video(path) -> np.ndarray:
    """Read a grayscale video back as ``(T, H, W)`` uint8 (for tests and checks)."""
    from ..runtime import quiet_opencv

    quiet_opencv()
    import cv2

    cap = cv2.VideoCapture(str(path))
    out = []
    try:
        while True:
            ok, fr = cap.read()
            if not ok:
                break
            out.append(fr[..., 0] if fr.ndim == 3 else fr)
    finally:
        cap.release()
    if not out:
        raise GaitfitError(f"cannot read any frame from {path}")
    return np.stack(out)
