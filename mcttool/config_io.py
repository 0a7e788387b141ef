"""Reading the TOML files users write (parameter sets, study scenarios), with key checking."""

from __future__ import annotations

import tomllib
from pathlib import Path


def read_toml(path: str | Path, what: str) -> dict:
    """The parsed TOML file ``path``; ``what`` names it in the errors.

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file, invalid TOML.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    with path.open("rb") as fh:
        try:
            return tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{what} {path} is not valid TOML: {exc}") from exc


def load_toml_table(path: str | Path, section: str, allowed: set[str], what: str,
                    extra_allowed: tuple[str, ...] = ()) -> dict:
    """The ``[section]`` table of a TOML file (or its top level when there is none).

    Parameters
    ----------
    path : path
    section : str
        Name of the table holding the values (e.g. ``"params"``, ``"study"``).
    allowed : set of str
        Keys the table may hold; any other key is an error naming it.
    what : str
        What the file is, for the messages ("parameter file", "scenario file").
    extra_allowed : tuple of str
        Keys accepted besides ``allowed`` (returned too, for the caller to pop).

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file, invalid TOML, unknown keys.
    """
    path = Path(path)
    data = read_toml(path, what)
    table = dict(data.get(section, data))
    for key in extra_allowed:
        if key not in table and key in data:
            table[key] = data[key]
    unknown = sorted(set(table) - set(allowed) - set(extra_allowed))
    if unknown:
        raise ValueError(f"{what} {path}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    return table
