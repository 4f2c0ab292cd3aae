"""gaitfit: a differentiable point-light walker fitted to tracked joint trajectories."""

from __future__ import annotations

import os as _os

import jax as _jax

# OpenCV/FFmpeg write their own diagnostics to stderr for broken videos; gaitfit reports
# errors itself (one "gaitfit: error:" line), so keep them quiet unless asked for.
_os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
_os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")

# float64 throughout: the fits and the finite-difference gradient tests need it.
_jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"

from .camera import Camera as Camera  # noqa: E402
from .errors import GaitfitError as GaitfitError  # noqa: E402
from .errors import GaitfitWarning as GaitfitWarning  # noqa: E402
from .trajectory import JOINTS as JOINTS  # noqa: E402
from .trajectory import Trajectory as Trajectory  # noqa: E402
