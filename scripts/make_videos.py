"""Bundled demo videos: the nine Table 4 patterns seen from 45 deg.

Writes ``data/synthetic/videos/<pattern>_az45.mkv`` (lossless FFV1, grey, 640x480 px,
30 frames/s, 3 gait cycles, depth occlusion, white dots of sigma 2 px on black, no
noise) and beside each the truth ``<pattern>_az45_truth.npz`` (``positions`` (frames, 13,
2) px, x right, y down; ``visible`` (frames, 13); ``fps``; ``joints``).  Deterministic:
rerunning reproduces the files (tests/test_track.py checks the bundled ones against
:func:`render`).

Run:  python scripts/make_videos.py [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gaitfit.model.camera import Camera
from gaitfit.model.patterns import PATTERNS, pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.render import render_frames, render_truth, render_video

__all__ = ["AZIMUTH", "OUT", "SETTINGS", "SIZE", "camera", "render", "video_name", "main"]

OUT = Path(__file__).resolve().parents[1] / "data" / "synthetic" / "videos"
AZIMUTH = 45.0  # deg (the thesis's observer at the walker's right front)
SIZE = (640, 480)  # width, height (px)
SCALE = 100.0  # px per torso length
FPS = 30.0
CYCLES = 3
#: Render options passed to gaitfit.video.render (dot sigma px, amplitude 8-bit levels).
SETTINGS = dict(occlusion="depth", dot_sigma=2.0, amplitude=200.0, noise_sd=0.0, seed=0)


def camera() -> Camera:
    """The bundled videos' camera (orthographic, following the walker)."""
    return Camera(azimuth_deg=AZIMUTH, scale=SCALE, image_size=SIZE)


def video_name(name: str) -> str:
    """File name of pattern ``name``'s video, e.g. ``1.04-1.00_az45.mkv``."""
    return f"{name}_az{int(AZIMUTH)}.mkv"


def _trajectory(name: str):
    return synthesize(pattern(name), fps=FPS, cycles=CYCLES)


def render(name: str):
    """``(frames iterator, RenderTruth)`` of pattern ``name``, as written to the video."""
    tr, cam = _trajectory(name), camera()
    truth = render_truth(tr, cam, occlusion=SETTINGS["occlusion"], seed=SETTINGS["seed"])
    return render_frames(tr, cam, truth=truth, **SETTINGS), truth


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="output folder")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for name in PATTERNS:
        vid = a.out / video_name(name)
        npz = vid.with_name(vid.stem + "_truth.npz")
        render_video(_trajectory(name), camera(), vid, fps=FPS, truth_path=npz, **SETTINGS)
        size = vid.stat().st_size + npz.stat().st_size
        total += size
        print(f"{vid.name}: {size / 1024:.0f} KiB")
    print(f"total {total / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
