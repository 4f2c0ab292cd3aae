"""The direct, model-free 3D estimator (gaitfit.direct) against walkers of known parameters,
its bootstrap stderr against the truth, and real CMU walks against the independent
measurement in ../shared/data/external/README.md."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from gaitfit.core.trajectory import Trajectory
from gaitfit.direct import (
    direct_indices,
    direct_series,
    harmonic_amplitude,
    hip_points_unreliable,
    refine_period,
)
from gaitfit.errors import GaitfitError
from gaitfit.io import read_trajectory
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"
TORSO_MM = 500.0
# body world frame (x forward, y up, z right) -> a z-up lab frame
Y_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _rot(axis: int, deg: float) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i] = R[j, j] = c
    R[i, j], R[j, i] = -s, s
    return R


def _walker(name: str, *, cycles=3.3, fps=60.0, **kw):
    P = pattern(name, torso_length=TORSO_MM, **kw)
    return P, synthesize(P, fps=fps, cycles=cycles, units="mm")


def _lab(tr: Trajectory, R: np.ndarray, offset=(1234.0, -567.0, 89.0)) -> Trajectory:
    """A rigid copy in another lab frame (rows of R are the new axes)."""
    return tr.with_positions(np.asarray(tr.positions) @ R.T + np.asarray(offset))


def _arc(tr: Trajectory, turn_deg: float) -> Trajectory:
    """The straight walk bent onto a left-turning arc of ``turn_deg`` in total: each frame
    is moved rigidly (rotation about the vertical, body frame y) so that its forward axis
    follows the arc's tangent; the walker's own angles are unchanged."""
    p = np.asarray(tr.positions)
    hip_x = 0.5 * (p[:, 7, 0] + p[:, 8, 0])
    t = np.asarray(tr.times)
    xc = np.polyval(np.polyfit(t, hip_x, 1), t)  # uniform forward progress
    rho = (xc[-1] - xc[0]) / np.radians(turn_deg)
    th = (xc - xc[0]) / rho
    out = np.empty_like(p)
    for k in range(len(t)):
        c, s = np.cos(th[k]), np.sin(th[k])
        Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        local = p[k] - np.array([xc[k], 0.0, 0.0])
        arc = np.array([rho * np.sin(th[k]), 0.0, -rho * (1 - np.cos(th[k]))])
        out[k] = local @ Ry.T + arc
    return tr.with_positions(out)


def _check_exact(d, P, *, tol_deg=0.1):
    sh, hp = np.asarray(P.shoulder_rotation_deg), np.asarray(P.hip_rotation_deg)
    for part, truth in (("shoulder_rotation_deg", sh), ("hip_rotation_deg", hp)):
        for i, ax in enumerate("xy"):
            got = d[part][ax]["value"]
            assert abs(got - truth[i]) < tol_deg, (part, ax, got, truth[i])
    assert abs(d["torsion_ratio"]["value"] / float(P.torsion_ratio) - 1) < 0.01
    assert abs(d["cm"]["value"] - float(P.cm)) < 1e-3
    assert abs(d["shoulder_hip_ratio"]["value"] - float(P.shoulder_hip_ratio)) < 1e-3
    assert abs(d["period_s"]["value"] - float(P.period_s)) < 1e-3
    # the constant leans of the torso circles are not measured directly (module docstring)
    assert d["shoulder_rotation_deg"]["z"]["value"] is None
    assert d["hip_rotation_deg"]["z"]["value"] is None
    assert abs(abs(d["yaw_phase_deg"]["value"]) - 180.0) < 1.0  # counter-rotation


@pytest.mark.parametrize("name", ["1.10-4.00", "0.98-0.25", "1.04-1.00", "table2-female"])
def test_thesis_walkers_read_back_their_parameters(name):
    P, tr = _walker(name)
    _check_exact(direct_indices(tr, n_boot=0), P)


def test_turned_tilted_z_up_and_turning_walker():
    """mm, z-up lab frame, turned 35 deg and tilted 8 deg (the lab's axes not level), and
    a walker turning 40 deg over four cycles: still within 0.1 deg."""
    P, tr = _walker("1.10-4.00", cycles=4.2)
    R = _rot(0, 8.0) @ _rot(2, 35.0) @ Y_TO_Z_UP
    _check_exact(direct_indices(_lab(tr, R), n_boot=0), P)
    turning = _lab(_arc(tr, 40.0), _rot(2, -70.0) @ Y_TO_Z_UP)
    d = direct_indices(turning, n_boot=0)
    _check_exact(d, P)
    # without the local heading (a fixed one) the turn would leak into the yaw: the
    # whole-trial heading change is far larger than the hip yaw
    assert 40.0 > 10 * float(np.asarray(P.hip_rotation_deg)[1])


def test_treadmill_walker_gets_a_constant_heading():
    """A walker who does not travel (forward progress removed) gets the constant heading
    perpendicular to the mean shoulder and hip lines, with a warning; still within 0.1
    deg."""
    P, tr = _walker("0.98-0.25")
    p = np.asarray(tr.positions).copy()
    t = np.asarray(tr.times)
    hip_x = 0.5 * (p[:, 7, 0] + p[:, 8, 0])
    p[..., 0] -= np.polyval(np.polyfit(t, hip_x, 1), t)[:, None]
    d = direct_indices(_lab(tr.with_positions(p), _rot(2, 20.0) @ Y_TO_Z_UP), n_boot=0)
    assert any("treadmill" in w for w in d["warnings"])
    _check_exact(d, P)


def test_bootstrap_stderr_covers_the_truth():
    """50 noisy walkers (8 cycles, 4 mm noise on every joint): the truth lies within one
    bootstrap stderr about 68 % of the time and within two about 95 %."""
    P, tr = _walker("1.04-1.00", cycles=8.0, fps=50.0)
    pos = np.asarray(tr.positions)
    truth = {
        "sy": float(np.asarray(P.shoulder_rotation_deg)[1]),
        "hy": float(np.asarray(P.hip_rotation_deg)[1]),
        "tr": float(P.torsion_ratio),
    }
    z = {k: [] for k in truth}
    for seed in range(50):
        rng = np.random.default_rng(1000 + seed)
        noisy = tr.with_positions(pos + rng.normal(0.0, 4.0, pos.shape))
        d = direct_indices(noisy, period_s=float(P.period_s), n_boot=200, seed=seed)
        for k, e in (
            ("sy", d["shoulder_rotation_deg"]["y"]),
            ("hy", d["hip_rotation_deg"]["y"]),
            ("tr", d["torsion_ratio"]),
        ):
            z[k].append((e["value"] - truth[k]) / e["stderr"])
    for k, v in z.items():
        v = np.abs(np.asarray(v))
        within1, within2 = np.mean(v < 1), np.mean(v < 2)
        assert 0.5 <= within1 <= 0.86, (k, within1)
        assert within2 >= 0.86, (k, within2)


def test_estimated_period_and_its_stderr():
    """20 noisy walkers, period estimated: its cycle-bootstrap stderr covers the truth
    (measured: 90 % within one stderr, all within two)."""
    P, tr = _walker("1.04-1.00", cycles=8.0, fps=50.0)
    pos, T = np.asarray(tr.positions), float(P.period_s)
    z = []
    for seed in range(20):
        rng = np.random.default_rng(1000 + seed)
        e = direct_indices(tr.with_positions(pos + rng.normal(0, 4.0, pos.shape)), seed=seed)
        z.append(abs(e["period_s"]["value"] - T) / e["period_s"]["stderr"])
    z = np.asarray(z)
    assert np.mean(z < 1) >= 0.5 and np.mean(z < 2) >= 0.85, z
    assert direct_indices(tr, period_s=T, n_boot=0)["period_s"]["stderr"] is None


def test_refine_period_against_known_period():
    t = np.arange(400) / 60.0
    T = 1.137
    y = 3 * np.sin(2 * np.pi * t / T) + 0.5 * np.cos(4 * np.pi * t / T + 0.3) + 0.01 * t
    assert abs(refine_period(t, y, 1.10) - T) < 1e-5


def test_kinect_hips_withheld_and_2d_rejected():
    """Hip points 0.2 torso apart that jitter (a Kinect skeleton) carry no hip index."""
    P, tr = _walker("1.10-4.00")
    p = np.asarray(tr.positions).copy()
    mid = 0.5 * (p[:, 7] + p[:, 8])
    rng = np.random.default_rng(3)
    half = np.array([0.0, 0.0, 0.1 * TORSO_MM]) + rng.normal(0, 0.03 * TORSO_MM, (len(p), 3))
    p[:, 7], p[:, 8] = mid + half, mid - half
    bad = tr.with_positions(p)
    assert hip_points_unreliable(bad) is not None
    assert hip_points_unreliable(tr) is None
    d = direct_indices(bad, n_boot=20)
    assert d["hip_rotation_deg"]["y"]["value"] is None and d["torsion_ratio"]["value"] is None
    assert d["cm"]["value"] is None
    assert abs(d["shoulder_rotation_deg"]["y"]["value"] - 6.504) < 0.3
    assert any("not hip joint centres" in w for w in d["warnings"])
    nohip = np.asarray(tr.positions).copy()
    nohip[:, 7:9] = np.nan  # hips never seen
    d = direct_indices(tr.with_positions(nohip), n_boot=20)
    assert d["hip_rotation_deg"]["x"]["value"] is None and d["cm"]["value"] is None
    assert abs(d["shoulder_rotation_deg"]["y"]["value"] - 6.504) < 0.1
    flat = Trajectory.from_array(np.asarray(tr.positions)[..., :2], fps=60.0)
    with pytest.raises(GaitfitError, match="3D"):
        direct_indices(flat)
    with pytest.raises(GaitfitError, match="cycle"):
        direct_indices(tr.slice(0, 40), period_s=float(P.period_s))


_CMU = EXTERNAL / "cmu-mocap"
# the external README's independent measurement: shoulder yaw, hip yaw, torsion ratio
_README = {
    "35_01.amc": (3.88, 3.21, 1.21),
    "07_01.bvh": (4.52, 6.04, 0.75),
    "08_02.bvh": (1.71, 7.25, 0.24),
    "02_01.c3d": (0.97, 6.86, 0.14),
}


@pytest.mark.skipif(not (_CMU / "35_01.amc").exists(), reason="external data not present")
@pytest.mark.parametrize("name", sorted(_README))
def test_real_cmu_walks_match_the_independent_measurement(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = read_trajectory(_CMU / name)
    d = direct_indices(tr, n_boot=50)
    sy, hy, r = _README[name]
    assert abs(d["shoulder_rotation_deg"]["y"]["value"] - sy) < 0.25
    assert abs(d["hip_rotation_deg"]["y"]["value"] - hy) < 0.25
    assert abs(d["torsion_ratio"]["value"] - r) < 0.1 * max(r, 0.5)
    assert 0.6 < d["cm"]["value"] < 0.7  # joint-centre widths: shoulders ~2x the hips
    assert d["cm_widths"] == "joint-centre"
    assert d["hip_rotation_deg"]["y"]["stderr"] > 0


def test_angle_signs_follow_the_model():
    """Signs of gaitfit.model: at phase 0 the hip yaw is +A_hy (right hip forward) and the
    shoulder yaw -A_sy; at phase 1/4 the hip roll is +A_hx (right hip up)."""
    P, tr = _walker("1.10-4.00")
    R = _rot(2, 20.0) @ Y_TO_Z_UP
    ser = direct_series(_lab(tr, R), period_s=float(P.period_s), up=2)
    sh, hp = np.asarray(P.shoulder_rotation_deg), np.asarray(P.hip_rotation_deg)
    assert abs(ser["hip"][0, 1] - hp[1]) < 0.02 and abs(ser["shoulder"][0, 1] + sh[1]) < 0.02
    k = int(round(0.25 * float(P.period_s) * tr.fps))
    t = np.asarray(tr.times)[k] / float(P.period_s)
    assert abs(ser["hip"][k, 0] - hp[0] * np.sin(2 * np.pi * t)) < 0.02


def _loop_bootstrap(tr, n_boot, seed, period_s=None):
    """The cycle bootstrap written as a plain loop, one ``numpy.linalg.lstsq`` per
    regression and resample (the vectorised estimator must give the same numbers)."""
    ser = direct_series(tr, period_s=period_s)
    t, T = np.asarray(tr.times), ser["period_s"]
    nb = max(int(np.floor(np.ptp(t) / T + 1e-9)), 1)
    blocks = np.minimum(np.floor((t - t[0]) / T + 1e-9).astype(int), nb - 1)
    trend = int(min(3, np.ptp(t) / T // 2))
    rng = np.random.default_rng(seed)

    def cost(w, Tp):
        ok = np.isfinite(ser["ankle_separation"]) & (w > 0)
        tt, yy, ww = t[ok], ser["ankle_separation"][ok], w[ok]
        x = 2 * (tt - tt.min()) / (tt.max() - tt.min()) - 1
        om = 2 * np.pi / Tp
        A = np.column_stack(
            [np.polynomial.legendre.legvander(x, 3)]
            + [f(k * om * tt) for k in range(1, 5) for f in (np.cos, np.sin)]
        )
        c, *_ = np.linalg.lstsq(A * np.sqrt(ww)[:, None], yy * np.sqrt(ww), rcond=None)
        return float(np.sum(ww * (A @ c - yy) ** 2))

    out = {"sy": [], "hy": [], "hx": [], "period": []}
    for _ in range(n_boot):
        w = np.bincount(rng.integers(0, nb, nb), minlength=nb).astype(float)[blocks]
        amp = {
            k: harmonic_amplitude(t, ser[part][:, ax], T, trend_deg=trend, weights=w)["amp1"]
            for k, part, ax in (("sy", "shoulder", 1), ("hy", "hip", 1), ("hx", "hip", 0))
        }
        for k, v in amp.items():
            out[k].append(v)
        h = 0.004 * T
        cm, c0, cp = (cost(w, T + j * h) for j in (-1, 0, 1))
        den = cm - 2 * c0 + cp
        step = 0.5 * h * (cm - cp) / den if den > 0 else np.inf
        out["period"].append(T + step if abs(step) <= 5 * h else np.nan)
    se = {}
    for k, v in out.items():  # a stderr only where most resamples gave a value
        v = np.asarray(v)[np.isfinite(v)]
        se[k] = np.std(v, ddof=1) * np.sqrt(nb / (nb - 1)) if v.size >= 0.8 * n_boot else None
    return se


@pytest.mark.parametrize("case", ["noisy_gappy_synthetic", "cmu_07_01"])
def test_vectorised_bootstrap_equals_the_loop(case):
    """The bootstrap's stderrs (all resamples solved at once) equal a loop of lstsq over
    the same resamples to 1e-9 relative: on a noisy walker with 10 % of joints missing and
    on a real CMU walk (period estimated, so the period step is compared too)."""
    if case == "cmu_07_01":
        if not (_CMU / "07_01.bvh").exists():
            pytest.skip("external data not present")
        tr = read_trajectory(_CMU / "07_01.bvh")
    else:
        _, tr = _walker("1.10-4.00", cycles=5.0, fps=50.0)
        rng = np.random.default_rng(7)
        pos = np.asarray(tr.positions) + rng.normal(0.0, 3.0, tr.positions.shape)
        pos[rng.random(pos.shape[:2]) < 0.1] = np.nan
        tr = tr.with_positions(pos)
    d = direct_indices(tr, n_boot=60, seed=3)
    ref = _loop_bootstrap(tr, 60, 3)
    got = {
        "sy": d["shoulder_rotation_deg"]["y"]["stderr"],
        "hy": d["hip_rotation_deg"]["y"]["stderr"],
        "hx": d["hip_rotation_deg"]["x"]["stderr"],
        "period": d["period_s"]["stderr"],
    }
    for k, v in ref.items():
        assert (got[k] is None) == (v is None), k
        if v is not None:
            assert got[k] == pytest.approx(v, rel=1e-9), k
    assert ref["sy"] is not None and ref["hy"] is not None
