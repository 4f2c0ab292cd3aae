"""The thesis's 3D motion model (Methods: Building the Basic Model, Creating the Basic
Motion), as one pure, differentiable JAX function of (params, time).

Frame (the *body world frame*): x forward (walking direction), y up, z to the walker's
right; right-handed; lengths in torso units times ``params.torso_length``.  The walker
walks along +x; at ``phase`` 0 it is in right-foot-forward double support (frame 1).

Structure (Building the Basic Model):

- The center of moment ``Cm`` is the intersection of the diagonals right shoulder - left
  hip and left shoulder - right hip, so it lies ``t_s = s/(s+h)`` below the shoulder
  midpoint and ``t_h = h/(s+h)`` above the hip midpoint (Formula 1).
- The shoulder torso circle (radius ``t_s``) and the hip torso circle (radius ``t_h``) are
  centred on Cm; the shoulder circle (diameter s, horizontal) sits at the 12 o'clock point
  of the first, the hip circle (diameter h) at the 6 o'clock point of the second.
- Shoulder and hip rotations (Table 2) are applied to the torso circles, i.e. about axes
  through Cm, in the order ``R = R_yaw @ R_roll @ R_pitch`` (pitch innermost).  With this
  order the horizontal angle of the shoulder (hip) line is exactly the yaw and its
  elevation exactly the roll, so the indices read back the parameters.
- Arms hang from the shoulder points and legs from the hip points, parented as in
  Table 3: humerus <- shoulder circle, ulna <- humerus, femur <- hip circle, tibia <- femur.
  The head is 0.6 above and 0.06 forward of the shoulder midpoint, parented to the
  shoulder torso structure.

Time courses and signs (the thesis gives amplitudes only; signs come from "The Walk
Cycle"), with ``phi`` the gait phase in cycles:

- roll (x), positive = right side up:  hip ``+A_hx sin(2 pi phi)``, shoulder
  ``-A_sx sin(2 pi phi)``: at right single support (phi = 1/4) the right hip is up and the
  right shoulder down.
- yaw (y), positive = right side forward: hip ``+A_hy cos(2 pi phi)``, shoulder
  ``-A_sy cos(2 pi phi)``: at left-foot-forward double support (phi = 1/2) the right hip
  is back and the right shoulder forward.
- pitch (z), positive = the structure tips forward (its top moves forward): shoulders
  the constant lean ``A_sz`` (Cutting's ``calc_lean`` in Appendix A is a constant,
  1.875 deg at TIME 300 against Table 2's 2.00; a lean varying as ``A sin^2``, our earlier
  reading of "body lean occurring maximally at each single support", moves the shoulders
  forward and back at 2f and breaks Table 1's shoulder x-excursion), hips the constant
  ``A_hz`` ("the consistent tilt of the hips forward").  docs/conventions.md has the
  numbers.
- Table 3 limb rotations, in Table 3's own signs: z positive = the distal end moves
  *backward*, x positive = the distal end moves toward the walker's *left*.  Evidence:
  the right femur is at z = -35 when the right foot is forward (frame 1) and the right arm
  "back approximately 15 degrees" is z = +15; the right femur's x = +5 and the left's
  x = -5 both put the feet "beneath the center of gravity rather than directly beneath the
  hip joints".  No right-handed frame reproduces both signs with the right-hand rule
  (the triad x forward, z left, y up is left-handed), so the convention is fixed
  anatomically here.  A segment's rotation relative to its parent is
  ``R_x(theta_x) @ R_flex(theta_z)`` (flexion in the sagittal plane first).
- The body moves forward ``2 * step`` per cycle and bounces ``-bounce * cos(4 pi phi)``
  (lowest at double support).

Key frames of Table 3 sit at phases ``(frame - 1) / 35`` (frame 36 equals frame 1, so a
cycle is 35 frames); the thesis's "each [quarter] taking 9 frames" is only approximately
consistent with that (frame 18 is at phase 0.486, not 0.5).  The torso sinusoids use the
exact half cycle.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.params import WalkerParams
from ..core.rotations import limb_rotation, matmul3, matvec3, torso_rotation
from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError

__all__ = [
    "body_joints",
    "joints_from_angles",
    "positions",
    "positions_at_phase",
    "synthesize",
    "rotation_angles",
    "limb_angles",
    "torso_rotation",
    "sample_times",
]

_TWO_PI = 2.0 * jnp.pi


def rotation_angles(params: WalkerParams, phi) -> dict[str, Float[Array, "3"]]:
    """Anatomical (roll, yaw, pitch) in degrees of the shoulders and hips at phase ``phi``."""
    s = params.shoulder_rotation_deg
    h = params.hip_rotation_deg
    sn, cs = jnp.sin(_TWO_PI * phi), jnp.cos(_TWO_PI * phi)
    shoulder = jnp.stack([-s[0] * sn, -s[1] * cs, s[2] * jnp.ones_like(phi)])
    hip = jnp.stack([h[0] * sn, h[1] * cs, h[2] * jnp.ones_like(phi)])
    return {"shoulder": shoulder, "hip": hip}


def limb_angles(params: WalkerParams, phi) -> Float[Array, "8 2"]:
    """Table 3 limb angles (degrees, Table 3 signs) at phase ``phi``: ``(segment, x|z)``."""
    c = params.limb_deg
    k_max = (c.shape[-1] - 1) // 2
    ks = jnp.arange(1, k_max + 1)
    basis = jnp.concatenate(
        [
            jnp.ones((1,)),
            jnp.stack([jnp.cos(_TWO_PI * ks * phi), jnp.sin(_TWO_PI * ks * phi)], -1).reshape(-1),
        ]
    )
    return c @ basis


def joints_from_angles(
    shoulder_width, hip_width, shoulder_ang, hip_ang, limb_ang, segment_lengths, head_offset
) -> Float[Array, "13 3"]:
    """The 13 joints relative to Cm from the per-frame angles (all radians).

    ``shoulder_ang``/``hip_ang``: (roll, yaw, pitch); ``limb_ang``: ``(8, 2)`` Table 3
    (x, z) angles with Table 3's signs.  Pure function of per-frame quantities; the fitter
    differentiates it once per frame (see :mod:`gaitfit.fit`).
    """
    s_w, h_w = shoulder_width, hip_width
    t_s = s_w / (s_w + h_w)
    t_h = h_w / (s_w + h_w)
    Rs = torso_rotation(shoulder_ang[0], shoulder_ang[1], shoulder_ang[2])
    Rh = torso_rotation(hip_ang[0], hip_ang[1], hip_ang[2])
    zero = jnp.zeros_like(t_s)
    r_sho = matvec3(Rs, jnp.stack([zero, t_s, s_w / 2]))
    l_sho = matvec3(Rs, jnp.stack([zero, t_s, -s_w / 2]))
    head = matvec3(Rs, jnp.stack([head_offset[1], t_s + head_offset[0], zero]))
    r_hip = matvec3(Rh, jnp.stack([zero, -t_h, h_w / 2]))
    l_hip = matvec3(Rh, jnp.stack([zero, -t_h, -h_w / 2]))
    la = limb_ang
    L_fem, L_tib, L_hum, L_uln = (segment_lengths[i] for i in range(4))

    def chain(R_parent, root, i_prox, L_prox, L_dist):
        # the segment points along -y of its frame: R @ (0, -1, 0) = -R[:, 1]
        Rp = matmul3(R_parent, limb_rotation(la[i_prox, 0], la[i_prox, 1]))
        mid = root - L_prox * Rp[:, 1]
        Rd = matmul3(Rp, limb_rotation(la[i_prox + 1, 0], la[i_prox + 1, 1]))
        end = mid - L_dist * Rd[:, 1]
        return mid, end

    r_elb, r_wri = chain(Rs, r_sho, 0, L_hum, L_uln)
    l_elb, l_wri = chain(Rs, l_sho, 2, L_hum, L_uln)
    r_kne, r_ank = chain(Rh, r_hip, 4, L_fem, L_tib)
    l_kne, l_ank = chain(Rh, l_hip, 6, L_fem, L_tib)
    return jnp.stack(
        [head, r_sho, l_sho, r_elb, l_elb, r_wri, l_wri, r_hip, l_hip, r_kne, l_kne, r_ank, l_ank]
    )


def body_joints(params: WalkerParams, phi) -> Float[Array, "13 3"]:
    """The 13 joints at gait phase ``phi`` relative to Cm at rest (torso units, no
    forward progression, no bounce), body world axes."""
    ang = rotation_angles(params, phi)
    return joints_from_angles(
        params.shoulder_width,
        params.hip_width,
        jnp.deg2rad(ang["shoulder"]),
        jnp.deg2rad(ang["hip"]),
        jnp.deg2rad(limb_angles(params, phi)),
        params.segment_lengths,
        params.head_offset,
    )


def _rest_height(params: WalkerParams):
    """Height of Cm above the ground at rest: hip circle radius plus straight legs."""
    s_w, h_w = params.shoulder_width, params.hip_width
    return h_w / (s_w + h_w) + params.segment_lengths[0] + params.segment_lengths[1]


def positions_at_phase(params: WalkerParams, phi) -> Float[Array, "13 3"]:
    """Joints at phase ``phi`` (cycles since phase 0, may exceed 1) in the body world frame,
    with forward progression (2 steps per cycle) and bounce, scaled by ``torso_length``."""
    local = body_joints(params, phi)
    offset = jnp.stack(
        [
            2.0 * params.step * phi,
            _rest_height(params) - params.bounce * jnp.cos(2.0 * _TWO_PI * phi),
            jnp.zeros_like(phi),
        ]
    )
    return params.torso_length * (local + offset)


def positions(params: WalkerParams, times: Float[Array, " T"]) -> Float[Array, "T 13 3"]:
    """Joint positions at ``times`` (seconds): ``(T, 13, 3)``, body world frame."""
    times = jnp.asarray(times, dtype=float)
    phis = params.phase + times / params.period_s
    return jax.vmap(lambda ph: positions_at_phase(params, ph))(phis)


def sample_times(params: WalkerParams, *, fps: float = 30.0, cycles: float = 1.0) -> np.ndarray:
    """Frame times covering ``cycles`` gait cycles at ``fps`` (end excluded)."""
    if not np.isfinite(fps) or fps <= 0:
        raise GaitfitError(f"fps must be a positive number, got {fps}")
    if not np.isfinite(cycles) or cycles <= 0:
        raise GaitfitError(f"cycles must be a positive number, got {cycles}")
    n = int(round(float(cycles) * float(params.period_s) * fps))
    if n < 2:
        raise GaitfitError(f"{cycles} cycles at {fps} fps is fewer than 2 frames")
    if n > 5_000_000:
        raise GaitfitError(f"{n} frames is too many; lower --cycles or --fps")
    return np.arange(n) / float(fps)


_positions_jit = eqx.filter_jit(positions)


def synthesize(
    params: WalkerParams,
    *,
    fps: float = 30.0,
    cycles: float = 1.0,
    times=None,
    units: str | None = None,
) -> Trajectory:
    """Sample the walker into a :class:`Trajectory` (body world frame, x forward, y up,
    z right).  ``times`` (seconds) overrides ``fps``/``cycles``."""
    if times is None:
        times = sample_times(params, fps=fps, cycles=cycles)
    else:
        times = np.asarray(times, dtype=float)
    pos = np.asarray(_positions_jit(params, jnp.asarray(times)))
    if units is None:
        units = "torso" if float(params.torso_length) == 1.0 else "unknown"
    return Trajectory(
        positions=pos, times=times, joints=JOINTS, fps=float(fps), units=units, coords="world"
    )
