"""The bundled data in data/synthetic still match what the code produces (issue 2)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitfit import io
from gaitfit.app.analyze import analyze_path
from gaitfit.model.patterns import PATTERNS

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "data" / "synthetic"
sys.path.insert(0, str(REPO / "scripts"))
import make_synthetic  # noqa: E402


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("synthetic")
    from gaitfit.app.cli import main

    for name in PATTERNS:
        assert main(make_synthetic.synth_args(name, out)) == 0
    return out


@pytest.mark.parametrize("name", PATTERNS)
def test_bundled_walker_matches_code(name, regenerated):
    a = io.read_trajectory(DATA / f"{name}.csv")
    b = io.read_trajectory(regenerated / f"{name}.csv")
    assert a.units == "mm" and a.n_frames == 140
    np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-5)
    ta = json.loads((DATA / f"{name}.truth.json").read_text())
    tb = json.loads((regenerated / f"{name}.truth.json").read_text())
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
        assert ta["indices"][k] == pytest.approx(tb["indices"][k], rel=1e-12)
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        assert ta["indices"][part] == pytest.approx(tb["indices"][part], rel=1e-12)
    q, r = (float(v) for v in name.split("-"))
    assert ta["indices"]["torsion_ratio"] == pytest.approx(r)
    assert ta["indices"]["shoulder_hip_ratio"] == pytest.approx(q)


@pytest.mark.parametrize("name", ["1.10-4.00", "0.98-0.25"])
def test_bundled_walker_analyses_back_to_truth(name):
    res = analyze_path(DATA / f"{name}.csv")
    truth = json.loads((DATA / f"{name}.truth.json").read_text())["indices"]
    assert res["cm"]["value"] == pytest.approx(truth["cm"], abs=1e-3)
    assert res["torsion_ratio"]["value"] == pytest.approx(truth["torsion_ratio"], rel=0.01)
    assert res["fit"]["converged"] and res["fit"]["units"] == "mm"
