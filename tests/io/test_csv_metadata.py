"""Trajectory CSVs as users write them: a byte-order mark, a bad ``# fps:`` line.

Found by a sweep: Excel's "CSV UTF-8" (a BOM before the first line) was refused with
"first column must be 'time', got '\\ufeff# units: m'"; ``# fps: abc``, ``0`` and ``nan``
ended as internal errors (ValueError, ZeroDivisionError) in ``gaitfit analyze``.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitfit import Trajectory, io
from gaitfit.errors import GaitfitError
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize


@pytest.fixture
def csv_text(tmp_path):
    tr = synthesize(pattern("1.10-4.00", torso_length=500.0), fps=50.0, cycles=2, units="mm")
    p = tmp_path / "w.csv"
    io.write_trajectory(p, tr)
    text = p.read_text()
    assert "# fps: 50" in text
    return tr, text


def test_byte_order_mark_is_read(tmp_path, csv_text):
    tr, text = csv_text
    p = tmp_path / "bom.csv"
    p.write_text(text, encoding="utf-8-sig")
    got = io.read_trajectory(p)
    assert got.fps == 50.0 and got.units == "mm"
    np.testing.assert_allclose(got.positions, tr.positions, rtol=1e-8)  # 9 digits written


@pytest.mark.parametrize("bad", ["abc", "0", "-50", "nan", "inf", ""])
def test_bad_fps_line_is_a_clear_error(tmp_path, csv_text, bad):
    """A GaitfitError (the CLI's one 'gaitfit: error:' line), not a ValueError."""
    _, text = csv_text
    p = tmp_path / "fps.csv"
    p.write_text(text.replace("# fps: 50", f"# fps: {bad}"))
    with pytest.raises(GaitfitError, match="must be a positive number of frames per second"):
        io.read_trajectory(p)


def test_2d_tracks_without_a_coords_line_are_image_coordinates(tmp_path):
    """Found by a sweep: ``gaitfit track`` output with its ``#`` lines removed (as another
    tracker writes pixels) was read as world coordinates, y up: the walker stood on its
    head and the fit ended at elevation 90 deg, Cm 0.71 for a 0.65 walker."""
    from gaitfit.model.camera import Camera, project

    tr = synthesize(pattern("1.10-4.00"), fps=30.0, cycles=2)
    xy = np.asarray(project(Camera(azimuth_deg=45.0), np.asarray(tr.positions)))
    img = Trajectory.from_array(xy, fps=30.0, units="px", coords="image")
    lines = [ln for ln in _csv(tmp_path / "t.csv", img).splitlines() if not ln.startswith("#")]
    (tmp_path / "bare.csv").write_text("\n".join(lines) + "\n")
    assert io.read_trajectory(tmp_path / "bare.csv").coords == "image"
    up = img.with_positions(np.asarray(img.positions) * [1.0, -1.0])  # y up: world
    lines = [ln for ln in _csv(tmp_path / "u.csv", up).splitlines() if not ln.startswith("#")]
    (tmp_path / "bare_up.csv").write_text("\n".join(lines) + "\n")
    assert io.read_trajectory(tmp_path / "bare_up.csv").coords == "world"
    # a coords line is obeyed as written
    (tmp_path / "said.csv").write_text("# coords: world\n" + "\n".join(lines) + "\n")
    assert io.read_trajectory(tmp_path / "said.csv").coords == "world"


def _csv(path, traj) -> str:
    io.write_trajectory(path, traj)
    return path.read_text()


@pytest.mark.parametrize("fps", [0.0, float("nan"), -5.0])
def test_npz_with_a_bad_fps_is_a_clear_error(tmp_path, fps):
    # an NPZ's fps of 0 or NaN went on to an internal error, as the CSV's "# fps:" had
    from gaitfit.io import read_trajectory

    p = tmp_path / "w.npz"
    np.savez(p, positions=np.random.default_rng(0).random((40, 13, 3)), fps=np.array(fps))
    with pytest.raises(GaitfitError, match="positive number of frames per second"):
        read_trajectory(p)
