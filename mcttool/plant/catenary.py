"""The elastic catenary with seabed contact: the starting guess of the cable node solve.

A uniform cable of unstretched length ``L``, submerged weight ``w`` per metre and axial stiffness
``EA`` hangs in still water between an anchor on the seabed and an upper end a horizontal span
``h`` and a rise ``v`` away. With ``H`` the horizontal and ``V`` the vertical tension at the upper
end, the closed-form profile is (Irvine, *Cable Structures*, MIT Press 1981, §2.2; with seabed
contact and no seabed friction, Jonkman, NREL/TP-500-41958, 2007, eqs. 2-1 to 2-4 with
``C_B = 0``):

fully suspended (``V >= w L``), ``V_a = V - w L`` the vertical tension at the anchor::

    x(s) = H s / EA + H / w [asinh((V_a + w s) / H) - asinh(V_a / H)]
    z(s) = [sqrt(H^2 + (V_a + w s)^2) - sqrt(H^2 + V_a^2)] / w + (V_a s + w s^2 / 2) / EA

resting on the seabed over ``L_B = L - V / w`` from the anchor (``V < w L``), ``s' = s - L_B``::

    x(s) = s (1 + H / EA)                                                  for s <= L_B
    x(s) = L_B + H / w asinh(w s' / H) + H s / EA                          for s >  L_B
    z(s) = H / w [sqrt(1 + (w s' / H)^2) - 1] + w s'^2 / (2 EA)            for s >  L_B

``x`` horizontal from the anchor, ``z`` up from it, ``s`` the unstretched arc length from the
anchor. ``H, V`` follow from ``x(L) = h, z(L) = v`` by Newton (scipy ``root``) from the starting
point of Peyrot and Goulois (J. Struct. Div. ASCE 105, 1979), the one MAP and MoorDyn use.

The lumped cable carries its weight at the nodes, ``W = w L / N`` at each interior node, so its
still-water equilibrium is the *discrete* form of the same catenary, from the node balances:
the horizontal tension ``H`` is the same in every element and the vertical one drops by ``W``
at every node, ``V_k = V_N - (N - k) W`` in element ``k`` (``k = 1`` at the anchor); an element
with ``V_k <= 0`` rests on the seabed (``V_k = 0``). Element ``k`` has tension
``T_k = sqrt(H^2 + V_k^2)``, stretched length ``l_e (1 + T_k / EA)`` and direction
``(H, V_k) / T_k``; ``H, V_N`` follow from the elements summing to the span ``(h, v)``. For
long elements (few nodes, a low ``H / w``) it differs much from the continuous curve sampled
at the nodes, whose chords near the touchdown point are far shorter than the elements, so
the lumped form is the guess. The nodes lie in the vertical plane through the anchor and the
upper end (the current's direction when the upper end is above the anchor).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, root

#: Horizontal tension floor of the solve (N): keeps ``H / w`` and the asinh finite.
_H_MIN = 1.0


def catenary_profile(s, H: float, V: float, L: float, w: float, EA: float):
    """Horizontal and vertical position (m) from the anchor at unstretched arc length ``s``."""
    s = np.asarray(s, dtype=float)
    if V >= w * L:                                   # fully suspended
        Va = V - w * L
        x = H * s / EA + H / w * (np.arcsinh((Va + w * s) / H) - np.arcsinh(Va / H))
        z = (np.hypot(H, Va + w * s) - np.hypot(H, Va)) / w + (Va * s + w * s**2 / 2) / EA
        return x, z
    LB = L - V / w                                   # length resting on the seabed
    sp_ = np.maximum(s - LB, 0.0)
    x = np.where(s <= LB, s * (1 + H / EA),
                 LB + H / w * np.arcsinh(w * sp_ / H) + H * s / EA)
    z = H / w * (np.sqrt(1 + (w * sp_ / H) ** 2) - 1) + w * sp_**2 / (2 * EA)
    return x, z


def _start(h: float, v: float, L: float, w: float) -> tuple[float, float]:
    """Peyrot-Goulois starting tensions (H, V) for the catenary solve."""
    chord2 = h**2 + v**2
    if L**2 <= chord2:
        lam = 0.2                                    # taut: a shallow sag
    else:
        lam = np.sqrt(3 * ((L**2 - v**2) / max(h, 1e-3 * L) ** 2 - 1))
    H = max(abs(w * h / (2 * lam)), _H_MIN)
    V = w / 2 * (v / np.tanh(lam) + L)
    return H, V


def solve_catenary(h: float, v: float, L: float, w: float, EA: float) -> tuple[float, float]:
    """Upper-end tensions ``(H, V)`` (N) of the elastic catenary spanning ``h`` by ``v`` (m).

    Raises
    ------
    RuntimeError
        No catenary spans the ends (e.g. the cable is shorter than ``v`` plus the span it can
        lie on the seabed) or the solve did not converge.
    """
    def resid(q):
        H, V = _H_MIN + np.exp(q[0]), q[1]
        x, z = catenary_profile(L, H, V, L, w, EA)
        return [(x - h) / L, (z - v) / L]

    H0, V0 = _start(h, v, L, w)
    sol = root(resid, [np.log(max(H0 - _H_MIN, 1e-6)), V0], method="hybr", options={"xtol": 1e-12})
    if not sol.success or np.max(np.abs(resid(sol.x))) > 1e-9:
        raise RuntimeError(f"no elastic catenary of {L:.1f} m spans {h:.1f} m by {v:.1f} m "
                           f"({sol.message})")
    return _H_MIN + float(np.exp(sol.x[0])), float(sol.x[1])


def _lumped_polygon(H: float, VN: float, n: int, l_e: float, W: float, EA: float):
    """Node offsets (x, z) from the anchor of the lumped catenary with top-element tensions
    ``(H, VN)``; shape ``(n, 2)`` (nodes 1..n, the last the upper end)."""
    V = np.maximum(VN - (n - np.arange(1, n + 1)) * W, 0.0)
    T = np.hypot(H, V)
    stretched = l_e * (1 + T / EA)
    return np.cumsum(np.column_stack([stretched * H / T, stretched * V / T]), axis=0)


def lumped_catenary(h: float, v: float, L: float, w: float, EA: float, n: int):
    """The lumped cable's still-water equilibrium spanning ``h`` by ``v``: the discrete
    catenary above.

    Returns
    -------
    offsets : ndarray (n - 1, 2)
        Interior node offsets (x, z) from the anchor, m.
    H, V_N : float
        Horizontal and vertical tension of the top element, N.

    Solved as two nested monotone root searches (scipy ``brentq``): for a horizontal tension
    ``H`` the top-element vertical tension ``V_N`` that gives the rise ``v`` (the rise grows
    with ``V_N``), and the ``H`` whose polygon then spans ``h`` (the span grows with ``H``).
    With few elements and a slack line ``H`` is far below the node weight, the elements are
    nearly flat or nearly vertical, and a joint Newton solve in ``(H, V_N)`` stalls.

    Raises
    ------
    RuntimeError
        No lumped catenary spans the ends (beyond 5 % strain, or so slack it would fold).
    """
    l_e, W = L / n, w * L / n
    if v <= 0.0:
        raise RuntimeError(f"the upper end is not above the anchor (rise {v:.1f} m)")
    H_lo, H_hi, V_hi = 1e-6 * w * L, 0.05 * EA, n * W + 0.05 * EA

    def end(H, VN):
        return _lumped_polygon(H, VN, n, l_e, W, EA)[-1]

    def top_tension(H):
        return brentq(lambda VN: end(H, VN)[1] - v, 0.0, V_hi, xtol=1e-9 * W)

    def span_error(H):
        return end(H, top_tension(H))[0] - h

    if span_error(H_lo) > 0 or span_error(H_hi) < 0:
        raise RuntimeError(f"no lumped catenary of {n} elements spans {h:.1f} m by {v:.1f} m")
    H = brentq(span_error, H_lo, H_hi, xtol=1e-12 * EA, rtol=1e-14)
    VN = top_tension(H)
    return _lumped_polygon(H, VN, n, l_e, W, EA)[:-1], H, VN


def catenary_nodes(anchor, top, L: float, w: float, EA: float, n_elements: int,
                   current_dir=(1.0, 0.0)) -> np.ndarray:
    """Interior node positions (NED, m, shape ``(n_elements - 1, 3)``) of the lumped cable's
    still-water equilibrium (:func:`lumped_catenary`) between ``anchor`` (on the seabed) and
    ``top``.

    Falls back to a cable lying on the seabed toward the top and rising straight up to it when
    no catenary spans the ends (a cable so slack that it would fold on the seabed, or one
    stretched beyond what its ``EA`` allows, for which the shape is only a starting guess),
    and to the straight line for a cable without submerged weight (``w <= 0``).
    """
    anchor, top = np.asarray(anchor, float), np.asarray(top, float)
    if w <= 0.0:
        k = np.arange(1, n_elements)[:, None] / n_elements
        return anchor + k * (top - anchor)
    d = top[:2] - anchor[:2]
    h = float(np.hypot(*d))
    v = float(anchor[2] - top[2])                    # NED: up is -z
    e_h = d / h if h > 1e-6 * L else np.asarray(current_dir, float) / np.hypot(*current_dir)
    try:
        x, z = lumped_catenary(h, v, L, w, EA, n_elements)[0].T
    except RuntimeError:
        s = L * np.arange(1, n_elements) / n_elements
        LB = max(L - v, 0.0)                         # folded: on the seabed, then straight up
        x = np.where(s <= LB, s * min(1.0, h / max(LB, 1e-9)), h)
        z = np.maximum(s - LB, 0.0)
    nodes = np.empty((n_elements - 1, 3))
    nodes[:, :2] = anchor[:2] + np.outer(x, e_h)
    nodes[:, 2] = anchor[2] - z
    return nodes
