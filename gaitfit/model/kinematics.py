"""Per-frame forward kinematics of the walker with its exact (geometric) Jacobian.

The fitter needs ``d joints / d z`` for every frame, where ``z`` is the vector of
per-frame quantities listed in :mod:`gaitfit.fit` (angles, widths, segment lengths,
scale, pose).  Forward-mode autodiff through the rotation chains is memory-bound on
CPU, so this module writes the Jacobian down: for a joint ``p`` carried by a rotation
``theta`` about the world axis ``omega`` through pivot ``c``, ``dp/dtheta = omega x
(p - c)`` (the geometric Jacobian of robotics).  ``tests/test_fit.py`` checks it against
``jax.jacfwd`` of :func:`gaitfit.model.joints_from_angles`.
"""

from __future__ import annotations

import functools
from collections import defaultdict

import jax
import jax.numpy as jnp
import numpy as np

from ..core.rotations import matmul3, matvec3

__all__ = [
    "local_joints_and_jacobian",
    "joints_and_columns",
    "trig",
    "trig_columns",
    "live_columns",
    "NZ_LOCAL",
    "ALL_JOINTS",
]

#: number of per-frame local quantities: 6 torso angles, 16 limb angles, s, h,
#: 4 segment lengths, 2 head offsets, 2 femur and 2 humerus axial angles (right, left),
#: 4 segment length asymmetries.
NZ_LOCAL = 38
_SEG0 = 24  # first segment-length column (femur, tibia, humerus, ulna)
_AX0 = 30  # axial angles: right, left femur, right, left humerus
_ASYM0 = 34  # segment-length asymmetries (same order as the lengths)
_EX = np.array([1.0, 0.0, 0.0])  # numpy constants: nothing compiles at import
_EY = np.array([0.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


# joint order of gaitfit.trajectory.JOINTS
_HEAD, _RSHO, _LSHO, _RELB, _LELB, _RWRI, _LWRI = range(7)
_RHIP, _LHIP, _RKNE, _LKNE, _RANK, _LANK = range(7, 13)
ALL_JOINTS = tuple(range(13))


def _rx(c, s):
    """:func:`~gaitfit.core.rotations.rot_x` of the angle with cosine ``c``, sine ``s``."""
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.array([[o, z, z], [z, c, -s], [z, s, c]])


def _ry(c, s):
    """:func:`~gaitfit.core.rotations.rot_y` (cosine ``c``, sine ``s``)."""
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.array([[c, z, s], [z, o, z], [-s, z, c]])


def _rz(c, s):
    """:func:`~gaitfit.core.rotations.rot_z` (cosine ``c``, sine ``s``)."""
    o, z = jnp.ones_like(c), jnp.zeros_like(c)
    return jnp.array([[c, -s, z], [s, c, z], [z, z, o]])


def trig(z, idx):
    """``{i: (cos z[i], sin z[i])}`` for the static indices ``idx``, computed once.

    The cosines and sines go through a product with the identity (exact for finite
    values), which XLA materialises: left to fusion, every rotation product (a
    broadcast-multiply-reduce) re-evaluated them, and the phase's trigonometry behind
    them, per output element (``benchmarks/README.md``, batch3)."""
    idx = tuple(idx)
    a = z[np.asarray(idx)]
    cs = jnp.concatenate([jnp.cos(a), jnp.sin(a)])
    cs = cs @ jnp.eye(cs.shape[0], dtype=cs.dtype)
    n = len(idx)
    return {i: (cs[k], cs[n + k]) for k, i in enumerate(idx)}


@functools.cache
def trig_columns(joints) -> tuple[int, ...]:
    """The z columns whose cosine and sine :func:`joints_and_columns` needs for
    ``joints`` (static)."""
    need = set(joints)
    out = [0, 1, 2, 3, 4, 5]  # both torso halves (their rotations are always built)
    for i, (mid, end), ax in zip(
        (0, 2, 4, 6),
        ((_RELB, _RWRI), (_LELB, _LWRI), (_RKNE, _RANK), (_LKNE, _LANK)),
        (_AX0 + 2, _AX0 + 3, _AX0, _AX0 + 1),
        strict=True,
    ):
        if need & {mid, end}:
            out += [ax] + [6 + 2 * i + k for k in range(4)]
    return tuple(out)


@functools.cache
def live_columns(joints=ALL_JOINTS) -> tuple[int, ...]:
    """The local z columns (of ``0..NZ_LOCAL-1``) that move any of ``joints`` (sorted): the
    structural non-zeros of the Jacobian, read off the columns that
    :func:`local_joints_and_jacobian` writes for them (one abstract trace per joint set,
    no kernel compiled)."""
    joints = tuple(joints)
    found: set[int] = set()

    def trace(z):
        _, D = joints_and_columns(z, joints)
        found.update(c for j in joints for c in D[j])
        return z

    jax.eval_shape(trace, jax.ShapeDtypeStruct((NZ_LOCAL,), np.float32))
    return tuple(sorted(found))


def local_joints_and_jacobian(z, joints=ALL_JOINTS, cols=None, cs=None, R0=None):
    """Joints relative to Cm (torso units, body axes) and ``d joints / d z[:38]``.

    ``z[0:3]`` shoulder (roll, yaw, pitch), ``z[3:6]`` hip, ``z[6:22]`` limb angles
    (8 segments x (x, z), Table 3 signs), ``z[22]`` s, ``z[23]`` h, ``z[24:28]`` femur,
    tibia, humerus, ulna, ``z[28:30]`` head (up, forward), ``z[30:32]`` the right and
    left femur's axial rotation (about the body's vertical through the hip joint, after
    the pelvis's rotation and Table 3's flexion/abduction: ``R_y(g) R_pelvis R_limb``;
    0 = Table 3, where the legs yaw with the pelvis),
    ``z[32:34]`` the right and left humerus's (about the shoulder girdle's vertical
    through the shoulder joint, likewise; 0 = Table 3's y = 0), ``z[34:38]`` the segment
    lengths' asymmetry ``d`` (right ``L (1 + d)``, left ``L (1 - d)``; femur, tibia,
    humerus, ulna); angles in radians.
    ``joints`` (static indices into :data:`gaitfit.trajectory.JOINTS`) and ``cols``
    (static local z columns; default all 38) select what is built: only those joints
    and columns are computed, so a fit of torso markers does not pay for the limbs.
    ``cs``: :func:`trig` of ``z`` (default: computed here); ``R0`` (3, 3): a rotation
    applied to the body axes (the joints and columns come out as ``R0 X``, ``R0 J``).
    Returns ``(X (len(joints), 3), J (len(joints), 3, len(cols)))``.
    """
    cols = tuple(range(NZ_LOCAL)) if cols is None else tuple(cols)
    joints = tuple(joints)
    X, D = joints_and_columns(z, joints, cs, R0)
    z3 = jnp.zeros(3, dtype=z.dtype)
    Xs = jnp.stack([X[j] for j in joints])
    J = jnp.stack([jnp.stack([D[j].get(c, z3) for c in cols], -1) for j in joints])
    return Xs, J


def joints_and_columns(z, joints, cs=None, R0=None):
    """``X[joint]`` (3,) and ``D[joint][column]`` (3,), ``d X[joint] / d z[column]``, for
    the joints that ``joints`` need (a column a joint lacks is zero).  ``cs``:
    :func:`trig` of ``z`` at (at least) :func:`trig_columns` (default: computed here).
    ``R0``: a rotation of the body axes (default none), folded into the torso
    rotations: every joint and column is linear in it."""
    joints = tuple(joints)
    cs = trig(z, trig_columns(joints)) if cs is None else cs
    s_w, h_w = z[22], z[23]
    S = s_w + h_w
    t_s, t_h = s_w / S, h_w / S
    head_up, head_fwd = z[28], z[29]
    L_fem, L_tib, L_hum, L_uln = z[24], z[25], z[26], z[27]
    zero = jnp.zeros_like(s_w)

    def torso(c0):
        (cr, sr), (cy, sy), (cp, sp) = cs[c0], cs[c0 + 1], cs[c0 + 2]
        Ry = _ry(cy, sy) if R0 is None else matmul3(R0, _ry(cy, sy))
        RyRx = matmul3(Ry, _rx(cr, -sr))  # rotations by -roll, -pitch
        R = matmul3(RyRx, _rz(cp, -sp))  # torso_rotation: R_yaw R_roll R_pitch
        w_yaw = _EY if R0 is None else R0[:, 1]
        return R, (-Ry[:, 0], w_yaw, -RyRx[:, 2])

    Rs, ws = torso(0)
    Rh, wh = torso(3)
    # d/ds and d/dh of the points carried by each torso half (t_s = s/(s+h), ...)
    a, b = h_w / S**2, s_w / S**2
    X, D = {}, defaultdict(dict)  # D[joint][column] = d joint / d z[column]

    def root(j, R, ang_cols, w_ang, p_local, ds_local, dh_local):
        X[j] = matvec3(R, p_local)
        for c, w in zip(ang_cols, w_ang, strict=True):
            D[j][c] = jnp.cross(w, X[j])
        D[j][22], D[j][23] = matvec3(R, ds_local), matvec3(R, dh_local)

    half = jnp.stack([zero, zero, 0.5 + zero])
    upper = (Rs, (0, 1, 2), ws)
    lower = (Rh, (3, 4, 5), wh)
    need = set(joints)
    if need & {_RSHO, _RELB, _RWRI}:
        root(
            _RSHO,
            *upper,
            jnp.stack([zero, t_s, s_w / 2]),
            jnp.stack([zero, a, zero]) + half,
            jnp.stack([zero, -b, zero]),
        )
    if need & {_LSHO, _LELB, _LWRI}:
        root(
            _LSHO,
            *upper,
            jnp.stack([zero, t_s, -s_w / 2]),
            jnp.stack([zero, a, zero]) - half,
            jnp.stack([zero, -b, zero]),
        )
    if _HEAD in need:
        root(
            _HEAD,
            *upper,
            jnp.stack([head_fwd, t_s + head_up, zero]),
            jnp.stack([zero, a, zero]),
            jnp.stack([zero, -b, zero]),
        )
        D[_HEAD][28], D[_HEAD][29] = Rs[:, 1], Rs[:, 0]
    if need & {_RHIP, _RKNE, _RANK}:
        root(
            _RHIP,
            *lower,
            jnp.stack([zero, -t_h, h_w / 2]),
            jnp.stack([zero, a, zero]),
            jnp.stack([zero, -b, zero]) + half,
        )
    if need & {_LHIP, _LKNE, _LANK}:
        root(
            _LHIP,
            *lower,
            jnp.stack([zero, -t_h, -h_w / 2]),
            jnp.stack([zero, a, zero]),
            jnp.stack([zero, -b, zero]) - half,
        )

    def chain(top, j_root, j_mid, j_end, i, L1, L2, c_L1, c_L2, sg, c_ax=None, body_axial=False):
        """A two-segment limb hanging from ``j_root`` (segment angles ``z[6 + 2 i ..
        10 + 2 i]``, (x, z) of each segment; length columns ``c_L1``, ``c_L2``,
        their asymmetry columns ``a_L1``, ``a_L2`` with side sign ``sg``; ``c_ax``: the
        column of the proximal segment's axial rotation, if any, about the parent's
        vertical through the root, or with ``body_axial`` about the body's vertical:
        ``R_y(g) R_parent`` instead of ``R_parent R_y(g)``)."""
        if not need & {j_mid, j_end}:
            return
        a_L1, a_L2 = c_L1 - _SEG0 + _ASYM0, c_L2 - _SEG0 + _ASYM0
        f1, f2 = 1.0 + sg * z[a_L1], 1.0 + sg * z[a_L2]
        L1n, L2n = L1, L2  # the mean lengths (the asymmetry's derivatives)
        L1, L2 = L1 * f1, L2 * f2
        Rpar, ang_cols, w_ang = top
        w_sub = w_ang  # the torso angles' axes as they turn the limb below the root
        if c_ax is not None and body_axial:  # about the body's vertical through the root
            Rg = _ry(*cs[c_ax])
            if R0 is None:
                w_ax = _EY
            else:  # the body axes turned by R0: about R0 e_y
                w_ax = R0[:, 1]
                Rg = matmul3(matmul3(R0, Rg), R0.T)
            Rpar = matmul3(Rg, Rpar)
            w_sub = tuple(matvec3(Rg, w) for w in w_ang)
        elif c_ax is not None:  # about the parent's y through the root
            w_ax = Rpar[:, 1]
            Rpar = matmul3(Rpar, _ry(*cs[c_ax]))
        c0 = 6 + 2 * i
        (c1x, s1x), (c1z, s1z), (c2x, s2x), (c2z, s2z) = (cs[c0 + k] for k in range(4))
        Rx1 = _rx(c1x, s1x)
        Rp = matmul3(Rpar, matmul3(Rx1, _rz(c1z, -s1z)))  # limb_rotation
        X[j_mid] = X[j_root] - L1 * Rp[:, 1]
        Rx2 = _rx(c2x, s2x)
        Rd = matmul3(Rp, matmul3(Rx2, _rz(c2z, -s2z)))
        X[j_end] = X[j_mid] - L2 * Rd[:, 1]
        prox = (matvec3(Rpar, _EX), -matvec3(matmul3(Rpar, Rx1), _EZ))  # pivot: the root
        dist = (matvec3(Rp, _EX), -matvec3(matmul3(Rp, Rx2), _EZ))  # pivot: the middle joint
        for j in (j_mid, j_end):
            for c, w, wb in zip(ang_cols, w_ang, w_sub, strict=True):
                D[j][c] = jnp.cross(w, X[j_root]) + jnp.cross(wb, X[j] - X[j_root])
            D[j][22], D[j][23] = D[j_root][22], D[j_root][23]
            for k, w in enumerate(prox):
                D[j][c0 + k] = jnp.cross(w, X[j] - X[j_root])
            D[j][c_L1] = -f1 * Rp[:, 1]
            D[j][a_L1] = -sg * L1n * Rp[:, 1]
            if c_ax is not None:
                D[j][c_ax] = jnp.cross(w_ax, X[j] - X[j_root])
        for k, w in enumerate(dist):
            D[j_end][c0 + 2 + k] = jnp.cross(w, X[j_end] - X[j_mid])
        D[j_end][c_L2] = -f2 * Rd[:, 1]
        D[j_end][a_L2] = -sg * L2n * Rd[:, 1]

    chain(upper, _RSHO, _RELB, _RWRI, 0, L_hum, L_uln, 26, 27, 1.0, _AX0 + 2)
    chain(upper, _LSHO, _LELB, _LWRI, 2, L_hum, L_uln, 26, 27, -1.0, _AX0 + 3)
    # the femurs' axial rotation turns the leg about the body's vertical (not the tilted
    # pelvis's): it keeps the leg's plane near sagittal while the pelvis yaws, rolls and
    # tilts (issue 13; docs/conventions.md "Femur axial rotation")
    chain(lower, _RHIP, _RKNE, _RANK, 4, L_fem, L_tib, 24, 25, 1.0, _AX0, True)
    chain(lower, _LHIP, _LKNE, _LANK, 6, L_fem, L_tib, 24, 25, -1.0, _AX0 + 1, True)
    return X, D
