"""The 2D fit's population prior (issue 14 item 3): built from the real 3D CMU walks by
``scripts/make_population_prior.py``, leave-one-out statistics, used by 2D fits only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitfit.core.trajectory import Trajectory
from gaitfit.fitting import FitOptions, build_problem
from gaitfit.fitting.population import (
    POP_KEYS,
    SD_FLOOR,
    load_population,
    population_stats,
    walk_leaves,
)

CMU = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external" / "cmu-mocap"
needs_data = pytest.mark.skipif(not (CMU / "35_01.amc").exists(), reason="CMU data not present")


def test_file_lists_the_walks_but_not_the_stylised_one():
    walks = load_population()["walks"]
    assert sorted(walks) == ["02_01", "07_01", "08_02", "16_58", "35_01", "39_10"]
    for w in walks.values():
        assert np.shape(w["torso_q"]) == (2, 4) and np.shape(w["torso_h2"]) == (6, 2)
        assert np.shape(w["axial"]) == (2, 3) and np.shape(w["seg_asym"]) == (4,)
        # real walkers: flexible terms of a few degrees, a 3D misfit of a few % of a torso
        assert np.max(np.abs(w["torso_q"])) < 10.0 and 0.005 < w["rms_torso"] < 0.1


def test_leave_one_out_stats_are_the_floored_sample_moments_of_the_others():
    walks = load_population()["walks"]
    st = population_stats(walks, exclude=("08_02",))
    others = [n for n in walks if n != "08_02"]
    for k in POP_KEYS:
        v = np.stack([np.asarray(walks[n][k]) for n in others])
        np.testing.assert_allclose(st[k][0], v.mean(0), atol=1e-12)
        np.testing.assert_allclose(st[k][1], np.maximum(v.std(0, ddof=1), SD_FLOOR[k]))
        assert np.all(st[k][1] >= SD_FLOOR[k])
    full = population_stats(walks)
    assert not np.allclose(full["torso_q"][0], st["torso_q"][0])
    with pytest.raises(ValueError, match="at least 2"):
        population_stats(walks, exclude=tuple(walks)[:-1])


def _image_walk(az=45.0, name="35_01.amc"):
    from gaitfit.io import read_trajectory
    from gaitfit.model.camera import Camera
    from gaitfit.video.render import render_truth

    t3 = read_trajectory(CMU / name).canonical()
    t3 = Trajectory(
        positions=np.asarray(t3.positions)[::4], times=np.asarray(t3.times)[::4], fps=30.0,
        units=t3.units, coords=t3.coords,
    )  # fmt: skip
    truth = render_truth(t3, Camera(azimuth_deg=az, image_size=(640, 480)))
    pos = np.asarray(truth.positions, float)
    pos = pos + np.random.default_rng(int(az)).normal(scale=0.5, size=pos.shape)
    img = Trajectory(positions=pos, times=t3.times, fps=30.0, units="px", coords="image")
    return t3, img


@needs_data
def test_2d_fits_get_the_population_prior_and_3d_fits_do_not():
    t3, img = _image_walk()
    walks = load_population()["walks"]
    loo = FitOptions(population_prior=True, population_exclude=("35_01",))
    pb = build_problem(img, options=loo)
    st = population_stats(walks, exclude=("35_01",))
    for k in POP_KEYS:
        assert k in pb.starts[0]  # the 2D fit uses the flexible model
        np.testing.assert_allclose(pb.prior.pop_mean[k], st[k][0])
    off = build_problem(img)  # the default ("auto") prepares the thesis model first
    assert off.prior.pop_mean is None and "torso_q" not in off.starts[0]
    assert build_problem(t3).prior.pop_mean is None  # 3D: the mean-0 ridge as before


@needs_data
def test_the_file_is_reproduced_by_the_script_for_one_walk():
    """``make_population_prior.py --check`` for one walk (the script refits all six)."""
    from gaitfit.io import read_trajectory

    new = walk_leaves(read_trajectory(CMU / "35_01.amc"))
    old = load_population()["walks"]["35_01"]
    for k in POP_KEYS:
        np.testing.assert_allclose(new[k], old[k], atol=0.05)


@needs_data
def test_a_cmu_walk_at_45_deg_with_a_leave_one_out_prior():
    """07_01 projected at 45 deg (0.5 px, 30 fps), the view given, the prior built
    without 07_01: torsion within 15 % of the model-free 3D value, Cm within 0.01.
    Before this change (the thesis model in 2D) the same fit was 25 % low
    (docs/video_validation.md); the noise is the table's (seed = azimuth)."""
    from gaitfit.direct import direct_indices
    from gaitfit.fitting import fit

    t3, img = _image_walk(45.0, "07_01.bvh")
    ref = direct_indices(t3)
    opts = FitOptions(population_prior=True, population_exclude=("07_01",))
    res = fit(img, azimuth_deg=45.0, elevation_deg=0.0, options=opts)
    tr, cm = res.indices["torsion_ratio"]["value"], res.indices["cm"]["value"]
    assert tr is not None and abs(tr / ref["torsion_ratio"]["value"] - 1.0) < 0.15
    assert abs(cm - ref["cm"]["value"]) < 0.01
