"""Acclaim ASF (skeleton) + AMC (motion) parsing and forward kinematics.

Own parser: PyPI has no maintained ASF/AMC reader (the known ones, e.g. CalciferZh's
AMCParser, are unpackaged scripts; ``acclaim``/``amc`` on PyPI are unrelated projects).

Acclaim convention (as in the CMU AMC viewer): each bone has a rest ``direction`` (unit
vector, global frame), ``length`` and ``axis`` angles giving its local frame C.  With the
frame's dof angles M (rotations applied in ``XYZ`` order: M = Rz @ Ry @ Rx), the bone's
global rotation is ``R = R_parent @ C @ M @ C^-1`` and its end is
``start + length * R @ direction``; a bone starts where its parent ends, the root bones
start at the root position (AMC TX TY TZ).  The root's rotation is ``C @ M @ C^-1``.

Lengths and root translation are in ASF length units; ``:units length L`` means
1 unit = 0.0254 / L metres (CMU: L = 0.45 -> x 0.056444 m, the CMU FAQ factor).  Output
is in metres, in the file's own axes (Acclaim/CMU: Y up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GaitfitError
from ._bvh import rotation

__all__ = ["AsfSkeleton", "parse_asf", "parse_amc", "amc_positions"]

_MAX_BONES = 500
_MAX_FRAMES = 10_000_000


@dataclass
class AsfSkeleton:
    """Parsed ASF: bones (parents before children), root layout, units."""

    names: list[str] = field(default_factory=list)
    direction: dict[str, np.ndarray] = field(default_factory=dict)
    length: dict[str, float] = field(default_factory=dict)
    axis: dict[str, tuple[np.ndarray, str]] = field(default_factory=dict)
    dof: dict[str, list[str]] = field(default_factory=dict)
    parent: dict[str, str] = field(default_factory=dict)
    root_order: list[str] = field(default_factory=list)
    root_axis: str = "XYZ"
    root_orientation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length_unit: float = 0.45  # ":units length"
    degrees: bool = True


def _read_text(path: Path, kind: str) -> str:
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise GaitfitError(f"{path}: not a valid {kind} file (undecodable bytes)") from None
    except OSError as e:
        raise GaitfitError(f"{path}: cannot read {kind} ({e.strerror})") from None
    if "\x00" in text:
        raise GaitfitError(f"{path}: not a valid {kind} file (binary data)")
    return text


def _nums(path, kind, toks, n=None) -> np.ndarray:
    try:
        v = np.array([float(t) for t in toks])
    except ValueError:
        raise GaitfitError(f"{path}: not a valid {kind} file (non-number in {toks[:4]})") from None
    if (n is not None and v.size != n) or not np.all(np.isfinite(v)):
        raise GaitfitError(f"{path}: not a valid {kind} file (bad numbers {toks[:4]})")
    return v


def _order(path, s: str) -> str:
    s = s.upper()
    if len(s) != 3 or sorted(s) != ["X", "Y", "Z"]:
        raise GaitfitError(f"{path}: not a valid ASF file (axis order {s[:8]!r})")
    return s


def parse_asf(path) -> AsfSkeleton:
    """Parse an ASF skeleton file."""
    path = Path(path)
    bad = f"{path}: not a valid ASF file"
    text = _read_text(path, "ASF")
    sk = AsfSkeleton()
    section = None
    bone: dict | None = None
    bones: list[dict] = []
    seen_bonedata = seen_root = False
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()
        if tok[0].startswith(":"):
            section = tok[0][1:].lower()
            seen_bonedata |= section == "bonedata"
            seen_root |= section == "root"
            continue
        key = tok[0].lower()
        if section == "units" and len(tok) >= 2:
            if key == "length":
                sk.length_unit = float(_nums(path, "ASF", tok[1:2], 1)[0])
            elif key == "angle":
                sk.degrees = tok[1].lower().startswith("deg")
        elif section == "root":
            if key == "order":
                sk.root_order = [t.lower() for t in tok[1:]]
            elif key == "axis" and len(tok) >= 2:
                sk.root_axis = _order(path, tok[1])
            elif key == "orientation":
                sk.root_orientation = _nums(path, "ASF", tok[1:4], 3)
        elif section == "bonedata":
            if key == "begin":
                if bone is not None:
                    raise GaitfitError(f"{bad} (bone block not closed with 'end')")
                bone = {}
            elif key == "end":
                if bone is None:
                    raise GaitfitError(f"{bad} ('end' without 'begin')")
                bones.append(bone)
                bone = None
                if len(bones) > _MAX_BONES:
                    raise GaitfitError(f"{bad} (too many bones)")
            elif bone is not None:
                if key == "name" and len(tok) >= 2:
                    bone["name"] = tok[1]
                elif key == "direction":
                    bone["direction"] = _nums(path, "ASF", tok[1:4], 3)
                elif key == "length":
                    bone["length"] = float(_nums(path, "ASF", tok[1:2], 1)[0])
                elif key == "axis" and len(tok) == 5:
                    bone["axis"] = (_nums(path, "ASF", tok[1:4], 3), _order(path, tok[4]))
                elif key == "dof":
                    bone["dof"] = [t.lower() for t in tok[1:]]
        elif section == "hierarchy":
            if key in ("begin", "end"):
                continue
            for child in tok[1:]:
                if child in sk.parent:
                    raise GaitfitError(f"{bad} (bone {child!r} has two parents)")
                sk.parent[child] = tok[0]
    if not (seen_root and seen_bonedata) or not bones or not sk.parent:
        raise GaitfitError(f"{bad} (needs :root, :bonedata and :hierarchy sections)")
    if bone is not None:
        raise GaitfitError(f"{bad} (last bone block not closed; truncated file?)")
    if not (math.isfinite(sk.length_unit) and sk.length_unit > 0):
        raise GaitfitError(f"{bad} (:units length must be positive)")
    for b in bones:
        if not {"name", "direction", "length"} <= set(b):
            raise GaitfitError(f"{bad} (a bone lacks name, direction or length)")
        n = b["name"]
        if n in sk.direction or n == "root":
            raise GaitfitError(f"{bad} (duplicate bone {n!r})")
        d = b["direction"]
        norm = float(np.linalg.norm(d))
        sk.direction[n] = d / norm if norm > 0 else d
        sk.length[n] = b["length"]
        sk.axis[n] = b.get("axis", (np.zeros(3), "XYZ"))
        dof = b.get("dof", [])
        if any(x not in ("rx", "ry", "rz", "tx", "ty", "tz", "l") for x in dof):
            raise GaitfitError(f"{bad} (bone {n!r} has unknown dof {dof})")
        sk.dof[n] = dof
    # order bones parents-first from the hierarchy
    order: list[str] = []
    frontier = ["root"]
    children: dict[str, list[str]] = {}
    for c, p in sk.parent.items():
        children.setdefault(p, []).append(c)
    while frontier:
        p = frontier.pop(0)
        for c in children.get(p, []):
            if c not in sk.direction:
                raise GaitfitError(f"{bad} (hierarchy names unknown bone {c!r})")
            if c in order:
                raise GaitfitError(f"{bad} (hierarchy has a cycle)")
            order.append(c)
            frontier.append(c)
    if not order:
        raise GaitfitError(f"{bad} (hierarchy does not start at root)")
    sk.names = order
    if not sk.root_order:
        sk.root_order = ["tx", "ty", "tz", "rx", "ry", "rz"]
    if sorted(sk.root_order) != ["rx", "ry", "rz", "tx", "ty", "tz"]:
        raise GaitfitError(f"{bad} (root order {sk.root_order} is not TX TY TZ RX RY RZ)")
    return sk


def parse_amc(path, sk: AsfSkeleton) -> tuple[dict[str, np.ndarray], bool]:
    """Parse an AMC file against ``sk`` -> ``({bone: (frames, n_dof)}, degrees)``."""
    path = Path(path)
    bad = f"{path}: not a valid AMC file"
    text = _read_text(path, "AMC")
    n_dof = {n: len(d) for n, d in sk.dof.items()}
    n_dof["root"] = 6
    degrees = sk.degrees
    frames: list[dict[str, list[str]]] = []
    cur: dict[str, list[str]] | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith(":"):
            if line.upper().startswith(":RADIANS"):
                degrees = False
            elif line.upper().startswith(":DEGREES"):
                degrees = True
            continue
        tok = line.split()
        if len(tok) == 1 and tok[0].isdigit():
            cur = {}
            frames.append(cur)
            if len(frames) > _MAX_FRAMES:
                raise GaitfitError(f"{bad} (too many frames)")
            continue
        if cur is None:
            raise GaitfitError(f"{bad} (data before the first frame number)")
        name = tok[0]
        if name not in n_dof:
            raise GaitfitError(
                f"{bad} (bone {name[:30]!r} is not in the skeleton; pass the matching asf=)"
            )
        if len(tok) - 1 != n_dof[name]:
            raise GaitfitError(
                f"{bad} (frame {len(frames)}: {name} has {len(tok) - 1} values, the ASF "
                f"gives {n_dof[name]} dof; truncated file or wrong asf=?)"
            )
        cur[name] = tok[1:]
    if not frames:
        raise GaitfitError(f"{bad} (no frames)")
    if any("root" not in fr for fr in frames):
        raise GaitfitError(f"{bad} (a frame has no root line; truncated file?)")
    keys = set(frames[0])
    if any(set(fr) != keys for fr in frames):
        raise GaitfitError(f"{bad} (frames list different bones; truncated file?)")
    out = {}
    for name in keys:
        arr = _nums(path, "AMC", [v for fr in frames for v in fr[name]])
        out[name] = arr.reshape(len(frames), n_dof[name])
    return out, degrees


def _euler(angles: np.ndarray, order: str, degrees: bool) -> np.ndarray:
    """``(..., 3)`` angles about X, Y, Z applied in ``order`` -> ``(..., 3, 3)``."""
    a = angles if degrees else np.rad2deg(angles)
    r = np.broadcast_to(np.eye(3), a.shape[:-1] + (3, 3))
    for ax in order:  # first letter applied first: R = R_last @ ... @ R_first
        i = "XYZ".index(ax)
        r = rotation(i, a[..., i]) @ r
    return r


def amc_positions(sk: AsfSkeleton, motion: dict[str, np.ndarray], degrees: bool):
    """Forward kinematics -> ``(root (frames, 3), {bone: (start, end)})`` in ASF units."""
    root = motion["root"]
    f = root.shape[0]
    idx = {k: i for i, k in enumerate(sk.root_order)}
    trans = root[:, [idx["tx"], idx["ty"], idx["tz"]]]
    rang = root[:, [idx["rx"], idx["ry"], idx["rz"]]]
    rorder = "".join(k[1].upper() for k in sk.root_order if k.startswith("r"))
    c = _euler(sk.root_orientation, sk.root_axis, sk.degrees)
    rot = {"root": c @ _euler(rang, rorder, degrees) @ c.T}
    end = {"root": trans}
    seg = {}
    for name in sk.names:
        p = sk.parent[name]
        ax, order = sk.axis[name]
        c = _euler(ax, order, sk.degrees)
        dof = sk.dof[name]
        ang = np.zeros((f, 3))
        vals = motion.get(name)
        for k, d in enumerate(dof):
            if d[0] == "r" and vals is not None:
                ang[:, "xyz".index(d[1])] = vals[:, k]
        rot[name] = rot[p] @ c @ _euler(ang, "XYZ", degrees) @ c.T
        start = end[p]
        end[name] = start + sk.length[name] * np.einsum("fij,j->fi", rot[name], sk.direction[name])
        seg[name] = (start, end[name])
    return trans, seg
