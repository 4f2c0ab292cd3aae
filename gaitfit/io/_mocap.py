"""Motion-capture readers and writers (issue 5): C3D, TRC, BVH, ASF/AMC, KinectGait text.

Every reader returns a canonical 13-joint :class:`~gaitfit.Trajectory` with
``coords="world"``, in the file's own axes (nothing is rotated) and units (``"mm"``,
``"m"`` ...; CMU ASF/AMC and cgspeed BVH are converted to metres with the CMU factor
0.056444 m per unit).  Missing samples are NaN.  :func:`read_mocap` also returns a
:class:`MocapInfo` saying which axis is up and which markers/bones fed each joint;
:func:`detect_up_axis` finds the vertical axis of any trajectory (head above ankles).

Bad input of any kind raises :class:`~gaitfit.errors.GaitfitError`.  Writers (C3D, TRC)
are atomic and store any Trajectory (markers named by its joints); see ``_c3d`` and
``_trc`` for the precision of a round trip.

Listed in :data:`gaitfit.io.FORMATS` (the one registry; this module registers nothing):
readers ``.c3d .trc .bvh .amc .txt`` (KinectGait), writers ``.c3d .trc``.
"""

from __future__ import annotations

import functools
import math
import re
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError, GaitfitWarning
from ._asfamc import amc_positions, parse_amc, parse_asf
from ._bvh import bvh_positions, parse_bvh
from ._c3d import read_c3d_points, write_c3d
from ._kinect import read_kinect_joints
from ._mapping import (
    AMC_BONES,
    BVH_NAMES,
    KINECT_NAMES,
    detect_up_axis,
    hip_joint_centres,
    load_mapping,
    map_markers,
    parse_up,
)
from ._trc import read_trc_points, write_trc

__all__ = [
    "CMU_UNIT_M",
    "MocapInfo",
    "detect_up_axis",
    "hip_joint_centres",
    "load_mapping",
    "read_amc",
    "read_bvh",
    "read_c3d",
    "read_kinect",
    "read_mocap",
    "read_trc",
    "write_c3d",
    "write_trc",
]

#: CMU mocap length unit in metres (CMU FAQ: ASF/AMC and the cgspeed BVH lengths x 0.056444).
CMU_UNIT_M = 0.0254 / 0.45

#: cgspeed's CMU BVH conversion has these joint names (used to recognise its units).
_CGSPEED = {"LHipJoint", "RHipJoint", "lowerback", "LowerBack", "LeftHip", "RightHip"}
_UNIT_ALIASES = {
    "mm": "mm",
    "millimeters": "mm",
    "millimetres": "mm",
    "cm": "cm",
    "centimeters": "cm",
    "m": "m",
    "meters": "m",
    "metres": "m",
    "in": "in",
    "inches": "in",
}


@dataclass(frozen=True)
class MocapInfo:
    """What a reader found besides the positions.

    Attributes:
        format: ``"c3d" | "trc" | "bvh" | "amc" | "kinect"``.
        up_axis: index (0, 1, 2) of the vertical axis of ``positions``.
        up_source: ``"user"`` (``up=``), ``"file"`` (C3D POINT:Y_SCREEN), ``"detected"``
            (:func:`detect_up_axis`) or ``"convention"`` (the format's usual axis, used only
            when detection is impossible).
        units: length unit of the positions.
        sources: canonical joint -> the markers / bones it was computed from.
    """

    format: str
    up_axis: int
    up_source: str
    units: str
    sources: dict[str, tuple[str, ...]] = field(default_factory=dict)


def _guard(fmt: str):
    """Turn any stray low-level error from a parser into GaitfitError (one line)."""

    def deco(fn):
        @functools.wraps(fn)
        def wrapper(path, *args, **kwargs):
            try:
                return fn(path, *args, **kwargs)
            except GaitfitError:
                raise
            except (
                ValueError,
                IndexError,
                KeyError,
                TypeError,
                OverflowError,
                ZeroDivisionError,
                struct.error,
                MemoryError,
                RecursionError,
            ) as e:
                raise GaitfitError(
                    f"{path}: could not read {fmt} file ({type(e).__name__}); check that it "
                    f"is a complete, uncorrupted {fmt} file"
                ) from None
            except OSError as e:
                raise GaitfitError(f"{path}: cannot read ({e.strerror or e})") from None

        return wrapper

    return deco


def _norm_units(u: str) -> str:
    u = (u or "").strip()
    return _UNIT_ALIASES.get(u.lower(), u) if u else "unknown"


def _fps(rate: float) -> float:
    """Snap a rate read from a frame time (1/0.0083333 = 120.0005) to a whole Hz."""
    r = round(rate)
    return float(r) if r > 0 and abs(rate - r) < 1e-3 * rate else float(rate)


def _up(traj: Trajectory, up, declared: int | None, convention: int) -> tuple[int, str]:
    user = parse_up(up)
    if user is not None:
        return user, "user"
    if declared is not None:
        return declared, "file"
    try:
        return detect_up_axis(traj), "detected"
    except GaitfitError:
        return convention, "convention"


def drop_reference_pose(pos, times):
    """Leave out a leading frame that is a reference pose, not motion: ``(pos, times,
    dropped)``.

    The CMU BVH conversions (cgspeed) start with a T-pose frame (every joint rotation
    zero but a few fixed channels): in 07_01, 08_02, 16_58 and 39_10 the wrists sit
    600-630 mm and the elbows 340-400 mm from frame 1, where frame-to-frame steps are
    5-15 mm, and that one frame alone made 34 mm of the fitted wrists' rms.  A first
    frame whose largest joint step to the second exceeds 10 times the median largest
    step (and a tenth of the figure's height) is such a pose, in any format."""
    if pos.shape[0] < 8:
        return pos, times, 0
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames
        step = np.nanmax(np.linalg.norm(np.diff(pos[:8], axis=0), axis=-1), axis=-1)
        rest = step[1:]
        rest = rest[np.isfinite(rest)]
        height = np.nanmax(np.ptp(pos[1:8, :, :], axis=1))
    if rest.size < 3 or not np.isfinite(step[0]) or not np.isfinite(height):
        return pos, times, 0
    if step[0] > 10.0 * np.median(rest) and step[0] > 0.1 * height:
        return pos[1:], times[1:], 1
    return pos, times, 0


def _finish(pos, times, fps, units, fmt, up, declared, convention, sources):
    with np.errstate(invalid="ignore"):
        pos = np.where(np.all(np.isfinite(pos), axis=-1, keepdims=True), pos, np.nan)
    pos, times, dropped = drop_reference_pose(pos, np.asarray(times, float))
    if dropped:
        warnings.warn(
            f"frame 0 of this {fmt} file is a reference pose (joints jump to frame 1 far "
            "beyond the motion's frame steps; a T-pose, as the CMU BVH conversions "
            "start with): left out",
            GaitfitWarning,
            stacklevel=3,
        )
    if not np.any(np.isfinite(pos)):
        raise GaitfitError(
            f"none of the canonical joints is ever seen in this {fmt} file; check the marker "
            "labels or pass mapping="
        )
    traj = Trajectory.from_array(pos, fps=fps, times=times, units=units, coords="world")
    axis, how = _up(traj, up, declared, convention)
    return traj, MocapInfo(fmt, axis, how, units, dict(sources))


def _check_path(path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise GaitfitError(f"{path}: no such file")
    if path.stat().st_size == 0:
        raise GaitfitError(f"{path}: file is empty")
    return path


# --------------------------------------------------------------------------- readers


@_guard("C3D")
def _c3d(path, *, mapping=None, units=None, up=None):
    path = _check_path(path)
    labels, xyz, fps, t0, file_units, declared = read_c3d_points(path)
    pos, used, _ = map_markers(labels, xyz, mapping)
    times = t0 + np.arange(pos.shape[0]) / fps
    u = _norm_units(units or file_units)
    return _finish(pos, times, fps, u, "c3d", up, declared, 2, used)


@_guard("TRC")
def _trc(path, *, mapping=None, units=None, up=None):
    path = _check_path(path)
    labels, xyz, times, fps, file_units = read_trc_points(path)
    pos, used, _ = map_markers(labels, xyz, mapping)
    u = _norm_units(units or file_units)
    return _finish(pos, times, fps, u, "trc", up, None, 1, used)


def _name_keys(name: str) -> tuple[str, list[str]]:
    """``(key, suffix keys)`` of a skeleton joint name: the key is the name without a
    namespace (``mixamorig:``), lower case, letters and digits only; the suffix keys are
    the keys of its tails that start at a word boundary (a separator, a lower-to-upper
    case change or a digit-letter change), so ``mixamorig_LeftUpLeg`` and ``Bip01 L
    Thigh`` match ``LeftUpLeg`` and ``lThigh`` but ``RightUpperLeg`` does not match
    ``rLeg``."""
    n = name.rsplit(":", 1)[-1]
    tails = []
    for i in range(1, len(n)):
        a, b = n[i - 1], n[i]
        if b.isalnum() and (
            not a.isalnum() or (a.islower() and b.isupper()) or (a.isdigit() != b.isdigit())
        ):
            tails.append(re.sub(r"[^a-z0-9]", "", n[i:].lower()))
    return re.sub(r"[^a-z0-9]", "", n.lower()), tails


def _pick(names: list[str], candidates: tuple[str, ...]) -> int | None:
    """The first joint named like a candidate (candidates in order, exact keys first, then
    a rig prefix left out), or None."""
    keys = [_name_keys(n) for n in names]
    cands = [re.sub(r"[^a-z0-9]", "", c.lower()) for c in candidates]
    for c in cands:
        for i, (key, _) in enumerate(keys):
            if key == c:
                return i
    for c in cands:
        for i, (_, tails) in enumerate(keys):
            if c in tails:
                return i
    return None


def _head_top(sk, j: int) -> int | None:
    """A leaf joint under the head joint ``j`` that marks the top of the head (Mixamo's
    ``HeadTop_End``, 3ds Max's ``Head_Nub``), or None."""
    kids = [c for c, p in enumerate(sk.parents) if p == j]
    leaves = [c for c in kids if c not in sk.parents]
    for c in leaves:
        key = _name_keys(sk.names[c])[0]
        if any(t in key for t in ("top", "end", "nub")):
            return c
    return leaves[0] if len(kids) == 1 and leaves else None


@_guard("BVH")
def _bvh(path, *, units=None, scale=None, up=None):
    path = _check_path(path)
    sk = parse_bvh(path)
    jpos, ends = bvh_positions(sk)
    f = jpos.shape[0]
    pos = np.full((f, len(JOINTS), 3), np.nan)
    used = {}
    for k, joint in enumerate(JOINTS):
        j = _pick(sk.names, BVH_NAMES[joint])
        if j is None:
            continue
        top = _head_top(sk, j) if joint == "head" and j not in ends else None
        if joint == "head" and j in ends:
            pos[:, k] = 0.5 * (jpos[:, j] + ends[j])
            used[joint] = (sk.names[j], "End Site")
        elif top is not None:
            pos[:, k] = 0.5 * (jpos[:, j] + jpos[:, top])
            used[joint] = (sk.names[j], sk.names[top])
        else:
            pos[:, k] = jpos[:, j]
            used[joint] = (sk.names[j],)
    if units is not None and scale is not None:
        raise GaitfitError("give either units= (the file's units) or scale= (metres per unit)")
    if scale is not None:
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
            raise GaitfitError(f"scale={scale!r} must be a positive number (metres per unit)")
        pos, u = pos * float(scale), "m"
    elif units is not None:
        u = _norm_units(units)
    elif _CGSPEED & set(sk.names) and _guess_units(pos) == "unknown":
        # cgspeed's joint names are common in other rigs too (LeftHip, LowerBack): a
        # figure of a person's height in m, cm, mm or inches keeps its units (labelled
        # from that height); the CMU unit (a person ~30 units tall) is converted
        pos, u = pos * CMU_UNIT_M, "m"
    else:
        u = _guess_units(pos)
    fps = _fps(1.0 / sk.frame_time)
    times = np.arange(f) / fps
    return _finish(pos, times, fps, u, "bvh", up, None, 1, used)


def _guess_units(pos: np.ndarray) -> str:
    """Units label from the figure's head-to-ankle height (no conversion)."""
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices
        ankles = [JOINTS.index("r_ankle"), JOINTS.index("l_ankle")]
        d = pos[:, JOINTS.index("head")] - np.nanmean(pos[:, ankles], axis=1)
        h = float(np.nanmedian(np.linalg.norm(d, axis=-1)))
    for lo, name in ((1.0, "m"), (100.0, "cm"), (1000.0, "mm"), (1.0 / 0.0254, "in")):
        if lo <= h <= 2.2 * lo:
            return name
    return "unknown"


def _find_asf(path: Path) -> Path:
    subject = path.stem.split("_")[0]
    cand = path.with_name(f"{subject}.asf")
    if cand.is_file():
        return cand
    asfs = sorted(path.parent.glob("*.asf")) + sorted(path.parent.glob("*.ASF"))
    if len(asfs) == 1:
        return asfs[0]
    raise GaitfitError(
        f"{path}: cannot find its skeleton {cand.name} in {path.parent}; give it with "
        "--asf PATH (gaitfit analyze; from Python: asf=PATH) or put it beside the .amc"
    )


@_guard("AMC")
def _amc(path, *, asf=None, fps=120.0, up=None):
    path = _check_path(path)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps={fps!r} must be a positive number")
    asf = _find_asf(path) if asf is None else _check_path(asf)
    sk = parse_asf(asf)
    motion, degrees = parse_amc(path, sk)
    _, seg = amc_positions(sk, motion, degrees)
    f = motion["root"].shape[0]
    pos = np.full((f, len(JOINTS), 3), np.nan)
    used = {}
    for k, joint in enumerate(JOINTS):
        bone = AMC_BONES[joint]
        if bone not in seg:
            continue
        start, end = seg[bone]
        pos[:, k] = 0.5 * (start + end) if joint == "head" else start
        used[joint] = (bone,)
    pos = pos * (0.0254 / sk.length_unit)
    times = np.arange(f) / float(fps)
    return _finish(pos, times, float(fps), "m", "amc", up, None, 1, used)


@_guard("KinectGait")
def _kinect(path, *, fps=30.0, up=None):
    path = _check_path(path)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise GaitfitError(f"fps={fps!r} must be a positive number")
    names, xyz = read_kinect_joints(path)
    pos = np.full((xyz.shape[0], len(JOINTS), 3), np.nan)
    used = {}
    for k, joint in enumerate(JOINTS):
        if KINECT_NAMES[joint] in names:
            pos[:, k] = xyz[:, names.index(KINECT_NAMES[joint])]
            used[joint] = (KINECT_NAMES[joint],)
    if not used:
        raise GaitfitError(
            f"{path}: no Kinect joint names ({', '.join(names[:5])}); expected Head, "
            "Shoulder-Right, Hip-Right, ..."
        )
    times = np.arange(xyz.shape[0]) / float(fps)
    return _finish(pos, times, float(fps), "m", "kinect", up, None, 1, used)


def read_c3d(path, *, mapping=None, units=None, up=None) -> Trajectory:
    """Read a C3D file (ezc3d) -> canonical Trajectory in the file's units (POINT:UNITS).

    Markers: canonical joint names, else the CMU 41 / Plug-in Gait set (hip joint centres
    by regression), else ``mapping=`` (dict or JSON path).  ``units=`` overrides the label
    (no conversion); ``up=`` is recorded in :func:`read_mocap`'s info.  fps from the header.
    """
    return _c3d(path, mapping=mapping, units=units, up=up)[0]


def read_trc(path, *, mapping=None, units=None, up=None) -> Trajectory:
    """Read an OpenSim TRC file (own parser) -> canonical Trajectory; markers as for C3D."""
    return _trc(path, mapping=mapping, units=units, up=up)[0]


def read_bvh(path, *, units=None, scale=None, up=None) -> Trajectory:
    """Read a BVH file (own parser + FK) -> joint centres in the file's axes (Y up).

    Units: ``scale=`` metres per file unit (converted, units "m"); ``units=`` labels the
    file's units (no conversion); neither: cgspeed CMU BVH is converted to metres
    (x 0.056444), other files are labelled from the figure's height (m / cm / mm).
    """
    return _bvh(path, units=units, scale=scale, up=up)[0]


def read_amc(path, *, asf=None, fps=120.0, up=None) -> Trajectory:
    """Read an Acclaim AMC (+ its ASF) -> joint centres in metres, file axes (Y up), 120 Hz.

    The skeleton is ``asf=`` or the subject's ASF beside the AMC (``35.asf`` for
    ``35_01.amc``).  AMC files carry no rate: ``fps`` defaults to CMU's 120 Hz.
    """
    return _amc(path, asf=asf, fps=fps, up=up)[0]


def read_kinect(path, *, fps=30.0, up=None) -> Trajectory:
    """Read a KinectGait text file -> Trajectory in metres (Kinect camera axes, y up)."""
    return _kinect(path, fps=fps, up=up)[0]


_READ = {".c3d": _c3d, ".trc": _trc, ".bvh": _bvh, ".amc": _amc, ".txt": _kinect}


def read_mocap(path, **kwargs) -> tuple[Trajectory, MocapInfo]:
    """Read any mocap file by suffix -> ``(Trajectory, MocapInfo)`` (up axis, sources)."""
    suffix = Path(path).suffix.lower()
    if suffix not in _READ:
        raise GaitfitError(
            f"{path}: not a mocap file type ({suffix or 'no suffix'}); use one of "
            f"{', '.join(sorted(_READ))}"
        )
    return _READ[suffix](path, **kwargs)
