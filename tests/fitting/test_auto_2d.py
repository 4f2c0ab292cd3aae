"""The default 2D fit (issue 14 item 3): the thesis model, then the flexible one held by
the population prior, kept only where the thesis model leaves time-correlated misfit
(``driver.flexible_wins``); the yaws and the torsion ratio reported with their stderr,
a hip yaw not resolved from zero even with the view held with a warning (WeakRatio)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitfit.core.trajectory import Trajectory
from gaitfit.fitting import FitOptions, fit
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external" / "cmu-mocap"
needs_data = pytest.mark.skipif(not (CMU / "07_01.bvh").exists(), reason="CMU data not present")


def _image(t3, az, noise=0.5, seed=None):
    from gaitfit.model.camera import Camera
    from gaitfit.video.render import render_truth

    truth = render_truth(t3, Camera(azimuth_deg=az, image_size=(640, 480)))
    pos = np.asarray(truth.positions, float)
    rng = np.random.default_rng(int(az) if seed is None else seed)
    pos = pos + rng.normal(scale=noise, size=pos.shape)
    return Trajectory(positions=pos, times=t3.times, fps=t3.fps, units="px", coords="image")


def _cmu(name):
    import warnings

    from gaitfit.io import read_trajectory

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the BVH reference pose
        t3 = read_trajectory(CMU / name).canonical()
    return Trajectory(
        positions=np.asarray(t3.positions)[::4], times=np.asarray(t3.times)[::4],
        fps=t3.fps / 4, units=t3.units, coords=t3.coords,
    )  # fmt: skip


def test_a_thesis_walker_keeps_the_thesis_model():
    """White residuals: nothing for the flexible leaves to explain."""
    t3 = synthesize(pattern("1.10-4.00"), fps=30.0, cycles=3.0).canonical()
    res = fit(_image(t3, 45.0, noise=0.5, seed=3))
    assert res.extra["model_2d"] == "thesis"
    assert res.extra["autocorr"] < 0.5
    assert res.indices["torsion_ratio"]["value"] == pytest.approx(4.0, rel=0.1)


@needs_data
def test_a_real_walk_gets_the_flexible_model_and_its_torsion():
    """07_01 at 45 deg (exact projection, 0.5 px, 30 fps), the view given, the population
    prior built without 07_01 (leave-one-out): the flexible model is chosen and the
    torsion ratio lands within 15 % of the model-free 3D value (the thesis model alone:
    0.57, -26 %; docs/video_validation.md)."""
    from gaitfit.direct import direct_indices

    t3 = _cmu("07_01.bvh")
    ref = direct_indices(t3)["torsion_ratio"]["value"]
    opts = FitOptions(population_exclude=("07_01",))
    res = fit(_image(t3, 45.0), azimuth_deg=45.0, elevation_deg=0.0, options=opts)
    assert res.extra["model_2d"] == "flexible"
    tr = res.indices["torsion_ratio"]
    assert tr["value"] == pytest.approx(ref, rel=0.15)
    assert abs(tr["value"] - ref) < 2 * tr["stderr"]
    thesis = fit(
        _image(t3, 45.0),
        azimuth_deg=45.0,
        elevation_deg=0.0,
        options=FitOptions(population_prior=False),
    )
    assert thesis.extra["model_2d"] == "thesis"
    assert abs(thesis.indices["torsion_ratio"]["value"] / ref - 1) > 0.15


@needs_data
def test_a_small_torsion_is_reported_with_its_stderr_not_withheld():
    """02_01's shoulders barely counter-rotate (3D: 1.0 deg, torsion 0.15): the 2D fit's
    shoulder yaw stderr exceeds the value, yet the hip yaw is resolved, so the ratio is
    information (value +- stderr, within 2 stderr of the 3D value), not null."""
    from gaitfit.direct import direct_indices

    t3 = _cmu("02_01.c3d")
    ref = direct_indices(t3)
    opts = FitOptions(population_exclude=("02_01",))
    res = fit(_image(t3, 45.0), azimuth_deg=45.0, elevation_deg=0.0, options=opts)
    tr, sy = res.indices["torsion_ratio"], res.indices["shoulder_rotation_deg"]["y"]
    assert tr["value"] is not None and sy["value"] is not None
    assert abs(tr["value"] - ref["torsion_ratio"]["value"]) < 2 * tr["stderr"]
    assert not any("torsion ratio not identifiable" in str(d) for d in res.diagnostics)


def test_unseen_joint_rule():
    """One hip (or shoulder) seen in < 10 % of the frames, its partner in >= 50 %, and
    time-correlated residuals: flagged; white residuals (the model follows the walker)
    or both seen: not."""
    from gaitfit.core.trajectory import JOINT_INDEX
    from gaitfit.fitting.uncertainty import unseen_joint

    valid = np.ones((100, 13), bool)
    assert unseen_joint(valid, 0.9) is None
    valid[:, JOINT_INDEX["l_hip"]] = False
    valid[:5, JOINT_INDEX["l_hip"]] = True
    u = unseen_joint(valid, 0.7)
    assert u.joint == "l_hip" and u.part == "hip" and u.seen == pytest.approx(0.05)
    assert unseen_joint(valid, 0.3) is None  # the model follows the walker
    valid[:, JOINT_INDEX["r_hip"]] = False  # both hips unseen: RotationBlind's case
    assert unseen_joint(valid, 0.7) is None
    valid[:, :] = True
    valid[:, JOINT_INDEX["r_shoulder"]] = False
    assert unseen_joint(valid, 0.7).part == "shoulder"


@needs_data
def test_a_real_walk_whose_far_hip_is_always_hidden_withholds_the_hip_indices():
    """07_01 at 45 deg with the renderer's depth occlusion: the left hip is hidden in
    every frame.  The flexible model then read hip yaw 12.2 +- 2.4 deg for 6.0 (Cm
    0.619 +- 0.013 for 0.649): the hip indices, Cm and the torsion ratio are withheld
    with the joint named; the shoulder yaw (both shoulders seen) is still reported."""
    from gaitfit.model.camera import Camera
    from gaitfit.results import warning_texts
    from gaitfit.video.render import render_truth

    t3 = _cmu("07_01.bvh")
    truth = render_truth(t3, Camera(azimuth_deg=45.0, image_size=(640, 480)), occlusion="depth")
    pos = np.asarray(truth.positions, float)
    pos = pos + np.random.default_rng(45).normal(scale=0.5, size=pos.shape)
    pos[~np.asarray(truth.visible)] = np.nan
    img = Trajectory(positions=pos, times=t3.times, fps=t3.fps, units="px", coords="image")
    opts = FitOptions(population_exclude=("07_01",))
    res = fit(img, azimuth_deg=45.0, elevation_deg=0.0, options=opts)
    assert res.indices["torsion_ratio"]["value"] is None and res.indices["cm"]["value"] is None
    assert res.indices["hip_rotation_deg"]["y"]["value"] is None
    assert res.indices["shoulder_rotation_deg"]["y"]["value"] is not None
    assert any("left hip was seen in 0 %" in w for w in warning_texts(res))


def test_a_weak_hip_yaw_in_2d_reports_the_ratio_with_its_stderr_and_says_so():
    """A hip yaw of 0.2 deg under 5 px of noise, the view given: the hip yaw is not
    resolved from zero, so the torsion ratio (truth 6.5 / 0.2 = 32.5) is weakly
    determined. It is reported with its stderr and the WeakRatio warning (issue 13 item
    4, as in 3D), not withheld; the yaw itself is covered by its stderr."""
    import dataclasses

    from gaitfit.fitting.diagnostics import WeakRatio

    p0 = pattern("1.10-4.00")
    h = np.asarray(p0.hip_rotation_deg, float).copy()
    h[1] = 0.2
    t3 = synthesize(dataclasses.replace(p0, hip_rotation_deg=h), fps=30.0, cycles=3.0)
    res = fit(_image(t3.canonical(), 45.0, noise=5.0, seed=5), azimuth_deg=45.0, elevation_deg=0.0)
    tr, hy = res.indices["torsion_ratio"], res.indices["hip_rotation_deg"]["y"]
    assert tr["value"] is not None and np.isfinite(tr["stderr"]) and tr["stderr"] > 0
    assert hy["stderr"] > hy["value"] > 0  # the premise: not resolved from zero
    assert abs(hy["value"] - 0.2) < 2 * hy["stderr"]
    assert any(isinstance(d, WeakRatio) for d in res.diagnostics)


def test_a_thesis_walker_keeps_its_statistical_stderr():
    """White residuals: no model error is added (``fit.model_error`` false), the stderr
    is the fit's own."""
    t3 = synthesize(pattern("1.10-4.00"), fps=30.0, cycles=3.0).canonical()
    res = fit(_image(t3, 45.0, noise=0.5, seed=3))
    assert res.extra["model_error"] is False
    stat = res.extra["stderr_statistical"]
    assert res.indices["cm"]["stderr"] == stat["cm"]
    assert res.indices["hip_rotation_deg"]["y"]["stderr"] == stat["hip_rotation_deg.y"]


def test_widen_adds_the_model_error_in_quadrature():
    from gaitfit.fitting.model_error import widen

    e = lambda v, s: {"value": v, "stderr": s}  # noqa: E731
    ind = {
        "cm": e(0.6, 0.003),
        "shoulder_hip_ratio": e(None, None),
        "period_s": e(1.1, 0.004),
        "torsion_ratio": e(0.5, 0.1),
        "shoulder_rotation_deg": {"x": e(1.0, 0.3), "y": e(3.0, 0.4), "z": e(2.0, None)},
        "hip_rotation_deg": {"x": e(1.0, 0.3), "y": e(6.0, 0.8), "z": e(None, None)},
    }
    out = widen(ind, {"cm": 0.004, "hip_rotation_deg.y": 0.6, "torsion_ratio_rel": 0.2})
    assert out["cm"]["stderr"] == pytest.approx(0.005)  # 3-4-5
    assert out["hip_rotation_deg"]["y"]["stderr"] == pytest.approx(1.0)
    assert out["torsion_ratio"]["stderr"] == pytest.approx(np.hypot(0.1, 0.2 * 0.5))
    assert out["period_s"] == ind["period_s"]  # no sigma given: unchanged
    assert out["shoulder_hip_ratio"] == {"value": None, "stderr": None}  # withheld stays
    assert out["shoulder_rotation_deg"]["z"] == {"value": 2.0, "stderr": None}
    assert ind["cm"]["stderr"] == 0.003  # the input is not changed


@needs_data
@pytest.mark.parametrize(
    "az, given, path",
    [(150.0, True, "cm"), (45.0, False, "hip_rotation_deg.y")],
)
def test_a_strangers_real_walk_gets_the_model_error(az, given, path):
    """02_01 (exact projection, 1 px), the population prior built without it: its
    shoulder line is 5 deg off square (docs/conventions.md), which one view cannot see.
    At 150 deg, view given, the statistical stderr put the 3D Cm 2.7 stderr away; with
    the view fitted at 45 deg, the hip yaw 4.8.  With the model error (``cot a`` for the
    widths, a constant for a fitted view's yaws; scripts/make_model_error.py) both lie
    within 2."""
    from gaitfit.direct import direct_indices
    from gaitfit.fitting.model_error import entry_at

    t3 = _cmu("02_01.c3d")
    ref = direct_indices(t3)
    opts = FitOptions(population_exclude=("02_01",))
    kw = {"azimuth_deg": az, "elevation_deg": 0.0} if given else {"azimuth_hint": az}
    res = fit(_image(t3, az, noise=1.0), options=opts, **kw)
    assert res.extra["model_error"] is True
    stat = res.extra["stderr_statistical"][path]
    got, truth = entry_at(res.indices, path), entry_at(ref, path)["value"]
    err = abs(got["value"] - truth)
    assert err > 2.5 * stat  # the statistical stderr alone: confidently wrong
    assert got["stderr"] > stat and err < 2 * got["stderr"]


def test_model_error_terms_follow_the_width_law():
    """The Cm term grows as cot(azimuth) (a line off square widens by psi_0 cot a), and
    a given view adds nothing to the yaws."""
    from gaitfit.fitting.model_error import sigma_at

    s30, s45, s60 = (sigma_at(a, True)["cm"] for a in (30.0, 45.0, 60.0))
    assert s30 / s45 == pytest.approx(np.sqrt(3.0), rel=1e-6) and s60 < s45 < s30
    assert sigma_at(45.0, True)["hip_rotation_deg.y"] == 0.0
    assert sigma_at(45.0, False)["hip_rotation_deg.y"] > 1.0
    a, b = sigma_at(-135.0, False), sigma_at(45.0, False)  # |cot|: the four quadrants
    assert a.keys() == b.keys() and all(a[k] == pytest.approx(b[k], rel=1e-12) for k in a)


def test_the_table_says_when_the_stderr_includes_the_model_error():
    from gaitfit.app.analyze import format_table

    e = {"value": 0.6, "stderr": 0.01}
    rot = {a: e for a in "xyz"}
    r = {"input": "walk.mp4", "cm": e, "torsion_ratio": e, "shoulder_hip_ratio": e,
         "period_s": e, "cutting_torsion_deg": e, "shoulder_rotation_deg": rot,
         "hip_rotation_deg": rot, "warnings": [],
         "fit": {"converged": True, "rms_residual": 0.2, "units": "px", "frames": 86,
                 "iterations": 40, "model_error": True}}  # fmt: skip
    assert "model error of a real walker" in format_table([r])
    r["fit"]["model_error"] = False
    assert "model error" not in format_table([r])
