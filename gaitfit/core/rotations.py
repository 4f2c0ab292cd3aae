"""3x3 rotation matrices and the tiny products the models are built from (pure JAX).

Axes are the body world frame of :mod:`gaitfit.model.walker`: x forward, y up, z to the
walker's right; angles in radians.  The products are written as broadcast-multiply-sum
because XLA on CPU is slow on batched tiny dots.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "matmul3",
    "matvec3",
    "torso_rotation",
    "limb_rotation",
    "tilt",
    "tilt_np",
    "rotation_matrix_np",
]


def rot_x(a):
    """Right-hand rotation about x by ``a`` (broadcasts over nothing: a scalar angle)."""
    c, s = jnp.cos(a), jnp.sin(a)
    o, z = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.array([[o, z, z], [z, c, -s], [z, s, c]])


def rot_y(a):
    """Right-hand rotation about y (up); a batch of angles gives a (..., 3, 3) stack."""
    c, s = jnp.cos(a), jnp.sin(a)
    o, z = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.stack(
        [jnp.stack([c, z, s], -1), jnp.stack([z, o, z], -1), jnp.stack([-s, z, c], -1)], -2
    )


def rot_z(a):
    """Right-hand rotation about z."""
    c, s = jnp.cos(a), jnp.sin(a)
    o, z = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.array([[c, -s, z], [s, c, z], [z, z, o]])


def matmul3(A, B):
    """3x3 @ 3x3 as broadcast-multiply-sum (XLA CPU is slow on batched tiny dots)."""
    return jnp.sum(A[..., :, :, None] * B[..., None, :, :], axis=-2)


def matvec3(A, v):
    """3x3 @ 3-vector as broadcast-multiply-sum."""
    return jnp.sum(A * v[..., None, :], axis=-1)


def torso_rotation(roll, yaw, pitch) -> Float[Array, "3 3"]:
    """Rotation of a torso circle from anatomical angles (radians).

    roll > 0 lifts the right side, yaw > 0 brings the right side forward, pitch > 0 tips
    the top forward.  ``R = R_yaw @ R_roll @ R_pitch``.
    """
    return matmul3(matmul3(rot_y(yaw), rot_x(-roll)), rot_z(-pitch))


def limb_rotation(theta_x, theta_z) -> Float[Array, "3 3"]:
    """Table 3 rotation of a segment relative to its parent (radians, Table 3 signs)."""
    return matmul3(rot_x(theta_x), rot_z(-theta_z))


def tilt(ax, az):
    """Small tilt of the vertical: rotation about body x, then about z (radians)."""
    return rot_z(az) @ rot_x(ax)


def tilt_np(ax: float, az: float) -> np.ndarray:
    """:func:`tilt` in numpy, for concrete start values (nothing compiles)."""
    cx, sx, cz, sz = np.cos(ax), np.sin(ax), np.cos(az), np.sin(az)
    Rx = np.array([[1.0, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1.0]])
    return Rz @ Rx


def rotation_matrix_np(roll, yaw, pitch) -> np.ndarray:
    """:func:`torso_rotation` in numpy, broadcasting over arrays of angles (..., 3, 3)."""
    roll, yaw, pitch = np.broadcast_arrays(*(np.asarray(a, float) for a in (roll, yaw, pitch)))
    cr, sr = np.cos(-roll), np.sin(-roll)
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(-pitch), np.sin(-pitch)
    o, z = np.ones_like(roll), np.zeros_like(roll)
    Ry = np.stack(
        [np.stack([cy, z, sy], -1), np.stack([z, o, z], -1), np.stack([-sy, z, cy], -1)], -2
    )
    Rx = np.stack(
        [np.stack([o, z, z], -1), np.stack([z, cr, -sr], -1), np.stack([z, sr, cr], -1)], -2
    )
    Rz = np.stack(
        [np.stack([cp, -sp, z], -1), np.stack([sp, cp, z], -1), np.stack([z, z, o], -1)], -2
    )
    return Ry @ Rx @ Rz
