"""The thesis's condition set (Overview), as walkers.

Actor Model 1, point lights: (1) androgynous motion; (2) masculine motion, (3) masculine
modeling and motion, (4) feminine motion, (5) feminine modeling and motion, each "average,
exaggerated, highly exaggerated".  Actor Model 2, the male figure, and 3a-c, the flour
sack, tea pot and broom: (1) androgynous, (2) masculine motion, (3) feminine motion, each
at the same three levels.

Our reading (docs/conventions.md, "The condition set"):

- Levels: +0 %, +50 %, +100 % ("set to 50% and 100%, respectively, beyond the average
  motion", The Variety of Conditions), through :func:`gaitfit.model.patterns.exaggerate`.
  The androgynous motion has no sex-typical rotation to exaggerate, so it is one
  condition at level 0.
- Motion: Table 2's average male and female rotations (torsion ratios 3.81 and 0.262;
  Table 4 rounds them to 4.00 and 0.25).  So +100 % gives Figure 11's "7.62" and
  Figure 12's "0.13".  Androgynous motion is Table 4's ``1.04-1.00``.
- Modeling: "motion" conditions keep the androgynous size ratio 1.04; "modeling and
  motion" use 1.10 (masculine) or 0.98 (feminine), exaggerated with the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.params import WalkerParams
from ..errors import GaitfitError
from ..model.patterns import ANDROGYNOUS_SIZE_RATIO, exaggerate, pattern

__all__ = ["Condition", "CONDITIONS", "ACTOR_CONDITIONS", "DEFAULT_LEVELS", "condition_set",
           "condition_params"]  # fmt: skip

DEFAULT_LEVELS = (0.0, 50.0, 100.0)
#: condition name -> (sex or None, size ratio)
CONDITIONS = {
    "androgynous": (None, ANDROGYNOUS_SIZE_RATIO),
    "masculine_motion": ("male", ANDROGYNOUS_SIZE_RATIO),
    "masculine_modelling_motion": ("male", 1.10),
    "feminine_motion": ("female", ANDROGYNOUS_SIZE_RATIO),
    "feminine_modelling_motion": ("female", 0.98),
}
#: the conditions each actor gets (Overview)
ACTOR_CONDITIONS = {
    "points": tuple(CONDITIONS),
    "figure": ("androgynous", "masculine_motion", "feminine_motion"),
    "sack": ("androgynous", "masculine_motion", "feminine_motion"),
    "teapot": ("androgynous", "masculine_motion", "feminine_motion"),
    "broom": ("androgynous", "masculine_motion", "feminine_motion"),
}


@dataclass(frozen=True)
class Condition:
    """One stimulus: an actor, a condition, an exaggeration level and an optional control."""

    actor: str
    condition: str
    level: float
    control: str | None = None

    @property
    def name(self) -> str:
        lv = f"{self.level:+g}".replace("+", "p").replace("-", "m").replace(".", "_")
        ctl = f"-{self.control}" if self.control else ""
        return f"{self.actor}-{self.condition}-{lv}{ctl}"

    @property
    def label(self) -> str:
        """The manifest's condition column (``+control`` appended for controls)."""
        return self.condition + (f"+{self.control}" if self.control else "")


def condition_params(condition: str, level: float) -> WalkerParams:
    """The walker of a condition at an exaggeration level (percent)."""
    if condition not in CONDITIONS:
        raise GaitfitError(f"unknown condition {condition!r}; use one of {', '.join(CONDITIONS)}")
    sex, q = CONDITIONS[condition]
    if sex is None:
        return pattern("1.04-1.00")
    base = pattern(f"table2-{sex}")
    s_plus_h = float(base.shoulder_width + base.hip_width)
    base = base.replace(shoulder_width=s_plus_h * q / (1 + q), hip_width=s_plus_h / (1 + q))
    return exaggerate(base, level) if level else base


def _check_levels(levels) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in levels)
    except (TypeError, ValueError):
        raise GaitfitError(f"levels must be numbers (percent), got {levels!r}") from None
    if not vals:
        raise GaitfitError("give at least one exaggeration level, e.g. 0,50,100")
    for v in vals:
        if not math.isfinite(v) or v <= -100:
            raise GaitfitError(f"exaggeration level {v} must be a number above -100 (percent)")
    if len(set(vals)) != len(vals):
        raise GaitfitError(f"exaggeration levels repeat: {levels!r}")
    return vals


def condition_set(levels=DEFAULT_LEVELS, *, controls=()) -> list[Condition]:
    """Every condition of the thesis's set at ``levels`` (41 at the default three levels:
    13 point-light, 7 figure, 7 each for the sack, tea pot and broom), plus, for each
    ``controls`` name, the point-light conditions with that control."""
    from .controls import CONTROLS

    lv = _check_levels(levels)
    ctl = tuple(str(c).strip().lower() for c in controls)
    for c in ctl:
        if c not in CONTROLS:
            raise GaitfitError(f"unknown control {c!r}; use one of {', '.join(CONTROLS)}")
    out = []
    for actor, conds in ACTOR_CONDITIONS.items():
        for c in conds:
            for level in (0.0,) if CONDITIONS[c][0] is None else lv:
                out.append(Condition(actor, c, level))
    for control in ctl:
        out += [Condition(k.actor, k.condition, k.level, control) for k in out
                if k.actor == "points" and k.control is None]  # fmt: skip
    return out
