"""Mocap readers/writers (issue 5) against the real recordings in shared/data/external.

Real-data facts come from the data README (frame counts, rates, units) and from anatomy
(segment lengths constant over a recording, head above ankles, hip joint centres a pelvis
width apart).  Outside references: ezc3d's own marker values, the ASF bone lengths and the
BVH OFFSETs.  Tolerances are stated at each assertion.
"""

from __future__ import annotations

import json
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from gaitfit.core.trajectory import JOINTS, Trajectory
from gaitfit.errors import GaitfitError
from gaitfit.io import (
    CMU_UNIT_M,
    READERS,
    WRITERS,
    detect_up_axis,
    hip_joint_centres,
    read_amc,
    read_bvh,
    read_c3d,
    read_kinect,
    read_mocap,
    read_trajectory,
    read_trc,
    write_c3d,
    write_trajectory,
    write_trc,
)

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
CMU = DATA / "cmu-mocap"
KIN = DATA / "kinectgait"
needs_data = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"real mocap data directory {DATA} is not checked out"
)


def seg(tr: Trajectory, a: str, b: str) -> np.ndarray:
    return np.linalg.norm(tr.joint(a) - tr.joint(b), axis=-1)


def assert_constant(length: np.ndarray, rel: float) -> None:
    """Max deviation from the median, relative to the median, below ``rel``."""
    med = np.median(length)
    assert np.max(np.abs(length - med)) / med < rel, (length.min(), med, length.max())


def head_height(tr: Trajectory, up: int) -> np.ndarray:
    ank = 0.5 * (tr.joint("r_ankle")[:, up] + tr.joint("l_ankle")[:, up])
    return tr.joint("head")[:, up] - ank


def right_side_ok(tr: Trajectory, up: int, joint: str) -> float:
    """Fraction of moving frames where r_<joint> lies to the walker's right of l_<joint>."""
    u = np.eye(3)[up]
    hip = 0.5 * (tr.joint("r_hip") + tr.joint("l_hip"))
    v = np.gradient(hip, axis=0)
    v[:, up] = 0
    right = np.cross(v, u)
    d = tr.joint("r_" + joint) - tr.joint("l_" + joint)
    return float(np.mean(np.sum(d * right, axis=1) > 0))


# ------------------------------------------------------------------ C3D, CMU 41 markers


@needs_data
def test_c3d_02_01_real_facts():
    tr, info = read_mocap(CMU / "02_01.c3d")
    assert tr.joints == JOINTS and tr.coords == "world"
    assert tr.n_frames == 343 and tr.fps == 120.0 and tr.units == "mm"
    assert np.all(tr.valid)  # README: no gaps
    assert info.up_axis == 2 and info.up_source == "file"  # POINT:Y_SCREEN = +Z
    assert detect_up_axis(tr) == 2
    np.testing.assert_allclose(np.diff(tr.times), 1 / 120, rtol=1e-12)
    # shoulders are the raw LSHO/RSHO markers (reference: ezc3d directly)
    c = ezc3d.c3d(str(CMU / "02_01.c3d"))
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    rsho = c["data"]["points"][:3, labels.index("TakeoMonday:RSHO")].T
    np.testing.assert_allclose(tr.joint("r_shoulder"), rsho, rtol=0, atol=1e-9)
    lwr = c["data"]["points"][
        :3, [labels.index("TakeoMonday:LWRA"), labels.index("TakeoMonday:LWRB")]
    ]
    np.testing.assert_allclose(tr.joint("l_wrist"), lwr.mean(axis=1).T, atol=1e-9)
    sw = seg(tr, "r_shoulder", "l_shoulder")
    assert 300 < np.median(sw) < 420  # mm, README: 356
    hw = seg(tr, "r_hip", "l_hip")
    assert 150 < hw.min() and hw.max() < 280  # hip joint centres, mm
    assert np.all(head_height(tr, 2) > 1200)  # upright in every frame (mm)
    for a, b in [("r_hip", "r_knee"), ("l_hip", "l_knee"), ("r_knee", "r_ankle")]:
        assert_constant(seg(tr, a, b), 0.04)  # marker-based: within 4 % of the median
        assert np.std(seg(tr, a, b)) / np.median(seg(tr, a, b)) < 0.015
    hip = 0.5 * (tr.joint("r_hip") + tr.joint("l_hip"))
    travel = np.linalg.norm((hip[-1] - hip[0])[:2])
    assert 3.2e3 < travel < 3.5e3  # README: pelvis travels 3.37 m
    for j in ("hip", "shoulder", "knee", "ankle", "elbow", "wrist"):
        assert right_side_ok(tr, 2, j) == 1.0, j
    assert tr.times[0] == pytest.approx(49 / 120)  # first frame 50 (1-based) of the trial


def test_hip_joint_centre_regression_synthetic():
    """Bell/Davis coefficients in a rotated, translated pelvis frame."""
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a, l = q[:, 0], q[:, 1]  # anterior, lateral (to the right)
    u = np.cross(l, a)  # superior: (anterior, left, superior) is right-handed
    o = np.array([100.0, -50.0, 900.0])
    pw = 240.0
    rasi, lasi = o + 0.5 * pw * l, o - 0.5 * pw * l
    rpsi = o - 150 * a + 40 * l  # PSIS in the pelvis plane (it defines that plane)
    lpsi = o - 150 * a - 40 * l
    r, lh = hip_joint_centres(lasi[None], rasi[None], lpsi[None], rpsi[None])
    np.testing.assert_allclose(r[0], o + pw * (-0.19 * a - 0.30 * u + 0.36 * l), atol=1e-9)
    np.testing.assert_allclose(lh[0], o + pw * (-0.19 * a - 0.30 * u - 0.36 * l), atol=1e-9)
    nan = np.full((1, 3), np.nan)
    assert np.all(np.isnan(hip_joint_centres(lasi[None], rasi[None], nan, rpsi[None])[0]))


@needs_data
def test_c3d_user_mapping_dict_and_json(tmp_path):
    mp = {"r_shoulder": "RSHO", "r_hip": ["TakeoMonday:RFWT", "RBWT"]}
    path = tmp_path / "map.json"
    path.write_text(json.dumps(mp))
    tr = read_c3d(CMU / "02_01.c3d", mapping=path)
    ref = read_c3d(CMU / "02_01.c3d")
    np.testing.assert_array_equal(tr.joint("r_shoulder"), ref.joint("r_shoulder"))
    c = ezc3d.c3d(str(CMU / "02_01.c3d"))
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    idx = [labels.index("TakeoMonday:RFWT"), labels.index("TakeoMonday:RBWT")]
    np.testing.assert_allclose(tr.joint("r_hip"), c["data"]["points"][:3, idx].mean(1).T)
    assert np.all(np.isnan(tr.joint("head")))  # not in the mapping -> missing
    same = read_c3d(CMU / "02_01.c3d", mapping=mp)
    np.testing.assert_array_equal(same.positions, tr.positions)
    for bad in ({"neck": "C7"}, {"head": "NOPE"}, {"head": []}, {}, [1, 2]):
        with pytest.raises(GaitfitError):
            read_c3d(CMU / "02_01.c3d", mapping=bad)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(GaitfitError, match="JSON"):
        read_c3d(CMU / "02_01.c3d", mapping=tmp_path / "bad.json")


@needs_data
def test_trc_of_raw_markers_maps_like_c3d(tmp_path):
    """The 41 raw markers written as TRC (marker names as joints) map to the same joints."""
    c = ezc3d.c3d(str(CMU / "02_01.c3d"))
    labels = tuple(c["parameters"]["POINT"]["LABELS"]["value"])
    xyz = np.transpose(c["data"]["points"][:3], (2, 1, 0))
    raw = Trajectory.from_array(xyz, fps=120.0, joints=labels, units="mm")
    write_trc(tmp_path / "raw.trc", raw)
    from_trc = read_trc(tmp_path / "raw.trc")
    from_c3d = read_c3d(CMU / "02_01.c3d")
    assert from_trc.units == "mm" and from_trc.n_frames == 343
    scale = np.max(np.abs(from_c3d.positions))
    assert np.max(np.abs(from_trc.positions - from_c3d.positions)) / scale < 1e-9
    tr2 = read_trc(tmp_path / "raw.trc", mapping={"head": ["LFHD", "RFHD"]}, units="cm")
    assert tr2.units == "cm" and np.all(np.isnan(tr2.joint("r_hip")))


# ------------------------------------------------------------------ writers, round trip


def _synthetic(dim=3, units="mm", scale=1000.0, seed=1, n=200, fps=100.0, t0=0.37):
    rng = np.random.default_rng(seed)
    pos = scale * (0.5 + rng.random((n, 13, dim)))
    pos[rng.random((n, 13)) < 0.1] = np.nan  # 10 % gaps
    pos[20:40, 3] = np.nan  # a long gap
    times = (round(t0 * fps) + np.arange(n)) / fps
    return Trajectory.from_array(pos, fps=fps, times=times, units=units)


@pytest.mark.parametrize("suffix", [".c3d", ".trc"])
@pytest.mark.parametrize("units,scale", [("mm", 1500.0), ("m", 1.5), ("px", 640.0)])
def test_round_trip_relative_1e6(tmp_path, suffix, units, scale):
    tr = _synthetic(units=units, scale=scale)
    out = tmp_path / f"walk{suffix}"
    write_trajectory(out, tr)
    back = read_trajectory(out)
    assert back.joints == JOINTS and back.units == units and back.fps == tr.fps
    np.testing.assert_array_equal(np.isnan(back.positions), np.isnan(tr.positions))
    ok = np.isfinite(tr.positions)
    mag = np.max(np.abs(tr.positions[ok]))
    err = np.max(np.abs(back.positions[ok] - tr.positions[ok])) / mag
    assert err < 1e-6, err  # C3D float32: ~6e-8; TRC %.10g: ~1e-10
    np.testing.assert_allclose(back.times, tr.times, rtol=1e-6, atol=1e-9)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp left


@needs_data
@pytest.mark.parametrize("suffix", [".c3d", ".trc"])
def test_round_trip_real(tmp_path, suffix):
    tr = read_c3d(CMU / "02_01.c3d")
    write_trajectory(tmp_path / f"x{suffix}", tr)
    back = read_trajectory(tmp_path / f"x{suffix}")
    assert np.max(np.abs(back.positions - tr.positions)) / np.max(np.abs(tr.positions)) < 1e-6
    np.testing.assert_allclose(back.times, tr.times, rtol=1e-6)


def test_writers_registered_and_2d_gets_z0(tmp_path):
    assert {".c3d", ".trc"} <= set(WRITERS)
    assert {".c3d", ".trc", ".bvh", ".amc", ".txt"} <= set(READERS)
    tr2 = _synthetic(dim=2, units="px", scale=500.0, n=30)
    for sfx in (".c3d", ".trc"):
        write_trajectory(tmp_path / f"a{sfx}", tr2)
        back = read_trajectory(tmp_path / f"a{sfx}")
        assert back.dim == 3
        ok = np.isfinite(tr2.positions[..., 0])
        np.testing.assert_allclose(back.positions[..., :2][ok], tr2.positions[ok], rtol=1e-6)
        assert np.all(back.positions[..., 2][ok] == 0)


def test_trc_layout_opensim(tmp_path):
    tr = _synthetic(n=5)
    write_trc(tmp_path / "w.trc", tr)
    lines = (tmp_path / "w.trc").read_text().split("\n")
    assert lines[0].split("\t")[:3] == ["PathFileType", "4", "(X/Y/Z)"]
    assert lines[1].split("\t")[:5] == [
        "DataRate",
        "CameraRate",
        "NumFrames",
        "NumMarkers",
        "Units",
    ]
    assert lines[2].split("\t")[:5] == ["100", "100", "5", "13", "mm"]
    assert lines[3].split("\t")[:6] == ["Frame#", "Time", "head", "", "", "r_shoulder"]
    assert lines[4].split("\t")[:5] == ["", "", "X1", "Y1", "Z1"]
    assert lines[5] == ""
    row = lines[6].split("\t")
    assert row[0] == "1" and len(row) == 2 + 39
    assert "" in [c for r in lines[6:11] for c in r.split("\t")]  # gaps = empty cells


def test_writers_atomic_on_failure(tmp_path, monkeypatch):
    tr = _synthetic(n=10)
    target = tmp_path / "keep.c3d"
    target.write_bytes(b"old")

    def boom(self, path):
        Path(path).write_bytes(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(ezc3d.c3d, "write", boom)
    with pytest.raises(GaitfitError):
        write_c3d(target, tr)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.c3d"]
    with pytest.raises(GaitfitError):
        write_trc(tmp_path / "n.trc", tr.slice(0, 0))
    bad = Trajectory.from_array(tr.positions, fps=100.0, joints=("a b",) + JOINTS[1:])
    with pytest.raises(GaitfitError, match="whitespace"):
        write_trc(tmp_path / "n.trc", bad)
    assert not (tmp_path / "n.trc").exists()


# ------------------------------------------------------------------ ASF/AMC


@needs_data
def test_amc_35_01_real_facts(tmp_path):
    tr, info = read_mocap(CMU / "35_01.amc")
    assert tr.n_frames == 358 and tr.fps == 120.0 and tr.units == "m"
    assert info.up_axis == 1 and info.up_source == "detected"  # Acclaim: Y up
    assert np.all(tr.valid)
    # bone lengths from the ASF (outside reference) x CMU factor, constant to rounding
    for (a, b), asf_len in {
        ("l_hip", "l_knee"): 7.41015,  # lfemur
        ("l_knee", "l_ankle"): 7.92551,  # ltibia
    }.items():
        length = seg(tr, a, b)
        np.testing.assert_allclose(length, asf_len * CMU_UNIT_M, rtol=1e-9)
    for a, b in [("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"), ("r_hip", "l_hip")]:
        assert_constant(seg(tr, a, b), 1e-9)
    assert 0.30 < np.median(seg(tr, "r_shoulder", "l_shoulder")) < 0.45
    assert 0.15 < np.median(seg(tr, "r_hip", "l_hip")) < 0.28
    assert np.all(head_height(tr, 1) > 1.3)  # upright, metres
    hip = 0.5 * (tr.joint("r_hip") + tr.joint("l_hip"))
    travel = np.linalg.norm((hip[-1] - hip[0])[[0, 2]])
    assert 3.7 < travel < 3.95  # README: ~3.83 m
    for j in ("hip", "shoulder", "knee", "elbow", "wrist"):
        assert right_side_ok(tr, 1, j) == 1.0, j
    # knees bend forward (FK rotation conventions): knee ahead of the hip-ankle chord
    v = np.gradient(hip, axis=0)
    v[:, 1] = 0
    h, k, a = tr.joint("r_hip"), tr.joint("r_knee"), tr.joint("r_ankle")
    ha = a - h
    foot = h + ha * (np.sum((k - h) * ha, 1) / np.sum(ha * ha, 1))[:, None]
    ahead = np.sum((k - foot) * v, 1)
    bent = np.linalg.norm(k - foot, axis=1) > 0.02
    assert bent.sum() > 300 and np.all(ahead[bent] > 0)
    # explicit asf=, and a missing skeleton is a clear error
    lonely = tmp_path / "35_01.amc"
    lonely.write_bytes((CMU / "35_01.amc").read_bytes())
    with pytest.raises(GaitfitError, match="asf="):
        read_amc(lonely)
    again = read_amc(lonely, asf=CMU / "35.asf", fps=60.0)
    np.testing.assert_array_equal(again.positions, tr.positions)
    assert again.fps == 60.0


# ------------------------------------------------------------------ BVH


@needs_data
def test_bvh_131_01_real_facts():
    tr, info = read_mocap(CMU / "131_01.bvh")
    assert tr.n_frames == 994 and tr.fps == 120.0 and tr.units == "m"
    assert info.up_axis == 1 and info.up_source == "detected"
    assert np.all(tr.valid)
    # femur = |LeftKnee OFFSET| in the file (outside reference), constant over frames
    femur = np.hypot(2.49329, 6.85026) * CMU_UNIT_M
    np.testing.assert_allclose(seg(tr, "l_hip", "l_knee"), femur, rtol=1e-6)
    for a, b in [("r_knee", "r_ankle"), ("r_shoulder", "r_elbow"), ("l_elbow", "l_wrist")]:
        assert_constant(seg(tr, a, b), 1e-6)
    assert 0.28 < np.median(seg(tr, "r_shoulder", "l_shoulder")) < 0.42
    hh = head_height(tr, 1)
    assert np.median(hh) > 1.0 and np.all(hh > 0.5)  # stylised moves include crouches
    raw = read_bvh(CMU / "131_01.bvh", units="in")  # label only, no conversion
    assert raw.units == "in"
    np.testing.assert_allclose(raw.positions * CMU_UNIT_M, tr.positions, rtol=1e-12)
    sc = read_bvh(CMU / "131_01.bvh", scale=0.01)
    assert sc.units == "m"
    np.testing.assert_allclose(sc.positions, raw.positions * 0.01, rtol=1e-12)


def test_bvh_minimal_fk(tmp_path):
    """Two-joint chain: Zrotation 90 turns the child offset (1, 0, 0) into (0, 1, 0)."""
    text = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LeftHip
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
10 20 30 90 0 0 0 0 0
0 0 0 0 0 0 0 0 90
"""
    from gaitfit.io import bvh_positions, parse_bvh

    p = tmp_path / "m.bvh"
    p.write_text(text)
    pos, ends = bvh_positions(parse_bvh(p))
    np.testing.assert_allclose(pos[0, 1], [10, 21, 30], atol=1e-12)
    np.testing.assert_allclose(ends[1][0], [12, 21, 30], atol=1e-12)  # Rz90 @ (0,-2,0)
    np.testing.assert_allclose(ends[1][1], [1, 0, -2], atol=1e-12)  # Rx90 @ (0,-2,0)
    tr = read_bvh(p)
    assert tr.fps == 25.0 and np.all(np.isnan(tr.joint("head")))


# ------------------------------------------------------------------ Kinect


@needs_data
@pytest.mark.parametrize(
    "person,frames",
    [("002", 576), ("006", 599), ("017", 601), ("009", 532), ("011", 647), ("019", 699)],
)
def test_kinect_frames(person, frames):
    tr = read_kinect(KIN / f"Person{person}_walk1.txt")
    assert tr.n_frames == frames and tr.fps == 30.0 and tr.units == "m"


@needs_data
def test_kinect_person002_values():
    tr, info = read_mocap(KIN / "Person002_walk1.txt")
    assert info.up_axis == 1
    first = (KIN / "Person002_walk1.txt").read_text().splitlines()
    np.testing.assert_array_equal(tr.positions[0, 0], [-0.08257847, 0.9073132, 2.001134])
    assert first[2].startswith("Shoulder-Right")
    np.testing.assert_array_equal(tr.joint("r_shoulder")[0], [0.09383078, 0.6025192, 2.095943])
    assert np.median(head_height(tr, 1)) > 1.3
    assert 0.05 < np.median(seg(tr, "r_hip", "l_hip")) < 0.2  # README: Kinect hips 7-13 cm


# ------------------------------------------------------------------ up axis, overrides


def test_detect_up_axis_synthetic():
    rng = np.random.default_rng(3)
    pos = rng.normal(scale=0.05, size=(50, 13, 3))
    pos[:, 0, 0] += 1.6  # head high on x
    tr = Trajectory.from_array(pos)
    assert detect_up_axis(tr) == 0
    img = Trajectory.from_array(pos[..., [1, 0]] * -100, coords="image")  # y down
    assert detect_up_axis(img) == 1
    none = pos.copy()
    none[:, 0] = np.nan
    with pytest.raises(GaitfitError, match="up="):
        detect_up_axis(Trajectory.from_array(none))


@needs_data
def test_up_and_units_overrides():
    tr, info = read_mocap(CMU / "02_01.c3d", up="y", units="cm")
    assert info.up_axis == 1 and info.up_source == "user" and tr.units == "cm"
    with pytest.raises(GaitfitError, match="up="):
        read_mocap(CMU / "02_01.c3d", up="w")
    with pytest.raises(GaitfitError):
        read_bvh(CMU / "131_01.bvh", scale=-1)
    with pytest.raises(GaitfitError):
        read_kinect(KIN / "Person002_walk1.txt", fps=0)


# ------------------------------------------------------------------ bad input


def _copy(src: Path, dst: Path, data: bytes | None = None) -> Path:
    dst.write_bytes(src.read_bytes() if data is None else data)
    return dst


READ = {".c3d": read_c3d, ".trc": read_trc, ".bvh": read_bvh, ".amc": read_amc, ".txt": read_kinect}
REAL = {
    ".c3d": CMU / "02_01.c3d",
    ".bvh": CMU / "131_01.bvh",
    ".amc": CMU / "35_01.amc",
    ".txt": KIN / "Person002_walk1.txt",
}


@needs_data
@pytest.mark.parametrize("suffix", list(READ))
def test_bad_input_raises_gaitfit_error(tmp_path, suffix):
    if suffix == ".trc":
        write_trc(tmp_path / "real.trc", read_c3d(CMU / "02_01.c3d"))
        real = (tmp_path / "real.trc").read_bytes()
    else:
        real = REAL[suffix].read_bytes()
    if suffix == ".amc":
        _copy(CMU / "35.asf", tmp_path / "35.asf")
    reader = READ[suffix]
    other = CMU / ("131_01.bvh" if suffix != ".bvh" else "02_01.c3d")
    cases = {
        "empty": b"",
        "truncated_header": real[:100],
        "truncated_half": real[: len(real) // 2],
        "wrong_format": other.read_bytes(),
        "junk_text": b"hello;world\nthis is not mocap\n",
        "junk_binary": bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8)),
    }
    for name, data in cases.items():
        p = _copy(other, tmp_path / f"35_{name}{suffix}", data)
        with pytest.raises(GaitfitError):
            reader(p)
    with pytest.raises(GaitfitError, match="no such file"):
        reader(tmp_path / f"missing{suffix}")


@needs_data
def test_amc_with_corrupt_asf(tmp_path):
    asf = (CMU / "35.asf").read_text()
    _copy(CMU / "35_01.amc", tmp_path / "35_01.amc")
    for bad in (asf[: len(asf) // 2], asf.replace("length 0.45", "length 0"), "", "\x00\xff"):
        (tmp_path / "35.asf").write_text(bad, encoding="latin-1")
        with pytest.raises(GaitfitError):
            read_amc(tmp_path / "35_01.amc")
    with pytest.raises(GaitfitError, match="ASF"):
        read_amc(tmp_path / "35_01.amc", asf=CMU / "131_01.bvh")


def test_c3d_without_markers_we_know(tmp_path):
    tr = Trajectory.from_array(np.ones((5, 2, 3)), joints=("FOO", "BAR"), units="mm")
    write_c3d(tmp_path / "f.c3d", tr)
    with pytest.raises(GaitfitError, match="mapping="):
        read_c3d(tmp_path / "f.c3d")
    back = read_c3d(tmp_path / "f.c3d", mapping={"head": "FOO", "r_hip": ["FOO", "BAR"]})
    np.testing.assert_allclose(back.joint("head"), 1.0)


def test_leading_reference_pose_is_left_out():
    """CMU's cgspeed BVH files start with a T-pose frame (the wrists ~0.6 m from frame 1):
    it is dropped with a warning, in any format; a walk without one keeps every frame."""
    import warnings as _w

    from gaitfit.errors import GaitfitWarning
    from gaitfit.io._mocap import drop_reference_pose

    path = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
    bvh = path / "cmu-mocap" / "16_58.bvh"
    if bvh.is_file():
        with _w.catch_warnings(record=True) as caught:
            _w.simplefilter("always")
            tr = read_trajectory(bvh)
        assert tr.n_frames == 342  # 343 in the file
        assert any(
            issubclass(c.category, GaitfitWarning) and "reference pose" in str(c.message)
            for c in caught
        )
    rng = np.random.default_rng(0)
    t = np.arange(50) / 60.0
    walk = np.cumsum(rng.normal(scale=2.0, size=(50, 13, 3)), axis=0) + rng.normal(
        scale=300.0, size=(1, 13, 3)
    )
    pos, times, n = drop_reference_pose(walk, t)
    assert n == 0 and pos.shape[0] == 50
    tpose = walk[:1].copy()
    tpose[0, 5] += 600.0  # a wrist held out sideways
    pos, times, n = drop_reference_pose(np.concatenate([tpose, walk]), np.r_[-1 / 60.0, t])
    assert n == 1 and pos.shape[0] == 50 and times[0] == 0.0
