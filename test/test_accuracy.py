"""The fixed-step plant against a tight-tolerance solve_ivp of the same sampled-data loop."""

import numpy as np
import pytest

from sus.reference import Replay, sampled_data
from sus.simulation import simulate
from sus_plant.model import HEAVE, PITCH, ROLL


@pytest.mark.parametrize('road_name', ['pitch_mode', 'step'])
@pytest.mark.parametrize('law_name', ['passive', 'onoff_skyhook', 'continuous_skyhook'])
def test_cg_acceleration_error_below_1e_3_over_10_s(model, options, law, road, law_name,
                                                    road_name):
    run = simulate(model, law(law_name), road(road_name), 10.0, **options)
    reference = sampled_data(model, law(law_name), road(road_name), 10.0, options['step_s'])
    error = np.abs(run['body_acceleration'] - reference['body_acceleration']).max(axis=0)
    assert error[HEAVE] < 1e-3, f'max CG vertical acceleration error {error[HEAVE]:.2e} m/s^2'
    rotation = error[[PITCH, ROLL]]
    assert np.all(rotation < 1e-3), f'max pitch/roll acceleration error {rotation} rad/s^2'


def test_bouc_wen_cg_acceleration_error_below_1e_3_in_closed_loop(bouc_wen_model_and_options,
                                                                  law, road):
    model, options = bouc_wen_model_and_options
    run = simulate(model, law('continuous_skyhook'), road('pitch_mode'), 10.0, **options)
    reference = sampled_data(model, law('continuous_skyhook'), road('pitch_mode'), 10.0,
                             options['step_s'])
    error = np.abs(run['body_acceleration'] - reference['body_acceleration']).max(axis=0)
    assert np.all(error < 1e-3), f'max CG acceleration errors {error}'


def test_bouc_wen_cg_acceleration_error_below_1e_3_over_steps(bouc_wen_model_and_options, law,
                                                              road):
    """Over the road steps, with the run's currents replayed: at the wheels' 7 m/s the
    hysteresis is stiffest. (In closed loop the reference drifts away where a law's decision
    at a near-zero deflection rate flips on round-off: docs/model.md.)"""
    model, options = bouc_wen_model_and_options
    run = simulate(model, law('continuous_skyhook'), road('step'), 3.0, **options)
    reference = sampled_data(model, Replay(run), road('step'), 3.0, options['step_s'])
    error = np.abs(run['body_acceleration'] - reference['body_acceleration']).max(axis=0)
    assert np.all(error < 1e-3), f'max CG acceleration errors {error}'
    assert np.all(np.isfinite(run['body_acceleration']))
