"""A small z-buffered triangle rasteriser with Lambert shading, on numpy.

Image conventions are the camera's (:mod:`gaitfit.model.camera`): x to the right, y down,
pixels, the centre of the top-left pixel at (0, 0); a pixel is covered when its centre is
inside the triangle (as :func:`skimage.draw.polygon` decides, which the tests compare).

All triangles of a frame are rasterised at once, by scanlines: every triangle's pixel rows,
on each row the span between its edges (so no pixel outside a triangle is visited), depth
interpolated linearly in screen space, and the nearest fragment per pixel wins
(``np.minimum.at`` into a z-buffer).  Shading is flat per face and two-sided:
``I = albedo * (ambient + (1 - ambient) max(0, n . l))`` with ``n`` the face normal turned
toward the camera and ``l`` a directional light.
"""

from __future__ import annotations

import numpy as np

from ..errors import GaitfitError

__all__ = ["ViewParams", "view_params", "project_points", "rasterize", "draw_discs"]


class ViewParams:
    """Numpy copy of a :class:`~gaitfit.model.camera.Camera`'s projection (per video)."""

    def __init__(self, toward, right, up, scale, size, projection, distance):
        self.toward = np.asarray(toward, float)
        self.right = np.asarray(right, float)
        self.up = np.asarray(up, float)
        self.scale = float(scale)
        self.size = (int(size[0]), int(size[1]))
        self.projection = projection
        self.distance = float(distance)
        # light from the camera's upper left, slightly in front
        light = self.toward + 0.6 * self.up - 0.4 * self.right
        self.light = light / np.linalg.norm(light)


def view_params(camera) -> ViewParams:
    """:class:`ViewParams` of a camera (its azimuth, elevation, scale, size, projection)."""
    from ..model.camera import view_basis

    toward, right, up = (np.asarray(v, float) for v in view_basis(
        float(camera.azimuth_deg), float(camera.elevation_deg)))  # fmt: skip
    return ViewParams(toward, right, up, float(camera.scale), camera.image_size,
                      camera.projection, float(camera.distance))  # fmt: skip


def project_points(vp: ViewParams, pts: np.ndarray, target: np.ndarray):
    """Screen ``(N, 2)`` (x right, y down) and depth ``(N,)`` (larger = farther)."""
    rel = pts - target
    w, h = vp.size
    depth = vp.distance - rel @ vp.toward
    if vp.projection == "orthographic":
        f = vp.scale
    else:
        if np.any(depth <= 1e-6):
            raise GaitfitError("the actor reaches behind the perspective camera; increase distance")
        f = (vp.scale * vp.distance / depth)[:, None]
    xy = np.stack([rel @ vp.right, -(rel @ vp.up)], -1) * f
    xy += ((w - 1) / 2.0, (h - 1) / 2.0)
    return xy, depth


def rasterize(
    vp: ViewParams,
    verts: np.ndarray,
    faces: np.ndarray,
    albedo: np.ndarray,
    target: np.ndarray,
    *,
    ambient: float = 0.25,
    out: np.ndarray | None = None,
    zbuf: np.ndarray | None = None,
) -> np.ndarray:
    """Shade and z-buffer one frame of a mesh; returns ``(H, W)`` float intensities in
    ``[0, 1]`` (background 0).  ``out`` / ``zbuf`` (flat, ``H*W``) let several meshes or
    dots share one frame."""
    w, h = vp.size
    if out is None:
        out = np.zeros(h * w)
    if zbuf is None:
        zbuf = np.full(h * w, np.inf)
    xy, z = project_points(vp, verts, target)
    tri = xy[faces]  # (F, 3, 2)
    tz = z[faces]
    n = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    nn = np.linalg.norm(n, axis=-1)
    ok = nn > 1e-15
    n = n / np.where(ok, nn, 1.0)[:, None]
    n = n * np.where(n @ vp.toward >= 0, 1.0, -1.0)[:, None]  # two-sided: face the camera
    shade = albedo * (ambient + (1 - ambient) * np.clip(n @ vp.light, 0.0, 1.0))
    x0, y0 = tri[:, 0, 0], tri[:, 0, 1]
    x1, y1 = tri[:, 1, 0], tri[:, 1, 1]
    x2, y2 = tri[:, 2, 0], tri[:, 2, 1]
    den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
    ymin = np.maximum(np.ceil(tri[..., 1].min(1)), 0).astype(np.int64)
    ymax = np.minimum(np.floor(tri[..., 1].max(1)), h - 1).astype(np.int64)
    bh = ymax - ymin + 1
    keep = ok & (np.abs(den) > 1e-12) & (bh > 0)
    keep &= (tri[..., 0].max(1) >= 0) & (tri[..., 0].min(1) <= w - 1)
    if not np.any(keep):
        return out
    # depth as a plane over the screen: z = cz + gx x + gy y (from the barycentrics)
    inv = np.zeros_like(den)
    np.divide(1.0, den, out=inv, where=keep)
    dz0, dz1 = tz[:, 0] - tz[:, 2], tz[:, 1] - tz[:, 2]
    gx = ((y1 - y2) * dz0 + (y2 - y0) * dz1) * inv
    gy = ((x2 - x1) * dz0 + (x0 - x2) * dz1) * inv
    cz = tz[:, 2] - gx * x2 - gy * y2
    # scanlines: each triangle's rows, and on each row the span between its edges
    idx = np.nonzero(keep)[0]
    cnt = bh[idx]
    ti = np.repeat(idx, cnt)
    ry = (ymin[ti] + np.arange(ti.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)).astype(float)
    xl = np.full(ti.size, np.inf)
    xr = np.full(ti.size, -np.inf)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ya, yb = tri[ti, a, 1], tri[ti, b, 1]
        xa, xb = tri[ti, a, 0], tri[ti, b, 0]
        lo, hi = np.minimum(ya, yb), np.maximum(ya, yb)
        on = (ry >= lo) & (ry <= hi) & (hi > lo)
        dy = np.where(on, yb - ya, 1.0)
        x = xa + (ry - ya) * (xb - xa) / dy
        xl = np.where(on, np.minimum(xl, x), xl)
        xr = np.where(on, np.maximum(xr, x), xr)
    xs = np.maximum(np.ceil(xl - 1e-9), 0)
    xe = np.minimum(np.floor(xr + 1e-9), w - 1)
    n = np.where(np.isfinite(xs) & np.isfinite(xe), xe - xs + 1, 0).clip(0).astype(np.int64)
    sel = n > 0
    ti, ry, xs, n = ti[sel], ry[sel], xs[sel].astype(np.int64), n[sel]
    fi = np.repeat(ti, n)
    px = np.repeat(xs, n) + (np.arange(fi.size) - np.repeat(np.cumsum(n) - n, n))
    py = np.repeat(ry.astype(np.int64), n)
    zz = cz[fi] + gx[fi] * px + gy[fi] * py
    pix = py * w + px
    np.minimum.at(zbuf, pix, zz)
    win = zz <= zbuf[pix]
    out[pix[win]] = shade[fi[win]]
    return out


def draw_discs(
    vp: ViewParams,
    pts: np.ndarray,
    target: np.ndarray,
    radius_px: float,
    *,
    value: float = 1.0,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """White discs of ``radius_px`` at projected points (point lights); ``(H*W,)``."""
    w, h = vp.size
    if out is None:
        out = np.zeros(h * w)
    xy, _ = project_points(vp, pts, target)
    r = max(float(radius_px), 0.5)
    k = int(np.ceil(r))
    oy, ox = np.mgrid[-k : k + 1, -k : k + 1]
    cx = np.rint(xy[:, 0])[:, None]
    cy = np.rint(xy[:, 1])[:, None]
    fx = xy[:, 0:1] - cx
    fy = xy[:, 1:2] - cy
    ox, oy = ox.ravel()[None], oy.ravel()[None]
    m = (ox - fx) ** 2 + (oy - fy) ** 2 <= r * r
    X = (cx + ox)[m].astype(np.int64)
    Y = (cy + oy)[m].astype(np.int64)
    ok = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    out[Y[ok] * w + X[ok]] = value
    return out
