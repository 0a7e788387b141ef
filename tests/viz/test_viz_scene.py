"""Static meshcat scenes: content checked against the simulated plant, page rendered headless.

The browser checks need Chromium (Debian's ``chromium-headless-shell``) and skip without it;
everything else runs without a browser.
"""

from __future__ import annotations

import base64
import math
import re

import numpy as np
import pytest

from _browser import _chromium, _rgb, _screenshot
from mcttool.viz.scene import (VIEW_FROM_NED, RecordingWindow, SceneSettings, build_scene,
                               write_scene)

T_FINAL, DT = 120.0, 2.0


@pytest.fixture(scope="module")
def run():
    from mcttool.plant import Plant
    from mcttool.plant.trim import trim_point

    tr = trim_point(1.6, depth=50.0)
    ds = Plant(tr.params, cable="lumped").simulate(
        tr.x_eq, T_FINAL, DT, u=tr.u_eq + [0.02, 0.02, 0], e=tr.e_eq)
    return tr, ds


@pytest.fixture(scope="module")
def scene(run):
    tr, ds = run
    html, info = build_scene(ds, params=tr.params)
    return html, info


def _commands(html: str) -> list[dict]:
    import umsgpack

    block = html.split("var mcttool_commands = [", 1)[1].split("];", 1)[0]
    blobs = re.findall(r'"([A-Za-z0-9+/=]+)"', block)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _animation(html: str) -> dict[str, dict[str, list]]:
    """``{path: {track name: [(time, value), ...]}}`` of the scene's animation."""
    anim = [c for c in _commands(html) if c["type"] == "set_animation"]
    assert len(anim) == 1
    out = {}
    for a in anim[0]["animations"]:
        clip = a["clip"]
        out[a["path"]] = {t["name"]: [(k["time"] / clip["fps"], k["value"]) for k in t["keys"]]
                          for t in clip["tracks"]}
    return out


def _values(html: str, path: str, prop: str, n: int) -> list:
    """``prop`` of ``path`` at each of ``n`` keyframes: its track, or its static value repeated
    (tracks that never change are not animated)."""
    anim = _animation(html)
    if path in anim and f".{prop}" in anim[path]:
        vals = [v for _, v in anim[path][f".{prop}"]]
        assert len(vals) == n
        return vals
    static = [c["value"] for c in _commands(html)
              if c["type"] == "set_property" and c["path"] == path and c["property"] == prop]
    assert len(static) == 1, (path, prop)
    return static * n


def _quat_matrix(q) -> np.ndarray:
    x, y, z, w = q   # three.js order
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


# ------------------------------------------------------------------------------------------------
# page and scene content (no browser)
# ------------------------------------------------------------------------------------------------
def test_page_is_self_contained(scene):
    html, info = scene
    assert html.startswith("<!DOCTYPE html>")
    assert "MeshCat.Viewer" in html
    # nothing has to be fetched to render: no external script/style/image references
    assert not re.search(r"<(script|link|img|iframe)[^>]*\s(src|href)\s*=", html, re.I)
    assert not re.search(r"fetch\(\s*[\"']https?:", html)
    assert 0.5e6 < info.n_bytes < 3e6
    assert info.n_bytes == len(html.encode("utf-8"))


def test_page_is_reproducible(run, scene):
    tr, ds = run
    html2, _ = build_scene(ds, params=tr.params)
    assert html2 == scene[0]


def test_turbine_keyframes_follow_the_plant(run, scene):
    tr, ds = run
    html, info = scene
    anim = _animation(html)
    track = anim["/meshcat/mct/turbine"]
    times = np.array([t for t, _ in track[".position"]])
    pos = np.array([v for _, v in track[".position"]])
    # the run is 120 s, played in 60 s by default (2x), every sample a keyframe
    assert info.time_compression == pytest.approx(2.0)
    assert info.n_keyframes == ds.sizes["time"]
    # the page stores single-precision floats: ~1e-4 m at 555 m
    np.testing.assert_allclose(times, ds.time.values / 2.0, atol=1e-5)
    ned = np.column_stack([ds.x, ds.y, ds.z])
    np.testing.assert_allclose(pos, ned, atol=2e-4)
    # attitude: the keyframe quaternion is Rzyx(phi, theta, psi)
    from mcttool.kinematics import Rzyx

    for k in (0, len(times) // 2, len(times) - 1):
        R = _quat_matrix(track[".quaternion"][k][1])
        np.testing.assert_allclose(
            R, Rzyx(float(ds.phi[k]), float(ds.theta[k]), float(ds.psi[k])), atol=1e-6)


def test_root_transform_maps_ned_to_z_up(scene):
    html, info = scene
    root = [c for c in _commands(html) if c["type"] == "set_transform"
            and c["path"] == "/meshcat/mct"]
    assert len(root) == 1
    T = np.array(root[0]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(T[:3, :3], VIEW_FROM_NED, atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)   # a rotation, not a mirror
    # the seabed (z = 325 m NED) ends up below the turbine in the z-up viewer
    seabed = T @ np.array([0.0, 0.0, 325.0, 1.0])
    turbine = T @ np.array([*info.reference_point, 1.0])
    np.testing.assert_allclose(turbine[:3], 0.0, atol=1e-4)
    assert seabed[2] == pytest.approx(-(325.0 - info.reference_point[2]), abs=1e-4)


def _cable_polyline(html, k, n_keys):
    """Cable drawn at keyframe k: start and end of every segment (NED, m)."""
    ends = []
    drawn = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    i = 0
    while f"/meshcat/mct/cable/seg{i}/shape" in drawn:
        path = f"/meshcat/mct/cable/seg{i}"
        p = np.array(_values(html, path, "position", n_keys)[k])
        length = _values(html, path, "scale", n_keys)[k][0]
        q = _values(html, path, "quaternion", n_keys)[k]
        ends.append((p, p + _quat_matrix(q)[:, 0] * length))
        i += 1
    return ends


def test_cable_polyline_runs_anchor_to_attachment(run, scene):
    from mcttool.kinematics import Rzyx

    tr, ds = run
    P = tr.params
    n = ds.sizes["time"]
    for k in (0, n - 1):
        ends = _cable_polyline(scene[0], k, n)
        assert len(ends) == P.n_cable
        np.testing.assert_allclose(ends[0][0], [0.0, 0.0, P.z_anchor], atol=1e-4)
        for (_, b), (a, _) in zip(ends[:-1], ends[1:]):   # continuous through the nodes
            np.testing.assert_allclose(a, b, atol=1e-3)
        for i, (a, _) in enumerate(ends[1:], start=1):
            np.testing.assert_allclose(
                a, [float(ds[f"{c}{i}"][k]) for c in "XYZ"], atol=1e-3)
        eta = np.array([float(ds[n][k]) for n in ("x", "y", "z", "phi", "theta", "psi")])
        cap = eta[:3] + Rzyx(*eta[3:]) @ [P.x_cap, 0.0, P.z_cap]
        np.testing.assert_allclose(ends[-1][1], cap, atol=1e-3)
        # a taut mooring: the drawn length is the unstretched length within the cable's stretch
        drawn = sum(np.linalg.norm(b - a) for a, b in ends)
        assert P.L_cable * 0.97 < drawn < P.L_cable * 1.03


def test_rotor_turns_by_the_integrated_spin(run, scene):
    tr, ds = run
    html, info = scene
    assert info.rotor_motion == "continuous"
    track = _animation(html)["/meshcat/mct/turbine/rotor"][".quaternion"]
    times = np.array([t for t, _ in track]) * info.time_compression
    angle = []
    for _, q in track:
        R = _quat_matrix(q)
        angle.append(math.atan2(R[2, 1], R[1, 1]))       # rotation about body x
    angle = np.unwrap(angle)
    # psi_r' = p_r, integrated independently of the scene code
    from scipy.integrate import cumulative_trapezoid

    expected = np.interp(times, ds.time.values,
                         cumulative_trapezoid(ds.p_r.values, ds.time.values, initial=0.0))
    np.testing.assert_allclose(angle, expected, atol=1e-5)
    # keys close enough for the spin to be seen (less than a sixth of a turn apart)
    assert np.max(np.abs(np.diff(angle))) <= math.pi / 3 + 1e-9


def test_rotor_stroboscopic_when_over_budget(run):
    tr, ds = run
    _, info = build_scene(ds, params=tr.params, settings=SceneSettings(max_rotor_keys=10))
    assert info.rotor_motion == "stroboscopic"
    assert info.n_rotor_keys == info.n_keyframes


def test_subsampling_and_time_compression(run):
    tr, ds = run
    html, info = build_scene(ds, params=tr.params,
                             settings=SceneSettings(max_keyframes=11, time_compression=10.0))
    assert info.n_keyframes == 11
    assert info.duration == pytest.approx(T_FINAL / 10.0)
    times = [t for t, _ in _animation(html)["/meshcat/mct/turbine"][".position"]]
    np.testing.assert_allclose(times, np.linspace(0, T_FINAL / 10.0, 11), atol=1e-5)


def test_tank_air_scaled_by_fill(run):
    tr, ds = run
    n = ds.sizes["time"]
    ramp = ds.assign(B_f=("time", np.linspace(0.2, 0.9, n)), B_a=("time", np.linspace(0.7, 0.1, n)))
    html, _ = build_scene(ramp, params=tr.params)
    fore = [v[0] for v in _values(html, "/meshcat/mct/turbine/tank_fore/air", "scale", n)]
    aft = [v[0] for v in _values(html, "/meshcat/mct/turbine/tank_aft/air", "scale", n)]
    np.testing.assert_allclose(fore, ramp.B_f.values, rtol=1e-6)
    np.testing.assert_allclose(aft, ramp.B_a.values, rtol=1e-6)
    # the trimmed run holds the fill constant: drawn static, at the input fill
    html0, _ = build_scene(ds, params=tr.params)
    assert "/meshcat/mct/turbine/tank_fore/air" not in _animation(html0)
    fill0 = _values(html0, "/meshcat/mct/turbine/tank_fore/air", "scale", 1)[0][0]
    assert fill0 == pytest.approx(float(ds.B_f[0]), rel=1e-6)


def test_current_arrows_scale_with_the_profile(run):
    tr, ds = run
    depths = np.array([10.0, 100.0, 250.0])
    speed = np.array([1.8, 1.2, 0.3])
    prof = ds.assign(current_speed=(("time", "depth"),
                                    np.tile(speed, (ds.sizes["time"], 1)) *
                                    np.linspace(1.0, 0.5, ds.sizes["time"])[:, None]))
    prof = prof.assign_coords(depth=depths)
    settings = SceneSettings(arrow_scale=20.0)
    html, _ = build_scene(prof, params=tr.params, settings=settings)
    n = ds.sizes["time"]
    for j, s in enumerate(speed):
        lengths = [v[0] for v in _values(html, f"/meshcat/mct/current/arrow{j}/shaft", "scale", n)]
        assert lengths[0] == pytest.approx(20.0 * s, rel=1e-6)
        assert lengths[-1] == pytest.approx(20.0 * s * 0.5, rel=1e-6)
        head = _values(html, f"/meshcat/mct/current/arrow{j}/head", "position", n)
        assert head[-1][0] == pytest.approx(lengths[-1], rel=1e-6)   # the head rides the tip
        pos = _values(html, f"/meshcat/mct/current/arrow{j}", "position", n)[0]
        assert pos[2] == pytest.approx(depths[j], rel=1e-6)


def test_quasi_static_nodes_computed_when_absent(run):
    from mcttool.plant import Plant

    tr, ds = run
    node_vars = [v for v in ds.data_vars if re.fullmatch(r"d?[XYZ]\d+", v)]
    qs = ds.drop_vars(node_vars).isel(time=[0, 30, 60])
    html, info = build_scene(qs, params=tr.params)
    plant = Plant(tr.params, cable="quasi_static")
    x13 = np.array([float(qs[n][1]) for n in plant.state_names[:13]])
    e = np.array([float(qs[n][1]) for n in ("U_c", "dU_dz", "chi_c")])
    expected = plant.node_positions(x13, e)
    ends = _cable_polyline(html, 1, 3)
    drawn = np.array([a for a, _ in ends] + [ends[-1][1]])
    np.testing.assert_allclose(drawn, expected, atol=1e-3)
    # explicit nodes win over the computed ones
    given = np.repeat(expected[None], 3, axis=0)
    html2, _ = build_scene(qs, params=tr.params, nodes=given)
    ends2 = _cable_polyline(html2, 0, 3)
    np.testing.assert_allclose(ends2[2][0], expected[2], atol=1e-3)


@pytest.mark.parametrize("change, message", [
    (lambda ds: ds.drop_vars("psi"), "psi"),
    (lambda ds: ds.assign(z=ds.z * 0 + 400.0), "seabed"),
    (lambda ds: ds.assign(B_f=ds.B_f * 0 + 1.5), "allowed \\[0, 1\\]"),
    (lambda ds: ds.drop_vars("p_r"), "p_r"),
])
def test_bad_frames_raise(run, change, message):
    tr, ds = run
    with pytest.raises(ValueError, match=message):
        build_scene(change(ds), params=tr.params)


def test_bad_settings_raise():
    with pytest.raises(ValueError, match="fps"):
        SceneSettings(fps=0.0)
    with pytest.raises(ValueError, match="time_compression"):
        SceneSettings(time_compression=-1.0)


def test_recording_window_rejects_unrecordable_commands():
    from meshcat.commands import CaptureImage

    with pytest.raises(ValueError, match="capture_image"):
        RecordingWindow().send(CaptureImage())


# ------------------------------------------------------------------------------------------------
# headless browser
# ------------------------------------------------------------------------------------------------
@pytest.mark.skipif(_chromium() is None, reason="no Chromium binary (chromium-headless-shell)")
@pytest.mark.browser
def test_scene_renders_in_headless_chromium(run, tmp_path):
    tr, ds = run
    page = tmp_path / "scene.html"
    write_scene(page, ds, params=tr.params)
    browser = _chromium()
    console = _screenshot(browser, page, tmp_path / "a.png", 1500, tmp_path)
    bad = [ln for ln in console if re.search(r"uncaught|error|THREE\.", ln, re.I)]
    assert not bad, bad
    img = _rgb(tmp_path / "a.png")
    assert img.std() > 0.05
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    # the default camera shows seabed (brown), hull (light grey), cable (near black), current
    # arrows (green) and blades (blue) -- none of which is in meshcat's blue background
    assert ((r - b > 0.12) & (r > g)).mean() > 0.2, "seabed not in view"
    assert ((img.min(-1) > 0.6) & (np.ptp(img, axis=-1) < 0.08)).sum() > 300, "hull not in view"
    assert (img.max(-1) < 0.15).sum() > 300, "cable not in view"
    assert ((g - r > 0.2) & (g - b > 0.1)).sum() > 300, "current arrows not in view"
    assert ((b - r > 0.35) & (b - g > 0.25)).sum() > 50, "rotor blades not in view"
    # the animation plays in the static page: later frames differ (the rotor turns)
    _screenshot(browser, page, tmp_path / "b.png", 6000, tmp_path)
    changed = (np.abs(_rgb(tmp_path / "b.png") - img).max(-1) > 0.1).sum()
    assert changed > 50
