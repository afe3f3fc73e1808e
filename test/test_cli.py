import importlib
import json
import math

import pytest

from sus.cli.main import VERBS, build_parser, main
from sus.config import load_model
from sus.processes import RECORDED_TOPICS


def test_help_lists_verbs(capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args(['--help'])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert 'paper' in out and 'simulate' in out


@pytest.mark.parametrize('verb', VERBS)
def test_each_verb_is_summed_up_in_the_first_line_of_its_docstring(verb):
    # The help shows that line alone: a summary wrapped onto a second one is cut short.
    module = importlib.import_module(f'sus.cli.{verb.replace("-", "_")}')
    assert '\n' not in module.__doc__.strip().split('\n\n')[0]


def test_simulate_prints_metrics_as_json(capsys, tmp_path):
    code = main(['simulate', '--road', 'step', '--controller', 'continuous_skyhook',
                 '--duration', '0.5', '--json', '--out', str(tmp_path)])
    assert code == 0
    out = capsys.readouterr().out
    metrics = json.loads(out[:out.rindex('}') + 1])
    assert metrics['cg_acceleration_rms_m_per_s2'] > 0.0
    limit_m = load_model()[0].vehicle.suspension_travel_limit_m
    assert metrics['travel_limit_fraction'] == pytest.approx(
        metrics['suspension_travel_max_m'] / limit_m, rel=1e-12)
    assert (tmp_path / 'step_continuous_skyhook.png').is_file()


def test_simulate_on_sensors(capsys):
    rms = {}
    for measurement in ('truth', 'sensors'):
        assert main(['simulate', '--road', 'pitch_mode', '--controller', 'onoff_skyhook',
                     '--duration', '2', '--json', '--measurement', measurement]) == 0
        rms[measurement] = json.loads(capsys.readouterr().out)['cg_acceleration_rms_m_per_s2']
    assert rms['sensors'] != rms['truth']
    assert rms['sensors'] == pytest.approx(rms['truth'], rel=0.2)


@pytest.mark.parametrize('argv, message', [
    (['simulate', '--road', 'cobbles', '--controller', 'passive'], 'road profile must be one of'),
    (['simulate', '--road', 'step', '--controller', 'mpc'], "unknown law 'mpc'"),
    (['simulate', '--road', 'step', '--controller', 'passive', '--set', 'height_m=-'],
     'height_m must be a finite number'),
])
def test_user_mistakes_are_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err


@pytest.mark.parametrize('duration, message', [
    ('-1', 'is not in the valid range (finite, > 0.0)'),
    ('inf', 'is not in the valid range (finite, > 0.0)'),
    ('nan', 'is not in the valid range (finite, > 0.0)'),
])
def test_bad_duration_is_rejected_by_the_parser(capsys, duration, message):
    with pytest.raises(SystemExit) as stop:
        main(['simulate', '--road', 'step', '--controller', 'passive', '--duration', duration])
    assert stop.value.code == 2
    # argparse's usage, then one error line.
    assert message in capsys.readouterr().err.splitlines()[-1]


@pytest.mark.parametrize('duration', ['-1', 'inf', 'nan', '1e12'])
def test_a_run_length_the_plant_cannot_take_is_refused_by_sus_up(capsys, duration):
    with pytest.raises(SystemExit) as stop:
        main(['up', '--duration', duration])
    assert stop.value.code == 2
    assert "is not in the valid range (0 to 1e+07 s; 0 runs until stopped)" in \
        capsys.readouterr().err.splitlines()[-1]


@pytest.mark.parametrize('verb', ['up', 'switch', 'bench', 'paper'])
@pytest.mark.parametrize('domain', ['233', '-1', 'x'])
def test_a_domain_id_dds_cannot_take_is_refused_by_the_parser(capsys, verb, domain):
    # Fast DDS has no ports for a domain above 232: each node would print DDS errors.
    extra = {'switch': ['--to', 'passive'], 'bench': ['--law', 'passive']}.get(verb, [])
    with pytest.raises(SystemExit) as stop:
        main([verb, *extra, f'--domain-id={domain}'])
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].endswith(
        f"'{domain}' is not a ROS domain id (0 to 232)")


@pytest.mark.parametrize('argv', [['up', '--duration', '1'], ['switch', '--to', 'passive'],
                                  ['record', '-o', 'bag', RECORDED_TOPICS[0]]])
def test_a_domain_id_dds_cannot_take_in_the_environment_is_one_line(capsys, monkeypatch,
                                                                       tmp_path, argv):
    monkeypatch.setenv('ROS_DOMAIN_ID', '500')
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"sus {argv[0]}: error: ROS_DOMAIN_ID (the environment): '500' is not a ROS domain "
        f"id (0 to 232)"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('existing', ['file', 'folder with a file'])
def test_sus_up_refuses_a_bag_folder_it_cannot_record_to_before_starting(
        capsys, tmp_path, existing):
    bag = tmp_path / 'bag'
    if existing == 'file':
        bag.write_text('mine')
    else:
        bag.mkdir()
        (bag / 'notes.txt').write_text('mine')
    assert main(['up', '--record', str(bag), '--duration', '1']) == 2
    assert capsys.readouterr().err == \
        f'sus up: error: --record: {bag}: exists already and is not an empty folder\n'
    assert (bag.read_text() if existing == 'file' else (bag / 'notes.txt').read_text()) == 'mine'


@pytest.fixture
def read_only_folder(tmpfs):
    return tmpfs('read_only', 'ro,size=64k')


@pytest.mark.parametrize('verb', [['up', '--duration', '1', '--record'], ['record', '-o']])
def test_an_empty_bag_folder_that_cannot_be_written_in_is_one_line_before_the_run(
        capfd, read_only_folder, verb):
    # It passed as empty, and the recorder's first file was a traceback during the run.
    assert main([*verb, str(read_only_folder)]) == 2
    assert capfd.readouterr().err.splitlines()[-1].endswith(
        f'{read_only_folder}: cannot write in the bag folder: Read-only file system')


def test_the_verbs_that_talk_to_a_running_node_set_start_without_numba_or_numpy():
    """Beside the real-time nodes an ordinary process gets little CPU: loading numba made
    `sus switch` start 2 s later there, numpy a tenth of a second."""
    import subprocess
    import sys

    code = ('import sys; import sus.cli.switch, sus.diagnostics, sus.topics; '
            "print(sorted(m for m in ('numba', 'numpy', 'scipy', 'rclpy') if m in sys.modules))")
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.split() == ['[]']


def reported_bag(path, published, recorded, unreported=0, custom=None):
    """A bag of ``recorded`` headers on /h whose node reported ``published`` on it, and
    ``unreported`` on /u that no node reported."""
    from rosbags.typesys import Stores, get_typestore

    from sus.bag.writer import BagWriter
    from sus.topics import DIAGNOSTICS_TOPIC, PUBLISHED, status_name

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    stamp = types['builtin_interfaces/msg/Time']
    report = types['diagnostic_msgs/msg/DiagnosticArray'](
        types['std_msgs/msg/Header'](stamp(0, 0), ''),
        [types['diagnostic_msgs/msg/DiagnosticStatus'](
            0, status_name('road', PUBLISHED), '', '',
            [types['diagnostic_msgs/msg/KeyValue']('/h', str(published)),
             types['diagnostic_msgs/msg/KeyValue'](DIAGNOSTICS_TOPIC, '1')])])
    with BagWriter(path, custom=custom) as writer:
        headers = writer.add_topic('/h', 'std_msgs/msg/Header')
        other = writer.add_topic('/u', 'std_msgs/msg/Header')
        diagnostics = writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
        for topic, count in ((headers, recorded), (other, unreported)):
            for i in range(count):
                writer.write(topic, i + 1, bytes(store.serialize_cdr(
                    types['std_msgs/msg/Header'](stamp(0, i), ''), 'std_msgs/msg/Header')))
        writer.write(diagnostics, recorded + 1, bytes(store.serialize_cdr(
            report, 'diagnostic_msgs/msg/DiagnosticArray')))
    return path


def test_sus_up_says_what_its_bag_lacks_of_what_the_nodes_published(tmp_path):
    from sus.cli.up import losses

    assert losses(reported_bag(tmp_path / 'whole', 10, 10)) == ''
    short = reported_bag(tmp_path / 'short', 10, 7)
    assert losses(short) == (f'{short} lacks 3 of the 11 messages the nodes published '
                             f'(/h 3): sus bag info')


def test_sus_up_finds_a_plant_or_recorder_silent_before_the_runs_end_only():
    import time
    from types import SimpleNamespace

    from sus.cli.up import REFOUND_S, SILENCE_S, Progress

    def silent(sim_s, duration_s, deaf_s_ago=math.inf, listened_s_ago=0.0, **heard_s_ago):
        now = time.monotonic()
        progress = SimpleNamespace(plant_sim_s=sim_s, deaf=(1.0, now - deaf_s_ago),
                                   listened_s=now - listened_s_ago, heard_s={
                                       node: now - ago for node, ago in heard_s_ago.items()})
        found = Progress.silent(progress, duration_s)
        return found and (found[0], round(found[1]))

    held = SILENCE_S + 1
    assert silent(0.0, 10.0) is None   # nothing heard yet: starting
    assert silent(3.0, 10.0, plant=0.5, recorder=0.5) is None
    assert silent(3.0, 10.0, plant=held, recorder=0.5) == ('plant', held)   # held mid-run
    assert silent(3.0, 10.0, plant=0.5, recorder=held) == ('recorder', held)   # stopped
    assert silent(3.0, 0.0, plant=held) == ('plant', held)   # an endless run
    # Ended: the nodes wait for acknowledgements.
    assert silent(10.0, 10.0, plant=held, recorder=held) is None
    # sus up itself not listening a while: its nodes find it again, within their lease.
    assert silent(3.0, 10.0, REFOUND_S, plant=held + REFOUND_S) is None
    assert silent(3.0, 10.0, 1.0 + REFOUND_S + SILENCE_S, plant=held + 10) == (
        'plant', held + 10)
    # Stopped since it last listened (between its take and this check): not yet again.
    assert silent(3.0, 10.0, listened_s_ago=7.0, plant=held + 7) is None


def test_sus_up_tells_whether_the_plants_last_statuses_were_heard_after_its_own_stop():
    # "the run was not real time: 358 missed steps" of a status at 9 s, the plant's log
    # saying 473; "stopped at sim time 12.002 s" of a plant at 16.751 s.
    from types import SimpleNamespace

    from sus.cli.up import PLANT_NODE, Progress

    def heard_lately(deaf_ended_s, plant_heard_s=None):
        heard = {} if plant_heard_s is None else {PLANT_NODE: plant_heard_s}
        return Progress.heard_lately(SimpleNamespace(deaf=(3.0, deaf_ended_s), heard_s=heard))

    assert heard_lately(-math.inf, 5.0)   # never stopped
    assert not heard_lately(10.0, 5.0)   # stopped, nothing heard since
    assert heard_lately(10.0, 11.0)
    assert heard_lately(10.0)   # nothing heard at all: no status to be stale


def test_a_run_whose_plant_sent_nothing_for_begin_s_has_not_begun():
    # A road stopped as the run began: sus up said nothing for as long as it was stopped
    # (45 s), a road that never came, nothing for 3.5 min until a Ctrl-C.
    import time
    from types import SimpleNamespace

    from sus.cli.up import BEGIN_S, PLANT_NODE, Progress

    def not_begun(started_ago, heard=False, listened_again_ago=math.inf, listened_ago=0.0):
        now = time.monotonic()
        progress = SimpleNamespace(heard_s={PLANT_NODE: now} if heard else {},
                                   deaf=(3.0, now - listened_again_ago),
                                   listened_s=now - listened_ago)
        return Progress.not_begun(progress, now - started_ago)

    assert not_begun(BEGIN_S + 1)
    assert not not_begun(BEGIN_S - 1)
    assert not not_begun(BEGIN_S + 1, heard=True)
    assert not not_begun(BEGIN_S + 1, listened_again_ago=1.0)   # sus up was stopped itself
    assert not not_begun(BEGIN_S + 1, listened_ago=2.0)   # and is not listening now


def test_a_controller_in_charge_not_started_by_the_run_is_noted_once_it_leaves_the_graph():
    # Swapped in, then killed: "steps in fail-safe (the controller's)", nothing of it gone.
    from types import SimpleNamespace

    from sus.cli.up import OWNER, Progress

    counts = [0, 1, 1, 0]   # not discovered yet, seen, seen, gone

    def progress(in_charge):
        return SimpleNamespace(
            in_charge=in_charge, left='', in_charge_seen=False,
            transitions=SimpleNamespace(topic_name=f'{in_charge}/transition_event'),
            node=SimpleNamespace(count_publishers=lambda topic: counts.pop(0)))

    swapped_in = progress('/sky6')
    for left in ('', '', '', '/sky6'):
        Progress.check_in_charge(swapped_in)
        assert swapped_in.left == left
    own = progress(OWNER)   # its process's end says it
    Progress.check_in_charge(own)
    assert own.left == '' and len(counts) == 0


@pytest.mark.parametrize('verb, extra', [('play', []),
                                         ('replay-test', ['--controller', 'passive'])])
def test_play_and_replay_test_refuse_a_domain_id_dds_cannot_take(capsys, verb, extra):
    with pytest.raises(SystemExit) as stop:
        main([verb, 'bag', *extra, '--domain-id=233'])
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].endswith(
        "'233' is not a ROS domain id (0 to 232)")


def test_bag_info_exits_1_for_a_bag_that_lacks_what_the_nodes_published(tmp_path, capsys):
    assert main(['bag', 'info', str(reported_bag(tmp_path / 'whole', 10, 10))]) == 0
    assert main(['bag', 'info', str(reported_bag(tmp_path / 'short', 10, 7))]) == 1
    assert '  /h                                    10         7  lost 3' in capsys.readouterr().out


def test_what_a_short_bag_lacks_is_said_whatever_ended_the_run_unless_said_already(tmp_path):
    from sus.cli.up import unsaid_losses

    short = reported_bag(tmp_path / 'short', 10, 7)
    ended = "the plant ended (status 0) while sus up was not listening (for 11 s: stopped)"
    assert unsaid_losses(short, [ended]).startswith(f'{short} lacks 3 of the 11 messages')
    assert unsaid_losses(short, [f'the recorder ended during the run; {short} holds what '
                                 f'it wrote until then']) == ''
    assert unsaid_losses(reported_bag(tmp_path / 'whole', 10, 10), [ended]) == ''
    (tmp_path / 'empty').mkdir()
    assert unsaid_losses(tmp_path / 'empty', []) == ''


def test_a_bag_holding_more_than_was_reported_is_not_believed(tmp_path, capsys):
    # A publisher that sent no report wrote on the topic (a bystander republishing the
    # run's samples, changed): which messages are the nodes' is not known.
    from sus.cli.up import losses

    more = reported_bag(tmp_path / 'more', 7, 10)
    assert losses(more) == (f'{more}: it holds 3 messages more than the nodes reported '
                            f'publishing (/h 10 of 7), from a publisher that sent no report: '
                            f'sus bag info')
    assert main(['bag', 'info', str(more)]) == 1
    assert '3 more than reported' in capsys.readouterr().out


def test_a_run_s_bag_with_a_topic_no_node_reported_is_incomplete(tmp_path, capsys):
    # Its node killed before its report: what it published is not known.
    run = {'run_id': '20261224T000000-0a1b2c'}
    assert main(['bag', 'info', str(reported_bag(tmp_path / 'r', 10, 10, 3, run))]) == 1
    assert '/u                                     ?         3  no node reported it' in \
        capsys.readouterr().out
    # A recording of nodes of someone else's: no report expected.
    assert main(['bag', 'info', str(reported_bag(tmp_path / 'o', 10, 10, 3))]) == 0



def test_a_run_that_diverges_is_one_line(tmp_path, capsys):
    params = tmp_path / 'light.yaml'   # a 1 kg wheel at 250 Hz: the step is too long for it
    params.write_text('/**:\n  ros__parameters:\n    vehicle:\n      unsprung_mass_kg: 1.0\n'
                      '    plant:\n      rate_hz: 250.0\n      substeps: 1\n')
    from sus.config import config_dir

    assert main(['simulate', '--road', 'step', '--controller', 'passive', '--duration', '1',
                 '--vehicle', str(config_dir() / 'vehicle.yaml'), '--vehicle', str(params)]) == 2
    assert capsys.readouterr().err.startswith(
        'sus simulate: error: the run diverged at t = 0.412 s: a step too long')


@pytest.mark.parametrize('module', ['sus.cli.arguments', 'numpy', 'sus.simulation'])
def test_a_verb_interrupted_in_its_imports_ends_without_a_traceback(module):
    import signal
    import subprocess
    import sys

    # Its imports told on stderr (-X importtime); SIGINT at its default (a background job of
    # a shell script would have it ignored), sent once ``module`` is in.
    process = subprocess.Popen(
        [sys.executable, '-X', 'importtime', '-m', 'sus.cli.main', 'simulate', '--road', 'step',
         '--controller', 'passive', '--duration', '1'], stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    told = []
    for line in process.stderr:
        told.append(line)
        if line.rsplit('|', 1)[-1].strip() == module:
            process.send_signal(signal.SIGINT)
            break
    told += process.communicate(timeout=60)[1]
    # Killed by SIGINT in the imports of the verb's module, 130 in those it makes itself.
    assert process.returncode in (130, -signal.SIGINT), ''.join(told)
    assert all(line.startswith('import time:') for line in ''.join(told).splitlines()), \
        ''.join(told)


def test_laws_refuses_a_law_s_section_in_a_vehicle_file(tmp_path, capsys):
    # It was ignored: every law ran with the default gains, exit status 0.
    from sus.config import config_dir

    path = tmp_path / 'gain1k.yaml'
    path.write_text('/**:\n  ros__parameters:\n    continuous_skyhook:\n'
                    '      skyhook_gain_N_s_per_m: 1000.0\n')
    assert main(['laws', '--vehicle', str(config_dir() / 'vehicle.yaml'), '--vehicle',
                 str(path)]) == 2
    assert capsys.readouterr().err == (
        f"sus laws: error: {path}: continuous_skyhook.skyhook_gain_N_s_per_m: a parameter of "
        f"config/controllers.yaml, not of a --vehicle file: a law's gains go in --controllers\n")


def test_laws_names_the_controllers_file_that_lacks_a_law(tmp_path, capsys):
    # It said "(defaults): passive: ...", of a file the user gave instead of them.
    path = tmp_path / 'ctrl.yaml'
    path.write_text('/**:\n  ros__parameters:\n    continuous_skyhook:\n'
                    '      skyhook_gain_N_s_per_m: 1000.0\n')
    assert main(['laws', '--controllers', str(path)]) == 2
    assert capsys.readouterr().err == (f'sus laws: error: {path}: passive: missing parameter(s) '
                                       f'for passive: damping_N_s_per_m\n')
