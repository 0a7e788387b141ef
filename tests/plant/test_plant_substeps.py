"""The plant's sub-step count: a count the compiled driver's C int cannot hold was wrapped to
its low 32 bits (a sub-step of 1e-300 s took no step at all, and the state came back
unchanged without a word); now a ValueError naming the sub-step and the smallest allowed."""

from __future__ import annotations

import numpy as np
import pytest

from mcttool.plant import Plant
from mcttool.plant.simulator import MAX_SUBSTEPS, IntegratorSettings


@pytest.fixture(scope="module")
def trimmed():
    from mcttool.plant.trim import trim_point
    from mcttool.sim.scenarios import initial_state

    trim = trim_point(1.6, depth=50.0)
    plant = Plant(trim.params, cable="lumped")
    return trim, initial_state(plant, trim)


@pytest.mark.parametrize("substep, message", [
    (1e-300, r"max_substep = 1e-300 s cuts a 2 s step into 2e\+300 sub-steps, more than the "
             r"2147483647 the compiled driver counts \(allowed: >= 9.31e-10 s\)"),
    (0.0, r"max_substep = 0.0 s must be a finite number > 0"),
    (-0.1, r"max_substep = -0.1 s must be a finite number > 0"),    # was one 2 s step
    (float("nan"), r"max_substep = nan s must be a finite number > 0"),
])
def test_a_sub_step_the_driver_cannot_count_is_refused(trimmed, substep, message):
    trim, x0 = trimmed
    plant = Plant(trim.params, cable="lumped", integrator=IntegratorSettings("ros2", substep))
    with pytest.raises(ValueError, match=message):
        plant.step(x0, trim.u_eq, trim.e_eq, 2.0)


def test_the_smallest_countable_sub_step_is_allowed(trimmed):
    from mcttool.plant.simulator import _substeps

    assert _substeps(2.0, 2.0 / MAX_SUBSTEPS) == MAX_SUBSTEPS
    trim, x0 = trimmed
    x1 = Plant(trim.params, cable="lumped").step(x0, trim.u_eq, trim.e_eq, 2.0)
    assert np.all(np.isfinite(x1))
