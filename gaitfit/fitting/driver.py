"""The fit: data-driven start(s) -> Levenberg-Marquardt (robust refit) -> uncertainty.

:func:`fit` orchestrates :mod:`.start` (with :mod:`.window` for 3D), :mod:`.solver`
and :mod:`.uncertainty`; :func:`build_problem` is the same preparation for callers
that run a solver themselves (tests, benchmarks).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import runtime
from ..core.bodyframe import estimate_period
from ..core.trajectory import Trajectory
from ..errors import GaitfitError
from .diagnostics import DegenerateView, Spikes, SteadyWindow, WeakRatio
from .forward import FLEX_KEYS, with_flex
from .model_error import flat_stderr, sigma_at, widen
from .objective import make_prior
from .population import POP_SIGMA, load_population, population_stats
from .problem import FitData, FitOptions, FitResult, Prior, plain_residuals
from .solver import Run, lm, solve_robust
from .start import pad_data, pad_theta, setup_2d, setup_3d, starts_2d, to_jnp
from .uncertainty import assess
from .window import drop_spikes, steady_window

__all__ = [
    "Problem",
    "build_problem",
    "fit",
    "normalize_azimuth",
    "VIEW_STIFFNESS",
    "SIDE_VIEW_DEG",
    "FRONT_VIEW_DEG",
    "degenerate_view",
]

#: stiffness (per deg, torso-unit residual) of the prior that holds a known camera
#: (:attr:`~.problem.Prior.view`): 1e4 keeps the view within ~1e-6 deg of the given one
VIEW_STIFFNESS = 1e4

#: azimuths (deg) within this of the side view (0/180) or the front/back view (+-90)
#: where shoulder and hip yaw enter the image only at second order (their image motion
#: is along the line of sight): the torsion ratio and the yaw amplitudes are withheld
#: (``scripts/validate_video.py`` sweeps the views; ``docs/video_validation.md``)
SIDE_VIEW_DEG = 10.0
FRONT_VIEW_DEG = 15.0


def normalize_azimuth(a: float) -> float:
    """An azimuth in deg mapped to (-180, 180] (the result JSON's ``fit.azimuth_deg``)."""
    return float(180.0 - ((180.0 - float(a)) % 360.0))


def degenerate_view(azimuth_deg: float) -> str | None:
    """``"side view"`` (within :data:`SIDE_VIEW_DEG` of 0/180 deg), ``"front view"``
    (within :data:`FRONT_VIEW_DEG` of +-90 deg) or ``None``; a view on the boundary
    (75 deg) is not degenerate.  The azimuth is rounded to 1e-6 deg first: a view given
    to the fit is held by a stiff prior to within ~1e-11 deg of the given value, and
    75 deg came back as 75.00000000001 (front view) or 74.99999999999 (not) from fit
    to fit (scripts/coverage.py at 75 and 105 deg: 4 of 6 walkers withheld)."""
    a = round(abs(normalize_azimuth(azimuth_deg)), 6)
    if min(a, 180.0 - a) < SIDE_VIEW_DEG:
        return "side view"
    if abs(a - 90.0) < FRONT_VIEW_DEG:
        return "front view"
    return None


class Problem(NamedTuple):
    """A prepared fit: the ``starts`` (numpy parameter PyTrees, padded), ``data``
    (device arrays, padded), the ``prior``, the real frame count, the diagnostics of the
    preparation, the fitted ``window`` of a 3D recording (or ``None``) and the
    recording's frame count."""

    starts: list
    data: FitData
    prior: Prior
    T_real: int
    diagnostics: list
    window: tuple[int, int] | None
    n_frames: int


def _window(traj, period_s, up):
    """The steady window (or ``None``), the trajectory cut to it and the period start
    (3D, and 2D image tracks: :func:`~.window.steady_window`)."""
    window = steady_window(traj, period_s, up)
    if window is None:
        return None, traj, period_s
    (i0, i1), P_all = window[:2], window[2]
    traj = traj.slice(i0, i1)
    if period_s is not None:
        return (i0, i1), traj, period_s
    # the window's own estimate, else the whole recording's (the fit refines it)
    try:
        return (i0, i1), traj, estimate_period(np.asarray(traj.positions), float(traj.fps))
    except GaitfitError:
        return (i0, i1), traj, P_all


def _view_prior(azimuth_deg, elevation_deg):
    """:attr:`~.problem.Prior.view` of a known camera, or ``None``."""
    if azimuth_deg is None and elevation_deg is None:
        return None
    for name, v in (("azimuth", azimuth_deg), ("elevation", elevation_deg)):
        if v is not None and not math.isfinite(float(v)):
            raise GaitfitError(f"the camera {name} must be a finite number of degrees, got {v}")
    if elevation_deg is not None and abs(float(elevation_deg)) >= 80.0:
        raise GaitfitError(
            f"the camera elevation {elevation_deg:g} deg looks (almost) straight down or up; "
            "give an elevation between -80 and 80 deg"
        )
    view = np.zeros((2, 2))
    for i, v in enumerate((azimuth_deg, elevation_deg)):
        if v is not None:
            view[i] = (float(v), VIEW_STIFFNESS)
    return view


def build_problem(
    traj,
    *,
    joints=None,
    period_s=None,
    up=None,
    azimuth_hint=None,
    options=None,
    azimuth_deg=None,
    elevation_deg=None,
) -> Problem:
    """The fit's starts, data and prior from a canonical trajectory (see :func:`fit`)."""
    opts = options or FitOptions()
    n_all, window = traj.n_frames, None
    view = _view_prior(azimuth_deg, elevation_deg) if traj.dim == 2 else None
    traj, n_spikes, f_spikes = drop_spikes(traj)
    window, traj, period_init = _window(traj, period_s, up)
    if traj.dim == 3:
        theta, data, diags, _ = setup_3d(traj, joints, period_init, up, opts)
        starts = [theta]
    else:
        hint = azimuth_deg if azimuth_deg is not None else azimuth_hint
        theta, data, diags, info = setup_2d(traj, joints, period_init, opts, hint)
        if elevation_deg is not None:
            theta["el"] = np.array(float(elevation_deg))
        starts = starts_2d(theta, info, azimuth_hint, fixed_azimuth=azimuth_deg)
    if window is not None:
        diags.insert(0, SteadyWindow(window[0], window[1], n_all))
    if n_spikes:
        diags.insert(0, Spikes(n_spikes, f_spikes))
    data, _, T_real, _ = pad_data(data, theta)
    starts = [pad_theta(s, data.B.shape[1]) for s in starts]
    pop = None
    if traj.dim == 2 and opts.population_prior is True:  # real walkers' flexible leaves
        pop = population_stats(load_population()["walks"], exclude=opts.population_exclude)
    prior = make_prior(starts[0], opts.prior_weight, int(np.sum(data.w)) * traj.dim, view, pop)
    return Problem(starts, to_jnp(data), prior, T_real, diags, window, n_all)


#: steps of the thesis stage's refine in an "auto" 2D fit before the flexible stage is
#: tried (finished where the thesis model is kept; :func:`fit`)
THESIS_STEPS = 40

#: multi-start: steps of a runner-up's refine, continued only where it is then ahead of
#: the best start's finished refine (real walks' runners-up crept on for 100-200 steps
#: to a worse optimum; the runners-up that won converged within 50)
RUNNER_UP_STEPS = 60

#: multi-start: starts refined fully after the 20-step screening (the depth mirror of a
#: 2D view is a strong local minimum that a short run can rank first)
N_REFINED = 2


def _multistart(pb: Problem, opts: FitOptions, refine_steps=None) -> tuple[int, Run]:
    """The best start: one start is fitted fully; several get 20 steps each, the
    :data:`N_REFINED` best are then refined fully (or for at most ``refine_steps``)
    and the lowest cost wins (ties go to the earlier start).  Returns ``(start index,
    run)``."""
    if refine_steps is not None:
        opts = dataclasses.replace(opts, max_steps=min(int(opts.max_steps), int(refine_steps)))
    if len(pb.starts) == 1:
        return 0, solve_robust(to_jnp(pb.starts[0]), pb.data, pb.prior, opts, opts.robust)
    quick = dataclasses.replace(opts, max_steps=20)
    # a start listed twice (a hint on the azimuth grid: 45 and -45 deg are on the
    # all-round grid) is solved once; its copies keep their places in the ranking, so
    # the answer, and the start index reported, are those of solving every copy
    screened: dict = {}
    keys = [_start_key(th) for th in pb.starts]
    for key, th in zip(keys, pb.starts, strict=True):
        if key not in screened:
            screened[key] = solve_robust(to_jnp(th), pb.data, pb.prior, quick, False)
    runs = [screened[key] for key in keys]
    order = sorted(range(len(runs)), key=lambda k: (runs[k].cost, k))[:N_REFINED]
    refined, done = [], {}
    capped = dataclasses.replace(opts, max_steps=min(int(opts.max_steps), RUNNER_UP_STEPS))
    for i, k in enumerate(order):
        if keys[k] not in done:
            # the runners-up get RUNNER_UP_STEPS, and go on only while ahead of the
            # best refined so far
            r2 = solve_robust(runs[k].theta, pb.data, pb.prior, capped if i else opts, opts.robust)
            if i and not r2.converged and int(opts.max_steps) > RUNNER_UP_STEPS:
                best = min(_total_cost(r, pb) for _, r in refined)
                if _total_cost(r2, pb) < best:
                    more = dataclasses.replace(
                        opts, max_steps=int(opts.max_steps) - RUNNER_UP_STEPS
                    )
                    r3 = solve_robust(to_jnp(r2.theta), pb.data, pb.prior, more, opts.robust)
                    r2 = r3._replace(steps=r2.steps + r3.steps)
            done[keys[k]] = r2
        r2 = done[keys[k]]
        refined.append((k, r2._replace(steps=runs[k].steps + r2.steps)))
    return min(refined, key=lambda kr: (_total_cost(kr[1], pb), kr[0]))


def _start_key(theta: dict) -> tuple:
    """A start's parameters as a hashable key (equal keys: the same start)."""
    return tuple(
        (k, np.shape(v), np.asarray(v, dtype=float).tobytes()) for k, v in sorted(theta.items())
    )


def _total_cost(run: Run, pb: Problem) -> float:
    """Data plus prior cost of a finished run (the prior ranks near-ties honestly)."""
    from .objective import prior_residuals

    pr = np.asarray(prior_residuals(to_jnp(run.theta), pb.prior))
    return run.cost + float(pr @ pr)


def _population_refit(run: Run, pb: Problem, opts: FitOptions) -> tuple[Run, Problem]:
    """The population prior at the data's own weight: its residuals are scaled from the
    nominal :data:`~.population.POP_SIGMA` to this fit's residual SD (torso units, per
    coordinate), and the fit refined from where it ended.  Exact data (a thesis walker,
    sub-pixel noise) so hold the real walkers' leaves only loosely; real gait, which
    the model follows less well, more firmly (empirical Bayes, one step)."""
    if pb.prior.pop_coef is None:
        return run, pb
    wmask = np.repeat(np.asarray(pb.data.w).reshape(-1), pb.data.dim) > 0
    r = np.asarray(run.residuals)[wmask]
    sig = float(np.sqrt(np.mean(r**2))) if r.size else POP_SIGMA
    # floor: 0.15 POP_SIGMA (~0.5 px at 110 px per torso); below it (tracked thesis
    # walkers, 0.2 px) the prior all but vanished and at 30 deg the hip yaw was lost
    # to the free flexible terms (tests/video/test_video_fit.py, measured)
    f = min(max(sig, 0.15 * POP_SIGMA), POP_SIGMA) / POP_SIGMA
    coef = {k: v * f for k, v in pb.prior.pop_coef.items()}
    pb = pb._replace(prior=eqx.tree_at(lambda p: p.pop_coef, pb.prior, coef))
    r2 = solve_robust(run.theta, pb.data, pb.prior, opts, opts.robust)
    return r2._replace(steps=run.steps + r2.steps), pb


#: the thesis model's residual lag-1 autocorrelation above which a 2D fit tries the
#: flexible model.  Thesis walkers leave white residuals (r 0.0 through the tracker),
#: real walks 0.67-0.95; realistic synthetic walkers projected at 30 fps with 1 px noise
#: 0.17-0.43, where the misfit is half hidden by the noise: at the former 0.5 (the
#: :class:`~.diagnostics.CorrelatedResiduals` threshold) they kept the thesis model and
#: its biased yaws (torsion ratio error 12.8 % at 45 deg, covered 0.40 by +-1 se; at 0.1:
#: 4.9 %, 0.53; docs/video_validation.md)
RHO_FLEXIBLE = 0.1


def _lag1(run: Run, pb: Problem) -> float:
    """Lag-1 autocorrelation of the plain data residuals (per joint and axis, pooled;
    clipped to [0, 0.95] as :func:`~.uncertainty.covariance` does)."""
    R = np.asarray(run.residuals).reshape(pb.data.obs.shape)[: pb.T_real]
    W = np.asarray(pb.data.w)[: pb.T_real] > 0
    ok = W[1:] & W[:-1]
    a, b = R[1:][ok], R[:-1][ok]
    den = float(np.sum(b * b))
    return float(np.clip(np.sum(a * b) / den, 0.0, 0.95)) if den > 0 else 0.0


def flexible_wins(thesis: Run, flexible: Run, pb: Problem) -> bool:
    """Whether the flexible analysis model (population prior) is kept for a 2D image.

    Two tests, both needed: the thesis model's residuals are correlated in time (lag-1
    r > :data:`RHO_FLEXIBLE`: the model does not follow the walker), and the flexible
    model's data misfit is lower by more than
    its extra leaves cost (Akaike: ``n log(RSS_flex / RSS_thesis) + 2 p_extra < 0``).
    Measured (``docs/video_validation.md``): thesis walkers through the tracker leave
    white residuals (r 0.0; the flexible model's RSS 0.96-0.99 of the thesis model's),
    exact projections of the CMU walks r 0.74-0.86 (RSS 0.74-0.94); on the thesis
    walkers at 30 deg the population prior, which one view cannot overrule, had biased
    Cm by 0.02 (0.503 for 0.524)."""
    rho = _lag1(thesis, pb)
    if rho <= RHO_FLEXIBLE or not (flexible.cost > 0 and thesis.cost > 0):
        return False
    n = int(np.sum(np.asarray(pb.data.w)[: pb.T_real] > 0)) * pb.data.dim
    p_extra = sum(int(np.size(flexible.theta[k])) for k in FLEX_KEYS if k in flexible.theta)
    return n * math.log(flexible.cost / thesis.cost) + 2.0 * p_extra < 0.0


def _fix_view(run: Run, pb: Problem) -> Run:
    """A known camera: its rows of ``J^T J`` zeroed, so the covariance is conditional
    on the view (the parameters count as not fitted)."""
    v = pb.prior.view
    if v is None:
        return run
    offsets, o = {}, 0
    for k in sorted(run.theta):
        offsets[k] = o
        o += int(np.size(run.theta[k]))
    H = np.array(run.H_data)
    for i, k in enumerate(("az", "el")):
        if v[i, 1] > 0:
            H[offsets[k], :] = 0.0
            H[:, offsets[k]] = 0.0
    return run._replace(H_data=H)


def _predicted(run: Run, pb: Problem) -> np.ndarray:
    """Predicted joints on the fitted frames (NaN where unobserved), or on the whole
    recording (NaN outside the steady window)."""
    obs = np.asarray(pb.data.obs)
    pred = obs + plain_residuals(run.residuals, pb.data).reshape(obs.shape) * float(pb.data.unit)
    pred = pred[: pb.T_real]
    pred[~(np.asarray(pb.data.w)[: pb.T_real] > 0)] = np.nan
    if pb.window is None or pred.shape[0] != pb.window[1] - pb.window[0]:
        return pred
    full = np.full((pb.n_frames,) + pred.shape[1:], np.nan)
    full[pb.window[0] : pb.window[1]] = pred
    return full


@runtime.float64
def fit(
    traj: Trajectory,
    *,
    joints: tuple[str, ...] | None = None,
    period_s: float | None = None,
    up=None,
    azimuth_hint: float | None = None,
    options: FitOptions | None = None,
    azimuth_deg: float | None = None,
    elevation_deg: float | None = None,
) -> FitResult:
    """Fit the walker to a 2D or 3D trajectory (NaN = missing).

    Args:
        traj: the data; 3D in any units/orientation, or 2D image coordinates.
        joints: fit only these joints (e.g. ``("r_ankle", "l_ankle")``).
        period_s: gait period if known (else by autocorrelation).
        up: vertical axis of 3D data (index or vector; default: detected).
        azimuth_hint: 2D data: a viewing azimuth estimate (e.g. the tracker's), which
            is added to the azimuth grid of the multi-start with its depth mirror.
        options: :class:`FitOptions`.
        azimuth_deg, elevation_deg: 2D data: a known camera (deg; 0 = the walker's
            right side, 90 = the front): held fixed in the fit, and the covariance is
            conditional on it.  Either may be given alone.

    Returns:
        :class:`FitResult` with fitted parameters, covariance, indices with stderr and
        typed ``diagnostics``.  ``fit`` issues no Python warnings: the diagnostics are
        returned, :func:`gaitfit.results.warning_texts` words them (the result JSON's
        ``warnings``) and :func:`gaitfit.results.emit_warnings` issues them as
        :class:`~gaitfit.errors.GaitfitWarning` for a library user who wants them.
        Runs in float64 whatever the caller's JAX setting. Bad input raises
        :class:`~gaitfit.errors.GaitfitError`.
    """
    opts = options or FitOptions()
    traj = traj.canonical()
    pb = build_problem(
        traj,
        joints=joints,
        period_s=period_s,
        up=up,
        azimuth_hint=azimuth_hint,
        options=opts,
        azimuth_deg=azimuth_deg,
        elevation_deg=elevation_deg,
    )
    model_2d = None
    if traj.dim == 2 and opts.population_prior == "auto":
        model_2d = "thesis"
    # the thesis stage of an "auto" 2D fit refines for at most THESIS_STEPS: where the
    # flexible model then wins (real gait), the thesis model's answer only starts it
    # and is compared with it, and its refine crept on for 100-200 steps; where the
    # thesis model is kept, its refine is finished below (thesis walkers converge
    # within the cap: their fits are unchanged)
    k_best, run = _multistart(pb, opts, refine_steps=THESIS_STEPS if model_2d else None)
    run, pb = _population_refit(run, pb, opts)
    # the first stage's misfit is correlated in time: the model does not follow this
    # walker (real gait), and one view leaves a model error (.model_error)
    real_gait = traj.dim == 2 and _lag1(run, pb) > RHO_FLEXIBLE
    # the flexible stage only where the thesis model leaves time-correlated misfit (the
    # first test of flexible_wins): thesis walkers pay nothing for it
    if model_2d and real_gait:
        flex_opts = dataclasses.replace(opts, population_prior=True)
        pb_f = build_problem(
            traj,
            joints=joints,
            period_s=period_s,
            up=up,
            azimuth_hint=azimuth_hint,
            options=flex_opts,
            azimuth_deg=azimuth_deg,
            elevation_deg=elevation_deg,
        )
        # its own multi-start plus the thesis model's answer as one more start (only the
        # starts at the thesis stage's view, which costs a real walk half the fit time,
        # lost 07_01 and 39_10 at 60 deg with the view fitted: -1 -> +35 %, -9 -> +40 %;
        # docs/video_validation.md)
        pb_f = pb_f._replace(starts=[*pb_f.starts, with_flex(run.theta, dim=2)])
        _, run_f = _multistart(pb_f, opts)
        run_f, pb_f = _population_refit(run_f._replace(steps=run.steps + run_f.steps), pb_f, opts)
        if flexible_wins(run, run_f, pb):
            run, pb, model_2d = run_f, pb_f, "flexible"
    if model_2d == "thesis" and not run.converged:  # the capped thesis refine, finished
        r2 = solve_robust(to_jnp(run.theta), pb.data, pb.prior, opts, opts.robust)
        run = r2._replace(steps=run.steps + r2.steps)
    run = _fix_view(run, pb)
    # the flexible 2D model's leaves are held by the population prior: a posterior
    # covariance (uncertainty.covariance)
    flex2 = traj.dim == 2 and pb.prior.pop_coef is not None
    a = assess(
        run,
        pb.data,
        pb.T_real,
        traj.dim,
        prior=pb.prior if flex2 else None,
        gauss_newton=_gauss_newton(run, pb),
    )
    pred = _predicted(run, pb)
    extra = {**a.extra, "start": k_best}
    indices, diags = a.indices, list(a.diagnostics)
    if pb.window is not None:
        extra["window"] = pb.window
    if traj.dim == 2:
        az = normalize_azimuth(float(run.theta["az"]))
        extra["azimuth_deg"] = az
        extra["elevation_deg"] = float(run.theta["el"])
        extra["view_fixed"] = pb.prior.view is not None
        extra["model_2d"] = model_2d or ("flexible" if opts.population_prior else "thesis")
        # the statistical stderr, and the model error of a real walker added to it
        extra["stderr_statistical"] = flat_stderr(indices)
        extra["model_error"] = bool(real_gait)
        if real_gait:
            given = pb.prior.view is not None and float(pb.prior.view[0, 1]) > 0
            indices = widen(indices, sigma_at(az, given))
        kept = indices
        indices, diags = _degenerate(az, indices, diags)
        if indices is not kept:  # the values withheld, for validation scripts
            extra["withheld"] = {"torsion_ratio": kept["torsion_ratio"]}
    return FitResult(
        params=eqx.tree_at(lambda w: w.torso_length, a.walker, jnp.asarray(1.0)),
        indices=indices,
        covariance=a.covariance,
        rms_residual=_rms(run, pb),
        units=traj.units,
        frames=int(pb.T_real),
        iterations=int(run.steps),
        converged=bool(run.converged),
        diagnostics=tuple(pb.diagnostics + diags),
        dim=traj.dim,
        extra=extra,
        predicted=pred,
    )


def _gauss_newton(run: Run, pb: Problem):
    """``weights (T, 13) -> H_data``: the data-only Gauss-Newton matrix at the fitted
    parameters for other joint weights (plain least squares): one zero step of the
    compiled LM on the same shapes (no new compile)."""

    def gn(w):
        data = eqx.tree_at(lambda d: d.w, pb.data, jnp.asarray(w, dtype=pb.data.obs.dtype))
        one, tol = np.asarray(1), np.asarray(1e-8)
        sol = lm(to_jnp(run.theta), data, pb.prior, jnp.asarray(0.0), one, tol, tol)
        return np.asarray(sol.H_data)

    return gn


def _rms(run: Run, pb: Problem) -> float:
    """RMS distance (data units) between the fitted and the observed joints."""
    obs = np.asarray(pb.data.obs)
    w = np.asarray(pb.data.w)[: pb.T_real] > 0
    r = plain_residuals(run.residuals, pb.data).reshape(obs.shape)[: pb.T_real]
    pred = obs[: pb.T_real] + r * float(pb.data.unit)
    err = np.linalg.norm(pred - obs[: pb.T_real], axis=-1)[w]
    return float(np.sqrt(np.mean(err**2))) if err.size else float("nan")


def _degenerate(az: float, indices: dict, diags: list) -> tuple[dict, list]:
    """Near the side or front view (:func:`degenerate_view`) the torsion ratio, the
    yaw amplitudes and Cutting's index (which rests on them) are withheld, with the
    confound named (:class:`~.diagnostics.DegenerateView`); near the side view also Cm
    and the shoulder/hip size ratio, whose widths then lie along the line of sight.
    (The thesis model's own stderr test withheld those there; the flexible model's
    posterior stderr, held by the population prior, did not: realistic walkers at 0 and
    180 deg read Cm 6 % off, covered by +-1 se in 2 of 14; scripts/coverage.py.)"""
    view = degenerate_view(az)
    if view is None:
        return indices, diags
    null = {"value": None, "stderr": None}
    out = dict(indices)
    out["torsion_ratio"] = null
    out["cutting_torsion_deg"] = null
    if view == "side view":
        out["cm"] = null
        out["shoulder_hip_ratio"] = null
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        out[part] = {**indices[part], "y": null}
    # the torsion-ratio / yaw nulls are now explained by the view
    keep = [
        d
        for d in diags
        if getattr(d, "index", None) != "torsion_ratio" and not isinstance(d, WeakRatio)
    ]
    return out, [*keep, DegenerateView(view, az)]
