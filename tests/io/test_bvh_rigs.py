"""BVH rigs other than CMU's cgspeed conversion: joint names, spaces in names, units.

One small T-pose skeleton (zero rotations, so every joint sits at the sum of its OFFSETs:
the reference the mapping is checked against) written with the bone names of Mixamo,
Xsens MVN, SMPL, Daz, 3ds Max Biped, Unreal and Blender; each rig must give the same 13
joint centres, and a clavicle or a toe must never stand in for a shoulder or an ankle.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit.core.trajectory import JOINTS
from gaitfit.io import read_mocap

# (generic name, parent, offset in cm); the root is "pelvis".  Clavicle, toe and hand
# bones are there to be confused with the shoulder, the ankle and the wrist.
_BONES = [
    ("spine", "pelvis", (0, 10, 0)),
    ("neck", "spine", (0, 40, 0)),
    ("head", "neck", (0, 10, 0)),
    *(
        b
        for s, x in (("L", 1), ("R", -1))
        for b in (
            (f"{s}clav", "spine", (x * 3, 35, 0)),
            (f"{s}shoulder", f"{s}clav", (x * 15, 0, 0)),
            (f"{s}elbow", f"{s}shoulder", (x * 28, 0, 0)),
            (f"{s}wrist", f"{s}elbow", (x * 25, 0, 0)),
            (f"{s}hand", f"{s}wrist", (x * 8, 0, 0)),
            (f"{s}hip", "pelvis", (x * 9, -5, 0)),
            (f"{s}knee", f"{s}hip", (0, -42, 0)),
            (f"{s}ankle", f"{s}knee", (0, -40, 0)),
            (f"{s}toe", f"{s}ankle", (0, -6, 12)),
        )
    ),
]
_CANON = {
    "head": "head",
    **{f"{s.lower()}_{j}": f"{s}{j}" for s in "LR" for j in ("shoulder", "elbow", "wrist")},
    **{f"{s.lower()}_{j}": f"{s}{j}" for s in "LR" for j in ("hip", "knee", "ankle")},
}


def _side(spec: str):
    """``"pelvis=Hips, hip={S}UpLeg, ..."`` -> generic bone -> rig name; ``{S}`` is
    Left/Right, ``{s}`` l/r, ``{U}`` L/R."""
    fmt = dict(kv.split("=") for kv in spec.split(", "))

    def name(generic: str) -> str:
        if generic in fmt:
            return fmt[generic]
        s, bone = generic[0], generic[1:]
        return fmt[bone].format(S="Left" if s == "L" else "Right", s=s.lower(), U=s)

    return name


RIGS = {
    "mixamo": (
        "pelvis=mixamorig:Hips, spine=mixamorig:Spine, neck=mixamorig:Neck, "
        "head=mixamorig:Head, clav=mixamorig:{S}Shoulder, shoulder=mixamorig:{S}Arm, "
        "elbow=mixamorig:{S}ForeArm, wrist=mixamorig:{S}Hand, "
        "hand=mixamorig:{S}HandIndex1, hip=mixamorig:{S}UpLeg, knee=mixamorig:{S}Leg, "
        "ankle=mixamorig:{S}Foot, toe=mixamorig:{S}ToeBase"
    ),
    "mixamo_underscore": (
        "pelvis=mixamorig_Hips, spine=mixamorig_Spine, neck=mixamorig_Neck, "
        "head=mixamorig_Head, clav=mixamorig_{S}Shoulder, shoulder=mixamorig_{S}Arm, "
        "elbow=mixamorig_{S}ForeArm, wrist=mixamorig_{S}Hand, "
        "hand=mixamorig_{S}HandIndex1, hip=mixamorig_{S}UpLeg, knee=mixamorig_{S}Leg, "
        "ankle=mixamorig_{S}Foot, toe=mixamorig_{S}ToeBase"
    ),
    "xsens": (
        "pelvis=Hips, spine=Chest, neck=Neck, head=Head, clav={S}Shoulder, "
        "shoulder={S}UpperArm, elbow={S}ForeArm, wrist={S}Hand, hand={S}HandTip, "
        "hip={S}UpperLeg, knee={S}LowerLeg, ankle={S}Foot, toe={S}Toe"
    ),
    "smpl": (
        "pelvis=pelvis, spine=spine3, neck=neck, head=head, clav={S}_collar, "
        "shoulder={S}_shoulder, elbow={S}_elbow, wrist={S}_wrist, hand={S}_hand, "
        "hip={S}_hip, knee={S}_knee, ankle={S}_ankle, toe={S}_foot"
    ),
    "daz": (
        "pelvis=hip, spine=chest, neck=neck, head=head, clav={s}Collar, shoulder={s}Shldr, "
        "elbow={s}ForeArm, wrist={s}Hand, hand={s}Index1, hip={s}Thigh, knee={s}Shin, "
        "ankle={s}Foot, toe={s}Toe"
    ),
    "biped": (
        "pelvis=Bip01 Pelvis, spine=Bip01 Spine, neck=Bip01 Neck, head=Bip01 Head, "
        "clav=Bip01 {U} Clavicle, shoulder=Bip01 {U} UpperArm, elbow=Bip01 {U} Forearm, "
        "wrist=Bip01 {U} Hand, hand=Bip01 {U} Finger0, hip=Bip01 {U} Thigh, "
        "knee=Bip01 {U} Calf, ankle=Bip01 {U} Foot, toe=Bip01 {U} Toe0"
    ),
    "unreal": (
        "pelvis=pelvis, spine=spine_03, neck=neck_01, head=head, clav=clavicle_{s}, "
        "shoulder=upperarm_{s}, elbow=lowerarm_{s}, wrist=hand_{s}, hand=index_01_{s}, "
        "hip=thigh_{s}, knee=calf_{s}, ankle=foot_{s}, toe=ball_{s}"
    ),
    "blender": (
        "pelvis=hips, spine=spine, neck=neck, head=head, clav=shoulder.{U}, "
        "shoulder=upper_arm.{U}, elbow=forearm.{U}, wrist=hand.{U}, hand=palm.{U}, "
        "hip=thigh.{U}, knee=shin.{U}, ankle=foot.{U}, toe=toe.{U}"
    ),
    "l_thigh": (
        "pelvis=root, spine=torso, neck=neck, head=head, clav={s}_clavicle, "
        "shoulder={s}_upperarm, elbow={s}_forearm, wrist={s}_hand, hand={s}_finger, "
        "hip={s}_thigh, knee={s}_calf, ankle={s}_foot, toe={s}_toe"
    ),
}


def _bvh_text(name, scale: float = 1.0, crlf: bool = False, bones=_BONES) -> str:
    kids: dict[str, list] = {}
    for b, p, off in bones:
        kids.setdefault(p, []).append((b, off))
    out = ["HIERARCHY"]

    def joint(b, off, depth):
        t = "  " * depth
        kind = "ROOT" if depth == 0 else "JOINT"
        out.append(f"{t}{kind} {name(b)}")
        out.append(t + "{")
        out.append(t + "  OFFSET " + " ".join(f"{scale * v:g}" for v in off))
        chans = "6 Xposition Yposition Zposition" if depth == 0 else "3"
        out.append(f"{t}  CHANNELS {chans} Zrotation Xrotation Yrotation")
        for k, o in kids.get(b, []):
            joint(k, o, depth + 1)
        if b not in kids:
            out.extend(
                [t + "  End Site", t + "  {", t + f"    OFFSET 0 {scale * 10:g} 0", t + "  }"]
            )
        out.append(t + "}")

    joint("pelvis", (0, 0, 0), 0)
    n_ch = 6 + 3 * len(bones)
    frame = " ".join(["0"] * n_ch)
    out += ["MOTION", "Frames: 3", "Frame Time: 0.0333333"] + [frame] * 3
    return ("\r\n" if crlf else "\n").join(out) + "\n"


def _truth(scale: float = 1.0) -> dict[str, np.ndarray]:
    at = {"pelvis": np.zeros(3)}
    for b, p, off in _BONES:
        at[b] = at[p] + scale * np.asarray(off, float)
    return at


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_rig_names_map_to_the_same_joints(tmp_path, rig):
    p = tmp_path / f"{rig}.bvh"
    p.write_text(_bvh_text(_side(RIGS[rig])), newline="")
    tr, info = read_mocap(p)
    at = _truth()
    for k, joint in enumerate(JOINTS):
        expect = at[_CANON[joint]]
        if joint == "head":  # midpoint of the Head joint and its end site (10 cm up)
            expect = expect + [0, 5, 0]
        np.testing.assert_allclose(
            tr.positions[:, k],
            np.tile(expect, (3, 1)),
            atol=1e-9,
            err_msg=f"{rig} {joint} from {info.sources.get(joint)}",
        )
    assert tr.units == "cm"  # from the figure's height (1.0-2.2 m): 152 cm head-ankle


def test_biped_names_with_spaces_are_one_token(tmp_path):
    p = tmp_path / "biped.bvh"
    p.write_text(_bvh_text(_side(RIGS["biped"]), crlf=True), newline="")
    _, info = read_mocap(p)
    assert info.sources["l_hip"] == ("Bip01_L_Thigh",)
    assert info.sources["r_ankle"] == ("Bip01_R_Foot",)


@pytest.mark.parametrize(("scale", "units"), [(1.0, "cm"), (10.0, "mm"), (1 / 2.54, "in")])
def test_cgspeed_names_in_other_units_are_not_converted(tmp_path, scale, units):
    """``LeftHip``/``LowerBack`` names (also cgspeed's) in a cm, mm or inch file: the file's
    units are kept, not multiplied by the CMU factor; a figure ~30 units tall is CMU."""
    names = _side(
        "pelvis=Hips, spine=LowerBack, neck=Neck, head=Head, clav={S}Collar, "
        "shoulder={S}Shoulder, elbow={S}Elbow, wrist={S}Wrist, hand={S}Fingers, "
        "hip={S}Hip, knee={S}Knee, ankle={S}Ankle, toe={S}Toe"
    )
    p = tmp_path / "x.bvh"
    p.write_text(_bvh_text(names, scale=scale))
    tr = read_mocap(p)[0]
    assert tr.units == units
    # OFFSETs are written with 6 significant digits
    np.testing.assert_allclose(tr.joint("l_knee")[0], _truth(scale)["Lknee"], rtol=1e-5)
    p.write_text(_bvh_text(names, scale=0.18))  # 152 cm head-ankle: 27 CMU units (1.54 m)
    tr = read_mocap(p)[0]
    assert tr.units == "m"
    np.testing.assert_allclose(
        tr.joint("l_knee")[0], _truth(0.18)["Lknee"] * 0.0254 / 0.45, rtol=1e-5
    )


def test_mixamo_head_top_leaf_gives_the_head_centre(tmp_path):
    """Mixamo ends the head with a HeadTop_End joint (no End Site on Head): the head is
    the midpoint of the two, as with an end site."""
    bones = [*_BONES, ("headtop", "head", (0, 10, 0))]
    spec = RIGS["mixamo"] + ", headtop=mixamorig:HeadTop_End"
    p = tmp_path / "m.bvh"
    p.write_text(_bvh_text(_side(spec), bones=bones))
    tr, info = read_mocap(p)
    np.testing.assert_allclose(tr.joint("head")[0], _truth()["head"] + [0, 5, 0], atol=1e-9)
    assert info.sources["head"] == ("mixamorig:Head", "mixamorig:HeadTop_End")
