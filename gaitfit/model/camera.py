"""Camera model: viewing direction, projection to image pixels (pure JAX, differentiable).

Conventions (DESIGN.md, "Views"), in the body world frame of gaitfit's walkers
(x forward = walking direction, y up, z to the walker's right):

- azimuth 0 deg: side view from the walker's right (the camera sits on +z and looks
  toward -z; the walker crosses the image left to right); 45 deg: the thesis's observer
  at the right front; 90 deg: the front (camera on +x looking back at the walker).
- elevation > 0: camera raised, looking down.
- Image coordinates: x to the right, y *down*, pixels, centre of the top-left pixel at
  (0, 0) (OpenCV / scikit-image convention).  The optical axis meets the image at
  ``((W - 1) / 2, (H - 1) / 2)``.

Orthographic: ``u = cx + scale * (p - target) . right``, ``v = cy - scale * (...) . up``.
Perspective: a pinhole at ``distance`` from ``target`` along the viewing direction with
focal length ``scale * distance`` pixels, so both projections agree at the target depth.
"""

from __future__ import annotations

from typing import Literal

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..errors import GaitfitError

__all__ = ["Camera", "view_basis", "project"]


class Camera(eqx.Module):
    """A camera looking at ``target`` from azimuth/elevation (degrees).

    Attributes:
        azimuth_deg: 0 = walker's right side, 90 = front.
        elevation_deg: positive = looking down from above.
        scale: pixels per world unit at the target depth.
        image_size: ``(width, height)`` in pixels (static).
        projection: ``"orthographic"`` or ``"perspective"`` (static).
        distance: camera-to-target distance in world units (perspective only).
        target: world point imaged at the image centre, shape ``(3,)``; ``None`` means the
            renderer keeps the walker centred (it follows the pelvis).
    """

    azimuth_deg: float = 45.0
    elevation_deg: float = 0.0
    scale: float = 100.0
    image_size: tuple[int, int] = eqx.field(static=True, default=(640, 480))
    projection: Literal["orthographic", "perspective"] = eqx.field(
        static=True, default="orthographic"
    )
    distance: float = 10.0
    target: Float[Array, "3"] | None = None

    def __check_init__(self):
        if self.projection not in ("orthographic", "perspective"):
            raise GaitfitError(
                f"projection must be 'orthographic' or 'perspective', got {self.projection!r}"
            )
        w, h = self.image_size
        if int(w) < 8 or int(h) < 8:
            raise GaitfitError(f"image size {w}x{h} is too small; use at least 8x8 pixels")


def view_basis(azimuth_deg, elevation_deg):
    """Unit vectors ``(toward_camera, right, up)`` of the image in world coordinates."""
    az = jnp.deg2rad(azimuth_deg)
    el = jnp.deg2rad(elevation_deg)
    toward = jnp.stack([jnp.cos(el) * jnp.sin(az), jnp.sin(el), jnp.cos(el) * jnp.cos(az)])
    world_up = jnp.array([0.0, 1.0, 0.0])
    # right = viewing direction (-toward) x up
    right = jnp.cross(-toward, world_up)
    right = right / jnp.linalg.norm(right)
    up = jnp.cross(right, -toward)
    return toward, right, up


def project(
    camera: Camera,
    points: Float[Array, "... 3"],
    target: Float[Array, "... 3"] | None = None,
) -> Float[Array, "... 2"]:
    """Project world points to image pixels ``(x right, y down)``.

    ``target`` (broadcast against ``points[..., 0, :]`` if given per frame) overrides
    ``camera.target``; with neither, the origin is imaged at the centre.
    """
    toward, right, up = view_basis(camera.azimuth_deg, camera.elevation_deg)
    if target is None:
        target = camera.target if camera.target is not None else jnp.zeros(3)
    rel = points - target
    w, h = camera.image_size
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    xr = rel @ right
    yu = rel @ up
    if camera.projection == "orthographic":
        f = camera.scale
    else:
        depth = camera.distance - rel @ toward  # distance along the optical axis
        f = camera.scale * camera.distance / depth
    return jnp.stack([cx + f * xr, cy - f * yu], axis=-1)


def depth(camera: Camera, points, target=None):
    """Distance of each point in front of the camera plane (larger = farther), world units."""
    toward, _, _ = view_basis(camera.azimuth_deg, camera.elevation_deg)
    if target is None:
        target = camera.target if camera.target is not None else jnp.zeros(3)
    return camera.distance - (points - target) @ toward
