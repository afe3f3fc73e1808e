"""Runs stepped together (sus.batch): each run's metrics are those ``simulate`` and
``vehicle_ride_metrics`` give it alone, and a grid study's chunks are batches of them."""

import json
from dataclasses import replace

import numpy as np
import pytest
import yaml

import sus.batch
from sus.batch import simulate_batch
from sus.config import load_law, load_model, load_road
from sus.metrics import vehicle_ride_metrics
from sus.simulation import simulate
from sus.study.run import Parts, chunk_runs, chunks, run_case, run_chunk, run_study
from sus.study.spec import load_study
from sus_controller.laws import LAWS
from sus_plant import VehicleModel

# Values a run's samples reach, whatever the order they are met in: equal to the bit when
# the trajectory is.
EXTREMES = ('peak_body_displacement_m', 'peak_cg_acceleration_m_per_s2', 'peak_pitch_rad',
            'peak_roll_rad', 'ntf_min', 'ntf_max', 'ntf_range', 'suspension_travel_max_m',
            'tyre_lift_fraction', 'travel_limit_fraction')


def cases(law_name, n_runs=5, yield_force_N=0.0):
    """(models, laws, roads) of ``n_runs`` runs, each vehicle, gain and road different."""
    model, options = load_model()
    rng = np.random.default_rng(11)
    models, laws, roads = [], [], []
    for i in range(n_runs):
        vehicle = replace(model.vehicle, sprung_mass_kg=rng.uniform(18000.0, 26000.0),
                          spring_stiffness_N_per_m=rng.uniform(4e5, 8e5))
        damper = replace(model.damper, damping_max_N_s_per_m=rng.uniform(3e4, 6e4),
                         yield_force_max_N=yield_force_N)
        run_model = VehicleModel(vehicle, damper)
        law = load_law(law_name, damper, vehicle=vehicle)
        law.params = law.params * rng.uniform(0.7, 1.3, law.params.shape)
        models.append(run_model)
        laws.append(law)
        roads.append(load_road('iso8608', vehicle.axle_positions_m, overrides={
            'seed': i + 1, 'road_class': 'DE'[i % 2], 'speed_m_per_s': 5.0 + 4.0 * i}))
    return models, laws, roads, options


def alone(models, laws, roads, options, duration_s, start_s):
    return [vehicle_ride_metrics(simulate(model, law, road, duration_s, **options), model,
                                 start_s)
            for model, law, road in zip(models, laws, roads, strict=True)]


def assert_same(batched, single):
    assert batched.keys() == single.keys()
    for name, value in single.items():
        if name in EXTREMES:
            assert batched[name] == value, name
        else:   # sums taken in another order
            assert batched[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name


@pytest.mark.parametrize('law_name', sorted(LAWS))
def test_each_run_of_a_batch_is_the_run_alone(law_name):
    models, laws, roads, options = cases(law_name)
    batched = simulate_batch(models, laws, roads, 1.5, 0.3, **options)
    for got, expected in zip(batched, alone(models, laws, roads, options, 1.5, 0.3),
                             strict=True):
        assert_same(got, expected)


def test_a_damper_with_a_yield_force_is_batched_too():
    models, laws, roads, options = cases('continuous_skyhook', yield_force_N=1500.0)
    for got, expected in zip(simulate_batch(models, laws, roads, 1.0, 0.2, **options),
                             alone(models, laws, roads, options, 1.0, 0.2), strict=True):
        assert_same(got, expected)


@pytest.mark.parametrize('duration_s, start_s', [(0.070, 0.0), (0.063, 0.021), (0.001, 0.001)])
def test_blocks_of_road_heights_join_seamlessly(monkeypatch, duration_s, start_s):
    # Blocks of 7 samples: a run of 70 steps ends on a block's edge, one of 63 steps keeps
    # samples from the middle of its fourth block on.
    monkeypatch.setattr(sus.batch, 'BLOCK_STEPS', 7)
    models, laws, roads, options = cases('groundhook', n_runs=3)
    for got, expected in zip(simulate_batch(models, laws, roads, duration_s, start_s,
                                            **options),
                             alone(models, laws, roads, options, duration_s, start_s),
                             strict=True):
        assert_same(got, expected)


def test_a_run_that_diverges_gets_none_and_leaves_the_others_alone():
    models, laws, roads, options = cases('passive', n_runs=3)

    class Broken:
        def heights(self, time_s):
            return np.full((len(time_s), 8), np.nan)

    found = simulate_batch(models, laws, [roads[0], Broken(), roads[2]], 0.5, 0.1, **options)
    assert found[1] is None
    expected = alone(models, laws, roads, options, 0.5, 0.1)
    assert_same(found[0], expected[0])
    assert_same(found[2], expected[2])


def test_what_cannot_be_a_batch_is_refused():
    models, laws, roads, options = cases('passive', n_runs=2)
    skyhook = load_law('continuous_skyhook', models[1].damper)
    with pytest.raises(ValueError, match='the laws of a batch must be of one kind'):
        simulate_batch(models, [laws[0], skyhook], roads, 0.1, **options)
    with pytest.raises(ValueError, match='at least one'):
        simulate_batch([], [], [], 0.1, **options)
    with pytest.raises(ValueError, match='start_s must not be later than the last sample'):
        simulate_batch(models, laws, roads, 0.1, 0.2, **options)


GRID = {
    'laws': ['passive', 'onoff_skyhook'],
    'roads': ['iso8608'],
    'duration_s': 1.0,
    'start_s': 0.2,
    'axes': {'iso8608.road_class': ['C', 'E'], 'iso8608.speed_m_per_s': [6.0, 12.0],
             'vehicle.sprung_mass_kg': {'normal': [22000.0, 1500.0]}},
    'draws': 3,
    'seed': 5,
}


def study_of(tmp_path, **changes):
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump({**GRID, **changes}))
    return load_study(str(path))


def test_a_chunk_of_a_grid_study_gives_the_rows_of_its_cases_run_alone(tmp_path):
    study = study_of(tmp_path)
    chunk = chunks(study.cases, 12)[0]
    assert len(chunk) == 12 and len({case.law for case in chunk}) == 1
    for got, expected in zip(run_chunk(study, chunk), [run_case(study, case) for case in chunk],
                             strict=True):
        inputs = ('case', 'law', 'road', 'draw', *study.cases[got['case']].values)
        assert {name: got[name] for name in inputs} == {name: expected[name] for name in inputs}
        assert_same({name: got[name] for name in expected if name not in inputs},
                    {name: value for name, value in expected.items() if name not in inputs})


def test_a_bouc_wen_case_runs_alone_in_its_chunk(tmp_path):
    study = study_of(tmp_path, axes={'damper.model': ['bingham', 'bouc_wen'],
                                     'iso8608.road_class': ['D']}, draws=1, laws=['passive'])
    chunk = chunks(study.cases, 4)[0]
    assert [case.values['damper.model'] for case in chunk] == ['bingham', 'bouc_wen']
    rows = run_chunk(study, chunk)
    assert rows[1] == run_case(study, chunk[1])   # alone: to the bit


def test_chunks_are_batches_of_the_study_alone(tmp_path):
    assert chunk_runs(study_of(tmp_path)) == 4   # 24 cases: at least 4 runs
    assert chunk_runs(study_of(tmp_path, draws=40)) == 20   # 320 cases: 16 chunks
    assert chunk_runs(study_of(tmp_path, draws=1000)) == 64   # 8000 cases
    assert chunk_runs(load_study('ride_limited_speed')) == 4


def test_a_chunk_kept_of_other_cases_is_run_again(tmp_path):
    study = study_of(tmp_path)
    whole = run_study(study, tmp_path / 'whole')
    # A chunk file of 6 cases where the study now has chunks of 4 (kept by a version that
    # cut it otherwise): run again, not taken for the 4 cases it begins with.
    out = tmp_path / 'part'
    run_study(study, out)
    parts = Parts(out, study)
    stale = [row for number in range(2)
             for row in json.loads(parts.path(number).read_text())['rows']]
    for path in parts.folder.iterdir():
        path.unlink()
    parts.save(0, stale[:6])
    assert not parts.done(0, chunks(study.cases, 4)[0])
    assert run_study(study, out, workers=2) == whole
