"""How every node process of sus starts and ends: ``run_node``.

The road, plant and controller, the recorder (``sus record``, ``ros2 run sus recorder``),
the player (``sus play``, ``ros2 run sus player``) and the replay harness (``sus
replay-test``) all run through it, so that each ends alike on SIGINT or SIGTERM (see
sus.nodes.stopping), says a user's mistake in one line and exits rather than hangs at its
end. A tool's own node (sus up's, sus switch's, sus bench's) is made by ``tool_node``, with
the nodes' Fast DDS profile.
"""

import faulthandler
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from sus.config import ConfigError
from sus.domain import environment_domain_id
from sus.fast_dds import use_fast_dds_profiles
from sus.node_parameters import NODES
from sus.nodes.announce import Announcer
from sus.nodes.graph import AnotherRun
from sus.nodes.parameters import check_params_files
from sus.nodes.realtime import place_threads
from sus.nodes.stopping import note_signals
from sus.processes import released

# How long a node may take to end beyond its wait for acknowledgements [s], and to be torn
# down after it: past it, it prints where it hangs and exits with status 1, rather than wait
# to be killed without a word.
END_MARGIN_S = 4.0


def watch_end(patience_s=0.0):
    """From now on, past ``patience_s`` + END_MARGIN_S, print where every thread is and
    exit with status 1 (replaces the previous watch)."""
    faulthandler.dump_traceback_later(patience_s + END_MARGIN_S, exit=True)


def close_publications(node):
    """The end of a node of the set: report the counts of ``node.publications`` and wait for
    the acknowledgements (Publications.close), watched for their patience; returns 0."""
    watch_end(node.publications.patience_ns / 1e9)
    node.publications.close()
    return 0


def tool_node(name, domain_id=None):
    """(context, node ``name``) of a tool's own participant on ``domain_id`` (default
    ROS_DOMAIN_ID): sus's Fast DDS profile, as the nodes have (sus.fast_dds), in a context
    of its own, the signals left to the tool. ConfigError if sus's config/ is not found."""
    use_fast_dds_profiles()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    # Its lines are the tool's output, not /rosout's; and a second node of the name (sus up
    # joining anew) would have rcl warn that its logger's publisher is registered already.
    node = rclpy.create_node(name, context=context, enable_rosout=False)
    place_threads()   # its DDS threads, which inherited the tool's priority
    return context, node


def run_node(program, make_node, run, args=None, end=close_publications,
             errors=(ConfigError, AnotherRun)):
    """What every node process does: build the node from the command line (``make_node(
    argv)``), ``run(node, executor)`` until it is done or shut down (SIGINT and SIGTERM are
    noted, not raised: the loops ask sus.nodes.stopping.running()), ``end(node)`` (it
    watches itself with watch_end, if its length is bounded, and returns the exit status),
    then tear the node down within END_MARGIN_S.

    A process started held (sus.processes.start) waits, before all of this, until it is
    released.

    Returns the status of ``end``, 0 if the context was shut down from outside, or 2 and one
    line (``program: error: <error>``) if one of ``errors``, a user's mistake (a bad
    parameter, a bag that cannot be read, a domain another run is on), was raised.
    """
    argv = sys.argv if args is None else args
    if not released():
        return 0   # started held by a run that was called off (sus.processes.start)
    try:
        use_fast_dds_profiles()
        environment_domain_id()   # Fast DDS: an error of its own, status 1, past 232
    except (ConfigError, ValueError) as error:
        print(f'{program}: error: {error}', file=sys.stderr)
        return 2
    if program in NODES:
        # rcl reads the --params-file files in rclpy.init: a traceback for one it cannot
        # read, silence for a key no sus node has.
        try:
            check_params_files(argv, program)
        except ConfigError as error:
            print(f'{program}: error: {error}', file=sys.stderr)
            return 2
    # rclpy's own handlers shut the context down from another thread, racing the loop.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    note_signals()
    node = executor = None
    try:
        node = make_node(argv)
        Announcer(node)   # kept by its timer, which the node holds
        executor = EventsExecutor()
        executor.add_node(node)
        run(node, executor)
        return end(node)
    except errors as error:
        print(f'{program}: error: {error}', file=sys.stderr)
        return 2
    except ExternalShutdownException:
        return 0
    finally:
        watch_end()
        # The executor lets go of the node's entities before they are destroyed.
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
