"""The three evaluation backends of the generated plant: compiled C, CasADi and SymPy lambdify.

* ``"c"`` compiles the variant's generated C (``generated/mct_<cable>.c``) with the hand-written
  integration driver (``mcttool/_native/mct_driver.c``) using the system C compiler, once, into
  a cache folder (``$MCTTOOL_CACHE`` or ``~/.cache/mcttool``), rebuilt when any source changes;
  called through ctypes on contiguous float64 arrays.
* ``"casadi"`` imports the generated CasADi module and calls its SX functions.
* ``"lambdify"`` evaluates the SymPy derivation directly (slow to build, the reference for the
  cross-backend tests); it provides ``f``, ``outputs`` and ``residual`` but no Jacobians.

All three share one interface (:class:`Backend`), with arguments ``x, [n,] u, e, p`` as numpy
arrays and the Jacobians returned dense.

A cable *variant* (``manifest()["variants"]``: ``lumped``, ``quasi_static``, and finer ones such
as ``quasi_static_n20``) is a cable *kind* (``lumped`` or ``quasi_static``) at a number of
elements. Before any backend uses a variant's files it checks that they are the ones the
derivation beside them generates (:func:`verify_generated`), so hand-edited or stale generated
code is refused where it is loaded.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import importlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from mcttool.cache import cache_root

#: Cable kinds; every generated variant is one of them at some number of elements.
CABLES = ("lumped", "quasi_static")
BACKENDS = ("c", "casadi", "lambdify")
#: Flags of every compiled library (the plant drivers and the MPC kernels); :func:`cflags` adds
#: the instruction set. ``-std=c99`` keeps ``a * b + c`` unfused (no FMA contraction), so a
#: wider instruction set changes no operation's rounding.
CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c99")
#: ``MCTTOOL_SIMD``: ``auto`` (default) compiles for AVX2 on an x86-64 CPU that has it (the
#: wave sums then take four components per register instead of two); ``baseline`` for the
#: compiler's default target (SSE2 on x86-64).
SIMD_CHOICES = ("auto", "baseline")
REGEN_HINT = "run `mcttool regen` to regenerate it from derivation/"


class StaleGeneratedCode(RuntimeError):
    """Generated code that does not match the derivation it is loaded with (or was edited)."""


def variants() -> tuple[str, ...]:
    """Names of the generated cable variants."""
    return tuple(manifest()["variants"])


def variant_info(cable: str) -> dict:
    """The manifest entry of a cable variant (kind, sizes, files, ``n_cable``)."""
    _check_cable(cable)
    info = dict(manifest()["variants"][cable])
    info.setdefault("kind", cable)
    return info


def variant_for(kind: str, n_cable: int) -> str:
    """Name of the generated variant of cable ``kind`` with ``n_cable`` elements.

    Raises
    ------
    ValueError
        No such variant was generated (naming the element counts that were).
    """
    found = [v for v in variants() if variant_info(v)["kind"] == kind
             and variant_info(v)["n_cable"] == n_cable]
    if not found:
        have = sorted({variant_info(v)["n_cable"] for v in variants()
                       if variant_info(v)["kind"] == kind})
        raise ValueError(f"n_cable = {n_cable} has no generated {kind} cable (generated: "
                         f"{have} elements); add it to derivation.codegen.VARIANTS and run "
                         "`mcttool regen`")
    return found[0]


def _check_cable(cable: str) -> None:
    names = variants()
    if cable not in names:
        raise ValueError(f"cable {cable!r} must be one of {names}")


def generated_dir() -> Path:
    """Folder of the generated code (the ``mcttool.generated`` package).

    Before the first ``mcttool regen`` of a source checkout the package has no ``__init__.py``
    yet; the folder beside ``mcttool/`` is used then.
    """
    try:
        return Path(str(resources.files("mcttool.generated")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "generated"


@lru_cache(maxsize=None)
def manifest() -> dict:
    """The generated code's manifest (symbol order, sizes, source hash)."""
    path = generated_dir() / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `mcttool regen`")
    return json.loads(path.read_text())


@lru_cache(maxsize=None)
def verify_generated(cable: str) -> None:
    """Refuse a variant's generated files unless they are what the derivation generates.

    Two checks, once per process and variant: the manifest's source hash equals the hash of
    the derivation imported beside the generated code (:func:`mcttool.derivation.provenance.
    source_hash`), and each of the variant's files hashes to what the manifest recorded when
    ``mcttool regen`` wrote it.

    Raises
    ------
    StaleGeneratedCode
        One line naming the file (or the derivation) and the command that fixes it.
    """
    from mcttool.derivation import provenance

    gen = generated_dir()
    man = manifest()
    if man.get("source_sha256") != provenance.source_hash():
        raise StaleGeneratedCode(
            f"{gen} was generated from another version of the derivation than "
            f"{Path(provenance.__file__).parent}; {REGEN_HINT}")
    hashes = man.get("file_sha256")
    if not hashes:
        raise StaleGeneratedCode(f"{gen / 'manifest.json'} records no file hashes; {REGEN_HINT}")
    for rel in man["variants"][cable]["files"]:
        path = gen / rel
        if not path.is_file():
            raise StaleGeneratedCode(f"{path} is missing; {REGEN_HINT}")
        if provenance.file_hash(path.read_bytes()) != hashes.get(rel):
            raise StaleGeneratedCode(f"{path} differs from the code generated from derivation/ "
                                     f"(edited by hand?); {REGEN_HINT}")


def _f64(a, n: int, name: str) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
    if arr.shape[0] != n:
        raise ValueError(f"{name} has {arr.shape[0]} entries, expected {n}")
    return arr


# ---------------------------------------------------------------------------------------------
class Backend:
    """Common interface; sizes from the manifest."""

    name = "?"

    def __init__(self, cable: str):
        info = variant_info(cable)
        verify_generated(cable)
        self.cable = cable
        self.kind = info["kind"]
        self.n_cable = info["n_cable"]
        self.nx = info["nx"]
        self.nn = info["nn"]
        self.np = len(manifest()["inputs"]["p"])
        self.ny = len(manifest()["outputs"])

    def _args(self, x, n, u, e, p):
        out = [_f64(x, self.nx, "x")]
        if self.kind == "quasi_static":
            out.append(_f64(n, self.nn, "n"))
        out += [_f64(u, 3, "u"), _f64(e, 3, "e"), _f64(p, self.np, "p")]
        return out


# ---------------------------------------------------------------------------------------------
def c_compiler() -> str | None:
    """The C compiler to use (``$CC``, cc, gcc or clang), or None when there is none."""
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


def cflags() -> tuple[str, ...]:
    """:data:`CFLAGS` and the instruction-set flags :data:`SIMD_CHOICES` selects. They are
    part of every library's cache key, so a machine without AVX2 sharing the cache builds its
    own baseline library.

    Raises
    ------
    ValueError
        ``MCTTOOL_SIMD`` is not one of :data:`SIMD_CHOICES`.
    """
    choice = os.environ.get("MCTTOOL_SIMD", "auto")
    if choice not in SIMD_CHOICES:
        raise ValueError(f"MCTTOOL_SIMD={choice!r} must be one of {', '.join(SIMD_CHOICES)}")
    return CFLAGS + (("-mavx2",) if choice == "auto" and cpu_has_avx2() else ())


@lru_cache(maxsize=1)
def cpu_has_avx2() -> bool:
    """Whether this is an x86-64 CPU with AVX2 (Linux: the ``flags`` of ``/proc/cpuinfo``;
    elsewhere False, the baseline)."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return any("avx2" in line.partition(":")[2].split()
               for line in text.splitlines() if line.startswith("flags"))


def build_shared_library(lib: Path, cmd: list[str], what: str) -> Path:
    """Run the compiler command ``cmd`` (ending in ``-o``; the output path is appended) into
    ``lib`` once.

    A lock file serialises concurrent builds (pytest-xdist workers); the library is written
    under a temporary name and renamed, so a file that exists is complete.
    """
    lib.parent.mkdir(parents=True, exist_ok=True)
    if lib.is_file():
        return lib
    with open(lib.parent / f".lock_{lib.stem}", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if lib.is_file():
            return lib
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            out = Path(tmp) / lib.name
            proc = subprocess.run([*cmd, str(out), "-lm"], capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"compiling {what} failed:\n{' '.join(cmd)}\n"
                                   f"{proc.stderr[-4000:]}")
            os.replace(out, lib)
    return lib


def kernel_library_path(source: str, stem: str, cc: str) -> tuple[Path, Path]:
    """(cache path, source path) of a hand-written kernel ``mcttool/<source>`` compiled by
    ``cc``: named ``lib<stem>_<hash>.so`` by a hash of the source and the flags."""
    src = Path(str(resources.files("mcttool").joinpath(source)))
    h = hashlib.sha256(src.read_bytes())
    h.update(" ".join((cc, *cflags())).encode())
    return cache_root() / f"lib{stem}_{h.hexdigest()[:16]}.so", src


def load_kernel(source: str, stem: str, what: str, env_var: str):
    """The compiled kernel ``mcttool/<source>`` (a ``ctypes.CDLL``, compiled into the cache if
    needed), or None when there is no C compiler, the compilation fails (with a warning) or
    the environment variable ``env_var`` is ``numpy`` (the caller's numpy twin then runs)."""
    import warnings

    if os.environ.get(env_var, "") == "numpy":
        return None
    cc = c_compiler()
    if cc is None:
        return None
    lib, src = kernel_library_path(source, stem, cc)
    try:
        return ctypes.CDLL(str(build_shared_library(lib, [cc, *cflags(), str(src), "-o"], what)))
    except (RuntimeError, OSError) as exc:     # a broken toolchain: the numpy twin still works
        warnings.warn(f"{what} not compiled ({exc}); using the numpy twin", RuntimeWarning,
                      stacklevel=3)
        return None


def library_path(cable: str, cc: str = "cc"):
    """Cache path of the compiled library: named by a hash of every source and the flags, so a
    changed source (a regeneration) builds a new library instead of reusing a stale one."""
    gen = generated_dir()
    info = variant_info(cable)
    src = gen / info["sources"]["c"]
    hdr = gen / info["sources"]["h"]
    drv = Path(str(resources.files("mcttool").joinpath("_native/mct_driver.c")))
    macro = "-DMCT_LUMPED" if info["kind"] == "lumped" else "-DMCT_QS"
    h = hashlib.sha256()
    for f in (src, hdr, drv):
        h.update(f.read_bytes())
    h.update(" ".join((cc, macro, *cflags())).encode())
    return cache_root() / f"libmct_{cable}_{h.hexdigest()[:16]}.so", (src, drv), macro


def compile_library(cable: str) -> Path:
    """Compile (or reuse) the shared library for a cable variant; returns its path.

    Raises
    ------
    RuntimeError
        No C compiler on the machine, or the compilation failed (with its output).
    """
    verify_generated(cable)
    cc = c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC, or install gcc); "
                           "use backend='casadi' instead")
    lib, (src, drv), macro = library_path(cable, cc)
    cmd = [cc, *cflags(), macro, f"-I{src.parent}", str(src), str(drv), "-o"]
    return build_shared_library(lib, cmd, f"the {cable} plant")


_dptr = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_dptr)


class CBackend(Backend):
    """Compiled C through ctypes."""

    name = "c"

    def __init__(self, cable: str):
        super().__init__(cable)
        self.lib = ctypes.CDLL(str(compile_library(cable)))
        pre = f"mct_{self.kind}"
        self._f = getattr(self.lib, f"{pre}_f")
        self._jac = getattr(self.lib, f"{pre}_jac")
        self._out = getattr(self.lib, f"{pre}_outputs")
        for fn in (self._f, self._jac, self._out):
            fn.restype = ctypes.c_int
        if self.kind == "quasi_static":
            self._res = self.lib.mct_quasi_static_residual
            self._res.restype = ctypes.c_int
            for name in ("mct_qs_solve_nodes", "mct_qs_f", "mct_qs_jac", "mct_qs_rk4",
                         "mct_qs_outputs"):
                getattr(self.lib, name).restype = ctypes.c_int
        else:
            self.lib.mct_lumped_rk4.restype = ctypes.c_int
            self.lib.mct_lumped_ros2.restype = ctypes.c_int

    @staticmethod
    def _ok(rc: int, what: str) -> None:
        if rc != 0:
            raise RuntimeError(f"{what} failed in the compiled plant (code {rc}: singular mass "
                               "matrix or non-finite value)")

    def f(self, x, u, e, p, n=None):
        args = self._args(x, n, u, e, p)
        out = np.empty(self.nx)
        self._ok(self._f(*map(_ptr, args), _ptr(out)), "f")
        return out

    def jac(self, x, u, e, p, n=None):
        args = self._args(x, n, u, e, p)
        xdot = np.empty(self.nx)
        fx = np.empty((self.nx, self.nx))
        fu = np.empty((self.nx, 3))
        fe = np.empty((self.nx, 3))
        extra = []
        if self.kind == "quasi_static":
            fn = np.empty((self.nx, self.nn))
            extra = [_ptr(fn)]
        self._ok(self._jac(*map(_ptr, args), _ptr(xdot), _ptr(fx), _ptr(fu), _ptr(fe), *extra),
                 "jac")
        res = {"xdot": xdot, "f_x": fx, "f_u": fu, "f_e": fe}
        if extra:
            res["f_n"] = fn
        return res

    def outputs(self, x, u, e, p, n=None):
        args = self._args(x, n, u, e, p)
        y = np.empty(self.ny)
        self._ok(self._out(*map(_ptr, args), _ptr(y)), "outputs")
        return y

    def residual(self, x, n, e, p):
        x, n, e, p = (_f64(x, self.nx, "x"), _f64(n, self.nn, "n"), _f64(e, 3, "e"),
                      _f64(p, self.np, "p"))
        r = np.empty(self.nn)
        rn = np.empty((self.nn, self.nn))
        rx = np.empty((self.nn, self.nx))
        re = np.empty((self.nn, 3))
        self._ok(self._res(_ptr(x), _ptr(n), _ptr(e), _ptr(p), _ptr(r), _ptr(rn), _ptr(rx),
                           _ptr(re)), "residual")
        return {"r": r, "r_n": rn, "r_x": rx, "r_e": re}


# ---------------------------------------------------------------------------------------------
class CasadiBackend(Backend):
    """The generated CasADi SX functions."""

    name = "casadi"

    def __init__(self, cable: str):
        super().__init__(cable)
        module = importlib.import_module(f"mcttool.generated.plant_{cable}_casadi")
        self.funcs = module.build()
        self._f_buffer = None

    def _call(self, name, args):
        res = self.funcs[name].call([np.asarray(a) for a in args])
        return [np.asarray(r) for r in res]

    def f(self, x, u, e, p, n=None):
        # The buffer interface avoids CasADi's per-call conversion of the arguments.
        args = self._args(x, n, u, e, p)
        if self._f_buffer is None:
            self._f_buffer = self.funcs["f"].buffer()
        buf, evaluate = self._f_buffer
        for i, a in enumerate(args):
            buf.set_arg(i, memoryview(a))
        out = np.empty(self.nx)
        buf.set_res(0, memoryview(out))
        evaluate()
        return out

    def jac(self, x, u, e, p, n=None):
        res = self._call("jac", self._args(x, n, u, e, p))
        out = dict(zip(self.funcs["jac"].name_out(), res))
        out["xdot"] = out["xdot"].reshape(-1)
        return out

    def outputs(self, x, u, e, p, n=None):
        return self._call("outputs", self._args(x, n, u, e, p))[0].reshape(-1)

    def residual(self, x, n, e, p):
        res = dict(zip(self.funcs["residual"].name_out(), self._call("residual", [x, n, e, p])))
        res["r"] = res["r"].reshape(-1)
        return res


# ---------------------------------------------------------------------------------------------
class LambdifyBackend(Backend):
    """SymPy lambdify of the derivation itself (reference backend, no Jacobians)."""

    name = "lambdify"

    def __init__(self, cable: str):
        super().__init__(cable)
        import sympy as sp

        from mcttool.derivation.model import build_model

        model = build_model(self.kind, self.n_cable)
        args = list(model.inputs().values())
        self._M = sp.lambdify(args, model.M, modules="numpy", cse=True)
        self._b = sp.lambdify(args, model.b, modules="numpy", cse=True)
        self._rest = sp.lambdify(args, model.rest, modules="numpy", cse=True)
        self._y = sp.lambdify(args, model.outputs, modules="numpy", cse=True)
        if self.kind == "quasi_static":
            self._r = sp.lambdify([model.x, model.n, model.S.e, model.S.p], model.residual,
                                  modules="numpy", cse=True)

    def f(self, x, u, e, p, n=None):
        args = [a.reshape(-1) for a in self._args(x, n, u, e, p)]
        M = np.asarray(self._M(*args), dtype=float)
        b = np.asarray(self._b(*args), dtype=float).reshape(-1)
        rest = np.asarray(self._rest(*args), dtype=float).reshape(-1)
        return np.concatenate([np.linalg.solve(M, b), rest])

    def jac(self, x, u, e, p, n=None):
        raise NotImplementedError("the lambdify backend evaluates f only; use 'c' or 'casadi'")

    def outputs(self, x, u, e, p, n=None):
        args = [a.reshape(-1) for a in self._args(x, n, u, e, p)]
        return np.asarray(self._y(*args), dtype=float).reshape(-1)

    def residual(self, x, n, e, p):
        args = [np.asarray(a, float).reshape(-1) for a in (x, n, e, p)]
        return {"r": np.asarray(self._r(*args), dtype=float).reshape(-1)}


@lru_cache(maxsize=None)
def get_backend(cable: str, name: str = "auto") -> Backend:
    """A (cached) backend instance.

    Parameters
    ----------
    cable : str
        A generated variant (:func:`variants`): ``"lumped"``, ``"quasi_static"``, ...
    name : {"auto", "c", "casadi", "lambdify"}
        ``auto`` is the compiled C, falling back to CasADi (with a warning on stderr) when no C
        compiler is available.
    """
    _check_cable(cable)
    if name == "auto":
        try:
            return CBackend(cable)
        except StaleGeneratedCode:
            raise
        except RuntimeError as exc:
            print(f"mcttool: compiled plant unavailable ({exc}); falling back to CasADi",
                  file=sys.stderr)
            return CasadiBackend(cable)
    classes = {"c": CBackend, "casadi": CasadiBackend, "lambdify": LambdifyBackend}
    if name not in classes:
        raise ValueError(f"backend {name!r} must be one of {('auto', *BACKENDS)}")
    return classes[name](cable)
