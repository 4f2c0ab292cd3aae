"""Shared test setup: float64 everywhere, paths to the real external data."""

from __future__ import annotations

from pathlib import Path

from gaitfit import runtime

# the process settings of the gaitfit programs (``gaitfit.runtime.configure`` without the
# cache): float64, and OpenCV/FFmpeg quiet before any test imports cv2
runtime.quiet_opencv()
runtime.enable_float64()

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = (REPO / ".." / "shared" / "data" / "external").resolve()
