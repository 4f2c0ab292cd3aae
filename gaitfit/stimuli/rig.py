"""The motion model as a skeleton of rigid bones, from any 3D walk with the 13 joints.

A :class:`Rig` holds, for every frame, one rigid transform ``(R, o)`` per bone of
:data:`BONES` (``world = R @ local + o``; the columns of ``R`` are the bone's local x
forward, y up / along the bone toward its proximal joint, z to the walker's right):

- ``shoulder`` / ``hip``: the shoulder and hip torso circles of Building the Basic Model,
  both centred on the center of moment Cm (the point ``s/(s+h)`` of the way from the
  shoulder midpoint to the hip midpoint, Formula 1), z along the shoulder (hip) line, y
  toward the shoulder midpoint (away from the hip midpoint);
- ``head``: at the head point, oriented as the shoulders;
- ``r_humerus`` .. ``l_tibia``: at the proximal joint, y from the distal joint toward the
  proximal one, z the parent's lateral axis made orthogonal (Table 3's parenting: humerus
  <- shoulder circle, ulna <- humerus, femur <- hip circle, tibia <- femur).

Positions are placed in the *body world frame* of :mod:`gaitfit.model.walker` (x forward,
y up, z right): a trajectory in any orientation is rotated so that its up axis
(:func:`gaitfit.core.bodyframe.up_vector`) is y and its direction of travel is x.  Units
stay the trajectory's; :attr:`Rig.torso` is the mean torso length in those units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.bodyframe import up_vector
from ..core.params import LIMB_SEGMENTS, WalkerParams
from ..core.trajectory import JOINT_INDEX, Trajectory
from ..errors import GaitfitError

__all__ = ["BONES", "BONE_INDEX", "Rig", "rig_from", "body_world_positions"]

#: Bones in transform order.
BONES: tuple[str, ...] = ("shoulder", "hip", "head", *LIMB_SEGMENTS)
BONE_INDEX = {b: i for i, b in enumerate(BONES)}
_J = JOINT_INDEX
_LIMBS = (  # bone, proximal joint, distal joint, parent bone
    ("r_humerus", "r_shoulder", "r_elbow", "shoulder"),
    ("r_ulna", "r_elbow", "r_wrist", "r_humerus"),
    ("l_humerus", "l_shoulder", "l_elbow", "shoulder"),
    ("l_ulna", "l_elbow", "l_wrist", "l_humerus"),
    ("r_femur", "r_hip", "r_knee", "hip"),
    ("r_tibia", "r_knee", "r_ankle", "r_femur"),
    ("l_femur", "l_hip", "l_knee", "hip"),
    ("l_tibia", "l_knee", "l_ankle", "l_femur"),
)


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def _frame(y, z_hint):
    """Right-handed frames (T, 3, 3) with columns x, y, z from a y axis and a z hint."""
    y = _unit(y)
    z = _unit(z_hint - np.sum(z_hint * y, -1, keepdims=True) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


@dataclass(frozen=True)
class Rig:
    """Per-frame bone transforms and the skeleton's mean dimensions.

    Attributes:
        R: ``(T, B, 3, 3)`` bone rotations (columns: local x, y, z in world).
        o: ``(T, B, 3)`` bone origins (world, the trajectory's units).
        joints: ``(T, 13, 3)`` the joints in the body world frame.
        cm: ``(T, 3)`` the center of moment.
        torso: mean shoulder-midpoint to hip-midpoint distance (units per torso unit).
        dims: mean dimensions in torso units: ``s``, ``h`` (shoulder and hip widths),
            ``t_s``, ``t_h`` (Cm to shoulder / hip midpoint), ``humerus``, ``ulna``,
            ``femur``, ``tibia``, ``head`` (shoulder midpoint to head point).
        fps: frame rate.
    """

    R: np.ndarray
    o: np.ndarray
    joints: np.ndarray
    cm: np.ndarray
    torso: float
    dims: dict
    fps: float

    @property
    def n_frames(self) -> int:
        return self.R.shape[0]


def body_world_positions(pos: np.ndarray) -> np.ndarray:
    """Rotate ``(T, 13, 3)`` positions so that up is +y and the walk goes along +x."""
    up = up_vector(pos)
    lat = np.nanmean((pos[:, _J["r_hip"]] - pos[:, _J["l_hip"]]), axis=0)
    lat = lat - (lat @ up) * up
    if not np.linalg.norm(lat) > 0:
        raise GaitfitError("the hips have no lateral extent; cannot orient the walker")
    z = lat / np.linalg.norm(lat)
    x = np.cross(up, z)
    # a walk that progresses: its net direction of travel is x (exactly, for a walker
    # synthesized along x), unless it disagrees with the facing (walking backward)
    mid = 0.5 * (pos[:, _J["r_hip"]] + pos[:, _J["l_hip"]])
    disp = mid[-1] - mid[0]
    disp = disp - (disp @ up) * up
    torso = np.nanmean(np.linalg.norm(
        pos[:, _J["r_shoulder"]] + pos[:, _J["l_shoulder"]] - 2 * mid, axis=-1)) / 2  # fmt: skip
    if np.linalg.norm(disp) > 0.3 * torso and disp @ x > 0.5 * np.linalg.norm(disp):
        x = disp / np.linalg.norm(disp)
        z = np.cross(x, up)
    rot = np.stack([x, up, z])  # rows: new axes in old coordinates
    return pos @ rot.T


def _dims(j: np.ndarray, cm: np.ndarray, torso: float) -> dict:
    def dist(a, b):
        return float(np.mean(np.linalg.norm(j[:, _J[a]] - j[:, _J[b]], axis=-1))) / torso

    ms = 0.5 * (j[:, _J["r_shoulder"]] + j[:, _J["l_shoulder"]])
    mh = 0.5 * (j[:, _J["r_hip"]] + j[:, _J["l_hip"]])
    return {
        "s": dist("r_shoulder", "l_shoulder"),
        "h": dist("r_hip", "l_hip"),
        "t_s": float(np.mean(np.linalg.norm(ms - cm, axis=-1))) / torso,
        "t_h": float(np.mean(np.linalg.norm(mh - cm, axis=-1))) / torso,
        "humerus": 0.5 * (dist("r_shoulder", "r_elbow") + dist("l_shoulder", "l_elbow")),
        "ulna": 0.5 * (dist("r_elbow", "r_wrist") + dist("l_elbow", "l_wrist")),
        "femur": 0.5 * (dist("r_hip", "r_knee") + dist("l_hip", "l_knee")),
        "tibia": 0.5 * (dist("r_knee", "r_ankle") + dist("l_knee", "l_ankle")),
        "head": float(np.mean(np.linalg.norm(j[:, _J["head"]] - ms, axis=-1))) / torso,
    }


def rig_from(source, *, fps: float = 30.0, cycles: float = 1.0, times=None) -> Rig:
    """Build a :class:`Rig` from ``WalkerParams`` (synthesized at ``times`` or ``fps`` /
    ``cycles``), a 3D :class:`~gaitfit.core.trajectory.Trajectory` or a ``(T, 13, 3)``
    array (body world frame assumed for arrays and world trajectories; any orientation
    is re-oriented)."""
    if isinstance(source, WalkerParams):
        from ..model.walker import synthesize

        source = synthesize(source, fps=fps, cycles=cycles, times=times)
    if isinstance(source, Trajectory):
        fps = float(source.fps)
        pos = np.asarray(source.canonical().positions, float)
    else:
        pos = np.asarray(source, float)
    if pos.ndim != 3 or pos.shape[1:] != (13, 3):
        raise GaitfitError(
            f"actors need 3D positions of the 13 joints, shape (frames, 13, 3); got "
            f"{tuple(pos.shape)} (a 2D track cannot drive an actor: fit it first)"
        )
    if pos.shape[0] < 1 or not np.all(np.isfinite(pos)):
        raise GaitfitError(
            "actors need every joint in every frame; fill the gaps first (or drive the "
            "actor with the fitted walker)"
        )
    j = body_world_positions(pos)
    rs, ls, rh, lh = (j[:, _J[n]] for n in ("r_shoulder", "l_shoulder", "r_hip", "l_hip"))
    s = np.linalg.norm(rs - ls, axis=-1)
    h = np.linalg.norm(rh - lh, axis=-1)
    ms, mh = 0.5 * (rs + ls), 0.5 * (rh + lh)
    cm = ms + (mh - ms) * (s / (s + h))[:, None]  # Formula (1) along the torso line
    torso = float(np.mean(np.linalg.norm(ms - mh, axis=-1)))
    if not torso > 0:
        raise GaitfitError("shoulders and hips coincide; not a walker")
    T = j.shape[0]
    R = np.zeros((T, len(BONES), 3, 3))
    o = np.zeros((T, len(BONES), 3))
    R[:, 0] = _frame(ms - cm, rs - ls)
    o[:, 0] = cm
    R[:, 1] = _frame(cm - mh, rh - lh)
    o[:, 1] = cm
    R[:, 2] = R[:, 0]
    o[:, 2] = j[:, _J["head"]]
    for name, prox, dist, parent in _LIMBS:
        b = BONE_INDEX[name]
        R[:, b] = _frame(j[:, _J[prox]] - j[:, _J[dist]], R[:, BONE_INDEX[parent], :, 2])
        o[:, b] = j[:, _J[prox]]
    return Rig(R=R, o=o, joints=j, cm=cm, torso=torso, dims=_dims(j, cm, torso), fps=fps)
