"""The 2D fit's model error on real walkers: what one view of a real person cannot show.

A real walker differs from the analysis model in ways a single view cannot resolve
(a shoulder or hip line a few degrees off square, torso flex, a limb path the Fourier
terms and the population prior do not follow): the fitted indices then sit off the
walker's direct 3D measure by more than the fit's statistical stderr.  Measured by
leave-one-walker-out 2D fits of the CMU walks in ``shared/data/external`` (the
population prior without the walker fitted, as for a stranger's video): Cm was covered
by +-1 stderr in 0.43 of 72 views, the hip yaw in 0.47 (``docs/conventions.md``,
"Model error of a real walker in one view").

:func:`sigma_at` gives, per index, the extra spread (index units) that those fits
showed beyond their own stderr: ``sigma^2 = c0^2 + (c1 cot a)^2`` at the azimuth ``a``,
with ``(c0, c1)`` fitted (non-negative least squares on ``error^2 - stderr^2``) apart for
a given and a fitted view, by ``scripts/make_model_error.py`` into
``gaitfit/fitting/data/model_error.json``.  The ``cot a`` term is the law of a line
turned by ``psi_0`` off square: its image width is ``w sin(a + psi_0) / sin a``, off by
``psi_0 cot a`` (``docs/conventions.md``, "What one view can say"); it carries the Cm
and shoulder/hip-ratio error, which fell from 0.036 at 30 deg to 0.013 at 60 deg on
08_02.  The constant term carries the yaw and roll error of a fitted view (with the view
given the statistical stderr already covered them).

:func:`widen` adds it in quadrature to a 2D fit's stderr where the data show the
thesis model does not follow the walker (the first stage's residuals are correlated in
time, :data:`~.driver.RHO_FLEXIBLE`): a walker of the thesis model itself leaves white
residuals and keeps its statistical stderr.  The torsion ratio's is relative
(``torsion_ratio_rel``, a fraction of the ratio) and calibrated on the ratio itself: an
error of the view scales both yaws alike and cancels in their ratio.
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources

__all__ = ["INDEX_PATHS", "load_terms", "sigma_at", "widen", "flat_stderr", "entry_at"]

#: the indices with a calibrated model error: top-level names, or ``part.axis``
INDEX_PATHS = (
    "cm",
    "shoulder_hip_ratio",
    "period_s",
    *(f"{p}.{a}" for p in ("shoulder_rotation_deg", "hip_rotation_deg") for a in "xyz"),
)


@functools.cache
def load_terms() -> dict:
    """``{"given"|"fitted": {index path: (c0, c1)}}`` from the package's
    ``model_error.json`` (read once)."""
    text = resources.files(__package__).joinpath("data/model_error.json").read_text()
    terms = json.loads(text)["terms"]
    return {view: {k: tuple(map(float, v)) for k, v in t.items()} for view, t in terms.items()}


def sigma_at(azimuth_deg: float, view_given: bool, terms: dict | None = None) -> dict:
    """``{index path: sigma}`` at the azimuth (deg) for a given or fitted view:
    ``sqrt(c0^2 + (c1 cot a)^2)``."""
    terms = load_terms() if terms is None else terms
    cot = abs(math.cos(math.radians(azimuth_deg))) / max(
        abs(math.sin(math.radians(azimuth_deg))), 1e-6
    )
    return {
        k: math.hypot(c0, c1 * cot)
        for k, (c0, c1) in terms["given" if view_given else "fitted"].items()
    }


def entry_at(indices: dict, path: str) -> dict:
    """The index entry at ``path`` (``"cm"``, ``"hip_rotation_deg.y"``) of an indices dict
    (a fit's, or :func:`gaitfit.direct.direct_indices`'s)."""
    node = indices
    for part in path.split("."):
        node = node[part]
    return node


def flat_stderr(indices: dict) -> dict:
    """``{path: stderr}`` of :data:`INDEX_PATHS` and ``torsion_ratio`` (``None`` where
    withheld): the statistical stderr, kept in the result's ``extra`` for calibration."""
    return {p: entry_at(indices, p)["stderr"] for p in (*INDEX_PATHS, "torsion_ratio")}


def widen(indices: dict, sigma: dict) -> dict:
    """``indices`` with each stderr ``s`` replaced by ``sqrt(s^2 + sigma^2)``
    (``sigma``: :func:`sigma_at`'s); withheld indices stay withheld."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in indices.items()}
    for part in ("shoulder_rotation_deg", "hip_rotation_deg"):
        out[part] = {a: dict(e) for a, e in indices[part].items()}

    def add(entry: dict, extra: float) -> None:
        if entry.get("value") is not None and entry.get("stderr") is not None:
            entry["stderr"] = float(math.hypot(float(entry["stderr"]), extra))

    for path in INDEX_PATHS:
        add(entry_at(out, path), sigma.get(path, 0.0))
    tr = out["torsion_ratio"]
    if tr.get("value") is not None:
        add(tr, abs(float(tr["value"])) * sigma.get("torsion_ratio_rel", 0.0))
    return out
