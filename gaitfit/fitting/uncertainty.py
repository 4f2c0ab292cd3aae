"""Covariance, the indices with their standard errors, and identifiability as typed flags.

``cov = s^2 (J^T J)^-1`` from the *data* rows only (the weak priors that steady the limb
parameters are left out, so they never make an index look identified), ``s^2`` the
residual variance inflated by the residuals' lag-1 autocorrelation (model misfit on real
data is correlated in time); standard errors of Cm (Formula 1), the torsion ratio and
the shoulder/hip ratio by the delta method.  An index whose standard error shows that
the data cannot pin it down comes back null with a :mod:`.diagnostics` flag; so does the
constant hip pitch where it is near-degenerate with the body tilt and the residuals show
systematic misfit (:func:`hip_pitch_check`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..core.bodyframe import SIDEWAYS_SHARE, sideways_share
from ..core.rotations import tilt_np
from ..core.trajectory import JOINT_INDEX as _J
from ..direct import local_heading, trend_degree, walking_up
from ..errors import GaitfitError
from ..indices import cutting_torsion_index
from ..model.walker import body_joints
from . import diagnostics as dg
from .forward import predict, walker_of
from .lines import heading_wobble, line_amplitudes_and_grad
from .normal import frame_scores
from .objective import prior_vectors
from .problem import FitData, plain_residuals

__all__ = [
    "HAC_CYCLES",
    "newey_west",
    "covariance",
    "first_harmonic",
    "derived",
    "index_entry",
    "unreliable_hips",
    "hip_pitch_check",
    "fitted_walker",
    "Assessment",
    "assess",
]


#: Newey-West bandwidth of the HAC covariance, in gait cycles (Bartlett kernel)
HAC_CYCLES = 0.5


def newey_west(S: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West long-run covariance ``sum_l k(l) (G_l + G_l^T)`` of the rows of ``S``
    (T, P) (Bartlett weights ``k(l) = 1 - l / (lags + 1)``, ``G_l = S[l:]^T S[:-l]``)."""
    om = S.T @ S
    for lag in range(1, min(lags, S.shape[0] - 1) + 1):
        G = S[lag:].T @ S[:-lag]
        om += (1.0 - lag / (lags + 1.0)) * (G + G.T)
    return om


def covariance(
    th, data: FitData, Hd, r, T_real: int, dim: int, scores=None, prior_h=None, H_unit=None
):
    """Covariance of the flat parameters from the data-only Gauss-Newton matrix ``Hd``
    and the plain residuals ``r``.  Returns ``(cov, flat, rho, sigma, active)``: the
    lag-1 autocorrelation ``rho`` (clipped to [0, 0.95]), the residual SD ``sigma``
    (torso units) and the mask of parameters some datum depends on.

    With ``scores`` (T, P), the per-frame scores ``J_t^T r_t``
    (:func:`gaitfit.fitting.normal.frame_scores`), the covariance is the HAC sandwich
    ``H^-1 Omega H^-1`` with ``Omega`` the Newey-West sum of the scores over
    :data:`HAC_CYCLES` of a cycle (residuals correlated in time, as the misfit of a
    model to a real walker is, leave it honest), times ``n / dof``; without, the
    former ``s^2 (1 + rho) / (1 - rho) H^-1``.

    The flexible model (``torso_q`` present) has an exact gauge freedom: shifting the
    gait phase while turning every free-phase Fourier pair (torso, limbs, oscillation,
    axial rotation) back leaves every joint where it was; only the limbs' weak prior
    (left out here) pins it.  Every index is invariant under it (amplitudes, widths,
    period), so its gradient is orthogonal to that direction and any gauge fixing gives
    the same index covariance: the phase's own diagonal is raised to the largest one
    (without this, the near-null direction's 1e14-sized variance leaked into the yaws'
    stderr through rounding: 07_01's shoulder yaw 4.5 +- 3.2 deg against +- 0.4).

    ``prior_h`` (flat, the priors' Gauss-Newton diagonal ``c^2`` of
    :func:`~.objective.prior_vectors`; 2D fits): the posterior covariance
    ``s^2 k (Hd + k prior_h)^-1``: the data's information deflated by the lag-1
    inflation ``k``, the priors' not, over the parameters some datum depends on.  In 2D the flexible leaves are
    held by the population prior of real walkers, not by the image (a single view
    trades them against the yaws and widths): data-only, their near-null directions
    swamped Cm and the torsion ratio (thesis walker 1.10-4.00 tracked at 30 deg: Cm
    stderr 0.05, torsion withheld), with the prior they carry the real walkers' spread.

    ``H_unit`` (3D, limbs weighted ``lw`` < 1, :data:`~.start.LIMB_WEIGHT_3D`): the
    data-only Gauss-Newton matrix at the same point with every joint weighted 1, ``Hd``
    then at the fit's weights (both plain least squares).  Without ``scores`` the
    covariance is then the sandwich of weighted least squares with one residual variance
    per class, ``H^-1 (s_t^2 H_t + lw^4 s_l^2 H_l) H^-1`` (``H_l = (H_unit - Hd) /
    (1 - lw^2)`` the limbs' unit-weight part, ``H_t = Hd - lw^2 H_l`` the rest, ``s^2``
    from the plain residuals of each class), times the lag-1 inflation: ``s^2 H^-1``
    holds only for weights proportional to the inverse residual SD (a thesis walker in
    3D with 8 mm noise: 95 % intervals covered 0.82 with it).
    """
    flat = np.concatenate([np.asarray(th[k], float).reshape(-1) for k in sorted(th)])
    Hd = np.asarray(Hd)
    w = np.repeat(np.asarray(data.w).reshape(-1), dim) > 0
    rv = r[w]
    active = np.diag(Hd) > 0
    pa = int(active.sum())
    n = int(w.sum())
    dof = max(n - pa, 1)
    s2 = float(rv @ rv) / dof
    # lag-1 autocorrelation of residual time series -> variance inflation
    R = r.reshape(data.obs.shape)[:T_real]
    W = np.asarray(data.w)[:T_real]
    num, den = 0.0, 0.0
    for j in range(R.shape[1]):
        for d in range(R.shape[2]):
            ok = (W[1:, j] > 0) & (W[:-1, j] > 0)
            a, b = R[1:, j, d][ok], R[:-1, j, d][ok]
            num += float(a @ b)
            den += float(b @ b)
    rho = float(np.clip(num / den, 0.0, 0.95)) if den > 0 else 0.0
    infl = (1 + rho) / (1 - rho)
    JTJ = Hd[np.ix_(active, active)].copy()
    if prior_h is not None:
        JTJ[np.diag_indices_from(JTJ)] += np.asarray(prior_h, float)[active] * infl
    if "torso_q" in th:  # the flexible model: fix the phase gauge (see below)
        offs = np.cumsum([0] + [int(np.size(th[k])) for k in sorted(th)])
        i_ph = int(offs[sorted(th).index("phase")])
        if active[i_ph]:
            j = int(np.sum(active[:i_ph]))
            JTJ[j, j] += float(np.max(np.diag(JTJ)))
    evals, evecs = np.linalg.eigh(JTJ)
    floor = max(evals.max(), 1e-300) * 1e-14
    inv = (evecs / np.maximum(evals, floor)) @ evecs.T
    cov = np.zeros((Hd.shape[0], Hd.shape[0]))
    idx = np.where(active)[0]
    cov[np.ix_(idx, idx)] = inv * s2 * infl
    wj = np.asarray(data.w)
    lw = float(wj[(wj > 0) & (wj < 1)].max()) if np.any((wj > 0) & (wj < 1)) else 1.0
    if H_unit is not None and lw < 1.0:
        H_l = (np.asarray(H_unit) - Hd) / (1.0 - lw**2)
        H_t = Hd - lw**2 * H_l
        rp = plain_residuals(r, data)
        cls = np.repeat(wj.reshape(-1), dim)
        var = []
        for m in (cls >= 1.0, (cls > 0) & (cls < 1.0)):
            k = int(m.sum())
            var.append(float(rp[m] @ rp[m]) / max(k * dof / n, 1.0) if k else 0.0)
        meat = var[0] * H_t + lw**4 * var[1] * H_l
        cov[np.ix_(idx, idx)] = inv @ meat[np.ix_(active, active)] @ inv * infl
    if scores is not None:
        t = np.asarray(data.t)
        dt = float(np.median(np.diff(t[:T_real]))) if T_real > 1 else 1.0
        lags = max(1, int(round(HAC_CYCLES * math.exp(float(th["log_T"])) / dt)))
        S = np.asarray(scores)[:T_real][:, active]
        om = newey_west(S, lags) * (n / dof)
        cov = np.zeros_like(cov)
        cov[np.ix_(idx, idx)] = inv @ om @ inv
    return cov, flat, rho, float(np.sqrt(s2)), active


def first_harmonic(th, part: str, axis: int) -> tuple[float, dict]:
    """The rotation index about ``axis`` (0 roll, 1 yaw) of ``part`` (``"s"`` shoulder,
    ``"h"`` hip): the first-harmonic amplitude at the gait frequency of that line's
    angle in the body frame (deg), ``sqrt(a^2 + q^2)`` of Table 2's amplitude ``a`` and
    the flexible model's quadrature term ``q`` (:data:`~.forward.FLEX_KEYS`); ``|a|``
    for the thesis's model.  Returns ``(value, {(leaf, flat index in leaf): d/d})``."""
    a = float(np.asarray(th["rot_" + part])[axis])
    if "torso_q" not in th:
        return abs(a), {("rot_" + part, axis): float(np.sign(a)) or 1.0}
    row = 0 if part == "s" else 1
    q = float(np.asarray(th["torso_q"])[row, axis])
    A = math.hypot(a, q)
    if A < 1e-12:
        return 0.0, {("rot_" + part, axis): 1.0}
    return A, {("rot_" + part, axis): a / A, ("torso_q", 4 * row + axis): q / A}


#: a 3D walker whose fitted facing turns more than this (deg) over the fitted frames is
#: warned about (:class:`~.diagnostics.Turning`): a 90 deg turn in a short recording
#: gave torsion 1.9-2.2 for 0.75 with no warning; the CMU walks turn 1-9 deg
TURN_WARN_DEG = 45.0

#: the most the walking direction may part from the fitted facing (deg) to be used
PSI_MAX_DEG = 15.0


def _trend_degree(t, lT) -> int:
    """The direct estimator's trend degree for these frames (``min(3, cycles // 2)``,
    :func:`gaitfit.direct.direct_indices`)."""
    return trend_degree(float(np.ptp(t)) / math.exp(float(lT)))


#: compiled once per padded frame bucket; run eagerly, op by op, the prediction cost
#: 0.4 s per file (``benchmarks/README.md``, analyze_many.py)
_predict = jax.jit(predict)


def walking_direction(th, data: FitData, T_real: int):
    """(T_real,) the fitted walker's walking direction (rad) about the model's body
    vertical, in the heading's convention (``rot_y(psi) e_x`` in the axes
    ``R_align tilt``): the direct estimator's local heading
    (:func:`gaitfit.direct.local_heading`, the derivative of a smooth fit to the
    pelvis path) of the model's own predicted joints, so that the fitted yaws are read
    about the walking direction as the direct ones are (DESIGN.md: "the heading
    removed"), not about the fitted facing spline.  ``None`` where it cannot be found
    (then the yaws are read about the facing's trend)."""
    pred = np.asarray(_predict(jax.tree.map(jnp.asarray, th), data))[:T_real]
    t = np.asarray(data.t)[:T_real]
    try:
        f, _ = local_heading(pred, t, math.exp(float(th["log_T"])), walking_up(pred))
    except GaitfitError:
        return None
    A = np.asarray(data.R_align) @ tilt_np(*(float(x) for x in np.asarray(th["tilt"])))
    fl = f @ A  # A^T f per frame; rot_y(psi) e_x = (cos psi, 0, -sin psi)
    psi = np.unwrap(np.arctan2(-fl[:, 2], fl[:, 0]))
    # a direction that parts from the fitted facing by more than PSI_MAX_DEG (a walker
    # slowing to a stop or turning back at the window's end: the path's derivative
    # swings; KinectGait Person017: 197 deg where the facing turns 22) is not a
    # walking direction: the facing's trend is used instead
    d = psi - np.asarray(data.B)[:T_real] @ np.asarray(th["heading"], float)
    if np.max(np.abs(d - np.median(d))) > math.radians(PSI_MAX_DEG):
        return None
    return psi


def derived(th, flat_size: int, lines=None) -> tuple[dict, np.ndarray]:
    """Derived indices and their gradients (10, P) w.r.t. the flat parameter vector
    (delta method): rows cm, torsion ratio, s/h, period, shoulder rotation x y z, hip
    rotation x y z.  The x and y rotations are first-harmonic amplitudes: of the lines'
    angles in the body frame for a 3D fit (``th`` has ``tilt``; ``lines``: ``(bbar,
    proj)`` of :func:`~.lines.line_amplitudes`), else of the torso angles
    (:func:`first_harmonic`); z is the constant pitch; the torsion ratio is shoulder yaw
    over hip yaw (Table 2's ``a_y / b_y`` for the thesis's model)."""
    offsets, o = {}, 0  # ravel_pytree order: sorted keys, each leaf raveled
    for k in sorted(th):
        n = int(np.size(th[k]))
        offsets[k] = np.arange(o, o + n)
        o += n
    assert o == flat_size
    ls, lh, lT = (float(np.asarray(th[k])) for k in ("log_s", "log_h", "log_T"))
    s, h, T = math.exp(ls), math.exp(lh), math.exp(lT)
    rs, rh = np.asarray(th["rot_s"], float), np.asarray(th["rot_h"], float)
    amp = {(p, k): first_harmonic(th, p, k) for p in "sh" for k in range(2)}
    if "tilt" in th and lines is not None:  # 3D: the lines' angles (issue 13, item 2)
        val, jac = line_amplitudes_and_grad(th, *lines)
        for i, key in enumerate((("s", 0), ("s", 1), ("h", 0), ("h", 1))):
            grads = {
                (leaf, j): float(jac[leaf][i, j]) for leaf in jac for j in range(jac[leaf].shape[1])
            }
            amp[key] = (float(val[i]), {k: v for k, v in grads.items() if v != 0.0})
    A, B = amp[("s", 1)][0], amp[("h", 1)][0]
    vals = {
        "cm": s / (s + h),
        "torsion_ratio": A / max(B, 1e-300),
        "shoulder_hip_ratio": s / h,
        "period_s": T,
        "rot_s": np.array([amp[("s", 0)][0], A, rs[2]]),
        "rot_h": np.array([amp[("h", 0)][0], B, rh[2]]),
    }
    G = np.zeros((10, flat_size))

    def put(row, grads, factor=1.0):
        for (leaf, i), d in grads.items():
            G[row, offsets[leaf][i]] += factor * d

    i_s, i_h, i_T = offsets["log_s"][0], offsets["log_h"][0], offsets["log_T"][0]
    G[0, i_s] = s * h / (s + h) ** 2
    G[0, i_h] = -s * h / (s + h) ** 2
    put(1, amp[("s", 1)][1], 1.0 / max(B, 1e-300))
    put(1, amp[("h", 1)][1], -A / max(B * B, 1e-300))
    G[2, i_s] = s / h
    G[2, i_h] = -s / h
    G[3, i_T] = T
    for k in range(2):
        put(4 + k, amp[("s", k)][1])
        put(7 + k, amp[("h", k)][1])
    G[6, offsets["rot_s"][2]] = 1.0
    G[9, offsets["rot_h"][2]] = 1.0
    return vals, G


def index_entry(value, stderr, *, null=False) -> dict:
    """``{"value": float|None, "stderr": float|None}`` (null where not identified)."""
    if null or value is None or not np.isfinite(value):
        return {"value": None, "stderr": None}
    se = None if stderr is None or not np.isfinite(stderr) else float(stderr)
    return {"value": float(value), "stderr": se}


#: a joint seen in fewer than this fraction of the frames, its partner in at least
#: :data:`SEEN_PARTNER`, counts as never seen (:func:`unseen_joint`)
SEEN_MIN, SEEN_PARTNER = 0.1, 0.5


def unseen_joint(valid, rho) -> dg.UnseenJoint | None:
    """A flag when one hip (or shoulder) was (almost) never seen while the other was,
    and the residuals are correlated in time (``rho`` > 0.5), else ``None``.

    Issue 13 item 4 ("a joint never seen"): the depth-occluded 45 deg video of CMU 07_01
    hides the far hip in every frame; its width and the hip yaw then come from the legs'
    and the near hip's motion through the model's structure alone.  Where the model
    follows the walker (thesis walkers: white residuals) that inference holds (the
    nine Table 4 patterns through depth-occluded video, tests/video/test_video_fit.py);
    where it does not (real gait: r 0.67-0.71), the fit read 12.2 +- 2.4 deg hip yaw for
    6.0 and Cm 0.619 +- 0.013 for 0.649 (measured, docs/video_validation.md)."""
    if rho <= 0.5:
        return None
    seen = np.asarray(valid).mean(axis=0)
    pairs = (("hip", ("r_hip", "l_hip")), ("shoulder", ("r_shoulder", "l_shoulder")))
    for part, (a, b) in pairs:
        fa, fb = float(seen[_J[a]]), float(seen[_J[b]])
        for j, f, g in ((a, fa, fb), (b, fb, fa)):
            if f < SEEN_MIN and g >= SEEN_PARTNER:
                return dg.UnseenJoint(j, part, f, float(rho))
    return None


def unreliable_hips(obs, valid, L0) -> dg.UnreliableHips | None:
    """A flag when the hip points cannot carry hip indices, else ``None``.

    Hip joint centres are rigid points about 0.35-0.4 torso lengths apart (CMU 02_01:
    194 mm for a 511 mm torso).  Points much closer (< 0.3 torso) whose separation also
    changes by more than 10 % (SD) from frame to frame are not joint centres (the Kinect
    v1 skeleton's hips are 7-13 cm apart and jitter by 2-3 cm): hip rotations, Cm, the
    shoulder/hip ratio and the torsion ratio would rest on noise and are withheld.
    """
    ok = valid[:, _J["r_hip"]] & valid[:, _J["l_hip"]]
    if ok.sum() < 8 or not L0 > 0:
        return None
    d = np.linalg.norm(obs[ok, _J["r_hip"]] - obs[ok, _J["l_hip"]], axis=-1)
    med = float(np.median(d))
    cv = float(np.std(d)) / med if med > 0 else np.inf
    if med / L0 < 0.3 and cv > 0.1:
        return dg.UnreliableHips(med / L0, cv)
    return None


def hip_pitch_check(value, stderr, var, h_ii, rho, sigma) -> dg.Diagnostic | None:
    """A flag when the fitted constant hip pitch (``rot_h[2]``) is not identified, else
    ``None``.  ``var``: its variance; ``h_ii``: its diagonal of the data-only ``J^T J``.

    To first order a constant pitch of the hip structure about Cm moves the joints as a
    body tilt (``tilt`` turns the hip points about Cm; the path absorbs the shift) plus a
    constant flexion of both thighs (fitted femur offsets) does: what tells them apart
    are second-order terms, products of the pitch with the roll, yaw and limb angles (a
    pitched hip structure rolls and yaws about tilted axes).  The variance inflation
    ``vif = var * h_ii / (s^2 * inflation)`` (variance over the variance with every other
    parameter held fixed) measures that: 4000-13000 in every 3D fit, synthetic or real,
    against about 100 in 2D, where the image vertical fixes the tilt.  On data that follow
    the model (white residuals) those terms suffice (the hip pitch of rotated synthetic
    walkers is recovered with calibrated stderrs).  Where the residuals are strongly
    correlated in time (the model does not follow the walker) they are driven by the
    misfit instead: on CMU 35_01 the pelvis's obliquity runs about 45 deg off the model's
    roll phase (as much in step with the yaw as with the roll), which the model cannot
    follow, and the hip pitch went from -26.5 +- 8.4 to -0.7 +- 11.2 deg when the first
    10 % of the frames were cut.
    """
    s2 = sigma**2 * (1 + rho) / (1 - rho)
    vif = var * h_ii / s2 if s2 > 0 else 0.0
    if vif > 1000.0 and rho > 0.5 and sigma > 1e-4:
        return dg.HipPitchDegenerate(float(vif), float(rho))
    if not np.isfinite(stderr) or stderr > max(2.0, abs(value)):
        return dg.HipPitchUnidentified(float(stderr))
    return None


_scores = jax.jit(frame_scores)


@eqx.filter_jit
def _side_cycle(wp):
    """The walker's joints over one cycle (120 phases), body axes: one compiled call
    (op-by-op evaluation compiled ~100 small kernels on every cold start)."""
    phis = jnp.linspace(0.0, 1.0, 120, endpoint=False)
    return jax.vmap(lambda ph: body_joints(wp, ph))(phis)


def fitted_walker(th):
    """The fitted :class:`~gaitfit.core.params.WalkerParams` with the *signed* rotation
    amplitudes (a negative yaw is a reversed phase relation; ``tree_at`` skips
    WalkerParams' user-facing ">= 0" check), in the data's length units."""
    keep = {k: v for k, v in th.items() if k not in ("path", "heading", "az", "el", "tilt", "osc")}
    keep = {k: np.asarray(v) for k, v in keep.items()}
    for part in "sh":  # the flexible model: the signed first-harmonic amplitudes
        rot = np.array(keep["rot_" + part], float)
        for k in range(2):
            sign = -1.0 if rot[k] < 0 else 1.0
            rot[k] = sign * first_harmonic(th, part, k)[0]
        keep["rot_" + part] = rot
    safe = {**keep, "rot_s": np.abs(keep["rot_s"]), "rot_h": np.abs(keep["rot_h"])}
    return eqx.tree_at(
        lambda w: (w.shoulder_rotation_deg, w.hip_rotation_deg),
        walker_of(safe),
        (jnp.asarray(keep["rot_s"]), jnp.asarray(keep["rot_h"])),
    )


def _conditional_se(g, cov, th, keys) -> float:
    """Stderr of the index with gradient ``g`` (flat parameters) when the leaves
    ``keys`` of ``th`` are held at their values: ``g' (C - C_.v C_vv^-1 C_v.) g``."""
    names = sorted(th)
    offs = np.cumsum([0] + [int(np.size(th[k])) for k in names])
    v = [int(offs[names.index(k)]) for k in keys if k in th]
    v = [i for i in v if cov[i, i] > 0]
    c = cov
    if v:
        Cvv = cov[np.ix_(v, v)]
        c = cov - cov[:, v] @ np.linalg.solve(Cvv, cov[v, :])
    return float(np.sqrt(max(float(g @ c @ g), 0.0)))


class Assessment(NamedTuple):
    """What :func:`assess` finds: ``indices`` (result-JSON shape), the ``diagnostics``
    (in order), the parameter covariance, ``extra`` (see :class:`~.problem.FitResult`)
    and the fitted walker (torso units)."""

    indices: dict
    diagnostics: list
    covariance: np.ndarray
    extra: dict
    walker: object


def assess(
    run,
    data: FitData,
    T_real: int,
    dim: int,
    hac: bool | None = None,
    prior=None,
    gauss_newton=None,
) -> Assessment:
    """Covariance, indices with stderr and the identifiability flags of a finished
    :class:`~.solver.Run`.  ``hac`` (default: for 3D data): the HAC covariance
    (:func:`covariance`); the 2D fits keep the inflated one.  ``prior``
    (:class:`~.problem.Prior`, 2D): the covariance is the posterior one (the priors'
    information added; :func:`covariance`).  ``gauss_newton`` (3D with the limbs
    weighted below 1): ``weights -> H_data`` at the fit (plain least squares), for the
    stderr floor's sandwich (:func:`covariance`'s ``H_unit``)."""
    hac = dim == 3 if hac is None else hac
    th, r, J = run.theta, run.residuals, run.H_data
    scores = _scores(jax.tree.map(jnp.asarray, th), data) if hac else None
    prior_h = None
    if prior is not None:
        c, _ = prior_vectors(jax.tree.map(jnp.asarray, th), prior)
        prior_h = np.asarray(c) ** 2
    cov, flat, rho, sigma, active = covariance(th, data, J, r, T_real, dim, scores, prior_h)
    lines = None
    if dim == 3:
        B, t = np.asarray(data.B)[:T_real], np.asarray(data.t)[:T_real]
        phi = float(th["phase"]) + t / math.exp(float(th["log_T"]))
        path = np.asarray(th["path"], float)
        move = (B[-1] - B[0]) @ path
        L = math.exp(float(th["log_L"]))  # data units per torso
        travel = move / np.linalg.norm(move) if np.linalg.norm(move) > L else np.zeros(3)
        proj, w0 = heading_wobble(
            B, t, phi, walking_direction(th, data, T_real), _trend_degree(t, lT=th["log_T"])
        )
        lines = (B.mean(axis=0), proj, np.asarray(data.R_align), travel, w0)
    vals, jac = derived(th, flat.size, lines)
    se_all = np.sqrt(np.clip(np.diag(jac @ cov @ jac.T), 0, None))
    if scores is not None:
        # Newey-West over a few cycles is itself noisy and biased low (the scores sum to
        # ~0 at the optimum): each index's stderr is at least the lag-1 inflated one
        # (coverage, scripts/coverage.py: HAC alone 0.36-0.59 for the torsion ratio)
        H_w = H_unit = None
        wj = np.asarray(data.w)
        if gauss_newton is not None and np.any((wj > 0) & (wj < 1)):
            # the fit's own matrix where it was plain least squares (no robust refit)
            H_w = np.asarray(J) if float(getattr(run, "delta", 0.0)) == 0.0 else gauss_newton(wj)
            H_unit = gauss_newton((wj > 0).astype(float))
        cov_i = covariance(th, data, J if H_w is None else H_w, r, T_real, dim, H_unit=H_unit)[0]
        se_all = np.maximum(se_all, np.sqrt(np.clip(np.diag(jac @ cov_i @ jac.T), 0, None)))
    # an index resting on a parameter that no fitted datum depends on (the shoulder yaw
    # when only the legs are fitted) keeps its start value: infinite stderr, not zero
    se_all[np.any((jac != 0) & ~active[None, :], axis=1)] = np.inf
    se = {n: float(se_all[i]) for i, n in enumerate(["cm", "torsion_ratio", "shoulder_hip_ratio"])}
    se["period_s"] = float(se_all[3])
    se_rs, se_rh = se_all[4:7], se_all[7:10]
    diags = []
    if rho > 0.5 and sigma > 1e-4:
        diags.append(dg.CorrelatedResiduals(rho))
    # Cm and s/h both hang on log(s/h); judge them there, where the delta method does not
    # saturate (a run-away width gives Cm -> 1 with a deceptively small stderr)
    g_logit = np.zeros(cov.shape[0])
    if np.any(jac[2]):
        nz = np.nonzero(jac[2])[0]
        g_logit[int(nz[0])], g_logit[int(nz[-1])] = 1.0, -1.0
    se_logit = float(np.sqrt(max(g_logit @ cov @ g_logit, 0.0)))
    cm_null = not np.isfinite(se["cm"]) or se["cm"] > 0.05 or se_logit > 0.25
    rh_y = float(vals["rot_h"][1])
    # null only what the data cannot determine at all: a zero hip yaw or an infinite
    # stderr leaves the ratio undefined; otherwise value +- stderr (issue 13 item 4: a
    # ratio of 0.24 +- 0.18 is information).  A weak hip yaw (not resolved from zero at
    # one stderr) leaves the ratio weakly determined, not undetermined: it is reported
    # with its stderr and a warning (WeakRatio).  3D: a 0.2 deg hip yaw under 40 mm noise
    # (tests/fitting/test_fit.py; 131_01 read 12.7 +- 17 deg before the limb weight).  2D: the hip yaw is judged with the view held
    # (conditional stderr: an unknown azimuth scales both yaws alike, their image motion
    # ~ yaw * sin(azimuth), which leaves their ratio determined); CMU 35_01 at 60 deg,
    # torsion 1.10 +- 1.16 against 1.26 in 3D (docs/video_validation.md).  Near the side
    # and front views the yaws are withheld for the view instead (driver._degenerate)
    se_rh_y = se_rh[1] if dim == 3 else _conditional_se(jac[8], cov, th, ("az", "el"))
    tr_null = not np.isfinite(se["torsion_ratio"]) or rh_y < 1e-6
    weak = None
    if not tr_null and se_rh_y > rh_y:
        weak = dg.WeakRatio(rh_y, float(se_rh_y))  # degrees, like vals
    shr_null = (
        not np.isfinite(se["shoulder_hip_ratio"])
        or se["shoulder_hip_ratio"] > 0.25
        or se_logit > 0.25
    )
    obs, wv = np.asarray(data.obs)[:T_real], np.asarray(data.w)[:T_real] > 0
    hips = unreliable_hips(obs, wv, float(data.unit)) if dim == 3 else None
    unseen = None if hips else unseen_joint(wv, rho)
    if dim == 3:
        turn = math.degrees(float(np.ptp(np.asarray(data.B)[:T_real] @ np.asarray(th["heading"]))))
        if turn > TURN_WARN_DEG:
            t_fit = np.asarray(data.t)[:T_real]
            diags.append(dg.Turning(turn, float(np.ptp(t_fit)) / math.exp(float(th["log_T"]))))
    if dim == 3:
        side = sideways_share(np.where(wv[..., None], obs, np.nan))
        if side > SIDEWAYS_SHARE:
            diags.append(dg.Sideways(side))
    if unseen:
        diags.append(unseen)
        cm_null = tr_null = shr_null = True
    if hips:
        diags.append(hips)
        cm_null = tr_null = shr_null = True
    if weak is not None and not tr_null:  # not where the hips themselves are withheld
        diags.append(weak)
    for name, null in (("cm", cm_null), ("torsion_ratio", tr_null)):
        if null:
            diags.append(dg.Unidentified(name, se[name]))
    if shr_null:
        diags.append(dg.Unidentified("shoulder_hip_ratio", se["shoulder_hip_ratio"]))
    if np.asarray(th["rot_s"])[1] < 0 or np.asarray(th["rot_h"])[1] < 0:
        diags.append(dg.ReversedYaw("shoulders" if np.asarray(th["rot_s"])[1] < 0 else "hips"))
    if not run.converged:
        diags.append(dg.NotConverged())
    for part, s_ in (("shoulder", se_rs), ("hip", se_rh)):
        blind = tuple(a for a, v in zip("xyz", s_, strict=True) if not np.isfinite(v))
        if blind and not (part == "hip" and hips):
            diags.append(dg.RotationBlind(part, blind))
    pitch = None
    if not hips and np.isfinite(se_rh[2]):
        i_hz = int(np.nonzero(jac[9])[0][0])
        v_hz = float(vals["rot_h"][2])
        pitch = hip_pitch_check(
            v_hz, float(se_rh[2]), cov[i_hz, i_hz], float(J[i_hz, i_hz]), rho, sigma
        )
        if pitch:
            diags.append(pitch)
    # the shoulders' constant lean (issue 15: Cutting's calc_lean) is matched to first
    # order by a body tilt with an arm flexion, as the hips' tilt is: the same rule, at a
    # lower inflation (measured 650-850 for the shoulder lean against 4000-14000 for the
    # hip tilt; on CMU 35_01, lag-1 r 0.95, the lean went from 5.7 +- 5.3 to 16.6 +- 6.4
    # deg when the first 10 % of the frames were cut)
    s_pitch = None
    if np.isfinite(se_rs[2]) and np.any(jac[6]):
        i_sz = int(np.nonzero(jac[6])[0][0])
        s2 = sigma**2 * (1 + rho) / (1 - rho)
        vif_s = cov[i_sz, i_sz] * float(J[i_sz, i_sz]) / s2 if s2 > 0 else 0.0
        if vif_s > 500.0 and rho > 0.5 and sigma > 1e-4:
            s_pitch = dg.ShoulderPitchDegenerate(float(vif_s), float(rho))
            diags.append(s_pitch)
    wp = fitted_walker(th)
    try:
        # Cutting's index of the fitted walker, seen from the side over one cycle
        side = np.asarray(_side_cycle(wp))
        cutting = float(cutting_torsion_index(side, up=1, forward=[1.0, 0.0, 0.0]))
    except GaitfitError:
        cutting = None

    def rot_entry(v, s, null_axes):
        return {
            ax: index_entry(v[i], s[i], null=ax in null_axes or not np.isfinite(s[i]))
            for i, ax in enumerate("xyz")
        }

    hip_null = "xyz" if hips or (unseen and unseen.part == "hip") else ("z" if pitch else "")
    s_null = "xyz" if unseen and unseen.part == "shoulder" else ("z" if s_pitch else "")
    indices = {
        "cm": index_entry(vals["cm"], se["cm"], null=cm_null),
        "torsion_ratio": index_entry(vals["torsion_ratio"], se["torsion_ratio"], null=tr_null),
        "shoulder_hip_ratio": index_entry(
            vals["shoulder_hip_ratio"], se["shoulder_hip_ratio"], null=shr_null
        ),
        "period_s": index_entry(vals["period_s"], se["period_s"]),
        "cutting_torsion_deg": index_entry(cutting, None, null=cm_null and tr_null),
        "shoulder_rotation_deg": rot_entry(vals["rot_s"], se_rs, s_null),
        "hip_rotation_deg": rot_entry(vals["rot_h"], se_rh, hip_null),
    }
    extra = {
        "autocorr": rho,
        "sigma_torso": sigma,
        "scale": float(np.exp(th["log_L"])),
        "log_shoulder_hip_ratio": se_logit,
    }
    return Assessment(indices, diags, cov, extra, wp)
