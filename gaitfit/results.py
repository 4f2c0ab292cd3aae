"""The result JSON of DESIGN.md, the warning texts, and the one "value ± stderr" format.

:func:`result_json` turns a :class:`~gaitfit.fitting.FitResult` into the result JSON
(one object per input; 2D results get ``fit.azimuth_deg`` / ``fit.elevation_deg``);
:func:`warning_texts` words the fit's typed diagnostics
(:mod:`gaitfit.fitting.diagnostics`) as the JSON's ``warnings``; :func:`emit_warnings`
issues them as :class:`~gaitfit.errors.GaitfitWarning` for library users (the fit
itself issues none); :func:`format_entry` writes an index entry
``{"value", "stderr"}`` as text; :func:`cm_widths` says which widths a Cm is made of
(the result JSON's ``cm_widths``, docs/conventions.md "Which Cm").
"""

from __future__ import annotations

import warnings

from .errors import GaitfitWarning
from .fitting import diagnostics as dg

__all__ = ["INDEX_KEYS", "CM_WIDTHS", "CM_WIDTHS_WORDS", "JOINT_CENTRE_CM", "cm_widths",
           "cm_label", "result_json", "warning_text", "warning_texts", "emit_warnings",
           "format_entry"]  # fmt: skip

#: the scalar indices of the result JSON, in order
INDEX_KEYS = ("cm", "torsion_ratio", "shoulder_hip_ratio", "period_s", "cutting_torsion_deg")


#: the two kinds of Cm: from body widths (the thesis's and Cutting, Proffitt & Kozlowski's
#: 49 % / 52 %; the thesis model's points) or from joint-centre widths (mocap skeletons)
CM_WIDTHS = ("body-width", "joint-centre")
#: each kind in a few words, for tables
CM_WIDTHS_WORDS = {"body-width": "body widths", "joint-centre": "joint-centre widths"}
#: Cm at or above this (s/h >= 1.38) is made of joint-centre widths: body widths give
#: s/h 0.92-1.16 (Table 4 and its +100 % form, Cm 0.48-0.54), joint centres of real
#: walkers s/h 1.8-2.1 (six CMU walks, Cm 0.646-0.675); nothing falls in between
JOINT_CENTRE_CM = 0.58


def cm_widths(cm) -> str | None:
    """``"joint-centre"`` or ``"body-width"``: which widths a Cm value (or its entry
    ``{"value", ...}``) is made of, by :data:`JOINT_CENTRE_CM`; ``None`` for a null Cm."""
    v = cm.get("value") if isinstance(cm, dict) else cm
    if v is None or not v == v:
        return None
    return "joint-centre" if float(v) >= JOINT_CENTRE_CM else "body-width"


def cm_label(kind: str | None) -> str:
    """The words for a Cm of ``kind`` (:data:`CM_WIDTHS`) in tables and plots."""
    if kind == "joint-centre":
        return "Cm from joint-centre widths (not comparable with the thesis's body-width 49 %/52 %)"
    if kind == "body-width":
        return "Cm from body widths (the thesis's: 49 % female, 52 % male)"
    return "Cm (widths unknown: Cm not identifiable)"


def _thinned(d: dg.Thinned) -> str:
    note = f"long recording: fitted every {d.stride}th frame" if d.stride > 1 else ""
    if d.central is not None:
        note = (note + "; " if note else "long recording: ") + (
            f"fitted the central {d.central} frames ({d.seconds:.1f} s)"
        )
    return note


def warning_text(d: dg.Diagnostic) -> str:
    """The user-facing sentence of one diagnostic."""
    if isinstance(d, dg.SteadyWindow):
        return (
            f"fitted frames {d.start}-{d.stop - 1} of {d.n_frames}, the longest stretch "
            "of steady walking (standing, turning or other moves left out)"
        )
    if isinstance(d, dg.Spikes):
        return (
            f"glitches left out of the fit: {d.samples} joint position"
            f"{'s' if d.samples != 1 else ''} in {d.frames} frame{'s' if d.frames != 1 else ''} "
            "far from the joint's motion in the frames around (a swapped marker, a bad frame)"
        )
    if isinstance(d, dg.Thinned):
        return _thinned(d)
    if isinstance(d, dg.CorrelatedResiduals):
        return (
            f"residuals are strongly correlated in time (lag-1 r = {d.rho:.2f}): the model "
            "does not follow this walker closely; standard errors were inflated accordingly"
        )
    if isinstance(d, dg.UnreliableHips):
        return (
            f"hip points only {d.separation:.2f} torso lengths apart with "
            f"{100 * d.variation:.0f} % frame-to-frame variation in their distance: not hip "
            "joint centres (e.g. a Kinect skeleton); hip rotations, Cm, shoulder/hip ratio "
            "and torsion ratio withheld (null)"
        )
    if isinstance(d, dg.Sideways):
        return (
            f"the legs swing along the shoulder and hip line ({100 * d.share:.0f} % of "
            "their swing; a forward walk: about 1 %): this is not a forward walk "
            "(side-stepping, or a skeleton fitted facing the sensor while the person "
            "walked across it, as Kinect v1 does); the rotations are measured against a "
            "walking direction the legs do not follow"
        )
    if isinstance(d, dg.WeakRatio):
        return (
            f"hip yaw {d.hip_yaw:.1f} +- {d.stderr:.1f} deg is not resolved from zero: the "
            "torsion ratio (shoulder yaw over hip yaw) is reported, but it is weakly "
            "determined and its stderr is a first-order approximation"
        )
    if isinstance(d, dg.Turning):
        return (
            f"the walker turns {d.degrees:.0f} deg over the {d.cycles:.1f} fitted gait cycles "
            "(too little straight walking to leave the turn out): the rotation amplitudes "
            "are read about the turning walking direction and can be biased; compare the "
            "direct estimate, or trim the recording to the straight walking"
        )
    if isinstance(d, dg.UnseenJoint):
        side, _, joint = str(d.joint).partition("_")
        name = {"l": "left ", "r": "right "}.get(side, side + " ") + joint
        return (
            f"the {name} was seen in {100 * d.seen:.0f} % of the frames (hidden, e.g. by depth "
            f"occlusion) and the model does not follow this walker (lag-1 r = {d.rho:.2f}): "
            f"the {d.part} line's width and rotations would rest on the model alone; "
            f"{d.part} rotations, Cm, shoulder/hip ratio and torsion ratio withheld (null)"
        )
    if isinstance(d, dg.Unidentified):
        if d.index == "cm":
            return (
                f"center of moment not identifiable from these data (stderr {d.stderr:.3g}); "
                "reported as null"
            )
        if d.index == "torsion_ratio":
            return (
                "torsion ratio not identifiable from these data (shoulder or hip yaw not "
                f"resolved; stderr {d.stderr:.3g}); reported as null"
            )
        return "shoulder/hip size ratio not identifiable from these data; reported as null"
    if isinstance(d, dg.ReversedYaw):
        return (
            f"fitted yaw has the opposite phase to the thesis's walk cycle for the {d.part} "
            "(amplitudes are reported as magnitudes)"
        )
    if isinstance(d, dg.NotConverged):
        return "the optimiser stopped before converging"
    if isinstance(d, dg.RotationBlind):
        return (
            f"{d.part} rotation about {', '.join(d.axes)} not identifiable (no fitted joint "
            "depends on it); reported as null"
        )
    if isinstance(d, dg.HipPitchDegenerate):
        return (
            "hip pitch (the constant forward tilt of the hips) not identifiable from these "
            "data: its effect on the joints is matched by a body tilt with a thigh flexion "
            f"but for second-order terms (variance inflation {d.vif:.0f}), which the "
            f"time-correlated misfit (lag-1 r = {d.rho:.2f}) overwhelms; reported as null"
        )
    if isinstance(d, dg.ShoulderPitchDegenerate):
        return (
            "shoulder pitch (the constant forward lean of the shoulders) not identifiable from "
            "these data: its effect on the joints is matched by a body tilt with an arm "
            f"flexion but for second-order terms (variance inflation {d.vif:.0f}), which the "
            f"time-correlated misfit (lag-1 r = {d.rho:.2f}) overwhelms; reported as null"
        )
    if isinstance(d, dg.HipPitchUnidentified):
        return (
            f"hip pitch not identifiable from these data (stderr {d.stderr:.3g} deg); "
            "reported as null"
        )
    if isinstance(d, dg.DegenerateView):
        widths = (
            "; the shoulder and hip widths lie along the line of sight too: Cm and the "
            "shoulder/hip size ratio withheld (null)"
            if d.view == "side view"
            else ""
        )
        return (
            f"near the {d.view} (camera azimuth {d.azimuth:.1f} deg): shoulder and hip yaw move the "
            "joints along the line of sight and enter the image only at second order; "
            f"torsion ratio, yaw amplitudes and Cutting torsion withheld (null){widths}. Film "
            "from 30-60 deg off the walking direction to measure them"
        )
    raise TypeError(f"not a gaitfit diagnostic: {d!r}")


def warning_texts(result_or_diagnostics) -> list[str]:
    """The warning sentences of a FitResult (or of a sequence of diagnostics)."""
    diags = getattr(result_or_diagnostics, "diagnostics", result_or_diagnostics)
    return [warning_text(d) for d in diags]


def emit_warnings(result, *, stacklevel: int = 2) -> None:
    """Issue a FitResult's warnings as :class:`~gaitfit.errors.GaitfitWarning`."""
    for text in warning_texts(result):
        warnings.warn(text, GaitfitWarning, stacklevel=stacklevel)


def result_json(result, input_name: str | None = None) -> dict:
    """The result JSON of DESIGN.md for one fitted input (``result``: a FitResult)."""
    d = {"input": input_name}
    for k in INDEX_KEYS:
        d[k] = result.indices[k]
    d["cm_widths"] = cm_widths(d["cm"])
    d["shoulder_rotation_deg"] = result.indices["shoulder_rotation_deg"]
    d["hip_rotation_deg"] = result.indices["hip_rotation_deg"]
    d["fit"] = {
        "converged": bool(result.converged),
        "rms_residual": float(result.rms_residual),
        "units": result.units,
        "frames": int(result.frames),
        "iterations": int(result.iterations),
    }
    if result.dim == 2:
        d["fit"]["azimuth_deg"] = result.extra.get("azimuth_deg")
        d["fit"]["elevation_deg"] = result.extra.get("elevation_deg")
        d["fit"]["model"] = result.extra.get("model_2d")
        # the stderr includes the one-view model error of a real walker
        # (gaitfit.fitting.model_error)
        d["fit"]["model_error"] = bool(result.extra.get("model_error", False))
    d["warnings"] = warning_texts(result)
    return d


def format_entry(entry, digits: int = 3, *, null: str = "null") -> str:
    """``"v ± s"`` (``digits`` decimals) of an index entry; ``"v"`` without a stderr;
    ``null`` where the value is null or the entry missing."""
    if not isinstance(entry, dict) or entry.get("value") is None:
        return null
    v, s = entry["value"], entry.get("stderr")
    if s is None:
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} ± {s:.{digits}f}"
