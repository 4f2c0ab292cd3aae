"""KinectGait text files (Andersson & Araujo 2015): one ``Name;x;y;z`` line per joint.

20 joints a frame, each frame starting with ``Head``; metres in Kinect v1 camera space
(x lateral, y up, z depth away from the sensor); no timestamps (the skeleton stream is
nominally 30 Hz).  Every frame must list the same joints (a short last frame means a
truncated file); a joint at exactly (0, 0, 0) (Kinect: not tracked) is missing.  Decimal
commas (a file written under a decimal-comma locale) are read as decimal points.  Own
parser: the format is a trivial text layout with no library.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import GaitfitError

__all__ = ["read_kinect_joints"]

_MAX_LINES = 20_000_000


def read_kinect_joints(path) -> tuple[list[str], np.ndarray]:
    """Parse -> ``(joint names in first-seen order, xyz (frames, joints, 3) NaN=missing)``."""
    path = Path(path)
    bad = f"{path}: not a KinectGait file"
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError:
        raise GaitfitError(f"{bad} (undecodable bytes); expected lines 'Name;x;y;z'") from None
    except OSError as e:
        raise GaitfitError(f"{path}: cannot read ({e.strerror})") from None
    names: dict[str, int] = {}
    frames: list[dict[int, tuple[str, str, str]]] = []
    for n, raw in enumerate(text.splitlines()):
        if n > _MAX_LINES:
            raise GaitfitError(f"{bad} (too many lines)")
        line = raw.strip()
        if not line:
            continue
        parts = line.split(";")
        if len(parts) != 4 or not parts[0].strip():
            raise GaitfitError(f"{bad} (line {n + 1} is not 'Name;x;y;z': {line[:40]!r})")
        name = parts[0].strip()
        if name == "Head" or not frames:
            if name != "Head":
                raise GaitfitError(f"{bad} (the first line must be a Head joint)")
            frames.append({})
        j = names.setdefault(name, len(names))
        if j in frames[-1]:
            raise GaitfitError(f"{bad} (line {n + 1}: joint {name!r} twice in one frame)")
        if len(names) > 64:
            raise GaitfitError(f"{bad} (more than 64 distinct joint names)")
        frames[-1][j] = (parts[1], parts[2], parts[3])
    if not frames:
        raise GaitfitError(f"{bad} (no 'Name;x;y;z' lines)")
    for f, fr in enumerate(frames):
        if len(fr) != len(names):
            raise GaitfitError(
                f"{bad} (frame {f + 1} has {len(fr)} of the {len(names)} joints"
                f"{'; truncated file?' if f == len(frames) - 1 else ''})"
            )
    flat = []
    where = []
    for f, fr in enumerate(frames):
        for j, v in fr.items():
            flat.extend(v)
            where.append((f, j))
    try:
        vals = np.array(flat, dtype=float).reshape(-1, 3)
    except ValueError:
        vals = None
    if vals is None and any("," in v for v in flat):
        # written under a decimal-comma locale ("Head;0,0709;0,906;2,885"): ';' separates
        try:
            vals = np.array([v.replace(",", ".") for v in flat], dtype=float).reshape(-1, 3)
        except ValueError:
            vals = None
    if vals is None:
        raise GaitfitError(f"{bad} (a coordinate is not a number)") from None
    xyz = np.full((len(frames), len(names), 3), np.nan)
    fi, ji = np.array(where).T
    xyz[fi, ji] = vals
    bad_pt = ~np.all(np.isfinite(xyz), axis=-1) | np.all(xyz == 0, axis=-1)
    bad_pt |= np.any(np.abs(np.nan_to_num(xyz)) > 1e6, axis=-1)
    xyz[bad_pt] = np.nan
    return list(names), xyz
