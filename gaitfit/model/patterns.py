"""Table 4 motion patterns and the exaggeration operator.

A designation ``"q-r"`` (e.g. ``"1.10-4.00"``) is the shoulder/hip size ratio ``q``
followed by the torsion ratio ``r`` (shoulder yaw / hip yaw), Table 4.

How a designation becomes a walker (the thesis does not say; our decisions):

- Widths: ``s / h = q`` with the mean width kept at Cutting's half shoulder width of
  0.4 torso (``s + h = 1.6``).  Then ``Cm = q / (1 + q)``: 0.524 for 1.10 and 0.495 for
  0.98, matching the 52 % (male) and 49 % (female) of Cutting, Proffitt & Kozlowski (1978).
- Yaw (y): Table 2's male and female yaws both total 6.44 + 1.69 = 8.13 deg; a pattern
  splits that total in the ratio ``r``: shoulder ``8.13 r / (1 + r)``, hip
  ``8.13 / (1 + r)``.  So ``torsion_ratio == r`` exactly (Table 2's own 6.44 / 1.69 is
  3.81, "virtually unchanged" from 4:1 in the thesis's words).  The exact Table 2 walkers
  are available as ``"table2-male"`` / ``"table2-female"``.
- Roll (x): shoulders 1/5 and hips 1/4 of their yaw ("The x-axis rotation of the shoulders
  is 1/5 the y-axis rotation, while the x-axis rotation of the hips is 1/4", Summary).
- Pitch (z): Table 2's 2.00 (shoulder lean) and 4.00 (hip tilt) for every pattern.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.params import TABLE2, WalkerParams
from ..errors import GaitfitError

__all__ = [
    "PATTERNS",
    "PATTERN_DESCRIPTIONS",
    "pattern",
    "pattern_params",
    "exaggerate",
    "ANDROGYNOUS_SIZE_RATIO",
    "TOTAL_YAW_DEG",
]

#: Table 4 designations and descriptions, in the thesis's order.
PATTERN_DESCRIPTIONS: dict[str, str] = {
    "1.04-1.00": "androgyny",
    "1.10-4.00": "typical male",
    "0.98-0.25": "typical female",
    "1.04-4.00": "masculine in movement only",
    "1.04-0.25": "feminine in movement only",
    "1.10-1.00": "masculine in form only",
    "0.98-1.00": "feminine in form only",
    "1.10-0.25": "masculine form; feminine movement",
    "0.98-4.00": "feminine form; masculine movement",
}
PATTERNS: tuple[str, ...] = tuple(PATTERN_DESCRIPTIONS)
ANDROGYNOUS_SIZE_RATIO = 1.04
TOTAL_YAW_DEG = TABLE2["male"]["shoulder"][1] + TABLE2["male"]["hip"][1]  # 8.13
_MEAN_WIDTH_SUM = 1.6  # s + h, torso units (half shoulder width 0.4 torso)


def pattern_params(size_ratio: float, torsion_ratio: float, **overrides) -> WalkerParams:
    """Walker with shoulder/hip size ratio ``size_ratio`` and torsion ratio ``torsion_ratio``."""
    q, r = float(size_ratio), float(torsion_ratio)
    if not (math.isfinite(q) and q > 0 and math.isfinite(r) and r > 0):
        raise GaitfitError(
            f"size ratio and torsion ratio must be positive numbers, got {size_ratio}, "
            f"{torsion_ratio}"
        )
    s = _MEAN_WIDTH_SUM * q / (1 + q)
    h = _MEAN_WIDTH_SUM / (1 + q)
    sy = TOTAL_YAW_DEG * r / (1 + r)
    hy = TOTAL_YAW_DEG / (1 + r)
    kw = dict(
        shoulder_width=s,
        hip_width=h,
        shoulder_rotation_deg=(sy / 5.0, sy, TABLE2["male"]["shoulder"][2]),
        hip_rotation_deg=(hy / 4.0, hy, TABLE2["male"]["hip"][2]),
    )
    kw.update(overrides)
    return WalkerParams(**kw)


def _parse(name: str) -> tuple[float, float]:
    try:
        q_s, r_s = name.split("-")
        return float(q_s), float(r_s)
    except ValueError:
        raise GaitfitError(
            f"unknown pattern {name!r}; use one of {', '.join(PATTERNS)}, table2-male, "
            "table2-female, or 'Q-R' with a size ratio Q and torsion ratio R (e.g. 1.10-4.00)"
        ) from None


def pattern(name: str, **overrides) -> WalkerParams:
    """A named pattern: the nine Table 4 designations, ``table2-male``/``table2-female``,
    or any ``"Q-R"`` designation.  ``overrides`` replace fields (e.g. ``torso_length``)."""
    key = name.strip().lower()
    if key in ("table2-male", "table2-female"):
        sex = key.split("-")[1]
        kw = dict(
            shoulder_rotation_deg=TABLE2[sex]["shoulder"], hip_rotation_deg=TABLE2[sex]["hip"]
        )
        q = 1.10 if sex == "male" else 0.98
        kw.update(shoulder_width=_MEAN_WIDTH_SUM * q / (1 + q), hip_width=_MEAN_WIDTH_SUM / (1 + q))
        kw.update(overrides)
        return WalkerParams(**kw)
    q, r = _parse(key)
    return pattern_params(q, r, **overrides)


def _formula2_roll_factor(yaw_deg: float, new_yaw_deg: float, y_per_x: float) -> float:
    """How much a roll grows when its yaw goes from ``yaw_deg`` to ``new_yaw_deg``.

    Table 2's rolls and yaws both come from Formula (2) on the Table 1 excursions
    (torso 10, ``t = 5``, half width ``s = 4``; :func:`gaitfit.indices.table2_from_table1`):
    the yaw from the x-excursion, the roll from the y-excursion = x-excursion / 5
    (shoulders) or / 4 (hips).  Formula (2) is inverted for the x-excursion behind each
    yaw, and the ratio of the two rolls that Formula (2) gives is returned.
    """
    t, s = 5.0, 4.0
    big_h = math.hypot(t, s)
    lam = math.asin(t / big_h)

    def excursion(a_deg):  # inverse of Formula (2): d = t - H sin(lambda - alpha)
        return t - big_h * math.sin(lam - math.radians(a_deg))

    def roll(d):  # Formula (2)
        return lam - math.asin((t - d) / big_h)

    d0, d1 = excursion(yaw_deg), excursion(new_yaw_deg)
    if not (0 < d1 * y_per_x < t + big_h and d0 > 0):
        raise GaitfitError(
            f"a yaw of {new_yaw_deg:.3g} deg is beyond Formula (2)'s geometry; use a smaller "
            "exaggeration"
        )
    return roll(d1 * y_per_x) / roll(d0 * y_per_x)


def exaggerate(params: WalkerParams, percent: float, *, form: bool = True) -> WalkerParams:
    """Exaggerate a walker along the masculine-feminine axis by ``percent`` (> -100).

    Motion, as the thesis's numbers define it: +P % multiplies the sex-typical dominant
    rotation by ``1 + P/100`` -- the shoulder yaw if the torsion ratio is above 1, the hip
    yaw if below (an androgynous 1:1 motion is unchanged).  Figures 11 and 12 ("Motion
    Pattern 7.62", "0.13") are Table 2's 6.44/1.69 = 3.81 doubled and 1.69/6.44 = 0.262
    halved at +100 %, and "increasing the masculine feature of shoulder rotation by 20%"
    (Summary) is ``x 1.2``; so the torsion ratio becomes ``r (1 + P/100)`` (masculine) or
    ``r / (1 + P/100)`` (feminine).  The roll of the same structure follows its yaw through
    Formula (2) (:func:`_formula2_roll_factor`); pitches are unchanged.  200 % and 300 %
    (the thesis's Marilyn Monroe remark) work the same way.

    Form (``form=True``, the "modelling" conditions): the log shoulder/hip size ratio moves
    away from the androgynous 1.04 by the factor ``1 + P/100``, keeping ``s + h``; 1.10
    becomes 1.163 at +100 % (Cm 52.4 % -> 53.8 %), 0.98 becomes 0.923 (49.5 % -> 48.0 %).
    The thesis gives no number for exaggerated form; see ``docs/conventions.md``.
    """
    p = float(percent)
    if not math.isfinite(p) or p <= -100:
        raise GaitfitError(
            f"exaggeration must be a number above -100 percent, got {percent}; "
            "+100 doubles the sex-typical rotation, -50 halves it"
        )
    f = 1.0 + p / 100.0
    sr = np.asarray(params.shoulder_rotation_deg, float).copy()
    hr = np.asarray(params.hip_rotation_deg, float).copy()
    tr = float(params.torsion_ratio)
    if tr > 1.0 + 1e-12:
        sr[0] *= _formula2_roll_factor(sr[1], sr[1] * f, 1.0 / 5.0)
        sr[1] *= f
    elif tr < 1.0 - 1e-12:
        hr[0] *= _formula2_roll_factor(hr[1], hr[1] * f, 1.0 / 4.0)
        hr[1] *= f
    changes = dict(shoulder_rotation_deg=sr, hip_rotation_deg=hr)
    if form:
        s, h = float(params.shoulder_width), float(params.hip_width)
        q_new = ANDROGYNOUS_SIZE_RATIO * (s / h / ANDROGYNOUS_SIZE_RATIO) ** f
        changes.update(
            shoulder_width=(s + h) * q_new / (1 + q_new), hip_width=(s + h) / (1 + q_new)
        )
    return params.replace(**changes)
