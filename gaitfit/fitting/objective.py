"""The objective: weighted data residuals, the pseudo-Huber loss and the weak priors.

Data residuals are ``(predicted - observed) * weight / unit`` (torso units), the robust
stage transforms each with a pseudo-Huber loss of scale ``delta``
(``r' ** 2 = 2 delta^2 (sqrt(1 + (r/delta)^2) - 1)``), and the priors add one residual
``c * (param - mean)`` per limb/segment/head/osc/tilt/width parameter.
:func:`residuals` is the whole residual vector (what optimistix minimises);
the LM uses the folded normal equations (:mod:`.normal`) with :func:`weighted_residuals`
and :func:`add_prior`.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from .forward import predict
from .population import POP_SIGMA
from .problem import FitData, Prior

__all__ = [
    "PRIOR_SD",
    "make_prior",
    "prior_residuals",
    "pseudo_huber",
    "pseudo_huber_and_slope",
    "unrobust",
    "data_residuals",
    "residuals",
    "weighted_residuals",
    "add_prior",
    "prior_terms",
    "prior_vectors",
]

#: prior standard deviations (parameter units; scaled by ``prior.w``), shared by
#: :func:`prior_residuals` and :func:`add_prior`.  ``tilt``: sd 3 rad, a regulariser
#: only: the up is aligned with the nearest coordinate axis, so data in an arbitrary
#: orientation need tilts of up to 55 deg, and the former 0.5 rad (which scales with the
#: data, as every prior here) pulled them and, through the near-degenerate hip pitch
#: (:func:`gaitfit.fitting.uncertainty.hip_pitch_check`), biased the hip pitch of rotated
#: synthetic walkers by 2-6 stderr.
PRIOR_SD = {
    "limb": 30.0,
    "log_seg": 0.3,
    "head": 0.3,
    "osc": 0.3,
    "tilt": 3.0,
    "log_s": 0.5,
    "log_h": 0.5,
    # the flexible torso (3D; forward.FLEX_KEYS), deg, mean 0 = Table 2: a weak ridge
    # that keeps the quadrature and second-harmonic terms identifiable where a torso
    # pair is barely seen, far wider than real gait needs (CMU: 1-4 deg)
    "torso_q": 10.0,
    "torso_h2": 5.0,
    # the hip line's constant roll and yaw against the shoulders' (3D): real 0-8 deg
    "torso_c": 10.0,
    # femur axial rotation (deg, mean 0 = Table 3's y = 0); real walkers 5-10 deg
    "axial": 15.0,
    # its second harmonic (deg, mean 0): real hip yaw's second harmonic is ~1 deg
    "axial_h2": 5.0,
    # humerus axial rotation (deg, mean 0 = Table 3's y = 0): the arm's swing plane
    # turned about the shoulder girdle's vertical.  With elbow and wrist as points it is
    # matched frame by frame by the humerus's flexion/abduction and the forearm's
    # abduction; only the limbs' truncated Fourier series separate it (data-only stderr
    # of the constant ~290 deg, of cos/sin ~30-70 deg: 3 cycles, 5 mm noise), so this
    # ridge decides it on real data
    "axial_arm": 20.0,
    # segment-length asymmetry d (right L (1 + d), left L (1 - d)); real: a few %
    "seg_asym": 0.05,
    # the constant shoulder and hip pitch (deg, mean 0; Table 2's a_z, b_z): only second
    # order where the limbs hang free of them (torso markers; real data)
    "pitch": 10.0,
}

#: the flexible leaves whose mean-0 ridge (:data:`PRIOR_SD`) is relaxed in 3D
FLEX_RIDGES = ("torso_q", "torso_h2", "torso_c", "axial", "axial_h2")

#: 3D fits: the limb prior and the :data:`FLEX_RIDGES` are this many times weaker than
#: in 2D.  3D joints determine them; at the 2D strength they shrank a realistic walker's
#: hip yaw toward Table 2 by 2 % with no noise at all (the legs' prior pulled on the
#: pelvis through the hip joints; ``scripts/coverage.py``: hip yaw covered 55 % of the
#: time at 1 stderr, z median -0.75).  In 2D they resolve the depth a view does not see.
RELAX_3D = 10.0

#: which rotation components the ``pitch`` prior holds (x, y: none; z: the constant)
_PITCH = np.array([0.0, 0.0, 1.0])


def make_prior(theta, weight: float, n_data: int, view=None, population=None) -> Prior:
    """The priors centred on the start ``theta`` (Table 3 limbs, measured proportions),
    weight ``weight * sqrt(n_data / 1000)`` so they stay weak as the data grow.
    ``view`` (2D): :attr:`Prior.view`, a known camera (``None``: fitted).
    ``population`` (2D): ``{leaf: (mean, sd)}``
    (:func:`gaitfit.fitting.population.population_stats`): those leaves of ``theta``
    get the population prior, residual ``POP_SIGMA * (value - mean) / sd``, instead of
    the mean-0 ridge of :data:`PRIOR_SD`."""
    pop_mean = pop_coef = None
    if population is not None:
        keys = [k for k in population if k in theta]
        pop_mean = {k: np.asarray(population[k][0], dtype=float) for k in keys}
        pop_coef = {k: POP_SIGMA / np.asarray(population[k][1], dtype=float) for k in keys}
    limb_scale = np.ones_like(np.asarray(theta["limb"]))
    limb_scale[..., 3:] = 3.0  # higher harmonics held closer to Table 3
    relax = RELAX_3D if "tilt" in theta else 1.0  # 3D (a 2D fit has a camera instead)
    limb_scale = limb_scale / relax
    return Prior(
        w=np.asarray(weight * math.sqrt(max(n_data, 1) / 1000.0)),
        limb=np.asarray(theta["limb"], dtype=float),
        limb_scale=np.asarray(limb_scale, dtype=float),
        log_seg=np.asarray(theta["log_seg"], dtype=float),
        head=np.asarray(theta["head"], dtype=float),
        # the measured widths (or the defaults where a pair is never seen): holds the
        # widths where no fitted joint pins them (legs only: s moves the joints only
        # through Cm's height, which the path absorbs; the LM drifted along that valley
        # for 200 steps); the data outweigh it wherever the shoulders and hips are seen
        log_s=np.asarray(theta["log_s"], dtype=float),
        log_h=np.asarray(theta["log_h"], dtype=float),
        view=None if view is None else np.asarray(view, dtype=float),
        pop_mean=pop_mean,
        pop_coef=pop_coef,
        flex_scale=1.0 / relax,
    )


def prior_residuals(theta, prior: Prior):
    """The prior residuals (flat)."""
    w, sd = prior.w, PRIOR_SD
    r_limb = (theta["limb"] - prior.limb) / sd["limb"] * prior.limb_scale
    r_seg = (theta["log_seg"] - prior.log_seg) / sd["log_seg"]
    r_head = (theta["head"] - prior.head) / sd["head"]
    r_osc = theta["osc"].reshape(-1) / sd["osc"]
    r_tilt = theta["tilt"] / sd["tilt"] if "tilt" in theta else jnp.zeros(0)
    pop = prior.pop_mean or {}
    r_flex = [
        theta[k].reshape(-1) / sd[k] * (prior.flex_scale if k in FLEX_RIDGES else 1.0)
        for k in ("torso_q", "torso_h2", "torso_c", "axial", "axial_h2", "axial_arm", "seg_asym")
        if k in theta and k not in pop
    ]
    r_flex += [theta[k][2:3] / sd["pitch"] for k in ("rot_s", "rot_h")]
    r_wid = jnp.stack(
        [
            (theta["log_s"] - prior.log_s) / sd["log_s"],
            (theta["log_h"] - prior.log_h) / sd["log_h"],
        ]
    )
    r = w * jnp.concatenate([r_limb.reshape(-1), r_seg, r_head, r_osc, r_tilt, r_wid, *r_flex])
    r_pop = [((theta[k] - pop[k]) * prior.pop_coef[k]).reshape(-1) for k in sorted(pop)]
    r = jnp.concatenate([r, *r_pop])
    if prior.view is not None and "az" in theta:
        v = prior.view
        r_view = v[:, 1] * (jnp.stack([theta["az"], theta["el"]]) - v[:, 0])
        r = jnp.concatenate([r, r_view])
    return r


def pseudo_huber(r, delta):
    """The residual whose square is ``2 delta^2 (sqrt(1 + (r/delta)^2) - 1)``."""
    a = r / delta
    return jnp.sign(r) * delta * jnp.sqrt(2.0 * (jnp.sqrt(1.0 + a * a) - 1.0) + 1e-300)


def pseudo_huber_and_slope(r, delta):
    """:func:`pseudo_huber` and its derivative ``d r' / d r`` (1 at ``r = 0``)."""
    a = r / delta
    q = jnp.sqrt(1.0 + a * a)
    v = jnp.sqrt(2.0 * (q - 1.0) + 1e-300)
    rr = jnp.sign(r) * delta * v
    # d rr / d r = a / (q v) * sign(r) ... = 1 / (q * sqrt(2 (q-1)) / |a|); -> 1 at r = 0
    slope = jnp.where(jnp.abs(a) < 1e-6, 1.0, jnp.abs(a) / (q * jnp.maximum(v, 1e-300)))
    return rr, slope


def unrobust(rr: np.ndarray, delta: float) -> np.ndarray:
    """Invert the pseudo-Huber residual transform: plain residuals from robust ones."""
    q = 1.0 + rr**2 / (2.0 * delta**2)
    return np.sign(rr) * delta * np.sqrt(np.maximum(q**2 - 1.0, 0.0))


def data_residuals(theta, data: FitData):
    """Plain weighted data residuals (flat, torso units)."""
    pred = predict(theta, data)
    r = (pred - data.obs) * data.w[..., None] / data.unit
    return r.reshape(-1)


def residuals(theta, args):
    """The whole residual vector: (robust when ``delta > 0``) data, then priors.
    ``args = (data, prior, delta)`` (optimistix's ``fn(y, args)``)."""
    data, prior, delta = args
    r = data_residuals(theta, data)
    r = jnp.where(delta > 0, pseudo_huber(r, jnp.maximum(delta, 1e-12)), r)
    return jnp.concatenate([r, prior_residuals(theta, prior)])


def weighted_residuals(y, obs, w, unit, delta):
    """Weighted data residuals of predictions ``y`` (flat; pseudo-Huber transformed when
    ``delta > 0``) and the factor (shape of ``y``) that turns ``d y`` into
    ``d residual`` row by row."""
    wt = (w / unit)[..., None]
    r = ((y - obs) * wt).reshape(-1)
    rr, slope = pseudo_huber_and_slope(r, jnp.maximum(delta, 1e-12))
    robust = delta > 0
    row = jnp.broadcast_to(wt, y.shape)
    row = jnp.where(robust, row * slope.reshape(y.shape), row)
    return jnp.where(robust, rr, r), row


def prior_vectors(theta, prior: Prior):
    """The weak priors' coefficients and means ``(c, m)`` (flat, ``ravel_pytree`` order
    of ``theta``; they depend on ``theta``'s structure only, not its values).  Each
    prior residual of :func:`prior_residuals` is ``c * (param - mean)`` for one
    parameter (and each parameter has at most one), so the priors' Jacobian is the
    diagonal ``c`` (0 for a parameter without a prior): written down per leaf (no
    Jacobian is formed)."""
    w, sd = prior.w, PRIOR_SD
    coef = {"limb": w * prior.limb_scale / sd["limb"]}
    for k in (
        "log_seg",
        "head",
        "osc",
        "tilt",
        "log_s",
        "log_h",
        "torso_q",
        "torso_h2",
        "torso_c",
        "axial",
        "axial_h2",
        "axial_arm",
        "seg_asym",
    ):
        if k in theta:
            coef[k] = w * jnp.ones_like(theta[k]) / sd[k]
            if k in FLEX_RIDGES:
                coef[k] = coef[k] * prior.flex_scale
    for k in ("rot_s", "rot_h"):
        coef[k] = w * _PITCH / sd["pitch"]
    mean = {k: getattr(prior, k) for k in ("limb", "log_seg", "head", "log_s", "log_h")}
    for k in prior.pop_mean or {}:  # the population prior (2D), not scaled by w
        coef[k], mean[k] = prior.pop_coef[k], prior.pop_mean[k]
    if prior.view is not None and "az" in theta:  # a known camera (2D)
        for i, k in enumerate(("az", "el")):
            coef[k], mean[k] = prior.view[i, 1] * jnp.ones_like(theta[k]), prior.view[i, 0]
    c_all, m_all = [], []
    for k in sorted(theta):
        v = jnp.reshape(theta[k], -1)
        if coef.get(k) is None:
            c_all.append(jnp.zeros_like(v))
        else:
            c_all.append(jnp.broadcast_to(jnp.reshape(coef[k], -1), v.shape))
        m_all.append(
            jnp.broadcast_to(jnp.reshape(mean[k], -1), v.shape) if k in mean else jnp.zeros_like(v)
        )
    return jnp.concatenate(c_all), jnp.concatenate(m_all)


def prior_terms(theta, prior: Prior, cm=None):
    """The weak priors' coefficients and residuals ``(c, pr)`` (flat, ``ravel_pytree``
    order): ``pr = c * (param - mean)`` (:func:`prior_vectors`; ``cm``: their ``(c, m)``
    if already at hand, e.g. computed once before a solver's loop)."""
    c, m = prior_vectors(theta, prior) if cm is None else cm
    flat = jnp.concatenate([jnp.reshape(theta[k], -1) for k in sorted(theta)])
    return c, c * (flat - m)


def add_prior(theta, prior: Prior, H, g):
    """Add the weak priors' Gauss-Newton terms (:func:`prior_terms`: ``H + diag(c^2)``,
    ``g + c * pr``).  Returns ``(H, g, residuals)``."""
    c, pr = prior_terms(theta, prior)
    return H + jnp.diag(c * c), g + c * pr, pr
