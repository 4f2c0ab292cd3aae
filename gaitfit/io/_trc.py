"""TRC (OpenSim / Motion Analysis marker trajectories) reading and writing.

There is no maintained Python TRC library (OpenSim's own reader is C++ inside the opensim
package, far too heavy a dependency), so this is a small numpy-based parser of the
OpenSim convention::

    PathFileType  4  (X/Y/Z)  <name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    120  120  343  13  mm  120  1  343
    Frame#  Time  <marker1>  <tab>  <tab>  <marker2> ...
            X1  Y1  Z1  X2 ...
    (optional blank line)
    1  0.000  x  y  z  ...

Tab separated (the reader also accepts runs of spaces in the header lines); an empty cell
or ``NaN`` is a missing value.  Positions keep the file's axes (OpenSim: Y up) and units.

Exactly ``NumFrames`` data rows are read.  Rows after them (OpenSim's example trials end
with rows of bare tabs) are ignored with one :class:`~gaitfit.errors.GaitfitWarning`; a
file with fewer rows than declared, or a row without a Time or with a non-number inside
the declared frames, is rejected.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import GaitfitError, GaitfitWarning
from .atomic import atomic_path

__all__ = ["read_trc_points", "write_trc"]

_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _bad(path, what: str) -> GaitfitError:
    return GaitfitError(f"{path}: not a valid TRC file ({what}); write OpenSim TRC headers")


def _num(path, s: str, what: str) -> float:
    s = s.strip()
    if not _NUM.match(s):
        raise _bad(path, f"{what} {s[:20]!r} is not a number")
    return float(s)


def read_trc_points(path) -> tuple[list[str], np.ndarray, np.ndarray, float, str]:
    """Parse a TRC file -> ``(labels, xyz (frames, markers, 3) NaN=missing, times, fps, units)``."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        try:
            text = path.read_bytes().decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes anything
            raise _bad(path, "undecodable bytes") from None
    except OSError as e:
        raise GaitfitError(f"{path}: cannot read ({e.strerror})") from None
    if "\x00" in text:
        raise _bad(path, "binary data")
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise _bad(path, "first line must start with PathFileType")
    keys = lines[1].split("\t") if "\t" in lines[1] else lines[1].split()
    vals = lines[2].split("\t") if "\t" in lines[2] else lines[2].split()
    meta = {k.strip(): v.strip() for k, v in zip(keys, vals, strict=False) if k.strip()}
    for need in ("DataRate", "NumFrames", "NumMarkers"):
        if need not in meta:
            raise _bad(path, f"header line 2 has no {need}")
    fps = _num(path, meta["DataRate"], "DataRate")
    if not (math.isfinite(fps) and 0 < fps < 1e6):
        raise _bad(path, f"DataRate {meta['DataRate']!r} must be positive")
    n_frames = _num(path, meta["NumFrames"], "NumFrames")
    n_markers = _num(path, meta["NumMarkers"], "NumMarkers")
    if n_frames != int(n_frames) or n_markers != int(n_markers) or n_markers < 1:
        raise _bad(path, "NumFrames/NumMarkers must be whole numbers, NumMarkers >= 1")
    n_markers = int(n_markers)
    units = meta.get("Units", "")
    if not lines[3].startswith("Frame#"):
        raise _bad(path, "line 4 must start with Frame#")
    head = lines[3].split("\t")
    names = [h.strip() for h in head[2:] if h.strip()]
    if len(head) < 3:
        names = lines[3].split()[2:]
    if len(names) != n_markers:
        raise _bad(path, f"NumMarkers is {n_markers} but line 4 names {len(names)} markers")
    if len(set(names)) != len(names):
        raise _bad(path, "duplicate marker names on line 4")
    ncol = 2 + 3 * n_markers
    n_frames = int(n_frames)
    if n_frames < 1:
        raise _bad(path, f"NumFrames is {n_frames}; it must be at least 1")
    body = lines[5:]
    while body and not body[0].strip():  # the optional blank line after the header
        body.pop(0)
    # rows: empty lines ("") are skipped anywhere; a line of only tabs/spaces is a row
    # (inside the declared frames it is rejected below for having no Time; after them it
    # is OpenSim's filler)
    rows = [ln for ln in body if ln.rstrip("\r")]
    n_filler = 0
    while rows and not rows[-1].strip():  # the trailing block of blank (tab) rows
        rows.pop()
        n_filler += 1
    if not rows:
        raise GaitfitError(f"{path}: TRC file has a header but no data rows")
    if len(rows) < n_frames:
        raise _bad(
            path,
            f"NumFrames is {n_frames} but there are only {len(rows)} data rows (truncated file?)",
        )
    n_extra = len(rows) - n_frames
    rows = rows[:n_frames]
    table = np.full((len(rows), ncol), np.nan)
    for r, ln in enumerate(rows):
        cells = ln.split("\t")
        if len(cells) < 2 and ln.strip():
            cells = ln.split()
        while len(cells) > ncol and not cells[-1].strip():
            cells.pop()
        if len(cells) > ncol:
            raise _bad(path, f"data row {r + 1} has {len(cells)} cells, expected {ncol}")
        if len(cells) < 2 or not cells[1].strip():
            raise _bad(path, f"data row {r + 1} has no Frame#/Time")
        for c, cell in enumerate(cells):
            cell = cell.strip()
            if not cell or cell.lower() == "nan":
                continue
            table[r, c] = _num(path, cell, f"row {r + 1} value")
    if n_extra or n_filler:
        what = []
        if n_extra:
            what.append(f"{n_extra} data rows")
        if n_filler:
            what.append(f"{n_filler} filler rows of tabs")
        warnings.warn(
            f"{path.name}: {' and '.join(what)} after the declared NumFrames {n_frames} ignored",
            GaitfitWarning,
            stacklevel=2,
        )
    times = table[:, 1]
    if not np.all(np.isfinite(times)):
        raise _bad(path, "every data row needs a Time value")
    if times.size > 1 and np.any(np.diff(times) <= 0):
        raise _bad(path, "Time must increase strictly from row to row")
    xyz = table[:, 2:].reshape(len(rows), n_markers, 3)
    xyz[~np.all(np.isfinite(xyz), axis=-1)] = np.nan
    return names, xyz, times, fps, units


def _cell(v: float) -> str:
    return f"{v:.10g}" if math.isfinite(v) else ""


def write_trc(path, traj: Trajectory) -> None:
    """Write ``traj`` (all its joints, markers named by joint) as an OpenSim TRC (atomically).

    Values in the trajectory's units and axes, ``%.10g``; missing values as empty cells;
    2D trajectories get z = 0.  Frame# counts from 1; Time is ``traj.times``.
    """
    pos = np.asarray(traj.positions, dtype=float)
    f, m = pos.shape[:2]
    if f == 0:
        raise GaitfitError("cannot write a TRC file with 0 frames")
    if not (math.isfinite(traj.fps) and traj.fps > 0):
        raise GaitfitError(f"cannot write TRC: frame rate {traj.fps} must be positive")
    if traj.dim == 2:
        pos = np.concatenate([pos, np.zeros((f, m, 1))], axis=-1)
    names = [str(j) for j in traj.joints]
    if any(not n or re.search(r"\s", n) for n in names) or len(set(names)) != len(names):
        raise GaitfitError("cannot write TRC: joint names must be unique and free of whitespace")
    units = re.sub(r"\s+", "_", str(traj.units)) or "unknown"
    pos = np.where(np.all(np.isfinite(pos), axis=-1, keepdims=True), pos, np.nan)
    fps = f"{traj.fps:.10g}"
    out = [
        f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{fps}\t{fps}\t{f}\t{m}\t{units}\t{fps}\t1\t{f}",
        "Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(m)),
        "",
    ]
    times = np.asarray(traj.times, dtype=float)
    for k in range(f):
        cells = [str(k + 1), _cell(times[k])] + [_cell(v) for v in pos[k].reshape(-1)]
        out.append("\t".join(cells))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(out) + "\n", encoding="utf-8")
