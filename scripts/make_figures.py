"""Make the README picture ``docs/walker.png``: a point-light walker and the two scales.

Pure forward model (no fitting): the typical male walker (pattern 1.10-4.00) seen by the
thesis's observer at 45 deg, as white dots on black over one stride, and the typical male
and female walkers placed on the motion scale (torsion ratio) and the form scale (Cm).

Usage: ``python scripts/make_figures.py [--out docs/walker.png]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gaitfit import Camera  # noqa: E402
from gaitfit import plot as gp  # noqa: E402
from gaitfit.io.atomic import atomic_path  # noqa: E402
from gaitfit.model.patterns import pattern  # noqa: E402
from gaitfit.model.walker import synthesize  # noqa: E402
from gaitfit.video.render import render_truth  # noqa: E402

__all__ = ["make_walker_png", "main"]

REPO = Path(__file__).resolve().parents[1]


def _as_result(name: str, label: str) -> dict:
    p = pattern(name)
    return {
        "input": label,
        "cm": {"value": float(p.cm), "stderr": None},
        "torsion_ratio": {"value": float(p.torsion_ratio), "stderr": None},
    }


def make_walker_png(out: Path) -> Path:
    """Draw and write the README picture (atomically); returns ``out``."""
    traj = synthesize(pattern("1.10-4.00"), fps=30.0, cycles=1.0)
    cam = Camera(azimuth_deg=45.0, scale=100.0, image_size=(420, 340))
    truth = render_truth(traj, cam)
    fig = Figure(figsize=(8.0, 3.0), dpi=90)
    gs = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.9], wspace=0.05)
    ax = fig.add_subplot(gs[0])
    ax.set_facecolor("black")
    frames = np.linspace(0, truth.positions.shape[0] - 1, 6).round().astype(int)
    for k, t in enumerate(frames):
        pts = truth.positions[t][truth.visible[t]]
        a = 0.25 + 0.75 * (k == len(frames) - 1)
        ax.scatter(pts[:, 0], pts[:, 1], s=14 if a == 1 else 6, c="white", alpha=a, lw=0)
    ax.set_xlim(60, 360)
    ax.set_ylim(330, 20)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title("point-light walker, 45° (1.10-4.00)", fontsize=9)
    gp.plot_scales(
        [
            _as_result("1.10-4.00", "typical male 1.10-4.00"),
            _as_result("0.98-0.25", "typical female 0.98-0.25"),
        ],
        ax=fig.add_subplot(gs[1]),
    )
    FigureCanvasAgg(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    out.chmod(0o644)
    return out


def main(argv=None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "walker.png")
    args = ap.parse_args(argv)
    out = make_walker_png(args.out)
    print(f"wrote {out} ({out.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
