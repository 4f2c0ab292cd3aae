"""Tests of gaitfit.model.cutting: Cutting's walker (McLaughlin 1994, Appendix A).

References outside the module: the printed C program itself, transcribed from the thesis
into ``data/appendix_a.c`` and compiled with the system C compiler
(``test_literal_mode_matches_compiled_program``), an imperative, line-by-line Python
transcription of it (``_printed_program`` below), the printed occlusion ``if``s, Table 1 of the
thesis, an algebraic conic fit, and central finite differences.  float64 throughout.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import gaitfit  # noqa: F401  (enables float64)
from gaitfit.core.trajectory import JOINT_INDEX, JOINTS
from gaitfit.errors import GaitfitError
from gaitfit.model.cutting import (
    FRAME_STEP_DEG,
    TABLE1_SETTINGS,
    YTRANS,
    cutting_constants,
    cutting_positions,
    cutting_trajectory,
    cutting_visibility,
)

J = JOINT_INDEX
MALE = (TABLE1_SETTINGS["male"]["hip_swing"], TABLE1_SETTINGS["male"]["shoulder_swing"])
FEMALE = (TABLE1_SETTINGS["female"]["hip_swing"], TABLE1_SETTINGS["female"]["shoulder_swing"])
# (hip swing, shoulder swing): neutral, Table 1 male/female, male-like, female-like, extremes
SETTINGS = [(1.0, 1.0), MALE, FEMALE, (0.5, 4.0), (1.5, 0.5), (0.0, 0.0), (2.0, 4.0)]
DENSE = np.linspace(0.0, 720.0, 2881)  # 0.25 degree, two cycles, mostly off the 9-degree grid
GRID = np.arange(0, 360, FRAME_STEP_DEG).astype(float)


def _pos(phase, hip, sh, **kw):
    return np.asarray(cutting_positions(phase, hip, sh, **kw))


def _dist(p, a, b):
    return np.linalg.norm(p[..., J[a], :] - p[..., J[b], :], axis=-1)


# ----------------------------------------------------------------- printed-program reference


def _printed_program(hip_swing, shoulder_swing, step, cycles=3):
    """Transcription of Appendix A's main() (float64, C integer semantics), every frame.

    Returns (frames, 13, 2) in JOINTS order for phases 360 j + i, and the visibility
    decided by the printed ``if``s before ``pnt2``.
    """
    RAD, TORSO, TIME = 0.017453, 85, 300
    STEP = step * TORSO * 3.25
    HEX = hip_swing * 0.03 * STEP
    HEY = HEX / 4
    SEX = shoulder_swing * HEX
    SEY = SEX / 5
    FEMUR = 0.77 * TORSO
    TIBIA = 0.77 * TORSO
    LEG = FEMUR + TIBIA + 0.3 * TORSO
    HUMOR = 0.59 * TORSO
    ULNA = 0.56 * TORSO
    HSTEP = STEP / 2 - HEX
    BOUNCE = (LEG - math.sqrt(LEG * LEG - HSTEP * HSTEP) - HEY) / 2
    SWF = math.atan(HSTEP / math.sqrt(LEG * LEG - HSTEP * HSTEP))
    SWH = 0.24 * (STEP - 4 * SEX) * RAD
    SWU = 1.65 * SWH
    SWT = 25 * RAD + SWF + 5 * HEX * RAD
    FEMFO = RAD * 0.4 * STEP
    COSFF = LEG * (math.cos(SWF - FEMFO) - math.cos(SWF + FEMFO))
    SI = [math.sin(i * RAD) for i in range(810)]
    DELAY = 10000 // (TIME - 50)
    SIA = [0.0] * 541
    for i in range(181):  # ankl_tbl
        SIA[i] = 0.0
        SIA[i + 360] = 0.0
    N = 360 + DELAY  # ankl_sym
    I = 0
    for j in range(270, N + 1):
        Z = I
        A = (2 * Z - 2 * DELAY * Z // (90 + DELAY)) * RAD
        A = (math.cos(A) + 1) / 2
        SIA[j] = A
        SIA[j - 2 * I] = A
        I += 1
    for I in range(360, N + 1):
        SIA[I - 360] = SIA[I]
    N = 180 - DELAY  # ankl_end
    for i in range(N, 181):
        SIA[i + 360] = SIA[i]
    A = RAD * 300 / (TIME - 140)  # calc_lean (XINIT/YINIT: int bits in floats, ~0)
    XLEAN, YLEAN = TORSO * math.sin(A), TORSO * math.cos(A)
    XINIT, YINIT, FALFO = 0.0, 0.0, 0.0
    out, vis = [], []
    for _j in range(cycles):
        for i in range(0, 360, 9):
            SINA, COSA, COS2A = SI[i], SI[i + 90], SI[i * 2 + 90]
            SINA1, SINA2 = SIA[i], SIA[i + 180]
            COSI = COSA if i <= 180 else SI[i - 90]
            if (180 - DELAY) <= i <= (180 + DELAY):
                FALFO += STEP * 0.02
            if i >= (360 - DELAY) or i <= DELAY:
                FALFO += STEP * 0.02
            X = XINIT - COSI * STEP / 2 + FALFO
            Y = YINIT - BOUNCE * COS2A
            XHEAD, YHEAD = X + 1.6 * XLEAN + TORSO // 15, Y + 1.6 * YLEAN  # int division
            HX = HEX * COSA
            HY = HEY * SINA - COSFF * COSA
            XHIPR, YHIPR, XHIPL, YHIPL = X + HX, Y + HY, X - HX, Y - HY
            A = SWF * COSA + FEMFO
            Z = SWF * COSA - FEMFO
            XKNER, YKNER = XHIPR + FEMUR * math.sin(A), YHIPR - FEMUR * math.cos(A)
            XKNEL, YKNEL = XHIPL - FEMUR * math.sin(Z), YHIPL - FEMUR * math.cos(Z)
            HX, HY = SEX * COSA, SEY * SINA
            XSHOR, YSHOR = X + XLEAN - HX, Y + YLEAN - HY
            XSHOL, YSHOL = X + XLEAN + HX, Y + YLEAN + HY
            HX, HY = HUMOR * math.sin(SWH * COSA), HUMOR * math.cos(SWH * COSA)
            XELBR, YELBR, XELBL, YELBL = XSHOR - HX, YSHOR - HY, XSHOL + HX, YSHOL - HY
            A = SWF * COSA + FEMFO - SWT * SINA1
            Z = -SWF * COSA + FEMFO - SWT * SINA2
            XANKR, YANKR = XKNER + TIBIA * math.sin(A), YKNER - TIBIA * math.cos(A)
            XANKL, YANKL = XKNEL + TIBIA * math.sin(Z), YKNEL - TIBIA * math.cos(Z)
            HX, HY = SWH * COSA, SWH * (COS2A + 1) / 2
            A, Z = SWU * (COSA - 1) / 2, SWU * (COSA + 1) / 2
            XWRIR, YWRIR = XELBR - ULNA * math.sin(HX + A), YELBR - ULNA * math.cos(HY - A)
            XWRIL, YWRIL = XELBL + ULNA * math.sin(HX + Z), YELBL - ULNA * math.cos(HY + Z)
            pts = {
                "head": (XHEAD, YHEAD),
                "r_shoulder": (XSHOR, YSHOR),
                "l_shoulder": (XSHOL, YSHOL),
                "r_elbow": (XELBR, YELBR),
                "l_elbow": (XELBL, YELBL),
                "r_wrist": (XWRIR, YWRIR),
                "l_wrist": (XWRIL, YWRIL),
                "r_hip": (XHIPR, YHIPR),
                "l_hip": (XHIPL, YHIPL),
                "r_knee": (XKNER, YKNER),
                "l_knee": (XKNEL, YKNEL),
                "r_ankle": (XANKR, YANKR),
                "l_ankle": (XANKL, YANKL),
            }
            out.append([(pts[n][0], pts[n][1] + 200) for n in JOINTS])
            drawn = {"head", "r_knee", "r_ankle", "r_shoulder", "r_elbow", "r_wrist"}
            if (i <= 110) or (i >= 130):
                drawn.add("l_ankle")
            if ((i <= 67) or (i >= 113)) and ((i <= 247) or (i >= 293)):
                drawn.add("l_knee")
            if ((i <= 48) or (i >= 95)) and ((i <= 265) or (i >= 312)):
                drawn.add("r_hip")
            if ((i <= 88) or (i >= 140)) and ((i <= 220) or (i >= 272)):
                drawn.add("l_wrist")
            if ((i <= 30) or (i >= 155)) and ((i <= 215) or (i >= 330)):
                drawn.add("l_elbow")
            vis.append([n in drawn for n in JOINTS])
            if (i - 180) == 0:
                XINIT += int(STEP + FALFO)
                FALFO = 0
        XINIT += int(STEP + FALFO)
        FALFO = 0.0
    return np.array(out), np.array(vis)


_C_SOURCE = Path(__file__).parent / "data" / "appendix_a.c"


@pytest.fixture(scope="module")
def appendix_a_binary(tmp_path_factory):
    """The printed Appendix A program, compiled (skips without a C compiler)."""
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc/cc) on PATH: apt-get install -y gcc to run this test")
    exe = tmp_path_factory.mktemp("appendix_a") / "walker"
    # -w: the program passes float pointers to calc_lean's int parameters, as printed
    subprocess.run([cc, "-std=gnu89", "-O0", "-w", str(_C_SOURCE), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, timeout=120)  # fmt: skip
    return exe


def _run_compiled(exe, hip, sh, step):
    out = subprocess.run(
        [str(exe)],
        input=f"{hip} {sh} {step}\n",
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    frames, drawn, cur = [], [], None
    for line in out.splitlines():
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "F":
            frames.append([int(tok[1]), int(tok[2])] + [float(v) for v in tok[3:]])
            cur = []
            drawn.append(cur)
        elif tok[0] == "P" and cur is not None:
            cur.append((float(tok[1]), float(tok[2])))
    frames = np.array(frames)
    return frames[:, :2].astype(int), frames[:, 2:].reshape(-1, 13, 2), drawn


# exactly representable in float (the program reads them with scanf("%f"))
@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), (0.25, 4.0), (1.25, 0.25), (0.5, 3.5)])
def test_literal_mode_matches_compiled_program(appendix_a_binary, hip, sh):
    """literal=True against the compiled printed program: all 13 joints, 120 frames (3
    cycles), to float32 precision; the occlusion schedule against what pnt2 draws."""
    ji, ref, drawn = _run_compiled(appendix_a_binary, hip, sh, 0.4)
    assert len(ref) == 120 and np.all(np.isfinite(ref))
    phases = (ji[:, 0] - 1) * 360.0 + ji[:, 1]
    got = _pos(phases, hip, sh, literal=True)
    # float32 arithmetic in C against float64 here: ~1e-4 px at 300 px
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-3)
    # the head: TORSO/15 is C integer division (5 px, not 5.667)
    lean = cutting_constants(hip, sh, literal=True)
    x_mid = 0.5 * (ref[:, J["r_hip"], 0] + ref[:, J["l_hip"], 0])
    np.testing.assert_allclose(ref[:, J["head"], 0] - x_mid - 1.6 * float(lean.XLEAN), 5.0,
                               atol=2e-3)  # fmt: skip
    vis = cutting_visibility(phases)
    for k in range(len(ref)):
        pts = np.array(drawn[k])
        want = ref[k][vis[k]]
        assert len(pts) == len(want)
        np.testing.assert_allclose(np.sort(pts, axis=0), np.sort(want, axis=0), atol=1e-4)


@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), (0.5, 4.0), FEMALE])
def test_literal_mode_matches_printed_program(hip, sh):
    """literal=True reproduces the transcribed C loop at every frame of 3 cycles (1e-9 px)."""
    ref, _ = _printed_program(hip, sh, 0.4, cycles=3)
    phases = (np.arange(3)[:, None] * 360 + GRID[None, :]).ravel()
    got = _pos(phases, hip, sh, literal=True)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)


def test_repaired_differs_from_printed_only_where_repaired():
    """Head, shoulders and elbows (no repair but the x advance) agree with the printed
    program up to the per-frame forward-fall/int difference, which is shared by all joints."""
    ref, _ = _printed_program(1.0, 1.0, 0.4, cycles=1)
    got = _pos(GRID, 1.0, 1.0)
    sel = [J[n] for n in ("head", "r_shoulder", "l_shoulder", "r_elbow", "l_elbow")]
    dx = got[:, sel, 0] - ref[:, sel, 0]
    dx[:, 0] -= 85 / 15 - 85 // 15  # repair 10: the head's TORSO/15 without integer division
    # same x offset for these joints within a frame (RAD and table differences < 0.01 px)
    assert np.abs(dx - dx[:, :1]).max() < 0.01
    # the offset is the FALFO/int repair: at most 0.1 STEP (11 px) over the cycle
    assert np.abs(dx).max() < 0.1 * 110.5
    np.testing.assert_allclose(got[:, sel, 1], ref[:, sel, 1], atol=0.01)


# ----------------------------------------------------------------- anatomy


@pytest.mark.parametrize("hip,sh", SETTINGS)
def test_segment_lengths_constant(hip, sh):
    """Femur, tibia, humerus, ulna keep their armsNlegs lengths at every phase (< 1 %;
    they are exact by construction, checked to 1e-9 relative)."""
    p = _pos(DENSE, hip, sh)
    T = 85.0
    for (a, b), length in {
        ("r_hip", "r_knee"): 0.77 * T,
        ("l_hip", "l_knee"): 0.77 * T,
        ("r_knee", "r_ankle"): 0.77 * T,
        ("l_knee", "l_ankle"): 0.77 * T,
        ("r_shoulder", "r_elbow"): 0.59 * T,
        ("l_shoulder", "l_elbow"): 0.59 * T,
        ("r_elbow", "r_wrist"): 0.56 * T,
        ("l_elbow", "l_wrist"): 0.56 * T,
    }.items():
        rel = np.abs(_dist(p, a, b) / length - 1)
        assert rel.max() < 0.01, (a, b, rel.max())
        assert rel.max() < 1e-9, (a, b, rel.max())


def test_literal_forearm_length_varies():
    """The printed wrist formula (different x and y angles) changes the ulna by > 3 %."""
    p = _pos(DENSE, 1.0, 1.0, literal=True)
    for side in ("r", "l"):
        rel = _dist(p, f"{side}_elbow", f"{side}_wrist") / (0.56 * 85) - 1
        assert rel.min() < -0.03 and rel.max() > 0.03, (side, rel.min(), rel.max())


@pytest.mark.parametrize("hip,sh", SETTINGS)
@pytest.mark.parametrize("torso", [85.0, 120.0])
def test_hips_a_torso_below_shoulders(hip, sh, torso):
    """Mid-hip to mid-shoulder distance is TORSO (1 %) and the shoulders are above."""
    p = _pos(DENSE, hip, sh, torso=torso)
    mid_hip = (p[:, J["r_hip"]] + p[:, J["l_hip"]]) / 2
    mid_sho = (p[:, J["r_shoulder"]] + p[:, J["l_shoulder"]]) / 2
    d = np.linalg.norm(mid_sho - mid_hip, axis=-1)
    assert np.abs(d / torso - 1).max() < 0.01
    # vertical within the 1.9 degree lean: cos(lean) > 0.999
    assert np.all((mid_sho[:, 1] - mid_hip[:, 1]) / torso > 0.999)


@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), (0.5, 4.0), MALE, FEMALE])
def test_literal_hip_separation_defect_and_repair(hip, sh):
    """Printed FEMFO/COSFF put the hips ~150 px apart vertically; the repair keeps them
    within the Table 1 hip ellipse (|y_r - y_l| <= 2 HEY)."""
    c_lit = cutting_constants(hip, sh, literal=True)
    assert math.degrees(float(c_lit.FEMFO)) == pytest.approx(44.2, abs=0.05)
    lit = _pos(GRID, hip, sh, literal=True)
    sep_lit = np.abs(lit[:, J["r_hip"], 1] - lit[:, J["l_hip"], 1]).max()
    assert 140 < sep_lit < 155, sep_lit
    assert sep_lit == pytest.approx(2 * float(c_lit.COSFF), rel=1e-3)
    rep = _pos(DENSE, hip, sh)
    hey = float(cutting_constants(hip, sh).HEY)
    sep = np.abs(rep[:, J["r_hip"], 1] - rep[:, J["l_hip"], 1]).max()
    assert sep <= 2 * hey + 1e-9 and sep < 3.0, sep
    # the near-side (drawn) hip stays TORSO +- (HEY + SEY + HEX + SEX) below its shoulder
    d = _dist(rep, "r_hip", "r_shoulder")
    assert np.abs(d / 85 - 1).max() < 0.05
    d_lit = _dist(lit, "r_hip", "r_shoulder")
    assert np.abs(d_lit / 85 - 1).max() > 0.5


@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), MALE, FEMALE])
def test_stance_leg_vertical_at_mid_stance(hip, sh):
    """At right single support (phase 90) the straight stance leg is under its hip: the
    repaired ankle is directly below the hip; the printed 44-degree tilt puts it ~90 px ahead."""
    rep = _pos(np.array([90.0, 270.0]), hip, sh)
    assert abs(rep[0, J["r_ankle"], 0] - rep[0, J["r_hip"], 0]) < 1e-9
    assert abs(rep[1, J["l_ankle"], 0] - rep[1, J["l_hip"], 0]) < 1e-9
    assert _dist(rep[0], "r_hip", "r_ankle") == pytest.approx(2 * 0.77 * 85, rel=1e-12)
    lit = _pos(np.array([90.0]), hip, sh, literal=True)
    assert lit[0, J["r_ankle"], 0] - lit[0, J["r_hip"], 0] > 80


def test_joint_order_and_orientation():
    """y up: head > shoulders > hips > knees > ankles in every frame; walking towards +x;
    the right foot is forward at phase 0 and the left at 180."""
    p = _pos(DENSE, *MALE)
    y = p[..., 1]
    for upper, lower in [
        ("head", "r_shoulder"),
        ("r_shoulder", "r_hip"),
        ("r_hip", "r_knee"),
        ("r_knee", "r_ankle"),
        ("l_hip", "l_knee"),
        ("l_knee", "l_ankle"),
        ("r_shoulder", "r_elbow"),
    ]:
        assert np.all(y[:, J[upper]] > y[:, J[lower]] + 10), (upper, lower)
    assert np.all(np.diff(p[:, J["head"], 0]) >= 0)  # never walks backwards
    p0, p180 = _pos(np.array([0.0, 180.0]), *MALE)
    assert p0[J["r_ankle"], 0] > p0[J["l_ankle"], 0] + 50
    assert p180[J["l_ankle"], 0] > p180[J["r_ankle"], 0] + 50
    # contralateral arm swing: right wrist behind when the right foot is forward
    assert p0[J["r_wrist"], 0] < p0[J["l_wrist"], 0]


# ----------------------------------------------------------------- Table 1


def _fit_ellipse(x, y):
    """Algebraic conic fit A x^2 + B xy + C y^2 + D x + E y + F = 0 (SVD null vector).

    Returns (centre, semi-axes sorted (major, minor), major-axis angle in degrees).
    """
    mx, my, s = x.mean(), y.mean(), max(x.std(), y.std())
    u, v = (x - mx) / s, (y - my) / s
    M = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=1)
    A, B, C, D, E, F = np.linalg.svd(M)[2][-1]
    Q = np.array([[A, B / 2], [B / 2, C]])
    c = np.linalg.solve(2 * Q, [-D, -E])
    k = c @ Q @ c + D * c[0] + E * c[1] + F
    lam, vec = np.linalg.eigh(Q)
    axes = np.sqrt(-k / lam)
    order = np.argsort(axes)[::-1]
    major = vec[:, order[0]]
    angle = math.degrees(math.atan2(major[1], major[0])) % 180
    return c * s + np.array([mx, my]), axes[order] * s, angle


@pytest.mark.parametrize("name,hip,sh", [("male", *MALE), ("female", *FEMALE), ("n", 1, 1)])
def test_table1_excursion_ratios(name, hip, sh):
    """Fitted ellipses of the right shoulder and right hip about the body centre (mid-hip):
    y/x = 1/5 and 1/4 (1e-6), axes along x and y (0.01 deg), and Table 1's x-excursions
    as % of the step: male shoulder 4 %, hip 1 %; female shoulder 1 %, hip 4 %."""
    phases = np.linspace(0, 360, 73)[:-1] + 2.5
    p = _pos(phases, hip, sh)
    centre = (p[:, J["r_hip"]] + p[:, J["l_hip"]]) / 2
    step_px = 0.4 * 85 * 3.25
    for joint, ratio in (("r_shoulder", 1 / 5), ("r_hip", 1 / 4)):
        rel = p[:, J[joint]] - centre
        _, (ax_x, ax_y), angle = _fit_ellipse(rel[:, 0], rel[:, 1])
        assert ax_y / ax_x == pytest.approx(ratio, abs=1e-6), joint
        assert min(angle, 180 - angle) < 0.01, (joint, angle)
        if name == "male":
            expect = {"r_shoulder": 0.04, "r_hip": 0.01}[joint]
            assert ax_x / step_px == pytest.approx(expect, rel=1e-6)
        if name == "female":
            expect = {"r_shoulder": 0.01, "r_hip": 0.04}[joint]
            assert ax_x / step_px == pytest.approx(expect, rel=1e-6)


def test_literal_hip_path_violates_table1():
    """The printed COSFF shears the right hip's path far from the y = x/4 ellipse."""
    phases = np.linspace(0, 360, 73)[:-1] + 2.5
    p = _pos(phases, 1.0, 1.0, literal=True)
    rel = p[:, J["r_hip"]] - (p[:, J["r_hip"]] + p[:, J["l_hip"]]) / 2
    _, (major, minor), angle = _fit_ellipse(rel[:, 0], rel[:, 1])
    assert major > 50 and abs(angle - 90) < 10  # a ~72 px vertical stroke, not 3.3 x 0.8


# ----------------------------------------------------------------- occlusion schedule


def test_visibility_matches_printed_conditions():
    """At every 9-degree frame the mask equals the printed ifs (and always/never drawn)."""
    _, ref_vis = _printed_program(1.0, 1.0, 0.4, cycles=1)
    vis = cutting_visibility(GRID)
    assert vis.shape == (40, 13) and vis.dtype == bool
    np.testing.assert_array_equal(vis, ref_vis)
    hidden = {n: int((~vis[:, J[n]]).sum()) for n in JOINTS}
    assert hidden == {
        "head": 0,
        "r_shoulder": 0,
        "l_shoulder": 40,
        "r_elbow": 0,
        "l_elbow": 27,
        "r_wrist": 0,
        "l_wrist": 12,
        "r_hip": 10,
        "l_hip": 40,
        "r_knee": 0,
        "l_knee": 10,
        "r_ankle": 0,
        "l_ankle": 2,
    }
    # any real phase: periodic, and the boundaries are inclusive as printed (i <= 110)
    np.testing.assert_array_equal(cutting_visibility(GRID + 720), vis)
    assert cutting_visibility(110.0)[J["l_ankle"]]
    assert not cutting_visibility(110.5)[J["l_ankle"]]
    assert cutting_visibility(np.zeros((2, 3))).shape == (2, 3, 13)


def test_trajectory_occlude_sets_nan():
    traj = cutting_trajectory(*MALE, occlude=True, cycles=2)
    np.testing.assert_array_equal(traj.valid, cutting_visibility(np.arange(80) * 9.0))


# ----------------------------------------------------------------- periodicity, continuity


@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), MALE, FEMALE])
def test_periodic_up_to_forward_translation(hip, sh):
    """p(phase + 360) = p(phase) + (advance, 0) for every joint (1e-9 px); the advance is
    2 STEP (1 + 2 DELAY .02/9)."""
    p0 = _pos(DENSE, hip, sh)
    p1 = _pos(DENSE + 360, hip, sh)
    c = cutting_constants(hip, sh)
    adv = 2 * float(c.STEP) * (1 + 2 * c.DELAY * 0.02 / 9)
    d = p1 - p0
    np.testing.assert_allclose(d[..., 0], adv, atol=1e-9)
    np.testing.assert_allclose(d[..., 1], 0.0, atol=1e-9)
    # the two half steps are equal (printed: 1.20 vs 1.16 STEP)
    h = _pos(np.array([0.0, 180.0, 360.0]), hip, sh)[:, J["head"], 0]
    assert h[1] - h[0] == pytest.approx(h[2] - h[1], abs=1e-9)


def test_literal_periodic_but_unequal_half_steps():
    p = _pos(np.array([0.0, 180.0, 360.0, 720.0]), 1.0, 1.0, literal=True)
    hx = p[:, J["head"], 0]
    assert hx[2] - hx[0] == pytest.approx(hx[3] - hx[2], abs=1e-9)
    assert hx[2] - hx[0] == pytest.approx(int(1.2 * 110.5) + int(1.16 * 110.5), abs=1e-9)


@pytest.mark.parametrize("hip,sh", [(1.0, 1.0), (0.5, 4.0)])
def test_continuous_in_phase(hip, sh):
    """No jumps: over 1e-4 degree, no joint moves more than 1e-3 px (a Lipschitz bound of
    10 px/degree; the printed per-frame FALFO jumps by 0.02 STEP = 2.2 px)."""
    base = np.linspace(0, 720, 4001)
    for literal, ok in ((False, True), (True, False)):
        a = _pos(base, hip, sh, literal=literal)
        b = _pos(base + 1e-4, hip, sh, literal=literal)
        jump = np.abs(b - a).max()
        assert (jump < 1e-3) == ok, (literal, jump)


# ----------------------------------------------------------------- gradients


def test_grad_matches_central_differences():
    """jax.grad of a weighted sum of all joints w.r.t. (hip, shoulder, step, torso, phase)
    equals central differences (h = 1e-5, rtol 1e-6)."""
    rng = np.random.default_rng(0)
    phases = np.array([23.7, 101.3, 205.1, 299.9])
    w = rng.normal(size=(4, 13, 2))

    def f(params):
        hip, sh, step, torso, dphi = params
        pos = cutting_positions(phases + dphi, hip, sh, step, torso=torso)
        return jnp.sum(w * pos)

    f = jax.jit(f)
    x0 = jnp.array([0.8, 2.0, 0.42, 90.0, 0.0])
    g = np.asarray(jax.jit(jax.grad(f))(x0))
    h = 1e-5
    fd = np.array(
        [(float(f(x0.at[k].add(h))) - float(f(x0.at[k].add(-h)))) / (2 * h) for k in range(x0.size)]
    )
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6)
    assert np.all(np.abs(g) > 1e-3)  # every parameter matters


# ----------------------------------------------------------------- API


def test_trajectory_defaults():
    traj = cutting_trajectory(1.0, 1.0)
    assert traj.positions.shape == (40, 13, 2)
    assert traj.joints == JOINTS
    assert (traj.coords, traj.units, traj.fps) == ("world", "px", 30.0)
    np.testing.assert_allclose(traj.times, np.arange(40) / 30.0)
    np.testing.assert_allclose(traj.positions, _pos(GRID, 1.0, 1.0), atol=0)
    assert traj.positions[-1, J["head"], 0] > traj.positions[0, J["head"], 0]  # left to right
    # YTRANS is included: hips near y = 200, the figure inside the 486-px window
    assert np.abs(traj.joint("r_hip")[:, 1] - YTRANS).max() < 10
    assert 0 < traj.positions[..., 1].min() and traj.positions[..., 1].max() < 486


def test_constants_match_printed_values():
    c = cutting_constants(1.0, 1.0, literal=True)
    assert float(c.STEP) == pytest.approx(110.5)
    assert float(c.LEG) == pytest.approx(156.4)
    assert c.DELAY == 40
    assert float(c.COSFF) == pytest.approx(72.41, abs=0.01)
    assert math.degrees(math.atan2(float(c.XLEAN), float(c.YLEAN))) == pytest.approx(
        1.875, abs=1e-4
    )
    assert float(cutting_constants(1.0, 1.0).COSFF) == 0.0
    assert cutting_constants(1.0, 1.0, time=200).DELAY == 66


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"hip_swing": float("nan")}, "hip_swing must be finite"),
        ({"shoulder_swing": float("inf")}, "shoulder_swing must be finite"),
        ({"step": -0.4}, "step must be > 0"),
        ({"step": 0.0}, "step must be > 0"),
        ({"step": 1.5}, "longer than the leg"),
        ({"hip_swing": -1.0}, "hip_swing must be >= 0"),
        ({"shoulder_swing": -1.0}, "shoulder_swing must be >= 0"),
        ({"hip_swing": 3.0, "shoulder_swing": 3.0}, "arm swing"),
        ({"torso": 0.0}, "torso must be > 0"),
        ({"time": 100}, "time must be >= 150"),
        ({"time": 300.5}, "finite integer"),
        ({"hip_swing": "a lot"}, "expected a number"),
        ({"phase_deg": [0.0, float("nan")]}, "phase_deg must be finite"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    args = {"phase_deg": 0.0, "hip_swing": 1.0, "shoulder_swing": 1.0, "step": 0.4}
    args.update(kwargs)
    with pytest.raises(GaitfitError, match=match):
        cutting_positions(
            args.pop("phase_deg"), args.pop("hip_swing"), args.pop("shoulder_swing"), **args
        )


def test_trajectory_bad_arguments():
    with pytest.raises(GaitfitError, match="phase_step_deg must be a positive"):
        cutting_trajectory(1.0, 1.0, phase_step_deg=0)
    with pytest.raises(GaitfitError, match="gives no frames"):
        cutting_trajectory(1.0, 1.0, cycles=0.001)
