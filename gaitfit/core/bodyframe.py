"""The body frame from the joints: up, lateral, forward, heading, gait period and phase.

The ONE place for "which way is up, which way is the walker going, how long is a cycle,
where in the cycle is it", read off joint positions ``(frames, 13, dim)`` in canonical
order (:data:`gaitfit.JOINTS`) or a :class:`~gaitfit.Trajectory`, any units, any
orientation; NaN = missing.  Conventions (those of :mod:`gaitfit.model.walker`, whose
body world frame is x forward, y up, z right):

- ``up``: unit vector; ``up`` arguments are an axis index (0/1/2), a vector, or ``None``
  = the signed coordinate axis nearest to the mean ankle->head direction
  (:func:`up_vector`; :func:`body_axis` is the unsnapped direction).
- ``lateral``: unit *horizontal* (up removed) right-minus-left direction of the shoulder
  and hip lines (:data:`TORSO_PAIRS`), per frame (:func:`lateral_series`) or mean
  (:func:`lateral_axis`).
- ``forward = up x lateral``: with up = y and lateral = z this is x, as in the model.
- ``heading``: angle (radians) of the forward direction about ``up`` by the right-hand
  rule (positive = turning left, seen from above), measured from the data's first
  horizontal coordinate axis (:func:`heading_zero`: +x unless x is up, then +y); a
  thesis walker walking along +x has heading 0.  :func:`heading` is the mean heading,
  :func:`heading_series` the per-frame one (unwrapped).
- period (s): :func:`estimate_period`, the autocorrelation of the forward ankle
  separation; phase (cycles, in [0, 1)): :func:`gait_phase`, the gait phase at time 0 of
  the time axis, 0 = right-foot-forward double support, as ``WalkerParams.phase``
  (``phi(t) = phase + t / period``).
- :func:`body_frame` returns all of them at once as a :class:`BodyFrame`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import GaitfitError
from .trajectory import JOINT_INDEX, Trajectory

__all__ = [
    "BodyFrame",
    "TORSO_PAIRS",
    "LIMB_PAIRS",
    "positions_array",
    "up_vector",
    "body_axis",
    "lateral_series",
    "lateral_axis",
    "forward_axis",
    "travel_direction",
    "heading_zero",
    "heading",
    "heading_series",
    "gait_phase",
    "body_frame",
    "estimate_period",
    "sideways_share",
    "SIDEWAYS_SHARE",
]

_RS, _LS = JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]
_RH, _LH = JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]
_RA, _LA = JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"]
_HEAD = JOINT_INDEX["head"]

#: right/left joint pairs whose right-minus-left line gives the lateral direction.
TORSO_PAIRS: tuple[tuple[str, str], ...] = (("r_shoulder", "l_shoulder"), ("r_hip", "l_hip"))
#: the torso pairs and the limbs' (knees, ankles, elbows), for partial joint sets.
LIMB_PAIRS: tuple[tuple[str, str], ...] = TORSO_PAIRS + (
    ("r_knee", "l_knee"),
    ("r_ankle", "l_ankle"),
    ("r_elbow", "l_elbow"),
)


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


def _need_3d(p: np.ndarray, what: str) -> None:
    if p.shape[2] != 3:
        raise GaitfitError(f"{what} needs 3D joint positions, these are {p.shape[2]}D")


def _horizontal_unit(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``v`` (..., 3) with its component along ``u`` removed, normalised (NaN if ~0)."""
    h = v - (v @ u)[..., None] * u
    n = np.linalg.norm(h, axis=-1, keepdims=True)
    with np.errstate(all="ignore"):
        return h / np.where(n > 1e-12, n, np.nan)


def lateral_series(data, up=None, *, pairs=TORSO_PAIRS) -> np.ndarray:
    """Per-frame unit horizontal right-minus-left direction ``(frames, 3)``.

    Each pair's line ``right - left`` has its up component removed and is normalised;
    the pairs seen in a frame are averaged and the mean normalised again.  NaN in frames
    where no pair is seen.  3D only.
    """
    p = positions_array(data)
    _need_3d(p, "the lateral direction")
    u = up_vector(p, up)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        parts = [_horizontal_unit(p[:, JOINT_INDEX[a]] - p[:, JOINT_INDEX[b]], u) for a, b in pairs]
        lat = np.nanmean(np.stack(parts, 0), axis=0)
    return _horizontal_unit(lat, u)


def lateral_axis(data, up=None, *, pairs=TORSO_PAIRS) -> np.ndarray:
    """Mean unit horizontal right-minus-left direction ``(3,)`` over the frames.

    Raises GaitfitError when no pair is ever seen or the walker's lateral lines cancel
    (a walk that turns right round)."""
    p = positions_array(data)
    u = up_vector(p, up)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        m = np.nanmean(lateral_series(p, u, pairs=pairs), axis=0)
    n = np.linalg.norm(m)
    if not np.all(np.isfinite(m)) or n < 1e-6:
        names = ", ".join(f"{a}/{b}" for a, b in pairs)
        raise GaitfitError(
            f"cannot find the walker's lateral direction: no left/right pair ({names}) "
            "in any frame, or the walk turns right round; give joints of both sides"
        )
    return _horizontal_unit(m / n, u)


def forward_axis(data, up=None, *, pairs=TORSO_PAIRS) -> np.ndarray:
    """Mean unit forward direction ``up x lateral`` ``(3,)`` (the model's +x)."""
    p = positions_array(data)
    u = up_vector(p, up)
    return np.cross(u, lateral_axis(p, u, pairs=pairs))


#: :func:`sideways_share` above which a recording is not a forward walk.  Measured on
#: the real recordings in ``shared/data/external`` (whole recordings and the fit's
#: steady windows): the six steady CMU walks 0.00-0.01; the six KinectGait walks
#: 0.41-0.67 (the skeleton was fitted facing the sensor while the person walked across
#: it: its legs swing along its shoulder and hip lines as much as across them); CMU
#: 131_01 (stylised start-walk-stop) 0.25-0.43
SIDEWAYS_SHARE = 0.1


def sideways_share(data, up=None) -> float:
    """Share (0-1) of the legs' horizontal swing that runs along the body's left-right
    line: the variance of the ankles' separation (``r_ankle - l_ankle``, up removed)
    along each frame's shoulder and hip line (:func:`lateral_series`) over its whole
    horizontal variance.  Near 0 in a forward walk (the legs swing fore and aft, the
    step width stays), large when the legs swing along the shoulders (side-stepping, or
    a skeleton whose torso faces where its legs do not walk).  NaN without 8 frames of
    both ankles and a left/right pair.  3D only."""
    p = positions_array(data)
    _need_3d(p, "the sideways share")
    try:
        u = up_vector(p, up)
    except GaitfitError:
        return float("nan")
    lat = lateral_series(p, u)
    sw = p[:, _RA] - p[:, _LA]
    sw = sw - np.outer(sw @ u, u)
    ok = np.all(np.isfinite(sw), axis=1) & np.all(np.isfinite(lat), axis=1)
    if ok.sum() < 8:
        return float("nan")
    along = np.sum(sw[ok] * lat[ok], axis=1)
    across = np.sum(sw[ok] * np.cross(u, lat[ok]), axis=1)
    va, vc = float(np.var(along)), float(np.var(across))
    return va / (va + vc) if va + vc > 0 else float("nan")


def travel_direction(data, up=None) -> np.ndarray:
    """Unit horizontal direction of travel ``(3,)``: the mean frame-to-frame displacement
    of the joints' centroid (the fallback when no left/right pair is seen)."""
    p = positions_array(data)
    _need_3d(p, "the direction of travel")
    u = up_vector(p, up)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        v = np.nanmean(np.diff(np.nanmean(p, axis=1), axis=0), axis=0)
    if not np.all(np.isfinite(v)) or np.linalg.norm(v - (v @ u) * u) < 1e-12:
        raise GaitfitError("cannot find the walking direction: the walker does not travel")
    return _horizontal_unit(v, u)


def heading_zero(up) -> np.ndarray:
    """The direction of heading 0 for a unit ``up`` (3,): the first coordinate axis more
    than 26 deg from up (``|up[k]| < 0.9``: +x, or +y when x is up), made horizontal."""
    u = np.asarray(up, float)
    k = next(i for i in range(3) if abs(u[i]) < 0.9)
    return _horizontal_unit(np.eye(3)[k], u)


def _angle_about(v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Angle (radians) of horizontal ``v`` (..., 3) about ``u`` from :func:`heading_zero`."""
    e0 = heading_zero(u)
    e1 = np.cross(u, e0)  # e0 turned +90 deg about up
    return np.arctan2(v @ e1, v @ e0)


def heading(data, up=None, *, pairs=TORSO_PAIRS) -> float:
    """Mean heading (radians, in (-pi, pi]): the angle of :func:`forward_axis` about up
    (right-hand rule, positive = to the left) from :func:`heading_zero`."""
    p = positions_array(data)
    u = up_vector(p, up)
    return float(_angle_about(forward_axis(p, u, pairs=pairs), u))


def heading_series(data, up=None, *, pairs=TORSO_PAIRS) -> np.ndarray:
    """Per-frame heading ``(frames,)`` (radians, same convention as :func:`heading`),
    unwrapped over the frames where a pair is seen (NaN elsewhere); the first of them
    lies in (-pi, pi].  It includes the torso's own yaw oscillation (a few degrees)."""
    p = positions_array(data)
    u = up_vector(p, up)
    lat = lateral_series(p, u, pairs=pairs)
    ang = _angle_about(np.cross(u, lat), u)
    ok = np.isfinite(ang)
    out = np.full(ang.shape, np.nan)
    out[ok] = np.unwrap(ang[ok])
    return out


def gait_phase(data, period_s: float, *, fps: float | None = None, up=None) -> float:
    """Gait phase (cycles, in [0, 1)) at time 0 of the time axis: 0 = right-foot-forward
    double support, ``phi(t) = phase + t / period_s`` as ``WalkerParams.phase``.

    The forward ankle separation ``(r_ankle - l_ankle) . forward`` (per-frame forward,
    3D; the direction of travel in 2D, which is taken as a side view) is fitted by its
    first harmonic ``R cos(2 pi (t / period_s + phase))``, the maximum being right foot
    forward.  Times are a Trajectory's ``times`` (else ``arange / fps``).
    """
    times = None
    if isinstance(data, Trajectory):
        fps = data.fps if fps is None else fps
        times = np.asarray(data.times, float)
    p = positions_array(data)
    if times is None:
        if fps is None:
            raise GaitfitError("gait_phase needs fps (or a Trajectory)")
        times = np.arange(p.shape[0]) / float(fps)
    if not (np.isfinite(period_s) and period_s > 0):
        raise GaitfitError(f"the gait period must be > 0 s, got {period_s}")
    sep = p[:, _RA] - p[:, _LA]
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if p.shape[2] == 3:
            u = up_vector(p, up)
            try:
                fwd = np.cross(u, lateral_series(p, u, pairs=TORSO_PAIRS))
                mean = forward_axis(p, u)
            except GaitfitError:
                fwd = mean = travel_direction(p, u)
            fwd = np.where(np.all(np.isfinite(fwd), -1, keepdims=True), fwd, mean)
            x = np.sum(sep * fwd, -1)
        else:
            k = 1 - int(up) if up is not None and np.ndim(up) == 0 else 0
            travel = np.nanmean(np.diff(np.nanmean(p[..., k], axis=1)))
            x = sep[:, k] * (1.0 if not travel < 0 else -1.0)
    ok = np.isfinite(x)
    if ok.sum() < 4:
        raise GaitfitError("cannot find the gait phase: the ankles are seen in too few frames")
    w = 2.0 * math.pi / period_s
    A = np.stack([np.cos(w * times[ok]), np.sin(w * times[ok]), np.ones(ok.sum())], -1)
    c, *_ = np.linalg.lstsq(A, x[ok], rcond=None)
    # x ~ R cos(w t - d): maximum (right foot forward, phase 0) at t* = d / w
    d = math.atan2(c[1], c[0])
    return float((-(d / w) / period_s) % 1.0)


@dataclass(frozen=True, eq=False)
class BodyFrame:
    """Where the walker is and goes, from its joints (see the module's conventions).

    Attributes:
        up, lateral, forward: unit ``(3,)`` vectors in data axes (lateral and forward
            horizontal, ``forward = up x lateral``).
        heading: mean heading, radians; heading_series: ``(frames,)`` radians.
        period_s: gait period, seconds (None when not asked for and no fps).
        phase: gait phase at time 0, cycles (None when ``period_s`` is).
        lateral_from: ``"pairs"`` (left/right joints) or ``"travel"`` (no pair seen:
            from the direction of travel).
    """

    up: np.ndarray
    lateral: np.ndarray
    forward: np.ndarray
    heading: float
    heading_series: np.ndarray
    period_s: float | None
    phase: float | None
    lateral_from: str

    @property
    def axes(self) -> np.ndarray:
        """``(3, 3)`` rotation whose columns are forward, up, lateral: body (x forward,
        y up, z right) -> data axes."""
        return np.stack([self.forward, self.up, self.lateral], -1)


def body_frame(
    data, fps: float | None = None, *, up=None, period_s: float | None = None, pairs=None
) -> BodyFrame:
    """Up, lateral, forward, heading, period and phase of a 3D walker in one call.

    ``pairs``: the left/right pairs for the lateral direction; default the shoulders and
    hips (:data:`TORSO_PAIRS`), else, none of them seen, those and the limbs'
    (:data:`LIMB_PAIRS`: the ankle line's stride makes that lateral a few degrees less
    exact); with no pair seen, lateral = forward x up from the direction of travel.  The period is estimated (:func:`estimate_period`) unless given;
    without fps (and no Trajectory) period and phase are None.
    """
    if isinstance(data, Trajectory):
        fps = data.fps if fps is None else fps
    p = positions_array(data)
    _need_3d(p, "the body frame")
    u = up_vector(p, up)
    lat = None
    for group in (TORSO_PAIRS, LIMB_PAIRS) if pairs is None else (pairs,):
        try:
            lat = lateral_axis(p, u, pairs=group)
        except GaitfitError:
            continue
        source, series = "pairs", heading_series(p, u, pairs=group)
        break
    if lat is None:
        fwd = travel_direction(p, u)
        lat, source = np.cross(fwd, u), "travel"
        series = np.full(p.shape[0], float(_angle_about(fwd, u)))
    fwd = np.cross(u, lat)
    if period_s is None and fps is not None:
        period_s = estimate_period(p, fps)
    phase = None
    if period_s is not None:
        phase = gait_phase(data if isinstance(data, Trajectory) else p, period_s, fps=fps, up=u)
    return BodyFrame(
        up=u,
        lateral=lat,
        forward=fwd,
        heading=float(_angle_about(fwd, u)),
        heading_series=series,
        period_s=None if period_s is None else float(period_s),
        phase=phase,
        lateral_from=source,
    )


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
    # the ankle separation; where one ankle is never seen, the knees', else one ankle's
    # (or knee's) offset from the hips: each swings once per gait cycle
    rk, lk = JOINT_INDEX["r_knee"], JOINT_INDEX["l_knee"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: tested below
        hips = np.nanmean(p[:, [_RH, _LH]], axis=1)
        for a, b in ((_RA, _LA), (rk, lk)):
            sep = p[:, a] - p[:, b]
            # the component with the largest variance (the forward one)
            var = np.nanvar(sep, axis=0)
            if np.any(np.isfinite(var)):
                break
        else:
            for a in (_RA, _LA, rk, lk):
                sep = p[:, a] - hips
                var = np.nanvar(sep, axis=0)
                if np.any(np.isfinite(var)):
                    break
    if not np.any(np.isfinite(var)):
        raise GaitfitError(
            "cannot estimate the gait period: no ankle or knee is ever seen together with "
            "its partner or the hips; give the period (--period SECONDS)"
        )
    sig = _forward_separation(p, sep)
    if sig is None:
        sig = sep[:, int(np.nanargmax(var))]
    ok = np.isfinite(sig)
    x = np.where(ok, sig - np.nanmean(sig), 0.0)
    n = x.size
    lo, hi = int(max(2, math.floor(min_s * fps))), int(min(n - 2, math.ceil(max_s * fps)))
    if hi <= lo + 2 and n / fps >= 2 * min_s:
        raise GaitfitError(
            f"{fps:.3g} frames per second is too few to follow a gait cycle (a {max_s:g} s "
            f"cycle would span {max_s * fps:.1f} frames): check that the times are in seconds "
            "(not frame numbers or milliseconds) or give the right frame rate"
        )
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
