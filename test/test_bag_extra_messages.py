"""A bag holding more messages of a topic than the nodes reported publishing on it: a
publisher that sent no report wrote there (a bystander republishing the run's samples under
their stamps, changed). Like a loss it is a defect: sus bag info exits 1, sus up's end fails
the run in one line, sus analyze refuses it (exit 2) unless --allow-damaged, and sus bench
does not score it. A report another node wrote, sent many times, is said once."""

import json

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from test_bag_defects import _joint_state

from sus.bag.published import REPORTS, DistrustedReports, check, forged_values
from sus.bag.reader import Bag
from sus.bag.topics import APPLIED, COMMAND, PLANT_TOPICS
from sus.bag.writer import BagWriter
from sus.cli.main import main
from sus.topics import (
    DIAGNOSTICS_TOPIC,
    JOINT_STATE,
    PARAMETERS,
    PUBLISHED,
    REFUSED_SETS,
    status_name,
)

STORE = get_typestore(Stores.ROS2_JAZZY)
RUN = {'run_id': '20261224T000000-0a1b2c'}
BODY = list(PLANT_TOPICS)[1]   # body/corner_state
STEPS = 2000
#: The samples the bystander republishes, changed: the run's stamps, 1000 m.
BYSTANDER = range(500, 658)


def _diagnostics(node, kind, values):
    types = STORE.types
    array = types['diagnostic_msgs/msg/DiagnosticArray'](
        types['std_msgs/msg/Header'](types['builtin_interfaces/msg/Time'](0, 0), ''),
        [types['diagnostic_msgs/msg/DiagnosticStatus'](
            0, status_name(node, kind), '', '',
            [types['diagnostic_msgs/msg/KeyValue'](k, v) for k, v in values])])
    return bytes(STORE.serialize_cdr(array, 'diagnostic_msgs/msg/DiagnosticArray'))


def _run_bag(path, bystander=(), forged=0, standby=0, set_at_run_time=(), refused=()):
    """A run's bag of the plant's topics over STEPS steps of 1 ms, with the plant's report of
    what it published; ``bystander``: the steps whose body state a publisher that sent no
    report republished with the step's stamp, 1000 m; ``forged``: that many reports of what
    road published, each written by /intruder as the recorder's status says; ``standby``:
    that many commands of a controller started by hand, which sends no report (killed);
    ``set_at_run_time``: (node, what it said) of a parameter set while the run ran, each in a
    status of the node's own (counted in its report as one /diagnostics message);
    ``refused``: the same, of a set the node refused."""
    corner = np.arange(1, 9)
    topics = [*PLANT_TOPICS, APPLIED, COMMAND]
    with BagWriter(path, custom=RUN) as writer:
        handles = {topic: writer.add_topic(topic, JOINT_STATE) for topic in topics}
        diagnostics = writer.add_topic(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray')
        for k in range(STEPS):
            x, v = 0.01 * np.sin(k / 50) * corner, 0.5 * np.cos(k / 50) * corner
            values = {topics[0]: (x, v, x * 1000), topics[1]: (x, v, []),
                      topics[2]: (0.5 * x, 0.5 * v, -x * 1e4), APPLIED: (np.ones(8), [], []),
                      COMMAND: (np.ones(8), [], [])}
            for topic, fields in values.items():
                writer.write(handles[topic], k * 1_000_000 + 1, _joint_state(
                    k, *fields, frame='passive' if topic in (APPLIED, COMMAND) else ''))
            if k < standby:
                writer.write(handles[COMMAND], k * 1_000_000 + 3,
                             _joint_state(k, np.zeros(8), [], [], frame='standby'))
            if k in bystander:
                writer.write(handles[BODY], k * 1_000_000 + 2,
                             _joint_state(k, np.full(8, 1000.0), v, []))
        end = STEPS * 1_000_000
        types = STORE.types
        said_sets = [(node, said, []) for node, said in set_at_run_time] + [
            (node, said, [types['diagnostic_msgs/msg/KeyValue'](REFUSED_SETS, '1')])
            for node, said in refused]
        for i, (node, said, values) in enumerate(said_sets):
            array = types['diagnostic_msgs/msg/DiagnosticArray'](
                types['std_msgs/msg/Header'](types['builtin_interfaces/msg/Time'](0, 0), ''),
                [types['diagnostic_msgs/msg/DiagnosticStatus'](
                    1, status_name(node, PARAMETERS), said, node, values)])
            writer.write(diagnostics, end // 2 + i, bytes(STORE.serialize_cdr(
                array, 'diagnostic_msgs/msg/DiagnosticArray')))
        writer.write(diagnostics, end, _diagnostics(
            'plant', PUBLISHED, [(topic, str(STEPS)) for topic in sorted(topics)]
            + [(DIAGNOSTICS_TOPIC, str(1 + len(said_sets)))]))
        sent = [end + 1 + i for i in range(forged)]
        for sent_ns in sent:
            writer.write(diagnostics, sent_ns, _diagnostics(
                'road', PUBLISHED, [('/road', '5'), (DIAGNOSTICS_TOPIC, '1')]))
        if forged:
            writer.write(diagnostics, end + 1 + forged, _diagnostics(
                'recorder', REPORTS, forged_values(
                    [(status_name('road', PUBLISHED), s, '/intruder') for s in sent])))
    return path


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    folder = tmp_path_factory.mktemp('bags')
    return {'whole': _run_bag(folder / 'whole'),
            'bystander': _run_bag(folder / 'bystander', BYSTANDER)}


def _one_line(text):
    assert text.count('\n') == 1, text
    return text


def test_check_finds_the_messages_more_than_reported(bags):
    assert check(Bag(bags['whole'])).complete
    with pytest.raises(DistrustedReports) as raised:
        check(Bag(bags['bystander']))
    result = raised.value.check
    assert [(c.topic, c.published, c.recorded) for c in result.extra] == [
        (BODY, STEPS, STEPS + len(BYSTANDER))]
    assert not result.lost and not result.complete
    assert '\n' not in str(raised.value)


def test_sus_up_fails_its_run_in_one_line(bags):
    from sus.cli.up import losses

    assert losses(bags['whole']) == ''
    assert losses(bags['bystander']) == (
        f'{bags["bystander"]}: it holds {len(BYSTANDER)} messages more than the nodes '
        f'reported publishing ({BODY} {STEPS + len(BYSTANDER)} of {STEPS}), from a '
        f'publisher that sent no report: sus bag info')


def test_bag_info_exits_1_saying_it(bags, capsys):
    assert main(['bag', 'info', str(bags['whole'])]) == 0
    capsys.readouterr()
    assert main(['bag', 'info', str(bags['bystander'])]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert f'  {BODY:<30} {STEPS:>9} {STEPS + len(BYSTANDER):>9}  {len(BYSTANDER)} more ' \
           f'than reported (a publisher that sent no report)' in lines


def test_analyze_refuses_it_in_one_line_unless_allowed(bags, capsys):
    assert main(['analyze', '--json', str(bags['whole'])]) == 0
    (metrics,) = json.loads(capsys.readouterr().out).values()
    assert max(m['peak_body_displacement_m'] for m in metrics.values()) < 1.0
    assert main(['analyze', '--json', str(bags['bystander'])]) == 2
    captured = capsys.readouterr()
    assert not captured.out
    err = _one_line(captured.err)
    assert err.startswith(f'sus analyze: error: {bags["bystander"]}: it holds '
                          f'{len(BYSTANDER)} messages more than the nodes reported'), err
    assert '--allow-damaged' in err
    # Asked for: analysed as it is, with a warning.
    assert main(['analyze', '--json', '--allow-damaged', str(bags['bystander'])]) == 0
    captured = capsys.readouterr()
    assert 'sus analyze: warning: ' in captured.err and 'more than the nodes' in captured.err
    assert json.loads(captured.out)


def test_bench_does_not_score_it(bags):
    from sus.bench.run import Outcome, _read_bag
    from sus.bench.score import score

    whole = Outcome('s', bags['whole'], 'lockstep', 1.0, [])
    _read_bag(whole, (STEPS - 1) / 1000)
    assert whole.recording is not None and not whole.problems, whole.problems
    outcome = Outcome('s', bags['bystander'], 'lockstep', 1.0, [])
    _read_bag(outcome, (STEPS - 1) / 1000)
    assert outcome.recording is None
    assert outcome.problems == [
        f'no usable recording: {bags["bystander"]}: it holds {len(BYSTANDER)} messages more '
        f'than the nodes reported publishing ({BODY} {STEPS + len(BYSTANDER)} of {STEPS}), '
        f'from a publisher that sent no report']
    scored = score(outcome, {}, {})
    assert not scored.passed
    assert 'cg_acceleration_rms_m_per_s2' not in scored.values


def test_a_report_another_node_wrote_many_times_is_said_once(tmp_path, capsys):
    from sus.cli.up import losses

    path = _run_bag(tmp_path / 'forged', forged=3)
    said = losses(path)
    assert said == (f'{path}: 3 reports of what road published were written by /intruder, '
                    f'not by road; taken as no report: sus bag info')
    assert main(['bag', 'info', str(path)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert [line for line in lines if line.startswith('not believed')] == [
        'not believed, taken as no report: 3 reports of what road published were written '
        'by /intruder, not by road']


def test_commands_of_a_controller_that_sent_no_report_are_no_defect(tmp_path):
    # A controller started by hand and swapped in reports only as it ends: killed, never.
    result = check(Bag(_run_bag(tmp_path / 'standby', standby=300)))
    assert result.complete and result.extra == []
    assert [(c.topic, c.published, c.recorded) for c in result.counts
            if c.topic == COMMAND] == [(COMMAND, STEPS, STEPS + 300)]


def test_a_parameter_set_at_run_time_is_said_by_bag_info_and_analyze(tmp_path, capsys):
    # The run's description keeps the start value; only the node's status says the change.
    said = 'pitch_mode.amplitude_m set at run time: 0.05 -> 0.06'
    bag = _run_bag(tmp_path / 'set', set_at_run_time=[('plant', said)])
    result = check(Bag(bag))
    assert result.complete and result.set_at_run_time == [f'plant: {said}']
    assert main(['bag', 'info', str(bag)]) == 0
    assert f'plant: {said}' in capsys.readouterr().out.splitlines()
    assert main(['analyze', '--json', str(bag)]) == 0
    assert f'sus analyze: warning: {bag}: plant: {said} (the run description gives the value ' \
           f'it started with)' in capsys.readouterr().err.splitlines()


def test_bench_fails_a_run_whose_parameters_were_set_while_it_ran(tmp_path):
    from sus.bench.run import Outcome, _read_bag

    said = 'continuous_skyhook.skyhook_gain_N_s_per_m set at run time: 2500.0 -> 1e6'
    bag = _run_bag(tmp_path / 'set', set_at_run_time=[('controller', said)])
    outcome = Outcome('s', bag, 'lockstep', 1.0, [])
    _read_bag(outcome, (STEPS - 1) / 1000)
    assert outcome.problems == [f'parameters were set while it ran (controller: {said}): the '
                                f"figures are not those of the suite's parameters"]


def test_a_set_refused_at_run_time_is_said_by_bag_info_and_fails_no_bench(tmp_path, capsys):
    from sus.bench.run import Outcome, _read_bag

    said = 'refused a set of fail_safe_current_A to 5.0: Trying to set a read-only parameter'
    bag = _run_bag(tmp_path / 'refused', refused=[('plant', said)])
    result = check(Bag(bag))
    assert result.complete and result.set_at_run_time == []
    assert result.refused_at_run_time == [f'plant: {said}']
    assert main(['bag', 'info', str(bag)]) == 0
    assert f'plant: {said}' in capsys.readouterr().out.splitlines()
    outcome = Outcome('s', bag, 'lockstep', 1.0, [])
    _read_bag(outcome, (STEPS - 1) / 1000)
    assert outcome.problems == []   # nothing changed
