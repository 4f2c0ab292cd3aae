"""gaitfit: a differentiable point-light walker fitted to tracked joint trajectories.

Importing gaitfit changes no global state: JAX's configuration and the environment are
left as they are (see :mod:`gaitfit.runtime` for what the command line sets).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .core.trajectory import JOINTS as JOINTS
from .core.trajectory import Trajectory as Trajectory
from .errors import GaitfitError as GaitfitError
from .errors import GaitfitWarning as GaitfitWarning
from .model.camera import Camera as Camera
