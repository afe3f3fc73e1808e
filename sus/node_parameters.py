"""The nodes' own parameters: type, unit, range and meaning of each, without ROS.

Their defaults are in config/nodes.yaml, one section per node name; the parameters of the
core objects a node builds (vehicle.*, damper.*, a law's, a road's, ...) are in the schema
beside those objects (sus.config.SECTIONS). sus.nodes.parameters declares both.
"""

from dataclasses import dataclass
from math import inf

from sus_controller.laws import LAWS
from sus_plant.schema import parameter
from sus_road import ROADS


def _realtime_priority(ignored='where not permitted'):
    return parameter('-', (0, 99), 'SCHED_FIFO priority of the process, 0 to leave the '
                     f'scheduler alone; ignored {ignored}')


def _run_id():
    return parameter(None, None, 'the run this node is part of (sus up and sus bench give '
                     'each run one); on the plant\'s /diagnostics and in the bag')


def _wait_for_node(what):
    return parameter(None, None, f'{what} only once the node of this name (e.g. a recorder) '
                     'subscribes to its topics; empty: do not wait')


@dataclass(frozen=True, kw_only=True)
class PlantParameters:
    mode: str = parameter(None, None, 'realtime: steps paced by the monotonic clock; '
                          'lockstep: step k waits for the command answering state k',
                          choices=('realtime', 'lockstep'))
    # 1e7 s: 116 days of steps, counted in int64 nanoseconds with room to spare.
    duration_s: float = parameter('s', (0.0, 1e7), 'run length; 0 runs until stopped')
    command_timeout_s: float = parameter(
        's', (0.001, 3600.0), 'lockstep: longest wait for the command answering a step '
        'before stepping with the last command (counted as a timeout)')
    wait_for_controller: bool = parameter(
        None, None, 'start only once a command answers state 0; if false, start at once, '
        'at the fail-safe current')
    wait_for_node: str = _wait_for_node('start')
    realtime_priority: int = _realtime_priority(
        'where not permitted and in lockstep mode (its time is simulated); above 0, the '
        'CPUs are also kept out of deep idle while the loop runs (/dev/cpu_dma_latency, '
        'where permitted)')
    run_id: str = _run_id()
    # 100 000 steps: 100 s at 1 kHz.
    watchdog_timeout_steps: int = parameter(
        'steps', (1, 100_000), 'the fail-safe current is applied at a step whose newest '
        'command answers a state more than this many steps back')
    publish_sensors: bool = parameter(
        None, None, "also publish what the vehicle's sensors read (sensors/*, parameters "
        'sensors.* from sensors.yaml), right after the truth')
    fail_safe_current_A: float = parameter(
        'A', (0.0, inf), 'coil current of every damper while no controller commands (before '
        'the first command, and when the watchdog trips); at most damper.current_max_A')
    owner: str = parameter(
        None, None, "the controller owning the dampers, as its commands' frame_id names it "
        "(our controllers: their node name, e.g. /controller): only its commands are applied. "
        'Empty: the first controller to command. Set at run time to hand the dampers over '
        '(sus switch does), make before break', changeable=True)


@dataclass(frozen=True, kw_only=True)
class ControllerParameters:
    law: str = parameter(None, None, 'control law; its parameters are in the section of that '
                         'name', choices=tuple(sorted(LAWS)))
    handover: str = parameter(
        None, None, 'on activation, state: answer at once the newest state received while '
        'inactive; hold: answer from the next state on, the plant holding the last command '
        'meanwhile', choices=('state', 'hold'))
    initial_state: str = parameter(None, None, 'lifecycle state the node brings itself to at '
                                   'start-up', choices=('active', 'inactive', 'unconfigured'))
    measurement: str = parameter(
        None, None, "truth: read the plant's states; sensors: read only its sensor topics, "
        'through the estimator (estimator.* from sensors.yaml)', choices=('truth', 'sensors'))
    wait_for_node: str = _wait_for_node('answer states')
    realtime_priority: int = _realtime_priority()
    run_id: str = _run_id()
    compute_delay_s: float = parameter('s', (0.0, 1.0), 'busy-wait before each command, to '
                                       'emulate slower compute')


@dataclass(frozen=True, kw_only=True)
class RoadParameters:
    profile: str = parameter(None, None, 'road profile; its parameters are in the section of '
                             'that name', choices=tuple(sorted(ROADS)))
    # With a tick's steps, below the depth of the road topic's QoS (sus.nodes.interface.
    # ROAD_READER_QOS), which the road node checks.
    lead_steps: int = parameter('steps', (1, 100), 'how many plant steps beyond the next '
                                '/clock tick the road is published')
    wait_for_node: str = _wait_for_node('answer /clock')
    realtime_priority: int = _realtime_priority()
    run_id: str = _run_id()


#: Each node's own parameters, by its section in config/nodes.yaml.
NODES = {'plant': PlantParameters, 'controller': ControllerParameters, 'road': RoadParameters}
