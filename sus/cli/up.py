"""Run road, plant and controller as separate ROS 2 processes, showing progress.

The nodes talk over DDS on the ROS domain of the environment (or --domain-id), with
discovery kept to this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise. The run
ends with --duration, or on Ctrl-C: each node gets SIGINT (SIGTERM while it starts), then
SIGKILL if it has not ended within a few seconds, or at once on a second Ctrl-C. Exits
non-zero if any node failed, or if the plant's last statuses say the emulator did not run
as asked (missed steps, road samples late, a second writer under the owner's name); the
steps the controller left the dampers in fail-safe are its own result, said but no
failure.

With --record, the recorder starts first and stops last: each node, when it ends, reports
on /diagnostics how many messages it published per topic and waits until the recorder has
acknowledged them; then the recorder takes what DDS holds for it and closes the bag.
"""

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sus.cli.arguments import domain_id, run_domains, run_duration
from sus.diagnostics import RecordingWatch, StatusWatcher
from sus.processes import (
    RECORDED_SENSOR_TOPICS,
    RECORDED_TOPICS,
    RECORDER_NODE,
    RECORDER_STOP_TIMEOUT_S,
    new_run_id,
    node_command,
    recorder_command,
    ros_environment,
    start,
    stop,
)
from sus.run_control import ControlServer
from sus.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    PLANT_NODE,
    ControllerStatus,
    LoopStatus,
)
from sus_controller import LAWS
from sus_road import ROADS

NODES = ('road', 'controller', 'plant')
# How often the run's loop looks at its processes and at sus switch's socket [s]: a switch
# waits for it.
POLL_S = 0.05
# How often sus up makes clients for the controllers that joined the graph [s].
PREPARE_SWITCH_S = 1.0
# How long the graph is listened to before a run starts: the other run's nodes announce
# themselves within it (about 0.3 s on an idle machine, 2 s seen under load).
DISCOVERY_S = 2.5
# A plant or a recorder that has reported nothing for this long before the run's end is
# held: each reports every second of wall time. Seen: a recorder stopped (SIGSTOP), which
# holds each write of the plant to it over Fast DDS's shared memory (docs/deployment.md),
# and once stopped for longer than the lease (config/fastdds.xml) is forgotten by the
# writers, losing what they publish meanwhile.
SILENCE_S = 5.0


#: The run's controller, under its default name: the dampers are its.
OWNER = '/controller'


def add_arguments(parser):
    parser.add_argument('--road', default='pitch_mode', choices=sorted(ROADS),
                        help='road profile (default: %(default)s)')
    parser.add_argument('--controller', default='continuous_skyhook', choices=sorted(LAWS),
                        help='control law (default: %(default)s)')
    parser.add_argument('--mode', default='realtime', choices=('realtime', 'lockstep'),
                        help='realtime: paced by the clock; lockstep: as fast as the '
                             'controller answers (default: %(default)s)')
    parser.add_argument('--duration', type=run_duration, default=0.0, metavar='S',
                        help='simulated run length [s]; 0 runs until Ctrl-C (default)')
    parser.add_argument('--measurement', default='truth', choices=('truth', 'sensors'),
                        help='what the controller reads: the plant\'s true states, or its '
                             'emulated sensors (docs/sensors.md; default: %(default)s)')
    parser.add_argument('--domain-id', type=domain_id, metavar='N',
                        help="ROS_DOMAIN_ID of the run (default: the environment's, else the "
                             "first free one on this host)")
    parser.add_argument('--params-file', action='append', default=[], metavar='FILE',
                        help='ROS 2 params file passed to every node (repeatable)')
    parser.add_argument('--record', type=Path, metavar='DIR',
                        help='record the run to the bag folder DIR (rosbag2, MCAP)')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')


def node_commands(args, run_id):
    """{node: command line} of the three node processes of the run ``run_id``."""
    files = [word for path in args.params_file for word in ('--params-file', path)]
    sim_time = ['-p', 'use_sim_time:=true']
    node_args = {
        'road': ['-p', f'profile:={args.road}', *sim_time],
        'controller': ['-p', f'law:={args.controller}', '-p',
                       f'measurement:={args.measurement}', *sim_time],
        'plant': ['-p', f'mode:={args.mode}', '-p', f'duration_s:={args.duration}',
                  '-p', f'owner:={OWNER}',
                  '-p', f'publish_sensors:={"true" if args.measurement == "sensors" else "false"}'],
    }
    for node in NODES:
        node_args[node] += ['-p', f'run_id:={run_id}']
        if args.record:   # nothing starts before the recorder listens
            node_args[node] += ['-p', f'wait_for_node:={RECORDER_NODE}']
    return {node: node_command(node, [*files, *node_args[node]]) for node in NODES}


def describe_run(args, run_id, path):
    """Write the run description that --record stores in the bag to ``path`` (YAML)."""
    import yaml

    from sus.bag.describe import describe
    from sus.config import default_files

    files = [Path(f) for f in args.params_file]
    description = describe(args.mode, args.road, controllers=[args.controller],
                           vehicle_files=default_files('vehicle') + files,
                           road_files=default_files('roads') + files,
                           controller_files=default_files('controllers') + files,
                           measurement=args.measurement,
                           sensor_files=default_files('sensors') + files,
                           law=args.controller, duration_s=args.duration, run_id=run_id)
    Path(path).write_text(yaml.safe_dump(description))


def check_params_files(args):
    """ConfigError, naming the file and the key, for a --params-file that a node of the run
    would refuse as it starts (sus.nodes.parameters.check_params_files, each node under its
    own name): said once, before any process starts, rather than by each node."""
    from sus.nodes.parameters import check_params_files

    for node, command in node_commands(args, run_id='').items():
        check_params_files(command, node)


def main(args):
    from sus.bag.errors import BagError
    from sus.bag.writer import make_bag_folder

    check_params_files(args)
    made = args.record is not None and not args.record.exists()
    if args.record:
        # Refused before anything starts: a recorder that cannot write would leave the
        # nodes waiting for it.
        try:
            make_bag_folder(args.record)
        except BagError as error:
            print(f'sus up: error: --record: {error}', file=sys.stderr)
            return 2
    try:
        with run_domains(args.domain_id, 1, 'sus up') as domain:
            args.domain_id = domain
            return _run(args)
    finally:
        if made and recorded_nothing(args.record):
            # Stopped before the recorder wrote anything: as sus record, which makes its bag
            # folder only once it records, leaves no folder.
            args.record.rmdir()


def recorded_nothing(bag):
    """Whether the bag folder ``bag`` is there and empty."""
    return bag.is_dir() and not any(bag.iterdir())


def _run(args):
    from sus.cli.switch import PRIORITY as SWITCH_PRIORITY
    from sus.nodes.realtime import tune_process
    from sus.nodes.stopping import note_signals, signals_received

    env = ros_environment(args.domain_id)
    run_id = new_run_id()
    recorder, processes, progress, description, control = {}, {}, None, None, None
    fault = ''   # why the run was stopped before its end
    said = set()   # the processes whose end the fault says already
    # Ctrl-C and SIGTERM are noted, never raised: whatever has started is stopped, the
    # process a Ctrl-C came in the middle of starting included.
    note_signals()
    try:
        # Quiet until the run starts: a status heard before is another run's.
        progress = Progress(env, run_id, quiet=True,
                            recorder=RECORDER_NODE if args.record else None)
        # Above ordinary processes, so that its node keeps up with discovering the run for
        # sus switch (below the nodes and the recorder); the nodes it starts set their own.
        tune_process(SWITCH_PRIORITY, children_ordinary=True)
        # Before anything starts: runs that share a domain take each other's messages.
        other_runs = progress.other_runs_before()
        if other_runs:
            print(f'sus up: error: ROS domain {progress.domain_id} has a run on it already '
                  f'({other_runs}): give this one a --domain-id of its own, or stop that one',
                  file=sys.stderr)
            return 2
        progress.quiet = args.quiet
        if not args.quiet:
            print(f'sus up: run {run_id} on ROS domain {progress.domain_id}', flush=True)
        # sus switch of this user reaches the nodes through this run's node, discovered.
        control = ControlServer(progress.domain_id)
        if args.record:
            # The recorder subscribes to its fixed topics before any node publishes.
            description = tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False)
            description.close()
            describe_run(args, run_id, description.name)
            topics = RECORDED_TOPICS + (
                RECORDED_SENSOR_TOPICS if args.measurement == 'sensors' else ())
            recorder['recorder'] = start(recorder_command(args.record, description.name, topics),
                                         env, stdout=subprocess.DEVNULL if args.quiet else None)
        # Own sessions: a Ctrl-C reaches this process only, which stops the nodes in order,
        # and starts none after it.
        for node, command in node_commands(args, run_id).items():
            if signals_received():
                break
            processes[node] = start(command, env)
        while not signals_received():
            progress.show(POLL_S)
            progress.prepare_switch()
            control.serve(progress.answer)
            ended = {node: p.returncode for node, p in processes.items() if p.poll() is not None}
            if 'plant' in ended or any(code != 0 for code in ended.values()):
                break
            # Either fault stops the run at once, said at once, not at its end.
            if progress.other_runs:
                # Nothing of this run can be trusted from here on.
                fault = f'another run came onto ROS domain {progress.domain_id} ' \
                        f'({progress.other_runs}); this one stopped'
            elif recorder and recorder['recorder'].poll() is not None:
                # Nothing more is recorded.
                fault = f'the recorder ended during the run (status ' \
                        f'{recorder["recorder"].returncode}); {args.record} holds what it ' \
                        f'wrote until then (sus bag info, sus bag repair)'
                said.add('recorder')
            elif progress.recording.stalled:
                fault = f'{progress.recording.stalled}; {args.record} holds what it ' \
                        f'recorded until then (sus bag info)'
            elif silent := progress.silent(args.duration):
                fault = f'the {silent[0]} has reported nothing for {silent[1]:.0f} s (stopped, ' \
                        f'or starved of CPU: docs/deployment.md)' + (
                            f'; {args.record} holds what it recorded until then (sus bag '
                            f'info)' if args.record else '')
            if fault:
                print(f'sus up: error: {fault}', file=sys.stderr)
                break
    finally:
        if signals_received():
            print('sus up: stopping', file=sys.stderr)
        if control is not None:
            control.close()
        # A signal but the one that stopped the run (a second Ctrl-C, even one that came
        # with the first) kills what is left at once; meanwhile this node takes the nodes'
        # last statuses.
        stopped_by = min(signals_received(), 1)
        ways = {'program': 'sus up', 'interrupted': lambda: signals_received() > stopped_by,
                'spin': None if progress is None else progress.show}
        codes = stop(processes, **ways)
        codes.update(stop(recorder, RECORDER_STOP_TIMEOUT_S, **ways))
        if progress is not None:
            progress.close()
        if description is not None:
            os.unlink(description.name)
    # Ended by the signal that stopped it (SIGTERM: while it started), or as told.
    failed = [node for node, code in codes.items()
              if code not in (0, -signal.SIGINT, -signal.SIGTERM)]
    for node in failed:
        if node not in said:
            print(f'sus up: error: {node} exited with status {codes[node]}', file=sys.stderr)
    run_fault = False
    if not progress.other_runs:   # else the other run's commands and clock are in it
        said_of_run, run_fault = verdict(*progress.last_statuses())
        if said_of_run:
            print(f'sus up: {"error: " if run_fault else ""}{said_of_run}', file=sys.stderr)
    if args.record and not (failed or fault or recorded_nothing(args.record)):
        # What went wrong above says already that the bag is short.
        fault = losses(args.record)
        if fault:
            print(f'sus up: error: {fault}', file=sys.stderr)
    return 1 if failed or fault or run_fault else 0


# A real-time run fails when more than this share of its steps were missed or stepped on a
# late road sample: the goal of 99.9 % in time (docs/deployment.md). Fewer are said.
TOLERATED_LATE_FRACTION = 1e-3


def verdict(loop, controller):
    """(one line of how the run was not what was asked, '' if it was; whether that is the
    emulator's fault) from the plant's last LoopStatus and ControllerStatus (None: none came).

    The emulator's: missed steps and road samples late (in real time more than
    TOLERATED_LATE_FRACTION of the steps), commands of a second writer under the owner's
    name. The controller's own result: the steps the plant held the
    fail-safe current, its commands having stopped, come late or been rejected.
    """
    clauses, fault = [], False
    if loop is not None:
        realtime = loop.mode == 'realtime'
        counts = ((loop.missed_steps if realtime else 0, 'missed steps'),
                  (loop.road_samples_late, 'road samples late'))
        late = [f'{count} {what}' for count, what in counts if count]
        if late:
            clauses.append(('the run was not real time: ' if realtime
                            else 'the plant stepped on a stale road: ') + ', '.join(late))
            fault = not realtime or sum(count for count, _ in counts) > \
                loop.steps * TOLERATED_LATE_FRACTION
    if controller is not None and controller.commands_duplicated:
        clauses.append(f'a second writer commanded as {controller.owner or "the owner"} '
                       f'({controller.commands_duplicated} duplicated commands)')
        fault = True
    if controller is not None and controller.fail_safe_steps:
        clauses.append(f"{controller.fail_safe_steps} steps in fail-safe (the controller's)")
    return '; '.join(clauses), fault


def losses(bag):
    """What ``bag`` lacks of what the nodes reported publishing at their end ('' if
    nothing), as sus bag info decides it (sus.bag.published.check): a recording that lost
    messages says so, whatever the recorder saw."""
    from sus.bag.errors import BagError
    from sus.bag.published import check
    from sus.bag.reader import Bag

    try:
        result = check(Bag(bag))
    except BagError as error:
        return str(error)
    if result.complete:
        return ''
    if not result.counts:
        return f'{bag} holds no node\'s report of what it published: what it lacks is not known'
    said = []
    if result.lost:
        said.append(f'{bag} lacks {sum(c.lost for c in result.lost)} of the '
                    f'{sum(c.published for c in result.counts)} messages the nodes published ('
                    + ', '.join(f'{c.topic} {c.lost}' for c in result.lost) + ')')
    if result.unknown:
        # A node killed, or its report lost.
        said.append(f'{bag} holds {", ".join(result.unknown)}, which no node reported '
                    f'publishing: what it lacks of them is not known')
    return '; '.join(said) + ': sus bag info'


def loop_line(status, controller=None):
    """The progress line of the plant's LoopStatus ``status``; ? for a value it lacks. It
    ends with the status's message: ``ok``, or what makes it WARN, each with its count
    (missed steps, command timeouts, commands rejected, road samples late in the last
    second); then, while the plant's ControllerStatus ``controller`` says the fail-safe
    current is applied, since when and the run's steps in fail-safe."""
    def shown(value, spec=''):
        if value is None:
            return '?'
        if isinstance(value, tuple):
            return '/'.join(format(v, spec) for v in value)
        return format(value, spec)

    return (f'[sim {shown(status.sim_time_s, ".3f")} s] '
            f'{shown(status.window_steps)} steps/s, '
            f'lateness p50/p99/max {shown(status.window_lateness_us, ".0f")} us, '
            f'latency p50/p99/max {shown(status.window_latency_us, ".0f")} us, '
            f'missed {shown(status.missed_steps)}, '
            f'commands in time {shown(status.commands_in_time_percent, ".3f")} %, '
            f'rejected {shown(status.commands_rejected)}: {status.message}'
            + (f'; fail-safe since step {shown(controller.fail_safe_since_step)}, '
               f'{shown(controller.fail_safe_steps)} steps in fail-safe'
               if controller is not None and controller.fail_safe == 'engaged' else ''))


class Progress:
    """Prints a line per 1 Hz /diagnostics message of the plant, and one per change of the
    controller it follows or of its watchdog; watches the recording of the recorder named
    ``recorder`` (None: no recording).
    """

    def __init__(self, env, run_id, quiet=False, recorder=None):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor

        from sus.cli.switch import Switcher
        from sus.nodes.main import tool_node
        from sus.nodes.stopping import signals_received

        domain_id = int(env['ROS_DOMAIN_ID']) if env.get('ROS_DOMAIN_ID') else None
        self.context, self.node = tool_node('sus_up', domain_id)
        self.domain_id = self.context.get_domain_id()
        self.started_ns = time.monotonic_ns()
        self.run_id = run_id
        # What a plant said of other runs on the domain, or a plant of another run.
        self.other_runs = ''
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diagnostics,
                                      DIAGNOSTICS_DEPTH)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.watcher = StatusWatcher()
        self.recording = RecordingWatch(recorder)
        # sus switch's: its clients are kept from one request to the next.
        self.switcher = Switcher(self.node, self.executor, watcher=self.watcher,
                                 started=self.started_ns * 1e-9, interrupted=signals_received)
        self.prepared_s = -PREPARE_SWITCH_S
        self.quiet = quiet
        self.recorder = recorder
        self.heard_s = {}   # {the plant, the recorder: when its newest status came (monotonic)}
        self.plant_sim_s = 0.0   # the simulated time the plant's newest loop status gave

    def other_runs_before(self):
        """What the graph shows of another run on the domain ('' if nothing), once this
        node has listened for DISCOVERY_S: a controller waiting there is left be unless
        it has the name of this run's."""
        from sus.nodes import graph
        self.show(DISCOVERY_S - (time.monotonic_ns() - self.started_ns) * 1e-9)
        found = graph.writers(self.node)
        problems = [graph.other_runs(found, graph.BEFORE_A_ROAD), self.other_runs]
        if OWNER in found[COMMAND_TOPIC]:
            problems.append(f'{COMMAND_TOPIC} is published by {OWNER}, the name of this '
                            f"run's controller")
        return '; '.join(problem for problem in problems if problem)

    def show(self, duration_s):
        end = time.monotonic() + duration_s
        while (remaining := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=remaining)

    def on_diagnostics(self, message):
        for status in self.watcher.feed(message):
            self.recording.feed(status)
            if status.node == self.recorder:
                self.heard_s[status.node] = time.monotonic()
            if status.node != PLANT_NODE:
                continue
            if isinstance(status, LoopStatus):
                if status.run_id != self.run_id:
                    # Seen across hosts too, where no domain claim reaches.
                    self.other_runs = f'the plant of run {status.run_id or "(none named)"}'
                    continue
                if status.other_runs:
                    self.other_runs = status.other_runs
                self.heard_s[PLANT_NODE] = time.monotonic()
                self.plant_sim_s = status.sim_time_s or 0.0

            if self.quiet:
                continue
            if isinstance(status, ControllerStatus):
                # Swaps and the watchdog: a line when something changes.
                print(f'[step {status.step}] controller: {status.message}', flush=True)
            elif isinstance(status, LoopStatus):
                # The controller status of the same message is fed already.
                print(loop_line(status, self.watcher.controller), flush=True)

    def last_statuses(self):
        """(LoopStatus, ControllerStatus) the plant of this run sent last; None for one not
        come."""
        loop = self.watcher.loop
        if loop is None or loop.run_id != self.run_id:
            return None, None
        return loop, self.watcher.controller

    def silent(self, duration_s):
        """(the plant or the recorder, seconds) if one, heard before, has reported nothing
        for longer than SILENCE_S while the plant's run of ``duration_s`` (0: endless) has
        not ended; else None."""
        if 0 < duration_s <= self.plant_sim_s:
            return None
        now = time.monotonic()
        return next(((node, now - heard) for node, heard in self.heard_s.items()
                     if now - heard > SILENCE_S), None)

    def prepare_switch(self):
        """Once every PREPARE_SWITCH_S, the clients of the controllers that joined the graph
        (Switcher.prepare): a switch to one of them waits for no discovery."""
        if time.monotonic() - self.prepared_s >= PREPARE_SWITCH_S:
            self.switcher.prepare()
            self.prepared_s = time.monotonic()

    def answer(self, request):
        """The answer to a request of sus switch (sus.run_control), carried out by this
        node, which has discovered the run."""
        from sus.cli.switch import answer
        return answer(self.switcher, request)

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
