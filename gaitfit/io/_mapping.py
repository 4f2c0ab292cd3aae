"""Mapping of mocap markers / skeleton joints to the 13 canonical joints, and up-axis detection.

Marker sets (C3D, TRC):

- gaitfit's own files: labels already are the canonical joint names (``head``, ``r_hip`` ...).
- CMU 41-marker set (CMU Graphics Lab, Vicon) and the Plug-in Gait names: ``head`` = mean of
  LFHD/RFHD/LBHD/RBHD; shoulders LSHO/RSHO; elbows LELB/RELB; wrist centres = midpoint of
  LWRA/LWRB (RWRA/RWRB); knees LKNE/RKNE; ankles LANK/RANK; hip joint centres from the
  pelvis markers (CMU LFWT/RFWT front waist ~ ASIS, LBWT/RBWT back waist ~ PSIS; Plug-in Gait
  LASI/RASI, LPSI/RPSI or SACR) by the regression in :func:`hip_joint_centres`.
- The OpenSim example marker sets (Gait2354 / Gait2392 ``subject01_walk1.trc``: ``R.ASIS``,
  ``L.ASIS``, ``V.Sacral``, thigh and shank clusters, ``R.Heel``, ``R.Acromium``,
  ``R.Elbow``, ``R.Wrist.Med``/``.Lat``, ``Top.Head`` ...), names matched ignoring case and
  separators (``R.ASIS`` = ``r_asis`` = ``RASIS``): see :data:`OPENSIM_MARKERS`.  Joint
  centres the set has no markers for are *virtual* (one :class:`GaitfitWarning` names
  them): hips by :func:`hip_joint_centres` from the ASIS and the sacrum, knees and
  ankles as the midpoint of lateral/medial markers or, with only segment clusters, the
  functional joint centre of :func:`functional_joint_centre`, or else a single lateral
  marker (:data:`OPENSIM_LATERAL`).
- A user mapping (dict, or a JSON file; the command line's ``--map FILE.json``): see
  :func:`load_mapping`.  Joints it leaves out are missing (NaN).

Labels are matched exactly first, then without a subject prefix (``TakeoMonday:LSHO`` ->
``LSHO``) and case-insensitively (OpenSim names also ignoring separators).  A mean of several markers is missing in any frame where
one of them is missing.

Skeleton names (BVH, ASF/AMC) and Kinect joint names are in :data:`BVH_NAMES`,
:data:`AMC_BONES` and :data:`KINECT_NAMES`.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError, GaitfitWarning

__all__ = [
    "AMC_BONES",
    "BVH_NAMES",
    "CMU_MARKERS",
    "KINECT_NAMES",
    "MAPPING_HELP",
    "OPENSIM_LATERAL",
    "OPENSIM_MARKERS",
    "OPENSIM_PELVIS",
    "OPENSIM_SEGMENTS",
    "detect_up_axis",
    "functional_joint_centre",
    "hip_joint_centres",
    "hip_markers_from_centres",
    "rigid_frames",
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
#: Pelvis marker aliases: (left ASIS, right ASIS, left PSIS, right PSIS); Plug-in Gait's
#: single sacral marker SACR stands for the midpoint of the two PSIS (as OpenSim's V.Sacral).
_PELVIS_SETS = (
    ("LFWT", "RFWT", "LBWT", "RBWT"),
    ("LASI", "RASI", "LPSI", "RPSI"),
    ("LASI", "RASI", "SACR", "SACR"),
)

#: What to tell a user whose marker set is not recognised (the CLI's ``--map`` option).
MAPPING_HELP = (
    "pass --map FILE.json (a JSON object joint -> marker name or list of names to "
    'average), e.g. {"r_shoulder": "RSHO", "l_shoulder": "LSHO", "r_hip": ["RASI", "RPSI"]} '
    "(from Python: mapping= the file or a dict)"
)

#: OpenSim example marker sets (Gait2354 / Gait2392 trials): for each canonical joint the
#: marker groups tried in order; a group of several names is their mean.  Names are
#: matched ignoring case, separators and a subject prefix.  ``Acromium`` is OpenSim's
#: spelling; ``Acromion`` is accepted too.  Knees and ankles without markers are
#: virtual (:data:`OPENSIM_SEGMENTS`), hips always are (:data:`OPENSIM_PELVIS`).
OPENSIM_MARKERS: dict[str, tuple[tuple[str, ...], ...]] = {
    "head": (("R.Temple", "L.Temple", "Top.Head"), ("Top.Head",), ("Head",)),
    **{
        f"{s}_{joint}": groups
        for s, S in (("r", "R"), ("l", "L"))
        for joint, groups in (
            ("shoulder", ((f"{S}.Acromium",), (f"{S}.Acromion",), (f"{S}.Shoulder",))),
            ("elbow", ((f"{S}.Elbow.Lat", f"{S}.Elbow.Med"), (f"{S}.Elbow",))),
            ("wrist", ((f"{S}.Wrist.Lat", f"{S}.Wrist.Med"), (f"{S}.Wrist",))),
            ("knee", ((f"{S}.Knee.Lat", f"{S}.Knee.Med"),)),
            ("ankle", ((f"{S}.Ankle.Lat", f"{S}.Ankle.Med"),)),
        )
    },
}
#: OpenSim pelvis markers: (left ASIS, right ASIS, sacrum); the sacrum stands for the
#: midpoint of the two PSIS in :func:`hip_joint_centres`.
OPENSIM_PELVIS: tuple[str, str, str] = ("L.ASIS", "R.ASIS", "V.Sacral")
#: Single lateral markers used as knee / ankle when neither a lateral/medial pair nor the
#: segment clusters are there (as the CMU set's LKNE/RKNE, LANK/RANK are used): the joint
#: is then the skin marker itself, about half a joint width (4-5 cm) lateral of the
#: joint centre; the warning names it.
OPENSIM_LATERAL: dict[str, tuple[str, ...]] = {
    f"{s}_{j}": (f"{S}.{J}.Lat", f"{S}.{J}")
    for s, S in (("r", "R"), ("l", "L"))
    for j, J in (("knee", "Knee"), ("ankle", "Ankle"))
}
#: OpenSim segment marker clusters (rigid, >= 3 markers each) for virtual knee and ankle
#: centres: knee between thigh and shank, ankle between shank and foot.
OPENSIM_SEGMENTS: dict[str, tuple[str, ...]] = {
    f"{S}.{seg}": tuple(f"{S}.{m}" for m in names)
    for S in ("R", "L")
    for seg, names in (
        ("Thigh", ("Thigh.Upper", "Thigh.Front", "Thigh.Rear")),
        ("Shank", ("Shank.Upper", "Shank.Front", "Shank.Rear")),
        ("Foot", ("Heel", "Midfoot.Sup", "Midfoot.Lat", "Toe.Tip")),
    )
}

#: Bone names per canonical joint, side-neutral: ``@`` is ``Left``/``Right``, ``#`` is
#: ``l``/``r`` (prefix, ``l_thigh``, ``lThigh``) and ``$`` the side as a suffix
#: (``thigh_l``, ``thigh.L``).  Upper-arm names come before ``@Shoulder``: in cgspeed,
#: Mixamo and Xsens rigs that bone is the clavicle, in SMPL and the 3ds Max cgspeed
#: conversion (131_01) the shoulder joint itself.  Likewise ``@Ankle`` before ``@Foot``
#: (SMPL's ``left_foot`` is the toe) and ``@Wrist`` before ``@Hand``.
_BVH_BONES: dict[str, tuple[str, ...]] = {
    joint: tuple(names.split())
    for joint, names in (
        (
            "shoulder",
            "@Arm @UpArm @UpperArm #UpperArm #UpArm #Shldr #ShldrBend UpperArm$ "
            "Upper_Arm$ @Shoulder #Shoulder #humerus",
        ),
        (
            "elbow",
            "@ForeArm @LowArm @LowerArm @Elbow #ForeArm #ForearmBend #LowerArm #LowArm "
            "#Elbow LowerArm$ ForeArm$ Elbow$ #radius",
        ),
        ("wrist", "@Wrist #wrist Wrist$ @Hand #Hand Hand$"),
        (
            "hip",
            "@UpLeg @UpperLeg @Hip @Thigh #Thigh #ThighBend #UpLeg #UpperLeg #Hip Thigh$ "
            "UpperLeg$ Hip$ #femur",
        ),
        (
            "knee",
            "@Leg @LowerLeg @Knee @Shin @Calf #Shin #Calf #Knee #LowerLeg #Leg Calf$ Shin$ "
            "LowerLeg$ Knee$ #tibia",
        ),
        ("ankle", "@Ankle #Ankle Ankle$ @Foot #Foot Foot$"),
    )
}

#: BVH joint names tried in order for each canonical joint (cgspeed CMU, Mixamo, Xsens MVN,
#: SMPL, Daz, 3ds Max Biped, Unreal / Blender side suffixes, Acclaim bone names).  Names
#: match ignoring case, separators and a namespace or rig prefix (``mixamorig:LeftUpLeg``,
#: ``mixamorig_LeftUpLeg``, ``Bip01 L Thigh``, ``Character1_LeftUpLeg``): see
#: ``gaitfit.io._mocap``.  The BVH joint position is the joint centre at the start of the
#: bone; ``head`` is the midpoint of the Head joint and its end site (the head centre).
BVH_NAMES: dict[str, tuple[str, ...]] = {
    "head": ("Head", "head"),
    **{
        f"{s}_{joint}": tuple(
            n.replace("@", side).replace("#", s).replace("$", f"_{s}") for n in names
        )
        for s, side in (("r", "Right"), ("l", "Left"))
        for joint, names in _BVH_BONES.items()
    },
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


def hip_markers_from_centres(r_hip, l_hip, *, forward) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`hip_joint_centres` (for synthesizing marker data): ASIS and sacrum
    positions ``(lasis, rasis, sacrum)`` that give back the hip centres ``r_hip``,
    ``l_hip`` ``(frames, 3)`` exactly.

    The pelvis frame has its lateral axis L along ``l_hip -> r_hip``, anterior A
    ``forward`` (``(3,)`` or ``(frames, 3)``, made orthogonal to L) and superior
    ``U = L x A``.  Bell's regression puts the hips ``0.72 PW`` apart, so ``PW = |RH - LH| /
    0.72``; the ASIS sit at ``O +/- PW/2 L`` with ``O = mid-hip + PW (0.19 A + 0.30 U)``
    and the sacrum (the PSIS midpoint) ``PW`` behind ``O``.
    """
    r, l = np.asarray(r_hip, float), np.asarray(l_hip, float)
    lat = r - l
    pw = np.linalg.norm(lat, axis=-1, keepdims=True) / 0.72
    lat = lat / np.linalg.norm(lat, axis=-1, keepdims=True)
    f = np.broadcast_to(np.asarray(forward, float), r.shape)
    f = f - np.sum(f * lat, -1, keepdims=True) * lat
    f = f / np.linalg.norm(f, axis=-1, keepdims=True)
    u = np.cross(lat, f)
    o = 0.5 * (r + l) + pw * (0.19 * f + 0.30 * u)
    return o - 0.5 * pw * lat, o + 0.5 * pw * lat, o - pw * f


def rigid_frames(markers) -> tuple[np.ndarray, np.ndarray]:
    """Pose of a rigid marker cluster ``(frames, k >= 3, 3)`` in every frame.

    Returns ``(R, o)``: rotations ``(frames, 3, 3)`` and origins ``(frames, 3)`` (the
    cluster centroid) such that ``x_world = R @ x_local + o``, the local frame being the
    cluster's centred shape in its first complete frame; each frame is the least-squares
    rigid fit of that shape (Kabsch 1976, Acta Cryst. A32:922).  Frames with a marker
    missing give NaN.
    """
    m = np.asarray(markers, float)
    ok = np.all(np.isfinite(m), axis=(1, 2))
    R = np.full((m.shape[0], 3, 3), np.nan)
    o = np.full((m.shape[0], 3), np.nan)
    if not ok.any():
        return R, o
    c = m[ok].mean(axis=1)
    x = m[ok] - c[:, None]
    ref = x[0]
    H = np.einsum("ki,fkj->fij", ref, x)  # sum_k ref_k x_k^T
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.einsum("fij,fjk->fik", U, Vt)))
    D = np.zeros((len(d), 3, 3))
    D[:, 0, 0] = D[:, 1, 1] = 1.0
    D[:, 2, 2] = d
    R[ok] = np.einsum("fji,fjk,fkl->fil", Vt, D, np.swapaxes(U, 1, 2))
    o[ok] = c
    return R, o


def functional_joint_centre(
    prox, dist, *, reference=None, hinge_cond: float = 0.05
) -> tuple[np.ndarray, float]:
    """Centre of the joint between two rigid marker clusters ``(frames, k >= 3, 3)``.

    SCoRE (Ehrig, Taylor, Duda & Heller 2006, J. Biomech. 39:2798-2809): the point fixed
    in both segments, ``R_p c_p + o_p = R_d c_d + o_d`` for all frames, solved by least
    squares for the local positions ``c_p, c_d``.  For a joint close to a hinge (knee,
    ankle in gait) the point along the hinge axis is poorly determined (the smallest
    singular value below ``hinge_cond`` times the next one); it is then fixed by a
    documented anatomical assumption: the joint centre lies in the plane through
    ``reference`` ``(frames, 3)`` (the proximal joint centre: the hip for the knee, the
    knee for the ankle) perpendicular to the hinge axis, i.e. the segment's mechanical
    axis is perpendicular to its flexion axis.  Without ``reference`` the point of the
    axis nearest to both cluster centroids is taken.

    Returns ``(centre (frames, 3), rms)``: the world position (mean of the two segments'
    estimates, NaN where a cluster is incomplete) and the RMS disagreement of the two
    estimates (data units), a check of the joint model.
    """
    Rp, op = rigid_frames(prox)
    Rd, od = rigid_frames(dist)
    ok = np.all(np.isfinite(Rp), (1, 2)) & np.all(np.isfinite(Rd), (1, 2))
    out = np.full(op.shape, np.nan)
    if ok.sum() < 10:
        return out, float("nan")
    A = np.concatenate([Rp[ok], -Rd[ok]], axis=2).reshape(-1, 6)
    b = (od[ok] - op[ok]).reshape(-1)
    U, sv, Vt = np.linalg.svd(A, full_matrices=False)
    coef = U.T @ b
    x = Vt[:5].T @ (coef[:5] / sv[:5])  # minimum-norm solution in the 5 strong directions
    if sv[5] >= hinge_cond * sv[4]:
        x = x + Vt[5] * coef[5] / sv[5]
    else:
        v = Vt[5]
        axis_local = v[:3] / np.linalg.norm(v[:3])
        if reference is not None:
            ref = np.asarray(reference, float)[ok]
            good = np.all(np.isfinite(ref), -1)
            if good.any():
                # reference in the proximal frame (rigid there, ideally): its mean
                loc = np.einsum("fji,fj->fi", Rp[ok][good], ref[good] - op[ok][good]).mean(0)
                lam = ((loc - x[:3]) @ axis_local) / (v[:3] @ axis_local)
                x = x + lam * v
    cp, cd = x[:3], x[3:]
    wp = np.einsum("fij,j->fi", Rp[ok], cp) + op[ok]
    wd = np.einsum("fij,j->fi", Rd[ok], cd) + od[ok]
    out[ok] = 0.5 * (wp + wd)
    return out, float(np.sqrt(np.mean(np.sum((wp - wd) ** 2, -1))))


def load_mapping(mapping) -> dict[str, tuple[str, ...]]:
    """Validate a user mapping -> ``{joint: (label, ...)}``.

    ``mapping`` is a dict or the path of a JSON file (the command line's ``--map
    FILE.json``) holding one JSON object: keys are canonical joints (:data:`JOINTS`),
    values a marker label or a non-empty list of labels whose mean is the joint, e.g.
    ``{"head": ["LFHD", "RFHD"], "r_shoulder": "RSHO", "r_hip": ["RASI", "RPSI"]}``.
    Labels match as in :func:`map_markers` (exactly, else without a subject prefix and
    case-insensitively).  Joints left out are missing.  Anything else raises
    :class:`GaitfitError` saying what to fix.
    """
    where = "mapping"
    if isinstance(mapping, (str, Path)):
        path = Path(mapping)
        where = f"{path}"
        try:
            raw = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise GaitfitError(f"{path}: mapping file not found") from None
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise GaitfitError(
                f"{path}: mapping file is not valid JSON ({type(e).__name__}); write one "
                'object like {"r_shoulder": "RSHO", "r_hip": ["RASI", "RPSI"]}'
            ) from None
    else:
        raw = mapping
    if not isinstance(raw, Mapping) or not raw:
        raise GaitfitError(
            f"{where}: a mapping must be a non-empty JSON object "
            '{"<joint>": "<marker>" | ["<m1>", ...]}, got '
            f"{type(raw).__name__ if raw else 'an empty one'}"
        )
    out: dict[str, tuple[str, ...]] = {}
    for key, val in raw.items():
        if key not in JOINTS:
            raise GaitfitError(
                f"{where}: mapping key {key!r} is not a canonical joint; use one of "
                f"{', '.join(JOINTS)}"
            )
        if isinstance(val, str):
            val = (val,)
        if (
            isinstance(val, (bytes, Mapping))
            or not isinstance(val, Sequence)
            or not val
            or not all(isinstance(v, str) and v.strip() for v in val)
        ):
            raise GaitfitError(
                f"{where}: mapping for {key!r} must be a marker name or a non-empty list of "
                f"names, got {json.dumps(val, default=str)[:60]}"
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
                "file holds several subjects; pass --map FILE.json with full labels like "
                "'Subj:LSHO'"
            )
        return hits[0] if hits else None


def _mean_of(data: np.ndarray, idx: Sequence[int]) -> np.ndarray:
    return np.mean(data[:, list(idx)], axis=1)  # NaN if any is missing


def _sep_free(label: str) -> str:
    """OpenSim-style name key: subject prefix dropped, lower case, no separators."""
    return re.sub(r"[^a-z0-9]", "", label.rsplit(":", 1)[-1].lower())


class _SepFree:
    """Label lookup ignoring case, separators and a subject prefix (OpenSim sets)."""

    def __init__(self, labels: Sequence[str]):
        self.idx: dict[str, list[int]] = {}
        for i, lab in enumerate(labels):
            self.idx.setdefault(_sep_free(lab), []).append(i)
        self.labels = list(labels)

    def find(self, name: str) -> int | None:
        hits = self.idx.get(_sep_free(name), [])
        if len(hits) > 1:
            raise GaitfitError(
                f"marker {name!r} matches {', '.join(self.labels[i] for i in hits)}: "
                "ambiguous labels; pass --map FILE.json naming the markers exactly"
            )
        return hits[0] if hits else None

    def group(self, names: Sequence[str]) -> tuple[int, ...] | None:
        idx = [self.find(n) for n in names]
        return None if any(i is None for i in idx) else tuple(idx)


def _opensim(labels, data, out) -> tuple[dict, list[str]]:
    """Fill ``out`` from an OpenSim-style marker set -> ``(used, virtual-joint notes)``."""
    look = _SepFree(labels)
    used: dict[str, tuple[str, ...]] = {}
    notes: list[str] = []

    def put(joint, value, src):
        out[:, JOINTS.index(joint)] = value
        used[joint] = tuple(src)

    for joint, groups in OPENSIM_MARKERS.items():
        for g in groups:
            idx = look.group(g)
            if idx is not None:
                put(joint, _mean_of(data, idx), (labels[i] for i in idx))
                break
    pelvis = look.group(OPENSIM_PELVIS)
    if pelvis is None:  # two PSIS instead of the sacrum
        pelvis = look.group(("L.ASIS", "R.ASIS", "L.PSIS", "R.PSIS"))
    if pelvis is not None:
        la, ra, *back = (data[:, i] for i in pelvis)
        lp, rp = (back[0], back[0]) if len(back) == 1 else back
        r, l = hip_joint_centres(la, ra, lp, rp)
        src = [labels[i] for i in pelvis]
        put("r_hip", r, src)
        put("l_hip", l, src)
        notes.append(f"r_hip, l_hip (Bell, Pedersen & Brand 1990 regression from {', '.join(src)})")
    for S, side in (("R", "r"), ("L", "l")):
        segs = {k: look.group(OPENSIM_SEGMENTS[f"{S}.{k}"]) for k in ("Thigh", "Shank", "Foot")}
        for joint, prox, dist, ref in (
            ("knee", "Thigh", "Shank", "hip"),
            ("ankle", "Shank", "Foot", "knee"),
        ):
            name = f"{side}_{joint}"
            if name in used or segs[prox] is None or segs[dist] is None:
                continue
            refpos = out[:, JOINTS.index(f"{side}_{ref}")]
            c, rms = functional_joint_centre(
                data[:, list(segs[prox])], data[:, list(segs[dist])], reference=refpos
            )
            if not np.any(np.isfinite(c)):
                continue
            put(name, c, (labels[i] for i in segs[prox] + segs[dist]))
            notes.append(
                f"{name} (functional joint centre, SCoRE, of the {S}.{prox} and {S}.{dist} "
                f"marker clusters; rms {rms:.3g})"
            )
        for joint in ("knee", "ankle"):  # last resort: one lateral marker, as CMU's RKNE
            name = f"{side}_{joint}"
            for m in OPENSIM_LATERAL[name]:
                i = look.find(m) if name not in used else None
                if i is not None:
                    put(name, data[:, i], (labels[i],))
                    notes.append(
                        f"{name} (the lateral marker {labels[i]} itself, about half a joint "
                        "width lateral of the centre)"
                    )
    return used, notes


def map_markers(
    labels: Sequence[str], data: np.ndarray, mapping=None
) -> tuple[np.ndarray, dict[str, tuple[str, ...]], str]:
    """Map markers ``data`` (frames, markers, 3) to ``(frames, 13, 3)`` canonical joints.

    Returns ``(positions, used, how)``: ``used`` maps each found joint to its source labels
    and ``how`` is ``"user"``, ``"canonical"``, ``"cmu"`` or ``"opensim"`` (whichever
    built-in set explains the most joints).  OpenSim sets get one :class:`GaitfitWarning`
    naming the virtual joint centres.  Raises :class:`GaitfitError` when no joint can be
    mapped (the message says to pass ``--map FILE.json``, :data:`MAPPING_HELP`).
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
    os_out = np.full_like(out, np.nan)
    os_used, os_notes = _opensim(labels, data, os_out)
    if not canon and n_cmu == 0 and not os_used:
        raise GaitfitError(
            "no marker matches the canonical joints, the CMU/Plug-in Gait or the OpenSim "
            f"marker set (labels: {', '.join(list(labels)[:10])}"
            f"{' ...' if len(labels) > 10 else ''}); {MAPPING_HELP}"
        )
    if len(os_used) > max(len(canon), n_cmu):
        if os_notes:
            warnings.warn(
                "OpenSim marker set: virtual joint centres " + "; ".join(os_notes),
                GaitfitWarning,
                stacklevel=2,
            )
        return os_out, os_used, "opensim"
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
        used["r_hip"] = used["l_hip"] = tuple(dict.fromkeys(labels[i] for i in pelvis))
    return out, used, "cmu"
