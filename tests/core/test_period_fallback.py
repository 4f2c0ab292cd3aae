"""The gait period of a recording that lacks an ankle (a marker never placed or never
tracked): the knees' separation, else one ankle's or knee's offset from the hips.

Found by a sweep: 07_01 with its left ankle (or both ankles) left out was refused
("cannot estimate the gait period: the ankles are never both seen") though it fits
perfectly with --period 1.08 (Cm 0.648, as with every joint).
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit.core.bodyframe import estimate_period
from gaitfit.core.trajectory import JOINT_INDEX
from gaitfit.errors import GaitfitError
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize


@pytest.mark.parametrize(
    "gone",
    [(), ("l_ankle",), ("r_ankle",), ("r_ankle", "l_ankle"), ("l_ankle", "r_ankle", "l_knee")],
)
def test_period_without_an_ankle(gone):
    p = pattern("1.10-4.00", torso_length=500.0)
    tr = synthesize(p, fps=60.0, cycles=5, units="mm")
    pos = np.array(tr.positions)
    pos[:, [JOINT_INDEX[j] for j in gone]] = np.nan
    got = estimate_period(tr.with_positions(pos))
    assert got == pytest.approx(float(p.period_s), rel=0.01)


def test_no_leg_joint_says_to_give_the_period():
    tr = synthesize(pattern("1.10-4.00"), fps=60.0, cycles=5)
    pos = np.array(tr.positions)
    pos[:, [JOINT_INDEX[j] for j in ("l_ankle", "r_ankle", "l_knee", "r_knee")]] = np.nan
    with pytest.raises(GaitfitError, match=r"--period SECONDS"):
        estimate_period(tr.with_positions(pos))


@pytest.mark.parametrize("fps", [1.0, 0.12])  # times in frame numbers, in milliseconds
def test_times_not_in_seconds_are_named_as_the_cause(fps):
    """Found by a sweep: a CSV whose time column held frame numbers (fps 1) was refused
    as 'recording too short (316.00 s) to find a gait cycle; need at least 0.8 s'."""
    tr = synthesize(pattern("1.10-4.00"), fps=120.0, cycles=3)
    slow = tr.__class__.from_array(np.asarray(tr.positions), fps=fps)
    with pytest.raises(GaitfitError, match=r"times are in seconds \(not frame numbers"):
        estimate_period(slow)
