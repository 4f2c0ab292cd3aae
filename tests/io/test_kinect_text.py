"""KinectGait text written under a decimal-comma locale (``Head;0,0709;0,906;2,885``).

Found by a sweep: such a file was refused ("a coordinate is not a number"); KinectGait
comes from a Brazilian lab, where Windows writes decimal commas.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit.errors import GaitfitError
from gaitfit.io import read_kinect

NAMES = (
    "Head Shoulder-Center Shoulder-Right Shoulder-Left Elbow-Right Elbow-Left Wrist-Right "
    "Wrist-Left Hand-Right Hand-Left Spine Hip-centro Hip-Right Hip-Left Knee-Right "
    "Knee-Left Ankle-Right Ankle-Left Foot-Right Foot-Left"
).split()


def _text(xyz, comma: bool) -> str:
    lines = []
    for frame in xyz:
        for name, p in zip(NAMES, frame, strict=True):
            vals = [f"{v:.6f}".replace(".", "," if comma else ".") for v in p]
            lines.append(";".join([name, *vals]))
    return "\r\n".join(lines) + "\r\n"


def test_decimal_commas_read_as_points(tmp_path):
    xyz = np.random.default_rng(0).uniform(-1.0, 3.0, (4, len(NAMES), 3))
    (tmp_path / "dot.txt").write_text(_text(xyz, comma=False), newline="")
    (tmp_path / "comma.txt").write_text(_text(xyz, comma=True), newline="")
    a, b = read_kinect(tmp_path / "dot.txt"), read_kinect(tmp_path / "comma.txt")
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_allclose(a.joint("r_knee"), xyz[:, NAMES.index("Knee-Right")], atol=1e-6)


def test_a_word_is_still_not_a_number(tmp_path):
    text = _text(np.zeros((2, len(NAMES), 3)) + 1.5, comma=True).replace("1,5", "x,y", 1)
    (tmp_path / "bad.txt").write_text(text)
    with pytest.raises(GaitfitError, match="a coordinate is not a number"):
        read_kinect(tmp_path / "bad.txt")
