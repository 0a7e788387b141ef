"""The paper's tracking MPC, eqs. (22)-(25), as a condensed dense QP solved by proxsuite.

Lifecycle (STYLE.md section 1): ``mpc = TrackingMPC(model, MPCSettings(...))``, ``mpc.setup()``
builds the QP and the solver once, then ``u = mpc.make_step(x_hat, u_prev, reference)`` runs one
sample. Inputs and states are deviations from the operating point ``(x_eq, u_eq)`` inside, and
are scaled as documented in :mod:`mcttool.control.scaling`; ``make_step`` takes and returns
absolute values.

Constraints (paper eqs. (23)-(25) with the numbers of its section IV):

* input deviation ``|B_f - B_f,eq|, |B_a - B_a,eq| <= 0.5`` intersected with fills in [0, 1],
  ``|tau_em - tau_eq| <= 0.2 |tau_eq|``;
* tank slew ``|dB/dt| <= 7.45e-4 1/s`` (the pump rate: one 18.8 kW pump empties a 31.25 m^3 tank
  in ~22 min; the paper prints the unit as %/s), i.e. ``7.45e-4 * Ts`` per sample;
* depth bounds from the planner's depth limits as *soft* output constraints with one slack, so
  the QP is feasible for every state.

If the solver does not report success, or the returned point fails the KKT check, the shifted
previous plan is applied and the event is counted (``n_failures``), never hidden.

Per sample, ``make_step`` writes the inputs into buffers allocated at ``setup``; compiled kernels
(:mod:`mcttool.control.kernels`) shape the reference, form the QP's linear term and bounds in
the solver's own data buffer, certify the solution and clip the new input. The acceptance test
runs once: a solution the solver already certified at the MPC's ``kkt_tol`` (proxsuite with
``verify_gap <= kkt_tol``) is taken as it is; any other (DAQP's, or proxsuite's without its
certificate) is certified here.
"""

from __future__ import annotations

import numbers
import time
from dataclasses import dataclass, field

import numpy as np

from mcttool.control.condensed import CondensedQP, build_condensed_qp
from mcttool.control.kernels import Certificate, QPDataKernel, StepKernels, shape_reference
from mcttool.control.qp_solvers import BACKENDS, WARM_STARTS, DaqpSolver, ProxsuiteSolver
from mcttool.control.scaling import (default_input_scale, default_move_scale,
                                     default_state_scale)
from mcttool.states import N_INPUTS, STATE_NAMES

# Pump-rate limit of each tank, fill fraction per second (fact sheet section 11.1; paper sec. IV).
FILL_SLEW_MAX = 7.45e-4
# Relative back-off of the input bounds inside the QP (larger than the solver tolerance).
BOUND_BACKOFF = 1e-7
# Largest input excess beyond a level bound (fraction of its range) taken as round-off.
CLIP_TOL = 1e-6


#: Longest prediction horizon ``MPCSettings.N``, samples (a choice: 25 times the paper's 40;
#: the condensed prediction matrices hold 13 N (N + 30) floats, about 0.1 GB at 1000).
MAX_HORIZON = 1000


@dataclass(frozen=True)
class MPCSettings:
    """Settings of :class:`TrackingMPC` (paper values by default).

    Attributes
    ----------
    u_eq : tuple of float
        Operating input ``(B_f, B_a, tau_em)`` (fill fractions, N m). Required.
    x_eq : tuple of float or None
        Operating state (SI, paper order); None means zeros (a pure deviation model).
    Ts : float
        Sample time, s (paper: 2).
    N : int
        Prediction horizon N_t, samples (paper: 40).
    Nc : int
        Control horizon N_c, samples (paper: 20); inputs are held after it.
    q_stage : tuple of float or None
        Diagonal of Q_part on the scaled states, stages k+1..k+N-1; None = 1 on z only (paper).
    q_term : tuple of float or None
        Diagonal of Q_term on the scaled states at k+N; None = all ones (paper I_13).
    r_delta : tuple of float
        Diagonal of R_delta on the scaled input moves (paper I_3).
    r_input : tuple of float
        Diagonal of R on the scaled input deviation from u_eq. Paper: 0; default 1 on the
        torque only: with the generator law in the plant a torque offset moves the rotor off its
        power optimum, and without a cost the MPC left it on its bound for good after a depth
        step (a 20 % torque error for the rest of the run). ``(0, 0, 0)`` gives the paper's.
    fill_deviation_max : float
        Allowed |B - B_eq|, fill fraction (paper 0.5).
    torque_fraction : float
        Allowed |tau - tau_eq| / |tau_eq| (paper 0.2).
    steady_inputs : tuple of float
        Which inputs (1) may carry the steady state the terminal cost aims at; default the two
        tanks only, so that in steady state the torque returns to ``u_eq`` -- with the
        generator law in the plant that is the law itself, the power optimum -- and the torque
        acts in transients only (with all three, the minimum-norm target parks the torque on
        its bound to hold a new depth, a permanent power loss).
    tau_reference : float or None
        The |tau_eq| that bound (and the torque scale) refer to, N m; None = |u_eq[2]|. Needed
        when the torque input is the offset to the generator law run inside the plant
        (``Params.generator_law = 1``, u_eq[2] = 0): the MPC then moves the torque by at most
        ``torque_fraction * tau_reference`` around the law.
    fill_slew_max : float
        Tank slew limit, fill fraction per s (7.45e-4).
    z_min, z_max : float
        Soft depth bounds, m, positive down: the planner's depth limits 40-200 m (fact sheet
        11.3) widened by 5 m. A soft bound exactly at a depth the planner may ask for (40 m)
        made the slack chatter at that depth (fills see-sawing, extra pumping).
    depth_rate_max : float or None
        Largest rate of the depth reference the MPC is given, m/s (None: the reference as
        given). Steps are shaped into ramps of this slope, starting from the estimated depth:
        the rotor's cross-flow loads turn vertical motion into yaw (docs/theory/mpc.md: the
        unshaped 20 m step yaws about 7 deg, outside the paper's +-6 deg band; shaped, 4 deg).
    depth_state : str
        Name of the state that is the depth (for the default weights), "z".
    slack_quadratic, slack_linear : float
        Slack weights, 1/2 sq eps^2 + sl eps, eps in m (the linear part makes the penalty exact).
    state_scale, input_scale : tuple of float or None
        Scales (SI units); None = the documented defaults of :mod:`mcttool.control.scaling`.
    output_scale : float
        Depth scale, m.
    solver : str
        QP back-end: "proxsuite" (dense, the default) or "daqp" (dual active set, one
        persistent workspace with H factored once, starting from the previous working set;
        much faster on this QP, see docs/performance.md).
    warm_start : str
        proxsuite warm start, one of ``cold | cold_previous | previous | warm | warm_shifted``
        (see :mod:`mcttool.control.qp_solvers`). "cold" (no initial guess) is deterministic;
        warm starts save only a few of its ~20 iterations (the augmented Lagrangian still
        drives mu_in down), "cold_previous" is not bit-reproducible, "previous" returns
        SOLVED points with wrong active sets (docs/performance.md, MPC).
    qp_backend : str
        proxsuite dense back-end, ``primal_dual | primal | automatic`` (``BACKENDS`` in
        :mod:`mcttool.control.qp_solvers`); "primal_dual" costs about half per iteration.
    mu_in : float
        proxsuite's initial inequality penalty (its default 0.1); 1e-3 needs fewer iterations
        on this QP (docs/performance.md, MPC: the "before" row).
    eps_abs : float
        proxsuite absolute tolerance (scaled units). The depth rows carry multipliers ~1e3 (the
        slack weight), so a looser tolerance moves the objective ~1e3 times as much and fails
        the KKT check.
    verify_gap : float or None
        Every proxsuite solution is certified in Python (``qp_solvers.certify``: the
        ``kkt_tol`` conditions plus sum ``|multiplier x gap|`` <= verify_gap ``max(1, |J|)``); one that
        fails is re-solved once by a robust fallback (counted in ``n_retries``); None = off.
        The primal-dual back-end alone returned SOLVED points with wrong active sets.
    rho : float
        proxsuite proximal parameter (small, as proxsuite recommends for MPC).
    max_iter : int
        proxsuite iteration limit.
    kkt_tol : float
        A solution whose primal, stationarity or multiplier-sign residual (scaled units) exceeds
        this, or whose sum of ``|multiplier x gap|`` exceeds it times ``max(1, |J|)``, counts as a
        failure (:class:`mcttool.control.kernels.Certificate`).
    """

    u_eq: tuple[float, ...]
    x_eq: tuple[float, ...] | None = None
    Ts: float = 2.0
    N: int = 40
    Nc: int = 20
    q_stage: tuple[float, ...] | None = None
    q_term: tuple[float, ...] | None = None
    r_delta: tuple[float, ...] = (1.0, 1.0, 1.0)
    r_input: tuple[float, ...] = (0.0, 0.0, 1.0)
    fill_deviation_max: float = 0.5
    torque_fraction: float = 0.2
    tau_reference: float | None = None
    steady_inputs: tuple[float, ...] = (1.0, 1.0, 0.0)
    fill_slew_max: float = FILL_SLEW_MAX
    z_min: float = 35.0
    z_max: float = 205.0
    depth_rate_max: float | None = 0.05
    depth_state: str = "z"
    slack_quadratic: float = 1.0e2
    slack_linear: float = 1.0e3
    state_scale: tuple[float, ...] | None = None
    input_scale: tuple[float, ...] | None = None
    output_scale: float = 1.0
    solver: str = "proxsuite"
    warm_start: str = "cold"
    qp_backend: str = "primal_dual"
    mu_in: float = 1.0e-3
    eps_abs: float = 1.0e-9
    verify_gap: float | None = 1.0e-6
    rho: float = 1.0e-7
    max_iter: int = 1000
    kkt_tol: float = 1.0e-6

    def __post_init__(self):
        if len(self.u_eq) != N_INPUTS:
            raise ValueError(f"u_eq has {len(self.u_eq)} entries; expected {N_INPUTS} "
                             "(B_f, B_a, tau_em)")
        for name, b in zip(("B_f", "B_a"), self.u_eq[:2]):
            if not 0.0 <= b <= 1.0:
                raise ValueError(f"u_eq {name} = {b} is outside the fill range [0, 1]")
        if self.Ts <= 0:
            raise ValueError(f"Ts = {self.Ts} s; must be > 0")
        if not (1 <= self.Nc <= self.N):
            raise ValueError(f"horizons N = {self.N}, Nc = {self.Nc}: need 1 <= Nc <= N")
        if self.N > MAX_HORIZON:
            raise ValueError(f"horizon N = {self.N} samples is outside the allowed range "
                             f"[Nc, {MAX_HORIZON}] = [{self.Nc}, {MAX_HORIZON}] (the condensed "
                             f"prediction matrices grow as N^2: about 0.1 GB at {MAX_HORIZON})")
        if not (np.isfinite(self.output_scale) and self.output_scale > 0):
            # the QP divides its depth rows by it (setup() would fail in every run)
            raise ValueError(f"output_scale = {self.output_scale} m must be finite and > 0")
        if not self.z_min < self.z_max:
            raise ValueError(f"depth bounds [{self.z_min}, {self.z_max}] m: need z_min < z_max")
        if self.fill_slew_max <= 0 or self.fill_deviation_max <= 0 or self.torque_fraction <= 0:
            raise ValueError("fill_slew_max, fill_deviation_max and torque_fraction must be > 0")
        if self.solver not in ("proxsuite", "daqp"):
            raise ValueError(f"solver {self.solver!r} is not one of ('proxsuite', 'daqp')")
        if self.warm_start not in WARM_STARTS:
            raise ValueError(f"warm_start {self.warm_start!r} is not one of {WARM_STARTS}")
        if self.qp_backend not in BACKENDS:
            raise ValueError(f"qp_backend {self.qp_backend!r} is not one of {BACKENDS}")
        if not self.mu_in > 0:
            raise ValueError(f"mu_in = {self.mu_in} must be > 0")
        if self.verify_gap is not None and not self.verify_gap > 0:
            raise ValueError(f"verify_gap = {self.verify_gap} must be > 0 (or None)")
        if self.tau_reference is not None and not (np.isfinite(self.tau_reference)
                                                   and self.tau_reference != 0):
            raise ValueError(f"tau_reference = {self.tau_reference} N m must be finite and "
                             "non-zero (or None)")
        for name in ("r_delta", "r_input"):
            # the QP is built only at setup(): a wrong length would otherwise fail every run
            r = getattr(self, name)
            if (len(r) != N_INPUTS or not all(isinstance(v, numbers.Real) and not
                                             isinstance(v, bool) and np.isfinite(v) and v >= 0
                                             for v in r)):
                raise ValueError(f"{name} = {list(r)} must be {N_INPUTS} finite numbers >= 0 "
                                 "(B_f, B_a, tau_em)")
        steady = tuple(self.steady_inputs)
        if len(steady) != N_INPUTS or any(v not in (0.0, 1.0) for v in steady) or not any(steady):
            raise ValueError(f"steady_inputs = {self.steady_inputs} must be {N_INPUTS} zeros/ones, "
                             "not all 0")
        if self.depth_rate_max is not None and not self.depth_rate_max > 0:
            raise ValueError(f"depth_rate_max = {self.depth_rate_max} m/s must be > 0 (or None)")
        if self.slack_quadratic <= 0 or self.slack_linear < 0:
            raise ValueError("slack_quadratic must be > 0 and slack_linear >= 0")


@dataclass(frozen=True)
class InputLimits:
    """Absolute input limits the MPC enforces (used by the closed-loop checks).

    Attributes
    ----------
    u_min, u_max : ndarray (3,)   absolute input bounds (fill fractions, N m).
    du_max : ndarray (3,)         bound on the change per sample (fill fraction, N m).
    """

    u_min: np.ndarray
    u_max: np.ndarray
    du_max: np.ndarray


@dataclass
class StepRecord:
    """What happened in the last ``make_step``.

    Attributes
    ----------
    ok : bool               the solution was accepted (else the shifted plan was applied).
    status : str            the solver's status text.
    iterations : int        solver iterations (with a fallback solve's).
    solve_time_s : float    wall time of the QP update and solve (polish, certificate), s.
    step_time_s : float     wall time of the whole ``make_step``, s.
    slack_m : float         depth-bound slack, m (NaN when not ok).
    fallback : bool         the shifted previous plan was applied.
    reference_m : float     the (shaped) depth reference at k+1, m.
    certificate : ndarray (5,) or None
        Residuals of the acceptance certificate ``[primal, stationarity, sign, gap sum, J]``
        (scaled units), see ``kkt``.
    """

    ok: bool = False
    status: str = ""
    iterations: int = 0
    solve_time_s: float = 0.0
    step_time_s: float = 0.0
    slack_m: float = 0.0
    fallback: bool = False
    reference_m: float = float("nan")
    certificate: np.ndarray | None = field(default=None, repr=False)
    _prediction: tuple | None = field(default=None, repr=False)

    @property
    def kkt(self) -> dict[str, float]:
        """The certificate's residuals by name (``complementarity`` is the sum of
        ``|multiplier x gap|``); empty before the first step."""
        if self.certificate is None:
            return {}
        r = self.certificate
        return {"primal": float(r[0]), "dual": float(r[1]), "sign": float(r[2]),
                "complementarity": float(r[3]), "objective": float(r[4])}

    @property
    def predicted_depth(self) -> np.ndarray | None:
        """Depth predicted over the horizon by the accepted plan, m (None when not ok)."""
        if self._prediction is None:
            return None
        Ez, Fz, v, p, z_eq, sz = self._prediction
        return z_eq + sz * (Ez @ v + Fz @ p[:-1])


class TrackingMPC:
    """Tracking MPC of paper eq. (22) on a discrete linear model.

    Parameters
    ----------
    model : control.StateSpace
        Discrete model (``dt == settings.Ts``) in deviation variables with inputs
        ``[B_f, B_a, tau_em]`` and one output, the depth (``y = C dx``, C selects z).
    settings : MPCSettings
    """

    def __init__(self, model, settings: MPCSettings):
        A, B, C = (np.asarray(m, dtype=float) for m in (model.A, model.B, model.C))
        dt = getattr(model, "dt", None)
        if dt in (None, 0) or dt is True or not np.isclose(float(dt), settings.Ts):
            raise ValueError(f"model dt = {dt!r}; the MPC needs a discrete model with "
                             f"dt = Ts = {settings.Ts} s (use mcttool.plant.linearize.discretize)")
        if B.shape[1] != N_INPUTS:
            raise ValueError(f"model has {B.shape[1]} inputs; expected {N_INPUTS} "
                             "(B_f, B_a, tau_em)")
        if C.shape[0] != 1:
            raise ValueError(f"model has {C.shape[0]} outputs; expected 1 (the depth z)")
        self.model = model
        self.settings = settings
        self.A, self.B, self.C = A, B, C
        self.nx = A.shape[0]
        labels = tuple(getattr(model, "state_labels", None) or ())
        if self.nx == len(STATE_NAMES) and set(labels) != set(STATE_NAMES):
            labels = STATE_NAMES  # unnamed 13-state model: the paper order is the contract
        elif len(labels) != self.nx:
            labels = tuple(f"x{i}" for i in range(self.nx))
        if labels == STATE_NAMES or self.nx != len(STATE_NAMES):
            self.state_names = labels
        else:
            raise ValueError(f"model states {labels} are not in the paper order {STATE_NAMES}")
        self.x_eq = (np.zeros(self.nx) if settings.x_eq is None
                     else np.asarray(settings.x_eq, dtype=float))
        if self.x_eq.shape != (self.nx,):
            raise ValueError(f"x_eq has {self.x_eq.size} entries; the model has {self.nx} states")
        self.u_eq = np.asarray(settings.u_eq, dtype=float)
        self.tau_ref = (abs(float(self.u_eq[2])) if settings.tau_reference is None
                        else abs(float(settings.tau_reference)))
        if self.tau_ref == 0.0:
            raise ValueError("the torque bound 0.2 |tau_eq| needs |tau_eq| > 0: u_eq[2] is 0 N m "
                             "and no tau_reference was given")
        # the scale functions read the torque size from the third entry
        self._u_size = np.array([self.u_eq[0], self.u_eq[1], self.tau_ref])
        self.z_eq = float(C[0] @ self.x_eq)
        self.qp: CondensedQP | None = None
        self.solver: ProxsuiteSolver | None = None
        self.last = StepRecord()
        self.n_steps = 0
        self.n_failures = 0
        self.n_clipped = 0
        self._plan_v: np.ndarray | None = None   # the last accepted plan (QP variables)
        self._have_plan = False
        self._ref_now: float | None = None   # the shaped reference reached so far, m

    # -- setup -----------------------------------------------------------------------------
    def _scales(self):
        s = self.settings
        sx = (default_state_scale(self.state_names) if s.state_scale is None
              else np.asarray(s.state_scale, dtype=float))
        su = (default_input_scale(self._u_size, s.fill_deviation_max, s.torque_fraction)
              if s.input_scale is None else np.asarray(s.input_scale, dtype=float))
        if sx.shape != (self.nx,) or np.any(sx <= 0):
            raise ValueError(f"state_scale must be {self.nx} positive numbers, got {sx}")
        if su.shape != (N_INPUTS,) or np.any(su <= 0):
            raise ValueError(f"input_scale must be 3 positive numbers, got {su}")
        return sx, su, float(s.output_scale)

    def _weights(self):
        s = self.settings
        if s.q_stage is None:
            q_stage = np.zeros(self.nx)
            z_idx = (self.state_names.index(s.depth_state) if s.depth_state in self.state_names
                     else int(np.argmax(np.abs(self.C[0]))))
            q_stage[z_idx] = 1.0
        else:
            q_stage = np.asarray(s.q_stage, dtype=float)
        q_term = np.ones(self.nx) if s.q_term is None else np.asarray(s.q_term, dtype=float)
        for name, q in (("q_stage", q_stage), ("q_term", q_term)):
            if q.shape != (self.nx,) or np.any(q < 0):
                raise ValueError(f"{name} must be {self.nx} non-negative numbers, got {q}")
        return q_stage, q_term, np.asarray(s.r_delta, float), np.asarray(s.r_input, float)

    @property
    def limits(self) -> InputLimits:
        """Absolute input limits enforced by this MPC (fixed by the settings and ``u_eq``)."""
        s = self.settings
        tau_dev = s.torque_fraction * self.tau_ref
        fill = self.u_eq[:2]
        lo = np.array([max(-s.fill_deviation_max, -fill[0]), max(-s.fill_deviation_max, -fill[1]),
                       -tau_dev])
        hi = np.array([min(s.fill_deviation_max, 1.0 - fill[0]),
                       min(s.fill_deviation_max, 1.0 - fill[1]), tau_dev])
        du = np.array([s.fill_slew_max * s.Ts, s.fill_slew_max * s.Ts, 2.0 * tau_dev])
        return InputLimits(self.u_eq + lo, self.u_eq + hi, du)

    def setup(self) -> "TrackingMPC":
        """Build the condensed QP and the proxsuite solver (once)."""
        s = self.settings
        self._lim = self.limits
        sx, su, sz = self._scales()
        self._sx, self._su, self._sz = sx, su, sz
        self._move_si = default_move_scale(self._u_size, s.fill_slew_max * s.Ts, s.torque_fraction)
        A_s = self.A / sx[:, None] * sx[None, :]
        B_s = self.B / sx[:, None] * su[None, :]
        Cz_s = self.C * sx[None, :] / sz
        q_stage, q_term, r_delta, r_input = self._weights()
        lim = self.limits
        # the QP's bounds are backed off by more than the solver tolerance, so a solution that is
        # feasible to eps_abs is strictly inside the physical limits (fills in [0, 1])
        margin = BOUND_BACKOFF * (lim.u_max - lim.u_min) / su
        self.qp = build_condensed_qp(
            A_s, B_s, Cz_s, N=s.N, Nc=s.Nc, q_stage=q_stage, q_term=q_term, r_delta=r_delta,
            r_input=r_input, u_lo=(lim.u_min - self.u_eq) / su + margin,
            u_hi=(lim.u_max - self.u_eq) / su - margin,
            du_max=lim.du_max / su * (1.0 - BOUND_BACKOFF), z_lo=(s.z_min - self.z_eq) / sz,
            z_hi=(s.z_max - self.z_eq) / sz, slack_quadratic=s.slack_quadratic,
            slack_linear=s.slack_linear, move_scale=self._move_si / su,
            steady_inputs=np.asarray(s.steady_inputs, dtype=float))
        self._move_to_input = self._move_si / self._su   # QP move variable -> scaled input
        self._kern = StepKernels(self.nx, N_INPUTS, s.N, self.x_eq, self.u_eq, sx, su, self.z_eq,
                                 sz, self._move_to_input, lim.u_min, lim.u_max)
        self._plan_v = np.zeros(self.qp.n)
        self._make_solver()
        return self

    def _make_solver(self) -> None:
        """A fresh QP solver on the built QP (no warm state)."""
        s = self.settings
        if s.solver == "proxsuite":
            self.solver = ProxsuiteSolver(self.qp.H, self.qp.C, self.qp.lb, self.qp.ub,
                                          warm_start=s.warm_start, eps_abs=s.eps_abs, rho=s.rho,
                                          max_iter=s.max_iter, backend=s.qp_backend,
                                          mu_in=s.mu_in, verify_gap=s.verify_gap,
                                          verify_tol=s.kkt_tol, shift=self.shift_solution)
        else:
            self.solver = DaqpSolver(self.qp.H, self.qp.C, self.qp.lb, self.qp.ub)
        sv = self.solver
        self._qp_data = QPDataKernel(self.qp, self._kern.p, sv.g, sv.l, sv.u)
        self._cert = Certificate(self.qp.H, self.qp.C, sv.g, sv.lo, sv.hi)
        tol = self.settings.kkt_tol
        # a solver's own certificate at tolerances no looser than kkt_tol is the acceptance test
        self._trust_certificate = all(t <= tol for t in getattr(sv, "certificate_tol", (2 * tol,)))

    def reset(self) -> "TrackingMPC":
        """Start a new run: forget the shaped reference, the last plan, the counters and the
        solver's warm state (the built QP is kept)."""
        if self.qp is None:
            raise RuntimeError("TrackingMPC.setup() must be called before reset()")
        self._ref_now = None
        self._have_plan = False
        self.n_steps = self.n_failures = self.n_clipped = 0
        self.last = StepRecord()
        self._make_solver()
        return self

    # -- per step --------------------------------------------------------------------------
    def qp_parameters(self, x_hat, u_prev, reference, disturbance=None, y_offset=0.0):
        """Return the scaled parameter vector ``p`` of this sample (absolute inputs, SI units)."""
        if self.qp is None:
            raise RuntimeError("TrackingMPC.setup() must be called before make_step()")
        x_hat = np.asarray(x_hat, dtype=float)[:self.nx]
        u_prev = np.asarray(u_prev, dtype=float)
        ref = np.broadcast_to(np.asarray(reference, dtype=float), (self.settings.N,))
        if not (np.all(np.isfinite(x_hat)) and np.all(np.isfinite(u_prev))
                and np.all(np.isfinite(ref))):
            raise ValueError("x_hat, u_prev and reference must be finite (got NaN or inf)")
        w = np.zeros(self.nx) if disturbance is None else np.asarray(disturbance, float)
        return self.qp.pack((x_hat - self.x_eq) / self._sx, (u_prev - self.u_eq) / self._su,
                            w / self._sx, (ref - self.z_eq) / self._sz, y_offset / self._sz)

    def qp_vectors(self, x_hat, u_prev, reference, disturbance=None, y_offset=0.0):
        """Return ``(g, l, u)`` of the QP for this sample (absolute inputs, SI units)."""
        return self.qp.vectors(self.qp_parameters(x_hat, u_prev, reference, disturbance,
                                                  y_offset))

    def make_step(self, x_hat, u_prev, reference, disturbance=None, y_offset=0.0) -> np.ndarray:
        """Compute the input for this sample.

        Parameters
        ----------
        x_hat : array_like (nx,)
            Estimated absolute state (SI, paper order); extra entries (cable nodes) are ignored.
        u_prev : array_like (3,)
            Input applied in the previous sample (fill fractions, N m).
        reference : float or array_like (N,)
            Depth reference at samples k+1..k+N, m, positive down.
        disturbance : array_like (nx,), optional
            Constant additive state disturbance of the model, ``x+ = A x + B u + w`` (SI).
        y_offset : float
            Constant offset added to the model's depth output, m.

        Returns
        -------
        numpy.ndarray (3,)
            Absolute input ``[B_f, B_a, tau_em]``.
        """
        t0 = time.perf_counter()
        if self.qp is None:
            raise RuntimeError("TrackingMPC.setup() must be called before make_step()")
        k = self._kern
        self._stage(x_hat, u_prev, reference, disturbance)
        rate = self.settings.depth_rate_max
        r_now = self._ref_now
        if r_now is None:
            r_now = float(k.x @ self.C[0])      # the shaped reference starts at the estimate
        r_next = k.prepare(r_now, None if rate is None else rate * self.settings.Ts,
                           float(y_offset))
        if r_next is None:
            raise ValueError("x_hat, u_prev and reference must be finite (got NaN or inf)")
        if rate is not None:
            self._ref_now = r_next
        self._qp_data()
        v, z_in, z_box, info = self.solver.solve()
        good, certificate = self._accept(v, z_in, z_box, info)
        if good:
            self._plan_v[:] = v
            self._have_plan = True
            slack = float(v[-1]) * self._sz
        else:
            self.n_failures += 1
            self._shift_plan()
            slack = float("nan")
        k.move[:] = self._plan_v[:N_INPUTS]
        if k.finish(CLIP_TOL):
            # round-off beyond a level bound is clipped; more than CLIP_TOL of the range is
            # counted, never silently absorbed
            self.n_clipped += 1
        self.n_steps += 1
        self.last = StepRecord(ok=good, status=info.status, iterations=info.iterations,
                               solve_time_s=info.time_s, step_time_s=0.0, slack_m=slack,
                               fallback=not good, reference_m=float(k.ref[0]),
                               certificate=certificate,
                               _prediction=(self.qp.Ez, self.qp.Fz, v, k.p.copy(), self.z_eq,
                                            self._sz) if good else None)
        self.last.step_time_s = time.perf_counter() - t0
        return k.u_out.copy()

    def _stage(self, x_hat, u_prev, reference, disturbance) -> None:
        """Copy this sample's inputs into the kernel buffers (SI, absolute)."""
        k = self._kern
        k.x[:] = np.asarray(x_hat, dtype=float)[:self.nx]
        k.u[:] = u_prev
        k.target[:] = reference
        if disturbance is None:
            k.w.fill(0.0)
        else:
            k.w[:] = disturbance

    def _accept(self, v, z_in, z_box, info) -> tuple[bool, np.ndarray | None]:
        """One acceptance test: the solver's certificate if it made one at ``kkt_tol``, else
        this MPC's (primal, stationarity and multiplier-sign residuals <= ``kkt_tol``, sum of
        ``|multiplier x gap|`` <= ``kkt_tol`` ``max(1, |J|)``). Returns ``(ok, residuals)``."""
        if not info.ok:
            return False, None
        if info.certified and self._trust_certificate:
            return True, self.solver.cert.residuals.copy()
        cert = self._cert
        n = self.qp.n
        cert.v[:] = v
        cert.z[:n] = z_box
        cert.z[n:] = z_in
        tol = self.settings.kkt_tol
        ok = cert.check(tol, tol)
        return ok, cert.residuals.copy()

    def _shift_plan(self) -> None:
        """After a failure: the previous plan shifted by one sample (it stays feasible for the
        input constraints), or no move at all before the first accepted plan."""
        nu, pv = N_INPUTS, self._plan_v
        if not self._have_plan:
            pv[:] = 0.0
            return
        pv[:-1 - nu] = pv[nu:-1].copy()
        pv[-1 - nu:] = 0.0

    @property
    def _plan(self) -> np.ndarray | None:
        """The current plan of input moves, (Nc, 3), in scaled input units (None before any)."""
        if not self._have_plan:
            return None
        return (self._plan_v[:-1].reshape(self.settings.Nc, N_INPUTS) * self._move_to_input)

    def shape_reference(self, reference, x_hat) -> np.ndarray:
        """Rate-limit the depth reference over the horizon (``depth_rate_max``) and advance.

        The shaped reference starts from the estimated depth at the first call and then moves
        toward the given reference by at most ``depth_rate_max * Ts`` per sample.
        """
        ref = np.broadcast_to(np.asarray(reference, dtype=float), (self.settings.N,))
        rate = self.settings.depth_rate_max
        if rate is None:
            return ref.copy()
        if self._ref_now is None:
            self._ref_now = float(np.asarray(x_hat, dtype=float)[:self.nx] @ self.C[0])
        out = shape_reference(ref, self._ref_now, rate * self.settings.Ts)
        self._ref_now = float(out[0])
        return out

    def shift_solution(self, v: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shift a primal-dual QP solution by one sample (the warm start of the next sample).

        ``z`` holds the multipliers of the stacked rows ``[I; C]`` (the variable boxes, then the
        input levels, depth upper, depth lower), as in :class:`~mcttool.control.qp_solvers.
        ProxsuiteSolver`.
        """
        nu, Nc, N, n = N_INPUTS, self.settings.Nc, self.settings.N, self.qp.n

        def shift_blocks(a, width):
            out = np.zeros_like(a)
            out[:-width] = a[width:]
            return out

        v2 = v.copy()
        v2[:-1] = shift_blocks(v[:-1], nu)
        z2 = z.copy()
        n_du = nu * Nc
        z2[:n_du] = shift_blocks(z[:n_du], nu)
        z_in = z[n:]
        z2[n:n + n_du] = shift_blocks(z_in[:n_du], nu)
        z2[n + n_du:n + n_du + N] = shift_blocks(z_in[n_du:n_du + N], 1)
        z2[n + n_du + N:] = shift_blocks(z_in[n_du + N:], 1)
        return v2, z2


__all__ = ["MPCSettings", "TrackingMPC", "InputLimits", "StepRecord", "FILL_SLEW_MAX"]
