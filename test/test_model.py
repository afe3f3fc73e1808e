import numpy as np
import pytest

from sus_controller import Measurement
from sus_plant import CORNERS, Plant, VehicleParams
from sus_plant.model import (
    BODY_POSITION,
    BODY_VELOCITY,
    HEAVE,
    PITCH,
    ROLL,
    WHEEL_POSITION,
)
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2, ParameterError


def test_corner_names_and_geometry(model):
    assert CORNERS[0] == 'axle1_left' and CORNERS[-1] == 'axle4_right'
    g = model.geometry
    np.testing.assert_allclose(g[0], [1.0, 2.388, 1.2])
    np.testing.assert_allclose(g[7], [1.0, -2.812, -1.2])


def test_static_loads_balance_weight_and_pitch_moment(model):
    vehicle = model.vehicle
    loads = vehicle.static_corner_loads_N()
    total = (vehicle.sprung_mass_kg + 8 * vehicle.unsprung_mass_kg) * STANDARD_GRAVITY_M_PER_S2
    assert loads.sum() == pytest.approx(total, rel=1e-12)
    sprung = loads - vehicle.unsprung_mass_kg * STANDARD_GRAVITY_M_PER_S2
    assert np.dot(sprung, vehicle.corner_x_m) == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(loads[0::2], loads[1::2])  # left = right


def test_rest_stays_at_rest(model, options):
    plant = Plant(model, None, **options)
    for _ in range(100):
        plant.step(np.full(8, 1.0), np.zeros(8))
    assert np.all(plant.state == 0.0)


def test_level_offset_settles_at_offset(model, options):
    """A road raised by h everywhere lifts wheels and body by h in steady state."""
    plant = Plant(model, np.full(8, 0.02), **options)
    for _ in range(20000):
        plant.step(np.full(8, 1.0), np.full(8, 0.02))
    np.testing.assert_allclose(plant.state[WHEEL_POSITION], 0.02, atol=1e-6)
    np.testing.assert_allclose(plant.state[BODY_POSITION], [0.02, 0.0, 0.0], atol=1e-6)


def test_sign_conventions(model):
    """theta > 0 lifts the front corners, phi > 0 lifts the left ones, and a compressed
    spring pushes the body up."""
    x = model.initial_state()
    x[BODY_POSITION][PITCH] = 0.01
    out = model.outputs(x, np.zeros(8))
    assert np.all(out.corner_position[:4] > 0) and np.all(out.corner_position[4:] < 0)
    assert out.body_acceleration[PITCH] < 0  # springs restore the pitch
    x = model.initial_state()
    x[BODY_POSITION][ROLL] = 0.01
    out = model.outputs(x, np.zeros(8))
    assert np.all(out.corner_position[0::2] > 0) and np.all(out.corner_position[1::2] < 0)
    x = model.initial_state()
    x[BODY_POSITION][HEAVE] = -0.01
    out = model.outputs(x, np.zeros(8))
    assert out.body_acceleration[HEAVE] > 0
    assert np.all(out.normalised_tyre_force == 1.0)


def test_heave_pitch_roll_frequencies_near_olley_one_hertz(model):
    """Undamped body modes on the series spring-tyre rate lie near 1 Hz (paper, Olley)."""
    vehicle = model.vehicle
    k, kt = vehicle.spring_stiffness_N_per_m, vehicle.tyre_stiffness_N_per_m
    ride = k * kt / (k + kt)
    g = model.geometry
    stiffness = ride * g.T @ g
    eigen = np.linalg.eigvals(np.linalg.solve(np.diag(model.body_inertia), stiffness))
    frequencies = np.sqrt(np.sort(eigen.real)) / (2 * np.pi)
    assert np.all((frequencies > 0.8) & (frequencies < 1.6)), frequencies


def test_normalised_tyre_force_is_load_over_static(model):
    x = model.initial_state()
    road = np.zeros(8)
    road[3] = 0.01
    out = model.outputs(x, road)
    expected = 1.0 + model.vehicle.tyre_stiffness_N_per_m * 0.01 / model.static_load_N[3]
    assert out.normalised_tyre_force[3] == pytest.approx(expected)
    assert out.tyre_force[3] == pytest.approx(model.vehicle.tyre_stiffness_N_per_m * 0.01)


def test_measurement_from_outputs(model):
    x = model.initial_state()
    x[BODY_VELOCITY][HEAVE] = 0.3
    m = Measurement.from_outputs(model.outputs(x, np.zeros(8)))
    np.testing.assert_allclose(m.corner_velocity, 0.3)
    np.testing.assert_allclose(m.deflection_rate, 0.3)


@pytest.mark.parametrize('change, message', [
    ({'sprung_mass_kg': -1.0}, 'sprung_mass_kg must be finite and > 0'),
    ({'tyre_stiffness_N_per_m': float('nan')}, 'tyre_stiffness_N_per_m must be finite'),
    ({'track_width_m': 'wide'}, 'track_width_m must be a number'),
    ({'suspension_travel_limit_m': -0.2}, 'suspension_travel_limit_m must be finite and > 0'),
    ({'axle_positions_m': [1.0, 2.0, 0.0, -1.0]}, 'front .* to rear'),
    ({'axle_positions_m': [1.0, 0.0]}, 'must be 4 finite numbers'),
])
def test_bad_vehicle_params_name_the_key(model, change, message):
    params = {**model.vehicle.__dict__, **change}
    with pytest.raises(ParameterError, match=message):
        VehicleParams.from_params(**params)


def test_missing_and_unknown_vehicle_keys(model):
    params = dict(model.vehicle.__dict__)
    del params['roll_inertia_kg_m2']
    with pytest.raises(ParameterError, match='missing parameter.*roll_inertia_kg_m2'):
        VehicleParams.from_params(**params)
    with pytest.raises(ParameterError, match='unknown parameter.*wheelbase'):
        VehicleParams.from_params(**model.vehicle.__dict__, wheelbase=4.0)


def test_plant_rejects_wrong_sizes(model, options):
    plant = Plant(model, None, **options)
    with pytest.raises(ValueError, match='current_A must have 8 values, got 7'):
        plant.step(np.zeros(7), np.zeros(8))


@pytest.mark.parametrize('name', ['onoff_skyhook', 'sh_add', 'lqr'])
def test_compiled_loop_equals_plant_and_law_step_by_step(model, options, law, road, name):
    """simulate (compiled loop) gives bit for bit what Plant.step + law.update give, which
    is what the plant and controller nodes call."""
    from sus.simulation import simulate
    profile = road('pitch_mode')
    run = simulate(model, law(name), profile, 0.3, **options)
    plant = Plant(model, run.road_m[0], **options)
    controller = law(name)
    for k in range(run.time_s.size):
        out = plant.outputs()
        command = controller.update(Measurement.from_outputs(out))
        np.testing.assert_array_equal(out.body_acceleration, run['body_acceleration'][k])
        np.testing.assert_array_equal(out.wheel_position, run['wheel_position'][k])
        np.testing.assert_array_equal(command.current_A, run.current_A[k])
        np.testing.assert_array_equal(command.force_N, run.force_N[k])
        if k + 1 < run.time_s.size:
            plant.step(command.current_A, profile.heights(run.time_s[k + 1]))


def test_states_from_corners_recover_the_state(model, options, law, road):
    from sus.simulation import simulate
    run = simulate(model, law('continuous_skyhook'), road('roll_mode'), 0.5, **options)
    states = model.states_from_corners(run['corner_position'], run['corner_velocity'],
                                       run['wheel_position'], run['wheel_velocity'],
                                       run['damper_force'])
    for k in (0, 100, 500):
        out = model.outputs(states[k], run.road_m[k])
        np.testing.assert_allclose(out.body_acceleration, run['body_acceleration'][k],
                                   rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(out.normalised_tyre_force, run['normalised_tyre_force'][k],
                                   rtol=1e-12)
