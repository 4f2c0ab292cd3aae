"""Shared test setup: float64 everywhere, paths to the real external data."""

from __future__ import annotations

import os
from pathlib import Path

from gaitfit import runtime

# the process settings of the gaitfit programs (``gaitfit.runtime.configure`` without the
# cache): float64, and OpenCV/FFmpeg quiet before any test imports cv2
runtime.quiet_opencv()
runtime.enable_float64()

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = (REPO / ".." / "shared" / "data" / "external").resolve()


_OWN_CACHE = []  # the folder this process made (removed when the run ends)


def pytest_configure(config):
    """Compile settings for the whole run, made by the main pytest process before it
    starts the pytest-xdist workers, which inherit them (as do the notebooks' kernels
    and the command-line tests' subprocesses):

    - LLVM at -O0, as the command line compiles a one-shot run
      (:func:`gaitfit.runtime.fast_compile`; ``GAITFIT_FAST_COMPILE=0`` keeps -O2);
    - one persistent XLA compilation cache in a fresh folder of its own (never the
      user's cache), so that every process compiles each program once between them,
      removed at the end.  ``GAITFIT_TEST_CACHE=0`` turns it off; an explicit
      ``GAITFIT_CACHE_DIR`` is used as it is (and kept)."""
    import tempfile

    runtime.fast_compile()
    if os.environ.get("GAITFIT_TEST_CACHE", "1") == "0":
        return
    if not os.environ.get("GAITFIT_CACHE_DIR") and not hasattr(config, "workerinput"):
        d = tempfile.mkdtemp(prefix="gaitfit-tests-jax-")
        _OWN_CACHE.append(d)
        os.environ["GAITFIT_CACHE_DIR"] = d
    if os.environ.get("GAITFIT_CACHE_DIR"):
        runtime.enable_compilation_cache()


def pytest_unconfigure(config):
    import shutil

    for d in _OWN_CACHE:
        shutil.rmtree(d, ignore_errors=True)
