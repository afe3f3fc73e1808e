"""Swap the controller driving the plant while it runs: hand one the dampers, stop the rest.

Make before break: the named controller is made the owner of the dampers (the plant's
``owner`` parameter), then activated (configured before, if it was not); the plant takes it
over once it has a fresh command of it; only then are the other controllers asked, for
OTHERS_ANSWER_S, and when the plant reports that swap on /diagnostics, and the named
controller still commands CONFIRM_S later, every other active controller on the command
topic is deactivated; one that does not answer (hung, stopped) is left as it was, and named.
A swap no plant reports within HANDOVER_TIMEOUT_S (the named controller sends no command),
or one whose controller has stopped commanding by then (killed), is undone: the dampers go
back to the controller in charge, which stays active. Only standard services
are used (``<node>/change_state``, ``<node>/get_state``, ``<plant>/set_parameters``), as
``ros2 lifecycle set`` and ``ros2 param set`` do. Prints the swap the plant reports, with
its gap in steps; exits 1 if no plant reports it.
"""

import os
import sys
import time
from argparse import ArgumentTypeError

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from sus.cli.arguments import (
    domain_id,
    environment_domain_id,
    positive_float,
    realtime_priority,
)
from sus.diagnostics import StatusWatcher
from sus.topics import COMMAND_TOPIC, DIAGNOSTICS_DEPTH, DIAGNOSTICS_TOPIC, resolved

DISCOVERY_SETTLE_S = 0.5   # from the start, time for the other controllers to be discovered
# Both controllers stay active until the plant reports it follows the new one; past this
# long, the swap is undone. A swap took 0.4 s on a loaded 2-core machine.
HANDOVER_TIMEOUT_S = 4.0
BASELINE_TIMEOUT_S = 3.0   # /diagnostics comes at 1 Hz, once discovered
# An unanswered state query or parameter set is sent again after this long: the answer a
# service dropped never comes. Under a node set's load the first query of a new controller
# was dropped twice: at 1 s a time that was 2 of the 5 s a swap took.
ASK_AGAIN_S = 0.2
# How long a transition's answer is waited for (a configure loads the law's kernel) before
# its outcome is read from the state reached: a transition is never sent twice.
TRANSITION_ANSWER_S = 1.0
# Once a plant reports the swap, the outgoing controllers stay active this long, and the
# target is seen to command on: a target killed 50 ms after it began commanding left the
# plant in fail-safe for the rest of the run, sus switch saying the swap was made.
CONFIRM_S = 0.2
# A plant in fail-safe then is given this long to say it resumed before the swap is undone.
RESUMED_S = 0.2
# How long the controllers other than the target are waited for, all at once, once the
# target has the dampers: a hung one (SIGSTOPped), waited for --timeout before the handover,
# kept the plant in fail-safe for 11-15 s.
OTHERS_ANSWER_S = 0.5
# What became of a node that did not answer a switch's call to each service: asked its
# state, nothing else; sent a deactivation, which it may carry out when it wakes.
LEFT = {'get_state': 'left as it was', 'change_state': 'deactivation sent, its state unknown'}
PLANT_COMMAND_TOPIC = resolved(COMMAND_TOPIC)   # in the root namespace
LIFECYCLE_SERVICES = (('get_state', GetState), ('change_state', ChangeState))
PLANT_SERVICES = (('set_parameters', SetParameters),)
# Each service's clients are made with those of the others of its group.
SERVICE_GROUP = {service: group for group in (LIFECYCLE_SERVICES, PLANT_SERVICES)
                 for service, _ in group}
CHANGE_STATE_TYPE = 'lifecycle_msgs/srv/ChangeState'
# The most nodes clients are made ahead for: a graph that has more (a stray participant
# advertising services by the thousand) leaves the rest to be reached when named.
PREPARED_NODES_MAX = 32
RUN_TIMEOUT_MAX_S = 60.0   # the longest --timeout a run of sus up carries out a switch with
# The shortest a run's sus up is given to take a request (its loop takes one every 50 ms,
# between its other work), whatever --timeout says [s].
TAKEN_MIN_S = 1.0
# Below the nodes' loops (45-50) and a recorder (40): at ordinary priority beside them a swap
# took 6-17 s, most of it waiting for CPU.
PRIORITY = 30


def add_arguments(parser):
    parser.add_argument('--to', required=True, metavar='NODE',
                        help='controller node to activate, e.g. onoff_skyhook or /ns/name')
    parser.add_argument('--from', dest='outgoing', action='append', metavar='NODE',
                        help='controller to deactivate (repeatable; default: every other '
                             'active controller publishing on the command topic)')
    parser.add_argument('--command-topic', default=PLANT_COMMAND_TOPIC, metavar='TOPIC',
                        help='the plant\'s command topic (default: %(default)s)')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help='ROS_DOMAIN_ID (default: the environment\'s)')
    parser.add_argument('--timeout', type=positive_float, default=10.0, metavar='S',
                        help='longest wait for a node or a transition [s] '
                             '(default: %(default)s)')
    parser.add_argument('--realtime-priority', type=realtime_priority, default=PRIORITY,
                        metavar='N',
                        help='SCHED_FIFO priority (1-99) of this process and its DDS threads '
                             'where permitted, 0 for none (default: %(default)s)')


def node_name(name):
    """Fully qualified node name: a bare name is in the root namespace."""
    return name if name.startswith('/') else '/' + name


def name_problem(option, names):
    """Why one of ``names`` given with ``option`` names no node ('' if each does), in words
    of nodes: rclpy says of ``a//b``, of an empty name too, that the topic name of its
    ``get_state`` service repeats '/'."""
    from rclpy.exceptions import InvalidNamespaceException, InvalidNodeNameException
    from rclpy.validate_namespace import validate_namespace
    from rclpy.validate_node_name import validate_node_name

    for name in names:
        if not name:
            return f'{option}: the node name is empty'
        if name.endswith('/'):
            return f'{option} {name}: names no node (nothing after its last /)'
        if '//' in name:
            return f'{option} {name}: names no node (a / repeated)'
        namespace, _, base = node_name(name).rpartition('/')
        try:
            validate_namespace(namespace or '/')
            validate_node_name(base)
        except (InvalidNamespaceException, InvalidNodeNameException) as error:
            # "Invalid node name: node name must not start with a number:", the name under.
            reason = str(error).splitlines()[0].partition(': ')[2].rstrip(':')
            return f'{option} {name}: names no node ({reason})'
    return ''


class Switcher:
    """Lifecycle service calls from ``node``, spun by ``executor``, and the swaps the plants
    report on /diagnostics.

    ``watcher``: a StatusWatcher ``node`` feeds already (sus up's), else one of its own;
    ``started``: when ``node`` joined the graph (time.monotonic()), default now;
    ``interrupted()``: why every wait is to end at once ('' while none is: sus up stopping,
    its run over), raised as a RuntimeError.
    """

    def __init__(self, node, executor, timeout_s=10.0, watcher=None, started=None,
                 interrupted=lambda: ''):
        self.node = node
        self.executor = executor
        self.timeout_s = timeout_s
        self.started = time.monotonic() if started is None else started
        self.interrupted = interrupted
        self.clients = {}
        # {node: the service it did not answer} in the last switch: left as it was.
        self.silent = {}
        if watcher is None:
            from diagnostic_msgs.msg import DiagnosticArray

            watcher = StatusWatcher()
            node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, watcher.feed,
                                     DIAGNOSTICS_DEPTH)
        # {plant: its newest ControllerStatus}: the swaps it counted, the controller it follows
        self.watcher = watcher
        self.plants = watcher.controllers

    def swap_to(self, target, since):
        """The swap to ``target`` a plant reported after ``since`` (a copy of ``plants``),
        as ``'plant: swap /a -> /b at step k, gap g steps'``, or None.
        """
        for plant, status in self.plants.items():
            before = since[plant].swaps if plant in since else 0
            if status.last_swap and status.swaps > before \
                    and f'-> {target} at step' in status.last_swap:
                return f'{plant}: swap {status.last_swap}'
        return None

    def connect(self, name, services=LIFECYCLE_SERVICES):
        """The clients of ``services`` ((name, type) pairs) of node ``name``, once all are
        ready (default: the lifecycle services)."""
        clients = self._clients(name, services)
        if not self.spin_until(lambda: all(c.service_is_ready() for c in clients.values())):
            listed = {service for node, service, _ in self._services() if node == name}
            if set(clients) <= listed:   # a node that stopped answering (SIGSTOP, hung)
                raise RuntimeError(f'{name} did not answer within {self.timeout_s:g} s: its '
                                   f'{", ".join(clients)} services are on the graph, but '
                                   f'not its answers to their discovery (stopped, or hung)')
            raise RuntimeError(f'no {", ".join(clients)} service of {name} within '
                               f'{self.timeout_s:g} s')
        return clients

    def _clients(self, name, services):
        """{service: its client} of node ``name``, made at the first contact and kept: a
        client made later, in the middle of a swap, would wait for discovery again."""
        for service, kind in services:
            if (name, service) not in self.clients:
                self.clients[name, service] = self.node.create_client(kind,
                                                                      f'{name}/{service}')
        return {service: self.clients[name, service] for service, _ in services}

    def prepare(self):
        """Make, without waiting for them, the clients of the lifecycle nodes and plants on
        the graph (PREPARED_NODES_MAX at most), so that they are discovered before a swap
        asks them: made in the middle of a swap, a client of a controller started
        meanwhile waited 1.5-3.6 s on a loaded machine, and its first answers were
        dropped. The clients of nodes that left the graph are destroyed."""
        on_graph = {}
        for name, kind, types in self._services():
            if kind == 'change_state' and CHANGE_STATE_TYPE in types:
                on_graph[name] = LIFECYCLE_SERVICES
            elif kind == 'set_parameters' and name.rpartition('/')[2] in self.plants:
                on_graph[name] = PLANT_SERVICES
        for name, service in [key for key in self.clients if key[0] not in on_graph]:
            self.node.destroy_client(self.clients.pop((name, service)))
        for name in sorted(on_graph)[:PREPARED_NODES_MAX]:
            self._clients(name, on_graph[name])

    def _services(self):
        """(node, service, types) of each service on the graph."""
        for service, types in self.node.get_service_names_and_types():
            name, _, kind = service.rpartition('/')
            yield name, kind, types

    def lifecycle_nodes(self):
        """Fully qualified names of the nodes with lifecycle services on the graph."""
        return {name for name, kind, types in self._services()
                if kind == 'change_state' and CHANGE_STATE_TYPE in types}

    def plants_on(self, topic):
        """Fully qualified names of the plants commanded on ``topic`` (its subscribers that
        report a controller status on /diagnostics, at 1 Hz), their parameter service
        connected."""
        def found():
            return sorted(f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                          for info in self.node.get_subscriptions_info_by_topic(topic)
                          if info.node_name in self.plants)

        if not self.spin_until(found):
            raise RuntimeError(f'no plant subscribes to {topic} and reports on '
                               f'{DIAGNOSTICS_TOPIC} within {self.timeout_s:g} s')
        plants = found()
        for plant in plants:
            self.connect(plant, PLANT_SERVICES)
        return plants

    def hand_over(self, target, topic):
        """Make ``target`` the owner of the dampers of every plant on ``topic``."""
        owner = Parameter(name='owner', value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=target))
        request = SetParameters.Request(parameters=[owner])
        for plant in self.plants_on(topic):
            # Setting the same owner twice is setting it once: it may be asked again.
            answer = self._ask(plant, 'set_parameters', request)
            if not answer.results[0].successful:
                raise RuntimeError(f'{plant}: owner {target} refused: '
                                   f'{answer.results[0].reason}')

    def _call(self, name, service, request, timeout_s):
        """The answer of ``name``'s ``service`` to ``request``, or None after ``timeout_s``."""
        client = self.connect(name, SERVICE_GROUP[service])[service]
        future = client.call_async(request)
        if self.spin_until(future.done, timeout_s):
            return future.result()
        client.remove_pending_request(future)
        return None

    def spin_until(self, done, timeout_s=None):
        end = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while not done():
            if why := self.interrupted():
                raise RuntimeError(f'{why}: the switch was cut short')
            remaining = end - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))
        return True

    def _ask(self, name, service, request):
        """The answer of ``name``'s ``service`` to an idempotent ``request``, asked again
        each ASK_AGAIN_S: a service drops its answer to a client whose reply reader it has not
        matched yet (Fast DDS's rmw waits 100 ms for it), which a loaded machine can take
        longer to discover. RuntimeError if none comes within the timeout.
        """
        end = time.monotonic() + self.timeout_s
        while (remaining := end - time.monotonic()) > 0:
            answer = self._call(name, service, request, min(remaining, ASK_AGAIN_S))
            if answer is not None:
                return answer
        raise RuntimeError(f'{name}/{service}: no answer within {self.timeout_s:g} s')

    def state(self, name):
        """Lifecycle state label of ``name``: unconfigured, inactive, active, ..."""
        return self._ask(name, 'get_state', GetState.Request()).current_state.label

    def states(self, names, timeout_s):
        """{name: lifecycle state label, None if no answer within ``timeout_s``} of
        ``names``, asked all at once and each again every ASK_AGAIN_S (see ``_ask``), so
        that one that never answers costs ``timeout_s`` at most, not each."""
        clients = {name: self._clients(name, LIFECYCLE_SERVICES)['get_state']
                   for name in names}
        labels = dict.fromkeys(clients)
        asked = {}   # {name: (its pending request's future, when sent)}

        def answered():
            now = time.monotonic()
            for name, client in clients.items():
                future, sent = asked.get(name, (None, 0.0))
                if future is not None and future.done():
                    labels[name] = future.result().current_state.label
                    del asked[name]
                elif labels[name] is None and now - sent >= ASK_AGAIN_S \
                        and client.service_is_ready():
                    if future is not None:
                        client.remove_pending_request(future)
                    asked[name] = (client.call_async(GetState.Request()), now)
            return None not in labels.values()

        self.spin_until(answered, timeout_s)
        for name, (future, _) in asked.items():
            clients[name].remove_pending_request(future)
        return labels

    def transition(self, name, transition_id, goal):
        """Take ``name`` through ``transition_id`` to the state labelled ``goal``.

        Not sent twice, as a transition is not idempotent: an answer lost as ``state``
        describes is read from the state the node reached instead.
        """
        request = ChangeState.Request(transition=Transition(id=transition_id))
        answer = self._call(name, 'change_state', request, TRANSITION_ANSWER_S)
        done = answer.success if answer is not None else self.state(name) == goal
        if not done:
            raise RuntimeError(f'{name}: lifecycle transition {transition_id} refused')

    def publishers(self, topic):
        """Fully qualified names of the nodes publishing on ``topic``, as discovered."""
        return {f'{info.node_namespace.rstrip("/")}/{info.node_name}'
                for info in self.node.get_publishers_info_by_topic(topic)}

    def controllers_on(self, topic, since):
        """The nodes publishing on ``topic``, and those the plants report they follow or
        followed in ``since`` (earlier statuses; discovered sooner, through /diagnostics),
        but those discovered without lifecycle services: not ours to switch. A hung one
        (SIGSTOPped) is never discovered by a participant that joins after it hung; the
        plant still names it."""
        statuses = [*since.values(), *self.plants.values()]
        names = self.publishers(topic) | {status.controller for status in statuses
                                          if status.controller}
        return names - set(self.not_lifecycle(names))

    def nodes_on_graph(self):
        """Fully qualified names of the nodes on the graph, as discovered."""
        return {f'{namespace.rstrip("/")}/{name}'
                for name, namespace in self.node.get_node_names_and_namespaces()}

    def not_lifecycle(self, names):
        """Those of ``names`` on the graph without lifecycle services, in order."""
        on_graph = self.nodes_on_graph()
        lifecycle = self.lifecycle_nodes()
        return [name for name in names if name in on_graph and name not in lifecycle]

    def absent(self, names):
        """Those of ``names`` that name no node, in order: neither on the graph nor named
        by a plant as the controller it follows or its dampers' owner (a hung one is never
        discovered by a participant that joins after it hung; the plant still names it).
        Not its services on the graph: a client of our own puts them there."""
        named = {name for status in self.plants.values() if status is not None
                 for name in (status.controller, status.owner)}
        known = self.nodes_on_graph() | named
        return [name for name in names if name not in known]

    def switch(self, target, outgoing=None, topic=PLANT_COMMAND_TOPIC):
        """Activate ``target``, then deactivate ``outgoing`` (default: the other active
        controllers on ``topic``). Returns the names deactivated; ``silent`` says which
        of the others did not answer.

        The target is handed the dampers and activated before the others are asked
        anything: whatever they do, the plant follows it once it commands. They are waited
        for OTHERS_ANSWER_S at most, all at once.
        """
        target = node_name(target)
        self.silent = {}
        plants = self.plants_on(topic)   # discovered before the swap: it waits for nothing
        named = [target] if outgoing is None else [target, *map(node_name, outgoing)]
        # Not asked: "no answer to get_state, left as it was", exit 0, said nothing of why.
        if found := [name for name in named if name in plants]:
            raise RuntimeError(f'{found[0]} is a plant, not a controller: nothing switched')
        # Not asked: "/nosuch did not answer within 10 s: its get_state, change_state
        # services are on the graph" (our clients' own), or "no answer to get_state", exit 0.
        # Waited for as long as a node is: one started by hand just before may not be
        # discovered yet, seconds under load.
        if not self.spin_until(lambda: not self.absent(named)):
            raise RuntimeError(f'no node {self.absent(named)[0]} on ROS domain '
                               f'{self.node.context.get_domain_id()} within '
                               f'{self.timeout_s:g} s: nothing switched')
        self.spin_until(lambda: not self.not_lifecycle(named), OTHERS_ANSWER_S)
        if found := self.not_lifecycle(named):
            raise RuntimeError(f'{found[0]} has no lifecycle services, not a controller: '
                               f'nothing switched')
        state = self.state(target)
        if state == 'unconfigured':
            self.transition(target, Transition.TRANSITION_CONFIGURE, 'inactive')
            state = 'inactive'
        if state not in ('inactive', 'active'):
            raise RuntimeError(f'{target} is {state}: cannot be activated')
        since = dict(self.plants)
        # Handed over first: the plant follows the outgoing controller until the new owner
        # answers in time, and takes the new one's first command in time at once.
        self.hand_over(target, topic)
        if state == 'inactive':
            self.transition(target, Transition.TRANSITION_ACTIVATE, 'active')
        if outgoing is None:
            # Its publisher discovered, the other controllers have had time to be too.
            self.spin_until(lambda: target in self.publishers(topic))
            self.spin_until(lambda: False, self.started + DISCOVERY_SETTLE_S - time.monotonic())
            others = self.controllers_on(topic, since) - {target}
        else:
            others = {node_name(name) for name in outgoing} - {target}
        states = self.states(sorted(others), OTHERS_ANSWER_S)
        self.silent = {name: 'get_state' for name, label in states.items() if label is None}
        # One named that is not active is left as it is: off already.
        outgoing = [name for name, label in states.items() if label == 'active']
        # A plant that follows the target already reports no swap.
        followed = bool(since) and all(status is not None and status.controller == target
                                       for status in since.values())
        if outgoing and not followed:
            if not self.spin_until(lambda: self.swap_to(target, since), HANDOVER_TIMEOUT_S):
                raise RuntimeError(self._undo(
                    target, since, outgoing, topic, f'no plant reported a swap to {target} '
                    f'within {HANDOVER_TIMEOUT_S:g} s (no command of it came in time)') + (
                    f', {target} active'))
            if lost := self._lost_after_swap(target, since):
                raise RuntimeError(self._undo(target, since, outgoing, topic, lost))
        return [name for name in outgoing if self._deactivate(name)]

    def _lost_after_swap(self, target, since):
        """The line saying that ``target`` stopped commanding once a plant had taken it
        up (killed as it began), or ''. A plant in fail-safe CONFIRM_S after the swap, and
        not resumed RESUMED_S later, says so: a trip is published 100 ms after the status
        before at the latest (sus.nodes.plant_report), a resumption as soon."""
        swapped = [plant for plant, status in self.plants.items()
                   if status.swaps > (since[plant].swaps if plant in since else 0)]

        def in_fail_safe():
            return [plant for plant in swapped if self.plants[plant].fail_safe == 'engaged']

        self.spin_until(lambda: False, CONFIRM_S)
        if in_fail_safe():
            self.spin_until(lambda: not in_fail_safe(), RESUMED_S)
        if lost := in_fail_safe():
            status = self.plants[lost[0]]
            return f'{target} stopped commanding once {lost[0]} had taken it up (its ' \
                   f'fail-safe since step {status.fail_safe_since_step})'
        return ''

    def _undo(self, target, since, outgoing, topic, why):
        """Break only after make: a ``target`` no plant took up (it sent no command in
        time), or that stopped commanding once taken up, leaves the dampers with the
        controller in charge before (``since``, the plants' statuses then), handed back to
        it, and the ``outgoing`` ones active; the line saying so, after ``why``.
        Deactivated, they left the plant in fail-safe."""
        # The owner: the controller followed is none while the plant is in fail-safe.
        before = {status.owner or status.controller for status in since.values()
                  if status is not None} - {target, '', None}
        said = why
        if len(before) == 1:
            (back,) = before
            self.hand_over(back, topic)
            said += f': the dampers handed back to {back}'
        return f'{said}; {", ".join(outgoing)} left active'

    def _deactivate(self, name):
        """Deactivate ``name``, which answered a moment ago: whether it did. Its answer is
        waited for TRANSITION_ANSWER_S, then its state OTHERS_ANSWER_S; one that answers
        neither (hung since) is noted in ``silent``. RuntimeError if it refuses."""
        request = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))
        answer = self._call(name, 'change_state', request, TRANSITION_ANSWER_S)
        if answer is None:
            label = self.states([name], OTHERS_ANSWER_S)[name]
            if label is None:
                self.silent[name] = 'change_state'
                return False
            answer = ChangeState.Response(success=label == 'inactive')
        if not answer.success:
            raise RuntimeError(f'{name}: lifecycle transition '
                               f'{Transition.TRANSITION_DEACTIVATE} refused')
        return True


def carry_out(switcher, target, outgoing=None, topic=PLANT_COMMAND_TOPIC):
    """Swap to ``target`` through ``switcher`` and wait for a plant to report it; (exit
    status, lines for stdout, lines for stderr), as sus switch prints them."""
    from rclpy.exceptions import NameValidationException

    problem = name_problem('--to', [target]) or name_problem('--from', outgoing or [])
    if not problem and node_name(target) in map(node_name, outgoing or []):
        problem = f'--from {target}: the controller switched to, not from'
    if problem:
        return 1, [], [f'sus switch: error: {problem}']
    target = node_name(target)
    since = dict(switcher.plants)   # so that only the swap made here is reported
    out = []
    try:
        deactivated = switcher.switch(target, outgoing, topic)
        out.append(f'sus switch: {target} active'
                   + (f', {", ".join(deactivated)} inactive' if deactivated else ''))
        out.extend(_silent_lines(switcher.silent))
        # Handed the dampers above: a plant that followed it already reports no swap.
        following = [plant for plant, status in since.items() if status.controller == target]
        if following:
            out.extend(f'{plant}: follows {target} already' for plant in following)
            return 0, out, []
        if not switcher.spin_until(lambda: switcher.swap_to(target, since),
                                   HANDOVER_TIMEOUT_S):
            raise RuntimeError(f'no plant reported a swap to {target} within '
                               f'{HANDOVER_TIMEOUT_S:g} s')
        out.append(switcher.swap_to(target, since))
        return 0, out, []
    except RuntimeError as error:
        return 1, out, [f'sus switch: error: {error}']
    except NameValidationException as error:   # a node or topic name that is none
        # rclpy's message: what is wrong, then the name and a caret under the fault.
        reason, name = str(error).splitlines()[:2]
        return 1, out, [f'sus switch: error: {reason.rstrip(":")}: {name.strip()}']


def _silent_lines(silent):
    """A line for each node of ``silent`` ({node: the service it did not answer}):
    ``/a: no answer to get_state, left as it was``."""
    return [f'{name}: no answer to {service}, {LEFT[service]}'
            for name, service in sorted(silent.items())]


def request(args):
    """The switch as a request to the run's sus up (sus.run_control)."""
    return {'switch': {'to': args.to, 'from': args.outgoing, 'topic': args.command_topic,
                       'timeout_s': args.timeout}}


def answer(switcher, request):
    """sus up's answer to a ``request`` of sus switch, carried out by ``switcher``."""
    from sus.run_control import ControlError

    try:
        spec = request['switch']
        target, outgoing, topic = spec['to'], spec['from'], spec['topic']
        timeout_s = float(spec['timeout_s'])
        if not isinstance(target, str) or not isinstance(topic, str) or not (
                outgoing is None or isinstance(outgoing, list)
                and all(isinstance(name, str) for name in outgoing)) or not timeout_s > 0:
            raise TypeError
    except (KeyError, TypeError, ValueError):
        raise ControlError('not a switch request') from None
    # The run's loop waits for the answer: a recorder or a plant that ends meanwhile is
    # seen only after it.
    switcher.timeout_s = min(timeout_s, RUN_TIMEOUT_MAX_S)
    status, out, err = carry_out(switcher, target, outgoing, topic)
    if out:
        out[0] += f' (by sus up, pid {os.getpid()})'
    return {'status': status, 'stdout': out, 'stderr': err}


def main(args):
    from sus import run_control

    problem = name_problem('--to', [args.to]) or name_problem('--from', args.outgoing or [])
    if problem:   # before a request or a join, as rclpy would refuse it
        print(f'sus switch: error: {problem}', file=sys.stderr)
        return 1
    try:
        domain = args.domain_id if args.domain_id is not None else environment_domain_id()
    except ArgumentTypeError as error:
        print(f'sus switch: error: {error}', file=sys.stderr)
        return 2
    try:
        # Longer than the run may take: a wait within the timeout for each node asked,
        # and the fixed ones of a swap. A run that ends meanwhile closes the socket.
        answered = run_control.request(
            domain, request(args),
            10 * min(args.timeout, RUN_TIMEOUT_MAX_S) + 2 * HANDOVER_TIMEOUT_S
            + 3 * TRANSITION_ANSWER_S, taken_s=max(args.timeout, TAKEN_MIN_S))
    except run_control.ControlError as error:
        print(f'sus switch: error: {error}', file=sys.stderr)
        return 1
    if answered is not None:
        if 'error' in answered:
            print(f'sus switch: error: {answered["error"]}', file=sys.stderr)
            return 1
        _print(answered['stdout'], answered['stderr'])
        return answered['status']
    return _switch_in_the_domain(args)


def _switch_in_the_domain(args):
    """No sus up listens for the domain (nodes started by hand, by ros2 launch): join it."""
    from sus.nodes.realtime import tune_process

    tune_process(args.realtime_priority)   # before rclpy: its threads inherit it
    import rclpy
    from rclpy.experimental import EventsExecutor

    from sus.nodes.main import tool_node

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context, node = tool_node('sus_switch', args.domain_id)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    switcher = Switcher(node, executor, args.timeout)
    try:
        # The plants' swap counts before, so that only the swap made here is reported;
        # within --timeout, as the wait for a plant that follows (with none on the domain,
        # `--timeout 1` said "within 1 s" after 5 s).
        switcher.spin_until(lambda: switcher.plants, min(BASELINE_TIMEOUT_S, args.timeout))
        # The clients of every controller, discovered while the target is handed the
        # dampers: the others are then waited for OTHERS_ANSWER_S only.
        switcher.prepare()
        status, out, err = carry_out(switcher, args.to, args.outgoing, args.command_topic)
        _print(out, err)
        return status
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _print(out, err):
    for line in out:
        print(line)
    for line in err:
        print(line, file=sys.stderr)
