"""The per-machine cache: compiled libraries and reusable results (``$MCTTOOL_CACHE``, else
``~/.cache/mcttool``).

Everything in it is derived from the package's sources and data and rebuilt when they change:
each file's name carries a hash of what it was made from. Deleting the folder costs only the
time to rebuild.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def cache_root() -> Path:
    """Folder of the cache (``$MCTTOOL_CACHE``, else ``~/.cache/mcttool``)."""
    root = os.environ.get("MCTTOOL_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "mcttool"


def read_json(path: Path) -> dict | None:
    """A cached JSON object, or None when it is absent or unreadable (then it is remade)."""
    try:
        with open(path) as f:
            obj = json.load(f)
    except (OSError, ValueError):
        return None
    return obj if isinstance(obj, dict) else None


def write_json(path: Path, obj: dict) -> None:
    """Write ``obj`` to ``path`` atomically (a concurrent reader sees the old file or the new
    one, never a part); a cache that cannot be written is skipped silently: it only saves
    time."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f)
        os.replace(tmp, path)
    except OSError:
        Path(tmp).unlink(missing_ok=True)
