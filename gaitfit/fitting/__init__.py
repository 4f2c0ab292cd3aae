"""The analysis side: fit the walker to a trajectory by least squares.

Public API: :func:`fit`, :class:`FitResult`, :class:`FitOptions` and the typed
:mod:`~gaitfit.fitting.diagnostics`.  The result JSON and the warning texts are in
:mod:`gaitfit.results`.

Documented internals (tests, benchmarks, scripts; stable within the package, not for
library users): :func:`build_problem` / :class:`Problem`, :func:`setup_3d`,
:func:`setup_2d`, :func:`pad_data`, :func:`pad_theta`, :func:`to_jnp`,
:func:`observed_joints`, :func:`make_prior`, :class:`FitData`, :class:`Prior`, the
``z`` layouts :class:`Z3` / :class:`Z2`, :func:`predict`, :func:`residuals`,
:func:`normal_equations`, :func:`lm` (with :data:`LAMBDA0`, read from
:mod:`gaitfit.fitting.solver` when ``lm`` is traced), :func:`solve_optimistix`; the
reference paths are in :mod:`gaitfit.fitting.reference`.

Modules (data flow): :mod:`.problem` (containers, ``z`` layout) -> :mod:`.start` and
:mod:`.window` (data-driven start) -> :mod:`.forward` (model in fit coordinates) ->
:mod:`.objective` (residuals, priors) -> :mod:`.normal` (folded normal equations) ->
:mod:`.solver` (LM) -> :mod:`.uncertainty` (covariance, indices, flags) ->
:mod:`.model_error` (a real walker's one-view model error, 2D) -> :mod:`.driver`
(:func:`fit`).
"""

from . import diagnostics as diagnostics
from .driver import Problem as Problem
from .driver import build_problem as build_problem
from .driver import fit as fit
from .forward import predict as predict
from .normal import normal_equations as normal_equations
from .objective import make_prior as make_prior
from .objective import residuals as residuals
from .problem import Z2 as Z2
from .problem import Z3 as Z3
from .problem import FitData as FitData
from .problem import FitOptions as FitOptions
from .problem import FitResult as FitResult
from .problem import Prior as Prior
from .problem import observed_joints as observed_joints
from .solver import LAMBDA0 as LAMBDA0
from .solver import RESULTS as RESULTS
from .solver import Solution as Solution
from .solver import lm as lm
from .solver import solve_optimistix as solve_optimistix
from .start import pad_data as pad_data
from .start import pad_theta as pad_theta
from .start import setup_2d as setup_2d
from .start import setup_3d as setup_3d
from .start import to_jnp as to_jnp

__all__ = [
    "fit",
    "FitResult",
    "FitOptions",
    "diagnostics",
    "Problem",
    "build_problem",
    "FitData",
    "Prior",
    "Z3",
    "Z2",
    "predict",
    "residuals",
    "normal_equations",
    "make_prior",
    "observed_joints",
    "LAMBDA0",
    "RESULTS",
    "Solution",
    "lm",
    "solve_optimistix",
    "setup_3d",
    "setup_2d",
    "pad_data",
    "pad_theta",
    "to_jnp",
]
