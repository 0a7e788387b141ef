"""Spatio-temporal Gaussian process of the current speed over (time, depth).

Model (paper eqs. GP, GP_mean, GP_covariance: ``e = f(eta) + eps``)::

    speed(t, z) = mu(z) + sigma(z) * (f(t, z) + eps(t, z))
    f   ~ GP(0, k_t(t - t') k_z(z - z'))                 the predictable signal
    eps ~ GP(0, delta(t - t') Omega(z - z'))             turbulence + noise, white in time

``mu(z)`` and ``sigma(z)`` are the time mean and standard deviation of the training data per bin,
so the GP works on standardised anomalies. The time kernel of the signal knows the physics of the
site (see :mod:`mcttool.ocean.synthetic`):

* two Matérn-3/2 terms, one for meanders (2–20 days) and one for sub-inertial, wind-driven
  changes (about a day);
* one damped cosine per tidal constituent (M2, S2, K1, O1), ``cos(2 pi tau / T) exp(-|tau| / l)``,
  with the periods fixed by astronomy and one shared decoherence time;
* a damped cosine at the inertial period ``2 pi / (2 Omega sin(lat))``.

The signal's depth kernel is ``k_z = beta + (1 - beta) Matern52(|dz|; l_z)``. The share ``beta``
is coherent over the whole water column (barotropic tides, jet-wide meanders); the rest has a
finite vertical scale. The 10-minute turbulence of the fact sheet's model (§9.2) decorrelates
within one or two samples, so it sits in ``eps``: white in time, with its own Matérn-5/2 depth
correlation ``Omega = s_turb^2 Matern52(|dz|; l_turb) + s_n^2 I``.

On a regular (time x depth) grid the covariance is ``K_t (x) K_z + I (x) Omega``, a sum of two
Kronecker products. Whitening the depth axis with ``Omega^(-1/2)`` diagonalises it exactly
(Rakitsch et al. 2013, "It is all in the noise"), at the cost of ``O(n_t^3 + n_z^3)`` instead of
``O(n_t^3 n_z^3)``.

``GPSettings.kernel = "two_scale"`` adds a second separable signal term, a local signal with
the turbulence's short depth covariance and its own Matérn-3/2 time scale (eddy passages and
wind bursts act on part of the water column for hours to a day)::

    cov = K_t (x) K_z + (I + K_local) (x) Omega

It is still a sum of two Kronecker products, so whitening time with ``(I + K_local)^(-1/2)`` and
depth with ``Omega^(-1/2)`` keeps inference exact at the same cost. A third term with its own
depth covariance would not be: that needs conjugate gradients and stochastic log-determinants
(GPyTorch's route). ``"separable"`` is the default (see ``docs/theory/ocean_gp.md`` for the
comparison on both kinds of field).

:meth:`SpatioTemporalGP.signal_scale` gives the maximum-likelihood factor ``a`` of the signal
term, ``a K_t (x) K_z + C_t (x) Omega``, on a forecast's conditioning window. The whitened
eigenbasis makes that covariance diagonal, so ``a`` is a one-dimensional search over
``log(a lam mu + 1) + y~^2 / (a lam mu + 1)``. ``GPSettings.adapt_signal_scale`` forecasts with
the signal scaled by it, a variance that changes between periods (off by default).

A fit stores a fingerprint of its training data (:func:`training_fingerprint`). A forecast
conditioned on a field that covers the training period but holds other data, i.e. another
record on the same grid, raises ValueError unless ``allow_other_field=True``.

Inference is exact on the grid. With every cell present, solves and log-determinants use the
two eigendecompositions. Missing cells (NaN, QC-removed) are kept out by preconditioned
conjugate gradients on the observed cells; the matrix-vector product is Kronecker products on
the zero-filled grid, and the full-grid inverse is the preconditioner. Ensembles missing as a
whole need no CG. The Kronecker structure holds on any set of times, so they are removed and
the window's time kernel is built on the remaining (irregular) times. The forecast mean is then
exact. Two parts are approximations when the window has scattered missing cells, both exact
otherwise: the log-determinant in the likelihood, scaled by the observed fraction, and the
forecast std, flagged by ``Forecast.std_exact``. Scattered gaps are also slow: CG takes about
80 iterations per window, so a 30-day fit with 2 % of cells scattered missing runs for
minutes, not seconds. Whole-ensemble and whole-bin gaps cost nothing extra.

Hyperparameters maximise the marginal likelihood of the training record cut into consecutive
windows of ``GPSettings.window_days`` (a block-composite likelihood, exact within every window).
Forecasts condition on the same window length of data before ``t0``. The Matérn and damped
terms make the influence of older data fall off, and forecasting from a finite window is
consistent with the likelihood the hyperparameters maximised.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy.linalg import cholesky, solve_triangular
from scipy.optimize import minimize, minimize_scalar

from mcttool.cache import cache_root, read_json, write_json
from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import TIDES, inertial_period_s

_DAY = 86400.0
# The fingerprint of a fit: a seeded sample of training cells. A conditioning field that covers
# those cells must match most of them to within the shipped fields' storage resolution
# (mcttool.ocean.default_data.STORAGE_RESOLUTION_M_S), so the same record read back from a file,
# or with more cells removed by QC, is still accepted.
FINGERPRINT_CELLS = 256
FINGERPRINT_TOL_M_S = 0.001


def training_fingerprint(field: CurrentField, speed: np.ndarray, depths: np.ndarray) -> dict:
    """A fingerprint of training data: a SHA-256 and a seeded sample of its cells.

    Parameters
    ----------
    field : CurrentField
        The training field (for its start time).
    speed : ndarray (n_t, n_z), m/s
        The training cells the GP models (NaN = missing).
    depths : ndarray (n_z,), m

    Returns
    -------
    dict
        ``start`` (ISO time), ``sha256``, and the sampled cells ``t_s`` (since ``start``),
        ``depth_m``, ``speed_m_s``.
    """
    valid = np.flatnonzero(np.isfinite(speed).ravel())
    idx = np.sort(np.random.default_rng(0).choice(valid, size=min(FINGERPRINT_CELLS, valid.size),
                                                  replace=False))
    it, iz = np.unravel_index(idx, speed.shape)
    digest = hashlib.sha256(np.ascontiguousarray(np.nan_to_num(speed, nan=-1.0)).tobytes())
    return {"start": str(np.datetime_as_string(field.t0)), "sha256": digest.hexdigest(),
            "t_s": field.times_s[it].tolist(), "depth_m": depths[iz].tolist(),
            "speed_m_s": speed[it, iz].tolist()}


@functools.lru_cache(maxsize=1)
def _code_digest() -> bytes:
    """What a hyperparameter search depends on besides its inputs: this module's source and the
    versions of the libraries that compute it."""
    import scipy

    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(f"numpy {np.__version__} scipy {scipy.__version__} torch {torch.__version__}"
             .encode())
    return h.digest()


def _fit_cache_file(gp: "SpatioTemporalGP", ys: np.ndarray, windows) -> Path:
    """The cache file of a search: a hash of the standardised training cells (NaN = missing),
    the grid, the windows, the starting point, the settings that change a search and
    :func:`_code_digest`."""
    h = hashlib.sha256(_code_digest())
    h.update(np.ascontiguousarray(np.nan_to_num(ys, nan=np.inf)).tobytes())
    h.update(np.asarray([gp._dt, gp._inertial_s, *gp._z], dtype=float).tobytes())
    h.update(repr(windows).encode())
    h.update(np.ascontiguousarray(gp.log_theta, dtype=float).tobytes())
    settings = {k: v for k, v in gp.settings.__dict__.items() if k != "fit_cache"}
    h.update(repr(sorted(settings.items())).encode())
    return cache_root() / "gp" / f"fit_{h.hexdigest()[:24]}.json"


def _read_fit(path: Path, n_hyper: int) -> dict | None:
    """A stored search with ``n_hyper`` finite hyperparameters, else None (searched again)."""
    obj = read_json(path)
    try:
        theta = np.asarray(obj["log_theta"], dtype=float)
        ok = theta.shape == (n_hyper,) and np.all(np.isfinite(theta))
        obj["nll"], obj["iterations"] = float(obj["nll"]), int(obj["iterations"])
        obj["status"] = str(obj["status"])
    except (TypeError, KeyError, ValueError):
        return None
    return obj if ok else None


def _check_same_record(fingerprint, field: CurrentField, speed_bins: np.ndarray, bins):
    """Raise ValueError if ``field`` overlaps the fingerprinted training data and differs."""
    offset_s = (np.datetime64(fingerprint["start"]) - field.t0) / np.timedelta64(1, "s")
    t = offset_s + np.asarray(fingerprint["t_s"], float)
    ts = field.times_s
    rows = np.clip(np.searchsorted(ts, t - 1e-3), 0, ts.size - 1)
    cols = np.clip(np.searchsorted(bins, np.asarray(fingerprint["depth_m"], float) - 1e-6), 0,
                   bins.size - 1)
    here = np.abs(ts[rows] - t) < 1e-3
    values = speed_bins[rows[here], cols[here]]
    known = np.isfinite(values)
    diff = np.abs(values[known] - np.asarray(fingerprint["speed_m_s"], float)[here][known])
    n_diff = int(np.sum(diff > FINGERPRINT_TOL_M_S))
    if n_diff > diff.size / 2:
        name = field.ds.attrs.get("name", "observed field")
        raise ValueError(f"{name!r} is not the record this GP was fitted on: {n_diff} of "
                         f"{diff.size} fingerprint cells differ by more than "
                         f"{FINGERPRINT_TOL_M_S:g} m/s (fit the GP on it, or condition on "
                         "another record with allow_other_field=True, `mcttool ocean forecast "
                         "--other-record`)")


@dataclass(frozen=True)
class GPSettings:
    """Settings of :class:`SpatioTemporalGP`.

    Attributes
    ----------
    window_days : float, days
        Length of the likelihood windows and of the conditioning window of a forecast.
    max_iter : int
        L-BFGS-B iterations of the hyperparameter search.
    ftol : float
        L-BFGS-B stops when the relative decrease of the negative log likelihood is below this.
        1e-7 of a ~1e5-nat likelihood is ~0.01 nat, far below the hyperparameters' own
        uncertainty (O(1) nat).
    optimize : bool
        Maximise the marginal likelihood (False keeps the initial hyperparameters).
    cg_tol : float
        Relative residual at which conjugate gradients stop when forecasting and sampling.
    cg_tol_fit : float
        The same inside the likelihood. The gradient uses the envelope theorem, so an error in
        the coefficients changes the likelihood only at second order; 1e-6 is plenty.
    cg_max_iter : int
        Iteration limit of conjugate gradients (exceeding it raises RuntimeError).
    min_valid_fraction : float
        Bins with fewer valid samples than this fraction are left out of the model (their
        depths cannot be forecast; :meth:`SpatioTemporalGP.forecast` says so).
    tidal_periods_h : tuple of float, h
        Periods of the damped-cosine tidal terms (M2, S2, K1, O1 by default).
    latitude : float or None, degrees north
        Sets the inertial period; None takes the field's ``site_latitude``.
    blas_threads : int or None
        Threads for BLAS/torch while fitting, forecasting and sampling (None: unchanged).
    kernel : {"separable", "two_scale"}
        ``"separable"``: ``K_t (x) K_z + I (x) Omega``. ``"two_scale"`` adds a local signal that
        shares the turbulence's depth covariance and has its own Matérn-3/2 time scale
        (eddy passages, wind bursts): ``K_t (x) K_z + (I + K_local) (x) Omega``.
    fit_cache : bool
        Reuse the hyperparameter search of an earlier fit from the per-machine cache
        (:func:`mcttool.cache.cache_root`, ``gp/``) when its training cells, settings, starting
        point, this module's source and the numerical libraries' versions are the same, and
        store a new search there. The search is deterministic, so a reused fit has the
        hyperparameters a new search would find on the machine that made it
        (``fit_info["cache"]``: ``"reused"``, ``"stored"`` or ``"off"``). Off by default; the
        planners' and the study's GP turn it on.
    adapt_signal_scale : bool
        Scale the coherent signal term ``K_t (x) K_z`` of each forecast by the factor the
        conditioning window's data support (:meth:`SpatioTemporalGP.signal_scale`): a variance
        that changes between periods. Off by default: on the shipped sections' training days
        (fit on days 0-30, scored on days 30-40) it gave a worse log predictive density than
        the fitted, stationary variance (``docs/performance.md``).
    """

    window_days: float = 4.0
    max_iter: int = 150
    ftol: float = 1e-7
    optimize: bool = True
    cg_tol: float = 1e-8
    cg_tol_fit: float = 1e-6
    cg_max_iter: int = 1000
    min_valid_fraction: float = 0.1
    tidal_periods_h: tuple = tuple(p for p, _ in TIDES.values())
    latitude: float | None = None
    blas_threads: int | None = 1
    kernel: str = "separable"
    adapt_signal_scale: bool = False
    fit_cache: bool = False


@functools.lru_cache(maxsize=1)
def _threadpool_controller():
    """One ``threadpoolctl.ThreadpoolController`` (finding the BLAS libraries takes ~20 ms)."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return None
    return ThreadpoolController()


@contextlib.contextmanager
def _limited_threads(n: int | None):
    """Cap BLAS and torch threads (None: leave them alone).

    The matrices here are small (hundreds). On this 2-core machine, shared with other jobs,
    OpenBLAS with 2 threads ran a 576 x 576 eigh in 1.9 s against 0.06 s with one thread
    (spinning threads on an oversubscribed CPU), so one thread is the default.
    """
    if n is None:
        yield
        return
    old_torch = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        controller = _threadpool_controller()
        if controller is None:  # pragma: no cover - threadpoolctl ships with scikit-learn
            yield
        else:
            with controller.limit(limits=int(n)):
                yield
    finally:
        torch.set_num_threads(old_torch)


def _with_thread_limit(method):
    """Run a method of :class:`SpatioTemporalGP` under ``settings.blas_threads``."""
    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with _limited_threads(self.settings.blas_threads):
            return method(self, *args, **kwargs)
    return wrapper


KERNELS = ("separable", "two_scale")


# (name, initial value, lower, upper); amplitudes in standardised units, times in s, depth in m.
def _hyper_table(n_tides: int, kernel: str = "separable"):
    rows = [("s_meander", 0.7, 0.01, 3.0), ("l_meander_s", 6.0 * _DAY, 2.0 * _DAY, 60 * _DAY),
            ("s_subinertial", 0.3, 0.01, 3.0),
            ("l_subinertial_s", 1.0 * _DAY, 0.1 * _DAY, 4 * _DAY)]
    rows += [(f"s_tide{i}", 0.1, 1e-3, 2.0) for i in range(n_tides)]
    rows += [("l_tide_s", 10 * _DAY, 1.0 * _DAY, 200 * _DAY),
             ("s_inertial", 0.1, 1e-3, 2.0), ("l_inertial_s", 3 * _DAY, 0.3 * _DAY, 60 * _DAY),
             ("l_depth_m", 50.0, 5.0, 5000.0), ("depth_coherent", 0.3, 1e-3, 0.999),
             ("s_turb", 0.5, 1e-3, 2.0), ("l_turb_depth_m", 50.0, 2.0, 2000.0),
             ("s_noise", 0.1, 1e-2, 2.0)]
    if kernel == "two_scale":
        # The local signal's amplitude relative to the turbulence, and its correlation time:
        # an eddy passage lasts ~11 h (10 km at 0.25 m/s, Lee 1975), bounds 1 h .. 4 days.
        rows += [("s_local", 0.5, 1e-3, 10.0), ("l_local_s", 0.25 * _DAY, 3600.0, 4 * _DAY)]
    return rows


@dataclass(frozen=True)
class Forecast:
    """A GP forecast on a (time, depth) grid.

    Attributes
    ----------
    times_s : ndarray (n_t,), s
        Since the first time of the conditioning field; ``times_s[0] == t0``.
    depths : ndarray (n_z,), m
    mean : ndarray (n_t, n_z), m/s
    std : ndarray (n_t, n_z), m/s
        Predictive standard deviation (of a measured 10-minute value, turbulence included,
        when ``include_noise``; of the predictable signal otherwise).
    t0_s : float, s
    n_conditioning : int
        Number of observed cells conditioned on.
    std_exact : bool
        False when the conditioning window had scattered missing cells. The std then comes from
        the complete-window formula and is slightly optimistic. Whole missing ensembles are
        removed exactly and keep it True; the mean is exact either way.
    """

    times_s: np.ndarray
    depths: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    t0_s: float
    n_conditioning: int
    std_exact: bool = True


def _matern12(tau, ell):
    return torch.exp(-tau / ell)


def _matern32(tau, ell):
    a = np.sqrt(3.0) * tau / ell
    return (1 + a) * torch.exp(-a)


def _matern52(d, ell):
    a = np.sqrt(5.0) * d / ell
    return (1 + a + a * a / 3.0) * torch.exp(-a)


def _pcg(mvp, b, precond, tol, max_iter, x0=None):
    """Preconditioned conjugate gradients for SPD ``mvp``; raises RuntimeError if not converged."""
    x = np.zeros_like(b) if x0 is None else x0.copy()
    r = b.copy() if x0 is None else b - mvp(x)
    z = precond(r)
    p = z.copy()
    rz = float(r @ z)
    bnorm = float(np.linalg.norm(b)) or 1.0
    for it in range(1, max_iter + 1):
        ap = mvp(p)
        alpha = rz / float(p @ ap)
        x += alpha * p
        r -= alpha * ap
        if np.linalg.norm(r) <= tol * bnorm:
            return x, it
        z = precond(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    raise RuntimeError(f"conjugate gradients did not reach relative residual {tol:g} in "
                       f"{max_iter} iterations (residual {np.linalg.norm(r) / bnorm:.3g})")


def _inverse_sqrt(c, what):
    """``C^(-1/2)`` and ``log det C`` of an SPD matrix (RuntimeError if it is not PD)."""
    lam, v = np.linalg.eigh(c)
    if lam.min() <= 0:
        raise RuntimeError(f"{what} is not positive definite (eigenvalue {lam.min():.3g})")
    return (v / np.sqrt(lam)) @ v.T, float(np.sum(np.log(lam)))


class _KronSystem:
    """``K_t (x) K_z + C_t (x) Omega`` on a (n_t x n_z) grid, diagonalised exactly.

    ``C_t`` is the identity for the separable kernel (white turbulence and noise) and
    ``I + K_local`` for the two-scale kernel. With ``S_t = C_t^(-1/2)``, ``S = Omega^(-1/2)``,
    ``S_t K_t S_t = Q diag(lam) Q^T`` and ``S K_z S = P diag(mu) P^T``::

        K_t (x) K_z + C_t (x) Omega
            = (S_t^-1 (x) S^-1) (Q (x) P) (diag(lam (x) mu) + I) (Q (x) P)^T (S_t^-1 (x) S^-1)

    (the two-term Kronecker identity of Rakitsch et al. 2013, "It is all in the noise").
    ``w_t = S_t Q`` and ``m = S P`` map time and depth to the whitened eigenbasis, so
    ``(K + C_t (x) Omega)^-1 = (w_t (x) m) diag(1 / (lam (x) mu + 1)) (w_t (x) m)^T``. Any
    factor ``C_t = L L^T`` in place of ``C_t^(1/2)`` gives the same (``w_t = L^-T Q``).
    """

    def __init__(self, kt, kz, omega, ct=None):
        self.kt, self.kz, self.omega, self.ct = kt, kz, omega, ct
        s_half, self.logdet_omega = _inverse_sqrt(omega, "noise covariance")
        mu, p = np.linalg.eigh(s_half @ kz @ s_half)
        self.mu = np.maximum(mu, 0.0)
        self.m = s_half @ p
        if ct is None:
            lam_t, self.w_t = np.linalg.eigh(kt)
            self.logdet_c = 0.0
        else:
            # A Cholesky factor C_t = L L^T whitens as well as C_t^(-1/2) (w_t = L^-T Q) and
            # costs a tenth of an eigendecomposition.
            low = cholesky(ct, lower=True)
            self.logdet_c = 2.0 * float(np.sum(np.log(np.diag(low))))
            half = solve_triangular(low, kt, lower=True)
            white = solve_triangular(low, half.T, lower=True)
            lam_t, q = np.linalg.eigh(0.5 * (white + white.T))
            self.w_t = solve_triangular(low.T, q, lower=False)
        self.lam_t = np.maximum(lam_t, 0.0)
        self.inv_diag = 1.0 / (np.outer(self.lam_t, self.mu) + 1.0)

    def with_signal_scale(self, a):
        """The system of ``a K_t (x) K_z + C_t (x) Omega`` (same eigenvectors, ``lam`` scaled)."""
        out = copy.copy(self)
        out.kt = a * self.kt
        out.lam_t = a * self.lam_t
        out.inv_diag = 1.0 / (np.outer(out.lam_t, self.mu) + 1.0)
        return out

    def logdet(self):
        """``log det(K_t (x) K_z + C_t (x) Omega)``."""
        n_t, n_z = self.inv_diag.shape
        return n_t * self.logdet_omega + n_z * self.logdet_c - float(np.sum(np.log(
            self.inv_diag)))

    def full_solve(self, y):
        """``(K_t (x) K_z + C_t (x) Omega)^-1 y`` for a complete grid ``y`` (n_t, n_z)."""
        return self.w_t @ ((self.w_t.T @ y @ self.m) * self.inv_diag) @ self.m.T

    def matvec(self, g):
        """``(K_t (x) K_z + C_t (x) Omega) g`` for a grid ``g`` (n_t, n_z)."""
        noise = g @ self.omega if self.ct is None else self.ct @ g @ self.omega
        return self.kt @ g @ self.kz + noise

    def solve(self, y, mask, tol, max_iter, x0=None):
        """Solve on the observed cells; returns the zero-filled grid of coefficients and CG its.

        ``x0`` (a coefficient grid) warm-starts conjugate gradients.
        """
        if mask.all():
            return self.full_solve(y), 0
        shape = y.shape

        def scatter(v):
            g = np.zeros(shape)
            g[mask] = v
            return g

        def mvp(v):
            return self.matvec(scatter(v))[mask]

        def precond(v):
            return self.full_solve(scatter(v))[mask]

        a, its = _pcg(mvp, y[mask], precond, tol, max_iter,
                      None if x0 is None else x0[mask])
        return scatter(a), its


class _WindowTerms:
    """The time-side pieces of the likelihood gradient for windows sharing one set of times.

    Holds the torch kernels ``k_t`` and ``c_t`` on the lags, the system of those times, and the
    matrix gradients ``d nll / d K_t`` and ``d nll / d C_t`` accumulated over the windows.
    """

    def __init__(self, rows, kt_lags, ct_lags, kz, omega):
        # Times are rows of a regular grid: K_t[i, j] = k(|rows_i - rows_j| dt), a gather from
        # the kernel on the lags (torch tensors over 0 .. n_lags - 1 steps).
        self.lag_idx = np.abs(np.subtract.outer(rows, rows))
        self.kt_lags, self.ct_lags = kt_lags, ct_lags
        self.sys = _KronSystem(kt_lags.detach().numpy()[self.lag_idx], kz, omega,
                               None if ct_lags is None
                               else ct_lags.detach().numpy()[self.lag_idx])
        n_t = rows.size
        # Gradients in the original basis (windows solved by CG) and in the eigenbasis.
        self.g_t, self.g_c = np.zeros((n_t, n_t)), np.zeros((n_t, n_t))
        self.e_t, self.e_c = np.zeros((n_t, n_t)), np.zeros((n_t, n_t))

    def accumulate(self, alpha, c):
        """Add one window's coefficients ``alpha`` (log-determinant weight ``c``)."""
        sys = self.sys
        self.g_t -= alpha @ sys.kz @ alpha.T
        self._add_logdet(c)
        if sys.ct is not None:
            self.g_c -= alpha @ sys.omega @ alpha.T

    def add_complete(self, yw, e_z, e_o):
        """Add a complete window ``yw``; returns its quadratic form ``y^T K^-1 y``.

        Everything stays in the whitened eigenbasis (``w_t^T K_t w_t = diag(lam)``,
        ``w_t^T C_t w_t = I``), so no product is n_t x n_t x n_t per window. The depth-side
        gradients go to ``e_z`` and ``e_o`` (eigenbasis ``m``, in place).
        """
        sys = self.sys
        d = sys.inv_diag
        alpha_eig = (sys.w_t.T @ yw @ sys.m) * d
        self.accumulate_eig(alpha_eig)
        e_z -= alpha_eig.T @ (sys.lam_t[:, None] * alpha_eig)
        e_o -= alpha_eig.T @ alpha_eig
        return float(np.sum(alpha_eig * alpha_eig / d))

    def accumulate_eig(self, alpha_eig):
        """The same for a complete window, from its coefficients in the whitened eigenbasis.

        With ``alpha = w_t alpha_eig m^T``, ``m^T K_z m = diag(mu)`` and ``m^T Omega m = I``:
        ``alpha K_z alpha^T = w_t alpha_eig diag(mu) alpha_eig^T w_t^T`` and
        ``alpha Omega alpha^T = w_t alpha_eig alpha_eig^T w_t^T``; the outer ``w_t`` is applied
        once per evaluation in :meth:`surrogate`.
        """
        self.e_t -= (alpha_eig * self.sys.mu) @ alpha_eig.T
        self._add_logdet(1.0)
        if self.sys.ct is not None:
            self.e_c -= alpha_eig @ alpha_eig.T

    def _add_logdet(self, c):
        d = self.sys.inv_diag
        self.e_t[np.diag_indices_from(self.e_t)] += c * (d @ self.sys.mu)
        if self.sys.ct is not None:
            self.e_c[np.diag_indices_from(self.e_c)] += c * d.sum(axis=1)

    def surrogate(self):
        """``0.5 sum(G * K)`` whose gradient in the hyperparameters is the nll's (time part)."""
        w_t = self.sys.w_t
        out = 0.5 * torch.sum(self._lag_sums(self.g_t + w_t @ self.e_t @ w_t.T) * self.kt_lags)
        if self.ct_lags is not None:
            out = out + 0.5 * torch.sum(self._lag_sums(self.g_c + w_t @ self.e_c @ w_t.T)
                                        * self.ct_lags)
        return out

    def _lag_sums(self, g):
        """``sum(G * K)`` over a gathered K is ``sum_lag (sum of G at that lag) k(lag)``."""
        return torch.tensor(np.bincount(self.lag_idx.ravel(), weights=g.ravel(),
                                        minlength=self.kt_lags.shape[0]))


class SpatioTemporalGP:
    """Kronecker-structured GP forecaster of current speed over (time, depth).

    Parameters
    ----------
    settings : GPSettings, optional
    **overrides
        Fields of :class:`GPSettings` (e.g. ``window_days=3``).

    Examples
    --------
    >>> gp = SpatioTemporalGP().fit(field)                                 # doctest: +SKIP
    >>> fc = gp.forecast(t0_s=20 * 86400, horizon_s=86400, depths=field.depths)  # doctest: +SKIP
    """

    def __init__(self, settings: GPSettings | None = None, **overrides):
        base = settings or GPSettings()
        if overrides:
            base = GPSettings(**{**base.__dict__, **overrides})
        if not 0.1 <= base.window_days <= 60:
            raise ValueError(f"window_days {base.window_days} must be within 0.1..60 days")
        if base.kernel not in KERNELS:
            raise ValueError(f"kernel {base.kernel!r} must be one of {', '.join(KERNELS)}")
        self.settings = base
        self._table = _hyper_table(len(base.tidal_periods_h), base.kernel)
        self.hyper_names = [r[0] for r in self._table]
        self.log_theta = np.log([r[1] for r in self._table])
        self.fitted = False
        self._train = None
        self._fingerprint = None
        self.fit_info: dict = {}

    @property
    def step_s(self) -> float:
        """Time step of the record the GP was fitted on, s (its forecasts' default step)."""
        self._require_fit()
        return float(self._dt)

    # ---------------------------------------------------------------- kernels
    def hyperparameters(self) -> dict:
        """Current hyperparameters by name (amplitudes standardised, times s, depth m)."""
        return dict(zip(self.hyper_names, np.exp(self.log_theta).tolist()))

    def _time_kernel(self, theta, tau):
        """``k_t(tau)`` in torch from positive hyperparameters ``theta`` (tensor)."""
        h = dict(zip(self.hyper_names, theta))
        k = h["s_meander"] ** 2 * _matern32(tau, h["l_meander_s"])
        k = k + h["s_subinertial"] ** 2 * _matern32(tau, h["l_subinertial_s"])
        for i, period_h in enumerate(self.settings.tidal_periods_h):
            k = k + h[f"s_tide{i}"] ** 2 * torch.cos(2 * np.pi * tau / (period_h * 3600.0)) \
                * _matern12(tau, h["l_tide_s"])
        k = k + h["s_inertial"] ** 2 * torch.cos(2 * np.pi * tau / self._inertial_s) \
            * _matern12(tau, h["l_inertial_s"])
        return k

    def _depth_kernel(self, theta, d):
        h = dict(zip(self.hyper_names, theta))
        beta = h["depth_coherent"]
        # A depth-coherent share (barotropic tides, jet-wide meanders) plus a Matérn-5/2 part.
        return beta + (1 - beta) * _matern52(d, h["l_depth_m"])

    def _noise_kernel(self, theta, d):
        """``Omega``: turbulence white in time, Matérn-5/2 in depth, plus white noise."""
        h = dict(zip(self.hyper_names, theta))
        eye = torch.eye(d.shape[0], dtype=torch.float64)
        return h["s_turb"] ** 2 * _matern52(d, h["l_turb_depth_m"]) + h["s_noise"] ** 2 * eye

    def _local_kernel(self, theta, tau):
        """Time kernel of the local signal (depth covariance ``Omega``); None if separable."""
        if self.settings.kernel != "two_scale":
            return None
        h = dict(zip(self.hyper_names, theta))
        return h["s_local"] ** 2 * _matern32(tau, h["l_local_s"])

    def _local_cov(self, theta, tau):
        """``C_t = I + K_local`` on lags ``tau`` between distinct times (None if separable)."""
        k = self._local_kernel(theta, tau)
        return None if k is None else k + (tau == 0).to(torch.float64)

    def _on_lags(self, kernel, theta, lag):
        """``kernel(theta, lag)`` (numpy array) evaluated once per distinct multiple of dt.

        Lags on the data grid are integer multiples of the step; the kernel is computed on
        those few values and gathered, not on every entry of the matrix.
        """
        q = lag / self._dt
        idx = np.rint(q).astype(np.int64)
        if np.max(np.abs(q - idx), initial=0.0) > 1e-9:
            out = kernel(theta, torch.tensor(lag))
            return None if out is None else out.numpy()
        out = kernel(theta, torch.arange(int(idx.max(initial=0)) + 1, dtype=torch.float64)
                     * self._dt)
        return None if out is None else out.numpy()[idx]

    def _measurement_var(self):
        """Variance of the unpredictable part of one cell (turbulence + noise), standardised."""
        h = self.hyperparameters()
        return h["s_turb"] ** 2 + h["s_noise"] ** 2

    def _numpy_kernels(self, t):
        theta = torch.tensor(np.exp(self.log_theta), dtype=torch.float64)
        lag = np.abs(np.subtract.outer(t, t))
        dz = torch.tensor(np.abs(np.subtract.outer(self._z, self._z)))
        with torch.no_grad():
            kt = self._on_lags(self._time_kernel, theta, lag)
            kz = self._depth_kernel(theta, dz).numpy()
            omega = self._noise_kernel(theta, dz).numpy()
            ct = self._on_lags(self._local_cov, theta, lag)
        return kt, kz, omega, ct

    def _system(self, t_win):
        """Eigendecomposed system for the window times ``t_win`` (s).

        Regular windows are cached by length; a window with removed ensembles is built afresh.
        """
        t_win = np.asarray(t_win, float)
        regular = t_win.size < 2 or np.allclose(np.diff(t_win), self._dt)
        key = ((t_win.size,) if regular else (t_win - t_win[0]).tobytes(),
               tuple(np.round(self.log_theta, 12)))
        if key not in self._sys_cache:
            if len(self._sys_cache) > 8:
                self._sys_cache.clear()
            self._sys_cache[key] = _KronSystem(*self._numpy_kernels(t_win - t_win[0]))
        return self._sys_cache[key]

    # ---------------------------------------------------------------- fitting
    def _standardise(self, speed):
        return (speed - self._mu) / self._sd

    @staticmethod
    def _window_rows(ys, a, b):
        """Offsets (within ``a:b``) of the time rows holding at least one valid cell."""
        return np.flatnonzero(np.isfinite(ys[a:b]).any(axis=1))

    def _windows(self, n_total):
        """Consecutive windows aligned to the end of the record (the first may be shorter)."""
        n_w = self._n_window
        stops = list(range(n_total, 0, -n_w))
        return [(max(0, s - n_w), s) for s in stops][::-1]

    @_with_thread_limit
    def fit(self, field: CurrentField) -> "SpatioTemporalGP":
        """Learn the mean profile and maximise the marginal likelihood on ``field``.

        Parameters
        ----------
        field : CurrentField
            Regular time grid (resample first otherwise); NaN cells are treated as missing.

        Returns
        -------
        SpatioTemporalGP
            ``self``, with ``fit_info`` (``fit_s``, ``nll``, ``n_obs``, ``iterations``, ...).
        """
        start = _time.perf_counter()
        ts = field.times_s
        if ts.size < 8:
            raise ValueError(f"field has {ts.size} time samples; at least 8 are needed to fit")
        dts = np.diff(ts)
        dt = float(np.median(dts))
        if np.max(np.abs(dts - dt)) > 0.01 * dt:
            raise ValueError(f"time steps range {dts.min():g}..{dts.max():g} s; the GP needs a "
                             "regular grid (use CurrentField.resample)")
        speed = field.speed
        valid = np.isfinite(speed)
        frac = valid.mean(axis=0)
        keep = frac >= self.settings.min_valid_fraction
        if keep.sum() < 2:
            raise ValueError(f"only {int(keep.sum())} bins have >= "
                             f"{self.settings.min_valid_fraction:.0%} valid samples; need 2")
        self._dt = dt
        self._z = field.depths[keep]
        self._dropped_depths = field.depths[~keep]
        y = speed[:, keep]
        self._mu = np.nanmean(y, axis=0)
        self._sd = np.nanstd(y, axis=0)
        self._sd = np.where(self._sd > 1e-6, self._sd, 1e-6)
        lat = self.settings.latitude if self.settings.latitude is not None else field.latitude
        self._inertial_s = inertial_period_s(lat)
        self._n_window = max(4, int(round(self.settings.window_days * _DAY / dt)))
        self._sys_cache = {}
        ys = self._standardise(y)
        self._fingerprint = training_fingerprint(field, y, self._z)
        self._train = (field, ys)
        windows = self._windows(ys.shape[0])
        self._fit_windows = windows
        n_obs = int(np.isfinite(ys).sum())
        bounds = [(np.log(lo), np.log(hi)) for _, _, lo, hi in self._table]
        self._n_eval = 0
        self._cg_iters = 0
        self._alpha_cache = {}
        cache_file = (_fit_cache_file(self, ys, windows)
                      if self.settings.fit_cache and self.settings.optimize else None)
        stored = None if cache_file is None else _read_fit(cache_file, self.log_theta.size)
        if stored is not None:
            self.log_theta = np.array(stored["log_theta"], dtype=float)
            nll, status, iters = stored["nll"], stored["status"], stored["iterations"]
        elif self.settings.optimize:
            res = minimize(lambda p: self._nll_and_grad(p, ys, windows), self.log_theta,
                           jac=True, method="L-BFGS-B", bounds=bounds,
                           options={"maxiter": self.settings.max_iter,
                                    "ftol": self.settings.ftol})
            if not np.all(np.isfinite(res.x)):
                raise RuntimeError(f"hyperparameter search returned non-finite values: {res.x}")
            self.log_theta = res.x
            nll, status, iters = float(res.fun), str(res.message), int(res.nit)
            if cache_file is not None:
                write_json(cache_file, {"log_theta": res.x.tolist(), "nll": nll,
                                        "status": status, "iterations": iters})
        else:
            nll = float(self._nll_and_grad(self.log_theta, ys, windows)[0])
            status, iters = "not optimised", 0
        self._sys_cache = {}
        self.fitted = True
        self.fit_info = {
            "fit_s": _time.perf_counter() - start, "nll": nll, "nll_per_obs": nll / n_obs,
            "n_obs": n_obs, "n_missing": int((~np.isfinite(ys)).sum()),
            "n_windows": len(windows), "window_samples": self._n_window, "iterations": iters,
            "evaluations": self._n_eval, "cg_iterations": self._cg_iters, "status": status,
            "dropped_depths_m": self._dropped_depths.tolist(),
            "hyperparameters": self.hyperparameters(),
            "training_sha256": self._fingerprint["sha256"],
            "cache": ("off" if cache_file is None
                      else "reused" if stored is not None else "stored"),
        }
        return self

    def _nll_and_grad(self, log_theta, ys, windows):
        """Negative log marginal likelihood (composite over windows) and its gradient.

        The gradient is assembled in matrix form and then chained to the hyperparameters
        through the (cheap) kernel construction, so no eigendecomposition is differentiated.
        With ``A`` the coefficient grid ``(K_t (x) K_z + C_t (x) Omega)^-1 y`` (zero on missing
        cells): ``d quad / d K_t = -A K_z A^T``, ``d quad / d K_z = -A^T K_t A``,
        ``d quad / d C_t = -A Omega A^T``, ``d quad / d Omega = -A^T C_t A``. For the
        log-determinant, ``tr(K^-1 dK)`` in the whitened eigenbasis gives
        ``w_t diag(D mu) w_t^T``, ``m diag(lam^T D) m^T``, ``w_t diag(D 1) w_t^T`` and
        ``m diag(1^T D) m^T`` with ``D = 1 / (lam mu^T + 1)``. A window with missing cells counts
        the complete-grid log-determinant scaled by ``n_obs / N``; that part is an approximation.
        """
        self._n_eval += 1
        lt = torch.tensor(log_theta, dtype=torch.float64, requires_grad=True)
        theta = torch.exp(lt)
        dz = torch.tensor(np.abs(np.subtract.outer(self._z, self._z)))
        kz_t = self._depth_kernel(theta, dz)
        om_t = self._noise_kernel(theta, dz)
        kz, omega = kz_t.detach().numpy(), om_t.detach().numpy()
        n_z = self._z.size
        n_b = max(b - a for a, b in windows)
        # The time kernels once per evaluation on the lags of the longest window.
        lag = torch.arange(n_b, dtype=torch.float64) * self._dt
        kt_lags, ct_lags = self._time_kernel(theta, lag), self._local_cov(theta, lag)
        per_len = {}
        # d nll / d K_z and d nll / d Omega: in the original basis (g) and in the whitened
        # eigenbasis m, which all systems share (e).
        g_z, g_o, e_z, e_o = (np.zeros((n_z, n_z)) for _ in range(4))
        total = 0.0
        for a, b in windows:
            rows = self._window_rows(ys, a, b)
            if rows.size == 0:
                continue
            n_t = rows.size
            yw = ys[a + rows]
            mask = np.isfinite(yw)
            n_obs = int(mask.sum())
            # Ensembles missing entirely leave the Kronecker structure intact on the remaining
            # (irregular) times: they are removed exactly; only scattered gaps need CG.
            key = n_t if rows[-1] == n_t - 1 else rows.tobytes()
            if key not in per_len:
                per_len[key] = _WindowTerms(rows, kt_lags, ct_lags, kz, omega)
            w = per_len[key]
            sys = w.sys
            c = n_obs / yw.size
            d = sys.inv_diag
            if mask.all():
                quad = w.add_complete(yw, e_z, e_o)
            else:
                y0 = np.where(mask, yw, 0.0)
                # Warm start from the previous evaluation: L-BFGS moves the hyperparameters a
                # little.
                alpha, its = sys.solve(y0, mask, self.settings.cg_tol_fit,
                                       self.settings.cg_max_iter,
                                       x0=self._alpha_cache.get((a, b)))
                self._alpha_cache[(a, b)] = alpha
                self._cg_iters += its
                quad = float(np.sum(alpha * y0))
                w.accumulate(alpha, c)
                g_z -= alpha.T @ sys.kt @ alpha
                g_o -= alpha.T @ (alpha if sys.ct is None else sys.ct @ alpha)
            e_z[np.diag_indices(n_z)] += c * (sys.lam_t @ d)
            e_o[np.diag_indices(n_z)] += c * d.sum(axis=0)
            total += 0.5 * (quad + c * sys.logdet() + n_obs * np.log(2 * np.pi))
        surrogate = sum(w.surrogate() for w in per_len.values())
        if per_len:
            m = next(iter(per_len.values())).sys.m
            g_z += m @ e_z @ m.T
            g_o += m @ e_o @ m.T
        surrogate = surrogate + 0.5 * (torch.sum(torch.tensor(g_z) * kz_t)
                                       + torch.sum(torch.tensor(g_o) * om_t))
        surrogate.backward()
        grad = lt.grad.numpy().copy()
        if not (np.isfinite(total) and np.all(np.isfinite(grad))):
            raise RuntimeError(f"marginal likelihood is not finite at hyperparameters "
                               f"{dict(zip(self.hyper_names, np.exp(log_theta)))}")
        return total, grad

    # ---------------------------------------------------------------- prediction
    def _require_fit(self):
        if not self.fitted:
            raise RuntimeError("SpatioTemporalGP.fit(field) must run before forecasting")

    def _conditioning(self, t0_s, observed, allow_other_field=False):
        """Standardised window of data with ``t <= t0`` (n_w x n_z) and its times.

        A field other than the training field is checked against the training fingerprint
        unless ``allow_other_field``.
        """
        if observed is None and self._train is None:
            raise ValueError("no conditioning data: pass observed=CurrentField")
        field, ys = self._train if observed is None else (observed, None)
        ts = field.times_s
        if not ts[0] - 1e-6 <= t0_s <= ts[-1] + 1e-6:
            raise ValueError(f"t0_s {t0_s:g} s is outside the conditioning data "
                             f"0..{ts[-1]:g} s")
        if ys is None:
            if field.depths.size != self._z.size and not np.all(np.isin(self._z, field.depths)):
                raise ValueError(f"observed depths {field.depths[0]:g}..{field.depths[-1]:g} m "
                                 f"do not contain the fitted bins {self._z[0]:g}.."
                                 f"{self._z[-1]:g} m")
            cols = np.searchsorted(field.depths, self._z)
            if not np.allclose(field.depths[np.clip(cols, 0, field.depths.size - 1)], self._z):
                raise ValueError("observed field's depth bins differ from the fitted bins "
                                 f"{self._z[0]:g}..{self._z[-1]:g} m every "
                                 f"{np.diff(self._z).min():g} m")
            dts = np.diff(ts)
            if ts.size > 1 and np.max(np.abs(dts - self._dt)) > 0.01 * self._dt:
                raise ValueError(f"observed time step {np.median(dts):g} s differs from the "
                                 f"fitted step {self._dt:g} s (use CurrentField.resample)")
        i1 = int(np.searchsorted(ts, t0_s + 1e-6, side="right"))
        i0 = max(0, i1 - self._n_window)
        if ys is None:
            speed = field.speed
            if self._fingerprint is not None and not allow_other_field:
                _check_same_record(self._fingerprint, field, speed[:, cols], self._z)
            # Only the window is standardised; rows before i0 are never used.
            ys = np.full((i1, self._z.size), np.nan)
            ys[i0:] = self._standardise(speed[i0:i1, cols])
        rows = self._window_rows(ys, i0, i1)
        if rows.size == 0:
            raise ValueError(f"no valid data in the {self.settings.window_days:g}-day window "
                             f"before t0_s {t0_s:g} s")
        return ts[i0 + rows], ys[i0 + rows]

    def _check_depths(self, depths):
        z = np.atleast_1d(np.asarray(depths, float))
        bad = (z < self._z[0] - 1e-9) | (z > self._z[-1] + 1e-9) | ~np.isfinite(z)
        if np.any(bad):
            raise ValueError(f"depth {z[bad][0]:g} m is outside the modelled bins "
                             f"{self._z[0]:g}..{self._z[-1]:g} m"
                             + (f" (bins {self._dropped_depths.tolist()} m had too little valid "
                                "data)" if self._dropped_depths.size else ""))
        return z

    def _noise_cross(self, theta, z_new):
        """``Omega(z_new, bins)``; the white-noise share only where a depth is a bin."""
        h = dict(zip(self.hyper_names, theta))
        d = torch.tensor(np.abs(np.subtract.outer(z_new, self._z)))
        return h["s_turb"] ** 2 * _matern52(d, h["l_turb_depth_m"]) \
            + h["s_noise"] ** 2 * (d < 1e-9).to(torch.float64)

    def _cross_kernels(self, t_win, t_new, z_new, scale=1.0):
        """Cross covariances of the signal at ``(t_new, z_new)`` with the window (numpy).

        Returns ``[(k_t, k_z), ...]`` (one pair per Kronecker term of the signal) and the
        prior variance of the signal at one new cell. ``scale`` multiplies the coherent term.
        """
        theta = torch.tensor(np.exp(self.log_theta), dtype=torch.float64)
        lag = np.abs(np.subtract.outer(t_new, t_win))
        zero = torch.zeros(1, dtype=torch.float64)
        with torch.no_grad():
            terms = [(scale * self._on_lags(self._time_kernel, theta, lag), self._depth_kernel(
                theta, torch.tensor(np.abs(np.subtract.outer(z_new, self._z)))).numpy())]
            prior = scale * float(self._time_kernel(theta, zero)[0])
            if self.settings.kernel == "two_scale":
                terms.append((self._on_lags(self._local_kernel, theta, lag),
                              self._noise_cross(theta, z_new).numpy()))
                prior += float(self._local_kernel(theta, zero)[0]) * self._measurement_var()
        return terms, prior

    def _interp_scale(self, z):
        return np.interp(z, self._z, self._mu), np.interp(z, self._z, self._sd)

    @staticmethod
    def _window_signal_scale(sys, yw, mask):
        """ML factor ``a`` of the coherent signal term on one conditioning window.

        In the whitened eigenbasis the window's covariance ``a K_t (x) K_z + C_t (x) Omega`` is
        diagonal, ``a lam_i mu_j + 1``, so the likelihood of ``a`` is a sum over those modes of
        ``log(a lam mu + 1) + y~^2 / (a lam mu + 1)``, maximised on ``[1e-2, 1e2]``. Missing cells
        are zero-filled and the observed fraction weights the log-determinant (approximate
        when cells are missing; exact on a complete window).
        """
        y_eig = sys.w_t.T @ np.where(mask, yw, 0.0) @ sys.m
        lam_mu = np.outer(sys.lam_t, sys.mu)
        frac = float(mask.mean())

        def nll(log_a):
            v = np.exp(log_a) * lam_mu + 1.0
            return float(np.sum(frac * np.log(v) + y_eig ** 2 / v))
        res = minimize_scalar(nll, bounds=(np.log(1e-2), np.log(1e2)), method="bounded",
                              options={"xatol": 1e-4})
        return float(np.exp(res.x))

    @_with_thread_limit
    def signal_scale(self, t0_s, observed=None, allow_other_field=False) -> float:
        """Factor on the fitted signal variance that the conditioning window supports.

        The maximum-likelihood ``a`` of ``a K_t (x) K_z + C_t (x) Omega`` on the
        ``window_days`` of data before ``t0_s`` (turbulence, noise and the time and depth
        scales held at their fitted values). Near 1 where the data vary as on the training
        days; well above 1 in a more energetic period, where the forecast std of the stationary
        model is too small.

        Parameters
        ----------
        t0_s, observed, allow_other_field
            As in :meth:`forecast`.

        Returns
        -------
        float, within 0.01..100
        """
        self._require_fit()
        t_win, yw = self._conditioning(float(t0_s), observed, allow_other_field)
        return self._window_signal_scale(self._system(t_win), yw, np.isfinite(yw))

    @_with_thread_limit
    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None,
                 include_noise=True, allow_other_field=False) -> Forecast:
        """Predictive mean and std of the speed from ``t0`` to ``t0 + horizon``.

        Parameters
        ----------
        t0_s : float, s
            Forecast origin, seconds since the first time of the conditioning field. Data with
            ``t <= t0`` (the last ``window_days``) are conditioned on: the current measured so far.
        horizon_s : float, s, > 0
        depths : array, m
            Within the fitted bins.
        dt_s : float, s, optional
            Output step (default: the data step). Times are ``t0 + k dt_s``, k = 0..horizon/dt_s.
        observed : CurrentField, optional
            Conditioning data (same bins and step as the training field); default the training
            field. Where it covers the training period it must hold the training data (the
            fingerprint stored at fit), else ValueError.
        include_noise : bool
            Add the fitted turbulence and noise variance to the std (coverage of measured
            10-minute values).
        allow_other_field : bool
            Condition on a record other than the training one (e.g. an independent held-out
            realisation on the same grid and dates) without the fingerprint check.

        Returns
        -------
        Forecast
        """
        self._require_fit()
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise ValueError(f"horizon_s {horizon_s} s must be > 0")
        step = self._dt if dt_s is None else float(dt_s)
        if not (np.isfinite(step) and step > 0):
            raise ValueError(f"dt_s {dt_s} s must be > 0")
        z = self._check_depths(depths)
        t_win, yw = self._conditioning(float(t0_s), observed, allow_other_field)
        mask = np.isfinite(yw)
        t_new = float(t0_s) + np.arange(0.0, horizon_s + 1e-9, step)
        sys = self._system(t_win)
        scale = 1.0
        if self.settings.adapt_signal_scale:
            scale = self._window_signal_scale(sys, yw, mask)
            sys = sys.with_signal_scale(scale)
        alpha, _ = sys.solve(np.where(mask, yw, 0.0), mask, self.settings.cg_tol,
                             self.settings.cg_max_iter)
        terms, prior = self._cross_kernels(t_win, t_new, z, scale)
        f_mean = sum(k_t @ alpha @ k_z.T for k_t, k_z in terms)
        # Complete-window posterior variance in the whitened Kronecker eigenbasis: with the
        # cross covariance sum_r k_t,r (x) k_z,r and a_r = w_t^T k_t,r, b_r = m^T k_z,r,
        # k** - sum_ij D_ij (sum_r a_r,i b_r,j)^2, D = 1 / (lam mu^T + 1).
        proj = [(k_t @ sys.w_t, k_z @ sys.m) for k_t, k_z in terms]
        f_var = np.full((t_new.size, z.size), prior)
        for r, (a_r, b_r) in enumerate(proj):
            for q, (a_q, b_q) in enumerate(proj[:r + 1]):
                f_var -= (1 if q == r else 2) * (a_r * a_q) @ sys.inv_diag @ (b_r * b_q).T
        f_var = np.maximum(f_var, 0.0) + (self._measurement_var() if include_noise else 0.0)
        mu, sd = self._interp_scale(z)
        return Forecast(times_s=t_new, depths=z, mean=mu + sd * f_mean,
                        std=sd * np.sqrt(f_var), t0_s=float(t0_s),
                        n_conditioning=int(mask.sum()), std_exact=bool(mask.all()))

    @_with_thread_limit
    def sample_fields(self, t0_s, horizon_s, depths, n, seed, dt_s=None, observed=None,
                      include_noise=False, allow_other_field=False) -> np.ndarray:
        """Posterior samples of the future field, for training the planner.

        Pathwise conditioning (Matheron's rule): a joint prior sample over the conditioning
        window and the future grid is corrected by ``K_*w (K_ww + s^2 I)^-1 (y - f_w - eps)``.
        Samples are drawn on the model's time grid and bins and then interpolated linearly to
        ``dt_s`` and ``depths``.

        Parameters
        ----------
        t0_s, horizon_s, depths, dt_s, observed, allow_other_field
            As in :meth:`forecast`.
        n : int, >= 1
        seed : int
        include_noise : bool
            Add a turbulence + noise draw (depth-correlated, white in time) to each sample.

        Returns
        -------
        ndarray (n, n_t, n_z), m/s
        """
        self._require_fit()
        if not (isinstance(n, (int, np.integer)) and 1 <= n <= 100000):
            raise ValueError(f"n {n} must be an integer within 1..100000")
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise ValueError(f"horizon_s {horizon_s} s must be > 0")
        z = self._check_depths(depths)
        step = self._dt if dt_s is None else float(dt_s)
        t_win, yw = self._conditioning(float(t0_s), observed, allow_other_field)
        mask = np.isfinite(yw)
        n_w = t_win.size
        n_f = int(np.ceil(horizon_s / self._dt - 1e-9)) + 1
        t_all = np.concatenate([t_win, float(t0_s) + np.arange(n_f) * self._dt])
        lag = np.abs(np.subtract.outer(t_all, t_all))
        theta = torch.tensor(np.exp(self.log_theta), dtype=torch.float64)
        with torch.no_grad():
            kt = self._time_kernel(theta, torch.tensor(lag)).numpy()
            dzt = torch.tensor(np.abs(np.subtract.outer(self._z, self._z)))
            kz = self._depth_kernel(theta, dzt).numpy()
            omega = self._noise_kernel(theta, dzt).numpy()
            k_loc = self._local_kernel(theta, torch.tensor(lag))
        l_o = _psd_factor(omega)
        sys = self._system(t_win)
        if self.settings.adapt_signal_scale:
            scale = self._window_signal_scale(sys, yw, mask)
            kt, sys = scale * kt, sys.with_signal_scale(scale)
        # Signal terms (time kernel over window + future, depth kernel): the coherent one, and
        # the local one sharing Omega with the turbulence for the two-scale kernel.
        terms = [(kt, kz)] + ([] if k_loc is None else [(k_loc.numpy(), omega)])
        factors = [(_psd_factor(k_t), _psd_factor(k_z)) for k_t, k_z in terms]
        rng = np.random.default_rng(seed)
        out = np.empty((n, n_f, self._z.size))
        for s in range(n):
            priors = [l_t @ rng.standard_normal((t_all.size, self._z.size)) @ l_z.T
                      for l_t, l_z in factors]
            eps = rng.standard_normal((n_w, self._z.size)) @ l_o.T
            resid = np.where(mask, yw - sum(p[:n_w] for p in priors) - eps, 0.0)
            alpha, _ = sys.solve(resid, mask, self.settings.cg_tol, self.settings.cg_max_iter)
            post = sum(p[n_w:] + k_t[n_w:, :n_w] @ alpha @ k_z
                       for p, (k_t, k_z) in zip(priors, terms))
            if include_noise:
                post = post + rng.standard_normal(post.shape) @ l_o.T
            out[s] = self._mu + self._sd * post
        t_out = float(t0_s) + np.arange(0.0, horizon_s + 1e-9, step)
        t_grid = t_all[n_w:]
        res = np.empty((n, t_out.size, z.size))
        for s in range(n):
            tmp = np.stack([np.interp(t_out, t_grid, out[s][:, j]) for j in range(self._z.size)],
                           axis=1)
            res[s] = np.stack([np.interp(z, self._z, row) for row in tmp], axis=0)
        return res


def _psd_factor(k):
    """A factor ``L`` with ``L L^T = K`` for a PSD (possibly singular) kernel matrix."""
    lam, q = np.linalg.eigh(k)
    if lam.min() < -1e-6 * max(lam.max(), 1e-300):
        raise RuntimeError(f"kernel matrix is not positive semi-definite (eigenvalue "
                           f"{lam.min():.3g})")
    return q * np.sqrt(np.maximum(lam, 0.0))


def gp_to_dict(gp: SpatioTemporalGP) -> dict:
    """JSON-ready state of a fitted GP (settings, hyperparameters, mean profile, grid)."""
    gp._require_fit()
    s = dict(gp.settings.__dict__)
    s["tidal_periods_h"] = list(s["tidal_periods_h"])
    return {"format": "mcttool.ocean.gp/1", "settings": s,
            "log_theta": gp.log_theta.tolist(), "hyper_names": gp.hyper_names,
            "depths_m": gp._z.tolist(), "mu_m_s": gp._mu.tolist(), "sd_m_s": gp._sd.tolist(),
            "dt_s": gp._dt, "inertial_period_s": gp._inertial_s,
            "dropped_depths_m": gp._dropped_depths.tolist(), "fit_info": gp.fit_info,
            "training_fingerprint": gp._fingerprint}


def gp_from_dict(state: dict, field: CurrentField | None = None) -> SpatioTemporalGP:
    """Rebuild a GP saved by :func:`gp_to_dict`; ``field`` becomes the default conditioning data."""
    if state.get("format") != "mcttool.ocean.gp/1":
        raise ValueError(f"not a saved mcttool GP (format {state.get('format')!r}, expected "
                         "'mcttool.ocean.gp/1')")
    s = dict(state["settings"])
    s["tidal_periods_h"] = tuple(s["tidal_periods_h"])
    gp = SpatioTemporalGP(GPSettings(**s))
    if list(state["hyper_names"]) != gp.hyper_names:
        raise ValueError(f"saved hyperparameters {state['hyper_names']} do not match this "
                         f"kernel {gp.hyper_names}")
    gp.log_theta = np.asarray(state["log_theta"], float)
    gp._z = np.asarray(state["depths_m"], float)
    gp._mu = np.asarray(state["mu_m_s"], float)
    gp._sd = np.asarray(state["sd_m_s"], float)
    gp._dt = float(state["dt_s"])
    gp._inertial_s = float(state["inertial_period_s"])
    gp._dropped_depths = np.asarray(state["dropped_depths_m"], float)
    gp._n_window = max(4, int(round(gp.settings.window_days * _DAY / gp._dt)))
    gp._sys_cache = {}
    gp.fit_info = dict(state.get("fit_info", {}))
    gp._fingerprint = state.get("training_fingerprint")
    gp.fitted = True
    gp._train = None
    if field is not None:
        gp._train = (field, None)
    return gp
