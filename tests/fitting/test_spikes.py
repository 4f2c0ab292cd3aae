"""Gross glitches in 3D data (a bad frame, a joint thrown metres away) are left out.

Found by a sweep: one frame of CMU 07_01 shifted by 50 m made the 3D fit stop
unconverged with Cm null, and one head sample at 1e5 m made Cm null; the direct estimate
was unaffected.  :func:`gaitfit.fitting.window.drop_spikes` must find exactly the
glitches, nothing on clean synthetic or real recordings.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gaitfit.fitting as F
from gaitfit import io
from gaitfit.core.trajectory import JOINT_INDEX
from gaitfit.fitting.window import SPIKE_HEIGHTS, drop_spikes
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize
from gaitfit.results import warning_texts

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
REAL = [
    *(DATA / "cmu-mocap" / f for f in ("02_01.c3d", "07_01.bvh", "39_10.bvh", "35_01.amc")),
    *(DATA / "kinectgait" / f"Person{n}_walk1.txt" for n in ("002", "011")),
]


def _walker(fps=60.0):
    p = pattern("1.10-4.00", torso_length=500.0)
    return p, synthesize(p, fps=fps, cycles=6, units="mm")


def test_glitches_found_exactly():
    _, tr = _walker()
    pos = np.array(tr.positions)
    pos[40] += [50_000.0, 0.0, 0.0]  # a frame of garbage: every joint
    pos[90, JOINT_INDEX["head"]] = 1e8  # one joint thrown away
    pos[130:133, JOINT_INDEX["l_wrist"]] += [0.0, 3000.0, 0.0]  # a 3-frame marker swap
    pos[200, JOINT_INDEX["r_knee"]] = np.nan  # missing stays missing
    out, n, f = drop_spikes(tr.with_positions(pos))
    gone = np.isnan(np.asarray(out.positions)).any(-1) & ~np.isnan(pos).any(-1)
    expect = np.zeros_like(gone)
    expect[40] = True
    expect[90, JOINT_INDEX["head"]] = True
    expect[130:133, JOINT_INDEX["l_wrist"]] = True
    np.testing.assert_array_equal(gone, expect)
    assert (n, f) == (13 + 1 + 3, 5)


@pytest.mark.parametrize("fps", [24.0, 120.0])
def test_clean_walker_untouched(fps):
    _, tr = _walker(fps)
    out, n, f = drop_spikes(tr)
    assert (n, f) == (0, 0) and out is tr


@pytest.mark.parametrize("path", REAL, ids=lambda p: p.name)
def test_real_recordings_untouched(path):
    if not path.exists():
        pytest.skip(f"{path} not checked out")
    tr = io.read_trajectory(path)
    assert drop_spikes(tr)[1:] == (0, 0), f"threshold {SPIKE_HEIGHTS} figure heights"


def test_fit_with_a_bad_frame_converges_and_says_so():
    p, tr = _walker()
    pos = np.array(tr.positions)
    pos[100] += [50_000.0, 0.0, 0.0]
    res = F.fit(tr.with_positions(pos))
    assert res.converged
    assert res.indices["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
    assert any(
        "glitches left out of the fit: 13 joint positions in 1 frame" in w
        for w in warning_texts(res)
    )


def test_2d_tracks_glitch_left_out_before_the_fit():
    """Found by a sweep: one head sample 3000 px off in the tracks of a rendered CMU walk
    left the 2D fit unconverged (rms 47 px, torsion ratio 0.62 for 0.76)."""
    from gaitfit import Trajectory
    from gaitfit.fitting import diagnostics as dg
    from gaitfit.fitting.driver import build_problem
    from gaitfit.model.camera import Camera, project

    _, tr = _walker()
    xy = np.array(project(Camera(azimuth_deg=45.0), np.asarray(tr.positions) / 500.0))
    xy[150, JOINT_INDEX["head"], 0] += 3000.0
    img = Trajectory.from_array(xy, fps=tr.fps, units="px", coords="image")
    pb = build_problem(img)
    assert dg.Spikes(1, 1) in pb.diagnostics
    assert int(np.sum(np.asarray(pb.data.w))) == int(np.isfinite(xy).all(-1).sum()) - 1
