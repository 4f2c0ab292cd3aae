"""A realistic synthetic walker: the thesis's walker with the freedoms real gait has.

For testing the analysis model (issue 13) against walkers it was not built from: the
shoulder and hip roll/yaw/pitch run with free phases (lags up to ``max_lag_deg`` from
Table 2's phase relation) and second harmonics, the femurs rotate axially (real hip
axial rotation keeps the leg plane near sagittal while the pelvis yaws: the knees and
ankles are turned back about the hip joint by a fraction of the hip yaw), the limb
Fourier coefficients are perturbed per side and the segment lengths differ between the
sides.  Walks straight along +x (torso units, y up, z right), with bounce.

The indices of such a walker (the truths of ``tests/fitting/test_coverage.py``) follow
the analysis model's definitions (:func:`gaitfit.fitting.uncertainty.derived`): the
rotation about an axis is the first-harmonic amplitude of that angle, the torsion ratio
shoulder yaw over hip yaw, ``Cm = s / (s + h)`` (Formula 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from ..core.params import table3_limb_coeffs
from ..core.trajectory import JOINTS, Trajectory
from .walker import joints_from_angles

__all__ = ["RealisticWalker", "random_walker", "realistic_positions", "realistic_trajectory"]

_TWO_PI = 2.0 * np.pi
# joints of the right and left sides (JOINTS order) and the leg points below each hip
_RIGHT = (1, 3, 5, 7, 9, 11)
_LEFT = (2, 4, 6, 8, 10, 12)
_LEGS = ((7, (9, 11)), (8, (10, 12)))


@dataclass(frozen=True)
class RealisticWalker:
    """One flexible walker (numpy; torso units and degrees).

    ``torso_amp`` (6,): first-harmonic amplitudes of shoulder roll, yaw, pitch and hip
    roll, yaw, pitch; ``torso_lag`` (6,): their phase lags from Table 2's phases (deg);
    ``torso_const`` (6,): constant angles (leans); ``torso_h2`` (6, 2): second-harmonic
    cos/sin coefficients; ``limb`` (8, 2, K): Table 3 Fourier coefficients per segment
    and side; ``seg_r``, ``seg_l`` (4,): femur, tibia, humerus, ulna per side;
    ``axial`` (fraction of the hip yaw undone by the femurs' axial rotation).
    """

    s: float
    h: float
    torso_amp: np.ndarray
    torso_lag: np.ndarray
    torso_const: np.ndarray
    torso_h2: np.ndarray
    limb: np.ndarray
    seg_r: np.ndarray
    seg_l: np.ndarray
    head: np.ndarray
    axial: float
    period_s: float = 1.1
    step: float = 1.2
    bounce: float = 0.04

    @property
    def cm(self) -> float:
        return self.s / (self.s + self.h)

    @property
    def shoulder_yaw(self) -> float:
        return float(self.torso_amp[1])

    @property
    def hip_yaw(self) -> float:
        return float(self.torso_amp[4])

    @property
    def torsion_ratio(self) -> float:
        return self.shoulder_yaw / self.hip_yaw


def random_walker(rng: np.random.Generator, *, max_lag_deg: float = 60.0) -> RealisticWalker:
    """A random flexible walker: widths, torso amplitudes and lags, second harmonics,
    perturbed limbs, asymmetric segments and hip axial rotation."""
    amp = np.array(
        [rng.uniform(1, 4), rng.uniform(2, 8), rng.uniform(0.5, 2)]
        + [rng.uniform(1, 4), rng.uniform(3, 8), rng.uniform(0.5, 2)]
    )
    lag = rng.uniform(-max_lag_deg, max_lag_deg, 6)
    const = np.array([0.0, 0.0, rng.uniform(-4, 4), 0.0, 0.0, rng.uniform(-6, 6)])
    limb = np.asarray(table3_limb_coeffs(3), float)
    limb = limb + rng.normal(size=limb.shape) * np.where(np.arange(limb.shape[-1]) < 3, 2.0, 0.7)
    seg = np.array([1.0, 1.0, 0.7, 0.6]) * rng.uniform(0.9, 1.1)
    asym = 1.0 + rng.uniform(-0.04, 0.04, 4)
    return RealisticWalker(
        s=float(rng.uniform(0.65, 1.0)),
        h=float(rng.uniform(0.5, 0.8)),
        torso_amp=amp,
        torso_lag=lag,
        torso_const=const,
        torso_h2=rng.normal(size=(6, 2)) * 0.6,
        limb=limb,
        seg_r=seg * asym,
        seg_l=seg / asym,
        head=np.array([0.35, 0.05]),
        axial=float(rng.uniform(0.3, 0.9)),
        period_s=float(rng.uniform(0.95, 1.2)),
    )


def _torso_angles(w: RealisticWalker, phi):
    """(6,) torso angles (deg): Table 2's phases (shoulder ``-sin, -cos``, hip ``sin,
    cos`` for roll and yaw; pitch ``cos``) shifted by the lags, plus constants and the
    second harmonic."""
    sign = jnp.array([-1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
    base = jnp.array([0.0, 0.25, 0.25, 0.0, 0.25, 0.25])  # sin -> 0, cos -> quarter cycle
    arg = _TWO_PI * (phi + base) - jnp.deg2rad(jnp.asarray(w.torso_lag))
    a = sign * jnp.asarray(w.torso_amp) * jnp.sin(arg) + jnp.asarray(w.torso_const)
    c2 = jnp.asarray(w.torso_h2)
    return a + c2[:, 0] * jnp.cos(2 * _TWO_PI * phi) + c2[:, 1] * jnp.sin(2 * _TWO_PI * phi)


def _frame(w: RealisticWalker, phi):
    """The 13 joints at phase ``phi`` (torso units, body axes, relative to Cm)."""
    ang = jnp.deg2rad(_torso_angles(w, phi))
    k = jnp.arange(1, (w.limb.shape[-1] - 1) // 2 + 1)
    basis = jnp.concatenate(
        [
            jnp.ones(1),
            jnp.stack([jnp.cos(_TWO_PI * k * phi), jnp.sin(_TWO_PI * k * phi)], -1).ravel(),
        ]
    )
    la = jnp.deg2rad(jnp.asarray(w.limb) @ basis)
    args = (w.s, w.h, ang[:3], ang[3:], la)
    Xr = joints_from_angles(*args, jnp.asarray(w.seg_r), jnp.asarray(w.head))
    Xl = joints_from_angles(*args, jnp.asarray(w.seg_l), jnp.asarray(w.head))
    X = Xr.at[jnp.array(_LEFT)].set(Xl[jnp.array(_LEFT)])
    # femur axial rotation: knee and ankle turned back about the hip (vertical axis)
    g = -w.axial * ang[4]
    c, s_ = jnp.cos(g), jnp.sin(g)
    R = jnp.array([[c, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c]])
    for hip, below in _LEGS:
        idx = jnp.array(below)
        X = X.at[idx].set(X[hip] + (X[idx] - X[hip]) @ R.T)
    return X


def realistic_positions(w: RealisticWalker, times) -> np.ndarray:
    """(T, 13, 3) joints at ``times`` (s): body axes, walking along +x, with bounce."""
    phis = jnp.asarray(times, float) / w.period_s
    X = jax.vmap(lambda p: _frame(w, p))(phis)
    off = jnp.stack([2 * w.step * phis, 2.0 - w.bounce * jnp.cos(2 * _TWO_PI * phis), 0 * phis], -1)
    return np.asarray(X + off[:, None, :])


def realistic_trajectory(
    w: RealisticWalker,
    *,
    fps: float = 60.0,
    cycles: float = 4.0,
    duration_s: float | None = None,
    torso_mm: float = 500.0,
) -> Trajectory:
    """The walker sampled into a :class:`Trajectory` in millimetres (torso ``torso_mm``),
    ``cycles`` gait cycles or ``duration_s`` seconds (a fixed frame count: batches of
    fits then share one compiled shape)."""
    dur = cycles * w.period_s if duration_s is None else duration_s
    times = np.arange(int(round(dur * fps))) / fps
    pos = realistic_positions(w, times) * torso_mm
    return Trajectory(
        positions=pos, times=times, joints=JOINTS, fps=fps, units="mm", coords="world"
    )
