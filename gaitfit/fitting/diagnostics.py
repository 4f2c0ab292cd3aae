"""Typed diagnostics of a fit: what was left out and why an index is reported as null.

:func:`gaitfit.fitting.fit` returns these (in :attr:`FitResult.diagnostics`, in the
order they arose) instead of prose; :func:`gaitfit.results.warning_texts` writes the
result JSON's ``warnings`` from them.  Each is a frozen dataclass of plain numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Diagnostic",
    "SteadyWindow",
    "Spikes",
    "Thinned",
    "CorrelatedResiduals",
    "UnreliableHips",
    "Sideways",
    "Unidentified",
    "ReversedYaw",
    "NotConverged",
    "RotationBlind",
    "HipPitchDegenerate",
    "HipPitchUnidentified",
    "DegenerateView",
    "UnseenJoint",
    "Turning",
    "WeakRatio",
]


class Diagnostic:
    """Base class of the diagnostics."""


@dataclass(frozen=True)
class SteadyWindow(Diagnostic):
    """Only frames ``start``..``stop - 1`` of ``n_frames``, the longest stretch of
    steady walking, were fitted (:func:`gaitfit.fitting.window.steady_window`)."""

    start: int
    stop: int
    n_frames: int


@dataclass(frozen=True)
class Spikes(Diagnostic):
    """``samples`` joint positions in ``frames`` frames were glitches (far from the
    joint's motion in the frames around them) and were left out
    (:func:`gaitfit.fitting.window.drop_spikes`)."""

    samples: int
    frames: int


@dataclass(frozen=True)
class Thinned(Diagnostic):
    """A long recording: every ``stride``-th frame fitted and/or (``central`` not
    ``None``) only the central ``central`` frames, spanning ``seconds``."""

    stride: int
    central: int | None = None
    seconds: float | None = None


@dataclass(frozen=True)
class CorrelatedResiduals(Diagnostic):
    """Residuals with lag-1 autocorrelation ``rho`` > 0.5: stderrs were inflated."""

    rho: float


@dataclass(frozen=True)
class UnreliableHips(Diagnostic):
    """The hip points are not joint centres (``separation`` torso lengths apart,
    ``variation`` the SD/median of their distance): hip indices withheld."""

    separation: float
    variation: float


@dataclass(frozen=True)
class Sideways(Diagnostic):
    """A ``share`` (0-1) of the legs' swing runs along the shoulder and hip line (a
    forward walk: about 0; :func:`gaitfit.core.bodyframe.sideways_share`): not a
    forward walk, so the rotations are measured against a direction the legs do not
    walk."""

    share: float


@dataclass(frozen=True)
class Unidentified(Diagnostic):
    """``index`` (``"cm"``, ``"torsion_ratio"``, ``"shoulder_hip_ratio"``) not
    identifiable (stderr ``stderr``): reported as null."""

    index: str
    stderr: float


@dataclass(frozen=True)
class ReversedYaw(Diagnostic):
    """The fitted yaw of ``part`` (``"shoulders"`` or ``"hips"``) has the opposite
    phase to the thesis's walk cycle (amplitudes are reported as magnitudes)."""

    part: str


@dataclass(frozen=True)
class NotConverged(Diagnostic):
    """The solver stopped at its step cap before converging."""


@dataclass(frozen=True)
class RotationBlind(Diagnostic):
    """No fitted joint depends on ``part``'s (``"shoulder"``/``"hip"``) rotation about
    ``axes`` (e.g. ``("y",)``): reported as null."""

    part: str
    axes: tuple[str, ...]


@dataclass(frozen=True)
class UnseenJoint(Diagnostic):
    """``joint`` (e.g. ``"l_hip"``) was seen in only ``seen`` (fraction) of the frames
    while its partner was seen, and the model does not follow the walker (lag-1 r
    ``rho`` > 0.5): ``part``'s (``"shoulder"``/``"hip"``) width and rotations would rest
    on the misfitted model alone; they, Cm, s/h and the torsion ratio are withheld."""

    joint: str
    part: str
    seen: float
    rho: float


@dataclass(frozen=True)
class HipPitchDegenerate(Diagnostic):
    """The constant hip pitch is matched by a body tilt with a thigh flexion but for
    second-order terms (variance inflation ``vif``), overwhelmed by a time-correlated
    misfit (lag-1 ``rho``): reported as null."""

    vif: float
    rho: float


@dataclass(frozen=True)
class ShoulderPitchDegenerate(Diagnostic):
    """The constant shoulder lean is matched by a body tilt with an arm flexion but for
    second-order terms (variance inflation ``vif``), overwhelmed by a time-correlated
    misfit (lag-1 ``rho``): reported as null."""

    vif: float
    rho: float


@dataclass(frozen=True)
class HipPitchUnidentified(Diagnostic):
    """The hip pitch's stderr (deg) exceeds max(2 deg, its value): reported as null."""

    stderr: float


@dataclass(frozen=True)
class DegenerateView(Diagnostic):
    """2D: the camera looks at the walker from near the side (``view == "side view"``)
    or the front/back (``"front view"``) at ``azimuth`` deg, where shoulder and hip yaw
    move the joints along the line of sight and enter the image only at second order:
    the torsion ratio, the yaw amplitudes and Cutting's index are reported as null; at
    the side view Cm and the shoulder/hip size ratio too (the widths lie along the line
    of sight)."""

    view: str
    azimuth: float


@dataclass(frozen=True)
class Turning(Diagnostic):
    """3D: the fitted walker's facing turns ``degrees`` over the fitted frames
    (``cycles`` gait cycles), more than :data:`gaitfit.fitting.uncertainty.TURN_WARN_DEG`:
    a turn the steady window could not leave out (too little straight walking around
    it).  Nothing is withheld; the yaws are read about the turning walking direction."""

    degrees: float
    cycles: float


@dataclass(frozen=True)
class WeakRatio(Diagnostic):
    """The hip yaw (the torsion ratio's denominator) is ``hip_yaw`` +- ``stderr`` deg (in
    2D the stderr with the view held), not resolved from zero at one stderr.  The ratio
    is still reported with its first-order stderr (issue 13 item 4: withhold only what
    the data cannot determine at all); near a zero denominator that stderr is a
    linearisation and the ratio's distribution is heavy-tailed, so read the value as
    weakly determined."""

    hip_yaw: float
    stderr: float
