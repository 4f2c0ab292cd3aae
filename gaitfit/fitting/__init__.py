"""The analysis side: fit the walker to a trajectory by least squares."""

from .fitter import FitOptions as FitOptions
from .fitter import FitResult as FitResult
from .fitter import fit as fit
