"""Building and packaging the compiled plant: cache invalidation, the missing-compiler
fallback, and an installed wheel carrying its generated code and derivation."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from mcttool.plant import backends


def test_library_name_changes_with_the_generated_source(tmp_path, monkeypatch):
    before, _, _ = backends.library_path("quasi_static")
    copy = tmp_path / "generated"
    shutil.copytree(backends.generated_dir(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    src = copy / "mct_quasi_static.c"
    src.write_text(src.read_text() + "\n/* changed */\n")
    monkeypatch.setattr(backends, "generated_dir", lambda: copy)
    after, _, _ = backends.library_path("quasi_static")
    assert after != before and after.parent == before.parent


def test_missing_compiler_is_reported_and_auto_falls_back_to_casadi(monkeypatch, capsys):
    monkeypatch.setattr(backends, "c_compiler", lambda: None)
    with pytest.raises(RuntimeError, match="no C compiler found"):
        backends.compile_library("quasi_static")
    be = backends.get_backend.__wrapped__("quasi_static", "auto")
    assert be.name == "casadi"
    assert "falling back to CasADi" in capsys.readouterr().err


def test_wheel_ships_generated_code_and_derivation(tmp_path):
    root = backends.generated_dir().parent
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                           "--no-build-isolation", "-q", "-w", str(tmp_path), str(root)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    wheel = next(tmp_path.glob("mcttool-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("mcttool/generated/manifest.json", "mcttool/generated/mct_lumped.c",
                   "mcttool/generated/mct_quasi_static.h",
                   "mcttool/generated/plant_lumped_casadi.py",
                   "mcttool/derivation/model.py", "mcttool/derivation/codegen.py",
                   "mcttool/_native/mct_driver.c", "mcttool/data/rotor_curves.json"):
        assert needed in names, needed


def test_build_compiles_into_the_cache_and_reuses_it(capsys):
    """``mcttool build`` leaves the libraries the plant and the MPC load in the cache; a second
    build finds them and rewrites nothing."""
    import json

    from mcttool.cli import main
    from mcttool.control import kernels

    assert main(["build", "--json"]) == 0
    first = {r["name"]: r for r in json.loads(capsys.readouterr().out)["libraries"]}
    assert set(first) == {"lumped", "quasi_static", "mpc_kernels"}
    for cable in ("lumped", "quasi_static"):
        path = backends.library_path(cable, backends.c_compiler())[0]
        assert first[cable]["path"] == str(path)
    assert first["mpc_kernels"]["path"] == str(kernels.library_file())
    stamps = {n: Path(r["path"]).stat().st_mtime_ns for n, r in first.items()}
    assert main(["build", "--json"]) == 0
    again = {r["name"]: r for r in json.loads(capsys.readouterr().out)["libraries"]}
    assert {n: Path(r["path"]).stat().st_mtime_ns for n, r in again.items()} == stamps


def test_build_without_a_compiler_says_so_in_one_line(monkeypatch, capsys):
    from mcttool.cli import main

    monkeypatch.setattr(backends, "c_compiler", lambda: None)
    assert main(["build", "--cable", "quasi_static"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler found" in err[0]
