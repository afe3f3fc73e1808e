"""A road read from a CSV file: measured tracks by distance, or heights per wheel by time."""

import csv
from dataclasses import dataclass

import numpy as np

from sus_plant.corners import CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import parameter
from sus_road.road import Road, TrackRoad, speed_parameter


@dataclass(frozen=True, kw_only=True)
class CsvRoadParameters:
    """A file's road: nothing to default."""

    path: str = parameter(None, None, 'CSV file of the road (sus_road.csv_road)',
                          changeable=True, unset=True)
    speed_m_per_s: float = speed_parameter(unset=True)   # a distance-based file's only


class CsvRoad(Road):
    """A road from a CSV file with a header row, in one of two layouts.

    - ``distance_m,left_m,right_m``: two tracks, driven over at ``speed_m_per_s`` (needed),
      each axle meeting them in turn;
    - ``time_s,axle1_left,...,axle4_right``: the height under each wheel [m] at each time.

    Between rows heights are interpolated linearly; outside the file they hold the first or
    last value.
    """

    def __init__(self, path, axle_positions_m, speed_m_per_s=None):
        self.path = str(path)
        header, rows = _read(self.path)
        if header == ['distance_m', 'left_m', 'right_m']:
            if speed_m_per_s is None:
                raise ParameterError(f'{self.path}: a distance-based road needs speed_m_per_s')
            self._road = _Tracks(axle_positions_m, speed_m_per_s, rows)
        elif header == ['time_s', *CORNERS]:
            self._road = _Wheels(rows)
        else:
            raise ParameterError(
                f'{self.path}: header must be "distance_m,left_m,right_m" or '
                f'"time_s,{",".join(CORNERS)}", got {",".join(header)!r}')
        if np.any(np.diff(rows[:, 0]) <= 0.0):
            raise ParameterError(f'{self.path}: the first column must increase strictly')

    def heights(self, time_s):
        return self._road.heights(time_s)

    @classmethod
    def from_params(cls, axle_positions_m, path, speed_m_per_s=None):
        return cls(path, axle_positions_m, speed_m_per_s)


class _Tracks(TrackRoad):
    def __init__(self, axle_positions_m, speed_m_per_s, rows):
        super().__init__(axle_positions_m, speed_m_per_s)
        self._rows = rows

    def track(self, distance_m):
        return np.column_stack([np.interp(distance_m, self._rows[:, 0], self._rows[:, side])
                                for side in (1, 2)])


class _Wheels(Road):
    def __init__(self, rows):
        self._rows = rows

    def heights(self, time_s):
        t = np.asarray(time_s, dtype=float)
        heights = np.stack([np.interp(t, self._rows[:, 0], self._rows[:, 1 + i])
                            for i in range(len(CORNERS))], axis=-1)
        return heights


def _read(path):
    try:
        with open(path, newline='') as file:
            reader = csv.reader(file)
            header = [name.strip() for name in next(reader, [])]
            rows = []
            for line_number, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    values = [float(value) for value in row]
                except ValueError as error:
                    raise ParameterError(f'{path}:{line_number}: {error}') from error
                if len(values) != len(header):
                    raise ParameterError(
                        f'{path}:{line_number}: expected {len(header)} values, got {len(values)}')
                rows.append(values)
    except OSError as error:
        raise ParameterError(f'cannot read road file {path}: {error.strerror}') from error
    if not rows:
        raise ParameterError(f'{path}: no data rows')
    array = np.array(rows)
    if not np.all(np.isfinite(array)):
        raise ParameterError(f'{path}: values must be finite')
    return header, array
