"""Sinusoidal excitation with a phase per wheel: the paper's pitch and roll modes."""

from dataclasses import dataclass

import numpy as np

from sus_plant.corners import N_CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import parameter
from sus_road.road import HEIGHT_RANGE, Road, check_finite, check_positive

AXLE = np.repeat(np.arange(4), 2)
RIGHT = np.tile([False, True], 4)


def _amplitude(unset=False):
    return parameter('m', HEIGHT_RANGE, 'amplitude A of the sine under each wheel',
                     changeable=True, unset=unset)


def _frequency(unset=False):
    # Up to 100 Hz: past the wheel hop (13 Hz) and the tyre's band, well below the plant's
    # 500 Hz Nyquist frequency.
    return parameter('Hz', (0.0, 100.0), 'frequency f of the sine', changeable=True,
                     unset=unset)


def _phase(side):
    return parameter('deg', (-360.0, 360.0), f'phase of the {side}', changeable=True)


@dataclass(frozen=True, kw_only=True)
class SineParameters:
    """The sine profile: every value given (it has no defaults)."""

    amplitude_m: float = _amplitude(unset=True)
    frequency_hz: float = _frequency(unset=True)
    phase_deg: tuple = parameter('deg', (-360.0, 360.0), 'phase of the sine under each of '
                                 'the 8 wheels, corner order', changeable=True, unset=True)


@dataclass(frozen=True, kw_only=True)
class PitchModeParameters:
    """The paper's pitch mode."""

    amplitude_m: float = _amplitude()
    frequency_hz: float = _frequency()
    rear_phase_deg: float = _phase('rear axles 3 and 4 against the front axles 1 and 2')


@dataclass(frozen=True, kw_only=True)
class RollModeParameters:
    """The paper's roll mode."""

    amplitude_m: float = _amplitude()
    frequency_hz: float = _frequency()
    right_phase_deg: float = _phase('right wheels against the left ones')


class SineRoad(Road):
    """z_r,i(t) = A sin(2 pi f t + phase_i) under wheel i.

    Parameters
    ----------
    amplitude_m : float
        A [m].
    frequency_hz : float
        f [Hz].
    phase_deg : sequence of 8 floats
        phase_i [deg], corner order.
    """

    def __init__(self, amplitude_m, frequency_hz, phase_deg):
        check_finite('amplitude_m', amplitude_m)
        check_positive('frequency_hz', frequency_hz)
        phase = np.asarray(phase_deg, dtype=float).reshape(-1)
        if phase.shape != (N_CORNERS,) or not np.all(np.isfinite(phase)):
            raise ParameterError(f'phase_deg must be {N_CORNERS} finite numbers, got {phase_deg!r}')
        self.amplitude_m = float(amplitude_m)
        self.frequency_hz = float(frequency_hz)
        self.phase_rad = np.radians(phase)

    def heights(self, time_s):
        t = np.asarray(time_s, dtype=float)
        angle = 2.0 * np.pi * self.frequency_hz * t[..., np.newaxis] + self.phase_rad
        return self.amplitude_m * np.sin(angle)

    @classmethod
    def from_params(cls, axle_positions_m, amplitude_m, frequency_hz, phase_deg):
        return cls(amplitude_m, frequency_hz, phase_deg)

    @classmethod
    def pitch_mode(cls, axle_positions_m, amplitude_m, frequency_hz, rear_phase_deg):
        """Front axles (1, 2) at phase 0, rear axles (3, 4) at ``rear_phase_deg``."""
        check_finite('rear_phase_deg', rear_phase_deg)
        return cls(amplitude_m, frequency_hz, np.where(AXLE >= 2, rear_phase_deg, 0.0))

    @classmethod
    def roll_mode(cls, axle_positions_m, amplitude_m, frequency_hz, right_phase_deg):
        """Left wheels at phase 0, right wheels at ``right_phase_deg``."""
        check_finite('right_phase_deg', right_phase_deg)
        return cls(amplitude_m, frequency_hz, np.where(RIGHT, right_phase_deg, 0.0))

    @classmethod
    def flat(cls, axle_positions_m):
        """A level road (zero amplitude)."""
        return cls(0.0, 1.0, np.zeros(N_CORNERS))
