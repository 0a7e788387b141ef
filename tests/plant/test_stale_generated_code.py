"""Stale or hand-edited generated code is refused where the plant loads it, in the tree the code
is imported from: each case runs in a subprocess on a temporary copy of the checkout put first
on ``PYTHONPATH`` (the way a second checkout is used beside an editable install)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import mcttool
from mcttool.plant.backends import generated_dir, variants, verify_generated

ROOT = Path(mcttool.__file__).resolve().parents[1]
needs_checkout = pytest.mark.skipif(not (ROOT / "derivation" / "codegen.py").is_file(),
                                    reason="needs a source checkout (derivation/ beside mcttool/)")


def _copy_checkout(dest: Path) -> Path:
    """The parts of the checkout that ``import mcttool`` uses, copied to ``dest``."""
    skip = shutil.ignore_patterns("__pycache__", "*.pyc")
    for sub in ("mcttool", "derivation", "generated"):
        shutil.copytree(ROOT / sub, dest / sub, ignore=skip)
    shutil.copy(ROOT / "pyproject.toml", dest / "pyproject.toml")
    return dest


def _run(tree: Path, code: str, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tree), MCTTOOL_CACHE=str(tree / "cache"))
    cmd = [sys.executable, "-c", code, *args] if code else [sys.executable, *args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)


LOAD = ("import sys\nfrom mcttool.plant import Plant\n"
        "Plant(cable=sys.argv[1], backend=sys.argv[2])\nprint('loaded')")


def _refusal(proc) -> str:
    assert proc.returncode != 0, proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("mcttool.plant.backends.StaleGeneratedCode: "), proc.stderr[-2000:]
    assert "run `mcttool regen`" in last
    return last


def test_the_real_tree_passes():
    for name in variants():
        verify_generated(name)           # raises StaleGeneratedCode otherwise


@needs_checkout
def test_a_copy_of_the_checkout_is_imported_whole_and_passes(tmp_path):
    tree = _copy_checkout(tmp_path)
    proc = _run(tree, "from mcttool.plant.backends import generated_dir, variants, "
                      "verify_generated\nimport mcttool.derivation as d\n"
                      "[verify_generated(v) for v in variants()]\n"
                      "print(generated_dir()); print(d.__file__)")
    assert proc.returncode == 0, proc.stderr
    gen, deriv = proc.stdout.split()
    assert Path(gen) == tree / "generated"
    assert Path(deriv) == tree / "derivation" / "__init__.py"
    assert generated_dir() != tree / "generated"          # this process: the installed tree


@needs_checkout
@pytest.mark.parametrize("cable, backend, edited", [
    ("quasi_static", "c", "mct_quasi_static.c"),
    ("lumped", "c", "mct_lumped.h"),
    ("quasi_static", "casadi", "plant_quasi_static_casadi.py"),
    ("quasi_static_n20", "c", "quasi_static_n20/mct_quasi_static.c"),
])
def test_edited_generated_code_is_refused(tmp_path, cable, backend, edited):
    tree = _copy_checkout(tmp_path)
    target = tree / "generated" / edited
    comment = "# tuned\n" if edited.endswith(".py") else "/* tuned */\n"
    target.write_text(target.read_text() + comment)
    last = _refusal(_run(tree, LOAD, cable, backend))
    assert str(target) in last and "differs from the code generated" in last
    assert not (tree / "cache").exists() or not list((tree / "cache").glob("*.so"))


@needs_checkout
def test_generated_code_of_another_derivation_is_refused(tmp_path):
    tree = _copy_checkout(tmp_path)
    cable_py = tree / "derivation" / "cable.py"
    cable_py.write_text(cable_py.read_text() + "\n# a changed derivation\n")
    last = _refusal(_run(tree, LOAD, "quasi_static", "casadi"))
    assert str(tree / "generated") in last and "another version of the derivation" in last


@needs_checkout
@pytest.mark.slow
def test_regen_check_checks_and_names_the_imported_tree(tmp_path):
    """`mcttool regen --check` run with the copy on PYTHONPATH checks the copy's generated/
    against the copy's derivation/, and says so."""
    tree = _copy_checkout(tmp_path)
    target = tree / "generated" / "mct_quasi_static.h"
    target.write_text(target.read_text() + "\n")
    proc = _run(tree, "", "-m", "mcttool.cli", "regen", "--check", "--json")
    assert proc.returncode == 1, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["stale"] == ["mct_quasi_static.h"]
    assert Path(report["generated"]) == tree / "generated"
    assert Path(report["derivation"]) == tree / "derivation"
