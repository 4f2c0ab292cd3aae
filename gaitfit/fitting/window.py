"""The steady-walking window of a 3D recording (standing, turning and other moves out)."""

from __future__ import annotations

import warnings

import numpy as np

from ..core.bodyframe import estimate_period, up_vector
from ..core.trajectory import JOINT_INDEX as _J
from ..errors import GaitfitError

__all__ = ["drop_spikes", "movavg", "steady_window"]


def movavg(x, w):
    """Centred moving average over ``w`` frames, NaN-aware (NaN where mostly missing)."""
    ok = np.isfinite(x)
    k = np.ones(max(1, int(w)))
    num = np.convolve(np.where(ok, x, 0.0), k, "same")
    den = np.convolve(ok.astype(float), k, "same")
    return np.where(den > 0.3 * k.size, num / np.maximum(den, 1e-300), np.nan)


#: a sample this far (in figure heights) from the median of its joint over 7 frames is a
#: glitch, not motion: on every real recording in shared/data/external (CMU C3D, BVH,
#: ASF/AMC at 120 Hz; KinectGait's noisy joints at 30 Hz) and on a CMU walk resampled to
#: 24 Hz no sample is more than 0.24 away
SPIKE_HEIGHTS = 0.5


def drop_spikes(traj, half: int = 3):
    """``(traj, samples, frames)``: ``traj`` with gross single-sample glitches (a marker
    swapped in for one frame, a frame of garbage, a joint thrown metres away) made
    missing, and how many samples in how many frames that were.

    A sample is a glitch when it lies more than :data:`SPIKE_HEIGHTS` figure heights (the
    median over frames of the joints' bounding-box diagonal) from the per-axis median of
    its joint over ``2 half + 1`` frames; runs of up to ``half`` frames are found.  One
    such frame pulled a 3D fit of a CMU walk off (not converged, Cm null)."""
    p = np.array(traj.positions, float)  # a copy: the caller's array stays as it is
    F = p.shape[0]
    if F < 2 * half + 1:
        return traj, 0, 0
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows and frames
        size = np.nanmedian(np.linalg.norm(np.nanmax(p, 1) - np.nanmin(p, 1), axis=-1))
        pad = np.pad(p, ((half, half), (0, 0), (0, 0)), constant_values=np.nan)
        med = np.nanmedian(np.stack([pad[k : k + F] for k in range(2 * half + 1)]), axis=0)
        bad = np.linalg.norm(p - med, axis=-1) > SPIKE_HEIGHTS * size
        # an infinite sample is not a glitch to drop silently: the fit refuses it by name
        bad &= np.all(np.isfinite(p), -1)
    if not (np.isfinite(size) and size > 0) or not bad.any():
        return traj, 0, 0
    p[bad] = np.nan
    return traj.with_positions(p), int(bad.sum()), int(bad.any(1).sum())


#: the least ankle speed relative to the pelvis (leg lengths per s, averaged over a cycle)
#: that counts as walking: 3D horizontal, and in an image (2D, any direction; a front view
#: shows mostly the feet's lift, so the floor is lower there; tracker noise of standing
#: dots is ~0.05)
WALK_SPEED = {3: 0.3, 2: 0.15}


def steady_window(traj, period_s, up, max_turn_deg=45.0):
    """Longest run of steady walking in a recording, as ``(start, stop, period)``
    (frames, and the period estimate of the whole recording), or ``None`` to fit every
    frame.

    Real recordings hold standing, gait initiation, sharp turns (KinectGait walkers
    reverse on their semicircle) and non-gait moves (CMU 131_01): the periodic model fits
    none of them.  A frame walks when the ankles' speed relative to the pelvis (3D: its
    horizontal part), averaged over one cycle, exceeds half its 90th percentile (and
    :data:`WALK_SPEED`); in 3D it is steady when the lateral (right-left) line turns less
    than ``max_turn_deg`` per cycle.  2D image tracks get the walking test only (one view
    cannot tell a turn from the line's foreshortening), and there a frame whose speed is
    unknown (dots hidden) counts as walking.  Steady data (every synthetic
    walker) keep all frames.
    """
    p = np.asarray(traj.positions, float)
    T, fps, dim = p.shape[0], float(traj.fps), p.shape[-1]
    need = ("r_hip", "l_hip", "r_ankle", "l_ankle")
    if T < 16 or any(not np.all(np.isfinite(p[:, _J[n]]), -1).any() for n in need):
        return None
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            u = up_vector(p, up) if dim == 3 else np.zeros(2)  # 2D: nothing projected out
            P0 = float(period_s) if period_s is not None else estimate_period(p, fps)
        except GaitfitError:
            if period_s is None:
                P0 = 1.1  # typical adult gait cycle: only sets the smoothing length
            else:
                return None
        # the smoothing length: one cycle; in an image track at least 1 s, since left/right
        # swaps of a struggling tracker halve the period estimate (a KinectGait render:
        # 0.54 s for 1.35)
        w = max(3, int(round((P0 if dim == 3 else max(P0, 1.0)) * fps)))
        if T < 2 * w:  # too short to hold both walking and anything else
            return None
        pel = 0.5 * (p[:, _J["r_hip"]] + p[:, _J["l_hip"]])
        leg = np.nanmedian(np.linalg.norm(p[:, _J["r_hip"]] - p[:, _J["r_ankle"]], axis=-1))
        if not np.isfinite(leg) or leg <= 0:
            return None
        # image tracks: the displacement over ~0.1 s, so that the dots' localisation noise
        # (which a frame-to-frame difference turns into speed) does not pass for walking
        # in a front view, where the feet move little in the image
        k = 1 if dim == 3 else max(1, int(round(0.1 * fps)))
        speed = []
        for a in ("r_ankle", "l_ankle"):
            rel = p[:, _J[a]] - pel
            rel = rel - (rel @ u)[:, None] * u
            v = np.linalg.norm(rel[k:] - rel[:-k], axis=-1) * fps / (k * leg)
            speed.append(np.concatenate([np.full(k, v[0]), v]))
        act = movavg(np.nanmean(np.stack(speed), 0), w)
        if not np.any(np.isfinite(act)):
            return None
        slow = act <= max(0.5 * np.nanpercentile(act, 90), WALK_SPEED[dim])
        # 3D: a frame walks when it is seen walking; an image track loses dots to occlusion
        # (a hidden hip leaves the pelvis unknown), so there only frames seen standing are cut
        walking = (np.isfinite(act) & ~slow) if dim == 3 else ~(np.isfinite(act) & slow)
        h = max(1, w // 2)
        if T > h and dim == 3:
            lat = []
            for a, b in (("r_shoulder", "l_shoulder"), ("r_hip", "l_hip")):
                v = p[:, _J[a]] - p[:, _J[b]]
                v = v - (v @ u)[:, None] * u
                lat.append(v / np.linalg.norm(v, axis=-1, keepdims=True))
            lat = np.nanmean(np.stack(lat), 0)
            lat = np.stack([movavg(lat[:, k], w) for k in range(3)], -1)
            a, b = lat[h:], lat[:-h]
            cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
            rate = np.full(T, np.nan)
            rate[h // 2 : h // 2 + T - h] = np.degrees(np.arccos(np.clip(cos, -1, 1))) * w / h
            walking &= ~(rate > max_turn_deg)
    best, i = (0, 0), 0
    while i < T:
        if walking[i]:
            j = i
            while j < T and walking[j]:
                j += 1
            if j - i > best[1] - best[0]:
                best = (i, j)
            i = j
        else:
            i += 1
    n = best[1] - best[0]
    if n < 1.5 * P0 * fps or T - n < max(0.05 * T, 0.25 * P0 * fps):
        return None
    return best[0], best[1], P0
