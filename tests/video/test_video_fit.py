"""Issue 4 acceptance: torsion index from a 45 deg point-light video, through the tracker."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gaitfit.app.analyze import roundtrip
from gaitfit.model.patterns import PATTERNS

warnings.simplefilter("ignore")


@pytest.fixture(scope="module")
def video_results():
    # render (depth occlusion, sensor noise sd 3 on 8 bits) -> track -> 2D fit
    return {n: roundtrip(n, azimuth=45.0, noise=3.0, cycles=3, seed=7) for n in PATTERNS}


@pytest.mark.parametrize("name", PATTERNS)
def test_45deg_video_indices(video_results, name):
    r = video_results[name]
    est, truth = r["estimate"], r["truth"]
    assert est["fit"]["converged"]
    assert est["torsion_ratio"]["value"] == pytest.approx(truth["torsion_ratio"], rel=0.10)
    assert est["cm"]["value"] == pytest.approx(truth["cm"], abs=0.01)
    # the camera is recovered too (45 deg or its depth mirror)
    assert min(abs(est["fit"]["azimuth_deg"] - 45.0), abs(est["fit"]["azimuth_deg"] + 45.0)) < 5


def _ranks_consistent(truth, est):
    """Every pair with different true values is ordered the same way by the estimates."""
    bad = []
    for a in truth:
        for b in truth:
            if truth[a] < truth[b] - 1e-9 and not est[a] < est[b]:
                bad.append((a, b))
    return bad


def test_45deg_video_ranks_the_nine_patterns(video_results):
    for key in ("torsion_ratio", "cm"):
        truth = {n: r["truth"][key] for n, r in video_results.items()}
        est = {n: r["estimate"][key]["value"] for n, r in video_results.items()}
        assert not _ranks_consistent(truth, est), (key, _ranks_consistent(truth, est))
    # and the spread between the sexes is resolved, not only ordered
    tr = np.array([video_results[n]["estimate"]["torsion_ratio"]["value"] for n in PATTERNS])
    assert tr.max() / tr.min() > 10
