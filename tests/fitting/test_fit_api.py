"""The fit's public surface: the named z layout, the typed diagnostics and their texts,
the result JSON, and float64 whatever the caller's JAX settings."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import os
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest

import gaitfit.fitting as F
from gaitfit import results
from gaitfit.fitting import diagnostics as dg
from gaitfit.fitting.forward import frame_z
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# one small noisy 3D fit from saved positions (the synthesizer is not what is tested:
# without x64 it computes in float32), run in this process and in a fresh one
_FIT_SRC = """
import json, sys, numpy as np
import gaitfit.fitting as F
from gaitfit import Trajectory
from gaitfit.results import result_json
d = np.load(sys.argv[1])
res = F.fit(Trajectory(positions=d["positions"], times=d["times"], units="mm"))
out = result_json(res)
out["x64_after"] = __import__("jax").config.jax_enable_x64
print(json.dumps(out))
"""


def _numbers(d, path=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _numbers(v, f"{path}.{k}")
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(d, float):
        yield path, d


def test_fit_without_x64_in_a_fresh_process_gives_the_same_numbers(tmp_path):
    tr = synthesize(pattern("1.10-4.00", torso_length=500.0), fps=30, cycles=3, units="mm")
    pos = np.asarray(tr.positions)
    pos = pos + np.random.default_rng(7).normal(scale=3.0, size=pos.shape)
    npz = tmp_path / "walk.npz"
    np.savez(npz, positions=pos, times=np.asarray(tr.times))
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")

    def run(extra):  # a fresh process each: no state left by other tests (BLAS threads,
        # XLA flags, compiled programs) in a test worker can tell the two apart
        proc = subprocess.run(
            [sys.executable, "-c", _FIT_SRC, str(npz)],
            capture_output=True,
            text=True,
            env={**env, **extra},
            timeout=600,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
        return json.loads(proc.stdout.strip().splitlines()[-1])

    fresh = run({})
    assert fresh.pop("x64_after") is False  # the caller's setting is left alone
    here = run({"JAX_ENABLE_X64": "1"})  # a caller with x64 on
    assert here.pop("x64_after") is True
    assert here["warnings"] == fresh["warnings"]
    a, b = dict(_numbers(here)), dict(_numbers(fresh))
    assert a.keys() == b.keys() and len(a) >= 20  # hip pitch withheld (issue 13)
    for k in a:
        assert math.isclose(a[k], b[k], rel_tol=1e-9, abs_tol=1e-12), (k, a[k], b[k])
    # float32 would not get this close: the fit found the walker to 3 mm noise
    assert here["cm"]["value"] == pytest.approx(float(pattern("1.10-4.00").cm), abs=0.01)


def test_named_z_layout_matches_frame_z():
    # the named components of z hold what their names say, against the parameters
    tr = synthesize(pattern("0.98-1.00"), fps=30, cycles=1.5)
    theta, data, *_ = F.setup_3d(tr, None, None, 1, F.FitOptions())
    theta["tilt"] = np.array([0.05, -0.02])
    th = F.to_jnp(theta)
    Z = np.asarray(frame_z(th, F.to_jnp(data), 3))
    L = F.Z3
    assert Z.shape[1] == L.SIZE == 48
    np.testing.assert_allclose(Z[:, L.S], np.exp(theta["log_s"]), rtol=1e-14)
    np.testing.assert_allclose(Z[:, L.H], np.exp(theta["log_h"]), rtol=1e-14)
    np.testing.assert_allclose(Z[:, L.SCALE], np.exp(theta["log_L"]), rtol=1e-14)
    np.testing.assert_allclose(Z[:, L.SEG], np.exp(theta["log_seg"])[None].repeat(len(Z), 0))
    np.testing.assert_allclose(Z[:, L.TILT], theta["tilt"][None].repeat(len(Z), 0))
    np.testing.assert_allclose(Z[:, L.PATH], data.B @ theta["path"], rtol=1e-12)
    np.testing.assert_allclose(Z[:, L.HEADING], data.B @ theta["heading"], rtol=1e-12)
    # shoulder yaw follows -a cos(2 pi phi) (Table 2 signs, model.rotation_angles)
    phi = theta["phase"] + data.t / np.exp(theta["log_T"])
    yaw = -np.deg2rad(theta["rot_s"][1]) * np.cos(2 * np.pi * phi)
    np.testing.assert_allclose(Z[:, L.SHOULDER.start + 1], yaw, atol=1e-14)
    t2 = tr.with_positions(np.asarray(tr.positions)[..., :2])
    theta2, data2, *_ = F.setup_2d(t2, None, None, F.FitOptions())
    Z2 = np.asarray(frame_z(F.to_jnp(theta2), F.to_jnp(data2), 2))
    assert Z2.shape[1] == F.Z2.SIZE == 46
    np.testing.assert_allclose(Z2[:, F.Z2.AZIMUTH], 45.0)
    np.testing.assert_allclose(Z2[:, F.Z2.PATH], data2.B @ theta2["path"], rtol=1e-12)


def _examples():
    out = []
    for cls in dg.Diagnostic.__subclasses__():
        kw = {}
        for f in dataclasses.fields(cls):
            kw[f.name] = {
                "part": "hips",
                "index": "cm",
                "axes": ("x", "z"),
                "central": 2048,
                "seconds": 12.34,
                "joint": "l_hip",
            }.get(f.name, 3)
        out.append(cls(**kw))
    return out


def test_every_diagnostic_has_a_text_with_its_numbers():
    ex = _examples()
    names = {n for n, c in inspect.getmembers(dg, inspect.isclass) if issubclass(c, dg.Diagnostic)}
    assert {type(d).__name__ for d in ex} | {"Diagnostic"} == names  # each class tried
    for d in ex:
        text = results.warning_text(d)
        assert text and text[0].islower(), d
        if isinstance(d, dg.Thinned):
            assert "every 3th frame" in text and "central 2048 frames (12.3 s)" in text
        if isinstance(d, dg.RotationBlind):
            assert "about x, z" in text
        if isinstance(d, dg.UnseenJoint):
            assert "the left hip was seen in 300 %" in text
        if isinstance(d, dg.Sideways):
            assert "(300 % of their swing" in text and "not a forward walk" in text
    with pytest.raises(TypeError):
        results.warning_text(object())


def test_result_json_schema_and_value_stderr_format():
    p = pattern("1.10-4.00")
    fr = F.FitResult(
        params=p,
        indices={
            **{k: {"value": 0.5, "stderr": 0.01} for k in results.INDEX_KEYS},
            "shoulder_rotation_deg": {a: {"value": 1.0, "stderr": None} for a in "xyz"},
            "hip_rotation_deg": {a: {"value": None, "stderr": None} for a in "xyz"},
        },
        covariance=np.eye(1),
        rms_residual=1.5,
        units="px",
        frames=90,
        iterations=7,
        converged=False,
        diagnostics=(dg.NotConverged(),),
        dim=2,
        extra={"azimuth_deg": 44.0, "elevation_deg": 1.0},
    )
    d = results.result_json(fr, "x.csv")
    assert list(d) == ["input", *results.INDEX_KEYS, "cm_widths", "shoulder_rotation_deg",
                       "hip_rotation_deg", "fit", "warnings"]  # fmt: skip
    assert d["cm_widths"] == "body-width"  # Cm 0.5: the thesis's widths (docs/conventions.md)
    assert d["fit"] == {
        "converged": False,
        "rms_residual": 1.5,
        "units": "px",
        "frames": 90,
        "iterations": 7,
        "azimuth_deg": 44.0,
        "elevation_deg": 1.0,
        "model": None,  # 2D: "thesis" / "flexible" as fit() chose (none in this extra)
        "model_error": False,  # 2D: the stderr includes the real walker's model error
    }
    assert d["warnings"] == ["the optimiser stopped before converging"]
    assert fr.warnings == d["warnings"] and fr.to_json("x.csv") == d  # the conveniences
    assert results.format_entry(d["cm"]) == "0.500 ± 0.010"
    assert results.format_entry(d["shoulder_rotation_deg"]["x"], 2) == "1.00"
    assert results.format_entry(d["hip_rotation_deg"]["x"]) == "null"
    assert results.format_entry(None, null="n/i") == "n/i"
    with pytest.warns(UserWarning, match="before converging"):
        results.emit_warnings(fr)


def test_unknown_solver_is_refused():
    tr = synthesize(pattern("1.10-4.00"), fps=30, cycles=2)
    with pytest.raises(ValueError, match="unknown solver"):
        F.fit(tr, options=F.FitOptions(solver="gauss"))
    assert jnp.asarray(1.0).dtype == jnp.float64  # conftest: x64 in this process
