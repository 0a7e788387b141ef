"""At small wave amplitude the plant's heave and pitch follow the linear model's frequency
response (python-control) at the wave frequencies."""

from __future__ import annotations

import control
import numpy as np
import pytest

from mcttool.plant import Plant
from mcttool.plant.environment import ENV_HDR, ProfileEnvironment, SeaState
from mcttool.plant.trim import trim_point
from mcttool.states import STATE_NAMES

OMEGAS = (0.35, 0.7)            # rad/s: wavelengths 500 m and 126 m, periods 18 s and 9 s
VELOCITY_AMPLITUDE = 0.01       # m/s at the surface: the linear regime


def _packed(plant, env, scale):
    """The driver's environment with each wave component's amplitude scaled (per frequency)."""
    packed = plant.pack_environment(env).copy()
    nz, nf, nd = (int(v) for v in packed[:3])
    fr = ENV_HDR + 4 * nz
    cp = fr + 4 * nf
    for i in range(nf):
        packed[fr + 4 * i + 3] *= scale[i]
        for j in range(nd):
            packed[cp + 4 * (i * nd + j)] *= scale[i]
    return packed


@pytest.mark.slow
def test_heave_and_pitch_follow_the_linear_frequency_response():
    trim = trim_point(1.6, depth=50.0)              # uniform current: table and e-path agree
    plant = Plant(trim.params, cable="quasi_static")
    x_eq, u_eq, e_eq = trim.x_eq, trim.u_eq, trim.e_eq
    # long-crested waves from the south (travelling with the current), one component each
    sea = SeaState(6.0, 180.0, n_freq=2, omega_min=OMEGAS[0], omega_max=OMEGAS[1], n_dir=1)
    env = ProfileEnvironment.linear(e_eq, x_eq[9], sea=sea)
    c = sea.components(trim.params.g)
    surface = c["amplitude"][:, 0] * c["omega"]           # deep-water orbital speed at Z = 0
    scale = VELOCITY_AMPLITUDE / surface

    # linear model: A of the 3-vector linearization; the wave forcing of each frequency from the
    # plant's right-hand side at the trim (linear in the amplitude), g(t) = a cos wt + b sin wt
    A = plant.jacobians(x_eq, u_eq, e_eq)["f_x"]
    f0 = plant.rhs(x_eq, u_eq, e_eq)
    iz, ith = STATE_NAMES.index("z"), STATE_NAMES.index("theta")
    C = np.zeros((2, 13))
    C[0, iz] = C[1, ith] = 1.0
    predicted = []
    for i, om in enumerate(OMEGAS):
        only = np.zeros(2)
        only[i] = scale[i]
        packed = _packed(plant, env, only)
        plant.pack_environment = lambda _env, packed=packed: packed
        g0 = plant.rhs(x_eq, u_eq, env, t=0.0) - f0
        g1 = plant.rhs(x_eq, u_eq, env, t=np.pi / (2 * om)) - f0
        del plant.pack_environment
        # g(t) = Re((a - i b) e^{i w t}) with g(0) = a, g(T/4) = b
        sys = control.ss(A, np.column_stack([g0, g1]), C, np.zeros((2, 2)))
        H = control.frequency_response(sys, [om]).frdata[..., 0]
        predicted.append(H[:, 0] - 1j * H[:, 1])

    # the nonlinear plant in both waves at once, open loop from the trim
    packed = _packed(plant, env, scale)
    plant.pack_environment = lambda _env: packed
    dt, n = 1.0, 900
    x = x_eq.copy()
    ts = np.arange(n) * dt
    out = np.empty((n, 2))
    for k, t in enumerate(ts):
        out[k] = x[iz] - x_eq[iz], x[ith] - x_eq[ith]
        x = plant.step(x, u_eq, env, dt, t=t)
    keep = ts > 300.0                                     # after the slow modes have settled
    basis = [np.ones(keep.sum()), ts[keep]]
    for om in OMEGAS:
        basis += [np.cos(om * ts[keep]), np.sin(om * ts[keep])]
    coef = np.linalg.lstsq(np.column_stack(basis), out[keep], rcond=None)[0]
    for i, om in enumerate(OMEGAS):
        measured = coef[2 + 2 * i] - 1j * coef[3 + 2 * i]   # x = Re(X e^{iwt})
        for ch, name in enumerate(("heave", "pitch")):
            assert abs(predicted[i][ch]) > 0, name
            np.testing.assert_allclose(abs(measured[ch]), abs(predicted[i][ch]), rtol=0.05,
                                       err_msg=f"{name} amplitude at {om} rad/s")
            assert abs(np.angle(measured[ch] / predicted[i][ch])) < np.deg2rad(5), \
                f"{name} phase at {om} rad/s"


def test_the_study_sub_step_is_within_a_centimetre_of_a_fine_solution_in_the_5_m_sea():
    """The study integrates the lumped plant with 0.1 s ROS2 sub-steps (StudyConfig
    ``plant_substep_s``): in H_s = 5 m at 40 m its depth and pitch stay within 1 cm and
    0.01 deg of a 0.0125 s solution over 200 s of a varying torque."""
    from mcttool.plant import Plant
    from mcttool.plant.environment import SEA_STATES, ProfileEnvironment
    from mcttool.plant.simulator import IntegratorSettings
    from mcttool.plant.trim import trim_point
    from mcttool.states import IDX

    trim = trim_point(depth=40.0)
    runs = {}
    for h in (0.0125, 0.1):
        plant = Plant(trim.params, cable="lumped", integrator=IntegratorSettings("ros2", h))
        x = plant.expand_state(trim.x_eq, trim.e_eq)
        out = []
        for k in range(100):
            u = trim.u_eq.copy()
            u[2] *= 1.0 + 0.1 * np.sin(2.0 * np.pi * k / 50.0)
            env = ProfileEnvironment.linear(trim.e_eq, float(x[IDX["z"]]), sea=SEA_STATES["irma"])
            x = plant.step(x, u, env, 2.0, t=2.0 * k)
            out.append((x[IDX["z"]], np.degrees(x[IDX["theta"]])))
        runs[h] = np.array(out)
    err = np.abs(runs[0.1] - runs[0.0125]).max(axis=0)
    assert np.ptp(runs[0.0125][:, 1]) > 0.5          # the sea moves the hull
    assert err[0] < 0.01 and err[1] < 0.01, err
