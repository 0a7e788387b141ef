"""Small helpers shared by the sub-commands: JSON output, common options, input checks."""

from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path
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
    json.dump(_jsonable(result), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")
    sys.stdout.flush()


def json_text(obj: Any, indent: int | None = 1, default=None) -> str:
    """``obj`` as strict JSON text with a final newline: numpy values as Python ones and NaN/inf
    as null (Python's ``json`` writes them as ``NaN``, which JSON does not have and strict
    readers refuse), for the JSON files the commands write."""
    return json.dumps(_jsonable(obj), indent=indent, allow_nan=False, default=default) + "\n"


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


# ---- one error path: bad input named at the command-line edge --------------------------------

class InputError(ValueError):
    """Bad input the command line reports in one line (exit code 1)."""


#: What a reader raises on a file it cannot parse: I/O errors, a missing variable (KeyError from
#: netCDF4/xarray), a short or corrupt record (struct.error, EOFError, ZeroDivisionError and
#: IndexError in the binary ADCP parsers), undecodable text. Caught only around the reading call,
#: so the same types raised by the computation after it stay bugs.
FILE_READ_ERRORS: tuple[type[BaseException], ...] = (
    OSError, KeyError, IndexError, EOFError, ZeroDivisionError, UnicodeDecodeError, ValueError,
    RuntimeError, struct.error)


class reading:
    """Context manager: a file's parsing errors become one :class:`InputError` naming the file.

    Parameters
    ----------
    path : path
        The file being read.
    what : str
        What the file is ("ADCP file", "GP model file"), for the message.
    """

    def __init__(self, path, what: str):
        self.path, self.what = path, what

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None or not isinstance(exc, FILE_READ_ERRORS) or isinstance(exc, InputError):
            return False
        if isinstance(exc, FileNotFoundError):
            raise InputError(f"{self.what} {self.path} does not exist") from exc
        if isinstance(exc, ValueError) and str(self.path) in str(exc):
            raise InputError(str(exc)) from exc      # the reader already named the file
        detail = " ".join((str(exc) or type(exc).__name__).split())
        raise InputError(f"{self.what} {self.path} could not be read ({type(exc).__name__}: "
                         f"{detail}); is it complete and of the kind its extension says?") from exc


def check_out_file(path, option: str = "--out") -> Path:
    """``path`` as a file to write: not a folder, no existing file among its parents.

    Missing parent folders are allowed (the command creates them when it writes).

    Raises
    ------
    InputError
        The path names a folder, or a parent of it is a file.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path} is a folder; give a file name (e.g. {path / 'out.nc'})")
    _check_parents(path, option)
    return path


def add_force_flag(parser, what: str = "an existing --out file") -> None:
    """Add ``--force``: without it a command refuses to replace what a user already has."""
    parser.add_argument("--force", action="store_true", help=f"replace {what}")


def check_new_file(path, option: str = "--out", force: bool = False) -> Path:
    """:func:`check_out_file`, and an existing file there is replaced only with ``force``."""
    path = check_out_file(path, option)
    if path.exists() and not force:
        raise InputError(f"{option} {path} exists; pass --force to replace it")
    return path


def check_free_dir(path, names, option: str = "--out", force: bool = False) -> Path:
    """:func:`check_out_dir`, and files ``names`` already in it are replaced only with ``force``.

    ``names`` are the files the command writes into the folder (other files are left alone).
    """
    path = check_out_dir(path, option)
    taken = sorted(n for n in names if (path / n).exists())
    if taken and not force:
        raise InputError(f"{option} {path} already holds {', '.join(taken)}; pass --force to "
                         f"replace {'them' if len(taken) > 1 else 'it'}")
    return path


def check_in_file(path, what: str) -> Path:
    """``path`` as a file to read: it exists and is not a folder (``what`` names it)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder; give a file")
    if not path.exists():
        raise InputError(f"{what} {path} does not exist")
    return path


def check_seed(option: str, seed: int) -> int:
    """``seed`` if numpy's generators take it: an integer in [0, 2**32 - 1]."""
    if not 0 <= seed <= 2 ** 32 - 1:
        raise InputError(f"{option} {seed} is outside the allowed range [0, 2**32 - 1]")
    return seed


def check_out_dir(path, option: str = "--out") -> Path:
    """``path`` as a folder to write into: not an existing file, no file among its parents."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path} is a file; give a folder")
    _check_parents(path, option)
    return path


def _check_parents(path: Path, option: str) -> None:
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{option} {path}: {parent} is a file, not a folder")
            return


def check_range(option: str, value: float, low: float | None = None, high: float | None = None,
                unit: str = "", low_open: bool = False, high_open: bool = False) -> float:
    """``value`` if it lies in the interval, else :class:`InputError` naming both.

    ``low_open``/``high_open`` exclude the end; None leaves that side unbounded.
    """
    ok = math.isfinite(value)
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        lo = "(-inf" if low is None else ("(" if low_open else "[") + f"{low:g}"
        hi = "inf)" if high is None else f"{high:g}" + (")" if high_open else "]")
        u = f" {unit}" if unit else ""
        raise InputError(f"{option} {value:g}{u} is outside the allowed range {lo}, {hi}{u}")
    return value
