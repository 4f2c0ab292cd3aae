"""`WalkerParams`: every number that defines a walker of the thesis's 3D motion model.

Units: lengths in *torso units* (the shoulder-midpoint to hip-midpoint distance = 1, the
thesis's "basic unit of measure", Methods / Building the Basic Model), scaled to output
units by ``torso_length``; angles in degrees; time in seconds; ``phase`` in cycles.

Rotation amplitudes ``shoulder_rotation_deg`` / ``hip_rotation_deg`` are ``(x, y, z)``
in the thesis's axes (Table 2): x = the forward axis (roll: one side up, the other down),
y = the vertical axis (yaw: one side forward, the other back), z = the lateral axis
(pitch: lean/tilt).  Their time courses and signs are defined in :mod:`gaitfit.model`.

``limb_deg`` holds the limb motion as Fourier coefficients (degrees) of the Table 3
rotations, shape ``(8, 2, 2K+1)``: segments ``LIMB_SEGMENTS``, axes (x, z) of Table 3 with
Table 3's signs, coefficients ``[a0, a1, b1, ..., aK, bK]`` of
``angle(phi) = a0 + sum_k a_k cos(2 pi k phi) + b_k sin(2 pi k phi)``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..errors import GaitfitError

__all__ = [
    "WalkerParams",
    "LIMB_SEGMENTS",
    "TABLE2",
    "TABLE3",
    "TABLE3_PRINTED",
    "TABLE3_REPAIRS",
    "TABLE3_FRAMES",
    "FRAMES_PER_CYCLE",
    "table3_limb_coeffs",
    "DEFAULT_SEGMENT_LENGTHS",
    "DEFAULT_HEAD_OFFSET",
    "default_bounce",
]

#: Limb segments in ``limb_deg`` order (Table 3 rows, parents in brackets):
#: humerus [shoulder circle], ulna [humerus], femur [hip circle], tibia [femur].
LIMB_SEGMENTS: tuple[str, ...] = (
    "r_humerus",
    "r_ulna",
    "l_humerus",
    "l_ulna",
    "r_femur",
    "r_tibia",
    "l_femur",
    "l_tibia",
)

#: Table 2, degrees: {sex: {"shoulder": (x, y, z), "hip": (x, y, z)}} for a 10-unit torso.
TABLE2 = {
    "male": {"shoulder": (1.36, 6.44, 2.00), "hip": (0.43, 1.69, 4.00)},
    "female": {"shoulder": (0.34, 1.69, 2.00), "hip": (1.69, 6.44, 4.00)},
}

#: Table 3 key frames (1-based frame numbers of the 36-frame sequence; 36 == 1).
TABLE3_FRAMES = (1, 9, 18, 27, 36)

#: Table 3 as printed, degrees, per segment: (x at frames 1, 9, 18, 27), (z at frames 1, 9,
#: 18, 27).  The y rotations of Table 3 are all 0.0.  Frame 36 repeats frame 1 in the table.
TABLE3_PRINTED = {
    "r_humerus": ((-10.0, -5.0, -10.0, -2.5), (15.0, 5.0, -15.0, 0.0)),
    "r_ulna": ((10.0, 2.5, 7.5, -2.5), (-12.5, -5.0, -20.0, -12.5)),
    "l_humerus": ((10.0, 2.5, 10.0, 5.0), (-15.0, 0.0, -2.5, 5.0)),
    "l_ulna": ((-7.5, 2.5, -10.0, -2.5), (-20.0, -12.5, -2.5, -5.0)),
    "r_femur": ((5.0, 8.5, 5.0, 2.0), (-35.0, -10.0, 10.0, 5.0)),
    "r_tibia": ((10.0, 10.0, 10.0, 10.0), (11.5, 7.5, 13.5, 35.0)),
    "l_femur": ((-5.0, -2.0, -5.0, -8.5), (10.0, -5.0, -35.0, -10.0)),
    "l_tibia": ((-10.0, -10.0, -10.0, -10.0), (13.5, 35.0, 11.5, 7.5)),
}

#: The three printed left-side entries that break the half-cycle symmetry of the walk
#: (left at frame k = right at frame k + half a cycle: 1 <-> 18, 9 <-> 27; x changes sign,
#: z does not), which the other 29 left entries obey exactly: (segment, axis, key index)
#: -> (printed, repaired).  Printed, the left arm never swings back (z at most 5 deg while
#: the right reaches 15) and the left thigh swings back at frame 9 while the right is
#: forward at 27.  See docs/conventions.md ("Table 3 symmetry").
TABLE3_REPAIRS = {
    ("l_humerus", "z", 2): (-2.5, 15.0),
    ("l_ulna", "z", 2): (-2.5, -12.5),
    ("l_femur", "z", 1): (-5.0, 5.0),
}


def _repaired_table3() -> dict:
    out = {k: [list(v[0]), list(v[1])] for k, v in TABLE3_PRINTED.items()}
    for (seg, axis, i), (printed, fixed) in TABLE3_REPAIRS.items():
        row = out[seg]["xz".index(axis)]
        assert row[i] == printed
        row[i] = fixed
    return {k: (tuple(v[0]), tuple(v[1])) for k, v in out.items()}


#: Table 3 as the model uses it: :data:`TABLE3_PRINTED` with :data:`TABLE3_REPAIRS`.
TABLE3 = _repaired_table3()

#: femur, tibia, humerus, ulna (torso units; Methods, Building the Basic Model).
DEFAULT_SEGMENT_LENGTHS = (0.77, 0.77, 0.59, 0.56)
#: head above and forward of the shoulder midpoint (torso units).
DEFAULT_HEAD_OFFSET = (0.6, 0.06)
#: frames per cycle: frame 36 equals frame 1, so a cycle is 35 frames (1.1667 s at 30 fps;
#: the thesis's "1.2 seconds" is 36 / 30, counting frame 36 too -- docs/conventions.md).
FRAMES_PER_CYCLE = 35
DEFAULT_PERIOD_S = FRAMES_PER_CYCLE / 30.0
DEFAULT_STEP = 1.2  # torso units: "The step size used is 120% of torso length."
N_HARMONICS = 3


def _key_phases() -> np.ndarray:
    """Cycle phase of Table 3 key frames 1, 9, 18, 27: (frame - 1) / 35."""
    return (np.array(TABLE3_FRAMES[:4], dtype=float) - 1.0) / FRAMES_PER_CYCLE


def _trig_design(phi: np.ndarray, k_max: int) -> np.ndarray:
    cols = [np.ones_like(phi)]
    for k in range(1, k_max + 1):
        cols += [np.cos(2 * np.pi * k * phi), np.sin(2 * np.pi * k * phi)]
    return np.stack(cols, axis=-1)


def _smooth_periodic_interpolant(values, phases, k_max: int = N_HARMONICS) -> np.ndarray:
    """Trigonometric polynomial through the key values with the least roughness.

    Minimises ``sum_k k^4 (a_k^2 + b_k^2)`` (the integrated squared second derivative)
    subject to passing exactly through the keys: the periodic analogue of a natural
    spline.  This is our reading of "interpolated smoothly" (the thesis's SoftImage
    spline interpolation is not specified).
    """
    # The constant term is free.  Solved as the minimum-norm solution of the keys with the
    # mean removed, in the scaled harmonics d = k^2 (a_k, b_k) (SVD, numpy's lstsq): the
    # earlier ``W^-1 B^T (B W^-1 B^T)^-1 y`` with a 1e-9 weight on the constant had a
    # condition number of 1.6e10, so the coefficients moved by ~1e-8 between OpenBLAS
    # builds and CPUs (the bundled walkers then differed from a regeneration by 1e-4 mm)
    B = _trig_design(np.asarray(phases, float), k_max)
    y = np.asarray(values, float)
    scale = np.array([1.0 / float(k) ** 2 for k in range(1, k_max + 1) for _ in range(2)])
    A = B[:, 1:] * scale
    Ac, yc = A - A.mean(axis=0), y - y.mean()
    d = np.linalg.lstsq(Ac, yc, rcond=None)[0]
    c1 = scale * d
    return np.concatenate([[float(np.mean(y - B[:, 1:] @ c1))], c1])


def table3_limb_coeffs(k_max: int = N_HARMONICS) -> np.ndarray:
    """Table 3 as ``limb_deg`` coefficients, shape ``(8, 2, 2*k_max+1)`` (degrees)."""
    ph = _key_phases()
    out = np.zeros((len(LIMB_SEGMENTS), 2, 2 * k_max + 1))
    for i, seg in enumerate(LIMB_SEGMENTS):
        for a in range(2):
            out[i, a] = _smooth_periodic_interpolant(TABLE3[seg][a], ph, k_max)
    return out


def default_bounce(step: float = DEFAULT_STEP, leg: float = 1.54) -> float:
    """Vertical bounce amplitude (torso units) from step and leg length.

    After Cutting's ``hstepNbounce`` (Appendix A): the body drops by
    ``leg - sqrt(leg^2 - (step/2)^2)`` between single and double support; the bounce is
    half of that (the body is lowest at double support).
    """
    return 0.5 * (leg - float(np.sqrt(leg**2 - (step / 2.0) ** 2)))


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def _arr(x) -> jnp.ndarray:
    return jnp.asarray(x, dtype=float)


class WalkerParams(eqx.Module):
    """Parameters of the thesis's 3D walker (immutable PyTree; pass it whole to optimistix).

    Attributes:
        shoulder_width: shoulder circle diameter ``s`` (torso units).
        hip_width: hip circle diameter ``h`` (torso units).
        shoulder_rotation_deg: ``(x, y, z)`` shoulder rotation amplitudes (deg, Table 2).
        hip_rotation_deg: ``(x, y, z)`` hip rotation amplitudes (deg, Table 2).
        step: step length (torso units; 1.2 in the thesis).
        period_s: duration of one gait cycle (two steps), seconds.
        phase: gait phase at ``t = 0`` in cycles (0 = right-foot-forward double support).
        bounce: vertical bounce amplitude (torso units; body lowest at double support).
        limb_deg: ``(8, 2, 2K+1)`` Fourier coefficients of Table 3's x and z rotations.
        segment_lengths: femur, tibia, humerus, ulna (torso units).
        head_offset: head height above / forward of the shoulder midpoint (torso units).
        torso_length: output units per torso unit (1.0 -> output in torso units).
    """

    shoulder_width: Float[Array, ""] = eqx.field(converter=_arr, default=0.8)
    hip_width: Float[Array, ""] = eqx.field(converter=_arr, default=0.8)
    shoulder_rotation_deg: Float[Array, "3"] = eqx.field(
        converter=_arr, default=TABLE2["male"]["shoulder"]
    )
    hip_rotation_deg: Float[Array, "3"] = eqx.field(converter=_arr, default=TABLE2["male"]["hip"])
    step: Float[Array, ""] = eqx.field(converter=_arr, default=DEFAULT_STEP)
    period_s: Float[Array, ""] = eqx.field(converter=_arr, default=DEFAULT_PERIOD_S)
    phase: Float[Array, ""] = eqx.field(converter=_arr, default=0.0)
    bounce: Float[Array, ""] = eqx.field(converter=_arr, default=default_bounce())
    limb_deg: Float[Array, "8 2 coeffs"] = eqx.field(
        converter=_arr, default_factory=table3_limb_coeffs
    )
    segment_lengths: Float[Array, "4"] = eqx.field(converter=_arr, default=DEFAULT_SEGMENT_LENGTHS)
    head_offset: Float[Array, "2"] = eqx.field(converter=_arr, default=DEFAULT_HEAD_OFFSET)
    torso_length: Float[Array, ""] = eqx.field(converter=_arr, default=1.0)

    def __check_init__(self):
        shapes = {
            "shoulder_width": (),
            "hip_width": (),
            "shoulder_rotation_deg": (3,),
            "hip_rotation_deg": (3,),
            "step": (),
            "period_s": (),
            "phase": (),
            "bounce": (),
            "segment_lengths": (4,),
            "head_offset": (2,),
            "torso_length": (),
        }
        for name, shape in shapes.items():
            v = getattr(self, name)
            if v.shape != shape:
                raise GaitfitError(
                    f"WalkerParams.{name} must have shape {shape}, got {tuple(v.shape)}"
                )
        ld = self.limb_deg
        if ld.ndim != 3 or ld.shape[:2] != (8, 2) or ld.shape[2] % 2 != 1:
            raise GaitfitError(
                f"WalkerParams.limb_deg must have shape (8, 2, 2K+1), got {tuple(ld.shape)}"
            )
        leaves = [getattr(self, n) for n in (*shapes, "limb_deg")]
        if not all(_is_concrete(v) for v in leaves):
            return  # value checks only on concrete values (not inside jit/grad)
        # concrete values are checked with numpy (eager jnp ops each compile a kernel)
        for name in (*shapes, "limb_deg"):
            if not np.all(np.isfinite(np.asarray(getattr(self, name)))):
                raise GaitfitError(f"WalkerParams.{name} must be finite")
        for name in ("shoulder_width", "hip_width", "period_s", "torso_length"):
            if not float(getattr(self, name)) > 0:
                raise GaitfitError(
                    f"WalkerParams.{name} must be > 0, got {float(getattr(self, name))}"
                )
        if float(self.step) < 0 or float(self.bounce) < 0:
            raise GaitfitError("WalkerParams.step and bounce must be >= 0")
        if not np.all(np.asarray(self.segment_lengths) > 0):
            raise GaitfitError("WalkerParams.segment_lengths must all be > 0")
        if not np.all(np.asarray(self.shoulder_rotation_deg)[:2] >= 0) or not np.all(
            np.asarray(self.hip_rotation_deg)[:2] >= 0
        ):
            raise GaitfitError(
                "rotation amplitudes about x and y must be >= 0 (signs are set by the phase "
                "relations of the walk cycle)"
            )

    # ---- derived indices -------------------------------------------------------------
    @property
    def cm(self) -> Float[Array, ""]:
        """Center of moment, Formula (1): ``Cm = s / (s + h)`` (fraction of torso from the
        shoulders)."""
        return self.shoulder_width / (self.shoulder_width + self.hip_width)

    @property
    def torsion_ratio(self) -> Float[Array, ""]:
        """Revised torsion index (b): shoulder y-rotation / hip y-rotation (Summary)."""
        return self.shoulder_rotation_deg[1] / self.hip_rotation_deg[1]

    @property
    def shoulder_hip_ratio(self) -> Float[Array, ""]:
        """Static shoulder size to hip size ratio ``s / h`` (Table 4's first number)."""
        return self.shoulder_width / self.hip_width

    def replace(self, **changes) -> WalkerParams:
        """Copy with some fields changed (validated like a new instance)."""
        fields = {n: getattr(self, n) for n in self.__dataclass_fields__}
        fields.update(changes)
        return WalkerParams(**fields)

    def to_dict(self) -> dict:
        """Plain-Python dict of every field and derived index (for truth JSON)."""
        d = {n: np.asarray(getattr(self, n)).tolist() for n in self.__dataclass_fields__}
        d["cm"] = float(self.cm)
        d["torsion_ratio"] = float(self.torsion_ratio)
        d["shoulder_hip_ratio"] = float(self.shoulder_hip_ratio)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> WalkerParams:
        """Inverse of :meth:`to_dict` (derived keys ignored)."""
        return cls(**{k: v for k, v in d.items() if k in cls.__dataclass_fields__})
