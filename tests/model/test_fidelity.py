"""The fidelity items of issue 15, each against a number printed in the thesis (Tables 1-3,
Appendix A, the Methods text) or Cutting's program, not against our own formulas."""

from __future__ import annotations

import numpy as np
import pytest

import gaitfit  # noqa: F401
from gaitfit import indices as I
from gaitfit.core.params import (
    DEFAULT_PERIOD_S,
    LIMB_SEGMENTS,
    TABLE3,
    TABLE3_PRINTED,
    TABLE3_REPAIRS,
    WalkerParams,
)
from gaitfit.core.trajectory import JOINT_INDEX as J
from gaitfit.errors import GaitfitError
from gaitfit.model.cutting import TABLE1_SETTINGS, cutting_constants, cutting_trajectory
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import body_joints, limb_angles, synthesize

KEYS = (1, 9, 18, 27)
HALF = {0: 2, 1: 3, 2: 0, 3: 1}  # key index k + half a cycle: frame 1 <-> 18, 9 <-> 27


def _mirror_mismatches(table):
    """Left entries that are not the right entry half a cycle on (x negated, z kept)."""
    bad = []
    for part in ("humerus", "ulna", "femur", "tibia"):
        r, l = table[f"r_{part}"], table[f"l_{part}"]
        for a, sign in ((0, -1.0), (1, 1.0)):
            for k in range(4):
                if l[a][k] != sign * r[a][HALF[k]]:
                    bad.append((f"l_{part}", "xz"[a], k))
    return bad


def test_table3_printed_breaks_symmetry_in_exactly_three_entries():
    # 29 of the 32 printed left entries are the right side half a cycle on; three are not
    assert sorted(_mirror_mismatches(TABLE3_PRINTED)) == sorted(TABLE3_REPAIRS)
    assert _mirror_mismatches(TABLE3) == []
    for (seg, axis, k), (printed, fixed) in TABLE3_REPAIRS.items():
        assert TABLE3_PRINTED[seg]["xz".index(axis)][k] == printed
        assert TABLE3[seg]["xz".index(axis)][k] == fixed


def test_left_arm_swings_back_like_the_right():
    # "the right arm is back approximately 15 degrees" (frame 1); half a cycle later the left
    phis = np.linspace(0, 1, 351)
    ang = np.stack([np.asarray(limb_angles(WalkerParams(), ph)) for ph in phis])
    z = {s: ang[:, i, 1] for i, s in enumerate(LIMB_SEGMENTS)}
    assert z["l_humerus"].max() == pytest.approx(z["r_humerus"].max(), abs=1.0)
    assert z["l_humerus"].max() > 14.0  # printed: at most 5 deg, the arm never went back
    assert z["l_femur"].min() == pytest.approx(z["r_femur"].min(), abs=1.0)


def _excursion_x(params, joint):
    """Table 1's x-excursion: forward distance between a double- and a single-support pose
    (body frame, Cm fixed)."""
    x = {ph: float(np.asarray(body_joints(params, ph))[J[joint], 0]) for ph in (0, 0.25, 0.5)}
    return abs(x[0] - x[0.25]), abs(x[0.5] - x[0.25])


@pytest.mark.parametrize("sex,s_pct,h_pct", [("male", 4, 1), ("female", 1, 4)])
def test_shoulder_and_hip_x_excursion_match_table1(sex, s_pct, h_pct):
    # Table 1: shoulder x-excursion 4 % (male) / 1 % (female) of the 1.2-torso step, hips
    # 1 % / 4 %.  Table 2's rotations on the torso circles give them back within 8 %: the
    # yaws came from Formula (2) fed the x-excursion (6.44, not asin(0.048/0.4) = 6.89) and
    # the pattern's widths are not Table 2's 0.8.  A lean varying over the cycle adds
    # t_s sin(2 deg) = 0.017 torso (145 % of the female shoulder's 0.012) and fails this.
    p = pattern(f"table2-{sex}")
    for joint, pct in (("r_shoulder", s_pct), ("r_hip", h_pct)):
        for e in _excursion_x(p, joint):
            assert e == pytest.approx(pct / 100 * 1.2, rel=0.08), (joint, e)


def test_cutting_lean_is_constant_and_near_table2():
    # calc_lean: A = RAD * 300 / (TIME - 140), a constant lean of 1.875 deg at TIME 300
    c = cutting_constants(1.0, 1.0)
    assert np.degrees(np.arctan2(float(c.XLEAN), float(c.YLEAN))) == pytest.approx(1.875, abs=1e-3)
    tr = cutting_trajectory(1.0, 1.0, phase_step_deg=9)
    p = tr.positions
    lean = (p[:, J["r_shoulder"]] + p[:, J["l_shoulder"]] - p[:, J["r_hip"]] - p[:, J["l_hip"]]) / 2
    np.testing.assert_allclose(lean, np.broadcast_to(lean[0], lean.shape), atol=1e-9)


def test_pitch_sign_tips_forward_like_cutting():
    # Cutting's XLEAN > 0: the shoulders are ahead of the hips in the walking direction;
    # Table 2's z rotation (2 deg shoulders, 4 deg hips) tips both torso circles forward
    p = pattern("1.04-1.00").replace(
        shoulder_rotation_deg=(0.0, 0.0, 2.0), hip_rotation_deg=(0.0, 0.0, 4.0)
    )
    b = np.asarray(body_joints(p, 0.3))
    ms = 0.5 * (b[J["r_shoulder"]] + b[J["l_shoulder"]])
    mh = 0.5 * (b[J["r_hip"]] + b[J["l_hip"]])
    t_s, t_h = float(p.cm), 1 - float(p.cm)
    assert ms[0] == pytest.approx(t_s * np.sin(np.radians(2.0)), rel=1e-9)  # Cm at x = 0
    assert mh[0] == pytest.approx(-t_h * np.sin(np.radians(4.0)), rel=1e-9)
    c = cutting_constants(1.0, 1.0)
    assert np.sign(ms[0] - mh[0]) == np.sign(float(c.XLEAN)) == 1.0
    # and the head, above the shoulders, is further forward still
    assert b[J["head"], 0] > ms[0]


def test_cycle_is_35_frames_and_frame_36_repeats_frame_1():
    # "36 frames with frame 1 and frame 36 matching ... a complete walk cycle takes 1.2
    # seconds" at 30 fps: 35 distinct frames (1.1667 s); the 1.2 s counts frame 36 too
    assert DEFAULT_PERIOD_S * 30 == pytest.approx(35.0)
    assert 36 / 30 == pytest.approx(1.2)
    p = pattern("1.10-4.00")
    tr = synthesize(p, times=np.arange(36) / 30.0)
    d = tr.positions[35] - tr.positions[0]
    np.testing.assert_allclose(d[:, 0], 2 * float(p.step), atol=1e-9)  # one stride on
    np.testing.assert_allclose(d[:, 1:], 0.0, atol=1e-9)


def test_cm_from_trajectory_refuses_2d():
    # Cutting's side view: the diagonals give 1.33 / -0.33, not a Cm; 2D must be refused
    tr = cutting_trajectory(1.0, 1.0)
    with pytest.raises(GaitfitError, match="3D"):
        I.cm_from_trajectory(tr)
    with pytest.raises(GaitfitError, match="3D"):
        I.cm_from_trajectory(tr.positions, per_frame=True)
    p = pattern("1.10-4.00")
    assert I.cm_from_trajectory(synthesize(p)) == pytest.approx(float(p.cm), abs=0.002)


def _side_angles(tr, i_a, i_b):
    """Angles (deg, from vertical, forward positive) of RS->RH, RH->RA at A and RH->LA at B."""
    p = tr.positions

    def ang(v):
        return np.degrees(np.arctan2(v[0], -v[1]))

    torso_a = ang(p[i_a, J["r_hip"]] - p[i_a, J["r_shoulder"]])
    torso_b = ang(p[i_b, J["r_hip"]] - p[i_b, J["r_shoulder"]])
    leg_a = ang(p[i_a, J["r_ankle"]] - p[i_a, J["r_hip"]])
    leg_b = ang(p[i_b, J["l_ankle"]] - p[i_b, J["r_hip"]])
    return torso_a, torso_b, leg_a, leg_b


def test_cutting_torsion_index_larger_for_female_and_why():
    # The thesis: "Larger measurements are considered male because males typically swing
    # their bodies more".  Cutting's synthetic walkers share one total twist (shoulder +
    # hip x-excursion = 5 % of the step for both sexes, Table 1), so the torso line turns
    # by the same angle for both; the hip vertex, though, moves with the *hip* excursion
    # against planted feet, and the female's 4 % hip swing opens the leg angle more.
    vals, torso, legs = {}, {}, {}
    for sex in ("male", "female"):
        s = TABLE1_SETTINGS[sex]
        tr = cutting_trajectory(s["hip_swing"], s["shoulder_swing"], phase_step_deg=1)
        sep = tr.positions[:, J["r_ankle"], 0] - tr.positions[:, J["l_ankle"], 0]
        i_a, i_b = int(np.argmax(sep)), int(np.argmin(sep))  # the two double supports
        vals[sex] = I.cutting_torsion_index(tr)
        ta, tb, la, lb = _side_angles(tr, i_a, i_b)
        torso[sex], legs[sex] = ta - tb, la - lb
        assert vals[sex] == pytest.approx(torso[sex] - legs[sex], abs=1e-6)  # A - B
    assert vals["female"] > vals["male"]  # opposite to the thesis's statement
    assert vals["male"] == pytest.approx(7.39, abs=0.05)
    assert vals["female"] == pytest.approx(9.74, abs=0.05)
    # the torso line contributes the same for both sexes (equal total twist): 6.5 deg ...
    assert torso["male"] == pytest.approx(torso["female"], abs=0.2)
    # ... the legs' part follows the hip swing: 0.85 deg (1 % hips), 3.3 deg (4 % hips)
    assert -legs["female"] > 3 * -legs["male"] > 0
    # and a bigger total twist (males "swing their bodies more") does raise the index
    s = TABLE1_SETTINGS["male"]
    more = cutting_trajectory(s["hip_swing"], 2 * s["shoulder_swing"], phase_step_deg=1)
    assert I.cutting_torsion_index(more) > vals["female"]
    # the 3D patterns (equal total yaw) order the same way: hips twisting more, larger index
    idx = {n: I.cutting_torsion_index(synthesize(pattern(n), fps=60)) for n in ("1.04-4.00",
           "1.04-1.00", "1.04-0.25")}  # fmt: skip
    assert idx["1.04-4.00"] < idx["1.04-1.00"] < idx["1.04-0.25"]
