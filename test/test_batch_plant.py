"""The batched plant (sus_plant.batch): each run's numbers are those of the single-run
kernels to the bit, each run with its own vehicle and damper."""

from dataclasses import replace

import numpy as np
import pytest

from sus.config import build_model, default_files, load_model, load_params
from sus_plant import Plant, VehicleModel
from sus_plant.batch import (
    BatchWork,
    advance_batch,
    batch_arrays,
    batchable,
    forcing_batch,
    outputs_batch,
)
from sus_plant.model import N_OUTPUTS, forcing, outputs

N_RUNS = 13   # not a multiple of a vector's width: the loops' remainders are run too


def models(yield_force_N=0.0):
    """N_RUNS models, each vehicle and damper different."""
    model, options = load_model()
    rng = np.random.default_rng(7)
    found = []
    for _ in range(N_RUNS):
        vehicle = replace(model.vehicle, sprung_mass_kg=model.vehicle.sprung_mass_kg
                          * rng.uniform(0.8, 1.2), tyre_stiffness_N_per_m=rng.uniform(1e6, 2e6),
                          axle_positions_m=tuple(np.add(model.vehicle.axle_positions_m,
                                                        rng.uniform(-0.2, 0.2))))
        damper = replace(model.damper, damping_max_N_s_per_m=rng.uniform(3e4, 6e4),
                         time_constant_s=rng.uniform(5e-4, 2e-3), yield_force_max_N=yield_force_N)
        found.append(VehicleModel(vehicle, damper))
    return found, options


def random_inputs(rng, n_states):
    state = rng.normal(scale=0.02, size=(n_states, N_RUNS))
    road = rng.normal(scale=0.02, size=(8, N_RUNS))
    current = rng.uniform(0.0, 2.0, size=(8, N_RUNS))
    current[0, 0] = 0.0   # no yield force at 0 A
    return state, road, current


@pytest.mark.parametrize('yield_force_N', [0.0, 2000.0])
def test_forcing_and_outputs_of_each_run_are_the_single_runs(yield_force_N):
    runs, options = models(yield_force_N)
    b = batch_arrays(runs, options['step_s'], options['substeps'])
    rng = np.random.default_rng(1)
    state, road, current = random_inputs(rng, runs[0].n_states)
    rates = np.empty_like(state)
    forcing_batch(state, road, current, b, rates)
    out = np.empty((N_OUTPUTS, N_RUNS))
    outputs_batch(state, road, b, out)
    for r, model in enumerate(runs):
        expected = np.empty(model.n_states)
        forcing(state[:, r].copy(), road[:, r].copy(), current[:, r].copy(), model.arrays,
                model.damper.kernel_params, expected)
        assert rates[:, r].tobytes() == expected.tobytes(), r
        expected = np.empty(N_OUTPUTS)
        outputs(state[:, r].copy(), road[:, r].copy(), model.arrays, expected)
        assert out[:, r].tobytes() == expected.tobytes(), r


@pytest.mark.parametrize('yield_force_N', [0.0, 2000.0])
def test_a_hundred_steps_of_each_run_are_the_plants(yield_force_N):
    runs, options = models(yield_force_N)
    substeps = options['substeps']
    b = batch_arrays(runs, options['step_s'], substeps)
    work = BatchWork(N_RUNS)
    rng = np.random.default_rng(2)
    roads = rng.normal(scale=0.02, size=(101, 8, N_RUNS))
    currents = rng.uniform(0.0, 2.0, size=(100, 8, N_RUNS))
    plants = [Plant(model, roads[0, :, r], options['step_s'], substeps)
              for r, model in enumerate(runs)]
    state = np.zeros((runs[0].n_states, N_RUNS))
    for k in range(100):
        advance_batch(state, currents[k], roads[k], roads[k + 1], substeps, b, work.stages,
                      work.roads)
        for r, plant in enumerate(plants):
            plant.step(currents[k, :, r], roads[k + 1, :, r])
    assert np.abs(state).max() > 1e-3   # it moved
    for r, plant in enumerate(plants):
        assert state[:, r].tobytes() == plant.state.tobytes(), r


def test_a_bouc_wen_damper_is_not_batched():
    model, options = load_model()
    params = load_params(default_files('vehicle'))
    params['damper.model'] = ('bouc_wen', params['damper.model'][1])
    bouc_wen, _ = build_model(params)
    assert batchable(model) and not batchable(bouc_wen)
    with pytest.raises(ValueError, match='only runs of the Bingham damper are batched'):
        batch_arrays([model, bouc_wen], options['step_s'], options['substeps'])
