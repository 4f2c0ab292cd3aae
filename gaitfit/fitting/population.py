"""The population prior of the 2D fit: the flexible leaves of real 3D walkers.

A 2D view sees the torso's yaw and the limbs' depth swing only through their
projection; real gait has more in it than Table 2 (free phases, second harmonics, femur
axial rotation), and an image can trade those terms against each other and against the
view.  The population prior centres the 2D fit's flexible leaves
(:data:`~.forward.FLEX_KEYS`) on what the real 3D walkers in ``shared/data/external``
do, fitted in 3D by the same analysis model: their mean, with their SD (floored at
:data:`SD_FLOOR`) as the prior's width.

``gaitfit/fitting/data/population.json`` holds every walk's fitted leaves, so a
leave-one-out prior (:func:`population_stats` with ``exclude``) needs no refitting;
``scripts/make_population_prior.py`` builds it (``--check`` reproduces it).
``docs/population_prior.md`` says how.
"""

from __future__ import annotations

import functools
import json
from importlib import resources

import numpy as np

__all__ = [
    "POP_KEYS",
    "SD_FLOOR",
    "POP_SIGMA",
    "walk_leaves",
    "population_stats",
    "load_population",
    "default_population",
]

#: the leaves the prior holds (deg, or relative length for ``seg_asym``)
POP_KEYS = ("torso_q", "torso_h2", "axial", "seg_asym")

#: floor of each leaf's prior SD (leaf units): six walkers are a small sample, and a
#: walker outside it must still be reachable at a cost of a few SDs
SD_FLOOR = {"torso_q": 1.0, "torso_h2": 0.5, "axial": 2.0, "seg_asym": 0.01}

#: nominal residual SD of a 2D fit of real gait (torso units): the prior residual of a
#: leaf is ``POP_SIGMA * (value - mean) / sd``, the Bayesian weight for data residuals of
#: that SD (the model's misfit of real walkers, which dominates pixel noise; the 3D fits
#: of the CMU walks leave 0.02-0.04 torso RMS, ``population.json``'s ``rms_torso``)
POP_SIGMA = 0.03


def walk_leaves(traj3d, options=None) -> dict:
    """Fit a 3D walk with the analysis model; its flexible leaves (numpy, leaf units),
    the limb coefficients and rotation amplitudes (deg, for the record), the gait
    period (s) and the RMS residual in torso units.

    Every joint weighs alike here (``limb_weight_3d=1``, as in the 2D fits this prior
    serves): the leaves describe real limbs as a fit that follows them reads them; the
    3D fits' lower limb weight keeps the limbs' misfit off the torso lines, which the
    prior's leaves are not (docs/conventions.md, "Limb weight in 3D")."""
    import dataclasses

    from .driver import build_problem
    from .problem import FitOptions, plain_residuals
    from .solver import solve_robust
    from .start import to_jnp

    opts = dataclasses.replace(options or FitOptions(), limb_weight_3d=1.0)
    pb = build_problem(traj3d.canonical(), options=opts)
    run = solve_robust(to_jnp(pb.starts[0]), pb.data, pb.prior, opts, opts.robust)
    th = {k: np.asarray(v) for k, v in run.theta.items()}
    w = np.asarray(pb.data.w)[: pb.T_real] > 0
    r = plain_residuals(run.residuals, pb.data).reshape(np.asarray(pb.data.obs).shape)[: pb.T_real]
    rms = float(np.sqrt(np.mean(np.sum(r**2, -1)[w])))
    out = {k: th[k].tolist() for k in POP_KEYS}
    out.update(
        limb=th["limb"].tolist(),
        rot_s=th["rot_s"].tolist(),
        rot_h=th["rot_h"].tolist(),
        period_s=float(np.exp(th["log_T"])),
        rms_torso=rms,
    )
    return out


def population_stats(walks: dict, exclude=(), floor=None) -> dict:
    """``{key: (mean, sd)}`` (numpy, leaf shapes) of :data:`POP_KEYS` over ``walks``
    (name -> :func:`walk_leaves`), leaving out the names in ``exclude``; the SD is the
    sample SD (``ddof=1``) floored at ``floor`` (default :data:`SD_FLOOR`)."""
    floor = SD_FLOOR if floor is None else floor
    names = sorted(n for n in walks if n not in set(exclude))
    if len(names) < 2:
        raise ValueError(f"a population prior needs at least 2 walks, got {names}")
    out = {}
    for k in POP_KEYS:
        v = np.stack([np.asarray(walks[n][k], float) for n in names])
        out[k] = (v.mean(0), np.maximum(v.std(0, ddof=1), floor[k]))
    return out


@functools.cache
def load_population() -> dict:
    """The package's ``population.json`` (read once, on first use)."""
    text = resources.files(__package__).joinpath("data/population.json").read_text()
    return json.loads(text)


def default_population() -> dict:
    """:func:`population_stats` of every walk in the package's ``population.json``."""
    return population_stats(load_population()["walks"])
