"""Offline bags: a Run written with write_run_bag reads back to the same metrics, no ROS."""

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from sus.bag import schema
from sus.bag.analyze import read_recording, run_model, segments
from sus.bag.describe import describe
from sus.bag.offline import write_run_bag
from sus.bag.reader import Bag
from sus.bag.topics import ALL_TOPICS
from sus.bag.writer import BagWriter
from sus.cli.main import main
from sus.metrics import ride_metrics
from sus.simulation import simulate


@pytest.fixture(scope='module')
def run(model_and_options):
    from sus.config import load_law, load_road

    model, options = model_and_options
    road = load_road('pitch_mode', model.vehicle.axle_positions_m)
    return simulate(model, load_law('continuous_skyhook', model.damper), road, 1.5, **options)


@pytest.fixture(scope='module')
def bag(run, tmp_path_factory):
    path = tmp_path_factory.mktemp('offline') / 'pitch_continuous_skyhook'
    custom = describe('offline', 'pitch_mode', controllers=['continuous_skyhook'],
                      scenario='pitch', law='continuous_skyhook')
    write_run_bag(run, path, custom)
    return path


def test_analysis_reproduces_the_metrics_of_the_run(run, bag):
    recording = read_recording(Bag(bag), run_model(Bag(bag)))
    assert list(recording.segments) == ['continuous_skyhook']
    assert recording.dropped_samples == 0
    # The state is rebuilt from the corners (a least-squares solve): equal to rounding.
    expected = ride_metrics(run)
    for name, value in ride_metrics(recording.segments['continuous_skyhook']).items():
        assert value == pytest.approx(expected[name], rel=1e-9, abs=1e-15), name
    np.testing.assert_array_equal(recording.run.current_A, run.current_A)
    np.testing.assert_allclose(recording.run.road_m, run.road_m, rtol=1e-9, atol=1e-15)
    for name, value in run.outputs.items():
        np.testing.assert_allclose(recording.run[name], value, rtol=1e-9, atol=1e-12)


def test_bag_is_self_describing(bag):
    custom = Bag(bag).custom
    assert custom['sus_version'] == '0.1.0'
    assert custom['road']['profile'] == 'pitch_mode'
    assert custom['controllers']['continuous_skyhook']['skyhook_gain_N_s_per_m'] == 44000.0
    assert custom['vehicle']['vehicle.sprung_mass_kg'] == 22000.0


def test_rosbags_reads_every_message(run, bag):
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert {c.topic for c in reader.connections} == set(ALL_TOPICS)
        assert {c.digest for c in reader.connections} == {
            schema.type_hash('sensor_msgs/msg/JointState')}
        assert reader.message_count == len(ALL_TOPICS) * len(run.time_s)
        connection, _, data = next(reader.messages())
        message = reader.deserialize(data, connection.msgtype)
    assert message.header.stamp.sec == 0 and message.header.stamp.nanosec == 0


def test_a_parameter_the_bag_predates_comes_from_config(run, tmp_path):
    custom = describe('offline', 'pitch_mode', controllers=['passive'], law='passive')
    del custom['vehicle']['vehicle.suspension_travel_limit_m']
    custom['vehicle']['vehicle.sprung_mass_kg'] = 21000.0
    write_run_bag(run, tmp_path / 'old', custom)
    vehicle = run_model(Bag(tmp_path / 'old')).vehicle
    assert vehicle.suspension_travel_limit_m == 0.2   # config/vehicle.yaml
    assert vehicle.sprung_mass_kg == 21000.0          # the bag's


def test_segments_follow_the_law_name(run, tmp_path):
    half = len(run.time_s) // 2
    path = tmp_path / 'swap'
    write_run_bag(run, path, law='passive')
    recording = read_recording(Bag(path), run_model(Bag(path)))
    laws = recording.laws.copy()
    laws[half:] = 'hybrid'  # as if the controller had been swapped half way
    parts = segments(recording.run, laws)
    assert list(parts) == ['passive', 'hybrid']
    assert len(parts['passive'].time_s) == half


def test_split_by_duration_keeps_every_message(tmp_path):
    store = get_typestore(Stores.ROS2_JAZZY)
    header, time = store.types['std_msgs/msg/Header'], store.types['builtin_interfaces/msg/Time']
    with BagWriter(tmp_path / 'split', max_duration_s=1.0) as writer:
        topic = writer.add_topic('/h', 'std_msgs/msg/Header')
        for i in range(3500):
            writer.write(topic, i * 1_000_000, store.serialize_cdr(
                header(time(0, i), str(i)), 'std_msgs/msg/Header'))
    bag = Bag(tmp_path / 'split')
    assert [f.name for f in bag.files] == [f'split_{i}.mcap' for i in range(4)]
    assert bag.information['message_count'] == 3500
    assert [m.frame_id for _, m in bag.decoded()] == [str(i) for i in range(3500)]


def test_analyze_verb_writes_report_and_plots(bag, tmp_path, capsys):
    assert main(['analyze', str(bag), '--out', str(tmp_path)]) == 0
    name = bag.name
    for suffix in ('.md', '_time.png', '_psd.png', '_wk.png'):
        assert (tmp_path / f'{name}{suffix}').is_file()
    report = (tmp_path / f'{name}.md').read_text()
    for key in ('cg_acceleration_rms_m_per_s2', 'absorbed_power_W', 'tyre_lift_fraction',
                'travel_limit_fraction'):
        assert f'| {key} |' in report, key
    assert 'pitch' in capsys.readouterr().out
    assert_a_page_with_its_images(tmp_path / f'{name}.html', 2)   # messages, metrics


def assert_a_page_with_its_images(page, tables):
    """``page`` is HTML that parses, with ``tables`` tables and every image it shows beside
    it."""
    from html.parser import HTMLParser

    class Page(HTMLParser):
        def __init__(self):
            super().__init__()
            self.tags, self.images = [], []

        def handle_starttag(self, tag, attrs):
            self.tags.append(tag)
            if tag == 'img':
                self.images.append(dict(attrs)['src'])

    parsed = Page()
    parsed.feed(page.read_text())
    parsed.close()
    assert parsed.tags.count('table') == tables and 'h1' in parsed.tags
    assert parsed.images and all((page.parent / src).is_file() for src in parsed.images)


def test_analyze_of_a_missing_bag_is_one_line(tmp_path, capsys):
    assert main(['analyze', str(tmp_path / 'nope')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'nope' in err


@pytest.fixture(scope='module')
def gappy_bag(run, tmp_path_factory):
    """The bag of ``run`` with 20 states lost after 0.5 s, as a recorder short of CPU loses
    them."""
    from sus.simulation import Run

    keep = np.r_[0:500, 520:run.time_s.size]
    gappy = Run(run.time_s[keep], run.road_m[keep], {k: v[keep] for k, v in run.outputs.items()},
                run.current_A[keep], run.force_N[keep])
    path = tmp_path_factory.mktemp('gappy') / 'lost_states'
    write_run_bag(gappy, path, describe('offline', 'pitch_mode', law='continuous_skyhook'))
    return path


def test_analyze_of_a_bag_that_lost_states_is_one_line_naming_it(run, gappy_bag, capsys):
    assert main(['analyze', str(gappy_bag)]) == 2
    err = capsys.readouterr().err
    assert err == (f'sus analyze: error: {gappy_bag}: the bag has a gap of 20 steps after '
                   f'0.499 s; --allow-damaged analyses the longest stretch without one, '
                   f'0.520 s to {run.time_s[-1]:.3f} s\n')


def test_the_longest_stretch_of_a_bag_that_lost_states_has_the_metrics_of_the_run_over_it(
        run, gappy_bag, capsys):
    import json

    from sus.bag.analyze import _slice

    assert main(['analyze', str(gappy_bag), '--allow-damaged', '--json']) == 0
    captured = capsys.readouterr()
    assert captured.err == (
        f'sus analyze: warning: {gappy_bag}: the bag has a gap of 20 steps after 0.499 s: '
        f'analysed the longest stretch without one, 0.520 s to {run.time_s[-1]:.3f} s; left '
        f'out 0.000 s to 0.499 s\n')
    metrics = json.loads(captured.out)[str(gappy_bag)]['continuous_skyhook']
    model = run_model(Bag(gappy_bag))
    kept = _slice(run, 520, len(run.time_s))
    expected = ride_metrics(kept, travel_limit_m=model.vehicle.suspension_travel_limit_m,
                            coil_resistance_ohm=model.damper.coil_resistance_ohm)
    assert set(metrics) == {*expected, 'covered_s'}
    for name, value in expected.items():
        assert metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-15), name
    assert metrics['covered_s'] == pytest.approx(len(kept.time_s) * 1e-3)


def test_the_longest_stretch_leaves_out_what_is_before_and_after_it(run, tmp_path):
    from sus.bag.analyze import describe_gaps, gaps, longest_stretch
    from sus.simulation import Run

    keep = np.r_[0:300, 301:1000, 1100:1300]   # 1 step lost at 0.299 s, 100 at 0.999 s
    part = Run(run.time_s[keep], run.road_m[keep], {k: v[keep] for k, v in run.outputs.items()},
               run.current_A[keep], run.force_N[keep])
    write_run_bag(part, tmp_path / 'two', law='passive')
    recording = read_recording(Bag(tmp_path / 'two'), run_model(Bag(tmp_path / 'two')))
    found = gaps(recording.run.time_s)
    assert [(g.after_s, g.lost) for g in found] == [(pytest.approx(0.299), 1),
                                                    (pytest.approx(0.999), 100)]
    assert describe_gaps(found) == 'a gap of 1 step after 0.299 s and 1 more'
    kept = longest_stretch(recording)
    assert kept.run.time_s[[0, -1]].tolist() == pytest.approx([0.301, 0.999])
    assert np.ravel(kept.left_out).tolist() == pytest.approx([0.0, 0.299, 1.1, 1.299])
    assert list(kept.segments) == ['passive'] and len(kept.segments['passive'].time_s) == 699
    assert longest_stretch(kept) is kept and gaps(kept.run.time_s) == []


def test_the_bench_fails_a_scenario_whose_recording_lost_states(gappy_bag):
    from sus.bench.run import Outcome, _read_bag

    outcome = Outcome('pitch', gappy_bag, 'realtime', 1.5)
    _read_bag(outcome, 1.5)
    assert outcome.recording is None
    assert [p for p in outcome.problems if p.startswith('the recording lost plant states: ')]
