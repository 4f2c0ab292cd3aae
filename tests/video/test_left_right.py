"""Left and right without occlusion (the facing prior), with it (a significance test),
and real walkers labelled against the render truth (issue 14)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitfit import io as gio
from gaitfit.core.trajectory import JOINT_INDEX, Trajectory
from gaitfit.model.camera import Camera
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.render import render_frames, render_truth
from gaitfit.video.sides import ALPHA, decide_left_right, occlusion_asymmetry_test
from gaitfit.video.template import MIRROR
from gaitfit.video.track import track_frames

CMU = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "external" / "cmu-mocap"
if not CMU.is_dir():  # a worktree beside the main checkout
    CMU = Path("/work/shared/data/external/cmu-mocap")
LEGS = [JOINT_INDEX[j] for j in ("r_knee", "l_knee", "r_ankle", "l_ankle")]


def _track(traj, az, *, occlusion="none", facing=None, noise=3.0):
    cam = Camera(azimuth_deg=az, image_size=(640, 480))
    truth = render_truth(traj, cam, occlusion=occlusion)
    frames = render_frames(traj, cam, truth=truth, noise_sd=noise, seed=1)
    return track_frames(frames, traj.fps, facing=facing), truth


def _right(res, truth, tol=1.0):
    """Share of (frame, joint) right: a visible joint within ``tol`` px of its truth, a
    hidden one NaN; and the share matching the mirror joint instead."""
    P = np.asarray(res.trajectory.positions)
    have = np.isfinite(P[..., 0])
    good = have & (np.linalg.norm(P - truth.positions, axis=-1) < tol)
    mirror = have & (np.linalg.norm(P - truth.positions[:, MIRROR], axis=-1) < tol)
    mirror &= MIRROR[None, :] != np.arange(13)
    return float(np.where(truth.visible, good, ~have).mean()), float(mirror.mean())


@pytest.mark.parametrize("az", [30, 45, 60])
@pytest.mark.parametrize("name", ["1.10-4.00", "0.98-0.25", "1.04-1.00", "1.10-0.25"])
def test_thesis_walkers_without_occlusion(name, az):
    """White dots, noise 3, no occlusion: nothing tells the sides apart but the facing
    prior (the walker comes toward the camera side, as in the thesis's 45 deg display)."""
    res, truth = _track(synthesize(pattern(name), fps=30, cycles=3), az)
    right, mirrored = _right(res, truth)
    assert right >= 0.98 and mirrored < 0.01, (right, mirrored)
    assert res.lr_method == "facing prior" and res.lr_p_value >= ALPHA
    assert res.lr_confidence == 0.75
    assert res.azimuth_deg == pytest.approx(az, abs=5)


def test_facing_away_mirrors_and_cutting_occlusion_is_significant():
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=3)
    res, truth = _track(tr, 45, facing="away")
    right, mirrored = _right(res, truth)
    assert mirrored > 0.9 and res.lr_method == "facing given"
    assert res.azimuth_deg == pytest.approx(315, abs=5)
    tr8 = synthesize(pattern("1.10-4.00"), fps=30, cycles=8)
    res, truth = _track(tr8, 45, occlusion="cutting", noise=0.0)
    assert res.lr_method == "occlusion" and res.lr_p_value < 1e-3
    assert _right(res, truth)[0] >= 0.99
    with pytest.raises(Exception, match="facing must be"):
        _track(tr, 45, facing="left")


def test_occlusion_asymmetry_test():
    rng = np.random.default_rng(0)
    n, period = 240, 30.0
    phase = np.arange(n) % 30
    present = np.ones((n, 13), bool)
    # the left elbow and wrist hidden a third of every cycle: significant, left > right
    present[:, [JOINT_INDEX["l_elbow"], JOINT_INDEX["l_wrist"]]] = (phase >= 10)[:, None]
    counts = present.sum(axis=1)
    asym, p = occlusion_asymmetry_test(present, period, counts)
    assert asym > 0 and p < ALPHA
    lr = decide_left_right(present, 45.0, period, n_detected=counts)
    assert lr.method == "occlusion" and not lr.swap  # right side nearer: as labelled
    lr = decide_left_right(present, 315.0, period, n_detected=counts)
    assert lr.method == "occlusion" and not lr.swap  # evidence wins over the prior
    full = np.ones((n, 13), bool)
    lr = decide_left_right(full, 315.0, period, n_detected=np.full(n, 13))
    assert lr.method == "facing prior" and lr.swap  # camera behind: the prior flips it
    lr = decide_left_right(full, 315.0, period, n_detected=np.full(n, 13), facing="away")
    assert lr.method == "facing given" and not lr.swap
    lr = decide_left_right(full, 0.0, period, n_detected=np.full(n, 13))
    assert lr.method == "undetermined" and lr.confidence == 0.5
    lr = decide_left_right(present[:, MIRROR], 45.0, period, n_detected=counts)
    assert lr.method == "occlusion" and lr.swap  # mirrored labels are caught
    # the same joints unlabelled while all 13 dots are there: no occlusion evidence
    asym, p = occlusion_asymmetry_test(present, period, np.full(n, 13))
    assert asym == 0 and p == 1.0
    # symmetric random drops: not significant
    present = rng.random((n, 13)) > 0.1
    asym, p = occlusion_asymmetry_test(present, period, present.sum(axis=1))
    assert p > ALPHA


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
@pytest.mark.parametrize("az,every", [(30, 4), (45, 4), (60, 4), (45, 1)])
def test_real_cmu_walk_labelled(az, every):
    """CMU 16_58 (BVH, metres, 120 Hz; every 4th frame: a 30 fps video): every joint,
    left/right included, right in >= 98 % of (frame, joint) and the legs not NaN while
    their dots are in the image (>= 97 % of frames).

    Labelled with the shipped templates, whose real walk *contains* 16_58 (so this is
    not an out-of-sample check; :func:`test_real_walk_labelled_leave_one_out` is).  At
    60 deg, 30 fps it was 0.887 right until the rhythm search kept to 0.5-3 s cycles."""
    raw = gio.read_trajectory(CMU / "16_58.bvh")
    tr = Trajectory.from_array(
        np.asarray(raw.canonical().positions)[::every], fps=raw.fps / every, units=raw.units
    )
    res, truth = _track(tr, az)
    right, mirrored = _right(res, truth)
    assert right >= 0.98 and mirrored < 0.01, (right, mirrored)
    P = np.asarray(res.trajectory.positions)
    # 97.97 % at 45 deg, 30 fps, once the template was rebuilt from the repaired Table 3
    # walker (issue 15); 98-100 % in the other cases
    assert np.isfinite(P[:, LEGS, 0]).mean() >= 0.97
    assert np.isfinite(P[:, LEGS, 0]).any(axis=0).all()


def _template_script():
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "scripts" / "make_track_template.py"
    spec = importlib.util.spec_from_file_location("_make_track_template", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
@pytest.mark.parametrize(
    "name,az,occlusion,every",
    [
        ("35_01.amc", 60, "none", 4),
        ("02_01.c3d", 30, "depth", 4),
        ("08_02.bvh", 30, "depth", 1),
        ("35_01.amc", 30, "depth", 4),
    ],
)
def test_real_walk_labelled_leave_one_out(name, az, occlusion, every):
    """A walk labelled with a real template built *without* it (leave-one-out: the
    other five CMU walks), 30 fps (``every`` 4th frame) or 120 Hz, noise 3: >= 98 %
    right, legs not NaN while seen.  35_01 (the right wrist passes 4-22 px from the
    right hip) was 0.846 right at 60 deg with the thesis template alone.  08_02 at 30
    deg, 120 Hz, depth occlusion was 0.11 right: read from the back quarter, every label
    mirrored (the rhythm 1 % cheaper there; the ankle loop now overrules it), then its
    knees exchanged by a cubic bridge over a whole cycle (now 0.4 cycle at most).  35_01
    at 30 deg with depth occlusion was 0.976: the right wrist's first 11 frames carried
    the hidden left wrist's label (label._mirror_joins)."""
    from gaitfit.video.template import from_coefficients, template3d

    mt = _template_script()
    real = from_coefficients(mt.real_coefficients([w for w in mt.WALKS if w != name], data=CMU))
    raw = gio.read_trajectory(CMU / name)
    tr = Trajectory.from_array(
        np.asarray(raw.canonical().positions)[::every], fps=raw.fps / every, units=raw.units
    )
    cam = Camera(azimuth_deg=az, image_size=(640, 480))
    truth = render_truth(tr, cam, occlusion=occlusion)
    frames = render_frames(tr, cam, truth=truth, noise_sd=3.0, seed=1)
    res = track_frames(frames, tr.fps, templates=(template3d("thesis"), real))
    right, mirrored = _right(res, truth)
    assert right >= 0.98 and mirrored < 0.01, (right, mirrored)
    if name == "08_02.bvh":
        assert res.heading == "ankle loop" and res.heading_p < 0.01, (res.heading, res.heading_p)
    P = np.asarray(res.trajectory.positions)
    seen = truth.visible[:, LEGS]
    assert (np.isfinite(P[:, LEGS, 0]) | ~seen).mean() >= 0.97


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
def test_start_walk_stop_keeps_its_labels_off_the_rhythm():
    """CMU 131_01 (stylised "start, walk, stop", 30 fps): where the periodic model does
    not describe a frame (standing, a stylised step), the labels the tracklets carry
    are kept rather than withdrawn as wandered ones.  0.43 of (frame, joint) right
    before, 0.70 after (45 deg, noise 3); the steady walks' 72-view table unchanged.
    Mirrored 0.024; 0.057 when ``label._complete`` let a track of half the video take
    a joint from scraps (its left ankle took the right ankle's label)."""
    raw = gio.read_trajectory(CMU / "131_01.bvh")
    tr = Trajectory.from_array(
        np.asarray(raw.canonical().positions)[::4], fps=raw.fps / 4, units=raw.units
    )
    res, truth = _track(tr, 45)
    right, mirrored = _right(res, truth)
    assert right >= 0.6 and mirrored < 0.05, (right, mirrored)
    P = np.asarray(res.trajectory.positions)
    head, sh = JOINT_INDEX["head"], JOINT_INDEX["r_shoulder"]
    # the head and the near shoulder, a tracklet each from start to stop: never dropped
    assert np.isfinite(P[:, [head, sh], 0]).mean() >= 0.95


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
def test_a_wrist_that_moves_less_than_its_hip_is_exchanged_with_it():
    """CMU 35_01 at 45 deg, depth occlusion, 30 fps, noise seed 0 (the acceptance
    sweep's video): the template votes gave the right wrist's track the hip and the
    hip's the wrist (the fitted view is 57.5 deg; the template's hips sit twice the
    walker's apart), and Cm read 0.459 +- 0.009 for 0.672.  About the head the wrist
    swings 1.45-4.6x as much as its hip in every CMU walk and thesis walker at 0-135 deg
    (label._wrist_hip_check): the labels are exchanged back.  The far hip, never in
    view, is then not labelled at all."""
    raw = gio.read_trajectory(CMU / "35_01.amc")
    tr = Trajectory.from_array(
        np.asarray(raw.canonical().positions)[::4], fps=raw.fps / 4, units=raw.units
    )
    cam = Camera(azimuth_deg=45, image_size=(640, 480))
    truth = render_truth(tr, cam, occlusion="depth")
    frames = render_frames(tr, cam, truth=truth, noise_sd=3.0, seed=0)
    res = track_frames(frames, tr.fps)
    P = np.asarray(res.trajectory.positions)
    for j in ("r_wrist", "r_hip", "l_wrist"):
        k = JOINT_INDEX[j]
        seen = truth.visible[:, k]
        good = np.linalg.norm(P[seen, k] - truth.positions[seen, k], axis=-1) < 1.0
        assert good.mean() >= 0.95, (j, good.mean())
    # the far hip is never in view: its label had sat on the far wrist's first 36
    # frames (3.1x the near hip's motion about the head; label._hip_pieces)
    assert not truth.visible[:, JOINT_INDEX["l_hip"]].any()
    assert np.isnan(P[:, JOINT_INDEX["l_hip"], 0]).all()
