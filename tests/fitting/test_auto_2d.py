"""The default 2D fit (issue 14 item 3): the thesis model, then the flexible one held by
the population prior, kept only where the thesis model leaves time-correlated misfit
(``driver.flexible_wins``); the yaws and the torsion ratio reported with their stderr
unless the hip yaw is not resolved from zero even with the view held."""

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
