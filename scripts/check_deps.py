"""Check that ``pyproject.toml``'s dependencies are exactly what ``gaitfit/`` imports.

    python scripts/check_deps.py          # exit 0 when they agree, 1 (and a list) otherwise

Reads every absolute ``import`` / ``from ... import`` under ``gaitfit/`` (at any depth of
the code: imports inside functions count) with :mod:`ast`, keeps the top-level module
names that are neither the standard library nor ``gaitfit``, and compares them with the
modules the declared distributions provide (:data:`MODULES`, e.g. scikit-image ->
``skimage``).  A declared distribution that nothing imports is an error unless it is in
:data:`KEEP` with the reason.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from pathlib import Path

__all__ = ["KEEP", "MODULES", "check", "declared", "imported", "main"]

ROOT = Path(__file__).resolve().parents[1]

#: distribution (with extras, lower case) -> the top-level modules it provides; any other
#: distribution provides the module of its own name ("-" -> "_").
MODULES: dict[str, tuple[str, ...]] = {
    "opencv-contrib-python-headless": ("cv2",),
    "opencv-python-headless": ("cv2",),
    "opencv-python": ("cv2",),
    "scikit-image": ("skimage",),
    "dask[distributed]": ("dask", "distributed"),
    "pyyaml": ("yaml",),
    "pillow": ("PIL",),
}

#: declared although not imported (yet), with the reason; keep this list short.
KEEP: dict[str, str] = {}


def _dist_key(requirement: str) -> str:
    """``"dask[distributed]>=2024.1"`` -> ``"dask[distributed]"`` (lower case)."""
    m = re.match(r"\s*([A-Za-z0-9_.-]+)\s*(\[[^\]]*\])?", requirement)
    if m is None:
        raise ValueError(f"cannot read the requirement {requirement!r}")
    name = m.group(1).lower().replace("_", "-")
    extras = (m.group(2) or "").replace(" ", "").lower()
    return name + extras


def declared(pyproject: Path = ROOT / "pyproject.toml") -> dict[str, tuple[str, ...]]:
    """``project.dependencies`` of ``pyproject``: distribution -> modules it provides."""
    with open(pyproject, "rb") as f:
        deps = tomllib.load(f).get("project", {}).get("dependencies", [])
    out = {}
    for req in deps:
        key = _dist_key(req)
        base = key.split("[", 1)[0]
        out[key] = MODULES.get(key) or MODULES.get(base) or (base.replace("-", "_"),)
    return out


def imported(package: Path = ROOT / "gaitfit") -> dict[str, list[str]]:
    """Third-party top-level modules imported under ``package`` -> the files importing them."""
    own = package.name
    found: dict[str, list[str]] = {}
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".", 1)[0]
                if top == own or top in sys.stdlib_module_names or top == "__future__":
                    continue
                rel = str(path.relative_to(package.parent))
                if rel not in found.setdefault(top, []):
                    found[top].append(rel)
    return found


def check(pyproject: Path = ROOT / "pyproject.toml", package: Path = ROOT / "gaitfit") -> list[str]:
    """The disagreements, one sentence each (empty when the declaration is exact)."""
    decl = declared(pyproject)
    used = imported(package)
    provided = {m for mods in decl.values() for m in mods}
    problems = [
        f"{mod} is imported ({', '.join(files[:3])}) but no dependency provides it; "
        f"declare it in {pyproject.name}"
        for mod, files in sorted(used.items())
        if mod not in provided
    ]
    for dist, mods in sorted(decl.items()):
        if not any(m in used for m in mods) and dist.split("[", 1)[0] not in KEEP:
            problems.append(
                f"{dist} is declared but nothing under {package.name}/ imports "
                f"{' or '.join(mods)}; drop it (or add it to KEEP with the reason)"
            )
    return problems


def main(argv=None) -> int:
    problems = check()
    for p in problems:
        print(f"check_deps: {p}", file=sys.stderr)
    if not problems:
        print(f"check_deps: the {len(declared())} declared dependencies match the imports")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
