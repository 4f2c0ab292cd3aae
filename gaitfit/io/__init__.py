"""Trajectory readers and writers, chosen by file extension.

``read_trajectory(path)`` returns a canonical :class:`~gaitfit.Trajectory`; unknown or
unreadable files raise :class:`~gaitfit.errors.GaitfitError` with a one-line message.

The registry is the one table :data:`FORMATS` below, built here from the format modules
(``_csv``, ``_mocap``); :data:`READERS` and :data:`WRITERS` are its views keyed by
lower-case suffix.  A new format is one row of :data:`FORMATS`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import MappingProxyType
from typing import NamedTuple

from ..core.trajectory import Trajectory
from ..errors import GaitfitError
from ._bvh import bvh_positions, parse_bvh
from ._csv import read_csv, read_npz, write_csv, write_npz
from ._mapping import (
    MAPPING_HELP,
    functional_joint_centre,
    hip_markers_from_centres,
    map_markers,
    rigid_frames,
)
from ._mocap import (
    CMU_UNIT_M,
    MocapInfo,
    detect_up_axis,
    hip_joint_centres,
    load_mapping,
    read_amc,
    read_bvh,
    read_c3d,
    read_kinect,
    read_mocap,
    read_trc,
    write_c3d,
    write_trc,
)

__all__ = [
    "FORMATS",
    "Format",
    "READERS",
    "WRITERS",
    "read_trajectory",
    "write_trajectory",
    # the format modules' own readers and writers (keyword options beyond read_trajectory)
    "read_csv",
    "write_csv",
    "read_npz",
    "write_npz",
    "read_c3d",
    "write_c3d",
    "read_trc",
    "write_trc",
    "read_bvh",
    "read_amc",
    "read_kinect",
    "read_mocap",
    "MocapInfo",
    "CMU_UNIT_M",
    "detect_up_axis",
    "hip_joint_centres",
    "load_mapping",
    # marker sets and virtual joint centres (documented internals of the readers)
    "MAPPING_HELP",
    "map_markers",
    "functional_joint_centre",
    "hip_markers_from_centres",
    "rigid_frames",
    "parse_bvh",
    "bvh_positions",
]


class Format(NamedTuple):
    """One trajectory file format: its suffix, a name, and its reader / writer (or None)."""

    suffix: str
    name: str
    read: Callable[..., Trajectory] | None
    write: Callable[..., None] | None


#: Every trajectory format gaitfit reads or writes (one row each, lower-case suffix).
FORMATS: tuple[Format, ...] = (
    Format(".csv", "trajectory CSV (DESIGN.md)", read_csv, write_csv),
    Format(".npz", "numpy archive of a Trajectory", read_npz, write_npz),
    Format(".c3d", "C3D motion capture", read_c3d, write_c3d),
    Format(".trc", "TRC marker trajectories", read_trc, write_trc),
    Format(".bvh", "BioVision hierarchy", read_bvh, None),
    Format(".amc", "Acclaim motion (with its .asf skeleton)", read_amc, None),
    Format(".txt", "KinectGait joint text", read_kinect, None),
)

#: suffix -> reader (read-only view of :data:`FORMATS`).
READERS: MappingProxyType[str, Callable[..., Trajectory]] = MappingProxyType(
    {f.suffix: f.read for f in FORMATS if f.read is not None}
)
#: suffix -> writer (read-only view of :data:`FORMATS`).
WRITERS: MappingProxyType[str, Callable[..., None]] = MappingProxyType(
    {f.suffix: f.write for f in FORMATS if f.write is not None}
)


def read_trajectory(path, **kwargs) -> Trajectory:
    """Read any supported trajectory file (by suffix) into a canonical Trajectory."""
    path = Path(path)
    if not path.exists():
        raise GaitfitError(f"{path}: no such file")
    if path.is_dir():
        raise GaitfitError(f"{path}: is a directory, expected a trajectory file")
    suffix = path.suffix.lower()
    reader = READERS.get(suffix)
    if reader is None:
        raise GaitfitError(
            f"{path}: unsupported file type {suffix or '(none)'}; use one of "
            f"{', '.join(sorted(READERS))}"
        )
    if path.stat().st_size == 0:
        raise GaitfitError(f"{path}: file is empty")
    return reader(path, **kwargs)


def write_trajectory(path, traj: Trajectory, **kwargs) -> None:
    """Write ``traj`` by suffix (.csv, .npz, .c3d, .trc)."""
    path = Path(path)
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise GaitfitError(
            f"{path}: cannot write {path.suffix or '(no suffix)'}; use one of "
            f"{', '.join(sorted(WRITERS))}"
        )
    writer(path, traj, **kwargs)
