"""Video files in and out: decode frames, encode frames, a progress bar.

Frames are 2D ``uint8`` arrays ``(height, width)`` (grey, row = image y down, column =
image x), the layout OpenCV and scikit-image use.  OpenCV's own container diagnostics are
silenced (the error contract allows one ``gaitfit: error:`` line and nothing else);
failures become :class:`~gaitfit.errors.GaitfitError` with what to do.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from ..errors import GaitfitError
from ..io.atomic import atomic_path

__all__ = [
    "CODECS",
    "quiet_stderr",
    "open_capture",
    "read_frames",
    "video_info",
    "resolve_codec",
    "write_video",
    "progress",
]

#: Default codec of each container suffix: ``.mp4`` mp4v, ``.avi`` MJPG, ``.mkv`` FFV1
#: (lossless).
CODECS = {".mp4": "mp4v", ".avi": "MJPG", ".mkv": "FFV1"}


@contextlib.contextmanager
def quiet_stderr():
    """Silence file descriptor 2 while OpenCV parses a container: its AVI/FFmpeg readers
    print diagnostics of their own that the error contract does not allow."""
    try:
        fd = os.dup(2)
    except OSError:  # pragma: no cover - no stderr at all
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(fd, 2)
    finally:
        os.close(fd)


def open_capture(path):
    """``cv2.VideoCapture`` of ``path``, opened with OpenCV's diagnostics silenced."""
    import cv2

    with quiet_stderr():
        return cv2.VideoCapture(str(path))


def read_frames(path) -> Iterator[np.ndarray]:
    """Decode a video file frame by frame as 2D uint8 arrays (grey)."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise GaitfitError(f"video {str(path)!r} not found; check the path")
    cap = open_capture(p)
    if not cap.isOpened():
        raise GaitfitError(f"{p.name} is not a video OpenCV can open; convert it to MP4 or AVI")
    # a grey stream (FFV1/raw Y800, as gaitfit render writes) is read as is, without the
    # grey -> BGR -> grey round trip (3x faster decoding)
    pix = int(cap.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT) or 0)
    if pix > 0 and pix.to_bytes(4, "little") in (b"Y800", b"GREY", b"Y8  ", b"GRAY"):
        cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    try:
        first = True
        while True:
            ok, fr = cap.read()
            if not ok:
                if first:
                    raise GaitfitError(
                        f"{p.name} has no decodable frames (empty video or unreadable codec); "
                        "re-encode it (e.g. ffmpeg -c:v mjpeg)"
                    )
                return
            first = False
            if fr.ndim == 3:
                fr = cv2.cvtColor(fr, cv2.COLOR_BGR2GRAY)
            yield fr
    finally:
        cap.release()


def video_info(path) -> tuple[float, int]:
    """``(fps, frame count)`` from the container (fps 30 when it states none; count 0
    when unknown)."""
    import cv2

    cap = open_capture(path)
    try:
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    finally:
        cap.release()
    return (fps if np.isfinite(fps) and fps > 0 else 30.0), n


def resolve_codec(out_path, codec=None) -> str:
    """The four-character codec for ``out_path``: ``codec`` checked, or the suffix's
    default (:data:`CODECS`)."""
    if codec is None:
        sfx = Path(out_path).suffix
        if sfx.lower() not in CODECS:
            raise GaitfitError(f"unsupported video type {sfx!r}; use .mp4, .avi or .mkv")
        codec = CODECS[sfx.lower()]
    if len(codec) != 4:
        raise GaitfitError(f"codec must be a four-character code such as FFV1, got {codec!r}")
    return codec


def write_video(
    out_path, frames: Iterable[np.ndarray], *, fps: float, size: tuple[int, int], codec=None
) -> Path:
    """Encode grey ``uint8`` frames of ``size = (width, height)`` px to ``out_path``,
    atomically (no half-written file on error).  ``codec``: a four-character code;
    default from the suffix (:data:`CODECS`)."""
    import cv2

    out_path = Path(out_path)
    codec = resolve_codec(out_path, codec)
    w, h = size
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(atomic_path(out_path))
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*codec), fps, (w, h), False)
        if not writer.isOpened():
            raise GaitfitError(
                f"OpenCV cannot write codec {codec!r} to {out_path.suffix}; use .mp4 or .avi"
            )
        try:
            for fr in frames:
                writer.write(fr)
        finally:
            writer.release()
    return out_path


def progress(it, total, show=None):
    """``it`` wrapped in a tqdm bar on stderr (``show=None``: only when stderr is a
    terminal)."""
    if show is None:
        show = sys.stderr.isatty()
    if not show:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, unit="frame", desc="track", leave=False)
