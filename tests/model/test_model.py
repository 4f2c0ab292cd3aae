"""The 3D motion model against the thesis (Tables 2-4, Formula 1-2) and finite differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gaitfit import JOINTS, GaitfitError
from gaitfit import indices as I
from gaitfit.core.params import LIMB_SEGMENTS, TABLE2, TABLE3, WalkerParams, table3_limb_coeffs
from gaitfit.model.patterns import PATTERNS, exaggerate, pattern
from gaitfit.model.walker import body_joints, limb_angles, positions, synthesize

J = {n: i for i, n in enumerate(JOINTS)}


def test_table2_x_from_table1_formula2():
    # printed Table 2 x-axis values; half shoulder width 0.4 torso, step 1.2 torso
    for sex, (s_x, h_x) in {"male": (1.36, 0.43), "female": (0.34, 1.69)}.items():
        t2 = I.table2_from_table1(sex)
        assert abs(t2["shoulder"]["x"] - s_x) < 0.02
        assert abs(t2["hip"]["x"] - h_x) < 0.02


def test_table2_y_reading():
    # the y-axis values (6.44, 1.69) come out of Formula (2) fed the x-excursion
    m = I.table2_from_table1("male")
    f = I.table2_from_table1("female")
    assert abs(m["shoulder"]["y"] - 6.44) < 0.01 and abs(m["hip"]["y"] - 1.69) < 0.01
    assert abs(f["shoulder"]["y"] - 1.69) < 0.01 and abs(f["hip"]["y"] - 6.44) < 0.01


def test_formula2_against_geometry():
    # rotating the point (t, s) about the origin by alpha lowers it by d (Figure 7)
    t, s, d = 5.0, 4.0, 0.3
    a = float(I.excursion_to_rotation(t, s, d))
    H = np.hypot(t, s)
    lam = np.arcsin(t / H)
    assert np.isclose(H * np.sin(lam - a), t - d, rtol=0, atol=1e-12)
    with pytest.raises(GaitfitError):
        I.excursion_to_rotation(1.0, 0.1, 5.0)


def test_formula1():
    assert I.cm_from_widths(1.1, 1.0) == pytest.approx(1.1 / 2.1)
    with pytest.raises(GaitfitError):
        I.cm_from_widths(0.0, 1.0)


def test_cm_exact_at_neutral_pose():
    p = pattern("1.10-4.00")
    still = p.replace(
        shoulder_rotation_deg=[0, 0, 0], hip_rotation_deg=[0, 0, 0], limb_deg=p.limb_deg * 0
    )
    x = np.asarray(body_joints(still, 0.0))[None]
    assert I.cm_from_trajectory(x) == pytest.approx(float(p.cm), abs=1e-12)
    # and Cm sits at s/(s+h) of the torso below the shoulder midpoint (Formula 1)
    ms = 0.5 * (x[0, J["r_shoulder"]] + x[0, J["l_shoulder"]])
    mh = 0.5 * (x[0, J["r_hip"]] + x[0, J["l_hip"]])
    assert np.linalg.norm(ms - mh) == pytest.approx(1.0, abs=1e-12)
    assert ms[1] == pytest.approx(float(p.cm), abs=1e-12)


@pytest.mark.parametrize("name", PATTERNS)
def test_indices_read_back_parameters(name):
    p = pattern(name)
    tr = synthesize(p, fps=60, cycles=2)
    assert I.cm_from_trajectory(tr) == pytest.approx(float(p.cm), abs=0.002)
    amp = I.rotation_amplitudes(tr, period_s=float(p.period_s), up=1)
    np.testing.assert_allclose(amp["shoulder"], np.asarray(p.shoulder_rotation_deg), atol=0.02)
    np.testing.assert_allclose(amp["hip"], np.asarray(p.hip_rotation_deg), atol=0.02)
    tr_est = amp["shoulder"][1] / amp["hip"][1]
    assert tr_est == pytest.approx(float(p.torsion_ratio), rel=0.01)
    q = float(name.split("-")[1])
    assert tr_est == pytest.approx(q, rel=0.01)
    assert I.shoulder_hip_ratio(tr) == pytest.approx(float(name.split("-")[0]), rel=1e-9)


def test_indices_in_random_pose_and_units():
    # rigid motion + mm: the indices do not depend on the frame
    p = pattern("0.98-0.25", torso_length=480.0)
    tr = synthesize(p, fps=50, cycles=2)
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.linalg.det(q))
    pos = tr.positions @ q.T + np.array([1000.0, -50.0, 300.0])
    amp = I.rotation_amplitudes(pos, fps=50, period_s=float(p.period_s), up=q @ [0, 1, 0])
    np.testing.assert_allclose(amp["hip"], np.asarray(p.hip_rotation_deg), atol=0.02)
    assert I.cm_from_trajectory(pos) == pytest.approx(float(p.cm), abs=0.002)


def test_walk_cycle_phase_relations():
    p = pattern("1.10-4.00")
    ds_r, ss_r, ds_l = (np.asarray(body_joints(p, ph)) for ph in (0.0, 0.25, 0.5))
    # right single support: right hip up, right shoulder down
    assert ss_r[J["r_hip"], 1] > ss_r[J["l_hip"], 1]
    assert ss_r[J["r_shoulder"], 1] < ss_r[J["l_shoulder"], 1]
    # left-foot-forward double support: right hip back, right shoulder forward
    assert ds_l[J["r_hip"], 0] < ds_l[J["l_hip"], 0]
    assert ds_l[J["r_shoulder"], 0] > ds_l[J["l_shoulder"], 0]
    assert ds_l[J["l_ankle"], 0] > ds_l[J["r_ankle"], 0]
    # frame 1: right foot forward, right arm back
    assert ds_r[J["r_ankle"], 0] > ds_r[J["l_ankle"], 0]
    assert ds_r[J["r_wrist"], 0] < ds_r[J["r_shoulder"], 0]
    # step length at double support ~ 1.2 torso (Creating the Basic Motion)
    assert ds_r[J["r_ankle"], 0] - ds_r[J["l_ankle"], 0] == pytest.approx(1.2, abs=0.05)


def test_table3_keyframes_interpolated_exactly():
    c = WalkerParams().limb_deg
    for k, frame in enumerate((1, 9, 18, 27, 36)):
        ang = np.asarray(limb_angles(WalkerParams(), (frame - 1) / 35))
        for i, seg in enumerate(LIMB_SEGMENTS):
            for a in range(2):
                assert ang[i, a] == pytest.approx(TABLE3[seg][a][k % 4], abs=1e-4), (seg, frame)
    assert c.shape == (8, 2, 7)
    assert np.allclose(table3_limb_coeffs(), c)


def test_table3_interpolant_is_the_least_rough_and_well_conditioned():
    """The smooth interpolant against an independent solution of the same problem (scipy:
    the keys' null space, then least squares of the k^2-weighted harmonics), to 1e-12;
    and stable: keys moved by 1e-13 deg move no coefficient by more than 1e-10 deg (the
    old normal-equation form had a condition number of 1.6e10 and a constant term good to
    only ~1e-5 deg, which made the bundled walkers differ between machines)."""
    from scipy.linalg import lstsq, null_space

    from gaitfit.core import params as P

    ph = np.asarray(P._key_phases(), float)
    B = P._trig_design(ph, P.N_HARMONICS)
    w = np.array([0.0] + [float(k) ** 2 for k in range(1, P.N_HARMONICS + 1) for _ in range(2)])
    N = null_space(B)
    rng = np.random.default_rng(0)
    for seg in LIMB_SEGMENTS:
        for a in range(2):
            y = np.asarray(TABLE3[seg][a], float)
            c = P._smooth_periodic_interpolant(y, ph)
            np.testing.assert_allclose(B @ c, y, atol=1e-12)
            cp = lstsq(B, y)[0]
            z = lstsq(w[:, None] * N, -(w * cp))[0]
            np.testing.assert_allclose(c, cp + N @ z, atol=1e-12, rtol=0)
            c2 = P._smooth_periodic_interpolant(y + rng.normal(scale=1e-13, size=y.shape), ph)
            assert np.max(np.abs(c2 - c)) < 1e-10


def test_body_lowest_at_double_support_and_segments_rigid():
    p = pattern("1.04-1.00")
    tr = synthesize(p, fps=120, cycles=1)
    pos = tr.positions
    head_y = pos[:, J["head"], 1]
    phases = np.asarray(tr.times) / float(p.period_s)
    i_ds = np.argmin(np.abs(phases - 0.0))
    assert head_y[i_ds] < np.median(head_y)
    for a, b, L in [
        ("r_hip", "r_knee", 0.77),
        ("r_knee", "r_ankle", 0.77),
        ("l_shoulder", "l_elbow", 0.59),
        ("l_elbow", "l_wrist", 0.56),
    ]:
        d = np.linalg.norm(pos[:, J[a]] - pos[:, J[b]], axis=1)
        np.testing.assert_allclose(d, L, atol=1e-12)


def test_continuous_time_and_periodic():
    p = pattern("1.10-4.00")
    T = float(p.period_s)
    a = np.asarray(positions(p, jnp.array([0.123, 0.123 + T])))
    d = a[1] - a[0]
    np.testing.assert_allclose(d[:, 1:], 0, atol=1e-12)
    np.testing.assert_allclose(d[:, 0], 2 * 1.2, atol=1e-12)


def test_jit_vmap_grad_and_finite_differences():
    p = pattern("1.10-4.00")
    times = jnp.linspace(0, 1.2, 25)
    f = jax.jit(positions)
    np.testing.assert_allclose(f(p, times), positions(p, times), atol=1e-12)
    batch = jax.tree.map(lambda *x: jnp.stack(x), *[pattern(n) for n in PATTERNS])
    out = jax.vmap(positions, in_axes=(0, None))(batch, times)
    assert out.shape == (9, 25, 13, 3)
    np.testing.assert_allclose(out[1], positions(pattern(PATTERNS[1]), times), atol=1e-12)

    target = positions(pattern("0.98-0.25"), times)

    def loss(prm):
        return jnp.sum((positions(prm, times) - target) ** 2)

    g = jax.grad(loss)(p)
    for name in ("shoulder_width", "hip_width", "step", "period_s", "phase", "bounce"):
        x0 = float(getattr(p, name))
        h = 1e-6 * max(1.0, abs(x0))
        fd = (loss(p.replace(**{name: x0 + h})) - loss(p.replace(**{name: x0 - h}))) / (2 * h)
        assert float(getattr(g, name)) == pytest.approx(float(fd), rel=1e-5, abs=1e-8), name
    for name in ("shoulder_rotation_deg", "hip_rotation_deg"):
        v0 = np.asarray(getattr(p, name))
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1e-5
            fd = (loss(p.replace(**{name: v0 + e})) - loss(p.replace(**{name: v0 - e}))) / 2e-5
            assert float(getattr(g, name)[k]) == pytest.approx(float(fd), rel=1e-5, abs=1e-8)
    L0 = np.asarray(p.limb_deg)
    e = np.zeros_like(L0)
    e[4, 1, 1] = 1e-5
    fd = (loss(p.replace(limb_deg=L0 + e)) - loss(p.replace(limb_deg=L0 - e))) / 2e-5
    assert float(g.limb_deg[4, 1, 1]) == pytest.approx(float(fd), rel=1e-5)


@pytest.mark.parametrize(
    "kw",
    [
        {"shoulder_width": -1.0},
        {"hip_width": 0.0},
        {"period_s": float("nan")},
        {"shoulder_rotation_deg": [1.0, 2.0]},
        {"limb_deg": np.zeros((8, 2, 4))},
        {"step": float("inf")},
        {"segment_lengths": [0.77, 0.77, -0.59, 0.56]},
    ],
)
def test_bad_params_raise(kw):
    with pytest.raises(GaitfitError):
        WalkerParams(**kw)


def test_unknown_pattern():
    with pytest.raises(GaitfitError, match="unknown pattern"):
        pattern("manly")


def test_table2_presets_are_table2():
    for sex in ("male", "female"):
        p = pattern(f"table2-{sex}")
        np.testing.assert_allclose(p.shoulder_rotation_deg, TABLE2[sex]["shoulder"])
        np.testing.assert_allclose(p.hip_rotation_deg, TABLE2[sex]["hip"])


@pytest.mark.parametrize("pct", [50, 100, 200, 300, -50])
def test_exaggeration_keeps_geometry(pct):
    f = 1 + pct / 100
    for name in ("1.10-4.00", "0.98-0.25", "1.04-1.00"):
        p = pattern(name)
        e = exaggerate(p, pct)
        assert float(e.shoulder_width) > 0 and float(e.hip_width) > 0
        assert float(e.shoulder_width + e.hip_width) == pytest.approx(
            float(p.shoulder_width + p.hip_width)
        )
        tr0, tr1 = float(p.torsion_ratio), float(e.torsion_ratio)
        # +P % multiplies the sex-typical rotation: r f (masculine), r / f (feminine)
        expect = tr0 * f if tr0 > 1 else tr0 / f if tr0 < 1 else 1.0
        assert tr1 == pytest.approx(expect, rel=1e-6)
        x = synthesize(e, fps=30, cycles=1).positions
        assert np.all(np.isfinite(x))
    for bad in (-100, -150, float("nan")):
        with pytest.raises(GaitfitError, match="exaggeration"):
            exaggerate(pattern("1.10-4.00"), bad)


def test_exaggeration_thesis_figures_11_12():
    # Figure 11 "Motion Pattern 7.62" and Figure 12 "Motion Pattern 0.13": Table 2's male
    # 6.44/1.69 doubled and female 1.69/6.44 halved, at the thesis's highest level +100 %
    m = exaggerate(pattern("table2-male"), 100)
    f = exaggerate(pattern("table2-female"), 100)
    assert float(m.torsion_ratio) == pytest.approx(7.62, rel=0.005)
    assert float(f.torsion_ratio) == pytest.approx(0.131, rel=0.005)
    assert round(float(f.torsion_ratio), 2) == 0.13
    # the other structure is untouched
    np.testing.assert_allclose(m.hip_rotation_deg, TABLE2["male"]["hip"], rtol=1e-6)
    np.testing.assert_allclose(f.shoulder_rotation_deg, TABLE2["female"]["shoulder"], rtol=1e-6)


def test_exaggeration_thesis_example():
    # "increasing the masculine feature of shoulder rotation by 20%" (Summary): x 1.2, and
    # "a 20% increase in the feminine feature of hip rotation": the hip yaw x 1.2
    m, f = pattern("table2-male"), pattern("table2-female")
    em, ef = exaggerate(m, 20), exaggerate(f, 20)
    assert float(em.shoulder_rotation_deg[1]) == pytest.approx(6.44 * 1.2, rel=1e-6)
    assert float(ef.hip_rotation_deg[1]) == pytest.approx(6.44 * 1.2, rel=1e-6)
    # "Variations in rotation values translate both proportionately and in real number
    # values between sexes": the two changes are equal
    assert float(em.shoulder_rotation_deg[1] - m.shoulder_rotation_deg[1]) == pytest.approx(
        float(ef.hip_rotation_deg[1] - f.hip_rotation_deg[1]), rel=1e-6
    )


def test_exaggeration_roll_follows_formula2():
    # Table 2's female shoulder (0.34, 1.69) scaled to the male yaw 6.44 must give the
    # male roll 1.36 through Formula (2) (both rows come from Formula (2) on Table 1)
    p = pattern("table2-female").replace(
        shoulder_rotation_deg=(0.34, 1.69, 2.0), hip_rotation_deg=(0.4, 1.0, 4.0)
    )
    e = exaggerate(p, (6.44 / 1.69 - 1) * 100, form=False)
    assert float(e.shoulder_rotation_deg[1]) == pytest.approx(6.44, rel=1e-6)
    assert float(e.shoulder_rotation_deg[0]) == pytest.approx(1.36, abs=0.02)
    # and the hips: the male hip (0.43, 1.69) scaled to 6.44 gives the female 1.69 roll
    q = pattern("table2-male").replace(
        shoulder_rotation_deg=(0.3, 1.0, 2.0), hip_rotation_deg=(0.43, 1.69, 4.0)
    )
    e = exaggerate(q, (6.44 / 1.69 - 1) * 100, form=False)
    assert float(e.hip_rotation_deg[0]) == pytest.approx(1.69, abs=0.03)


def test_cutting_torsion_grows_with_twist():
    p = pattern("1.10-4.00")
    vals = []
    for f in (0.0, 1.0, 2.0):
        q = p.replace(
            shoulder_rotation_deg=np.asarray(p.shoulder_rotation_deg) * [1, f, 1],
            hip_rotation_deg=np.asarray(p.hip_rotation_deg) * [1, f, 1],
        )
        vals.append(I.cutting_torsion_index(synthesize(q, fps=60, cycles=1)))
    assert vals[0] < vals[1] < vals[2]
    # linear in the twist to within 5 %
    assert (vals[2] - vals[1]) == pytest.approx(vals[1] - vals[0], rel=0.05)


def test_period_estimate():
    p = pattern("1.04-1.00", period_s=1.05)
    tr = synthesize(p, fps=60, cycles=4)
    assert I.estimate_period(tr) == pytest.approx(1.05, rel=0.02)
