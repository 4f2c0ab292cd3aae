"""Analysing one more file reuses the compiled fit (issue 13: ``gaitfit analyze`` of
many trials at <= 0.15 s per extra file, ``benchmarks/analyze_many.py``).

Counted, not timed: JAX logs every XLA compilation (``jax_log_compiles``).  A file in
a new padded frame bucket compiles the fit for that bucket (the solver, the
prediction: a few programs), and nothing is run op by op: the walking direction's
prediction once was, dispatching ~3400 primitives per file (0.3 s per extra file) and
compiling ~80 small programs for every new bucket."""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import jax
import numpy as np
import pytest

from gaitfit.app.analyze import analyze_path
from gaitfit.core.trajectory import Trajectory
from gaitfit.io import read_trajectory, write_trajectory

DATA = Path(__file__).resolve().parents[2] / "data" / "synthetic"


class _Count(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.names = []

    def emit(self, record):
        msg = record.getMessage()
        if msg.startswith("Compiling "):
            self.names.append(msg.split(" with ")[0])


@pytest.fixture
def compiles():
    h = _Count()
    log = logging.getLogger("jax")
    old = log.level
    log.addHandler(h)
    log.setLevel(logging.DEBUG)
    try:
        with jax.log_compiles(True):
            yield h
    finally:
        log.removeHandler(h)
        log.setLevel(old)


def test_a_file_in_a_new_frame_bucket_compiles_only_the_fit(tmp_path, compiles):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        analyze_path(DATA / "1.10-4.00.csv")  # 140 frames
        tr = read_trajectory(DATA / "0.98-0.25.csv")
        short = Trajectory.from_array(
            np.asarray(tr.positions)[:110], fps=tr.fps, units=tr.units
        )  # another walker, 110 frames: the 128-frame bucket, not the 192 of 140
        path = tmp_path / "short.csv"
        write_trajectory(path, short)
        compiles.names.clear()
        res = analyze_path(path)
    assert res["cm"]["value"] is not None
    assert len(compiles.names) <= 12, compiles.names
