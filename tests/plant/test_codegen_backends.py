"""Generated code against the derivation: lambdify, CasADi and compiled C agree; Jacobians
agree with central finite differences; ``regen --check`` detects a stale file."""

import dataclasses
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mcttool.plant.backends import generated_dir, get_backend
from mcttool.params import LOAD_SWITCHES, OPERATING_FIELDS, STRUCTURAL_FIELDS, SWITCHES, Params

CABLES = ("quasi_static", "lumped")
ANCHOR = np.array([0.0, 0.0, 325.0])
TOP = np.array([544.0, 1.7, 53.0])


def random_params(rng) -> np.ndarray:
    """The as-coded set with every physical number perturbed by up to 10 % and random switches."""
    base = Params.preset("as_coded")
    changes = {}
    for f in dataclasses.fields(Params):
        v = getattr(base, f.name)
        if f.name in STRUCTURAL_FIELDS or f.name in LOAD_SWITCHES or f.name in OPERATING_FIELDS:
            continue
        if f.name in SWITCHES:
            changes[f.name] = float(rng.integers(0, 2))
        elif isinstance(v, tuple):
            changes[f.name] = tuple(c * (1 + 0.02 * rng.standard_normal()) for c in v)
        elif f.name not in ("lam_min", "lam_max", "lam_c", "lam_s"):
            changes[f.name] = v * (1 + 0.1 * (rng.random() - 0.5))
    return base.replace(**changes).to_vector()


def random_point(rng, cable):
    """Random state (near operation), nodes, inputs, environment."""
    x = np.array([0.3, 0.1, -0.2, 0.02, 1.6, 0.01, -0.02, 555.0, 1.7, 50.0, 0.05, 0.03, 3.14])
    x = x + rng.normal(0, 1, 13) * np.array([0.2, 0.1, 0.1, 0.02, 0.3, 0.02, 0.02, 3, 3, 5,
                                              0.05, 0.05, 0.1])
    nodes = np.ravel([ANCHOR + (TOP - ANCHOR) * k / 5 + rng.normal(0, 3, 3) for k in range(1, 5)])
    u = np.array([rng.random(), rng.random(), -2.5e5 * rng.random()])
    e = np.array([0.5 + 1.5 * rng.random(), rng.normal(0, 0.004), rng.normal(0, 0.3)])
    if cable == "lumped":
        return np.concatenate([x, nodes, rng.normal(0, 0.3, 12)]), None, u, e
    return x, nodes, u, e


@pytest.fixture(scope="module", params=CABLES)
def backends(request):
    cable = request.param
    return cable, {name: get_backend(cable, name) for name in ("c", "casadi", "lambdify")}


def test_three_backends_agree(backends):
    cable, be = backends
    rng = np.random.default_rng(1)
    for _ in range(20):
        p = random_params(rng)
        x, n, u, e = random_point(rng, cable)
        ref = be["lambdify"].f(x, u, e, p, n=n)
        scale = np.abs(ref) + 1e-9 * np.abs(ref).max()
        for name in ("c", "casadi"):
            got = be[name].f(x, u, e, p, n=n)
            assert np.max(np.abs(got - ref) / scale) < 1e-10, name
        y_ref = be["lambdify"].outputs(x, u, e, p, n=n)
        for name in ("c", "casadi"):
            y = be[name].outputs(x, u, e, p, n=n)
            np.testing.assert_allclose(y, y_ref, rtol=1e-10, atol=1e-9)
        if cable == "quasi_static":
            r_ref = be["lambdify"].residual(x, n, e, p)["r"]
            for name in ("c", "casadi"):
                np.testing.assert_allclose(be[name].residual(x, n, e, p)["r"], r_ref,
                                           rtol=1e-10, atol=1e-6)


def _central_fd(fun, z, rel=2e-6):
    """Fourth-order central differences (-f(+2h) + 8 f(+h) - 8 f(-h) + f(-2h)) / 12h, and the
    rounding-noise level of each entry (machine epsilon times the values, over h)."""
    cols, noise = [], []
    for j in range(z.size):
        h = rel * max(1.0, abs(z[j]))
        dz = np.zeros_like(z)
        dz[j] = h
        f2p, f1p, f1m, f2m = fun(z + 2 * dz), fun(z + dz), fun(z - dz), fun(z - 2 * dz)
        cols.append((-f2p + 8 * f1p - 8 * f1m + f2m) / (12 * h))
        mag = np.abs(f2p) + 8 * np.abs(f1p) + 8 * np.abs(f1m) + np.abs(f2m)
        noise.append(np.finfo(float).eps * mag / (12 * h))
    return np.array(cols).T, np.array(noise).T


def _assert_jac(J, fd, what):
    """|J - FD| within 1e-6 of each row's scale, plus the FD rounding noise (which dominates
    only where the true derivative is zero)."""
    J_fd, noise = fd
    scale = np.abs(J_fd).max(axis=1, keepdims=True)
    excess = np.abs(J - J_fd) - 100 * noise
    rel = excess / np.maximum(scale, 1e-300)
    assert (excess <= 1e-6 * scale).all(), f"{what}: max relative error {rel.max():.2e}"


@pytest.mark.parametrize("name", ["c", "casadi"])
def test_jacobians_match_finite_differences(backends, name):
    cable, be = backends
    b = be[name]
    rng = np.random.default_rng(2)
    for _ in range(3):
        p = random_params(rng)
        x, n, u, e = random_point(rng, cable)
        J = b.jac(x, u, e, p, n=n)
        np.testing.assert_allclose(J["xdot"], b.f(x, u, e, p, n=n), rtol=1e-12, atol=1e-12)
        _assert_jac(J["f_x"], _central_fd(lambda z: b.f(z, u, e, p, n=n), x), "f_x")
        _assert_jac(J["f_u"], _central_fd(lambda z: b.f(x, z, e, p, n=n), u), "f_u")
        _assert_jac(J["f_e"], _central_fd(lambda z: b.f(x, u, z, p, n=n), e), "f_e")
        if cable == "quasi_static":
            _assert_jac(J["f_n"], _central_fd(lambda z: b.f(x, u, e, p, n=z), n), "f_n")
            R = b.residual(x, n, e, p)
            _assert_jac(R["r_n"], _central_fd(lambda z: b.residual(x, z, e, p)["r"], n), "r_n")
            _assert_jac(R["r_x"], _central_fd(lambda z: b.residual(z, n, e, p)["r"], x), "r_x")
            _assert_jac(R["r_e"], _central_fd(lambda z: b.residual(x, n, z, p)["r"], e), "r_e")


@pytest.mark.slow
def test_regen_check_names_a_stale_file(tmp_path):
    """`mcttool regen --check` on a copy of generated/ with one file edited: exit 1, and only
    that file is named, so every other committed file matches the derivation."""
    out = tmp_path / "generated"
    shutil.copytree(generated_dir(), out, ignore=shutil.ignore_patterns("__pycache__"))
    target = out / "mct_lumped.h"
    target.write_text(target.read_text().replace("#define", "#define  ", 1))
    proc = subprocess.run([sys.executable, "-m", "mcttool.cli", "regen", "--check", "--json",
                           "--out", str(out)], capture_output=True, text=True,
                          env=dict(os.environ))
    assert proc.returncode == 1, proc.stderr
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["stale"] == ["mct_lumped.h"]


def test_generated_files_carry_banner_and_manifest():
    gen = generated_dir()
    manifest = json.loads((gen / "manifest.json").read_text())
    from mcttool.derivation.codegen import source_hash

    assert manifest["source_sha256"] == source_hash()
    assert manifest["inputs"]["p"] == list(__import__("mcttool.params", fromlist=["x"]).param_names())
    for variant in manifest["variants"].values():
        for name in variant["files"]:
            head = (gen / name).read_text()[:200]
            assert "DO NOT EDIT" in head, name
