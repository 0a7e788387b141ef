"""Names, order and units of the plant's states, inputs and environment: defined once, here.

The public state order is the paper's (its eq. (9)): ``[u v w p_b p_r q r x y z phi theta psi]``.
Body velocities are relative to the ground, in the body frame; positions in the inertial NED frame
(origin at the mean sea surface above the anchor, z positive down); angles in rad.
"""

from __future__ import annotations

STATE_NAMES: tuple[str, ...] = (
    "u", "v", "w", "p_b", "p_r", "q", "r", "x", "y", "z", "phi", "theta", "psi",
)
STATE_UNITS: tuple[str, ...] = (
    "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s", "rad/s", "m", "m", "m", "rad", "rad", "rad",
)
STATE_LONG_NAMES: tuple[str, ...] = (
    "surge velocity", "sway velocity", "heave velocity", "main-body roll rate", "rotor spin rate",
    "pitch rate", "yaw rate", "north position", "east position", "depth", "roll", "pitch", "yaw",
)
N_STATES = len(STATE_NAMES)

INPUT_NAMES: tuple[str, ...] = ("B_f", "B_a", "tau_em")
INPUT_UNITS: tuple[str, ...] = ("1", "1", "N m")
INPUT_LONG_NAMES: tuple[str, ...] = (
    "forward tank air fill fraction", "aft tank air fill fraction",
    "electromechanical torque on the rotor (negative when generating)",
)
N_INPUTS = len(INPUT_NAMES)

# Environment seen by the plant: the current speed at the depth of the body origin, its vertical
# shear (the profile is U(Z) = U_c + dU_dz * (Z - z)), and the direction it flows toward (rad,
# clockwise from north, so 0 is a current toward +x).
ENV_NAMES: tuple[str, ...] = ("U_c", "dU_dz", "chi_c")
ENV_UNITS: tuple[str, ...] = ("m/s", "1/s", "rad")
N_ENV = len(ENV_NAMES)

# Index helpers (paper order).
IDX = {name: i for i, name in enumerate(STATE_NAMES)}
NU_IDX = tuple(IDX[n] for n in ("u", "v", "w", "p_b", "q", "r"))  # hull velocities
POS_IDX = tuple(IDX[n] for n in ("x", "y", "z"))
ATT_IDX = tuple(IDX[n] for n in ("phi", "theta", "psi"))


def cable_node_names(n_interior: int) -> tuple[str, ...]:
    """Names of the lumped-cable node states appended after the 13 paper states.

    Positions of the interior nodes first (``X1 Y1 Z1 X2 ...``, m, NED), then their velocities
    (``dX1 dY1 dZ1 ...``, m/s). Node 1 is next to the anchor.
    """
    pos = [f"{c}{k}" for k in range(1, n_interior + 1) for c in ("X", "Y", "Z")]
    vel = [f"d{c}{k}" for k in range(1, n_interior + 1) for c in ("X", "Y", "Z")]
    return tuple(pos + vel)
