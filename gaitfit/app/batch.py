"""``gaitfit batch``: fit many inputs on Dask, one result JSON line per input, resumable.

Inputs are files, globs, folders (searched recursively for supported suffixes) or list
files (``.lst``, or a ``.txt`` whose every non-empty line is an existing path; any other
``.txt`` is KinectGait data).  The fits run on a Dask ``LocalCluster`` of spawned worker
processes (one thread each, XLA/BLAS threads capped to one so workers do not oversubscribe
the cores) or on an existing cluster (``scheduler=ADDRESS``).

Output is never partial: each result is appended to the JSONL file with one ``write`` +
``fsync`` as it completes, so a killed run loses at most the fits in flight, and
``resume=True`` skips every input already in the file (a torn last line, which only a
crash of the machine can leave, is cut off first).  For ``.parquet`` output a JSONL
journal ``<out>.journal.jsonl`` beside it plays that role and the parquet file is rewritten
atomically from it, so it is a valid table at every moment.
"""

from __future__ import annotations

import contextlib
import glob
import json
import logging
import os
import sys
import time
from pathlib import Path

from ..errors import GaitfitError

__all__ = [
    "run_batch",
    "analyze_one",
    "dask_client",
    "expand_inputs",
    "worker_env",
    "SUPPORTED_SUFFIXES",
]

_LIST_SUFFIXES = frozenset({".lst", ".txt"})
_PARQUET_EVERY_S = 2.0  # rewrite the parquet at most this often while results arrive
_CONNECT_TIMEOUT_S = 20


def _supported_suffixes() -> frozenset[str]:
    from .. import io
    from .analyze import VIDEO_SUFFIXES

    return frozenset(io.READERS) | VIDEO_SUFFIXES


SUPPORTED_SUFFIXES = _supported_suffixes()


def worker_env() -> dict[str, str]:
    """Environment of a worker process: one XLA / BLAS thread, so N workers use N cores."""
    flags = os.environ.get("XLA_FLAGS", "")
    extra = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    env = {
        "XLA_FLAGS": (flags + " " + extra).strip() if "multi_thread_eigen" not in flags else flags,
        "OMP_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    cache = os.environ.get("GAITFIT_CACHE_DIR")
    if cache:
        env["GAITFIT_CACHE_DIR"] = cache
    return env


# ---- inputs ----------------------------------------------------------------------------
def _list_entries(path: Path) -> list[str] | None:
    """The entries of a list file, or None when ``path`` is data (e.g. a Kinect .txt)."""
    try:
        if path.stat().st_size > 64 * 1024 * 1024:
            return None
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError):
        if path.suffix.lower() == ".lst":
            raise GaitfitError(f"{path}: cannot read the list of inputs") from None
        return None
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    entries = [_resolve_entry(path.parent, ln) for ln in lines]
    if path.suffix.lower() == ".lst":
        return entries
    if lines and all(Path(e).exists() for e in entries):
        return entries
    return None


def _resolve_entry(base: Path, entry: str) -> str:
    """A list entry: relative to the list file's folder, else to the current directory."""
    p = Path(os.path.expanduser(entry))
    if p.is_absolute() or not (base / p).exists() and p.exists():
        return str(p)
    return str(base / p) if str(base) not in ("", ".") else str(p)


def _walk(folder: Path) -> list[str]:
    found = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for f in sorted(files):
            if not f.startswith(".") and Path(f).suffix.lower() in SUPPORTED_SUFFIXES:
                found.append(str(Path(root) / f))
    return found


def expand_inputs(specs) -> list[str]:
    """Expand files, globs, folders and list files into input paths (deduplicated, in order).

    A command-line spec that matches nothing raises :class:`GaitfitError`; entries of a
    ``.lst`` file are kept even when missing (they fail as inputs of their own).
    """
    out: list[str] = []
    seen: set[str] = set()
    lists_seen: set[str] = set()

    def add(p: str) -> None:
        key = _key(p)
        if key not in seen:
            seen.add(key)
            out.append(p)

    def expand(spec: str, *, from_list: bool) -> None:
        p = Path(os.path.expanduser(spec))
        if p.is_dir():
            files = _walk(p)
            if not files and not from_list:
                raise GaitfitError(
                    f"{spec}: folder has no inputs ({', '.join(sorted(SUPPORTED_SUFFIXES))})"
                )
            for f in files:
                add(f)
            return
        if p.is_file():
            if p.suffix.lower() in _LIST_SUFFIXES:
                entries = _list_entries(p)
                if entries is not None:
                    if _key(str(p)) in lists_seen:
                        return
                    lists_seen.add(_key(str(p)))
                    for e in entries:
                        expand(e, from_list=True)
                    return
            add(str(p))
            return
        if glob.has_magic(spec):
            matches = sorted(glob.glob(os.path.expanduser(spec), recursive=True))
            if not matches and not from_list:
                raise GaitfitError(f"{spec}: no files match this pattern")
            for m in matches:
                sfx = Path(m).suffix.lower()
                if Path(m).is_dir() or sfx in _LIST_SUFFIXES:
                    expand(m, from_list=True)
                elif sfx in SUPPORTED_SUFFIXES:
                    add(m)
            return
        if from_list:
            add(str(p))  # missing list entry: reported as a failed input
            return
        raise GaitfitError(f"{spec}: no such file or folder")

    for spec in specs:
        expand(str(spec), from_list=False)
    if not out:
        raise GaitfitError("no inputs to analyze; give files, folders, globs or a .lst file")
    return out


def _key(path: str) -> str:
    """Identity of an input across runs (for --resume)."""
    return os.path.normpath(os.path.abspath(os.path.expanduser(str(path))))


# ---- the worker side ---------------------------------------------------------------------
_WORKER_READY = False


def _worker_setup() -> None:
    """Once per worker process: thread caps (if JAX is not loaded yet) and the XLA cache."""
    global _WORKER_READY
    if _WORKER_READY:
        return
    if "jax" not in sys.modules:
        for k, v in worker_env().items():
            os.environ.setdefault(k, v)
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    from .. import runtime

    runtime.configure()
    _WORKER_READY = True


def analyze_one(path: str, *, mapping=None) -> dict:
    """Fit one input as a batch worker does (``mapping``: ``--map`` of marker files);
    never raises: a failure is ``{"input", "error"}``.  The first call in a process sets it up like a worker
    (thread caps if JAX is not loaded yet, :func:`gaitfit.runtime.configure`)."""
    try:
        _worker_setup()
        from .analyze import analyze_path

        res = analyze_path(path, mapping=mapping)
        res["input"] = path
        return res
    except GaitfitError as e:
        return {"input": path, "error": " ".join(str(e).split())}
    except MemoryError:
        return {"input": path, "error": "out of memory while fitting; analyse it alone"}
    except Exception as e:  # isolate: one bad input never stops the batch
        msg = " ".join(f"{type(e).__name__}: {e}".split())[:500]
        return {"input": path, "error": f"internal error ({msg}); please report it"}


# ---- output ----------------------------------------------------------------------------
def _read_done(path: Path) -> dict[str, dict]:
    """Results already in a JSONL file, by input key; cuts off a torn last line."""
    if not path.exists():
        return {}
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):  # torn last line (crash mid-write): drop it before appending
        with open(path, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
        data = data[:end]
    done: dict[str, dict] = {}
    for n, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            inp = rec["input"]
        except (ValueError, KeyError, TypeError):
            raise GaitfitError(
                f"{path}: line {n} is not a result JSON object; fix or delete that line "
                "and rerun with --resume"
            ) from None
        done[_key(inp)] = rec
    return done


class _Sink:
    """Where results go: a JSONL file, or a JSONL journal mirrored to a parquet file."""

    def __init__(self, out: Path, resume: bool):
        self.out = out
        self.parquet = out.suffix.lower() == ".parquet"
        self.journal = out.with_name(out.name + ".journal.jsonl") if self.parquet else out
        if self.parquet:
            try:
                import pandas  # noqa: F401
                import pyarrow  # noqa: F401
            except ImportError:
                raise GaitfitError(
                    f"{out}: parquet output needs pandas and pyarrow "
                    "(pip install pandas pyarrow), or write .jsonl"
                ) from None
        elif out.suffix.lower() not in (".jsonl", ".json", ".ndjson"):
            raise GaitfitError(f"{out}: write the results as .jsonl or .parquet")
        if out.exists() and out.is_dir():
            raise GaitfitError(f"{out}: is a folder; give a file name ending .jsonl or .parquet")
        existing = [p for p in {out, self.journal} if p.exists()]
        if existing and not resume:
            raise GaitfitError(
                f"{existing[0]} already exists; add --resume to continue that batch, "
                "or remove it to start again"
            )
        if self.parquet and resume and out.exists() and not self.journal.exists():
            self._journal_from_parquet()
        self.done = _read_done(self.journal)
        self.dirty = False
        self.last_flush = 0.0

    def _journal_from_parquet(self) -> None:
        import pandas as pd

        from ..io.atomic import atomic_path

        try:
            lines = pd.read_parquet(self.out, columns=["json"])["json"].tolist()
        except Exception:
            raise GaitfitError(
                f"{self.out}: cannot read it to resume (not a gaitfit batch parquet?); "
                "remove it to start again"
            ) from None
        with atomic_path(self.journal) as tmp:
            tmp.write_text("".join(str(s).rstrip("\n") + "\n" for s in lines))

    def add(self, rec: dict) -> None:
        from ..io.atomic import append_line_atomic

        self.out.parent.mkdir(parents=True, exist_ok=True)
        append_line_atomic(self.journal, json.dumps(rec, allow_nan=False, default=_json_default))
        self.done[_key(rec["input"])] = rec
        self.dirty = True
        if self.parquet and time.monotonic() - self.last_flush >= _PARQUET_EVERY_S:
            self.flush()

    def flush(self) -> None:
        """Rewrite the parquet from the journal (atomically); no-op for JSONL."""
        if not (self.parquet and (self.dirty or not self.out.exists())):
            return
        if not self.journal.exists():
            return
        import pandas as pd

        from ..io.atomic import atomic_path

        recs = list(_read_done(self.journal).values())
        df = pd.json_normalize(recs, sep=".")
        if "error" not in df:
            df["error"] = None
        df["json"] = [json.dumps(r, allow_nan=False, default=_json_default) for r in recs]
        if "warnings" in df:
            df["warnings"] = [w if isinstance(w, list) else [] for w in df["warnings"]]
        with atomic_path(self.out) as tmp:
            df.to_parquet(tmp, index=False)
        self.dirty = False
        self.last_flush = time.monotonic()


def _json_default(o):
    try:
        return o.item()  # numpy scalars
    except AttributeError:
        raise TypeError(f"{type(o).__name__} is not JSON serializable") from None


# ---- the cluster -------------------------------------------------------------------------
def _n_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def _quiet_dask():
    """Keep Dask's own log lines off stderr (the error contract allows one line)."""
    names = ("distributed", "tornado", "asyncio", "bokeh")
    old = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for n, lvl in old.items():
            logging.getLogger(n).setLevel(lvl)


def _check_reachable(address: str) -> None:
    """Fail fast (not after the connect timeout) when nothing listens at a tcp address."""
    import socket

    rest = address.split("://", 1)[1] if "://" in address else address
    if "://" in address and not address.startswith("tcp://"):
        return
    host, _, port = rest.rstrip("/").rpartition(":")
    if not host or not port.isdigit():
        raise GaitfitError(
            f"--scheduler {address!r}: give the scheduler's address, e.g. tcp://127.0.0.1:8786"
        )
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as e:
        raise GaitfitError(
            f"cannot connect to the Dask scheduler at {address} ({e.strerror or e}); start one "
            "with 'dask scheduler' or leave out --scheduler to run locally"
        ) from None


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, n_tasks: int = 1):
    """A Dask client as ``gaitfit batch`` uses it, closed on exit, Dask's logs kept quiet.

    ``scheduler``: address of a running scheduler (checked to be reachable first), or
    ``None`` for a ``LocalCluster`` of ``min(workers or cores, n_tasks)`` spawned worker
    processes, one thread each, XLA/BLAS capped to one thread (:func:`worker_env`) and
    each pinned to its own core.  Bad arguments raise GaitfitError.
    """
    with _quiet_dask(), _client(scheduler, workers, n_tasks) as client:
        yield client


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None, n_tasks: int):
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        _check_reachable(scheduler)
        try:
            client = Client(scheduler, timeout=_CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as e:
            msg = " ".join(str(e).split())[:200]
            raise GaitfitError(
                f"cannot connect to the Dask scheduler at {scheduler} ({msg}); start one "
                "with 'dask scheduler' or leave out --scheduler to run locally"
            ) from None
        try:
            yield client
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        return
    n = workers if workers is not None else _n_cores()
    if n < 1:
        raise GaitfitError(f"--workers must be >= 1, got {n}")
    n = min(n, max(1, n_tasks))
    with dask.config.set(
        {"distributed.worker.multiprocessing-method": "spawn", "logging.distributed": "error"}
    ):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
            env=worker_env(),
        )
        client = Client(cluster, set_as_default=False)
        _pin_workers(client, n)
        try:
            yield client
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
            with contextlib.suppress(Exception):
                cluster.close(timeout=20)


def _pin_to_core(core: int) -> None:
    """Pin every thread of this worker process to one core (new threads inherit it).

    The XLA CPU runtime starts helper threads whatever its flags say; pinning keeps one
    worker on one core, so N local workers use N cores without oversubscribing."""
    with contextlib.suppress(AttributeError, OSError):
        for tid in os.listdir("/proc/self/task"):
            with contextlib.suppress(OSError, ValueError):
                os.sched_setaffinity(int(tid), {core})


def _pin_workers(client, n: int) -> None:
    """Give each local worker its own core (Linux; a no-op elsewhere)."""
    if not hasattr(os, "sched_getaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2 or n > len(cores):
        return
    with contextlib.suppress(Exception):
        client.wait_for_workers(n, timeout=60)
        for i, addr in enumerate(sorted(client.scheduler_info()["workers"])):
            client.run(_pin_to_core, cores[i % len(cores)], workers=[addr])


def _future_result(fut, path: str) -> dict:
    try:
        rec = fut.result()
    except Exception as e:  # the task itself never raises; this is the cluster failing
        msg = " ".join(f"{type(e).__name__}: {e}".split())[:300]
        return {"input": path, "error": f"worker failed while fitting this input ({msg})"}
    if not isinstance(rec, dict) or "input" not in rec:
        return {"input": path, "error": "internal error (a worker returned no result)"}
    rec["input"] = path
    return rec


# ---- entry point -------------------------------------------------------------------------
def run_batch(inputs, *, out, resume=False, scheduler=None, workers=None, mapping=None) -> int:
    """Fit every input on Dask and append one result line each to ``out``.

    Returns the exit status: 0 when every input has a result, 2 when some failed (one
    ``gaitfit: error:`` summary line on stderr).  Bad arguments raise GaitfitError.
    """
    from tqdm import tqdm

    if workers is not None and workers < 1:
        raise GaitfitError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    paths = expand_inputs(inputs)
    sink = _Sink(out, resume)
    todo = [p for p in paths if _key(p) not in sink.done]
    skipped = len(paths) - len(todo)
    # inputs that do not exist fail here, without a worker
    missing = [p for p in todo if not Path(p).exists()]
    for p in missing:
        sink.add({"input": p, "error": f"{p}: no such file"})
    todo = [p for p in todo if Path(p).exists()]
    if todo:
        with (
            dask_client(scheduler, workers, len(todo)) as client,
            tqdm(
                total=len(paths),
                initial=skipped + len(missing),
                unit="fit",
                desc="gaitfit batch",
                disable=not sys.stderr.isatty(),
                file=sys.stderr,
            ) as bar,
        ):
            from distributed import as_completed

            futures = client.map(analyze_one, todo, mapping=mapping, pure=False)
            owner = {f.key: p for f, p in zip(futures, todo, strict=True)}
            try:
                with client.as_current():
                    done_iter = as_completed(futures)
                for fut in done_iter:
                    sink.add(_future_result(fut, owner[fut.key]))
                    fut.release()
                    bar.update(1)
            finally:
                sink.flush()
                with contextlib.suppress(Exception):
                    client.cancel(futures)
    sink.flush()
    failed = [p for p in paths if sink.done.get(_key(p), {}).get("error")]
    print(
        f"wrote {sink.out}: {len(paths)} inputs, {len(todo) + len(missing)} fitted now, "
        f"{skipped} already done, {len(failed)} failed"
    )
    if failed:
        print(
            f"gaitfit: error: {len(failed)} of {len(paths)} inputs failed (first: "
            f"{sink.done[_key(failed[0])]['error'][:200]}); see their 'error' "
            f"fields in {sink.out}",
            file=sys.stderr,
        )
        return 2
    return 0
