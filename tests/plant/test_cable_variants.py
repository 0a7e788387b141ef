"""Choosing the number of cable elements: the generated variants, how a plant picks one, and the
one-line refusals when the parameters ask for a variant that was not generated."""

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.plant import Plant
from mcttool.plant.backends import get_backend, variant_for, variant_info, variants


def test_the_reference_discretisation_stays_the_default():
    assert {"lumped", "quasi_static", "quasi_static_n20"} <= set(variants())
    assert variant_info("lumped")["n_cable"] == variant_info("quasi_static")["n_cable"] == 5
    assert Params.preset("as_coded").n_cable == Params.preset("consistent").n_cable == 5
    assert Plant(cable="quasi_static").params.n_cable == 5


def test_a_finer_variant_by_name_or_by_params():
    by_name = Plant(cable="quasi_static_n20", physics="consistent")
    assert by_name.params.n_cable == 20 and by_name.kind == "quasi_static"
    assert by_name.backend.nn == 3 * 19 and by_name.nx == 13
    by_params = Plant(Params.preset("consistent", n_cable=20), cable="quasi_static")
    assert by_params.cable == "quasi_static_n20"
    assert variant_for("quasi_static", 20) == "quasi_static_n20"


@pytest.mark.parametrize("params, cable, words", [
    (Params.preset("consistent"), "quasi_static_n20", "params.n_cable = 5 differs"),
    (Params.preset("consistent", n_cable=7), "quasi_static", "n_cable = 7 has no generated"),
    (Params.preset("consistent", n_cable=20), "lumped", "n_cable = 20 has no generated lumped"),
    (Params.preset("consistent"), "quasi_static_n7", "cable 'quasi_static_n7' must be one of"),
])
def test_a_variant_that_was_not_generated_is_refused_in_one_line(params, cable, words):
    with pytest.raises(ValueError) as err:
        Plant(params, cable=cable)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_finer_variant_backends_agree():
    """The compiled C and the CasADi functions of the 20-element cable give the same node
    balance and Jacobian at perturbed nodes."""
    plant = Plant(cable="quasi_static_n20", physics="consistent")
    x = np.zeros(13)
    x[7:10] = [544.0 - plant.params.x_cap, 0.0, 53.0 - plant.params.z_cap]
    e = np.array([1.6, -0.002, 0.1])
    rng = np.random.default_rng(3)
    n = plant.catenary_cable_nodes(x, e) + rng.normal(0.0, 0.5, 57)
    c = get_backend("quasi_static_n20", "c").residual(x, n, e, plant.p)
    cas = get_backend("quasi_static_n20", "casadi").residual(x, n, e, plant.p)
    scale = np.abs(c["r"]).max()
    assert np.allclose(c["r"], cas["r"], rtol=1e-10, atol=1e-10 * scale)
    assert np.allclose(c["r_n"], cas["r_n"], rtol=1e-9, atol=1e-9 * np.abs(c["r_n"]).max())


def test_simulate_runs_the_finer_variant_from_the_command_line(capsys):
    """`mcttool simulate --cable quasi_static_n20` trims and runs the 20-element cable; after
    the same fill step it rises like the 5-element cable, not identically (finer sag)."""
    import json

    from mcttool.cli import main

    depth = {}
    for cable in ("quasi_static", "quasi_static_n20"):
        assert main(["simulate", "--cable", cable, "--duration", "60", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["cable"] == cable
        depth[cable] = out["final_state"]["z"]
    assert 45.0 < depth["quasi_static_n20"] < 50.0 and 45.0 < depth["quasi_static"] < 50.0
    assert 0.01 < abs(depth["quasi_static_n20"] - depth["quasi_static"]) < 0.5
