"""Marker sets other labs use: OpenSim Gait2354-style TRC files (trailing filler rows,
ASIS/sacrum, segment clusters), virtual joint centres, and the user mapping's format."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from gaitfit.core.trajectory import JOINT_INDEX, JOINTS, Trajectory
from gaitfit.errors import GaitfitError, GaitfitWarning
from gaitfit.io import (
    MAPPING_HELP,
    functional_joint_centre,
    hip_joint_centres,
    hip_markers_from_centres,
    load_mapping,
    map_markers,
    read_trajectory,
    rigid_frames,
    write_trc,
)
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

REPO = Path(__file__).resolve().parents[2]
TORSO_MM = 480.0


def _frame(origin, distal, lateral):
    """Segment frame (frames, 3, 3): columns e1 along the segment, e2 lateral, e3."""
    e1 = distal - origin
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = lateral - np.sum(lateral * e1, -1, keepdims=True) * e1
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    return np.stack([e1, e2, np.cross(e1, e2)], -1)


def _place(origin, F, local):
    return origin + np.einsum("fij,j->fi", F, np.asarray(local, float))


def _rodrigues(axis, ang):
    """Rotation (frames, 3, 3) by ``ang`` (frames,) about unit ``axis`` (frames, 3)."""
    K = np.zeros(axis.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -axis[..., 2], axis[..., 1], -axis[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    s, c = np.sin(ang)[:, None, None], np.cos(ang)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def gait2354_markers(tr: Trajectory, period_s: float) -> dict[str, np.ndarray]:
    """Gait2354-style markers (OpenSim subject01_walk1 names) on a synthesized walker
    (body frame: x forward, y up, z right; mm): ASIS and sacrum from the hip centres by
    inverting Bell's regression, rigid thigh/shank/foot clusters (the foot flexing
    +/-20 deg about the ankle), acromia, elbows, wrist pairs, head markers."""
    p = np.asarray(tr.positions)
    J = {n: p[:, i] for n, i in JOINT_INDEX.items()}
    la, ra, sac = hip_markers_from_centres(J["r_hip"], J["l_hip"], forward=[1.0, 0.0, 0.0])
    m = {"R.ASIS": ra, "L.ASIS": la, "V.Sacral": sac}
    t = np.asarray(tr.times)
    right = J["r_hip"] - J["l_hip"]
    for S, s, sign in (("R", "r", 1.0), ("L", "l", -1.0)):
        lat = sign * right
        hip, knee, ankle = J[f"{s}_hip"], J[f"{s}_knee"], J[f"{s}_ankle"]
        Lf = np.linalg.norm(knee - hip, axis=-1).mean()
        Lt = np.linalg.norm(ankle - knee, axis=-1).mean()
        Ft, Fs = _frame(hip, knee, lat), _frame(knee, ankle, lat)
        for name, loc in (
            ("Upper", (0.3, 70, 0)),
            ("Front", (0.6, 60, 40)),
            ("Rear", (0.6, 60, -40)),
        ):
            m[f"{S}.Thigh.{name}"] = _place(hip, Ft, (loc[0] * Lf, loc[1], loc[2]))
        for name, loc in (
            ("Upper", (0.3, 60, 0)),
            ("Front", (0.6, 50, 35)),
            ("Rear", (0.6, 50, -35)),
        ):
            m[f"{S}.Shank.{name}"] = _place(knee, Fs, (loc[0] * Lt, loc[1], loc[2]))
        flex = np.radians(20.0) * np.sin(2 * np.pi * t / period_s + (0 if S == "R" else np.pi))
        Ff = _rodrigues(Fs[..., 1], flex) @ Fs  # the foot turns about the ankle's lateral axis
        for name, loc in (
            ("Heel", (70, 0, 50)),
            ("Midfoot.Sup", (40, 0, -60)),
            ("Midfoot.Lat", (70, 40, -60)),
            ("Toe.Tip", (80, 0, -170)),
        ):
            m[f"{S}.{name}"] = _place(ankle, Ff, loc)
        m[f"{S}.Acromium"] = J[f"{s}_shoulder"]
        m[f"{S}.Elbow"] = J[f"{s}_elbow"]
        off = np.array([0.0, 0.0, 25.0])
        m[f"{S}.Wrist.Med"], m[f"{S}.Wrist.Lat"] = J[f"{s}_wrist"] - off, J[f"{s}_wrist"] + off
        m[f"{S}.Temple"] = J["head"] + np.array([0.0, 60.0, sign * 70.0])
    m["Top.Head"] = J["head"] + np.array([0.0, 120.0, 0.0])
    m["Sternum"] = 0.5 * (J["r_shoulder"] + J["l_shoulder"]) - np.array([-40.0, 60.0, 0.0])
    return m


def _write(path: Path, markers: dict, tr: Trajectory, *, filler: int = 2, rename=None) -> Path:
    names = list(markers)
    pos = np.stack([markers[n] for n in names], axis=1)
    if rename:
        names = [rename(n) for n in names]
    traj = Trajectory.from_array(pos, fps=tr.fps, times=tr.times, joints=tuple(names), units="mm")
    write_trc(path, traj)
    if filler:
        ncol = 2 + 3 * len(names)
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(("\t" * (ncol - 1) + "\n") * filler)
    return path


@pytest.fixture(scope="module")
def opensim_trial(tmp_path_factory):
    P = pattern("1.10-4.00", torso_length=TORSO_MM)
    tr = synthesize(P, fps=60.0, cycles=3.2, units="mm")
    markers = gait2354_markers(tr, float(P.period_s))
    path = _write(tmp_path_factory.mktemp("os") / "subject01_walk1.trc", markers, tr)
    return P, tr, markers, path


def test_gait2354_trc_reads_with_virtual_joint_centres(opensim_trial):
    P, tr, markers, path = opensim_trial
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        got = read_trajectory(path)
    msgs = [str(w.message) for w in rec if issubclass(w.category, GaitfitWarning)]
    assert any("2 filler rows of tabs after the declared NumFrames" in m for m in msgs), msgs
    virt = next(m for m in msgs if "virtual joint centres" in m)
    for j in ("r_hip", "l_hip", "r_knee", "l_knee", "r_ankle", "l_ankle"):
        assert j in virt
    assert "Bell" in virt and "SCoRE" in virt
    assert got.n_frames == tr.n_frames and got.units == "mm"
    truth, pos = np.asarray(tr.positions), np.asarray(got.positions)
    err = np.linalg.norm(pos - truth, axis=-1).max(axis=0)  # mm, per joint
    e = dict(zip(JOINTS, err, strict=True))
    assert e["r_hip"] < 1.0 and e["l_hip"] < 1.0  # exact inverse of the regression
    for j in ("r_shoulder", "l_shoulder", "r_elbow", "l_elbow", "r_wrist", "l_wrist"):
        assert e[j] < 1e-6
    # knees and ankles: the functional centres (measured 3.7-5.3 mm; the ankle's position
    # along its hinge axis is taken from the virtual knee, so it inherits the knee's error)
    for j in ("r_knee", "l_knee", "r_ankle", "l_ankle"):
        assert e[j] < 8.0, e
    assert abs(np.mean(pos[:, 0, 1] - truth[:, 0, 1]) - 80.0) < 1e-6  # head: temple/top mean


def test_gait2354_names_case_and_separator_tolerant(opensim_trial, tmp_path):
    P, tr, markers, _ = opensim_trial
    path = _write(
        tmp_path / "lower.trc", markers, tr, filler=0, rename=lambda n: n.lower().replace(".", "_")
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GaitfitWarning)
        got = read_trajectory(path)
    hip = np.asarray(got.positions)[:, JOINT_INDEX["r_hip"]]
    assert np.max(np.abs(hip - np.asarray(tr.positions)[:, JOINT_INDEX["r_hip"]])) < 1.0


def test_gait2354_trc_analyze_without_mapping(opensim_trial):
    P, tr, markers, path = opensim_trial
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run(
        [sys.executable, "-m", "gaitfit", "analyze", str(path), "--json", "-"],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stderr == ""  # the reader's warnings go into the result, not onto stderr
    res = json.loads(run.stdout)
    res = res[0] if isinstance(res, list) else res
    assert "error" not in res
    assert any("virtual" in w.lower() or "regression" in w.lower() for w in res["warnings"])
    assert res["fit"]["units"] == "mm" and res["fit"]["frames"] > 100
    # hip yaw read off virtual hip centres: the walker's own 1.63 deg
    hy = res["hip_rotation_deg"]["y"]["value"]
    assert hy is not None and abs(hy - float(np.asarray(P.hip_rotation_deg)[1])) < 0.5


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").split("\n")


def test_trc_rows_fewer_than_declared_or_garbage_rejected(opensim_trial, tmp_path):
    *_, path = opensim_trial
    lines = _lines(path)
    first = next(i for i, ln in enumerate(lines) if i > 4 and ln.strip())
    # drop one real data row (the filler rows remain): fewer rows than NumFrames
    short = tmp_path / "short.trc"
    short.write_text("\n".join(lines[:first] + lines[first + 1 :]), encoding="utf-8")
    with pytest.raises(GaitfitError, match="NumFrames is .* only"):
        read_trajectory(short)
    for bad_row in ("\t" * 10, lines[first + 3].replace("\t", "\tx", 5)):
        bad = list(lines)
        bad[first + 3] = bad_row
        p = tmp_path / "bad.trc"
        p.write_text("\n".join(bad), encoding="utf-8")
        with pytest.raises(GaitfitError, match="not a valid TRC"):
            read_trajectory(p)


def test_unrecognised_set_says_what_to_do_on_the_command_line(tmp_path):
    data = np.zeros((5, 3, 3))
    with pytest.raises(GaitfitError) as e:
        map_markers(["Foo", "Bar", "Baz"], data)
    assert "--map FILE.json" in str(e.value) and MAPPING_HELP in str(e.value)
    pos, used, how = map_markers(["Foo", "Bar", "Baz"], data, mapping={"head": ["Foo", "Bar"]})
    assert how == "user" and used == {"head": ("Foo", "Bar")}


@pytest.mark.parametrize(
    "raw, match",
    [
        ([1, 2], "non-empty JSON object"),
        ({}, "non-empty JSON object"),
        ({"r_shouldr": "RSHO"}, "not a canonical joint"),
        ({"head": []}, "non-empty list"),
        ({"head": ["A", 3]}, "non-empty list"),
        ({"head": {"A": 1}}, "non-empty list"),
        ({"head": " "}, "non-empty list"),
    ],
)
def test_mapping_format_validated(raw, match, tmp_path):
    with pytest.raises(GaitfitError, match=match):
        load_mapping(raw)
    f = tmp_path / "map.json"
    f.write_text(json.dumps(raw))
    with pytest.raises(GaitfitError, match=f"{f.name}.*{match}"):
        load_mapping(f)


def test_mapping_file_errors(tmp_path):
    with pytest.raises(GaitfitError, match="not found"):
        load_mapping(tmp_path / "none.json")
    f = tmp_path / "bad.json"
    f.write_text("{'head': 'A'}")
    with pytest.raises(GaitfitError, match="not valid JSON"):
        load_mapping(f)
    f.write_text('{"head": "A", "r_hip": ["RASI", "RPSI"]}')
    assert load_mapping(f) == {"head": ("A",), "r_hip": ("RASI", "RPSI")}


def test_bell_regression_inverse_and_functional_centre():
    """hip_markers_from_centres inverts hip_joint_centres; SCoRE finds the centre of a
    ball joint turned at random (an outside reference: the point we built in)."""
    rng = np.random.default_rng(0)
    rh = rng.normal(0, 100, (30, 3))
    lh = rh + rng.normal(0, 5, (30, 3)) + np.array([0.0, 0.0, -180.0])
    la, ra, sac = hip_markers_from_centres(rh, lh, forward=[1.0, 0.0, 0.0])
    r2, l2 = hip_joint_centres(la, ra, sac, sac)
    assert np.max(np.abs(r2 - rh)) < 1e-9 and np.max(np.abs(l2 - lh)) < 1e-9
    n = 60
    centre = np.cumsum(rng.normal(0, 5, (n, 3)), 0)
    Rp = _rodrigues(_unit(rng.normal(size=(n, 3))), rng.uniform(0, 0.5, n))
    Rd = _rodrigues(_unit(rng.normal(size=(n, 3))), rng.uniform(0, 1.0, n))
    prox = centre[:, None] + np.einsum(
        "fij,kj->fki", Rp, np.array([[0, 200, 30], [40, 250, 0], [0, 300, -30.0]])
    )
    dist = centre[:, None] + np.einsum(
        "fij,kj->fki", Rd, np.array([[0, -150, 30], [40, -200, 0], [0, -260, -30.0]])
    )
    got, rms = functional_joint_centre(prox, dist)
    assert np.max(np.abs(got - centre)) < 1e-8 and rms < 1e-8
    R, o = rigid_frames(prox)
    assert np.allclose(np.einsum("fij,kj->fki", R, prox[0] - o[0]) + o[:, None], prox)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_knee_ankle_from_marker_pairs_or_one_lateral_marker(opensim_trial):
    """Without clusters: ankles from lateral/medial pairs (their midpoint, exact), knees
    from one lateral marker each (the marker itself; the warning says so)."""
    P, tr, markers, _ = opensim_trial
    p = np.asarray(tr.positions)
    keep = {k: v for k, v in markers.items() if not any(c in k for c in ("Thigh", "Shank"))}
    lat = np.array([0.0, 0.0, 45.0])
    for S, s, sign in (("R", "r", 1.0), ("L", "l", -1.0)):
        keep[f"{S}.Knee.Lat"] = p[:, JOINT_INDEX[f"{s}_knee"]] + sign * lat
        keep[f"{S}.Ankle.Lat"] = p[:, JOINT_INDEX[f"{s}_ankle"]] + sign * lat
        keep[f"{S}.Ankle.Med"] = p[:, JOINT_INDEX[f"{s}_ankle"]] - sign * lat
    names = list(keep)
    with pytest.warns(GaitfitWarning, match="r_knee \\(the lateral marker R.Knee.Lat"):
        pos, used, how = map_markers(names, np.stack([keep[n] for n in names], 1))
    assert how == "opensim" and used["r_ankle"] == ("R.Ankle.Lat", "R.Ankle.Med")
    for s in "rl":
        a = JOINT_INDEX[f"{s}_ankle"]
        k = JOINT_INDEX[f"{s}_knee"]
        assert np.max(np.abs(pos[:, a] - p[:, a])) < 1e-9
        assert np.allclose(np.linalg.norm(pos[:, k] - p[:, k], axis=-1), 45.0)


def test_trc_rows_beyond_numframes_are_ignored_with_one_warning(opensim_trial, tmp_path):
    P, tr, markers, path = opensim_trial
    lines = _lines(path)
    vals = lines[2].split("\t")
    n = int(vals[2])
    vals[2] = str(n - 5)  # NumFrames
    lines[2] = "\t".join(vals)
    p = tmp_path / "fewer_declared.trc"
    p.write_text("\n".join(lines), encoding="utf-8")
    # the filler warning, and the virtual joint centres' (re-emitted by the inner block)
    with pytest.warns(GaitfitWarning, match="virtual joint centres"):
        with pytest.warns(GaitfitWarning, match="5 data rows and 2 filler rows of tabs after"):
            got = read_trajectory(p)
    assert got.n_frames == n - 5


def test_plugin_gait_sacr_gives_hip_centres():
    """Plug-in Gait files often carry one sacral marker (SACR) instead of LPSI/RPSI: it is
    the PSIS midpoint of Bell's regression, so the hips come back exactly (found by a sweep:
    02_01.c3d relabelled LASI/RASI/SACR gave no hips and Cm null)."""
    tr = synthesize(pattern("1.10-4.00", torso_length=TORSO_MM), fps=60.0, cycles=2, units="mm")
    r, l = tr.joint("r_hip"), tr.joint("l_hip")
    lasi, rasi, sacr = hip_markers_from_centres(r, l, forward=[1.0, 0.0, 0.0])
    pairs = (("SHO", "shoulder"), ("ELB", "elbow"), ("KNE", "knee"), ("ANK", "ankle"))
    others = {f"{s.upper()}{m}": f"{s}_{j}" for s in "lr" for m, j in pairs}
    labels = [f"Subj:{m}" for m in ("LASI", "RASI", "SACR", *others)]
    data = np.stack([lasi, rasi, sacr] + [tr.joint(j) for j in others.values()], axis=1)
    pos, used, how = map_markers(labels, data)
    assert how == "cmu"
    np.testing.assert_allclose(pos[:, JOINT_INDEX["r_hip"]], r, atol=1e-9)
    np.testing.assert_allclose(pos[:, JOINT_INDEX["l_hip"]], l, atol=1e-9)
    assert used["r_hip"] == ("Subj:LASI", "Subj:RASI", "Subj:SACR")
