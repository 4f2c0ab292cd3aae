"""Mapping of mocap markers / skeleton joints to the 13 canonical joints, and up-axis detection.

Marker sets (C3D, TRC):

- gaitfit's own files: labels already are the canonical joint names (``head``, ``r_hip`` ...).
- CMU 41-marker set (CMU Graphics Lab, Vicon) and the Plug-in Gait names: ``head`` = mean of
  LFHD/RFHD/LBHD/RBHD; shoulders LSHO/RSHO; elbows LELB/RELB; wrist centres = midpoint of
  LWRA/LWRB (RWRA/RWRB); knees LKNE/RKNE; ankles LANK/RANK; hip joint centres from the
  pelvis markers (CMU LFWT/RFWT front waist ~ ASIS, LBWT/RBWT back waist ~ PSIS; Plug-in Gait
  LASI/RASI, LPSI/RPSI) by the regression in :func:`hip_joint_centres`.
- A user mapping (dict, or a JSON file ``{"r_shoulder": "RSHO", "r_hip": ["RASI", "RPSI"]}``):
  a list means the mean of several markers.  Joints it leaves out are missing (NaN).

Labels are matched exactly first, then without a subject prefix (``TakeoMonday:LSHO`` ->
``LSHO``) and case-insensitively.  A mean of several markers is missing in any frame where
one of them is missing.

Skeleton names (BVH, ASF/AMC) and Kinect joint names are in :data:`BVH_NAMES`,
:data:`AMC_BONES` and :data:`KINECT_NAMES`.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError

__all__ = [
    "AMC_BONES",
    "BVH_NAMES",
    "CMU_MARKERS",
    "KINECT_NAMES",
    "detect_up_axis",
    "hip_joint_centres",
    "load_mapping",
    "map_markers",
    "parse_up",
]

#: CMU 41-marker / Plug-in Gait markers used for each canonical joint (hips: see
#: :func:`hip_joint_centres`).  Several names = mean of the markers.
CMU_MARKERS: dict[str, tuple[str, ...]] = {
    "head": ("LFHD", "RFHD", "LBHD", "RBHD"),
    "r_shoulder": ("RSHO",),
    "l_shoulder": ("LSHO",),
    "r_elbow": ("RELB",),
    "l_elbow": ("LELB",),
    "r_wrist": ("RWRA", "RWRB"),
    "l_wrist": ("LWRA", "LWRB"),
    "r_knee": ("RKNE",),
    "l_knee": ("LKNE",),
    "r_ankle": ("RANK",),
    "l_ankle": ("LANK",),
}
#: Pelvis marker aliases: (left ASIS, right ASIS, left PSIS, right PSIS).
_PELVIS_SETS = (("LFWT", "RFWT", "LBWT", "RBWT"), ("LASI", "RASI", "LPSI", "RPSI"))

#: BVH joint names tried in order for each canonical joint (cgspeed CMU, Mixamo-style,
#: Acclaim bone names).  The BVH joint position is the joint centre at the start of the
#: bone; ``head`` is the midpoint of the Head joint and its end site (the head centre).
BVH_NAMES: dict[str, tuple[str, ...]] = {
    "head": ("Head", "head"),
    "r_shoulder": ("RightArm", "RightUpArm", "RightShoulder", "rhumerus"),
    "l_shoulder": ("LeftArm", "LeftUpArm", "LeftShoulder", "lhumerus"),
    "r_elbow": ("RightForeArm", "RightLowArm", "RightElbow", "rradius"),
    "l_elbow": ("LeftForeArm", "LeftLowArm", "LeftElbow", "lradius"),
    "r_wrist": ("RightWrist", "rwrist", "RightHand"),
    "l_wrist": ("LeftWrist", "lwrist", "LeftHand"),
    "r_hip": ("RightUpLeg", "RightHip", "RightThigh", "rfemur"),
    "l_hip": ("LeftUpLeg", "LeftHip", "LeftThigh", "lfemur"),
    "r_knee": ("RightLeg", "RightKnee", "RightShin", "rtibia"),
    "l_knee": ("LeftLeg", "LeftKnee", "LeftShin", "ltibia"),
    "r_ankle": ("RightFoot", "RightAnkle", "rfoot"),
    "l_ankle": ("LeftFoot", "LeftAnkle", "lfoot"),
}

#: CMU Acclaim bone whose *start* (proximal end) is each joint centre; ``head`` is the
#: midpoint of the head bone.
AMC_BONES: dict[str, str] = {
    "head": "head",
    "r_shoulder": "rhumerus",
    "l_shoulder": "lhumerus",
    "r_elbow": "rradius",
    "l_elbow": "lradius",
    "r_wrist": "rwrist",
    "l_wrist": "lwrist",
    "r_hip": "rfemur",
    "l_hip": "lfemur",
    "r_knee": "rtibia",
    "l_knee": "ltibia",
    "r_ankle": "rfoot",
    "l_ankle": "lfoot",
}

#: Kinect v1 joint names (KinectGait text files) for each canonical joint.
KINECT_NAMES: dict[str, str] = {
    "head": "Head",
    "r_shoulder": "Shoulder-Right",
    "l_shoulder": "Shoulder-Left",
    "r_elbow": "Elbow-Right",
    "l_elbow": "Elbow-Left",
    "r_wrist": "Wrist-Right",
    "l_wrist": "Wrist-Left",
    "r_hip": "Hip-Right",
    "l_hip": "Hip-Left",
    "r_knee": "Knee-Right",
    "l_knee": "Knee-Left",
    "r_ankle": "Ankle-Right",
    "l_ankle": "Ankle-Left",
}


def parse_up(up) -> int | None:
    """``None``, 0/1/2 or ``"x"/"y"/"z"`` (optionally signed, ``"+z"``) -> axis index."""
    if up is None:
        return None
    if isinstance(up, (int, np.integer)) and not isinstance(up, bool) and 0 <= int(up) <= 2:
        return int(up)
    if isinstance(up, str) and up.strip().lower().lstrip("+-") in ("x", "y", "z"):
        return "xyz".index(up.strip().lower().lstrip("+-"))
    raise GaitfitError(f"up={up!r} is not an axis; use 'x', 'y', 'z' or 0, 1, 2")


def detect_up_axis(traj: Trajectory) -> int:
    """Best-effort index (0, 1, 2) of the vertical axis: the one along which head and ankles
    are farthest apart (median over frames of head minus mean ankle).

    Works for any upright figure in any world frame (Z-up Vicon, Y-up BVH/Kinect) and for
    image coordinates (returns 1: y, pointing down).  The figure is "upright" along that
    axis when the head coordinate is larger than the ankles' (smaller in image coords).
    Raises :class:`GaitfitError` when head or both ankles are never seen.
    """
    pos = np.asarray(traj.positions, dtype=float)
    try:
        head = pos[:, traj.joints.index("head")]
        ankles = [pos[:, traj.joints.index(n)] for n in ("r_ankle", "l_ankle") if n in traj.joints]
    except ValueError:
        raise GaitfitError(
            "cannot detect the up axis: the trajectory has no 'head' joint; pass up= explicitly"
        ) from None
    if not ankles:
        raise GaitfitError(
            "cannot detect the up axis: the trajectory has no ankle joints; pass up= explicitly"
        )
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no ankle seen
        d = head - np.nanmean(np.stack(ankles), axis=0)
    d = d[np.all(np.isfinite(d), axis=1)]
    if d.shape[0] == 0:
        raise GaitfitError(
            "cannot detect the up axis: head and ankles are never seen in the same frame; "
            "pass up= explicitly"
        )
    return int(np.argmax(np.abs(np.median(d, axis=0))))


def hip_joint_centres(lasis, rasis, lpsis, rpsis) -> tuple[np.ndarray, np.ndarray]:
    """Right and left hip joint centres ``(frames, 3)`` from the four pelvis markers.

    Regression of Bell, Pedersen & Brand (1990) "A comparison of the accuracy of several
    hip center location prediction methods", J. Biomech. 23(6):617-621 (coefficients of
    Bell, Brand & Pedersen 1989, as used by Davis et al. 1991, Hum. Mov. Sci. 10:575-587):
    in the pelvis frame with origin at the ASIS midpoint, lateral axis L along LASIS->RASIS,
    anterior axis A from the PSIS midpoint towards the ASIS midpoint (orthogonal to L),
    superior U = L x A, and pelvis width PW = |RASIS - LASIS|::

        HJC = O + PW * (-0.19 A - 0.30 U +/- 0.36 L)      (+ right, - left)

    Same units as the input; frames with any marker missing give NaN.  For the CMU set the
    front/back waist markers (LFWT/RFWT, LBWT/RBWT) stand in for ASIS/PSIS, which they
    approximate (they sit on the waist belt, so expect errors of a few cm).
    """
    la, ra, lp, rp = (np.asarray(m, dtype=float) for m in (lasis, rasis, lpsis, rpsis))
    with np.errstate(invalid="ignore", divide="ignore"):
        o = 0.5 * (la + ra)
        lat = ra - la
        pw = np.linalg.norm(lat, axis=-1, keepdims=True)
        lat = lat / pw
        back = 0.5 * (lp + rp)
        ant = o - back
        ant = ant - np.sum(ant * lat, axis=-1, keepdims=True) * lat
        ant = ant / np.linalg.norm(ant, axis=-1, keepdims=True)
        sup = np.cross(lat, ant)
        base = o + pw * (-0.19 * ant - 0.30 * sup)
        right = base + 0.36 * pw * lat
        left = base - 0.36 * pw * lat
    bad = ~(np.all(np.isfinite(right), axis=-1) & (pw[..., 0] > 0))
    right[bad] = np.nan
    left[bad] = np.nan
    return right, left


def load_mapping(mapping) -> dict[str, tuple[str, ...]]:
    """Validate a user mapping (dict or JSON file path) -> ``{joint: (label, ...)}``."""
    if isinstance(mapping, (str, Path)):
        path = Path(mapping)
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise GaitfitError(f"{path}: mapping file not found") from None
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise GaitfitError(
                f"{path}: mapping file is not valid JSON ({type(e).__name__}); write "
                '{"r_shoulder": "RSHO", "r_hip": ["RASI", "RPSI"], ...}'
            ) from None
    else:
        raw = mapping
    if not isinstance(raw, Mapping) or not raw:
        raise GaitfitError(
            'mapping must be a non-empty JSON object {"<joint>": "<marker>" | ["<m1>", ...]}'
        )
    out: dict[str, tuple[str, ...]] = {}
    for key, val in raw.items():
        if key not in JOINTS:
            raise GaitfitError(
                f"mapping key {key!r} is not a canonical joint; use one of {', '.join(JOINTS)}"
            )
        if isinstance(val, str):
            val = (val,)
        if (
            not isinstance(val, Sequence)
            or not val
            or not all(isinstance(v, str) and v for v in val)
        ):
            raise GaitfitError(
                f"mapping for {key!r} must be a marker name or a non-empty list of names"
            )
        out[key] = tuple(val)
    return out


def _norm(label: str) -> str:
    return label.strip().rsplit(":", 1)[-1].strip().upper()


class _Labels:
    """Label lookup: exact, then normalized (prefix stripped, upper case)."""

    def __init__(self, labels: Sequence[str]):
        self.exact = {}
        for i, lab in enumerate(labels):
            self.exact.setdefault(lab, i)
        self.norm: dict[str, list[int]] = {}
        for i, lab in enumerate(labels):
            self.norm.setdefault(_norm(lab), []).append(i)
        self.labels = list(labels)

    def find(self, name: str, *, strict_exact: bool = False) -> int | None:
        if name in self.exact:
            return self.exact[name]
        if strict_exact:
            return None
        hits = self.norm.get(_norm(name), [])
        if len(hits) > 1:
            prefixes = sorted({self.labels[i].rsplit(":", 1)[0] for i in hits})
            raise GaitfitError(
                f"marker {name!r} appears {len(hits)} times ({', '.join(prefixes)}): the "
                "file holds several subjects; pass mapping= with full labels like 'Subj:LSHO'"
            )
        return hits[0] if hits else None


def _mean_of(data: np.ndarray, idx: Sequence[int]) -> np.ndarray:
    return np.mean(data[:, list(idx)], axis=1)  # NaN if any is missing


def map_markers(
    labels: Sequence[str], data: np.ndarray, mapping=None
) -> tuple[np.ndarray, dict[str, tuple[str, ...]], str]:
    """Map markers ``data`` (frames, markers, 3) to ``(frames, 13, 3)`` canonical joints.

    Returns ``(positions, used, how)``: ``used`` maps each found joint to its source labels
    and ``how`` is ``"user"``, ``"canonical"`` or ``"cmu"``.  Raises :class:`GaitfitError`
    when no joint can be mapped (the message suggests ``mapping=``).
    """
    data = np.asarray(data, dtype=float)
    n = data.shape[0]
    look = _Labels(labels)
    out = np.full((n, len(JOINTS), 3), np.nan)
    used: dict[str, tuple[str, ...]] = {}
    if mapping is not None:
        user = load_mapping(mapping)
        missing = []
        for j, names in user.items():
            idx = [look.find(m) for m in names]
            if any(i is None for i in idx):
                missing += [m for m, i in zip(names, idx, strict=True) if i is None]
                continue
            out[:, JOINTS.index(j)] = _mean_of(data, idx)
            used[j] = tuple(labels[i] for i in idx)
        if missing:
            raise GaitfitError(
                f"mapping names marker(s) not in the file: {', '.join(missing[:6])}; the file "
                f"has {', '.join(list(labels)[:12])}{' ...' if len(labels) > 12 else ''}"
            )
        return out, used, "user"

    canon = {j: look.find(j) for j in JOINTS}
    canon = {j: i for j, i in canon.items() if i is not None}
    cmu: dict[str, tuple[int, ...]] = {}
    for j, names in CMU_MARKERS.items():
        idx = [look.find(m) for m in names]
        if all(i is not None for i in idx):
            cmu[j] = tuple(idx)
    pelvis = None
    for names in _PELVIS_SETS:
        idx = [look.find(m) for m in names]
        if all(i is not None for i in idx):
            pelvis = idx
            break
    n_cmu = len(cmu) + (2 if pelvis else 0)
    if not canon and n_cmu == 0:
        raise GaitfitError(
            "no marker matches the canonical joints or the CMU/Plug-in Gait marker set "
            f"(labels: {', '.join(list(labels)[:10])}{' ...' if len(labels) > 10 else ''}); "
            'pass mapping= a JSON file like {"r_shoulder": "RSHO", "r_hip": ["RASI", "RPSI"]}'
        )
    if len(canon) >= n_cmu:
        for j, i in canon.items():
            out[:, JOINTS.index(j)] = data[:, i]
            used[j] = (labels[i],)
        return out, used, "canonical"
    for j, idx in cmu.items():
        out[:, JOINTS.index(j)] = _mean_of(data, idx)
        used[j] = tuple(labels[i] for i in idx)
    if pelvis:
        r, l = hip_joint_centres(*(data[:, i] for i in pelvis))
        out[:, JOINTS.index("r_hip")] = r
        out[:, JOINTS.index("l_hip")] = l
        used["r_hip"] = used["l_hip"] = tuple(labels[i] for i in pelvis)
    return out, used, "cmu"
