"""Real recordings (../shared/data/external): every file fits; C3D residual; trim stability;
Kinect by sex without over-claiming.  Fits are shared through module-scoped fixtures."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
_SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "real_data_table.py"

pytestmark = [
    pytest.mark.skipif(
        not (EXTERNAL / "cmu-mocap" / "02_01.c3d").exists(), reason="external data not present"
    ),
    # the first test's setup fits all 13 files (module fixture): a per-test limit, not a
    # speed claim, with room for a parallel worker beside it on 2 cores
    pytest.mark.timeout(2400),
]


def _load_script():
    spec = importlib.util.spec_from_file_location("real_data_table", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


RD = _load_script()
# files whose trim stability is checked (each costs two more fits)
TRIMMED = ("cmu-mocap/02_01.c3d", "cmu-mocap/35_01.amc", "kinectgait/Person002_walk1.txt")


@pytest.fixture(scope="module")
def results():
    return {rel: RD.analyse(rel) for rel in RD.FILES}


@pytest.fixture(scope="module")
def trimmed():
    return {(rel, t): RD.analyse(rel, trim=t) for rel in TRIMMED for t in ("first", "last")}


@pytest.mark.parametrize("rel", RD.FILES)
def test_every_real_file_fits(results, rel):
    r = results[rel]
    assert r["fit"]["converged"], r["warnings"]
    assert math.isfinite(r["fit"]["rms_residual"]) and r["fit"]["rms_residual"] > 0
    assert r["period_s"]["value"] is not None and 0.5 < r["period_s"]["value"] < 2.0
    # every reported value comes with a finite stderr (Cutting's index has none)
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s"):
        e = r[k]
        assert (e["value"] is None) or (e["stderr"] is not None and e["stderr"] >= 0), k
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        for e in r[part].values():
            assert (e["value"] is None) or (e["stderr"] is not None), (part, e)
    assert r["fit"]["units"] == ("mm" if rel.endswith(".c3d") else "m")


def test_cmu_c3d_residual_within_25_mm(results):
    r = results["cmu-mocap/02_01.c3d"]
    assert r["fit"]["units"] == "mm"
    assert r["fit"]["rms_residual"] <= 25.0


def test_kinect_hips_are_not_trusted(results):
    # hip points 7-13 cm apart and jittering: every hip-based index null, with a warning
    for k in RD.KINECT_SEX:
        r = results[f"kinectgait/Person{k}_walk1.txt"]
        assert any("not hip joint centres" in w for w in r["warnings"]), r["warnings"]
        for key in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
            assert r[key]["value"] is None
        assert all(e["value"] is None for e in r["hip_rotation_deg"].values())


def test_sideways_skeletons_are_named(results):
    # the KinectGait skeletons face the sensor while the person walks across it, and CMU
    # 131_01 steps in stylised ways: their legs swing along the shoulder and hip lines
    # (41-67 % of the swing; the steady CMU walks <= 1 %), which the result must say
    side = [f"kinectgait/Person{k}_walk1.txt" for k in RD.KINECT_SEX] + ["cmu-mocap/131_01.bvh"]
    for rel in RD.FILES:
        named = any("not a forward walk" in w for w in results[rel]["warnings"])
        assert named == (rel in side), (rel, results[rel]["warnings"])


def _index_entries(r):
    out = {k: r[k] for k in ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s")}
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        for ax, e in r[part].items():
            out[f"{part}.{ax}"] = e
    return out


@pytest.mark.parametrize("trim", ["first", "last"])
@pytest.mark.parametrize("rel", TRIMMED)
def test_indices_stable_when_10_percent_cut(results, trimmed, rel, trim):
    """|full - trimmed| < sqrt(se_full^2 + se_trimmed^2) for every index both report.

    The combined stderr treats the two fits as independent, which is generous: they share
    90 % of the frames, so their difference has a smaller spread than this.
    """
    full, cut = _index_entries(results[rel]), _index_entries(trimmed[(rel, trim)])
    assert cut["period_s"]["value"] is not None
    compared = 0
    for k, e in full.items():
        c = cut[k]
        if e["value"] is None or c["value"] is None:
            continue
        se = math.hypot(e["stderr"], c["stderr"])
        assert abs(e["value"] - c["value"]) < se, (k, e, c)
        compared += 1
    assert compared >= 2  # Kinect: the period and the shoulder roll only


def _hip_pitch_withheld_with_reason(r):
    return r["hip_rotation_deg"]["z"]["value"] is None and any(
        "hip pitch" in w or "not hip joint centres" in w for w in r["warnings"]
    )


@pytest.mark.parametrize("rel", TRIMMED)
def test_hip_pitch_stable_when_cut(results, trimmed, rel):
    """The hip pitch (a constant pelvic tilt in the model) once moved from -26.5 +- 8.4 to
    -0.7 +- 11.2 deg on 35_01 when the first 10 % was cut: it is identified only through
    second-order terms that the misfit of real walkers drives.  Either the full and the
    cut fits both withhold it, each saying why, or they agree within their stderrs."""
    e = results[rel]["hip_rotation_deg"]["z"]
    for t in ("first", "last"):
        cut = trimmed[(rel, t)]
        c = cut["hip_rotation_deg"]["z"]
        if e["value"] is None or c["value"] is None:
            assert _hip_pitch_withheld_with_reason(results[rel]), results[rel]["warnings"]
            assert _hip_pitch_withheld_with_reason(cut), (t, c, cut["warnings"])
        else:
            assert abs(e["value"] - c["value"]) < math.hypot(e["stderr"], c["stderr"]), (t, e, c)


def test_withheld_hip_pitch_is_explained(results):
    # the 35_01 instability came from the near-degeneracy of hip pitch with body tilt and
    # thigh flexion under time-correlated misfit: the CMU fits say so in so many words
    # (the variance-inflation rule, or, since the 3D limbs weigh 0.1 and pull less on
    # the pelvis, 35_01's stderr of 8.7 deg alone)
    for rel in RD.FILES:
        r = results[rel]
        if r["hip_rotation_deg"]["z"]["value"] is None:
            assert _hip_pitch_withheld_with_reason(r), (rel, r["warnings"])
    for rel in ("cmu-mocap/02_01.c3d", "cmu-mocap/35_01.amc"):
        ws = results[rel]["warnings"]
        assert results[rel]["hip_rotation_deg"]["z"]["value"] is None, rel
        assert any(
            "hip pitch" in w and ("variance inflation" in w or "not identifiable" in w) for w in ws
        ), (rel, ws)


def test_kinect_sex_table_does_not_over_claim(results):
    sep = RD.sex_separation(results)
    names = [s["index"] for s in sep]
    assert "period_s" in names
    per = next(s for s in sep if s["index"] == "period_s")
    assert (per["n_m"], per["n_f"]) == (3, 3)
    for s in sep:
        assert s["n_m"] <= 3 and s["n_f"] <= 3
        if "perm_p" in s:
            # with 3 vs 3 no labelling can be rarer than 2 in 20
            assert s["perm_p"] >= 0.1 - 1e-12
    md = RD.render(results)
    assert "3 vs 3" in md
    assert "nothing here is evidence of a sex difference" in md
    for k in RD.KINECT_SEX:
        assert f"| {k} |" in md
