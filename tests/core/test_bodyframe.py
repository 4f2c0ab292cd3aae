"""The body frame (gaitfit.core.bodyframe) against independent computations.

A thesis walker (x forward, y up, z right; gaitfit.model.walker) is turned by a known
heading and tilted into another frame with scipy's ``Rotation``; its up, lateral, forward
and heading must come back.  The period is checked against the truth and a Lomb-Scargle
periodogram (scipy), the phase against the synthesized ``WalkerParams.phase``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lombscargle
from scipy.spatial.transform import Rotation

from gaitfit.core import bodyframe as bf
from gaitfit.core.trajectory import JOINT_INDEX, Trajectory
from gaitfit.errors import GaitfitError
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

FPS = 60.0
#: the model's body world frame y up -> data z up (a C3D-like frame): +90 deg about x
Y_TO_Z_UP = Rotation.from_euler("x", 90, degrees=True)
ATOL = 1e-4  # rad (0.006 deg)


def _walker(name="1.10-4.00", *, period=1.13, phase=0.0, cycles=4.0, times=None):
    params = pattern(name).replace(period_s=period, phase=phase)
    return synthesize(params, fps=FPS, cycles=cycles, times=times)


def _in_frame(traj: Trajectory, rot: Rotation) -> Trajectory:
    """``traj`` with every position rotated by ``rot`` (scipy, active rotation)."""
    p = np.array(traj.positions, float)
    q = rot.apply(p.reshape(-1, 3)).reshape(p.shape)
    return traj.with_positions(q)


def _circ(a, b, period=1.0):
    """Signed circular difference a - b on a circle of ``period``."""
    return (a - b + 0.5 * period) % period - 0.5 * period


@pytest.mark.parametrize("psi_deg", [0.0, 37.0, -120.0, 179.0])
def test_turned_and_tilted_walker_gives_back_its_frame(psi_deg):
    tr = _walker()
    rot = Y_TO_Z_UP * Rotation.from_euler("y", psi_deg, degrees=True)
    data = _in_frame(tr, rot)
    up = bf.up_vector(data)
    np.testing.assert_allclose(up, [0, 0, 1], atol=0)
    R = rot.as_matrix()
    # ATOL: what is left of the torso's yaw wobble (+-3 deg) in a mean over 271 frames,
    # not a whole number of frames per cycle: measured 3e-5
    np.testing.assert_allclose(bf.lateral_axis(data), R[:, 2], atol=ATOL)
    np.testing.assert_allclose(bf.forward_axis(data), R[:, 0], atol=ATOL)
    # heading: about +z from +x, right-hand rule; y-rotation by psi turns +x by psi about y
    assert abs(_circ(bf.heading(data), math.radians(psi_deg), 2 * math.pi)) < ATOL
    frame = bf.body_frame(data)
    np.testing.assert_allclose(frame.axes, R, atol=ATOL)
    np.testing.assert_allclose(frame.axes.T @ frame.axes, np.eye(3), atol=1e-12)
    assert np.linalg.det(frame.axes) == pytest.approx(1.0, abs=1e-12)
    assert frame.lateral_from == "pairs"
    assert frame.period_s == pytest.approx(1.13, rel=0.01)


def test_tilted_up_not_on_an_axis():
    """A frame tilted 12 deg off the vertical: with ``up=`` given, lateral and forward are
    horizontal about that up and equal the rotated body axes."""
    tr = _walker()
    rot = Rotation.from_rotvec([0.12, 0.0, 0.17]) * Rotation.from_euler("y", 25, degrees=True)
    data = _in_frame(tr, rot)
    R = rot.as_matrix()
    true_up = R[:, 1]
    # the snapped up is the nearest coordinate axis, as before
    np.testing.assert_array_equal(bf.up_vector(data), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(
        bf.body_axis(data) / np.linalg.norm(bf.body_axis(data)) @ true_up, 1.0, atol=0.01
    )
    lat = bf.lateral_axis(data, up=true_up)
    np.testing.assert_allclose(lat, R[:, 2], atol=ATOL)
    np.testing.assert_allclose(bf.forward_axis(data, up=true_up), R[:, 0], atol=ATOL)
    assert abs(lat @ true_up) < 1e-12


def test_heading_series_follows_a_turning_walk():
    """Each frame turned by psi(t) = psi0 + w t about up: the per-frame heading is psi(t)
    plus the torso's yaw wobble, which averages out over each cycle."""
    period, cycles = 1.0, 6.0
    tr = _walker(period=period, cycles=cycles)
    t = np.asarray(tr.times)
    psi = math.radians(170.0) + math.radians(40.0) * t  # 40 deg per cycle, crosses +-180
    p = np.array(tr.positions, float)
    q = np.stack([Rotation.from_euler("y", a).apply(p[i]) for i, a in enumerate(psi)], 0)
    data = tr.with_positions(q)
    h = bf.heading_series(data)
    assert h.shape == t.shape and np.all(np.isfinite(h))
    expected = psi - psi[0] + _circ(psi[0], 0.0, 2 * math.pi)  # first value in (-pi, pi]
    err = h - expected
    assert np.max(np.abs(err)) < math.radians(5)  # wobble only
    n = int(round(period * FPS))
    cyc = err[: (len(err) // n) * n].reshape(-1, n).mean(1)  # one-cycle means
    np.testing.assert_allclose(cyc, 0.0, atol=math.radians(0.05))
    slope = np.polyfit(t, h, 1)[0]
    assert slope == pytest.approx(math.radians(40.0), rel=1e-3)


def _lomb_scargle_period(x, t):
    ok = np.isfinite(x)
    f = np.linspace(0.3, 2.5, 20001)  # Hz
    pw = lombscargle(t[ok], x[ok] - x[ok].mean(), 2 * np.pi * f)
    return 1.0 / f[np.argmax(pw)]


@pytest.mark.parametrize("period", [0.83, 1.13, 1.6])
def test_period_against_truth_and_lomb_scargle(period):
    tr = _walker("0.98-0.25", period=period, cycles=5.0, phase=0.3)
    data = _in_frame(tr, Y_TO_Z_UP * Rotation.from_euler("y", 63, degrees=True))
    p = np.array(data.positions)
    sep = (p[:, JOINT_INDEX["r_ankle"]] - p[:, JOINT_INDEX["l_ankle"]]) @ bf.forward_axis(data)
    ls = _lomb_scargle_period(sep, np.asarray(data.times))
    assert ls == pytest.approx(period, rel=2e-3)
    # the autocorrelation estimate: measured +0.62 % on every clean walker (lag-overlap
    # normalisation and the parabolic peak), kept as it is (the fits start from it)
    est = bf.estimate_period(data)
    assert est == pytest.approx(ls, rel=0.01)
    # 10 % of the samples missing: measured within 2.2 %
    rng = np.random.default_rng(3)
    p[rng.random(p.shape[:2]) < 0.1] = np.nan
    assert bf.estimate_period(data.with_positions(p)) == pytest.approx(period, rel=0.03)


def test_phase_against_the_synthesized_phase_and_an_fft():
    """gait_phase is the phase of the first harmonic of the forward ankle separation: an
    FFT over whole cycles gives the same number; minus the true phase it is one constant
    (Table 3's stride peaks 0.06 cycle after frame 1), in any frame, for any start
    phase and for a time axis that does not start at 0."""
    period = 1.0  # 60 frames per cycle: 4 cycles are exactly 240 FFT samples
    offs = []
    for phase in (0.0, 0.2, 0.55, 0.8):
        tr = _walker(period=period, phase=phase)
        p = np.asarray(tr.positions)
        sep = p[:, JOINT_INDEX["r_ankle"], 0] - p[:, JOINT_INDEX["l_ankle"], 0]
        assert len(sep) == 240
        fft_phase = (np.angle(np.fft.rfft(sep)[4]) / (2 * np.pi)) % 1.0
        for rot in (Rotation.identity(), Y_TO_Z_UP * Rotation.from_euler("y", -75, degrees=True)):
            est = bf.gait_phase(_in_frame(tr, rot), period)
            assert abs(_circ(est, fft_phase)) < 1e-3
            offs.append(_circ(est, phase))
    late = _walker(period=1.13, phase=0.35, times=7.3 + np.arange(240) / FPS)
    offs.append(_circ(bf.gait_phase(late, 1.13), 0.35))
    offs = np.array(offs)
    assert np.max(np.abs(offs)) < 0.08
    np.testing.assert_allclose(offs, offs[0], atol=2e-3)
    # 2D side view (x forward, y up)
    tr = _walker(period=period, phase=0.55)
    side = Trajectory.from_array(np.asarray(tr.positions)[..., :2], fps=FPS)
    assert abs(_circ(bf.gait_phase(side, period, up=1), 0.55) - offs[0]) < 2e-3
    # walking the other way (image x flipped) gives the same phase
    flipped = side.with_positions(np.asarray(side.positions) * np.array([-1.0, 1.0]))
    assert abs(_circ(bf.gait_phase(flipped, period, up=1), 0.55) - offs[0]) < 2e-3


def test_body_frame_falls_back_on_travel_without_pairs():
    tr = _walker()
    rot = Y_TO_Z_UP * Rotation.from_euler("y", 30, degrees=True)
    p = np.array(_in_frame(tr, rot).positions)
    for _, b in bf.LIMB_PAIRS:
        p[:, JOINT_INDEX[b]] = np.nan  # only right joints, head and wrists left
    data = tr.with_positions(p)
    with pytest.raises(GaitfitError, match="lateral direction"):
        bf.lateral_axis(data, up=2)
    frame = bf.body_frame(p, up=2)  # an array without fps: no period, no phase
    assert frame.lateral_from == "travel"
    assert frame.period_s is None and frame.phase is None
    R = rot.as_matrix()
    assert frame.forward @ R[:, 0] > math.cos(math.radians(2))
    assert frame.heading == pytest.approx(math.radians(30), abs=math.radians(2))


def test_errors_are_gaitfit_errors():
    tr = _walker()
    flat = Trajectory.from_array(np.asarray(tr.positions)[..., :2], fps=FPS)
    with pytest.raises(GaitfitError, match="3D"):
        bf.lateral_series(flat)
    with pytest.raises(GaitfitError, match="fps"):
        bf.gait_phase(np.asarray(tr.positions), 1.1)
    with pytest.raises(GaitfitError, match="period"):
        bf.gait_phase(tr, 0.0)
    with pytest.raises(GaitfitError, match="shape"):
        bf.positions_array(np.zeros((5, 12, 3)))


def test_heading_zero_is_horizontal():
    for up in ([0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0], [0, 0, -1.0]):
        e0 = bf.heading_zero(np.array(up))
        assert abs(e0 @ up) < 1e-12 and np.linalg.norm(e0) == pytest.approx(1.0)


EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
CMU_WALKS = ["02_01.c3d", "07_01.bvh", "08_02.bvh", "16_58.bvh", "35_01.amc", "39_10.bvh"]


def _movavg(x, w):
    return np.convolve(x, np.ones(w) / w, mode="same")


@pytest.mark.skipif(not EXTERNAL.is_dir(), reason=f"{EXTERNAL} is not checked out")
@pytest.mark.parametrize("name", CMU_WALKS)
def test_real_straight_walks(name):
    """CMU walks (Z-up C3D in mm, Y-up BVH/AMC in m): the forward axis is the direction
    of travel, the per-frame heading follows the pelvis path's tangent (both smoothed
    over one cycle; measured 0.4-3.9 deg median), and the period agrees with a
    Lomb-Scargle periodogram of the forward ankle separation (measured within 1.7 %
    on these 2.3-2.8 cycle recordings)."""
    from gaitfit import io

    tr = io.read_trajectory(EXTERNAL / "cmu-mocap" / name)
    p = np.asarray(tr.positions, float)
    frame = bf.body_frame(tr)
    assert frame.lateral_from == "pairs"
    assert frame.forward @ bf.travel_direction(tr) > 0.99
    # heading vs the path tangent
    w = int(round(frame.period_s * tr.fps))
    pel = 0.5 * (p[:, JOINT_INDEX["r_hip"]] + p[:, JOINT_INDEX["l_hip"]])
    v = np.stack([_movavg(c, w) for c in np.gradient(pel, axis=0).T], -1)
    e0 = bf.heading_zero(frame.up)
    tangent = np.arctan2(v @ np.cross(frame.up, e0), v @ e0)
    h = _movavg(frame.heading_series, w)
    d = np.degrees(_circ(h - tangent, 0.0, 2 * math.pi))[w:-w]
    assert np.median(np.abs(d)) < 5.0
    # the period against Lomb-Scargle
    sep = (p[:, JOINT_INDEX["r_ankle"]] - p[:, JOINT_INDEX["l_ankle"]]) @ frame.forward
    ls = _lomb_scargle_period(sep, np.asarray(tr.times))
    assert frame.period_s == pytest.approx(ls, rel=0.03)
    assert 0.9 < frame.period_s < 1.3


def test_sideways_share_tells_a_forward_walk_from_a_sideways_skeleton():
    """A thesis walker swings its legs fore and aft (share ~0) in any frame; the same
    walker with its torso turned 90 deg about the vertical (the legs now swing along the
    shoulder and hip lines, as the KinectGait skeletons do) gives a share near 1."""
    tr = _walker()
    assert bf.sideways_share(tr) < 0.01
    assert (
        bf.sideways_share(_in_frame(tr, Y_TO_Z_UP * Rotation.from_euler("y", 37, degrees=True)))
        < 0.01
    )
    p = np.array(tr.positions, float)
    torso = [JOINT_INDEX[j] for j in ("r_shoulder", "l_shoulder", "r_hip", "l_hip")]
    pel = 0.5 * (p[:, JOINT_INDEX["r_hip"]] + p[:, JOINT_INDEX["l_hip"]])
    turn = Rotation.from_euler("y", 90, degrees=True)
    q = p.copy()
    for j in torso:
        q[:, j] = pel + turn.apply(p[:, j] - pel)
    assert bf.sideways_share(tr.with_positions(q)) > 0.9
    # too few frames with both ankles: undetermined, not a number
    q[4:, JOINT_INDEX["l_ankle"]] = np.nan
    assert math.isnan(bf.sideways_share(tr.with_positions(q)))
