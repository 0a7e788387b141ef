"""Derive the symbolic model, look inside it, and check the generated code is up to date.

The derivation (``derivation/``, installed as ``mcttool.derivation``) is the single source of
truth; ``generated/`` is written only by ``mcttool regen``. This example

1. builds the symbolic 7-DOF model of both cable variants (about 2 s each) and prints its size;
2. prints one mass-matrix entry and one transport term with the ``as_coded`` switches set;
3. compares the hash of the derivation sources with the one recorded in
   ``generated/manifest.json``: a cheap staleness test;
4. with ``--check``, runs ``mcttool regen --check``, which regenerates in memory and compares
   every file byte for byte (about a minute, so the documentation build leaves it out).

Regenerating for real (``mcttool regen``) rewrites ``generated/``; to try the generator without
touching it, render into a scratch folder: ``mcttool regen --out /tmp/mct-generated``.

Usage::

    python examples/ex_derive_model.py [--check]
"""

from __future__ import annotations

import argparse
import sys
import time

import sympy as sp

from mcttool.plant.backends import manifest
from mcttool.derivation.codegen import source_hash
from mcttool.derivation.model import CABLE_VARIANTS, build_model
from mcttool.derivation.rigid_body import newton_euler
from mcttool.params import SWITCHES


def describe_models() -> None:
    """Print the size of the symbolic model of each cable variant."""
    for cable in CABLE_VARIANTS:
        t0 = time.perf_counter()
        model = build_model(cable)
        wall = time.perf_counter() - t0
        ops_b = sum(sp.count_ops(e) for e in model.b)
        print(f"{cable:>12}: {model.nx:2d} states, {len(model.S.p)} parameters, "
              f"{int(model.n.shape[0]):2d} node unknowns, built in {wall:.1f} s")
        print(f"{'':>12}  M has {sum(e != 0 for e in model.M)} non-zero entries, "
              f"b has {ops_b} operations")


def show_pieces() -> None:
    """One mass-matrix entry and the rotor-spin transport term, as coded."""
    model = build_model("quasi_static")
    S = model.S
    as_coded = {S.P[name]: 1 for name in SWITCHES}
    M, c = newton_euler(S)
    print("M[u, u]   =", sp.factor_terms(M[0, 0].subs(as_coded)))
    print("M[p_r,p_r] =", sp.factor_terms(M[4, 4].subs(as_coded)))
    print("c[p_r]    =", sp.factor_terms(sp.expand(c[4].subs(as_coded))))


def hash_check() -> bool:
    """True when the derivation sources hash to the manifest's recorded value."""
    recorded = manifest()["source_sha256"]
    current = source_hash()
    same = recorded == current
    print(f"manifest source_sha256 {recorded[:16]}..., derivation now {current[:16]}...: "
          + ("up to date" if same else "STALE (run `mcttool regen`)"))
    return same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="also run the full `mcttool regen --check` (about a minute)")
    args = parser.parse_args(argv)
    describe_models()
    show_pieces()
    fresh = hash_check()
    if args.check:
        from mcttool.plant.cli import run_regen

        rc, report = run_regen(check=True)
        print("regen --check:", "generated/ matches derivation/" if rc == 0
              else f"stale files {report['stale']}")
        fresh = fresh and rc == 0
    return 0 if fresh else 1


if __name__ == "__main__":
    sys.exit(main())
