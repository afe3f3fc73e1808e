"""Node processes of a run: their command lines, environment, the recorder, and stopping them.

Shared by ``sus up`` and ``sus bench``. Every process is started in its own session (so a
Ctrl-C reaches only the program that started it, which stops them in order) and stopped
by its PID: SIGINT, then SIGKILL if it has not ended within a timeout.
"""

import errno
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
# What a recorder of a run records, NAME:TYPE so that it subscribes before the nodes start:
# the topics of docs/topics.md, in the root namespace.
RECORDED_TOPICS = tuple(f'{resolved(name)}:{kind}' for name, kind in TYPES.items())
# What the plant's emulated sensors publish (publish_sensors), recorded in sensor mode.
RECORDED_SENSOR_TOPICS = tuple(f'{resolved(name)}:{kind}' for name, kind in SENSOR_TYPES.items())
RECORDER_NODE = 'recorder'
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


def start(command, env, **popen_args):
    """Start ``command`` in a session of its own, holding this process's domain claims
    (sus.domain) while it runs, and ending with this process (SIGHUP, sus.with_parent)
    should it be killed; returns the Popen. FileNotFoundError, as Popen raises it, for a
    program not found."""
    if shutil.which(command[0], path=(os.environ if env is None else env).get('PATH')) is None:
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), command[0])
    return subprocess.Popen(
        [sys.executable, '-m', 'sus.with_parent', str(os.getpid()), *command], env=env,
        start_new_session=True, pass_fds=held_descriptors(), **popen_args)


def stop(processes, timeout_s=STOP_TIMEOUT_S, program='sus'):
    """SIGINT to each running process by PID, wait, SIGKILL the stragglers.

    ``processes`` is {name: Popen}; a straggler's whole process group (its session, as
    ``start`` made it) is killed, so that a wrapper such as ``ros2 run`` takes its child
    along. Returns {name: exit status}.
    """
    for process in processes.values():
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    end = time.monotonic() + timeout_s
    for name, process in processes.items():
        try:
            process.wait(max(end - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired:
            print(f'{program}: {name} did not stop within {timeout_s:g} s, killing it',
                  file=sys.stderr)
            kill(process)
    return {name: process.returncode for name, process in processes.items()}


def kill(process):
    """SIGKILL ``process`` and its process group, then reap it."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()
