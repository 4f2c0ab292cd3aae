"""The flexible 3D analysis model against the model-free estimate on real walks (issue 13).

Every CMU walk converges with Cm, the torsion ratio and both yaws reported; on the plain
walks (not the 131_01 odd walk) the fit agrees with :func:`gaitfit.direct.direct_indices`
on the same frames (an outside, model-free reference): Cm within 0.01, the yaws within
0.5 deg, and the torsion ratio within 10 % on every plain walk (issue 13's acceptance;
02_01's shoulder yaw is 1 deg, where 0.1 deg is 10 %: met since the 3D fit weights the
limbs 0.1, docs/conventions.md "Limb weight in 3D").
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
_SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "real_data_table.py"

pytestmark = pytest.mark.skipif(
    not (EXTERNAL / "cmu-mocap" / "02_01.c3d").exists(), reason="external data not present"
)


def _load_script():
    spec = importlib.util.spec_from_file_location("real_data_table_gait", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


RD = _load_script()
PLAIN = tuple(f for f in RD.CMU if "131_01" not in f)


_CACHE: dict = {}

# the known gaps (issue 13 acceptance not yet met), strict: they fail loudly once fixed.
# None today: 35_01 (torsion 1.74 for 1.27), 16_58 (1.51 for 1.29) and 02_01 (hip yaw
# 0.8 deg low) agree since the yaws are read about the walking direction and the hip
# line has its constant roll and yaw (torso_c); 02_01's torsion (0.10 for 0.15) since the
# limbs weigh 0.1 in 3D; 131_01's Cm is reported (docs/real_data.md), and its torsion
# ratio with its stderr
GAP_REPORT: dict = {}
GAP_AGREE: dict = {}


def _res(rel):
    if rel not in _CACHE:
        _CACHE[rel] = RD.analyse(rel)
    return _CACHE[rel]


def _cases(files, gaps):
    return [
        pytest.param(f, marks=pytest.mark.xfail(strict=True, reason=gaps[f])) if f in gaps else f
        for f in files
    ]


@pytest.mark.timeout(900)
@pytest.mark.parametrize("rel", _cases(RD.CMU, GAP_REPORT))
def test_every_cmu_walk_reports_the_indices(rel):
    res = _res(rel)
    assert res["fit"]["converged"], rel
    for path in (
        ("cm",),
        ("torsion_ratio",),
        ("shoulder_rotation_deg", "y"),
        ("hip_rotation_deg", "y"),
    ):
        assert RD.value(res, path) is not None, (rel, path, res["warnings"])


@pytest.mark.timeout(900)
@pytest.mark.parametrize("rel", _cases(PLAIN, GAP_AGREE))
def test_plain_walks_agree_with_the_direct_estimate(rel):
    res = _res(rel)
    d = res["direct"]
    assert "error" not in d, (rel, d)
    assert not any("the walker turns" in w for w in res["warnings"]), rel  # 1-9 deg turns
    assert abs(RD.value(res, ("cm",)) - RD.value(d, ("cm",))) < 0.01, rel
    ys = RD.value(res, ("shoulder_rotation_deg", "y"))
    yh = RD.value(res, ("hip_rotation_deg", "y"))
    ds = RD.value(d, ("shoulder_rotation_deg", "y"))
    dh = RD.value(d, ("hip_rotation_deg", "y"))
    assert abs(ys - ds) < 0.5, (rel, ys, ds)
    assert abs(yh - dh) < 0.5, (rel, yh, dh)
    tr, dtr = RD.value(res, ("torsion_ratio",)), RD.value(d, ("torsion_ratio",))
    assert abs(tr / dtr - 1) < 0.10, (rel, tr, dtr)


@pytest.mark.timeout(900)
def test_odd_walk_reports_the_ratio_with_an_honest_stderr():
    """131_01 (start-walk-stop, lag-1 r = 0.95) need not match, but its torsion ratio is
    reported with a finite stderr, a disagreement with the direct estimate beyond 2
    combined stderr is said in a warning (none hidden), and the weak-ratio warning appears
    exactly when the hip yaw is not resolved from zero (docs/conventions.md, "A weak hip
    yaw in 3D"; with every joint weighted alike its hip yaw read 12.7 +- 17 deg, with the
    limbs weighted 0.1 it is resolved; the warning's own test is synthetic,
    tests/fitting/test_fit.py::test_a_weak_hip_yaw_in_3d_reports_the_ratio_and_says_so)."""
    from gaitfit.app.analyze import analyze_path

    res = analyze_path(EXTERNAL / "cmu-mocap" / "131_01.bvh")  # as `gaitfit analyze`
    tr, yh = res["torsion_ratio"], res["hip_rotation_deg"]["y"]
    assert tr["value"] is not None and tr["stderr"] is not None and tr["stderr"] > 0
    assert yh["value"] > 0
    weak = [w for w in res["warnings"] if "is not resolved from zero" in w]
    if yh["stderr"] > yh["value"]:
        assert len(weak) == 1 and f"{yh['value']:.1f} +- {yh['stderr']:.1f} deg" in weak[0]
    else:
        assert not weak, weak
    d = res["direct"]["torsion_ratio"]
    apart = abs(tr["value"] - d["value"]) / (tr["stderr"] ** 2 + d["stderr"] ** 2) ** 0.5
    said = [w for w in res["warnings"] if "disagree on the torsion ratio" in w]
    # within 2 combined stderr, or the disagreement said (measured: 0.64 +- 0.40 against
    # 1.47 +- 0.04, 2.1 apart, warned; the fit's period is 1.25 s, the direct one's 1.07)
    assert apart < 2 or said, (tr, d, res["warnings"])
    assert bool(said) == (apart > 2), (apart, said)


def _load_bound():
    spec = importlib.util.spec_from_file_location(
        "residual_bound", _SCRIPT.with_name("residual_bound.py")
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.timeout(900)
def test_02_01_residual_against_the_periodic_bound():
    """The issue's 8 mm / lag-1 0.6 on 02_01.c3d against what any periodic model can reach
    (scripts/residual_bound.py, docs/conventions.md): every coordinate free, 12 harmonics
    and a cubic drift leave 9.3 mm at lag-1 0.98, so the bound is above the target.  The
    articulated fit must stay above the bound (it is a bound), on all joints and on the
    head, shoulders and hips.  With the limbs weighted 0.1 (docs/conventions.md, "Limb
    weight in 3D") it follows the torso points closer than the unit-weight fit did (9.5
    mm) and the limbs less: measured 13.9 mm on all joints (1.50x the bound; 12.4 mm
    with every joint alike) and 8.3 mm on the torso points (1.95x their bound of 4.3)."""
    import numpy as np

    from gaitfit.core.trajectory import JOINT_INDEX
    from gaitfit.fitting import fit
    from gaitfit.io import read_mocap

    tr, _ = read_mocap(EXTERNAL / "cmu-mocap" / "02_01.c3d")
    res = _res("cmu-mocap/02_01.c3d")
    period = RD.value(res, ("period_s",))
    X, t = np.asarray(tr.canonical().positions, float), np.asarray(tr.times, float)
    bound = _load_bound().periodic_bound
    rms_b, lag1_b = bound(X, t, period, 3)
    assert 8.0 < rms_b < 10.5 and lag1_b > 0.9, (rms_b, lag1_b)
    rms = res["fit"]["rms_residual"]
    assert rms_b < rms < 1.6 * rms_b, (rms, rms_b)
    torso = [JOINT_INDEX[k] for k in ("head", "r_shoulder", "l_shoulder", "r_hip", "l_hip")]
    rms_bt, _ = bound(X[:, torso], t, period, 3)
    fitted = fit(tr)
    assert fitted.rms_residual == pytest.approx(rms, rel=1e-6)  # the same fit as the CLI's
    err = np.linalg.norm(fitted.predicted[:, torso] - X[:, torso], axis=-1)
    rms_t = float(np.sqrt(np.nanmean(err**2)))
    assert rms_bt < rms_t < min(2.1 * rms_bt, 9.0), (rms_t, rms_bt)
