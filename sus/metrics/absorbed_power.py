"""Absorbed power: the vertical ride criterion of military vehicle mobility (the 6 W limit).

Pradko and Lee measured the mechanical power a seated man absorbs in vertical vibration; Lins
(US Army TACOM, 1972) condensed it into a filter on the vertical acceleration at the seat,
whose squared output is the instantaneous absorbed power. The NATO Reference Mobility Model
takes the speed at which its time average reaches 6 W as the ride-limited speed over rough
terrain. The filter used here is the one Project Chrono applies in its NRMM-style ride test
(``ChAbsorbed_Power_Vertical`` in ``src/chrono/utils/ChFilters.cpp``, with acceleration in
ft/s^2): its digital coefficients are the bilinear transform, at the sample step, of::

    H(s) = 14.5 s (s + 44) / ((s + 63) (s^2 + 24 s + 750))      [W^0.5 per ft/s^2]

The weighting peaks at 4.5 Hz, near the whole-body resonance of a seated person: a 1 m/s^2
r.m.s. sine absorbs 2.24 W there, 0.083 W at 1 Hz and 0.53 W at 10 Hz.
"""

from functools import lru_cache

import numpy as np
from scipy import signal

from sus.metrics.iso2631 import _frequencies, _sample_rate, _time_history

#: The filter takes ft/s^2 (Lins); [ft/m].
FEET_PER_METRE = 1.0 / 0.3048

#: H(s) as gain, zeros and poles [rad/s].
GAIN = 14.5
ZEROS_RAD_PER_S = (0.0, -44.0)
POLES_RAD_PER_S = (-63.0, -12.0 + np.sqrt(606.0) * 1j, -12.0 - np.sqrt(606.0) * 1j)

#: Ride limit of the NATO Reference Mobility Model [W].
RIDE_LIMIT_W = 6.0


def ap_response(f_hz):
    """Absorbed power per squared r.m.s. acceleration of a vertical sine at ``f_hz``.

    This is the absorbed-power coefficient K(f) = |H(j 2 pi f)|^2 of the analog filter, in
    SI units: a sine of r.m.s. value a at frequency f makes a person absorb K(f) a^2.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz], finite and non-negative; any shape.

    Returns
    -------
    ndarray
        K(f) [W / (m/s^2)^2], same shape as ``f_hz``.
    """
    s = 2j * np.pi * _frequencies(f_hz)
    h = GAIN * np.prod([s - z for z in ZEROS_RAD_PER_S], axis=0) / np.prod(
        [s - p for p in POLES_RAD_PER_S], axis=0)
    return np.abs(h * FEET_PER_METRE) ** 2


def ap_sos(fs_hz):
    """Digital absorbed-power filter at ``fs_hz``, input in m/s^2, as second-order sections.

    The bilinear transform without prewarping, as Chrono makes it: frequency f maps to
    (fs / pi) tan(pi f / fs), so a component at f is weighted as the analog filter weights a
    frequency higher by about (pi f / fs)^2 / 3 relative, which moves the weighting by at
    most 2.7 times that (its steepest slope, near 2.6 Hz); at fs = 1000 Hz, under 0.3 % up
    to 17 Hz, where the weighting has fallen to a twelfth of its peak.

    Parameters
    ----------
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    ndarray, shape (2, 6)
        Second-order sections for ``scipy.signal.sosfilt``; the squared output is in W.
        A copy of a design made once per rate.
    """
    return _ap_sos(_sample_rate(fs_hz)).copy()


@lru_cache(maxsize=16)
def _ap_sos(fs_hz):
    zeros, poles, gain = signal.bilinear_zpk(ZEROS_RAD_PER_S, POLES_RAD_PER_S,
                                             GAIN * FEET_PER_METRE, fs_hz)
    return signal.zpk2sos(zeros, poles, gain)


def instantaneous_absorbed_power(acceleration, fs_hz):
    """Absorbed power p(t) [W]: the squared output of the filter, run causally from rest.

    The filter's slowest pole (12 rad/s) makes its start-up transient die out within half a
    second of a record that does not start at rest.

    Parameters
    ----------
    acceleration : array_like, shape (n,)
        Vertical acceleration at the seat or floor [m/s^2] sampled at ``fs_hz``.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    ndarray, shape (n,)
        p(t) [W].
    """
    acceleration = _time_history(acceleration, 'acceleration')
    return signal.sosfilt(ap_sos(fs_hz), acceleration) ** 2


def absorbed_power(acceleration_m_per_s2, fs_hz):
    """Average absorbed power of a vertical acceleration record [W]; 6 W is the ride limit.

    Parameters
    ----------
    acceleration_m_per_s2 : array_like, shape (n,)
        Vertical acceleration at the seat or floor [m/s^2] sampled at ``fs_hz``.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    float
        Mean of p(t) over the record [W].
    """
    return float(np.mean(instantaneous_absorbed_power(acceleration_m_per_s2, fs_hz)))
