"""Point-light video tracking: detect dots, link them over frames, label the joints.

Image coordinates throughout: ``[x, y]`` with x to the right and y *down*, in pixels,
the centre of the top-left pixel at (0, 0) (DESIGN.md).

Pipeline (streaming: each frame is processed as it is decoded; only the per-frame
detections, a few numbers per dot, are kept):

1. :func:`detect`: threshold, connected components, then per dot the Gaussian-weighted
   centroid iterated to its fixed point with the linear correction for the weight (the
   linearised maximum-likelihood estimate of a Gaussian spot in white noise, which
   attains the Cramer-Rao bound); components holding two dots (wrists passing hips)
   are split by a two-Gaussian least-squares fit; specks are rejected.
2. Linking: constant-velocity prediction and ``scipy.optimize.linear_sum_assignment``
   frame to frame, bridging gaps of a few frames; a tracklet is ended rather than risk a
   swap when its match is ambiguous.
3. Labelling: a projected template of the thesis's walker (default Table 3 motion) is
   fitted over azimuth, gait phase (constant rhythm), scale and per-frame translation;
   each frame's dots are assigned to template joints, each tracklet takes the label
   most of its frames vote for, tracklets sharing a label never overlap in time (gap
   closing across occlusions); the left/right ambiguity of an orthographic view is
   resolved by occlusion (the side nearer the camera is hidden less often).  Tracklets
   without a clear label are left out (NaN), not guessed.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError

__all__ = [
    "TrackResult",
    "detect",
    "link",
    "label_tracks",
    "track_frames",
    "track_video",
    "track_video_result",
    "read_frames",
]

_WIN = 5  # half-width of the refinement window (px)


# --------------------------------------------------------------------------- detection
def _background(img: np.ndarray) -> tuple[float, float]:
    """Background level and noise sd (8-bit levels) from a pixel subsample."""
    sub = img[::7, ::5].ravel()
    if sub.dtype == np.uint8:
        cdf = np.cumsum(np.bincount(sub, minlength=256))
        med = float(np.searchsorted(cdf, 0.5 * cdf[-1]))
        dev = np.abs(np.arange(256) - med).astype(np.int64)
        cdev = np.cumsum(np.bincount(dev, weights=np.diff(cdf, prepend=0), minlength=256))
        mad = float(np.searchsorted(cdev, 0.5 * cdev[-1]))
    else:
        med = float(np.median(sub))
        mad = float(np.median(np.abs(sub - med)))
    sd = 1.4826 * mad
    if sd < 0.75:  # clipped or noise-free background: use the spread near the median
        lo = sub[sub <= med + 3]
        sd = float(lo.std()) if lo.size else 0.0
    return med, sd


def _gauss_centroid(pad, x, y, bg, sigma, iters=4):
    """Iterated Gaussian-weighted centroid with the weight correction (vectorised).

    ``pad`` is the frame padded by ``_WIN + 1`` px of background on each side.  For a
    spot ``A g_s(r - r0)`` and weight ``g_w(r - rk)`` the weighted centroid is
    ``(r0 w^2 + rk s^2) / (s^2 + w^2)``; solving for ``r0`` gives the update below, whose
    fixed point is ``r0`` whatever ``s`` is assumed (here ``w = s``).  Returns x, y, the
    weighted sum S and a second-moment estimate of the dot sigma.
    """
    h, w = pad.shape
    m = _WIN + 1
    off = np.arange(-_WIN, _WIN + 1)
    sw2 = sigma**2
    S = np.zeros_like(x)
    Sr = np.zeros_like(x)
    for _ in range(iters):
        ix = np.clip(np.rint(x).astype(int), -1, w - 2 * m)
        iy = np.clip(np.rint(y).astype(int), -1, h - 2 * m)
        cols = ix[:, None] + off[None, :]
        rows = iy[:, None] + off[None, :]
        patch = pad[(rows + m)[:, :, None], (cols + m)[:, None, :]].astype(np.float64) - bg
        dx = cols - x[:, None]
        dy = rows - y[:, None]
        wx = np.exp(-0.5 / sw2 * dx**2)
        wy = np.exp(-0.5 / sw2 * dy**2)
        py = np.einsum("nij,nj->ni", patch, wx)
        px = np.einsum("nij,ni->nj", patch, wy)
        S = np.einsum("ni,ni->n", py, wy)
        Sy = np.einsum("ni,ni->n", py, wy * dy)
        Sx = np.einsum("nj,nj->n", px, wx * dx)
        Sr = np.einsum("ni,ni->n", py, wy * dy**2) + np.einsum("nj,nj->n", px, wx * dx**2)
        S = np.where(np.abs(S) > 1e-9, S, 1e-9)
        x = x + 2.0 * Sx / S
        y = y + 2.0 * Sy / S
    # second moment of the weighted spot: 2 sp^2 with sp^2 = s^2 w^2 / (s^2 + w^2)
    sp2 = np.clip(0.5 * Sr / S, 0.05, 0.95 * sw2)
    sig = np.sqrt(sp2 * sw2 / (sw2 - sp2))
    return x, y, S, sig


def _fit_two(img, x0, y0, x1, y1, bg, sigma, iters=12):
    """Least-squares fit of two Gaussians of known sigma (Gauss-Newton); returns 2 points."""
    h, w = img.shape
    pad = int(np.ceil(2.5 * sigma))
    c0 = max(int(np.floor(min(x0, x1))) - pad, 0)
    c1 = min(int(np.ceil(max(x0, x1))) + pad + 1, w)
    r0 = max(int(np.floor(min(y0, y1))) - pad, 0)
    r1 = min(int(np.ceil(max(y0, y1))) + pad + 1, h)
    sub = img[r0:r1, c0:c1].astype(np.float64) - bg
    yy, xx = np.mgrid[r0:r1, c0:c1]
    xx, yy, z = xx.ravel().astype(float), yy.ravel().astype(float), sub.ravel()
    peak = max(float(z.max()), 1.0)
    p = np.array([x0, y0, peak / 2, x1, y1, peak / 2])
    s2 = sigma**2
    for _ in range(iters):
        cols, model = [], np.zeros_like(z)
        for k in range(2):
            gx, gy, a = p[3 * k], p[3 * k + 1], p[3 * k + 2]
            g = np.exp(-0.5 * ((xx - gx) ** 2 + (yy - gy) ** 2) / s2)
            model += a * g
            cols += [a * g * (xx - gx) / s2, a * g * (yy - gy) / s2, g]
        J = np.stack(cols, 1)
        r = z - model
        JTJ = J.T @ J + 1e-6 * np.eye(6)
        step = np.linalg.solve(JTJ, J.T @ r)
        step[[0, 1, 3, 4]] = np.clip(step[[0, 1, 3, 4]], -1.0, 1.0)
        p = p + step
        if np.max(np.abs(step[[0, 1, 3, 4]])) < 1e-4:
            break
    return np.array([[p[0], p[1]], [p[3], p[4]]]), p[[2, 5]]


def _split_pair(img, box, bg, threshold, sigma, amp, med_amp):
    """Two dots in one component: ``(points (2, 2), amplitudes (2,))`` or ``None``.

    Initial guesses are the two highest local maxima, or (one maximum but twice the
    brightness) the ends of the component's principal axis; then a two-Gaussian fit.
    """
    from scipy.ndimage import maximum_filter

    x0, y0, ww, hh = box
    h, w = img.shape
    m = 2
    c0, r0 = max(x0 - m, 0), max(y0 - m, 0)
    c1, r1 = min(x0 + ww + m, w), min(y0 + hh + m, h)
    sub = img[r0:r1, c0:c1].astype(np.float64) - bg
    pk = (sub == maximum_filter(sub, size=3)) & (sub > threshold)
    rr, cc = np.nonzero(pk)
    if len(rr) >= 2:
        order = np.argsort(-sub[rr, cc])[:2]
        (ya, yb), (xa, xb) = rr[order] + r0, cc[order] + c0
        if np.hypot(xa - xb, ya - yb) < 2.0 and amp < 1.45 * med_amp:
            return None
    elif amp > 1.45 * med_amp:
        rr, cc = np.nonzero(sub > threshold)
        v = sub[rr, cc]
        cov = np.cov(np.stack([cc, rr]).astype(float), aweights=np.maximum(v, 1e-6))
        evals, evecs = np.linalg.eigh(cov)
        d = np.sqrt(max(evals[1] - evals[0], 0.0)) + 0.5
        u = evecs[:, 1]
        xm = (cc * v).sum() / v.sum() + c0
        ym = (rr * v).sum() / v.sum() + r0
        xa, ya, xb, yb = xm - d * u[0], ym - d * u[1], xm + d * u[0], ym + d * u[1]
    else:
        return None
    p2, a2 = _fit_two(img, xa, ya, xb, yb, bg, sigma)
    if not (np.all(np.isfinite(p2)) and np.all(a2 > 0.3 * med_amp)):
        return None
    inside = (p2[:, 0] > x0 - 2) & (p2[:, 0] < x0 + ww + 1) & (p2[:, 1] > y0 - 2)
    if not np.all(inside & (p2[:, 1] < y0 + hh + 1)):
        return None
    return p2, a2


def detect(
    frame,
    *,
    sigma: float | None = None,
    threshold: float | None = None,
    min_area: int = 3,
    return_info: bool = False,
):
    """Sub-pixel centres of the bright dots in one frame: ``(n, 2)`` array ``[x, y]`` (px).

    ``frame``: 2D array (any numeric dtype; colour frames are averaged over channels).
    ``sigma``: dot standard deviation in px (default: measured from the dots).
    ``threshold``: binarisation level above background (default: the larger of 5 noise
    sd and 25 % of the brightest dot).  Components smaller than ``min_area`` px, or much
    fainter than the typical dot, are rejected as specks; a component whose brightness
    says it holds two dots is split into two.  ``return_info``: also return a dict with
    ``amplitude`` (per dot, 8-bit levels), ``sigma``, ``background``, ``noise_sd``.
    """
    import cv2

    img = np.asarray(frame)
    if img.ndim == 3:
        img = img.mean(axis=2) if img.shape[2] > 1 else img[..., 0]
    if img.ndim != 2 or img.size == 0:
        raise GaitfitError(f"a frame must be a 2D image, got shape {np.shape(frame)}")
    if img.dtype != np.uint8:
        img = np.asarray(img, np.float32)
    bg, nsd = _background(img)
    peak = float(img.max())
    if threshold is None:
        threshold = max(5.0 * nsd, 0.25 * (peak - bg), 3.0)
    empty = np.zeros((0, 2))
    info = {"amplitude": np.zeros(0), "sigma": np.nan, "background": bg, "noise_sd": nsd}
    if peak - bg <= threshold:
        return (empty, info) if return_info else empty
    thr_img = img if img.dtype == np.uint8 else img.astype(np.float32)
    _, bw = cv2.threshold(thr_img, bg + threshold, 255, cv2.THRESH_BINARY)
    bw = bw.astype(np.uint8, copy=False)
    contours, _ = cv2.findContours(bw, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return (empty, info) if return_info else empty
    boxes = np.array([cv2.boundingRect(c) for c in contours], float).reshape(-1, 4)
    keep = (boxes[:, 2] * boxes[:, 3] >= min_area) & (np.array([len(c) for c in contours]) > 1)
    if not keep.any():
        return (empty, info) if return_info else empty
    boxes = boxes[keep]
    ar = boxes[:, 2] * boxes[:, 3]
    x = boxes[:, 0] + 0.5 * (boxes[:, 2] - 1)
    y = boxes[:, 1] + 0.5 * (boxes[:, 3] - 1)
    sig0 = 2.0 if sigma is None else float(sigma)
    m = _WIN + 1
    padv = int(round(bg)) if img.dtype == np.uint8 else float(bg)
    pad = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=padv)
    if sigma is None:
        x, y, S, sig = _gauss_centroid(pad, x, y, bg, sig0, iters=2)
        good = S > 0.5 * np.median(S)
        sig0 = float(np.clip(np.median(sig[good]) if good.any() else 2.0, 0.5, 8.0))
        x, y, S, _ = _gauss_centroid(pad, x, y, bg, sig0, iters=2)
    else:  # known sigma (e.g. measured on the first frames of a video): one pass
        x, y, S, _ = _gauss_centroid(pad, x, y, bg, sig0, iters=3)
    # weighted sum of a single dot of peak A: A * 2 pi s^2 w^2 / (s^2 + w^2) = A pi s^2
    amp = S / (np.pi * sig0**2)
    med_amp = float(np.median(amp))
    med_area = float(np.median(ar))
    # specks: much fainter than typical
    ok = amp > 0.3 * med_amp
    pts = [np.stack([x[ok], y[ok]], 1)]
    amps = [amp[ok]]
    # merged pairs (wrists passing hips, crossing ankles): a large or bright component
    merged = ok & ((ar > 1.25 * med_area) | (amp > 1.45 * med_amp)) & (ok.sum() >= 3)
    if merged.any():
        keep_pts = ~merged[ok]
        pts = [pts[0][keep_pts]]
        amps = [amps[0][keep_pts]]
        for k in np.nonzero(merged)[0]:
            split = _split_pair(img, boxes[k].astype(int), bg, threshold, sig0, amp[k], med_amp)
            if split is None:
                pts.append(np.array([[x[k], y[k]]]))
                amps.append(amp[k : k + 1])
            else:
                pts.append(split[0])
                amps.append(split[1])
    out = np.concatenate(pts) if pts else empty
    if return_info:
        info.update(amplitude=np.concatenate(amps), sigma=sig0)
        return out, info
    return out


# --------------------------------------------------------------------------- linking
class _Linker:
    """Online frame-to-frame linker (constant-velocity prediction, gated assignment).

    A track is ended rather than risk an identity swap when its assignment is ambiguous
    (another dot nearly as close); tracks bridge up to ``max_gap`` missing frames.
    Distances in px.
    """

    def __init__(
        self,
        *,
        max_gap: int = 4,
        gate: float = 6.0,
        gate_new: float = 20.0,
        ambiguity: float = 1.5,
    ):
        self.max_gap, self.gate, self.gate_new = int(max_gap), float(gate), float(gate_new)
        self.ambiguity = float(ambiguity)
        self.pos = np.zeros((0, 2))
        self.vel = np.zeros((0, 2))
        self.last = np.zeros(0, int)
        self.nseen = np.zeros(0, int)
        self.ids = np.zeros(0, int)
        self.next_id = 0

    def step(self, t: int, dets: np.ndarray) -> np.ndarray:
        """Assign track ids to the detections of frame ``t``."""
        alive = (t - self.last) <= self.max_gap + 1
        self.pos, self.vel = self.pos[alive], self.vel[alive]
        self.last, self.nseen, self.ids = self.last[alive], self.nseen[alive], self.ids[alive]
        n, m = len(dets), len(self.pos)
        out = np.full(n, -1, int)
        self.alt = np.full(n, -1, int)
        if n and m:
            gap = (t - self.last).astype(float)
            pred = self.pos + self.vel * gap[:, None]
            cost = np.linalg.norm(pred[:, None, :] - dets[None, :, :], axis=-1)  # (m, n)
            speed = np.linalg.norm(self.vel, axis=1)
            g = np.where(
                self.nseen >= 2, self.gate + 0.3 * speed * gap + 2.0 * (gap - 1), self.gate_new
            )
            big = 1e6
            c = np.where(cost < g[:, None], cost, big)
            r, k = linear_sum_assignment(c)
            ok = c[r, k] < big
            r, k = r[ok], k[ok]
            matched = np.zeros(m, bool)
            matched[r] = True
            # ambiguous (another dot or track nearly as close): end the track rather
            # than risk a swap; the dot starts a new tracklet
            c1 = cost[r, k]
            cx = cost.copy()
            cx[r, k] = np.inf
            c2 = np.minimum(cx[r].min(axis=1, initial=np.inf), cx[:, k].min(axis=0, initial=np.inf))
            amb = c2 < c1 + self.ambiguity
            self.last[r[amb]] = -(10**9)
            r, k, c1 = r[~amb], k[~amb], c1[~amb]
            out[k] = self.ids[r]
            # another live track that found no dot but predicted this one: recorded, so
            # that labelling can give the dot to the nearer-side joint
            if (~matched).any() and len(k):
                cu = np.where(~matched[:, None], cost[:, k], np.inf)  # (m, len(k))
                cu = np.where(cu < c1[None, :] + 4.0, cu, np.inf)
                best = np.argmin(cu, axis=0)
                has = np.isfinite(cu[best, np.arange(len(k))])
                self.alt[k[has]] = self.ids[best[has]]
            g1 = gap[r][:, None]
            newv = (dets[k] - self.pos[r]) / g1
            young = (self.nseen[r] < 2)[:, None]
            self.vel[r] = np.where(young, newv, 0.7 * newv + 0.3 * self.vel[r])
            self.pos[r] = dets[k]
            self.last[r] = t
            self.nseen[r] += 1
        new = out < 0
        k = int(new.sum())
        if k:
            ids = np.arange(self.next_id, self.next_id + k)
            self.next_id += k
            out[new] = ids
            self.pos = np.concatenate([self.pos, dets[new]])
            self.vel = np.concatenate([self.vel, np.zeros((k, 2))])
            self.last = np.concatenate([self.last, np.full(k, t)])
            self.nseen = np.concatenate([self.nseen, np.ones(k, int)])
            self.ids = np.concatenate([self.ids, ids])
        return out


def link(detections: Iterable[np.ndarray], **kwargs) -> list[np.ndarray]:
    """Link per-frame detections (each ``(n, 2)`` px) into tracklets.

    Returns one integer array per frame: the tracklet id of each detection.  Keywords:
    ``max_gap`` (frames bridged), ``gate`` and ``gate_new`` (px).
    """
    lk = _Linker(**kwargs)
    return [lk.step(t, np.asarray(d, float).reshape(-1, 2)) for t, d in enumerate(detections)]


# --------------------------------------------------------------------------- template
_TEMPLATE: np.ndarray | None = None
_NPH = 360  # template phases per cycle
_MIRROR = np.array(
    [JOINT_INDEX[j.replace("r_", "#").replace("l_", "r_").replace("#", "l_")] for j in JOINTS]
)


# Fourier coefficients of the default (Table 3) walker's joints relative to Cm (torso
# units, body world axes), harmonics 0..8: rows a0, a1..a8 (cos), b1..b8 (sin), each 13
# joints x 3 axes.  Max error 3e-6 torso units; regenerate with _template_from_model().
_TEMPLATE_COEF = """
0.078963 1.098547 0 0.008712 0.499815 0.398681 0.008712 0.499815 -.398681 -.01048
-.075157 0.458726 0.028268 -.081252 -.465082 0.090459 -.607795 0.471069 0.13824
-.616045 -.47827 -.034871 -.498775 0.399907 -.034871 -.498775 -.399907 0.001187
-1.231991 0.331196 0.048985 -1.23145 -.329798 -.174597 -1.895676 0.139332 -.078295
-1.917654 -.134911
0 0 0.007811 -.044886 0 0.00049 0.044886 0 0.00049 -.205742 0.002457 -.000516
0.117544 0.005608 0.008578 -.38169 -.039981 0.007184 0.257334 0.044669 0.016979
0.011797 0 0.001029 -.011797 0 0.001029 0.303681 0.028248 0.001582 -.301429 -.03845
0.001665 0.599251 -.024733 0.000579 -.601687 -.00031 0.000571
-.019366 0.001537 0 -.008725 0.000223 -.001206 -.008725 0.000223 0.001206 0.011285
0.013264 0.019594 0.059173 0.007986 -.025995 0.061511 0.036232 -.004729 0.132063
0.031159 -.003027 0.000008 -.000007 -.000081 0.000008 -.000007 0.000081 0.066964
0.030752 0.001184 0.022623 0.031485 0.000633 0.182246 0.013158 -.00455 0.108527
0.037524 0.007355
0 0 -.001081 0.00002 0 -.00049 -.00002 0 -.00049 -.00257 -.0025 0.001323 0.003213
0.003906 0.003196 0.0006 -.011321 0.005439 0.002104 0.014291 0.008914 0 0 0 0 0 0
0.002034 0.014119 0.000143 -.000386 -.005268 0.000307 0.014656 0.039078 -.000074
-.004428 -.024529 0.000431
0.000024 -.000084 0 0.000013 -.000038 0 0.000013 -.000038 0 -.000246 0.000703
-.000451 -.000291 0.002418 0.000488 -.001346 0.002029 -.000659 -.001938 0.00523
0.001137 0 0 0 0 0 0 -.001489 0.002402 0.000084 -.00059 0.00066 -.000065 -.001354
0.00897 0.000228 -.001602 0.004082 -.000362
0 0 0 0 0 0 0 0 0 0.000057 0.000001 0.000015 -.000145 0.000111 0.000093 0.000414
0.00008 0.000115 -.000625 0.000154 0.000237 0 0 0 0 0 0 -.000424 0.000109 0.000016
0.000098 -.000003 0.00001 -.001585 0.000923 0.000063 0.000817 -.00012 0.000065
0 0 0 0 0 0 0 0 0 -.000009 -.000006 -.000006 -.000052 -.00001 0.000037 -.00004
-.000043 0.000018 -.000181 -.00007 0.000061 0 0 0 0 0 0 -.000063 -.000034 0 -.000008
-.000007 0 -.000337 -.000037 0.00002 -.000101 -.000063 -.000017
0 0 0 0 0 0 0 0 0 0 0.000001 -.000001 -.000006 -.000004 0.000001 -.000003 0.000008
-.000003 -.000014 -.000021 -.000005 0 0 0 0 0 0 -.000004 -.00001 0 0 0.000001 0
-.000036 -.000049 0.000002 0 0.000021 0
0 0 0 0 0 0 0 0 0 0 0 0 0 -.000001 0 0.000001 0 0.000001 0.000001 -.000005 -.000002
0 0 0 0 0 0 0.000001 -.000001 0 0 0 0 0.000001 -.00001 0 0.000002 -.000002 0
0 0 0.02602 0 -.009494 0.011844 0 0.009494 0.011844 -.01144 -.008668 0.0109 0.020374
0.008813 0.00965 -.05431 -.014681 -.013306 0.068267 0.01546 -.014054 0 0.003002
0.003743 0 -.003002 0.003743 0.073218 0.005006 -.031989 -.006742 -.005838 -.032173
0.305716 -.067455 -.080846 -.183198 0.028431 -.079068
-.001464 0 0 -.000666 0 0 -.000666 0 0 -.002839 0.001008 -.004866 -.007955 0.000319
0.005619 -.009653 0.006629 -.006452 -.015636 0.005072 0.007172 0.000055 0 0 0.000055
0 0 -.008367 0.013627 0.000447 -.005818 0.000339 -.0014 -.008956 0.066123 0.000457
-.013816 0.039357 -.002587
0 0 -.000023 0 0 -.000016 0 0 -.000016 0.000942 0.000082 0.000097 0.000137 0.000938
-.000966 0.003048 -.000254 -.000379 -.000461 0.002911 -.000831 0 0 0 0 0 0 -.001856
0.001659 0.001649 0.001032 0.001188 0.001242 -.002508 0.019411 0.004684 0.006522
-.007059 0.004167
0 0 0 0 0 0 0 0 0 -.000015 -.000216 0.000048 0.000002 -.000496 -.000021 -.000007
-.000862 0.000062 -.000206 -.00102 -.000064 0 0 0 0 0 0 -.000476 -.000357 0.000315
0.000137 -.000299 -.000094 -.004535 -.000118 0.000879 -.002022 -.001645 -.000422
0 0 -.000001 0 0 0 0 0 0 -.000011 0.000018 -.000013 -.000009 0.000024 0.000019
-.000071 0.000096 -.000047 -.000029 -.00002 0.000043 0 0 0 0 0 0 -.000031 -.000103
0.000041 -.00004 0.00002 0 -.000884 -.000444 0.000201 0.000116 0.000434 0.000052
0 0 0 0 0 0 0 0 0 0.000003 0 0.000004 0.00001 0.000002 -.000014 0.000032 0.000004
0.000009 0.00004 0 -.000028 0 0 0 0 0 0 0.000012 -.000012 -.000003 0.000006 0.000002
0.000002 0 -.000198 0.000001 0.000078 -.000065 0.000012
0 0 0 0 0 0 0 0 0 0 0 0 0.000001 0 0.000001 -.000003 -.000004 0.000001 0.000002 0
0.000002 0 0 0 0 0 0 0.000003 0 -.000002 0 -.000001 0 0.000022 -.00003 -.000006
-.000015 -.000001 -.000004
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0.000001 0 0 0.000002 0 0 0 0 0 0 0 0 0 0 0 0 0
0.000007 0 -.000001 0.000001 0.000002 0
"""
_NHARM = 8


def _template_from_model() -> np.ndarray:
    """``(17, 13, 3)`` Fourier coefficients computed from :func:`gaitfit.model.body_joints`
    (JAX); used to (re)generate ``_TEMPLATE_COEF`` and by the tests to check it."""
    import jax

    from ..core.params import WalkerParams
    from ..model.walker import body_joints

    phis = np.arange(_NPH) / _NPH
    p = WalkerParams()
    t3 = np.asarray(jax.vmap(lambda f: body_joints(p, f))(phis), float)
    F = np.fft.rfft(t3, axis=0) / _NPH
    k = _NHARM
    return np.concatenate([F[:1].real, 2 * F[1 : k + 1].real, -2 * F[1 : k + 1].imag])


def _template3d() -> np.ndarray:
    """``(360, 13, 3)`` joints of the default (Table 3) walker relative to Cm, torso units,
    body world axes (x forward, y up, z right), one row per degree of gait phase; from the
    stored Fourier coefficients (numpy only, no JAX at track time)."""
    global _TEMPLATE
    if _TEMPLATE is None:
        c = np.array(_TEMPLATE_COEF.split(), float).reshape(2 * _NHARM + 1, 13, 3)
        ang = 2 * np.pi * np.outer(np.arange(_NPH) / _NPH, np.arange(1, _NHARM + 1))
        _TEMPLATE = (
            c[0]
            + np.einsum("pk,kjc->pjc", np.cos(ang), c[1 : _NHARM + 1])
            + np.einsum("pk,kjc->pjc", np.sin(ang), c[_NHARM + 1 :])
        )
    return _TEMPLATE


def _basis(az_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Image right and down unit vectors (world) of an orthographic camera at elevation 0."""
    a = np.deg2rad(az_deg)
    return np.array([np.cos(a), 0.0, -np.sin(a)]), np.array([0.0, -1.0, 0.0])


def _template2d(az_deg: float) -> np.ndarray:
    """``(360, 13, 2)`` template image offsets (torso units, y down) at ``az_deg``."""
    t3 = _template3d()
    r, d = _basis(az_deg)
    return np.stack([t3 @ r, t3 @ d], axis=-1)


def _masked_median(v, w):
    """Median over axis -2 of ``v (..., n, 2)`` where ``w (..., n)``; 0 where none."""
    vs = np.sort(np.where(w[..., None], v, np.nan), axis=-2)  # NaN sort last
    k = w.sum(axis=-1)
    lo = np.maximum((k - 1) // 2, 0)[..., None, None]
    hi = np.maximum(k // 2, 0)[..., None, None]
    lo = np.broadcast_to(lo, vs.shape[:-2] + (1, 2))
    hi = np.broadcast_to(hi, vs.shape[:-2] + (1, 2))
    med = 0.5 * (np.take_along_axis(vs, lo, -2) + np.take_along_axis(vs, hi, -2))[..., 0, :]
    return np.where((k > 0)[..., None], med, 0.0)


def _pad(dets, frames, keep=None):
    """Detections of ``frames`` as a padded ``(F, n, 2)`` array and an ``(F, n)`` mask;
    ``keep(t)``: optional per-frame boolean selection of the detections."""
    sel = [dets[t] if keep is None else dets[t][keep(t)] for t in frames]
    n = max((len(d) for d in sel), default=0)
    D = np.zeros((len(sel), max(n, 1), 2))
    M = np.zeros((len(sel), max(n, 1)), bool)
    for i, d in enumerate(sel):
        D[i, : len(d)] = d
        M[i, : len(d)] = True
    return D, M


def _align(D, M, T, cap):
    """Chamfer cost of detections against templates, batched over frames.

    ``D (F, n, 2)`` detections with mask ``M (F, n)``; ``T (F or 1, P, 13, 2)`` templates;
    all in torso units.  Each template is translated (median alignment, then three
    robust refinements).  Returns cost ``(F, P)`` and translation ``(F, P, 2)``.
    """
    shift = _masked_median(D, M)[:, None, :] - np.median(T, axis=-2)  # (F, P, 2)
    Dx, Dy = D[:, None, None, :, 0], D[:, None, None, :, 1]
    inval = ~M[:, None, None, :]
    cap2 = cap * cap
    for it in range(4):
        Tt = T + shift[..., None, :]
        dx = Dx - Tt[..., :, None, 0]  # (F, P, 13, n)
        dy = Dy - Tt[..., :, None, 1]
        d2 = dx * dx + dy * dy
        d2[np.broadcast_to(inval, d2.shape)] = np.inf
        if it == 3:
            break
        nn = np.argmin(d2, axis=-2)[..., None, :]  # nearest joint per detection
        res = np.stack(
            [np.take_along_axis(dx, nn, -2)[..., 0, :], np.take_along_axis(dy, nn, -2)[..., 0, :]],
            axis=-1,
        )  # (F, P, n, 2)
        w = np.take_along_axis(d2, nn, -2)[..., 0, :] < cap2
        shift = shift + _masked_median(res, w)
    d = np.sqrt(np.minimum(d2, cap2))
    nv = np.maximum(M.sum(axis=1), 1)[:, None]
    cost = (d.min(axis=-2) * M[:, None, :]).sum(axis=-1) / nv + d.min(axis=-1).mean(axis=-1)
    return cost, shift


def _chunks(n, size):
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


class TrackResult(NamedTuple):
    """Output of :func:`track_frames`.

    Attributes:
        trajectory: labelled 2D image trajectory (13 canonical joints, px, y down, NaN =
            not seen or not labelled).
        confidence: ``{joint: 0..1}`` confidence of each label (share of the joint's
            frames whose dot the template fit also assigned to it, times the left/right
            confidence); 0 for a joint never labelled.
        azimuth_deg: fitted viewing azimuth (0 = right side, 90 = front).
        period_frames: fitted gait period in frames.
        n_tracklets: tracklets produced by linking (before labelling).
        n_tracks: labelled joints with at least one position (13 for a full walker).
        detections: per-frame ``(n, 2)`` detections (px).
        tracklet_ids: per-frame tracklet id of each detection.
        labels: ``{tracklet id: joint index}`` of the labelled tracklets.
    """

    trajectory: Trajectory
    confidence: dict
    azimuth_deg: float
    period_frames: float
    n_tracklets: int
    n_tracks: int
    detections: list
    tracklet_ids: list
    labels: dict


def _fit_view(D, M):
    """Azimuth (deg) minimising the template cost on the sample frames ``D``, ``M``:
    a 15-deg grid on every other frame and 24 phases, then 2.5-deg steps, 36 phases."""

    def score(az_list, D, M, every):
        out = []
        for az in az_list:
            c, _ = _align(D, M, _template2d(az)[None, ::every], 0.3)
            out.append(c.min(axis=1).sum())
        return np.array(out)

    coarse = np.arange(0.0, 360.0, 15.0)
    best = coarse[np.argmin(score(coarse, D[::2], M[::2], 15))]
    fine = best + np.arange(-10.0, 10.1, 2.5)
    return float(fine[np.argmin(score(fine, D, M, 10))] % 360.0)


def _fit_rhythm(D, M, tt, az):
    """Per-frame phase at ``az`` on frames ``tt``, then a constant rhythm
    ``phi_t = phi0 + f t`` (cycles, f in cycles per frame)."""
    T = _template2d(az)[None, ::10]  # 36 phases
    cs = [_align(D[s], M[s], T, 0.3)[0] for s in _chunks(len(D), 32)]
    c = np.concatenate(cs) if cs else np.zeros((0, 36))
    k = np.argmin(c, axis=1)
    ph = k / 36.0
    wt = np.maximum(np.partition(c, 3, axis=1)[:, 3] - c[np.arange(len(c)), k], 1e-3)
    tt = np.asarray(tt, float)
    n_frames = tt.max() + 1
    # doubled angle: robust to the left/right (half-cycle) ambiguity of a side view
    periods = np.exp(np.linspace(np.log(8.0), np.log(max(16.0, 4.0 * n_frames)), 3000))
    f = 1.0 / periods
    zph = wt * np.exp(4j * np.pi * ph)
    z = zph @ np.exp(-4j * np.pi * np.outer(tt, f))
    fbest = f[np.argmax(np.abs(z))]
    fine = fbest * (1 + np.linspace(-0.02, 0.02, 201))
    z = zph @ np.exp(-4j * np.pi * np.outer(tt, fine))
    kb = int(np.argmax(np.abs(z)))
    fbest = fine[kb]
    phi0 = np.angle(z[kb]) / (4 * np.pi)
    # choose phi0 or phi0 + 1/2 by template cost
    Tf = _template2d(az)
    sub = np.arange(0, len(tt), max(1, len(tt) // 40))
    costs = []
    for off in (0.0, 0.5):
        kk = np.rint((phi0 + off + fbest * tt[sub]) % 1.0 * _NPH).astype(int) % _NPH
        costs.append(_align(D[sub], M[sub], Tf[kk][:, None], 0.3)[0].sum())
    phi0 = phi0 + (0.5 if costs[1] < costs[0] else 0.0)
    return float(phi0), float(fbest)


def label_tracks(dets, ids, *, fps: float = 30.0):
    """Label tracklets as joints.  Returns ``(labels, confidence, azimuth, period)``.

    ``dets``/``ids``: per-frame detections (px) and tracklet ids from :func:`link`;
    ``labels`` maps tracklet id to joint index, ``confidence`` is ``(13,)`` in 0..1,
    azimuth in degrees, period in frames.
    """
    lab = _label(dets, ids)
    return lab["labels"], lab["confidence"], lab["azimuth"], 1.0 / lab["f"]


def _label(dets, ids):
    """View, rhythm and tracklet labels; a dict (see :func:`label_tracks`) that also holds
    the per-frame template model used to label stray detections (:func:`_fill`)."""
    n_frames = len(dets)
    nid = int(max((i.max() for i in ids if len(i)), default=-1)) + 1
    lengths = np.bincount(np.concatenate([i for i in ids] + [np.zeros(0, int)]), minlength=nid)
    # scale: vertical extent of the figure vs the template's (head to lowest ankle)
    step = max(1, n_frames // 400)
    ext = []
    for t in range(0, n_frames, step):
        D = dets[t][lengths[ids[t]] >= 5]
        if len(D) >= 5:
            ext.append(np.ptp(D[:, 1]))
    if not ext:
        raise GaitfitError("no frame has 5 or more persistent dots; is this a point-light walker?")
    t3 = _template3d()
    text = float(np.median(t3[:, 0, 1] - t3[:, [11, 12], 1].min(axis=1)))
    scale = float(np.median(ext)) / text
    # view: 24 frames spread over the video, persistent dots only
    sample = np.unique(np.linspace(0, n_frames - 1, min(n_frames, 24)).astype(int))
    D, M = _pad(dets, sample, lambda t: lengths[ids[t]] >= 5)
    good = M.sum(axis=1) >= 4
    if not good.any():
        raise GaitfitError("too few frames with dots to find the gait; track a longer video")
    az = _fit_view(D[good] / scale, M[good])
    # rhythm: all frames of a short video, else 5 runs of 30 consecutive frames spread
    # over it (dense runs: no aliasing in the period search)
    if n_frames <= 150:
        tt = np.arange(n_frames)
    else:
        starts = np.linspace(0, n_frames - 30, 5).astype(int)
        tt = np.unique((starts[:, None] + np.arange(30)).ravel())
    D, M = _pad(dets, tt, lambda t: lengths[ids[t]] >= 3)
    good = M.sum(axis=1) >= 4
    if good.sum() < 3:
        raise GaitfitError("too few frames with dots to find the gait; track a longer video")
    phi0, f = _fit_rhythm(D[good] / scale, M[good], tt[good], az)
    votes, Tt, phase = _vote(dets, ids, nid, scale, az, phi0, f)
    labels, conf = _assign(votes, lengths, ids, n_frames)
    # left/right: the side nearer the camera is hidden less often
    pres = np.zeros(13)
    for k, j in labels.items():
        pres[j] += lengths[k]
    pairs_r = [JOINT_INDEX[j] for j in JOINTS if j.startswith("r_")]
    pairs_l = _MIRROR[pairs_r]
    pr, pl = pres[pairs_r].sum(), pres[pairs_l].sum()
    c = np.cos(np.deg2rad(az))
    swap = False
    if abs(c) > 0.3:
        near_is_r = c > 0
        asym = (pr - pl) / max(pr + pl, 1.0)
        if (asym < 0) == near_is_r and asym != 0:
            swap = True
        lr_conf = float(np.clip(0.5 + 10.0 * abs(asym), 0.5, 1.0))
    else:
        swap = bool(np.sin(np.deg2rad(az)) < 0)  # front/back: assume facing the camera
        lr_conf = 0.75
    if swap:
        labels = {k: int(_MIRROR[j]) for k, j in labels.items()}
        conf = conf[_MIRROR]
        Tt = Tt[:, _MIRROR]
        az = (-az) % 360.0
    conf = conf * np.where(np.arange(13) == 0, 1.0, lr_conf)
    return dict(labels=labels, confidence=conf, azimuth=az, f=f, model=Tt, phase=phase, scale=scale)


def _vote(dets, ids, nid, scale, az, phi0, f):
    """Per-frame assignment of dots to template joints.

    Returns votes ``(tracklets, 13)``, the fitted template of every frame ``(frames, 13,
    2)`` (px, at the frame's smoothed phase, translated to its dots) and that phase
    (cycles, ``(frames,)``).
    """
    n_frames = len(dets)
    Tf = _template2d(az)
    cap = 0.25 * scale
    tt = np.arange(n_frames)
    k0 = np.rint((phi0 + f * tt) % 1.0 * _NPH).astype(int) % _NPH
    loc = np.arange(-6, 7, 3)  # local phase refinement (deg)
    best = np.zeros(n_frames)
    shift = np.zeros((n_frames, 2))
    for s in _chunks(n_frames, 128):
        D, M = _pad(dets, tt[s])
        ks = (k0[s, None] + loc) % _NPH
        c, sh = _align(D / scale, M, Tf[ks], 0.3)
        b = np.argmin(c, axis=1)
        best[s] = loc[b]
        shift[s] = sh[np.arange(len(b)), b]
    # a smooth phase (the rhythm may drift): running mean of the per-frame refinements
    from scipy.ndimage import uniform_filter1d

    counts = np.array([len(d) for d in dets])
    off = uniform_filter1d(np.where(counts >= 4, best, 0.0), 31, mode="nearest")
    phase = phi0 + f * tt + off / _NPH
    kp = np.rint(phase % 1.0 * _NPH).astype(int) % _NPH
    kb = (k0 + best.astype(int)) % _NPH
    Tt = Tf[kb] * scale + shift[:, None, :] * scale  # (frames, 13, 2) px
    votes = np.zeros((nid, 13))
    for t in range(n_frames):
        D = dets[t]
        if len(D) == 0:
            continue
        d = np.linalg.norm(D[:, None, :] - Tt[t][None, :, :], axis=-1)  # (n, 13)
        aug = np.concatenate([d, np.full((len(D), len(D)), cap)], axis=1)
        r, cidx = linear_sum_assignment(aug)
        m = cidx < 13
        np.add.at(votes, (ids[t][r[m]], cidx[m]), 1.0)
    return votes, (Tf[kp] + shift[:, None, :]) * scale, phase


def _fill(dets, lab, model, phase, *, nharm=4, gate=(3.0, 8.0), reject=2.0):
    """Label stray detections (of tracklets too short to vote) against a periodic model.

    ``lab``: per-frame joint index of each detection (-1 = unlabelled), updated in place.
    The model of joint j in frame t is the template ``model[t, j]`` (px) plus a residual
    that is a Fourier series (``nharm`` harmonics) in the gait phase ``phase[t]``, fitted
    to the labelled positions, plus a per-frame translation; each frame's unlabelled dots
    go to its empty joints by Hungarian assignment within a gate of
    ``clip(1.5 + 4 sd, *gate)`` px (sd: the joint's robust residual sd).  Joints with too
    few labelled frames are not filled.
    """
    n = len(dets)
    L = np.full((n, 13, 2), np.nan)
    for t in range(n):
        ok = lab[t] >= 0
        L[t, lab[t][ok]] = dets[t][ok]
    ang = 2 * np.pi * np.outer(phase, np.arange(1, nharm + 1))
    B = np.concatenate([np.ones((n, 1)), np.cos(ang), np.sin(ang)], axis=1)  # (n, 2K+1)
    have = np.isfinite(L[..., 0])
    fit = have.sum(axis=0) >= max(12, 3 * B.shape[1])
    delta = np.zeros((n, 2))
    R = np.zeros((n, 13, 2))
    sd = np.full(13, np.inf)
    for _ in range(2):
        Y = L - model - delta[:, None, :]
        for j in np.nonzero(fit)[0]:
            v = have[:, j]
            w = v.copy()
            for _ in range(2):
                coef = np.linalg.lstsq(B[w], Y[w, j], rcond=None)[0]
                e = np.linalg.norm(Y[v, j] - B[v] @ coef, axis=1)
                mad = 1.4826 * np.median(e) + 0.1
                w = v.copy()
                w[v] = e < 3.0 * mad + 0.5
            R[:, j] = B @ coef
            sd[j] = mad
        P = model + R
        dd = L - P
        cnt = have.sum(axis=1)
        med = (
            np.nanmedian(np.where(have[..., None], dd, np.nan), axis=1) if have.any() else dd[:, 0]
        )
        delta = np.where((cnt >= 3)[:, None], np.nan_to_num(med), 0.0)
    P = model + R + delta[:, None, :]
    g = np.clip(1.5 + 4.0 * sd, *gate)
    # labels far off the model (a tracklet that wandered onto another dot): withdrawn
    far = have & fit[None, :] & (np.linalg.norm(L - P, axis=-1) > reject * g[None, :])
    for t in np.nonzero(far.any(axis=1))[0]:
        lab[t][np.isin(lab[t], np.nonzero(far[t])[0])] = -1
        have[t, far[t]] = False
    for t in range(n):
        free = np.nonzero(lab[t] < 0)[0]
        empty = np.nonzero(fit & ~have[t])[0]
        if not len(free) or not len(empty):
            continue
        d = np.linalg.norm(dets[t][free, None, :] - P[t, empty][None], axis=-1)
        big = 1e6
        c = np.where(d < g[empty][None, :], d, big)
        r, k = linear_sum_assignment(c)
        ok = c[r, k] < big
        lab[t][free[r[ok]]] = empty[k[ok]]
    return lab


def _assign(votes, lengths, ids, n_frames):
    """Tracklet -> joint, greedy by votes; tracklets sharing a joint never overlap."""
    nid = len(lengths)
    span = np.zeros((nid, 2), int)
    span[:, 0] = n_frames
    span[:, 1] = -1
    for t, i in enumerate(ids):
        if len(i):
            span[i, 0] = np.minimum(span[i, 0], t)
            span[i, 1] = np.maximum(span[i, 1], t)
    occ = np.zeros((n_frames, 13), bool)
    tt = np.concatenate([np.full(len(i), t) for t, i in enumerate(ids)] + [np.zeros(0, int)])
    kk = np.concatenate(list(ids) + [np.zeros(0, int)]).astype(int)
    order_k = np.argsort(kk, kind="stable")
    bounds = np.searchsorted(kk[order_k], np.arange(nid + 1))
    frames_of = [tt[order_k[bounds[k] : bounds[k + 1]]] for k in range(nid)]
    labels = {}
    cand = np.argwhere(votes >= np.maximum(2.0, 0.5 * lengths[:, None]))
    order = np.argsort(-votes[cand[:, 0], cand[:, 1]], kind="stable")
    good = np.zeros(13)
    for k, j in cand[order]:
        if k in labels or lengths[k] < 2 or (lengths[k] == 2 and votes[k, j] < 2):
            continue
        fr = frames_of[k]
        if occ[fr, j].any():
            continue
        occ[fr, j] = True
        labels[int(k)] = int(j)
        good[j] += votes[k, j]
    tot = np.zeros(13)
    for k, j in labels.items():
        tot[j] += lengths[k]
    conf = np.where(tot > 0, good / np.maximum(tot, 1), 0.0)
    return labels, conf


# --------------------------------------------------------------------------- drivers
def _progress(it, total, progress):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, unit="frame", desc="track", leave=False)


def track_frames(frames: Iterable, fps: float, *, progress=None, sigma=None) -> TrackResult:
    """Track an iterable of frames (2D arrays) at ``fps`` Hz; frames are consumed one by
    one and not kept.  Returns a :class:`TrackResult` (image coordinates, px, y down)."""
    if not (np.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps must be a positive number, got {fps}")
    lk = _Linker()
    dets, ids, alts = [], [], []
    sig = sigma
    for t, fr in enumerate(frames):
        if sig is None:  # measure the dot size on the first frame with dots, then fix it
            d, info = detect(fr, return_info=True)
            if len(d) >= 3:
                sig = info["sigma"]
        else:
            d = detect(fr, sigma=sig)
        dets.append(d)
        ids.append(lk.step(t, d))
        alts.append(lk.alt)
    n = len(dets)
    if n == 0:
        raise GaitfitError("the video has no frames; check the file")
    counts = np.array([len(d) for d in dets])
    if counts.max() == 0:
        raise GaitfitError(
            "no dots found in any frame; is this a point-light video (white dots on black)?"
        )
    if np.median(counts) < 5:
        raise GaitfitError(
            f"only {int(np.median(counts))} dots per frame (median); a point-light walker "
            "needs at least 5 visible joints to be labelled"
        )
    lab = _label(dets, ids)
    labels, conf, az = lab["labels"], lab["confidence"], lab["azimuth"]
    period = 1.0 / lab["f"]
    c = np.cos(np.deg2rad(az))
    far = "l_" if c > 0.3 else ("r_" if c < -0.3 else None)
    nid = int(max((i.max() for i in ids if len(i)), default=-1)) + 1
    lut = np.full(nid + 1, -1)  # tracklet id -> joint (-1: none; index nid: no alt)
    for k, j in labels.items():
        lut[k] = j
    per_det = []
    for t in range(n):
        j = lut[ids[t]] if len(ids[t]) else np.zeros(0, int)
        if far and len(j):
            ja = lut[np.where(alts[t] >= 0, alts[t], nid)]
            # one dot where two were predicted: the far one is the hidden one
            far_j = np.array([JOINTS[x].startswith(far) if x >= 0 else False for x in ja])
            flip = (j >= 0) & (ja >= 0) & (ja == _MIRROR[np.maximum(j, 0)]) & far_j
            j = np.where(flip, ja, j)
        per_det.append(j.copy())
    per_det = _fill(dets, per_det, lab["model"], lab["phase"])
    pos = np.full((n, 13, 2), np.nan)
    for t in range(n):
        ok = per_det[t] >= 0
        pos[t, per_det[t][ok]] = dets[t][ok]
    traj = Trajectory.from_array(pos, fps=float(fps), units="px", coords="image")
    nt = int(np.any(np.isfinite(pos[..., 0]), axis=0).sum())
    return TrackResult(
        trajectory=traj,
        confidence={j: float(conf[i]) for i, j in enumerate(JOINTS)},
        azimuth_deg=float(az),
        period_frames=float(period),
        n_tracklets=int(max((i.max() for i in ids if len(i)), default=-1)) + 1,
        n_tracks=nt,
        detections=dets,
        tracklet_ids=ids,
        labels=labels,
    )


@contextlib.contextmanager
def _quiet_stderr():
    """Silence file descriptor 2 while OpenCV parses a container: its AVI/FFmpeg readers
    print diagnostics of their own that the error contract does not allow."""
    try:
        fd = os.dup(2)
    except OSError:  # pragma: no cover - no stderr at all
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(fd, 2)
    finally:
        os.close(fd)


def _open_capture(path):
    import cv2

    with _quiet_stderr():
        return cv2.VideoCapture(str(path))


def read_frames(path) -> Iterator[np.ndarray]:
    """Decode a video file frame by frame as 2D uint8 arrays (grey)."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise GaitfitError(f"video {str(path)!r} not found; check the path")
    cap = _open_capture(p)
    if not cap.isOpened():
        raise GaitfitError(f"{p.name} is not a video OpenCV can open; convert it to MP4 or AVI")
    # a grey stream (FFV1/raw Y800, as gaitfit render writes) is read as is, without the
    # grey -> BGR -> grey round trip (3x faster decoding)
    pix = int(cap.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT) or 0)
    if pix > 0 and pix.to_bytes(4, "little") in (b"Y800", b"GREY", b"Y8  ", b"GRAY"):
        cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
    try:
        first = True
        while True:
            ok, fr = cap.read()
            if not ok:
                if first:
                    raise GaitfitError(
                        f"{p.name} has no decodable frames (empty video or unreadable codec); "
                        "re-encode it (e.g. ffmpeg -c:v mjpeg)"
                    )
                return
            first = False
            if fr.ndim == 3:
                fr = cv2.cvtColor(fr, cv2.COLOR_BGR2GRAY)
            yield fr
    finally:
        cap.release()


def _video_info(path) -> tuple[float, int]:
    import cv2

    cap = _open_capture(path)
    try:
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
    finally:
        cap.release()
    return (fps if np.isfinite(fps) and fps > 0 else 30.0), n


def track_video_result(path, *, progress=None, sigma=None) -> TrackResult:
    """Track a video file; returns the full :class:`TrackResult`."""
    frames = read_frames(path)
    first = next(frames)  # raises GaitfitError for bad files
    fps, n = _video_info(path)

    def chain():
        yield first
        yield from frames

    return track_frames(_progress(chain(), n or None, progress), fps, sigma=sigma)


def track_video(path, *, progress=None) -> Trajectory:
    """Track a point-light video: labelled 2D joints (px, x right, y down), fps of the
    video, NaN where a joint was not seen or could not be labelled."""
    return track_video_result(path, progress=progress).trajectory
