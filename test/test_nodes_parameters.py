"""Bad parameters: refused at start-up with one line naming key and file, and at run time."""

import re
import time

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters


def error_lines(process):
    return [line for line in process.output().splitlines() if 'error' in line]


def test_bad_value_on_the_command_line(start_node):
    plant = start_node('plant', 132, '-p', 'vehicle.sprung_mass_kg:=-5.0')
    assert plant.wait(30.0) == 2
    [line] = error_lines(plant)
    assert line.startswith('plant: error: (command line): vehicle.sprung_mass_kg')


def test_bad_value_in_a_params_file(start_node, tmp_path):
    params = tmp_path / 'controllers.yaml'
    params.write_text('/**:\n  ros__parameters:\n    onoff_skyhook:\n'
                      '      damping_high_N_s_per_m: 1000.0\n')   # below damping_low
    controller = start_node('controller', 133, '--params-file', str(params),
                            '-p', 'law:=onoff_skyhook')
    assert controller.wait(30.0) == 2
    [line] = error_lines(controller)
    assert f'{params}: onoff_skyhook.damping_high_N_s_per_m' in line, line


def test_a_law_designed_on_the_vehicle_checks_the_vehicle_and_its_weights(start_node):
    vehicle = start_node('controller', 197, '-p', 'law:=lqr',
                         '-p', 'vehicle.sprung_mass_kg:=-5.0')
    weight = start_node('controller', 197, '-p', 'law:=lqr', '-p', 'lqr.force_scale_N:=0.0')
    for process, key in ((vehicle, 'vehicle.sprung_mass_kg'), (weight, 'lqr.force_scale_N')):
        assert process.wait(30.0) == 2
        [line] = error_lines(process)
        assert line.startswith(f'controller: error: (command line): {key}'), line


def test_unknown_names(start_node):
    controller = start_node('controller', 134, '-p', 'law:=sky')
    road = start_node('road', 134, '-p', 'profile:=moon')
    plant = start_node('plant', 134, '-p', 'mode:=fast')
    for process, key in ((controller, 'law'), (road, 'profile'), (plant, 'mode')):
        assert process.wait(30.0) == 2
        [line] = error_lines(process)
        assert f'(command line): {key}: must be one of' in line, line


def test_run_time_changes_are_checked_and_said(start_node, recorder):
    from diagnostic_msgs.msg import DiagnosticArray

    from sus.topics import DIAGNOSTICS_TOPIC, PARAMETERS, status_name

    controller = start_node('controller', 135, '-p', 'law:=continuous_skyhook')
    probe = recorder(135, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    client = probe.node.create_client(SetParameters, '/controller/set_parameters')

    def set_parameter(name, value):
        """Sent again while unanswered, as setting a value twice is setting it once."""
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        answer = probe.call(client, request, timeout=1.0, attempts=30)
        assert answer is not None, f'no answer to setting {name}'
        return answer.results[0]

    assert client.wait_for_service(timeout_sec=30.0)
    negative = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0)
    result = set_parameter('continuous_skyhook.skyhook_gain_N_s_per_m', negative)
    assert not result.successful
    assert 'skyhook_gain_N_s_per_m' in result.reason
    result = set_parameter('continuous_skyhook.damping_max_N_s_per_m', ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=1000.0))   # below damping_min
    assert not result.successful and 'damping_min' in result.reason, result.reason
    # Named as the set it came from, not as the file that holds another value.
    assert result.reason.startswith('(parameter set): continuous_skyhook.'), result.reason
    result = set_parameter('law', ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                 string_value='passive'))
    assert not result.successful and 'read-only' in result.reason
    result = set_parameter('continuous_skyhook.skyhook_gain_N_s_per_m', ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=30000.0))
    assert result.successful, result.reason
    # Said where it is made: a bystander's `ros2 param set` left no trace.
    said = (r'\[WARN\] .*continuous_skyhook.skyhook_gain_N_s_per_m set at run time: '
            r'[\d.]+ -> 30000.0')
    end = time.monotonic() + 10.0
    while not re.search(said, controller.output()) and time.monotonic() < end:
        time.sleep(0.1)
    assert re.search(said, controller.output()), controller.output()
    # And on /diagnostics, so in a recorded run's bag (its description keeps the start value).
    name = status_name('controller', PARAMETERS)
    assert probe.spin_until(lambda: any(
        status.name == name for message in probe.messages(DIAGNOSTICS_TOPIC)
        for status in message.status), 10.0), 'no parameters status'
    result = set_parameter('use_sim_time', ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                          bool_value=True))
    assert not result.successful and 'fixed for the run' in result.reason, result.reason


def test_a_road_height_out_of_range_is_refused_at_run_time(start_node, recorder):
    # A stray `ros2 param set` once gave a 1000 m pitch mode: the plant integrated it.
    start_node('road', 135, '-p', 'profile:=pitch_mode')
    probe = recorder(135, {})
    client = probe.node.create_client(SetParameters, '/road/set_parameters')
    assert client.wait_for_service(timeout_sec=30.0)

    def set_amplitude(value):
        request = SetParameters.Request(parameters=[Parameter(
            name='pitch_mode.amplitude_m', value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        answer = probe.call(client, request, timeout=1.0, attempts=30)
        assert answer is not None, 'no answer from the road'
        return answer.results[0]

    refused = set_amplitude(1000.0)
    assert not refused.successful and 'amplitude_m' in refused.reason, refused.reason
    assert set_amplitude(0.02).successful


def test_wrong_type_in_a_params_file(start_node, tmp_path):
    params = tmp_path / 'vehicle.yaml'
    params.write_text('/**:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: heavy\n')
    plant = start_node('plant', 136, '--params-file', str(params))
    assert plant.wait(30.0) == 2
    [line] = error_lines(plant)
    assert f'{params}: vehicle.sprung_mass_kg' in line and 'DOUBLE' in line, line


def test_missing_key_and_out_of_range_values(start_node):
    road = start_node('road', 141, '-p', 'profile:=csv')   # csv.path has no default
    plant = start_node('plant', 141, '-p', 'fail_safe_current_A:=3.0')   # above 2 A
    controller = start_node('controller', 141, '-p', 'handover:=fast')
    for process, key in ((road, 'csv.path'), (plant, 'fail_safe_current_A'),
                         (controller, 'handover')):
        assert process.wait(30.0) == 2
        [line] = error_lines(process)
        assert f': {key}: ' in line, line


def test_a_section_rcl_gives_the_node_by_a_wildcard_is_checked_and_named(start_node, tmp_path):
    # /* is every node of the root namespace, /**/plant every plant (rclpy's matching).
    typo = tmp_path / 'typo.yaml'
    typo.write_text("'/*':\n  ros__parameters:\n    watchdog_timeout_step: 3\n")
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/plant:\n  ros__parameters:\n    vehicle:\n      sprung_mass_kg: -5.0\n')
    misspelt = start_node('plant', 115, '--params-file', str(typo))
    out_of_range = start_node('plant', 116, '--params-file', str(bad))
    assert misspelt.wait(30.0) == 2
    assert error_lines(misspelt) == [f'plant: error: {typo}: watchdog_timeout_step: unknown '
                                     f'parameter']
    assert out_of_range.wait(30.0) == 2
    [line] = error_lines(out_of_range)
    assert line.startswith(f'plant: error: {bad}: vehicle.sprung_mass_kg: '), line


def test_a_renamed_node_has_the_sections_of_its_new_name_checked_and_named(start_node, tmp_path):
    # A second controller (sus switch's use): rcl gives /shadow's section to it alone.
    typo = tmp_path / 'typo.yaml'
    typo.write_text('/shadow:\n  ros__parameters:\n    skyhook_gain_N_s_per_mm: 1.0\n')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/lab/shadow:\n  ros__parameters:\n    law: not_a_law\n')
    misspelt = start_node('controller', 115, '--params-file', str(typo), '-r', '__node:=shadow')
    out_of_range = start_node('controller', 116, '--params-file', str(bad),
                              '-r', '__node:=shadow', '-r', '__ns:=/lab')
    assert misspelt.wait(30.0) == 2
    assert error_lines(misspelt) == [f'controller: error: {typo}: skyhook_gain_N_s_per_mm: '
                                     f'unknown parameter']
    assert out_of_range.wait(30.0) == 2
    [line] = error_lines(out_of_range)
    assert line.startswith(f'controller: error: {bad}: law: '), line


def test_a_domain_id_past_the_last_is_one_line(start_node):
    # Fast DDS's own "[RTPS Error] Calculated port number is too high" twice, status 1.
    for node in ('plant', 'controller', 'road', 'recorder'):
        process = start_node(node, 233)
        assert process.wait(30.0) == 2, process.output()
        assert process.output() == f"{node}: error: ROS_DOMAIN_ID (the environment): '233' " \
                                   'is not a ROS domain id (0 to 232)\n'


def test_refused_sets_are_said_at_most_once_a_second(start_node, recorder):
    # A hostile pass's sets (read-only, wrong type, unknown) were refused, their reason told
    # to the caller alone: nothing in the log, on /diagnostics or in the bag.
    from diagnostic_msgs.msg import DiagnosticArray

    from sus.topics import DIAGNOSTICS_TOPIC, PARAMETERS, status_name

    plant = start_node('plant', 135)
    probe = recorder(135, {DIAGNOSTICS_TOPIC: DiagnosticArray})
    client = probe.node.create_client(SetParameters, '/plant/set_parameters')
    assert client.wait_for_service(timeout_sec=30.0)

    def refuse(name, value):
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        answer = probe.call(client, request, timeout=1.0, attempts=30)
        assert answer is not None, f'no answer to setting {name}'
        assert not answer.results[0].successful, name

    double = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=5.0)
    refuse('fail_safe_current_A', double)
    said = r'\[WARN\] .*refused a set of fail_safe_current_A to 5.0: .*read-only'
    end = time.monotonic() + 10.0
    while not re.search(said, plant.output()) and time.monotonic() < end:
        time.sleep(0.1)
    assert re.search(said, plant.output()), plant.output()
    flood = [('watchdog_timeout_steps', ParameterValue(
                 type=ParameterType.PARAMETER_INTEGER, integer_value=7)),
             ('mode', ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='abc')),
             ('duration_s', ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                           integer_value=1)),
             ('no_such_parameter', double)]
    started = time.monotonic()
    for _ in range(15):
        for name, value in flood:
            refuse(name, value)
    flood_s = time.monotonic() - started
    sent = 1 + 15 * len(flood)
    name = status_name('plant', PARAMETERS)

    def counted():
        """The refused sets the plant's last ``parameters`` status counts."""
        counts = [int(pair.value) for message in probe.messages(DIAGNOSTICS_TOPIC)
                  for status in message.status if status.name == name
                  for pair in status.values if pair.key == 'refused sets']
        return max(counts, default=0)

    def lines():
        return [line for line in plant.output().splitlines() if 'refused a set of' in line]

    def logged():
        """The refused sets the lines say: each its own, and those it says were not logged."""
        return sum(1 + int(re.search(r'\((\d+) more not logged\)', line)[1])
                   if 'not logged' in line else 1 for line in lines())

    # The last ones are said, with their count, when the second they fell in ends.
    assert probe.spin_until(lambda: counted() >= sent and logged() == counted(), 10.0), \
        (counted(), sent, plant.output())
    assert len(lines()) <= flood_s + 3, plant.output()
    assert all(line.startswith('[WARN]') for line in lines()), plant.output()
    # Not the key of a parameter: the keys of the status say a set that was made.
    assert {pair.key for message in probe.messages(DIAGNOSTICS_TOPIC)
            for status in message.status if status.name == name
            for pair in status.values} == {'refused sets'}
