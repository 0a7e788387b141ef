"""Input, state and output scaling of the tracking MPC.

The paper's weights (its eq. (22) with ``Q_part = diag(.., 1 on z, ..)``, ``Q_term = I_13``,
``R_delta = I_3``) are unit weights. In raw SI units they would be meaningless: a torque move of
1e4 N m would cost 1e8 while a fill move of 0.01 would cost 1e-4. The controller therefore works in
scaled deviation variables

    x_s = x_dev / state_scale,   u_s = u_dev / input_scale,   z_s = z_dev / output_scale,

and the unit weights are applied to these. The scales are chosen so that "1" is a deviation of
similar operational importance in every channel:

* inputs: the allowed deviation range, so every scaled input lives in [-1, 1]
  (0.5 fill fraction for each tank, 0.2 |tau_eq| for the generator torque);
* input moves (the QP's decision variables, weighted by R_delta = I): one full-rate pump sample
  for each tank (7.45e-4 1/s * Ts = 1.49e-3 fill at Ts = 2 s) and 0.2 |tau_eq| for the torque,
  so R_delta = I makes a full-rate pump sample cost as much as 1 m of depth error held for one
  sample. (Scaling the moves by the full fill range instead would make the decision variables
  live in +-0.003 with a Hessian of condition ~5e8: proxsuite then needs milliseconds.)
* depth (the tracked output): 1 m, so the stage cost is (depth error in m)^2;
* states (used by the terminal cost Q_term = I): positions 1 m (same as the depth), body
  velocities 0.05 m/s (about the heave rate of a 10 m depth change over 200 s), body rates
  0.01 rad/s, rotor speed 0.1 rad/s (7 % of the design 1.49 rad/s), Euler angles 0.1047 rad
  (the 6 deg limit of the paper), so a 6 deg attitude error weighs like 1 m of depth error.
"""

from __future__ import annotations

import numpy as np

from mcttool.states import STATE_NAMES

# Scale per state, by name (paper order); see the module docstring for the reasoning.
_STATE_SCALE_BY_NAME = {
    "u": 0.05, "v": 0.05, "w": 0.05,
    "p_b": 0.01, "p_r": 0.1, "q": 0.01, "r": 0.01,
    "x": 1.0, "y": 1.0, "z": 1.0,
    "phi": np.deg2rad(6.0), "theta": np.deg2rad(6.0), "psi": np.deg2rad(6.0),
}


def default_state_scale(state_names: tuple[str, ...] | list[str] = STATE_NAMES) -> np.ndarray:
    """Return the documented scale of each state (SI units of that state).

    Parameters
    ----------
    state_names : sequence of str
        State names; names outside the paper's 13 get scale 1 (their own SI unit).

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    return np.array([_STATE_SCALE_BY_NAME.get(n, 1.0) for n in state_names], dtype=float)


def default_input_scale(u_eq: np.ndarray, fill_range: float = 0.5,
                        torque_fraction: float = 0.2) -> np.ndarray:
    """Return the input scale: the allowed deviation of each input from ``u_eq``.

    Parameters
    ----------
    u_eq : array_like, shape (3,)
        Operating input ``[B_f, B_a, tau_em]`` (fill fractions, N m).
    fill_range : float
        Allowed fill deviation, fill fraction (paper: 0.5).
    torque_fraction : float
        Allowed torque deviation as a fraction of ``|tau_eq|`` (paper: 0.2).

    Returns
    -------
    numpy.ndarray, shape (3,)
    """
    u_eq = np.asarray(u_eq, dtype=float)
    if u_eq.shape != (3,):
        raise ValueError(f"u_eq has shape {u_eq.shape}; expected (3,) = [B_f, B_a, tau_em]")
    tau = abs(u_eq[2])
    if tau == 0.0:
        raise ValueError("u_eq tau_em is 0 N m; the torque bound 0.2*|tau_eq| needs |tau_eq| > 0")
    return np.array([fill_range, fill_range, torque_fraction * tau])


def default_move_scale(u_eq: np.ndarray, fill_move_max: float,
                       torque_fraction: float = 0.2) -> np.ndarray:
    """Return the move scale (SI): one full-rate pump sample per tank, 0.2 |tau_eq| for torque.

    Parameters
    ----------
    u_eq : array_like, shape (3,)
        Operating input (fill fractions, N m).
    fill_move_max : float
        Largest fill change per sample, fill fraction (slew limit times Ts).
    torque_fraction : float
        Torque move scale as a fraction of ``|tau_eq|``.

    Returns
    -------
    numpy.ndarray, shape (3,)
    """
    if fill_move_max <= 0:
        raise ValueError(f"fill_move_max = {fill_move_max}; must be > 0")
    return np.array([fill_move_max, fill_move_max, torque_fraction * abs(float(u_eq[2]))])
