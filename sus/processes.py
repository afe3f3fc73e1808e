"""Node processes of a run: their command lines, environment, the recorder, and stopping them.

Shared by ``sus up`` and ``sus bench``. Every process is started in its own session (so a
Ctrl-C reaches only the program that started it, which stops them in order) and stopped
by its PID: SIGINT (SIGTERM while it starts), then SIGKILL if it has not ended within a
timeout or on a Ctrl-C meanwhile.
"""

import errno
import math
import os
import secrets
import shutil
import signal
import subprocess
import sys
import time

from sus.domain import held_descriptors
from sus.topics import SENSOR_TYPES, TYPES, resolved

# Longer than a node waits for acknowledgements (sus.topics.ACK_PATIENCE_S).
STOP_TIMEOUT_S = 15.0
# The recorder may be writing a backlog of a lockstep run that went faster than it.
RECORDER_STOP_TIMEOUT_S = 300.0
# A process started less than this long ago is stopped with SIGTERM, not SIGINT [s]: it may
# still be in CPython's own start-up, where a SIGINT is fatal and loud (a traceback and
# "Fatal Python error: init_import_site"), SIGTERM ends it without a word. Seen there from
# 0.02 to 0.15 s after its start on a 2-core machine at a load of 5; a sus node that has
# started notes SIGTERM as it notes SIGINT (sus.nodes.stopping). One that has run longer
# gets SIGINT, which a user's controller and a wrapper (ros2 run passes it on to its child)
# expect; what a wrapper ended by SIGTERM leaves of its session is killed (stop).
STARTING_S = 2.0
# How often stop() looks at the processes it waits for [s], and after how long it says
# what it waits for.
STOP_POLL_S = 0.05
STOP_NOTICE_S = 3.0
# Names, in a process started held (start), the pipe it waits on until released.
HOLD_ENV = 'SUS_HOLD_FD'
# What a recorder of a run records, NAME:TYPE so that it subscribes before the nodes start:
# the topics of docs/topics.md, in the root namespace.
RECORDED_TOPICS = tuple(f'{resolved(name)}:{kind}' for name, kind in TYPES.items())
# What the plant's emulated sensors publish (publish_sensors), recorded in sensor mode.
RECORDED_SENSOR_TOPICS = tuple(f'{resolved(name)}:{kind}' for name, kind in SENSOR_TYPES.items())
RECORDER_NODE = 'recorder'
# The arguments of a sus node that leave the scheduler alone.
ORDINARY_PRIORITY = ('-p', 'realtime_priority:=0')
# Below the plant's and the controller's (50) and the road's (45), above every ordinary
# process: a recorder starved of CPU for seconds would need more than the writers keep.
RECORDER_PRIORITY = 40


def new_run_id():
    """A name for a run, unique on this host and across hosts in all likelihood: when it
    started (UTC) and 24 random bits, e.g. ``20261221T064500-3fa2c1``."""
    return f'{time.strftime("%Y%m%dT%H%M%S", time.gmtime())}-{secrets.token_hex(3)}'


def node_command(node, ros_args):
    """Command line of the sus node ``node`` (road, plant, controller) with ``ros_args``."""
    return [sys.executable, '-m', f'sus.nodes.{node}', '--ros-args', *ros_args]


def paced_priority(mode):
    """The arguments of the road and the controller of a run in ``mode`` (paced by the
    plant) on their priority: ordinary in lockstep, whose time is simulated, whose results
    are the same however it is scheduled, and which goes as fast as its nodes do. At
    SCHED_FIFO, they held both CPUs of a 2-core machine from everything else. (The plant
    sees its mode itself.)"""
    return ORDINARY_PRIORITY if mode == 'lockstep' else ()


def recorder_command(bag, description_file, topics=RECORDED_TOPICS):
    """Command line of a recorder writing ``topics`` (``NAME:TYPE``) to the bag folder
    ``bag``, with the run description (YAML) in ``description_file``."""
    return [sys.executable, '-m', 'sus.cli.main', 'record', '-o', str(bag),
            '--metadata-file', str(description_file),
            '--realtime-priority', str(RECORDER_PRIORITY), *topics]


def ros_environment(domain_id=None):
    """This process's environment for the nodes: discovery on this host unless the
    environment says otherwise, ``domain_id`` as ROS_DOMAIN_ID if given, unbuffered output."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def start(command, env, held=False, **popen_args):
    """Start ``command`` in a session of its own, holding this process's domain claims
    (sus.domain) while it runs, and ending with this process (SIGHUP, sus.with_parent)
    should it be killed; returns the Popen, ``started_s`` its start (monotonic).
    FileNotFoundError, as Popen raises it, for a program not found.

    ``held``: a sus node (or recorder) does its imports, most of a second, then waits
    before it joins the graph until ``release(process)``; it ends quietly, status 0, if it
    is stopped, or this process ends, before."""
    env = os.environ if env is None else env
    if shutil.which(command[0], path=env.get('PATH')) is None:
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), command[0])
    descriptors = held_descriptors()
    if held:
        waits_on, hold = os.pipe()
        env, descriptors = {**env, HOLD_ENV: str(waits_on)}, (*descriptors, waits_on)
    try:
        process = subprocess.Popen(
            [sys.executable, '-m', 'sus.with_parent', str(os.getpid()), *command], env=env,
            start_new_session=True, pass_fds=descriptors, **popen_args)
    except BaseException:
        if held:
            os.close(hold)
        raise
    finally:
        if held:
            os.close(waits_on)
    process.started_s = time.monotonic()
    process.hold = hold if held else None
    return process


def release(process):
    """Let ``process``, started held, go on (to join the graph); nothing if it was not
    held, or was released already."""
    _let_go(process, b'1')


def _let_go(process, word=b''):
    """Close ``process``'s hold, ``word`` written first: released, or (none) called off."""
    hold, process.hold = getattr(process, 'hold', None), None
    if hold is None:
        return
    try:
        os.write(hold, word)
    except BrokenPipeError:
        pass   # it ended while held
    finally:
        os.close(hold)


def released():
    """In a process ``start`` started held, wait until it is released: False if it never
    will be (its starter called it off, or ended). True at once in any other process."""
    descriptor = os.environ.pop(HOLD_ENV, None)
    if descriptor is None:
        return True
    with open(int(descriptor), 'rb', buffering=0) as hold:
        return hold.read(1) == b'1'


def stop(processes, timeout_s=STOP_TIMEOUT_S, program='sus', interrupted=None, spin=None):
    """Stop each running process by PID, wait, SIGKILL the stragglers; returns {name: exit
    status}.

    ``processes`` is {name: Popen}. Each gets SIGINT, or SIGTERM if ``start`` started it
    less than STARTING_S ago, then SIGCONT: a process stopped (SIGSTOP, Ctrl-Z) wakes and
    takes the signal. Past STOP_NOTICE_S it says in one line what it waits for. What is
    still running after ``timeout_s``, or once ``interrupted()`` (if given) is true or a
    KeyboardInterrupt comes (a Ctrl-C: raised again after), is killed with its whole process
    group (its session, as ``start`` made it), so that a wrapper such as ``ros2 run`` takes
    its child along; so is what is left of the session of one started by ``start`` that
    ended. ``spin(seconds)`` (time.sleep by default) is what it does between two looks.
    """
    waiting = {name: process for name, process in processes.items() if process.poll() is None}
    for process in waiting.values():
        _let_go(process)   # one still held ends by itself
        # By PID, never reaping it meanwhile (Popen.send_signal would): _ended kills what it
        # leaves of its session while its PID still names it.
        young = time.monotonic() - getattr(process, 'started_s', -math.inf) < STARTING_S
        _signal(process, signal.SIGTERM if young else signal.SIGINT)
        _signal(process, signal.SIGCONT)
        _signal_group(process, signal.SIGCONT)   # a wrapper's child too
    started = time.monotonic()
    end, told = started + timeout_s, False
    try:
        while waiting:
            waiting = {name: process for name, process in waiting.items()
                       if not _ended(process)}
            now = time.monotonic()
            if not waiting:
                break
            if now >= end:
                for name, process in waiting.items():
                    print(f'{program}: {name} did not stop within {timeout_s:g} s, killing it',
                          file=sys.stderr)
                    kill(process)
                break
            if interrupted is not None and interrupted():
                _kill_on_ctrl_c(waiting, program)
                break
            if not told and now - started >= STOP_NOTICE_S:
                print(f'{program}: waiting for {_listed(waiting)} to end, {end - now:.0f} s at '
                      f'most (Ctrl-C kills {"it" if len(waiting) == 1 else "them"})',
                      file=sys.stderr, flush=True)
                told = True
            (spin or time.sleep)(STOP_POLL_S)
    except KeyboardInterrupt:
        _kill_on_ctrl_c({name: process for name, process in waiting.items()
                         if process.poll() is None}, program)
        raise
    return {name: process.returncode for name, process in processes.items()}


def _listed(names):
    """'the a', 'the a and the b', 'the a, the b and the c'."""
    names = [f'the {name}' for name in names]
    return names[0] if len(names) == 1 else f'{", ".join(names[:-1])} and {names[-1]}'


def _kill_on_ctrl_c(processes, program):
    if processes:
        print(f'{program}: killing {_listed(processes)} (Ctrl-C)', file=sys.stderr, flush=True)
    for process in processes.values():
        kill(process)


def _ended(process):
    """Whether ``process`` has ended (reaped); what is left of the session of one that
    ``start`` started (a wrapper's child) is killed first, while the PID of its leader, not
    yet reaped, still names it."""
    if process.returncode is not None:
        return True
    if hasattr(process, 'started_s'):
        try:
            if os.waitid(os.P_PID, process.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None:
                return False
        except ChildProcessError:   # reaped already
            return process.poll() is not None
        _signal_group(process, signal.SIGKILL)
    return process.poll() is not None


def _signal(process, number):
    try:
        os.kill(process.pid, number)
    except ProcessLookupError:
        pass   # reaped already, by a wait elsewhere


def _signal_group(process, number):
    try:
        os.killpg(process.pid, number)
    except (ProcessLookupError, PermissionError):
        pass   # gone, or not a group of its own


def signal_running(processes, number):
    """Send signal ``number`` to each of ``processes`` ({name: Popen}) still running, by PID."""
    for process in processes.values():
        if process.poll() is None:
            _signal(process, number)


def kill(process):
    """SIGKILL ``process`` and its process group, then reap it."""
    _signal_group(process, signal.SIGKILL)
    process.kill()   # one not in a group of its own
    process.wait()
