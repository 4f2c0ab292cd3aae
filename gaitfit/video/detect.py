"""Dot detection: sub-pixel centres of the bright Gaussian dots of one frame.

Image coordinates ``[x, y]``: x to the right, y *down*, pixels, centre of the top-left
pixel at (0, 0) (DESIGN.md).  Threshold, connected components (OpenCV), then per dot the
Gaussian-weighted centroid iterated to its fixed point with the linear correction for
the weight (the linearised maximum-likelihood estimate of a Gaussian spot in white
noise, which attains the Cramer-Rao bound: 1.01x on the benchmark of DESIGN.md);
components holding two dots (wrists passing hips) are split by a two-Gaussian
least-squares fit; specks are rejected.
"""

from __future__ import annotations

import numpy as np

from ..errors import GaitfitError

__all__ = ["detect"]

_WIN = 5  # half-width of the refinement window (px)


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
