"""runtime.configure() caps OpenBLAS at one thread (numpy's and scipy's libraries), in a
fresh process, as the programs run it; an explicit OPENBLAS_NUM_THREADS is kept."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_PROBE = """
import ctypes, json
from gaitfit import runtime
import numpy, scipy.linalg
def threads():
    out = {}
    libs = {ln.split()[-1] for ln in open("/proc/self/maps") if "openblas" in ln.lower()}
    for p in sorted(libs):
        lib = ctypes.CDLL(p)
        for n in ("scipy_openblas_get_num_threads64_", "scipy_openblas_get_num_threads",
                  "openblas_get_num_threads64_", "openblas_get_num_threads"):
            if hasattr(lib, n):
                out[p.rsplit("/", 1)[-1]] = getattr(lib, n)()
                break
    return out
before = threads()
runtime.configure()
print(json.dumps({"before": before, "after": threads()}))
"""


def _probe(**env):
    drop = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")  # all set OpenBLAS
    base = {k: v for k, v in os.environ.items() if k not in drop}
    p = subprocess.run([sys.executable, "-c", _PROBE], env={**base, **env},
                       capture_output=True, text=True, timeout=120, check=True)  # fmt: skip
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs Linux /proc")
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: OpenBLAS has one thread")
def test_configure_caps_openblas_at_one_thread():
    got = _probe()
    if not got["before"]:
        pytest.skip("numpy/scipy are not linked to OpenBLAS here")
    assert max(got["before"].values()) > 1, got  # the probe sees a change when there is one
    assert set(got["after"]) == set(got["before"]) and set(got["after"].values()) == {1}, got
    kept = _probe(OPENBLAS_NUM_THREADS="2")
    assert set(kept["after"].values()) == {2}, kept
