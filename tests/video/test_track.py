"""Tracker: detection accuracy vs the Cramer-Rao bound, linking, labelling, bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from gaitfit.core.params import WalkerParams
from gaitfit.core.trajectory import JOINTS
from gaitfit.errors import GaitfitError
from gaitfit.model.camera import Camera
from gaitfit.model.patterns import PATTERNS, pattern
from gaitfit.model.walker import synthesize
from gaitfit.video.render import render_frames, render_truth, render_video
from gaitfit.video.track import detect, link, track_frames, track_video, track_video_result

W, H = 640, 480


# ------------------------------------------------------------------ helpers
def _dot_frames(rng, n_frames, amp, sd, sigma=2.0, bg=10.0, ndot=13):
    """Point-sampled Gaussian dots (as in shared/anchors/detect_bench.py), independent of
    gaitfit.video.render; returns frames and true centres ``[x, y]``."""
    out = []
    yy, xx = np.mgrid[0:H, 0:W]
    for _ in range(n_frames):
        pts = []
        while len(pts) < ndot:
            p = rng.uniform([20, 20], [W - 20, H - 20])
            if all(np.hypot(*(p - q)) > 25 for q in pts):
                pts.append(p)
        pts = np.array(pts)
        img = np.full((H, W), bg)
        for x, y in pts:
            img += amp * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / (2 * sigma**2))
        img += rng.normal(0, sd, img.shape)
        out.append((np.clip(np.round(img), 0, 255).astype(np.uint8), pts))
    return out


def _match_rms(frames, gate=3.0):
    errs, miss, extra = [], 0, 0
    for img, pts in frames:
        est = detect(img)
        d = np.linalg.norm(est[:, None, :] - pts[None, :, :], axis=-1)
        r, c = linear_sum_assignment(d)
        ok = d[r, c] < gate
        errs.append(d[r, c][ok])
        miss += len(pts) - ok.sum()
        extra += len(est) - ok.sum()
    e = np.concatenate(errs)
    return float(np.sqrt(np.mean(e**2))), miss, extra


def _crb_radial(amp, sd, sigma):
    """Cramer-Rao bound (px, radial) of a point-sampled Gaussian spot in white noise,
    from the Fisher information summed over the pixel grid (8-bit rounding included)."""
    x = np.arange(-15, 16) + 0.3
    X, Y = np.meshgrid(x, x)
    g = amp * np.exp(-(X**2 + Y**2) / (2 * sigma**2))
    dg = g * X / sigma**2
    var = sd**2 + 1.0 / 12.0
    fisher = (dg**2).sum() / var
    return float(np.sqrt(2.0 / fisher))


def _score(res, truth, tol=1.0, sigma=2.0):
    """Share of (frame, joint) correct (visible: within ``tol`` px; hidden: NaN), share
    of visible within ``tol``, identity swaps, and wrong (invented or misplaced) labels.

    Swaps and wrong labels are counted where the dot is resolvable: two Gaussian dots of
    width ``sigma`` closer than ``2 sigma`` make a single peak (their sum is unimodal), so
    no detector can tell which is which there (the repaired Table 3's ankles pass 2.3 px
    apart at 45 deg once a cycle)."""
    P = np.asarray(res.trajectory.positions)
    V, G = truth.visible, truth.positions
    have = np.isfinite(P[..., 0])
    err = np.linalg.norm(P - G, axis=-1)
    good = have & (err < tol)
    correct = np.where(V, good, ~have).mean()
    sep = np.linalg.norm(G[:, :, None] - G[:, None], axis=-1)
    sep = np.where(V[:, None, :] & ~np.eye(13, dtype=bool)[None], sep, np.inf).min(axis=2)
    merged = sep < 2.0 * sigma
    swaps = 0
    for j in range(13):
        d = np.where(V, np.linalg.norm(P[:, j, None, :] - G, axis=-1), np.inf)
        ok = have[:, j] & (d.min(axis=1) < tol) & ~merged[:, j]
        swaps += int((np.diff(np.argmin(d, axis=1)[ok]) != 0).sum())
    wrong = int((have & ~(V & good) & ~merged).sum())
    return float(correct), float(good[V].mean()), swaps, wrong


def _video(params, az, *, cycles, occlusion="depth", size=(W, H), **kw):
    tr = synthesize(params, fps=30, cycles=cycles)
    cam = Camera(azimuth_deg=az, scale=100, image_size=size)
    seed = kw.pop("seed", 0)
    truth = render_truth(
        tr,
        cam,
        occlusion=occlusion,
        spurious=kw.pop("spurious", 0),
        drop=kw.pop("drop", 0.0),
        seed=seed,
    )
    res = track_frames(render_frames(tr, cam, truth=truth, seed=seed, **kw), 30.0)
    return res, truth


# ------------------------------------------------------------------ detection
def test_detection_noise_free_rms():
    rng = np.random.default_rng(0)
    frames = _dot_frames(rng, 8, amp=200, sd=0.0)
    rms, miss, extra = _match_rms(frames)
    assert miss == 0 and extra == 0
    assert rms <= 0.05, rms


def test_detection_noisy_within_1_3_crb():
    rng = np.random.default_rng(1)
    frames = _dot_frames(rng, 30, amp=100, sd=10.0)
    bound = _crb_radial(100, 10.0, 2.0)
    assert bound == pytest.approx(0.113, abs=0.002)  # the anchors' number
    rms, miss, extra = _match_rms(frames)
    assert miss == 0 and extra == 0
    assert rms <= 1.3 * bound, (rms, bound)


def test_detection_xy_order_non_square():
    img = np.zeros((120, 300), np.uint8)
    yy, xx = np.mgrid[0:120, 0:300]
    img += (150 * np.exp(-((xx - 250.3) ** 2 + (yy - 30.6) ** 2) / 8)).astype(np.uint8)
    img += (150 * np.exp(-((xx - 40.0) ** 2 + (yy - 90.2) ** 2) / 8)).astype(np.uint8)
    d = detect(img)
    d = d[np.argsort(d[:, 0])]
    np.testing.assert_allclose(d, [[40.0, 90.2], [250.3, 30.6]], atol=0.1)


def test_merged_dots_are_split_and_specks_rejected():
    rng = np.random.default_rng(2)
    frames = _dot_frames(rng, 1, amp=150, sd=0.0, ndot=8)
    img, pts = frames[0]
    yy, xx = np.mgrid[0:H, 0:W]
    img = img.astype(float)
    pair = np.array([[300.2, 240.4], [303.4, 242.1]])  # 3.6 px apart, sigma 2
    for x, y in pair:
        img += 150 * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / 8)
    img[50, 600] = 255  # hot pixel
    img[400, 30] = 200
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    est = detect(img)
    truth = np.concatenate([pts, pair])
    assert len(est) == len(truth)
    d = np.linalg.norm(est[:, None] - truth[None], axis=-1)
    r, c = linear_sum_assignment(d)
    assert d[r, c].max() < 0.3


def test_detect_bad_frame():
    with pytest.raises(GaitfitError):
        detect(np.zeros(5))
    assert detect(np.zeros((48, 64), np.uint8)).shape == (0, 2)


# ------------------------------------------------------------------ linking
def test_link_constant_velocity_crossing_and_gap():
    t = np.arange(40)
    a = np.stack([10 + 4.0 * t, 50 + 0.2 * t], 1)
    b = np.stack([170 - 4.0 * t, 52 - 0.2 * t], 1)  # crosses a at t = 20
    dets = []
    for k in t:
        d = [a[k], b[k]]
        if 25 <= k < 28:
            d = [b[k]]  # a hidden for 3 frames
        dets.append(np.array(d))
    ids = link(dets)
    ida = {int(ids[k][0]) for k in t if not 25 <= k < 28}
    idb = {int(ids[k][-1]) for k in t}
    assert len(idb) <= 2 and len(ida) <= 2  # at most one break at the crossing
    assert not (ida & idb)  # never a swap


# ------------------------------------------------------------------ labelling
def test_cutting_schedule_video_13_tracks_no_swaps():
    res, truth = _video(pattern("1.10-4.00"), 45, cycles=8, occlusion="cutting")
    correct, _, swaps, wrong = _score(res, truth)
    assert res.n_tracks == 13
    assert correct >= 0.99, correct
    assert swaps == 0 and wrong == 0
    assert res.azimuth_deg == pytest.approx(45, abs=5)
    assert res.period_frames == pytest.approx(35, abs=0.5)
    assert min(res.confidence.values()) > 0.5


@pytest.mark.parametrize("az", [0, 45])
@pytest.mark.parametrize("name", PATTERNS)
def test_table4_patterns_side_and_oblique(name, az):
    res, truth = _video(pattern(name), az, cycles=2.5)
    _, within, _, _ = _score(res, truth)
    assert within >= 0.98, (name, az, within)


def _limbs(kind):
    p = WalkerParams()
    ld = np.asarray(p.limb_deg).copy()
    if kind == "arm-swing-x1.5":
        ld[0:4] *= 1.5
    else:  # knee flexion x 1.4
        ld[[5, 7]] *= 1.4
    return p.replace(limb_deg=ld)


@pytest.mark.parametrize("az", [0, 45])
@pytest.mark.parametrize("kind", ["arm-swing-x1.5", "knee-flexion-x1.4"])
def test_limb_motion_unlike_table3(kind, az):
    res, truth = _video(_limbs(kind), az, cycles=2.5)
    _, within, _, _ = _score(res, truth)
    assert within >= 0.98, (kind, az, within)


# Acceptance: >= 95 % of (frame, joint) correct with 2 spurious dots per frame and 20 %
# dropped at 45 deg, >= 93 % in the side view, on several seeds.  Measured after the Table 3
# left-side repair (the left arm now swings back, so the side view superimposes more
# limbs): side view 94.3-97.8 % correct, 93.9-96.6 % of dropped dots left NaN (seeds 1, 3,
# 5, 7); 45 deg 99.2-99.5 % and 98.1-98.9 % (seeds 2, 5).
@pytest.mark.parametrize(("az", "seed"), [(0, 5), (0, 1), (0, 7), (45, 5), (45, 2)])
def test_spurious_and_dropped_dots(az, seed):
    res, truth = _video(pattern("1.10-4.00"), az, cycles=5, spurious=2, drop=0.2, seed=seed)
    floor = 0.93 if az == 0 else 0.95
    correct, _, _, _ = _score(res, truth)
    assert correct >= floor, correct
    P = np.asarray(res.trajectory.positions)
    hidden = ~truth.visible
    near_truth = np.linalg.norm(P - truth.positions, axis=-1) < 1.0
    # a dropped dot is never invented (NaN, or at worst another dot's position)
    assert near_truth[hidden].sum() == 0
    # else another dot mislabelled; where a visible dot lies within 2 sigma of the dropped
    # one's place (superimposed limbs of a side view) the two cannot be told apart
    G = truth.positions
    sep = np.linalg.norm(G[:, :, None] - G[:, None], axis=-1)
    sep = np.where(truth.visible[:, None, :] & ~np.eye(13, dtype=bool)[None], sep, np.inf)
    apart = hidden & (sep.min(axis=2) >= 4.0)
    assert np.isnan(P[..., 0][apart]).mean() > floor


def test_noisy_non_square_front_view():
    res, truth = _video(pattern("0.98-0.25"), 90, cycles=3, size=(560, 520), noise_sd=8.0)
    correct, within, swaps, _ = _score(res, truth)
    assert within >= 0.97, within
    assert res.azimuth_deg == pytest.approx(90, abs=10)


# ------------------------------------------------------------------ files and errors
def test_track_video_file_and_csv(tmp_path):
    from gaitfit import io as gio

    tr = synthesize(pattern("1.04-1.00"), fps=25, cycles=3)
    cam = Camera(azimuth_deg=45, scale=100, image_size=(600, 440))
    vid = tmp_path / "walk.mkv"
    truth = render_video(tr, cam, vid, fps=25, occlusion="depth")
    traj = track_video(vid, progress=False)
    assert traj.coords == "image" and traj.units == "px" and traj.fps == pytest.approx(25)
    assert traj.joints == JOINTS and traj.n_frames == tr.n_frames
    err = np.linalg.norm(np.asarray(traj.positions) - truth.positions, axis=-1)
    assert np.nanmean(err[truth.visible] < 1.0) >= 0.98
    if hasattr(gio, "write_trajectory"):
        gio.write_trajectory(tmp_path / "t.csv", traj)
        lines = (tmp_path / "t.csv").read_text().splitlines()
        assert any(ln.startswith("time,head_x,head_y,r_shoulder_x") for ln in lines)


def _write(path, frames, fourcc="FFV1"):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30, (W, H), False)
    for f in frames:
        w.write(f)
    w.release()


def test_bad_inputs(tmp_path):
    txt = tmp_path / "notes.mp4"
    txt.write_text("this is not a video\n")
    with pytest.raises(GaitfitError, match="not a video|no decodable"):
        track_video(txt)
    with pytest.raises(GaitfitError, match="not found"):
        track_video(tmp_path / "missing.avi")
    empty = tmp_path / "empty.mkv"
    _write(empty, [])
    with pytest.raises(GaitfitError):
        track_video(empty)
    garbage = tmp_path / "garbage.avi"
    garbage.write_bytes(b"RIFF\x00\x00\x00\x00AVI LIST" + bytes(range(256)) * 40)
    with pytest.raises(GaitfitError):
        track_video(garbage)
    black = tmp_path / "black.mkv"
    _write(black, [np.zeros((H, W), np.uint8)] * 10)
    with pytest.raises(GaitfitError, match="no dots"):
        track_video(black)
    three = tmp_path / "three.mkv"
    frames = []
    yy, xx = np.mgrid[0:H, 0:W]
    for k in range(20):
        img = np.zeros((H, W))
        for x, y in [(100 + k, 100), (300, 200 + k), (500, 400)]:
            img += 200 * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / 8)
        frames.append(np.clip(img, 0, 255).astype(np.uint8))
    _write(three, frames)
    with pytest.raises(GaitfitError, match="3 dots"):
        track_video_result(three)
    with pytest.raises(GaitfitError, match="fps"):
        track_frames(iter(frames), 0.0)
    with pytest.raises(GaitfitError, match="no frames"):
        track_frames(iter([]), 30.0)
    # nothing was written next to the inputs
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["notes.mp4", "empty.mkv", "garbage.avi", "black.mkv", "three.mkv"])


# ------------------------------------------------------------------ bundled demo videos
def _make_videos():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "make_videos.py"
    spec = importlib.util.spec_from_file_location("_make_videos", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bundled_videos_match_script():
    from gaitfit.video.track import read_frames

    mv = _make_videos()
    files = [mv.OUT / mv.video_name(n) for n in PATTERNS]
    assert all(f.is_file() for f in files)
    total = sum(f.stat().st_size + f.with_name(f.stem + "_truth.npz").stat().st_size for f in files)
    assert total < 3 * 2**20, total  # all nine videos with their truth < 3 MiB
    name = PATTERNS[1]
    frames, truth = mv.render(name)
    vid = mv.OUT / mv.video_name(name)
    got = list(read_frames(vid))
    want = list(frames)
    assert len(got) == len(want) and got[0].shape == (480, 640) and got[0].dtype == np.uint8
    diff = np.abs(np.array(got, int) - np.array(want, int))
    assert diff.max() <= 1 and (diff > 0).mean() < 1e-4  # FFV1 is lossless; 1 level: erf
    z = np.load(vid.with_name(vid.stem + "_truth.npz"))
    np.testing.assert_allclose(z["positions"], truth.positions, atol=1e-6)
    np.testing.assert_array_equal(z["visible"], truth.visible)
    assert list(z["joints"]) == list(JOINTS) and float(z["fps"]) == 30.0


def test_bundled_videos_labelled_within_1px():
    mv = _make_videos()
    for name in PATTERNS:
        vid = mv.OUT / mv.video_name(name)
        z = np.load(vid.with_name(vid.stem + "_truth.npz"))
        P = np.asarray(track_video(vid, progress=False).positions)
        V = z["visible"]
        ok = np.isfinite(P[..., 0]) & (np.linalg.norm(P - z["positions"], axis=-1) < 1.0)
        assert ok[V].mean() >= 0.98, (name, ok[V].mean())  # measured 99.5-99.8 %
