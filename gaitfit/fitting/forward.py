"""The forward model in fit coordinates: parameters -> per-frame ``z`` -> joints.

The thesis's walker (:func:`gaitfit.model.body_joints`: torso circles about Cm, Table 2
rotations, Table 3 limbs) placed in the data's frame:

- 3D: ``x_world(t) = A @ R_heading(theta(t)) @ (L * (body_joints(phi(t)) + osc(phi)))
  + P(t)``, ``A`` the detected up/lateral alignment times a fitted small tilt, heading
  ``theta(t)`` and Cm path ``P(t)`` cubic B-splines in time, ``L`` the torso length in
  data units, ``osc`` a small whole-body oscillation (bounce, sway, surge);
- 2D: orthographic camera with unknown azimuth, elevation, scale ``L`` (px per torso)
  and a B-spline image path; image y points down;
- ``phi(t) = phase + t / period``.

The parameters (``theta``, a dict: widths (log), rotation amplitudes (deg, signed),
period (log), phase, limb Fourier coefficients (deg), segment lengths (log), head
offset, scale (log), osc, tilt or camera angles, path and heading spline coefficients)
act on the joints only through the per-frame vector ``z`` (:class:`~.problem.ZLayout`):
:func:`frame_z` maps them, :func:`world3` / :func:`world2` give one frame's joints and
their analytic ``d joints / d z``.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from ..core.params import WalkerParams
from ..core.rotations import matmul3, matvec3
from ..model.camera import view_basis
from ..model.kinematics import ALL_JOINTS, local_joints_and_jacobian, trig, trig_columns
from ..model.kinematics import _rx as rot_x_cs
from ..model.kinematics import _ry as rot_y_cs
from ..model.kinematics import _rz as rot_z_cs
from .problem import Z2, Z3, FitData, ZLayout

__all__ = [
    "TWO_PI",
    "FLEX_KEYS",
    "with_flex",
    "torso_angles",
    "axial_angles",
    "walker_of",
    "phase_terms",
    "fourier_basis",
    "phase_pairs",
    "shift_phase",
    "frame_z",
    "dz_dphi",
    "world3",
    "world2",
    "world_of",
    "predict",
]

TWO_PI = 2.0 * np.pi
_D2R = np.pi / 180.0
Z = ZLayout


def walker_of(theta) -> WalkerParams:
    """The fitted walker (concrete values: numpy, no kernels to compile)."""
    return WalkerParams(
        shoulder_width=np.exp(theta["log_s"]),
        hip_width=np.exp(theta["log_h"]),
        shoulder_rotation_deg=theta["rot_s"],
        hip_rotation_deg=theta["rot_h"],
        step=1.2,
        period_s=np.exp(theta["log_T"]),
        phase=theta["phase"],
        bounce=0.0,
        limb_deg=theta["limb"],
        segment_lengths=np.exp(theta["log_seg"]),
        head_offset=theta["head"],
        torso_length=np.exp(theta["log_L"]),
    )


#: the flexible torso leaves of the 3D analysis model (absent: the thesis's model):
#: ``torso_q`` (2, 4) rows shoulder, hip; columns roll cos f, yaw sin f, pitch cos f,
#: pitch sin f (deg): the quadrature terms that free the first harmonic's phase;
#: ``torso_h2`` (6, 2) rows shoulder roll, yaw, pitch, hip roll, yaw, pitch; columns
#: cos 2f, sin 2f (deg): the second harmonic; ``axial`` (2, 3) rows right, left femur;
#: columns const, cos f, sin f (deg): the femurs' axial rotation (z ``AXIAL``);
#: ``axial_arm`` (2, 3) the same for the right and left humerus (z ``AXIAL_ARM``);
#: ``axial_h2`` (2, 2) rows right, left femur; columns cos 2f, sin 2f (deg): the femurs'
#: axial rotation's second harmonic (it undoes the hip yaw's whole time course, and
#: real hip yaw carries a second harmonic; without it the legs pulled the fitted hip yaw
#: low, see docs/conventions.md);
#: ``torso_c`` (2,) (3D only): the hip line's constant roll and yaw (deg) relative to
#: the shoulder line's (whose own are the body tilt's and the heading's): a pelvis held
#: a few degrees twisted or tipped against the upper body (CMU 08_02's hip line sits
#: 7 deg off square); without it the constant misfit leaked into the first harmonic of
#: a 2-3 cycle walk (docs/conventions.md);
#: ``seg_asym`` (4,): femur, tibia, humerus, ulna asymmetry ``d`` (right ``L (1 + d)``,
#: left ``L (1 - d)``; z ``ASYM``).  All zero
#: is the thesis's walker (Table 2, Table 3's y = 0) exactly.
FLEX_KEYS = ("torso_q", "torso_h2", "torso_c", "axial", "axial_h2", "axial_arm", "seg_asym")

# The gait phase's origin is left to the limbs (their prior is Table 3 at phase 0): all
# quadrature terms are free.  Holding the hip yaw's at 0 instead (the phase origin at the
# hip yaw's peak) was measured: the legs' prior then pulled the phase off a lagging hip
# yaw and its amplitude came out up to 10 % low on noise-free realistic walkers
# (model/realistic.py; 4.32 -> 3.88 deg), against 1-2 % free.


_AXIAL_KEYS = ("axial", "axial_arm")  # z AXIAL, AXIAL_ARM (contiguous)
_Z_AX = slice(ZLayout.AXIAL.start, ZLayout.AXIAL_ARM.stop)


def with_flex(theta, dim: int = 3) -> dict:
    """``theta`` with the flexible torso leaves added (zero: the thesis's walker);
    ``torso_c`` and ``axial_h2`` in 3D only (one view cannot tell a constant line yaw
    from the line's width, docs/conventions.md "What one view can say"; the 2D fit's
    leaves are those its population prior was validated with)."""
    th = dict(theta)
    if dim == 3:
        th.setdefault("torso_c", np.zeros(2))
    th.setdefault("torso_q", np.zeros((2, 4)))
    th.setdefault("torso_h2", np.zeros((6, 2)))
    th.setdefault("axial", np.zeros((2, 3)))
    if dim == 3:
        th.setdefault("axial_h2", np.zeros((2, 2)))
    th.setdefault("axial_arm", np.zeros((2, 3)))
    th.setdefault("seg_asym", np.zeros(4))
    return th


def axial_angles(theta, phi):
    """(T, 4) axial angles in deg: right, left femur (``axial``), right, left humerus
    (``axial_arm``), each ``const + c cos f + s sin f``, the femurs' plus
    ``axial_h2``'s ``c2 cos 2f + s2 sin 2f`` (zero where a leaf is absent; Table 3's
    y = 0)."""
    w = TWO_PI * phi
    b = jnp.stack([jnp.ones_like(w), jnp.cos(w), jnp.sin(w)], -1)
    zero = jnp.zeros(phi.shape + (2,))
    ang = [b @ theta[k].T if k in theta else zero for k in _AXIAL_KEYS]
    if "axial_h2" in theta:
        ang[0] = ang[0] + jnp.stack([jnp.cos(2 * w), jnp.sin(2 * w)], -1) @ theta["axial_h2"].T
    return jnp.concatenate(ang, -1)


def torso_angles(theta, phi):
    """(T, 6) shoulder (roll, yaw, pitch) and hip (roll, yaw, pitch) angles in deg.

    Table 2's time courses (shoulder ``-a_x sin, -a_y cos``, hip ``b_x sin, b_y cos``,
    constant pitches ``a_z``, ``b_z``; kept in step with :func:`gaitfit.model.
    rotation_angles` by tests/fitting/test_fit.py) plus, where ``theta`` has them
    (:data:`FLEX_KEYS`), the quadrature first-harmonic terms and a second harmonic.
    """
    w = TWO_PI * phi
    sn, cs = jnp.sin(w), jnp.cos(w)
    rs, rh = theta["rot_s"], theta["rot_h"]
    one = jnp.ones_like(phi)
    cols = [-rs[0] * sn, -rs[1] * cs, rs[2] * one, rh[0] * sn, rh[1] * cs, rh[2] * one]
    ang = jnp.stack(cols, -1)
    if "torso_q" in theta:
        q = theta["torso_q"]
        add = [[q[i, 0] * cs, q[i, 1] * sn, q[i, 2] * cs + q[i, 3] * sn] for i in range(2)]
        ang = ang + jnp.stack(add[0] + add[1], -1)
        c2 = theta["torso_h2"]
        ang = ang + jnp.cos(2 * w)[:, None] * c2[:, 0] + jnp.sin(2 * w)[:, None] * c2[:, 1]
    if "torso_c" in theta:  # the hip line's constant roll and yaw
        c = theta["torso_c"]
        ang = ang + jnp.concatenate([jnp.zeros(3, c.dtype), c, jnp.zeros(1, c.dtype)])
    return ang


def _osc(theta, phi):
    """Whole-body oscillation (torso units, body axes): sway at f, surge/bounce at 2f."""
    c = theta["osc"]  # (3, 4): rows x, y, z; cols cos f, sin f, cos 2f, sin 2f
    basis = jnp.stack(
        [
            jnp.cos(TWO_PI * phi),
            jnp.sin(TWO_PI * phi),
            jnp.cos(2 * TWO_PI * phi),
            jnp.sin(2 * TWO_PI * phi),
        ],
        -1,
    )
    return basis @ c.T


def phase_pairs(theta):
    """The phase gauge's Fourier pairs in ``ravel_pytree`` order of ``theta`` (static):
    ``(ic, js, sigma, k, i_phase)``, or ``None`` for the thesis's model (no ``torso_q``:
    its Table 2 terms have fixed phases, so there is no gauge).

    In the flexible model every phase-dependent term is a pair ``C cos kw + S sin kw``
    (torso and axial angles, oscillation, limbs); shifting the phase by ``a / 2 pi``
    while turning each pair by ``k a`` (:func:`shift_phase`) leaves every joint where
    it was (:func:`~.uncertainty.covariance`).  ``ic``, ``js``: the flat indices of the
    parameters that hold ``C`` and ``S`` (up to the sign ``sigma`` of their product)."""
    if "torso_q" not in theta:
        return None
    off, o = {}, 0
    for k in sorted(theta):
        off[k] = o
        o += int(np.size(theta[k]))
    pairs = []  # (flat C, flat S, sign of the product of their signs, harmonic)

    def leaf(k, shape, ic, js, sg, h):
        if k in theta:
            for r in range(shape):
                pairs.append((off[k] + r * ic[1] + ic[0], off[k] + r * js[1] + js[0], sg, h))

    q, rs, rh = off["torso_q"], off["rot_s"], off["rot_h"]
    # torso_angles: shoulder roll -a_x sin + q cos, yaw -a_y cos + q sin, pitch q cos +
    # q sin; hip roll b_x sin + q cos, yaw b_y cos + q sin, pitch q cos + q sin
    pairs += [(q + 0, rs + 0, -1, 1), (rs + 1, q + 1, -1, 1), (q + 2, q + 3, 1, 1)]
    pairs += [(q + 4, rh + 0, 1, 1), (rh + 1, q + 5, 1, 1), (q + 6, q + 7, 1, 1)]
    leaf("torso_h2", 6, (0, 2), (1, 2), 1, 2)
    for k in ("axial", "axial_arm"):  # const, cos f, sin f
        leaf(k, 2, (1, 3), (2, 3), 1, 1)
    leaf("axial_h2", 2, (0, 2), (1, 2), 1, 2)
    leaf("osc", 3, (0, 4), (1, 4), 1, 1)
    leaf("osc", 3, (2, 4), (3, 4), 1, 2)
    kl = int(np.shape(theta["limb"])[-1])
    for h in range(1, (kl - 1) // 2 + 1):  # limb basis: 1, cos f, sin f, cos 2f, ...
        leaf("limb", 16, (2 * h - 1, kl), (2 * h, kl), 1, h)
    ic, js, sg, h = (np.array(v) for v in zip(*pairs, strict=True))
    return ic, js, sg.astype(float), h.astype(float), off["phase"]


def shift_phase(x, a, pairs):
    """The flat parameters ``x`` moved along the phase gauge (:func:`phase_pairs`): the
    phase shifted by ``a / 2 pi`` cycles and every pair turned by ``k a`` (rad), so
    that every joint stays where it was."""
    ic, js, sg, h, i_ph = pairs
    c, s = jnp.cos(h * a), jnp.sin(h * a)
    xc, xs = x[ic], x[js]
    x = x.at[ic].set(xc * c - sg * xs * s).at[js].set(sg * xc * s + xs * c)
    return x.at[i_ph].add(a / TWO_PI)


def fourier_basis(theta, t):
    """The gait phase ``phi`` (T,) and its Fourier basis ``F`` (T, 1 + 2 K): 1, cos w,
    sin w, ..., cos Kw, sin Kw (``w = 2 pi phi``; ``K`` the limbs' harmonics, at least
    the torso's 2), computed once per evaluation and shared by :func:`frame_z`,
    :func:`dz_dphi` and :func:`~.normal.param_groups`."""
    phi = theta["phase"] + t / jnp.exp(theta["log_T"])
    ks = np.arange(1, _n_harm(theta) + 1)
    ang = TWO_PI * phi[:, None] * ks[None, :]
    n = t.shape[0]
    F = jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1).reshape(n, -1)
    return phi, jnp.concatenate([jnp.ones((n, 1), F.dtype), F], -1)


def _n_harm(theta) -> int:
    return max(2, (int(np.shape(theta["limb"])[-1]) - 1) // 2)


@functools.cache
def _z_gather(keys, shapes, dim, n_b):
    """Static ``(idx, scale, logs)`` of :func:`_z_coefficients` for a parameter
    structure (``keys`` sorted, their ``shapes``): ``C = v[idx] * scale`` with ``v`` the
    flat parameters, then the exponentials of the ``logs`` entries, then a zero."""
    lay = Z3 if dim == 3 else Z2
    size = dict(zip(keys, (int(np.prod(sh, dtype=int)) for sh in shapes), strict=True))
    shape = dict(zip(keys, shapes, strict=True))
    off, o = {}, 0
    for k in keys:
        off[k] = o
        o += size[k]
    K = max(2, (int(shape["limb"][-1]) - 1) // 2)
    nf = 1 + 2 * K
    ONE, C1, S1, C2, S2 = 0, 1, 2, 3, 4
    idx = np.full((nf + n_b, lay.SIZE), -1)
    scale = np.zeros((nf + n_b, lay.SIZE))
    logs = []

    def put(row, col, key, i, sc=1.0):
        if key in off:
            idx[row, col], scale[row, col] = off[key] + i, sc

    def put_exp(col, key, i):
        logs.append(off[key] + i)
        idx[ONE, col], scale[ONE, col] = o + len(logs) - 1, 1.0

    d = _D2R
    sh, hp = Z.SHOULDER.start, Z.HIP.start
    # torso_angles: shoulder (-a_x sin, -a_y cos, a_z), hip (b_x sin, b_y cos, b_z), the
    # quadrature terms (torso_q), the second harmonic (torso_h2), the hip's torso_c
    for base, key, row in ((sh, "rot_s", 0), (hp, "rot_h", 1)):
        sg = -1.0 if key == "rot_s" else 1.0
        put(S1, base, key, 0, sg * d)
        put(C1, base + 1, key, 1, sg * d)
        put(ONE, base + 2, key, 2, d)
        for k, (col, r) in enumerate(((0, C1), (1, S1), (2, C1), (2, S1))):
            put(r, base + col, "torso_q", 4 * row + k, d)
        for a in range(3):
            put(C2, base + a, "torso_h2", 2 * (3 * row + a), d)
            put(S2, base + a, "torso_h2", 2 * (3 * row + a) + 1, d)
    put(ONE, hp, "torso_c", 0, d)
    put(ONE, hp + 1, "torso_c", 1, d)
    kl = int(shape["limb"][-1])  # limb (16, kl): 1, cos f, sin f, ... = F's first kl
    for j in range(16):
        for r in range(kl):
            put(r, Z.LIMB.start + j, "limb", kl * j + r, d)
    put_exp(Z.S, "log_s", 0)
    put_exp(Z.H, "log_h", 0)
    for i in range(4):
        put_exp(Z.SEG.start + i, "log_seg", i)
    put(ONE, Z.HEAD.start, "head", 0)
    put(ONE, Z.HEAD.start + 1, "head", 1)
    for key, z0 in (("axial", Z.AXIAL.start), ("axial_arm", Z.AXIAL_ARM.start)):
        for i in range(2):
            for r, k in ((ONE, 0), (C1, 1), (S1, 2)):
                put(r, z0 + i, key, 3 * i + k, d)
    for i in range(2):
        put(C2, Z.AXIAL.start + i, "axial_h2", 2 * i, d)
        put(S2, Z.AXIAL.start + i, "axial_h2", 2 * i + 1, d)
    for i in range(4):
        put(ONE, Z.ASYM.start + i, "seg_asym", i)
    for a in range(3):  # osc (3, 4): cos f, sin f, cos 2f, sin 2f (torso units)
        for k, r in enumerate((C1, S1, C2, S2)):
            put(r, Z.OSC.start + a, "osc", 4 * a + k)
    put_exp(Z.SCALE, "log_L", 0)
    if dim == 3:
        put(ONE, Z3.TILT.start, "tilt", 0)
        put(ONE, Z3.TILT.start + 1, "tilt", 1)
        for k in range(n_b):
            put(nf + k, Z3.HEADING, "heading", k)
    else:
        put(ONE, Z2.AZIMUTH, "az", 0)
        put(ONE, Z2.ELEVATION, "el", 0)
    for k in range(n_b):
        for c in range(dim):
            put(nf + k, lay.PATH.start + c, "path", k * dim + c)
    zero = o + len(logs)
    idx[idx < 0] = zero
    return idx, scale, np.asarray(logs, dtype=int)


def _z_coefficients(theta, dim: int, n_b: int):
    """``C`` (1 + 2 K + n_b, nz): ``z = [F, B] @ C`` (:func:`fourier_basis`'s ``F``, the
    B-spline basis ``B``): every z component is a Fourier series in the phase (the
    torso, limb and axial angles, the oscillation; constants on ``F``'s 1) or a spline
    in time (path, heading).  One gather from the flat parameters (fewer, larger
    kernels than a column at a time: ``benchmarks/README.md``)."""
    keys = tuple(sorted(theta))
    shapes = tuple(tuple(np.shape(theta[k])) for k in keys)
    idx, scale, logs = _z_gather(keys, shapes, dim, n_b)
    flat = jnp.concatenate([jnp.reshape(theta[k], -1) for k in keys])
    v = jnp.concatenate([flat, jnp.exp(flat[logs]), jnp.zeros(1, flat.dtype)])
    return v[idx] * scale


def frame_z(theta, data: FitData, dim: int):
    """(T, nz) per-frame quantities from the parameter PyTree: one product of the
    phase's Fourier basis and the B-spline basis with the coefficients
    (:func:`_z_coefficients`)."""
    _, F = fourier_basis(theta, data.t)
    C = _z_coefficients(theta, dim, data.B.shape[1])
    return jnp.concatenate([F, data.B], -1) @ C


def phase_terms(theta, t):
    """Gait phase and the phase-dependent bases, one by one (the reference paths;
    :func:`frame_z` and :func:`dz_dphi` use :func:`fourier_basis`):
    ``(phi, limb basis, its d/dphi, osc basis b4, its d/dphi)``."""
    phi = theta["phase"] + t / jnp.exp(theta["log_T"])
    k_max = (theta["limb"].shape[-1] - 1) // 2
    ks = jnp.arange(1, k_max + 1)
    ang = TWO_PI * phi[:, None] * ks[None, :]
    n = t.shape[0]
    basis = jnp.concatenate(
        [jnp.ones((n, 1)), jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1).reshape(n, -1)], -1
    )
    dbasis = jnp.concatenate(
        [
            jnp.zeros((n, 1)),
            jnp.stack([-TWO_PI * ks * jnp.sin(ang), TWO_PI * ks * jnp.cos(ang)], -1).reshape(n, -1),
        ],
        -1,
    )
    w = TWO_PI * phi
    b4 = jnp.stack([jnp.cos(w), jnp.sin(w), jnp.cos(2 * w), jnp.sin(2 * w)], -1)
    db4 = TWO_PI * jnp.stack([-jnp.sin(w), jnp.cos(w), -2 * jnp.sin(2 * w), 2 * jnp.cos(2 * w)], -1)
    return phi, basis, dbasis, b4, db4


def dz_dphi(theta, data: FitData, nz: int, cols=None):
    """``d z / d phi`` (T, nz): the derivative of :func:`frame_z`'s Fourier part (the
    torso, limb and axial angles and the oscillation move with the phase; the rest:
    zero).  ``cols`` (static, default all): only those z columns, (T, len(cols))."""
    phi, F = fourier_basis(theta, data.t)
    n, nf = F.shape
    C = _z_coefficients(theta, data.dim, data.B.shape[1])[:nf]
    if cols is not None:
        C = C[:, np.asarray(cols)]
    K = (nf - 1) // 2
    k = TWO_PI * np.arange(1, K + 1)
    cs, sn = F[:, 1::2], F[:, 2::2]  # d/dphi: cos kw -> -2 pi k sin kw, sin -> 2 pi k cos
    dF = jnp.stack([-k * sn, k * cs], -1).reshape(n, -1)
    return dF @ C[1:]


def world3(z, R_align, joints=ALL_JOINTS, cols=None):
    """One frame, 3D: joints in data axes and ``d joints / d z`` (13, 3, 48).

    ``joints`` and ``cols`` (static; local z columns, default all 38) restrict the
    output to those joints and to the columns ``cols + (38..47)``."""
    joints = tuple(joints)
    i_ax, i_az = Z3.TILT.start, Z3.TILT.start + 1
    cs = trig(z, trig_columns(joints) + (Z3.HEADING, i_ax, i_az))  # once (kinematics.trig)
    ch, sh = cs[Z3.HEADING]
    Rz_t, Rx_t = rot_z_cs(*cs[i_az]), rot_x_cs(*cs[i_ax])
    A = matmul3(R_align, matmul3(Rz_t, Rx_t))  # R_align @ tilt(ax, az)
    M = matmul3(A, rot_y_cs(ch, sh))
    # the kinematics with M folded into the torso rotations: M X and M dX/dz directly
    # (M @ Jl per column, a broadcast product over every column, re-evaluated Jl's
    # entries in its fusion)
    MX, MJl = local_joints_and_jacobian(z, joints, cols, cs, R0=M)
    nj = len(joints)
    osc, L = z[Z3.OSC], z[Z3.SCALE]
    MXo = MX + matvec3(M, osc)[None, :]  # M (X + osc)
    W = L * MXo  # (nj, 3) before path
    Jw_local = MJl * L  # (nj, 3, len(cols))
    J_osc = jnp.broadcast_to((M * L)[None], (nj, 3, 3))
    J_L = MXo[..., None]
    w_head = A[:, 1]
    w_ax = matvec3(R_align, Rz_t[:, 0])
    w_az = R_align[:, 2]
    J_rot = jnp.stack([jnp.cross(w, W) for w in (w_head, w_ax, w_az)], -1)
    J_path = jnp.broadcast_to(jnp.eye(3)[None], (nj, 3, 3))
    J = jnp.concatenate([Jw_local, J_osc, J_L, J_rot, J_path], -1)
    return W + z[Z3.PATH][None, :], J


def world2(z, R_align, joints=ALL_JOINTS, cols=None):
    """One frame, 2D image (y down): joints and ``d joints / d z`` (13, 2, 46)
    (``joints``, ``cols``: as :func:`world3`)."""
    del R_align
    X, Jl = local_joints_and_jacobian(z, joints, cols)
    nj = len(joints)
    osc, L = z[Z2.OSC], z[Z2.SCALE]
    az, el = z[Z2.AZIMUTH], z[Z2.ELEVATION]
    Xo = X + osc[None, :]
    (_, right, up), (_, dr_az, du_az), (_, dr_el, du_el) = (
        view_basis(az, el),
        jax.jacfwd(lambda a: view_basis(a, el))(az),
        jax.jacfwd(lambda e: view_basis(az, e))(el),
    )
    P = jnp.stack([right, -up])  # (2, 3)
    U = L * jnp.sum(P[None] * Xo[:, None, :], -1)  # (13, 2)
    J_local = jnp.einsum("ij,njk->nik", P, Jl) * L
    J_osc = jnp.broadcast_to((P * L)[None], (nj, 2, 3))
    J_L = jnp.sum(P[None] * Xo[:, None, :], -1)[..., None]
    J_az = (L * jnp.stack([Xo @ dr_az, -(Xo @ du_az)], -1))[..., None]
    J_el = (L * jnp.stack([Xo @ dr_el, -(Xo @ du_el)], -1))[..., None]
    J_path = jnp.broadcast_to(jnp.eye(2)[None], (nj, 2, 2))
    J = jnp.concatenate([J_local, J_osc, J_L, J_az, J_el, J_path], -1)
    return U + z[Z2.PATH][None, :], J


def world_of(dim: int):
    """:func:`world3` or :func:`world2`."""
    return world3 if dim == 3 else world2


def _make_G(world):
    """Vectorised frame model with a JVP from the analytic per-frame Jacobian.

    optimistix materialises the Jacobian by vmapping this JVP over the parameter basis;
    the per-frame Jacobian does not depend on the tangent, so it is computed once per
    evaluation and each tangent costs one small contraction.
    """

    @jax.custom_jvp
    def G(Z, R_align):
        return jax.vmap(lambda z: world(z, R_align)[0])(Z)

    @G.defjvp
    def G_jvp(primals, tangents):
        Z, R_align = primals
        dZ, _ = tangents
        y, Jz = jax.vmap(lambda z: world(z, R_align))(Z)
        return y, jnp.einsum("tjdk,tk->tjd", Jz, dZ)

    return G


_G3 = _make_G(world3)
_G2 = _make_G(world2)


def predict(theta, data: FitData):
    """Predicted joints (T, 13, D) in data units (differentiable: custom JVP)."""
    dim = data.dim
    G = _G3 if dim == 3 else _G2
    return G(frame_z(theta, data, dim), data.R_align)
