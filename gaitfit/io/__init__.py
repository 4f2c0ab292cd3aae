"""Trajectory readers and writers, chosen by file extension.

``read_trajectory(path)`` returns a canonical :class:`~gaitfit.Trajectory`; unknown or
unreadable files raise :class:`~gaitfit.errors.GaitfitError` with a one-line message.
Readers register themselves in ``READERS`` / ``WRITERS`` keyed by lower-case suffix.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..core.trajectory import Trajectory
from ..errors import GaitfitError
from ._csv import read_csv, read_npz, write_csv, write_npz

__all__ = ["read_trajectory", "write_trajectory", "READERS", "WRITERS"]

READERS: dict[str, Callable[..., Trajectory]] = {".csv": read_csv, ".npz": read_npz}
WRITERS: dict[str, Callable[..., None]] = {".csv": write_csv, ".npz": write_npz}

try:  # mocap formats (issue 5); optional at import so a broken extra never hides CSV
    from . import _mocap  # noqa: F401  (registers .c3d .trc .bvh .amc .txt readers)
except ImportError:  # pragma: no cover
    pass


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
    """Write ``traj`` by suffix (.csv, .npz, and the mocap writers when available)."""
    path = Path(path)
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise GaitfitError(
            f"{path}: cannot write {path.suffix or '(no suffix)'}; use one of "
            f"{', '.join(sorted(WRITERS))}"
        )
    writer(path, traj, **kwargs)
