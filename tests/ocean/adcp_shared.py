"""Where the shared ADCP sample files are (tests skip when they are absent)."""

from pathlib import Path

import pytest


def shared_data_dir() -> Path | None:
    """``shared/reference/data`` next to any parent folder of this checkout, or None."""
    for parent in Path(__file__).resolve().parents:
        cand = parent / "shared" / "reference" / "data"
        if cand.is_dir():
            return cand
    return None


def shared_file(name: str) -> Path:
    """Path of a shared sample file; skips the test when it is not there."""
    base = shared_data_dir()
    path = None if base is None else base / name
    if path is None or not path.exists():
        pytest.skip(f"shared sample file {name} not present")
    return path
