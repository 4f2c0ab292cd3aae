"""Front or back quarter: which way a tracked walker goes, from the loop of its feet.

A walker whom the camera follows looks alike from the front and the back quarter
(azimuths ``az`` and ``180 - az``) in any one frame: the two views are mirror images,
and a point-light walker is nearly symmetric front to back.  Time is not: each ankle
runs a loop about the body, backward along the ground in stance and forward, lifted,
in swing.  Its signed area in the image (relative to the head) has one sign when the
walker faces image right and the other when it faces left, so it tells the two
quarters apart (the template at ``180 - az`` is the mirror image of that at ``az``, and
its loop runs the other way round).  Real gait lifts the swing foot about 10 cm; the
thesis's walker barely (its loop is 12x smaller), so there the test is rarely
significant and the labeller's rhythm cost decides alone.
"""

from __future__ import annotations

import numpy as np

from ..core.trajectory import JOINT_INDEX

__all__ = ["loop_area", "template_loop_area", "loop_direction_test"]

_ANKLES = (JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"])
_HEAD = JOINT_INDEX["head"]


def loop_area(rel) -> float:
    """Signed area (shoelace, units^2) swept by a path ``rel (n, 2)`` about its mean;
    pairs of consecutive rows with a NaN are left out.  Positive: clockwise on screen
    in image coordinates (x right, y down), i.e. counter-clockwise in the maths sense
    of ``[x, y]``."""
    rel = np.asarray(rel, float)
    ok = np.isfinite(rel).all(axis=1)
    if ok.sum() < 3:
        return 0.0
    x, y = (rel - rel[ok].mean(axis=0)).T
    pair = ok[:-1] & ok[1:]
    return float(0.5 * np.sum((x[:-1] * y[1:] - x[1:] * y[:-1])[pair]))


def template_loop_area(t2) -> float:
    """Summed loop area of the two ankles about the head over one cycle of a
    ``(phases, 13, 2)`` template (:func:`gaitfit.video.template.template2d`, torso
    units^2), phase increasing."""
    t2 = np.asarray(t2, float)
    t2 = np.concatenate([t2, t2[:1]])
    return sum(loop_area(t2[:, j] - t2[:, _HEAD]) for j in _ANKLES)


def loop_direction_test(positions, period_frames: float) -> tuple[float, float]:
    """Mean signed ankle-loop area per gait cycle and the two-sided p that it is zero.

    ``positions``: ``(frames, 13, 2)`` labelled image joints (px, NaN where unseen).
    Each ankle's path about the head is taken about its mean over the video, which
    the loop (a flat oval) winds round, so that every stretch of it sweeps area of the
    loop's one sign; the path is cut into quarter cycles (``period_frames / 4``), and
    the quarters' areas (px^2; pairs of consecutive frames with a NaN left out, a
    quarter with under half of its pairs dropped) are tested against zero with
    Student's t (both ankles pooled, ``n - 1`` degrees of freedom).  A short video of
    two cycles gives 16 quarters.  The mean is returned per cycle (4 quarters).  Fewer
    than 6 quarters: ``(0.0, 1.0)``.
    """
    from scipy import stats

    P = np.asarray(positions, float)
    q = max(2, int(round(0.25 * period_frames)))
    areas = []
    for j in _ANKLES:
        rel = P[:, j] - P[:, _HEAD]
        ok = np.isfinite(rel).all(axis=1)
        if ok.sum() < 3:
            continue
        x, y = (rel - rel[ok].mean(axis=0)).T
        cross = 0.5 * (x[:-1] * y[1:] - x[1:] * y[:-1])  # pair t -> t + 1
        pair = ok[:-1] & ok[1:]
        for s in range(0, cross.size - q + 1, q):
            if pair[s : s + q].mean() >= 0.5:
                areas.append(float(cross[s : s + q][pair[s : s + q]].sum()))
    a = np.asarray(areas)
    if a.size < 6:
        return 0.0, 1.0
    m = float(a.mean())
    sd = float(a.std(ddof=1))
    if sd == 0.0:
        return 4.0 * m, (1.0 if m == 0.0 else 0.0)
    t = m / (sd / np.sqrt(a.size))
    return 4.0 * m, float(2.0 * stats.t.sf(abs(t), a.size - 1))
