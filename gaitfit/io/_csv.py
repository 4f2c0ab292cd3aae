"""Canonical trajectory CSV and NPZ (DESIGN.md, "Trajectory CSV").

CSV header: ``time,<joint>_x,<joint>_y[,<joint>_z]`` for the 13 canonical joints in order;
an empty cell means missing.  Extra columns are an error (the message lists them);
missing joint columns are read as NaN.  Optional ``# key: value`` comment lines at the top
carry ``units``, ``coords`` and ``fps``; without a ``coords`` line, 2D points whose head
has a smaller y than the ankles are image coordinates (y down), anything else world.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from pathlib import Path

import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError
from .atomic import atomic_path

__all__ = ["read_csv", "write_csv", "read_npz", "write_npz"]


def _fps_from_times(times: np.ndarray, default: float = 30.0) -> float:
    if times.size >= 2:
        dt = np.diff(times)
        dt = dt[np.isfinite(dt)]
        if dt.size and np.median(dt) > 0:
            return float(1.0 / np.median(dt))
    return default


def _meta_fps(path, text: str) -> float:
    """The ``# fps:`` line's rate: a positive number, else a GaitfitError."""
    try:
        fps = float(text)
    except ValueError:
        fps = math.nan
    if not (math.isfinite(fps) and fps > 0):
        raise GaitfitError(
            f"{path}: '# fps: {text[:20]}' must be a positive number of frames per second; "
            "fix the line or delete it (the rate is then taken from the time column)"
        )
    return fps


def read_csv(path, *, units: str | None = None, coords: str | None = None) -> Trajectory:
    """Read a canonical trajectory CSV into a :class:`Trajectory`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # Excel's "CSV UTF-8" starts with a BOM
    except UnicodeDecodeError:
        raise GaitfitError(f"{path}: not a text CSV file (undecodable bytes)") from None
    meta: dict[str, str] = {}
    lines = text.splitlines()
    body_start = 0
    for i, line in enumerate(lines):
        if line.startswith("#"):
            if ":" in line:
                k, v = line[1:].split(":", 1)
                meta[k.strip().lower()] = v.strip()
            body_start = i + 1
        else:
            break
    rows = list(csv.reader(io.StringIO("\n".join(lines[body_start:]))))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise GaitfitError(f"{path}: empty CSV; expected a header 'time,head_x,head_y,...'")
    header = [h.strip() for h in rows[0]]
    if not header or header[0] != "time":
        raise GaitfitError(
            f"{path}: first column must be 'time', got {header[0]!r}; write the canonical "
            "header time,<joint>_x,<joint>_y[,<joint>_z]"
        )
    has_z = any(h.endswith("_z") for h in header)
    dim = 3 if has_z else 2
    axes = "xyz"[:dim]
    expected = {f"{j}_{a}" for j in JOINTS for a in axes}
    unknown = [h for h in header[1:] if h not in expected]
    if unknown:
        raise GaitfitError(
            f"{path}: unknown column(s) {', '.join(unknown[:5])}; columns must be "
            f"<joint>_x/_y{'/_z' if dim == 3 else ''} for joints {', '.join(JOINTS)}"
        )
    if len(set(header)) != len(header):
        raise GaitfitError(f"{path}: duplicate column names in the header")
    present = {j for j in JOINTS if any(f"{j}_{a}" in header for a in axes)}
    if not present:
        raise GaitfitError(f"{path}: no joint columns in the header")
    data = rows[1:]
    if not data:
        raise GaitfitError(f"{path}: CSV has a header but no data rows")
    n = len(data)
    arr = np.full((n, len(header)), np.nan)
    for r, row in enumerate(data):
        if len(row) != len(header):
            raise GaitfitError(
                f"{path}: row {r + 2} has {len(row)} cells, the header has {len(header)}"
            )
        for c, cell in enumerate(row):
            cell = cell.strip()
            if cell == "" or cell.lower() == "nan":
                continue
            try:
                v = float(cell)
            except ValueError:
                raise GaitfitError(
                    f"{path}: row {r + 2}, column {header[c]!r}: {cell!r} is not a number"
                ) from None
            if not math.isfinite(v):
                raise GaitfitError(
                    f"{path}: row {r + 2}, column {header[c]!r}: non-finite value {cell!r}; "
                    "leave the cell empty for a missing value"
                )
            arr[r, c] = v
    times = arr[:, 0]
    if not np.all(np.isfinite(times)):
        raise GaitfitError(f"{path}: every row needs a time value")
    if n > 1 and np.any(np.diff(times) <= 0):
        raise GaitfitError(f"{path}: times must increase strictly from row to row")
    pos = np.full((n, len(JOINTS), dim), np.nan)
    col = {h: i for i, h in enumerate(header)}
    for j, name in enumerate(JOINTS):
        for a, ax in enumerate(axes):
            key = f"{name}_{ax}"
            if key in col:
                pos[:, j, a] = arr[:, col[key]]
    # a joint seen only partly (x without y) is missing
    pos[~np.all(np.isfinite(pos), axis=-1)] = np.nan
    fps = _meta_fps(path, meta["fps"]) if "fps" in meta else _fps_from_times(times)
    return Trajectory(
        positions=pos,
        times=times,
        joints=JOINTS,
        fps=fps,
        units=units or meta.get("units", "unknown"),
        coords=coords or meta.get("coords") or _guess_coords(pos),
    )


def _guess_coords(pos: np.ndarray) -> str:
    """``coords`` of a file that does not say: 2D points whose head has a smaller y than
    the ankles (in 90 % of the frames) are image coordinates (y down, as every tracker
    and OpenCV write them), anything else is ``"world"``.  Read as world (y up), such tracks put the
    walker upside down and the fit looks at it from straight above."""
    if pos.shape[2] != 2:
        return "world"
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no ankle
        ankles = np.nanmean(pos[:, [JOINTS.index("r_ankle"), JOINTS.index("l_ankle")], 1], 1)
        d = pos[:, JOINTS.index("head"), 1] - ankles
    d = d[np.isfinite(d)]
    return "image" if d.size and np.median(d) < 0 and np.mean(d < 0) > 0.9 else "world"


def write_csv(path, traj: Trajectory) -> None:
    """Write ``traj`` as canonical CSV (atomically)."""
    traj = traj.canonical()
    pos = np.asarray(traj.positions)
    axes = "xyz"[: traj.dim]
    header = ["time"] + [f"{j}_{a}" for j in JOINTS for a in axes]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        fh.write(f"# units: {traj.units}\n# coords: {traj.coords}\n# fps: {traj.fps:.10g}\n")
        w = csv.writer(fh)
        w.writerow(header)
        for f in range(pos.shape[0]):
            row = [f"{traj.times[f]:.9g}"]
            for v in pos[f].reshape(-1):
                row.append("" if not np.isfinite(v) else f"{v:.9g}")
            w.writerow(row)


def read_npz(path) -> Trajectory:
    """Read an NPZ written by :func:`write_npz` (keys positions, times, joints, ...)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            if "positions" not in z:
                raise GaitfitError(f"{path}: NPZ has no 'positions' array")
            pos = np.asarray(z["positions"], dtype=float)
            times = np.asarray(z["times"], dtype=float) if "times" in z else None
            joints = tuple(str(j) for j in z["joints"]) if "joints" in z else JOINTS
            fps = float(z["fps"]) if "fps" in z else 30.0
            units = str(z["units"]) if "units" in z else "unknown"
            coords = str(z["coords"]) if "coords" in z else "world"
    except GaitfitError:
        raise
    except Exception as e:  # zipfile/pickle/format errors
        raise GaitfitError(f"{path}: not a readable NPZ trajectory ({type(e).__name__})") from None
    if pos.ndim != 3:
        raise GaitfitError(f"{path}: positions must be (frames, joints, dim), got {pos.shape}")
    if np.any(np.isinf(pos)):
        raise GaitfitError(f"{path}: positions contain inf; use NaN for missing values")
    if times is None and not (np.isfinite(fps) and fps > 0):
        raise GaitfitError(
            f"{path}: 'fps' is {fps}; it must be a positive number of frames per second "
            "(or store a 'times' array)"
        )
    return Trajectory.from_array(
        pos, fps=fps, times=times, joints=joints, units=units, coords=coords
    ).canonical()


def write_npz(path, traj: Trajectory) -> None:
    """Write ``traj`` as NPZ (atomically)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                positions=np.asarray(traj.positions),
                times=np.asarray(traj.times),
                joints=np.array(traj.joints),
                fps=np.array(traj.fps),
                units=np.array(traj.units),
                coords=np.array(traj.coords),
            )
