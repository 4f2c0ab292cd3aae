"""The 3D rotation indices as line angles (issue 13, build item 2): equal to Table 2's
amplitudes for an upright thesis walker, and equal to the direct, model-free estimate of
the model's own joints when the walker leans (a lean mixes roll into yaw)."""

from pathlib import Path

import numpy as np
import pytest

from gaitfit import runtime
from gaitfit.core.rotations import tilt_np, torso_rotation
from gaitfit.fitting.forward import torso_angles, with_flex
from gaitfit.fitting.lines import heading_projector, heading_wobble, line_amplitudes_and_grad


def _theta(rng, lean=(0.0, 0.0)):
    th = with_flex(
        {
            "rot_s": np.array([2.0, -4.5, 3.0]),
            "rot_h": np.array([3.0, 6.0, -5.0]),
            "tilt": np.radians(np.asarray(lean, float)),
            "heading": rng.normal(size=6) * 0.01 + 0.7,
        }
    )
    return th


@runtime.float64
def test_upright_thesis_walker_gives_table2_amplitudes():
    th = _theta(np.random.default_rng(0))
    th["heading"] = np.full(6, 0.7)  # a constant heading: no wobble
    bbar = np.full(6, 1.0 / 6.0)
    val, _ = line_amplitudes_and_grad(th, bbar, np.zeros((2, 6)))
    # pitch is applied first, about the line itself: the lines' angles are the torso angles
    np.testing.assert_allclose(val, [2.0, 4.5, 3.0, 6.0], rtol=1e-10)


@runtime.float64
def test_leaning_flexible_walker_matches_brute_force_line_angles():
    """Against the line angles measured from rotated unit vectors in numpy, phase by phase,
    with harmonic regression (no DFT, no JAX): a 12 deg forward lean and a free phase."""
    rng = np.random.default_rng(1)
    th = _theta(rng, lean=(3.0, 12.0))
    th["torso_q"] = rng.normal(size=(2, 4)) * 2.0
    th["torso_h2"] = rng.normal(size=(6, 2)) * 1.0
    th["heading"] = np.full(6, 0.7)
    bbar = np.full(6, 1.0 / 6.0)
    h = 0.7
    Ry = np.array([[np.cos(h), 0, np.sin(h)], [0, 1, 0], [-np.sin(h), 0, np.cos(h)]])
    travel = Ry @ np.array([1.0, 0, 0])  # walking where the walker faces, level
    val, jac = line_amplitudes_and_grad(th, bbar, np.zeros((2, 6)), np.eye(3), travel)
    phi = np.linspace(0, 1, 400, endpoint=False)
    ang = np.radians(np.asarray(torso_angles(th, phi)))
    Tw = tilt_np(*th["tilt"]) @ Ry  # world: tilt applied outside the heading
    # the direct estimator's frame: up = the body vertical less its part along the travel
    uw = tilt_np(*th["tilt"]) @ np.array([0, 1.0, 0])
    uw = uw - (uw @ travel) * travel
    uw /= np.linalg.norm(uw)
    fw = travel - (travel @ uw) * uw
    fw /= np.linalg.norm(fw)
    rw = np.cross(fw, uw)
    X = np.stack([np.ones_like(phi), np.cos(2 * np.pi * phi), np.sin(2 * np.pi * phi)], -1)
    want = []
    for sl in (slice(0, 3), slice(3, 6)):
        v = np.stack([Tw @ np.asarray(torso_rotation(*a)) @ [0, 0, 1.0] for a in ang[:, sl]])
        roll = np.degrees(np.arcsin(v @ uw))
        yaw = np.degrees(np.arctan2(v @ fw, v @ rw))
        for y in (roll, yaw):
            c, *_ = np.linalg.lstsq(X, y, rcond=None)
            want.append(np.hypot(c[1], c[2]))
    np.testing.assert_allclose(val, want, rtol=1e-6)
    # the lean mixes the roll into the yaw: the yaws differ from the upright walker's
    upright = line_amplitudes_and_grad(
        {**th, "tilt": np.zeros(2)}, bbar, np.zeros((2, 6)), np.eye(3), travel
    )[0]
    assert np.all(np.abs(val[[1, 3]] - upright[[1, 3]]) > 0.03), (val, upright)
    # the gradient against central differences
    e = 1e-6
    for leaf in ("rot_h", "tilt", "torso_q"):
        for i in range(np.size(th[leaf])):
            tp, tm = dict(th), dict(th)
            tp[leaf] = np.array(th[leaf], float).reshape(-1).copy()
            tm[leaf] = tp[leaf].copy()
            tp[leaf][i] += e
            tm[leaf][i] -= e
            tp[leaf] = tp[leaf].reshape(np.shape(th[leaf]))
            tm[leaf] = tm[leaf].reshape(np.shape(th[leaf]))
            args = (bbar, np.zeros((2, 6)), np.eye(3), travel)
            fd = (
                line_amplitudes_and_grad(tp, *args)[0] - line_amplitudes_and_grad(tm, *args)[0]
            ) / (2 * e)
            np.testing.assert_allclose(jac[leaf][:, i], fd, rtol=1e-5, atol=1e-7)


def test_heading_wobble_at_the_gait_frequency_is_projected():
    t = np.linspace(0, 3.0, 300)
    phi = 0.3 + t / 1.1
    # a basis that holds a trend and the wobble exactly
    B = np.stack([np.ones_like(t), t, t**2, np.cos(2 * np.pi * phi), np.sin(2 * np.pi * phi)], -1)
    P = heading_projector(B, t, phi)
    coef = np.array([0.2, 0.1, -0.05, 0.03, -0.04])
    assert P @ coef == pytest.approx([0.03, -0.04], abs=1e-10)


def test_heading_wobble_is_read_about_the_walking_direction():
    # the facing spline and the walking direction part along a curve that a short
    # regression reads partly as a first harmonic: the wobble is the facing's minus the
    # direction's, under the direct estimator's design (trend degree 1 here)
    t = np.linspace(0, 2.7, 320)
    phi = 0.1 + t / 1.05
    w = 2 * np.pi * phi
    B = np.stack([np.ones_like(t), t, t**2, t**3, np.cos(w), np.sin(w)], -1)
    coef = np.array([0.3, 0.02, -0.01, 0.004, 0.002, -0.003])
    psi = 0.25 + 0.03 * t + 0.001 * np.cos(w) + 0.004 * np.sin(w)
    proj, w0 = heading_wobble(B, t, phi, psi, trend_deg=1)
    X = np.stack([np.ones_like(t), t, np.cos(w), np.sin(w), np.cos(2 * w), np.sin(2 * w)], -1)
    want = np.linalg.lstsq(X, B @ coef - psi, rcond=None)[0][2:4]
    assert proj @ coef + w0 == pytest.approx(want, abs=1e-12)
    # no direction: the facing's own wobble (heading_projector, a cubic trend)
    assert heading_wobble(B, t, phi)[0] @ coef == pytest.approx(heading_projector(B, t, phi) @ coef)


EXTERNAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "external"


@pytest.mark.timeout(600)
@pytest.mark.skipif(
    not (EXTERNAL / "cmu-mocap" / "35_01.amc").exists(), reason="external data not present"
)
@runtime.float64
def test_fitted_yaws_are_the_direct_reading_of_the_fitted_walker():
    # DESIGN.md: a rotation amplitude is the first harmonic of the line's angle with the
    # heading removed.  On a real walk (CMU 35_01 turns 9 deg in 2.6 cycles) the fitted
    # facing spline parts from the walking direction; the fit's yaws must still be what
    # the direct estimator reads off the fitted walker's own joints (before: 4.44 / 2.60
    # deg for 3.96 / 3.13).  The fit's joints, not the data: agreement with the data is
    # tests/fitting/test_real_gait.py.
    import warnings

    from gaitfit.app.analyze import load_input
    from gaitfit.core.trajectory import JOINTS, Trajectory
    from gaitfit.direct import direct_indices
    from gaitfit.fitting import fit

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = load_input(EXTERNAL / "cmu-mocap" / "35_01.amc")
        res = fit(traj)
        a, b = res.extra.get("window", (0, traj.n_frames))
        pred = np.asarray(res.predicted)
        times = np.asarray(traj.times)[a:b][: pred.shape[0]]
        own = Trajectory(positions=pred, times=times, joints=JOINTS, fps=traj.fps, units="m")
        d = direct_indices(own)
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        assert res.indices[part]["y"]["value"] == pytest.approx(d[part]["y"]["value"], abs=0.03)
