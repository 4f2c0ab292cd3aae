"""The body frame from the joints: up, the body axis, and the gait period.

One module for "which way is up, which way is the walker going, how long is a cycle",
read off joint positions ``(frames, 13, dim)`` in canonical order (:data:`gaitfit.JOINTS`),
any units; NaN = missing.  ``up`` arguments are an axis index (0/1/2), a vector, or
``None`` = the signed coordinate axis nearest to the mean ankle->head direction.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import GaitfitError
from .trajectory import JOINT_INDEX, Trajectory

__all__ = ["positions_array", "up_vector", "body_axis", "estimate_period"]

_RS, _LS = JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]
_RH, _LH = JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]
_RA, _LA = JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"]
_HEAD = JOINT_INDEX["head"]


def positions_array(data) -> np.ndarray:
    """``(frames, 13, dim)`` float positions of a Trajectory (canonical order) or an array."""
    if isinstance(data, Trajectory):
        data = data.canonical().positions
    p = np.asarray(data, dtype=float)
    if p.ndim != 3 or p.shape[1] != 13:
        raise GaitfitError(f"expected positions (frames, 13, dim), got shape {p.shape}")
    return p


def up_vector(data, up=None) -> np.ndarray:
    """Unit up vector: ``up`` as axis index or vector, or the signed coordinate axis nearest
    to the mean ankle->head direction."""
    p = positions_array(data)
    dim = p.shape[2]
    if up is not None:
        if np.ndim(up) == 0:
            v = np.zeros(dim)
            v[int(up)] = 1.0
            return v
        v = np.asarray(up, float)
        return v / np.linalg.norm(v)
    d = body_axis(p)
    k = int(np.argmax(np.abs(d)))
    v = np.zeros(dim)
    v[k] = np.sign(d[k])
    return v


def body_axis(data) -> np.ndarray:
    """Mean ankle->head vector (data units; not normalised), or its fallbacks for
    partial joint sets: head above the hips, knees above the ankles, shoulders above
    the wrists, hips above the knees.  The unsnapped direction behind :func:`up_vector`.
    """
    p = positions_array(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        d = np.nanmean(p[:, _HEAD] - 0.5 * (p[:, _RA] + p[:, _LA]), axis=0)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        # fallbacks for partial joint sets: head above the hips, knees above the ankles,
        # wrists below the shoulders
        for upper, lower in (
            ((_HEAD,), (_RH, _LH)),
            ((JOINT_INDEX["r_knee"], JOINT_INDEX["l_knee"]), (_RA, _LA)),
            ((_RS, _LS), (JOINT_INDEX["r_wrist"], JOINT_INDEX["l_wrist"])),
            ((_RH, _LH), (JOINT_INDEX["r_knee"], JOINT_INDEX["l_knee"])),
        ):
            if np.all(np.isfinite(d)):
                break
            a = np.nanmean(p[:, list(upper)], axis=1)
            b = np.nanmean(p[:, list(lower)], axis=1)
            d = np.nanmean(a - b, axis=0)
    if not np.all(np.isfinite(d)):
        raise GaitfitError(
            "cannot find the up direction from these joints; pass the vertical axis (up=)"
        )
    return d


def _forward_separation(p, sep):
    """Ankle separation along each frame's own forward direction (3D with shoulders or
    hips), so that a walker who turns keeps one periodic signal; ``None`` otherwise."""
    if p.shape[2] != 3 or not np.nanstd(p[..., 2]) > 0:
        return None
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            u = up_vector(p)
        except GaitfitError:
            return None
        lat = []
        for a, b in ((_RS, _LS), (_RH, _LH)):
            v = p[:, a] - p[:, b]
            v = v - (v @ u)[:, None] * u
            lat.append(v / np.linalg.norm(v, axis=-1, keepdims=True))
        lat = np.nanmean(np.stack(lat), 0)
        mean = np.nanmean(lat, axis=0)
        if not np.all(np.isfinite(mean)):
            return None
        lat = np.where(np.all(np.isfinite(lat), -1, keepdims=True), lat, mean)
        n = np.linalg.norm(lat, axis=-1, keepdims=True)
        fwd = np.cross(u, lat / np.where(n > 1e-9, n, np.nan))
        sig = np.sum(sep * fwd, -1)
    return sig if np.isfinite(sig).sum() > 8 else None


def estimate_period(data, fps: float | None = None, *, min_s: float = 0.4, max_s: float = 3.0):
    """Gait period (s) by autocorrelation of the ankle separation (one cycle = right foot
    forward, left forward, right forward), refined by parabolic interpolation."""
    if isinstance(data, Trajectory):
        fps = data.fps if fps is None else fps
    if fps is None:
        raise GaitfitError("estimate_period needs fps")
    p = positions_array(data)
    sep = p[:, _RA] - p[:, _LA]
    # the component of the ankle separation with the largest variance (the forward one)
    var = np.nanvar(sep, axis=0)
    if not np.any(np.isfinite(var)):
        # fall back: wrists, knees
        raise GaitfitError("cannot estimate the gait period: the ankles are never both seen")
    sig = _forward_separation(p, sep)
    if sig is None:
        sig = sep[:, int(np.nanargmax(var))]
    ok = np.isfinite(sig)
    x = np.where(ok, sig - np.nanmean(sig), 0.0)
    n = x.size
    lo, hi = int(max(2, math.floor(min_s * fps))), int(min(n - 2, math.ceil(max_s * fps)))
    if hi <= lo + 2:
        raise GaitfitError(
            f"recording too short ({n / fps:.2f} s) to find a gait cycle; need at least "
            f"{2 * min_s:.1f} s of walking"
        )
    m = ok.astype(float)
    ac = np.array(
        [
            np.sum(x[: n - L] * x[L:]) / max(np.sum(m[: n - L] * m[L:]), 1.0)
            for L in range(0, hi + 2)
        ]
    )
    if ac[0] <= 0:
        raise GaitfitError("the ankles do not move: no gait cycle (is the walker standing still?)")
    ac = ac / ac[0]
    seg = ac[lo : hi + 1]
    # first strong local maximum
    peaks = [i for i in range(1, len(seg) - 1) if seg[i] >= seg[i - 1] and seg[i] > seg[i + 1]]
    peaks = [i for i in peaks if seg[i] > 0.3]
    if not peaks:
        raise GaitfitError("no periodic gait found in the ankle motion (fewer than one cycle?)")
    i = peaks[0]
    y0, y1, y2 = seg[i - 1], seg[i], seg[i + 1]
    den = y0 - 2 * y1 + y2
    off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    return float((lo + i + off) / fps)


# --- added by video ---
def side_basis(data) -> np.ndarray:
    """``(3, 2)`` matrix whose columns are the forward and up unit vectors of 3D data
    (any units, any orientation), so that ``positions @ side_basis(p)`` is the view from
    the walker's right (DESIGN.md azimuth 0: forward to the right, up up).

    Up: :func:`body_axis` (mean ankles -> head) made orthogonal to the walking direction
    (the mean hip velocity), snapped to a coordinate axis within 5 deg.  Forward: the hip
    velocity; on a treadmill (travel under half the ankles' RMS separation), the main
    horizontal direction of the ankles' swing, signed by the head's forward lean.
    """
    p = positions_array(data)
    if p.shape[2] != 3:
        raise GaitfitError(f"side_basis needs 3D positions, got {p.shape[2]}D")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pel = 0.5 * (p[:, _RH] + p[:, _LH])
        if not np.any(np.isfinite(pel)):
            pel = np.nanmean(p, axis=1)
        v = np.nanmean(np.diff(pel, axis=0), axis=0)
    d = body_axis(p)
    if np.linalg.norm(d) == 0:
        raise GaitfitError("cannot find the up direction from these joints; pass up=")
    v = v if np.all(np.isfinite(v)) else np.zeros(3)
    travel = np.linalg.norm(v) * max(p.shape[0] - 1, 1)
    swing = p[:, _RA] - p[:, _LA]
    swing = swing[np.all(np.isfinite(swing), axis=1)]
    spread = float(np.sqrt(np.mean(np.sum(swing**2, 1)))) if swing.size else 0.0
    walking = travel >= 0.5 * spread and travel > 0
    up = d / np.linalg.norm(d)
    if walking:
        vh = v / np.linalg.norm(v)
        up = up - (up @ vh) * vh
        up /= np.linalg.norm(up)
    k = int(np.argmax(np.abs(up)))
    if abs(up[k]) > math.cos(math.radians(5.0)):
        up = np.sign(up[k]) * np.eye(3)[k]
    if walking:
        v = v - (v @ up) * up
    elif swing.shape[0] > 2:  # treadmill: forward = the ankles' swing axis
        swing = swing - np.outer(swing @ up, up)
        _, _, vt = np.linalg.svd(swing - swing.mean(0), full_matrices=False)
        v = vt[0]
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            head_fwd = np.nanmean(p[:, _HEAD] - pel, axis=0)  # the head leans forward
        if np.all(np.isfinite(head_fwd)) and v @ head_fwd < 0:
            v = -v
    if np.linalg.norm(v) < 1e-12:
        v = np.eye(3)[(k + 1) % 3]
    return np.stack([v / np.linalg.norm(v), up], axis=1)


__all__ += ["side_basis"]
