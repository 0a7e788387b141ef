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
    from mcttool.ocean import gp_components

    assert main(["build", "--json"]) == 0
    first = {r["name"]: r for r in json.loads(capsys.readouterr().out)["libraries"]}
    assert set(first) == {"lumped", "quasi_static", "mpc_kernels", "speed_quantiles"}
    for cable in ("lumped", "quasi_static"):
        path = backends.library_path(cable, backends.c_compiler())[0]
        assert first[cable]["path"] == str(path)
    assert first["mpc_kernels"]["path"] == str(kernels.library_file())
    assert first["speed_quantiles"]["path"] == str(gp_components.quantile_library_file())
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


def test_instruction_set_flags_follow_mcttool_simd_and_key_the_cache(monkeypatch, capsys):
    """``MCTTOOL_SIMD=baseline`` compiles for the compiler's default target; ``auto`` adds AVX2
    only where the CPU has it; the flags are part of every library's name, so the two builds
    never share a cache file; a bad value is one line naming the allowed ones."""
    from mcttool.cli import main
    from mcttool.control import kernels

    monkeypatch.setenv("MCTTOOL_SIMD", "baseline")
    assert backends.cflags() == backends.CFLAGS
    def paths():
        return (backends.library_path("lumped")[0],
                backends.kernel_library_path(kernels._SOURCE, "mpc_kernels", "cc")[0])

    base = paths()
    monkeypatch.setattr(backends, "cpu_has_avx2", lambda: True)
    assert backends.cflags() == backends.CFLAGS
    monkeypatch.setenv("MCTTOOL_SIMD", "auto")
    assert backends.cflags() == backends.CFLAGS + ("-mavx2",)
    wide = paths()
    assert wide[0] != base[0] and wide[1] != base[1]
    monkeypatch.setattr(backends, "cpu_has_avx2", lambda: False)
    assert backends.cflags() == backends.CFLAGS
    monkeypatch.setenv("MCTTOOL_SIMD", "avx512")
    with pytest.raises(ValueError, match=r"^MCTTOOL_SIMD='avx512' must be one of auto, baseline$"):
        backends.cflags()
    assert main(["build", "--cable", "quasi_static"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "MCTTOOL_SIMD='avx512'" in err[0]


@pytest.mark.slow
def test_the_avx2_driver_gives_the_baseline_results_to_round_off(monkeypatch):
    """The driver built for AVX2 (four wave components per register) and for the baseline (two)
    differ only in the order of the sums over components: 2 s steps of the lumped plant in the
    study's sea agree to round-off (one step: over many the plant's dynamics amplify the last
bits), and calm water's exactly."""
    if not backends.cpu_has_avx2() or backends.c_compiler() is None:
        pytest.skip("needs an x86-64 CPU with AVX2 and a C compiler")
    import numpy as np

    from mcttool.plant import Plant
    from mcttool.plant.environment import ProfileEnvironment
    from mcttool.plant.trim import trim_point
    from mcttool.sim.sea_states import sea_schedule

    trim = trim_point(1.6, depth=50.0)
    sea = sea_schedule("series", seed=0).at(0.0)
    envs = {"sea": ProfileEnvironment.linear(trim.e_eq, 50.0, sea=sea),
            "calm": ProfileEnvironment.linear(trim.e_eq, 50.0)}
    got = {}
    for simd in ("baseline", "auto"):
        monkeypatch.setenv("MCTTOOL_SIMD", simd)
        backends.get_backend.cache_clear()
        try:
            plant = Plant(trim.params, cable="lumped", backend="c")
        finally:
            backends.get_backend.cache_clear()
        got[simd] = plant.backend.lib._name
        for name, env in envs.items():
            x = plant.expand_state(trim.x_eq, trim.e_eq)
            got[simd, name] = plant.step(x, trim.u_eq, env, 2.0, t=200.0)
    assert got["baseline"] != got["auto"]                                  # two libraries
    scale = np.maximum(np.abs(got["baseline", "sea"]), 1e-3)
    diff = np.abs(got["auto", "sea"] - got["baseline", "sea"]) / scale
    assert diff.max() < 1e-12, diff.max()
    np.testing.assert_array_equal(got["auto", "calm"], got["baseline", "calm"])
    assert np.linalg.norm(got["auto", "sea"] - got["auto", "calm"]) > 1e-3   # the sea acts
