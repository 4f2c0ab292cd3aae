"""Regenerate ``data/synthetic/``: the nine Table 4 patterns as canonical CSV + truth JSON.

Each walker: 4 gait cycles at 30 fps, torso length 500 mm (units "mm"), the thesis's
body frame (x forward, y up, z to the walker's right).  ``tests/test_synthetic_data.py``
checks that the files still match what this script produces.  The point-light videos in
``data/synthetic/videos/`` come from ``scripts/make_videos.py``.

    python scripts/make_synthetic.py
"""

from __future__ import annotations

from pathlib import Path

from gaitfit.app.cli import main
from gaitfit.model.patterns import PATTERNS

OUT = Path(__file__).resolve().parents[1] / "data" / "synthetic"
ARGS = ["--cycles", "4", "--fps", "30", "--torso-length", "500", "--units", "mm"]


def synth_args(name: str, out: Path) -> list[str]:
    """The ``gaitfit synth`` command line that makes one bundled walker."""
    return ["synth", "--pattern", name, *ARGS, "--out", str(out / f"{name}.csv")]


def main_() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name in PATTERNS:
        rc = main(synth_args(name, OUT))
        if rc != 0:
            raise SystemExit(rc)


if __name__ == "__main__":
    main_()
