"""``gaitfit batch`` on Dask: input expansion, failure isolation, resume, SIGKILL safety,
an external ``dask scheduler`` + ``dask worker``, and parquet output.

Inputs are short synthesized walkers (2 cycles) so each fit takes about a second once the
session-wide XLA cache (``GAITFIT_CACHE_DIR`` in a tmp dir) is warm.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gaitfit.app.batch import expand_inputs, worker_env
from gaitfit.app.cli import main
from gaitfit.errors import GaitfitError

PATTERNS = ["1.10-4.00", "0.98-0.25", "1.04-1.00", "1.10-0.25", "0.98-4.00", "1.04-4.00"]


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    """One XLA compilation cache for the whole test session (shared with test_bad_input)."""
    d = tmp_path_factory.getbasetemp() / "jax-cache"
    d.mkdir(exist_ok=True)
    old = os.environ.get("GAITFIT_CACHE_DIR")
    os.environ["GAITFIT_CACHE_DIR"] = str(d)
    yield d
    if old is None:
        os.environ.pop("GAITFIT_CACHE_DIR", None)
    else:
        os.environ["GAITFIT_CACHE_DIR"] = old


@pytest.fixture(scope="session")
def walkers(tmp_path_factory, cache_dir):
    """Six 2-cycle walkers (CSV) with their truth files."""
    d = tmp_path_factory.mktemp("walkers")
    for p in PATTERNS:
        assert main(["synth", "--pattern", p, "--cycles", "2", "--out", str(d / f"{p}.csv")]) == 0
    return [d / f"{p}.csv" for p in PATTERNS]


def _env(cache_dir) -> dict:
    env = dict(os.environ)
    env.update(worker_env())
    env["GAITFIT_CACHE_DIR"] = str(cache_dir)
    env.pop("GAITFIT_DEBUG", None)
    return env


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=10)


@pytest.fixture(scope="session")
def scheduler(tmp_path_factory, cache_dir):
    """A ``dask scheduler`` and one ``dask worker`` started as separate processes."""
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    dask = str(Path(sys.executable).with_name("dask"))
    env = _env(cache_dir)
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
                + ["--scheduler-file", str(sched_file)],
                env=env,
                cwd=d,
                stdout=subprocess.DEVNULL,
                stderr=open(d / "scheduler.log", "w"),  # noqa: SIM115
                start_new_session=True,
            )
        )
        deadline = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert time.monotonic() < deadline, "dask scheduler did not start in 60 s"
            assert procs[0].poll() is None, (d / "scheduler.log").read_text()
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [dask, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1"]
                + ["--nworkers", "1", "--no-dashboard", "--local-directory", str(d)],
                env=env,
                cwd=d,
                stdout=subprocess.DEVNULL,
                stderr=open(d / "worker.log", "w"),  # noqa: SIM115
                start_new_session=True,
            )
        )
        from distributed import Client

        with Client(address, timeout=30, set_as_default=False) as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)


def _lines(path: Path) -> list[dict]:
    data = path.read_bytes()
    assert data == b"" or data.endswith(b"\n"), "JSONL must end with a complete line"
    return [json.loads(s) for s in data.decode().splitlines()]


def _inputs(path: Path) -> list[str]:
    return [Path(r["input"]).name for r in _lines(path)]


def _truth_cm(csv: Path) -> float:
    return json.loads(csv.with_name(csv.stem + ".truth.json").read_text())["cm"]


# ---- inputs (no cluster) ------------------------------------------------------------------
def test_expand_inputs_files_globs_folders_lists(tmp_path, walkers):
    d = tmp_path / "clips" / "sub"
    d.mkdir(parents=True)
    for w in walkers[:2]:
        (d / w.name).write_bytes(w.read_bytes())
    (d / "notes.json").write_text("{}")  # unsupported suffix: not picked from a folder
    (tmp_path / "kinect.txt").write_text("Head;0;1;2\n")  # Kinect data, not a list
    lst = tmp_path / "list.lst"
    lst.write_text(f"# comment\nclips/sub/{walkers[0].name}\n\n{walkers[2]}\nmissing.csv\n")
    txt = tmp_path / "list.txt"
    txt.write_text(f"{walkers[3]}\n{walkers[4]}\n")

    folder = expand_inputs([tmp_path / "clips"])
    assert [Path(p).name for p in folder] == sorted(w.name for w in walkers[:2])
    assert expand_inputs([str(d / "*.csv")]) == folder
    got = expand_inputs([lst])
    assert [Path(p).name for p in got] == [walkers[0].name, walkers[2].name, "missing.csv"]
    assert got[0] == str(tmp_path / "clips" / "sub" / walkers[0].name)  # relative to list
    assert [Path(p).name for p in expand_inputs([txt])] == [walkers[3].name, walkers[4].name]
    assert expand_inputs([tmp_path / "kinect.txt"]) == [str(tmp_path / "kinect.txt")]
    # duplicates (same file named twice, by list and by path) are fitted once
    assert len(expand_inputs([walkers[2], lst, str(walkers[2])])) == 3
    for bad in (tmp_path / "nope.csv", str(tmp_path / "*.c3d"), tmp_path / "empty"):
        if "empty" in str(bad):
            bad.mkdir()
        with pytest.raises(GaitfitError):
            expand_inputs([bad])


def test_existing_output_needs_resume(tmp_path, walkers, capsys):
    out = tmp_path / "r.jsonl"
    out.write_text("")
    assert main(["batch", str(walkers[0]), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gaitfit: error:") and "--resume" in err[0]


# ---- an existing cluster: dask scheduler + dask worker ------------------------------------
@pytest.mark.timeout(240)
def test_scheduler_and_resume_redo_nothing(tmp_path, walkers, scheduler, capsys):
    out = tmp_path / "r.jsonl"
    args = ["--out", str(out), "--scheduler", scheduler]
    assert main(["batch", *map(str, walkers[:2]), *args]) == 0
    first = out.read_bytes()
    assert sorted(_inputs(out)) == sorted(w.name for w in walkers[:2])
    capsys.readouterr()
    # resume with more inputs: the old lines stay byte for byte, only the new are fitted
    assert main(["batch", *map(str, walkers[:4]), *args, "--resume"]) == 0
    assert out.read_bytes().startswith(first)
    assert sorted(_inputs(out)) == sorted(w.name for w in walkers[:4])
    assert "2 fitted now, 2 already done" in capsys.readouterr().out
    # nothing left: resume fits nothing and starts no work
    before = out.read_bytes()
    assert main(["batch", *map(str, walkers[:4]), *args, "--resume"]) == 0
    assert out.read_bytes() == before
    assert "0 fitted now, 4 already done" in capsys.readouterr().out


@pytest.mark.timeout(120)
def test_resume_cuts_a_torn_last_line(tmp_path, walkers, scheduler):
    out = tmp_path / "r.jsonl"
    assert main(["batch", str(walkers[0]), "--out", str(out), "--scheduler", scheduler]) == 0
    good = out.read_bytes()
    with open(out, "ab") as f:  # a crash mid-write of walkers[1]'s line
        f.write(b'{"input": "' + str(walkers[1]).encode() + b'", "cm": {"va')
    args = ["--out", str(out), "--scheduler", scheduler, "--resume"]
    assert main(["batch", str(walkers[0]), str(walkers[1]), *args]) == 0
    assert out.read_bytes().startswith(good)
    assert _inputs(out) == [walkers[0].name, walkers[1].name]


@pytest.mark.timeout(120)
def test_parquet_output_with_journal(tmp_path, walkers, scheduler):
    import pandas as pd

    out = tmp_path / "r.parquet"
    args = ["--out", str(out), "--scheduler", scheduler]
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    assert main(["batch", str(walkers[0]), str(bad), *args]) == 2
    df = pd.read_parquet(out)
    assert len(df) == 2 and set(df["input"]) == {str(walkers[0]), str(bad)}
    assert (
        abs(df.set_index("input").loc[str(walkers[0]), "cm.value"] - _truth_cm(walkers[0])) < 1e-3
    )
    journal = out.with_name(out.name + ".journal.jsonl")
    assert len(_lines(journal)) == 2
    assert main(["batch", str(walkers[0]), str(walkers[1]), *args, "--resume"]) == 0
    df = pd.read_parquet(out)
    assert sorted(df["input"]) == sorted([str(walkers[0]), str(walkers[1]), str(bad)])
    # the parquet alone (journal lost) is enough to resume
    journal.unlink()
    assert main(["batch", str(walkers[0]), str(walkers[1]), *args, "--resume"]) == 0
    assert len(pd.read_parquet(out)) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["bad.npz", "r.parquet", journal.name]
    )


# ---- a LocalCluster of spawned workers (after the cache is warm) ---------------------
@pytest.mark.timeout(240)
def test_local_cluster_isolates_failures(tmp_path, walkers, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,head_x\n0,1\n")
    lst = tmp_path / "in.lst"
    lst.write_text(f"{walkers[0]}\n{walkers[1]}\n{bad}\n{tmp_path / 'missing.csv'}\n")
    out = tmp_path / "out" / "r.jsonl"
    rc = main(["batch", str(lst), str(walkers[2]), "--out", str(out), "--workers", "2"])
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("gaitfit: error: 2 of 5 inputs failed"), cap.err
    recs = {Path(r["input"]).name: r for r in _lines(out)}
    assert len(recs) == len(_lines(out)) == 5
    assert "error" in recs["bad.csv"] and "no such file" in recs["missing.csv"]["error"]
    for w in walkers[:3]:
        r = recs[w.name]
        assert "error" not in r and r["fit"]["converged"]
        assert abs(r["cm"]["value"] - _truth_cm(w)) < 1e-3
    assert sorted(p.name for p in out.parent.iterdir()) == ["r.jsonl"]  # no temp files


# ---- SIGKILL of the client midway ---------------------------------------------------------
@pytest.mark.timeout(240)
def test_sigkill_midway_then_resume(tmp_path, walkers, scheduler, cache_dir):
    """kill -9 the client's process group after the first result: nothing finished is lost,
    nothing is redone, and the file is valid JSONL at every moment we look."""
    files = []
    for i in range(8):  # 8 inputs (copies), so the kill lands midway
        f = tmp_path / f"w{i}.csv"
        f.write_bytes(walkers[i % len(walkers)].read_bytes())
        files.append(f)
    out = tmp_path / "r.jsonl"
    cmd = [sys.executable, "-m", "gaitfit", "batch", *map(str, files), "--out", str(out)]
    proc = subprocess.Popen(
        cmd + ["--workers", "1"],
        env=_env(cache_dir),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    snapshots = 0
    try:
        deadline = time.monotonic() + 180
        while True:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no result within 180 s"
            if out.exists():
                n = len(_lines(out))  # valid JSONL at every moment
                snapshots += 1
                if n >= 1:
                    break
            time.sleep(0.05)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    for _ in range(50):  # no orphaned worker left behind (once init has reaped them)
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("worker processes survived the SIGKILL of their process group")
    done = out.read_bytes()
    n_done = len(_lines(out))
    assert 1 <= n_done < len(files)
    res = subprocess.run(
        cmd + ["--resume", "--scheduler", scheduler],
        env=_env(cache_dir),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert f"{len(files) - n_done} fitted now, {n_done} already done" in res.stdout
    assert out.read_bytes().startswith(done)  # finished results kept byte for byte
    assert sorted(_inputs(out)) == sorted(f.name for f in files)  # each exactly once
