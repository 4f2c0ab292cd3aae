"""How small a residual can any periodic walker model reach on a real walk? (issue 13)

Usage: ``python scripts/residual_bound.py [--external DIR]``: prints a markdown table.

Model-free: every joint coordinate of the recording is fitted on its own by least
squares with a polynomial trend in time (degree 1 = a walker moving at constant velocity,
the strictly periodic gait; 2-3 = a slow drift of posture and speed) plus 12 harmonics
of the gait frequency, at the period that gives the smallest residual (scanned within
5 % of :func:`gaitfit.core.bodyframe.estimate_period`'s, in 0.1 % steps).  No articulated model is
that free (it ties the joints together by rigid segments), so its rms residual is a
lower bound for any periodic model with such a drift, ours included; what is left is the
walker's cycle-to-cycle variation.  The residual's lag-1 autocorrelation (pooled over the
coordinates, at the file's frame rate) is printed beside it: a smooth cycle-to-cycle
variation at 120 fps gives r near 1 whatever model leaves it.

numpy's ``lstsq`` serves; nothing here is a solver of our own.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = REPO / ".." / "shared" / "data" / "external"
WALKS = ("02_01.c3d", "35_01.amc", "07_01.bvh", "08_02.bvh", "16_58.bvh", "39_10.bvh")
DEGREES = (1, 2, 3)
HARMONICS = 12


def periodic_bound(X: np.ndarray, t: np.ndarray, period: float, degree: int, K: int = HARMONICS):
    """RMS 3D distance and pooled lag-1 autocorrelation of the residual of a per-coordinate
    least-squares fit of ``X`` (T, J, D) by a degree-``degree`` trend plus ``K`` harmonics
    of ``1 / period`` (``t`` in seconds)."""
    ok = np.isfinite(X).all(axis=(1, 2))
    X, t = X[ok], t[ok]
    tn = (t - t.mean()) / (np.ptp(t) / 2)
    w = 2 * np.pi * t / period
    cols = [tn**d for d in range(degree + 1)]
    for k in range(1, K + 1):
        cols += [np.cos(k * w), np.sin(k * w)]
    A = np.stack(cols, axis=1)
    Y = X.reshape(len(t), -1)
    coef, *_ = np.linalg.lstsq(A, Y, rcond=None)
    R = Y - A @ coef
    rms = float(np.sqrt(np.mean(np.sum(R.reshape(X.shape) ** 2, axis=-1))))
    lag1 = float(np.sum(R[1:] * R[:-1]) / np.sum(R * R))
    return rms, lag1


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--external", default=str(EXTERNAL))
    a = ap.parse_args(argv)
    from gaitfit.core.bodyframe import estimate_period
    from gaitfit.io import read_mocap

    head = " | ".join(f"trend deg {d}: rms, lag-1 (period)" for d in DEGREES)
    print(f"| walk | units | frames | cycles | {head} |")
    print("|---" * (4 + len(DEGREES)) + "|")
    for name in WALKS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tr, _ = read_mocap(Path(a.external) / "cmu-mocap" / name)
        X, t = np.asarray(tr.positions, float), np.asarray(tr.times, float)
        p0 = estimate_period(tr)
        cells = []
        for d in DEGREES:
            rms, lag1, period = min(
                periodic_bound(X, t, p, d) + (p,) for p in p0 * np.arange(0.95, 1.05, 0.001)
            )
            cells.append(f"{rms:.4g}, {lag1:.2f} ({period:.3f} s)")
        print(f"| {name} | {tr.units} | {len(t)} | {np.ptp(t) / p0:.2f} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
