"""What the generated code was made from: the hash of the derivation sources and of each file.

Kept free of SymPy so that the plant can check, cheaply and at load time, that the generated code
it is about to compile or import belongs to the derivation beside it (:mod:`.codegen` writes both
hashes into ``generated/manifest.json``; :mod:`mcttool.plant.backends` compares them).
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def source_files() -> list[Path]:
    """The files whose content the generated code depends on: this package's modules (without
    the offline fitting scripts) and the state-order module."""
    here = Path(__file__).resolve().parent
    import mcttool.states
    files = sorted(f for f in here.glob("*.py") if not f.name.startswith(("fit_", "identify_", "rotor_bem")))
    return files + [Path(mcttool.states.__file__).resolve()]


def source_hash() -> str:
    """SHA-256 over the derivation sources, the state module and the parameter *order*.

    Parameter default values are not part of it: they are an input of the generated code, so
    changing one needs no regeneration. The offline fitting scripts (``fit_*``, ``identify_*``)
    and the blade-element model behind them (``rotor_bem``) only produce parameter values and
    are left out too.
    """
    from mcttool.params import STRUCTURAL_FIELDS, Params, param_names

    h = hashlib.sha256()
    for f in source_files():
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(" ".join(param_names()).encode())
    h.update(repr({k: Params.__dataclass_fields__[k].default for k in STRUCTURAL_FIELDS}).encode())
    return h.hexdigest()


def file_hash(data: bytes) -> str:
    """SHA-256 of one generated file's bytes (as written, UTF-8)."""
    return hashlib.sha256(data).hexdigest()
