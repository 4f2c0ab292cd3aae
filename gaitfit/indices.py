"""Gait indices of the thesis, each citing its formula or table.

Conventions for trajectory inputs: ``positions`` ``(frames, 13, 3)`` in canonical joint
order (:data:`gaitfit.JOINTS`), any units; ``up`` is the vertical axis (an index 0/1/2, a
vector, or ``None`` = the coordinate axis nearest to ankles->head).  Angles follow
:mod:`gaitfit.model`: roll (x) > 0 right side up, yaw (y) > 0 right side forward, pitch
(z) > 0 top tipped forward.  NaN frames are ignored.
"""

from __future__ import annotations

import math

import numpy as np

from .core.bodyframe import estimate_period, up_vector
from .core.bodyframe import positions_array as _pos
from .core.rotations import rotation_matrix_np
from .core.trajectory import JOINT_INDEX, Trajectory
from .errors import GaitfitError

__all__ = [
    "cm_from_widths",
    "cm_from_trajectory",
    "excursion_to_rotation",
    "table1_excursions",
    "table2_from_table1",
    "shoulder_hip_ratio",
    "estimate_period",
    "rotation_series",
    "rotation_amplitudes",
    "torsion_ratio",
    "cutting_torsion_index",
    "up_vector",
]

_RS, _LS = JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]
_RH, _LH = JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]
_RA, _LA = JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"]
_HEAD = JOINT_INDEX["head"]


# ---- Formula (1) ----------------------------------------------------------------------
def cm_from_widths(shoulder_width, hip_width):
    """Center of moment, Formula (1): ``Cm = s / (s + h)`` (fraction of torso length
    measured from the shoulders)."""
    s = np.asarray(shoulder_width, float)
    h = np.asarray(hip_width, float)
    if np.any(s <= 0) or np.any(h <= 0):
        raise GaitfitError("shoulder and hip widths must be > 0")
    return s / (s + h)


def _closest_points(p1, d1, p2, d2):
    """Midpoint of the closest approach of lines p1 + a d1 and p2 + b d2 (batched)."""
    w = p1 - p2
    a = np.sum(d1 * d1, -1)
    b = np.sum(d1 * d2, -1)
    c = np.sum(d2 * d2, -1)
    d = np.sum(d1 * w, -1)
    e = np.sum(d2 * w, -1)
    den = a * c - b * b
    den = np.where(np.abs(den) < 1e-300, np.nan, den)
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    return 0.5 * ((p1 + s[..., None] * d1) + (p2 + t[..., None] * d2))


def cm_from_trajectory(data, *, per_frame: bool = False):
    """Center of moment from joint positions: the intersection of the diagonals right
    shoulder - left hip and left shoulder - right hip (Figure 3; Building the Basic
    Model), as a fraction of the shoulder-midpoint to hip-midpoint distance measured from
    the shoulders.  In 3D the diagonals are skew when shoulders and hips rotate differently;
    their closest approach is used.  Returns the mean over frames (or every frame).

    3D positions only: in a 2D view the two diagonals do not locate Cm (a side view sees
    the near and far shoulder almost on top of each other; Cutting's side-view walker gives
    1.33 and -0.33), so 2D input raises :class:`GaitfitError`.
    """
    p = _pos(data)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise GaitfitError(
            f"cm_from_trajectory needs 3D joint positions (frames, 13, 3), got shape "
            f"{tuple(p.shape)}; in a 2D view the diagonals do not locate Cm -- fit the "
            "walker (gaitfit analyze) or use cm_from_widths(shoulder_width, hip_width)"
        )
    rs, ls, rh, lh = p[:, _RS], p[:, _LS], p[:, _RH], p[:, _LH]
    x = _closest_points(rs, lh - rs, ls, rh - ls)
    ms, mh = 0.5 * (rs + ls), 0.5 * (rh + lh)
    axis = mh - ms
    frac = np.sum((x - ms) * axis, -1) / np.sum(axis * axis, -1)
    if per_frame:
        return frac
    frac = frac[np.isfinite(frac)]
    if frac.size == 0:
        raise GaitfitError("no frame has both shoulders and both hips; cannot locate Cm")
    return float(np.mean(frac))


# ---- Formula (2), Tables 1 and 2 --------------------------------------------------------
def excursion_to_rotation(t, s, d):
    """Formula (2): rotation (radians) that lowers a shoulder by its y-excursion ``d``.

    ``t``: distance from Cm to the shoulder midpoint; ``s``: half the shoulder width;
    ``alpha = asin(t / sqrt(t^2 + s^2)) - asin((t - d) / sqrt(t^2 + s^2))``.
    """
    t = np.asarray(t, float)
    s = np.asarray(s, float)
    d = np.asarray(d, float)
    H = np.sqrt(t**2 + s**2)
    arg = (t - d) / H
    if np.any(np.abs(arg) > 1) or np.any(H <= 0):
        raise GaitfitError("excursion larger than the torso geometry allows (|t - d| > H)")
    return np.arcsin(t / H) - np.arcsin(arg)


def table1_excursions(step: float = 1.2, torsion_ratio: float | str = "male") -> dict:
    """Table 1: shoulder and hip excursions (same units as ``step``).

    ``torsion_ratio`` ``"male"`` (x-excursions 4 % / 1 % of step) or ``"female"``
    (1 % / 4 %), or a number ``r`` splitting the 5 % total as ``r : 1``.  y-excursions are
    1/5 (shoulders) and 1/4 (hips) of the x-excursions.
    """
    if torsion_ratio == "male":
        xs, xh = 0.04, 0.01
    elif torsion_ratio == "female":
        xs, xh = 0.01, 0.04
    else:
        r = float(torsion_ratio)
        xs, xh = 0.05 * r / (1 + r), 0.05 / (1 + r)
    return {
        "shoulder": {"x": xs * step, "y": xs * step / 5.0},
        "hip": {"x": xh * step, "y": xh * step / 4.0},
    }


def table2_from_table1(sex: str = "male", *, torso: float = 10.0, half_width: float = 4.0):
    """Table 2's x- and y-axis rotations (degrees) from Table 1 through Formula (2).

    Torso 10 units, step 1.2 torso, half shoulder width 0.4 torso, Cm at mid-torso
    (``t = 5``).  x-axis: Formula (2) with the *y*-excursion (the thesis's reading);
    this reproduces 1.36, 0.43 (male) and 0.34, 1.69 (female) within 0.01 deg.  y-axis:
    the thesis does not say how; Formula (2) with the *x*-excursion in place of ``d``
    reproduces 6.44 and 1.69 within 0.003 deg (6.437 and 1.688).  Geometrically that
    treats the forward excursion as a drop of the point (t, s), which is how the printed
    numbers arise, not a derivation we endorse; the direct reading
    ``asin(x_excursion / s)`` gives 6.89 and 1.72 instead.
    """
    ex = table1_excursions(1.2 * torso, sex)
    t = torso / 2.0
    out = {}
    for part in ("shoulder", "hip"):
        out[part] = {
            "x": math.degrees(float(excursion_to_rotation(t, half_width, ex[part]["y"]))),
            "y": math.degrees(float(excursion_to_rotation(t, half_width, ex[part]["x"]))),
        }
    return out


def shoulder_hip_ratio(data) -> float:
    """Static shoulder size to hip size ratio: mean |RS - LS| / mean |RH - LH|."""
    p = _pos(data)
    s = np.linalg.norm(p[:, _RS] - p[:, _LS], axis=-1)
    h = np.linalg.norm(p[:, _RH] - p[:, _LH], axis=-1)
    s, h = s[np.isfinite(s)], h[np.isfinite(h)]
    if s.size == 0 or h.size == 0:
        raise GaitfitError("need both shoulders and both hips in some frame")
    return float(np.mean(s) / np.mean(h))


def rotation_series(data, *, up=None) -> dict:
    """Per-frame anatomical angles (degrees) of the shoulders and hips.

    Returns ``{"shoulder": (frames, 3), "hip": (frames, 3), "cm": (frames,)}`` with columns
    (roll x, yaw y, pitch z).  Yaw is absolute (it includes the walking heading, measured
    from the mean lateral direction); roll is the elevation of the right-minus-left line;
    pitch is found per frame by solving the model's torso geometry (both torso circles
    centred on Cm, which divides the torso in the ratio s : h, Formula 1) for the two
    pitch angles and the torso length, given the measured yaws and rolls.
    """
    p = _pos(data)
    if p.shape[2] != 3:
        raise GaitfitError("rotation amplitudes need 3D trajectories")
    u = up_vector(p, up)
    rs, ls, rh, lh = p[:, _RS], p[:, _LS], p[:, _RH], p[:, _LH]
    vs, vh = rs - ls, rh - lh
    ns = np.linalg.norm(vs, axis=-1, keepdims=True)
    nh = np.linalg.norm(vh, axis=-1, keepdims=True)
    lat = np.nanmean(vs / ns + vh / nh, axis=0)
    if not np.all(np.isfinite(lat)):
        raise GaitfitError("need both shoulders and both hips in some frame")
    r0 = lat - (lat @ u) * u
    r0 = r0 / np.linalg.norm(r0)
    f0 = np.cross(u, r0)

    def yaw_roll(v, n):
        return np.arctan2(v @ f0, v @ r0), np.arcsin(np.clip((v @ u) / n[:, 0], -1, 1))

    ys, rls = yaw_roll(vs, ns)
    yh, rlh = yaw_roll(vh, nh)
    ys, yh = np.unwrap(np.nan_to_num(ys)), np.unwrap(np.nan_to_num(yh))
    c = ns[:, 0] / (ns[:, 0] + nh[:, 0])
    d = 0.5 * (rs + ls) - 0.5 * (rh + lh)
    D = np.stack([d @ f0, d @ u, d @ r0], -1)
    ok = np.all(np.isfinite(D), -1) & np.isfinite(c)
    ps = np.zeros(len(D))
    ph = np.zeros(len(D))
    T = np.where(ok, np.linalg.norm(np.nan_to_num(D), axis=-1), 1.0)
    cc = np.where(ok, c, 0.5)
    DD = np.where(ok[:, None], D, 0.0)
    ey = np.array([0.0, 1.0, 0.0])
    eps = 1e-7
    T0 = T.copy()
    step = np.zeros((len(D), 3))
    for _ in range(30):
        us = rotation_matrix_np(np.nan_to_num(rls), ys, ps) @ ey
        uh = rotation_matrix_np(np.nan_to_num(rlh), yh, ph) @ ey
        dus = (rotation_matrix_np(np.nan_to_num(rls), ys, ps + eps) @ ey - us) / eps
        duh = (rotation_matrix_np(np.nan_to_num(rlh), yh, ph + eps) @ ey - uh) / eps
        g = cc[:, None] * us + (1 - cc[:, None]) * uh
        f = T[:, None] * g - DD
        J = np.stack([T[:, None] * cc[:, None] * dus, T[:, None] * (1 - cc[:, None]) * duh, g], -1)
        # guarded Gauss-Newton: singular frames stop, steps capped at 0.2 rad / 20 % of T
        sing = ~(np.abs(np.linalg.det(J)) > 1e-12 * np.maximum(T0, 1e-300) ** 2)
        J[sing] = np.eye(3)
        step = np.linalg.solve(J, -f[..., None])[..., 0]
        step[sing] = 0.0
        step[:, :2] = np.clip(step[:, :2], -0.2, 0.2)
        step[:, 2] = np.clip(step[:, 2], -0.2 * T0, 0.2 * T0)
        ps, ph, T = ps + step[:, 0], ph + step[:, 1], T + step[:, 2]
        if np.max(np.abs(step)) < 1e-13:
            break
    # frames whose inversion did not converge, or converged to an implausible torso
    # (pitch beyond 60 deg, or a torso length off by half), are left out (NaN)
    ps, ph = np.angle(np.exp(1j * ps)), np.angle(np.exp(1j * ph))
    res = np.linalg.norm(f, axis=-1)
    conv = ~sing & (np.max(np.abs(step), -1) < 1e-6) & (res < 0.02 * T0)
    conv &= (np.abs(ps) < np.radians(60)) & (np.abs(ph) < np.radians(60))
    conv &= (T > 0.5 * T0) & (T < 1.5 * T0)
    nan = np.where(ok & conv, 1.0, np.nan)
    sh = np.degrees(np.stack([rls, ys, ps * nan], -1))
    hp = np.degrees(np.stack([rlh, yh, ph * nan], -1))
    sh[~np.isfinite(ns[:, 0])] = np.nan
    hp[~np.isfinite(nh[:, 0])] = np.nan
    return {"shoulder": sh, "hip": hp, "cm": c * nan, "torso_length": T * nan}


def _harmonic_fit(t, y, omega, n_harm: int, trend_deg: int):
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    if t.size < 2 * n_harm + trend_deg + 2:
        raise GaitfitError("too few valid frames to measure rotation amplitudes")
    tt = (t - t.mean()) / max(np.ptp(t), 1e-12)
    cols = [tt**k for k in range(trend_deg + 1)]
    for k in range(1, n_harm + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    A = np.stack(cols, -1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    amps = [
        float(np.hypot(coef[trend_deg + 2 * k - 1], coef[trend_deg + 2 * k]))
        for k in range(1, n_harm + 1)
    ]
    return amps, float(np.mean(y))


def rotation_amplitudes(
    data, *, period_s: float | None = None, fps: float | None = None, up=None, trend_deg=None
) -> dict:
    """Shoulder and hip rotation amplitudes (degrees) about x, y, z (Table 2's quantities).

    x (roll) and y (yaw): amplitude of the gait-frequency harmonic (a slowly turning
    heading is absorbed by a polynomial trend of degree ``trend_deg``, default 0 for up to
    two cycles and up to 3 for longer recordings).  z (pitch): the mean lean of the
    shoulders and the mean tilt of the hips (both constant in :mod:`gaitfit.model.walker`,
    after Cutting's ``calc_lean``).  Returns ``{"shoulder": (x, y, z), "hip": (x, y, z), "period_s": T}``.
    """
    if isinstance(data, Trajectory):
        times = np.asarray(data.times)
        fps = data.fps if fps is None else fps
        p = _pos(data)
    else:
        p = _pos(data)
        if fps is None:
            raise GaitfitError("rotation_amplitudes on a bare array needs fps")
        times = np.arange(p.shape[0]) / fps
    if period_s is None:
        period_s = estimate_period(p, fps)
    ser = rotation_series(p, up=up)
    omega = 2 * np.pi / period_s
    n_cycles = np.ptp(times) / period_s
    if trend_deg is None:
        trend_deg = 0 if n_cycles <= 2.05 else int(min(3, n_cycles // 2))
    out = {}
    for part in ("shoulder", "hip"):
        a = ser[part]
        roll = _harmonic_fit(times, a[:, 0], omega, 2, trend_deg)[0][0]
        yaw = _harmonic_fit(times, a[:, 1], omega, 2, trend_deg)[0][0]
        try:
            harms, mean = _harmonic_fit(times, a[:, 2], omega, 2, trend_deg)
            z = mean
        except GaitfitError:
            # the per-frame pitch inversion failed on too many frames (e.g. a Kinect
            # skeleton): the pitch is not measurable, roll and yaw still are
            z = float("nan")
        out[part] = (roll, yaw, z)
    out["period_s"] = float(period_s)
    return out


def torsion_ratio(data, **kwargs) -> float:
    """Revised torsion index (b): shoulder y-rotation / hip y-rotation (Summary)."""
    amp = rotation_amplitudes(data, **kwargs)
    if amp["hip"][1] <= 0:
        raise GaitfitError("hip yaw is zero: the torsion ratio is undefined")
    return amp["shoulder"][1] / amp["hip"][1]


def cutting_torsion_index(data, *, up=None, forward=None, frames=None) -> float:
    """Cutting's torsion index (a), degrees: angle A minus angle B ("The Torsion Index").

    From a side view (3D data are projected onto the sagittal plane spanned by ``forward``
    and up; 2D data are taken as a side view, image y down allowed): angle A is the angle
    between RS->RH and RH->RA at right-foot-forward double support, angle B the angle
    between RS->RH and RH->LA at left-foot-forward double support.  Double supports are the
    frames of extreme forward ankle separation (or ``frames=(iA, iB)``).  The angles are
    signed, positive when the lower segment points forward of the torso line.
    """
    p = _pos(data)
    if p.shape[2] == 3:
        u = up_vector(p, up)
        if forward is None:
            v = np.nanmean(np.diff(0.5 * (p[:, _RH] + p[:, _LH]), axis=0), axis=0)
            v = v - (v @ u) * u
            if not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-12:
                raise GaitfitError("cannot find the walking direction; pass forward=")
            forward = v / np.linalg.norm(v)
        f = np.asarray(forward, float)
        f = f - (f @ u) * u
        f = f / np.linalg.norm(f)
        q = np.stack([p @ f, p @ u], -1)
    else:
        q = p.copy()
        # orient: up = head above ankles, forward = direction of travel
        if np.nanmean(q[:, _HEAD, 1] - q[:, _RA, 1]) < 0:
            q[..., 1] *= -1
        if np.nanmean(np.diff(q[:, _RH, 0])) < 0:
            q[..., 0] *= -1
    if frames is None:
        sep = q[:, _RA, 0] - q[:, _LA, 0]
        if not np.any(np.isfinite(sep)):
            raise GaitfitError("both ankles are needed for Cutting's torsion index")
        iA, iB = int(np.nanargmax(sep)), int(np.nanargmin(sep))
    else:
        iA, iB = frames

    def ang(i, ankle):
        a = q[i, _RH] - q[i, _RS]
        b = q[i, ankle] - q[i, _RH]
        return math.degrees(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)) * -1.0

    return ang(iA, _RA) - ang(iB, _LA)
