"""Small helpers shared by the sub-commands: JSON output, parameter-file option."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import numpy as np


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def emit_json(result: dict) -> None:
    """Print ``result`` as one JSON object on stdout (NaN/inf become null)."""
    json.dump(_jsonable(result), sys.stdout)
    sys.stdout.write("\n")
    sys.stdout.flush()


def add_json_flag(parser) -> None:
    """Add the ``--json`` flag every result-printing sub-command accepts."""
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_params_flag(parser) -> None:
    """Add ``--params FILE.toml`` (a parameter set overriding the shipped defaults)."""
    parser.add_argument(
        "--params", metavar="FILE.toml", default=None,
        help="parameter set (TOML) overriding the shipped as-coded defaults",
    )
    parser.add_argument(
        "--physics", choices=("as_coded", "consistent"), default="as_coded",
        help="physics variant: as_coded reproduces the reference model, consistent fixes its quirks",
    )
