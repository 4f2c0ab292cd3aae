"""The :class:`Trajectory` container: joint positions over time, NaN for missing.

Conventions (DESIGN.md):

- ``positions`` has shape ``(frames, joints, dim)`` with ``dim`` 2 or 3, float, NaN where a
  joint was not seen.
- ``joints`` is a tuple of names; the canonical 13 are :data:`JOINTS`, in that order.
- ``coords`` is ``"world"`` (any right-handed frame, any units) or ``"image"`` (pixels, x to
  the right, y *down*, centre of the top-left pixel at (0, 0), as in OpenCV/scikit-image).
- gaitfit's own synthesized walkers are in the *body world frame*: x forward (walking
  direction), y up, z to the walker's right (right-handed), in units of ``units``.
"""

from __future__ import annotations

from typing import Literal

import equinox as eqx
import numpy as np
from jaxtyping import Float

from ..errors import GaitfitError

__all__ = ["JOINTS", "JOINT_INDEX", "Trajectory"]

#: Canonical point-light joints, in this order (DESIGN.md).
JOINTS: tuple[str, ...] = (
    "head",
    "r_shoulder",
    "l_shoulder",
    "r_elbow",
    "l_elbow",
    "r_wrist",
    "l_wrist",
    "r_hip",
    "l_hip",
    "r_knee",
    "l_knee",
    "r_ankle",
    "l_ankle",
)
#: Name -> column index in :data:`JOINTS`.
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}


class Trajectory(eqx.Module):
    """Joint positions over time (immutable).

    Attributes:
        positions: ``(frames, joints, dim)`` float array, NaN = missing.
        times: ``(frames,)`` seconds.
        joints: joint names, one per column of ``positions``.
        fps: nominal frame rate in Hz.
        units: length unit of ``positions`` (``"torso"``, ``"mm"``, ``"m"``, ``"px"`` ...).
        coords: ``"world"`` or ``"image"`` (image: x right, y down, pixels).
    """

    positions: Float[np.ndarray, "frames joints dim"]
    times: Float[np.ndarray, " frames"]
    joints: tuple[str, ...] = eqx.field(static=True, default=JOINTS)
    fps: float = eqx.field(static=True, default=30.0)
    units: str = eqx.field(static=True, default="torso")
    coords: Literal["world", "image"] = eqx.field(static=True, default="world")

    def __check_init__(self):
        pos = self.positions
        if not hasattr(pos, "ndim") or pos.ndim != 3:
            raise GaitfitError(
                f"trajectory positions must have shape (frames, joints, 2|3), got "
                f"{getattr(pos, 'shape', type(pos))}; reshape the data"
            )
        if pos.shape[2] not in (2, 3):
            raise GaitfitError(
                f"trajectory positions must be 2D or 3D points, got dim {pos.shape[2]}"
            )
        if pos.shape[1] != len(self.joints):
            raise GaitfitError(
                f"trajectory has {pos.shape[1]} joint columns but {len(self.joints)} names"
            )
        if self.times.shape != (pos.shape[0],):
            raise GaitfitError(f"trajectory has {pos.shape[0]} frames but {self.times.shape} times")
        if self.coords not in ("world", "image"):
            raise GaitfitError(f"coords must be 'world' or 'image', got {self.coords!r}")

    @classmethod
    def from_array(
        cls,
        positions,
        *,
        fps: float = 30.0,
        times=None,
        joints: tuple[str, ...] = JOINTS,
        units: str = "torso",
        coords: str = "world",
    ) -> Trajectory:
        """Build from an array ``(frames, joints, dim)``; ``times`` default ``arange/fps``."""
        pos = np.asarray(positions, dtype=float)
        if times is None:
            times = np.arange(pos.shape[0] if pos.ndim == 3 else 0) / float(fps)
        return cls(
            positions=pos,
            times=np.asarray(times, dtype=float),
            joints=tuple(joints),
            fps=float(fps),
            units=units,
            coords=coords,
        )

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        """2 or 3."""
        return int(self.positions.shape[2])

    @property
    def valid(self) -> np.ndarray:
        """``(frames, joints)`` bool: joint seen (all coordinates finite)."""
        return np.all(np.isfinite(np.asarray(self.positions)), axis=-1)

    def joint(self, name: str) -> np.ndarray:
        """``(frames, dim)`` positions of one joint by name."""
        try:
            return np.asarray(self.positions)[:, self.joints.index(name)]
        except ValueError:
            raise GaitfitError(
                f"joint {name!r} not in trajectory (has {', '.join(self.joints)})"
            ) from None

    def canonical(self) -> Trajectory:
        """The same data with columns in :data:`JOINTS` order; absent joints become NaN."""
        if self.joints == JOINTS:
            return self
        pos = np.asarray(self.positions)
        out = np.full((pos.shape[0], len(JOINTS), pos.shape[2]), np.nan)
        for i, name in enumerate(JOINTS):
            if name in self.joints:
                out[:, i] = pos[:, self.joints.index(name)]
        return Trajectory(
            positions=out,
            times=np.asarray(self.times),
            joints=JOINTS,
            fps=self.fps,
            units=self.units,
            coords=self.coords,
        )

    def slice(self, start: int | None = None, stop: int | None = None) -> Trajectory:
        """Frames ``start:stop`` as a new trajectory."""
        return Trajectory(
            positions=np.asarray(self.positions)[start:stop],
            times=np.asarray(self.times)[start:stop],
            joints=self.joints,
            fps=self.fps,
            units=self.units,
            coords=self.coords,
        )

    def with_positions(self, positions, *, units: str | None = None) -> Trajectory:
        """Copy with new positions (same frames and joints)."""
        return Trajectory(
            positions=np.asarray(positions, dtype=float),
            times=np.asarray(self.times),
            joints=self.joints,
            fps=self.fps,
            units=self.units if units is None else units,
            coords=self.coords,
        )
