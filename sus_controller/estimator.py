"""What a law reads, estimated from the sensors a vehicle carries.

From a body accelerometer at each corner (specific force, gravity included) and a
deflection sensor at each suspension (docs/sensors.md):

- corner acceleration: the reading less standard gravity;
- corner absolute velocity: that acceleration through s / (s + w_c)^2, an integrator 1 / s
  followed by a second-order high-pass s^2 / (s + w_c)^2. Its gain at 0 Hz is 0, so a
  constant accelerometer bias leaves no velocity error at all (a plain integrator ramps,
  a leaky 1 / (s + w_c) keeps an offset b / w_c); at frequency w >> w_c it is a true
  integral within a phase lead of 2 w_c / w;
- deflection: the reading;
- deflection rate: the slope over the next sample of the deflection low-passed through
  1 / (tau s + 1), i.e. a derivative rolled off above 1 / tau;
- wheel velocity: corner velocity less deflection rate.

Both filters are discretised exactly for inputs held over a sample (zero-order hold), and
start in the steady state of the first sample (a run starts from rest).
"""
from dataclasses import dataclass

import numpy as np

from sus_controller.law import Measurement
from sus_plant.params import STANDARD_GRAVITY_M_PER_S2, ParameterError
from sus_plant.schema import parameter

#: The Measurement fields the estimator gives; the others it leaves NaN.
ESTIMATED = ('corner_acceleration', 'corner_velocity', 'deflection', 'deflection_rate',
             'wheel_velocity')


@dataclass(frozen=True, kw_only=True)
class EstimatorParameters:
    """The estimator section of config/sensors.yaml."""

    integrator_corner_hz: float = parameter(
        'Hz', (0.0, 100.0), 'corner w_c / (2 pi) of the velocity integrator s / (s + w_c)^2: '
        'below it the integrator forgets')
    derivative_time_constant_s: float = parameter(
        's', (0.0, 1.0), 'roll-off tau of the deflection-rate filter s / (tau s + 1)')


class VelocityEstimator:
    """Per-corner estimates from corner accelerometers and deflection sensors.

    Parameters
    ----------
    sample_s : float
        Sample period of the inputs [s].
    integrator_corner_hz, derivative_time_constant_s : float
        As in EstimatorParameters.
    """

    def __init__(self, sample_s, integrator_corner_hz, derivative_time_constant_s):
        for name, value in (('sample_s', sample_s), ('integrator_corner_hz', integrator_corner_hz),
                            ('derivative_time_constant_s', derivative_time_constant_s)):
            if not np.isfinite(value) or value <= 0.0:
                raise ParameterError(f'{name} must be finite and > 0, got {value!r}')
        corner = 2.0 * np.pi * integrator_corner_hz
        # s / (s + w_c)^2 in controllable form, state (x, dx/dt), output dx/dt; its
        # zero-order-hold discretisation from the exponential of [[A, B], [0, 0]] h.
        continuous = np.zeros((3, 3))
        continuous[0, 1] = 1.0
        continuous[1, :] = (-corner ** 2, -2.0 * corner, 1.0)
        # Imported here: every node imports this module (its parameters are a section of
        # the params files), while only one in sensor mode builds an estimator.
        from scipy.linalg import expm

        discrete = expm(continuous * sample_s)
        self._integrator_a = discrete[:2, :2]
        self._integrator_b = discrete[:2, 2]
        # Its state held by a constant input u is steady_state * u.
        self._integrator_steady = np.linalg.solve(np.eye(2) - self._integrator_a,
                                                  self._integrator_b)
        self._lowpass_decay = np.exp(-sample_s / derivative_time_constant_s)
        self._rate_gain = (1.0 - self._lowpass_decay) / sample_s
        self.reset()

    def reset(self):
        """Start again: both filters settle on the next sample."""
        self._integrator = None
        self._deflection_lowpass = None

    def update(self, corner_accelerometer, deflection_sensor):
        """Estimates at this sample from the readings of the corner accelerometers
        (specific force [m/s^2]) and of the deflection sensors [m], (8,) each.

        Returns a Measurement with the fields of ESTIMATED, NaN in the others.
        """
        acceleration = np.asarray(corner_accelerometer, dtype=float) \
            - STANDARD_GRAVITY_M_PER_S2
        deflection = np.array(deflection_sensor, dtype=float)
        if self._integrator is None:
            self._integrator = np.outer(self._integrator_steady, acceleration)
            self._deflection_lowpass = deflection.copy()
        corner_velocity = self._integrator[1].copy()
        rate = self._rate_gain * (deflection - self._deflection_lowpass)
        estimate = Measurement(corner_acceleration=acceleration,
                               corner_velocity=corner_velocity, deflection=deflection,
                               deflection_rate=rate, wheel_velocity=corner_velocity - rate)
        # Advance both filters over the sample, the inputs held.
        self._integrator = (self._integrator_a @ self._integrator
                            + np.outer(self._integrator_b, acceleration))
        self._deflection_lowpass = (self._lowpass_decay * self._deflection_lowpass
                                    + (1.0 - self._lowpass_decay) * deflection)
        return estimate

