"""The rotation indices of a fitted 3D walker as line angles (issue 13, build item 2).

A rotation amplitude about an axis is the first-harmonic amplitude, at the gait
frequency, of that line's angle (the shoulder line, the hip line) in the body frame with
the heading removed: roll is the line's elevation above the horizontal, yaw its angle in
the horizontal plane from the walker's facing direction (the direct estimator's
definition, :func:`gaitfit.direct.direct_series`).  The fitted model's lines are turned
by its torso angles (:func:`~.forward.torso_angles`, ``R_yaw R_roll R_pitch`` of
:func:`gaitfit.core.rotations.torso_rotation`) and then by the fitted body tilt, which
tips the torso's yaw axis off the vertical (a forward lean mixes roll into yaw).

For an upright walker of the thesis's model (Table 2: ``-a_x sin, -a_y cos``; pitch
applied first, about the line itself) the line's elevation is the roll angle and its
horizontal angle the yaw angle exactly, so the amplitudes are Table 2's ``a_x, a_y,
b_x, b_y`` (tests/fitting/test_lines.py).  The amplitude is a DFT over
:data:`N_PHASE` phases of one cycle: exact for the model's two harmonics.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..core.rotations import rot_y, tilt, torso_rotation
from .forward import TWO_PI, torso_angles

__all__ = [
    "N_PHASE",
    "LINE_LEAVES",
    "heading_projector",
    "heading_wobble",
    "line_amplitudes",
    "line_amplitudes_and_grad",
]

#: phases per cycle of the DFT (the angles carry harmonics 1 and 2 and the small
#: products of the rotations: 32 phases resolve them to < 1e-12 deg)
N_PHASE = 32

#: the leaves the line amplitudes depend on (3D fits)
LINE_LEAVES = ("rot_s", "rot_h", "torso_q", "torso_h2", "torso_c", "tilt", "heading")

_EZ = jnp.array([0.0, 0.0, 1.0])  # body lateral (the lines' rest direction)
_EX = jnp.array([1.0, 0.0, 0.0])  # body forward
_EY = jnp.array([0.0, 1.0, 0.0])  # body up


def _components(a):
    """First-harmonic (cos, sin) components of samples ``a`` (N_PHASE,) over one cycle."""
    w = TWO_PI * jnp.arange(N_PHASE) / N_PHASE
    return jnp.stack([2.0 * jnp.mean(a * jnp.cos(w)), 2.0 * jnp.mean(a * jnp.sin(w))])


def _norm(c):
    return jnp.sqrt(c @ c + 1e-300)


def heading_wobble(B, t, phi, psi=None, trend_deg: int = 3):
    """The heading's wobble at the gait frequency, relative to the walking direction:
    ``(proj (2, nb), w0 (2,))`` with first-harmonic (cos, sin) components, at the gait
    phase ``phi`` (T,), of ``heading(t) - psi(t)`` equal to ``proj @ heading + w0``
    (``B`` (T, nb) the heading spline's basis over the fitted frames, times ``t``).

    The components are those of the direct estimator's regression
    (:func:`gaitfit.direct.direct_indices`: a polynomial trend of degree ``trend_deg``
    and harmonics 1-2 of the gait frequency), so that a yaw read about the walking
    direction ``psi`` (rad; the fitted walker's own path direction, ``None``: a trend
    only) is the fitted line's periodic yaw plus this wobble: on a short real walk
    the fitted facing spline and the path direction part by a few degrees along a
    curve that such a regression partly reads as a first harmonic (CMU 35_01: 0.68 deg
    added to the shoulder yaw and taken from the hip yaw's, docs/conventions.md).
    The phase is taken at its fitted value (its effect here is second order)."""
    t = np.asarray(t, float)
    u = (t - t.min()) / max(float(np.ptp(t)), 1e-12) * 2.0 - 1.0
    w = TWO_PI * np.asarray(phi, float)
    cols = [u**k for k in range(int(trend_deg) + 1)]
    cols += [np.cos(w), np.sin(w), np.cos(2 * w), np.sin(2 * w)]
    P = np.linalg.pinv(np.stack(cols, -1))[int(trend_deg) + 1 : int(trend_deg) + 3]
    w0 = np.zeros(2) if psi is None else -P @ np.asarray(psi, float)
    return P @ np.asarray(B, float), w0


def heading_projector(B, t, phi) -> np.ndarray:
    """(2, nb): :func:`heading_wobble`'s ``proj`` with a cubic trend (the heading's own
    wobble at the gait frequency, no walking direction)."""
    return heading_wobble(B, t, phi)[0]


def line_amplitudes(leaves: dict, bbar, proj, R_align, travel, w0=None):
    """(4,) first-harmonic amplitudes in degrees: shoulder roll, shoulder yaw, hip roll,
    hip yaw.

    ``leaves``: the :data:`LINE_LEAVES` of a 3D fit (``heading`` spline coefficients,
    ``tilt`` (2,) rad); ``bbar`` (nb,): the mean B-spline row over the fitted frames
    (``bbar @ heading``: the mean heading); ``proj`` (2, nb): :func:`heading_projector`,
    the heading's own wobble at the gait frequency, added to both yaws (``R_y(d) e_z``
    turns a line's horizontal angle by ``d``); ``R_align`` (3, 3): the problem's axes;
    ``travel`` (3,): the unit direction of travel in data axes (the fitted path's
    displacement), or zeros for a walker that does not travel (then its facing);
    ``w0`` (2,): :func:`heading_wobble`'s offset (the walking direction's part; default
    none).

    The frame is the direct estimator's (:func:`gaitfit.direct.walking_up`): up is the
    model's body vertical ``R_align tilt e_y`` without its component along the travel
    (a forward lean is not a change of the vertical; a tilt that only corrects data
    recorded in a rotated frame turns the walker and the frame alike), forward the
    travel perpendicular to it."""
    phi = jnp.arange(N_PHASE) / N_PHASE
    ang = jnp.deg2rad(torso_angles(leaves, phi))  # (N, 6)
    A = R_align @ tilt(leaves["tilt"][0], leaves["tilt"][1])
    M = A @ rot_y(bbar @ leaves["heading"])
    ub = A @ _EY
    moving = jnp.linalg.norm(travel) > 0.5
    f0 = jnp.where(moving, travel, M @ _EX)
    u = ub - (ub @ f0) * f0
    u = u / jnp.linalg.norm(u)
    f = f0 - (f0 @ u) * u
    f = f / jnp.linalg.norm(f)
    r = jnp.cross(f, u)

    def angles(a):  # one line: elevation (roll) and horizontal angle (yaw), rad
        v = M @ torso_rotation(a[0], a[1], a[2]) @ _EZ
        roll = jnp.arcsin(jnp.clip(v @ u, -1.0, 1.0))
        yaw = jnp.arctan2(v @ f, v @ r)
        return roll, yaw

    wobble = proj @ leaves["heading"] + (0.0 if w0 is None else w0)
    out = []
    for part in (ang[:, 0:3], ang[:, 3:6]):
        roll, yaw = jax.vmap(angles)(part)
        out += [_norm(_components(roll)), _norm(_components(yaw) + wobble)]
    return jnp.rad2deg(jnp.stack(out))


_value_and_jac = jax.jit(
    lambda leaves, *a: (line_amplitudes(leaves, *a), jax.jacfwd(line_amplitudes)(leaves, *a))
)


def line_amplitudes_and_grad(
    th: dict, bbar, proj, R_align=None, travel=None, w0=None
) -> tuple[np.ndarray, dict]:
    """:func:`line_amplitudes` of a fitted ``th`` (numpy) and its Jacobian per leaf
    (``{leaf: (4, leaf.size)}``, ravel order); ``R_align`` default the identity,
    ``travel`` default none (the facing), ``w0`` default zeros (held fixed: the
    walking direction's part of the wobble, as the direct estimator holds its heading
    fixed)."""
    leaves = {k: jnp.asarray(th[k], dtype=float) for k in LINE_LEAVES if k in th}
    R = np.eye(3) if R_align is None else np.asarray(R_align, float)
    tv = np.zeros(3) if travel is None else np.asarray(travel, float)
    w0 = np.zeros(2) if w0 is None else np.asarray(w0, float)
    args = [jnp.asarray(x, dtype=float) for x in (bbar, proj, R, tv, w0)]
    val, jac = _value_and_jac(leaves, *args)
    return np.asarray(val), {k: np.asarray(v).reshape(4, -1) for k, v in jac.items()}
