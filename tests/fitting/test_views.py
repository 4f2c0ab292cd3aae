"""Issue 14: the 2D fit over camera views: a known camera, normalised azimuths, honest
degenerate (side / front) views, the 2D period when the ankle separation is flat.

The data are the thesis's walkers projected exactly (orthographic, 110 px per torso)
with Gaussian pixel noise: the truth is the synthesis parameters; the full sweep over
0-180 deg is ``scripts/validate_video.py joints``."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit.core.trajectory import JOINT_INDEX, Trajectory
from gaitfit.errors import GaitfitError
from gaitfit.fitting import diagnostics as dg
from gaitfit.fitting import fit
from gaitfit.fitting.driver import degenerate_view, normalize_azimuth
from gaitfit.fitting.start import period_2d
from gaitfit.model.camera import Camera, project
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.results import result_json

NOISE_PX = 0.5


def _image(name, az, *, seed=0, cycles=3.0):
    params = pattern(name, torso_length=1.0)
    t3 = synthesize(params, fps=30.0, cycles=cycles)
    cam = Camera(azimuth_deg=az, scale=110.0, image_size=(640, 480))
    pos = np.asarray(project(cam, np.asarray(t3.positions)))
    pos = pos + np.random.default_rng(seed).normal(scale=NOISE_PX, size=pos.shape)
    traj = Trajectory(positions=pos, times=t3.times, fps=t3.fps, units="px", coords="image")
    return params, traj


def _within(entry, truth, k):
    assert entry["value"] is not None, entry
    assert abs(entry["value"] - truth) <= k * entry["stderr"], (entry, truth)


def test_normalize_azimuth():
    for a, want in ((329.6, -30.4), (-383.4, -23.4), (180.0, 180.0), (-180.0, 180.0),
                    (540.0, 180.0), (0.0, 0.0), (-0.0, 0.0), (223.8, -136.2)):  # fmt: skip
        assert normalize_azimuth(a) == pytest.approx(want, abs=1e-9)
        assert -180.0 < normalize_azimuth(a) <= 180.0


def test_degenerate_view_names():
    assert degenerate_view(2.0) == "side view"
    assert degenerate_view(-178.0) == "side view"
    assert degenerate_view(88.0) == degenerate_view(-92.0) == "front view"
    assert degenerate_view(30.0) is None and degenerate_view(135.0) is None


@pytest.mark.parametrize("az", [30.0, 135.0])
def test_oblique_views_recover_torsion(az):
    params, traj = _image("1.10-4.00", az, seed=int(az))
    r = result_json(fit(traj))
    _within(r["torsion_ratio"], float(params.torsion_ratio), 2.5)
    assert r["cm"]["value"] == pytest.approx(float(params.cm), abs=0.005)
    got = r["fit"]["azimuth_deg"]
    assert -180.0 < got <= 180.0
    # the view or its depth mirror, normalised (135 may come back as -135)
    assert min(abs(got - az), abs(got + az)) < 3.0
    assert not any("view" in w for w in r["warnings"])


def test_known_camera_is_held_and_conditions_the_covariance():
    params, traj = _image("0.98-0.25", 45.0, seed=3)
    free = fit(traj)
    known = fit(traj, azimuth_deg=45.0, elevation_deg=0.0)
    assert known.extra["azimuth_deg"] == pytest.approx(45.0, abs=1e-5)
    assert known.extra["elevation_deg"] == pytest.approx(0.0, abs=1e-5)
    assert known.extra["view_fixed"] and not free.extra["view_fixed"]
    rk = result_json(known)
    _within(rk["torsion_ratio"], float(params.torsion_ratio), 2.5)
    # knowing the view cannot make the torsion ratio less certain
    assert rk["torsion_ratio"]["stderr"] <= free.indices["torsion_ratio"]["stderr"] * 1.001
    # a given azimuth alone leaves the elevation fitted
    az_only = fit(traj, azimuth_deg=45.0)
    assert az_only.extra["azimuth_deg"] == pytest.approx(45.0, abs=1e-5)
    assert abs(az_only.extra["elevation_deg"]) < 2.0


def test_known_camera_rejects_nonsense():
    _, traj = _image("0.98-0.25", 45.0)
    with pytest.raises(GaitfitError, match="elevation"):
        fit(traj, elevation_deg=89.0)
    with pytest.raises(GaitfitError, match="azimuth"):
        fit(traj, azimuth_deg=float("nan"))


@pytest.mark.parametrize("az,view", [(0.0, "side view"), (90.0, "front view")])
def test_degenerate_views_are_withheld_with_the_confound_named(az, view):
    params, traj = _image("1.10-4.00", az, seed=5)
    res = fit(traj)
    r = result_json(res)
    assert r["torsion_ratio"]["value"] is None
    assert r["shoulder_rotation_deg"]["y"]["value"] is None
    assert r["hip_rotation_deg"]["y"]["value"] is None
    assert any(isinstance(d, dg.DegenerateView) and d.view == view for d in res.diagnostics)
    assert any(view in w for w in r["warnings"])
    # whatever is still reported is not confidently wrong
    if r["cm"]["value"] is not None:
        _within(r["cm"], float(params.cm), 4.0)


def test_side_view_with_merged_ankles_is_analysed():
    """A side-view tracker that reports one blob for both ankles: the ankle separation is
    flat, the period comes from the ankle's motion relative to the hips."""
    params, traj = _image("1.10-4.00", 0.0, seed=2)
    pos = np.array(traj.positions)
    pos[:, JOINT_INDEX["l_ankle"]] = pos[:, JOINT_INDEX["r_ankle"]]
    p = period_2d(pos, traj.fps)
    assert p == pytest.approx(float(params.period_s), rel=0.03)
    res = fit(traj.with_positions(pos))  # analysed, not refused
    assert res.indices["period_s"]["value"] == pytest.approx(float(params.period_s), rel=0.02)


def test_frames_without_joints_leak_no_warnings():
    """A tracker's first frames (nothing detected) and a joint never seen: NaN-aware
    reductions over empty slices must not reach the caller as RuntimeWarnings."""
    import warnings

    params, traj = _image("0.98-0.25", 45.0, seed=4)
    pos = np.array(traj.positions)
    pos[:5] = np.nan
    pos[:, JOINT_INDEX["l_wrist"]] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = fit(traj.with_positions(pos))
    assert res.indices["cm"]["value"] == pytest.approx(float(params.cm), abs=0.01)


def test_a_view_on_the_degenerate_boundary_does_not_flip_with_rounding():
    """A given 75 deg view comes back from the fit within ~1e-11 deg, on either side:
    the boundary (15 deg from the front view) must not depend on which."""
    from gaitfit.fitting.driver import FRONT_VIEW_DEG, SIDE_VIEW_DEG, degenerate_view

    for edge in (90.0 - FRONT_VIEW_DEG, 90.0 + FRONT_VIEW_DEG, SIDE_VIEW_DEG, -SIDE_VIEW_DEG):
        for eps in (-1e-9, 0.0, 1e-9):
            assert degenerate_view(edge + eps) is None, edge + eps
    assert degenerate_view(90.0 - FRONT_VIEW_DEG + 1e-3) == "front view"
    assert degenerate_view(SIDE_VIEW_DEG - 1e-3) == "side view"


@pytest.mark.parametrize("az", [0.0, 180.0])
def test_a_realistic_walker_from_the_side_withholds_its_widths(az):
    """At the side view the shoulder and hip widths lie along the line of sight. A
    realistic walker (``gaitfit.model.realistic``: the flexible 2D model is chosen) read
    Cm 6 % off there with a posterior stderr held by the population prior, covered in 2
    of 14 (scripts/coverage.py); Cm and the size ratio are now withheld with the view
    named, as the thesis model's own stderr test withheld them."""
    from gaitfit.model.realistic import random_walker, realistic_trajectory
    from gaitfit.results import warning_texts
    from gaitfit.video.render import render_truth

    rng = np.random.default_rng(0)
    t3 = realistic_trajectory(random_walker(rng), fps=30.0, duration_s=4.5)
    img = render_truth(t3, Camera(azimuth_deg=az, image_size=(640, 480)))
    pos = np.asarray(img.positions, float) + rng.normal(scale=1.0, size=img.positions.shape)
    obs = Trajectory(positions=pos, times=t3.times, fps=30.0, units="px", coords="image")
    res = fit(obs, azimuth_deg=az, elevation_deg=0.0)
    assert res.indices["cm"]["value"] is None
    assert res.indices["shoulder_hip_ratio"]["value"] is None
    assert res.indices["torsion_ratio"]["value"] is None
    texts = [t for t in warning_texts(res) if "near the side view" in t]
    assert len(texts) == 1 and "Cm and the shoulder/hip size ratio withheld" in texts[0]
