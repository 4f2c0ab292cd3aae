"""The 2D fit's model error on real walkers: what one view of a real person cannot show.

A real walker differs from the analysis model in ways a single view cannot resolve
(a shoulder or hip line a few degrees off square, torso flex, a limb path the Fourier
terms and the population prior do not follow): the fitted indices then sit off the
walker's direct 3D measure by more than the fit's statistical stderr.  Measured by
leave-one-walker-out 2D fits of the CMU walks in ``shared/data/external`` (the
population prior without the walker fitted, as for a stranger's video): Cm was covered
by +-1 stderr in 0.39 of the views, the hip yaw in 0.33 (``docs/conventions.md``,
"Model error of a real walker in one view").

:data:`SIGMA` holds, per index, the extra spread (index units) that those fits showed
beyond their own stderr (method of moments: ``mean(error^2 - stderr^2)``), built by
``scripts/make_model_error.py`` into ``gaitfit/fitting/data/model_error.json``.
:func:`widen` adds it in quadrature to a 2D fit's stderr where the data show the
thesis model does not follow the walker (the thesis stage's residuals are correlated in
time, :data:`~.driver.RHO_FLEXIBLE`): a walker of the thesis model itself leaves white
residuals and keeps its statistical stderr.  The torsion ratio's share comes from the
two yaws' (delta method: ``ratio^2 (s_sy^2 / sy^2 + s_hy^2 / hy^2)``).
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources

__all__ = ["INDEX_PATHS", "load_sigma", "widen", "flat_stderr"]

#: the indices with a calibrated model error: top-level names, or ``part.axis``
INDEX_PATHS = (
    "cm",
    "shoulder_hip_ratio",
    "period_s",
    *(f"{p}.{a}" for p in ("shoulder_rotation_deg", "hip_rotation_deg") for a in "xyz"),
)


@functools.cache
def load_sigma() -> dict:
    """``{index path: sigma}`` from the package's ``model_error.json`` (read once)."""
    text = resources.files(__package__).joinpath("data/model_error.json").read_text()
    return {k: float(v) for k, v in json.loads(text)["sigma"].items()}


def _get(indices: dict, path: str) -> dict:
    node = indices
    for part in path.split("."):
        node = node[part]
    return node


def flat_stderr(indices: dict) -> dict:
    """``{path: stderr}`` of :data:`INDEX_PATHS` and ``torsion_ratio`` (``None`` where
    withheld): the statistical stderr, kept in the result's ``extra`` for calibration."""
    return {p: _get(indices, p)["stderr"] for p in (*INDEX_PATHS, "torsion_ratio")}


def widen(indices: dict, sigma: dict | None = None) -> dict:
    """``indices`` with each stderr ``s`` replaced by ``sqrt(s^2 + sigma^2)``
    (``sigma``: default :func:`load_sigma`); withheld indices stay withheld."""
    sigma = load_sigma() if sigma is None else sigma
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in indices.items()}
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        out[part] = {a: dict(e) for a, e in indices[part].items()}

    def add(entry: dict, extra: float) -> None:
        if entry.get("value") is not None and entry.get("stderr") is not None:
            entry["stderr"] = float(math.hypot(float(entry["stderr"]), extra))

    for path in INDEX_PATHS:
        add(_get(out, path), sigma.get(path, 0.0))
    tr = out["torsion_ratio"]
    if tr.get("value") is not None:
        add(tr, abs(float(tr["value"])) * sigma.get("torsion_ratio_rel", 0.0))
    return out
