"""Models of the sensors a vehicle carries: sampled, noisy, biased, quantised and late.

A ``Sensor`` turns the plant's true signal (one value per channel at every plant step) into
what the sensor reports: sampled at its own rate (a divisor of the plant rate), with white
noise of a given density, a constant bias, quantisation and a transport delay, all seeded so
a run can be repeated exactly. ``VehicleSensors`` is the set an 8x8 carries, read from the
plant's outputs once per step (docs/sensors.md).
"""

from dataclasses import dataclass, replace

import numpy as np

from sus_plant.corners import N_CORNERS
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2, ParameterError
from sus_plant.schema import Parameter, parameter, schema

#: The vehicle's sensors, one per corner each: name -> (the plant output it measures, the
#: unit in its parameter names, what it adds to that output). Accelerometers measure
#: specific force: the acceleration plus gravity, +9.80665 m/s^2 at rest.
SENSORS = {
    'corner_accelerometer': ('corner_acceleration', 'm_per_s2', STANDARD_GRAVITY_M_PER_S2),
    'wheel_accelerometer': ('wheel_acceleration', 'm_per_s2', STANDARD_GRAVITY_M_PER_S2),
    'deflection_sensor': ('deflection', 'm', 0.0),
}


@dataclass(frozen=True, kw_only=True)
class SensorSpec:
    """What a sensor does to the true signal; ``{unit}`` in a field's unit is the unit of
    the sensor's output (SENSOR_UNITS). The standard deviation of one sample is
    noise_density * sqrt(rate_hz / 2) (noise over the band up to Nyquist); reports are
    rounded to the nearest multiple of the quantum.
    """

    rate_hz: float = parameter('Hz', (0.0, 1e5), 'sample rate; plant.rate_hz must be a '
                               'whole multiple of it')
    # 1 unit/sqrt(Hz) is 22 m/s^2 per sample at 1 kHz: no sensor worth reading.
    noise_density: float = parameter('{unit}/sqrt(Hz)', (0.0, 1.0), 'white-noise density')
    bias: float = parameter('{unit}', (-100.0, 100.0), 'constant offset (10 g at most)')
    quantum: float = parameter('{unit}', (0.0, 1.0), 'resolution; 0 for none')
    delay_s: float = parameter('s', (0.0, 1.0), 'transport delay, a whole number of plant '
                               'steps')

    def __post_init__(self):
        if not np.isfinite(self.rate_hz) or self.rate_hz <= 0.0:
            raise ParameterError(f'rate_hz must be finite and > 0, got {self.rate_hz!r}')
        for name in ('noise_density', 'quantum', 'delay_s'):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ParameterError(f'{name} must be finite and >= 0, got {value!r}')
        if not np.isfinite(self.bias):
            raise ParameterError(f'bias must be finite, got {self.bias!r}')


class Sensor:
    """A sensor of ``n_channels`` channels fed at every plant step.

    Parameters
    ----------
    spec : SensorSpec
    n_channels : int
    plant_rate_hz : float
        Rate at which ``sample`` is called [Hz].
    seed : int or numpy.random.SeedSequence
        Seed of the noise.
    """

    def __init__(self, spec, n_channels, plant_rate_hz, seed=0):
        decimation = plant_rate_hz / spec.rate_hz
        if abs(decimation - round(decimation)) > 1e-9 or round(decimation) < 1:
            raise ParameterError(f'rate_hz must divide the plant rate {plant_rate_hz:g} Hz, '
                                 f'got {spec.rate_hz:g} Hz')
        delay_steps = spec.delay_s * plant_rate_hz
        if abs(delay_steps - round(delay_steps)) > 1e-6:
            raise ParameterError(f'delay_s must be a whole number of plant steps '
                                 f'({1 / plant_rate_hz:g} s), got {spec.delay_s:g} s')
        self.spec = spec
        self.decimation = int(round(decimation))
        self.delay_steps = int(round(delay_steps))
        self.sigma = spec.noise_density * np.sqrt(spec.rate_hz / 2.0)
        self._rng = np.random.default_rng(seed)
        # Samples taken but not yet due, as (due step, values).
        self._pipeline = []
        self._step = 0
        self.latest = None

    def sample(self, true_values):
        """Feed the true values of this plant step; returns the report due now, or None.

        A report due now is the sensor's sample of ``delay_steps`` steps ago (the samples
        are taken every ``decimation`` steps, from step 0).
        """
        if self._step % self.decimation == 0:
            values = np.asarray(true_values, dtype=float) + self.spec.bias
            if self.sigma > 0.0:
                values = values + self._rng.normal(0.0, self.sigma, values.shape)
            if self.spec.quantum > 0.0:
                values = np.round(values / self.spec.quantum) * self.spec.quantum
            self._pipeline.append((self._step + self.delay_steps, values))
        self._step += 1
        due = self._step - 1
        report = None
        while self._pipeline and self._pipeline[0][0] <= due:
            report = self._pipeline.pop(0)[1]
        if report is not None:
            self.latest = report
        return report

    def read(self, true_values):
        """Feed the true values of this plant step; returns what the sensor's output holds.

        That is its newest report (sample and hold) or, until the first is due, its first
        sample: a run starts from rest, where the sensor has been reading the same.
        """
        self.sample(true_values)
        return self._pipeline[0][1] if self.latest is None else self.latest


class VehicleSensors:
    """The sensors of SENSORS at the 8 corners, read from the plant's outputs at every step.

    Parameters
    ----------
    specs : dict
        {sensor name: SensorSpec} for every name of SENSORS.
    plant_rate_hz : float
        Rate at which ``read`` is called [Hz].
    seed : int
        Seed of the noise; each sensor draws from its own stream spawned from it, so its
        noise at a step depends only on the seed, the sensor and the step.
    """

    def __init__(self, specs, plant_rate_hz, seed=0):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterError(f'seed must be an integer >= 0, got {seed!r}')
        self.specs = dict(specs)
        self.plant_rate_hz = plant_rate_hz
        self.seed = int(seed)
        self.reset()

    def reset(self):
        """Back to the start of a run: empty pipelines, noise from the start of its streams."""
        streams = np.random.SeedSequence(self.seed).spawn(len(SENSORS))
        self.sensors = {}
        for name, stream in zip(SENSORS, streams, strict=True):
            try:
                self.sensors[name] = Sensor(self.specs[name], N_CORNERS, self.plant_rate_hz,
                                            stream)
            except ParameterError as error:
                raise ParameterError(f'{name}.{error}') from None

    def read(self, outputs):
        """What each sensor's output holds at this step, {sensor name: (8,) array}.

        ``outputs``: the plant's outputs at this step (sus_plant.model.Outputs). Call once
        per plant step, from step 0 on.
        """
        return {name: sensor.read(getattr(outputs, SENSORS[name][0]) + SENSORS[name][2])
                for name, sensor in self.sensors.items()}


#: The unit of each sensor's output, by the unit in its parameter names (SENSORS).
SENSOR_UNITS = {'m_per_s2': 'm/s^2', 'm': 'm'}


def sensors_schema():
    """{key: Parameter} of the sensors section of config/sensors.yaml (make_sensors' keys)."""
    entries = {'seed': Parameter(int, '-', (0, 2**31 - 1), "seed of the sensors' noise")}
    spec = schema(SensorSpec)
    for name, (_, unit, _) in SENSORS.items():
        for key, field in _spec_fields(unit).items():
            entry = spec[field]
            entries[f'{name}.{key}'] = replace(
                entry, unit=entry.unit.format(unit=SENSOR_UNITS[unit]))
    return entries


def make_sensors(plant_rate_hz, seed, **values):
    """VehicleSensors from parameters named as in config/sensors.yaml.

    ``values``: ``<sensor>.<key>`` for each sensor of SENSORS, keys ``rate_hz``, ``delay_s``,
    ``noise_density_<unit>_per_sqrt_hz``, ``bias_<unit>`` and ``quantum_<unit>`` (unit as
    in SENSORS), every one of them (sensors_schema).
    """
    fields = {name: {} for name in SENSORS}
    for key, value in values.items():
        name, _, key_name = key.partition('.')
        if name not in SENSORS:
            raise ParameterError(f'unknown sensor {name!r} in {key!r}; known: '
                                 f'{", ".join(SENSORS)}')
        spec_fields = _spec_fields(SENSORS[name][1])
        if key_name not in spec_fields:
            raise ParameterError(f'unknown parameter {key!r}; {name} takes '
                                 f'{", ".join(spec_fields)}')
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f'{key} must be a number, got {value!r}')
        fields[name][spec_fields[key_name]] = float(value)
    missing = [key for key in sensors_schema() if key != 'seed' and key not in values]
    if missing:
        raise ParameterError(f'missing parameter(s): {", ".join(missing)}')
    specs = {}
    for name, given in fields.items():
        try:
            specs[name] = SensorSpec(**given)
        except ParameterError as error:
            # The spec names its field; name the parameter instead.
            field, _, reason = str(error).partition(' ')
            key_name = {value: key for key, value in _spec_fields(SENSORS[name][1]).items()}
            raise ParameterError(f'{name}.{key_name[field]} {reason}') from None
    return VehicleSensors(specs, plant_rate_hz, seed)


def _spec_fields(unit):
    """{parameter name: SensorSpec field} for a sensor measuring in ``unit``."""
    return {'rate_hz': 'rate_hz', 'delay_s': 'delay_s',
            f'noise_density_{unit}_per_sqrt_hz': 'noise_density', f'bias_{unit}': 'bias',
            f'quantum_{unit}': 'quantum'}
