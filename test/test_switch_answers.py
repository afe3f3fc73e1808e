"""``sus switch`` against services that drop answers, as a service does to a client whose
reply reader it has not matched yet: state queries are sent again, transitions are not; and
its clients, made ahead of a swap.
"""

import time
from dataclasses import replace

import pytest
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.task import Future

from sus.cli import switch
from sus.cli.switch import Switcher


class DroppingService:
    """A service client whose requests get ``answers`` in turn (None: the answer is lost)."""

    def __init__(self, answers):
        self.answers = list(answers)
        self.requests = []

    def service_is_ready(self):
        return True

    def call_async(self, request):
        self.requests.append(request)
        future = Future()
        answer = self.answers.pop(0)
        if answer is not None:
            future.set_result(answer)
        return future

    def remove_pending_request(self, future):
        pass


class Services:
    """The node and executor a Switcher uses, with ``services`` for clients, and
    ``graph`` ([(service name, [types])]) for the services on the graph."""

    def __init__(self, services, graph=()):
        self.services = services
        self.graph = list(graph)
        self.made = []
        self.destroyed = []

    def create_client(self, kind, name):
        self.made.append(name)
        return self.services.get(name) or DroppingService([])

    def destroy_client(self, client):
        self.destroyed.append(client)

    def get_service_names_and_types(self):
        return self.graph

    def create_subscription(self, *args):
        pass

    def spin_once(self, timeout_sec):
        pass


def state(label):
    return GetState.Response(current_state=State(label=label))


def switcher(monkeypatch, get_state, change_state):
    monkeypatch.setattr(switch, 'ASK_AGAIN_S', 0.01)
    monkeypatch.setattr(switch, 'TRANSITION_ANSWER_S', 0.01)
    services = Services({'/c/get_state': get_state, '/c/change_state': change_state})
    return Switcher(services, services, timeout_s=1.0)


def test_a_lost_state_answer_is_asked_again(monkeypatch):
    get_state = DroppingService([None, None, state('inactive')])
    assert switcher(monkeypatch, get_state, DroppingService([])).state('/c') == 'inactive'
    assert len(get_state.requests) == 3


def test_a_lost_transition_answer_is_read_from_the_state_reached(monkeypatch):
    change_state = DroppingService([None])
    get_state = DroppingService([None, state('active')])
    switcher(monkeypatch, get_state, change_state).transition(
        '/c', Transition.TRANSITION_ACTIVATE, 'active')
    assert len(change_state.requests) == 1   # not sent twice


def test_a_lost_transition_answer_and_the_state_not_reached_is_a_refusal(monkeypatch):
    change_state = DroppingService([None])
    get_state = DroppingService([state('inactive')])
    with pytest.raises(RuntimeError, match='refused'):
        switcher(monkeypatch, get_state, change_state).transition(
            '/c', Transition.TRANSITION_ACTIVATE, 'active')
    assert len(change_state.requests) == 1


def test_a_refused_transition_is_reported(monkeypatch):
    change_state = DroppingService([ChangeState.Response(success=False)])
    with pytest.raises(RuntimeError, match='refused'):
        switcher(monkeypatch, DroppingService([]), change_state).transition(
            '/c', Transition.TRANSITION_ACTIVATE, 'active')


def test_no_answer_at_all_ends_at_the_timeout(monkeypatch):
    get_state = DroppingService([None] * 1000)
    with pytest.raises(RuntimeError, match='no answer within 1 s'):
        switcher(monkeypatch, get_state, DroppingService([])).state('/c')


def test_clients_are_made_ahead_for_lifecycle_nodes_and_plants_only():
    lifecycle = ['lifecycle_msgs/srv/ChangeState']
    graph = [('/c/change_state', lifecycle), ('/c/get_state', ['lifecycle_msgs/srv/GetState']),
             ('/ns/plant/set_parameters', ['rcl_interfaces/srv/SetParameters']),
             ('/road/set_parameters', ['rcl_interfaces/srv/SetParameters']),
             ('/fake/change_state', ['std_srvs/srv/Trigger'])]
    services = Services({name: DroppingService([]) for name in (
        '/c/get_state', '/c/change_state', '/ns/plant/set_parameters')}, graph)
    switcher = Switcher(services, services, timeout_s=1.0)
    switcher.plants['plant'] = None   # a plant that reports on /diagnostics
    switcher.prepare()
    switcher.prepare()
    assert sorted(services.made) == ['/c/change_state', '/c/get_state',
                                     '/ns/plant/set_parameters']
    switcher.connect('/c')
    switcher.connect('/ns/plant', switch.PLANT_SERVICES)
    assert len(services.made) == 3   # the clients made ahead, not new ones
    # A node that left: its clients go, the others stay.
    services.graph = graph[2:]
    switcher.prepare()
    assert services.destroyed == [services.services['/c/get_state'],
                                  services.services['/c/change_state']]
    assert sorted(switcher.clients) == [('/ns/plant', 'set_parameters')]


def test_a_graph_flooded_with_lifecycle_nodes_gets_clients_for_a_few_only(monkeypatch):
    monkeypatch.setattr(switch, 'PREPARED_NODES_MAX', 4)
    services = Services({}, [(f'/stray_{n:04d}/change_state', [switch.CHANGE_STATE_TYPE])
                             for n in range(1000)])
    Switcher(services, services, timeout_s=1.0).prepare()
    assert len(services.made) == 4 * len(switch.LIFECYCLE_SERVICES)


class SwitchedAlready:
    """A Switcher stand-in whose plant follows ``following``, owned by it: a swap to it
    changes nothing, so the plant reports none."""

    def __init__(self, following):
        from sus.topics import OK, ControllerStatus

        self.plants = {'plant': ControllerStatus('plant', OK, '', controller=following,
                                                 owner=following, swaps=0)}
        self.waited = False
        self.silent = {}   # every node answered

    def switch(self, target, outgoing, topic):
        return []

    def spin_until(self, done, timeout_s=None):
        self.waited = True
        return done()

    def swap_to(self, target, since):
        return None


def test_a_switch_to_the_controller_in_charge_says_so_and_succeeds():
    status, out, err = switch.carry_out(SwitchedAlready('/controller'), 'controller')
    assert (status, out, err) == (
        0, ['sus switch: /controller active', 'plant: follows /controller already'], [])


def test_a_switch_to_the_controller_followed_but_not_owning_says_so_and_succeeds():
    switcher = SwitchedAlready('/controller')
    switcher.plants['plant'] = replace(switcher.plants['plant'], owner='/bogus')
    status, out, _ = switch.carry_out(switcher, 'controller')
    assert status == 0 and out[-1] == 'plant: follows /controller already'


def test_a_switch_the_plant_does_not_report_is_a_failure():
    switcher = SwitchedAlready('/controller')
    status, _, err = switch.carry_out(switcher, 'other')
    assert status == 1 and switcher.waited
    assert err == ['sus switch: error: no plant reported a swap to /other within 4 s']


def test_a_name_that_is_none_is_one_whole_line():
    from rclpy.exceptions import InvalidServiceNameException

    class Refusing(SwitchedAlready):
        def switch(self, target, outgoing, topic):
            raise InvalidServiceNameException('/../x/get_state', 'must not contain ..', 4)

    status, _, err = switch.carry_out(Refusing('/controller'), 'x')   # rclpy refuses it
    assert status == 1 and len(err) == 1
    assert err[0].startswith('sus switch: error: Invalid service name') and err[0].endswith(
        "'/../x/get_state'"), err


class Hung(DroppingService):
    """A service of a node that is stopped (SIGSTOP): asked, it never answers."""

    def __init__(self, calls, name):
        super().__init__([])
        self.calls, self.name = calls, name

    def call_async(self, request):
        self.calls.append(self.name)
        return Future()


class Plant(DroppingService):
    """The plant's set_parameters: takes the owner, and reports the swap to it at once, as a
    plant does once the new owner commands."""

    def __init__(self, calls, plants):
        super().__init__([])
        self.calls, self.plants = calls, plants

    def call_async(self, request):
        from rcl_interfaces.msg import SetParametersResult
        from rcl_interfaces.srv import SetParameters

        self.calls.append('/plant/set_parameters')
        owner = request.parameters[0].value.string_value
        status = self.plants['plant']
        self.plants['plant'] = replace(status, controller=owner, owner=owner, swaps=1,
                                       last_swap=f'{status.controller} -> {owner} at step 9, '
                                                 'gap 0 steps')
        future = Future()
        future.set_result(SetParameters.Response(results=[SetParametersResult(
            successful=True)]))
        return future


class Info:
    def __init__(self, name):
        self.node_namespace, _, self.node_name = name.rpartition('/')
        self.node_namespace = self.node_namespace or '/'


class RunningGraph(Services):
    """A plant following /a, which hangs (SIGSTOP) and is still on the graph, and /b,
    inactive, which answers; ``calls`` lists the services called, in order."""

    def __init__(self, plants):
        self.calls = []
        types = {'get_state': 'lifecycle_msgs/srv/GetState',
                 'change_state': switch.CHANGE_STATE_TYPE}
        super().__init__({
            '/a/get_state': Hung(self.calls, '/a/get_state'),
            '/a/change_state': Hung(self.calls, '/a/change_state'),
            '/b/get_state': DroppingService([state('inactive'), state('active')]),
            '/b/change_state': DroppingService([ChangeState.Response(success=True)]),
            '/plant/set_parameters': Plant(self.calls, plants),
        }, [(f'/{node}/{service}', [kind]) for node in 'ab' for service, kind in types.items()])

    def get_subscriptions_info_by_topic(self, topic):
        return [Info('/plant')]

    def get_publishers_info_by_topic(self, topic):
        return [Info('/a'), Info('/b')]

    def get_node_names_and_namespaces(self):
        return [('a', '/'), ('b', '/'), ('plant', '/')]


def switcher_of(graph_type, controller, timeout_s=1.0):
    """(graph, a Switcher on it) of ``graph_type`` whose plant follows and is owned by
    ``controller``."""
    from sus.topics import OK, ControllerStatus

    plants = {'plant': ControllerStatus('plant', OK, '', controller=controller,
                                        owner=controller, swaps=0)}
    graph = graph_type(plants)
    switcher = Switcher(graph, graph, timeout_s=timeout_s)
    switcher.plants.update(plants)
    graph.services['/plant/set_parameters'].plants = switcher.plants
    return graph, switcher


def test_a_hung_owner_is_handed_over_from_first_and_named_in_one_line(monkeypatch):
    """The target gets the dampers before the others are asked anything; the hung one is
    waited for OTHERS_ANSWER_S, not the timeout, and said to be left as it was."""
    import time

    monkeypatch.setattr(switch, 'DISCOVERY_SETTLE_S', 0.0)
    graph, switcher = switcher_of(RunningGraph, '/a', timeout_s=5.0)
    started = time.monotonic()
    status, out, err = switch.carry_out(switcher, 'b')
    took_s = time.monotonic() - started
    assert (status, err) == (0, []), err
    assert out == ['sus switch: /b active', '/a: no answer to get_state, left as it was',
                   'plant: swap /a -> /b at step 9, gap 0 steps']
    assert graph.calls[0] == '/plant/set_parameters' and '/a/change_state' not in graph.calls
    assert switch.OTHERS_ANSWER_S <= took_s < switcher.timeout_s / 2, took_s


class FollowingB(RunningGraph):
    """The plant following /b, active; /c inactive; /road, a node with no lifecycle
    services."""

    def __init__(self, plants):
        super().__init__(plants)
        self.services['/b/get_state'] = DroppingService([state('active')] * 5)
        self.services['/c/get_state'] = DroppingService([state('inactive')] * 5)
        self.graph += [('/c/get_state', ['lifecycle_msgs/srv/GetState']),
                       ('/c/change_state', [switch.CHANGE_STATE_TYPE])]

    def get_node_names_and_namespaces(self):
        return [*super().get_node_names_and_namespaces(), ('c', '/'), ('road', '/')]


@pytest.mark.parametrize('target, outgoing', [('b', ['road']), ('road', None)])
def test_a_node_without_lifecycle_services_is_refused_before_anything_is_switched(target,
                                                                                  outgoing):
    # --from road: "/road: no answer to get_state, left as it was", exit 0; --to road: the
    # timeout, 11-13 s.
    graph, switcher = switcher_of(FollowingB, '/b')
    assert switch.carry_out(switcher, target, outgoing) == (
        1, [], ['sus switch: error: /road has no lifecycle services, not a controller: '
                'nothing switched'])
    assert graph.calls == []


def test_a_switch_from_an_inactive_one_to_the_one_followed_changes_nothing_and_succeeds():
    # "no plant reported a swap to /b within 4 s ...; /c left active", exit 1.
    graph, switcher = switcher_of(FollowingB, '/b')
    assert switch.carry_out(switcher, 'b', ['c']) == (
        0, ['sus switch: /b active', 'plant: follows /b already'], [])


@pytest.mark.parametrize('target, outgoing', [('b', ['plant']), ('/plant', None)])
def test_a_plant_named_as_a_controller_is_refused_before_anything_is_switched(target,
                                                                              outgoing):
    graph, switcher = switcher_of(RunningGraph, '/a')
    assert switch.carry_out(switcher, target, outgoing) == (
        1, [], ['sus switch: error: /plant is a plant, not a controller: nothing switched'])
    assert graph.calls == []


@pytest.mark.parametrize('target, outgoing, problem', [
    ('', None, '--to: the node name is empty'),
    ('/ns/', None, '--to /ns/: names no node (nothing after its last /)'),
    ('b', ['a', ''], '--from: the node name is empty'),
    ('a//b', None, '--to a//b: names no node (a / repeated)'),
    ('other', ['/other'], '--from other: the controller switched to, not from'),
    ('/ns/1a', None, '--to /ns/1a: names no node (node name must not start with a number)'),
    ('b', ['a-c'], "--from a-c: names no node (node name must not contain characters other "
                   "than alphanumerics or '_')"),
])
def test_a_name_naming_no_node_is_said_so_in_one_line(target, outgoing, problem):
    """rclpy said of an empty one: must not contain repeated '/': '//get_state'."""
    switcher = SwitchedAlready('/controller')
    assert switch.carry_out(switcher, target, outgoing) == (
        1, [], [f'sus switch: error: {problem}'])
    assert not switcher.waited


def test_sus_switch_to_an_empty_name_exits_at_once(capsys):
    from sus.cli.main import main

    # Domain 216: where the switch would look (it does not, at once refused).
    assert main(['switch', '--to', '', '--domain-id', '216', '--realtime-priority', '0']) == 1
    assert capsys.readouterr().err == 'sus switch: error: --to: the node name is empty\n'


def test_a_switch_is_cut_short_at_once_when_its_run_ends(monkeypatch):
    # In the last second of a run it waited 10 s for the plant's services, holding the end.
    services = Services({'/c/get_state': DroppingService([None] * 1000)})
    why = []
    cut = Switcher(services, services, timeout_s=10.0, interrupted=lambda: ''.join(why))
    why.append('the plant ended')
    started = time.monotonic()
    with pytest.raises(RuntimeError, match='^the plant ended: the switch was cut short$'):
        cut.state('/c')
    assert time.monotonic() - started < 1.0


class DyingPlant(Plant):
    """The plant's set_parameters: takes the owner; /b, once taken up, stops commanding at
    once (killed as it began), and the plant reports its fail-safe; handed back, /a."""

    def call_async(self, request):
        future = super().call_async(request)
        status = self.plants['plant']
        if status.owner == '/b':
            self.plants['plant'] = replace(status, fail_safe='engaged',
                                           fail_safe_since_step=12)
        else:
            self.plants['plant'] = replace(status, fail_safe='off')
        return future


class BDies(RunningGraph):
    """The plant following /a, active and answering; /b inactive, which dies once the
    plant takes it up."""

    def __init__(self, plants):
        super().__init__(plants)
        self.services['/a/get_state'] = DroppingService([state('active')] * 5)
        self.services['/a/change_state'] = Hung(self.calls, '/a/change_state')
        self.services['/plant/set_parameters'] = DyingPlant(self.calls, plants)


def test_a_controller_that_stops_commanding_once_taken_up_is_undone(monkeypatch):
    # "/b active, /a inactive", "swap /a -> /b", exit 0: the plant in fail-safe for the
    # rest of the run.
    monkeypatch.setattr(switch, 'DISCOVERY_SETTLE_S', 0.0)
    graph, switcher = switcher_of(BDies, '/a')
    status, out, err = switch.carry_out(switcher, 'b')
    assert (status, out) == (1, []), out
    assert err == ['sus switch: error: /b stopped commanding once plant had taken it up '
                   '(its fail-safe since step 12): the dampers handed back to /a; /a left '
                   'active']
    assert '/a/change_state' not in graph.calls   # never deactivated
    assert switcher.plants['plant'].owner == '/a'


class Stopped(DroppingService):
    """A service of a node stopped before it could answer this client's discovery."""

    def service_is_ready(self):
        return False


def test_a_node_whose_services_are_listed_but_never_ready_is_said_to_not_answer():
    # "no get_state, change_state service of /sky4 within 10 s": the services were there.
    services = {'/sky4/get_state': Stopped([]), '/sky4/change_state': Stopped([])}
    listed = [('/sky4/get_state', ['lifecycle_msgs/srv/GetState']),
              ('/sky4/change_state', [switch.CHANGE_STATE_TYPE])]
    graph = Services(services, listed)
    with pytest.raises(RuntimeError) as stopped:
        Switcher(graph, graph, timeout_s=0.1).connect('/sky4')
    assert str(stopped.value) == (
        '/sky4 did not answer within 0.1 s: its get_state, change_state services are on the '
        'graph, but not its answers to their discovery (stopped, or hung)')
    unlisted = Services(services)
    with pytest.raises(RuntimeError) as absent:
        Switcher(unlisted, unlisted, timeout_s=0.1).connect('/sky4')
    assert str(absent.value) == 'no get_state, change_state service of /sky4 within 0.1 s'


class HungUnseen(RunningGraph):
    """/a hung (SIGSTOP) before this participant joined: never discovered, its services
    listed only by our own clients; the plant still names it."""

    def get_node_names_and_namespaces(self):
        return [('b', '/'), ('plant', '/')]


def test_a_hung_controller_the_graph_does_not_show_but_the_plant_names_is_not_absent():
    graph, switcher = switcher_of(HungUnseen, '/a')
    status, out, err = switch.carry_out(switcher, 'b', ['a'])
    assert (status, err) == (0, []), err
    assert out[:2] == ['sus switch: /b active', '/a: no answer to get_state, left as it was']


@pytest.fixture
def plant_stand_in():
    """(node, executor) of a participant on domain 216 that also holds a plain node named
    plant, subscribed to the command topic: what sus switch finds of a plant."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from sus.nodes.main import tool_node

    context, node = tool_node('sus_switch', 216)
    plant = rclpy.create_node('plant', context=context, enable_rosout=False)
    plant.create_subscription(JointState, switch.PLANT_COMMAND_TOPIC, lambda message: None, 1)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(plant)
    yield node, executor
    executor.shutdown()
    plant.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('target, outgoing, absent', [
    ('nosuch', None, '/nosuch'), ('/ns/nosuch', None, '/ns/nosuch'),
    ('controller', ['nosuch'], '/nosuch')])
def test_a_node_the_graph_does_not_have_is_refused_in_one_line(
        plant_stand_in, target, outgoing, absent):
    # --to: "/nosuch did not answer within 10 s: its get_state, change_state services are on
    # the graph" (our own clients of them), exit 1; --from: "/nosuch: no answer to
    # get_state, left as it was", exit 0.
    from sus.topics import OK, ControllerStatus

    node, executor = plant_stand_in
    switcher = Switcher(node, executor, timeout_s=1.0)
    switcher.plants['plant'] = ControllerStatus('plant', OK, '', controller='/controller',
                                                owner='/controller', swaps=0)
    assert switch.carry_out(switcher, target, outgoing) == (
        1, [], [f'sus switch: error: no node {absent} on ROS domain 216 within 1 s: nothing '
                f'switched'])


def test_a_realtime_priority_out_of_range_is_said_as_the_range(capsys):
    # "invalid choice: 200 (choose from 0, 1, 2, 3, ... 99)": a hundred numbers.
    from sus.cli.main import main

    with pytest.raises(SystemExit) as stop:
        main(['switch', '--to', 'controller', '--realtime-priority', '200'])
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == (
        "sus switch: error: argument --realtime-priority: '200' is not in the valid range "
        "(0 to 99)")


def test_with_no_plant_on_the_domain_the_timeout_bounds_the_wait(capfd):
    # It waited 3 s for the plants' statuses, then --timeout for a plant: "within 1 s"
    # after 5 s.
    from sus.cli.main import main

    started = time.monotonic()
    assert main(['switch', '--to', 'onoff_skyhook', '--timeout', '0.5', '--domain-id', '216',
                 '--realtime-priority', '0']) == 1
    assert time.monotonic() - started < 2.5
    assert capfd.readouterr().err.splitlines()[-1] == (
        'sus switch: error: no plant subscribes to /damper/command and reports on '
        '/diagnostics within 0.5 s')
