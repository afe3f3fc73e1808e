import numpy as np
import pytest

from sus.config import load_sensors
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2, ParameterError
from sus_plant.sensors import SENSORS, Sensor, SensorSpec, make_sensors

IDEAL = dict(rate_hz=1000.0, noise_density=0.0, bias=0.0, quantum=0.0, delay_s=0.0)
#: make_sensors' keys of ideal sensors at 1 kHz.
IDEAL_SENSORS = {f'{name}.{key}': value for name, (_, unit, _) in SENSORS.items()
                 for key, value in (('rate_hz', 1000.0), ('delay_s', 0.0),
                                    (f'noise_density_{unit}_per_sqrt_hz', 0.0),
                                    (f'bias_{unit}', 0.0), (f'quantum_{unit}', 0.0))}


def spec(**values):
    """An ideal sensor at 1 kHz but for ``values``."""
    return SensorSpec(**{**IDEAL, **values})


def feed(sensor, signal):
    return [sensor.sample(row) for row in signal]


def test_ideal_sensor_reports_the_truth_every_step():
    sensor = Sensor(spec(), 2, 1000.0)
    signal = np.arange(10.0).reshape(5, 2)
    np.testing.assert_array_equal(np.array(feed(sensor, signal)), signal)


def test_rate_and_delay():
    sensor = Sensor(spec(rate_hz=250.0, delay_s=0.002), 1, 1000.0)
    reports = feed(sensor, np.arange(12.0).reshape(-1, 1))
    due = [(k, r[0]) for k, r in enumerate(reports) if r is not None]
    # Samples at steps 0, 4, 8 reported 2 steps later.
    assert due == [(2, 0.0), (6, 4.0), (10, 8.0)]
    assert sensor.latest[0] == 8.0


def test_noise_density_bias_and_seed():
    noisy = spec(noise_density=0.01, bias=0.3)
    reports = np.array(feed(Sensor(noisy, 1, 1000.0, seed=5), np.zeros((20000, 1))))
    assert reports.mean() == pytest.approx(0.3, abs=0.01)
    assert reports.std() == pytest.approx(0.01 * np.sqrt(500.0), rel=0.03)
    again = np.array(feed(Sensor(noisy, 1, 1000.0, seed=5), np.zeros((20000, 1))))
    np.testing.assert_array_equal(reports, again)


def test_quantisation():
    sensor = Sensor(spec(quantum=0.25), 3, 1000.0)
    np.testing.assert_array_equal(sensor.sample([0.1, 0.2, -0.4]), [0.0, 0.25, -0.5])


@pytest.mark.parametrize('values, message', [
    (dict(rate_hz=300.0), 'rate_hz must divide the plant rate 1000 Hz'),
    (dict(delay_s=0.0005), 'delay_s must be a whole number of plant steps'),
])
def test_bad_timing(values, message):
    with pytest.raises(ParameterError, match=message):
        Sensor(spec(**values), 1, 1000.0)


@pytest.mark.parametrize('values, message', [
    (dict(rate_hz=0.0), 'rate_hz must be finite and > 0'),
    (dict(noise_density=-1.0), 'noise_density must be finite and >= 0'),
    (dict(bias=float('inf')), 'bias must be finite'),
])
def test_bad_spec(values, message):
    with pytest.raises(ParameterError, match=message):
        spec(**values)


def test_read_holds_the_first_sample_until_the_first_report():
    sensor = Sensor(spec(rate_hz=500.0, delay_s=0.003), 1, 1000.0)
    held = [sensor.read([value])[0] for value in np.arange(1.0, 9.0)]
    # Samples at steps 0, 2, 4, .. (values 1, 3, 5, ..) each due 3 steps later.
    assert held == [1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 3.0, 5.0]


def vehicle_outputs(model, acceleration=0.0):
    outputs = model.outputs(model.initial_state(), np.zeros(8))
    outputs.corner_acceleration[:] = acceleration
    return outputs


def test_vehicle_sensors_read_specific_force_and_repeat_after_reset(model):
    sensors = make_sensors(1000.0, seed=3, **{
        **IDEAL_SENSORS,
        'corner_accelerometer.noise_density_m_per_s2_per_sqrt_hz': 0.01,
        'wheel_accelerometer.noise_density_m_per_s2_per_sqrt_hz': 0.01})
    first = [sensors.read(vehicle_outputs(model, 0.5)) for _ in range(2000)]
    corner = np.array([reading['corner_accelerometer'] for reading in first])
    wheel = np.array([reading['wheel_accelerometer'] for reading in first])
    assert corner.mean() == pytest.approx(0.5 + STANDARD_GRAVITY_M_PER_S2, abs=0.01)
    assert wheel.mean() == pytest.approx(STANDARD_GRAVITY_M_PER_S2, abs=0.01)
    # Each sensor draws its own noise; the deflection sensor, ideal, reads the truth.
    assert np.abs(np.corrcoef(corner[:, 0], wheel[:, 0])[0, 1]) < 0.1
    np.testing.assert_array_equal([reading['deflection_sensor'] for reading in first], 0.0)
    sensors.reset()
    again = np.array([sensors.read(vehicle_outputs(model, 0.5))['corner_accelerometer']
                      for _ in range(2000)])
    np.testing.assert_array_equal(again, corner)


def test_config_sensors_are_datasheet_grade(model):
    # config/sensors.yaml: noise of a MEMS accelerometer per sample at 1 kHz about
    # 80 ug/sqrt(Hz) * sqrt(500 Hz) = 1.8 mg; a reading is the truth plus bias, within
    # four times that.
    sensors = load_sensors(1000.0)
    corner = sensors.specs['corner_accelerometer']
    assert corner.noise_density * np.sqrt(500.0) == pytest.approx(0.0175, rel=0.05)
    reading = sensors.read(vehicle_outputs(model))
    assert reading['corner_accelerometer'] == pytest.approx(
        np.full(8, STANDARD_GRAVITY_M_PER_S2 + corner.bias), abs=4 * 0.0175)


@pytest.mark.parametrize('values, message', [
    ({'gyro.rate_hz': 100.0}, "unknown sensor 'gyro'"),
    ({'deflection_sensor.bias_m_per_s2': 0.1},
     "unknown parameter 'deflection_sensor.bias_m_per_s2'; deflection_sensor takes"),
    ({'deflection_sensor.quantum_m': -1.0}, 'deflection_sensor.quantum_m must be finite'),
    ({'wheel_accelerometer.rate_hz': 300.0}, 'wheel_accelerometer.rate_hz must divide'),
    ({'deflection_sensor.delay_s': True}, 'deflection_sensor.delay_s must be a number'),
])
def test_bad_sensor_parameters(values, message):
    with pytest.raises(ParameterError, match=message):
        make_sensors(1000.0, 1, **{**IDEAL_SENSORS, **values})


def test_bad_seed():
    with pytest.raises(ParameterError, match='seed must be an integer >= 0'):
        make_sensors(1000.0, seed=-1, **IDEAL_SENSORS)
