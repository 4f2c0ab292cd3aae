"""BVH (Biovision hierarchy) parsing and forward kinematics.

Own parser, written after checking PyPI: ``bvh`` 0.3 (2017, unmaintained) only tokenizes
and has no forward kinematics; ``pymo`` on PyPI is an unrelated MongoDB package (the BVH
"PyMO" is not published there); ``bvhio`` 1.5 is maintained but pulls in PyGLM and
spatial-transform as pinned dependencies and builds per-joint Python objects, which is
heavy for one vectorised FK pass.  This module is ~150 lines of numpy.

Conventions: ``CHANNELS`` give the local rotation as the product of the listed axis
rotations in order (``Zrotation Yrotation Xrotation`` -> R = Rz @ Ry @ Rx, column vectors,
degrees); a joint's position channels replace its OFFSET on those axes (root); a joint
sits at ``parent_pos + parent_R @ offset`` and its frame is ``parent_R @ R_local``.
Positions are in the file's own axes (BVH convention: Y up) and length units.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GaitfitError

__all__ = ["BvhSkeleton", "parse_bvh", "bvh_positions", "rotation"]

_MAX_JOINTS = 1000
_AXES = {"X": 0, "Y": 1, "Z": 2}
_NAME_LINE = re.compile(
    r"^([ \t]*(?:ROOT|JOINT)[ \t]+)([^{\r\n]*?[^{\s])([ \t]*\{?[ \t]*\r?)$", re.M
)


def rotation(axis: int, deg: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` about ``axis`` (0/1/2) by ``deg`` degrees."""
    a = np.deg2rad(np.asarray(deg, dtype=float))
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


@dataclass
class BvhSkeleton:
    """Parsed BVH: joints in file order (parents first), channel layout and motion."""

    names: list[str] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    offsets: list[np.ndarray] = field(default_factory=list)
    channels: list[list[str]] = field(default_factory=list)
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)
    motion: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frame_time: float = 0.0


def _bad(path, what: str) -> GaitfitError:
    return GaitfitError(f"{path}: not a valid BVH file ({what}); export it again as BVH")


def _float(path, tok: str, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise _bad(path, f"{what}: {tok[:20]!r} is not a number") from None
    if not math.isfinite(v):
        raise _bad(path, f"{what}: non-finite value {tok!r}")
    return v


def parse_bvh(path) -> BvhSkeleton:
    """Parse the HIERARCHY and MOTION sections of a BVH file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise _bad(path, "undecodable bytes") from None
    except OSError as e:
        raise GaitfitError(f"{path}: cannot read ({e.strerror})") from None
    head, sep, motion = text.partition("MOTION")
    if not sep:
        raise _bad(path, "no MOTION section")
    # joint names with spaces (3ds Max Biped: "JOINT Bip01 L Thigh"): one token, "_" for " "
    head = _NAME_LINE.sub(lambda m: m[1] + "_".join(m[2].split()) + m[3], head)
    tok = head.split()
    if not tok or tok[0] != "HIERARCHY":
        raise _bad(path, "must start with HIERARCHY")
    sk = BvhSkeleton()
    stack: list[int] = []  # joint index per open brace (-1 for End Site)
    pending: tuple[str, int] | None = None
    i = 1
    n = len(tok)

    def take(k: int) -> list[str]:
        nonlocal i
        if i + k > n:
            raise _bad(path, "hierarchy ends early")
        out = tok[i : i + k]
        i += k
        return out

    while i < n:
        t = tok[i]
        i += 1
        if t in ("ROOT", "JOINT"):
            (name,) = take(1)
            if (t == "ROOT") != (not stack):
                raise _bad(path, f"{t} {name} in the wrong place")
            pending = (name, stack[-1] if stack else -1)
        elif t == "End":
            if take(1) != ["Site"] or not stack or stack[-1] < 0:
                raise _bad(path, "misplaced End Site")
            pending = ("\0end", stack[-1])
        elif t == "{":
            if pending is None:
                raise _bad(path, "unexpected '{'")
            name, parent = pending
            pending = None
            if name == "\0end":
                stack.append(-1 - parent)
            else:
                if len(sk.names) >= _MAX_JOINTS:
                    raise _bad(path, "too many joints")
                sk.names.append(name)
                sk.parents.append(parent)
                sk.offsets.append(np.zeros(3))
                sk.channels.append([])
                stack.append(len(sk.names) - 1)
        elif t == "}":
            if not stack:
                raise _bad(path, "unbalanced '}'")
            stack.pop()
        elif t == "OFFSET":
            if not stack:
                raise _bad(path, "OFFSET outside a joint")
            off = np.array([_float(path, v, "OFFSET") for v in take(3)])
            if stack[-1] < 0:
                sk.end_sites[-1 - stack[-1]] = off
            else:
                sk.offsets[stack[-1]] = off
        elif t == "CHANNELS":
            if not stack or stack[-1] < 0:
                raise _bad(path, "CHANNELS outside a joint")
            (k,) = take(1)
            if not k.isdigit() or int(k) > 6:
                raise _bad(path, f"bad channel count {k!r}")
            chans = take(int(k))
            for c in chans:
                if len(c) != 9 or c[0] not in _AXES or c[1:] not in ("position", "rotation"):
                    raise _bad(path, f"unknown channel {c[:20]!r}")
            sk.channels[stack[-1]] = chans
        else:
            raise _bad(path, f"unexpected token {t[:20]!r} in HIERARCHY")
    if stack or pending is not None:
        raise _bad(path, "hierarchy braces are not closed")
    if not sk.names:
        raise _bad(path, "no joints")
    if len(set(sk.names)) != len(sk.names):
        raise _bad(path, "duplicate joint names")
    mt = motion.split()
    if len(mt) < 5 or mt[0] != "Frames:" or mt[2:4] != ["Frame", "Time:"]:
        raise _bad(path, "MOTION must give 'Frames: N' and 'Frame Time: T'")
    if not mt[1].isdigit():
        raise _bad(path, f"Frames: {mt[1][:20]!r} is not a whole number")
    n_frames = int(mt[1])
    sk.frame_time = _float(path, mt[4], "Frame Time")
    if not 0 < sk.frame_time < 1e3:
        raise _bad(path, f"Frame Time {sk.frame_time} must be positive")
    n_ch = sum(len(c) for c in sk.channels)
    vals = mt[5:]
    if n_frames < 1:
        raise GaitfitError(f"{path}: BVH file has no frames (Frames: 0)")
    if len(vals) != n_frames * n_ch:
        raise _bad(
            path,
            f"{len(vals)} motion values, expected {n_frames} frames x {n_ch} channels "
            "(truncated file?)",
        )
    try:
        data = np.array(vals, dtype=float)
    except ValueError:
        raise _bad(path, "motion data holds a non-number") from None
    if not np.all(np.isfinite(data)):
        raise _bad(path, "motion data holds non-finite values")
    sk.motion = data.reshape(n_frames, n_ch)
    return sk


def bvh_positions(sk: BvhSkeleton) -> tuple[np.ndarray, dict[int, np.ndarray]]:
    """Forward kinematics: joint positions ``(frames, joints, 3)`` and end-site positions
    ``{joint index: (frames, 3)}``, in the file's axes and units."""
    f = sk.motion.shape[0]
    nj = len(sk.names)
    pos = np.zeros((f, nj, 3))
    rot = np.zeros((f, nj, 3, 3))
    col = 0
    for j in range(nj):
        t = np.broadcast_to(sk.offsets[j], (f, 3)).copy()
        r = np.broadcast_to(np.eye(3), (f, 3, 3)).copy()
        for c in sk.channels[j]:
            v = sk.motion[:, col]
            col += 1
            if c.endswith("position"):
                t[:, _AXES[c[0]]] = v
            else:
                r = r @ rotation(_AXES[c[0]], v)
        p = sk.parents[j]
        if p < 0:
            pos[:, j] = t
            rot[:, j] = r
        else:
            pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], t)
            rot[:, j] = rot[:, p] @ r
    ends = {
        j: pos[:, j] + np.einsum("fij,j->fi", rot[:, j], off) for j, off in sk.end_sites.items()
    }
    return pos, ends
