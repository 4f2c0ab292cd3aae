"""The fit: data-driven start(s) -> Levenberg-Marquardt (robust refit) -> uncertainty.

:func:`fit` orchestrates :mod:`.start` (with :mod:`.window` for 3D), :mod:`.solver`
and :mod:`.uncertainty`; :func:`build_problem` is the same preparation for callers
that run a solver themselves (tests, benchmarks).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import runtime
from ..core.bodyframe import estimate_period
from ..core.trajectory import Trajectory
from ..errors import GaitfitError
from .diagnostics import SteadyWindow
from .objective import make_prior
from .problem import FitData, FitOptions, FitResult, Prior
from .solver import Run, solve_robust
from .start import pad_data, pad_theta, setup_2d, setup_3d, starts_2d, to_jnp
from .uncertainty import assess
from .window import steady_window

__all__ = ["Problem", "build_problem", "fit"]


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


def _window_3d(traj, period_s, up):
    """The steady window (or ``None``), the trajectory cut to it and the period start."""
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


def build_problem(
    traj, *, joints=None, period_s=None, up=None, azimuth_hint=None, options=None
) -> Problem:
    """The fit's starts, data and prior from a canonical trajectory (see :func:`fit`)."""
    opts = options or FitOptions()
    n_all, window = traj.n_frames, None
    if traj.dim == 3:
        window, traj, period_init = _window_3d(traj, period_s, up)
        theta, data, diags, _ = setup_3d(traj, joints, period_init, up, opts)
        if window is not None:
            diags.insert(0, SteadyWindow(window[0], window[1], n_all))
        starts = [theta]
    else:
        theta, data, diags, info = setup_2d(traj, joints, period_s, opts, azimuth_hint)
        starts = starts_2d(theta, info, azimuth_hint)
    data, _, T_real, _ = pad_data(data, theta)
    starts = [pad_theta(s, data.B.shape[1]) for s in starts]
    prior = make_prior(starts[0], opts.prior_weight, int(np.sum(data.w)) * traj.dim)
    return Problem(starts, to_jnp(data), prior, T_real, diags, window, n_all)


def _multistart(pb: Problem, opts: FitOptions) -> tuple[int, Run]:
    """The best start: one start is fitted fully; several get 20 steps each, the two
    best are then refined fully (the depth-mirror of a 2D view is a strong local
    minimum that a short run can rank first).  Returns ``(start index, run)``."""
    if len(pb.starts) == 1:
        return 0, solve_robust(to_jnp(pb.starts[0]), pb.data, pb.prior, opts, opts.robust)
    quick = dataclasses.replace(opts, max_steps=20)
    runs = [solve_robust(to_jnp(th), pb.data, pb.prior, quick, False) for th in pb.starts]
    order = sorted(range(len(runs)), key=lambda k: runs[k].cost)[:2]
    refined = []
    for k in order:
        r2 = solve_robust(runs[k].theta, pb.data, pb.prior, opts, opts.robust)
        refined.append((k, r2._replace(steps=runs[k].steps + r2.steps)))
    return min(refined, key=lambda kr: kr[1].cost)


def _predicted(run: Run, pb: Problem) -> np.ndarray:
    """Predicted joints on the fitted frames (NaN where unobserved), or on the whole
    recording (NaN outside the steady window)."""
    obs = np.asarray(pb.data.obs)
    pred = obs + run.residuals.reshape(obs.shape) * float(pb.data.unit)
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
) -> FitResult:
    """Fit the walker to a 2D or 3D trajectory (NaN = missing).

    Args:
        traj: the data; 3D in any units/orientation, or 2D image coordinates.
        joints: fit only these joints (e.g. ``("r_ankle", "l_ankle")``).
        period_s: gait period if known (else by autocorrelation).
        up: vertical axis of 3D data (index or vector; default: detected).
        azimuth_hint: 2D data: a viewing azimuth estimate (e.g. the tracker's), which
            replaces the azimuth grid of the multi-start by the hint and its mirror.
        options: :class:`FitOptions`.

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
        traj, joints=joints, period_s=period_s, up=up, azimuth_hint=azimuth_hint, options=opts
    )
    k_best, run = _multistart(pb, opts)
    a = assess(run, pb.data, pb.T_real, traj.dim)
    pred = _predicted(run, pb)
    extra = {**a.extra, "start": k_best}
    if pb.window is not None:
        extra["window"] = pb.window
    if traj.dim == 2:
        extra["azimuth_deg"] = float(run.theta["az"])
        extra["elevation_deg"] = float(run.theta["el"])
    return FitResult(
        params=eqx.tree_at(lambda w: w.torso_length, a.walker, jnp.asarray(1.0)),
        indices=a.indices,
        covariance=a.covariance,
        rms_residual=_rms(run, pb),
        units=traj.units,
        frames=int(pb.T_real),
        iterations=int(run.steps),
        converged=bool(run.converged),
        diagnostics=tuple(pb.diagnostics + a.diagnostics),
        dim=traj.dim,
        extra=extra,
        predicted=pred,
    )


def _rms(run: Run, pb: Problem) -> float:
    """RMS distance (data units) between the fitted and the observed joints."""
    obs = np.asarray(pb.data.obs)
    w = np.asarray(pb.data.w)[: pb.T_real] > 0
    pred = obs[: pb.T_real] + run.residuals.reshape(obs.shape)[: pb.T_real] * float(pb.data.unit)
    err = np.linalg.norm(pred - obs[: pb.T_real], axis=-1)[w]
    return float(np.sqrt(np.mean(err**2))) if err.size else float("nan")
