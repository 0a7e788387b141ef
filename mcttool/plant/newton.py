"""Damped Newton iteration with a backtracking line search, shared by the trim and the cable
node balance.

Each step solves ``J dv = -r`` in the least-squares sense (square or not) and halves the step
until the largest residual drops by the Armijo fraction ``1e-4 t``; a trial point whose
residual cannot be evaluated (the model raised, or a value is not finite) is treated as a
failed trial.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["NewtonResult", "damped_newton"]


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`damped_newton`.

    Attributes
    ----------
    v : ndarray
        Last iterate.
    residual : float
        Largest absolute residual there.
    iterations : int
        Newton steps taken.
    converged : bool
        ``residual <= tol``.
    """

    v: np.ndarray
    residual: float
    iterations: int
    converged: bool


def damped_newton(fun: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], v0, *, tol: float,
                  max_iter: int, min_step: float = 1e-6) -> NewtonResult:
    """Solve ``r(v) = 0`` from ``v0``; ``fun(v)`` returns ``(r, dr/dv)``.

    Stops at convergence, after ``max_iter`` steps, or when the line search cannot reduce the
    residual with a step fraction above ``min_step`` (not converged: the caller reports it).
    """
    v = np.array(v0, dtype=float)
    res, jac = fun(v)
    norm = float(np.abs(res).max())
    it = 0
    while norm > tol and it < max_iter:
        it += 1
        step = np.linalg.lstsq(jac, -res, rcond=None)[0]
        t = 1.0
        while True:
            trial = v + t * step
            try:
                res_t, jac_t = fun(trial)
                ok = bool(np.isfinite(res_t).all())
            except (RuntimeError, ValueError, FloatingPointError):
                ok = False
            if ok and np.abs(res_t).max() < (1 - 1e-4 * t) * norm:
                break
            t *= 0.5
            if t < min_step:
                return NewtonResult(v, norm, it, False)
        v, res, jac = trial, res_t, jac_t
        norm = float(np.abs(res).max())
    return NewtonResult(v, norm, it, norm <= tol)
