"""Notebook collection: the real-mocap notebook needs ../shared/data/external.

Like the real-data tests (which skip with a reason), the notebook is left out when the
external recordings are not checked out beside the repository; the header says so.
"""

from pathlib import Path

_EXTERNAL = (Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "external").resolve()
collect_ignore = [] if _EXTERNAL.is_dir() else ["03_real_mocap.ipynb"]


def pytest_report_header(config):
    if collect_ignore:
        return f"notebooks: 03_real_mocap left out: {_EXTERNAL} is not checked out"
    return None
