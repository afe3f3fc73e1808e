"""ISO 2631-1:1997 whole-body vibration: the vertical weighting Wk and values derived from it.

Annex A defines Wk as the product of four analog sections, with p = j 2 pi f and
w_i = 2 pi f_i::

    band-limiting high-pass   Hh = 1 / (1 + sqrt(2) w1/p + (w1/p)^2)
    band-limiting low-pass    Hl = 1 / (1 + sqrt(2) p/w2 + (p/w2)^2)
    a-v transition            Ht = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)
    upward step               Hs = (w5/w6)^2 (1 + p/(Q5 w5) + (p/w5)^2)
                                             / (1 + p/(Q6 w6) + (p/w6)^2)

with the Wk constants below. Evaluated at the nominal one-third-octave
frequencies, |Hh Hl Ht Hs| reproduces the weighting factors of Table 3 (0.482 at 1 Hz,
1.054 at 6.3 Hz, 0.405 at 31.5 Hz, ...).
"""

from functools import lru_cache

import numpy as np
from scipy import signal

# ISO 2631-1:1997 Annex A, weighting Wk [Hz]; Q1 = Q2 = 1/sqrt(2) (Butterworth band limits).
F1_HZ, F2_HZ = 0.4, 100.0
F3_HZ, F4_HZ, Q4 = 12.5, 12.5, 0.63
F5_HZ, Q5, F6_HZ, Q6 = 2.37, 0.91, 3.35, 0.91
Q1 = Q2 = 1.0 / np.sqrt(2.0)
CORNERS_HZ = (F1_HZ, F2_HZ, F3_HZ, F4_HZ, F5_HZ, F6_HZ)


def wk_response(f_hz):
    """Gain |Wk(j 2 pi f)| of the analog ISO 2631-1 weighting Wk.

    Parameters
    ----------
    f_hz : array_like
        Frequencies [Hz], finite and non-negative; any shape.

    Returns
    -------
    ndarray
        Weighting factor [-] at each frequency, same shape as ``f_hz``.
    """
    s = 2j * np.pi * _frequencies(f_hz)
    response = np.ones_like(s)
    for b, a in _sections(CORNERS_HZ):
        response *= np.polyval(b, s) / np.polyval(a, s)
    return np.abs(response)


def wk_sos(fs_hz):
    """Digital Wk filter at sample rate ``fs_hz``, as second-order sections.

    Each analog section goes through the bilinear transform with its corner frequencies
    prewarped, f -> (fs / pi) tan(pi f / fs), so every corner lands where the standard puts
    it. What remains is the compression of the frequency axis towards Nyquist: the digital
    gain falls below the analog one by about 2.2 (f / fs)^2 relative, i.e. at fs = 1000 Hz
    by < 0.1 % up to 20 Hz, 0.5 % at 50 Hz and 1.4 % at 80 Hz; below 10 Hz the error is
    under 1e-4.

    Parameters
    ----------
    fs_hz : float
        Sample rate [Hz]; must exceed twice the 100 Hz band-limiting corner.

    Returns
    -------
    ndarray, shape (4, 6)
        Second-order sections for ``scipy.signal.sosfilt`` (a copy of a design made once
        per rate: a design took longer than filtering a 10 s record).
    """
    return _wk_sos(_sample_rate(fs_hz)).copy()


@lru_cache(maxsize=16)
def _wk_sos(fs_hz):
    if fs_hz <= 2.0 * F2_HZ:
        raise ValueError(f'fs_hz must exceed {2.0 * F2_HZ:g} Hz, twice the {F2_HZ:g} Hz '
                         f'band-limiting corner of Wk, got {fs_hz!r}')
    warped = fs_hz / np.pi * np.tan(np.pi * np.asarray(CORNERS_HZ) / fs_hz)
    return np.vstack([signal.tf2sos(*signal.bilinear(b, a, fs_hz)) for b, a in _sections(warped)])


def weighted(acceleration, fs_hz):
    """Wk-weighted time history a_w(t), filtered causally from rest.

    The filter starts with zero state, which is exact for a record that starts at rest;
    otherwise the first few seconds carry the 0.4 Hz high-pass transient.

    Parameters
    ----------
    acceleration : array_like, shape (n,)
        Vertical acceleration [m/s^2] sampled at ``fs_hz``.
    fs_hz : float
        Sample rate [Hz] (see ``wk_sos``).

    Returns
    -------
    ndarray, shape (n,)
        Weighted acceleration a_w [m/s^2].
    """
    acceleration = _time_history(acceleration, 'acceleration')
    return signal.sosfilt(wk_sos(fs_hz), acceleration)


def weighted_rms(acceleration, fs_hz):
    """ISO 2631-1 overall value a_w: r.m.s. of the Wk-weighted acceleration (eq. 1).

    Parameters
    ----------
    acceleration : array_like, shape (n,)
        Vertical acceleration [m/s^2] sampled at ``fs_hz``.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    float
        a_w [m/s^2].
    """
    return rms(weighted(acceleration, fs_hz))


def vdv(weighted, fs_hz):
    """Vibration dose value (int a_w^4 dt)^(1/4), ISO 2631-1 eq. 8.

    The integral is the rectangle rule over the samples, exact for periodic signals taken
    over whole periods.

    Parameters
    ----------
    weighted : array_like, shape (n,)
        Weighted acceleration a_w [m/s^2] sampled at ``fs_hz``.
    fs_hz : float
        Sample rate [Hz].

    Returns
    -------
    float
        VDV [m/s^1.75].
    """
    weighted = _time_history(weighted, 'weighted')
    return (weighted.size / _sample_rate(fs_hz)) ** 0.25 * _power_mean(weighted, 4)


def crest_factor(weighted):
    """Crest factor: peak |a_w| over r.m.s. a_w (ISO 2631-1 6.2.1); sqrt(2) for a sine.

    Parameters
    ----------
    weighted : array_like, shape (n,)
        Weighted acceleration a_w [m/s^2].

    Returns
    -------
    float
        Crest factor [-]; nan for a signal that is zero throughout.
    """
    weighted = _time_history(weighted, 'weighted')
    peak = np.max(np.abs(weighted))
    if peak == 0.0:
        return np.nan
    # In units of the peak: the rms of a subnormal signal would keep too few digits.
    return float(1.0 / np.sqrt(np.mean((weighted / peak) ** 2)))


def rms(x):
    """Root mean square over all elements of ``x``.

    Parameters
    ----------
    x : array_like
        Non-empty, finite; any shape. Units carry over to the result.

    Returns
    -------
    float
    """
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        raise ValueError(f'x must not be empty, got shape {x.shape}')
    _check_finite(x, 'x')
    return _power_mean(x, 2)


def _sections(corners_hz):
    """(b, a) in descending powers of s of Hh, Hl, Ht, Hs for corners f1..f6 [Hz]."""
    w1, w2, w3, w4, w5, w6 = 2.0 * np.pi * np.asarray(corners_hz)
    return [
        ([1.0, 0.0, 0.0], [1.0, w1 / Q1, w1 ** 2]),
        ([w2 ** 2], [1.0, w2 / Q2, w2 ** 2]),
        ([w4 ** 2 / w3, w4 ** 2], [1.0, w4 / Q4, w4 ** 2]),
        # Hs multiplied out: the factor (w5/w6)^2 cancels the quadratics' normalisation.
        ([1.0, w5 / Q5, w5 ** 2], [1.0, w6 / Q6, w6 ** 2]),
    ]


def _power_mean(x, p):
    """(mean |x|^p)^(1/p), computed on x / max|x| so that no power under- or overflows."""
    peak = np.max(np.abs(x))
    if peak == 0.0:
        return 0.0
    return float(peak * np.mean(np.abs(x / peak) ** p) ** (1.0 / p))


def _time_history(x, name):
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f'{name} must be a non-empty 1-D array of samples, got shape {x.shape}')
    _check_finite(x, name)
    return x


def _check_finite(x, name):
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f'{name} must be finite, got {bad.size} non-finite value(s), the first '
                         f'at flat index {bad[0]}: {x.flat[bad[0]]!r}')


def _frequencies(f_hz):
    f_hz = np.asarray(f_hz, dtype=float)
    bad = np.flatnonzero(~(np.isfinite(f_hz) & (f_hz >= 0.0)))
    if bad.size:
        raise ValueError(f'f_hz must be finite and non-negative [Hz], got {f_hz.flat[bad[0]]!r} '
                         f'at flat index {bad[0]}')
    return f_hz


def _sample_rate(fs_hz):
    try:
        rate = float(fs_hz)
    except (TypeError, ValueError):
        rate = np.nan
    if not (np.isfinite(rate) and rate > 0.0):
        raise ValueError(f'fs_hz must be a finite sample rate > 0 [Hz], got {fs_hz!r}')
    return rate
