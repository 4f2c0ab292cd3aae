"""Front or back quarter from the feet's loop (``gaitfit.video.heading``), checked on
real mocap projected exactly (not on our templates), and its use by the labeller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitfit import io as gio
from gaitfit.core.trajectory import Trajectory
from gaitfit.model.camera import Camera
from gaitfit.video.heading import loop_direction_test, template_loop_area
from gaitfit.video.render import render_truth
from gaitfit.video.template import template2d, template3d

CMU = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "external" / "cmu-mocap"
if not CMU.is_dir():  # a worktree beside the main checkout
    CMU = Path("/work/shared/data/external/cmu-mocap")
WALKS = ("02_01.c3d", "07_01.bvh", "08_02.bvh", "16_58.bvh", "35_01.amc", "39_10.bvh")


def _walk(name, every=4):
    raw = gio.read_trajectory(CMU / name)
    return Trajectory.from_array(
        np.asarray(raw.canonical().positions)[::every], fps=raw.fps / every, units=raw.units
    )


def test_template_loops_run_opposite_ways_in_the_two_quarters():
    """The template at ``180 - az`` is the mirror image of that at ``az`` (of its
    mirrored walker, half a cycle on: the real walk's areas alike to 10 %): its loop runs the other way
    round; the thesis walker's loop has the real walk's sign, 12x smaller (it barely
    lifts its feet)."""
    for az in (15.0, 30.0, 45.0, 60.0, 75.0):
        for kind in ("thesis", "real"):
            a = template_loop_area(template2d(az, template3d(kind)))
            b = template_loop_area(template2d(180.0 - az, template3d(kind)))
            assert a > 0 > b, (az, kind, a, b)
            if kind == "real":
                assert np.isclose(a, -b, rtol=0.1), (az, a, b)
    real = template_loop_area(template2d(30.0, template3d("real")))
    thesis = template_loop_area(template2d(30.0, template3d("thesis")))
    assert 8 < real / thesis < 20


@pytest.mark.skipif(not CMU.is_dir(), reason="shared/data/external not present")
@pytest.mark.parametrize("name", WALKS)
def test_real_walks_loop_the_templates_way(name):
    """Each real walk's ankles, projected exactly at 30-60 deg with 3 px noise (2-3 gait
    cycles at 30 fps), loop the way the template does at the true view, significantly
    (p < 0.01); played backwards, the other way.  The sign comes from the mocap, not
    from our model."""
    tr = _walk(name)
    rng = np.random.default_rng(0)
    for az in (30.0, 45.0, 60.0):
        P = render_truth(tr, Camera(azimuth_deg=az, image_size=(640, 480))).positions
        P = P + rng.normal(0.0, 3.0, P.shape)
        period = tr.fps * 1.1  # about a second a cycle; the labeller passes its own
        m, p = loop_direction_test(P, period)
        want = np.sign(template_loop_area(template2d(az, template3d("real"))))
        assert np.sign(m) == want and p < 0.01, (name, az, m, p)
        mb, pb = loop_direction_test(P[::-1], period)
        assert np.sign(mb) == -want and pb < 0.01, (name, az, mb, pb)


def test_loop_test_needs_enough_of_the_feet():
    """No ankles, or too short a video, is no evidence: ``(0, 1)``; a still figure
    (noise only) is not significant."""
    P = np.full((90, 13, 2), np.nan)
    assert loop_direction_test(P, 30.0) == (0.0, 1.0)
    P = np.random.default_rng(1).normal(0.0, 3.0, (8, 13, 2))
    assert loop_direction_test(P, 30.0) == (0.0, 1.0)
    ps = [
        loop_direction_test(np.random.default_rng(s).normal(0.0, 3.0, (90, 13, 2)), 30.0)[1]
        for s in range(40)
    ]
    assert np.mean(np.asarray(ps) < 0.01) <= 0.1
