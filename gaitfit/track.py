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

import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from .errors import GaitfitError
from .trajectory import JOINT_INDEX, JOINTS, Trajectory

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
    x, y, S, sig = _gauss_centroid(pad, x, y, bg, sig0, iters=2)
    if sigma is None:
        good = S > 0.5 * np.median(S)
        sig0 = float(np.clip(np.median(sig[good]) if good.any() else 2.0, 0.5, 8.0))
    x, y, S, _ = _gauss_centroid(pad, x, y, bg, sig0, iters=2)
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
            refused = []
            matched = np.zeros(m, bool)
            matched[r] = True
            for tr, di in zip(r, k, strict=True):
                c1 = cost[tr, di]
                others_d = np.delete(cost[tr], di)
                others_t = np.delete(cost[:, di], tr)
                c2 = min(others_d.min(initial=np.inf), others_t.min(initial=np.inf))
                if c2 < c1 + self.ambiguity:
                    # ambiguous (another dot or track nearly as close): end the track
                    # rather than risk a swap; the dot starts a new tracklet
                    refused.append(tr)
                    continue
                out[di] = self.ids[tr]
                # another live track that found no dot but predicted this one: recorded,
                # so that labelling can give the dot to the nearer-side joint
                rival = np.nonzero(~matched & (cost[:, di] < c1 + 4.0))[0]
                if rival.size:
                    self.alt[di] = self.ids[rival[np.argmin(cost[rival, di])]]
                newv = (dets[di] - self.pos[tr]) / gap[tr]
                self.vel[tr] = newv if self.nseen[tr] < 2 else 0.7 * newv + 0.3 * self.vel[tr]
                self.pos[tr] = dets[di]
                self.last[tr] = t
                self.nseen[tr] += 1
            if refused:
                self.last[np.array(refused)] = -(10**9)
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


def _template3d() -> np.ndarray:
    """``(360, 13, 3)`` joints of the default (Table 3) walker relative to Cm, torso units,
    body world axes (x forward, y up, z right), one row per degree of gait phase."""
    global _TEMPLATE
    if _TEMPLATE is None:
        import jax

        from .model import body_joints
        from .params import WalkerParams

        phis = np.arange(_NPH) / _NPH
        p = WalkerParams()
        _TEMPLATE = np.asarray(jax.jit(jax.vmap(lambda f: body_joints(p, f)))(phis), float)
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


def _align_cost(D, T, cap):
    """Chamfer cost of detections ``D (n, 2)`` against templates ``T (..., 13, 2)``.

    Both in torso units.  The template is translated (median alignment, then two
    robust refinements); returns cost ``(...)`` and translation ``(..., 2)``.
    """
    shift = np.median(D, axis=0) - np.median(T, axis=-2)  # (..., 2)
    for _ in range(3):
        Tt = T + shift[..., None, :]
        d = np.linalg.norm(Tt[..., :, None, :] - D[None, :, :], axis=-1)  # (..., 13, n)
        nn = np.argmin(d, axis=-2)  # nearest template joint per detection (..., n)
        res = D - np.take_along_axis(Tt, nn[..., None], axis=-2)  # (..., n, 2)
        dn = np.take_along_axis(d, nn[..., None, :], axis=-2)[..., 0, :]
        w = dn < cap
        upd = _masked_median(res, w)
        shift = shift + np.where(np.isfinite(upd), upd, 0.0)
    Tt = T + shift[..., None, :]
    d = np.minimum(np.linalg.norm(Tt[..., :, None, :] - D[None, :, :], axis=-1), cap)
    cost = d.min(axis=-1).mean(axis=-1) + d.min(axis=-2).mean(axis=-1)
    return cost, shift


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


def _fit_view(dets, ids, lengths, scale, sample):
    """Search azimuth (deg) on sample frames; returns the best azimuth."""
    cap = 0.3

    def score(az_list):
        out = []
        for az in az_list:
            T = _template2d(az)[::10]  # 36 phases
            tot = 0.0
            for t in sample:
                D = dets[t][lengths[ids[t]] >= 5] / scale
                if len(D) < 4:
                    continue
                c, _ = _align_cost(D, T, cap)
                tot += c.min()
            out.append(tot)
        return np.array(out)

    coarse = np.arange(0.0, 360.0, 15.0)
    best = coarse[np.argmin(score(coarse))]
    fine = best + np.arange(-10.0, 10.1, 2.5)
    return float(fine[np.argmin(score(fine))] % 360.0)


def _fit_rhythm(dets, ids, lengths, scale, az, n_frames):
    """Per-frame phase at ``az``, then a constant rhythm ``phi_t = phi0 + f t``."""
    T = _template2d(az)[::5]  # 72 phases
    cap = 0.3
    frames = np.arange(n_frames)
    step = max(1, n_frames // 300)
    ph, tt, wt = [], [], []
    for t in frames[::step]:
        D = dets[t][lengths[ids[t]] >= 3] / scale
        if len(D) < 4:
            continue
        c, _ = _align_cost(D, T, cap)
        k = int(np.argmin(c))
        ph.append(k / 72.0)
        tt.append(t)
        wt.append(max(np.partition(c, 3)[3] - c[k], 1e-3))
    if len(ph) < 3:
        raise GaitfitError("too few frames with dots to find the gait; track a longer video")
    ph, tt, wt = np.array(ph), np.array(tt, float), np.array(wt)
    # doubled angle: robust to the left/right (half-cycle) ambiguity of a side view
    periods = np.exp(np.linspace(np.log(8.0), np.log(max(16.0, 4.0 * n_frames)), 3000))
    f = 1.0 / periods
    z = (wt * np.exp(4j * np.pi * ph)) @ np.exp(-4j * np.pi * np.outer(tt, f))
    fbest = f[np.argmax(np.abs(z))]
    fine = fbest * (1 + np.linspace(-0.02, 0.02, 201))
    z = (wt * np.exp(4j * np.pi * ph)) @ np.exp(-4j * np.pi * np.outer(tt, fine))
    kb = int(np.argmax(np.abs(z)))
    fbest = fine[kb]
    phi0 = np.angle(z[kb]) / (4 * np.pi)
    # choose phi0 or phi0 + 1/2 by template cost
    Tf = _template2d(az)
    costs = []
    for off in (0.0, 0.5):
        tot = 0.0
        for t in tt[:: max(1, len(tt) // 40)].astype(int):
            D = dets[t][lengths[ids[t]] >= 3] / scale
            if len(D) < 4:
                continue
            k = int(np.rint((phi0 + off + fbest * t) % 1.0 * _NPH)) % _NPH
            c, _ = _align_cost(D, Tf[k], cap)
            tot += float(c)
        costs.append(tot)
    phi0 = phi0 + (0.5 if costs[1] < costs[0] else 0.0)
    return float(phi0), float(fbest)


def label_tracks(dets, ids, *, fps: float = 30.0):
    """Label tracklets as joints.  Returns ``(labels, confidence, azimuth, period)``.

    ``dets``/``ids``: per-frame detections (px) and tracklet ids from :func:`link`.
    """
    n_frames = len(dets)
    nid = int(max((i.max() for i in ids if len(i)), default=-1)) + 1
    lengths = np.bincount(np.concatenate([i for i in ids] + [np.zeros(0, int)]), minlength=nid)
    # scale: vertical extent of the figure vs the template's (head to lowest ankle)
    ext = []
    for t in range(n_frames):
        D = dets[t][lengths[ids[t]] >= 5]
        if len(D) >= 5:
            ext.append(np.ptp(D[:, 1]))
    if not ext:
        raise GaitfitError("no frame has 5 or more persistent dots; is this a point-light walker?")
    t3 = _template3d()
    text = float(np.median(t3[:, 0, 1] - t3[:, [11, 12], 1].min(axis=1)))
    scale = float(np.median(ext)) / text
    sample = np.linspace(0, n_frames - 1, min(n_frames, 24)).astype(int)
    az = _fit_view(dets, ids, lengths, scale, sample)
    phi0, f = _fit_rhythm(dets, ids, lengths, scale, az, n_frames)
    votes, az, phi0 = _vote(dets, ids, nid, scale, az, phi0, f)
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
        swap = np.sin(np.deg2rad(az)) < 0  # front/back: assume facing the camera
        lr_conf = 0.75
    if swap:
        labels = {k: int(_MIRROR[j]) for k, j in labels.items()}
        conf = conf[_MIRROR]
        az = (-az) % 360.0
    conf = conf * np.where(np.arange(13) == 0, 1.0, lr_conf)
    return labels, conf, az, 1.0 / f


def _vote(dets, ids, nid, scale, az, phi0, f):
    """Per-frame assignment of dots to template joints; votes ``(tracklets, 13)``."""
    Tf = _template2d(az) * scale
    cap = 0.25 * scale
    votes = np.zeros((nid, 13))
    for t in range(len(dets)):
        D = dets[t]
        if len(D) == 0:
            continue
        k = int(np.rint((phi0 + f * t) % 1.0 * _NPH)) % _NPH
        ks = (k + np.arange(-6, 7, 3)) % _NPH  # local phase refinement
        c, sh = _align_cost(D / scale, Tf[ks] / scale, 0.3)
        b = int(np.argmin(c))
        Tt = Tf[ks[b]] + sh[b] * scale
        d = np.linalg.norm(D[:, None, :] - Tt[None, :, :], axis=-1)  # (n, 13)
        aug = np.concatenate([d, np.full((len(D), len(D)), cap)], axis=1)
        r, cidx = linear_sum_assignment(aug)
        m = cidx < 13
        np.add.at(votes, (ids[t][r[m]], cidx[m]), 1.0)
    return votes, az, phi0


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
    for t, fr in enumerate(frames):
        d = detect(fr, sigma=sigma)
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
    labels, conf, az, period = label_tracks(dets, ids, fps=fps)
    c = np.cos(np.deg2rad(az))
    far = "l_" if c > 0.3 else ("r_" if c < -0.3 else None)
    pos = np.full((n, 13, 2), np.nan)
    for t in range(n):
        if len(ids[t]) == 0:
            continue
        for di, k in enumerate(ids[t]):
            j = labels.get(int(k))
            if j is None:
                continue
            ja = labels.get(int(alts[t][di]), -1)
            if far and ja == _MIRROR[j] and JOINTS[j].startswith(far):
                j = ja  # one dot where two were predicted: the far one is the hidden one
            pos[t, j] = dets[t][di]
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


def read_frames(path) -> Iterator[np.ndarray]:
    """Decode a video file frame by frame as 2D uint8 arrays (grey)."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise GaitfitError(f"video {str(path)!r} not found; check the path")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        raise GaitfitError(f"{p.name} is not a video OpenCV can open; convert it to MP4 or AVI")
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

    cap = cv2.VideoCapture(str(path))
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
