"""Shared pieces of the plots: the stick figure, colours, axes, result-JSON entries.

Documented-internal helpers of :mod:`gaitfit.plot` (the public plotting API is
re-exported by :mod:`gaitfit.plot`); matplotlib is imported only when drawing.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.trajectory import JOINT_INDEX, JOINTS
from ..errors import GaitfitError

__all__ = [
    "SKELETON",
    "RIGHT_COLOUR",
    "LEFT_COLOUR",
    "MID_COLOUR",
    "SHOULDER_COLOUR",
    "HIP_COLOUR",
    "quiet",
    "new_axes",
    "joint_colour",
    "joint_xy",
    "draw_figure",
    "as_params",
    "label_of",
    "entry",
]

#: Segments drawn between joints; ``"neck"`` is the shoulder midpoint.
SKELETON: tuple[tuple[str, str], ...] = (
    ("head", "neck"),
    ("r_shoulder", "l_shoulder"),
    ("r_hip", "l_hip"),
    ("r_shoulder", "r_hip"),
    ("l_shoulder", "l_hip"),
    ("r_shoulder", "r_elbow"),
    ("r_elbow", "r_wrist"),
    ("l_shoulder", "l_elbow"),
    ("l_elbow", "l_wrist"),
    ("r_hip", "r_knee"),
    ("r_knee", "r_ankle"),
    ("l_hip", "l_knee"),
    ("l_knee", "l_ankle"),
)

#: Colours: the walker's right side, left side, the midline; shoulders, hips.
RIGHT_COLOUR, LEFT_COLOUR, MID_COLOUR = "#d62728", "#1f77b4", "#444444"
SHOULDER_COLOUR, HIP_COLOUR = "#1f77b4", "#d62728"
_J = JOINT_INDEX


class quiet:
    """Context manager: silence numpy's 'mean of empty slice' RuntimeWarnings."""

    def __enter__(self):
        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self._w.__exit__(*exc)


def new_axes(ax, figsize=(6.0, 4.0)):
    """``ax``, or new pyplot Axes of ``figsize`` inches (so that it shows in a notebook)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=figsize)
    return ax


def joint_colour(name: str) -> str:
    """Colour of a joint: red on the walker's right, blue on the left, grey midline."""
    return (
        RIGHT_COLOUR
        if name.startswith("r_")
        else LEFT_COLOUR
        if name.startswith("l_")
        else MID_COLOUR
    )


def as_params(p):
    """A :class:`~gaitfit.core.params.WalkerParams` from itself or a Table 4 pattern name."""
    from ..core.params import WalkerParams
    from ..model.patterns import pattern

    if isinstance(p, WalkerParams):
        return p
    if isinstance(p, str):
        return pattern(p)
    raise GaitfitError(f"expected a WalkerParams or a pattern name, got {type(p).__name__}")


def label_of(p, i: int) -> str:
    """Legend label of the ``i``-th walker: its pattern name, else ``walker i+1``."""
    return p if isinstance(p, str) else f"walker {i + 1}"


def joint_xy(q: np.ndarray, name: str) -> np.ndarray:
    """Position of joint ``name`` in ``q (..., 13, 2)``; ``"neck"`` = shoulder midpoint."""
    if name == "neck":
        return 0.5 * (q[..., _J["r_shoulder"], :] + q[..., _J["l_shoulder"], :])
    return q[..., _J[name], :]


def draw_figure(ax, q: np.ndarray, *, dots=True, sticks=True, colour=None, size=18, lw=1.5):
    """Draw one frame ``q`` (13, 2) as dots and sticks; returns the artists."""
    arts = []
    if sticks:
        for a, b in SKELETON:
            pa, pb = joint_xy(q, a), joint_xy(q, b)
            c = colour or (joint_colour(b) if b != "neck" else MID_COLOUR)
            (ln,) = ax.plot([pa[0], pb[0]], [pa[1], pb[1]], "-", color=c, lw=lw)
            arts.append(ln)
    if dots:
        arts.append(
            ax.scatter(
                q[:, 0], q[:, 1], s=size, c=colour or [joint_colour(j) for j in JOINTS], zorder=3
            )
        )
    return arts


def entry(d, key):
    """``(value, stderr)`` of result-JSON entry ``d[key]``; ``(None, None)`` if absent."""
    e = d.get(key) if isinstance(d, dict) else None
    if not isinstance(e, dict):
        return None, None
    return e.get("value"), e.get("stderr")
