"""Former location of the fit (before issue 12 split it): re-exports the public API.

Use :mod:`gaitfit.fitting` instead; this alias keeps ``from gaitfit.fitting.fitter
import fit`` (README, notebooks, docs) working until they are updated.
"""

from .driver import fit as fit
from .problem import FitOptions as FitOptions
from .problem import FitResult as FitResult

__all__ = ["fit", "FitResult", "FitOptions"]
