"""Reading the TOML files users write (parameter sets, study scenarios), with key and type checks."""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from pathlib import Path


def read_toml(path: str | Path, what: str) -> dict:
    """The parsed TOML file ``path``; ``what`` names it in the errors.

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file; a folder, text that is not UTF-8 (TOML's only encoding) or invalid TOML.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{what} {path} is a folder; give a TOML file")
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    with path.open("rb") as fh:
        try:
            return tomllib.load(fh)
        except UnicodeDecodeError as exc:
            raise ValueError(f"{what} {path} is not UTF-8 text (byte {exc.start}); is it a TOML "
                             "file?") from exc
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
    if section in data:
        if not isinstance(data[section], dict):
            raise ValueError(f"{what} {path}: {section} = {data[section]!r} must be a table "
                             f"([{section}])")
        stray = sorted(set(data) - {section} - set(extra_allowed))
        if stray:
            # one place for the values: top-level keys beside the table would be ignored
            raise ValueError(f"{what} {path}: key(s) {stray} at the top level beside the "
                             f"[{section}] table; put every value inside [{section}] or drop "
                             "the table header")
    table = dict(data.get(section, data))
    for key in extra_allowed:
        if key not in table and key in data:
            table[key] = data[key]
    unknown = sorted(set(table) - set(allowed) - set(extra_allowed))
    if unknown:
        raise ValueError(f"{what} {path}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    return table


def check_types(values: dict, cls, where: str) -> dict:
    """``values`` checked against the field types of the dataclass ``cls``, numbers coerced.

    A float field takes an integer or a float (not a boolean), an int field an integer (or an
    integral float), a ``tuple[float, ...]`` field a list of numbers, a ``tuple`` field a
    non-empty list of strings, a ``dict`` field a table, a ``str`` field a string; ``X | None``
    also takes None. Keys that are not fields are left to the caller.

    Parameters
    ----------
    values : dict
        Field name -> value as read from TOML.
    cls : dataclass type
    where : str
        The file (or table) the values come from, for the message.

    Returns
    -------
    dict
        The values with integers of float fields as floats and lists as tuples.

    Raises
    ------
    ValueError
        Naming ``where``, the key, the value and the type it must have.
    """
    types = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    out = dict(values)
    for key, value in values.items():
        if key in types:
            out[key] = check_value(value, types[key], f"{where}: {key} = {value!r}")
    return out


def is_finite_number(value) -> bool:
    """``value`` is a finite real number: an int or float (numpy's included), not a bool or a
    string. What a range check of an option's value may compare."""
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))


def check_real(value, what: str):
    """``value`` if it is a real number (an int or float, numpy's included; not a bool or a
    string), else TypeError naming ``what`` and the value: the range checks that follow may
    then compare it."""
    if not isinstance(value, numbers.Real) or isinstance(value, bool):
        raise TypeError(f"{what} {value!r} is not a number")
    return value


def is_integer_at_least(value, minimum: int) -> bool:
    """``value`` is an integer >= ``minimum`` (numpy's included), not a bool (which is an int to
    Python) or a float (which would be truncated). What a count or an index option may take."""
    return (isinstance(value, numbers.Integral) and not isinstance(value, bool)
            and value >= minimum)


def is_seed(value) -> bool:
    """``value`` is a seed numpy's ``SeedSequence`` takes: an integer >= 0."""
    return is_integer_at_least(value, 0)


def check_value(value, annotation: str, label: str):
    """``value`` coerced to the type ``annotation`` names (see :func:`check_types`)."""
    kind = annotation.replace(" ", "")
    optional = kind.endswith("|None")
    kind = kind.removesuffix("|None")
    if value is None:
        if optional:
            return None
        raise ValueError(f"{label} must be set")
    if kind == "float":
        if not is_finite_number(value):
            raise ValueError(f"{label} must be a finite number, got {type(value).__name__}")
        return float(value)
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if not isinstance(value, int) or isinstance(value, bool):
            raise ValueError(f"{label} must be an integer, got {type(value).__name__}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ValueError(f"{label} must be a string, got {type(value).__name__}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{label} must be true or false, got {type(value).__name__}")
        return value
    if kind.startswith("tuple[float"):
        if not (isinstance(value, (list, tuple))
                and all(is_finite_number(v) for v in value)):
            raise ValueError(f"{label} must be a list of numbers")
        return tuple(float(v) for v in value)
    if kind == "tuple":
        if not (isinstance(value, (list, tuple)) and value
                and all(isinstance(v, str) for v in value)):
            raise ValueError(f"{label} must be a non-empty list of names")
        return tuple(value)
    if kind == "dict":
        if not isinstance(value, dict):
            raise ValueError(f"{label} must be a table")
        return value
    return value
