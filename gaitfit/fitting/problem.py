"""The fit's problem definition: options, the data and prior containers, the ``z`` layout.

The parameters act on the joints only through a per-frame vector ``z`` (:data:`Z3` for 3D
data, :data:`Z2` for 2D images); its components are named here once and used by every
module instead of bare indices.  The data a solver sees is one :class:`FitData`, the weak
priors one :class:`Prior` (both ``equinox.Module``s: arrays are leaves, the fitted joint
set is static).  The parameter PyTree ``theta`` stays a ``dict`` whose flat order
(``ravel_pytree``: sorted keys, each leaf raveled) is the order of ``J``, ``H`` and the
covariance.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import equinox as eqx
import jax
import numpy as np

from ..core.params import WalkerParams
from ..model.kinematics import ALL_JOINTS, NZ_LOCAL, live_columns
from .diagnostics import Diagnostic

__all__ = [
    "FitOptions",
    "FitResult",
    "FitData",
    "Prior",
    "Joints",
    "ZLayout",
    "Z3",
    "Z2",
    "z_layout",
    "observed_joints",
    "joint_selection",
]


@dataclass(frozen=True)
class FitOptions:
    """Fitting options (static).

    Attributes:
        robust: refit with a pseudo-Huber loss (scale 3 x the robust residual SD).
        max_steps: Levenberg-Marquardt iteration cap per stage.
        solver: ``"lm"`` (:func:`gaitfit.fitting.lm`) or ``"optimistix"`` (optimistix's
            Levenberg-Marquardt on the same residual: the cross-check).
        knot_cycles: B-spline knot spacing of the path and heading, in gait cycles.
        max_knot_intervals: cap on the number of spline intervals (long recordings).
            A 3D walker whose heading turns more than 10 deg per cycle gets knots every
            cycle (at most) and twice the cap (:func:`gaitfit.fitting.start.knot_intervals`).
        prior_weight: strength of the weak priors on limb/segment parameters.
        n_harmonics: limb Fourier harmonics fitted (<= 3).
        rtol, atol: the LM's relative step and relative cost-decrease tolerances.
        population_prior: 2D fits: ``True``: the flexible analysis model, its leaves
            held near the real walkers' (:mod:`gaitfit.fitting.population`);
            ``False``: the thesis model in 2D; ``"auto"`` (default): the thesis model
            first, then the flexible one from its answer, kept where it explains the
            image better than its extra leaves cost (:func:`gaitfit.fitting.driver.
            flexible_wins`).  On the thesis's own walkers the population prior, which
            no image can overrule from one view, biased Cm by up to 0.02 (tracked at 30
            deg); on real walkers it takes the torsion ratio from -20..-40 % to within
            15 % (``docs/video_validation.md``).
        population_exclude: walk names left out of that prior (leave-one-out checks).
        limb_weight_3d: 3D fits: the weight of the elbows, wrists, knees and ankles
            against the head, shoulders and hips (1), so that the limbs' misfit does not
            move the shoulder and hip lines (:data:`gaitfit.fitting.start.LIMB_WEIGHT_3D`,
            docs/conventions.md); 1.0: every joint alike.  2D fits weight every joint 1.
    """

    robust: bool = True
    max_steps: int = 200
    solver: str = "lm"
    knot_cycles: float = 2.0
    max_knot_intervals: int = 5
    prior_weight: float = 0.05
    n_harmonics: int = 3
    rtol: float = 1e-8
    atol: float = 1e-8
    population_prior: bool | str = "auto"
    population_exclude: tuple[str, ...] = ()
    limb_weight_3d: float = 0.1


@dataclass
class FitResult:
    """Result of :func:`gaitfit.fitting.fit`.

    ``params`` is the fitted :class:`WalkerParams` (torso units); ``indices`` maps names to
    ``{"value": float|None, "stderr": float|None}``; rotations are nested per axis.
    ``diagnostics`` are typed flags (:mod:`gaitfit.fitting.diagnostics`): what was left
    out of the fit and why an index is null; :func:`gaitfit.results.warning_texts` turns
    them into the result JSON's ``warnings`` and :func:`gaitfit.results.result_json`
    gives the whole result JSON.  ``extra``: ``autocorr`` (lag-1 r of the residuals),
    ``sigma_torso``, ``scale``, ``start`` (index of the chosen start),
    ``log_shoulder_hip_ratio`` (its stderr), ``window`` (3D: fitted frames),
    ``azimuth_deg`` / ``elevation_deg`` (2D, the azimuth in (-180, 180]), ``view_fixed``
    (2D: the camera was given), ``withheld`` (2D, side/front view: the torsion ratio
    entry before it was withheld).
    """

    params: WalkerParams
    indices: dict
    covariance: np.ndarray
    rms_residual: float
    units: str
    frames: int
    iterations: int
    converged: bool
    diagnostics: tuple[Diagnostic, ...] = ()
    dim: int = 3
    extra: dict = field(default_factory=dict)
    predicted: np.ndarray | None = None

    # conveniences for library users (README, notebooks); the schema and the texts live
    # in gaitfit.results, imported at call time (it imports this package's diagnostics)
    @property
    def warnings(self) -> list[str]:
        """The diagnostics as sentences (:func:`gaitfit.results.warning_texts`)."""
        from ..results import warning_texts

        return warning_texts(self.diagnostics)

    def to_json(self, input_name: str | None = None) -> dict:
        """The result JSON of DESIGN.md (:func:`gaitfit.results.result_json`)."""
        from ..results import result_json

        return result_json(self, input_name)


class ZLayout:
    """Named components of the per-frame vector ``z`` (static; shared by 2D and 3D).

    ``z`` holds, per frame: the shoulder and hip (roll, yaw, pitch) angles in rad, the 16
    limb angles (8 segments x (x, z)) in rad, the widths ``s`` and ``h``, the 4 segment
    lengths and the head offset (torso units), the femurs' and humeri's axial angles
    (rad) and the segment-length asymmetries: the :data:`NZ_LOCAL` local components of
    :func:`gaitfit.model.kinematics.local_joints_and_jacobian`; then the whole-body
    oscillation (torso units) and the scale ``L`` (data units per torso), then the
    placement in the data (:data:`Z3`, :data:`Z2`).
    """

    SHOULDER = slice(0, 3)
    HIP = slice(3, 6)
    LIMB = slice(6, 22)
    S = 22
    H = 23
    SEG = slice(24, 28)
    HEAD = slice(28, 30)
    #: axial rotations (rad): right, left femur, then right, left humerus (``AXIAL_ARM``)
    AXIAL = slice(30, 32)
    AXIAL_ARM = slice(32, 34)
    ASYM = slice(34, 38)
    LOCAL = NZ_LOCAL
    OSC = slice(38, 41)
    SCALE = 41
    #: the path's components (data units), after the placement angles
    PATH: slice
    SIZE: int
    DIM: int


class Z3(ZLayout):
    """3D placement: heading (rad), tilt (2, rad), Cm path (3, data units)."""

    HEADING = 42
    TILT = slice(43, 45)
    PATH = slice(45, 48)
    SIZE = 48
    DIM = 3


class Z2(ZLayout):
    """2D image placement: azimuth and elevation (deg), image path (2, px)."""

    AZIMUTH = 42
    ELEVATION = 43
    PATH = slice(44, 46)
    SIZE = 46
    DIM = 2


assert ZLayout.OSC.start == NZ_LOCAL == ZLayout.ASYM.stop
assert ZLayout.AXIAL.stop == ZLayout.AXIAL_ARM.start


def z_layout(dim: int) -> type[ZLayout]:
    """:class:`Z3` or :class:`Z2` for data of dimension ``dim``."""
    return Z3 if dim == 3 else Z2


@dataclass(frozen=True)
class Joints:
    """A static set of joint indices (a pytree without leaves: it is part of the
    compiled function's key, so the kinematics are traced for these joints only)."""

    idx: tuple[int, ...]

    def __iter__(self):
        return iter(self.idx)

    def __len__(self):
        return len(self.idx)


jax.tree_util.register_static(Joints)


class FitData(eqx.Module):
    """The data of one fit (frames ``T``, joints 13, dimension ``D``).

    Attributes:
        obs: (T, 13, D) observations in data units (missing -> 0 with weight 0).
        w: (T, 13) weights (1 observed, 0 missing or padding).
        t: (T,) times in s from the first frame.
        B: (T, K) cubic B-spline basis of the path and heading.
        unit: the length unit (data units per torso at the start): residuals are
            divided by it.
        R_align: (3, 3) columns: body x, y, z in data axes (identity for 2D).
        joints: the fitted joints (static, :func:`observed_joints`), or ``None`` = all.
    """

    obs: np.ndarray
    w: np.ndarray
    t: np.ndarray
    B: np.ndarray
    unit: np.ndarray
    R_align: np.ndarray
    joints: Joints | None = eqx.field(static=True, default=None)

    @property
    def dim(self) -> int:
        return self.obs.shape[-1]


class Prior(eqx.Module):
    """The weak priors (:func:`gaitfit.fitting.objective.make_prior`): their weight
    ``w`` and the means of the limb coefficients, segment lengths, head offset and
    widths (parameter units); ``limb_scale`` holds the higher harmonics closer.
    ``view`` (2D, or ``None``): a known camera, ``(2, 2)`` rows (azimuth, elevation) of
    (value in deg, stiffness per deg; 0 = fitted), held by a stiff prior.
    ``pop_mean``, ``pop_coef`` (2D, or ``None``): the population prior of the flexible
    leaves (:mod:`gaitfit.fitting.population`): per leaf its mean and the coefficient of
    its residual ``coef * (value - mean)`` (not scaled by ``w``).  ``flex_scale``: the
    flexible leaves' ridges relaxed (3D: :data:`~gaitfit.fitting.objective.RELAX_3D`)."""

    w: np.ndarray
    limb: np.ndarray
    limb_scale: np.ndarray
    log_seg: np.ndarray
    head: np.ndarray
    log_s: np.ndarray
    log_h: np.ndarray
    view: np.ndarray | None = None
    pop_mean: dict | None = None
    pop_coef: dict | None = None
    #: multiplies the flexible leaves' mean-0 ridges (``objective.FLEX_RIDGES``)
    flex_scale: float = 1.0


def plain_residuals(r, data: FitData) -> np.ndarray:
    """Flat data residuals ``r`` (``(pred - obs) * w / unit``) with the joint weights
    (:func:`gaitfit.fitting.start.joint_weights`) undone: torso units per coordinate, 0
    where unobserved."""
    w = np.repeat(np.asarray(data.w).reshape(-1), np.asarray(data.obs).shape[-1])
    r = np.asarray(r, float).reshape(-1)
    return np.where(w > 0, r / np.where(w > 0, w, 1.0), 0.0)


def observed_joints(w) -> Joints:
    """The joints with data in any frame (static): the normal equations compute only
    their kinematics, and only the parameters that move them enter the GEMMs."""
    return Joints(tuple(int(j) for j in np.flatnonzero(np.asarray(w).sum(0) > 0)))


def joint_selection(data: FitData):
    """Static ``(joints, cols, zlive)``: the fitted joints (``data.joints``, else all),
    the local z columns that move them and the z components that do."""
    joints = tuple(data.joints) if data.joints is not None else ALL_JOINTS
    cols = live_columns(joints)
    return joints, cols, np.asarray(cols + tuple(range(NZ_LOCAL, z_layout(data.dim).SIZE)))
