"""C3D reading and writing through ezc3d, behind a strict structural check.

ezc3d (C++) can crash the interpreter or loop for minutes on corrupted files, so before
handing a file to it :func:`_check_c3d` walks the 512-byte header and the parameter
section with numpy (bounded: every record inside the section, every dimension product
inside its record, the point data implied by header and POINT parameters inside the
file) and raises :class:`GaitfitError` on anything inconsistent.

Positions keep the file's axes and units (POINT:UNITS, e.g. ``"mm"``).  A point is missing
(NaN) where ezc3d returns NaN, its residual is negative, or its three coordinates are all
exactly zero (the Vicon convention).  Times are ``(first_frame + i) / rate`` with ezc3d's
0-based first frame.

Writing stores float32 point data (POINT:SCALE = -1) in the trajectory's own units, so a
round trip is exact to float32 precision: relative error <= ~6e-8 of each value's magnitude
(1e-6 of the data's magnitude is met with a wide margin for any realistic units).  Missing
points are written as zeros with residual -1.  2D trajectories are written with z = 0.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

from ..core.trajectory import Trajectory
from ..errors import GaitfitError
from .atomic import atomic_path

__all__ = ["read_c3d_points", "write_c3d"]

_MAX_PARAMS = 20000


def _bad(path, what: str) -> GaitfitError:
    return GaitfitError(
        f"{path}: not a readable C3D file ({what}); re-export it from the mocap software"
    )


def _dec_to_ieee(raw: bytes) -> float:
    """One DEC (VAX F) float, as stored in C3D files of processor type 85."""
    w = struct.unpack("<HH", raw)
    ieee = struct.pack("<HH", w[1], w[0])
    return struct.unpack("<f", ieee)[0] / 4.0


def _check_c3d(path: Path, blob: bytes) -> dict:
    """Validate the header and parameter section; return a few numbers for later checks."""
    size = len(blob)
    if size < 512:
        raise _bad(path, f"only {size} bytes, shorter than the 512-byte header")
    if blob[1] != 0x50:
        raise _bad(path, "header key byte is not 0x50")
    pblock = blob[0]
    if pblock < 2:
        raise _bad(path, f"parameter section pointer {pblock} is invalid")
    pstart = (pblock - 1) * 512
    if pstart + 4 > size:
        raise _bad(path, "truncated before the parameter section")
    nblocks = blob[pstart + 2]
    proc = blob[pstart + 3]
    if proc not in (84, 85, 86):
        raise _bad(path, f"unknown processor type {proc}")
    if nblocks < 1:
        raise _bad(path, "parameter section has 0 blocks")
    pend = pstart + 512 * nblocks
    if pend > size:
        raise _bad(path, "truncated inside the parameter section")
    e = ">" if proc == 86 else "<"
    i16 = np.dtype(e + "i2")
    u16 = np.dtype(e + "u2")

    def f32(raw: bytes) -> float:
        if proc == 85:
            return _dec_to_ieee(raw)
        return float(np.frombuffer(raw, dtype=e + "f4")[0])

    hdr = np.frombuffer(blob[:24], dtype=u16)
    n_points = int(hdr[1])
    n_analog = int(hdr[2])
    first, last = int(hdr[3]), int(hdr[4])
    scale = f32(blob[12:16])
    data_start = int(hdr[8])
    rate = f32(blob[20:24])
    if not math.isfinite(scale) or not math.isfinite(rate) or rate < 0 or rate > 1e6:
        raise _bad(path, "header scale or frame rate is not a valid number")

    groups: dict[int, str] = {}
    params: dict[tuple[int, str], tuple[int, tuple[int, ...], bytes]] = {}
    pos = pstart + 4
    for _ in range(_MAX_PARAMS):
        if pos + 2 > pend:
            break
        nchar = abs(struct.unpack("b", blob[pos : pos + 1])[0])
        gid = struct.unpack("b", blob[pos + 1 : pos + 2])[0]
        if nchar == 0:
            break
        name_end = pos + 2 + nchar
        if name_end + 2 > pend:
            raise _bad(path, "parameter name runs past the parameter section")
        try:
            name = blob[pos + 2 : name_end].decode("ascii").strip().upper()
        except UnicodeDecodeError:
            raise _bad(path, "parameter name is not ASCII") from None
        if not name or not all(c.isalnum() or c in "_-" for c in name):
            raise _bad(path, f"invalid parameter name {name!r}")
        offset = int(np.frombuffer(blob[name_end : name_end + 2], dtype=i16)[0])
        body = name_end + 2
        nxt = name_end + offset
        if offset == 0:
            nxt = pend
        elif offset < 0 or nxt > pend or nxt <= body:
            raise _bad(path, f"parameter {name!r} points outside the parameter section")
        if gid == 0:
            raise _bad(path, f"record {name!r} has group id 0")
        if gid < -127:
            raise _bad(path, f"group {name!r} has an invalid id")
        if gid < 0:
            if -gid in groups and groups[-gid] != name:
                raise _bad(path, f"group id {-gid} used twice")
            groups[-gid] = name
            if body + 1 > nxt:
                raise _bad(path, f"group {name!r} record is truncated")
            desc = blob[body]
            if body + 1 + desc > nxt:
                raise _bad(path, f"group {name!r} description runs past its record")
        else:
            if body + 2 > nxt:
                raise _bad(path, f"parameter {name!r} record is truncated")
            ptype = struct.unpack("b", blob[body : body + 1])[0]
            ndim = blob[body + 1]
            if ptype not in (-1, 1, 2, 4) or ndim > 7:
                raise _bad(path, f"parameter {name!r} has an invalid type or dimension count")
            dims = tuple(blob[body + 2 : body + 2 + ndim])
            if len(dims) != ndim:
                raise _bad(path, f"parameter {name!r} dimensions are truncated")
            nbytes = abs(ptype) * int(np.prod(dims, dtype=np.int64)) if ndim else abs(ptype)
            dstart = body + 2 + ndim
            if dstart + nbytes + 1 > nxt:
                raise _bad(path, f"parameter {name!r} data runs past its record")
            desc = blob[dstart + nbytes]
            if dstart + nbytes + 1 + desc > nxt:
                raise _bad(path, f"parameter {name!r} description runs past its record")
            params[(gid, name)] = (ptype, dims, blob[dstart : dstart + nbytes])
        if offset == 0:
            break
        pos = nxt
    else:
        raise _bad(path, "too many parameter records")

    for gid, _name in params:
        if gid not in groups:
            raise _bad(path, f"a parameter refers to the missing group id {gid}")
    names = {v: k for k, v in groups.items()}
    if len(names) != len(groups):
        raise _bad(path, "two parameter groups share a name")
    if "POINT" not in names:
        raise _bad(path, "no POINT parameter group")
    pg = names["POINT"]

    def pint(group: str, pname: str) -> int | None:
        rec = params.get((names.get(group, 0), pname))
        if rec is None or not rec[2]:
            return None
        ptype, _, raw = rec
        if ptype == 2:
            return int(np.frombuffer(raw[:2], dtype=u16)[0])
        if ptype == 1:
            return raw[0]
        if ptype == 4:
            v = f32(raw[:4])
            return int(v) if math.isfinite(v) and 0 <= v < 2**31 else -1
        return None

    used = pint("POINT", "USED")
    if used is None or used != n_points:
        raise _bad(path, "header point count disagrees with POINT:USED")
    frames = last - first + 1 if last >= first else 0
    pframes = pint("POINT", "FRAMES")
    if pframes is not None and pframes < 0:
        raise _bad(path, "POINT:FRAMES is invalid")
    frames = max(frames, pframes or 0)
    for key in ("LABELS", "LABELS2"):
        rec = params.get((pg, key))
        if rec is not None and rec[0] != -1:
            raise _bad(path, f"POINT:{key} is not a character parameter")
    n_labels = 0
    for key in ("LABELS", "LABELS2"):
        rec = params.get((pg, key))
        if rec is not None:
            n_labels += rec[1][1] if len(rec[1]) == 2 else (1 if len(rec[1]) == 1 else 0)
    if n_points and n_labels < n_points:
        raise _bad(path, f"{n_points} points but only {n_labels} POINT:LABELS")
    a_used = pint("ANALOG", "USED") or 0
    if a_used < 0 or (n_analog == 0) != (a_used == 0) or (a_used and n_analog % a_used):
        raise _bad(path, "header analog count disagrees with ANALOG:USED")
    if data_start < 2 or (data_start - 1) * 512 < pend:
        dstart_par = pint("POINT", "DATA_START")
        data_start = dstart_par if dstart_par else data_start
        if data_start < 2 or (data_start - 1) * 512 < pend:
            raise _bad(path, "point data would start inside the parameter section")
    rec = params.get((names.get("ANALOG", 0), "RATE"))
    if rec is not None and rec[0] == 4 and len(rec[2]) >= 4 and rate > 0:
        a_rate = f32(rec[2][:4])
        if not (math.isfinite(a_rate) and 0 <= a_rate <= 1e6):
            raise _bad(path, "ANALOG:RATE is not a valid rate")
        per_frame = a_rate / rate
        if a_used and abs(per_frame - n_analog / a_used) > 0.01 * per_frame + 1e-9:
            raise _bad(path, "ANALOG:RATE disagrees with the header analog samples per frame")
        if frames * per_frame > 1e8:
            raise _bad(path, "ANALOG:RATE implies an absurd number of analog samples")
    word = 4 if scale < 0 else 2
    need = (data_start - 1) * 512 + frames * (n_points * 4 + n_analog) * word
    if need > size:
        raise _bad(path, f"truncated: header promises {frames} frames, the file is too short")
    if frames > 0 and rate <= 0:
        raise _bad(path, "frame rate is zero")
    return {"frames": frames, "points": n_points, "rate": rate}


def read_c3d_points(path) -> tuple[list[str], np.ndarray, float, float, str, int | None]:
    """Read the points of a C3D file.

    Returns ``(labels, xyz (frames, points, 3) NaN=missing, fps, t0, units, up)`` where
    ``up`` is the vertical axis declared by POINT:Y_SCREEN (``None`` if absent).
    """
    import ezc3d

    path = Path(path)
    try:
        blob = path.read_bytes()
    except OSError as e:
        raise GaitfitError(f"{path}: cannot read ({e.strerror})") from None
    info = _check_c3d(path, blob)
    try:
        c = ezc3d.c3d(str(path))
    except Exception as e:  # ezc3d raises RuntimeError/IndexError/... on bad files
        raise _bad(
            path, f"ezc3d: {str(e).splitlines()[0][:80] if str(e) else type(e).__name__}"
        ) from None
    try:
        point = c["parameters"]["POINT"]
        labels = [str(s).strip() for s in point["LABELS"]["value"]]
        if "LABELS2" in point:
            labels += [str(s).strip() for s in point["LABELS2"]["value"]]
        pts = np.asarray(c["data"]["points"], dtype=float)
        res = np.asarray(c["data"]["meta_points"]["residuals"], dtype=float)
        fps = float(c["header"]["points"]["frame_rate"])
        first = int(c["header"]["points"]["first_frame"])
        units = [str(u) for u in point["UNITS"]["value"]] if "UNITS" in point else []
        ysc = [str(u) for u in point["Y_SCREEN"]["value"]] if "Y_SCREEN" in point else []
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise _bad(path, f"missing POINT data ({type(e).__name__})") from None
    if pts.ndim != 3 or pts.shape[0] < 3:
        raise _bad(path, f"unexpected point array shape {pts.shape}")
    n_pts = pts.shape[1]
    if n_pts == 0 or pts.shape[2] == 0:
        raise GaitfitError(f"{path}: C3D file holds no 3D points (frames or markers are 0)")
    if len(labels) < n_pts:
        labels += [f"POINT{i + 1}" for i in range(len(labels), n_pts)]
    labels = labels[:n_pts]
    if not (math.isfinite(fps) and fps > 0):
        fps = info["rate"] if info["rate"] > 0 else 0.0
    if not (math.isfinite(fps) and fps > 0):
        raise GaitfitError(f"{path}: C3D frame rate is missing or zero; re-export with a rate")
    xyz = np.transpose(pts[:3], (2, 1, 0)).copy()  # (frames, points, 3)
    missing = ~np.all(np.isfinite(xyz), axis=-1) | np.all(xyz == 0, axis=-1)
    if res.ndim == 3 and res.shape[1:] == (n_pts, xyz.shape[0]):
        missing |= res[0].T < 0
    missing |= np.any(np.abs(np.nan_to_num(xyz)) > 1e15, axis=-1)
    xyz[missing] = np.nan
    up = None
    if ysc and ysc[0].strip().lstrip("+-").upper() in ("X", "Y", "Z"):
        up = "XYZ".index(ysc[0].strip().lstrip("+-").upper())
    return labels, xyz, fps, first / fps, (units[0].strip() if units else ""), up


def write_c3d(path, traj: Trajectory) -> None:
    """Write ``traj`` (all its joints, labels = joint names) as a C3D file (atomically).

    float32 data in the trajectory's units (POINT:UNITS), POINT:RATE = ``traj.fps``, first
    frame ``round(times[0] * fps)``; missing points as residual -1.  See the module notes.
    """
    import ezc3d

    pos = np.asarray(traj.positions, dtype=float)
    if pos.shape[0] == 0:
        raise GaitfitError("cannot write a C3D file with 0 frames")
    if not (math.isfinite(traj.fps) and traj.fps > 0):
        raise GaitfitError(f"cannot write C3D: frame rate {traj.fps} must be positive")
    if traj.dim == 2:
        pos = np.concatenate([pos, np.zeros(pos.shape[:2] + (1,))], axis=-1)
    f, m, _ = pos.shape
    finite = np.all(np.isfinite(pos), axis=-1)
    if np.any(np.abs(pos[finite]) > 3e38):
        raise GaitfitError("cannot write C3D: values exceed float32 range; rescale the units")
    data = np.zeros((4, m, f))
    data[:3] = np.transpose(np.where(finite[..., None], pos, 0.0), (2, 1, 0))
    data[3] = 1.0
    resid = np.where(finite.T, 0.0, -1.0)[None]
    t0 = float(np.asarray(traj.times)[0]) if f else 0.0
    first = int(round(t0 * traj.fps)) if math.isfinite(t0) else 0
    first = min(max(first, 0), 60000)
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([float(traj.fps)])
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(str(j) for j in traj.joints)
    c["parameters"]["POINT"]["DESCRIPTIONS"]["value"] = tuple("" for _ in traj.joints)
    c["data"]["points"] = data
    c["data"]["meta_points"]["residuals"] = resid
    c.add_parameter("POINT", "UNITS", str(traj.units))
    c["header"]["points"]["first_frame"] = first
    with atomic_path(path) as tmp:
        try:
            c.write(str(tmp))
        except Exception as e:
            raise GaitfitError(f"{path}: could not write C3D ({e})") from None
