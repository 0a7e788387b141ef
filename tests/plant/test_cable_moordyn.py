"""The consistent cable against MoorDyn v2 (MoorDyn-C through its Python wrapper), the field's
lumped-mass mooring code: the same line (length, EA, mass and diameter, drag and added-mass
coefficients, anchor, attachment point, current profile) in both, compared in its static top
force and node positions at design trims, and in the period of its first transverse mode in
still water: at equal discretisation (5 elements) within 1 %, and the 20-element variant
against a converged MoorDyn line (50 segments) within 0.5 %.

Matching choices (MoorDyn input names): ``Cd`` = ``Cd_cable`` (the loading function
``f_n(90 deg) = 1``), ``CdAx`` = ``Cd_cable f_t(0)`` (the tangential loading function for flow
along the cable, fact sheet §6.2), ``Ca`` = ``CaAx`` = 1 (the consistent node mass adds the
displaced mass in every direction), ``EI`` = 0, seabed at the anchor depth. MoorDyn's initial
condition ignores the current, so the line is then run with the current until it is at rest;
for the statics its internal damping is one critical damping ratio (``BA = -1``, it does not
change an equilibrium), for the free vibration it is the model's ``Cid_cable``, integrated by
RK4 (MoorDyn's default RK2 amplifies undamped oscillations: the 50-segment line's axial modes,
near 400 rad/s, grow at the 1 ms step).
"""

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.plant import Plant
from mcttool.plant.trim import trim_point

moordyn = pytest.importorskip("moordyn")

#: Design trims (current at the turbine m/s, depth m, shear 1/s) of the consistent plant.
TRIMS = [(1.6, 50.0, 0.0), (2.0, 100.0, -0.004), (1.0, 150.0, 0.0)]
NED = np.array([1.0, -1.0, -1.0])       # NED <-> MoorDyn's x, y, z-up frame (a half turn)


def _f_t(beta):
    """Tangential loading function of fact sheet §6.2."""
    return (-0.1945 + 0.203 * np.cos(beta) + 0.1945 * np.sin(beta)
            - 0.0681 * np.sin(2 * beta))


def _write_line(folder, P, top_ned, n_seg, current, z_body, drag=True, damping=-1.0,
                transverse=0.0, scheme="RK2"):
    """MoorDyn input file and ``current_profile.txt`` for the cable; returns the file and the
    top point in MoorDyn's frame. ``current = (U_c, dU_dz, chi_c)`` as in mcttool; ``transverse``
    adds a uniform current along -y (NED), used to bow the line before a free vibration."""
    folder.mkdir(parents=True, exist_ok=True)
    cd, cd_ax = (P.Cd_cable, P.Cd_cable * _f_t(0.0)) if drag else (0.0, 0.0)
    top = np.asarray(top_ned) * NED
    text = f"""MoorDyn v2 input: the mcttool mooring cable
---------------------- LINE TYPES -----------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI   Cd     Ca    CdAx    CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)  (-)  (-)   (-)     (-)
cable  {P.D_cable:.10g}  {P.mu_cable:.10g}  {P.EA_cable:.10g}  {damping:.10g}  0.0  {cd:.10g}  1.0  {cd_ax:.10g}  1.0
---------------------- POINTS ---------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID) (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1     Fixed    0.0  0.0  {-P.z_anchor:.10g}  0  0  0  0
2     Coupled  {top[0]:.10g}  {top[1]:.10g}  {top[2]:.10g}  0  0  0  0
---------------------- LINES ----------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (ID)     (ID)      (m)       (-)      (-)
1     cable       1        2        {P.L_cable:.10g}   {n_seg}   -
---------------------- OPTIONS -----------------------------------------
{P.g:.10g}  g
{P.rho:.10g}  rho
{P.z_anchor:.10g}  WtrDpth
1  Currents
1e-7  threshIC
1000  TmaxIC
0.001  dtM
{scheme}  tScheme
1  disableOutput
1  disableOutTime
------------------------- END -------------------------------------
"""
    (folder / "line.txt").write_text(text)
    U, dU, chi = current
    rows = ["MoorDyn steady currents: mcttool's linear profile", "about the turbine depth",
            "z (m), ux (m/s), uy (m/s), uz (m/s)"]
    for z in np.linspace(-P.z_anchor - 5.0, 0.0, 67):       # linear: interpolation is exact
        speed = U + dU * (-z - z_body)
        ux, uy = speed * np.cos(chi), -(speed * np.sin(chi) + transverse)
        rows.append(f"{z:.6f} {ux:.12g} {uy:.12g} 0")
    (folder / "current_profile.txt").write_text("\n".join(rows) + "\n")
    return str(folder / "line.txt"), top


def _settle(system, top, seconds, dt=0.5):
    force = None
    for k in range(int(seconds / dt)):
        force = moordyn.Step(system, list(top), [0.0, 0.0, 0.0], k * dt, dt)
    return np.asarray(force)


def moordyn_statics(folder, P, top_ned, n_seg, current, z_body):
    """MoorDyn's line at rest: node positions (NED, anchor first) and the force on the top
    point (NED, N)."""
    path, top = _write_line(folder, P, top_ned, n_seg, current, z_body)
    system = moordyn.Create(path)
    try:
        moordyn.Init(system, list(top), [0.0, 0.0, 0.0])
        force = _settle(system, top, 150.0)
        line = moordyn.GetLine(system, 1)
        nodes = np.array([moordyn.GetLineNodePos(line, i) for i in range(n_seg + 1)])
    finally:
        moordyn.Close(system)
    return nodes * NED, force * NED


def moordyn_transverse_period(folder, P, top_ned, n_seg, seconds=110.0, dt=0.05):
    """Period (s) of the free transverse vibration in still water: the line is bowed by a
    uniform transverse current of 0.3 m/s, then released (no current, no drag) from that
    state; the mean transverse offset of the interior nodes is timed between its downward
    zero crossings."""
    bow, top = _write_line(folder / "bow", P, top_ned, n_seg, (0.0, 0.0, 0.0), 0.0,
                           transverse=0.3)
    free, _ = _write_line(folder / "free", P, top_ned, n_seg, (0.0, 0.0, 0.0), 0.0,
                          drag=False, damping=P.Cid_cable, scheme="RK4")
    state = str(folder / "bowed.state")
    system = moordyn.Create(bow)
    try:
        moordyn.Init(system, list(top), [0.0, 0.0, 0.0])
        _settle(system, top, 100.0)
        moordyn.SaveState(system, state)
    finally:
        moordyn.Close(system)
    system = moordyn.Create(free)
    try:
        moordyn.Init_NoIC(system, list(top), [0.0, 0.0, 0.0])
        moordyn.LoadState(system, state)
        line = moordyn.GetLine(system, 1)
        t = dt * np.arange(1, int(seconds / dt) + 1)
        y = np.empty(t.size)
        for k, tk in enumerate(t):
            moordyn.Step(system, list(top), [0.0, 0.0, 0.0], tk - dt, dt)
            y[k] = np.mean([moordyn.GetLineNodePos(line, i)[1] for i in range(1, n_seg)])
    finally:
        moordyn.Close(system)
    down = np.flatnonzero((y[:-1] > 0) & (y[1:] <= 0))
    crossings = t[down] + dt * y[down] / (y[down] - y[down + 1])
    assert crossings.size >= 4
    return float(np.diff(crossings).mean())


def mcttool_transverse_period(P, top_ned):
    """Period (s) of the first transverse mode of the consistent lumped cable in still water,
    top fixed: the eigenvalues of ``K phi = omega^2 m phi`` with the node stiffness
    ``K = -dF/dn`` of the generated node balance and the consistent node mass
    ``(mu + mu_a) l_e``; the transverse (y) modes are those with their motion along y."""
    plant = Plant(P, cable="quasi_static")
    x = _state_for_cap(P, top_ned)
    nodes = plant.solve_nodes(x, np.zeros(3))
    K = -plant.backend.residual(x, nodes, np.zeros(3), plant.p)["r_n"]
    assert np.allclose(K, K.T, atol=1e-6 * np.abs(K).max())      # still water: conservative
    m = (P.mu_cable + P.rho * np.pi * P.D_cable**2 / 4) * P.cable_element_length
    w2, modes = np.linalg.eigh(0.5 * (K + K.T) / m)
    along_y = np.abs(modes[1::3]).sum(axis=0) > 0.99 * np.abs(modes).sum(axis=0)
    return float(2 * np.pi / np.sqrt(w2[along_y].min()))


def _state_for_cap(P, cap):
    x = np.zeros(13)
    x[7:10] = np.asarray(cap) - np.array([P.x_cap, 0.0, P.z_cap])
    return x


@pytest.fixture(scope="module")
def trims():
    params = Params.preset("consistent")
    return {c: trim_point(c[0], depth=c[1], shear=c[2], params=params) for c in TRIMS}


def _compare_statics(tmp_path, trim, n_cable, n_seg):
    """(relative top-force difference, node distance / element length) of mcttool's n_cable
    cable against MoorDyn's n_seg line at the trim's attachment point and current."""
    P = Params.preset("consistent", n_cable=n_cable)
    plant = Plant(P, cable="quasi_static")
    cap = trim.nodes[-1]
    x = _state_for_cap(P, cap)
    nodes = plant.node_positions(x, trim.e_eq)
    out = plant.outputs(x, trim.u_eq, trim.e_eq)
    force = np.array([out["cable_fx"], out["cable_fy"], out["cable_fz"]])
    md_nodes, md_force = moordyn_statics(tmp_path / f"s{n_seg}", P, cap, n_seg, trim.e_eq,
                                         trim.x_eq[9])
    # nodes at the same unstretched arc length: MoorDyn node j * n_seg / n_cable
    common = [j for j in range(n_cable + 1) if (j * n_seg) % n_cable == 0]
    dist = max(np.linalg.norm(nodes[j] - md_nodes[j * n_seg // n_cable]) for j in common)
    return (np.linalg.norm(force) / np.linalg.norm(md_force) - 1,
            np.linalg.norm(force - md_force) / np.linalg.norm(md_force),
            dist / P.cable_element_length)


@pytest.mark.slow
@pytest.mark.parametrize("condition", TRIMS, ids=lambda c: f"U{c[0]}-z{c[1]:g}-S{c[2]}")
def test_static_line_matches_moordyn_at_design_trims(tmp_path, trims, condition):
    trim = trims[condition]
    rel, vec, dist = _compare_statics(tmp_path, trim, 5, 5)
    print(f"{condition}: 5 vs MoorDyn 5: tension {rel:+.4%}, force vector {vec:.4%}, "
          f"nodes {dist:.4%} of an element")
    assert abs(rel) < 0.01 and vec < 0.01 and dist < 0.01
    rel, vec, dist = _compare_statics(tmp_path, trim, 20, 50)
    print(f"{condition}: 20 vs MoorDyn 50: tension {rel:+.4%}, force vector {vec:.4%}, "
          f"nodes {dist:.4%} of an element")
    assert abs(rel) < 0.005 and vec < 0.005 and dist < 0.005


@pytest.mark.slow
@pytest.mark.parametrize("n_cable, n_seg, tol", [(5, 5, 0.01), (20, 50, 0.005)])
def test_first_transverse_mode_matches_moordyn(tmp_path, trims, n_cable, n_seg, tol):
    """Still water, top held at the 1.6 m/s design trim's attachment point, turned into the
    x-z plane."""
    cap = trims[TRIMS[0]].nodes[-1]
    top = np.array([np.hypot(cap[0], cap[1]), 0.0, cap[2]])
    P = Params.preset("consistent", n_cable=n_cable)
    ours = mcttool_transverse_period(P, top)
    theirs = moordyn_transverse_period(tmp_path, P, top, n_seg)
    print(f"first transverse mode, {n_cable} vs MoorDyn {n_seg}: {ours:.4f} s vs "
          f"{theirs:.4f} s ({ours / theirs - 1:+.4%})")
    assert ours == pytest.approx(theirs, rel=tol)
