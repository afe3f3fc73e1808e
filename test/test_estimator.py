import numpy as np
import pytest

from sus.config import default_files, load_params, section
from sus_controller.estimator import VelocityEstimator
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2, ParameterError

H = 0.001
G = STANDARD_GRAVITY_M_PER_S2
#: The estimator of config/sensors.yaml.
PARAMETERS = {key: value for key, (value, _) in
              section(load_params(default_files('sensors')), 'estimator').items()}


def estimator(**overrides):
    return VelocityEstimator(H, **{**PARAMETERS, **overrides})


def run(estimator, acceleration, deflection):
    """Estimates from accelerations [m/s^2] (the accelerometers read them plus gravity)."""
    return [estimator.update(a + G, d) for a, d in zip(acceleration, deflection, strict=True)]


@pytest.mark.parametrize('frequency_hz', [1.0, 3.0, 10.0])
def test_velocities_of_sines(frequency_hz):
    t = np.arange(0, 20, H)
    w = 2 * np.pi * frequency_hz
    velocity = 0.2 * np.cos(w * t)                        # body: v_s, a = dv/dt
    acceleration = -0.2 * w * np.sin(w * t)
    deflection = 0.01 * np.sin(w * t + 0.3)               # rate = 0.01 w cos(w t + 0.3)
    estimates = run(estimator(), np.repeat(acceleration[:, None], 8, 1),
                    np.repeat(deflection[:, None], 8, 1))
    settled = t > 15
    corner = np.array([e.corner_velocity[0] for e in estimates])[settled]
    rate = np.array([e.deflection_rate[0] for e in estimates])[settled]
    true_rate = 0.01 * w * np.cos(w * t + 0.3)[settled]
    # s / (s + w_c)^2: a phase lead of 2 w_c / w, plus half a sample of lag (w h / 2).
    assert np.abs(corner - velocity[settled]).max() < 0.2 * (2 * 0.1 / frequency_hz
                                                              + w * H / 2 + 0.005)
    # Derivative: the roll-off lags by about w tau.
    assert np.abs(rate - true_rate).max() < 0.01 * w * (w * 0.002 + 0.005)
    wheel = np.array([e.wheel_velocity[0] for e in estimates])[settled]
    np.testing.assert_allclose(wheel, corner - rate)


def test_accelerometer_bias_does_not_drift():
    # A bias of 0.05 m/s^2 that appears after the start (a temperature change): the
    # velocity estimate rises to at most b / (e w_c) and comes back to zero.
    corner = 2 * np.pi * 0.1
    acceleration = np.zeros((120000, 8))
    acceleration[1000:] = 0.05
    velocity = np.array([e.corner_velocity[0] for e in
                         run(estimator(integrator_corner_hz=0.1), acceleration,
                             np.zeros((120000, 8)))])
    assert velocity.max() == pytest.approx(0.05 / (np.e * corner), rel=0.01)
    assert abs(velocity[-1]) < 1e-3 * velocity.max()


def test_starts_at_rest_on_any_reading():
    # Gravity and a bias from the first sample on, a deflection offset: all zero rates.
    estimates = run(estimator(), np.full((1000, 8), 0.3), np.full((1000, 8), 0.002))
    assert max(np.abs(e.corner_velocity).max() for e in estimates) < 1e-12
    assert max(np.abs(e.deflection_rate).max() for e in estimates) < 1e-12


def test_bad_parameters():
    with pytest.raises(ParameterError, match='integrator_corner_hz must be finite and > 0'):
        estimator(integrator_corner_hz=0.0)
