"""Shared test setup: float64 everywhere, paths to the real external data."""

from __future__ import annotations

from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

REPO = Path(__file__).resolve().parents[1]
EXTERNAL = (REPO / ".." / "shared" / "data" / "external").resolve()
