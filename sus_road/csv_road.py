"""A road read from a CSV file: measured tracks by distance, or heights per wheel by time."""

import csv
import os
import re
import stat
from array import array
from dataclasses import dataclass

import numpy as np

from sus_plant.corners import CORNERS
from sus_plant.params import ParameterError
from sus_plant.schema import parameter
from sus_road.road import HEIGHT_RANGE, Road, TrackRoad, speed_parameter

#: Largest CSV road read [bytes]: a 10 km track at 1 cm (about 28 MB) or ten minutes of
#: heights per wheel at 1 kHz (about 45 MB) fit; one of 64 MB takes about 4 s and 100 MB to
#: read.
MAX_FILE_BYTES = 64_000_000
TRACKS = ('distance_m', 'left_m', 'right_m')
WHEELS = ('time_s', *CORNERS)
#: A plain decimal number (float() also takes '1_0', 'nan', 'inf' and non-ASCII digits).
NUMBER = re.compile(r'\s*[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?\s*')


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
    - ``time_s,axle1_left,...,axle4_right``: the height under each wheel [m] at each time
      (``speed_m_per_s`` refused: it would have no effect).

    The first column increases strictly, the heights are within HEIGHT_RANGE; a file of up to
    MAX_FILE_BYTES is read (UTF-8, a byte order mark allowed). Between rows heights are
    interpolated linearly; outside the file they hold the first or last value.
    """

    def __init__(self, path, axle_positions_m, speed_m_per_s=None):
        if not isinstance(path, (str, os.PathLike)):
            raise ParameterError(f'path must be a file name, got {path!r}')
        self.path = str(path)
        header, rows = _read(self.path)
        if header == TRACKS:
            if speed_m_per_s is None:
                raise ParameterError(f'{self.path}: a distance-based road needs speed_m_per_s')
            self._road = _Tracks(axle_positions_m, speed_m_per_s, rows)
        else:
            if speed_m_per_s is not None:
                raise ParameterError(f'{self.path}: speed_m_per_s: has no effect on heights by '
                                     f'time ({WHEELS[0]},...): leave it unset')
            self._road = _Wheels(rows)

    def heights(self, time_s):
        return self._road.heights(time_s)

    @classmethod
    def from_params(cls, axle_positions_m, path=None, speed_m_per_s=None):
        if path is None:
            raise ParameterError(f'path: required (a CSV file of {",".join(TRACKS)} or '
                                 f'{WHEELS[0]},{CORNERS[0]},...,{CORNERS[-1]})')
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
    """(header, rows as an (n, columns) array) of the CSV road file ``path``, checked."""
    with _open(path) as file:
        reader = csv.reader(_lines(file, path))
        try:
            header = [name.strip() for name in next(reader, [])]
            if header not in (list(TRACKS), list(WHEELS)):
                raise ParameterError(
                    f'{path}: header must be "{",".join(TRACKS)}" or "{",".join(WHEELS)}", '
                    f'got {",".join(header)!r}')
            values, line_numbers = array('d'), array('q')
            for row in reader:
                if row:
                    values.extend(_numbers(row, header, f'{path}:{reader.line_num}'))
                    line_numbers.append(reader.line_num)
        except csv.Error as error:
            raise ParameterError(f'{path}:{reader.line_num}: not CSV: {error}') from None
    if not line_numbers:
        raise ParameterError(f'{path}: no data rows')
    rows = np.frombuffer(values).reshape(-1, len(header))
    _check(rows, header, lambda row: f'{path}:{line_numbers[row]}')
    return tuple(header), rows


def _open(path):
    """The regular file ``path`` (links followed), opened for reading in binary."""
    try:
        # Not blocking: opening a FIFO would wait for a writer (on a file it does nothing).
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as error:
        raise ParameterError(f'cannot read road file {path}: {error.strerror}') from None
    problem = _refusal(os.fstat(descriptor))
    if problem:
        os.close(descriptor)
        raise ParameterError(f'{path}: {problem}')
    return open(descriptor, 'rb')


_NOT_REGULAR = ((stat.S_ISDIR, 'directory'), (stat.S_ISFIFO, 'FIFO'),
                (stat.S_ISCHR, 'character device'), (stat.S_ISBLK, 'block device'),
                (stat.S_ISSOCK, 'socket'))


def _refusal(status):
    """Why the file of ``status`` (os.stat_result) is not read as a road, None if it is."""
    if not stat.S_ISREG(status.st_mode):
        kind = next((kind for test, kind in _NOT_REGULAR if test(status.st_mode)), 'special')
        return f'not a regular file (a {kind})'
    if status.st_size > MAX_FILE_BYTES:
        return f'{status.st_size} bytes, over the {MAX_FILE_BYTES} bytes a CSV road may have'
    return None


def _lines(file, path):
    """The lines of ``file``, decoded; refused past MAX_FILE_BYTES (the file may grow)."""
    left, number = MAX_FILE_BYTES, 0
    while line := file.readline(left + 1):
        left, number = left - len(line), number + 1
        if left < 0:
            raise ParameterError(f'{path}: over the {MAX_FILE_BYTES} bytes a CSV road may have')
        try:
            # utf-8-sig: the byte order mark that spreadsheets write first.
            yield line.decode('utf-8-sig' if number == 1 else 'utf-8')
        except UnicodeDecodeError as error:
            raise ParameterError(f'{path}:{number}: not a text file (byte {error.start + 1} '
                                 f'of the line is not UTF-8)') from None


def _numbers(row, header, where):
    """The floats of a data row, each a plain decimal number."""
    if len(row) != len(header):
        raise ParameterError(f'{where}: expected {len(header)} values, got {len(row)}')
    if not all(map(NUMBER.fullmatch, row)):
        column, text = next((column, text) for column, text in zip(header, row, strict=True)
                            if not NUMBER.fullmatch(text))
        raise ParameterError(f'{where}: {column}: not a decimal number: {text!r}')
    return map(float, row)


def _check(rows, header, where):
    """Refuse a value out of the road's ranges, naming its line (``where(row index)``) and
    column: the first column finite and increasing strictly, the heights in HEIGHT_RANGE."""
    first = rows[:, 0]
    bad = np.flatnonzero(~np.isfinite(first))
    if bad.size:
        raise ParameterError(f'{where(bad[0])}: {header[0]}: must be finite, got {first[bad[0]]}')
    bad = np.flatnonzero(np.diff(first) <= 0.0) + 1
    if bad.size:
        raise ParameterError(f'{where(bad[0])}: {header[0]}: must increase strictly, '
                             f'{first[bad[0]]:g} after {first[bad[0] - 1]:g}')
    low, high = HEIGHT_RANGE
    heights = rows[:, 1:]
    outside = np.argwhere(~((heights >= low) & (heights <= high)))
    if outside.size:
        row, column = outside[0]
        raise ParameterError(f'{where(row)}: {header[1 + column]}: {heights[row, column]:g} m '
                             f"is outside the road heights' range [{low:g}, {high:g}] m")
