"""Warnings never reach the terminal as Python warnings (DESIGN.md, "Errors").

A reader's :class:`GaitfitWarning` (a left-out reference pose, virtual joint centres) is
one ``warning:`` line on stdout after a successful command, as the analyze table prints a
fit's; numpy's RuntimeWarnings and the like are dropped; a failed command prints only its
one ``gaitfit: error:`` line.  Found by a sweep: ``gaitfit render 07_01.bvh`` printed
``.../_mocap.py:110: GaitfitWarning: frame 0 ...`` and the source line on stderr.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from gaitfit import io
from gaitfit.app import cli
from gaitfit.errors import GaitfitError, GaitfitWarning
from gaitfit.model.patterns import pattern
from gaitfit.model.walker import synthesize

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _process_settings(monkeypatch, tmp_path_factory):
    """main() configures the process: not the -O0 compile (before any JAX backend it
    would hold for the session) and not the user's XLA cache (as tests/app/test_bad_input)."""
    monkeypatch.setenv("GAITFIT_FAST_COMPILE", "0")
    d = tmp_path_factory.getbasetemp() / "jax-cache"
    d.mkdir(exist_ok=True)
    monkeypatch.setenv("GAITFIT_CACHE_DIR", str(d))


def _noisy(fail: bool):
    def cmd(args):
        warnings.warn("Mean of empty slice", RuntimeWarning, stacklevel=1)
        for _ in range(2):  # the same note twice is said once
            warnings.warn("frame 0 is a reference pose: left out", GaitfitWarning, stacklevel=1)
        if fail:
            raise GaitfitError("x.csv: no such file")
        print("wrote x")
        return 0

    return cmd


@pytest.mark.parametrize("json_arg", [[], ["--json", "-"]])
def test_kept_warning_on_stdout_runtime_warning_dropped(monkeypatch, capfd, json_arg):
    monkeypatch.setitem(cli._COMMANDS, "analyze", _noisy(fail=False))
    assert cli.main(["analyze", "x.csv", *json_arg]) == 0
    cap = capfd.readouterr()
    assert cap.err == ""
    said = [ln for ln in cap.out.splitlines() if ln.startswith("warning:")]
    # stdout that carries JSON gets no extra lines (analyze puts them in the JSON)
    assert said == ([] if json_arg else ["warning: frame 0 is a reference pose: left out"])


def test_failed_command_says_only_its_error(monkeypatch, capfd):
    monkeypatch.setitem(cli._COMMANDS, "analyze", _noisy(fail=True))
    assert cli.main(["analyze", "x.csv"]) == 2
    cap = capfd.readouterr()
    assert cap.err.splitlines() == ["gaitfit: error: x.csv: no such file"]
    assert "warning" not in cap.out


def test_render_of_mocap_with_a_reference_pose_real_entry_point(tmp_path):
    """``python -m gaitfit render`` of a TRC whose first frame is a T-pose-like jump."""
    tr = synthesize(pattern("1.10-4.00", torso_length=500.0), fps=60.0, cycles=2, units="mm")
    pos = np.array(tr.positions)
    pos[0] += np.linspace(-600, 600, pos.shape[1])[:, None]  # every joint jumps
    src = tmp_path / "w.trc"
    io.write_trajectory(src, tr.with_positions(pos))
    out = tmp_path / "w.avi"
    cmd = [sys.executable, "-m", "gaitfit", "render", str(src), "--size", "160x120"]
    p = subprocess.run(
        [*cmd, "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""
    assert "warning: frame 0 of this trc file is a reference pose" in p.stdout
    assert out.stat().st_size > 0
