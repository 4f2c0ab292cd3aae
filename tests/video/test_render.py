"""Renderer: truth positions, dots, camera following, occlusion, masks, video files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from gaitfit.core.trajectory import JOINT_INDEX, JOINTS
from gaitfit.errors import GaitfitError
from gaitfit.model.camera import Camera, project
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.render import (
    MASK_PRESETS,
    cutting_schedule,
    gait_phase,
    render_frames,
    render_truth,
    render_video,
)

SIZE = (500, 360)  # non-square: catches swapped axes


@pytest.fixture(scope="module")
def walker():
    return synthesize(pattern("1.10-4.00"), fps=30, cycles=1.2)


def test_truth_is_camera_projection_fixed_camera(walker):
    target = np.array([0.5, 2.0, 0.0])
    cam = Camera(azimuth_deg=30, elevation_deg=10, scale=70, image_size=SIZE, target=target)
    truth = render_truth(walker, cam, follow=False)
    ref = np.asarray(project(cam, np.asarray(walker.positions)))
    np.testing.assert_allclose(truth.positions, ref, atol=1e-9)
    assert truth.visible.shape == (walker.n_frames, 13)
    assert truth.visible.all()


def test_follow_keeps_pelvis_at_image_centre(walker):
    cam = Camera(azimuth_deg=0, scale=80, image_size=SIZE)
    truth = render_truth(walker, cam, follow=True)
    pel = truth.positions[:, [JOINT_INDEX["r_hip"], JOINT_INDEX["l_hip"]]].mean(axis=1)
    np.testing.assert_allclose(pel - [(SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2], 0.0, atol=1e-6)
    # side view: the walker faces image right (head forward of the pelvis), y down
    head = truth.positions[:, JOINT_INDEX["head"]]
    assert np.all(head[:, 1] < pel[:, 1] - 100)
    fixed = render_truth(walker, cam, follow=False)
    dx = np.diff(fixed.positions[:, JOINT_INDEX["head"], 0])
    assert dx.mean() > 3.0  # crosses the image left to right


def test_dot_is_subpixel_gaussian_with_exact_centroid():
    cam = Camera(azimuth_deg=0, scale=80, image_size=SIZE)
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=0.1)
    truth = render_truth(tr, cam, mask="ankles-only")
    frame = next(render_frames(tr, cam, truth=truth, dot_sigma=1.7, amplitude=150.0))
    assert frame.dtype == np.uint8 and frame.shape == (SIZE[1], SIZE[0])
    for j in ("r_ankle", "l_ankle"):
        x, y = truth.positions[0, JOINT_INDEX[j]]
        ix, iy = int(round(x)), int(round(y))
        sub = frame[iy - 8 : iy + 9, ix - 8 : ix + 9].astype(float)
        yy, xx = np.mgrid[iy - 8 : iy + 9, ix - 8 : ix + 9]
        cx, cy = (sub * xx).sum() / sub.sum(), (sub * yy).sum() / sub.sum()
        assert abs(cx - x) < 0.03 and abs(cy - y) < 0.03  # rounding to 8 bits only
        # pixel-integrated Gaussian: total mass A * 2 pi sigma^2
        assert sub.sum() == pytest.approx(150.0 * 2 * np.pi * 1.7**2, rel=0.01)
    assert frame.sum() == pytest.approx(2 * 150.0 * 2 * np.pi * 1.7**2, rel=0.01)


def test_noise_sd_and_seed():
    cam = Camera(azimuth_deg=0, scale=80, image_size=SIZE)
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=0.1)
    a = next(render_frames(tr, cam, noise_sd=6.0, background=60.0, seed=3))
    b = next(render_frames(tr, cam, noise_sd=6.0, background=60.0, seed=3))
    c = next(render_frames(tr, cam, noise_sd=6.0, background=60.0, seed=4))
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    corner = a[:40, :40].astype(float)  # no dots there
    assert corner.std() == pytest.approx(6.0, rel=0.1)
    assert corner.mean() == pytest.approx(60.0, abs=1.0)


def test_depth_occlusion_side_view_hides_far_torso_joints(walker):
    cam = Camera(azimuth_deg=0, scale=80, image_size=SIZE)
    vis = render_truth(walker, cam, occlusion="depth").visible
    share = vis.mean(axis=0)
    # far shoulder and hip are behind the torso in a side view; near joints are seen
    assert share[JOINT_INDEX["l_shoulder"]] == 0.0
    assert share[JOINT_INDEX["l_hip"]] == 0.0
    for j in ("head", "r_shoulder", "r_elbow", "r_knee", "r_ankle"):
        assert share[JOINT_INDEX[j]] == 1.0, j
    assert 0.0 < share[JOINT_INDEX["l_wrist"]] < 1.0
    # front view: both shoulders seen
    front = render_truth(walker, Camera(azimuth_deg=90, image_size=SIZE), occlusion="depth")
    assert front.visible[:, [JOINT_INDEX["r_shoulder"], JOINT_INDEX["l_shoulder"]]].all()


def test_cutting_schedule_matches_appendix_a():
    deg = np.arange(0, 360, 1.0)
    v = cutting_schedule(deg)
    assert v.shape == (360, 13)
    i = deg
    np.testing.assert_array_equal(v[:, JOINT_INDEX["l_ankle"]], (i <= 110) | (i >= 130))
    np.testing.assert_array_equal(
        v[:, JOINT_INDEX["l_elbow"]], ((i <= 30) | (i >= 155)) & ((i <= 215) | (i >= 330))
    )
    np.testing.assert_array_equal(
        v[:, JOINT_INDEX["r_hip"]], ((i <= 48) | (i >= 95)) & ((i <= 265) | (i >= 312))
    )
    for j in ("head", "r_knee", "r_ankle", "r_shoulder", "r_elbow", "r_wrist"):
        assert v[:, JOINT_INDEX[j]].all()
    assert not v[120, JOINT_INDEX["l_ankle"]] and v[130, JOINT_INDEX["l_ankle"]]


def test_gait_phase_of_synthesized_walker():
    p = pattern("0.98-0.25").replace(phase=0.3)
    tr = synthesize(p, times=np.arange(105) / 30.0)
    true = 0.3 + np.asarray(tr.times) / float(p.period_s)
    err = (gait_phase(tr) - true + 0.5) % 1.0 - 0.5
    assert np.abs(err).max() < 0.03  # cycles (~11 degrees)


def test_masks(walker):
    cam = Camera(azimuth_deg=45, image_size=SIZE)
    vis = render_truth(walker, cam, mask="ankles-only").visible
    assert vis[:, [JOINT_INDEX["r_ankle"], JOINT_INDEX["l_ankle"]]].all()
    assert vis.sum() == 2 * walker.n_frames
    vis = render_truth(walker, cam, mask="no-hips-shoulders").visible
    hs = [JOINT_INDEX[j] for j in ("r_hip", "l_hip", "r_shoulder", "l_shoulder")]
    assert not vis[:, hs].any() and vis.sum() == 9 * walker.n_frames
    assert set(MASK_PRESETS["no-hips-shoulders"]) < set(JOINTS)
    with pytest.raises(GaitfitError, match="mask preset"):
        render_truth(walker, cam, mask="elbows")


def test_drop_and_spurious(walker):
    cam = Camera(azimuth_deg=45, image_size=SIZE)
    t = render_truth(walker, cam, drop=0.2, spurious=2, seed=1)
    assert 0.72 < t.visible.mean() < 0.88
    assert t.spurious.shape == (walker.n_frames, 2, 2)
    assert np.all((t.spurious >= 0) & (t.spurious < np.array(SIZE)))


def test_video_lossless_roundtrip_and_truth_file(walker, tmp_path):
    cam = Camera(azimuth_deg=45, scale=80, image_size=SIZE)
    out = tmp_path / "w.mkv"
    truth = render_video(walker, cam, out, fps=25, noise_sd=3.0, truth_path=tmp_path / "t.npz")
    frames = list(render_frames(walker, cam, noise_sd=3.0))
    cap = cv2.VideoCapture(str(out))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(25)
    got = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        got.append(cv2.cvtColor(f, cv2.COLOR_BGR2GRAY))
    cap.release()
    assert len(got) == walker.n_frames
    np.testing.assert_array_equal(np.array(got), np.array(frames))  # FFV1 is lossless
    z = np.load(tmp_path / "t.npz")
    np.testing.assert_allclose(z["positions"], truth.positions)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("name", ["w.mp4", "w.avi"])
def test_video_mp4_avi_readable(walker, tmp_path, name):
    out = tmp_path / name
    render_video(walker, None, out, azimuth=0, size=(320, 240), noise=2.0)
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 320
    assert int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == 240
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == walker.n_frames


def test_render_bad_input_leaves_no_file(walker, tmp_path):
    cam = Camera(azimuth_deg=0, image_size=SIZE)
    with pytest.raises(GaitfitError, match="unsupported video type"):
        render_video(walker, cam, tmp_path / "w.gif")
    with pytest.raises(GaitfitError, match="3D trajectory"):
        two_d = walker.with_positions(np.asarray(walker.positions)[..., :2])
        render_video(two_d, cam, tmp_path / "w.mp4")
    with pytest.raises(GaitfitError, match="occlusion"):
        render_video(walker, cam, tmp_path / "w.mp4", occlusion="maybe")
    assert list(tmp_path.iterdir()) == []
