"""Random roads of ISO 8608 classes A to H, reproducible from a seed."""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from sus_plant.params import ParameterError
from sus_plant.schema import parameter
from sus_road.road import TrackRoad, check_positive, speed_parameter

#: Geometric mean of the displacement PSD G_d(n_0) at n_0 = 0.1 cycle/m [m^3], ISO 8608.
CLASS_PSD_M3 = {c: 16e-6 * 4**i for i, c in enumerate('ABCDEFGH')}
REFERENCE_WAVENUMBER = 0.1  # n_0 [cycle/m]
WAVINESS = 2.0              # w: G_d(n) = G_d(n_0) (n / n_0)^-w
SPACING_M = 0.01            # between the points of a track, well below 1/2.83 m


def _wavenumber(which):
    # ISO 8608's band is 0.011-2.83 cycle/m; the track is sampled every 1 cm.
    return parameter('cycle/m', (0.001, 10.0), f'{which} spatial frequency of the road',
                     changeable=True)


@dataclass(frozen=True, kw_only=True)
class Iso8608Parameters:
    road_class: str = parameter(None, None, 'ISO 8608 road class, A (smoothest) to H',
                                choices=tuple(CLASS_PSD_M3), changeable=True)
    speed_m_per_s: float = speed_parameter()
    # 10 km: a million points per track at 1 cm.
    length_m: float = parameter('m', (1.0, 1e4), 'length L of the generated road; beyond it '
                                'the road repeats', changeable=True)
    seed: int = parameter('-', (0, 2**31 - 1), 'seed of the random road', changeable=True)
    wavenumber_min: float = _wavenumber('lowest')
    wavenumber_max: float = _wavenumber('highest')


class Iso8608Road(TrackRoad):
    """Left and right tracks drawn from the ISO 8608 spectrum of a road class.

    G_d(n) = G_d(n_0) (n / n_0)^-2 over [n_min, n_max] [cycle/m]; each track is a sum of
    cosines at spacing 1/L with amplitudes sqrt(2 G_d(n) dn) and random phases from ``seed``
    (the two tracks are independent). Before the start of the track the road is flat.

    Parameters
    ----------
    axle_positions_m : 4 floats
    road_class, speed_m_per_s, length_m, seed, wavenumber_min, wavenumber_max
        As in Iso8608Parameters.
    """

    def __init__(self, axle_positions_m, road_class, speed_m_per_s, length_m, seed,
                 wavenumber_min, wavenumber_max):
        super().__init__(axle_positions_m, speed_m_per_s)
        if road_class not in CLASS_PSD_M3:
            raise ParameterError(f'road_class must be one of A..H, got {road_class!r}')
        check_positive('length_m', length_m)
        check_positive('wavenumber_min', wavenumber_min)
        check_positive('wavenumber_max', wavenumber_max)
        if not wavenumber_min < wavenumber_max:
            raise ParameterError('wavenumber_min must be below wavenumber_max')
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ParameterError(f'seed must be an integer, got {seed!r}')
        self.road_class = road_class
        self.seed = seed
        n_points = int(np.ceil(length_m / SPACING_M))
        n_points += n_points % 2
        self.length_m = n_points * SPACING_M
        self._drawn = (road_class, n_points, seed, float(wavenumber_min), float(wavenumber_max))

    @property
    def tracks(self):
        """The two tracks' heights every SPACING_M [m], (2, n): drawn on first use, so that
        building a road to check its parameters costs nothing."""
        return _tracks(*self._drawn)

    def track(self, distance_m):
        s = np.asarray(distance_m, dtype=float)
        heights = np.empty(s.shape + (2,))
        _interpolate(self.tracks, s.reshape(-1), self.length_m, heights.reshape(-1, 2))
        return heights

    @classmethod
    def from_params(cls, axle_positions_m, **params):
        return cls(axle_positions_m, **params)


# A study drives each road at several speeds, in cases side by side (sus.study.run.chunks):
# the last few roads drawn are kept, each 16 bytes a point (0.8 MB for 500 m, 16 MB for the
# longest), not each road's own, which a batch of 64 roads of 10 km would make 1 GB.
@lru_cache(maxsize=4)
def _tracks(road_class, n_points, seed, wavenumber_min, wavenumber_max):
    length_m = n_points * SPACING_M
    wavenumber = np.fft.rfftfreq(n_points, d=SPACING_M)
    in_band = (wavenumber >= wavenumber_min) & (wavenumber <= wavenumber_max)
    psd = np.zeros_like(wavenumber)
    psd[in_band] = CLASS_PSD_M3[road_class] * (
        wavenumber[in_band] / REFERENCE_WAVENUMBER) ** -WAVINESS
    amplitude = np.sqrt(2.0 * psd / length_m)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, (2, wavenumber.size))
    # irfft of (N/2) a e^{i phi} gives sum_k a_k cos(2 pi n_k s + phi_k).
    spectrum = 0.5 * n_points * amplitude * np.exp(1j * phase)
    tracks = np.fft.irfft(spectrum, n=n_points, axis=1)
    tracks.flags.writeable = False
    return tracks


@njit(cache=True, error_model='numpy')
def _interpolate(tracks, distance, length_m, out):
    """Heights of both tracks at each ``distance`` [m] into ``out`` (n, 2): linear between
    the points, the road repeating after ``length_m``, flat before its start."""
    n_points = tracks.shape[1]
    for i in range(distance.shape[0]):
        s = distance[i]
        if not s >= 0.0:
            out[i, 0] = out[i, 1] = 0.0
            continue
        position = (s % length_m) / SPACING_M
        index = int(np.floor(position))
        fraction = position - index
        # A distance a rounding below a whole length gives the point past the last: the
        # start again.
        index %= n_points
        following = (index + 1) % n_points
        for side in range(2):
            out[i, side] = (tracks[side, index] * (1.0 - fraction)
                            + tracks[side, following] * fraction)
