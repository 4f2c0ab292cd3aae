"""Record or check `gaitfit analyze` JSON over every bundled and external input.

A behaviour-preserving change (issue 12) must give the same result JSON, within 1e-6
relative, on every file in ``data/synthetic/`` and ``../shared/data/external/``::

    python scripts/compare_analyze.py record BASELINE_DIR   # before the change
    python scripts/compare_analyze.py check  BASELINE_DIR   # after it

Each input is analysed in one ``gaitfit analyze`` call (one process, one compile), its
JSON written to ``BASELINE_DIR/all.json``.  ``check`` compares every number of every
result with ``rtol`` (default 1e-6) and every string, list length and null exactly.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXTERNAL = ROOT.parent / "shared" / "data" / "external"
TRAJ_SUFFIXES = {".csv", ".c3d", ".bvh", ".amc", ".txt", ".trc", ".npz", ".mkv"}


def inputs() -> list[Path]:
    """Every analysable file: bundled CSVs and videos, then the external recordings."""
    out = sorted((ROOT / "data" / "synthetic").glob("*.csv"))
    out += sorted((ROOT / "data" / "synthetic" / "videos").glob("*.mkv"))
    for p in sorted(EXTERNAL.rglob("*")):
        if p.suffix.lower() in TRAJ_SUFFIXES and p.name != "person-data-subset.csv":
            if p.suffix.lower() == ".txt" and not p.name.startswith("Person"):
                continue
            out.append(p)
    return out


def run(paths: list[Path]) -> list[dict]:
    cmd = [sys.executable, "-m", "gaitfit", "analyze", *map(str, paths), "--jsonl", "-"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode not in (0, 1):
        sys.exit(f"analyze failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    return rows


def _where(name: str) -> str:
    """An input path relative to its checkout, so that another checkout compares equal."""
    parts = Path(name).parts
    for anchor in ("external", "synthetic"):
        if anchor in parts:
            return "/".join(parts[parts.index(anchor) :])
    return name


def diff(a, b, path: str, rtol: float, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: present in only one")
            else:
                diff(a[k], b[k], f"{path}.{k}", rtol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} vs {len(b)} items")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            diff(x, y, f"{path}[{i}]", rtol, out)
    elif isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        if a != b:
            out.append(f"{path}: {a!r} vs {b!r}")
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if not math.isclose(a, b, rel_tol=rtol, abs_tol=rtol * 1e-3):
            out.append(f"{path}: {a!r} vs {b!r}")
    elif path.endswith("warnings") or a != b:
        if a != b:
            out.append(f"{path}: {a!r} vs {b!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["record", "check"])
    ap.add_argument("baseline", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args()
    rows = run(inputs())
    target = args.baseline / "all.json"
    if args.mode == "record":
        args.baseline.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(rows, indent=1))
        print(f"recorded {len(rows)} results in {target}")
        return
    base = json.loads(target.read_text())
    for row in base + rows:
        row["input"] = _where(row.get("input", ""))
    problems: list[str] = []
    diff(base, rows, "", args.rtol, problems)
    for p in problems:
        print(p)
    print(f"{len(rows)} results, {len(problems)} differences (rtol {args.rtol})")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
