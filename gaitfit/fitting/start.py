"""The data-driven start: checks, the fit's data arrays, and the starting parameters.

Numpy, outside jit.  :func:`setup_3d` / :func:`setup_2d` read the body's size,
proportions, up, heading, gait period and phase off the joints
(:mod:`gaitfit.core.bodyframe`) and return ``(theta, data, diagnostics, info)``;
:func:`pad_data` pads frames and spline knots to bucket sizes so recordings of similar
length share one compiled solver; :func:`starts_2d` lists the multi-start over the
discrete ambiguities of 2D data (azimuth, depth mirror, left/right half cycle).
"""

from __future__ import annotations

import functools
import math
import warnings

import jax
import numpy as np
from scipy.interpolate import BSpline

from ..core.bodyframe import body_axis, estimate_period, up_vector
from ..core.params import table3_limb_coeffs
from ..core.rotations import tilt_np
from ..core.trajectory import JOINT_INDEX as _J
from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError
from .diagnostics import Thinned
from .forward import TWO_PI, with_flex
from .problem import FitData, FitOptions, observed_joints

__all__ = [
    "MAX_FRAMES",
    "TURNING_DEG_PER_CYCLE",
    "bspline_basis",
    "bucket",
    "check_input",
    "knot_intervals",
    "setup_3d",
    "setup_2d",
    "starts_2d",
    "period_2d",
    "pad_data",
    "pad_theta",
    "to_jnp",
]

#: frames fitted at most (longer recordings are thinned, then cut to the centre)
MAX_FRAMES = 2048
#: padded frame counts (:func:`bucket`): steps of 1.5x and 1.33x, so at most a third of
#: the frames fitted are padding (a 2D fit's LM step of 86 frames, a CMU walk at 30 fps:
#: 25 % cheaper padded to 96 than to 128; ``benchmarks/end_to_end.py``)
_BUCKETS = (64, 96, 128, 192, 256, 384, 512, 768, 1024, 1536, 2048)

#: mean heading change (deg per cycle) above which the path and heading splines get knots
#: every cycle (at most twice ``max_knot_intervals``): a walker turning 120 deg in 4
#: cycles left an 8 mm RMS misfit (5 mm noise) with knots every 2 cycles, none with 1.
#: The real files turn 0-8.5 deg per cycle and keep the default spacing.
TURNING_DEG_PER_CYCLE = 10.0


def bspline_basis(t: np.ndarray, n_intervals: int) -> np.ndarray:
    """(T, n_intervals + 3) cubic B-spline design matrix on uniform knots over ``t``."""
    t0, t1 = float(t.min()), float(t.max())
    if t1 <= t0:
        t1 = t0 + 1.0
    k = 3
    inner = np.linspace(t0, t1, n_intervals + 1)
    knots = np.concatenate([[t0] * k, inner, [t1] * k])
    tt = np.clip(t, t0, t1)
    return BSpline.design_matrix(tt, knots, k).toarray()


def bucket(n: int) -> int:
    """The padded frame count of ``n`` frames."""
    for b in _BUCKETS:
        if n <= b:
            return b
    return int(math.ceil(n / 256) * 256)


def _fill_nan_linear(y: np.ndarray) -> np.ndarray:
    out = y.copy()
    for c in range(y.shape[1]):
        v = y[:, c]
        ok = np.isfinite(v)
        if ok.sum() == 0:
            out[:, c] = 0.0
        elif ok.sum() < len(v):
            idx = np.arange(len(v))
            out[:, c] = np.interp(idx, idx[ok], v[ok])
    return out


def _mid(p, a, b):
    return 0.5 * (p[:, _J[a]] + p[:, _J[b]])


def check_input(traj: Trajectory, joints):
    """``(positions, valid)`` of a fittable trajectory; :class:`GaitfitError` otherwise."""
    pos = np.asarray(traj.positions, float)
    if pos.shape[0] == 0:
        raise GaitfitError("the trajectory has no frames")
    if np.any(np.isinf(pos)):
        raise GaitfitError("the trajectory contains infinite values; use NaN for missing")
    valid = np.all(np.isfinite(pos), -1)
    if joints is not None:
        unknown = [j for j in joints if j not in JOINTS]
        if unknown:
            raise GaitfitError(
                f"unknown joint(s) {', '.join(unknown)}; choose from {', '.join(JOINTS)}"
            )
        keep = np.array([j in joints for j in JOINTS])
        valid = valid & keep[None, :]
    if not valid.any():
        raise GaitfitError("every value is missing: nothing to fit")
    n_joints_seen = int(valid.any(0).sum())
    if n_joints_seen < 2:
        raise GaitfitError(
            f"only {n_joints_seen} joint is ever seen; the walker needs at least two joints "
            "(e.g. both ankles) to be fitted"
        )
    return pos, valid


def _pad3(p2):
    return np.concatenate([p2, np.zeros(p2.shape[:2] + (1,))], -1)


def _init_period_phase(pos, valid, times, fps, period_s, fwd_axis_fn):
    """Period by autocorrelation (or given) and phase from the ankle separation."""
    p = np.where(valid[..., None], pos, np.nan)
    if period_s is None:
        period_s = estimate_period(p, fps) if p.shape[2] == 3 else period_2d(p, fps)
    dur = float(times[-1] - times[0]) + 1.0 / fps
    if dur < 0.9 * period_s:
        raise GaitfitError(
            f"the recording ({dur:.2f} s) is shorter than one gait cycle ({period_s:.2f} s); "
            "record at least one full cycle"
        )
    sep = fwd_axis_fn(p[:, _J["r_ankle"]] - p[:, _J["l_ankle"]])
    ok = np.isfinite(sep)
    phase = 0.0
    if ok.sum() > 4:
        w = TWO_PI / period_s
        A = np.stack([np.cos(w * times[ok]), np.sin(w * times[ok]), np.ones(ok.sum())], -1)
        c, *_ = np.linalg.lstsq(A, sep[ok], rcond=None)
        # sep ~ R cos(w t - d): max (right foot forward, phase 0) at t* = d / w
        d = math.atan2(c[1], c[0])
        phase = (-(d / w) / period_s) % 1.0
    elif p.shape[2] == 3:
        phase = _phase_from_twist(p, times, period_s, fwd_axis_fn)
    return float(period_s), float(phase)


def period_2d(p, fps: float) -> float:
    """Gait period (s) of 2D image joints ``p`` (T, 13, 2; NaN = missing).

    The ankle separation's autocorrelation (:func:`gaitfit.core.bodyframe.estimate_period`)
    first; where it finds no cycle (a side view whose tracker merged the two ankles, a
    front view where the feet move along the line of sight) the period of whatever moves
    relative to the hips: each ankle, knee or wrist alone repeats once per cycle, tried
    in order of its image motion."""
    q = _pad3(p)
    try:
        return estimate_period(q, fps)
    except GaitfitError as err:
        first = err
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        centre = _mid(q, "r_hip", "l_hip")
        if not np.any(np.isfinite(centre)):
            centre = np.nanmean(q, axis=1)
        cands = []
        for name in ("r_ankle", "l_ankle", "r_knee", "l_knee", "r_wrist", "l_wrist"):
            rel = q[:, _J[name]] - centre
            v = np.nanvar(rel[:, :2], axis=0)
            if np.isfinite(rel).all(-1).sum() > 8 and np.all(np.isfinite(v)):
                cands.append((-float(v.sum()), name, rel))
    for _, _, rel in sorted(cands, key=lambda c: (c[0], c[1])):
        fake = np.full_like(q, np.nan)
        fake[:, _J["r_ankle"]], fake[:, _J["l_ankle"]] = rel, 0.0 * rel
        try:
            return estimate_period(fake, fps)
        except GaitfitError:
            continue
    raise first


def _phase_from_twist(p, times, period_s, fwd_of) -> float:
    """Gait phase from the torso's twist (3D, no ankles seen; 0 when unresolved).

    The yaw of the shoulder line minus that of the hip line is ``-(a_s + a_h) cos(2 pi
    phi)`` (Table 2's counter-rotation, signs of :func:`gaitfit.model.rotation_angles`),
    and a line's yaw is the forward component of its unit right-minus-left vector.  With
    both amplitudes positive the phase follows; a walker whose shoulders and hips turn
    together (``a_s + a_h`` near 0, or negative) only changes the start, as the fit
    resolves the rest (torso-only data cannot tell ``phi`` from ``phi + 1/2`` with the
    roll and yaw amplitudes negated anyway).
    """

    def unit_fwd(a, b):
        v = p[:, _J[a]] - p[:, _J[b]]
        return fwd_of(v / np.linalg.norm(v, axis=-1, keepdims=True))

    with np.errstate(all="ignore"):
        tw = unit_fwd("r_shoulder", "l_shoulder") - unit_fwd("r_hip", "l_hip")
    ok = np.isfinite(tw)
    if ok.sum() < 8:
        return 0.0
    w = TWO_PI / period_s
    A = np.stack([np.cos(w * times[ok]), np.sin(w * times[ok]), np.ones(ok.sum())], -1)
    c, *_ = np.linalg.lstsq(A, tw[ok], rcond=None)
    sd = float(np.std(tw[ok] - A @ c))
    amp = math.hypot(c[0], c[1])
    if amp < max(math.radians(1.0), 3.0 * sd * math.sqrt(2.0 / ok.sum())):
        return 0.0  # no measurable twist: keep the default start
    d = math.atan2(c[1], c[0])  # tw ~ amp cos(w t - d) = amp cos(w t + 2 pi phase + pi)
    return (-(d / w) / period_s - 0.5) % 1.0


def _base_theta(period, phase, L0, s0, h0, seg0, n_harm):
    limb = np.asarray(table3_limb_coeffs(n_harm))
    return {
        "log_s": np.log(s0),
        "log_h": np.log(h0),
        "rot_s": np.array([1.0, 4.0, 2.0]),
        "rot_h": np.array([1.0, 4.0, 4.0]),
        "log_T": np.log(period),
        "phase": phase,
        "limb": limb,
        "log_seg": np.log(seg0),
        "head": np.array([0.6, 0.06]),
        "log_L": np.log(L0),
        "osc": np.zeros((3, 4)),
        "tilt": np.zeros(2),
    }


def to_jnp(tree):
    """One ``device_put`` of a numpy PyTree (floats as float, integers kept)."""

    def conv(x):
        x = np.asarray(x)
        return x if x.dtype.kind in "iu" else x.astype(float)

    # one device_put of the whole tree: compiles nothing (jnp.asarray compiles a kernel
    # per shape) and dispatches once (per leaf it cost ~0.1 ms each, 26 leaves a fit)
    return jax.device_put(jax.tree.map(conv, tree))


def _measured_proportions(p, L0):
    def med_dist(a, b):
        d = np.linalg.norm(p[:, _J[a]] - p[:, _J[b]], axis=-1)
        d = d[np.isfinite(d)]
        return float(np.median(d)) / L0 if d.size else np.nan

    seg = []
    for pairs, default in (
        ((("r_hip", "r_knee"), ("l_hip", "l_knee")), 0.77),
        ((("r_knee", "r_ankle"), ("l_knee", "l_ankle")), 0.77),
        ((("r_shoulder", "r_elbow"), ("l_shoulder", "l_elbow")), 0.59),
        ((("r_elbow", "r_wrist"), ("l_elbow", "l_wrist")), 0.56),
    ):
        vals = [med_dist(*pr) for pr in pairs]
        vals = [v for v in vals if np.isfinite(v) and v > 0.05]
        seg.append(float(np.mean(vals)) if vals else default)
    s = med_dist("r_shoulder", "l_shoulder")
    h = med_dist("r_hip", "l_hip")
    return np.array(seg), s, h


def _prepare_common(traj, joints, period_s, n_frames_cap=MAX_FRAMES):
    pos, valid = check_input(traj, joints)
    times = np.asarray(traj.times, float)
    fps = float(traj.fps)
    diags = []
    if pos.shape[0] > n_frames_cap:
        # thin high frame rates (keeping >= 20 frames per second), then keep a central
        # contiguous window: striding alone would alias the gait of a long recording
        stride = max(1, min(int(math.ceil(pos.shape[0] / n_frames_cap)), int(fps // 20)))
        pos, valid, times = pos[::stride], valid[::stride], times[::stride]
        fps = fps / stride
        central = seconds = None
        if pos.shape[0] > n_frames_cap:
            i0 = (pos.shape[0] - n_frames_cap) // 2
            pos, valid = pos[i0 : i0 + n_frames_cap], valid[i0 : i0 + n_frames_cap]
            times = times[i0 : i0 + n_frames_cap]
            central, seconds = n_frames_cap, float(times[-1] - times[0])
        diags.append(Thinned(stride, central, seconds))
    n_seen = int(valid.any(1).sum())
    if n_seen < 8:
        raise GaitfitError(
            f"only {n_seen} frame{'s' if n_seen != 1 else ''} {'have' if n_seen != 1 else 'has'} "
            "any joint; need at least one gait cycle of frames"
        )
    return pos, valid, times, fps, diags


def _motion_check(pos, valid, L0):
    p = np.where(valid[..., None], pos, np.nan)[:, valid.any(0)]  # joints ever seen
    # relative joint motion (whole-body translation removed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no joint
        centre = np.nanmean(p, axis=1, keepdims=True)
        sd = np.nanstd(p - centre, axis=0)
    if not np.any(np.isfinite(sd)) or np.nanmax(sd) < 0.01 * L0:
        raise GaitfitError(
            "the joints do not move relative to each other: the walker is standing still, "
            "so there is no gait to fit"
        )


def _body_size(p) -> float:
    """Torso length in data units: median shoulder-hip midpoint distance, else from the
    legs (hip to ankle ~ 1.5 torso), else a quarter of the data's span."""
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    tl = np.linalg.norm(ms - mh, axis=-1)
    tl = tl[np.isfinite(tl)]
    if tl.size:
        L0 = float(np.median(tl))
    else:
        d = np.concatenate(
            [np.linalg.norm(p[:, _J[f"{s}_hip"]] - p[:, _J[f"{s}_ankle"]], axis=-1) for s in "rl"]
        )
        d = d[np.isfinite(d)]
        if d.size:
            L0 = float(np.median(d)) / 1.5
        else:
            span = np.nanmax(np.nanmax(p, axis=(0, 1)) - np.nanmin(p, axis=(0, 1)))
            L0 = float(span) / 4.0
    if not np.isfinite(L0) or L0 <= 0:
        raise GaitfitError("cannot find the body's size from the data")
    return L0


#: 3D fits: the weight of the limb joints (elbows, wrists, knees, ankles) against the
#: head, shoulders and hips (1).  In 3D the indices are angles and widths of lines through
#: observed points (the shoulder and hip lines); the limbs carry the gait's period and
#: phase, but where the model misfits a real arm or leg, least squares moves the
#: shoulders and hips, from which the limbs hang, to share that misfit: CMU 02_01's arms
#: pulled its shoulder yaw from 1.03 to 0.67 deg (direct 1.04).  The pull scales as the
#: weight squared (1 % at 0.1); at 0.3 the same walk read 0.82.  The HAC sandwich
#: covariance (uncertainty.covariance) holds for any weights.  2D fits weight every joint
#: 1: one view's depth is read from the limbs.  docs/conventions.md, "Limb weight in 3D".
LIMB_WEIGHT_3D = FitOptions.limb_weight_3d
_LIMBS = tuple(
    _J[k]
    for k in ("r_elbow", "l_elbow", "r_wrist", "l_wrist", "r_knee", "l_knee", "r_ankle", "l_ankle")
)


def joint_weights(n_joints: int, dim: int, limb_weight: float = LIMB_WEIGHT_3D) -> np.ndarray:
    """(13,) per-joint weights of the data residuals: ``limb_weight`` on the limbs in
    3D (:data:`LIMB_WEIGHT_3D`), else 1."""
    if not (math.isfinite(limb_weight) and 0.0 < limb_weight <= 1.0):
        raise GaitfitError(f"limb_weight_3d={limb_weight!r} must lie in (0, 1]")
    w = np.ones(n_joints)
    if dim == 3:
        w[list(_LIMBS)] = limb_weight
    return w


def _fit_data(pos, valid, times, B, L0, R_align, limb_weight=LIMB_WEIGHT_3D) -> FitData:
    """The fit's data: observations (NaN -> 0 with weight 0), weights
    (:func:`joint_weights`), times from 0, the spline basis, the length unit and the
    alignment."""
    return FitData(
        obs=np.where(valid[..., None], pos, 0.0),
        w=valid * joint_weights(pos.shape[1], pos.shape[-1], limb_weight),
        t=times - times[0],
        B=B,
        unit=L0,
        R_align=R_align,
    )


def _turn_per_cycle(times, ang, ok, period) -> float:
    """Mean heading change per gait cycle (degrees, absolute) from the per-frame heading
    ``ang`` (radians, unwrapped): the slope of a straight line through it."""
    if ok.sum() < 4 or np.ptp(times[ok]) <= 0:
        return 0.0
    return abs(math.degrees(float(np.polyfit(times[ok], ang[ok], 1)[0]) * period))


def knot_intervals(dur, period, turn_deg, opts: FitOptions) -> int:
    """Number of B-spline intervals of the path and heading (3D)."""
    kc, cap = opts.knot_cycles, opts.max_knot_intervals
    if turn_deg > TURNING_DEG_PER_CYCLE:
        kc, cap = min(kc, 1.0), 2 * cap
    return max(1, min(cap, int(math.ceil(dur / (kc * period)))))


def _init_tilt(p, R_align, min_deg=10.0) -> np.ndarray:
    """Start of the tilt ``(ax, az)`` (:func:`gaitfit.core.rotations.tilt`): the body's
    measured ankle->head axis (:func:`gaitfit.core.bodyframe.body_axis`) where it lies
    more than ``min_deg`` off the up of ``R_align`` (a coordinate axis), as in data
    recorded in a rotated frame; zero otherwise (the few degrees of a walker's lean are
    left to the fit).  ``R_align @ tilt(ax, az) @ e_y = (-sin az cos ax, cos az cos ax,
    sin ax)`` in body axes, solved for the measured direction."""
    try:
        d = body_axis(p)
    except GaitfitError:
        return np.zeros(2)
    b = R_align.T @ (d / np.linalg.norm(d))
    if math.degrees(math.acos(np.clip(b[1], -1.0, 1.0))) <= min_deg:
        return np.zeros(2)
    return np.array([math.asin(np.clip(b[2], -1.0, 1.0)), math.atan2(-b[0], b[1])])


def _nan_quiet(fn):
    """Run a setup with numpy's NaN-aware reductions quiet: frames or joints with no data
    (a tracker's first frames, a joint never seen) make ``nanmean`` & co. warn "Mean of
    empty slice" / "All-NaN slice"; the results are NaN and are handled where used."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return fn(*args, **kwargs)

    return wrapper


@_nan_quiet
def setup_3d(traj, joints, period_s, up, opts: FitOptions):
    """The start of a 3D fit: ``(theta, data, diagnostics, info)``."""
    pos, valid, times, fps, diags = _prepare_common(traj, joints, period_s)
    p = np.where(valid[..., None], pos, np.nan)
    # the vertical from every joint in the file, even when fitting a subset (ankles only)
    full = np.asarray(traj.positions, float)
    body = full if full.shape[0] == p.shape[0] else p
    u = up_vector(body, up)
    # torso length and lateral direction
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    L0 = _body_size(p)
    _motion_check(pos, valid, L0)
    lat_parts = []
    for a, b in (
        ("r_shoulder", "l_shoulder"),
        ("r_hip", "l_hip"),
        ("r_knee", "l_knee"),
        ("r_ankle", "l_ankle"),
        ("r_elbow", "l_elbow"),
    ):
        v = p[:, _J[a]] - p[:, _J[b]]
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        lat_parts.append(v / n)
    lat_t = np.nanmean(np.stack(lat_parts, 0), axis=0)  # (T, 3)
    lat = np.nanmean(lat_t, axis=0)
    if not np.all(np.isfinite(lat)):
        # no left/right pair: heading from the direction of travel
        c = np.nanmean(p, axis=1)
        v = np.nanmean(np.diff(c, axis=0), axis=0)
        fwd = v - (v @ u) * u
        if np.linalg.norm(fwd) < 1e-9:
            raise GaitfitError("cannot find the walking direction (no left/right joint pair)")
        fwd /= np.linalg.norm(fwd)
        lat = np.cross(fwd, u)
        lat_t = np.tile(lat, (len(p), 1))
    r0 = lat - (lat @ u) * u
    r0 = r0 / np.linalg.norm(r0)
    f0 = np.cross(u, r0)
    R_align = np.stack([f0, u, r0], -1)  # columns: body x, y, z in data axes
    tilt0 = _init_tilt(body, R_align)
    M0 = R_align @ tilt_np(*tilt0)  # the tilted body axes at the start

    def fwd_of(v):
        return v @ M0[:, 0]

    period, phase = _init_period_phase(pos, valid, times, fps, period_s, fwd_of)
    # per-frame heading from the lateral direction: its angle about the (tilted) body up,
    # R_align @ tilt @ R_y(heading) @ e_z = lateral, R_y(a) e_z = (sin a, 0, cos a)
    # (the sign was flipped before 2026-12: the start mirrored a turning walk's heading)
    lat_h = lat_t @ M0  # body axes
    ang = np.arctan2(lat_h[:, 0], lat_h[:, 2])
    okh = np.isfinite(ang)
    ang = np.unwrap(np.where(okh, ang, 0.0))
    dur = float(times[-1] - times[0])
    n_int = knot_intervals(dur, period, _turn_per_cycle(times, ang, okh, period), opts)
    B = bspline_basis(times, n_int)
    # smooth heading over one cycle before fitting the spline (the yaw wobble averages out)
    hc, *_ = (
        np.linalg.lstsq(B[okh], ang[okh], rcond=None)
        if okh.sum() > B.shape[1]
        else (np.zeros(B.shape[1]),)
    )
    # Cm path
    seg0, s0, h0 = _measured_proportions(p, L0)
    s0 = s0 if np.isfinite(s0) and s0 > 0.05 else 0.8
    h0 = h0 if np.isfinite(h0) and h0 > 0.05 else 0.8
    c0 = s0 / (s0 + h0)
    cm_est = ms + c0 * (mh - ms)
    if not np.any(np.all(np.isfinite(cm_est), -1)):
        cm_est = np.nanmean(p, axis=1)
    cm_f = _fill_nan_linear(cm_est)
    pc, *_ = np.linalg.lstsq(B, cm_f, rcond=None)
    theta = _base_theta(period, phase, L0, s0, h0, seg0, opts.n_harmonics)
    theta["path"] = pc
    theta["heading"] = hc
    theta["tilt"] = tilt0
    theta = with_flex(theta)  # 3D: the flexible torso (issue 13), zero = Table 2
    data = _fit_data(pos, valid, times, B, L0, R_align, opts.limb_weight_3d)
    # phase relative to the shifted time origin
    theta["phase"] = (phase + times[0] / period) % 1.0
    return theta, data, diags, {"up": u, "L0": L0, "times": times}


@_nan_quiet
def setup_2d(traj, joints, period_s, opts: FitOptions, azimuth_hint=None):
    """The start of a 2D fit (azimuth 45 deg; :func:`starts_2d` lists the others):
    ``(theta, data, diagnostics, info)``."""
    pos, valid, times, fps, diags = _prepare_common(traj, joints, period_s)
    if traj.coords != "image":
        # a 2D world trajectory (y up): convert to image orientation (y down)
        pos = pos * np.array([1.0, -1.0])
    p = np.where(valid[..., None], pos, np.nan)
    ms, mh = _mid(p, "r_shoulder", "l_shoulder"), _mid(p, "r_hip", "l_hip")
    L0 = _body_size(p)
    _motion_check(pos, valid, L0)
    c = np.nanmean(p, axis=1)
    vel = np.nanmean(np.diff(c, axis=0), axis=0) * fps
    moving_x = np.sign(vel[0]) if abs(vel[0]) > 0.05 * L0 else 0.0

    if moving_x != 0:
        fwd_sign = moving_x
    elif azimuth_hint is not None and abs(math.cos(math.radians(azimuth_hint))) > 0.3:
        fwd_sign = math.copysign(1.0, math.cos(math.radians(azimuth_hint)))
    else:
        fwd_sign = 0.0

    def fwd_of(v):
        return v[..., 0] * (fwd_sign if fwd_sign != 0 else 1.0)

    period, phase = _init_period_phase(pos, valid, times, fps, period_s, fwd_of)
    dur = float(times[-1] - times[0])
    n_int = max(1, min(opts.max_knot_intervals, int(math.ceil(dur / (opts.knot_cycles * period)))))
    B = bspline_basis(times, n_int)
    seg0 = np.array([0.77, 0.77, 0.59, 0.56])
    theta = _base_theta(period, phase, L0, 0.8, 0.8, seg0, opts.n_harmonics)
    cm_est = ms + 0.5 * (mh - ms)
    if not np.any(np.all(np.isfinite(cm_est), -1)):
        cm_est = np.nanmean(p, axis=1)
    pc, *_ = np.linalg.lstsq(B, _fill_nan_linear(cm_est), rcond=None)
    theta["path"] = pc
    theta["az"] = np.array(45.0)
    theta["el"] = np.array(0.0)
    del theta["tilt"]
    # the flexible analysis model (issue 14), its leaves held by the population prior
    # of real walkers (:mod:`.population`, :func:`~.objective.make_prior`)
    if opts.population_prior is True:
        theta = with_flex(theta, dim=2)
    data = _fit_data(pos, valid, times, B, L0, np.eye(3))
    theta["phase"] = (phase + times[0] / period) % 1.0
    return theta, data, diags, {"moving_x": moving_x, "fwd_sign": fwd_sign, "L0": L0}


def starts_2d(theta, info, azimuth_hint=None, *, fixed_azimuth=None) -> list[dict]:
    """The 2D multi-start: azimuths (a grid on the side the walker moves to, or all
    round when it does not cross the image, plus a hint and its depth mirror; only
    ``fixed_azimuth`` for a known camera) times, where the direction of travel is
    unknown, the half-cycle (left/right) phase shift.  The grid is always searched, so
    the answer does not hang on the hint (``analyze`` and ``report`` agree)."""
    mx = info["moving_x"]
    if fixed_azimuth is not None:
        azs = [float(fixed_azimuth)]
    else:
        if mx > 0:
            azs = [-60.0, -20.0, 20.0, 60.0]
        elif mx < 0:
            azs = [120.0, 160.0, 200.0, 240.0]
        else:
            azs = [-90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0, 225.0]
        if azimuth_hint is not None and math.isfinite(float(azimuth_hint)):
            # the hint and its depth mirror (orthographic views cannot tell them apart
            # without labels that are right about left and right)
            a = float(azimuth_hint)
            azs = [a, -a] + azs if abs(math.sin(math.radians(a))) > 0.05 else [a] + azs
    # when the direction of travel is known (motion across the image, or a hint) the
    # ankle lead fixes the phase; otherwise the half-cycle (left/right) ambiguity is
    # searched as well
    dphs = (0.0,) if info.get("fwd_sign", mx) != 0 else (0.0, 0.5)
    if fixed_azimuth is not None:
        # a known camera has no depth mirror to absorb labels that swap left and right
        # (the mirror view with the labels swapped is the half-cycle shift): search it
        dphs = (0.0, 0.5)
    out = []
    for az in azs:
        for dph in dphs:
            th = dict(theta)
            th["az"] = np.array(az)
            th["phase"] = (theta["phase"] + dph) % 1.0
            out.append(th)
    return out


def pad_data(data: FitData, theta):
    """Pad frames to a bucket size (zero weight) and the spline basis to a multiple of 8,
    so that recordings of similar length share one compiled solver; set the fitted
    joints (:func:`~.problem.observed_joints`).  Returns ``(data, theta, T, K)`` with
    ``T``, ``K`` the real frame and knot counts."""
    T = data.obs.shape[0]
    Tb = bucket(T)
    K = data.B.shape[1]
    Kb = int(math.ceil(K / 8) * 8)
    obs, w, t, B = data.obs, data.w, data.t, data.B
    if Tb > T:
        pad = Tb - T
        obs = np.concatenate([obs, np.zeros((pad,) + obs.shape[1:])])
        w = np.concatenate([w, np.zeros((pad,) + w.shape[1:])])
        t = np.concatenate([t, np.full(pad, t[-1])])
        B = np.concatenate([B, np.repeat(B[-1:], pad, 0)])
    if Kb > K:
        B = np.concatenate([B, np.zeros((B.shape[0], Kb - K))], 1)
        theta = pad_theta(theta, Kb)
    out = FitData(
        obs=obs,
        w=w,
        t=t,
        B=B,
        unit=data.unit,
        R_align=data.R_align,
        joints=observed_joints(data.w),
    )
    return out, theta, T, K


def pad_theta(theta, n_knots: int):
    """``theta`` with the path and heading coefficients zero-padded to ``n_knots``."""
    th = dict(theta)
    for key in ("path", "heading"):
        if key in th:
            v = np.asarray(th[key])
            if v.shape[0] < n_knots:
                th[key] = np.concatenate([v, np.zeros((n_knots - v.shape[0],) + v.shape[1:])], 0)
    return th
