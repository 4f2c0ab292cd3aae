"""Process-wide settings for gaitfit's programs: float64, the compilation cache, quiet OpenCV.

``import gaitfit`` changes nothing global.  The command line (:mod:`gaitfit.app.cli`)
and the Dask workers (:mod:`gaitfit.app.batch`) call :func:`configure` once at start;
library users who want the same get it with ``gaitfit.runtime.configure()``.  The
numerical entry points that need float64 (the fit, the synthesizer) enter
:func:`float64` themselves, so they are exact whatever the caller's JAX settings.
"""

from __future__ import annotations

import contextlib
import functools
import os

__all__ = [
    "configure",
    "quiet_opencv",
    "enable_float64",
    "enable_compilation_cache",
    "fast_compile",
    "float64",
    "cache_dir",
    "single_thread_blas",
]


def quiet_opencv() -> None:
    """Keep OpenCV/FFmpeg's own stderr diagnostics off (call before cv2 is imported).

    The error contract allows only the one ``gaitfit: error:`` line; a broken video
    would otherwise also print FFmpeg's lines.  An explicit setting is kept.
    """
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
    os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")


def enable_float64() -> None:
    """Turn on ``jax_enable_x64`` for the whole process (the programs do; tests do)."""
    import jax

    jax.config.update("jax_enable_x64", True)


@contextlib.contextmanager
def _x64():
    import jax

    with jax.enable_x64(True):
        yield


def float64(fn):
    """Decorator: run ``fn`` with float64 enabled (JAX's ``enable_x64`` context).

    The fits and the finite-difference checks need float64; the decorator gives it to
    each call without changing the caller's global JAX configuration.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import jax

        if jax.config.jax_enable_x64:
            return fn(*args, **kwargs)
        with _x64():
            return fn(*args, **kwargs)

    return wrapper


def cache_dir() -> str:
    """``$GAITFIT_CACHE_DIR``, else ``$XDG_CACHE_HOME/gaitfit/jax`` (``~/.cache``)."""
    return os.environ.get("GAITFIT_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "gaitfit", "jax"
    )


def enable_compilation_cache() -> None:
    """Persistent XLA compilation cache: the second run of a command compiles nothing."""
    import jax

    try:
        os.makedirs(cache_dir(), exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", cache_dir())
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    except Exception:  # pragma: no cover - a read-only home only loses the cache
        pass


def fast_compile() -> None:
    """LLVM at -O0 (set before JAX starts a backend; later it has no effect).

    Measured on the 2-core machine (``benchmarks/cold_start.py``, same load): the cold
    ``gaitfit analyze`` of a bundled CSV went from 15.7 s to 10.5 s, and compiling the
    solver from 8.2 s to 4.3 s, while one warm fit went from 0.05 s to 0.11 s.  The CLI
    asks for it only for one input; ``GAITFIT_FAST_COMPILE=0`` or an explicit
    ``--xla_backend_optimization_level`` in ``XLA_FLAGS`` turns it off.
    """
    if os.environ.get("GAITFIT_FAST_COMPILE", "1") == "0":
        return
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_backend_optimization_level" in flags:
        return
    try:  # too late once a backend exists (e.g. main() called in-process by tests)
        from jax._src import xla_bridge

        if xla_bridge._backends:
            return
    except Exception:  # pragma: no cover - private API moved: set the flag anyway
        pass
    os.environ["XLA_FLAGS"] = (flags + " --xla_backend_optimization_level=0").strip()


def single_thread_blas() -> int:
    """Cap the already loaded OpenBLAS libraries (numpy's, scipy's) at one thread each;
    returns how many were capped (0 where none is found, e.g. not Linux, another BLAS).

    gaitfit's matrices are small (a fit's covariance is a few hundred square), where
    OpenBLAS's threads gain little and, on a shared 2-core machine, spin: measured under
    load 5, ``numpy.linalg.eigh`` of a 300 x 300 matrix took 65 ms with the default threads
    and 7.5 ms with one, and ``gaitfit analyze`` of many CSV trials 2.1 s per file against
    0.064 s (benchmarks/analyze_many.py).  The environment variable cannot do it here:
    ``import gaitfit`` has loaded numpy before a program starts.  scipy.linalg is imported
    first, so that its library is loaded and capped too.  An explicit
    ``OPENBLAS_NUM_THREADS`` is kept."""
    if os.environ.get("OPENBLAS_NUM_THREADS"):
        return 0
    import ctypes

    try:  # scipy brings its own OpenBLAS, loaded with scipy.linalg (the fit uses it)
        import scipy.linalg  # noqa: F401
    except ImportError:  # pragma: no cover - scipy is a dependency
        pass

    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            libs = {ln.split()[-1] for ln in f if "openblas" in ln.lower() and ".so" in ln}
    except OSError:
        return 0
    names = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
             "openblas_set_num_threads64_", "openblas_set_num_threads")  # fmt: skip
    n = 0
    for path in sorted(libs):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        fn = next((getattr(lib, name) for name in names if hasattr(lib, name)), None)
        if fn is not None:
            fn(ctypes.c_int(1))
            n += 1
    return n


def configure(*, fast: bool = False) -> None:
    """All of the above for a gaitfit program: quiet OpenCV, float64, compilation cache,
    one BLAS thread, and (``fast=True``) the -O0 compile for a one-shot command."""
    quiet_opencv()
    if fast:
        fast_compile()
    enable_float64()
    enable_compilation_cache()
    single_thread_blas()
