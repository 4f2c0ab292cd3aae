"""Left or right: which side of a tracked walker is which.

An orthographic view of a walker at azimuth ``az`` looks like its mirror image at
``-az`` (DESIGN.md views: azimuth 0 = the walker's right side, 90 = the front), so the
template fit leaves left and right open.  Two things can settle it: occlusion (the
side nearer the camera is hidden less often; used only when the asymmetry is
significant, :func:`occlusion_asymmetry_test`) and the facing prior (the walker comes
toward the camera side, as in the thesis's 45 deg display; a caller's ``facing``
overrides).  :func:`decide_left_right` applies them in that order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..core.trajectory import JOINTS
from .template import MIRROR

__all__ = ["ALPHA", "LeftRight", "presence", "occlusion_asymmetry_test", "decide_left_right"]

#: Significance level of the occlusion asymmetry test (two-sided).
ALPHA = 0.01


class LeftRight(NamedTuple):
    """How left and right were told apart (:func:`decide_left_right`).

    Attributes:
        swap: the template fit's labels were mirrored (and the azimuth negated).
        method: ``"occlusion"`` (significant asymmetry), ``"facing prior"`` (the walker
            faces the camera side, ``facing`` of :func:`label`), ``"facing given"``
            (the caller's ``facing``), or ``"undetermined"`` (a side view without
            significant occlusion: nothing tells the sides apart).
        confidence: 0.5 (a coin toss) .. 1; for occlusion ``1 - p / 2``, for the
            facing prior 0.75 (an assumption, not a measurement), 1 when given.
        p_value: two-sided p of the occlusion asymmetry test (NaN: not tested).
        asymmetry: mean per frame of (left joints hidden - right joints hidden), as
            labelled before any swap.
    """

    swap: bool
    method: str
    confidence: float
    p_value: float
    asymmetry: float


def label_lut(labels, ids) -> np.ndarray:
    """Tracklet id -> joint index (-1: unlabelled), over every id in ``labels`` and
    ``ids`` (per-frame tracklet ids)."""
    nid = max(
        max(labels, default=-1) + 1, max((int(i.max()) + 1 for i in ids if len(i)), default=0)
    )
    lut = np.full(nid, -1)
    for k, j in labels.items():
        lut[k] = j
    return lut


def presence(labels, ids, n_frames) -> np.ndarray:
    """``(frames, 13)`` bool: the joint has a labelled tracklet in the frame."""
    out = np.zeros((n_frames, 13), bool)
    if not labels:
        return out
    lut = label_lut(labels, ids)
    for t, i in enumerate(ids):
        j = lut[i] if len(i) else np.zeros(0, int)
        out[t, j[j >= 0]] = True
    return out


def occlusion_asymmetry_test(present, period_frames: float, n_detected=None) -> tuple[float, float]:
    """Is one side hidden more often than the other?  Returns ``(asymmetry, p)``.

    ``present``: ``(frames, 13)`` bool, the joint is labelled in the frame.  Per frame
    ``d = (left joints hidden) - (right joints hidden)`` (6 joints a side), where only as
    many joints count as hidden as dots are missing (``13 - n_detected``, scaling both
    sides): an unlabelled dot is a labelling failure, not an occlusion, and a video with
    all 13 dots in every frame carries no occlusion evidence.  Occlusion runs over many
    frames, so frames are
    not independent: ``d`` is averaged over blocks of a quarter gait cycle and the block
    means are tested against zero with Student's t (two-sided, blocks - 1 degrees of
    freedom).  ``asymmetry`` is the mean of ``d``; ``p`` is 1 with fewer than 4 blocks
    and 0 for a constant non-zero ``d``.
    """
    from scipy import stats

    r = [i for i, j in enumerate(JOINTS) if j.startswith("r_")]
    hidden = ~np.asarray(present, bool)
    hl = hidden[:, MIRROR[r]].sum(axis=1).astype(float)
    hr = hidden[:, r].sum(axis=1).astype(float)
    d = hl - hr
    if n_detected is not None:
        missing = np.maximum(13.0 - np.asarray(n_detected, float), 0.0)
        d = d * np.minimum(1.0, missing / np.maximum(hl + hr, 1.0))
    asym = float(d.mean()) if d.size else 0.0
    b = max(2, int(round(0.25 * period_frames)))
    nb = d.size // b
    if nb < 4:
        return asym, 1.0
    m = d[: nb * b].reshape(nb, b).mean(axis=1)
    sd = float(m.std(ddof=1))
    if sd == 0.0:
        return asym, (1.0 if m[0] == 0 else 0.0)
    t = float(m.mean()) / (sd / np.sqrt(nb))
    return asym, float(2.0 * stats.t.sf(abs(t), nb - 1))


def decide_left_right(
    present, az: float, period_frames: float, *, n_detected=None, facing=None
) -> LeftRight:
    """Keep or mirror the template fit's left/right labels (fitted azimuth ``az``, deg).

    An orthographic view of a walker at azimuth ``az`` looks like its mirror image at
    ``-az``; the two differ in which side is nearer the camera (the right when
    ``cos az > 0``) and in whether the walker comes toward the camera (``sin az > 0``).
    In order: a given ``facing`` decides (oblique and frontal views, ``|sin az| >
    0.17``); else occlusion decides when the view is oblique (``|cos az| > 0.3``) and
    :func:`occlusion_asymmetry_test` (``n_detected``: dots per frame) is significant at
    :data:`ALPHA` (the nearer side
    is hidden less often); else the facing prior ``"toward"``; a side view without
    significant occlusion stays ``"undetermined"``.
    """
    c, s = np.cos(np.deg2rad(az)), np.sin(np.deg2rad(az))
    asym, p = occlusion_asymmetry_test(present, period_frames, n_detected)
    if facing is not None and abs(s) > 0.17:
        return LeftRight(bool((s < 0) == (facing == "toward")), "facing given", 1.0, p, asym)
    if abs(c) > 0.3 and p < ALPHA and asym != 0:
        # left hidden more (asym > 0) means the right is nearer
        swap = bool((asym < 0) == (c > 0))
        return LeftRight(swap, "occlusion", float(1.0 - 0.5 * p), p, asym)
    if abs(s) > 0.17:
        return LeftRight(bool(s < 0), "facing prior", 0.75, p, asym)
    return LeftRight(False, "undetermined", 0.5, p, asym)
