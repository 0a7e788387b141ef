"""Self-contained meshcat scenes of the turbine, written as static HTML without a server.

``meshcat.Visualizer()`` always spawns a zmq/http server; here the drawing commands are recorded
in-process by :class:`RecordingWindow`, which keeps meshcat's own scene tree
(:mod:`meshcat.servers.tree`) exactly as the server would and renders it into meshcat's static
page (the three.js bundle ``viewer/dist/main.min.js`` inlined, every command a base64 msgpack
blob with single-precision floats, replayed synchronously in tree order). The page opens with no
network and plays the :class:`meshcat.animation.Animation`; orbit and zoom with the mouse, play,
pause and scrub under "Open Controls" -> Animations.

Scene tree (under ``/meshcat/mct``)
-----------------------------------
``turbine`` (animated pose) with ``hull``, ``nose``, ``chamber`` (translucent shell),
``tank_fore``/``tank_aft`` (``air`` scaled along x by the fill fraction ``B_f``/``B_a``),
struts, ``attachment`` and ``rotor`` (hub, 3 blades; animated azimuth); ``cable/seg{i}``
(unit segments placed and scaled between consecutive nodes, anchor first) and ``cable/node{i}``;
``seabed`` (top face at ``z_anchor``), ``anchor``; ``current/arrow{j}`` (at depth ``d_j``, along
the flow heading, ``shaft`` length and ``head`` position proportional to the speed) and
``current/staff``. Tracks that never change are set once, not animated.

Frames
------
The scene is modelled in the inertial NED frame of the plant (x north, y east, z down, origin at
the mean sea surface above the anchor). The viewer is z-up, so the root node ``/meshcat/mct``
carries the fixed transform ``T_view = Rx(pi) @ Trans(-p_ref)``: a half turn about north (y east
-> y west, z down -> z up, a proper rotation) after moving the reference point ``p_ref`` (the mean
turbine position of the run, m, NED) to the viewer origin, so the camera orbits the turbine.
Every child of the root is placed in NED coordinates. The turbine node carries the body-to-NED
pose ``[Rzyx(phi, theta, psi), (x, y, z)]`` (body frame: origin on the shaft axis at the rotor
face, x forward to the nose, y starboard, z down).
"""

from __future__ import annotations

import base64
import math
import os
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcttool.kinematics import Rzyx
from mcttool.params import Params

__all__ = ["SceneSettings", "SceneInfo", "RecordingWindow", "build_scene", "write_scene",
           "scene_frames", "VIEW_FROM_NED"]

#: Rotation taking NED components to the viewer's z-up frame (half turn about north).
VIEW_FROM_NED = np.diag([1.0, -1.0, -1.0])

_ROOT = "mct"
_RECORDABLE = ("set_object", "set_transform", "set_property", "set_animation", "delete")
_UUID_NAMESPACE = uuid.UUID("6d637474-6f6f-6c2d-7363-656e652d7669")


@dataclass(frozen=True)
class SceneSettings:
    """How a run is drawn and animated.

    Attributes
    ----------
    fps : float
        Frame rate of the animation clip, 1/s (keyframe times are ``frame / fps``).
    time_compression : float or None
        Simulated seconds per second of playback. ``None``: play the whole run in
        ``playback_duration`` seconds (never slower than real time).
    playback_duration : float
        Playback length used when ``time_compression`` is ``None``, s (24 h -> 60 s: 1440x).
    max_keyframes : int
        Most pose keyframes kept; the run is subsampled evenly (first and last sample kept).
    max_rotor_keys : int
        Budget of rotor keyframes. The rotor gets extra keys so that it turns less than a sixth
        of a revolution between keys (a 3-blade rotor looks the same after a third); when that
        needs more keys than this, the rotor is drawn at the sampled azimuths only
        (stroboscopic, reported in :class:`SceneInfo`).
    cable_display_radius : float
        Drawn cable radius, m (the real 0.08 m is sub-pixel at scene scale).
    current_depths : tuple of float
        Depths of the current-profile arrows when the frames carry no profile, m, positive down.
    arrow_scale : float
        Arrow length per unit current speed, m per (m/s).
    glyph_offset : tuple of float
        Position of the current-glyph column relative to ``p_ref`` (north, east), m.
    camera_offset : tuple of float
        Camera position relative to the mean turbine position, viewer frame (z up), m.
    repetitions : int
        Times the animation loops.
    """

    fps: float = 30.0
    time_compression: float | None = None
    playback_duration: float = 60.0
    max_keyframes: int = 400
    max_rotor_keys: int = 6000
    cable_display_radius: float = 0.6
    current_depths: tuple[float, ...] = (0.0, 40.0, 80.0, 120.0, 160.0, 200.0, 240.0, 280.0)
    arrow_scale: float = 15.0
    glyph_offset: tuple[float, float] = (50.0, -30.0)
    camera_offset: tuple[float, float, float] = (-60.0, -140.0, 75.0)
    repetitions: int = 1000

    def __post_init__(self):
        _check_positive("fps", self.fps)
        _check_positive("playback_duration", self.playback_duration)
        if self.time_compression is not None:
            _check_positive("time_compression", self.time_compression)
        if self.max_keyframes < 2:
            raise ValueError(f"max_keyframes = {self.max_keyframes} must be >= 2")
        if self.max_rotor_keys < 2:
            raise ValueError(f"max_rotor_keys = {self.max_rotor_keys} must be >= 2")
        _check_positive("cable_display_radius", self.cable_display_radius)
        _check_positive("arrow_scale", self.arrow_scale)
        if self.repetitions < 1:
            raise ValueError(f"repetitions = {self.repetitions} must be >= 1")


@dataclass(frozen=True)
class SceneInfo:
    """What a scene shows (returned by :func:`build_scene` / :func:`write_scene`).

    Attributes
    ----------
    n_keyframes : int
        Pose keyframes in the animation.
    duration : float
        Playback length, s.
    time_compression : float
        Simulated seconds per playback second.
    rotor_motion : str
        ``"continuous"`` (keys dense enough to show the spin) or ``"stroboscopic"``.
    n_rotor_keys : int
    reference_point : tuple of float
        ``p_ref``, NED, m: the point moved to the viewer origin.
    n_bytes : int
        Size of the HTML page, bytes (UTF-8).
    """

    n_keyframes: int
    duration: float
    time_compression: float
    rotor_motion: str
    n_rotor_keys: int
    reference_point: tuple[float, float, float]
    n_bytes: int

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _check_positive(name, value):
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value} must be finite and > 0")


# ---------------------------------------------------------------------------------------------
# recording window: meshcat's scene tree and static page, no sockets
# ---------------------------------------------------------------------------------------------
class RecordingWindow:
    """In-process stand-in for ``meshcat.visualizer.ViewerWindow``.

    ``meshcat.Visualizer(window=RecordingWindow())`` sends its commands here; they are kept in
    meshcat's scene tree with the server's rules (a new object clears the node's properties, a
    delete removes the subtree) and :meth:`get_scene` renders the static page.
    """

    def __init__(self):
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        if kind not in _RECORDABLE:
            raise ValueError(f"meshcat command {kind!r} cannot be recorded in a static scene "
                             f"(allowed: {', '.join(_RECORDABLE)})")
        # single-precision floats: 5 instead of 9 bytes a number, ~1e-4 m at scene scale
        blob = umsgpack.packb(data, force_float_precision="single")
        path = [p for p in data["path"].split("/") if p]
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = blob, []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = blob
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(blob)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = blob
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def commands(self) -> list[bytes]:
        """The recorded msgpack blobs in replay order (the server's ``get_scene`` order)."""
        from meshcat.servers.tree import walk

        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        """The static HTML page: meshcat's template with the viewer bundle inlined.

        The server's page replays each blob with ``fetch(data:...)``, whose promises may settle
        in any order; an animation replayed before its target object would bind to a node the
        object then replaces. The blobs are therefore decoded synchronously, in tree order.
        """
        import meshcat

        bundle_path = os.path.join(meshcat.viewer_assets_path(), "dist", "main.min.js")
        with open(bundle_path, encoding="utf-8") as f:
            bundle = f.read()
        blobs = ",\n".join(f'"{base64.b64encode(b).decode("ascii")}"' for b in self.commands())
        return _PAGE.replace("{mainminjs}", bundle).replace("{commands}", blobs)


_PAGE = """<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
{mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            var mcttool_commands = [
{commands}
            ];
            for (const b64 of mcttool_commands) {
                viewer.handle_command_bytearray(Uint8Array.from(atob(b64), c => c.charCodeAt(0)));
            }
        </script>
        <style>
            body {margin: 0; }
            #meshcat-pane {
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


# ---------------------------------------------------------------------------------------------
# frames: arrays from a Plant.simulate dataset (or any mapping of arrays)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Frames:
    time: np.ndarray            # (n,), s
    eta: np.ndarray             # (n, 6): x y z phi theta psi, m and rad
    azimuth: np.ndarray         # (n,), rotor azimuth, rad
    nodes: np.ndarray           # (n, N+1, 3): cable nodes anchor -> attachment, NED, m
    fill: np.ndarray | None     # (n, 2): B_f, B_a
    depths: np.ndarray          # (m,), m
    speed: np.ndarray           # (n, m), m/s
    heading: np.ndarray         # (n,), direction the current flows toward, rad from north


def _var(frames, name) -> np.ndarray:
    return np.asarray(frames[name], dtype=float)


def _has(frames, name) -> bool:
    return name in frames   # a Dataset is a Mapping of its variables and coordinates


def scene_frames(frames, params: Params, nodes=None,
                 current_depths=SceneSettings.current_depths) -> _Frames:
    """Collect the arrays a scene needs from ``frames``; missing or bad values raise.

    Parameters
    ----------
    frames : xarray.Dataset or mapping of arrays
        ``time`` (s), ``x y z phi theta psi`` (m, rad), ``p_r`` (rad/s) or ``psi_r`` (rad);
        lumped-cable nodes ``X1 Y1 Z1 ...`` (m, NED) unless ``nodes`` is given or the
        quasi-static nodes are computed (needs all 13 states and ``U_c dU_dz chi_c``);
        optional ``B_f B_a`` and ``current_speed`` with dims ``(time, depth)`` or ``(depth,)``.
    params : Params
    nodes : array (n, N+1, 3), optional
        Cable nodes anchor -> attachment point, NED, m.
    current_depths : sequence of float
        Arrow depths when the frames carry no ``current_speed`` profile, m.
    """
    from mcttool.states import STATE_NAMES, cable_node_names

    missing = [n for n in ("time", "x", "y", "z", "phi", "theta", "psi") if not _has(frames, n)]
    if missing:
        raise ValueError(f"frames lack {missing}; a scene needs time, x, y, z, phi, theta, psi")
    t = _var(frames, "time")
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError(f"frames time must be 1-D, strictly increasing, >= 2 samples; got "
                         f"shape {t.shape}")
    eta = np.column_stack([_var(frames, n) for n in ("x", "y", "z", "phi", "theta", "psi")])
    if not np.all(np.isfinite(eta)):
        bad = int(np.argmax(~np.all(np.isfinite(eta), axis=1)))
        raise ValueError(f"frames pose is not finite at time {t[bad]} s (sample {bad})")
    if np.any(eta[:, 2] > params.z_anchor):
        raise ValueError(f"turbine depth {eta[:, 2].max():.1f} m is below the seabed at "
                         f"{params.z_anchor} m")
    if _has(frames, "psi_r"):
        azimuth = _var(frames, "psi_r")
    elif _has(frames, "p_r"):
        p_r = _var(frames, "p_r")
        # psi_r' = p_r (fact sheet §1.4), trapezoidal rule, psi_r(0) = 0
        azimuth = np.concatenate([[0.0], np.cumsum(0.5 * (p_r[1:] + p_r[:-1]) * np.diff(t))])
    else:
        raise ValueError("frames need the rotor spin p_r (rad/s) or the azimuth psi_r (rad)")
    n = t.size
    if nodes is not None:
        nodes = np.asarray(nodes, dtype=float)
        if nodes.ndim != 3 or nodes.shape[0] != n or nodes.shape[2] != 3 or nodes.shape[1] < 2:
            raise ValueError(f"nodes has shape {nodes.shape}, expected ({n}, N+1 >= 2, 3)")
    elif _has(frames, "X1"):
        k = 1
        while _has(frames, f"X{k + 1}"):
            k += 1
        names = cable_node_names(k)[:3 * k]
        inner = np.column_stack([_var(frames, nm) for nm in names]).reshape(n, k, 3)
        nodes = np.concatenate([np.tile([0.0, 0.0, params.z_anchor], (n, 1, 1)), inner,
                                _attachment(eta, params)[:, None, :]], axis=1)
    else:
        nodes = _quasi_static_nodes(frames, params, STATE_NAMES)
    if not np.all(np.isfinite(nodes)):
        raise ValueError("cable node positions are not finite")
    fill = None
    if _has(frames, "B_f") and _has(frames, "B_a"):
        fill = np.column_stack([_var(frames, "B_f"), _var(frames, "B_a")])
        if np.any(np.isnan(fill[:-1])):
            raise ValueError("tank fill B_f/B_a has NaN before the last sample")
        fill[-1] = np.where(np.isnan(fill[-1]), fill[-2], fill[-1])
        if np.any((fill < 0) | (fill > 1)):
            raise ValueError(f"tank fill ranges over [{fill.min()}, {fill.max()}]; allowed [0, 1]")
    depths, speed, heading = _current_profile(frames, eta, n, params, current_depths)
    return _Frames(t, eta, azimuth, nodes, fill, depths, speed, heading)


def _attachment(eta, params) -> np.ndarray:
    r_cap = np.array([params.x_cap, 0.0, params.z_cap])
    return np.array([e[:3] + Rzyx(*e[3:]) @ r_cap for e in eta])


def _quasi_static_nodes(frames, params, state_names) -> np.ndarray:
    from mcttool.plant import Plant

    need = [*state_names, "U_c", "dU_dz", "chi_c"]
    missing = [nm for nm in need if not _has(frames, nm)]
    if missing:
        raise ValueError(f"frames carry no cable nodes (X1 Y1 Z1 ...), no nodes were given, and "
                         f"the quasi-static nodes cannot be computed: {missing} missing")
    X = np.column_stack([_var(frames, nm) for nm in state_names])
    E = np.column_stack([_var(frames, nm) for nm in ("U_c", "dU_dz", "chi_c")])
    E[-1] = np.where(np.isnan(E[-1]), E[-2], E[-1])  # simulate() leaves no env after the last step
    plant = Plant(params, cable="quasi_static")
    return np.array([plant.node_positions(X[k], E[k]) for k in range(X.shape[0])])


def _current_profile(frames, eta, n, params, current_depths):
    """Arrow depths (m), speeds (n, m) in m/s, and flow heading (n,) in rad."""
    heading = _var(frames, "chi_c") if _has(frames, "chi_c") else np.zeros(n)
    heading = np.where(np.isnan(heading), heading[np.isfinite(heading)][-1]
                       if np.any(np.isfinite(heading)) else 0.0, heading)
    if _has(frames, "current_speed"):
        prof = frames["current_speed"]
        dims = tuple(getattr(prof, "dims", ()))
        if "depth" not in dims:
            raise ValueError(f"current_speed has dims {dims}; expected ('time', 'depth') or "
                             "('depth',)")
        depths = np.asarray(prof["depth"], dtype=float)
        speed = np.asarray(prof.transpose(*[d for d in ("time", "depth") if d in dims]),
                           dtype=float)
        speed = np.broadcast_to(speed, (n, depths.size)).copy()
    elif _has(frames, "U_c") and _has(frames, "dU_dz"):
        depths = np.array([d for d in current_depths if d < params.z_anchor], dtype=float)
        U = _var(frames, "U_c")
        dU = _var(frames, "dU_dz")
        U[-1] = U[-2] if np.isnan(U[-1]) else U[-1]
        dU[-1] = dU[-2] if np.isnan(dU[-1]) else dU[-1]
        # the plant's profile U(Z) = U_c + dU_dz (Z - z) (mcttool.states), no flow reversal drawn
        speed = np.clip(U[:, None] + dU[:, None] * (depths[None, :] - eta[:, 2:3]), 0.0, None)
    else:
        return np.zeros(0), np.zeros((n, 0)), heading
    if np.any(~np.isfinite(speed)) or np.any(speed < 0):
        raise ValueError("current speed profile has NaN or negative values")
    if np.any(depths < 0) or np.any(depths > params.z_anchor):
        raise ValueError(f"current profile depths span [{depths.min()}, {depths.max()}] m; "
                         f"allowed [0, {params.z_anchor}] m")
    return depths, speed, heading


# ---------------------------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------------------------
def _homog(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


# three.js cylinders lie along their local y axis; this turns y onto x
_Y_TO_X = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _cross(a, b) -> np.ndarray:
    # np.cross costs ~100 us on 3-vectors (axis juggling); this is called per segment and key
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _align_x(d) -> np.ndarray:
    """A rotation whose x axis is along the vector ``d``."""
    d = np.asarray(d, float)
    ex = d / np.linalg.norm(d)
    ref = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    ey = _cross(ref, ex)
    ey /= np.linalg.norm(ey)
    return np.column_stack([ex, ey, _cross(ex, ey)])


class _Builder:
    """Places meshcat objects with deterministic UUIDs (the page is byte-reproducible)."""

    def __init__(self, vis):
        self.vis = vis

    def mesh(self, path, geometry, color, opacity=1.0, T=None):
        from meshcat.geometry import Mesh, MeshLambertMaterial

        mat = MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
        obj = Mesh(geometry, mat)
        for role, el in (("obj", obj), ("geom", geometry), ("mat", mat)):
            el.uuid = str(uuid.uuid5(_UUID_NAMESPACE, f"{path}/{role}"))
        node = self.vis[path]
        node.set_object(obj)
        if T is not None:
            node.set_transform(T)
        return node

    def cylinder_x(self, path, length, radius, color, opacity=1.0, T=None):
        """A cylinder along local x, centred on the node origin (``T`` places it)."""
        from meshcat.geometry import Cylinder

        T = np.eye(4) if T is None else T
        return self.mesh(path, Cylinder(length, radius), color, opacity, T @ _homog(_Y_TO_X))


def _draw_turbine(b: _Builder, P: Params, base: str) -> None:
    from meshcat.geometry import Box, Sphere

    b.cylinder_x(f"{base}/hull", P.L_body, P.D_body / 2, 0xd8d8d0,
                 T=_homog(p=[P.xc_body, 0.0, P.zc_body]))
    nose = P.xc_body + P.L_body / 2
    b.mesh(f"{base}/nose", Sphere(P.D_body / 2), 0xd8d8d0, T=_homog(p=[nose, 0, P.zc_body]))
    # buoyancy chamber (shell) split into its fore/aft tanks; air shown as an inner cylinder
    # whose length is the fill fraction (animated)
    b.cylinder_x(f"{base}/chamber", P.L_vbc, P.D_vbc / 2, 0xf0a030, opacity=0.35,
                 T=_homog(p=[P.xc_vbc, 0.0, P.zc_vbc]))
    for name, xt in (("tank_fore", P.x_tank_f), ("tank_aft", P.x_tank_a)):
        b.cylinder_x(f"{base}/{name}/air/shape", P.L_vbc / 2 * 0.96, P.D_vbc / 2 * 0.9,
                     0x40a0ff)
        b.vis[f"{base}/{name}"].set_transform(_homog(p=[xt, 0.0, P.z_tank]))
        strut_top, strut_bot = P.zc_vbc + P.D_vbc / 2, P.zc_body - P.D_body / 2
        b.mesh(f"{base}/{name}_strut", Box([0.6, 0.4, strut_bot - strut_top]), 0x707070,
               T=_homog(p=[xt, 0.0, 0.5 * (strut_top + strut_bot)]))
    # cable attachment lug below the forward body
    b.mesh(f"{base}/attachment", Sphere(0.5), 0xc03030, T=_homog(p=[P.x_cap, 0.0, P.z_cap]))
    # rotor: hub and 3 blades in the body y-z plane, spun about body x (animated)
    b.mesh(f"{base}/rotor/hub", Sphere(1.6), 0x505060)
    chord, thick = 1.4, 0.35
    for k in range(3):
        a = 2 * math.pi * k / 3
        R = _rx(a)
        b.mesh(f"{base}/rotor/blade{k}", Box([thick, chord, P.R_rotor - 1.0]), 0x2050c0,
               T=_homog(R, R @ [0.0, 0.0, -(1.0 + (P.R_rotor - 1.0) / 2)]))


def _draw_environment(b: _Builder, P: Params, F: _Frames, S: SceneSettings, root: str,
                      p_ref: np.ndarray) -> None:
    from meshcat.geometry import Box, Cylinder, Sphere

    # seabed: a slab whose top face is at z_anchor, covering anchor and turbine with margin
    xs = np.concatenate([F.nodes[..., 0].ravel(), F.eta[:, 0]])
    ys = np.concatenate([F.nodes[..., 1].ravel(), F.eta[:, 1]])
    margin = 800.0  # wide enough to fill the lower view from the default camera
    x0, x1 = xs.min() - margin, xs.max() + margin
    y0, y1 = ys.min() - margin, ys.max() + margin
    b.mesh(f"{root}/seabed", Box([x1 - x0, y1 - y0, 2.0]), 0xb89c6a,
           T=_homog(p=[0.5 * (x0 + x1), 0.5 * (y0 + y1), P.z_anchor + 1.0]))
    b.mesh(f"{root}/anchor", Sphere(3.0), 0x303030, T=_homog(p=[0.0, 0.0, P.z_anchor]))
    for i in range(F.nodes.shape[1] - 2):
        b.mesh(f"{root}/cable/node{i + 1}", Sphere(1.6 * S.cable_display_radius), 0x202020)
    for i in range(F.nodes.shape[1] - 1):
        # unit-length segment along x, scaled to each segment's length in the animation
        b.cylinder_x(f"{root}/cable/seg{i}/shape", 1.0, S.cable_display_radius, 0x202020,
                     T=_homog(p=[0.5, 0.0, 0.0]))
    if F.depths.size:
        gx, gy = _glyph_xy(S, p_ref)
        b.cylinder_x(f"{root}/current/staff", float(F.depths.max() - F.depths.min()) + 1.0, 0.3,
                     0x606060, T=_homog(_align_x([0, 0, 1]),
                                        [gx, gy, 0.5 * (F.depths.min() + F.depths.max())]))
        for j, d in enumerate(F.depths):
            base = f"{root}/current/arrow{j}"
            b.cylinder_x(f"{base}/shaft/shape", 1.0, 0.6, 0x10a050, T=_homog(p=[0.5, 0, 0]))
            head = Cylinder(4.0, radiusTop=0.0, radiusBottom=1.8)
            b.mesh(f"{base}/head/shape", head, 0x10a050, T=_homog(_Y_TO_X, [2.0, 0, 0]))


def _glyph_xy(S: SceneSettings, p_ref) -> tuple[float, float]:
    return float(p_ref[0] + S.glyph_offset[0]), float(p_ref[1] + S.glyph_offset[1])


# ---------------------------------------------------------------------------------------------
# animation
# ---------------------------------------------------------------------------------------------
def _keyframe_indices(n: int, max_keyframes: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, n - 1, min(n, max_keyframes))).astype(int))


def _segment_transform(a, b) -> np.ndarray:
    """Pose of a unit x-segment scaled to run from ``a`` to ``b`` (scale set separately)."""
    return _homog(_align_x(b - a), a)


def _rotor_keys(F: _Frames, idx, S: SceneSettings):
    """Rotor key times (sim s) and azimuths; dense enough to show the spin if the budget allows."""
    t = F.time[idx]
    psi = F.azimuth[idx]
    steps = np.ceil(np.abs(np.diff(psi)) / (math.pi / 3)).astype(int)
    steps = np.maximum(steps, 1)
    if steps.sum() + 1 <= S.max_rotor_keys:
        tt = np.concatenate([np.linspace(t[k], t[k + 1], steps[k], endpoint=False)
                             for k in range(t.size - 1)] + [t[-1:]])
        return tt, np.interp(tt, F.time, F.azimuth), "continuous"
    return t, psi, "stroboscopic"


def build_scene(frames, *, params: Params | None = None, settings: SceneSettings | None = None,
                nodes=None) -> tuple[str, SceneInfo]:
    """Build the static meshcat page of a run.

    Parameters
    ----------
    frames : xarray.Dataset or mapping of arrays
        A :meth:`mcttool.plant.Plant.simulate` result or the same variables (see
        :func:`scene_frames`).
    params : Params, optional
        Geometry (default: the ``as_coded`` preset, as :class:`mcttool.plant.Plant`).
    settings : SceneSettings, optional
    nodes : array (n, N+1, 3), optional
        Cable nodes anchor -> attachment point (NED, m), e.g. for a quasi-static run.

    Returns
    -------
    html : str
        Self-contained page.
    info : SceneInfo
    """
    from meshcat.animation import Animation
    from meshcat.visualizer import Visualizer

    P = params if params is not None else Params()
    S = settings or SceneSettings()
    F = scene_frames(frames, P, nodes, S.current_depths)
    span = float(F.time[-1] - F.time[0])
    tc = S.time_compression if S.time_compression is not None else max(
        1.0, span / S.playback_duration)
    p_ref = F.eta[:, :3].mean(axis=0)

    window = RecordingWindow()
    vis = Visualizer(window=window)
    b = _Builder(vis)
    root = _ROOT
    vis[root].set_transform(_homog(VIEW_FROM_NED) @ _homog(p=-p_ref))
    _draw_turbine(b, P, f"{root}/turbine")
    _draw_environment(b, P, F, S, root, p_ref)
    _set_view(vis, S)

    idx = _keyframe_indices(F.time.size, S.max_keyframes)
    anim = Animation(default_framerate=S.fps)

    def frame_of(t_sim):
        """Clip frame of a simulated time: playback time t / time_compression, times fps."""
        return float((t_sim - F.time[0]) / tc * S.fps)

    tracks = _tracks(F, P, S, p_ref, idx)
    for (path, prop), values in tracks.items():
        _set_static(vis[path], prop, values[0])
        if any(v != values[0] for v in values[1:]):   # constant tracks stay static (page size)
            for k, v in zip(idx, values):
                with anim.at_frame(vis, frame_of(F.time[k])) as fr:
                    fr[path].set_property(prop, _JSTYPE[prop], v)
    t_rot, psi_rot, rotor_motion = _rotor_keys(F, idx, S)
    rotor_path = f"{root}/turbine/rotor"
    for t_k, a in zip(t_rot, psi_rot):
        with anim.at_frame(vis, frame_of(t_k)) as fr:
            fr[rotor_path].set_property("quaternion", "quaternion", _js_quaternion(_rx(a)))
    vis[rotor_path].set_transform(_homog(_rx(psi_rot[0]), [P.x_rotor, 0.0, 0.0]))
    vis.set_animation(anim, play=True, repetitions=S.repetitions)

    html = window.get_scene()
    info = SceneInfo(n_keyframes=int(idx.size), duration=span / tc, time_compression=float(tc),
                     rotor_motion=rotor_motion, n_rotor_keys=int(t_rot.size),
                     reference_point=tuple(float(v) for v in p_ref),
                     n_bytes=len(html.encode("utf-8")))
    return html, info


_JSTYPE = {"position": "vector3", "quaternion": "quaternion", "scale": "vector3"}


def _js_quaternion(R) -> list[float]:
    """three.js quaternion ``[x, y, z, w]`` of a rotation matrix."""
    from meshcat.animation import js_quaternion

    return [float(v) for v in js_quaternion(_homog(R))]


def _tracks(F: _Frames, P: Params, S: SceneSettings, p_ref, idx) -> dict:
    """``{(path, property): [value per keyframe]}`` for every animated node."""
    scale_floor = 1e-3  # a zero scale makes a singular matrix in three.js
    tracks: dict[tuple[str, str], list] = {}
    for k in idx:
        poses = _poses_at(F, P, int(k), S, p_ref)
        for path, T in poses["transform"].items():
            tracks.setdefault((path, "position"), []).append([float(v) for v in T[:3, 3]])
            tracks.setdefault((path, "quaternion"), []).append(_js_quaternion(T[:3, :3]))
        for path, sc in poses["scale"].items():
            tracks.setdefault((path, "scale"), []).append([max(float(v), scale_floor) for v in sc])
        for path, p in poses["position"].items():
            tracks.setdefault((path, "position"), []).append([float(v) for v in p])
    return tracks


def _set_static(node, prop, value) -> None:
    """The value a node shows before the animation starts (and if it never changes)."""
    node.set_property(prop, value)


def _poses_at(F: _Frames, P: Params, k: int, S: SceneSettings, p_ref) -> dict:
    root = _ROOT
    gx, gy = _glyph_xy(S, p_ref)
    e = F.eta[k]
    out = {"transform": {f"{root}/turbine": _homog(Rzyx(*e[3:]), e[:3])}, "scale": {},
           "position": {}}
    nodes = F.nodes[k]
    for i in range(nodes.shape[0] - 1):
        a, bnode = nodes[i], nodes[i + 1]
        out["transform"][f"{root}/cable/seg{i}"] = _segment_transform(a, bnode)
        out["scale"][f"{root}/cable/seg{i}"] = [float(np.linalg.norm(bnode - a)), 1.0, 1.0]
    for i in range(1, nodes.shape[0] - 1):
        out["position"][f"{root}/cable/node{i}"] = [float(v) for v in nodes[i]]
    if F.fill is not None:
        for j, name in enumerate(("tank_fore", "tank_aft")):
            out["scale"][f"{root}/turbine/{name}/air"] = [float(F.fill[k, j]), 1.0, 1.0]
    chi = float(F.heading[k])
    for j in range(F.depths.size):
        base = f"{root}/current/arrow{j}"
        length = float(F.speed[k, j]) * S.arrow_scale
        # arrow along the flow heading chi (clockwise from north) in the horizontal plane
        out["transform"][base] = _homog(_align_x([math.cos(chi), math.sin(chi), 0.0]),
                                        [gx, gy, float(F.depths[j])])
        out["scale"][f"{base}/shaft"] = [length, 1.0, 1.0]
        out["position"][f"{base}/head"] = [length, 0.0, 0.0]
    return out


def _set_view(vis, S: SceneSettings) -> None:
    """Camera, background and the default grid (hidden: the seabed and depth glyph replace it)."""
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [0.55, 0.75, 0.9])
    vis["/Background"].set_property("bottom_color", [0.05, 0.15, 0.3])
    cam = vis["/Cameras/default/rotated/<object>"]
    dx, dy, dz = S.camera_offset
    # the camera sits under /Cameras/default/rotated, a y-up frame: Rx(pi/2) maps its (a, b, c)
    # to the z-up (a, -c, b), so a z-up offset (dx, dy, dz) is (dx, dz, -dy) there
    cam.set_property("position", [dx, dz, -dy])
    cam.set_property("near", 0.5)
    cam.set_property("far", 5000.0)
    cam.set_property("fov", 50.0)


def write_scene(path, frames, *, params: Params | None = None, fps: float = 30.0,
                time_compression: float | None = None, nodes=None,
                settings: SceneSettings | None = None) -> SceneInfo:
    """Write the self-contained HTML scene of a run to ``path``.

    Parameters
    ----------
    path : str or Path
        Output file (``scene.html``).
    frames : xarray.Dataset or mapping of arrays
        See :func:`build_scene`.
    params : Params, optional
    fps : float
        Animation clip frame rate, 1/s.
    time_compression : float, optional
        Simulated seconds per playback second (default: the run plays in 60 s, at least 1x).
    nodes : array (n, N+1, 3), optional
        Cable nodes for runs that do not carry them.
    settings : SceneSettings, optional
        Further drawing settings; ``fps`` and ``time_compression`` override its fields.

    Returns
    -------
    SceneInfo
    """
    from dataclasses import replace

    S = replace(settings or SceneSettings(), fps=fps, time_compression=time_compression)
    html, info = build_scene(frames, params=params, settings=S, nodes=nodes)
    path = Path(path)
    path.write_text(html, encoding="utf-8")
    return info
