"""Design studies (sus.study, ``sus sweep``): study files checked key by key, expanded into
cases, each case the run ``sus simulate`` makes, and a study's table the same however it
is run: at once or resumed, on one process, two, or a dask cluster."""

import csv
import errno
import hashlib
import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from sus.cli.sweep import Progress
from sus.config import ConfigError, default_files, load_law, load_model, load_road
from sus.metrics import vehicle_ride_metrics
from sus.simulation import simulate
from sus.study.report import design_axes, designs, metric_grid, pareto_front, plot_map
from sus.study.run import Parts, Stopped, chunks, run_case, run_study
from sus.study.spec import load_study

GAIN = 'continuous_skyhook.skyhook_gain_N_s_per_m'
MASS = 'vehicle.sprung_mass_kg'
SMALL = {
    'laws': ['passive', 'continuous_skyhook'],
    'roads': ['iso8608'],
    'duration_s': 1.0,
    'start_s': 0.2,
    'axes': {GAIN: [10000.0, 44000.0], 'iso8608.road_class': ['C', 'D'],
             MASS: {'normal': [22000.0, 1500.0]}},
    'draws': 2,
    'seed': 3,
}


def write(tmp_path, document, name='study.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(document))
    return path


def study_of(tmp_path, **changes):
    return load_study(str(write(tmp_path, {**SMALL, **changes})))


def test_an_axis_applies_only_to_its_law_and_road(tmp_path):
    study = study_of(tmp_path)
    passive = [case for case in study.cases if case.law == 'passive']
    skyhook = [case for case in study.cases if case.law == 'continuous_skyhook']
    # passive: 2 classes x 2 draws; the skyhook: 2 gains besides
    assert len(passive) == 4 and len(skyhook) == 8
    assert all(GAIN not in case.values for case in passive)
    assert [case.index for case in study.cases] == list(range(12))


def test_each_draw_is_the_same_vehicle_in_every_case(tmp_path):
    study = study_of(tmp_path)
    by_draw = {}
    for case in study.cases:
        by_draw.setdefault(case.draw, set()).add(case.values[MASS])
    assert sorted(by_draw) == [0, 1]
    assert all(len(masses) == 1 for masses in by_draw.values())
    assert by_draw[0] != by_draw[1]
    # Another axis leaves the draws of this one as they were; another seed changes them.
    more = study_of(tmp_path, axes={**SMALL['axes'],
                                    'vehicle.tyre_stiffness_N_per_m': {'uniform': [8e5, 1e6]}})
    assert {case.values[MASS] for case in more.cases} == by_draw[0] | by_draw[1]
    reseeded = study_of(tmp_path, seed=4)
    assert not {case.values[MASS] for case in reseeded.cases} & (by_draw[0] | by_draw[1])


def test_ranges_expand_as_written(tmp_path):
    study = study_of(tmp_path, axes={GAIN: {'linspace': [1e4, 3e4, 3]},
                                     'iso8608.speed_m_per_s': {'arange': [5.0, 20.0, 5.0]}},
                     draws=1)
    assert study.axes[GAIN] == [1e4, 2e4, 3e4]
    assert study.axes['iso8608.speed_m_per_s'] == [5.0, 10.0, 15.0, 20.0]


@pytest.mark.parametrize('changes, message', [
    ({'lwas': ['passive']}, 'lwas: unknown key of a grid study'),
    ({'laws': ['skyhook']}, "laws: unknown 'skyhook'; known:"),
    ({'laws': []}, 'laws: expected a list of names'),
    ({'roads': ['iso8608', 'iso8608']}, 'roads: a name is given twice'),
    ({'duration_s': 0}, 'duration_s: must be a number > 0'),
    ({'duration_s': float('inf')}, 'duration_s: must be a number > 0'),
    ({'start_s': 1.0}, 'start_s: 1 s leaves nothing of a 1 s run to score'),
    ({'kind': 'monte_carlo'}, 'kind: must be one of grid, ride_limited_speed'),
    ({'draws': 0}, 'draws: must be an integer >= 1'),
    ({'axes': {'vehicel.sprung_mass_kg': [1.0]}}, "axes: vehicel.sprung_mass_kg: unknown "
                                                  "section 'vehicel'"),
    ({'axes': {'vehicle.sprung_mas_kg': [1.0]}}, 'axes: vehicle.sprung_mas_kg: unknown '
                                                 'parameter of vehicle'),
    ({'axes': {MASS: [-1.0]}}, f'axes: {MASS}: must be in'),
    ({'axes': {MASS: ['heavy']}}, f'axes: {MASS}: must be a number'),
    ({'axes': {MASS: []}}, f'axes: {MASS}: no values'),
    ({'axes': {MASS: [2e4, 2e4]}}, f'axes: {MASS}: a value is given twice'),
    ({'axes': {'iso8608.road_class': ['Z']}}, 'axes: iso8608.road_class: must be one of'),
    ({'axes': {MASS: {'linspace': [1e4, 2e4]}}}, f'axes: {MASS}: linspace takes'),
    ({'axes': {MASS: {'arange': [2e4, 1e4, 1e3]}}}, f'axes: {MASS}: arange: the step'),
    ({'axes': {MASS: {'normal': [2e4, 0.0]}}}, f'axes: {MASS}: normal: the standard'),
    ({'axes': {MASS: {'gauss': [2e4, 1.0]}}}, f'axes: {MASS}: expected a list of values'),
    ({'axes': {MASS: {'normal': [2e4, 3e4]}}, 'draws': 5}, f'axes: {MASS}: draw 4 must be in'),
    ({'axes': {'iso8608.road_class': {'uniform': [0, 1]}}},
     'axes: iso8608.road_class: a random axis needs a real parameter'),
    ({'axes': {GAIN: [1e4]}}, 'draws: 2 draws of a study without a random axis'),
    ({'axes': {MASS: {'normal': [2e4, 1e3]}}, 'draws': None},
     'draws: missing: a study with random axes'),
    ({'histories': 'all'}, 'histories: expected a list of case numbers'),
    ({'histories': [12]}, 'histories: case 12: the study has cases 0-11'),
    ({'histories': [-1]}, 'histories: case -1: the study has cases 0-11'),
    ({'histories': [3, 1, 3]}, 'histories: case 3 is given twice'),
    ({'histories': [3], 'mode': 'lockstep'}, 'histories: a study of the node set (lockstep) '
                                             'keeps the bag of every run'),
])
def test_a_bad_study_is_refused_naming_file_and_key(tmp_path, changes, message):
    document = {**SMALL, **changes}
    document = {key: value for key, value in document.items() if value is not None}
    path = write(tmp_path, document)
    with pytest.raises(ConfigError) as error:
        load_study(str(path))
    assert str(error.value).startswith(f'{path}: {message}'), error.value


def test_a_study_too_large_to_hold_is_refused(tmp_path):
    path = write(tmp_path, {**SMALL, 'draws': 1000, 'axes': {
        GAIN: {'linspace': [1e4, 4e4, 1000]}, MASS: {'normal': [2.2e4, 1e3]}}})
    with pytest.raises(ConfigError, match=r'study.yaml: axes: 1001000 runs; a study holds at '
                                          r'most 1000000: split it'):
        load_study(str(path))


def test_more_workers_than_cores_are_refused(tmp_path):
    from sus.cli.main import main
    path = write(tmp_path, SMALL)
    assert main(['sweep', str(path), '--workers', str(os.cpu_count() + 1),
                 '--out', str(tmp_path / 'out')]) == 2
    assert not (tmp_path / 'out').exists()


def test_a_combination_the_core_refuses_stops_the_study_before_any_run(tmp_path):
    # Each value is in range; together the skyhook's bounds cross.
    study = study_of(tmp_path, axes={'continuous_skyhook.damping_min_N_s_per_m': [5e4]},
                     draws=1)
    out = tmp_path / 'out'
    # The files in the order of the section's keys: the defaults, then the study's case.
    with pytest.raises(ConfigError, match=r'controllers.yaml, \S+study.yaml \(case 1\): '
                                          r'continuous_skyhook: \S+damping_min_N_s_per_m '
                                          r'\(50000.0\) must not exceed'):
        run_study(study, out)
    assert not out.exists()


def test_a_road_the_core_refuses_stops_the_study_before_any_run(tmp_path):
    road = study_of(tmp_path, axes={'iso8608.wavenumber_min': [3.0]}, draws=1)
    # The files of the two keys it names, in the section's order.
    with pytest.raises(ConfigError, match=r'study.yaml \(case 0\), \S+roads.yaml: iso8608: '
                                          r'wavenumber_min must be below wavenumber_max'):
        run_study(road, tmp_path / 'out')
    assert not (tmp_path / 'out').exists()


#: The metrics a batch of runs gives to the bit (extremes of trajectories the same to the
#: bit, and counts); its sums (rms values, dose, means) are taken in another order.
EXTREMES = ('peak_body_displacement_m', 'peak_cg_acceleration_m_per_s2', 'peak_pitch_rad',
            'peak_roll_rad', 'ntf_min', 'ntf_max', 'ntf_range', 'suspension_travel_max_m',
            'tyre_lift_fraction', 'travel_limit_fraction')


def test_a_case_is_the_run_sus_simulate_makes(whole, tmp_path):
    study, out, _ = whole
    case = next(case for case in study.cases if case.law == 'continuous_skyhook'
                and case.values['iso8608.road_class'] == 'D' and case.draw == 1)
    row = run_study(study, out)[case.index]   # the sweep's row, of its chunk's batch
    # The same run through the config loaders, the mass given in a params file.
    vehicle = tmp_path / 'vehicle.yaml'
    vehicle.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'vehicle': {
        'sprung_mass_kg': case.values[MASS]}}}}))
    model, options = load_model(default_files('vehicle') + [vehicle])
    law = load_law('continuous_skyhook', model.damper,
                   paths=default_files('controllers') + [_law_file(tmp_path, case)])
    road = load_road('iso8608', model.vehicle.axle_positions_m, overrides={'road_class': 'D'})
    expected = vehicle_ride_metrics(simulate(model, law, road, 1.0, **options), model, 0.2)
    assert {key: row[key] for key in EXTREMES} == {key: expected[key] for key in EXTREMES}
    # docs/studies.md: 1e-12 (at most 1e-13 measured, over 244 runs of 0.5-10 s).
    assert {key: row[key] for key in expected} == pytest.approx(expected, rel=1e-12, abs=0.0)
    assert row['case'] == case.index and row['draw'] == 1 and row[GAIN] == case.values[GAIN]
    # A case run alone (a ride-limited speed's, one that diverged or does not batch) is
    # simulate's run to the bit.
    alone = run_case(study, case)
    assert {key: alone[key] for key in expected} == expected


def _law_file(tmp_path, case):
    path = tmp_path / 'controllers.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'continuous_skyhook': {
        'skyhook_gain_N_s_per_m': case.values[GAIN]}}}}))
    return path


class Case:
    def __init__(self, index, law, **values):
        self.index, self.law, self.road, self.values = index, law, 'iso8608', values


def test_chunks_hold_one_law_each():
    found = chunks([Case(i, law) for i, law in enumerate('aaaaaabbc')], size=4)
    assert [[case.law for case in chunk] for chunk in found] == \
        [['a'] * 4, ['a'] * 2, ['b'] * 2, ['c']]


def test_cases_that_differ_only_in_speed_are_side_by_side():
    speed, seed = 'iso8608.speed_m_per_s', 'iso8608.seed'
    cases = [Case(i, 'passive', **{speed: v, seed: s})
             for i, (v, s) in enumerate((v, s) for v in (5.0, 10.0) for s in (1, 2, 3))]
    found = chunks(cases, size=4)
    assert [[(case.values[seed], case.values[speed]) for case in chunk] for chunk in found] == \
        [[(1, 5.0), (1, 10.0), (2, 5.0), (2, 10.0)], [(3, 5.0), (3, 10.0)]]


@pytest.fixture(scope='module')
def whole(tmp_path_factory):
    """(study, out, results.csv text) of the small study run at once, in this process."""
    tmp_path = tmp_path_factory.mktemp('whole')
    study = study_of(tmp_path)
    out = tmp_path / 'out'
    rows = run_study(study, out)
    from sus.study.report import write_table
    write_table(study, rows, out)
    return study, out, (out / 'results.csv').read_text()


def table_of(study, out, **how):
    from sus.study.report import write_table
    rows = run_study(study, out, **how)
    write_table(study, rows, out)
    return (out / 'results.csv').read_text()


def test_a_history_asked_for_is_its_rows_run_kept_as_a_bag(whole, tmp_path):
    from sus.bag.analyze import read_recording, run_model
    from sus.bag.reader import Bag

    study, _, expected = whole
    number = next(case.index for case in study.cases if case.law == 'continuous_skyhook'
                  and case.draw == 1)
    study = replace(study, histories=(number,))
    out = tmp_path / 'out'
    name = f'case-{number:05d}'
    Parts(out, study).release()   # a killed sweep's folder
    cut_short = out / 'runs' / '.partial' / name   # by a killed sweep
    cut_short.mkdir(parents=True)
    (cut_short / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}')
    (out / 'runs' / name).mkdir()   # no bag
    assert table_of(study, out).splitlines()[0] == expected.splitlines()[0] + ',bag'
    assert sorted(path.name for path in (out / 'runs').iterdir()) == [name]
    assert sorted(path.name for path in (out / 'runs' / name).iterdir()) == [
        f'{name}_0.mcap', 'metadata.yaml']
    row = run_study(study, out)[number]   # from the parts on disk, the bag kept
    bag = Bag(row['bag'])
    assert Path(row['bag']) == (out / 'runs' / name).resolve()
    assert bag.custom['case'] == number and bag.custom['start_s'] == study.start_s
    assert bag.custom['vehicle'][MASS] == study.cases[number].values[MASS]
    assert bag.custom['controllers']['continuous_skyhook']['skyhook_gain_N_s_per_m'] == \
        study.cases[number].values[GAIN]
    model = run_model(bag)
    recording = read_recording(bag, model)
    assert set(recording.laws[:-1]) == {'continuous_skyhook'}   # each step's command
    metrics = vehicle_ride_metrics(recording.run, model, study.start_s)
    # The batch sums its metrics in another order than a history's (sus.batch).
    assert metrics == pytest.approx({key: row[key] for key in metrics}, rel=1e-12)
    # sus analyze scores the whole run, with the metrics of a row, and says it covers it.
    from sus.cli.analyze import analyse
    scored = analyse(row['bag'])[0]['continuous_skyhook']
    assert set(scored) == set(metrics) | {'covered_s'}
    assert scored['covered_s'] == pytest.approx(study.duration_s, abs=2e-3)

    # Asked for another, the study keeps both in its table.
    rows = run_study(replace(study, histories=(0,)), out)
    assert [row['case'] for row in rows if 'bag' in row] == [0, number]
    # Something else in the way is not taken for a bag, nor removed.
    (out / 'runs' / 'case-00001').write_text('notes')
    with pytest.raises(ConfigError, match=r'case-00001: in the way of the time history of '
                                          r'case 1 \(not a bag\)'):
        run_study(replace(study, histories=(1,)), out)
    assert (out / 'runs' / 'case-00001').read_text() == 'notes'


def test_a_stopped_study_goes_on_where_it_stopped(whole, tmp_path):
    study, _, expected = whole
    out = tmp_path / 'out'
    seen = []

    def stop_after_the_first_chunk(done, total):
        seen.append(done)
        if done > 0:
            raise KeyboardInterrupt

    with pytest.raises(Stopped) as stopped:
        run_study(study, out, progress=stop_after_the_first_chunk)
    kept = sorted(path.name for path in (out / 'parts').glob('chunk-*'))
    assert kept == ['chunk-00000.json'] and seen == [0, 4]
    assert (stopped.value.kept, stopped.value.total) == (4, len(study.cases))
    seen.clear()
    assert table_of(study, out, progress=lambda done, total: seen.append(done)) == expected
    assert seen[0] == 4 and seen[-1] == len(study.cases)


@pytest.mark.parametrize('where, stop, said', [
    ('sus.study.run.run_study', Stopped(4, 8),
     'sus sweep: stopped; 4 of 8 runs are kept in {out}: the same command goes on from them'),
    ('sus.study.run.check', KeyboardInterrupt(), 'sus sweep: stopped; nothing was run'),
    ('sus.study.report.write_report', KeyboardInterrupt(),
     'sus sweep: stopped; while writing the report; every run is kept in {out}: the same '
     'command writes it'),
])
def test_a_stopped_sweep_says_what_it_leaves(tmp_path, monkeypatch, capsys, where, stop, said):
    from sus.cli.main import main

    def stopped(*_, **__):
        raise stop
    monkeypatch.setattr(where, stopped)
    if where.endswith('write_report'):
        monkeypatch.setattr('sus.study.run.run_study', lambda *_, **__: [])
    out = tmp_path / 'out'
    assert main(['sweep', str(write(tmp_path, SMALL)), '--out', str(out), '--quiet']) == 130
    assert capsys.readouterr().err.splitlines()[-1] == said.format(out=out)


def test_a_table_stopped_half_way_leaves_the_one_before(whole, tmp_path, monkeypatch):
    import sus.study.report
    from sus.study.report import write_table

    study, _, expected = whole
    out = tmp_path / 'out'
    assert table_of(study, out) == expected
    written = []

    def text(value):
        written.append(value)
        if len(written) == 100:
            raise KeyboardInterrupt   # Ctrl-C, half way through the rows
        return repr(value) if isinstance(value, float) else str(value)
    monkeypatch.setattr(sus.study.report, '_text', text)
    with pytest.raises(KeyboardInterrupt):
        write_table(study, run_study(study, out), out)
    assert (out / 'results.csv').read_text() == expected


def test_two_workers_give_the_same_table(whole, tmp_path):
    study, _, expected = whole
    assert table_of(study, tmp_path / 'out', workers=2) == expected


def test_a_dask_cluster_gives_the_same_table(whole, tmp_path):
    distributed = pytest.importorskip('distributed')
    study, _, expected = whole
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert table_of(study, tmp_path / 'out', scheduler=cluster.scheduler_address) \
            == expected


def test_an_unreachable_scheduler_is_one_line(whole, tmp_path, monkeypatch):
    pytest.importorskip('distributed')
    monkeypatch.setattr('sus.study.run.SCHEDULER_TIMEOUT_S', 1.0)
    study, _, _ = whole
    with pytest.raises(ConfigError, match='--scheduler tcp://127.0.0.1:9: cannot reach it'):
        run_study(study, tmp_path / 'out', scheduler='tcp://127.0.0.1:9')


def test_a_folder_of_another_study_is_refused(whole, tmp_path):
    study, out, _ = whole
    other = study_of(tmp_path, seed=9)
    with pytest.raises(ConfigError, match=r'holds the results of another study \(its '
                                          r'study.json differs in cases\)'):
        Parts(out, other)


def test_a_folder_another_sweep_writes_is_refused(whole, tmp_path):
    study, _, _ = whole
    writing = Parts(tmp_path / 'out', study)   # as a sweep under way holds it
    with pytest.raises(ConfigError, match=rf'{tmp_path / "out"}: another sweep \(pid '
                                          rf'{os.getpid()}\) is writing it'):
        run_study(study, tmp_path / 'out')
    del writing
    run_study(study, tmp_path / 'out')   # once it has ended


def test_the_parquet_table_holds_the_csv_rows(whole):
    parquet = pytest.importorskip('pyarrow.parquet')
    study, out, text = whole
    table = parquet.read_table(out / 'results.parquet').to_pylist()
    lines = text.splitlines()
    assert len(table) == len(lines) - 1
    header = lines[0].split(',')
    for row, line in zip(table, lines[1:], strict=True):
        assert list(row) == header
        for value, cell in zip(row.values(), line.split(','), strict=True):
            assert ('' if value is None else (repr(value) if isinstance(value, float)
                                               else str(value))) == cell


def test_designs_are_judged_over_their_conditions(whole):
    study, out, _ = whole
    rows = json.loads(json.dumps(run_study(study, out)))   # from the parts: no run
    assert design_axes(study) == [GAIN]
    table = designs(study, rows)
    assert [(d['law'], d.get(GAIN), d['runs']) for d in table] == \
        [('passive', None, 4), ('continuous_skyhook', 1e4, 4), ('continuous_skyhook', 4.4e4, 4)]
    passive = [row['wk_rms_m_per_s2'] for row in rows if row['law'] == 'passive']
    assert table[0]['wk_rms_m_per_s2'] == pytest.approx(sum(passive) / 4, rel=1e-15)


def test_the_pareto_front_keeps_what_nothing_beats():
    rows = [{'a': 1.0, 'b': 5.0, 'c': 0.0}, {'a': 2.0, 'b': 2.0, 'c': 0.0},
            {'a': 3.0, 'b': 3.0, 'c': 0.0},               # beaten by the second
            {'a': 2.0, 'b': 2.0, 'c': 0.0},               # equal to the second: kept
            {'a': math.nan, 'b': 0.0, 'c': 0.0}]          # unknown: left out
    assert pareto_front(rows, ('a', 'b', 'c')) == [rows[0], rows[1], rows[3]]


def test_the_ride_limited_speed_is_the_fastest_that_meets_the_limit(tmp_path):
    study = load_study(str(write(tmp_path, {
        'kind': 'ride_limited_speed', 'laws': ['passive'], 'bump_heights_m': [0.3],
        'speeds_m_per_s': [1.0, 30.0], 'tolerance_m_per_s': 1.0,
        'peak_acceleration_limit_g': 0.5})))
    row = run_case(study, study.cases[0])
    assert row['search'] == 'found' and row['criterion'] == 'peak_cg_acceleration_g'
    speed = row['ride_limited_speed_m_per_s']
    assert 1.0 <= speed < 30.0 and row['criterion_value'] <= 0.5
    # One tolerance faster, the limit is broken.
    faster = load_study(str(write(tmp_path, {
        'kind': 'ride_limited_speed', 'laws': ['passive'], 'bump_heights_m': [0.3],
        'speeds_m_per_s': [speed + 1.0, 30.0], 'tolerance_m_per_s': 1.0,
        'peak_acceleration_limit_g': 0.5}, 'faster.yaml')))
    assert run_case(faster, faster.cases[0])['search'] == 'below the range'


def test_a_ride_limited_speed_study_goes_on_from_its_chunks(tmp_path, capsys):
    # A search of each end: at the top speed, one found, none (NaN) below the range.
    study = load_study(str(write(tmp_path, {
        'kind': 'ride_limited_speed', 'laws': ['passive'], 'bump_heights_m': [0.05, 0.1, 0.5],
        'speeds_m_per_s': [5.0, 30.0], 'tolerance_m_per_s': 10.0,
        'peak_acceleration_limit_g': 0.5})))
    out = tmp_path / 'out'
    rows = run_study(study, out)
    assert [row['search'] for row in rows] == ['at or above the range', 'found',
                                               'below the range']
    assert math.isnan(rows[2]['ride_limited_speed_m_per_s'])
    capsys.readouterr()
    assert json.dumps(run_study(study, out)) == json.dumps(rows)   # taken, not run again
    assert capsys.readouterr().err == ''


def test_a_ride_limited_speed_study_refuses_a_speed_axis(tmp_path):
    path = write(tmp_path, {'kind': 'ride_limited_speed', 'laws': ['passive'],
                            'road_classes': ['C'],
                            'axes': {'iso8608.speed_m_per_s': [5.0, 10.0]}})
    with pytest.raises(ConfigError, match='the speed is what a ride-limited-speed study finds'):
        load_study(str(path))


def test_progress_says_what_is_done_and_what_is_left():
    stream = io.StringIO()
    progress = Progress(stream, every_s=0.0)
    progress(4, 12)     # 4 runs on disk already
    progress(8, 12)
    progress(12, 12)
    lines = stream.getvalue().splitlines()
    assert lines[0] == 'sus sweep: 4/12 runs (33 %), 0:00:00'
    assert lines[1].startswith('sus sweep: 8/12 runs (67 %), 0:00:00, about 0:00:0')
    assert lines[2].startswith('sus sweep: 12/12 runs (100 %)') and 'left' not in lines[2]


def test_a_map_cell_is_the_median_over_the_other_axes(tmp_path):
    rows = [{'law': 'l', 'road': 'r', 'x': x, 'y': y, 'z': z, 'm': 10 * x + y + z}
            for x in (1.0, 2.0) for y in (5, 6) for z in (0.0, 1.0, 5.0)]
    rows.append({'law': 'p', 'road': 'r', 'x': None, 'y': 5, 'z': 0.0, 'm': 1.0})
    rows.append({'law': 'l', 'road': 'r', 'x': 3.0, 'y': 6, 'z': 0.0, 'm': None})  # diverged
    xs, ys, medians, runs = metric_grid(rows, 'x', 'y', 'm')
    assert xs == [1.0, 2.0, 3.0] and ys == [5, 6]   # law p has no x: not on the map
    assert medians[:, :2].tolist() == [[16.0, 26.0], [17.0, 27.0]]   # z's median is 1
    assert math.isnan(medians[0, 2]) and math.isnan(medians[1, 2])
    assert runs.tolist() == [[3, 3, 0], [3, 3, 1]]   # (3, 5) never ran, (3, 6) diverged
    plot_map(rows, 'x', 'y', tmp_path / 'map.png', metrics=('m',))
    assert (tmp_path / 'map.png').stat().st_size > 0


def test_a_report_maps_only_axes_that_ran_together(tmp_path):
    from sus.study.report import write_report

    ground = 'groundhook.groundhook_gain_N_s_per_m'
    study = study_of(tmp_path, laws=['continuous_skyhook', 'groundhook'], draws=1,
                     axes={GAIN: [1e4, 2e4], ground: [1e4, 2e4]})
    out = tmp_path / 'out'
    written = {path.name for path in write_report(study, run_study(study, out), out, 0.0)}
    assert {'summary.md', f'against_{GAIN.replace(".", "_")}.png'} <= written
    assert not [name for name in written if name.startswith('map_')]   # no run has both
    # Every run failed (a node-set study): the summary says so, and draws nothing.
    failed = [{'case': 0, 'law': 'groundhook', 'road': 'iso8608', 'draw': 0, GAIN: None,
               ground: 1e4, 'problems': 'the plant did not start'}]
    write_report(study, failed, out, 0.0)
    assert '## Runs that failed' in (out / 'summary.md').read_text()


def test_sus_sweep_writes_its_table_plots_and_summary(tmp_path):
    speed = 'iso8608.speed_m_per_s'
    path = write(tmp_path, {**SMALL, 'draws': 1, 'axes': {GAIN: [1e4, 4.4e4], speed: [10, 20],
                                                          MASS: {'normal': [2.2e4, 1e3]}}})
    out = tmp_path / 'out'
    done = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'sweep', str(path), '--out',
                           str(out)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    names = {p.name for p in out.iterdir()}
    grid_map = f'map_{GAIN.replace(".", "_")}_{speed.replace(".", "_")}.png'
    assert {'results.csv', 'summary.md', 'summary.html', 'pareto.png', 'study.json',
            f'against_{GAIN.replace(".", "_")}.png', grid_map} <= names
    assert f']({grid_map})' in (out / 'summary.md').read_text()
    assert done.stderr.splitlines()[-1] == 'sus sweep: 6/6 runs (100 %), 0:00:0' + \
        done.stderr.splitlines()[-1][-1]
    bad = write(tmp_path, {**SMALL, 'axes': {'vehicle.mass': [1.0]}}, 'bad.yaml')
    refused = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'sweep', str(bad)],
                             capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert refused.returncode == 2
    assert refused.stderr.splitlines() == [
        f'sus sweep: error: {bad}: axes: vehicle.mass: unknown parameter of vehicle (known: '
        + refused.stderr.split('(known: ')[1].strip()]
    assert not (tmp_path / 'sweep_bad').exists()


def test_a_sigterm_stops_the_workers_runs_instead_of_waiting_for_them(tmp_path):
    # A chunk of 16 runs of an hour (the longest a study holds) each takes about 50 s: a
    # sweep that waited for the chunks under way would take that long to stop.
    path = write(tmp_path, {**SMALL, 'duration_s': 3600.0, 'draws': 1,
                            'axes': {'iso8608.seed': list(range(1, 129))}})
    out = tmp_path / 'out'
    sweep = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'sweep', str(path), '--out',
                              str(out), '--workers', '2'], stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    try:
        assert sweep.stderr.readline().startswith(f'{path}: grid, 256 runs')
        assert sweep.stderr.readline().startswith('sus sweep: 0/256 runs')   # under way
        time.sleep(2.0)
        sweep.send_signal(signal.SIGTERM)
        stopped_at = time.monotonic()
        _, said = sweep.communicate(timeout=60)
        took_s = time.monotonic() - stopped_at
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait()
    assert sweep.returncode == 128 + signal.SIGTERM
    assert said.splitlines()[-1].startswith('sus sweep: stopped; 0 of 256 runs are kept')
    assert took_s < 20.0


def test_a_killed_worker_is_one_line_and_keeps_what_ended(whole, tmp_path):
    study, _, expected = whole
    out = tmp_path / 'out'

    def kill_a_worker(done, total):
        if done > 0:
            import multiprocessing
            for child in multiprocessing.active_children():
                os.kill(child.pid, signal.SIGKILL)

    with pytest.raises(ConfigError, match='a worker process died'):
        run_study(study, out, workers=2, progress=kill_a_worker)
    assert table_of(study, out) == expected


def test_a_chunk_that_cannot_be_kept_is_one_line(whole, tmp_path, monkeypatch):
    study, _, _ = whole
    out = tmp_path / 'out'
    Parts(out, study)

    def disk_full(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr('sus.study.run._write', disk_full)
    with pytest.raises(ConfigError, match='chunk-00000.json: cannot keep the chunk: No space '
                                          'left on device; the chunks before it are kept'):
        run_study(study, out)


# A hostile pass: inputs that change under a study, folders that are not a study's, runs
# that fail, studies too large to hold, disks that fill, schedulers that do not answer.

def _csv_road(path, slope):
    path.write_text('distance_m,left_m,right_m\n' + ''.join(
        f'{x:.1f},{slope * x:.6f},{slope * x:.6f}\n' for x in range(0, 40)))
    return path


def test_a_study_on_a_road_file_changed_since_is_refused(tmp_path):
    road = _csv_road(tmp_path / 'road.csv', 0.001)
    params = tmp_path / 'roadp.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'csv': {
        'path': str(road), 'speed_m_per_s': 10.0}}}}))
    study = study_of(tmp_path, laws=['passive'], roads=['csv'], axes={}, draws=1,
                     params_files=['roadp.yaml'])
    out = tmp_path / 'out'
    run_study(study, out)
    _csv_road(road, 0.002)
    with pytest.raises(ConfigError, match=rf'{out}: its study read other inputs: {road} '
                                          rf'holds other data now'):
        run_study(study, out)
    # A params file is part of the study as its values.
    _csv_road(road, 0.001)
    run_study(study, out)
    params.write_text(params.read_text().replace('10.0', '12.0'))
    changed = study_of(tmp_path, laws=['passive'], roads=['csv'], axes={}, draws=1,
                       params_files=['roadp.yaml'])
    with pytest.raises(ConfigError, match=rf'{out}: its study read other inputs: {params} '
                                          rf'gives csv\.speed_m_per_s 12\.0 now, 10\.0 then: '
                                          rf'give another --out'):
        run_study(changed, out)


def test_a_bad_params_file_of_a_study_is_named_with_the_study_and_its_key(tmp_path):
    (tmp_path / 'zero.yaml').symlink_to('/dev/zero')
    with pytest.raises(ConfigError, match=r'study.yaml: params_files: .*zero.yaml: not a '
                                          r'regular file \(a character device\)$'):
        study_of(tmp_path, params_files=['zero.yaml'])


def test_a_road_file_changed_while_the_study_runs_is_refused_at_its_end(tmp_path, capsys):
    road = _csv_road(tmp_path / 'road.csv', 0.001)
    params = tmp_path / 'roadp.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'csv': {
        'path': str(road), 'speed_m_per_s': 10.0}}}}))
    study = study_of(tmp_path, laws=['passive', 'continuous_skyhook'], roads=['csv'],
                     axes={}, draws=1, params_files=['roadp.yaml'])

    def change_the_road(done, total):   # after the first chunk: the second reads another
        if 0 < done < total:
            _csv_road(road, 0.002)

    out = tmp_path / 'out'
    with pytest.raises(ConfigError, match=rf'{road} changed while the study ran, so its runs '
                                          rf'read both: put it back and run the study again '
                                          rf'\(the runs that read another are run again\), or '
                                          rf'remove {out} to start again'):
        run_study(study, out, progress=change_the_road)
    # Put back, the rows of the other road are not taken: its chunk says what it read.
    _csv_road(road, 0.001)
    capsys.readouterr()
    assert table_of(study, out) == table_of(study, tmp_path / 'fresh')
    assert capsys.readouterr().err.splitlines() == [
        f"sus sweep: {out / 'parts'}: 1 kept chunk is not this study's rows, run again: "
        f"chunk-00001.json: computed from other inputs ({road})"]


def test_a_study_of_another_sus_version_is_refused(whole, tmp_path, monkeypatch):
    study, out, _ = whole
    monkeypatch.setattr('sus.study.spec.__version__', '99.0')
    with pytest.raises(ConfigError, match=rf'{out}: its study read other inputs: sus 0\.\S+ '
                                          rf'made it, this is sus 99\.0'):
        Parts(out, study)


def _snapshot(folder):
    """{path in ``folder``: a symlink's target, a file's bytes, or None for a folder}."""
    return {str(path.relative_to(folder)): os.readlink(path) if path.is_symlink()
            else path.read_bytes() if path.is_file() else None
            for path in sorted(folder.rglob('*'))}


def test_a_study_resumed_on_other_code_is_refused(tmp_path, monkeypatch, capsys):
    # sus.__version__ stays 0.1.0 across a git pull; the source it pulls does not.
    from sus.cli.main import main
    from sus.study.spec import code_fingerprint

    path = write(tmp_path, SMALL)
    study, out = load_study(str(path)), tmp_path / 'out'
    Parts(out, study).release()
    before = _snapshot(out)
    pulled = hashlib.sha256(b'sus after a git pull').hexdigest()
    monkeypatch.setattr('sus.study.spec.code_fingerprint', lambda: pulled)
    assert main(['sweep', str(path), '--out', str(out), '--quiet']) == 2
    assert capsys.readouterr().err.splitlines()[1:] == [   # after the study's line
        f"sus sweep: error: {out}: sus's code changed since the study began (code "
        f"{code_fingerprint()[:12]} then, {pulled[:12]} now), its rows would mix two codes: "
        f"give another --out, or remove {out} to start again"]
    assert _snapshot(out) == before
    # Refused, the folder is let go at once, the refusal still held.
    with pytest.raises(ConfigError, match="sus's code changed") as refused:
        Parts(out, study)
    monkeypatch.undo()
    Parts(out, study).release()
    del refused
    # A study begun by a sus before fingerprints may have run on any code.
    marker = out / 'study.json'
    marker.write_text(json.dumps({key: value for key, value in json.loads(
        marker.read_text()).items() if key != 'code'}, sort_keys=True))
    with pytest.raises(ConfigError, match=r"sus's code changed since the study began \(code "
                                          r"unknown then"):
        Parts(out, study)


def test_the_code_fingerprint_is_of_the_source_alone(tmp_path):
    from sus.study.spec import code_fingerprint, source_fingerprint

    package, config = tmp_path / 'pkg', tmp_path / 'config'
    (package / 'sub').mkdir(parents=True)
    config.mkdir()
    (package / '__init__.py').write_text('')
    (package / 'sub' / 'law.py').write_text('GAIN = 1.0\n')
    (config / 'vehicle.yaml').write_text('mass: 1\n')
    roots = [('pkg', package, '**/*.py'), ('config', config, '*.yaml')]
    source = source_fingerprint(roots)
    # What runs and editors leave beside the source.
    cache = package / 'sub' / '__pycache__'
    cache.mkdir()
    for name in ('law.cpython-312.pyc', 'law.step-12.py312.nbi', 'law.step-12.py312.1.nbc',
                 'stale.py'):
        (cache / name).write_bytes(b'\x00compiled')
    (package / 'sub' / '.#law.py').symlink_to('user@host.4242:1700000000')   # emacs's lock
    for name in ('.law.py.swp', 'law.py~', '#law.py#', 'notes.txt'):
        (package / 'sub' / name).write_text('GAIN = 2.0\n')
    (config / 'studies').mkdir()
    (config / 'studies' / 'mine.yaml').write_text('kind: grid\n')
    (config / 'vehicle.yaml~').write_text('mass: 2\n')
    assert source_fingerprint(roots) == source
    changes = [lambda: (package / 'sub' / 'law.py').write_text('GAIN = 2.0\n'),
               lambda: (config / 'vehicle.yaml').write_text('mass: 2\n'),
               lambda: (package / 'sub' / 'road.py').write_text(''),
               lambda: (package / 'sub' / 'law.py').rename(package / 'sub' / 'laws.py')]
    seen = {source}
    for change in changes:
        change()
        seen.add(source_fingerprint(roots))
    assert len(seen) == 1 + len(changes)
    assert re.fullmatch('[0-9a-f]{64}', code_fingerprint()) and \
        code_fingerprint() is code_fingerprint()   # once a process


@pytest.mark.parametrize('damage', [
    lambda text: b'\xff\xd8\xff\xe0\x00\x10JFIF junk',
    lambda text: text[:len(text) // 2],   # cut short
    lambda text: b'[' * 100_000,
    lambda text: b'[1, 2]',
    lambda text: b'{"sus": "0.1.0", "files": {}}',
    lambda text: json.dumps({**json.loads(text), 'files': []}).encode(),
], ids=['junk', 'truncated', 'nested', 'a list', 'no study', 'files a list'])
def test_a_damaged_study_json_is_said_and_left_alone(tmp_path, capsys, damage):
    from sus.cli.main import main

    path = write(tmp_path, SMALL)
    out = tmp_path / 'out'
    Parts(out, load_study(str(path))).release()
    marker = out / 'study.json'
    marker.write_bytes(damage(marker.read_bytes()))
    before = _snapshot(out)
    assert main(['sweep', str(path), '--out', str(out), '--quiet']) == 2
    assert capsys.readouterr().err.splitlines()[1:] == [   # after the study's line
        f'sus sweep: error: {marker}: damaged (no description of a study): give another '
        f'--out, or remove {out} to start again']
    assert _snapshot(out) == before


def _a_file(lock, mine):
    lock.write_text('my notes\n')


def _a_folder(lock, mine):
    lock.mkdir()
    (lock / 'notes.txt').write_text('mine')


def _a_symlink(lock, mine):
    mine.write_text('my notes\n')
    lock.symlink_to(mine)


def _a_symlink_to_nothing(lock, mine):
    lock.symlink_to(mine)


def _a_hard_link(lock, mine):
    mine.write_text('4242')   # a pid's look, and another name of the user's
    os.link(mine, lock)


@pytest.mark.parametrize('make, what', [
    (_a_file, 'a file'), (_a_folder, 'a folder'), (_a_symlink, 'a symlink'),
    (_a_symlink_to_nothing, 'a symlink'), (_a_hard_link, 'a file')])
def test_a_users_file_at_the_lock_is_refused_and_left_alone(tmp_path, capsys, make, what):
    from sus.cli.main import main

    path = write(tmp_path, SMALL)
    out, mine = tmp_path / 'out', tmp_path / 'mine' / 'notes.txt'
    mine.parent.mkdir()
    Parts(out, load_study(str(path))).release()
    lock = out / 'parts' / '.lock'
    lock.unlink()
    make(lock, mine)
    before = _snapshot(tmp_path)
    assert main(['sweep', str(path), '--out', str(out), '--quiet']) == 2
    assert capsys.readouterr().err.splitlines()[1:] == [   # after the study's line
        f"sus sweep: error: {lock}: {what}, not a sweep's lock: move it away, then run the "
        f"study again"]
    assert _snapshot(tmp_path) == before


def test_the_lock_of_a_sweep_that_died_is_taken(whole, tmp_path):
    study, _, _ = whole
    out = tmp_path / 'out'
    Parts(out, study).release()
    lock = out / 'parts' / '.lock'
    for left in ('', '4194303'):   # killed as it made the lock; a process long gone
        lock.write_text(left)
        parts = Parts(out, study)
        assert lock.read_text() == str(os.getpid())
        parts.release()


def test_an_out_folder_that_is_no_study_is_left_alone(tmp_path, capsys):
    from sus.cli.main import main

    out = tmp_path / 'out'
    out.mkdir()
    (out / 'results.csv').write_text('mine')
    assert main(['sweep', str(write(tmp_path, SMALL)), '--out', str(out), '--quiet']) == 2
    assert capsys.readouterr().err.splitlines()[-1].endswith(
        f'{out}: holds files and no study.json: give an empty or new folder as --out')
    assert sorted(path.name for path in out.iterdir()) == ['results.csv']
    assert (out / 'results.csv').read_text() == 'mine'
    # Nor is a study's chunk without its study.json taken for one.
    (out / 'results.csv').unlink()
    (out / 'parts').mkdir()
    (out / 'parts' / 'chunk-00000.json').write_text('{"a": 1}')
    with pytest.raises(ConfigError, match='holds files and no study.json'):
        run_study(study_of(tmp_path), out)


def test_a_chunk_that_is_no_rows_is_run_again(whole, tmp_path):
    study, _, expected = whole
    out = tmp_path / 'out'
    table_of(study, out)
    (out / 'parts' / 'chunk-00000.json').write_text('{"a": 1}')
    assert table_of(study, out) == expected


def test_a_run_that_diverges_is_a_failed_row(tmp_path):
    from sus.study.report import write_report

    study = study_of(tmp_path, roads=['step'], draws=1, axes={MASS: [22000.0, 1.0]})
    out = tmp_path / 'out'
    rows = run_study(study, out)
    failed = [row for row in rows if row.get('problems')]
    assert [row[MASS] for row in failed] == [1.0, 1.0]
    assert all('must be finite' in row['problems'] and 'wk_rms_m_per_s2' not in row
               for row in failed)
    assert all(math.isfinite(row['wk_rms_m_per_s2']) for row in rows if row[MASS] == 22000.0)
    write_report(study, rows, out, 0.0)
    summary = (out / 'summary.md').read_text()
    assert '2 of 4 runs have no metrics' in summary
    # Averaged over the runs left, the design that diverged led the front.
    assert [line.endswith('| yes |') for line in summary.splitlines()
            if line.startswith('| passive |')] == [True, False]


@pytest.mark.parametrize('spec, said', [
    ({'linspace': [0.0, 0.1, 10 ** 9]}, 'linspace: 1e\\+09 values'),
    ({'arange': [0.0, 0.1, 1e-300]}, 'arange: 1e\\+299 values'),
])
def test_a_range_too_large_to_hold_is_refused_before_it_is_built(tmp_path, spec, said):
    path = write(tmp_path, {**SMALL, 'roads': ['step'], 'draws': 1,
                            'axes': {'step.height_m': spec}})
    with pytest.raises(ConfigError, match=rf'study.yaml: axes: step.height_m: {said}; a '
                                          rf'study holds at most 1000000 runs'):
        load_study(str(path))


@pytest.mark.parametrize('changes, said', [
    ({'duration_s': 1e9}, r'duration_s: runs of 1000000000 s'),
    ({'kind': 'ride_limited_speed', 'road_classes': ['C'], 'distance_m': 1e9, 'laws':
      ['passive']}, r'distance_m: runs of 1000000000 s'),
    ({'kind': 'ride_limited_speed', 'bump_heights_m': [0.1], 'speeds_m_per_s': [1e-3, 1.0],
      'laws': ['passive']}, r'speeds_m_per_s: runs of \d+\.\d s'),   # a bump at 1 mm/s
])
def test_runs_too_long_to_hold_are_refused(tmp_path, capsys, changes, said):
    from sus.cli.main import main

    document = {**SMALL, 'draws': 1, 'axes': {}, **changes}
    if 'kind' in changes:
        document = {key: value for key, value in document.items()
                    if key not in ('roads', 'duration_s')}
    path = write(tmp_path, document)
    assert main(['sweep', str(path), '--out', str(tmp_path / 'out'), '--quiet']) == 2
    assert re.search(rf'{re.escape(str(path))}: {said}; an offline run holds at most 3600 s',
                     capsys.readouterr().err.splitlines()[-1])
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('changes, said', [
    ({'laws': ['passive']}, f'axes: {GAIN}: continuous_skyhook is not among the laws'),
    ({'axes': {'step.height_m': [0.1]}}, 'axes: step.height_m: step is not among the roads'),
    ({'kind': 'ride_limited_speed', 'road_classes': ['C'], 'roads': None, 'duration_s': None,
      'axes': {'bump.length_m': [1.0]}}, 'axes: bump.length_m: bump is not among the roads'),
    # It replaced road_classes: class E was never run.
    ({'kind': 'ride_limited_speed', 'road_classes': ['E'], 'roads': None, 'duration_s': None,
      'axes': {'iso8608.road_class': ['F', 'G']}},
     'axes: iso8608.road_class: a ride-limited-speed study takes it from road_classes'),
])
def test_an_axis_of_a_law_or_road_the_study_does_not_run_is_refused(tmp_path, changes, said):
    document = {**SMALL, 'draws': 1, 'axes': {GAIN: [1e4]}, **changes}
    path = write(tmp_path, {key: value for key, value in document.items() if value is not None})
    with pytest.raises(ConfigError, match=rf'study.yaml: {said} of the study'):
        load_study(str(path))


def _leftovers(out):
    return sorted(path.name for path in out.rglob('*.tmp'))


def test_a_full_disk_leaves_no_file_half_written(whole, tmp_path, monkeypatch):
    study, _, _ = whole
    out = tmp_path / 'out'
    write_text = Path.write_text

    def disk_full(path, text):
        write_text(path, text[:10])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, 'write_text', disk_full)
    with pytest.raises(ConfigError, match='cannot write the study: No space left'):
        run_study(study, out)
    assert _leftovers(out) == []
    monkeypatch.undo()
    Parts(out, study).release()
    monkeypatch.setattr(Path, 'write_text', disk_full)
    with pytest.raises(ConfigError, match='cannot keep the chunk: No space left'):
        run_study(study, out)
    assert _leftovers(out) == []


def test_plots_a_full_disk_refuses_are_one_line(whole, tmp_path, monkeypatch):
    from sus.study.report import write_report

    study, _, _ = whole
    out = tmp_path / 'out'
    rows = run_study(study, out)

    def disk_full(*_, **__):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr('sus.study.report.plot_pareto', disk_full)
    with pytest.raises(ConfigError, match=rf'{out}: cannot write the plots and summary: No '
                                          rf'space left on device; the table is written'):
        write_report(study, rows, out, 0.0)
    assert (out / 'results.csv').is_file()


def test_an_axis_of_lists_is_a_design_each(tmp_path):
    from sus.study.report import write_report

    axles = 'vehicle.axle_positions_m'
    study = study_of(tmp_path, laws=['passive'], roads=['step'], draws=1, axes={
        axles: [[2.0, 1.0, -1.0, -2.0], [2.388, 0.788, -1.312, -2.812]]})
    out = tmp_path / 'out'
    rows = run_study(study, out)
    assert [row[axles] for row in rows] == [[2.0, 1.0, -1.0, -2.0],
                                            [2.388, 0.788, -1.312, -2.812]]
    assert [design['runs'] for design in designs(study, rows)] == [1, 1]
    write_report(study, rows, out, 0.0)


@pytest.mark.parametrize('address', ['garbage', 'silent'])
def test_a_scheduler_that_does_not_answer_is_one_line(whole, tmp_path, monkeypatch, address):
    import socket

    pytest.importorskip('distributed')
    monkeypatch.setattr('sus.study.run.SCHEDULER_TIMEOUT_S', 1.0)
    study, _, _ = whole
    # Listening, the connection taken, and never a word back: as an HTTP server on the port.
    with socket.create_server(('127.0.0.1', 0)) as server:
        if address == 'silent':
            address = f'tcp://127.0.0.1:{server.getsockname()[1]}'
        started = time.monotonic()
        with pytest.raises(ConfigError, match=rf'--scheduler {address}: cannot reach it'):
            run_study(study, tmp_path / 'out', scheduler=address)
    assert time.monotonic() - started < 10.0


def test_a_sweep_of_which_every_run_failed_exits_1(tmp_path, capsys):
    from sus.cli.main import main

    path = write(tmp_path, {**SMALL, 'laws': ['passive'], 'roads': ['step'], 'draws': 1,
                            'axes': {MASS: [1.0]}})   # diverges
    assert main(['sweep', str(path), '--out', str(tmp_path / 'out'), '--quiet']) == 1
    assert 'sus sweep: 1 of 1 runs failed' in capsys.readouterr().err


# A third hostile pass: rows that outlive their inputs, chunks of other studies or edited,
# a killed sweep's workers, damaged histories, schedulers that never answered.

def test_chunks_of_another_study_are_run_again(tmp_path, capsys):
    # The same cases, another base: the other study's rows are not this one's.
    (tmp_path / 'heavier.yaml').write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'vehicle': {'sprung_mass_kg': 26000.0}}}}))
    document = {**SMALL, 'laws': ['passive'], 'roads': ['step'], 'axes': {}, 'draws': 1}
    light = load_study(str(write(tmp_path, document, 'light.yaml')))
    heavy = load_study(str(write(tmp_path, {**document, 'params_files': ['heavier.yaml']},
                                 'heavy.yaml')))
    table_of(light, tmp_path / 'light')
    expected = table_of(heavy, tmp_path / 'fresh')
    out = tmp_path / 'out'
    Parts(out, heavy).release()
    for chunk in (tmp_path / 'light' / 'parts').glob('chunk-*.json'):
        (out / 'parts' / chunk.name).write_bytes(chunk.read_bytes())
    capsys.readouterr()
    assert table_of(heavy, out) == expected != table_of(light, tmp_path / 'light')
    assert capsys.readouterr().err.splitlines() == [
        f"sus sweep: {out / 'parts'}: 1 kept chunk is not this study's rows, run again: "
        f"chunk-00000.json: computed for another study"]


def _renamed(row):
    row['law'] = 'groundhook'
    return "law is 'groundhook', the study's is 'continuous_skyhook'"


def _negative(row):
    row['wk_rms_m_per_s2'] = -row['wk_rms_m_per_s2']
    return f"wk_rms_m_per_s2 is {row['wk_rms_m_per_s2']!r}, below 0"


def _lighter(row):
    mass, row[MASS] = row[MASS], 1.0
    return f"{MASS} is 1.0, the study's is {mass!r}"


def _a_string(row):
    row['wk_rms_m_per_s2'] = 'about 0.5'
    return "wk_rms_m_per_s2 is 'about 0.5', no finite number"


def _failed_with_metrics(row):
    row['problems'] = 'the run failed: diverged'
    return 'cg_acceleration_rms_m_per_s2: not a column of the row'


def _a_column_more(row):
    row['wk_rms_m_per_s3'] = 1.0
    return 'wk_rms_m_per_s3: not a column of the row'


@pytest.mark.parametrize('edit', [_renamed, _negative, _lighter, _a_string,
                                  _failed_with_metrics, _a_column_more])
def test_a_chunk_of_edited_rows_is_run_again(whole, tmp_path, capsys, edit):
    import shutil

    study, kept, expected = whole
    out = tmp_path / 'out'
    shutil.copytree(kept, out)
    chunk = out / 'parts' / 'chunk-00000.json'
    content = json.loads(chunk.read_text())
    row = content['rows'][0]
    said = edit(row)
    chunk.write_text(json.dumps(content))
    capsys.readouterr()
    assert table_of(study, out) == expected
    assert capsys.readouterr().err.splitlines() == [
        f"sus sweep: {out / 'parts'}: 1 kept chunk is not this study's rows, run again: "
        f"chunk-00000.json: case {row['case']}: {said}"]


def test_a_chunk_is_refused_unless_it_is_the_studys(whole, tmp_path):
    study, kept, _ = whole
    parts = Parts(tmp_path / 'out', study)
    cases = chunks(study.cases, 4)[0]
    rows = json.loads((kept / 'parts' / 'chunk-00000.json').read_text())['rows']
    parts.save(0, rows)
    assert parts.chunk(0, cases) == (rows, None)
    assert parts.chunk(1, cases) == (None, None)   # none kept
    parts.save(0, rows, {'road.csv': None})   # a file these cases do not read
    assert parts.chunk(0, cases) == (None, 'computed from other inputs (other files)')
    # Of this study at other code (sus.study.spec.code_fingerprint), as after a git pull.
    chunk = json.loads(parts.path(0).read_text())
    chunk['computed_from']['code'] = 'f' * 64
    parts.path(0).write_text(json.dumps(chunk))
    assert parts.chunk(0, cases) == (None, 'computed by other code')
    parts.save(0, rows[:3])
    assert parts.chunk(0, cases) == (None, 'of other cases (the study cut in chunks of another '
                                           'size)')
    parts.path(0).write_text(json.dumps(rows))   # a chunk of a sus before they said more
    assert parts.chunk(0, cases)[1].startswith('no rows with what they were computed from')
    parts.path(0).write_text('[' * 100_000)
    assert parts.chunk(0, cases) == (None, 'unreadable, or no JSON')
    parts.release()


def test_a_table_pyarrow_cannot_type_is_one_line_and_not_written(whole, tmp_path):
    pytest.importorskip('pyarrow')
    from sus.study.report import write_table

    study, _, _ = whole
    rows = [{'case': 0, 'law': 'passive', 'road': 'iso8608', 'wk_rms_m_per_s2': 0.5},
            {'case': 1, 'law': 'passive', 'road': 'iso8608', 'wk_rms_m_per_s2': 'about 0.5'}]
    with pytest.raises(ConfigError, match=rf'{tmp_path}: column wk_rms_m_per_s2 of the table: '
                                          rf'.*; no table is written'):
        write_table(study, rows, tmp_path)
    assert sorted(path.name for path in tmp_path.iterdir()) == []


def _processes_of(group):
    """{pid: start time} of the live processes of the process group ``group``."""
    found = {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue   # ended as it was read
        if int(fields[2]) == group and fields[0] != 'Z':
            found[int(stat.parent.name)] = fields[19]
    return found


def _command_line(pid):
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return b''


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason="Linux's PR_SET_PDEATHSIG")
def test_a_killed_sweep_leaves_no_worker_running(tmp_path):
    # Chunks of runs of an hour: workers left alone would run on for a minute or more.
    path = write(tmp_path, {**SMALL, 'duration_s': 3600.0, 'draws': 1,
                            'axes': {'iso8608.seed': list(range(1, 129))}})
    sweep = subprocess.Popen([sys.executable, '-m', 'sus.cli.main', 'sweep', str(path), '--out',
                              str(tmp_path / 'out'), '--workers', '2', '--quiet'],
                             stderr=subprocess.DEVNULL, start_new_session=True)
    left = {}
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            started = {pid: _command_line(pid) for pid in _processes_of(sweep.pid)
                       if pid != sweep.pid}
            workers = [pid for pid, command in started.items() if b'spawn_main' in command]
            trackers = [pid for pid, command in started.items()
                        if b'resource_tracker' in command]
            if len(workers) == 2 and trackers:
                break
            time.sleep(0.1)
        assert len(workers) == 2 and len(trackers) == 1, started
        sweep.kill()
        sweep.wait()
        deadline = time.monotonic() + 5.0
        left = _processes_of(sweep.pid)
        while left and time.monotonic() < deadline:
            time.sleep(0.05)
            left = _processes_of(sweep.pid)
        assert left == {}, {pid: _command_line(pid) for pid in left}
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait()
        for pid, start in _processes_of(sweep.pid).items():
            if left.get(pid) == start:   # the same process, not one given its pid since
                os.kill(pid, signal.SIGKILL)


def _cut_short(bag):
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:-100])
    return f'{mcap.name} cut short (no whole MCAP footer and summary)'


def _not_yaml(bag):
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    return 'its metadata.yaml does not read'


def _file_gone(bag):
    mcap = next(bag.glob('*.mcap'))
    mcap.unlink()
    return f'{mcap.name}: No such file or directory'


@pytest.mark.parametrize('damage', [_cut_short, _not_yaml, _file_gone])
def test_a_history_damaged_since_is_written_again(whole, tmp_path, capsys, damage):
    from sus.bag.reader import Bag
    from sus.study.run import bag_damage

    study, _, _ = whole
    study = replace(study, histories=(2,))
    out = tmp_path / 'out'
    bag = out / 'runs' / 'case-00002'
    run_study(study, out)
    mcap = next(bag.glob('*.mcap'))
    whole_bytes = mcap.read_bytes()
    assert bag_damage(bag) is None
    run_study(study, out)   # whole: kept as it is
    assert mcap.read_bytes() == whole_bytes and capsys.readouterr().err == ''
    said = damage(bag)
    assert bag_damage(bag) == said
    rows = run_study(study, out)
    assert capsys.readouterr().err.splitlines() == [
        f'sus sweep: {bag}: damaged ({said}), written again']
    assert rows[2]['bag'] == str(bag.resolve()) and bag_damage(bag) is None
    assert len(Bag(rows[2]['bag']).custom) > 0 and mcap.stat().st_size == len(whole_bytes)


@pytest.mark.parametrize('address', ['garbage', 'tcp://127.0.0.1:1'])
def test_a_scheduler_that_never_answered_leaves_no_folder(tmp_path, monkeypatch, capsys,
                                                         address):
    from sus.cli.main import main

    pytest.importorskip('distributed')
    monkeypatch.setattr('sus.study.run.SCHEDULER_TIMEOUT_S', 1.0)
    out = tmp_path / 'out'
    assert main(['sweep', str(write(tmp_path, SMALL)), '--out', str(out), '--scheduler',
                 address, '--quiet']) == 2
    assert capsys.readouterr().err.splitlines()[-1].startswith(
        f'sus sweep: error: --scheduler {address}: cannot reach it')
    assert not out.exists()


def test_a_road_on_which_the_body_does_not_move_gives_rows_that_are_kept(tmp_path):
    # The crest factor there is no number: the study wrote its chunk, then refused it as
    # "no finite number" (exit 2), and again on every run after.
    study = study_of(tmp_path, laws=['passive'], roads=['flat', 'step'], axes={},
                     draws=1, start_s=0.0)
    out = tmp_path / 'out'
    first = table_of(study, out)
    assert table_of(study, out) == first   # again, from the chunks kept
    rows = {row['road']: row for row in csv.DictReader(io.StringIO(first))}
    assert rows['flat']['crest_factor'] == 'nan' and rows['step']['crest_factor'] != 'nan'
    assert float(rows['flat']['cg_acceleration_rms_m_per_s2']) == 0.0
