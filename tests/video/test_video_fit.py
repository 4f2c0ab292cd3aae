"""Issue 4 acceptance: torsion index from a 45 deg point-light video, through the tracker."""

from __future__ import annotations

import warnings
from pathlib import Path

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


# ---- issue 14: one code path, other views, no leaked warnings --------------------------
BUNDLED = Path(__file__).resolve().parents[2] / "data" / "synthetic" / "videos"


def _numbers(r):
    out = {k: r[k]["value"] for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s")}
    out["az"] = r["fit"]["azimuth_deg"]
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        out.update({f"{part}.{a}": r[part][a]["value"] for a in "xyz"})
    return out


@pytest.mark.parametrize("name", ["1.10-4.00_az45.mkv", "0.98-1.00_az45.mkv"])
def test_report_and_analyze_agree(tmp_path, monkeypatch, name):
    """``gaitfit report`` and ``gaitfit analyze`` fit a video by the same code path."""
    import gaitfit.app.report as rep
    from gaitfit.app.analyze import analyze_path

    seen = {}
    real = rep.report_html

    def capture(result, plots, **kw):
        seen["result"] = result
        return real(result, plots, **kw)

    monkeypatch.setattr(rep, "report_html", capture)
    vid = BUNDLED / name
    rep.write_report(vid, tmp_path / "r.html")
    a, b = _numbers(analyze_path(vid)), _numbers(seen["result"])
    assert a.keys() == b.keys()
    for k in a:
        if a[k] is None or b[k] is None:
            assert a[k] is b[k], k
        else:
            assert a[k] == pytest.approx(b[k], abs=1e-6, rel=1e-6), k
    assert -180.0 < a["az"] <= 180.0


@pytest.fixture(scope="module")
def view_results():
    out = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name in ("1.10-4.00", "0.98-0.25"):
            for az in (30.0, 135.0, 0.0, 90.0):
                out[name, az] = roundtrip(name, azimuth=az, noise=3.0, cycles=3, seed=7)
    out["caught"] = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    return out


@pytest.mark.parametrize("name", ["1.10-4.00", "0.98-0.25"])
@pytest.mark.parametrize("az", [30.0, 135.0])
def test_oblique_video_views(view_results, name, az):
    r = view_results[name, az]
    est, truth = r["estimate"], r["truth"]
    assert est["torsion_ratio"]["value"] == pytest.approx(truth["torsion_ratio"], rel=0.15)
    assert est["cm"]["value"] == pytest.approx(truth["cm"], abs=0.01)
    assert -180.0 < est["fit"]["azimuth_deg"] <= 180.0


@pytest.mark.parametrize("name", ["1.10-4.00", "0.98-0.25"])
@pytest.mark.parametrize("az,view", [(0.0, "side view"), (90.0, "front view")])
def test_degenerate_video_views_not_confidently_wrong(view_results, name, az, view):
    """Side and front views are analysed (no "ankles do not move"); the torsion ratio is
    either within 3 stderr of the truth or withheld with the confound named."""
    est, truth = view_results[name, az]["estimate"], view_results[name, az]["truth"]
    tr = est["torsion_ratio"]
    if tr["value"] is None:
        assert any(view in w or "not identifiable" in w for w in est["warnings"])
    else:
        assert abs(tr["value"] - truth["torsion_ratio"]) <= 3 * tr["stderr"]
    if est["cm"]["value"] is not None:
        assert abs(est["cm"]["value"] - truth["cm"]) <= max(3 * est["cm"]["stderr"], 0.01)


def test_no_runtime_warnings_leak(view_results):
    assert not view_results["caught"], [str(w.message) for w in view_results["caught"]]
