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


def exaggerate(params: WalkerParams, percent: float) -> WalkerParams:
    """Exaggerate a walker along the masculine-feminine axis by ``percent`` (>= -100).

    Motion (after "increasing the masculine feature of shoulder rotation by 20%",
    Summary): the sex-typical rotation grows by ``percent`` - the shoulder rotations (x, y)
    if the torsion ratio is above 1, the hip rotations if below; an androgynous 1:1 motion
    is unchanged.  Form: the log shoulder/hip size ratio moves away from the androgynous
    1.04 by the factor ``1 + percent/100``, keeping ``s + h``.  Both keep the geometry valid
    at any strength (widths and amplitudes stay positive; the thesis's +50 %, +100 % and
    200 %, 300 % increases all work).  ``percent = -100`` removes the sex-typical excess.
    """
    p = float(percent)
    if not math.isfinite(p) or p < -100:
        raise GaitfitError(f"exaggeration must be a number >= -100 percent, got {percent}")
    f = 1.0 + p / 100.0
    sr = np.asarray(params.shoulder_rotation_deg, float).copy()
    hr = np.asarray(params.hip_rotation_deg, float).copy()
    tr = float(params.torsion_ratio)
    if tr > 1.0 + 1e-12:
        # grow shoulder rotation: the excess over the hip yaw scales by f
        target = hr[1] + (sr[1] - hr[1]) * f
        sr[:2] *= target / sr[1]
    elif tr < 1.0 - 1e-12:
        target = sr[1] + (hr[1] - sr[1]) * f
        hr[:2] *= target / hr[1]
    s, h = float(params.shoulder_width), float(params.hip_width)
    q = s / h
    q_new = ANDROGYNOUS_SIZE_RATIO * (q / ANDROGYNOUS_SIZE_RATIO) ** f
    tot = s + h
    return params.replace(
        shoulder_width=tot * q_new / (1 + q_new),
        hip_width=tot / (1 + q_new),
        shoulder_rotation_deg=sr,
        hip_rotation_deg=hr,
    )
