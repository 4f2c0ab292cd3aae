"""Cutting's 2D synthetic walker (Cutting 1978b), ported from McLaughlin (1994), Appendix A.

The C program printed in Appendix A ("A program for the synthetic generation of walkers",
an adaptation of Cutting's FORTRAN) draws 11 point lights walking left to right across a
720 x 486 IRIS GL window in 9-degree steps of a 360-degree walk cycle.  This module ports
its model as a pure, differentiable ``jax.numpy`` function of a *continuous* phase:

- :func:`cutting_positions` -- the 13 canonical joints (``gaitfit.trajectory.JOINTS``
  order) at any phase in degrees (0..360 per cycle, any real number; each further cycle
  adds one cycle's forward travel).
- :func:`cutting_visibility` -- the printed occlusion schedule (which dots ``pnt2`` draws).
- :func:`cutting_trajectory` -- a :class:`~gaitfit.trajectory.Trajectory` sampled at the
  program's 9-degree frames (40 per cycle) by default.
- :func:`cutting_constants` -- the program's derived constants (STEP, HEX, ..., DELAY).

Inputs are those of ``hipsNshldrs``: hip swing, shoulder swing and step (fraction of the
figure's height), with ``STEP = step * TORSO * 3.25`` (pixels), ``HEX = hip_swing * .03 *
STEP``, ``HEY = HEX / 4``, ``SEX = shoulder_swing * HEX``, ``SEY = SEX / 5`` (Table 1:
y-excursion = x/4 at the hips, x/5 at the shoulders), plus ``TORSO`` (85) and ``TIME``
(300).  Table 1's average walkers are ``hip_swing=1/3, shoulder_swing=4`` (male: hip x 1 %,
shoulder x 4 % of the step) and ``hip_swing=4/3, shoulder_swing=1/4`` (female: 4 % and
1 %), see :data:`TABLE1_SETTINGS`.

Coordinates
-----------
Screen pixels of the GL window, **y up** (IRIS GL's default ``ortho2``), exactly the
arguments of ``pnt2``: ``x = X...``, ``y = Y... + YTRANS`` with ``YTRANS = 200``.  The
walker faces and moves towards +x (left to right); the viewer sees its **right** side
(every right-side joint is drawn in every frame, the left ones are occluded part of the
cycle), i.e. the DESIGN.md side view at azimuth 0.  A ``Trajectory`` built here has
``coords="world"``, ``units="px"``.

Phase 0 is the right-foot-forward double support (right heel strike, ``COSA = 1``); 90 the
right single support (right hip up, right shoulder down); 180 the left-foot-forward double
support; 270 the left single support.

Right/left mapping
------------------
``XHEAD -> head``, ``XSHOR/XSHOL -> r_/l_shoulder``, ``XELBR/XELBL -> r_/l_elbow``,
``XWRIR/XWRIL -> r_/l_wrist``, ``XHIPR/XHIPL -> r_/l_hip``, ``XKNER/XKNEL -> r_/l_knee``,
``XANKR/XANKL -> r_/l_ankle``.  The program computes but never draws ``XHIPL`` and
``XSHOL`` (they lie behind the near-side hip and shoulder), and draws ``XHIPR`` only when
the right arm is not in front of it; :func:`cutting_visibility` is therefore always False
for ``l_hip`` and ``l_shoulder``.  Their positions are still returned (they are the mirror
points of the hip and shoulder ellipses about the body centre).

Repairs (``literal=False``, the default)
----------------------------------------
The program as printed is defective; ``literal=True`` reproduces it (after the purely
typographic fixes of item 9, without which it does not compile).  Evidence for each item is
in ``docs/cutting.md`` and in ``tests/model/test_cutting.py``.

1. ``tiltNhip``: ``FEMFO = RAD * 0.4 * STEP`` tilts both femur pendulums forward by
   0.4 degrees per pixel of stride -- 44.2 degrees at step .4, torso 85.  Repair:
   ``FEMFO = 0``.  Literally, both thighs swing about a mean 44 degrees forward, the stance
   leg is 44 degrees forward of vertical at mid-stance (ankle 91 px ahead of the hip that
   it carries), and through ``COSFF`` the hips are 145-151 px apart vertically.  The rest of
   the program is derived for an *untilted* pendulum: ``SWF = asin(HSTEP / LEG)`` puts the
   foot exactly ``HSTEP`` ahead of / behind the hip at double support, and ``BOUNCE =
   (LEG (1 - cos SWF) - HEY) / 2`` is the rise of such a leg from double to single support.
   The intended magnitude cannot be recovered (reading STEP as the input fraction gives
   0.16 degrees, as a percentage 16 degrees); any non-zero value breaks Table 1 at the hips.
2. ``tiltNhip``: ``COSFF = LEG (cos(SWF - FEMFO) - cos(SWF + FEMFO))`` ("y correction for
   hip", 72.4 px literally) is applied with opposite signs to the two hips, so they are
   ``2 COSFF`` apart at double support -- twice what would level two straight legs -- and
   the right hip's path is no longer the Table 1 ellipse (y = x/4).  Repair: ``COSFF = 0``,
   which follows from item 1 (``COSFF = 2 LEG sin SWF sin FEMFO``).
3. Wrists: ``XWRI = XELB -/+ ULNA sin(SWH COSA + A)`` but ``YWRI = YELB - ULNA cos(SWH
   (COS2A + 1)/2 -/+ A)``: x and y use different forearm angles, so the forearm length
   varies between -3.6 % and +4.8 %.  The two angles agree (in magnitude) at COSA = -1, 0,
   1, i.e. at the key frames, which shows one angle was meant.  Repair: y uses the x angle.
4. ``FALFO`` (forward fall): ``STEP * .02`` is added once per *drawn frame* within
   ``DELAY`` degrees of each double support, so the advance depends on the 9-degree frame
   increment, and on that grid the first half-cycle counts 10 frames (0 and 180 are both
   on it) and the second 8: the right step is 1.20 STEP, the left 1.16 STEP.  Repair: the
   same rate, ``STEP * .02`` per 9 degrees, integrated over continuous phase: every
   half-step advances ``STEP (1 + 2 DELAY * .02 / 9)`` (1.178 STEP at TIME 300).
5. ``XINIT += (int)(STEP + FALFO)``: integer truncation drops up to 1 px per half-step
   and makes x jump between half-cycles.  Repair: no truncation; x is continuous in phase.
6. ``RAD 0.017453`` (truncated): the sine table is not periodic (``sin(360 RAD) = -1.1e-4``).
   Repair: exact ``pi / 180``.
7. ``SI[]`` / ``SIA[]`` tables at integer degrees become closed forms of a continuous phase:
   ``SI -> sin``; the ankle table (``ankl_tbl``, ``ankl_sym``, ``ankl_end``) is the raised
   cosine ``(1 + cos(180 d / (90 + DELAY)))/2`` of the circular distance ``d`` (degrees)
   from 270, zero beyond ``90 + DELAY`` -- what the loops compute at integer ``d``, less the
   integer division in ``2*pause*Z/(90+pause)`` (under 1 degree in the cosine argument).
8. ``calc_lean(int time, ..., int *xpos, int *ypos, ...)`` is called with ``&XINIT``,
   ``&YINIT`` (floats): the ints 130 and 550 land in float storage as denormals (1.8e-43,
   7.7e-43), i.e. the program ran with XINIT = YINIT = 0.  That is also the placement that
   fits its window (``YTRANS = 200`` puts the hips at y = 200 and the figure between y of
   about 70 and 340 in the 486 px window; three cycles at step .4, about 780 px, carry
   it across the 720 px width), whereas 130/550 would draw the whole figure above the
   window.  Repair: float pointers;
   the origin is a keyword (``xinit``, ``yinit``, default 0 as run).
9. Transcription (typographic, fixed in both modes): ``armsNlegs(float *uleg, float *leg,
   float *leg, ...)`` -- the second is ``*lleg`` (the body assigns ``*lleg``); ``:`` for
   ``;`` (``FALFO:``, ``SINA1:``, ``HX = SWH * COSA:``, ``YELBL = YSHOL - HY:``);
   ``hip-sy`` split across lines; ``\\le``, ``\\ge``, ``\\mid`` for ``<=``, ``>=``, ``||``;
   missing braces (``XINIT += ...; FALFO = 0;`` both belong to ``if ((i - 180) == 0)``,
   otherwise FALFO could never accumulate); ``tiltNhip`` missing from the prototypes;
   ``ankl_tbl`` writes ``SIA[540]``, one past the end of ``float SIA[540]``.

10. ``XHEAD = X + 1.6 * XLEAN + TORSO/15``: with ``#define TORSO 85`` this is C integer
    division, 5 px; the repaired model uses the evident 85/15 = 5.667 px (head 0.667 px
    further forward), literal mode the printed 5.

The literal mode is checked against the printed program itself, compiled from
``tests/model/data/appendix_a.c``; its integer tables live in
:mod:`gaitfit.model.cutting_program`.

Not changed: ``DELAY = 10000 / (TIME - 50)`` stays an integer division; the body lean
(``calc_lean``), the bounce, the hip/shoulder ellipses, the limb pendulums ``SWF``,
``SWH``, ``SWU``, ``SWT``, the ``COSI`` inverse-pendulum advance and the occlusion schedule
are as printed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..core.trajectory import JOINTS, Trajectory
from ..errors import GaitfitError
from .cutting_program import RAD_PRINTED, literal_body_x, printed_ankle_table

__all__ = [
    "CuttingConstants",
    "FRAME_STEP_DEG",
    "TABLE1_SETTINGS",
    "TIME_DEFAULT",
    "TORSO_DEFAULT",
    "YTRANS",
    "cutting_constants",
    "cutting_positions",
    "cutting_trajectory",
    "cutting_visibility",
]

#: ``#define TORSO 85``: torso length in screen pixels.
TORSO_DEFAULT: float = 85.0
#: ``int TIME = 300``: "time; modal is 300, minimum is 150" (sets DELAY and the lean).
TIME_DEFAULT: int = 300
#: ``#define YTRANS 200``: added to every y when drawing.
YTRANS: float = 200.0
#: The program's phase increment: ``for (i = 0; i < 360; i += 9)`` (40 frames per cycle).
FRAME_STEP_DEG: int = 9
#: Table 1's average walkers as (hip swing, shoulder swing): x-excursions of 1 % / 4 % of
#: the step (male) and 4 % / 1 % (female), since ``HEX = hip_swing * 3 % STEP`` and
#: ``SEX = shoulder_swing * HEX``.
TABLE1_SETTINGS: dict[str, dict[str, float]] = {
    "male": {"hip_swing": 1.0 / 3.0, "shoulder_swing": 4.0},
    "female": {"hip_swing": 4.0 / 3.0, "shoulder_swing": 0.25},
}

_RAD = math.pi / 180.0
_TIME_MIN = 150


class CuttingConstants(NamedTuple):
    """The program's derived constants (pixels, radians), named as in Appendix A.

    Attributes:
        STEP: stride in px (``hipsNshldrs``: ``step * TORSO * 3.25``).
        HEX, HEY: hip ellipse x and y semi-axes (px).
        SEX, SEY: shoulder ellipse x and y semi-axes (px).
        FEMUR, TIBIA, LEG, HUMOR, ULNA: segment lengths (``armsNlegs``).
        HSTEP, BOUNCE: half step without torso torque, body bounce (``hstepNbounce``).
        SWF, SWH, SWU, SWT: femur, humerus, ulna and tibia swings (``swings``), radians.
        FEMFO, COSFF: femur tilt (rad) and hip y correction (px) (``tiltNhip``).
        DELAY: degrees around each double support of tibia swing and forward fall.
        XLEAN, YLEAN: torso vector from mid-hip to mid-shoulder (``calc_lean``), px.
        TORSO: torso length, px.
    """

    STEP: jax.Array
    HEX: jax.Array
    HEY: jax.Array
    SEX: jax.Array
    SEY: jax.Array
    FEMUR: jax.Array
    TIBIA: jax.Array
    LEG: jax.Array
    HUMOR: jax.Array
    ULNA: jax.Array
    HSTEP: jax.Array
    BOUNCE: jax.Array
    SWF: jax.Array
    SWH: jax.Array
    SWU: jax.Array
    SWT: jax.Array
    FEMFO: jax.Array
    COSFF: jax.Array
    DELAY: int
    XLEAN: jax.Array
    YLEAN: jax.Array
    TORSO: jax.Array


# --------------------------------------------------------------------------- validation


def _concrete(x):
    """``float(x)`` for a concrete scalar, ``None`` for a JAX tracer (checked at trace)."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise GaitfitError(f"expected a number, got {x!r}; pass a float") from None
    if arr.ndim != 0:
        raise GaitfitError(f"expected a scalar, got an array of shape {arr.shape}")
    return float(arr)


def _check_time(time) -> int:
    """Validate TIME: an integer >= 150 (the program's stated minimum)."""
    if isinstance(time, bool) or not isinstance(time, (int, np.integer, float)):
        raise GaitfitError(f"time must be an integer (the program's TIME), got {time!r}")
    if not (math.isfinite(time) and float(time) == int(time)):
        raise GaitfitError(f"time must be a finite integer, got {time!r}; e.g. time=300")
    if int(time) < _TIME_MIN:
        raise GaitfitError(
            f"time must be >= {_TIME_MIN} (Appendix A: 'modal is 300, minimum is 150'), "
            f"got {time}; use time=300 for a normal walk"
        )
    return int(time)


def _check_params(hip_swing, shoulder_swing, step, torso, xinit, yinit) -> None:
    """Raise :class:`GaitfitError` for parameters outside the model's domain."""
    vals = {
        "hip_swing": _concrete(hip_swing),
        "shoulder_swing": _concrete(shoulder_swing),
        "step": _concrete(step),
        "torso": _concrete(torso),
        "xinit": _concrete(xinit),
        "yinit": _concrete(yinit),
    }
    for name, v in vals.items():
        if v is not None and not math.isfinite(v):
            raise GaitfitError(f"{name} must be finite, got {v}; pass a finite number")
    hip, shoulder, stp, tor = (vals[k] for k in ("hip_swing", "shoulder_swing", "step", "torso"))
    if hip is not None and hip < 0:
        raise GaitfitError(
            f"hip_swing must be >= 0 (an excursion size), got {hip}; males are "
            "typically < 1, females > 1 (Table 1 female: 4/3)"
        )
    if shoulder is not None and shoulder < 0:
        raise GaitfitError(
            f"shoulder_swing must be >= 0 (an excursion size), got {shoulder}; males are "
            "typically > 3, females < 1 (Table 1 male: 4)"
        )
    if stp is not None and stp <= 0:
        raise GaitfitError(
            f"step must be > 0 (a fraction of the figure's height), got {stp}; it is typically 0.4"
        )
    if tor is not None and tor <= 0:
        raise GaitfitError(f"torso must be > 0 pixels, got {tor}; the program uses 85")
    if hip is not None and hip >= 1.0 / 0.06:
        raise GaitfitError(
            f"hip_swing {hip} leaves no half step (HSTEP = STEP/2 - HEX <= 0); "
            "use hip_swing < 16.7 (typical values are 0.3 to 1.5)"
        )
    if hip is not None and stp is not None:
        # HSTEP < LEG  <=>  step * 3.25 * (1/2 - .03 hip) < 1.84 (TORSO cancels).
        if stp * 3.25 * (0.5 - 0.03 * hip) >= 2 * 0.77 + 0.3:
            raise GaitfitError(
                f"step {stp} is longer than the leg can reach (HSTEP >= LEG); use a "
                "smaller step (typically 0.4 of the height, at most about 1.1)"
            )
    if hip is not None and shoulder is not None and 4 * 0.03 * hip * shoulder > 1:
        raise GaitfitError(
            f"hip_swing * shoulder_swing = {hip * shoulder:.3g} exceeds 8.33, which makes "
            "the arm swing SWH = .24 (STEP - 4 SEX) negative (arms in phase with the "
            "legs); reduce the shoulder or hip swing"
        )


# --------------------------------------------------------------------------- constants


def _constants(hip_swing, shoulder_swing, step, torso, time: int, literal: bool):
    """All derived constants of ``main`` before the drawing loop (jnp, differentiable)."""
    rad = RAD_PRINTED if literal else _RAD
    # hipsNshldrs
    stride = step * torso * 3.25
    hex_ = hip_swing * 0.03 * stride
    hey = hex_ / 4
    sex = shoulder_swing * hex_
    sey = sex / 5
    # armsNlegs
    femur = 0.77 * torso
    tibia = 0.77 * torso
    leg = femur + tibia + 0.3 * torso
    humor = 0.59 * torso
    ulna = 0.56 * torso
    # hstepNbounce
    hstep = stride / 2 - hex_
    bounce = (leg - jnp.sqrt(leg * leg - hstep * hstep) - hey) / 2
    # swings
    swf = jnp.arctan(hstep / jnp.sqrt(leg * leg - hstep * hstep))
    swt = 25 * rad + swf + 5 * hex_ * rad
    swh = 0.24 * (stride - 4 * sex) * rad
    swu = 1.65 * swh
    # tiltNhip (repairs 1 and 2)
    if literal:
        femfo = rad * 0.4 * stride
        cosff = leg * (jnp.cos(swf - femfo) - jnp.cos(swf + femfo))
    else:
        femfo = jnp.zeros_like(swf)
        cosff = jnp.zeros_like(swf)
    # DELAY = 10000/(TIME - 50): integer division in C
    delay = 10000 // (time - 50)
    # calc_lean
    lean = rad * 300 / (time - 140)
    xlean = torso * jnp.sin(lean)
    ylean = torso * jnp.cos(lean)
    return CuttingConstants(
        STEP=stride,
        HEX=hex_,
        HEY=hey,
        SEX=sex,
        SEY=sey,
        FEMUR=femur,
        TIBIA=tibia,
        LEG=leg,
        HUMOR=humor,
        ULNA=ulna,
        HSTEP=hstep,
        BOUNCE=bounce,
        SWF=swf,
        SWH=swh,
        SWU=swu,
        SWT=swt,
        FEMFO=femfo,
        COSFF=cosff,
        DELAY=delay,
        XLEAN=xlean,
        YLEAN=ylean,
        TORSO=torso,
    )


def cutting_constants(
    hip_swing,
    shoulder_swing,
    step=0.4,
    *,
    torso=TORSO_DEFAULT,
    time: int = TIME_DEFAULT,
    literal: bool = False,
) -> CuttingConstants:
    """The derived constants of Appendix A's ``main`` (``hipsNshldrs`` .. ``calc_lean``).

    Args:
        hip_swing: hip swing excursion (males typically < 1, females > 1).
        shoulder_swing: shoulder swing excursion (males typically > 3, females < 1).
        step: step size as a fraction of the figure's height (typically 0.4).
        torso: torso length in px (``TORSO``, 85).
        time: ``TIME`` (integer >= 150, modal 300).
        literal: the printed ``tiltNhip`` and ``RAD`` (see the module docstring).

    Returns:
        :class:`CuttingConstants` (lengths in px, angles in radians).
    """
    time = _check_time(time)
    _check_params(hip_swing, shoulder_swing, step, torso, 0.0, 0.0)
    return _constants(
        *(jnp.asarray(v, dtype=float) for v in (hip_swing, shoulder_swing, step, torso)),
        time,
        bool(literal),
    )


# --------------------------------------------------------------------------- tables


def _ankle_bump(theta_deg, delay: int):
    """Continuous ``SIA``: raised cosine about 270 deg of half-width ``90 + DELAY`` (repair 7)."""
    d = jnp.abs(jnp.mod(theta_deg - 270.0 + 180.0, 360.0) - 180.0)
    w = 90.0 + delay
    return jnp.where(d < w, (1.0 + jnp.cos(jnp.pi * jnp.minimum(d, w) / w)) / 2.0, 0.0)


def _window_measure(u, delay: int):
    """Degrees of ``[0, u]`` inside the FALFO windows (both ``if``s; repair 4)."""
    d = float(delay)
    return (
        jnp.clip(u, 0.0, d)
        + jnp.clip(u - (360.0 - d), 0.0, d)
        + jnp.clip(u - (180.0 - d), 0.0, 2.0 * d)
    )


# --------------------------------------------------------------------------- the model


def _body_x(theta, c: CuttingConstants, xinit, literal: bool):
    """Mid-hip x: ``X = XINIT - COSI * STEP/2 + FALFO`` with XINIT advancing per half step."""
    stride = c.STEP
    n_cycle = jnp.floor(theta / 360.0)
    u = theta - 360.0 * n_cycle
    if not literal:
        half = jnp.floor(theta / 180.0)
        v = theta - 180.0 * half
        cosi = jnp.cos(v * _RAD)
        rate = 0.02 * stride / FRAME_STEP_DEG  # STEP*.02 per 9 degrees
        fall = rate * (n_cycle * 4.0 * c.DELAY + _window_measure(u, c.DELAY))
        return xinit + half * stride - cosi * stride / 2 + fall
    return literal_body_x(theta, stride, c.DELAY, xinit)


def _positions(phase, hip_swing, shoulder_swing, step, torso, xinit, yinit, time, literal):
    """Body of :func:`cutting_positions` (the drawing loop of ``main``), jit-compiled."""
    c = _constants(hip_swing, shoulder_swing, step, torso, time, literal)
    theta = jnp.asarray(phase, dtype=float)
    if literal:
        # The program indexes its tables with i in 0..359 (per cycle) and integer degrees.
        u = jnp.mod(theta, 360.0)
        r = RAD_PRINTED
        sina = jnp.sin(u * r)  # SI[i]
        cosa = jnp.sin((u + 90.0) * r)  # SI[i + 90]
        cos2a = jnp.sin((2.0 * u + 90.0) * r)  # SI[i * 2 + 90]
        table = jnp.asarray(printed_ankle_table(c.DELAY))
        idx = jnp.floor(u).astype(jnp.int32)
        sina1 = table[idx]  # SIA[i]
        sina2 = table[idx + 180]  # SIA[i + 180]
    else:
        sina = jnp.sin(theta * _RAD)
        cosa = jnp.cos(theta * _RAD)
        cos2a = jnp.cos(2.0 * theta * _RAD)
        sina1 = _ankle_bump(theta, c.DELAY)
        sina2 = _ankle_bump(theta + 180.0, c.DELAY)

    # X = XINIT - COSI * STEP/2 + FALFO;  Y = YINIT - BOUNCE * COS2A
    x = _body_x(theta, c, xinit, literal)
    y = yinit - c.BOUNCE * cos2a

    # Locate Head
    # TORSO/15 is an integer division in C (#define TORSO 85): 5, not 5.667
    xhead = x + 1.6 * c.XLEAN + (jnp.floor(c.TORSO / 15) if literal else c.TORSO / 15)
    yhead = y + 1.6 * c.YLEAN
    # Locate Hips
    hx = c.HEX * cosa
    hy = c.HEY * sina - c.COSFF * cosa
    xhipr, yhipr = x + hx, y + hy
    xhipl, yhipl = x - hx, y - hy
    # Locate Knees
    a = c.SWF * cosa + c.FEMFO
    z = c.SWF * cosa - c.FEMFO
    xkner = xhipr + c.FEMUR * jnp.sin(a)
    ykner = yhipr - c.FEMUR * jnp.cos(a)
    xknel = xhipl - c.FEMUR * jnp.sin(z)
    yknel = yhipl - c.FEMUR * jnp.cos(z)
    # Locate Shoulders
    hx = c.SEX * cosa
    hy = c.SEY * sina
    xshor, yshor = x + c.XLEAN - hx, y + c.YLEAN - hy
    xshol, yshol = x + c.XLEAN + hx, y + c.YLEAN + hy
    # Locate Elbows
    hx = c.HUMOR * jnp.sin(c.SWH * cosa)
    hy = c.HUMOR * jnp.cos(c.SWH * cosa)
    xelbr, yelbr = xshor - hx, yshor - hy
    xelbl, yelbl = xshol + hx, yshol - hy
    # Locate Ankles
    a = c.SWF * cosa + c.FEMFO - c.SWT * sina1
    z = -c.SWF * cosa + c.FEMFO - c.SWT * sina2
    xankr = xkner + c.TIBIA * jnp.sin(a)
    yankr = ykner - c.TIBIA * jnp.cos(a)
    xankl = xknel + c.TIBIA * jnp.sin(z)
    yankl = yknel - c.TIBIA * jnp.cos(z)
    # Locate Wrists (repair 3: y uses the same forearm angle as x)
    hx = c.SWH * cosa
    a = c.SWU * (cosa - 1) / 2
    z = c.SWU * (cosa + 1) / 2
    if literal:
        hy = c.SWH * (cos2a + 1) / 2
        ang_yr, ang_yl = hy - a, hy + z
    else:
        ang_yr, ang_yl = hx + a, hx + z
    xwrir = xelbr - c.ULNA * jnp.sin(hx + a)
    ywrir = yelbr - c.ULNA * jnp.cos(ang_yr)
    xwril = xelbl + c.ULNA * jnp.sin(hx + z)
    ywril = yelbl - c.ULNA * jnp.cos(ang_yl)

    pts = {
        "head": (xhead, yhead),
        "r_shoulder": (xshor, yshor),
        "l_shoulder": (xshol, yshol),
        "r_elbow": (xelbr, yelbr),
        "l_elbow": (xelbl, yelbl),
        "r_wrist": (xwrir, ywrir),
        "l_wrist": (xwril, ywril),
        "r_hip": (xhipr, yhipr),
        "l_hip": (xhipl, yhipl),
        "r_knee": (xkner, ykner),
        "l_knee": (xknel, yknel),
        "r_ankle": (xankr, yankr),
        "l_ankle": (xankl, yankl),
    }
    return jnp.stack(
        [jnp.stack([px, py + YTRANS], axis=-1) for px, py in (pts[j] for j in JOINTS)],
        axis=-2,
    )


_positions_jit = eqx.filter_jit(_positions)
_MIN_BUCKET = 128


def cutting_positions(
    phase_deg,
    hip_swing,
    shoulder_swing,
    step=0.4,
    *,
    torso=TORSO_DEFAULT,
    time: int = TIME_DEFAULT,
    literal: bool = False,
    xinit=0.0,
    yinit=0.0,
) -> jax.Array:
    """2D positions of the 13 canonical joints at any phase (Appendix A, ``main``'s loop).

    Pure and differentiable (``jax.grad``/``jacfwd``) in ``phase_deg``, ``hip_swing``,
    ``shoulder_swing``, ``step``, ``torso``, ``xinit`` and ``yinit`` (``literal=False``).

    Args:
        phase_deg: phase in degrees, any shape; 0..360 is one walk cycle (the program's
            ``i``); phase 360 k + p is phase p moved forward by k cycles' travel.
        hip_swing: hip swing excursion (``hipsNshldrs``; males < 1, females > 1).
        shoulder_swing: shoulder swing excursion (males > 3, females < 1).
        step: step size as a fraction of the figure's height (typically 0.4).
        torso: ``TORSO`` in px (85).
        time: ``TIME`` (integer >= 150; 300 modal): sets ``DELAY`` and the lean.
        literal: reproduce the printed program's defects (module docstring, repairs 1-10);
            phase-dependent quantities then follow its 9-degree frames and integer tables.
        xinit, yinit: ``XINIT``, ``YINIT``: mid-hip screen origin (repair 8; 0 as run).

    Returns:
        ``phase_deg.shape + (13, 2)`` screen pixels, y up, ``YTRANS`` included, joints in
        :data:`gaitfit.trajectory.JOINTS` order.

    Raises:
        GaitfitError: a parameter outside the model's domain (the message says the range).
    """
    time = _check_time(time)
    _check_params(hip_swing, shoulder_swing, step, torso, xinit, yinit)
    phase = jnp.asarray(phase_deg, dtype=float)
    if not isinstance(phase, jax.core.Tracer) and not bool(jnp.all(jnp.isfinite(phase))):
        raise GaitfitError("phase_deg must be finite degrees; drop NaN/inf phases")
    args = [jnp.asarray(v, dtype=float) for v in (hip_swing, shoulder_swing, step, torso)]
    # Pad the flattened phases to a power-of-two bucket: one compilation serves many lengths.
    flat = phase.reshape(-1)
    n = flat.shape[0]
    bucket = max(_MIN_BUCKET, 1 << max(n - 1, 0).bit_length())
    flat = jnp.pad(flat, (0, bucket - n))
    out = _positions_jit(
        flat, *args, jnp.asarray(xinit, float), jnp.asarray(yinit, float), time, bool(literal)
    )
    return out[:n].reshape(phase.shape + out.shape[1:])


def cutting_visibility(phase_deg) -> np.ndarray:
    """Which joints the program draws (``pnt2``) at a phase: its occlusion schedule.

    Head, right shoulder, elbow, wrist, knee and ankle are drawn in every frame; the left
    ankle, left knee, right hip, left wrist and left elbow only when the printed ``if`` on
    ``i`` (the phase modulo 360, in degrees) holds; the left hip and left shoulder are
    never drawn (always False).  The conditions are applied to any real phase.

    Args:
        phase_deg: phase in degrees, any shape.

    Returns:
        bool array ``phase_deg.shape + (13,)`` in :data:`~gaitfit.trajectory.JOINTS` order.
    """
    phase = np.asarray(phase_deg, dtype=float)
    if not np.all(np.isfinite(phase)):
        raise GaitfitError("phase_deg must be finite degrees; drop NaN/inf phases")
    i = np.mod(phase, 360.0)
    always = np.ones_like(i, dtype=bool)
    never = np.zeros_like(i, dtype=bool)
    vis = {
        "head": always,
        "r_shoulder": always,
        "r_elbow": always,
        "r_wrist": always,
        "r_knee": always,
        "r_ankle": always,
        "l_shoulder": never,
        "l_hip": never,
        "l_ankle": (i <= 110) | (i >= 130),
        "l_knee": ((i <= 67) | (i >= 113)) & ((i <= 247) | (i >= 293)),
        "r_hip": ((i <= 48) | (i >= 95)) & ((i <= 265) | (i >= 312)),
        "l_wrist": ((i <= 88) | (i >= 140)) & ((i <= 220) | (i >= 272)),
        "l_elbow": ((i <= 30) | (i >= 155)) & ((i <= 215) | (i >= 330)),
    }
    return np.stack([vis[j] for j in JOINTS], axis=-1)


def cutting_trajectory(
    hip_swing,
    shoulder_swing,
    step=0.4,
    *,
    cycles: float = 1,
    phase_step_deg: float = FRAME_STEP_DEG,
    start_deg: float = 0.0,
    fps: float = 30.0,
    torso=TORSO_DEFAULT,
    time: int = TIME_DEFAULT,
    literal: bool = False,
    occlude: bool = False,
    xinit=0.0,
    yinit=0.0,
) -> Trajectory:
    """Cutting's walker as a :class:`~gaitfit.trajectory.Trajectory` (screen px, y up).

    Frames at ``start_deg + k * phase_step_deg`` for ``k < cycles * 360 / phase_step_deg``
    (the program's 9-degree increments, 40 frames per cycle, by default).  The program's
    frame rate was set by a busy-wait loop, so ``fps`` is nominal (30 Hz: a 1.33 s cycle).

    Args:
        hip_swing, shoulder_swing, step, torso, time, literal, xinit, yinit: as in
            :func:`cutting_positions`.
        cycles: number of walk cycles (frames rounded to whole increments).
        phase_step_deg: phase increment per frame, degrees (> 0).
        start_deg: phase of the first frame.
        fps: frame rate written into the trajectory.
        occlude: set joints the program does not draw (:func:`cutting_visibility`) to NaN.

    Returns:
        ``Trajectory`` with ``coords="world"``, ``units="px"``, x to the right (walking
        direction), y up, joints in canonical order.
    """
    for name, v in (("cycles", cycles), ("phase_step_deg", phase_step_deg), ("fps", fps)):
        fv = _concrete(v)
        if not (math.isfinite(fv) and fv > 0):
            raise GaitfitError(f"{name} must be a positive finite number, got {v!r}")
    if not math.isfinite(_concrete(start_deg)):
        raise GaitfitError(f"start_deg must be finite, got {start_deg!r}")
    n = int(round(float(cycles) * 360.0 / float(phase_step_deg)))
    if n < 1:
        raise GaitfitError(
            f"cycles={cycles} at {phase_step_deg} deg per frame gives no frames; "
            "increase cycles or decrease phase_step_deg"
        )
    phases = float(start_deg) + np.arange(n) * float(phase_step_deg)
    pos = np.asarray(
        cutting_positions(
            phases,
            hip_swing,
            shoulder_swing,
            step,
            torso=torso,
            time=time,
            literal=literal,
            xinit=xinit,
            yinit=yinit,
        ),
        dtype=float,
    )
    if occlude:
        pos = np.where(cutting_visibility(phases)[..., None], pos, np.nan)
    return Trajectory.from_array(pos, fps=float(fps), units="px", coords="world")
