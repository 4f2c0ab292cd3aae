"""The inverse fit (issue 4) against known truth, autodiff and its own error claims."""

from __future__ import annotations

import dataclasses
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

import gaitfit.fitting as F
from gaitfit import GaitfitError, Trajectory
from gaitfit.core.params import WalkerParams
from gaitfit.core.rotations import tilt, torso_rotation
from gaitfit.fitting import diagnostics as dg
from gaitfit.fitting import forward, objective, solver
from gaitfit.fitting import reference as ref
from gaitfit.model.camera import Camera, project
from gaitfit.model.kinematics import NZ_LOCAL, live_columns, local_joints_and_jacobian
from gaitfit.model.patterns import PATTERNS, pattern
from gaitfit.model.walker import joints_from_angles, synthesize
from gaitfit.results import result_json, warning_texts

warnings.simplefilter("ignore")


def _rot(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _observe3d(params, *, fps, cycles, noise_mm, seed):
    """Synthesize in mm, random rigid pose, isotropic noise with 3D RMS ``noise_mm``."""
    rng = np.random.default_rng(seed)
    tr = synthesize(params, fps=fps, cycles=cycles, units="mm")
    pos = tr.positions @ _rot(rng).T + rng.uniform(-2000, 2000, 3)
    pos = pos + rng.normal(scale=noise_mm / np.sqrt(3), size=pos.shape)
    return tr.with_positions(pos)


def _random_local_z(seed):
    rng = np.random.default_rng(seed)
    return jnp.asarray(
        np.concatenate(
            [
                rng.normal(scale=0.3, size=22),
                [0.9, 0.7],
                [0.77, 0.8, 0.59, 0.5],
                [0.6, 0.06],
                rng.normal(scale=0.2, size=2),  # femur axial
                rng.normal(scale=0.3, size=2),  # humerus axial
                rng.normal(scale=0.05, size=4),
            ]
        )
    )


def _axis_rotation(axis, angle):
    """Rodrigues' rotation matrix about the unit ``axis``."""
    K = jnp.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return jnp.eye(3) + jnp.sin(angle) * K + (1 - jnp.cos(angle)) * K @ K


def _model_joints(z):
    """gaitfit.model.walker's joints as a function of the local z vector (the autodiff
    side, per-side segment lengths z[24:28] (1 +- z[34:38])); the femur axial angles
    z[30:32] turn the knee and ankle about the body's vertical through the hip joint,
    the humerus axial angles z[32:34] the elbow and wrist about the shoulder girdle's
    vertical through the shoulder (Rodrigues, written separately from the kinematics)."""
    args = (z[22], z[23], z[0:3], z[3:6], z[6:22].reshape(8, 2))
    X = joints_from_angles(*args, z[24:28] * (1 + z[34:38]), z[28:30])  # right lengths
    Xl = joints_from_angles(*args, z[24:28] * (1 - z[34:38]), z[28:30])  # left lengths
    left = jnp.array([2, 4, 6, 8, 10, 12])
    X = X.at[left].set(Xl[left])
    up_b = jnp.array([0.0, 1.0, 0.0])
    up_s = torso_rotation(z[0], z[1], z[2])[:, 1]
    turns = [(7, [9, 11], up_b, z[30]), (8, [10, 12], up_b, z[31])]
    turns += [(1, [3, 5], up_s, z[32]), (2, [4, 6], up_s, z[33])]
    for root, below, up, a in turns:
        R = _axis_rotation(up, a)
        X = X.at[jnp.array(below)].set(X[root] + (X[jnp.array(below)] - X[root]) @ R.T)
    return X


def test_kinematic_jacobian_matches_autodiff():
    z = _random_local_z(1)
    X, J = local_joints_and_jacobian(z)
    np.testing.assert_allclose(X, _model_joints(z), atol=1e-14)
    np.testing.assert_allclose(J, jax.jacfwd(_model_joints)(z), atol=1e-12)


def test_kinematics_of_a_joint_subset_are_the_rows_of_the_full_ones():
    # the normal equations build only the observed joints and the z columns that move
    # them: those must be rows/columns of the model's autodiff Jacobian, and every
    # column left out must be exactly zero there for those joints
    rng = np.random.default_rng(2)
    z = _random_local_z(2)
    X = np.asarray(_model_joints(z))
    J = np.asarray(jax.jacfwd(_model_joints)(z))
    subsets = [(1, 2, 7, 8), (11, 12), (0,), (5, 9), (3, 4, 5, 6), tuple(range(13))]
    subsets += [tuple(sorted(rng.choice(13, size=k, replace=False))) for k in (2, 5, 8)]
    for joints in subsets:
        cols = live_columns(joints)
        Xs, Js = local_joints_and_jacobian(z, joints, cols)
        np.testing.assert_allclose(np.asarray(Xs), X[list(joints)], atol=1e-14)
        np.testing.assert_allclose(np.asarray(Js), J[list(joints)][..., list(cols)], atol=1e-12)
        dead = [c for c in range(NZ_LOCAL) if c not in cols]
        assert not np.any(J[list(joints)][..., dead]), joints
    assert live_columns((1, 2, 7, 8)) == (0, 1, 2, 3, 4, 5, 22, 23)


@pytest.mark.parametrize("dim", [3, 2])
def test_fit_jacobian_matches_autodiff_and_finite_differences(dim):
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=1.2)
    if dim == 3:
        theta, data, *_ = F.setup_3d(tr, None, 35 / 30, 1, F.FitOptions())
        theta["tilt"] = np.array([0.05, -0.03])
        rng = np.random.default_rng(1)  # the flexible torso (issue 13) away from zero
        theta["torso_q"] = rng.normal(size=(2, 4)) * 3.0
        theta["torso_h2"] = rng.normal(size=(6, 2)) * 2.0
        theta["axial"] = rng.normal(size=(2, 3)) * 5.0
        theta["axial_arm"] = rng.normal(size=(2, 3)) * 8.0
        theta["seg_asym"] = rng.normal(size=4) * 0.03
        theta["torso_c"] = rng.normal(size=2) * 3.0
        theta["axial_h2"] = rng.normal(size=(2, 2)) * 3.0
    else:
        uv = np.asarray(project(Camera(azimuth_deg=30.0), jnp.asarray(tr.positions)))
        t2 = Trajectory(positions=uv, times=tr.times, coords="image", units="px")
        theta, data, *_ = F.setup_2d(t2, None, 35 / 30, F.FitOptions())
        theta["el"] = np.array(7.0)
    theta["osc"] = np.random.default_rng(0).normal(size=(3, 4)) * 0.05
    jd, th = F.to_jnp(data), F.to_jnp(theta)
    y, J = jax.jit(ref.predict_and_jac)(th, jd)
    flat, unravel = ravel_pytree(th)
    J_ad = jax.jacfwd(lambda x: F.predict(unravel(x), jd))(flat)
    scale = float(jnp.abs(J_ad).max())
    np.testing.assert_allclose(J, J_ad, atol=1e-11 * scale)
    # central differences on a few columns (an outside check on both), the humerus
    # axial rotation's among them (3D)
    cols = [0, flat.size // 3, flat.size // 2, flat.size - 1]
    if "axial_arm" in th:
        o = sum(int(np.size(th[k])) for k in sorted(th) if k < "axial_arm")
        cols += [o, o + 4]  # right const, left cos f
        o = sum(int(np.size(th[k])) for k in sorted(th) if k < "axial")
        cols += [o, o + 4]  # the femur's (about the body's vertical): right const, left cos f
    for i in cols:
        e = jnp.zeros_like(flat).at[i].set(1e-6)
        fd = (F.predict(unravel(flat + e), jd) - F.predict(unravel(flat - e), jd)) / 2e-6
        np.testing.assert_allclose(J[..., i], fd, atol=1e-6 * scale)


@pytest.mark.parametrize("dim", [3, 2])
def test_phase_gauge_moves_no_joint(dim):
    # forward.shift_phase (the phase shifted, every Fourier pair of the flexible model
    # turned back: 3 limb harmonics, torso, axial, oscillation) leaves every joint where
    # it was; solver.regauge moves along it to lower priors only
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=1.2)
    if dim == 3:
        theta, data, *_ = F.setup_3d(tr, None, 35 / 30, 1, F.FitOptions())
    else:
        uv = np.asarray(project(Camera(azimuth_deg=30.0), jnp.asarray(tr.positions)))
        t2 = Trajectory(positions=uv, times=tr.times, coords="image", units="px")
        theta, data, *_ = F.setup_2d(t2, None, 35 / 30, F.FitOptions())
    rng = np.random.default_rng(2)
    theta = forward.with_flex(theta, dim)
    for k in forward.FLEX_KEYS + ("osc", "limb", "rot_s", "rot_h"):
        if k in theta:
            theta[k] = np.asarray(theta[k]) + rng.normal(size=np.shape(theta[k]))
    jd, th = F.to_jnp(data), F.to_jnp(theta)
    flat, unravel = ravel_pytree(th)
    pairs = forward.phase_pairs(th)
    y0 = F.predict(th, jd)
    scale = float(jnp.abs(y0).max())
    for a in (0.4, -2.0):
        y = F.predict(unravel(forward.shift_phase(flat, a, pairs)), jd)
        np.testing.assert_allclose(y, y0, rtol=0, atol=1e-12 * scale)
    prior = F.make_prior(theta, 0.05, 1000)
    cm = objective.prior_vectors(th, prior)
    xg = solver.regauge(flat, pairs, cm)
    assert abs(float(xg[pairs[4]] - flat[pairs[4]])) > 1e-4  # it moved
    np.testing.assert_allclose(F.predict(unravel(xg), jd), y0, rtol=0, atol=1e-12 * scale)
    pr0 = objective.prior_residuals(th, prior)
    pr1 = objective.prior_residuals(unravel(xg), prior)
    assert float(pr1 @ pr1) < float(pr0 @ pr0)
    assert forward.phase_pairs({k: v for k, v in th.items() if k != "torso_q"}) is None


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("delta", [0.0, 0.02])
def test_folded_normal_equations_match_the_dense_jacobian(dim, delta):
    # normal_equations folds each frame's rows into z-space (J^T J = sum A^T Mz A);
    # the reference forms the full (T*13*D, P) Jacobian and its Gram matrix, and that
    # Jacobian is itself checked against autodiff and finite differences above.
    tr = synthesize(pattern("0.90-0.25"), fps=30, cycles=1.3)
    if dim == 3:
        theta, data, *_ = F.setup_3d(tr, None, 35 / 30, 1, F.FitOptions())
        theta["tilt"] = np.array([0.04, 0.02])
        theta["torso_q"] = np.random.default_rng(2).normal(size=(2, 4)) * 3.0
        theta["torso_h2"] = np.random.default_rng(4).normal(size=(6, 2)) * 2.0
        theta["axial"] = np.random.default_rng(5).normal(size=(2, 3)) * 5.0
        theta["axial_arm"] = np.random.default_rng(7).normal(size=(2, 3)) * 8.0
        theta["seg_asym"] = np.random.default_rng(6).normal(size=4) * 0.03
    else:
        uv = np.asarray(project(Camera(azimuth_deg=40.0), jnp.asarray(tr.positions)))
        t2 = Trajectory(positions=uv, times=tr.times, coords="image", units="px")
        theta, data, *_ = F.setup_2d(t2, None, 35 / 30, F.FitOptions())
    rng = np.random.default_rng(3)
    theta["osc"] = rng.normal(size=(3, 4)) * 0.05
    theta["rot_h"] = np.asarray(theta["rot_h"]) + rng.normal(size=3)
    w = data.w * (rng.uniform(size=data.w.shape) > 0.2)  # missing values
    w[:, [0, 6]] = 0.0  # head and left wrist never seen: their rows are skipped
    data, theta, *_ = F.pad_data(dataclasses.replace(data, w=w), theta)
    assert list(data.joints) == [1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12]
    jd, th = F.to_jnp(data), F.to_jnp(theta)
    prior = F.make_prior(theta, 1.0, int(np.sum(data.w)) * dim)
    a = jax.jit(F.normal_equations)(th, jd, prior, jnp.asarray(delta))
    b = jax.jit(ref.normal_equations_dense)(th, jd, prior, jnp.asarray(delta))
    for x, y, name in zip(a, b, ("r", "cost", "g", "H", "H_data"), strict=True):
        x, y = np.asarray(x), np.asarray(y)
        np.testing.assert_allclose(
            x, y, rtol=0, atol=1e-12 * max(np.abs(y).max(), 1.0), err_msg=name
        )
    assert np.abs(np.asarray(a[3])).max() > 0
    # outside check: the gradient (d cost / dx = 2 g) against central differences of the
    # residual vector that optimistix minimises (written separately: residuals)
    flat, unravel = ravel_pytree(th)
    cost = jax.jit(lambda x: jnp.sum(F.residuals(unravel(x), (jd, prior, jnp.asarray(delta))) ** 2))
    assert float(cost(flat)) == pytest.approx(float(a[1]), rel=1e-12)
    g = np.asarray(a[2])
    for i in (0, flat.size // 4, flat.size // 2, flat.size - 3):
        h = 1e-6 * max(1.0, abs(float(flat[i])))
        e = jnp.zeros_like(flat).at[i].set(h)
        fd = (float(cost(flat + e)) - float(cost(flat - e))) / (2 * h)
        assert fd == pytest.approx(2 * g[i], rel=1e-4, abs=1e-6 * np.abs(g).max())


@pytest.mark.parametrize("joints", [None, ("r_shoulder", "l_shoulder", "r_hip", "l_hip")])
def test_frame_scores_sum_to_the_data_gradient(joints):
    # the HAC covariance's per-frame scores (normal.frame_scores, through the factored
    # scalars' group) add up to the gradient of normal_equations less the priors' part,
    # also on a joint subset (dead parameters: zero scores)
    from gaitfit.fitting.normal import frame_scores
    from gaitfit.fitting.objective import prior_terms

    tr = synthesize(pattern("0.90-0.25"), fps=30, cycles=1.3)
    theta, data, *_ = F.setup_3d(tr, joints, 35 / 30, 1, F.FitOptions())
    rng = np.random.default_rng(8)
    theta["torso_q"] = rng.normal(size=(2, 4)) * 3.0
    theta["torso_h2"] = rng.normal(size=(6, 2)) * 2.0
    data, theta, *_ = F.pad_data(data, theta)
    jd, th = F.to_jnp(data), F.to_jnp(theta)
    prior = F.make_prior(theta, 1.0, int(np.sum(data.w)) * 3)
    g = np.asarray(jax.jit(F.normal_equations)(th, jd, prior, jnp.asarray(0.0))[2])
    c, pr = prior_terms(th, prior)
    S = np.asarray(jax.jit(frame_scores)(th, jd))
    np.testing.assert_allclose(
        S.sum(0), g - np.asarray(c * pr), rtol=0, atol=1e-12 * np.abs(g).max()
    )


@pytest.mark.parametrize("name", PATTERNS)
def test_3d_nine_patterns_acceptance(name):
    # issue 4: noise 1 % of torso (3D RMS), random orientation, millimetres;
    # 20 s of walking at 60 Hz (the hip yaw of a 4:1 walker moves the hips by +-5 mm,
    # so the torsion ratio's precision is set by the number of frames)
    p = pattern(name, torso_length=500.0)
    res = F.fit(_observe3d(p, fps=60, cycles=17, noise_mm=5.0, seed=PATTERNS.index(name)))
    I = res.indices
    assert res.converged
    assert I["torsion_ratio"]["value"] == pytest.approx(float(p.torsion_ratio), rel=0.03)
    assert I["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
    assert I["shoulder_rotation_deg"]["y"]["value"] == pytest.approx(
        float(p.shoulder_rotation_deg[1]), abs=0.3
    )
    assert I["hip_rotation_deg"]["y"]["value"] == pytest.approx(
        float(p.hip_rotation_deg[1]), abs=0.3
    )
    assert I["shoulder_hip_ratio"]["value"] == pytest.approx(float(p.shoulder_hip_ratio), rel=0.01)
    # the constant hip pitch is told from a body tilt only by second-order terms, which
    # the flexible torso's pitch harmonics (issue 13) absorb: it is withheld, with its
    # flag, or reported within its stderr
    hz = I["hip_rotation_deg"]["z"]
    if hz["value"] is None:
        assert any("hip pitch" in w for w in warning_texts(res)), warning_texts(res)
    else:
        assert abs(hz["value"] - float(p.hip_rotation_deg[2])) < 3.5 * hz["stderr"], hz
    # the residual is the noise: 5 mm 3D RMS
    assert res.rms_residual == pytest.approx(5.0, rel=0.1)
    assert res.units == "mm"


def _limb_variants():
    base = np.asarray(WalkerParams().limb_deg)
    arms = base.copy()
    arms[0:4] *= 1.5  # arm swing x 1.5
    knees = base.copy()
    for row in (5, 7):  # knee flexion peaking at 60 deg (Table 3 peaks at 35)
        z = knees[row, 1]
        knees[row, 1] = z * 60.0 / 35.0
    asym = base.copy()
    asym[0:2] *= 1.6  # right arm swings much more than the left
    asym[2:4] *= 0.6
    return {"arm swing x1.5": arms, "knee flexion 60": knees, "asymmetric arms": asym}


@pytest.fixture(scope="module")
def table3_fits():
    """Fits of the Table 3 walkers with the same noise as the limb variants (paired)."""
    out = {}
    for name in ("1.10-4.00", "0.98-0.25"):
        p = pattern(name, torso_length=500.0)
        out[name] = F.fit(_observe3d(p, fps=60, cycles=29, noise_mm=5.0, seed=11)).indices
    return out


@pytest.mark.parametrize("variant", list(_limb_variants()))
def test_limb_motion_does_not_bias_torso_indices(variant, table3_fits):
    limb = _limb_variants()[variant]
    for name in ("1.10-4.00", "0.98-0.25"):
        p = pattern(name, torso_length=500.0, limb_deg=limb)
        res = F.fit(_observe3d(p, fps=60, cycles=29, noise_mm=5.0, seed=11))
        I, I0 = res.indices, table3_fits[name]
        # within 3 stated stderr (about 3.5 %) of the truth: the same noise draw puts the
        # Table 3 walker's 0.98-0.25 torsion 2.2 stderr low (0.2437 +- 0.0029) with the
        # thesis model too, so a fixed 3 % bound tested the draw, not the limbs
        e = I["torsion_ratio"]
        assert abs(e["value"] - float(p.torsion_ratio)) < 3 * e["stderr"]
        assert I["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
        assert I["hip_rotation_deg"]["y"]["value"] == pytest.approx(
            float(p.hip_rotation_deg[1]), abs=0.3
        )
        # paired with the Table 3 walker under the same noise: any bias the limb model
        # adds is well below the statistical error (0.6: the flexible torso's knee-60
        # torsion difference is 0.502 stderr, issue 13)
        for k in ("torsion_ratio", "cm"):
            assert abs(I[k]["value"] - I0[k]["value"]) < 0.6 * I[k]["stderr"] + 1e-4, k


def test_uncertainty_is_calibrated():
    # 95 % intervals over repeated noisy fits of a short recording cover 90-99 %
    p = pattern("1.10-4.00", torso_length=500.0)
    truth = {
        "cm": float(p.cm),
        "torsion_ratio": float(p.torsion_ratio),
        "shoulder_hip_ratio": float(p.shoulder_hip_ratio),
    }
    hits, total = 0, 0
    z_tr, z_hz = [], []
    for seed in range(20):
        I = F.fit(_observe3d(p, fps=30, cycles=4, noise_mm=8.0, seed=100 + seed)).indices
        for k, v in truth.items():
            e = I[k]
            z = (e["value"] - v) / e["stderr"]
            hits += abs(z) < 1.96
            total += 1
            if k == "torsion_ratio":
                z_tr.append(z)
        for part, key in (("shoulder_rotation_deg", "shoulder"), ("hip_rotation_deg", "hip")):
            tv = np.asarray(getattr(p, f"{key}_rotation_deg"))[1]
            e = I[part]["y"]
            hits += abs((e["value"] - tv) / e["stderr"]) < 1.96
            total += 1
        # the hip pitch (near-degenerate with the body tilt: a tilt prior once biased it
        # by 2-3 stderr on these randomly oriented walkers)
        e = I["hip_rotation_deg"]["z"]
        if e["value"] is not None:  # withheld where the flexible torso absorbs it
            z_hz.append((e["value"] - float(p.hip_rotation_deg[2])) / e["stderr"])
    coverage = hits / total
    assert 0.90 <= coverage <= 0.99, coverage
    assert 0.6 < np.std(z_tr) < 1.5
    z_hz = np.asarray(z_hz)
    if z_hz.size >= 5:
        assert np.mean(np.abs(z_hz) < 1.96) >= 0.85, z_hz
        assert np.sqrt(np.mean(z_hz**2)) < 1.5, z_hz


def test_a_weak_hip_yaw_in_3d_reports_the_ratio_and_says_so():
    """A hip yaw of 0.2 deg under 40 mm of 3D noise: not resolved from zero, so the
    torsion ratio (truth 6.5 / 0.2 = 32.5) is reported with its stderr and the
    WeakRatio warning, not withheld (issue 13 item 4; docs/conventions.md, "A weak hip
    yaw in 3D"); the yaw itself is covered by its stderr."""
    import dataclasses

    from gaitfit.fitting.diagnostics import WeakRatio

    p0 = pattern("1.10-4.00", torso_length=500.0)
    h = np.asarray(p0.hip_rotation_deg, float).copy()
    h[1] = 0.2
    p = dataclasses.replace(p0, hip_rotation_deg=h)
    res = F.fit(_observe3d(p, fps=30, cycles=3, noise_mm=40.0, seed=3))
    tr, hy = res.indices["torsion_ratio"], res.indices["hip_rotation_deg"]["y"]
    assert tr["value"] is not None and np.isfinite(tr["stderr"]) and tr["stderr"] > 0
    assert hy["stderr"] > hy["value"] > 0  # the premise: not resolved from zero
    assert abs(hy["value"] - 0.2) < 2 * hy["stderr"]
    assert any(isinstance(d, WeakRatio) for d in res.diagnostics)


def _project(tr, az, noise_px, seed, el=0.0):
    cam = Camera(azimuth_deg=az, elevation_deg=el, scale=110.0, image_size=(640, 480))
    uv = np.asarray(project(cam, jnp.asarray(tr.positions)))
    uv = uv + np.random.default_rng(seed).normal(scale=noise_px, size=uv.shape)
    return Trajectory(positions=uv, times=tr.times, fps=tr.fps, units="px", coords="image")


def test_2d_oblique_view_recovers_indices_and_camera():
    p = pattern("0.98-4.00")
    res = F.fit(_project(synthesize(p, fps=30, cycles=4), 45.0, 0.3, 0))
    I = res.indices
    assert res.extra["azimuth_deg"] == pytest.approx(45.0, abs=2.0)
    assert I["torsion_ratio"]["value"] == pytest.approx(4.0, rel=0.05)
    assert I["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
    assert res.units == "px"


def test_side_view_confound_is_reported_not_hidden():
    # a pure side view confounds shoulder width with shoulder yaw: the fit must not give
    # a confident wrong number (value null with a warning, or an error bar covering it)
    p = pattern("1.10-4.00")
    res = F.fit(_project(synthesize(p, fps=30, cycles=4), 0.0, 0.3, 1))
    oblique = F.fit(_project(synthesize(p, fps=30, cycles=4), 45.0, 0.3, 1))
    for k in ("cm", "shoulder_hip_ratio", "torsion_ratio"):
        e = res.indices[k]
        truth = float(getattr(p, k))
        if e["value"] is None:
            name = {"cm": "center of moment"}.get(k, k.replace("_", " "))
            assert any(name[:8] in w for w in warning_texts(res)), (k, warning_texts(res))
        else:
            assert abs(e["value"] - truth) < 3 * e["stderr"], (k, e, truth)
            assert e["stderr"] > 3 * oblique.indices[k]["stderr"], (k, e)


def test_ankles_only_uncertainty_grows_honestly():
    p = pattern("1.10-4.00", torso_length=500.0)
    obs = _observe3d(p, fps=60, cycles=6, noise_mm=5.0, seed=5)
    full = F.fit(obs)
    ankles = F.fit(obs, joints=("r_ankle", "l_ankle", "r_knee", "l_knee"))
    # the unseen shoulder width moves the legs only through Cm's height (which the path
    # absorbs): without the weak width prior the LM drifted along it for 200 steps
    assert ankles.converged and ankles.iterations < 60, ankles.iterations
    assert not any("before converging" in w for w in warning_texts(ankles))
    assert ankles.indices["period_s"]["value"] == pytest.approx(float(p.period_s), rel=0.01)
    for k in ("cm", "torsion_ratio"):
        a, f = ankles.indices[k], full.indices[k]
        if a["value"] is not None:
            assert a["stderr"] > 3 * f["stderr"], k
            assert abs(a["value"] - float(getattr(p, k))) < 3 * a["stderr"]
        else:
            assert any("not identifiable" in w for w in warning_texts(ankles))


def test_treadmill_and_narrow_hips():
    # no forward translation; hip joint centres much narrower than the shoulders
    p = pattern("1.10-4.00", torso_length=500.0).replace(
        shoulder_width=0.75, hip_width=0.38, step=1.2
    )
    tr = synthesize(p, fps=60, cycles=8, units="mm")
    pos = np.array(tr.positions)
    phase = float(p.phase) + np.asarray(tr.times) / float(p.period_s)
    pos[..., 0] -= (2 * 1.2 * phase * 500.0)[:, None]  # treadmill: remove progression
    rng = np.random.default_rng(2)
    pos = pos @ _rot(rng).T + rng.normal(scale=2.0, size=pos.shape)
    res = F.fit(tr.with_positions(pos))
    I = res.indices
    assert I["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
    assert I["torsion_ratio"]["value"] == pytest.approx(float(p.torsion_ratio), rel=0.05)


@pytest.mark.parametrize("name,turn", [("1.10-4.00", 60.0), ("0.98-0.25", 120.0)])
def test_curved_walk(name, turn):
    # a walker turning over 4 cycles about a vertical axis 1.5 m to the side (a rigid
    # motion per frame, so the walk stays the thesis's walk): heading and Cm path are
    # splines (knots every cycle above 10 deg per cycle: at 120 deg the default 2-cycle
    # spacing left an 8 mm misfit against 5 mm noise), the torso indices must not notice
    p = pattern(name, torso_length=500.0)
    tr = synthesize(p, fps=30, cycles=4, units="mm")
    pos, t = np.asarray(tr.positions), np.asarray(tr.times)
    h = np.deg2rad(turn) * t / t[-1]
    Ry = np.zeros((h.size, 3, 3))
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 1, 1] = np.cos(h), np.sin(h), 1.0
    Ry[:, 2, 0], Ry[:, 2, 2] = -np.sin(h), np.cos(h)
    Q = pos[0].mean(0) + np.array([0.0, 0.0, -1500.0])
    rng = np.random.default_rng(4)
    pos = np.einsum("tij,tnj->tni", Ry, pos - Q) + Q
    pos = pos @ _rot(rng).T + rng.normal(scale=5.0 / np.sqrt(3), size=pos.shape)
    res = F.fit(tr.with_positions(pos))
    assert res.converged
    assert not [d for d in res.diagnostics if isinstance(d, dg.CorrelatedResiduals)]  # no misfit
    assert result_json(res)["fit"]["rms_residual"] < 5.5  # 5 mm 3D RMS noise
    I = res.indices
    assert I["cm"]["value"] == pytest.approx(float(p.cm), abs=0.005)
    tr_ = I["torsion_ratio"]
    assert abs(tr_["value"] - float(p.torsion_ratio)) < 3 * tr_["stderr"]
    assert tr_["value"] == pytest.approx(float(p.torsion_ratio), rel=0.1)
    # a turn of more than 45 deg is named (Turning), with its size; nothing is withheld
    turning = [d for d in res.diagnostics if isinstance(d, dg.Turning)]
    if turn > 45:
        assert len(turning) == 1 and turning[0].degrees == pytest.approx(turn, abs=10)
    else:
        assert not turning


def _walker_traj(**kw):
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=3)
    return tr


@pytest.mark.parametrize(
    "case,match",
    [
        ("still", "standing still"),
        ("short", "shorter than one gait cycle|too short|no periodic"),
        ("missing", "every value is missing"),
        ("single", "only 1 joint"),
        ("inf", "infinite"),
    ],
)
def test_degenerate_input(case, match):
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=3)
    pos = np.array(tr.positions)
    if case == "still":
        pos[:] = pos[0]
        pos += np.arange(len(pos))[:, None, None] * np.array([0.01, 0, 0])
    elif case == "short":
        pos, tr = pos[:20], tr.slice(0, 20)
    elif case == "missing":
        pos[:] = np.nan
    elif case == "single":
        keep = pos[:, 11].copy()
        pos[:] = np.nan
        pos[:, 11] = keep
    elif case == "inf":
        pos[3, 4, 1] = np.inf
    with pytest.raises(GaitfitError, match=match):
        F.fit(tr.with_positions(pos) if case != "inf" else Trajectory.from_array(pos))


def test_optimistix_solver_agrees():
    # our structured LM against optimistix's Levenberg-Marquardt on the same problem
    p = pattern("0.98-0.25", torso_length=500.0)
    obs = _observe3d(p, fps=30, cycles=3, noise_mm=5.0, seed=3)
    a = F.fit(obs)
    b = F.fit(obs, options=F.FitOptions(solver="optimistix", max_steps=300))
    for k in ("cm", "torsion_ratio", "shoulder_hip_ratio"):
        assert a.indices[k]["value"] == pytest.approx(b.indices[k]["value"], rel=2e-3)


def test_start_follows_a_turning_tilted_torso_only_walk():
    # the start of a 3D fit (before any iteration): the heading of a walker who turns by
    # +60 deg starts turning the same way, the tilt of data recorded in a frame 35 deg off
    # the nearest axis is taken from the body, and with torso markers only the gait phase
    # comes from the shoulder-hip twist
    p = pattern("1.10-4.00", torso_length=500.0)
    p = dataclasses.replace(p, phase=0.3)
    tr = synthesize(p, fps=30, cycles=3, units="mm")
    pos, t = np.asarray(tr.positions), np.asarray(tr.times)
    h = np.deg2rad(60.0) * t / t[-1]
    Ry = np.zeros((h.size, 3, 3))  # the model's heading rotation about the vertical y
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 1, 1] = np.cos(h), np.sin(h), 1.0
    Ry[:, 2, 0], Ry[:, 2, 2] = -np.sin(h), np.cos(h)
    ctr = pos.mean(1, keepdims=True)
    turned = np.einsum("tij,tnj->tni", Ry, pos - ctr) + ctr
    theta, data, *_ = F.setup_3d(tr.with_positions(turned), None, None, None, F.FitOptions())
    heading = np.asarray(data.B) @ np.asarray(theta["heading"])
    turn = np.rad2deg(np.polyfit(t, heading, 1)[0] * t[-1])  # the spline's mean rate
    assert 45.0 < turn < 75.0, turn
    # tilt: rotate the data 35 deg about the data's x axis (body up is data y)
    a = np.deg2rad(35.0)
    Rx = np.array([[1.0, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    theta, data, *_ = F.setup_3d(tr.with_positions(pos @ Rx.T), None, None, None, F.FitOptions())
    up0 = np.asarray(data.R_align) @ np.asarray(tilt(*theta["tilt"])) @ [0.0, 1.0, 0.0]
    true_up = Rx @ [0.0, 1.0, 0.0]
    assert np.rad2deg(np.arccos(np.clip(up0 @ true_up, -1, 1))) < 6.0  # the walker's lean
    torso = ("r_shoulder", "l_shoulder", "r_hip", "l_hip")
    theta, *_ = F.setup_3d(tr.with_positions(pos @ Rx.T), torso, p.period_s, None, F.FitOptions())
    d = (float(theta["phase"]) - 0.3 + 0.5) % 1.0 - 0.5
    assert abs(d) < 0.05, float(theta["phase"])


def test_humerus_axial_rotation_is_recovered():
    # a walker built from the model itself with the humeri (and the femurs) turned about
    # their girdles' vertical (issue 13: Table 3's y = 0 the special case): the LM from
    # the start (axial 0) recovers the humerus axial angles; without the leaf (the
    # previous model) the arms are not fitted.  The priors are all but off: per frame an
    # axial turn is exactly matched by the humerus's flexion/abduction and the forearm's
    # abduction (elbow and wrist are points), so only the limbs' 3-harmonic Fourier
    # series tell it apart (data-only stderr of the constant ~290 deg at 5 mm noise,
    # 3 cycles): with the default weight its ridge prior decides it
    p = pattern("1.10-4.00", torso_length=500.0)
    tr = _observe3d(p, fps=30, cycles=3, noise_mm=0.0, seed=7)
    opts = F.FitOptions(prior_weight=1e-6)
    th0, data, *_ = F.setup_3d(tr, None, float(p.period_s), 1, opts)
    truth = dict(th0)
    truth["axial_arm"] = np.array([[12.0, 6.0, -4.0], [-8.0, -5.0, 7.0]])  # deg
    truth["axial"] = np.array([[4.0, 3.0, 0.0], [-3.0, 0.0, 2.0]])
    jd = F.to_jnp(data)
    jd = dataclasses.replace(jd, obs=F.predict(F.to_jnp(truth), jd))
    prior = F.make_prior(th0, opts.prior_weight, int(np.sum(data.w)) * 3)
    args = (jnp.asarray(0.0), jnp.asarray(400), jnp.asarray(1e-12), jnp.asarray(1e-12))
    th, _, ok, *_ = F.lm(F.to_jnp(th0), jd, prior, *args)
    assert bool(ok == F.RESULTS.successful)
    np.testing.assert_allclose(np.asarray(th["axial_arm"]), truth["axial_arm"], atol=0.05)
    np.testing.assert_allclose(np.asarray(th["axial"]), truth["axial"], atol=0.05)
    wrists = np.array([5, 6])

    def wrist_rms(theta):
        e = (np.asarray(F.predict(theta, jd)) - np.asarray(jd.obs))[:, wrists] / 500.0
        return float(np.sqrt(np.mean(np.sum(e**2, -1))))

    assert wrist_rms(th) < 1e-4  # torso units
    th_old = {k: v for k, v in F.to_jnp(th0).items() if k != "axial_arm"}
    prior_old = F.make_prior(th_old, opts.prior_weight, int(np.sum(data.w)) * 3)
    th2, *_ = F.lm(th_old, jd, prior_old, *args)
    # (the near-degeneracy: the previous model's arms are off by ~0.2 mm only)
    assert wrist_rms(th2) > 1e3 * wrist_rms(th)


def test_lane_refilled_batch_matches_single_fits():
    # reference.lm_many: 7 torso-only problems on 3 lanes refilled from the queue give the
    # same fits (steps, convergence, parameters) as lm one at a time
    rng = np.random.default_rng(5)
    torso = ("r_shoulder", "l_shoulder", "r_hip", "l_hip")
    opts = F.FitOptions(n_harmonics=1)
    probs = []
    for i, name in enumerate(PATTERNS[:7]):
        p = pattern(name, torso_length=500.0)
        tr = _observe3d(p, fps=30, cycles=1.0, noise_mm=5.0, seed=100 + i)
        tr = tr.with_positions(np.asarray(tr.positions)[:36])
        th, data, *_ = F.setup_3d(
            tr, torso, float(p.period_s) * (1 + 0.05 * rng.normal()), None, opts
        )
        data = dataclasses.replace(data, joints=F.observed_joints(data.w))
        prior = F.make_prior(th, opts.prior_weight, int(np.sum(data.w)) * 3)
        probs.append((F.to_jnp(th), F.to_jnp(data), prior))
    stack = jax.tree.map(lambda *a: jnp.stack(a), *probs)
    args = (jnp.asarray(0.0), jnp.asarray(200), jnp.asarray(1e-8), jnp.asarray(1e-8))
    th_b, steps_b, ok_b, cost_b = ref.lm_many(*stack, *args, lanes=3)
    assert bool(np.all(np.asarray(ok_b)))
    for i, pr in enumerate(probs):
        th1, steps1, res1, *_ = F.lm(*pr, *args)
        assert bool(res1 == F.RESULTS.successful)
        assert int(steps_b[i]) == int(steps1)
        x1 = np.asarray(ravel_pytree(th1)[0])
        xb = np.asarray(ravel_pytree(jax.tree.map(lambda a, i=i: a[i], th_b))[0])
        np.testing.assert_allclose(xb, x1, rtol=0, atol=1e-9 * max(1.0, np.abs(x1).max()))
    # and the fits found the walkers: Cm within 0.02 from one noisy cycle of 4 markers
    s, h = np.exp(np.asarray(th_b["log_s"])), np.exp(np.asarray(th_b["log_h"]))
    truth = [float(pattern(n).cm) for n in PATTERNS[:7]]
    assert np.max(np.abs(s / (s + h) - truth)) < 0.02
