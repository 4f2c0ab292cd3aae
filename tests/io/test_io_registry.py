"""The format registry (gaitfit.io.FORMATS): one table, READERS/WRITERS its read-only
views, every writer read back by the reader of the same row."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from gaitfit import io
from gaitfit.core.trajectory import JOINTS, Trajectory
from gaitfit.errors import GaitfitError


def test_readers_and_writers_are_views_of_formats():
    suffixes = [f.suffix for f in io.FORMATS]
    assert len(suffixes) == len(set(suffixes))
    assert all(s.startswith(".") and s == s.lower() for s in suffixes)
    assert dict(io.READERS) == {f.suffix: f.read for f in io.FORMATS if f.read}
    assert dict(io.WRITERS) == {f.suffix: f.write for f in io.FORMATS if f.write}
    assert set(io.READERS) == {".csv", ".npz", ".c3d", ".trc", ".bvh", ".amc", ".txt"}
    assert set(io.WRITERS) == {".csv", ".npz", ".c3d", ".trc"}
    with pytest.raises(TypeError):
        io.READERS[".xyz"] = io.read_csv  # the table is built in one place only


def test_format_modules_register_nothing():
    """No format module touches the registry (no import-for-side-effect): only
    ``gaitfit/io/__init__.py`` names READERS / WRITERS."""
    folder = Path(io.__file__).parent
    for path in sorted(folder.glob("_*.py")):
        if path.name == "__init__.py":
            continue
        names = {
            n.id if isinstance(n, ast.Name) else n.name
            for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Name | ast.alias)
        }
        assert not names & {"READERS", "WRITERS", "FORMATS"}, path.name


@pytest.mark.parametrize("suffix", sorted(io.WRITERS))
def test_every_writer_reads_back(tmp_path, suffix):
    rng = np.random.default_rng(0)
    pos = rng.normal(500.0, 100.0, (12, 13, 3))
    pos[3, 4] = np.nan
    tr = Trajectory.from_array(pos, fps=50.0, joints=JOINTS, units="mm")
    path = tmp_path / f"w{suffix}"
    io.write_trajectory(path, tr)
    back = io.read_trajectory(path)
    assert back.n_frames == 12 and back.joints == JOINTS
    np.testing.assert_allclose(back.positions, tr.positions, rtol=1e-5, atol=1e-3)


def test_unknown_suffix_lists_the_registry(tmp_path):
    p = tmp_path / "a.xyz"
    p.write_text("x")
    with pytest.raises(GaitfitError, match=r"\.amc, \.bvh, \.c3d, \.csv, \.npz, \.trc, \.txt"):
        io.read_trajectory(p)
    with pytest.raises(GaitfitError, match=r"\.c3d, \.csv, \.npz, \.trc"):
        io.write_trajectory(p, Trajectory.from_array(np.zeros((3, 13, 3))))
