import io
import os
import re

import numpy as np
import pytest
from scipy import signal

from sus.config import ConfigError, default_files, load_params, load_road, section
from sus_plant import CORNERS, ParameterError
from sus_road import CsvRoad, Iso8608Road, make_road
from sus_road import csv_road as csv_road_module
from sus_road.change import RoadChange, settled
from sus_road.iso8608 import CLASS_PSD_M3

AXLES = (2.388, 0.788, -1.312, -2.812)
ROADS = load_params(default_files('roads'))


def defaults(name):
    """The parameters of road profile ``name`` in config/roads.yaml."""
    return {key: value for key, (value, _) in section(ROADS, name).items()}


def profile(name, **values):
    """Road profile ``name`` of config/roads.yaml but for ``values``."""
    return make_road(name, AXLES, **{**defaults(name), **values})


def iso8608(**values):
    return Iso8608Road(AXLES, **{**defaults('iso8608'), **values})


def test_pitch_mode_phases():
    road = profile('pitch_mode')
    t = np.arange(0, 1, 0.001)
    h = road.heights(t)
    assert h.shape == (1000, 8)
    np.testing.assert_allclose(h[:, 0], 0.05 * np.sin(2 * np.pi * 3 * t))
    np.testing.assert_allclose(h[:, 6], 0.05 * np.cos(2 * np.pi * 3 * t), atol=1e-12)  # rear +90
    np.testing.assert_allclose(h[:, 0], h[:, 1])    # left = right
    np.testing.assert_allclose(h[:, 2], h[:, 0])    # axle 2 with axle 1
    np.testing.assert_allclose(h[:, 4], h[:, 6])    # axle 3 with axle 4


def test_roll_mode_phases():
    h = profile('roll_mode').heights(np.array([0.0, 1 / 12]))
    np.testing.assert_allclose(h[0, 0::2], 0.0, atol=1e-15)
    np.testing.assert_allclose(h[0, 1::2], 0.05)
    np.testing.assert_allclose(h[1, 0::2], 0.05)  # quarter period later


def test_a_road_changed_while_driven_over_never_steps():
    # A sine's amplitude set from 0.5 to -0.5 m at run time moved the road 0.95 m in one
    # sample.
    old, new = profile('pitch_mode', amplitude_m=0.5), profile('pitch_mode', amplitude_m=-0.5)
    road = RoadChange(old, new, start_s=3.65, duration_s=1.0)
    t = np.arange(0, 6, 0.001)
    h = road.heights(t)
    assert np.abs(np.diff(h, axis=0)).max() < 0.02   # the sines' own most: 0.0094 m a step
    before, after = t < 3.65, t >= 4.65
    np.testing.assert_array_equal(h[before], old.heights(t[before]))
    np.testing.assert_array_equal(h[after], new.heights(t[after]))
    assert road.settled_s == 4.65 and road.heights(5.0).shape == (8,)


def test_changes_made_faster_than_they_settle_keep_only_those_still_blending():
    # Each nested the one before: a road set every 10 ms evaluated every set made so far.
    road = profile('pitch_mode')
    for k in range(1, 301):
        start_s = k * 0.01
        road = RoadChange(settled(road, start_s), profile('pitch_mode', amplitude_m=k / 1000),
                          start_s, duration_s=1.0)
    depth = 0
    while isinstance(road, RoadChange):
        road, depth = road.old, depth + 1
    assert depth == 100   # the sets of the last second, still blending in
    assert settled(road, 10.0) is road


def test_scalar_time_gives_one_row():
    assert profile('step').heights(0.0).shape == (8,)


def test_step_reaches_axles_2_5_s_apart():
    road = make_road('step', AXLES, height_m=0.1, start_s=0.0, axle_delay_s=2.5)
    for axle, arrival in enumerate([0.0, 2.5, 5.0, 7.5]):
        before, after = road.heights(arrival - 1e-9), road.heights(arrival)
        assert np.all(before[2 * axle:2 * axle + 2] == 0.0)
        assert np.all(after[2 * axle:2 * axle + 2] == 0.1)
        assert np.all(after[2 * axle + 2:] == 0.0)


def test_bump_delays_each_axle_by_its_distance():
    road = make_road('bump', AXLES, height_m=0.1, length_m=1.0, speed_m_per_s=5.0, start_m=1.0)
    peak_front = (1.0 + 0.5) / 5.0
    h = road.heights(peak_front)
    assert h[0] == pytest.approx(0.1) and h[1] == pytest.approx(0.1)
    delay = (AXLES[0] - AXLES[3]) / 5.0
    assert road.heights(peak_front + delay)[6] == pytest.approx(0.1)


def test_iso8608_is_seeded_and_delayed_per_axle():
    a = iso8608(road_class='C', speed_m_per_s=10.0, seed=3)
    b = iso8608(road_class='C', speed_m_per_s=10.0, seed=3)
    c = iso8608(road_class='C', speed_m_per_s=10.0, seed=4)
    t = np.arange(0, 20, 0.001)
    np.testing.assert_array_equal(a.heights(t), b.heights(t))
    assert not np.allclose(a.heights(t), c.heights(t))
    delay_steps = int(round((AXLES[0] - AXLES[3]) / 10.0 / 0.001))
    ha = a.heights(t)
    np.testing.assert_allclose(ha[delay_steps:, 6], ha[:-delay_steps, 0], atol=1e-12)
    assert not np.allclose(ha[:, 0], ha[:, 1])  # independent tracks


def test_iso8608_is_flat_just_before_its_start():
    # A distance a rounding below zero (an axle reaching the start, at 25 m/s) wraps to the
    # track's length, which once indexed past its end.
    road = iso8608(road_class='C', speed_m_per_s=10.0, seed=3)
    assert np.mod(-1e-17, road.length_m) == road.length_m   # the case
    np.testing.assert_array_equal(road.track(np.array([-1e-17, -1.0])), np.zeros((2, 2)))
    np.testing.assert_array_equal(road.track(road.length_m), road.track(0.0))


def reference_track(road, distance_m):
    """The track as numpy draws and interpolates it, step by step."""
    n_points = int(round(road.length_m / 0.01))
    wavenumber = np.fft.rfftfreq(n_points, d=0.01)
    in_band = (wavenumber >= 0.011) & (wavenumber <= 2.83)
    psd = np.zeros_like(wavenumber)
    psd[in_band] = CLASS_PSD_M3[road.road_class] * (wavenumber[in_band] / 0.1) ** -2.0
    phase = np.random.default_rng(road.seed).uniform(0.0, 2.0 * np.pi, (2, wavenumber.size))
    spectrum = 0.5 * n_points * np.sqrt(2.0 * psd / road.length_m) * np.exp(1j * phase)
    tracks = np.fft.irfft(spectrum, n=n_points, axis=1)
    position = np.mod(distance_m, road.length_m) / 0.01
    with np.errstate(invalid='ignore'):   # NaN, flat in the end
        index = np.floor(position).astype(int)
    fraction = position - index
    index %= n_points
    heights = tracks[:, index] * (1.0 - fraction) + tracks[:, (index + 1) % n_points] * fraction
    return np.where(distance_m >= 0.0, heights, 0.0).T


@pytest.mark.parametrize('road_class, seed', [('B', 1), ('E', 7), ('H', 12)])
def test_iso8608_heights_are_numpys_to_the_bit(road_class, seed):
    road = iso8608(road_class=road_class, seed=seed, length_m=123.456)
    distance = np.concatenate([np.random.default_rng(seed).uniform(-5.0, 400.0, 5000),
                               [0.0, -1e-17, road.length_m, 0.01 * 7, 1e6, np.nan]])
    assert road.track(distance).tobytes() == reference_track(road, distance).tobytes()


def test_iso8608_draws_its_tracks_on_first_use():
    from sus_road.iso8608 import _tracks
    road = iso8608(road_class='D', seed=99991, length_m=10000.0)
    before = _tracks.cache_info().currsize, _tracks.cache_info().misses
    iso8608(road_class='D', seed=99992, length_m=10000.0)
    assert (_tracks.cache_info().currsize, _tracks.cache_info().misses) == before
    road.heights(np.array([0.0, 1.0]))
    assert _tracks.cache_info().misses == before[1] + 1


@pytest.mark.parametrize('road_class', ['A', 'C', 'E'])
def test_iso8608_spectrum_matches_class(road_class):
    road = iso8608(road_class=road_class, length_m=2000.0, seed=1)
    spacing = 0.05
    s = np.arange(0, road.length_m, spacing)
    track = road.track(s)[:, 0]
    n, psd = signal.welch(track, fs=1 / spacing, nperseg=8192)
    band = (n > 0.05) & (n < 2.0)
    expected = CLASS_PSD_M3[road_class] * (n[band] / 0.1) ** -2
    ratio = np.exp(np.mean(np.log(psd[band] / expected)))
    assert ratio == pytest.approx(1.0, rel=0.15)


def test_csv_by_distance(tmp_path):
    path = tmp_path / 'track.csv'
    path.write_text('distance_m,left_m,right_m\n0,0,0\n10,0.1,0.2\n')
    road = make_road('csv', AXLES, path=str(path), speed_m_per_s=2.0)
    h = road.heights(2.5)  # front axle at 5 m, rear axle before the start
    assert h[0] == pytest.approx(0.05) and h[1] == pytest.approx(0.1)
    trail = AXLES[0] - AXLES[3]
    assert h[7] == 0.0
    assert road.heights(4.0)[7] == pytest.approx(0.2 * (8.0 - trail) / 10.0)


def test_csv_by_time(tmp_path):
    path = tmp_path / 'wheels.csv'
    rows = ['time_s,' + ','.join(CORNERS), '0,' + ','.join(['0'] * 8),
            '1,' + ','.join(str(i / 100) for i in range(8))]
    path.write_text('\n'.join(rows) + '\n')
    h = CsvRoad(path, AXLES).heights(0.5)
    np.testing.assert_allclose(h, np.arange(8) / 200)


@pytest.mark.parametrize('text, message', [
    ('x,y\n1,2\n', 'header must be'),
    ('distance_m,left_m,right_m\n0,0,0\n1,0,oops\n', ":3: right_m: not a decimal number: 'oops'"),
    ('distance_m,left_m,right_m\n0,0,0\n0,0,0\n', 'must increase strictly'),
    ('distance_m,left_m,right_m\n', 'no data rows'),
])
def test_csv_errors_name_file_and_line(tmp_path, text, message):
    path = tmp_path / 'bad.csv'
    path.write_text(text)
    with pytest.raises(ParameterError, match=message):
        CsvRoad(path, AXLES, speed_m_per_s=1.0)


TRACKS = 'distance_m,left_m,right_m\n'
WHEELS = 'time_s,' + ','.join(CORNERS) + '\n'


def csv_road(tmp_path, text, **params):
    path = tmp_path / 'road.csv'
    path.write_text(text)
    return CsvRoad(path, AXLES, **params)


@pytest.mark.parametrize('text, message', [
    (TRACKS + '0,0,0\n10,100,0.05\n', ":3: left_m: 100 m is outside the road heights' range "
                                         r'\[-0.5, 0.5\] m'),
    (TRACKS + '0,0,0\n\n10,0,-0.51\n', ':4: right_m: -0.51 m is outside'),   # line, not row
    (WHEELS + '0' + ',0' * 5 + ',0.6,0,0\n', ':2: axle3_right: 0.6 m is outside'),
    (TRACKS + '0,0,0\n1e400,0,0\n', ':3: distance_m: must be finite, got inf'),
    (TRACKS + '0,0,0\n2,0,0\n1,0,0\n', ':4: distance_m: must increase strictly, 1 after 2'),
])
def test_csv_rows_out_of_range_name_line_and_column(tmp_path, text, message):
    with pytest.raises(ParameterError, match=f'road.csv{message}'):
        csv_road(tmp_path, text, speed_m_per_s=1.0)


def test_csv_heights_may_reach_the_built_in_roads_bound(tmp_path):
    road = csv_road(tmp_path, TRACKS + '0,-0.5,0.5\n1,0.5,-0.5\n', speed_m_per_s=1.0)
    assert road.heights(0.0)[:2].tolist() == [-0.5, 0.5]


def test_csv_out_of_range_is_a_config_error_naming_the_file(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text(TRACKS + '0,0,0\n10,100,0.05\n')
    with pytest.raises(ConfigError, match=re.escape(f': csv: {path}:3: left_m: 100 m is outside')):
        load_road('csv', AXLES, overrides={'path': str(path), 'speed_m_per_s': 2.0},
                  overrides_from='(--set)')


def test_csv_path_is_required():
    # What precedes "csv:" (where the section's values come from) is sus.config's.
    with pytest.raises(ConfigError, match=re.escape(
            ': csv: path: required (a CSV file of distance_m,left_m,right_m or '
            'time_s,axle1_left,...,axle4_right)') + '$'):
        load_road('csv', AXLES)
    with pytest.raises(ParameterError, match='path must be a file name, got 5'):
        make_road('csv', AXLES, path=5)


@pytest.mark.parametrize('kind', ['character device', 'FIFO', 'directory'])
def test_csv_refuses_what_is_not_a_regular_file(tmp_path, kind):
    # Each read or waited for until killed (/dev/zero through a link said "missing").
    path = tmp_path / 'road.csv'
    if kind == 'character device':
        path.symlink_to('/dev/zero')
    elif kind == 'FIFO':
        os.mkfifo(path)
    else:
        path.mkdir()
    with pytest.raises(ParameterError, match=re.escape(f'{path}: not a regular file (a {kind})')):
        CsvRoad(path, AXLES, speed_m_per_s=1.0)


def test_csv_size_is_bounded(tmp_path, monkeypatch):
    assert csv_road_module.MAX_FILE_BYTES == 64_000_000
    text = TRACKS + '0,0,0\n1,0.1,0.2\n'   # 42 bytes
    monkeypatch.setattr(csv_road_module, 'MAX_FILE_BYTES', 42)
    assert csv_road(tmp_path, text, speed_m_per_s=1.0).heights(1.0)[0] == pytest.approx(0.1)
    monkeypatch.setattr(csv_road_module, 'MAX_FILE_BYTES', 41)
    with pytest.raises(ParameterError, match='road.csv: 42 bytes, over the 41 bytes a CSV road '
                       'may have'):
        csv_road(tmp_path, text, speed_m_per_s=1.0)
    # A file that grows while it is read is cut at the bound too.
    with pytest.raises(ParameterError, match='grown.csv: over the 41 bytes'):
        list(csv_road_module._lines(io.BytesIO(text.encode()), 'grown.csv'))


def test_csv_not_utf8_names_file_and_line(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_bytes(b'distance_m,left_m,right_m\n0,0,0\n1,0\xff,0\n')
    with pytest.raises(ParameterError, match=re.escape(
            f'{path}:3: not a text file (byte 4 of the line is not UTF-8)')):
        CsvRoad(path, AXLES, speed_m_per_s=1.0)


def test_csv_accepts_a_byte_order_mark(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text(TRACKS + '0,0,0\n10,0.1,0.2\n', encoding='utf-8-sig')   # as Excel writes
    assert CsvRoad(path, AXLES, speed_m_per_s=2.0).heights(2.5)[0] == pytest.approx(0.05)


@pytest.mark.parametrize('text', ['1_0', 'nan', 'inf', '-Infinity', '0x1', '1e', '--1', '1.2.3',
                                  '\u0663', ''])
def test_csv_numbers_are_plain_decimals(tmp_path, text):
    with pytest.raises(ParameterError, match=re.escape(f':3: distance_m: not a decimal number: '
                                                       f'{text!r}')):
        csv_road(tmp_path, TRACKS + f'0,0,0\n{text},0,0\n', speed_m_per_s=1.0)


def test_csv_decimal_forms(tmp_path):
    road = csv_road(tmp_path, TRACKS + '-2.,0,0\n +.5 ,1E-1,-5e-2\n3,0,0\n', speed_m_per_s=1.0)
    np.testing.assert_array_equal(road._road._rows[1], [0.5, 0.1, -0.05])


def test_csv_by_time_refuses_a_speed(tmp_path):
    # It would have no effect: the file gives each wheel's height by time.
    text = WHEELS + '0' + ',0' * 8 + '\n'
    with pytest.raises(ParameterError, match='road.csv: speed_m_per_s: has no effect on heights '
                       r'by time \(time_s,...\): leave it unset'):
        csv_road(tmp_path, text, speed_m_per_s=10.0)
    assert csv_road(tmp_path, text).heights(1.0).tolist() == [0.0] * 8

def test_unknown_profile_and_bad_parameter():
    with pytest.raises(ParameterError, match='road profile must be one of'):
        make_road('cobbles', AXLES)
    with pytest.raises(ParameterError, match='speed_m_per_s must be a finite number > 0'):
        profile('iso8608', speed_m_per_s=-3.0)
    with pytest.raises(ParameterError, match='road_class must be one of A..H'):
        profile('iso8608', road_class='Z')
    with pytest.raises(ParameterError, match="bad parameters for road 'step'"):
        make_road('step', AXLES, hieght_m=0.1)
