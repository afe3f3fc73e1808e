"""Studies of the node set (``mode: lockstep`` / ``realtime``): each case run by road, plant
and controller nodes on a ROS domain of its worker's, its rows those of the offline study."""

import csv
import math
import re
import signal
import subprocess
import sys
import time

import pytest
import yaml
from node_processes import node_processes, ros_environment

from sus.bench.study import run_on_nodes
from sus.config import ConfigError
from sus.study.run import run_study
from sus.study.spec import load_study
from sus.topics import SUSPENSION_TOPIC

GAIN = 'continuous_skyhook.skyhook_gain_N_s_per_m'
# Each family of parameters off its default: the vehicle's, a law's and the road's reach
# the nodes.
STUDY = {
    'kind': 'grid',
    'mode': 'lockstep',
    'laws': ['passive', 'continuous_skyhook'],
    'roads': ['iso8608'],
    'duration_s': 2.0,
    'start_s': 0.5,
    'axes': {GAIN: [20000], 'iso8608.road_class': ['E'], 'vehicle.sprung_mass_kg': [18000.0]},
}
# A study of passive alone has no axis of another law's (refused).
PASSIVE_AXES = {key: values for key, values in STUDY['axes'].items() if key != GAIN}
DOMAINS = (210, 211)


def study_of(tmp_path, **changes):
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump({**STUDY, **changes}))
    return load_study(str(path))


@pytest.mark.timed
def test_a_lockstep_study_gives_the_rows_of_the_offline_one(tmp_path):
    on_nodes = run_study(study_of(tmp_path), tmp_path / 'nodes', workers=2,
                         run_on_nodes=run_on_nodes, domain_id=DOMAINS[0])
    offline = run_study(study_of(tmp_path, mode='offline'), tmp_path / 'offline')
    assert len(on_nodes) == len(offline) == 2
    for node_row, row in zip(on_nodes, offline, strict=True):
        assert node_row['problems'] == '', node_row['problems']
        assert node_row['bag'].endswith(f'case-{row["case"]:05d}')
        assert node_row['commands_in_time_percent'] == 100.0
        assert node_row['deadline_misses'] == 0
        metrics = [name for name, value in row.items() if isinstance(value, float)
                   and math.isfinite(value) and name not in STUDY['axes']]
        assert len(metrics) > 20
        for name in metrics:
            # The recording's last state has no command: its coil power is over one
            # sample (of 1500) fewer.
            rel = 2.0 / 1500 if name == 'coil_power_W' else 1e-9
            assert node_row[name] == pytest.approx(row[name], rel=rel, abs=1e-12), name
    # Each case kept its bag and parameters.
    runs = tmp_path / 'nodes' / 'runs'
    assert sorted(path.name for path in runs.glob('case-*') if path.is_dir()) == \
        ['case-00000', 'case-00001']
    vehicle = yaml.safe_load((runs / 'case-00000.vehicle.yaml').read_text())
    assert vehicle['/**']['ros__parameters']['vehicle']['sprung_mass_kg'] == 18000.0
    assert node_processes(DOMAINS[0]) == node_processes(DOMAINS[1]) == []


def test_an_integer_value_of_a_real_parameter_is_a_real(tmp_path):
    # ROS refuses 20000 for a double: the study makes it 20000.0 before any node sees it.
    gains = [case.values[GAIN] for case in study_of(tmp_path).cases if GAIN in case.values]
    assert gains == [20000.0] and type(gains[0]) is float


@pytest.mark.parametrize('changes,message', [
    ({'mode': 'fast'}, r'study.yaml: mode: must be one of offline, lockstep, realtime, '
                       r"got 'fast'"),
    # A bisection's runs follow each other: offline only.
    ({'kind': 'ride_limited_speed', 'road_classes': ['E'], 'axes': {}, 'roads': None,
      'duration_s': None}, r'study.yaml: mode: unknown key of a ride_limited_speed study'),
])
def test_a_bad_mode_is_refused_naming_the_key(tmp_path, changes, message):
    document = {**STUDY, **changes}
    document = {key: value for key, value in document.items() if value is not None}
    (tmp_path / 'study.yaml').write_text(yaml.safe_dump(document))
    with pytest.raises(ConfigError, match=message):
        load_study(str(tmp_path / 'study.yaml'))


def test_a_node_set_study_is_not_sent_to_a_cluster(tmp_path):
    with pytest.raises(ConfigError, match=r'study.yaml: mode: a study of the node set '
                                          r'\(lockstep\) runs on this machine'):
        run_study(study_of(tmp_path), tmp_path / 'out', scheduler='tcp://127.0.0.1:1',
                  run_on_nodes=run_on_nodes)
    assert not (tmp_path / 'out').exists()


def test_the_domains_of_the_workers_must_exist(tmp_path):
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump(STUDY))
    done = subprocess.run([sys.executable, '-m', 'sus.cli.main', 'sweep', str(path),
                           '--domain-id', '232', '--workers', '2', '--out', str(tmp_path / 'o')],
                          env=ros_environment(0), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines()[-1] == (
        'sus sweep: error: --domain-id 232 with --workers 2: the domains 232-233 go past '
        '232, the last ROS domain id')
    assert not (tmp_path / 'o').exists()



@pytest.mark.timed
def test_a_case_with_another_run_on_its_domain_says_so_and_scores_nothing(
        tmp_path, start_node, recorder):
    # A plant of another run on the study's domain, waiting for its road: this run's road
    # and controller would drive it, and its states reach this run's controller.
    start_node('plant', 174, '-p', 'realtime_priority:=0', '-p', 'duration_s:=3.0')
    recorder(174, {}).wait_for_publishers([SUSPENSION_TOPIC])
    study = study_of(tmp_path, laws=['passive'], duration_s=4.0, axes=PASSIVE_AXES)
    row, = run_study(study, tmp_path / 'out', run_on_nodes=run_on_nodes, domain_id=174)
    # The other plant may be seen before its name is.
    assert re.match(r'another run was on the ROS domain \(suspension/state is published by '
                    r'/plant, (/plant|a node not yet named)(; /clock is published by [^)]*)?\)',
                    row['problems']), row['problems']
    assert 'cg_acceleration_rms_m_per_s2' not in row


def test_the_report_lists_the_runs_that_failed_and_scores_the_others(tmp_path):
    from sus.study.report import write_report

    study = study_of(tmp_path, mode='offline')
    passed, failed = run_study(study, tmp_path / 'out')
    failed = {name: value for name, value in failed.items()
              if name in ('case', 'law', 'road', 'draw', *STUDY['axes'])}
    failed.update(problems='the controller exited with status 1 before the run ended',
                  bag='runs/case-00001')
    write_report(study, [passed, failed], tmp_path / 'out', 1.0)
    summary = (tmp_path / 'out' / 'summary.md').read_text()
    assert '1 of 2 runs have no metrics' in summary
    assert '| the controller exited with status 1 before the run ended | runs/case-00001 |' \
        in summary
    # The design whose run failed has no figures, and is on no front.
    passive, skyhook = [line for line in summary.splitlines() if line.startswith(
        ('| passive |', '| continuous_skyhook |'))]
    assert passive.startswith('| passive | 1.8e+04 |  | 1 |') and passive.endswith('| yes |')
    assert ' | 0 | nan | nan | nan |' in skyhook and not skyhook.endswith('yes |'), skyhook


def test_a_bad_ros_domain_id_stops_a_node_set_study_but_not_an_offline_one(tmp_path):
    def sweep(mode):
        path = tmp_path / f'{mode}.yaml'
        path.write_text(yaml.safe_dump({**STUDY, 'mode': mode, 'duration_s': 0.1,
                                        'start_s': 0.0}))
        return subprocess.run([sys.executable, '-m', 'sus.cli.main', 'sweep', str(path),
                               '--quiet', '--out', str(tmp_path / mode)],
                              env={**ros_environment(0), 'ROS_DOMAIN_ID': 'abc'},
                              capture_output=True, text=True, timeout=120)

    done = sweep('lockstep')
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines()[-1] == (
        "sus sweep: error: ROS_DOMAIN_ID (the environment): 'abc' is not a ROS domain id "
        "(0 to 232)")
    assert sweep('offline').returncode == 0


@pytest.mark.timed
def test_ctrl_c_stops_the_runs_under_way_and_a_second_sweep_runs_them_afresh(tmp_path):
    path = tmp_path / 'study.yaml'
    path.write_text(yaml.safe_dump({**STUDY, 'laws': ['passive'], 'duration_s': 6.0,
                                    'axes': PASSIVE_AXES}))
    command = [sys.executable, '-m', 'sus.cli.main', 'sweep', str(path), '--quiet',
               '--domain-id', '175', '--out', str(tmp_path / 'out')]
    sweep = subprocess.Popen(command, env=ros_environment(0), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        plant_log = tmp_path / 'out' / 'runs' / 'case-00000.plant.log'
        end = time.monotonic() + 60.0
        while time.monotonic() < end and 'running in lockstep' not in (
                plant_log.read_text() if plant_log.exists() else ''):
            time.sleep(0.2)
        assert 'running in lockstep' in plant_log.read_text()
        sweep.send_signal(signal.SIGINT)
        output, _ = sweep.communicate(timeout=30)
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait()
    assert sweep.returncode == 130, output
    assert 'sus sweep: stopping the runs under way (1)' in output
    assert output.splitlines()[-1] == (f'sus sweep: stopped; 0 of 1 runs are kept in '
                                       f'{tmp_path / "out"}: the same command goes on from them')
    assert node_processes(175) == node_processes(175, recorder=True) == []
    assert not list((tmp_path / 'out' / 'parts').glob('chunk-*'))
    # Again: the stopped case's files are cleared and it runs whole.
    done = subprocess.run(command, env=ros_environment(0), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / 'out' / 'results.csv') as stream:
        row, = csv.DictReader(stream)
    assert row['problems'] == '' and float(row['wk_rms_m_per_s2']) > 0.0


def test_the_params_files_hold_each_value_as_its_node_declares_it(tmp_path):
    from sus.bench.study import write_params_files
    from sus.config import default_files, load_params

    # As a study's own params files may give them (reals, as the nodes take them), the
    # sensors' left to their node.
    own = tmp_path / 'own.yaml'
    own.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'vehicle': {'sprung_mass_kg': 18000.0, 'axle_positions_m': [2.0, 1.0, -1.0, -2.0]},
        'use_sim_time': True}}}))
    params = load_params(default_files('vehicle', 'controllers', 'roads', 'sensors') + [own])
    files = write_params_files(params, tmp_path / 'case')
    assert sorted(files) == ['controllers', 'roads', 'vehicle']
    vehicle = yaml.safe_load(files['vehicle'].read_text())['/**']['ros__parameters']
    assert vehicle['vehicle']['sprung_mass_kg'] == 18000.0
    assert type(vehicle['vehicle']['sprung_mass_kg']) is float
    assert [type(x) for x in vehicle['vehicle']['axle_positions_m']] == [float] * 4
    roads = yaml.safe_load(files['roads'].read_text())['/**']['ros__parameters']
    assert roads['iso8608']['road_class'] == 'C'


def test_a_case_run_again_clears_its_own_files_only(tmp_path, monkeypatch):
    from sus.bench import study as bench_study
    from sus.study.spec import Case

    runs = tmp_path / 'runs'
    for name in ('case-10000', 'case-100000'):
        (runs / name).mkdir(parents=True)
        (runs / name / 'bag_0.mcap').write_text('')
        (runs / f'{name}.plant.log').write_text('')

    class Started(Exception):
        """The run would start here, with these files in the folder."""

    def start(*args, **kwargs):
        raise Started(sorted(path.name for path in runs.iterdir()))

    monkeypatch.setattr(bench_study, 'run_scenario', start)
    with pytest.raises(Started) as started:
        bench_study.run_on_nodes(study_of(tmp_path), Case(10000, 'passive', 'iso8608', {}),
                                 study_of(tmp_path).base, runs, 0)
    assert started.value.args[0] == ['case-10000.controllers.yaml', 'case-10000.roads.yaml',
                                     'case-10000.vehicle.yaml', 'case-100000',
                                     'case-100000.plant.log']
