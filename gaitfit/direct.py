"""The direct, model-free estimator of the gait indices from 3D joint trajectories.

DESIGN.md's index definitions read straight off the joints, without fitting the walker:
the rotation amplitude of the shoulders (hips) about an axis is the first-harmonic
amplitude, at the gait frequency, of the shoulder (hip) line's angle about that axis in
the body frame, the heading removed (Table 2's quantities).  A cross-check of the fit
for 3D input (the result JSON's ``direct``).

Frame (per frame ``t``; positions ``(frames, 13, 3)`` in canonical order, any units):

- ``up``: the given axis, else the mean ankle->head direction with its component along
  the main direction of travel (first principal axis of the pelvis path) removed: the
  travel of a walker on level ground is horizontal, so a forward lean of the body does
  not tilt ``up``; any lab frame (z-up, y-up, tilted).
- heading ``f(t)``: the local walking direction, the time derivative of a smooth fit to
  the horizontal path of the hip midpoint (shoulder midpoint without hips): a Legendre
  polynomial in time (degree 3 up to 4 cycles, one more per further 2 cycles, at most 8)
  plus harmonics 1-4 of the gait frequency, which absorb the pelvis's sway and surge;
  the heading is the derivative of the polynomial part only, so gentle turns are
  followed and the gait-periodic sway is not.  A walker who does not travel (treadmill,
  less than one torso length) gets the constant heading perpendicular to the mean
  shoulder and hip lines, with a warning.
- lateral ``r(t) = f(t) x up`` (the walker's right).

Angles (degrees; signs as :mod:`gaitfit.model`) of the line ``v`` = right minus left joint:

- yaw (y), > 0 right side forward: ``atan2(v . f, v . r)``;
- roll (x), > 0 right side up: the elevation ``asin(v . up / |v|)``;
- pitch (z): not measured (null).  The thesis's shoulder lean is constant (Cutting's
  ``calc_lean``, docs/conventions.md) and so is its hip tilt; a constant tilt of either
  torso circle cannot be told apart from the whole trunk's lean without the model.  The
  series ``torso_tilt`` (the sagittal tilt of the torso line, shoulder midpoint minus hip
  midpoint, > 0 top forward) is still returned by :func:`direct_series`.

Each angle series is fitted by least squares with a polynomial trend in time (degree
``min(3, cycles // 2)``) and harmonics 1-2 of the gait frequency; the amplitude is
``hypot(a_1, b_1)``.  The period is ``period_s`` or
:func:`gaitfit.core.bodyframe.estimate_period` refined by :func:`refine_period` on the
forward ankle separation.  Cm is ``s / (s + h)`` from the mean
joint-centre widths (Formula 1), the torsion ratio shoulder yaw / hip yaw (revised
torsion index (b)), the shoulder/hip ratio ``s / h``.

Standard errors: a block bootstrap resampling whole gait cycles (with replacement; each
resample is the same regressions weighted by how often each cycle was drawn; a last
partial cycle belongs to the cycle before), the bootstrap SD times ``sqrt(n / (n - 1))``
for ``n`` cycles.  Fewer than two cycles: no stderr; fewer than four: a warning that the
stderrs are rough (a bootstrap over 2-3 blocks is itself very uncertain).  The heading
is held fixed.  An estimated period's stderr comes from the same resamples (each one's
minimum of the :func:`refine_period` cost, by a parabola about the estimate); a given
period has none.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .core.bodyframe import body_axis, estimate_period, positions_array
from .core.trajectory import JOINT_INDEX, Trajectory
from .errors import GaitfitError
from .indices import cutting_torsion_index

__all__ = [
    "direct_indices",
    "direct_series",
    "harmonic_amplitude",
    "hip_points_unreliable",
    "local_heading",
    "trend_degree",
    "refine_period",
    "walking_up",
]

_RS, _LS = JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]
_RH, _LH = JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]
_RA, _LA = JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"]


def _nanmean(x, axis=None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(x, axis=axis)


def _entry(value, stderr=None) -> dict:
    if value is None or not np.isfinite(value):
        return {"value": None, "stderr": None}
    ok = stderr is not None and np.isfinite(stderr)
    return {"value": float(value), "stderr": float(stderr) if ok else None}


def walking_up(data, up=None) -> np.ndarray:
    """Unit up vector (3,): ``up`` (axis index or vector), else the mean ankle->head
    direction without its component along the mean travel of the hip (or shoulder)
    midpoint."""
    p = positions_array(data)
    if p.shape[2] != 3:
        raise GaitfitError("the direct estimator needs 3D trajectories")
    if up is not None:
        if np.ndim(up) == 0:
            v = np.zeros(3)
            v[int(up)] = 1.0
            return v
        v = np.asarray(up, float)
        n = np.linalg.norm(v)
        if v.shape != (3,) or not n > 0:
            raise GaitfitError(f"up={up!r} must be an axis index or a non-zero 3-vector")
        return v / n
    b = body_axis(p)
    b = b / np.linalg.norm(b)
    mid = _pelvis(p)
    mid = mid[np.all(np.isfinite(mid), -1)]
    if mid.shape[0] >= 8:
        c = mid - mid.mean(0)
        _, sv, vt = np.linalg.svd(c, full_matrices=False)
        if np.ptp(c @ vt[0]) > _torso_length(p):  # the walker travels: remove the lean
            t = vt[0]
            b = b - (b @ t) * t
            b = b / np.linalg.norm(b)
    return b


def _pelvis(p) -> np.ndarray:
    hip = 0.5 * (p[:, _RH] + p[:, _LH])
    sh = 0.5 * (p[:, _RS] + p[:, _LS])
    return hip if np.isfinite(hip).all(-1).sum() >= 8 else sh


def _torso_length(p) -> float:
    tl = np.linalg.norm(0.5 * (p[:, _RS] + p[:, _LS]) - 0.5 * (p[:, _RH] + p[:, _LH]), axis=-1)
    tl = tl[np.isfinite(tl)]
    if tl.size:
        return float(np.median(tl))
    span = np.nanmax(np.nanmax(p, axis=(0, 1)) - np.nanmin(p, axis=(0, 1)))
    return float(span) / 4.0


def _legendre(t, t0, t1, deg, *, derivative=True):
    """Legendre basis of degree ``deg`` on ``[t0, t1]`` and its time derivative (``None``
    unless ``derivative``)."""
    x = 2.0 * (t - t0) / max(t1 - t0, 1e-12) - 1.0
    V = np.polynomial.legendre.legvander(x, deg)
    if not derivative:
        return V, None
    dV = np.zeros_like(V)
    for k in range(1, deg + 1):
        c = np.zeros(deg + 1)
        c[k] = 1.0
        dV[:, k] = np.polynomial.legendre.legval(x, np.polynomial.legendre.legder(c))
    return V, dV * (2.0 / max(t1 - t0, 1e-12))


def _harmonics(t, omega, ks):
    return np.concatenate(
        [np.stack([np.cos(k * omega * t), np.sin(k * omega * t)], -1) for k in ks], -1
    )


def trend_degree(n_cycles: float) -> int:
    """Degree of the polynomial trend in the angle regressions: ``min(3, cycles // 2)``."""
    return int(min(3, n_cycles // 2))


def local_heading(data, times, period_s: float, up) -> tuple[np.ndarray, str | None]:
    """Unit heading ``(frames, 3)`` (horizontal) from the pelvis path, and a warning or
    ``None``; see the module docstring."""
    p = positions_array(data)
    u = np.asarray(up, float)
    t = np.asarray(times, float)
    mid = _pelvis(p)
    ok = np.all(np.isfinite(mid), -1)
    # horizontal basis
    a = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = a - (a @ u) * u
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    n_cycles = np.ptp(t) / period_s if t.size else 0.0
    hor = mid[ok] - ((mid[ok] - mid[ok][0]) @ u)[:, None] * u
    extent = float(np.max(np.linalg.norm(hor - hor[0], axis=-1))) if ok.sum() >= 2 else 0.0
    if ok.sum() < 8 or extent < _torso_length(p):
        lat = _nanmean(
            np.stack([p[:, _RS] - p[:, _LS], p[:, _RH] - p[:, _LH]]).reshape(-1, 3), axis=0
        )
        lat = lat - (lat @ u) * u
        if not np.all(np.isfinite(lat)) or np.linalg.norm(lat) == 0:
            raise GaitfitError(
                "cannot find the walking direction: the pelvis path and the shoulder/hip "
                "lines are missing"
            )
        f = np.cross(u, lat / np.linalg.norm(lat))
        msg = (
            "the walker travels less than one torso length (treadmill?): heading taken as "
            "the constant direction perpendicular to the mean shoulder and hip lines"
        )
        return np.broadcast_to(f, (t.size, 3)).copy(), msg
    deg = 3 if n_cycles <= 4 else int(min(8, 3 + math.ceil((n_cycles - 4) / 2)))
    V, dV = _legendre(t, t.min(), t.max(), deg)
    H = _harmonics(t, 2 * np.pi / period_s, range(1, 5))
    A = np.concatenate([V, H], -1)
    xy = np.stack([mid @ e1, mid @ e2], -1)
    coef, *_ = np.linalg.lstsq(A[ok], xy[ok], rcond=None)
    vel = dV @ coef[: deg + 1]
    f = vel[:, :1] * e1 + vel[:, 1:] * e2
    f = f / np.linalg.norm(f, axis=-1, keepdims=True)
    return f, None


def direct_series(data, *, times=None, period_s: float | None = None, up=None) -> dict:
    """Per-frame angles (degrees) in the local body frame.

    Returns ``{"shoulder": (frames, 3), "hip": (frames, 3)`` (roll x, yaw y, pitch z;
    hip pitch NaN), ``"torso_tilt"``: (frames,) the torso line's sagittal tilt,
    ``"ankle_separation"``: (frames,) right minus left ankle along the heading,
    ``"heading"``, ``"up"``, ``"period_s"``, ``"times"``, ``"warnings"``}.
    """
    if isinstance(data, Trajectory):
        if data.dim != 3:
            raise GaitfitError("the direct estimator needs 3D trajectories")
        times = np.asarray(data.times) if times is None else times
        fps = data.fps
    else:
        fps = None
    p = positions_array(data)
    if p.shape[2] != 3:
        raise GaitfitError("the direct estimator needs 3D trajectories")
    if times is None:
        raise GaitfitError("direct_series on a bare array needs times=")
    times = np.asarray(times, float)
    u = walking_up(p, up)
    if period_s is None:
        fps = fps if fps is not None else 1.0 / float(np.median(np.diff(times)))
        period_s = estimate_period(p, fps)
        f, _ = local_heading(p, times, float(period_s), u)
        sep = np.sum((p[:, _RA] - p[:, _LA]) * f, -1)
        period_s = refine_period(times, sep, float(period_s))
    f, msg = local_heading(p, times, float(period_s), u)
    r = np.cross(f, u)
    out = {"warnings": [msg] if msg else []}
    out["ankle_separation"] = np.sum((p[:, _RA] - p[:, _LA]) * f, -1)
    for part, (a, b) in (("shoulder", (_RS, _LS)), ("hip", (_RH, _LH))):
        v = p[:, a] - p[:, b]
        n = np.linalg.norm(v, axis=-1)
        yaw = np.arctan2(np.sum(v * f, -1), np.sum(v * r, -1))
        ok = np.isfinite(yaw)
        if ok.any():
            yaw[ok] = np.unwrap(yaw[ok])
        with np.errstate(invalid="ignore"):
            roll = np.arcsin(np.clip((v @ u) / n, -1, 1))
        out[part] = np.degrees(np.stack([roll, yaw, np.full_like(roll, np.nan)], -1))
    d = 0.5 * (p[:, _RS] + p[:, _LS]) - 0.5 * (p[:, _RH] + p[:, _LH])
    tilt = np.degrees(np.arctan2(np.sum(d * f, -1), d @ u))
    out["torso_tilt"] = tilt
    out.update(heading=f, up=u, period_s=float(period_s), times=times)
    return out


def _period_cost(t, y, T, w, n_harm=4):
    """Weighted residual sum of squares of a cubic trend + ``n_harm`` harmonics of 1/T."""
    V, _ = _legendre(t, t.min(), t.max(), 3, derivative=False)
    A = np.concatenate([V, _harmonics(t, 2 * np.pi / T, range(1, n_harm + 1))], -1)
    sw = np.sqrt(w)
    coef, *_ = np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)
    return float(np.sum(w * (A @ coef - y) ** 2))


def refine_period(times, signal, period_s: float, *, n_harm: int = 4) -> float:
    """Refine a gait period (s) by least squares: the period in ``period_s x [0.9, 1.1]``
    that minimises the residual of a cubic trend plus ``n_harm`` harmonics fitted to the
    periodic ``signal`` (the forward ankle separation), by golden-section search to
    1e-6 relative.  Returns ``period_s`` unchanged when the signal has too few frames or
    the best period of a 41-point scan lies on the window's edge (no minimum inside)."""
    t = np.asarray(times, float)
    y = np.asarray(signal, float)
    ok = np.isfinite(y)
    if ok.sum() < 4 + 2 * n_harm + 8:
        return float(period_s)
    t, y = t[ok], y[ok]
    w = np.ones_like(t)

    def cost(T):
        return _period_cost(t, y, T, w, n_harm)

    g = (math.sqrt(5) - 1) / 2
    a, b = 0.9 * period_s, 1.1 * period_s
    # coarse scan first (the cost has side minima at other harmonics' alignments)
    grid = np.linspace(a, b, 41)
    k = int(np.argmin([cost(T) for T in grid]))
    if k in (0, len(grid) - 1):  # no minimum inside the window: keep the estimate
        return float(period_s)
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = cost(c), cost(d)
    while b - a > 1e-6 * period_s:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = cost(d)
    return float(0.5 * (a + b))


def _design(t, omega, trend_deg):
    V, _ = _legendre(t, t.min(), t.max(), trend_deg, derivative=False)
    return np.concatenate([V, _harmonics(t, omega, (1, 2))], -1)


def harmonic_amplitude(times, y, period_s: float, *, trend_deg: int = 0, weights=None) -> dict:
    """Least-squares fit of ``y(t)`` = Legendre trend of degree ``trend_deg`` + harmonics
    1, 2 of ``1 / period_s`` -> ``{"amp1", "amp2", "phase1" (rad, of cos), "mean"}``.
    ``weights`` (frames,) >= 0 weight the frames (the cycle bootstrap); NaN frames are
    left out."""
    t = np.asarray(times, float)
    y = np.asarray(y, float)
    w = np.ones_like(t) if weights is None else np.asarray(weights, float)
    ok = np.isfinite(y) & (w > 0)
    if ok.sum() < trend_deg + 6:
        raise GaitfitError("too few valid frames to measure a rotation amplitude")
    A = _design(t, 2 * np.pi / period_s, trend_deg)
    sw = np.sqrt(w[ok])
    coef, *_ = np.linalg.lstsq(A[ok] * sw[:, None], y[ok] * sw, rcond=None)
    k = trend_deg + 1
    return {
        "amp1": float(np.hypot(coef[k], coef[k + 1])),
        "amp2": float(np.hypot(coef[k + 2], coef[k + 3])),
        "phase1": float(np.arctan2(coef[k + 1], coef[k])),
        "mean": float(np.average(y[ok], weights=w[ok])),
    }


def hip_points_unreliable(data) -> str | None:
    """A warning when the hip points are not hip joint centres, else ``None``.

    The rule of the fit (:mod:`gaitfit.fitting`): hip joint centres are rigid points about
    0.35-0.4 torso lengths apart; points closer than 0.3 torso lengths (median) whose
    distance also varies by more than 10 % (SD / median) from frame to frame are not (the
    Kinect v1 skeleton's hips are 7-13 cm apart and jitter by 2-3 cm), and every hip-based
    index would rest on noise.  The torso length is the median shoulder-midpoint to
    hip-midpoint distance.
    """
    p = positions_array(data)
    d = np.linalg.norm(p[:, _RH] - p[:, _LH], axis=-1)
    d = d[np.isfinite(d)]
    L0 = _torso_length(p)
    if d.size < 8 or not L0 > 0:
        return None
    med = float(np.median(d))
    cv = float(np.std(d)) / med if med > 0 else np.inf
    if med / L0 < 0.3 and cv > 0.1:
        return (
            f"hip points only {med / L0:.2f} torso lengths apart with {100 * cv:.0f} % "
            "frame-to-frame variation in their distance: not hip joint centres (e.g. a "
            "Kinect skeleton); direct hip rotations, Cm, shoulder/hip ratio and torsion ratio "
            "withheld (null)"
        )
    return None


def _cycle_blocks(times, period_s) -> np.ndarray:
    """Cycle index of every frame: whole cycles from the first frame; the last partial
    cycle joins the one before (so every block spans at least one cycle)."""
    t = np.asarray(times, float)
    idx = np.floor((t - t[0]) / period_s + 1e-9).astype(int)
    n_whole = max(int(np.floor((t[-1] - t[0]) / period_s + 1e-9)), 1)
    return np.minimum(idx, n_whole - 1)


def _estimates(ser, times, period_s, trend_deg, widths, w):
    """Every index for one set of frame weights ``w``."""
    est = {}
    for part in ("shoulder", "hip"):
        a = ser[part]
        est[f"{part}_x"] = harmonic_amplitude(
            times, a[:, 0], period_s, trend_deg=trend_deg, weights=w
        )["amp1"]
        yaw = harmonic_amplitude(times, a[:, 1], period_s, trend_deg=trend_deg, weights=w)
        est[f"{part}_y"] = yaw["amp1"]
        est[f"{part}_phase"] = yaw["phase1"]
    d = math.degrees(est["shoulder_phase"] - est["hip_phase"])
    est["yaw_phase"] = (d + 180.0) % 360.0 - 180.0  # (-180, 180]
    if est["yaw_phase"] == -180.0:
        est["yaw_phase"] = 180.0
    s, h = widths
    ok_s, ok_h = np.isfinite(s) & (w > 0), np.isfinite(h) & (w > 0)
    sw = np.average(s[ok_s], weights=w[ok_s]) if ok_s.any() else np.nan
    hw = np.average(h[ok_h], weights=w[ok_h]) if ok_h.any() else np.nan
    est["cm"] = sw / (sw + hw)
    est["shr"] = sw / hw
    est["torsion"] = est["shoulder_y"] / est["hip_y"] if est["hip_y"] > 0 else np.nan
    return est


def _wlstsq_many(A, Y, W):
    """Weighted least squares ``Y ~ A`` for every row of frame weights ``W`` (B, T) at
    once (frames of weight 0 drop out): coefficients (B, k, m) and weighted residual sums
    of squares (B, m).  ``A``: (T, k), or (B, T, k) for one design per row; ``Y``: (T, m).
    By the normal equations (the designs here are well conditioned: Legendre and
    harmonic columns), with the SVD solution of ``numpy.linalg.lstsq`` where they are
    singular; a loop of ``lstsq`` over the rows agrees to ~1e-13 relative."""
    A3 = A if A.ndim == 3 else A[None]
    AWt = np.swapaxes(A3 * W[..., None], 1, 2)  # (B, k, T)
    try:
        coef = np.linalg.solve(AWt @ A3, AWt @ Y)
        ok = bool(np.isfinite(coef).all())
    except np.linalg.LinAlgError:
        ok = False
    if not ok:  # rank-deficient resample: the minimum-norm solution, as lstsq
        sw = np.sqrt(W)[..., None]
        U, sv, Vt = np.linalg.svd(sw * A3, full_matrices=False)
        m = np.count_nonzero(W > 0, axis=1)
        cut = np.finfo(float).eps * np.maximum(m, A3.shape[-1])[:, None] * sv[:, :1]
        inv = np.divide(1.0, sv, out=np.zeros_like(sv), where=sv > cut)
        coef = np.swapaxes(Vt, 1, 2) @ (inv[..., None] * (np.swapaxes(U, 1, 2) @ (sw * Y)))
    rss = np.einsum("bt,btm->bm", W, (A3 @ coef - Y) ** 2)
    return coef, rss


def _boot_estimates(ser, times, period_s, trend_deg, widths, W) -> dict:
    """:func:`_estimates` for all rows of frame weights ``W`` (B, T) at once: arrays
    (B,), NaN in every key of a resample with too few valid frames for a regression
    (where :func:`harmonic_amplitude` raises)."""
    A = _design(times, 2 * np.pi / period_s, trend_deg)
    k = trend_deg + 1
    bad = np.zeros(W.shape[0], bool)
    series = {f"{part}_{ax}": ser[part][:, i] for part in ("shoulder", "hip")
              for i, ax in ((0, "x"), (1, "y"))}  # fmt: skip
    groups: dict[bytes, list[str]] = {}
    for name, y in series.items():  # series seen on the same frames share one solve
        groups.setdefault(np.isfinite(y).tobytes(), []).append(name)
    est = {}
    for names in groups.values():
        ok = np.isfinite(series[names[0]])
        Wk = np.where(ok, W, 0.0)
        bad |= np.count_nonzero(Wk > 0, axis=1) < trend_deg + 6
        Y = np.stack([np.where(ok, series[n], 0.0) for n in names], -1)
        coef, _ = _wlstsq_many(A, Y, Wk)
        for j, name in enumerate(names):
            est[name] = np.hypot(coef[:, k, j], coef[:, k + 1, j])
            if name.endswith("_y"):
                est[name[:-2] + "_phase"] = np.arctan2(coef[:, k + 1, j], coef[:, k, j])
    d = np.degrees(est["shoulder_phase"] - est["hip_phase"])
    d = (d + 180.0) % 360.0 - 180.0
    est["yaw_phase"] = np.where(d == -180.0, 180.0, d)
    means = []
    for x in widths:
        Wx = np.where(np.isfinite(x), W, 0.0)
        tot = Wx.sum(1)
        with np.errstate(invalid="ignore", divide="ignore"):
            means.append(np.where(tot > 0, (Wx * np.nan_to_num(x)).sum(1) / tot, np.nan))
    sw, hw = means
    with np.errstate(invalid="ignore", divide="ignore"):
        est["cm"] = sw / (sw + hw)
        est["shr"] = sw / hw
        hy = est["hip_y"]
        est["torsion"] = np.where(hy > 0, est["shoulder_y"] / np.where(hy > 0, hy, 1.0), np.nan)
    return {key: np.where(bad, np.nan, v) for key, v in est.items()}


def _boot_period_steps(t, y, T, W, rel=0.004, n_harm=4) -> np.ndarray:
    """Each resample's period (rows of frame weights ``W``, (B, T)): the minimum of the
    weighted :func:`refine_period` cost near ``T``, by one parabola through ``T (1 - rel),
    T, T (1 + rel)``; NaN when the parabola opens downwards, the step leaves
    ``T (1 +/- 5 rel)`` or fewer than 20 frames are weighted."""
    ok = np.isfinite(y)[None] & (W > 0)
    n = ok.sum(1)
    tt = np.broadcast_to(t, W.shape)
    t0 = np.where(ok, tt, np.inf).min(1, keepdims=True)
    t1 = np.where(ok, tt, -np.inf).max(1, keepdims=True)
    x = 2.0 * (tt - t0) / np.maximum(t1 - t0, 1e-12) - 1.0  # each resample's own domain
    x = np.where(np.isfinite(x), x, 0.0)
    V = np.polynomial.legendre.legvander(x, 3)
    Wk, yk = np.where(ok, W, 0.0), np.where(np.isfinite(y), y, 0.0)
    h = rel * T
    costs = []
    for j in (-1, 0, 1):
        H = _harmonics(t, 2 * np.pi / (T + j * h), range(1, n_harm + 1))
        A = np.concatenate([V, np.broadcast_to(H, V.shape[:2] + H.shape[1:])], -1)
        costs.append(_wlstsq_many(A, yk[:, None], Wk)[1][:, 0])
    cm, c0, cp = costs
    den = cm - 2 * c0 + cp
    with np.errstate(invalid="ignore", divide="ignore"):
        step = 0.5 * h * (cm - cp) / den
    good = (n >= 20) & (den > 0) & (np.abs(step) <= 5 * h)
    return np.where(good, T + step, np.nan)


def direct_indices(
    traj: Trajectory, *, period_s: float | None = None, up=None, n_boot: int = 200, seed: int = 0
) -> dict:
    """Model-free gait indices of a 3D trajectory, each ``{"value", "stderr"}``.

    Keys as the result JSON (DESIGN.md): ``cm``, ``torsion_ratio``,
    ``shoulder_hip_ratio``, ``period_s``, ``cutting_torsion_deg`` (stderr null),
    ``shoulder_rotation_deg`` / ``hip_rotation_deg`` ``{"x", "y", "z"}``; plus
    ``yaw_phase_deg`` (the shoulder yaw's phase minus the hip yaw's, (-180, 180]; 180 =
    counter-rotation), ``cm_widths`` (:func:`gaitfit.results.cm_widths`), ``method``
    ``"direct"``, ``frames``, ``cycles``, ``units`` and ``warnings``.  Values null where
    the data cannot give them (a joint never seen, hip points that are not joint centres:
    :func:`hip_points_unreliable`; hip pitch always).
    See the module docstring for the definitions and the cycle bootstrap (``n_boot``
    resamples, ``seed``).
    """
    from .results import cm_widths

    if not isinstance(traj, Trajectory):
        raise GaitfitError("direct_indices needs a Trajectory (gaitfit.io.read_trajectory)")
    if traj.dim != 3:
        raise GaitfitError("the direct estimator needs 3D trajectories; this one is 2D")
    if not (isinstance(n_boot, (int, np.integer)) and n_boot >= 0):
        raise GaitfitError(f"n_boot={n_boot!r} must be a whole number >= 0")
    p = positions_array(traj)
    times = np.asarray(traj.times, float)
    given = period_s is not None
    if given and not (np.isfinite(period_s) and period_s > 0):
        raise GaitfitError(f"period_s={period_s!r} must be a positive number of seconds")
    ser = direct_series(traj, period_s=period_s, up=up)
    T = ser["period_s"]
    warn = list(ser["warnings"])
    n_cycles = float(np.ptp(times) / T)
    if n_cycles < 1.0:
        raise GaitfitError(
            f"recording covers {n_cycles:.2f} gait cycles; the direct estimator needs at "
            "least one whole cycle"
        )
    trend_deg = trend_degree(n_cycles)
    widths = (
        np.linalg.norm(p[:, _RS] - p[:, _LS], axis=-1),
        np.linalg.norm(p[:, _RH] - p[:, _LH], axis=-1),
    )
    seen = {
        "shoulder": bool(np.isfinite(ser["shoulder"][:, 1]).sum() >= trend_deg + 6),
        "hip": bool(np.isfinite(ser["hip"][:, 1]).sum() >= trend_deg + 6),
    }
    for part, ok in seen.items():
        if not ok:
            warn.append(f"both {part}s are (almost) never seen: {part} indices withheld (null)")
            ser[part] = np.where(np.isfinite(ser[part]), ser[part], 0.0)  # placeholder
    ones = np.ones_like(times)
    est = _estimates(ser, times, T, trend_deg, widths, ones)
    # cycle bootstrap
    blocks = _cycle_blocks(times, T)
    nb = int(blocks.max()) + 1
    rng = np.random.default_rng(seed)
    boots, n_valid = {}, 0
    if nb >= 2 and n_boot > 0:
        W = np.stack(
            [np.bincount(rng.integers(0, nb, nb), minlength=nb).astype(float)[blocks]
             for _ in range(int(n_boot))]
        )  # fmt: skip
        boots = _boot_estimates(ser, times, T, trend_deg, widths, W)
        valid = np.isfinite(boots["shoulder_x"])  # a resample with too few frames is left out
        boots = {k: v[valid] for k, v in boots.items()}
        n_valid = int(valid.sum())
        if not given:
            boots["period"] = _boot_period_steps(times, ser["ankle_separation"], T, W[valid])
    if not given:
        est["period"] = T
    se = {}
    for k in est:
        vals = np.asarray(boots.get(k, np.full(n_valid, np.nan)), float)
        vals = vals[np.isfinite(vals)]
        if k.endswith("_phase"):  # spread about the estimate, wrapped
            turn = 360.0 if k == "yaw_phase" else 2 * np.pi
            vals = (vals - est[k] + turn / 2) % turn - turn / 2
        se[k] = (
            float(np.std(vals, ddof=1) * math.sqrt(nb / (nb - 1)))
            if vals.size >= max(10, 0.8 * n_valid)  # most resamples gave a value
            else None
        )
    if nb < 2:
        warn.append("fewer than two whole gait cycles: no bootstrap standard errors")
    elif nb < 4:
        warn.append(f"only {nb} whole gait cycles: the cycle-bootstrap standard errors are rough")
    hip_msg = hip_points_unreliable(p)
    if hip_msg:
        warn.append(hip_msg)
    hip_null = bool(hip_msg) or not seen["hip"]
    sh_null = not seen["shoulder"]

    def ent(key, null=False):
        return _entry(None if null else est[key], se.get(key))

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # joints never seen
            ct = cutting_torsion_index(p, up=ser["up"])
    except (GaitfitError, IndexError, ValueError):
        ct = None
    return {
        "method": "direct",
        "cm": ent("cm", hip_null or sh_null),
        "torsion_ratio": ent("torsion", hip_null or sh_null),
        "shoulder_hip_ratio": ent("shr", hip_null or sh_null),
        "period_s": _entry(T, None if given else se.get("period")),
        "cutting_torsion_deg": _entry(ct, None),
        "shoulder_rotation_deg": {
            "x": ent("shoulder_x", sh_null),
            "y": ent("shoulder_y", sh_null),
            "z": _entry(None),
        },
        "hip_rotation_deg": {
            "x": ent("hip_x", hip_null),
            "y": ent("hip_y", hip_null),
            "z": _entry(None),
        },
        "yaw_phase_deg": ent("yaw_phase", hip_null or sh_null),
        "cm_widths": cm_widths(None if hip_null or sh_null else est["cm"]),
        "frames": int(p.shape[0]),
        "cycles": n_cycles,
        "units": traj.units,
        "warnings": warn,
    }
