"""The lumped-mass cable against analytic results: the elastic catenary (both ends fixed), the
transverse vibration of the beaded string its interior nodes form, and a free (buoyant) pendulum
swinging on it."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from mcttool.params import Params
from mcttool.plant import Plant

TOP = np.array([544.0, 0.0, 53.0])          # fixed upper end (the attachment point), NED m


def elastic_catenary(span, rise, L, w, EA):
    """Elastic catenary (Irvine) between a lower and an upper end ``rise`` above it.

    Returns the top and bottom tensions and a function giving the position (horizontal,
    height above the lower end) at unstretched arc length ``s`` from the lower end.
    """
    def shape(s, H, V):
        Vb = V - w * L
        x = H * s / EA + H / w * (np.arcsinh((Vb + w * s) / H) - np.arcsinh(Vb / H))
        z = (np.hypot(H, Vb + w * s) - np.hypot(H, Vb)) / w + (Vb * s + w * s**2 / 2) / EA
        return x, z

    def eqs(hv):
        x, z = shape(L, *hv)
        return [x - span, z - rise]

    H, V = fsolve(eqs, [4e5, 3e5], xtol=1e-13)
    assert np.allclose(eqs([H, V]), 0, atol=1e-6)
    return np.hypot(H, V), np.hypot(H, V - w * L), lambda s: shape(s, H, V)


def _body_state_for_cap(params, cap):
    x = np.zeros(13)
    x[7:10] = cap - np.array([params.x_cap, 0.0, params.z_cap])
    return x


@pytest.mark.parametrize("physics", ["as_coded", "consistent"])
def test_static_shape_matches_elastic_catenary(physics):
    params = Params.preset(physics)
    plant = Plant(params, cable="quasi_static")
    x = _body_state_for_cap(params, TOP)
    e = np.zeros(3)                                   # still water: no drag
    nodes = plant.solve_nodes(x, e).reshape(-1, 3)
    out = plant.outputs(x, [0.5, 0.5, 0.0], e)
    # As coded every element spring is EA/l over l/N: the cable's axial stiffness is EA/N.
    EA = params.EA_cable / (params.n_cable if physics == "as_coded" else 1)
    w = (params.mu_cable - params.mud_cable) * params.g
    anchor = np.array([0.0, 0.0, params.z_anchor])
    span, rise = TOP[0] - anchor[0], anchor[2] - TOP[2]
    T_top, T_bottom, shape = elastic_catenary(span, rise, params.L_cable, w, EA)
    # Top: the force on the turbine (top element tension + the half-element weight there).
    assert out["cable_tension"] == pytest.approx(T_top, rel=0.01)
    # Bottom: the model's anchor load is the first element's tension (the anchor takes no
    # weight of its own, fact sheet §6.2).
    d1 = nodes[0] - anchor
    K = params.EA_cable / (params.L_cable if physics == "as_coded" else params.cable_element_length)
    T1 = K * (np.linalg.norm(d1) - params.cable_element_length)
    assert T1 == pytest.approx(T_bottom, rel=0.01)
    # Shape: the nodes sit on the catenary at their unstretched arc lengths (5 elements: the
    # polygon cuts the curve's chords, so within 0.5 % of the span).
    s_k = params.cable_element_length * np.arange(1, params.n_cable)
    cx, cz = shape(s_k)
    dist = np.hypot(nodes[:, 0] - cx, (anchor[2] - nodes[:, 2]) - cz)
    assert dist.max() < 0.005 * span
    chord = anchor + np.outer(np.arange(1, 5) / 5, TOP - anchor)
    assert np.all(nodes[:, 2] > chord[:, 2])          # it sags below the chord


def test_beaded_string_first_mode_period():
    """Weightless, drag-free, undamped, consistent cable stretched between two fixed points:
    the 4 interior nodes are a beaded string; its first transverse mode has
    omega_1 = 2 sqrt(T/(m a)) sin(pi/(2 (n+1))) with n = 4 beads of mass m at spacing a."""
    params = Params.preset("consistent", g=9.81, mu_cable=46.0, mud_cable=46.0, Cd_cable=0.0,
                           Cid_cable=0.0)
    plant = Plant(params, cable="lumped")
    strain = 1e-3
    span = params.L_cable * (1 + strain)
    anchor = np.array([0.0, 0.0, params.z_anchor])
    top = anchor + np.array([span, 0.0, 0.0])
    x13 = _body_state_for_cap(params, top)
    n = params.n_cable - 1
    a = span / params.n_cable
    k = np.arange(1, n + 1)
    pos0 = anchor + np.outer(k * a / span, top - anchor)
    amp = 0.05
    pos0[:, 1] = amp * np.sin(np.pi * k / (n + 1))
    y0 = np.concatenate([pos0.ravel(), np.zeros(3 * n)])
    u, e, p = np.array([0.5, 0.5, 0.0]), np.zeros(3), params.to_vector()

    def rhs(_t, y):
        return plant.backend.f(np.concatenate([x13, y]), u, e, p)[13:]

    T = params.EA_cable * strain
    m = (params.mu_cable + params.rho * np.pi * params.D_cable**2 / 4) * params.cable_element_length
    omega = 2 * np.sqrt(T / (m * a)) * np.sin(np.pi / (2 * (n + 1)))
    period = 2 * np.pi / omega
    sol = solve_ivp(rhs, (0, 3 * period), y0, method="DOP853", rtol=1e-10, atol=1e-12,
                    dense_output=True)
    t = np.linspace(0, 3 * period, 6001)
    y2 = sol.sol(t)[4]                                  # Y of node 2
    crossings = t[:-1][np.diff(np.sign(y2)) < 0]        # downward zero crossings
    measured = np.diff(crossings).mean()
    assert measured == pytest.approx(period, rel=1e-3)


def test_buoyant_pendulum_period():
    """A free pendulum: the turbine, made a point body (every hydrostatic item, the cable
    attachment and both CGs at the body origin, so no load turns it), floats on a weightless,
    drag-free, stiff cable above an anchor at 700 m. Net buoyancy F up and virtual mass m_v
    give the period of a pendulum in a field F/m_v: T = 2 pi sqrt(m_v l / F), with l the
    stretched cable length; the integrated lumped plant must swing with that period."""
    base = Params.preset("consistent")
    at_origin = dict(xg_b=0.0, zg_b=0.0, xb_b=0.0, zb_b=0.0, xg_r=0.0, xb_r=0.0, x_tank_f=0.0,
                     x_tank_a=0.0, z_tank=0.0, x_cap=0.0, z_cap=0.0)
    params = base.replace(**at_origin, z_anchor=700.0, load_drag=0.0, load_rotor=0.0,
                          D_cable=0.01, mu_cable=0.08, mud_cable=0.08, Cd_cable=0.0,
                          Cid_cable=0.0, sw_ballast_mass_ignored=1.0)
    plant = Plant(params, cable="lumped")
    fills = np.array([0.5, 0.5, 0.0])
    F = ((params.md_b + params.md_r - params.m_b - params.m_r) * params.g
         + params.rho * params.g * params.V_tank * (fills[0] + fills[1]))
    m_v = params.virtual_mass_factor * (params.m_b + params.m_r)
    length = params.L_cable * (1 + F / params.EA_cable)
    period = 2 * np.pi * np.sqrt(m_v * length / F)
    theta0 = np.deg2rad(2.0)
    x13 = np.zeros(13)
    x13[7] = length * np.sin(theta0)
    x13[9] = params.z_anchor - length * np.cos(theta0)
    x = plant.expand_state(x13, np.zeros(3))
    dt = 2.0
    xs = [x[7]]
    for k in range(int(2.2 * period / dt)):
        x = plant.step(x, fills, np.zeros(3), dt, t=k * dt)
        xs.append(x[7])
    xs = np.array(xs)
    t = np.arange(xs.size) * dt
    down = np.flatnonzero((xs[:-1] > 0) & (xs[1:] <= 0))
    t_cross = t[down] + dt * xs[down] / (xs[down] - xs[down + 1])   # linear interpolation
    assert t_cross.size >= 2
    assert np.diff(t_cross).mean() == pytest.approx(period, rel=2e-3)
    assert abs(x[10:13]).max() < 1e-6          # the point body does not turn


def _slack_top(params, ratio, depth=53.0):
    """An attachment point at ``depth`` whose distance from the anchor is ``ratio`` times the
    cable length (in the x-z plane)."""
    rise = params.z_anchor - depth
    span = np.sqrt((ratio * params.L_cable) ** 2 - rise**2)
    return np.array([span, 0.0, depth])


@pytest.mark.parametrize("physics, ratio, current", [
    ("consistent", 0.75, 0.0), ("consistent", 0.75, 1.0), ("consistent", 0.85, 1.6),
    ("consistent", 0.95, 0.0), ("consistent", 1.0025, 1.6),
    ("as_coded", 0.95, 0.0), ("as_coded", 0.98, 1.6), ("as_coded", 1.0025, 1.6)])
def test_node_solve_converges_for_slack_and_taut_lines(physics, ratio, current):
    """From the catenary start the node balance converges whether the anchor-to-top distance is
    shorter than the cable (on the straight line every element would be slack, tension zero
    and the balance singular) or longer (taut); the result is an equilibrium with every element
    within the model's strain range. (As coded the cable has no seabed reaction, only the
    weight rule of fact sheet §6.2 that flips the weight of nodes sunk below the anchor, so a
    line with much of its length on the seabed has no equilibrium near it; its slack cases
    touch the seabed at most at the anchor.)"""
    params = Params.preset(physics)
    plant = Plant(params, cable="quasi_static")
    x = _body_state_for_cap(params, _slack_top(params, ratio))
    e = np.array([current, 0.0, 0.0])
    nodes = plant.solve_nodes(x, e)
    r = plant.backend.residual(x, nodes, e, plant.p)["r"]
    assert np.abs(r).max() <= 1e-5
    pts = plant.node_positions(x, e)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert lengths.max() <= params.cable_element_length * 1.03
    assert lengths.max() > params.cable_element_length       # the cable carries tension
    # no node sinks into the seabed (as coded: at most the 4 m of its weight rule)
    assert pts[1:-1, 2].max() <= params.z_anchor + (4.0 if physics == "as_coded" else 0.1)
    straight = plant.straight_cable_nodes(x).reshape(-1, 3)
    if ratio < 1:
        assert np.linalg.norm(np.diff(np.vstack([pts[0], straight, pts[-1]]), axis=0),
                              axis=1).max() < params.cable_element_length


@pytest.mark.parametrize("n_cable", [5, 20])
def test_slack_still_water_shape_is_the_catenary_with_seabed(n_cable):
    """Consistent cable, slack enough to rest partly on the seabed, in still water: the nodes
    sit on the discrete (lumped) catenary with seabed contact that the guess uses, to the seabed
    spring's give, and on the continuous elastic catenary (Jonkman 2007, eqs. 2-3/2-4) to the
    lumping error; the top tension is the discrete catenary's."""
    from mcttool.plant.catenary import catenary_profile, lumped_catenary, solve_catenary

    params = Params.preset("consistent", n_cable=n_cable)
    plant = Plant(params, cable="quasi_static")
    top = _slack_top(params, 0.75)
    x = _body_state_for_cap(params, top)
    e = np.zeros(3)
    nodes = plant.solve_nodes(x, e).reshape(-1, 3)
    w = (params.mu_cable - params.mud_cable) * params.g
    span, rise = top[0], params.z_anchor - top[2]
    lumped, H_N, V_N = lumped_catenary(span, rise, params.L_cable, w, params.EA_cable, n_cable)
    height = params.z_anchor - nodes[:, 2]
    assert np.hypot(nodes[:, 0] - lumped[:, 0], height - lumped[:, 1]).max() < 0.05
    W = w * params.cable_element_length
    out = plant.outputs(x, [0.5, 0.5, 0.0], e)
    assert out["cable_tension"] == pytest.approx(np.hypot(H_N, V_N + W / 2), rel=1e-3)
    H, V = solve_catenary(span, rise, params.L_cable, w, params.EA_cable)
    assert V < w * params.L_cable                                # part of it lies on the seabed
    assert (height < 0.1).sum() >= 1
    s = params.cable_element_length * np.arange(1, n_cable)
    cx, cz = catenary_profile(s, H, V, params.L_cable, w, params.EA_cable)
    # 5 elements of 121 m cannot follow the curve through the touchdown point (15 m off
    # there); 20 can.
    tol = 0.01 if n_cable >= 20 else 0.05
    assert np.hypot(nodes[:, 0] - cx, height - cz).max() < tol * span
