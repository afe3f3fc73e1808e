"""Run road, plant and controller as separate ROS 2 processes, showing progress.

The nodes talk over DDS on the ROS domain of the environment (or --domain-id), with
discovery kept to this host unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise. The run
ends with --duration, or on Ctrl-C: each node gets SIGINT (SIGTERM while it starts), then
SIGKILL if it has not ended within a few seconds, or at once on a second Ctrl-C. A Ctrl-C
or SIGTERM is noted from sus up's first moment (sus.cli.main), even where SIGINT was
inherited ignored; one before the run began is said in a line, exit 130. A node that
ends before the run's end (the plant's, at its duration), whatever its status, stops the
run, said at once. Exits non-zero if any node failed, or if the plant's last statuses say
the emulator did not run as asked (missed steps, road samples late, a second writer under
the owner's name); the steps the controller left the dampers in fail-safe are its own
result, said but no failure. The plant's statuses count from the run's plant only, by
their writer (Progress).

With --record, the recorder starts first and stops last: each node, when it ends, reports
on /diagnostics how many messages it published per topic and waits until the recorder has
acknowledged them; then the recorder takes what DDS holds for it and closes the bag.
"""

import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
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
    paced_priority,
    recorder_command,
    release,
    ros_environment,
    signal_running,
    start,
    stop,
)
from sus.run_control import ControlServer
from sus.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    PARAMETERS,
    PLANT_NODE,
    LoopStatus,
    says_a_refused_set,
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
# How long a plant that ended with status 0 short of its duration is waited for its last
# statuses, sent as it ends, before its end is taken as one during the run [s].
LAST_STATUS_S = 1.0
# sus up itself not taking statuses for longer than this (stopped, starved of CPU) was not
# listening [s]: what it did not hear meanwhile is no silence of the nodes. Stopped for 7 s,
# it said the plant had reported nothing (its writers drop a stopped reader's port, and
# past the lease forget it).
DEAF_S = 1.0
# How long after it listens again its nodes' silence is not counted yet [s]: their writers
# may have forgotten it (the lease, 5 s: config/fastdds.xml) and find it again at its next
# announcements; on a loaded machine the plant's statuses took longer than SILENCE_S.
REFOUND_S = 5.0
# sus up not listening for longer than this makes itself a new participant (Progress.
# _rejoin): well inside the lease, past which the nodes forget it [s].
REJOIN_S = 2.0
# A run whose plant has sent no status this long after its nodes were started has not begun:
# the plant waits for a road or a controller that does not come (stopped, hung). Its start
# took 2-5 s on the loaded 2-core VM [s].
BEGIN_S = 30.0
# How long the plant's last statuses, on their way as its process ends, are taken for [s].
TAKEN_S = 0.1
# How often the loop that spins sus up's node takes the /diagnostics it holds [s].
TAKE_S = 0.01
# What a process that sus up stopped ends with when it took the stop as a stop: 0, killed by
# the signal, or the 128 + signal of a Python program that took it as a KeyboardInterrupt
# (a recorder stopped while it started).
STOPPED_STATUSES = (0, -signal.SIGINT, -signal.SIGTERM, 128 + signal.SIGINT,
                    128 + signal.SIGTERM)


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
    paced = ['-p', 'use_sim_time:=true', *paced_priority(args.mode)]
    node_args = {
        'road': ['-p', f'profile:={args.road}', *paced],
        'controller': ['-p', f'law:={args.controller}', '-p',
                       f'measurement:={args.measurement}', *paced],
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


def check_duration(args):
    """ConfigError for a --duration other than 0 (until stopped) shorter than one step of
    the plant the run's params files make (sus.config.load_model, as sus simulate reads
    them): the plant would run no step, or read a number too small for a double (1e-320)
    as a string, once every node has started."""
    from sus.config import ConfigError, default_files, load_model

    if args.duration == 0.0:
        return
    _, options = load_model(default_files('vehicle') + [Path(f) for f in args.params_file])
    if args.duration < options['step_s']:
        raise ConfigError(f'--duration: {args.duration:.12g} s is shorter than one plant step '
                          f'({options["step_s"]:g} s)')


def main(args):
    from sus.bag.errors import BagError
    from sus.bag.writer import check_bag_folder
    from sus.nodes.main import END_MARGIN_S

    check_params_files(args)
    check_duration(args)
    made = args.record is not None and not args.record.exists()
    if args.record:
        # Refused before anything starts: a recorder that cannot write would leave the
        # nodes waiting for it. Made by the recorder: a SIGKILL while the nodes are held
        # left an empty folder.
        try:
            check_bag_folder(args.record)
        except BagError as error:
            say(f'sus up: error: --record: {error}', sys.stderr)
            return 2
    teardown = []   # sus up's ROS node, torn down once the run's verdict is said
    status = 1
    try:
        with run_domains(args.domain_id, 1, 'sus up') as domain:
            args.domain_id = domain
            status = _run(args, teardown)
    finally:
        if made and recorded_nothing(args.record):
            # Stopped before the recorder wrote anything: as sus record, which makes its bag
            # folder only once it records, leaves no folder.
            args.record.rmdir()
        for close in teardown:
            if not ended_within(close, END_MARGIN_S):
                # Seen once, in Fast DDS, after sus up had been starved of CPU for 9 s
                # beside a stopped recorder: the interpreter's own end would wait on it too.
                say(f'sus up: its ROS node did not close within {END_MARGIN_S:g} s (hung in '
                    "the DDS library's teardown): ended without it", sys.stderr)
                os._exit(status)
    return status


def ended_within(function, timeout_s):
    """Whether ``function()``, called in a thread of its own, returned within ``timeout_s``
    [s] (it is left running if not)."""
    thread = threading.Thread(target=function, name=function.__name__, daemon=True)
    thread.start()
    thread.join(timeout_s)
    return not thread.is_alive()


def recorded_nothing(bag):
    """Whether the bag folder ``bag`` is there and empty."""
    return bag.is_dir() and not any(bag.iterdir())


def _run(args, teardown):
    """The run of sus up ``args``; its exit status. Its ROS node's teardown is appended to
    ``teardown``, for after the verdict."""
    from sus.cli.switch import PRIORITY as SWITCH_PRIORITY
    from sus.nodes.realtime import tune_process
    from sus.nodes.stopping import note_signals, signals_received

    env = ros_environment(args.domain_id)
    run_id = new_run_id()
    recorder, processes, progress, description, control = {}, {}, None, None, None
    fault = ''   # why the run was stopped before its end
    said = set()   # the processes whose end the fault says already
    stopped = set()   # the processes sus up stopped (signalled) at the end
    other_runs = ''   # the other run that had come onto the domain before the stop
    began = False   # whether the run's processes were released (start, held)
    deactivated = ''   # the controller in charge deactivated from outside the run, said
    left = ''   # the controller in charge, not started by this run, gone from the graph, said
    # Ctrl-C and SIGTERM are noted, never raised: whatever has started is stopped, the
    # process a Ctrl-C came in the middle of starting included. sus.cli.main notes them
    # from sus up's first moment: one noted before is kept.
    note_signals(forget=False)
    try:
        if signals_received():
            return 130   # stopped before the run began (said below)
        # Quiet until the run starts: a status heard before is another run's.
        progress = Progress(env, run_id, processes, quiet=True,
                            recorder=RECORDER_NODE if args.record else None)
        # Above ordinary processes, so that its node keeps up with discovering the run for
        # sus switch (below the nodes and the recorder); the nodes it starts set their own.
        tune_process(SWITCH_PRIORITY, children_ordinary=True)
        # The recorder and the nodes start now, held before they join the graph: their
        # imports, most of a second each, while this node listens to it.
        if args.record:
            description = tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False)
            description.close()
            describe_run(args, run_id, description.name)
            topics = RECORDED_TOPICS + (
                RECORDED_SENSOR_TOPICS if args.measurement == 'sensors' else ())
            recorder['recorder'] = start(recorder_command(args.record, description.name, topics),
                                         env, held=True,
                                         stdout=subprocess.DEVNULL if args.quiet else None)
        # Own sessions: a Ctrl-C reaches this process only, which stops the nodes in order.
        for node, command in node_commands(args, run_id).items():
            if signals_received():
                break
            processes[node] = start(command, env, held=True)
        # Before anything joins the graph: runs that share a domain take each other's
        # messages.
        other_runs = progress.other_runs_before()
        if signals_received():
            return 130
        if other_runs:
            say(f'sus up: error: ROS domain {progress.domain_id} has a run on it already '
                f'({other_runs}): give this one a --domain-id of its own, or stop that one',
                sys.stderr)
            return 2
        progress.quiet = args.quiet
        if not args.quiet:
            say(f'sus up: run {run_id} on ROS domain {progress.domain_id}')
        # sus switch of this user reaches the nodes through this run's node, discovered.
        control = ControlServer(progress.domain_id)
        # The recorder first: it subscribes to its fixed topics before any node publishes
        # (the nodes wait for it, wait_for_node).
        for process in (*recorder.values(), *processes.values()):
            release(process)
        began = True
        nodes_started_s = time.monotonic()
        while not signals_received():
            progress.show(POLL_S)
            progress.look_at_graph()
            control.serve(progress.answer)
            ended = {node: p.returncode for node, p in processes.items() if p.poll() is not None}
            if progress.deactivated and not deactivated:
                # Left to run: the plant's fail-safe, which a user may be trying out.
                deactivated = progress.deactivated
                say(f'sus up: error: {deactivated} was deactivated from outside this run (a '
                    f'lifecycle transition by another process; sus switch goes through this '
                    f'sus up): the plant applies the fail-safe current until a controller '
                    f'commands', sys.stderr)
            if progress.left and not left:
                left = progress.left
                say(f'sus up: error: {left}, the controller in charge, has left the graph '
                    f'(killed, or ended): the plant applies the fail-safe current until a '
                    f'controller commands', sys.stderr)
            if ended.get('plant') == 0 and args.duration > 0 and \
                    not progress.reached(args.duration):
                # Its last statuses, sent as it ended, may be on their way still.
                progress.show(LAST_STATUS_S, until=lambda: progress.reached(args.duration))
            # A plant this node never heard from ended with 0 at its end too: a short
            # lockstep run's can be over before this node has discovered it.
            early = {node: code for node, code in ended.items()
                     if not (node == 'plant' and code == 0 and (
                         progress.reached(args.duration) or PLANT_NODE not in progress.heard_s))}
            if early.get('plant') == 0 and not progress.heard_lately():
                fault = f'the plant ended (status 0) while sus up was not listening (for ' \
                        f'{progress.deaf[0]:.0f} s: stopped, or starved of CPU): its ' \
                        f'last statuses did not come, whether the run was as asked is not ' \
                        f'known (the plant\'s log says)'
                said.add('plant')
            elif early:
                # Any node that ends before the run's end (the plant's, at its duration),
                # whatever its status: a bystander's lifecycle shutdown of the controller
                # ends it with 0, and left the plant in fail-safe for the rest of the run.
                fault = f'{_listed(early)} ended during the run ({_statuses(early)})' \
                        f'{progress.when()}'
                said.update(early)
            elif 'plant' in ended:
                break   # the run's end
            # Each fault stops the run at once, said at once, not at its end.
            elif progress.other_runs:
                # Nothing of this run can be trusted from here on.
                fault = f'another run came onto ROS domain {progress.domain_id} ' \
                        f'({progress.other_runs}); this one stopped'
            elif progress.foreign_owner:
                # Someone took the dampers: the run is no longer the controller's.
                fault = f'the dampers were handed to {progress.foreign_owner} from outside ' \
                        f'this run (the plant\'s owner parameter set by another process; ' \
                        f'sus switch goes through this sus up); this one stopped'
            elif recorder and recorder['recorder'].poll() is not None:
                # Nothing more is recorded. Status 2 before its first status: it refused to
                # start, its line above says why (another run's bag made there meanwhile).
                code = recorder['recorder'].returncode
                refused = code == 2 and RECORDER_NODE not in progress.heard_s
                fault = f'the recorder ended during the run (status {code}); ' + (
                    'it refused its bag folder (its line above): nothing of this run is '
                    'recorded' if refused else f'{args.record} holds what it wrote until '
                                               f'then (sus bag info, sus bag repair)')
                said.add('recorder')
            elif progress.recording.stalled:
                fault = f'{progress.recording.stalled}; {args.record} holds what it ' \
                        f'recorded until then (sus bag info)'
            elif silent := progress.silent(args.duration):
                fault = f'the {silent[0]} has reported nothing for {silent[1]:.0f} s (stopped, ' \
                        f'or starved of CPU: docs/deployment.md)' + (
                            f'; {args.record} holds what it recorded until then (sus bag '
                            f'info)' if args.record else '')
            elif progress.not_begun(nodes_started_s):
                fault = f'the run has not begun {BEGIN_S:g} s after its nodes started: the ' \
                        f'plant has not stepped (it waits for its road or its controller: ' \
                        f'its lines above say which)'
            if fault:
                say(f'sus up: error: {fault}', sys.stderr)
                break
    finally:
        if signals_received():
            say('sus up: stopping' if began else 'sus up: stopped before the run began',
                sys.stderr)
        if progress is not None:
            other_runs = progress.other_runs
        stopped = {name for name, process in {**processes, **recorder}.items()
                   if process.poll() is None}
        if control is not None:
            control.close()
        # A signal but the one that stopped the run (a second Ctrl-C, even one that came
        # with the first) kills what is left at once; meanwhile this node takes the nodes'
        # last statuses.
        stopped_by = min(signals_received(), 1)
        spin = time.sleep if progress is None else progress.show
        # A recorder stopped (SIGSTOP) is woken first: it takes the nodes' reports of what
        # they published, sent as they stop, while they wait for it; its bag's account
        # then says what it lacks.
        signal_running(recorder, signal.SIGCONT)
        codes = stop(processes, program='sus up',
                     interrupted=lambda: signals_received() > stopped_by, spin=spin)
        # The recorder is killed only on a signal more: the first beyond the stop is passed
        # on as its own second, which closes the bag with what it holds (killed, the bag
        # was left without its summary and metadata.yaml).
        passed_on = []

        def spin_recorder(seconds):
            if not passed_on and signals_received() > stopped_by:
                signal_running(recorder, signal.SIGINT)
                passed_on.append(True)
            spin(seconds)

        codes.update(stop(recorder, RECORDER_STOP_TIMEOUT_S, program='sus up',
                          interrupted=lambda: signals_received() > stopped_by + 1,
                          spin=spin_recorder))
        if progress is not None:
            # What the plant sent as it ended, taken before the verdict, not left unread.
            progress.show(TAKEN_S)
            progress.take(last=True)
            teardown.append(progress.close)
        # Stopped before its end, by its statuses (a run of no --duration ends when stopped).
        cut_short = bool(stopped_by) and progress is not None and (
            progress.plant_sim_s == 0.0 or args.duration > 0
            and not progress.reached(args.duration))
        if description is not None:
            os.unlink(description.name)
    ends = end_lines(codes, stopped, said, args.record)
    failed = bool(ends) or any(node in said for node in codes)
    for line in ends:
        say(f'sus up: error: {line}', sys.stderr)
    run_fault = False
    # Each verdict is said, whatever else was. Not if another run had come onto the domain
    # before the stop: its commands and clock are in the plant's statuses.
    # Its last statuses not heard (sus up stopped meanwhile): the plant's log says more.
    as_of = '' if progress is None or progress.heard_lately() else \
        f"as of the plant's last status heard (sim time {progress.plant_sim_s:.3f} s): "
    if not other_runs:
        said_of_run, run_fault = verdict(*progress.last_statuses(), deactivated)
        if said_of_run:
            say(f'sus up: {"error: " if run_fault else ""}{as_of}{said_of_run}', sys.stderr)
    if progress is not None and progress.set_at_run_time:
        # Said by each node as it was made; at the end, as a bench fails such a run: the
        # figures are not those of the run's description.
        say(f'sus up: parameters were set while it ran: {set_at_run_time(progress)}',
            sys.stderr)
    if args.record and (lost := unsaid_losses(args.record, [fault, *ends])):
        say(f'sus up: error: {lost}', sys.stderr)
        fault = fault or lost
    if failed or fault or run_fault or deactivated or left:
        return 1
    if cut_short:
        # As a program stopped by Ctrl-C ends: not a run of the asked length.
        reached = f'at sim time {progress.plant_sim_s:.3f} s' if not as_of else \
            f"after sim time {progress.plant_sim_s:.3f} s (the plant's last status heard)"
        say(f'sus up: stopped {reached}'
            + (f' of {args.duration:g} s' if args.duration > 0 else ', before the first step'),
            sys.stderr)
        return 130
    return 0


def say(text, stream=None):
    """Print ``text`` as a line to stdout (or ``stream``), at once: a terminal closed or a
    pipe whose reader left (``sus up | head``) loses the line, never the run's stop."""
    try:
        print(text, file=stream or sys.stdout, flush=True)
    except OSError:
        pass


def _listed(nodes):
    """'the a', 'the a and the b', 'the a, the b and the c'."""
    names = [f'the {node}' for node in nodes]
    return names[0] if len(names) == 1 else f'{", ".join(names[:-1])} and {names[-1]}'


def _statuses(codes):
    """'status 0', or 'status 1, 0' of several, in order."""
    return 'status ' + ', '.join(str(code) for code in codes.values())


def end_lines(codes, stopped, said, bag=None):
    """The error lines (without ``sus up: error: ``) of how the processes of a run ended:
    ``codes`` {name: exit status}, ``stopped`` those sus up stopped at the end, ``said``
    those whose end was said already, ``bag`` the run's bag folder (--record) or None.

    A process sus up stopped that took the stop as one (STOPPED_STATUSES) is no fault,
    nor one that ended by itself with 0; a recorder that ended otherwise (killed by a
    second Ctrl-C, or by sus up after its timeout) may have left its bag unclosed, which
    ``sus bag repair`` closes."""
    lines = []
    for name, code in codes.items():
        if name in said or code in (STOPPED_STATUSES if name in stopped else (0,)):
            continue
        line = f'the {name} ' + ('was killed (status -9)' if code == -signal.SIGKILL
                                 else f'exited with status {code}')
        if name == 'recorder' and bag is not None and Path(bag).is_dir() \
                and any(Path(bag).iterdir()):
            # Killed by a third Ctrl-C after it had closed its bag: "killed" alone had the
            # bag taken for unclosed.
            line += f'; {bag} was closed before, with its metadata.yaml' \
                if (Path(bag) / 'metadata.yaml').exists() else \
                f'; {bag} was left unclosed, without its metadata.yaml (sus bag repair)'
        lines.append(line)
    return lines


# A real-time run fails when more than this share of its steps were missed or stepped on a
# late road sample: the goal of 99.9 % in time (docs/deployment.md). Fewer are said.
TOLERATED_LATE_FRACTION = 1e-3


def verdict(loop, controller, deactivated=''):
    """(one line of how the run was not what was asked, '' if it was; whether that is the
    emulator's fault) from the plant's last LoopStatus and ControllerStatus (None: none came);
    ``deactivated``: the controller deactivated from outside the run ('' if none).

    The emulator's: missed steps and road samples late (in real time more than
    TOLERATED_LATE_FRACTION of the steps), commands of a second writer under the owner's
    name, commands of another node's writer under it (an impersonation, never applied),
    road samples of another writer (never stepped on).
    The controller's own result: the steps the plant held the fail-safe current, its
    commands having stopped, come late or been rejected (but for those while the plant
    itself was a step or more behind); in lockstep, the steps that waited
    for its command past ``command_timeout_s`` and applied its last one.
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
    if loop is not None and loop.road_samples_foreign:
        # Never stepped on, but someone on the domain published a road.
        clauses.append(f'{loop.road_samples_foreign} road samples of another writer than the '
                       f"run's road ignored")
        fault = True
    if controller is not None and controller.commands_duplicated:
        clauses.append(f'a second writer commanded as {controller.owner or "the owner"} '
                       f'({controller.commands_duplicated} duplicated commands)')
        fault = True
    if controller is not None and controller.commands_impersonated:
        # Never applied, but someone on the domain tried to drive the dampers.
        clauses.append(f'{controller.last_impersonation} ({controller.commands_impersonated} '
                       f'commands)')
        fault = True
    if controller is not None and controller.commands_of_strangers_ignored:
        # Never applied: said, as someone on the domain tried to drive the dampers.
        clauses.append(f'{controller.commands_of_strangers_ignored} commands of controllers '
                       f'never given the dampers ignored (the latest of '
                       f'{controller.last_stranger})')
    if controller is not None and controller.fail_safe_steps:
        whose = f'since {deactivated} was deactivated from outside the run, and any before' \
            if deactivated else "the controller's"
        # A plant stopped or starved catches up faster than a controller answers.
        behind = (loop.fail_safe_steps_behind or 0) if loop is not None else 0
        own = controller.fail_safe_steps - behind
        if behind:
            whose = ', '.join(([f'{own} {whose}'] if own > 0 else [])
                              + [f'{behind} while the plant itself was behind'])
        clauses.append(f'{controller.fail_safe_steps} steps in fail-safe ({whose})')
    if loop is not None and loop.mode == 'lockstep' and loop.command_timeouts:
        # Each stepped on with the last command: the run is not the one a faster controller
        # makes, number for number.
        clauses.append(f'{loop.command_timeouts} command timeouts (the controller\'s: those '
                       f'steps applied its last command)')
    return '; '.join(clauses), fault


def unsaid_losses(bag, said):
    """What the run's ``bag`` lacks (``losses``), unless a line of ``said`` (what sus up
    said of the run's end) names the bag already or it holds nothing. A plant stopped past
    the lease ended a run with its bag short by 25 783 states, said only as the plant's
    end."""
    if recorded_nothing(bag) or any(str(bag) in line for line in said):
        return ''
    return losses(bag)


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

    def window(value):
        # A status sent as the plant stops may have no step in its window: nan, said as -.
        return '-' if status.window_steps == 0 else shown(value, '.0f')

    return (f'[sim {shown(status.sim_time_s, ".3f")} s] '
            f'{shown(status.window_steps)} steps/s, '
            f'lateness p50/p99/max {window(status.window_lateness_us)} us, '
            f'latency p50/p99/max {window(status.window_latency_us)} us, '
            f'missed {shown(status.missed_steps)}, '
            f'commands in time {shown(status.commands_in_time_percent, ".3f")} %, '
            f'rejected {shown(status.commands_rejected)}: {status.message}'
            + (f'; fail-safe since step {shown(controller.fail_safe_since_step)}, '
               f'{shown(controller.fail_safe_steps)} steps in fail-safe'
               if controller is not None and controller.fail_safe == 'engaged' else ''))


#: The writer of the run's plant statuses: the plant node in the run's (root) namespace.
PLANT_WRITER = f'/{PLANT_NODE}'
# How long a /diagnostics message of a writer the graph does not name yet is held for its
# name [s]: a writer is named as the graph learns of its node, about when it is matched.
NAMING_S = 2.0
# How often the writers of /diagnostics are asked of the graph while statuses come [s] (a
# query takes some 65 us).
LEARN_WRITERS_S = 0.1


# The parameter sets a run's end names; the others are counted.
SETS_NAMED = 3


def set_at_run_time(progress):
    """The parameter sets ``progress`` heard, as the run's end says them."""
    sets = progress.set_at_run_time
    more = len(sets) - SETS_NAMED
    return '; '.join(sets[:SETS_NAMED]) + (f'; and {more} more' if more > 0 else '')


def plant_statuses_kept(statuses, writer, run_id):
    """(the statuses of a DiagnosticArray that ``writer`` (its node's full name, None if the
    graph does not name it) sent which sus up takes, the plant of another run that they
    show or '', whether they held statuses of the plant that are not taken).

    The plant's statuses count from the writer of the run's plant (PLANT_WRITER) only, as a
    status name and a run id are anyone's to copy: a process that republished the plant's
    statuses rewritten made a failed run pass. A loop status of another run id is taken as
    that run's from any writer: it stops a run, never passes one.
    """
    from sus.topics import parse

    kept, other, dropped = [], '', False
    for raw in statuses:
        status = parse(raw)
        if status.node == PLANT_NODE and writer != PLANT_WRITER:
            if isinstance(status, LoopStatus) and status.run_id != run_id:
                other = f'the plant of run {status.run_id or "(none named)"}'
            else:
                dropped = True
            continue
        kept.append(raw)
    return kept, other, dropped


class _Statuses:
    """A DiagnosticArray's statuses, for StatusWatcher.feed."""

    def __init__(self, status):
        self.status = status


class _TakingExecutor:
    """``executor``, whose spin_once also calls ``take()``: sus switch's waits (Switcher)
    spin it, and see the plant's swaps in the statuses that ``take`` feeds."""

    def __init__(self, executor, take):
        self._executor, self._take = executor, take

    def spin_once(self, timeout_sec=None):
        self._executor.spin_once(
            timeout_sec=TAKE_S if timeout_sec is None else min(timeout_sec, TAKE_S))
        self._take()

    def __getattr__(self, name):
        return getattr(self._executor, name)


class _Participant:
    """sus up's own participant in the run's graph: its node, the /diagnostics it takes with
    each message's writer (sus.nodes.readers.TakeWithWriter), the executor that spins it."""

    def __init__(self, domain_id):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor

        from sus.nodes.main import tool_node
        from sus.nodes.readers import OwnReaders, TakeWithWriter

        self.context, self.node = tool_node('sus_up', domain_id)
        self.joined_s = time.monotonic()
        # Taken here, never by the executor.
        self.readers = OwnReaders(self.node)
        self.diagnostics = self.readers.add(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                            DIAGNOSTICS_DEPTH)
        self.take_with_writer = TakeWithWriter()
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def take(self):
        """(bytes, writer GID) of the oldest /diagnostics message held, or None."""
        taken = self.take_with_writer(self.diagnostics)
        return None if taken is None else (taken[0], taken[2])

    def close(self):
        import rclpy

        self.take_with_writer.destroy()
        self.readers.destroy()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


class _StateAsked:
    """The lifecycle state of node ``name``, asked of it once from ``node``."""

    def __init__(self, node, name):
        from lifecycle_msgs.srv import GetState

        self.node, self.name, self.since = node, name, time.monotonic()
        self.client = node.create_client(GetState, f'{name}/get_state')
        self.future = None

    def label(self):
        """Its state's label once answered, else None (asked once its service is ready)."""
        from lifecycle_msgs.srv import GetState

        if self.future is None and self.client.service_is_ready():
            self.future = self.client.call_async(GetState.Request())
        if self.future is None or not self.future.done():
            return None
        return self.future.result().current_state.label

    def close(self):
        self.node.destroy_client(self.client)


class Progress:
    """Prints a line per 1 Hz /diagnostics message of the plant, and one per change of the
    controller it follows or of its watchdog; watches the recording of the recorder named
    ``recorder`` (None: no recording). ``processes``: the run's node processes, {node: Popen},
    filled as they start.

    /diagnostics is taken with each message's writer (sus.nodes.readers.TakeWithWriter):
    the plant's statuses count from the run's plant only (plant_statuses_kept).
    """

    def __init__(self, env, run_id, processes, quiet=False, recorder=None):
        domain_id = int(env['ROS_DOMAIN_ID']) if env.get('ROS_DOMAIN_ID') else None
        self.participant = _Participant(domain_id)
        self.retired = []   # [(participant, when)] of those left for a new one, closed later
        self.asking = None   # the state of the controller in charge, asked after a rejoin
        self.domain_id = self.participant.context.get_domain_id()
        self.started_ns = time.monotonic_ns()
        self.run_id = run_id
        # What a plant said of other runs on the domain, or a plant of another run.
        self.other_runs = ''
        # The owners this run handed the dampers to (its controller, sus switch through it),
        # and one handed them from outside it, by a parameter set on the plant.
        self.handed = {OWNER}
        self.foreign_owner = ''
        # The controller this run handed the dampers to last, and one deactivated by
        # another process meanwhile ('' if none): its lifecycle transitions are heard.
        self.in_charge = ''
        self.switching = False
        self.deactivated = ''
        self.transitions = None
        # A controller in charge that this run did not start and that left the graph ('' if
        # none), and whether its transitions' writer was seen on this node's graph.
        self.left = ''
        self.in_charge_seen = False
        self.writers = {}   # {GID of a /diagnostics writer: its node's full name}, kept
        self.writers_learnt_s = -math.inf
        self.unnamed = []   # [(when taken, GID, message)] of writers not named yet
        self.ignored = set()   # the writers whose statuses of the plant were said ignored
        self.watcher = StatusWatcher()
        self.recording = RecordingWatch(recorder)
        self.switcher = self._switcher()
        self.prepared_s = -PREPARE_SWITCH_S
        self.quiet = quiet
        self.recorder = recorder
        self.heard_s = {}   # {the plant, the recorder: when its newest status came (monotonic)}
        self.plant_sim_s = 0.0   # the simulated time the plant's newest loop status gave
        self.processes = processes   # the run's node processes, by node, as they start
        self.listened_s = time.monotonic()   # when this node last took its statuses
        self.deaf = (0.0, -math.inf)   # (seconds, when it ended) of its last gap past DEAF_S
        self.set_at_run_time = []   # '<node>: <what it said>' of each parameter set made
        self.hear_transitions(OWNER)

    @property
    def node(self):
        return self.participant.node

    def _switcher(self):
        """sus switch's, on the participant: its clients are kept from one request to the
        next."""
        from sus.cli.switch import Switcher

        return Switcher(self.node, _TakingExecutor(self.participant.executor, self.take),
                        watcher=self.watcher, started=self.participant.joined_s,
                        interrupted=self.cut_short)

    def _rejoin(self):
        """Go on with a participant of its own anew, leaving the one not listening for
        longer than REJOIN_S: the run's nodes may have forgotten that one, and Fast DDS 2.14
        does not always match their writers with it again (2 of 7 tries stopped 12 s heard
        nothing more); a new one is discovered as any is."""
        in_charge, self.in_charge, self.transitions = self.in_charge, '', None
        # Closed once its lease checks on resuming are over: Fast DDS can deadlock when one
        # meets the deletion of an endpoint (config/fastdds.xml).
        self.retired.append((self.participant, time.monotonic()))
        self.participant = _Participant(self.domain_id)
        self.switcher = self._switcher()
        self.prepared_s = -PREPARE_SWITCH_S
        self.hear_transitions(in_charge)
        if PLANT_NODE in self.heard_s:
            # Its transitions meanwhile went to the participant left, if anywhere: asked.
            self.asking = _StateAsked(self.node, in_charge)

    def _heard_state_of_in_charge(self):
        """Once the controller in charge answers its state, asked after a rejoin: one not
        active, not by this run's switch, was deactivated from outside it."""
        label = self.asking.label()
        if label is None and time.monotonic() - self.asking.since < REFOUND_S:
            return
        if label not in (None, 'active') and self.asking.name == self.in_charge:
            self.deactivated = self.in_charge
        self.asking.close()
        self.asking = None

    def other_runs_before(self):
        """What the graph shows of another run on the domain ('' if nothing), once this
        node has listened for DISCOVERY_S: a controller waiting there is left be unless
        it has the name of this run's."""
        from sus.nodes import graph
        from sus.nodes.stopping import signals_received
        self.show(DISCOVERY_S - (time.monotonic_ns() - self.started_ns) * 1e-9,
                  until=signals_received)
        found = graph.writers(self.node)
        problems = [graph.other_runs(found, graph.BEFORE_A_ROAD), self.other_runs]
        if OWNER in found[COMMAND_TOPIC]:
            problems.append(f'{COMMAND_TOPIC} is published by {OWNER}, the name of this '
                            f"run's controller")
        # The nodes wait for the recorder by its name (wait_for_node): another node of it
        # would start the run before this run's recorder subscribes.
        if self.recorder and (self.recorder, '/') in self.node.get_node_names_and_namespaces():
            problems.append(f'a node named /{self.recorder} is on it, the name of this run\'s '
                            f'recorder')
        return '; '.join(problem for problem in problems if problem)

    def show(self, duration_s, until=None):
        """Spin this node for ``duration_s``, or until ``until()`` is true; after a gap
        past REJOIN_S, on a new participant (_rejoin)."""
        end = time.monotonic() + duration_s
        while (remaining := end - time.monotonic()) > 0:
            self.participant.executor.spin_once(timeout_sec=min(remaining, TAKE_S))
            self.take()
            if self.deaf[0] > REJOIN_S and self.deaf[1] > self.participant.joined_s \
                    and not self.switching:
                self._rejoin()
            if self.asking is not None and not self.switching:
                self._heard_state_of_in_charge()
            while self.retired and time.monotonic() - self.retired[0][1] > REFOUND_S:
                self.retired.pop(0)[0].close()
            if until is not None and until():
                break

    def take(self, last=False):
        """Feed on_diagnostics every /diagnostics message this node holds, with its writer;
        one of a writer the graph does not name yet waits NAMING_S for its name (``last``:
        not any more)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message

        now = time.monotonic()
        if now - self.listened_s > DEAF_S:
            self.deaf = (now - self.listened_s, now)
            if self.deaf[0] > REJOIN_S:
                # As a node says it of itself: the progress jumped from one sim time to
                # another, without a word.
                say(f'sus up: back after {self.deaf[0]:.1f} s not running (stopped, or starved '
                    f'of CPU), the plant last heard at sim time {self.plant_sim_s:.3f} s: '
                    f'nothing of the run was watched meanwhile')
        self.listened_s = now
        while (taken := self.participant.take()) is not None:
            data, gid = taken
            try:
                message = deserialize_message(data, DiagnosticArray)
            except Exception:   # bytes out of shape, sent by anyone
                continue
            self.unnamed.append((time.monotonic(), gid, message))
        now = time.monotonic()
        if now - self.writers_learnt_s > LEARN_WRITERS_S:
            # While the writers are there: a plant's last statuses, sent as it ends (all a
            # short lockstep run sends), come as it leaves the graph, unnamed from then on.
            self._learn_writers()
        if not self.unnamed:
            return
        held, looked = [], False
        for taken_s, gid, message in self.unnamed:
            if gid not in self.writers and not looked:
                self._learn_writers()
                looked = True
            writer = self.writers.get(gid)
            # A writer's messages in order: once one waits, so do its later ones.
            if writer is None and not last and now - taken_s < NAMING_S or \
                    any(gid == waiting for _, waiting, _ in held):
                held.append((taken_s, gid, message))
                continue
            self.on_diagnostics(message, writer)
        self.unnamed = held

    def _learn_writers(self):
        from sus.nodes.interface import UNKNOWN_NODE_NAME
        from sus.nodes.readers import writer_gid

        self.writers_learnt_s = time.monotonic()
        plants = 0
        for offer in self.node.get_publishers_info_by_topic(DIAGNOSTICS_TOPIC):
            if offer.node_name != UNKNOWN_NODE_NAME:
                name = f'{offer.node_namespace.rstrip("/")}/{offer.node_name}'
                self.writers[writer_gid(offer.endpoint_gid)] = name
                plants += name == PLANT_WRITER
        if plants > 1:
            # The plant has one: another node named as the plant, whose statuses could not
            # be told from the plant's.
            self.other_runs = f'{DIAGNOSTICS_TOPIC} is written by {plants} nodes named ' \
                              f'{PLANT_WRITER}'

    def on_diagnostics(self, message, writer):
        """Take in the DiagnosticArray ``message`` that ``writer`` (its node's full name,
        None if the graph does not name it) sent."""
        kept, other, dropped = plant_statuses_kept(message.status, writer, self.run_id)
        if other:
            # Seen across hosts too, where no domain claim reaches.
            self.other_runs = other
        if dropped and writer not in self.ignored and not self.other_runs:
            self.ignored.add(writer)
            say(f'sus up: ignoring statuses of the plant written by '
                f'{writer or "a writer the graph does not name"}, not by the run\'s '
                f'{PLANT_WRITER}', sys.stderr)
        for raw in kept:
            node, _, kind = raw.name.partition(': ')
            if kind == PARAMETERS and not says_a_refused_set(raw):
                self.set_at_run_time.append(f'{node}: {raw.message}')
        news = self.watcher.feed(_Statuses(kept))
        # From every status, not its news: an owner set by another process leaves the
        # message as it was ('/controller' keeps the dampers until the new one commands).
        controller = self.watcher.controller
        if controller is not None and controller.owner and controller.owner not in self.handed:
            self.foreign_owner = controller.owner
        for status in news:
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
                # The recorder reports every second from before the nodes start: one stopped
                # before its first status reached this node was never found silent.
                if self.recorder:
                    self.heard_s.setdefault(self.recorder, self.heard_s[PLANT_NODE])
                self.plant_sim_s = status.sim_time_s or 0.0

            # Swaps and the watchdog are the plant's own log lines, not repeated here.
            if isinstance(status, LoopStatus) and not self.quiet:
                # The controller status of the same message is fed already.
                say(loop_line(status, self.watcher.controller))

    def reached(self, duration_s):
        """Whether the plant's statuses say its run of ``duration_s`` (0: endless) was run
        to its end."""
        return 0 < duration_s <= self.plant_sim_s + 1e-6

    def cut_short(self):
        """Why a switch is to end at once ('' if it is not): sus up stopping, or a node of
        the run ended (its run over: a switch in its last second held its end for 10 s)."""
        from sus.nodes.stopping import signals_received

        if signals_received():
            return 'sus up is stopping'
        ended = [node for node, process in self.processes.items() if process.poll() is not None]
        return f'the {ended[0]} ended' if ended else ''

    def heard_lately(self):
        """Whether the plant's statuses came since this node last listened again after a
        gap past DEAF_S (True if it had none, or never heard the plant)."""
        return self.heard_s.get(PLANT_NODE, math.inf) > self.deaf[1]

    def when(self):
        """When, in the run, is now: ' at sim time ...', the plant's simulated time."""
        if PLANT_NODE not in self.heard_s:
            return ", before the plant's first status"
        return f' at sim time {self.plant_sim_s:.3f} s'

    def last_statuses(self):
        """(LoopStatus, ControllerStatus) the plant of this run sent last; None for one not
        come."""
        loop = self.watcher.loop
        if loop is None or loop.run_id != self.run_id:
            return None, None
        return loop, self.watcher.controller

    def not_begun(self, started_s):
        """Whether the plant, its node started at ``started_s`` (monotonic), has sent no
        loop status (it has not stepped) for BEGIN_S while this node listened (counted from
        REFOUND_S after it last listened again)."""
        counted = max(started_s, self.deaf[1] + REFOUND_S)
        return PLANT_NODE not in self.heard_s and time.monotonic() - counted > BEGIN_S \
            and time.monotonic() - self.listened_s <= DEAF_S

    def silent(self, duration_s):
        """(the plant or the recorder, seconds) if one, heard before (the recorder: since
        the plant was first heard), has reported nothing for longer than SILENCE_S while the
        plant's run of ``duration_s`` (0: endless) has not ended, counted from REFOUND_S
        after this node last listened again; else None."""
        now = time.monotonic()
        if 0 < duration_s <= self.plant_sim_s or now - self.listened_s > DEAF_S:
            return None   # ended; or this node stopped since it last listened, not yet again
        counted = self.deaf[1] + REFOUND_S
        return next(((node, now - heard) for node, heard in self.heard_s.items()
                     if now - max(heard, counted) > SILENCE_S), None)

    def look_at_graph(self):
        """Once every PREPARE_SWITCH_S, what has changed on the graph: the clients of the
        controllers that joined it (Switcher.prepare), so that a switch to one of them
        waits for no discovery; and whether the controller in charge left it
        (``check_in_charge``)."""
        if time.monotonic() - self.prepared_s >= PREPARE_SWITCH_S:
            self.switcher.prepare()
            self.check_in_charge()
            self.prepared_s = time.monotonic()

    def check_in_charge(self):
        """Note in ``left`` the controller in charge, if this run did not start it (one
        swapped in, started by hand), once the writer of its transitions has left the graph:
        killed, or ended. This run's own is its process, whose end says it. A controller
        killed just after a swap left the plant in fail-safe for the rest of the run, said
        only as steps in fail-safe."""
        if self.in_charge == OWNER or self.left or self.transitions is None:
            return
        if self.node.count_publishers(self.transitions.topic_name):
            self.in_charge_seen = True
        elif self.in_charge_seen:
            self.left = self.in_charge

    def answer(self, request):
        """The answer to a request of sus switch (sus.run_control), carried out by this
        node, which has discovered the run."""
        from sus.cli.switch import answer, node_name
        target = request.get('switch', {}).get('to') if isinstance(request, dict) else None
        if isinstance(target, str) and target:
            self.handed.add(node_name(target))
        # The transitions of a switch are this run's own.
        self.switching = True
        try:
            reply = answer(self.switcher, request)
        finally:
            self.switching = False
        if reply['status'] == 0:
            self.hear_transitions(node_name(target))
        return reply

    def hear_transitions(self, controller):
        """Hear the lifecycle transitions of ``controller``, now the one in charge: its
        deactivation by another process (``ros2 lifecycle set``), not through this run's sus
        switch, leaves the plant in fail-safe, which would be taken for the controller's
        fault."""
        from lifecycle_msgs.msg import TransitionEvent

        if controller == self.in_charge:
            return
        if self.transitions is not None:
            self.node.destroy_subscription(self.transitions)
        self.in_charge, self.in_charge_seen = controller, False
        self.transitions = self.node.create_subscription(
            TransitionEvent, f'{controller}/transition_event', self.on_transition, 10)

    def on_transition(self, event):
        from lifecycle_msgs.msg import State

        if not self.switching and event.start_state.id == State.TRANSITION_STATE_DEACTIVATING:
            self.deactivated = self.in_charge

    def close(self):
        """Tear the node down (what it holds still is left untaken: take(last=True))."""
        for participant, _ in [(self.participant, None), *self.retired]:
            participant.close()
