"""Walkers seen from the side: :func:`side_view` and :func:`plot_trajectory`.

A 3D trajectory is drawn from the walker's right side (azimuth 0, DESIGN.md "Views":
forward to the right, up up), whatever its orientation (up and forward are found from
the data by :func:`gaitfit.core.bodyframe.side_basis`); a 2D image trajectory is drawn
as the camera saw it (image y down is flipped to up).  Units are those of the data.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core.bodyframe import side_basis
from ..core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from ..errors import GaitfitError
from .common import draw_figure, joint_colour, new_axes

__all__ = ["side_view", "plot_trajectory"]

_J = JOINT_INDEX


def side_view(traj: Trajectory) -> np.ndarray:
    """``(frames, 13, 2)`` positions as seen from the walker's right (forward, up).

    3D data: up is the coordinate axis nearest to ankles -> head, forward the mean hip
    velocity (on a treadmill, the main horizontal direction of the ankles' swing).
    2D image data: ``(x, -y)``.  Units are those of the data.
    """
    traj = traj.canonical()
    p = np.asarray(traj.positions, float)
    if traj.dim == 2:
        return p * [1.0, -1.0 if traj.coords == "image" else 1.0]
    return p @ side_basis(p)


def plot_trajectory(
    traj: Trajectory,
    *,
    joints: Sequence[str] | None = None,
    figure_at: Sequence[int] | int | None = 0,
    relative: bool = False,
    ax=None,
):
    """Joint paths (side view) with the point-light figure at the frames ``figure_at``.

    ``relative=True`` subtracts the hip midpoint of each frame, so the paths become the
    orbits about the body; ``joints`` limits the paths drawn (default: all 13).
    """
    ax = new_axes(ax, (7.0, 3.5))
    q = side_view(traj)
    if relative:
        pel = 0.5 * (q[:, _J["r_hip"]] + q[:, _J["l_hip"]])
        q = q - pel[:, None, :]
    names = list(joints) if joints is not None else list(JOINTS)
    for name in names:
        if name not in _J:
            raise GaitfitError(f"unknown joint {name!r}; use one of {', '.join(JOINTS)}")
        pj = q[:, _J[name]]
        ax.plot(pj[:, 0], pj[:, 1], "-", lw=0.8, color=joint_colour(name), alpha=0.6)
    if figure_at is not None:
        frames = [figure_at] if np.ndim(figure_at) == 0 else list(figure_at)
        for f in frames:
            draw_figure(ax, q[int(f)], size=14, lw=1.0)
    ax.set_aspect("equal", adjustable="datalim")
    u = traj.units
    ax.set_xlabel(f"forward ({u})" if traj.dim == 3 else f"image x ({u})")
    ax.set_ylabel(f"up ({u})" if traj.dim == 3 else f"image -y ({u})")
    ax.set_title("joint paths" + (" relative to the hips" if relative else ""))
    return ax
