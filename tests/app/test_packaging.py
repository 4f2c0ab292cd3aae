"""Packaging contracts: the declared dependencies equal the imports (scripts/check_deps.py),
and ``import gaitfit`` (any of its modules) changes no global state."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHECK_DEPS = ROOT / "scripts" / "check_deps.py"


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def test_declared_dependencies_equal_imports():
    p = subprocess.run(
        [sys.executable, str(CHECK_DEPS)], capture_output=True, text=True, env=_env(), timeout=120
    )
    assert p.returncode == 0, p.stderr
    assert "match the imports" in p.stdout


def _load_check_deps():
    import importlib.util

    spec = importlib.util.spec_from_file_location("check_deps", CHECK_DEPS)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_check_deps_reports_both_directions(tmp_path):
    """The check can fail: an undeclared import and an unused declaration are both named."""
    cd = _load_check_deps()
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("import os\nfrom . import sub\n")
    (pkg / "sub" / "__init__.py").write_text(
        "def f():\n    import cv2.aruco\n    from skimage.draw import polygon\n"
        "    import lineax as lx\n    from pkg.sub import g\n"
    )
    (tmp_path / "pyproject.toml").write_text(
        '[project]\nname = "pkg"\ndependencies = ["opencv-contrib-python-headless>=4", '
        '"scikit-image", "dask[distributed]>=2024.1", "tqdm"]\n'
    )
    assert set(cd.imported(pkg)) == {"cv2", "skimage", "lineax"}
    problems = cd.check(tmp_path / "pyproject.toml", pkg)
    joined = "\n".join(problems)
    assert "lineax is imported" in joined
    assert "dask[distributed] is declared" in joined
    assert "tqdm is declared" in joined
    assert "cv2" not in joined and "scikit-image" not in joined
    assert len(problems) == 3


_PROBE = textwrap.dedent(
    """
    import json, os, sys, warnings
    import jax
    # third-party modules first: their own import-time warning filters are not ours
    import equinox, numpy, optimistix, scipy.linalg, scipy.optimize, scipy.signal
    import scipy.sparse, scipy.special, scipy.stats

    def state():
        cfg = {k: repr(v) for k, v in jax.config.values.items()}
        return {"env": dict(os.environ), "jax": cfg, "x64": bool(jax.config.jax_enable_x64),
                "warnings": len(warnings.filters)}

    before = state()
    import gaitfit
    import gaitfit.app.analyze, gaitfit.app.batch, gaitfit.app.cli, gaitfit.app.report
    import gaitfit.core.bodyframe, gaitfit.core.rotations, gaitfit.indices, gaitfit.io
    import gaitfit.fitting, gaitfit.model, gaitfit.plot, gaitfit.video.render
    import gaitfit.video.track, gaitfit.runtime
    after = state()
    gaitfit.runtime.configure()
    configured = state()
    print(json.dumps({"before": before, "after": after, "configured": configured}))
    """
)


def _diff(a: dict, b: dict) -> dict:
    return {k: (a.get(k), b.get(k)) for k in set(a) | set(b) if a.get(k) != b.get(k)}


@pytest.mark.timeout(300)
def test_import_gaitfit_changes_no_global_state():
    env = _env()
    for k in ("JAX_ENABLE_X64", "XLA_FLAGS", "OPENCV_LOG_LEVEL", "OPENCV_FFMPEG_LOGLEVEL"):
        env.pop(k, None)
    p = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, timeout=280
    )
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads(p.stdout.strip().splitlines()[-1])
    before, after, configured = s["before"], s["after"], s["configured"]
    assert before["x64"] is False
    assert _diff(before["env"], after["env"]) == {}
    assert _diff(before["jax"], after["jax"]) == {}
    assert before["warnings"] == after["warnings"]
    # the probe sees a change when there is one: configure() is what changes state
    assert configured["x64"] is True
    assert "jax_enable_x64" in _diff(after["jax"], configured["jax"])
    assert "OPENCV_LOG_LEVEL" in _diff(after["env"], configured["env"])
