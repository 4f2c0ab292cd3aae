"""Rendering any 3D trajectory: real motion capture in its own units and orientation
(C3D mm z-up, BVH / AMC metres y-up, Kinect), a mm z-up CSV; never a blank video."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from gaitfit import io as gio
from gaitfit.core.trajectory import JOINT_INDEX
from gaitfit.errors import GaitfitError
from gaitfit.model.camera import Camera
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.detect import detect
from gaitfit.video.render import placement, render_frames, render_truth, render_video

EXTERNAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "external"
if not EXTERNAL.is_dir():  # a worktree beside the main checkout
    EXTERNAL = Path("/work/shared/data/external")
REAL = sorted(
    [p for p in (EXTERNAL / "cmu-mocap").glob("*") if p.suffix in (".c3d", ".bvh", ".amc")]
    + list((EXTERNAL / "kinectgait").glob("Person*.txt"))
)
W, H = 640, 480


def _detected_back(traj, cam, n=6):
    """Per sampled frame: detections matched (< 1 px) to the truth's visible joints."""
    truth = render_truth(traj, cam)
    idx = np.linspace(0, traj.n_frames - 1, n).astype(int)
    frames = list(render_frames(traj, cam, truth=truth))
    out = []
    for t in idx:
        d = detect(frames[t])
        g = truth.positions[t][truth.visible[t]]
        c = np.linalg.norm(d[:, None] - g[None], axis=-1)
        r, k = linear_sum_assignment(c)
        out.append((int((c[r, k] < 1.0).sum()), len(d), int(truth.visible[t].sum())))
    return truth, out


@pytest.mark.skipif(not REAL, reason="shared/data/external not present")
@pytest.mark.parametrize("path", REAL, ids=lambda p: p.name)
def test_real_recording_shows_13_dots(path):
    traj = gio.read_trajectory(path)
    truth, got = _detected_back(traj, Camera(azimuth_deg=45.0, image_size=(W, H)))
    assert truth.visible.all()  # all 13 joints in the image, every frame
    height = np.ptp(truth.positions[..., 1], axis=1)
    assert 0.45 * H < np.median(height) < 0.9 * H  # in frame, and not a speck
    for matched, found, shown in got:
        assert shown == 13
        # nothing invented; at most one unsplit merged pair (its centre lies between)
        assert found <= 13 and matched >= found - 1
    assert np.mean([m == 13 for m, _, _ in got]) >= 0.8  # (two dots may merge)
    # the walker stands upright: head above both ankles in every frame (y down)
    P = truth.positions
    assert np.all(P[:, JOINT_INDEX["head"], 1] < P[:, JOINT_INDEX["r_ankle"], 1])
    assert np.all(P[:, JOINT_INDEX["head"], 1] < P[:, JOINT_INDEX["l_ankle"], 1])


def test_mm_z_up_csv_renders_like_the_torso_walker(tmp_path):
    """A synthesized walker written as a mm, z-up CSV renders as the same walker drawn
    in torso units (scaled by its measured torso), to 1e-6 px."""
    p = pattern("1.10-4.00")
    ref = synthesize(p, fps=30, cycles=1.5)
    mm = synthesize(p.replace(torso_length=480.0), fps=30, cycles=1.5, units="mm")
    x, y, z = np.moveaxis(np.asarray(mm.positions), -1, 0)
    zup = mm.with_positions(np.stack([x, -z, y], -1))  # x forward, y left, z up
    f = tmp_path / "walker_mm_zup.csv"
    gio.write_trajectory(f, zup)
    back = gio.read_trajectory(f)
    assert back.units == "mm"
    cam = Camera(azimuth_deg=45.0, image_size=(W, H))
    pl = placement(back, cam)
    np.testing.assert_allclose(pl.basis, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    t_ref = render_truth(ref, cam)
    t_mm = render_truth(back, cam)
    c = np.array([(W - 1) / 2, (H - 1) / 2])
    torso_units = pl.torso / 480.0
    np.testing.assert_allclose(t_mm.positions - c, (t_ref.positions - c) / torso_units, atol=1e-6)
    _, got = _detected_back(back, cam, n=4)
    assert all(m == 13 for m, _, _ in got)
    # explicit scale: pixels per millimetre
    t_px = render_truth(back, cam, scale=0.2)
    np.testing.assert_allclose(
        t_px.positions - c, (t_ref.positions - c) * 0.2 * 480 / 100, atol=1e-6
    )


def test_body_frame_walker_is_left_as_it_is():
    tr = synthesize(pattern("0.98-0.25"), fps=30, cycles=1.2)
    pl = placement(tr, Camera(azimuth_deg=30.0))
    assert np.array_equal(pl.basis, np.eye(3)) and pl.factor == 1.0 and not pl.mirrored


def test_left_handed_recording_keeps_right_on_the_right():
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=1.2)
    mirrored = tr.with_positions(np.asarray(tr.positions) * [1.0, 1.0, -1.0])
    cam = Camera(azimuth_deg=45.0)
    pl = placement(mirrored, cam)
    assert pl.mirrored
    np.testing.assert_allclose(
        render_truth(mirrored, cam).positions, render_truth(tr, cam).positions, atol=1e-9
    )


def test_nothing_on_screen_raises_and_writes_nothing(tmp_path):
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=1.0, units="mm")
    cam = Camera(azimuth_deg=45.0, image_size=(W, H))
    with pytest.raises(GaitfitError, match="nothing would be on screen"):
        render_truth(tr, cam, scale=1e5)
    out = tmp_path / "x.mkv"
    with pytest.raises(GaitfitError, match="nothing would be on screen"):
        render_video(tr, cam, out, scale=1e5)
    assert not out.exists() and not list(tmp_path.iterdir())
    with pytest.raises(GaitfitError, match="scale must be a positive"):
        render_truth(tr, cam, scale=-1.0)


@pytest.mark.skipif(not REAL, reason="shared/data/external not present")
@pytest.mark.parametrize("name,sideways", [("Person009_walk1.txt", True), ("16_58.bvh", False)])
def test_render_says_when_the_legs_swing_sideways(tmp_path, name, sideways):
    # a KinectGait skeleton faces the sensor while the person walks across it: its dots
    # step sideways, and `gaitfit render` says so (one warning line, the video written)
    import subprocess
    import sys

    src = next(p for p in REAL if p.name == name)
    out = tmp_path / "x.mp4"
    cmd = [
        sys.executable,
        "-m",
        "gaitfit",
        "render",
        str(src),
        "--azimuth",
        "45",
        "--out",
        str(out),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert out.is_file() and not p.stderr.strip()
    said = [ln for ln in p.stdout.splitlines() if "not a forward walk" in ln]
    assert len(said) == (1 if sideways else 0), p.stdout
    if sideways:
        assert said[0].startswith("warning: ")
