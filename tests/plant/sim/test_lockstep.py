"""The plant process's step (PlantCore, one fused kernel) against the in-process path's functions, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from plant import dynamics
from plant import scenarios as pscen
from plant.hil import contract as hil
from plant.sim.lockstep import PlantCore
from plant.state import Layout, initial_state


@pytest.mark.parametrize("name", ["free", "5", "payload"])
def test_plant_core_flies_the_in_process_arithmetic(model, rng, name):
    # GIVEN a scenario's plant half (none / Delta(t) / a payload held by schedule) and random fcu answers
    sc = pscen.get(name)
    core = PlantCore(model, initial_state(model), sc)
    ref = dynamics.Plant(model, sc.delta, True)
    x = initial_state(model)
    held = 0
    for k in range(2400):                          # 6 s: the payload scenario holds its payload from 5 s
        c = hil.controls(rng.uniform(700, 1100, 4), rng.uniform(-1, 1, 2), bool(k % 3 == 0))
        t_us = k * dynamics.DT_US
        # WHEN the plant process applies them, and the in-process path does what gcs.sim does
        core.advance(c)
        wc, tc, grip = hil.decode_controls(c, model.n_links)
        x = ref.step(x, wc, tc, t_us, sc.payload_inertia(model, t_us, grip)).x
        # THEN the states are the same numbers at every step
        assert core.x.tobytes() == x.tobytes(), f"step {k}"
        held += core.holding
    assert core.t_us == 2400 * dynamics.DT_US and core.counters.steps == 2400
    assert (held > 0) == (sc.payload is not None)   # the payload case did fly with its payload held


def test_plant_core_accelerometer_reads_the_step_mean_acceleration(model):
    # GIVEN the vehicle at hover WHEN one step is taken with hover commands
    lay = Layout(model.n_links)
    core = PlantCore(model, initial_state(model), pscen.get("free"))
    m0 = core.measurement()
    # THEN at rest it reads +g up in body FLU (-g on the FRD wire), before and after a hover step
    assert np.allclose(m0.accel, [0.0, 0.0, -model.g], atol=1e-5)
    x0 = core.x.copy()
    c = hil.controls(np.full(4, model.omega_hover), np.zeros(2), False)
    core.advance(c)
    a_W = (core.x[lay.v_W] - x0[lay.v_W]) / (dynamics.DT_US * 1e-6)
    expect = hil.vec_to_mav(np.array([0.0, 0.0, model.g]) + a_W)       # level attitude: body = world axes
    assert np.allclose(core.measurement().accel, expect, atol=1e-3)


def test_plant_core_raises_diverged_and_keeps_its_state(model):
    # GIVEN a NaN in the controls (the process refuses these; the core must still never fly NaN)
    core = PlantCore(model, initial_state(model), pscen.get("free"))
    x0 = core.x.copy()
    c = hil.controls(np.full(4, 900.0), np.zeros(2), False)
    c[0] = np.nan
    with pytest.raises(dynamics.Diverged):
        core.advance(c)
    assert core.x.tobytes() == x0.tobytes() and core.t_us == 0 and core.counters.steps == 0
