"""The steady-walking window (:func:`gaitfit.fitting.window.steady_window`): standing at
the start and the end of a recording is left out of the fit, in 3D and in an image track
(2D), and a walker that walks throughout keeps every frame, from every view."""

from __future__ import annotations

import warnings

import jax.numpy as jnp
import numpy as np
import pytest

import gaitfit.fitting as F
from gaitfit import Trajectory
from gaitfit.fitting.window import steady_window
from gaitfit.model.camera import Camera, project
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

warnings.simplefilter("ignore")

FPS = 30
STAND = 45  # frames (1.5 s) of standing before and after


def _with_standing(tr: Trajectory, seed=0) -> Trajectory:
    """``tr`` with :data:`STAND` frames of a still pose (its first and last frames, 0.2 %
    of the figure of jitter) before and after the walk."""
    p = np.asarray(tr.positions, float)
    rng = np.random.default_rng(seed)
    size = float(np.ptp(p[0], axis=0).max())
    pre = p[:1] + rng.normal(scale=0.002 * size, size=(STAND,) + p.shape[1:])
    post = p[-1:] + rng.normal(scale=0.002 * size, size=(STAND,) + p.shape[1:])
    pos = np.concatenate([pre, p, post])
    return Trajectory(
        positions=pos,
        times=np.arange(len(pos)) / FPS,
        joints=tr.joints,
        fps=FPS,
        units=tr.units,
        coords=tr.coords,
    )


def _image(tr: Trajectory, az: float, noise_px=0.3, seed=0) -> Trajectory:
    cam = Camera(azimuth_deg=az, scale=110.0, image_size=(640, 480))
    uv = np.asarray(project(cam, jnp.asarray(tr.positions)))
    uv = uv + np.random.default_rng(seed).normal(scale=noise_px, size=uv.shape)
    return Trajectory(positions=uv, times=tr.times, fps=tr.fps, units="px", coords="image")


@pytest.fixture(scope="module")
def walk():
    return synthesize(pattern("1.10-4.00"), fps=FPS, cycles=4)


def test_standing_is_cut_in_3d_and_in_an_image(walk):
    n = walk.n_frames
    stood = _with_standing(walk)
    for tr in (stood, _image(stood, 45.0), _image(stood, 0.0), _image(stood, 90.0)):
        w = steady_window(tr, None, None)
        assert w is not None, tr.dim
        # the walk is kept to within half a cycle (the smoothing of the speed) at each end
        assert abs(w[0] - STAND) <= 0.55 * FPS and abs(w[1] - (STAND + n)) <= 0.55 * FPS, w


@pytest.mark.parametrize("az", [None, 0.0, 45.0, 90.0, 135.0])
def test_a_walk_throughout_keeps_every_frame(walk, az):
    tr = walk if az is None else _image(walk, az)
    assert steady_window(tr, None, None) is None


def test_2d_fit_of_a_track_with_standing_fits_the_walk(walk):
    """The 2D fit leaves the standing out (named in the warnings) and recovers the
    walker as from the walk alone."""
    p = pattern("1.10-4.00")
    res = F.fit(_image(_with_standing(walk), 45.0))
    w = res.extra["window"]
    assert abs(w[0] - STAND) <= 0.55 * FPS
    assert any("longest stretch of steady walking" in s for s in res.warnings)
    assert res.indices["period_s"]["value"] == pytest.approx(float(p.period_s), rel=0.02)
    assert res.indices["torsion_ratio"]["value"] == pytest.approx(4.0, rel=0.1)
    assert res.predicted.shape[0] == walk.n_frames + 2 * STAND
    assert np.all(np.isnan(res.predicted[: w[0]]))
