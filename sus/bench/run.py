"""Running one bench scenario: recorder, road, plant and the controller under test as
processes, bounded in wall time, recorded to a bag, and read back.

The controller is any command line (it inherits the bench's ROS environment) or the
project's controller node with a law. Whatever it does — publish NaN, stall, crash — the
run ends: the plant's duration, a wall-clock limit, or the controller's exit, and every
process is stopped by its PID (SIGINT, then SIGKILL).
"""

import math
import shlex
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sus.diagnostics import StatusWatcher
from sus.processes import (
    ORDINARY_PRIORITY,
    RECORDER_NODE,
    RECORDER_STOP_TIMEOUT_S,
    new_run_id,
    node_command,
    paced_priority,
    recorder_command,
    ros_environment,
    start,
    stop,
)
from sus.topics import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_DEPTH,
    DIAGNOSTICS_TOPIC,
    PLANT_NODE,
    LoopStatus,
    resolved,
)

POLL_S = 0.2
#: A recording whose last state is this much before the scenario's duration was cut short [s].
END_TOLERANCE_S = 1e-6
#: The argument of sus.bag.describe.describe each family of params files is given as.
DESCRIBED_FILES = {'vehicle': 'vehicle_files', 'roads': 'road_files',
                   'controllers': 'controller_files'}


@dataclass
class Controller:
    """The controller under test: a label and the command line that starts it.

    ``law`` is set for the project's own controller node, which then also takes
    ``compute_delay_s``.
    """

    label: str
    command: list
    law: str | None = None

    @classmethod
    def from_command(cls, text):
        """A controller of the user's, started as ``text`` says (split like a shell does);
        ValueError if its program is not one to run, before anything of a run is started."""
        words = shlex.split(text)
        if not words:
            raise ValueError('the controller command is empty')
        program = words[0]
        if shutil.which(program) is None:
            # A path that names a file Popen would not run: not executable, or a folder.
            there = '/' in program and Path(program).exists()
            raise ValueError(f'{program}: '
                             f'{"not an executable program" if there else "no such program"}')
        return cls(text, words)

    @classmethod
    def from_law(cls, law, params_files=()):
        """The project's controller node running ``law``."""
        files = [word for path in params_files for word in ('--params-file', str(path))]
        return cls(law, node_command('controller', [*files, '-p', f'law:={law}',
                                                    '-p', 'use_sim_time:=true']), law)

    def command_line(self, compute_delay_s=0.0, cpu_share=None, ros_args=()):
        """The command with the compute delay and ``ros_args`` (own node only) and the CPU
        share applied."""
        command = list(self.command)
        if self.law is not None:
            command += ros_args
            if compute_delay_s:
                command += ['-p', f'compute_delay_s:={float(compute_delay_s)!r}']
            if cpu_share is not None and ORDINARY_PRIORITY[1] not in ros_args:
                # A SCHED_FIFO task is outside the CFS quota: leave the scheduler alone.
                command += ORDINARY_PRIORITY
        return cpu_share.wrap(command) if cpu_share is not None else command


@dataclass
class Outcome:
    """What one scenario run gave: the bag, the plant's last diagnostics, and problems."""

    scenario: str
    bag: Path
    mode: str
    wall_time_s: float
    problems: list = field(default_factory=list)
    recording: object = None          # sus.bag.analyze.Recording, None if unreadable
    loop: object = None               # the plant's last sus.topics.LoopStatus
    controller_status: object = None  # its last sus.topics.ControllerStatus
    commands: int = 0                 # commands recorded
    commands_not_finite: int = 0      # of which with a NaN or infinite current
    duration_s: float | None = None   # the scenario's plant time [s]
    simulated_s: float | None = None  # the plant time its recording reaches [s]
    run_id: str | None = None         # the run's, which its bag must hold (None: not checked)

    @property
    def cut_short_at_s(self):
        """The plant time [s] a recording that ends before the scenario's duration reaches;
        None for a whole run, or one without a recording."""
        if self.simulated_s is None or self.duration_s is None \
                or self.simulated_s >= self.duration_s - END_TOLERANCE_S:
            return None
        return self.simulated_s


def scenario_commands(scenario, suite, controller, mode, compute_delay_s, cpu_share, files,
                      run_id):
    """{node: command line} of the road, the plant and the controller of a run of
    ``scenario`` (run_scenario's arguments; ``files`` the params files' words)."""
    # Both wait for the recorder, so that it holds the run from its first state.
    common = ['-p', f'wait_for_node:={RECORDER_NODE}', '-p', f'run_id:={run_id}', *files]
    paced = paced_priority(mode)
    road_args = [f'{scenario.road}.{key}:={value}' for key, value in scenario.road_params.items()]
    return {
        'road': node_command('road', ['-p', f'profile:={scenario.road}', '-p',
                                      'use_sim_time:=true', *common, *paced,
                                      *(word for arg in road_args for word in ('-p', arg))]),
        'plant': node_command('plant', ['-p', f'mode:={mode}',
                                        '-p', f'duration_s:={scenario.duration_s!r}',
                                        '-p', f'command_timeout_s:={suite.command_timeout_s!r}',
                                        *common]),
        'controller': controller.command_line(compute_delay_s, cpu_share,
                                              [*files, '-p', f'run_id:={run_id}', *paced]),
    }


def run_scenario(scenario, suite, controller, bag, domain_id, mode=None, compute_delay_s=0.0,
                 cpu_share=None, on_progress=None, params_files=None, cancelled=None):
    """Run ``scenario`` (sus.bench.suite.Scenario) of ``suite`` with ``controller``.

    Parameters
    ----------
    bag : Path
        Bag folder to record to (must not exist); the processes' logs go beside it as
        ``<bag>.<process>.log``.
    domain_id : int
        ROS_DOMAIN_ID of the run's processes.
    mode : str, optional
        ``lockstep`` or ``realtime``; the suite's by default.
    compute_delay_s : float
        Busy-wait of the project's controller before each command [s].
    cpu_share : sus.bench.cpu.CpuShare, optional
        CPU limit of the controller process.
    on_progress : callable, optional
        Called with the plant's simulated time [s] as its diagnostics report it.
    params_files : dict, optional
        {family: path} of params files instead of config/'s (``vehicle``, ``roads``,
        ``controllers``), given to every node and described in the bag.
    cancelled : threading.Event, optional
        Ends the run when set (its problems say so).

    Returns
    -------
    Outcome
    """
    mode = mode or suite.mode
    bag = Path(bag)
    bag.parent.mkdir(parents=True, exist_ok=True)
    env = ros_environment(domain_id)
    params_files = params_files or {}
    run_id = new_run_id()
    description = _describe(scenario, suite, controller, mode, compute_delay_s, cpu_share,
                            params_files, run_id)
    files = [word for path in params_files.values() for word in ('--params-file', str(path))]
    commands = scenario_commands(scenario, suite, controller, mode, compute_delay_s,
                                 cpu_share, files, run_id)
    logs = {name: open(f'{bag}.{name}.log', 'w') for name in ('recorder', *commands)}
    watch = _PlantWatch(env)
    started = time.monotonic()
    recorder, processes, codes = {}, {}, {}
    try:
        recorder['recorder'] = start(recorder_command(bag, description), env,
                                     stdout=logs['recorder'], stderr=subprocess.STDOUT)
        for name, command in commands.items():
            processes[name] = start(command, env, stdout=logs[name], stderr=subprocess.STDOUT)
        problems = _supervise({**processes, **recorder}, watch, suite, scenario, mode, started,
                              on_progress, cancelled)
    finally:
        # Also on Ctrl-C or an error: nothing started here outlives the run.
        codes = stop(processes, program='sus bench')
        if recorder:
            stop(recorder, RECORDER_STOP_TIMEOUT_S, program='sus bench')
        watch.close()
        for log in logs.values():
            log.close()
        Path(description).unlink()
    if codes['plant'] not in (0, None) and not problems:
        problems.append(f'the plant exited with status {codes["plant"]} '
                        f'(see {bag}.plant.log)')
    outcome = Outcome(scenario.name, bag, mode, time.monotonic() - started, problems,
                      run_id=run_id)
    _read_bag(outcome, scenario.duration_s)
    return outcome


def _supervise(processes, watch, suite, scenario, mode, started, on_progress, cancelled):
    """Wait for the plant to end; the problems that ended the run otherwise."""
    # In lockstep each step in fail-safe waits command_timeout_s; in real time a run takes
    # its duration, fail-safe or not, and shows how far the controller degrades (budget).
    max_fail_safe_s = suite.max_fail_safe_s if mode == 'lockstep' else math.inf
    while True:
        watch.spin(POLL_S)
        if on_progress is not None and watch.sim_time_s is not None:
            on_progress(watch.sim_time_s)
        elapsed = time.monotonic() - started
        if processes['plant'].poll() is not None:
            return []
        if cancelled is not None and cancelled.is_set():
            return ['stopped before its end']
        # A recorder that ended leaves the plant waiting for it, before its first /clock.
        for name in ('controller', 'road', 'recorder'):
            code = processes[name].poll()
            if code is not None:
                return [f'the {name} exited with status {code} before the run ended']
        waiting_s = watch.waiting_s()
        if watch.sim_time_s is None and waiting_s > suite.start_timeout_s:
            return [f'the plant did not start within start_timeout_s '
                    f'({suite.start_timeout_s:g} s) of its first /clock: no valid command '
                    f'answered its first state']
        if watch.fail_safe_s() > max_fail_safe_s:
            return [f'in fail-safe for more than max_fail_safe_s ({max_fail_safe_s:g} s) '
                    f'without a valid command ({watch.watcher.controller.message})']
        if elapsed > suite.wall_limit_s:
            return [f'not finished within wall_limit_s ({suite.wall_limit_s:g} s); reached '
                    f'{watch.sim_time_s or 0.0:.3f} of {scenario.duration_s:g} s']


def _describe(scenario, suite, controller, mode, compute_delay_s, cpu_share, params_files,
              run_id):
    """Write the run description stored in the bag to a temporary file; its path."""
    import yaml

    from sus.bag.describe import describe

    description = describe(mode, scenario.road, road_params=scenario.road_params,
                           controllers=[controller.law] if controller.law else (),
                           **{DESCRIBED_FILES[family]: [path]
                              for family, path in params_files.items()},
                           controller=controller.label, suite=suite.name,
                           scenario=scenario.name, duration_s=scenario.duration_s,
                           compute_delay_s=compute_delay_s,
                           cpu_share=cpu_share.share if cpu_share is not None else 1.0,
                           run_id=run_id)
    file = tempfile.NamedTemporaryFile('w', suffix='.yaml', delete=False)
    with file:
        file.write(yaml.safe_dump(description))
    return file.name


def _read_bag(outcome, duration_s):
    """Fill ``outcome`` from its bag of a run of ``duration_s`` [s]: the Recording,
    diagnostics, the commands sent, and how far the recording reaches; nothing but a
    problem from a bag of another run than ``outcome.run_id``, or from one holding more
    messages of a topic than the nodes reported publishing (sus.bag.published); a problem
    too for each parameter set while it ran."""
    from sus.bag.analyze import read_recording, run_model
    from sus.bag.errors import BagError
    from sus.bag.published import DistrustedReports, check, extra_clause
    from sus.bag.reader import Bag
    from sus.metrics import even_step

    outcome.duration_s = duration_s
    try:
        bag = Bag(outcome.bag)
        recorded = bag.custom.get('run_id')
        if outcome.run_id is not None and recorded != outcome.run_id:
            # A bag left there (a recorder refuses a folder that exists): not this run's.
            outcome.problems.append(f'no usable recording: {outcome.bag} is another run\'s '
                                    f'(run_id {recorded or "none"}, this run\'s '
                                    f'{outcome.run_id})')
            return
        extra = ''
        try:
            checked = check(bag)
        except DistrustedReports as error:
            checked = error.check
            extra = extra_clause(error.check)
        watcher = StatusWatcher()
        command = resolved(COMMAND_TOPIC)
        other_runs = ''   # the last the plant said of other runs on the domain
        for message, decoded in bag.decoded([DIAGNOSTICS_TOPIC, command],
                                            tolerate_damage=True):
            if message.topic == command:
                outcome.commands += 1
                outcome.commands_not_finite += not all(map(math.isfinite, decoded.position))
                continue
            for status in watcher.feed(decoded):
                if isinstance(status, LoopStatus) and status.node == PLANT_NODE \
                        and status.other_runs:
                    other_runs = status.other_runs
        outcome.loop, outcome.controller_status = watcher.loop, watcher.controller
        recording = None if extra else read_recording(bag, run_model(bag),
                                                      tolerate_damage=True)
    except (BagError, ValueError, OSError) as error:
        outcome.problems.append(f'no usable recording: {error}')
        return
    if other_runs:
        # Its messages may have reached this run's nodes, and this run's its.
        outcome.problems.append(f'another run was on the ROS domain ({other_runs}): the '
                                f'figures are not this run\'s alone')
    if checked.set_at_run_time:
        # By a bystander (ros2 param set): the run was not the suite's.
        outcome.problems.append(f'parameters were set while it ran ('
                                f'{"; ".join(checked.set_at_run_time)}): the figures are not '
                                f'those of the suite\'s parameters')
    if extra:
        # A publisher that sent no report wrote on the run's topics: which samples are the
        # run's is not known.
        outcome.problems.append(f'no usable recording: {outcome.bag}: {extra}')
        return
    # Each read of a damaged file records its damage again.
    outcome.problems += [f'the bag is damaged: {error}'
                         for error in dict.fromkeys(map(str, bag.damage))]
    if len(recording.run.time_s) < 2 or not np.all(np.isfinite(recording.run.time_s)):
        outcome.problems.append('the recording holds fewer than 2 plant states')
        return
    try:
        even_step(recording.run.time_s)
    except ValueError as error:
        outcome.problems.append(f'the recording lost plant states: {error}')
        return
    outcome.simulated_s = float(recording.run.time_s[-1])
    if not outcome.problems and outcome.cut_short_at_s is not None:
        outcome.problems.append(f'the recording ends at {outcome.simulated_s:.3f} s of '
                                f'{outcome.duration_s:g} s')
    outcome.recording = recording


class _PlantWatch:
    """Follows the plant's /diagnostics: its simulated time, for progress and start-up, and
    how long its fail-safe has been engaged."""

    def __init__(self, env):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from rosgraph_msgs.msg import Clock

        from sus.nodes.main import tool_node

        # A name per domain: node sets run side by side in one process (sus sweep).
        self.context, self.node = tool_node(f'sus_bench_{env["ROS_DOMAIN_ID"]}',
                                            int(env['ROS_DOMAIN_ID']))
        self.watcher = StatusWatcher()
        self.fail_safe = None   # (its first step, when the bench learnt of it) while engaged
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self.on_diagnostics,
                                      DIAGNOSTICS_DEPTH)
        # The plant's first /clock: it is up and waiting for the road and a controller.
        self.clock = self.node.create_subscription(Clock, CLOCK_TOPIC, self.on_clock, 1)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.first_clock = None

    @property
    def sim_time_s(self):
        """The plant's simulated time [s] as its diagnostics last said, None before."""
        loop = self.watcher.loop
        return None if loop is None else loop.sim_time_s

    def on_diagnostics(self, message):
        self.watcher.feed(message)
        status = self.watcher.controller
        if status is None or status.fail_safe != 'engaged':
            self.fail_safe = None
        elif self.fail_safe is None or self.fail_safe[0] != status.fail_safe_since_step:
            self.fail_safe = (status.fail_safe_since_step, time.monotonic())

    def fail_safe_s(self):
        """Wall time [s] since the plant's fail-safe engaged, while its diagnostics say it
        still is (no valid command since); 0 while it is off."""
        return 0.0 if self.fail_safe is None else time.monotonic() - self.fail_safe[1]

    def on_clock(self, message):
        if self.first_clock is None:
            self.first_clock = time.monotonic()

    def waiting_s(self):
        """Wall time [s] since the plant's first /clock; 0 before it."""
        if self.first_clock is None:
            return 0.0
        if self.clock is not None:
            # One message was all it was for: 100 a second of them would load this process.
            self.node.destroy_subscription(self.clock)
            self.clock = None
        return time.monotonic() - self.first_clock

    def spin(self, duration_s):
        end = time.monotonic() + duration_s
        while (remaining := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=remaining)

    def close(self):
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
