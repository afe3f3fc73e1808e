import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sus.config import default_files, load_params, section
from sus_plant import BinghamDamper, BoucWenDamper, ParameterError, VehicleModel, make_damper
from sus_plant.model import (
    BODY_VELOCITY,
    COIL_CURRENT,
    DAMPER_FORCE,
    HEAVE,
    HYSTERESIS,
    N_STATES,
)

#: Every damper key of config/vehicle.yaml but the model's name.
KEYS = {key: value for key, (value, _) in section(load_params(default_files('vehicle')),
                                                    'damper').items() if key != 'model'}


def bingham(**values):
    """The Bingham damper of config/vehicle.yaml but for ``values``."""
    return make_damper('bingham', **{**KEYS, **values})


def bouc_wen_damper(**values):
    """The Bouc-Wen damper of config/vehicle.yaml but for ``values``."""
    return make_damper('bouc_wen', **{**KEYS, **values})


VELOCITIES = np.array([-0.8, -0.05, -0.001, 0.0, 0.001, 0.05, 0.3, 1.2])


@pytest.fixture(params=[0.0, 3000.0], ids=['viscous', 'yield'])
def damper(request):
    return bingham(yield_force_max_N=request.param)


def test_current_range_spans_the_damping_bounds():
    damper = bingham()
    v = 0.2
    assert damper.steady_force(0.0, v) == pytest.approx(1500.0 * v)
    assert damper.steady_force(2.0, v) == pytest.approx(44000.0 * v)


def test_inverse_of_damping_round_trips(damper):
    wanted = np.linspace(2000.0, 40000.0, 8)
    current = damper.current_for_damping(wanted, VELOCITIES)
    moving = VELOCITIES != 0.0
    force = damper.steady_force(current, VELOCITIES)
    np.testing.assert_allclose(force[moving], wanted[moving] * VELOCITIES[moving], rtol=1e-12)
    assert np.all((current >= 0.0) & (current <= damper.current_max_A))


def test_inverse_of_force_round_trips_and_clips(damper):
    velocity = np.array([0.1, -0.1, 0.1, -0.1, 0.1, 0.0, 0.5, -0.5])
    force = np.array([1000.0, -1000.0, -500.0, 500.0, 1e6, 200.0, 10.0, -20000.0])
    current = damper.current_for_force(force, velocity)
    achieved = damper.steady_force(current, velocity)
    assert achieved[0] == pytest.approx(1000.0) and achieved[1] == pytest.approx(-1000.0)
    # Opposite sign: the damper cannot push, so the least current.
    assert current[2] == 0.0 and current[3] == 0.0
    # Beyond reach: the most current.
    assert current[4] == damper.current_max_A
    assert current[5] == 0.0  # no velocity, no force to make
    assert current[6] == 0.0  # below what 0 A gives at 0.5 m/s
    assert achieved[7] == pytest.approx(-20000.0)


def test_inverse_is_finite_at_zero_velocity(damper):
    current = damper.current_for_damping(np.full(8, 20000.0), np.zeros(8))
    assert np.all(np.isfinite(current))
    assert np.all(current > 0.0)


def test_force_lags_the_steady_force_with_tau(model):
    """tau df/dt = f_ss - f: from f = 0, df/dt = f_ss / tau."""
    x = model.initial_state()
    x[BODY_VELOCITY][HEAVE] = 0.1  # every corner extends at 0.1 m/s
    derivative = model.derivative(x, np.full(8, 2.0), np.zeros(8))
    np.testing.assert_allclose(derivative[DAMPER_FORCE], 44000.0 * 0.1 / 0.001)
    x[DAMPER_FORCE] = 500.0
    derivative = model.derivative(x, np.full(8, 2.0), np.zeros(8))
    np.testing.assert_allclose(derivative[DAMPER_FORCE], (44000.0 * 0.1 - 500.0) / 0.001)


@pytest.mark.parametrize('params, message', [
    ({'time_constant_s': 0.0}, 'time_constant_s must be finite and > 0'),
    ({'damping_max_N_s_per_m': 1000.0}, 'damping_max_N_s_per_m must exceed'),
    ({'yield_force_max_N': -1.0}, 'yield_force_max_N must be finite and >= 0'),
])
def test_bad_parameters(params, message):
    with pytest.raises(ParameterError, match=message):
        bingham(**params)


def test_make_damper_names_model_and_keys():
    assert isinstance(make_damper('bingham', **{**KEYS, 'current_max_A': 1.5}), BinghamDamper)
    with pytest.raises(ParameterError, match="damper.model must be one of "
                                             "\\['bingham', 'bouc_wen'\\]"):
        make_damper('magic')
    with pytest.raises(ParameterError, match='unknown damper parameter.*stroke_m'):
        make_damper('bingham', stroke_m=0.2)


def test_make_damper_takes_each_models_own_keys():
    """The damper section holds every model's keys; each model takes its own."""
    both = {**KEYS, 'current_max_A': 1.5, 'coil_time_constant_s': 0.02}
    assert make_damper('bingham', **both) == bingham(current_max_A=1.5)
    damper = make_damper('bouc_wen', **both)
    assert isinstance(damper, BoucWenDamper)
    assert damper.coil_time_constant_s == 0.02 and damper.nominal.current_max_A == 1.5


def rig(model, current_A, velocity, duration_s, start=None):
    """The damper alone on a test rig: every corner extends at ``velocity(t)`` [m/s] with
    ``current_A`` [A] commanded, the vehicle's states held. Returns the solution of the
    damper's states (force, then the model's own) and the index of the force."""
    x = model.initial_state() if start is None else start.copy()
    first = DAMPER_FORCE.start

    def rhs(t, y):
        x[first:] = y
        x[BODY_VELOCITY][HEAVE] = velocity(t)  # every corner at the same rate
        return model.derivative(x, np.full(8, current_A), np.zeros(8))[first:]

    return solve_ivp(rhs, (0.0, duration_s), x[first:].copy(), method='DOP853', rtol=1e-10,
                     atol=1e-9, dense_output=True, max_step=2e-4)


@pytest.fixture(scope='module')
def bouc_wen(model):
    return VehicleModel(model.vehicle, bouc_wen_damper())


def settled(model, current_A, force_N, velocity_m_per_s):
    """A start with the coil at ``current_A`` and z saturated in the direction of motion."""
    x = model.initial_state()
    x[DAMPER_FORCE] = force_N
    if x.size > N_STATES:
        x[COIL_CURRENT] = current_A
        x[HYSTERESIS] = np.sign(velocity_m_per_s) * model.damper.yield_deformation_m
    return x


def test_bouc_wen_force_velocity_loop_is_hysteretic(model, bouc_wen):
    """Over a sine stroke the force at v = 0 is +-alpha z_y, by the direction the stroke
    came from: the force-velocity curve is a loop, not a line."""
    damper, current, omega, peak = bouc_wen.damper, 1.0, 2 * np.pi * 2.0, 0.25
    start = settled(bouc_wen, current, 0.0, 1.0)
    solution = rig(bouc_wen, current, lambda t: peak * np.cos(omega * t), 1.0, start)
    # In the second cycle v crosses 0 at the top (t = 0.625 s, after extending) and at the
    # bottom (0.875 s, after compressing).
    top, bottom = solution.sol([0.625, 0.875])[0]
    alpha = (damper.alpha_min_N_per_m + damper.alpha_max_N_per_m) / 2  # at 1 A of 2
    expected = alpha * damper.yield_deformation_m
    assert top == pytest.approx(expected, rel=0.1)
    assert bottom == pytest.approx(-expected, rel=0.1)
    # The Bingham damper at the same current has no such loop beyond its 1 ms force lag.
    bingham = rig(model, current, lambda t: peak * np.cos(omega * t), 1.0).sol([0.625])[0]
    assert abs(bingham[0]) < 0.2 * expected


@pytest.mark.parametrize('current', [0.0, 0.5, 1.0, 2.0])
def test_bouc_wen_steady_force_is_the_bingham_envelope_within_16_percent(bouc_wen, current):
    """Scaled to the vehicle's map: at 0.1 to 1 m/s the saturated Bouc-Wen force is within
    16 % of the Bingham map the controllers invert, and the dynamics settle on it."""
    damper = bouc_wen.damper
    velocity = np.array([0.1, 0.2, 0.3, 0.5, 0.7, 1.0, -0.3, -1.0])
    ratio = damper.steady_force(current, velocity) / damper.nominal.steady_force(current,
                                                                                 velocity)
    assert np.all(np.abs(ratio - 1.0) <= 0.16), ratio
    # From rest and zero force, 50 ms at 0.3 m/s: 15 mm of stroke, 15 z_y.
    solution = rig(bouc_wen, current, lambda t: 0.3, 0.05, settled(bouc_wen, current, 0.0, 0.0))
    assert solution.y[0, -1] == pytest.approx(damper.steady_force(current, 0.3)[0], rel=1e-6)


@pytest.mark.parametrize('coil_time_constant_s', [0.010, 0.015, 0.020])
def test_coil_lag_gives_63_percent_of_a_force_step_after_tau(model, coil_time_constant_s):
    """A step from 0 to 2 A at 0.3 m/s: the force makes 63 % of its change tau_coil + tau
    after the step (the coil lag, then the 1 ms force lag), where the Bingham damper takes
    tau alone."""
    times = {}
    for name, damper in (('bouc_wen', bouc_wen_damper(coil_time_constant_s=coil_time_constant_s)),
                         ('bingham', model.damper)):
        plant = VehicleModel(model.vehicle, damper)
        before, after = (damper.steady_force(current, 0.3)[0] for current in (0.0, 2.0))
        solution = rig(plant, 2.0, lambda t: 0.3, 0.2, settled(plant, 0.0, before, 0.3))
        grid = np.linspace(0.0, 0.2, 20_001)
        force = solution.sol(grid)[0]
        times[name] = grid[np.argmax(force >= before + (1 - np.exp(-1)) * (after - before))]
        assert force[-1] == pytest.approx(after, rel=1e-3)
    lag = model.damper.time_constant_s
    assert times['bouc_wen'] == pytest.approx(coil_time_constant_s + lag, abs=0.1 * lag)
    assert times['bingham'] == pytest.approx(lag, abs=0.02 * lag)


@pytest.mark.parametrize('params, message', [
    ({'coil_time_constant_s': 0.0}, 'coil_time_constant_s must be finite and > 0'),
    ({'alpha_max_N_per_m': 1.0}, 'alpha_max_N_per_m must be at least alpha_min_N_per_m'),
    ({'gamma_per_m2': 0.0, 'beta_per_m2': 0.0}, 'gamma_per_m2 \\+ beta_per_m2 must be > 0'),
    ({'damping_min_N_s_per_m': -1.0}, 'damping_min_N_s_per_m must be finite and > 0'),
    ({'coil_resistance_ohm': 0.0}, 'coil_resistance_ohm must be finite and > 0'),
])
def test_bad_bouc_wen_parameters(params, message):
    with pytest.raises(ParameterError, match=message):
        bouc_wen_damper(**params)
